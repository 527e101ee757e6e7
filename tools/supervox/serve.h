/* supervox serve: volumes kept resident, pictures rendered on request over HTTP.
 *
 * Rank 0 runs the HTTP side (libmicrohttpd, a thread per connection). A request that needs the
 * ranks (a render) becomes a job: the connection's thread queues it and waits; the main thread
 * of rank 0 takes jobs one at a time, broadcasts each to every rank, every rank renders its
 * supervoxels, the image is composited at rank 0, and the connection's thread answers. Only
 * main threads call MPI (MPI_THREAD_FUNNELED). */
#pragma once

#include "supervox/pipeline.h"
#include "supervox/scene.h"

#include <stddef.h>
#include <stdint.h>

/* One dataset of the configuration: a file and how its volume is made. */
typedef struct serve_dataset {
  char *name, *file;
  char *field;                         /* default field (NULL: the first point array, else cell array) */
  char *resolution, *supervoxels, *clip, *gradients;
  double voxel_size;
  /* on every rank, made on first use */
  sv_source *source;
  sv_frame *frame;
  sv_scene *scene;                     /* the last request's surfaces, and what made them */
  char *scene_key;
  /* rank 0: the cells surface.glb read last (of glb_step, with their arrays) and what their
   * surfaces keep (interval structures) */
  sv_mesh *glb_mesh;
  int glb_step;
  sv_surface_cache *glb_cache;
  char *info;                          /* rank 0: GET /api/datasets/{name}'s JSON, made once */
} serve_dataset;

typedef struct serve_limits {
  size_t body;         /* bytes of a request body */
  int side;            /* pixels of an image side */
  int64_t pixels;      /* pixels of an image */
  int queue;           /* render jobs waiting; more are answered 503 */
  int64_t samples;     /* of a request, at most: rays times steps through the whole volume (its time) */
} serve_limits;

typedef struct serve_config {
  char host[64];       /* numeric IPv4 */
  int port;            /* 0: any free port (printed) */
  char *token;         /* bearer token; required unless host is loopback */
  char *store;         /* NULL: the default store */
  int no_store;
  int64_t memory;      /* bytes of resident volumes (per rank) */
  sv_par_compositing compositing; /* over ranks: direct send (with repartition) or binary swap (k-d boxes) */
  serve_limits limits;
  int ndatasets;
  serve_dataset *datasets;
} serve_config;

/* serve_config.c: a configuration file (JSON with comments), or files given on the command line,
 * each a dataset named by its file name without extension. On a bad configuration says why
 * (cli_say) and returns 2; else 0. */
int serve_config_read(const char *path, serve_config *c);
int serve_config_files(char **files, int n, serve_config *c);
/* "HOST:PORT" into c->host and c->port; 0, or 2 after saying why. */
int serve_config_listen(const char *text, serve_config *c);
/* 1 when the host is a loopback address (127.0.0.0/8). */
int serve_config_loopback(const serve_config *c);
void serve_config_free(serve_config *c);
serve_dataset *serve_config_find(const serve_config *c, const char *name);

/* An answer to a request: status, content type, malloc'ed body, extra headers. */
typedef struct serve_answer {
  int status;
  const char *type;
  void *body;
  size_t size;
  char headers[1024];  /* "Name: value\n" lines */
} serve_answer;
/* A JSON answer {"error": message, "where": where}. */
void serve_answer_error(serve_answer *a, int status, const char *where, const char *message);
void serve_answer_json(serve_answer *a, int status, char *text); /* takes text */
void serve_answer_free(serve_answer *a);

/* serve_work.c: what every rank holds and does. */
typedef struct serve_state {
  serve_config *config;
  MPI_Comm comm;       /* the job's ranks, or MPI_COMM_NULL alone */
  int rank, size;
  sv_store *store;
  sv_cache *cache;
  int64_t renders, failures;
  int64_t origins[4];  /* rank 0: the volumes of renders by sv_origin (atomic: the HTTP side reads them) */
} serve_state;

sv_status serve_state_open(serve_config *c, MPI_Comm comm, int rank, int size, serve_state *s);
void serve_state_close(serve_state *s);
/* Collective over the ranks: a render request's JSON body; rank 0 gets the answer. */
void serve_render(serve_state *s, char *body, serve_answer *a);
/* Collective: {"dataset", "field", "component", "step"} as one world-space .vdb grid at rank 0. */
void serve_export(serve_state *s, char *body, serve_answer *a);
/* GET /api/datasets/{name}/surface.glb: an isosurface or a slice as glTF (serve_surface.c); rank 0
 * alone, from the dataset's file. */
void serve_surface(serve_state *s, char *body, serve_answer *a);
/* Rank 0 alone: a dataset's description. */
void serve_dataset_describe(serve_state *s, serve_dataset *d, serve_answer *a);

/* serve_http.c: the HTTP side, on rank 0. */
typedef struct serve_http serve_http;
typedef enum serve_job_kind {
  SERVE_JOB_RENDER = 1,
  SERVE_JOB_DESCRIBE = 2,
  SERVE_JOB_STOP = 3,
  SERVE_JOB_EXPORT = 4,
  SERVE_JOB_SURFACE = 5
} serve_job_kind;
typedef struct serve_job serve_job;
/* Starts listening; prints nothing. The port actually bound is in *port. */
sv_status serve_http_start(serve_state *s, serve_http **out, int *port);
/* Stops taking connections, answers queued jobs 503, waits for the connections' threads. */
void serve_http_stop(serve_http **h);
/* The next job (NULL after timeout_ms without one). */
serve_job *serve_http_next(serve_http *h, int timeout_ms);
serve_job_kind serve_job_kind_of(const serve_job *j);
char *serve_job_body(serve_job *j);            /* the request's JSON (render), or the dataset's name */
/* Hands the answer to the waiting connection (takes a's body). */
void serve_job_done(serve_http *h, serve_job *j, serve_answer *a);
