/* One block as bytes: its grid(s) as an OpenVDB stream and its BONO tree, for the store's data
 * file and for a block moving between ranks. */
#include "supervox/store.h"

#include "sv_vdb.h"

#include <stdlib.h>
#include <string.h>

/* The grid is in the layout lattice's index space (voxel = offset + sample), so the grids of
 * neighbouring supervoxels line up and could be merged voxel for voxel. */
sv_status sv_block_encode(const sv_volume *v, int b, sv_compression compression, int half, sv_block_bytes *out)
{
  sv_vdb_write_options wo;
  sv_vdb_write_options_init(&wo);
  wo.compression = (sv_vdb_compression)compression;
  memset(out, 0, sizeof *out);
  const sv_block *blk = &v->blocks[b];
  const sv_supervoxel *s = &v->layout->sv[blk->supervoxel];
  const int32_t ijk0[3] = {(int32_t)s->offset[0], (int32_t)s->offset[1], (int32_t)s->offset[2]};
  sv_vdb_grid *g[2] = {NULL, NULL};
  sv_status st = sv_vdb_grid_create("values", SV_VDB_FLOAT, s->spacing, s->origin, &g[0]);
  if (st == SV_OK)
    st = sv_vdb_grid_set_dense(g[0], ijk0, s->dims, blk->values, NULL);
  if (st == SV_OK && blk->gradient) {
    st = sv_vdb_grid_create("gradient", SV_VDB_VEC3, s->spacing, s->origin, &g[1]);
    if (st == SV_OK)
      st = sv_vdb_grid_set_dense(g[1], ijk0, s->dims, blk->gradient, NULL);
  }
  /* half floats only where every value fits: beyond ±65504 they would become Inf */
  const size_t n = (size_t)s->dims[0] * (size_t)s->dims[1] * (size_t)s->dims[2];
  sv_vdb_write_options o = wo;
  o.half = half && sv_vdb_max_abs(blk->values, n) <= SV_VDB_HALF_MAX &&
           (!blk->gradient || sv_vdb_max_abs(blk->gradient, 3 * n) <= SV_VDB_HALF_MAX);
  if (st == SV_OK)
    st = sv_vdb_serialize(g, blk->gradient ? 2 : 1, &o, &out->grid, &out->grid_bytes);
  sv_vdb_grid_destroy(&g[0]);
  sv_vdb_grid_destroy(&g[1]);
  if (st == SV_OK && blk->tree)
    st = sv_bono_serialize(blk->tree, &out->tree, &out->tree_bytes);
  if (st != SV_OK)
    sv_block_bytes_free(out);
  return st;
}

void sv_block_bytes_free(sv_block_bytes *b)
{
  free(b->grid);
  free(b->tree);
  memset(b, 0, sizeof *b);
}

sv_status sv_block_decode_grid(const void *grid, size_t bytes, const sv_supervoxel *s, const char *what, sv_block *blk,
                               int64_t *active)
{
  const int32_t ijk0[3] = {(int32_t)s->offset[0], (int32_t)s->offset[1], (int32_t)s->offset[2]};
  sv_vdb_grid *g = NULL;
  sv_status st = sv_vdb_deserialize(grid, bytes, "values", what, &g);
  if (st == SV_OK && sv_vdb_grid_type(g) != SV_VDB_FLOAT)
    st = sv_error(SV_ERR_CORRUPT, "%s: grid 'values' is not a float grid", what);
  if (st == SV_OK)
    st = sv_vdb_grid_get_dense(g, ijk0, s->dims, blk->values, active);
  sv_vdb_grid_destroy(&g);
  if (st == SV_OK && blk->gradient) {
    st = sv_vdb_deserialize(grid, bytes, "gradient", what, &g);
    if (st == SV_OK && sv_vdb_grid_type(g) != SV_VDB_VEC3)
      st = sv_error(SV_ERR_CORRUPT, "%s: grid 'gradient' is not a vec3 grid", what);
    if (st == SV_OK)
      st = sv_vdb_grid_get_dense(g, ijk0, s->dims, blk->gradient, NULL);
    sv_vdb_grid_destroy(&g);
  }
  if (st != SV_OK)
    return st == SV_ERR_NOMEM ? st : sv_error_prefix(SV_ERR_CORRUPT, "%s", what);
  return SV_OK;
}

sv_status sv_block_decode_tree(const void *tree, size_t bytes, const sv_supervoxel *s, const char *what, sv_block *blk)
{
  const sv_status r = sv_bono_deserialize(tree, bytes, what, &blk->tree);
  if (r != SV_OK)
    return r == SV_ERR_NOMEM ? r : sv_error_prefix(SV_ERR_CORRUPT, "%s", what);
  for (int d = 0; d < 3; ++d)
    SV_CHECK(blk->tree->dims[d] == s->dims[d], SV_ERR_CORRUPT, "%s: the tree is for another grid", what);
  return SV_OK;
}
