/* Surfaces from the cells of one mesh, read once: the median of K extractions of an isosurface
 * by looking at every cell, the interval structure's build, the same isosurface through it, and
 * a plane slice by looking at every cell and through the cell bins (their build once); as JSON
 * (seconds, triangles, cells visited).
 * usage: bench_surface FILE FIELD ISO[,ISO...] [K] */
#include "supervox/io.h"
#include "supervox/log.h"
#include "supervox/surface.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int by_value(const void *a, const void *b)
{
  const double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

static double median(double *t, int n)
{
  qsort(t, (size_t)n, sizeof *t, by_value);
  return n % 2 ? t[n / 2] : 0.5 * (t[n / 2 - 1] + t[n / 2]);
}

int main(int argc, char **argv)
{
  if (argc < 4) {
    fprintf(stderr, "usage: bench_surface FILE FIELD ISO[,ISO...] [K]\n");
    return 2;
  }
  const int K = argc > 4 ? atoi(argv[4]) : 5;
  double isos[64];
  int niso = 0;
  for (char *s = argv[3]; niso < 64 && *s;) {
    char *end;
    isos[niso++] = strtod(s, &end);
    s = *end ? end + 1 : end;
  }
  sv_mesh *m = NULL;
  sv_array *f = NULL;
  if (sv_mesh_read(argv[1], NULL, &m) != SV_OK || sv_mesh_get_array(m, argv[2], SV_POINT_DATA, &f) != SV_OK) {
    fprintf(stderr, "bench_surface: %s\n", sv_last_error());
    return 1;
  }
  double ts[4][64], build = 0, bins_build = 0;
  int64_t tris[4] = {0}, visited[4] = {0};
  sv_intervals *iv = NULL;
  sv_cell_bins *bins = NULL;
  const double plane[7] = {0.5, 0.5, 0.5, 1.0, 0.7, 0.3, 0};
  for (int k = 0; k < K && k < 64; ++k)
    for (int how = 0; how < 4; ++how) {
      sv_surface s;
      sv_status st = SV_OK;
      if (how == 1 && !iv) { /* the structures once, timed apart */
        const double t0 = sv_time_now();
        st = sv_intervals_build(m, f, -1, &iv);
        build = sv_time_now() - t0;
      } else if (how == 3 && !bins) {
        const double t0 = sv_time_now();
        st = sv_cell_bins_build(m, &bins);
        bins_build = sv_time_now() - t0;
      }
      const double t0 = sv_time_now();
      if (st != SV_OK)
        ;
      else if (how == 0)
        st = sv_isosurface(m, f, -1, isos, niso, NULL, &s);
      else if (how == 1)
        st = sv_isosurface_indexed(m, f, -1, iv, isos, niso, NULL, &s);
      else
        st = sv_slice_indexed(m, how == 3 ? bins : NULL, SV_SLICE_PLANE, plane, NULL, &s);
      ts[how][k] = sv_time_now() - t0;
      if (st != SV_OK) {
        fprintf(stderr, "bench_surface: %s\n", sv_last_error());
        return 1;
      }
      tris[how] = s.ntris;
      visited[how] = s.cells_visited;
      sv_surface_free(&s);
    }
  printf("{\"cells\": %lld, \"isovalues\": %d, \"scan_seconds\": %.6f, \"intervals_build_seconds\": %.6f, "
         "\"intervals_bytes\": %zu, \"indexed_seconds\": %.6f, \"slice_seconds\": %.6f, \"bins_build_seconds\": %.6f, "
         "\"bins_bytes\": %zu, \"slice_bins_seconds\": %.6f, \"triangles\": %lld, \"indexed_triangles\": %lld, "
         "\"slice_triangles\": %lld, \"slice_bins_triangles\": %lld, \"cells_visited\": %lld, "
         "\"slice_cells_visited\": %lld}\n",
         (long long)m->ncells, niso, median(ts[0], K), build, sv_intervals_bytes(iv), median(ts[1], K),
         median(ts[2], K), bins_build, sv_cell_bins_bytes(bins), median(ts[3], K), (long long)tris[0],
         (long long)tris[1], (long long)tris[2], (long long)tris[3], (long long)visited[0], (long long)visited[2]);
  sv_cell_bins_destroy(&bins);
  sv_intervals_destroy(&iv);
  sv_mesh_destroy(&m);
  return 0;
}
