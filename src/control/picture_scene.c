/* The view's surfaces as a scene: extracted over the ranks, coloured, committed. */
#include "supervox/picture.h"

#include "supervox/log.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* The finite range of s's colour values (its colour field, else its values). */
static void colour_range(const sv_surface *s, double out[2])
{
  const double *c = s->color ? s->color : s->value;
  out[0] = INFINITY;
  out[1] = -INFINITY;
  for (int64_t i = 0; c && i < s->nverts; ++i)
    if (isfinite(c[i])) {
      out[0] = fmin(out[0], c[i]);
      out[1] = fmax(out[1], c[i]);
    }
  if (!(out[0] <= out[1])) {
    out[0] = 0;
    out[1] = 1;
  } else if (out[0] == out[1]) { /* one value: the middle of the colours */
    const double w = fmax(fabs(out[0]), 1) / 2;
    out[0] -= w;
    out[1] += w;
  }
}

/* The NaN colour of the view's ParaView preset (a file's, or one built in by name), if it gives one. */
static void nan_color(const sv_picture *v, sv_scene_style *style)
{
  sv_preset p;
  memset(&p, 0, sizeof p);
  const sv_status st = v->preset ? sv_preset_read(v->preset, v->preset_name, &p)
                       : v->colormap ? sv_preset_builtin(v->colormap, &p)
                                     : SV_ERR_NOT_FOUND;
  if (st == SV_OK && p.has_nan) {
    style->has_nan = 1;
    memcpy(style->nan_rgb, p.nan_rgb, sizeof style->nan_rgb);
  }
  sv_preset_free(&p);
}

sv_status sv_picture_scene(const sv_picture *v, sv_source *src, int step, const char *field, int component,
                           const sv_transfer *tf, const double bounds[6], sv_scene **out, int64_t *triangles)
{
  *out = NULL;
  *triangles = 0;
  if (!v->nsurfaces)
    return SV_OK;
  sv_scene_style nan_style = {NULL, {0, 0, 0}, 1, 0, {0, 0, 0}};
  nan_color(v, &nan_style);
  /* every rank takes every surface's collective extraction (a failure of its own, st, only skips
   * its own work), so the ranks' collectives match until the caller agrees on the result */
  sv_scene *sc = NULL;
  sv_status st = sv_scene_create(&sc), agreed = SV_OK;
  for (int i = 0; agreed == SV_OK && i < v->nsurfaces; ++i) {
    sv_surface_spec spec = v->surfaces[i];
    if (spec.kind == SV_SURFACE_ISOSURFACE && !strcmp(spec.field, field))
      spec.component = component; /* the rendered field's component, as its colours are */
    if (v->color_by)
      snprintf(spec.color_by, sizeof spec.color_by, "%s", v->color_by);
    else if (spec.kind == SV_SURFACE_SLICE && !v->has_surface_color)
      snprintf(spec.color_by, sizeof spec.color_by, "%s", field);
    const char *colour_field = spec.color_by[0] ? spec.color_by : spec.field;
    sv_surface s;
    agreed = sv_source_surface(src, step, &spec, -1, &s); /* the same on every rank */
    if (agreed != SV_OK || st != SV_OK) {
      sv_surface_free(&s);
      continue;
    }
    sv_scene_style style = {tf, {0, 0, 0}, v->surface_opacity, nan_style.has_nan,
                            {nan_style.nan_rgb[0], nan_style.nan_rgb[1], nan_style.nan_rgb[2]}};
    sv_transfer *own = NULL;
    if (v->has_surface_color) {
      style.colors = NULL;
      memcpy(style.rgb, v->surface_rgb, sizeof style.rgb);
    } else if (strcmp(colour_field, field)) { /* another field: the colormap over its own values */
      double rg[2];
      colour_range(&s, rg);
      sv_picture plain = *v;
      plain.surface_only = 0;
      st = sv_picture_transfer(&plain, bounds, rg, &own);
      style.colors = own;
    }
    if (st == SV_OK)
      st = sv_scene_add(sc, &s, &style);
    sv_transfer_destroy(&own);
    sv_surface_free(&s);
  }
  if (agreed != SV_OK)
    st = agreed;
  if (st == SV_OK)
    st = sv_scene_commit(sc);
  if (st != SV_OK) {
    sv_scene_destroy(&sc);
    if (strncmp(sv_last_error(), sv_source_name(src), strlen(sv_source_name(src)))) { /* say whose surfaces */
      char said[1024];
      snprintf(said, sizeof said, "%s", sv_last_error());
      return sv_error(st, "%s: surfaces: %s", sv_source_name(src), said);
    }
    return st;
  }
  *triangles = sv_scene_triangles(sc);
  *out = sc;
  return SV_OK;
}
