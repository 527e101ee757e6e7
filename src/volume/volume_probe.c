/* Values of a volume at world points: trilinear in the lattice of the supervoxel that holds each
 * (a .vdb grid's own voxels when the volume is an imported grid), over the samples that have
 * values. */
#include "supervox/volume.h"

#include <math.h>

/* Trilinear over the corners that have values, renormalised when at least half the weight
 * does (the mesh's or the grid's boundary runs between samples); NaN otherwise. */
static double trilinear(const float *vals, const int32_t d[3], const double g[3])
{
  int64_t c[3];
  double f[3];
  for (int k = 0; k < 3; ++k) {
    const double x = g[k] < 0 ? 0 : g[k] > d[k] - 1 ? d[k] - 1 : g[k];
    int64_t i = (int64_t)x;
    i = i > d[k] - 2 ? d[k] - 2 : i;
    i = i < 0 ? 0 : i;
    c[k] = i;
    f[k] = d[k] > 1 ? x - (double)i : 0;
  }
  double sum = 0, wsum = 0;
  for (int n = 0; n < 8; ++n) {
    const int64_t q[3] = {c[0] + (n & 1), c[1] + ((n >> 1) & 1), c[2] + ((n >> 2) & 1)};
    if (q[0] >= d[0] || q[1] >= d[1] || q[2] >= d[2])
      continue;
    const double w = ((n & 1) ? f[0] : 1 - f[0]) * ((n & 2) ? f[1] : 1 - f[1]) * ((n & 4) ? f[2] : 1 - f[2]);
    const float v = vals[q[0] + d[0] * (q[1] + (int64_t)d[1] * q[2])];
    if (w > 0 && !isnan(v)) {
      sum += w * v;
      wsum += w;
    }
  }
  return wsum >= 0.5 ? sum / wsum : NAN;
}

sv_status sv_volume_probe(const sv_volume *v, const double *pts, int64_t n, double *values)
{
  SV_CHECK(n >= 0 && (n == 0 || (pts && values)), SV_ERR_ARG, "probe: %lld points", (long long)n);
  const sv_layout *l = v->layout;
  for (int64_t i = 0; i < n; ++i) {
    const double *x = &pts[3 * i];
    values[i] = NAN;
    for (int b = 0; b < v->nblocks; ++b) {
      const sv_supervoxel *s = &l->sv[v->blocks[b].supervoxel];
      if (x[0] < s->lo[0] || x[0] > s->hi[0] || x[1] < s->lo[1] || x[1] > s->hi[1] || x[2] < s->lo[2] ||
          x[2] > s->hi[2])
        continue;
      const double g[3] = {(x[0] - s->origin[0]) / s->spacing[0], (x[1] - s->origin[1]) / s->spacing[1],
                           (x[2] - s->origin[2]) / s->spacing[2]};
      values[i] = trilinear(v->blocks[b].values, s->dims, g);
      if (!isnan(values[i]))
        break; /* on a face two supervoxels share, either: they share its samples */
    }
  }
  return SV_OK;
}
