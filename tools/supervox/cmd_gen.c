/* supervox gen: hybrid meshes with analytic fields. */
#include "cli.h"
#include "commands.h"

#include "supervox/gen.h"
#include "supervox/io.h"
#include "supervox/log.h"

#include <stdio.h>
#include <string.h>

int parse_encoding(const char *cmd, const char *text, sv_vtu_encoding *enc)
{
  if (!strcmp(text, "raw"))
    *enc = SV_VTU_APPENDED;
  else if (!strcmp(text, "zlib"))
    *enc = SV_VTU_ZLIB;
  else if (!strcmp(text, "ascii"))
    *enc = SV_VTU_ASCII;
  else {
    fprintf(stderr, "supervox %s: --encoding must be raw, zlib or ascii, not '%s'\n", cmd, text);
    return 0;
  }
  return 1;
}

int cmd_gen(int argc, char **argv)
{
  sv_gen_options o;
  sv_gen_options_init(&o);
  const char *shape = NULL, *out = NULL, *encoding = NULL;
  int64_t seed = 1;
  sv_option opts[] = {
    {"shape", 's', SV_OPTION_STRING, &shape, "box", "SHAPE", "box, shell or fault", 1, 0},
    {"cells", 'n', SV_OPTION_INT64, &o.cells, "100000", "N", "about this many cells", 1, 2e9},
    {"seed", 0, SV_OPTION_INT64, &seed, "1", "S", "seed of the jitter", 0, 9e18},
    {"jitter", 0, SV_OPTION_DOUBLE, &o.jitter, "0", "A", "move interior points up to A times the spacing (warped cells)", 0, 1},
    {"hemisphere", 0, SV_OPTION_FLAG, &o.hemisphere, NULL, NULL, "shell: keep only z >= 0", 1, 0},
    {"steps", 't', SV_OPTION_INT, &o.steps, "1", "T", "time steps (t = 0, 1, ...); writes a .pvd", 1, 100000},
    {"pieces", 'p', SV_OPTION_INT, &o.pieces, "1", "P", "pieces; writes a .pvtu", 1, 65536},
    {"overlap", 0, SV_OPTION_INT, &o.overlap, "0", "L", "layers (0 or 1) of duplicate ghost cells around pieces", 0, 1},
    {"encoding", 'e', SV_OPTION_STRING, &encoding, "raw", "ENC", "raw (appended binary), zlib, or ascii", 1, 0},
    {"output", 'o', SV_OPTION_STRING, &out, NULL, "OUT", "output .vtu, .pvtu (pieces) or .pvd (steps) (required)", 1, 0},
    {0},
  };
  const cli_command cmd = {"gen", "-o OUT [options]",
                           "Generate a conforming hybrid mesh (tetra, pyramid, wedge, hexahedron) with analytic "
                           "point fields linear, smooth, blob, velocity, tensor (and slip on the fault) and the "
                           "cell field region.",
                           "Shapes and formulas are in docs/generator.md. The same options always give the same "
                           "files.",
                           opts, 0, 0};
  char **pos;
  int npos;
  int r = cli_parse(&cmd, argc, argv, &pos, &npos);
  if (r != 0)
    return r > 0 ? 0 : 2;
  if (!out) {
    fprintf(stderr, "supervox gen: -o OUT is required (see --help)\n");
    return 2;
  }
  if (sv_gen_shape_parse(shape, &o.shape) != SV_OK) {
    fprintf(stderr, "supervox gen: %s\n", sv_last_error());
    return 2;
  }
  o.seed = (uint64_t)seed;
  sv_vtu_encoding enc;
  if (!parse_encoding("gen", encoding, &enc))
    return 2;
  double t0 = sv_time_now();
  if (sv_gen_write(&o, out, enc) != SV_OK)
    return report_failure();
  fprintf(stderr, "supervox gen: wrote %s (%s, %d step(s), %d piece(s)) in %.2f s\n", out, shape, o.steps, o.pieces,
          sv_time_now() - t0);
  return 0;
}
