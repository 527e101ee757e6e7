/* Image-space refinement over ranks: the tiles of refine_tile, refined side by side in groups,
 * one cast and one exchange a round for all the pixels the group's tiles want next. */
#include "render/refine_ranks.h"

#include "render/refine.h"

#include "core/alloc.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

enum { GROUP = 256 }; /* tiles refined side by side: their states are held at once (27 KB each) */

typedef struct fragments {
  render_fragment *f;
  int64_t n, cap;
} fragments;

static int push(fragments *b, const render_fragment *x)
{
  if (b->n == b->cap) {
    const int64_t cap = b->cap ? 2 * b->cap : 1024;
    render_fragment *f = realloc(b->f, sizeof *f * (size_t)cap);
    if (!f)
      return 0;
    b->f = f;
    b->cap = cap;
  }
  b->f[b->n++] = *x;
  return 1;
}

/* What a group's round casts: tile i's batch of pixels is at off[i] in the round. */
typedef struct round_ctx {
  const sv_volume *v;
  const cast_ctx *cx;
  const sv_subimage *rects;
  const int *start, *count, *list;
  int bounds_rect[4];
} round_ctx;

/* Tile t's batch through each of this rank's blocks that its pixels meet. */
static int cast_batch(const round_ctx *r, int t, const int (*xy)[2], int nb, int off, fragments *out, cast_counts *c)
{
  const sv_volume *v = r->v;
  for (int p = 0; p < nb; ++p) {
    const int x = xy[p][0], y = xy[p][1];
    if (!in_rect(r->bounds_rect, x, y))
      continue;
    for (int q = r->start[t]; q < r->start[t] + r->count[t]; ++q) {
      const int b = r->list[q];
      const sv_subimage *u = &r->rects[b];
      if (x < u->x0 || x >= u->x0 + u->w || y < u->y0 || y >= u->y0 + u->h)
        continue;
      render_fragment f = {off + p, u->order, 0, {0, 0, 0, 0}};
      const sv_block *blk = &v->blocks[b];
      cast_block_pixel(r->cx, blk, r->cx->node_flags[b], &v->layout->sv[blk->supervoxel], x, y, f.rgba, &f.depth, c);
      if (f.depth < INFINITY && f.rgba[3] > 0 && !push(out, &f)) /* what sv_composite leaves out */
        return 0;
    }
  }
  return 1;
}

/* The group's batches cast (into *mine: this rank's fragments, every thread's appended). */
static sv_status cast_round(const round_ctx *r, int g0, int ng, refine_work *const *ws, const int *nb, const int *off,
                            fragments *mine, cast_counts *total)
{
  int64_t rays = 0, samples = 0, skipped = 0, terminated = 0;
  int failed = 0;
  mine->n = 0;
#pragma omp parallel reduction(+ : rays, samples, skipped, terminated) reduction(| : failed)
  {
    fragments local = {NULL, 0, 0};
    cast_counts c = {0, 0, 0, 0};
#pragma omp for schedule(dynamic, 1)
    for (int i = 0; i < ng; ++i)
      if (!failed && nb[i] > 0)
        failed = !cast_batch(r, g0 + i, refine_batch(ws[i]), nb[i], off[i], &local, &c);
#pragma omp critical(refine_ranks_append)
    for (int64_t k = 0; k < local.n && !failed; ++k)
      failed = !push(mine, &local.f[k]);
    free(local.f);
    rays += c.rays;
    samples += c.samples;
    skipped += c.skipped;
    terminated += c.terminated;
  }
  total->rays += rays;
  total->samples += samples;
  total->skipped += skipped;
  total->terminated += terminated;
  SV_CHECK(!failed, SV_ERR_NOMEM, "out of memory for the fragments of a refinement round");
  return SV_OK;
}

/* Tiles [g0, g0 + ng) refined to the end, round by round. */
static sv_status refine_group(const round_ctx *r, int g0, int ng, refine_work *const *ws, int *nb, int *off,
                              fragments *mine, float **out, int64_t *out_cap, render_exchange_fn ex, void *self,
                              float *rgba, cast_counts *total, refine_counts *refined)
{
  const cast_ctx *cx = r->cx;
  const int W = cx->view->width, H = cx->view->height, tile = REFINE_TILE;
  const int tx = (W + tile - 1) / tile, stride = cx->o->image_stride ? cx->o->image_stride : 4;
#pragma omp parallel for schedule(dynamic, 1)
  for (int i = 0; i < ng; ++i) {
    const int t = g0 + i, x0 = (t % tx) * tile, y0 = (t / tx) * tile;
    /* as cast_tiles: a tile a surface crosses is cast whole */
    const float tol = tile_has_hits(cx, x0, y0, x0 + tile, y0 + tile) ? 0 : cx->o->image_tolerance;
    nb[i] = refine_begin(ws[i], x0, y0, x0 + tile, y0 + tile, W, H, tol, stride);
  }
  for (;;) {
    int n = 0; /* the same on every rank: so are the decisions */
    for (int i = 0; i < ng; ++i) {
      off[i] = n;
      n += nb[i];
    }
    if (n == 0)
      break;
    sv_status st = SV_OK;
    if (4 * (int64_t)n > *out_cap) {
      float *o = realloc(*out, sizeof(float) * 4 * (size_t)n);
      st = o ? SV_OK : sv_error(SV_ERR_NOMEM, "out of memory for a refinement round of %d pixels", n);
      if (o) {
        *out = o;
        *out_cap = 4 * (int64_t)n;
      }
    }
    if (st == SV_OK)
      st = cast_round(r, g0, ng, ws, nb, off, mine, total);
    /* every rank hears the first failure, with its rank */
    const sv_status agreed = ex(self, st, st == SV_OK ? mine->f : NULL, st == SV_OK ? mine->n : 0, n, *out);
    SV_CALL(agreed != SV_OK ? agreed : st);
    int64_t cast = 0;
#pragma omp parallel for schedule(dynamic, 1) reduction(+ : cast)
    for (int i = 0; i < ng; ++i) {
      if (nb[i] == 0)
        continue;
      refine_counts rc = {0, 0};
      memcpy(refine_batch_rgba(ws[i]), *out + 4 * (int64_t)off[i], sizeof(float) * 4 * (size_t)nb[i]);
      nb[i] = refine_resume(ws[i], &rc);
      cast += rc.cast;
    }
    refined->cast += cast;
  }
  if (rgba)
    for (int i = 0; i < ng; ++i)
      refine_finish(ws[i], rgba, refined);
  return SV_OK;
}

sv_status refine_lockstep(const sv_volume *v, const cast_ctx *cx, const sv_subimage *rects, render_exchange_fn ex,
                          void *self, float *rgba, cast_counts *total, refine_counts *refined)
{
  *total = (cast_counts){0, 0, 0, 0};
  *refined = (refine_counts){0, 0};
  const int W = cx->view->width, H = cx->view->height, tile = REFINE_TILE;
  const int ntiles = ((W + tile - 1) / tile) * ((H + tile - 1) / tile), group = ntiles < GROUP ? ntiles : GROUP;
  round_ctx r = {v, cx, rects, NULL, NULL, NULL, {0, 0, 0, 0}};
  layout_rect(cx, r.bounds_rect);
  int *start = NULL, *count = NULL, *list = NULL, *nb = NULL, *off = NULL;
  refine_work **ws = NULL;
  sv_status st = tile_block_lists(v, rects, tile, W, H, &start, &count, &list);
  r.start = start;
  r.count = count;
  r.list = list;
  if (st == SV_OK)
    st = SV_CALLOC(ws, (size_t)group, "refinement work");
  for (int i = 0; st == SV_OK && i < group; ++i)
    st = refine_work_create(tile, &ws[i]);
  if (st == SV_OK)
    st = SV_ALLOC(nb, (size_t)group, "refinement batches");
  if (st == SV_OK)
    st = SV_ALLOC(off, (size_t)group, "refinement batches");
  fragments mine = {NULL, 0, 0};
  float *out = NULL;
  int64_t out_cap = 0;
  const sv_status agreed = ex(self, st, NULL, 0, 0, NULL); /* every rank set up, or none goes on */
  st = agreed != SV_OK ? agreed : st;
  for (int g0 = 0; st == SV_OK && g0 < ntiles; g0 += group)
    st = refine_group(&r, g0, ntiles - g0 < group ? ntiles - g0 : group, ws, nb, off, &mine, &out, &out_cap, ex, self,
                      rgba, total, refined);
  for (int i = 0; ws && i < group; ++i)
    refine_work_destroy(&ws[i]);
  free(ws);
  free(nb);
  free(off);
  free(mine.f);
  free(out);
  free(start);
  free(count);
  free(list);
  return st;
}
