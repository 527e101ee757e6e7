/* Reading an entry: the index (checked, then parsed into a layout and block summaries), and the
 * supervoxels asked for, each chunk checked against its checksum before it is decoded. */
#include "store/store_impl.h"

#include "core/alloc.h"
#include "supervox/files.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <xxhash.h>

typedef struct byte_range {
  int64_t offset, bytes;
  uint64_t sum;
} byte_range;

struct sv_store_entry {
  int fd;                 /* the data file, opened with the index: both from the same copy */
  dev_t dir_dev;          /* the entry directory, to discard only this copy */
  ino_t dir_ino;
  char dir[PATH_MAX];
  char data[PATH_MAX];
  char field[256];
  char source[PATH_MAX];
  int component, gradients;
  int64_t data_bytes;
  sv_layout *layout;
  int nblocks;
  sv_store_block_info *info;
  byte_range *grid, *tree;
};

#define BAD(...) sv_error(SV_ERR_CORRUPT, __VA_ARGS__)

static int get_numbers(const cJSON *o, const char *name, double *x, int n)
{
  const cJSON *a = cJSON_GetObjectItemCaseSensitive(o, name);
  if (!cJSON_IsArray(a) || cJSON_GetArraySize(a) != n)
    return 0;
  for (int i = 0; i < n; ++i) {
    const cJSON *v = cJSON_GetArrayItem(a, i);
    if (!cJSON_IsNumber(v))
      return 0;
    x[i] = v->valuedouble;
  }
  return 1;
}

static int get_number(const cJSON *o, const char *name, double *x)
{
  const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, name);
  if (!cJSON_IsNumber(v) || !isfinite(v->valuedouble))
    return 0;
  *x = v->valuedouble;
  return 1;
}

/* A count or offset: an integer in [lo, hi], so casting it is defined. */
static int get_int(const cJSON *o, const char *name, double lo, double hi, int64_t *x)
{
  double v;
  if (!get_number(o, name, &v) || v < lo || v > hi || v != floor(v))
    return 0;
  *x = (int64_t)v;
  return 1;
}

static int in_range(const double *x, int n, double lo, double hi)
{
  for (int i = 0; i < n; ++i)
    if (!(x[i] >= lo && x[i] <= hi) || x[i] != floor(x[i]))
      return 0;
  return 1;
}

enum { MAX_BYTES_EXP = 50 }; /* 1 PB: larger offsets are damage */

static int get_range(const cJSON *o, const char *name, byte_range *r)
{
  const cJSON *a = cJSON_GetObjectItemCaseSensitive(o, name);
  if (!cJSON_IsArray(a) || cJSON_GetArraySize(a) != 3)
    return 0;
  const cJSON *off = cJSON_GetArrayItem(a, 0), *n = cJSON_GetArrayItem(a, 1), *sum = cJSON_GetArrayItem(a, 2);
  if (!cJSON_IsNumber(off) || !cJSON_IsNumber(n) || !cJSON_IsString(sum) || strlen(sum->valuestring) != 16)
    return 0;
  const double x[2] = {off->valuedouble, n->valuedouble};
  if (!in_range(x, 2, 0, ldexp(1.0, MAX_BYTES_EXP)) || x[1] < 1)
    return 0;
  r->offset = (int64_t)x[0];
  r->bytes = (int64_t)x[1];
  char *end;
  r->sum = strtoull(sum->valuestring, &end, 16);
  return *end == 0;
}

static int get_string(const cJSON *o, const char *name, char *buf, size_t cap)
{
  const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, name);
  if (!cJSON_IsString(v) || strlen(v->valuestring) >= cap)
    return 0;
  memcpy(buf, v->valuestring, strlen(v->valuestring) + 1);
  return 1;
}

/* The index's text without its checksum line, or SV_ERR_CORRUPT. */
static sv_status check_index(const char *path, char *text, size_t n)
{
  char *line = n > 0 ? memchr(text, '\n', n) : NULL;
  SV_CHECK(line, SV_ERR_CORRUPT, "%s: truncated store index", path);
  unsigned long long sum = 0;
  char tail[8] = "";
  SV_CHECK(sscanf(line + 1, "xxh3 %16llx%7s", &sum, tail) == 1 && strlen(line + 1) == 22, SV_ERR_CORRUPT,
           "%s: store index has no checksum line (truncated?)", path);
  SV_CHECK(XXH3_64bits(text, (size_t)(line - text)) == sum, SV_ERR_CORRUPT, "%s: store index fails its checksum", path);
  *line = 0;
  return SV_OK;
}

static sv_status parse_block(const char *path, const cJSON *o, int b, sv_supervoxel *sv, sv_store_block_info *info,
                             byte_range *grid, byte_range *tree)
{
  double dims[3], off[3];
  int64_t id, act, nonf;
  if (!get_int(o, "id", 0, 1 << 24, &id) || !get_numbers(o, "dims", dims, 3) ||
      !get_numbers(o, "origin", sv->origin, 3) || !get_numbers(o, "spacing", sv->spacing, 3) ||
      !get_numbers(o, "offset", off, 3) || !in_range(dims, 3, 2, 65536) || !in_range(off, 3, 0, 1 << 30) ||
      !get_int(o, "active", 0, ldexp(1.0, 48), &act) || !get_int(o, "nonfinite", 0, ldexp(1.0, 48), &nonf) ||
      !get_range(o, "grid", grid))
    return BAD("%s: supervoxel entry %d is incomplete or out of range", path, b);
  sv->id = (int)id;
  for (int d = 0; d < 3; ++d) {
    sv->dims[d] = (int32_t)dims[d];
    sv->offset[d] = (int64_t)off[d];
  }
  memset(info, 0, sizeof *info);
  info->active = act;
  info->nonfinite = nonf;
  SV_CHECK(act + nonf <= (int64_t)dims[0] * (int64_t)dims[1] * (int64_t)dims[2], SV_ERR_CORRUPT,
           "%s: supervoxel %d claims more samples than it has", path, sv->id);
  double vr[2] = {NAN, NAN};
  if (!get_number(o, "vmin", &vr[0]) || !get_number(o, "vmax", &vr[1]))
    vr[0] = vr[1] = NAN;
  SV_CHECK(info->active == 0 || (isfinite(vr[0]) && isfinite(vr[1])), SV_ERR_CORRUPT,
           "%s: supervoxel %d has active samples but no value range", path, sv->id);
  info->vmin = (float)vr[0];
  info->vmax = (float)vr[1];
  const cJSON *t = cJSON_GetObjectItemCaseSensitive(o, "bono");
  double k[4] = {0, 0, 0, 0};
  if (t && (!get_number(t, "nodes", &k[0]) || !get_number(t, "leaves", &k[1]) || !get_number(t, "empty", &k[2]) ||
            !get_number(t, "homogeneous", &k[3]) || !in_range(k, 4, 0, 1 << 30)))
    return BAD("%s: supervoxel %d has a broken tree summary", path, sv->id);
  info->bono_nodes = (int32_t)k[0];
  info->bono_leaves = (int32_t)k[1];
  info->bono_empty = (int32_t)k[2];
  info->bono_homogeneous = (int32_t)k[3];
  tree->bytes = 0;
  if (t && !get_range(o, "tree", tree))
    return BAD("%s: supervoxel %d has a tree summary but no tree", path, sv->id);
  return SV_OK;
}

static sv_status parse_index(sv_store_entry *e, const char *path, const cJSON *root, const sv_key *key)
{
  char format[32] = "", named[40] = "", want[33];
  double version = 0, uniform = 0, gd[3] = {0, 0, 0}, cn[3] = {0, 0, 0};
  int64_t comp = 0, nblocks = 0, data_bytes = 0;
  const cJSON *lo = cJSON_GetObjectItemCaseSensitive(root, "layout");
  const cJSON *blocks = cJSON_GetObjectItemCaseSensitive(root, "blocks");
  const cJSON *grad = cJSON_GetObjectItemCaseSensitive(root, "gradients");
  const cJSON *uni = lo ? cJSON_GetObjectItemCaseSensitive(lo, "uniform") : NULL;
  if (!get_string(root, "format", format, sizeof format) || strcmp(format, "supervox-entry") ||
      !get_number(root, "version", &version))
    return BAD("%s: not a supervox store index", path);
  SV_CHECK(version == SV_STORE_FORMAT_VERSION, SV_ERR_CORRUPT, "%s: index format version %g, expected %d", path,
           version, SV_STORE_FORMAT_VERSION);
  /* The entry must be the one asked for: a directory moved or copied under another key's name
   * would otherwise serve another field's voxels. The key is inside the checksummed text. */
  sv_key_hex(key, want);
  SV_CHECK(get_string(root, "key", named, sizeof named) && !strcmp(named, want), SV_ERR_CORRUPT,
           "%s: the index is entry %s's, not %s's (moved or copied under another name)", path,
           named[0] ? named : "(none)", want);
  if (!get_string(root, "field", e->field, sizeof e->field) || !get_string(root, "source", e->source, sizeof e->source) ||
      !get_int(root, "component", -1, 8, &comp) || !get_int(root, "data_bytes", 1, ldexp(1.0, MAX_BYTES_EXP), &data_bytes) ||
      !cJSON_IsBool(grad) || !lo || !cJSON_IsBool(uni) || !get_int(lo, "supervoxels", 1, 1 << 24, &nblocks) ||
      !get_numbers(lo, "global_dims", gd, 3) || !get_numbers(lo, "counts", cn, 3) || !in_range(gd, 3, 0, 1 << 30) ||
      !in_range(cn, 3, 0, 1 << 24) || !cJSON_IsArray(blocks))
    return BAD("%s: store index is incomplete", path);
  uniform = cJSON_IsTrue(uni);
  e->component = (int)comp;
  e->gradients = cJSON_IsTrue(grad);
  e->data_bytes = data_bytes;
  const int nsv = (int)nblocks, n = cJSON_GetArraySize(blocks);
  SV_CHECK(nsv >= 1 && nsv <= (1 << 24) && n >= 1 && n <= nsv, SV_ERR_CORRUPT, "%s: %d blocks of %d supervoxels", path,
           n, nsv);
  sv_supervoxel *all = NULL;
  sv_status st = SV_CALLOC(all, (size_t)nsv, "supervoxels");
  SV_TRY(st, SV_CALLOC(e->info, (size_t)n, "block summaries"), done);
  SV_TRY(st, SV_CALLOC(e->grid, (size_t)n, "block ranges"), done);
  SV_TRY(st, SV_CALLOC(e->tree, (size_t)n, "block ranges"), done);
  /* Supervoxels the entry has no block for are not described; a partial entry (one rank's
   * share) still needs the whole layout, so every id must be present once. */
  SV_TRY_CHECK(st, n == nsv, done, SV_ERR_CORRUPT, "%s: an entry with %d of %d supervoxels", path, n, nsv);
  for (int b = 0; b < n; ++b) {
    sv_supervoxel sv;
    memset(&sv, 0, sizeof sv);
    SV_TRY(st, parse_block(path, cJSON_GetArrayItem(blocks, b), b, &sv, &e->info[b], &e->grid[b], &e->tree[b]), done);
    SV_TRY_CHECK(st, sv.id == b, done, SV_ERR_CORRUPT, "%s: block %d holds supervoxel %d", path, b, sv.id);
    all[b] = sv;
    /* each term is below 2^50 (get_range), so the sums cannot overflow */
    const int64_t end = e->grid[b].offset + e->grid[b].bytes + e->tree[b].bytes;
    SV_TRY_CHECK(st, end <= e->data_bytes && (!e->tree[b].bytes || e->tree[b].offset == e->grid[b].offset + e->grid[b].bytes),
                 done, SV_ERR_CORRUPT, "%s: supervoxel %d lies outside the data file", path, b);
  }
  const int64_t gdi[3] = {(int64_t)gd[0], (int64_t)gd[1], (int64_t)gd[2]};
  const int cni[3] = {(int)cn[0], (int)cn[1], (int)cn[2]};
  st = sv_layout_create_from(nsv, all, (int)uniform, gdi, cni, &e->layout);
  if (st != SV_OK)
    st = sv_error_prefix(SV_ERR_CORRUPT, "%s", path);
  for (int b = 0; st == SV_OK && b < n; ++b)
    e->info[b].sv = e->layout->sv[b];
  e->nblocks = n;
done:
  free(all);
  return st;
}

/* The entry of key kept in dir (entries/KEY, or where it was moved to). */
static sv_status open_entry_at(const char *dir, const sv_key *key, int touch, sv_store_entry **out)
{
  *out = NULL;
  sv_store_entry *e;
  SV_CALL(SV_CALLOC(e, 1, "a store entry"));
  e->fd = -1;
  char path[PATH_MAX];
  char *text = NULL;
  size_t n = 0;
  cJSON *root = NULL;
  sv_status st = sv_format(e->dir, sizeof e->dir, "%s", dir);
  if (st == SV_OK)
    st = sv_format(path, sizeof path, "%s/index", e->dir);
  if (st == SV_OK)
    st = sv_format(e->data, sizeof e->data, "%s/volume.svs", e->dir);
  struct stat ds;
  if (st == SV_OK && lstat(e->dir, &ds) != 0)
    st = sv_error(SV_ERR_NOT_FOUND, "%s: no such entry", e->dir);
  else if (st == SV_OK && !S_ISDIR(ds.st_mode))
    st = BAD("%s: not an entry directory", e->dir);
  if (st == SV_OK) {
    st = store_read_file(path, (size_t)1 << 30, &text, &n);
    if (st == SV_ERR_NOT_FOUND && lstat(e->dir, &ds) == 0) /* still there: debris of a broken write */
      st = BAD("%s: the entry has no index", e->dir);
  }
  if (st == SV_OK)
    st = check_index(path, text, n);
  if (st == SV_OK) {
    root = cJSON_Parse(text);
    st = root ? parse_index(e, path, root, key) : BAD("%s: store index is not JSON", path);
  }
  if (st == SV_OK) {
    struct stat db, ds_data;
    int64_t size = 0;
    /* a regular file or damage: a FIFO planted there must not block every reader */
    if (lstat(e->data, &ds_data) != 0)
      st = errno == ENOENT ? BAD("%s: data file missing", e->data) : sv_error(SV_ERR_IO, "%s: %s", e->data, strerror(errno));
    else if (!S_ISREG(ds_data.st_mode))
      st = BAD("%s: the entry's data is not a regular file", e->data);
    else if (sv_open_input(e->data, &e->fd, &size) != SV_OK) /* replaced meanwhile */
      st = sv_error_prefix(SV_ERR_CORRUPT, "store entry");
    else if (stat(e->dir, &db) != 0)
      st = sv_error(SV_ERR_NOT_FOUND, "%s: entry removed while opening it", e->dir);
    else if ((e->dir_dev = db.st_dev, e->dir_ino = db.st_ino, size != e->data_bytes))
      st = BAD("%s: %lld bytes, the index says %lld (truncated?)", e->data, (long long)size, (long long)e->data_bytes);
  }
  if (st == SV_OK && touch)
    utimensat(AT_FDCWD, path, NULL, 0); /* last use, for eviction */
  free(text);
  cJSON_Delete(root);
  if (st != SV_OK) {
    sv_store_entry_close(&e);
    return st;
  }
  *out = e;
  return SV_OK;
}

int store_entry_whole_at(const char *dir, const sv_key *key)
{
  sv_store_entry *e = NULL;
  const int ok = open_entry_at(dir, key, 0, &e) == SV_OK;
  sv_store_entry_close(&e);
  sv_error_clear();
  return ok;
}

sv_status sv_store_open_entry(sv_store *s, const sv_key *key, sv_store_entry **out)
{
  char dir[PATH_MAX];
  SV_CALL(store_entry_dir(s, key, dir, sizeof dir));
  return open_entry_at(dir, key, 1, out);
}

sv_status sv_store_peek_entry(sv_store *s, const sv_key *key, sv_store_entry **out)
{
  char dir[PATH_MAX];
  SV_CALL(store_entry_dir(s, key, dir, sizeof dir));
  return open_entry_at(dir, key, 0, out);
}

void sv_store_entry_close(sv_store_entry **ep)
{
  sv_store_entry *e = ep ? *ep : NULL;
  if (!e)
    return;
  if (e->fd >= 0)
    close(e->fd);
  sv_layout_destroy(&e->layout);
  free(e->info);
  free(e->grid);
  free(e->tree);
  free(e);
  *ep = NULL;
}

const sv_layout *sv_store_entry_layout(const sv_store_entry *e) { return e->layout; }
int sv_store_entry_blocks(const sv_store_entry *e) { return e->nblocks; }
const sv_store_block_info *sv_store_entry_block(const sv_store_entry *e, int b) { return &e->info[b]; }
const char *sv_store_entry_field(const sv_store_entry *e) { return e->field; }
const char *sv_store_entry_source(const sv_store_entry *e) { return e->source; }
int64_t sv_store_entry_bytes(const sv_store_entry *e) { return store_dir_bytes(e->dir); }

/* A buffer that grows and is kept: one per thread, so chunks do not each fault in fresh pages. */
typedef struct scratch {
  void *p;
  size_t cap;
} scratch;

static sv_status read_range(int fd, const char *path, const byte_range *r, int id, const char *what, scratch *sc,
                            void **out)
{
  *out = NULL;
  if (sc->cap < (size_t)r->bytes) {
    free(sc->p);
    sc->p = NULL;
    sc->cap = 0;
    SV_CALL(sv_alloc(&sc->p, (size_t)r->bytes, 1, "a stored chunk"));
    sc->cap = (size_t)r->bytes;
  }
  void *buf = sc->p;
  size_t got = 0;
  while (got < (size_t)r->bytes) {
    ssize_t k = pread(fd, (char *)buf + got, (size_t)r->bytes - got, r->offset + (off_t)got);
    if (k < 0 && errno == EINTR)
      continue;
    if (k <= 0) {
      return k == 0 ? BAD("%s: supervoxel %d: %s truncated", path, id, what)
                    : sv_error(SV_ERR_IO, "%s: %s", path, strerror(errno));
    }
    got += (size_t)k;
  }
  if (XXH3_64bits(buf, (size_t)r->bytes) != r->sum) {
    return BAD("%s: supervoxel %d: %s fails its checksum", path, id, what);
  }
  *out = buf;
  return SV_OK;
}

/* One block: grid(s) into the dense arrays, tree, and the checks that they agree with the index. */
static sv_status load_block(const sv_store_entry *e, int fd, int b, scratch *sc, sv_block *blk)
{
  const sv_supervoxel *s = &e->layout->sv[b];
  void *buf = NULL;
  int64_t active = -1;
  char what[PATH_MAX + 64];
  snprintf(what, sizeof what, "%s: supervoxel %d", e->data, s->id);
  /* the grid first, then the tree: both are read into the same scratch buffer */
  SV_CALL(read_range(fd, e->data, &e->grid[b], s->id, "grid", sc, &buf));
  SV_CALL(sv_block_decode_grid(buf, (size_t)e->grid[b].bytes, s, what, blk, &active));
  SV_CHECK(active == e->info[b].active, SV_ERR_CORRUPT, "%s: %lld active voxels, the index says %lld", what,
           (long long)active, (long long)e->info[b].active);
  blk->active = active;
  blk->nonfinite = e->info[b].nonfinite;
  blk->vmin = e->info[b].vmin;
  blk->vmax = e->info[b].vmax;
  if (e->tree[b].bytes) { /* any tree this store cannot read (another tree version included) is rebuilt */
    SV_CALL(read_range(fd, e->data, &e->tree[b], s->id, "tree", sc, &buf));
    SV_CALL(sv_block_decode_tree(buf, (size_t)e->tree[b].bytes, s, what, blk));
  }
  return SV_OK;
}

sv_status sv_store_load(const sv_store_entry *e, const int *which, int n, sv_volume **out)
{
  *out = NULL;
  sv_volume *v = NULL;
  SV_CALL(sv_volume_create(e->layout, which, which ? n : 0, e->gradients, &v));
  snprintf(v->field, sizeof v->field, "%s", e->field);
  v->component = e->component;
  const int fd = e->fd;
  sv_error_state err = {SV_OK, ""};
#pragma omp parallel
  {
    scratch sc = {NULL, 0};
#pragma omp for schedule(dynamic, 1)
    for (int b = 0; b < v->nblocks; ++b) {
      const sv_status r = load_block(e, fd, v->blocks[b].supervoxel, &sc, &v->blocks[b]);
      if (r != SV_OK) {
#pragma omp critical(sv_store_load_error)
        if (err.code == SV_OK)
          sv_error_save(r, &err);
      }
    }
    free(sc.p);
  }
  if (err.code != SV_OK) {
    sv_volume_destroy(&v);
    return sv_error_restore(&err);
  }
  sv_volume_finish(v);
  *out = v;
  return SV_OK;
}

sv_status sv_store_discard(sv_store *s, const sv_store_entry *e)
{
  struct stat db;
  if (stat(e->dir, &db) != 0 || db.st_dev != e->dir_dev || db.st_ino != e->dir_ino)
    return SV_OK; /* already gone, or replaced by another process's good copy */
  return store_remove_dir(s, e->dir);
}

sv_status sv_store_entry_select(const sv_store_entry *e, const double box[6], int **ids, int *n)
{
  *ids = NULL;
  *n = 0;
  int *list;
  SV_CALL(SV_ALLOC(list, (size_t)e->nblocks, "a supervoxel list"));
  int count = 0;
  for (int b = 0; b < e->nblocks; ++b) {
    const sv_supervoxel *s = &e->info[b].sv;
    int meets = e->info[b].active > 0;
    for (int d = 0; d < 3 && meets; ++d)
      meets = s->lo[d] <= box[2 * d + 1] && s->hi[d] >= box[2 * d];
    if (meets)
      list[count++] = s->id;
  }
  *ids = list;
  *n = count;
  return SV_OK;
}

sv_status sv_store_entry_verify(const sv_store_entry *e)
{
  sv_volume *v = NULL;
  SV_CALL(sv_store_load(e, NULL, 0, &v));
  sv_volume_destroy(&v);
  return SV_OK;
}
