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

sv_status sv_surface_extract(const sv_mesh *m, const sv_surface_spec *spec, sv_surface *out)
{
  return sv_surface_extract_cached(m, spec, NULL, out);
}

/* ---- structures kept for the next surfaces of the same mesh ---- */

enum { CACHE_FIELDS = 8 };
struct sv_surface_cache {
  struct {
    char field[256];
    int comp, uses;
    sv_intervals *iv;
  } fields[CACHE_FIELDS];
  int nfields;
  sv_cell_bins *bins;
  int slices;
};

sv_status sv_surface_cache_create(sv_surface_cache **out)
{
  *out = calloc(1, sizeof **out);
  SV_CHECK(*out, SV_ERR_NOMEM, "out of memory for a surface cache");
  return SV_OK;
}

void sv_surface_cache_clear(sv_surface_cache *c)
{
  if (!c)
    return;
  for (int i = 0; i < c->nfields; ++i)
    sv_intervals_destroy(&c->fields[i].iv);
  sv_cell_bins_destroy(&c->bins);
  memset(c, 0, sizeof *c);
}

void sv_surface_cache_destroy(sv_surface_cache **c)
{
  if (!c || !*c)
    return;
  sv_surface_cache_clear(*c);
  free(*c);
  *c = NULL;
}

/* The interval structure of (name, comp) of f, built the second time it is asked for. */
static sv_status field_intervals(sv_surface_cache *c, const sv_mesh *m, const sv_array *f, const char *name, int comp,
                                 const sv_intervals **out)
{
  *out = NULL;
  int i = 0;
  while (i < c->nfields && !(c->fields[i].comp == comp && !strcmp(c->fields[i].field, name)))
    ++i;
  if (i == c->nfields) {
    if (c->nfields == CACHE_FIELDS) { /* the oldest goes */
      sv_intervals_destroy(&c->fields[0].iv);
      memmove(&c->fields[0], &c->fields[1], sizeof c->fields[0] * (CACHE_FIELDS - 1));
      i = --c->nfields;
    }
    memset(&c->fields[i], 0, sizeof c->fields[i]);
    snprintf(c->fields[i].field, sizeof c->fields[i].field, "%s", name);
    c->fields[i].comp = comp;
    ++c->nfields;
  }
  if (!c->fields[i].iv && c->fields[i].uses++ >= 1)
    SV_CALL(sv_intervals_build(m, f, comp, &c->fields[i].iv));
  *out = c->fields[i].iv;
  return SV_OK;
}

static sv_status extract_cached(const sv_mesh *m, sv_mesh *tmp, const sv_surface_spec *spec, sv_surface_cache *cache,
                                sv_surface *out)
{
  sv_array *f = NULL, *c = NULL;
  if (spec->kind == SV_SURFACE_ISOSURFACE)
    SV_CALL(point_array(m, tmp, spec->field, " (contoured point average)", &f));
  if (spec->color_by[0])
    SV_CALL(point_array(m, tmp, spec->color_by, " (colour point average)", &c));
  if (spec->kind == SV_SURFACE_ISOSURFACE) {
    const sv_intervals *iv = NULL;
    if (cache)
      SV_CALL(field_intervals(cache, m, f, spec->field, spec->component, &iv));
    SV_CALL(sv_isosurface_indexed(m, f, spec->component, iv, spec->values, spec->nvalues, c, out));
    return spec->no_normals ? SV_OK : sv_surface_normals(m, f, spec->component, out);
  }
  if (spec->kind == SV_SURFACE_SLICE) {
    if (cache && !cache->bins && cache->slices++ >= 1) /* the second slice of these cells */
      SV_CALL(sv_cell_bins_build(m, &cache->bins));
    return sv_slice_indexed(m, cache ? cache->bins : NULL, spec->slice, spec->shape, c, out);
  }
  return sv_boundary_surface(m, spec->planes, spec->nplanes, c, out);
}

sv_status sv_surface_extract_cached(const sv_mesh *m, const sv_surface_spec *spec, sv_surface_cache *cache,
                                    sv_surface *out)
{
  memset(out, 0, sizeof *out);
  sv_mesh tmp = *m; /* the same cells and arrays; averages go on its own list */
  tmp.arrays = malloc(sizeof(sv_array *) * (size_t)(m->narrays + 1));
  SV_CHECK(tmp.arrays, SV_ERR_NOMEM, "out of memory for a mesh's array list");
  memcpy(tmp.arrays, m->arrays, sizeof(sv_array *) * (size_t)m->narrays);
  const sv_status st = extract_cached(m, &tmp, spec, cache, out);
  if (st != SV_OK)
    sv_surface_free(out);
  sv_mesh_remove_array(&tmp, " (contoured point average)", SV_POINT_DATA);
  sv_mesh_remove_array(&tmp, " (colour point average)", SV_POINT_DATA);
  free(tmp.arrays);
  return st;
}
