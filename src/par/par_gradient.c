/* Central-difference gradients of a volume spread over ranks: a sample on a supervoxel's face
 * takes its neighbour across the face from a supervoxel around it, which another rank may own;
 * those blocks come over first, so the gradients have no seams where ownership changes. */
#include "supervox/gradient.h"
#include "par/par_impl.h"
#include "supervox/resample.h"

#include "core/alloc.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static int64_t samples_of(const sv_supervoxel *s)
{
  return (int64_t)s->dims[0] * s->dims[1] * s->dims[2];
}

/* The supervoxels around supervoxel id in a grid of counts n (up to 26): a sample on a shared
 * face is also the first sample of the next supervoxel along that axis, so its neighbour along
 * another axis can lie in a supervoxel that touches this one along an edge or at a corner. */
static int neighbours(const int n[3], int id, int out[26])
{
  const int c[3] = {id % n[0], (id / n[0]) % n[1], id / (n[0] * n[1])};
  int k = 0;
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int e[3] = {c[0] + dx, c[1] + dy, c[2] + dz};
        if ((dx || dy || dz) && e[0] >= 0 && e[0] < n[0] && e[1] >= 0 && e[1] < n[1] && e[2] >= 0 && e[2] < n[2])
          out[k++] = e[0] + n[0] * (e[1] + n[1] * e[2]);
      }
  return k;
}

sv_status sv_par_gradients_central(MPI_Comm user_comm, sv_volume *v, const int *owner)
{
  const sv_layout *l = v->layout;
  MPI_Comm comm;
  int P, rank;
  SV_CALL(par_comm(user_comm, &comm, &rank, &P));
  const int lattice = l->uniform && (int64_t)l->counts[0] * l->counts[1] * l->counts[2] == l->n;
  if (P == 1 || !lattice) /* no neighbours across ranks, or none looked at across faces */
    return sv_par_agree(comm, sv_volume_gradients_central(v));
  /* wanted[s]: this rank needs supervoxel s (around one of its own, owned elsewhere) */
  char *wanted = NULL;
  int *which = NULL;
  sv_volume *t = NULL;
  MPI_Request *req = NULL;
  int nreq = 0;
  sv_status st = SV_CALLOC(wanted, (size_t)l->n, "supervoxel flags");
  if (st == SV_OK)
    st = SV_ALLOC(which, (size_t)l->n, "supervoxel list");
  int nwhich = 0, nb[26];
  for (int b = 0; st == SV_OK && b < v->nblocks; ++b) {
    which[nwhich++] = v->blocks[b].supervoxel; /* own blocks first, in v's order */
    const int k = neighbours(l->counts, v->blocks[b].supervoxel, nb);
    for (int i = 0; i < k; ++i)
      if (owner[nb[i]] != rank)
        wanted[nb[i]] = 1;
  }
  for (int s = 0; st == SV_OK && s < l->n; ++s)
    if (wanted[s])
      which[nwhich++] = s;
  if (st == SV_OK)
    st = sv_volume_create(l, which, nwhich, 0, &t);
  /* at most one message per (wanted supervoxel) and per (own supervoxel, neighbouring rank) */
  if (st == SV_OK)
    st = SV_ALLOC(req, (size_t)(l->n + 26 * v->nblocks + 1), "MPI requests");
  st = sv_par_agree(comm, st);
  if (st == SV_OK) {
    for (int b = 0; b < v->nblocks; ++b)
      memcpy(t->blocks[b].values, v->blocks[b].values,
             sizeof(float) * (size_t)samples_of(&l->sv[v->blocks[b].supervoxel]));
    /* one tag: messages between two ranks match in the order posted, ascending supervoxel ids;
     * a post that fails leaves no request, and its error is the one reported */
    int err = MPI_SUCCESS;
    for (int b = v->nblocks; b < t->nblocks; ++b) {
      const int s = t->blocks[b].supervoxel;
      nreq += par_keep(MPI_Irecv(t->blocks[b].values, (int)samples_of(&l->sv[s]), MPI_FLOAT, owner[s], 0, comm, &req[nreq]),
                       &err);
    }
    for (int b = 0; b < v->nblocks; ++b) {
      const int s = v->blocks[b].supervoxel;
      const int k = neighbours(l->counts, s, nb);
      for (int i = 0; i < k; ++i) {
        const int q = owner[nb[i]];
        int dup = q == rank; /* several neighbours may share an owner: send once */
        for (int j = 0; j < i && !dup; ++j)
          dup = owner[nb[j]] == q;
        if (dup)
          continue;
        nreq += par_keep(MPI_Isend(v->blocks[b].values, (int)samples_of(&l->sv[s]), MPI_FLOAT, q, 0, comm, &req[nreq]),
                         &err);
      }
    }
    par_keep(MPI_Waitall(nreq, req, MPI_STATUSES_IGNORE), &err);
    st = par_mpi_check(err, "exchanging neighbouring supervoxels");
  }
  if (st == SV_OK)
    st = sv_volume_gradients_central(t);
  if (st == SV_OK)
    st = sv_volume_alloc_gradients(v);
  for (int b = 0; st == SV_OK && b < v->nblocks; ++b)
    memcpy(v->blocks[b].gradient, t->blocks[b].gradient,
           sizeof(float) * 3 * (size_t)samples_of(&l->sv[v->blocks[b].supervoxel]));
  st = sv_par_agree(comm, st);
  sv_volume_destroy(&t);
  free(wanted);
  free(which);
  free(req);
  return st;
}

sv_status sv_par_vertex_gradients(MPI_Comm user_comm, const sv_resample_map *map, const sv_mesh *m, int distributed,
                                  const sv_field *f, const double *vg, sv_volume *v, const int *owner)
{
  MPI_Comm comm;
  int rank, P;
  SV_CALL(par_comm(user_comm, &comm, &rank, &P));
  if (!distributed) /* the map is of this rank's own supervoxels */
    return sv_par_agree(comm, map ? sv_volume_gradients_interpolated(v, map, m, vg) : sv_volume_alloc_gradients(v));
  const sv_layout *l = v->layout;
  /* this rank's partial blocks (those its cells meet) with their gradients; NaN elsewhere */
  sv_volume *part = NULL;
  float *none = NULL;
  int64_t biggest = 1;
  for (int i = 0; i < l->n; ++i)
    biggest = samples_of(&l->sv[i]) > biggest ? samples_of(&l->sv[i]) : biggest;
  sv_status st = map ? sv_resample(map, m, f, &part) : SV_OK;
  if (st == SV_OK && part)
    st = sv_volume_gradients_interpolated(part, map, m, vg);
  if (st == SV_OK)
    st = sv_volume_alloc_gradients(v);
  if (st == SV_OK)
    st = SV_ALLOC(none, (size_t)(3 * biggest), "an empty block");
  for (int64_t i = 0; st == SV_OK && i < 3 * biggest; ++i)
    none[i] = NAN;
  st = sv_par_agree(comm, st);
  MPI_Op op;
  if (st == SV_OK)
    st = par_first_known_op(&op);
  const int have_op = st == SV_OK;
  st = sv_par_agree(comm, st);
  /* each sample's gradient from the lowest rank whose cells hold it, as its value came */
  for (int i = 0, k = 0; st == SV_OK && i < l->n; ++i) {
    if (owner[i] < 0)
      continue;
    const int b = part ? sv_volume_block_of(part, i) : -1;
    float *recv = NULL;
    if (owner[i] == rank) {
      while (k < v->nblocks && v->blocks[k].supervoxel != i)
        ++k;
      recv = v->blocks[k].gradient;
    }
    st = par_mpi_check(MPI_Reduce(b >= 0 ? part->blocks[b].gradient : none, recv, (int)(3 * samples_of(&l->sv[i])),
                                  MPI_FLOAT, op, owner[i], comm),
                       "MPI_Reduce of the gradients of supervoxel %d", i);
  }
  if (have_op)
    MPI_Op_free(&op);
  sv_volume_destroy(&part);
  free(none);
  return st;
}
