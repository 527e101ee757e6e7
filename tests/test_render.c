/* The renderer against analytic answers: a constant field in a box gives 1 - exp(-sigma L) per
 * pixel, a linear field the closed-form emission-absorption integral; the same image on 1 and
 * 2 threads and with culling or skipping off; layouts agree; compositing order; bad input. */
#include "supervox/composite.h"
#include "supervox/gen.h"
#include "supervox/gradient.h"
#include "supervox/render.h"

#include "test_lattice.h"

#include <omp.h>
#include <string.h>

static double constant(const double x[3]) { (void)x; return 0.5; }
static double height(const double x[3]) { return x[2]; }
static double top_slab(const double x[3]) { return x[2] > 0.93 ? 1 : 0; }
static double bump(const double x[3]) { return exp(-8 * ((x[0] - .5) * (x[0] - .5) + (x[1] - .4) * (x[1] - .4) + (x[2] - .6) * (x[2] - .6))); }

/* The volume of layout l sampled from f, with trees. */
static sv_volume *fill(const sv_layout *l, field_fn f) { return fill_some(l, f, NULL, 0); }

/* A volume over [0,1]^3 sampled from f, with trees. */
static sv_volume *volume_of(int counts, int res, field_fn f, sv_layout **lp)
{
  *lp = unit_layout(counts, res);
  return fill(*lp, f);
}

static sv_transfer *flat_tf(float r, float g, float b, float a, double unit)
{
  const double x[2] = {0, 1};
  const float rgb[6] = {r, g, b, r, g, b}, op[2] = {a, a};
  sv_transfer *t = NULL;
  REQUIRE_OK(sv_transfer_create(x, rgb, 2, x, op, 2, unit, 0, 1, &t));
  return t;
}

/* Viridis over [0, 1], transparent below lo (so skipping has work to do), 0.6 at 1. */
static sv_transfer *viridis_above(double lo)
{
  const double ox[3] = {0, lo, 1};
  const float oa[3] = {0, 0, 0.6f};
  const double *cx;
  const float *crgb;
  int nc;
  REQUIRE_OK(sv_colormap("viridis", &cx, &crgb, &nc));
  sv_transfer *tf = NULL;
  REQUIRE_OK(sv_transfer_create(cx, crgb, nc, ox, oa, 3, 0.2, 0, 1, &tf));
  return tf;
}

static sv_camera ortho_down(int w, int h)
{
  sv_camera c = {{0.5, 0.5, 3}, {0.5, 0.5, 0}, {0, 1, 0}, 0, 1.5, w, h};
  return c;
}

static sv_camera oblique(int w, int h)
{
  sv_camera c = {{1.9, -1.4, 2.2}, {0.5, 0.5, 0.5}, {0, 0, 1}, 35, 0, w, h};
  return c;
}

static double path_length(const sv_camera *c, int x, int y)
{
  sv_view v;
  sv_view_init(c, &v);
  double o[3], d[3];
  sv_view_ray(&v, x + 0.5, y + 0.5, o, d);
  double a = -INFINITY, b = INFINITY;
  for (int k = 0; k < 3; ++k) {
    const double t0 = (0 - o[k]) / d[k], t1 = (1 - o[k]) / d[k];
    a = fmax(a, fmin(t0, t1));
    b = fmin(b, fmax(t0, t1));
  }
  return b > a ? b - fmax(a, 0) : 0;
}

static float *render(const sv_volume *v, const sv_transfer *tf, const sv_camera *c, const sv_render_options *o)
{
  float *img = malloc(sizeof(float) * 4 * (size_t)c->width * (size_t)c->height);
  sv_render_stats st;
  REQUIRE_OK(sv_render(v, tf, c, o, img, &st));
  return img;
}

static double max_diff(const float *a, const float *b, int64_t n)
{
  double m = 0;
  for (int64_t i = 0; i < n; ++i)
    m = fmax(m, fabs((double)a[i] - b[i]));
  return m;
}

static void constant_box(void)
{
  sv_layout *l;
  sv_volume *v = volume_of(3, 25, constant, &l);
  const double unit = 0.5, sigma = -log(1 - 0.3) / unit;
  sv_transfer *tf = flat_tf(1.0f, 0.5f, 0.25f, 0.3f, unit);
  for (int cam = 0; cam < 3; ++cam) {
    const sv_camera c = cam == 0 ? ortho_down(61, 47) : oblique(53, 41);
    sv_render_options o;
    sv_render_options_init(&o);
    o.termination = 0;
    o.jitter = cam == 2; /* wherever in a step the sample is, a constant field is exact */
    float *img = render(v, tf, &c, &o);
    double worst = 0, hit = 0;
    for (int y = 0; y < c.height; ++y)
      for (int x = 0; x < c.width; ++x) {
        const double L = path_length(&c, x, y), A = 1 - exp(-sigma * L);
        const float *p = &img[4 * (y * c.width + x)];
        worst = fmax(worst, fabs(p[3] - A));
        worst = fmax(worst, fabs(p[0] - A));
        worst = fmax(worst, fabs(p[1] - 0.5 * A));
        worst = fmax(worst, fabs(p[2] - 0.25 * A));
        hit += L > 0;
      }
    CHECK(worst < 2e-6 && hit > 100, "%s camera%s: constant box off by %g (%g pixels hit)", cam ? "perspective" : "ortho",
          cam == 2 ? ", jitter" : "", worst, hit);
    free(img);
  }
  sv_transfer_destroy(&tf);
  sv_volume_destroy(&v);
  sv_layout_destroy(&l);
}

static void linear_field(void)
{
  sv_layout *l;
  sv_volume *v = volume_of(2, 33, height, &l);
  const double x[2] = {0, 1};
  const float rgb[6] = {0, 0, 0, 1, 1, 1}, op[2] = {0.5f, 0.5f};
  sv_transfer *tf = NULL;
  REQUIRE_OK(sv_transfer_create(x, rgb, 2, x, op, 2, 1.0, 0, 1, &tf));
  const double s = log(2.0);
  /* down the z axis from z = 1: v(s) = 1 - s, C = integral of (1 - s) s e^{-s s} */
  const double want = (1 - exp(-s)) - (1 - exp(-s) * (1 + s)) / s;
  const sv_camera c = ortho_down(31, 31);
  sv_render_options o;
  sv_render_options_init(&o);
  o.termination = 0;
  o.step = 1.0 / 512;
  float *img = render(v, tf, &c, &o);
  const float *p = &img[4 * (15 * 31 + 15)];
  CHECK(fabs(p[0] - want) < 1e-5 && fabs(p[3] - 0.5) < 1e-6, "linear field: %.8f, want %.8f (alpha %g)", p[0], want,
        p[3]);
  free(img);
  /* pre-integrated steps of an eighth: exact for a linear colour under a constant sigma (the
   * halves' attenuation) but for the opacity table's interpolation (1e-5 here), where midpoint
   * steps are off by the step squared */
  o.step = 1.0 / 8;
  img = render(v, tf, &c, &o);
  const double mid_err = fabs(img[4 * (15 * 31 + 15)] - want);
  free(img);
  o.preintegrate = 1;
  img = render(v, tf, &c, &o);
  p = &img[4 * (15 * 31 + 15)];
  CHECK(fabs(p[0] - want) < 3e-5 && fabs(p[3] - 0.5) < 3e-5 && mid_err > 1e-4,
        "pre-integrated, step 1/8: %.8f, want %.8f (alpha %g); midpoint off by %g", p[0], want, p[3], mid_err);
  free(img);
  sv_transfer_destroy(&tf);
  /* a thin band of opacity between two samples: midpoint steps miss it, pre-integrated ones take
   * its optical depth exactly (the value is linear along the ray) */
  const double bx[5] = {0, 0.45, 0.5, 0.55, 1};
  const float brgb[15] = {1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1}, ba[5] = {0, 0, 0.9f, 0, 0};
  REQUIRE_OK(sv_transfer_create(bx, brgb, 5, bx, ba, 5, 0.1, 0, 1, &tf));
  double depth = 0; /* the integral of sigma over the ray, which crosses every value once */
  for (int i = 0; i < 200000; ++i) {
    const double val = (i + 0.5) / 200000, a = val < 0.45 || val > 0.55 ? 0 : 0.9 * (1 - fabs(val - 0.5) / 0.05);
    depth += -log1p(-a) / 0.1 / 200000;
  }
  const double band = 1 - exp(-depth);
  o.preintegrate = 0;
  img = render(v, tf, &c, &o);
  const float missed = img[4 * (15 * 31 + 15) + 3];
  free(img);
  o.preintegrate = 1;
  img = render(v, tf, &c, &o);
  p = &img[4 * (15 * 31 + 15)];
  CHECK(missed < 1e-6 && fabs(p[3] - band) < 2e-3 && fabs(p[0] - band) < 2e-3,
        "thin band at step 1/8: midpoint alpha %g, pre-integrated %g (colour %g), want %g", missed, p[3], p[0], band);
  free(img);
  sv_transfer_destroy(&tf);
  sv_volume_destroy(&v);
  sv_layout_destroy(&l);
}

/* Shading a field whose gradient points at the eye: every sample's colour becomes
 * c (ambient + diffuse) + specular. */
static void shading(void)
{
  sv_layout *l;
  sv_volume *v = volume_of(2, 17, height, &l);
  REQUIRE_OK(sv_volume_gradients_central(v));
  const double unit = 0.5, sigma = -log(1 - 0.3) / unit;
  sv_transfer *tf = flat_tf(0.5f, 0.25f, 0.1f, 0.3f, unit);
  const sv_camera c = ortho_down(21, 21);
  sv_render_options o;
  sv_render_options_init(&o);
  o.termination = 0;
  o.shade = 1;
  float *img = render(v, tf, &c, &o);
  const float *p = &img[4 * (10 * 21 + 10)];
  const double A = 1 - exp(-sigma), lit = o.ambient + o.diffuse;
  const double want[3] = {(0.5 * lit + o.specular) * A, (0.25 * lit + o.specular) * A, (0.1 * lit + o.specular) * A};
  CHECK(fabs(p[0] - want[0]) < 1e-5 && fabs(p[1] - want[1]) < 1e-5 && fabs(p[2] - want[2]) < 1e-5 && fabs(p[3] - A) < 1e-6,
        "shaded %g %g %g, want %g %g %g", p[0], p[1], p[2], want[0], want[1], want[2]);
  free(img);
  sv_layout *l2;
  sv_volume *bare = volume_of(2, 17, height, &l2);
  float out[4];
  sv_camera one = ortho_down(1, 1);
  CHECK(sv_render(bare, tf, &one, &o, out, NULL) == SV_ERR_ARG && strstr(sv_last_error(), "gradients"),
        "shading without gradients: %s", sv_last_error());
  sv_volume_destroy(&bare);
  sv_layout_destroy(&l2);
  sv_transfer_destroy(&tf);
  sv_volume_destroy(&v);
  sv_layout_destroy(&l);
}

/* s (2 bump(x / L) - 1), for magnitudes() */
static double bump_scale = 1, space_scale = 1;
static double scaled_bump(const double x[3])
{
  const double y[3] = {x[0] / space_scale, x[1] / space_scale, x[2] / space_scale};
  return bump_scale * (2 * bump(y) - 1);
}

static double psnr(const float *a, const float *b, int64_t n)
{
  double s = 0;
  for (int64_t i = 0; i < n; ++i)
    s += ((double)a[i] - b[i]) * ((double)a[i] - b[i]);
  return s > 0 ? 10 * log10((double)n / s) : INFINITY;
}

/* The picture does not depend on the units: values, transfer points and range scaled by s from
 * 1e-30 to 1e30 (and to 3e38, a range wider than a float), and space by L with the camera and
 * the opacity unit, give the picture at s = L = 1 (PSNR >= 60 dB), shaded or not (gradients
 * s / L down to 1e-40, subnormal). An absolute floor on the table's width once flattened fields
 * of 1e-15 to a constant picture. */
static void magnitudes(void)
{
  const struct { double s, L; int shaded; } cases[] = {
    {1, 1, 1}, {1e-30, 1, 1}, {1e-20, 1, 1}, {1e-15, 1, 1}, {1e-10, 1, 1}, {1e-5, 1, 1}, {1e10, 1, 1},
    {1e20, 1, 1}, {1e30, 1, 1}, {3e38, 1, 0}, {1e-30, 1e10, 1}, {1, 1e10, 1}, {1, 1e-10, 1}};
  const int64_t npx = 4 * 48 * 40;
  float *ref[2] = {NULL, NULL};
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; ++i) {
    const double s = cases[i].s, L = cases[i].L;
    bump_scale = s;
    space_scale = L;
    const double bounds[6] = {0, L, 0, L, 0, L};
    sv_layout_options lo;
    sv_layout_options_init(&lo);
    lo.counts[0] = lo.counts[1] = lo.counts[2] = 2;
    lo.resolution[0] = lo.resolution[1] = lo.resolution[2] = 20;
    sv_layout *l;
    REQUIRE_OK(sv_layout_create(bounds, &lo, &l));
    sv_volume *v = fill(l, scaled_bump);
    REQUIRE_OK(sv_volume_gradients_central(v));
    const double cx[3] = {-s, 0, s}, ox[3] = {-s, 0, s};
    const float rgb[9] = {0.1f, 0.2f, 0.9f, 0.9f, 0.9f, 0.9f, 0.9f, 0.2f, 0.1f}, oa[3] = {0.05f, 0.2f, 0.8f};
    sv_transfer *tf = NULL;
    REQUIRE_OK(sv_transfer_create(cx, rgb, 3, ox, oa, 3, 0.3 * L, -s, s, &tf));
    sv_camera c = oblique(48, 40);
    for (int k = 0; k < 3; ++k) {
      c.eye[k] *= L;
      c.at[k] *= L;
    }
    for (int shade = 0; shade <= cases[i].shaded; ++shade) {
      sv_render_options o;
      sv_render_options_init(&o);
      o.shade = shade;
      float *img = render(v, tf, &c, &o);
      if (i == 0) {
        ref[shade] = img;
        double sum = 0;
        for (int64_t k = 3; k < npx; k += 4)
          sum += img[k];
        CHECK(sum > 0.05 * 48 * 40, "the reference picture is nearly empty (%g)", sum);
        continue;
      }
      const double db = psnr(img, ref[shade], npx);
      CHECK(db >= 60, "values x %g, space x %g%s: %.1f dB from the unscaled picture", s, L, shade ? " (shaded)" : "",
            db);
      free(img);
    }
    sv_transfer_destroy(&tf);
    sv_volume_destroy(&v);
    sv_layout_destroy(&l);
  }
  free(ref[0]);
  free(ref[1]);
  bump_scale = space_scale = 1;
}

static void invariance(void)
{
  sv_layout *l1, *l3;
  sv_volume *v1 = volume_of(1, 41, bump, &l1), *v3 = volume_of(4, 41, bump, &l3);
  sv_transfer *tf = viridis_above(0.4);
  const sv_camera c = oblique(67, 45);
  const int64_t n = 4 * 67 * 45;
  sv_render_options o;
  sv_render_options_init(&o);
  float *base = render(v3, tf, &c, &o);
  omp_set_num_threads(1);
  float *one = render(v3, tf, &c, &o);
  omp_set_num_threads(2);
  CHECK(memcmp(base, one, sizeof(float) * (size_t)n) == 0, "1 and 2 threads differ by %g", max_diff(base, one, n));
  sv_render_options x = o;
  x.cull = 0;
  float *nocull = render(v3, tf, &c, &x);
  CHECK(memcmp(base, nocull, sizeof(float) * (size_t)n) == 0, "culling changed pixels by %g", max_diff(base, nocull, n));
  x = o;
  x.skip = 0;
  x.adaptive = 0;
  float *noskip = render(v3, tf, &c, &x);
  CHECK(memcmp(base, noskip, sizeof(float) * (size_t)n) == 0, "BONO skipping changed pixels by %g",
        max_diff(base, noskip, n));
  /* jitter keeps both properties: no thread dependence, skipping changes nothing */
  x = o;
  x.jitter = 1;
  float *jit = render(v3, tf, &c, &x);
  x.skip = 0;
  float *jit_noskip = render(v3, tf, &c, &x);
  CHECK(memcmp(jit, jit_noskip, sizeof(float) * (size_t)n) == 0, "with jitter, skipping changed pixels by %g",
        max_diff(jit, jit_noskip, n));
  CHECK(max_diff(jit, base, n) > 0 && max_diff(jit, base, n) < 0.05, "jitter: %g from the unjittered image",
        max_diff(jit, base, n));
  free(jit);
  free(jit_noskip);
  /* pre-integration: the same on 1 and 2 threads, with skipping or not, whole or in sub-images
   * (every supervoxel integrates its piece of the ray from face to face); over one supervoxel or
   * 4^3 within the faces' extra knots (measured 3.9e-4) */
  x = o;
  x.preintegrate = 1;
  float *pre = render(v3, tf, &c, &x);
  omp_set_num_threads(1);
  float *pre1 = render(v3, tf, &c, &x);
  omp_set_num_threads(2);
  CHECK(memcmp(pre, pre1, sizeof(float) * (size_t)n) == 0, "pre-integrated: 1 and 2 threads differ by %g",
        max_diff(pre, pre1, n));
  float *pre_single = render(v1, tf, &c, &x);
  x.subimages = 1;
  float *pre_subs = render(v3, tf, &c, &x);
  x.subimages = 0;
  x.skip = 0;
  x.adaptive = 0;
  float *pre_noskip = render(v3, tf, &c, &x);
  CHECK(max_diff(pre_noskip, pre_single, n) < 1e-3 && max_diff(pre, pre_noskip, n) < 2e-6 &&
            max_diff(pre, pre_subs, n) <= 2e-6 + o.termination && max_diff(pre, base, n) > 0 &&
            max_diff(pre, base, n) < 0.01,
        "pre-integrated: %g between one supervoxel and 4^3, %g from skipping, %g from sub-images, %g from midpoint steps",
        max_diff(pre_noskip, pre_single, n), max_diff(pre, pre_noskip, n), max_diff(pre, pre_subs, n),
        max_diff(pre, base, n));
  free(pre_subs);
  /* and where a ray's last, shorter step lies in a node jumped, just before something visible at
   * the far face: looking up at a slab under the top, at steps whose last step is shorter than
   * the sample offset and longer */
  {
    sv_layout *ls;
    sv_volume *vs = volume_of(2, 33, top_slab, &ls);
    const sv_camera up = {{0.5, 0.45, -2}, {0.5, 0.5, 0.5}, {0, 1, 0}, 25, 0, 31, 23};
    const int64_t ns = 4 * 31 * 23;
    const double steps[4] = {0.03, 0.07, 0.11, 0.15};
    int differ = 0;
    double worst = 0;
    for (int q = 0; q < 8; ++q) {
      sv_render_options y = o;
      y.preintegrate = 1;
      y.step = steps[q % 4];
      y.jitter = q / 4;
      float *a = render(vs, tf, &up, &y);
      y.skip = 0;
      y.adaptive = 0;
      float *b = render(vs, tf, &up, &y);
      differ += memcmp(a, b, sizeof(float) * (size_t)ns) != 0;
      worst = fmax(worst, max_diff(a, b, ns));
      free(a);
      free(b);
    }
    CHECK(differ == 0, "pre-integrated, a slab at the far face: skipping changed %d of 8 images, by up to %g", differ,
          worst);
    sv_volume_destroy(&vs);
    sv_layout_destroy(&ls);
  }
  free(pre);
  free(pre1);
  free(pre_single);
  free(pre_noskip);
  /* the sub-image path (what ranks will exchange) composites to the same picture */
  x = o;
  x.subimages = 1;
  float *subs = render(v3, tf, &c, &x);
  CHECK(max_diff(base, subs, n) <= 2e-6 + o.termination, "sub-images and per-ray compositing differ by %g",
        max_diff(base, subs, n));
  x.termination = 0;
  float *subs0 = render(v3, tf, &c, &x);
  x.subimages = 0;
  float *rays0 = render(v3, tf, &c, &x);
  CHECK(max_diff(subs0, rays0, n) <= 2e-6, "without early termination, sub-images and rays differ by %g",
        max_diff(subs0, rays0, n));
  /* every ray takes the same steps whatever the layout (a grid from where it enters the
   * volume), and neighbours share their boundary samples: layouts differ by rounding only */
  float *single = render(v1, tf, &c, &x);
  const double dl = max_diff(rays0, single, n);
  CHECK(dl < 2e-6, "one supervoxel and 4^3 differ by %g", dl);
  free(subs);
  free(subs0);
  free(rays0);
  double peak = 0;
  for (int64_t i = 0; i < n; ++i)
    peak = fmax(peak, base[i]);
  CHECK(peak > 0.2, "nothing visible (peak %g)", peak);
  int64_t skipped = 0;
  sv_render_stats st;
  REQUIRE_OK(sv_render(v3, tf, &c, &o, one, &st));
  skipped = st.skipped + st.supervoxels_transparent;
  CHECK(skipped > 0 && st.supervoxels_drawn > 0 && st.supervoxels_drawn < 64, "skipping: %lld jumps, %d drawn",
        (long long)st.skipped, st.supervoxels_drawn);
  /* early termination: an error of at most the threshold */
  sv_transfer *opaque = flat_tf(1, 1, 1, 0.9f, 0.02);
  sv_render_options e = o;
  e.termination = 0;
  float *full = render(v3, opaque, &c, &e);
  e.termination = 0.01f;
  REQUIRE_OK(sv_render(v3, opaque, &c, &e, one, &st));
  CHECK(st.terminated > 0 && max_diff(full, one, n) <= 0.01, "early termination: %lld rays, error %g",
        (long long)st.terminated, max_diff(full, one, n));
  free(full);
  sv_transfer_destroy(&opaque);
  free(base);
  free(one);
  free(nocull);
  free(noskip);
  free(single);
  sv_transfer_destroy(&tf);
  sv_volume_destroy(&v1);
  sv_volume_destroy(&v3);
  sv_layout_destroy(&l1);
  sv_layout_destroy(&l3);
}

/* Image-space refinement: every pixel when the tolerance is 0; fewer rays and an error near the
 * tolerance otherwise, on both casting paths (a grid of supervoxels and user boxes); the same
 * image on 1 and 2 threads; a small bright feature between coarse rays is found by the middle
 * test, or stays within what the test promises (its middle pixel is cast). */
static void refinement(void)
{
  sv_layout *l;
  sv_volume *v = volume_of(4, 41, bump, &l);
  sv_transfer *tf = viridis_above(0.4);
  const sv_camera c = oblique(203, 150); /* not a multiple of the tiles or of the stride */
  const int64_t npx = 203 * 150, n = 4 * npx;
  sv_render_options o;
  sv_render_options_init(&o);
  sv_render_stats st;
  float *full = malloc(sizeof(float) * (size_t)n), *img = malloc(sizeof(float) * (size_t)n),
        *one = malloc(sizeof(float) * (size_t)n);
  REQUIRE_OK(sv_render(v, tf, &c, &o, full, &st));
  CHECK(st.pixels_cast == npx && st.pixels_interpolated == 0, "tolerance 0: %lld cast, %lld interpolated",
        (long long)st.pixels_cast, (long long)st.pixels_interpolated);
  const float tols[3] = {0.002f, 0.01f, 0.03f};
  int64_t last_cast = npx + 1;
  for (int t = 0; t < 3; ++t) {
    o.image_tolerance = tols[t];
    REQUIRE_OK(sv_render(v, tf, &c, &o, img, &st));
    double se = 0;
    for (int64_t i = 0; i < n; ++i)
      se += ((double)img[i] - full[i]) * ((double)img[i] - full[i]);
    const double rmse = sqrt(se / (double)n), worst = max_diff(img, full, n);
    /* measured: RMSE 1.1e-4, 8.4e-4, 1.4e-3 and largest 4.6e-3, 1.6e-2, 2.1e-2 at 0.002, 0.01, 0.03 (the
     * test bounds the error at a cell's middle, so elsewhere it may reach a few tolerances) */
    CHECK(rmse <= 0.1 * tols[t] + 2e-4 && worst <= 3 * tols[t] + 2e-3,
          "tolerance %g: RMSE %g, largest difference %g from every pixel", (double)tols[t], rmse, worst);
    CHECK(st.pixels_cast < npx && st.pixels_cast <= last_cast && st.pixels_interpolated > npx / 4 &&
              st.pixels_cast + st.pixels_interpolated >= npx,
          "tolerance %g: %lld cast, %lld interpolated of %lld", (double)tols[t], (long long)st.pixels_cast,
          (long long)st.pixels_interpolated, (long long)npx);
    last_cast = st.pixels_cast;
    omp_set_num_threads(1);
    REQUIRE_OK(sv_render(v, tf, &c, &o, one, &st));
    omp_set_num_threads(2);
    CHECK(memcmp(img, one, sizeof(float) * (size_t)n) == 0, "tolerance %g: 1 and 2 threads differ by %g",
          (double)tols[t], max_diff(img, one, n));
  }
  sv_volume_destroy(&v);
  sv_layout_destroy(&l);
  /* user boxes (not a grid): the per-tile path, whose tiles also cast the row and column after them */
  const double boxes[12] = {0, 0.5, 0, 1, 0, 1, 0.5, 1, 0, 1, 0, 1};
  const int32_t dims[6] = {21, 41, 41, 21, 41, 41};
  REQUIRE_OK(sv_layout_create_boxes(2, boxes, dims, NULL, &l));
  v = fill(l, bump);
  o.image_tolerance = 0;
  REQUIRE_OK(sv_render(v, tf, &c, &o, full, &st));
  o.image_tolerance = 0.01f;
  REQUIRE_OK(sv_render(v, tf, &c, &o, img, &st));
  double se = 0;
  for (int64_t i = 0; i < n; ++i)
    se += ((double)img[i] - full[i]) * ((double)img[i] - full[i]);
  CHECK(sqrt(se / (double)n) <= 0.0026 && max_diff(img, full, n) <= 0.016 && st.pixels_cast < npx / 2,
        "user boxes, tolerance 0.01: RMSE %g, largest %g, %lld cast", sqrt(se / (double)n), max_diff(img, full, n),
        (long long)st.pixels_cast);
  /* the refined image does not depend on the work items' size */
  sv_render_options t7 = o;
  t7.tile = 7;
  float *img7 = render(v, tf, &c, &t7);
  CHECK(memcmp(img, img7, sizeof(float) * (size_t)n) == 0, "user boxes, tolerance 0.01: tile 7 and 32 differ by %g",
        max_diff(img, img7, n));
  free(img7);
  /* a coarser grid: fewer rays, still bounded (measured: 1439 rays against 4977, RMSE 8.7e-4, largest 1.6e-2) */
  o.image_stride = 16;
  int64_t cast4 = st.pixels_cast;
  REQUIRE_OK(sv_render(v, tf, &c, &o, img, &st));
  se = 0;
  for (int64_t i = 0; i < n; ++i)
    se += ((double)img[i] - full[i]) * ((double)img[i] - full[i]);
  CHECK(st.pixels_cast < cast4 / 2 && sqrt(se / (double)n) <= 0.002 && max_diff(img, full, n) <= 0.03,
        "stride 16, tolerance 0.01: %lld cast (stride 4: %lld), RMSE %g, largest %g", (long long)st.pixels_cast,
        (long long)cast4, sqrt(se / (double)n), max_diff(img, full, n));
  o.image_stride = 3;
  CHECK(sv_render(v, tf, &c, &o, img, &st) == SV_ERR_ARG && strstr(sv_last_error(), "image stride"),
        "stride 3 accepted: %s", sv_last_error());
  o.image_stride = 0;
  /* absurd tolerances */
  const float bad[3] = {-0.1f, 1.5f, NAN};
  for (int b = 0; b < 3; ++b) {
    o.image_tolerance = bad[b];
    CHECK(sv_render(v, tf, &c, &o, img, &st) == SV_ERR_ARG && strstr(sv_last_error(), "image tolerance"),
          "tolerance %g accepted: %s", (double)bad[b], sv_last_error());
  }
  free(full);
  free(img);
  free(one);
  sv_transfer_destroy(&tf);
  sv_volume_destroy(&v);
  sv_layout_destroy(&l);
}

/* User boxes: a ray lying in the plane of an upper face that no box sits on (B's top, y = 0.5)
 * still belongs to B. */
static void user_boxes(void)
{
  const double boxes[12] = {0, 1, 0, 1, 0, 1, 1, 2, 0, 0.5, 0, 1};
  const int32_t dims[6] = {9, 9, 9, 9, 5, 9};
  sv_layout *l = NULL;
  REQUIRE_OK(sv_layout_create_boxes(2, boxes, dims, NULL, &l));
  sv_volume *v = fill(l, constant);
  const double unit = 0.5, sigma = -log(1 - 0.3) / unit;
  sv_transfer *tf = flat_tf(1, 1, 1, 0.3f, unit);
  const sv_camera c = {{1.5, 0.5, 3}, {1.5, 0.5, 0}, {0, 1, 0}, 0, 3, 21, 21};
  for (int subimages = 0; subimages < 2; ++subimages) {
    sv_render_options o;
    sv_render_options_init(&o);
    o.termination = 0;
    o.subimages = subimages;
    float *img = render(v, tf, &c, &o);
    const float a = img[4 * (10 * 21 + 10) + 3];
    CHECK(fabs(a - (1 - exp(-sigma))) < 1e-6, "%s: the ray along B's exposed face has alpha %g, want %g",
          subimages ? "sub-images" : "rays", a, 1 - exp(-sigma));
    /* and a ray through A at x = 0.5 sees A */
    const float a2 = img[4 * (10 * 21 + 3) + 3];
    CHECK(fabs(a2 - (1 - exp(-sigma))) < 1e-6, "ray through A: alpha %g", a2);
    free(img);
  }
  sv_transfer_destroy(&tf);
  sv_volume_destroy(&v);
  sv_layout_destroy(&l);
}

static void compositing(void)
{
  float ra[4] = {0.2f, 0, 0, 0.5f}, rb[4] = {0, 0.3f, 0, 0.6f}, da = 2.0f, db = 1.0f;
  sv_subimage s[2] = {{0, 0, 1, 1, ra, &da, 0}, {0, 0, 1, 1, rb, &db, 1}};
  float out[4];
  REQUIRE_OK(sv_composite(s, 2, 1, 1, out));
  /* b is in front: b + (1 - 0.6) a */
  CHECK(fabsf(out[0] - 0.08f) < 1e-7 && fabsf(out[1] - 0.3f) < 1e-7 && fabsf(out[3] - 0.8f) < 1e-7,
        "composite %g %g %g %g", out[0], out[1], out[2], out[3]);
  /* at equal depths the lower order is in front, whichever sub-image comes first */
  db = da;
  float tie[2][4];
  REQUIRE_OK(sv_composite(s, 2, 1, 1, tie[0]));
  const sv_subimage swapped[2] = {s[1], s[0]};
  REQUIRE_OK(sv_composite(swapped, 2, 1, 1, tie[1]));
  CHECK(!memcmp(tie[0], tie[1], sizeof tie[0]) && fabsf(tie[0][0] - 0.2f) < 1e-7 && fabsf(tie[0][1] - 0.15f) < 1e-7,
        "tie: %g %g against %g %g", tie[0][0], tie[0][1], tie[1][0], tie[1][1]);
}

/* Cropping a sub-image to its visible pixels changes nothing composited. */
static void cropping(void)
{
  enum { W = 7, H = 5 };
  float rgba[4 * W * H], depth[W * H], before[4 * 9 * 8], after[4 * 9 * 8];
  memset(rgba, 0, sizeof rgba);
  for (int i = 0; i < W * H; ++i)
    depth[i] = 1.0f + (float)i;
  const int lit[3][2] = {{2, 1}, {5, 3}, {3, 2}}; /* (x, y) of the pixels with alpha */
  for (int k = 0; k < 3; ++k) {
    float *p = &rgba[4 * (lit[k][1] * W + lit[k][0])];
    p[0] = 0.1f * (float)(k + 1), p[1] = 0.2f, p[3] = 0.5f;
  }
  sv_subimage u = {1, 2, W, H, rgba, depth, 0};
  REQUIRE_OK(sv_composite(&u, 1, 9, 8, before));
  sv_subimage_crop(&u);
  CHECK(u.x0 == 3 && u.y0 == 3 && u.w == 4 && u.h == 3, "cropped to %d,%d %dx%d", u.x0, u.y0, u.w, u.h);
  REQUIRE_OK(sv_composite(&u, 1, 9, 8, after));
  CHECK(!memcmp(before, after, sizeof before), "cropping changed the composite");
  CHECK(u.depth[(3 - 1) * 4 + (5 - 2)] == depth[3 * W + 5], "depth not moved with its pixel");
  memset(rgba, 0, sizeof rgba);
  sv_subimage e = {0, 0, W, H, rgba, depth, 0};
  sv_subimage_crop(&e);
  CHECK(e.w == 0 && e.h == 0, "an empty sub-image kept %dx%d", e.w, e.h);
}

/* The reference (through the cells) and the resampled renderer agree on a linear field. */
static void reference(void)
{
  sv_gen_options go;
  sv_gen_options_init(&go);
  go.cells = 4000;
  go.jitter = 0.2;
  sv_mesh *m = NULL;
  REQUIRE_OK(sv_gen_mesh(&go, 0.0, &m));
  double b[6];
  sv_mesh_bounds(m, b);
  sv_layout_options lo;
  sv_layout_options_init(&lo);
  lo.counts[0] = lo.counts[1] = lo.counts[2] = 2;
  lo.resolution[0] = lo.resolution[1] = lo.resolution[2] = 48;
  sv_layout *l = NULL;
  REQUIRE_OK(sv_layout_create(b, &lo, &l));
  sv_field f = {"linear", -1, -1};
  sv_resample_map *map = NULL;
  sv_volume *v = NULL;
  REQUIRE_OK(sv_resample_first(m, l, NULL, 0, &f, &map, &v));
  REQUIRE_OK(sv_volume_build_trees(v, 8, 0));
  const double *cx;
  const float *crgb;
  int nc;
  REQUIRE_OK(sv_colormap("cool-to-warm", &cx, &crgb, &nc));
  double xs[16];
  for (int i = 0; i < nc; ++i)
    xs[i] = v->range[0] + cx[i] * (v->range[1] - v->range[0]);
  const double ox[2] = {v->range[0], v->range[1]};
  const float oa[2] = {0.0f, 0.5f};
  sv_transfer *tf = NULL;
  REQUIRE_OK(sv_transfer_create(xs, crgb, nc, ox, oa, 2, 0.3, v->range[0], v->range[1], &tf));
  sv_camera c;
  sv_camera_fit(b, 30, 20, 30, 33, 29, &c);
  float *ref = malloc(sizeof(float) * 4 * 33 * 29), *img = NULL;
  REQUIRE_OK(sv_render_reference(m, sv_mesh_find_array(m, "linear", SV_POINT_DATA), -1, tf, &c, 1.0 / 400, ref));
  sv_render_options o;
  sv_render_options_init(&o);
  o.step = 1.0 / 400;
  o.termination = 0;
  img = render(v, tf, &c, &o);
  const double d = max_diff(ref, img, 4 * 33 * 29);
  double peak = 0;
  for (int i = 0; i < 4 * 33 * 29; ++i)
    peak = fmax(peak, ref[i]);
  CHECK(d < 5e-3 && peak > 0.3, "reference and resampled renderer differ by %g (peak %g)", d, peak);
  free(ref);
  free(img);
  sv_transfer_destroy(&tf);
  sv_volume_destroy(&v);
  sv_resample_map_destroy(&map);
  sv_layout_destroy(&l);
  sv_mesh_destroy(&m);
}

static void bad_input(void)
{
  sv_layout *lt;
  sv_volume *vt = volume_of(1, 9, constant, &lt);
  sv_transfer *tt = flat_tf(1, 1, 1, 0.5f, 1);
  sv_render_options ot;
  sv_render_options_init(&ot);
  ot.step = 1e-12;
  const sv_camera ct = ortho_down(4, 4);
  float px[64];
  CHECK(sv_render(vt, tt, &ct, &ot, px, NULL) == SV_ERR_ARG && strstr(sv_last_error(), "ray step"),
        "an absurd ray step accepted: %s", sv_last_error());
  sv_transfer_destroy(&tt);
  sv_volume_destroy(&vt);
  sv_layout_destroy(&lt);
  sv_camera c = ortho_down(10, 10);
  c.at[0] = c.eye[0], c.at[1] = c.eye[1], c.at[2] = c.eye[2];
  CHECK(sv_camera_check(&c) == SV_ERR_ARG, "eye at the look-at point accepted");
  c = oblique(10, 10);
  c.up[0] = c.at[0] - c.eye[0], c.up[1] = c.at[1] - c.eye[1], c.up[2] = c.at[2] - c.eye[2];
  CHECK(sv_camera_check(&c) == SV_ERR_ARG, "up along the view accepted");
  c = oblique(0, 10);
  CHECK(sv_camera_check(&c) == SV_ERR_ARG, "empty image accepted");
  const double x[2] = {1, 0};
  const float rgb[6] = {0, 0, 0, 1, 1, 1}, a[2] = {0, 1}, bad[2] = {0, 1.5f};
  sv_transfer *t = NULL;
  CHECK(sv_transfer_create(x, rgb, 2, x, a, 2, 1, 0, 1, &t) == SV_ERR_ARG, "unsorted points accepted");
  const double y[2] = {0, 1};
  CHECK(sv_transfer_create(y, rgb, 2, y, bad, 2, 1, 0, 1, &t) == SV_ERR_ARG, "opacity 1.5 accepted");
  CHECK(sv_transfer_create(y, rgb, 2, y, a, 2, 0, 0, 1, &t) == SV_ERR_ARG, "unit 0 accepted");
  /* messages that name the real problem */
  CHECK(sv_transfer_create(y, rgb, 2, y, a, 2, 1e-300, 0, 1, &t) == SV_ERR_ARG && strstr(sv_last_error(), "unit") &&
            strstr(sv_last_error(), "too small"),
        "unit 1e-300: %s", sv_last_error());
  const double huge[2] = {-1e308, 1e308};
  CHECK(sv_transfer_create(huge, rgb, 2, y, a, 2, 1, -1e308, 1e308, &t) == SV_ERR_RANGE &&
            strstr(sv_last_error(), "value range") && strstr(sv_last_error(), "32-bit"),
        "range of 1e308: %s", sv_last_error());
  CHECK(sv_transfer_create(y, rgb, 2, y, a, 2, 1, 0, 1e-36, &t) == SV_ERR_RANGE && strstr(sv_last_error(), "narrower"),
        "range 1e-36 wide: %s", sv_last_error());
  REQUIRE_OK(sv_transfer_create(y, rgb, 2, y, a, 2, 1, 1e-37, 1e-37, &t)); /* a constant field of any magnitude */
  sv_transfer_destroy(&t);
  {
    sv_layout *lf;
    sv_volume *vf = volume_of(1, 9, constant, &lf);
    sv_transfer *tf1 = flat_tf(1, 1, 1, 0.5f, 1);
    sv_render_options of;
    sv_render_options_init(&of);
    float pf[16];
    sv_camera far = {{1e200, 0.5, 0.5}, {0.5, 0.5, 0.5}, {0, 0, 1}, 30, 0, 2, 2};
    CHECK(sv_camera_check(&far) == SV_OK, "a far eye refused by the camera: %s", sv_last_error());
    CHECK(sv_render(vf, tf1, &far, &of, pf, NULL) == SV_ERR_ARG && strstr(sv_last_error(), "diagonal"),
          "an eye 1e200 away: %s", sv_last_error());
    sv_camera over = {{1e308, -1e308, 0.5}, {-1e308, 0.5, 0.5}, {0, 0, 1}, 30, 0, 2, 2};
    CHECK(sv_camera_check(&over) == SV_ERR_ARG && strstr(sv_last_error(), "overflows"), "eye to look-at overflow: %s",
          sv_last_error());
    sv_camera near = {{1e15 + 3, 1e15, 1e15}, {1e15, 1e15, 1e15}, {0, 0, 1}, 30, 0, 2, 2};
    CHECK(sv_camera_check(&near) == SV_OK, "an eye 3 units from the look-at point far from 0: %s", sv_last_error());
    sv_transfer_destroy(&tf1);
    sv_volume_destroy(&vf);
    sv_layout_destroy(&lf);
  }
  double *ox;
  float *oa;
  int n;
  REQUIRE_OK(sv_parse_opacity("0:0,0.5:0.2,1:1", &ox, &oa, &n));
  CHECK(n == 3 && ox[1] == 0.5 && oa[1] == 0.2f, "parsed %d points", n);
  free(ox);
  free(oa);
  CHECK(sv_parse_opacity("0:0,0.5", &ox, &oa, &n) == SV_ERR_ARG, "bad opacity string accepted");
  const double *cx;
  const float *cr;
  CHECK(sv_colormap("nosuchmap", &cx, &cr, &n) == SV_ERR_NOT_FOUND && strstr(sv_last_error(), "viridis"),
        "unknown colormap: %s", sv_last_error());
  /* a ParaView preset file */
  FILE *f = fopen("preset.json", "w");
  fputs("[{\"Name\": \"test\", \"RGBPoints\": [0, 0, 0, 1, 10, 1, 0, 0], \"Points\": [0, 0, 0.5, 0, 10, 0.8, 0.5, 0]}]", f);
  fclose(f);
  double *pcx, *pox;
  float *prgb, *pa;
  int pnc, pno;
  REQUIRE_OK(sv_transfer_read_paraview("preset.json", &pcx, &prgb, &pnc, &pox, &pa, &pno));
  CHECK(pnc == 2 && pno == 2 && pcx[1] == 10 && prgb[3] == 1 && pa[1] == 0.8f, "preset: %d colours, %d opacities", pnc,
        pno);
  free(pcx);
  free(prgb);
  free(pox);
  free(pa);
  f = fopen("preset.json", "w");
  fputs("{\"RGBPoints\": [0, 0, 0]}", f);
  fclose(f);
  CHECK(sv_transfer_read_paraview("preset.json", &pcx, &prgb, &pnc, &pox, &pa, &pno) == SV_ERR_FORMAT &&
            strstr(sv_last_error(), "preset.json"),
        "bad preset: %s", sv_last_error());
  remove("preset.json");
}

int main(void)
{
  constant_box();
  linear_field();
  shading();
  invariance();
  refinement();
  magnitudes();
  compositing();
  cropping();
  user_boxes();
  reference();
  bad_input();
  TEST_END();
}
