/* What the pipeline's files share: the request a source makes of its input, and its state. */
#pragma once

#include "supervox/gradient.h"
#include "supervox/log.h"
#include "supervox/pipeline.h"

#include <mpi.h>

/* One volume asked of an input. */
typedef struct pl_request {
  const char *path;          /* a mesh (.vtu, .pvtu, .pvd, .vtk) or a .vdb file; NULL for a mesh in memory */
  const sv_mesh *memory;     /* a mesh in memory (not owned), or NULL */
  const char *name;          /* the input's name in messages and the store */
  double memory_time;        /* its time */
  const char *field;         /* array name, or grid name in a .vdb */
  int component;             /* -1: magnitude */
  int step;
  sv_layout_options layout;
  sv_gradients gradients;
  int leaf;
  double tol;
  sv_store *store;           /* NULL: no store */
  sv_cache *cache;           /* NULL: none */
  int half;                  /* the store writes 16-bit floats */
  /* more than one rank: each gets the blocks of the supervoxels it owns (sv_par_owner), from
   * its pieces of a .pvtu or from the whole file; comm is then the job's ranks */
  int nranks;
  MPI_Comm comm;
  sv_par_ownership ownership;
  int partition;             /* a single mesh file over ranks: rank 0 cuts it into pieces by this
                                sv_partition_method (sv_par_read_split), or -1: every rank reads it */
  int allow_outside_pieces;
} pl_request;

/* The volume of a request and what made it. */
typedef struct pl_result {
  sv_volume *v;
  const sv_layout *layout;   /* the volume's (a reference the volume holds) */
  sv_origin origin;
  int from_store;            /* loaded from the store */
  int from_cache;            /* found in the resident cache */
  int stored, store_failed, is_grid, distributed;
  int key_global;            /* key names the volume as a single process would: the store may take it */
  sv_key key;
  sv_resample_stats stats;
  double time;
  sv_gradients gradients_used;
  sv_stage_times t;
  /* owned */
  sv_layout *own_layout;
  sv_store_entry *entry;
  sv_mesh *mesh;             /* read from the file (NULL for a mesh in memory) */
  const sv_mesh *use;        /* the mesh resampled: mesh, or the one in memory */
  sv_resample_map *map;
  sv_coloring *coloring;
  int *owner;                /* more than one rank: the rank of each supervoxel */
  sv_par_split *split;
  sv_key geometry;           /* of use's points and cells when mapped: what a next step must match */
} pl_result;

/* A source (source.c): its input, options and last volume. */
struct sv_source {
  MPI_Comm comm;        /* supervox's own of the caller's (sv_par_comm), or MPI_COMM_NULL alone */
  int nranks;
  char *path, *name, *field;
  const sv_mesh *memory;
  double memory_time;
  int memory_changed;   /* sv_source_set_mesh or sv_source_select since the last volume */
  int mesh_replaced;    /* sv_source_set_mesh since the last volume: res.use may be gone */
  sv_status pending;    /* a failure of a local call (select) the next collective one agrees on */
  sv_source_options o;  /* o.field points at field; o.store and o.cache are references */
  int steps;
  int have, step;       /* res holds the volume of step (and the field) */
  pl_result res;
  sv_source_report rep;
  int64_t generation;
  /* surfaces (source_surface.c): this rank's cells of step surface_step (-1: none) with the
   * arrays named in surface_arrays, read for them; NULL for a mesh in memory or a rank without cells */
  sv_mesh *surface_mesh;
  int surface_step;
  char surface_arrays[520];
  /* and what the surfaces of cells read for them keep for the next ones (interval structures):
   * of the read cache_cells names (minus its count), never of the volume's cells (they live with
   * the volume) or a mesh in memory (its values change in place) */
  sv_surface_cache *surface_cache;
  int64_t cache_cells, surface_reads;
};

/* source_get.c: SV_OK with *out filled, or a failure with its message. A damaged store entry is
 * reported as a warning, removed, and rebuilt; a failure to write the store is a warning.
 * Collective over r->comm with more than one rank. */
sv_status pl_get(const pl_request *r, pl_result *out);
void pl_result_free(pl_result *r);
/* The volume of another step or field of the same input: through out's map (and coloring) when
 * out was resampled in this process and the cells did not change; else the whole way. */
sv_status pl_next(const pl_request *r, pl_result *out);
/* The store entry a frame's repartition may load blocks from (NULL when not from the store). */
const sv_store_entry *pl_source_entry(const sv_source *s);
/* Over ranks, for the next step of pieces: where the frames found the balance. */
void pl_source_take_owners(sv_source *s, const int *owner, int n);
/* A number unique in the process to the source's current volume (changes with every volume). */
int64_t pl_source_generation(const sv_source *s);
/* The ranks the source works over (1 alone). */
int pl_source_ranks(const sv_source *s);
/* The source's last volume, or NULL. */
const sv_volume *pl_source_volume(const sv_source *s);
