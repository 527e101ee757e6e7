/* Surfaces drawn in the volume: a plane under a constant field gives the closed form (the volume
 * in front composited over the lit plane, or a translucent plane between two slabs), on a
 * supervoxel face or inside one, whole frames and sub-images alike; surface-only pictures cover
 * exactly the pixels the surface projects to; the same image on any rank count (sub-images
 * composited over ranks carry the surfaces in the supervoxels they lie in) within 1/255; bad
 * surfaces refused. Run under mpiexec at 1, 2 and 3 ranks. */
#include "supervox/par.h"
#include "supervox/render.h"
#include "supervox/scene.h"

#include "test_lattice.h"
#include "test_mpi_util.h"

#include <string.h>

static double constant(const double x[3]) { (void)x; return 0.5; }
static double bump(const double x[3])
{
  return exp(-8 * ((x[0] - .5) * (x[0] - .5) + (x[1] - .4) * (x[1] - .4) + (x[2] - .6) * (x[2] - .6)));
}

/* A quadrilateral [x0, x1] x [y0, y1] at height z + slope x, as two triangles. */
typedef struct quad {
  double xyz[12], value[4];
  int64_t tris[6];
  sv_surface s;
} quad;
static void quad_init(quad *q, double x0, double x1, double y0, double y1, double z, double slope)
{
  const double c[4][2] = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
  for (int i = 0; i < 4; ++i) {
    q->xyz[3 * i] = c[i][0];
    q->xyz[3 * i + 1] = c[i][1];
    q->xyz[3 * i + 2] = z + slope * c[i][0];
    q->value[i] = c[i][0];
  }
  const int64_t t[6] = {0, 1, 2, 0, 2, 3};
  memcpy(q->tris, t, sizeof t);
  memset(&q->s, 0, sizeof q->s);
  q->s.nverts = 4;
  q->s.xyz = q->xyz;
  q->s.value = q->value;
  q->s.ntris = 2;
  q->s.tris = q->tris;
}

static sv_scene *scene_of(quad *const *qs, const sv_scene_style *styles, int n)
{
  sv_scene *sc = NULL;
  REQUIRE_OK(sv_scene_create(&sc));
  for (int i = 0; i < n; ++i)
    REQUIRE_OK(sv_scene_add(sc, &qs[i]->s, &styles[i]));
  REQUIRE_OK(sv_scene_commit(sc));
  return sc;
}

static sv_transfer *flat_tf(float r, float g, float b, float a, double unit)
{
  const double x[2] = {0, 1};
  const float rgb[6] = {r, g, b, r, g, b}, op[2] = {a, a};
  sv_transfer *t = NULL;
  REQUIRE_OK(sv_transfer_create(x, rgb, 2, x, op, 2, unit, 0, 1, &t));
  return t;
}

/* The frame at this rank count (ranks own supervoxels round robin; 1 rank: the whole-frame walk,
 * or sub-images), the image on rank 0. */
static float *frame(const sv_layout *l, field_fn f, const sv_transfer *tf, const sv_camera *c,
                    const sv_render_options *o, int distributed)
{
  int *mine = malloc(sizeof(int) * (size_t)l->n), n = 0;
  for (int i = 0; i < l->n; ++i)
    if (!distributed || i % size == rank)
      mine[n++] = i;
  sv_volume *v = fill_some(l, f, mine, n);
  float *img = calloc(4 * (size_t)c->width * c->height, sizeof(float));
  if (distributed)
    REQUIRE_OK(sv_par_render(MPI_COMM_WORLD, v, tf, c, o, SV_PAR_DIRECT_SEND, 0, img, NULL, NULL));
  else
    REQUIRE_OK(sv_render(v, tf, c, o, img, NULL));
  sv_volume_destroy(&v);
  free(mine);
  return img;
}

static float max_difference(const float *a, const float *b, int64_t n)
{
  float m = 0;
  for (int64_t i = 0; i < n; ++i)
    m = fmaxf(m, fabsf(a[i] - b[i]));
  return m;
}

/* Looking straight down through a constant field (colour c, extinction sigma) from z = 1 onto a
 * plane at height z0: the volume above it over the plane's lit colour, exactly, when z0 lies on
 * a step's boundary (the volume is marched to the last sample in front of the surface). With a
 * translucent plane, the slab below it is seen through it. */
static void closed_form(void)
{
  sv_layout *l = unit_layout(3, 25); /* spacing 1/24: steps of 1/24 from z = 1 down */
  const double unit = 0.5, sigma = -log(1 - 0.3) / unit;
  sv_transfer *tf = flat_tf(1.0f, 0.5f, 0.25f, 0.3f, unit);
  const sv_camera c = {{0.5, 0.5, 3}, {0.5, 0.5, 0}, {0, 1, 0}, 0, 1.5, 40, 40};
  const double heights[4] = {1 - 13.0 / 24, 1.0 / 3, 1, 0}; /* inside a box, on a box face, the top, the bottom */
  const float plane_rgb[3] = {0.2f, 0.2f, 1.0f}; /* (0, 0, 1) lit head on: 0.25 + 0.75, plus 0.2 specular */
  for (int hgt = 0; hgt < 4; ++hgt)
    for (int translucent = 0; translucent < 2; ++translucent)
      for (int path = 0; path < 3; ++path) { /* grid walk, sub-images, over ranks */
        const double z0 = heights[hgt], a = translucent ? 0.5 : 1;
        quad q;
        quad_init(&q, 0, 1, 0, 1, z0, 0);
        quad *qs[1] = {&q};
        const sv_scene_style st = {.rgb = {0, 0, 1}, .opacity = (float)a};
        sv_scene *sc = scene_of(qs, &st, 1);
        sv_render_options o;
        sv_render_options_init(&o);
        o.termination = 0;
        o.subimages = path == 1;
        o.scene = sc;
        float *img = frame(l, constant, tf, &c, &o, path == 2);
        double worst = 0;
        int seen = 0;
        const double A1 = 1 - exp(-sigma * (1 - z0)), A2 = 1 - exp(-sigma * z0);
        for (int y = 0; rank == 0 && y < c.height; ++y)
          for (int x = 0; x < c.width; ++x) {
            sv_view vw;
            sv_view_init(&c, &vw);
            double po[3], d[3];
            sv_view_ray(&vw, x + 0.5, y + 0.5, po, d);
            if (po[0] <= 0.01 || po[0] >= 0.99 || po[1] <= 0.01 || po[1] >= 0.99)
              continue;
            ++seen;
            const double vol[3] = {1, 0.5, 0.25};
            for (int k = 0; k < 4; ++k) {
              const double front = k < 3 ? vol[k] * A1 : A1;
              const double surf = k < 3 ? a * plane_rgb[k] : a;
              const double back = k < 3 ? vol[k] * A2 : A2;
              const double want = front + (1 - A1) * (surf + (1 - a) * back);
              worst = fmax(worst, fabs(img[4 * (y * c.width + x) + k] - want));
            }
          }
        if (rank == 0)
          CHECK(worst < 2e-5 && seen == 26 * 26, "plane at z %.4f, opacity %g, %s: off the closed form by %g (%d pixels)", z0,
                a, path == 0 ? "whole frame" : path == 1 ? "sub-images" : "over ranks", worst, seen);
        free(img);
        sv_scene_destroy(&sc);
      }
  sv_transfer_destroy(&tf);
  sv_layout_destroy(&l);
}

/* Nothing of the volume (transparent), an opaque square: exactly the pixels whose centres it
 * covers are opaque, the others empty, on every path. */
static void surface_only(void)
{
  sv_layout *l = unit_layout(3, 9);
  sv_transfer *tf = flat_tf(1, 1, 1, 0, 0.5);
  const sv_camera c = {{0.5, 0.5, 3}, {0.5, 0.5, 0}, {0, 1, 0}, 0, 1.25, 50, 50};
  quad q;
  quad_init(&q, 0.2, 0.8, 0.3, 0.7, 0.55, 0);
  quad *qs[1] = {&q};
  const sv_scene_style st = {.rgb = {1, 0.5, 0}, .opacity = 1};
  sv_scene *sc = scene_of(qs, &st, 1);
  for (int path = 0; path < 3; ++path) {
    sv_render_options o;
    sv_render_options_init(&o);
    o.subimages = path == 1;
    o.scene = sc;
    float *img = frame(l, constant, tf, &c, &o, path == 2);
    int64_t wrong = 0, covered = 0;
    sv_view vw;
    sv_view_init(&c, &vw);
    for (int y = 0; rank == 0 && y < c.height; ++y)
      for (int x = 0; x < c.width; ++x) {
        double po[3], d[3];
        sv_view_ray(&vw, x + 0.5, y + 0.5, po, d);
        const int in = po[0] > 0.2 && po[0] < 0.8 && po[1] > 0.3 && po[1] < 0.7;
        const float *p = &img[4 * (y * c.width + x)];
        covered += in;
        wrong += in ? fabsf(p[3] - 1) > 1e-6f || fabsf(p[0] - 1) > 1e-6f || fabsf(p[1] - 0.7f) > 1e-6f
                    : p[3] != 0;
      }
    if (rank == 0)
      CHECK(wrong == 0 && covered == 24 * 16, "surface only, path %d: %lld pixels wrong, %lld covered", path,
            (long long)wrong, (long long)covered);
    free(img);
  }
  sv_scene_destroy(&sc);
  sv_transfer_destroy(&tf);
  sv_layout_destroy(&l);
}

/* A field with skipping and early termination at work, a tilted translucent surface crossing
 * supervoxel faces, an opaque one on a face, coloured by value, from an oblique camera: the walk,
 * sub-images and the frame over ranks within 1/255; the surfaces change the picture. */
static void over_ranks(void)
{
  sv_layout *l = unit_layout(4, 9);
  const double ox[3] = {0, 0.3, 1};
  const float oa[3] = {0, 0, 0.6f};
  const double *cx;
  const float *crgb;
  int nc;
  REQUIRE_OK(sv_colormap("viridis", &cx, &crgb, &nc));
  sv_transfer *tf = NULL;
  REQUIRE_OK(sv_transfer_create(cx, crgb, nc, ox, oa, 3, 0.2, 0, 1, &tf));
  const sv_camera c = {{1.9, -1.4, 2.2}, {0.5, 0.5, 0.5}, {0, 0, 1}, 35, 0, 96, 80};
  quad tilted, flat;
  quad_init(&tilted, 0.05, 0.95, 0.1, 0.9, 0.2, 0.5);
  quad_init(&flat, 0.1, 0.9, 0.05, 0.6, 0.25, 0); /* z = 1/4: the face between the first two layers */
  quad *qs[2] = {&tilted, &flat};
  const sv_scene_style st[2] = {{.colors = tf, .opacity = 0.45f}, {.rgb = {0.9f, 0.9f, 0.9f}, .opacity = 1}};
  sv_scene *sc = scene_of(qs, st, 2);
  CHECK(sv_scene_triangles(sc) == 4 && sv_scene_translucent(sc), "%lld triangles", (long long)sv_scene_triangles(sc));
  sv_render_options o;
  sv_render_options_init(&o);
  float *plain = frame(l, bump, tf, &c, &o, 0);
  o.scene = sc;
  float *walk = frame(l, bump, tf, &c, &o, 0);
  o.subimages = 1;
  float *subs = frame(l, bump, tf, &c, &o, 0);
  o.subimages = 0;
  float *ranks = frame(l, bump, tf, &c, &o, 1);
  if (rank == 0) {
    const int64_t n = 4 * (int64_t)c.width * c.height;
    const float d1 = max_difference(walk, subs, n), d2 = max_difference(walk, ranks, n),
                d0 = max_difference(walk, plain, n);
    CHECK(d1 <= 1.0f / 255 && d2 <= 1.0f / 255 && d0 > 0.3f,
          "sub-images %g and %d ranks %g off the walk; surfaces change it by %g", (double)d1, size, (double)d2,
          (double)d0);
  }
  free(plain);
  free(walk);
  free(subs);
  free(ranks);
  sv_scene_destroy(&sc);
  sv_transfer_destroy(&tf);
  sv_layout_destroy(&l);
}

static void bad_surfaces(void)
{
  quad q;
  quad_init(&q, 0, 1, 0, 1, 0.5, 0);
  sv_scene *sc = NULL;
  REQUIRE_OK(sv_scene_create(&sc));
  sv_scene_style st = {.rgb = {1, 1, 1}, .opacity = 0};
  CHECK(sv_scene_add(sc, &q.s, &st) == SV_ERR_ARG, "opacity 0 taken");
  st.opacity = 1.5f;
  CHECK(sv_scene_add(sc, &q.s, &st) == SV_ERR_ARG, "opacity 1.5 taken");
  st.opacity = 1;
  st.rgb[1] = 2;
  CHECK(sv_scene_add(sc, &q.s, &st) == SV_ERR_ARG, "colour 2 taken");
  st.rgb[1] = 1;
  q.xyz[4] = NAN;
  CHECK(sv_scene_add(sc, &q.s, &st) == SV_ERR_ARG, "a NaN vertex taken");
  q.xyz[4] = 0;
  q.tris[5] = 4;
  CHECK(sv_scene_add(sc, &q.s, &st) == SV_ERR_ARG && strstr(sv_last_error(), "vertex 4"), "vertex 4 of 4 taken: %s",
        sv_last_error());
  q.tris[5] = 3;
  REQUIRE_OK(sv_scene_add(sc, &q.s, &st));
  REQUIRE_OK(sv_scene_commit(sc));
  CHECK(sv_scene_add(sc, &q.s, &st) == SV_ERR_ARG, "a surface added after the commit");
  /* a ray along the plane, and one that misses: no hit, no crash */
  sv_scene_hit h[4];
  const double o1[3] = {-1, 0.5, 0.5}, d1[3] = {1, 0, 0}, o2[3] = {2, 2, 2}, d2[3] = {0, 0, 1};
  sv_render_options ro;
  sv_render_options_init(&ro);
  const int n1 = sv_scene_trace(sc, o1, d1, 0, 10, &ro, h, 4), n2 = sv_scene_trace(sc, o2, d2, 0, 10, &ro, h, 4);
  CHECK(n1 <= 1 && n2 == 0, "grazing %d, missing %d hits", n1, n2);
  sv_scene_destroy(&sc);
  /* values that are NaN: the map's NaN colour (a preset's NanColor), else grey; lit head on */
  sv_transfer *tf = flat_tf(0, 0, 1, 1, 1);
  for (int k = 0; k < 4; ++k)
    q.value[k] = NAN;
  for (int given = 0; given < 2; ++given) {
    const sv_scene_style ns = {tf, {0, 0, 0}, 1, given, {1, 0, 0}};
    REQUIRE_OK(sv_scene_create(&sc));
    REQUIRE_OK(sv_scene_add(sc, &q.s, &ns));
    REQUIRE_OK(sv_scene_commit(sc));
    const double o3[3] = {0.5, 0.5, 3}, d3[3] = {0, 0, -1};
    const int n3 = sv_scene_trace(sc, o3, d3, 0, 10, &ro, h, 4);
    const float want[3] = {given ? 1.0f : 0.7f, given ? 0.2f : 0.7f, given ? 0.2f : 0.7f};
    CHECK(n3 == 1 && fabs(h[0].t - 2.5) < 1e-6 && fabsf(h[0].rgba[0] - want[0]) < 1e-6f &&
              fabsf(h[0].rgba[1] - want[1]) < 1e-6f && fabsf(h[0].rgba[3] - 1) < 1e-6f,
          "NaN values %s: %d hits at %g, colour %g %g %g", given ? "with a NaN colour" : "without", n3, n3 ? h[0].t : 0,
          n3 ? (double)h[0].rgba[0] : 0, n3 ? (double)h[0].rgba[1] : 0, n3 ? (double)h[0].rgba[2] : 0);
    sv_scene_destroy(&sc);
  }
  REQUIRE_OK(sv_scene_create(&sc));
  const sv_scene_style bad_nan = {tf, {0, 0, 0}, 1, 1, {2, 0, 0}};
  CHECK(sv_scene_add(sc, &q.s, &bad_nan) == SV_ERR_ARG, "a NaN colour of 2 taken");
  sv_scene_destroy(&sc);
  sv_transfer_destroy(&tf);
}

int main(int argc, char **argv)
{
  mpi_test_start(&argc, &argv);
  closed_form();
  surface_only();
  over_ranks();
  if (rank == 0)
    bad_surfaces();
  return mpi_test_end();
}
