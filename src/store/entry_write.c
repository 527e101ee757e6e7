/* Writing an entry: every supervoxel's grid and tree into tmp/ (held by a lock while written),
 * checksummed and fsynced, then one rename into entries/. Whoever renames first wins; debris
 * under the entry's name is cleared first; a failure leaves nothing behind and says so. */
#include "store/store_impl.h"

#include "core/alloc.h"
#include "supervox/atomic_file.h"
#include "supervox/log.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>
#include <xxhash.h>

typedef sv_block_bytes chunk;

static cJSON *numbers(const double *x, int n)
{
  cJSON *a = cJSON_CreateArray();
  for (int i = 0; i < n; ++i)
    cJSON_AddItemToArray(a, cJSON_CreateNumber(x[i]));
  return a;
}

static void add_range(cJSON *o, const char *name, int64_t offset, size_t bytes, const void *data)
{
  char sum[17];
  snprintf(sum, sizeof sum, "%016llx", (unsigned long long)XXH3_64bits(data, bytes));
  cJSON *a = cJSON_AddArrayToObject(o, name);
  cJSON_AddItemToArray(a, cJSON_CreateNumber((double)offset));
  cJSON_AddItemToArray(a, cJSON_CreateNumber((double)bytes));
  cJSON_AddItemToArray(a, cJSON_CreateString(sum));
}

static cJSON *block_json(const sv_volume *v, int b, const chunk *c, int64_t at)
{
  const sv_block *blk = &v->blocks[b];
  const sv_supervoxel *s = &v->layout->sv[blk->supervoxel];
  cJSON *o = cJSON_CreateObject();
  cJSON_AddNumberToObject(o, "id", s->id);
  const double dims[3] = {s->dims[0], s->dims[1], s->dims[2]};
  const double off[3] = {(double)s->offset[0], (double)s->offset[1], (double)s->offset[2]};
  cJSON_AddItemToObject(o, "lo", numbers(s->lo, 3));
  cJSON_AddItemToObject(o, "hi", numbers(s->hi, 3));
  cJSON_AddItemToObject(o, "dims", numbers(dims, 3));
  cJSON_AddItemToObject(o, "origin", numbers(s->origin, 3));
  cJSON_AddItemToObject(o, "spacing", numbers(s->spacing, 3));
  cJSON_AddItemToObject(o, "offset", numbers(off, 3));
  if (blk->active) {
    cJSON_AddNumberToObject(o, "vmin", blk->vmin);
    cJSON_AddNumberToObject(o, "vmax", blk->vmax);
  }
  cJSON_AddNumberToObject(o, "active", (double)blk->active);
  cJSON_AddNumberToObject(o, "nonfinite", (double)blk->nonfinite);
  if (blk->tree) {
    int64_t leaves = 0, empty = 0, homogeneous = 0;
    for (int32_t i = 0; i < blk->tree->nnodes; ++i) {
      leaves += blk->tree->nodes[i].first_child < 0;
      empty += (blk->tree->nodes[i].flags & SV_BONO_EMPTY) != 0;
      homogeneous += (blk->tree->nodes[i].flags & SV_BONO_HOMOGENEOUS) != 0;
    }
    cJSON *t = cJSON_AddObjectToObject(o, "bono");
    cJSON_AddNumberToObject(t, "nodes", blk->tree->nnodes);
    cJSON_AddNumberToObject(t, "leaves", (double)leaves);
    cJSON_AddNumberToObject(t, "empty", (double)empty);
    cJSON_AddNumberToObject(t, "homogeneous", (double)homogeneous);
  }
  add_range(o, "grid", at, c->grid_bytes, c->grid);
  if (c->tree)
    add_range(o, "tree", at + (int64_t)c->grid_bytes, c->tree_bytes, c->tree);
  return o;
}

static cJSON *index_json(const sv_store *s, const sv_key *key, const sv_volume *v, const chunk *chunks,
                         const char *source, double time_value)
{
  char hex[33];
  sv_key_hex(key, hex);
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "format", "supervox-entry");
  cJSON_AddNumberToObject(o, "version", SV_STORE_FORMAT_VERSION);
  cJSON_AddStringToObject(o, "key", hex);
  cJSON_AddNumberToObject(o, "resampler", SV_RESAMPLER_VERSION);
  cJSON_AddNumberToObject(o, "created", (double)time(NULL));
  cJSON_AddStringToObject(o, "source", source ? source : "");
  cJSON_AddStringToObject(o, "field", v->field);
  cJSON_AddNumberToObject(o, "component", v->component);
  cJSON_AddNumberToObject(o, "time", time_value);
  cJSON_AddBoolToObject(o, "half", s->o.half != 0);
  cJSON_AddBoolToObject(o, "gradients", v->gradients != NULL);
  const sv_layout *l = v->layout;
  cJSON *lo = cJSON_AddObjectToObject(o, "layout");
  cJSON_AddNumberToObject(lo, "supervoxels", l->n);
  cJSON_AddBoolToObject(lo, "uniform", l->uniform);
  const double gd[3] = {(double)l->global_dims[0], (double)l->global_dims[1], (double)l->global_dims[2]};
  const double cn[3] = {l->counts[0], l->counts[1], l->counts[2]};
  cJSON_AddItemToObject(lo, "global_dims", numbers(gd, 3));
  cJSON_AddItemToObject(lo, "counts", numbers(cn, 3));
  cJSON_AddItemToObject(lo, "bounds", numbers(l->bounds, 6));
  if (v->active)
    cJSON_AddItemToObject(o, "range", numbers(v->range, 2));
  cJSON_AddNumberToObject(o, "active", (double)v->active);
  cJSON_AddNumberToObject(o, "nonfinite", (double)v->nonfinite);
  cJSON *blocks = cJSON_AddArrayToObject(o, "blocks");
  int64_t at = 0;
  for (int b = 0; b < v->nblocks; ++b) {
    cJSON_AddItemToArray(blocks, block_json(v, b, &chunks[b], at));
    at += (int64_t)(chunks[b].grid_bytes + chunks[b].tree_bytes);
  }
  cJSON_AddNumberToObject(o, "data_bytes", (double)at);
  return o;
}

static sv_status write_data(const char *path, const sv_volume *v, const chunk *chunks)
{
  sv_atomic_file *f = NULL;
  SV_CALL(sv_atomic_open(&f, path));
  sv_status st = SV_OK;
  for (int b = 0; b < v->nblocks && st == SV_OK; ++b) {
    st = sv_atomic_write(f, chunks[b].grid, chunks[b].grid_bytes);
    if (st == SV_OK && chunks[b].tree)
      st = sv_atomic_write(f, chunks[b].tree, chunks[b].tree_bytes);
  }
  if (st == SV_OK)
    return sv_atomic_commit(&f);
  sv_atomic_abort(&f);
  return st;
}

static sv_status write_index(const char *path, cJSON *index)
{
  char *text = cJSON_PrintUnformatted(index);
  SV_CHECK(text, SV_ERR_NOMEM, "out of memory printing a store index");
  const size_t n = strlen(text);
  sv_atomic_file *f = NULL;
  sv_status st = sv_atomic_open(&f, path);
  if (st == SV_OK)
    st = sv_atomic_write(f, text, n);
  if (st == SV_OK)
    st = sv_atomic_printf(f, "\nxxh3 %016llx\n", (unsigned long long)XXH3_64bits(text, n));
  free(text);
  if (st == SV_OK)
    return sv_atomic_commit(&f);
  sv_atomic_abort(&f);
  return st;
}

static sv_status sync_dir(const char *dir)
{
  int fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  SV_CHECK(fd >= 0, SV_ERR_IO, "%s: cannot open: %s", dir, strerror(errno));
  const int r = fsync(fd);
  close(fd);
  SV_CHECK(r == 0, SV_ERR_IO, "%s: fsync failed: %s", dir, strerror(errno));
  return SV_OK;
}

/* 1 when entries/KEY is a whole entry of this key (a valid index naming it, its data file of
 * the right size): another process wrote it. */
static int entry_is_whole(sv_store *s, const sv_key *key)
{
  sv_store_entry *e = NULL;
  const int ok = sv_store_peek_entry(s, key, &e) == SV_OK;
  sv_store_entry_close(&e);
  sv_error_clear();
  return ok;
}

/* tmp/NAME into entries/KEY. What sits there already is a whole entry (written meanwhile by
 * another process: ours is dropped) or debris (removed, and the rename tried once more). */
static sv_status publish(sv_store *s, const sv_key *key, const char *tmp, const char *final_dir)
{
  for (int attempt = 0; attempt < 2; ++attempt) {
    if (rename(tmp, final_dir) == 0) {
      char entries[PATH_MAX];
      SV_CALL(sv_format(entries, sizeof entries, "%s/entries", s->dir));
      return sync_dir(entries);
    }
    const int e = errno;
    if (e != EEXIST && e != ENOTEMPTY && e != ENOTDIR && e != EISDIR)
      return sv_error(SV_ERR_IO, "%s: cannot rename to %s: %s", tmp, final_dir, strerror(e));
    if (entry_is_whole(s, key)) {
      store_remove_tree(tmp); /* another process got there first with the same voxels */
      return SV_OK;
    }
    SV_WARN("store %s: %s is damaged or incomplete; replacing it", s->dir, final_dir);
    SV_CALL(sv_store_discard_broken(s, key));
  }
  return sv_error(SV_ERR_IO, "%s: cannot publish the entry: something keeps taking its place", final_dir);
}

sv_status sv_store_put(sv_store *s, const sv_key *key, const sv_volume *v, const char *source, double time_value)
{
  char final_dir[PATH_MAX], hex[33], name[128], tmp[PATH_MAX], path[PATH_MAX];
  store_remove_leftovers(s); /* of writers that died, before adding more */
  SV_CALL(store_entry_dir(s, key, final_dir, sizeof final_dir));
  if (entry_is_whole(s, key))
    return SV_OK; /* written before, by us or another process */
  sv_key_hex(key, hex);
  store_unique_name(hex, name, sizeof name);
  SV_CALL(sv_format(tmp, sizeof tmp, "%s/tmp/%s", s->dir, name));
  SV_CHECK(mkdir(tmp, 0755) == 0, SV_ERR_IO, "%s: cannot create: %s", tmp, strerror(errno));
  const int hold = store_tmp_hold(tmp);
  if (hold < 0) {
    sv_error_state keep;
    sv_error_save(SV_ERR_IO, &keep);
    store_remove_tree(tmp);
    return sv_error_restore(&keep);
  }

  chunk *chunks = NULL;
  cJSON *index = NULL;
  sv_status st = SV_CALLOC(chunks, (size_t)(v->nblocks ? v->nblocks : 1), "store chunks");
  if (st == SV_OK) {
    sv_error_state err = {SV_OK, ""};
#pragma omp parallel for schedule(dynamic, 1)
    for (int b = 0; b < v->nblocks; ++b) {
      const sv_status r = sv_block_encode(v, b, s->o.compression, s->o.half, &chunks[b]);
      if (r != SV_OK) {
#pragma omp critical(sv_store_put_error)
        if (err.code == SV_OK)
          sv_error_save(r, &err);
      }
    }
    if (err.code != SV_OK)
      st = sv_error_restore(&err);
  }
  if (st == SV_OK)
    st = sv_format(path, sizeof path, "%s/volume.svs", tmp);
  if (st == SV_OK)
    st = write_data(path, v, chunks);
  if (st == SV_OK) {
    index = index_json(s, key, v, chunks, source, time_value);
    st = index ? sv_format(path, sizeof path, "%s/index", tmp) : sv_error(SV_ERR_NOMEM, "out of memory for an index");
  }
  if (st == SV_OK)
    st = write_index(path, index);
  if (st == SV_OK)
    st = sync_dir(tmp);
  if (st == SV_OK)
    st = publish(s, key, tmp, final_dir);
  close(hold); /* after the rename: a cleaner never takes a directory being published */
  if (st != SV_OK) {
    sv_error_state keep;
    sv_error_save(st, &keep);
    store_remove_tree(tmp);
    st = sv_error_restore(&keep);
  }
  for (int b = 0; chunks && b < v->nblocks; ++b) {
    free(chunks[b].grid);
    free(chunks[b].tree);
  }
  free(chunks);
  cJSON_Delete(index);
  if (st == SV_OK && s->o.max_bytes > 0) {
    int removed = 0;
    int64_t freed = 0;
    if (store_gc_except(s, s->o.max_bytes, key, 0, &removed, &freed) == SV_OK && removed)
      SV_INFO("store %s: evicted %d entries (%.1f MB) to stay under %.1f MB", s->dir, removed, (double)freed / 1e6,
              (double)s->o.max_bytes / 1e6);
  }
  return st;
}
