/* Cameras: the frame, rays through pixel centres, fitting a view to data bounds. */
#include "supervox/render.h"

#include <float.h>
#include <math.h>

static double dot(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static void cross(const double a[3], const double b[3], double c[3])
{
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

/* Scaled by the largest component first, so that neither 1e200 nor 1e-200 squared leaves
 * double range. Returns the length. */
static double normalize(double a[3])
{
  const double m = fmax(fmax(fabs(a[0]), fabs(a[1])), fabs(a[2]));
  if (!(m > 0) || !isfinite(m))
    return m > 0 ? INFINITY : 0;
  for (int d = 0; d < 3; ++d)
    a[d] /= m;
  const double n = sqrt(dot(a, a));
  for (int d = 0; d < 3; ++d)
    a[d] /= n;
  return n * m;
}

sv_status sv_camera_check(const sv_camera *c)
{
  SV_CHECK(c->width >= 1 && c->height >= 1 && c->width <= 32768 && c->height <= 32768, SV_ERR_ARG,
           "image size %d x %d is outside 1..32768", c->width, c->height);
  for (int d = 0; d < 3; ++d)
    SV_CHECK(isfinite(c->eye[d]) && isfinite(c->at[d]) && isfinite(c->up[d]), SV_ERR_ARG, "camera has a non-finite coordinate");
  double f[3] = {c->at[0] - c->eye[0], c->at[1] - c->eye[1], c->at[2] - c->eye[2]}, u[3] = {c->up[0], c->up[1], c->up[2]};
  SV_CHECK(isfinite(f[0]) && isfinite(f[1]) && isfinite(f[2]), SV_ERR_ARG,
           "the eye is too far from the look-at point: their distance overflows double precision");
  /* apart by more than their coordinates' rounding, or the direction is noise */
  double scale = 0;
  for (int d = 0; d < 3; ++d)
    scale = fmax(scale, fmax(fabs(c->eye[d]), fabs(c->at[d])));
  SV_CHECK(normalize(f) > 4 * DBL_EPSILON * scale, SV_ERR_ARG,
           "the eye is at the look-at point (closer than their coordinates resolve)");
  SV_CHECK(normalize(u) > 0, SV_ERR_ARG, "the up vector is zero");
  double r[3];
  cross(f, u, r);
  SV_CHECK(sqrt(dot(r, r)) > 1e-6, SV_ERR_ARG, "the up vector is parallel to the view direction");
  if (c->ortho_height > 0)
    SV_CHECK(isfinite(c->ortho_height), SV_ERR_ARG, "orthographic height %g is not finite", c->ortho_height);
  else
    SV_CHECK(c->fov > 0 && c->fov < 180, SV_ERR_ARG, "field of view %g degrees is outside (0, 180)", c->fov);
  return SV_OK;
}

void sv_view_init(const sv_camera *c, sv_view *v)
{
  for (int d = 0; d < 3; ++d) {
    v->eye[d] = c->eye[d];
    v->fwd[d] = c->at[d] - c->eye[d];
    v->up[d] = c->up[d];
  }
  normalize(v->fwd);
  cross(v->fwd, v->up, v->right);
  normalize(v->right);
  cross(v->right, v->fwd, v->up); /* the true up, orthogonal to the view */
  v->ortho = c->ortho_height > 0;
  v->half_h = v->ortho ? 0.5 * c->ortho_height : tan(0.5 * c->fov * M_PI / 180.0);
  v->half_w = v->half_h * (double)c->width / (double)c->height;
  v->width = c->width;
  v->height = c->height;
  v->dx = 2.0 * v->half_w / c->width;
  v->dy = 2.0 * v->half_h / c->height;
}

void sv_view_ray(const sv_view *v, double x, double y, double o[3], double d[3])
{
  const double sx = x * v->dx - v->half_w, sy = v->half_h - y * v->dy;
  if (v->ortho) {
    for (int k = 0; k < 3; ++k) {
      o[k] = v->eye[k] + sx * v->right[k] + sy * v->up[k];
      d[k] = v->fwd[k];
    }
    return;
  }
  for (int k = 0; k < 3; ++k) {
    o[k] = v->eye[k];
    d[k] = v->fwd[k] + sx * v->right[k] + sy * v->up[k];
  }
  const double s = 1.0 / sqrt(dot(d, d)); /* one division, not three: this is per pixel */
  for (int k = 0; k < 3; ++k)
    d[k] *= s;
}

void sv_camera_fit(const double b[6], double azimuth, double elevation, double fov, int width, int height,
                   sv_camera *c)
{
  const double centre[3] = {0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3]), 0.5 * (b[4] + b[5])};
  const double radius = 0.5 * sqrt((b[1] - b[0]) * (b[1] - b[0]) + (b[3] - b[2]) * (b[3] - b[2]) +
                                   (b[5] - b[4]) * (b[5] - b[4]));
  const double az = azimuth * M_PI / 180.0, el = elevation * M_PI / 180.0;
  /* from the -y side at azimuth 0, turning counter-clockwise about +z */
  const double dir[3] = {sin(az) * cos(el), -cos(az) * cos(el), sin(el)};
  double half = 0.5 * fov * M_PI / 180.0;
  if (width < height)
    half = atan(tan(half) * (double)width / (double)height);
  const double dist = (radius > 0 ? radius : 1.0) / sin(half);
  for (int d = 0; d < 3; ++d) {
    c->eye[d] = centre[d] + dist * dir[d];
    c->at[d] = centre[d];
  }
  /* z up, unless looking straight down or up */
  c->up[0] = 0;
  c->up[1] = fabs(sin(el)) > 0.999 ? 1 : 0;
  c->up[2] = fabs(sin(el)) > 0.999 ? 0 : 1;
  c->fov = fov;
  c->ortho_height = 0;
  c->width = width;
  c->height = height;
}
