/* Opening inputs safely: only regular files are read (a FIFO, a device or a directory given
 * as an input is refused at once instead of blocking or reading forever), and whether two
 * names are one file, so that no output replaces an input. */
#pragma once

#include "supervox/status.h"

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Opens path for reading when it is a regular file (symbolic links followed): *fd (close it)
 * and its size; SV_ERR_IO when it does not exist, cannot be opened or is something else (named
 * in the message). Never blocks on a FIFO. */
SV_API sv_status sv_open_input(const char *path, int *fd, int64_t *size);
/* The same as a stdio stream ("rb"). */
SV_API sv_status sv_fopen_input(const char *path, FILE **out);
/* A stream read from start to end once (points to probe): a regular file, or a pipe or FIFO
 * (`--points <(...)`). The open never waits for a writer; a FIFO nobody writes reads as empty. */
SV_API sv_status sv_fopen_stream(const char *path, FILE **out);
/* Checks, without opening it, that path is a regular file: for libraries that open files by
 * name themselves (OpenVDB, OpenImageIO). */
SV_API sv_status sv_check_input(const char *path);
/* A whole file of at most max bytes (else SV_ERR_RANGE) into a malloc'ed, NUL-terminated
 * buffer (the NUL not counted in *size). SV_ERR_NOT_FOUND when it does not exist. */
SV_API sv_status sv_read_whole_file(const char *path, size_t max, char **buf, size_t *size);
/* 1 when a and b name the same existing file (device and inode, symbolic links followed). */
SV_API int sv_same_file(const char *a, const char *b);

#ifdef __cplusplus
}
#endif
