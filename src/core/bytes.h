/* A byte source: a file read with pread, or a buffer in memory (fuzzing, in-situ).
 * Readers see only this, so every read is bounds-checked in one place. */
#pragma once

#include "supervox/status.h"

#include <stddef.h>
#include <stdint.h>

typedef struct sv_bytes {
  char name[1024];            /* file name used in messages */
  int64_t size;               /* bytes */
  int fd;                     /* -1 for memory sources */
  const unsigned char *mem;   /* memory source, not owned */
} sv_bytes;

sv_status sv_bytes_open_file(sv_bytes *src, const char *path);
void sv_bytes_open_memory(sv_bytes *src, const void *data, size_t size, const char *name);
void sv_bytes_close(sv_bytes *src);

/* Reads exactly n bytes at offset; reading past the end is SV_ERR_FORMAT ("truncated"). */
sv_status sv_bytes_read(const sv_bytes *src, int64_t offset, void *buf, size_t n);
/* Reads up to n bytes at offset into buf; *got is what was read (0 at the end). */
sv_status sv_bytes_read_some(const sv_bytes *src, int64_t offset, void *buf, size_t n, size_t *got);
