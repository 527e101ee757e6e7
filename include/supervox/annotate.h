/* supervox: annotations drawn into a rendered image — a title, a scalar bar (the transfer
 * function's colours and opacity over its value range, ticks at its ends and round values between,
 * labels and the field's name), the bounding box's outline with its coordinates, an axes triad —
 * with text through FreeType in a TrueType font (Debian's DejaVu Sans unless told otherwise).
 * Not collective. */
#pragma once

#include "supervox/render.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct sv_annotations {
  const char *title;      /* UTF-8, centred at the top; NULL: none */
  int scalar_bar;         /* a scalar bar at the right */
  const char *bar_title;  /* over the bar (the field's name and units); NULL: none */
  const char *corner;     /* UTF-8, at the top left (the time of the step); NULL: none */
  const char *font;       /* a TrueType or OpenType file; NULL: SV_DEFAULT_FONT */
  float text_rgb[3];      /* the text's and ticks' colour */
  int outline;            /* the edges of bounds as the camera sees them, its corners' coordinates */
  int axes;               /* an axes triad at the bottom left, turned as the camera sees x, y, z */
  const sv_camera *camera;/* the frame's camera: needed by outline and axes */
  double bounds[6];       /* xmin, xmax, ymin, ymax, zmin, zmax: the outline's box */
  int categorical;        /* the bar as swatches, one a category (up to 32; else continuous): */
  const double *categories; /* the categories' values, increasing; NULL: every integer of the range */
  int ncategories;
} sv_annotations;

#define SV_DEFAULT_FONT "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf"

/* No title, no bar, the default font, white text. */
SV_API void sv_annotations_init(sv_annotations *a);

/* Draws a's annotations into pixels (width x height, channels 3: colour, or 4: premultiplied
 * RGBA, which the drawing makes opaque where it covers), the scalar bar of tf over [lo, hi].
 * SV_ERR_IO naming the font file when it cannot be loaded; SV_ERR_ARG for an image too small for
 * what is asked. */
SV_API sv_status sv_image_annotate(float *pixels, int width, int height, int channels, const sv_annotations *a,
                                   const sv_transfer *tf, double lo, double hi);

#ifdef __cplusplus
}
#endif
