/* Pieces of a generated mesh: coordinate bisection of cell centres, with optional GeoFEM-style
 * overlap (src/partition). */
#include "gen/gen_impl.h"

#include "core/alloc.h"
#include "supervox/partition.h"

#include <stdlib.h>

sv_status sv_gen_partition(const sv_mesh *m, int npieces, int overlap, sv_mesh ***out)
{
  *out = NULL;
  SV_CHECK(npieces >= 1 && npieces <= m->ncells, SV_ERR_ARG, "%d pieces for %lld cells", npieces,
           (long long)m->ncells);
  sv_status st = SV_OK;
  int32_t *owner = NULL;
  sv_mesh **pieces = NULL;
  SV_TRY(st, SV_ALLOC(owner, (size_t)m->ncells, "cell owners"), done);
  SV_TRY(st, SV_CALLOC(pieces, (size_t)npieces, "pieces"), done);
  SV_TRY(st, sv_partition_cells(m, npieces, SV_PARTITION_RCB, owner), done);
  for (int p = 0; p < npieces; ++p)
    SV_TRY(st, sv_partition_piece(m, owner, p, npieces, overlap, &pieces[p]), done);
  *out = pieces;
  pieces = NULL;
done:
  for (int p = 0; pieces && p < npieces; ++p)
    sv_mesh_destroy(&pieces[p]);
  free(pieces);
  free(owner);
  return st;
}
