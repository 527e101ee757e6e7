/* The whole volume at one rank: every rank's blocks sent there, for what only a whole volume
 * can do (the volume store writes entries of whole volumes). */
#include "par/par_impl.h"
#include "supervox/bono.h"

#include "core/alloc.h"

#include <stdlib.h>
#include <string.h>

/* Root's own block b into its place in the whole volume w, the tree copied through its bytes. */
static sv_status copy_own(const sv_volume *v, int b, sv_volume *w)
{
  const sv_block *src = &v->blocks[b];
  sv_block *dst = &w->blocks[src->supervoxel];
  par_copy_samples(dst, src, v->layout);
  if (!src->tree)
    return SV_OK;
  void *buf = NULL;
  size_t n = 0;
  SV_CALL(sv_bono_serialize(src->tree, &buf, &n));
  const sv_status st = sv_bono_deserialize(buf, n, "a tree", &dst->tree);
  free(buf);
  return st;
}

sv_status sv_par_gather_volume(MPI_Comm user_comm, const sv_volume *v, int root, sv_volume **out)
{
  *out = NULL;
  MPI_Comm comm;
  int rank, P;
  SV_CALL(par_comm(user_comm, &comm, &rank, &P));
  const sv_layout *l = v->layout;
  int *counts = NULL, *displs = NULL, total = 0, nreq = 0;
  block_header *heads = NULL;   /* root: every rank's, rank by rank; elsewhere: this rank's */
  sv_block_bytes *bytes = NULL; /* this rank's blocks, off root */
  arrival *in = NULL;
  MPI_Request *req = NULL;
  sv_volume *w = NULL;
  sv_status st = SV_ALLOC(counts, (size_t)P, "block counts");
  if (st == SV_OK)
    st = SV_ALLOC(displs, (size_t)P, "block offsets");
  st = sv_par_agree(comm, st);
  if (st == SV_OK)
    st = par_mpi_check(MPI_Gather(&v->nblocks, 1, MPI_INT, counts, 1, MPI_INT, root, comm), "MPI_Gather of block counts");
  for (int r = 0; st == SV_OK && rank == root && r < P; ++r) {
    displs[r] = total;
    total += counts[r];
  }
  if (st == SV_OK && rank == root && total != l->n)
    st = sv_error(SV_ERR_ARG, "%d blocks over the ranks for %d supervoxels", total, l->n);
  /* off root: every block encoded, headers first */
  if (st == SV_OK && rank != root) {
    st = SV_CALLOC(bytes, (size_t)v->nblocks + 1, "block bytes");
    if (st == SV_OK)
      st = SV_ALLOC(heads, (size_t)v->nblocks + 1, "block headers");
    if (st == SV_OK)
      st = SV_ALLOC(req, 2 * (size_t)v->nblocks + 1, "MPI requests");
    for (int b = 0; st == SV_OK && b < v->nblocks; ++b)
      st = par_block_encode(v, b, &bytes[b], &heads[b]);
  }
  if (st == SV_OK && rank == root) {
    st = SV_ALLOC(heads, (size_t)total + 1, "block headers");
    if (st == SV_OK)
      st = SV_CALLOC(in, (size_t)total + 1, "incoming blocks");
  }
  st = sv_par_agree(comm, st);
  if (st == SV_OK) {
    if (rank != root) {
      st = par_mpi_check(MPI_Send(heads, (int)(sizeof *heads * (size_t)v->nblocks), MPI_BYTE, root, 6, comm),
                         "MPI_Send of block headers to rank %d", root);
    } else {
      for (int r = 0; r < P && st == SV_OK; ++r)
        if (r != root)
          st = par_mpi_check(MPI_Recv(&heads[displs[r]], (int)(sizeof *heads * (size_t)counts[r]), MPI_BYTE, r, 6, comm,
                                      MPI_STATUS_IGNORE),
                             "MPI_Recv of block headers from rank %d", r);
      /* room for all, before any bytes come */
      if (st == SV_OK)
        st = sv_volume_create(l, NULL, 0, v->gradients != NULL, &w);
      for (int r = 0; st == SV_OK && r < P; ++r)
        for (int i = displs[r]; r != root && st == SV_OK && i < displs[r] + counts[r]; ++i) {
          in[i].h = heads[i];
          const int s = heads[i].supervoxel;
          in[i].grid = malloc((size_t)(heads[i].grid_bytes > 0 ? heads[i].grid_bytes : 1));
          in[i].tree = malloc((size_t)heads[i].tree_bytes + 1);
          if (s < 0 || s >= l->n)
            st = sv_error(SV_ERR_CORRUPT, "rank %d sent supervoxel %d of %d", r, s, l->n);
          else if (!in[i].grid || !in[i].tree)
            st = sv_error(SV_ERR_NOMEM, "out of memory for supervoxel %d from rank %d", s, r);
        }
      for (int b = 0; st == SV_OK && b < v->nblocks; ++b)
        st = copy_own(v, b, w);
    }
  }
  st = sv_par_agree(comm, st);
  if (st == SV_OK && rank != root) {
    int err = MPI_SUCCESS;
    for (int b = 0; b < v->nblocks; ++b) {
      nreq += par_keep(MPI_Isend(bytes[b].grid, (int)bytes[b].grid_bytes, MPI_BYTE, root, 7, comm, &req[nreq]), &err);
      if (bytes[b].tree_bytes)
        nreq += par_keep(MPI_Isend(bytes[b].tree, (int)bytes[b].tree_bytes, MPI_BYTE, root, 8, comm, &req[nreq]), &err);
    }
    if (nreq)
      par_keep(MPI_Waitall(nreq, req, MPI_STATUSES_IGNORE), &err);
    if (st == SV_OK)
      st = par_mpi_check(err, "sending blocks to rank %d", root);
  } else if (st == SV_OK) {
    for (int r = 0; r < P; ++r)
      for (int i = displs[r]; r != root && i < displs[r] + counts[r]; ++i) {
        int err = MPI_SUCCESS;
        par_keep(MPI_Recv(in[i].grid, (int)in[i].h.grid_bytes, MPI_BYTE, r, 7, comm, MPI_STATUS_IGNORE), &err);
        if (in[i].h.tree_bytes)
          par_keep(MPI_Recv(in[i].tree, (int)in[i].h.tree_bytes, MPI_BYTE, r, 8, comm, MPI_STATUS_IGNORE), &err);
        if (st == SV_OK) /* after a failure the rest is received all the same: no sender waits */
          st = par_mpi_check(err, "MPI_Recv of supervoxel %d from rank %d", in[i].h.supervoxel, r);
        if (st == SV_OK)
          st = par_block_decode(&in[i], r, &w->blocks[in[i].h.supervoxel], l);
      }
  }
  st = sv_par_agree(comm, st);
  if (st == SV_OK && rank == root) {
    memcpy(w->field, v->field, sizeof w->field);
    w->component = v->component;
    w->range[0] = v->range[0]; /* the whole volume's already (sv_par_volume_totals) */
    w->range[1] = v->range[1];
    w->active = v->active;
    w->nonfinite = v->nonfinite;
    *out = w;
    w = NULL;
  }
  sv_volume_destroy(&w);
  for (int b = 0; bytes && b < v->nblocks; ++b)
    sv_block_bytes_free(&bytes[b]);
  for (int i = 0; in && i < total; ++i) {
    free(in[i].grid);
    free(in[i].tree);
  }
  free(bytes);
  free(heads);
  free(in);
  free(req);
  free(counts);
  free(displs);
  return st;
}
