/* Titles, scalar bars, outlines and axes drawn into rendered images, text through FreeType
 * (supervox/annotate.h). */
#include "supervox/annotate.h"

#include <ft2build.h>
#include FT_FREETYPE_H

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void sv_annotations_init(sv_annotations *a)
{
  memset(a, 0, sizeof *a);
  a->text_rgb[0] = a->text_rgb[1] = a->text_rgb[2] = 1;
}

typedef struct canvas {
  float *px;
  int w, h, ch;
} canvas;

/* Colour c over pixel (x, y) with coverage a in [0, 1]; outside the image, nothing. */
static void blend(const canvas *cv, int x, int y, const float c[3], float a)
{
  if (x < 0 || y < 0 || x >= cv->w || y >= cv->h || !(a > 0))
    return;
  a = a > 1 ? 1 : a;
  float *p = &cv->px[(size_t)cv->ch * ((size_t)y * (size_t)cv->w + (size_t)x)];
  for (int k = 0; k < 3; ++k)
    p[k] = p[k] * (1 - a) + c[k] * a;
  if (cv->ch == 4) /* premultiplied: what covers it is opaque */
    p[3] = p[3] * (1 - a) + a;
}

/* The next code point of UTF-8 text (a malformed byte stands for itself). */
static unsigned long next_code(const char **s)
{
  const unsigned char *p = (const unsigned char *)*s;
  unsigned long c = p[0];
  int extra = c >= 0xF0 ? 3 : c >= 0xE0 ? 2 : c >= 0xC0 ? 1 : 0;
  if (extra)
    c &= 0x3F >> extra;
  int i = 1;
  for (; i <= extra && (p[i] & 0xC0) == 0x80; ++i)
    c = (c << 6) | (p[i] & 0x3F);
  *s += i <= extra ? 1 : i;
  return i <= extra ? p[0] : c;
}

/* The face at about px pixels: scaled, or a bitmap font's nearest strike. 0 on success. */
static int set_size(FT_Face face, int px)
{
  if (FT_IS_SCALABLE(face) || face->num_fixed_sizes <= 0)
    return FT_Set_Pixel_Sizes(face, 0, (FT_UInt)px) != 0;
  int best = 0;
  for (int i = 1; i < face->num_fixed_sizes; ++i)
    if (abs(face->available_sizes[i].height - px) < abs(face->available_sizes[best].height - px))
      best = i;
  return FT_Select_Size(face, best) != 0;
}

/* The width in pixels of text at the face's size. */
static int text_width(FT_Face face, const char *text)
{
  int w = 0;
  for (const char *s = text; *s;)
    if (!FT_Load_Char(face, next_code(&s), FT_LOAD_DEFAULT))
      w += (int)(face->glyph->advance.x >> 6);
  return w;
}

/* text with its baseline at y, starting at x. */
static void draw_text(const canvas *cv, FT_Face face, const char *text, int x, int y, const float c[3])
{
  for (const char *s = text; *s;) {
    if (FT_Load_Char(face, next_code(&s), FT_LOAD_RENDER))
      continue;
    const FT_GlyphSlot g = face->glyph;
    const FT_Bitmap *b = &g->bitmap;
    /* grey (outline fonts) or one bit a pixel (bitmap fonts: BDF, PCF, embedded strikes) */
    const int mono = b->pixel_mode == FT_PIXEL_MODE_MONO;
    if (mono || b->pixel_mode == FT_PIXEL_MODE_GRAY)
      for (unsigned r = 0; r < b->rows; ++r) {
        const unsigned char *row = b->buffer + (ptrdiff_t)r * b->pitch;
        for (unsigned q = 0; q < b->width; ++q) {
          const float cover = mono ? (float)((row[q / 8] >> (7 - q % 8)) & 1) : row[q] / 255.0f;
          blend(cv, x + g->bitmap_left + (int)q, y - g->bitmap_top + (int)r, c, cover);
        }
      }
    x += (int)(g->advance.x >> 6);
  }
}

static void fill_rect(const canvas *cv, int x0, int y0, int x1, int y1, const float c[3])
{
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x)
      blend(cv, x, y, c, 1);
}

/* Tick values: the range's ends and, between them, multiples of a round step (1, 2 or 5 times a
 * power of ten) giving two to five more, those too near an end (under a tenth of the range)
 * left out, as ParaView labels its bars. At most 8; returns how many. */
static int ticks(double lo, double hi, double out[8])
{
  int n = 0;
  out[n++] = hi;
  const double span = hi - lo;
  if (span > 0 && isfinite(span)) {
    double step = pow(10, floor(log10(span / 4)));
    if (span / step > 8)
      step *= span / (2 * step) > 8 ? 5 : 2;
    for (double v = ceil(lo / step) * step; v < hi && n < 7; v += step)
      if (v - lo > 0.1 * span && hi - v > 0.1 * span)
        out[n++] = fabs(v) < 1e-12 * span ? 0 : v; /* an exact 0, not 1e-17 */
  }
  if (hi > lo)
    out[n++] = lo;
  return n;
}

/* The bar: top hi, bottom lo, each row the transfer function's colour at its value, and its
 * opacity as a line across it (left 0, right 1); a frame, and ticks with labels (ticks). */
static void scalar_bar(const canvas *cv, FT_Face face, const sv_annotations *a, const sv_transfer *tf, double lo,
                       double hi, int size)
{
  double tv[8];
  const int nt = ticks(lo, hi, tv);
  const int margin = size, bw = size > 8 ? size : 8, bh = cv->h / 2;
  const int x0 = cv->w - margin - bw, y0 = (cv->h - bh) / 2, x1 = x0 + bw, y1 = y0 + bh;
  const double unit = sv_transfer_unit(tf);
  for (int y = y0; y < y1; ++y) {
    const double v = bh > 1 ? hi - (hi - lo) * (y - y0) / (bh - 1) : lo;
    double rgb[3], sigma;
    sv_transfer_eval(tf, v, rgb, &sigma);
    const float c[3] = {(float)rgb[0], (float)rgb[1], (float)rgb[2]};
    fill_rect(cv, x0, y, x1, y + 1, c);
    const double opacity = -expm1(-sigma * unit);
    const float ink = rgb[0] + rgb[1] + rgb[2] > 1.5 ? 0.0f : 1.0f, line[3] = {ink, ink, ink};
    blend(cv, x0 + (int)lround(opacity * (bw - 1)), y, line, 1);
  }
  const float *t = a->text_rgb;
  fill_rect(cv, x0 - 1, y0 - 1, x1 + 1, y0, t); /* frame */
  fill_rect(cv, x0 - 1, y1, x1 + 1, y1 + 1, t);
  fill_rect(cv, x0 - 1, y0, x0, y1, t);
  fill_rect(cv, x1, y0, x1 + 1, y1, t);
  for (int i = 0; i < nt; ++i) {
    const int y = hi > lo ? y0 + (int)lround((bh - 1) * (hi - tv[i]) / (hi - lo)) : y0;
    char label[32];
    snprintf(label, sizeof label, "%.4g", tv[i]);
    fill_rect(cv, x0 - size / 3 - 1, y, x0 - 1, y + 1, t);
    draw_text(cv, face, label, x0 - size / 3 - 3 - text_width(face, label), y + size / 3, t);
  }
  if (a->bar_title && *a->bar_title) {
    const int tw = text_width(face, a->bar_title);
    int x = x1 - tw; /* right-aligned with the bar, inside the image */
    x = x < 0 ? 0 : x;
    draw_text(cv, face, a->bar_title, x, y0 - size / 2 - 2, t);
  }
}

/* A line from (x0, y0) to (x1, y1), width wide, antialiased: each pixel near it covered by how
 * far its centre is from the segment. */
static void draw_line(const canvas *cv, double x0, double y0, double x1, double y1, double width, const float c[3])
{
  if (!isfinite(x0) || !isfinite(y0) || !isfinite(x1) || !isfinite(y1))
    return;
  const double r = 0.5 * width + 0.5, dx = x1 - x0, dy = y1 - y0, len2 = dx * dx + dy * dy;
  /* the pixels near it inside the image, both ends clamped (a segment far outside has none) */
  const double lo_x = fmax(fmin(x0, x1) - r, -1), hi_x = fmin(fmax(x0, x1) + r, cv->w);
  const double lo_y = fmax(fmin(y0, y1) - r, -1), hi_y = fmin(fmax(y0, y1) + r, cv->h);
  if (!(lo_x <= hi_x && lo_y <= hi_y))
    return;
  for (int y = (int)floor(lo_y); y <= (int)ceil(hi_y); ++y)
    for (int x = (int)floor(lo_x); x <= (int)ceil(hi_x); ++x) {
      const double px = x + 0.5, py = y + 0.5;
      double t = len2 > 0 ? ((px - x0) * dx + (py - y0) * dy) / len2 : 0;
      t = t < 0 ? 0 : t > 1 ? 1 : t;
      const double ex = px - (x0 + t * dx), ey = py - (y0 + t * dy);
      blend(cv, x, y, c, (float)(r - sqrt(ex * ex + ey * ey)));
    }
}

/* Where the camera puts point p: depth along its view direction (perspective) and the image
 * point, as sv_view_ray casts through it. */
typedef struct proj {
  double x, y, depth;
} proj;

static proj project(const sv_view *v, const double p[3])
{
  double d[3], r = 0, u = 0, z = 0;
  for (int k = 0; k < 3; ++k)
    d[k] = p[k] - v->eye[k];
  for (int k = 0; k < 3; ++k) {
    r += d[k] * v->right[k];
    u += d[k] * v->up[k];
    z += d[k] * v->fwd[k];
  }
  proj q = {0, 0, z};
  const double s = v->ortho ? 1 : 1 / z;
  q.x = (r * s + v->half_w) / v->dx;
  q.y = (v->half_h - u * s) / v->dy;
  return q;
}

/* The segment a-b in the image; in perspective its part in front of the eye (beyond near). */
static void draw_edge(const canvas *cv, const sv_view *v, const double a[3], const double b[3], double near,
                      const float c[3])
{
  double p[3], q[3];
  memcpy(p, a, sizeof p);
  memcpy(q, b, sizeof q);
  if (!v->ortho) {
    const double za = project(v, a).depth, zb = project(v, b).depth;
    if (za < near && zb < near)
      return;
    if (za < near || zb < near) { /* clip where depth = near */
      const double t = (near - za) / (zb - za);
      double *cut = za < near ? p : q;
      for (int k = 0; k < 3; ++k)
        cut[k] = a[k] + t * (b[k] - a[k]);
    }
  }
  const proj pa = project(v, p), pb = project(v, q);
  draw_line(cv, pa.x, pa.y, pb.x, pb.y, 1.0, c);
}

/* Corner i of the box (bit 0: x max, bit 1: y max, bit 2: z max). */
static void corner(const double b[6], int i, double out[3])
{
  for (int k = 0; k < 3; ++k)
    out[k] = b[2 * k + ((i >> k) & 1)];
}

/* The box's twelve edges, and its extent: the low corner's coordinates there and, at the far
 * end of each edge leaving it, that axis's high value — each label just outside the box as the
 * image shows it. */
static void outline(const canvas *cv, FT_Face face, const sv_view *v, const double b[6], const float c[3])
{
  double centre[3], diag = 0;
  for (int k = 0; k < 3; ++k) {
    centre[k] = 0.5 * (b[2 * k] + b[2 * k + 1]);
    diag += (b[2 * k + 1] - b[2 * k]) * (b[2 * k + 1] - b[2 * k]);
  }
  double dist = 0;
  for (int k = 0; k < 3; ++k)
    dist += (centre[k] - v->eye[k]) * (centre[k] - v->eye[k]);
  const double near = 1e-6 * (sqrt(dist) + sqrt(diag));
  for (int i = 0; i < 8; ++i)
    for (int k = 0; k < 3; ++k)
      if (!((i >> k) & 1)) { /* the edge from corner i along axis k */
        double p[3], q[3];
        corner(b, i, p);
        corner(b, i | 1 << k, q);
        draw_edge(cv, v, p, q, near, c);
      }
  const proj mid = project(v, centre);
  for (int i = 0; i < 4; ++i) {
    const int which = i == 0 ? 0 : 1 << (i - 1);
    double p[3];
    corner(b, which, p);
    const proj at = project(v, p);
    if ((!v->ortho && at.depth < near) || !(at.x >= 0 && at.x <= cv->w && at.y >= 0 && at.y <= cv->h))
      continue; /* a corner behind the eye or off the image has no label */
    char label[96];
    if (i == 0)
      snprintf(label, sizeof label, "(%.4g, %.4g, %.4g)", p[0], p[1], p[2]);
    else
      snprintf(label, sizeof label, "%c = %.4g", "xyz"[i - 1], p[i - 1]);
    const int tw = text_width(face, label), th = (int)(face->size->metrics.ascender >> 6);
    double ox = at.x - mid.x, oy = at.y - mid.y; /* away from the box's middle */
    const double len = sqrt(ox * ox + oy * oy);
    ox = len > 0 && isfinite(len) ? ox / len : 0;
    oy = len > 0 && isfinite(len) ? oy / len : 1;
    int x = (int)lround(at.x + ox * (4 + 0.5 * tw) - 0.5 * tw), y = (int)lround(at.y + oy * (4 + 0.5 * th) + 0.5 * th);
    x = x < 0 ? 0 : x + tw > cv->w ? cv->w - tw : x; /* kept inside the image */
    y = y < th ? th : y > cv->h - 2 ? cv->h - 2 : y;
    draw_text(cv, face, label, x, y, c);
  }
}

/* Three arrows at the bottom left, x red, y yellow, z green as in ParaView's orientation axes,
 * each the direction of its axis as the camera turns it (orthographically: only the camera's
 * rotation), with its letter at the tip. */
static void axes(const canvas *cv, FT_Face face, const sv_view *v, int size)
{
  static const float colour[3][3] = {{1, 0.15f, 0.15f}, {1, 1, 0.2f}, {0.2f, 1, 0.2f}};
  const double len = 2.5 * size, cx = size + len, cy = cv->h - size - len;
  int order[3] = {0, 1, 2}; /* the farthest-pointing axis first, so the nearer ones lie over it */
  for (int i = 0; i < 3; ++i)
    for (int j = i + 1; j < 3; ++j)
      if (v->fwd[order[j]] > v->fwd[order[i]]) {
        const int t = order[i];
        order[i] = order[j];
        order[j] = t;
      }
  for (int k = 0; k < 3; ++k) {
    const int a = order[k];
    const double ex = v->right[a] * len, ey = -v->up[a] * len;
    draw_line(cv, cx, cy, cx + ex, cy + ey, 2.0, colour[a]);
    const char name[2] = {"XYZ"[a], 0};
    const int tw = text_width(face, name);
    const double tip = sqrt(ex * ex + ey * ey) > 1e-9 ? 1 : 0;
    draw_text(cv, face, name, (int)lround(cx + ex * (1 + 0.25 * tip) - 0.5 * tw),
              (int)lround(cy + ey * (1 + 0.25 * tip) + 0.35 * size), colour[a]);
  }
}

/* A categorical bar: a swatch a category (values increasing: the highest at the top), each its
 * value's colour (the transfer function's at it) and its label at the left. */
static void category_bar(const canvas *cv, FT_Face face, const sv_annotations *a, const sv_transfer *tf,
                         const double *values, int count, int size)
{
  const int margin = size, bw = size > 8 ? size : 8, bh = cv->h / 2;
  const int x0 = cv->w - margin - bw, y0 = (cv->h - bh) / 2, x1 = x0 + bw;
  const int sh = bh / count > 2 ? bh / count : 2; /* swatch height, a pixel between swatches */
  const float *t = a->text_rgb;
  for (int i = 0; i < count; ++i) {
    const double v = values[count - 1 - i];
    double rgb[3], sigma;
    sv_transfer_eval(tf, v, rgb, &sigma);
    const float c[3] = {(float)rgb[0], (float)rgb[1], (float)rgb[2]};
    const int ys = y0 + i * sh;
    fill_rect(cv, x0 - 1, ys - 1, x1 + 1, ys + sh, t); /* a frame round each */
    fill_rect(cv, x0, ys, x1, ys + sh - 1, c);
    char label[32];
    snprintf(label, sizeof label, "%.10g", v);
    if (sh >= size / 2 || i % ((size / 2 + sh - 1) / sh) == 0) /* labels that fit */
      draw_text(cv, face, label, x0 - 4 - text_width(face, label), ys + sh / 2 + size / 3, t);
  }
  if (a->bar_title && *a->bar_title) {
    const int tw = text_width(face, a->bar_title);
    int x = x1 - tw;
    x = x < 0 ? 0 : x;
    draw_text(cv, face, a->bar_title, x, y0 - size / 2 - 2, t);
  }
}

sv_status sv_image_annotate(float *pixels, int width, int height, int channels, const sv_annotations *a,
                            const sv_transfer *tf, double lo, double hi)
{
  if (!a->title && !a->scalar_bar && !a->corner && !a->outline && !a->axes)
    return SV_OK;
  SV_CHECK(channels == 3 || channels == 4, SV_ERR_ARG, "annotations: %d channels (3 or 4)", channels);
  SV_CHECK(!a->scalar_bar || (width >= 48 && height >= 48), SV_ERR_ARG,
           "a scalar bar needs an image of at least 48x48 pixels, not %dx%d", width, height);
  SV_CHECK(!a->scalar_bar || (tf && isfinite(lo) && isfinite(hi) && lo <= hi), SV_ERR_ARG,
           "a scalar bar needs a transfer function over a finite range");
  SV_CHECK(!(a->outline || a->axes) || (a->camera && sv_camera_check(a->camera) == SV_OK), SV_ERR_ARG,
           "an outline or axes need the frame's camera");
  for (int k = 0; a->outline && k < 3; ++k)
    SV_CHECK(isfinite(a->bounds[2 * k]) && isfinite(a->bounds[2 * k + 1]) && a->bounds[2 * k] <= a->bounds[2 * k + 1],
             SV_ERR_ARG, "an outline needs finite bounds, low <= high");
  const char *font = a->font ? a->font : SV_DEFAULT_FONT;
  FT_Library lib = NULL;
  FT_Face face = NULL;
  SV_CHECK(FT_Init_FreeType(&lib) == 0, SV_ERR_EXTERNAL, "FreeType did not start");
  const FT_Error fe = FT_New_Face(lib, font, 0, &face);
  if (fe) {
    FT_Done_FreeType(lib);
    return sv_error(SV_ERR_IO, "font %s: %s", font,
                    fe == FT_Err_Cannot_Open_Resource ? "cannot be opened (fonts-dejavu-core gives the default)"
                                                      : "not a font FreeType reads");
  }
  const canvas cv = {pixels, width, height, channels};
  const int small = height / 40 > 10 ? height / 40 : 10, big = height / 24 > 12 ? height / 24 : 12;
  sv_status st = SV_OK;
  if (a->title && *a->title && set_size(face, big) == 0) {
    const int tw = text_width(face, a->title), x = (width - tw) / 2;
    draw_text(&cv, face, a->title, x > 0 ? x : 0, big + big / 2, a->text_rgb);
  }
  if (a->corner && *a->corner && set_size(face, small) == 0)
    draw_text(&cv, face, a->corner, small, small + small / 2, a->text_rgb);
  if (a->outline || a->axes) {
    sv_view v;
    sv_view_init(a->camera, &v);
    if (set_size(face, small) == 0) {
      if (a->outline)
        outline(&cv, face, &v, a->bounds, a->text_rgb);
      if (a->axes)
        axes(&cv, face, &v, small);
    } else
      st = sv_error(SV_ERR_EXTERNAL, "font %s: no %d-pixel size", font, small);
  }
  /* the categories: those given, else the range's integers (up to 32 swatches) */
  double ints[32];
  const double first = ceil(lo), span = floor(hi) - first + 1;
  const double *cats = a->categories;
  int ncats = a->categories ? a->ncategories : span >= 1 && span <= 32 ? (int)span : 0;
  for (int i = 0; !a->categories && i < ncats; ++i)
    ints[i] = first + i;
  if (!a->categories)
    cats = ints;
  if (a->scalar_bar && st == SV_OK) {
    if (set_size(face, small) == 0 && a->categorical && ncats >= 1 && ncats <= 32)
      category_bar(&cv, face, a, tf, cats, ncats, small);
    else if (set_size(face, small) == 0)
      scalar_bar(&cv, face, a, tf, lo, hi, small);
    else
      st = sv_error(SV_ERR_EXTERNAL, "font %s: no %d-pixel size", font, small);
  }
  FT_Done_Face(face);
  FT_Done_FreeType(lib);
  return st;
}
