/* supervox: one command, many subcommands. */
#include "cli.h"
#include "cli_mpi.h"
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
  int parallel; /* runs on every rank under mpirun; else on rank 0 alone */
} subcommand;

static const subcommand subcommands[] = {
  {"info", cmd_info, "describe a mesh: points, cells by type, arrays, bounds, time steps, quality", 0},
  {"probe", cmd_probe, "interpolate a field at points, like ParaView's Probe filter", 0},
  {"gen", cmd_gen, "generate a hybrid mesh with analytic fields (box, shell, fault)", 0},
  {"partition", cmd_partition, "cut a mesh into pieces with overlap (METIS) for MPI runs, as a .pvtu", 0},
  {"resample", cmd_resample, "resample a field into supervoxels with BONO trees, kept in the volume store", 0},
  {"render", cmd_render, "volume-render a field into images (PNG, EXR, TIFF), through the volume store", 1},
  {"surface", cmd_surface, "isosurfaces, slices and boundaries from the cells as geometry (.vtp, .ply, .glb)", 1},
  {"serve", cmd_serve, "keep volumes resident and render them on request over HTTP, across MPI ranks", 1},
  {"colormaps", cmd_colormaps, "list the colour maps --colormap takes, ParaView's presets among them", 0},
  {"compare", cmd_compare, "RMSE, PSNR and largest difference between two images, and a difference image", 0},
  {"export", cmd_export, "write a field as one OpenVDB grid (.vdb) for Blender, Houdini, ParaView", 0},
  {"store", cmd_store, "list, describe, verify and evict what the volume store holds", 0},
};

int report_failure(void)
{
  /* under MPI rank 0 reports what the ranks agreed on ("rank R: ..."); a rank prints its own
   * failure only when it was not agreed on */
  const char *m = sv_last_error();
  if (cli_mpi_get()->rank == 0 || strncmp(m, "rank ", 5) != 0)
    fprintf(stderr, "supervox: error: %s\n", m);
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
    if (!strcmp(argv[1], subcommands[i].name)) {
      cli_mpi_start(&argc, &argv);
      const cli_mpi *mpi = cli_mpi_get();
      if (mpi->rank > 0) { /* rank 0 speaks for the job; the others' failures reach it */
        sv_progress_enable(0);
        sv_log_set_level(SV_LOG_ERROR);
      }
      int status = 0;
      if (subcommands[i].parallel || mpi->rank == 0)
        status = subcommands[i].run(argc - 1, argv + 1);
      if (mpi->active && !subcommands[i].parallel) /* the others wait for rank 0, and share its status */
        MPI_Bcast(&status, 1, MPI_INT, 0, mpi->comm);
      cli_mpi_stop();
      return status;
    }
  const char *names[sizeof subcommands / sizeof subcommands[0]];
  for (size_t i = 0; i < sizeof subcommands / sizeof subcommands[0]; ++i)
    names[i] = subcommands[i].name;
  const char *near = sv_closest_name(argv[1], names, (int)(sizeof names / sizeof names[0]));
  if (near) {
    fprintf(stderr, "supervox: unknown command '%s'; did you mean '%s'? (supervox --help lists them)\n", argv[1], near);
    return 2;
  }
  fprintf(stderr, "supervox: unknown command '%s'\n\n", argv[1]);
  usage(stderr);
  return 2;
}
