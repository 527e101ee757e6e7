/* What the slices share (private to the surface module). A slice's shape is the zero set of a
 * distance-like function of the position: the plane's signed distance, a sphere's or a
 * cylinder's distance less its radius. Each is 1-Lipschitz, so a box whose centre is farther
 * from the zero set than its half-diagonal holds none of it. */
#pragma once

#include "supervox/surface.h"

#include <math.h>

typedef struct slice_shape {
  sv_slice_kind kind;
  double o[3]; /* the plane's point, the sphere's centre, a point on the cylinder's axis */
  double u[3]; /* the plane's unit normal, the cylinder's unit axis */
  double r;    /* the radius */
} slice_shape;

/* The shape of sv_slice's (kind, p): its direction scaled by its largest part first (no overflow,
 * no underflow), then made unit length. */
static inline slice_shape slice_shape_of(sv_slice_kind kind, const double p[7])
{
  slice_shape s = {kind, {p[0], p[1], p[2]}, {0, 0, 1}, kind == SV_SLICE_SPHERE ? p[3] : p[6]};
  if (kind != SV_SLICE_SPHERE) {
    const double big = fmax(fabs(p[3]), fmax(fabs(p[4]), fabs(p[5])));
    const double d[3] = {p[3] / big, p[4] / big, p[5] / big}, len = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    for (int k = 0; k < 3; ++k)
      s.u[k] = d[k] / len;
  }
  return s;
}

/* The function at x: zero on the slice, below it inside (behind the plane's normal). */
static inline double slice_value(const slice_shape *s, const double x[3])
{
  double d[3] = {x[0] - s->o[0], x[1] - s->o[1], x[2] - s->o[2]};
  const double along = d[0] * s->u[0] + d[1] * s->u[1] + d[2] * s->u[2];
  if (s->kind == SV_SLICE_PLANE)
    return along;
  if (s->kind == SV_SLICE_CYLINDER)
    for (int k = 0; k < 3; ++k)
      d[k] -= along * s->u[k];
  return sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) - s->r;
}

/* The function's unit gradient at x: the slice's normal, exactly (on a sphere's centre or a
 * cylinder's axis: some unit vector). */
static inline void slice_normal(const slice_shape *s, const double x[3], double n[3])
{
  if (s->kind == SV_SLICE_PLANE) {
    n[0] = s->u[0], n[1] = s->u[1], n[2] = s->u[2];
    return;
  }
  double d[3] = {x[0] - s->o[0], x[1] - s->o[1], x[2] - s->o[2]};
  if (s->kind == SV_SLICE_CYLINDER) {
    const double along = d[0] * s->u[0] + d[1] * s->u[1] + d[2] * s->u[2];
    for (int k = 0; k < 3; ++k)
      d[k] -= along * s->u[k];
  }
  const double len = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  for (int k = 0; k < 3; ++k)
    n[k] = len > 0 ? d[k] / len : k == 2;
}

/* Whether the box [lo, hi] may hold a point within margin of the slice. */
static inline int slice_meets_box_d(const slice_shape *s, const double lo[3], const double hi[3], double margin)
{
  const double c[3] = {0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])};
  const double e[3] = {0.5 * (hi[0] - lo[0]), 0.5 * (hi[1] - lo[1]), 0.5 * (hi[2] - lo[2])};
  const double f = slice_value(s, c);
  if (s->kind == SV_SLICE_PLANE) /* the box's exact reach along the normal */
    return fabs(f) <= fabs(s->u[0]) * e[0] + fabs(s->u[1]) * e[1] + fabs(s->u[2]) * e[2] + margin;
  return fabs(f) <= sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]) + margin;
}

/* slice_polygons.c: the slice through cells[0..n) (increasing), in cell order, the same on any
 * thread count; out->cells_visited counts the cells whose corners span it. */
sv_status slice_cut(const sv_mesh *m, const slice_shape *s, double snap, const int64_t *cells, int64_t n,
                    const sv_array *color, sv_surface *out);

/* cell_bins.c: the box of m's finite coordinates into lo, hi and its diagonal (0 for a point, or a
 * box whose extent overflows): the scale both ways of slicing snap by; whether b was built on
 * m's cells; its scale; the cells whose boxes the slice may meet (within margin), increasing,
 * into *cells (malloc'ed). */
double slice_points_box(const sv_mesh *m, double lo[3], double hi[3]);
int cell_bins_fit(const sv_cell_bins *b, const sv_mesh *m);
double cell_bins_scale(const sv_cell_bins *b);
sv_status cell_bins_candidates(const sv_cell_bins *b, const slice_shape *s, double margin, int64_t **cells, int64_t *n);
