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
  uint8_t *const *node_flags; /* per block: NODE_* per tree node, or NULL where no node needs a query */
} cast_ctx;

/* Per tree node, for one transfer function: what a ray can do there without looking inside. */
enum {
  NODE_SKIP = 1,        /* empty or transparent: jump past it */
  NODE_HOMOGENEOUS = 2, /* one long step */
  NODE_BELOW = 4        /* this node or one below it is one of those: worth descending */
};

typedef struct cast_counts {
  int64_t rays, samples, skipped, terminated;
} cast_counts;

int ray_box(const double o[3], const double d[3], const double lo[3], const double hi[3], const int *closed_hi,
            double *t0, double *t1);

int ray_segment(const cast_ctx *cx, const sv_supervoxel *s, const double o[3], const double d[3], double *t0,
                double *t1);
/* u: where in each step the sample is (0.5: the midpoint; jitter: per pixel, see pixel_offset). */
int cast_segment(const cast_ctx *cx, const sv_block *blk, const uint8_t *flags, const sv_supervoxel *s, const double o[3],
                 const double d[3], double t0, double t1, double u, float *T, float C[3], cast_counts *cnt);
/* The flags of every node of tree under the opacity table (NULL when none is worth a query).
 * *out is malloc'ed. */
sv_status node_flags_of(const sv_bono *tree, const sv_opacity_table *t, const sv_render_options *o, uint8_t **out);
/* The sample offset of pixel (x, y) in [0, 1): a hash, so the same on every thread and rank. */
double pixel_offset(const sv_render_options *o, int x, int y);
/* Pixels [x0, x1) x [y0, y1) of sub-image sub (supervoxel s, block blk). */
void cast_tile(const cast_ctx *cx, const sv_block *blk, const uint8_t *flags, const sv_supervoxel *s,
               const sv_subimage *sub, int x0, int y0, int x1, int y1, cast_counts *cnt);

/* A ray's premultiplied colour and alpha into an RGBA pixel. */
static inline void put_pixel(float *out, const float C[3], float T)
{
  out[0] = C[0];
  out[1] = C[1];
  out[2] = C[2];
  out[3] = 1 - T;
}
