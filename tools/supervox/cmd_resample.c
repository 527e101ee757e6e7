/* supervox resample: a mesh into supervoxels with BONO trees, and what it took. */
#include "cli.h"
#include "commands.h"
#include "outputs.h"

#include "supervox/log.h"
#include "supervox/pipeline.h"
#include "supervox/source_options.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>

typedef struct tree_counts {
  int64_t nodes, leaves, homogeneous, empty;
  size_t bytes;
} tree_counts;

static tree_counts count_trees(const sv_volume *v)
{
  tree_counts c = {0};
  for (int b = 0; b < v->nblocks; ++b) {
    const sv_bono *t = v->blocks[b].tree;
    if (!t)
      continue;
    c.nodes += t->nnodes;
    c.bytes += 8 + 24 + (size_t)t->nnodes * 44 + 4;
    for (int32_t i = 0; i < t->nnodes; ++i) {
      c.leaves += t->nodes[i].first_child < 0;
      c.homogeneous += (t->nodes[i].flags & SV_BONO_HOMOGENEOUS) != 0;
      c.empty += (t->nodes[i].flags & SV_BONO_EMPTY) != 0;
    }
  }
  return c;
}

static void print_json(const char *file, const sv_source_options *rq, const sv_volume *v, const sv_source_report *res,
                       const sv_store *store)
{
  const sv_layout *l = v->layout;
  const int from_store = res->origin == SV_ORIGIN_STORE;
  const sv_resample_stats *s = &res->stats;
  const tree_counts tc = count_trees(v);
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  const int64_t samples = sv_volume_samples(v);
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "file", file);
  cJSON_AddStringToObject(o, "field", rq->field);
  cJSON_AddNumberToObject(o, "supervoxels", l->n);
  cJSON *gd = cJSON_AddArrayToObject(o, "lattice");
  for (int d = 0; d < 3; ++d)
    cJSON_AddItemToArray(gd, cJSON_CreateNumber((double)l->global_dims[d]));
  cJSON *bb = cJSON_AddArrayToObject(o, "bounds");
  for (int d = 0; d < 6; ++d)
    cJSON_AddItemToArray(bb, cJSON_CreateNumber(l->bounds[d]));
  cJSON_AddNumberToObject(o, "samples", (double)samples);
  cJSON_AddNumberToObject(o, "active", (double)v->active);
  cJSON_AddNumberToObject(o, "nonfinite", (double)v->nonfinite);
  cJSON *rg = cJSON_AddArrayToObject(o, "range");
  cJSON_AddItemToArray(rg, cJSON_CreateNumber(v->range[0]));
  cJSON_AddItemToArray(rg, cJSON_CreateNumber(v->range[1]));
  if (!from_store && !res->is_grid) {
    cJSON_AddNumberToObject(o, "cells_used", (double)s->cells_used);
    cJSON_AddNumberToObject(o, "cells_degenerate", (double)s->cells_degenerate);
    cJSON_AddNumberToObject(o, "cells_inverted", (double)s->cells_inverted);
    cJSON_AddNumberToObject(o, "cells_ghost", (double)s->cells_ghost);
    cJSON_AddNumberToObject(o, "map_bytes", (double)res->map_bytes);
  }
  cJSON_AddStringToObject(o, "gradients", sv_gradients_name(res->gradients));
  cJSON_AddNumberToObject(o, "bono_nodes", (double)tc.nodes);
  cJSON_AddNumberToObject(o, "bono_leaves", (double)tc.leaves);
  cJSON_AddNumberToObject(o, "bono_homogeneous", (double)tc.homogeneous);
  cJSON_AddNumberToObject(o, "bono_empty", (double)tc.empty);
  cJSON_AddNumberToObject(o, "bono_bytes", (double)tc.bytes);
  if (store) {
    char hex[33];
    sv_key_hex(&res->key, hex);
    cJSON *so = cJSON_AddObjectToObject(o, "store");
    cJSON_AddStringToObject(so, "dir", sv_store_dir(store));
    cJSON_AddStringToObject(so, "key", hex);
    cJSON_AddBoolToObject(so, "hit", from_store);
    cJSON_AddBoolToObject(so, "written", res->stored);
  }
  cJSON *tm = cJSON_AddObjectToObject(o, "seconds");
  cJSON_AddNumberToObject(tm, "fingerprint", res->seconds.fingerprint);
  cJSON_AddNumberToObject(tm, "read", res->seconds.read);
  cJSON_AddNumberToObject(tm, "hash", res->seconds.hash);
  cJSON_AddNumberToObject(tm, "load", res->seconds.load);
  cJSON_AddNumberToObject(tm, "resample", res->seconds.resample);
  cJSON_AddNumberToObject(tm, "bin", s->seconds_bin);
  cJSON_AddNumberToObject(tm, "locate", s->seconds_locate);
  cJSON_AddNumberToObject(tm, "gradients", res->seconds.gradients);
  cJSON_AddNumberToObject(tm, "bono", res->seconds.bono);
  cJSON_AddNumberToObject(tm, "store", res->seconds.store);
  cJSON_AddNumberToObject(tm, "before_render", sv_stage_times_total(&res->seconds));
  cJSON_AddNumberToObject(o, "peak_rss_bytes", (double)ru.ru_maxrss * 1024.0);
  char *text = cJSON_Print(o);
  puts(text);
  free(text);
  cJSON_Delete(o);
}

static void print_text(const char *file, const sv_source_options *rq, const sv_volume *v, const sv_source_report *res,
                       const sv_store *store, int step)
{
  const sv_layout *l = v->layout;
  const int from_store = res->origin == SV_ORIGIN_STORE;
  const sv_resample_stats *s = &res->stats;
  const tree_counts tc = count_trees(v);
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  const int64_t samples = sv_volume_samples(v);
  printf("%s: field '%s'%s, step %d\n", file, rq->field, rq->component >= 0 ? " (one component)" : "", step);
  printf("supervoxels  %d, lattice %lld x %lld x %lld over [%.6g, %.6g] x [%.6g, %.6g] x [%.6g, %.6g]\n", l->n,
         (long long)l->global_dims[0], (long long)l->global_dims[1], (long long)l->global_dims[2], l->bounds[0],
         l->bounds[1], l->bounds[2], l->bounds[3], l->bounds[4], l->bounds[5]);
  printf("samples      %lld, active %lld (%.1f%%), value range [%.6g, %.6g]\n", (long long)samples,
         (long long)v->active, 100.0 * (double)v->active / (double)(samples ? samples : 1), v->range[0], v->range[1]);
  if (!from_store && !res->is_grid)
    printf("cells        %lld used, %lld degenerate (skipped), %lld inverted, %lld ghost (not used)\n",
           (long long)s->cells_used, (long long)s->cells_degenerate, (long long)s->cells_inverted,
           (long long)s->cells_ghost);
  if (v->nonfinite)
    printf("non-finite   %lld samples left out (NaN or Inf inputs)\n", (long long)v->nonfinite);
  printf("BONO         %lld nodes (%lld leaves, %lld homogeneous, %lld empty), %.1f KB serialized\n",
         (long long)tc.nodes, (long long)tc.leaves, (long long)tc.homogeneous, (long long)tc.empty,
         (double)tc.bytes / 1024.0);
  if (store) {
    char hex[33];
    sv_key_hex(&res->key, hex);
    printf("store        %s: entry %s %s\n", sv_store_dir(store), hex,
           from_store ? "loaded (no read, no resampling)" : res->stored ? "written" : "not written");
  }
  if (from_store)
    printf("time         fingerprint %.3f s, load %.3f s\n", res->seconds.fingerprint, res->seconds.load);
  else
    printf("time         read %.3f s, hash %.3f s, %s %.3f s (bin %.3f, locate and interpolate %.3f), gradients %.3f s, "
           "BONO %.3f s, store %.3f s\n",
           res->seconds.read, res->seconds.hash, res->is_grid ? "import" : "resample", res->seconds.resample, s->seconds_bin,
           s->seconds_locate, res->seconds.gradients, res->seconds.bono, res->seconds.store);
  printf("memory       %.1f MB of samples, peak %.1f MB\n", (double)samples * 4.0 / 1e6, (double)ru.ru_maxrss / 1024.0);
  if (res->map_bytes)
    printf("             map %.1f MB\n", (double)res->map_bytes / 1e6);
}

int cmd_resample(int argc, char **argv)
{
  const char *field = NULL, *counts = NULL, *res = NULL, *clip = NULL, *gradients = NULL, *raw = NULL;
  const char *store_dir = NULL, *store_max = NULL, *compression = NULL;
  int step = 0, component = -1, outside = 0, leaf = 8, json = 0, no_store = 0, half = 0;
  double voxel_size = 0, tol = 0;
  sv_option opts[] = {
    {"field", 'f', SV_OPTION_STRING, &field, NULL, "NAME", "point or cell array to resample, or grid of a .vdb (required)", 1, 0},
    SV_VOLUME_LATTICE_OPTIONS(component, step, res, voxel_size, counts, clip, outside),
    {"gradients", 'g', SV_OPTION_STRING, &gradients, "none", "HOW",
     "none, vertex (interpolated vertex gradients), central, or auto (the more accurate of the two here)", 1, 0},
    {"leaf", 0, SV_OPTION_INT, &leaf, "8", "L", "BONO leaf size in cells (a power of two)", 2, 64},
    {"tolerance", 0, SV_OPTION_DOUBLE, &tol, "0", "T", "BONO: merge nodes whose values vary by at most T", 0, 1e300},
    SV_VOLUME_STORE_OPTIONS(store_dir, no_store, store_max),
    {"compression", 0, SV_OPTION_STRING, &compression, "blosc", "C", "store grids with blosc, zip or none", 1, 0},
    {"half", 0, SV_OPTION_FLAG, &half, NULL, NULL, "store values as 16-bit floats (lossy; kept apart from full entries)", 1, 0},
    {"raw", 0, SV_OPTION_STRING, &raw, NULL, "OUT", "write the lattice as raw float32, x fastest, NaN outside", 1, 0},
    {"json", 'j', SV_OPTION_FLAG, &json, NULL, NULL, "print the summary as JSON", 1, 0},
    {0},
  };
  const cli_command cmd = {"resample", "FILE --field NAME [options]",
                           "Resample a mesh (or import a .vdb grid) into supervoxels with BONO trees, keep them in "
                           "the volume store, and report what it took.",
                           "Supervoxels share their boundary samples. Samples outside the mesh stay inactive. A "
                           "second run with the same input, field and layout loads the volume from the store "
                           "instead of reading and resampling; any change to the input's content, the field, the "
                           "layout or the options makes a new entry.",
                           opts, 1, 1};
  char **pos;
  int npos;
  int r = cli_parse(&cmd, argc, argv, &pos, &npos);
  if (r != 0)
    return r > 0 ? 0 : 2;
  if (!field) {
    fprintf(stderr, "supervox resample: --field is required (see --help)\n");
    return 2;
  }
  sv_source_options rq;
  const sv_volume_args va = {field, counts, res, clip, gradients, component, step, voxel_size, outside};
  if (sv_volume_args_parse(&va, &rq) != SV_OK) {
    cli_say("supervox resample: %s\n", sv_last_error());
    return 2;
  }
  if (raw && cli_output_check_of(pos[0], outside, raw) != SV_OK)
    return report_failure();
  rq.leaf = leaf;
  rq.tol = tol;
  sv_store *store = NULL;
  sv_source *src = NULL;
  const sv_volume *v = NULL;
  int status = 0;
  if (sv_volume_open_store(store_dir, no_store, store_max, compression, half, &store) != SV_OK) {
    status = report_failure();
    goto done;
  }
  rq.store = store;
  if (sv_source_create_file(MPI_COMM_NULL, pos[0], &rq, &src) != SV_OK || sv_source_volume(src, step, &v) != SV_OK ||
      (raw && sv_volume_write_raw(v, raw) != SV_OK)) {
    status = report_failure();
    goto done;
  }
  const sv_source_report *rep = sv_source_last(src);
  if (json)
    print_json(pos[0], &rq, v, rep, store);
  else
    print_text(pos[0], &rq, v, rep, store, step);
  if (rep->store_failed) { /* the store is this command's output: not writing it is a failure */
    fprintf(stderr, "supervox: error: the volume was resampled but not stored (see the warning above)\n");
    status = 1;
  }
done:
  sv_source_destroy(&src);
  sv_store_close(&store);
  return status;
}
