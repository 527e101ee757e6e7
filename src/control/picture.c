/* The picture options shared by `supervox render` and the server (sv_picture_args.h). */
#include "supervox/picture.h"

#include "supervox/annotate.h"
#include "supervox/image.h"
#include "supervox/movie.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

sv_status sv_picture_parse_vec(const char *text, double *out, int n, const char *what)
{
  const char *p = text;
  for (int i = 0; i < n; ++i) {
    char *end;
    out[i] = strtod(p, &end);
    SV_CHECK(end != p && isfinite(out[i]) && (i == n - 1 ? *end == 0 : *end == ','), SV_ERR_ARG,
             "%s '%s' is not %d comma-separated numbers", what, text, n);
    p = end + 1;
  }
  return SV_OK;
}

/* Whether the preset giving the colours is categorical, and its annotated values (up to 32, for
 * the bar's swatches; more: the bar shows the range's integers). */
static void note_categories(sv_picture *v, const sv_preset *p)
{
  v->categorical = p->nindexed > 0 && p->nc == 0;
  v->ncategories = 0;
  v->annotated = p->nannotated > 0;
  if (!v->categorical || p->nannotated > 32)
    return;
  for (int i = 0; i < p->nannotated; ++i) { /* insertion into increasing order */
    int j = v->ncategories++;
    for (; j > 0 && v->categories[j - 1] > p->annotated[i]; --j)
      v->categories[j] = v->categories[j - 1];
    v->categories[j] = p->annotated[i];
  }
}

/* --isosurface, --slice and how they are drawn. */
static sv_status view_parse_surfaces(const sv_picture_args *a, sv_picture *v)
{
  if (a->isosurface) {
    sv_surface_spec_init(&v->surfaces[v->nsurfaces]);
    if (sv_surface_spec_isosurface(&v->surfaces[v->nsurfaces], a->isosurface) != SV_OK)
      return sv_error_prefix(SV_ERR_ARG, "--isosurface");
    ++v->nsurfaces;
  }
  if (a->slice) {
    sv_surface_spec_init(&v->surfaces[v->nsurfaces]);
    if (sv_surface_spec_slice(&v->surfaces[v->nsurfaces], a->slice) != SV_OK)
      return sv_error_prefix(SV_ERR_ARG, "--slice");
    ++v->nsurfaces;
  }
  if (!v->nsurfaces && (a->color_by || a->surface_color || a->surface_only || a->surface_opacity != 1))
    return sv_error(SV_ERR_ARG,
                    "--color-by, --surface-color, --surface-opacity and --surface-only go with --isosurface or --slice");
  if (a->color_by && (!*a->color_by || strlen(a->color_by) >= sizeof v->surfaces[0].color_by))
    return sv_error(SV_ERR_ARG, "--color-by: a field's name");
  if (a->color_by && a->surface_color)
    return sv_error(SV_ERR_ARG, "--color-by or --surface-color, not both");
  v->color_by = a->color_by;
  v->surface_opacity = (float)a->surface_opacity;
  v->surface_only = a->surface_only;
  if (a->surface_color) {
    double c[3];
    if (sv_picture_parse_vec(a->surface_color, c, 3, "--surface-color") != SV_OK || !(c[0] >= 0 && c[0] <= 1) ||
        !(c[1] >= 0 && c[1] <= 1) || !(c[2] >= 0 && c[2] <= 1)) {
      return sv_error(SV_ERR_ARG, "--surface-color %s: R,G,B each in [0, 1]", a->surface_color);
    }
    v->has_surface_color = 1;
    for (int k = 0; k < 3; ++k)
      v->surface_rgb[k] = (float)c[k];
  }
  return SV_OK;
}

sv_status sv_picture_parse(const sv_picture_args *a, sv_picture *v)
{
  memset(v, 0, sizeof *v);
  double bg[3];
  if (sv_picture_parse_vec(a->background, bg, 3, "--background") != SV_OK ||
      (a->range && sv_picture_parse_vec(a->range, v->range, 2, "--range") != SV_OK) ||
      (a->eye && sv_picture_parse_vec(a->eye, v->eye, 3, "--eye") != SV_OK) ||
      (a->at && sv_picture_parse_vec(a->at, v->at, 3, "--at") != SV_OK) ||
      sv_picture_parse_vec(a->up, v->up, 3, "--up") != SV_OK)
    return SV_ERR_ARG; /* the message says which */
  for (int k = 0; k < 3; ++k) {
    if (!(bg[k] >= 0 && bg[k] <= 1))
      return sv_error(SV_ERR_ARG, "--background %s: each of R, G, B must be in [0, 1]", a->background);
    v->background[k] = (float)bg[k];
  }
  v->has_range = a->range != NULL;
  if (v->has_range && !(v->range[0] <= v->range[1]))
    return sv_error(SV_ERR_ARG, "--range %s: LO must not exceed HI", a->range);
  char *xend = NULL, *yend = NULL;
  const long sw = strtol(a->size, &xend, 10), sh = xend && *xend == 'x' ? strtol(xend + 1, &yend, 10) : -1;
  v->width = sw >= 1 && sw <= 32768 ? (int)sw : 0;
  v->height = sh >= 1 && sh <= 32768 ? (int)sh : 0;
  if (!v->width || !v->height || !yend || *yend)
    return sv_error(SV_ERR_ARG, "--size '%s' is not WxH with sides in 1..32768", a->size);
  if ((a->eye != NULL) != (a->at != NULL))
    return sv_error(SV_ERR_ARG, "give --eye with --at");
  v->has_eye = a->eye != NULL;
  if (v->has_eye) { /* a camera that cannot look: a usage error too */
    sv_camera cam = {{v->eye[0], v->eye[1], v->eye[2]}, {v->at[0], v->at[1], v->at[2]}, {v->up[0], v->up[1], v->up[2]},
                     a->fov, a->ortho, v->width, v->height};
    if (sv_camera_check(&cam) != SV_OK)
      return SV_ERR_ARG; /* the message says which */
  }
  v->fov = a->fov;
  v->ortho = a->ortho;
  v->azimuth = a->azimuth;
  v->elevation = a->elevation;
  v->unit = a->unit;
  v->colormap = a->colormap;
  const double *cmx;
  const float *cmrgb;
  int cmn;
  sv_preset builtin;
  if (a->colormap && sv_colormap(a->colormap, &cmx, &cmrgb, &cmn) != SV_OK) { /* else one of ParaView's by name */
    if (sv_preset_builtin(a->colormap, &builtin) == SV_OK) {
      note_categories(v, &builtin);
      sv_preset_free(&builtin);
    } else {
      const char *names[128];
      int n = 0;
      for (const char *name; n < 64 && (name = sv_colormap_name(n)); ++n)
        names[n] = name;
      for (int k = 0; n < 128 && (names[n] = sv_preset_builtin_name(k)); ++k)
        ++n;
      const char *near = sv_closest_name(a->colormap, names, n);
      return sv_error(SV_ERR_ARG,
                      "no colormap '%s' (viridis, inferno, cool-to-warm, grayscale, rainbow, blue-to-red, or one of "
                      "ParaView's presets by its name: supervox colormaps lists them)%s%s%s",
                      a->colormap, near ? "; did you mean '" : "", near ? near : "", near ? "'?" : "");
    }
  }
  SV_CALL(view_parse_surfaces(a, v));
  v->preset = a->preset;
  v->preset_name = a->preset_name;
  v->preset_absolute = a->preset_absolute;
  v->title = a->title;
  v->bar_title = a->bar_title;
  v->font = a->font;
  v->scalar_bar = a->scalar_bar;
  v->time_label = a->time_label;
  v->outline = a->outline;
  v->axes = a->axes;
  if (a->scalar_bar && (v->width < 48 || v->height < 48))
    return sv_error(SV_ERR_ARG, "--scalar-bar needs an image of at least 48x48 pixels, not %dx%d", v->width, v->height);
  v->has_color_space = a->color_space != NULL;
  if (a->color_space && sv_color_space_parse(a->color_space, &v->color_space) != SV_OK)
    return sv_error_prefix(SV_ERR_ARG, "--color-space");
  if ((a->preset_name || a->preset_absolute) && !a->preset)
    return sv_error(SV_ERR_ARG, "--preset-name and --preset-absolute go with --preset FILE");
  if (a->preset) { /* which preset of the file: a usage error before any work (a file that cannot be
                      read is a runtime one, said when it is read) */
    sv_preset p;
    const sv_status st = sv_preset_read(a->preset, a->preset_name, &p);
    if (st == SV_OK) {
      if (p.nc > 0 || p.nindexed > 0) /* its colours win over --colormap's (opacity alone: the colormap's) */
        note_categories(v, &p);
      sv_preset_free(&p);
    }
    if (st == SV_ERR_ARG) {
      char said[1024];
      snprintf(said, sizeof said, "%s", sv_last_error());
      return sv_error(SV_ERR_ARG, "--preset %s", said);
    }
  }
  v->opacity = a->opacity;
  if (a->opacity) { /* malformed points are a usage error, found before any work */
    double *ox = NULL;
    float *oa = NULL;
    int no = 0;
    const sv_status st = sv_parse_opacity(a->opacity, &ox, &oa, &no);
    free(ox);
    free(oa);
    if (st != SV_OK)
      return sv_error_prefix(SV_ERR_ARG, "--opacity");
  }
  sv_render_options_init(&v->render);
  v->render.step = a->step;
  v->render.termination = (float)a->termination;
  v->render.cull = !a->no_cull;
  v->render.skip = !a->no_skip;
  v->render.adaptive = !a->no_adaptive;
  v->render.shade = a->shade;
  v->render.jitter = a->jitter;
  v->render.image_tolerance = (float)a->image_tolerance;
  v->render.preintegrate = a->preintegrate;
  v->render.image_stride = a->image_stride;
  if (a->image_stride & (a->image_stride - 1))
    return sv_error(SV_ERR_ARG, "--image-stride %d: give 2, 4, 8 or 16", a->image_stride);
  v->render.subimages = a->subimages;
  if (v->categorical && !v->annotated && v->has_range) { /* categories over a given range: checked now */
    const double n = floor(v->range[1]) - ceil(v->range[0]) + 1;
    if (!(n >= 1 && n <= SV_MAX_CATEGORIES))
      return sv_error(SV_ERR_ARG, "a categorical map over --range %g,%g: %.0f integers (1 to %d)", v->range[0],
                      v->range[1], n < 1 ? 0 : n, SV_MAX_CATEGORIES);
  }
  return SV_OK;
}

void sv_picture_range(const sv_picture *v, double lo, double hi, double out[2])
{
  out[0] = v->has_range ? v->range[0] : lo;
  out[1] = v->has_range ? v->range[1] : hi;
  if (!v->has_range && out[0] == out[1] && isfinite(out[0])) { /* a constant field shows, mid-map */
    const double half = 0.5 * fmax(fabs(out[0]), 1.0);
    out[0] -= half;
    out[1] += half;
  }
}

sv_status sv_picture_camera(const sv_picture *v, const double bounds[6], sv_camera *cam)
{
  memset(cam, 0, sizeof *cam);
  if (v->has_eye) {
    memcpy(cam->eye, v->eye, sizeof cam->eye);
    memcpy(cam->at, v->at, sizeof cam->at);
    memcpy(cam->up, v->up, sizeof cam->up);
    cam->fov = v->fov;
    cam->ortho_height = v->ortho;
    cam->width = v->width;
    cam->height = v->height;
  } else {
    sv_camera_fit(bounds, v->azimuth, v->elevation, v->fov, v->width, v->height, cam);
    if (v->ortho > 0)
      cam->ortho_height = v->ortho;
  }
  return sv_camera_check(cam);
}

/* The transfer function the options describe, scaled to the value range [lo, hi]. */
/* Points x[0..n) moved linearly from their own span onto [lo, hi] (ParaView's rescale of a
 * preset to the data range); one point, or a span of nothing, goes to the middle. */
static void rescale(double *x, int n, double lo, double hi)
{
  if (n <= 0)
    return;
  const double a = x[0], b = x[n - 1];
  for (int i = 0; i < n; ++i)
    x[i] = b > a ? lo + (x[i] - a) * ((hi - lo) / (b - a)) : 0.5 * (lo + hi);
  x[n - 1] = b > a ? hi : x[n - 1]; /* exactly the end, whatever the rounding */
}

static sv_status make_transfer(const sv_picture *v, double unit, double lo, double hi, sv_transfer **out)
{
  const char *colormap = v->colormap, *preset = v->preset, *opacity = v->opacity;
  sv_color_space space = SV_COLOR_RGB;
  double *cx = NULL, *ox = NULL;
  float *crgb = NULL, *oa = NULL;
  int nc = 0, no = 0, categorical = 0;
  sv_status st = SV_OK;
  const double *mx;
  const float *mrgb;
  int n;
  /* the file's preset gives the opacity (if it has any) and the colours (if it has any; else the
   * colormap does: a short name, or one of ParaView's presets by its name) */
  sv_preset file = {0}, builtin = {0}, *colours = NULL;
  if (preset && (st = sv_preset_read(preset, v->preset_name, &file)) == SV_OK) {
    ox = file.ox, oa = file.a, no = file.no;
    file.ox = NULL, file.a = NULL;
    if (no > 0 && !v->preset_absolute)
      rescale(ox, no, lo, hi);
    if (file.nc > 0 || file.nindexed > 0)
      colours = &file;
  }
  if (st == SV_OK && !colours && colormap && sv_colormap(colormap, &mx, &mrgb, &n) != SV_OK &&
      (st = sv_preset_builtin(colormap, &builtin)) == SV_OK)
    colours = &builtin;
  if (st == SV_OK && colours) {
    space = colours->space;
    if (colours->nc == 0) { /* categorical: the categories' own values, stepwise */
      st = sv_preset_categories(colours, lo, hi, &cx, &crgb, &nc);
      space = SV_COLOR_STEP;
      categorical = 1;
    } else {
      cx = colours->cx, crgb = colours->rgb, nc = colours->nc;
      colours->cx = NULL, colours->rgb = NULL;
      if (!(colours == &file && v->preset_absolute))
        rescale(cx, nc, lo, hi);
    }
  }
  sv_preset_free(&file);
  sv_preset_free(&builtin);
  if (st == SV_OK && nc == 0) {
    st = sv_colormap(colormap, &mx, &mrgb, &n);
    space = sv_colormap_space(colormap);
    if (st == SV_OK && (cx = malloc(sizeof *cx * (size_t)n)) && (crgb = malloc(sizeof *crgb * 3 * (size_t)n))) {
      for (int i = 0; i < n; ++i)
        cx[i] = lo + mx[i] * (hi - lo);
      memcpy(crgb, mrgb, sizeof *crgb * 3 * (size_t)n);
      nc = n;
    } else if (st == SV_OK) {
      st = sv_error(SV_ERR_NOMEM, "out of memory");
    }
  }
  if (st == SV_OK && opacity) {
    free(ox);
    free(oa);
    ox = NULL;
    oa = NULL;
    st = sv_parse_opacity(opacity, &ox, &oa, &no);
  }
  if (st == SV_OK && no == 0) { /* ParaView's default: a ramp over the range (categories: all alike, half) */
    free(ox);
    free(oa);
    ox = malloc(2 * sizeof *ox);
    oa = malloc(2 * sizeof *oa);
    if (ox && oa) {
      ox[0] = lo, ox[1] = hi, oa[0] = categorical ? 0.5f : 0, oa[1] = categorical ? 0.5f : 1;
      no = 2;
    } else {
      st = sv_error(SV_ERR_NOMEM, "out of memory");
    }
  }
  for (int i = 0; st == SV_OK && v->surface_only && i < no; ++i)
    oa[i] = 0; /* the surfaces alone: the volume's colours stay (surfaces take them) */
  if (st == SV_OK)
    st = sv_transfer_create(cx, crgb, nc, ox, oa, no, unit, lo, hi, out);
  if (st == SV_OK) /* the option's colour space, else the preset's */
    sv_transfer_set_color_space(*out, v->has_color_space ? v->color_space : space);
  free(cx);
  free(crgb);
  free(ox);
  free(oa);
  return st;
}

sv_status sv_picture_transfer(const sv_picture *v, const double bounds[6], const double range[2], sv_transfer **tf)
{
  double unit = v->unit;
  if (unit == 0)
    unit = sqrt((bounds[1] - bounds[0]) * (bounds[1] - bounds[0]) + (bounds[3] - bounds[2]) * (bounds[3] - bounds[2]) +
                (bounds[5] - bounds[4]) * (bounds[5] - bounds[4])) / 20.0;
  return make_transfer(v, unit, range[0], range[1], tf);
}

const char *sv_picture_empty(const float *rgba, int width, int height, const sv_render_stats *rs, int reference)
{
  for (int64_t p = 0; p < (int64_t)width * height; ++p)
    if (rgba[4 * p + 3] >= 0.5f / 255)
      return NULL;
  if (reference)
    return "the camera looks away from the mesh, or the transfer function is transparent or too thin over its values";
  if (rs->supervoxels_drawn == 0 && rs->supervoxels_transparent > 0 && rs->supervoxels_offscreen == 0)
    return "the transfer function is transparent over every value present";
  if (rs->rays == 0 && rs->supervoxels_transparent > 0)
    return "what is on screen is transparent under the transfer function";
  if (rs->rays == 0)
    return "no ray meets the volume: the camera looks away from it, or it is off screen";
  return "the opacity is too low to show at this size: raise the opacity or lower the opacity unit";
}

void sv_picture_annotations(const sv_picture *v, const char *field, const sv_camera *cam, const double bounds[6],
                      sv_annotations *out)
{
  sv_annotations_init(out);
  out->outline = v->outline;
  out->axes = v->axes;
  out->camera = cam;
  memcpy(out->bounds, bounds, sizeof out->bounds);
  out->title = v->title;
  out->scalar_bar = v->scalar_bar;
  out->categorical = v->categorical;
  out->categories = v->ncategories ? v->categories : NULL;
  out->ncategories = v->ncategories;
  out->bar_title = v->bar_title ? v->bar_title : field;
  out->font = v->font;
  const float *bg = v->background, lum = 0.2126f * bg[0] + 0.7152f * bg[1] + 0.0722f * bg[2];
  for (int k = 0; k < 3; ++k)
    out->text_rgb[k] = lum < 0.5f ? 1.0f : 0.0f;
}

void sv_picture_time_label(const sv_picture *v, double time, char *buf, size_t cap, sv_annotations *out)
{
  if (!v->time_label)
    return;
  snprintf(buf, cap, "t = %.6g", time);
  out->corner = buf;
}

sv_status sv_picture_write_image(const sv_picture *v, const char *path, const sv_camera *cam, float *rgba, float *rgb,
                              const sv_transfer *tf, const double range[2], const char *field, double time,
                              const double bounds[6], sv_movie *movie)
{
  const char *dot = strrchr(path, '.');
  const int exr = !movie && dot && !strcmp(dot, ".exr");
  if (!exr)
    sv_image_over_background(rgba, cam->width, cam->height, v->background, rgb);
  sv_annotations an;
  char corner[64];
  sv_picture_annotations(v, field, cam, bounds, &an);
  sv_picture_time_label(v, time, corner, sizeof corner, &an);
  SV_CALL(sv_image_annotate(exr ? rgba : rgb, cam->width, cam->height, exr ? 4 : 3, &an, tf, range[0], range[1]));
  if (movie) /* the next frame of the movie */
    return sv_movie_frame(movie, rgb);
  return sv_image_write(path, cam->width, cam->height, exr ? 4 : 3, exr ? rgba : rgb);
}
