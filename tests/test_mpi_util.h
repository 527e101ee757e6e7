/* What the MPI suites share: start and end (failures summed over ranks, the exit status ctest
 * reads), and the difference of two volumes' gradients. */
#pragma once

#include "supervox/log.h"
#include "supervox/resample.h"

#include "test_util.h"

#include <math.h>
#include <mpi.h>

static int rank, size;

static inline void mpi_test_start(int *argc, char ***argv)
{
  int provided;
  MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided);
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  sv_log_set_level(SV_LOG_ERROR);
}

static inline int mpi_test_end(void)
{
  int failures = test_failures, sum = 0;
  MPI_Allreduce(&failures, &sum, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD);
  if (rank == 0)
    fprintf(stderr, "%d ranks: %d checks on rank 0, %d failures on all ranks\n", size, test_checks, sum);
  MPI_Finalize();
  return sum ? 1 : 0;
}

/* The largest gradient difference between v's blocks and the same supervoxels of ref, with
 * ref's largest component there; returns the components NaN on one side only. */
static inline int64_t gradient_error(const sv_volume *v, const sv_volume *ref, double *worst, double *largest)
{
  int64_t nan_apart = 0;
  *worst = *largest = 0;
  for (int k = 0; k < v->nblocks; ++k) {
    const int w = sv_volume_block_of(ref, v->blocks[k].supervoxel);
    const int32_t *d = v->layout->sv[v->blocks[k].supervoxel].dims;
    for (int64_t q = 0; q < 3 * (int64_t)d[0] * d[1] * d[2]; ++q) {
      const float a = v->blocks[k].gradient[q], c = ref->blocks[w].gradient[q];
      nan_apart += (a != a) != (c != c);
      if (a == a && c == c) {
        *worst = fmax(*worst, fabs((double)a - c));
        *largest = fmax(*largest, fabs((double)c));
      }
    }
  }
  return nan_apart;
}
