/* A cell array as point data: each point the mean of the cells that use it (supervox/surface.h). */
#include "supervox/surface.h"

#include "core/alloc.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

sv_status sv_mesh_point_average(sv_mesh *m, const sv_array *cells, const char *name, sv_array **out)
{
  *out = NULL;
  SV_CHECK(cells && cells->assoc == SV_CELL_DATA && cells->ntuples == m->ncells, SV_ERR_ARG,
           "a point average is of a cell array");
  const int nc = cells->ncomp;
  int *uses = NULL;
  SV_CALL(SV_CALLOC(uses, (size_t)(m->npoints ? m->npoints : 1), "point use counts"));
  sv_array *a = NULL;
  const sv_status st = sv_mesh_add_array(m, name, SV_POINT_DATA, SV_FLOAT64, nc, &a);
  if (st != SV_OK) {
    free(uses);
    return st;
  }
  double *dst = a->data; /* zero-filled */
  const uint8_t *ghosts = sv_mesh_cell_ghosts(m);
  for (int64_t c = 0; c < m->ncells; ++c) /* serial: points are shared by cells */
    for (int64_t q = m->cell_offsets[c]; q < m->cell_offsets[c + 1] && !(ghosts && (ghosts[c] & SV_GHOST_HIDDEN_CELL)); ++q) {
      const int64_t p = m->cell_conn[q];
      ++uses[p];
      for (int k = 0; k < nc; ++k)
        dst[p * nc + k] += sv_array_get(cells, c, k);
    }
  for (int64_t p = 0; p < m->npoints; ++p)
    for (int k = 0; k < nc; ++k)
      dst[p * nc + k] = uses[p] ? dst[p * nc + k] / uses[p] : NAN;
  free(uses);
  *out = a;
  return SV_OK;
}
