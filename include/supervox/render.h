/* supervox: ray-cast volume rendering of supervoxels.
 *
 * The contract (docs/rendering.md):
 *  - Camera: eye, look-at point, up vector; perspective with a vertical field of view, or
 *    orthographic with a world height. Pixel (i, j), i from the left and j from the top, is
 *    sampled by the ray through its centre.
 *  - Transfer function: colour and opacity piecewise linear in the value between their points,
 *    clamped outside. An opacity a means a slab of thickness `unit` (ParaView's scalar opacity
 *    unit distance) lets 1 - a through: extinction sigma(v) = -ln(1 - a(v)) / unit.
 *  - Model: emission-absorption, C = integral of c(v) sigma(v) exp(-integral sigma) ds. Each
 *    step of length h at value v (its midpoint) contributes T c (1 - exp(-sigma h)) and leaves
 *    T exp(-sigma h); so a constant field over a path of length L gives exactly
 *    c (1 - exp(-sigma L)) whatever the step. Outside the mesh nothing is emitted or absorbed.
 *  - Shading (optional): the emitted colour c becomes c (ambient + diffuse |n.l|) + specular
 *    |n.l|^shininess, clamped to 1, with n the normalised gradient (trilinear in the block's
 *    gradients) and l the direction to the eye (a headlight); unshaded where the gradient
 *    vanishes or is unknown.
 *  - Images are premultiplied float RGBA of the volume alone (alpha = 1 - transmittance); a
 *    background is composited behind by the caller (sv_image_over_background).
 *
 * Each supervoxel is cast over the screen rectangle its box projects to (rays outside it are
 * never cast): per screen tile, each ray crosses the supervoxels it meets front to back (by
 * where it enters them) and stops when opaque; or (o->subimages) into one sub-image per
 * supervoxel that src/composite composites, as ranks will. Both with empty-space skipping from its BONO tree (nodes transparent
 * under the transfer function are jumped; samples stay on the same grid, so skipping never
 * changes a pixel), long steps through homogeneous nodes, and early ray termination. The
 * sub-images are composited front to back (src/composite). OpenMP over (supervoxel, tile) work
 * items with dynamic scheduling. Not collective.
 */
#pragma once

#include "supervox/composite.h"

#include "supervox/bono.h"
#include "supervox/mesh.h"
#include "supervox/volume.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct sv_camera {
  double eye[3], at[3], up[3];
  double fov;            /* vertical field of view in degrees, in (0, 180) (perspective) */
  double ortho_height;   /* > 0: orthographic, the image spans this many world units vertically */
  int width, height;
} sv_camera;

/* SV_ERR_ARG for a degenerate camera: eye at the look-at point, up along the view, absurd
 * field of view or size. */
SV_API sv_status sv_camera_check(const sv_camera *c);
/* A perspective camera looking at the centre of bounds from azimuth (degrees, about +z, 0 on
 * the -y side) and elevation (degrees above the xy plane), far enough that the bounding sphere
 * fills the smaller side of the image. */
SV_API void sv_camera_fit(const double bounds[6], double azimuth, double elevation, double fov, int width, int height,
                          sv_camera *out);

/* The camera's frame, for rays. */
typedef struct sv_view {
  double eye[3], fwd[3], right[3], up[3];
  double half_h, half_w;  /* tan(fov/2) (and * aspect), or half the ortho height and width */
  double dx, dy;          /* 2 half_w / width, 2 half_h / height: per pixel, in those units */
  int ortho;
  int width, height;
} sv_view;
SV_API void sv_view_init(const sv_camera *c, sv_view *v);
/* Origin and unit direction of the ray through image point (x, y) (pixel centres at + 0.5). */
SV_API void sv_view_ray(const sv_view *v, double x, double y, double o[3], double d[3]);

/* ---- transfer functions ---- */

/* Colour and opacity over values: points interpolated linearly, tabulated for the ray caster
 * (opaque: its table is the renderer's business). */
typedef struct sv_transfer sv_transfer;

/* How colours go between their points, as VTK's vtkColorTransferFunction (ParaView's
 * "ColorSpace"): linearly in RGB, in HSV (hue the short way round), in CIE L*a*b*, in Moreland's
 * diverging space, or stepwise (a value takes the colour of the first point at or above it). */
typedef enum sv_color_space {
  SV_COLOR_RGB,
  SV_COLOR_HSV,
  SV_COLOR_LAB,
  SV_COLOR_DIVERGING,
  SV_COLOR_STEP
} sv_color_space;
/* ParaView's names, any case: RGB, HSV, Lab (or CIELAB), Diverging, Step. */
SV_API sv_status sv_color_space_parse(const char *text, sv_color_space *out);

/* From points (copied). SV_ERR_ARG for unsorted or non-finite points, opacities outside
 * [0, 1], colours outside [0, 1], unit <= 0. Builds a 4096-entry table over [lo, hi]. */
SV_API sv_status sv_transfer_create(const double *cx, const float *rgb, int nc, const double *ox, const float *a, int no,
                                    double unit, double lo, double hi, sv_transfer **out);
SV_API void sv_transfer_destroy(sv_transfer **t);
/* Its colours between points in space (RGB when created): the table and sv_transfer_eval. */
SV_API void sv_transfer_set_color_space(sv_transfer *t, sv_color_space space);
/* Its opacity unit distance (world units). */
SV_API double sv_transfer_unit(const sv_transfer *t);
/* Exact colour and extinction at v (what the table approximates; the reference renderer's). */
SV_API void sv_transfer_eval(const sv_transfer *t, double v, double rgb[3], double *sigma);
/* The extinction of the lookup table as a BONO opacity table over [vmin, vmax]: zero exactly
 * where the table's extinction is zero. */
SV_API sv_status sv_transfer_opacity_table(const sv_transfer *t, double vmin, double vmax, sv_opacity_table **out);

/* Built-in colormaps by name (viridis, cool-to-warm, grayscale, rainbow, inferno, blue-to-red),
 * as n points with values in [0, 1] (scale them to the data). SV_ERR_NOT_FOUND lists the names. */
SV_API sv_status sv_colormap(const char *name, const double **x, const float **rgb, int *n);
/* The colour space a built-in colormap is drawn in (cool-to-warm: Diverging, as ParaView's; the
 * others RGB; RGB for an unknown name). */
SV_API sv_color_space sv_colormap_space(const char *name);
/* The i-th built-in colormap's name (0, 1, ...), NULL past the last. */
SV_API const char *sv_colormap_name(int i);
/* A ParaView colour map preset, as its JSON says it (ParaView's own presets and the files its
 * colour map editor saves: a list of presets or one preset object). */
typedef struct sv_preset {
  double *cx;            /* RGBPoints: value, r, g, b */
  float *rgb;
  int nc;
  double *ox;            /* Points: value, opacity, 0.5, 0.0 */
  float *a;
  int no;
  sv_color_space space;  /* ColorSpace (RGB when absent; ParaView's "CIELAB" is Lab) */
  float *indexed;        /* IndexedColors: r, g, b a category (a categorical map) */
  int nindexed;
  double *annotated;     /* Annotations' values (their labels are not kept), in the file's order */
  int nannotated;
  int has_nan;           /* NanColor given: the colour of NaN values on surfaces (volume rendering */
  float nan_rgb[3];      /* leaves NaN samples transparent, as VTK's volume mappers ignore it too) */
} sv_preset;

/* The preset of a file whose "Name" is name (NULL: the file's only one; SV_ERR_ARG listing its
 * names when it holds several, or none of that name). SV_ERR_FORMAT naming the file and the
 * entry for what is not a preset. */
SV_API sv_status sv_preset_read(const char *path, const char *name, sv_preset *out);
/* ParaView's preset of that name built into the library (its 17 default maps, the matplotlib
 * ones, Turbo, Jet, Grayscale, ... and the categorical KAAMS, Brewer Qualitative, Spectrum, ...:
 * values as ParaView 5.11 publishes them); SV_ERR_NOT_FOUND when none is. */
SV_API sv_status sv_preset_builtin(const char *name, sv_preset *out);
/* The i-th built-in preset's name (0, 1, ...), NULL past the last. */
SV_API const char *sv_preset_builtin_name(int i);
SV_API void sv_preset_free(sv_preset *p);
/* The most categories a categorical map has: the ray caster's table (4096 entries over the
 * range) gives each at least 4, so a category's colour is its own but within an entry of a
 * boundary, where the table interpolates. */
#define SV_MAX_CATEGORIES 1024
/* The colour points of a categorical preset (nindexed > 0) over the values [lo, hi], for
 * SV_COLOR_STEP: each annotated value, or without Annotations each integer in [lo, hi] (at most
 * SV_MAX_CATEGORIES), takes the next of its IndexedColors (cycling), a value the colour of the
 * category nearest it (boundaries halfway between). Malloc'ed; SV_ERR_ARG for no categories in
 * range, or too many. */
SV_API sv_status sv_preset_categories(const sv_preset *p, double lo, double hi, double **cx, float **rgb, int *nc);

/* ParaView's preset JSON (a list of presets or one preset object; RGBPoints as value, r, g, b;
 * Points as value, opacity, 0.5, 0.0), into malloc'ed arrays; either may come back empty. The
 * file's only preset: SV_ERR_ARG listing the names when it holds several. */
SV_API sv_status sv_transfer_read_paraview(const char *path, double **cx, float **rgb, int *nc, double **ox, float **a,
                                           int *no);
/* The same, for the preset whose "Name" is name (NULL: the only one); SV_ERR_ARG listing the
 * file's names when none is. *space (unless NULL) gets its "ColorSpace" (RGB when absent). */
SV_API sv_status sv_transfer_read_paraview_named(const char *path, const char *name, double **cx, float **rgb,
                                                 int *nc, double **ox, float **a, int *no, sv_color_space *space);
/* "v:a,v:a,..." into malloc'ed arrays. */
SV_API sv_status sv_parse_opacity(const char *text, double **x, float **a, int *n);

/* ---- rendering ---- */

typedef struct sv_render_options {
  double step;           /* world units; 0: the smallest sample spacing */
  float termination;     /* stop a ray when its transmittance falls below this (0: never) */
  int cull;              /* cast only inside each supervoxel's screen rectangle */
  int skip;              /* jump BONO nodes transparent under the transfer function */
  int adaptive;          /* one step through each homogeneous node */
  int tile;              /* pixels per side of a work item (1..256) */
  int shade;             /* Phong shading with the blocks' gradients and a headlight */
  int jitter;            /* sample each step at a per-pixel offset instead of its midpoint
                            (against wood-grain rings); deterministic, the same on any thread count */
  int subimages;         /* cast each supervoxel into a sub-image and composite them (the path
                            ranks will exchange); else each ray crosses its supervoxels in order */
  float image_tolerance; /* image-space adaptive refinement (after Levoy 1990): rays on every
                            image_stride-th pixel, each cell's middle pixel cast and the cell
                            halved while that pixel's premultiplied RGBA is more than this
                            (0..1, any channel) off its corners' interpolation, bilinear
                            elsewhere. 0: every pixel cast. Whole frames and sv_par_render
                            (the ranks refine in lockstep); sub-images cast every pixel. */
  int image_stride;      /* the coarse grid's spacing in pixels: 2, 4, 8 or 16 (0: 4) */
  int preintegrate;      /* pre-integrated steps (Engel, Kraus, Ertl 2001): each step from one sample
                            to the next with the value linear between them, its optical depth
                            exact and its colour the sigma-weighted mean of the colours crossed,
                            so long steps keep thin features of the transfer function */
  float ambient, diffuse, specular, shininess;
  /* surfaces drawn with the volume (supervox/scene.h; NULL: none), committed; the same scene on
   * every rank of a distributed frame. Lit with the coefficients above whether or not the
   * volume is shaded. */
  const struct sv_scene *scene;
} sv_render_options;
SV_API void sv_render_options_init(sv_render_options *o);

typedef struct sv_render_stats {
  int64_t rays;          /* rays cast (pixel x supervoxel pairs) */
  int64_t samples;       /* values looked up */
  int64_t skipped;       /* node jumps */
  int64_t terminated;    /* rays stopped early */
  int64_t pixels_cast;   /* pixels whose ray was cast (whole frames; a corner two tiles share twice) */
  int64_t pixels_interpolated; /* pixels interpolated by image-space refinement */
  int supervoxels_drawn, supervoxels_transparent, supervoxels_offscreen;
  double seconds_cast, seconds_composite;
} sv_render_stats;

/* Renders v (blocks with their trees) into rgba (width x height x 4 floats, premultiplied,
 * rows from the top). stats may be NULL. */
SV_API sv_status sv_render(const sv_volume *v, const sv_transfer *tf, const sv_camera *cam, const sv_render_options *o,
                           float *rgba, sv_render_stats *stats);

/* The blocks of v cast each into a sub-image over its screen rectangle, not composited: what a
 * rank contributes to a distributed frame. One sub-image per drawn block (not transparent, not
 * off screen), in block order, order = its supervoxel id; *subs and all their pixels are one
 * allocation (free(*subs)). The steps are those of sv_render: the same on every rank. */
SV_API sv_status sv_render_subimages(const sv_volume *v, const sv_transfer *tf, const sv_camera *cam,
                                     const sv_render_options *o, sv_subimage **subs, int *n, sv_render_stats *stats);

/* Per block of v, the work a frame of this view and transfer function gives it: the cells of
 * its BONO leaves that are not transparent (rays march through those, and jump the others), 0
 * for a block off screen or transparent. What load repartition balances; O(tree nodes), no
 * sample is read. cost: v->nblocks entries. */
SV_API sv_status sv_render_block_costs(const sv_volume *v, const sv_transfer *tf, const sv_camera *cam,
                                       const sv_render_options *o, int64_t *cost);

/* The reference: rays marched straight through the mesh's cells with exact interpolation and
 * the exact transfer function, in double precision, with step h (world units); component comp
 * (-1: magnitude) of array a. Slow; the ground truth for errors. */
SV_API sv_status sv_render_reference(const sv_mesh *m, const sv_array *a, int comp, const sv_transfer *tf,
                                     const sv_camera *cam, double h, float *rgba);

/* rgb (width x height x 3) = rgba's colour over a background colour. */
SV_API void sv_image_over_background(const float *rgba, int width, int height, const float bg[3], float *rgb);

#ifdef __cplusplus
}
#endif
