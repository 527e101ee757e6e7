/* The reference renderer: rays marched through the unstructured cells themselves, each
 * midpoint located and interpolated exactly, the transfer function evaluated exactly, all in
 * double precision. The ground truth the resampled renderer's error is measured against. */
#include "render/render_impl.h"

#include "core/alloc.h"
#include "supervox/cell.h"
#include "supervox/locate.h"

#include <math.h>
#include <string.h>

static double value_at(const sv_mesh *m, const sv_array *a, int comp, int64_t cell, const double w[SV_CELL_MAX_NODES])
{
  const int64_t *ids = m->cell_conn + m->cell_offsets[cell];
  const int nn = (int)(m->cell_offsets[cell + 1] - m->cell_offsets[cell]);
  const int c0 = comp < 0 ? 0 : comp, c1 = comp < 0 ? a->ncomp : comp + 1;
  double mag = 0;
  for (int c = c0; c < c1; ++c) {
    double x = 0;
    if (a->assoc == SV_CELL_DATA)
      x = sv_array_get(a, cell, c);
    else
      for (int n = 0; n < nn; ++n)
        x += w[n] * sv_array_get(a, ids[n], c);
    if (comp >= 0 || a->ncomp == 1)
      return x;
    mag += x * x;
  }
  return sqrt(mag);
}

sv_status sv_render_reference(const sv_mesh *m, const sv_array *a, int comp, const sv_transfer *tf,
                              const sv_camera *cam, double h, float *rgba)
{
  SV_CALL(sv_camera_check(cam));
  SV_CHECK(h > 0 && isfinite(h), SV_ERR_ARG, "reference step %g must be positive", h);
  SV_CHECK(comp < a->ncomp, SV_ERR_ARG, "array '%s' has no component %d", a->name, comp);
  double b[6];
  sv_mesh_bounds(m, b);
  const double diag = sqrt((b[1] - b[0]) * (b[1] - b[0]) + (b[3] - b[2]) * (b[3] - b[2]) + (b[5] - b[4]) * (b[5] - b[4]));
  /* at most 10^5 steps across the mesh, so a render ends */
  SV_CHECK(h >= 1e-5 * diag, SV_ERR_ARG, "reference step %g is below 1e-5 of the mesh's diagonal %g", h, diag);
  sv_locator *loc = NULL;
  SV_CALL(sv_locator_create(m, &loc));
  const double lo[3] = {b[0], b[2], b[4]}, hi[3] = {b[1], b[3], b[5]};
  sv_view view;
  sv_view_init(cam, &view);
#pragma omp parallel for schedule(dynamic, 1)
  for (int y = 0; y < cam->height; ++y)
    for (int x = 0; x < cam->width; ++x) {
      float *out = &rgba[4 * ((int64_t)y * cam->width + x)];
      double o[3], d[3], inv_d[3], t0, t1;
      sv_view_ray(&view, x + 0.5, y + 0.5, o, d);
      inverse_direction(d, inv_d);
      double T = 1, C[3] = {0, 0, 0};
      if (ray_box(o, inv_d, lo, hi, (const int[3]){1, 1, 1}, &t0, &t1)) {
        if (t0 < 0)
          t0 = 0;
        const int64_t nsteps = (int64_t)ceil((t1 - t0) / h);
        for (int64_t i = 0; i < nsteps; ++i) { /* a counter: t + h == t far from the origin */
          const double t = t0 + (double)i * h;
          const double len = fmin(h, t1 - t), tm = t + 0.5 * len;
          if (!(len > 0))
            break;
          const double p[3] = {o[0] + tm * d[0], o[1] + tm * d[1], o[2] + tm * d[2]};
          double pc[3], w[SV_CELL_MAX_NODES];
          const int64_t cell = sv_locator_find(loc, p, pc, w);
          if (cell < 0)
            continue;
          const double v = value_at(m, a, comp, cell, w);
          if (!isfinite(v))
            continue;
          double c[3], sigma;
          sv_transfer_eval(tf, v, c, &sigma);
          const double alpha = -expm1(-sigma * len);
          for (int k = 0; k < 3; ++k)
            C[k] += T * alpha * c[k];
          T *= 1 - alpha;
        }
      }
      out[0] = (float)C[0];
      out[1] = (float)C[1];
      out[2] = (float)C[2];
      out[3] = (float)(1 - T);
    }
  sv_locator_destroy(&loc);
  return SV_OK;
}
