/* heat: an explicit finite-element heat solver on a generated hybrid mesh, MPI-parallel over
 * METIS pieces with one layer of overlap, that renders while it runs through supervox's in situ
 * API (supervox/insitu.h): the example of docs/insitu.md.
 *
 *   mpirun -np 2 build/tools/heat/heat --cells 100000 --steps 50 --control vis.json -o out
 *
 * The temperature T starts as two warm blobs in the unit box (insulated walls) and diffuses:
 * dT/dt = kappa lap T, linear elements with a lumped mass, explicit Euler steps at 0.9 of the
 * stability bound. --vtu-every N also writes every Nth step as a .pvtu (sv_insitu_write: each rank its piece), so
 * the post hoc path (write, then `supervox render`) can be timed and compared. */
#include "heat.h"

#include "supervox/gen.h"
#include "supervox/insitu.h"
#include "supervox/io.h"
#include "supervox/log.h"
#include "supervox/partition.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct heat_args {
  long long cells;
  int steps, vtu_every, json, trace;
  double kappa;
  const char *control, *out, *shape;
} heat_args;

static int usage(int rank, const char *why)
{
  if (rank == 0)
    fprintf(stderr,
            "heat: %s\nusage: heat [--cells N] [--steps S] [--control CONTROL.json] [-o DIR] [--vtu-every N] "
            "[--kappa K] [--shape box|shell|fault] [--json] [--trace]\n",
            why);
  return 2;
}

static int parse(int argc, char **argv, int rank, heat_args *a)
{
  *a = (heat_args){100000, 20, 0, 0, 0, 1.0, NULL, ".", "box"};
  for (int i = 1; i < argc; ++i) {
    const char *k = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
    char *end = NULL;
    if (!strcmp(k, "--json") || !strcmp(k, "--trace")) { /* --trace: each execute's stages on stderr */
      *(k[2] == 'j' ? &a->json : &a->trace) = 1;
      continue;
    }
    if (!v)
      return usage(rank, "an option without its value");
    ++i;
    if (!strcmp(k, "--cells"))
      a->cells = strtoll(v, &end, 10);
    else if (!strcmp(k, "--steps"))
      a->steps = (int)strtol(v, &end, 10);
    else if (!strcmp(k, "--vtu-every"))
      a->vtu_every = (int)strtol(v, &end, 10);
    else if (!strcmp(k, "--kappa"))
      a->kappa = strtod(v, &end);
    else if (!strcmp(k, "--control"))
      a->control = v;
    else if (!strcmp(k, "-o"))
      a->out = v;
    else if (!strcmp(k, "--shape"))
      a->shape = v;
    else
      return usage(rank, "unknown option");
    if (end && *end)
      return usage(rank, "a number expected");
  }
  if (a->cells < 10 || a->cells > 2000000000LL || a->steps < 0 || a->vtu_every < 0 || !(a->kappa > 0))
    return usage(rank, "--cells in 10..2e9, --steps and --vtu-every >= 0, --kappa > 0");
  return 0;
}

static double median(double *x, int n)
{
  if (n == 0)
    return 0;
  for (int i = 1; i < n; ++i) /* insertion sort: a few hundred steps */
    for (int j = i; j > 0 && x[j - 1] > x[j]; --j) {
      const double t = x[j];
      x[j] = x[j - 1];
      x[j - 1] = t;
    }
  return n % 2 ? x[n / 2] : 0.5 * (x[n / 2 - 1] + x[n / 2]);
}

/* This rank's piece of the generated mesh with a point array T (the solver's unknowns) and the
 * ghost flags alone. */
static sv_status make_piece(const heat_args *a, int rank, int size, sv_mesh **out, double **T)
{
  sv_gen_options go;
  sv_gen_options_init(&go);
  go.cells = a->cells;
  SV_CALL(sv_gen_shape_parse(a->shape, &go.shape));
  sv_mesh *m = NULL;
  SV_CALL(sv_gen_mesh(&go, 0, &m));
  double scale = 1, centre[3] = {0.5, 0.5, 0.5};
  if (go.shape != SV_GEN_BOX) { /* blobs placed in the shape's own bounds */
    double b[6];
    sv_mesh_bounds(m, b);
    scale = b[1] - b[0];
    for (int k = 0; k < 3; ++k)
      centre[k] = 0.5 * (b[2 * k] + b[2 * k + 1]);
  }
  sv_mesh *piece = m;
  sv_status st = SV_OK;
  if (size > 1) { /* every rank cuts the same mesh the same way (METIS is deterministic) */
    int32_t *owner = malloc(sizeof *owner * (size_t)m->ncells);
    st = owner ? sv_partition_cells(m, size, SV_PARTITION_METIS, owner) : sv_error(SV_ERR_NOMEM, "heat: out of memory");
    if (st == SV_OK)
      st = sv_partition_piece(m, owner, rank, size, 1, &piece);
    free(owner);
    sv_mesh_destroy(&m);
    SV_CALL(st);
  }
  for (int i = piece->narrays - 1; i >= 0; --i) { /* the generator's fields are not the solver's */
    const sv_array *arr = piece->arrays[i];
    if (strcmp(arr->name, "vtkGhostType"))
      sv_mesh_remove_array(piece, arr->name, arr->assoc);
  }
  sv_array *t = NULL;
  st = sv_mesh_add_array(piece, "T", SV_POINT_DATA, SV_FLOAT64, 1, &t);
  if (st != SV_OK) {
    sv_mesh_destroy(&piece);
    return st;
  }
  double *u = t->data;
  for (int64_t i = 0; i < piece->npoints; ++i) { /* two warm blobs */
    const double *x = piece->points + 3 * i;
    double d1 = 0, d2 = 0;
    const double c1[3] = {-0.15, 0, 0.1}, c2[3] = {0.2, 0.1, -0.15};
    for (int k = 0; k < 3; ++k) {
      const double y = (x[k] - centre[k]) / scale;
      d1 += (y - c1[k]) * (y - c1[k]);
      d2 += (y - c2[k]) * (y - c2[k]);
    }
    u[i] = exp(-d1 / (2 * 0.1 * 0.1)) + 0.6 * exp(-d2 / (2 * 0.08 * 0.08));
  }
  *out = piece;
  *T = u;
  return SV_OK;
}

int main(int argc, char **argv)
{
  MPI_Init(&argc, &argv);
  int rank, size;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  heat_args a;
  if (parse(argc, argv, rank, &a)) {
    MPI_Finalize();
    return 2;
  }
  if (size > 64) {
    MPI_Finalize();
    return usage(rank, "at most 64 ranks");
  }
  sv_mesh *piece = NULL;
  double *u = NULL;
  heat_fe fe;
  heat_halo halo;
  memset(&fe, 0, sizeof fe);
  memset(&halo, 0, sizeof halo);
  sv_insitu *vis = NULL;
  sv_status st = make_piece(&a, rank, size, &piece, &u);
  uint8_t *needs = NULL; /* the points only overlap cells use: their values come from other ranks */
  if (st == SV_OK && size > 1) {
    const sv_array *pg = sv_mesh_find_array(piece, "vtkGhostType", SV_POINT_DATA);
    needs = calloc((size_t)piece->npoints + 1, 1);
    for (int64_t i = 0; needs && pg && i < piece->npoints; ++i)
      needs[i] = (((const uint8_t *)pg->data)[i] & SV_GHOST_DUPLICATE_POINT) != 0;
    st = needs ? heat_halo_setup(MPI_COMM_WORLD, piece, needs, &halo) : sv_error(SV_ERR_NOMEM, "heat: out of memory");
  }
  if (st == SV_OK)
    st = heat_fe_setup(piece, needs, &fe);
  free(needs);
  int ok = st == SV_OK;
  MPI_Allreduce(MPI_IN_PLACE, &ok, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
  if (!ok) {
    fprintf(stderr, "heat: rank %d: %s\n", rank, st == SV_OK ? "another rank failed" : sv_last_error());
    MPI_Finalize();
    return 1;
  }
  double dt = 0.9 * fe.dt_max;
  MPI_Allreduce(MPI_IN_PLACE, &dt, 1, MPI_DOUBLE, MPI_MIN, MPI_COMM_WORLD);
  dt /= a.kappa;
  if (a.control) { /* supervox beside the solver: a failure is reported, the solver goes on */
    st = sv_insitu_init_in(MPI_COMM_WORLD, a.control, a.out, &vis); /* collective: the same answer on every rank */
    if (st != SV_OK && rank == 0)
      fprintf(stderr, "heat: in situ: %s (running without it)\n", sv_last_error());
    if (st == SV_OK) {
      const sv_array *cg = sv_mesh_find_array(piece, "vtkGhostType", SV_CELL_DATA);
      st = sv_insitu_mesh(vis, piece->npoints, piece->points, piece->ncells, piece->cell_offsets, piece->cell_conn,
                          piece->cell_types, cg ? cg->data : NULL, piece->global_point_ids, 0);
      if (st != SV_OK) /* this rank's alone */
        fprintf(stderr, "heat: rank %d: in situ: %s (running without it)\n", rank, sv_last_error());
      int ok = st == SV_OK; /* every rank goes on with in situ, or none does: its executes are collective */
      MPI_Allreduce(MPI_IN_PLACE, &ok, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
      if (!ok)
        sv_insitu_finalize(&vis);
    }
  }
  /* per execute after the first (which maps the cells): total, volume, gather, surfaces, cast, composite, write */
  enum { STAGES = 7 };
  double *solve = calloc((size_t)a.steps + 1, sizeof *solve), *vis_t = calloc(STAGES * ((size_t)a.steps + 1), sizeof *vis_t);
  double vtu_seconds = 0, vis_first = 0;
  int executed = 0, failures = 0, written = 0;
  size_t vis_bytes = 0;
  const double t_start = sv_time_now();
  for (int step = 0; step <= a.steps && solve && vis_t; ++step) {
    if (step > 0) {
      const double t = sv_time_now();
      heat_fe_step(&fe, a.kappa, dt, u);
      st = heat_halo_exchange(&halo, u);
      solve[step - 1] = sv_time_now() - t;
      if (st != SV_OK) {
        fprintf(stderr, "heat: rank %d: %s\n", rank, sv_last_error());
        MPI_Abort(MPI_COMM_WORLD, 1); /* the solver's own failure: the example's choice */
      }
    }
    if (vis) {
      sv_insitu_stats s;
      sv_insitu_field(vis, "T", u, 1, SV_POINT_DATA); /* a failure here comes back from the execute, on every rank */
      st = sv_insitu_execute(vis, step, step * dt);
      sv_insitu_last(vis, &s);
      if (st != SV_OK) {
        ++failures;
        if (rank == 0)
          fprintf(stderr, "heat: %s\n", sv_last_error()); /* it names the step */
      } else if (s.datasets) {
        if (a.trace && rank == 0)
          fprintf(stderr, "heat: step %d: in situ %.4f s: volume %.4f (gather %.4f), surfaces %.4f, cast %.4f, "
                  "composite %.4f, write %.4f%s\n", step, s.total, s.volume, s.gather, s.surfaces, s.cast, s.composite,
                  s.write, s.remapped ? " (cells mapped)" : "");
        if (executed++ == 0) {
          vis_first = s.total;
        } else {
          const double stage[STAGES] = {s.total, s.volume, s.gather, s.surfaces, s.cast, s.composite, s.write};
          for (int k = 0; k < STAGES; ++k)
            vis_t[k * (a.steps + 1) + executed - 2] = stage[k];
        }
        vis_bytes = s.bytes;
      }
    }
    if (vis && a.vtu_every && step % a.vtu_every == 0) { /* for the post hoc path */
      char path[4096];
      snprintf(path, sizeof path, "%s/heat_t%04d.pvtu", a.out, step);
      const double t = sv_time_now();
      st = sv_insitu_write(vis, path);
      vtu_seconds += sv_time_now() - t;
      if (st != SV_OK && rank == 0)
        fprintf(stderr, "heat: step %d: %s\n", step, sv_last_error());
      written += st == SV_OK;
    }
  }
  const double wall = sv_time_now() - t_start;
  /* medians on each rank, then the slowest rank's: it sets the pace */
  double m[2 + STAGES] = {median(solve, a.steps), vis_first};
  for (int k = 0; k < STAGES; ++k)
    m[2 + k] = median(vis_t + k * (a.steps + 1), executed > 1 ? executed - 1 : 0);
  MPI_Allreduce(MPI_IN_PLACE, m, 2 + STAGES, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  double bytes = (double)vis_bytes;
  MPI_Allreduce(MPI_IN_PLACE, &bytes, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  int64_t cells = 0, own = piece->ncells;
  const sv_array *cg = sv_mesh_find_array(piece, "vtkGhostType", SV_CELL_DATA);
  for (int64_t c = 0; cg && c < piece->ncells; ++c)
    own -= (((const uint8_t *)cg->data)[c] & SV_GHOST_DUPLICATE_CELL) != 0;
  MPI_Allreduce(&own, &cells, 1, MPI_INT64_T, MPI_SUM, MPI_COMM_WORLD);
  if (rank == 0 && a.json)
    printf("{\"ranks\": %d, \"cells\": %lld, \"steps\": %d, \"dt\": %.6g, \"solver_step\": %.6g, \"insitu_executes\": %d, "
           "\"insitu_first\": %.6g, \"insitu_step\": %.6g, \"insitu_volume\": %.6g, \"insitu_gather\": %.6g, "
           "\"insitu_surfaces\": %.6g, \"insitu_cast\": %.6g, \"insitu_composite\": %.6g, \"insitu_write\": %.6g, "
           "\"insitu_bytes\": %.0f, \"insitu_failures\": %d, \"vtu_written\": %d, \"vtu_seconds\": %.6g, \"wall\": %.6g}\n",
           size, (long long)cells, a.steps, dt, m[0], executed, m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8], bytes,
           failures, written, vtu_seconds, wall);
  else if (rank == 0)
    printf("heat: %lld cells on %d rank(s), %d steps of %.3g: solver %.4f s a step; in situ %d time(s), %.4f s each "
           "after the first's %.4f (%.0f MB held)%s%s\n",
           (long long)cells, size, a.steps, dt, m[0], executed, m[2], m[1], bytes / 1e6, failures ? "; in situ failed" : "",
           written ? "; steps written as .pvtu" : "");
  free(solve);
  free(vis_t);
  sv_insitu_finalize(&vis);
  heat_halo_free(&halo);
  heat_fe_free(&fe);
  sv_mesh_destroy(&piece);
  MPI_Finalize();
  return failures ? 3 : 0;
}
