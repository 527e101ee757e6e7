/* The tables of pre-integrated steps (raycast.c's emit_pre): the integrals of the transfer
 * function over its table, and the opacity and colour weight of a piece by its optical depth. */
#include "render/render_impl.h"

#include "core/alloc.h"

#include <math.h>
#include <stdlib.h>

sv_status pre_lut_of(const sv_transfer *tf, double **pre, float **tau)
{
  *pre = NULL;
  *tau = NULL;
  double *p = NULL;
  float *t = NULL;
  SV_CALL(SV_ALLOC(p, 4 * (size_t)tf->lut_n, "a pre-integration table"));
  sv_status st = SV_ALLOC(t, 2 * (size_t)TAU_N, "an opacity table");
  if (st != SV_OK) {
    free(p);
    return st;
  }
  double acc[4] = {0, 0, 0, 0};
  for (int i = 0; i < tf->lut_n; ++i) {
    if (i > 0) { /* sigma and colour linear over the entry: the integrals of sigma and of c sigma */
      const float *a = tf->lut + 4 * (i - 1), *b = tf->lut + 4 * i;
      const double sa = a[3], ds = (double)b[3] - a[3];
      acc[3] += sa + 0.5 * ds;
      for (int k = 0; k < 3; ++k) {
        const double ca = a[k], dc = (double)b[k] - a[k];
        acc[k] += ca * sa + 0.5 * (ca * ds + sa * dc) + dc * ds / 3;
      }
    }
    for (int k = 0; k < 4; ++k)
      p[4 * i + k] = acc[k];
  }
  for (int i = 0; i < TAU_N; ++i) {
    const double x = (double)i / TAU_STEPS, a = -expm1(-x);
    t[2 * i] = (float)a;
    t[2 * i + 1] = (float)(x < 1e-3 ? 0.5 - x / 12 : ((a / x) - exp(-x)) / a);
  }
  *pre = p;
  *tau = t;
  return SV_OK;
}
