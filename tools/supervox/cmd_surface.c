/* supervox surface: isosurfaces and cross-sections on the cells, as geometry (.vtp, .ply). */
#include "cli.h"
#include "supervox/source_options.h"
#include "commands.h"
#include "outputs.h"
#include "cli_mpi.h"

#include "supervox/io.h"
#include "supervox/log.h"
#include "supervox/par.h"
#include "supervox/pipeline.h"
#include "supervox/render.h"
#include "supervox/surface.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>


int cmd_surface(int argc, char **argv)
{
  const char *iso = NULL, *slice = NULL, *color_by = NULL, *out = NULL, *colormap = "viridis", *clip = NULL;
  int boundary = 0, no_normals = 0;
  int step = 0, component = -1, outside = 0, json = 0;
  sv_option opts[] = {
    {"isosurface", 'i', SV_OPTION_STRING, &iso, NULL, "FIELD:V1,V2", "isosurfaces of a point (or cell: its point average) field at these values (required)", 1, 0},
    {"slice", 's', SV_OPTION_STRING, &slice, NULL, "SHAPE", "a cross-section instead: plane:ox,oy,oz,nx,ny,nz, sphere:cx,cy,cz,r (a depth d below a sphere of radius R: r = R - d) or cylinder:px,py,pz,ax,ay,az,r", 1, 0},
    {"boundary", 'b', SV_OPTION_FLAG, &boundary, NULL, NULL, "the mesh's boundary surface instead (its faces only one cell has)", 1, 0},
    {"clip", 0, SV_OPTION_STRING, &clip, NULL, "SHAPE", "with --boundary: keep plane:ox,oy,oz,nx,ny,nz's back (n.(x-o) <= 0) or box:x0,x1,y0,y1,z0,z1's inside", 1, 0},
    {"no-normals", 0, SV_OPTION_FLAG, &no_normals, NULL, NULL, "an isosurface without its gradient normals (a gradient over the whole mesh: for timing, or for flat shading)", 1, 0},
    {"color-by", 'c', SV_OPTION_STRING, &color_by, NULL, "FIELD", "a point or cell field carried on the vertices (default: none)", 1, 0},
    {"colormap", 0, SV_OPTION_STRING, &colormap, "viridis", "NAME", "the vertex colours of a .glb (viridis, inferno, cool-to-warm, grayscale, rainbow, blue-to-red)", 1, 0},
    {"component", 0, SV_OPTION_INT, &component, "-1", "K", "component of a vector field (-1: its magnitude)", -1, 8},
    {"output", 'o', SV_OPTION_STRING, &out, NULL, "OUT", ".vtp (VTK PolyData, ParaView opens it), .ply or .glb (binary glTF: Blender, three.js) (required)", 1, 0},
    {"step", 0, SV_OPTION_INT, &step, "0", "N", "time step of a series", 0, 1e9},
    {"json", 'j', SV_OPTION_FLAG, &json, NULL, NULL, "print counts and times as JSON", 1, 0},
    SV_OUTSIDE_PIECES_OPTION(outside),
    {0},
  };
  const cli_command cmd = {"surface", "FILE --isosurface FIELD:V1,V2 | --slice SHAPE -o OUT.vtp|OUT.ply [options]",
                           "Extract isosurfaces or cross-sections from the mesh's own cells (marching tetrahedra over "
                           "every cell type, crack-free across cells, one vertex per mesh edge), as geometry with "
                           "smooth-shading normals (the field's gradient).",
                           "Triangles face up the field (their normal along its gradient). Cells with a NaN at a "
                           "corner emit nothing and are counted; hidden and ghost cells emit nothing.",
                           opts, 1, 1};
  char **pos;
  int npos;
  const int r = cli_parse(&cmd, argc, argv, &pos, &npos);
  if (r != 0)
    return r > 0 ? 0 : 2;
  if (!out || (iso != NULL) + (slice != NULL) + (boundary != 0) != 1) {
    cli_say("supervox surface: -o and one of --isosurface, --slice or --boundary are required (see --help)\n");
    return 2;
  }
  double planes[36];
  int nplanes = 0;
  if (clip && !boundary) {
    cli_say("supervox surface: --clip goes with --boundary\n");
    return 2;
  }
  if (clip && sv_clip_parse(clip, planes, &nplanes) != SV_OK) {
    cli_say("supervox surface: --clip: %s\n", sv_last_error());
    return 2;
  }
  char field[256] = "";
  double values[1024], shape[7];
  int niso = 0;
  sv_slice_kind kind = SV_SLICE_PLANE;
  if (iso && sv_isovalues_parse(iso, field, sizeof field, values, 1024, &niso) != SV_OK) {
    cli_say("supervox surface: --isosurface: %s\n", sv_last_error());
    return 2;
  }
  if (slice && sv_slice_parse(slice, &kind, shape) != SV_OK) {
    cli_say("supervox surface: --slice: %s\n", sv_last_error());
    return 2;
  }
  const char *dot = strrchr(out, '.');
  if (!dot || (strcasecmp(dot, ".vtp") && strcasecmp(dot, ".ply") && strcasecmp(dot, ".glb"))) {
    cli_say("supervox surface: -o %s: write .vtp, .ply or .glb\n", out);
    return 2;
  }
  const double *cmx;
  const float *cmrgb;
  int cmn;
  if (sv_colormap(colormap, &cmx, &cmrgb, &cmn) != SV_OK) {
    cli_say("supervox surface: --colormap: %s\n", sv_last_error());
    return 2;
  }
  sv_surface_spec spec;
  sv_surface_spec_init(&spec);
  spec.kind = iso ? SV_SURFACE_ISOSURFACE : slice ? SV_SURFACE_SLICE : SV_SURFACE_BOUNDARY;
  snprintf(spec.field, sizeof spec.field, "%s", field);
  spec.component = component;
  memcpy(spec.values, values, sizeof(double) * (size_t)niso);
  spec.nvalues = niso;
  spec.slice = kind;
  memcpy(spec.shape, shape, sizeof shape);
  memcpy(spec.planes, planes, sizeof(double) * 6 * (size_t)nplanes);
  spec.nplanes = nplanes;
  if (color_by && strlen(color_by) >= sizeof spec.color_by) {
    cli_say("supervox surface: --color-by: a field's name\n");
    return 2;
  }
  snprintf(spec.color_by, sizeof spec.color_by, "%s", color_by ? color_by : "");
  spec.no_normals = no_normals;
  const cli_mpi *mpi = cli_mpi_get();
  const int spread = mpi->size > 1; /* each rank its own pieces, the surface joined at rank 0 */
  cli_inputs in = {0};
  const sv_read_options check = {.allow_outside_pieces = outside};
  cli_inputs_add_dataset(&in, pos[0], &check);
  sv_status ost = mpi->rank == 0 ? cli_output_check(&in, out) : SV_OK;
  if ((spread ? sv_par_agree(mpi->comm, ost) : ost) != SV_OK) {
    cli_inputs_free(&in);
    return report_failure();
  }
  const double t0 = sv_time_now();
  sv_dataset *ds = NULL;
  sv_mesh *m = NULL;
  sv_source *src = NULL;
  sv_surface s = {0};
  int status = 0;
  sv_status st = SV_OK;
  double t_read = 0, t_extract = 0, t_write = 0;
  if (spread) {
    sv_source_options so;
    sv_source_options_init(&so);
    so.field = iso ? field : color_by ? color_by : "(surface)"; /* no volume is made */
    so.allow_outside_pieces = outside;
    st = sv_source_create_file(mpi->comm, pos[0], &so, &src);
    if (st == SV_OK)
      st = sv_source_surface(src, step, &spec, 0, &s);
    t_extract = sv_time_now() - t0;
  } else {
    const char *want[2];
    sv_read_options ro;
    sv_read_options_init(&ro);
    ro.arrays = want;
    ro.narrays = sv_surface_spec_arrays(&spec, want);
    ro.allow_outside_pieces = outside;
    st = sv_dataset_open(pos[0], &ro, &ds);
    if (st == SV_OK)
      st = sv_dataset_read(ds, step, &ro, &m);
    t_read = sv_time_now() - t0;
    const double t = sv_time_now();
    if (st == SV_OK)
      st = sv_surface_extract(m, &spec, &s);
    t_extract = sv_time_now() - t;
  }
  if (mpi->rank > 0) { /* rank 0 writes, and says what failed */
    status = st == SV_OK ? 0 : 1;
    goto done;
  }
  if (st == SV_OK) {
    const double t = sv_time_now();
    st = !strcasecmp(dot, ".glb") ? sv_surface_write_glb(out, &s, colormap) : sv_surface_write(out, &s, color_by);
    t_write = sv_time_now() - t;
  }
  if (st != SV_OK) {
    status = report_failure();
  } else if (json) {
    cJSON *j = cJSON_CreateObject();
    cJSON_AddStringToObject(j, "output", out);
    cJSON_AddNumberToObject(j, "vertices", (double)s.nverts);
    cJSON_AddNumberToObject(j, "triangles", (double)s.ntris);
    cJSON_AddNumberToObject(j, "cells", (double)s.cells);
    cJSON_AddNumberToObject(j, "cells_visited", (double)s.cells_visited);
    cJSON_AddNumberToObject(j, "cells_nonfinite", (double)s.cells_nonfinite);
    cJSON_AddNumberToObject(j, "ranks", mpi->size);
    cJSON *tm = cJSON_AddObjectToObject(j, "seconds");
    if (spread) { /* each rank reads its pieces and extracts: one stage */
      cJSON_AddNumberToObject(tm, "read_and_extract", t_extract);
    } else {
      cJSON_AddNumberToObject(tm, "read", t_read);
      cJSON_AddNumberToObject(tm, "extract", t_extract);
    }
    cJSON_AddNumberToObject(tm, "write", t_write);
    char *text = cJSON_Print(j);
    puts(text);
    free(text);
    cJSON_Delete(j);
  } else {
    if (iso)
      printf("%s: %lld triangles, %lld vertices from %lld of %lld cells (%d isovalue(s) of '%s')\n", out,
             (long long)s.ntris, (long long)s.nverts, (long long)s.cells_visited, (long long)s.cells, niso, field);
    else if (slice)
      printf("%s: %lld triangles, %lld vertices from %lld of %lld cells (slice %s)\n", out, (long long)s.ntris,
             (long long)s.nverts, (long long)s.cells_visited, (long long)s.cells, slice);
    else
      printf("%s: %lld triangles, %lld vertices: the boundary of %lld cells%s%s\n", out, (long long)s.ntris,
             (long long)s.nverts, (long long)s.cells, clip ? ", clipped to " : "", clip ? clip : "");
    if (spread)
      printf("time         read and extract over %d ranks %.3f s, write %.3f s\n", mpi->size, t_extract, t_write);
    else
      printf("time         read %.3f s, extract %.3f s, write %.3f s\n", t_read, t_extract, t_write);
  }
  if (status == 0 && s.cells_nonfinite > 0)
    cli_say("supervox surface: warning: %lld cells with a NaN or infinite value at a corner emitted nothing\n",
            (long long)s.cells_nonfinite);
done:
  sv_surface_free(&s);
  sv_mesh_destroy(&m);
  sv_dataset_destroy(&ds);
  sv_source_destroy(&src);
  cli_inputs_free(&in);
  return status;
}
