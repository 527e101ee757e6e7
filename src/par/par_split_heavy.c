/* Splitting supervoxels for load repartition: when whole moves cannot bring the most loaded
 * rank near the average (its cost sits in a few heavy supervoxels), the heaviest of them is cut
 * in two along its longest side, as the GeoFEM paper moves subvolumes, and the plan goes on
 * with the halves. Every rank simulates the same plan from the same gathered costs; only the
 * rank holding a block cuts it and tells the others what its halves cost. */
#include "par/par_impl.h"
#include "supervox/render.h"

#include "core/alloc.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* The box [lo, lo + dd) of src (dims sd), ncomp floats a sample, into dst (dims dd). */
static void copy_box(const float *src, const int32_t sd[3], const int32_t lo[3], float *dst, const int32_t dd[3],
                     int ncomp)
{
  for (int32_t k = 0; k < dd[2]; ++k)
    for (int32_t j = 0; j < dd[1]; ++j) {
      const size_t s = ((size_t)(lo[2] + k) * sd[1] + (size_t)(lo[1] + j)) * sd[0] + (size_t)lo[0];
      const size_t d = ((size_t)k * dd[1] + (size_t)j) * dd[0];
      memcpy(dst + d * ncomp, src + s * ncomp, sizeof(float) * (size_t)dd[0] * ncomp);
    }
}

static void block_stats(sv_block *b, const int32_t d[3])
{
  const size_t n = (size_t)d[0] * d[1] * d[2];
  b->active = 0;
  b->vmin = b->vmax = NAN;
  for (size_t i = 0; i < n; ++i) {
    const float x = b->values[i];
    if (x != x)
      continue;
    b->vmin = b->active && b->vmin <= x ? b->vmin : x;
    b->vmax = b->active && b->vmax >= x ? b->vmax : x;
    b->active++;
  }
}

/* The two halves of src (a block of v's, supervoxel id of `from`, cut into id and l->n - 1 of l),
 * with trees like src's and v's range, so they are costed as v's blocks are. */
static sv_status make_halves(const sv_volume *v, const sv_layout *from, const sv_block *src, const sv_layout *l,
                             sv_volume **out)
{
  const int ids[2] = {src->supervoxel, l->n - 1};
  SV_CALL(sv_volume_create(l, ids, 2, v->gradients != NULL, out));
  sv_volume *h = *out;
  const int with_gradients = v->gradients != NULL;
  h->range[0] = v->range[0]; /* the transfer function's table spans the whole volume's range */
  h->range[1] = v->range[1];
  h->active = v->active;
  memcpy(h->field, v->field, sizeof h->field);
  h->component = v->component;
  const sv_supervoxel *whole = &from->sv[src->supervoxel];
  for (int i = 0; i < 2; ++i) {
    sv_block *b = &h->blocks[i];
    const sv_supervoxel *s = &l->sv[ids[i]];
    int32_t lo[3];
    for (int d = 0; d < 3; ++d)
      lo[d] = (int32_t)(s->offset[d] - whole->offset[d]);
    copy_box(src->values, whole->dims, lo, b->values, s->dims, 1);
    if (with_gradients && src->gradient)
      copy_box(src->gradient, whole->dims, lo, b->gradient, s->dims, 3);
    block_stats(b, s->dims);
    b->nonfinite = i == 0 ? src->nonfinite : 0; /* not known per half: kept by the first */
    const int leaf = src->tree ? src->tree->leaf : 4;
    const float tol = src->tree ? src->tree->tol : 0.0f;
    SV_CALL(sv_bono_build(b->values, s->dims, leaf, tol, &b->tree));
  }
  return SV_OK;
}

/* The longest side of a supervoxel, and whether halves along it keep a BONO leaf each. */
static int cut_axis(const sv_supervoxel *s, int leaf)
{
  int a = 0;
  for (int d = 1; d < 3; ++d)
    a = s->dims[d] > s->dims[a] ? d : a;
  return s->dims[a] - 1 >= 2 * leaf ? a : -1;
}

/* This rank's volume on the final layout from its current blocks (local: some in v, some
 * halves of cuts), in their order; samples copied (trees move once every rank has it). */
static sv_status assemble(const sv_volume *v, const sv_layout *l, sv_block **local, int nlocal, sv_volume **out)
{
  int *ids = malloc(sizeof(int) * (size_t)(nlocal + 1));
  SV_CHECK(ids, SV_ERR_NOMEM, "out of memory for a supervoxel list");
  for (int i = 0; i < nlocal; ++i)
    ids[i] = local[i]->supervoxel;
  const sv_status st = sv_volume_create(l, ids, nlocal, v->gradients != NULL, out);
  free(ids);
  SV_CALL(st);
  sv_volume *nv = *out;
  for (int i = 0; i < nlocal; ++i)
    par_copy_samples(&nv->blocks[i], local[i], l);
  memcpy(nv->field, v->field, sizeof nv->field);
  nv->component = v->component;
  nv->range[0] = v->range[0];
  nv->range[1] = v->range[1];
  nv->active = v->active;
  nv->nonfinite = v->nonfinite;
  return SV_OK;
}

sv_status sv_par_split_heavy(MPI_Comm user_comm, sv_volume **vp, int **owner, int64_t **cost, double threshold,
                             int max_cuts, const sv_transfer *tf, const sv_camera *cam, const sv_render_options *o,
                             sv_layout **layout, int *ncuts)
{
  *layout = NULL;
  *ncuts = 0;
  SV_CHECK(threshold >= 0 && isfinite(threshold) && max_cuts >= 0, SV_ERR_ARG, "threshold %g, %d cuts", threshold,
           max_cuts);
  sv_volume *v = *vp;
  MPI_Comm comm;
  int rank, P;
  SV_CALL(par_comm(user_comm, &comm, &rank, &P));
  par_blocks pb;
  sv_layout **layouts = NULL; /* layouts[c]: after cut c; the last is the result */
  sv_volume **halves = NULL;  /* halves[c]: the two halves of cut c, on the rank that made them */
  sv_block **local = NULL;    /* this rank's blocks as they stand: in v, or halves */
  int64_t *lcost = NULL;      /* and their costs */
  int *local_of = NULL;       /* a block of pb held here: its index in local */
  int nc = 0, nlocal = v->nblocks;
  sv_status st = par_gather_costs(comm, rank, P, v, *cost, max_cuts, &pb);
  if (st == SV_OK)
    st = SV_CALLOC(layouts, (size_t)max_cuts + 1, "layouts");
  if (st == SV_OK)
    st = SV_CALLOC(halves, (size_t)max_cuts + 1, "cuts");
  if (st == SV_OK)
    st = SV_ALLOC(local, (size_t)(v->nblocks + max_cuts + 1), "blocks");
  if (st == SV_OK)
    st = SV_ALLOC(lcost, (size_t)(v->nblocks + max_cuts + 1), "block costs");
  if (st == SV_OK)
    st = SV_ALLOC(local_of, (size_t)pb.room + 1, "block indices");
  for (int b = 0; st == SV_OK && b < v->nblocks; ++b) {
    local[b] = &v->blocks[b];
    lcost[b] = (*cost)[b];
    local_of[pb.first + b] = b;
  }
  st = sv_par_agree(comm, st);
  const sv_layout *cur = v->layout;
  while (st == SV_OK && nc < max_cuts) {
    par_plan(&pb, threshold);
    if (par_imbalance(pb.load, P) <= threshold)
      break;
    /* the heaviest block planned for the most loaded rank that can still be cut */
    const int M = par_most_loaded(pb.load, P);
    int k = -1, axis = -1;
    for (int i = 0; i < pb.nb; ++i) {
      const int a = cut_axis(&cur->sv[pb.id[i]], 4);
      if (pb.to[i] == M && pb.cost[i] > 0 && a >= 0 && (k < 0 || pb.cost[i] > pb.cost[k])) {
        k = i;
        axis = a;
      }
    }
    if (k < 0)
      break;
    const sv_supervoxel *s = &cur->sv[pb.id[k]];
    st = sv_layout_split(cur, pb.id[k], axis, (s->dims[axis] - 1) / 2, &layouts[nc]);
    const int holder = pb.from[k];
    int64_t c2[2] = {0, 0};
    if (st == SV_OK && rank == holder) { /* the holder cuts and counts */
      const int li = local_of[k];
      st = make_halves(v, cur, local[li], layouts[nc], &halves[nc]);
      if (st == SV_OK)
        st = sv_render_block_costs(halves[nc], tf, cam, o, c2);
      if (st == SV_OK) {
        local[li] = &halves[nc]->blocks[0];
        lcost[li] = c2[0];
        local_of[pb.nb] = nlocal;
        local[nlocal] = &halves[nc]->blocks[1];
        lcost[nlocal++] = c2[1];
      }
    }
    st = sv_par_agree(comm, st);
    if (st == SV_OK)
      st = par_mpi_check(MPI_Bcast(c2, 2, MPI_INT64_T, holder, comm), "MPI_Bcast of cut costs");
    if (st != SV_OK)
      break;
    /* the first half keeps the block's place, the second joins the list on the same ranks */
    const int j = pb.nb++;
    pb.load[pb.to[k]] += c2[0] + c2[1] - pb.cost[k];
    pb.cost[k] = c2[0];
    pb.id[j] = layouts[nc]->n - 1;
    pb.cost[j] = c2[1];
    pb.from[j] = holder;
    pb.to[j] = pb.to[k];
    cur = layouts[nc++];
  }
  /* this rank's blocks on the last layout; owners of the new supervoxels: their holders */
  sv_volume *nv = NULL;
  if (st == SV_OK && nc > 0) {
    int *grown = realloc(*owner, sizeof(int) * (size_t)(cur->n + 1));
    if (grown)
      *owner = grown;
    st = grown ? SV_OK : sv_error(SV_ERR_NOMEM, "out of memory for supervoxel owners");
    for (int i = pb.nb - nc; st == SV_OK && i < pb.nb; ++i)
      (*owner)[pb.id[i]] = pb.from[i];
    if (st == SV_OK)
      st = assemble(v, cur, local, nlocal, &nv);
    st = sv_par_agree(comm, st);
  }
  for (int i = 0; st == SV_OK && nc > 0 && i < nlocal; ++i) { /* from v (copied if shared) or the halves */
    const sv_block *in_v = local[i] >= v->blocks && local[i] < v->blocks + v->nblocks ? local[i] : NULL;
    if (in_v) {
      st = sv_volume_take_tree(v, (int)(in_v - v->blocks), &nv->blocks[i].tree);
    } else {
      nv->blocks[i].tree = local[i]->tree;
      local[i]->tree = NULL;
    }
  }
  if (nc > 0)
    st = sv_par_agree(comm, st);
  if (st == SV_OK && nc > 0) {
    sv_volume_destroy(vp);
    *vp = nv;
    free(*cost);
    *cost = lcost;
    lcost = NULL;
    *layout = layouts[nc - 1];
    layouts[nc - 1] = NULL;
    *ncuts = nc;
  } else {
    sv_volume_destroy(&nv);
  }
  for (int c = 0; halves && c <= nc && c <= max_cuts; ++c) /* and a failed cut's */
    sv_volume_destroy(&halves[c]); /* before the layouts they are on */
  for (int c = 0; layouts && c <= nc && c <= max_cuts; ++c)
    sv_layout_destroy(&layouts[c]);
  free(layouts);
  free(halves);
  free(local);
  free(lcost);
  free(local_of);
  par_blocks_free(&pb);
  return st;
}
