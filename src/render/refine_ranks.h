/* Image-space refinement over ranks (refine_ranks.c): every rank refines the whole image, tile
 * by tile as refine_tile does, in lockstep with the others. Each round it casts the round's
 * pixels through its own blocks into fragments, and an exchange (the caller's: par_refine.c)
 * gives every rank every pixel composited over all ranks, so all take the same decisions: a
 * single process's, but where a fragment's early termination (on its own transmittance, not the
 * ray's) tips one. */
#pragma once

#include "render/render_impl.h"

/* A pixel's ray through one supervoxel: what compositing by depth needs. */
typedef struct render_fragment {
  int32_t pixel; /* in the round's batch */
  int32_t order; /* the supervoxel's id: orders fragments of equal depth */
  float depth;   /* where the ray enters the supervoxel */
  float rgba[4]; /* premultiplied */
} render_fragment;

/* A round's fragments grouped by pixel, kept from round to round. */
typedef struct fragment_sort {
  int *head, *at;   /* per pixel of the round: where its fragments begin (CSR), a cursor */
  int *order;       /* the fragments' indices, grouped by pixel */
  int64_t pixels_cap, order_cap;
} fragment_sort;
/* Room for total fragments of n pixels (total < INT_MAX). */
sv_status fragment_sort_reserve(fragment_sort *s, int64_t total, int n);
/* The n pixels of a round composited front to back from the fragments all[0, total) (any
 * order: sorted per pixel by depth, then supervoxel id, as sv_composite sorts) into out (4 n). */
void fragments_composite(fragment_sort *s, const render_fragment *all, int64_t total, int n, float *out);
void fragment_sort_free(fragment_sort *s);

/* Called by every rank the same number of times: first agrees on local (every rank returns the
 * first failure), then out (4 n floats) gets pixel i of the round composited front to back from
 * every rank's fragments (mine, nmine of them, those of no colour left out). n 0: only agrees. */
typedef sv_status (*render_exchange_fn)(void *self, sv_status local, const render_fragment *mine, int64_t nmine, int n,
                                        float *out);

/* Collective through ex. v's blocks (rects: their screen rectangles, w 0: not drawn) refined at
 * cx->o->image_tolerance; the image into rgba (NULL: decide only, as ranks that do not hold the
 * picture do). *refined counts the interpolated pixels only where rgba is given. */
sv_status refine_lockstep(const sv_volume *v, const cast_ctx *cx, const sv_subimage *rects, render_exchange_fn ex,
                          void *self, float *rgba, cast_counts *total, refine_counts *refined);

/* refine_lockstep of a whole frame (render.c): its setup agreed through ex too. */
sv_status render_refined_shared(const sv_volume *v, const sv_transfer *tf, const sv_camera *cam,
                                const sv_render_options *o, render_exchange_fn ex, void *self, float *rgba,
                                sv_render_stats *stats);
