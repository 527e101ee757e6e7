/* A single mesh file over ranks: rank 0 reads it, cuts it into one piece per rank with one
 * layer of overlap, and hands each rank its piece, so that beyond rank 0's read every rank
 * holds only its share. */
#include "par/par_impl.h"
#include "supervox/log.h"
#include "supervox/partition.h"

#include "core/alloc.h"

#include <limits.h>
#include <stdlib.h>

struct sv_par_split {
  int64_t ncells, npoints;  /* of the mesh the owners were made for */
  int32_t *owner;           /* rank of each cell; only on rank 0 */
};

void sv_par_split_destroy(sv_par_split **s)
{
  if (!s || !*s)
    return;
  free((*s)->owner);
  free(*s);
  *s = NULL;
}

enum { TAG_SIZE = 41, TAG_READY = 42, TAG_BYTES = 43 };
#define CHUNK ((size_t)1 << 30) /* MPI counts are ints */

/* Sends n bytes (n < 0: "I could not make them") once the receiver says it has room. */
static sv_status send_bytes(MPI_Comm comm, int to, const char *buf, int64_t n)
{
  PAR_MPI(MPI_Send(&n, 1, MPI_INT64_T, to, TAG_SIZE, comm), "MPI_Send of a piece's size to rank %d", to);
  if (n < 0)
    return SV_OK;
  int ready = 0;
  PAR_MPI(MPI_Recv(&ready, 1, MPI_INT, to, TAG_READY, comm, MPI_STATUS_IGNORE), "MPI_Recv from rank %d", to);
  for (size_t off = 0; ready && off < (size_t)n; off += CHUNK) {
    const size_t k = (size_t)n - off < CHUNK ? (size_t)n - off : CHUNK;
    PAR_MPI(MPI_Send(buf + off, (int)k, MPI_BYTE, to, TAG_BYTES, comm), "MPI_Send of a piece to rank %d", to);
  }
  return SV_OK; /* a receiver without room reports it itself */
}

static sv_status recv_bytes(MPI_Comm comm, int from, char **buf, int64_t *n)
{
  *buf = NULL;
  PAR_MPI(MPI_Recv(n, 1, MPI_INT64_T, from, TAG_SIZE, comm, MPI_STATUS_IGNORE), "MPI_Recv of a piece's size from rank %d",
          from);
  if (*n < 0)
    return sv_error(SV_ERR_MPI, "rank %d could not make this rank's piece", from);
  sv_status st = SV_ALLOC(*buf, (size_t)(*n ? *n : 1), "a piece of the mesh");
  const int ready = st == SV_OK;
  const sv_status sst = par_mpi_check(MPI_Send(&ready, 1, MPI_INT, from, TAG_READY, comm), "MPI_Send to rank %d", from);
  st = st == SV_OK ? sst : st;
  for (size_t off = 0; st == SV_OK && off < (size_t)*n; off += CHUNK) {
    const size_t k = (size_t)*n - off < CHUNK ? (size_t)*n - off : CHUNK;
    st = par_mpi_check(MPI_Recv(*buf + off, (int)k, MPI_BYTE, from, TAG_BYTES, comm, MPI_STATUS_IGNORE),
                       "MPI_Recv of a piece from rank %d", from);
  }
  if (st != SV_OK) {
    free(*buf);
    *buf = NULL;
  }
  return st;
}

/* Rank 0: the owners of whole's cells, kept from the last step when the counts still match. */
static sv_status owners_for(const sv_mesh *whole, int size, sv_partition_method how, sv_par_split **split)
{
  sv_par_split *s = *split;
  if (s && s->owner && s->ncells == whole->ncells && s->npoints == whole->npoints)
    return SV_OK;
  if (!s) {
    SV_CALL(SV_CALLOC(s, 1, "a partition"));
    *split = s;
  }
  free(s->owner);
  s->owner = NULL;
  SV_CALL(SV_ALLOC(s->owner, (size_t)(whole->ncells ? whole->ncells : 1), "cell owners"));
  const double t = sv_time_now();
  const sv_status st = sv_partition_cells(whole, size, how, s->owner);
  if (st != SV_OK) {
    free(s->owner);
    s->owner = NULL;
    return st;
  }
  s->ncells = whole->ncells;
  s->npoints = whole->npoints;
  SV_INFO("partitioned %lld cells into %d pieces (%s) in %.2f s", (long long)whole->ncells, size,
          sv_partition_method_name(how), sv_time_now() - t);
  return SV_OK;
}

/* Rank 0: piece p made and sent; a failure to make it is told to rank p too. */
static sv_status send_piece(MPI_Comm comm, const sv_mesh *whole, const int32_t *owner, int p, int size)
{
  sv_mesh *piece = NULL;
  void *bytes = NULL;
  size_t n = 0;
  sv_status st = sv_partition_piece(whole, owner, p, size, 1, &piece);
  if (st == SV_OK)
    st = par_mesh_pack(piece, &bytes, &n);
  sv_mesh_destroy(&piece);
  const sv_status sent = send_bytes(comm, p, bytes, st == SV_OK ? (int64_t)n : -1);
  free(bytes);
  return st != SV_OK ? st : sent;
}

sv_status sv_par_read_split(MPI_Comm user_comm, const char *path, int step, const sv_read_options *o,
                            sv_partition_method how, sv_par_split **split, sv_mesh **out)
{
  *out = NULL;
  MPI_Comm comm;
  int rank, size;
  SV_CALL(par_comm(user_comm, &comm, &rank, &size));
  sv_mesh *whole = NULL, *mine = NULL;
  sv_status st = SV_OK;
  if (rank == 0) {
    sv_dataset *ds = NULL;
    st = sv_dataset_open(path, o, &ds);
    if (st == SV_OK)
      st = sv_dataset_read(ds, step, o, &whole);
    sv_dataset_destroy(&ds);
    if (st == SV_OK)
      st = owners_for(whole, size, how, split);
  }
  st = sv_par_agree(comm, st);
  if (st == SV_OK && rank == 0) {
    int p = 1;
    for (; p < size && st == SV_OK; ++p)
      st = send_piece(comm, whole, (*split)->owner, p, size);
    for (; p < size; ++p) /* after a failure the ranks not reached yet hear "no piece" */
      send_bytes(comm, p, NULL, -1);
    if (st == SV_OK)
      st = sv_partition_piece(whole, (*split)->owner, 0, size, 1, &mine);
    if (st == SV_OK)
      mine->skipped = whole->skipped;
  } else if (st == SV_OK) {
    char *bytes = NULL;
    int64_t n = 0;
    st = recv_bytes(comm, 0, &bytes, &n);
    if (st == SV_OK)
      st = par_mesh_unpack(bytes, (size_t)n, path, &mine);
    free(bytes);
  }
  sv_mesh_destroy(&whole);
  st = sv_par_agree(comm, st);
  if (st != SV_OK) {
    sv_mesh_destroy(&mine);
    return st;
  }
  *out = mine;
  return SV_OK;
}
