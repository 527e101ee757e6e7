/* The volume store: exact round trips, keys that change with everything that determines the
 * voxels, damaged entries detected, eviction by last use, concurrent writers, a full disk. */
#include "supervox/gen.h"
#include "supervox/gradient.h"
#include "supervox/io.h"
#include "supervox/store.h"

#include "store/store_impl.h"

#include "test_util.h"

#include <xxhash.h>

#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <string.h>
#include <sys/file.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

static const char *ROOT = "store_test";

static sv_mesh *make(int64_t cells, double jitter)
{
  sv_gen_options o;
  sv_gen_options_init(&o);
  o.shape = SV_GEN_SHELL; /* a hole in the middle: inactive samples */
  o.cells = cells;
  o.jitter = jitter;
  sv_mesh *m = NULL;
  REQUIRE_OK(sv_gen_mesh(&o, 0.0, &m));
  return m;
}

static sv_layout *layout_of(const sv_mesh *m, int counts, int res)
{
  double b[6];
  sv_mesh_bounds(m, b);
  sv_layout_options o;
  sv_layout_options_init(&o);
  o.counts[0] = o.counts[1] = o.counts[2] = counts;
  o.resolution[0] = o.resolution[1] = o.resolution[2] = res;
  sv_layout *l = NULL;
  REQUIRE_OK(sv_layout_create(b, &o, &l));
  return l;
}

static sv_volume *resample(const sv_mesh *m, const sv_layout *l, const char *field, int grad)
{
  sv_field f = {field, -1, -1};
  sv_resample_map *map = NULL;
  sv_volume *v = NULL;
  REQUIRE_OK(sv_resample_first(m, l, NULL, 0, &f, &map, &v));
  if (grad)
    REQUIRE_OK(sv_volume_gradients_central(v));
  REQUIRE_OK(sv_volume_build_trees(v, 8, 0.0f));
  sv_resample_map_destroy(&map);
  return v;
}

static sv_store *open_store(const char *dir, int64_t max, int half)
{
  sv_store_options o;
  sv_store_options_init(&o);
  o.dir = dir;
  o.max_bytes = max;
  o.half = half;
  sv_store *s = NULL;
  REQUIRE_OK(sv_store_open(&o, &s));
  return s;
}

static void key_half(const sv_mesh *m, const sv_layout *l, const char *field, int comp, const char *grad, int half,
                     sv_key *k)
{
  sv_input_record rec;
  REQUIRE_OK(sv_input_record_of(m, field, &rec));
  sv_gradients g;
  REQUIRE_OK(sv_gradients_parse(grad, &g));
  sv_volume_params p = {&rec, field, comp, l, g, 8, 0.0f, half};
  sv_volume_key(&p, k);
}

static void key_of(const sv_mesh *m, const sv_layout *l, const char *field, int comp, const char *grad, sv_key *k)
{
  sv_input_record rec;
  REQUIRE_OK(sv_input_record_of(m, field, &rec));
  sv_gradients g;
  REQUIRE_OK(sv_gradients_parse(grad, &g));
  sv_volume_params p = {&rec, field, comp, l, g, 8, 0.0f, 0};
  sv_volume_key(&p, k);
}

/* Samples that differ bit for bit (NaN matches NaN), over values and gradients. */
static int64_t differing(const sv_volume *a, const sv_volume *b)
{
  if (a->nblocks != b->nblocks)
    return -1;
  int64_t n = 0;
  for (int i = 0; i < a->nblocks; ++i) {
    const int32_t *d = a->layout->sv[a->blocks[i].supervoxel].dims;
    const int64_t ns = (int64_t)d[0] * d[1] * d[2];
    for (int64_t s = 0; s < ns; ++s) {
      const float x = a->blocks[i].values[s], y = b->blocks[i].values[s];
      n += isnan(x) ? !isnan(y) : x != y;
      for (int c = 0; a->blocks[i].gradient && c < 3; ++c) {
        const float g = a->blocks[i].gradient[3 * s + c], h = b->blocks[i].gradient[3 * s + c];
        n += isnan(g) ? !isnan(h) : g != h;
      }
    }
  }
  return n;
}

static int same_trees(const sv_volume *a, const sv_volume *b)
{
  for (int i = 0; i < a->nblocks; ++i) {
    void *x = NULL, *y = NULL;
    size_t nx = 0, ny = 0;
    REQUIRE_OK(sv_bono_serialize(a->blocks[i].tree, &x, &nx));
    REQUIRE_OK(sv_bono_serialize(b->blocks[i].tree, &y, &ny));
    const int same = nx == ny && !memcmp(x, y, nx);
    free(x);
    free(y);
    if (!same)
      return 0;
  }
  return 1;
}

static void entry_path(const sv_store *s, const sv_key *k, const char *file, char *buf, size_t cap)
{
  char hex[33];
  sv_key_hex(k, hex);
  snprintf(buf, cap, "%s/entries/%s/%s", sv_store_dir(s), hex, file);
}

static int count_files(const char *dir)
{
  DIR *d = opendir(dir);
  if (!d)
    return -1;
  int n = 0;
  struct dirent *e;
  while ((e = readdir(d)) != NULL)
    n += e->d_name[0] != '.';
  closedir(d);
  return n;
}

static void roundtrip(void)
{
  sv_mesh *m = make(20000, 0.2);
  sv_layout *l = layout_of(m, 3, 40);
  sv_volume *v = resample(m, l, "smooth", 1);
  sv_store *s = open_store("store_test/a", 0, 0);
  sv_key k;
  key_of(m, l, "smooth", -1, "central", &k);
  REQUIRE_OK(sv_store_put(s, &k, v, "mesh.vtu", 1.5));
  REQUIRE_OK(sv_store_put(s, &k, v, "mesh.vtu", 1.5)); /* again: kept as it is */
  sv_store_entry *e = NULL;
  REQUIRE_OK(sv_store_open_entry(s, &k, &e));
  const sv_layout *el = sv_store_entry_layout(e);
  CHECK(el->n == l->n && el->uniform && el->global_dims[0] == 40 && el->counts[2] == 3, "layout %d", el->n);
  int64_t wrong_box = 0;
  for (int i = 0; i < l->n; ++i)
    for (int d = 0; d < 3; ++d)
      wrong_box += el->sv[i].lo[d] != l->sv[i].lo[d] || el->sv[i].hi[d] != l->sv[i].hi[d] ||
                   el->sv[i].dims[d] != l->sv[i].dims[d] || el->sv[i].offset[d] != l->sv[i].offset[d];
  CHECK(wrong_box == 0, "%lld supervoxel boxes differ", (long long)wrong_box);
  const sv_store_block_info *bi = sv_store_entry_block(e, 4);
  CHECK(bi->active == v->blocks[4].active && bi->vmin == v->blocks[4].vmin && bi->bono_nodes == v->blocks[4].tree->nnodes,
        "summary of block 4: %lld active", (long long)bi->active);
  CHECK(!strcmp(sv_store_entry_field(e), "smooth") && !strcmp(sv_store_entry_source(e), "mesh.vtu"), "provenance");
  sv_volume *w = NULL;
  REQUIRE_OK(sv_store_load(e, NULL, 0, &w));
  CHECK(differing(v, w) == 0, "%lld samples differ after the round trip", (long long)differing(v, w));
  CHECK(same_trees(v, w), "trees differ after the round trip");
  CHECK(w->active == v->active && w->range[0] == v->range[0] && w->range[1] == v->range[1], "volume stats");
  sv_volume_destroy(&w);
  /* what a box sees: supervoxels meeting it with active samples, no others */
  const double octant[6] = {el->bounds[0], 0.5 * (el->bounds[0] + el->bounds[1]) - 1.0, el->bounds[2],
                            0.5 * (el->bounds[2] + el->bounds[3]) - 1.0, el->bounds[4],
                            0.5 * (el->bounds[4] + el->bounds[5]) - 1.0};
  int *ids = NULL, nids = 0;
  REQUIRE_OK(sv_store_entry_select(e, octant, &ids, &nids));
  int64_t expect = 0;
  for (int i = 0; i < l->n; ++i)
    expect += l->sv[i].lo[0] <= octant[1] && l->sv[i].lo[1] <= octant[3] && l->sv[i].lo[2] <= octant[5] &&
              v->blocks[i].active > 0;
  CHECK(nids == expect && nids == 8, "a box meeting 8 of 27 supervoxels selects %d (expected %lld)", nids,
        (long long)expect);
  free(ids);
  /* a subset: only the supervoxels asked for */
  const int which[2] = {7, 2};
  REQUIRE_OK(sv_store_load(e, which, 2, &w));
  CHECK(w->nblocks == 2 && w->blocks[0].supervoxel == 7 && w->blocks[1].active == v->blocks[2].active, "subset load");
  sv_volume_destroy(&w);
  REQUIRE_OK(sv_store_entry_verify(e));
  sv_store_entry_close(&e);
  char tmp[PATH_MAX];
  snprintf(tmp, sizeof tmp, "%s/tmp", sv_store_dir(s));
  CHECK(count_files(tmp) == 0, "tmp/ not empty after writes");

  /* half floats: within half precision, kept apart from the full entry */
  sv_store *h = open_store("store_test/a", 0, 1);
  sv_key kh;
  key_half(m, l, "smooth", -1, "central", 1, &kh);
  CHECK(memcmp(kh.bytes, k.bytes, 16) != 0, "half floats share the key");
  REQUIRE_OK(sv_store_put(h, &kh, v, "mesh.vtu", 0));
  REQUIRE_OK(sv_store_open_entry(h, &kh, &e));
  REQUIRE_OK(sv_store_load(e, NULL, 0, &w));
  double worst = 0;
  for (int i = 0; i < v->nblocks; ++i)
    for (int64_t q = 0; q < 40 * 40 * 40 / 27; ++q) {
      const float x = v->blocks[i].values[q], y = w->blocks[i].values[q];
      if (!isnan(x))
        worst = fmax(worst, fabs(x - y));
    }
  CHECK(worst > 0 && worst <= 1.0 / 2048, "half floats: max error %g", worst);
  sv_volume_destroy(&w);
  sv_store_entry_close(&e);
  sv_store_item *items = NULL;
  int n = 0;
  REQUIRE_OK(sv_store_list(s, &items, &n));
  CHECK(n == 2, "the store lists %d entries", n);
  free(items);
  sv_store_close(&h);
  sv_store_close(&s);
  sv_volume_destroy(&v);
  sv_layout_destroy(&l);
  sv_mesh_destroy(&m);
}

static void keys(void)
{
  sv_mesh *m = make(5000, 0.1);
  sv_layout *l = layout_of(m, 2, 32), *l2 = layout_of(m, 2, 33), *l3 = layout_of(m, 4, 32);
  sv_key k0, k;
  key_of(m, l, "smooth", -1, "none", &k0);
  key_of(m, l, "smooth", -1, "none", &k);
  CHECK(!memcmp(k.bytes, k0.bytes, 16), "the same volume gets two keys");
  int same = 0;
  key_of(m, l2, "smooth", -1, "none", &k);
  same += !memcmp(k.bytes, k0.bytes, 16);
  key_of(m, l3, "smooth", -1, "none", &k);
  same += !memcmp(k.bytes, k0.bytes, 16);
  key_of(m, l, "blob", -1, "none", &k);
  same += !memcmp(k.bytes, k0.bytes, 16);
  key_of(m, l, "velocity", 0, "none", &k);
  sv_key k1;
  key_of(m, l, "velocity", 1, "none", &k1);
  same += !memcmp(k.bytes, k1.bytes, 16);
  key_of(m, l, "smooth", -1, "central", &k);
  same += !memcmp(k.bytes, k0.bytes, 16);
  CHECK(same == 0, "%d changes of layout, field, component or gradients kept the key", same);
  /* the content, not the name: one value of the field, one point of the mesh */
  sv_array *a = sv_mesh_find_array(m, "smooth", SV_POINT_DATA);
  ((double *)a->data)[17] += 1e-9;
  key_of(m, l, "smooth", -1, "none", &k);
  CHECK(memcmp(k.bytes, k0.bytes, 16) != 0, "a changed field value kept the key");
  ((double *)a->data)[17] -= 1e-9;
  m->points[3 * 5] += 1e-9;
  key_of(m, l, "smooth", -1, "none", &k);
  CHECK(memcmp(k.bytes, k0.bytes, 16) != 0, "a moved point kept the key");
  m->points[3 * 5] -= 1e-9;
  key_of(m, l, "smooth", -1, "none", &k);
  CHECK(!memcmp(k.bytes, k0.bytes, 16), "undoing the change did not restore the key");
  char hex[33];
  sv_key_hex(&k0, hex);
  REQUIRE_OK(sv_key_parse(hex, &k));
  CHECK(!memcmp(k.bytes, k0.bytes, 16), "hex round trip");
  CHECK(sv_key_parse("12ab", &k) == SV_ERR_ARG && sv_key_parse("zz000000000000000000000000000000", &k) == SV_ERR_ARG,
        "bad keys parsed");

  /* fingerprints follow the file, whatever its name and dates say */
  REQUIRE_OK(sv_vtu_write(m, "store_test/fp.vtu", SV_VTU_APPENDED));
  const char *files[1] = {"store_test/fp.vtu"};
  sv_key f0, f1;
  REQUIRE_OK(sv_input_fingerprint(files, 1, "smooth", 0, &f0));
  REQUIRE_OK(sv_input_fingerprint(files, 1, "smooth", 0, &f1));
  CHECK(!memcmp(f0.bytes, f1.bytes, 16), "fingerprint not stable");
  REQUIRE_OK(sv_input_fingerprint(files, 1, "blob", 0, &f1));
  CHECK(memcmp(f0.bytes, f1.bytes, 16) != 0, "fingerprint ignores the field");
  struct stat st0;
  stat(files[0], &st0);
  usleep(20000);
  REQUIRE_OK(sv_vtu_write(m, "store_test/fp.vtu", SV_VTU_APPENDED)); /* same bytes, new file */
  const struct timespec times[2] = {st0.st_atim, st0.st_mtim};
  utimensat(AT_FDCWD, files[0], times, 0); /* even with the old mtime put back */
  REQUIRE_OK(sv_input_fingerprint(files, 1, "smooth", 0, &f1));
  CHECK(memcmp(f0.bytes, f1.bytes, 16) != 0, "a rewritten file with its mtime restored kept its fingerprint");
  const char *none[1] = {"store_test/no_such.vtu"};
  CHECK(sv_input_fingerprint(none, 1, "smooth", 0, &f1) == SV_ERR_IO && strstr(sv_last_error(), "no_such.vtu"),
        "missing file: %s", sv_last_error());

  /* input records */
  sv_store *s = open_store("store_test/k", 0, 0);
  sv_input_record rec, back;
  REQUIRE_OK(sv_input_record_of(m, "smooth", &rec));
  CHECK(sv_store_input_get(s, &f0, &back) == SV_ERR_NOT_FOUND, "record before it was written");
  REQUIRE_OK(sv_store_input_put(s, &f0, &rec));
  REQUIRE_OK(sv_store_input_get(s, &f0, &back));
  CHECK(!memcmp(&rec, &back, sizeof rec), "record round trip");
  char path[PATH_MAX];
  sv_key_hex(&f0, hex);
  snprintf(path, sizeof path, "%s/inputs/%s.rec", sv_store_dir(s), hex);
  FILE *f = fopen(path, "r+b");
  fseek(f, 20, SEEK_SET);
  fputc(0x5a, f);
  fclose(f);
  CHECK(sv_store_input_get(s, &f0, &back) == SV_ERR_NOT_FOUND && access(path, F_OK) != 0,
        "a damaged record was used or kept");
  sv_store_close(&s);
  sv_layout_destroy(&l);
  sv_layout_destroy(&l2);
  sv_layout_destroy(&l3);
  sv_mesh_destroy(&m);
}

/* Overwrites n bytes at offset of a file (negative: from the end). */
static void damage(const char *path, long offset, const char *bytes)
{
  FILE *f = fopen(path, "r+b");
  fseek(f, offset, offset < 0 ? SEEK_END : SEEK_SET);
  fputs(bytes, f);
  fclose(f);
}

static void corruption(void)
{
  sv_mesh *m = make(5000, 0.0);
  sv_layout *l = layout_of(m, 2, 24);
  sv_volume *v = resample(m, l, "smooth", 0);
  sv_key k;
  key_of(m, l, "smooth", -1, "none", &k);
  char data[PATH_MAX], index[PATH_MAX];
  for (int c = 0; c < 5; ++c) {
    sv_store *s = open_store("store_test/c", 0, 0);
    REQUIRE_OK(sv_store_put(s, &k, v, "m.vtu", 0));
    entry_path(s, &k, "volume.svs", data, sizeof data);
    entry_path(s, &k, "index", index, sizeof index);
    struct stat sb;
    stat(data, &sb);
    const char *what = "";
    if (c == 0) {
      damage(data, sb.st_size / 2, "XYZ");
      what = "a flipped byte in the data";
    } else if (c == 1) {
      REQUIRE_OK(truncate(data, sb.st_size - 100) == 0 ? SV_OK : SV_ERR_IO);
      what = "truncated data";
    } else if (c == 2) {
      damage(index, 40, "7");
      what = "a changed digit in the index";
    } else if (c == 3) {
      stat(index, &sb);
      REQUIRE_OK(truncate(index, sb.st_size - 30) == 0 ? SV_OK : SV_ERR_IO);
      what = "truncated index";
    } else {
      unlink(data);
      what = "missing data";
    }
    sv_store_entry *e = NULL;
    sv_volume *w = NULL;
    sv_status st = sv_store_open_entry(s, &k, &e);
    if (st == SV_OK)
      st = sv_store_load(e, NULL, 0, &w);
    CHECK(st == SV_ERR_CORRUPT && w == NULL && (strstr(sv_last_error(), "volume.svs") || strstr(sv_last_error(), "index")),
          "%s: %s (%s)", what, sv_status_name(st), sv_last_error());
    sv_store_entry_close(&e);
    REQUIRE_OK(sv_store_remove(s, &k));
    CHECK(sv_store_open_entry(s, &k, &e) == SV_ERR_NOT_FOUND, "removed entry still there");
    sv_store_close(&s);
  }
  /* the manifest */
  sv_store_options o;
  sv_store_options_init(&o);
  o.dir = "store_test/c";
  sv_store *s = NULL;
  damage("store_test/c/manifest", 0, "nonsense-store");
  CHECK(sv_store_open(&o, &s) == SV_ERR_CORRUPT && strstr(sv_last_error(), "manifest"), "bad manifest: %s",
        sv_last_error());
  FILE *f = fopen("store_test/c/manifest", "w");
  fputs("supervox-store\nversion 99\n", f);
  fclose(f);
  CHECK(sv_store_open(&o, &s) == SV_ERR_UNSUPPORTED && strstr(sv_last_error(), "99"), "future version: %s",
        sv_last_error());
  int64_t bytes;
  CHECK(sv_parse_size("2G", &bytes) == SV_OK && bytes == 2147483648LL, "2G");
  CHECK(sv_parse_size("1.5M", &bytes) == SV_OK && bytes == 1572864, "1.5M");
  CHECK(sv_parse_size("12", &bytes) == SV_OK && bytes == 12, "12");
  CHECK(sv_parse_size("5Q", &bytes) == SV_ERR_ARG && sv_parse_size("-3M", &bytes) == SV_ERR_ARG &&
            sv_parse_size("", &bytes) == SV_ERR_ARG,
        "bad sizes accepted");
  sv_volume_destroy(&v);
  sv_layout_destroy(&l);
  sv_mesh_destroy(&m);
}

/* Replaces text in an index's JSON and writes a valid checksum line: damage a checksum cannot
 * see (a bug, or a hand edit), which the structural checks must catch. */
static int rewrite_index(const char *path, const char *from, const char *to)
{
  FILE *f = fopen(path, "rb");
  static char text[1 << 22], out[1 << 22];
  const size_t n = fread(text, 1, sizeof text - 1, f);
  fclose(f);
  text[n] = 0;
  char *nl = strchr(text, '\n');
  *nl = 0;
  char *at = strstr(text, from);
  if (!at)
    return 0;
  *at = 0;
  snprintf(out, sizeof out, "%s%s%s", text, to, at + strlen(from));
  f = fopen(path, "wb");
  fprintf(f, "%s\nxxh3 %016llx\n", out, (unsigned long long)XXH3_64bits(out, strlen(out)));
  fclose(f);
  return 1;
}

static void forged_index(void)
{
  sv_mesh *m = make(5000, 0.0);
  sv_layout *l = layout_of(m, 2, 24);
  sv_volume *v = resample(m, l, "smooth", 1);
  sv_key k;
  key_of(m, l, "smooth", -1, "central", &k);
  static const char *const edits[][2] = {
    {"\"global_dims\":[24,24,24]", "\"global_dims\":[2,2,2]"},   /* supervoxels outside the lattice */
    {"\"counts\":[2,2,2]", "\"counts\":[2,2,3]"},                /* counts that do not add up */
    {"\"supervoxels\":8", "\"supervoxels\":9"},                  /* a missing supervoxel */
    {"\"data_bytes\":", "\"data_bytes\":1e300,\"x\":"},          /* absurd sizes */
    {"\"grid\":[0,", "\"grid\":[4e18,"},                          /* a range far outside the file */
    {"\"dims\":[13,13,13]", "\"dims\":[13,13,65536]"},          /* a huge block */
    {"\"nonfinite\":0,\"bono\"", "\"nonfinite\":-5,\"bono\""},        /* negative counts */
  };
  for (size_t c = 0; c < sizeof edits / sizeof edits[0]; ++c) {
    sv_store *s = open_store("store_test/g", 0, 0);
    REQUIRE_OK(sv_store_put(s, &k, v, "m.vtu", 0));
    char index[PATH_MAX];
    entry_path(s, &k, "index", index, sizeof index);
    CHECK(rewrite_index(index, edits[c][0], edits[c][1]), "edit %zu does not apply", c);
    sv_store_entry *e = NULL;
    sv_volume *w = NULL;
    sv_status st = sv_store_open_entry(s, &k, &e);
    if (st == SV_OK)
      st = sv_store_load(e, NULL, 0, &w);
    CHECK(st == SV_ERR_CORRUPT && w == NULL, "edit %s: %s (%s)", edits[c][1], sv_status_name(st), sv_last_error());
    sv_volume_destroy(&w);
    sv_store_entry_close(&e);
    REQUIRE_OK(sv_store_remove(s, &k));
    sv_store_close(&s);
  }
  sv_volume_destroy(&v);
  sv_layout_destroy(&l);
  sv_mesh_destroy(&m);
}

/* Values beyond the half range are stored in full, never as Inf. */
static void half_range(void)
{
  sv_mesh *m = make(5000, 0.0);
  sv_array *a = sv_mesh_find_array(m, "smooth", SV_POINT_DATA);
  for (int64_t i = 0; i < a->ntuples; ++i)
    ((double *)a->data)[i] *= 1e5;
  sv_layout *l = layout_of(m, 2, 24);
  sv_volume *v = resample(m, l, "smooth", 0);
  CHECK(v->range[1] > 65504, "the field does not leave the half range: %g", v->range[1]);
  sv_key k;
  key_half(m, l, "smooth", -1, "none", 1, &k);
  sv_store *s = open_store("store_test/h", 0, 1);
  REQUIRE_OK(sv_store_put(s, &k, v, "m.vtu", 0));
  sv_store_entry *e = NULL;
  sv_volume *w = NULL;
  REQUIRE_OK(sv_store_open_entry(s, &k, &e));
  REQUIRE_OK(sv_store_load(e, NULL, 0, &w));
  int64_t inf = 0, off = 0;
  for (int b = 0; b < v->nblocks; ++b)
    for (int64_t q = 0; q < 12 * 12 * 12; ++q) {
      const float x = v->blocks[b].values[q], y = w->blocks[b].values[q];
      inf += isinf(y);
      off += !isnan(x) && fabsf(x) > 65504 && x != y;
    }
  CHECK(inf == 0 && off == 0, "%lld Inf and %lld changed values beyond the half range", (long long)inf, (long long)off);
  sv_volume_destroy(&w);
  sv_store_entry_close(&e);
  sv_store_close(&s);
  sv_volume_destroy(&v);
  sv_layout_destroy(&l);
  sv_mesh_destroy(&m);
}

static void eviction(void)
{
  sv_mesh *m = make(5000, 0.0);
  sv_layout *l[3] = {layout_of(m, 2, 20), layout_of(m, 2, 21), layout_of(m, 2, 22)};
  sv_key k[3];
  sv_store *s = open_store("store_test/e", 0, 0);
  int64_t size[3];
  for (int i = 0; i < 3; ++i) {
    sv_volume *v = resample(m, l[i], "smooth", 0);
    key_of(m, l[i], "smooth", -1, "none", &k[i]);
    REQUIRE_OK(sv_store_put(s, &k[i], v, "m.vtu", 0));
    sv_volume_destroy(&v);
    sv_store_entry *e = NULL;
    REQUIRE_OK(sv_store_peek_entry(s, &k[i], &e));
    size[i] = sv_store_entry_bytes(e);
    sv_store_entry_close(&e);
    usleep(20000); /* distinct last-use times */
  }
  /* use the oldest: it becomes the most recent, so entry 1 is now the least recently used */
  sv_store_entry *e = NULL;
  REQUIRE_OK(sv_store_open_entry(s, &k[0], &e));
  sv_store_entry_close(&e);
  sv_store_item *items = NULL;
  int n = 0;
  REQUIRE_OK(sv_store_list(s, &items, &n));
  CHECK(n == 3 && !memcmp(items[0].key.bytes, k[1].bytes, 16) && !memcmp(items[2].key.bytes, k[0].bytes, 16),
        "listing not by last use");
  free(items);
  int removed = 0;
  int64_t freed = 0;
  REQUIRE_OK(sv_store_gc(s, size[0] + size[2], &removed, &freed));
  CHECK(removed == 1 && freed == size[1], "gc removed %d (%lld bytes)", removed, (long long)freed);
  CHECK(sv_store_open_entry(s, &k[1], &e) == SV_ERR_NOT_FOUND, "the least recently used entry survived");
  REQUIRE_OK(sv_store_open_entry(s, &k[2], &e));
  sv_store_entry_close(&e);
  sv_store_close(&s);
  /* --store-max: a write evicts others to fit, never itself */
  s = open_store("store_test/e", size[0] + 1, 0);
  sv_volume *v = resample(m, l[1], "smooth", 0);
  REQUIRE_OK(sv_store_put(s, &k[1], v, "m.vtu", 0));
  sv_volume_destroy(&v);
  REQUIRE_OK(sv_store_list(s, &items, &n));
  CHECK(n == 1 && !memcmp(items[0].key.bytes, k[1].bytes, 16), "after a write with a limit: %d entries", n);
  free(items);
  sv_store_close(&s);
  for (int i = 0; i < 3; ++i)
    sv_layout_destroy(&l[i]);
  sv_mesh_destroy(&m);
}

/* Processes run this binary again ("writer W", "full-disk"): OpenMP's threads do not survive
 * a fork, an exec starts clean. */
static pid_t spawn(const char *mode, int w)
{
  char arg[16];
  snprintf(arg, sizeof arg, "%d", w);
  pid_t pid = fork();
  if (pid == 0) {
    execl("/proc/self/exe", "test_store", mode, arg, (char *)NULL);
    _exit(127);
  }
  return pid;
}

static int wait_ok(pid_t pid)
{
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

typedef struct two_volumes {
  sv_mesh *m;
  sv_layout *l[2];
  sv_volume *v[2];
  sv_key k[2];
} two_volumes;

static void two_make(two_volumes *t)
{
  t->m = make(5000, 0.0);
  t->l[0] = layout_of(t->m, 2, 20);
  t->l[1] = layout_of(t->m, 3, 26);
  for (int i = 0; i < 2; ++i) {
    t->v[i] = resample(t->m, t->l[i], "smooth", 0);
    key_of(t->m, t->l[i], "smooth", -1, "none", &t->k[i]);
  }
}

static void two_free(two_volumes *t)
{
  for (int i = 0; i < 2; ++i) {
    sv_volume_destroy(&t->v[i]);
    sv_layout_destroy(&t->l[i]);
  }
  sv_mesh_destroy(&t->m);
}

static int writer_main(int w)
{
  two_volumes t;
  two_make(&t);
  sv_store *s = open_store("store_test/w", 0, 0);
  /* start together, so first writes of the same key race to their rename */
  for (int i = 0; i < 20000 && access("store_test/go", F_OK) != 0; ++i)
    usleep(500);
  int bad = 0;
  for (int rep = 0; rep < 6; ++rep) {
    const int i = (w + rep) % 2;
    if (sv_store_put(s, &t.k[i], t.v[i], "m.vtu", 0) != SV_OK) {
      fprintf(stderr, "writer %d: %s\n", w, sv_last_error());
      bad = 1;
    }
    if (w == 0 && rep == 2 && sv_store_remove(s, &t.k[1]) != SV_OK) /* removing while others write */
      bad = 1;
    sv_store_entry *e = NULL;
    sv_volume *back = NULL;
    const sv_status st = sv_store_open_entry(s, &t.k[0], &e);
    if (st == SV_OK && (sv_store_load(e, NULL, 0, &back) != SV_OK || differing(t.v[0], back) != 0)) {
      fprintf(stderr, "writer %d read a bad entry: %s\n", w, sv_last_error());
      bad = 1;
    }
    sv_volume_destroy(&back);
    sv_store_entry_close(&e);
  }
  sv_store_close(&s);
  two_free(&t);
  return bad;
}

/* Several processes fill one store at once, some with the same entries, reading as they go. */
static void concurrent_writers(void)
{
  enum { WRITERS = 4 };
  pid_t pids[WRITERS];
  sv_store *first = open_store("store_test/w", 0, 0); /* the directory exists before they start */
  sv_store_close(&first);
  for (int w = 0; w < WRITERS; ++w)
    pids[w] = spawn("writer", w);
  usleep(300000); /* they are ready (each made its volumes), then go */
  FILE *go = fopen("store_test/go", "w");
  fclose(go);
  int ok = 1;
  for (int w = 0; w < WRITERS; ++w)
    ok &= wait_ok(pids[w]);
  CHECK(ok, "a concurrent writer failed");
  two_volumes t;
  two_make(&t);
  sv_store *s = open_store("store_test/w", 0, 0);
  for (int i = 0; i < 2; ++i) {
    sv_store_entry *e = NULL;
    sv_volume *back = NULL;
    const sv_status st = sv_store_open_entry(s, &t.k[i], &e);
    if (st == SV_ERR_NOT_FOUND) { /* entry 1 may have been removed last */
      CHECK(i == 1, "entry %d missing", i);
      continue;
    }
    REQUIRE_OK(st);
    REQUIRE_OK(sv_store_load(e, NULL, 0, &back));
    CHECK(differing(t.v[i], back) == 0, "entry %d differs after concurrent writes", i);
    sv_volume_destroy(&back);
    sv_store_entry_close(&e);
  }
  char dir[PATH_MAX];
  snprintf(dir, sizeof dir, "%s/tmp", sv_store_dir(s));
  CHECK(count_files(dir) == 0, "tmp/ not empty");
  snprintf(dir, sizeof dir, "%s/trash", sv_store_dir(s));
  CHECK(count_files(dir) == 0, "trash/ not empty");
  sv_store_close(&s);
  two_free(&t);
}

/* A full disk, simulated by a file size limit: the write fails with a clear error, the earlier
 * entries stay readable, nothing half-written is left. */
static void big_volume(sv_mesh **m, sv_layout **l, sv_volume **v, sv_key *k)
{
  *m = make(20000, 0.0);
  *l = layout_of(*m, 2, 64);
  *v = resample(*m, *l, "smooth", 1);
  key_of(*m, *l, "smooth", -1, "central", k);
}

static int full_disk_main(void)
{
  sv_mesh *m;
  sv_layout *l;
  sv_volume *v;
  sv_key k;
  big_volume(&m, &l, &v, &k);
  signal(SIGXFSZ, SIG_IGN);
  struct rlimit rl = {200000, 200000};
  setrlimit(RLIMIT_FSIZE, &rl);
  sv_store *c = open_store("store_test/f", 0, 0);
  const sv_status st = sv_store_put(c, &k, v, "m.vtu", 0);
  const int clear = st == SV_ERR_IO && strstr(sv_last_error(), "write failed") != NULL;
  if (!clear)
    fprintf(stderr, "full disk: %s: %s\n", sv_status_name(st), sv_last_error());
  sv_store_close(&c);
  sv_volume_destroy(&v);
  sv_layout_destroy(&l);
  sv_mesh_destroy(&m);
  return clear ? 0 : 1;
}

static void full_disk(void)
{
  sv_mesh *m = make(5000, 0.0);
  sv_layout *small = layout_of(m, 2, 16);
  sv_volume *vs = resample(m, small, "smooth", 0);
  sv_key ks, kb;
  key_of(m, small, "smooth", -1, "none", &ks);
  sv_store *s = open_store("store_test/f", 0, 0);
  REQUIRE_OK(sv_store_put(s, &ks, vs, "m.vtu", 0));
  sv_store_close(&s);
  CHECK(wait_ok(spawn("full-disk", 0)), "a write on a full disk did not fail cleanly");
  sv_mesh *mb;
  sv_layout *lb;
  sv_volume *vb;
  big_volume(&mb, &lb, &vb, &kb);
  s = open_store("store_test/f", 0, 0);
  sv_store_entry *e = NULL;
  CHECK(sv_store_open_entry(s, &kb, &e) == SV_ERR_NOT_FOUND, "a failed write left an entry");
  REQUIRE_OK(sv_store_open_entry(s, &ks, &e));
  REQUIRE_OK(sv_store_entry_verify(e));
  sv_store_entry_close(&e);
  char dir[PATH_MAX];
  snprintf(dir, sizeof dir, "%s/tmp", sv_store_dir(s));
  CHECK(count_files(dir) == 0, "a failed write left files in tmp/");
  /* and without the limit the same write succeeds */
  REQUIRE_OK(sv_store_put(s, &kb, vb, "m.vtu", 0));
  REQUIRE_OK(sv_store_open_entry(s, &kb, &e));
  sv_store_entry_close(&e);
  sv_store_close(&s);
  sv_volume_destroy(&vs);
  sv_volume_destroy(&vb);
  sv_layout_destroy(&small);
  sv_layout_destroy(&lb);
  sv_mesh_destroy(&m);
  sv_mesh_destroy(&mb);
}

/* A small entry's makings: a shell, a 2x2x2 layout of 20^3, its smooth field, the key. */
typedef struct small {
  sv_mesh *m;
  sv_layout *l;
  sv_volume *v;
  sv_key k;
} small;

static small small_make(void)
{
  small e;
  e.m = make(4000, 0.0);
  e.l = layout_of(e.m, 2, 20);
  e.v = resample(e.m, e.l, "smooth", 0);
  key_of(e.m, e.l, "smooth", -1, "none", &e.k);
  return e;
}

static void small_free(small *e)
{
  sv_volume_destroy(&e->v);
  sv_layout_destroy(&e->l);
  sv_mesh_destroy(&e->m);
}

/* The item of key k in a listing (NULL: not listed); items is freed by the caller. */
static const sv_store_item *listed(sv_store *s, const sv_key *k, sv_store_item **items)
{
  int n = 0;
  REQUIRE_OK(sv_store_list(s, items, &n));
  for (int i = 0; i < n; ++i)
    if (!memcmp((*items)[i].key.bytes, k->bytes, 16))
      return &(*items)[i];
  return NULL;
}

static int loads_as(sv_store *s, const sv_key *k, const sv_volume *v)
{
  sv_store_entry *e = NULL;
  sv_volume *w = NULL;
  int ok = sv_store_open_entry(s, k, &e) == SV_OK && sv_store_load(e, NULL, 0, &w) == SV_OK && differing(w, v) == 0;
  sv_volume_destroy(&w);
  sv_store_entry_close(&e);
  return ok;
}

/* An entry directory replaced by another entry's (moved or copied under its name) is not
 * served: its index names the other key. */
static void swapped_entry(void)
{
  sv_mesh *m = make(4000, 0.0);
  sv_layout *l = layout_of(m, 2, 20);
  sv_volume *va = resample(m, l, "smooth", 0), *vb = resample(m, l, "linear", 0);
  sv_key ka, kb;
  key_of(m, l, "smooth", -1, "none", &ka);
  key_of(m, l, "linear", -1, "none", &kb);
  sv_store *s = open_store("store_test/swap", 0, 0);
  REQUIRE_OK(sv_store_put(s, &ka, va, "m.vtu", 0));
  REQUIRE_OK(sv_store_put(s, &kb, vb, "m.vtu", 0));
  char a[PATH_MAX], b[PATH_MAX], cmd[3 * PATH_MAX + 32];
  entry_path(s, &ka, "", a, sizeof a);
  entry_path(s, &kb, "", b, sizeof b);
  snprintf(cmd, sizeof cmd, "rm -rf %s && cp -r %s %s", a, b, a);
  REQUIRE_OK(system(cmd) == 0 ? SV_OK : SV_ERR_IO);
  sv_store_entry *e = NULL;
  CHECK(sv_store_open_entry(s, &ka, &e) == SV_ERR_CORRUPT && strstr(sv_last_error(), "not"),
        "another key's entry opened: %s", sv_last_error());
  sv_store_entry_close(&e);
  CHECK(loads_as(s, &kb, vb), "the original entry stopped loading");
  /* removed and written again, it is the right field */
  REQUIRE_OK(sv_store_remove(s, &ka));
  REQUIRE_OK(sv_store_put(s, &ka, va, "m.vtu", 0));
  CHECK(loads_as(s, &ka, va), "the rewritten entry is not the field's");
  sv_store_close(&s);
  sv_volume_destroy(&va);
  sv_volume_destroy(&vb);
  sv_layout_destroy(&l);
  sv_mesh_destroy(&m);
}

/* Debris under an entry's name (a directory without its index, a plain file) is listed,
 * counted, never served, taken over by the next write of that key, and removed by gc, with
 * names that are no key at all; a link there is removed itself, not what it points to. */
static void debris(void)
{
  small e = small_make();
  const sv_volume *v = e.v;
  const sv_key k = e.k;
  sv_store *s = open_store("store_test/debris", 0, 0);
  REQUIRE_OK(sv_store_put(s, &k, v, "m.vtu", 0));
  char index[PATH_MAX], dir[PATH_MAX];
  entry_path(s, &k, "index", index, sizeof index);
  entry_path(s, &k, "", dir, sizeof dir);
  dir[strlen(dir) - 1] = '\0';
  for (int kind = 0; kind < 2; ++kind) {
    if (kind == 0) {
      REQUIRE_OK(unlink(index) == 0 ? SV_OK : SV_ERR_IO); /* a write cut short, a damaged disk */
    } else {
      char cmd[PATH_MAX + 32];
      snprintf(cmd, sizeof cmd, "rm -rf %s && echo junk > %s", dir, dir);
      REQUIRE_OK(system(cmd) == 0 ? SV_OK : SV_ERR_IO);
    }
    sv_store_item *items = NULL;
    const sv_store_item *it = listed(s, &k, &items);
    CHECK(it && it->no_index && it->bytes > 0, "debris %d not listed (%p)", kind, (void *)it);
    free(items);
    sv_store_entry *e = NULL;
    CHECK(sv_store_open_entry(s, &k, &e) == SV_ERR_CORRUPT, "debris %d opened: %s", kind, sv_last_error());
    sv_store_entry_close(&e);
    /* the next write takes the name back and says so only when it did */
    CHECK(sv_store_put(s, &k, v, "m.vtu", 0) == SV_OK, "debris %d blocks the write: %s", kind, sv_last_error());
    CHECK(loads_as(s, &k, v), "debris %d: the entry written over it does not load", kind);
    it = listed(s, &k, &items);
    CHECK(it && !it->no_index, "debris %d: still listed as debris", kind);
    free(items);
  }
  /* gc: a directory without an index, names that are no key, a link to a folder outside */
  REQUIRE_OK(system("mkdir -p store_test/outside && echo keep > store_test/outside/file") == 0 ? SV_OK : SV_ERR_IO);
  char cmd[4 * PATH_MAX];
  snprintf(cmd, sizeof cmd,
           "cd %s/entries && mkdir -p 0123456789abcdef0123456789abcdef/sub && echo x > "
           "0123456789abcdef0123456789abcdef/sub/y && mkdir stray && echo z > stray/z && ln -s ../../outside "
           "fedcba9876543210fedcba9876543210",
           sv_store_dir(s));
  REQUIRE_OK(system(cmd) == 0 ? SV_OK : SV_ERR_IO);
  int removed = 0;
  int64_t freed = 0;
  REQUIRE_OK(sv_store_gc(s, INT64_MAX, &removed, &freed));
  CHECK(removed == 3, "gc removed %d, not the 3 pieces of debris", removed);
  snprintf(cmd, sizeof cmd, "%s/entries", sv_store_dir(s));
  CHECK(count_files(cmd) == 1, "%d names left in entries/", count_files(cmd));
  CHECK(loads_as(s, &k, v), "gc removed the entry");
  struct stat sb;
  CHECK(stat("store_test/outside/file", &sb) == 0, "gc followed a link out of the store");
  sv_store_close(&s);
  small_free(&e);
}

/* A writer killed mid-write leaves its directory in tmp/: the next writer removes it once its
 * lock is free and its process gone, and leaves alone what a live writer holds. */
static void dead_writers(void)
{
  small e = small_make();
  const sv_volume *v = e.v;
  const sv_key k = e.k;
  sv_store *s = open_store("store_test/dead", 0, 0);
  pid_t dead = fork();
  if (dead == 0)
    _exit(0);
  waitpid(dead, NULL, 0);
  char host[64];
  if (gethostname(host, sizeof host) != 0 || !host[0])
    snprintf(host, sizeof host, "localhost");
  host[sizeof host - 1] = '\0';
  for (char *p = host; *p; ++p)
    if (*p == '.' || *p == '@' || *p == '/')
      *p = '_';
  char gone[PATH_MAX], held[PATH_MAX], young[PATH_MAX], cmd[4 * PATH_MAX + 64];
  snprintf(gone, sizeof gone, "%s/tmp/0123.%ld.0.1@%s", sv_store_dir(s), (long)dead, host);
  snprintf(held, sizeof held, "%s/tmp/4567.%ld.0.2@%s", sv_store_dir(s), (long)getpid(), host);
  snprintf(young, sizeof young, "%s/tmp/89ab.%ld.0.3@otherhost", sv_store_dir(s), (long)getpid());
  snprintf(cmd, sizeof cmd, "mkdir %s %s %s && head -c 3000000 /dev/zero > %s/volume.svs", gone, held, young, gone);
  REQUIRE_OK(system(cmd) == 0 ? SV_OK : SV_ERR_IO);
  const int hold = open(held, O_RDONLY | O_DIRECTORY);
  CHECK(hold >= 0 && flock(hold, LOCK_EX | LOCK_NB) == 0, "cannot lock %s", held);
  REQUIRE_OK(sv_store_put(s, &k, v, "m.vtu", 0));
  struct stat sb;
  CHECK(stat(gone, &sb) != 0, "a dead writer's temporaries survived the next write");
  CHECK(stat(held, &sb) == 0, "a live writer's directory was removed");
  CHECK(stat(young, &sb) == 0, "an unknown writer's fresh directory was removed");
  /* let go and age them: then they are leftovers too */
  close(hold);
  const struct timespec old[2] = {{time(NULL) - 600, 0}, {time(NULL) - 600, 0}};
  utimensat(AT_FDCWD, held, old, 0);
  utimensat(AT_FDCWD, young, old, 0);
  REQUIRE_OK(sv_store_remove(s, &k));
  REQUIRE_OK(sv_store_put(s, &k, v, "m.vtu", 0));
  CHECK(stat(held, &sb) != 0 && stat(young, &sb) != 0, "old unlocked leftovers survived");
  CHECK(loads_as(s, &k, v), "the entry written meanwhile does not load");
  sv_store_close(&s);
  small_free(&e);
}

/* An entry judged broken that is whole by the time it is removed (a writer published it in
 * between) is kept; a writer waits for a sweeper's moment on its lock instead of failing. */
static void broken_but_whole(void)
{
  small e = small_make();
  const sv_volume *v = e.v;
  const sv_key k = e.k;
  sv_store *s = open_store("store_test/whole", 0, 0);
  REQUIRE_OK(sv_store_put(s, &k, v, "m.vtu", 0));
  REQUIRE_OK(sv_store_discard_broken(s, &k));
  CHECK(loads_as(s, &k, v), "a whole entry was discarded as broken");
  char index[PATH_MAX];
  entry_path(s, &k, "index", index, sizeof index);
  REQUIRE_OK(unlink(index) == 0 ? SV_OK : SV_ERR_IO);
  REQUIRE_OK(sv_store_discard_broken(s, &k));
  sv_store_item *items = NULL;
  CHECK(!listed(s, &k, &items), "a broken entry was kept");
  free(items);
  /* the writer's lock: held by another process for a moment, then free */
  char dir[PATH_MAX];
  snprintf(dir, sizeof dir, "%s/tmp/held", sv_store_dir(s));
  mkdir(dir, 0755);
  int ready[2];
  REQUIRE_OK(pipe(ready) == 0 ? SV_OK : SV_ERR_IO);
  const pid_t sweeper = fork();
  if (sweeper == 0) {
    const int fd = open(dir, O_RDONLY | O_DIRECTORY);
    flock(fd, LOCK_EX);
    if (write(ready[1], "x", 1) != 1)
      _exit(1);
    usleep(300000);
    _exit(0);
  }
  char c;
  REQUIRE_OK(read(ready[0], &c, 1) == 1 ? SV_OK : SV_ERR_IO);
  const int hold = store_tmp_hold(dir);
  CHECK(hold >= 0, "a writer failed while its lock was held for a moment: %s", sv_last_error());
  close(hold);
  waitpid(sweeper, NULL, 0);
  close(ready[0]);
  close(ready[1]);
  sv_store_close(&s);
  small_free(&e);
}

int main(int argc, char **argv)
{
  if (argc == 3 && !strcmp(argv[1], "writer"))
    return writer_main(atoi(argv[2]));
  if (argc == 3 && !strcmp(argv[1], "full-disk"))
    return full_disk_main();
  if (system("rm -rf store_test") != 0)
    return 1;
  mkdir(ROOT, 0755);
  roundtrip();
  keys();
  corruption();
  forged_index();
  half_range();
  eviction();
  concurrent_writers();
  full_disk();
  swapped_entry();
  debris();
  dead_writers();
  broken_but_whole();
  TEST_END();
}
