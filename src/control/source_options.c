/* The volume options the commands share (source_options.h). */
#include "supervox/source_options.h"

#include <stdio.h>
#include <string.h>

sv_status sv_volume_open_store(const char *dir, int no_store, const char *max, const char *compression, int half,
                            sv_store **out)
{
  *out = NULL;
  if (no_store)
    return SV_OK;
  sv_store_options so;
  sv_store_options_init(&so);
  so.dir = dir;
  so.half = half;
  if (max)
    SV_CALL(sv_parse_size(max, &so.max_bytes));
  SV_CALL(sv_compression_parse(compression, &so.compression));
  return sv_store_open(&so, out);
}

sv_status sv_volume_args_parse(const sv_volume_args *a, sv_source_options *o)
{
  sv_source_options_init(o);
  o->layout.voxel_size = a->voxel_size;
  if ((strcmp(a->counts, "auto") && sv_parse_triple(a->counts, o->layout.counts, "--supervoxels") != SV_OK) ||
      sv_parse_triple(a->resolution, o->layout.resolution, "--resolution") != SV_OK ||
      (a->clip && sv_parse_box(a->clip, o->layout.clip, "--clip") != SV_OK))
    return SV_ERR_ARG; /* the message names the option */
  SV_CHECK(sv_gradients_parse(a->gradients, &o->gradients) == SV_OK, SV_ERR_ARG,
           "--gradients must be none, vertex, central or auto");
  o->layout.has_clip = a->clip != NULL;
  o->field = a->field;
  o->allow_outside_pieces = a->allow_outside_pieces;
  o->component = a->component;
  o->leaf = 8;
  return SV_OK;
}
