/* What the surface suites share: the generator's hybrid box with a distance field r and x, and
 * the measures of a surface (area, enclosed volume, closed and oriented, duplicate positions). */
#pragma once

#include "supervox/gen.h"
#include "supervox/surface.h"

#include "test_util.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static const double C[3] = {0.5, 0.5, 0.5};

static inline sv_mesh *box(int64_t cells, double jitter)
{
  sv_gen_options o;
  sv_gen_options_init(&o);
  o.cells = cells;
  o.jitter = jitter;
  sv_mesh *m = NULL;
  REQUIRE_OK(sv_gen_mesh(&o, 0.0, &m));
  sv_array *r = NULL, *x = NULL;
  REQUIRE_OK(sv_mesh_add_array(m, "r", SV_POINT_DATA, SV_FLOAT64, 1, &r));
  REQUIRE_OK(sv_mesh_add_array(m, "x", SV_POINT_DATA, SV_FLOAT64, 1, &x));
  for (int64_t p = 0; p < m->npoints; ++p) {
    const double *q = &m->points[3 * p];
    ((double *)r->data)[p] = sqrt((q[0] - C[0]) * (q[0] - C[0]) + (q[1] - C[1]) * (q[1] - C[1]) + (q[2] - C[2]) * (q[2] - C[2]));
    ((double *)x->data)[p] = q[0];
  }
  return m;
}

static inline void tri_vectors(const sv_surface *s, int64_t t, double n[3], const double **p0)
{
  const double *a = &s->xyz[3 * s->tris[3 * t]], *b = &s->xyz[3 * s->tris[3 * t + 1]], *c = &s->xyz[3 * s->tris[3 * t + 2]];
  const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
  n[0] = u[1] * w[2] - u[2] * w[1], n[1] = u[2] * w[0] - u[0] * w[2], n[2] = u[0] * w[1] - u[1] * w[0];
  *p0 = a;
}

static inline double area_of(const sv_surface *s)
{
  double area = 0;
  for (int64_t t = 0; t < s->ntris; ++t) {
    double n[3];
    const double *p;
    tri_vectors(s, t, n, &p);
    area += 0.5 * sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  }
  return area;
}

/* Enclosed volume by the divergence theorem (positive when the normals point out). */
static inline double volume_of(const sv_surface *s)
{
  double v = 0;
  for (int64_t t = 0; t < s->ntris; ++t) {
    double n[3];
    const double *p;
    tri_vectors(s, t, n, &p);
    v += (p[0] * n[0] + p[1] * n[1] + p[2] * n[2]) / 6;
  }
  return v;
}

typedef struct dedge {
  int64_t a, b;
} dedge;

static inline int dedge_cmp(const void *x, const void *y)
{
  const dedge *p = x, *q = y;
  return p->a != q->a ? (p->a < q->a ? -1 : 1) : (p->b > q->b) - (p->b < q->b);
}

/* Every triangle's directed edges, sorted (malloc'ed: 3 * s->ntris of them). */
static inline dedge *directed_edges(const sv_surface *s)
{
  dedge *e = malloc(sizeof *e * 3 * (size_t)s->ntris + 1);
  for (int64_t t = 0; t < s->ntris; ++t)
    for (int k = 0; k < 3; ++k)
      e[3 * t + k] = (dedge){s->tris[3 * t + k], s->tris[3 * t + (k + 1) % 3]};
  qsort(e, 3 * (size_t)s->ntris, sizeof *e, dedge_cmp);
  return e;
}

/* Every directed edge exactly once and its reverse exactly once: closed and oriented. */
static inline int closed_oriented(const sv_surface *s)
{
  dedge *e = directed_edges(s);
  int ok = 1;
  for (int64_t i = 0; i < 3 * s->ntris && ok; ++i) {
    ok &= i == 0 || dedge_cmp(&e[i - 1], &e[i]) != 0; /* no directed edge twice */
    const dedge rev = {e[i].b, e[i].a};
    ok &= bsearch(&rev, e, 3 * (size_t)s->ntris, sizeof *e, dedge_cmp) != NULL;
  }
  free(e);
  return ok;
}

/* One wedge with a node twice (a pyramid written as a wedge: its edge 2-5 collapsed), with the
 * point field z. */
static inline sv_mesh *collapsed_wedge(void)
{
  sv_mesh *mw = NULL;
  REQUIRE_OK(sv_mesh_create(&mw));
  REQUIRE_OK(sv_mesh_alloc_points(mw, 5));
  const double P[5][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}};
  memcpy(mw->points, P, sizeof P);
  REQUIRE_OK(sv_mesh_alloc_cells(mw, 1, 6));
  const int64_t conn[6] = {0, 1, 2, 3, 4, 2};
  memcpy(mw->cell_conn, conn, sizeof conn);
  mw->cell_types[0] = SV_WEDGE;
  mw->cell_offsets[0] = 0;
  mw->cell_offsets[1] = 6;
  sv_array *z = NULL;
  REQUIRE_OK(sv_mesh_add_array(mw, "z", SV_POINT_DATA, SV_FLOAT64, 1, &z));
  for (int k = 0; k < 5; ++k)
    ((double *)z->data)[k] = P[k][2];
  return mw;
}

static inline int cmp3(const void *x, const void *y)
{
  const double *p = x, *q = y;
  for (int k = 0; k < 3; ++k)
    if (p[k] != q[k])
      return p[k] < q[k] ? -1 : 1;
  return 0;
}

static inline int64_t duplicate_positions(const sv_surface *s)
{
  double *p = malloc(sizeof *p * 3 * (size_t)s->nverts);
  memcpy(p, s->xyz, sizeof *p * 3 * (size_t)s->nverts);
  qsort(p, (size_t)s->nverts, 3 * sizeof *p, cmp3);
  int64_t dup = 0;
  for (int64_t i = 1; i < s->nverts; ++i)
    dup += cmp3(&p[3 * (i - 1)], &p[3 * i]) == 0;
  free(p);
  return dup;
}

