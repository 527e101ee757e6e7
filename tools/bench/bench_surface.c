/* Surfaces from the cells of one mesh, read once: the median of K extractions of an isosurface
 * by looking at every cell, the interval structure's build, the same isosurface through it, and
 * a plane slice by looking at every cell and through the cell bins (their build once); as JSON
 * (seconds, triangles, cells visited).
 * With STORE (a directory), also the interval structure's trip through a volume store: its key
 * (the mesh's and field's content hashes), encoded and written, read and decoded.
 * usage: bench_surface FILE FIELD ISO[,ISO...] [K [STORE]] */
#include "supervox/io.h"
#include "supervox/log.h"
#include "supervox/store.h"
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
  if (argc > 5 && iv) { /* the structure through a store, the median of K trips */
    sv_store_options so;
    sv_store_options_init(&so);
    so.dir = argv[5];
    sv_store *st = NULL;
    double tk[64], tp[64], tg[64];
    if (sv_store_open(&so, &st) != SV_OK) {
      fprintf(stderr, "bench_surface: %s\n", sv_last_error());
      return 1;
    }
    for (int k = 0; k < K && k < 64; ++k) {
      sv_key mk, fk, key;
      double t0 = sv_time_now();
      sv_hash_mesh(m, &mk);
      sv_hash_array(f, &fk);
      sv_surface_index_key(SV_INTERVALS_KIND, &mk, &fk, -1, &key);
      tk[k] = sv_time_now() - t0;
      void *bytes = NULL;
      size_t n = 0;
      t0 = sv_time_now();
      sv_status ok = sv_intervals_encode(iv, &bytes, &n);
      if (ok == SV_OK)
        ok = sv_store_index_put(st, &key, bytes, n);
      tp[k] = sv_time_now() - t0;
      free(bytes);
      sv_intervals *back = NULL;
      t0 = sv_time_now();
      if (ok == SV_OK)
        ok = sv_store_index_get(st, &key, &bytes, &n);
      if (ok == SV_OK)
        ok = sv_intervals_decode(m, f, -1, bytes, n, &back);
      tg[k] = sv_time_now() - t0;
      free(bytes);
      sv_intervals_destroy(&back);
      if (ok != SV_OK) {
        fprintf(stderr, "bench_surface: %s\n", sv_last_error());
        return 1;
      }
    }
    printf("{\"store_key_seconds\": %.6f, \"store_put_seconds\": %.6f, \"store_get_seconds\": %.6f}\n", median(tk, K),
           median(tp, K), median(tg, K));
    sv_store_close(&st);
  }
  sv_cell_bins_destroy(&bins);
  sv_intervals_destroy(&iv);
  sv_mesh_destroy(&m);
  return 0;
}
