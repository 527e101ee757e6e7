/* Casting rays through one supervoxel: trilinear samples of its lattice, midpoint steps on a
 * grid fixed at the ray's entry, BONO jumps that keep samples on that grid, long steps through
 * homogeneous nodes, early termination. */
#include "render/render_impl.h"

#include <math.h>
#include <stdlib.h>

/* Ray-box slab test: the parameter interval [*t0, *t1] inside [lo, hi]. A ray lying in a face
 * plane belongs to the box above it only (half-open boxes, closed where closed_hi says: the
 * layout's upper faces), so a ray along the face two supervoxels share is counted once. */
int ray_box(const double o[3], const double d[3], const double lo[3], const double hi[3], const int *closed_hi,
            double *t0, double *t1)
{
  double a = -INFINITY, b = INFINITY;
  for (int k = 0; k < 3; ++k) {
    if (d[k] == 0) {
      if (o[k] < lo[k] || o[k] > hi[k] || (o[k] == hi[k] && !(closed_hi && closed_hi[k])))
        return 0;
      continue;
    }
    const double inv = 1.0 / d[k];
    double ta = (lo[k] - o[k]) * inv, tb = (hi[k] - o[k]) * inv;
    if (ta > tb) {
      const double s = ta;
      ta = tb;
      tb = s;
    }
    a = fmax(a, ta);
    b = fmin(b, tb);
  }
  *t0 = a;
  *t1 = b;
  return a < b;
}

/* The field at cell coordinates g: trilinear over the active corners, renormalised when at least
 * half of the weight is active (the mesh's boundary runs between samples); NaN otherwise. The
 * common case, all eight corners active, is seven lerps in single precision. */
/* The lattice cell holding g (clamped to the grid): the index of its first corner, and the
 * fractions along each axis. */
static inline int64_t cell_of(const int32_t dims[3], const double g[3], float f[3])
{
  int64_t c[3];
  for (int k = 0; k < 3; ++k) {
    double x = g[k];
    x = x < 0 ? 0 : x > dims[k] - 1 ? dims[k] - 1 : x;
    int64_t i = (int64_t)x;
    i = i > dims[k] - 2 ? dims[k] - 2 : i;
    c[k] = i;
    f[k] = (float)(x - (double)i);
  }
  return c[0] + (int64_t)dims[0] * (c[1] + (int64_t)dims[1] * c[2]);
}

static inline float sample(const float *vals, const int32_t dims[3], const double g[3])
{
  float f[3];
  const int64_t sy = dims[0], sz = (int64_t)dims[0] * dims[1];
  const float *p = vals + cell_of(dims, g, f);
  const float v0 = p[0], v1 = p[1], v2 = p[sy], v3 = p[sy + 1], v4 = p[sz], v5 = p[sz + 1], v6 = p[sy + sz],
              v7 = p[sy + sz + 1];
  const float all = v0 + v1 + v2 + v3 + v4 + v5 + v6 + v7; /* NaN if any corner is */
  if (all == all) {
    const float a = v0 + f[0] * (v1 - v0), b = v2 + f[0] * (v3 - v2), c2 = v4 + f[0] * (v5 - v4),
                d = v6 + f[0] * (v7 - v6);
    const float e = a + f[1] * (b - a), h = c2 + f[1] * (d - c2);
    return e + f[2] * (h - e);
  }
  const float v[8] = {v0, v1, v2, v3, v4, v5, v6, v7};
  float sum = 0, wsum = 0;
  for (int n = 0; n < 8; ++n) {
    const float w = ((n & 1) ? f[0] : 1 - f[0]) * ((n & 2) ? f[1] : 1 - f[1]) * ((n & 4) ? f[2] : 1 - f[2]);
    if (!isnan(v[n])) {
      sum += w * v[n];
      wsum += w;
    }
  }
  return wsum >= 0.5f ? sum / wsum : NAN;
}

/* Colour, extinction and the opacity of one whole step at v. */
/* The gradient at g where all eight corners are known (else 0: unshaded). */
static inline void sample_gradient(const float *grad, const int32_t dims[3], const double g[3], float out[3])
{
  float f[3];
  const int64_t sy = dims[0], sz = (int64_t)dims[0] * dims[1];
  const int64_t base = cell_of(dims, g, f);
  const int64_t off[8] = {0, 1, sy, sy + 1, sz, sz + 1, sy + sz, sy + sz + 1};
  float acc[3] = {0, 0, 0};
  for (int n = 0; n < 8; ++n) {
    const float w = ((n & 1) ? f[0] : 1 - f[0]) * ((n & 2) ? f[1] : 1 - f[1]) * ((n & 4) ? f[2] : 1 - f[2]);
    const float *q = grad + 3 * (base + off[n]);
    for (int k = 0; k < 3; ++k)
      acc[k] += w * q[k];
  }
  for (int k = 0; k < 3; ++k)
    out[k] = acc[k] == acc[k] ? acc[k] : 0;
}

/* Phong with a headlight: l is the direction to the eye. */
static inline void shade(const sv_render_options *o, const float grad[3], const double d[3], float c[3])
{
  const float n2 = grad[0] * grad[0] + grad[1] * grad[1] + grad[2] * grad[2];
  if (!(n2 > 0))
    return;
  const float nl = fabsf((float)(grad[0] * d[0] + grad[1] * d[1] + grad[2] * d[2])) / sqrtf(n2);
  const float lit = o->ambient + o->diffuse * nl, spec = o->specular * powf(nl, o->shininess);
  for (int k = 0; k < 3; ++k) {
    const float x = c[k] * lit + spec;
    c[k] = x < 1 ? x : 1;
  }
}

static inline void lookup(const sv_transfer *tf, const float *step_alpha, float scale, float v, float out[5])
{
  float x = (v - (float)tf->lut_lo) * scale;
  const float top = (float)(tf->lut_n - 1);
  x = x < 0 ? 0 : x > top ? top : x;
  int i = (int)x;
  i = i > tf->lut_n - 2 ? tf->lut_n - 2 : i;
  const float w = x - (float)i;
  const float *a = tf->lut + 4 * i;
  for (int k = 0; k < 4; ++k)
    out[k] = a[k] + w * (a[4 + k] - a[k]);
  out[4] = step_alpha[i] + w * (step_alpha[i + 1] - step_alpha[i]);
}

/* One ray's segment [t0, t1] through supervoxel s, composited behind what the ray holds
 * (transmittance *T, colour C). Returns 1 when the ray is done (early termination). */
sv_status node_flags_of(const sv_bono *tree, const sv_opacity_table *t, const sv_render_options *o, uint8_t **out)
{
  *out = NULL;
  if (!tree || (!o->skip && !o->adaptive))
    return SV_OK;
  uint8_t *f = malloc((size_t)tree->nnodes);
  SV_CHECK(f, SV_ERR_NOMEM, "out of memory for node flags");
  for (int32_t n = 0; n < tree->nnodes; ++n) {
    const sv_bono_node *x = &tree->nodes[n];
    f[n] = (o->skip && sv_bono_transparent(tree, n, t) ? NODE_SKIP : 0) |
           (o->adaptive && (x->flags & SV_BONO_HOMOGENEOUS) ? NODE_HOMOGENEOUS : 0);
    if (f[n])
      f[n] |= NODE_BELOW;
  }
  for (int32_t n = tree->nnodes - 1; n >= 0; --n) /* children come after their parents */
    for (int c = 0; tree->nodes[n].first_child >= 0 && c < tree->nodes[n].nchildren; ++c)
      f[n] |= f[tree->nodes[n].first_child + c] & NODE_BELOW;
  if (!(f[0] & NODE_BELOW)) { /* nothing to skip or merge anywhere: no queries at all */
    free(f);
    return SV_OK;
  }
  *out = f;
  return SV_OK;
}

/* The node to act on at cell coordinates g: the first on the way down that is to be skipped or
 * taken in one step, or below which nothing is (the ray samples through all of it). */
static int32_t find_node(const sv_bono *tree, const uint8_t *f, const double g[3])
{
  int32_t id = 0;
  for (;;) {
    const sv_bono_node *n = &tree->nodes[id];
    if (!(f[id] & NODE_BELOW) || (f[id] & (NODE_SKIP | NODE_HOMOGENEOUS)) || n->first_child < 0)
      return id;
    const int32_t half = 1 << (n->level - 1);
    int oct = 0;
    for (int k = 0; k < 3; ++k)
      oct |= (g[k] >= n->lo[k] + half) << k;
    int32_t next = -1;
    for (int c = 0; c < n->nchildren; ++c) {
      const sv_bono_node *ch = &tree->nodes[n->first_child + c];
      int oc = 0;
      for (int k = 0; k < 3; ++k)
        oc |= (ch->lo[k] != n->lo[k]) << k;
      if (oc == oct) {
        next = n->first_child + c;
        break;
      }
    }
    if (next < 0)
      return id;
    id = next;
  }
}

int cast_segment(const cast_ctx *cx, const sv_block *blk, const uint8_t *flags, const sv_supervoxel *s, const double o[3],
                 const double d[3], double t0, double t1, double u, float *Tp, float C[3], cast_counts *cnt)
{
  const sv_bono *tree = flags ? blk->tree : NULL;
  const double h = cx->step;
  const float scale = (float)((cx->tf->lut_n - 1) / (cx->tf->lut_hi - cx->tf->lut_lo));
  ++cnt->rays;
  /* cell coordinates along the ray: g(t) = a + t b */
  double a[3], b[3];
  for (int k = 0; k < 3; ++k) {
    a[k] = (o[k] - s->lo[k]) / s->spacing[k];
    b[k] = d[k] / s->spacing[k];
  }
  float T = *Tp;
  double node_end = -1; /* samples before this t need no tree query */
  int64_t step = 0;
  int done = 0;
  const int64_t nsteps = (int64_t)ceil((t1 - t0) / h);
  while (step < nsteps) {
    const double t = t0 + (double)step * h;
    double len = fmin(h, t1 - t);
    int homogeneous = 0;
    float hv = 0;
    if (tree && t >= node_end) {
      const double tq = t + u * len; /* query where the sample is */
      const double g[3] = {a[0] + tq * b[0], a[1] + tq * b[1], a[2] + tq * b[2]};
      const int32_t n = find_node(tree, flags, g);
      const sv_bono_node *nd = &tree->nodes[n];
      double lo[3], hi[3], e0, e1;
      for (int k = 0; k < 3; ++k) {
        lo[k] = s->lo[k] + nd->lo[k] * s->spacing[k];
        hi[k] = s->lo[k] + nd->hi[k] * s->spacing[k];
      }
      static const int closed[3] = {1, 1, 1};
      if (!ray_box(o, d, lo, hi, closed, &e0, &e1))
        e1 = tq; /* on an edge: one ordinary step */
      const int empty = (flags[n] & NODE_SKIP) != 0;
      /* the first step whose sample lies beyond the node: skipped samples are all inside it */
      const int64_t next = (int64_t)ceil((e1 - t0) / h - u);
      if (empty) {
        if (next > step) {
          ++cnt->skipped;
          step = next;
          continue;
        }
      } else if ((flags[n] & NODE_HOMOGENEOUS) && next > step + 1) {
        homogeneous = 1;
        hv = 0.5f * (nd->vmin + nd->vmax);
        len = fmin((double)(next - step) * h, t1 - t);
        step = next - 1;
      }
      node_end = t0 + ((double)next - 0.5) * h;
    }
    const double tm = t + (homogeneous ? 0.5 : u) * len;
    const double g[3] = {a[0] + tm * b[0], a[1] + tm * b[1], a[2] + tm * b[2]};
    const float v = homogeneous ? hv : sample(blk->values, s->dims, g);
    ++cnt->samples;
    ++step;
    if (isnan(v))
      continue;
    float c[5];
    lookup(cx->tf, cx->step_alpha, scale, v, c);
    if (c[3] <= 0)
      continue;
    const float alpha = len == h ? c[4] : -expm1f(-c[3] * (float)len);
    if (cx->o->shade && blk->gradient) {
      float gr[3];
      sample_gradient(blk->gradient, s->dims, g, gr);
      shade(cx->o, gr, d, c);
    }
    const float ta = T * alpha;
    for (int k = 0; k < 3; ++k)
      C[k] += ta * c[k];
    T -= ta;
    if (T < cx->o->termination) {
      ++cnt->terminated;
      done = 1;
      break;
    }
  }
  *Tp = T;
  return done;
}

double pixel_offset(const sv_render_options *o, int x, int y)
{
  if (!o->jitter)
    return 0.5;
  uint32_t h = (uint32_t)x * 0x9E3779B1u ^ (uint32_t)y * 0x85EBCA77u;
  h ^= h >> 15;
  h *= 0x2C1B3C6Du;
  h ^= h >> 12;
  h *= 0x297A2D39u;
  h ^= h >> 15;
  return (h >> 8) * (1.0 / 16777216.0);
}

/* The segment of the ray inside s, if any (t0 >= 0: from the eye on). */
int ray_segment(const cast_ctx *cx, const sv_supervoxel *s, const double o[3], const double d[3], double *t0,
                double *t1)
{
  if (!ray_box(o, d, s->lo, s->hi, cx->closed_hi[s->id], t0, t1))
    return 0;
  if (*t0 < 0)
    *t0 = 0; /* the eye inside the box */
  return *t1 > *t0;
}

void cast_tile(const cast_ctx *cx, const sv_block *blk, const uint8_t *flags, const sv_supervoxel *s,
               const sv_subimage *sub, int x0, int y0, int x1, int y1, cast_counts *cnt)
{
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      const int64_t p = (int64_t)(y - sub->y0) * sub->w + (x - sub->x0);
      float *out = &sub->rgba[4 * p];
      out[0] = out[1] = out[2] = out[3] = 0;
      sub->depth[p] = INFINITY;
      double o[3], d[3], t0, t1;
      sv_view_ray(cx->view, x + 0.5, y + 0.5, o, d);
      if (!ray_segment(cx, s, o, d, &t0, &t1))
        continue;
      sub->depth[p] = (float)t0;
      float T = 1, C[3] = {0, 0, 0};
      cast_segment(cx, blk, flags, s, o, d, t0, t1, pixel_offset(cx->o, x, y), &T, C, cnt);
      put_pixel(out, C, T);
    }
}
