/* Image files: PNG through libpng byte for byte what OpenImageIO wrote, read as it read; a
 * PNG maps neither OpenImageIO nor OpenVDB, an EXR maps OpenImageIO; module lookup failures. */
#include "image/image_impl.h"
#include "module.h"
#include "supervox/image.h"

#include "test_util.h"

#include <png.h>

#include <stdint.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static char dir[256];

static const char *in_dir(const char *name)
{
  static char buf[4][512];
  static int k;
  char *p = buf[k++ % 4];
  snprintf(p, sizeof buf[0], "%s/%s", dir, name);
  return p;
}

/* Whether a library whose file name contains `name` is mapped in this process. */
static int mapped(const char *name)
{
  FILE *f = fopen("/proc/self/maps", "r");
  if (!f)
    return -1;
  char line[4096];
  int found = 0;
  while (!found && fgets(line, sizeof line, f))
    found = strstr(line, name) != NULL;
  fclose(f);
  return found;
}

static unsigned char *slurp(const char *path, size_t *n)
{
  FILE *f = fopen(path, "rb");
  if (!f)
    return NULL;
  fseek(f, 0, SEEK_END);
  *n = (size_t)ftell(f);
  fseek(f, 0, SEEK_SET);
  unsigned char *b = malloc(*n ? *n : 1);
  if (b && fread(b, 1, *n, f) != *n) {
    free(b);
    b = NULL;
  }
  fclose(f);
  return b;
}

/* Values that exercise the conversion: 0, 1, out of range, NaN, infinities, steps of 1/255 and
 * the halfway points between them, and a smooth ramp. (Not 0.0019607842f: the one float that
 * OpenImageIO itself converted to 0 or 1 by its position in a row and the number of cores.) */
static float *pattern(int w, int h, int c, unsigned seed)
{
  static const float special[] = {0.0f, 1.0f, -0.0f, -0.25f, 1.5f, 255.0f, -1e30f, 1e30f, NAN, INFINITY, -INFINITY,
                                  0.5f / 255.0f, 1.5f / 255.0f, 254.5f / 255.0f, 127.5f / 255.0f, 0.999f, 1e-7f};
  const size_t n = (size_t)w * h * c;
  float *p = malloc(n * sizeof *p);
  unsigned r = seed * 2654435761u + 1u;
  for (size_t i = 0; i < n; ++i) {
    r = r * 1103515245u + 12345u;
    const unsigned k = (r >> 8) % 6;
    if (k == 0)
      p[i] = special[(r >> 16) % (sizeof special / sizeof special[0])];
    else if (k == 1)
      p[i] = (float)((r >> 12) % 256) / 255.0f;
    else if (k == 2)
      p[i] = ((float)((r >> 12) % 256) + 0.5f) / 255.0f;
    else
      p[i] = (float)(i % 1000) / 999.0f;
  }
  return p;
}

/* libpng and the OpenImageIO module write the same bytes. */
static void same_bytes_as_oiio(int w, int h, int c, unsigned seed)
{
  float *px = pattern(w, h, c, seed);
  char a[64], b[64];
  snprintf(a, sizeof a, "libpng_%dx%dx%d.png", w, h, c);
  snprintf(b, sizeof b, "oiio_%dx%dx%d.png", w, h, c);
  REQUIRE_OK(sv_image_write(in_dir(a), w, h, c, px));
  REQUIRE_OK(sv_image_oiio_write(in_dir(b), w, h, c, px));
  size_t na = 0, nb = 0, nm = 0;
  unsigned char *ba = slurp(in_dir(a), &na), *bb = slurp(in_dir(b), &nb);
  CHECK(ba && bb && na == nb && memcmp(ba, bb, na) == 0, "%dx%d, %d channels: %zu bytes by libpng, %zu by OpenImageIO", w,
        h, c, na, nb);
  void *bm = NULL; /* in memory, for the server: the file's pixels, compressed for speed */
  REQUIRE_OK(sv_image_encode("png", w, h, c, px, &bm, &nm));
  char m[64];
  snprintf(m, sizeof m, "memory_%dx%dx%d.png", w, h, c);
  FILE *f = fopen(in_dir(m), "wb");
  REQUIRE_OK(f && fwrite(bm, 1, nm, f) == nm && fclose(f) == 0 ? SV_OK : SV_ERR_IO);
  float *pa = NULL, *pm = NULL;
  int wa, ha, ca, wm, hm, cm;
  REQUIRE_OK(sv_image_read(in_dir(a), &wa, &ha, &ca, &pa));
  REQUIRE_OK(sv_image_read(in_dir(m), &wm, &hm, &cm, &pm));
  CHECK(wa == wm && ha == hm && ca == cm && !memcmp(pa, pm, sizeof(float) * (size_t)wa * ha * ca),
        "%dx%d, %d channels: the PNG in memory is not the file's pixels", w, h, c);
  free(pa);
  free(pm);
  free(bm);
  free(ba);
  free(bb);
  free(px);
}

/* sv_image_read (libpng for a PNG) gives the floats the OpenImageIO module gives. */
static void same_read_as_oiio(const char *path, int want_channels)
{
  int w1, h1, c1, w2, h2, c2;
  float *p1 = NULL, *p2 = NULL;
  REQUIRE_OK(sv_image_read(path, &w1, &h1, &c1, &p1));
  REQUIRE_OK(sv_image_oiio_read(path, &w2, &h2, &c2, &p2));
  CHECK(w1 == w2 && h1 == h2 && c1 == c2 && c1 == want_channels, "%s: %dx%dx%d vs %dx%dx%d", path, w1, h1, c1, w2, h2,
        c2);
  size_t wrong = 0;
  for (size_t i = 0; w1 == w2 && h1 == h2 && c1 == c2 && i < (size_t)w1 * h1 * c1; ++i)
    wrong += memcmp(&p1[i], &p2[i], sizeof(float)) != 0;
  CHECK(wrong == 0, "%s: %zu values differ from OpenImageIO's", path, wrong);
  free(p1);
  free(p2);
}

/* A PNG of another kind than supervox writes, through libpng directly: bit depth, colour type,
 * palette with transparency, interlacing, gamma. */
static void raw_png(const char *path, int w, int h, int type, int depth, int interlace, double gamma)
{
  FILE *f = fopen(path, "wb");
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
  png_infop info = png_create_info_struct(png);
  if (!f || !png || !info || setjmp(png_jmpbuf(png))) {
    fprintf(stderr, "cannot write %s\n", path);
    exit(1);
  }
  png_init_io(png, f);
  png_set_IHDR(png, info, (png_uint_32)w, (png_uint_32)h, depth, type, interlace, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  if (type == PNG_COLOR_TYPE_PALETTE) {
    png_color pal[16];
    png_byte trns[16];
    for (int i = 0; i < 16; ++i) {
      pal[i] = (png_color){(png_byte)(17 * i), (png_byte)(255 - 17 * i), (png_byte)(i * 7)};
      trns[i] = (png_byte)(i * 16 + 5);
    }
    png_set_PLTE(png, info, pal, 16);
    png_set_tRNS(png, info, trns, 16, NULL);
  }
  if (gamma > 0)
    png_set_gAMA(png, info, gamma);
  png_write_info(png, info);
  if (depth == 16)
    png_set_swap(png);
  const int nc = type == PNG_COLOR_TYPE_RGB_ALPHA ? 4 : type == PNG_COLOR_TYPE_RGB ? 3 : type == PNG_COLOR_TYPE_GRAY_ALPHA ? 2 : 1;
  const size_t rowbytes = ((size_t)w * nc * depth + 7) / 8;
  png_bytep img = malloc(rowbytes * h);
  png_bytepp rows = malloc(h * sizeof *rows);
  for (size_t i = 0; i < rowbytes * h; ++i)
    img[i] = (png_byte)((i * 37u + (i >> 5) * 11u) & 0xff);
  for (int y = 0; y < h; ++y)
    rows[y] = img + y * rowbytes;
  png_write_image(png, rows);
  png_write_end(png, info);
  png_destroy_write_struct(&png, &info);
  fclose(f);
  free(rows);
  free(img);
}

/* Straight alpha in, straight alpha in the file; reading premultiplies as OpenImageIO did. */
static void round_trip(void)
{
  const int w = 13, h = 5;
  for (int c = 1; c <= 4; ++c) {
    float *px = pattern(w, h, c, 7u + (unsigned)c);
    char name[32];
    snprintf(name, sizeof name, "trip%d.png", c);
    REQUIRE_OK(sv_image_write(in_dir(name), w, h, c, px));
    int rw, rh, rc;
    float *back = NULL;
    REQUIRE_OK(sv_image_read(in_dir(name), &rw, &rh, &rc, &back));
    CHECK(rw == w && rh == h && rc == c, "%s: %dx%dx%d", name, rw, rh, rc);
    size_t wrong = 0;
    for (int p = 0; rw == w && rh == h && rc == c && p < w * h; ++p) {
      const int alpha = c == 2 || c == 4;
      const unsigned a = alpha ? sv_image_to_u8(px[p * c + c - 1]) : 255u;
      for (int k = 0; k < c; ++k) {
        const unsigned u = sv_image_to_u8(px[p * c + k]);
        const unsigned want = alpha && k < c - 1 ? u * a / 255u : u;
        wrong += back[p * c + k] != (float)want * (1.0f / 255.0f);
      }
    }
    CHECK(wrong == 0, "%s: %zu values do not read back", name, wrong);
    free(back);
    free(px);
  }
}

static void png_errors(void)
{
  float px[12] = {0};
  int w, h, c;
  float *back = NULL;
  /* a file cut short, and a flipped byte inside IDAT (a CRC error) */
  REQUIRE_OK(sv_image_write(in_dir("whole.png"), 2, 2, 3, px));
  size_t n = 0;
  unsigned char *b = slurp(in_dir("whole.png"), &n);
  REQUIRE_OK(b ? SV_OK : SV_ERR_IO);
  FILE *f = fopen(in_dir("short.png"), "wb");
  fwrite(b, 1, n / 2, f);
  fclose(f);
  sv_status st = sv_image_read(in_dir("short.png"), &w, &h, &c, &back);
  CHECK(st != SV_OK && strstr(sv_last_error(), "short.png") && !back, "a truncated PNG: %s", sv_last_error());
  b[n - 20] ^= 0x40;
  f = fopen(in_dir("crc.png"), "wb");
  fwrite(b, 1, n, f);
  fclose(f);
  st = sv_image_read(in_dir("crc.png"), &w, &h, &c, &back);
  CHECK(st == SV_ERR_FORMAT && strstr(sv_last_error(), "crc.png") && strstr(sv_last_error(), "libpng"),
        "a damaged PNG: %s", sv_last_error());
  free(b);
  /* no such directory; a shape PNG cannot hold */
  st = sv_image_write(in_dir("no/such/dir.png"), 2, 2, 3, px);
  CHECK(st != SV_OK && strstr(sv_last_error(), "dir.png"), "%s", sv_last_error());
  float *row = calloc(2000000, sizeof *row); /* wider than libpng's limit of 10^6 */
  st = row ? sv_image_write(in_dir("wide.png"), 2000000, 1, 1, row) : SV_ERR_NOMEM;
  free(row);
  CHECK(st == SV_ERR_EXTERNAL && strstr(sv_last_error(), "wide.png"), "%s", sv_last_error());
  CHECK(access(in_dir("wide.png"), F_OK) != 0, "a failed write leaves no file");
  st = sv_image_write(in_dir("five.png"), 2, 2, 5, px);
  CHECK(st == SV_ERR_ARG, "5 channels: %s", sv_last_error());
}

static void lookup(void)
{
  sv_module_dirs dirs = {0};
  const void *api = NULL;
  /* an empty directory: the path tried is named */
  char empty[300];
  snprintf(empty, sizeof empty, "%s/empty", dir);
  REQUIRE_OK(mkdir(empty, 0755) == 0 ? SV_OK : SV_ERR_IO);
  dirs.n = 1;
  snprintf(dirs.dir[0], sizeof dirs.dir[0], "%s", empty);
  sv_status st = sv_module_open(SV_MODULE_OPENVDB, &dirs, &api);
  char want[400];
  snprintf(want, sizeof want, "%s/%s: absent", empty, SV_MODULE_OPENVDB);
  CHECK(st == SV_ERR_EXTERNAL && !api && strstr(sv_last_error(), want), "%s", sv_last_error());
  /* a file of that name that is no shared object: dlerror() is in the message, and the next
   * directory is tried */
  char bogus[300];
  snprintf(bogus, sizeof bogus, "%s/bogus", dir);
  REQUIRE_OK(mkdir(bogus, 0755) == 0 ? SV_OK : SV_ERR_IO);
  FILE *f = fopen(in_dir("bogus/" SV_MODULE_OPENIMAGEIO), "wb");
  fputs("not an ELF file\n", f);
  fclose(f);
  dirs.n = 2;
  snprintf(dirs.dir[0], sizeof dirs.dir[0], "%s", bogus);
  snprintf(dirs.dir[1], sizeof dirs.dir[1], "%s", empty);
  st = sv_module_open(SV_MODULE_OPENIMAGEIO, &dirs, &api);
  CHECK(st == SV_ERR_EXTERNAL && strstr(sv_last_error(), "bogus/" SV_MODULE_OPENIMAGEIO ": ") &&
            (strstr(sv_last_error(), "ELF") || strstr(sv_last_error(), "too short")) &&
            strstr(sv_last_error(), "empty/" SV_MODULE_OPENIMAGEIO ": absent"),
        "%s", sv_last_error());
  /* the order: $SUPERVOX_MODULE_DIR first, the build tree last */
  setenv("SUPERVOX_MODULE_DIR", empty, 1);
  sv_module_search_dirs(&dirs);
  CHECK(dirs.n == 5 && !strcmp(dirs.dir[0], empty) && !strcmp(dirs.dir[4], SV_TEST_MODULE_BUILD_DIR) &&
            strstr(dirs.dir[1], "/supervox") && strstr(dirs.dir[2], "/../lib/supervox"),
        "%d directories, first %s, last %s", dirs.n, dirs.dir[0], dirs.dir[dirs.n - 1]);
  unsetenv("SUPERVOX_MODULE_DIR");
  sv_module_search_dirs(&dirs);
  CHECK(dirs.n == 4 && !strcmp(dirs.dir[3], SV_TEST_MODULE_BUILD_DIR), "%d directories", dirs.n);
}

/* The conversion's edges: OpenImageIO's SIMD rounding (halves away from zero after the
 * product), which its scalar tail differed from in one float only. */
static void conversion(void)
{
  CHECK(sv_image_to_u8(0.0f) == 0 && sv_image_to_u8(1.0f) == 255 && sv_image_to_u8(-0.0f) == 0, "0 and 1");
  CHECK(sv_image_to_u8(NAN) == 0 && sv_image_to_u8(INFINITY) == 255 && sv_image_to_u8(-INFINITY) == 0, "NaN, inf");
  CHECK(sv_image_to_u8(2.5f / 255.0f) == 3 && sv_image_to_u8(0.5f) == 128 && sv_image_to_u8(1.0f / 510.0f) == 1,
        "halves round up: %d %d %d", sv_image_to_u8(2.5f / 255.0f), sv_image_to_u8(0.5f), sv_image_to_u8(1.0f / 510.0f));
  CHECK(sv_image_to_u8(0.0019607842f) == 0, "255 v = 0.49999997 rounds down (OpenImageIO's SIMD path)");
}

int main(void)
{
  snprintf(dir, sizeof dir, "image_work_%d", (int)getpid());
  REQUIRE_OK(mkdir(dir, 0755) == 0 ? SV_OK : SV_ERR_IO);
  CHECK(mapped("libOpenImageIO") == 0 && mapped("libopenvdb") == 0, "nothing loaded before the first image");

  /* PNG: libpng alone */
  conversion();
  round_trip();
  png_errors();
  CHECK(mapped("libpng") == 1, "libpng is mapped");
  CHECK(mapped("libOpenImageIO") == 0, "a PNG written and read maps no OpenImageIO");
  CHECK(mapped("libopenvdb") == 0, "a PNG written and read maps no OpenVDB");
  CHECK(sv_module_loaded(SV_MODULE_OIIO) == NULL && sv_module_loaded(SV_MODULE_VDB) == NULL, "no module loaded");
  CHECK(sv_image_check_format("a/b.PNG") == SV_OK && sv_module_loaded(SV_MODULE_OIIO) == NULL,
        "checking a PNG output loads nothing");

  /* formats checked before the work: OpenImageIO's writers, writing nothing */
  CHECK(sv_image_check_format(in_dir("y.exr")) == SV_OK && sv_image_check_format(in_dir("y.tif")) == SV_OK &&
            access(in_dir("y.exr"), F_OK) != 0,
        "EXR and TIFF outputs: %s", sv_last_error());
  CHECK(sv_image_check_format(in_dir("y.bogus")) == SV_ERR_UNSUPPORTED && strstr(sv_last_error(), ".bogus"),
        "an unknown format: %s", sv_last_error());

  /* EXR: the OpenImageIO module */
  float *px = pattern(8, 8, 4, 3);
  REQUIRE_OK(sv_image_write(in_dir("x.exr"), 8, 8, 4, px));
  free(px);
  CHECK(mapped("libOpenImageIO") == 1, "an EXR write maps OpenImageIO");
  CHECK(sv_module_loaded(SV_MODULE_OIIO) != NULL && sv_module_loaded(SV_MODULE_VDB) == NULL, "only that module");

  /* the same bytes as OpenImageIO's, for every channel count it wrote straight (it
   * un-premultiplied grey + alpha, against the header's contract: 2 channels are not compared) */
  static const int sizes[][2] = {{1, 1}, {2, 1}, {3, 3}, {7, 5}, {16, 16}, {33, 9}, {100, 61}, {256, 256}, {1000, 3}};
  for (size_t i = 0; i < sizeof sizes / sizeof sizes[0]; ++i)
    for (int c = 1; c <= 4; ++c)
      if (c != 2)
        same_bytes_as_oiio(sizes[i][0], sizes[i][1], c, (unsigned)(i * 4 + c));

  /* reading: what OpenImageIO read, for PNGs of every kind */
  same_read_as_oiio(in_dir("libpng_33x9x3.png"), 3);
  same_read_as_oiio(in_dir("libpng_100x61x4.png"), 4);
  same_read_as_oiio(in_dir("libpng_7x5x1.png"), 1);
  same_read_as_oiio(in_dir("trip2.png"), 2);
  static const struct {
    const char *name;
    int w, h, type, depth, interlace, channels;
    double gamma;
  } kinds[] = {
    {"rgba16.png", 9, 7, PNG_COLOR_TYPE_RGB_ALPHA, 16, PNG_INTERLACE_NONE, 4, 0},
    {"gray16.png", 9, 7, PNG_COLOR_TYPE_GRAY, 16, PNG_INTERLACE_NONE, 1, 0},
    {"pal4.png", 11, 6, PNG_COLOR_TYPE_PALETTE, 4, PNG_INTERLACE_NONE, 4, 0}, /* tRNS: RGBA */
    {"gray2.png", 11, 6, PNG_COLOR_TYPE_GRAY, 2, PNG_INTERLACE_NONE, 1, 0},
    {"ga8.png", 11, 6, PNG_COLOR_TYPE_GRAY_ALPHA, 8, PNG_INTERLACE_NONE, 2, 0},
    {"adam7.png", 19, 13, PNG_COLOR_TYPE_RGB, 8, PNG_INTERLACE_ADAM7, 3, 0},
    {"gamma.png", 19, 13, PNG_COLOR_TYPE_RGB_ALPHA, 8, PNG_INTERLACE_NONE, 4, 1.0 / 2.2},
    {"gamma16.png", 19, 13, PNG_COLOR_TYPE_RGB_ALPHA, 16, PNG_INTERLACE_NONE, 4, 1.0 / 1.8},
  };
  for (size_t i = 0; i < sizeof kinds / sizeof kinds[0]; ++i) {
    raw_png(in_dir(kinds[i].name), kinds[i].w, kinds[i].h, kinds[i].type, kinds[i].depth, kinds[i].interlace,
            kinds[i].gamma);
    same_read_as_oiio(in_dir(kinds[i].name), kinds[i].channels);
  }
  CHECK(mapped("libopenvdb") == 1, "(OpenImageIO maps OpenVDB itself)");

  void *none = NULL;
  size_t nn = 0;
  CHECK(sv_image_encode("exr", 2, 2, 3, (const float[12]){0}, &none, &nn) == SV_ERR_UNSUPPORTED && !none,
        "an EXR in memory is refused, not made");
  CHECK(sv_image_encode("png", 0, 2, 3, (const float[12]){0}, &none, &nn) == SV_ERR_ARG, "a 0x2 image in memory");

  lookup();
  TEST_END();
}
