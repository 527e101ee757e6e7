/* The overlap's points from their owners (heat.h). */
#include "heat.h"

#include <limits.h>
#include <stdlib.h>
#include <string.h>

typedef struct id_at {
  int64_t id, at;
} id_at;

static int by_id(const void *a, const void *b)
{
  const int64_t x = ((const id_at *)a)->id, y = ((const id_at *)b)->id;
  return (x > y) - (x < y);
}

sv_status heat_halo_setup(MPI_Comm comm, const sv_mesh *m, const uint8_t *needs, heat_halo *h)
{
  memset(h, 0, sizeof *h);
  h->comm = comm;
  int rank, size;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  h->size = size;
  int mine = 0;
  for (int64_t i = 0; i < m->npoints; ++i)
    mine += needs[i] != 0;
  int *counts = calloc((size_t)size, sizeof *counts), *displs = calloc((size_t)size + 1, sizeof *displs);
  h->send_counts = calloc((size_t)size, sizeof(int));
  h->send_displs = calloc((size_t)size + 1, sizeof(int));
  h->recv_counts = calloc((size_t)size, sizeof(int));
  h->recv_displs = calloc((size_t)size + 1, sizeof(int));
  int64_t *wanted = NULL, *local = malloc(sizeof *local * ((size_t)mine + 1));
  int64_t *ids = malloc(sizeof *ids * ((size_t)mine + 1)), *at = NULL;
  int *provider = NULL;
  id_at *own = malloc(sizeof *own * ((size_t)m->npoints + 1));
  sv_status st = SV_OK;
  /* every rank goes on to the collectives, or none does */
  int ok = counts && displs && h->send_counts && h->send_displs && h->recv_counts && h->recv_displs && local && ids && own;
  MPI_Allreduce(MPI_IN_PLACE, &ok, 1, MPI_INT, MPI_MIN, comm);
  if (!ok) {
    st = sv_error(SV_ERR_NOMEM, "heat: out of memory for the halo");
    goto done;
  }
  MPI_Allgather(&mine, 1, MPI_INT, counts, 1, MPI_INT, comm);
  for (int r = 0; r < size; ++r)
    displs[r + 1] = displs[r] + counts[r];
  const int total = displs[size];
  wanted = malloc(sizeof *wanted * ((size_t)total + 1));
  provider = malloc(sizeof *provider * ((size_t)total + 1));
  at = malloc(sizeof *at * ((size_t)total + 1)); /* where a provider finds each wanted point */
  ok = wanted && provider && at;
  MPI_Allreduce(MPI_IN_PLACE, &ok, 1, MPI_INT, MPI_MIN, comm);
  if (!ok) {
    st = sv_error(SV_ERR_NOMEM, "heat: out of memory for the halo");
    goto done;
  }
  int k = 0;
  int64_t nown = 0;
  for (int64_t i = 0; i < m->npoints; ++i)
    if (needs[i])
      local[k++] = i;
    else
      own[nown++] = (id_at){m->global_point_ids[i], i};
  for (int i = 0; i < mine; ++i)
    ids[i] = m->global_point_ids[local[i]];
  MPI_Allgatherv(ids, mine, MPI_INT64_T, wanted, counts, displs, MPI_INT64_T, comm);
  qsort(own, (size_t)nown, sizeof *own, by_id);
  for (int r = 0; r < size; ++r)
    for (int e = displs[r]; e < displs[r + 1]; ++e) {
      const id_at key = {wanted[e], 0}, *hit = r == rank ? NULL : bsearch(&key, own, (size_t)nown, sizeof *own, by_id);
      provider[e] = hit ? rank : INT_MAX;
      at[e] = hit ? hit->at : -1;
    }
  MPI_Allreduce(MPI_IN_PLACE, provider, total, MPI_INT, MPI_MIN, comm); /* the lowest rank that has it */
  int missing = 0;
  for (int e = 0; e < total; ++e)
    missing |= provider[e] == INT_MAX;
  h->send_points = malloc(sizeof(int64_t) * ((size_t)total + 1));
  h->recv_points = malloc(sizeof(int64_t) * ((size_t)mine + 1));
  if (missing) /* alike on every rank: the providers were reduced over all */
    st = sv_error(SV_ERR_ARG, "heat: a point of the overlap belongs to no rank's own cells");
  else if (!h->send_points || !h->recv_points)
    st = sv_error(SV_ERR_NOMEM, "heat: out of memory for the halo");
  if (st != SV_OK)
    goto done;
  int ns = 0;
  for (int r = 0; r < size; ++r) { /* what I send to r: its wanted points I provide, in its order */
    h->send_displs[r] = ns;
    for (int e = displs[r]; e < displs[r + 1]; ++e)
      if (provider[e] == rank && r != rank)
        h->send_points[ns++] = at[e];
    h->send_counts[r] = ns - h->send_displs[r];
  }
  h->send_displs[size] = ns;
  int nr = 0;
  for (int p = 0; p < size; ++p) { /* what I receive from p: my wanted points it provides, in my order */
    h->recv_displs[p] = nr;
    for (int i = 0; i < mine; ++i)
      if (provider[displs[rank] + i] == p)
        h->recv_points[nr++] = local[i];
    h->recv_counts[p] = nr - h->recv_displs[p];
  }
  h->recv_displs[size] = nr;
  h->send_buf = malloc(sizeof(double) * ((size_t)ns + 1));
  h->recv_buf = malloc(sizeof(double) * ((size_t)nr + 1));
  if (!h->send_buf || !h->recv_buf)
    st = sv_error(SV_ERR_NOMEM, "heat: out of memory for the halo");
done:
  free(ids);
  free(at);
  free(wanted);
  free(local);
  free(provider);
  free(own);
  free(counts);
  free(displs);
  if (st != SV_OK)
    heat_halo_free(h);
  return st;
}

sv_status heat_halo_exchange(heat_halo *h, double *u)
{
  if (h->size <= 1)
    return SV_OK;
  for (int i = 0; i < h->send_displs[h->size]; ++i)
    h->send_buf[i] = u[h->send_points[i]];
  const int rc = MPI_Alltoallv(h->send_buf, h->send_counts, h->send_displs, MPI_DOUBLE, h->recv_buf, h->recv_counts,
                               h->recv_displs, MPI_DOUBLE, h->comm);
  if (rc != MPI_SUCCESS)
    return sv_error(SV_ERR_MPI, "heat: the halo exchange failed (MPI error %d)", rc);
  for (int i = 0; i < h->recv_displs[h->size]; ++i)
    u[h->recv_points[i]] = h->recv_buf[i];
  return SV_OK;
}

void heat_halo_free(heat_halo *h)
{
  free(h->send_counts);
  free(h->send_displs);
  free(h->recv_counts);
  free(h->recv_displs);
  free(h->send_points);
  free(h->recv_points);
  free(h->send_buf);
  free(h->recv_buf);
  memset(h, 0, sizeof *h);
}
