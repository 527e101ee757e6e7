/* Volumes made from formulas for the renderer's suites: a layout over the unit cube, and its
 * blocks (all, or some supervoxels: a rank's) sampled from a function, with trees. */
#pragma once

#include "supervox/layout.h"
#include "supervox/volume.h"

#include "test_util.h"

typedef double (*field_fn)(const double x[3]);

/* counts^3 supervoxels over [0,1]^3 at resolution res a side. */
static inline sv_layout *unit_layout(int counts, int res)
{
  const double b[6] = {0, 1, 0, 1, 0, 1};
  sv_layout_options o;
  sv_layout_options_init(&o);
  o.counts[0] = o.counts[1] = o.counts[2] = counts;
  o.resolution[0] = o.resolution[1] = o.resolution[2] = res;
  sv_layout *l = NULL;
  REQUIRE_OK(sv_layout_create(b, &o, &l));
  return l;
}

/* The blocks of l's supervoxels which[0..n) (NULL: all) sampled from f, with trees. */
static inline sv_volume *fill_some(const sv_layout *l, field_fn f, const int *which, int n)
{
  sv_volume *v = NULL;
  REQUIRE_OK(sv_volume_create(l, which, n, 0, &v));
  for (int i = 0; i < v->nblocks; ++i) {
    sv_block *blk = &v->blocks[i];
    const sv_supervoxel *s = &l->sv[blk->supervoxel];
    float lo = INFINITY, hi = -INFINITY;
    for (int k = 0; k < s->dims[2]; ++k)
      for (int j = 0; j < s->dims[1]; ++j)
        for (int q = 0; q < s->dims[0]; ++q) {
          double x[3];
          sv_supervoxel_sample(s, q, j, k, x);
          const float val = (float)f(x);
          blk->values[q + s->dims[0] * (j + s->dims[1] * k)] = val;
          lo = fminf(lo, val);
          hi = fmaxf(hi, val);
        }
    blk->active = (int64_t)s->dims[0] * s->dims[1] * s->dims[2];
    blk->vmin = lo;
    blk->vmax = hi;
  }
  sv_volume_finish(v);
  REQUIRE_OK(sv_volume_build_trees(v, 4, 0.0f));
  return v;
}
