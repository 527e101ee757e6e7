/* supervox export: a field as one world-space OpenVDB grid, for Blender, Houdini, ParaView. */
#include "cli.h"
#include "commands.h"
#include "outputs.h"

#include "supervox/log.h"
#include "sv_vdb.h"
#include "volume_source.h"

#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* Every supervoxel into one grid on the layout's lattice: voxel ijk (offset + sample) is the
 * field at origin + spacing * ijk, OpenVDB's indexToWorld. Shared boundary samples are written
 * twice with the same value. */
static sv_status lattice_grid(const sv_volume *v, const char *name, int gradient, sv_vdb_grid **out)
{
  const sv_layout *l = v->layout;
  SV_CHECK(l->uniform, SV_ERR_UNSUPPORTED, "export needs an automatic layout (one lattice), not user boxes");
  SV_CALL(sv_vdb_grid_create(name, gradient ? SV_VDB_VEC3 : SV_VDB_FLOAT, l->sv[0].spacing, l->sv[0].origin, out));
  for (int b = 0; b < v->nblocks; ++b) {
    const sv_block *blk = &v->blocks[b];
    const sv_supervoxel *s = &l->sv[blk->supervoxel];
    const int32_t ijk0[3] = {(int32_t)s->offset[0], (int32_t)s->offset[1], (int32_t)s->offset[2]};
    const sv_status st = sv_vdb_grid_set_dense(*out, ijk0, s->dims, gradient ? blk->gradient : blk->values, NULL);
    if (st != SV_OK) {
      sv_vdb_grid_destroy(out);
      return st;
    }
  }
  return SV_OK;
}

static sv_status provenance(sv_vdb_grid *g, const volume_request *rq, const volume_result *res, const char *units)
{
  char real[PATH_MAX], date[32];
  const time_t now = time(NULL);
  struct tm tm;
  gmtime_r(&now, &tm);
  strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%SZ", &tm);
  SV_CALL(sv_vdb_meta_set_string(g, "supervox:source", realpath(rq->path, real) ? real : rq->path));
  SV_CALL(sv_vdb_meta_set_string(g, "supervox:field", rq->field));
  SV_CALL(sv_vdb_meta_set_int(g, "supervox:component", rq->component));
  SV_CALL(sv_vdb_meta_set_int(g, "supervox:step", rq->step));
  SV_CALL(sv_vdb_meta_set_double(g, "supervox:time", res->time));
  SV_CALL(sv_vdb_meta_set_string(g, "supervox:created", date));
  SV_CALL(sv_vdb_meta_set_string(g, "supervox:generator", "supervox " SV_VERSION));
  SV_CALL(sv_vdb_meta_set_double(g, "supervox:value_min", res->v->range[0]));
  SV_CALL(sv_vdb_meta_set_double(g, "supervox:value_max", res->v->range[1]));
  if (units)
    SV_CALL(sv_vdb_meta_set_string(g, "units", units));
  return SV_OK;
}

int cmd_export(int argc, char **argv)
{
  const char *field = NULL, *counts = NULL, *res = NULL, *clip = NULL, *gradients = NULL, *out = NULL;
  const char *store_dir = NULL, *store_max = NULL, *compression = NULL, *grid_name = NULL, *units = NULL;
  int step = 0, component = -1, outside = 0, no_store = 0, half = 0;
  double voxel_size = 0;
  cli_option opts[] = {
    {"field", 'f', CLI_STRING, &field, NULL, "NAME", "point or cell array (required)", 1, 0},
    {"output", 'o', CLI_STRING, &out, NULL, "OUT.vdb", "the file to write (required)", 1, 0},
    {"grid-name", 0, CLI_STRING, &grid_name, NULL, "NAME", "name of the grid (default: the field's; Blender: density)", 1, 0},
    VOLUME_LATTICE_OPTIONS(component, step, res, voxel_size, counts, clip, outside),
    {"gradients", 'g', CLI_STRING, &gradients, "none", "HOW",
     "also write a vec3 grid NAME_gradient: vertex, central or auto; none for no gradient grid", 1, 0},
    {"units", 0, CLI_STRING, &units, NULL, "U", "units of the values, written as the grid's 'units' metadata", 1, 0},
    {"half", 0, CLI_FLAG, &half, NULL, NULL, "write values as 16-bit floats", 1, 0},
    {"compression", 0, CLI_STRING, &compression, "blosc", "C", "blosc, zip or none", 1, 0},
    VOLUME_STORE_OPTIONS(store_dir, no_store, store_max),
    {0},
  };
  const cli_command cmd = {"export", "FILE --field NAME -o OUT.vdb [options]",
                           "Write a field of a mesh, resampled on a regular lattice, as one world-space OpenVDB float "
                           "grid: inactive outside the mesh, voxel ijk holding the field at the grid transform's "
                           "indexToWorld(ijk).",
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
  volume_request rq;
  const volume_args va = {field, counts, res, clip, gradients, component, step, voxel_size, outside};
  if (volume_request_parse("export", pos[0], &va, &rq))
    return 2;
  if (cli_output_check_of(pos[0], outside, out) != SV_OK)
    return report_failure();
  sv_vdb_write_options wo;
  sv_vdb_write_options_init(&wo);
  wo.half = half;
  if (sv_vdb_parse_compression(compression, &wo.compression) != SV_OK) {
    fprintf(stderr, "supervox export: %s\n", sv_last_error());
    return 2;
  }
  sv_store *store = NULL;
  volume_result vr;
  memset(&vr, 0, sizeof vr);
  sv_vdb_grid *grids[2] = {NULL, NULL};
  int status = 0, ngrids = 1;
  char gname[512];
  snprintf(gname, sizeof gname, "%s_gradient", grid_name ? grid_name : field);
  if (volume_open_store(store_dir, no_store, store_max, "blosc", 0, &store) != SV_OK) {
    status = report_failure();
    goto done;
  }
  rq.store = store;
  const double t0 = sv_time_now();
  if (volume_get(&rq, &vr) != SV_OK || lattice_grid(vr.v, grid_name ? grid_name : field, 0, &grids[0]) != SV_OK ||
      provenance(grids[0], &rq, &vr, units) != SV_OK) {
    status = report_failure();
    goto done;
  }
  if (vr.v->gradients) {
    if (lattice_grid(vr.v, gname, 1, &grids[1]) != SV_OK || provenance(grids[1], &rq, &vr, NULL) != SV_OK) {
      status = report_failure();
      goto done;
    }
    ngrids = 2;
  }
  if (sv_vdb_write(out, grids, ngrids, &wo) != SV_OK) {
    status = report_failure();
    goto done;
  }
  sv_vdb_info info;
  if (sv_vdb_grid_info(grids[0], &info) != SV_OK) {
    status = report_failure();
    goto done;
  }
  printf("%s: grid '%s' (%lld active voxels of %lld x %lld x %lld)%s%s, %s, in %.2f s\n", out,
         sv_vdb_grid_name(grids[0]), (long long)info.active, (long long)vr.layout->global_dims[0],
         (long long)vr.layout->global_dims[1], (long long)vr.layout->global_dims[2], ngrids == 2 ? " and " : "",
         ngrids == 2 ? gname : "", vr.from_store ? "from the store" : "resampled", sv_time_now() - t0);
done:
  sv_vdb_grid_destroy(&grids[0]);
  sv_vdb_grid_destroy(&grids[1]);
  volume_result_free(&vr);
  sv_store_close(&store);
  return status;
}
