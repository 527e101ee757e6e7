/* Smooth-shading normals for surfaces: the field's gradient along each vertex's edge
 * (supervox/surface.h). */
#include "supervox/surface.h"

#include "core/alloc.h"
#include "surface/surface_impl.h"
#include "supervox/gradient.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

sv_status sv_surface_face_normals(sv_surface *s, int only_missing)
{
  if (!s->normal)
    SV_CALL(SV_CALLOC(s->normal, 3 * (size_t)s->nverts + 1, "vertex normals"));
  double *acc = NULL;
  SV_CALL(SV_CALLOC(acc, 3 * (size_t)s->nverts + 1, "face normal sums"));
  for (int64_t t = 0; t < s->ntris; ++t) { /* area-weighted: the cross product's own length */
    const int64_t *v = &s->tris[3 * t];
    const double *a = &s->xyz[3 * v[0]], *b = &s->xyz[3 * v[1]], *c = &s->xyz[3 * v[2]];
    const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    const double n[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
    for (int k = 0; k < 3; ++k)
      for (int j = 0; j < 3; ++j)
        acc[3 * v[k] + j] += n[j];
  }
  for (int64_t i = 0; i < s->nverts; ++i) {
    double *n = &s->normal[3 * i];
    if (only_missing && (n[0] != 0 || n[1] != 0 || n[2] != 0))
      continue;
    const double *q = &acc[3 * i], len = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
    for (int j = 0; j < 3; ++j) /* a vertex of slivers alone: some unit vector, as glTF requires one */
      n[j] = len > 0 && isfinite(len) ? q[j] / len : j == 2;
  }
  free(acc);
  return SV_OK;
}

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
  if (st == SV_OK) /* where the gradient gives none (a NaN or flat field nearby): the faces' */
    st = sv_surface_face_normals(s, 1);
  return st;
}
