/* supervox: status codes and error messages.
 *
 * Every library function that can fail returns an sv_status. On failure it also leaves a
 * message for the calling thread, read with sv_last_error(): it names the file, the place
 * and the reason ("mesh.vtu: DataArray 'connectivity': id 912 is out of range [0, 800)").
 * Library code never prints an error, never calls exit() or abort().
 */
#pragma once

#include <stdarg.h>

/* What libsupervox.so exports: the functions declared in include/supervox/, marked SV_API; the
 * library is compiled with -fvisibility=hidden, so nothing else is (its helpers, shared between
 * its files, stay inside). */
#if defined(__GNUC__) || defined(__clang__)
#define SV_API __attribute__((visibility("default")))
#else
#define SV_API
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* A closed list; new codes go at the end so numbers stay stable. */
typedef enum sv_status {
  SV_OK = 0,
  SV_ERR_ARG = 1,          /* a caller passed an invalid or absurd argument */
  SV_ERR_IO = 2,           /* the operating system refused a read, write, open, rename */
  SV_ERR_FORMAT = 3,       /* a file is malformed: bad XML, bad counts, bad offsets, truncated */
  SV_ERR_UNSUPPORTED = 4,  /* well formed but not something supervox handles */
  SV_ERR_NOMEM = 5,        /* an allocation failed */
  SV_ERR_RANGE = 6,        /* a value outside what is allowed (ids, sizes, NaN where not allowed) */
  SV_ERR_NOT_FOUND = 7,    /* a named field, piece, grid or entry does not exist */
  SV_ERR_CORRUPT = 8,      /* stored data fails its checksum or its own consistency checks */
  SV_ERR_EXTERNAL = 9,     /* a dependency (OpenVDB, OpenImageIO, zlib, ...) reported an error */
  SV_ERR_MPI = 10,         /* MPI failed, or another rank failed during a collective */
  SV_ERR_INTERNAL = 11     /* a broken invariant inside supervox: a bug, please report it */
} sv_status;

/* Short name of a code ("format error"); never NULL. */
SV_API const char *sv_status_name(sv_status code);

/* The message of the last failure on this thread ("" if none). Valid until the next failure. */
SV_API const char *sv_last_error(void);

/* Records a message for this thread and returns code (for `return sv_error(...)`). */
SV_API sv_status sv_error(sv_status code, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
SV_API sv_status sv_verror(sv_status code, const char *fmt, va_list ap);

/* Prefixes the current message with "context: " (e.g. a file name) and returns code. */
SV_API sv_status sv_error_prefix(sv_status code, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* Clears this thread's message. */
SV_API void sv_error_clear(void);

/* Moving a failure out of an OpenMP worker: the worker saves it, the master restores it. */
typedef struct sv_error_state {
  sv_status code;
  char message[1024];
} sv_error_state;
SV_API void sv_error_save(sv_status code, sv_error_state *state);
SV_API sv_status sv_error_restore(const sv_error_state *state);

/* Propagate a failure to the caller. */
#define SV_CALL(expr)                         \
  do {                                        \
    sv_status sv_call_status_ = (expr);       \
    if (sv_call_status_ != SV_OK)             \
      return sv_call_status_;                 \
  } while (0)

/* Check a condition that is always on (not an assert): on failure record and return. */
#define SV_CHECK(cond, code, ...)             \
  do {                                        \
    if (!(cond))                              \
      return sv_error((code), __VA_ARGS__);   \
  } while (0)

/* For functions that must clean up: store the status in `st` and jump to `label`. */
#define SV_TRY(st, expr, label)               \
  do {                                        \
    (st) = (expr);                            \
    if ((st) != SV_OK)                        \
      goto label;                             \
  } while (0)

#define SV_TRY_CHECK(st, cond, label, code, ...)  \
  do {                                            \
    if (!(cond)) {                                \
      (st) = sv_error((code), __VA_ARGS__);       \
      goto label;                                 \
    }                                             \
  } while (0)

#ifdef __cplusplus
}
#endif
