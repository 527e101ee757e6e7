/* The toolchain end to end: a sparse OpenVDB grid and images through vdbwrap's C API. */
#include "supervox/image.h"
#include "sv_vdb.h"

#include "test_util.h"

#include <stdint.h>
#include <string.h>

/* A dense block with a third of its voxels inactive, values v = 0.5 i - 0.25 j + k. */
enum { NX = 37, NY = 20, NZ = 11, NV = NX * NY * NZ };
static float values[NV], vec[3 * NV];
static uint8_t on[NV];
static int64_t nactive;
static double vlo, vhi;
static const int32_t ijk0[3] = {-5, 3, 100}, dims[3] = {NX, NY, NZ};

static void make_block(void)
{
  nactive = 0;
  vlo = INFINITY;
  vhi = -INFINITY;
  for (int k = 0; k < NZ; ++k)
    for (int j = 0; j < NY; ++j)
      for (int i = 0; i < NX; ++i) {
        int n = i + NX * (j + NY * k);
        values[n] = (float)(0.5 * i - 0.25 * j + k);
        on[n] = (i + j + k) % 3 != 0;
        nactive += on[n];
        if (on[n]) {
          vlo = fmin(vlo, values[n]);
          vhi = fmax(vhi, values[n]);
        }
        vec[3 * n] = on[n] ? (float)i : NAN; /* NaN marks the inactive voxels of the vector grid */
        vec[3 * n + 1] = (float)j;
        vec[3 * n + 2] = (float)-k;
      }
}

/* Voxels that differ from the block (value, or activity with NaN for inactive). */
static int64_t differences(const float *got, const float *want, int ncomp, double tol)
{
  int64_t wrong = 0;
  for (int n = 0; n < NV; ++n)
    for (int c = 0; c < ncomp; ++c) {
      const float g = got[ncomp * n + c], w = on[n] ? want[ncomp * n + c] : NAN;
      wrong += isnan(w) ? !isnan(g) : !(fabs(g - w) <= tol * fmax(1.0, fabs(w)));
    }
  return wrong;
}

static sv_vdb_grid *make_grid(const char *name, sv_vdb_type type)
{
  const double voxel[3] = {0.05, 0.1, 0.2}, origin[3] = {4.0e5, 3.9e6, -100.0};
  sv_vdb_grid *g = NULL;
  REQUIRE_OK(sv_vdb_grid_create(name, type, voxel, origin, &g));
  REQUIRE_OK(sv_vdb_grid_set_dense(g, ijk0, dims, type == SV_VDB_FLOAT ? values : vec,
                                   type == SV_VDB_FLOAT ? on : NULL));
  return g;
}

static void grid_roundtrip(void)
{
  make_block();
  sv_vdb_grid *g = make_grid("density", SV_VDB_FLOAT), *gv = make_grid("gradient", SV_VDB_VEC3);
  REQUIRE_OK(sv_vdb_meta_set_string(g, "units", "K"));
  REQUIRE_OK(sv_vdb_meta_set_double(g, "time", 2.5));
  REQUIRE_OK(sv_vdb_meta_set_int(g, "step", 7));
  sv_vdb_info info;
  REQUIRE_OK(sv_vdb_grid_info(g, &info));
  CHECK(info.active == nactive && info.type == SV_VDB_FLOAT && info.axis_aligned, "active %lld of %lld",
        (long long)info.active, (long long)nactive);
  CHECK(info.bbox[0] == ijk0[0] && info.bbox[3] == ijk0[0] + NX - 1 && info.bbox[5] == ijk0[2] + NZ - 1,
        "bbox %d..%d", info.bbox[0], info.bbox[3]);
  CHECK(info.vmin == vlo && info.vmax == vhi && vhi > vlo, "range %g %g, expected %g %g", info.vmin, info.vmax, vlo, vhi);
  CHECK(info.voxel[0] == 0.05 && info.voxel[1] == 0.1 && info.voxel[2] == 0.2 && info.origin[1] == 3.9e6, "transform %.17g %.17g", info.voxel[1],
        info.origin[1]);
  float *back = malloc(sizeof(float) * 3 * NV);
  int64_t act = 0;
  REQUIRE_OK(sv_vdb_grid_get_dense(gv, ijk0, dims, back, &act));
  CHECK(act == nactive && differences(back, vec, 3, 0) == 0, "vec3 dense round trip: %lld active", (long long)act);

  /* files: every compression is exact, half floats are within half precision */
  const char *comp[3] = {"blosc", "zip", "none"};
  for (int c = 0; c < 4; ++c) {
    sv_vdb_write_options o;
    sv_vdb_write_options_init(&o);
    if (c < 3)
      REQUIRE_OK(sv_vdb_parse_compression(comp[c], &o.compression));
    o.half = c == 3;
    sv_vdb_grid *list[2] = {g, gv};
    REQUIRE_OK(sv_vdb_write("roundtrip.vdb", list, 2, &o));
    sv_vdb_grid *r = NULL;
    REQUIRE_OK(sv_vdb_read("roundtrip.vdb", "density", NULL, &r));
    CHECK(!strcmp(sv_vdb_grid_name(r), "density"), "name %s", sv_vdb_grid_name(r));
    REQUIRE_OK(sv_vdb_grid_get_dense(r, ijk0, dims, back, &act));
    CHECK(act == nactive && differences(back, values, 1, o.half ? 1.0 / 2048 : 0) == 0, "%s%s: %lld active, values differ",
          c < 3 ? comp[c] : "half", "", (long long)act);
    char units[8];
    double t = 0;
    int64_t step = 0;
    REQUIRE_OK(sv_vdb_meta_get_string(r, "units", units, sizeof units));
    REQUIRE_OK(sv_vdb_meta_get_double(r, "time", &t));
    REQUIRE_OK(sv_vdb_meta_get_int(r, "step", &step));
    CHECK(!strcmp(units, "K") && t == 2.5 && step == 7, "metadata %s %g %lld", units, t, (long long)step);
    CHECK(sv_vdb_meta_get_double(r, "units", &t) == SV_ERR_FORMAT, "string read as double");
    CHECK(sv_vdb_meta_get_int(r, "nothing", &step) == SV_ERR_NOT_FOUND, "missing metadata found");
    sv_vdb_grid_destroy(&r);
    int32_t p[3] = {ijk0[0] + 1, ijk0[1], ijk0[2]};
    float x;
    int a;
    REQUIRE_OK(sv_vdb_read("roundtrip.vdb", "density", NULL, &r));
    REQUIRE_OK(sv_vdb_grid_get(r, p, &x, &a));
    CHECK(a == 1 && x == 0.5f, "voxel %g %d", x, a);
    sv_vdb_grid_destroy(&r);
  }
  /* the caller's grid is not turned into half floats by a half write */
  sv_vdb_grid *list1[1] = {g};
  REQUIRE_OK(sv_vdb_write("full.vdb", list1, 1, NULL));
  sv_vdb_grid *r = NULL;
  REQUIRE_OK(sv_vdb_read("full.vdb", "density", NULL, &r));
  REQUIRE_OK(sv_vdb_grid_get_dense(r, ijk0, dims, back, &act));
  CHECK(differences(back, values, 1, 0) == 0, "a half write changed the grid");
  sv_vdb_grid_destroy(&r);

  /* a sub-box: only leaves meeting it are read */
  const double box[6] = {4.0e5 + 0.05 * 20, 4.0e5 + 0.05 * 21, 3.9e6, 3.9e6 + 10, -100.0 + 0.2 * 100, -100.0 + 0.2 * 101};
  REQUIRE_OK(sv_vdb_read("roundtrip.vdb", "density", box, &r));
  REQUIRE_OK(sv_vdb_grid_info(r, &info));
  CHECK(info.active > 0 && info.active < nactive && info.bbox[0] >= 16 && info.bbox[3] <= 31, "sub-box: %lld active, x %d..%d",
        (long long)info.active, info.bbox[0], info.bbox[3]);
  sv_vdb_grid_destroy(&r);

  char **names = NULL;
  sv_vdb_type *types = NULL;
  int n = 0;
  REQUIRE_OK(sv_vdb_list("roundtrip.vdb", &names, &types, &n));
  CHECK(n == 2 && !strcmp(names[0], "density") && types[0] == SV_VDB_FLOAT && !strcmp(names[1], "gradient") &&
            types[1] == SV_VDB_VEC3,
        "list: %d grids", n);
  sv_vdb_names_free(names, types, n);

  /* memory streams, and damaged ones */
  void *buf = NULL;
  size_t size = 0;
  sv_vdb_grid *list[2] = {g, gv};
  REQUIRE_OK(sv_vdb_serialize(list, 2, NULL, &buf, &size));
  REQUIRE_OK(sv_vdb_deserialize(buf, size, "gradient", "a buffer", &r));
  REQUIRE_OK(sv_vdb_grid_get_dense(r, ijk0, dims, back, &act));
  CHECK(act == nactive && differences(back, vec, 3, 0) == 0, "stream round trip");
  sv_vdb_grid_destroy(&r);
  CHECK(sv_vdb_deserialize(buf, size, "temperature", "a buffer", &r) == SV_ERR_NOT_FOUND, "missing grid in a buffer");
  CHECK(sv_vdb_deserialize(buf, size / 2, "density", "a buffer", &r) != SV_OK && r == NULL, "truncated buffer accepted");
  CHECK(sv_vdb_deserialize("garbage!garbage!", 16, NULL, "a buffer", &r) != SV_OK && r == NULL, "garbage accepted");
  free(buf);

  sv_vdb_grid *missing = NULL;
  CHECK(sv_vdb_read("roundtrip.vdb", "temperature", NULL, &missing) == SV_ERR_NOT_FOUND &&
            strstr(sv_last_error(), "temperature"),
        "missing grid: %s", sv_last_error());
  CHECK(sv_vdb_read("no_such_file.vdb", "density", NULL, &missing) == SV_ERR_IO &&
            strstr(sv_last_error(), "no_such_file.vdb"),
        "missing file: %s", sv_last_error());
  FILE *f = fopen("garbage.vdb", "wb");
  fputs("this is not a vdb file", f);
  fclose(f);
  CHECK(sv_vdb_read("garbage.vdb", "density", NULL, &missing) != SV_OK && missing == NULL, "garbage accepted");
  sv_vdb_grid *bad = NULL;
  const double neg[3] = {-1.0, 1.0, 1.0}, o0[3] = {0, 0, 0};
  CHECK(sv_vdb_grid_create("x", SV_VDB_FLOAT, neg, o0, &bad) == SV_ERR_ARG, "negative voxel size accepted");
  sv_vdb_compression cz;
  CHECK(sv_vdb_parse_compression("lz4", &cz) == SV_ERR_ARG, "unknown compression accepted");
  sv_vdb_grid_destroy(&g);
  sv_vdb_grid_destroy(&gv);
  remove("roundtrip.vdb");
  remove("full.vdb");
  remove("garbage.vdb");
  free(back);
}

static void image_roundtrip(void)
{
  enum { W = 33, H = 17 };
  float px[W * H * 4];
  for (int j = 0; j < H; ++j)
    for (int i = 0; i < W; ++i) {
      float *p = &px[4 * (i + W * j)];
      p[0] = (float)i / (W - 1);
      p[1] = (float)j / (H - 1);
      p[2] = 0.5f;
      p[3] = 1.0f;
    }
  const char *names[2] = {"roundtrip.png", "roundtrip.exr"};
  for (int f = 0; f < 2; ++f) {
    REQUIRE_OK(sv_image_write(names[f], W, H, 4, px));
    int w, h, c;
    float *back = NULL;
    REQUIRE_OK(sv_image_read(names[f], &w, &h, &c, &back));
    CHECK(w == W && h == H && c == 4, "%s: %dx%dx%d", names[f], w, h, c);
    double worst = 0;
    for (int i = 0; w == W && h == H && c == 4 && i < W * H * 4; ++i)
      worst = fmax(worst, fabs(back[i] - px[i]));
    /* 8 bits: round(255 v) / 255 is within half a step; EXR stores the floats. */
    CHECK(worst <= (f == 0 ? 0.5 / 255 + 1e-6 : 0.0), "%s: off by %g", names[f], worst);
    free(back);
    remove(names[f]);
  }
  CHECK(sv_image_write("x.nosuchformat", W, H, 4, px) != SV_OK, "unknown format accepted");
  CHECK(sv_image_write("x.png", 0, H, 4, px) == SV_ERR_ARG, "empty image accepted");
}

int main(void)
{
  grid_roundtrip();
  image_roundtrip();
  TEST_END();
}
