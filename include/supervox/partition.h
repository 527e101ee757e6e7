/* supervox: cutting a mesh into pieces, one per MPI rank.
 *
 * Two steps, kept apart so a time series can cut every step the same way: first each cell gets
 * an owner (sv_partition_cells), then each piece is made from the owners (sv_partition_piece):
 * its own cells and, with overlap, one layer of the cells around them as in GeoFEM's
 * partitions, so a vertex of an owned cell sees every cell that shares it.
 */
#pragma once

#include "supervox/mesh.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum sv_partition_method {
  SV_PARTITION_RCB = 0,   /* recursive coordinate bisection of cell centres: fast, boxes */
  SV_PARTITION_METIS = 1  /* METIS's nodal (vertex-based) partition: fewer cut edges */
} sv_partition_method;

/* "rcb" or "metis" (the names the command line takes), or NULL. */
SV_API const char *sv_partition_method_name(sv_partition_method how);

/* owner[c] in [0, nparts) for each of m's cells, about as many cells in each part (RCB: exactly
 * as many, within one). The same mesh gives the same owners on every call and machine.
 * METIS numbers with 32 bits: a mesh beyond that is an SV_ERR_UNSUPPORTED error. */
SV_API sv_status sv_partition_cells(const sv_mesh *m, int nparts, sv_partition_method how, int32_t *owner);

/* Piece p of npieces: the cells owner gives p and, with overlap = 1, the cells of other pieces
 * that share a point with those, flagged SV_GHOST_DUPLICATE_CELL (points only they use are
 * SV_GHOST_DUPLICATE_POINT), all in m's order. Points keep m's order; the
 * piece has global point ids (m's point numbers), every array of m, and vtkOriginalCellIds. */
SV_API sv_status sv_partition_piece(const sv_mesh *m, const int32_t *owner, int p, int npieces, int overlap,
                                    sv_mesh **out);

#ifdef __cplusplus
}
#endif
