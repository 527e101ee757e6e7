/* Levelled logging to stderr or a callback; progress bars on terminals only. */
#include "supervox/log.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include <unistd.h>

static sv_log_level log_level = SV_LOG_WARN;
static int log_rank = 0;
static int log_all_ranks = 0;
static sv_log_callback log_cb = NULL;
static void *log_cb_user = NULL;
static int progress_enabled = 0;
static int progress_shown = 0; /* one bar at a time: an inner stage inside a shown bar stays quiet */

void sv_log_set_level(sv_log_level level) { log_level = level; }
sv_log_level sv_log_get_level(void) { return log_level; }

void sv_log_set_rank(int rank, int all_ranks_print)
{
  log_rank = rank;
  log_all_ranks = all_ranks_print;
}

void sv_log_set_callback(sv_log_callback cb, void *user)
{
  log_cb = cb;
  log_cb_user = user;
}

static const char *level_word(sv_log_level level)
{
  switch (level) {
  case SV_LOG_ERROR: return "error";
  case SV_LOG_WARN: return "warning";
  case SV_LOG_INFO: return "info";
  case SV_LOG_DEBUG: return "debug";
  default: return "";
  }
}

void sv_log_message(sv_log_level level, const char *fmt, ...)
{
  if (level > log_level || level == SV_LOG_QUIET)
    return;
  if (log_rank != 0 && !log_all_ranks && level > SV_LOG_ERROR)
    return;
  char text[2048];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(text, sizeof text, fmt, ap);
  va_end(ap);
  if (log_cb) {
    log_cb(level, text, log_cb_user);
    return;
  }
  if (log_all_ranks || log_rank != 0)
    fprintf(stderr, "supervox[%d]: %s: %s\n", log_rank, level_word(level), text);
  else
    fprintf(stderr, "supervox: %s: %s\n", level_word(level), text);
}

double sv_time_now(void)
{
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int by_value(const void *a, const void *b)
{
  const double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

double sv_median(double *v, int n)
{
  qsort(v, (size_t)n, sizeof *v, by_value);
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

void sv_progress_enable(int enabled) { progress_enabled = enabled; }

void sv_progress_begin(sv_progress *p, const char *label, int64_t total)
{
  p->label = label;
  p->total = total > 0 ? total : 1;
  p->done = 0;
  p->last_permille = -1;
  p->start_time = sv_time_now();
  p->active = progress_enabled && !progress_shown && log_rank == 0 && isatty(STDERR_FILENO);
  if (p->active)
    progress_shown = 1;
  sv_progress_update(p, 0);
}

static void progress_draw(const sv_progress *p, int permille)
{
  enum { width = 30 };
  char bar[width + 1];
  int filled = permille * width / 1000;
  for (int i = 0; i < width; ++i)
    bar[i] = i < filled ? '#' : '.';
  bar[width] = '\0';
  fprintf(stderr, "\r%-24.24s [%s] %5.1f%%  %6.1fs", p->label, bar, permille / 10.0,
          sv_time_now() - p->start_time);
  fflush(stderr);
}

void sv_progress_update(sv_progress *p, int64_t done)
{
  p->done = done;
  if (!p->active)
    return;
  int permille = (int)(1000.0 * (double)done / (double)p->total);
  if (permille > 1000)
    permille = 1000;
  if (permille == p->last_permille)
    return;
  p->last_permille = permille;
  progress_draw(p, permille);
}

void sv_progress_end(sv_progress *p)
{
  if (!p->active)
    return;
  progress_draw(p, 1000);
  fputc('\n', stderr);
  p->active = 0;
  progress_shown = 0;
}
