/* A resampled volume for a command: loaded from the store when it holds one for exactly this
 * input, field, layout and options, else read, resampled (or imported from a .vdb grid), given
 * its trees and written to the store. Each stage's time is reported. */
#pragma once

#include "supervox/gradient.h"
#include "supervox/layout.h"
#include "supervox/resample.h"
#include "supervox/store.h"

#include "supervox/par.h"

#include <mpi.h>

typedef struct volume_request {
  const char *path;          /* a mesh (.vtu, .pvtu, .pvd, .vtk) or a .vdb file */
  const char *field;         /* array name, or grid name in a .vdb */
  int component;             /* -1: magnitude */
  int step;
  sv_layout_options layout;
  const char *gradients;     /* "none", "vertex", "central", "auto" */
  int leaf;
  double tol;
  sv_store *store;           /* NULL: no store */
  int half;                  /* the store writes 16-bit floats */
  /* more than one rank: each gets the blocks of the supervoxels it owns (sv_par_owner), from
   * its pieces of a .pvtu or from the whole file; comm is then the job's ranks */
  int nranks;
  MPI_Comm comm;
  sv_par_ownership ownership;  /* which rank owns which supervoxel */
  int partition;               /* a single mesh file over ranks: rank 0 cuts it into pieces by this
                                  sv_partition_method (sv_par_read_split), or -1: every rank reads it */
  int allow_outside_pieces;    /* sv_read_options.allow_outside_pieces */
} volume_request;

typedef struct volume_result {
  sv_volume *v;
  const sv_layout *layout;
  int from_store;            /* loaded from the store */
  int stored;                /* written to the store in this call */
  int store_failed;          /* the store was to be written and could not be (a warning said why) */
  int is_grid;               /* the input was a .vdb grid */
  int distributed;           /* each rank holds only its pieces of the mesh */
  int key_global;            /* key names the volume as a single process would: the store may take it */
  sv_key key;
  sv_resample_stats stats;   /* when resampled */
  double time;               /* of the step */
  const char *gradients_used;/* "none", "vertex" or "central" (as resampled), or the request's when loaded */
  double t_fingerprint, t_read, t_hash, t_resample, t_gradients, t_bono, t_load, t_store;
  /* owned */
  sv_layout *own_layout;
  sv_store_entry *entry;
  sv_mesh *mesh;
  sv_resample_map *map;
  sv_coloring *coloring;     /* of the mesh's elements, for vertex gradients */
  int *owner;                /* more than one rank: the rank of each supervoxel */
  sv_par_split *split;       /* a single file cut over ranks: how, for the next step */
} volume_result;

/* SV_OK with *out filled, or a failure with its message. A damaged store entry is reported
 * as a warning, removed, and rebuilt; a failure to write the store is a warning. */
sv_status volume_get(const volume_request *r, volume_result *out);
void volume_result_free(volume_result *r);
/* The volume of another time step (r->step) of the same request: when out was resampled in
 * this process, through its map (and coloring), after checking that the step has the same
 * cells; else (from the store, a grid) the whole way. Collective under MPI. */
sv_status volume_next_step(const volume_request *r, volume_result *out);

/* 1 if path starts with OpenVDB's magic number. */
int is_vdb_file(const char *path);

/* The store the command-line options name (NULL in *out with no_store); max and compression
 * as given to --store-max and --compression. */
sv_status volume_open_store(const char *dir, int no_store, const char *max, const char *compression, int half,
                            sv_store **out);

/* The volume options the commands share, as given on the command line. */
typedef struct volume_args {
  const char *field, *counts, *resolution, *clip, *gradients;
  int component, step;
  double voxel_size;
  int allow_outside_pieces;
} volume_args;
/* Checks them and fills rq (store, half, leaf and tolerance are left to the caller). On a
 * usage error prints "supervox CMD: ..." and returns 2; else 0. */
int volume_request_parse(const char *cmd, const char *path, const volume_args *a, volume_request *rq);

/* The option-table rows of the store options, for every command that gets a volume. */
#define VOLUME_STORE_OPTIONS(dir, no_store, max)                                                            \
  {"store", 0, CLI_STRING, &(dir), NULL, "DIR",                                                           \
   "volume store (default $SUPERVOX_STORE, else $XDG_CACHE_HOME/supervox, else ~/.cache/supervox)", 1, 0},  \
      {"no-store", 0, CLI_FLAG, &(no_store), NULL, NULL, "neither read nor write the store", 1, 0},        \
      {"store-max", 0, CLI_STRING, &(max), NULL, "SIZE",                                                   \
       "evict least recently used entries beyond SIZE (500M, 2G)", 1, 0}

/* The options that say which volume (field component, time step, lattice, supervoxels, clip):
 * the same for every command that makes one. */
#define VOLUME_LATTICE_OPTIONS(component, step, res, voxel_size, counts, clip, outside)                     \
  {"component", 'c', CLI_INT, &(component), "-1", "C", "component of a vector or tensor; -1 for the magnitude", -1, 8}, \
      {"step", 't', CLI_INT, &(step), "0", "N", "time step of a .pvd series", 0, 1e9},                     \
      {"resolution", 'r', CLI_STRING, &(res), "128", "NxNxN", "samples per axis of the whole lattice (N for all axes)", \
       1, 0},                                                                                             \
      {"voxel-size", 0, CLI_DOUBLE, &(voxel_size), "0", "H", "sample spacing in world units instead of --resolution", 0, \
       1e300},                                                                                            \
      {"supervoxels", 's', CLI_STRING, &(counts), "auto", "NxNxN",                                         \
       "supervoxels per axis (N for all axes; auto: blocks of about 32 samples a side)", 1, 0},           \
      {"clip", 0, CLI_STRING, &(clip), NULL, "BOX", "only xmin,xmax,ymin,ymax,zmin,zmax is resampled (and drawn)", 1, 0}, \
      CLI_OUTSIDE_PIECES_OPTION(outside)

