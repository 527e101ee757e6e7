/* sv_core's file handling: the one atomic-write path (temporary created exclusively, every
 * write checked, a short write failing the commit and keeping the earlier file, only regular
 * files replaced, two threads on one target), and inputs opened without blocking on a FIFO. */
#include "supervox/atomic_file.h"
#include "supervox/files.h"

#include "test_util.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <omp.h>
#include <signal.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

static int write_text(const char *path, const char *text)
{
  sv_atomic_file *f = NULL;
  if (sv_atomic_open(&f, path) != SV_OK)
    return 0;
  if (sv_atomic_write(f, text, strlen(text)) != SV_OK) {
    sv_atomic_abort(&f);
    return 0;
  }
  return sv_atomic_commit(&f) == SV_OK;
}

static int has_text(const char *path, const char *text)
{
  char *buf = NULL;
  size_t n = 0;
  if (sv_read_whole_file(path, 1 << 20, &buf, &n) != SV_OK)
    return 0;
  const int same = n == strlen(text) && !memcmp(buf, text, n);
  free(buf);
  return same;
}

/* Files in dir other than the ones named (NULL-terminated). */
static int strays(const char *dir, const char *const *keep)
{
  DIR *d = opendir(dir);
  if (!d)
    return -1;
  int n = 0;
  struct dirent *e;
  while ((e = readdir(d)) != NULL) {
    if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, ".."))
      continue;
    int kept = 0;
    for (const char *const *k = keep; *k; ++k)
      kept |= !strcmp(*k, e->d_name);
    n += !kept;
  }
  closedir(d);
  return n;
}

static void test_replace_and_abort(void)
{
  CHECK(write_text("files_test/a.txt", "first"), "write: %s", sv_last_error());
  CHECK(write_text("files_test/a.txt", "second"), "rewrite: %s", sv_last_error());
  CHECK(has_text("files_test/a.txt", "second"), "not replaced");
  sv_atomic_file *f = NULL;
  REQUIRE_OK(sv_atomic_open(&f, "files_test/a.txt"));
  REQUIRE_OK(sv_atomic_write(f, "third", 5));
  const char *tmp = sv_atomic_temp_path(f);
  struct stat sb;
  CHECK(lstat(tmp, &sb) == 0 && S_ISREG(sb.st_mode) && strstr(tmp, "a.txt.tmp-") && strstr(tmp, ".txt"),
        "temporary %s", tmp);
  sv_atomic_abort(&f);
  CHECK(has_text("files_test/a.txt", "second"), "an aborted write changed the file");
  const char *keep[] = {"a.txt", NULL};
  CHECK(strays("files_test", keep) == 0, "an aborted write left files");
}

/* Offsets written after the data (as OpenVDB fills in grid positions) and a hole past the end. */
static void test_seek(void)
{
  sv_atomic_file *f = NULL;
  REQUIRE_OK(sv_atomic_open(&f, "files_test/seek.bin"));
  REQUIRE_OK(sv_atomic_write(f, "....tail", 8));
  CHECK(sv_atomic_tell(f) == 8, "tell %lld", (long long)sv_atomic_tell(f));
  REQUIRE_OK(sv_atomic_pwrite(f, "head", 4, 0));
  CHECK(sv_atomic_tell(f) == 8, "pwrite moved the position");
  REQUIRE_OK(sv_atomic_seek(f, 10));
  REQUIRE_OK(sv_atomic_write(f, "!", 1));
  CHECK(sv_atomic_size(f) == 11, "size %lld", (long long)sv_atomic_size(f));
  REQUIRE_OK(sv_atomic_commit(&f));
  char *buf = NULL;
  size_t n = 0;
  REQUIRE_OK(sv_read_whole_file("files_test/seek.bin", 64, &buf, &n));
  CHECK(n == 11 && !memcmp(buf, "headtail\0\0!", 11), "content of %zu bytes", n);
  free(buf);
}

/* Replacing only regular files: a link planted at the target is not followed, a device or a
 * FIFO is not replaced, and what they point to stays as it was. */
static void test_refusals(void)
{
  CHECK(write_text("files_test/victim.txt", "precious"), "victim: %s", sv_last_error());
  CHECK(symlink("victim.txt", "files_test/link.png") == 0, "symlink: %s", strerror(errno));
  CHECK(!write_text("files_test/link.png", "overwritten") && strstr(sv_last_error(), "symbolic link"),
        "a link target accepted: %s", sv_last_error());
  CHECK(has_text("files_test/victim.txt", "precious"), "the link's target was written");
  CHECK(mkfifo("files_test/fifo", 0644) == 0, "mkfifo: %s", strerror(errno));
  CHECK(!write_text("files_test/fifo", "x") && strstr(sv_last_error(), "FIFO"), "a FIFO replaced: %s",
        sv_last_error());
  struct stat sb;
  CHECK(lstat("files_test/fifo", &sb) == 0 && S_ISFIFO(sb.st_mode), "the FIFO is gone");
  CHECK(!write_text("/dev/null", "x") && strstr(sv_last_error(), "device"), "a device replaced: %s", sv_last_error());
  CHECK(lstat("/dev/null", &sb) == 0 && S_ISCHR(sb.st_mode), "/dev/null is not a device any more");
  CHECK(mkdir("files_test/dir.png", 0755) == 0, "mkdir");
  CHECK(!write_text("files_test/dir.png", "x") && strstr(sv_last_error(), "directory"), "a directory replaced: %s",
        sv_last_error());
  CHECK(sv_check_replaceable("files_test/victim.txt") == SV_OK && sv_check_replaceable("files_test/none") == SV_OK &&
            sv_check_replaceable("files_test/link.png") != SV_OK,
        "sv_check_replaceable");
  CHECK(!write_text("files_test/no_such_dir/x.txt", "x") && strstr(sv_last_error(), "no_such_dir"),
        "a missing folder: %s", sv_last_error());
  /* a name as long as a file name may be: its temporary's name is cut to fit */
  char longname[300];
  snprintf(longname, sizeof longname, "files_test/%0250d.png", 7);
  CHECK(write_text(longname, "long") && has_text(longname, "long"), "a 254-byte name: %s", sv_last_error());
  CHECK(unlink(longname) == 0, "unlink");
}

/* A write that runs out of room (a file size limit, as a full disk would) fails the commit, even
 * when the caller ignored the failed write, and leaves the earlier file whole. */
static void test_short_write(void)
{
  CHECK(write_text("files_test/big.bin", "earlier"), "earlier: %s", sv_last_error());
  struct rlimit old, small;
  getrlimit(RLIMIT_FSIZE, &old);
  small = old;
  small.rlim_cur = 100000;
  signal(SIGXFSZ, SIG_IGN); /* EFBIG from write instead of the signal */
  CHECK(setrlimit(RLIMIT_FSIZE, &small) == 0, "setrlimit: %s", strerror(errno));
  sv_atomic_file *f = NULL;
  REQUIRE_OK(sv_atomic_open(&f, "files_test/big.bin"));
  static char block[3 << 20];
  memset(block, 7, sizeof block);
  const sv_status w = sv_atomic_write(f, block, sizeof block); /* the caller ignores this */
  const sv_status c = sv_atomic_commit(&f);
  setrlimit(RLIMIT_FSIZE, &old);
  CHECK(w != SV_OK, "a write past the limit succeeded");
  CHECK(c == SV_ERR_IO && strstr(sv_last_error(), "write failed"), "commit after a failed write: %s",
        sv_last_error());
  CHECK(has_text("files_test/big.bin", "earlier"), "the earlier file was damaged");
  const char *keep[] = {"a.txt", "seek.bin", "victim.txt", "link.png", "fifo", "dir.png", "big.bin", NULL};
  CHECK(strays("files_test", keep) == 0, "a failed commit left its temporary");
}

/* Many writers of one target at once: each commit is whole, none sees another's temporary. */
static void test_threads(void)
{
  int failures = 0;
#pragma omp parallel for num_threads(4) reduction(+ : failures)
  for (int i = 0; i < 64; ++i) {
    char text[64];
    snprintf(text, sizeof text, "writer %d of one target", i);
    failures += !write_text("files_test/shared.txt", text);
  }
  CHECK(failures == 0, "%d writers failed", failures);
  char *buf = NULL;
  size_t n = 0;
  REQUIRE_OK(sv_read_whole_file("files_test/shared.txt", 1024, &buf, &n));
  int k = -1;
  CHECK(sscanf(buf, "writer %d of one target", &k) == 1 && k >= 0 && k < 64 && strstr(buf, "target") &&
            n == strlen(buf),
        "torn file: '%s'", buf);
  free(buf);
  const char *keep[] = {"a.txt", "seek.bin", "victim.txt", "link.png", "fifo", "dir.png", "big.bin", "shared.txt",
                        NULL};
  CHECK(strays("files_test", keep) == 0, "writers left temporaries");
}

/* Inputs: a FIFO with no writer is refused at once (the test would hang otherwise), as is a
 * directory; sv_same_file sees through links. */
static void test_inputs(void)
{
  int fd = -1;
  int64_t size = 0;
  CHECK(sv_open_input("files_test/fifo", &fd, &size) == SV_ERR_IO && strstr(sv_last_error(), "FIFO"),
        "a FIFO opened: %s", sv_last_error());
  CHECK(sv_open_input("files_test/dir.png", &fd, &size) == SV_ERR_IO && strstr(sv_last_error(), "directory"),
        "a directory opened: %s", sv_last_error());
  CHECK(sv_check_input("files_test/fifo") == SV_ERR_IO, "sv_check_input took a FIFO");
  FILE *f = NULL;
  CHECK(sv_fopen_input("files_test/fifo", &f) != SV_OK && !f, "sv_fopen_input took a FIFO");
  char *buf = NULL;
  size_t n = 0;
  CHECK(sv_read_whole_file("files_test/missing", 10, &buf, &n) == SV_ERR_NOT_FOUND, "missing file");
  CHECK(sv_read_whole_file("files_test/victim.txt", 3, &buf, &n) == SV_ERR_RANGE, "size limit");
  REQUIRE_OK(sv_open_input("files_test/victim.txt", &fd, &size));
  CHECK(size == 8, "size %lld", (long long)size);
  close(fd);
  CHECK(link("files_test/victim.txt", "files_test/hard.txt") == 0, "link");
  CHECK(sv_same_file("files_test/victim.txt", "files_test/link.png") &&
            sv_same_file("files_test/hard.txt", "files_test/victim.txt") &&
            !sv_same_file("files_test/a.txt", "files_test/victim.txt") &&
            !sv_same_file("files_test/missing", "files_test/missing"),
        "sv_same_file");
}

int main(void)
{
  if (system("rm -rf files_test && mkdir files_test") != 0)
    return 1;
  test_replace_and_abort();
  test_seek();
  test_refusals();
  test_short_write();
  test_threads();
  test_inputs();
  TEST_END();
}
