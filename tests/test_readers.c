/* The readers against files VTK itself wrote (tests/fixtures, made by make_fixtures.py): every
 * encoding must give the same mesh, and the values of the formulas the fixtures were made with;
 * ImageData and StructuredGrid (.vti, .vts) as hexahedra whose points are where VTK put them
 * and whose cells are VTK's, in VTK's order. */
#include "supervox/io.h"
#include "supervox/log.h"
#include "supervox/quality.h"

#include "test_util.h"

#include <cjson/cJSON.h>
#include <string.h>

#define X0 4.0e5
#define Y0 3.9e6

static const char *mixed_files[] = {
  "mixed_ascii.vtu", "mixed_binary.vtu", "mixed_binary_zlib.vtu", "mixed_binary_u32.vtu",
  "mixed_appended_raw.vtu", "mixed_appended_raw_u32_i32.vtu", "mixed_appended_raw_zlib.vtu",
  "mixed_appended_b64.vtu", "mixed_appended_b64_zlib.vtu", "mixed_appended_lz4.vtu",
  "mixed_appended_lzma.vtu", "mixed_bigendian.vtu", "mixed_bigendian_binary_zlib.vtu",
  "mixed_float32_points.vtu", "mixed_legacy_ascii.vtk", "mixed_legacy_binary.vtk",
  "mixed_legacy42_ascii.vtk", "mixed_legacy42_binary.vtk",
};

static char *path_of(const char *name)
{
  static char buf[4096];
  snprintf(buf, sizeof buf, "%s/%s", SV_FIXTURES, name);
  return buf;
}

static cJSON *expected;

static void load_expected(void)
{
  FILE *f = fopen(path_of("expected.json"), "rb");
  if (!f) {
    fprintf(stderr, "cannot open expected.json\n");
    exit(1);
  }
  char text[8192];
  size_t n = fread(text, 1, sizeof text - 1, f);
  fclose(f);
  text[n] = '\0';
  expected = cJSON_Parse(text);
}

static int count_type(const sv_mesh *m, int t)
{
  int n = 0;
  for (int64_t c = 0; c < m->ncells; ++c)
    n += m->cell_types[c] == t;
  return n;
}

/* Everything the fixture's formulas say. float_points: coordinates were stored as Float32. */
static void check_mixed(const char *name, const sv_mesh *m, int float_points, int legacy)
{
  cJSON *e = expected;
  CHECK(m->npoints == cJSON_GetObjectItem(e, "points")->valueint, "%s: points %lld", name, (long long)m->npoints);
  CHECK(m->ncells == cJSON_GetObjectItem(e, "cells")->valueint, "%s: cells %lld", name, (long long)m->ncells);
  cJSON *ct = cJSON_GetObjectItem(e, "cell_types");
  CHECK(count_type(m, SV_TETRA) == cJSON_GetObjectItem(ct, "tetra")->valueint, "%s: tetra", name);
  CHECK(count_type(m, SV_PYRAMID) == cJSON_GetObjectItem(ct, "pyramid")->valueint, "%s: pyramid", name);
  CHECK(count_type(m, SV_WEDGE) == cJSON_GetObjectItem(ct, "wedge")->valueint, "%s: wedge", name);
  CHECK(count_type(m, SV_HEXAHEDRON) == cJSON_GetObjectItem(ct, "hexahedron")->valueint, "%s: hexahedron", name);
  double b[6];
  sv_mesh_bounds(m, b);
  cJSON *eb = cJSON_GetObjectItem(e, "bounds");
  for (int i = 0; i < 6; ++i)
    CHECK_NEAR(b[i], cJSON_GetArrayItem(eb, i)->valuedouble, float_points ? 1e-7 : 1e-15);

  const sv_array *lin = sv_mesh_find_array(m, "linear", SV_POINT_DATA);
  const sv_array *vec = sv_mesh_find_array(m, "vec", SV_POINT_DATA);
  const sv_array *ten = sv_mesh_find_array(m, "tensor", SV_POINT_DATA);
  CHECK(lin && lin->type == SV_FLOAT64 && lin->ncomp == 1, "%s: linear", name);
  CHECK(vec && vec->type == SV_FLOAT32 && vec->ncomp == 3, "%s: vec", name);
  CHECK(ten && ten->ncomp == 9, "%s: tensor", name);
  if (!lin || !vec || !ten)
    return;
  double worst = 0, worst_vec = 0, worst_ten = 0;
  for (int64_t i = 0; i < m->npoints; ++i) {
    const double *p = &m->points[3 * i];
    double xl = p[0] - X0, yl = p[1] - Y0, zl = p[2];
    if (!float_points) {
      double f = 1 + 2 * xl + 3 * yl - zl;
      worst = fmax(worst, fabs(sv_array_get(lin, i, 0) - f));
      worst_vec = fmax(worst_vec, fabs(sv_array_get(vec, i, 0) - (float)xl));
      for (int k = 0; k < 9; ++k)
        worst_ten = fmax(worst_ten, fabs(sv_array_get(ten, i, k) - (k + xl)));
    }
  }
  CHECK(worst < 1e-9, "%s: linear off by %g", name, worst);
  CHECK(worst_vec < 1e-6, "%s: vec off by %g", name, worst_vec);
  CHECK(worst_ten < 1e-9, "%s: tensor off by %g", name, worst_ten);

  const sv_array *id = sv_mesh_find_array(m, "cell_id", SV_CELL_DATA);
  const sv_array *par = sv_mesh_find_array(m, "parity", SV_CELL_DATA);
  const sv_array *big = sv_mesh_find_array(m, "big", SV_CELL_DATA);
  CHECK(id && id->type == SV_INT32, "%s: cell_id", name);
  CHECK(par && par->type == SV_UINT8, "%s: parity", name);
  CHECK(big && big->type == SV_INT64, "%s: big", name);
  if (id && par && big)
    for (int64_t c = 0; c < m->ncells; ++c) {
      CHECK(sv_array_get(id, c, 0) == (double)c, "%s: cell_id[%lld]", name, (long long)c);
      CHECK(sv_array_get(par, c, 0) == (double)(c % 2), "%s: parity[%lld]", name, (long long)c);
      CHECK(((const int64_t *)big->data)[c] == c * ((int64_t)1 << 33), "%s: big[%lld]", name, (long long)c);
    }
  const uint8_t *g = sv_mesh_cell_ghosts(m);
  CHECK(g != NULL, "%s: vtkGhostType", name);
  if (g) {
    CHECK(!sv_mesh_cell_visible(m, m->ncells - 1), "%s: the last cell is hidden", name);
    CHECK(sv_mesh_cell_visible(m, 0), "%s: the first cell is visible", name);
  }
  CHECK(m->has_time && m->time == 2.5, "%s: TimeValue %g (has %d)", name, m->time, m->has_time);
  (void)legacy;
}

/* Exact agreement between encodings: same points (for Float64 files), same connectivity. */
static void check_same(const char *name, const sv_mesh *a, const sv_mesh *ref)
{
  if (a->npoints != ref->npoints || a->ncells != ref->ncells)
    return; /* already reported */
  CHECK(memcmp(a->points, ref->points, sizeof(double) * 3 * (size_t)a->npoints) == 0, "%s: points differ", name);
  CHECK(memcmp(a->cell_offsets, ref->cell_offsets, sizeof(int64_t) * (size_t)(a->ncells + 1)) == 0,
        "%s: offsets differ", name);
  CHECK(memcmp(a->cell_conn, ref->cell_conn, sizeof(int64_t) * (size_t)a->cell_offsets[a->ncells]) == 0,
        "%s: connectivity differs", name);
  CHECK(memcmp(a->cell_types, ref->cell_types, (size_t)a->ncells) == 0, "%s: types differ", name);
}

static void test_encodings(void)
{
  sv_mesh *ref = NULL;
  REQUIRE_OK(sv_mesh_read(path_of("mixed_appended_raw.vtu"), NULL, &ref));
  for (size_t i = 0; i < sizeof mixed_files / sizeof mixed_files[0]; ++i) {
    const char *name = mixed_files[i];
    sv_mesh *m = NULL;
    sv_status st = sv_mesh_read(path_of(name), NULL, &m);
    CHECK(st == SV_OK, "%s: %s", name, sv_last_error());
    if (st != SV_OK)
      continue;
    const int f32 = strstr(name, "float32") != NULL;
    check_mixed(name, m, f32, strstr(name, ".vtk") != NULL);
    if (!f32 && !strstr(name, "ascii"))
      check_same(name, m, ref);
    sv_mesh_destroy(&m);
  }
  sv_mesh_destroy(&ref);
}

static void test_array_selection(void)
{
  const char *want[] = {"linear"};
  sv_read_options o;
  sv_read_options_init(&o);
  o.arrays = want;
  o.narrays = 1;
  sv_mesh *m = NULL;
  REQUIRE_OK(sv_mesh_read(path_of("mixed_appended_raw_zlib.vtu"), &o, &m));
  CHECK(sv_mesh_find_array(m, "linear", SV_POINT_DATA), "selected array missing");
  CHECK(!sv_mesh_find_array(m, "vec", SV_POINT_DATA), "unselected array read");
  CHECK(sv_mesh_cell_ghosts(m), "ghost array must always be read");
  sv_mesh_destroy(&m);
}

static void test_quadratic(void)
{
  for (int k = 0; k < 2; ++k) {
    const char *name = k ? "quadratic.vtk" : "quadratic.vtu";
    sv_mesh *m = NULL;
    REQUIRE_OK(sv_mesh_read(path_of(name), NULL, &m));
    CHECK(m->ncells == 4, "%s: %lld cells", name, (long long)m->ncells);
    CHECK(m->skipped.quadratic == 4, "%s: %lld quadratic", name, (long long)m->skipped.quadratic);
    const int want[4] = {SV_TETRA, SV_HEXAHEDRON, SV_WEDGE, SV_PYRAMID};
    for (int c = 0; c < 4 && c < m->ncells; ++c) {
      CHECK(m->cell_types[c] == want[c], "%s: cell %d type %d", name, c, m->cell_types[c]);
      CHECK(m->cell_offsets[c + 1] - m->cell_offsets[c] == sv_cell_nodes(want[c]), "%s: corners", name);
    }
    /* Corners are the first nodes: the hexahedron's are points 10..17. */
    CHECK(m->cell_conn[m->cell_offsets[1]] == 10, "%s: hex corner 0 is point %lld", name,
          (long long)m->cell_conn[m->cell_offsets[1]]);
    sv_mesh_destroy(&m);
  }
}

static void test_skipped_kinds(void)
{
  for (int k = 0; k < 2; ++k) {
    const char *name = k ? "skipped_kinds_legacy.vtk" : "skipped_kinds.vtu";
    sv_mesh *m = NULL;
    sv_status st = sv_mesh_read(path_of(name), NULL, &m);
    CHECK(st == SV_OK, "%s: %s", name, sv_last_error());
    if (st != SV_OK)
      continue;
    CHECK(m->ncells == 2, "%s: %lld cells kept", name, (long long)m->ncells);
    CHECK(m->skipped.lower_dimensional == 4, "%s: %lld lower-dimensional", name, (long long)m->skipped.lower_dimensional);
    CHECK(m->skipped.polyhedra == 1, "%s: %lld polyhedra", name, (long long)m->skipped.polyhedra);
    const sv_array *id = sv_mesh_find_array(m, "cell_id", SV_CELL_DATA);
    CHECK(id && id->ntuples == 2 && sv_array_get(id, 0, 0) == 1 && sv_array_get(id, 1, 0) == 4,
          "%s: cell data follows the kept cells", name);
    sv_mesh_destroy(&m);
  }
}

static void test_pvtu(void)
{
  sv_dataset *ds = NULL;
  REQUIRE_OK(sv_dataset_open(path_of("mixed_pieces.pvtu"), NULL, &ds));
  CHECK(!strcmp(sv_dataset_kind(ds), "pvtu"), "kind %s", sv_dataset_kind(ds));
  CHECK(sv_dataset_pieces(ds, 0) == 3, "%d pieces", sv_dataset_pieces(ds, 0));
  sv_mesh *all = NULL;
  REQUIRE_OK(sv_dataset_read(ds, 0, NULL, &all));
  CHECK(all->ncells == cJSON_GetObjectItem(expected, "cells")->valueint, "merged cells %lld", (long long)all->ncells);
  /* A subset: each piece alone, counts add up. */
  int64_t sum = 0;
  for (int p = 0; p < 3; ++p) {
    sv_read_options o;
    sv_read_options_init(&o);
    o.pieces = &p;
    o.npieces = 1;
    sv_mesh *m = NULL;
    REQUIRE_OK(sv_dataset_read(ds, 0, &o, &m));
    CHECK(m->piece == p && m->npieces == 3, "piece %d of %d", m->piece, m->npieces);
    sum += m->ncells;
    sv_mesh_destroy(&m);
  }
  CHECK(sum == all->ncells, "pieces hold %lld cells, merged %lld", (long long)sum, (long long)all->ncells);
  int twice[2] = {1, 1};
  sv_read_options o2;
  sv_read_options_init(&o2);
  o2.pieces = twice;
  o2.npieces = 2;
  sv_mesh *dup = NULL;
  CHECK(sv_dataset_read(ds, 0, &o2, &dup) == SV_ERR_ARG && strstr(sv_last_error(), "twice"), "piece 1 twice: %s",
        sv_last_error());
  int bad = 7;
  sv_read_options o;
  sv_read_options_init(&o);
  o.pieces = &bad;
  o.npieces = 1;
  sv_mesh *m = NULL;
  CHECK(sv_dataset_read(ds, 0, &o, &m) == SV_ERR_ARG, "piece 7 of 3 accepted");
  sv_mesh_destroy(&all);
  sv_dataset_destroy(&ds);
}

static void test_pvd(void)
{
  sv_dataset *ds = NULL;
  REQUIRE_OK(sv_dataset_open(path_of("mixed_series.pvd"), NULL, &ds));
  CHECK(sv_dataset_steps(ds) == 2, "%d steps", sv_dataset_steps(ds));
  CHECK(sv_dataset_time(ds, 1) == 0.5, "time %g", sv_dataset_time(ds, 1));
  for (int s = 0; s < 2; ++s) {
    sv_mesh *m = NULL;
    REQUIRE_OK(sv_dataset_read(ds, s, NULL, &m));
    const sv_array *lin = sv_mesh_find_array(m, "linear", SV_POINT_DATA);
    double worst = 0;
    for (int64_t i = 0; lin && i < m->npoints; ++i) {
      const double *p = &m->points[3 * i];
      worst = fmax(worst, fabs(sv_array_get(lin, i, 0) - (1 + 2 * (p[0] - X0) + 3 * (p[1] - Y0) - p[2] + 0.5 * s)));
    }
    CHECK(lin && worst < 1e-9, "step %d: linear + t off by %g", s, worst);
    CHECK(m->has_time && m->time == 0.5 * s, "step %d time %g", s, m->time);
    sv_mesh_destroy(&m);
  }
  sv_mesh *m = NULL;
  CHECK(sv_dataset_read(ds, 2, NULL, &m) == SV_ERR_ARG, "step 2 of 2 accepted");
  sv_dataset_destroy(&ds);
}

/* Our own writer, read back by our reader, in its three encodings. */
static void test_writer_roundtrip(void)
{
  sv_mesh *ref = NULL;
  REQUIRE_OK(sv_mesh_read(path_of("mixed_appended_raw.vtu"), NULL, &ref));
  const sv_vtu_encoding encs[3] = {SV_VTU_APPENDED, SV_VTU_ZLIB, SV_VTU_ASCII};
  for (int e = 0; e < 3; ++e) {
    char out[256];
    snprintf(out, sizeof out, "roundtrip_%d.vtu", e);
    REQUIRE_OK(sv_vtu_write(ref, out, encs[e]));
    sv_mesh *m = NULL;
    REQUIRE_OK(sv_mesh_read(out, NULL, &m));
    check_mixed(out, m, 0, 0);
    check_same(out, m, ref);
    for (int a = 0; a < ref->narrays; ++a) {
      const sv_array *x = ref->arrays[a], *y = sv_mesh_find_array(m, x->name, (int)x->assoc);
      CHECK(y && y->type == x->type && y->ncomp == x->ncomp &&
                !memcmp(x->data, y->data, sv_scalar_size(x->type) * (size_t)(x->ntuples * x->ncomp)),
            "%s: array %s differs", out, x->name);
    }
    sv_mesh_destroy(&m);
    remove(out);
  }
  sv_mesh_destroy(&ref);
}

/* Names with characters XML cannot carry as they are, and 64-bit global ids above 2^53. */
static void test_writer_escapes_and_big_ids(void)
{
  sv_mesh *m = NULL;
  REQUIRE_OK(sv_mesh_read(path_of("mixed_appended_raw.vtu"), NULL, &m));
  sv_array *a = NULL;
  REQUIRE_OK(sv_mesh_add_array(m, "tab\tnew\nline \xe9 & <x>", SV_POINT_DATA, SV_FLOAT32, 1, &a));
  m->global_point_ids = malloc(sizeof(int64_t) * (size_t)m->npoints);
  for (int64_t i = 0; i < m->npoints; ++i)
    m->global_point_ids[i] = ((int64_t)1 << 60) + 3 * i + 1; /* not representable in a double */
  REQUIRE_OK(sv_vtu_write(m, "escapes.vtu", SV_VTU_APPENDED));
  sv_mesh *r = NULL;
  sv_status st = sv_mesh_read("escapes.vtu", NULL, &r);
  CHECK(st == SV_OK, "escaped names do not read back: %s", sv_last_error());
  if (st == SV_OK) {
    CHECK(sv_mesh_find_array(r, "tab\tnew\nline ? & <x>", SV_POINT_DATA) != NULL, "escaped name not found");
    int64_t wrong = 0;
    for (int64_t i = 0; r->global_point_ids && i < r->npoints; ++i)
      wrong += r->global_point_ids[i] != m->global_point_ids[i];
    CHECK(r->global_point_ids && wrong == 0, "%lld 64-bit global ids changed", (long long)wrong);
  }
  sv_mesh_destroy(&r);
  sv_mesh_destroy(&m);
  remove("escapes.vtu");
}

/* A .vti or .vts: every cell a right-handed hexahedron, 'linear' = 1 + 2x - 3y + 0.5z at our
 * points (VTK computed it from its own), 'cell_id' our cell index, 'centre' our cell's centre. */
static void check_structured(const char *name, int64_t npoints, int64_t ncells)
{
  sv_mesh *m = NULL;
  const sv_status st = sv_mesh_read(path_of(name), NULL, &m);
  CHECK(st == SV_OK, "%s: %s", name, sv_last_error());
  if (st != SV_OK)
    return;
  CHECK(m->npoints == npoints && m->ncells == ncells, "%s: %lld points, %lld cells", name, (long long)m->npoints,
        (long long)m->ncells);
  const sv_array *lin = sv_mesh_find_array(m, "linear", SV_POINT_DATA), *id = sv_mesh_find_array(m, "cell_id", SV_CELL_DATA),
                 *centre = sv_mesh_find_array(m, "centre", SV_CELL_DATA);
  CHECK(lin && id && centre && centre->ncomp == 3, "%s: arrays linear, cell_id, centre", name);
  if (!lin || !id || !centre) {
    sv_mesh_destroy(&m);
    return;
  }
  double worst = 0;
  for (int64_t p = 0; p < m->npoints; ++p) {
    const double *x = &m->points[3 * p];
    worst = fmax(worst, fabs(sv_array_get(lin, p, 0) - (1 + 2 * x[0] - 3 * x[1] + 0.5 * x[2])));
  }
  CHECK(worst <= 1e-9 * (1 + 3 * Y0), "%s: linear off our points by %g", name, worst);
  int hexes = 1, ids = 1;
  double cworst = 0;
  for (int64_t c = 0; c < m->ncells; ++c) {
    hexes &= m->cell_types[c] == SV_HEXAHEDRON && m->cell_offsets[c + 1] - m->cell_offsets[c] == 8;
    ids &= sv_array_get(id, c, 0) == (double)c;
    for (int k = 0; k < 3; ++k) {
      double mean = 0;
      for (int v = 0; v < 8; ++v)
        mean += m->points[3 * m->cell_conn[m->cell_offsets[c] + v] + k] / 8;
      cworst = fmax(cworst, fabs(mean - sv_array_get(centre, c, k)));
    }
  }
  CHECK(hexes && ids && cworst <= 1e-6, "%s: hexahedra %d, cell ids in order %d, centres off by %g", name, hexes, ids,
        cworst);
  sv_mesh_quality q;
  REQUIRE_OK(sv_mesh_quality_compute(m, 1.0, &q));
  const int h = sv_quality_type_index(SV_HEXAHEDRON);
  CHECK(q.inverted[h] == 0 && q.zero_volume[h] == 0 && q.duplicate_points == 0 && q.nonmanifold_faces == 0,
        "%s: %lld inverted, %lld flat, %lld duplicate points", name, (long long)q.inverted[h],
        (long long)q.zero_volume[h], (long long)q.duplicate_points);
  sv_mesh_destroy(&m);
}

static void test_structured(void)
{
  static const char *modes[] = {"ascii", "binary", "appended"};
  for (int i = 0; i < 3; ++i) {
    char name[64];
    snprintf(name, sizeof name, "structured_%s.vti", modes[i]);
    check_structured(name, 36, 12); /* extent 2..5 x -1..1 x 0..2 */
    snprintf(name, sizeof name, "structured_%s.vts", modes[i]);
    check_structured(name, 24, 6);
  }
  check_structured("structured_mirrored.vti", 36, 12); /* a reflecting Direction: cells right-handed */
  sv_dataset *ds = NULL;
  REQUIRE_OK(sv_dataset_open(path_of("structured_appended.vts"), NULL, &ds));
  CHECK(!strcmp(sv_dataset_kind(ds), "vts") && sv_dataset_steps(ds) == 1, "a .vts dataset: %s", sv_dataset_kind(ds));
  sv_dataset_destroy(&ds);
  sv_mesh *m = NULL;
  const sv_status st = sv_mesh_read(path_of("hostile/flat_image.vti"), NULL, &m);
  CHECK(st == SV_ERR_UNSUPPORTED && strstr(sv_last_error(), "flat_image.vti") && strstr(sv_last_error(), "no 3D cells"),
        "a 2D image: %s", sv_last_error());
  sv_mesh_destroy(&m);
}

int main(void)
{
  sv_log_set_level(SV_LOG_ERROR);
  load_expected();
  test_encodings();
  test_array_selection();
  test_quadratic();
  test_skipped_kinds();
  test_pvtu();
  test_pvd();
  test_structured();
  test_writer_roundtrip();
  test_writer_escapes_and_big_ids();
  cJSON_Delete(expected);
  TEST_END();
}
