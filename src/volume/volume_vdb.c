/* A volume as one world-space OpenVDB grid (and its gradient's), for Blender, Houdini, ParaView. */
#include "supervox/volume.h"

#include "sv_vdb.h"

#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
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

static sv_status provenance(sv_vdb_grid *g, const sv_volume *v, const sv_export_options *o, const char *units)
{
  char real[PATH_MAX], date[32];
  const time_t now = time(NULL);
  struct tm tm;
  gmtime_r(&now, &tm);
  strftime(date, sizeof date, "%Y-%m-%dT%H:%M:%SZ", &tm);
  if (o->source)
    SV_CALL(sv_vdb_meta_set_string(g, "supervox:source", realpath(o->source, real) ? real : o->source));
  SV_CALL(sv_vdb_meta_set_string(g, "supervox:field", v->field));
  SV_CALL(sv_vdb_meta_set_int(g, "supervox:component", v->component));
  SV_CALL(sv_vdb_meta_set_int(g, "supervox:step", o->step));
  SV_CALL(sv_vdb_meta_set_double(g, "supervox:time", o->time));
  SV_CALL(sv_vdb_meta_set_string(g, "supervox:created", date));
  SV_CALL(sv_vdb_meta_set_string(g, "supervox:generator", "supervox " SV_VERSION));
  SV_CALL(sv_vdb_meta_set_double(g, "supervox:value_min", v->range[0]));
  SV_CALL(sv_vdb_meta_set_double(g, "supervox:value_max", v->range[1]));
  if (units)
    SV_CALL(sv_vdb_meta_set_string(g, "units", units));
  return SV_OK;
}

sv_status sv_volume_export_vdb(const sv_volume *v, const char *path, const sv_export_options *o, int64_t *active)
{
  sv_vdb_write_options wo;
  sv_vdb_write_options_init(&wo);
  wo.half = o->half;
  wo.compression = (sv_vdb_compression)o->compression;
  const char *name = o->grid_name ? o->grid_name : v->field;
  char gname[512];
  snprintf(gname, sizeof gname, "%s_gradient", name);
  sv_vdb_grid *grids[2] = {NULL, NULL};
  const int ngrids = v->gradients ? 2 : 1;
  sv_status st = lattice_grid(v, name, 0, &grids[0]);
  if (st == SV_OK)
    st = provenance(grids[0], v, o, o->units);
  if (st == SV_OK && ngrids == 2)
    st = lattice_grid(v, gname, 1, &grids[1]);
  if (st == SV_OK && ngrids == 2)
    st = provenance(grids[1], v, o, NULL);
  if (st == SV_OK)
    st = sv_vdb_write(path, grids, ngrids, &wo);
  sv_vdb_info info;
  if (st == SV_OK && active && sv_vdb_grid_info(grids[0], &info) == SV_OK)
    *active = info.active;
  sv_vdb_grid_destroy(&grids[0]);
  sv_vdb_grid_destroy(&grids[1]);
  return st;
}
