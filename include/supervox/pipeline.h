/* supervox: the way from an input to a picture, as one library API for the command, the server
 * and simulations.
 *
 *   sv_cache   resident volumes under a byte budget (least recently used go first), keyed as
 *              the store keys them, so a process that keeps running answers a new viewpoint or
 *              transfer function from memory;
 *   sv_source  an input (a .vtu, .pvtu, .pvd, .vtk or .vdb file, or a mesh in memory) with the
 *              field, component, step, lattice and store options: it yields the volume of a
 *              step and field, from the cache, the store, or by resampling (and then writes the
 *              store), and says where it came from and what each stage cost; a new step or field
 *              of a mesh it has mapped costs a gather;
 *   sv_frame   one picture of a source's volume: per-frame costs, cuts and load repartition
 *              over ranks, ray casting and compositing.
 *
 * Communicators: a source and a frame work over the communicator given to their create call
 * (MPI_COMM_NULL, or MPI not initialized, means alone), through supervox's own communicator
 * cached on it (sv_par_comm, par.h): the caller's communicator must outlive the object. Each
 * function says whether it is collective; a collective call's failure on one rank is returned
 * on every rank (the lowest failing rank's message). Calls that are not collective must still
 * be made alike on every rank (the same field, the same mesh's parts).
 *
 * Lifetimes: every object is made by its create call and freed by its destroy call (NULL is
 * fine); an object keeps references to what it uses (a source to its cache and store, a
 * returned volume to its layout), so they may be destroyed in any order. Volumes are reference
 * counted (volume.h): a volume returned by sv_source_volume stays valid until the next call on
 * that source or its destruction; sv_volume_retain keeps it longer.
 */
#pragma once

#include "supervox/layout.h"
#include "supervox/mesh.h"
#include "supervox/par.h"
#include "supervox/render.h"
#include "supervox/surface.h"
#include "supervox/resample.h"
#include "supervox/store.h"
#include "supervox/volume.h"

#include <mpi.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ---- choices ---- */

/* How a single mesh file (not pieces) goes over ranks. */
typedef enum sv_distribution {
  SV_DISTRIBUTE_METIS = 0, /* rank 0 reads it and sends each rank a METIS piece (one layer of overlap) */
  SV_DISTRIBUTE_RCB,       /* the same by coordinate bisection */
  SV_DISTRIBUTE_REPLICATE  /* every rank reads the whole file */
} sv_distribution;
SV_API sv_status sv_distribution_parse(const char *text, sv_distribution *out); /* "metis", "rcb", "replicate" */
SV_API const char *sv_distribution_name(sv_distribution d);
SV_API sv_status sv_ownership_parse(const char *text, sv_par_ownership *out);       /* "round-robin", "kd" */
SV_API sv_status sv_compositing_parse(const char *text, sv_par_compositing *out);   /* "direct", "binary-swap" */
SV_API const char *sv_compositing_name(sv_par_compositing c);

/* ---- resident volumes ---- */

typedef struct sv_cache sv_cache;
typedef struct sv_cache_stats {
  size_t bytes, budget;
  int volumes;
  int64_t hits, misses, evictions;
} sv_cache_stats;

/* A cache keeping at most `budget` bytes of volumes (0: none is kept). Not collective; each
 * process (rank) has its own and keeps its own blocks. Thread safe. */
SV_API sv_status sv_cache_create(size_t budget, sv_cache **out);
SV_API void sv_cache_destroy(sv_cache **c);
/* The volume under key (a new reference for the caller, who destroys it), or NULL. */
SV_API sv_volume *sv_cache_get(sv_cache *c, const sv_key *key);
/* Keeps v (a new reference) under key, evicting the least recently used beyond the budget; a
 * volume larger than the whole budget is not kept (SV_OK). SV_ERR_NOMEM when the table cannot
 * grow (nothing kept, nothing lost). */
SV_API sv_status sv_cache_put(sv_cache *c, const sv_key *key, const sv_volume *v);
SV_API void sv_cache_stats_get(sv_cache *c, sv_cache_stats *out);

/* ---- sources ---- */

typedef struct sv_source sv_source;

typedef struct sv_source_options {
  const char *field;          /* array name (a grid's name in a .vdb); required */
  int component;              /* -1: the magnitude of a vector (the value of a scalar) */
  sv_layout_options layout;   /* lattice, supervoxels, clip window */
  sv_gradients gradients;
  int leaf;                   /* BONO leaf size (a power of two, 2..64; 0: 8) */
  double tol;                 /* BONO homogeneity tolerance */
  sv_store *store;            /* NULL: no store; the source keeps a reference */
  sv_cache *cache;            /* NULL: nothing resident beyond the source's last volume */
  sv_par_ownership ownership; /* over ranks: which rank resamples which supervoxel */
  sv_distribution distribution;
  int allow_outside_pieces;   /* sv_read_options.allow_outside_pieces */
} sv_source_options;
SV_API void sv_source_options_init(sv_source_options *o);

/* Seconds spent in each stage of getting a volume. */
typedef struct sv_stage_times {
  double fingerprint, read, hash, resample, gradients, bono, load, store;
} sv_stage_times;
/* Their sum: the time before the volume is there to render. */
SV_API double sv_stage_times_total(const sv_stage_times *t);
/* a += b, stage by stage (the steps of a series). */
SV_API void sv_stage_times_add(sv_stage_times *a, const sv_stage_times *b);

/* Where a volume came from. */
typedef enum sv_origin {
  SV_ORIGIN_RESAMPLED = 0, /* resampled from the mesh (or imported from a .vdb grid) in this call */
  SV_ORIGIN_STORE,         /* loaded from the store */
  SV_ORIGIN_RESIDENT,      /* the cache (or the source) had it in memory */
  SV_ORIGIN_GATHERED       /* a new step or field of a mapped mesh: read and gathered through the map */
} sv_origin;
SV_API const char *sv_origin_name(sv_origin o);

typedef struct sv_source_report {
  sv_origin origin;
  int stored;              /* written to the store in this call */
  int store_failed;        /* the store was to be written and could not be (a warning said why) */
  int is_grid;             /* the input is a .vdb grid */
  int distributed;         /* each rank holds only its pieces of the mesh */
  int split;               /* a single file was cut into pieces over the ranks */
  sv_gradients gradients;  /* made (vertex or central), or asked for when loaded */
  double time;             /* of the step */
  sv_key key;              /* the volume's key in the store and the cache */
  sv_resample_stats stats; /* when resampled */
  size_t map_bytes;        /* of the resampling map kept for the next step or field (0: none) */
  sv_stage_times seconds;  /* spent in each stage by this call */
} sv_source_report;

/* Collective over comm. A file (.vtu, .pvtu, .pvd, .vtk, .vdb by its content). Nothing is read
 * beyond what checks the file (the dataset's structure); the volume comes with sv_source_volume. */
SV_API sv_status sv_source_create_file(MPI_Comm comm, const char *path, const sv_source_options *o, sv_source **out);
/* Collective over comm. A mesh in memory that the caller owns and keeps unchanged while the
 * source uses it (each rank its own part, its duplicate ghost cells flagged, when comm has more
 * than one rank; or the whole mesh on every rank). `name` names it in messages and the store.
 * After the simulation changes the mesh's values, sv_source_set_mesh says so. */
SV_API sv_status sv_source_create_mesh(MPI_Comm comm, const sv_mesh *m, const char *name, const sv_source_options *o,
                                       sv_source **out);
/* On every rank alike (no communication). A new mesh (a new time step, same or other cells) for
 * a source made from memory; the old one may be freed once this returns. The next volume is a
 * gather through the map when the points and cells are the same, bit for bit, else resampled. */
SV_API sv_status sv_source_set_mesh(sv_source *s, const sv_mesh *m, double time);
SV_API void sv_source_destroy(sv_source **s);

/* Collective. The volume of the options' field and component at `step` (a file's step; 0 for a
 * mesh in memory), this rank's blocks over ranks. Valid until the next call on s. */
SV_API sv_status sv_source_volume(sv_source *s, int step, const sv_volume **out);
/* On every rank alike (no communication). Another field (or component) for the following
 * sv_source_volume calls. A failure here (out of memory) on some rank makes the next
 * sv_source_volume fail on every rank; select again then. */
SV_API sv_status sv_source_select(sv_source *s, const char *field, int component);
/* Time steps of the input (1 for a single file or a mesh in memory). */
SV_API int sv_source_steps(const sv_source *s);
/* What the last sv_source_volume did. */
SV_API const sv_source_report *sv_source_last(const sv_source *s);
/* The layout of the last volume (NULL before one), and over ranks the rank that holds each
 * supervoxel: where it was resampled or loaded, or where a frame's repartition moved it (NULL
 * alone). */
SV_API const sv_layout *sv_source_layout(const sv_source *s);
SV_API const int *sv_source_owners(const sv_source *s);
/* The mesh the last volume was resampled or gathered from in this process (NULL when it came
 * from the store, a grid or the cache, and after sv_source_set_mesh until the next volume). */
SV_API const sv_mesh *sv_source_mesh(const sv_source *s);
SV_API const char *sv_source_name(const sv_source *s);
/* Collective. The surface spec asks for (supervox/surface.h) on the cells of step: each rank
 * extracts from its own cells (its pieces of a .pvtu, its part of a mesh in memory; a file of
 * one piece, and any mesh's boundary (pieces would add the faces between them): rank 0 alone; the volume's cells when they hold the arrays it reads, else read
 * once and kept for the next surface of the step), joined over the ranks at root, or at every
 * rank with root -1 (sv_par_surface_gather); alone, the surface itself. */
SV_API sv_status sv_source_surface(sv_source *s, int step, const sv_surface_spec *spec, int root, sv_surface *out);
/* 1 when path starts with OpenVDB's magic number (a .vdb file, whatever its name). */
SV_API int sv_file_is_vdb(const char *path);

/* ---- frames ---- */

typedef struct sv_frame sv_frame;

typedef struct sv_frame_options {
  sv_render_options render;
  sv_par_compositing compositing; /* over ranks */
  int rebalance;                  /* over ranks (direct send): move supervoxels off overloaded ranks before each frame */
  double imbalance;               /* ... that render more than 1 + imbalance times the average (0.05) */
  int max_cuts;                   /* supervoxels a repartition may cut in two per frame (-1: twice the ranks) */
  int root;                       /* the rank that receives the image */
} sv_frame_options;
SV_API void sv_frame_options_init(sv_frame_options *o);

typedef struct sv_frame_stats {
  sv_render_stats render;
  sv_par_composite_stats composite;
  sv_par_balance_stats balance;
  int cuts;                       /* supervoxels cut in two before this frame */
  double seconds, seconds_balance;
} sv_frame_stats;

/* Collective over comm (MPI_COMM_NULL: alone). */
SV_API sv_status sv_frame_create(MPI_Comm comm, const sv_frame_options *o, sv_frame **out);
SV_API void sv_frame_destroy(sv_frame **f);
/* On every rank alike (no communication). The ray-casting options of the following frames (a
 * server's requests differ in shading, steps, jitter); the balance found is kept only for the
 * same options. */
SV_API void sv_frame_set_render(sv_frame *f, const sv_render_options *o);
/* Collective. One image of the source's last volume (sv_source_volume first) through transfer
 * function tf from camera cam: premultiplied RGBA, cam->width x cam->height floats x 4, into
 * rgba at the root rank (unused elsewhere, may be NULL). Repartitions persist from frame to
 * frame of the same volume; a new volume starts from the source's owners. */
SV_API sv_status sv_frame_render(sv_frame *f, sv_source *s, const sv_transfer *tf, const sv_camera *cam, float *rgba,
                                 sv_frame_stats *stats);

/* The library's version, "MAJOR.MINOR.PATCH". */
SV_API const char *sv_version(void);

#ifdef __cplusplus
}
#endif
