/* Image-space refinement over ranks: each round's fragments go to every rank (MPI_Allgatherv),
 * and every rank composites every pixel of the round (fragments_composite, as sv_composite
 * does), so all hold the same values and take the same refinement decisions. */
#include "par/par_impl.h"
#include "render/refine_ranks.h"

#include "core/alloc.h"

#include <limits.h>
#include <stdlib.h>
#include <string.h>

typedef struct exchange {
  MPI_Comm comm;
  int P;
  MPI_Datatype type; /* one render_fragment */
  int64_t *n;        /* per rank: failed, its fragments, the round's pixels */
  int *counts, *displs;
  render_fragment *all;
  int64_t all_cap;
  fragment_sort sort;
  int64_t bytes_sent, bytes_received;
  double seconds;
} exchange;

static sv_status grow(void **p, int64_t *cap, int64_t need, size_t size, const char *what)
{
  if (need <= *cap)
    return SV_OK;
  void *q = realloc(*p, size * (size_t)need);
  SV_CHECK(q, SV_ERR_NOMEM, "out of memory for %s (%lld)", what, (long long)need);
  *p = q;
  *cap = need;
  return SV_OK;
}

static sv_status exchange_round(void *self, sv_status local, const render_fragment *mine, int64_t nmine, int n,
                                float *out)
{
  exchange *e = self;
  const double t0 = MPI_Wtime();
  /* first one collective every rank reaches whatever happened: its failure, fragments, pixels */
  const int64_t me[3] = {local != SV_OK, local == SV_OK ? nmine : 0, n};
  PAR_MPI(MPI_Allgather(me, 3, MPI_INT64_T, e->n, 3, MPI_INT64_T, e->comm), "MPI_Allgather of fragment counts");
  int failed = 0, other = -1;
  for (int r = 0; r < e->P; ++r) {
    failed |= e->n[3 * r] != 0;
    if (other < 0 && e->n[3 * r + 2] != n)
      other = r;
  }
  if (failed) /* every rank saw it: all hear the first failure */
    return sv_par_agree(e->comm, local);
  SV_CHECK(other < 0, SV_ERR_ARG,
           "the ranks refine differently: rank %d wants %lld pixels cast in this round, this rank %d (the same "
           "options, camera and scene are needed on every rank)",
           other, (long long)e->n[3 * other + 2], n);
  if (n == 0)
    return SV_OK;
  int64_t total = 0;
  for (int r = 0; r < e->P; ++r) {
    e->displs[r] = (int)total;
    e->counts[r] = (int)e->n[3 * r + 1];
    total += e->n[3 * r + 1];
  }
  /* every rank sees the same total: the same answer everywhere */
  SV_CHECK(total < INT_MAX, SV_ERR_RANGE, "%lld fragments in one refinement round (more than MPI's int counts)",
           (long long)total);
  sv_status st = grow((void **)&e->all, &e->all_cap, total + 1, sizeof *e->all, "refinement fragments");
  if (st == SV_OK)
    st = fragment_sort_reserve(&e->sort, total, n);
  SV_CALL(sv_par_agree(e->comm, st));
  PAR_MPI(MPI_Allgatherv(mine, (int)nmine, e->type, e->all, e->counts, e->displs, e->type, e->comm),
          "MPI_Allgatherv of refinement fragments");
  e->bytes_sent += nmine * (int64_t)sizeof *mine * (e->P - 1);
  e->bytes_received += (total - nmine) * (int64_t)sizeof *mine;
  fragments_composite(&e->sort, e->all, total, n, out);
  e->seconds += MPI_Wtime() - t0;
  return SV_OK;
}

sv_status par_render_refined(MPI_Comm comm, const sv_volume *v, const sv_transfer *tf, const sv_camera *cam,
                             const sv_render_options *o, float *rgba, sv_render_stats *rs, sv_par_composite_stats *cs)
{
  exchange e;
  memset(&e, 0, sizeof e);
  e.comm = comm;
  MPI_Comm_size(comm, &e.P);
  sv_status st = SV_ALLOC(e.n, 3 * (size_t)e.P, "fragment counts");
  if (st == SV_OK)
    st = SV_ALLOC(e.counts, (size_t)e.P, "fragment counts");
  if (st == SV_OK)
    st = SV_ALLOC(e.displs, (size_t)e.P, "fragment counts");
  int typed = 0;
  if (st == SV_OK) {
    st = par_mpi_check(MPI_Type_contiguous((int)sizeof(render_fragment), MPI_BYTE, &e.type), "MPI_Type_contiguous");
    if (st == SV_OK)
      st = par_mpi_check(MPI_Type_commit(&e.type), "MPI_Type_commit");
    typed = st == SV_OK;
  }
  st = sv_par_agree(comm, st);
  if (st == SV_OK)
    st = render_refined_shared(v, tf, cam, o, exchange_round, &e, rgba, rs);
  if (typed)
    MPI_Type_free(&e.type);
  memset(cs, 0, sizeof *cs);
  cs->bytes_sent = e.bytes_sent;
  cs->bytes_received = e.bytes_received;
  cs->seconds_exchange = cs->seconds = e.seconds;
  free(e.n);
  free(e.counts);
  free(e.displs);
  free(e.all);
  fragment_sort_free(&e.sort);
  return st;
}
