/* supervox store: see and check what the volume store holds. */
#include "cli.h"
#include "commands.h"

#include "supervox/log.h"
#include "supervox/store.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static void when(double t, char *buf, size_t cap)
{
  const time_t s = (time_t)t;
  struct tm tm;
  gmtime_r(&s, &tm);
  strftime(buf, cap, "%Y-%m-%d %H:%M:%S", &tm);
}

static int64_t sum_active(const sv_store_entry *e)
{
  int64_t n = 0;
  for (int b = 0; b < sv_store_entry_blocks(e); ++b)
    n += sv_store_entry_block(e, b)->active;
  return n;
}

static int do_ls(sv_store *s, int json)
{
  sv_store_item *items = NULL;
  int n = 0;
  if (sv_store_list(s, &items, &n) != SV_OK)
    return report_failure();
  cJSON *arr = json ? cJSON_CreateArray() : NULL;
  int64_t total = 0;
  if (!json)
    printf("%-32s  %10s  %-19s  %5s  %-16s  %s\n", "key", "MB", "last used (UTC)", "svox", "field", "source");
  for (int i = 0; i < n; ++i) {
    char hex[33], t[32];
    sv_key_hex(&items[i].key, hex);
    when(items[i].last_used, t, sizeof t);
    total += items[i].bytes;
    sv_store_entry *e = NULL;
    const int ok = !items[i].no_index && sv_store_peek_entry(s, &items[i].key, &e) == SV_OK;
    if (items[i].no_index)
      sv_error(SV_ERR_CORRUPT, "no index: debris of a broken write (supervox store gc removes it)");
    if (json) {
      cJSON *o = cJSON_CreateObject();
      cJSON_AddStringToObject(o, "key", hex);
      cJSON_AddStringToObject(o, "kind", "volume");
      cJSON_AddNumberToObject(o, "bytes", (double)items[i].bytes);
      cJSON_AddNumberToObject(o, "last_used", items[i].last_used);
      cJSON_AddBoolToObject(o, "readable", ok);
      if (ok) {
        cJSON_AddStringToObject(o, "field", sv_store_entry_field(e));
        cJSON_AddStringToObject(o, "source", sv_store_entry_source(e));
        cJSON_AddNumberToObject(o, "supervoxels", sv_store_entry_blocks(e));
      }
      cJSON_AddItemToArray(arr, o);
    } else {
      printf("%-32s  %10.2f  %-19s  %5d  %-16s  %s\n", hex, (double)items[i].bytes / 1e6, t,
             ok ? sv_store_entry_blocks(e) : 0, ok ? sv_store_entry_field(e) : "(damaged)",
             ok ? sv_store_entry_source(e) : sv_last_error());
    }
    sv_store_entry_close(&e);
  }
  free(items);
  /* the surface indexes (interval structures), after the volumes */
  int ni = 0;
  if (sv_store_index_list(s, &items, &ni) != SV_OK)
    return report_failure();
  for (int i = 0; i < ni; ++i) {
    char hex[33], t[32];
    sv_key_hex(&items[i].key, hex);
    when(items[i].last_used, t, sizeof t);
    total += items[i].bytes;
    const int ok = sv_store_index_verify(s, &items[i].key) == SV_OK;
    if (json) {
      cJSON *o = cJSON_CreateObject();
      cJSON_AddStringToObject(o, "key", hex);
      cJSON_AddStringToObject(o, "kind", "surface index");
      cJSON_AddNumberToObject(o, "bytes", (double)items[i].bytes);
      cJSON_AddNumberToObject(o, "last_used", items[i].last_used);
      cJSON_AddBoolToObject(o, "readable", ok);
      cJSON_AddItemToArray(arr, o);
    } else {
      printf("%-32s  %10.2f  %-19s  %5s  %-16s  %s\n", hex, (double)items[i].bytes / 1e6, t, "-",
             ok ? "(surface index)" : "(damaged)", ok ? "an isosurface's interval structure" : sv_last_error());
    }
  }
  free(items);
  if (json) {
    char *text = cJSON_Print(arr);
    puts(text);
    free(text);
    cJSON_Delete(arr);
  } else {
    printf("%d entries, %d surface indexes, %.2f MB in %s\n", n, ni, (double)total / 1e6, sv_store_dir(s));
  }
  return 0;
}

static int do_info(sv_store *s, const char *hex)
{
  sv_key key;
  sv_store_entry *e = NULL;
  if (sv_key_parse(hex, &key) != SV_OK || sv_store_peek_entry(s, &key, &e) != SV_OK)
    return report_failure();
  const sv_layout *l = sv_store_entry_layout(e);
  const int n = sv_store_entry_blocks(e);
  int64_t samples = 0, nodes = 0, empty = 0;
  double lo = INFINITY, hi = -INFINITY;
  for (int b = 0; b < n; ++b) {
    const sv_store_block_info *bi = sv_store_entry_block(e, b);
    samples += (int64_t)bi->sv.dims[0] * bi->sv.dims[1] * bi->sv.dims[2];
    nodes += bi->bono_nodes;
    empty += bi->bono_empty;
    if (bi->active) {
      lo = fmin(lo, bi->vmin);
      hi = fmax(hi, bi->vmax);
    }
  }
  printf("entry        %s in %s\n", hex, sv_store_dir(s));
  printf("source       %s, field '%s'\n", sv_store_entry_source(e), sv_store_entry_field(e));
  printf("layout       %d supervoxels%s, bounds [%.6g, %.6g] x [%.6g, %.6g] x [%.6g, %.6g]\n", l->n,
         l->uniform ? " on one lattice" : "", l->bounds[0], l->bounds[1], l->bounds[2], l->bounds[3], l->bounds[4],
         l->bounds[5]);
  if (l->uniform)
    printf("lattice      %lld x %lld x %lld samples, %d x %d x %d supervoxels\n", (long long)l->global_dims[0],
           (long long)l->global_dims[1], (long long)l->global_dims[2], l->counts[0], l->counts[1], l->counts[2]);
  printf("samples      %lld, active %lld, value range [%.6g, %.6g]\n", (long long)samples, (long long)sum_active(e), lo,
         hi);
  printf("BONO         %lld nodes, %lld empty\n", (long long)nodes, (long long)empty);
  printf("size         %.2f MB on disk (%.2f MB as dense float32)\n", (double)sv_store_entry_bytes(e) / 1e6,
         (double)samples * 4e-6);
  sv_store_entry_close(&e);
  return 0;
}

static int do_verify(sv_store *s, const char *hex, int remove_bad)
{
  sv_store_item *items = NULL;
  int n = 0, bad = 0;
  sv_key only;
  if ((hex && sv_key_parse(hex, &only) != SV_OK) || sv_store_list(s, &items, &n) != SV_OK)
    return report_failure();
  if (hex) { /* that one, debris under its name included */
    int k = 0;
    for (int i = 0; i < n; ++i)
      if (!memcmp(items[i].key.bytes, only.bytes, 16))
        items[k++] = items[i];
    n = k;
    sv_store_item *idx = NULL;
    int ni = 0, found = 0;
    if (n == 0 && sv_store_index_list(s, &idx, &ni) == SV_OK)
      for (int i = 0; i < ni; ++i)
        found |= !memcmp(idx[i].key.bytes, only.bytes, 16);
    free(idx);
    if (n == 0 && !found) {
      free(items);
      fprintf(stderr, "supervox: error: store %s has no entry %s\n", sv_store_dir(s), hex);
      return 1;
    }
  }
  for (int i = 0; i < n; ++i) {
    char k[33];
    sv_key_hex(&items[i].key, k);
    sv_store_entry *e = NULL;
    sv_status st = items[i].no_index ? sv_error(SV_ERR_CORRUPT, "no index: debris of a broken write")
                                     : sv_store_peek_entry(s, &items[i].key, &e);
    if (st == SV_OK)
      st = sv_store_entry_verify(e);
    sv_store_entry_close(&e);
    if (st == SV_OK) {
      printf("ok       %s\n", k);
      continue;
    }
    if (st != SV_ERR_CORRUPT) { /* gone meanwhile, out of memory, an I/O error: not the entry's fault */
      printf("unread   %s: %s\n", k, sv_last_error());
      ++bad;
      continue;
    }
    ++bad;
    printf("damaged  %s: %s%s\n", k, sv_last_error(), remove_bad ? " (removed)" : "");
    if (remove_bad && sv_store_remove(s, &items[i].key) != SV_OK)
      fprintf(stderr, "supervox: warning: %s\n", sv_last_error());
  }
  free(items);
  int ni = 0, ibad = 0; /* and the surface indexes: their frame and checksum */
  if (sv_store_index_list(s, &items, &ni) != SV_OK)
    return report_failure();
  int checked = 0;
  for (int i = 0; i < ni; ++i) {
    if (hex && memcmp(items[i].key.bytes, only.bytes, 16))
      continue;
    char k[33];
    sv_key_hex(&items[i].key, k);
    ++checked;
    const sv_status st = sv_store_index_verify(s, &items[i].key);
    if (st == SV_OK) {
      printf("ok       %s (surface index)\n", k);
      continue;
    }
    ++ibad;
    printf("%s %s: %s%s\n", st == SV_ERR_CORRUPT ? "damaged " : "unread  ", k, sv_last_error(),
           remove_bad && st == SV_ERR_CORRUPT ? " (removed)" : "");
    if (remove_bad && st == SV_ERR_CORRUPT && sv_store_index_remove(s, &items[i].key) != SV_OK)
      fprintf(stderr, "supervox: warning: %s\n", sv_last_error());
  }
  free(items);
  printf("%d entries checked, %d damaged; %d surface indexes checked, %d damaged\n", n, bad, checked, ibad);
  return bad || ibad ? 1 : 0;
}

int cmd_store(int argc, char **argv)
{
  const char *dir = NULL, *max = NULL;
  int json = 0, remove_bad = 0;
  sv_option opts[] = {
    {"store", 0, SV_OPTION_STRING, &dir, NULL, "DIR",
     "volume store (default $SUPERVOX_STORE, else $XDG_CACHE_HOME/supervox, else ~/.cache/supervox)", 1, 0},
    {"max", 0, SV_OPTION_STRING, &max, NULL, "SIZE", "gc: evict least recently used entries beyond SIZE (500M, 2G)", 1, 0},
    {"remove", 0, SV_OPTION_FLAG, &remove_bad, NULL, NULL, "verify: remove damaged entries", 1, 0},
    {"json", 'j', SV_OPTION_FLAG, &json, NULL, NULL, "ls: print JSON", 1, 0},
    {0},
  };
  const cli_command cmd = {"store", "ls|info KEY|verify [KEY]|gc [options]",
                           "See and check the volume store: list entries (least recently used first), describe one, "
                           "verify checksums and contents, evict.",
                           "verify exits with 1 when an entry is damaged. gc removes leftovers of interrupted writes "
                           "and, with --max, least recently used entries until the rest fit.",
                           opts, 1, 2};
  char **pos;
  int npos;
  int r = cli_parse(&cmd, argc, argv, &pos, &npos);
  if (r != 0)
    return r > 0 ? 0 : 2;
  const char *action = pos[0];
  if (strcmp(action, "ls") && strcmp(action, "info") && strcmp(action, "verify") && strcmp(action, "gc")) {
    fprintf(stderr, "supervox store: unknown action '%s' (ls, info, verify, gc)\n", action);
    return 2;
  }
  if (!strcmp(action, "info") && npos != 2) {
    fprintf(stderr, "supervox store info: which KEY? (see supervox store ls)\n");
    return 2;
  }
  sv_store_options so;
  sv_store_options_init(&so);
  so.dir = dir;
  sv_store *s = NULL;
  if (sv_store_open(&so, &s) != SV_OK)
    return report_failure();
  int status = 0;
  if (!strcmp(action, "ls"))
    status = do_ls(s, json);
  else if (!strcmp(action, "info"))
    status = do_info(s, pos[1]);
  else if (!strcmp(action, "verify"))
    status = do_verify(s, npos > 1 ? pos[1] : NULL, remove_bad);
  else {
    int64_t limit = INT64_MAX, freed = 0;
    int removed = 0;
    if (max && sv_parse_size(max, &limit) != SV_OK) {
      sv_store_close(&s);
      fprintf(stderr, "supervox store: %s\n", sv_last_error());
      return 2;
    }
    if (sv_store_gc(s, limit, &removed, &freed) != SV_OK)
      status = report_failure();
    else
      printf("removed %d entries (debris included), %.2f MB\n", removed, (double)freed / 1e6);
  }
  sv_store_close(&s);
  return status;
}
