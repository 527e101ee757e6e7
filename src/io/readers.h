/* The file readers behind sv_dataset (one function per format). */
#pragma once

#include "supervox/io.h"

#include "core/bytes.h"

/* VTK XML UnstructuredGrid (all Pieces of the file merged). */
sv_status sv_read_vtu(const sv_bytes *src, const sv_read_options *o, sv_mesh **out);
/* Legacy VTK UNSTRUCTURED_GRID. */
sv_status sv_read_legacy(const sv_bytes *src, const sv_read_options *o, sv_mesh **out);

/* Exodus II through libexodusii (a file on disk: it opens it itself). Step 0 when the file has
 * no time steps. */
sv_status sv_read_exodus(const char *path, int step, const sv_read_options *o, sv_mesh **out);
/* The file's time steps (at least 1; times malloc'ed, 0 for a file without any). */
sv_status sv_exodus_times(const char *path, int *nsteps, double **times);
/* 1 if these first bytes are a netCDF file's (Exodus II is netCDF). */
int sv_is_exodus_header(const unsigned char *head, size_t n);

/* 1 if name is among the arrays o asks for (always for ghost and global-id arrays). */
int sv_read_wants_array(const sv_read_options *o, const char *name);

/* The names of the arrays a file declares, to tell a caller which exist when a requested one
 * does not. */
typedef struct sv_name_list {
  char **names;
  int n;
} sv_name_list;
sv_status sv_name_list_add(sv_name_list *l, const char *name);
void sv_name_list_free(sv_name_list *l);
/* SV_ERR_NOT_FOUND naming the file and the arrays it has if o asks for an array not in l. */
sv_status sv_read_check_requested(const sv_read_options *o, const sv_name_list *l, const char *file);

/* After a reader filled m (VTK cell type ids in m->cell_types), this converts the cells,
 * extracts ghost and global ids, reads TimeValue and validates everything. */
sv_status sv_read_finish_mesh(sv_mesh *m, const char *global_ids_name, const char *file);
