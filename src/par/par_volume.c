/* A volume spread over ranks: supervoxels owned by ranks (round robin, or k-d boxes), resampled
 * once each, from the cell that holds the sample. */
#include "par/par_impl.h"
#include "supervox/resample.h"

#include "core/alloc.h"
#include "supervox/log.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Recursive bisection of the supervoxel index box [lo, hi) among leaves [a, a + n) (n a power
 * of two); leaf i shares its box with rank i + leaves when that rank exists (the ranks beyond
 * the power of two fold into their partner first when compositing). */
static void kd_assign(const sv_layout *l, const int lo[3], const int hi[3], int a, int n, int leaves, int nranks,
                      int *owner)
{
  int axis = 0;
  for (int d = 1; d < 3; ++d)
    axis = hi[d] - lo[d] > hi[axis] - lo[axis] ? d : axis;
  const int extent = hi[axis] - lo[axis];
  const int pair = n == 1 && a + leaves < nranks; /* a leaf with a folding partner */
  if ((n == 1 && !pair) || extent < 2) {
    for (int k = lo[2]; k < hi[2]; ++k)
      for (int j = lo[1]; j < hi[1]; ++j)
        for (int i = lo[0]; i < hi[0]; ++i)
          owner[i + l->counts[0] * (j + l->counts[1] * k)] = a;
    return;
  }
  int mid[3] = {hi[0], hi[1], hi[2]}, lo2[3] = {lo[0], lo[1], lo[2]};
  mid[axis] = lo[axis] + extent / 2;
  lo2[axis] = mid[axis];
  if (pair) {
    kd_assign(l, lo, mid, a, 1, leaves, a + 1, owner); /* nranks a + 1: no further pairing */
    kd_assign(l, lo2, hi, a + leaves, 1, leaves, a + leaves + 1, owner);
    return;
  }
  kd_assign(l, lo, mid, a, n / 2, leaves, nranks, owner);
  kd_assign(l, lo2, hi, a + n / 2, n / 2, leaves, nranks, owner);
}

sv_status sv_par_assign(const sv_layout *l, int nranks, sv_par_ownership how, int *owner)
{
  SV_CHECK(nranks >= 1, SV_ERR_ARG, "%d ranks", nranks);
  if (how == SV_PAR_ROUND_ROBIN) {
    for (int i = 0; i < l->n; ++i)
      owner[i] = i % nranks;
    return SV_OK;
  }
  SV_CHECK(how == SV_PAR_KD, SV_ERR_ARG, "unknown ownership %d", (int)how);
  SV_CHECK(l->uniform && (int64_t)l->counts[0] * l->counts[1] * l->counts[2] == l->n, SV_ERR_UNSUPPORTED,
           "k-d ownership needs a grid of supervoxels");
  int leaves = 1;
  while (2 * leaves <= nranks)
    leaves *= 2;
  const int lo[3] = {0, 0, 0}, hi[3] = {l->counts[0], l->counts[1], l->counts[2]};
  kd_assign(l, lo, hi, 0, leaves, leaves, nranks, owner);
  return SV_OK;
}

sv_status sv_par_owned(const sv_layout *l, const int *owner, int rank, int **ids, int *n)
{
  *ids = NULL;
  *n = 0;
  int *out = malloc(sizeof *out * (size_t)(l->n ? l->n : 1));
  SV_CHECK(out, SV_ERR_NOMEM, "out of memory for a supervoxel list");
  int k = 0;
  for (int i = 0; i < l->n; ++i)
    if (owner[i] == rank)
      out[k++] = i;
  *ids = out;
  *n = k;
  return SV_OK;
}

sv_status sv_par_bounds(MPI_Comm user_comm, const sv_mesh *m, double b[6])
{
  double lo[3], hi[3], mine[6];
  sv_mesh_bounds(m, mine);
  for (int d = 0; d < 3; ++d) {
    lo[d] = -mine[2 * d]; /* one MPI_MAX for both ends */
    hi[d] = mine[2 * d + 1];
  }
  double in[6] = {lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]}, out[6];
  MPI_Comm comm;
  SV_CALL(par_comm_get(user_comm, &comm));
  PAR_MPI(MPI_Allreduce(in, out, 6, MPI_DOUBLE, MPI_MAX, comm), "MPI_Allreduce of mesh bounds");
  for (int d = 0; d < 3; ++d) {
    b[2 * d] = -out[d];
    b[2 * d + 1] = out[3 + d];
  }
  return SV_OK;
}

static void first_known(void *in, void *inout, int *len, MPI_Datatype *type)
{
  (void)type;
  const float *a = in;
  float *b = inout;
  for (int i = 0; i < *len; ++i)
    b[i] = a[i] == a[i] ? a[i] : b[i];
}

sv_status par_first_known_op(MPI_Op *op)
{
  PAR_MPI(MPI_Op_create(first_known, 0, op), "MPI_Op_create");
  return SV_OK;
}

/* Supervoxels whose box meets the box b (the rank's cells): the only ones its cells can fill. */
static sv_status meeting(const sv_layout *l, const double b[6], int **ids, int *n)
{
  *ids = NULL;
  *n = 0;
  int *out = malloc(sizeof *out * (size_t)(l->n ? l->n : 1));
  SV_CHECK(out, SV_ERR_NOMEM, "out of memory for a supervoxel list");
  int k = 0;
  for (int i = 0; i < l->n; ++i) {
    int meets = 1;
    for (int d = 0; d < 3 && meets; ++d)
      meets = l->sv[i].lo[d] <= b[2 * d + 1] && l->sv[i].hi[d] >= b[2 * d];
    if (meets)
      out[k++] = i;
  }
  *ids = out;
  *n = k;
  return SV_OK;
}

void par_block_stats(sv_block *blk, int64_t n, int64_t nonfinite)
{
  int64_t active = 0;
  float lo = INFINITY, hi = -INFINITY;
  for (int64_t i = 0; i < n; ++i) {
    const float x = blk->values[i];
    if (x != x)
      continue;
    ++active;
    lo = x < lo ? x : lo;
    hi = x > hi ? x : hi;
  }
  blk->active = active;
  blk->nonfinite = nonfinite;
  blk->vmin = active ? lo : NAN;
  blk->vmax = active ? hi : NAN;
}

sv_status sv_par_volume_totals(MPI_Comm user_comm, sv_volume *v)
{
  MPI_Comm comm;
  SV_CALL(par_comm_get(user_comm, &comm));
  sv_volume_finish(v);
  double r[2] = {v->active ? -v->range[0] : -INFINITY, v->active ? v->range[1] : -INFINITY};
  int64_t c[2] = {v->active, v->nonfinite};
  PAR_MPI(MPI_Allreduce(MPI_IN_PLACE, r, 2, MPI_DOUBLE, MPI_MAX, comm), "MPI_Allreduce of the volume's range");
  PAR_MPI(MPI_Allreduce(MPI_IN_PLACE, c, 2, MPI_INT64_T, MPI_SUM, comm), "MPI_Allreduce of the volume's counts");
  v->active = c[0];
  v->nonfinite = c[1];
  v->range[0] = c[0] ? -r[0] : NAN;
  v->range[1] = c[0] ? r[1] : NAN;
  return SV_OK;
}

static sv_status sum_stats(MPI_Comm comm, sv_resample_stats *s)
{
  int64_t c[8] = {s->cells_used, s->cells_degenerate, s->cells_inverted, s->cells_ghost,
                  s->samples, s->active, s->tests, s->newton};
  double t[2] = {s->seconds_bin, s->seconds_locate};
  PAR_MPI(MPI_Allreduce(MPI_IN_PLACE, c, 8, MPI_INT64_T, MPI_SUM, comm), "MPI_Allreduce of resampling counts");
  PAR_MPI(MPI_Allreduce(MPI_IN_PLACE, t, 2, MPI_DOUBLE, MPI_MAX, comm), "MPI_Allreduce of resampling times");
  *s = (sv_resample_stats){c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], t[0], t[1]};
  return SV_OK;
}

/* The rank's own blocks from what it resampled (local, taken over; NULL: nothing): local itself
 * when every rank has the whole mesh, else the merge of every rank's partial blocks; then the
 * whole volume's totals. st: how the local work went (agreed on first). */
static sv_status assemble(MPI_Comm comm, int distributed, const sv_layout *l, const int *owner, const sv_field *f,
                          sv_volume *local, sv_status st, sv_volume **out)
{
  int rank, P;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &P);
  int *owned = NULL, nowned = 0;
  sv_volume *v = NULL;
  if (st == SV_OK)
    st = sv_par_owned(l, owner, rank, &owned, &nowned);
  if (!distributed) {
    v = local;
    local = NULL;
    if (st == SV_OK && !v)
      st = sv_volume_create(l, owned, 0, 0, &v); /* owns no supervoxel */
  } else {
    if (st == SV_OK)
      st = sv_volume_create(l, owned, nowned, 0, &v);
    st = sv_par_agree(comm, st);
    if (st == SV_OK)
      st = par_merge_partial(comm, l, owner, local, v);
  }
  st = sv_par_agree(comm, st);
  if (st == SV_OK) {
    snprintf(v->field, sizeof v->field, "%s", f->name);
    v->component = f->component;
    st = sv_par_volume_totals(comm, v);
  }
  free(owned);
  sv_volume_destroy(&local);
  if (st != SV_OK)
    sv_volume_destroy(&v);
  *out = v;
  return st;
}

sv_status sv_par_resample(MPI_Comm user_comm, const sv_mesh *m, int distributed, const sv_layout *l, const int *owner,
                          const sv_field *f, sv_resample_map **map, sv_volume **out, sv_resample_stats *stats)
{
  *out = NULL;
  if (map)
    *map = NULL;
  MPI_Comm comm;
  int rank, P;
  SV_CALL(par_comm(user_comm, &comm, &rank, &P));
  /* the supervoxels this rank fills: its own, or (distributed) those its cells meet */
  int *fill = NULL, nfill = 0;
  sv_status st = SV_OK;
  if (!distributed) {
    st = sv_par_owned(l, owner, rank, &fill, &nfill);
  } else if (m->ncells > 0) {
    double b[6];
    sv_mesh_bounds(m, b);
    st = meeting(l, b, &fill, &nfill);
  }
  sv_resample_map *mp = NULL;
  sv_volume *local = NULL;
  sv_resample_stats rs;
  memset(&rs, 0, sizeof rs);
  if (st == SV_OK && nfill > 0)
    st = sv_resample_first(m, l, fill, nfill, f, &mp, &local);
  if (st == SV_OK && mp)
    rs = *sv_resample_map_stats(mp);
  free(fill);
  st = assemble(comm, distributed, l, owner, f, local, st, out);
  if (st == SV_OK)
    st = sum_stats(comm, &rs);
  if (st != SV_OK) {
    sv_volume_destroy(out);
    sv_resample_map_destroy(&mp);
    return st;
  }
  if (stats)
    *stats = rs;
  if (map)
    *map = mp;
  else
    sv_resample_map_destroy(&mp);
  return SV_OK;
}

sv_status sv_par_resample_again(MPI_Comm user_comm, const sv_resample_map *map, const sv_mesh *m, int distributed,
                                const sv_layout *l, const int *owner, const sv_field *f, sv_volume **out)
{
  *out = NULL;
  MPI_Comm comm;
  SV_CALL(par_comm_get(user_comm, &comm));
  sv_volume *local = NULL;
  const sv_status st = map ? sv_resample(map, m, f, &local) : SV_OK;
  return assemble(comm, distributed, l, owner, f, local, st, out);
}
