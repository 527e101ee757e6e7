/* The volume options the commands share: see volume_args.h. */
#include "volume_args.h"
#include "cli.h"

#include <stdio.h>
#include <string.h>

sv_status volume_open_store(const char *dir, int no_store, const char *max, const char *compression, int half,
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

int volume_options_parse(const char *cmd, const volume_args *a, sv_source_options *o)
{
  sv_source_options_init(o);
  o->layout.voxel_size = a->voxel_size;
  if ((strcmp(a->counts, "auto") && sv_parse_triple(a->counts, o->layout.counts, "--supervoxels") != SV_OK) ||
      sv_parse_triple(a->resolution, o->layout.resolution, "--resolution") != SV_OK ||
      (a->clip && sv_parse_box(a->clip, o->layout.clip, "--clip") != SV_OK)) {
    cli_say("supervox %s: %s\n", cmd, sv_last_error());
    return 2;
  }
  if (sv_gradients_parse(a->gradients, &o->gradients) != SV_OK) {
    cli_say("supervox %s: --gradients must be none, vertex, central or auto\n", cmd);
    return 2;
  }
  o->layout.has_clip = a->clip != NULL;
  o->field = a->field;
  o->allow_outside_pieces = a->allow_outside_pieces;
  o->component = a->component;
  o->leaf = 8;
  return 0;
}
