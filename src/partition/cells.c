/* Owners of cells: recursive coordinate bisection of their centres, or METIS's nodal partition. */
#include "supervox/partition.h"

#include "core/alloc.h"
#include "core/select.h"

#include <math.h>
#include <metis.h>
#include <stdlib.h>

const char *sv_partition_method_name(sv_partition_method how)
{
  switch (how) {
  case SV_PARTITION_RCB: return "rcb";
  case SV_PARTITION_METIS: return "metis";
  }
  return NULL;
}

typedef struct rcb_ctx {
  const double *centre;
  int64_t *order;
} rcb_ctx;

/* Splits order[lo, hi) across the longest side of its centres' box, in proportion to the parts
 * on each side, down to one part. */
static void rcb(const rcb_ctx *r, int64_t lo, int64_t hi, int p0, int np, int32_t *owner)
{
  if (np == 1) {
    for (int64_t i = lo; i < hi; ++i)
      owner[r->order[i]] = p0;
    return;
  }
  double mn[3] = {INFINITY, INFINITY, INFINITY}, mx[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (int64_t i = lo; i < hi; ++i)
    for (int d = 0; d < 3; ++d) {
      double c = r->centre[3 * r->order[i] + d];
      mn[d] = c < mn[d] ? c : mn[d];
      mx[d] = c > mx[d] ? c : mx[d];
    }
  int axis = 0;
  for (int d = 1; d < 3; ++d)
    if (mx[d] - mn[d] > mx[axis] - mn[axis])
      axis = d;
  const int left = np / 2;
  const int64_t split = lo + (hi - lo) * left / np;
  sv_select_kth(r->order, lo, hi, split, r->centre, axis);
  rcb(r, lo, split, p0, left, owner);
  rcb(r, split, hi, p0 + left, np - left, owner);
}

static sv_status partition_rcb(const sv_mesh *m, int nparts, int32_t *owner)
{
  double *centre = NULL;
  int64_t *order = NULL;
  sv_status st = SV_OK;
  SV_TRY(st, SV_ALLOC(centre, (size_t)m->ncells * 3, "cell centres"), done);
  SV_TRY(st, SV_ALLOC(order, (size_t)m->ncells, "cell order"), done);
  for (int64_t c = 0; c < m->ncells; ++c) {
    order[c] = c;
    double s[3] = {0, 0, 0};
    const int64_t n = m->cell_offsets[c + 1] - m->cell_offsets[c];
    for (int64_t k = m->cell_offsets[c]; k < m->cell_offsets[c + 1]; ++k)
      for (int d = 0; d < 3; ++d)
        s[d] += m->points[3 * m->cell_conn[k] + d];
    for (int d = 0; d < 3; ++d)
      centre[3 * c + d] = s[d] / (double)n;
  }
  const rcb_ctx r = {centre, order};
  rcb(&r, 0, m->ncells, 0, nparts, owner);
done:
  free(centre);
  free(order);
  return st;
}

/* METIS_PartMeshNodal partitions the nodes (GeoFEM's vertex-based partition) and gives each
 * element a part that holds one of its nodes. */
static sv_status partition_metis(const sv_mesh *m, int nparts, int32_t *owner)
{
  const int64_t nconn = m->cell_offsets[m->ncells];
  SV_CHECK(nconn < INT32_MAX && m->npoints < INT32_MAX, SV_ERR_UNSUPPORTED,
           "METIS here counts with 32 bits: %lld cell corners are too many (use --partition rcb)", (long long)nconn);
  idx_t *eptr = NULL, *eind = NULL, *epart = NULL, *npart = NULL;
  sv_status st = SV_OK;
  SV_TRY(st, SV_ALLOC(eptr, (size_t)m->ncells + 1, "METIS element offsets"), done);
  SV_TRY(st, SV_ALLOC(eind, (size_t)nconn, "METIS element nodes"), done);
  SV_TRY(st, SV_ALLOC(epart, (size_t)m->ncells, "METIS element parts"), done);
  SV_TRY(st, SV_ALLOC(npart, (size_t)m->npoints, "METIS node parts"), done);
  for (int64_t c = 0; c <= m->ncells; ++c)
    eptr[c] = (idx_t)m->cell_offsets[c];
  for (int64_t k = 0; k < nconn; ++k)
    eind[k] = (idx_t)m->cell_conn[k];
  idx_t options[METIS_NOPTIONS];
  METIS_SetDefaultOptions(options);
  options[METIS_OPTION_SEED] = 1; /* the same parts on every run */
  options[METIS_OPTION_NUMBERING] = 0;
  idx_t ne = (idx_t)m->ncells, nn = (idx_t)m->npoints, np = nparts, cut = 0;
  const int rc = METIS_PartMeshNodal(&ne, &nn, eptr, eind, NULL, NULL, &np, NULL, options, &cut, epart, npart);
  if (rc != METIS_OK) {
    st = sv_error(rc == METIS_ERROR_MEMORY ? SV_ERR_NOMEM : SV_ERR_ARG,
                  "METIS could not partition %lld cells into %d parts (%s)", (long long)m->ncells, nparts,
                  rc == METIS_ERROR_MEMORY ? "out of memory" : rc == METIS_ERROR_INPUT ? "bad input" : "error");
    goto done;
  }
  for (int64_t c = 0; c < m->ncells; ++c)
    owner[c] = (int32_t)epart[c];
done:
  free(eptr);
  free(eind);
  free(epart);
  free(npart);
  return st;
}

sv_status sv_partition_cells(const sv_mesh *m, int nparts, sv_partition_method how, int32_t *owner)
{
  SV_CHECK(nparts >= 1, SV_ERR_ARG, "%d parts", nparts);
  SV_CHECK(how == SV_PARTITION_RCB || how == SV_PARTITION_METIS, SV_ERR_ARG, "unknown partition method %d", (int)how);
  if (m->ncells <= nparts) { /* a cell each, the rest empty */
    for (int64_t c = 0; c < m->ncells; ++c)
      owner[c] = (int32_t)c;
    return SV_OK;
  }
  if (nparts == 1) {
    for (int64_t c = 0; c < m->ncells; ++c)
      owner[c] = 0;
    return SV_OK;
  }
  return how == SV_PARTITION_METIS ? partition_metis(m, nparts, owner) : partition_rcb(m, nparts, owner);
}
