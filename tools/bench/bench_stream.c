/* The machine's memory bandwidth and latency, for the renderer's bytes per sample: McCalpin's
 * STREAM kernels (copy, scale, add, triad) over arrays far larger than the caches, on every
 * OpenMP thread and on one, best of REPEATS; and a dependent random walk (one load at a time)
 * through the same memory, and through a block the size of a supervoxel's lattice.
 * usage: bench_stream [MIB_PER_ARRAY [REPEATS]]   (prints JSON) */
#include "supervox/log.h"

#include <omp.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

static double best_of(int repeats, int threads, double *a, const double *b, const double *c, int64_t n, int kernel)
{
  double best = 1e300;
  for (int r = 0; r < repeats; ++r) {
    const double t = sv_time_now();
#pragma omp parallel for num_threads(threads) schedule(static)
    for (int64_t i = 0; i < n; ++i)
      a[i] = kernel == 0 ? b[i] : kernel == 1 ? 3.0 * b[i] : kernel == 2 ? b[i] + c[i] : b[i] + 3.0 * c[i];
    const double dt = sv_time_now() - t;
    best = dt < best ? dt : best;
  }
  return best;
}

/* ns per load of a walk through a random cycle over n slots. */
static double walk_ns(uint32_t *next, int64_t n, int64_t steps)
{
  for (int64_t i = 0; i < n; ++i)
    next[i] = (uint32_t)i;
  uint64_t s = 88172645463325252ull; /* Sattolo's shuffle: one cycle through every slot */
  for (int64_t i = n - 1; i > 0; --i) {
    s ^= s << 13, s ^= s >> 7, s ^= s << 17;
    const int64_t j = (int64_t)(s % (uint64_t)i);
    const uint32_t t = next[i];
    next[i] = next[j];
    next[j] = t;
  }
  uint32_t p = 0;
  const double t = sv_time_now();
  for (int64_t i = 0; i < steps; ++i)
    p = next[p];
  const double dt = sv_time_now() - t;
  if (p == 0xFFFFFFFFu) /* keeps the walk */
    puts("");
  return 1e9 * dt / (double)steps;
}

int main(int argc, char **argv)
{
  const int64_t mib = argc > 1 ? atoll(argv[1]) : 256;
  const int repeats = argc > 2 ? atoi(argv[2]) : 5;
  if (mib < 1 || mib > 4096 || repeats < 1 || repeats > 100) {
    fprintf(stderr, "usage: bench_stream [MIB_PER_ARRAY (1..4096) [REPEATS (1..100)]]\n");
    return 2;
  }
  const int64_t n = mib * 1024 * 1024 / (int64_t)sizeof(double);
  double *a = malloc(sizeof(double) * (size_t)n), *b = malloc(sizeof(double) * (size_t)n),
         *c = malloc(sizeof(double) * (size_t)n);
  uint32_t *next = malloc(sizeof(uint32_t) * 2 * (size_t)n); /* as many bytes as an array */
  if (!a || !b || !c || !next) {
    fprintf(stderr, "bench_stream: out of memory\n");
    return 1;
  }
#pragma omp parallel for schedule(static)
  for (int64_t i = 0; i < n; ++i)
    a[i] = 0, b[i] = 1, c[i] = 2;
  static const char *const names[4] = {"copy", "scale", "add", "triad"};
  static const int arrays[4] = {2, 2, 3, 3};
  const int all = omp_get_max_threads();
  printf("{\"mib_per_array\": %lld, \"threads\": %d", (long long)mib, all);
  for (int th = 0; th < 2; ++th) {
    const int threads = th == 0 ? all : 1;
    printf(", \"%s\": {", th == 0 ? "all_threads_gb_s" : "one_thread_gb_s");
    for (int k = 0; k < 4; ++k) {
      const double t = best_of(repeats, threads, a, b, c, n, k);
      printf("%s\"%s\": %.2f", k ? ", " : "", names[k], 1e-9 * (double)arrays[k] * sizeof(double) * (double)n / t);
    }
    printf("}");
  }
  /* latency: through all of the array, and through 143 KB (a 33^3 float block: in L2) */
  const double far = walk_ns(next, n * 2, 20000000 > n ? n : 20000000), near = walk_ns(next, 33 * 33 * 33, 20000000);
  printf(", \"latency_ns\": {\"memory\": %.1f, \"block_143kb\": %.1f}}\n", far, near);
  free(a);
  free(b);
  free(c);
  free(next);
  return 0;
}
