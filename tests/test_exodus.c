/* Exodus II input against a file written here with libexodusii itself: four unit cubes as a
 * hexahedron, two wedges (in Exodus's node order, which runs the other way round from VTK's),
 * six quadratic tetrahedra (read by their corners) and six pyramids, plus a shell (skipped);
 * three time steps of a nodal scalar, a nodal vector as V_X, V_Y, V_Z and an element variable on
 * two of the blocks. Read back: the steps and their times, every cell right-handed and the
 * volume 4, the fields' formulas at every point and cell, NaN where the truth table leaves a
 * block out, ObjectId the block ids; and clear errors for a truncated file and a 2D mesh. */
#include "supervox/io.h"
#include "supervox/log.h"
#include "supervox/quality.h"

#include "test_util.h"

#include <exodusII.h>
#include <string.h>

enum { NX = 5, NGRID = NX * 2 * 2 };

static double T_of(const double *x, int step) { return 1 + 2 * x[0] - 3 * x[1] + 0.5 * x[2] + 10 * step; }

typedef struct writer {
  double x[200], y[200], z[200];
  int n;
} writer;

static int64_t node(writer *w, double x, double y, double z)
{
  w->x[w->n] = x, w->y[w->n] = y, w->z[w->n] = z;
  return ++w->n; /* Exodus numbers from 1 */
}

static int64_t grid(int i, int j, int k) { return 1 + i + NX * (j + 2 * k); }

/* Corner c (VTK hexahedron order) of the unit cube at x = i. */
static int64_t corner(int i, int c)
{
  static const int off[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  return grid(i + off[c][0], off[c][1], off[c][2]);
}

static double orient(const writer *w, const int64_t *v)
{
  double e[3][3];
  for (int k = 0; k < 3; ++k) {
    const int64_t a = v[0] - 1, b = v[k + 1] - 1;
    e[k][0] = w->x[b] - w->x[a], e[k][1] = w->y[b] - w->y[a], e[k][2] = w->z[b] - w->z[a];
  }
  return e[0][0] * (e[1][1] * e[2][2] - e[1][2] * e[2][1]) - e[0][1] * (e[1][0] * e[2][2] - e[1][2] * e[2][0]) +
         e[0][2] * (e[1][0] * e[2][1] - e[1][1] * e[2][0]);
}

static void write_file(const char *path)
{
  writer w = {.n = 0};
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 2; ++j)
      for (int i = 0; i < NX; ++i)
        node(&w, i, j, k);
  const int64_t hex[8] = {corner(0, 0), corner(0, 1), corner(0, 2), corner(0, 3),
                          corner(0, 4), corner(0, 5), corner(0, 6), corner(0, 7)};
  /* Exodus wedges: the bottom triangle counterclockwise seen from above, the top over it */
  const int64_t wedges[12] = {corner(1, 0), corner(1, 1), corner(1, 2), corner(1, 4), corner(1, 5), corner(1, 6),
                              corner(1, 0), corner(1, 2), corner(1, 3), corner(1, 4), corner(1, 6), corner(1, 7)};
  /* six tetrahedra round the diagonal 0-6 of the cube at x = 2, each with its six mid-edge nodes */
  static const int paths[6][2] = {{1, 2}, {1, 5}, {3, 2}, {3, 7}, {4, 5}, {4, 7}};
  int64_t tets[60];
  for (int t = 0; t < 6; ++t) {
    int64_t v[4] = {corner(2, 0), corner(2, paths[t][0]), corner(2, paths[t][1]), corner(2, 6)};
    if (orient(&w, v) < 0) { /* right-handed, as Exodus and VTK both want a tetrahedron */
      const int64_t s = v[1];
      v[1] = v[2], v[2] = s;
    }
    static const int edges[6][2] = {{0, 1}, {1, 2}, {0, 2}, {0, 3}, {1, 3}, {2, 3}};
    for (int c = 0; c < 4; ++c)
      tets[10 * t + c] = v[c];
    for (int e = 0; e < 6; ++e) {
      const int64_t a = v[edges[e][0]] - 1, b = v[edges[e][1]] - 1;
      tets[10 * t + 4 + e] = node(&w, 0.5 * (w.x[a] + w.x[b]), 0.5 * (w.y[a] + w.y[b]), 0.5 * (w.z[a] + w.z[b]));
    }
  }
  /* six pyramids on the faces of the cube at x = 3, their apex its centre */
  const int64_t apex = node(&w, 3.5, 0.5, 0.5);
  static const int faces[6][4] = {{0, 1, 2, 3}, {4, 5, 6, 7}, {0, 1, 5, 4}, {3, 2, 6, 7}, {0, 3, 7, 4}, {1, 2, 6, 5}};
  int64_t pyramids[30];
  for (int f = 0; f < 6; ++f) {
    int64_t base[4];
    for (int c = 0; c < 4; ++c)
      base[c] = corner(3, faces[f][c]);
    const int64_t probe[4] = {base[0], base[1], base[3], apex}; /* base normal towards the apex */
    const int flip = orient(&w, probe) < 0;
    for (int c = 0; c < 4; ++c)
      pyramids[5 * f + c] = flip ? base[3 - c] : base[c];
    pyramids[5 * f + 4] = apex;
  }
  const int64_t shell[4] = {grid(0, 0, 0), grid(1, 0, 0), grid(1, 1, 0), grid(0, 1, 0)};

  int cpu = 8, io = 8;
  const int id = ex_create(path, EX_CLOBBER, &cpu, &io);
  REQUIRE_OK(id >= 0 ? SV_OK : SV_ERR_IO);
  REQUIRE_OK(ex_put_init(id, "supervox test", 3, w.n, 1 + 2 + 6 + 6 + 1, 5, 0, 0) >= 0 ? SV_OK : SV_ERR_IO);
  REQUIRE_OK(ex_put_coord(id, w.x, w.y, w.z) >= 0 ? SV_OK : SV_ERR_IO);
  const struct {
    int64_t id;
    const char *type;
    int64_t n, npe;
    const int64_t *conn;
  } blocks[5] = {{10, "HEX8", 1, 8, hex},     {20, "WEDGE6", 2, 6, wedges},     {30, "TETRA10", 6, 10, tets},
                 {40, "PYRAMID5", 6, 5, pyramids}, {50, "SHELL4", 1, 4, shell}};
  for (int b = 0; b < 5; ++b) {
    REQUIRE_OK(ex_put_block(id, EX_ELEM_BLOCK, blocks[b].id, blocks[b].type, blocks[b].n, blocks[b].npe, 0, 0, 0) >= 0
                   ? SV_OK
                   : SV_ERR_IO);
    /* ex_put_conn takes ints unless the file is opened for 64-bit ids */
    int conn[100];
    for (int64_t q = 0; q < blocks[b].n * blocks[b].npe; ++q)
      conn[q] = (int)blocks[b].conn[q];
    REQUIRE_OK(ex_put_conn(id, EX_ELEM_BLOCK, blocks[b].id, conn, NULL, NULL) >= 0 ? SV_OK : SV_ERR_IO);
  }
  char *nodal[4] = {"T", "V_X", "V_Y", "V_Z"}, *elemental[1] = {"pressure"};
  REQUIRE_OK(ex_put_variable_param(id, EX_NODAL, 4) >= 0 ? SV_OK : SV_ERR_IO);
  REQUIRE_OK(ex_put_variable_names(id, EX_NODAL, 4, nodal) >= 0 ? SV_OK : SV_ERR_IO);
  REQUIRE_OK(ex_put_variable_param(id, EX_ELEM_BLOCK, 1) >= 0 ? SV_OK : SV_ERR_IO);
  REQUIRE_OK(ex_put_variable_names(id, EX_ELEM_BLOCK, 1, elemental) >= 0 ? SV_OK : SV_ERR_IO);
  int truth[5] = {1, 1, 0, 0, 0}; /* pressure on the hexahedron and the wedges only */
  REQUIRE_OK(ex_put_truth_table(id, EX_ELEM_BLOCK, 5, 1, truth) >= 0 ? SV_OK : SV_ERR_IO);
  const double times[3] = {0, 0.5, 1.5};
  for (int s = 0; s < 3; ++s) {
    REQUIRE_OK(ex_put_time(id, s + 1, &times[s]) >= 0 ? SV_OK : SV_ERR_IO);
    double v[4][200];
    for (int p = 0; p < w.n; ++p) {
      const double x[3] = {w.x[p], w.y[p], w.z[p]};
      v[0][p] = T_of(x, s), v[1][p] = x[0], v[2][p] = x[1], v[3][p] = x[2] * s;
    }
    for (int k = 0; k < 4; ++k)
      REQUIRE_OK(ex_put_var(id, s + 1, EX_NODAL, k + 1, 1, w.n, v[k]) >= 0 ? SV_OK : SV_ERR_IO);
    for (int b = 0; b < 2; ++b) {
      double pressure[2];
      for (int e = 0; e < blocks[b].n; ++e)
        pressure[e] = (double)blocks[b].id + e + 100 * s;
      REQUIRE_OK(ex_put_var(id, s + 1, EX_ELEM_BLOCK, 1, blocks[b].id, blocks[b].n, pressure) >= 0 ? SV_OK
                                                                                                   : SV_ERR_IO);
    }
  }
  REQUIRE_OK(ex_close(id) >= 0 ? SV_OK : SV_ERR_IO);
}

int main(void)
{
  sv_log_set_level(SV_LOG_ERROR);
  const char *path = "test_exodus.exo";
  write_file(path);

  sv_dataset *ds = NULL;
  REQUIRE_OK(sv_dataset_open(path, NULL, &ds));
  CHECK(!strcmp(sv_dataset_kind(ds), "exo") && sv_dataset_steps(ds) == 3 && sv_dataset_time(ds, 1) == 0.5 &&
            sv_dataset_time(ds, 2) == 1.5,
        "kind %s, %d steps, times %g %g", sv_dataset_kind(ds), sv_dataset_steps(ds), sv_dataset_time(ds, 1),
        sv_dataset_time(ds, 2));
  for (int step = 0; step < 3; step += 2) {
    sv_mesh *m = NULL;
    REQUIRE_OK(sv_dataset_read(ds, step, NULL, &m));
    int64_t count[4] = {0};
    for (int64_t c = 0; c < m->ncells; ++c)
      count[m->cell_types[c] == SV_TETRA ? 0 : m->cell_types[c] == SV_PYRAMID ? 1 : m->cell_types[c] == SV_WEDGE ? 2 : 3]++;
    CHECK(m->ncells == 15 && count[0] == 6 && count[1] == 6 && count[2] == 2 && count[3] == 1,
          "step %d: %lld cells: %lld tetra, %lld pyramids, %lld wedges, %lld hexahedra", step, (long long)m->ncells,
          (long long)count[0], (long long)count[1], (long long)count[2], (long long)count[3]);
    CHECK(m->skipped.lower_dimensional == 1 && m->skipped.quadratic == 6 && m->time == (step ? 1.5 : 0),
          "skipped %lld lower-dimensional, %lld quadratic; time %g", (long long)m->skipped.lower_dimensional,
          (long long)m->skipped.quadratic, m->time);
    sv_mesh_quality q;
    REQUIRE_OK(sv_mesh_quality_compute(m, 1.0, &q));
    int64_t inverted = 0;
    for (int k = 0; k < 4; ++k)
      inverted += q.inverted[k] + q.zero_volume[k];
    CHECK(inverted == 0 && fabs(q.volume - 4) < 1e-12 && q.nonmanifold_faces == 0,
          "step %d: %lld inverted or flat cells, volume %.15g (4 unit cubes)", step, (long long)inverted, q.volume);
    const sv_array *T = sv_mesh_find_array(m, "T", SV_POINT_DATA), *V = sv_mesh_find_array(m, "V", SV_POINT_DATA),
                   *pr = sv_mesh_find_array(m, "pressure", SV_CELL_DATA),
                   *obj = sv_mesh_find_array(m, "ObjectId", SV_CELL_DATA);
    CHECK(T && V && V->ncomp == 3 && pr && obj && !sv_mesh_find_array(m, "V_X", SV_POINT_DATA),
          "arrays T, V (3 components, from V_X, V_Y, V_Z), pressure, ObjectId");
    if (!T || !V || !pr || !obj) {
      sv_mesh_destroy(&m);
      continue;
    }
    double worst = 0;
    for (int64_t p = 0; p < m->npoints; ++p) {
      const double *x = &m->points[3 * p];
      worst = fmax(worst, fabs(sv_array_get(T, p, 0) - T_of(x, step)));
      worst = fmax(worst, fabs(sv_array_get(V, p, 0) - x[0]) + fabs(sv_array_get(V, p, 2) - x[2] * step));
    }
    CHECK(worst < 1e-12, "step %d: nodal values off their formulas by %g", step, worst);
    int ok = 1;
    for (int64_t c = 0; c < m->ncells; ++c) {
      const int block = (int)sv_array_get(obj, c, 0), type = m->cell_types[c];
      ok &= block == (type == SV_HEXAHEDRON ? 10 : type == SV_WEDGE ? 20 : type == SV_TETRA ? 30 : 40);
      const double p = sv_array_get(pr, c, 0);
      if (block == 10 || block == 20)
        ok &= p >= block + 100 * step && p <= block + 1 + 100 * step;
      else
        ok &= isnan(p);
    }
    CHECK(ok, "step %d: ObjectId the block ids; pressure on blocks 10 and 20, NaN elsewhere", step);
    sv_mesh_destroy(&m);
  }
  sv_dataset_destroy(&ds);

  /* only what is asked for (ObjectId too when named) */
  const char *want[1] = {"T"};
  sv_read_options o;
  sv_read_options_init(&o);
  o.arrays = want;
  o.narrays = 1;
  sv_mesh *m = NULL;
  REQUIRE_OK(sv_mesh_read(path, &o, &m));
  CHECK(m->narrays == 1 && sv_mesh_find_array(m, "T", SV_POINT_DATA), "%d arrays read when T is asked for", m->narrays);
  sv_mesh_destroy(&m);

  /* a truncated file: an error naming it, never a crash */
  FILE *in = fopen(path, "rb"), *out = fopen("truncated.exo", "wb");
  REQUIRE_OK(in && out ? SV_OK : SV_ERR_IO);
  char buf[1500];
  const size_t got = fread(buf, 1, sizeof buf, in);
  fwrite(buf, 1, got, out);
  fclose(in);
  fclose(out);
  const sv_status st = sv_mesh_read("truncated.exo", NULL, &m);
  CHECK(st != SV_OK && strstr(sv_last_error(), "truncated.exo"), "a truncated file: %s", sv_last_error());
  sv_mesh_destroy(&m);

  /* cut short in its records (a run stopped while writing): netCDF would read the rest as zeros */
  in = fopen(path, "rb");
  out = fopen("short.exo", "wb");
  REQUIRE_OK(in && out ? SV_OK : SV_ERR_IO);
  char all[1 << 16];
  const size_t whole = fread(all, 1, sizeof all, in);
  fwrite(all, 1, whole - 64, out);
  fclose(in);
  fclose(out);
  const sv_status sst = sv_mesh_read("short.exo", NULL, &m);
  CHECK(sst == SV_ERR_FORMAT && strstr(sv_last_error(), "short.exo") && strstr(sv_last_error(), "truncated"),
        "a file short of its last record: %s", sv_last_error());
  sv_mesh_destroy(&m);

  /* a netCDF-4 header claiming 10^8 nodes it never stored: refused before any allocation */
  int cpu4 = 8, io4 = 8;
  const int big = ex_create("claims.exo", EX_CLOBBER | EX_NETCDF4, &cpu4, &io4);
  REQUIRE_OK(big >= 0 && ex_put_init(big, "claims", 3, 100000000, 1, 1, 0, 0) >= 0 &&
                     ex_put_block(big, EX_ELEM_BLOCK, 1, "HEX8", 1, 8, 0, 0, 0) >= 0 && ex_close(big) >= 0
                 ? SV_OK
                 : SV_ERR_IO);
  const sv_status bst = sv_mesh_read("claims.exo", NULL, &m);
  CHECK(bst == SV_ERR_FORMAT && strstr(sv_last_error(), "claims.exo") && strstr(sv_last_error(), "more than the file"),
        "10^8 nodes in a small file: %s", sv_last_error());
  sv_mesh_destroy(&m);

  /* variables named blank or twice: a name of their place, the first of a name kept */
  const int nv = ex_create("names.exo", EX_CLOBBER, &cpu4, &io4);
  const double hx[8] = {0, 1, 1, 0, 0, 1, 1, 0}, hy[8] = {0, 0, 1, 1, 0, 0, 1, 1}, hz[8] = {0, 0, 0, 0, 1, 1, 1, 1};
  const int h8[8] = {1, 2, 3, 4, 5, 6, 7, 8};
  char *names[3] = {"", "a", "a"};
  REQUIRE_OK(nv >= 0 && ex_put_init(nv, "names", 3, 8, 1, 1, 0, 0) >= 0 && ex_put_coord(nv, hx, hy, hz) >= 0 &&
                     ex_put_block(nv, EX_ELEM_BLOCK, 1, "HEX8", 1, 8, 0, 0, 0) >= 0 &&
                     ex_put_conn(nv, EX_ELEM_BLOCK, 1, h8, NULL, NULL) >= 0 &&
                     ex_put_variable_param(nv, EX_NODAL, 3) >= 0 && ex_put_variable_names(nv, EX_NODAL, 3, names) >= 0 &&
                     ex_put_time(nv, 1, &hx[1]) >= 0 && ex_put_var(nv, 1, EX_NODAL, 1, 1, 8, hx) >= 0 &&
                     ex_put_var(nv, 1, EX_NODAL, 2, 1, 8, hy) >= 0 && ex_put_var(nv, 1, EX_NODAL, 3, 1, 8, hz) >= 0 &&
                     ex_close(nv) >= 0
                 ? SV_OK
                 : SV_ERR_IO);
  const sv_status nst = sv_mesh_read("names.exo", NULL, &m);
  const sv_array *first_a = nst == SV_OK ? sv_mesh_find_array(m, "a", SV_POINT_DATA) : NULL;
  CHECK(nst == SV_OK && sv_mesh_find_array(m, "nodal_1", SV_POINT_DATA) && first_a && m->narrays == 3 &&
            sv_array_get(first_a, 2, 0) == 1 && sv_array_get(first_a, 0, 0) == 0, /* the first 'a' (y), not z */
        "blank and repeated names: %s, %d arrays", nst == SV_OK ? "read" : sv_last_error(), nst == SV_OK ? m->narrays : 0);
  sv_mesh_destroy(&m);

  /* a .pvd naming an Exodus file of several steps: said, not its first step taken silently */
  FILE *pvd = fopen("steps.pvd", "w");
  REQUIRE_OK(pvd ? SV_OK : SV_ERR_IO);
  fprintf(pvd, "<VTKFile type=\"Collection\"><Collection><DataSet timestep=\"0\" file=\"%s\"/></Collection></VTKFile>\n",
          path);
  fclose(pvd);
  const sv_status pst = sv_dataset_open("steps.pvd", NULL, &ds);
  CHECK(pst == SV_ERR_UNSUPPORTED && strstr(sv_last_error(), "3 time steps"), "a .pvd of a 3-step Exodus file: %s",
        sv_last_error());
  sv_dataset_destroy(&ds);

  /* a 2D mesh: said so */
  int cpu = 8, io = 8;
  const int id = ex_create("flat.exo", EX_CLOBBER, &cpu, &io);
  const double x[4] = {0, 1, 1, 0}, y[4] = {0, 0, 1, 1};
  const int quad[4] = {1, 2, 3, 4};
  REQUIRE_OK(id >= 0 && ex_put_init(id, "flat", 2, 4, 1, 1, 0, 0) >= 0 && ex_put_coord(id, x, y, NULL) >= 0 &&
                     ex_put_block(id, EX_ELEM_BLOCK, 1, "QUAD4", 1, 4, 0, 0, 0) >= 0 &&
                     ex_put_conn(id, EX_ELEM_BLOCK, 1, quad, NULL, NULL) >= 0 && ex_close(id) >= 0
                 ? SV_OK
                 : SV_ERR_IO);
  const sv_status fst = sv_mesh_read("flat.exo", NULL, &m);
  CHECK(fst == SV_ERR_UNSUPPORTED && strstr(sv_last_error(), "flat.exo") && strstr(sv_last_error(), "2-dimensional"),
        "a 2D mesh: %s", sv_last_error());
  remove(path);
  remove("truncated.exo");
  remove("short.exo");
  remove("claims.exo");
  remove("names.exo");
  remove("steps.pvd");
  remove("flat.exo");
  TEST_END();
}
