/* supervox: surfaces to draw inside a volume rendering — triangles with a colour and an opacity
 * per vertex, and a bounding-volume hierarchy for rays against them (Embree's, the kernels
 * OSPRay uses; docs/surfaces.md says why). The renderer (sv_render_options.scene) stops each
 * ray's volume at its first opaque surface hit and composites the volume in front of it over the
 * shaded surface (Phong with a headlight, both sides lit), translucent surfaces in their place
 * along the ray. A scene is read-only once committed, and safe to trace from many threads. */
#pragma once

#include "supervox/render.h"
#include "supervox/surface.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct sv_scene sv_scene;

/* How a surface is drawn: each vertex coloured by its colour value (s->color, else s->value)
 * through colors' colours (sv_transfer_eval), or rgb when colors is NULL; a vertex whose value
 * is NaN takes nan_rgb when has_nan (a preset's NanColor), else grey; opacity in (0, 1]. */
typedef struct sv_scene_style {
  const sv_transfer *colors;
  float rgb[3];
  float opacity;
  int has_nan;
  float nan_rgb[3];
} sv_scene_style;

SV_API sv_status sv_scene_create(sv_scene **out);
SV_API void sv_scene_destroy(sv_scene **sc);
/* s's triangles (copied) in style; SV_ERR_ARG for non-finite positions, an opacity outside
 * (0, 1] or a vertex index out of range; before sv_scene_commit. */
SV_API sv_status sv_scene_add(sv_scene *sc, const sv_surface *s, const sv_scene_style *style);
/* Builds the hierarchy (robust, watertight traversal). An empty scene commits and hits nothing. */
SV_API sv_status sv_scene_commit(sv_scene *sc);
SV_API int64_t sv_scene_triangles(const sv_scene *sc);
/* 1 when some surface is translucent (opacity below 1): rays go on past hits. */
SV_API int sv_scene_translucent(const sv_scene *sc);

/* A ray's meeting with a surface: where along it, and the shaded colour (premultiplied by its
 * opacity) and opacity there. */
typedef struct sv_scene_hit {
  double t;
  float rgba[4];
} sv_scene_hit;

/* The first hits along o + t d (d unit length) with t in [tmin, tmax], nearest first, up to max
 * and up to the first opaque one (hits within a millionth of the scene's size of the last one
 * count once: a hit on an edge two triangles share, or two surfaces that touch), shaded
 * with ambient, diffuse, specular and shininess as the volume (the light at the eye). Returns
 * how many. */
SV_API int sv_scene_trace(const sv_scene *sc, const double o[3], const double d[3], double tmin, double tmax,
                          const sv_render_options *shading, sv_scene_hit *hits, int max);

#ifdef __cplusplus
}
#endif
