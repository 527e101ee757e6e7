/* The heat example's solver: explicit finite elements on a piece of a hybrid mesh. */
#pragma once

#include "supervox/mesh.h"

#include <mpi.h>

/* Linear (trilinear, wedge, pyramid) finite elements with a lumped mass matrix: each cell's
 * stiffness is integrated at one point between its centre and each corner, weighted by the
 * Jacobian so the weights sum to the cell's volume. Insulated walls. */
typedef struct heat_fe {
  const sv_mesh *m;
  double *mass;        /* lumped, per point (complete where every cell of the point is in the piece) */
  float *ke;           /* per cell, its n x n stiffness at ke[koff[c]..] */
  int64_t *koff;
  double *y;           /* K u, per point */
  double dt_max;       /* explicit stability bound of this piece (Gershgorin) */
} heat_fe;

/* The element matrices and masses of m's cells; SV_ERR_ARG for an inverted or flat cell. The
 * stability bound leaves out the points partial flags (NULL: none), whose cells are not all here. */
sv_status heat_fe_setup(const sv_mesh *m, const uint8_t *partial, heat_fe *fe);
/* u += dt kappa M^-1 (-K u) at every point (points whose cells are not all in the piece get
 * wrong values: the halo replaces them). */
void heat_fe_step(heat_fe *fe, double kappa, double dt, double *u);
void heat_fe_free(heat_fe *fe);

/* The points of a piece that only its overlap (ghost) cells use get their values from the rank
 * that owns a cell using them (the lowest such rank). */
typedef struct heat_halo {
  MPI_Comm comm;
  int size;
  int *send_counts, *send_displs, *recv_counts, *recv_displs;
  int64_t *send_points, *recv_points; /* local point numbers */
  double *send_buf, *recv_buf;
} heat_halo;

/* Collective. needs[i] != 0: point i takes its value from another rank. */
sv_status heat_halo_setup(MPI_Comm comm, const sv_mesh *m, const uint8_t *needs, heat_halo *h);
/* Collective. */
sv_status heat_halo_exchange(heat_halo *h, double *u);
void heat_halo_free(heat_halo *h);
