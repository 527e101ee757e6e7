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

typedef struct grid {
  int x0, y0, side;
} grid;

/* Where a tile's refinement stands between two batches. */
enum { PH_MIDDLES, PH_SPLIT, PH_DONE };

struct refine_work {
  int side;        /* local grid: side x side pixels (a tile and the row and column after it) */
  float *px;       /* RGBA per local pixel */
  uint8_t *state;  /* per local pixel: one of the PX_ values */
  int (*xy)[2];    /* a batch of pixels to cast */
  int *slot;       /* the local pixel of each batch entry */
  float *out;      /* the batch's RGBA */
  cell *cur, *next, *flat;
  /* the tile being refined */
  grid g;
  int x0, y0, x1, y1, W, phase, ncur, nflat, nb;
  float tolerance;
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

/* The batch just cast (w->out) into the local grid. */
static void absorb(refine_work *w, refine_counts *rc)
{
  for (int b = 0; b < w->nb; ++b) {
    memcpy(&w->px[4 * w->slot[b]], &w->out[4 * b], 4 * sizeof(float));
    w->state[w->slot[b]] = PX_CAST;
  }
  rc->cast += w->nb;
  w->nb = 0;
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

int refine_begin(refine_work *w, int x0, int y0, int x1, int y1, int W, int H, float tolerance, int stride)
{
  x1 = x1 < W ? x1 : W;
  y1 = y1 < H ? y1 : H;
  w->nb = w->ncur = w->nflat = 0;
  w->x0 = x0, w->y0 = y0, w->x1 = x1, w->y1 = y1, w->W = W;
  w->phase = PH_DONE;
  if (x1 <= x0 || y1 <= y0)
    return 0;
  if (!(tolerance > 0) || stride < 2) { /* every pixel, in one batch */
    w->g = (grid){x0, y0, w->side};
    memset(w->state, PX_UNKNOWN, (size_t)w->side * (size_t)(y1 - y0));
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x)
        queue(w, &w->g, x, y, &w->nb);
    return w->nb;
  }
  /* the local grid: the tile and, where the image goes on, the first row and column after it */
  const int xe = x1 < W ? x1 : W - 1, ye = y1 < H ? y1 : H - 1;
  w->g = (grid){x0, y0, xe - x0 + 1};
  w->tolerance = tolerance;
  memset(w->state, PX_UNKNOWN, (size_t)w->g.side * (size_t)(ye - y0 + 1));
  int xs[w->side + 1], ys[w->side + 1]; /* side is at most a tile + 1: small */
  const int nx = coarse_coords(x0, xe, stride, xs), ny = coarse_coords(y0, ye, stride, ys);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i)
      queue(w, &w->g, xs[i], ys[j], &w->nb);
  for (int j = 0; j + 1 < ny || (ny == 1 && j == 0); ++j)
    for (int i = 0; i + 1 < nx || (nx == 1 && i == 0); ++i)
      w->cur[w->ncur++] = (cell){xs[i], ys[j], xs[nx > 1 ? i + 1 : i], ys[ny > 1 ? j + 1 : j]};
  w->phase = PH_MIDDLES;
  return w->nb;
}

/* The middle of every cell with pixels besides its corners. */
static void queue_middles(refine_work *w)
{
  for (int q = 0; q < w->ncur; ++q) {
    const cell *k = &w->cur[q];
    if (k->xb - k->xa > 1 || k->yb - k->ya > 1) {
      int xm, ym;
      middle(k, &xm, &ym);
      queue(w, &w->g, xm, ym, &w->nb);
    }
  }
}

/* The cells whose middle is off their corners' interpolation halved (their new corners queued),
 * the others kept to be interpolated. */
static void split_cells(refine_work *w)
{
  const grid *g = &w->g;
  int nnext = 0;
  for (int q = 0; q < w->ncur; ++q) {
    const cell k = w->cur[q];
    const int wx = k.xb - k.xa, wy = k.yb - k.ya;
    if (wx <= 1 && wy <= 1)
      continue; /* every pixel is a corner */
    if (middle_error(w, g, &k) <= w->tolerance) {
      w->flat[w->nflat++] = k;
      continue;
    }
    int xm, ym;
    middle(&k, &xm, &ym);
    if (wx > 1) {
      queue(w, g, xm, k.ya, &w->nb);
      queue(w, g, xm, k.yb, &w->nb);
    }
    if (wy > 1) {
      queue(w, g, k.xa, ym, &w->nb);
      queue(w, g, k.xb, ym, &w->nb);
    }
    const int cx[3] = {k.xa, xm, k.xb}, cy[3] = {k.ya, ym, k.yb};
    for (int b = 0; b < (wy > 1 ? 2 : 1); ++b)
      for (int a = 0; a < (wx > 1 ? 2 : 1); ++a)
        w->next[nnext++] = (cell){cx[a], cy[b], wx > 1 ? cx[a + 1] : k.xb, wy > 1 ? cy[b + 1] : k.yb};
  }
  cell *t = w->cur;
  w->cur = w->next;
  w->next = t;
  w->ncur = nnext;
}

int refine_resume(refine_work *w, refine_counts *rc)
{
  absorb(w, rc);
  while (w->phase != PH_DONE) {
    if (w->phase == PH_MIDDLES) {
      if (w->ncur == 0) {
        w->phase = PH_DONE;
        break;
      }
      queue_middles(w);
      w->phase = PH_SPLIT;
    } else {
      split_cells(w);
      w->phase = PH_MIDDLES;
    }
    if (w->nb > 0)
      return w->nb;
  }
  return 0;
}

const int (*refine_batch(const refine_work *w))[2]
{
  return (const int(*)[2])w->xy;
}

float *refine_batch_rgba(refine_work *w)
{
  return w->out;
}

void refine_finish(refine_work *w, float *rgba, refine_counts *rc)
{
  for (int q = 0; q < w->nflat; ++q)
    interpolate(w, &w->g, &w->flat[q]);
  for (int y = w->y0; y < w->y1; ++y)
    for (int x = w->x0; x < w->x1; ++x) {
      const int i = at(&w->g, x, y);
      rc->interpolated += w->state[i] == PX_INTERPOLATED;
      memcpy(&rgba[4 * ((int64_t)y * w->W + x)], &w->px[4 * i], 4 * sizeof(float));
    }
}

void refine_tile(const pixel_caster *pc, int tile, int x0, int y0, int x1, int y1, int W, int H, float tolerance,
                 int stride, refine_work *w, float *rgba, cast_counts *c, refine_counts *rc)
{
  for (int nb = refine_begin(w, x0, y0, x1, y1, W, H, tolerance, stride); nb > 0; nb = refine_resume(w, rc))
    pc->cast(pc->self, tile, refine_batch(w), nb, refine_batch_rgba(w), c);
  refine_finish(w, rgba, rc);
}
