/* Inside the resampling map (shared by building and gathering). */
#pragma once

#include "supervox/resample.h"

typedef struct map_block {
  int supervoxel;
  int64_t nsamples;
  int32_t *cell;  /* per sample: the cell, or -1 (points into the map's one allocation) */
  float *pc;      /* per sample: 3 parametric coordinates in that cell */
  int64_t active;
} map_block;

struct sv_resample_map {
  const sv_layout *layout;
  int nblocks;
  map_block *blocks;
  int32_t *cells;  /* all blocks' cells, then all their parametric coordinates */
  float *pcs;
  sv_resample_stats stats;
};

/* Resampling one field, block by block, so that the map builder can gather each block while
 * its map is still in cache (sv_resample_first) and sv_resample can gather a finished map:
 * the same code, hence the same bits. */
typedef struct gather_ctx {
  const sv_mesh *m;
  const char *name;
  const double *vals; /* the field as doubles: k per tuple */
  double *own;        /* vals when converted (NULL: the array's own doubles) */
  int k;
  int cell_data;
} gather_ctx;

/* Fills one block's values, active count and range from its map. Thread-safe across blocks. */
void gather_block(const gather_ctx *g, const map_block *mb, sv_block *blk);

/* sv_resample_map_build, gathering each block into v when g is not NULL. */
sv_status map_build(const sv_mesh *m, const sv_layout *l, const int *which, int n, const gather_ctx *g, sv_volume *v,
                    sv_resample_map **out);
