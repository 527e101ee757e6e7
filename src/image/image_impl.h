/* What the image module's files share (private). */
#pragma once

#include "supervox/status.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>

/* PNG through libpng: the bytes OpenImageIO 2.4 wrote (chunks IHDR, oFFs 0,0, IDAT, IEND; zlib
 * level 3, default strategy, no filter), straight alpha, written atomically. */
sv_status sv_png_write(const char *path, int width, int height, int channels, const float *pixels);
/* The same bytes into malloc'ed memory (*bytes, free it). */
sv_status sv_png_encode(int width, int height, int channels, const float *pixels, void **bytes, size_t *size);
/* Any PNG (palette, grey, 1 to 16 bits, tRNS, interlaced) as OpenImageIO 2.4 read it: expanded
 * to 8 or 16 bits per channel, v / 255 or v / 65535, alpha associated (premultiplied). */
sv_status sv_png_read(const char *path, int *width, int *height, int *channels, float **pixels);
/* 1 if the file starts with the PNG signature (0 if not, or unreadable). */
int sv_png_is_png(const char *path);

/* The OpenImageIO module, whatever the format (for tests: the PNG bytes it writes are the
 * reference of sv_png_write's). Loads the module on the first call. */
sv_status sv_image_oiio_write(const char *path, int width, int height, int channels, const float *pixels);
sv_status sv_image_oiio_read(const char *path, int *width, int *height, int *channels, float **pixels);

/* An 8-bit channel as OpenImageIO 2.4 converts it: round(255 v) halves away from zero,
 * clamped to [0, 255], NaN 0 (equal to its SIMD conversion for all 2^32 floats). */
static inline uint8_t sv_image_to_u8(float v)
{
  const float s = v * 255.0f;
  if (!(s >= 0.0f))
    return 0;
  if (s >= 255.0f)
    return 255;
  return (uint8_t)roundf(s);
}
