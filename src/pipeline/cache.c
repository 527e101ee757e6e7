/* Resident volumes: a list, most recently used first, under a byte budget. A few dozen volumes at
 * most are resident (each is megabytes to gigabytes), so a linear search is the right tool. */
#include "pipeline/cache_impl.h"

#include "core/alloc.h"

#include <pthread.h>
#include <stdlib.h>
#include <string.h>

typedef struct cached {
  sv_key key;
  sv_volume *v;
  size_t bytes;
} cached;

typedef struct cached_record {
  sv_key fingerprint;
  sv_input_record rec;
} cached_record;

enum { MAX_RECORDS = 256 };

struct sv_cache {
  pthread_mutex_t lock;
  size_t budget, bytes;
  cached *items; /* most recently used first */
  int n, cap;
  cached_record records[MAX_RECORDS]; /* most recently put first */
  int nrecords;
  int64_t hits, misses, evictions;
  int refs;
};

sv_status sv_cache_create(size_t budget, sv_cache **out)
{
  sv_cache *c;
  SV_CALL(SV_CALLOC(c, 1, "a volume cache"));
  pthread_mutex_init(&c->lock, NULL);
  c->budget = budget;
  c->refs = 1;
  *out = c;
  return SV_OK;
}

void sv_cache_destroy(sv_cache **cp)
{
  sv_cache *c = cp ? *cp : NULL;
  if (!c)
    return;
  *cp = NULL;
  if (__atomic_sub_fetch(&c->refs, 1, __ATOMIC_ACQ_REL) != 0)
    return;
  for (int i = 0; i < c->n; ++i)
    sv_volume_destroy(&c->items[i].v);
  free(c->items);
  pthread_mutex_destroy(&c->lock);
  free(c);
}

sv_cache *pl_cache_retain(sv_cache *c)
{
  __atomic_fetch_add(&c->refs, 1, __ATOMIC_RELAXED);
  return c;
}

static int find(const sv_cache *c, const sv_key *key)
{
  for (int i = 0; i < c->n; ++i)
    if (!memcmp(c->items[i].key.bytes, key->bytes, sizeof key->bytes))
      return i;
  return -1;
}

/* Moves item i to the front (most recently used). */
static void to_front(sv_cache *c, int i)
{
  const cached x = c->items[i];
  memmove(c->items + 1, c->items, sizeof *c->items * (size_t)i);
  c->items[0] = x;
}

sv_volume *sv_cache_get(sv_cache *c, const sv_key *key)
{
  if (!c)
    return NULL;
  pthread_mutex_lock(&c->lock);
  const int i = find(c, key);
  sv_volume *v = NULL;
  if (i >= 0) {
    to_front(c, i);
    v = sv_volume_retain(c->items[0].v);
    ++c->hits;
  } else {
    ++c->misses;
  }
  pthread_mutex_unlock(&c->lock);
  return v;
}

sv_status sv_cache_put(sv_cache *c, const sv_key *key, const sv_volume *v)
{
  const size_t bytes = v ? sv_volume_bytes(v) : 0;
  if (!c || !v || bytes > c->budget)
    return SV_OK;
  sv_status st = SV_OK;
  pthread_mutex_lock(&c->lock);
  int i = find(c, key);
  if (i >= 0) { /* the newer volume of the same key (the same values) replaces it */
    c->bytes -= c->items[i].bytes;
    sv_volume_destroy(&c->items[i].v);
    c->items[i].v = sv_volume_retain(v);
    c->items[i].bytes = bytes;
    c->bytes += bytes;
    to_front(c, i);
  } else if (c->n < c->cap || SV_REALLOC(c->items, (size_t)(c->cap ? 2 * c->cap : 8), "cache entries") == SV_OK) {
    if (c->n == c->cap)
      c->cap = c->cap ? 2 * c->cap : 8;
    c->items[c->n] = (cached){*key, sv_volume_retain(v), bytes};
    to_front(c, c->n++);
    c->bytes += bytes;
  } else {
    st = sv_error(SV_ERR_NOMEM, "out of memory for the resident cache's table: the volume is not kept");
  }
  while (c->bytes > c->budget && c->n > 0) { /* least recently used last */
    cached *last = &c->items[--c->n];
    c->bytes -= last->bytes;
    sv_volume_destroy(&last->v);
    ++c->evictions;
  }
  pthread_mutex_unlock(&c->lock);
  return st;
}

void sv_cache_stats_get(sv_cache *c, sv_cache_stats *out)
{
  memset(out, 0, sizeof *out);
  if (!c)
    return;
  pthread_mutex_lock(&c->lock);
  *out = (sv_cache_stats){c->bytes, c->budget, c->n, c->hits, c->misses, c->evictions};
  pthread_mutex_unlock(&c->lock);
}

sv_status pl_cache_record_get(sv_cache *c, const sv_key *fp, sv_input_record *rec)
{
  sv_status st = SV_ERR_NOT_FOUND;
  pthread_mutex_lock(&c->lock);
  for (int i = 0; i < c->nrecords; ++i)
    if (!memcmp(c->records[i].fingerprint.bytes, fp->bytes, sizeof fp->bytes)) {
      *rec = c->records[i].rec;
      st = SV_OK;
      break;
    }
  pthread_mutex_unlock(&c->lock);
  return st;
}

void pl_cache_record_put(sv_cache *c, const sv_key *fp, const sv_input_record *rec)
{
  pthread_mutex_lock(&c->lock);
  int i = 0;
  while (i < c->nrecords && memcmp(c->records[i].fingerprint.bytes, fp->bytes, sizeof fp->bytes))
    ++i;
  if (i == c->nrecords && c->nrecords < MAX_RECORDS)
    ++c->nrecords;
  if (i == c->nrecords) /* full: the oldest goes */
    i = c->nrecords - 1;
  memmove(c->records + 1, c->records, sizeof *c->records * (size_t)i);
  c->records[0] = (cached_record){*fp, *rec};
  pthread_mutex_unlock(&c->lock);
}
