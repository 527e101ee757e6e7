/* The server's configuration (serve.h): a JSON file with comments, or files on the command line.
 *
 *   {
 *     "listen": "127.0.0.1:8080",        // a non-loopback address needs "token"
 *     "token": "...",                    // clients send "Authorization: Bearer ..."
 *     "store": "/path/to/store",         // or "no-store": true; default: the default store
 *     "memory": "2G",                    // resident volumes per rank (LRU)
 *     "limits": {"body": 1048576, "side": 8192, "pixels": 67108864, "queue": 64},
 *     "datasets": {
 *       "box": {"file": "box.vtu", "field": "smooth", "resolution": 128, "supervoxels": "auto"}
 *     }
 *   }
 *
 * A relative file is relative to the configuration's folder. Datasets come from here only: a
 * request names a dataset, never a path. */
#include "cli.h"
#include "json_options.h"
#include "serve.h"

#include <arpa/inet.h>
#include <ctype.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void defaults(serve_config *c)
{
  memset(c, 0, sizeof *c);
  snprintf(c->host, sizeof c->host, "127.0.0.1");
  c->port = 8080;
  c->memory = (int64_t)2 << 30;
  c->limits = (serve_limits){(size_t)1 << 20, 8192, (int64_t)64 << 20, 64, (int64_t)100000000000};
}

int serve_config_listen(const char *text, serve_config *c)
{
  const char *colon = strrchr(text, ':');
  char host[64];
  char *end = NULL;
  const long port = colon ? strtol(colon + 1, &end, 10) : -1;
  struct in_addr a;
  if (!colon || colon == text || (size_t)(colon - text) >= sizeof host || !end || *end || end == colon + 1 ||
      port < 0 || port > 65535) {
    cli_say("supervox serve: listen '%s' is not HOST:PORT (an IPv4 address and a port in 0..65535)\n", text);
    return 2;
  }
  snprintf(host, sizeof host, "%.*s", (int)(colon - text), text);
  if (!strcmp(host, "localhost"))
    snprintf(host, sizeof host, "127.0.0.1");
  if (inet_pton(AF_INET, host, &a) != 1) {
    cli_say("supervox serve: listen '%s': '%s' is not a numeric IPv4 address\n", text, host);
    return 2;
  }
  snprintf(c->host, sizeof c->host, "%s", host);
  c->port = (int)port;
  return 0;
}

int serve_config_loopback(const serve_config *c) { return !strncmp(c->host, "127.", 4); }

/* A byte count: digits with an optional K, M, G or T (powers of 1024). */
static int parse_bytes(const char *text, int64_t *out)
{
  char *end;
  const double v = strtod(text, &end);
  double scale = 1;
  if (*end && !end[1]) {
    const char u = (char)toupper((unsigned char)*end);
    scale = u == 'K' ? 1024.0 : u == 'M' ? 1048576.0 : u == 'G' ? 1073741824.0 : u == 'T' ? 1099511627776.0 : 0;
    ++end;
  }
  if (end == text || *end || !(v >= 0) || scale == 0 || v * scale > 9e18)
    return 0;
  *out = (int64_t)(v * scale);
  return 1;
}

static char *dup_or_null(const char *s) { return s ? strdup(s) : NULL; }

/* A dataset's name: letters, digits, '-', '_' and '.', not starting with '.': it appears in URLs. */
static int good_name(const char *n)
{
  if (!n[0] || n[0] == '.' || strlen(n) > 100)
    return 0;
  for (const char *p = n; *p; ++p)
    if (!isalnum((unsigned char)*p) && *p != '-' && *p != '_' && *p != '.')
      return 0;
  return 1;
}

static int add_dataset(serve_config *c, const char *name, const char *file, const char *where)
{
  if (!good_name(name)) {
    cli_say("supervox serve: %s: dataset name '%s' must be letters, digits, '-', '_' or '.' (not first)\n", where, name);
    return 2;
  }
  if (serve_config_find(c, name)) {
    cli_say("supervox serve: %s: two datasets named '%s'\n", where, name);
    return 2;
  }
  serve_dataset *d = realloc(c->datasets, sizeof *d * (size_t)(c->ndatasets + 1));
  if (!d) {
    cli_say("supervox serve: out of memory\n");
    return 2;
  }
  c->datasets = d;
  d = &c->datasets[c->ndatasets++];
  memset(d, 0, sizeof *d);
  d->name = strdup(name);
  d->file = strdup(file);
  if (!d->name || !d->file) {
    cli_say("supervox serve: out of memory\n");
    return 2;
  }
  return 0;
}

int serve_config_files(char **files, int n, serve_config *c)
{
  defaults(c);
  for (int i = 0; i < n; ++i) {
    const char *slash = strrchr(files[i], '/'), *base = slash ? slash + 1 : files[i];
    const char *dot = strrchr(base, '.');
    char name[128];
    snprintf(name, sizeof name, "%.*s", (int)(dot && dot != base ? dot - base : (long)strlen(base)), base);
    if (add_dataset(c, name, files[i], files[i]))
      return 2;
  }
  return 0;
}

static const char *string_of(const cJSON *o, const char *key)
{
  const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
  return cJSON_IsString(v) ? v->valuestring : NULL;
}

/* A string, or a number as text (resolution 128), or an array of numbers joined by 'x'. */
static int text_of(const cJSON *o, const char *key, char **out, const char *where)
{
  const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
  if (!v)
    return 0;
  json_argv b = {{NULL}, 0};
  cJSON *one = cJSON_CreateObject();
  int bad = !one || !cJSON_AddItemReferenceToObject(one, key, (cJSON *)v) ||
            json_argv_options(&b, one, where, NULL) != SV_OK || b.argc != 2;
  if (!bad)
    *out = strdup(b.argv[1]);
  json_argv_free(&b);
  cJSON_Delete(one);
  if (bad || !*out) {
    cli_say("supervox serve: %s: \"%s\" must be a string, a number or an array of numbers\n", where, key);
    return 2;
  }
  return 0;
}

static int read_limits(const cJSON *l, serve_limits *lim, const char *path)
{
  const char *keys[5] = {"body", "side", "pixels", "queue", "samples"};
  const double max[5] = {1 << 30, 32768, 1 << 30, 1 << 20, 1e15};
  for (int k = 0; k < 5; ++k) {
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(l, keys[k]);
    if (!v)
      continue;
    if (!cJSON_IsNumber(v) || !(v->valuedouble >= 1 && v->valuedouble <= max[k])) {
      cli_say("supervox serve: %s: limits.%s must be a number in [1, %.0f]\n", path, keys[k], max[k]);
      return 2;
    }
    if (k == 0)
      lim->body = (size_t)v->valuedouble;
    else if (k == 1)
      lim->side = (int)v->valuedouble;
    else if (k == 2)
      lim->pixels = (int64_t)v->valuedouble;
    else if (k == 3)
      lim->queue = (int)v->valuedouble;
    else
      lim->samples = (int64_t)v->valuedouble;
  }
  return 0;
}

static int read_dataset(serve_config *c, const cJSON *d, const char *dir, const char *path)
{
  char where[256];
  snprintf(where, sizeof where, "%s: datasets.%s", path, d->string);
  const char *file = string_of(d, "file");
  if (!cJSON_IsObject(d) || !file) {
    cli_say("supervox serve: %s: a dataset is an object with \"file\"\n", where);
    return 2;
  }
  static const char *const known[] = {"file", "field", "resolution", "supervoxels", "clip", "gradients", "voxel-size",
                                      "voxel_size", NULL};
  const cJSON *v;
  cJSON_ArrayForEach(v, d)
  {
    int ok = 0;
    for (int k = 0; known[k]; ++k)
      ok |= !strcmp(v->string, known[k]);
    if (!ok) {
      cli_say("supervox serve: %s: unknown key \"%s\" (file, field, resolution, supervoxels, clip, gradients, "
              "voxel-size)\n",
              where, v->string);
      return 2;
    }
  }
  char full[4096];
  if (snprintf(full, sizeof full, "%s%s%s", file[0] == '/' || !dir[0] ? "" : dir, file[0] == '/' || !dir[0] ? "" : "/",
               file) >= (int)sizeof full) {
    cli_say("supervox serve: %s: file name too long\n", where);
    return 2;
  }
  if (add_dataset(c, d->string, full, where))
    return 2;
  serve_dataset *ds = &c->datasets[c->ndatasets - 1];
  ds->field = dup_or_null(string_of(d, "field"));
  ds->gradients = dup_or_null(string_of(d, "gradients"));
  const cJSON *vs = cJSON_GetObjectItemCaseSensitive(d, "voxel-size");
  if (!vs)
    vs = cJSON_GetObjectItemCaseSensitive(d, "voxel_size");
  if (vs && (!cJSON_IsNumber(vs) || !(vs->valuedouble > 0))) {
    cli_say("supervox serve: %s: \"voxel-size\" must be a positive number\n", where);
    return 2;
  }
  ds->voxel_size = vs ? vs->valuedouble : 0;
  return text_of(d, "resolution", &ds->resolution, where) || text_of(d, "supervoxels", &ds->supervoxels, where) ||
                 text_of(d, "clip", &ds->clip, where)
             ? 2
             : 0;
}

int serve_config_read(const char *path, serve_config *c)
{
  defaults(c);
  cJSON *root = NULL;
  if (sv_json_read_file(path, &root) != SV_OK) {
    cli_say("supervox serve: %s\n", sv_last_error());
    return 2;
  }
  char dir[4096] = "";
  const char *slash = strrchr(path, '/');
  if (slash)
    snprintf(dir, sizeof dir, "%.*s", (int)(slash - path), path);
  int r = 0;
  const cJSON *v;
  static const char *const known[] = {"listen", "token", "store", "no-store", "no_store", "memory", "limits",
                                      "datasets", "compositing", NULL};
  if (!cJSON_IsObject(root)) {
    cli_say("supervox serve: %s: the configuration must be an object\n", path);
    r = 2;
  }
  cJSON_ArrayForEach(v, root)
  {
    int ok = 0;
    for (int k = 0; known[k]; ++k)
      ok |= !strcmp(v->string, known[k]);
    if (!ok && !r) {
      cli_say("supervox serve: %s: unknown key \"%s\" (listen, token, store, no-store, memory, compositing, limits, "
              "datasets)\n",
              path, v->string);
      r = 2;
    }
  }
  const char *listen = string_of(root, "listen"), *store = string_of(root, "store"), *memory = string_of(root, "memory");
  const cJSON *mem = cJSON_GetObjectItemCaseSensitive(root, "memory");
  const cJSON *limits = cJSON_GetObjectItemCaseSensitive(root, "limits");
  const cJSON *datasets = cJSON_GetObjectItemCaseSensitive(root, "datasets");
  if (!r && listen)
    r = serve_config_listen(listen, c);
  const char *comp = string_of(root, "compositing");
  if (!r && comp && sv_compositing_parse(comp, &c->compositing) != SV_OK) {
    cli_say("supervox serve: %s: \"compositing\" is \"direct\" or \"binary-swap\"\n", path);
    r = 2;
  }
  if (!r && string_of(root, "token"))
    c->token = strdup(string_of(root, "token"));
  if (!r && store)
    c->store = strdup(store);
  c->no_store = cJSON_IsTrue(cJSON_GetObjectItemCaseSensitive(root, "no-store")) ||
                cJSON_IsTrue(cJSON_GetObjectItemCaseSensitive(root, "no_store"));
  if (!r && mem && !(memory ? parse_bytes(memory, &c->memory)
                            : cJSON_IsNumber(mem) && mem->valuedouble >= 0 && (c->memory = (int64_t)mem->valuedouble, 1))) {
    cli_say("supervox serve: %s: \"memory\" must be bytes (a number, or 500M, 2G)\n", path);
    r = 2;
  }
  if (!r && limits)
    r = cJSON_IsObject(limits) ? read_limits(limits, &c->limits, path)
                               : (cli_say("supervox serve: %s: \"limits\" must be an object\n", path), 2);
  if (!r && (!cJSON_IsObject(datasets) || !datasets->child)) {
    cli_say("supervox serve: %s: \"datasets\" must be an object of datasets by name\n", path);
    r = 2;
  }
  const cJSON *each = r ? NULL : datasets;
  cJSON_ArrayForEach(v, each)
  {
    if ((r = read_dataset(c, v, dir, path)))
      break;
  }
  cJSON_Delete(root);
  return r;
}

serve_dataset *serve_config_find(const serve_config *c, const char *name)
{
  for (int i = 0; i < c->ndatasets; ++i)
    if (!strcmp(c->datasets[i].name, name))
      return &c->datasets[i];
  return NULL;
}

void serve_config_free(serve_config *c)
{
  for (int i = 0; i < c->ndatasets; ++i) {
    serve_dataset *d = &c->datasets[i];
    sv_frame_destroy(&d->frame);
    sv_scene_destroy(&d->scene);
    free(d->scene_key);
    sv_mesh_destroy(&d->glb_mesh);
    sv_surface_cache_destroy(&d->glb_cache);
    sv_source_destroy(&d->source);
    free(d->name);
    free(d->file);
    free(d->field);
    free(d->resolution);
    free(d->supervoxels);
    free(d->clip);
    free(d->gradients);
    free(d->info);
  }
  free(c->datasets);
  free(c->token);
  free(c->store);
  memset(c, 0, sizeof *c);
}
