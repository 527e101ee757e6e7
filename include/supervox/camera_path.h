/* supervox: camera paths — key frames of eye, look-at point, up and field of view, interpolated
 * between them as ParaView's camera animation does with its spline: eye and look-at point on a
 * cubic Hermite (Catmull-Rom) spline through the keys with tangents from their neighbours
 * (one-sided at the ends, so two keys give a straight line at constant speed), up the same way
 * (the camera squares it to the view), the field of view linearly. Not collective. */
#pragma once

#include "supervox/render.h"

#ifdef __cplusplus
extern "C" {
#endif

enum {
  SV_KEY_EYE = 1, /* which parts a key gives; the others are the previous key's (the first's: the base camera's) */
  SV_KEY_AT = 2,
  SV_KEY_UP = 4,
  SV_KEY_FOV = 8,
  SV_KEY_T = 16
};

typedef struct sv_camera_key {
  double t; /* the key's place on the path, increasing; without SV_KEY_T on any key: evenly spaced in [0, 1] */
  double eye[3], at[3], up[3], fov;
  int given; /* SV_KEY_* */
} sv_camera_key;

typedef struct sv_camera_path {
  sv_camera_key *keys;
  int n;
} sv_camera_path;

/* Key frames from text: keys separated by ';', each of "name=value" items separated by spaces,
 * names t, eye, at, up (X,Y,Z) and fov (degrees, 0.01 to 179), e.g. "eye=3,0,1 at=0,0,0;
 * eye=0,3,1 fov=40". At least one key; t on every key or none, increasing (each step at least a
 * billionth of the span). SV_ERR_ARG naming the key and the item otherwise. */
SV_API sv_status sv_camera_path_parse(const char *text, sv_camera_path *out);
SV_API void sv_camera_path_free(sv_camera_path *p);
/* The camera at s in [0, 1] along the path (0: the first key, 1: the last), the parts no key
 * gives and the size and projection those of base; checked (sv_camera_check). */
SV_API sv_status sv_camera_path_at(const sv_camera_path *p, const sv_camera *base, double s, sv_camera *out);

#ifdef __cplusplus
}
#endif
