/* Smooth-shading normals for surfaces: the field's gradient along each vertex's edge
 * (supervox/surface.h). */
#include "supervox/surface.h"

#include "core/alloc.h"
#include "surface/surface_impl.h"
#include "supervox/gradient.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

sv_status sv_surface_normals(const sv_mesh *m, const sv_array *field, int comp, sv_surface *s)
{
  SV_CHECK(s->edge && s->weight, SV_ERR_ARG, "normals need a surface from sv_isosurface or sv_slice");
  double *g = NULL;
  SV_CALL(SV_ALLOC(g, 3 * (size_t)(m->npoints ? m->npoints : 1), "vertex gradients"));
  sv_status st = sv_vertex_gradients(m, field, comp, SV_GRADIENT_THREAD_BUFFERS, NULL, g);
  if (st == SV_OK && !s->normal)
    st = SV_ALLOC(s->normal, 3 * (size_t)s->nverts + 1, "vertex normals");
  if (st == SV_OK) {
#pragma omp parallel for schedule(static)
    for (int64_t i = 0; i < s->nverts; ++i) {
      double ga[3], gb[3], n[3];
      sv_node_mean(m, g, 3, s->edge[2 * i], ga); /* a cell centre: its corners' mean */
      sv_node_mean(m, g, 3, s->edge[2 * i + 1], gb);
      const double t = s->weight[i];
      for (int j = 0; j < 3; ++j)
        n[j] = ga[j] + t * (gb[j] - ga[j]);
      const double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
      for (int j = 0; j < 3; ++j) /* no gradient there (a flat field, a NaN): no direction */
        s->normal[3 * i + j] = len > 0 && isfinite(len) ? n[j] / len : 0;
    }
  }
  free(g);
  return st;
}
