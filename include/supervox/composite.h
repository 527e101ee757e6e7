/* supervox: front-to-back compositing of sub-images.
 *
 * A sub-image covers a screen rectangle with premultiplied float RGBA and, per pixel, the
 * distance along the ray at which its fragment begins (+inf where the ray met nothing). The
 * supervoxels are disjoint boxes, so the fragments of one ray are disjoint intervals and
 * sorting them by that distance is their exact front-to-back order, for any layout and any
 * camera. This module only composites; the MPI issue adds how sub-images reach the rank that
 * owns their pixels. Not collective.
 */
#pragma once

#include "supervox/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct sv_subimage {
  int x0, y0, w, h;      /* the rectangle, in image pixels */
  float *rgba;           /* w * h * 4, premultiplied */
  float *depth;          /* w * h */
  int order;             /* breaks ties in depth (the supervoxel id): the same order on any rank */
} sv_subimage;

/* out (width x height x 4) = the sub-images composited front to back over transparent black.
 * OpenMP over screen tiles. */
SV_API sv_status sv_composite(const sv_subimage *subs, int n, int width, int height, float *out);

/* Shrinks u, in place, to the smallest rectangle holding its pixels of non-zero alpha (w = h = 0
 * when it has none): what compositing needs of it, so what travels between ranks. */
SV_API void sv_subimage_crop(sv_subimage *u);

#ifdef __cplusplus
}
#endif
