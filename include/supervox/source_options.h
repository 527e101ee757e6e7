/* supervox: the volume options the commands, control files and in situ share (field, lattice,
 * store), as option-table rows (options.h), parsed into the pipeline's source options. */
#pragma once

#include "supervox/options.h"
#include "supervox/pipeline.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The option row of --allow-outside-pieces (sv_read_options.allow_outside_pieces). */
#define SV_OUTSIDE_PIECES_OPTION(flag)                                                                                 \
  {"allow-outside-pieces", 0, SV_OPTION_FLAG, &(flag), NULL, NULL,                                                     \
   "read pieces and steps a .pvtu or .pvd names by absolute paths or outside its folder", 1, 0}

/* The store the command-line options name (NULL in *out with no_store); max and compression
 * as given to --store-max and --compression. */
SV_API sv_status sv_volume_open_store(const char *dir, int no_store, const char *max, const char *compression, int half,
                            sv_store **out);

/* The volume options the commands share, as given on the command line. */
typedef struct sv_volume_args {
  const char *field, *counts, *resolution, *clip, *gradients;
  int component, step;
  double voxel_size;
  int allow_outside_pieces;
} sv_volume_args;
/* Checks them and fills o (store, leaf and tolerance are left to the caller): SV_ERR_ARG naming
 * the option when one is wrong. */
SV_API sv_status sv_volume_args_parse(const sv_volume_args *a, sv_source_options *o);

/* The option-table rows of the store options, for every command that gets a volume. */
#define SV_VOLUME_STORE_OPTIONS(dir, no_store, max)                                                                    \
  {"store", 0, SV_OPTION_STRING, &(dir), NULL, "DIR",                                                                  \
   "volume store (default $SUPERVOX_STORE, else $XDG_CACHE_HOME/supervox, else ~/.cache/supervox)", 1, 0},             \
      {"no-store", 0, SV_OPTION_FLAG, &(no_store), NULL, NULL, "neither read nor write the store", 1, 0},              \
      {"store-max", 0, SV_OPTION_STRING, &(max), NULL, "SIZE",                                                         \
       "evict least recently used entries beyond SIZE (500M, 2G)", 1, 0}

/* The options that say which volume (field component, time step, lattice, supervoxels, clip):
 * the same for every command that makes one. */
#define SV_VOLUME_LATTICE_OPTIONS(component, step, res, voxel_size, counts, clip, outside)                             \
  {"component", 'c', SV_OPTION_INT, &(component), "-1", "C", "component of a vector or tensor; -1 for the magnitude", -1, 8}, \
      {"step", 't', SV_OPTION_INT, &(step), "0", "N", "time step of a .pvd series", 0, 1e9},                           \
      {"resolution", 'r', SV_OPTION_STRING, &(res), "128", "NxNxN", "samples per axis of the whole lattice (N for all axes)", \
       1, 0},                                                                                                          \
      {"voxel-size", 0, SV_OPTION_DOUBLE, &(voxel_size), "0", "H", "sample spacing in world units instead of --resolution", 0, \
       1e300},                                                                                                         \
      {"supervoxels", 's', SV_OPTION_STRING, &(counts), "auto", "NxNxN",                                               \
       "supervoxels per axis (N for all axes; auto: blocks of about 32 samples a side)", 1, 0},                        \
      {"clip", 0, SV_OPTION_STRING, &(clip), NULL, "BOX", "only xmin,xmax,ymin,ymax,zmin,zmax is resampled (and drawn)", 1, 0}, \
      SV_OUTSIDE_PIECES_OPTION(outside)

#ifdef __cplusplus
}
#endif
