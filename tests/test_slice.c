/* Slices cut straight through the cells, against analytic answers and against themselves: on the
 * generator's hybrid box a plane's section has the area of the plane's polygon in the unit cube
 * (exactly, unjittered: the cells' faces are planar), every triangle faces along the normal, the
 * surface is an oriented manifold whose boundary lies on the box's faces, a cell gives at most a
 * hexagon (4 triangles), on left-handed cells too; a plane through a sheet of points is cut once
 * (area 1); a collapsed wedge's sections are the pyramid's; spheres and cylinders are closed and
 * oriented; the cell bins give the same surface, vertex for vertex, as looking at every cell, on
 * 1, 2 and 3 threads, also for a point half not finite, coordinates beyond float's range and a
 * nearly flat mesh (whose bins stay few); degenerate cells and points not finite never crash;
 * bins of another mesh are refused. */
#include "supervox/gen.h"
#include "supervox/surface.h"

#include "test_surface_util.h"
#include "test_util.h"

#include <omp.h>
#include <string.h>

/* The area of the plane n.(x - o) = 0 within the unit cube: its crossings of the cube's 12 edges,
 * in order around their centre. */
static double cube_section_area(const double o[3], const double n[3])
{
  double p[12][3], c[3] = {0, 0, 0};
  int k = 0;
  for (int axis = 0; axis < 3; ++axis)
    for (int e = 0; e < 4; ++e) {
      double a[3], b[3];
      const int u = (axis + 1) % 3, w = (axis + 2) % 3;
      a[axis] = 0, b[axis] = 1, a[u] = b[u] = e & 1, a[w] = b[w] = e >> 1;
      const double fa = n[0] * (a[0] - o[0]) + n[1] * (a[1] - o[1]) + n[2] * (a[2] - o[2]);
      const double fb = n[0] * (b[0] - o[0]) + n[1] * (b[1] - o[1]) + n[2] * (b[2] - o[2]);
      if ((fa < 0) == (fb < 0))
        continue;
      for (int j = 0; j < 3; ++j)
        p[k][j] = a[j] + fa / (fa - fb) * (b[j] - a[j]), c[j] += p[k][j];
      ++k;
    }
  for (int j = 0; j < 3; ++j)
    c[j] /= k;
  double area = 0, ang[12];
  const double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  double e1[3] = {p[0][0] - c[0], p[0][1] - c[1], p[0][2] - c[2]}, e2[3];
  e2[0] = (n[1] * e1[2] - n[2] * e1[1]) / len, e2[1] = (n[2] * e1[0] - n[0] * e1[2]) / len,
  e2[2] = (n[0] * e1[1] - n[1] * e1[0]) / len;
  for (int i = 0; i < k; ++i) {
    const double d[3] = {p[i][0] - c[0], p[i][1] - c[1], p[i][2] - c[2]};
    ang[i] = atan2(d[0] * e2[0] + d[1] * e2[1] + d[2] * e2[2], d[0] * e1[0] + d[1] * e1[1] + d[2] * e1[2]);
  }
  for (int i = 0; i < k; ++i) { /* fan from the centre, neighbours by angle */
    int next = -1;
    for (int j = 0; j < k; ++j)
      if (j != i && ang[j] > ang[i] && (next < 0 || ang[j] < ang[next]))
        next = j;
    if (next < 0)
      for (int j = 0; j < k; ++j)
        if (next < 0 || ang[j] < ang[next])
          next = j;
    const double u[3] = {p[i][0] - c[0], p[i][1] - c[1], p[i][2] - c[2]};
    const double v[3] = {p[next][0] - c[0], p[next][1] - c[1], p[next][2] - c[2]};
    const double x[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    area += 0.5 * sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
  }
  return area;
}

static int on_box_face(const double *p)
{
  for (int j = 0; j < 3; ++j)
    if (fabs(p[j]) < 1e-12 || fabs(p[j] - 1) < 1e-12)
      return 1;
  return 0;
}

/* No directed edge twice; an edge without its reverse lies on the box's faces. */
static int manifold_bounded_by_box(const sv_surface *s)
{
  dedge *e = directed_edges(s);
  int ok = 1;
  for (int64_t i = 0; i < 3 * s->ntris && ok; ++i) {
    ok &= i == 0 || dedge_cmp(&e[i - 1], &e[i]) != 0;
    const dedge rev = {e[i].b, e[i].a};
    if (!bsearch(&rev, e, 3 * (size_t)s->ntris, sizeof *e, dedge_cmp))
      ok &= on_box_face(&s->xyz[3 * e[i].a]) && on_box_face(&s->xyz[3 * e[i].b]);
  }
  free(e);
  return ok;
}

/* Triangles of positive area whose normal points against u. */
static int64_t facing_away(const sv_surface *s, const double u[3])
{
  int64_t n = 0;
  for (int64_t t = 0; t < s->ntris; ++t) {
    double w[3];
    const double *p;
    tri_vectors(s, t, w, &p);
    n += w[0] * u[0] + w[1] * u[1] + w[2] * u[2] <= 0 && (w[0] != 0 || w[1] != 0 || w[2] != 0);
  }
  return n;
}

static int same_surface(const sv_surface *a, const sv_surface *b)
{
  return a->nverts == b->nverts && a->ntris == b->ntris && a->cells_visited == b->cells_visited &&
         !memcmp(a->tris, b->tris, sizeof *a->tris * 3 * (size_t)a->ntris) &&
         !memcmp(a->xyz, b->xyz, sizeof *a->xyz * 3 * (size_t)a->nverts) &&
         !memcmp(a->normal, b->normal, sizeof *a->normal * 3 * (size_t)a->nverts) &&
         (!a->color || !memcmp(a->color, b->color, sizeof *a->color * (size_t)a->nverts));
}

/* The slice by every cell, and through bins on 1, 2 and 3 threads: all the same. */
static void check_paths(const sv_mesh *m, const sv_cell_bins *bins, const char *text, const sv_array *color,
                        sv_surface *out)
{
  sv_slice_kind kind;
  double p[7];
  REQUIRE_OK(sv_slice_parse(text, &kind, p));
  REQUIRE_OK(sv_slice(m, kind, p, color, out));
  const int threads = omp_get_max_threads();
  for (int t = 1; t <= 3; ++t) {
    omp_set_num_threads(t);
    sv_surface s;
    REQUIRE_OK(sv_slice_indexed(m, bins, kind, p, color, &s));
    CHECK(same_surface(out, &s), "%s: through the bins on %d threads, %lld/%lld triangles (every cell: %lld/%lld)", text,
          t, (long long)s.ntris, (long long)s.nverts, (long long)out->ntris, (long long)out->nverts);
    sv_surface_free(&s);
  }
  omp_set_num_threads(threads);
}

int main(void)
{
  sv_mesh *flat = box(20000, 0), *jit = box(20000, 0.3);
  sv_cell_bins *bflat = NULL, *bjit = NULL;
  REQUIRE_OK(sv_cell_bins_build(flat, &bflat));
  REQUIRE_OK(sv_cell_bins_build(jit, &bjit));
  CHECK(sv_cell_bins_bytes(bjit) > 0, "the bins' size");
  const sv_array *x = sv_mesh_find_array(flat, "x", SV_POINT_DATA);

  /* planes through the unjittered box: the cube's section, facing along the normal */
  static const double planes[][6] = {{0.5, 0.5, 0.5, 1, 0.7, 0.3}, {0.31, 0.2, 0.77, 0, 0, 1}, {0.2, 0.3, 0.4, -1, 2, 0.5}};
  for (size_t i = 0; i < sizeof planes / sizeof planes[0]; ++i) {
    const double *q = planes[i];
    char text[160];
    snprintf(text, sizeof text, "plane:%.17g,%.17g,%.17g,%.17g,%.17g,%.17g", q[0], q[1], q[2], q[3], q[4], q[5]);
    sv_surface s;
    check_paths(flat, bflat, text, x, &s);
    const double want = cube_section_area(q, q + 3), len = sqrt(q[3] * q[3] + q[4] * q[4] + q[5] * q[5]);
    const double u[3] = {q[3] / len, q[4] / len, q[5] / len};
    double cw = 0;
    for (int64_t v = 0; v < s.nverts; ++v)
      cw = fmax(cw, fabs(s.color[v] - s.xyz[3 * v]));
    CHECK(fabs(area_of(&s) - want) < 1e-12 && facing_away(&s, u) == 0 && manifold_bounded_by_box(&s) &&
              s.ntris <= 4 * s.cells_visited && duplicate_positions(&s) == 0 && cw < 1e-12,
          "%s: area %.15g (%.15g), %lld facing away, manifold %d, %lld triangles of %lld cells, %lld duplicates, colour off "
          "%g",
          text, area_of(&s), want, (long long)facing_away(&s, u), manifold_bounded_by_box(&s), (long long)s.ntris,
          (long long)s.cells_visited, (long long)duplicate_positions(&s), cw);
    sv_surface_free(&s);
    /* jittered cells are not flat-faced, some not convex (a fanned cut may fold there): the same
     * surface both ways, a manifold, all but a few in a thousand triangles facing along */
    check_paths(jit, bjit, text, NULL, &s);
    CHECK(fabs(area_of(&s) / want - 1) < 0.01 && facing_away(&s, u) <= s.ntris / 200 && manifold_bounded_by_box(&s),
          "%s, jittered: area %.6f (%.6f), %lld of %lld facing away, manifold %d", text, area_of(&s), want,
          (long long)facing_away(&s, u), (long long)s.ntris, manifold_bounded_by_box(&s));
    sv_surface_free(&s);
  }

  /* global ids the other way round (a piece of a larger mesh): vertices interpolated from the
   * other end of their edges, the colour still carried exactly, the area the same */
  {
    sv_mesh *g = box(20000, 0);
    g->global_point_ids = malloc(sizeof *g->global_point_ids * (size_t)g->npoints);
    for (int64_t q = 0; q < g->npoints; ++q)
      g->global_point_ids[q] = g->npoints - 1 - q;
    sv_slice_kind kind;
    double p[7];
    REQUIRE_OK(sv_slice_parse("plane:0.5,0.5,0.5,1,0.7,0.3", &kind, p));
    sv_surface s, t;
    REQUIRE_OK(sv_slice(g, kind, p, sv_mesh_find_array(g, "x", SV_POINT_DATA), &s));
    REQUIRE_OK(sv_slice(flat, kind, p, x, &t));
    double cw = 0, dx = 0;
    for (int64_t v = 0; v < s.nverts; ++v)
      cw = fmax(cw, fabs(s.color[v] - s.xyz[3 * v]));
    for (int64_t v = 0; v < 3 * s.nverts && s.nverts == t.nverts; ++v)
      dx = fmax(dx, fabs(s.xyz[v] - t.xyz[v]));
    CHECK(s.ntris == t.ntris && s.nverts == t.nverts && cw < 1e-12 && dx < 1e-15 && fabs(area_of(&s) - area_of(&t)) < 1e-12,
          "reversed global ids: %lld/%lld triangles, colour off %g, vertices moved %g", (long long)s.ntris,
          (long long)t.ntris, cw, dx);
    sv_surface_free(&s);
    sv_surface_free(&t);
    sv_mesh_destroy(&g);
  }

  /* the box mirrored (x to 1 - x: every cell left-handed, as some writers order them): still
   * facing along the normal */
  {
    sv_mesh *mir = box(20000, 0);
    for (int64_t q = 0; q < mir->npoints; ++q)
      mir->points[3 * q] = 1 - mir->points[3 * q];
    sv_slice_kind kind;
    double p[7];
    REQUIRE_OK(sv_slice_parse("plane:0.5,0.5,0.5,1,0.7,0.3", &kind, p));
    sv_surface s;
    REQUIRE_OK(sv_slice(mir, kind, p, NULL, &s));
    const double len = sqrt(1 + 0.49 + 0.09), u[3] = {1 / len, 0.7 / len, 0.3 / len};
    CHECK(s.ntris > 0 && facing_away(&s, u) == 0 && manifold_bounded_by_box(&s),
          "left-handed cells: %lld of %lld triangles facing away, manifold %d", (long long)facing_away(&s, u),
          (long long)s.ntris, manifold_bounded_by_box(&s));
    sv_surface_free(&s);
    sv_mesh_destroy(&mir);
  }

  /* a plane through a sheet of points: each face on it cut once, the cube's section exactly */
  int64_t mid = 0;
  for (int64_t p = 0; p < flat->npoints; ++p)
    if (fabs(flat->points[3 * p] - 0.5) < fabs(flat->points[3 * mid] - 0.5))
      mid = p;
  char sheet[96];
  snprintf(sheet, sizeof sheet, "plane:%.17g,0,0,1,0,0", flat->points[3 * mid]);
  sv_surface s;
  check_paths(flat, bflat, sheet, NULL, &s);
  CHECK(fabs(area_of(&s) - 1) < 1e-12 && duplicate_positions(&s) == 0 && manifold_bounded_by_box(&s),
        "%s (a sheet of points): area %.15g (1), %lld duplicates, manifold %d", sheet, area_of(&s),
        (long long)duplicate_positions(&s), manifold_bounded_by_box(&s));
  sv_surface_free(&s);

  /* spheres and cylinders: closed (inside the box) and oriented, their areas */
  check_paths(jit, bjit, "sphere:0.5,0.5,0.5,0.3", NULL, &s);
  CHECK(closed_oriented(&s) && fabs(area_of(&s) / (4 * M_PI * 0.09) - 1) < 0.01 && volume_of(&s) > 0,
        "the sphere: closed %d, area %.5f (%.5f), volume %.5f", closed_oriented(&s), area_of(&s), 4 * M_PI * 0.09,
        volume_of(&s));
  sv_surface_free(&s);
  check_paths(jit, bjit, "cylinder:0.5,0.5,0,0,0,1,0.3", NULL, &s);
  CHECK(fabs(area_of(&s) / (2 * M_PI * 0.3) - 1) < 0.01 && manifold_bounded_by_box(&s),
        "the cylinder: area %.5f (%.5f), manifold %d", area_of(&s), 2 * M_PI * 0.3, manifold_bounded_by_box(&s));
  sv_surface_free(&s);
  check_paths(jit, bjit, "sphere:5,5,5,0.1", NULL, &s); /* outside the mesh: nothing, no cell looked at by bins */
  CHECK(s.ntris == 0 && s.nverts == 0, "a sphere outside the mesh: %lld triangles", (long long)s.ntris);
  sv_surface_free(&s);

  /* through the cache: the bins from the second slice on, the same surfaces */
  sv_surface_cache *cache = NULL;
  REQUIRE_OK(sv_surface_cache_create(&cache));
  sv_surface_spec spec;
  sv_surface_spec_init(&spec);
  REQUIRE_OK(sv_surface_spec_slice(&spec, "plane:0.5,0.5,0.5,1,0.7,0.3"));
  sv_surface plain;
  REQUIRE_OK(sv_surface_extract(jit, &spec, &plain));
  for (int k = 0; k < 3; ++k) {
    REQUIRE_OK(sv_surface_extract_cached(jit, &spec, cache, &s));
    CHECK(same_surface(&plain, &s), "slice %d through the cache", k);
    sv_surface_free(&s);
  }
  sv_surface_free(&plain);
  sv_surface_cache_destroy(&cache);

  sv_slice_kind kind;
  double p[7];
  /* a wedge with a node twice (a pyramid written as a wedge: its edge 2-5 collapsed), cut at
   * z = 0.5 and through its collapsed edge's end: the pyramid's sections, no sliver, nothing twice */
  {
    sv_mesh *mw = collapsed_wedge();
    static const struct {
      const char *slice;
      double area;
    } cuts[] = {{"plane:0,0,0.5,0,0,1", 0.375}, {"plane:0,0.5,0,0,1,0", 0.25}, {"plane:0.5,0,0,1,0,0", 0.375}};
    for (size_t k = 0; k < sizeof cuts / sizeof cuts[0]; ++k) {
      sv_surface ws;
      REQUIRE_OK(sv_slice_parse(cuts[k].slice, &kind, p));
      REQUIRE_OK(sv_slice(mw, kind, p, NULL, &ws));
      int64_t slivers = 0;
      for (int64_t t = 0; t < ws.ntris; ++t) {
        const int64_t *v = &ws.tris[3 * t];
        slivers += v[0] == v[1] || v[1] == v[2] || v[0] == v[2];
      }
      CHECK(fabs(area_of(&ws) - cuts[k].area) < 1e-12 && slivers == 0 && duplicate_positions(&ws) == 0,
            "a collapsed wedge, %s: area %.15g (%g), %lld slivers, %lld duplicates", cuts[k].slice, area_of(&ws),
            cuts[k].area, (long long)slivers, (long long)duplicate_positions(&ws));
      sv_surface_free(&ws);
    }
    sv_mesh_destroy(&mw);
  }

  /* bins of another mesh: refused */
  REQUIRE_OK(sv_slice_parse("plane:0.5,0.5,0.5,1,0,0", &kind, p));
  sv_mesh *small = box(500, 0);
  CHECK(sv_slice_indexed(small, bjit, kind, p, NULL, &s) == SV_ERR_ARG && strstr(sv_last_error(), "another mesh"),
        "bins of another mesh: %s", sv_last_error());

  /* degenerate cells (the box flattened to z = 0) and a point not finite: no crash, nothing wrong */
  for (int64_t q = 0; q < small->npoints; ++q)
    small->points[3 * q + 2] = 0;
  small->points[3 * (small->npoints / 2)] = NAN;
  sv_cell_bins *bsmall = NULL;
  REQUIRE_OK(sv_cell_bins_build(small, &bsmall));
  check_paths(small, bsmall, "plane:0.5,0.5,0.5,1,0.2,0", NULL, &s);
  int finite = 1;
  for (int64_t v = 0; v < 3 * s.nverts; ++v)
    finite &= isfinite(s.xyz[v]);
  CHECK(area_of(&s) < 1e-12 && finite, "a flat mesh's slice: area %g, finite %d", area_of(&s), finite);
  sv_surface_free(&s);
  sv_cell_bins_destroy(&bsmall);
  sv_cell_bins_destroy(&bsmall); /* twice: a no-op */

  /* meshes the bins must not get wrong: a point with one coordinate not finite and another far
   * (the same scale both ways), coordinates beyond float's range, a nearly flat mesh (few bins) */
  {
    sv_mesh *odd = box(3000, 0.2), *far = box(3000, 0.2), *thin = box(3000, 0.2);
    odd->points[0] = NAN, odd->points[1] = 1e6;
    for (int64_t q = 0; q < 3 * far->npoints; ++q)
      far->points[q] *= 1e39;
    for (int64_t q = 0; q < thin->npoints; ++q)
      thin->points[3 * q + 2] *= 1e-9;
    sv_cell_bins *bo = NULL, *bf = NULL, *bt = NULL;
    REQUIRE_OK(sv_cell_bins_build(odd, &bo));
    REQUIRE_OK(sv_cell_bins_build(far, &bf));
    REQUIRE_OK(sv_cell_bins_build(thin, &bt));
    /* a plane a hair from a sheet of points: where the snap's scale decides */
    char near[96];
    snprintf(near, sizeof near, "plane:%.17g,0,0,1,0,0", odd->points[3 * 7] + 1e-9);
    check_paths(odd, bo, near, NULL, &s);
    sv_surface_free(&s);
    check_paths(far, bf, "plane:5e38,5e38,5e38,1,0.7,0.3", NULL, &s);
    CHECK(s.ntris > 0, "coordinates of 1e39: %lld triangles", (long long)s.ntris);
    sv_surface_free(&s);
    check_paths(far, bf, "sphere:5e38,5e38,5e38,3e38", NULL, &s);
    CHECK(s.ntris > 0, "a sphere at 1e39: %lld triangles", (long long)s.ntris);
    sv_surface_free(&s);
    check_paths(thin, bt, "plane:0.5,0.5,0.5,1,0.7,0.3", NULL, &s);
    CHECK(s.ntris > 0 && sv_cell_bins_bytes(bt) < 100 * (size_t)thin->ncells,
          "a mesh 1e-9 thin: %lld triangles, %zu bytes of bins for %lld cells", (long long)s.ntris, sv_cell_bins_bytes(bt),
          (long long)thin->ncells);
    sv_surface_free(&s);
    sv_cell_bins_destroy(&bo);
    sv_cell_bins_destroy(&bf);
    sv_cell_bins_destroy(&bt);
    sv_mesh_destroy(&odd);
    sv_mesh_destroy(&far);
    sv_mesh_destroy(&thin);
  }

  sv_mesh_destroy(&small);
  sv_cell_bins_destroy(&bflat);
  sv_cell_bins_destroy(&bjit);
  sv_mesh_destroy(&flat);
  sv_mesh_destroy(&jit);
  TEST_END();
}
