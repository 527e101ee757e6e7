/* What a .vdb file holds, for `supervox info`: each grid's name, type, active voxels, world box,
 * voxel size, value range and units. */
#include "supervox/volume.h"

#include "sv_vdb.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

sv_status sv_vdb_file_grids(const char *path, sv_grid_info **out, int *n)
{
  *out = NULL;
  *n = 0;
  char **names = NULL;
  sv_vdb_type *types = NULL;
  int count = 0;
  SV_CALL(sv_vdb_list(path, &names, &types, &count));
  sv_grid_info *g = calloc((size_t)(count ? count : 1), sizeof *g);
  sv_status st = g ? SV_OK : sv_error(SV_ERR_NOMEM, "%s: out of memory for %d grids", path, count);
  for (int i = 0; st == SV_OK && i < count; ++i) {
    snprintf(g[i].name, sizeof g[i].name, "%s", names[i]);
    g[i].type = (int)types[i];
    g[i].vmin = g[i].vmax = NAN;
    if (types[i] != SV_VDB_FLOAT && types[i] != SV_VDB_VEC3)
      continue; /* another value type: named, not read */
    sv_vdb_grid *grid = NULL;
    sv_vdb_info info;
    st = sv_vdb_read(path, names[i], NULL, &grid);
    if (st == SV_OK)
      st = sv_vdb_grid_info(grid, &info);
    if (st == SV_OK) {
      g[i].active = info.active;
      g[i].vmin = info.vmin;
      g[i].vmax = info.vmax;
      for (int k = 0; k < 3; ++k) {
        g[i].voxel[k] = info.voxel[k];
        g[i].world_lo[k] = info.active ? info.origin[k] + info.bbox[k] * info.voxel[k] : NAN;
        g[i].world_hi[k] = info.active ? info.origin[k] + info.bbox[3 + k] * info.voxel[k] : NAN;
      }
      g[i].axis_aligned = info.axis_aligned;
      if (sv_vdb_meta_get_string(grid, "units", g[i].units, sizeof g[i].units) != SV_OK)
        g[i].units[0] = '\0';
    }
    sv_vdb_grid_destroy(&grid);
  }
  sv_vdb_names_free(names, types, count);
  if (st != SV_OK) {
    free(g);
    return st;
  }
  *out = g;
  *n = count;
  return SV_OK;
}
