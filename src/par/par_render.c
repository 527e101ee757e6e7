/* A frame over ranks: each casts its own blocks into sub-images; direct send or binary swap
 * composites them. */
#include "par/par_impl.h"

#include "supervox/log.h"

#include <stdlib.h>
#include <string.h>

/* The frame's counts over all ranks (pixels cast and interpolated: the same decisions
 * everywhere, the largest count), times of the slowest. */
static sv_status par_frame_stats(MPI_Comm comm, sv_status st, const sv_render_stats *rs,
                                 const sv_par_composite_stats *cs, sv_render_stats *stats,
                                 sv_par_composite_stats *cstats)
{
  int64_t c[4] = {rs->rays, rs->samples, rs->skipped, rs->terminated};
  int64_t px[2] = {rs->pixels_cast, rs->pixels_interpolated};
  int s[3] = {rs->supervoxels_drawn, rs->supervoxels_transparent, rs->supervoxels_offscreen};
  double t[2] = {rs->seconds_cast, cs->seconds};
  int err = MPI_SUCCESS;
  if (st == SV_OK && par_keep(MPI_Allreduce(MPI_IN_PLACE, c, 4, MPI_INT64_T, MPI_SUM, comm), &err) &&
      par_keep(MPI_Allreduce(MPI_IN_PLACE, px, 2, MPI_INT64_T, MPI_MAX, comm), &err) &&
      par_keep(MPI_Allreduce(MPI_IN_PLACE, s, 3, MPI_INT, MPI_SUM, comm), &err))
    par_keep(MPI_Allreduce(MPI_IN_PLACE, t, 2, MPI_DOUBLE, MPI_MAX, comm), &err);
  if (st == SV_OK)
    st = par_mpi_check(err, "MPI_Allreduce of frame counts");
  if (stats)
    *stats = (sv_render_stats){.rays = c[0], .samples = c[1], .skipped = c[2], .terminated = c[3],
                               .supervoxels_drawn = s[0], .supervoxels_transparent = s[1],
                               .supervoxels_offscreen = s[2], .pixels_cast = px[0], .pixels_interpolated = px[1],
                               .seconds_cast = t[0], .seconds_composite = t[1]};
  if (cstats)
    *cstats = *cs;
  return st;
}

/* What decides which collectives follow, and how many: the same on every rank, or an error
 * naming a rank that differs (collective). */
static sv_status same_frame(MPI_Comm comm, const sv_camera *cam, const sv_render_options *o, sv_par_compositing how,
                            int root)
{
  const int refined = o && o->image_tolerance > 0 && !o->subimages;
  int32_t tol = 0;
  if (refined)
    memcpy(&tol, &o->image_tolerance, sizeof tol);
  enum { N = 7 };
  const int64_t mine[N] = {refined, root, how, refined ? (o->image_stride ? o->image_stride : 4) : 0, cam->width,
                           cam->height, tol};
  int64_t both[2 * N];
  for (int k = 0; k < N; ++k) {
    both[k] = mine[k];
    both[N + k] = -mine[k];
  }
  PAR_MPI(MPI_Allreduce(MPI_IN_PLACE, both, 2 * N, MPI_INT64_T, MPI_MAX, comm), "MPI_Allreduce of the frame's mode");
  int differs = 0;
  for (int k = 0; k < N; ++k)
    differs |= mine[k] != both[k] || mine[k] != -both[N + k];
  SV_CHECK(!differs, SV_ERR_ARG,
           "the ranks disagree on the frame: here root %d, compositing %d, %dx%d pixels, %s (every rank must pass "
           "the same)",
           root, (int)how, cam->width, cam->height, refined ? "refined in image space" : "every pixel cast");
  return SV_OK;
}

sv_status sv_par_render(MPI_Comm user_comm, const sv_volume *v, const sv_transfer *tf, const sv_camera *cam,
                        const sv_render_options *o, sv_par_compositing how, int root, float *rgba,
                        sv_render_stats *stats, sv_par_composite_stats *cstats)
{
  MPI_Comm comm;
  int P, rank;
  SV_CALL(par_comm(user_comm, &comm, &rank, &P));
  if (cstats)
    memset(cstats, 0, sizeof *cstats);
  const sv_status args = how != SV_PAR_DIRECT_SEND && how != SV_PAR_BINARY_SWAP
                            ? sv_error(SV_ERR_ARG, "no such compositing (%d)", (int)how)
                        : root < 0 || root >= P ? sv_error(SV_ERR_ARG, "root %d is not a rank (0..%d)", root, P - 1)
                                                : SV_OK;
  if (P == 1) { /* nothing to send: the walk through all supervoxels, with no sub-image memory */
    SV_CALL(args);
    return sv_render(v, tf, cam, o, rgba, stats);
  }
  if (stats)
    memset(stats, 0, sizeof *stats);
  /* a root that is no rank: no rank would take the picture; a bad camera says so itself */
  SV_CALL(sv_par_agree(comm, args != SV_OK ? args : sv_camera_check(cam)));
  SV_CALL(sv_par_agree(comm, same_frame(comm, cam, o, how, root)));
  const int refined = o && o->image_tolerance > 0 && !o->subimages;
  sv_render_stats rs;
  memset(&rs, 0, sizeof rs);
  sv_par_composite_stats cs;
  memset(&cs, 0, sizeof cs);
  sv_status st;
  if (refined) { /* no sub-images: the pixels decided together (with subimages, as one rank: every pixel) */
    st = par_render_refined(comm, v, tf, cam, o, rank == root ? rgba : NULL, &rs, &cs);
    return par_frame_stats(comm, st, &rs, &cs, stats, cstats);
  }
  sv_subimage *subs = NULL;
  int n = 0;
  st = sv_par_agree(comm, sv_render_subimages(v, tf, cam, o, &subs, &n, &rs));
  /* only the pixels that show anything travel */
#pragma omp parallel for schedule(dynamic, 1)
  for (int i = 0; i < n; ++i)
    sv_subimage_crop(&subs[i]);
  if (st == SV_OK && how == SV_PAR_BINARY_SWAP) {
    int *ids = malloc(sizeof *ids * (size_t)(v->nblocks + 1));
    st = ids ? SV_OK : sv_error(SV_ERR_NOMEM, "out of memory for a supervoxel list");
    for (int b = 0; ids && b < v->nblocks; ++b)
      ids[b] = v->blocks[b].supervoxel;
    st = sv_par_agree(comm, st);
    if (st == SV_OK)
      st = sv_par_composite_binary_swap(comm, v->layout, ids, v->nblocks, subs, n, cam->width, cam->height, root,
                                        rgba, &cs);
    free(ids);
  } else if (st == SV_OK) {
    st = sv_par_composite(comm, subs, n, cam->width, cam->height, root, rgba, &cs);
  }
  free(subs);
  return par_frame_stats(comm, st, &rs, &cs, stats, cstats);
}
