/* What the renderer's files share. */
#pragma once

#include "supervox/composite.h"
#include "supervox/render.h"
#include "render/transfer_impl.h"
#include "supervox/scene.h"

/* The surfaces' hits of a frame's rays (surface_hits.c), traced once per pixel before the volume:
 * per pixel of rect its hits, nearest first, and the supervoxel each lies in (the one whose
 * sub-image composites it, so every rank places it alike). */
typedef struct surface_hits {
  int rect[4];         /* pixels [x0, x1) x [y0, y1) */
  int max;             /* hits a pixel holds */
  uint8_t *count;      /* per pixel of rect */
  sv_scene_hit *hit;   /* max a pixel */
  int32_t *owner;      /* per hit */
  uint8_t *owns;       /* per supervoxel: some hit lies in it */
} surface_hits;

typedef struct cast_ctx {
  const sv_view *view;
  const sv_transfer *tf;
  const sv_opacity_table *opacity;
  const sv_render_options *o;
  double step, inv_step;
  double lo[3], hi[3];       /* the layout's bounds: where every ray's step grid starts */
  const int (*closed_hi)[3]; /* per supervoxel id: its upper faces are the layout's */
  const double (*inv_spacing)[3]; /* per supervoxel id */
  int uniform;               /* one lattice for all supervoxels (origin, inv_lattice: its own) */
  double origin[3], inv_lattice[3];
  float lut_scale;           /* table entries per unit of value */
  const float *step_lut;     /* per table entry r, g, b and 1 - exp(-sigma step): no exp for whole steps */
  uint8_t *const *node_flags; /* per block: NODE_* per tree node, or NULL where no node needs a query */
  const double *pre_lut;     /* pre-integration (o->preintegrate): per table entry the integrals from
                                entry 0 of r, g, b times sigma and of sigma, over table entries; NULL: off */
  const float *tau_lut;      /* and 1 - exp(-tau) with its colour weight over tau (raycast.c) */
  const surface_hits *hits;  /* NULL: no surfaces */
} cast_ctx;

/* Pixel (x, y)'s surface hits (their owners in *owner); 0 without any. */
static inline int pixel_hits(const cast_ctx *cx, int x, int y, const sv_scene_hit **h, const int32_t **owner)
{
  const surface_hits *s = cx->hits;
  if (!s || x < s->rect[0] || x >= s->rect[2] || y < s->rect[1] || y >= s->rect[3])
    return 0;
  const int64_t p = (int64_t)(y - s->rect[1]) * (s->rect[2] - s->rect[0]) + (x - s->rect[0]);
  *h = s->hit + p * s->max;
  if (owner)
    *owner = s->owner + p * s->max;
  return s->count[p];
}


/* A ray and its steps: a grid of steps of the same length from where the ray enters the
 * layout's bounds (or from the eye inside them), the last one shorter, so which samples a ray
 * takes does not depend on how the volume is cut into supervoxels, nor on which rank casts
 * which of them. Step k is sampled at (k + u) steps from t0, the last one at (n - 1 + u last). */
typedef struct ray_steps {
  double o[3], d[3], inv_d[3]; /* inv_d: 1 / d, 0 where d is */
  double t0, t1; /* where step 0 begins, where the ray leaves the bounds */
  int64_t n;     /* steps */
  double last;   /* the last step's length in steps, (0, 1] */
  double u;      /* where in each step the sample is: 0.5, or a per-pixel offset (jitter) */
  /* on one lattice (uniform layouts): lattice coordinates at t0, and per step, once per ray */
  double p0[3], dp[3], inv_dp[3];
} ray_steps;

/* Per tree node, for one transfer function: what a ray can do there without looking inside. */
enum {
  NODE_SKIP = 1,        /* empty or transparent: jump past it */
  NODE_HOMOGENEOUS = 2, /* one long step */
  NODE_BELOW = 4        /* this node or one below it is one of those: worth descending */
};

typedef struct cast_counts {
  int64_t rays, samples, skipped, terminated;
} cast_counts;

/* inv_d: 1 / d, with 0 where d is 0 (see inverse_direction). */
int ray_box(const double o[3], const double inv_d[3], const double lo[3], const double hi[3], const int *closed_hi,
            double *t0, double *t1);
void inverse_direction(const double d[3], double inv_d[3]);

int ray_segment(const cast_ctx *cx, const sv_supervoxel *s, const ray_steps *r, double *t0, double *t1);
/* The ray through pixel (x, y) and its steps; 0 when it misses the layout's bounds. */
int ray_steps_init(const cast_ctx *cx, int x, int y, ray_steps *r);
/* The steps of ray r whose samples lie in [ta, tb) (its segment through supervoxel s, block
 * blk), composited behind what the ray holds (transmittance *T, colour C). Returns 1 when the
 * ray is done (early termination). Pre-integrated, from where the ray enters the segment to where
 * it leaves it, through the samples between. */
int march_segment(const cast_ctx *cx, const sv_block *blk, const uint8_t *flags, const sv_supervoxel *s,
                  const ray_steps *r, double ta, double tb, float *T, float C[3], cast_counts *cnt);
/* march_segment with the surface hits h[0..n) (nearest first, within [ta, tb]) composited in
 * their places along the ray. */
int march_hits(const cast_ctx *cx, const sv_block *blk, const uint8_t *flags, const sv_supervoxel *s,
               const ray_steps *r, double ta, double tb, const sv_scene_hit *h, int n, float *T, float C[3],
               cast_counts *cnt);
/* Hits composited behind what the ray holds; 1 when it is then opaque enough to stop. */
int composite_hits(const cast_ctx *cx, const sv_scene_hit *h, int n, float *T, float C[3]);
/* The frame's surface hits (surface_hits.c): every pixel of the layout's rectangle traced against
 * cx->o->scene, each hit given the supervoxel of l (closed: their upper faces) it lies in. */
sv_status surface_hits_trace(const cast_ctx *cx, const sv_layout *l, const int (*closed)[3], surface_hits *out);
void surface_hits_free(surface_hits *h);

/* The pre-integration tables of tf (cast_ctx.pre_lut, tau_lut), malloc'ed (preintegrate.c). */
sv_status pre_lut_of(const sv_transfer *tf, double **pre, float **tau);
/* The flags of every node of tree under the opacity table (NULL when none is worth a query).
 * *out is malloc'ed. */
sv_status node_flags_of(const sv_bono *tree, const sv_opacity_table *t, const sv_render_options *o, uint8_t **out);
/* Pixel (x, y)'s ray through supervoxel s alone (block blk) with the surface hits in it: its
 * premultiplied RGBA and where it enters (+inf and 0 when it misses both). */
void cast_block_pixel(const cast_ctx *cx, const sv_block *blk, const uint8_t *flags, const sv_supervoxel *s, int x,
                      int y, float out[4], float *depth, cast_counts *cnt);
/* cast_block_pixel along the pixel's ray r (ray_steps_init's; NULL: it misses the layout). */
void cast_block_ray(const cast_ctx *cx, const sv_block *blk, const uint8_t *flags, const sv_supervoxel *s, int x,
                    int y, const ray_steps *r, float out[4], float *depth, cast_counts *cnt);
/* Pixels [x0, x1) x [y0, y1) of sub-image sub (supervoxel s, block blk). */
void cast_tile(const cast_ctx *cx, const sv_block *blk, const uint8_t *flags, const sv_supervoxel *s,
               const sv_subimage *sub, int x0, int y0, int x1, int y1, cast_counts *cnt);

/* The pixels whose rays can meet the layout's bounds (render.c). */
void layout_rect(const cast_ctx *cx, int r[4]);
static inline int in_rect(const int r[4], int x, int y)
{
  return x >= r[0] && x < r[2] && y >= r[1] && y < r[3];
}

/* The screen tiles of whole frames on a grid of supervoxels, and of every refined frame. */
enum { REFINE_TILE = 16 };

typedef struct refine_counts {
  int64_t cast, interpolated; /* pixels of the image (a corner two tiles share counts once per tile) */
} refine_counts;

/* A whole frame into rgba (frame_cast.c), OpenMP over screen tiles: on one lattice of
 * supervoxels each ray walks their grid; otherwise (render_tiles, tiles of tile pixels) it takes
 * the blocks whose rectangles (rects, w 0: not drawn) hold its pixel, sorted by entry. */
sv_status render_grid(const sv_volume *v, const cast_ctx *cx, const sv_subimage *rects, float *rgba, cast_counts *total,
                      refine_counts *refined);
sv_status render_tiles(const sv_volume *v, const cast_ctx *cx, const sv_subimage *rects, int tile, float *rgba,
                       cast_counts *total, refine_counts *refined);

/* Per screen tile of tile pixels (tx = ceil(W / tile) a row), the blocks whose rectangles (w 0:
 * not drawn) meet it or the row and column after it: list[start[t] .. start[t] + count[t]).
 * malloc'ed. */
sv_status tile_block_lists(const sv_volume *v, const sv_subimage *rects, int tile, int W, int H, int **start,
                           int **count, int **list);
/* 1 when a pixel of [x0, x1] x [y0, y1] (a tile and the row and column after it) meets a surface. */
int tile_has_hits(const cast_ctx *cx, int x0, int y0, int x1, int y1);
/* The pre-integration tables (cast_ctx.tau_lut): 1 - exp(-tau) and a colour weight for tau in
 * [0, TAU_MAX], TAU_STEPS entries a unit. */
enum { TAU_MAX = 32, TAU_STEPS = 256, TAU_N = TAU_MAX * TAU_STEPS + 2 };

/* A ray's premultiplied colour and alpha into an RGBA pixel. */
static inline void put_pixel(float *out, const float C[3], float T)
{
  out[0] = C[0];
  out[1] = C[1];
  out[2] = C[2];
  out[3] = 1 - T;
}
