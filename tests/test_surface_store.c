/* Interval structures in the volume store: encoded and decoded back to the same structure (the
 * same isosurface through it); bytes that are no structure of this mesh (short, another mesh or
 * component, out of order, a cell out of range) refused with SV_ERR_CORRUPT; a surface cache with
 * a store builds one at a field's second isosurface and puts it there, and a later cache (a later
 * run) takes it instead of building; a damaged file is removed with a warning and built again;
 * indexes are listed, verified and evicted by gc with the entries, before them, and never evict a
 * volume. */
#include "supervox/gen.h"
#include "supervox/layout.h"
#include "supervox/log.h"
#include "supervox/resample.h"
#include "supervox/store.h"
#include "supervox/surface.h"

#include "test_lattice.h"
#include "test_surface_util.h"
#include "test_util.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *DIR_ = "surface_store_test";

static int same_surface(const sv_surface *a, const sv_surface *b)
{
  return a->nverts == b->nverts && a->ntris == b->ntris && !memcmp(a->tris, b->tris, sizeof *a->tris * 3 * (size_t)a->ntris) &&
         !memcmp(a->xyz, b->xyz, sizeof *a->xyz * 3 * (size_t)a->nverts);
}

static sv_store *open_store(int64_t max)
{
  sv_store_options o;
  sv_store_options_init(&o);
  o.dir = DIR_;
  o.max_bytes = max;
  sv_store *s = NULL;
  REQUIRE_OK(sv_store_open(&o, &s));
  return s;
}

/* The one surface index of the store, its path into path. */
static int only_index(sv_store *s, char *path, size_t cap)
{
  sv_store_item *items = NULL;
  int n = 0;
  REQUIRE_OK(sv_store_index_list(s, &items, &n));
  if (n == 1) {
    char hex[33];
    sv_key_hex(&items[0].key, hex);
    snprintf(path, cap, "%s/indexes/%s.svx", DIR_, hex);
  }
  const int ok = n == 1 && items[0].kind == SV_STORE_INDEX && items[0].bytes > 0;
  free(items);
  return ok;
}

/* Two isosurfaces of r through a fresh cache on s: the second through the interval structure. */
static void two_isosurfaces(const sv_mesh *m, sv_store *s, int *built, int *loaded, sv_surface *second)
{
  sv_surface_cache *c = NULL;
  REQUIRE_OK(sv_surface_cache_create(&c));
  sv_surface_cache_set_store(c, s);
  sv_surface_spec spec;
  sv_surface_spec_init(&spec);
  spec.no_normals = 1;
  REQUIRE_OK(sv_surface_spec_isosurface(&spec, "r:0.2"));
  sv_surface first;
  REQUIRE_OK(sv_surface_extract_cached(m, &spec, c, &first));
  sv_surface_free(&first);
  REQUIRE_OK(sv_surface_spec_isosurface(&spec, "r:0.3"));
  REQUIRE_OK(sv_surface_extract_cached(m, &spec, c, second));
  sv_surface_cache_counts(c, built, loaded);
  sv_surface_cache_destroy(&c);
}

int main(void)
{
  if (system("rm -rf surface_store_test") != 0)
    return 1;
  sv_mesh *m = box(20000, 0.3), *other = box(5000, 0.3);
  const sv_array *r = sv_mesh_find_array(m, "r", SV_POINT_DATA);
  const double iso = 0.3;
  sv_surface scan;
  REQUIRE_OK(sv_isosurface(m, r, -1, &iso, 1, NULL, &scan));

  /* encoded and back: the same isosurface through it */
  sv_intervals *iv = NULL, *back = NULL;
  REQUIRE_OK(sv_intervals_build(m, r, -1, &iv));
  void *bytes = NULL;
  size_t n = 0;
  REQUIRE_OK(sv_intervals_encode(iv, &bytes, &n));
  REQUIRE_OK(sv_intervals_decode(m, r, -1, bytes, n, &back));
  sv_surface s;
  REQUIRE_OK(sv_isosurface_indexed(m, r, -1, back, &iso, 1, NULL, &s));
  CHECK(same_surface(&scan, &s) && sv_intervals_bytes(back) == sv_intervals_bytes(iv),
        "decoded: %lld triangles (scan %lld)", (long long)s.ntris, (long long)scan.ntris);
  sv_surface_free(&s);
  sv_intervals_destroy(&back);

  /* what is no structure of this mesh */
  unsigned char *bad = malloc(n);
  enum { HEADER = 64 }; /* magic, 5 counts, 2 values; then the low ends, the high ends, the cells */
  CHECK(sv_intervals_decode(m, r, -1, bytes, 40, &back) == SV_ERR_CORRUPT && !back, "a short one: %s", sv_last_error());
  CHECK(sv_intervals_decode(m, r, -1, bytes, n - 4, &back) == SV_ERR_CORRUPT && strstr(sv_last_error(), "size"),
        "a cut one: %s", sv_last_error());
  CHECK(sv_intervals_decode(other, sv_mesh_find_array(other, "r", SV_POINT_DATA), -1, bytes, n, &back) == SV_ERR_CORRUPT && strstr(sv_last_error(), "not this mesh"),
        "another mesh's: %s", sv_last_error());
  CHECK(sv_intervals_decode(m, r, 0, bytes, n, &back) == SV_ERR_CORRUPT && strstr(sv_last_error(), "component"),
        "another component's: %s", sv_last_error());
  memcpy(bad, bytes, n);
  bad[0] ^= 1;
  CHECK(sv_intervals_decode(m, r, -1, bad, n, &back) == SV_ERR_CORRUPT, "another magic: %s", sv_last_error());
  /* the first low end made larger than the others: out of order */
  memcpy(bad, bytes, n);
  const float huge = 1e30f;
  memcpy(bad + HEADER, &huge, sizeof huge);
  CHECK(sv_intervals_decode(m, r, -1, bad, n, &back) == SV_ERR_CORRUPT && strstr(sv_last_error(), "out of order"),
        "out of order: %s", sv_last_error());
  memcpy(bad, bytes, n); /* the first cell id (after both ends) past the mesh's cells */
  const int64_t far = m->ncells + 5, count = (int64_t)((n - HEADER) / 16);
  memcpy(bad + HEADER + 8 * (size_t)count, &far, sizeof far);
  CHECK(sv_intervals_decode(m, r, -1, bad, n, &back) == SV_ERR_CORRUPT && strstr(sv_last_error(), "no cell"),
        "a cell out of range: %s", sv_last_error());
  /* bytes well formed but not this field's structure: ranges moved, cells left out; a header's
   * field range is not trusted (recomputed: the same surface) */
  memcpy(bad, bytes, n);
  for (int64_t i = 0; i < count; ++i) { /* every range moved up by 1: still in order */
    float x;
    memcpy(&x, bad + HEADER + 4 * (size_t)i, 4), x += 1, memcpy(bad + HEADER + 4 * (size_t)i, &x, 4);
    memcpy(&x, bad + HEADER + 4 * (size_t)(count + i), 4), x += 1, memcpy(bad + HEADER + 4 * (size_t)(count + i), &x, 4);
  }
  CHECK(sv_intervals_decode(m, r, -1, bad, n, &back) == SV_ERR_CORRUPT && strstr(sv_last_error(), "not the field's"),
        "ranges moved: %s", sv_last_error());
  {
    const int64_t half = count / 2; /* the first half of the cells alone, in the format */
    const size_t hn = HEADER + (size_t)half * 16;
    unsigned char *h = malloc(hn);
    memcpy(h, bytes, HEADER);
    memcpy(h + 24, &half, 8); /* the header's count: after the magic, ncells and npoints */
    memcpy(h + HEADER, (unsigned char *)bytes + HEADER, 4 * (size_t)half);
    memcpy(h + HEADER + 4 * (size_t)half, (unsigned char *)bytes + HEADER + 4 * (size_t)count, 4 * (size_t)half);
    memcpy(h + HEADER + 8 * (size_t)half, (unsigned char *)bytes + HEADER + 8 * (size_t)count, 8 * (size_t)half);
    CHECK(sv_intervals_decode(m, r, -1, h, hn, &back) == SV_ERR_CORRUPT && strstr(sv_last_error(), "not the field's"),
          "half the cells: %s", sv_last_error());
    free(h);
  }
  memcpy(bad, bytes, n);
  const double wrong[2] = {-1e11, 1e11};
  memcpy(bad + 48, wrong, sizeof wrong); /* the field's range, after the counts and the component */
  REQUIRE_OK(sv_intervals_decode(m, r, -1, bad, n, &back));
  REQUIRE_OK(sv_isosurface_indexed(m, r, -1, back, &iso, 1, NULL, &s));
  CHECK(same_surface(&scan, &s), "a header's field range ignored: %lld triangles (%lld)", (long long)s.ntris,
        (long long)scan.ntris);
  sv_surface_free(&s);
  sv_intervals_destroy(&back);
  free(bad);
  free(bytes);
  sv_intervals_destroy(&iv);

  /* a run builds one at its second isosurface and keeps it; a later run takes it */
  sv_store *st = open_store(0);
  int built = 0, loaded = 0;
  char path[4096] = "";
  two_isosurfaces(m, st, &built, &loaded, &s);
  CHECK(built == 1 && loaded == 0 && same_surface(&scan, &s) && only_index(st, path, sizeof path),
        "the first run: built %d, loaded %d, one index %d", built, loaded, only_index(st, path, sizeof path));
  sv_surface_free(&s);
  two_isosurfaces(m, st, &built, &loaded, &s);
  CHECK(built == 0 && loaded == 1 && same_surface(&scan, &s), "a later run: built %d, loaded %d", built, loaded);
  sv_surface_free(&s);
  CHECK(sv_store_index_verify(st, &(sv_key){{0}}) != SV_OK, "no such index verified");
  sv_store_item *items = NULL;
  int ni = 0;
  REQUIRE_OK(sv_store_index_list(st, &items, &ni));
  CHECK(ni == 1 && sv_store_index_verify(st, &items[0].key) == SV_OK, "the index verified");

  /* another mesh's cells: another key, nothing taken */
  two_isosurfaces(other, st, &built, &loaded, &s);
  CHECK(built == 1 && loaded == 0, "another mesh: built %d, loaded %d", built, loaded);
  sv_surface_free(&s);

  /* damaged on disk: removed with a warning, built again, the same surface */
  FILE *f = fopen(path, "r+b");
  CHECK(f != NULL, "%s opened", path);
  if (f) {
    fseek(f, 100, SEEK_SET);
    fputc(0x5a, f);
    fclose(f);
  }
  CHECK(sv_store_index_verify(st, &items[0].key) == SV_ERR_CORRUPT && strstr(sv_last_error(), "checksum"),
        "a damaged index: %s", sv_last_error());
  two_isosurfaces(m, st, &built, &loaded, &s);
  CHECK(built == 1 && loaded == 0 && same_surface(&scan, &s) && sv_store_index_verify(st, &items[0].key) == SV_OK,
        "after damage: built %d, loaded %d, rewritten %d", built, loaded, sv_store_index_verify(st, &items[0].key) == SV_OK);
  sv_surface_free(&s);
  free(items);

  /* evicted with the entries: gc to nothing removes both indexes */
  int removed = 0;
  int64_t freed = 0;
  REQUIRE_OK(sv_store_gc(st, 0, &removed, &freed));
  REQUIRE_OK(sv_store_index_list(st, &items, &ni));
  CHECK(removed == 2 && freed > 0 && ni == 0, "gc: %d removed, %lld bytes, %d left", removed, (long long)freed, ni);
  free(items);
  sv_store_close(&st);

  /* volumes first: under a limit that holds a volume but not also the index, the index is not
   * kept (the volume stays); gc takes indexes before volumes */
  {
    sv_layout *l = unit_layout(2, 24); /* the box's cube */
    sv_field fld = {"r", -1, -1};
    sv_resample_map *map = NULL;
    sv_volume *v = NULL;
    REQUIRE_OK(sv_resample_first(m, l, NULL, 0, &fld, &map, &v));
    REQUIRE_OK(sv_volume_build_trees(v, 8, 0.0f));
    sv_resample_map_destroy(&map);
    const sv_key vkey = {{1, 2, 3}};
    if (system("rm -rf surface_store_test") != 0)
      return 1;
    st = open_store(0);
    REQUIRE_OK(sv_store_put(st, &vkey, v, "box", 0));
    sv_store_item *vols = NULL;
    int nvol = 0;
    REQUIRE_OK(sv_store_list(st, &vols, &nvol));
    const int64_t vbytes = nvol == 1 ? vols[0].bytes : 0;
    free(vols);
    sv_store_close(&st);
    st = open_store(vbytes + 1000); /* room for the volume, not for an index */
    two_isosurfaces(m, st, &built, &loaded, &s);
    REQUIRE_OK(sv_store_list(st, &vols, &nvol));
    REQUIRE_OK(sv_store_index_list(st, &items, &ni));
    CHECK(built == 1 && same_surface(&scan, &s) && nvol == 1 && ni == 0,
          "a limit that holds the volume: built %d, %d volumes, %d indexes kept", built, nvol, ni);
    free(vols);
    free(items);
    sv_surface_free(&s);
    sv_store_close(&st);
    st = open_store(0); /* no limit: the index kept beside the volume; then gc to the volume's size */
    two_isosurfaces(m, st, &built, &loaded, &s);
    sv_surface_free(&s);
    REQUIRE_OK(sv_store_gc(st, vbytes, &removed, &freed));
    REQUIRE_OK(sv_store_list(st, &vols, &nvol));
    REQUIRE_OK(sv_store_index_list(st, &items, &ni));
    CHECK(removed == 1 && nvol == 1 && ni == 0, "gc to the volume's size: %d removed, %d volumes, %d indexes", removed,
          nvol, ni);
    free(vols);
    free(items);
    sv_store_close(&st);
    sv_volume_destroy(&v);
    sv_layout_destroy(&l);
  }

  sv_surface_free(&scan);
  sv_mesh_destroy(&m);
  sv_mesh_destroy(&other);
  TEST_END();
}
