/* Cutting a mesh into pieces, two ways (coordinate bisection, METIS's vertex-based partition):
 * median times of REPS runs each, interleaved, of giving the cells owners and of making every
 * piece with its layer of overlap, and what the cut costs later: the overlap cells (sent and
 * stored twice) and the points on piece boundaries. Prints a markdown table.
 * usage: bench_partition FILE PARTS [REPS] */
#include "supervox/io.h"
#include "supervox/log.h"
#include "supervox/partition.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int cmp(const void *a, const void *b)
{
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

static int fail(void)
{
  fprintf(stderr, "%s\n", sv_last_error());
  return 1;
}

int main(int argc, char **argv)
{
  if (argc < 3) {
    fprintf(stderr, "usage: bench_partition FILE PARTS [REPS]\n");
    return 2;
  }
  const int parts = atoi(argv[2]), reps = argc > 3 ? atoi(argv[3]) : 3;
  if (parts < 1 || reps < 1 || reps > 100) {
    fprintf(stderr, "bench_partition: PARTS >= 1, REPS in 1..100\n");
    return 2;
  }
  sv_mesh *m = NULL;
  if (sv_mesh_read(argv[1], NULL, &m) != SV_OK)
    return fail();
  int32_t *owner = malloc(sizeof(int32_t) * (size_t)m->ncells);
  int32_t *first_part = malloc(sizeof(int32_t) * (size_t)m->npoints);
  double t_cells[2][100], t_pieces[2][100];
  int64_t overlap[2] = {0, 0}, boundary[2] = {0, 0};
  for (int r = 0; r < reps; ++r)
    for (int how = 0; how < 2; ++how) {
      double t = sv_time_now();
      if (sv_partition_cells(m, parts, (sv_partition_method)how, owner) != SV_OK)
        return fail();
      t_cells[how][r] = sv_time_now() - t;
      t = sv_time_now();
      overlap[how] = 0;
      for (int p = 0; p < parts; ++p) {
        sv_mesh *q = NULL;
        if (sv_partition_piece(m, owner, p, parts, 1, &q) != SV_OK)
          return fail();
        const uint8_t *g = sv_mesh_cell_ghosts(q);
        for (int64_t c = 0; g && c < q->ncells; ++c)
          overlap[how] += (g[c] & SV_GHOST_DUPLICATE_CELL) != 0;
        sv_mesh_destroy(&q);
      }
      t_pieces[how][r] = sv_time_now() - t;
      /* points whose cells lie in more than one part */
      for (int64_t v = 0; v < m->npoints; ++v)
        first_part[v] = -1;
      uint8_t *shared = calloc((size_t)(m->npoints > 0 ? m->npoints : 1), 1);
      for (int64_t c = 0; c < m->ncells; ++c)
        for (int64_t k = m->cell_offsets[c]; k < m->cell_offsets[c + 1]; ++k) {
          const int64_t v = m->cell_conn[k];
          if (first_part[v] < 0)
            first_part[v] = owner[c];
          else if (first_part[v] != owner[c])
            shared[v] = 1;
        }
      boundary[how] = 0;
      for (int64_t v = 0; v < m->npoints; ++v)
        boundary[how] += shared[v];
      free(shared);
    }
  printf("| %s, %lld cells, %d parts | owners (s) | pieces (s) | overlap cells | boundary points |\n", argv[1],
         (long long)m->ncells, parts);
  printf("|---|---:|---:|---:|---:|\n");
  for (int how = 0; how < 2; ++how) {
    qsort(t_cells[how], (size_t)reps, sizeof(double), cmp);
    qsort(t_pieces[how], (size_t)reps, sizeof(double), cmp);
    printf("| %s | %.3f | %.3f | %lld (%.1f%%) | %lld (%.1f%%) |\n", sv_partition_method_name((sv_partition_method)how),
           t_cells[how][reps / 2], t_pieces[how][reps / 2], (long long)overlap[how],
           100.0 * (double)overlap[how] / (double)m->ncells, (long long)boundary[how],
           100.0 * (double)boundary[how] / (double)m->npoints);
  }
  free(owner);
  free(first_part);
  sv_mesh_destroy(&m);
  return 0;
}
