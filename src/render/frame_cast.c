/* Whole frames: per screen tile, each pixel's ray through the supervoxels it meets, front to back
 * (a walk over the grid of supervoxels, or the boxes whose rectangles hold it, sorted), every
 * pixel or refined in image space (refine.c). */
#include "render/refine.h"

#include "core/alloc.h"

#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct segment {
  double t0, t1;
  int block;
} segment;

/* What casting a pixel of a tile needs (render_tiles): per tile the blocks whose rectangles meet
 * it or the row and column after it (refinement casts those as corners), and a thread's room
 * for the segments of one ray. */
typedef struct tiles_caster {
  const sv_volume *v;
  const cast_ctx *cx;
  const sv_subimage *rects;
  const int *start, *count, *list;
  const int *bounds_rect;
  segment *seg;
} tiles_caster;

/* Each pixel's ray through the supervoxels whose rectangles hold it, sorted by where it enters
 * them: no sub-image memory, and early termination across supervoxels. */
static void tiles_batch(const void *self, int t, const int (*xy)[2], int np, float *rgba, cast_counts *c)
{
  const tiles_caster *tc = self;
  const cast_ctx *cx = tc->cx;
  const sv_volume *v = tc->v;
  segment *seg = tc->seg;
  for (int p = 0; p < np; ++p) {
    const int x = xy[p][0], y = xy[p][1];
    ray_steps r;
    const int hit = in_rect(tc->bounds_rect, x, y) && ray_steps_init(cx, x, y, &r);
    int ns = 0;
    for (int q = tc->start[t]; hit && q < tc->start[t] + tc->count[t]; ++q) {
      const int b = tc->list[q];
      const sv_subimage *u = &tc->rects[b];
      if (x < u->x0 || x >= u->x0 + u->w || y < u->y0 || y >= u->y0 + u->h)
        continue;
      double t0, t1;
      if (!ray_segment(cx, &v->layout->sv[v->blocks[b].supervoxel], &r, &t0, &t1))
        continue;
      int k = ns++; /* insertion sort by entry; disjoint boxes, so ties do not overlap */
      while (k > 0 && seg[k - 1].t0 > t0) {
        seg[k] = seg[k - 1];
        --k;
      }
      seg[k] = (segment){t0, t1, b};
    }
    float T = 1, C[3] = {0, 0, 0};
    const sv_scene_hit *h = NULL;
    const int nh = hit ? pixel_hits(cx, x, y, &h, NULL) : 0;
    int kh = 0, done = 0; /* hits before kh are composited */
    for (int k = 0; k < ns && !done; ++k) {
      const sv_block *blk = &v->blocks[seg[k].block];
      int a = kh, b;
      while (a < nh && h[a].t < seg[k].t0) /* between drawn supervoxels */
        ++a;
      done = a > kh && composite_hits(cx, h + kh, a - kh, &T, C);
      for (b = a; b < nh && h[b].t < seg[k].t1; ++b)
        ;
      kh = b;
      if (!done)
        done = b > a ? march_hits(cx, blk, cx->node_flags[seg[k].block], &v->layout->sv[blk->supervoxel], &r,
                                  seg[k].t0, seg[k].t1, h + a, b - a, &T, C, c)
                     : march_segment(cx, blk, cx->node_flags[seg[k].block], &v->layout->sv[blk->supervoxel], &r,
                                     seg[k].t0, seg[k].t1, &T, C, c);
    }
    if (!done && nh > kh)
      composite_hits(cx, h + kh, nh - kh, &T, C);
    put_pixel(&rgba[4 * p], C, T);
  }
}

int tile_has_hits(const cast_ctx *cx, int x0, int y0, int x1, int y1)
{
  for (int y = y0; cx->hits && y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      const sv_scene_hit *h;
      if (pixel_hits(cx, x, y, &h, NULL))
        return 1;
    }
  return 0;
}

/* The tiles of the image, shared among the threads of the enclosing parallel region (an
 * orphaned omp for, so every thread must reach it: ws NULL, a thread that could not allocate,
 * takes none); each thread's counts added to its sums[6] (rays, samples, skipped, terminated,
 * pixels cast, pixels interpolated). */
static void cast_tiles(const cast_ctx *cx, const pixel_caster *pc, refine_work *ws, int tile, int W, int H,
                       const sv_render_options *o, float *rgba, int64_t sums[6])
{
  const int tx = (W + tile - 1) / tile, ntiles = tx * ((H + tile - 1) / tile);
#pragma omp for schedule(dynamic, 1)
  for (int t = 0; t < ntiles; ++t) {
    if (!ws)
      continue;
    cast_counts c = {0, 0, 0, 0};
    refine_counts rc = {0, 0};
    const int x0 = (t % tx) * tile, y0 = (t / tx) * tile;
    /* a tile a surface crosses is cast whole: interpolation would lose a surface thinner than the grid */
    const float tol = o->image_tolerance > 0 && tile_has_hits(cx, x0, y0, x0 + tile, y0 + tile) ? 0 : o->image_tolerance;
    refine_tile(pc, t, x0, y0, x0 + tile, y0 + tile, W, H, tol, o->image_stride ? o->image_stride : 4, ws, rgba, &c,
                &rc);
    const int64_t add[6] = {c.rays, c.samples, c.skipped, c.terminated, rc.cast, rc.interpolated};
    for (int k = 0; k < 6; ++k)
      sums[k] += add[k];
  }
}

sv_status tile_block_lists(const sv_volume *v, const sv_subimage *rects, int tile, int W, int H, int **start_out,
                           int **count_out, int **list_out)
{
  const int tx = (W + tile - 1) / tile, ty = (H + tile - 1) / tile, ntiles = tx * ty;
  int *count = NULL, *start = NULL, *list = NULL;
  sv_status st = SV_CALLOC(count, (size_t)ntiles + 1, "tile counts");
  if (st == SV_OK)
    st = SV_CALLOC(start, (size_t)ntiles + 1, "tile starts");
  for (int pass = 0; st == SV_OK && pass < 2; ++pass) {
    for (int b = 0; b < v->nblocks; ++b) {
      const sv_subimage *u = &rects[b];
      if (u->w <= 0)
        continue;
      /* a tile also casts the first column and row after it: the rectangle one pixel wider
       * towards the top left */
      const int ja = u->y0 > 0 ? (u->y0 - 1) / tile : 0, ia = u->x0 > 0 ? (u->x0 - 1) / tile : 0;
      for (int j = ja; j <= (u->y0 + u->h - 1) / tile; ++j)
        for (int i = ia; i <= (u->x0 + u->w - 1) / tile; ++i) {
          if (pass == 0)
            ++count[j * tx + i];
          else
            list[start[j * tx + i] + count[j * tx + i]++] = b;
        }
    }
    if (pass == 0) {
      int64_t sum = 0;
      for (int t = 0; t < ntiles; ++t)
        sum += count[t];
      if (sum >= INT_MAX) {
        st = sv_error(SV_ERR_RANGE, "%lld supervoxel-tile pairs; render with fewer supervoxels or a smaller image",
                      (long long)sum);
        break;
      }
      for (int t = 0; t < ntiles; ++t)
        start[t + 1] = start[t] + count[t];
      st = SV_ALLOC(list, (size_t)start[ntiles] + 1, "tile lists");
      if (st == SV_OK)
        memset(count, 0, sizeof *count * (size_t)ntiles);
    }
  }
  if (st != SV_OK) {
    free(count);
    free(start);
    free(list);
    count = start = list = NULL;
  }
  *start_out = start;
  *count_out = count;
  *list_out = list;
  return st;
}

/* Per screen tile (an OpenMP work item), its pixels refined or all cast (refine_tile). */
sv_status render_tiles(const sv_volume *v, const cast_ctx *cx, const sv_subimage *rects, int tile, float *rgba,
                              cast_counts *total, refine_counts *refined)
{
  const int W = cx->view->width, H = cx->view->height;
  const int ntiles = ((W + tile - 1) / tile) * ((H + tile - 1) / tile);
  int *count = NULL, *start = NULL, *list = NULL;
  sv_status st = tile_block_lists(v, rects, tile, W, H, &start, &count, &list);
  int bounds_rect[4];
  layout_rect(cx, bounds_rect);
  int maxlist = 1;
  for (int t = 0; st == SV_OK && t < ntiles; ++t)
    maxlist = count[t] > maxlist ? count[t] : maxlist;
  int64_t sums[6] = {0, 0, 0, 0, 0, 0};
  int failed = 0;
  if (st == SV_OK) {
#pragma omp parallel reduction(+ : sums[:6]) reduction(| : failed)
    {
      tiles_caster tc = {v, cx, rects, start, count, list, bounds_rect, malloc(sizeof(segment) * (size_t)maxlist)};
      const pixel_caster pc = {tiles_batch, &tc};
      refine_work *ws = NULL;
      failed = tc.seg == NULL || refine_work_create(tile, &ws) != SV_OK;
      cast_tiles(cx, &pc, failed ? NULL : ws, tile, W, H, cx->o, rgba, sums);
      refine_work_destroy(&ws);
      free(tc.seg);
    }
  }
  free(count);
  free(start);
  free(list);
  SV_CALL(st);
  SV_CHECK(!failed, SV_ERR_NOMEM, "out of memory for ray segments");
  *total = (cast_counts){sums[0], sums[1], sums[2], sums[3]};
  *refined = (refine_counts){sums[4], sums[5]};
  return SV_OK;
}

/* A ray walking the grid of supervoxels. */
typedef struct walker {
  ray_steps r;
  double t, tb, tnext[3];
  int cell[3], stepd[3], x, y, live;
  float T, C[3];
  const sv_scene_hit *h; /* the pixel's surface hits, those before kh composited */
  int nh, kh;
} walker;

/* What casting a pixel needs on one lattice of supervoxels (render_grid). */
typedef struct grid_caster {
  const sv_volume *v;
  const cast_ctx *cx;
  const double *const *planes; /* per axis: plane i is the low face of the i-th supervoxel */
  const int *block;            /* per supervoxel: its drawn block, or -1 */
  const int *bounds_rect;
} grid_caster;

/* Each ray walks the grid of supervoxels in order (Amanatides and Woo's traversal over the
 * planes between them), so it meets only the boxes it crosses, already sorted, with no box
 * test for the others. The rays of a batch advance as a wavefront: every ray crosses one
 * supervoxel per round, so neighbouring rays read the same block while it is in cache. */
static void grid_batch(const void *self, int tile, const int (*xy)[2], int np, float *rgba, cast_counts *c)
{
  (void)tile;
  const grid_caster *gc = self;
  const cast_ctx *cx = gc->cx;
  const sv_layout *l = gc->v->layout;
  const int *n = l->counts;
  const double *const *planes = gc->planes;
  enum { BATCH = 256 };
  walker w[BATCH];
  for (int p0 = 0; p0 < np; p0 += BATCH) {
    const int nb = np - p0 < BATCH ? np - p0 : BATCH;
    int live = 0;
    for (int p = 0; p < nb; ++p) {
      walker *r = &w[p];
      r->x = xy[p0 + p][0];
      r->y = xy[p0 + p][1];
      r->T = 1;
      r->C[0] = r->C[1] = r->C[2] = 0;
      r->live = 0;
      r->nh = r->kh = 0;
      if (!in_rect(gc->bounds_rect, r->x, r->y) || !ray_steps_init(cx, r->x, r->y, &r->r))
        continue;
      r->nh = pixel_hits(cx, r->x, r->y, &r->h, NULL);
      const double *o = r->r.o, *d = r->r.d;
      r->t = r->r.t0;
      r->tb = r->r.t1;
      /* the supervoxel holding the entry point (the one above a plane the ray lies in) */
      for (int k = 0; k < 3; ++k) {
        const double q = d[k] == 0 ? o[k] : o[k] + r->t * d[k];
        int i = 0;
        while (i + 1 < n[k] && planes[k][i + 1] <= q)
          ++i;
        if (d[k] < 0)
          while (i > 0 && planes[k][i] >= q) /* entering from above a plane: the box below it */
            --i;
        r->cell[k] = i;
        r->stepd[k] = d[k] > 0 ? 1 : d[k] < 0 ? -1 : 0;
        r->tnext[k] = r->stepd[k] > 0   ? (planes[k][i + 1] - o[k]) * r->r.inv_d[k]
                      : r->stepd[k] < 0 ? (planes[k][i] - o[k]) * r->r.inv_d[k]
                                        : INFINITY;
      }
      r->live = r->t < r->tb;
      live += r->live;
    }
    while (live > 0)
      for (int p = 0; p < nb; ++p) {
        walker *r = &w[p];
        if (!r->live)
          continue;
        const int k = r->tnext[0] <= r->tnext[1] && r->tnext[0] <= r->tnext[2] ? 0 : r->tnext[1] <= r->tnext[2] ? 1 : 2;
        const double t_end = r->tnext[k] < r->tb ? r->tnext[k] : r->tb;
        const int b = gc->block[r->cell[0] + n[0] * (r->cell[1] + n[1] * r->cell[2])];
        int stop = 0, e = r->kh; /* stop: opaque enough */
        while (e < r->nh && r->h[e].t < t_end) /* the surface hits in this supervoxel */
          ++e;
        if (b >= 0 && t_end > r->t) {
          const sv_block *blk = &gc->v->blocks[b];
          stop = e > r->kh ? march_hits(cx, blk, cx->node_flags[b], &l->sv[blk->supervoxel], &r->r, r->t, t_end,
                                        r->h + r->kh, e - r->kh, &r->T, r->C, c)
                           : march_segment(cx, blk, cx->node_flags[b], &l->sv[blk->supervoxel], &r->r, r->t, t_end,
                                           &r->T, r->C, c);
        } else if (e > r->kh) {
          stop = composite_hits(cx, r->h + r->kh, e - r->kh, &r->T, r->C);
        }
        r->kh = e;
        int done = stop;
        if (!done && r->tnext[k] < r->tb) {
          r->t = r->tnext[k];
          r->cell[k] += r->stepd[k];
          done = r->cell[k] < 0 || r->cell[k] >= n[k];
          if (!done)
            r->tnext[k] = (planes[k][r->cell[k] + (r->stepd[k] > 0)] - r->r.o[k]) * r->r.inv_d[k];
        } else {
          done = 1;
        }
        if (done) {
          if (!stop && r->nh > r->kh) /* leaving the bounds: what lies on their far faces */
            composite_hits(cx, r->h + r->kh, r->nh - r->kh, &r->T, r->C);
          r->live = 0;
          --live;
        }
      }
    for (int p = 0; p < nb; ++p)
      put_pixel(&rgba[4 * (p0 + p)], w[p].C, w[p].T);
  }
}

/* One lattice of supervoxels (a uniform layout): small square tiles, so neighbouring rays read
 * the same samples, which then stay in cache; each refined or all cast (refine_tile). */
sv_status render_grid(const sv_volume *v, const cast_ctx *cx, const sv_subimage *rects, float *rgba,
                             cast_counts *total, refine_counts *refined)
{
  const sv_layout *l = v->layout;
  const int *n = l->counts;
  double *planes[3] = {NULL, NULL, NULL};
  int *block = NULL;
  sv_status st = SV_OK;
  for (int d = 0; d < 3 && st == SV_OK; ++d)
    st = SV_ALLOC(planes[d], (size_t)n[d] + 1, "supervoxel planes");
  if (st == SV_OK)
    st = SV_ALLOC(block, (size_t)l->n, "supervoxel blocks");
  if (st != SV_OK) {
    for (int d = 0; d < 3; ++d)
      free(planes[d]);
    return st;
  }
  for (int d = 0; d < 3; ++d) /* plane i is the low face of the i-th supervoxel along d */
    for (int i = 0; i <= n[d]; ++i) {
      const int idx[3] = {d == 0 ? (i < n[0] ? i : n[0] - 1) : 0, d == 1 ? (i < n[1] ? i : n[1] - 1) : 0,
                          d == 2 ? (i < n[2] ? i : n[2] - 1) : 0};
      const sv_supervoxel *s = &l->sv[idx[0] + n[0] * (idx[1] + n[1] * idx[2])];
      planes[d][i] = i < n[d] ? s->lo[d] : s->hi[d];
    }
  for (int i = 0; i < l->n; ++i)
    block[i] = -1;
  for (int b = 0; b < v->nblocks; ++b)
    if (rects[b].w > 0) /* drawn: not transparent, not off screen */
      block[v->blocks[b].supervoxel] = b;
  const int W = cx->view->width, H = cx->view->height;
  int bounds_rect[4];
  layout_rect(cx, bounds_rect);
  int64_t sums[6] = {0, 0, 0, 0, 0, 0};
  int failed = 0;
#pragma omp parallel reduction(+ : sums[:6]) reduction(| : failed)
  {
    const grid_caster gc = {v, cx, (const double *const *)planes, block, bounds_rect};
    const pixel_caster pc = {grid_batch, &gc};
    refine_work *ws = NULL;
    failed = refine_work_create(REFINE_TILE, &ws) != SV_OK;
    cast_tiles(cx, &pc, failed ? NULL : ws, REFINE_TILE, W, H, cx->o, rgba, sums);
    refine_work_destroy(&ws);
  }
  for (int d = 0; d < 3; ++d)
    free(planes[d]);
  free(block);
  SV_CHECK(!failed, SV_ERR_NOMEM, "out of memory for refinement work");
  *total = (cast_counts){sums[0], sums[1], sums[2], sums[3]};
  *refined = (refine_counts){sums[4], sums[5]};
  return SV_OK;
}

