/* Cross-sections: planes, spheres and cylinders as the zero sets of functions of the position,
 * cut through the cells that span them (supervox/surface.h): found by looking at every cell, or
 * through a grid of bins over the cells. */
#include "supervox/surface.h"

#include "core/alloc.h"
#include "surface/slice_impl.h"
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

/* marks[c] for every visible, non-ghost cell whose corners span the slice, by looking at all. */
static sv_status scan_cells(const sv_mesh *m, const slice_shape *s, double snap, uint8_t *marks)
{
  double *f = NULL;
  SV_CALL(SV_ALLOC(f, (size_t)(m->npoints ? m->npoints : 1), "slice function"));
#pragma omp parallel for schedule(static)
  for (int64_t i = 0; i < m->npoints; ++i)
    f[i] = slice_value(s, &m->points[3 * i]);
  const uint8_t *ghosts = sv_mesh_cell_ghosts(m);
  const double zero = 0;
#pragma omp parallel for schedule(static)
  for (int64_t c = 0; c < m->ncells; ++c) {
    double lo, hi;
    marks[c] = !(ghosts && (ghosts[c] & (SV_GHOST_DUPLICATE_CELL | SV_GHOST_HIDDEN_CELL))) &&
               surface_cell_range(m, f, c, &lo, &hi) && surface_spans(lo, hi, &zero, &snap, 1);
  }
  free(f);
  return SV_OK;
}

sv_status sv_slice_indexed(const sv_mesh *m, const sv_cell_bins *bins, sv_slice_kind kind, const double p[7],
                           const sv_array *color, sv_surface *out)
{
  memset(out, 0, sizeof *out);
  SV_CHECK(!color || (color->assoc == SV_POINT_DATA && color->ntuples == m->npoints), SV_ERR_ARG,
           "a surface is coloured by a point array");
  SV_CHECK(!bins || cell_bins_fit(bins, m), SV_ERR_ARG, "cell bins built on another mesh than this one of %lld cells",
           (long long)m->ncells);
  const slice_shape s = slice_shape_of(kind, p);
  double lo[3], hi[3];
  const double snap = 1e-12 * (bins ? cell_bins_scale(bins) : slice_points_box(m, lo, hi));
  int64_t *cells = NULL, n = 0;
  sv_status st = SV_OK;
  if (bins) { /* the cells whose boxes it meets; the cut skips those that do not span it */
    st = cell_bins_candidates(bins, &s, 2 * snap, &cells, &n);
  } else {
    uint8_t *marks = NULL;
    SV_CALL(SV_ALLOC(marks, (size_t)m->ncells + 1, "cell marks"));
    st = scan_cells(m, &s, snap, marks);
    if (st == SV_OK)
      st = surface_marked(marks, m->ncells, &cells, &n);
    free(marks);
  }
  if (st == SV_OK)
    st = slice_cut(m, &s, snap, cells, n, color, out);
  free(cells);
  return st;
}

sv_status sv_slice(const sv_mesh *m, sv_slice_kind kind, const double p[7], const sv_array *color, sv_surface *out)
{
  return sv_slice_indexed(m, NULL, kind, p, color, out);
}
