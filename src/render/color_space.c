/* Colours between a transfer function's points as VTK's vtkColorTransferFunction interpolates
 * them (what ParaView draws): linearly in RGB, HSV (hue the short way round), CIE L*a*b*
 * (sRGB, D65), Moreland's diverging Msh space (white inserted between distinct saturated ends),
 * or stepwise (a value takes the colour of the first point at or above it). The conversions are the standard ones (sRGB IEC 61966-2-1, CIE 1976 L*a*b*,
 * Moreland 2009, "Diverging color maps for scientific visualization"). */
#include "render/transfer_impl.h"

#include <math.h>
#include <string.h>
#include <strings.h>

static const double PI = 3.14159265358979323846;
static const double WHITE[3] = {0.9505, 1.000, 1.089}; /* D65, 2 degree observer */

static double to_linear(double c) { return c > 0.04045 ? pow((c + 0.055) / 1.055, 2.4) : c / 12.92; }
static double to_srgb(double c) { return c > 0.0031308 ? 1.055 * pow(c, 1 / 2.4) - 0.055 : 12.92 * c; }
static double lab_f(double t) { return t > 0.008856 ? cbrt(t) : 7.787 * t + 16.0 / 116.0; }
static double lab_finv(double t) { return t * t * t > 0.008856 ? t * t * t : (t - 16.0 / 116.0) / 7.787; }

static void rgb_to_lab(const double rgb[3], double lab[3])
{
  const double r = to_linear(rgb[0]), g = to_linear(rgb[1]), b = to_linear(rgb[2]);
  const double xyz[3] = {r * 0.4124 + g * 0.3576 + b * 0.1805, r * 0.2126 + g * 0.7152 + b * 0.0722,
                         r * 0.0193 + g * 0.1192 + b * 0.9505};
  const double fx = lab_f(xyz[0] / WHITE[0]), fy = lab_f(xyz[1] / WHITE[1]), fz = lab_f(xyz[2] / WHITE[2]);
  lab[0] = 116 * fy - 16;
  lab[1] = 500 * (fx - fy);
  lab[2] = 200 * (fy - fz);
}

/* Back to sRGB; out of gamut scaled down by the largest channel, then negatives to 0. */
static void lab_to_rgb(const double lab[3], double rgb[3])
{
  const double fy = (lab[0] + 16) / 116, fx = lab[1] / 500 + fy, fz = fy - lab[2] / 200;
  const double x = WHITE[0] * lab_finv(fx), y = WHITE[1] * lab_finv(fy), z = WHITE[2] * lab_finv(fz);
  rgb[0] = to_srgb(x * 3.2406 + y * -1.5372 + z * -0.4986);
  rgb[1] = to_srgb(x * -0.9689 + y * 1.8758 + z * 0.0415);
  rgb[2] = to_srgb(x * 0.0557 + y * -0.2040 + z * 1.0570);
  const double top = fmax(rgb[0], fmax(rgb[1], rgb[2]));
  for (int k = 0; k < 3; ++k)
    rgb[k] = fmax(top > 1 ? rgb[k] / top : rgb[k], 0);
}

static void rgb_to_hsv(const double c[3], double hsv[3])
{
  const double hi = fmax(c[0], fmax(c[1], c[2])), lo = fmin(c[0], fmin(c[1], c[2])), d = hi - lo;
  hsv[2] = hi;
  hsv[1] = hi > 0 ? d / hi : 0;
  double h = 0;
  if (d > 0) {
    if (c[0] == hi)
      h = (c[1] - c[2]) / d / 6;
    else if (c[1] == hi)
      h = 1.0 / 3 + (c[2] - c[0]) / d / 6;
    else
      h = 2.0 / 3 + (c[0] - c[1]) / d / 6;
    if (h < 0)
      h += 1;
  }
  hsv[0] = h;
}

static void hsv_to_rgb(const double hsv[3], double c[3])
{
  const double h = hsv[0] - floor(hsv[0]), s = hsv[1], v = hsv[2], x = 6 * h;
  const int i = (int)x % 6;
  const double f = x - floor(x), p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  const double r[6] = {v, q, p, p, t, v}, g[6] = {t, v, v, q, p, p}, b[6] = {p, p, t, v, v, q};
  c[0] = r[i], c[1] = g[i], c[2] = b[i];
}

static void lab_to_msh(const double lab[3], double msh[3])
{
  msh[0] = sqrt(lab[0] * lab[0] + lab[1] * lab[1] + lab[2] * lab[2]);
  msh[1] = msh[0] > 0.001 ? acos(lab[0] / msh[0]) : 0;
  msh[2] = msh[1] > 0.001 ? atan2(lab[2], lab[1]) : 0;
}

static double angle_between(double a, double b)
{
  double d = fabs(a - b);
  while (d >= 2 * PI)
    d -= 2 * PI;
  return d > PI ? 2 * PI - d : d;
}

/* The hue an unsaturated end takes towards a saturated one (Moreland): spun away from it so
 * the perceived change stays even, except in purple hues. */
static double adjust_hue(const double msh[3], double unsat_m)
{
  if (msh[0] >= unsat_m - 0.1)
    return msh[2];
  const double spin = msh[1] * sqrt(unsat_m * unsat_m - msh[0] * msh[0]) / (msh[0] * sin(msh[1]));
  return msh[2] > -0.3 * PI ? msh[2] + spin : msh[2] - spin;
}

static void diverging(double s, const double c1[3], const double c2[3], double out[3])
{
  double lab1[3], lab2[3], m1[3], m2[3];
  rgb_to_lab(c1, lab1);
  rgb_to_lab(c2, lab2);
  lab_to_msh(lab1, m1);
  lab_to_msh(lab2, m2);
  if (m1[1] > 0.05 && m2[1] > 0.05 && angle_between(m1[2], m2[2]) > 0.33 * PI) { /* white in between */
    const double mid = fmax(88.0, fmax(m1[0], m2[0]));
    if (s < 0.5) {
      m2[0] = mid, m2[1] = 0, m2[2] = 0;
      s = 2 * s;
    } else {
      m1[0] = mid, m1[1] = 0, m1[2] = 0;
      s = 2 * s - 1;
    }
  }
  if (m1[1] < 0.05 && m2[1] > 0.05)
    m1[2] = adjust_hue(m2, m1[0]);
  else if (m2[1] < 0.05 && m1[1] > 0.05)
    m2[2] = adjust_hue(m1, m2[0]);
  const double m[3] = {(1 - s) * m1[0] + s * m2[0], (1 - s) * m1[1] + s * m2[1], (1 - s) * m1[2] + s * m2[2]};
  const double lab[3] = {m[0] * cos(m[1]), m[0] * sin(m[1]) * cos(m[2]), m[0] * sin(m[1]) * sin(m[2])};
  lab_to_rgb(lab, out);
}

void transfer_color_at(const sv_transfer *t, double v, double rgb[3])
{
  const int n = t->ncolor;
  const double *x = t->color_x;
  const float *y = t->color_rgb;
  if (n == 0) {
    rgb[0] = rgb[1] = rgb[2] = 1;
    return;
  }
  const int end = v <= x[0] ? 0 : v >= x[n - 1] ? n - 1 : -1; /* clamped outside the points */
  if (end >= 0) {
    for (int k = 0; k < 3; ++k)
      rgb[k] = y[3 * end + k];
    return;
  }
  const int lo = transfer_segment(x, n, v), hi = lo + 1;
  const double s = x[hi] > x[lo] ? (v - x[lo]) / (x[hi] - x[lo]) : 1.0;
  const double c1[3] = {y[3 * lo], y[3 * lo + 1], y[3 * lo + 2]}, c2[3] = {y[3 * hi], y[3 * hi + 1], y[3 * hi + 2]};
  switch (t->space) {
  case SV_COLOR_STEP: /* piecewise constant: a value up to a point takes that point's colour */
    memcpy(rgb, s > 0 ? c2 : c1, sizeof c1);
    return;
  case SV_COLOR_HSV: {
    double h1[3], h2[3], h[3];
    rgb_to_hsv(c1, h1);
    rgb_to_hsv(c2, h2);
    if (h1[0] - h2[0] > 0.5 || h2[0] - h1[0] > 0.5) /* the short way round */
      (h1[0] > h2[0] ? h1 : h2)[0] -= 1;
    for (int k = 0; k < 3; ++k)
      h[k] = (1 - s) * h1[k] + s * h2[k];
    if (h[0] < 0)
      h[0] += 1;
    hsv_to_rgb(h, rgb);
    return;
  }
  case SV_COLOR_LAB: {
    double l1[3], l2[3], l[3];
    rgb_to_lab(c1, l1);
    rgb_to_lab(c2, l2);
    for (int k = 0; k < 3; ++k)
      l[k] = (1 - s) * l1[k] + s * l2[k];
    lab_to_rgb(l, rgb);
    return;
  }
  case SV_COLOR_DIVERGING:
    diverging(s, c1, c2, rgb);
    return;
  default:
    for (int k = 0; k < 3; ++k)
      rgb[k] = (1 - s) * c1[k] + s * c2[k];
  }
}

sv_status sv_color_space_parse(const char *text, sv_color_space *out)
{
  static const struct {
    const char *name;
    sv_color_space space;
  } names[] = {{"RGB", SV_COLOR_RGB},   {"HSV", SV_COLOR_HSV}, {"Lab", SV_COLOR_LAB}, {"CIELAB", SV_COLOR_LAB},
               {"Diverging", SV_COLOR_DIVERGING}, {"Step", SV_COLOR_STEP}};
  for (size_t i = 0; text && i < sizeof names / sizeof names[0]; ++i)
    if (!strcasecmp(text, names[i].name)) {
      *out = names[i].space;
      return SV_OK;
    }
  return sv_error(SV_ERR_ARG, "colour space '%s' is none of RGB, HSV, Lab, Diverging, Step", text ? text : "(none)");
}
