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

/* isosurface.c, for the other surfaces that are contours (slices): */
/* Cell c's corner values' range; 0 when one is not finite. */
int surface_cell_range(const sv_mesh *m, const double *f, int64_t c, double *lo, double *hi);
/* A range [lo, hi] holds a corner below an isovalue and one at or above it (nodes within snap
 * of it are at it). */
int surface_spans(double lo, double hi, const double *isos, const double *snap, int niso);
/* marks[c] 1 for every visible, non-ghost cell whose corner values span an isovalue; the cells
 * with a non-finite corner counted. */
void surface_scan(const sv_mesh *m, const double *f, const double *isos, const double *snap, int niso,
                  uint8_t *marks, int64_t *nonfinite);
/* The marked cells (marks[c] != 0), in increasing order, malloc'ed. */
sv_status surface_marked(const uint8_t *marks, int64_t ncells, int64_t **cells, int64_t *n);
/* The contours of f (read at these cells' corners only) on cells[0..n) (increasing), in cell
 * order, the same on any thread count; out->cells_visited is n. */
sv_status surface_contour(const sv_mesh *m, const double *f, const double *isovalues, const double *snap, int niso,
                          const int64_t *cells, int64_t n, const sv_array *color, sv_surface *out);

/* m's own cells: all but the duplicate ghosts (another piece's copies), so the pieces' counts
 * add up to the whole mesh's. */
static inline int64_t sv_own_cells(const sv_mesh *m)
{
  const uint8_t *g = sv_mesh_cell_ghosts(m);
  int64_t n = m->ncells;
  for (int64_t c = 0; g && c < m->ncells; ++c)
    n -= (g[c] & SV_GHOST_DUPLICATE_CELL) != 0;
  return n;
}
