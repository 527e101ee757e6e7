/* supervox partition: a mesh cut into pieces with one layer of overlapping cells and global
 * point ids, written as a .pvtu, as GeoFEM's partitioner prepared its runs: afterwards each MPI
 * rank reads only its own pieces from disk. */
#include "cli.h"
#include "supervox/source_options.h"
#include "commands.h"
#include "outputs.h"

#include "supervox/io.h"
#include "supervox/log.h"
#include "supervox/partition.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static int usage_error(const char *what)
{
  fprintf(stderr, "supervox partition: %s\n", what);
  return 2;
}

/* OUT.pvtu: the folder OUT beside it for the pieces, and its name relative to the .pvtu. */
static int piece_folder(const char *out, char *dir, size_t cap, const char **leaf)
{
  const size_t n = strlen(out);
  if (n < 6 || strcmp(out + n - 5, ".pvtu") || n - 5 >= cap)
    return 0;
  memcpy(dir, out, n - 5);
  dir[n - 5] = '\0';
  const char *slash = strrchr(dir, '/');
  *leaf = slash ? slash + 1 : dir;
  return **leaf != '\0';
}

int cmd_partition(int argc, char **argv)
{
  const char *out = NULL, *method = "metis", *encoding = "raw";
  int pieces = 0, overlap = 1, step = 0, outside = 0;
  sv_option opts[] = {
    {"pieces", 'p', SV_OPTION_INT, &pieces, NULL, "P", "pieces to cut the mesh into (required), one per MPI rank or more", 2, 65536},
    {"method", 'm', SV_OPTION_STRING, &method, "metis", "HOW", "metis (METIS's vertex-based partition) or rcb (coordinate bisection of cell centres)", 1, 0},
    {"overlap", 0, SV_OPTION_INT, &overlap, "1", "L", "layers (0 or 1) of overlapping cells around each piece, flagged as duplicate ghosts", 0, 1},
    {"step", 't', SV_OPTION_INT, &step, "0", "N", "time step of a .pvd series", 0, 1e9},
    {"encoding", 'e', SV_OPTION_STRING, &encoding, "raw", "ENC", "raw (appended binary), zlib, or ascii", 1, 0},
    {"output", 'o', SV_OPTION_STRING, &out, NULL, "OUT", "output .vtu pieces in a folder beside OUT.pvtu (required)", 1, 0},
    SV_OUTSIDE_PIECES_OPTION(outside),
    {0},
  };
  const cli_command cmd = {"partition", "FILE -o OUT.pvtu --pieces P [options]",
                           "Cut a mesh into pieces for MPI runs: each piece holds its cells, one layer of the cells "
                           "around them (vtkGhostType duplicate), global point ids and vtkOriginalCellIds.",
                           "mpirun -np P supervox render OUT.pvtu ... then has each rank read its own pieces. Every "
                           "point and cell array of the step is kept.",
                           opts, 1, 1};
  char **pos;
  int npos;
  int r = cli_parse(&cmd, argc, argv, &pos, &npos);
  if (r != 0)
    return r > 0 ? 0 : 2;
  if (!out || pieces < 2)
    return usage_error("-o OUT.pvtu and --pieces P are required (see --help)");
  char dir[4096];
  const char *leaf = NULL;
  if (!piece_folder(out, dir, sizeof dir, &leaf))
    return usage_error("the output must be a .pvtu file");
  sv_partition_method how;
  if (!strcmp(method, "metis"))
    how = SV_PARTITION_METIS;
  else if (!strcmp(method, "rcb"))
    how = SV_PARTITION_RCB;
  else
    return usage_error("--method must be metis or rcb");
  sv_vtu_encoding enc;
  if (!parse_encoding("partition", encoding, &enc))
    return 2;

  /* the .pvtu and its pieces (DIR/LEAF_p.vtu), none over the input */
  cli_inputs in = {0};
  cli_inputs_add_dataset(&in, pos[0], &(sv_read_options){.allow_outside_pieces = outside});
  sv_status cst = cli_output_check(&in, out);
  for (int p = 0; cst == SV_OK && access(dir, F_OK) == 0 && p < pieces; ++p) { /* a new folder holds no input */
    char piece[4200];
    cst = snprintf(piece, sizeof piece, "%s/%s_%d.vtu", dir, leaf, p) < (int)sizeof piece
              ? cli_output_check(&in, piece)
              : sv_error(SV_ERR_ARG, "%s: output name too long", out);
  }
  cli_inputs_free(&in);
  if (cst != SV_OK)
    return report_failure();

  const double t0 = sv_time_now();
  sv_dataset *ds = NULL;
  sv_mesh *m = NULL, **parts = NULL;
  int32_t *owner = NULL;
  int status = 0;
  int64_t ghosts = 0;
  sv_read_options ro;
  sv_read_options_init(&ro);
  ro.allow_outside_pieces = outside;
  sv_status st = sv_dataset_open(pos[0], &ro, &ds);
  if (st == SV_OK)
    st = sv_dataset_read(ds, step, &ro, &m);
  if (st == SV_OK && m->ncells < pieces)
    st = sv_error(SV_ERR_ARG, "%s: %lld cells cannot make %d pieces", pos[0], (long long)m->ncells, pieces);
  if (st == SV_OK && !(owner = malloc(sizeof(int32_t) * (size_t)m->ncells)))
    st = sv_error(SV_ERR_NOMEM, "out of memory for cell owners");
  if (st == SV_OK && !(parts = calloc((size_t)pieces, sizeof *parts)))
    st = sv_error(SV_ERR_NOMEM, "out of memory for pieces");
  if (st == SV_OK)
    st = sv_partition_cells(m, pieces, how, owner);
  for (int p = 0; st == SV_OK && p < pieces; ++p) {
    st = sv_partition_piece(m, owner, p, pieces, overlap, &parts[p]);
    const uint8_t *g = st == SV_OK ? sv_mesh_cell_ghosts(parts[p]) : NULL;
    for (int64_t c = 0; g && c < parts[p]->ncells; ++c)
      ghosts += (g[c] & SV_GHOST_DUPLICATE_CELL) != 0;
  }
  if (st == SV_OK && mkdir(dir, 0755) != 0 && errno != EEXIST)
    st = sv_error(SV_ERR_IO, "%s: cannot create directory: %s", dir, strerror(errno));
  if (st == SV_OK)
    st = sv_pvtu_write_pieces(out, dir, leaf, leaf, (const sv_mesh *const *)parts, pieces, overlap, enc);
  if (st != SV_OK)
    status = report_failure();
  else
    fprintf(stderr,
            "supervox partition: wrote %s (%d pieces by %s, %lld cells, %lld overlap cells, %.1f%%) in %.2f s\n", out,
            pieces, sv_partition_method_name(how), (long long)m->ncells, (long long)ghosts,
            100.0 * (double)ghosts / (double)m->ncells, sv_time_now() - t0);
  for (int p = 0; parts && p < pieces; ++p)
    sv_mesh_destroy(&parts[p]);
  free(parts);
  free(owner);
  sv_mesh_destroy(&m);
  sv_dataset_destroy(&ds);
  return status;
}
