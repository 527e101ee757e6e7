/* Compositing across ranks by direct send: rank r of P composites rows [H r / P, H (r + 1) / P)
 * of the image; every sub-image travels, cut to the rows of each strip it covers, to that
 * strip's rank, which composites what it got front to back (src/composite), and rank root
 * gathers the strips. Sub-images are sorted per pixel by depth and supervoxel id, so which
 * rank cast which supervoxel, and the order messages arrive in, change nothing. */
#include "par/par_impl.h"

#include "core/alloc.h"
#include "supervox/log.h"

#include <limits.h>
#include <math.h>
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

static void fill_stats(sv_par_composite_stats *s, int64_t sent, int64_t received, double exchange, double composite,
                       double t0)
{
  if (!s)
    return;
  s->bytes_sent = sent;
  s->bytes_received = received;
  s->seconds_exchange = exchange;
  s->seconds_composite = composite;
  s->seconds = MPI_Wtime() - t0;
}

static sv_status check_count(int64_t n, const char *what)
{
  SV_CHECK(n <= INT_MAX, SV_ERR_RANGE, "%s: %lld bytes in one message (more than MPI's int counts)", what,
           (long long)n);
  return SV_OK;
}

/* The rows [a, b) of the image rank q holds at the end of compositing. */
typedef void (*rows_fn)(int height, int param, int q, int *a, int *b);

static void strip_rows(int height, int nranks, int q, int *a, int *b)
{
  *a = strip_begin(height, nranks, q);
  *b = strip_begin(height, nranks, q + 1);
}

/* Collective: rank root gathers every rank's rows (rows(height, param, q)) into out; mine is
 * this rank's first row. */
static sv_status gather_rows(MPI_Comm comm, int root, int width, int height, rows_fn rows, int param,
                             const float *mine, float *out)
{
  int rank, P, a, b;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &P);
  rows(height, param, rank, &a, &b);
  int *gc = NULL, *gd = NULL;
  sv_status st = check_count(4 * (int64_t)width * height, "gathering the image");
  if (st == SV_OK && rank == root) {
    st = SV_ALLOC(gc, (size_t)P, "gather counts");
    if (st == SV_OK)
      st = SV_ALLOC(gd, (size_t)P, "gather offsets");
    for (int q = 0; st == SV_OK && q < P; ++q) {
      int qa, qb;
      rows(height, param, q, &qa, &qb);
      gd[q] = (int)(4 * (int64_t)qa * width);
      gc[q] = (int)(4 * (int64_t)(qb - qa) * width);
    }
  }
  st = sv_par_agree(comm, st);
  if (st == SV_OK)
    st = par_mpi_check(MPI_Gatherv(mine, 4 * width * (b - a), MPI_FLOAT, out, gc, gd, MPI_FLOAT, root, comm),
                       "MPI_Gatherv of the image at rank %d", root);
  free(gc);
  free(gd);
  return st;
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
  char *buf = NULL; /* sv_alloc: huge pages for big buffers, which page faults make slow otherwise */
  SV_CALL(SV_ALLOC(buf, (size_t)(total ? total : 1), "sub-images to send"));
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
  int rank, P;
  SV_CALL(par_comm(user_comm, &comm, &rank, &P));
  const double t0 = MPI_Wtime();
  int *sc = NULL, *sd = NULL, *rc = NULL, *rd = NULL;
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
  if (st == SV_OK)
    st = par_mpi_check(MPI_Alltoall(sc, 1, MPI_INT, rc, 1, MPI_INT, comm), "MPI_Alltoall of sub-image sizes");
  for (int q = 0; st == SV_OK && q < P; ++q) {
    rd[q] = (int)received;
    received += rc[q];
    st = check_count(received, "direct-send compositing");
  }
  if (st == SV_OK)
    st = SV_ALLOC(recvbuf, (size_t)(received ? received : 1), "received sub-images");
  const int s0 = strip_begin(height, P, rank), s1 = strip_begin(height, P, rank + 1);
  if (st == SV_OK)
    st = SV_ALLOC(strip, 4 * (size_t)width * (size_t)(s1 - s0 ? s1 - s0 : 1), "an image strip");
  st = sv_par_agree(comm, st);
  const double t1 = MPI_Wtime();
  if (st == SV_OK)
    st = par_mpi_check(MPI_Alltoallv(sendbuf, sc, sd, MPI_BYTE, recvbuf, rc, rd, MPI_BYTE, comm),
                       "MPI_Alltoallv of sub-images");
  const double t2 = MPI_Wtime();
  if (st == SV_OK)
    st = unpack(recvbuf, received, width, s0, s1, &mine, &nmine);
  if (st == SV_OK && s1 > s0)
    st = sv_composite(mine, nmine, width, s1 - s0, strip);
  st = sv_par_agree(comm, st);
  const double t3 = MPI_Wtime();
  if (st == SV_OK)
    st = gather_rows(comm, root, width, height, strip_rows, P, strip, out);
  int64_t sent = 0;
  for (int q = 0; sc && q < P; ++q)
    sent += q == rank ? 0 : sc[q];
  fill_stats(stats, sent, received - (rc ? rc[rank] : 0), t2 - t1, t3 - t2, t0);
  free(sc);
  free(sd);
  free(rc);
  free(rd);
  free(sendbuf);
  free(recvbuf);
  free(mine);
  free(strip);
  return st;
}

/* ---- binary swap ---- */

/* The rows rank r composites at the end of binary swap among `leaves` ranks (a power of two):
 * round k halves the rows, the rank with bit k clear keeping the upper half. Ranks from
 * leaves up (folded into a partner) end with none. */
static void swap_rows(int height, int leaves, int r, int *y0, int *y1)
{
  *y0 = 0;
  *y1 = r < leaves ? height : 0;
  for (int bit = 1; r < leaves && bit < leaves; bit <<= 1) {
    const int mid = *y0 + (*y1 - *y0) / 2;
    if (r & bit)
      *y0 = mid;
    else
      *y1 = mid;
  }
}

/* pixels [0, n) of (c, z) composited with those of (c2, z2) by depth: the nearer in front. */
static void merge_by_depth(float *c, float *z, const float *c2, const float *z2, int64_t n)
{
#pragma omp parallel for schedule(static)
  for (int64_t p = 0; p < n; ++p) {
    float *a = &c[4 * p];
    const float *b = &c2[4 * p];
    float f[4], s[4];
    const int other_first = z2[p] < z[p];
    memcpy(f, other_first ? b : a, sizeof f);
    memcpy(s, other_first ? a : b, sizeof s);
    const float w = 1.0f - f[3];
    for (int ch = 0; ch < 4; ++ch)
      a[ch] = f[ch] + w * s[ch];
    z[p] = other_first ? z2[p] : z[p];
  }
}

/* Sends rows [a, b) of (c, z) to rank q and merges its rows [m0, m1) into ours, at once. */
static sv_status swap_with(MPI_Comm comm, int q, int width, float *c, float *z, int a, int b, int m0, int m1,
                           float *buf, int64_t *sent)
{
  const int64_t ns = (int64_t)(b - a) * width, nr = (int64_t)(m1 - m0) * width;
  SV_CALL(check_count(4 * ns, "binary swap"));
  SV_CALL(check_count(4 * nr, "binary swap"));
  MPI_Request rq[4];
  int n = 0, err = MPI_SUCCESS; /* a failed post leaves no request to wait for */
  n += par_keep(MPI_Irecv(buf, (int)(4 * nr), MPI_FLOAT, q, 1, comm, &rq[n]), &err);
  n += par_keep(MPI_Irecv(buf + 4 * nr, (int)nr, MPI_FLOAT, q, 2, comm, &rq[n]), &err);
  n += par_keep(MPI_Isend(c + 4 * (int64_t)a * width, (int)(4 * ns), MPI_FLOAT, q, 1, comm, &rq[n]), &err);
  n += par_keep(MPI_Isend(z + (int64_t)a * width, (int)ns, MPI_FLOAT, q, 2, comm, &rq[n]), &err);
  par_keep(MPI_Waitall(n, rq, MPI_STATUSES_IGNORE), &err);
  PAR_MPI(err, "binary swap with rank %d", q);
  *sent += 5 * ns * (int64_t)sizeof(float);
  merge_by_depth(c + 4 * (int64_t)m0 * width, z + (int64_t)m0 * width, buf, buf + 4 * nr, nr);
  return SV_OK;
}

/* This rank's sub-images composited into one full image with, per pixel, the depth of its
 * first fragment (+inf where none). */
static sv_status local_image(const sv_subimage *subs, int n, int width, int height, float *c, float *z)
{
  SV_CALL(sv_composite(subs, n, width, height, c));
  for (int64_t p = 0; p < (int64_t)width * height; ++p)
    z[p] = INFINITY;
  for (int i = 0; i < n; ++i) {
    const sv_subimage *u = &subs[i];
    for (int y = 0; y < u->h; ++y)
      for (int x = 0; x < u->w; ++x) {
        const int64_t q = (int64_t)y * u->w + x, p = (int64_t)(u->y0 + y) * width + (u->x0 + x);
        if (u->rgba[4 * q + 3] > 0 && u->depth[q] < z[p])
          z[p] = u->depth[q];
      }
  }
  return SV_OK;
}

/* 1 when the rank's supervoxels fill a box of the grid: then this
 * rank's fragments of any ray are one interval, and its image composites by depth. */
static int one_box(const sv_layout *l, const int *ids, int nids)
{
  if (nids == 0)
    return 1;
  if (!l->uniform || (int64_t)l->counts[0] * l->counts[1] * l->counts[2] != l->n)
    return 0;
  int lo[3] = {INT_MAX, INT_MAX, INT_MAX}, hi[3] = {-1, -1, -1};
  for (int i = 0; i < nids; ++i) {
    const int c[3] = {ids[i] % l->counts[0], (ids[i] / l->counts[0]) % l->counts[1], ids[i] / (l->counts[0] * l->counts[1])};
    for (int d = 0; d < 3; ++d) {
      lo[d] = c[d] < lo[d] ? c[d] : lo[d];
      hi[d] = c[d] > hi[d] ? c[d] : hi[d];
    }
  }
  return (int64_t)(hi[0] - lo[0] + 1) * (hi[1] - lo[1] + 1) * (hi[2] - lo[2] + 1) == nids;
}

sv_status sv_par_composite_binary_swap(MPI_Comm user_comm, const sv_layout *l, const int *owned, int nowned,
                                       const sv_subimage *subs, int n, int width, int height, int root, float *out,
                                       sv_par_composite_stats *stats)
{
  SV_CHECK(width > 0 && height > 0, SV_ERR_ARG, "image of %d x %d pixels", width, height);
  MPI_Comm comm;
  int rank, P;
  SV_CALL(par_comm(user_comm, &comm, &rank, &P));
  int leaves = 1;
  while (2 * leaves <= P)
    leaves *= 2;
  const double t0 = MPI_Wtime();
  const int64_t npx = (int64_t)width * height;
  float *c = NULL, *z = NULL, *buf = NULL;
  int64_t sent = 0;
  sv_status st = one_box(l, owned, nowned)
                     ? SV_OK
                     : sv_error(SV_ERR_ARG, "binary swap needs each rank's supervoxels to form a box (k-d ownership)");
  if (st == SV_OK)
    st = SV_ALLOC(c, (size_t)(4 * npx), "an image");
  if (st == SV_OK)
    st = SV_ALLOC(z, (size_t)npx, "a depth image");
  if (st == SV_OK)
    st = SV_ALLOC(buf, (size_t)(5 * npx), "a receive buffer");
  if (st == SV_OK)
    st = local_image(subs, n, width, height, c, z);
  if (st == SV_OK)
    st = check_count(4 * npx, "binary swap");
  st = sv_par_agree(comm, st);
  const double t1 = MPI_Wtime();
  /* the ranks beyond the power of two give their whole image to their partner first */
  if (st == SV_OK && rank >= leaves) {
    int err = MPI_SUCCESS;
    if (par_keep(MPI_Send(c, (int)(4 * npx), MPI_FLOAT, rank - leaves, 1, comm), &err))
      par_keep(MPI_Send(z, (int)npx, MPI_FLOAT, rank - leaves, 2, comm), &err);
    st = par_mpi_check(err, "sending the image to rank %d", rank - leaves);
    sent += 5 * npx * (int64_t)sizeof(float);
  } else if (st == SV_OK && rank + leaves < P) {
    int err = MPI_SUCCESS;
    if (par_keep(MPI_Recv(buf, (int)(4 * npx), MPI_FLOAT, rank + leaves, 1, comm, MPI_STATUS_IGNORE), &err))
      par_keep(MPI_Recv(buf + 4 * npx, (int)npx, MPI_FLOAT, rank + leaves, 2, comm, MPI_STATUS_IGNORE), &err);
    st = par_mpi_check(err, "receiving the image of rank %d", rank + leaves);
    if (st == SV_OK)
      merge_by_depth(c, z, buf, buf + 4 * npx, npx);
  }
  int y0 = 0, y1 = height;
  for (int bit = 1; st == SV_OK && rank < leaves && bit < leaves; bit <<= 1) {
    const int mid = y0 + (y1 - y0) / 2, q = rank ^ bit;
    if (rank & bit) { /* keep the lower half */
      st = swap_with(comm, q, width, c, z, y0, mid, mid, y1, buf, &sent);
      y0 = mid;
    } else {
      st = swap_with(comm, q, width, c, z, mid, y1, y0, mid, buf, &sent);
      y1 = mid;
    }
  }
  st = sv_par_agree(comm, st);
  const double t2 = MPI_Wtime();
  if (st == SV_OK)
    st = gather_rows(comm, root, width, height, swap_rows, leaves, c + 4 * (int64_t)y0 * width, out);
  fill_stats(stats, sent, 0, t2 - t1, t1 - t0, t0);
  free(c);
  free(z);
  free(buf);
  return st;
}
