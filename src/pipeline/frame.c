/* Frames: per-frame costs, cuts and repartition over ranks, then cast and composite. What the
 * repartitions found (the rank of each supervoxel, the cut layout, the moved blocks) persists from
 * frame to frame of one volume, as a renderer that keeps running needs. */
#include "pipeline/pipeline_impl.h"

#include "core/alloc.h"
#include "render/transfer_impl.h"

#include <stdlib.h>
#include <string.h>

struct sv_frame {
  MPI_Comm comm; /* supervox's own of the caller's (sv_par_comm), or MPI_COMM_NULL alone */
  int nranks;
  sv_frame_options o;
  /* over ranks: the volume being rendered (the source's, or after repartitions this rank's new
   * blocks), where each supervoxel is rendered, and of which source volume */
  sv_volume *v;
  int *owner;
  int64_t generation;    /* of the source's volume (unique in the process: not its address) */
  int balanced;          /* a repartition was made for this view and transfer function */
  sv_camera balanced_cam;
  uint64_t balanced_tf;  /* the transfer function's serial */
};

void sv_frame_options_init(sv_frame_options *o)
{
  memset(o, 0, sizeof *o);
  sv_render_options_init(&o->render);
  o->compositing = SV_PAR_DIRECT_SEND;
  o->rebalance = 1;
  o->imbalance = 0.05;
  o->max_cuts = -1;
}

sv_status sv_frame_create(MPI_Comm comm, const sv_frame_options *o, sv_frame **out)
{
  *out = NULL;
  SV_CHECK(o && (o->compositing == SV_PAR_DIRECT_SEND || o->compositing == SV_PAR_BINARY_SWAP), SV_ERR_ARG,
           "no such compositing (%d)", o ? (int)o->compositing : -1);
  SV_CHECK(o->imbalance >= 0 && o->imbalance <= 1e6, SV_ERR_ARG, "imbalance %g is not in [0, 1e6]", o->imbalance);
  SV_CHECK(o->max_cuts >= -1, SV_ERR_ARG, "max_cuts %d is below -1", o->max_cuts);
  sv_frame *f;
  SV_CALL(SV_CALLOC(f, 1, "a frame"));
  f->o = *o;
  f->comm = MPI_COMM_NULL;
  f->nranks = 1;
  int up = 0, size = 1;
  sv_status st = SV_OK;
  if (comm != MPI_COMM_NULL && MPI_Initialized(&up) == MPI_SUCCESS && up &&
      MPI_Comm_size(comm, &size) == MPI_SUCCESS && size > 1) {
    st = sv_par_comm(comm, &f->comm);
    f->nranks = size;
  }
  if (st == SV_OK && f->nranks > 1)
    st = sv_par_agree(f->comm, o->root >= 0 && o->root < size ? SV_OK
                                                               : sv_error(SV_ERR_ARG, "root %d is not a rank (0..%d)",
                                                                          o->root, size - 1));
  if (st != SV_OK) {
    sv_frame_destroy(&f);
    return st;
  }
  *out = f;
  return SV_OK;
}

void sv_frame_destroy(sv_frame **fp)
{
  sv_frame *f = fp ? *fp : NULL;
  if (!f)
    return;
  sv_volume_destroy(&f->v);
  free(f->owner);
  free(f);
  *fp = NULL;
}

void sv_frame_set_render(sv_frame *f, const sv_render_options *o)
{
  if (memcmp(&f->o.render, o, sizeof *o)) {
    f->o.render = *o;
    f->balanced = 0; /* the costs were of the other options */
  }
}

/* A new volume of the source: rendered where it was resampled, until a repartition moves it. */
static sv_status take_volume(sv_frame *f, const sv_source *s, const sv_volume *v)
{
  SV_CHECK(pl_source_ranks(s) == f->nranks, SV_ERR_ARG, "%s: the source is over %d rank(s), the frame over %d",
           sv_source_name(s), pl_source_ranks(s), f->nranks);
  if (f->nranks > 1) { /* what can fail first: the frame keeps its last volume until then */
    const sv_layout *l = sv_source_layout(s);
    int *o = realloc(f->owner, sizeof(int) * (size_t)(l->n + 1));
    SV_CHECK(o, SV_ERR_NOMEM, "out of memory for supervoxel owners");
    f->owner = o;
    memcpy(f->owner, sv_source_owners(s), sizeof(int) * (size_t)l->n);
  }
  sv_volume_destroy(&f->v);
  f->v = sv_volume_retain(v);
  f->generation = pl_source_generation(s);
  f->balanced = 0;
  return SV_OK;
}

/* 1 on every rank when cond holds on every rank (a choice that decides which collectives run). */
static sv_status everywhere(const sv_frame *f, int *cond)
{
  if (f->nranks <= 1)
    return SV_OK;
  const int rc = MPI_Allreduce(MPI_IN_PLACE, cond, 1, MPI_INT, MPI_MIN, f->comm);
  return rc == MPI_SUCCESS ? SV_OK : sv_error(SV_ERR_MPI, "a frame's agreement over the ranks failed (MPI error %d)", rc);
}

/* Moves supervoxels (cutting the heaviest first when whole moves cannot balance) off ranks that
 * would render more than 1 + imbalance times the average, for this view and transfer function. */
static sv_status rebalance(sv_frame *f, sv_source *s, const sv_transfer *tf, const sv_camera *cam,
                           sv_frame_stats *stats)
{
  int same = f->balanced && f->balanced_tf == tf->serial && !memcmp(&f->balanced_cam, cam, sizeof *cam);
  SV_CALL(everywhere(f, &same));
  if (same)
    return SV_OK; /* the same view again: the balance found for it holds */
  const double t = sv_time_now();
  int64_t *cost = malloc(sizeof(int64_t) * (size_t)(f->v->nblocks + 1));
  sv_status st = cost ? sv_render_block_costs(f->v, tf, cam, &f->o.render, cost)
                      : sv_error(SV_ERR_NOMEM, "out of memory for supervoxel costs");
  st = sv_par_agree(f->comm, st);
  if (st == SV_OK && f->o.max_cuts != 0) {
    sv_layout *cut = NULL; /* the new volume holds it */
    st = sv_par_split_heavy(f->comm, &f->v, &f->owner, &cost, f->o.imbalance,
                            f->o.max_cuts < 0 ? 2 * f->nranks : f->o.max_cuts, tf, cam, &f->o.render, &cut,
                            &stats->cuts);
    sv_layout_destroy(&cut);
  }
  if (st == SV_OK) /* blocks the store has are loaded there rather than sent */
    st = sv_par_rebalance(f->comm, &f->v, f->owner, cost, f->o.imbalance, pl_source_entry(s), &stats->balance);
  free(cost);
  if (st == SV_OK) { /* pieces over ranks resample their next step straight into this balance */
    pl_source_take_owners(s, f->owner, f->v->layout->n);
    f->balanced = 1;
    f->balanced_cam = *cam;
    f->balanced_tf = tf->serial;
  }
  stats->seconds_balance = sv_time_now() - t;
  return st;
}

sv_status sv_frame_render(sv_frame *f, sv_source *s, const sv_transfer *tf, const sv_camera *cam, float *rgba,
                          sv_frame_stats *stats)
{
  sv_frame_stats local;
  if (!stats)
    stats = &local;
  memset(stats, 0, sizeof *stats);
  const double t = sv_time_now();
  const sv_volume *v = pl_source_volume(s);
  SV_CHECK(v, SV_ERR_ARG, "%s: no volume to render yet (sv_source_volume first)", sv_source_name(s));
  int kept = f->v && f->generation == pl_source_generation(s);
  SV_CALL(everywhere(f, &kept));
  if (!kept)
    SV_CALL(f->nranks > 1 ? sv_par_agree(f->comm, take_volume(f, s, v)) : take_volume(f, s, v));
  if (f->nranks > 1 && f->o.rebalance && f->o.compositing == SV_PAR_DIRECT_SEND)
    SV_CALL(rebalance(f, s, tf, cam, stats));
  sv_status st;
  if (f->nranks > 1)
    st = sv_par_render(f->comm, f->v, tf, cam, &f->o.render, f->o.compositing, f->o.root, rgba, &stats->render,
                       &stats->composite);
  else
    st = sv_render(f->v, tf, cam, &f->o.render, rgba, &stats->render);
  stats->seconds = sv_time_now() - t;
  return st;
}
