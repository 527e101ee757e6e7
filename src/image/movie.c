/* Movies through the ffmpeg program (supervox/movie.h): raw RGB frames into its standard input,
 * its file written into an atomic file's temporary, renamed when it exits well. The frames go
 * through a socket, not a pipe, so that a dead ffmpeg is an error of send (MSG_NOSIGNAL), never
 * a SIGPIPE in the caller's process. */
#define _GNU_SOURCE
#include "supervox/movie.h"

#include "image_impl.h"
#include "supervox/atomic_file.h"

#include <errno.h>
#include <fcntl.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

extern char **environ;

struct sv_movie {
  sv_atomic_file *file;  /* its temporary is ffmpeg's output */
  pid_t pid;
  int sock;              /* ffmpeg's standard input */
  FILE *log;             /* ffmpeg's standard error */
  int width, height;
  int64_t frames;
  uint8_t *row;          /* a frame in 8 bits, padded to even sides */
};

/* The encoder and container of path's extension; NULL when it is no movie. */
static const char *encoder_of(const char *path, const char **container)
{
  const char *dot = path ? strrchr(path, '.') : NULL;
  if (dot && !strcasecmp(dot, ".mp4")) {
    *container = "mp4";
    return "libx264";
  }
  if (dot && !strcasecmp(dot, ".webm")) {
    *container = "webm";
    return "libvpx-vp9";
  }
  return NULL;
}

int sv_movie_is_movie(const char *path)
{
  const char *container;
  return encoder_of(path, &container) != NULL;
}

/* ffmpeg with argv, standard input in_fd (-1: /dev/null), standard output and error into log. */
static sv_status spawn_ffmpeg(char *const argv[], int in_fd, FILE *log, pid_t *pid)
{
  posix_spawn_file_actions_t fa;
  if (posix_spawn_file_actions_init(&fa))
    return sv_error(SV_ERR_NOMEM, "ffmpeg: cannot prepare its start");
  if (in_fd >= 0)
    posix_spawn_file_actions_adddup2(&fa, in_fd, 0);
  else
    posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&fa, fileno(log), 1);
  posix_spawn_file_actions_adddup2(&fa, fileno(log), 2);
  const int e = posix_spawnp(pid, "ffmpeg", &fa, NULL, argv, environ);
  posix_spawn_file_actions_destroy(&fa);
  if (e == ENOENT)
    return sv_error(SV_ERR_EXTERNAL, "movies need the ffmpeg program, which is not on PATH (Debian: apt-get install "
                                     "ffmpeg)");
  SV_CHECK(e == 0, SV_ERR_EXTERNAL, "ffmpeg did not start: %s", strerror(e));
  return SV_OK;
}

/* Waits for pid; SV_OK when it exited with 0, else an error with the last line of log. */
static sv_status wait_ffmpeg(pid_t pid, FILE *log, const char *what)
{
  int ws = 0;
  while (waitpid(pid, &ws, 0) < 0)
    if (errno != EINTR)
      return sv_error(SV_ERR_EXTERNAL, "%s: lost ffmpeg: %s", what, strerror(errno));
  if (WIFEXITED(ws) && WEXITSTATUS(ws) == 0)
    return SV_OK;
  char line[512] = "", last[512] = "";
  rewind(log);
  while (fgets(line, sizeof line, log))
    if (line[0] != '\n')
      snprintf(last, sizeof last, "%s", line);
  last[strcspn(last, "\n")] = '\0';
  if (WIFSIGNALED(ws))
    return sv_error(SV_ERR_EXTERNAL, "%s: ffmpeg was killed by signal %d%s%s", what, WTERMSIG(ws), *last ? ": " : "",
                    last);
  return sv_error(SV_ERR_EXTERNAL, "%s: ffmpeg failed (exit %d)%s%s", what, WEXITSTATUS(ws), *last ? ": " : "", last);
}

sv_status sv_movie_check(const char *path)
{
  const char *container, *encoder = encoder_of(path, &container);
  SV_CHECK(encoder, SV_ERR_UNSUPPORTED, "%s: not a movie (.mp4 or .webm)", path);
  FILE *log = tmpfile();
  SV_CHECK(log, SV_ERR_IO, "ffmpeg: no temporary file for its messages: %s", strerror(errno));
  char arg[64];
  snprintf(arg, sizeof arg, "encoder=%s", encoder);
  char *argv[] = {"ffmpeg", "-hide_banner", "-h", arg, NULL};
  pid_t pid;
  sv_status st = spawn_ffmpeg(argv, -1, log, &pid);
  if (st == SV_OK)
    st = wait_ffmpeg(pid, log, path);
  if (st == SV_OK) { /* an unknown encoder is not an error of ffmpeg -h: it says so */
    char line[512], want[96];
    snprintf(want, sizeof want, "Encoder %s ", encoder);
    int found = 0;
    rewind(log);
    while (!found && fgets(line, sizeof line, log))
      found = strncmp(line, want, strlen(want)) == 0;
    if (!found)
      st = sv_error(SV_ERR_EXTERNAL, "%s: this ffmpeg has no %s encoder", path, encoder);
  }
  fclose(log);
  return st;
}

sv_status sv_movie_open(const char *path, int width, int height, double fps, sv_movie **out)
{
  *out = NULL;
  const char *container, *encoder = encoder_of(path, &container);
  SV_CHECK(encoder, SV_ERR_UNSUPPORTED, "%s: not a movie (.mp4 or .webm)", path);
  SV_CHECK(width > 0 && height > 0 && width <= 16384 && height <= 16384, SV_ERR_ARG,
           "%s: a movie of %dx%d pixels (1 to 16384 a side)", path, width, height);
  SV_CHECK(fps > 0 && fps <= 240, SV_ERR_ARG, "%s: %g frames a second (0 to 240)", path, fps);
  sv_movie *m = calloc(1, sizeof *m);
  SV_CHECK(m, SV_ERR_NOMEM, "out of memory for a movie");
  m->sock = -1;
  m->width = width;
  m->height = height;
  const int pw = width + (width & 1), ph = height + (height & 1);
  m->row = calloc((size_t)pw * (size_t)ph, 3);
  sv_status st = m->row ? SV_OK : sv_error(SV_ERR_NOMEM, "out of memory for a %dx%d movie frame", pw, ph);
  if (st == SV_OK)
    st = sv_atomic_open(&m->file, path);
  if (st == SV_OK && !(m->log = tmpfile()))
    st = sv_error(SV_ERR_IO, "%s: no temporary file for ffmpeg's messages: %s", path, strerror(errno));
  int sv[2] = {-1, -1};
  if (st == SV_OK && socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0)
    st = sv_error(SV_ERR_IO, "%s: no socket for ffmpeg: %s", path, strerror(errno));
  if (st == SV_OK) {
    char size[32], rate[32];
    snprintf(size, sizeof size, "%dx%d", pw, ph);
    snprintf(rate, sizeof rate, "%.17g", fps);
    char *x264[] = {"-preset", "medium", "-crf", "18", NULL};
    char *vp9[] = {"-crf", "30", "-b:v", "0", "-deadline", "good", "-cpu-used", "4", "-row-mt", "1", NULL};
    char *argv[48] = {"ffmpeg", "-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24",
                      "-s", size, "-r", rate, "-i", "pipe:0", "-an", "-c:v", (char *)encoder};
    int n = 18;
    for (char **a = !strcmp(container, "mp4") ? x264 : vp9; *a; ++a)
      argv[n++] = *a;
    char *tail[] = {"-pix_fmt", "yuv420p", "-f", (char *)container, (char *)sv_atomic_temp_path(m->file), NULL};
    for (char **a = tail; *a; ++a)
      argv[n++] = *a;
    argv[n] = NULL;
    st = spawn_ffmpeg(argv, sv[1], m->log, &m->pid);
    close(sv[1]);
    m->sock = sv[0];
    if (st != SV_OK)
      m->pid = 0;
  }
  if (st != SV_OK) {
    sv_movie_abort(&m);
    return st;
  }
  *out = m;
  return SV_OK;
}

sv_status sv_movie_frame(sv_movie *m, const float *rgb)
{
  const int pw = m->width + (m->width & 1), ph = m->height + (m->height & 1);
  for (int y = 0; y < m->height; ++y)
    for (int x = 0; x < 3 * m->width; ++x)
      m->row[(size_t)y * 3 * (size_t)pw + (size_t)x] = sv_image_to_u8(rgb[(size_t)y * 3 * (size_t)m->width + (size_t)x]);
  const uint8_t *p = m->row;
  size_t left = (size_t)pw * (size_t)ph * 3;
  while (left > 0) {
    const ssize_t k = send(m->sock, p, left, MSG_NOSIGNAL);
    if (k < 0 && errno == EINTR)
      continue;
    if (k <= 0) { /* ffmpeg stopped reading: its own message says why */
      const int e = errno;
      close(m->sock);
      m->sock = -1;
      const pid_t pid = m->pid;
      m->pid = 0;
      sv_status st = wait_ffmpeg(pid, m->log, sv_atomic_path(m->file));
      return st != SV_OK ? st : sv_error(SV_ERR_IO, "%s: ffmpeg took no more frames: %s", sv_atomic_path(m->file),
                                         strerror(e));
    }
    p += k;
    left -= (size_t)k;
  }
  ++m->frames;
  return SV_OK;
}

sv_status sv_movie_close(sv_movie **mp)
{
  sv_movie *m = *mp;
  *mp = NULL;
  if (!m)
    return SV_OK;
  const char *path = sv_atomic_path(m->file);
  sv_status st = m->pid ? SV_OK : sv_error(SV_ERR_EXTERNAL, "%s: ffmpeg is not running", path);
  if (st == SV_OK && m->frames == 0)
    st = sv_error(SV_ERR_ARG, "%s: a movie of no frames", path);
  close(m->sock); /* the end of the frames */
  m->sock = -1;
  if (m->pid) {
    const sv_status wt = wait_ffmpeg(m->pid, m->log, path);
    m->pid = 0;
    st = st == SV_OK ? wt : st;
  }
  if (st == SV_OK) { /* what ffmpeg wrote, checked before it replaces anything */
    FILE *f = fopen(sv_atomic_temp_path(m->file), "rb");
    const int ok = f && fseek(f, 0, SEEK_END) == 0 && ftell(f) > 0;
    if (f)
      fclose(f);
    if (!ok)
      st = sv_error(SV_ERR_IO, "%s: ffmpeg wrote nothing", path);
  }
  if (st == SV_OK) {
    st = sv_atomic_commit(&m->file);
    m->file = NULL;
  }
  sv_movie_abort(&m);
  return st;
}

void sv_movie_abort(sv_movie **mp)
{
  sv_movie *m = *mp;
  *mp = NULL;
  if (!m)
    return;
  if (m->sock >= 0)
    close(m->sock);
  if (m->pid > 0) { /* its input closed, ffmpeg ends; its half-written file goes with the temporary */
    int ws;
    while (waitpid(m->pid, &ws, 0) < 0 && errno == EINTR) {
    }
  }
  sv_atomic_abort(&m->file);
  if (m->log)
    fclose(m->log);
  free(m->row);
  free(m);
}
