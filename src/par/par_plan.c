/* What load repartition plans from: every block's cost, gathered on every rank, and the greedy
 * plan computed alike everywhere from them. */
#include "par/par_impl.h"

#include "core/alloc.h"

#include <stdlib.h>
#include <string.h>

void par_blocks_free(par_blocks *b)
{
  free(b->id);
  free(b->cost);
  free(b->from);
  free(b->to);
  free(b->load);
  memset(b, 0, sizeof *b);
}

/* Room for n blocks (more than gathered: splitting appends). */
static sv_status blocks_alloc(par_blocks *b, int n, int P)
{
  SV_CALL(SV_ALLOC(b->id, (size_t)n + 1, "block ids"));
  SV_CALL(SV_ALLOC(b->cost, (size_t)n + 1, "block costs"));
  SV_CALL(SV_ALLOC(b->from, (size_t)n + 1, "block ranks"));
  SV_CALL(SV_ALLOC(b->to, (size_t)n + 1, "block ranks"));
  SV_CALL(SV_CALLOC(b->load, (size_t)P, "rank loads"));
  b->room = n;
  return SV_OK;
}

sv_status par_gather_costs(MPI_Comm comm, int rank, int P, const sv_volume *v, const int64_t *cost, int extra,
                           par_blocks *out)
{
  memset(out, 0, sizeof *out);
  int *counts = NULL, *displs = NULL;
  int64_t *mine = NULL, *all = NULL;
  sv_status st = SV_ALLOC(counts, (size_t)P, "block counts");
  if (st == SV_OK)
    st = SV_ALLOC(displs, (size_t)P, "block offsets");
  if (st == SV_OK)
    st = SV_ALLOC(mine, (size_t)(2 * v->nblocks + 1), "block costs");
  for (int b = 0; st == SV_OK && b < v->nblocks; ++b) {
    mine[2 * b] = v->blocks[b].supervoxel;
    mine[2 * b + 1] = cost[b];
  }
  st = sv_par_agree(comm, st);
  int n2 = 2 * v->nblocks, nb = 0;
  if (st == SV_OK)
    st = par_mpi_check(MPI_Allgather(&n2, 1, MPI_INT, counts, 1, MPI_INT, comm), "MPI_Allgather of block counts");
  for (int r = 0; st == SV_OK && r < P; ++r) {
    displs[r] = 2 * nb;
    nb += counts[r] / 2;
  }
  if (st == SV_OK)
    st = SV_ALLOC(all, (size_t)(2 * nb + 1), "all block costs");
  if (st == SV_OK)
    st = blocks_alloc(out, nb + extra, P);
  st = sv_par_agree(comm, st);
  if (st == SV_OK)
    st = par_mpi_check(MPI_Allgatherv(mine, n2, MPI_INT64_T, all, counts, displs, MPI_INT64_T, comm),
                       "MPI_Allgatherv of block costs");
  if (st == SV_OK) {
    for (int r = 0, k = 0; r < P; ++r)
      for (int i = 0; i < counts[r] / 2; ++i, ++k) {
        out->id[k] = (int)all[2 * k];
        out->cost[k] = all[2 * k + 1];
        out->from[k] = out->to[k] = r;
        out->load[r] += out->cost[k];
      }
    out->nb = nb;
    out->first = displs[rank] / 2;
    out->P = P;
  }
  free(counts);
  free(displs);
  free(mine);
  free(all);
  if (st != SV_OK)
    par_blocks_free(out);
  return st;
}

double par_imbalance(const int64_t *load, int P)
{
  int64_t total = 0, most = 0;
  for (int r = 0; r < P; ++r) {
    total += load[r];
    most = load[r] > most ? load[r] : most;
  }
  return total > 0 ? (double)most * P / (double)total - 1.0 : 0.0;
}

int par_most_loaded(const int64_t *load, int P)
{
  int M = 0;
  for (int r = 1; r < P; ++r)
    M = load[r] > load[M] ? r : M;
  return M;
}

/* Greedy moves until no rank is more than threshold above the average: each takes from the
 * most loaded rank the block whose cost is nearest half the gap to the least loaded one, among
 * those that make both of them lighter than the most loaded was. */
int par_plan(par_blocks *b, double threshold)
{
  const int P = b->P;
  int64_t total = 0;
  for (int r = 0; r < P; ++r)
    total += b->load[r];
  const double limit = (double)total / P * (1.0 + threshold);
  int moves = 0;
  for (int iter = 0; iter < b->nb; ++iter) {
    int M = par_most_loaded(b->load, P), m = 0;
    for (int r = 1; r < P; ++r)
      m = b->load[r] < b->load[m] ? r : m;
    if ((double)b->load[M] <= limit)
      break;
    const int64_t gap = b->load[M] - b->load[m];
    int best = -1;
    for (int k = 0; k < b->nb; ++k)
      if (b->to[k] == M && b->cost[k] > 0 && b->cost[k] < gap &&
          (best < 0 || llabs(2 * b->cost[k] - gap) < llabs(2 * b->cost[best] - gap)))
        best = k;
    if (best < 0)
      break; /* every block of the heaviest rank would only move the peak: splitting one helps */
    b->to[best] = m;
    b->load[M] -= b->cost[best];
    b->load[m] += b->cost[best];
    ++moves;
  }
  return moves;
}
