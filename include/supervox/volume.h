/* supervox: a volume, the samples of one field in the supervoxels of a layout.
 *
 * A volume holds blocks, one per supervoxel it covers (all of a layout, or a rank's own): the
 * field's values at the supervoxel's samples (NaN outside the mesh), optionally their gradients,
 * the value range, and once built, the block's BONO tree. Resampling (resample.h), the store
 * (store.h), a .vdb import and the ranks' exchanges (par.h) make volumes; rendering reads them.
 *
 * Lifetime: volumes are reference counted. sv_volume_create gives the first reference,
 * sv_volume_retain another (a resident-volume cache, a frame, a caller keeping a volume the
 * pipeline returned), sv_volume_destroy drops one and the last frees it. A volume with more than
 * one holder is never changed: what changes blocks (a repartition) makes a new volume. A volume
 * holds a reference to its layout (sv_layout_retain), so the layout's creator may destroy it at
 * any time. Any number of threads may read one volume.
 */
#pragma once

#include "supervox/bono.h"
#include "supervox/layout.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Which array, and how its tuples become one value per sample. */
typedef struct sv_field {
  const char *name;
  int assoc;      /* SV_POINT_DATA, SV_CELL_DATA, or -1 for whichever has the name */
  int component;  /* -1: the magnitude of a vector (the value itself for scalars); else a component */
} sv_field;

/* Gradients kept with a volume (for shading). */
typedef enum sv_gradients {
  SV_GRADIENTS_NONE = 0,
  SV_GRADIENTS_VERTEX,  /* least-squares gradients at the mesh's vertices, interpolated (point data) */
  SV_GRADIENTS_CENTRAL, /* central differences on the lattice */
  SV_GRADIENTS_AUTO     /* vertex where the mesh is finer than the lattice and the field is point data */
} sv_gradients;
/* "none", "vertex", "central", "auto"; SV_ERR_ARG naming the text otherwise. */
SV_API sv_status sv_gradients_parse(const char *text, sv_gradients *out);
SV_API const char *sv_gradients_name(sv_gradients g);

/* How grids are compressed in .vdb files (exports, store entries). */
typedef enum sv_compression { SV_COMPRESSION_BLOSC = 0, SV_COMPRESSION_ZIP = 1, SV_COMPRESSION_NONE = 2 } sv_compression;
/* "blosc", "zip", "none". */
SV_API sv_status sv_compression_parse(const char *text, sv_compression *out);

/* One supervoxel's samples. Sample (i, j, k) is values[i + dims[0] * (j + dims[1] * k)]. */
typedef struct sv_block {
  int supervoxel;       /* id in the layout */
  float *values;        /* NaN where inactive (points into the volume's values) */
  float *gradient;      /* NULL, or 3 per sample (world units), NaN where inactive */
  int64_t active;
  int64_t nonfinite;    /* samples left inactive because an input value was NaN or Inf */
  float vmin, vmax;     /* over active samples (NaN if none) */
  sv_bono *tree;        /* NULL until sv_volume_build_trees */
} sv_block;

typedef struct sv_volume {
  const sv_layout *layout; /* a reference the volume holds */
  int nblocks;
  sv_block *blocks;
  float *values;           /* every block's samples, one after the other (blocks point in) */
  float *gradients;        /* likewise for gradients, or NULL */
  char field[256];
  int component;
  double range[2];         /* over all active samples */
  int64_t active;
  int64_t nonfinite;       /* samples left inactive because an input value was NaN or Inf */
  int refs_;               /* private: references held */
} sv_volume;

/* An empty volume of the supervoxels listed (n ids; NULL: all of l) with room for their values
 * (and gradients when asked), uninitialized, for a loader to fill. Block stats are zero. The
 * volume takes a reference to l. */
SV_API sv_status sv_volume_create(const sv_layout *l, const int *which, int n, int with_gradients, sv_volume **out);
/* Another reference to v (atomic). */
SV_API sv_volume *sv_volume_retain(const sv_volume *v);
/* Drops the reference *v holds and sets it to NULL; the last one frees the volume, its trees and
 * its reference to the layout. NULL is fine. */
SV_API void sv_volume_destroy(sv_volume **v);
/* 1 when the caller's reference is the only one: the volume may be changed in place. */
SV_API int sv_volume_unshared(const sv_volume *v);
/* Block b's tree for a new volume: moved out of v when v is unshared, else copied. */
SV_API sv_status sv_volume_take_tree(sv_volume *v, int b, sv_bono **out);
/* Sums the blocks' active and nonfinite counts and value ranges into the volume's. */
SV_API void sv_volume_finish(sv_volume *v);

/* Builds every block's BONO tree (OpenMP over blocks). Not collective. */
SV_API sv_status sv_volume_build_trees(sv_volume *v, int leaf, float tol);

/* Index of the block holding supervoxel id, or -1. */
SV_API int sv_volume_block_of(const sv_volume *v, int supervoxel);
/* Samples in the volume's blocks (shared boundary samples once per block). */
SV_API int64_t sv_volume_samples(const sv_volume *v);
/* Bytes the volume holds: values, gradients and trees. */
SV_API size_t sv_volume_bytes(const sv_volume *v);
/* The volume of an automatic layout (one lattice) as raw float32 samples, x fastest, NaN where
 * no block has them or outside the mesh; written atomically. */
SV_API sv_status sv_volume_write_raw(const sv_volume *v, const char *path);
/* The same lattice as VTK XML image data (.vti, ParaView opens it): point data array `name`
 * (float32, NaN outside the mesh) and, with gradients, `name_gradient` (3 components); origin,
 * spacing and extent of the one lattice. Written atomically. SV_ERR_ARG for a layout that is
 * not one lattice (user boxes). */
SV_API sv_status sv_volume_write_vti(const sv_volume *v, const char *path, const char *name);

/* The volume's values at n world points (pts: x, y, z each): trilinear in the lattice of the
 * supervoxel holding each, over the samples that have values (NaN outside the mesh or grid).
 * Not collective: the blocks this process holds. */
SV_API sv_status sv_volume_probe(const sv_volume *v, const double *pts, int64_t n, double *values);

/* One grid of a .vdb file, as `supervox info` describes it. */
typedef struct sv_grid_info {
  char name[256];
  int type;                     /* 1: float, 3: vec3, 0: another value type (not read) */
  int64_t active;               /* active voxels, tiles counted voxel by voxel */
  double world_lo[3], world_hi[3]; /* the active voxels' centres' world box (axis-aligned grids) */
  double voxel[3];              /* spacing per axis */
  int axis_aligned;             /* the transform is a scale and a translation */
  double vmin, vmax;            /* over active values (vec3: lengths); NaN if none */
  char units[64];               /* the grid's "units" metadata, or "" */
} sv_grid_info;
/* The grids of a .vdb file (*out malloc'ed: free it); each float or vec3 grid read whole. */
SV_API sv_status sv_vdb_file_grids(const char *path, sv_grid_info **out, int *n);

typedef struct sv_export_options {
  const char *grid_name;      /* NULL: the field's name */
  const char *units;          /* NULL: none (metadata "units") */
  const char *source;         /* the input's path, for the provenance metadata (may be NULL) */
  int step;
  double time;
  sv_compression compression;
  int half;                   /* 16-bit floats */
} sv_export_options;
/* The volume of an automatic layout as one world-space OpenVDB float grid (voxel ijk at origin +
 * spacing * ijk, OpenVDB's indexToWorld), and its gradient as a vec3 grid "NAME_gradient" when it
 * has one, with supervox's provenance metadata; written atomically. *active (may be NULL): the
 * grid's active voxels. */
SV_API sv_status sv_volume_export_vdb(const sv_volume *v, const char *path, const sv_export_options *o, int64_t *active);

#ifdef __cplusplus
}
#endif
