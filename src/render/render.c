/* Rendering a volume: screen rectangles, work items over (supervoxel, tile), compositing. */
#include "render/render_impl.h"
#include "render/refine_ranks.h"

#include "core/alloc.h"
#include "supervox/log.h"

#include <float.h>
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
  o->scene = NULL;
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
void layout_rect(const cast_ctx *cx, int r[4])
{
  r[0] = 0, r[1] = 0, r[2] = cx->view->width, r[3] = cx->view->height;
  if (cx->o->cull)
    (void)screen_rect(cx->view, cx->lo, cx->hi, r); /* off screen: an empty rectangle */
}

typedef struct work {
  int sub, x0, y0, x1, y1;
} work;

static cast_ctx ctx_of(const sv_view *view, const sv_transfer *tf, const sv_opacity_table *table,
                       const sv_render_options *o, double step, const sv_layout *l, int (*closed)[3],
                       double (*inv_spacing)[3], const float *step_lut, uint8_t **flags, const double *pre_lut,
                       const float *tau_lut)
{
  cast_ctx cx = {view, tf, table, o, step, 1.0 / step, {l->bounds[0], l->bounds[2], l->bounds[4]},
                 {l->bounds[1], l->bounds[3], l->bounds[5]}, (const int(*)[3])closed,
                 (const double(*)[3])inv_spacing, l->uniform && l->n > 0, {0, 0, 0}, {0, 0, 0},
                 (float)((tf->lut_n - 1) / (tf->lut_hi - tf->lut_lo)), step_lut, flags, pre_lut, tau_lut, NULL};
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
  surface_hits hits;  /* o->scene's */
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
  surface_hits_free(&f->hits);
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
  /* pre-integrated steps go from sample to sample: no one long step through a homogeneous node
   * (pre-integration is off where the table spans more than a float holds) */
  const int pre = o->preintegrate && !(tf->lut_hi - tf->lut_lo > FLT_MAX);
  sv_render_options flag_opts = *o;
  flag_opts.adaptive = o->adaptive && !pre;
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
  if (st == SV_OK && pre)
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
  if (st == SV_OK && o->scene) { /* the surfaces first: a supervoxel they lie in is drawn */
    const cast_ctx cx = ctx_of(&f->view, tf, f->table, o, f->step, l, f->closed, f->inv_spacing, f->step_lut,
                               f->flags, f->pre_lut, f->tau_lut);
    st = surface_hits_trace(&cx, l, (const int(*)[3])f->closed, &f->hits);
  }
  for (int b = 0; st == SV_OK && b < v->nblocks; ++b) {
    const sv_block *blk = &v->blocks[b];
    const sv_supervoxel *s = &l->sv[blk->supervoxel];
    int r[4] = {0, 0, cam->width, cam->height};
    const int surfaced = f->hits.owns && f->hits.owns[blk->supervoxel];
    if (!surfaced && (!blk->active || (blk->tree && o->skip && sv_bono_transparent(blk->tree, 0, f->table)))) {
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
  cast_ctx cx = ctx_of(&f->view, tf, f->table, o, f->step, v->layout, f->closed, f->inv_spacing, f->step_lut,
                       f->flags, f->pre_lut, f->tau_lut);
  cx.hits = o->scene ? &f->hits : NULL;
  return cx;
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

/* A whole frame's counts, and its cast's time since t_start. */
static void take_counts(sv_render_stats *s, const cast_counts *c, const refine_counts *rc, double t_start)
{
  s->rays = c->rays;
  s->samples = c->samples;
  s->skipped = c->skipped;
  s->terminated = c->terminated;
  s->pixels_cast = rc->cast;
  s->pixels_interpolated = rc->interpolated;
  s->seconds_cast = sv_time_now() - t_start;
}

sv_status render_refined_shared(const sv_volume *v, const sv_transfer *tf, const sv_camera *cam,
                                const sv_render_options *o, render_exchange_fn ex, void *self, float *rgba,
                                sv_render_stats *stats)
{
  const double t_start = sv_time_now();
  frame f;
  sv_status st = frame_setup(v, tf, cam, o, &f);
  if (st != SV_OK) { /* the others wait for this rank's setup: every rank hears why it failed */
    const sv_status agreed = ex(self, st, NULL, 0, 0, NULL);
    return agreed != SV_OK ? agreed : st;
  }
  const cast_ctx cx = frame_ctx(&f, v, tf, o);
  cast_counts c;
  refine_counts rc;
  st = refine_lockstep(v, &cx, f.rects, ex, self, rgba, &c, &rc);
  take_counts(&f.stats, &c, &rc, t_start);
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
    /* refined, the tiles are the refinement's 16 x 16 on either path: the image then does not
     * depend on o->tile */
    st = sv_layout_is_grid(v->layout) ? render_grid(v, &cx, f.rects, rgba, &c, &rc)
                                      : render_tiles(v, &cx, f.rects, o->image_tolerance > 0 ? REFINE_TILE : o->tile,
                                                     rgba, &c, &rc);
    take_counts(&f.stats, &c, &rc, t_start);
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
