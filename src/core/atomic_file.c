#include "supervox/atomic_file.h"

#include "core/alloc.h"

#include <errno.h>
#include <fcntl.h>
#include <libgen.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

struct sv_atomic_file {
  char *path;
  char *tmp_path;
  int fd;
  int64_t pos;          /* file offset of buf[0] */
  int64_t end;          /* the largest offset written */
  size_t used;
  int prepared;         /* written, fsynced and closed: only the rename is left */
  sv_error_state failure; /* the first failed write */
  unsigned char *buf;
};

enum { BUF_SIZE = 1 << 20 };

static const char *kind_of(mode_t m)
{
  return S_ISLNK(m) ? "a symbolic link" : S_ISDIR(m) ? "a directory" : S_ISCHR(m) || S_ISBLK(m) ? "a device"
       : S_ISFIFO(m) ? "a FIFO" : S_ISSOCK(m) ? "a socket" : "not a regular file";
}

/* What is at path now: absent (0) or a regular file (1, with its mode); anything else refused. */
static sv_status target_state(const char *path, int *exists, mode_t *mode)
{
  struct stat sb;
  *exists = 0;
  if (lstat(path, &sb) != 0) {
    if (errno == ENOENT)
      return SV_OK;
    return sv_error(SV_ERR_IO, "%s: cannot check the output: %s", path, strerror(errno));
  }
  SV_CHECK(S_ISREG(sb.st_mode), SV_ERR_IO, "%s: is %s; supervox replaces only regular files", path,
           kind_of(sb.st_mode));
  *exists = 1;
  *mode = sb.st_mode & 0777;
  return SV_OK;
}

sv_status sv_check_replaceable(const char *path)
{
  int exists;
  mode_t mode;
  return target_state(path, &exists, &mode);
}

/* The process's umask without changing it (umask(2) sets it, which is not thread safe). */
static mode_t current_umask(void)
{
  mode_t mask = 022;
  FILE *f = fopen("/proc/self/status", "r");
  if (!f)
    return mask;
  char line[256];
  while (fgets(line, sizeof line, f))
    if (!strncmp(line, "Umask:", 6)) {
      mask = (mode_t)strtol(line + 6, NULL, 8) & 0777;
      break;
    }
  fclose(f);
  return mask;
}

/* The extension of the file name (".png"), kept at the end of the temporary's name so that
 * writers choosing a format by name choose the same one; "" when there is none. */
static const char *extension_of(const char *path)
{
  const char *slash = strrchr(path, '/'), *base = slash ? slash + 1 : path, *dot = strrchr(base, '.');
  return dot && dot != base && strlen(dot) <= 16 ? dot : "";
}

static void set_failure(sv_atomic_file *f, sv_status code)
{
  if (f->failure.code == SV_OK)
    sv_error_save(code, &f->failure);
}

void sv_atomic_fail(sv_atomic_file *f, sv_status code, const char *message)
{
  if (f->failure.code == SV_OK) {
    f->failure.code = code == SV_OK ? SV_ERR_IO : code;
    snprintf(f->failure.message, sizeof f->failure.message, "%s", message);
  }
}

sv_status sv_atomic_open(sv_atomic_file **out, const char *path)
{
  *out = NULL;
  int exists;
  mode_t mode = 0;
  SV_CHECK(path && *path, SV_ERR_ARG, "an empty output file name");
  SV_CALL(target_state(path, &exists, &mode));
  if (!exists)
    mode = 0666 & ~current_umask();
  sv_atomic_file *f;
  SV_CALL(SV_CALLOC(f, 1, "an output file"));
  f->fd = -1;
  const char *ext = extension_of(path);
  const size_t n = strlen(path) + 12 + strlen(ext);
  /* the temporary's name, TARGET.tmp-XXXXXX.EXT, cut to fit a file name of NAME_MAX bytes */
  const char *slash = strrchr(path, '/'), *base = slash ? slash + 1 : path;
  const size_t extra = 11 + strlen(ext), keep = strlen(base) + extra > NAME_MAX ? NAME_MAX - extra : strlen(base);
  sv_status st = SV_OK;
  SV_TRY(st, sv_strdup(&f->path, path), fail);
  SV_TRY(st, sv_alloc((void **)&f->buf, BUF_SIZE, 1, "an output buffer"), fail);
  SV_TRY(st, sv_alloc((void **)&f->tmp_path, n, 1, "a file name"), fail);
  snprintf(f->tmp_path, n, "%.*s.tmp-XXXXXX%s", (int)(base - path + keep), path, ext);
  f->fd = mkstemps(f->tmp_path, (int)strlen(ext)); /* O_CREAT | O_EXCL, mode 0600 */
  SV_TRY_CHECK(st, f->fd >= 0, fail, SV_ERR_IO, "%s: cannot create a temporary file beside it: %s", path,
               strerror(errno));
  if (fcntl(f->fd, F_SETFD, FD_CLOEXEC) != 0 || fchmod(f->fd, mode) != 0) {
    st = sv_error(SV_ERR_IO, "%s: cannot set up %s: %s", path, f->tmp_path, strerror(errno));
    goto fail;
  }
  *out = f;
  return SV_OK;
fail:
  if (f->fd >= 0) {
    close(f->fd);
    unlink(f->tmp_path);
  }
  free(f->path);
  free(f->tmp_path);
  free(f->buf);
  free(f);
  return st;
}

static sv_status write_at(sv_atomic_file *f, const void *data, size_t n, int64_t offset)
{
  const unsigned char *p = data;
  size_t done = 0;
  while (done < n) {
    const ssize_t w = pwrite(f->fd, p + done, n - done, (off_t)(offset + (int64_t)done));
    if (w < 0 && errno == EINTR)
      continue;
    if (w <= 0) {
      const sv_status st = sv_error(SV_ERR_IO, "%s: write failed: %s", f->path,
                                    w < 0 ? strerror(errno) : "no bytes written");
      set_failure(f, st);
      return st;
    }
    done += (size_t)w;
  }
  if (offset + (int64_t)n > f->end)
    f->end = offset + (int64_t)n;
  return SV_OK;
}

static sv_status flush_buffer(sv_atomic_file *f)
{
  if (f->failure.code != SV_OK)
    return sv_error_restore(&f->failure);
  const size_t n = f->used;
  f->used = 0;
  SV_CALL(write_at(f, f->buf, n, f->pos));
  f->pos += (int64_t)n;
  return SV_OK;
}

sv_status sv_atomic_write(sv_atomic_file *f, const void *data, size_t n)
{
  if (f->failure.code != SV_OK)
    return sv_error_restore(&f->failure);
  SV_CHECK(!f->prepared, SV_ERR_INTERNAL, "%s: written after it was prepared", f->path);
  const unsigned char *p = data;
  if (n >= BUF_SIZE) { /* large writes go straight to the file */
    SV_CALL(flush_buffer(f));
    SV_CALL(write_at(f, p, n, f->pos));
    f->pos += (int64_t)n;
    return SV_OK;
  }
  while (n > 0) {
    const size_t room = BUF_SIZE - f->used, k = n < room ? n : room;
    memcpy(f->buf + f->used, p, k);
    f->used += k;
    p += k;
    n -= k;
    if (f->used == BUF_SIZE)
      SV_CALL(flush_buffer(f));
  }
  return SV_OK;
}

sv_status sv_atomic_pwrite(sv_atomic_file *f, const void *data, size_t n, int64_t offset)
{
  SV_CHECK(offset >= 0 && !f->prepared, SV_ERR_INTERNAL, "%s: write at a negative offset or after preparing", f->path);
  if (offset == f->pos + (int64_t)f->used) /* appending: buffered */
    return sv_atomic_write(f, data, n);
  SV_CALL(flush_buffer(f));
  return write_at(f, data, n, offset);
}

sv_status sv_atomic_seek(sv_atomic_file *f, int64_t offset)
{
  SV_CHECK(offset >= 0 && !f->prepared, SV_ERR_INTERNAL, "%s: seek to a negative offset or after preparing", f->path);
  SV_CALL(flush_buffer(f));
  f->pos = offset;
  return SV_OK;
}

sv_status sv_atomic_printf(sv_atomic_file *f, const char *fmt, ...)
{
  char text[4096];
  va_list ap;
  va_start(ap, fmt);
  int n = vsnprintf(text, sizeof text, fmt, ap);
  va_end(ap);
  SV_CHECK(n >= 0 && (size_t)n < sizeof text, SV_ERR_INTERNAL, "%s: formatted line too long", f->path);
  return sv_atomic_write(f, text, (size_t)n);
}

int64_t sv_atomic_tell(const sv_atomic_file *f) { return f->pos + (int64_t)f->used; }

int64_t sv_atomic_size(const sv_atomic_file *f)
{
  const int64_t here = f->pos + (int64_t)f->used;
  return here > f->end ? here : f->end;
}

const char *sv_atomic_path(const sv_atomic_file *f) { return f->path; }
const char *sv_atomic_temp_path(const sv_atomic_file *f) { return f->tmp_path; }

/* fsync of the directory holding path, so the rename itself survives a crash. File systems
 * that cannot sync a directory say so with EINVAL; that is not a failure of the write. */
static sv_status sync_parent_dir(const char *path)
{
  char *copy;
  SV_CALL(sv_strdup(&copy, path));
  const int dfd = open(dirname(copy), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  free(copy);
  SV_CHECK(dfd >= 0, SV_ERR_IO, "%s: written, but its directory cannot be opened to sync it: %s", path,
           strerror(errno));
  const int r = fsync(dfd), e = errno;
  close(dfd);
  SV_CHECK(r == 0 || e == EINVAL || e == ENOTSUP, SV_ERR_IO, "%s: written, but syncing its directory failed: %s",
           path, strerror(e));
  return SV_OK;
}

sv_status sv_atomic_prepare(sv_atomic_file *f)
{
  if (f->prepared)
    return SV_OK;
  struct stat mine, there;
  SV_CALL(flush_buffer(f));
  SV_CHECK(fsync(f->fd) == 0, SV_ERR_IO, "%s: fsync failed: %s", f->path, strerror(errno));
  /* The temporary must still be the file this handle created (a writer that opened it by name
   * wrote into the same inode). */
  SV_CHECK(fstat(f->fd, &mine) == 0 && lstat(f->tmp_path, &there) == 0 && mine.st_dev == there.st_dev &&
               mine.st_ino == there.st_ino,
           SV_ERR_IO, "%s: the temporary file %s was replaced or removed while it was written", f->path, f->tmp_path);
  const int fd = f->fd;
  f->fd = -1;
  SV_CHECK(close(fd) == 0, SV_ERR_IO, "%s: close failed: %s", f->path, strerror(errno));
  free(f->buf);
  f->buf = NULL;
  f->prepared = 1;
  return SV_OK;
}

static void atomic_free(sv_atomic_file *f)
{
  free(f->path);
  free(f->tmp_path);
  free(f->buf);
  free(f);
}

sv_status sv_atomic_commit(sv_atomic_file **fp)
{
  sv_atomic_file *f = *fp;
  sv_status st = SV_OK;
  int exists;
  mode_t mode;
  SV_TRY(st, sv_atomic_prepare(f), fail);
  SV_TRY(st, target_state(f->path, &exists, &mode), fail); /* again: it may have changed meanwhile */
  SV_TRY_CHECK(st, rename(f->tmp_path, f->path) == 0, fail, SV_ERR_IO, "%s: rename failed: %s", f->path,
               strerror(errno));
  st = sync_parent_dir(f->path);
  atomic_free(f);
  *fp = NULL;
  return st;
fail:
  sv_atomic_abort(fp);
  return st;
}

void sv_atomic_abort(sv_atomic_file **fp)
{
  sv_atomic_file *f = fp ? *fp : NULL;
  if (!f)
    return;
  if (f->fd >= 0)
    close(f->fd);
  unlink(f->tmp_path);
  atomic_free(f);
  *fp = NULL;
}

struct sv_atomic_set {
  sv_atomic_file **files;
  int n, cap;
};

sv_status sv_atomic_set_create(sv_atomic_set **out)
{
  return SV_CALLOC(*out, 1, "a set of output files");
}

sv_status sv_atomic_set_add(sv_atomic_set *s, sv_atomic_file **fp)
{
  sv_status st = sv_atomic_prepare(*fp);
  if (st == SV_OK && s->n == s->cap) {
    const int cap = s->cap ? 2 * s->cap : 16;
    st = SV_REALLOC(s->files, (size_t)cap, "a set of output files");
    if (st == SV_OK)
      s->cap = cap;
  }
  if (st != SV_OK) {
    sv_atomic_abort(fp);
    return st;
  }
  s->files[s->n++] = *fp;
  *fp = NULL;
  return SV_OK;
}

sv_status sv_atomic_set_commit(sv_atomic_set **sp)
{
  sv_atomic_set *s = *sp;
  sv_status st = SV_OK;
  for (int i = 0; i < s->n; ++i) {
    const sv_status r = st == SV_OK ? sv_atomic_commit(&s->files[i]) : SV_OK;
    if (st == SV_OK)
      st = r;
  }
  sv_atomic_set_abort(sp); /* what a failed rename left */
  return st;
}

void sv_atomic_set_abort(sv_atomic_set **sp)
{
  sv_atomic_set *s = sp ? *sp : NULL;
  if (!s)
    return;
  for (int i = 0; i < s->n; ++i)
    sv_atomic_abort(&s->files[i]);
  free(s->files);
  free(s);
  *sp = NULL;
}

sv_status sv_atomic_finish(sv_atomic_file **f, sv_atomic_set *set)
{
  return set ? sv_atomic_set_add(set, f) : sv_atomic_commit(f);
}
