/* The server's HTTP side (serve.h): libmicrohttpd with a thread per connection. Requests the
 * ranks must answer become jobs for the main thread; the rest is answered here. */
#include "serve.h"

#include "supervox/files.h"
#include "supervox/log.h"

#include <cjson/cJSON.h>
#include <microhttpd.h>
#include <arpa/inet.h>
#include <dlfcn.h>
#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

/* libmicrohttpd, opened when the server starts rather than linked: it brings GnuTLS and nine
 * more libraries into every process, and every other command would pay their start-up. */
#define SV_MHD_LIBRARY "libmicrohttpd.so.12" /* Debian 12's libmicrohttpd12 */
static struct {
  void *lib;
  struct MHD_Daemon *(*start_daemon)(unsigned int, uint16_t, MHD_AcceptPolicyCallback, void *,
                                     MHD_AccessHandlerCallback, void *, ...);
  void (*stop_daemon)(struct MHD_Daemon *);
  const union MHD_DaemonInfo *(*get_daemon_info)(struct MHD_Daemon *, enum MHD_DaemonInfoType, ...);
  const char *(*lookup_connection_value)(struct MHD_Connection *, enum MHD_ValueKind, const char *);
  int (*get_connection_values)(struct MHD_Connection *, enum MHD_ValueKind, MHD_KeyValueIterator, void *);
  struct MHD_Response *(*create_response_from_buffer)(size_t, void *, enum MHD_ResponseMemoryMode);
  enum MHD_Result (*add_response_header)(struct MHD_Response *, const char *, const char *);
  enum MHD_Result (*queue_response)(struct MHD_Connection *, unsigned int, struct MHD_Response *);
  void (*destroy_response)(struct MHD_Response *);
} mhd;

static sv_status load_mhd(void)
{
  if (mhd.lib)
    return SV_OK;
  void *lib = dlopen(SV_MHD_LIBRARY, RTLD_NOW | RTLD_LOCAL);
  SV_CHECK(lib, SV_ERR_EXTERNAL, "cannot load %s (Debian's libmicrohttpd12): %s", SV_MHD_LIBRARY, dlerror());
  int missing = 0;
#define SV_MHD_SYM(field, name) missing |= !(*(void **)&mhd.field = dlsym(lib, name))
  SV_MHD_SYM(start_daemon, "MHD_start_daemon");
  SV_MHD_SYM(stop_daemon, "MHD_stop_daemon");
  SV_MHD_SYM(get_daemon_info, "MHD_get_daemon_info");
  SV_MHD_SYM(lookup_connection_value, "MHD_lookup_connection_value");
  SV_MHD_SYM(get_connection_values, "MHD_get_connection_values");
  SV_MHD_SYM(create_response_from_buffer, "MHD_create_response_from_buffer");
  SV_MHD_SYM(add_response_header, "MHD_add_response_header");
  SV_MHD_SYM(queue_response, "MHD_queue_response");
  SV_MHD_SYM(destroy_response, "MHD_destroy_response");
#undef SV_MHD_SYM
  if (missing) {
    dlclose(lib);
    return sv_error(SV_ERR_EXTERNAL, "%s lacks functions supervox serve calls", SV_MHD_LIBRARY);
  }
  mhd.lib = lib;
  return SV_OK;
}

struct serve_job {
  serve_job_kind kind;
  char *body;
  char session[128];    /* the client's session ("": none); a newer request of it supersedes this one */
  serve_answer answer;
  int done;
  pthread_cond_t cond;
  serve_job *next;
};

enum { LATENCIES = 1024 }; /* the last render requests' times, for percentiles */

struct serve_http {
  serve_state *s;
  struct MHD_Daemon *daemon;
  pthread_mutex_t lock;
  pthread_cond_t ready; /* a job was queued */
  serve_job *head, *tail;
  int queued, closed;
  int rendering;        /* the main thread holds a job */
  char last_session[128]; /* of the job taken last: the next goes to another client when one waits */
  /* statistics, under lock */
  double started;
  int64_t requests, by_class[6], renders_ok, superseded, refused;
  double latency[LATENCIES];
  int64_t nlatency;
};

/* One connection's request as it arrives. */
typedef struct request {
  char *body;
  size_t size, cap;
  int too_big;
} request;

void serve_answer_free(serve_answer *a)
{
  free(a->body);
  memset(a, 0, sizeof *a);
}

void serve_answer_json(serve_answer *a, int status, char *text)
{
  a->status = status;
  a->type = "application/json";
  a->body = text;
  a->size = text ? strlen(text) : 0;
}

void serve_answer_error(serve_answer *a, int status, const char *where, const char *message)
{
  char text[2048]; /* the command line's words, without its line ends and its pointer to --help */
  snprintf(text, sizeof text, "%s", message && *message ? message : "failed");
  char *help = strstr(text, " (see --help)");
  if (help)
    *help = '\0';
  for (size_t n = strlen(text); n && (text[n - 1] == '\n' || text[n - 1] == ' '); --n)
    text[n - 1] = '\0';
  cJSON *j = cJSON_CreateObject();
  cJSON_AddStringToObject(j, "error", text);
  cJSON_AddStringToObject(j, "where", where ? where : "");
  free(a->body);
  a->body = NULL;
  serve_answer_json(a, status, j ? cJSON_PrintUnformatted(j) : NULL);
  cJSON_Delete(j);
}

serve_job_kind serve_job_kind_of(const serve_job *j) { return j->kind; }
char *serve_job_body(serve_job *j) { return j->body; }

/* The answer to the waiting thread; the queue's lock is held. */
static void complete(serve_job *j, serve_answer *a)
{
  j->answer = *a;
  memset(a, 0, sizeof *a);
  j->done = 1;
  pthread_cond_broadcast(&j->cond);
}

void serve_job_done(serve_http *h, serve_job *j, serve_answer *a)
{
  pthread_mutex_lock(&h->lock); /* so the waiting thread cannot miss the signal */
  h->rendering = 0;
  complete(j, a);
  pthread_mutex_unlock(&h->lock);
}

/* Answers 409 to the waiting jobs of this session: only its newest request is rendered, so
 * latency never piles up while a user drags. The queue's lock is held. */
static void supersede(serve_http *h, const char *session)
{
  serve_job **at = &h->head, *last = NULL;
  while (*at) {
    serve_job *j = *at;
    if (session[0] && !strcmp(j->session, session)) {
      *at = j->next;
      --h->queued;
      serve_answer a;
      memset(&a, 0, sizeof a);
      serve_answer_error(&a, 409, "session", "superseded by a newer request of the same session");
      complete(j, &a);
    } else {
      last = j;
      at = &j->next;
    }
  }
  h->tail = last;
}

/* Queues a job and waits for its answer; 503 when the queue is full or closing. */
static void run_job(serve_http *h, serve_job_kind kind, char *body, const char *session, serve_answer *a)
{
  serve_job j;
  memset(&j, 0, sizeof j);
  j.kind = kind;
  j.body = body;
  snprintf(j.session, sizeof j.session, "%s", session ? session : "");
  pthread_cond_init(&j.cond, NULL);
  pthread_mutex_lock(&h->lock);
  supersede(h, j.session);
  if (h->closed || h->queued >= h->s->config->limits.queue) {
    const int closed = h->closed; /* read under the lock */
    pthread_mutex_unlock(&h->lock);
    pthread_cond_destroy(&j.cond);
    serve_answer_error(a, 503, "queue", closed ? "the server is stopping" : "too many requests waiting; try again");
    snprintf(a->headers, sizeof a->headers, "Retry-After: 1\n");
    return;
  }
  if (h->tail)
    h->tail->next = &j;
  else
    h->head = &j;
  h->tail = &j;
  ++h->queued;
  pthread_cond_signal(&h->ready);
  while (!j.done)
    pthread_cond_wait(&j.cond, &h->lock);
  pthread_mutex_unlock(&h->lock);
  pthread_cond_destroy(&j.cond);
  *a = j.answer;
}

serve_job *serve_http_next(serve_http *h, int timeout_ms)
{
  struct timespec until;
  clock_gettime(CLOCK_REALTIME, &until);
  until.tv_sec += timeout_ms / 1000;
  until.tv_nsec += (long)(timeout_ms % 1000) * 1000000L;
  if (until.tv_nsec >= 1000000000L) {
    until.tv_sec += 1;
    until.tv_nsec -= 1000000000L;
  }
  pthread_mutex_lock(&h->lock);
  while (!h->head && !h->closed)
    if (pthread_cond_timedwait(&h->ready, &h->lock, &until) == ETIMEDOUT)
      break;
  /* fair between clients: the first job of another session than the last one served, else the
   * first (a session has at most one waiting, latest-wins; requests without one take turns) */
  serve_job **at = &h->head, *prev = NULL;
  for (serve_job **p = &h->head, *before = NULL; *p; before = *p, p = &(*p)->next)
    if (!(*p)->session[0] || strcmp((*p)->session, h->last_session)) {
      at = p;
      prev = before;
      break;
    }
  serve_job *j = *at;
  if (j) {
    *at = j->next;
    if (h->tail == j)
      h->tail = prev;
    --h->queued;
    h->rendering = 1;
    snprintf(h->last_session, sizeof h->last_session, "%s", j->session);
  }
  pthread_mutex_unlock(&h->lock);
  return j;
}

static enum MHD_Result add_query(void *cls, enum MHD_ValueKind kind, const char *key, const char *value)
{
  (void)kind;
  cJSON *o = cls;
  if (!value || !*value || !strcmp(value, "true")) {
    cJSON_AddTrueToObject(o, key);
    return MHD_YES;
  }
  if (!strcmp(value, "false")) {
    cJSON_AddFalseToObject(o, key);
    return MHD_YES;
  }
  char *end;
  const double x = strtod(value, &end);
  if (end != value && !*end)
    cJSON_AddNumberToObject(o, key, x);
  else
    cJSON_AddStringToObject(o, key, value);
  return MHD_YES;
}

static void health(serve_http *h, serve_answer *a)
{
  cJSON *j = cJSON_CreateObject();
  cJSON_AddStringToObject(j, "status", "ok");
  cJSON_AddStringToObject(j, "version", sv_version());
  cJSON_AddNumberToObject(j, "ranks", h->s->size);
  cJSON_AddNumberToObject(j, "datasets", h->s->config->ndatasets);
  serve_answer_json(a, 200, cJSON_PrintUnformatted(j));
  cJSON_Delete(j);
}

static void list_datasets(serve_http *h, serve_answer *a)
{
  cJSON *j = cJSON_CreateObject(), *list = cJSON_AddArrayToObject(j, "datasets");
  for (int i = 0; i < h->s->config->ndatasets; ++i) {
    const serve_dataset *d = &h->s->config->datasets[i];
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "name", d->name);
    const char *field = __atomic_load_n(&d->field, __ATOMIC_ACQUIRE); /* the main thread may be setting it */
    if (field)
      cJSON_AddStringToObject(o, "field", field);
    cJSON_AddItemToArray(list, o);
  }
  serve_answer_json(a, 200, cJSON_PrintUnformatted(j));
  cJSON_Delete(j);
}

static int by_value(const void *a, const void *b)
{
  const double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* Percentiles p (0..1) of the kept render latencies into q; the lock is held. */
static int latency_quantiles(serve_http *h, const double *p, int np, double *q)
{
  const int n = (int)(h->nlatency < LATENCIES ? h->nlatency : LATENCIES);
  double sorted[LATENCIES];
  memcpy(sorted, h->latency, sizeof(double) * (size_t)n);
  qsort(sorted, (size_t)n, sizeof *sorted, by_value);
  for (int i = 0; i < np; ++i)
    q[i] = n ? sorted[(int)(p[i] * (n - 1) + 0.5)] : 0;
  return n;
}

static const char *const origin_names[4] = {"resampled", "store", "resident", "gathered"};

static void stats(serve_http *h, serve_answer *a)
{
  sv_cache_stats cs;
  sv_cache_stats_get(h->s->cache, &cs);
  const double p[4] = {0.5, 0.9, 0.99, 1.0};
  double q[4];
  cJSON *j = cJSON_CreateObject();
  pthread_mutex_lock(&h->lock);
  const int n = latency_quantiles(h, p, 4, q);
  cJSON_AddNumberToObject(j, "uptime_seconds", sv_time_now() - h->started);
  cJSON_AddNumberToObject(j, "requests", (double)h->requests);
  cJSON *cl = cJSON_AddObjectToObject(j, "answers");
  static const char *const classes[6] = {"", "1xx", "2xx", "3xx", "4xx", "5xx"};
  for (int k = 1; k < 6; ++k)
    cJSON_AddNumberToObject(cl, classes[k], (double)h->by_class[k]);
  cJSON_AddNumberToObject(j, "renders", (double)h->renders_ok);
  cJSON_AddNumberToObject(j, "superseded", (double)h->superseded);
  cJSON_AddNumberToObject(j, "refused_full", (double)h->refused);
  cJSON_AddNumberToObject(j, "in_flight", h->rendering + h->queued);
  cJSON *lat = cJSON_AddObjectToObject(j, "render_seconds");
  cJSON_AddNumberToObject(lat, "count", n);
  cJSON_AddNumberToObject(lat, "p50", q[0]);
  cJSON_AddNumberToObject(lat, "p90", q[1]);
  cJSON_AddNumberToObject(lat, "p99", q[2]);
  cJSON_AddNumberToObject(lat, "max", q[3]);
  pthread_mutex_unlock(&h->lock);
  cJSON *vol = cJSON_AddObjectToObject(j, "volumes");
  for (int k = 0; k < 4; ++k)
    cJSON_AddNumberToObject(vol, origin_names[k], (double)__atomic_load_n(&h->s->origins[k], __ATOMIC_RELAXED));
  cJSON *mem = cJSON_AddObjectToObject(j, "resident");
  cJSON_AddNumberToObject(mem, "bytes", (double)cs.bytes);
  cJSON_AddNumberToObject(mem, "budget", (double)cs.budget);
  cJSON_AddNumberToObject(mem, "volumes", cs.volumes);
  cJSON_AddNumberToObject(mem, "hits", (double)cs.hits);
  cJSON_AddNumberToObject(mem, "misses", (double)cs.misses);
  cJSON_AddNumberToObject(mem, "evictions", (double)cs.evictions);
  serve_answer_json(a, 200, cJSON_PrintUnformatted(j));
  cJSON_Delete(j);
}

/* The same for Prometheus (text exposition format 0.0.4). */
static void metrics(serve_http *h, serve_answer *a)
{
  sv_cache_stats cs;
  sv_cache_stats_get(h->s->cache, &cs);
  const double p[3] = {0.5, 0.9, 0.99};
  double q[3];
  size_t cap = 8192, at = 0;
  char *t = malloc(cap);
  if (!t) {
    serve_answer_error(a, 500, "metrics", "out of memory");
    return;
  }
#define EMIT(...) at += (size_t)snprintf(t + at, at < cap ? cap - at : 0, __VA_ARGS__)
  pthread_mutex_lock(&h->lock);
  const int n = latency_quantiles(h, p, 3, q);
  EMIT("# HELP supervox_requests_total HTTP requests answered, by status class.\n"
       "# TYPE supervox_requests_total counter\n");
  for (int k = 1; k < 6; ++k)
    EMIT("supervox_requests_total{class=\"%dxx\"} %lld\n", k, (long long)h->by_class[k]);
  EMIT("# HELP supervox_superseded_total Render requests answered 409: a newer one of their session came.\n"
       "# TYPE supervox_superseded_total counter\nsupervox_superseded_total %lld\n", (long long)h->superseded);
  EMIT("# HELP supervox_render_seconds Render requests end to end (the last %d).\n"
       "# TYPE supervox_render_seconds summary\n", LATENCIES);
  for (int k = 0; k < 3; ++k)
    EMIT("supervox_render_seconds{quantile=\"%g\"} %.6f\n", p[k], q[k]);
  EMIT("supervox_render_seconds_count %d\n", n);
  EMIT("# HELP supervox_in_flight Render requests being rendered or waiting.\n"
       "# TYPE supervox_in_flight gauge\nsupervox_in_flight %d\n", h->rendering + h->queued);
  pthread_mutex_unlock(&h->lock);
  EMIT("# HELP supervox_volumes_total Volumes of renders, by where they came from.\n"
       "# TYPE supervox_volumes_total counter\n");
  for (int k = 0; k < 4; ++k)
    EMIT("supervox_volumes_total{origin=\"%s\"} %lld\n", origin_names[k],
         (long long)__atomic_load_n(&h->s->origins[k], __ATOMIC_RELAXED));
  EMIT("# HELP supervox_resident_bytes Bytes of resident volumes (rank 0).\n"
       "# TYPE supervox_resident_bytes gauge\nsupervox_resident_bytes %zu\n", cs.bytes);
  EMIT("# HELP supervox_resident_budget_bytes The budget of resident volumes per rank.\n"
       "# TYPE supervox_resident_budget_bytes gauge\nsupervox_resident_budget_bytes %zu\n", cs.budget);
#undef EMIT
  if (at >= cap) {
    free(t);
    serve_answer_error(a, 500, "metrics", "the metrics outgrew their buffer");
    return;
  }
  a->status = 200;
  a->type = "text/plain; version=0.0.4";
  a->body = t;
  a->size = at;
}

/* The request's session: the X-Session header, else the body's "session" key (never guessed
 * from addresses: many users share one). */
static const char *session_of(struct MHD_Connection *c, const char *body)
{
  static _Thread_local char buf[128];
  const char *h = mhd.lookup_connection_value(c, MHD_HEADER_KIND, "X-Session");
  buf[0] = '\0';
  if (h) {
    snprintf(buf, sizeof buf, "%s", h);
    return buf;
  }
  cJSON *j = cJSON_Parse(body);
  const cJSON *s = cJSON_GetObjectItemCaseSensitive(j, "session");
  if (cJSON_IsString(s))
    snprintf(buf, sizeof buf, "%s", s->valuestring);
  cJSON_Delete(j);
  return buf;
}

/* The built-in colormaps, for a client's scalar bar and editor: points of value, r, g, b. */
static void colormaps(serve_answer *a)
{
  cJSON *j = cJSON_CreateObject(), *list = cJSON_AddArrayToObject(j, "colormaps");
  for (int i = 0; sv_colormap_name(i); ++i) {
    const double *x;
    const float *rgb;
    int n;
    if (sv_colormap(sv_colormap_name(i), &x, &rgb, &n) != SV_OK)
      continue;
    cJSON *m = cJSON_CreateObject(), *pts = cJSON_AddArrayToObject(m, "points");
    cJSON_AddStringToObject(m, "name", sv_colormap_name(i));
    for (int k = 0; k < n; ++k) {
      const double p[4] = {x[k], rgb[3 * k], rgb[3 * k + 1], rgb[3 * k + 2]};
      cJSON_AddItemToArray(pts, cJSON_CreateDoubleArray(p, 4));
    }
    cJSON_AddItemToArray(list, m);
  }
  serve_answer_json(a, 200, cJSON_PrintUnformatted(j));
  cJSON_Delete(j);
}

/* The web viewer's files by URL: a fixed list, so no URL names any other file. */
static const char *viewer_file(const char *url)
{
  static const char *const files[][2] = {{"/", "index.html"}, {"/index.html", "index.html"},
                                         {"/viewer.js", "viewer.js"}, {"/viewer.css", "viewer.css"}};
  for (size_t i = 0; i < sizeof files / sizeof files[0]; ++i)
    if (!strcmp(url, files[i][0]))
      return files[i][1];
  return NULL;
}

/* The viewer's folder: $SUPERVOX_VIEWER_DIR, else share/supervox/viewer beside an installed
 * bin/supervox, else the source tree's tools/viewer. */
static void viewer_path(const char *name, char *buf, size_t cap)
{
  const char *env = getenv("SUPERVOX_VIEWER_DIR");
  if (env && *env) {
    snprintf(buf, cap, "%s/%s", env, name);
    return;
  }
  char exe[4096];
  const ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
  if (n > 0) {
    exe[n] = '\0';
    char *slash = strrchr(exe, '/');
    if (slash) {
      *slash = '\0';
      snprintf(buf, cap, "%s/../share/supervox/viewer/%s", exe, name);
      if (access(buf, R_OK) == 0)
        return;
    }
  }
  snprintf(buf, cap, "%s/%s", SV_VIEWER_SOURCE_DIR, name);
}

static void static_file(const char *name, serve_answer *a)
{
  char path[4200];
  viewer_path(name, path, sizeof path);
  char *text = NULL;
  size_t n = 0;
  if (sv_read_whole_file(path, (size_t)8 << 20, &text, &n) != SV_OK) {
    serve_answer_error(a, 404, name, sv_last_error());
    return;
  }
  const char *dot = strrchr(name, '.');
  a->status = 200;
  a->type = !strcmp(dot, ".html") ? "text/html; charset=utf-8"
            : !strcmp(dot, ".js") ? "text/javascript; charset=utf-8"
                                  : "text/css; charset=utf-8";
  a->body = text;
  a->size = n;
}

static int authorized(serve_http *h, struct MHD_Connection *c)
{
  const char *token = h->s->config->token;
  if (!token)
    return 1;
  const char *got = mhd.lookup_connection_value(c, MHD_HEADER_KIND, "Authorization");
  if (!got || strncmp(got, "Bearer ", 7))
    return 0;
  got += 7;
  const size_t n = strlen(token), m = strlen(got);
  unsigned diff = n != m; /* every byte compared: the time tells nothing of how much matched */
  for (size_t i = 0; i < n; ++i)
    diff |= (unsigned char)token[i] ^ (unsigned char)(i < m ? got[i] : 0);
  return diff == 0;
}

static void route(serve_http *h, struct MHD_Connection *c, const char *url, const char *method, request *q,
                  serve_answer *a)
{
  const int get = !strcmp(method, "GET") || !strcmp(method, "HEAD"), post = !strcmp(method, "POST");
  if (!authorized(h, c) && !(get && viewer_file(url))) { /* the page is public; its API calls are not */
    serve_answer_error(a, 401, "authorization", "this server needs \"Authorization: Bearer TOKEN\"");
    snprintf(a->headers, sizeof a->headers, "WWW-Authenticate: Bearer\n");
  } else if (q->too_big) {
    serve_answer_error(a, 413, "body", "the request body is larger than the server's limit");
  } else if (!strcmp(url, "/api/health")) {
    get ? health(h, a) : serve_answer_error(a, 405, url, "GET only");
  } else if (!strcmp(url, "/api/datasets")) {
    get ? list_datasets(h, a) : serve_answer_error(a, 405, url, "GET only");
  } else if (!strncmp(url, "/api/datasets/", 14) && strchr(url + 14, '/') &&
             (!strcmp(strchr(url + 14, '/'), "/volume.vdb") || !strcmp(strchr(url + 14, '/'), "/surface.glb"))) {
    const int surface = !strcmp(strchr(url + 14, '/'), "/surface.glb");
    char name[128];
    snprintf(name, sizeof name, "%.*s", (int)(strchr(url + 14, '/') - (url + 14)), url + 14);
    cJSON *o = cJSON_CreateObject();
    if (o)
      mhd.get_connection_values(c, MHD_GET_ARGUMENT_KIND, add_query, o);
    while (cJSON_GetObjectItemCaseSensitive(o, "dataset")) /* the path's dataset, whatever the query says */
      cJSON_DeleteItemFromObjectCaseSensitive(o, "dataset");
    cJSON_AddStringToObject(o, "dataset", name);
    char *body = o ? cJSON_PrintUnformatted(o) : NULL;
    cJSON_Delete(o);
    if (!get)
      serve_answer_error(a, 405, url, "GET only");
    else if (!serve_config_find(h->s->config, name))
      serve_answer_error(a, 404, url, "no such dataset");
    else if (!body)
      serve_answer_error(a, 500, url, "out of memory");
    else
      run_job(h, surface ? SERVE_JOB_SURFACE : SERVE_JOB_EXPORT, body, NULL, a);
    free(body);
  } else if (!strncmp(url, "/api/datasets/", 14) && !strchr(url + 14, '/')) {
    if (!get) {
      serve_answer_error(a, 405, url, "GET only");
    } else if (!serve_config_find(h->s->config, url + 14)) { /* names only: never a path */
      serve_answer_error(a, 404, url, "no such dataset");
    } else {
      char *name = strdup(url + 14);
      name ? run_job(h, SERVE_JOB_DESCRIBE, name, NULL, a) : serve_answer_error(a, 500, url, "out of memory");
      free(name);
    }
  } else if (!strcmp(url, "/api/render")) {
    char *body = NULL;
    if (post) {
      body = q->body ? q->body : strdup("");
      q->body = NULL;
    } else if (get) { /* the same keys as query parameters, for links */
      cJSON *o = cJSON_CreateObject();
      mhd.get_connection_values(c, MHD_GET_ARGUMENT_KIND, add_query, o);
      body = o ? cJSON_PrintUnformatted(o) : NULL;
      cJSON_Delete(o);
    }
    if (!post && !get)
      serve_answer_error(a, 405, url, "GET or POST");
    else if (!body)
      serve_answer_error(a, 500, url, "out of memory");
    else
      run_job(h, SERVE_JOB_RENDER, body, session_of(c, body), a);
    free(body);
  } else if (!strcmp(url, "/api/stats")) {
    get ? stats(h, a) : serve_answer_error(a, 405, url, "GET only");
  } else if (!strcmp(url, "/metrics")) {
    get ? metrics(h, a) : serve_answer_error(a, 405, url, "GET only");
  } else if (!strcmp(url, "/api/colormaps")) {
    get ? colormaps(a) : serve_answer_error(a, 405, url, "GET only");
  } else if (get && viewer_file(url)) {
    static_file(viewer_file(url), a);
  } else {
    serve_answer_error(a, 404, url,
                       "no such resource (/api/health, /api/datasets, /api/datasets/NAME, /api/datasets/NAME/volume.vdb, "
                       "/api/datasets/NAME/surface.glb, /api/render)");
  }
}

static enum MHD_Result send_answer(struct MHD_Connection *c, serve_answer *a)
{
  struct MHD_Response *r = mhd.create_response_from_buffer(a->size, a->body ? a->body : (void *)"",
                                                           a->body ? MHD_RESPMEM_MUST_FREE : MHD_RESPMEM_PERSISTENT);
  if (!r) {
    serve_answer_free(a);
    return MHD_NO;
  }
  a->body = NULL; /* the response frees it */
  mhd.add_response_header(r, "Content-Type", a->type ? a->type : "application/octet-stream");
  mhd.add_response_header(r, "Cache-Control", "no-store");
  for (char *line = a->headers; *line;) {
    char *end = strchr(line, '\n'), *colon = strchr(line, ':');
    if (!end)
      break;
    *end = '\0';
    if (colon && colon < end) {
      *colon = '\0';
      mhd.add_response_header(r, line, colon + 1 + (colon[1] == ' '));
    }
    line = end + 1;
  }
  const enum MHD_Result ret = mhd.queue_response(c, (unsigned)a->status, r);
  mhd.destroy_response(r);
  return ret;
}

/* The statistics of an answer (its latency from t, for renders). */
static void count_answer(serve_http *h, const char *url, const serve_answer *a, double t)
{
  pthread_mutex_lock(&h->lock);
  ++h->requests;
  ++h->by_class[a->status / 100 >= 1 && a->status / 100 <= 5 ? a->status / 100 : 5];
  if (a->status == 409)
    ++h->superseded;
  else if (a->status == 503)
    ++h->refused;
  if (a->status == 200 && !strcmp(url, "/api/render")) {
    h->latency[h->nlatency++ % LATENCIES] = sv_time_now() - t;
    ++h->renders_ok;
  }
  pthread_mutex_unlock(&h->lock);
}

static enum MHD_Result on_request(void *cls, struct MHD_Connection *c, const char *url, const char *method,
                                  const char *version, const char *upload, size_t *upload_size, void **state)
{
  (void)version;
  serve_http *h = cls;
  request *q = *state;
  if (!q) { /* the headers: the body, if any, follows in later calls */
    q = calloc(1, sizeof *q);
    if (!q)
      return MHD_NO;
    *state = q;
    /* refused before the body is read: no token (the page's files need none), or a body announced
     * larger than the limit; MHD then discards what the client sends */
    const char *length = mhd.lookup_connection_value(c, MHD_HEADER_KIND, MHD_HTTP_HEADER_CONTENT_LENGTH);
    const int get = !strcmp(method, "GET") || !strcmp(method, "HEAD");
    serve_answer a;
    memset(&a, 0, sizeof a);
    if (!authorized(h, c) && !(get && viewer_file(url))) {
      serve_answer_error(&a, 401, "authorization", "this server needs \"Authorization: Bearer TOKEN\"");
      snprintf(a.headers, sizeof a.headers, "WWW-Authenticate: Bearer\n");
    } else if (length && strtod(length, NULL) > (double)h->s->config->limits.body) {
      serve_answer_error(&a, 413, "body", "the request body is larger than the server's limit");
    } else {
      return MHD_YES;
    }
    count_answer(h, url, &a, sv_time_now());
    return send_answer(c, &a);
  }
  if (*upload_size) {
    const size_t n = *upload_size;
    *upload_size = 0;
    if (q->too_big || q->size + n > h->s->config->limits.body) {
      q->too_big = 1;
      return MHD_YES;
    }
    if (q->size + n + 1 > q->cap) {
      size_t cap = q->cap ? 2 * q->cap : 4096;
      while (cap < q->size + n + 1)
        cap *= 2;
      char *grown = realloc(q->body, cap);
      if (!grown)
        return MHD_NO;
      q->body = grown;
      q->cap = cap;
    }
    memcpy(q->body + q->size, upload, n);
    q->size += n;
    q->body[q->size] = '\0';
    return MHD_YES;
  }
  serve_answer a;
  memset(&a, 0, sizeof a);
  const double t = sv_time_now();
  route(h, c, url, method, q, &a);
  count_answer(h, url, &a, t);
  return send_answer(c, &a);
}

static void on_completed(void *cls, struct MHD_Connection *c, void **state, enum MHD_RequestTerminationCode why)
{
  (void)cls, (void)c, (void)why;
  request *q = *state;
  if (q) {
    free(q->body);
    free(q);
  }
  *state = NULL;
}

sv_status serve_http_start(serve_state *s, serve_http **out, int *port)
{
  *out = NULL;
  SV_CALL(load_mhd());
  serve_http *h = calloc(1, sizeof *h);
  SV_CHECK(h, SV_ERR_NOMEM, "out of memory");
  h->s = s;
  h->started = sv_time_now();
  pthread_mutex_init(&h->lock, NULL);
  pthread_cond_init(&h->ready, NULL);
  struct sockaddr_in addr;
  memset(&addr, 0, sizeof addr);
  addr.sin_family = AF_INET;
  addr.sin_port = htons((uint16_t)s->config->port);
  inet_pton(AF_INET, s->config->host, &addr.sin_addr);
  h->daemon = mhd.start_daemon(MHD_USE_THREAD_PER_CONNECTION | MHD_USE_INTERNAL_POLLING_THREAD, (uint16_t)s->config->port,
                               NULL, NULL, on_request, h, MHD_OPTION_SOCK_ADDR, (struct sockaddr *)&addr,
                               MHD_OPTION_NOTIFY_COMPLETED, on_completed, NULL, MHD_OPTION_CONNECTION_TIMEOUT,
                               (unsigned)120, MHD_OPTION_CONNECTION_LIMIT, (unsigned)256, MHD_OPTION_END);
  if (!h->daemon) {
    const int e = errno;
    free(h);
    return sv_error(SV_ERR_IO, "cannot listen on %s:%d: %s", s->config->host, s->config->port,
                    e ? strerror(e) : "libmicrohttpd refused");
  }
  const union MHD_DaemonInfo *info = mhd.get_daemon_info(h->daemon, MHD_DAEMON_INFO_BIND_PORT);
  *port = info ? (int)info->port : s->config->port;
  *out = h;
  return SV_OK;
}

void serve_http_stop(serve_http **hp)
{
  serve_http *h = hp ? *hp : NULL;
  if (!h)
    return;
  pthread_mutex_lock(&h->lock);
  h->closed = 1;
  for (serve_job *j = h->head; j;) { /* never taken: answered, so their threads can end */
    serve_job *next = j->next;
    serve_answer a;
    memset(&a, 0, sizeof a);
    serve_answer_error(&a, 503, "queue", "the server is stopping");
    complete(j, &a);
    j = next;
  }
  h->head = h->tail = NULL;
  h->queued = 0;
  pthread_mutex_unlock(&h->lock);
  mhd.stop_daemon(h->daemon);
  pthread_cond_destroy(&h->ready);
  pthread_mutex_destroy(&h->lock);
  free(h);
  *hp = NULL;
}
