/* The transfer function's inside (render.h keeps it opaque): its points, and the table the ray
 * caster reads. */
#pragma once

#include "supervox/render.h"

struct sv_transfer {
  int ncolor;
  double *color_x;       /* ascending */
  float *color_rgb;      /* 3 per point */
  int nopacity;
  double *opacity_x;     /* ascending */
  float *opacity_a;      /* in [0, 1] */
  double unit;           /* opacity unit distance (world units) */
  sv_color_space space;  /* how colours go between their points */
  /* lookup table over [lut_lo, lut_hi]: r, g, b, sigma per entry, linear in between */
  double lut_lo, lut_hi;
  int lut_n;
  float *lut;
  uint64_t serial; /* unique in the process (core/serial.h): a frame tells transfer functions apart by it */
};

/* The segment [x[i], x[i+1]] holding v, x[0] < v < x[n-1] (transfer.c). */
int transfer_segment(const double *x, int n, double v);
/* The colour at v: between the points as t->space says, clamped outside them (color_space.c). */
void transfer_color_at(const sv_transfer *t, double v, double rgb[3]);
