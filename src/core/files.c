#include "supervox/files.h"

#include "core/alloc.h"

#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static const char *kind_of(mode_t m)
{
  return S_ISDIR(m) ? "a directory" : S_ISCHR(m) || S_ISBLK(m) ? "a device" : S_ISFIFO(m) ? "a FIFO"
       : S_ISSOCK(m) ? "a socket" : "a special file";
}

/* missing: set when the file does not exist (SV_ERR_IO still); pipes: FIFOs accepted */
static sv_status open_any(const char *path, int *fd, int64_t *size, int *missing, int pipes)
{
  *fd = -1;
  *size = 0;
  /* O_NONBLOCK: opening a FIFO with no writer would otherwise wait forever */
  const int f = open(path, O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
  if (f < 0) {
    *missing = errno == ENOENT;
    return sv_error(SV_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
  }
  struct stat sb;
  if (fstat(f, &sb) != 0) {
    const int e = errno;
    close(f);
    return sv_error(SV_ERR_IO, "%s: cannot stat: %s", path, strerror(e));
  }
  if (!S_ISREG(sb.st_mode) && !(pipes && S_ISFIFO(sb.st_mode))) {
    close(f);
    return sv_error(SV_ERR_IO, "%s: not a regular file (%s)", path, kind_of(sb.st_mode));
  }
  const int flags = fcntl(f, F_GETFL);
  if (flags < 0 || fcntl(f, F_SETFL, flags & ~O_NONBLOCK) != 0) {
    close(f);
    return sv_error(SV_ERR_IO, "%s: cannot set up for reading: %s", path, strerror(errno));
  }
  *fd = f;
  *size = (int64_t)sb.st_size;
  return SV_OK;
}

sv_status sv_open_input(const char *path, int *fd, int64_t *size)
{
  int missing = 0;
  return open_any(path, fd, size, &missing, 0);
}

/* fd as a stdio stream, or closed */
static sv_status stream_of(const char *path, int fd, FILE **out)
{
  *out = fdopen(fd, "rb");
  if (!*out) {
    close(fd);
    return sv_error(SV_ERR_NOMEM, "%s: cannot open a stream: %s", path, strerror(errno));
  }
  return SV_OK;
}

sv_status sv_fopen_input(const char *path, FILE **out)
{
  *out = NULL;
  int fd, missing = 0;
  int64_t size;
  SV_CALL(open_any(path, &fd, &size, &missing, 0));
  return stream_of(path, fd, out);
}

sv_status sv_fopen_stream(const char *path, FILE **out)
{
  *out = NULL;
  int fd, missing = 0;
  int64_t size;
  SV_CALL(open_any(path, &fd, &size, &missing, 1));
  return stream_of(path, fd, out);
}

sv_status sv_check_input(const char *path)
{
  struct stat sb;
  if (stat(path, &sb) != 0)
    return sv_error(SV_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
  SV_CHECK(S_ISREG(sb.st_mode), SV_ERR_IO, "%s: not a regular file (%s)", path, kind_of(sb.st_mode));
  return SV_OK;
}

sv_status sv_read_whole_file(const char *path, size_t max, char **buf, size_t *size)
{
  *buf = NULL;
  *size = 0;
  int fd, missing = 0;
  int64_t n;
  const sv_status ost = open_any(path, &fd, &n, &missing, 0);
  if (ost != SV_OK)
    return missing ? SV_ERR_NOT_FOUND : ost;
  sv_status st = SV_OK;
  char *p = NULL;
  SV_TRY_CHECK(st, (uint64_t)n <= max, done, SV_ERR_RANGE, "%s: %lld bytes, more than the %zu such a file may have", path,
               (long long)n, max);
  SV_TRY(st, sv_alloc((void **)&p, (size_t)n + 1, 1, "a file's contents"), done);
  size_t got = 0;
  while (got < (size_t)n) {
    const ssize_t r = read(fd, p + got, (size_t)n - got);
    if (r < 0 && errno == EINTR)
      continue;
    SV_TRY_CHECK(st, r > 0, done, r == 0 ? SV_ERR_FORMAT : SV_ERR_IO, "%s: %s", path,
                 r == 0 ? "shorter than its size (changed while read?)" : strerror(errno));
    got += (size_t)r;
  }
  p[got] = 0;
  *buf = p;
  *size = got;
  p = NULL;
done:
  free(p);
  close(fd);
  return st;
}

int sv_same_file(const char *a, const char *b)
{
  struct stat x, y;
  return stat(a, &x) == 0 && stat(b, &y) == 0 && x.st_dev == y.st_dev && x.st_ino == y.st_ino;
}
