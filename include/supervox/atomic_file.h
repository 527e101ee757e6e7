/* The one way supervox writes a file (images, .vdb, raw volumes, meshes, store entries).
 *
 * sv_atomic_open refuses a target that exists and is not a regular file (a symbolic link, a
 * directory, a device, a FIFO, a socket), then creates a temporary file beside it,
 * "TARGET.tmp-XXXXXX.EXT", exclusively (O_CREAT | O_EXCL: a planted symbolic link is never
 * followed, and two threads or processes writing one target never share a temporary). Writes
 * are buffered and checked; the first failure (a short write, a full disk) is kept, so a
 * commit after it fails even when the caller, or a library writing through this file, ignored
 * it. sv_atomic_commit flushes, fsyncs the file, closes it, checks the target again, renames
 * the temporary over it and fsyncs the directory, every step checked: a failure at any point
 * leaves the earlier file, if any, as it was, and removes the temporary.
 *
 * Writers that need a file name of their own (a library that opens files itself) write to
 * sv_atomic_temp_path() and must check what they wrote (read it back) before committing. */
#pragma once

#include "supervox/status.h"

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct sv_atomic_file sv_atomic_file;

/* The temporary file beside path; its mode is that of the file it will replace, else 0666
 * less the umask. Not collective; thread safe (each handle is for one thread). */
SV_API sv_status sv_atomic_open(sv_atomic_file **out, const char *path);
/* Appends n bytes at the current position. */
SV_API sv_status sv_atomic_write(sv_atomic_file *f, const void *data, size_t n);
SV_API sv_status sv_atomic_printf(sv_atomic_file *f, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* Writes n bytes at offset without moving the current position (for writers that go back to
 * fill in offsets). */
SV_API sv_status sv_atomic_pwrite(sv_atomic_file *f, const void *data, size_t n, int64_t offset);
/* Moves the current position (>= 0; beyond the end leaves a hole of zeros). */
SV_API sv_status sv_atomic_seek(sv_atomic_file *f, int64_t offset);
SV_API int64_t sv_atomic_tell(const sv_atomic_file *f);
/* Bytes written so far (the largest offset reached). */
SV_API int64_t sv_atomic_size(const sv_atomic_file *f);
/* The target and the temporary file's names. */
SV_API const char *sv_atomic_path(const sv_atomic_file *f);
SV_API const char *sv_atomic_temp_path(const sv_atomic_file *f);
/* Makes a failure found outside (a library's own error) the file's, so commit refuses. */
SV_API void sv_atomic_fail(sv_atomic_file *f, sv_status code, const char *message);
/* Flushes, fsyncs, closes: everything but the rename (no more writes). */
SV_API sv_status sv_atomic_prepare(sv_atomic_file *f);
/* Prepares (if not yet) and renames into place; frees *f in every case. */
SV_API sv_status sv_atomic_commit(sv_atomic_file **f);
/* Removes the temporary file; frees *f. Accepts NULL. */
SV_API void sv_atomic_abort(sv_atomic_file **f);

/* Several files that appear together (a .pvtu and its pieces, a .pvd and its steps): each is
 * prepared when added, and only once all are does the commit rename them, in the order added
 * (the collection file last). A failure before that - a full disk while writing any of them -
 * leaves every earlier file as it was. */
typedef struct sv_atomic_set sv_atomic_set;
SV_API sv_status sv_atomic_set_create(sv_atomic_set **out);
/* Prepares *f and takes it, in every case (*f becomes NULL; on failure the set holds nothing new). */
SV_API sv_status sv_atomic_set_add(sv_atomic_set *s, sv_atomic_file **f);
/* Renames every file into place, in order; frees the set in every case. */
SV_API sv_status sv_atomic_set_commit(sv_atomic_set **s);
/* Removes every temporary; accepts NULL. */
SV_API void sv_atomic_set_abort(sv_atomic_set **s);
/* For writers that may be part of a set: into set when it is not NULL, else committed. */
SV_API sv_status sv_atomic_finish(sv_atomic_file **f, sv_atomic_set *set);

/* SV_OK when path does not exist or is a regular file (not followed if a symbolic link): what
 * sv_atomic_open may replace; else SV_ERR_IO naming what it is. For checking outputs before
 * long work. */
SV_API sv_status sv_check_replaceable(const char *path);

#ifdef __cplusplus
}
#endif
