/* Surface indexes in the store (supervox/store.h): indexes/HEX.svx, each the bytes another module
 * encoded, framed and checksummed, written atomically; listed, verified and evicted with the
 * volume entries. */
#include "store/store_impl.h"

#include "core/alloc.h"
#include "supervox/atomic_file.h"
#include "supervox/files.h"
#include "supervox/log.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <xxhash.h>

static const char index_magic[8] = {'S', 'V', 'I', 'N', 'D', 'E', 'X', '1'};
enum { INDEX_FRAME = 8 + 8 + 8 }; /* magic, payload size, then after the payload its checksum */
static const size_t INDEX_MAX = (size_t)1 << 40;

static sv_status index_path(const sv_store *s, const sv_key *key, char *buf, size_t cap)
{
  char hex[33];
  sv_key_hex(key, hex);
  return sv_format(buf, cap, "%s/indexes/%s.svx", s->dir, hex);
}

/* Bytes of the volume entries: what an index must leave room for under the store's limit. */
static sv_status entries_bytes(sv_store *s, int64_t *total)
{
  sv_store_item *items = NULL;
  int n = 0;
  *total = 0;
  SV_CALL(sv_store_list(s, &items, &n));
  for (int i = 0; i < n; ++i)
    *total += items[i].bytes;
  free(items);
  return SV_OK;
}

sv_status sv_store_index_put(sv_store *s, const sv_key *key, const void *bytes, size_t n)
{
  char path[PATH_MAX];
  SV_CALL(index_path(s, key, path, sizeof path));
  if (s->o.max_bytes > 0) { /* volumes first: an index that fits only by evicting one is not kept */
    int64_t volumes = 0;
    SV_CALL(entries_bytes(s, &volumes));
    if (volumes + (int64_t)(n + INDEX_FRAME) > s->o.max_bytes) {
      SV_INFO("%s: a surface index of %.1f MB not kept: the store's limit (%.1f MB) holds its volumes first", path,
              (double)n / 1e6, (double)s->o.max_bytes / 1e6);
      return SV_OK;
    }
  }
  const uint64_t size = n, sum = XXH3_64bits(bytes, n);
  sv_atomic_file *f = NULL;
  SV_CALL(sv_atomic_open(&f, path));
  sv_status st = sv_atomic_write(f, index_magic, sizeof index_magic);
  if (st == SV_OK)
    st = sv_atomic_write(f, &size, sizeof size);
  if (st == SV_OK && n)
    st = sv_atomic_write(f, bytes, n);
  if (st == SV_OK)
    st = sv_atomic_write(f, &sum, sizeof sum);
  if (st != SV_OK) {
    sv_atomic_abort(&f);
    return st;
  }
  SV_CALL(sv_atomic_commit(&f));
  int removed;
  int64_t freed;
  if (s->o.max_bytes > 0 && store_gc_except(s, s->o.max_bytes, key, 1, &removed, &freed) != SV_OK) {
    SV_WARN("%s written; evicting older surface indexes failed: %s", path, sv_last_error()); /* it is kept */
    sv_error_clear();
  }
  return SV_OK;
}

/* The payload of the index file at path (checked: frame, size, checksum) into *bytes, *n. */
static sv_status read_index(const char *path, void **bytes, size_t *n)
{
  char *buf = NULL;
  size_t got = 0;
  SV_CALL(store_read_file(path, INDEX_MAX, &buf, &got));
  uint64_t size = 0, sum = 0;
  int ok = got >= INDEX_FRAME && !memcmp(buf, index_magic, sizeof index_magic);
  if (ok) {
    memcpy(&size, buf + 8, 8);
    ok = size == got - INDEX_FRAME;
  }
  if (ok) {
    memcpy(&sum, buf + 16 + size, 8);
    ok = sum == XXH3_64bits(buf + 16, size);
  }
  if (!ok) {
    free(buf);
    return sv_error(SV_ERR_CORRUPT, "%s: not a whole surface index (its frame, size or checksum)", path);
  }
  memmove(buf, buf + 16, size); /* the payload alone, from the buffer's start */
  *bytes = buf;
  *n = size;
  return SV_OK;
}

sv_status sv_store_index_get(sv_store *s, const sv_key *key, void **bytes, size_t *n)
{
  *bytes = NULL;
  *n = 0;
  char path[PATH_MAX];
  SV_CALL(index_path(s, key, path, sizeof path));
  struct stat before, after;
  const int known = stat(path, &before) == 0;
  const sv_status st = read_index(path, bytes, n);
  if (st == SV_ERR_CORRUPT) {
    char msg[1024];
    snprintf(msg, sizeof msg, "%s", sv_last_error());
    /* only the file read: a writer's good copy renamed in meanwhile is another inode */
    const int same = known && stat(path, &after) == 0 && after.st_ino == before.st_ino && after.st_dev == before.st_dev;
    SV_WARN("%s%s", msg, same ? " (removed)" : "");
    if (same)
      unlink(path);
    return sv_error(SV_ERR_NOT_FOUND, "%s", msg);
  }
  if (st == SV_OK)
    utimensat(AT_FDCWD, path, NULL, 0); /* used now: the last to be evicted */
  return st;
}

sv_status sv_store_index_verify(sv_store *s, const sv_key *key)
{
  char path[PATH_MAX];
  SV_CALL(index_path(s, key, path, sizeof path));
  void *bytes = NULL;
  size_t n = 0;
  const sv_status st = read_index(path, &bytes, &n);
  free(bytes);
  return st;
}

sv_status sv_store_index_remove(sv_store *s, const sv_key *key)
{
  char path[PATH_MAX];
  SV_CALL(index_path(s, key, path, sizeof path));
  SV_CHECK(unlink(path) == 0 || errno == ENOENT, SV_ERR_IO, "%s: cannot remove: %s", path, strerror(errno));
  return SV_OK;
}

sv_status sv_store_index_list(sv_store *s, sv_store_item **items, int *n)
{
  *items = NULL;
  *n = 0;
  char dir[PATH_MAX];
  SV_CALL(sv_format(dir, sizeof dir, "%s/indexes", s->dir));
  DIR *d = opendir(dir);
  if (!d && errno == ENOENT)
    return SV_OK; /* a store from before indexes */
  SV_CHECK(d, SV_ERR_IO, "%s: cannot open: %s", dir, strerror(errno));
  sv_store_item *list = NULL;
  int count = 0, cap = 0;
  sv_status st = SV_OK;
  struct dirent *e;
  while ((e = readdir(d)) != NULL) {
    char hex[33], path[PATH_MAX];
    sv_key key;
    struct stat sb;
    if (strlen(e->d_name) != 36 || strcmp(e->d_name + 32, ".svx"))
      continue; /* a writer's temporary (swept with the inputs'), or not ours */
    memcpy(hex, e->d_name, 32);
    hex[32] = '\0';
    if (sv_key_parse(hex, &key) != SV_OK) {
      sv_error_clear();
      continue;
    }
    if (sv_format(path, sizeof path, "%s/%s", dir, e->d_name) != SV_OK || lstat(path, &sb) != 0 || !S_ISREG(sb.st_mode))
      continue;
    if (count == cap) {
      cap = cap ? 2 * cap : 16;
      SV_TRY(st, SV_REALLOC(list, (size_t)cap, "a store listing"), done);
    }
    memset(&list[count], 0, sizeof list[count]);
    list[count].key = key;
    list[count].bytes = (int64_t)sb.st_size;
    list[count].last_used = (double)sb.st_mtim.tv_sec + 1e-9 * (double)sb.st_mtim.tv_nsec;
    list[count].kind = SV_STORE_INDEX;
    ++count;
  }
  *items = list;
  *n = count;
  list = NULL;
done:
  free(list);
  closedir(d);
  return st;
}
