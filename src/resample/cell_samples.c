/* The samples of one block that lie in one cell.
 *
 * Each cell gets an affine model of its map at its centre, x ~ x0 + J (pc - pc0), and a bound
 * on how far the true parametric point can be from the model's: the nonlinear remainder is
 * multilinear, so it is largest at the parametric domain's vertices, and margin =
 * |J^-1| * max|remainder|. The model's pc steps by a constant from sample to sample, which
 * filters the cell's bounding box for a few additions per sample; for a sample that passes,
 * a tetrahedron's (or an affine hexahedron's, wedge's) model pc computed from the sample's own
 * position is the answer, and other cells refine it by Newton's method. The guess depends only on the cell and the sample, so blocks
 * sharing a sample compute it identically, to the last bit. */
#include "resample/cell_samples.h"

#include "supervox/cell.h"

#include <math.h>
#include <string.h>

#define MAX2(a, b) ((a) > (b) ? (a) : (b))
#define MIN2(a, b) ((a) < (b) ? (a) : (b))

static void poly_coefficients(int type, const double (*X)[3], double a[8][3]);

/* Parametric domain vertices (where the remainder peaks) and the domain as g . pc >= c. */
static int domain_vertices(int type, double v[8][3])
{
  static const double cube[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  switch (type) {
  case SV_TETRA:
  case SV_WEDGE: {
    const int n = sv_cell_nodes(type);
    for (int i = 0; i < n; ++i)
      sv_cell_node_pcoords(type, i, v[i]);
    return n;
  }
  default:
    memcpy(v, cube, sizeof cube);
    return 8;
  }
}

int cell_affine_init(int type, const double (*X)[3], cell_affine *a)
{
  const int n = sv_cell_nodes(type);
  double d[3 * SV_CELL_MAX_NODES], J[3][3] = {{0}};
  sv_cell_center_pcoords(type, a->pc0);
  sv_cell_map(type, X, a->pc0, a->x0);
  sv_cell_shape_derivs(type, a->pc0, d);
  for (int k = 0; k < 3; ++k)
    for (int i = 0; i < n; ++i)
      for (int c = 0; c < 3; ++c)
        J[c][k] += d[k * n + i] * X[i][c];
  const double det = J[0][0] * (J[1][1] * J[2][2] - J[1][2] * J[2][1]) - J[0][1] * (J[1][0] * J[2][2] - J[1][2] * J[2][0]) +
                     J[0][2] * (J[1][0] * J[2][1] - J[1][1] * J[2][0]);
  double h = 0;
  for (int i = 1; i < n; ++i)
    for (int c = 0; c < 3; ++c)
      h = MAX2(h, fabs(X[i][c] - X[0][c]));
  if (!(fabs(det) > 1e-13 * h * h * h))
    return 0;
  a->ainv[0][0] = (J[1][1] * J[2][2] - J[1][2] * J[2][1]) / det;
  a->ainv[0][1] = (J[0][2] * J[2][1] - J[0][1] * J[2][2]) / det;
  a->ainv[0][2] = (J[0][1] * J[1][2] - J[0][2] * J[1][1]) / det;
  a->ainv[1][0] = (J[1][2] * J[2][0] - J[1][0] * J[2][2]) / det;
  a->ainv[1][1] = (J[0][0] * J[2][2] - J[0][2] * J[2][0]) / det;
  a->ainv[1][2] = (J[0][2] * J[1][0] - J[0][0] * J[1][2]) / det;
  a->ainv[2][0] = (J[1][0] * J[2][1] - J[1][1] * J[2][0]) / det;
  a->ainv[2][1] = (J[0][1] * J[2][0] - J[0][0] * J[2][1]) / det;
  a->ainv[2][2] = (J[0][0] * J[1][1] - J[0][1] * J[1][0]) / det;
  /* The remainder x(pc) - model(pc) at the domain's vertices: the nodes themselves, and for
   * the pyramid the cube's corners (those at t = 1 all map to the apex); per world axis. */
  double v[8][3], rem[3] = {0, 0, 0};
  const int nv = type == SV_TETRA ? 0 : domain_vertices(type, v);
  for (int q = 0; q < nv; ++q) {
    const double *x = type == SV_PYRAMID ? X[q < 4 ? q : 4] : X[q];
    for (int c = 0; c < 3; ++c) {
      double model = a->x0[c];
      for (int k = 0; k < 3; ++k)
        model += J[c][k] * (v[q][k] - a->pc0[k]);
      rem[c] = MAX2(rem[c], fabs(x[c] - model));
    }
  }
  /* |pc - model pc|_k <= sum_c |J^-1[k][c]| rem[c]: the largest over k is the margin. The
   * wedge's slanted face r + s = 1 tests a sum, whose error needs its own bound. */
  double bound = 0;
  for (int k = 0; k < 3; ++k)
    bound = MAX2(bound, fabs(a->ainv[k][0]) * rem[0] + fabs(a->ainv[k][1]) * rem[1] + fabs(a->ainv[k][2]) * rem[2]);
  if (type == SV_WEDGE) {
    double rs = 0;
    for (int c = 0; c < 3; ++c)
      rs += fabs(a->ainv[0][c] + a->ainv[1][c]) * rem[c];
    bound = MAX2(bound, rs);
  }
  const double worst = MAX2(MAX2(rem[0], rem[1]), rem[2]);
  a->exact = type == SV_TETRA || worst <= 1e-13 * h;
  a->h = h;
  if (!a->exact)
    poly_coefficients(type, X, a->poly);
  a->margin = a->exact ? 0.0 : 1.01 * bound + 1e-12;
  a->type = type;
  return 1;
}

/* Distance outside the parametric domain (0 inside): sv_cell_pcoords_outside, inlined. */
static inline double outside(int type, const double pc[3])
{
  const double r = pc[0], s = pc[1], t = pc[2];
  double o = MAX2(MAX2(-r, -s), -t);
  switch (type) {
  case SV_TETRA: o = MAX2(o, r + s + t - 1.0); break;
  case SV_WEDGE: o = MAX2(MAX2(o, r + s - 1.0), t - 1.0); break;
  default: o = MAX2(MAX2(o, r - 1.0), MAX2(s - 1.0, t - 1.0));
  }
  return o > 0.0 ? o : 0.0;
}

static void model_pc(const cell_affine *a, const double p[3], double pc[3])
{
  const double dx = p[0] - a->x0[0], dy = p[1] - a->x0[1], dz = p[2] - a->x0[2];
  for (int k = 0; k < 3; ++k)
    pc[k] = a->pc0[k] + a->ainv[k][0] * dx + a->ainv[k][1] * dy + a->ainv[k][2] * dz;
}

/* Hexahedra, wedges and pyramids alike map pc to x = a0 + a1 r + a2 s + a3 t + a4 rs + a5 rt +
 * a6 st + a7 rst (VTK's shape functions multiplied out), which makes a Newton step a few dozen
 * operations. */
static void poly_coefficients(int type, const double (*X)[3], double a[8][3])
{
  for (int c = 0; c < 3; ++c) {
    const double x0 = X[0][c], x1 = X[1][c], x2 = X[2][c], x3 = X[3][c];
    if (type == SV_HEXAHEDRON) {
      const double x4 = X[4][c], x5 = X[5][c], x6 = X[6][c], x7 = X[7][c];
      a[0][c] = x0; a[1][c] = x1 - x0; a[2][c] = x3 - x0; a[3][c] = x4 - x0;
      a[4][c] = x0 - x1 + x2 - x3; a[5][c] = x0 - x1 - x4 + x5; a[6][c] = x0 - x3 - x4 + x7;
      a[7][c] = -x0 + x1 - x2 + x3 + x4 - x5 + x6 - x7;
    } else if (type == SV_WEDGE) {
      const double x4 = X[4][c], x5 = X[5][c];
      a[0][c] = x0; a[1][c] = x1 - x0; a[2][c] = x2 - x0; a[3][c] = x3 - x0;
      a[4][c] = 0.0; a[5][c] = x0 - x1 - x3 + x4; a[6][c] = x0 - x2 - x3 + x5; a[7][c] = 0.0;
    } else { /* pyramid: (1 - t) * bilinear base + t * apex */
      const double x4 = X[4][c];
      a[0][c] = x0; a[1][c] = x1 - x0; a[2][c] = x3 - x0; a[3][c] = x4 - x0;
      a[4][c] = x0 - x1 + x2 - x3; a[5][c] = -(x1 - x0); a[6][c] = -(x3 - x0); a[7][c] = -(x0 - x1 + x2 - x3);
    }
  }
}

/* The samples i in [0, n) of a scanline whose model pc, P + i * S, can pass the filter (the
 * domain, widened by `slack`, as half-spaces g . pc <= c): an interval. The caller widens
 * slack beyond its per-sample test's, so rounding here cannot drop a sample. Returns 0 for an
 * empty row. */
static int row_span(int type, const double P[3], const double S[3], double slack, int64_t n, int64_t *lo, int64_t *hi)
{
  static const double g[7][3] = {{-1, 0, 0}, {0, -1, 0}, {0, 0, -1}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 1}};
  static const double c[7] = {0, 0, 0, 1, 1, 1, 1};
  /* tetra: the three faces at 0 and r + s + t <= 1; wedge: r + s <= 1 (as r + s + 0 t, below)
   * and t <= 1; hexahedron and pyramid: the unit cube */
  static const int tetra[] = {0, 1, 2, 6, -1}, wedge[] = {0, 1, 2, 5, 7, -1}, cube[] = {0, 1, 2, 3, 4, 5, -1};
  const int *h = type == SV_TETRA ? tetra : type == SV_WEDGE ? wedge : cube;
  double a = 0, b = (double)(n - 1);
  for (; *h >= 0; ++h) {
    double gp, gs, cm;
    if (*h == 7) { /* r + s <= 1 */
      gp = P[0] + P[1];
      gs = S[0] + S[1];
      cm = 1;
    } else {
      gp = g[*h][0] * P[0] + g[*h][1] * P[1] + g[*h][2] * P[2];
      gs = g[*h][0] * S[0] + g[*h][1] * S[1] + g[*h][2] * S[2];
      cm = c[*h];
    }
    const double room = cm + slack - gp; /* need i * gs <= room */
    if (gs > 0)
      b = MIN2(b, floor(room / gs));
    else if (gs < 0)
      a = MAX2(a, ceil(room / gs));
    else if (room < 0)
      return 0;
    if (!(a <= b))
      return 0;
  }
  *lo = (int64_t)MAX2(a, 0.0);
  *hi = (int64_t)MIN2(b, (double)(n - 1));
  return *lo <= *hi;
}

/* Sample (i, j, k) of the block less the cell's corner, the origin less the corner first: a mesh
 * far from 0 (coordinates of 1e12) has both large, and their difference is exact, where the
 * sample's own position would round to 1e-4 and boundary samples fall outside the mesh. Blocks
 * sharing a sample have its global index, the origin and the corner alike: the same bits. */
static inline void sample_local(const sv_supervoxel *s, int64_t i, int64_t j, int64_t k, const double *corner,
                                double p[3])
{
  p[0] = (s->origin[0] - corner[0]) + (double)(s->offset[0] + i) * s->spacing[0];
  p[1] = (s->origin[1] - corner[1]) + (double)(s->offset[1] + j) * s->spacing[1];
  p[2] = (s->origin[2] - corner[2]) + (double)(s->offset[2] + k) * s->spacing[2];
}

typedef enum { POLY_INSIDE, POLY_OUTSIDE, POLY_UNSURE } poly_result;

/* Newton on the polynomial map from pc. UNSURE when it cannot decide (the caller then asks
 * sv_cell_locate_from, which has the robust fallbacks). */
static poly_result poly_newton(int type, const double a[8][3], const double p[3], double h, double tol, double pc[3])
{
  double r = pc[0], s = pc[1], t = pc[2];
  for (int it = 0; it < 12; ++it) {
    double res[3], J[3][3];
    for (int c = 0; c < 3; ++c) {
      const double dr = a[1][c] + s * a[4][c] + t * a[5][c] + s * t * a[7][c];
      J[c][0] = dr;
      J[c][1] = a[2][c] + r * a[4][c] + t * a[6][c] + r * t * a[7][c];
      J[c][2] = a[3][c] + r * a[5][c] + s * a[6][c] + r * s * a[7][c];
      res[c] = a[0][c] + r * dr + s * (a[2][c] + t * a[6][c]) + t * a[3][c] - p[c];
    }
    const double c0 = J[1][1] * J[2][2] - J[1][2] * J[2][1], c1 = J[1][2] * J[2][0] - J[1][0] * J[2][2],
                 c2 = J[1][0] * J[2][1] - J[1][1] * J[2][0];
    const double det = J[0][0] * c0 + J[0][1] * c1 + J[0][2] * c2;
    if (!(fabs(det) > 1e-12 * h * h * h))
      return POLY_UNSURE;
    const double inv = 1.0 / det;
    const double d0 = (c0 * res[0] + (J[0][2] * J[2][1] - J[0][1] * J[2][2]) * res[1] +
                       (J[0][1] * J[1][2] - J[0][2] * J[1][1]) * res[2]) * inv;
    const double d1 = (c1 * res[0] + (J[0][0] * J[2][2] - J[0][2] * J[2][0]) * res[1] +
                       (J[0][2] * J[1][0] - J[0][0] * J[1][2]) * res[2]) * inv;
    const double d2 = (c2 * res[0] + (J[0][1] * J[2][0] - J[0][0] * J[2][1]) * res[1] +
                       (J[0][0] * J[1][1] - J[0][1] * J[1][0]) * res[2]) * inv;
    r -= d0;
    s -= d1;
    t -= d2;
    pc[0] = r;
    pc[1] = s;
    pc[2] = t;
    const double moved = fabs(d0) + fabs(d1) + fabs(d2);
    /* Quadratic convergence: after a step of 1e-6 the error left is of order 1e-12, far below
     * the single precision pc is kept in. */
    if (moved < 1e-6)
      return outside(type, pc) <= tol ? POLY_INSIDE : POLY_OUTSIDE;
    if (moved < 0.1 && outside(type, pc) > tol + 4.0 * moved)
      return POLY_OUTSIDE; /* the steps to come cannot bring it back */
    if (moved > 10.0)
      return POLY_UNSURE;
  }
  return POLY_UNSURE;
}

void cell_samples(cell_scan *w, int64_t c, const double (*X)[3], const cell_affine *a, const double *corner,
                  const int64_t r[3][2])
{
  const sv_supervoxel *sv = w->sv;
  const int64_t nx = sv->dims[0], nxy = nx * sv->dims[1];
  const double slack = w->tol + a->margin;
  /* The model's pc steps by a constant along each axis: a cheap filter (with room for the
   * stepping's rounding); samples that pass are decided from their own position, exactly. */
  double p[3], base[3], step[3][3];
  sample_local(sv, r[0][0], r[1][0], r[2][0], corner, p);
  model_pc(a, p, base);
  for (int d = 0; d < 3; ++d)
    for (int q = 0; q < 3; ++q)
      step[d][q] = a->ainv[q][d] * sv->spacing[d];
  const double filter = slack + 1e-9;
  for (int64_t k = r[2][0]; k <= r[2][1]; ++k) {
    double pk[3];
    for (int q = 0; q < 3; ++q)
      pk[q] = base[q] + (double)(k - r[2][0]) * step[2][q];
    for (int64_t j = r[1][0]; j <= r[1][1]; ++j) {
      double pj[3];
      for (int q = 0; q < 3; ++q)
        pj[q] = pk[q] + (double)(j - r[1][0]) * step[1][q];
      /* the last sample of this scanline found inside the cell, for a warm start */
      int64_t last_in = -2;
      double last_pc[3] = {0, 0, 0};
      const int face_jk = j == 0 || j == sv->dims[1] - 1 || k == 0 || k == sv->dims[2] - 1;
      int64_t i0, i1;
      if (!row_span(a->type, pj, step[0], filter + 1e-9, r[0][1] - r[0][0] + 1, &i0, &i1))
        continue;
      for (int64_t i = r[0][0] + i0; i <= r[0][0] + i1; ++i) {
        double pi[3];
        for (int q = 0; q < 3; ++q)
          pi[q] = pj[q] + (double)(i - r[0][0]) * step[0][q];
        w->tests++;
        if (outside(a->type, pi) > filter)
          continue;
        const int64_t s = i + nx * j + nxy * k;
        if (w->cell[s] >= 0)
          continue; /* the first cell holding a sample keeps it */
        double pc[3];
        sample_local(sv, i, j, k, corner, p);
        model_pc(a, p, pc);
        const double out = outside(a->type, pc);
        if (out > slack)
          continue;
        if (!a->exact) {
          /* Interior samples start from the previous sample's answer plus one step (nearly the
           * answer: Newton needs a step or two); samples on the block's faces start from the
           * model, which depends on nothing but the cell and the sample, so the blocks sharing
           * them agree to the last bit. */
          if (last_in == i - 1 && !face_jk && i != 0 && i != nx - 1)
            for (int q = 0; q < 3; ++q)
              pc[q] = last_pc[q] + step[0][q];
          w->newton++;
          const poly_result pr = poly_newton(a->type, a->poly, p, a->h, w->tol, pc);
          if (pr == POLY_OUTSIDE)
            continue;
          if (pr == POLY_UNSURE) {
            model_pc(a, p, pc);
            if (sv_cell_locate_from(a->type, X, p, w->tol, pc, NULL) != SV_CELL_INSIDE)
              continue;
          }
          last_in = i;
          memcpy(last_pc, pc, sizeof pc);
        } else if (out > w->tol) {
          continue;
        }
        w->cell[s] = (int32_t)c;
        for (int q = 0; q < 3; ++q)
          w->pc[3 * s + q] = (float)pc[q];
      }
    }
  }
}
