/* Image-space adaptive refinement: coarse rays, cells halved where their middle pixel is off
 * their corners' interpolation, bilinear elsewhere (after Levoy, "Volume rendering by adaptive
 * refinement", 1990, whose test is the corners' spread). */
#include "render/refine.h"

#include "core/alloc.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

typedef struct cell {
  int xa, ya, xb, yb; /* corners, inclusive */
} cell;

struct refine_work {
  int side;        /* local grid: side x side pixels (a tile and the row and column after it) */
  float *px;       /* RGBA per local pixel */
  uint8_t *state;  /* per local pixel: one of the PX_ values */
  int (*xy)[2];    /* a batch of pixels to cast */
  int *slot;       /* the local pixel of each batch entry */
  float *out;      /* the batch's RGBA */
  cell *cur, *next, *flat;
};

enum { PX_UNKNOWN = 0, PX_QUEUED, PX_CAST, PX_INTERPOLATED };

sv_status refine_work_create(int tile, refine_work **out)
{
  *out = NULL;
  refine_work *w = NULL;
  SV_CALL(SV_CALLOC(w, 1, "refinement work"));
  const int side = tile + 1;
  const size_t n = (size_t)side * side;
  w->side = side;
  sv_status st = SV_ALLOC(w->px, 4 * n, "refinement pixels");
  if (st == SV_OK)
    st = SV_ALLOC(w->state, n, "refinement states");
  if (st == SV_OK)
    st = SV_ALLOC(w->xy, n, "a batch of rays");
  if (st == SV_OK)
    st = SV_ALLOC(w->slot, n, "a batch of rays");
  if (st == SV_OK)
    st = SV_ALLOC(w->out, 4 * n, "a batch of rays");
  if (st == SV_OK)
    st = SV_ALLOC(w->cur, n, "refinement cells");
  if (st == SV_OK)
    st = SV_ALLOC(w->next, n, "refinement cells");
  if (st == SV_OK)
    st = SV_ALLOC(w->flat, n, "refinement cells");
  if (st != SV_OK)
    refine_work_destroy(&w);
  *out = w;
  return st;
}

void refine_work_destroy(refine_work **pw)
{
  refine_work *w = *pw;
  if (!w)
    return;
  free(w->px);
  free(w->state);
  free(w->xy);
  free(w->slot);
  free(w->out);
  free(w->cur);
  free(w->next);
  free(w->flat);
  free(w);
  *pw = NULL;
}

typedef struct grid {
  int x0, y0, side;
} grid;

static inline int at(const grid *g, int x, int y)
{
  return (x - g->x0) + (y - g->y0) * g->side;
}

static inline void queue(refine_work *w, const grid *g, int x, int y, int *nb)
{
  const int i = at(g, x, y);
  if (w->state[i] != PX_UNKNOWN)
    return;
  w->state[i] = PX_QUEUED;
  w->xy[*nb][0] = x;
  w->xy[*nb][1] = y;
  w->slot[*nb] = i;
  ++*nb;
}

static void cast_queued(const pixel_caster *pc, int tile, refine_work *w, int nb, cast_counts *c, refine_counts *rc)
{
  if (nb == 0)
    return;
  pc->cast(pc->self, tile, (const int(*)[2])w->xy, nb, w->out, c);
  for (int b = 0; b < nb; ++b) {
    memcpy(&w->px[4 * w->slot[b]], &w->out[4 * b], 4 * sizeof(float));
    w->state[w->slot[b]] = PX_CAST;
  }
  rc->cast += nb;
}

/* A cell's middle pixel (on its edge when it is a pixel wide, or a line). */
static inline void middle(const cell *k, int *xm, int *ym)
{
  *xm = k->xb - k->xa > 1 ? (k->xa + k->xb) / 2 : k->xa;
  *ym = k->yb - k->ya > 1 ? (k->ya + k->yb) / 2 : k->ya;
}

/* How far the cast middle pixel is from the bilinear interpolation of the corners (the largest
 * channel): the error interpolating the cell would make there. Not the corners' spread, which
 * would refine every smooth gradient. */
static float middle_error(const refine_work *w, const grid *g, const cell *k)
{
  int xm, ym;
  middle(k, &xm, &ym);
  const float *p00 = &w->px[4 * at(g, k->xa, k->ya)], *p10 = &w->px[4 * at(g, k->xb, k->ya)],
              *p01 = &w->px[4 * at(g, k->xa, k->yb)], *p11 = &w->px[4 * at(g, k->xb, k->yb)],
              *pm = &w->px[4 * at(g, xm, ym)];
  const float fx = k->xb > k->xa ? (float)(xm - k->xa) / (float)(k->xb - k->xa) : 0,
              fy = k->yb > k->ya ? (float)(ym - k->ya) / (float)(k->yb - k->ya) : 0;
  float err = 0;
  for (int ch = 0; ch < 4; ++ch) {
    const float a = p00[ch] + fx * (p10[ch] - p00[ch]), b = p01[ch] + fx * (p11[ch] - p01[ch]);
    const float e = fabsf(pm[ch] - (a + fy * (b - a)));
    err = e > err ? e : err;
  }
  return err;
}

/* The pixels of k not yet known, bilinear in its corners. */
static void interpolate(refine_work *w, const grid *g, const cell *k)
{
  const float *p00 = &w->px[4 * at(g, k->xa, k->ya)], *p10 = &w->px[4 * at(g, k->xb, k->ya)],
              *p01 = &w->px[4 * at(g, k->xa, k->yb)], *p11 = &w->px[4 * at(g, k->xb, k->yb)];
  const float iw = k->xb > k->xa ? 1.0f / (float)(k->xb - k->xa) : 0, ih = k->yb > k->ya ? 1.0f / (float)(k->yb - k->ya) : 0;
  for (int y = k->ya; y <= k->yb; ++y)
    for (int x = k->xa; x <= k->xb; ++x) {
      const int i = at(g, x, y);
      if (w->state[i] != PX_UNKNOWN)
        continue;
      const float fx = (float)(x - k->xa) * iw, fy = (float)(y - k->ya) * ih;
      for (int ch = 0; ch < 4; ++ch) {
        const float a = p00[ch] + fx * (p10[ch] - p00[ch]), b = p01[ch] + fx * (p11[ch] - p01[ch]);
        w->px[4 * i + ch] = a + fy * (b - a);
      }
      w->state[i] = PX_INTERPOLATED;
    }
}

/* Every stride-th coordinate from a to e, and e. */
static int coarse_coords(int a, int e, int stride, int *out)
{
  int n = 0;
  for (int x = a; x < e; x += stride)
    out[n++] = x;
  out[n++] = e;
  return n;
}

void refine_tile(const pixel_caster *pc, int tile, int x0, int y0, int x1, int y1, int W, int H, float tolerance,
                 int stride, refine_work *w, float *rgba, cast_counts *c, refine_counts *rc)
{
  x1 = x1 < W ? x1 : W;
  y1 = y1 < H ? y1 : H;
  if (x1 <= x0 || y1 <= y0)
    return;
  if (!(tolerance > 0) || stride < 2) { /* every pixel, in one batch per tile */
    int nb = 0;
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x, ++nb) {
        w->xy[nb][0] = x;
        w->xy[nb][1] = y;
      }
    pc->cast(pc->self, tile, (const int(*)[2])w->xy, nb, w->out, c);
    for (int b = 0; b < nb; ++b)
      memcpy(&rgba[4 * ((int64_t)w->xy[b][1] * W + w->xy[b][0])], &w->out[4 * b], 4 * sizeof(float));
    rc->cast += nb;
    return;
  }
  /* the local grid: the tile and, where the image goes on, the first row and column after it */
  const int xe = x1 < W ? x1 : W - 1, ye = y1 < H ? y1 : H - 1;
  const grid g = {x0, y0, xe - x0 + 1};
  memset(w->state, PX_UNKNOWN, (size_t)g.side * (size_t)(ye - y0 + 1));
  int xs[w->side + 1], ys[w->side + 1]; /* side is at most a tile + 1: small */
  const int nx = coarse_coords(x0, xe, stride, xs), ny = coarse_coords(y0, ye, stride, ys);
  int nb = 0, ncur = 0, nflat = 0;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      queue(w, &g, xs[i], ys[j], &nb);
  for (int j = 0; j + 1 < ny || (ny == 1 && j == 0); ++j)
    for (int i = 0; i + 1 < nx || (nx == 1 && i == 0); ++i)
      w->cur[ncur++] = (cell){xs[i], ys[j], xs[nx > 1 ? i + 1 : i], ys[ny > 1 ? j + 1 : j]};
  cast_queued(pc, tile, w, nb, c, rc);
  while (ncur > 0) {
    /* the middle of every cell with pixels besides its corners, then the cells whose middle is
     * off their corners' interpolation are halved */
    nb = 0;
    for (int q = 0; q < ncur; ++q) {
      const cell *k = &w->cur[q];
      if (k->xb - k->xa > 1 || k->yb - k->ya > 1) {
        int xm, ym;
        middle(k, &xm, &ym);
        queue(w, &g, xm, ym, &nb);
      }
    }
    cast_queued(pc, tile, w, nb, c, rc);
    int nnext = 0;
    nb = 0;
    for (int q = 0; q < ncur; ++q) {
      const cell k = w->cur[q];
      const int wx = k.xb - k.xa, wy = k.yb - k.ya;
      if (wx <= 1 && wy <= 1)
        continue; /* every pixel is a corner */
      if (middle_error(w, &g, &k) <= tolerance) {
        w->flat[nflat++] = k;
        continue;
      }
      int xm, ym;
      middle(&k, &xm, &ym);
      if (wx > 1) {
        queue(w, &g, xm, k.ya, &nb);
        queue(w, &g, xm, k.yb, &nb);
      }
      if (wy > 1) {
        queue(w, &g, k.xa, ym, &nb);
        queue(w, &g, k.xb, ym, &nb);
      }
      const int cx[3] = {k.xa, xm, k.xb}, cy[3] = {k.ya, ym, k.yb};
      for (int b = 0; b < (wy > 1 ? 2 : 1); ++b)
        for (int a = 0; a < (wx > 1 ? 2 : 1); ++a)
          w->next[nnext++] = (cell){cx[a], cy[b], wx > 1 ? cx[a + 1] : k.xb, wy > 1 ? cy[b + 1] : k.yb};
    }
    cast_queued(pc, tile, w, nb, c, rc);
    cell *t = w->cur;
    w->cur = w->next;
    w->next = t;
    ncur = nnext;
  }
  for (int q = 0; q < nflat; ++q)
    interpolate(w, &g, &w->flat[q]);
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      const int i = at(&g, x, y);
      rc->interpolated += w->state[i] == PX_INTERPOLATED;
      memcpy(&rgba[4 * ((int64_t)y * W + x)], &w->px[4 * i], 4 * sizeof(float));
    }
}
