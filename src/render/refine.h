/* Image-space adaptive refinement (after Levoy 1990): per screen tile, rays on a coarse grid of
 * pixels, cells of that grid halved while their middle pixel is more than a tolerance off the
 * interpolation of their corners, the pixels of the others interpolated. A pixel's ray depends
 * on its position only, so the image does not depend on the threads, nor on which tile casts a
 * corner two tiles share. */
#pragma once

#include "render/render_impl.h"

/* Casts the n pixels xy[i] = (x, y) into rgba (4 floats each): a batch, so the caster can march
 * them together. tile: the work item they belong to (its own pixels and the row and column
 * after it). */
typedef void (*pixel_batch_fn)(const void *self, int tile, const int (*xy)[2], int n, float *rgba, cast_counts *c);

typedef struct pixel_caster {
  pixel_batch_fn cast;
  const void *self;
} pixel_caster;

/* Per thread: room for one tile of side <= side. */
typedef struct refine_work refine_work;
sv_status refine_work_create(int side, refine_work **out);
void refine_work_destroy(refine_work **w);

/* Pixels [x0, x1) x [y0, y1) of the W x H image rgba: every one cast when tolerance is 0, else
 * from a grid of every stride-th pixel, each cell's middle pixel cast and the cell halved while
 * that pixel's premultiplied RGBA is more than tolerance (any channel) off the bilinear
 * interpolation of the corners; the pixels of the cells left, bilinear. */
/* refine_tile in steps, so that many tiles can share one cast per round (over ranks,
 * refine_ranks.c): refine_begin starts a tile and returns how many pixels it wants cast
 * (refine_batch(w), their RGBA into refine_batch_rgba(w)); refine_resume takes them and returns
 * the next batch's size, 0 when the tile is decided; refine_finish writes its pixels. The
 * decisions are refine_tile's, whoever casts. */
int refine_begin(refine_work *w, int x0, int y0, int x1, int y1, int W, int H, float tolerance, int stride);
int refine_resume(refine_work *w, refine_counts *rc);
const int (*refine_batch(const refine_work *w))[2];
float *refine_batch_rgba(refine_work *w);
void refine_finish(refine_work *w, float *rgba, refine_counts *rc);
void refine_tile(const pixel_caster *pc, int tile, int x0, int y0, int x1, int y1, int W, int H, float tolerance,
                 int stride, refine_work *w, float *rgba, cast_counts *c, refine_counts *rc);
