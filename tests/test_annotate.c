/* Annotations drawn into images: a title in the top band, a scalar bar whose rows are the
 * transfer function's colours from its top value down to its bottom one, opaque over a
 * transparent EXR, and clear errors for a missing font and an image too small. */
#include "supervox/annotate.h"

#include "test_util.h"

#include <string.h>

enum { W = 320, H = 240 };

static float *grey(int ch, float v)
{
  float *p = malloc(sizeof(float) * (size_t)ch * W * H);
  for (int i = 0; i < ch * W * H; ++i)
    p[i] = v;
  return p;
}

/* The bounding box of the pixels that differ from v (any channel): x0, y0, x1, y1 (exclusive). */
static int changed(const float *p, int ch, float v, int box[4])
{
  box[0] = W, box[1] = H, box[2] = -1, box[3] = -1;
  int n = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      for (int k = 0; k < ch; ++k)
        if (p[ch * (y * W + x) + k] != v) {
          box[0] = x < box[0] ? x : box[0], box[1] = y < box[1] ? y : box[1];
          box[2] = x + 1 > box[2] ? x + 1 : box[2], box[3] = y + 1 > box[3] ? y + 1 : box[3];
          ++n;
          break;
        }
  return n;
}

int main(void)
{
  const double x[2] = {0, 1};
  const float rgb[6] = {0, 0, 1, 1, 0, 0}, op[2] = {0.2f, 0.2f}; /* blue at 0 to red at 1 */
  sv_transfer *tf = NULL;
  REQUIRE_OK(sv_transfer_create(x, rgb, 2, x, op, 2, 1.0, 0, 1, &tf));
  FILE *probe = fopen(SV_DEFAULT_FONT, "rb");
  if (!probe) {
    fprintf(stderr, "no %s (fonts-dejavu-core): skipped\n", SV_DEFAULT_FONT);
    return 77;
  }
  fclose(probe);

  /* a title: only in the top band, centred */
  sv_annotations a;
  sv_annotations_init(&a);
  a.title = "Temperature, 12 Myr";
  float *img = grey(3, 0.5f);
  REQUIRE_OK(sv_image_annotate(img, W, H, 3, &a, tf, 0, 1));
  int box[4];
  const int n = changed(img, 3, 0.5f, box);
  CHECK(n > 100 && box[3] <= H / 6 && box[1] > 0 && abs((box[0] + box[2]) / 2 - W / 2) < 6 && box[2] - box[0] > W / 4,
        "title: %d pixels in [%d, %d) x [%d, %d)", n, box[0], box[2], box[1], box[3]);
  free(img);

  /* a scalar bar: at the right; a column of it runs from the colour of 1 (red) at the top to
   * that of 0 (blue) at the bottom, each row the transfer function's colour of its value */
  sv_annotations_init(&a);
  a.scalar_bar = 1;
  a.bar_title = "T (K)";
  img = grey(3, 0.5f);
  REQUIRE_OK(sv_image_annotate(img, W, H, 3, &a, tf, 0, 1));
  changed(img, 3, 0.5f, box);
  CHECK(box[2] <= W && box[0] > W / 2, "the bar and its labels in [%d, %d)", box[0], box[2]);
  int top = -1, bottom = -1, column = -1;
  for (int xx = W - 1; xx > W / 2 && column < 0; --xx) { /* the bar's rightmost column that is red somewhere */
    for (int y = 0; y < H; ++y) {
      const float *p = &img[3 * (y * W + xx)];
      if (fabsf(p[0] - 1) < 1e-6f && p[1] == 0 && fabsf(p[2]) < 1e-6f) {
        column = xx;
        break;
      }
    }
  }
  int monotonic = column >= 0, prev_red = 2;
  for (int y = 0; column >= 0 && y < H; ++y) {
    const float *p = &img[3 * (y * W + column)];
    if (fabsf(p[0] + p[2] - 1) > 1e-5f || p[1] != 0) /* not a colour of the map: the frame, the background */
      continue;
    top = top < 0 ? y : top;
    bottom = y;
    const int red = (int)lroundf(255 * p[0]);
    monotonic &= red <= prev_red + (prev_red == 2 ? 300 : 0); /* red falls going down */
    prev_red = red;
  }
  CHECK(monotonic && top >= 0 && bottom - top > H / 3 && prev_red == 0,
        "bar column %d: rows %d..%d of the map, monotonic %d, last red %d", column, top, bottom, monotonic, prev_red);

  /* over a transparent premultiplied image (EXR): opaque where it draws */
  float *rgba = grey(4, 0);
  REQUIRE_OK(sv_image_annotate(rgba, W, H, 4, &a, tf, 0, 1));
  int opaque = 0;
  for (int i = 0; i < W * H; ++i)
    opaque += rgba[4 * i + 3] == 1;
  CHECK(opaque > 1000, "%d opaque pixels over a transparent image", opaque);

  /* a bitmap font (one bit a pixel): drawn, never read past its rows */
  FILE *bdf = fopen("annotate_test.bdf", "w");
  REQUIRE_OK(bdf ? SV_OK : SV_ERR_IO);
  fputs("STARTFONT 2.1\nFONT -test-fixed-medium-r-normal--12-120-75-75-c-80-iso10646-1\nSIZE 12 75 75\n"
        "FONTBOUNDINGBOX 8 12 0 -2\nSTARTPROPERTIES 2\nFONT_ASCENT 10\nFONT_DESCENT 2\nENDPROPERTIES\n"
        "CHARS 1\nSTARTCHAR A\nENCODING 65\nSWIDTH 500 0\nDWIDTH 8 0\nBBX 8 12 0 -2\nBITMAP\n"
        "18\n24\n42\n42\n81\nFF\n81\n81\n81\n81\n00\n00\nENDCHAR\nENDFONT\n", bdf);
  fclose(bdf);
  sv_annotations_init(&a);
  a.title = "AAAA";
  a.font = "annotate_test.bdf";
  float *mono = grey(3, 0.5f);
  const sv_status ms = sv_image_annotate(mono, W, H, 3, &a, tf, 0, 1);
  const int nm = changed(mono, 3, 0.5f, box);
  CHECK(ms == SV_OK && nm > 20 && box[3] <= H / 4, "a bitmap font: %s, %d pixels", ms == SV_OK ? "ok" : sv_last_error(),
        nm);
  free(mono);
  remove("annotate_test.bdf");
  sv_annotations_init(&a);
  a.scalar_bar = 1;

  /* errors */
  a.font = "/nonexistent/font.ttf";
  CHECK(sv_image_annotate(img, W, H, 3, &a, tf, 0, 1) == SV_ERR_IO && strstr(sv_last_error(), "/nonexistent/font.ttf"),
        "missing font: %s", sv_last_error());
  a.font = NULL;
  CHECK(sv_image_annotate(img, 40, 40, 3, &a, tf, 0, 1) == SV_ERR_ARG && strstr(sv_last_error(), "48x48"),
        "a bar on 40x40: %s", sv_last_error());
  sv_annotations_init(&a);
  CHECK(sv_image_annotate(img, 2, 2, 3, &a, NULL, 0, 1) == SV_OK, "nothing asked, nothing done");
  free(img);
  free(rgba);
  sv_transfer_destroy(&tf);
  TEST_END();
}
