/* What the MPI files share. */
#pragma once

#include "supervox/par.h"
#include "supervox/store.h"

/* MPI_Op "the first value that is not NaN, in rank order" (non-commutative: MPI applies it to
 * the ranks in order), for merging partial blocks: each sample from the lowest rank that has
 * it, which is the first cell by index in the single-process read of the same pieces. Free it
 * with MPI_Op_free. */
sv_status par_first_known_op(MPI_Op *op);
/* A block's count of known samples and their range, from its n values (nonfinite: given). */
void par_block_stats(sv_block *blk, int64_t n, int64_t nonfinite);
/* Collective: every rank's partial blocks (part, NaN where none of its cells holds a sample;
 * NULL: none) merged into the owners' blocks of v, each sample the lowest rank's that knows it
 * (par_merge.c). */
sv_status par_merge_partial(MPI_Comm comm, const sv_layout *l, const int *owner_of, const sv_volume *part,
                            sv_volume *v);
/* Collective: sv_par_render refined in image space (o->image_tolerance > 0; par_refine.c): every
 * rank refines the whole image in lockstep, casting each round's pixels through its own blocks;
 * rgba at the ranks that pass it. rs: this rank's counts; cs: its exchanges. */
sv_status par_render_refined(MPI_Comm comm, const sv_volume *v, const sv_transfer *tf, const sv_camera *cam,
                             const sv_render_options *o, float *rgba, sv_render_stats *rs, sv_par_composite_stats *cs);

/* supervox's own communicator for the caller's (par_comm.c): the first call on a communicator
 * duplicates it (collective) and caches the duplicate on it, later calls return the cached one;
 * the inner communicator itself maps to itself. It returns errors (MPI_ERRORS_RETURN) and is
 * freed when the caller frees theirs: never free it here. */
sv_status par_comm_get(MPI_Comm user_comm, MPI_Comm *inner);
/* par_comm_get with this rank and the rank count: every collective here starts with it. */
sv_status par_comm(MPI_Comm user_comm, MPI_Comm *comm, int *rank, int *size);
/* Inner communicators alive (made and not yet freed), for tests. */
int par_comm_live(void);

/* Keeps the first failing MPI return code of a sequence of calls in *err (MPI_SUCCESS at
 * first); 1 when rc is MPI_SUCCESS (a request was posted). */
static inline int par_keep(int rc, int *err)
{
  if (rc != MPI_SUCCESS && *err == MPI_SUCCESS)
    *err = rc;
  return rc == MPI_SUCCESS;
}
/* SV_OK when rc is MPI_SUCCESS, else SV_ERR_MPI with the message "what fmt says: MPI's own
 * words for rc" (MPI_Error_string). */
sv_status par_mpi_check(int rc, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* Returns that failure from the calling function when an MPI call fails. */
#define PAR_MPI(call, ...) SV_CALL(par_mpi_check((call), __VA_ARGS__))

/* A mesh as one malloc'ed run of bytes for a message, and back (checked against its counts and
 * validated; name goes into messages). */
sv_status par_mesh_pack(const sv_mesh *m, void **bytes, size_t *size);
sv_status par_mesh_unpack(const void *bytes, size_t size, const char *name, sv_mesh **out);

/* Every rank's blocks, in rank order, for planning a repartition: supervoxel, cost, the rank
 * holding it and the rank planned for it, and the load that gives each rank. */
typedef struct par_blocks {
  int nb, room;        /* blocks, and room for that many (splits append) */
  int first;           /* this rank's first block */
  int P;
  int *id, *from, *to;
  int64_t *cost, *load;
} par_blocks;
/* Collective: gathers (supervoxel, cost) of every rank's blocks of v; room for `extra` more. */
sv_status par_gather_costs(MPI_Comm comm, int rank, int P, const sv_volume *v, const int64_t *cost, int extra,
                           par_blocks *out);
void par_blocks_free(par_blocks *b);
/* The most loaded rank's load over the average, less 1; and which rank that is. */
double par_imbalance(const int64_t *load, int P);
int par_most_loaded(const int64_t *load, int P);
/* Greedy whole-block moves (to and load change) until no rank is above the average by more than
 * threshold or no move helps; returns the moves. */
int par_plan(par_blocks *b, double threshold);

/* b's samples, gradients (when both have them) and counts into a, blocks of the same supervoxel
 * (of the same size in l); not the tree. */
void par_copy_samples(sv_block *a, const sv_block *b, const sv_layout *l);

/* A block on the wire: a header, then its grid bytes and tree bytes (sv_block_encode). */
typedef struct block_header {
  int64_t grid_bytes, tree_bytes, active, nonfinite;
  float vmin, vmax;
  int32_t supervoxel, pad;
} block_header;
/* A block coming in: its header, then room for its bytes. */
typedef struct arrival {
  block_header h;
  void *grid, *tree;
} arrival;
/* Block b of v as bytes (uncompressed: they cross a fast network once) and its header. */
sv_status par_block_encode(const sv_volume *v, int b, sv_block_bytes *bytes, block_header *h);
/* An arrival from rank `from` decoded into blk (of the same supervoxel, room made on l). */
sv_status par_block_decode(const arrival *a, int from, sv_block *blk, const sv_layout *l);
