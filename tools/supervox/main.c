/* supervox: one command, many subcommands. */
#include "commands.h"

#include "supervox/log.h"
#include "supervox/status.h"

#include <stdio.h>
#include <string.h>
#include <unistd.h>

typedef struct subcommand {
  const char *name;
  int (*run)(int argc, char **argv);
  const char *summary;
} subcommand;

static const subcommand subcommands[] = {
  {"info", cmd_info, "describe a mesh: points, cells by type, arrays, bounds, time steps, quality"},
  {"probe", cmd_probe, "interpolate a field at points, like ParaView's Probe filter"},
  {"gen", cmd_gen, "generate a hybrid mesh with analytic fields (box, shell, fault)"},
  {"resample", cmd_resample, "resample a field into supervoxels with BONO trees, kept in the volume store"},
  {"render", cmd_render, "volume-render a field into images (PNG, EXR, TIFF), through the volume store"},
  {"compare", cmd_compare, "RMSE, PSNR and largest difference between two images, and a difference image"},
  {"export", cmd_export, "write a field as one OpenVDB grid (.vdb) for Blender, Houdini, ParaView"},
  {"store", cmd_store, "list, describe, verify and evict what the volume store holds"},
};

int report_failure(void)
{
  fprintf(stderr, "supervox: error: %s\n", sv_last_error());
  return 1;
}

static void usage(FILE *out)
{
  fprintf(out, "usage: supervox COMMAND [options]   (supervox COMMAND --help for each)\n\ncommands:\n");
  for (size_t i = 0; i < sizeof subcommands / sizeof subcommands[0]; ++i)
    fprintf(out, "  %-8s %s\n", subcommands[i].name, subcommands[i].summary);
  fprintf(out, "\nsupervox %s, a parallel volume-data server for unstructured meshes.\n", SV_VERSION);
}

int main(int argc, char **argv)
{
  if (argc < 2) {
    usage(stderr);
    return 2;
  }
  if (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h") || !strcmp(argv[1], "help")) {
    if (argc > 2 && strcmp(argv[1], "help") == 0)
      for (size_t i = 0; i < sizeof subcommands / sizeof subcommands[0]; ++i)
        if (!strcmp(argv[2], subcommands[i].name)) {
          char *a[] = {argv[2], "--help", NULL};
          return subcommands[i].run(2, a);
        }
    usage(stdout);
    return 0;
  }
  if (!strcmp(argv[1], "--version")) {
    printf("supervox %s\n", SV_VERSION);
    return 0;
  }
  sv_progress_enable(isatty(STDERR_FILENO));
  sv_log_set_level(SV_LOG_WARN);
  for (size_t i = 0; i < sizeof subcommands / sizeof subcommands[0]; ++i)
    if (!strcmp(argv[1], subcommands[i].name))
      return subcommands[i].run(argc - 1, argv + 1);
  fprintf(stderr, "supervox: unknown command '%s'\n\n", argv[1]);
  usage(stderr);
  return 2;
}
