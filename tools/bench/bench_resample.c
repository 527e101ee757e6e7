/* Resamples a mesh file into supervoxels and prints, as JSON, the time of each stage, samples
 * per second and peak memory: "first" is the map and the first field (sv_resample_first, of
 * which "bin" and "locate"), "gather" a next field or time step through the map (sv_resample).
 * With REPEATS > 1 the whole resampling runs again in the same process, and "first_again",
 * "gather_again" are the medians of the repeats: memory the process has used before is already
 * backed by the host, which on a virtual machine makes the first touch of fresh memory the
 * largest cost of a cold run (a server that keeps running sees the warm figures).
 * SV_BENCH_TWO_STEP=1 builds the map and gathers the first field in two passes instead.
 * usage: bench_resample FILE FIELD RESOLUTION [COUNTS [REPEATS]] */
#include "supervox/io.h"
#include "supervox/layout.h"
#include "supervox/log.h"
#include "supervox/resample.h"

#include <stdio.h>
#include <stdlib.h>
#include <sys/resource.h>

int main(int argc, char **argv)
{
  if (argc < 4) {
    fprintf(stderr, "usage: bench_resample FILE FIELD RESOLUTION [COUNTS [REPEATS]]\n");
    return 2;
  }
  const int res = atoi(argv[3]);
  const int counts = argc > 4 ? atoi(argv[4]) : 8;
  const int repeats = argc > 5 ? atoi(argv[5]) : 1;
  if (res < 2 || counts < 1 || repeats < 1 || repeats > 100) {
    fprintf(stderr, "bench_resample: bad RESOLUTION, COUNTS or REPEATS\n");
    return 2;
  }
  const int two_step = getenv("SV_BENCH_TWO_STEP") != NULL;
  double t0 = sv_time_now();
  sv_mesh *m = NULL;
  if (sv_mesh_read(argv[1], NULL, &m) != SV_OK) {
    fprintf(stderr, "%s\n", sv_last_error());
    return 1;
  }
  const double t_read = sv_time_now() - t0;
  double b[6];
  sv_mesh_bounds(m, b);
  sv_layout_options o;
  sv_layout_options_init(&o);
  for (int d = 0; d < 3; ++d) {
    o.counts[d] = counts;
    o.resolution[d] = res;
  }
  sv_layout *l = NULL;
  if (sv_layout_create(b, &o, &l) != SV_OK) {
    fprintf(stderr, "%s\n", sv_last_error());
    return 1;
  }
  sv_field f = {argv[2], -1, -1};
  double first[100], gather[100];
  sv_resample_stats s0 = {0};
  size_t map_bytes = 0;
  for (int r = 0; r < repeats; ++r) {
    sv_resample_map *map = NULL;
    sv_volume *v1 = NULL, *v2 = NULL;
    const double t1 = sv_time_now();
    const sv_status st = two_step ? (sv_resample_map_build(m, l, NULL, 0, &map) != SV_OK ? SV_ERR_ARG
                                                                                       : sv_resample(map, m, &f, &v1))
                                  : sv_resample_first(m, l, NULL, 0, &f, &map, &v1);
    const double t2 = sv_time_now();
    if (st != SV_OK || sv_resample(map, m, &f, &v2) != SV_OK) {
      fprintf(stderr, "%s\n", sv_last_error());
      return 1;
    }
    first[r] = t2 - t1;
    gather[r] = sv_time_now() - t2;
    if (r == 0) {
      s0 = *sv_resample_map_stats(map);
      map_bytes = sv_resample_map_bytes(map);
    }
    sv_volume_destroy(&v1);
    sv_volume_destroy(&v2);
    sv_resample_map_destroy(&map);
  }
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  const double f0 = first[0], g0 = gather[0];
  const double fa = repeats > 1 ? sv_median(first + 1, repeats - 1) : f0;
  const double ga = repeats > 1 ? sv_median(gather + 1, repeats - 1) : g0;
  printf("{\"read\": %.4f, \"first\": %.4f, \"bin\": %.4f, \"locate\": %.4f, \"gather\": %.4f, \"first_again\": %.4f, "
         "\"gather_again\": %.4f, \"samples\": %lld, \"active\": %lld, \"tests\": %lld, \"newton\": %lld, \"cells\": %lld, "
         "\"map_bytes\": %zu, \"peak_rss_kb\": %ld, \"samples_per_second\": %.4g}\n",
         t_read, f0, s0.seconds_bin, s0.seconds_locate, g0, fa, ga, (long long)s0.samples, (long long)s0.active,
         (long long)s0.tests, (long long)s0.newton, (long long)m->ncells, map_bytes, ru.ru_maxrss,
         (double)s0.samples / f0);
  sv_layout_destroy(&l);
  sv_mesh_destroy(&m);
  return 0;
}
