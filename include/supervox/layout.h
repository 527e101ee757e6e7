/* supervox: supervoxels, the regular boxes the domain is cut into.
 *
 * A supervoxel is a box [lo, hi] sampled on a node-centred lattice of dims[0] x dims[1] x dims[2]
 * samples: sample (i, j, k) lies at lo + (i, j, k) * spacing, with spacing = (hi - lo) / (dims - 1),
 * so the box's corners are samples. Neighbouring supervoxels share their boundary samples
 * (the same points, hence bitwise the same values): the picture has no seams where they meet.
 * This is also what vtkResampleToImage and OpenVDB's indexToWorld do with their samples.
 *
 * Layouts:
 *  - automatic: the data bounds (or the clip window) on one global lattice of `resolution`
 *    samples per axis (or samples `voxel_size` apart), cut into counts[0] x counts[1] x counts[2]
 *    supervoxels along lattice planes; every supervoxel knows its offset in the global lattice;
 *  - user boxes: any number of non-overlapping boxes, each with its own dims ("refinement
 *    precision": finer where the user cares). Between supervoxels of different spacing the
 *    boundary values differ by the coarser side's interpolation error, not more.
 * A clip window restricts everything to a sub-box: supervoxels are cut to it, and nothing
 * outside it is resampled or rendered.
 */
#pragma once

#include "supervox/status.h"

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct sv_supervoxel {
  int id;                /* index in the layout */
  double lo[3], hi[3];   /* world box; its corners are samples */
  int32_t dims[3];       /* samples per axis, >= 2 */
  double origin[3];      /* world position of lattice sample (0,0,0) */
  double spacing[3];     /* lattice spacing */
  int64_t offset[3];     /* index of this supervoxel's sample (0,0,0) in the lattice */
} sv_supervoxel;
/* Sample (i, j, k) is at origin + (offset + (i, j, k)) * spacing: computed from the lattice
 * index, so two supervoxels sharing a sample compute the same point to the last bit. An
 * automatic layout has one lattice for all; a user box is its own lattice (offset 0). A user box
 * cut by a clip window keeps its lattice (offset > 0), except a single box, which becomes a
 * one-supervoxel uniform layout of the samples left. */

typedef struct sv_layout {
  int n;
  sv_supervoxel *sv;
  double bounds[6];      /* of all supervoxels: xmin, xmax, ymin, ymax, zmin, zmax */
  int uniform;           /* 1 when all supervoxels sit on one global lattice */
  int64_t global_dims[3];/* that lattice's samples per axis (uniform layouts) */
  int counts[3];         /* its supervoxels per axis, ids running x fastest (uniform layouts;
                            0 after a split: see sv_layout_is_grid) */
  int refs_;             /* private: references held (sv_layout_retain) */
} sv_layout;

enum { SV_LAYOUT_AUTO_SIDE = 32 };

typedef struct sv_layout_options {
  int counts[3];         /* supervoxels per axis; 0 (the default): automatic, blocks of about
                            SV_LAYOUT_AUTO_SIDE samples a side (4 at the default resolution) */
  int resolution[3];     /* global samples per axis (default 128); ignored if voxel_size > 0 */
  double voxel_size;     /* target sample spacing in world units (0: use resolution) */
  int has_clip;
  double clip[6];        /* xmin, xmax, ymin, ymax, zmin, zmax */
} sv_layout_options;

SV_API void sv_layout_options_init(sv_layout_options *o);

/* Automatic layout over bounds (cut by the clip window). SV_ERR_ARG for absurd counts,
 * resolutions above 65536 per axis, empty or inverted boxes, a clip window missing the data. */
SV_API sv_status sv_layout_create(const double bounds[6], const sv_layout_options *o, sv_layout **out);

/* User boxes (6 numbers each) with their own dims (3 each); they must not overlap (touching
 * faces is fine). A clip window, when given, cuts them (boxes outside it are dropped). */
SV_API sv_status sv_layout_create_boxes(int nboxes, const double *boxes, const int32_t *dims, const double *clip,
                                        sv_layout **out);

/* A layout of given supervoxels (ids 0..n-1 in order; boxes follow from their lattices), as a
 * store or an imported grid describes them. SV_ERR_ARG for anything inconsistent. */
SV_API sv_status sv_layout_create_from(int n, const sv_supervoxel *sv, int uniform, const int64_t global_dims[3],
                                       const int counts[3], sv_layout **out);

/* A layout is immutable once made and reference counted: whoever keeps one (a volume, a map, a
 * store entry) retains it, and each holder lets go with sv_layout_release; the last frees it.
 * Retain and release are atomic (any thread). */
SV_API const sv_layout *sv_layout_retain(const sv_layout *l);
SV_API void sv_layout_release(const sv_layout *l);
/* The creator's release: drops the reference *layout holds and sets it to NULL. */
SV_API void sv_layout_destroy(sv_layout **layout);

/* 1 when the supervoxels are the counts[0] x counts[1] x counts[2] grid of one lattice. */
SV_API int sv_layout_is_grid(const sv_layout *l);
/* A copy of l with supervoxel s cut along axis at its sample plane `at` (1 <= at < dims - 1):
 * s keeps samples [0, at], a new supervoxel l->n gets [at, dims - 1] (the plane is shared, as
 * between any two neighbours), on the same lattice, so every sample stays where it was, to
 * the bit. Load repartition uses it; the layout is no longer a grid (counts are 0). */
SV_API sv_status sv_layout_split(const sv_layout *l, int s, int axis, int32_t at, sv_layout **out);

/* Total samples, counting shared boundary samples once per supervoxel. */
SV_API int64_t sv_layout_samples(const sv_layout *l);

/* World position of sample (i, j, k) of supervoxel s. */
SV_API void sv_supervoxel_sample(const sv_supervoxel *s, int64_t i, int64_t j, int64_t k, double x[3]);

/* Parses "4x4x4" or "4" (all axes) into three counts. */
SV_API sv_status sv_parse_triple(const char *text, int out[3], const char *what);
/* Parses "xmin,xmax,ymin,ymax,zmin,zmax". */
SV_API sv_status sv_parse_box(const char *text, double out[6], const char *what);

#ifdef __cplusplus
}
#endif
