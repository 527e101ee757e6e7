/* In situ (supervox/insitu.h) at any rank count: a simulation's pieces render the picture one
 * process renders of the whole mesh; a new step gathers through the map and a changed mesh, given
 * again or moved in place, is mapped anew; numbering from 1 draws what numbering from 0 does;
 * every failure (a control file, a mesh, a field the control file names and the simulation
 * never gave) comes back to the caller as a status and a message on every rank. */
#include "supervox/gen.h"
#include "supervox/image.h"
#include "supervox/insitu.h"
#include "supervox/partition.h"

#include "test_mpi_util.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static char dir[256];

static void write_file(const char *name, const char *text)
{
  if (rank == 0) {
    char path[512];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    if (f) {
      fputs(text, f);
      fclose(f);
    }
  }
  MPI_Barrier(MPI_COMM_WORLD);
}

static const char *path_of(const char *name)
{
  static char buf[4][512];
  static int next;
  char *b = buf[next++ % 4];
  snprintf(b, 512, "%s/%s", dir, name);
  return b;
}

/* Largest channel difference of two images (2: unreadable or other sizes); rank 0's answer. */
static double image_diff(const char *a, const char *b)
{
  double worst = 2;
  if (rank == 0) {
    int w1, h1, c1, w2, h2, c2;
    float *p1 = NULL, *p2 = NULL;
    if (sv_image_read(a, &w1, &h1, &c1, &p1) == SV_OK && sv_image_read(b, &w2, &h2, &c2, &p2) == SV_OK && w1 == w2 &&
        h1 == h2 && c1 == c2) {
      worst = 0;
      for (int64_t i = 0; i < (int64_t)w1 * h1 * c1; ++i)
        worst = fmax(worst, fabs((double)p1[i] - p2[i]));
    }
    free(p1);
    free(p2);
  }
  MPI_Bcast(&worst, 1, MPI_DOUBLE, 0, MPI_COMM_WORLD);
  return worst;
}

/* Largest channel value of an image (how bright it is). */
static double image_max(const char *a)
{
  double top = -1;
  if (rank == 0) {
    int w, h, c;
    float *p = NULL;
    if (sv_image_read(a, &w, &h, &c, &p) == SV_OK)
      for (int64_t i = 0; i < (int64_t)w * h * c; ++i)
        top = fmax(top, p[i]);
    free(p);
  }
  MPI_Bcast(&top, 1, MPI_DOUBLE, 0, MPI_COMM_WORLD);
  return top;
}

static int exists(const char *p)
{
  int e = rank == 0 ? access(p, F_OK) == 0 : 0;
  MPI_Bcast(&e, 1, MPI_INT, 0, MPI_COMM_WORLD);
  return e;
}

/* This rank's piece of the generated box (the whole of it alone). */
static sv_mesh *piece_of(int64_t cells, MPI_Comm comm)
{
  int r = 0, n = 1;
  if (comm != MPI_COMM_NULL) {
    MPI_Comm_rank(comm, &r);
    MPI_Comm_size(comm, &n);
  }
  sv_gen_options o;
  sv_gen_options_init(&o);
  o.cells = cells;
  sv_mesh *m = NULL;
  REQUIRE_OK(sv_gen_mesh(&o, 0, &m));
  if (n == 1)
    return m;
  int32_t *owner = malloc(sizeof *owner * (size_t)m->ncells);
  REQUIRE_OK(sv_partition_cells(m, n, SV_PARTITION_METIS, owner));
  sv_mesh *p = NULL;
  REQUIRE_OK(sv_partition_piece(m, owner, r, n, 1, &p));
  free(owner);
  sv_mesh_destroy(&m);
  return p;
}

static sv_status give_mesh(sv_insitu *ctx, const sv_mesh *m)
{
  const sv_array *g = sv_mesh_find_array(m, "vtkGhostType", SV_CELL_DATA);
  return sv_insitu_mesh(ctx, m->npoints, m->points, m->ncells, m->cell_offsets, m->cell_conn, m->cell_types,
                        g ? g->data : NULL, m->global_point_ids, 0);
}

static const double *smooth_of(const sv_mesh *m)
{
  return sv_mesh_find_array(m, "smooth", SV_POINT_DATA)->data;
}

/* The status and message every rank returned agree (a collective's failure is everyone's). */
static void check_agreed(sv_status st, const char *needle, const char *what)
{
  int codes[2] = {(int)st, -(int)st};
  MPI_Allreduce(MPI_IN_PLACE, codes, 2, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  CHECK(st != SV_OK && codes[0] == -codes[1], "%s: status %d, not the same failure on every rank", what, (int)st);
  CHECK(strstr(sv_last_error(), needle) != NULL, "%s: the message '%s' does not say '%s'", what, sv_last_error(), needle);
}

#define CONTROL                                                                                                        \
  "{ \"defaults\": { \"size\": [72, 56], \"range\": [-1, 1], \"opacity\": \"-1:0.1,1:0.9\", \"azimuth\": 35 },"    \
  "  \"datasets\": [ { \"field\": \"smooth\", \"resolution\": 40, \"every\": %d,"                                    \
  "    \"images\": [ { \"output\": \"%s.png\" }, { \"output\": \"%s.vdb\" } ] } ] }"

static void write_control(const char *name, int every, const char *stem)
{
  char text[1024];
  snprintf(text, sizeof text, CONTROL, every, stem, stem);
  write_file(name, text);
}

/* One step of a fresh context over comm on mesh m (its smooth field): the reference picture. */
static void fresh_picture(MPI_Comm comm, const sv_mesh *m, const char *control, int64_t step)
{
  sv_insitu *ctx = NULL;
  REQUIRE_OK(sv_insitu_init(comm, control, &ctx));
  REQUIRE_OK(give_mesh(ctx, m));
  REQUIRE_OK(sv_insitu_field(ctx, "smooth", smooth_of(m), 1, SV_POINT_DATA));
  REQUIRE_OK(sv_insitu_execute(ctx, step, 0));
  sv_insitu_finalize(&ctx);
}

static void test_steps(void)
{
  /* the reference: one process, the whole mesh */
  write_control("alone.json", 1, "alone");
  if (rank == 0) {
    sv_mesh *whole = piece_of(6000, MPI_COMM_NULL);
    fresh_picture(MPI_COMM_NULL, whole, path_of("alone.json"), 0);
    sv_mesh_destroy(&whole);
  }
  MPI_Barrier(MPI_COMM_WORLD);

  write_control("run.json", 1, "run");
  sv_mesh *m = piece_of(6000, MPI_COMM_WORLD);
  double *values = (double *)smooth_of(m);
  sv_insitu *ctx = NULL;
  REQUIRE_OK(sv_insitu_init(MPI_COMM_WORLD, path_of("run.json"), &ctx));
  REQUIRE_OK(give_mesh(ctx, m));
  REQUIRE_OK(sv_insitu_field(ctx, "smooth", values, 1, SV_POINT_DATA));
  sv_insitu_stats s;
  REQUIRE_OK(sv_insitu_execute(ctx, 0, 0));
  sv_insitu_last(ctx, &s);
  CHECK(s.datasets == 1 && s.images == 2 && s.remapped == 1, "step 0: %d datasets, %d images, remapped %d", s.datasets,
        s.images, s.remapped);
  CHECK(s.bytes > 0 && s.total > 0, "step 0: %zu bytes held, %g s", s.bytes, s.total);
  const double d0 = image_diff(path_of("run_t0000.png"), path_of("alone_t0000.png"));
  CHECK(d0 <= 1.0 / 255 + 1e-6, "%d ranks against one process: max difference %g", size, d0);
  CHECK(image_max(path_of("run_t0000.png")) > 0.2, "step 0 is dark");
  CHECK(exists(path_of("run_t0000.vdb")), "no .vdb written");

  /* a new step: the same cells, other values (in place, given again): a gather through the map */
  for (int64_t i = 0; i < m->npoints; ++i)
    values[i] = -values[i];
  REQUIRE_OK(sv_insitu_field(ctx, "smooth", values, 1, SV_POINT_DATA));
  REQUIRE_OK(sv_insitu_execute(ctx, 1, 0.1));
  sv_insitu_last(ctx, &s);
  CHECK(s.images == 2 && s.remapped == 0, "step 1: %d images, remapped %d (the same cells)", s.images, s.remapped);
  CHECK(image_diff(path_of("run_t0001.png"), path_of("run_t0000.png")) > 0.05, "step 1's values drew step 0's picture");

  /* the mesh moved in place (as a deforming simulation's does): detected, mapped anew */
  for (int64_t i = 0; i < 3 * m->npoints; ++i)
    m->points[i] = 0.5 + 0.9 * (m->points[i] - 0.5);
  REQUIRE_OK(sv_insitu_execute(ctx, 2, 0.2));
  sv_insitu_last(ctx, &s);
  CHECK(s.remapped == 1, "step 2: points moved in place, remapped %d", s.remapped);
  write_control("moved.json", 1, "moved");
  if (rank == 0) { /* one process, the whole moved mesh with the negated field */
    sv_mesh *whole = piece_of(6000, MPI_COMM_NULL);
    double *w = (double *)smooth_of(whole);
    for (int64_t i = 0; i < whole->npoints; ++i)
      w[i] = -w[i];
    for (int64_t i = 0; i < 3 * whole->npoints; ++i)
      whole->points[i] = 0.5 + 0.9 * (whole->points[i] - 0.5);
    fresh_picture(MPI_COMM_NULL, whole, path_of("moved.json"), 2);
    sv_mesh_destroy(&whole);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  const double d2 = image_diff(path_of("run_t0002.png"), path_of("moved_t0002.png"));
  CHECK(d2 <= 1.0 / 255 + 1e-6, "the moved mesh against a fresh run of it: max difference %g", d2);

  /* another mesh given (a refinement): mapped anew, drawn as a fresh run draws it */
  sv_mesh *finer = piece_of(12000, MPI_COMM_WORLD);
  REQUIRE_OK(give_mesh(ctx, finer));
  REQUIRE_OK(sv_insitu_field(ctx, "smooth", smooth_of(finer), 1, SV_POINT_DATA));
  REQUIRE_OK(sv_insitu_execute(ctx, 3, 0.3));
  sv_insitu_last(ctx, &s);
  CHECK(s.remapped == 1, "step 3: another mesh, remapped %d", s.remapped);
  write_control("finer.json", 1, "finer");
  fresh_picture(MPI_COMM_WORLD, finer, path_of("finer.json"), 3);
  const double d3 = image_diff(path_of("run_t0003.png"), path_of("finer_t0003.png"));
  CHECK(d3 <= 1.0 / 255 + 1e-6, "the new mesh against a fresh run of it: max difference %g", d3);
  sv_insitu_finalize(&ctx);
  CHECK(ctx == NULL, "finalize leaves the handle set");

  /* numbering from 1 (Fortran's) draws the same picture: the offsets and connectivity copied */
  int64_t *off1 = malloc(sizeof *off1 * (size_t)(finer->ncells + 1));
  int64_t *conn1 = malloc(sizeof *conn1 * (size_t)finer->cell_offsets[finer->ncells]);
  for (int64_t c = 0; c <= finer->ncells; ++c)
    off1[c] = finer->cell_offsets[c] + 1;
  for (int64_t i = 0; i < finer->cell_offsets[finer->ncells]; ++i)
    conn1[i] = finer->cell_conn[i] + 1;
  write_control("base1.json", 1, "base1");
  REQUIRE_OK(sv_insitu_init(MPI_COMM_WORLD, path_of("base1.json"), &ctx));
  const sv_array *g = sv_mesh_find_array(finer, "vtkGhostType", SV_CELL_DATA);
  REQUIRE_OK(sv_insitu_mesh(ctx, finer->npoints, finer->points, finer->ncells, off1, conn1, finer->cell_types,
                            g ? g->data : NULL, finer->global_point_ids, 1));
  free(off1); /* copied: the caller's may go */
  free(conn1);
  REQUIRE_OK(sv_insitu_field(ctx, "smooth", smooth_of(finer), 1, SV_POINT_DATA));
  REQUIRE_OK(sv_insitu_execute(ctx, 3, 0.3));
  CHECK(image_diff(path_of("base1_t0003.png"), path_of("finer_t0003.png")) == 0, "numbered from 1: another picture");
  sv_insitu_finalize(&ctx);

  /* every 2 steps: nothing at step 1 */
  write_control("every.json", 2, "every");
  REQUIRE_OK(sv_insitu_init(MPI_COMM_WORLD, path_of("every.json"), &ctx));
  REQUIRE_OK(give_mesh(ctx, finer));
  REQUIRE_OK(sv_insitu_field(ctx, "smooth", smooth_of(finer), 1, SV_POINT_DATA));
  REQUIRE_OK(sv_insitu_execute(ctx, 1, 0));
  sv_insitu_last(ctx, &s);
  CHECK(s.datasets == 0 && !exists(path_of("every_t0001.png")), "every 2: step 1 made %d datasets", s.datasets);
  REQUIRE_OK(sv_insitu_execute(ctx, 2, 0));
  CHECK(exists(path_of("every_t0002.png")), "every 2: step 2 made nothing");
  sv_insitu_finalize(&ctx);
  sv_mesh_destroy(&finer);
  sv_mesh_destroy(&m);
}

static void test_errors(void)
{
  sv_mesh *m = piece_of(3000, MPI_COMM_WORLD);
  sv_insitu *ctx = NULL;
  /* a field the control file names that the simulation never gave: every rank told, nothing lost */
  write_file("other.json", "{\"datasets\": [{\"field\": \"pressure\", \"resolution\": 16,"
                           " \"images\": [{\"output\": \"other.png\"}]}]}");
  REQUIRE_OK(sv_insitu_init(MPI_COMM_WORLD, path_of("other.json"), &ctx));
  REQUIRE_OK(give_mesh(ctx, m));
  REQUIRE_OK(sv_insitu_field(ctx, "smooth", smooth_of(m), 1, SV_POINT_DATA));
  check_agreed(sv_insitu_execute(ctx, 0, 0), "pressure", "a field never given");
  REQUIRE_OK(sv_insitu_field(ctx, "pressure", smooth_of(m), 1, SV_POINT_DATA)); /* then given: it works */
  sv_status st = sv_insitu_execute(ctx, 1, 0);
  CHECK(st == SV_OK && exists(path_of("other_t0001.png")), "the field given later: %s", sv_last_error());
  /* bad calls: a status and a message, no crash */
  CHECK(sv_insitu_field(ctx, "x", smooth_of(m), 0, SV_POINT_DATA) == SV_ERR_ARG, "0 components taken");
  CHECK(sv_insitu_field(ctx, "vtkGhostType", smooth_of(m), 1, SV_CELL_DATA) == SV_ERR_ARG, "VTK's name taken");
  CHECK(sv_insitu_mesh(ctx, m->npoints, NULL, m->ncells, m->cell_offsets, m->cell_conn, m->cell_types, NULL, NULL, 0) ==
            SV_ERR_ARG,
        "no points taken");
  CHECK(sv_insitu_mesh(ctx, m->npoints, m->points, m->ncells, m->cell_offsets, m->cell_conn, m->cell_types, NULL, NULL,
                       1) == SV_ERR_ARG,
        "offsets from 0 taken as numbered from 1");
  int64_t *bad = malloc(sizeof *bad * (size_t)m->cell_offsets[m->ncells]);
  memcpy(bad, m->cell_conn, sizeof *bad * (size_t)m->cell_offsets[m->ncells]);
  bad[5] = m->npoints + 7;
  st = sv_insitu_mesh(ctx, m->npoints, m->points, m->ncells, m->cell_offsets, bad, m->cell_types, NULL, NULL, 0);
  CHECK(st != SV_OK && strstr(sv_last_error(), "in situ mesh"), "a node beyond the points: %s", sv_last_error());
  free(bad);
  /* the calls that are not collective keep their first failure for the next execute, on every rank */
  check_agreed(sv_insitu_execute(ctx, 2, 0), "0 components", "the execute after the refused calls");
  check_agreed(sv_insitu_execute(ctx, 3, 0), "no mesh", "an execute after a refused mesh");
  sv_insitu_finalize(&ctx);

  /* a failure on the last rank alone reaches every rank, with that rank's message */
  REQUIRE_OK(sv_insitu_init(MPI_COMM_WORLD, path_of("other.json"), &ctx));
  REQUIRE_OK(give_mesh(ctx, m));
  st = sv_insitu_field(ctx, "pressure", smooth_of(m), rank == size - 1 ? 10 : 1, SV_POINT_DATA);
  CHECK((st == SV_OK) == (rank != size - 1), "rank %d: a field of 10 components: %d", rank, (int)st);
  char said[64];
  snprintf(said, sizeof said, "10 components");
  check_agreed(sv_insitu_execute(ctx, 0, 0), said, "a failure on the last rank alone");
  if (size > 1) {
    snprintf(said, sizeof said, "rank %d", size - 1);
    CHECK(strstr(sv_last_error(), said) != NULL, "the message '%s' does not name %s", sv_last_error(), said);
  }
  if (size > 1) /* the ranks at different steps: refused on every rank, not a hang */
    check_agreed(sv_insitu_execute(ctx, rank, 0), "different steps", "ranks at different steps");
  REQUIRE_OK(sv_insitu_field(ctx, "pressure", smooth_of(m), 1, SV_POINT_DATA)); /* said once: then it works */
  st = sv_insitu_execute(ctx, 1, 0);
  CHECK(st == SV_OK, "after the failure was said, the field given right: %s", sv_last_error());
  /* a name given as point and as cell data in one step is one the control file cannot mean */
  REQUIRE_OK(sv_insitu_field(ctx, "pressure", smooth_of(m), 1, SV_POINT_DATA));
  st = sv_insitu_field(ctx, "pressure", smooth_of(m), 1, SV_CELL_DATA);
  CHECK(st == SV_ERR_ARG && strstr(sv_last_error(), "point data too"), "a name of two associations: %s",
        sv_last_error());
  sv_insitu_finalize(&ctx);
  /* a NaN coordinate is refused by name, as the readers refuse it */
  REQUIRE_OK(sv_insitu_init(MPI_COMM_WORLD, path_of("other.json"), &ctx));
  const double saved = m->points[4];
  m->points[4] = NAN;
  st = give_mesh(ctx, m);
  m->points[4] = saved;
  CHECK(st == SV_ERR_RANGE && strstr(sv_last_error(), "point 1 has a non-finite coordinate"), "a NaN point: %s",
        sv_last_error());
  sv_insitu_finalize(&ctx);
  CHECK(sv_insitu_execute(NULL, 0, 0) == SV_ERR_ARG, "a NULL context taken");

  /* control files: each refused at init on every rank, saying where and what */
  static const struct {
    const char *text, *needle;
  } bad_controls[] = {
      {"{\"datasets\": [{\"field\": \"smooth\", \"images\": [{\"output\": \"a.png\", \"colormapp\": \"viridis\"}]}]}",
       "did you mean \"colormap\""},
      {"{\"datasets\": [{\"field\": \"smooth\", \"frames\": 3, \"images\": [{\"output\": \"a.png\"}]}]}",
       "in situ does not take"},
      {"{\"datasets\": [{\"field\": \"smooth\", \"images\": [{\"output\": \"a.png\", \"resolution\": 9}]}]}",
       "give it in the dataset"},
      {"{\"datasets\": [{\"field\": \"smooth\", \"images\": [{\"output\": \"no/such/dir/a.png\"}]}]}", "cannot write"},
      {"{\"datasets\": [{\"field\": \"smooth\", \"images\": [{\"output\": \"a.mp4\"}]}]}", "not movies"},
      {"{\"datasets\": [{\"field\": \"smooth\", \"images\": [{\"output\": \"a.png\", \"size\": \"0x9\"}]}]}", "--size"},
      {"{\"datasets\": [{\"images\": [{\"output\": \"a.png\"}]}]}", "no \"field\""},
      {"{\"datasets\": []}", "\"datasets\" must be"},
      {"{\"datasets\": [{\"field\": \"smooth\", \"images\": [{\"output\": \"a.png\"}]}],\n \"extra\": 1}", "\"extra\""},
      {"{\"datasets\": [\n{\"field\": \"smooth\",, }]}", "line 2"},
      {"[1, 2]", "must be objects"},
      {"{\"datasets\": [{\"field\": \"smooth\", \"images\": [{\"output\": \"a.png\", \"size\": true}]}]}",
       "takes a value"},
      {"{\"datasets\": [{\"field\": \"smooth\", \"images\": [{\"output\": \"a.png\", \"shade\": \"yes\"}]}]}",
       "is a flag"},
  };
  for (size_t i = 0; i < sizeof bad_controls / sizeof bad_controls[0]; ++i) {
    write_file("bad.json", bad_controls[i].text);
    char what[64];
    snprintf(what, sizeof what, "bad control file %zu", i);
    check_agreed(sv_insitu_init(MPI_COMM_WORLD, path_of("bad.json"), &ctx), bad_controls[i].needle, what);
    CHECK(ctx == NULL, "%s: a context made", what);
    CHECK(strstr(sv_last_error(), "bad.json") != NULL, "%s: the message '%s' names no file", what, sv_last_error());
  }
  check_agreed(sv_insitu_init(MPI_COMM_WORLD, path_of("none.json"), &ctx), "none.json", "a missing control file");
  sv_mesh_destroy(&m);
}

int main(int argc, char **argv)
{
  mpi_test_start(&argc, &argv);
  if (rank == 0) {
    snprintf(dir, sizeof dir, "/tmp/sv_insitu_XXXXXX");
    if (!mkdtemp(dir))
      dir[0] = '\0';
  }
  MPI_Bcast(dir, sizeof dir, MPI_CHAR, 0, MPI_COMM_WORLD);
  if (!dir[0]) {
    fprintf(stderr, "no temporary folder\n");
    MPI_Abort(MPI_COMM_WORLD, 1);
  }
  test_steps();
  test_errors();
  MPI_Barrier(MPI_COMM_WORLD);
  if (rank == 0 && test_failures == 0) {
    char cmd[512];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0)
      fprintf(stderr, "could not remove %s\n", dir);
  } else if (rank == 0) {
    fprintf(stderr, "files kept in %s\n", dir);
  }
  return mpi_test_end();
}
