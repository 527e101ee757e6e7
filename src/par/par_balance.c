/* Dynamic load repartition (section 5 of the GeoFEM paper): when the samples a frame renders
 * pile up on a few ranks, whole supervoxels move from the most loaded rank to the least loaded,
 * each as its serialized VDB grid with its BONO tree, or read by its new rank from the volume
 * store when the volume came from there. The plan is computed from the same
 * gathered numbers on every rank, so every rank knows every move without more messages. */
#include "par/par_impl.h"
#include "supervox/store.h"

#include "core/alloc.h"
#include "supervox/log.h"

#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void par_copy_samples(sv_block *a, const sv_block *b, const sv_layout *l)
{
  const int32_t *d = l->sv[b->supervoxel].dims;
  const size_t n = (size_t)d[0] * d[1] * d[2];
  memcpy(a->values, b->values, sizeof(float) * n);
  if (a->gradient && b->gradient)
    memcpy(a->gradient, b->gradient, sizeof(float) * 3 * n);
  a->active = b->active;
  a->nonfinite = b->nonfinite;
  a->vmin = b->vmin;
  a->vmax = b->vmax;
}

/* The rank's blocks after the moves: those it keeps, in their order, then those it receives,
 * by ascending global index. The kept ones' samples are copied; their trees move only once
 * every move has worked (adopt_trees), so a failure leaves v as it was. */
static sv_status rebuild(const sv_volume *v, const int *keep, int nkeep, const int *incoming, int nin, sv_volume **out)
{
  int *ids = malloc(sizeof *ids * (size_t)(nkeep + nin + 1));
  SV_CHECK(ids, SV_ERR_NOMEM, "out of memory for a supervoxel list");
  for (int i = 0; i < nkeep; ++i)
    ids[i] = v->blocks[keep[i]].supervoxel;
  for (int i = 0; i < nin; ++i)
    ids[nkeep + i] = incoming[i];
  sv_volume *nv = NULL;
  const sv_status st = sv_volume_create(v->layout, ids, nkeep + nin, v->gradients != NULL, &nv);
  free(ids);
  SV_CALL(st);
  for (int i = 0; i < nkeep; ++i)
    par_copy_samples(&nv->blocks[i], &v->blocks[keep[i]], v->layout);
  memcpy(nv->field, v->field, sizeof nv->field);
  nv->component = v->component;
  nv->range[0] = v->range[0]; /* the whole volume's, as before */
  nv->range[1] = v->range[1];
  nv->active = v->active;
  nv->nonfinite = v->nonfinite;
  *out = nv;
  return SV_OK;
}

/* Moved out of v, or copied when v has other holders (a cache, a caller), who keep theirs. */
static sv_status adopt_trees(sv_volume *nv, sv_volume *v, const int *keep, int nkeep)
{
  for (int i = 0; i < nkeep; ++i)
    SV_CALL(sv_volume_take_tree(v, keep[i], &nv->blocks[i].tree));
  return SV_OK;
}

/* 1 when supervoxel id of l is in the store entry as it is in l (not cut since it was loaded). */
static int in_store(const sv_store_entry *e, const sv_layout *l, int id)
{
  const sv_layout *el = e ? sv_store_entry_layout(e) : NULL;
  if (!el || id >= el->n)
    return 0;
  const sv_supervoxel *a = &el->sv[id], *b = &l->sv[id];
  return !memcmp(a->dims, b->dims, sizeof a->dims) && !memcmp(a->offset, b->offset, sizeof a->offset);
}

/* Supervoxels ids (n) read from the store entry into their blocks of nv. */
static sv_status load_from_store(const sv_store_entry *e, const int *ids, int n, sv_volume *nv)
{
  if (n == 0)
    return SV_OK;
  sv_volume *got = NULL;
  SV_CALL(sv_store_load(e, ids, n, &got));
  sv_status st = SV_OK;
  for (int i = 0; st == SV_OK && i < n; ++i) {
    const int g = sv_volume_block_of(got, ids[i]), a = sv_volume_block_of(nv, ids[i]);
    if (g < 0 || a < 0 || (nv->gradients && !got->blocks[g].gradient)) {
      st = sv_error(SV_ERR_CORRUPT, "the store entry lacks supervoxel %d (or its gradients)", ids[i]);
      break;
    }
    par_copy_samples(&nv->blocks[a], &got->blocks[g], nv->layout);
    nv->blocks[a].tree = got->blocks[g].tree;
    got->blocks[g].tree = NULL;
  }
  sv_volume_destroy(&got);
  return st;
}

sv_status sv_par_rebalance(MPI_Comm user_comm, sv_volume **vp, int *owner, const int64_t *cost, double threshold,
                           const sv_store_entry *entry, sv_par_balance_stats *stats)
{
  SV_CHECK(threshold >= 0 && isfinite(threshold), SV_ERR_ARG, "imbalance threshold %g", threshold);
  sv_volume *v = *vp;
  const int nold = v->nblocks; /* v goes when the moves are done */
  MPI_Comm comm;
  int rank, P;
  SV_CALL(par_comm(user_comm, &comm, &rank, &P));
  const double t0 = MPI_Wtime();
  int *keep = NULL, *incoming = NULL;
  par_blocks pb;
  sv_block_bytes *bytes = NULL;
  block_header *heads = NULL;
  MPI_Request *req = NULL;
  arrival *arrivals = NULL;
  sv_volume *nv = NULL;
  int moves = 0, nkeep = 0, nin = 0, nreq = 0;
  int64_t sent = 0;
  double before = 0, after = 0;
  sv_status st = par_gather_costs(comm, rank, P, v, cost, 0, &pb);
  const int nb = pb.nb, *from = pb.from, *to = pb.to, *ids = pb.id;
  if (st == SV_OK) {
    before = par_imbalance(pb.load, P);
    moves = par_plan(&pb, threshold);
    after = par_imbalance(pb.load, P);
  }
  /* every rank can read from the store, or none does; then the supervoxels it holds as loaded
   * are read there by their new ranks, and only the others (cut since) are sent */
  int use_store = entry != NULL, err = MPI_SUCCESS;
  if (st == SV_OK && moves > 0)
    st = par_mpi_check(MPI_Allreduce(MPI_IN_PLACE, &use_store, 1, MPI_INT, MPI_MIN, comm), "MPI_Allreduce of the store's use");
#define STORED(k) (use_store && in_store(entry, v->layout, ids[k]))
  int nstored = 0;
  /* the moves: senders post their blocks, receivers take them in ascending global index */
  if (st == SV_OK && moves > 0) {
    st = SV_ALLOC(keep, (size_t)(v->nblocks + 1), "kept blocks");
    if (st == SV_OK)
      st = SV_ALLOC(incoming, (size_t)(2 * nb + 1), "incoming blocks");
    if (st == SV_OK)
      st = SV_CALLOC(bytes, (size_t)(v->nblocks + 1), "block bytes");
    if (st == SV_OK)
      st = SV_CALLOC(heads, (size_t)(nb + 1), "block headers");
    if (st == SV_OK)
      st = SV_ALLOC(req, (size_t)(3 * nb + 1), "MPI requests");
    if (st == SV_OK)
      st = SV_CALLOC(arrivals, (size_t)(nb + 1), "incoming blocks");
    for (int b = 0, k = pb.first; st == SV_OK && b < v->nblocks; ++b, ++k) {
      if (to[k] == rank) {
        keep[nkeep++] = b;
        continue;
      }
      if (STORED(k))
        continue; /* its new rank reads it */
      st = par_block_encode(v, b, &bytes[b], &heads[k]);
    }
    int *stored = incoming + nb; /* the incoming ones read from the store */
    for (int k = 0; st == SV_OK && k < nb; ++k)
      if (to[k] == rank && from[k] != rank) {
        incoming[nin++] = ids[k];
        if (STORED(k))
          stored[nstored++] = ids[k];
      }
    st = sv_par_agree(comm, st);
    if (st == SV_OK)
      st = rebuild(v, keep, nkeep, incoming, nin, &nv);
    if (st == SV_OK)
      st = load_from_store(entry, stored, nstored, nv);
    st = sv_par_agree(comm, st);
    /* two rounds for the rest, so no rank receives what it has no room for: the headers, an
     * agreement that every receiver could allocate its blocks' bytes, then the bytes */
    int narrive = 0;
    if (st == SV_OK) {
      for (int b = 0, k = pb.first; b < v->nblocks; ++b, ++k)
        if (to[k] != rank && !STORED(k))
          nreq += par_keep(MPI_Isend(&heads[k], (int)sizeof heads[k], MPI_BYTE, to[k], 3, comm, &req[nreq]), &err);
      for (int k = 0; k < nb; ++k) /* in the order their senders post them (non-overtaking) */
        if (to[k] == rank && from[k] != rank && !STORED(k))
          par_keep(MPI_Recv(&arrivals[narrive++].h, (int)sizeof(block_header), MPI_BYTE, from[k], 3, comm,
                            MPI_STATUS_IGNORE), &err);
      if (nreq)
        par_keep(MPI_Waitall(nreq, req, MPI_STATUSES_IGNORE), &err);
      st = par_mpi_check(err, "exchanging block headers");
      nreq = 0;
      for (int i = 0; st == SV_OK && i < narrive; ++i) {
        arrivals[i].grid = malloc((size_t)(arrivals[i].h.grid_bytes > 0 ? arrivals[i].h.grid_bytes : 1));
        arrivals[i].tree = malloc((size_t)(arrivals[i].h.tree_bytes + 1));
        if (!arrivals[i].grid || !arrivals[i].tree)
          st = sv_error(SV_ERR_NOMEM, "out of memory for supervoxel %d coming from another rank",
                        arrivals[i].h.supervoxel);
      }
      st = sv_par_agree(comm, st);
    }
    if (st == SV_OK) {
      for (int b = 0, k = pb.first; b < v->nblocks; ++b, ++k) {
        if (to[k] == rank || STORED(k))
          continue;
        nreq += par_keep(MPI_Isend(bytes[b].grid, (int)bytes[b].grid_bytes, MPI_BYTE, to[k], 4, comm, &req[nreq]), &err);
        if (bytes[b].tree_bytes)
          nreq += par_keep(MPI_Isend(bytes[b].tree, (int)bytes[b].tree_bytes, MPI_BYTE, to[k], 5, comm, &req[nreq]),
                           &err);
        sent += (int64_t)(sizeof heads[k] + bytes[b].grid_bytes + bytes[b].tree_bytes);
      }
      for (int k = 0, i = 0; k < nb; ++k) {
        if (!(to[k] == rank && from[k] != rank) || STORED(k))
          continue;
        arrival *a = &arrivals[i++];
        int rerr = MPI_SUCCESS;
        par_keep(MPI_Recv(a->grid, (int)a->h.grid_bytes, MPI_BYTE, from[k], 4, comm, MPI_STATUS_IGNORE), &rerr);
        if (a->h.tree_bytes)
          par_keep(MPI_Recv(a->tree, (int)a->h.tree_bytes, MPI_BYTE, from[k], 5, comm, MPI_STATUS_IGNORE), &rerr);
        par_keep(rerr, &err);
        if (st != SV_OK || rerr != MPI_SUCCESS) /* receive the rest all the same, so no sender is left waiting */
          continue;
        st = par_block_decode(a, from[k], &nv->blocks[sv_volume_block_of(nv, ids[k])], v->layout);
      }
      if (nreq)
        par_keep(MPI_Waitall(nreq, req, MPI_STATUSES_IGNORE), &err);
      if (st == SV_OK)
        st = par_mpi_check(err, "moving supervoxels between ranks");
      st = sv_par_agree(comm, st);
    }
    nin = narrive; /* what the arrivals hold, to free */
  }
#undef STORED
  if (st == SV_OK && moves > 0)
    st = sv_par_agree(comm, adopt_trees(nv, v, keep, nkeep));
  if (st == SV_OK && moves > 0) {
    for (int k = 0; k < nb; ++k)
      owner[ids[k]] = to[k];
    sv_volume_destroy(vp);
    *vp = nv;
    nv = NULL;
  }
  if (stats) {
    stats->moved = st == SV_OK ? moves : 0;
    stats->loaded = st == SV_OK ? nstored : 0;
    stats->bytes_sent = sent;
    stats->imbalance_before = before;
    stats->imbalance_after = st == SV_OK ? after : before;
    stats->seconds = MPI_Wtime() - t0;
  }
  for (int b = 0; bytes && b < nold; ++b)
    sv_block_bytes_free(&bytes[b]);
  sv_volume_destroy(&nv);
  par_blocks_free(&pb);
  free(keep);
  free(incoming);
  free(bytes);
  free(heads);
  free(req);
  for (int i = 0; arrivals && i < nin; ++i) {
    free(arrivals[i].grid);
    free(arrivals[i].tree);
  }
  free(arrivals);
  return st;
}
