/* Surfaces in a frame: each pixel's ray traced against the scene once, before any volume, and
 * each hit given to the supervoxel it lies in. Sub-images (ranks) then composite a hit in the
 * sub-image of that supervoxel, at its place along the ray: the volume in front of it over it,
 * and behind it under it, wherever the supervoxels are rendered. */
#include "render/render_impl.h"

#include "core/alloc.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void surface_hits_free(surface_hits *h)
{
  free(h->count);
  free(h->hit);
  free(h->owner);
  free(h->owns);
  memset(h, 0, sizeof *h);
}

/* Where to look for the box holding a point in a layout that is not a grid (user boxes, boxes
 * cut by repartition): bins over the bounds, each listing the boxes that overlap it. */
typedef struct box_bins {
  int n[3];
  double lo[3], inv[3];
  int32_t *start, *box;
} box_bins;

static void bin_range(const box_bins *b, const double lo[3], const double hi[3], int a[3], int z[3])
{
  for (int k = 0; k < 3; ++k) {
    const double u = (lo[k] - b->lo[k]) * b->inv[k], v = (hi[k] - b->lo[k]) * b->inv[k];
    a[k] = u < 0 ? 0 : u >= b->n[k] ? b->n[k] - 1 : (int)u;
    z[k] = v < 0 ? 0 : v >= b->n[k] ? b->n[k] - 1 : (int)v;
  }
}

static sv_status bins_build(const sv_layout *l, box_bins *b)
{
  memset(b, 0, sizeof *b);
  const int side = (int)fmin(32, fmax(1, ceil(2 * cbrt((double)l->n))));
  for (int k = 0; k < 3; ++k) {
    b->n[k] = side;
    b->lo[k] = l->bounds[2 * k];
    const double w = l->bounds[2 * k + 1] - l->bounds[2 * k];
    b->inv[k] = w > 0 ? side / w : 0;
  }
  const int nb = side * side * side;
  SV_CALL(SV_CALLOC(b->start, (size_t)nb + 1, "box bins"));
  for (int pass = 0; pass < 2; ++pass) {
    for (int32_t i = 0; i < l->n; ++i) {
      int a[3], z[3];
      bin_range(b, l->sv[i].lo, l->sv[i].hi, a, z);
      for (int x = a[0]; x <= z[0]; ++x)
        for (int y = a[1]; y <= z[1]; ++y)
          for (int q = a[2]; q <= z[2]; ++q) {
            const int bin = x + side * (y + side * q);
            if (pass == 0)
              ++b->start[bin + 1];
            else
              b->box[b->start[bin]++] = i;
          }
    }
    if (pass == 0) {
      for (int i = 0; i < nb; ++i)
        b->start[i + 1] += b->start[i];
      if (SV_ALLOC(b->box, (size_t)b->start[nb] + 1, "box bins") != SV_OK) {
        free(b->start);
        return sv_error(SV_ERR_NOMEM, "out of memory for box bins");
      }
    }
  }
  for (int i = nb; i > 0; --i) /* the fill moved each start to the next bin's: back */
    b->start[i] = b->start[i - 1];
  b->start[0] = 0;
  return SV_OK;
}

static int box_holds(const sv_supervoxel *s, const int closed[3], const double p[3])
{
  for (int k = 0; k < 3; ++k)
    if (!(s->lo[k] <= p[k] && (p[k] < s->hi[k] || (p[k] == s->hi[k] && closed[k]))))
      return 0;
  return 1;
}

/* The supervoxel holding p: on a grid by its planes, else the first box holding it (upper faces
 * where closed) among its bin's, else the nearest box (a hit a rounding outside every box). */
static int32_t owner_of(const sv_layout *l, const int (*closed)[3], const double *const planes[3], const box_bins *bins,
                        const double p[3])
{
  if (planes[0]) {
    int idx[3];
    for (int k = 0; k < 3; ++k) {
      int lo = 0, hi = l->counts[k] - 1; /* the last plane at or below p */
      while (lo < hi) {
        const int mid = (lo + hi + 1) / 2;
        if (planes[k][mid] <= p[k])
          lo = mid;
        else
          hi = mid - 1;
      }
      idx[k] = lo;
    }
    return idx[0] + l->counts[0] * (idx[1] + l->counts[1] * idx[2]);
  }
  int a[3], z[3];
  bin_range(bins, p, p, a, z);
  const int bin = a[0] + bins->n[0] * (a[1] + bins->n[1] * a[2]);
  for (int32_t j = bins->start[bin]; j < bins->start[bin + 1]; ++j)
    if (box_holds(&l->sv[bins->box[j]], closed[bins->box[j]], p))
      return bins->box[j];
  int32_t best = 0;
  double best_d = INFINITY;
  for (int32_t i = 0; i < l->n; ++i) {
    const sv_supervoxel *s = &l->sv[i];
    double d = 0;
    for (int k = 0; k < 3; ++k) {
      const double below = s->lo[k] - p[k], above = p[k] - s->hi[k];
      d += below > 0 ? below * below : above > 0 ? above * above : 0;
    }
    if (d < best_d) {
      best_d = d;
      best = i;
    }
  }
  return best;
}

sv_status surface_hits_trace(const cast_ctx *cx, const sv_layout *l, const int (*closed)[3], surface_hits *out)
{
  memset(out, 0, sizeof *out);
  const sv_scene *sc = cx->o->scene;
  layout_rect(cx, out->rect);
  const int w = out->rect[2] - out->rect[0], h = out->rect[3] - out->rect[1];
  out->max = sv_scene_translucent(sc) ? 8 : 1; /* past eight layers a translucent stack is not seen */
  const int64_t np = w > 0 && h > 0 ? (int64_t)w * h : 0;
  double *planes[3] = {NULL, NULL, NULL};
  sv_status st = SV_CALLOC(out->count, (size_t)np + 1, "surface hit counts");
  if (st == SV_OK)
    st = SV_ALLOC(out->hit, (size_t)(np * out->max) + 1, "surface hits");
  if (st == SV_OK)
    st = SV_ALLOC(out->owner, (size_t)(np * out->max) + 1, "surface hit owners");
  if (st == SV_OK)
    st = SV_CALLOC(out->owns, (size_t)l->n + 1, "supervoxels with surfaces");
  if (st == SV_OK && sv_layout_is_grid(l))
    for (int d = 0; d < 3 && st == SV_OK; ++d) {
      st = SV_ALLOC(planes[d], (size_t)l->counts[d], "supervoxel planes");
      for (int i = 0; st == SV_OK && i < l->counts[d]; ++i) {
        const int idx[3] = {d == 0 ? i : 0, d == 1 ? i : 0, d == 2 ? i : 0};
        planes[d][i] = l->sv[idx[0] + l->counts[0] * (idx[1] + l->counts[1] * idx[2])].lo[d];
      }
    }
  box_bins bins;
  memset(&bins, 0, sizeof bins);
  if (st == SV_OK && !planes[0])
    st = bins_build(l, &bins);
  if (st != SV_OK) {
    for (int d = 0; d < 3; ++d)
      free(planes[d]);
    surface_hits_free(out);
    return st;
  }
  const double *const pl[3] = {planes[0], planes[1], planes[2]};
#pragma omp parallel for schedule(dynamic, 1)
  for (int y = out->rect[1]; y < out->rect[3]; ++y)
    for (int x = out->rect[0]; x < out->rect[2]; ++x) {
      const int64_t p = (int64_t)(y - out->rect[1]) * w + (x - out->rect[0]);
      ray_steps r;
      if (!ray_steps_init(cx, x, y, &r))
        continue;
      /* within the layout's bounds (a clip window clips the surfaces too), a rounding wider */
      const double pad = 1e-6 * (r.t1 - r.t0) + 1e-9 * fabs(r.t1);
      sv_scene_hit *hp = out->hit + p * out->max;
      const int n = sv_scene_trace(sc, r.o, r.d, r.t0 - pad, r.t1 + pad, cx->o, hp, out->max);
      out->count[p] = (uint8_t)n;
      for (int i = 0; i < n; ++i) {
        double q[3];
        for (int k = 0; k < 3; ++k) { /* the point, inside the bounds whatever the rounding */
          q[k] = r.o[k] + hp[i].t * r.d[k];
          q[k] = q[k] < cx->lo[k] ? cx->lo[k] : q[k] > cx->hi[k] ? cx->hi[k] : q[k];
        }
        out->owner[p * out->max + i] = owner_of(l, closed, pl, &bins, q);
      }
    }
  for (int64_t p = 0; p < np; ++p) /* the supervoxels holding hits, which are drawn */
    for (int i = 0; i < out->count[p]; ++i)
      out->owns[out->owner[p * out->max + i]] = 1;
  for (int d = 0; d < 3; ++d)
    free(planes[d]);
  free(bins.start);
  free(bins.box);
  return SV_OK;
}
