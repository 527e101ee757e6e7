/* supervox: image files (PNG, EXR, TIFF, JPEG, ...), written atomically.
 *
 * Pixels are float, row by row from the top, channels interleaved (1 to 4). 8-bit formats
 * store round(255 * clamp(v, 0, 1)) (halves away from zero, NaN as 0); float formats (EXR,
 * float TIFF) store the floats. RGBA is written as given: premultiplied for EXR, straight
 * alpha for PNG.
 *
 * PNG is written and read with libpng, in the library; every other format goes through
 * OpenImageIO, in a module loaded on the first such call (a PNG never maps OpenImageIO). A
 * module that cannot be loaded is an SV_ERR_EXTERNAL naming the paths tried.
 */
#pragma once

#include "supervox/status.h"

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* SV_OK when sv_image_write can write path's format (SV_ERR_UNSUPPORTED naming the extension
 * otherwise): for checking an output before the work; a format other than PNG loads the
 * OpenImageIO module. Writes nothing. */
SV_API sv_status sv_image_check_format(const char *path);
/* Writes atomically; the format follows the extension (.png, .exr, .tif, .jpg, ...). */
SV_API sv_status sv_image_write(const char *path, int width, int height, int channels, const float *pixels);
/* The pixels sv_image_write would write for format ("png"), into malloc'ed memory (*bytes; free
 * it): for answering over a network, so compressed for speed (zlib level 1, run lengths after a
 * SUB filter), not the file's bytes. SV_ERR_UNSUPPORTED for another format. */
SV_API sv_status sv_image_encode(const char *format, int width, int height, int channels, const float *pixels,
                                 void **bytes, size_t *size);
/* Reads any format OpenImageIO reads (a PNG known by its signature, whatever its name);
 * *pixels is malloc'ed (free it). Values are v / 255 (v / 65535 for 16 bits); the colour of a
 * PNG with alpha comes premultiplied, as OpenImageIO gave it. */
SV_API sv_status sv_image_read(const char *path, int *width, int *height, int *channels, float **pixels);

#ifdef __cplusplus
}
#endif
