/* supervox: the picture options of `supervox render`, of control files, of the server's render
 * requests and of in situ control files: one set of option-table rows (options.h) and one
 * parser, so every one of them takes the command's long options with the same meaning.
 *
 * The options go into an sv_picture_args (the rows' targets), sv_picture_parse checks them into an
 * sv_picture before the volume is known, and the volume's bounds and range then give the camera,
 * the transfer function, the surfaces and the annotations of its pictures.
 */
#pragma once

#include "supervox/options.h"
#include "supervox/pipeline.h"
#include "supervox/render.h"
#include "supervox/scene.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The options as given (targets of the option rows below). */
typedef struct sv_picture_args {
  const char *size, *eye, *at, *up, *colormap, *preset, *preset_name, *color_space, *opacity, *range, *background;
  const char *title, *bar_title, *font;
  const char *isosurface, *slice, *color_by, *surface_color;
  double surface_opacity;
  int surface_only;
  double fov, ortho, azimuth, elevation, unit, step, termination, image_tolerance;
  int no_cull, no_skip, jitter, shade, no_adaptive, subimages, preintegrate, image_stride, preset_absolute, scalar_bar,
      time_label, outline, axes;
} sv_picture_args;

/* A checked view: what the options say before the volume is known. */
typedef struct sv_picture {
  int width, height;
  float background[3];
  int has_range;
  double range[2];     /* with has_range: the values the transfer function spans */
  int has_eye;         /* eye, at, up given; else fitted by azimuth and elevation */
  double eye[3], at[3], up[3];
  double fov, ortho, azimuth, elevation;
  double unit;         /* opacity unit distance; 0: a twentieth of the diagonal */
  const char *colormap, *preset, *preset_name, *opacity;
  int preset_absolute; /* the preset's values as they are, not rescaled to the range */
  int has_color_space; /* color_space given: it wins over the preset's */
  const char *title, *bar_title, *font; /* annotations (supervox/annotate.h) */
  int scalar_bar, time_label, outline, axes;
  int categorical;     /* the colour map is categorical (IndexedColors): a bar of swatches */
  double categories[32]; /* its annotated values, increasing (ncategories 0: the range's integers) */
  int ncategories;
  int annotated;         /* its categories are annotated values (else every integer of the range) */
  sv_color_space color_space;
  /* surfaces drawn in the volume (view_scene.c) */
  sv_surface_spec surfaces[2];
  int nsurfaces;
  const char *color_by;  /* the surfaces' colour field (NULL: isosurfaces their value, slices the volume's field) */
  float surface_opacity;
  int has_surface_color;
  float surface_rgb[3];
  int surface_only;      /* the volume transparent: the surfaces alone */
  sv_render_options render;
} sv_picture;

/* Checks the options into v: SV_ERR_ARG with a message naming the option when one is wrong
 * (nothing read but a --preset file). */
SV_API sv_status sv_picture_parse(const sv_picture_args *a, sv_picture *v);
/* The value range to draw: the view's, else [lo, hi] (the data's), a single value v of the data
 * widened to v -+ max(|v|, 1) / 2, so a constant field shows in the middle of the transfer
 * function (a --range of one value is the user's: kept). */
SV_API void sv_picture_range(const sv_picture *v, double lo, double hi, double out[2]);
/* The camera for a volume of these bounds; checked (sv_camera_check). */
SV_API sv_status sv_picture_camera(const sv_picture *v, const double bounds[6], sv_camera *cam);
/* The transfer function over range[2] (view_range) for a volume of these bounds. */
SV_API sv_status sv_picture_transfer(const sv_picture *v, const double bounds[6], const double range[2],
                                     sv_transfer **tf);
/* NULL when some pixel of rgba (width x height, premultiplied) shows in 8 bits; else the likely
 * reason the image is the background alone, from the frame's counts (the reference renderer,
 * which counts nothing: every likely reason). */
SV_API const char *sv_picture_empty(const float *rgba, int width, int height, const sv_render_stats *rs, int reference);
/* The view's annotations for a frame of camera cam over a volume of these bounds (the bar titled
 * with field unless told otherwise; text white over a dark background, black over a light one). */
struct sv_annotations;
SV_API void sv_picture_annotations(const sv_picture *v, const char *field, const sv_camera *cam, const double bounds[6],
                                   struct sv_annotations *out);
/* With --time-label, "t = TIME" into buf as out's corner text. */
SV_API void sv_picture_time_label(const sv_picture *v, double time, char *buf, size_t cap, struct sv_annotations *out);
/* The view's surfaces of the source's step, coloured and committed as a scene for the renderer
 * (*out NULL when the view asks for none). Collective over the source's ranks. field: the
 * volume's (what slices are coloured by unless --color-by says); tf: the volume's colours, which
 * a surface coloured by that field takes (another field: the colormap over its values on the
 * surfaces, as ParaView colours a filter's output); component: the volume's (-1: magnitude), which
 * its field's isosurfaces take. *triangles: how many were drawn. Not collective beyond
 * sv_source_surface: the callers agree on its result over the ranks. */
SV_API sv_status sv_picture_scene(const sv_picture *v, sv_source *src, int step, const char *field, int component,
                                  const sv_transfer *tf, const double bounds[6], sv_scene **out, int64_t *triangles);
/* "a,b,c" into n finite numbers; SV_ERR_ARG naming what otherwise. */
SV_API sv_status sv_picture_parse_vec(const char *text, double *out, int n, const char *what);

/* The frame rgba (premultiplied, cam's size) as the image file path: PNG, TIFF, JPEG the colour
 * over the view's background (rgb, 3 floats a pixel, its buffer), EXR the premultiplied RGBA
 * itself (drawn into: annotations), with the view's annotations (field names the scalar bar,
 * time the time label) drawn in; or, with movie, its next frame. */
struct sv_movie;
SV_API sv_status sv_picture_write_image(const sv_picture *v, const char *path, const sv_camera *cam, float *rgba,
                                        float *rgb, const sv_transfer *tf, const double range[2], const char *field,
                                        double time, const double bounds[6], struct sv_movie *movie);

/* The option-table rows of the camera, colours and ray casting, in --help's order. */
#define SV_PICTURE_OPTIONS(a)                                                                                          \
  {"size", 0, SV_OPTION_STRING, &(a).size, "512x512", "WxH", "image size in pixels", 1, 0},                            \
      {"eye", 0, SV_OPTION_STRING, &(a).eye, NULL, "X,Y,Z", "camera position (with --at; default: fitted to the data)", 1, 0}, \
      {"at", 0, SV_OPTION_STRING, &(a).at, NULL, "X,Y,Z", "the point looked at", 1, 0},                                \
      {"up", 0, SV_OPTION_STRING, &(a).up, "0,0,1", "X,Y,Z", "up direction", 1, 0},                                    \
      {"fov", 0, SV_OPTION_DOUBLE, &(a).fov, "30", "DEG", "vertical field of view (perspective)", 0.01, 179},          \
      {"ortho", 0, SV_OPTION_DOUBLE, &(a).ortho, "0", "HEIGHT", "orthographic projection this many world units high", 0, \
       1e300},                                                                                                         \
      {"azimuth", 0, SV_OPTION_DOUBLE, &(a).azimuth, "30", "DEG", "fitted camera: turn about +z (0 looks from -y)", -1e6, 1e6}, \
      {"elevation", 0, SV_OPTION_DOUBLE, &(a).elevation, "20", "DEG", "fitted camera: height above the xy plane", -90, 90}, \
      {"colormap", 0, SV_OPTION_STRING, &(a).colormap, "cool-to-warm", "NAME",                                         \
       "viridis, inferno, cool-to-warm, grayscale, rainbow, blue-to-red", 1, 0},                                       \
      {"preset", 0, SV_OPTION_STRING, &(a).preset, NULL, "FILE",                                                       \
       "ParaView transfer function preset (.json, RGBPoints and Points), rescaled to the range", 1, 0},                \
      {"preset-name", 0, SV_OPTION_STRING, &(a).preset_name, NULL, "NAME", "the preset of that Name in a file of several", 1, \
       0},                                                                                                             \
      {"preset-absolute", 0, SV_OPTION_FLAG, &(a).preset_absolute, NULL, NULL,                                         \
       "the preset's values as they are, not rescaled to the range", 1, 0},                                            \
      {"color-space", 0, SV_OPTION_STRING, &(a).color_space, NULL, "SPACE",                                            \
       "colours between points: RGB, HSV, Lab, Diverging or Step (default: the preset's ColorSpace, else RGB)", 1, 0}, \
      {"opacity", 0, SV_OPTION_STRING, &(a).opacity, NULL, "V:A,...",                                                  \
       "opacity points (default: 0 at the range's low end to 1 at its top)", 1, 0},                                    \
      {"opacity-unit", 0, SV_OPTION_DOUBLE, &(a).unit, "0", "L",                                                       \
       "ParaView's scalar opacity unit distance (0: a twentieth of the diagonal)", 0, 1e300},                          \
      {"range", 0, SV_OPTION_STRING, &(a).range, NULL, "LO,HI", "values the colormap spans (default: the data's range)", 1, 0}, \
      {"background", 0, SV_OPTION_STRING, &(a).background, "0,0,0", "R,G,B", "background colour in [0, 1]", 1, 0},     \
      {"title", 0, SV_OPTION_STRING, &(a).title, NULL, "TEXT", "a title over the picture", 1, 0},                      \
      {"scalar-bar", 0, SV_OPTION_FLAG, &(a).scalar_bar, NULL, NULL,                                                   \
       "a scalar bar: the transfer function's colours and opacity, ticks, labels", 1, 0},                              \
      {"scalar-bar-title", 0, SV_OPTION_STRING, &(a).bar_title, NULL, "TEXT", "over the scalar bar (default: the field)", 1, \
       0},                                                                                                             \
      {"font", 0, SV_OPTION_STRING, &(a).font, NULL, "FILE", "TrueType font of the annotations (default: DejaVu Sans)", 1, 0}, \
      {"time-label", 0, SV_OPTION_FLAG, &(a).time_label, NULL, NULL, "the time of the step at the top left", 1, 0},    \
      {"outline", 0, SV_OPTION_FLAG, &(a).outline, NULL, NULL, "the volume's bounding box, its corners' coordinates", 1, 0}, \
      {"axes", 0, SV_OPTION_FLAG, &(a).axes, NULL, NULL, "an axes triad at the bottom left", 1, 0},                    \
      {"isosurface", 0, SV_OPTION_STRING, &(a).isosurface, NULL, "FIELD:V1,V2",                                        \
       "isosurfaces of a point (or cell) field drawn in the volume, from the cells", 1, 0},                            \
      {"slice", 0, SV_OPTION_STRING, &(a).slice, NULL, "SHAPE",                                                        \
       "a cross-section drawn in the volume: plane:ox,oy,oz,nx,ny,nz, sphere:cx,cy,cz,r or cylinder:px,py,pz,ax,ay,az,r", \
       1, 0},                                                                                                          \
      {"color-by", 0, SV_OPTION_STRING, &(a).color_by, NULL, "FIELD",                                                  \
       "colour the surfaces by this field (default: isosurfaces by their value, slices by the rendered field)", 1, 0}, \
      {"surface-opacity", 0, SV_OPTION_DOUBLE, &(a).surface_opacity, "1", "A", "the surfaces' opacity, in (0, 1]", 1e-6, 1}, \
      {"surface-color", 0, SV_OPTION_STRING, &(a).surface_color, NULL, "R,G,B", "one colour for the surfaces (in [0, 1])", 1, \
       0},                                                                                                             \
      {"surface-only", 0, SV_OPTION_FLAG, &(a).surface_only, NULL, NULL, "draw the surfaces alone (the volume transparent)", 1, \
       0},                                                                                                             \
      {"ray-step", 0, SV_OPTION_DOUBLE, &(a).step, "0", "H", "ray step in world units (0: the sample spacing)", 0, 1e300}, \
      {"termination", 0, SV_OPTION_DOUBLE, &(a).termination, "0.001", "T", "stop a ray when less than T of the light is left", \
       0, 0.999},                                                                                                      \
      {"no-cull", 0, SV_OPTION_FLAG, &(a).no_cull, NULL, NULL, "cast every pixel for every supervoxel (for timing)", 1, 0}, \
      {"no-skip", 0, SV_OPTION_FLAG, &(a).no_skip, NULL, NULL, "no BONO empty-space skipping (for timing)", 1, 0},     \
      {"jitter", 0, SV_OPTION_FLAG, &(a).jitter, NULL, NULL, "sample each step at a per-pixel offset (against wood-grain rings)", \
       1, 0},                                                                                                          \
      {"preintegrate", 0, SV_OPTION_FLAG, &(a).preintegrate, NULL, NULL,                                               \
       "pre-integrated steps: the transfer function integrated between samples (long steps stay accurate)", 1, 0},     \
      {"image-tolerance", 0, SV_OPTION_DOUBLE, &(a).image_tolerance, "0", "E",                                         \
       "cast every 4th pixel, refine where a cell's middle is more than E (0..1) off its corners' interpolation, "     \
       "interpolate elsewhere (0: every pixel)",                                                                       \
       0, 1},                                                                                                          \
      {"image-stride", 0, SV_OPTION_INT, &(a).image_stride, "4", "N",                                                  \
       "with --image-tolerance: the coarse rays every N pixels (2, 4, 8 or 16)", 2, 16},                               \
      {"shade", 0, SV_OPTION_FLAG, &(a).shade, NULL, NULL, "Phong shading with a headlight (gradients: --gradients, else auto)", \
       1, 0}

/* The rows of the casting details that --help lists after the MPI options. */
#define SV_PICTURE_DETAIL_OPTIONS(a)                                                                                   \
  {"subimages", 0, SV_OPTION_FLAG, &(a).subimages, NULL, NULL,                                                         \
   "cast each supervoxel into a sub-image and composite them (as ranks will)", 1, 0},                                  \
      {"no-adaptive", 0, SV_OPTION_FLAG, &(a).no_adaptive, NULL, NULL, "no long steps through homogeneous nodes", 1, 0}

#ifdef __cplusplus
}
#endif
