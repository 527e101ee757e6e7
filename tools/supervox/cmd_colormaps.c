/* supervox colormaps: the colour maps --colormap takes by name. */
#include "cli.h"
#include "commands.h"

#include "supervox/render.h"

#include <stdio.h>

static const char *const SPACE_NAMES[] = {"RGB", "HSV", "Lab", "Diverging", "Step"};

int cmd_colormaps(int argc, char **argv)
{
  sv_option opts[] = {{0}};
  const cli_command cmd = {"colormaps", "",
                           "The colour maps --colormap takes: supervox's short names, and ParaView's presets built "
                           "in under their ParaView names (continuous ones are rescaled to the value range; "
                           "categorical ones colour each integer value, or each value their annotations name).",
                           NULL, opts, 0, 0};
  char **pos;
  int npos;
  const int r = cli_parse(&cmd, argc, argv, &pos, &npos);
  if (r != 0)
    return r > 0 ? 0 : 2;
  printf("%-40s %-12s %s\n", "name", "kind", "colour space, points");
  for (int i = 0; sv_colormap_name(i); ++i) {
    const double *x;
    const float *rgb;
    int n = 0;
    sv_colormap(sv_colormap_name(i), &x, &rgb, &n);
    printf("%-40s %-12s %s, %d\n", sv_colormap_name(i), "continuous", SPACE_NAMES[sv_colormap_space(sv_colormap_name(i))],
           n);
  }
  for (int i = 0; sv_preset_builtin_name(i); ++i) {
    sv_preset p;
    if (sv_preset_builtin(sv_preset_builtin_name(i), &p) != SV_OK)
      return report_failure();
    if (p.nindexed > 0)
      printf("%-40s %-12s %d colours%s\n", sv_preset_builtin_name(i), "categorical", p.nindexed,
             p.nannotated ? ", annotated values" : "");
    else
      printf("%-40s %-12s %s, %d\n", sv_preset_builtin_name(i), "continuous", SPACE_NAMES[p.space], p.nc);
    sv_preset_free(&p);
  }
  return 0;
}
