/* supervox probe: field values at points, like ParaView's Probe filter. */
#include "cli.h"
#include "supervox/source_options.h"
#include "supervox/files.h"
#include "commands.h"

#include "supervox/io.h"
#include "supervox/locate.h"
#include "supervox/log.h"
#include "supervox/pipeline.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Reads "x y z" lines; blank lines and lines starting with '#' are skipped. */
static int read_points(const char *path, double **pts, int64_t *n)
{
  FILE *f = stdin;
  if (strcmp(path, "-") && sv_fopen_stream(path, &f) != SV_OK) /* a pipe is read, never waited on to open */
    return report_failure();
  int64_t cap = 1024, count = 0;
  double *p = malloc(sizeof(double) * 3 * (size_t)cap);
  char *line = NULL;
  size_t len = 0;
  long lineno = 0;
  int status = 0;
  while (p && getline(&line, &len, f) >= 0) {
    ++lineno;
    char *s = line;
    while (*s == ' ' || *s == '\t')
      ++s;
    if (*s == '\0' || *s == '\n' || *s == '#' || *s == '\r')
      continue;
    double x[3];
    char *end = s;
    for (int d = 0; d < 3; ++d) {
      char *start = end;
      x[d] = strtod(start, &end);
      if (end == start || !isfinite(x[d])) {
        fprintf(stderr, "supervox: error: %s: line %ld: expected three finite numbers 'x y z'\n", path, lineno);
        status = 1;
        break;
      }
    }
    if (status)
      break;
    while (*end == ' ' || *end == '\t' || *end == '\r' || *end == '\n')
      ++end;
    if (*end != '\0') {
      fprintf(stderr, "supervox: error: %s: line %ld: more than three numbers\n", path, lineno);
      status = 1;
      break;
    }
    if (count == cap) {
      cap *= 2;
      double *q = realloc(p, sizeof(double) * 3 * (size_t)cap);
      if (!q) {
        free(p);
        p = NULL;
        break;
      }
      p = q;
    }
    memcpy(&p[3 * count++], x, sizeof x);
  }
  free(line);
  if (f != stdin)
    fclose(f);
  if (!p) {
    fprintf(stderr, "supervox: error: out of memory reading %s\n", path);
    return 1;
  }
  if (status) {
    free(p);
    return 1;
  }
  *pts = p;
  *n = count;
  return 0;
}

/* A grid of a .vdb file at the points: trilinear in its voxels (as OpenVDB's box sampler). */
static int probe_vdb(const char *path, const char *grid, const double *pts, int64_t n)
{
  sv_source_options rq;
  sv_source_options_init(&rq);
  rq.field = grid;
  sv_source *src = NULL;
  const sv_volume *v = NULL;
  double *values = malloc(sizeof(double) * (size_t)(n ? n : 1));
  int status = 0;
  if (!values) {
    fprintf(stderr, "supervox: error: out of memory for %lld values\n", (long long)n);
    status = 1;
  } else if (sv_source_create_file(MPI_COMM_NULL, path, &rq, &src) != SV_OK || sv_source_volume(src, 0, &v) != SV_OK ||
             sv_volume_probe(v, pts, n, values) != SV_OK) {
    status = report_failure();
  } else {
    for (int64_t i = 0; i < n; ++i)
      if (isnan(values[i]))
        puts("nan");
      else
        printf("%.17g\n", values[i]);
  }
  free(values);
  sv_source_destroy(&src);
  return status;
}

int cmd_probe(int argc, char **argv)
{
  const char *field = NULL, *points = NULL;
  int step = 0, outside = 0;
  sv_option opts[] = {
    {"field", 'f', SV_OPTION_STRING, &field, NULL, "NAME", "the point or cell array to probe (required)", 1, 0},
    {"points", 'p', SV_OPTION_STRING, &points, NULL, "PTS", "file of 'x y z' lines, or - for standard input (required)", 1, 0},
    {"step", 0, SV_OPTION_INT, &step, "0", "N", "time step of a .pvd series", 0, 1e9},
    SV_OUTSIDE_PIECES_OPTION(outside),
    {0},
  };
  const cli_command cmd = {"probe", "FILE --field NAME --points PTS [options]",
                           "Print the value of a field at each point: one line per point with all components "
                           "separated by spaces, nan outside the mesh.",
                           "Point data is interpolated with the containing cell's own shape functions; cell "
                           "data gives the containing cell's value. Hidden ghost cells are not probed.",
                           opts, 1, 1};
  char **pos;
  int npos;
  int r = cli_parse(&cmd, argc, argv, &pos, &npos);
  if (r != 0)
    return r > 0 ? 0 : 2;
  if (!field || !points) {
    fprintf(stderr, "supervox probe: --field and --points are required (see --help)\n");
    return 2;
  }
  double *pts = NULL;
  int64_t n = 0;
  if (read_points(points, &pts, &n) != 0)
    return 1;
  if (sv_file_is_vdb(pos[0])) {
    const int st = probe_vdb(pos[0], field, pts, n);
    free(pts);
    return st;
  }
  sv_dataset *ds = NULL;
  sv_mesh *m = NULL;
  sv_locator *loc = NULL;
  sv_array *a = NULL;
  double *values = NULL;
  const char *want[] = {field};
  sv_read_options ro;
  sv_read_options_init(&ro);
  ro.arrays = want;
  ro.narrays = 1;
  ro.allow_outside_pieces = outside;
  int status = 0;
  if (sv_dataset_open(pos[0], &ro, &ds) != SV_OK || sv_dataset_read(ds, step, &ro, &m) != SV_OK ||
      sv_mesh_get_array(m, field, -1, &a) != SV_OK || sv_locator_create(m, &loc) != SV_OK) {
    status = report_failure();
  } else if (!(values = malloc(sizeof(double) * (size_t)(n ? n : 1) * (size_t)a->ncomp))) {
    fprintf(stderr, "supervox: error: out of memory for %lld values\n", (long long)n);
    status = 1;
  } else if (sv_probe(loc, a, pts, n, values, NULL) != SV_OK) {
    status = report_failure();
  } else {
    for (int64_t i = 0; i < n; ++i) {
      for (int c = 0; c < a->ncomp; ++c) {
        double v = values[i * a->ncomp + c];
        if (isnan(v))
          printf(c ? " nan" : "nan");
        else
          printf(c ? " %.17g" : "%.17g", v);
      }
      putchar('\n');
    }
  }
  free(values);
  free(pts);
  sv_locator_destroy(&loc);
  sv_mesh_destroy(&m);
  sv_dataset_destroy(&ds);
  return status;
}
