/* Image-space refinement over ranks: each round's fragments go to every rank (MPI_Allgatherv),
 * and every rank composites every pixel of the round, sorted by depth and supervoxel id as
 * sv_composite sorts, so all hold the same values and take the same refinement decisions. */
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
  int64_t *n;        /* per rank: its fragments this round */
  int *counts, *displs;
  render_fragment *all;
  int64_t all_cap;
  int *head, *at; /* per pixel of the round: where its fragments begin (CSR), a cursor */
  int64_t head_cap;
  int *order;     /* the fragments' indices, grouped by pixel */
  int64_t order_cap;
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

/* Pixel p's fragments (order[a, b)) front to back, as sv_composite does. */
static void composite_pixel(const render_fragment *all, int *order, int a, int b, float out[4])
{
  for (int i = a + 1; i < b; ++i) { /* insertion sort: a handful a pixel */
    const int x = order[i];
    int k = i;
    while (k > a && (all[order[k - 1]].depth > all[x].depth ||
                     (all[order[k - 1]].depth == all[x].depth && all[order[k - 1]].order > all[x].order))) {
      order[k] = order[k - 1];
      --k;
    }
    order[k] = x;
  }
  float c[4] = {0, 0, 0, 0};
  for (int i = a; i < b && c[3] < 1.0f; ++i) {
    const float w = 1.0f - c[3];
    for (int ch = 0; ch < 4; ++ch)
      c[ch] += w * all[order[i]].rgba[ch];
  }
  memcpy(out, c, sizeof c);
}

static sv_status exchange_round(void *self, sv_status local, const render_fragment *mine, int64_t nmine, int n,
                                float *out)
{
  exchange *e = self;
  const double t0 = MPI_Wtime();
  SV_CALL(sv_par_agree(e->comm, local));
  if (n == 0)
    return SV_OK;
  PAR_MPI(MPI_Allgather(&nmine, 1, MPI_INT64_T, e->n, 1, MPI_INT64_T, e->comm), "MPI_Allgather of fragment counts");
  int64_t total = 0;
  for (int r = 0; r < e->P; ++r) {
    e->displs[r] = (int)total;
    e->counts[r] = (int)e->n[r];
    total += e->n[r];
  }
  /* every rank sees the same total: the same answer everywhere */
  SV_CHECK(total < INT_MAX, SV_ERR_RANGE, "%lld fragments in one refinement round (more than MPI's int counts)",
           (long long)total);
  sv_status st = grow((void **)&e->all, &e->all_cap, total + 1, sizeof *e->all, "refinement fragments");
  if (st == SV_OK)
    st = grow((void **)&e->order, &e->order_cap, total + 1, sizeof *e->order, "refinement fragments");
  if (st == SV_OK && n + 1 > e->head_cap) {
    int64_t cap = e->head_cap;
    st = grow((void **)&e->head, &cap, n + 1, sizeof *e->head, "refinement pixels");
    if (st == SV_OK)
      st = grow((void **)&e->at, &e->head_cap, n + 1, sizeof *e->at, "refinement pixels");
  }
  SV_CALL(sv_par_agree(e->comm, st));
  PAR_MPI(MPI_Allgatherv(mine, (int)nmine, e->type, e->all, e->counts, e->displs, e->type, e->comm),
          "MPI_Allgatherv of refinement fragments");
  e->bytes_sent += nmine * (int64_t)sizeof *mine * (e->P - 1);
  e->bytes_received += (total - nmine) * (int64_t)sizeof *mine;
  memset(e->head, 0, sizeof *e->head * (size_t)(n + 1));
  for (int64_t i = 0; i < total; ++i)
    ++e->head[e->all[i].pixel + 1];
  for (int p = 0; p < n; ++p) {
    e->head[p + 1] += e->head[p];
    e->at[p] = e->head[p];
  }
  for (int64_t i = 0; i < total; ++i) /* in rank order: the sort below decides, not the arrival */
    e->order[e->at[e->all[i].pixel]++] = (int)i;
#pragma omp parallel for schedule(static)
  for (int p = 0; p < n; ++p)
    composite_pixel(e->all, e->order, e->head[p], e->head[p + 1], &out[4 * (int64_t)p]);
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
  sv_status st = SV_ALLOC(e.n, (size_t)e.P, "fragment counts");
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
  free(e.order);
  free(e.head);
  free(e.at);
  return st;
}
