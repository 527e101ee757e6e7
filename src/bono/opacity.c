/* Max and min opacity over value intervals in constant time: a piecewise-linear function
 * binned exactly, then sparse tables of range maxima and minima. */
#include "supervox/bono.h"

#include "core/alloc.h"

#include <math.h>
#include <string.h>

void sv_opacity_table_destroy(sv_opacity_table **tp)
{
  if (!tp || !*tp)
    return;
  free((*tp)->max);
  free((*tp)->min);
  free(*tp);
  *tp = NULL;
}

/* The function at x (constant beyond its ends). */
static double eval(const double *v, const double *a, int n, double x)
{
  if (x <= v[0])
    return a[0];
  if (x >= v[n - 1])
    return a[n - 1];
  int lo = 0, hi = n - 1;
  while (hi - lo > 1) {
    int mid = (lo + hi) / 2;
    if (v[mid] <= x)
      lo = mid;
    else
      hi = mid;
  }
  const double t = v[hi] > v[lo] ? (x - v[lo]) / (v[hi] - v[lo]) : 1.0;
  return a[lo] + t * (a[hi] - a[lo]);
}

sv_status sv_opacity_table_create(const double *v, const double *a, int n, double vmin, double vmax, int nbins,
                                  sv_opacity_table **out)
{
  *out = NULL;
  SV_CHECK(n >= 1, SV_ERR_ARG, "an opacity function needs at least one point");
  SV_CHECK(nbins >= 1 && nbins <= 1 << 20, SV_ERR_ARG, "%d opacity bins", nbins);
  SV_CHECK(isfinite(vmin) && isfinite(vmax) && vmin <= vmax, SV_ERR_ARG, "value range [%g, %g]", vmin, vmax);
  for (int i = 0; i < n; ++i) {
    SV_CHECK(isfinite(v[i]) && isfinite(a[i]), SV_ERR_ARG, "opacity point %d is not finite", i);
    SV_CHECK(a[i] >= 0 && a[i] <= 1, SV_ERR_ARG, "opacity %g at point %d is outside [0, 1]", a[i], i);
    SV_CHECK(i == 0 || v[i] >= v[i - 1], SV_ERR_ARG, "opacity points are not sorted by value at point %d", i);
  }
  SV_CHECK(isfinite(vmax - vmin), SV_ERR_ARG, "value range [%g, %g] is too wide", vmin, vmax);
  if (vmax == vmin) /* one value: any bin width will do, if it is not lost in vmin's rounding */
    vmax = vmin + fmax(1.0, fabs(vmin)) * 1e-6;
  sv_opacity_table *t;
  SV_CALL(SV_CALLOC(t, 1, "an opacity table"));
  t->vmin = vmin;
  t->vmax = vmax;
  t->nbins = nbins;
  t->levels = 1;
  while ((1 << t->levels) <= nbins)
    t->levels++;
  sv_status st = SV_ALLOC(t->max, (size_t)t->levels * (size_t)nbins, "an opacity table");
  if (st == SV_OK)
    st = SV_ALLOC(t->min, (size_t)t->levels * (size_t)nbins, "an opacity table");
  if (st != SV_OK) {
    sv_opacity_table_destroy(&t);
    return st;
  }
  const double w = (vmax - vmin) / nbins;
  int first = 0, end = 0; /* the points inside bin b: [first, end), both moving up with b */
  for (int b = 0; b < nbins; ++b) {
    const double lo = vmin + b * w, hi = b == nbins - 1 ? vmax : vmin + (b + 1) * w;
    double mx = fmax(eval(v, a, n, lo), eval(v, a, n, hi)), mn = fmin(eval(v, a, n, lo), eval(v, a, n, hi));
    /* the first bin also takes everything below, the last everything above */
    while (b > 0 && first < n && !(v[first] > lo))
      ++first;
    if (end < first)
      end = first;
    while (end < n && (v[end] < hi || b == nbins - 1))
      ++end;
    for (int i = first; i < end; ++i) {
      mx = fmax(mx, a[i]);
      mn = fmin(mn, a[i]);
    }
    t->max[b] = (float)mx;
    t->min[b] = (float)mn;
  }
  for (int l = 1; l < t->levels; ++l) {
    const int half = 1 << (l - 1);
    float *M = &t->max[(size_t)l * nbins], *P = &t->max[(size_t)(l - 1) * nbins];
    float *N = &t->min[(size_t)l * nbins], *Q = &t->min[(size_t)(l - 1) * nbins];
    for (int b = 0; b + (1 << l) <= nbins; ++b) {
      M[b] = P[b] > P[b + half] ? P[b] : P[b + half];
      N[b] = Q[b] < Q[b + half] ? Q[b] : Q[b + half];
    }
  }
  *out = t;
  return SV_OK;
}

static void bins(const sv_opacity_table *t, double lo, double hi, int *i0, int *i1)
{
  if (isnan(lo) || isnan(hi)) {
    *i0 = 0;
    *i1 = t->nbins - 1;
    return;
  }
  const double s = t->nbins / (t->vmax - t->vmin);
  double a = floor((lo - t->vmin) * s), b = floor((hi - t->vmin) * s);
  /* NaN (an infinite lo or hi) widens to the whole table: conservative */
  *i0 = !(a >= 0) ? 0 : a >= t->nbins ? t->nbins - 1 : (int)a;
  *i1 = !(b < t->nbins) ? t->nbins - 1 : b < 0 ? 0 : (int)b;
  if (*i1 < *i0) {
    int x = *i0;
    *i0 = *i1;
    *i1 = x;
  }
}

static int level_of(int len)
{
  int k = 0;
  while ((2 << k) <= len)
    ++k;
  return k;
}

float sv_opacity_max(const sv_opacity_table *t, double lo, double hi)
{
  int i0, i1;
  bins(t, lo, hi, &i0, &i1);
  const int k = level_of(i1 - i0 + 1);
  const float *M = &t->max[(size_t)k * t->nbins];
  const float x = M[i0], y = M[i1 - (1 << k) + 1];
  return x > y ? x : y;
}

float sv_opacity_min(const sv_opacity_table *t, double lo, double hi)
{
  int i0, i1;
  bins(t, lo, hi, &i0, &i1);
  const int k = level_of(i1 - i0 + 1);
  const float *N = &t->min[(size_t)k * t->nbins];
  const float x = N[i0], y = N[i1 - (1 << k) + 1];
  return x < y ? x : y;
}
