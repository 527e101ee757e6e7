/* supervox compare: how far apart two images are. */
#include "cli.h"
#include "commands.h"
#include "outputs.h"

#include "supervox/log.h"
#include "supervox/image.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int cmd_compare(int argc, char **argv)
{
  const char *diff = NULL;
  int json = 0;
  sv_option opts[] = {
    {"diff", 'd', SV_OPTION_STRING, &diff, NULL, "OUT", "write |A - B| per pixel, scaled so the largest difference is white", 1, 0},
    {"json", 'j', SV_OPTION_FLAG, &json, NULL, NULL, "print JSON", 1, 0},
    {0},
  };
  const cli_command cmd = {"compare", "A B [--diff OUT]",
                           "RMSE, PSNR (peak 1) and largest difference between two images of the same size, over "
                           "their colour channels (values in [0, 1]).",
                           NULL, opts, 2, 2};
  char **pos;
  int npos;
  int r = cli_parse(&cmd, argc, argv, &pos, &npos);
  if (r != 0)
    return r > 0 ? 0 : 2;
  if (diff) {
    cli_inputs in = {0};
    cli_inputs_add(&in, pos[0]);
    cli_inputs_add(&in, pos[1]);
    if (cli_output_check(&in, diff) != SV_OK)
      return report_failure();
  }
  int w[2], h[2], c[2];
  float *px[2] = {NULL, NULL};
  int status = 0;
  for (int i = 0; i < 2; ++i)
    if (sv_image_read(pos[i], &w[i], &h[i], &c[i], &px[i]) != SV_OK) {
      status = report_failure();
      goto done;
    }
  if (w[0] != w[1] || h[0] != h[1]) {
    fprintf(stderr, "supervox: error: %s is %dx%d, %s is %dx%d\n", pos[0], w[0], h[0], pos[1], w[1], h[1]);
    status = 1;
    goto done;
  }
  const int nc = (c[0] < c[1] ? c[0] : c[1]) >= 3 ? 3 : 1;
  const int64_t n = (int64_t)w[0] * h[0];
  double sum = 0, worst = 0;
  float *d = diff ? malloc(sizeof(float) * 3 * (size_t)n) : NULL;
  for (int64_t p = 0; p < n; ++p) {
    double pmax = 0;
    for (int k = 0; k < nc; ++k) {
      const double e = (double)px[0][c[0] * p + k] - px[1][c[1] * p + k];
      sum += e * e;
      pmax = fmax(pmax, fabs(e));
    }
    worst = fmax(worst, pmax);
    if (d)
      d[3 * p] = d[3 * p + 1] = d[3 * p + 2] = (float)pmax;
  }
  const double rmse = sqrt(sum / (double)(n * nc)), psnr = rmse > 0 ? 20 * log10(1.0 / rmse) : INFINITY;
  if (d) {
    for (int64_t i = 0; i < 3 * n; ++i)
      d[i] = worst > 0 ? d[i] / (float)worst : 0;
    if (sv_image_write(diff, w[0], h[0], 3, d) != SV_OK) {
      free(d);
      status = report_failure();
      goto done;
    }
    free(d);
  }
  if (json)
    printf("{\"rmse\": %.9g, \"psnr\": %.6g, \"max\": %.9g, \"pixels\": %lld}\n", rmse, isinf(psnr) ? 999.0 : psnr,
           worst, (long long)n);
  else
    printf("RMSE %.6g, PSNR %.2f dB, max %.6g (%lld pixels, %d channels)\n", rmse, psnr, worst, (long long)n, nc);
done:
  free(px[0]);
  free(px[1]);
  return status;
}
