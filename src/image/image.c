/* Image files (supervox/image.h): PNG here, through libpng; every other format through the
 * OpenImageIO module, loaded on first use (vdbwrap/module.h), so that writing or reading a PNG
 * never maps OpenImageIO and the couple of hundred libraries it pulls in. */
#include "image/image_impl.h"
#include "supervox/image.h"

#include "supervox/files.h"
#include "module.h"

#include <string.h>
#include <strings.h>

/* The extension OpenImageIO chose its PNG writer by (any case). */
static int png_name(const char *path)
{
  const char *dot = strrchr(path, '.');
  return dot && !strchr(dot, '/') && strcasecmp(dot, ".png") == 0;
}

static sv_status oiio(const sv_oiio_api **api)
{
  const void *a;
  SV_CALL(sv_module_get(SV_MODULE_OIIO, &a));
  *api = (const sv_oiio_api *)a;
  return SV_OK;
}

sv_status sv_image_oiio_write(const char *path, int width, int height, int channels, const float *pixels)
{
  const sv_oiio_api *api;
  SV_CALL(oiio(&api));
  return api->write(path, width, height, channels, pixels);
}

sv_status sv_image_oiio_read(const char *path, int *width, int *height, int *channels, float **pixels)
{
  const sv_oiio_api *api;
  *pixels = NULL;
  SV_CALL(oiio(&api));
  return api->read(path, width, height, channels, pixels);
}

sv_status sv_image_check_format(const char *path)
{
  if (png_name(path))
    return SV_OK;
  const char *slash = strrchr(path, '/'), *dot = strrchr(slash ? slash + 1 : path, '.');
  SV_CHECK(dot && dot[1], SV_ERR_UNSUPPORTED, "%s: no extension to choose an image format by (.png, .exr, .tif, .jpg)",
           path);
  const sv_oiio_api *api;
  SV_CALL(oiio(&api));
  return api->writes(path);
}

sv_status sv_image_write(const char *path, int width, int height, int channels, const float *pixels)
{
  if (png_name(path))
    return sv_png_write(path, width, height, channels, pixels);
  return sv_image_oiio_write(path, width, height, channels, pixels);
}

sv_status sv_image_read(const char *path, int *width, int *height, int *channels, float **pixels)
{
  *pixels = NULL;
  SV_CALL(sv_check_input(path)); /* a FIFO is refused, not waited on */
  if (sv_png_is_png(path))       /* by its signature, whatever its name */
    return sv_png_read(path, width, height, channels, pixels);
  return sv_image_oiio_read(path, width, height, channels, pixels);
}

sv_status sv_image_encode(const char *format, int width, int height, int channels, const float *pixels, void **bytes,
                          size_t *size)
{
  *bytes = NULL;
  *size = 0;
  SV_CHECK(format && !strcmp(format, "png"), SV_ERR_UNSUPPORTED, "images in memory are PNG only, not '%s'",
           format ? format : "(none)");
  return sv_png_encode(width, height, channels, pixels, bytes, size);
}
