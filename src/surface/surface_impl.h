/* What the surface module's files share (private). */
#pragma once

#include "supervox/mesh.h"

/* The ncomp values of node id: a point's (values + ncomp * id), or cell (id - npoints)'s centre,
 * the mean of its corners'. */
static inline void sv_node_mean(const sv_mesh *m, const double *values, int ncomp, int64_t id, double *out)
{
  if (id < m->npoints) {
    for (int j = 0; j < ncomp; ++j)
      out[j] = values[ncomp * id + j];
    return;
  }
  const int64_t c = id - m->npoints, *v = &m->cell_conn[m->cell_offsets[c]];
  const int n = (int)(m->cell_offsets[c + 1] - m->cell_offsets[c]);
  for (int j = 0; j < ncomp; ++j)
    out[j] = 0;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < ncomp; ++j)
      out[j] += values[ncomp * v[k] + j] / n;
}
