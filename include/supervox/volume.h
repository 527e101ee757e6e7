/* supervox: a volume, the samples of one field in the supervoxels of a layout.
 *
 * A volume holds blocks, one per supervoxel it covers (all of a layout, or a rank's own): the
 * field's values at the supervoxel's samples (NaN outside the mesh), optionally their gradients,
 * the value range, and once built, the block's BONO tree. Resampling (resample.h), the store
 * (store.h), a .vdb import and the ranks' exchanges (par.h) make volumes; rendering reads them.
 *
 * Lifetime: a volume holds a reference to its layout (sv_layout_retain), so the layout may be
 * destroyed by its creator at any time; the last of them frees it. Not thread safe for writing;
 * any number of threads may read one volume.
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
} sv_volume;

/* An empty volume of the supervoxels listed (n ids; NULL: all of l) with room for their values
 * (and gradients when asked), uninitialized, for a loader to fill. Block stats are zero. The
 * volume takes a reference to l. */
sv_status sv_volume_create(const sv_layout *l, const int *which, int n, int with_gradients, sv_volume **out);
/* Frees the volume and its trees, and drops its reference to the layout. NULL is fine. */
void sv_volume_destroy(sv_volume **v);
/* Sums the blocks' active and nonfinite counts and value ranges into the volume's. */
void sv_volume_finish(sv_volume *v);

/* Builds every block's BONO tree (OpenMP over blocks). Not collective. */
sv_status sv_volume_build_trees(sv_volume *v, int leaf, float tol);

/* Index of the block holding supervoxel id, or -1. */
int sv_volume_block_of(const sv_volume *v, int supervoxel);
/* Samples in the volume's blocks (shared boundary samples once per block). */
int64_t sv_volume_samples(const sv_volume *v);
/* Bytes the volume holds: values, gradients and trees. */
size_t sv_volume_bytes(const sv_volume *v);

#ifdef __cplusplus
}
#endif
