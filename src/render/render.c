/* Rendering a volume: screen rectangles, work items over (supervoxel, tile), compositing. */
#include "render/refine.h"

#include "core/alloc.h"
#include "supervox/log.h"

#include <float.h>
#include <limits.h>
#include <math.h>
#include <string.h>

void sv_render_options_init(sv_render_options *o)
{
  o->step = 0;
  o->termination = 1e-3f;
  o->cull = 1;
  o->skip = 1;
  o->adaptive = 1;
  o->tile = 32;
  o->shade = 0;
  o->subimages = 0;
  o->jitter = 0;
  o->image_tolerance = 0;
  o->image_stride = 0;
  o->preintegrate = 0;
  o->ambient = 0.25f;
  o->diffuse = 0.75f;
  o->specular = 0.2f;
  o->shininess = 20.0f;
}

/* The pixels a box can cover: the bounding rectangle of its projected corners, one pixel wider;
 * the whole image when a corner is at or behind the eye (perspective). 0 when off screen. */
static int screen_rect(const sv_view *v, const double lo[3], const double hi[3], int r[4])
{
  double xmin = INFINITY, xmax = -INFINITY, ymin = INFINITY, ymax = -INFINITY;
  for (int c = 0; c < 8; ++c) {
    const double p[3] = {(c & 1) ? hi[0] : lo[0], (c & 2) ? hi[1] : lo[1], (c & 4) ? hi[2] : lo[2]};
    double q[3];
    for (int k = 0; k < 3; ++k)
      q[k] = p[k] - v->eye[k];
    const double z = q[0] * v->fwd[0] + q[1] * v->fwd[1] + q[2] * v->fwd[2];
    const double sx = q[0] * v->right[0] + q[1] * v->right[1] + q[2] * v->right[2];
    const double sy = q[0] * v->up[0] + q[1] * v->up[1] + q[2] * v->up[2];
    double nx = sx / v->half_w, ny = sy / v->half_h;
    if (!v->ortho) {
      if (!(z > 1e-9 * (fabs(sx) + fabs(sy)))) {
        r[0] = 0, r[1] = 0, r[2] = v->width, r[3] = v->height;
        return 1;
      }
      nx /= z;
      ny /= z;
    }
    const double px = 0.5 * (nx + 1.0) * v->width, py = 0.5 * (1.0 - ny) * v->height;
    xmin = fmin(xmin, px);
    xmax = fmax(xmax, px);
    ymin = fmin(ymin, py);
    ymax = fmax(ymax, py);
  }
  r[0] = (int)fmax(0, fmin(v->width, floor(xmin) - 1));
  r[1] = (int)fmax(0, fmin(v->height, floor(ymin) - 1));
  r[2] = (int)fmax(0, fmin(v->width, ceil(xmax) + 1));
  r[3] = (int)fmax(0, fmin(v->height, ceil(ymax) + 1));
  return r[2] > r[0] && r[3] > r[1];
}

/* The pixels whose rays can meet the layout's bounds: a ray outside them costs its set-up and a
 * box test for nothing (a third of the pixels of a typical view). The whole image without culling. */
static void layout_rect(const cast_ctx *cx, int r[4])
{
  r[0] = 0, r[1] = 0, r[2] = cx->view->width, r[3] = cx->view->height;
  if (cx->o->cull)
    (void)screen_rect(cx->view, cx->lo, cx->hi, r); /* off screen: an empty rectangle */
}

static inline int in_rect(const int r[4], int x, int y)
{
  return x >= r[0] && x < r[2] && y >= r[1] && y < r[3];
}

typedef struct work {
  int sub, x0, y0, x1, y1;
} work;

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
    for (int k = 0; k < ns; ++k) {
      const sv_block *blk = &v->blocks[seg[k].block];
      if (march_segment(cx, blk, cx->node_flags[seg[k].block], &v->layout->sv[blk->supervoxel], &r, seg[k].t0,
                        seg[k].t1, &T, C, c))
        break;
    }
    put_pixel(&rgba[4 * p], C, T);
  }
}

/* The tiles of the image, shared among the threads of the enclosing parallel region (an
 * orphaned omp for, so every thread must reach it: ws NULL, a thread that could not allocate,
 * takes none); each thread's counts added to its sums[6] (rays, samples, skipped, terminated,
 * pixels cast, pixels interpolated). */
static void cast_tiles(const pixel_caster *pc, refine_work *ws, int tile, int W, int H, const sv_render_options *o,
                       float *rgba, int64_t sums[6])
{
  const int tx = (W + tile - 1) / tile, ntiles = tx * ((H + tile - 1) / tile);
#pragma omp for schedule(dynamic, 1)
  for (int t = 0; t < ntiles; ++t) {
    if (!ws)
      continue;
    cast_counts c = {0, 0, 0, 0};
    refine_counts rc = {0, 0};
    const int x0 = (t % tx) * tile, y0 = (t / tx) * tile;
    refine_tile(pc, t, x0, y0, x0 + tile, y0 + tile, W, H, o->image_tolerance, o->image_stride ? o->image_stride : 4, ws,
                rgba, &c, &rc);
    const int64_t add[6] = {c.rays, c.samples, c.skipped, c.terminated, rc.cast, rc.interpolated};
    for (int k = 0; k < 6; ++k)
      sums[k] += add[k];
  }
}

/* Per screen tile (an OpenMP work item), its pixels refined or all cast (refine_tile). */
static sv_status render_tiles(const sv_volume *v, const cast_ctx *cx, const sv_subimage *rects, int tile, float *rgba,
                              cast_counts *total, refine_counts *refined)
{
  const int W = cx->view->width, H = cx->view->height;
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
      cast_tiles(&pc, failed ? NULL : ws, tile, W, H, cx->o, rgba, sums);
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
      if (!in_rect(gc->bounds_rect, r->x, r->y) || !ray_steps_init(cx, r->x, r->y, &r->r))
        continue;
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
        int done = 0;
        if (b >= 0 && t_end > r->t) {
          const sv_block *blk = &gc->v->blocks[b];
          done = march_segment(cx, blk, cx->node_flags[b], &l->sv[blk->supervoxel], &r->r, r->t, t_end, &r->T, r->C,
                               c);
        }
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
static sv_status render_grid(const sv_volume *v, const cast_ctx *cx, const sv_subimage *rects, float *rgba,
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
  enum { TILE = 16 };
#pragma omp parallel reduction(+ : sums[:6]) reduction(| : failed)
  {
    const grid_caster gc = {v, cx, (const double *const *)planes, block, bounds_rect};
    const pixel_caster pc = {grid_batch, &gc};
    refine_work *ws = NULL;
    failed = refine_work_create(TILE, &ws) != SV_OK;
    cast_tiles(&pc, failed ? NULL : ws, TILE, W, H, cx->o, rgba, sums);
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

static cast_ctx ctx_of(const sv_view *view, const sv_transfer *tf, const sv_opacity_table *table,
                       const sv_render_options *o, double step, const sv_layout *l, int (*closed)[3],
                       double (*inv_spacing)[3], const float *step_lut, uint8_t **flags, const double *pre_lut,
                       const float *tau_lut)
{
  cast_ctx cx = {view, tf, table, o, step, 1.0 / step, {l->bounds[0], l->bounds[2], l->bounds[4]},
                 {l->bounds[1], l->bounds[3], l->bounds[5]}, (const int(*)[3])closed,
                 (const double(*)[3])inv_spacing, l->uniform && l->n > 0, {0, 0, 0}, {0, 0, 0},
                 (float)((tf->lut_n - 1) / (tf->lut_hi - tf->lut_lo)), step_lut, flags, pre_lut, tau_lut};
  for (int k = 0; cx.uniform && k < 3; ++k) {
    cx.origin[k] = l->sv[0].origin[k];
    cx.inv_lattice[k] = inv_spacing[0][k];
  }
  return cx;
}

/* What one frame needs before any ray: the view, the step, the tables, per-block node flags,
 * per-supervoxel faces and spacings, and each block's screen rectangle (w 0: not drawn). */
typedef struct frame {
  sv_view view;
  double step;
  sv_opacity_table *table;
  float *step_lut;
  double *pre_lut; /* o->preintegrate: pre_lut_of */
  float *tau_lut;
  int (*closed)[3];
  double (*inv_spacing)[3];
  uint8_t **flags;
  sv_subimage *rects; /* per block */
  int64_t pixels;     /* in all rectangles */
  int drawn;
  sv_render_stats stats;
} frame;

static void frame_free(const sv_volume *v, frame *f)
{
  free(f->rects);
  free(f->closed);
  free(f->step_lut);
  free(f->pre_lut);
  free(f->tau_lut);
  free(f->inv_spacing);
  for (int b = 0; f->flags && b < v->nblocks; ++b)
    free(f->flags[b]);
  free(f->flags);
  sv_opacity_table_destroy(&f->table);
  memset(f, 0, sizeof *f);
}

static sv_status frame_setup(const sv_volume *v, const sv_transfer *tf, const sv_camera *cam, const sv_render_options *o,
                             frame *f)
{
  memset(f, 0, sizeof *f);
  SV_CALL(sv_camera_check(cam));
  SV_CHECK(o->step >= 0 && isfinite(o->step) && o->tile >= 1 && o->tile <= 256 && o->termination >= 0 &&
               o->termination < 1,
           SV_ERR_ARG, "render options: step %g, tile %d, termination %g", o->step, o->tile, (double)o->termination);
  SV_CHECK(o->image_tolerance >= 0 && o->image_tolerance <= 1, SV_ERR_ARG,
           "render options: image tolerance %g is not in [0, 1]", (double)o->image_tolerance);
  SV_CHECK(o->image_stride == 0 || o->image_stride == 2 || o->image_stride == 4 || o->image_stride == 8 ||
               o->image_stride == 16,
           SV_ERR_ARG, "render options: image stride %d is not 2, 4, 8 or 16 (0: 4)", o->image_stride);
  SV_CHECK(!o->shade || v->gradients, SV_ERR_ARG, "shading needs the volume's gradients (resample with --gradients)");
  SV_CHECK(!o->shade || (o->ambient >= 0 && o->diffuse >= 0 && o->specular >= 0 && o->shininess >= 0), SV_ERR_ARG,
           "negative shading coefficients");
  sv_view_init(cam, &f->view);
  const sv_layout *l = v->layout;
  double step = o->step;
  /* the finest spacing of the whole layout, not of this rank's blocks: every rank takes the
   * same steps */
  double finest = INFINITY;
  for (int i = 0; i < l->n; ++i)
    for (int k = 0; k < 3; ++k)
      finest = fmin(finest, l->sv[i].spacing[k]);
  if (step == 0)
    step = finest; /* as accurate as half of it here (docs/benchmarks.md), at half the cost */
  /* a bound on steps per ray, so an absurd step is an error and not a render that never ends */
  const double *lb = l->bounds;
  const double diag = sqrt((lb[1] - lb[0]) * (lb[1] - lb[0]) + (lb[3] - lb[2]) * (lb[3] - lb[2]) +
                           (lb[5] - lb[4]) * (lb[5] - lb[4]));
  SV_CHECK(!(step < 1e-3 * finest) && !(step < 1e-6 * diag), SV_ERR_ARG,
           "ray step %g is below a thousandth of the sample spacing %g (or a millionth of the diagonal)", step, finest);
  /* Steps are counted from the eye in int64 and placed in double: an eye beyond a billion
   * diagonals would need steps no integer holds, at positions no double resolves. */
  double far = 0;
  for (int k = 0; k < 3; ++k)
    far = fmax(far, fabs(cam->eye[k] - 0.5 * (lb[2 * k] + lb[2 * k + 1])));
  SV_CHECK(!(far > 1e9 * fmax(diag, finest)), SV_ERR_ARG,
           "the eye is %.3g times the volume's diagonal (%g) away from it; more than 1e9 is beyond what rays can "
           "resolve",
           far / fmax(diag, finest), diag);
  f->step = step;
  const double vlo = isnan(v->range[0]) ? 0 : v->range[0], vhi = isnan(v->range[1]) ? 1 : v->range[1];
  sv_status st = sv_transfer_opacity_table(tf, vlo, vhi, &f->table);
  if (st == SV_OK)
    st = SV_CALLOC(f->rects, (size_t)(v->nblocks ? v->nblocks : 1), "sub-images");
  if (st == SV_OK)
    st = SV_CALLOC(f->flags, (size_t)(v->nblocks ? v->nblocks : 1), "node flags");
  /* pre-integrated steps go from sample to sample: no one long step through a homogeneous node */
  sv_render_options flag_opts = *o;
  flag_opts.adaptive = o->adaptive && !o->preintegrate;
  for (int b = 0; st == SV_OK && b < v->nblocks; ++b)
    st = node_flags_of(v->blocks[b].tree, f->table, &flag_opts, &f->flags[b]);
  if (st == SV_OK)
    st = SV_ALLOC(f->step_lut, 4 * (size_t)tf->lut_n, "a step table");
  for (int i = 0; st == SV_OK && i < tf->lut_n; ++i) {
    for (int k = 0; k < 3; ++k)
      f->step_lut[4 * i + k] = tf->lut[4 * i + k];
    f->step_lut[4 * i + 3] = (float)-expm1(-(double)tf->lut[4 * i + 3] * step);
  }
  /* not where the table spans more than a float holds (the marcher works in halves there) */
  if (st == SV_OK && o->preintegrate && !(tf->lut_hi - tf->lut_lo > FLT_MAX))
    st = pre_lut_of(tf, &f->pre_lut, &f->tau_lut);
  if (st == SV_OK)
    st = SV_ALLOC(f->inv_spacing, (size_t)l->n, "supervoxel spacings");
  for (int i = 0; st == SV_OK && i < l->n; ++i)
    for (int k = 0; k < 3; ++k)
      f->inv_spacing[i][k] = 1.0 / l->sv[i].spacing[k];
  if (st == SV_OK)
    st = SV_ALLOC(f->closed, (size_t)l->n, "supervoxel faces");
  for (int i = 0; st == SV_OK && i < l->n; ++i)
    for (int k = 0; k < 3; ++k) {
      /* a ray in the plane of an upper face belongs to the box above it; with no box above
       * (the layout's top, or an exposed face of user boxes) the face is the box's own */
      f->closed[i][k] = l->sv[i].hi[k] >= l->bounds[2 * k + 1];
      for (int j = 0; !l->uniform && !f->closed[i][k] && j <= l->n; ++j) {
        if (j == l->n) {
          f->closed[i][k] = 1;
          break;
        }
        const sv_supervoxel *a = &l->sv[i], *c = &l->sv[j];
        int touches = j != i && c->lo[k] == a->hi[k];
        for (int e = 0; e < 3 && touches; ++e)
          if (e != k)
            touches = c->lo[e] < a->hi[e] && c->hi[e] > a->lo[e];
        if (touches)
          break;
      }
    }
  for (int b = 0; st == SV_OK && b < v->nblocks; ++b) {
    const sv_block *blk = &v->blocks[b];
    const sv_supervoxel *s = &l->sv[blk->supervoxel];
    int r[4] = {0, 0, cam->width, cam->height};
    if (!blk->active || (blk->tree && o->skip && sv_bono_transparent(blk->tree, 0, f->table))) {
      ++f->stats.supervoxels_transparent;
      continue;
    }
    if (o->cull && !screen_rect(&f->view, s->lo, s->hi, r)) {
      ++f->stats.supervoxels_offscreen;
      continue;
    }
    ++f->stats.supervoxels_drawn;
    ++f->drawn;
    f->rects[b] = (sv_subimage){r[0], r[1], r[2] - r[0], r[3] - r[1], NULL, NULL, blk->supervoxel};
    f->pixels += (int64_t)f->rects[b].w * f->rects[b].h;
  }
  if (st != SV_OK)
    frame_free(v, f);
  return st;
}

static cast_ctx frame_ctx(const frame *f, const sv_volume *v, const sv_transfer *tf, const sv_render_options *o)
{
  return ctx_of(&f->view, tf, f->table, o, f->step, v->layout, f->closed, f->inv_spacing, f->step_lut, f->flags,
                f->pre_lut, f->tau_lut);
}

/* Every drawn block cast into its sub-image, tiles of o->tile pixels as OpenMP work items. The
 * sub-images and their pixels are one allocation. */
static sv_status cast_subimages(const sv_volume *v, const sv_transfer *tf, const sv_render_options *o, const frame *f,
                                sv_subimage **out, int *nout, sv_render_stats *st0)
{
  *out = NULL;
  *nout = 0;
  const size_t head = sizeof(sv_subimage) * (size_t)(f->drawn ? f->drawn : 1);
  const size_t bytes = head + sizeof(float) * 5 * (size_t)f->pixels;
  char *mem = NULL; /* sv_alloc: huge pages, as first touches of small ones are slow */
  SV_CALL(SV_ALLOC(mem, bytes, "sub-image pixels"));
  sv_subimage *subs = (sv_subimage *)mem;
  float *pool = (float *)(mem + head);
  int nitems = 0, n = 0;
  int64_t at = 0;
  for (int b = 0; b < v->nblocks; ++b) {
    const sv_subimage *r = &f->rects[b];
    if (r->w <= 0)
      continue;
    sv_subimage *u = &subs[n++];
    *u = *r;
    u->rgba = pool + at;
    u->depth = pool + at + 4 * (int64_t)u->w * u->h;
    at += 5 * (int64_t)u->w * u->h;
    nitems += ((u->w + o->tile - 1) / o->tile) * ((u->h + o->tile - 1) / o->tile);
  }
  work *items = malloc(sizeof *items * (size_t)(nitems + 1));
  if (!items) {
    free(mem);
    return sv_error(SV_ERR_NOMEM, "out of memory for work items");
  }
  int k = 0;
  for (int i = 0, b = 0; b < v->nblocks; ++b) {
    if (f->rects[b].w <= 0)
      continue;
    const sv_subimage *u = &subs[i++];
    for (int y = u->y0; y < u->y0 + u->h; y += o->tile)
      for (int x = u->x0; x < u->x0 + u->w; x += o->tile)
        items[k++] = (work){b, x, y, x + o->tile < u->x0 + u->w ? x + o->tile : u->x0 + u->w,
                            y + o->tile < u->y0 + u->h ? y + o->tile : u->y0 + u->h};
  }
  /* block b's sub-image: the drawn blocks before it */
  int *sub_of = malloc(sizeof *sub_of * (size_t)(v->nblocks + 1));
  if (!sub_of) {
    free(items);
    free(mem);
    return sv_error(SV_ERR_NOMEM, "out of memory for work items");
  }
  for (int i = 0, b = 0; b < v->nblocks; ++b)
    sub_of[b] = f->rects[b].w > 0 ? i++ : -1;
  const cast_ctx cx = frame_ctx(f, v, tf, o);
  const sv_layout *l = v->layout;
  int64_t rays = 0, samples = 0, skipped = 0, terminated = 0;
#pragma omp parallel for schedule(dynamic, 1) reduction(+ : rays, samples, skipped, terminated)
  for (int i = 0; i < nitems; ++i) {
    const work *w = &items[i];
    const sv_block *blk = &v->blocks[w->sub];
    cast_counts c = {0, 0, 0, 0};
    cast_tile(&cx, blk, f->flags[w->sub], &l->sv[blk->supervoxel], &subs[sub_of[w->sub]], w->x0, w->y0, w->x1, w->y1,
              &c);
    rays += c.rays;
    samples += c.samples;
    skipped += c.skipped;
    terminated += c.terminated;
  }
  free(sub_of);
  free(items);
  st0->rays = rays;
  st0->samples = samples;
  st0->skipped = skipped;
  st0->terminated = terminated;
  *out = subs;
  *nout = n;
  return SV_OK;
}

static const sv_render_options *options_or_default(const sv_render_options *o, sv_render_options *def)
{
  if (o)
    return o;
  sv_render_options_init(def);
  return def;
}

sv_status sv_render_subimages(const sv_volume *v, const sv_transfer *tf, const sv_camera *cam,
                              const sv_render_options *o, sv_subimage **subs, int *n, sv_render_stats *stats)
{
  *subs = NULL;
  *n = 0;
  sv_render_options def;
  o = options_or_default(o, &def);
  const double t_start = sv_time_now();
  frame f;
  SV_CALL(frame_setup(v, tf, cam, o, &f));
  sv_status st = cast_subimages(v, tf, o, &f, subs, n, &f.stats);
  f.stats.seconds_cast = sv_time_now() - t_start;
  if (stats)
    *stats = f.stats;
  frame_free(v, &f);
  return st;
}

sv_status sv_render_block_costs(const sv_volume *v, const sv_transfer *tf, const sv_camera *cam,
                                const sv_render_options *o, int64_t *cost)
{
  sv_render_options def;
  o = options_or_default(o, &def);
  frame f;
  SV_CALL(frame_setup(v, tf, cam, o, &f));
#pragma omp parallel for schedule(dynamic, 1)
  for (int b = 0; b < v->nblocks; ++b) {
    const sv_block *blk = &v->blocks[b];
    const int32_t *d = v->layout->sv[blk->supervoxel].dims;
    int64_t c = (int64_t)(d[0] - 1) * (d[1] - 1) * (d[2] - 1);
    if (f.rects[b].w <= 0) {
      c = 0;
    } else if (f.flags[b]) { /* the cells of the leaves rays do not jump */
      c = 0;
      for (int32_t n = 0; n < blk->tree->nnodes; ++n) {
        const sv_bono_node *x = &blk->tree->nodes[n];
        if (x->first_child < 0 && !(f.flags[b][n] & NODE_SKIP))
          c += (int64_t)(x->hi[0] - x->lo[0]) * (x->hi[1] - x->lo[1]) * (x->hi[2] - x->lo[2]);
      }
    }
    cost[b] = c;
  }
  frame_free(v, &f);
  return SV_OK;
}

sv_status sv_render(const sv_volume *v, const sv_transfer *tf, const sv_camera *cam, const sv_render_options *o,
                    float *rgba, sv_render_stats *stats)
{
  sv_render_options def;
  o = options_or_default(o, &def);
  const double t_start = sv_time_now();
  frame f;
  SV_CALL(frame_setup(v, tf, cam, o, &f));
  sv_status st = SV_OK;
  if (!o->subimages) {
    const cast_ctx cx = frame_ctx(&f, v, tf, o);
    cast_counts c = {0, 0, 0, 0};
    refine_counts rc = {0, 0};
    st = sv_layout_is_grid(v->layout) ? render_grid(v, &cx, f.rects, rgba, &c, &rc)
                                      : render_tiles(v, &cx, f.rects, o->tile, rgba, &c, &rc);
    f.stats.pixels_cast = rc.cast;
    f.stats.pixels_interpolated = rc.interpolated;
    f.stats.rays = c.rays;
    f.stats.samples = c.samples;
    f.stats.skipped = c.skipped;
    f.stats.terminated = c.terminated;
    f.stats.seconds_cast = sv_time_now() - t_start;
  } else {
    sv_subimage *subs = NULL;
    int n = 0;
    st = cast_subimages(v, tf, o, &f, &subs, &n, &f.stats);
    f.stats.seconds_cast = sv_time_now() - t_start;
    const double t_comp = sv_time_now();
    if (st == SV_OK)
      st = sv_composite(subs, n, cam->width, cam->height, rgba);
    f.stats.seconds_composite = sv_time_now() - t_comp;
    free(subs);
  }
  if (stats)
    *stats = f.stats;
  frame_free(v, &f);
  return st;
}

void sv_image_over_background(const float *rgba, int width, int height, const float bg[3], float *rgb)
{
  for (int64_t p = 0; p < (int64_t)width * height; ++p)
    for (int k = 0; k < 3; ++k)
      rgb[3 * p + k] = rgba[4 * p + k] + (1.0f - rgba[4 * p + 3]) * bg[k];
}
