// The OpenImageIO module: image files of every format OpenImageIO has, with the contract of
// supervox/image.h (the library writes and reads PNG itself, src/image/).
#include "module_entry.h"

#include "supervox/atomic_file.h"
#include "supervox/files.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>

#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace {

template <class F> sv_status guarded(const char *what, F &&f)
{
  try {
    return f();
  } catch (const std::bad_alloc &) {
    return sv_error(SV_ERR_NOMEM, "%s: out of memory in OpenImageIO", what);
  } catch (const std::exception &e) {
    return sv_error(SV_ERR_EXTERNAL, "%s: OpenImageIO: %s", what, e.what());
  } catch (...) {
    return sv_error(SV_ERR_EXTERNAL, "%s: OpenImageIO failed", what);
  }
}

std::string extension_of(const std::string &path)
{
  auto dot = path.rfind('.');
  return dot == std::string::npos ? std::string() : path.substr(dot);
}

// OpenImageIO's writers write through this into sv_core's atomic file: every byte checked
// there, so a full disk fails the commit even where a format's writer ignores a short write.
struct atomic_proxy : OIIO::Filesystem::IOProxy {
  atomic_proxy(const char *path, sv_atomic_file *f) : IOProxy(path, Write), f(f) {}
  const char *proxytype() const override { return "supervox-atomic"; }
  size_t write(const void *buf, size_t size) override
  {
    const size_t n = pwrite(buf, size, m_pos);
    m_pos += (int64_t)n;
    return n;
  }
  size_t pwrite(const void *buf, size_t size, int64_t offset) override
  {
    return sv_atomic_pwrite(f, buf, size, offset) == SV_OK ? size : 0;
  }
  size_t size() const override { return (size_t)sv_atomic_size(f); }
  sv_atomic_file *f;
};

// The pixels as the format stores them: its writer, through the proxy when it takes one, else
// into the temporary file by name (then read back whole, since nothing checked its writes).
sv_status write_pixels(const char *path, sv_atomic_file *f, int width, int height, int channels, const float *pixels)
{
  const std::string ext = extension_of(path);
  atomic_proxy proxy(path, f);
  auto out = OIIO::ImageOutput::create(path);
  if (!out)
    return sv_error(SV_ERR_UNSUPPORTED, "%s: no image format for '%s' (%s)", path, ext.c_str(),
                    OIIO::geterror().c_str());
  const bool by_proxy = out->supports("ioproxy");
  const bool is_float = ext == ".exr" || ext == ".EXR" || ext == ".hdr";
  OIIO::ImageSpec spec(width, height, channels, is_float ? OIIO::TypeDesc::FLOAT : OIIO::TypeDesc::UINT8);
  if (channels == 4) {
    spec.alpha_channel = 3;
    if (!is_float)
      spec.attribute("oiio:UnassociatedAlpha", 1); // PNG: straight alpha as given
  }
  // zlib level 3 for PNG: on a rendered 512x512 image 20 % larger than the default 6, 20 ms faster;
  // rows filtered by their left neighbour (libpng's PNG_FILTER_SUB, 0x10): zlib then finds runs
  // and is 1.5-2.5x faster again at -5..+9 % the size of unfiltered rows (src/image/png.c)
  spec.attribute("png:compressionLevel", 3);
  spec.attribute("png:filter", 0x10);
  if (by_proxy && !out->set_ioproxy(&proxy))
    return sv_error(SV_ERR_EXTERNAL, "%s: OpenImageIO refused its output proxy", path);
  const std::string name = by_proxy ? std::string(path) : std::string(sv_atomic_temp_path(f));
  if (!out->open(name, spec))
    return sv_error(SV_ERR_IO, "%s: cannot open for writing: %s", path, out->geterror().c_str());
  const bool wrote = out->write_image(OIIO::TypeDesc::FLOAT, pixels);
  std::string e = out->geterror();
  const bool closed = out->close();
  if (!wrote || !closed)
    return sv_error(SV_ERR_IO, "%s: %s failed: %s", path, wrote ? "close" : "write",
                    (e.empty() ? out->geterror() : e).c_str());
  if (by_proxy)
    return SV_OK;
  auto in = OIIO::ImageInput::open(name);
  std::vector<float> back((size_t)width * height * channels);
  const bool ok = in && in->spec().width == width && in->spec().height == height &&
                  in->read_image(0, 0, 0, channels, OIIO::TypeDesc::FLOAT, back.data());
  if (in)
    in->close();
  return ok ? SV_OK : sv_error(SV_ERR_IO, "%s: the file written does not read back (disk full?)", path);
}

sv_status image_write(const char *path, int width, int height, int channels, const float *pixels)
{
  if (width <= 0 || height <= 0 || channels < 1 || channels > 4)
    return sv_error(SV_ERR_ARG, "%s: bad image shape %dx%d with %d channels", path, width, height, channels);
  sv_atomic_file *f = nullptr;
  SV_CALL(sv_atomic_open(&f, path));
  const sv_status st = guarded(path, [&] { return write_pixels(path, f, width, height, channels, pixels); });
  if (st != SV_OK)
    sv_atomic_fail(f, st, sv_last_error());
  return sv_atomic_commit(&f); // fails with the first failure: a write's own ("no space") before the format's
}

sv_status image_read(const char *path, int *width, int *height, int *channels, float **pixels)
{
  *pixels = nullptr;
  SV_CALL(sv_check_input(path)); // OpenImageIO would block on a FIFO
  return guarded(path, [&] {
    auto in = OIIO::ImageInput::open(path);
    if (!in)
      return sv_error(SV_ERR_IO, "%s: cannot read image: %s", path, OIIO::geterror().c_str());
    const OIIO::ImageSpec &spec = in->spec();
    if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0 || spec.nchannels > 64)
      return sv_error(SV_ERR_FORMAT, "%s: bad image shape", path);
    size_t n = (size_t)spec.width * (size_t)spec.height * (size_t)spec.nchannels;
    float *buf = static_cast<float *>(std::malloc(n * sizeof(float)));
    if (!buf)
      return sv_error(SV_ERR_NOMEM, "%s: out of memory for %zu pixels", path, n);
    if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, buf)) {
      std::free(buf);
      return sv_error(SV_ERR_FORMAT, "%s: %s", path, in->geterror().c_str());
    }
    in->close();
    *width = spec.width;
    *height = spec.height;
    *channels = spec.nchannels;
    *pixels = buf;
    return SV_OK;
  });
}

sv_status image_writes(const char *path)
{
  return guarded(path, [&] {
    auto out = OIIO::ImageOutput::create(path);
    if (!out)
      return sv_error(SV_ERR_UNSUPPORTED, "%s: no image format for '%s' (%s)", path, extension_of(path).c_str(),
                      OIIO::geterror().c_str());
    return SV_OK;
  });
}

} // namespace

// The module's entry point: its table (sv_module_abi.h).
SV_MODULE_EXPORT int sv_module_entry(int host_abi, const sv_module_host *library, const void **api) noexcept
{
  static const sv_oiio_api table = {image_write, image_read, image_writes};
  return sv_module_accept(host_abi, library, &table, api);
}
