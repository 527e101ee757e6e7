/* Casting rays through one supervoxel: trilinear samples of its lattice, midpoint steps on a
 * grid fixed at the ray's entry, BONO jumps that keep samples on that grid, long steps through
 * homogeneous nodes, early termination. */
#include "render/render_impl.h"

#include "core/alloc.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>

/* Ray-box slab test: the parameter interval [*t0, *t1] inside [lo, hi]. A ray lying in a face
 * plane belongs to the box above it only (half-open boxes, closed where closed_hi says: the
 * layout's upper faces), so a ray along the face two supervoxels share is counted once. */
int ray_box(const double o[3], const double inv_d[3], const double lo[3], const double hi[3], const int *closed_hi,
            double *t0, double *t1)
{
  double a = -INFINITY, b = INFINITY;
  for (int k = 0; k < 3; ++k) {
    if (inv_d[k] == 0) { /* parallel to the planes of axis k */
      if (o[k] < lo[k] || o[k] > hi[k] || (o[k] == hi[k] && !(closed_hi && closed_hi[k])))
        return 0;
      continue;
    }
    double ta = (lo[k] - o[k]) * inv_d[k], tb = (hi[k] - o[k]) * inv_d[k];
    if (ta > tb) {
      const double s = ta;
      ta = tb;
      tb = s;
    }
    a = ta > a ? ta : a; /* not fmax/fmin: those are calls without -march */
    b = tb < b ? tb : b;
  }
  *t0 = a;
  *t1 = b;
  return a < b;
}

void inverse_direction(const double d[3], double inv_d[3])
{
  for (int k = 0; k < 3; ++k)
    inv_d[k] = d[k] != 0 ? 1.0 / d[k] : 0;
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

/* The gradient at a sample where all eight corners are known (else 0: unshaded); base and f
 * as cell_at found them. */
static inline void sample_gradient(const float *grad, const int32_t dims[3], int64_t base, const float f[3], float out[3])
{
  const int64_t sy = dims[0], sz = (int64_t)dims[0] * dims[1];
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

/* |n.l| of a gradient whose squares leave float range (a field's gradient of 1e-40, subnormal,
 * or of 1e30), in double, which holds the squares of any float: the picture must not depend on
 * the field's unit. -1 when there is no direction. Out of line: the common path stays small. */
static __attribute__((noinline)) float facing_wide(const float grad[3], const double d[3])
{
  const double g[3] = {grad[0], grad[1], grad[2]}, s2 = g[0] * g[0] + g[1] * g[1] + g[2] * g[2];
  if (!(s2 > 0 && s2 < INFINITY))
    return -1;
  return (float)(fabs(g[0] * d[0] + g[1] * d[1] + g[2] * d[2]) / sqrt(s2));
}

/* Phong with a headlight: l is the direction to the eye. */
static inline void shade(const sv_render_options *o, const float grad[3], const double d[3], float c[3])
{
  const float n2 = grad[0] * grad[0] + grad[1] * grad[1] + grad[2] * grad[2];
  const float nl = n2 > 1e-30f && n2 < 1e30f ? fabsf((float)(grad[0] * d[0] + grad[1] * d[1] + grad[2] * d[2])) / sqrtf(n2)
                                              : facing_wide(grad, d);
  if (nl < 0)
    return;
  const float lit = o->ambient + o->diffuse * nl, spec = o->specular * powf(nl, o->shininess);
  for (int k = 0; k < 3; ++k) {
    const float x = c[k] * lit + spec;
    c[k] = x < 1 ? x : 1;
  }
}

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

/* The first step whose sample lies at or beyond s steps from r->t0. */
static inline int64_t first_step_from(const ray_steps *r, double s)
{
  const double x = s - r->u;
  int64_t c = 0; /* ceil(x) clamped to [0, n], without a call to libm */
  if (x >= (double)r->n)
    c = r->n;
  else if (x > 0) {
    c = (int64_t)x;
    c += (double)c < x;
  }
  if (c < r->n - 1)
    return c;
  return (double)(r->n - 1) + r->u * r->last >= s ? r->n - 1 : r->n; /* the last, shorter step */
}

/* The lattice cell holding g (clamped: rounding may put g a little outside the block): the
 * index of its first corner, and the fractions along each axis. */
static inline int64_t cell_at(float gx, float gy, float gz, int mx, int my, int mz, int64_t sy, int64_t sz, float f[3])
{
  int ix = (int)gx, iy = (int)gy, iz = (int)gz;
  ix = ix < 0 ? 0 : ix > mx ? mx : ix;
  iy = iy < 0 ? 0 : iy > my ? my : iy;
  iz = iz < 0 ? 0 : iz > mz ? mz : iz;
  f[0] = gx - (float)ix, f[1] = gy - (float)iy, f[2] = gz - (float)iz;
  return ix + sy * iy + sz * iz;
}

/* What one segment's steps read and accumulate, in locals (registers once emit is inlined, where
 * pointers into the context would be reloaded after every store to the colour). */
typedef struct march {
  const float *lut, *sigma_lut; /* the frame's step table; the transfer function's (for sigma) */
  float lut_lo, scale, top;     /* value at entry 0, entries per unit, last entry (wide: of halves) */
  int last_entry;               /* the last entry an interpolation may start at */
  float step, termination;
  const float *gradient;        /* NULL: unshaded */
  const sv_render_options *o;
  float T, C[3];
} march;

/* Table entry and weight of value v. wide (a constant of each copy of march_segment): the range
 * spans more than a float holds, so v - lo could overflow; then in halves, which is exact, so
 * the index is the same to the bit. A constant, so the common copy pays nothing. */
static inline const float *march_entry(const march *m, const float *table, float v, float *w, const int wide)
{
  float x = wide ? (0.5f * v - m->lut_lo) * m->scale : (v - m->lut_lo) * m->scale;
  x = x < 0 ? 0 : x > m->top ? m->top : x;
  int i = (int)x;
  i = i > m->last_entry ? m->last_entry : i;
  *w = x - (float)i;
  return table + 4 * i;
}

/* The colour c and opacity a contribution composited behind what the ray holds, shaded with the
 * gradient of the cell (at, f). Returns 1 when the ray is opaque enough to stop. */
static inline int composite(march *m, const int32_t dims[3], float c[3], float alpha, int64_t at, const float f[3],
                            const double d[3])
{
  if (m->gradient) {
    float gr[3];
    sample_gradient(m->gradient, dims, at, f, gr);
    shade(m->o, gr, d, c);
  }
  const float ta = m->T * alpha;
  m->C[0] += ta * c[0];
  m->C[1] += ta * c[1];
  m->C[2] += ta * c[2];
  m->T -= ta;
  return m->T < m->termination;
}

/* One step of len steps (1: a whole one) at value v composited behind what the ray holds; the
 * cell (at, f) for the gradient. Returns 1 when the ray is opaque enough to stop. */
static inline int emit(march *m, const int32_t dims[3], float v, float len, int64_t at, const float f[3],
                       const double d[3], const int wide)
{
  float w;
  const float *e = march_entry(m, m->lut, v, &w, wide);
  float alpha = e[3] + w * (e[7] - e[3]);
  if (!(alpha > 0))
    return 0;
  float c[3] = {e[0] + w * (e[4] - e[0]), e[1] + w * (e[5] - e[1]), e[2] + w * (e[6] - e[2])};
  if (len != 1.0f) {
    const float *q = march_entry(m, m->sigma_lut, v, &w, wide);
    alpha = -expm1f(-(q[3] + w * (q[7] - q[3])) * len * m->step);
  }
  return composite(m, dims, c, alpha, at, f, d);
}

/* The integrals of sigma (out[3]) and of colour times sigma (out[0..2]) from table entry 0 to
 * entry coordinate x, linear beyond the table's ends (where the transfer function is constant).
 * In double: the sums grow to thousands of entries' worth, and a segment takes their difference. */
static inline void pre_at(const march *m, const double *pre_lut, float x, double out[4])
{
  const float top = m->top;
  if (x >= 0 && x < top) {
    int i = (int)x;
    i = i > m->last_entry ? m->last_entry : i;
    const double w = (double)x - i, *q = pre_lut + 4 * i;
    for (int k = 0; k < 4; ++k)
      out[k] = q[k] + w * (q[4 + k] - q[k]);
    return;
  }
  /* beyond an end: that end's sigma and colour, from the transfer function's table */
  const int end = x < 0 ? 0 : m->last_entry + 1;
  const double *p = pre_lut + 4 * end, dx = x < 0 ? (double)x : (double)x - top;
  const float *e = m->sigma_lut + 4 * end;
  out[3] = p[3] + dx * e[3];
  for (int k = 0; k < 3; ++k)
    out[k] = p[k] + dx * e[k] * e[3];
}

/* 1 - exp(-tau) and the weight g(tau) of a linear colour's change (below), from tau_lut. */
static inline void tau_at(const float *tau_lut, float tau, float *alpha, float *g)
{
  float x = tau * TAU_STEPS;
  if (!(x < (float)(TAU_MAX * TAU_STEPS))) { /* opaque: the colour of where it begins */
    *alpha = 1;
    *g = 1 / tau;
    return;
  }
  const int i = (int)x;
  const float w = x - (float)i, *e = tau_lut + 2 * i;
  *alpha = e[0] + w * (e[2] - e[0]);
  *g = e[1] + w * (e[3] - e[1]);
}

/* One half of a pre-integrated segment: its integrals from pf to pb and the change of colour
 * across it; its premultiplied colour (e) and opacity. With the colour linear from c - dc/2 to
 * c + dc/2 under a constant sigma, the emission is alpha (c + dc (g(tau) - 1/2)) exactly, g =
 * ((1 - e^-tau) / tau - e^-tau) / (1 - e^-tau): 1/2 when thin, towards 0 (the front's colour)
 * when thick. */
static inline float pre_half(const march *m, const float *tau_lut, const double pf[4], const double pb[4],
                             double inv_dx, float len, const float dc[3], float e[3])
{
  const double ds = pb[3] - pf[3];
  const float tau = (float)(ds * inv_dx) * len * m->step;
  if (!(tau > 0)) {
    e[0] = e[1] = e[2] = 0;
    return 0;
  }
  float alpha, g;
  tau_at(tau_lut, tau, &alpha, &g);
  const double inv = 1 / ds;
  for (int k = 0; k < 3; ++k) {
    float c = (float)((pb[k] - pf[k]) * inv) + dc[k] * (g - 0.5f);
    c = c < 0 ? 0 : c > 1 ? 1 : c;
    e[k] = alpha * c;
  }
  return alpha;
}

/* Pre-integration (Engel, Kraus, Ertl 2001) of a segment of len steps over which the value goes
 * linearly from vf to vb, from the integrals of sigma and of colour times sigma over the values
 * it crosses (no two-dimensional table): its optical depth exact; its colour from its two halves,
 * each the sigma-weighted mean of the colours it crosses corrected for its own attenuation with
 * the colour's change between the halves, the front half composited over the back. The cell
 * (at, f) for the gradient. */
static inline int emit_pre(march *m, const cast_ctx *cx, const int32_t dims[3], float vf, float vb, float len,
                           int64_t at, const float f[3], const double d[3])
{
  float xf = (vf - m->lut_lo) * m->scale, xb = (vb - m->lut_lo) * m->scale;
  /* values far beyond the table: a few table spans is as good as any, and keeps the sums finite */
  const float far = 4 * m->top;
  xf = xf < -far ? -far : xf > 2 * far ? 2 * far : xf;
  xb = xb < -far ? -far : xb > 2 * far ? 2 * far : xb;
  const float dx = xb - xf;
  if (dx > -0.0625f && dx < 0.0625f) /* within a sixteenth of an entry: the mean value's */
    return emit(m, dims, 0.5f * (vf + vb), len, at, f, d, 0);
  double pf[4], pm[4], pb[4];
  pre_at(m, cx->pre_lut, xf, pf);
  pre_at(m, cx->pre_lut, 0.5f * (xf + xb), pm);
  pre_at(m, cx->pre_lut, xb, pb);
  const double inv_dx = 1.0 / dx; /* the integrals over entries, per entry of the segment: sigma's mean */
  const double s1 = pm[3] - pf[3], s2 = pb[3] - pm[3];
  float dc[3] = {0, 0, 0}; /* the change of colour over half the segment: between the halves' means */
  if (s1 * inv_dx > 0 && s2 * inv_dx > 0)
    for (int k = 0; k < 3; ++k)
      dc[k] = (float)((pb[k] - pm[k]) / s2 - (pm[k] - pf[k]) / s1);
  float e1[3], e2[3];
  /* a half spans half the values over half the length: the same ratio as the whole */
  const float a1 = pre_half(m, cx->tau_lut, pf, pm, inv_dx, len, dc, e1),
              a2 = pre_half(m, cx->tau_lut, pm, pb, inv_dx, len, dc, e2);
  const float alpha = a1 + (1 - a1) * a2;
  if (!(alpha > 0))
    return 0;
  float c[3];
  for (int k = 0; k < 3; ++k)
    c[k] = (e1[k] + (1 - a1) * e2[k]) / alpha;
  return composite(m, dims, c, alpha, at, f, d);
}

/* The value at lattice coordinates (gx, gy, gz): trilinear, renormalised over the known corners
 * at the mesh's boundary (NaN outside it); the cell (*at, f) it lies in. */
static inline float value_at(const float *vals, const int32_t dims[3], float gx, float gy, float gz, int mx, int my,
                             int mz, int64_t sy, int64_t sz, int64_t *at, float f[3])
{
  *at = cell_at(gx, gy, gz, mx, my, mz, sy, sz, f);
  const float *p = vals + *at;
  const float a0 = p[0] + f[0] * (p[1] - p[0]), a1 = p[sy] + f[0] * (p[sy + 1] - p[sy]),
              a2 = p[sz] + f[0] * (p[sz + 1] - p[sz]), a3 = p[sy + sz] + f[0] * (p[sy + sz + 1] - p[sy + sz]);
  const float b0 = a0 + f[1] * (a1 - a0), b1 = a2 + f[1] * (a3 - a2);
  const float v = b0 + f[2] * (b1 - b0);
  if (v == v)
    return v;
  const double g[3] = {gx, gy, gz}; /* a corner outside the mesh: renormalise over the others */
  return sample(vals, dims, g);
}

static inline __attribute__((always_inline)) int march_any(const cast_ctx *cx, const sv_block *blk,
                                                            const uint8_t *flags, const sv_supervoxel *s,
                                                            const ray_steps *r, double ta, double tb, float *Tp,
                                                            float C[3], cast_counts *cnt, const int wide,
                                                            const int pre)
{
  const double ih = cx->inv_step;
  const int64_t k0 = first_step_from(r, (ta - r->t0) * ih), k1 = first_step_from(r, (tb - r->t0) * ih);
  if (k0 >= k1 && !pre) /* pre-integrated, a segment between two samples still has its piece */
    return 0;
  ++cnt->rays;
  const sv_bono *tree = flags ? blk->tree : NULL;
  /* lattice coordinates of step k's sample: base + (k - k0) D (the last step: a little less) */
  double base[3], D[3], invD[3];
  const double sk = (double)k0 + r->u;
  if (cx->uniform) { /* the ray's global lattice coordinates, less the block's offset (exact) */
    for (int k = 0; k < 3; ++k) {
      base[k] = r->p0[k] + sk * r->dp[k] - (double)s->offset[k];
      D[k] = r->dp[k];
      invD[k] = r->inv_dp[k];
    }
  } else {
    const double h = cx->step, *is = cx->inv_spacing[s->id], tk = r->t0 + sk * h;
    for (int k = 0; k < 3; ++k) {
      base[k] = (r->o[k] + tk * r->d[k] - s->lo[k]) * is[k];
      D[k] = r->d[k] * h * is[k];
      invD[k] = tree && D[k] != 0 ? 1.0 / D[k] : 0; /* for where the ray leaves tree nodes */
    }
  }
  const float bx = (float)base[0], by = (float)base[1], bz = (float)base[2];
  const float dx = (float)D[0], dy = (float)D[1], dz = (float)D[2];
  const int32_t *dims = s->dims;
  const int64_t sy = dims[0], sz = (int64_t)dims[0] * dims[1];
  const int mx = dims[0] - 2, my = dims[1] - 2, mz = dims[2] - 2;
  const float *vals = blk->values;
  const float last_shift = (float)(r->u * r->last - r->u); /* the last step's sample, before its whole-step place */
  const sv_transfer *tf = cx->tf;
  march m = {cx->step_lut, tf->lut, (float)(wide ? 0.5 * tf->lut_lo : tf->lut_lo),
             wide ? 2.0f * cx->lut_scale : cx->lut_scale, (float)(tf->lut_n - 1), tf->lut_n - 2,
             (float)cx->step, cx->o->termination, cx->o->shade ? blk->gradient : NULL, cx->o, *Tp, {C[0], C[1], C[2]}};
  int64_t samples = 0, skipped = 0;
  int64_t node_end = tree ? k0 : INT64_MAX; /* steps before this need no tree query */
  int done = 0;
  int64_t k = k0;
  /* pre-integration: the value at s_prev steps from t0, where the last piece ended (NaN: outside
   * the mesh); the first piece begins where the ray enters the segment */
  float prev = NAN;
  double s_prev = 0;
  const double s_last = (double)(r->n - 1) + r->u * r->last; /* the ray's last sample, in steps */
  if (pre) {
    s_prev = (ta - r->t0) * ih > 0 ? (ta - r->t0) * ih : 0;
    const float ja = (float)(s_prev - sk);
    int64_t at;
    float f[3];
    prev = value_at(vals, dims, bx + ja * dx, by + ja * dy, bz + ja * dz, mx, my, mz, sy, sz, &at, f);
    ++samples;
  }
  while (k < k1 && !done) {
    if (k >= node_end) {
      const float j = (float)(k - k0) + (k == r->n - 1 ? last_shift : 0.0f);
      const double g[3] = {base[0] + j * D[0], base[1] + j * D[1], base[2] + j * D[2]};
      const int32_t n = find_node(tree, flags, g);
      const sv_bono_node *nd = &tree->nodes[n];
      /* where the ray leaves the node, in steps from k0's sample */
      double je = (double)(k1 - k0);
      for (int a = 0; a < 3; ++a)
        if (D[a] != 0) {
          const double e = ((D[a] > 0 ? nd->hi[a] : nd->lo[a]) - base[a]) * invD[a];
          je = e < je ? e : je;
        }
      int64_t next = k0; /* the first step whose whole-step sample is beyond it: k0 + ceil(je) */
      if (je > 0) {
        const int64_t c = (int64_t)je;
        next += c + ((double)c < je);
      }
      next = next > k1 ? k1 : next;
      node_end = next > k + 1 ? next : k + 1;
      if (next > k + 1 && (flags[n] & NODE_SKIP)) {
        ++skipped;
        if (pre) { /* as if no node had been: the piece into its first sample, then on from its last */
          int64_t at;
          float f[3];
          const int last_jumped = next - 1 == r->n - 1; /* the ray's last, shorter step is in the node */
          const float j0 = (float)(k - k0), jp = (float)(next - 1 - k0) + (last_jumped ? last_shift : 0.0f);
          const float v0 = value_at(vals, dims, bx + j0 * dx, by + j0 * dy, bz + j0 * dz, mx, my, mz, sy, sz, &at, f);
          const float len = (float)((double)k + r->u - s_prev);
          if (v0 == v0 && prev == prev)
            done = emit_pre(&m, cx, dims, prev, v0, len, at, f, r->d);
          else if (v0 == v0 || prev == prev)
            done = emit(&m, dims, v0 == v0 ? v0 : prev, len, at, f, r->d, 0);
          prev = value_at(vals, dims, bx + jp * dx, by + jp * dy, bz + jp * dz, mx, my, mz, sy, sz, &at, f);
          s_prev = last_jumped ? s_last : (double)(next - 1) + r->u;
          samples += 2;
        }
        k = next;
        continue;
      }
      if (next > k + 1 && (flags[n] & NODE_HOMOGENEOUS)) { /* one step through the node */
        const float len = (float)(next - k) - (next == r->n ? (float)(1 - r->last) : 0.0f);
        const float jm = (float)(k - k0) + 0.5f * (float)(next - k - 1); /* for the gradient */
        float f[3];
        const int64_t at = cell_at(bx + jm * dx, by + jm * dy, bz + jm * dz, mx, my, mz, sy, sz, f);
        ++samples;
        const float mean = 0.5f * (nd->vmin + nd->vmax);
        done = emit(&m, dims, mean, len, at, f, r->d, wide);
        k = next;
        continue;
      }
    }
    const int is_last = k == r->n - 1;
    const float j = (float)(k - k0) + (is_last ? last_shift : 0.0f);
    float f[3];
    int64_t at;
    float v;
    if (pre) {
      v = value_at(vals, dims, bx + j * dx, by + j * dy, bz + j * dz, mx, my, mz, sy, sz, &at, f);
    } else { /* as value_at, written out: the common path keeps its registers */
      at = cell_at(bx + j * dx, by + j * dy, bz + j * dz, mx, my, mz, sy, sz, f);
      const float *p = vals + at;
      const float a0 = p[0] + f[0] * (p[1] - p[0]), a1 = p[sy] + f[0] * (p[sy + 1] - p[sy]),
                  a2 = p[sz] + f[0] * (p[sz + 1] - p[sz]), a3 = p[sy + sz] + f[0] * (p[sy + sz + 1] - p[sy + sz]);
      const float b0 = a0 + f[1] * (a1 - a0), b1 = a2 + f[1] * (a3 - a2);
      v = b0 + f[2] * (b1 - b0);
      if (v != v) { /* a corner outside the mesh: renormalise over the others */
        const double g[3] = {bx + j * dx, by + j * dy, bz + j * dz};
        v = sample(vals, dims, g);
      }
    }
    ++samples;
    ++k;
    if (!pre) {
      if (v == v)
        done = emit(&m, dims, v, is_last ? (float)r->last : 1.0f, at, f, r->d, wide);
      continue;
    }
    /* pre-integrated: the piece from the last one's end to this sample, the value linear over it
     * (one value alone where the other is outside the mesh) */
    const double sk1 = is_last ? s_last : (double)(k - 1) + r->u;
    const float len = (float)(sk1 - s_prev);
    if (v == v)
      done = prev == prev ? emit_pre(&m, cx, dims, prev, v, len, at, f, r->d) : emit(&m, dims, v, len, at, f, r->d, 0);
    else if (prev == prev)
      done = emit(&m, dims, prev, len, at, f, r->d, 0);
    prev = v;
    s_prev = sk1;
  }
  if (pre && !done) { /* the last piece: on to where the ray leaves the segment */
    const double sb0 = (tb - r->t0) * ih, sb = sb0 < (double)(r->n - 1) + r->last ? sb0 : (double)(r->n - 1) + r->last;
    if (sb > s_prev) {
      const float je = (float)(sb - sk), len = (float)(sb - s_prev);
      int64_t ae;
      float fe[3];
      const float ve = value_at(vals, dims, bx + je * dx, by + je * dy, bz + je * dz, mx, my, mz, sy, sz, &ae, fe);
      ++samples;
      if (ve == ve)
        done = prev == prev ? emit_pre(&m, cx, dims, prev, ve, len, ae, fe, r->d) : emit(&m, dims, ve, len, ae, fe, r->d, 0);
      else if (prev == prev)
        done = emit(&m, dims, prev, len, ae, fe, r->d, 0);
    }
  }
  cnt->terminated += done;
  *Tp = m.T;
  C[0] = m.C[0];
  C[1] = m.C[1];
  C[2] = m.C[2];
  cnt->samples += samples;
  cnt->skipped += skipped;
  return done;
}

/* The rare copies out of line, so the common one is laid out alone. */
static __attribute__((noinline)) int march_wide(const cast_ctx *cx, const sv_block *blk, const uint8_t *flags,
                                                const sv_supervoxel *s, const ray_steps *r, double ta, double tb,
                                                float *Tp, float C[3], cast_counts *cnt)
{
  return march_any(cx, blk, flags, s, r, ta, tb, Tp, C, cnt, 1, 0);
}

static __attribute__((noinline)) int march_pre(const cast_ctx *cx, const sv_block *blk, const uint8_t *flags,
                                               const sv_supervoxel *s, const ray_steps *r, double ta, double tb,
                                               float *Tp, float C[3], cast_counts *cnt)
{
  return march_any(cx, blk, flags, s, r, ta, tb, Tp, C, cnt, 0, 1);
}

int march_segment(const cast_ctx *cx, const sv_block *blk, const uint8_t *flags, const sv_supervoxel *s,
                  const ray_steps *r, double ta, double tb, float *Tp, float C[3], cast_counts *cnt)
{
  if (cx->tf->lut_hi - cx->tf->lut_lo > FLT_MAX) /* pre-integration is off there (frame_setup) */
    return march_wide(cx, blk, flags, s, r, ta, tb, Tp, C, cnt);
  if (cx->pre_lut)
    return march_pre(cx, blk, flags, s, r, ta, tb, Tp, C, cnt);
  return march_any(cx, blk, flags, s, r, ta, tb, Tp, C, cnt, 0, 0);
}

/* The sample offset of pixel (x, y) in [0, 1): a hash, so the same on every thread and rank. */
static double pixel_offset(const sv_render_options *o, int x, int y)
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
int ray_segment(const cast_ctx *cx, const sv_supervoxel *s, const ray_steps *r, double *t0, double *t1)
{
  if (!ray_box(r->o, r->inv_d, s->lo, s->hi, cx->closed_hi[s->id], t0, t1))
    return 0;
  if (*t0 < 0)
    *t0 = 0; /* the eye inside the box */
  return *t1 > *t0;
}

int ray_steps_init(const cast_ctx *cx, int x, int y, ray_steps *r)
{
  sv_view_ray(cx->view, x + 0.5, y + 0.5, r->o, r->d);
  r->u = pixel_offset(cx->o, x, y);
  static const int closed[3] = {1, 1, 1};
  inverse_direction(r->d, r->inv_d);
  double ta, tb;
  if (!ray_box(r->o, r->inv_d, cx->lo, cx->hi, closed, &ta, &tb))
    return 0;
  r->t0 = ta > 0 ? ta : 0;
  r->t1 = tb;
  const double len = (tb - r->t0) * cx->inv_step;
  if (!(len > 0))
    return 0;
  if (cx->uniform)
    for (int k = 0; k < 3; ++k) {
      r->p0[k] = (r->o[k] + r->t0 * r->d[k] - cx->origin[k]) * cx->inv_lattice[k];
      r->dp[k] = r->d[k] * cx->step * cx->inv_lattice[k];
      r->inv_dp[k] = r->inv_d[k] * cx->inv_step / cx->inv_lattice[k];
    }
  const double n = ceil(len);
  r->n = (int64_t)n;
  r->last = len - (n - 1);
  return 1;
}

int composite_hits(const cast_ctx *cx, const sv_scene_hit *h, int n, float *T, float C[3])
{
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k)
      C[k] += *T * h[i].rgba[k];
    *T *= 1 - h[i].rgba[3];
    if (*T <= 0 || *T < cx->o->termination)
      return 1;
  }
  return 0;
}

int march_hits(const cast_ctx *cx, const sv_block *blk, const uint8_t *flags, const sv_supervoxel *s,
               const ray_steps *r, double ta, double tb, const sv_scene_hit *h, int n, float *T, float C[3],
               cast_counts *cnt)
{
  double t = ta;
  for (int i = 0; i < n; ++i) {
    const double th = h[i].t < t ? t : h[i].t > tb ? tb : h[i].t;
    if (th > t && march_segment(cx, blk, flags, s, r, t, th, T, C, cnt))
      return 1;
    if (composite_hits(cx, &h[i], 1, T, C))
      return 1;
    t = th;
  }
  return tb > t && march_segment(cx, blk, flags, s, r, t, tb, T, C, cnt);
}

void cast_block_pixel(const cast_ctx *cx, const sv_block *blk, const uint8_t *flags, const sv_supervoxel *s, int x,
                      int y, float out[4], float *depth, cast_counts *cnt)
{
  ray_steps r;
  const int hit = ray_steps_init(cx, x, y, &r);
  cast_block_ray(cx, blk, flags, s, x, y, hit ? &r : NULL, out, depth, cnt);
}

void cast_block_ray(const cast_ctx *cx, const sv_block *blk, const uint8_t *flags, const sv_supervoxel *s, int x,
                    int y, const ray_steps *r, float out[4], float *depth, cast_counts *cnt)
{
  out[0] = out[1] = out[2] = out[3] = 0;
  *depth = INFINITY;
  /* the surface hits in this supervoxel (every rank finds the same) */
  const sv_scene_hit *all;
  const int32_t *owner;
  sv_scene_hit mine[8];
  int nh = 0;
  const int na = pixel_hits(cx, x, y, &all, &owner);
  for (int i = 0; i < na && nh < 8; ++i)
    if (owner[i] == s->id)
      mine[nh++] = all[i];
  double t0, t1;
  float T = 1, C[3] = {0, 0, 0};
  if (!r || !ray_segment(cx, s, r, &t0, &t1)) {
    if (nh == 0) /* a hit on a face the ray only grazes: drawn all the same */
      return;
    *depth = (float)mine[0].t;
    composite_hits(cx, mine, nh, &T, C);
    put_pixel(out, C, T);
    return;
  }
  *depth = (float)t0;
  if (nh)
    march_hits(cx, blk, flags, s, r, t0, t1, mine, nh, &T, C, cnt);
  else
    march_segment(cx, blk, flags, s, r, t0, t1, &T, C, cnt);
  put_pixel(out, C, T);
}

void cast_tile(const cast_ctx *cx, const sv_block *blk, const uint8_t *flags, const sv_supervoxel *s,
               const sv_subimage *sub, int x0, int y0, int x1, int y1, cast_counts *cnt)
{
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      const int64_t p = (int64_t)(y - sub->y0) * sub->w + (x - sub->x0);
      cast_block_pixel(cx, blk, flags, s, x, y, &sub->rgba[4 * p], &sub->depth[p], cnt);
    }
}
