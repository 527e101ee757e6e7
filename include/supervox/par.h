/* supervox: the MPI side. Every function here takes the caller's communicator and never talks
 * on it, nor on MPI_COMM_WORLD; MPI must be initialized by the caller.
 *
 * supervox's own communicator: the first call on a communicator duplicates it (MPI_Comm_dup, so
 * that first call is collective over it even for a function that is otherwise not) and caches
 * the duplicate on it as an attribute; every later call on that communicator, or on the
 * duplicate itself, uses the cached one. It is freed when the caller frees their communicator
 * (MPI_Comm_free; the predefined ones at MPI_Finalize). A communicator the caller makes with
 * MPI_Comm_dup of theirs gets its own on first use (the attribute is not copied).
 *
 * Errors: the duplicate returns MPI's errors (MPI_ERRORS_RETURN) instead of aborting, and a
 * failing MPI call becomes SV_ERR_MPI with a message ending in MPI_Error_string's text; the
 * caller's error handler is neither changed nor called. A failure on some ranks only is
 * agreed on as described for each call, where the call says so; an MPI error inside an
 * exchange may leave the partners of the failing rank waiting.
 *
 * Threads: call these from one thread at a time (MPI_THREAD_FUNNELED is enough); the cache of
 * communicators is not locked. Each call below says whether it is collective.
 */
#pragma once

#include "supervox/io.h"
#include "supervox/partition.h"
#include "supervox/render.h"
#include "supervox/mesh.h"
#include "supervox/volume.h"
#include "supervox/store.h"
#include "supervox/surface.h"

#include <mpi.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The resampler's map and statistics (resample.h), by reference only. */
typedef struct sv_resample_map sv_resample_map;
typedef struct sv_resample_stats sv_resample_stats;

/* supervox's own communicator for comm (above), for objects that keep one (the pipeline's
 * sources and frames): collective over comm on its first use, local after. It lives until comm
 * is freed; never free it. */
SV_API sv_status sv_par_comm(MPI_Comm comm, MPI_Comm *inner);

/* Collective over comm. Each rank reads its own contiguous block of the step's pieces (rank r
 * of n reads pieces [P r / n, P (r + 1) / n)), merged into one mesh that keeps its duplicate
 * ghost cells as overlap; a rank without pieces gets an empty mesh. If any rank fails, every
 * rank returns that rank's status with a message "rank R: ..." (the lowest failing rank). */
SV_API sv_status sv_par_read(MPI_Comm comm, const char *path, int step, const sv_read_options *o, sv_mesh **out);

/* A single mesh file over ranks. Collective over comm: rank 0 reads the step whole (o as for
 * sv_dataset_read), cuts its cells into one part per rank (sv_partition_cells by `how`: METIS's
 * vertex-based partition, or coordinate bisection), and sends each rank its piece: its cells
 * and one layer of overlapping cells flagged as duplicate ghosts, with global point ids
 * (sv_partition_piece). Only rank 0 ever holds the whole mesh. *split (NULL at first) keeps
 * rank 0's cell owners: passed back for a later step of a series with as many cells and points,
 * it cuts that step the same way, so maps made for the last step still fit. Free it with
 * sv_par_split_destroy. Failures are agreed on as in sv_par_read. */
typedef struct sv_par_split sv_par_split;
SV_API sv_status sv_par_read_split(MPI_Comm comm, const char *path, int step, const sv_read_options *o,
                                   sv_partition_method how, sv_par_split **split, sv_mesh **out);
SV_API void sv_par_split_destroy(sv_par_split **split);

/* Collective over comm: the status every rank returns after a step that may fail on some.
 * Returns SV_OK if all ranks passed SV_OK; otherwise the lowest failing rank's code, and its
 * message (prefixed "rank R: ") becomes this thread's message on every rank. */
SV_API sv_status sv_par_agree(MPI_Comm comm, sv_status local);

/* ---- volumes over ranks ---- */

/* Which rank owns each supervoxel: an int per supervoxel of the layout, the same on every rank.
 * Round robin over ids spreads the visible supervoxels of a view, which sit together, over the
 * ranks (direct-send compositing); k-d gives each rank a box of supervoxels by recursive
 * bisection of the grid, which binary-swap compositing needs (each rank's part of a ray is
 * one interval). With P ranks not a power of two, the ranks from the largest power of two up
 * each share a box with a partner (rank - that power). */
typedef enum sv_par_ownership { SV_PAR_ROUND_ROBIN = 0, SV_PAR_KD = 1 } sv_par_ownership;
/* owner: l->n ints. Not collective. k-d needs a grid of supervoxels. */
SV_API sv_status sv_par_assign(const sv_layout *l, int nranks, sv_par_ownership how, int *owner);
/* The supervoxels rank owns, ascending (malloc'ed). Not collective. */
SV_API sv_status sv_par_owned(const sv_layout *l, const int *owner, int rank, int **ids, int *n);

/* Collective: the bounds of the union of every rank's mesh (a rank without cells adds none). */
SV_API sv_status sv_par_bounds(MPI_Comm comm, const sv_mesh *m, double b[6]);

/* Collective. This rank's blocks (the supervoxels owner gives it) of field f resampled into layout l,
 * which is the same on every rank. distributed 0: every rank holds the whole mesh, and each
 * resamples its own supervoxels (*map is their map: vertex gradients can use it);
 * distributed 1: each holds its pieces (sv_par_read), resamples the supervoxels its cells
 * meet (*map: the map of those), and the owner of each takes every sample from the lowest rank
 * that has it, so each sample comes from one cell, the one a single process reading all pieces
 * would use. *map may come back NULL (a rank with nothing to fill); map NULL: not kept. The
 * volume's range, active and non-finite counts are of the whole volume; stats (may be NULL)
 * are summed over ranks. */
SV_API sv_status sv_par_resample(MPI_Comm comm, const sv_mesh *m, int distributed, const sv_layout *l, const int *owner,
                                 const sv_field *f, sv_resample_map **map, sv_volume **out, sv_resample_stats *stats);
/* Collective: the same for another time step or field of the same mesh, through the map the
 * first call gave this rank (NULL where it gave none): a gather and, when distributed, the
 * merge. The same volume, bit for bit, as sv_par_resample of that step. */
SV_API sv_status sv_par_resample_again(MPI_Comm comm, const sv_resample_map *map, const sv_mesh *m, int distributed,
                                       const sv_layout *l, const int *owner, const sv_field *f, sv_volume **out);

/* Collective: sets v's range, active and non-finite counts (sv_volume_finish over its blocks)
 * to those of the union of every rank's blocks. */
SV_API sv_status sv_par_volume_totals(MPI_Comm comm, sv_volume *v);

/* Collective: central-difference gradients of this rank's blocks (sv_volume_gradients_central),
 * with the neighbouring supervoxels that other ranks own brought over first, so a sample on a
 * face sees its neighbour across it as in one process: the same gradients, bit for bit. */
SV_API sv_status sv_par_gradients_central(MPI_Comm comm, sv_volume *v, const int *owner);

/* Collective: sample gradients interpolated from vertex gradients vg (sv_vertex_gradients of
 * this rank's mesh m, field f), through the map sv_par_resample gave this rank. Distributed
 * pieces keep one layer of overlapping cells, so a vertex on a piece's boundary sees every cell
 * around it and its gradient has no seam; each sample's gradient then comes, like its value,
 * from the lowest rank whose cells hold it. v: this rank's blocks, which get the gradients.
 * Blocks must be where owner says (v's supervoxels ascending). */
SV_API sv_status sv_par_vertex_gradients(MPI_Comm comm, const sv_resample_map *map, const sv_mesh *m, int distributed,
                                         const sv_field *f, const double *vg, sv_volume *v, const int *owner);

/* Collective: the whole volume at rank root (*out there, a new volume on v's layout with every
 * supervoxel, trees and gradients included; NULL elsewhere), every rank sending its blocks
 * (each supervoxel on exactly one rank, as owners give them) as the store encodes them, after
 * root has made room for all. For what needs the whole volume in one place: a store entry. */
SV_API sv_status sv_par_gather_volume(MPI_Comm comm, const sv_volume *v, int root, sv_volume **out);

/* ---- load repartition ---- */

typedef struct sv_par_balance_stats {
  int moved;                 /* supervoxels that changed rank */
  int loaded;                /* of those, read by this rank from the store instead of sent */
  int64_t bytes_sent;        /* by this rank */
  double imbalance_before;   /* the most loaded rank's load over the average, less 1 */
  double imbalance_after;
  double seconds;
} sv_par_balance_stats;

/* Collective: dynamic load repartition. cost: per block of *v, the samples this frame renders
 * (sv_render_block_costs). When the most loaded rank is more than threshold (GeoFEM: 1/20)
 * above the average, whole supervoxels move from the most to the least loaded rank, greedily,
 * each as its serialized VDB grid with its BONO tree (sv_block_encode), until no move helps;
 * when every rank passes the store entry its volume was loaded from (entry; NULL: none), each
 * rank reads the supervoxels it takes from there instead (all but those cut since), and only
 * the rest is sent;
 * *v is replaced by the rank's new set of blocks and owner (l->n entries, the same on every
 * rank) updated. Moves do not change the picture: compositing orders by depth and supervoxel id. */
SV_API sv_status sv_par_rebalance(MPI_Comm comm, sv_volume **v, int *owner, const int64_t *cost, double threshold,
                                  const sv_store_entry *entry, sv_par_balance_stats *stats);

/* ---- frames over ranks ---- */

/* Collective: cuts supervoxels in two before a repartition, when whole moves cannot balance.
 * Simulates the repartition's greedy plan (the same on every rank, from the gathered costs);
 * while the most loaded rank stays more than threshold above the average, the heaviest
 * supervoxel planned for it is cut across its longest side (sv_layout_split; only if each half
 * keeps 4 cells) by the rank holding it, which counts both halves' costs for this view and
 * transfer function (sv_render_block_costs; tf, cam, o as for the frame) and tells the others;
 * at most max_cuts cuts (a half may be cut again). With a cut, *layout is the new
 * layout (the caller's to free, after every volume on it), *v is replaced by this rank's blocks
 * on it (the first half of a cut block in its place, second halves after them), *owner and
 * *cost (realloc'ed) grow to match, the new supervoxels owned by their holders: then
 * sv_par_rebalance moves the halves. Without one nothing changes and *layout is NULL. The
 * samples are the same, to the bit; the picture changes within rounding (one more
 * compositing step where a ray crosses a cut). */
SV_API sv_status sv_par_split_heavy(MPI_Comm comm, sv_volume **v, int **owner, int64_t **cost, double threshold,
                                    int max_cuts, const sv_transfer *tf, const sv_camera *cam, const sv_render_options *o,
                                    sv_layout **layout, int *ncuts);

typedef struct sv_par_composite_stats {
  int64_t bytes_sent, bytes_received; /* by this rank, to and from other ranks */
  double seconds_exchange, seconds_composite, seconds;
} sv_par_composite_stats;

/* Collective: direct-send compositing. Rank r of P composites rows [H r / P, H (r + 1) / P) of
 * the width x height image from the parts of every rank's sub-images that fall in them (each
 * sent only over its rectangle's rows there), front to back by depth and order; rank root
 * gathers the image into out (premultiplied RGBA; unused elsewhere, may be NULL). The image
 * does not depend on P or on which rank holds which sub-image. */
SV_API sv_status sv_par_composite(MPI_Comm comm, const sv_subimage *subs, int n, int width, int height, int root,
                                  float *out, sv_par_composite_stats *stats);

/* Collective: binary-swap compositing. Each rank composites its own sub-images into one image
 * with the depth of its first fragment per pixel, which is exact only when its supervoxels (the
 * nowned ids in owned) form a box of the grid (k-d ownership; checked, an error otherwise).
 * Ranks from the largest power of two up hand their image to their partner; then in round k
 * each rank swaps half of its rows with rank ^ 2^k and composites the two halves by depth.
 * Rank root gathers the image. The same picture as direct send within rounding. */
SV_API sv_status sv_par_composite_binary_swap(MPI_Comm comm, const sv_layout *l, const int *owned, int nowned,
                                              const sv_subimage *subs, int n, int width, int height, int root,
                                              float *out, sv_par_composite_stats *stats);

typedef enum sv_par_compositing { SV_PAR_DIRECT_SEND = 0, SV_PAR_BINARY_SWAP = 1 } sv_par_compositing;

/* Collective: one frame of the volume spread over ranks (each rank passes its blocks) into
 * rgba at rank root. One rank renders as sv_render does; more cast sub-images and composite
 * them by direct send (the same image within rounding: per-supervoxel compositing instead of
 * one accumulation per ray), composited as `how` says. With o->image_tolerance > 0 (and no
 * o->subimages) the ranks refine the image in lockstep instead, every rank casting each round's
 * pixels through its own blocks and compositing every rank's: the same picture at any number of
 * ranks, one process's decisions without early termination (docs/rendering.md), `how` unused.
 * Every rank must pass the same root (a rank), compositing, image size and refinement options
 * (an error naming a rank that differs, otherwise). stats: counts summed over ranks, times of
 * the slowest rank. */
SV_API sv_status sv_par_render(MPI_Comm comm, const sv_volume *v, const sv_transfer *tf, const sv_camera *cam,
                               const sv_render_options *o, sv_par_compositing how, int root, float *rgba,
                               sv_render_stats *stats, sv_par_composite_stats *cstats);

/* Collective: the union of every rank's surface (each extracted from its own cells) at root, or
 * at every rank when root is -1 (to draw it: every rank casts rays against all of it); the
 * other ranks get an empty surface with the counts. Vertices and triangles in rank order;
 * colours where a rank had none are NaN, normals zero (the triangle's own then); the counts of
 * cells summed. Vertices two ranks share are there twice (a drawing does not mind; a file keeps
 * them apart as pieces would). */
SV_API sv_status sv_par_surface_gather(MPI_Comm comm, const sv_surface *mine, int root, sv_surface *out);

#ifdef __cplusplus
}
#endif
