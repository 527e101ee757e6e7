/* Renders one scene from a resampled volume REPEATS times in one process and prints, as JSON,
 * the median time of sv_render and its counts: the ray caster alone, without process start,
 * store load or image writing. The scene is tools/bench/render_vs_vtk.py's second viewpoint
 * (cool-to-warm over [-1, 1], opacity 0 up to 0, 0.3 at 0.5, 0.8 at 1, unit 0.05) unless
 * SV_BENCH_AZIMUTH is set (then a fitted camera); SV_BENCH_LEAF sets the BONO leaf size (8);
 * SV_BENCH_TOUCH writes the image buffer once before the first render ("first" then shows what
 * is left of a fresh process's first-render cost besides page faults on that buffer).
 * OUT.png, when given, gets the last image over black, for `supervox compare` against a reference.
 * usage: bench_render FILE FIELD RESOLUTION COUNTS STEP SIZE REPEATS [OUT.png] */
#include "supervox/io.h"
#include "supervox/layout.h"
#include "supervox/log.h"
#include "supervox/render.h"
#include "supervox/resample.h"
#include "supervox/image.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int fail(void)
{
  fprintf(stderr, "bench_render: %s\n", sv_last_error());
  return 1;
}

int main(int argc, char **argv)
{
  if (argc < 8) {
    fprintf(stderr, "usage: bench_render FILE FIELD RESOLUTION COUNTS STEP SIZE REPEATS [OUT.png]\n");
    return 2;
  }
  const int res = atoi(argv[3]), counts = atoi(argv[4]), size = atoi(argv[6]), repeats = atoi(argv[7]);
  const double step = atof(argv[5]);
  if (res < 2 || counts < 1 || size < 1 || repeats < 1 || repeats > 1000 || !(step >= 0)) {
    fprintf(stderr, "bench_render: bad RESOLUTION, COUNTS, STEP, SIZE or REPEATS\n");
    return 2;
  }
  sv_mesh *m = NULL;
  if (sv_mesh_read(argv[1], NULL, &m) != SV_OK)
    return fail();
  double b[6];
  sv_mesh_bounds(m, b);
  sv_layout_options lo;
  sv_layout_options_init(&lo);
  for (int d = 0; d < 3; ++d) {
    lo.counts[d] = counts;
    lo.resolution[d] = res;
  }
  sv_layout *l = NULL;
  sv_resample_map *map = NULL;
  sv_volume *v = NULL;
  const sv_field f = {argv[2], -1, -1};
  if (sv_layout_create(b, &lo, &l) != SV_OK || sv_resample_first(m, l, NULL, 0, &f, &map, &v) != SV_OK ||
      sv_volume_build_trees(v, getenv("SV_BENCH_LEAF") ? atoi(getenv("SV_BENCH_LEAF")) : 8, 0) != SV_OK)
    return fail();
  const double cx[3] = {-1, 0, 1};
  const float rgb[9] = {0.23137f, 0.29804f, 0.75294f, 0.865f, 0.865f, 0.865f, 0.70588f, 0.01569f, 0.14902f};
  const double ox[4] = {-1, 0, 0.5, 1};
  const float oa[4] = {0, 0, 0.3f, 0.8f};
  sv_transfer *tf = NULL;
  if (sv_transfer_create(cx, rgb, 3, ox, oa, 4, 0.05, -1, 1, &tf) != SV_OK)
    return fail();
  sv_camera cam = {{-1.4, -1.9, 1.2}, {0.5, 0.5, 0.5}, {0, 0, 1}, 30, 0, size, size};
  if (getenv("SV_BENCH_AZIMUTH"))
    sv_camera_fit(b, atof(getenv("SV_BENCH_AZIMUTH")), 25, 30, size, size, &cam);
  sv_render_options o;
  sv_render_options_init(&o);
  o.step = step;
  o.preintegrate = getenv("SV_BENCH_PRE") != NULL;
  if (getenv("SV_BENCH_STRIDE"))
    o.image_stride = atoi(getenv("SV_BENCH_STRIDE"));
  if (getenv("SV_BENCH_TOLERANCE"))
    o.image_tolerance = (float)atof(getenv("SV_BENCH_TOLERANCE"));
  float *rgba = malloc(sizeof(float) * 4 * (size_t)size * size);
  double *t = malloc(sizeof(double) * (size_t)repeats);
  if (!rgba || !t) {
    fprintf(stderr, "bench_render: out of memory\n");
    return 1;
  }
  sv_render_stats s;
  if (getenv("SV_BENCH_TOUCH"))
    memset(rgba, 0, sizeof(float) * 4 * (size_t)size * size);
  for (int r = 0; r < repeats; ++r) {
    const double t0 = sv_time_now();
    if (sv_render(v, tf, &cam, &o, rgba, &s) != SV_OK)
      return fail();
    t[r] = sv_time_now() - t0;
  }
  const double first = t[0], med = sv_median(t, repeats);
  printf("{\"first\": %.5f, \"median\": %.5f, \"min\": %.5f, \"rays\": %lld, \"samples\": %lld, \"skipped\": %lld, "
         "\"terminated\": %lld, \"pixels_cast\": %lld, \"pixels_interpolated\": %lld}\n",
         first, med, t[0], (long long)s.rays, (long long)s.samples, (long long)s.skipped, (long long)s.terminated,
         (long long)s.pixels_cast, (long long)s.pixels_interpolated);
  if (argc > 8) {
    const float bg[3] = {0, 0, 0};
    float *out = malloc(sizeof(float) * 3 * (size_t)size * size);
    if (!out) {
      fprintf(stderr, "bench_render: out of memory\n");
      return 1;
    }
    sv_image_over_background(rgba, size, size, bg, out);
    if (sv_image_write(argv[8], size, size, 3, out) != SV_OK)
      return fail();
    free(out);
  }
  free(t);
  free(rgba);
  sv_transfer_destroy(&tf);
  sv_volume_destroy(&v);
  sv_resample_map_destroy(&map);
  sv_layout_destroy(&l);
  sv_mesh_destroy(&m);
  return 0;
}
