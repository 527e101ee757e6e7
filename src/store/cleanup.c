/* What interrupted writers and removals leave in a store, and how it goes away.
 *
 * A writer makes its entry in tmp/NAME and holds an exclusive flock on that directory while it
 * writes; NAME says which process on which machine (store_unique_name). Whoever writes next
 * removes the tmp/ directories whose lock is free and whose writer has ended (or that are older
 * than a minute: the lock is taken right after mkdir, and a process on another machine cannot
 * be asked), so a killed writer's hundreds of megabytes do not wait for an hourly sweep. */
#define _GNU_SOURCE /* renameat2 */
#include "store/store_impl.h"

#include "core/alloc.h"
#include "supervox/log.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

enum { TMP_GRACE_SECONDS = 60, INPUT_TMP_SECONDS = 3600 };

void store_host_name(char *buf, size_t cap)
{
  if (gethostname(buf, cap) != 0 || !buf[0])
    snprintf(buf, cap, "localhost");
  buf[cap - 1] = '\0';
  for (char *p = buf; *p; ++p)
    if (*p == '.' || *p == '@' || *p == '/')
      *p = '_';
}

int store_tmp_hold(const char *dir)
{
  /* blocking: a sweeper holds any directory's lock for a moment only, to see whether it is free */
  const int fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0 || flock(fd, LOCK_EX) != 0) {
    sv_error(SV_ERR_IO, "%s: cannot lock: %s", dir, strerror(errno));
    if (fd >= 0)
      close(fd);
    return -1;
  }
  return fd;
}

/* 1 when NAME (STEM.PID.N.NSEC@HOST) was made by a process of this machine that has ended. */
static int writer_ended(const char *name)
{
  const char *at = strrchr(name, '@');
  if (!at)
    return 0;
  char host[64];
  store_host_name(host, sizeof host);
  if (strcmp(at + 1, host))
    return 0;
  /* PID is the third field from the right of the part before '@' */
  const char *p = at;
  for (int dots = 0; p > name && dots < 3;)
    if (*--p == '.')
      ++dots;
  char *end;
  const long pid = strtol(p + 1, &end, 10);
  return *p == '.' && *end == '.' && pid > 0 && kill((pid_t)pid, 0) != 0 && errno == ESRCH;
}

/* Removes what in sub/ the test says is left over (with its name, its lstat, the time); only
 * names holding `only` (NULL: all) are looked at, so a folder of many records costs no stat each. */
typedef int (*left_over_fn)(const char *path, const char *name, const struct stat *sb, time_t now, const void *ctx);
static void sweep(sv_store *s, const char *sub, const char *only, left_over_fn left_over, const void *ctx)
{
  char dir[PATH_MAX];
  if (sv_format(dir, sizeof dir, "%s/%s", s->dir, sub) != SV_OK)
    return;
  DIR *d = opendir(dir);
  if (!d)
    return;
  const time_t now = time(NULL);
  struct dirent *e;
  while ((e = readdir(d)) != NULL) {
    char path[PATH_MAX];
    struct stat sb;
    if (e->d_name[0] != '.' && (!only || strstr(e->d_name, only)) && sv_format(path, sizeof path, "%s/%s", dir, e->d_name) == SV_OK &&
        lstat(path, &sb) == 0 && left_over(path, e->d_name, &sb, now, ctx))
      store_remove_tree(path);
  }
  closedir(d);
}

/* tmp/: its lock free (tried, then let go: the directory goes right after) and its writer gone */
static int writer_gone(const char *path, const char *name, const struct stat *sb, time_t now, const void *ctx)
{
  (void)ctx;
  const int fd = open(path, O_RDONLY | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK);
  const int gone = fd >= 0 && flock(fd, LOCK_EX | LOCK_NB) == 0 &&
                   (writer_ended(name) || difftime(now, sb->st_mtime) > TMP_GRACE_SECONDS);
  if (fd >= 0)
    close(fd);
  return gone;
}

/* what is older than *(double *)ctx seconds */
static int older_than(const char *path, const char *name, const struct stat *sb, time_t now, const void *ctx)
{
  (void)path;
  (void)name;
  return difftime(now, sb->st_mtime) >= *(const double *)ctx;
}

void store_remove_leftovers(sv_store *s)
{
  static const double at_once = 0, an_hour = INPUT_TMP_SECONDS;
  sweep(s, "tmp", NULL, writer_gone, NULL);
  sweep(s, "trash", NULL, older_than, &at_once);
  sweep(s, "inputs", ".tmp-", older_than, &an_hour); /* temporaries of input records whose writer died */
  sweep(s, "indexes", ".tmp-", older_than, &an_hour); /* and of surface indexes */
  sv_error_clear();
}

/* Removes entries/NAME unless it is a whole entry of key (key NULL: a name that is no key, always
 * removed). Moved into trash/ first and judged there, so an entry a writer published in the
 * meantime is put back, never lost. *gone: 1 when it left entries/; *bytes (may be NULL) its size. */
static sv_status store_remove_broken(sv_store *s, const char *name, const sv_key *key, int *gone, int64_t *bytes)
{
  char from[PATH_MAX], to[PATH_MAX], moved[160];
  *gone = 0;
  if (bytes)
    *bytes = 0;
  store_unique_name("broken", moved, sizeof moved);
  SV_CALL(sv_format(from, sizeof from, "%s/entries/%s", s->dir, name));
  SV_CALL(sv_format(to, sizeof to, "%s/trash/%s", s->dir, moved));
  if (rename(from, to) != 0)
    return errno == ENOENT ? SV_OK : sv_error(SV_ERR_IO, "%s: cannot move to %s: %s", from, to, strerror(errno));
  if (key && store_entry_whole_at(to, key)) {
    /* a writer published it whole after it was judged broken: back it goes, unless yet another
     * whole copy has taken the name since (RENAME_NOREPLACE) */
    if (renameat2(AT_FDCWD, to, AT_FDCWD, from, RENAME_NOREPLACE) == 0)
      return SV_OK;
  }
  struct stat sb;
  if (bytes && lstat(to, &sb) == 0)
    *bytes = S_ISDIR(sb.st_mode) ? store_dir_bytes(to) : (int64_t)sb.st_size;
  *gone = 1; /* out of entries/ already; what remains in trash/ goes with the next sweep */
  return store_remove_tree(to);
}

sv_status sv_store_discard_broken(sv_store *s, const sv_key *key)
{
  char hex[33];
  int gone;
  sv_key_hex(key, hex);
  return store_remove_broken(s, hex, key, &gone, NULL);
}

sv_status store_remove_debris(sv_store *s, int *removed, int64_t *freed)
{
  char dir[PATH_MAX];
  SV_CALL(sv_format(dir, sizeof dir, "%s/entries", s->dir));
  DIR *d = opendir(dir);
  SV_CHECK(d, SV_ERR_IO, "%s: cannot open: %s", dir, strerror(errno));
  sv_status st = SV_OK;
  struct dirent *e;
  while ((e = readdir(d)) != NULL && st == SV_OK) {
    char path[PATH_MAX], index[PATH_MAX];
    struct stat sb, ib;
    sv_key key;
    if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..") ||
        sv_format(path, sizeof path, "%s/%s", dir, e->d_name) != SV_OK ||
        sv_format(index, sizeof index, "%s/index", path) != SV_OK || lstat(path, &sb) != 0)
      continue;
    const int is_key = strlen(e->d_name) == 32 && sv_key_parse(e->d_name, &key) == SV_OK;
    sv_error_clear();
    if (is_key && S_ISDIR(sb.st_mode) && stat(index, &ib) == 0)
      continue; /* an entry (damaged or not: verify's business) */
    int64_t bytes = 0;
    int gone = 0;
    st = store_remove_broken(s, e->d_name, is_key ? &key : NULL, &gone, &bytes);
    if (gone) {
      SV_WARN("store %s: removed entries/%s: %s", s->dir, e->d_name,
              !is_key ? "not an entry's name" : S_ISDIR(sb.st_mode) ? "an entry without its index" : "not a directory");
      ++*removed;
      *freed += bytes;
    }
  }
  closedir(d);
  return st;
}
