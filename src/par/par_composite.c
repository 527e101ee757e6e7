/* Compositing across ranks by direct send: rank r of P composites rows [H r / P, H (r + 1) / P)
 * of the image; every sub-image travels, cut to the rows of each strip it covers, to that
 * strip's rank, which composites what it got front to back (src/composite), and rank root
 * gathers the strips. Sub-images are sorted per pixel by depth and supervoxel id, so which
 * rank cast which supervoxel, and the order messages arrive in, change nothing. */
#include "supervox/par.h"

#include "core/alloc.h"
#include "supervox/log.h"

#include <limits.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* A piece on the wire: this header, then w h 4 floats of RGBA and w h floats of depth. */
typedef struct piece_header {
  int32_t x0, y0, w, h, order, pad[3];
} piece_header;

static int strip_begin(int height, int nranks, int r)
{
  return (int)((int64_t)height * r / nranks);
}

static int64_t piece_bytes(int w, int h)
{
  return (int64_t)sizeof(piece_header) + (int64_t)sizeof(float) * 5 * w * h;
}

/* Rows [a, b) of the strip of rank q that sub-image u covers (a >= b: none). */
static void rows_in_strip(const sv_subimage *u, int height, int nranks, int q, int *a, int *b)
{
  const int s0 = strip_begin(height, nranks, q), s1 = strip_begin(height, nranks, q + 1);
  *a = u->y0 > s0 ? u->y0 : s0;
  *b = u->y0 + u->h < s1 ? u->y0 + u->h : s1;
}

static sv_status check_count(int64_t n, const char *what)
{
  SV_CHECK(n <= INT_MAX, SV_ERR_RANGE, "%s: %lld bytes in one message (more than MPI's int counts)", what,
           (long long)n);
  return SV_OK;
}

/* Packs the rows of every sub-image that fall in each rank's strip, rank by rank. */
static sv_status pack(const sv_subimage *subs, int n, int height, int P, int *counts, int *displs, char **out)
{
  int64_t total = 0;
  for (int q = 0; q < P; ++q) {
    int64_t bytes = 0;
    for (int i = 0; i < n; ++i) {
      int a, b;
      rows_in_strip(&subs[i], height, P, q, &a, &b);
      if (a < b && subs[i].w > 0)
        bytes += piece_bytes(subs[i].w, b - a);
    }
    SV_CALL(check_count(bytes, "direct-send compositing"));
    SV_CALL(check_count(total + bytes, "direct-send compositing"));
    counts[q] = (int)bytes;
    displs[q] = (int)total;
    total += bytes;
  }
  char *buf = malloc((size_t)(total ? total : 1));
  SV_CHECK(buf, SV_ERR_NOMEM, "out of memory for %lld bytes of sub-images to send", (long long)total);
  char *p = buf;
  for (int q = 0; q < P; ++q)
    for (int i = 0; i < n; ++i) {
      const sv_subimage *u = &subs[i];
      int a, b;
      rows_in_strip(u, height, P, q, &a, &b);
      if (!(a < b && u->w > 0))
        continue;
      const piece_header h = {u->x0, a, u->w, b - a, u->order, {0, 0, 0}};
      memcpy(p, &h, sizeof h);
      p += sizeof h;
      const size_t rgba = sizeof(float) * 4 * (size_t)u->w * (size_t)(b - a), depth = rgba / 4;
      memcpy(p, u->rgba + 4 * (int64_t)(a - u->y0) * u->w, rgba);
      p += rgba;
      memcpy(p, u->depth + (int64_t)(a - u->y0) * u->w, depth);
      p += depth;
    }
  *out = buf;
  return SV_OK;
}

/* The pieces in a receive buffer, as sub-images of the strip starting at row s0. */
static sv_status unpack(char *buf, int64_t bytes, int width, int s0, int s1, sv_subimage **out, int *nout)
{
  int n = 0;
  for (int64_t at = 0; at < bytes; ++n) {
    piece_header h;
    SV_CHECK(bytes - at >= (int64_t)sizeof h, SV_ERR_MPI, "a truncated sub-image piece");
    memcpy(&h, buf + at, sizeof h);
    SV_CHECK(h.w > 0 && h.h > 0 && h.x0 >= 0 && h.x0 + h.w <= width && h.y0 >= s0 && h.y0 + h.h <= s1 &&
                 piece_bytes(h.w, h.h) <= bytes - at,
             SV_ERR_MPI, "a sub-image piece outside the strip");
    at += piece_bytes(h.w, h.h);
  }
  sv_subimage *subs = malloc(sizeof *subs * (size_t)(n ? n : 1));
  SV_CHECK(subs, SV_ERR_NOMEM, "out of memory for received sub-images");
  int64_t at = 0;
  for (int i = 0; i < n; ++i) {
    piece_header h;
    memcpy(&h, buf + at, sizeof h);
    float *px = (float *)(buf + at + sizeof h); /* the header keeps floats aligned */
    subs[i] = (sv_subimage){h.x0, h.y0 - s0, h.w, h.h, px, px + 4 * (int64_t)h.w * h.h, h.order};
    at += piece_bytes(h.w, h.h);
  }
  *out = subs;
  *nout = n;
  return SV_OK;
}

sv_status sv_par_composite(MPI_Comm user_comm, const sv_subimage *subs, int n, int width, int height, int root,
                           float *out, sv_par_composite_stats *stats)
{
  SV_CHECK(width > 0 && height > 0, SV_ERR_ARG, "image of %d x %d pixels", width, height);
  MPI_Comm comm;
  SV_CHECK(MPI_Comm_dup(user_comm, &comm) == MPI_SUCCESS, SV_ERR_MPI, "MPI_Comm_dup failed");
  int rank, P;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &P);
  const double t0 = MPI_Wtime();
  int *sc = NULL, *sd = NULL, *rc = NULL, *rd = NULL, *gc = NULL, *gd = NULL;
  char *sendbuf = NULL, *recvbuf = NULL;
  sv_subimage *mine = NULL;
  float *strip = NULL;
  int nmine = 0;
  int64_t received = 0;
  sv_status st = SV_CALLOC(sc, (size_t)P, "send counts");
  if (st == SV_OK)
    st = SV_CALLOC(sd, (size_t)P, "send offsets");
  if (st == SV_OK)
    st = SV_CALLOC(rc, (size_t)P, "receive counts");
  if (st == SV_OK)
    st = SV_CALLOC(rd, (size_t)P, "receive offsets");
  if (st == SV_OK)
    st = pack(subs, n, height, P, sc, sd, &sendbuf);
  /* every rank must reach the exchange, or learn that one cannot */
  st = sv_par_agree(comm, st);
  if (st == SV_OK && MPI_Alltoall(sc, 1, MPI_INT, rc, 1, MPI_INT, comm) != MPI_SUCCESS)
    st = sv_error(SV_ERR_MPI, "MPI_Alltoall of sub-image sizes failed");
  for (int q = 0; st == SV_OK && q < P; ++q) {
    rd[q] = (int)received;
    received += rc[q];
    st = check_count(received, "direct-send compositing");
  }
  if (st == SV_OK && !(recvbuf = malloc((size_t)(received ? received : 1))))
    st = sv_error(SV_ERR_NOMEM, "out of memory for %lld bytes of received sub-images", (long long)received);
  const int s0 = strip_begin(height, P, rank), s1 = strip_begin(height, P, rank + 1);
  if (st == SV_OK && !(strip = malloc(sizeof(float) * 4 * (size_t)width * (size_t)(s1 - s0 ? s1 - s0 : 1))))
    st = sv_error(SV_ERR_NOMEM, "out of memory for an image strip");
  st = sv_par_agree(comm, st);
  const double t1 = MPI_Wtime();
  if (st == SV_OK && MPI_Alltoallv(sendbuf, sc, sd, MPI_BYTE, recvbuf, rc, rd, MPI_BYTE, comm) != MPI_SUCCESS)
    st = sv_error(SV_ERR_MPI, "MPI_Alltoallv of sub-images failed");
  const double t2 = MPI_Wtime();
  if (st == SV_OK)
    st = unpack(recvbuf, received, width, s0, s1, &mine, &nmine);
  if (st == SV_OK && s1 > s0)
    st = sv_composite(mine, nmine, width, s1 - s0, strip);
  st = sv_par_agree(comm, st);
  const double t3 = MPI_Wtime();
  if (st == SV_OK && rank == root) {
    st = SV_ALLOC(gc, (size_t)P, "gather counts");
    if (st == SV_OK)
      st = SV_ALLOC(gd, (size_t)P, "gather offsets");
    for (int q = 0; st == SV_OK && q < P; ++q) {
      const int64_t a = 4 * (int64_t)width * strip_begin(height, P, q),
                    b = 4 * (int64_t)width * strip_begin(height, P, q + 1);
      st = check_count(b, "gathering the image");
      if (st == SV_OK) {
        gd[q] = (int)a;
        gc[q] = (int)(b - a);
      }
    }
  }
  st = sv_par_agree(comm, st);
  if (st == SV_OK && MPI_Gatherv(strip, 4 * width * (s1 - s0), MPI_FLOAT, out, gc, gd, MPI_FLOAT, root, comm) !=
                         MPI_SUCCESS)
    st = sv_error(SV_ERR_MPI, "MPI_Gatherv of image strips failed");
  if (stats) {
    int64_t sent = 0;
    for (int q = 0; sc && q < P; ++q)
      sent += q == rank ? 0 : sc[q];
    stats->bytes_sent = sent;
    stats->bytes_received = received - (rc ? rc[rank] : 0);
    stats->seconds_exchange = t2 - t1;
    stats->seconds_composite = t3 - t2;
    stats->seconds = MPI_Wtime() - t0;
  }
  free(sc);
  free(sd);
  free(rc);
  free(rd);
  free(gc);
  free(gd);
  free(sendbuf);
  free(recvbuf);
  free(mine);
  free(strip);
  MPI_Comm_free(&comm);
  return st;
}
