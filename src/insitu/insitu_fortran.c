/* The C side of the Fortran module (src/fortran/supervox_insitu.f90): a communicator handle as
 * Fortran holds it, and the checks a C caller makes itself: every array whole and contiguous
 * (supervox reads it where it lies, so a temporary copy would be gone after the call) and of the
 * size its counts say. */
#include "insitu_impl.h"

#include <mpi.h>

sv_status sv_insitu_init_fortran(int comm, const char *control, const char *output_dir, sv_insitu **out)
{
  int inited = 0;
  MPI_Initialized(&inited);
  return sv_insitu_init_in(inited ? MPI_Comm_f2c((MPI_Fint)comm) : MPI_COMM_NULL, control, output_dir, out);
}

/* Bit i of not_contiguous: the array in names[i] is not contiguous. */
static sv_status contiguous(int not_contiguous, const char *const *names, int n)
{
  for (int i = 0; i < n; ++i)
    SV_CHECK(!(not_contiguous >> i & 1), SV_ERR_ARG,
             "in situ (Fortran): %s is not contiguous: supervox reads the arrays where they lie, so give whole arrays "
             "(with TARGET), not sections or expressions",
             names[i]);
  return SV_OK;
}

sv_status sv_insitu_mesh_fortran(sv_insitu *ctx, int64_t dim, int64_t npoints, const double *points, int64_t noffsets,
                                 const int64_t *offsets, int64_t nconn, const int64_t *connectivity, int64_t ncells,
                                 const uint8_t *types, int64_t nghosts, const uint8_t *ghosts, int64_t nids,
                                 const int64_t *global_ids, int base, int not_contiguous)
{
  static const char *const names[] = {"points", "offsets", "connectivity", "types", "ghosts", "global_ids"};
  sv_status st = contiguous(not_contiguous, names, 6);
  if (st == SV_OK && dim != 3)
    st = sv_error(SV_ERR_ARG, "in situ mesh (Fortran): points(%lld, n): give points(3, npoints)", (long long)dim);
  else if (st == SV_OK && noffsets != ncells + 1)
    st = sv_error(SV_ERR_ARG, "in situ mesh (Fortran): %lld offsets for %lld cells (size(types) + 1 are needed)",
                  (long long)noffsets, (long long)ncells);
  else if (st == SV_OK && ghosts && nghosts != ncells)
    st = sv_error(SV_ERR_ARG, "in situ mesh (Fortran): %lld ghost flags for %lld cells", (long long)nghosts,
                  (long long)ncells);
  else if (st == SV_OK && global_ids && nids != npoints)
    st = sv_error(SV_ERR_ARG, "in situ mesh (Fortran): %lld global ids for %lld points", (long long)nids,
                  (long long)npoints);
  else if (st == SV_OK && ncells > 0 && offsets[ncells] - base > nconn)
    st = sv_error(SV_ERR_ARG, "in situ mesh (Fortran): the offsets name %lld nodes, the connectivity holds %lld",
                  (long long)(offsets[ncells] - base), (long long)nconn);
  if (st != SV_OK) /* kept for the next execute, as sv_insitu_mesh keeps its own failures */
    return ctx ? insitu_pend(ctx, st) : st;
  return sv_insitu_mesh(ctx, npoints, points, ncells, offsets, connectivity, types, ghosts, global_ids, base);
}

sv_status sv_insitu_field_fortran(sv_insitu *ctx, const char *name, int64_t nvalues, const double *values, int ncomp,
                                  sv_assoc assoc, int not_contiguous)
{
  static const char *const names[] = {"the values"};
  sv_status st = contiguous(not_contiguous, names, 1);
  if (st == SV_OK && nvalues < 0)
    st = sv_error(SV_ERR_ARG, "in situ field %s (Fortran): values(ncomp, n) needs size(values, 1) = ncomp = %d", name,
                  ncomp);
  else if (st == SV_OK && ctx) {
    const int64_t n = assoc == SV_CELL_DATA ? ctx->mesh.ncells : ctx->mesh.npoints;
    if (ctx->have_mesh && ncomp >= 1 && nvalues != n * ncomp)
      st = sv_error(SV_ERR_ARG, "in situ field %s (Fortran): %lld values, for %lld %s of %d components", name,
                    (long long)nvalues, (long long)n, assoc == SV_CELL_DATA ? "cells" : "points", ncomp);
  }
  if (st != SV_OK)
    return ctx ? insitu_pend(ctx, st) : st;
  return sv_insitu_field(ctx, name, values, ncomp, assoc);
}
