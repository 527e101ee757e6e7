/* Partial blocks merged at their owners. Each rank sends only the samples its cells filled, as
 * runs of known samples, in one message a rank (MPI_Alltoallv); an owner takes each sample from
 * the lowest rank that knows it. That is what a reduction in rank order keeping the first known
 * value gave, without sending the unknown rest (NaN: most of a piece's blocks). */
#include "par/par_impl.h"

#include "core/alloc.h"

#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* On the wire, 32-bit words: per block its supervoxel, its runs' count, (first sample, length)
 * per run, then the runs' values (float bits). */
static int64_t runs_of(const float *x, int64_t n, int32_t *runs, float *values, int64_t *nvalues)
{
  int64_t nr = 0, nv = 0;
  for (int64_t i = 0; i < n;) {
    while (i < n && x[i] != x[i])
      ++i;
    const int64_t a = i;
    while (i < n && x[i] == x[i])
      ++i;
    if (i > a) {
      if (runs) {
        runs[2 * nr] = (int32_t)a;
        runs[2 * nr + 1] = (int32_t)(i - a);
        memcpy(values + nv, x + a, sizeof(float) * (size_t)(i - a));
      }
      ++nr;
      nv += i - a;
    }
  }
  *nvalues = nv;
  return nr;
}

/* Where the known samples of src are unknown in dst. */
static void take_known(float *dst, const int32_t *runs, int64_t nruns, const float *values)
{
  for (int64_t r = 0; r < nruns; ++r) {
    float *d = dst + runs[2 * r];
    for (int32_t k = 0; k < runs[2 * r + 1]; ++k, ++values)
      if (d[k] != d[k])
        d[k] = *values;
  }
}

static void take_block(float *dst, const float *src, int64_t n)
{
  for (int64_t k = 0; k < n; ++k)
    if (dst[k] != dst[k])
      dst[k] = src[k];
}

static int64_t samples_of(const sv_layout *l, int i)
{
  const int32_t *d = l->sv[i].dims;
  return (int64_t)d[0] * d[1] * d[2];
}

/* This rank's partial blocks of other ranks' supervoxels, packed by owner: words per rank in
 * count, their runs per block in nruns (buf NULL: counted only), then into buf at displ. */
static sv_status pack(const sv_layout *l, const int *owner_of, const sv_volume *part, int rank, int P, int *count,
                      const int *displ, int64_t *nruns, int32_t *buf)
{
  int64_t *words = calloc((size_t)P, sizeof *words);
  SV_CHECK(words, SV_ERR_NOMEM, "out of memory for message sizes");
  for (int b = 0; part && b < part->nblocks; ++b) {
    const int i = part->blocks[b].supervoxel, q = owner_of[i];
    if (q == rank)
      continue;
    const float *x = part->blocks[b].values;
    int64_t nv;
    if (!buf) {
      nruns[b] = runs_of(x, samples_of(l, i), NULL, NULL, &nv);
    } else if (nruns[b] > 0) {
      int32_t *at = buf + displ[q] + words[q];
      at[0] = i;
      at[1] = (int32_t)nruns[b];
      runs_of(x, samples_of(l, i), at + 2, (float *)(at + 2 + 2 * nruns[b]), &nv);
    }
    if (nruns[b] > 0)
      words[q] += 2 + 2 * nruns[b] + nv;
  }
  sv_status st = SV_OK;
  for (int q = 0; q < P; ++q) {
    if (words[q] >= INT_MAX && st == SV_OK)
      st = sv_error(SV_ERR_RANGE, "%lld words of samples for rank %d in one message (more than MPI's int counts)",
                    (long long)words[q], q);
    count[q] = (int)words[q];
  }
  free(words);
  return st;
}

/* One rank's items (n words at w) into the owned blocks (slot: the block of each supervoxel). */
static void unpack(const int32_t *w, int64_t n, int nsv, const int *slot, sv_volume *v)
{
  for (int64_t at = 0; at < n;) {
    const int i = w[at], nr = w[at + 1];
    const int32_t *runs = w + at + 2;
    const float *values = (const float *)(runs + 2 * nr);
    int64_t nv = 0;
    for (int r = 0; r < nr; ++r)
      nv += runs[2 * r + 1];
    if (i >= 0 && i < nsv && slot[i] >= 0) /* a block this rank owns: always, from pack */
      take_known(v->blocks[slot[i]].values, runs, nr, values);
    at += 2 + 2 * (int64_t)nr + nv;
  }
}

sv_status par_merge_partial(MPI_Comm comm, const sv_layout *l, const int *owner_of, const sv_volume *part, sv_volume *v)
{
  int rank, P;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &P);
  int *slot = NULL, *scount = NULL, *sdispl = NULL, *rcount = NULL, *rdispl = NULL;
  int32_t *sbuf = NULL, *rbuf = NULL;
  int64_t *nonfinite = NULL, *nruns = NULL;
  sv_status st = SV_ALLOC(slot, (size_t)(l->n ? l->n : 1), "supervoxel slots");
  if (st == SV_OK)
    st = SV_CALLOC(nonfinite, (size_t)(l->n ? l->n : 1), "per-supervoxel counts");
  if (st == SV_OK)
    st = SV_CALLOC(nruns, (size_t)(part && part->nblocks ? part->nblocks : 1), "runs per block");
  if (st == SV_OK)
    st = SV_CALLOC(scount, (size_t)P, "message sizes");
  if (st == SV_OK)
    st = SV_CALLOC(sdispl, (size_t)P + 1, "message sizes");
  if (st == SV_OK)
    st = SV_CALLOC(rcount, (size_t)P, "message sizes");
  if (st == SV_OK)
    st = SV_CALLOC(rdispl, (size_t)P + 1, "message sizes");
  for (int i = 0; st == SV_OK && i < l->n; ++i) { /* runs are 32-bit sample offsets */
    slot[i] = -1;
    if (samples_of(l, i) > INT32_MAX)
      st = sv_error(SV_ERR_RANGE, "supervoxel %d has %lld samples (at most 2^31 - 1 when merged over ranks)", i,
                    (long long)samples_of(l, i));
  }
  for (int k = 0; st == SV_OK && k < v->nblocks; ++k)
    slot[v->blocks[k].supervoxel] = k;
  for (int b = 0; st == SV_OK && part && b < part->nblocks; ++b)
    nonfinite[part->blocks[b].supervoxel] = part->blocks[b].nonfinite;
  if (st == SV_OK)
    st = pack(l, owner_of, part, rank, P, scount, sdispl, nruns, NULL);
  int64_t stotal = 0;
  for (int q = 0; st == SV_OK && q < P; ++q) {
    sdispl[q] = (int)stotal;
    stotal += scount[q];
  }
  if (st == SV_OK && stotal >= INT_MAX)
    st = sv_error(SV_ERR_RANGE, "%lld words of samples to send (more than MPI's int counts)", (long long)stotal);
  if (st == SV_OK)
    st = SV_ALLOC(sbuf, (size_t)stotal + 1, "samples to send");
  if (st == SV_OK)
    st = pack(l, owner_of, part, rank, P, scount, sdispl, nruns, sbuf);
  st = sv_par_agree(comm, st);
  if (st == SV_OK)
    st = par_mpi_check(MPI_Allreduce(MPI_IN_PLACE, nonfinite, l->n, MPI_INT64_T, MPI_SUM, comm),
                       "MPI_Allreduce of non-finite counts");
  if (st == SV_OK)
    st = par_mpi_check(MPI_Alltoall(scount, 1, MPI_INT, rcount, 1, MPI_INT, comm), "MPI_Alltoall of message sizes");
  int64_t rtotal = 0;
  for (int q = 0; st == SV_OK && q < P; ++q) {
    rdispl[q] = (int)rtotal;
    rtotal += rcount[q];
  }
  if (st == SV_OK && rtotal >= INT_MAX)
    st = sv_error(SV_ERR_RANGE, "%lld words of samples to receive (more than MPI's int counts)", (long long)rtotal);
  if (st == SV_OK)
    st = SV_ALLOC(rbuf, (size_t)rtotal + 1, "samples received");
  st = sv_par_agree(comm, st);
  if (st == SV_OK)
    st = par_mpi_check(MPI_Alltoallv(sbuf, scount, sdispl, MPI_INT32_T, rbuf, rcount, rdispl, MPI_INT32_T, comm),
                       "MPI_Alltoallv of partial blocks");
  if (st == SV_OK) {
    /* ranks in order: each sample from the lowest rank that knows it */
    for (int k = 0; k < v->nblocks; ++k) {
      float *x = v->blocks[k].values;
      const int64_t n = samples_of(l, v->blocks[k].supervoxel);
      for (int64_t s = 0; s < n; ++s)
        x[s] = NAN;
    }
    for (int r = 0; r < P; ++r) {
      if (r != rank) {
        unpack(rbuf + rdispl[r], rcount[r], l->n, slot, v);
        continue;
      }
      for (int b = 0; part && b < part->nblocks; ++b) {
        const int i = part->blocks[b].supervoxel;
        if (owner_of[i] == rank)
          take_block(v->blocks[slot[i]].values, part->blocks[b].values, samples_of(l, i));
      }
    }
#pragma omp parallel for schedule(dynamic, 1)
    for (int k = 0; k < v->nblocks; ++k)
      par_block_stats(&v->blocks[k], samples_of(l, v->blocks[k].supervoxel), nonfinite[v->blocks[k].supervoxel]);
  }
  free(slot);
  free(nonfinite);
  free(nruns);
  free(scount);
  free(sdispl);
  free(rcount);
  free(rdispl);
  free(sbuf);
  free(rbuf);
  return st;
}
