/* supervox export: a field as one world-space OpenVDB grid (Blender, Houdini) or as VTK image
 * data (ParaView, VisIt). */
#include "cli.h"
#include "commands.h"
#include "outputs.h"
#include "series.h"

#include "supervox/log.h"
#include "supervox/pipeline.h"
#include "supervox/source_options.h"

#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <time.h>

int cmd_export(int argc, char **argv)
{
  const char *field = NULL, *counts = NULL, *res = NULL, *clip = NULL, *gradients = NULL, *out = NULL;
  const char *store_dir = NULL, *store_max = NULL, *compression = NULL, *grid_name = NULL, *units = NULL;
  int step = 0, component = -1, outside = 0, no_store = 0, half = 0;
  const char *time_steps = NULL;
  double voxel_size = 0;
  sv_option opts[] = {
    {"field", 'f', SV_OPTION_STRING, &field, NULL, "NAME", "point or cell array (required)", 1, 0},
    {"output", 'o', SV_OPTION_STRING, &out, NULL, "OUT.vdb|OUT.vti", "the file to write (required): OpenVDB or VTK image data", 1,
     0},
    {"grid-name", 0, SV_OPTION_STRING, &grid_name, NULL, "NAME", "name of the grid (default: the field's; Blender: density)", 1, 0},
    SV_VOLUME_LATTICE_OPTIONS(component, step, res, voxel_size, counts, clip, outside),
    {"gradients", 'g', SV_OPTION_STRING, &gradients, "none", "HOW",
     "also write a vec3 grid NAME_gradient: vertex, central or auto; none for no gradient grid", 1, 0},
    {"units", 0, SV_OPTION_STRING, &units, NULL, "U", "units of the values, written as the grid's 'units' metadata", 1, 0},
    {"half", 0, SV_OPTION_FLAG, &half, NULL, NULL, "write values as 16-bit floats", 1, 0},
    {"compression", 0, SV_OPTION_STRING, &compression, "blosc", "C", "blosc, zip or none", 1, 0},
    {"time-steps", 0, SV_OPTION_STRING, &time_steps, NULL, "all|A:B",
     "these steps of a series, each its own file (OUT_t0000.vdb, ...), the cells mapped once", 1, 0},
    SV_VOLUME_STORE_OPTIONS(store_dir, no_store, store_max),
    {0},
  };
  const cli_command cmd = {"export", "FILE --field NAME -o OUT.vdb|OUT.vti [options]",
                           "Write a field of a mesh, resampled on a regular lattice, as one world-space OpenVDB float "
                           "grid: inactive outside the mesh, voxel ijk holding the field at the grid transform's "
                           "indexToWorld(ijk); or, to OUT.vti, as VTK XML image data: the lattice as point data "
                           "(float32, NaN outside the mesh; with --gradients a NAME_gradient vector array), which "
                           "ParaView opens.",
                           "Metadata: units, supervox:time, supervox:step, supervox:source, supervox:field, "
                           "supervox:component, supervox:created, supervox:generator, supervox:value_min/max. The "
                           "volume comes from the store when it holds it.",
                           opts, 1, 1};
  char **pos;
  int npos;
  int r = cli_parse(&cmd, argc, argv, &pos, &npos);
  if (r != 0)
    return r > 0 ? 0 : 2;
  if (!field || !out) {
    fprintf(stderr, "supervox export: --field and -o are required (see --help)\n");
    return 2;
  }
  sv_source_options rq;
  const sv_volume_args va = {field, counts, res, clip, gradients, component, step, voxel_size, outside};
  if (sv_volume_args_parse(&va, &rq) != SV_OK) {
    cli_say("supervox export: %s\n", sv_last_error());
    return 2;
  }
  int first = step, last = step;
  if (time_steps) {
    sv_dataset *ds = NULL;
    if (sv_dataset_open(pos[0], &(sv_read_options){.allow_outside_pieces = outside}, &ds) != SV_OK)
      return report_failure();
    const int nsteps = sv_dataset_steps(ds);
    sv_dataset_destroy(&ds);
    if (!parse_steps(time_steps, nsteps, &first, &last)) {
      fprintf(stderr, "supervox export: --time-steps '%s' is not all, A:B or N within the %d step(s) of %s\n",
              time_steps, nsteps, pos[0]);
      return 2;
    }
  }
  char name[4096];
  if (frame_name(out, time_steps ? first : -1, 1, 0, name, sizeof name) != SV_OK ||
      cli_output_check_of(pos[0], outside, name) != SV_OK)
    return report_failure();
  const char *ext = strrchr(out, '.'); /* after the check that it replaces no input, which says more */
  const int vti = ext && !strcasecmp(ext, ".vti");
  if (!vti && !(ext && !strcasecmp(ext, ".vdb"))) {
    fprintf(stderr, "supervox export: -o %s: write .vdb (OpenVDB) or .vti (VTK image data)\n", out);
    return 2;
  }
  sv_export_options eo = {grid_name, units, pos[0], step, 0, SV_COMPRESSION_BLOSC, half};
  if (sv_compression_parse(compression, &eo.compression) != SV_OK) {
    fprintf(stderr, "supervox export: %s\n", sv_last_error());
    return 2;
  }
  sv_store *store = NULL;
  sv_source *src = NULL;
  const sv_volume *v = NULL;
  int status = 0;
  int64_t active = 0;
  if (sv_volume_open_store(store_dir, no_store, store_max, "blosc", 0, &store) != SV_OK) {
    status = report_failure();
    goto done;
  }
  rq.store = store;
  for (int ts = first; ts <= last; ++ts) {
    const double t0 = sv_time_now();
    if (frame_name(out, time_steps ? ts : -1, 1, 0, name, sizeof name) != SV_OK ||
        (ts > first && cli_output_check_of(pos[0], outside, name) != SV_OK) ||
        (!src && sv_source_create_file(MPI_COMM_NULL, pos[0], &rq, &src) != SV_OK) ||
        sv_source_volume(src, ts, &v) != SV_OK) {
      status = report_failure();
      goto done;
    }
    eo.time = sv_source_last(src)->time;
    eo.step = ts;
    if (vti) {
      if (sv_volume_write_vti(v, name, grid_name ? grid_name : field) != SV_OK) {
        status = report_failure();
        goto done;
      }
      const int64_t *g = v->layout->global_dims;
      printf("%s: VTK image data '%s' (%lld x %lld x %lld points)%s, %s, in %.2f s\n", name,
             grid_name ? grid_name : field, (long long)g[0], (long long)g[1], (long long)g[2],
             v->gradients ? " with its gradient" : "",
             sv_source_last(src)->origin == SV_ORIGIN_STORE ? "from the store" : "resampled", sv_time_now() - t0);
      continue;
    }
    if (sv_volume_export_vdb(v, name, &eo, &active) != SV_OK) {
      status = report_failure();
      goto done;
    }
    char gname[512];
    snprintf(gname, sizeof gname, "%s_gradient", grid_name ? grid_name : field);
    printf("%s: grid '%s' (%lld active voxels of %lld x %lld x %lld)%s%s, %s, in %.2f s\n", name,
           grid_name ? grid_name : field, (long long)active, (long long)v->layout->global_dims[0],
           (long long)v->layout->global_dims[1], (long long)v->layout->global_dims[2], v->gradients ? " and " : "",
           v->gradients ? gname : "", sv_source_last(src)->origin == SV_ORIGIN_STORE ? "from the store" : "resampled",
           sv_time_now() - t0);
  }
done:
  sv_source_destroy(&src);
  sv_store_close(&store);
  return status;
}
