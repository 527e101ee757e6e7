/* The writers of vtu_write.c into a set of files that appear together (sv_atomic_set): a step
 * of pieces, or a whole series, is renamed into place only once every file of it is written.
 * set NULL: each file committed on its own (what the public sv_*_write functions do). */
#pragma once

#include "supervox/atomic_file.h"
#include "supervox/io.h"

sv_status vtu_write_into(const sv_mesh *m, const char *path, sv_vtu_encoding enc, sv_atomic_set *set);
sv_status pvd_write_into(const char *path, int nsteps, const double *times, const char *const *files,
                         sv_atomic_set *set);
sv_status pvtu_pieces_into(const char *path, const char *data_dir, const char *data_rel, const char *stem,
                           const sv_mesh *const *pieces, int npieces, int ghost_level, sv_vtu_encoding enc,
                           sv_atomic_set *set);
