/* PNG through libpng, byte for byte what OpenImageIO 2.4's PNG writer made of the same pixels
 * (its pngoutput.cpp and png_pvt.h: IHDR, an oFFs chunk of 0,0 pixels, IDAT, IEND; no gAMA,
 * sRGB, pHYs or text chunk; compression level 3 and the "sub" filter as supervox asks, default
 * strategy), and read the way its PNG reader read. libpng reports errors by longjmp: every call
 * into it sits under a setjmp here, and its messages become sv_status errors naming the file. */
#include "image/image_impl.h"

#include "supervox/atomic_file.h"
#include "supervox/files.h"

#include <png.h>
#include <zlib.h>

#include <setjmp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* a rendered 512x512 image: 20 % larger than 6, 20 ms faster; each row filtered by its left
 * neighbour ("sub"), zlib finds runs: 2.5 against 6.3 ms unfiltered, the same size (±10 %) */
enum { PNG_COMPRESSION_LEVEL = 3 };

typedef struct png_job {
  const char *path;
  sv_atomic_file *out; /* writing a file, or */
  uint8_t *mem;        /* into memory (out NULL) */
  size_t mem_n, mem_cap;
  int fast;            /* an answer over a network, not a file: zlib level 1, run lengths after a SUB filter */
  char message[256];   /* libpng's last error */
} png_job;

static void on_error(png_structp png, png_const_charp msg)
{
  png_job *job = (png_job *)png_get_error_ptr(png);
  snprintf(job->message, sizeof job->message, "%s", msg ? msg : "failed");
  png_longjmp(png, 1);
}

static void on_warning(png_structp png, png_const_charp msg)
{
  (void)png;
  (void)msg;
}

static void on_write(png_structp png, png_bytep data, size_t n)
{
  png_job *job = (png_job *)png_get_io_ptr(png);
  if (!job->out) {
    if (job->mem_n + n > job->mem_cap) {
      size_t cap = job->mem_cap ? 2 * job->mem_cap : 65536;
      while (cap < job->mem_n + n)
        cap *= 2;
      uint8_t *grown = realloc(job->mem, cap);
      if (!grown)
        png_error(png, "out of memory");
      job->mem = grown;
      job->mem_cap = cap;
    }
    memcpy(job->mem + job->mem_n, data, n);
    job->mem_n += n;
    return;
  }
  if (sv_atomic_write(job->out, data, n) != SV_OK) /* the file keeps the failure: commit reports it */
    png_error(png, "write failed");
}

static void on_flush(png_structp png)
{
  (void)png;
}

static int color_type_of(int channels)
{
  static const int types[] = {PNG_COLOR_TYPE_GRAY, PNG_COLOR_TYPE_GRAY_ALPHA, PNG_COLOR_TYPE_RGB,
                              PNG_COLOR_TYPE_RGB_ALPHA};
  return types[channels - 1];
}

/* The image into job->out through libpng; row is width * channels bytes of scratch. */
static sv_status encode(png_job *job, int width, int height, int channels, const float *pixels, uint8_t *row)
{
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, job, on_error, on_warning);
  png_infop info = png ? png_create_info_struct(png) : NULL;
  if (!info) {
    png_destroy_write_struct(&png, NULL);
    return sv_error(SV_ERR_NOMEM, "%s: out of memory starting libpng", job->path);
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return sv_error(SV_ERR_EXTERNAL, "%s: libpng: %s", job->path, job->message);
  }
  png_set_write_fn(png, job, on_write, on_flush);
  png_set_compression_level(png, job->fast ? 1 : PNG_COMPRESSION_LEVEL);
  png_set_compression_strategy(png, job->fast ? Z_RLE : Z_DEFAULT_STRATEGY);
  png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_SUB);
  png_set_IHDR(png, info, (png_uint_32)width, (png_uint_32)height, 8, color_type_of(channels), PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_oFFs(png, info, 0, 0, PNG_OFFSET_PIXEL);
  png_write_info(png, info);
  const size_t n = (size_t)width * (size_t)channels;
  for (int y = 0; y < height; ++y) {
    const float *src = pixels + (size_t)y * n;
    for (size_t i = 0; i < n; ++i)
      row[i] = sv_image_to_u8(src[i]);
    png_write_row(png, row);
  }
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  return SV_OK;
}

sv_status sv_png_write(const char *path, int width, int height, int channels, const float *pixels)
{
  SV_CHECK(width > 0 && height > 0 && channels >= 1 && channels <= 4, SV_ERR_ARG,
           "%s: bad image shape %dx%d with %d channels", path, width, height, channels);
  uint8_t *row = malloc((size_t)width * (size_t)channels);
  SV_CHECK(row, SV_ERR_NOMEM, "%s: out of memory for a row of %d pixels", path, width);
  png_job job = {.path = path};
  sv_status st = sv_atomic_open(&job.out, path);
  if (st == SV_OK) {
    st = encode(&job, width, height, channels, pixels, row);
    if (st != SV_OK)
      sv_atomic_fail(job.out, st, sv_last_error());
    st = sv_atomic_commit(&job.out); /* the first failure: a write's own ("no space") before libpng's */
  }
  free(row);
  return st;
}

sv_status sv_png_encode(int width, int height, int channels, const float *pixels, void **bytes, size_t *size)
{
  *bytes = NULL;
  *size = 0;
  SV_CHECK(width > 0 && height > 0 && channels >= 1 && channels <= 4, SV_ERR_ARG,
           "PNG in memory: bad image shape %dx%d with %d channels", width, height, channels);
  uint8_t *row = malloc((size_t)width * (size_t)channels);
  SV_CHECK(row, SV_ERR_NOMEM, "PNG in memory: out of memory for a row of %d pixels", width);
  png_job job = {.path = "PNG in memory", .fast = 1};
  const sv_status st = encode(&job, width, height, channels, pixels, row);
  free(row);
  if (st != SV_OK) {
    free(job.mem);
    return st;
  }
  *bytes = job.mem;
  *size = job.mem_n;
  return SV_OK;
}

int sv_png_is_png(const char *path)
{
  FILE *in = fopen(path, "rb");
  if (!in)
    return 0;
  png_byte sig[8];
  const int yes = fread(sig, 1, sizeof sig, in) == sizeof sig && png_sig_cmp(sig, 0, sizeof sig) == 0;
  fclose(in);
  return yes;
}

/* What OpenImageIO's reader did with alpha (png_associateAlpha): colour times alpha, in
 * integers when the file's gamma is 1 (no gAMA chunk, an sRGB chunk, or gAMA 1), else
 * D * (alpha / max)^gamma truncated. */
static void associate(uint8_t *data8, uint16_t *data16, size_t npixels, int channels, float gamma)
{
  const int a = channels - 1;
  const unsigned max = data16 ? 65535u : 255u;
  const float inv_max = (float)(1.0 / max);
  for (size_t p = 0; p < npixels; ++p) {
    const size_t o = p * (size_t)channels;
    const unsigned alpha = data16 ? data16[o + a] : data8[o + a];
    const float k = gamma == 1.0f ? 0.0f : (float)pow((double)((float)alpha * inv_max), (double)gamma);
    for (int c = 0; c < a; ++c) {
      const unsigned d = data16 ? data16[o + c] : data8[o + c];
      const unsigned v = gamma == 1.0f ? d * alpha / max : (unsigned)((float)d * k);
      if (data16)
        data16[o + c] = (uint16_t)v;
      else
        data8[o + c] = (uint8_t)v;
    }
  }
}

/* OpenImageIO's oiio:Gamma of a file: 1 unless a gAMA chunk (and no sRGB chunk) says otherwise,
 * rounded to hundredths as it did. */
static float file_gamma(png_structp png, png_infop info)
{
  int intent;
  double g = 0.0;
  if (png_get_sRGB(png, info, &intent) || !png_get_gAMA(png, info, &g) || !(g > 0.0))
    return 1.0f;
  const float inv = (float)(1.0 / g);
  return roundf((float)(100.0 * inv)) / 100.0f;
}

typedef struct png_read_state {
  uint8_t *bytes;      /* the image as libpng expands it */
  png_bytep *rows;
  float *pixels;
} png_read_state;

static sv_status decode(png_job *job, FILE *in, png_read_state *s, int *width, int *height, int *channels)
{
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, job, on_error, on_warning);
  png_infop info = png ? png_create_info_struct(png) : NULL;
  if (!info) {
    png_destroy_read_struct(&png, NULL, NULL);
    return sv_error(SV_ERR_NOMEM, "%s: out of memory starting libpng", job->path);
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, NULL);
    return sv_error(SV_ERR_FORMAT, "%s: libpng: %s", job->path, job->message);
  }
  png_init_io(png, in);
  png_read_info(png, info);
  png_set_expand(png); /* 1, 2, 4 bits to 8, palette to RGB, tRNS to alpha: as OpenImageIO */
  if (png_get_bit_depth(png, info) == 16)
    png_set_swap(png); /* little-endian samples */
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  const size_t w = png_get_image_width(png, info), h = png_get_image_height(png, info);
  const int nc = png_get_channels(png, info), depth = png_get_bit_depth(png, info);
  const size_t rowbytes = png_get_rowbytes(png, info), n = w * h * (size_t)nc;
  if (nc < 1 || nc > 4 || (depth != 8 && depth != 16) || rowbytes != w * (size_t)nc * (size_t)(depth / 8))
    png_error(png, "unexpected layout after expansion");
  s->bytes = malloc(rowbytes * h);
  s->rows = malloc(h * sizeof *s->rows);
  s->pixels = malloc(n * sizeof *s->pixels);
  if (!s->bytes || !s->rows || !s->pixels)
    png_error(png, "out of memory for the pixels");
  for (size_t y = 0; y < h; ++y)
    s->rows[y] = s->bytes + y * rowbytes;
  png_read_image(png, s->rows);
  png_read_end(png, NULL);
  uint16_t *b16 = depth == 16 ? (uint16_t *)(void *)s->bytes : NULL;
  if (nc == 2 || nc == 4)
    associate(depth == 8 ? s->bytes : NULL, b16, w * h, nc, file_gamma(png, info));
  for (size_t i = 0; i < n; ++i)
    s->pixels[i] = b16 ? (float)b16[i] * (1.0f / 65535.0f) : (float)s->bytes[i] * (1.0f / 255.0f);
  png_destroy_read_struct(&png, &info, NULL);
  *width = (int)w;
  *height = (int)h;
  *channels = nc;
  return SV_OK;
}

sv_status sv_png_read(const char *path, int *width, int *height, int *channels, float **pixels)
{
  *pixels = NULL;
  FILE *in = NULL;
  SV_CALL(sv_fopen_input(path, &in));
  png_job job = {.path = path};
  png_read_state s = {NULL, NULL, NULL};
  const sv_status st = decode(&job, in, &s, width, height, channels);
  fclose(in);
  free(s.bytes);
  free(s.rows);
  if (st != SV_OK)
    free(s.pixels);
  else
    *pixels = s.pixels;
  return st;
}
