/* Surfaces by request: which arrays they read, cell fields through their point average, normals. */
#include "supervox/surface.h"

#include "supervox/log.h"
#include "supervox/store.h"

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
  sv_store *store; /* NULL: none; a reference */
  sv_key mesh;     /* the mesh's content hash, once known */
  int have_mesh;
  int built, loaded; /* interval structures so far */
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
  sv_store *store = c->store;
  const int built = c->built, loaded = c->loaded;
  memset(c, 0, sizeof *c);
  c->store = store, c->built = built, c->loaded = loaded;
}

void sv_surface_cache_counts(const sv_surface_cache *c, int *built, int *loaded)
{
  *built = c ? c->built : 0;
  *loaded = c ? c->loaded : 0;
}

void sv_surface_cache_set_store(sv_surface_cache *c, sv_store *store)
{
  if (c->store == store)
    return;
  sv_store_close(&c->store);
  c->store = store ? sv_store_retain(store) : NULL;
}

void sv_surface_cache_destroy(sv_surface_cache **c)
{
  if (!c || !*c)
    return;
  sv_surface_cache_clear(*c);
  sv_store_close(&(*c)->store);
  free(*c);
  *c = NULL;
}

/* The key of the interval structure of f (component comp) of m in c's store. */
static void intervals_key(sv_surface_cache *c, const sv_mesh *m, const sv_array *f, int comp, sv_key *key)
{
  if (!c->have_mesh) { /* one pass over the mesh, once for these cells */
    sv_hash_mesh(m, &c->mesh);
    c->have_mesh = 1;
  }
  sv_key field;
  sv_hash_array(f, &field);
  sv_surface_index_key(SV_INTERVALS_KIND, &c->mesh, &field, comp, key);
}

/* The store's interval structure of f, if it has one fit for m (a damaged one removed). */
static sv_intervals *stored_intervals(sv_surface_cache *c, const sv_mesh *m, const sv_array *f, int comp)
{
  sv_key key;
  intervals_key(c, m, f, comp, &key);
  void *bytes = NULL;
  size_t n = 0;
  sv_intervals *iv = NULL;
  if (sv_store_index_get(c->store, &key, &bytes, &n) == SV_OK && sv_intervals_decode(m, f, comp, bytes, n, &iv) != SV_OK) {
    char hex[33];
    sv_key_hex(&key, hex);
    SV_WARN("%s/indexes/%s.svx: %s (removed)", sv_store_dir(c->store), hex, sv_last_error());
    sv_store_index_remove(c->store, &key);
  }
  free(bytes);
  sv_error_clear();
  return iv;
}

/* iv into c's store; a failure is a warning (the surface is right without it). */
static void store_intervals(sv_surface_cache *c, const sv_mesh *m, const sv_array *f, int comp, const sv_intervals *iv)
{
  sv_key key;
  intervals_key(c, m, f, comp, &key);
  void *bytes = NULL;
  size_t n = 0;
  if (sv_intervals_encode(iv, &bytes, &n) != SV_OK || sv_store_index_put(c->store, &key, bytes, n) != SV_OK)
    SV_WARN("the interval structure of '%s' not kept in the store: %s", f->name, sv_last_error());
  free(bytes);
  sv_error_clear();
}

/* The interval structure of (name, comp) of f from the second time it is asked for: the store's
 * when it has one, else built (and put in the store). */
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
  /* the first isosurface looks at every cell (faster than reading the structure back); from the
   * second on, the store's or one built (and stored) */
  if (!c->fields[i].iv && c->fields[i].uses++ >= 1) {
    if (c->store)
      c->fields[i].iv = stored_intervals(c, m, f, comp);
    c->loaded += c->fields[i].iv != NULL;
    if (!c->fields[i].iv) {
      SV_CALL(sv_intervals_build(m, f, comp, &c->fields[i].iv));
      ++c->built;
      if (c->store)
        store_intervals(c, m, f, comp, c->fields[i].iv);
    }
  }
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
