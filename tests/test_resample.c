/* Layouts and resampling against the generator's formulas and the point locator. */
#include "supervox/gen.h"
#include "supervox/gradient.h"
#include "supervox/layout.h"
#include "supervox/locate.h"
#include "supervox/log.h"
#include "supervox/resample.h"

#include "test_util.h"

#include <omp.h>
#include <string.h>

static sv_mesh *make(sv_gen_shape shape, int64_t cells, double jitter, sv_gen_options *opts)
{
  sv_gen_options o;
  sv_gen_options_init(&o);
  o.shape = shape;
  o.cells = cells;
  o.jitter = jitter;
  sv_mesh *m = NULL;
  REQUIRE_OK(sv_gen_mesh(&o, 0.0, &m));
  if (opts)
    *opts = o;
  return m;
}

static sv_layout *auto_layout(const sv_mesh *m, int cx, int cy, int cz, int rx, int ry, int rz)
{
  double b[6];
  sv_mesh_bounds(m, b);
  sv_layout_options o;
  sv_layout_options_init(&o);
  const int c[3] = {cx, cy, cz}, r[3] = {rx, ry, rz};
  memcpy(o.counts, c, sizeof c);
  memcpy(o.resolution, r, sizeof r);
  sv_layout *l = NULL;
  REQUIRE_OK(sv_layout_create(b, &o, &l));
  return l;
}

/* A mesh of one cell with nodes X, and a linear point field "f" = x + 2y + 3z. */
static sv_mesh *one_cell(int type, const double (*X)[3])
{
  const int n = sv_cell_nodes(type);
  sv_mesh *m = NULL;
  REQUIRE_OK(sv_mesh_create(&m));
  REQUIRE_OK(sv_mesh_alloc_points(m, n));
  REQUIRE_OK(sv_mesh_alloc_cells(m, 1, n));
  sv_array *a = NULL;
  REQUIRE_OK(sv_mesh_add_array(m, "f", SV_POINT_DATA, SV_FLOAT64, 1, &a));
  for (int i = 0; i < n; ++i) {
    for (int d = 0; d < 3; ++d)
      m->points[3 * i + d] = X[i][d];
    ((double *)a->data)[i] = X[i][0] + 2 * X[i][1] + 3 * X[i][2];
    m->cell_conn[i] = i;
  }
  m->cell_types[0] = (uint8_t)type;
  m->cell_offsets[0] = 0;
  m->cell_offsets[1] = n;
  return m;
}

/* How far pc is inside the parametric domain (negative outside). */
static double depth_inside(int type, const double pc[3])
{
  const double r = pc[0], s = pc[1], t = pc[2];
  double d = fmin(fmin(r, s), t);
  switch (type) {
  case SV_TETRA: return fmin(d, 1 - r - s - t);
  case SV_WEDGE: return fmin(fmin(d, 1 - r - s), 1 - t);
  default: return fmin(fmin(d, 1 - r), fmin(1 - s, 1 - t));
  }
}

/* Samples of a one-cell mesh that the map leaves out though the cell holds them (deeper than
 * 1e-3 inside, by the robust locator), and samples it keeps that lie outside. */
static int64_t misplaced_samples(int type, const double (*X)[3], int res)
{
  sv_mesh *m = one_cell(type, X);
  sv_layout *l = auto_layout(m, 1, 1, 1, res, res, res);
  sv_resample_map *map = NULL;
  REQUIRE_OK(sv_resample_map_build(m, l, NULL, 0, &map));
  const sv_supervoxel *s = &l->sv[0];
  const int n = sv_cell_nodes(type);
  double Xr[SV_CELL_MAX_NODES][3];
  for (int v = 0; v < n; ++v)
    for (int d = 0; d < 3; ++d)
      Xr[v][d] = X[v][d] - X[0][d];
  int64_t bad = 0;
  for (int k = 0; k < s->dims[2]; ++k)
    for (int j = 0; j < s->dims[1]; ++j)
      for (int i = 0; i < s->dims[0]; ++i) {
        double p[3], pc[3];
        sv_supervoxel_sample(s, i, j, k, p);
        for (int d = 0; d < 3; ++d)
          p[d] -= X[0][d];
        float mpc[3];
        if (sv_resample_map_cell(map, 0, i + s->dims[0] * (j + (int64_t)s->dims[1] * k), mpc) >= 0) {
          /* kept: its parametric point must be in the cell and map back onto the sample */
          const double q[3] = {mpc[0], mpc[1], mpc[2]};
          double x[3];
          sv_cell_map(type, Xr, q, x);
          bad += sv_cell_pcoords_outside(type, q) > 1e-6 ||
                 fabs(x[0] - p[0]) + fabs(x[1] - p[1]) + fabs(x[2] - p[2]) > 1e-5;
        } else if (sv_cell_locate(type, Xr, p, 1e-9, pc, NULL) == SV_CELL_INSIDE) {
          bad += depth_inside(type, pc) > 1e-3; /* left out, though well inside */
        }
      }
  sv_resample_map_destroy(&map);
  sv_layout_destroy(&l);
  sv_mesh_destroy(&m);
  return bad;
}

static const sv_supervoxel *sv_of(const sv_volume *v, int b) { return &v->layout->sv[v->blocks[b].supervoxel]; }

/* Every active sample against the formula; returns the worst relative error. */
static double worst_error(sv_gen_shape shape, const sv_volume *v, const char *field, int comp, double t)
{
  double worst = 0;
  for (int b = 0; b < v->nblocks; ++b) {
    const sv_supervoxel *s = sv_of(v, b);
    for (int k = 0; k < s->dims[2]; ++k)
      for (int j = 0; j < s->dims[1]; ++j)
        for (int i = 0; i < s->dims[0]; ++i) {
          const float x = v->blocks[b].values[i + s->dims[0] * (j + s->dims[1] * k)];
          if (isnan(x))
            continue;
          double p[3], want[9];
          int nc;
          sv_supervoxel_sample(s, i, j, k, p);
          REQUIRE_OK(sv_gen_field_eval(shape, field, p, t, want, &nc));
          double w = want[0];
          if (comp >= 0)
            w = want[comp];
          else if (nc > 1) {
            w = 0;
            for (int c = 0; c < nc; ++c)
              w += want[c] * want[c];
            w = sqrt(w);
          }
          worst = fmax(worst, fabs(x - w) / fmax(1.0, fabs(w)));
        }
  }
  return worst;
}

static void linear_exact(void)
{
  sv_mesh *m = make(SV_GEN_BOX, 20000, 0.3, NULL);
  sv_layout *l = auto_layout(m, 4, 3, 5, 41, 37, 29);
  sv_resample_map *map = NULL;
  REQUIRE_OK(sv_resample_map_build(m, l, NULL, 0, &map));
  const sv_resample_stats *st = sv_resample_map_stats(map);
  CHECK(st->active == st->samples, "box: %lld of %lld samples active; the box covers its bounds", (long long)st->active,
        (long long)st->samples);
  /* every cell type served some samples */
  int64_t by_type[15] = {0};
  for (int b = 0; b < sv_resample_map_blocks(map); ++b) {
    const sv_supervoxel *s = &l->sv[sv_resample_map_supervoxel(map, b)];
    for (int64_t q = 0; q < (int64_t)s->dims[0] * s->dims[1] * s->dims[2]; ++q) {
      int64_t c = sv_resample_map_cell(map, b, q, NULL);
      if (c >= 0)
        by_type[m->cell_types[c]]++;
    }
  }
  CHECK(by_type[SV_TETRA] && by_type[SV_PYRAMID] && by_type[SV_WEDGE] && by_type[SV_HEXAHEDRON],
        "samples by type: tet %lld pyr %lld wedge %lld hex %lld", (long long)by_type[SV_TETRA],
        (long long)by_type[SV_PYRAMID], (long long)by_type[SV_WEDGE], (long long)by_type[SV_HEXAHEDRON]);
  const char *fields[] = {"linear", "velocity", "velocity", "tensor"};
  const int comps[] = {0, 1, -1, 4};
  for (int f = 0; f < 4; ++f) {
    sv_field fd = {fields[f], SV_POINT_DATA, comps[f]};
    sv_volume *v = NULL;
    REQUIRE_OK(sv_resample(map, m, &fd, &v));
    double e = worst_error(SV_GEN_BOX, v, fields[f], comps[f], 0.0);
    /* linear fields are exact but for float storage; the magnitude of a linear vector is not
     * linear, so it gets the interpolation error */
    CHECK(e < (comps[f] == -1 ? 5e-3 : 1e-6), "%s[%d]: worst relative error %g", fields[f], comps[f], e);
    sv_volume_destroy(&v);
  }
  /* Seams: samples shared by neighbouring supervoxels are the same points with the same values. */
  sv_field fd = {"smooth", -1, -1};
  sv_volume *v = NULL;
  REQUIRE_OK(sv_resample(map, m, &fd, &v));
  int64_t shared = 0, differ = 0;
  for (int b = 0; b < v->nblocks; ++b)
    for (int c = 0; c < v->nblocks; ++c) {
      const sv_supervoxel *A = sv_of(v, b), *B = sv_of(v, c);
      if (A->offset[0] + A->dims[0] - 1 != B->offset[0] || A->offset[1] != B->offset[1] || A->offset[2] != B->offset[2])
        continue; /* B right after A along x */
      for (int k = 0; k < A->dims[2]; ++k)
        for (int j = 0; j < A->dims[1]; ++j) {
          double pa[3], pb[3];
          sv_supervoxel_sample(A, A->dims[0] - 1, j, k, pa);
          sv_supervoxel_sample(B, 0, j, k, pb);
          float xa = v->blocks[b].values[(A->dims[0] - 1) + A->dims[0] * (j + A->dims[1] * k)];
          float xb = v->blocks[c].values[B->dims[0] * (j + (int64_t)B->dims[1] * k)];
          shared++;
          differ += memcmp(pa, pb, sizeof pa) != 0 || memcmp(&xa, &xb, sizeof xa) != 0;
        }
    }
  CHECK(shared > 0 && differ == 0, "seams: %lld of %lld shared samples differ", (long long)differ, (long long)shared);
  sv_volume_destroy(&v);
  sv_resample_map_destroy(&map);
  sv_layout_destroy(&l);
  sv_mesh_destroy(&m);
}

/* The map and the values do not depend on the thread count. */
static void thread_independence(void)
{
  sv_mesh *m = make(SV_GEN_FAULT, 30000, 0.25, NULL);
  sv_layout *l = auto_layout(m, 3, 3, 2, 48, 40, 24);
  sv_resample_map *m1 = NULL, *m2 = NULL;
  int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  REQUIRE_OK(sv_resample_map_build(m, l, NULL, 0, &m1));
  omp_set_num_threads(2);
  REQUIRE_OK(sv_resample_map_build(m, l, NULL, 0, &m2));
  omp_set_num_threads(saved);
  int64_t differ = 0, total = 0;
  for (int b = 0; b < sv_resample_map_blocks(m1); ++b) {
    const sv_supervoxel *s = &l->sv[sv_resample_map_supervoxel(m1, b)];
    for (int64_t q = 0; q < (int64_t)s->dims[0] * s->dims[1] * s->dims[2]; ++q) {
      float p1[3], p2[3];
      int64_t c1 = sv_resample_map_cell(m1, b, q, p1), c2 = sv_resample_map_cell(m2, b, q, p2);
      differ += c1 != c2 || (c1 >= 0 && memcmp(p1, p2, sizeof p1) != 0);
      total++;
    }
  }
  CHECK(differ == 0, "1 and 2 threads: %lld of %lld samples map differently", (long long)differ, (long long)total);
  sv_resample_map_destroy(&m1);
  sv_resample_map_destroy(&m2);
  sv_layout_destroy(&l);
  sv_mesh_destroy(&m);
}

/* A non-convex domain: the shell's hole stays inactive; inside/outside agrees with the locator. */
static void shell_hole(void)
{
  sv_mesh *m = make(SV_GEN_SHELL, 20000, 0.0, NULL);
  sv_layout *l = auto_layout(m, 2, 2, 2, 33, 33, 33);
  sv_resample_map *map = NULL;
  REQUIRE_OK(sv_resample_map_build(m, l, NULL, 0, &map));
  sv_locator *loc = NULL;
  REQUIRE_OK(sv_locator_create(m, &loc));
  int64_t disagree = 0, hole_active = 0, active = 0;
  for (int b = 0; b < sv_resample_map_blocks(map); ++b) {
    const sv_supervoxel *s = &l->sv[sv_resample_map_supervoxel(map, b)];
    for (int k = 0; k < s->dims[2]; ++k)
      for (int j = 0; j < s->dims[1]; ++j)
        for (int i = 0; i < s->dims[0]; ++i) {
          double p[3];
          sv_supervoxel_sample(s, i, j, k, p);
          const int in_map = sv_resample_map_cell(map, b, i + s->dims[0] * (j + (int64_t)s->dims[1] * k), NULL) >= 0;
          const int in_loc = sv_locator_find(loc, p, NULL, NULL) >= 0;
          disagree += in_map != in_loc;
          active += in_map;
          hole_active += in_map && sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]) < 0.95 * 3.48e6;
        }
  }
  CHECK(disagree == 0, "shell: map and locator disagree on %lld samples", (long long)disagree);
  CHECK(hole_active == 0 && active > 0, "shell: %lld active samples in the core", (long long)hole_active);
  sv_field fd = {"linear", -1, -1};
  sv_volume *v = NULL;
  REQUIRE_OK(sv_resample(map, m, &fd, &v));
  CHECK(worst_error(SV_GEN_SHELL, v, "linear", 0, 0.0) < 1e-6, "shell: linear not exact");
  CHECK(v->active == active, "volume active %lld vs map %lld", (long long)v->active, (long long)active);
  sv_volume_destroy(&v);
  sv_locator_destroy(&loc);
  sv_resample_map_destroy(&map);
  sv_layout_destroy(&l);
  sv_mesh_destroy(&m);
}

/* Cell data, time steps through the same map, clip windows, subsets of supervoxels. */
static void fields_steps_clip(void)
{
  sv_gen_options o;
  sv_mesh *m = make(SV_GEN_FAULT, 20000, 0.0, &o);
  double b[6];
  sv_mesh_bounds(m, b);
  sv_layout_options lo;
  sv_layout_options_init(&lo);
  lo.counts[0] = 2;
  lo.counts[1] = 2;
  lo.counts[2] = 1;
  lo.resolution[0] = 40;
  lo.resolution[1] = 30;
  lo.resolution[2] = 16;
  lo.has_clip = 1;
  const double clip[6] = {4.05e5, 4.3e5, 3.905e6, 3.925e6, -12000, -1000};
  memcpy(lo.clip, clip, sizeof clip);
  sv_layout *l = NULL;
  REQUIRE_OK(sv_layout_create(b, &lo, &l));
  for (int d = 0; d < 3; ++d)
    CHECK(l->bounds[2 * d] == clip[2 * d] && l->bounds[2 * d + 1] == clip[2 * d + 1], "clip bounds %c", "xyz"[d]);
  /* a subset: the rank owning supervoxels 1 and 2 */
  const int mine[2] = {1, 2};
  sv_resample_map *map = NULL;
  REQUIRE_OK(sv_resample_map_build(m, l, mine, 2, &map));
  CHECK(sv_resample_map_blocks(map) == 2 && sv_resample_map_supervoxel(map, 1) == 2, "subset blocks");
  sv_field reg = {"region", SV_CELL_DATA, -1};
  sv_volume *v = NULL;
  REQUIRE_OK(sv_resample(map, m, &reg, &v));
  int64_t wrong = 0, checked = 0;
  for (int bb = 0; bb < v->nblocks; ++bb) {
    const sv_supervoxel *s = sv_of(v, bb);
    for (int64_t q = 0; q < (int64_t)s->dims[0] * s->dims[1] * s->dims[2]; ++q) {
      int64_t c = sv_resample_map_cell(map, bb, q, NULL);
      if (c < 0)
        continue;
      checked++;
      wrong += v->blocks[bb].values[q] != (float)((const int32_t *)sv_mesh_find_array(m, "region", SV_CELL_DATA)->data)[c];
    }
  }
  CHECK(checked > 0 && wrong == 0, "cell data: %lld of %lld samples differ from their cell's value", (long long)wrong,
        (long long)checked);
  sv_volume_destroy(&v);
  /* time step 2 through the same map */
  REQUIRE_OK(sv_gen_fields(&o, m, 2.0));
  sv_field lin = {"linear", SV_POINT_DATA, -1};
  REQUIRE_OK(sv_resample(map, m, &lin, &v));
  CHECK(worst_error(SV_GEN_FAULT, v, "linear", 0, 2.0) < 1e-6, "step 2: linear off by %g",
        worst_error(SV_GEN_FAULT, v, "linear", 0, 2.0));
  sv_volume_destroy(&v);
  /* errors */
  sv_field missing = {"nope", -1, -1}, badc = {"velocity", -1, 5};
  CHECK(sv_resample(map, m, &missing, &v) == SV_ERR_NOT_FOUND, "missing field accepted");
  CHECK(sv_resample(map, m, &badc, &v) == SV_ERR_ARG, "component 5 of 3 accepted");
  sv_resample_map_destroy(&map);
  sv_layout_destroy(&l);
  sv_mesh_destroy(&m);
}

/* Degenerate cells and NaN values: no crash, counted, never garbage samples. */
static void bad_cells_and_values(void)
{
  sv_mesh *m = make(SV_GEN_BOX, 4000, 0.0, NULL);
  /* flatten a few hexahedra: move their top nodes onto their bottom nodes (shared points
   * move too, so neighbours deform; what matters is that collapsed cells exist) */
  int64_t collapsed = 0;
  for (int64_t c = 0; c < m->ncells && collapsed < 3; ++c) {
    if (m->cell_types[c] != SV_HEXAHEDRON)
      continue;
    int64_t *ids = &m->cell_conn[m->cell_offsets[c]];
    for (int i = 0; i < 4; ++i)
      ids[4 + i] = ids[i];
    collapsed++;
  }
  sv_array *lin = sv_mesh_find_array(m, "linear", SV_POINT_DATA);
  ((double *)lin->data)[17] = NAN;
  ((double *)lin->data)[18] = INFINITY;
  sv_layout *l = auto_layout(m, 2, 2, 2, 30, 30, 30);
  sv_resample_map *map = NULL;
  REQUIRE_OK(sv_resample_map_build(m, l, NULL, 0, &map));
  CHECK(sv_resample_map_stats(map)->cells_degenerate == collapsed, "%lld degenerate cells counted, %lld made",
        (long long)sv_resample_map_stats(map)->cells_degenerate, (long long)collapsed);
  sv_field fd = {"linear", -1, -1};
  sv_volume *v = NULL;
  REQUIRE_OK(sv_resample(map, m, &fd, &v));
  int64_t garbage = 0;
  for (int b = 0; b < v->nblocks; ++b)
    for (int64_t q = 0; q < (int64_t)sv_of(v, b)->dims[0] * sv_of(v, b)->dims[1] * sv_of(v, b)->dims[2]; ++q) {
      float x = v->blocks[b].values[q];
      garbage += !isnan(x) && (x < -5.5f || x > 7.5f); /* linear spans [-5, 7] on the box */
    }
  CHECK(garbage == 0, "%lld samples outside the field's range", (long long)garbage);
  CHECK(v->nonfinite > 0, "NaN inputs not counted");
  sv_volume_destroy(&v);
  sv_resample_map_destroy(&map);
  sv_layout_destroy(&l);
  sv_mesh_destroy(&m);
}

/* The mesh moved by off along every axis, and its volume of `field` on a 2x2x2, 40^3 layout;
 * the status of resampling it. */
static sv_status moved_volume(double off, const char *field, sv_layout **l, sv_volume **v)
{
  sv_mesh *m = make(SV_GEN_BOX, 20000, 0.0, NULL);
  for (int64_t i = 0; i < 3 * m->npoints; ++i)
    m->points[i] += off;
  *l = auto_layout(m, 2, 2, 2, 40, 40, 40);
  sv_field fd = {field, -1, -1};
  sv_resample_map *map = NULL;
  *v = NULL;
  const sv_status st = sv_resample_first(m, *l, NULL, 0, &fd, &map, v);
  sv_resample_map_destroy(&map);
  sv_mesh_destroy(&m);
  return st;
}

/* Far from the origin (coordinates of 1e7, 1e12) every sample of the mesh at 0 is still found,
 * with its value (as far as the file's own rounding of the points allows); where doubles no
 * longer resolve the cells (1e15), the mesh is refused, naming why. Sample positions once
 * rounded to the coordinates' precision: 5 % of them fell outside the mesh at 1e12. */
static void far_offsets(void)
{
  sv_layout *l0, *l;
  sv_volume *v0, *v;
  REQUIRE_OK(moved_volume(0, "smooth", &l0, &v0));
  const double offs[2] = {1e7, 1e12}, tol[2] = {1e-6, 2e-3};
  for (int c = 0; c < 2; ++c) {
    REQUIRE_OK(moved_volume(offs[c], "smooth", &l, &v));
    int64_t lost = 0;
    double worst = 0;
    for (int b = 0; b < v->nblocks && v->nblocks == v0->nblocks; ++b)
      for (int64_t q = 0; q < (int64_t)sv_of(v, b)->dims[0] * sv_of(v, b)->dims[1] * sv_of(v, b)->dims[2]; ++q) {
        const float x = v->blocks[b].values[q], y = v0->blocks[b].values[q];
        lost += isnan(x) != isnan(y);
        if (!isnan(x) && !isnan(y))
          worst = fmax(worst, fabs((double)x - y));
      }
    CHECK(v->active == v0->active && lost == 0, "offset %g: %lld of %lld samples lost", offs[c],
          (long long)(v0->active - v->active), (long long)v0->active);
    CHECK(worst <= tol[c], "offset %g: values %g off", offs[c], worst);
    sv_volume_destroy(&v);
    sv_layout_destroy(&l);
  }
  CHECK(moved_volume(1e15, "smooth", &l, &v) == SV_ERR_RANGE && strstr(sv_last_error(), "subtract an origin") && !v,
        "coordinates of 1e15: %s", sv_last_error());
  sv_layout_destroy(&l);
  sv_volume_destroy(&v0);
  sv_layout_destroy(&l0);
}

/* Finite values beyond float range are refused by name, never dropped as "NaN or Inf", and
 * values all below it (1e-300, that would resample to zeros) alike. */
static void beyond_float(void)
{
  const double scales[4] = {1e39, 1e308, -1e300, 1e-300};
  for (int c = 0; c < 5; ++c) {
    sv_mesh *m = make(SV_GEN_BOX, 2000, 0.0, NULL);
    const char *name = c < 4 ? "smooth" : "tensor";
    sv_array *a = sv_mesh_find_array(m, name, SV_POINT_DATA);
    for (int64_t i = 0; i < a->ntuples * a->ncomp; ++i)
      ((double *)a->data)[i] = c < 4 ? ((double *)a->data)[i] * scales[c] : 3e38; /* a magnitude of 9e38 */
    sv_layout *l = auto_layout(m, 1, 1, 1, 12, 12, 12);
    sv_field fd = {name, -1, -1};
    sv_resample_map *map = NULL;
    sv_volume *v = NULL;
    CHECK(sv_resample_first(m, l, NULL, 0, &fd, &map, &v) == SV_ERR_RANGE && strstr(sv_last_error(), "32-bit") &&
              strstr(sv_last_error(), name) && !v,
          "case %d: %s", c, sv_last_error());
    sv_resample_map_destroy(&map);
    sv_volume_destroy(&v);
    sv_layout_destroy(&l);
    sv_mesh_destroy(&m);
  }
}

static void layouts(void)
{
  const double b[6] = {0, 1, 0, 2, 0, 3};
  sv_layout_options o;
  sv_layout_options_init(&o);
  sv_layout *l = NULL;
  o.counts[0] = 3;
  o.counts[1] = 1;
  o.counts[2] = 2;
  o.resolution[0] = 10;
  o.resolution[1] = 5;
  o.resolution[2] = 7;
  REQUIRE_OK(sv_layout_create(b, &o, &l));
  CHECK(l->n == 6 && l->uniform, "6 supervoxels");
  /* Every global sample is in some supervoxel; shared ones in two: dims add up with overlaps. */
  int64_t sx = 0;
  for (int i = 0; i < 3; ++i)
    sx += l->sv[i].dims[0];
  CHECK(sx == 10 + 2, "x samples %lld (10 plus 2 shared planes)", (long long)sx);
  CHECK(l->sv[5].hi[2] == 3.0 && l->sv[5].hi[0] == 1.0, "last box ends on the bounds");
  sv_layout_destroy(&l);
  o.voxel_size = 0.1;
  REQUIRE_OK(sv_layout_create(b, &o, &l));
  CHECK(l->global_dims[0] == 11 && l->global_dims[1] == 21 && l->global_dims[2] == 31, "voxel size 0.1: %lld %lld %lld",
        (long long)l->global_dims[0], (long long)l->global_dims[1], (long long)l->global_dims[2]);
  sv_layout_destroy(&l);
  /* automatic counts: blocks of about 32 samples a side, at least one */
  sv_layout_options a;
  sv_layout_options_init(&a);
  a.resolution[0] = 16, a.resolution[1] = 64, a.resolution[2] = 257;
  REQUIRE_OK(sv_layout_create(b, &a, &l));
  CHECK(l->counts[0] == 1 && l->counts[1] == 2 && l->counts[2] == 8, "automatic counts %d %d %d for 16, 64, 257 samples",
        l->counts[0], l->counts[1], l->counts[2]);
  sv_layout_destroy(&l);
  sv_layout_options_init(&a);
  REQUIRE_OK(sv_layout_create(b, &a, &l));
  CHECK(l->n == 64, "the default layout: %d supervoxels, not 4 x 4 x 4", l->n);
  sv_layout_destroy(&l);
  a.counts[1] = -1;
  CHECK(sv_layout_create(b, &a, &l) == SV_ERR_ARG, "-1 supervoxels accepted");
  /* absurd parameters */
  o.voxel_size = 1e-9;
  CHECK(sv_layout_create(b, &o, &l) == SV_ERR_ARG, "a billion samples per axis accepted");
  o.voxel_size = 0;
  o.counts[0] = 20; /* more supervoxels than intervals */
  CHECK(sv_layout_create(b, &o, &l) == SV_ERR_ARG, "20 supervoxels over 9 intervals accepted");
  o.counts[0] = 1;
  o.has_clip = 1;
  const double far[6] = {5, 6, 5, 6, 5, 6};
  memcpy(o.clip, far, sizeof far);
  CHECK(sv_layout_create(b, &o, &l) == SV_ERR_ARG && strstr(sv_last_error(), "does not meet"), "clip outside: %s",
        sv_last_error());
  /* user boxes */
  const double boxes[12] = {0, 1, 0, 1, 0, 1, 1, 2, 0, 1, 0, 1};
  const int32_t dims[6] = {9, 9, 9, 17, 17, 17};
  REQUIRE_OK(sv_layout_create_boxes(2, boxes, dims, NULL, &l));
  CHECK(l->n == 2 && l->sv[1].dims[0] == 17 && !l->uniform, "two boxes");
  sv_layout_destroy(&l);
  const double overlapping[12] = {0, 1, 0, 1, 0, 1, 0.5, 2, 0, 1, 0, 1};
  CHECK(sv_layout_create_boxes(2, overlapping, dims, NULL, &l) == SV_ERR_ARG && strstr(sv_last_error(), "overlap"),
        "overlapping boxes: %s", sv_last_error());
  int t[3];
  double bx[6];
  CHECK(sv_parse_triple("4x3x2", t, "counts") == SV_OK && t[0] == 4 && t[2] == 2, "4x3x2");
  CHECK(sv_parse_triple("4x3", t, "counts") == SV_ERR_ARG, "4x3 accepted");
  CHECK(sv_parse_box("0,1,0,1,0,1", bx, "box") == SV_OK, "box");
  CHECK(sv_parse_box("0,1,0,1,1,0", bx, "box") == SV_ERR_ARG, "inverted box accepted");
}

/* A smooth field: the error falls at second order as the sample spacing halves... of the
 * mesh; at a fixed, fine sampling the mesh's interpolation error dominates. */
static void convergence(void)
{
  double e[2];
  for (int r = 0; r < 2; ++r) {
    sv_mesh *m = make(SV_GEN_BOX, r ? 64000 : 8000, 0.2, NULL);
    sv_layout *l = auto_layout(m, 2, 2, 2, 49, 49, 49);
    sv_resample_map *map = NULL;
    REQUIRE_OK(sv_resample_map_build(m, l, NULL, 0, &map));
    sv_field fd = {"smooth", -1, -1};
    sv_volume *v = NULL;
    REQUIRE_OK(sv_resample(map, m, &fd, &v));
    double sum = 0;
    int64_t n = 0;
    for (int b = 0; b < v->nblocks; ++b) {
      const sv_supervoxel *s = sv_of(v, b);
      for (int k = 0; k < s->dims[2]; ++k)
        for (int j = 0; j < s->dims[1]; ++j)
          for (int i = 0; i < s->dims[0]; ++i) {
            double p[3], want;
            int nc;
            sv_supervoxel_sample(s, i, j, k, p);
            REQUIRE_OK(sv_gen_field_eval(SV_GEN_BOX, "smooth", p, 0, &want, &nc));
            double d = v->blocks[b].values[i + s->dims[0] * (j + s->dims[1] * k)] - want;
            sum += d * d;
            n++;
          }
    }
    e[r] = sqrt(sum / (double)n);
    sv_volume_destroy(&v);
    sv_resample_map_destroy(&map);
    sv_layout_destroy(&l);
    sv_mesh_destroy(&m);
  }
  CHECK(e[0] / e[1] > 3.0 && e[0] / e[1] < 5.0, "smooth RMS error %g -> %g, ratio %g (second order: ~4)", e[0], e[1],
        e[0] / e[1]);
}

static double lcg(uint64_t *state)
{
  *state = *state * 6364136223846793005ull + 1442695040888963407ull;
  return (double)(*state >> 11) / 9007199254740992.0;
}

/* Is the Jacobian positive throughout (on a 7^3 grid of parametric points)? */
static int untangled(int type, const double (*X)[3])
{
  const int n = sv_cell_nodes(type);
  for (int a = 0; a <= 6; ++a)
    for (int b = 0; b <= 6; ++b)
      for (int c = 0; c <= 6; ++c) {
        double pc[3] = {a / 6.0, b / 6.0, c / 6.0}, dd[3 * SV_CELL_MAX_NODES], J[3][3] = {{0}};
        if (type == SV_WEDGE && a + b > 6)
          continue;
        if (type == SV_PYRAMID)
          pc[2] *= 0.9; /* the Jacobian vanishes at the apex */
        sv_cell_shape_derivs(type, pc, dd);
        for (int k = 0; k < 3; ++k)
          for (int i = 0; i < n; ++i)
            for (int q = 0; q < 3; ++q)
              J[q][k] += dd[k * n + i] * X[i][q];
        const double det = J[0][0] * (J[1][1] * J[2][2] - J[1][2] * J[2][1]) -
                           J[0][1] * (J[1][0] * J[2][2] - J[1][2] * J[2][0]) +
                           J[0][2] * (J[1][0] * J[2][1] - J[1][1] * J[2][0]);
        if (!(det > 1e-3))
          return 0;
      }
  return 1;
}

/* Strongly warped single cells: the map keeps exactly the samples the cell holds. The first
 * wedge once lost samples near its slanted face (the filter bounded r and s but not r + s). */
static void warped_cells(void)
{
  const double wedge[6][3] = {{-0.22, 0.06, -0.29}, {0.85, -0.22, 0.18}, {-0.21, 1.44, -0.22},
                              {-0.23, 0.3, 1.83},   {1.01, 0.2, 2.07},   {-0.12, 1.58, 2.01}};
  CHECK(misplaced_samples(SV_WEDGE, wedge, 40) == 0, "the known wedge loses samples");
  const int types[3] = {SV_WEDGE, SV_PYRAMID, SV_HEXAHEDRON};
  uint64_t state = 12345;
  for (int t = 0; t < 3; ++t) {
    const int type = types[t], n = sv_cell_nodes(type);
    int64_t bad = 0;
    int cells = 0;
    for (int tries = 0; cells < 60 && tries < 100000; ++tries) {
      double X[SV_CELL_MAX_NODES][3];
      for (int i = 0; i < n; ++i) {
        double ref[3];
        sv_cell_node_pcoords(type, i, ref);
        for (int d = 0; d < 3; ++d)
          X[i][d] = ref[d] * (1 + 0.5 * d) + 0.3 * (2 * lcg(&state) - 1);
      }
      if (!untangled(type, X))
        continue;
      cells++;
      bad += misplaced_samples(type, X, 20);
    }
    CHECK(cells == 60 && bad == 0, "%s: %lld samples misplaced in %d warped cells", sv_cell_type_name(type), (long long)bad, cells);
  }
}

/* A single user box cut by a clip window on any axes: its samples, values and gradients. */
static void clipped_box(void)
{
  sv_mesh *m = make(SV_GEN_BOX, 4000, 0.0, NULL);
  double b[6];
  sv_mesh_bounds(m, b);
  const int32_t dims[3] = {21, 21, 21};
  for (int mode = 0; mode < 3; ++mode) {
    double clip[6];
    memcpy(clip, b, sizeof clip);
    clip[0] = b[0] + 0.31 * (b[1] - b[0]);
    if (mode >= 1)
      clip[2] = b[2] + 0.31 * (b[3] - b[2]);
    if (mode >= 2)
      clip[5] = b[4] + 0.61 * (b[5] - b[4]);
    sv_layout *l = NULL;
    REQUIRE_OK(sv_layout_create_boxes(1, b, dims, clip, &l));
    const sv_supervoxel *s = &l->sv[0];
    CHECK(s->lo[0] >= clip[0] && s->lo[1] >= clip[2] && s->hi[2] <= clip[5] && s->dims[0] == 14,
          "clip %d: box [%g, %g] x [%g, %g] x [%g, %g], %d samples along x", mode, s->lo[0], s->hi[0], s->lo[1],
          s->hi[1], s->lo[2], s->hi[2], s->dims[0]);
    sv_resample_map *map = NULL;
    REQUIRE_OK(sv_resample_map_build(m, l, NULL, 0, &map));
    sv_field fd = {"linear", -1, -1};
    sv_volume *v = NULL;
    REQUIRE_OK(sv_resample(map, m, &fd, &v));
    CHECK(v->active == sv_layout_samples(l), "clip %d: %lld of %lld samples active", mode, (long long)v->active,
          (long long)sv_layout_samples(l));
    CHECK(worst_error(SV_GEN_BOX, v, "linear", 0, 0.0) < 1e-6, "clip %d: linear field not exact", mode);
    REQUIRE_OK(sv_volume_gradients_central(v));
    /* central differences of a linear field are exact, one-sided ones at the box's faces too */
    double g0[3], worst = 0;
    int64_t nan = 0;
    const float *g = v->blocks[0].gradient;
    for (int d = 0; d < 3; ++d)
      g0[d] = g[d];
    for (int64_t q = 0; q < v->active; ++q) {
      nan += isnan(g[3 * q]);
      for (int d = 0; d < 3; ++d)
        worst = fmax(worst, fabs(g[3 * q + d] - g0[d]));
    }
    CHECK(nan == 0 && worst < 1e-3 * (fabs(g0[0]) + fabs(g0[1]) + fabs(g0[2])),
          "clip %d: %lld NaN gradients, spread %g", mode, (long long)nan, worst);
    sv_volume_destroy(&v);
    sv_resample_map_destroy(&map);
    sv_layout_destroy(&l);
  }
  sv_mesh_destroy(&m);
}

/* The fused first field is the two-step map and gather, bit for bit (a subset of blocks too). */
/* A lattice much coarser than the mesh: only the cells whose boxes hold a sample are binned,
 * and the samples are still exact for a linear field. */
static void coarse_lattice(void)
{
  sv_mesh *m = make(SV_GEN_BOX, 50000, 0.2, NULL);
  sv_layout *l = auto_layout(m, 1, 1, 1, 6, 6, 6);
  sv_field fd = {"linear", -1, -1};
  sv_resample_map *map = NULL;
  sv_volume *v = NULL;
  REQUIRE_OK(sv_resample_first(m, l, NULL, 0, &fd, &map, &v));
  const sv_resample_stats *st = sv_resample_map_stats(map);
  CHECK(st->cells_used > 0 && st->cells_used <= 64 * st->samples && st->cells_used < m->ncells / 4,
        "coarse lattice: %lld of %lld cells binned for %lld samples", (long long)st->cells_used, (long long)m->ncells,
        (long long)st->samples);
  const double worst = worst_error(SV_GEN_BOX, v, "linear", 0, 0.0);
  CHECK(v->active == st->samples && worst < 1e-5, "coarse lattice: %lld of %lld active, error %g", (long long)v->active,
        (long long)st->samples, worst);
  sv_volume_destroy(&v);
  sv_resample_map_destroy(&map);
  sv_layout_destroy(&l);
  sv_mesh_destroy(&m);
}

static void first_field_fused(void)
{
  sv_mesh *m = make(SV_GEN_FAULT, 20000, 0.3, NULL);
  sv_layout *l = auto_layout(m, 3, 3, 2, 40, 40, 30);
  const int which[3] = {7, 2, 11};
  const char *fields[2] = {"smooth", "velocity"};
  for (int q = 0; q < 4; ++q) {
    sv_field fd = {fields[q % 2], -1, -1};
    const int *w = q < 2 ? NULL : which;
    const int n = q < 2 ? 0 : 3;
    sv_resample_map *m1 = NULL, *m2 = NULL;
    sv_volume *v1 = NULL, *v2 = NULL;
    REQUIRE_OK(sv_resample_map_build(m, l, w, n, &m1));
    REQUIRE_OK(sv_resample(m1, m, &fd, &v1));
    REQUIRE_OK(sv_resample_first(m, l, w, n, &fd, &m2, &v2));
    int64_t differ = 0, total = 0;
    CHECK(v1->nblocks == v2->nblocks && sv_resample_map_blocks(m2) == v2->nblocks, "fused: block counts");
    for (int b = 0; b < v1->nblocks && b < v2->nblocks; ++b) {
      const sv_supervoxel *s = sv_of(v1, b);
      const int64_t ns = (int64_t)s->dims[0] * s->dims[1] * s->dims[2];
      CHECK(v1->blocks[b].supervoxel == v2->blocks[b].supervoxel, "fused: block %d order", b);
      differ += memcmp(v1->blocks[b].values, v2->blocks[b].values, sizeof(float) * (size_t)ns) != 0;
      for (int64_t i = 0; i < ns; ++i) {
        float p1[3] = {0, 0, 0}, p2[3] = {0, 0, 0};
        differ += sv_resample_map_cell(m1, b, i, p1) != sv_resample_map_cell(m2, b, i, p2) || memcmp(p1, p2, sizeof p1);
      }
      total += ns;
    }
    CHECK(differ == 0 && v1->active == v2->active && v1->range[0] == v2->range[0] && v1->range[1] == v2->range[1],
          "fused %s (%s): %lld of %lld samples differ", fd.name, w ? "3 blocks" : "all blocks", (long long)differ,
          (long long)total);
    sv_volume_destroy(&v1);
    sv_volume_destroy(&v2);
    sv_resample_map_destroy(&m1);
    sv_resample_map_destroy(&m2);
  }
  sv_field missing = {"no_such_field", -1, -1};
  sv_resample_map *mm = NULL;
  sv_volume *vv = NULL;
  CHECK(sv_resample_first(m, l, NULL, 0, &missing, &mm, &vv) == SV_ERR_NOT_FOUND && !mm && !vv,
        "fused: a missing field accepted");
  sv_layout_destroy(&l);
  sv_mesh_destroy(&m);
}

int main(void)
{
  sv_log_set_level(SV_LOG_ERROR);
  layouts();
  linear_exact();
  thread_independence();
  shell_hole();
  fields_steps_clip();
  bad_cells_and_values();
  far_offsets();
  beyond_float();
  convergence();
  warped_cells();
  clipped_box();
  first_field_fused();
  coarse_lattice();
  TEST_END();
}
