/* Annotations drawn into images: a title in the top band, a scalar bar whose rows are the
 * transfer function's colours from its top value down to its bottom one, opaque over a
 * transparent EXR, a box's outline on the pixels its edges project to (orthographic camera:
 * known columns and rows), an axes triad turned as the camera sees x and y, and clear errors for
 * a missing font, an image too small and an outline without a camera. */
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

  /* an outline: the camera orthographic from +z, 60 pixels a unit, so the box [-1,1]^2 x [0,1]
   * has its edges at columns 100, 220 and rows 60, 180 (x right, y up), nothing inside */
  const sv_camera from_z = {{0, 0, 10}, {0, 0, 0}, {0, 1, 0}, 30, 4.0, W, H};
  sv_annotations_init(&a);
  a.outline = 1;
  a.camera = &from_z;
  const double box3[6] = {-1, 1, -1, 1, 0, 1};
  memcpy(a.bounds, box3, sizeof box3);
  float *ol = grey(3, 0);
  REQUIRE_OK(sv_image_annotate(ol, W, H, 3, &a, tf, 0, 1));
  int on_edges = 0, inside = 0, edge_rows = 0;
  for (int y = 0; y < H; ++y)
    for (int xx = 0; xx < W; ++xx) {
      const int lit = ol[3 * (y * W + xx)] > 0.2f;
      if (xx >= 104 && xx < 216 && y >= 64 && y < 176)
        inside += lit;
      if (y >= 64 && y < 176 && (xx == 99 || xx == 100 || xx == 219 || xx == 220))
        on_edges += lit;
    }
  for (int xx = 104; xx < 216; ++xx)
    edge_rows += (ol[3 * (59 * W + xx)] > 0.2f || ol[3 * (60 * W + xx)] > 0.2f) &&
                 (ol[3 * (179 * W + xx)] > 0.2f || ol[3 * (180 * W + xx)] > 0.2f);
  CHECK(inside == 0 && on_edges >= 4 * 112 && edge_rows == 112, "outline: %d lit inside, %d on the side edges, %d of 112 "
        "columns on the top and bottom edges", inside, on_edges, edge_rows);
  int labels = 0; /* the coordinates: text just outside the box, below it (the low corner is at its bottom left) */
  for (int y = 182; y < H; ++y)
    for (int xx = 0; xx < W; ++xx)
      labels += ol[3 * (y * W + xx)] > 0.2f;
  CHECK(labels > 50, "outline: %d pixels of coordinates under the box", labels);
  free(ol);

  /* a perspective eye inside the box: the edges behind it are cut at the eye, never drawn wrapped */
  const sv_camera inner = {{0, 0, 0.5}, {0, 0, -1}, {0, 1, 0}, 60, 0, W, H};
  a.camera = &inner;
  ol = grey(3, 0);
  CHECK(sv_image_annotate(ol, W, H, 3, &a, tf, 0, 1) == SV_OK, "outline from inside: %s", sv_last_error());
  free(ol);

  /* a box projected absurdly large (a billionth of a unit high): nothing of it on the image but
   * clipped edges, drawn at once (the pixels are the image's, not the segment's) */
  const sv_camera tiny = {{0.3, 0.2, 10}, {0.3, 0.2, 0}, {0, 1, 0}, 30, 1e-9, W, H};
  sv_annotations_init(&a);
  a.outline = 1;
  a.camera = &tiny;
  memcpy(a.bounds, box3, sizeof box3);
  ol = grey(3, 0);
  CHECK(sv_image_annotate(ol, W, H, 3, &a, tf, 0, 1) == SV_OK, "an outline far off the image: %s", sv_last_error());
  free(ol);

  /* axes from +z with y up: x (red) points right, y (yellow) up, z at the eye (a point) */
  sv_annotations_init(&a);
  a.axes = 1;
  a.camera = &from_z;
  ol = grey(3, 0);
  REQUIRE_OK(sv_image_annotate(ol, W, H, 3, &a, tf, 0, 1));
  double red[3] = {0}, yellow[3] = {0}; /* count, sum x, sum y */
  int elsewhere = 0;
  for (int y = 0; y < H; ++y)
    for (int xx = 0; xx < W; ++xx) {
      const float *p = &ol[3 * (y * W + xx)];
      double *acc = p[0] > 0.5f && p[1] < 0.3f ? red : p[0] > 0.5f && p[1] > 0.5f && p[2] < 0.4f ? yellow : NULL;
      if (acc) {
        acc[0] += 1, acc[1] += xx, acc[2] += y;
      }
      elsewhere += p[0] + p[1] + p[2] > 0 && (xx > W / 3 || y < H / 2);
    }
  const double rx = red[1] / fmax(red[0], 1), ry = red[2] / fmax(red[0], 1);
  const double yx = yellow[1] / fmax(yellow[0], 1), yy = yellow[2] / fmax(yellow[0], 1);
  CHECK(red[0] > 20 && yellow[0] > 20 && rx > yx + 5 && yy < ry - 5 && elsewhere == 0,
        "axes: red %.0f px at (%.1f, %.1f), yellow %.0f px at (%.1f, %.1f), %d lit outside the corner", red[0], rx, ry,
        yellow[0], yx, yy, elsewhere);
  free(ol);
  a.camera = NULL;
  CHECK(sv_image_annotate(img, W, H, 3, &a, tf, 0, 1) == SV_ERR_ARG && strstr(sv_last_error(), "camera"),
        "axes without a camera: %s", sv_last_error());
  /* a categorical bar: a swatch a category (0 red, 1 green, 2 blue, stepwise), 2 at the top */
  const double sx[3] = {0.5, 1.5, 3};
  const float srgb[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, sop[3] = {0.5f, 0.5f, 0.5f};
  sv_transfer *steps = NULL;
  REQUIRE_OK(sv_transfer_create(sx, srgb, 3, sx, sop, 3, 1.0, 0, 2, &steps));
  sv_transfer_set_color_space(steps, SV_COLOR_STEP);
  sv_annotations_init(&a);
  a.scalar_bar = 1;
  a.categorical = 1;
  float *cat = grey(3, 0.5f);
  REQUIRE_OK(sv_image_annotate(cat, W, H, 3, &a, steps, 0, 2));
  int seen[3] = {-1, -1, -1}, rows[3] = {0, 0, 0}; /* first row and row count of each colour */
  const int col = W - 10 - 5;                    /* inside the bar: margin 10, width 10 at 240 rows */
  for (int y = 0; y < H; ++y) {
    const float *p = &cat[3 * (y * W + col)];
    for (int k = 0; k < 3; ++k)
      if (p[k] == 1 && p[(k + 1) % 3] == 0 && p[(k + 2) % 3] == 0) {
        seen[k] = seen[k] < 0 ? y : seen[k];
        ++rows[k];
      }
  }
  CHECK(seen[2] >= 0 && seen[1] > seen[2] && seen[0] > seen[1] && abs(rows[0] - rows[2]) <= 1 && rows[1] > H / 8,
        "swatches: blue from row %d (%d rows), green %d (%d), red %d (%d)", seen[2], rows[2], seen[1], rows[1], seen[0],
        rows[0]);
  free(cat);
  sv_transfer_destroy(&steps);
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
