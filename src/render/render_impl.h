/* What the renderer's files share. */
#pragma once

#include "supervox/composite.h"
#include "supervox/render.h"

typedef struct cast_ctx {
  const sv_view *view;
  const sv_transfer *tf;
  const sv_opacity_table *opacity;
  const sv_render_options *o;
  double step;
  const int (*closed_hi)[3]; /* per supervoxel id: its upper faces are the layout's */
  const float *step_alpha;   /* per table entry, 1 - exp(-sigma step): no exp for whole steps */
} cast_ctx;

typedef struct cast_counts {
  int64_t rays, samples, skipped, terminated;
} cast_counts;

int ray_box(const double o[3], const double d[3], const double lo[3], const double hi[3], const int *closed_hi,
            double *t0, double *t1);

int ray_segment(const cast_ctx *cx, const sv_supervoxel *s, const double o[3], const double d[3], double *t0,
                double *t1);
/* u: where in each step the sample is (0.5: the midpoint; jitter: per pixel, see pixel_offset). */
int cast_segment(const cast_ctx *cx, const sv_block *blk, const sv_supervoxel *s, const double o[3], const double d[3],
                 double t0, double t1, double u, float *T, float C[3], cast_counts *cnt);
/* The sample offset of pixel (x, y) in [0, 1): a hash, so the same on every thread and rank. */
double pixel_offset(const sv_render_options *o, int x, int y);
/* Pixels [x0, x1) x [y0, y1) of sub-image sub (supervoxel s, block blk). */
void cast_tile(const cast_ctx *cx, const sv_block *blk, const sv_supervoxel *s, const sv_subimage *sub, int x0, int y0,
               int x1, int y1, cast_counts *cnt);
