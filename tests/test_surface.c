/* Isosurfaces on the cells, against analytic answers: the level set r = |x - c| = R on the
 * generator's hybrid box (tetrahedra, pyramids, wedges, hexahedra; jittered) is a closed,
 * consistently oriented surface (every edge in exactly two triangles, once each way), with no
 * two vertices at one place, vertices at distance R to second order in the mesh size, area and
 * enclosed volume converging to the sphere's; a linear field's level set through lattice points
 * (isovalues exactly at vertex values) is the exact plane section, area 1; several isovalues in
 * one pass are the separate surfaces; the same surface on 1 and 2 threads; cells with a NaN
 * skipped and counted; cells that span no isovalue not visited; bad arguments refused. */
#include "supervox/gen.h"
#include "supervox/surface.h"

#include "test_surface_util.h"
#include "test_util.h"

#include <omp.h>
#include <string.h>

static int cmp_id(const void *x, const void *y)
{
  const int64_t a = *(const int64_t *)x, b = *(const int64_t *)y;
  return (a > b) - (a < b);
}

static int cmp9(const void *x, const void *y)
{
  const double *p = x, *q = y;
  for (int k = 0; k < 9; ++k)
    if (p[k] != q[k])
      return p[k] < q[k] ? -1 : 1;
  return 0;
}

static double worst_radius(const sv_surface *s, double R)
{
  double worst = 0;
  for (int64_t i = 0; i < s->nverts; ++i) {
    const double *q = &s->xyz[3 * i];
    const double r = sqrt((q[0] - C[0]) * (q[0] - C[0]) + (q[1] - C[1]) * (q[1] - C[1]) + (q[2] - C[2]) * (q[2] - C[2]));
    worst = fmax(worst, fabs(r - R));
  }
  return worst;
}

int main(void)
{
  const double R = 0.3, pi = 3.14159265358979323846;
  double err[2] = {0, 0}, area[2], vol[2];
  for (int level = 0; level < 2; ++level) { /* 8x the cells: half the spacing */
    sv_mesh *m = box(level ? 160000 : 20000, 0.2);
    sv_surface s;
    REQUIRE_OK(sv_isosurface(m, sv_mesh_find_array(m, "r", SV_POINT_DATA), -1, &R, 1, NULL, &s));
    err[level] = worst_radius(&s, R);
    area[level] = area_of(&s);
    vol[level] = volume_of(&s);
    CHECK(s.ntris > 100 && closed_oriented(&s), "level %d: %lld triangles, closed and oriented", level,
          (long long)s.ntris);
    CHECK(duplicate_positions(&s) == 0, "level %d: %lld vertices share a place", level,
          (long long)duplicate_positions(&s));
    CHECK(s.cells_visited > 0 && s.cells_visited < s.cells / 4 && s.cells_nonfinite == 0,
          "level %d: %lld of %lld cells visited", level, (long long)s.cells_visited, (long long)s.cells);
    fprintf(stderr, "level %d: %lld cells, %lld triangles, vertex error %.3g, area %.5f (sphere %.5f), volume %.5f (%.5f)\n",
            level, (long long)s.cells, (long long)s.ntris, err[level], area[level], 4 * pi * R * R, vol[level],
            4.0 / 3 * pi * R * R * R);
    sv_surface_free(&s);
    sv_mesh_destroy(&m);
  }
  CHECK(err[1] < err[0] / 2.5 && err[1] < 2e-3, "vertex distance to the sphere: %.3g then %.3g (second order: /4)",
        err[0], err[1]);
  CHECK(fabs(area[1] - 4 * pi * R * R) < fabs(area[0] - 4 * pi * R * R) && fabs(area[1] / (4 * pi * R * R) - 1) < 0.01,
        "area %.5f then %.5f, sphere %.5f", area[0], area[1], 4 * pi * R * R);
  CHECK(fabs(vol[1] / (4.0 / 3 * pi * R * R * R) - 1) < 0.01 && vol[0] > 0, "enclosed volume %.5f, %.5f (normals out)",
        vol[0], vol[1]);

  /* a plane through lattice points (isovalues at vertex values): the exact unit square */
  sv_mesh *m = box(20000, 0);
  const sv_array *x = sv_mesh_find_array(m, "x", SV_POINT_DATA);
  int at_points = 0;
  for (int64_t p = 0; p < m->npoints; ++p)
    at_points += sv_array_get(x, p, 0) == 0.5;
  sv_surface s;
  const double half = 0.5;
  REQUIRE_OK(sv_isosurface(m, x, -1, &half, 1, x, &s));
  CHECK(at_points > 10 && fabs(area_of(&s) - 1) < 1e-12 && duplicate_positions(&s) == 0 && s.color,
        "x = 0.5 through %d points: area %.15g, %lld duplicate vertices", at_points, area_of(&s),
        (long long)duplicate_positions(&s));
  double cworst = 0;
  for (int64_t i = 0; i < s.nverts; ++i)
    cworst = fmax(cworst, fabs(s.color[i] - 0.5) + fabs(s.xyz[3 * i] - 0.5));
  CHECK(cworst < 1e-12, "vertices on the plane, coloured by x: off by %g", cworst);
  sv_surface_free(&s);

  /* several isovalues in one pass: the surfaces one by one */
  const double two[2] = {0.2, 0.3};
  sv_mesh *mr = box(20000, 0.2);
  const sv_array *r = sv_mesh_find_array(mr, "r", SV_POINT_DATA);
  sv_surface both, a, b;
  REQUIRE_OK(sv_isosurface(mr, r, -1, two, 2, NULL, &both));
  REQUIRE_OK(sv_isosurface(mr, r, -1, &two[0], 1, NULL, &a));
  REQUIRE_OK(sv_isosurface(mr, r, -1, &two[1], 1, NULL, &b));
  CHECK(both.ntris == a.ntris + b.ntris && both.nverts == a.nverts + b.nverts &&
            fabs(area_of(&both) - area_of(&a) - area_of(&b)) < 1e-12,
        "two isovalues: %lld triangles, %lld + %lld alone", (long long)both.ntris, (long long)a.ntris, (long long)b.ntris);
  /* the same on 1 and 2 threads, vertex for vertex */
  omp_set_num_threads(1);
  sv_surface one;
  REQUIRE_OK(sv_isosurface(mr, r, -1, two, 2, NULL, &one));
  omp_set_num_threads(2);
  CHECK(one.ntris == both.ntris && one.nverts == both.nverts &&
            !memcmp(one.tris, both.tris, sizeof(int64_t) * 3 * (size_t)one.ntris) &&
            !memcmp(one.xyz, both.xyz, sizeof(double) * 3 * (size_t)one.nverts),
        "1 and 2 threads differ");
  sv_surface_free(&one);
  /* through the interval structure: the same surface, vertex for vertex, the same cells visited
   * (the float ranges' few more tested as the scan tests them), at values between every point's and beyond
   * them; a structure of another mesh or component refused; the cache builds it at the second
   * isosurface of a field and gives the same surface each time */
  sv_intervals *iv = NULL;
  REQUIRE_OK(sv_intervals_build(mr, r, -1, &iv));
  const double probes[4][2] = {{0.2, 0.3}, {0.05, 0.61}, {-1, 5}, {0.4, 0.4}};
  for (int k = 0; k < 4; ++k) {
    sv_surface scan, idx;
    REQUIRE_OK(sv_isosurface(mr, r, -1, probes[k], 2, NULL, &scan));
    REQUIRE_OK(sv_isosurface_indexed(mr, r, -1, iv, probes[k], 2, NULL, &idx));
    CHECK(scan.ntris == idx.ntris && scan.nverts == idx.nverts &&
              !memcmp(scan.tris, idx.tris, sizeof(int64_t) * 3 * (size_t)scan.ntris) &&
              !memcmp(scan.xyz, idx.xyz, sizeof(double) * 3 * (size_t)scan.nverts) &&
              idx.cells_visited == scan.cells_visited,
          "isovalues %g, %g through the interval structure: %lld triangles (scan %lld), %lld cells (scan %lld)",
          probes[k][0], probes[k][1], (long long)idx.ntris, (long long)scan.ntris, (long long)idx.cells_visited,
          (long long)scan.cells_visited);
    sv_surface_free(&scan);
    sv_surface_free(&idx);
  }
  CHECK(sv_intervals_bytes(iv) > 0 && sv_isosurface_indexed(mr, r, 0, iv, two, 2, NULL, &s) == SV_ERR_ARG,
        "a structure of another component taken");
  sv_mesh *other = box(5000, 0);
  CHECK(sv_isosurface_indexed(other, sv_mesh_find_array(other, "r", SV_POINT_DATA), -1, iv, two, 2, NULL, &s) ==
                SV_ERR_ARG &&
            strstr(sv_last_error(), "another mesh"),
        "a structure of another mesh: %s", sv_last_error());
  sv_mesh_destroy(&other);
  sv_intervals_destroy(&iv);
  sv_surface_cache *cache = NULL;
  REQUIRE_OK(sv_surface_cache_create(&cache));
  sv_surface_spec spec;
  sv_surface_spec_init(&spec);
  REQUIRE_OK(sv_surface_spec_isosurface(&spec, "r:0.2,0.3"));
  spec.no_normals = 1;
  for (int k = 0; k < 3; ++k) { /* scanned, then built and used, then used */
    REQUIRE_OK(sv_surface_extract_cached(mr, &spec, cache, &s));
    CHECK(s.ntris == both.ntris && !memcmp(s.xyz, both.xyz, sizeof(double) * 3 * (size_t)s.nverts),
          "the cache's isosurface %d: %lld triangles (%lld)", k, (long long)s.ntris, (long long)both.ntris);
    sv_surface_free(&s);
  }
  sv_surface_cache_destroy(&cache);
  sv_surface_free(&both);
  sv_surface_free(&a);
  sv_surface_free(&b);

  /* a NaN at a point: its cells skipped and counted, never a crash */
  double *rv = (double *)r->data;
  int64_t near = 0;
  for (int64_t p = 0; p < mr->npoints; ++p)
    if (fabs(rv[p] - 0.3) < fabs(rv[near] - 0.3))
      near = p;
  rv[near] = NAN;
  REQUIRE_OK(sv_isosurface(mr, r, -1, &two[1], 1, NULL, &s));
  CHECK(s.cells_nonfinite > 0 && s.ntris > 0, "a NaN point: %lld cells skipped", (long long)s.cells_nonfinite);
  sv_surface_free(&s);

  /* a sheet of points at the isovalue with lower values on both sides (region 2's point average
   * at 2: the ball's inner points): no boundary there, so nothing twice, the rest closed */
  sv_array *reg_pts = NULL;
  REQUIRE_OK(sv_mesh_point_average(mr, sv_mesh_find_array(mr, "region", SV_CELL_DATA), "region_avg", &reg_pts));
  const double two_exact = 2;
  REQUIRE_OK(sv_isosurface(mr, reg_pts, -1, &two_exact, 1, NULL, &s));
  CHECK(s.ntris > 0 && closed_oriented(&s) && duplicate_positions(&s) == 0,
        "region's point average at 2: %lld triangles, closed %d", (long long)s.ntris, closed_oriented(&s));
  sv_surface_free(&s);
  /* values an ulp off the isovalue: at it, not a sliver beside it */
  sv_mesh *ml = box(5000, 0);
  const sv_array *lin = sv_mesh_find_array(ml, "linear", SV_POINT_DATA);
  const double unit_value = 1;
  REQUIRE_OK(sv_isosurface(ml, lin, -1, &unit_value, 1, NULL, &s));
  int64_t slivers = 0;
  for (int64_t t = 0; t < s.ntris; ++t) {
    double n[3];
    const double *p0;
    tri_vectors(&s, t, n, &p0);
    slivers += sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]) < 1e-20;
  }
  CHECK(s.ntris > 0 && duplicate_positions(&s) == 0 && slivers == 0, "linear at 1: %lld duplicate vertices, %lld slivers",
        (long long)duplicate_positions(&s), (long long)slivers);
  sv_surface_free(&s);
  sv_mesh_destroy(&ml);

  /* cross-sections: a plane through the cube's diagonal is a sqrt(2) x 1 rectangle, exactly (its
   * function is linear; on the unjittered box, whose cells' tetrahedra tile it without folds);
   * the colour of a linear field and the normals exact on it; a sphere and a cylinder converge
   * to theirs */
  sv_slice_kind kind;
  double sp[7];
  REQUIRE_OK(sv_slice_parse("plane:0.5,0.5,0.5,1,1,0", &kind, sp));
  REQUIRE_OK(sv_slice(m, kind, sp, sv_mesh_find_array(m, "x", SV_POINT_DATA), &s));
  double nworst = 0, cw = 0;
  for (int64_t i = 0; i < s.nverts; ++i) {
    nworst = fmax(nworst, fabs(s.normal[3 * i] - sqrt(0.5)) + fabs(s.normal[3 * i + 1] - sqrt(0.5)) +
                              fabs(s.normal[3 * i + 2]));
    cw = fmax(cw, fabs(s.color[i] - s.xyz[3 * i]));
  }
  CHECK(fabs(area_of(&s) - sqrt(2)) < 1e-12 && nworst < 1e-9 && cw < 1e-12,
        "the diagonal plane: area %.15g (sqrt 2), normals off by %g, colour off by %g", area_of(&s), nworst, cw);
  sv_surface_free(&s);
  REQUIRE_OK(sv_slice_parse("sphere:0.5,0.5,0.5,0.3", &kind, sp));
  REQUIRE_OK(sv_slice(mr, kind, sp, NULL, &s));
  double radial = 1;
  for (int64_t i = 0; i < s.nverts; ++i) {
    const double *q = &s.xyz[3 * i], *n = &s.normal[3 * i];
    const double d[3] = {q[0] - 0.5, q[1] - 0.5, q[2] - 0.5}, len = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    radial = fmin(radial, (d[0] * n[0] + d[1] * n[1] + d[2] * n[2]) / len);
  }
  CHECK(fabs(area_of(&s) / (4 * pi * 0.09) - 1) < 0.01 && closed_oriented(&s) && radial > 0.99,
        "the sphere slice: area %.5f (%.5f), normals radial to %.4f", area_of(&s), 4 * pi * 0.09, radial);
  sv_surface_free(&s);
  REQUIRE_OK(sv_slice_parse("cylinder:0.5,0.5,0,0,0,1,0.3", &kind, sp));
  REQUIRE_OK(sv_slice(mr, kind, sp, NULL, &s));
  CHECK(fabs(area_of(&s) / (2 * pi * 0.3) - 1) < 0.01, "the cylinder slice: area %.5f (%.5f)", area_of(&s),
        2 * pi * 0.3);
  sv_surface_free(&s);
  static const char *bad_slices[] = {"plane:0,0,0,0,0,0", "sphere:0,0,0,-1", "cylinder:0,0,0,1,0,0", "cube:1,2,3",
                                     "plane:1,2,3", "sphere:0,0,0,nan", NULL};
  for (const char *const *b = bad_slices; *b; ++b)
    CHECK(sv_slice_parse(*b, &kind, sp) == SV_ERR_ARG, "slice '%s' accepted", *b);
  /* an isosurface's normals: along the field's gradient (radial for r) */
  REQUIRE_OK(sv_isosurface(mr, r, -1, &two[1], 1, NULL, &s));
  REQUIRE_OK(sv_surface_normals(mr, r, -1, &s));
  radial = 1;
  double mean = 0;
  int64_t counted = 0;
  for (int64_t i = 0; i < s.nverts; ++i) {
    const double *q = &s.xyz[3 * i], *n = &s.normal[3 * i];
    const double d[3] = {q[0] - 0.5, q[1] - 0.5, q[2] - 0.5}, len = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    if (n[0] != 0 || n[1] != 0 || n[2] != 0) { /* the NaN point's neighbours have none */
      const double cosine = (d[0] * n[0] + d[1] * n[1] + d[2] * n[2]) / len;
      radial = fmin(radial, cosine);
      mean += cosine;
      ++counted;
    }
  }
  mean /= counted ? (double)counted : 1;
  /* a vertex's normal is the nodes' gradients along its edge: on a face's diagonal through a
   * warped wedge (1.4 spacings long) up to 12 degrees off; all but a few within a degree */
  CHECK(radial > 0.975 && mean > 0.9995, "isosurface normals radial to %.4f (mean %.6f)", radial, mean);
  sv_surface_free(&s);

  /* the pieces' surfaces (each piece with one layer of ghost cells, which emit nothing) are the
   * whole mesh's, triangle for triangle, at 1 to 4 pieces */
  sv_surface whole;
  REQUIRE_OK(sv_isosurface(mr, sv_mesh_find_array(mr, "smooth", SV_POINT_DATA), -1, &two[1], 1, NULL, &whole));
  for (int np = 1; np <= 4; ++np) {
    sv_mesh **pieces = NULL;
    REQUIRE_OK(sv_gen_partition(mr, np, 1, &pieces));
    int64_t total = 0, matched = 0;
    double *all = NULL;
    for (int k = 0; k < np; ++k) {
      sv_surface ps;
      REQUIRE_OK(sv_isosurface(pieces[k], sv_mesh_find_array(pieces[k], "smooth", SV_POINT_DATA), -1, &two[1], 1, NULL,
                               &ps));
      all = realloc(all, sizeof *all * 9 * (size_t)(total + ps.ntris));
      for (int64_t t = 0; t < ps.ntris; ++t, ++total)
        for (int c = 0; c < 3; ++c)
          memcpy(&all[9 * total + 3 * c], &ps.xyz[3 * ps.tris[3 * t + c]], 3 * sizeof(double));
      sv_surface_free(&ps);
      sv_mesh_destroy(&pieces[k]);
    }
    free(pieces);
    double *mine = malloc(sizeof *mine * 9 * (size_t)whole.ntris);
    for (int64_t t = 0; t < whole.ntris; ++t)
      for (int c = 0; c < 3; ++c)
        memcpy(&mine[9 * t + 3 * c], &whole.xyz[3 * whole.tris[3 * t + c]], 3 * sizeof(double));
    for (int64_t t = 0; t < total; ++t) /* each triangle's corners in order, then the triangles */
      qsort(&all[9 * t], 3, 3 * sizeof(double), cmp3);
    for (int64_t t = 0; t < whole.ntris; ++t)
      qsort(&mine[9 * t], 3, 3 * sizeof(double), cmp3);
    qsort(all, (size_t)total, 9 * sizeof(double), cmp9);
    qsort(mine, (size_t)whole.ntris, 9 * sizeof(double), cmp9);
    for (int64_t t = 0; t < total && t < whole.ntris; ++t)
      matched += cmp9(&all[9 * t], &mine[9 * t]) == 0;
    CHECK(total == whole.ntris && matched == total, "%d pieces: %lld triangles, %lld of the whole's %lld the same", np,
          (long long)total, (long long)matched, (long long)whole.ntris);
    free(all);
    free(mine);
  }
  sv_surface_free(&whole);

  /* the boundary: the cube's six faces, closed and facing out (volume 1), area 6; clipped by a
   * plane and by a box to what lies behind or inside them; a linear colour exact; a mesh's
   * pieces (ghost layers emitting nothing) the same area */
  sv_surface bd;
  REQUIRE_OK(sv_boundary_surface(mr, NULL, 0, sv_mesh_find_array(mr, "x", SV_POINT_DATA), &bd));
  double bcw = 0;
  for (int64_t i = 0; i < bd.nverts; ++i)
    bcw = fmax(bcw, fabs(bd.color[i] - bd.xyz[3 * i]));
  CHECK(fabs(area_of(&bd) - 6) < 1e-12 && closed_oriented(&bd) && fabs(volume_of(&bd) - 1) < 1e-12 &&
            duplicate_positions(&bd) == 0 && bcw == 0,
        "the boundary: area %.15g, volume %.15g, colour off by %g", area_of(&bd), volume_of(&bd), bcw);
  sv_surface_free(&bd);
  double planes[36];
  int npl = 0;
  REQUIRE_OK(sv_clip_parse("plane:0.3,0,0,1,0,0", planes, &npl));
  REQUIRE_OK(sv_boundary_surface(mr, planes, npl, sv_mesh_find_array(mr, "x", SV_POINT_DATA), &bd));
  double xmax = 0;
  bcw = 0;
  for (int64_t i = 0; i < bd.nverts; ++i) {
    xmax = fmax(xmax, bd.xyz[3 * i]);
    bcw = fmax(bcw, fabs(bd.color[i] - bd.xyz[3 * i]));
  }
  CHECK(npl == 1 && fabs(area_of(&bd) - (1 + 4 * 0.3)) < 1e-12 && xmax <= 0.3 + 1e-15 && bcw < 1e-15, /* on it: within rounding */
        "clipped at x = 0.3: area %.15g (2.2), x up to %.17g, colour off by %g", area_of(&bd), xmax, bcw);
  sv_surface_free(&bd);
  REQUIRE_OK(sv_clip_parse("box:0,0.5,0.25,0.75,0.1,0.6", planes, &npl));
  REQUIRE_OK(sv_boundary_surface(mr, planes, npl, NULL, &bd));
  CHECK(npl == 6 && fabs(area_of(&bd) - 0.25) < 1e-12 && duplicate_positions(&bd) == 0,
        "clipped to a box: area %.15g (0.25: the x = 0 face, 0.5 x 0.5)", area_of(&bd));
  sv_surface_free(&bd);
  for (int np = 2; np <= 3; ++np) {
    sv_mesh **pieces = NULL;
    REQUIRE_OK(sv_gen_partition(mr, np, 1, &pieces));
    double sum = 0;
    for (int k = 0; k < np; ++k) {
      REQUIRE_OK(sv_boundary_surface(pieces[k], NULL, 0, NULL, &bd));
      sum += area_of(&bd);
      sv_surface_free(&bd);
      sv_mesh_destroy(&pieces[k]);
    }
    free(pieces);
    CHECK(fabs(sum - 6) < 1e-12, "%d pieces' boundaries: area %.15g", np, sum);
  }
  /* hidden cells (vtkGhostType 32) are not there: the visible half's boundary is closed, area 4;
   * a mirrored (left-handed) mesh's boundary still faces out; a fault's two sides stay two; every
   * normal unit length */
  sv_mesh *mh = box(20000, 0);
  sv_array *gh = NULL;
  REQUIRE_OK(sv_mesh_add_array(mh, "vtkGhostType", SV_CELL_DATA, SV_UINT8, 1, &gh));
  for (int64_t c = 0; c < mh->ncells; ++c) {
    double cx = 0;
    const int64_t nn = mh->cell_offsets[c + 1] - mh->cell_offsets[c];
    for (int64_t q = mh->cell_offsets[c]; q < mh->cell_offsets[c + 1]; ++q)
      cx += mh->points[3 * mh->cell_conn[q]] / (double)nn;
    ((uint8_t *)gh->data)[c] = cx < 0.5 ? SV_GHOST_HIDDEN_CELL : 0;
  }
  REQUIRE_OK(sv_boundary_surface(mh, NULL, 0, NULL, &bd));
  double unit = 0;
  for (int64_t i = 0; i < bd.nverts; ++i)
    unit = fmax(unit, fabs(bd.normal[3 * i] * bd.normal[3 * i] + bd.normal[3 * i + 1] * bd.normal[3 * i + 1] +
                           bd.normal[3 * i + 2] * bd.normal[3 * i + 2] - 1));
  CHECK(fabs(area_of(&bd) - 4) < 1e-12 && closed_oriented(&bd) && unit < 1e-12,
        "the boundary of the visible half: area %.15g (4), closed %d, normals off unit by %g", area_of(&bd),
        closed_oriented(&bd), unit);
  sv_surface_free(&bd);
  sv_mesh_remove_array(mh, "vtkGhostType", SV_CELL_DATA);
  for (int64_t p = 0; p < mh->npoints; ++p) /* mirrored: every cell left-handed */
    mh->points[3 * p] = -mh->points[3 * p];
  REQUIRE_OK(sv_boundary_surface(mh, NULL, 0, NULL, &bd));
  CHECK(fabs(volume_of(&bd) - 1) < 1e-12, "a mirrored box's boundary: volume %.15g (1: facing out)", volume_of(&bd));
  sv_surface_free(&bd);
  sv_mesh_destroy(&mh);
  sv_gen_options fo;
  sv_gen_options_init(&fo);
  fo.shape = SV_GEN_FAULT;
  fo.cells = 8000;
  sv_mesh *mf = NULL;
  REQUIRE_OK(sv_gen_mesh(&fo, 0.0, &mf));
  REQUIRE_OK(sv_boundary_surface(mf, NULL, 0, sv_mesh_find_array(mf, "slip", SV_POINT_DATA), &bd));
  CHECK(closed_oriented(&bd), "the fault block's boundary, its two sides apart: closed and oriented");
  sv_surface_free(&bd);
  sv_mesh_destroy(&mf);
  static const char *bad_clips[] = {"box:0,1,0,1,0", "box:1,0,0,1,0,1", "plane:0,0,0,0,0,0", "sphere:0,0,0,1", NULL};
  for (const char *const *b = bad_clips; *b; ++b)
    CHECK(sv_clip_parse(*b, planes, &npl) == SV_ERR_ARG, "clip '%s' accepted", *b);

  /* a wedge with a node twice (a pyramid written as a wedge: its edge 2-5 collapsed), cut by the
   * plane z = 0.5 of a linear field: the pyramid's section, area 0.375, no triangle twice */
  {
    sv_mesh *mw = collapsed_wedge();
    const sv_array *z = sv_mesh_find_array(mw, "z", SV_POINT_DATA);
    sv_surface ws;
    REQUIRE_OK(sv_isosurface(mw, z, -1, &half, 1, NULL, &ws));
    int64_t twice = 0;
    for (int64_t t = 0; t < ws.ntris; ++t)
      for (int64_t u = t + 1; u < ws.ntris; ++u) {
        int64_t a[3], b[3];
        memcpy(a, &ws.tris[3 * t], sizeof a);
        memcpy(b, &ws.tris[3 * u], sizeof b);
        qsort(a, 3, sizeof *a, cmp_id);
        qsort(b, 3, sizeof *b, cmp_id);
        twice += !memcmp(a, b, sizeof a);
      }
    CHECK(fabs(area_of(&ws) - 0.375) < 1e-12 && twice == 0, "a collapsed wedge: area %.15g (0.375), %lld twice",
          area_of(&ws), (long long)twice);
    sv_surface_free(&ws);
    sv_mesh_destroy(&mw);
  }

  /* bad arguments */
  sv_array *cells = sv_mesh_find_array(mr, "region", SV_CELL_DATA);
  CHECK(sv_isosurface(mr, cells, -1, &half, 1, NULL, &s) == SV_ERR_ARG && strstr(sv_last_error(), "point average"),
        "a cell array: %s", sv_last_error());
  const double bad = NAN;
  CHECK(sv_isosurface(mr, r, -1, &bad, 1, NULL, &s) == SV_ERR_ARG, "a NaN isovalue: %s", sv_last_error());
  sv_array *avg = NULL;
  REQUIRE_OK(sv_mesh_point_average(mr, cells, "region_points", &avg));
  double lo, hi;
  int64_t nf;
  sv_array_range(avg, 0, &lo, &hi, &nf);
  CHECK(lo >= 0 && hi <= 2 && nf == 0 && lo < hi, "the point average of region over [%g, %g]", lo, hi);
  sv_mesh_destroy(&mr);
  sv_mesh_destroy(&m);
  TEST_END();
}
