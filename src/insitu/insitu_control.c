/* The in situ control file: the batch control file's schema (docs/control.md) read into the
 * datasets and images an execute makes (insitu.h, docs/insitu.md). */
#include "insitu_impl.h"

#include "supervox/image.h"
#include "supervox/log.h"
#include "supervox/movie.h"

#include <cjson/cJSON.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* `supervox render` options that mean nothing beside a simulation (its steps are the series). */
static const char *const not_in_situ[] = {"file", "frames", "orbit", "camera-path", "fps", "time-steps", "repeat", "json",
                                          "replay", "reference", "partition", "ownership", "step",
                                          "allow-outside-pieces", NULL};
/* What makes the volume: a dataset's, which its images share. */
static const char *const dataset_only[] = {"resolution", "voxel-size", "supervoxels", "clip", "gradients", "store",
                                           "no-store", "store-max", "every", "name", "compositing", "imbalance", "cuts",
                                           "no-rebalance", NULL};
/* Keys with places of their own. */
static const char *const own_keys[] = {"images", "output", NULL};

static int listed(const char *name, const char *const *list)
{
  for (; *list; ++list)
    if (!strcmp(name, *list))
      return 1;
  return 0;
}

/* The rows of everything in situ takes, aimed at a. */
#define INSITU_ROWS(a)                                                                                                 \
  {"field", 'f', SV_OPTION_STRING, &(a).field, NULL, "NAME", "the field drawn (required)", 1, 0},                      \
      SV_VOLUME_LATTICE_OPTIONS((a).component, (a).step, (a).resolution, (a).voxel_size, (a).counts, (a).clip,         \
                                (a).outside),                                                                          \
      SV_PICTURE_OPTIONS((a).pic), SV_PICTURE_DETAIL_OPTIONS((a).pic),                                                 \
      {"gradients", 'g', SV_OPTION_STRING, &(a).gradients, "none", "HOW", "none, vertex, central, auto", 1, 0},        \
      SV_VOLUME_STORE_OPTIONS((a).store_dir, (a).no_store, (a).store_max),                                             \
      {"compositing", 0, SV_OPTION_STRING, &(a).compositing, "direct", "HOW", "direct or binary-swap", 1, 0},          \
      {"imbalance", 0, SV_OPTION_DOUBLE, &(a).imbalance, "0.05", "T", "repartition threshold", 0, 1e6},                \
      {"cuts", 0, SV_OPTION_INT, &(a).max_cuts, "-1", "N", "supervoxels a repartition may cut", -1, 1 << 20},          \
      {"no-rebalance", 0, SV_OPTION_FLAG, &(a).no_rebalance, NULL, NULL, "no load repartition", 1, 0},                 \
      {"every", 0, SV_OPTION_INT, &(a).every, "1", "N", "make the outputs every N simulation steps", 1, 1e9},          \
      {"name", 0, SV_OPTION_STRING, &(a).name, NULL, "NAME", "the simulation's name in messages and the store", 1, 0}

typedef struct visit_state {
  sv_insitu *ctx;
  const sv_option *rows;
  const char *where;
} visit_state;

static const char *keep(sv_insitu *ctx, const char *text)
{
  if (ctx->nstrings == ctx->cap_strings) {
    const int cap = ctx->cap_strings ? 2 * ctx->cap_strings : 64;
    char **s = realloc(ctx->strings, sizeof *s * (size_t)cap);
    if (!s)
      return NULL;
    ctx->strings = s;
    ctx->cap_strings = cap;
  }
  char *c = strdup(text);
  if (c)
    ctx->strings[ctx->nstrings++] = c;
  return c;
}

static sv_status visit(const char *name, const char *value, void *user)
{
  const visit_state *vs = user;
  SV_CHECK(!listed(name, not_in_situ), SV_ERR_ARG, "%s: \"%s\" is a `supervox render` option that in situ does not take%s",
           vs->where, name, !strcmp(name, "file") ? " (the simulation is the dataset)" : "");
  const sv_option *row = sv_option_find(vs->rows, name);
  if (!row) {
    const char *names[256];
    int n = 0;
    for (const sv_option *r = vs->rows; r->name && n < 256; ++r)
      names[n++] = r->name;
    const char *near = sv_closest_name(name, names, n);
    return sv_error(SV_ERR_ARG, "%s: unknown key \"%s\"%s%s%s", vs->where, name, near ? "; did you mean \"" : "",
                    near ? near : "", near ? "\"?" : "");
  }
  const char *kept = value ? keep(vs->ctx, value) : NULL;
  SV_CHECK(kept || !value, SV_ERR_NOMEM, "%s: out of memory", vs->where);
  if (sv_option_set(row, kept) != SV_OK)
    return sv_error_prefix(SV_ERR_ARG, "%s", vs->where);
  return SV_OK;
}

/* a set from its defaults, then from each of objs in turn (later ones win). */
static sv_status args_of(sv_insitu *ctx, const cJSON *const *objs, int n, const char *where, insitu_args *a)
{
  memset(a, 0, sizeof *a);
  const sv_option rows[] = {INSITU_ROWS(*a), {0}};
  SV_CALL(sv_options_set_defaults(rows));
  visit_state vs = {ctx, rows, where};
  for (int i = 0; i < n; ++i)
    if (objs[i])
      SV_CALL(sv_json_options(objs[i], where, own_keys, visit, &vs));
  return SV_OK;
}

static char *joined(const char *dir, const char *path)
{
  const size_t n = strlen(dir) + strlen(path) + 2;
  char *s = malloc(n);
  if (s)
    snprintf(s, n, "%s%s%s", path[0] == '/' || !dir[0] ? "" : dir, path[0] == '/' || !dir[0] ? "" : "/", path);
  return s;
}

/* An output's format and folder, before the first step rather than at it (rank 0's file system). */
static sv_status check_output(const char *where, const char *out)
{
  SV_CHECK(!sv_movie_is_movie(out), SV_ERR_UNSUPPORTED, "%s: \"output\" %s: in situ writes images and .vdb grids, not movies",
           where, out);
  const char *dot = strrchr(out, '.');
  if (!(dot && !strcmp(dot, ".vdb")) && sv_image_check_format(out) != SV_OK)
    return sv_error_prefix(SV_ERR_ARG, "%s: \"output\"", where);
  char dir[4096];
  const char *slash = strrchr(out, '/');
  snprintf(dir, sizeof dir, "%.*s", slash ? (int)(slash - out) + (slash == out) : 1, slash ? out : ".");
  SV_CHECK(access(dir, W_OK) == 0, SV_ERR_IO, "%s: \"output\" %s: cannot write into %s: %s", where, out, dir,
           strerror(errno));
  return SV_OK;
}

static sv_status read_image(sv_insitu *ctx, insitu_dataset *d, const cJSON *defaults, const cJSON *ds, const cJSON *im,
                            const char *dir, int i)
{
  char where[4200]; /* the control file's path and the place in it */
  snprintf(where, sizeof where, "%s: %s.images[%d]", ctx->control, d->where, i);
  SV_CHECK(cJSON_IsObject(im), SV_ERR_FORMAT, "%s: an image must be an object", where);
  const cJSON *k;
  cJSON_ArrayForEach(k, im)
  {
    char name[128];
    snprintf(name, sizeof name, "%s", k->string);
    for (char *p = name; *p; ++p)
      *p = *p == '_' ? '-' : *p;
    SV_CHECK(!listed(name, dataset_only), SV_ERR_ARG,
             "%s: \"%s\" makes the volume, which a dataset's images share in situ: give it in the dataset", where,
             k->string);
  }
  const cJSON *output = cJSON_GetObjectItemCaseSensitive(im, "output");
  SV_CHECK(cJSON_IsString(output) && output->valuestring[0], SV_ERR_FORMAT, "%s: an image needs \"output\" (a file name)",
           where);
  insitu_args a;
  const cJSON *objs[3] = {defaults, ds, im};
  SV_CALL(args_of(ctx, objs, 3, where, &a));
  insitu_image *img = &d->images[i];
  img->component = a.component;
  if (sv_picture_parse(&a.pic, &img->pic) != SV_OK)
    return sv_error_prefix(SV_ERR_ARG, "%s", where);
  if (img->pic.preset) { /* read now, not at the first step that is due */
    sv_preset p;
    if (sv_preset_read(img->pic.preset, img->pic.preset_name, &p) != SV_OK)
      return sv_error_prefix(SV_ERR_ARG, "%s: \"preset\"", where);
    sv_preset_free(&p);
  }
  SV_CHECK((img->output = joined(dir, output->valuestring)), SV_ERR_NOMEM, "%s: out of memory", where);
  const char *dot = strrchr(img->output, '.');
  img->vdb = dot && !strcmp(dot, ".vdb");
  SV_CHECK(a.field, SV_ERR_ARG, "%s: no \"field\" (in the image, its dataset or the defaults)", where);
  SV_CHECK((img->field = strdup(a.field)), SV_ERR_NOMEM, "%s: out of memory", where);
  return ctx->rank == 0 ? check_output(where, img->output) : SV_OK;
}

static sv_status read_dataset(sv_insitu *ctx, insitu_dataset *d, const cJSON *defaults, const cJSON *ds, const char *dir,
                              int index)
{
  snprintf(d->where, sizeof d->where, "datasets[%d]", index);
  char where[4200]; /* the control file's path and the place in it */
  snprintf(where, sizeof where, "%s: %s", ctx->control, d->where);
  const cJSON *images = cJSON_GetObjectItemCaseSensitive(ds, "images");
  SV_CHECK(cJSON_IsObject(ds) && cJSON_IsArray(images) && cJSON_GetArraySize(images) > 0, SV_ERR_FORMAT,
           "%s: a dataset needs \"images\" (a list of images)", where);
  insitu_args a;
  const cJSON *objs[2] = {defaults, ds};
  SV_CALL(args_of(ctx, objs, 2, where, &a));
  SV_CHECK(a.field, SV_ERR_ARG, "%s: no \"field\"", where);
  const sv_volume_args va = {a.field, a.counts, a.resolution, a.clip, a.gradients, a.component, 0, a.voxel_size, 0};
  if (sv_volume_args_parse(&va, &d->o) != SV_OK)
    return sv_error_prefix(SV_ERR_ARG, "%s", where);
  SV_CHECK((d->field = strdup(a.field)) && (d->name = strdup(a.name ? a.name : "simulation")), SV_ERR_NOMEM,
           "%s: out of memory", where);
  d->o.field = d->field;
  d->every = a.every;
  SV_CHECK(sv_compositing_parse(a.compositing, &d->compositing) == SV_OK, SV_ERR_ARG,
           "%s: \"compositing\" must be direct or binary-swap", where);
  d->o.ownership = d->compositing == SV_PAR_BINARY_SWAP ? SV_PAR_KD : SV_PAR_ROUND_ROBIN;
  d->rebalance = !a.no_rebalance && d->compositing == SV_PAR_DIRECT_SEND;
  d->imbalance = a.imbalance;
  d->max_cuts = a.max_cuts;
  /* a store only when asked: every step of a run into the cache would fill the disk */
  if (a.store_dir && !a.no_store) {
    /* as on the command line: relative to the working folder */
    const sv_status st = sv_volume_open_store(a.store_dir, 0, a.store_max, "blosc", 0, &d->o.store);
    if (st != SV_OK)
      return sv_error_prefix(st, "%s: \"store\"", where);
  }
  d->nimages = cJSON_GetArraySize(images);
  SV_CHECK((d->images = calloc((size_t)d->nimages, sizeof *d->images)), SV_ERR_NOMEM, "%s: out of memory", where);
  for (int i = 0; i < d->nimages; ++i) {
    SV_CALL(read_image(ctx, d, defaults, ds, cJSON_GetArrayItem(images, i), dir, i));
    if (d->images[i].pic.render.shade && d->o.gradients == SV_GRADIENTS_NONE)
      d->o.gradients = SV_GRADIENTS_AUTO; /* as render --shade */
  }
  return SV_OK;
}

sv_status insitu_control_read(sv_insitu *ctx, const char *path, const char *output_dir)
{
  cJSON *root = NULL;
  SV_CALL(sv_json_read_file(path, &root));
  char dir[4096] = "";
  const char *slash = strrchr(path, '/');
  if (slash)
    snprintf(dir, sizeof dir, "%.*s", (int)(slash - path), path);
  if (output_dir)
    snprintf(dir, sizeof dir, "%s", output_dir);
  const cJSON *defaults = cJSON_GetObjectItemCaseSensitive(root, "defaults");
  const cJSON *datasets = cJSON_GetObjectItemCaseSensitive(root, "datasets");
  sv_status st = SV_OK;
  if (!cJSON_IsObject(root) || (defaults && !cJSON_IsObject(defaults)))
    st = sv_error(SV_ERR_FORMAT, "%s: the file and \"defaults\" must be objects", path);
  else if (!cJSON_IsArray(datasets) || cJSON_GetArraySize(datasets) == 0)
    st = sv_error(SV_ERR_FORMAT, "%s: \"datasets\" must be a list of datasets", path);
  const cJSON *k, *top = cJSON_IsObject(root) ? root : NULL; /* a list's items have no names */
  cJSON_ArrayForEach(k, top)
  {
    if (st == SV_OK && strcmp(k->string, "defaults") && strcmp(k->string, "datasets"))
      st = sv_error(SV_ERR_FORMAT, "%s: unknown key \"%s\" (the file has \"defaults\" and \"datasets\")", path,
                    k->string);
  }
  if (st == SV_OK) {
    ctx->ndatasets = cJSON_GetArraySize(datasets);
    ctx->datasets = calloc((size_t)ctx->ndatasets, sizeof *ctx->datasets);
    if (!ctx->datasets)
      st = sv_error(SV_ERR_NOMEM, "%s: out of memory", path);
  }
  for (int d = 0; st == SV_OK && d < ctx->ndatasets; ++d)
    st = read_dataset(ctx, &ctx->datasets[d], defaults, cJSON_GetArrayItem(datasets, d), dir, d);
  cJSON_Delete(root);
  return st;
}

void insitu_control_free(sv_insitu *ctx)
{
  for (int d = 0; d < ctx->ndatasets; ++d) {
    insitu_dataset *ds = &ctx->datasets[d];
    for (int i = 0; i < ds->nimages; ++i) {
      free(ds->images[i].output);
      free(ds->images[i].field);
      sv_frame_destroy(&ds->images[i].frame);
      sv_scene_destroy(&ds->images[i].scene);
    }
    free(ds->images);
    sv_source_destroy(&ds->src);
    sv_store_close(&ds->o.store);
    free(ds->field);
    free(ds->name);
  }
  free(ctx->datasets);
  ctx->datasets = NULL;
  ctx->ndatasets = 0;
  for (int i = 0; i < ctx->nstrings; ++i)
    free(ctx->strings[i]);
  free(ctx->strings);
  ctx->strings = NULL;
  ctx->nstrings = ctx->cap_strings = 0;
}
