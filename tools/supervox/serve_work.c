/* What every rank of the server does with a request (serve.h): a render request's keys are the
 * render command's long options; each dataset keeps a source (its volume resident) and a frame
 * (its balance over the ranks). */
#include "cli.h"
#include "json_options.h"
#include "serve.h"
#include "supervox/picture.h"
#include "supervox/source_options.h"

#include "supervox/annotate.h"
#include "supervox/files.h"
#include "supervox/image.h"
#include "supervox/io.h"
#include "supervox/log.h"

#include <math.h>
#include <unistd.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

sv_status serve_state_open(serve_config *c, MPI_Comm comm, int rank, int size, serve_state *s)
{
  memset(s, 0, sizeof *s);
  s->config = c;
  s->comm = comm;
  s->rank = rank;
  s->size = size;
  sv_status st = sv_volume_open_store(c->store, c->no_store, NULL, "blosc", 0, &s->store);
  if (size > 1)
    st = sv_par_agree(comm, st);
  if (st == SV_OK)
    st = sv_cache_create((size_t)c->memory, &s->cache);
  if (st != SV_OK)
    serve_state_close(s);
  return st;
}

void serve_state_close(serve_state *s)
{
  sv_cache_destroy(&s->cache);
  sv_store_close(&s->store);
}

/* HTTP status of a failure: the request's fault (4xx) or the server's (500). */
static int status_of(sv_status st)
{
  switch (st) {
  case SV_ERR_ARG:
  case SV_ERR_RANGE:
  case SV_ERR_UNSUPPORTED:
    return 400;
  case SV_ERR_NOT_FOUND:
    return 404;
  default:
    return 500;
  }
}

/* The first point array of step 0 (else the first cell array): a dataset's field when the
 * configuration names none. Collective: rank 0 reads, every rank gets the name. */
static sv_status default_field(serve_state *s, serve_dataset *d)
{
  char name[256] = "";
  sv_status st = SV_OK;
  if (s->rank == 0) {
    sv_mesh *m = NULL;
    st = sv_mesh_read(d->file, NULL, &m);
    for (int pass = 0; st == SV_OK && pass < 2 && !name[0]; ++pass)
      for (int i = 0; i < m->narrays && !name[0]; ++i)
        if (m->arrays[i]->assoc == (pass ? SV_CELL_DATA : SV_POINT_DATA))
          snprintf(name, sizeof name, "%s", m->arrays[i]->name);
    if (st == SV_OK && !name[0])
      st = sv_error(SV_ERR_NOT_FOUND, "%s: no point or cell array to render", d->file);
    sv_mesh_destroy(&m);
  }
  if (s->size > 1) {
    st = sv_par_agree(s->comm, st);
    if (st == SV_OK && MPI_Bcast(name, sizeof name, MPI_CHAR, 0, s->comm) != MPI_SUCCESS)
      st = sv_error(SV_ERR_MPI, "broadcasting the default field failed");
  }
  char *field = st == SV_OK ? strdup(name) : NULL;
  if (st == SV_OK && !field)
    st = sv_error(SV_ERR_NOMEM, "out of memory");
  if (s->size > 1) /* every rank has it, or none goes on */
    st = sv_par_agree(s->comm, st);
  if (st == SV_OK) /* published whole: the HTTP side lists it */
    __atomic_store_n(&d->field, field, __ATOMIC_RELEASE);
  else
    free(field);
  return st;
}

/* The dataset's source and frame, made on first use (collective). */
static sv_status dataset_ready(serve_state *s, serve_dataset *d)
{
  if (d->source && d->frame)
    return SV_OK;
  sv_frame_destroy(&d->frame);
  sv_scene_destroy(&d->scene);
  free(d->scene_key);
  d->scene_key = NULL;
  sv_source_destroy(&d->source);
  if (!d->field)
    SV_CALL(default_field(s, d));
  /* gradients by default, so a shaded request finds them: an unshaded picture does not use them */
  const sv_volume_args va = {d->field, d->supervoxels ? d->supervoxels : "auto", d->resolution ? d->resolution : "128",
                          d->clip, d->gradients ? d->gradients : "auto", -1, 0, d->voxel_size, 0};
  sv_source_options o;
  if (sv_volume_args_parse(&va, &o) != SV_OK)
    return sv_error_prefix(SV_ERR_ARG, "dataset %s", d->name);
  o.store = s->store;
  o.cache = s->cache;
  const int swap = s->config->compositing == SV_PAR_BINARY_SWAP; /* needs a box of supervoxels per rank */
  o.ownership = swap ? SV_PAR_KD : SV_PAR_ROUND_ROBIN;
  SV_CALL(sv_source_create_file(s->comm, d->file, &o, &d->source));
  sv_frame_options fo;
  sv_frame_options_init(&fo);
  fo.compositing = s->config->compositing;
  fo.rebalance = s->size > 1 && !swap;
  const sv_status st = sv_frame_create(s->comm, &fo, &d->frame);
  if (st != SV_OK) /* both or neither: the next request makes them again */
    sv_source_destroy(&d->source);
  return st;
}

/* The keys of a request that are the server's, not the render command's options. */
static const char *const server_keys[] = {"dataset", "format", "session", "quality", "preset", NULL};

/* The render command's options a request may carry (SV_PICTURE_OPTIONS less preset, which comes inline). */
static const char *const request_keys[] = {"field", "component", "step", "size", "eye", "at", "up", "fov", "ortho",
                                           "azimuth", "elevation", "colormap", "opacity", "opacity-unit", "range",
                                           "background", "ray-step", "termination", "no-cull", "no-skip", "jitter",
                                           "image-tolerance", "image-stride", "preintegrate", "preset-name",
                                           "preset-absolute", "color-space", "title", "scalar-bar",
                                           "scalar-bar-title", "time-label", "outline", "axes", "shade", "subimages",
                                           "no-adaptive", "isosurface", "slice", "color-by", "surface-opacity",
                                           "surface-color", "surface-only", NULL};

/* What a request's surfaces depend on (their shape, their colours), to draw the same ones
 * again without extracting them: the keys that say so as the request gives them, the field,
 * the step and the colours' range. */
static char *scene_key(const cJSON *req, const char *field, int step, const double rg[2])
{
  static const char *const keys[] = {"isosurface", "slice", "color-by", "surface-color", "surface-opacity",
                                     "surface-only", "colormap", "preset", "preset-name", "preset-absolute",
                                     "color-space", "component", NULL};
  size_t cap = 256, used = 0;
  char *key = malloc(cap);
  if (!key)
    return NULL;
  used = (size_t)snprintf(key, cap, "%s\n%d\n%.17g\n%.17g\n", field, step, rg[0], rg[1]);
  for (const cJSON *k = req->child; k; k = k->next) /* the request's order: the same request, the same key */
    for (int i = 0; keys[i]; ++i) {
      char name[64];
      snprintf(name, sizeof name, "%s", k->string);
      for (char *c = name; *c; ++c)
        *c = *c == '_' ? '-' : *c;
      if (strcmp(name, keys[i]))
        continue;
      char *text = cJSON_PrintUnformatted(k);
      const size_t n = text ? strlen(text) : 0;
      if (!text || used + n + 2 > cap) {
        cap = 2 * (used + n + 2);
        char *grown = realloc(key, cap);
        if (!text || !grown) {
          free(text);
          free(grown ? grown : key);
          return NULL;
        }
        key = grown;
      }
      memcpy(key + used, text, n);
      used += n;
      key[used++] = '\n';
      key[used] = 0;
      free(text);
    }
  return key;
}

/* 1 when key (dashes or underscores) is one of the above, exactly. */
static int known_key(const char *key)
{
  char k[64];
  if (!key || strlen(key) >= sizeof k)
    return 0;
  for (size_t i = 0;; ++i) {
    k[i] = key[i] == '_' ? '-' : key[i];
    if (!key[i])
      break;
  }
  for (int i = 0; server_keys[i]; ++i)
    if (!strcmp(k, server_keys[i]))
      return 1;
  for (int i = 0; request_keys[i]; ++i)
    if (!strcmp(k, request_keys[i]))
      return 1;
  return 0;
}

/* A preset given inline (a ParaView preset object, or a list of them) as a file of this rank's
 * for the transfer-function reader; "" when there is none. A string is refused: requests never
 * name files. */
static int inline_preset(const cJSON *p, char *path, size_t cap, serve_answer *a)
{
  path[0] = '\0';
  if (!p)
    return 1;
  if (!cJSON_IsObject(p) && !cJSON_IsArray(p)) {
    serve_answer_error(a, 400, "preset", "give a preset inline, as ParaView's JSON object (requests never name files)");
    return 0;
  }
  const char *tmp = getenv("TMPDIR");
  snprintf(path, cap, "%s/supervox-preset-XXXXXX.json", tmp && *tmp ? tmp : "/tmp");
  const int fd = mkstemps(path, 5);
  char *text = fd >= 0 ? cJSON_PrintUnformatted(p) : NULL;
  const size_t n = text ? strlen(text) : 0;
  const int ok = text && write(fd, text, n) == (ssize_t)n;
  free(text);
  if (fd >= 0)
    close(fd);
  if (!ok) {
    if (fd >= 0)
      unlink(path);
    path[0] = '\0';
    serve_answer_error(a, 500, "preset", "cannot keep the preset for reading");
  }
  return ok;
}

/* The request's options, as the render command's: field, component, step and the picture. */
typedef struct render_request {
  const char *field;
  int component, step;
  sv_picture_args vw;
} render_request;

static int parse_request(json_argv *b, render_request *q)
{
  memset(q, 0, sizeof *q);
  sv_option opts[] = {
    {"field", 'f', SV_OPTION_STRING, &q->field, NULL, "NAME", "point or cell array", 1, 0},
    {"component", 'c', SV_OPTION_INT, &q->component, "-1", "C", "component; -1 for the magnitude", -1, 8},
    {"step", 't', SV_OPTION_INT, &q->step, "0", "N", "time step", 0, 1e9},
    SV_PICTURE_OPTIONS(q->vw),
    SV_PICTURE_DETAIL_OPTIONS(q->vw),
    {0},
  };
  const cli_command cmd = {"render request", "", "", NULL, opts, 0, 0};
  char **pos;
  int npos;
  return cli_parse(&cmd, b->argc, b->argv, &pos, &npos);
}

/* The formats a render is answered in: PNG by libpng in memory; JPEG and EXR through
 * OpenImageIO (its module loads on the first such request), by way of a temporary file. */
typedef enum image_format { FORMAT_PNG, FORMAT_JPEG, FORMAT_EXR } image_format;

static int format_parse(const char *text, image_format *f)
{
  if (!strcmp(text, "png"))
    *f = FORMAT_PNG;
  else if (!strcmp(text, "jpeg") || !strcmp(text, "jpg"))
    *f = FORMAT_JPEG;
  else if (!strcmp(text, "exr"))
    *f = FORMAT_EXR;
  else
    return 0;
  return 1;
}

static sv_status encode(image_format f, int w, int h, int channels, const float *px, void **bytes, size_t *n)
{
  if (f == FORMAT_PNG)
    return sv_image_encode("png", w, h, channels, px, bytes, n);
  const char *tmp = getenv("TMPDIR");
  char path[4096];
  snprintf(path, sizeof path, "%s/supervox-serve-XXXXXX%s", tmp && *tmp ? tmp : "/tmp", f == FORMAT_EXR ? ".exr" : ".jpg");
  const int fd = mkstemps(path, 4);
  SV_CHECK(fd >= 0, SV_ERR_IO, "%s: cannot make a temporary file", path);
  close(fd);
  sv_status st = sv_image_write(path, w, h, channels, px);
  if (st == SV_OK)
    st = sv_read_whole_file(path, (size_t)1 << 31, (char **)bytes, n);
  unlink(path);
  return st;
}

/* Rank 0's rendered picture (at cam's size: an interactive frame's is half the requested one a
 * side, for the client to show at the requested size) as the format's bytes, with the answer's
 * headers. */
static void answer_image(serve_state *s, const sv_camera *cam, const sv_picture *v, float *rgba, int interactive,
                         image_format format, const sv_source *src, const sv_frame_stats *fs, double t_volume,
                         const sv_transfer *tf, const double range[2], const char *field, serve_answer *a)
{
  const double t = sv_time_now();
  const int w = cam->width, h = cam->height;
  float *rgb = format == FORMAT_EXR ? NULL : malloc(sizeof(float) * 3 * (size_t)w * (size_t)h);
  void *bytes = NULL;
  size_t n = 0;
  sv_status st = rgb || format == FORMAT_EXR ? SV_OK : sv_error(SV_ERR_NOMEM, "out of memory for a %dx%d image", w, h);
  const char *empty = sv_picture_empty(rgba, w, h, &fs->render, 0); /* a blank picture says why */
  sv_annotations an; /* as the command draws them (the default font: requests never name files) */
  char corner[64];
  sv_picture_annotations(v, field, cam, sv_source_layout(src)->bounds, &an);
  sv_picture_time_label(v, sv_source_last(src)->time, corner, sizeof corner, &an);
  an.font = NULL;
  if (w < 48 || h < 48) /* an interactive frame of a small request: the still one has the bar */
    an.scalar_bar = 0;
  if (st == SV_OK && format == FORMAT_EXR) { /* premultiplied RGBA, as supervox render writes EXR */
    st = sv_image_annotate(rgba, w, h, 4, &an, tf, range[0], range[1]);
    if (st == SV_OK)
      st = encode(format, w, h, 4, rgba, &bytes, &n);
  } else if (st == SV_OK) {
    sv_image_over_background(rgba, w, h, v->background, rgb);
    st = sv_image_annotate(rgb, w, h, 3, &an, tf, range[0], range[1]);
    if (st == SV_OK)
      st = encode(format, w, h, 3, rgb, &bytes, &n);
  }
  free(rgb);
  if (st != SV_OK) {
    serve_answer_error(a, 500, "encode", sv_last_error());
    return;
  }
  static const char *const types[] = {"image/png", "image/jpeg", "image/x-exr"};
  a->status = 200;
  a->type = types[format];
  a->body = bytes;
  a->size = n;
  const sv_source_report *r = sv_source_last(src);
  snprintf(a->headers, sizeof a->headers,
           "X-Supervox-Origin: %s\nX-Supervox-Seconds-Volume: %.6f\nX-Supervox-Seconds-Render: %.6f\n"
           "X-Supervox-Seconds-Encode: %.6f\nX-Supervox-Ranks: %d\nX-Supervox-Samples: %lld\n"
           "X-Supervox-Quality: %s\nX-Supervox-Rendered-Size: %dx%d\nX-Supervox-Display-Size: %dx%d\n",
           sv_origin_name(r->origin), t_volume, fs->seconds, sv_time_now() - t, s->size, (long long)fs->render.samples,
           interactive ? "interactive" : "still", cam->width, cam->height, v->width, v->height);
  const size_t used = strlen(a->headers);
  if (empty)
    snprintf(a->headers + used, sizeof a->headers - used, "X-Supervox-Empty: %s\n", empty);
}

void serve_render(serve_state *s, char *body, serve_answer *a)
{
  memset(a, 0, sizeof *a);
  char said[2048] = "", preset[4096] = "";
  int ok = 0, interactive = 0;
  image_format format = FORMAT_PNG;
  serve_dataset *d = NULL;
  render_request q;
  sv_picture v;
  memset(&q, 0, sizeof q);
  memset(&v, 0, sizeof v);
  cJSON *req = NULL;
  json_argv b = {{NULL}, 0};
  sv_transfer *tf = NULL;
  float *rgba = NULL;
  if (sv_json_parse_text(body, "the request", &req) != SV_OK || !cJSON_IsObject(req)) {
    serve_answer_error(a, 400, "body", req ? "the request must be a JSON object" : sv_last_error());
    goto agree;
  }
  const cJSON *ds = cJSON_GetObjectItemCaseSensitive(req, "dataset"), *fmt = cJSON_GetObjectItemCaseSensitive(req, "format");
  d = cJSON_IsString(ds) ? serve_config_find(s->config, ds->valuestring) : NULL;
  if (!cJSON_IsString(ds)) {
    serve_answer_error(a, 400, "dataset", "name the dataset: \"dataset\": NAME (GET /api/datasets lists them)");
    goto agree;
  }
  if (!d) {
    serve_answer_error(a, 404, "dataset", "no such dataset");
    goto agree;
  }
  if (fmt && !(cJSON_IsString(fmt) && format_parse(fmt->valuestring, &format))) {
    serve_answer_error(a, 400, "format", "the format is \"png\", \"jpeg\" or \"exr\"");
    goto agree;
  }
  const cJSON *ql = cJSON_GetObjectItemCaseSensitive(req, "quality");
  interactive = cJSON_IsString(ql) && !strcmp(ql->valuestring, "interactive");
  if (ql && !interactive && !(cJSON_IsString(ql) && !strcmp(ql->valuestring, "still"))) {
    serve_answer_error(a, 400, "quality", "the quality is \"still\" (the default) or \"interactive\"");
    goto agree;
  }
  for (const cJSON *k = req->child; k; k = k->next) /* exact names only: getopt would take prefixes */
    if (!known_key(k->string)) {
      const char *names[64];
      int n = 0;
      for (int i = 0; request_keys[i] && n < 60; ++i)
        names[n++] = request_keys[i];
      for (int i = 0; server_keys[i] && n < 64; ++i)
        names[n++] = server_keys[i];
      const char *near = k->string ? sv_closest_name(k->string, names, n) : NULL;
      snprintf(said, sizeof said, "unknown key \"%s\"%s%s%s (docs/server.md lists them)", k->string ? k->string : "",
               near ? "; did you mean \"" : "", near ? near : "", near ? "\"?" : "");
      serve_answer_error(a, 400, "options", said);
      goto agree;
    }
  if (!inline_preset(cJSON_GetObjectItemCaseSensitive(req, "preset"), preset, sizeof preset, a))
    goto agree;
  cli_capture(said, sizeof said);
  sv_status st = json_argv_push(&b, "render") ? json_argv_options(&b, req, "the request", server_keys)
                                              : sv_error(SV_ERR_NOMEM, "out of memory");
  int bad = st != SV_OK || parse_request(&b, &q) != 0;
  if (!bad && sv_picture_parse(&q.vw, &v) != SV_OK) {
    cli_say("supervox render request: %s\n", sv_last_error());
    bad = 1;
  }
  cli_capture(NULL, 0);
  if (bad) {
    serve_answer_error(a, 400, "options", st != SV_OK ? sv_last_error() : said);
    goto agree;
  }
  if (q.vw.preset) { /* cannot be (known_key), and must not: requests never name files */
    serve_answer_error(a, 400, "preset", "give a preset inline, as ParaView's JSON object");
    goto agree;
  }
  if (preset[0])
    v.preset = preset;
  const serve_limits *lim = &s->config->limits;
  if (v.width > lim->side || v.height > lim->side || (int64_t)v.width * v.height > lim->pixels) {
    snprintf(said, sizeof said, "%dx%d is beyond this server's limits (sides up to %d, %lld pixels)", v.width,
             v.height, lim->side, (long long)lim->pixels);
    serve_answer_error(a, 400, "size", said);
    goto agree;
  }
  ok = 1;
agree: /* a rank that cannot take the request (its temporary folder, its memory) stops them all here */
  if (s->size > 1) {
    int all = ok;
    if (MPI_Allreduce(MPI_IN_PLACE, &all, 1, MPI_INT, MPI_MIN, s->comm) != MPI_SUCCESS)
      all = 0;
    if (ok && !all)
      serve_answer_error(a, 500, "ranks", "another rank could not take this request");
    ok = all;
  }
  if (!ok)
    goto done;
  const double t0 = sv_time_now();
  const sv_volume *vol = NULL;
  st = dataset_ready(s, d);
  if (st == SV_OK)
    st = sv_source_select(d->source, q.field ? q.field : d->field, q.component);
  if (st == SV_OK && q.step >= sv_source_steps(d->source))
    st = sv_error(SV_ERR_ARG, "%s has %d time step(s), not step %d", d->name, sv_source_steps(d->source), q.step);
  if (st == SV_OK)
    st = sv_source_volume(d->source, q.step, &vol);
  if (st != SV_OK) {
    serve_answer_error(a, status_of(st), "volume", sv_last_error());
    goto done;
  }
  const double t_volume = sv_time_now() - t0;
  double rg[2];
  sv_picture_range(&v, vol->range[0], vol->range[1], rg);
  sv_camera cam;
  st = isfinite(rg[0]) && isfinite(rg[1]) ? SV_OK : sv_error(SV_ERR_RANGE, "'%s' has no finite values to render", vol->field);
  if (st == SV_OK)
    st = sv_picture_transfer(&v, sv_source_layout(d->source)->bounds, rg, &tf);
  if (st != SV_OK && preset[0] && !strncmp(sv_last_error(), preset, strlen(preset))) /* our file, its fault */
    st = sv_error(SV_ERR_ARG, "the inline preset%s", sv_last_error() + strlen(preset));
  /* what is cast: an interactive frame has half the pixels a side, twice the step and, unless the
   * request says otherwise, image-space refinement at 0.01 (docs/benchmarks.md: 37 -> 14 ms at
   * 256^3, RMSE 1.7/255 from the still frame) */
  sv_picture cast = v;
  const sv_layout *l = sv_source_layout(d->source);
  double finest = INFINITY;
  for (int i = 0; i < l->n; ++i)
    for (int k = 0; k < 3; ++k)
      finest = fmin(finest, l->sv[i].spacing[k]);
  if (interactive) {
    cast.width = (v.width + 1) / 2;
    cast.height = (v.height + 1) / 2;
    cast.render.step = 2 * (cast.render.step == 0 ? finest : cast.render.step);
    if (!cJSON_GetObjectItemCaseSensitive(req, "image-tolerance") && !cJSON_GetObjectItemCaseSensitive(req, "image_tolerance"))
      cast.render.image_tolerance = 0.01f;
  }
  /* the time a request may take: its samples at most, every ray through the whole volume */
  const double *bb = l->bounds, step = cast.render.step > 0 ? cast.render.step : finest;
  const double diagonal = sqrt((bb[1] - bb[0]) * (bb[1] - bb[0]) + (bb[3] - bb[2]) * (bb[3] - bb[2]) +
                               (bb[5] - bb[4]) * (bb[5] - bb[4]));
  const double samples = (double)cast.width * cast.height * (diagonal / step + 1);
  if (st == SV_OK && !(samples <= (double)s->config->limits.samples))
    st = sv_error(SV_ERR_RANGE, "this picture may take %.3g samples (%dx%d rays, steps of %g through %g), beyond the "
                  "server's limit of %.3g: a larger ray-step or a smaller size",
                  samples, cast.width, cast.height, step, diagonal, (double)s->config->limits.samples);
  if (st == SV_OK)
    st = sv_picture_camera(&cast, sv_source_layout(d->source)->bounds, &cam);
  if (st == SV_OK && s->rank == 0 && !(rgba = malloc(sizeof(float) * 4 * (size_t)cam.width * (size_t)cam.height)))
    st = sv_error(SV_ERR_NOMEM, "out of memory for a %dx%d image", cam.width, cam.height);
  if (s->size > 1)
    st = sv_par_agree(s->comm, st);
  if (st != SV_OK) {
    serve_answer_error(a, status_of(st), "view", sv_last_error());
    goto done;
  }
  double t_surfaces = 0; /* 0 when the last request's surfaces were drawn again */
  if (v.nsurfaces) { /* the surfaces, extracted again only when they change */
    const char *fname = q.field ? q.field : d->field;
    char *key = scene_key(req, fname, q.step, rg);
    st = key ? SV_OK : sv_error(SV_ERR_NOMEM, "out of memory for a request's key");
    if (s->size > 1)
      st = sv_par_agree(s->comm, st);
    if (st == SV_OK && (!d->scene || strcmp(key, d->scene_key))) {
      sv_scene_destroy(&d->scene);
      free(d->scene_key);
      d->scene_key = NULL;
      int64_t ntri = 0;
      const double ts = sv_time_now();
      st = sv_picture_scene(&v, d->source, q.step, fname, q.component, tf, l->bounds, &d->scene, &ntri);
      if (s->size > 1) /* a rank that could not build its scene stops them all */
        st = sv_par_agree(s->comm, st);
      if (st != SV_OK)
        sv_scene_destroy(&d->scene);
      t_surfaces = sv_time_now() - ts;
      if (st == SV_OK) {
        d->scene_key = key;
        key = NULL;
      }
    }
    free(key);
    if (st != SV_OK) {
      serve_answer_error(a, status_of(st), "surface", sv_last_error());
      goto done;
    }
    cast.render.scene = d->scene;
  }
  sv_frame_set_render(d->frame, &cast.render);
  sv_frame_stats fs;
  st = sv_frame_render(d->frame, d->source, tf, &cam, rgba, &fs);
  ++s->renders;
  if (st != SV_OK) {
    ++s->failures;
    serve_answer_error(a, 500, "render", sv_last_error());
  } else if (s->rank == 0) {
    const sv_origin o = sv_source_last(d->source)->origin;
    if ((unsigned)o < 4)
      __atomic_add_fetch(&s->origins[o], 1, __ATOMIC_RELAXED);
    answer_image(s, &cam, &v, rgba, interactive, format, d->source, &fs, t_volume, tf, rg, q.field ? q.field : d->field,
                 a);
    if (v.nsurfaces && a->status == 200) { /* the surfaces drawn, and whether they were made for this request */
      const size_t used = strlen(a->headers);
      snprintf(a->headers + used, sizeof a->headers - used,
               "X-Supervox-Surface-Triangles: %lld\nX-Supervox-Surface-Seconds: %.6f\n",
               (long long)sv_scene_triangles(d->scene), t_surfaces);
    }
  }
done:
  if (preset[0])
    unlink(preset);
  cli_capture(NULL, 0);
  json_argv_free(&b);
  cJSON_Delete(req);
  sv_transfer_destroy(&tf);
  free(rgba);
}

/* ---- grids ---- */

/* The request's dataset, made ready, with its field selected and the volume of its step; an
 * error answer when not. Collective. */
static const sv_volume *volume_of(serve_state *s, const cJSON *req, serve_dataset **dp, int *step, serve_answer *a)
{
  const cJSON *ds = cJSON_GetObjectItemCaseSensitive(req, "dataset"), *f = cJSON_GetObjectItemCaseSensitive(req, "field");
  const cJSON *c = cJSON_GetObjectItemCaseSensitive(req, "component"), *t = cJSON_GetObjectItemCaseSensitive(req, "step");
  serve_dataset *d = cJSON_IsString(ds) ? serve_config_find(s->config, ds->valuestring) : NULL;
  if (!d) {
    serve_answer_error(a, 404, "dataset", "no such dataset");
    return NULL;
  }
  if ((f && !cJSON_IsString(f)) || (c && !cJSON_IsNumber(c)) || (t && !cJSON_IsNumber(t)) ||
      (t && !(t->valuedouble >= 0 && t->valuedouble <= 1e9)) || (c && !(c->valuedouble >= -1 && c->valuedouble <= 8))) {
    serve_answer_error(a, 400, "options", "field is a name, component a number in -1..8, step a number >= 0");
    return NULL;
  }
  *step = t ? (int)t->valuedouble : 0;
  const sv_volume *vol = NULL;
  sv_status st = dataset_ready(s, d);
  if (st == SV_OK)
    st = sv_source_select(d->source, f ? f->valuestring : d->field, c ? (int)c->valuedouble : -1);
  if (st == SV_OK && *step >= sv_source_steps(d->source))
    st = sv_error(SV_ERR_ARG, "%s has %d time step(s), not step %d", d->name, sv_source_steps(d->source), *step);
  if (st == SV_OK)
    st = sv_source_volume(d->source, *step, &vol);
  if (st != SV_OK)
    serve_answer_error(a, status_of(st), "volume", sv_last_error());
  *dp = d;
  return st == SV_OK ? vol : NULL;
}

void serve_export(serve_state *s, char *body, serve_answer *a)
{
  memset(a, 0, sizeof *a);
  cJSON *req = NULL;
  if (sv_json_parse_text(body, "the request", &req) != SV_OK || !cJSON_IsObject(req)) {
    serve_answer_error(a, 400, "body", "not a JSON object");
    cJSON_Delete(req);
    return;
  }
  serve_dataset *d = NULL;
  int step = 0;
  const sv_volume *vol = volume_of(s, req, &d, &step, a);
  sv_volume *whole = NULL;
  sv_status st = vol ? SV_OK : SV_ERR_ARG;
  if (vol && s->size > 1) { /* the blocks of every rank at rank 0 */
    st = sv_par_gather_volume(s->comm, vol, 0, &whole);
    if (st != SV_OK)
      serve_answer_error(a, 500, "gather", sv_last_error());
  }
  if (vol && st == SV_OK && s->rank == 0) {
    const char *tmp = getenv("TMPDIR");
    char path[4096];
    snprintf(path, sizeof path, "%s/supervox-serve-XXXXXX.vdb", tmp && *tmp ? tmp : "/tmp");
    const int fd = mkstemps(path, 4);
    sv_export_options o = {.source = d->file, .step = step, .time = sv_source_last(d->source)->time};
    st = fd >= 0 ? SV_OK : sv_error(SV_ERR_IO, "%s: cannot make a temporary file", path);
    if (fd >= 0)
      close(fd);
    if (st == SV_OK)
      st = sv_volume_export_vdb(whole ? whole : vol, path, &o, NULL);
    char *bytes = NULL;
    size_t n = 0;
    if (st == SV_OK)
      st = sv_read_whole_file(path, (size_t)4 << 30, &bytes, &n);
    if (fd >= 0)
      unlink(path);
    if (st != SV_OK) {
      serve_answer_error(a, 500, "export", sv_last_error());
    } else {
      a->status = 200;
      a->type = "application/octet-stream";
      a->body = bytes;
      a->size = n;
      snprintf(a->headers, sizeof a->headers, "Content-Disposition: attachment; filename=\"%s_%s_t%d.vdb\"\n",
               d->name, vol->field, step);
    }
  }
  sv_volume_destroy(&whole);
  cJSON_Delete(req);
}

/* ---- descriptions ---- */

static cJSON *numbers(const double *x, int n)
{
  cJSON *a = cJSON_CreateArray();
  for (int i = 0; a && i < n; ++i)
    cJSON_AddItemToArray(a, cJSON_CreateNumber(isfinite(x[i]) ? x[i] : 0));
  return a;
}

/* Steps, cells, bounds and fields with their ranges, read once from step 0. */
static sv_status describe(const serve_dataset *d, char **out)
{
  sv_dataset *ds = NULL;
  sv_mesh *m = NULL;
  SV_CALL(sv_dataset_open(d->file, NULL, &ds));
  sv_status st = sv_dataset_read(ds, 0, NULL, &m);
  cJSON *j = st == SV_OK ? cJSON_CreateObject() : NULL;
  if (j) {
    cJSON_AddStringToObject(j, "name", d->name);
    if (d->field)
      cJSON_AddStringToObject(j, "field", d->field);
    const int steps = sv_dataset_steps(ds);
    cJSON_AddNumberToObject(j, "steps", steps);
    cJSON *times = cJSON_AddArrayToObject(j, "times");
    for (int i = 0; i < steps; ++i)
      cJSON_AddItemToArray(times, cJSON_CreateNumber(sv_dataset_time(ds, i)));
    cJSON_AddNumberToObject(j, "points", (double)m->npoints);
    cJSON_AddNumberToObject(j, "cells", (double)m->ncells);
    double b[6];
    sv_mesh_bounds(m, b);
    cJSON_AddItemToObject(j, "bounds", numbers(b, 6));
    cJSON *fields = cJSON_AddArrayToObject(j, "fields");
    for (int i = 0; i < m->narrays; ++i) {
      const sv_array *x = m->arrays[i];
      cJSON *f = cJSON_CreateObject();
      cJSON_AddStringToObject(f, "name", x->name);
      cJSON_AddStringToObject(f, "association", x->assoc == SV_POINT_DATA ? "point" : "cell");
      cJSON_AddNumberToObject(f, "components", x->ncomp);
      double r[2];
      int64_t nonfinite = 0;
      sv_array_range(x, x->ncomp == 1 ? 0 : -1, &r[0], &r[1], &nonfinite);
      cJSON_AddItemToObject(f, "range", numbers(r, 2));
      enum { BINS = 64 }; /* for a transfer-function editor: how the values spread over the range */
      double count[BINS] = {0};
      const double width = r[1] - r[0]; /* finite and positive, or no histogram (a single value, or beyond doubles) */
      for (int64_t t = 0; width > 0 && isfinite(width) && t < x->ntuples; ++t) {
        double val = 0; /* the value, or a vector's magnitude (as the range) */
        for (int k = 0; k < x->ncomp; ++k) {
          const double xk = sv_array_get(x, t, k);
          val += x->ncomp == 1 ? xk : xk * xk;
        }
        if (x->ncomp > 1)
          val = sqrt(val);
        if (!isfinite(val))
          continue;
        const double bin = (val - r[0]) / width * BINS; /* rounding may put it at BINS, or below 0 */
        ++count[bin >= BINS - 1 ? BINS - 1 : bin > 0 ? (int)bin : 0];
      }
      cJSON_AddItemToObject(f, "histogram", numbers(count, BINS));
      cJSON_AddItemToArray(fields, f);
    }
    *out = cJSON_PrintUnformatted(j);
    st = *out ? SV_OK : sv_error(SV_ERR_NOMEM, "out of memory");
  } else if (st == SV_OK) {
    st = sv_error(SV_ERR_NOMEM, "out of memory");
  }
  cJSON_Delete(j);
  sv_mesh_destroy(&m);
  sv_dataset_destroy(&ds);
  return st;
}

void serve_dataset_describe(serve_state *s, serve_dataset *d, serve_answer *a)
{
  memset(a, 0, sizeof *a);
  if (!d->info && describe(d, &d->info) != SV_OK) {
    serve_answer_error(a, 500, d->name, sv_last_error());
    return;
  }
  cJSON *j = cJSON_Parse(d->info);
  if (j && d->source && sv_source_layout(d->source)) { /* what is resident now */
    const sv_source_report *r = sv_source_last(d->source);
    cJSON *res = cJSON_AddObjectToObject(j, "resident");
    cJSON_AddStringToObject(res, "origin", sv_origin_name(r->origin));
    cJSON_AddNumberToObject(res, "supervoxels", sv_source_layout(d->source)->n);
  }
  if (j && s->store) { /* what the store holds of this file: its entries' fields, lattices and sizes */
    char real[4096];
    sv_store_item *items = NULL;
    int n = 0;
    cJSON *stored = cJSON_AddArrayToObject(j, "stored");
    if (realpath(d->file, real) && sv_store_list(s->store, &items, &n) == SV_OK) {
      for (int i = 0; i < n; ++i) {
        sv_store_entry *e = NULL;
        if (items[i].no_index || sv_store_peek_entry(s->store, &items[i].key, &e) != SV_OK)
          continue;
        if (!strcmp(sv_store_entry_source(e), real)) {
          const sv_layout *l = sv_store_entry_layout(e);
          cJSON *x = cJSON_CreateObject();
          cJSON_AddStringToObject(x, "field", sv_store_entry_field(e));
          const double dims[3] = {(double)l->global_dims[0], (double)l->global_dims[1], (double)l->global_dims[2]};
          cJSON_AddItemToObject(x, "lattice", numbers(dims, 3));
          cJSON_AddNumberToObject(x, "supervoxels", l->n);
          cJSON_AddNumberToObject(x, "bytes", (double)sv_store_entry_bytes(e));
          cJSON_AddItemToArray(stored, x);
        }
        sv_store_entry_close(&e);
      }
    }
    free(items);
    sv_error_clear(); /* a listing that fails says nothing is stored, not that the dataset is broken */
  }
  if (j) {
    sv_cache_stats cs;
    sv_cache_stats_get(s->cache, &cs);
    cJSON *c = cJSON_AddObjectToObject(j, "memory");
    cJSON_AddNumberToObject(c, "resident_bytes", (double)cs.bytes);
    cJSON_AddNumberToObject(c, "budget_bytes", (double)cs.budget);
  }
  j ? serve_answer_json(a, 200, cJSON_PrintUnformatted(j)) : serve_answer_error(a, 500, d->name, "out of memory");
  cJSON_Delete(j);
}
