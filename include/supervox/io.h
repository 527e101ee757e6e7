/* supervox: reading and writing VTK unstructured grids.
 *
 * Inputs: VTK XML `.vtu` (ascii, inline base64, appended raw or base64; zlib, LZ4 or LZMA
 * compression; UInt32 or UInt64 headers; any integer and float types; either byte order),
 * `.pvtu` (pieces, of which a caller may read any subset), `.pvd` (time series of any of
 * these) and legacy `.vtk` UNSTRUCTURED_GRID (ascii or binary, file versions 2 to 5.1).
 * The format is recognised from the content, not the name.
 *
 * Cells: tetra, pyramid, wedge and hexahedron are read as they are; voxels become hexahedra;
 * quadratic and higher-order volume cells are read by their corners (with a warning);
 * lower-dimensional cells and polyhedra are skipped and counted in mesh->skipped; any other
 * cell type is an error. Every malformed input is an error naming the file, the place (XML
 * line or byte offset, array name) and the reason.
 */
#pragma once

#include "supervox/mesh.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct sv_read_options {
  /* Pieces to read (indices into the dataset's pieces), or NULL for all. */
  const int *pieces;
  int npieces;
  /* Arrays to read by name, or NULL for all. Ghost and global-id arrays are always read. */
  const char *const *arrays;
  int narrays;
  /* A collection's pieces and steps may be absolute paths or lie outside its folder (else such
   * entries are refused when the dataset is opened). */
  int allow_outside_pieces;
} sv_read_options;

SV_API void sv_read_options_init(sv_read_options *o);

/* A dataset: one file, a .pvtu of pieces, or a .pvd series of either. Opening reads only the
 * collection files, not the meshes. Entries of a collection are relative to its folder; one
 * that is an absolute path or climbs out of the folder is refused (SV_ERR_FORMAT) unless
 * o->allow_outside_pieces (o may be NULL), and so is a .pvtu listing a piece twice. */
typedef struct sv_dataset sv_dataset;

SV_API sv_status sv_dataset_open(const char *path, const sv_read_options *o, sv_dataset **out);
SV_API void sv_dataset_destroy(sv_dataset **ds);

/* "vtu", "pvtu", "pvd" or "vtk". */
SV_API const char *sv_dataset_kind(const sv_dataset *ds);
SV_API int sv_dataset_steps(const sv_dataset *ds);
/* Time of a step: the .pvd timestep; 0 for a single file or .pvtu, whose own TimeValue (if
 * any) is the read mesh's `time`. */
SV_API double sv_dataset_time(const sv_dataset *ds, int step);
SV_API int sv_dataset_pieces(const sv_dataset *ds, int step);
SV_API const char *sv_dataset_piece_path(const sv_dataset *ds, int step, int piece);
/* 1 when path names the same file (device and inode, links followed) as the dataset's own file
 * or a piece of any step: an output there would replace an input. */
SV_API int sv_dataset_uses_file(const sv_dataset *ds, const char *path);

/* Reads one step (the pieces o->pieces, or all; o may be NULL) merged into one new mesh.
 * Duplicate ghost cells are dropped only when every piece is read, since each is then owned,
 * unmarked, by another piece; a subset keeps them flagged (they are its overlap). Pieces are
 * read in parallel with OpenMP. Not collective: each MPI rank calls it for its own pieces (see
 * sv_pieces_of_rank). */
SV_API sv_status sv_dataset_read(const sv_dataset *ds, int step, const sv_read_options *o, sv_mesh **out);

/* Shorthand: open, read step 0 (all pieces), close. */
SV_API sv_status sv_mesh_read(const char *path, const sv_read_options *o, sv_mesh **out);

/* Reads one mesh file from memory (a .vtu or legacy .vtk image; fuzzing, in situ). */
SV_API sv_status sv_mesh_read_memory(const void *data, size_t size, const char *name,
                                     const sv_read_options *o, sv_mesh **out);

/* Contiguous block of pieces for rank r of n: [*first, *first + *count). */
SV_API void sv_pieces_of_rank(int npieces, int rank, int nranks, int *first, int *count);

/* Writing: VTK XML UnstructuredGrid with Float64 points, Int64 connectivity and offsets,
 * UInt64 headers, appended raw data, optionally zlib-compressed; or ascii. The write is
 * atomic (temporary file, fsync, rename). */
typedef enum sv_vtu_encoding { SV_VTU_APPENDED = 0, SV_VTU_ZLIB = 1, SV_VTU_ASCII = 2 } sv_vtu_encoding;
SV_API sv_status sv_vtu_write(const sv_mesh *m, const char *path, sv_vtu_encoding enc);

/* A .pvtu naming piece files (relative to the .pvtu's directory) that hold m's arrays. */
SV_API sv_status sv_pvtu_write(const char *path, const sv_mesh *example, int npieces,
                               const char *const *piece_files, int ghost_level);

/* Pieces and their .pvtu: pieces[p] written to data_dir/stem_p.vtu (data_dir must exist), and
 * the .pvtu at path naming them as data_rel/stem_p.vtu (relative to path's directory). They
 * appear together: none is renamed into place before every one is written, so a failure (a
 * full disk) leaves an earlier .pvtu and its pieces as they were. */
SV_API sv_status sv_pvtu_write_pieces(const char *path, const char *data_dir, const char *data_rel, const char *stem,
                                      const sv_mesh *const *pieces, int npieces, int ghost_level, sv_vtu_encoding enc);

/* A .pvd listing files (relative to the .pvd's directory) with their times. */
SV_API sv_status sv_pvd_write(const char *path, int nsteps, const double *times, const char *const *files);

#ifdef __cplusplus
}
#endif
