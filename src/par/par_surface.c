/* Surfaces over ranks: each rank's triangles (from its own cells) joined into one surface, at
 * every rank (to draw it: each rank casts rays against all of it) or at one (to write it). */
#include "par/par_impl.h"

#include "core/alloc.h"

#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Every rank's n doubles of mine (n * per a rank, counts[r] of them) joined in rank order at root
 * (-1: everywhere) into a malloc'ed *out. */
static sv_status gather_doubles(MPI_Comm comm, int root, int rank, int P, const double *mine, const int64_t *counts,
                                int per, double **out)
{
  int *cnt = malloc(sizeof(int) * (size_t)P), *at = malloc(sizeof(int) * (size_t)P);
  int64_t total = 0;
  sv_status st = cnt && at ? SV_OK : sv_error(SV_ERR_NOMEM, "out of memory for surface counts");
  for (int r = 0; st == SV_OK && r < P; ++r) {
    at[r] = (int)total;
    cnt[r] = (int)(counts[r] * per);
    total += counts[r] * per;
  }
  if (st == SV_OK && total >= INT_MAX)
    st = sv_error(SV_ERR_RANGE, "a surface of %lld numbers is more than one MPI message holds", (long long)total);
  if (st == SV_OK && (root < 0 || rank == root))
    st = SV_ALLOC(*out, (size_t)total + 1, "a gathered surface");
  st = sv_par_agree(comm, st); /* every rank sends, or none: a rank short of memory stops them all here */
  if (st == SV_OK) {
    const int rc = root < 0 ? MPI_Allgatherv(mine, cnt[rank], MPI_DOUBLE, *out, cnt, at, MPI_DOUBLE, comm)
                            : MPI_Gatherv(mine, cnt[rank], MPI_DOUBLE, rank == root ? *out : NULL, cnt, at,
                                          MPI_DOUBLE, root, comm);
    st = par_mpi_check(rc, "gathering a surface");
  }
  free(cnt);
  free(at);
  return st;
}

sv_status sv_par_surface_gather(MPI_Comm user_comm, const sv_surface *mine, int root, sv_surface *out)
{
  memset(out, 0, sizeof *out);
  MPI_Comm comm;
  int rank, P;
  SV_CALL(par_comm(user_comm, &comm, &rank, &P));
  SV_CHECK(root >= -1 && root < P, SV_ERR_ARG, "root %d is not a rank (0..%d) or -1", root, P - 1);
  /* per rank: vertices, triangles, has colour, has normals, cells, visited, non-finite */
  int64_t mine7[7] = {mine->nverts,         mine->ntris,          mine->color != NULL, mine->normal != NULL,
                      mine->cells,          mine->cells_visited,  mine->cells_nonfinite};
  int64_t *all = malloc(sizeof(int64_t) * 7 * (size_t)P);
  sv_status st = sv_par_agree(comm, all ? SV_OK : sv_error(SV_ERR_NOMEM, "out of memory for surface counts"));
  if (st != SV_OK) {
    free(all);
    return st;
  }
  st = par_mpi_check(MPI_Allgather(mine7, 7, MPI_INT64_T, all, 7, MPI_INT64_T, comm), "gathering surface counts");
  /* from here every rank takes the same steps, each collective after an agreement */
  int64_t nv[1024], nt[1024], *nvp = P <= 1024 ? nv : malloc(sizeof(int64_t) * (size_t)P),
                               *ntp = P <= 1024 ? nt : malloc(sizeof(int64_t) * (size_t)P);
  if (st == SV_OK && (!nvp || !ntp))
    st = sv_error(SV_ERR_NOMEM, "out of memory for surface counts");
  int color = 0, normal = 0;
  int64_t V = 0, T = 0;
  for (int r = 0; st == SV_OK && r < P; ++r) {
    nvp[r] = all[7 * r];
    ntp[r] = all[7 * r + 1];
    color |= all[7 * r + 2] && nvp[r] > 0;
    normal |= all[7 * r + 3] && nvp[r] > 0;
    V += nvp[r];
    T += ntp[r];
    out->cells += all[7 * r + 4];
    out->cells_visited += all[7 * r + 5];
    out->cells_nonfinite += all[7 * r + 6];
  }
  const int here = root < 0 || rank == root;
  /* what this rank sends: its arrays, a missing colour as NaN and a missing normal as zero, its
   * triangles' vertex numbers offset by the vertices of the ranks before it */
  int64_t before = 0;
  for (int r = 0; st == SV_OK && r < rank; ++r)
    before += nvp[r];
  double *col = NULL, *nrm = NULL, *tri = NULL, *iso = NULL;
  if (st == SV_OK && color && !mine->color) {
    st = SV_ALLOC(col, (size_t)mine->nverts + 1, "surface colours");
    for (int64_t i = 0; st == SV_OK && i < mine->nverts; ++i)
      col[i] = NAN;
  }
  if (st == SV_OK && normal && !mine->normal)
    st = SV_CALLOC(nrm, 3 * (size_t)mine->nverts + 1, "surface normals");
  if (st == SV_OK)
    st = SV_ALLOC(tri, 3 * (size_t)mine->ntris + 1, "surface triangles");
  if (st == SV_OK)
    st = SV_ALLOC(iso, (size_t)mine->ntris + 1, "surface isovalues");
  for (int64_t i = 0; st == SV_OK && i < mine->ntris; ++i) {
    for (int k = 0; k < 3; ++k)
      tri[3 * i + k] = (double)(mine->tris[3 * i + k] + before); /* exact below 2^53 */
    iso[i] = mine->tri_iso ? mine->tri_iso[i] : 0;
  }
  st = sv_par_agree(comm, st); /* this rank's buffers, before the first collective */
  const double nothing = 0;
  const double *value = mine->value ? mine->value : &nothing;
  double *g_tri = NULL, *g_iso = NULL;
  if (st == SV_OK)
    st = gather_doubles(comm, root, rank, P, mine->xyz ? mine->xyz : &nothing, nvp, 3, &out->xyz);
  if (st == SV_OK)
    st = gather_doubles(comm, root, rank, P, value, nvp, 1, &out->value);
  if (st == SV_OK && color)
    st = gather_doubles(comm, root, rank, P, mine->color ? mine->color : col, nvp, 1, &out->color);
  if (st == SV_OK && normal)
    st = gather_doubles(comm, root, rank, P, mine->normal ? mine->normal : nrm, nvp, 3, &out->normal);
  if (st == SV_OK)
    st = gather_doubles(comm, root, rank, P, tri, ntp, 3, &g_tri);
  if (st == SV_OK)
    st = gather_doubles(comm, root, rank, P, iso, ntp, 1, &g_iso);
  if (st == SV_OK && here) {
    st = SV_ALLOC(out->tris, 3 * (size_t)T + 1, "surface triangles");
    if (st == SV_OK)
      st = SV_ALLOC(out->tri_iso, (size_t)T + 1, "surface isovalues");
    for (int64_t i = 0; st == SV_OK && i < T; ++i) {
      for (int k = 0; k < 3; ++k)
        out->tris[3 * i + k] = (int64_t)g_tri[3 * i + k];
      out->tri_iso[i] = (int)g_iso[i];
    }
    out->nverts = V;
    out->ntris = T;
  }
  free(g_tri);
  free(g_iso);
  free(col);
  free(nrm);
  free(tri);
  free(iso);
  if (nvp != nv)
    free(nvp);
  if (ntp != nt)
    free(ntp);
  free(all);
  if (st != SV_OK || !here) {
    const int64_t c[3] = {out->cells, out->cells_visited, out->cells_nonfinite};
    sv_surface_free(out);
    if (st == SV_OK) { /* the counts are everybody's */
      out->cells = c[0];
      out->cells_visited = c[1];
      out->cells_nonfinite = c[2];
    }
  }
  return st;
}
