/* Surfaces by request: which arrays they read, cell fields through their point average, normals. */
#include "supervox/surface.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void sv_surface_spec_init(sv_surface_spec *spec)
{
  memset(spec, 0, sizeof *spec);
  spec->component = -1;
}

sv_status sv_surface_spec_isosurface(sv_surface_spec *spec, const char *text)
{
  spec->kind = SV_SURFACE_ISOSURFACE;
  return sv_isovalues_parse(text, spec->field, sizeof spec->field, spec->values, SV_SURFACE_MAX_VALUES,
                            &spec->nvalues);
}

sv_status sv_surface_spec_slice(sv_surface_spec *spec, const char *text)
{
  spec->kind = SV_SURFACE_SLICE;
  return sv_slice_parse(text, &spec->slice, spec->shape);
}

int sv_surface_spec_arrays(const sv_surface_spec *spec, const char **names)
{
  int n = 0;
  if (spec->kind == SV_SURFACE_ISOSURFACE)
    names[n++] = spec->field;
  if (spec->color_by[0] && !(n && !strcmp(names[0], spec->color_by)))
    names[n++] = spec->color_by;
  return n;
}

/* Point array name of m, or the point average of its cell array of that name, added to the
 * shallow copy tmp of m (its own list of arrays; the caller's mesh is left as it is). */
static sv_status point_array(const sv_mesh *m, sv_mesh *tmp, const char *name, const char *avg, sv_array **out)
{
  SV_CALL(sv_mesh_get_array(m, name, -1, out));
  if ((*out)->assoc == SV_POINT_DATA)
    return SV_OK;
  return sv_mesh_point_average(tmp, *out, avg, out);
}

static sv_status extract(const sv_mesh *m, sv_mesh *tmp, const sv_surface_spec *spec, sv_surface *out)
{
  sv_array *f = NULL, *c = NULL;
  if (spec->kind == SV_SURFACE_ISOSURFACE)
    SV_CALL(point_array(m, tmp, spec->field, " (contoured point average)", &f));
  if (spec->color_by[0])
    SV_CALL(point_array(m, tmp, spec->color_by, " (colour point average)", &c));
  switch (spec->kind) {
  case SV_SURFACE_ISOSURFACE:
    SV_CALL(sv_isosurface(m, f, spec->component, spec->values, spec->nvalues, c, out));
    return spec->no_normals ? SV_OK : sv_surface_normals(m, f, spec->component, out);
  case SV_SURFACE_SLICE:
    return sv_slice(m, spec->slice, spec->shape, c, out);
  case SV_SURFACE_BOUNDARY:
    return sv_boundary_surface(m, spec->planes, spec->nplanes, c, out);
  }
  return sv_error(SV_ERR_ARG, "no such surface kind (%d)", (int)spec->kind);
}

sv_status sv_surface_extract(const sv_mesh *m, const sv_surface_spec *spec, sv_surface *out)
{
  memset(out, 0, sizeof *out);
  sv_mesh tmp = *m; /* the same cells and arrays; averages go on its own list */
  tmp.arrays = malloc(sizeof(sv_array *) * (size_t)(m->narrays + 1));
  SV_CHECK(tmp.arrays, SV_ERR_NOMEM, "out of memory for a mesh's array list");
  memcpy(tmp.arrays, m->arrays, sizeof(sv_array *) * (size_t)m->narrays);
  const sv_status st = extract(m, &tmp, spec, out);
  if (st != SV_OK)
    sv_surface_free(out);
  sv_mesh_remove_array(&tmp, " (contoured point average)", SV_POINT_DATA);
  sv_mesh_remove_array(&tmp, " (colour point average)", SV_POINT_DATA);
  free(tmp.arrays);
  return st;
}
