/* supervox: levelled logging and progress reporting.
 *
 * Messages go to stderr (or to a callback). By default only rank 0 of a parallel job prints;
 * a level is checked before anything is formatted, so debug calls on hot paths cost a branch.
 * Progress bars are drawn only when stderr is a terminal and progress is enabled.
 */
#pragma once

#include "supervox/status.h"

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum sv_log_level {
  SV_LOG_QUIET = 0,
  SV_LOG_ERROR = 1,
  SV_LOG_WARN = 2,
  SV_LOG_INFO = 3,
  SV_LOG_DEBUG = 4
} sv_log_level;

/* Messages above this level are dropped (default SV_LOG_WARN). Not thread safe: set at start. */
SV_API void sv_log_set_level(sv_log_level level);
SV_API sv_log_level sv_log_get_level(void);

/* Which rank this process is and whether every rank prints (default: rank 0 only). */
SV_API void sv_log_set_rank(int rank, int all_ranks_print);

/* Send messages to a function instead of stderr (NULL restores stderr). */
typedef void (*sv_log_callback)(sv_log_level level, const char *message, void *user);
SV_API void sv_log_set_callback(sv_log_callback cb, void *user);

SV_API void sv_log_message(sv_log_level level, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

#define SV_LOG(level, ...)                        \
  do {                                            \
    if ((level) <= sv_log_get_level())            \
      sv_log_message((level), __VA_ARGS__);       \
  } while (0)
#define SV_WARN(...) SV_LOG(SV_LOG_WARN, __VA_ARGS__)
#define SV_INFO(...) SV_LOG(SV_LOG_INFO, __VA_ARGS__)
#define SV_DEBUG(...) SV_LOG(SV_LOG_DEBUG, __VA_ARGS__)

/* Progress: one bar at a time, updated from the thread that began it. */
SV_API void sv_progress_enable(int enabled); /* default off; the CLI enables it on a terminal */
typedef struct sv_progress {
  const char *label;
  int64_t total;
  int64_t done;
  int last_permille;
  double start_time;
  int active;
} sv_progress;
SV_API void sv_progress_begin(sv_progress *p, const char *label, int64_t total);
SV_API void sv_progress_update(sv_progress *p, int64_t done);
SV_API void sv_progress_end(sv_progress *p);

/* Wall-clock seconds from an arbitrary origin (monotonic). */
SV_API double sv_time_now(void);
/* The median of v[0..n) (n >= 1), which is sorted in place: for timings, medians of repeats. */
SV_API double sv_median(double *v, int n);

#ifdef __cplusplus
}
#endif
