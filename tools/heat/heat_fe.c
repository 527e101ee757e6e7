/* Explicit linear finite elements with lumped mass (heat.h). */
#include "heat.h"

#include "supervox/cell.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* 3x3 determinant and inverse (rows of a). */
static double inverse3(const double a[3][3], double inv[3][3])
{
  const double det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
                     a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
  if (det == 0)
    return 0;
  const double r = 1.0 / det;
  inv[0][0] = r * (a[1][1] * a[2][2] - a[1][2] * a[2][1]);
  inv[0][1] = r * (a[0][2] * a[2][1] - a[0][1] * a[2][2]);
  inv[0][2] = r * (a[0][1] * a[1][2] - a[0][2] * a[1][1]);
  inv[1][0] = r * (a[1][2] * a[2][0] - a[1][0] * a[2][2]);
  inv[1][1] = r * (a[0][0] * a[2][2] - a[0][2] * a[2][0]);
  inv[1][2] = r * (a[0][2] * a[1][0] - a[0][0] * a[1][2]);
  inv[2][0] = r * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
  inv[2][1] = r * (a[0][1] * a[2][0] - a[0][0] * a[2][1]);
  inv[2][2] = r * (a[0][0] * a[1][1] - a[0][1] * a[1][0]);
  return det;
}

/* Cell c's stiffness k (n x n) and its volume; 0 volume for a flat or inverted cell. */
static double element(const sv_mesh *m, int64_t c, double k[8][8], int *nn)
{
  double X[SV_CELL_MAX_NODES][3], origin[3];
  const int type = m->cell_types[c];
  memcpy(origin, m->points + 3 * m->cell_conn[m->cell_offsets[c]], sizeof origin);
  const int n = sv_mesh_cell_coords(m, c, origin, X);
  *nn = n;
  const double volume = sv_cell_signed_volume(type, (const double(*)[3])X);
  if (!(volume > 0))
    return 0;
  double centre[3], g[8][8][3], det[8], sum = 0, sign = 0;
  sv_cell_center_pcoords(type, centre);
  for (int q = 0; q < n; ++q) { /* one point between the centre and each corner */
    double pc[3], node[3], d[3 * SV_CELL_MAX_NODES], J[3][3] = {{0}}, inv[3][3] = {{0}};
    sv_cell_node_pcoords(type, q, node);
    for (int a = 0; a < 3; ++a)
      pc[a] = 0.5 * (centre[a] + node[a]);
    sv_cell_shape_derivs(type, pc, d);
    for (int i = 0; i < n; ++i) /* J[a][b] = d x_a / d pc_b */
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b)
          J[a][b] += X[i][a] * d[b * n + i];
    det[q] = inverse3(J, inv); /* VTK's parametric axes are left-handed in some types: one sign a cell */
    if (q == 0)
      sign = det[0] > 0 ? 1 : -1;
    if (!(det[q] * sign > 0))
      return 0;
    det[q] = fabs(det[q]);
    sum += det[q];
    for (int i = 0; i < n; ++i) /* grad N_i = J^-T dN_i/dpc */
      for (int a = 0; a < 3; ++a)
        g[q][i][a] = inv[0][a] * d[0 * n + i] + inv[1][a] * d[1 * n + i] + inv[2][a] * d[2 * n + i];
  }
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      double s = 0;
      for (int q = 0; q < n; ++q)
        s += det[q] * (g[q][i][0] * g[q][j][0] + g[q][i][1] * g[q][j][1] + g[q][i][2] * g[q][j][2]);
      k[i][j] = s * volume / sum; /* the weights sum to the cell's volume */
    }
  return volume;
}

sv_status heat_fe_setup(const sv_mesh *m, const uint8_t *partial, heat_fe *fe)
{
  memset(fe, 0, sizeof *fe);
  fe->m = m;
  const int64_t np = m->npoints, nc = m->ncells;
  fe->mass = calloc((size_t)np + 1, sizeof *fe->mass);
  fe->y = calloc((size_t)np + 1, sizeof *fe->y);
  fe->koff = malloc(sizeof *fe->koff * (size_t)(nc + 1));
  double *row = calloc((size_t)np + 1, sizeof *row); /* sum of |K_ij| over the row, for the bound */
  if (!fe->mass || !fe->y || !fe->koff || !row) {
    free(row);
    heat_fe_free(fe);
    return sv_error(SV_ERR_NOMEM, "heat: out of memory for %lld points", (long long)np);
  }
  fe->koff[0] = 0;
  for (int64_t c = 0; c < nc; ++c) {
    const int n = sv_cell_nodes(m->cell_types[c]);
    fe->koff[c + 1] = fe->koff[c] + (int64_t)n * n;
  }
  fe->ke = malloc(sizeof *fe->ke * (size_t)(fe->koff[nc] + 1));
  if (!fe->ke) {
    free(row);
    heat_fe_free(fe);
    return sv_error(SV_ERR_NOMEM, "heat: out of memory for the element matrices");
  }
  int64_t bad = -1;
  for (int64_t c = 0; c < nc && bad < 0; ++c) {
    double k[8][8];
    int n;
    const double v = element(m, c, k, &n);
    if (!(v > 0)) {
      bad = c;
      break;
    }
    const int64_t *ids = m->cell_conn + m->cell_offsets[c];
    for (int i = 0; i < n; ++i) {
      fe->mass[ids[i]] += v / n;
      for (int j = 0; j < n; ++j) {
        fe->ke[fe->koff[c] + i * n + j] = (float)k[i][j];
        row[ids[i]] += fabs(k[i][j]);
      }
    }
  }
  if (bad >= 0) {
    free(row);
    heat_fe_free(fe);
    return sv_error(SV_ERR_ARG, "heat: cell %lld is flat or inverted", (long long)bad);
  }
  double lambda = 0; /* Gershgorin: every eigenvalue of M^-1 K is below max_i row_i / M_i */
  for (int64_t i = 0; i < np; ++i)
    if (fe->mass[i] > 0 && !(partial && partial[i]))
      lambda = fmax(lambda, row[i] / fe->mass[i]);
  free(row);
  fe->dt_max = lambda > 0 ? 2.0 / lambda : INFINITY;
  return SV_OK;
}

void heat_fe_step(heat_fe *fe, double kappa, double dt, double *u)
{
  const sv_mesh *m = fe->m;
  double *y = fe->y;
  const int64_t np = m->npoints, nc = m->ncells;
#pragma omp parallel
  {
#pragma omp for schedule(static)
    for (int64_t i = 0; i < np; ++i)
      y[i] = 0;
#pragma omp for schedule(static)
    for (int64_t c = 0; c < nc; ++c) {
      const int64_t *ids = m->cell_conn + m->cell_offsets[c];
      const int n = (int)(m->cell_offsets[c + 1] - m->cell_offsets[c]);
      const float *k = fe->ke + fe->koff[c];
      for (int i = 0; i < n; ++i) {
        double s = 0;
        for (int j = 0; j < n; ++j)
          s += (double)k[i * n + j] * u[ids[j]];
#pragma omp atomic
        y[ids[i]] += s;
      }
    }
#pragma omp for schedule(static)
    for (int64_t i = 0; i < np; ++i)
      if (fe->mass[i] > 0)
        u[i] -= dt * kappa * y[i] / fe->mass[i];
  }
}

void heat_fe_free(heat_fe *fe)
{
  free(fe->mass);
  free(fe->ke);
  free(fe->koff);
  free(fe->y);
  memset(fe, 0, sizeof *fe);
}
