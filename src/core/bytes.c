#include "core/bytes.h"

#include "supervox/files.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

sv_status sv_bytes_open_file(sv_bytes *src, const char *path)
{
  memset(src, 0, sizeof *src);
  src->fd = -1;
  snprintf(src->name, sizeof src->name, "%s", path);
  int fd;
  int64_t size;
  SV_CALL(sv_open_input(path, &fd, &size));
  src->fd = fd;
  src->size = size;
  return SV_OK;
}

void sv_bytes_open_memory(sv_bytes *src, const void *data, size_t size, const char *name)
{
  memset(src, 0, sizeof *src);
  src->fd = -1;
  src->mem = data;
  src->size = (int64_t)size;
  snprintf(src->name, sizeof src->name, "%s", name ? name : "(memory)");
}

void sv_bytes_close(sv_bytes *src)
{
  if (src->fd >= 0)
    close(src->fd);
  src->fd = -1;
  src->mem = NULL;
}

sv_status sv_bytes_read_some(const sv_bytes *src, int64_t offset, void *buf, size_t n, size_t *got)
{
  *got = 0;
  if (offset < 0 || offset >= src->size || n == 0)
    return SV_OK;
  int64_t avail = src->size - offset;
  if ((uint64_t)avail < n)
    n = (size_t)avail;
  if (src->mem) {
    memcpy(buf, src->mem + offset, n);
    *got = n;
    return SV_OK;
  }
  size_t done = 0;
  while (done < n) {
    ssize_t r = pread(src->fd, (char *)buf + done, n - done, (off_t)(offset + (int64_t)done));
    if (r < 0 && errno == EINTR)
      continue;
    SV_CHECK(r >= 0, SV_ERR_IO, "%s: read failed at byte %lld: %s", src->name,
             (long long)(offset + (int64_t)done), strerror(errno));
    if (r == 0)
      break; /* file shrank under us */
    done += (size_t)r;
  }
  *got = done;
  return SV_OK;
}

sv_status sv_bytes_read(const sv_bytes *src, int64_t offset, void *buf, size_t n)
{
  size_t got;
  SV_CHECK(offset >= 0, SV_ERR_FORMAT, "%s: negative offset %lld", src->name, (long long)offset);
  SV_CALL(sv_bytes_read_some(src, offset, buf, n, &got));
  SV_CHECK(got == n, SV_ERR_FORMAT,
           "%s: truncated: needed %zu bytes at byte %lld but the file has %lld bytes", src->name, n,
           (long long)offset, (long long)src->size);
  return SV_OK;
}
