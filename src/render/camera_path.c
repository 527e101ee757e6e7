/* Camera paths: key frames parsed from text and interpolated (supervox/camera_path.h). */
#include "supervox/camera_path.h"

#include <ctype.h>
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

void sv_camera_path_free(sv_camera_path *p)
{
  free(p->keys);
  p->keys = NULL;
  p->n = 0;
}

/* "x,y,z" (n numbers, finite) at s, up to end; 1 when it is exactly that. */
static int numbers(const char *s, const char *end, double *out, int n)
{
  for (int i = 0; i < n; ++i) {
    char *e;
    out[i] = strtod(s, &e);
    if (e == s || e > end || !isfinite(out[i]))
      return 0;
    s = e;
    if (i + 1 < n) {
      if (s >= end || *s != ',')
        return 0;
      ++s;
    }
  }
  return s == end;
}

/* One item "name=value" of key k (text [s, end)). */
static sv_status parse_item(const char *s, const char *end, int k, sv_camera_key *key)
{
  const char *eq = memchr(s, '=', (size_t)(end - s));
  const int len = (int)(end - s);
  SV_CHECK(eq, SV_ERR_ARG, "camera path key %d: '%.*s' is not name=value", k + 1, len, s);
  const size_t nl = (size_t)(eq - s);
  static const struct {
    const char *name;
    int flag, n;
    size_t offset;
  } items[] = {{"t", SV_KEY_T, 1, offsetof(sv_camera_key, t)},
               {"eye", SV_KEY_EYE, 3, offsetof(sv_camera_key, eye)},
               {"at", SV_KEY_AT, 3, offsetof(sv_camera_key, at)},
               {"up", SV_KEY_UP, 3, offsetof(sv_camera_key, up)},
               {"fov", SV_KEY_FOV, 1, offsetof(sv_camera_key, fov)}};
  for (size_t i = 0; i < sizeof items / sizeof items[0]; ++i)
    if (strlen(items[i].name) == nl && !strncmp(s, items[i].name, nl)) {
      SV_CHECK(!(key->given & items[i].flag), SV_ERR_ARG, "camera path key %d: %s given twice", k + 1, items[i].name);
      double *to = (double *)((char *)key + items[i].offset);
      SV_CHECK(numbers(eq + 1, end, to, items[i].n), SV_ERR_ARG, "camera path key %d: %s must be %s, not '%.*s'",
               k + 1, items[i].name, items[i].n == 3 ? "X,Y,Z" : "a number", (int)(end - eq - 1), eq + 1);
      SV_CHECK(items[i].flag != SV_KEY_FOV || (key->fov >= 0.01 && key->fov <= 179), SV_ERR_ARG,
               "camera path key %d: fov %g is not in [0.01, 179] degrees", k + 1, key->fov);
      key->given |= items[i].flag;
      return SV_OK;
    }
  return sv_error(SV_ERR_ARG, "camera path key %d: unknown item '%.*s' (t, eye, at, up, fov)", k + 1, (int)nl, s);
}

sv_status sv_camera_path_parse(const char *text, sv_camera_path *out)
{
  out->keys = NULL;
  out->n = 0;
  SV_CHECK(text, SV_ERR_ARG, "camera path: no text");
  int cap = 1;
  for (const char *c = text; *c; ++c)
    cap += *c == ';';
  sv_camera_key *keys = calloc((size_t)cap, sizeof *keys);
  SV_CHECK(keys, SV_ERR_NOMEM, "out of memory for %d camera keys", cap);
  int n = 0;
  sv_status st = SV_OK;
  for (const char *s = text; st == SV_OK;) {
    const char *stop = strchr(s, ';');
    const char *end = stop ? stop : s + strlen(s);
    int items = 0;
    for (const char *p = s; st == SV_OK && p < end;) {
      while (p < end && isspace((unsigned char)*p))
        ++p;
      const char *q = p;
      while (q < end && !isspace((unsigned char)*q))
        ++q;
      if (q > p) {
        st = parse_item(p, q, n, &keys[n]);
        ++items;
      }
      p = q;
    }
    if (st == SV_OK && items > 0)
      ++n; /* an empty key (a trailing ';') is no key */
    if (!stop)
      break;
    s = stop + 1;
  }
  if (st == SV_OK && n == 0)
    st = sv_error(SV_ERR_ARG, "camera path '%s': no key frames", text);
  int with_t = 0;
  for (int i = 0; st == SV_OK && i < n; ++i)
    with_t += (keys[i].given & SV_KEY_T) != 0;
  if (st == SV_OK && with_t != 0 && with_t != n)
    st = sv_error(SV_ERR_ARG, "camera path: t on %d of %d keys (on all or none)", with_t, n);
  for (int i = 1; st == SV_OK && with_t && i < n; ++i)
    if (!(keys[i].t > keys[i - 1].t))
      st = sv_error(SV_ERR_ARG, "camera path: t of key %d (%g) is not after key %d's (%g)", i + 1, keys[i].t, i,
                    keys[i - 1].t);
  const double span = with_t && n > 1 ? keys[n - 1].t - keys[0].t : 1;
  if (st == SV_OK && !(isfinite(span) && span > 0))
    st = sv_error(SV_ERR_ARG, "camera path: t from %g to %g is no span", keys[0].t, keys[n - 1].t);
  for (int i = 1; st == SV_OK && with_t && i < n; ++i) /* the spline divides by these */
    if (!(keys[i].t - keys[i - 1].t >= 1e-9 * span))
      st = sv_error(SV_ERR_ARG, "camera path: t of key %d (%g) is too close to key %d's (%g)", i + 1, keys[i].t, i,
                    keys[i - 1].t);
  for (int i = 0; st == SV_OK && !with_t && i < n; ++i)
    keys[i].t = n > 1 ? (double)i / (n - 1) : 0;
  if (st != SV_OK) {
    free(keys);
    return st;
  }
  out->keys = keys;
  out->n = n;
  return SV_OK;
}

/* The spline's value on segment [i, i+1] at u in [0, 1], of the key values v (stride 3, m
 * components), tangents from the neighbours' differences over their t, one-sided at the ends. */
static void hermite(const sv_camera_key *k, const double *v, int n, int i, double u, int m, double *out)
{
  const double h = k[i + 1].t - k[i].t;
  const double u2 = u * u, u3 = u2 * u;
  const double h00 = 2 * u3 - 3 * u2 + 1, h10 = u3 - 2 * u2 + u, h01 = -2 * u3 + 3 * u2, h11 = u3 - u2;
  for (int c = 0; c < m; ++c) {
    double tan[2];
    for (int e = 0; e < 2; ++e) {
      const int j = i + e, lo = j > 0 ? j - 1 : 0, hi = j + 1 < n ? j + 1 : n - 1;
      tan[e] = (v[3 * hi + c] - v[3 * lo + c]) / (k[hi].t - k[lo].t);
    }
    out[c] = h00 * v[3 * i + c] + h10 * h * tan[0] + h01 * v[3 * (i + 1) + c] + h11 * h * tan[1];
  }
}

sv_status sv_camera_path_at(const sv_camera_path *p, const sv_camera *base, double s, sv_camera *out)
{
  SV_CHECK(p && p->n > 0, SV_ERR_ARG, "camera path: no key frames");
  SV_CHECK(isfinite(s), SV_ERR_ARG, "camera path: position %g", s);
  const int n = p->n;
  double *v = malloc(sizeof(double) * 10 * (size_t)n); /* eye, at, up (3 each), fov: resolved */
  SV_CHECK(v, SV_ERR_NOMEM, "out of memory for %d camera keys", n);
  double *eye = v, *at = v + 3 * n, *up = v + 6 * n, *fov = v + 9 * n;
  for (int i = 0; i < n; ++i) {
    const sv_camera_key *k = &p->keys[i];
    for (int c = 0; c < 3; ++c) {
      eye[3 * i + c] = k->given & SV_KEY_EYE ? k->eye[c] : i ? eye[3 * (i - 1) + c] : base->eye[c];
      at[3 * i + c] = k->given & SV_KEY_AT ? k->at[c] : i ? at[3 * (i - 1) + c] : base->at[c];
      up[3 * i + c] = k->given & SV_KEY_UP ? k->up[c] : i ? up[3 * (i - 1) + c] : base->up[c];
    }
    fov[i] = k->given & SV_KEY_FOV ? k->fov : i ? fov[i - 1] : base->fov;
  }
  *out = *base;
  s = s < 0 ? 0 : s > 1 ? 1 : s;
  const double t = p->keys[0].t + s * (p->keys[n - 1].t - p->keys[0].t);
  int i = 0;
  while (i + 2 < n && t > p->keys[i + 1].t)
    ++i;
  if (n == 1) {
    memcpy(out->eye, eye, sizeof out->eye);
    memcpy(out->at, at, sizeof out->at);
    memcpy(out->up, up, sizeof out->up);
    out->fov = fov[0];
  } else {
    const double u = (t - p->keys[i].t) / (p->keys[i + 1].t - p->keys[i].t);
    hermite(p->keys, eye, n, i, u, 3, out->eye);
    hermite(p->keys, at, n, i, u, 3, out->at);
    hermite(p->keys, up, n, i, u, 3, out->up);
    out->fov = fov[i] + u * (fov[i + 1] - fov[i]);
    if (u == 0 || u == 1) { /* exactly at a key: its own values, not the spline's rounding */
      const int j = u == 0 ? i : i + 1;
      memcpy(out->eye, eye + 3 * j, sizeof out->eye);
      memcpy(out->at, at + 3 * j, sizeof out->at);
      memcpy(out->up, up + 3 * j, sizeof out->up);
      out->fov = fov[j];
    }
  }
  free(v);
  return sv_camera_check(out);
}
