/* supervox info: what a mesh file holds, as text or JSON. */
#include "cli.h"
#include "supervox/source_options.h"
#include "commands.h"

#include "supervox/io.h"
#include "supervox/log.h"
#include "supervox/pipeline.h"
#include "supervox/quality.h"
#include "supervox/volume.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct array_summary {
  char name[256];
  sv_assoc assoc;
  sv_scalar_type type;
  int ncomp;
  double lo[SV_MAX_COMPONENTS + 1], hi[SV_MAX_COMPONENTS + 1]; /* [ncomp] is the magnitude */
  int64_t nonfinite;
} array_summary;

static void widen(double *lo, double *hi, double a, double b)
{
  if (isnan(a))
    return;
  if (isnan(*lo) || a < *lo) *lo = a;
  if (isnan(*hi) || b > *hi) *hi = b;
}

static void summarize(const sv_mesh *m, array_summary **list, int *n)
{
  for (int i = 0; i < m->narrays; ++i) {
    const sv_array *a = m->arrays[i];
    array_summary *s = NULL;
    for (int k = 0; k < *n; ++k)
      if ((*list)[k].assoc == a->assoc && !strcmp((*list)[k].name, a->name))
        s = &(*list)[k];
    if (!s) {
      *list = realloc(*list, sizeof **list * (size_t)(*n + 1));
      s = &(*list)[(*n)++];
      memset(s, 0, sizeof *s);
      snprintf(s->name, sizeof s->name, "%s", a->name);
      s->assoc = a->assoc;
      s->type = a->type;
      s->ncomp = a->ncomp;
      for (int c = 0; c <= SV_MAX_COMPONENTS; ++c)
        s->lo[c] = s->hi[c] = NAN;
    }
    for (int c = 0; c <= a->ncomp && c <= s->ncomp; ++c) {
      double lo, hi;
      int64_t bad;
      sv_array_range(a, c == a->ncomp ? -1 : c, &lo, &hi, &bad);
      widen(&s->lo[c], &s->hi[c], lo, hi);
      if (c == 0)
        s->nonfinite += bad;
    }
  }
}

static const char *type_names[4] = {"tetra", "pyramid", "wedge", "hexahedron"};

static cJSON *range_json(double lo, double hi)
{
  cJSON *r = cJSON_CreateArray();
  cJSON_AddItemToArray(r, isnan(lo) ? cJSON_CreateNull() : cJSON_CreateNumber(lo));
  cJSON_AddItemToArray(r, isnan(hi) ? cJSON_CreateNull() : cJSON_CreateNumber(hi));
  return r;
}

static cJSON *counts_json(const int64_t v[4])
{
  cJSON *o = cJSON_CreateObject();
  int64_t total = 0;
  for (int t = 0; t < 4; ++t) {
    cJSON_AddNumberToObject(o, type_names[t], (double)v[t]);
    total += v[t];
  }
  cJSON_AddNumberToObject(o, "total", (double)total);
  return o;
}

static void print_json(const char *file, const sv_dataset *ds, const sv_mesh *m, const array_summary *arr,
                       int narr, const sv_mesh_quality *q)
{
  cJSON *root = cJSON_CreateObject();
  cJSON_AddStringToObject(root, "file", file);
  cJSON_AddStringToObject(root, "format", sv_dataset_kind(ds));
  cJSON_AddNumberToObject(root, "pieces", sv_dataset_pieces(ds, 0));
  cJSON_AddNumberToObject(root, "points", (double)m->npoints);
  cJSON_AddNumberToObject(root, "cells", (double)m->ncells);
  int64_t by_type[4] = {0};
  for (int64_t c = 0; c < m->ncells; ++c)
    by_type[sv_quality_type_index(m->cell_types[c])]++;
  cJSON *types = cJSON_AddObjectToObject(root, "cell_types");
  for (int t = 0; t < 4; ++t)
    cJSON_AddNumberToObject(types, type_names[t], (double)by_type[t]);
  double b[6];
  sv_mesh_bounds(m, b);
  cJSON *bounds = cJSON_AddArrayToObject(root, "bounds");
  for (int i = 0; i < 6; ++i)
    cJSON_AddItemToArray(bounds, m->npoints ? cJSON_CreateNumber(b[i]) : cJSON_CreateNull());
  cJSON *steps = cJSON_AddArrayToObject(root, "time_steps");
  for (int s = 0; s < sv_dataset_steps(ds); ++s)
    cJSON_AddItemToArray(steps, cJSON_CreateNumber(!strcmp(sv_dataset_kind(ds), "pvd") ||
                                                           !strcmp(sv_dataset_kind(ds), "exo")
                                                       ? sv_dataset_time(ds, s)
                                                   : m->has_time ? m->time
                                                                 : 0.0));
  for (int assoc = 0; assoc < 2; ++assoc) {
    cJSON *list = cJSON_AddArrayToObject(root, assoc == 0 ? "point_data" : "cell_data");
    for (int i = 0; i < narr; ++i) {
      const array_summary *s = &arr[i];
      if ((int)s->assoc != assoc)
        continue;
      cJSON *a = cJSON_CreateObject();
      cJSON_AddStringToObject(a, "name", s->name);
      cJSON_AddNumberToObject(a, "ncomp", s->ncomp);
      cJSON_AddStringToObject(a, "type", sv_scalar_name(s->type));
      const int mag = s->ncomp > 1 ? s->ncomp : 0;
      cJSON_AddItemToObject(a, "range", range_json(s->lo[mag], s->hi[mag]));
      cJSON *comps = cJSON_AddArrayToObject(a, "component_ranges");
      for (int c = 0; c < s->ncomp; ++c)
        cJSON_AddItemToArray(comps, range_json(s->lo[c], s->hi[c]));
      cJSON_AddNumberToObject(a, "nonfinite", (double)s->nonfinite);
      cJSON_AddItemToArray(list, a);
    }
  }
  cJSON *sk = cJSON_AddObjectToObject(root, "skipped");
  cJSON_AddNumberToObject(sk, "lower_dimensional_cells", (double)m->skipped.lower_dimensional);
  cJSON_AddNumberToObject(sk, "polyhedra", (double)m->skipped.polyhedra);
  cJSON_AddNumberToObject(sk, "quadratic_cells_read_by_corners", (double)m->skipped.quadratic);
  cJSON_AddNumberToObject(sk, "duplicate_ghost_cells_dropped", (double)m->skipped.ghost_duplicates);
  if (q) {
    cJSON *qo = cJSON_AddObjectToObject(root, "quality");
    cJSON_AddItemToObject(qo, "inverted", counts_json(q->inverted));
    cJSON_AddItemToObject(qo, "zero_volume", counts_json(q->zero_volume));
    cJSON_AddItemToObject(qo, "warped", counts_json(q->warped));
    cJSON_AddNumberToObject(qo, "warp_tolerance_degrees", q->warp_tolerance_deg);
    cJSON_AddNumberToObject(qo, "max_warp_degrees", q->max_warp_deg);
    cJSON_AddNumberToObject(qo, "volume", q->volume);
    cJSON_AddNumberToObject(qo, "duplicate_points", (double)q->duplicate_points);
    cJSON_AddNumberToObject(qo, "unused_points", (double)q->unused_points);
    cJSON_AddNumberToObject(qo, "faces", (double)q->faces);
    cJSON_AddNumberToObject(qo, "boundary_faces", (double)q->boundary_faces);
    cJSON_AddNumberToObject(qo, "nonmanifold_faces", (double)q->nonmanifold_faces);
    cJSON_AddNumberToObject(qo, "hidden_cells", (double)q->hidden_cells);
    cJSON_AddNumberToObject(qo, "ghost_cells", (double)q->ghost_cells);
  }
  char *text = cJSON_Print(root);
  puts(text);
  free(text);
  cJSON_Delete(root);
}

static void print_counts(const char *label, const int64_t v[4])
{
  int64_t total = v[0] + v[1] + v[2] + v[3];
  printf("  %-26s %lld", label, (long long)total);
  if (total)
    printf("  (tetra %lld, pyramid %lld, wedge %lld, hexahedron %lld)", (long long)v[0], (long long)v[1],
           (long long)v[2], (long long)v[3]);
  putchar('\n');
}

static void print_text(const char *file, const sv_dataset *ds, const sv_mesh *m, const array_summary *arr,
                       int narr, const sv_mesh_quality *q)
{
  int64_t by_type[4] = {0};
  for (int64_t c = 0; c < m->ncells; ++c)
    by_type[sv_quality_type_index(m->cell_types[c])]++;
  printf("%s: %s, %d piece(s), %d time step(s)\n", file, sv_dataset_kind(ds), sv_dataset_pieces(ds, 0),
         sv_dataset_steps(ds));
  printf("points      %lld\n", (long long)m->npoints);
  printf("cells       %lld  (tetra %lld, pyramid %lld, wedge %lld, hexahedron %lld)\n", (long long)m->ncells,
         (long long)by_type[0], (long long)by_type[1], (long long)by_type[2], (long long)by_type[3]);
  double b[6];
  sv_mesh_bounds(m, b);
  printf("bounds      x [%.10g, %.10g]  y [%.10g, %.10g]  z [%.10g, %.10g]\n", b[0], b[1], b[2], b[3], b[4], b[5]);
  if (sv_dataset_steps(ds) > 1)
    printf("time        %d steps from %g to %g\n", sv_dataset_steps(ds), sv_dataset_time(ds, 0),
           sv_dataset_time(ds, sv_dataset_steps(ds) - 1));
  else if (m->has_time)
    printf("time        %g\n", m->time);
  const sv_mesh_skipped *s = &m->skipped;
  if (s->lower_dimensional || s->polyhedra || s->quadratic || s->ghost_duplicates)
    printf("skipped     %lld lower-dimensional, %lld polyhedra; %lld quadratic cells read by corners; "
           "%lld duplicate ghost cells dropped\n",
           (long long)s->lower_dimensional, (long long)s->polyhedra, (long long)s->quadratic,
           (long long)s->ghost_duplicates);
  for (int assoc = 0; assoc < 2; ++assoc) {
    int any = 0;
    for (int i = 0; i < narr; ++i) {
      const array_summary *a = &arr[i];
      if ((int)a->assoc != assoc)
        continue;
      if (!any++)
        printf("%s\n", assoc == 0 ? "point data" : "cell data");
      const int mag = a->ncomp > 1 ? a->ncomp : 0;
      printf("  %-28s %d x %-7s [%.6g, %.6g]%s", a->name, a->ncomp, sv_scalar_name(a->type), a->lo[mag],
             a->hi[mag], a->ncomp > 1 ? " (magnitude)" : "");
      if (a->nonfinite)
        printf("  %lld non-finite", (long long)a->nonfinite);
      putchar('\n');
    }
  }
  if (q) {
    printf("quality\n");
    print_counts("inverted cells", q->inverted);
    print_counts("zero-volume cells", q->zero_volume);
    char label[64];
    snprintf(label, sizeof label, "warped (> %g deg) cells", q->warp_tolerance_deg);
    print_counts(label, q->warped);
    printf("  %-26s %lld\n", "duplicate points", (long long)q->duplicate_points);
    printf("  %-26s %lld\n", "unused points", (long long)q->unused_points);
    printf("  %-26s %lld (boundary %lld, shared by more than two cells %lld)\n", "faces", (long long)q->faces,
           (long long)q->boundary_faces, (long long)q->nonmanifold_faces);
    if (q->hidden_cells || q->ghost_cells)
      printf("  %-26s %lld hidden, %lld duplicate\n", "ghost cells", (long long)q->hidden_cells,
             (long long)q->ghost_cells);
    printf("  %-26s %.10g\n", "volume", q->volume);
  }
}

/* A .vdb file: its grids. */
static int info_vdb(const char *file, int json)
{
  sv_grid_info *g = NULL;
  int n = 0;
  if (sv_vdb_file_grids(file, &g, &n) != SV_OK)
    return report_failure();
  cJSON *j = json ? cJSON_CreateObject() : NULL, *grids = j ? cJSON_AddArrayToObject(j, "grids") : NULL;
  if (j)
    cJSON_AddStringToObject(j, "file", file), cJSON_AddStringToObject(j, "format", "vdb");
  else
    printf("%s: OpenVDB, %d grid(s)\n", file, n);
  for (int i = 0; i < n; ++i) {
    const char *type = g[i].type == 1 ? "float" : g[i].type == 3 ? "vec3" : "other";
    if (j) {
      cJSON *o = cJSON_CreateObject();
      cJSON_AddStringToObject(o, "name", g[i].name);
      cJSON_AddStringToObject(o, "type", type);
      cJSON_AddNumberToObject(o, "active_voxels", (double)g[i].active);
      cJSON_AddItemToObject(o, "voxel_size", cJSON_CreateDoubleArray(g[i].voxel, 3));
      const double b[6] = {g[i].world_lo[0], g[i].world_hi[0], g[i].world_lo[1],
                           g[i].world_hi[1], g[i].world_lo[2], g[i].world_hi[2]};
      if (g[i].active > 0) {
        cJSON_AddItemToObject(o, "bounds", cJSON_CreateDoubleArray(b, 6));
        const double rg[2] = {g[i].vmin, g[i].vmax};
        cJSON_AddItemToObject(o, "range", cJSON_CreateDoubleArray(rg, 2));
      }
      cJSON_AddStringToObject(o, "units", g[i].units);
      cJSON_AddItemToArray(grids, o);
    } else if (g[i].type == 0) {
      printf("  %-28s a grid of another value type (not float or vec3)\n", g[i].name);
    } else {
      printf("  %-28s %s, %lld active voxels, voxel %g x %g x %g%s\n", g[i].name, type, (long long)g[i].active,
             g[i].voxel[0], g[i].voxel[1], g[i].voxel[2], g[i].axis_aligned ? "" : " (rotated or sheared)");
      if (g[i].active > 0)
        printf("  %-28s bounds x [%g, %g]  y [%g, %g]  z [%g, %g], values [%g, %g]%s%s\n", "", g[i].world_lo[0],
               g[i].world_hi[0], g[i].world_lo[1], g[i].world_hi[1], g[i].world_lo[2], g[i].world_hi[2], g[i].vmin,
               g[i].vmax, g[i].units[0] ? " " : "", g[i].units);
    }
  }
  if (j) {
    char *text = cJSON_Print(j);
    puts(text);
    free(text);
    cJSON_Delete(j);
  }
  free(g);
  return 0;
}

int cmd_info(int argc, char **argv)
{
  int json = 0, no_quality = 0, outside = 0;
  double warp_tol = 1.0;
  sv_option opts[] = {
    {"json", 'j', SV_OPTION_FLAG, &json, NULL, NULL, "print JSON (fields documented in docs/commands.md)", 1, 0},
    {"no-quality", 0, SV_OPTION_FLAG, &no_quality, NULL, NULL, "skip the quality checks (faster on big meshes)", 1, 0},
    {"warp-tol", 0, SV_OPTION_DOUBLE, &warp_tol, "1", "DEG", "a quad face bent more than this is warped", 0, 180},
    SV_OUTSIDE_PIECES_OPTION(outside),
    {0},
  };
  const cli_command cmd = {"info", "FILE [options]",
                           "Describe a mesh (.vtu, .vti, .vts, .pvtu, .pvd, .vtk, .exo): points, cells by type, arrays with "
                           "their ranges, bounds, time steps, and quality.",
                           "A .pvtu or .pvd describes the whole dataset: all pieces merged (duplicate ghost "
                           "cells dropped), array ranges over every time step.",
                           opts, 1, 1};
  char **pos;
  int npos;
  int r = cli_parse(&cmd, argc, argv, &pos, &npos);
  if (r != 0)
    return r > 0 ? 0 : 2;
  const char *file = pos[0];
  if (sv_file_is_vdb(file))
    return info_vdb(file, json);
  sv_dataset *ds = NULL;
  sv_mesh *first = NULL;
  array_summary *arr = NULL;
  int narr = 0, status = 0;
  sv_read_options ro;
  sv_read_options_init(&ro);
  ro.allow_outside_pieces = outside;
  if (sv_dataset_open(file, &ro, &ds) != SV_OK || sv_dataset_read(ds, 0, &ro, &first) != SV_OK)
    return report_failure();
  summarize(first, &arr, &narr);
  sv_progress bar;
  sv_progress_begin(&bar, "reading time steps", sv_dataset_steps(ds));
  for (int s = 1; s < sv_dataset_steps(ds); ++s) {
    sv_mesh *m = NULL;
    if (sv_dataset_read(ds, s, NULL, &m) != SV_OK) {
      status = report_failure();
      break;
    }
    summarize(m, &arr, &narr);
    sv_mesh_destroy(&m);
    sv_progress_update(&bar, s + 1);
  }
  sv_progress_end(&bar);
  sv_mesh_quality q;
  if (status == 0 && !no_quality && sv_mesh_quality_compute(first, warp_tol, &q) != SV_OK)
    status = report_failure();
  if (status == 0) {
    if (json)
      print_json(file, ds, first, arr, narr, no_quality ? NULL : &q);
    else
      print_text(file, ds, first, arr, narr, no_quality ? NULL : &q);
  }
  free(arr);
  sv_mesh_destroy(&first);
  sv_dataset_destroy(&ds);
  return status;
}
