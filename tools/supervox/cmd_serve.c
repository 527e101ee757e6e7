/* supervox serve: volumes kept resident, rendered on request over HTTP, across MPI ranks
 * (serve.h; docs/server.md). */
#include "cli.h"
#include "cli_mpi.h"
#include "commands.h"
#include "serve.h"

#include "supervox/log.h"

#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static volatile sig_atomic_t stopping = 0;

static void on_signal(int sig)
{
  (void)sig;
  stopping = 1;
}

/* A job from rank 0 to every rank: its kind and, for a render, the request. */
static int broadcast_job(const cli_mpi *mpi, int *kind, char **body)
{
  if (mpi->size <= 1)
    return 1;
  int head[2] = {*kind, *body ? (int)strlen(*body) + 1 : 0};
  if (MPI_Bcast(head, 2, MPI_INT, 0, mpi->comm) != MPI_SUCCESS)
    return 0;
  *kind = head[0];
  if (head[1] == 0)
    return 1;
  if (mpi->rank != 0 && !(*body = malloc((size_t)head[1])))
    MPI_Abort(mpi->comm, 1); /* rank 0 would wait in the broadcast below for ever */
  return MPI_Bcast(*body, head[1], MPI_CHAR, 0, mpi->comm) == MPI_SUCCESS;
}

/* Rank 0: takes jobs from the HTTP side until a signal; renders with every rank. */
static void lead(serve_state *s, serve_http *h, const cli_mpi *mpi)
{
  while (!stopping) {
    serve_job *j = serve_http_next(h, 200);
    if (!j)
      continue;
    serve_answer a;
    memset(&a, 0, sizeof a);
    if (serve_job_kind_of(j) == SERVE_JOB_DESCRIBE) {
      serve_dataset *d = serve_config_find(s->config, serve_job_body(j));
      d ? serve_dataset_describe(s, d, &a) : serve_answer_error(&a, 404, "dataset", "no such dataset");
    } else if (serve_job_kind_of(j) == SERVE_JOB_SURFACE) { /* rank 0's alone: from the file */
      serve_surface(s, serve_job_body(j), &a);
    } else {
      int kind = serve_job_kind_of(j);
      char *body = serve_job_body(j);
      if (!broadcast_job(mpi, &kind, &body))
        serve_answer_error(&a, 500, "mpi", "broadcasting the request to the ranks failed");
      else
        kind == SERVE_JOB_EXPORT ? serve_export(s, body, &a) : serve_render(s, body, &a);
    }
    serve_job_done(h, j, &a);
  }
  int kind = SERVE_JOB_STOP;
  char *none = NULL;
  broadcast_job(mpi, &kind, &none);
}

/* Ranks other than 0: render what rank 0 sends until it says stop. */
static void follow(serve_state *s, const cli_mpi *mpi)
{
  for (;;) {
    int kind = 0;
    char *body = NULL;
    if (!broadcast_job(mpi, &kind, &body) || (kind != SERVE_JOB_RENDER && kind != SERVE_JOB_EXPORT)) {
      free(body);
      return;
    }
    serve_answer a;
    kind == SERVE_JOB_EXPORT ? serve_export(s, body, &a) : serve_render(s, body, &a);
    serve_answer_free(&a);
    free(body);
  }
}

int cmd_serve(int argc, char **argv)
{
  const char *listen = NULL, *store = NULL, *memory = NULL, *field = NULL, *res = NULL, *counts = NULL, *token = NULL;
  const char *compositing = NULL;
  int no_store = 0;
  sv_option opts[] = {
    {"listen", 'l', SV_OPTION_STRING, &listen, NULL, "HOST:PORT", "address to listen on (default 127.0.0.1:8080; port 0: any free one)", 1, 0},
    {"token", 0, SV_OPTION_STRING, &token, NULL, "TOKEN", "bearer token clients must send (required to listen beyond loopback)", 1, 0},
    {"field", 'f', SV_OPTION_STRING, &field, NULL, "NAME", "default field of the files given (default: their first point array)", 1, 0},
    {"resolution", 'r', SV_OPTION_STRING, &res, NULL, "NxNxN", "samples per axis of the files given (default 128)", 1, 0},
    {"supervoxels", 's', SV_OPTION_STRING, &counts, NULL, "NxNxN", "supervoxels per axis of the files given (default auto)", 1, 0},
    {"memory", 'm', SV_OPTION_STRING, &memory, NULL, "SIZE", "bytes of resident volumes per rank, least recently used out first (default 2G)", 1, 0},
    {"store", 0, SV_OPTION_STRING, &store, NULL, "DIR", "volume store (default $SUPERVOX_STORE, else $XDG_CACHE_HOME/supervox, else ~/.cache/supervox)", 1, 0},
    {"no-store", 0, SV_OPTION_FLAG, &no_store, NULL, NULL, "neither read nor write the store", 1, 0},
    {"compositing", 0, SV_OPTION_STRING, &compositing, NULL, "HOW", "with several MPI ranks: direct (default; with load repartition) or binary-swap", 1, 0},
    {0},
  };
  const cli_command cmd = {"serve", "CONFIG.json   or   supervox serve FILE... [options]",
                           "Keep volumes resident and render them on request over HTTP (docs/server.md).",
                           "A configuration (JSON, comments allowed) names the datasets, the address, the store, the "
                           "memory budget, a token and limits; files given instead are datasets named by their file "
                           "names without extension. Under mpirun every rank takes part: rank 0 answers HTTP, every "
                           "rank renders its supervoxels. SIGINT or SIGTERM stops the server after the request in "
                           "hand. Listens on loopback unless told otherwise, and then only with a token.",
                           opts, 1, 1 << 20};
  char **pos;
  int npos;
  const int r = cli_parse(&cmd, argc, argv, &pos, &npos);
  if (r != 0)
    return r > 0 ? 0 : 2;
  serve_config c;
  const char *dot = strrchr(pos[0], '.');
  const int config_file = npos == 1 && dot && (!strcmp(dot, ".json") || !strcmp(dot, ".jsonc"));
  int bad = config_file ? serve_config_read(pos[0], &c) : serve_config_files(pos, npos, &c);
  if (!bad && listen)
    bad = serve_config_listen(listen, &c);
  if (!bad && token && !(c.token = strdup(token)))
    bad = 2;
  if (!bad && store && !(c.store = strdup(store)))
    bad = 2;
  if (no_store)
    c.no_store = 1;
  if (!bad && compositing && sv_compositing_parse(compositing, &c.compositing) != SV_OK) {
    cli_say("supervox serve: --compositing must be direct or binary-swap\n");
    bad = 2;
  }
  if (!bad && memory) {
    char *end;
    const double v = strtod(memory, &end);
    const double scale = !*end ? 1 : !strcmp(end, "K") ? 1024.0 : !strcmp(end, "M") ? 1048576.0
                                   : !strcmp(end, "G") ? 1073741824.0 : 0;
    if (end == memory || !(v >= 0) || scale == 0) {
      cli_say("supervox serve: --memory '%s' is not a size (500M, 2G)\n", memory);
      bad = 2;
    } else {
      c.memory = (int64_t)(v * scale);
    }
  }
  for (int i = 0; !bad && !config_file && i < c.ndatasets; ++i) {
    serve_dataset *d = &c.datasets[i];
    if ((field && !(d->field = strdup(field))) || (res && !(d->resolution = strdup(res))) ||
        (counts && !(d->supervoxels = strdup(counts))))
      bad = 2;
  }
  if (!bad && !serve_config_loopback(&c) && !c.token) {
    cli_say("supervox serve: listening on %s (not loopback) needs a token (--token or \"token\")\n", c.host);
    bad = 2;
  }
  if (bad) {
    serve_config_free(&c);
    return 2;
  }
  const cli_mpi *mpi = cli_mpi_get();
  serve_state s;
  if (serve_state_open(&c, mpi->size > 1 ? mpi->comm : MPI_COMM_NULL, mpi->rank, mpi->size, &s) != SV_OK) {
    serve_config_free(&c);
    return report_failure();
  }
  struct sigaction sa;
  memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, NULL);
  sigaction(SIGTERM, &sa, NULL);
  int status = 0;
  if (mpi->rank == 0) {
    serve_http *h = NULL;
    int port = 0;
    if (serve_http_start(&s, &h, &port) != SV_OK) {
      status = report_failure();
      stopping = 1; /* the other ranks are told to stop */
    } else {
      printf("supervox serve: listening on http://%s:%d/ (%d dataset%s, %d rank%s)\n", c.host, port, c.ndatasets,
             c.ndatasets == 1 ? "" : "s", mpi->size, mpi->size == 1 ? "" : "s");
      fflush(stdout);
    }
    if (h) {
      lead(&s, h, mpi);
    } else {
      int kind = SERVE_JOB_STOP;
      char *none = NULL;
      broadcast_job(mpi, &kind, &none);
    }
    serve_http_stop(&h);
    if (!status) {
      printf("supervox serve: stopped after %lld render(s), %lld failed\n", (long long)s.renders, (long long)s.failures);
      fflush(stdout);
    }
  } else {
    follow(&s, mpi);
  }
  serve_state_close(&s);
  serve_config_free(&c);
  return status;
}
