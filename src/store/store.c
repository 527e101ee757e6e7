/* The store's directory: opening it, its manifest, input records, removal, listing, eviction. */
#include "store/store_impl.h"

#include "core/alloc.h"
#include "supervox/atomic_file.h"
#include "supervox/files.h"
#include "supervox/log.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>
#include <xxhash.h>

static const char manifest_magic[] = "supervox-store";

void sv_store_options_init(sv_store_options *o)
{
  memset(o, 0, sizeof *o);
}

sv_status sv_store_default_dir(char *buf, size_t cap)
{
  const char *env = getenv("SUPERVOX_STORE");
  if (env && *env)
    return sv_format(buf, cap, "%s", env);
  env = getenv("XDG_CACHE_HOME");
  if (env && *env)
    return sv_format(buf, cap, "%s/supervox", env);
  env = getenv("HOME");
  SV_CHECK(env && *env, SV_ERR_ARG, "no store directory: set --store, SUPERVOX_STORE, XDG_CACHE_HOME or HOME");
  return sv_format(buf, cap, "%s/.cache/supervox", env);
}

sv_status sv_parse_size(const char *text, int64_t *out)
{
  char *end = NULL;
  errno = 0;
  const double v = strtod(text, &end);
  SV_CHECK(end != text && errno == 0 && isfinite(v) && v >= 0, SV_ERR_ARG, "'%s' is not a size (like 500M or 2G)",
           text);
  double scale = 1;
  if (*end) {
    const char *units = "KMGT";
    const char *u = strchr(units, *end == 'k' ? 'K' : *end);
    SV_CHECK(u && (end[1] == 0 || (end[1] == 'B' && end[2] == 0) || (end[1] == 'i' && end[2] == 'B' && !end[3])),
             SV_ERR_ARG, "'%s': unknown size unit (use K, M, G or T)", text);
    scale = pow(1024.0, (double)(u - units + 1));
  }
  SV_CHECK(v * scale < 9.0e18, SV_ERR_ARG, "'%s' is too large a size", text);
  *out = (int64_t)(v * scale);
  return SV_OK;
}

static sv_status make_dir(const char *path)
{
  if (mkdir(path, 0755) == 0 || errno == EEXIST)
    return SV_OK;
  return sv_error(SV_ERR_IO, "%s: cannot create directory: %s", path, strerror(errno));
}

/* mkdir -p */
static sv_status make_dirs(const char *path)
{
  char buf[PATH_MAX];
  SV_CALL(sv_format(buf, sizeof buf, "%s", path));
  for (char *p = buf + 1; *p; ++p)
    if (*p == '/') {
      *p = 0;
      SV_CALL(make_dir(buf));
      *p = '/';
    }
  return make_dir(buf);
}

sv_status store_read_file(const char *path, size_t max, char **buf, size_t *size)
{
  const sv_status st = sv_read_whole_file(path, max, buf, size);
  return st == SV_ERR_RANGE || st == SV_ERR_FORMAT ? SV_ERR_CORRUPT : st; /* too large or shrinking: damage */
}

/* Removing trees, debris included, which may be anything: every step is relative to the open
 * directory above it (openat, unlinkat, O_NOFOLLOW), so a link swapped in anywhere, at any
 * time, is removed itself and never followed out of the store. Directories deeper than
 * REMOVE_DEPTH are moved up into the top one and removed by a later pass: any depth, with a
 * bounded number of open files. */
enum { REMOVE_DEPTH = 16, REMOVE_PASSES = 10000 };

/* Empties the directory open as dfd (taken over); 1 when something could not be removed. */
static int empty_dir(int top, int dfd, int depth, int *moved)
{
  DIR *d = fdopendir(dfd);
  if (!d) {
    close(dfd);
    return 1;
  }
  const int at = dirfd(d);
  int failed = 0;
  struct dirent *e;
  while ((e = readdir(d)) != NULL) {
    struct stat sb;
    if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..") || fstatat(at, e->d_name, &sb, AT_SYMLINK_NOFOLLOW) != 0)
      continue;
    if (S_ISDIR(sb.st_mode) && depth >= REMOVE_DEPTH) {
      char name[160];
      store_unique_name("deep", name, sizeof name);
      if (renameat(at, e->d_name, top, name) == 0)
        ++*moved;
      else
        failed = 1;
      continue;
    }
    if (S_ISDIR(sb.st_mode)) {
      const int sub = openat(at, e->d_name, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
      if (sub >= 0)
        failed |= empty_dir(top, sub, depth + 1, moved);
      if (unlinkat(at, e->d_name, AT_REMOVEDIR) == 0 || errno == ENOENT)
        continue;
      if (errno != ENOTDIR) { /* ENOTDIR: replaced meanwhile by a file or a link, removed below */
        failed = 1;
        continue;
      }
    }
    if (unlinkat(at, e->d_name, 0) != 0 && errno != ENOENT)
      failed = 1;
  }
  closedir(d);
  return failed;
}

sv_status store_remove_tree(const char *dir)
{
  const int top = open(dir, O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
  if (top < 0 && (errno == ENOTDIR || errno == ELOOP)) /* a plain file (or a link) where a directory belongs */
    return unlink(dir) == 0 || errno == ENOENT ? SV_OK : sv_error(SV_ERR_IO, "%s: cannot remove: %s", dir, strerror(errno));
  if (top < 0)
    return errno == ENOENT ? SV_OK : sv_error(SV_ERR_IO, "%s: cannot open: %s", dir, strerror(errno));
  int failed = 0;
  for (int pass = 0; pass < REMOVE_PASSES; ++pass) {
    int moved = 0;
    const int fd = openat(top, ".", O_RDONLY | O_DIRECTORY | O_CLOEXEC); /* a stream from the start */
    failed = fd < 0 || empty_dir(top, fd, 0, &moved);
    if (!moved)
      break;
  }
  close(top);
  if (failed || (rmdir(dir) != 0 && errno != ENOENT))
    return sv_error(SV_ERR_IO, "%s: cannot remove%s%s", dir, failed ? " everything in it" : ": ",
                    failed ? "" : strerror(errno));
  return SV_OK;
}

int64_t store_dir_bytes(const char *dir)
{
  DIR *d = opendir(dir);
  if (!d)
    return 0;
  int64_t total = 0;
  struct dirent *e;
  char path[PATH_MAX];
  struct stat st;
  while ((e = readdir(d)) != NULL)
    if (sv_format(path, sizeof path, "%s/%s", dir, e->d_name) == SV_OK && lstat(path, &st) == 0 && S_ISREG(st.st_mode))
      total += (int64_t)st.st_blocks * 512 > st.st_size ? (int64_t)st.st_blocks * 512 : (int64_t)st.st_size;
  closedir(d);
  return total;
}

void store_unique_name(const char *stem, char *buf, size_t cap)
{
  static _Atomic unsigned counter;
  struct timespec t;
  clock_gettime(CLOCK_REALTIME, &t);
  char host[64];
  store_host_name(host, sizeof host);
  snprintf(buf, cap, "%s.%ld.%u.%ld@%s", stem, (long)getpid(), counter++, (long)t.tv_nsec, host);
}

sv_status store_entry_dir(const sv_store *s, const sv_key *key, char *buf, size_t cap)
{
  char hex[33];
  sv_key_hex(key, hex);
  return sv_format(buf, cap, "%s/entries/%s", s->dir, hex);
}

static sv_status check_manifest(const char *dir)
{
  char path[PATH_MAX];
  SV_CALL(sv_format(path, sizeof path, "%s/manifest", dir));
  char *text = NULL;
  size_t n = 0;
  sv_status st = store_read_file(path, 4096, &text, &n);
  if (st == SV_ERR_NOT_FOUND) {
    sv_atomic_file *f = NULL;
    SV_CALL(sv_atomic_open(&f, path));
    st = sv_atomic_printf(f, "%s\nversion %d\n", manifest_magic, SV_STORE_FORMAT_VERSION);
    if (st == SV_OK)
      return sv_atomic_commit(&f);
    sv_atomic_abort(&f);
    return st;
  }
  SV_CALL(st);
  int version = -1;
  const size_t m = strlen(manifest_magic);
  const int ok = n > m && !strncmp(text, manifest_magic, m) && text[m] == '\n' &&
                 sscanf(text + m + 1, "version %d", &version) == 1;
  free(text);
  SV_CHECK(ok, SV_ERR_CORRUPT, "%s: not a supervox store manifest", path);
  SV_CHECK(version == SV_STORE_FORMAT_VERSION, SV_ERR_UNSUPPORTED,
           "%s: store format version %d; this supervox uses version %d (use another --store directory)", path,
           version, SV_STORE_FORMAT_VERSION);
  return SV_OK;
}

sv_status sv_store_open(const sv_store_options *o, sv_store **out)
{
  *out = NULL;
  sv_store *s;
  SV_CALL(SV_CALLOC(s, 1, "a store"));
  s->refs = 1;
  sv_status st = SV_OK;
  if (o)
    s->o = *o;
  SV_TRY(st, o && o->dir ? sv_format(s->dir, sizeof s->dir, "%s", o->dir) : sv_store_default_dir(s->dir, sizeof s->dir),
         fail);
  SV_TRY_CHECK(st, s->o.max_bytes >= 0 && s->o.compression >= 0 && s->o.compression <= 2, fail, SV_ERR_ARG,
               "store %s: bad options", s->dir);
  SV_TRY(st, make_dirs(s->dir), fail);
  SV_TRY(st, check_manifest(s->dir), fail);
  static const char *const subdirs[] = {"inputs", "entries", "indexes", "tmp", "trash"};
  for (size_t i = 0; i < sizeof subdirs / sizeof subdirs[0]; ++i) {
    char path[PATH_MAX];
    SV_TRY(st, sv_format(path, sizeof path, "%s/%s", s->dir, subdirs[i]), fail);
    SV_TRY(st, make_dir(path), fail);
  }
  *out = s;
  return SV_OK;
fail:
  free(s);
  return st;
}

sv_store *sv_store_retain(sv_store *s)
{
  if (s)
    __atomic_fetch_add(&s->refs, 1, __ATOMIC_RELAXED);
  return s;
}

void sv_store_close(sv_store **s)
{
  if (s && *s && __atomic_sub_fetch(&(*s)->refs, 1, __ATOMIC_ACQ_REL) == 0)
    free(*s);
  if (s)
    *s = NULL;
}

const char *sv_store_dir(const sv_store *s) { return s->dir; }
int sv_store_half(const sv_store *s) { return s->o.half; }

/* ---- input records: the record's bytes, then a version and an XXH64 of both ---- */

enum { RECORD_VERSION = 2 };

static sv_status record_path(const sv_store *s, const sv_key *fp, char *buf, size_t cap)
{
  char hex[33];
  sv_key_hex(fp, hex);
  return sv_format(buf, cap, "%s/inputs/%s.rec", s->dir, hex);
}

sv_status sv_store_input_get(sv_store *s, const sv_key *fp, sv_input_record *rec)
{
  char path[PATH_MAX];
  SV_CALL(record_path(s, fp, path, sizeof path));
  char *buf = NULL;
  size_t n = 0;
  const size_t want = sizeof *rec + 4 + 8;
  sv_status rst = store_read_file(path, want, &buf, &n);
  if (rst == SV_ERR_CORRUPT) {
    unlink(path);
    return sv_error(SV_ERR_NOT_FOUND, "%s: damaged input record", path);
  }
  SV_CALL(rst);
  int ok = n == want;
  if (ok) {
    uint32_t version;
    uint64_t sum;
    memcpy(&version, buf + sizeof *rec, 4);
    memcpy(&sum, buf + sizeof *rec + 4, 8);
    ok = version == RECORD_VERSION && sum == XXH3_64bits(buf, sizeof *rec + 4);
    if (ok)
      memcpy(rec, buf, sizeof *rec);
  }
  free(buf);
  if (!ok) {
    SV_WARN("%s: damaged input record removed", path);
    unlink(path);
    return sv_error(SV_ERR_NOT_FOUND, "%s: damaged input record", path);
  }
  return SV_OK;
}

sv_status sv_store_input_put(sv_store *s, const sv_key *fp, const sv_input_record *rec)
{
  char path[PATH_MAX];
  SV_CALL(record_path(s, fp, path, sizeof path));
  unsigned char buf[sizeof *rec + 12];
  memset(buf, 0, sizeof buf);
  memcpy(buf, rec, sizeof *rec);
  const uint32_t version = RECORD_VERSION;
  memcpy(buf + sizeof *rec, &version, 4);
  const uint64_t sum = XXH3_64bits(buf, sizeof *rec + 4);
  memcpy(buf + sizeof *rec + 4, &sum, 8);
  sv_atomic_file *f = NULL;
  SV_CALL(sv_atomic_open(&f, path));
  sv_status st = sv_atomic_write(f, buf, sizeof buf);
  if (st == SV_OK)
    return sv_atomic_commit(&f);
  sv_atomic_abort(&f);
  return st;
}

/* ---- removal, listing, eviction ---- */

static sv_status remove_dir_atomically(const sv_store *s, const char *dir, const char *stem)
{
  char name[128], trash[PATH_MAX];
  store_unique_name(stem, name, sizeof name);
  SV_CALL(sv_format(trash, sizeof trash, "%s/trash/%s", s->dir, name));
  if (rename(dir, trash) != 0)
    return errno == ENOENT ? SV_OK : sv_error(SV_ERR_IO, "%s: cannot move to %s: %s", dir, trash, strerror(errno));
  return store_remove_tree(trash);
}

sv_status store_remove_dir(const sv_store *s, const char *dir)
{
  const char *slash = strrchr(dir, '/');
  return remove_dir_atomically(s, dir, slash ? slash + 1 : dir);
}

sv_status sv_store_remove(sv_store *s, const sv_key *key)
{
  char dir[PATH_MAX], hex[33];
  SV_CALL(store_entry_dir(s, key, dir, sizeof dir));
  sv_key_hex(key, hex);
  return remove_dir_atomically(s, dir, hex);
}

static int by_last_use(const void *a, const void *b)
{
  const sv_store_item *x = a, *y = b;
  return x->last_used < y->last_used ? -1 : x->last_used > y->last_used ? 1 : memcmp(x->key.bytes, y->key.bytes, 16);
}

sv_status sv_store_list(sv_store *s, sv_store_item **items, int *n)
{
  *items = NULL;
  *n = 0;
  char dir[PATH_MAX];
  SV_CALL(sv_format(dir, sizeof dir, "%s/entries", s->dir));
  DIR *d = opendir(dir);
  SV_CHECK(d, SV_ERR_IO, "%s: cannot open: %s", dir, strerror(errno));
  sv_store_item *list = NULL;
  int count = 0, cap = 0;
  sv_status st = SV_OK;
  struct dirent *e;
  while ((e = readdir(d)) != NULL) {
    sv_key key;
    char hex[33];
    if (strlen(e->d_name) != 32)
      continue;
    memcpy(hex, e->d_name, 33);
    if (sv_key_parse(hex, &key) != SV_OK) {
      sv_error_clear();
      continue;
    }
    char edir[PATH_MAX], index[PATH_MAX];
    struct stat sb, db;
    if (sv_format(edir, sizeof edir, "%s/%s", dir, e->d_name) != SV_OK ||
        sv_format(index, sizeof index, "%s/index", edir) != SV_OK || lstat(edir, &db) != 0)
      continue; /* removed meanwhile */
    /* Entries arrive whole (renamed from tmp/) and leave whole (renamed into trash/): one here
     * without its index is debris of a broken write or a damaged disk, not one in progress. */
    const int no_index = !S_ISDIR(db.st_mode) || stat(index, &sb) != 0;
    if (count == cap) {
      cap = cap ? 2 * cap : 64;
      SV_TRY(st, SV_REALLOC(list, (size_t)cap, "a store listing"), done);
    }
    list[count].key = key;
    list[count].bytes = S_ISDIR(db.st_mode) ? store_dir_bytes(edir) : (int64_t)db.st_size;
    const struct timespec *m = no_index ? &db.st_mtim : &sb.st_mtim;
    list[count].last_used = (double)m->tv_sec + 1e-9 * (double)m->tv_nsec;
    list[count].no_index = no_index;
    list[count].kind = SV_STORE_VOLUME;
    ++count;
  }
  if (count > 1)
    qsort(list, (size_t)count, sizeof *list, by_last_use);
  *items = list;
  *n = count;
  list = NULL;
done:
  free(list);
  closedir(d);
  return st;
}

/* Surface indexes go before volume entries (a fraction of a second to build again, against a
 * resampling), each kind least recently used first. */
static int by_worth(const void *a, const void *b)
{
  const sv_store_item *x = a, *y = b;
  if (x->kind != y->kind)
    return x->kind == SV_STORE_INDEX ? -1 : 1;
  return by_last_use(a, b);
}

sv_status store_gc_except(sv_store *s, int64_t max_bytes, const sv_key *keep, int keep_entries, int *removed,
                          int64_t *freed)
{
  *removed = 0;
  *freed = 0;
  store_remove_leftovers(s);
  SV_CALL(store_remove_debris(s, removed, freed));
  sv_store_item *items = NULL, *indexes = NULL;
  int n = 0, ni = 0;
  SV_CALL(sv_store_list(s, &items, &n));
  sv_status st = sv_store_index_list(s, &indexes, &ni);
  if (st == SV_OK && ni) { /* entries and indexes together: indexes first */
    sv_store_item *all = realloc(items, sizeof *all * (size_t)(n + ni));
    st = all ? SV_OK : sv_error(SV_ERR_NOMEM, "out of memory for a store listing");
    if (all) {
      memcpy(all + n, indexes, sizeof *all * (size_t)ni);
      items = all;
      n += ni;
      qsort(items, (size_t)n, sizeof *items, by_worth);
    }
  }
  free(indexes);
  if (st != SV_OK) {
    free(items);
    return st;
  }
  int64_t total = 0;
  for (int i = 0; i < n; ++i)
    total += items[i].bytes;
  for (int i = 0; i < n && total > max_bytes; ++i) {
    if (keep && !memcmp(keep->bytes, items[i].key.bytes, 16))
      continue; /* just written: in use */
    if (keep_entries && items[i].kind == SV_STORE_VOLUME)
      break; /* an index's write evicts indexes only */
    st = items[i].kind == SV_STORE_INDEX ? sv_store_index_remove(s, &items[i].key) : sv_store_remove(s, &items[i].key);
    if (st != SV_OK)
      break;
    total -= items[i].bytes;
    *freed += items[i].bytes;
    ++*removed;
  }
  free(items);
  return st;
}

sv_status sv_store_gc(sv_store *s, int64_t max_bytes, int *removed, int64_t *freed)
{
  return store_gc_except(s, max_bytes, NULL, 0, removed, freed);
}
