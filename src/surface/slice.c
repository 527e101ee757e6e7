/* Cross-sections: planes, spheres and cylinders as the zero sets of implicit functions of the
 * position, contoured on the cells like an isosurface (supervox/surface.h). */
#include "supervox/surface.h"

#include "core/alloc.h"
#include "surface/surface_impl.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

sv_status sv_isovalues_parse(const char *text, char *name, size_t cap, double *values, int max, int *n)
{
  *n = 0;
  const char *colon = text ? strrchr(text, ':') : NULL;
  SV_CHECK(colon && colon != text && (size_t)(colon - text) < cap, SV_ERR_ARG,
           "isosurface '%s' is not FIELD:V1,V2,... (a field's name, a colon, values)", text ? text : "");
  snprintf(name, cap, "%.*s", (int)(colon - text), text);
  for (const char *s = colon + 1;;) {
    char *end;
    const double v = strtod(s, &end);
    SV_CHECK(end != s && isfinite(v) && (*end == '\0' || *end == ','), SV_ERR_ARG,
             "isosurface '%s' is not FIELD:V1,V2,... (finite values)", text);
    SV_CHECK(*n < max, SV_ERR_ARG, "isosurface '%s': more than %d values", text, max);
    values[(*n)++] = v;
    if (*end == '\0')
      return SV_OK;
    s = end + 1;
  }
}

sv_status sv_slice_parse(const char *text, sv_slice_kind *kind, double p[7])
{
  static const struct {
    const char *name;
    sv_slice_kind kind;
    int n;
    const char *form;
  } kinds[] = {{"plane", SV_SLICE_PLANE, 6, "plane:ox,oy,oz,nx,ny,nz"},
               {"sphere", SV_SLICE_SPHERE, 4, "sphere:cx,cy,cz,r"},
               {"cylinder", SV_SLICE_CYLINDER, 7, "cylinder:px,py,pz,ax,ay,az,r"}};
  SV_CHECK(text, SV_ERR_ARG, "a slice needs a description");
  const char *colon = strchr(text, ':');
  for (size_t i = 0; colon && i < sizeof kinds / sizeof kinds[0]; ++i) {
    if (strlen(kinds[i].name) != (size_t)(colon - text) || strncmp(text, kinds[i].name, (size_t)(colon - text)))
      continue;
    const char *s = colon + 1;
    for (int k = 0; k < kinds[i].n; ++k) {
      char *end;
      p[k] = strtod(s, &end);
      SV_CHECK(end != s && isfinite(p[k]) && (k + 1 == kinds[i].n ? *end == '\0' : *end == ','), SV_ERR_ARG,
               "slice '%s' is not %s (finite numbers)", text, kinds[i].form);
      s = end + 1;
    }
    *kind = kinds[i].kind;
    const double *d = &p[3];
    SV_CHECK(kinds[i].kind == SV_SLICE_SPHERE || d[0] != 0 || d[1] != 0 || d[2] != 0, SV_ERR_ARG,
             "slice '%s': the %s is zero", text, kinds[i].kind == SV_SLICE_PLANE ? "normal" : "axis");
    SV_CHECK(kinds[i].kind == SV_SLICE_PLANE || p[kinds[i].n - 1] > 0, SV_ERR_ARG, "slice '%s': the radius is not above 0",
             text);
    return SV_OK;
  }
  return sv_error(SV_ERR_ARG, "slice '%s' is none of plane:ox,oy,oz,nx,ny,nz, sphere:cx,cy,cz,r, cylinder:px,py,pz,ax,ay,az,r",
                  text);
}

/* The implicit function at x: zero on the slice. */
static double implicit(sv_slice_kind kind, const double p[7], const double x[3])
{
  const double d[3] = {x[0] - p[0], x[1] - p[1], x[2] - p[2]};
  switch (kind) {
  case SV_SLICE_PLANE: { /* the normal scaled by its largest part first: no overflow, no underflow */
    const double big = fmax(fabs(p[3]), fmax(fabs(p[4]), fabs(p[5])));
    const double n[3] = {p[3] / big, p[4] / big, p[5] / big}, len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    return (d[0] * n[0] + d[1] * n[1] + d[2] * n[2]) / len;
  }
  case SV_SLICE_SPHERE:
    return sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) - p[3];
  default: { /* the distance to the axis, less the radius */
    const double big = fmax(fabs(p[3]), fmax(fabs(p[4]), fabs(p[5])));
    const double s[3] = {p[3] / big, p[4] / big, p[5] / big}, len = sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
    const double a[3] = {s[0] / len, s[1] / len, s[2] / len}, along = d[0] * a[0] + d[1] * a[1] + d[2] * a[2];
    const double r[3] = {d[0] - along * a[0], d[1] - along * a[1], d[2] - along * a[2]};
    return sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]) - p[6];
  }
  }
}

/* The unit gradient of the implicit function at x: the slice's normal, exactly. */
static void implicit_normal(sv_slice_kind kind, const double p[7], const double x[3], double n[3])
{
  const double big = fmax(fabs(p[3]), fmax(fabs(p[4]), fabs(p[5])));
  const double dir[3] = {p[3] / big, p[4] / big, p[5] / big}, dl = sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
  double d[3] = {x[0] - p[0], x[1] - p[1], x[2] - p[2]};
  if (kind == SV_SLICE_PLANE) {
    for (int k = 0; k < 3; ++k)
      n[k] = dir[k] / dl;
    return;
  }
  if (kind == SV_SLICE_CYLINDER) { /* away from the axis */
    const double along = (d[0] * dir[0] + d[1] * dir[1] + d[2] * dir[2]) / (dl * dl);
    for (int k = 0; k < 3; ++k)
      d[k] -= along * dir[k];
  }
  const double len = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  for (int k = 0; k < 3; ++k) /* on the centre or the axis itself: some unit vector */
    n[k] = len > 0 ? d[k] / len : k == 2;
}

/* The diagonal of the box of m's points: the scale a node must be within 1e-12 of a slice to be on it. */
static double mesh_scale(const sv_mesh *m)
{
  double x0 = INFINITY, y0 = INFINITY, z0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY, z1 = -INFINITY;
#pragma omp parallel for schedule(static) reduction(min : x0, y0, z0) reduction(max : x1, y1, z1)
  for (int64_t i = 0; i < m->npoints; ++i) {
    const double *p = &m->points[3 * i];
    x0 = p[0] < x0 ? p[0] : x0, x1 = p[0] > x1 ? p[0] : x1;
    y0 = p[1] < y0 ? p[1] : y0, y1 = p[1] > y1 ? p[1] : y1;
    z0 = p[2] < z0 ? p[2] : z0, z1 = p[2] > z1 ? p[2] : z1;
  }
  const double d = sqrt((x1 - x0) * (x1 - x0) + (y1 - y0) * (y1 - y0) + (z1 - z0) * (z1 - z0));
  return isfinite(d) ? d : 0;
}

/* The slice through the marked cells with f the implicit function at the points: the cells whose
 * corners it spans, contoured at 0, with the shape's own normals. */
static sv_status slice_cells(const sv_mesh *m, sv_slice_kind kind, const double p[7], double scale, double *f,
                             uint8_t *marks, const sv_array *color, sv_surface *out)
{
  const double zero = 0, snap = 1e-12 * scale;
#pragma omp parallel for schedule(static)
  for (int64_t i = 0; i < m->npoints; ++i)
    f[i] = implicit(kind, p, &m->points[3 * i]);
#pragma omp parallel for schedule(static)
  for (int64_t c = 0; c < m->ncells; ++c) {
    double lo, hi;
    marks[c] = marks[c] && surface_cell_range(m, f, c, &lo, &hi) && surface_spans(lo, hi, &zero, &snap, 1);
  }
  int64_t *cells = NULL, kept = 0;
  SV_CALL(surface_marked(marks, m->ncells, &cells, &kept));
  sv_status st = surface_contour(m, f, &zero, &snap, 1, cells, kept, color, out);
  free(cells);
  SV_CALL(st);
  st = SV_ALLOC(out->normal, 3 * (size_t)out->nverts + 1, "vertex normals");
  if (st == SV_OK) {
#pragma omp parallel for schedule(static)
    for (int64_t i = 0; i < out->nverts; ++i) /* the shape's own: no gradient to estimate */
      implicit_normal(kind, p, &out->xyz[3 * i], &out->normal[3 * i]);
  }
  if (st != SV_OK)
    sv_surface_free(out);
  return st;
}

sv_status sv_slice(const sv_mesh *m, sv_slice_kind kind, const double p[7], const sv_array *color, sv_surface *out)
{
  memset(out, 0, sizeof *out);
  SV_CHECK(!color || (color->assoc == SV_POINT_DATA && color->ntuples == m->npoints), SV_ERR_ARG,
           "a surface is coloured by a point array");
  double *f = NULL;
  uint8_t *marks = NULL;
  SV_CALL(SV_ALLOC(f, (size_t)(m->npoints ? m->npoints : 1), "slice function"));
  sv_status st = SV_ALLOC(marks, (size_t)m->ncells + 1, "cell marks");
  if (st == SV_OK) { /* every visible, non-ghost cell */
    const uint8_t *ghosts = sv_mesh_cell_ghosts(m);
#pragma omp parallel for schedule(static)
    for (int64_t c = 0; c < m->ncells; ++c)
      marks[c] = !(ghosts && (ghosts[c] & (SV_GHOST_DUPLICATE_CELL | SV_GHOST_HIDDEN_CELL)));
    st = slice_cells(m, kind, p, mesh_scale(m), f, marks, color, out);
  }
  free(marks);
  free(f);
  return st;
}
