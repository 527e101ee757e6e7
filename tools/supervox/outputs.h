/* What a command writes, checked against what it reads: no output may replace an input (the
 * same file by device and inode, links followed: `export in.vtu -o in.vtu` would overwrite the
 * mesh), nor anything but a regular file. Checked before the work starts and again at each
 * write. */
#pragma once

#include "supervox/io.h"

typedef struct cli_inputs {
  const char *files[8];      /* plain input files (a control file, a preset, points) */
  int nfiles;
  sv_dataset *datasets[2];   /* owned: the collections and pieces a command reads */
  const char *dataset_paths[2];
  int ndatasets;
} cli_inputs;

/* Adds a file, or a dataset (a mesh, .pvtu, .pvd: every piece of every step); a path that
 * cannot be opened as a dataset is added as a plain file. */
void cli_inputs_add(cli_inputs *in, const char *path);
void cli_inputs_add_dataset(cli_inputs *in, const char *path, const sv_read_options *o);
void cli_inputs_free(cli_inputs *in);
/* SV_OK when out may be written: it is none of the inputs and not a link, device, FIFO or
 * directory; else SV_ERR_ARG or SV_ERR_IO naming both. */
sv_status cli_output_check(const cli_inputs *in, const char *out);
/* The same for one output of a command reading one dataset. */
sv_status cli_output_check_of(const char *input, int allow_outside_pieces, const char *out);
