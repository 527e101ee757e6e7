/* supervox: image files (PNG, EXR, TIFF, JPEG, ...), written atomically.
 *
 * Pixels are float, row by row from the top, channels interleaved (1 to 4). 8-bit formats
 * store round(255 * clamp(v, 0, 1)); float formats (EXR, float TIFF) store the floats.
 * RGBA is written as given: premultiplied for EXR, straight alpha for PNG.
 */
#pragma once

#include "supervox/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Writes atomically; the format follows the extension (.png, .exr, .tif, .jpg, ...). */
sv_status sv_image_write(const char *path, int width, int height, int channels, const float *pixels);
/* Reads any format OpenImageIO reads; *pixels is malloc'ed (free it). */
sv_status sv_image_read(const char *path, int *width, int *height, int *channels, float **pixels);

#ifdef __cplusplus
}
#endif
