/* Image-space refinement over ranks: the tiles of refine_tile, refined side by side in groups,
 * one cast and one exchange a round for all the pixels the group's tiles want next. */
#include "render/refine_ranks.h"

#include "render/refine.h"

#include "core/alloc.h"

#include <limits.h>
#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

enum { GROUP = 256 }; /* tiles refined side by side: their states are held at once (27 KB each) */

typedef struct fragments {
  render_fragment *f;
  int64_t n, cap;
} fragments;

/* n fragments x appended to b; 0 when out of memory. */
static int append(fragments *b, const render_fragment *x, int64_t n)
{
  if (b->n + n > b->cap) {
    int64_t cap = b->cap ? 2 * b->cap : 1024;
    while (cap < b->n + n)
      cap *= 2;
    render_fragment *f = realloc(b->f, sizeof *f * (size_t)cap);
    if (!f)
      return 0;
    b->f = f;
    b->cap = cap;
  }
  memcpy(b->f + b->n, x, sizeof *x * (size_t)n);
  b->n += n;
  return 1;
}

sv_status fragment_sort_reserve(fragment_sort *s, int64_t total, int n)
{
  SV_CHECK(total < INT_MAX, SV_ERR_RANGE, "%lld fragments in one refinement round (more than an int counts)",
           (long long)total);
  if (total + 1 > s->order_cap) {
    int *o = realloc(s->order, sizeof *o * (size_t)(total + 1));
    SV_CHECK(o, SV_ERR_NOMEM, "out of memory for %lld refinement fragments", (long long)total);
    s->order = o;
    s->order_cap = total + 1;
  }
  if (n + 1 > s->pixels_cap) {
    int *h = realloc(s->head, sizeof *h * (size_t)(n + 1));
    if (h)
      s->head = h;
    int *a = h ? realloc(s->at, sizeof *a * (size_t)(n + 1)) : NULL;
    if (a)
      s->at = a;
    SV_CHECK(h && a, SV_ERR_NOMEM, "out of memory for a refinement round of %d pixels", n);
    s->pixels_cap = n + 1;
  }
  return SV_OK;
}

void fragment_sort_free(fragment_sort *s)
{
  free(s->head);
  free(s->at);
  free(s->order);
  memset(s, 0, sizeof *s);
}

/* Pixel p's fragments (order[a, b)) front to back, as sv_composite does. */
static void composite_pixel(const render_fragment *all, int *order, int a, int b, float out[4])
{
  for (int i = a + 1; i < b; ++i) { /* insertion sort: a handful a pixel */
    const int x = order[i];
    int k = i;
    while (k > a && (all[order[k - 1]].depth > all[x].depth ||
                     (all[order[k - 1]].depth == all[x].depth && all[order[k - 1]].order > all[x].order))) {
      order[k] = order[k - 1];
      --k;
    }
    order[k] = x;
  }
  float c[4] = {0, 0, 0, 0};
  for (int i = a; i < b && c[3] < 1.0f; ++i) {
    const float w = 1.0f - c[3];
    for (int ch = 0; ch < 4; ++ch)
      c[ch] += w * all[order[i]].rgba[ch];
  }
  memcpy(out, c, sizeof c);
}

void fragments_composite(fragment_sort *s, const render_fragment *all, int64_t total, int n, float *out)
{
  memset(s->head, 0, sizeof *s->head * (size_t)(n + 1));
  for (int64_t i = 0; i < total; ++i) /* every rank's pixels are the round's (exchange_round checks n) */
    ++s->head[all[i].pixel + 1];
  for (int p = 0; p < n; ++p) {
    s->head[p + 1] += s->head[p];
    s->at[p] = s->head[p];
  }
  for (int64_t i = 0; i < total; ++i) /* in the given order: the sort decides, not the arrival */
    s->order[s->at[all[i].pixel]++] = (int)i;
#pragma omp parallel for schedule(static)
  for (int p = 0; p < n; ++p)
    composite_pixel(all, s->order, s->head[p], s->head[p + 1], &out[4 * (int64_t)p]);
}

/* What a group's round casts: tile i's batch of pixels is at off[i] in the round. */
typedef struct round_ctx {
  const sv_volume *v;
  const cast_ctx *cx;
  const sv_subimage *rects;
  const int *start, *count, *list;
  int bounds_rect[4];
  fragments *local; /* per thread */
  int nthreads;
} round_ctx;

/* Tile t's batch through each of this rank's blocks that its pixels meet. */
static int cast_batch(const round_ctx *r, int t, const int (*xy)[2], int nb, int off, fragments *out, cast_counts *c)
{
  const sv_volume *v = r->v;
  for (int p = 0; p < nb; ++p) {
    const int x = xy[p][0], y = xy[p][1];
    ray_steps ray;
    if (!in_rect(r->bounds_rect, x, y))
      continue;
    const int hit = ray_steps_init(r->cx, x, y, &ray); /* once a pixel, for all its blocks */
    for (int q = r->start[t]; q < r->start[t] + r->count[t]; ++q) {
      const int b = r->list[q];
      const sv_subimage *u = &r->rects[b];
      if (x < u->x0 || x >= u->x0 + u->w || y < u->y0 || y >= u->y0 + u->h)
        continue;
      render_fragment f = {off + p, u->order, 0, {0, 0, 0, 0}};
      const sv_block *blk = &v->blocks[b];
      cast_block_ray(r->cx, blk, r->cx->node_flags[b], &v->layout->sv[blk->supervoxel], x, y, hit ? &ray : NULL,
                     f.rgba, &f.depth, c);
      if (f.depth < INFINITY && f.rgba[3] > 0 && !append(out, &f, 1)) /* what sv_composite leaves out */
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
#pragma omp parallel num_threads(r->nthreads) reduction(+ : rays, samples, skipped, terminated) reduction(| : failed)
  {
    const int me = omp_get_thread_num();
    fragments *local = me < r->nthreads ? &r->local[me] : NULL; /* kept from round to round */
    cast_counts c = {0, 0, 0, 0};
    failed = !local;
    if (local)
      local->n = 0;
#pragma omp for schedule(dynamic, 1)
    for (int i = 0; i < ng; ++i)
      if (!failed && nb[i] > 0)
        failed = !cast_batch(r, g0 + i, refine_batch(ws[i]), nb[i], off[i], local, &c);
#pragma omp critical(refine_ranks_append)
    if (local && !failed)
      failed = !append(mine, local->f, local->n);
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
    int n = 0; /* the same on every rank: so are the decisions (the exchange checks) */
    for (int i = 0; i < ng; ++i) {
      off[i] = n;
      n += nb[i];
    }
    sv_status st = SV_OK;
    if (n > 0 && 4 * (int64_t)n > *out_cap) {
      float *o = realloc(*out, sizeof(float) * 4 * (size_t)n);
      st = o ? SV_OK : sv_error(SV_ERR_NOMEM, "out of memory for a refinement round of %d pixels", n);
      if (o) {
        *out = o;
        *out_cap = 4 * (int64_t)n;
      }
    }
    if (st == SV_OK && n > 0)
      st = cast_round(r, g0, ng, ws, nb, off, mine, total);
    /* every rank hears the first failure, with its rank; a group's last round (n 0) is exchanged
     * too, so that all leave it together */
    const sv_status agreed = ex(self, st, st == SV_OK && n > 0 ? mine->f : NULL, st == SV_OK && n > 0 ? mine->n : 0,
                                n, *out);
    SV_CALL(agreed != SV_OK ? agreed : st);
    if (n == 0)
      break;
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
  round_ctx r = {v, cx, rects, NULL, NULL, NULL, {0, 0, 0, 0}, NULL, omp_get_max_threads()};
  layout_rect(cx, r.bounds_rect);
  int *start = NULL, *count = NULL, *list = NULL, *nb = NULL, *off = NULL;
  refine_work **ws = NULL;
  sv_status st = tile_block_lists(v, rects, tile, W, H, &start, &count, &list);
  r.start = start;
  r.count = count;
  r.list = list;
  if (st == SV_OK)
    st = SV_CALLOC(r.local, (size_t)r.nthreads, "per-thread fragments");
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
  for (int t = 0; r.local && t < r.nthreads; ++t)
    free(r.local[t].f);
  free(r.local);
  free(mine.f);
  free(out);
  free(start);
  free(count);
  free(list);
  return st;
}
