/* Blocks as messages between ranks: the store's own encoding (a VDB stream with the BONO tree)
 * behind a header that lets the receiver allocate before the bytes come. */
#include "par/par_impl.h"

#include <limits.h>
#include <stdio.h>

sv_status par_block_encode(const sv_volume *v, int b, sv_block_bytes *bytes, block_header *h)
{
  const sv_block *blk = &v->blocks[b];
  SV_CALL(sv_block_encode(v, b, SV_COMPRESSION_NONE, 0, bytes));
  SV_CHECK(bytes->grid_bytes <= INT_MAX && bytes->tree_bytes <= INT_MAX, SV_ERR_RANGE,
           "supervoxel %d: more than 2 GB to send", blk->supervoxel);
  *h = (block_header){(int64_t)bytes->grid_bytes, (int64_t)bytes->tree_bytes, blk->active, blk->nonfinite,
                      blk->vmin, blk->vmax, blk->supervoxel, 0};
  return SV_OK;
}

sv_status par_block_decode(const arrival *a, int from, sv_block *blk, const sv_layout *l)
{
  const sv_supervoxel *sv = &l->sv[blk->supervoxel];
  char what[96];
  snprintf(what, sizeof what, "supervoxel %d from rank %d", blk->supervoxel, from);
  int64_t active = -1;
  SV_CALL(sv_block_decode_grid(a->grid, (size_t)a->h.grid_bytes, sv, what, blk, &active));
  if (a->h.tree_bytes)
    SV_CALL(sv_block_decode_tree(a->tree, (size_t)a->h.tree_bytes, sv, what, blk));
  SV_CHECK(active == a->h.active && blk->supervoxel == a->h.supervoxel, SV_ERR_CORRUPT,
           "%s: %lld active samples arrived, %lld were sent", what, (long long)active, (long long)a->h.active);
  blk->active = a->h.active;
  blk->nonfinite = a->h.nonfinite;
  blk->vmin = a->h.vmin;
  blk->vmax = a->h.vmax;
  return SV_OK;
}
