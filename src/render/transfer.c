/* Transfer functions: piecewise-linear colour and opacity, extinction from ParaView's unit
 * distance, a lookup table for the ray caster, colormaps and ParaView presets. */
#include "supervox/render.h"
#include "render/transfer_impl.h"

#include "core/alloc.h"
#include "core/serial.h"
#include "supervox/files.h"

#include <cjson/cJSON.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { LUT_SIZE = 4096 };

/* The largest opacity used: a = 1 would be infinite extinction. */
static const double MAX_OPACITY = 1.0 - 1e-7;

/* The ray caster finds a value's table entry in float, (v - lo) * (LUT_SIZE - 1) / (hi - lo):
 * the table's width must keep that factor finite in float, and its ends float values. */
static const double MIN_TABLE_WIDTH = 1e-34;

int transfer_segment(const double *x, int n, double v)
{
  int lo = 0, hi = n - 1;
  while (hi - lo > 1) { /* a value at a repeated point takes the last of them (a step in the map) */
    const int mid = (lo + hi) / 2;
    if (x[mid] <= v)
      lo = mid;
    else
      hi = mid;
  }
  return lo;
}

static double pwl(const double *x, const float *y, int stride, int n, double v, int ch)
{
  if (n == 0)
    return 0;
  if (v <= x[0])
    return y[ch];
  if (v >= x[n - 1])
    return y[stride * (n - 1) + ch];
  const int lo = transfer_segment(x, n, v), hi = lo + 1;
  const double w = x[hi] > x[lo] ? (v - x[lo]) / (x[hi] - x[lo]) : 1.0;
  return (1 - w) * y[stride * lo + ch] + w * y[stride * hi + ch];
}

void sv_transfer_eval(const sv_transfer *t, double v, double rgb[3], double *sigma)
{
  transfer_color_at(t, v, rgb);
  const double a = fmin(pwl(t->opacity_x, t->opacity_a, 1, t->nopacity, v, 0), MAX_OPACITY);
  *sigma = -log1p(-a) / t->unit;
}

static sv_status check_points(const double *x, const float *y, int stride, int n, const char *what)
{
  for (int i = 0; i < n; ++i) {
    SV_CHECK(isfinite(x[i]), SV_ERR_ARG, "%s point %d has a non-finite value", what, i);
    SV_CHECK(i == 0 || x[i] >= x[i - 1], SV_ERR_ARG, "%s points are not in ascending order (%g after %g)", what, x[i],
             x[i - 1]);
    for (int c = 0; c < stride; ++c)
      SV_CHECK(y[stride * i + c] >= 0 && y[stride * i + c] <= 1, SV_ERR_ARG, "%s point %d: %g is outside [0, 1]",
               what, i, (double)y[stride * i + c]);
  }
  return SV_OK;
}

sv_status sv_transfer_create(const double *cx, const float *rgb, int nc, const double *ox, const float *a, int no,
                             double unit, double lo, double hi, sv_transfer **out)
{
  *out = NULL;
  SV_CHECK(nc >= 0 && no >= 1, SV_ERR_ARG, "a transfer function needs opacity points");
  SV_CHECK(unit > 0 && isfinite(unit), SV_ERR_ARG, "opacity unit distance %g must be positive", unit);
  /* sigma = -ln(1 - a) / unit goes into a float table: at most 16.2 / unit */
  SV_CHECK(unit >= 1e-37, SV_ERR_ARG,
           "opacity unit distance %g is too small: the extinction of an opaque value, -ln(1 - a)/unit, overflows "
           "32-bit floats (the unit must be at least 1e-37)",
           unit);
  SV_CHECK(isfinite(lo) && isfinite(hi) && lo <= hi, SV_ERR_ARG, "value range [%g, %g] is not finite and ascending",
           lo, hi);
  SV_CHECK(fabs(lo) <= FLT_MAX && fabs(hi) <= FLT_MAX, SV_ERR_RANGE,
           "value range [%g, %g] reaches beyond 32-bit floats (3.4e38), which the volume and its tables hold", lo,
           hi);
  SV_CALL(check_points(cx, rgb, 3, nc, "colour"));
  SV_CALL(check_points(ox, a, 1, no, "opacity"));
  sv_transfer *t;
  SV_CALL(SV_CALLOC(t, 1, "a transfer function"));
  t->serial = sv_serial_next();
  sv_status st = SV_OK;
  SV_TRY(st, SV_ALLOC(t->color_x, (size_t)nc + 1, "colour points"), fail);
  SV_TRY(st, SV_ALLOC(t->color_rgb, 3 * (size_t)nc + 1, "colour points"), fail);
  SV_TRY(st, SV_ALLOC(t->opacity_x, (size_t)no, "opacity points"), fail);
  SV_TRY(st, SV_ALLOC(t->opacity_a, (size_t)no, "opacity points"), fail);
  SV_TRY(st, SV_ALLOC(t->lut, 4 * (size_t)LUT_SIZE, "a transfer table"), fail);
  memcpy(t->color_x, cx, sizeof *cx * (size_t)nc);
  memcpy(t->color_rgb, rgb, 3 * sizeof *rgb * (size_t)nc);
  memcpy(t->opacity_x, ox, sizeof *ox * (size_t)no);
  memcpy(t->opacity_a, a, sizeof *a * (size_t)no);
  t->ncolor = nc;
  t->nopacity = no;
  t->unit = unit;
  t->lut_lo = lo;
  /* A range narrower than floats resolve around its values (a millionth of their magnitude;
   * never an absolute width, which flattened fields of small magnitude) is widened to that; a
   * single value (a constant field) to any width that its rounding does not swallow. */
  const double mag = fmax(fabs(lo), fabs(hi));
  t->lut_hi = hi == lo ? lo + fmax(mag, 1.0) * 1e-6 : fmax(hi, lo + mag * 1e-6);
  if (t->lut_hi - t->lut_lo < MIN_TABLE_WIDTH) {
    sv_transfer_destroy(&t);
    return sv_error(SV_ERR_RANGE,
                    "value range [%g, %g] is narrower than 32-bit rendering resolves (at least %g wide): rescale the "
                    "field (another unit)",
                    lo, hi, MIN_TABLE_WIDTH);
  }
  t->lut_n = LUT_SIZE;
  for (int i = 0; i < LUT_SIZE; ++i) {
    const double v = t->lut_lo + (t->lut_hi - t->lut_lo) * i / (LUT_SIZE - 1);
    double c[3], s;
    sv_transfer_eval(t, v, c, &s);
    for (int k = 0; k < 3; ++k)
      t->lut[4 * i + k] = (float)c[k];
    t->lut[4 * i + 3] = (float)s;
  }
  *out = t;
  return SV_OK;
fail:
  sv_transfer_destroy(&t);
  return st;
}

void sv_transfer_set_color_space(sv_transfer *t, sv_color_space space)
{
  t->space = space;
  for (int i = 0; i < t->lut_n; ++i) {
    double c[3];
    transfer_color_at(t, t->lut_lo + (t->lut_hi - t->lut_lo) * i / (t->lut_n - 1), c);
    for (int k = 0; k < 3; ++k)
      t->lut[4 * i + k] = (float)c[k];
  }
}

void sv_transfer_destroy(sv_transfer **tp)
{
  sv_transfer *t = tp ? *tp : NULL;
  if (!t)
    return;
  free(t->color_x);
  free(t->color_rgb);
  free(t->opacity_x);
  free(t->opacity_a);
  free(t->lut);
  free(t);
  *tp = NULL;
}

/* From the lookup table the ray caster uses, not from the opacity points: a node is transparent
 * exactly when every value in it looks up a zero extinction, so skipping it changes no pixel. */
sv_status sv_transfer_opacity_table(const sv_transfer *t, double vmin, double vmax, sv_opacity_table **out)
{
  double *x, *a;
  SV_CALL(SV_ALLOC(x, (size_t)t->lut_n, "opacity points"));
  sv_status st = SV_ALLOC(a, (size_t)t->lut_n, "opacity points");
  if (st == SV_OK) {
    for (int i = 0; i < t->lut_n; ++i) {
      const double s = t->lut[4 * i + 3];
      x[i] = t->lut_lo + (t->lut_hi - t->lut_lo) * i / (t->lut_n - 1);
      a[i] = s / (1.0 + s); /* zero exactly where the extinction is, and in [0, 1) */
    }
    st = sv_opacity_table_create(x, a, t->lut_n, vmin, vmax, 1024, out);
  }
  free(x);
  free(a);
  return st;
}

/* ---- colormaps: control points of well-known maps (values in [0, 1]) ---- */

typedef struct colormap {
  const char *name;
  int n;
  double x[9];
  float rgb[27];
  sv_color_space space;
} colormap;

static const colormap maps[] = {
  /* matplotlib's viridis and inferno at quarter steps, ParaView's cool-to-warm (Moreland's points,
   * interpolated in his diverging space as ParaView does); the rest in RGB */
  {"viridis", 5, {0, 0.25, 0.5, 0.75, 1},
   {0.267004f, 0.004874f, 0.329415f, 0.229739f, 0.322361f, 0.545706f, 0.127568f, 0.566949f, 0.550556f,
    0.369214f, 0.788888f, 0.382914f, 0.993248f, 0.906157f, 0.143936f}, SV_COLOR_RGB},
  {"inferno", 5, {0, 0.25, 0.5, 0.75, 1},
   {0.001462f, 0.000466f, 0.013866f, 0.341500f, 0.062325f, 0.429425f, 0.735683f, 0.215906f, 0.330245f,
    0.978422f, 0.557937f, 0.034931f, 0.988362f, 0.998364f, 0.644924f}, SV_COLOR_RGB},
  {"cool-to-warm", 3, {0, 0.5, 1},
   {0.23137f, 0.29804f, 0.75294f, 0.86500f, 0.86500f, 0.86500f, 0.70588f, 0.01569f, 0.14902f}, SV_COLOR_DIVERGING},
  {"grayscale", 2, {0, 1}, {0, 0, 0, 1, 1, 1}, SV_COLOR_RGB},
  {"rainbow", 5, {0, 0.25, 0.5, 0.75, 1}, {0, 0, 1, 0, 1, 1, 0, 1, 0, 1, 1, 0, 1, 0, 0}, SV_COLOR_RGB},
  {"blue-to-red", 2, {0, 1}, {0, 0, 1, 1, 0, 0}, SV_COLOR_RGB},
};

sv_status sv_colormap(const char *name, const double **x, const float **rgb, int *n)
{
  for (size_t i = 0; i < sizeof maps / sizeof maps[0]; ++i)
    if (!strcmp(name, maps[i].name)) {
      *x = maps[i].x;
      *rgb = maps[i].rgb;
      *n = maps[i].n;
      return SV_OK;
    }
  return sv_error(SV_ERR_NOT_FOUND,
                  "no colormap '%s' (viridis, inferno, cool-to-warm, grayscale, rainbow, blue-to-red)", name);
}

sv_color_space sv_colormap_space(const char *name)
{
  for (size_t i = 0; name && i < sizeof maps / sizeof maps[0]; ++i)
    if (!strcmp(name, maps[i].name))
      return maps[i].space;
  return SV_COLOR_RGB;
}

const char *sv_colormap_name(int i)
{
  return i >= 0 && (size_t)i < sizeof maps / sizeof maps[0] ? maps[i].name : NULL;
}

/* ---- opacity strings ---- */

sv_status sv_parse_opacity(const char *text, double **x, float **a, int *n)
{
  *x = NULL;
  *a = NULL;
  *n = 0;
  int count = 1;
  for (const char *p = text; *p; ++p)
    count += *p == ',';
  SV_CALL(SV_ALLOC(*x, (size_t)count, "opacity points"));
  sv_status st = SV_ALLOC(*a, (size_t)count, "opacity points");
  const char *p = text;
  for (int i = 0; st == SV_OK && i < count; ++i) {
    char *end;
    const double v = strtod(p, &end);
    if (end == p || *end != ':') {
      st = sv_error(SV_ERR_ARG, "--opacity '%s': point %d is not value:opacity", text, i + 1);
      break;
    }
    p = end + 1;
    const double o = strtod(p, &end);
    if (end == p || (*end && *end != ',')) {
      st = sv_error(SV_ERR_ARG, "--opacity '%s': point %d is not value:opacity", text, i + 1);
      break;
    }
    (*x)[i] = v;
    (*a)[i] = (float)o;
    p = *end ? end + 1 : end;
  }
  if (st != SV_OK) {
    free(*x);
    free(*a);
    *x = NULL;
    *a = NULL;
    return st;
  }
  *n = count;
  return SV_OK;
}

double sv_transfer_unit(const sv_transfer *t) { return t->unit; }
