/* supervox: the hybrid unstructured mesh.
 *
 * One sv_mesh is one piece of a dataset at one time step: points in double precision, linear
 * volume cells (tetra, pyramid, wedge, hexahedron, in VTK's node order, mixed freely) stored as
 * VTK 9 does (offsets + connectivity), and any number of point and cell arrays of 1 to 9
 * components in the file's own scalar type. Ghost information follows VTK: a `vtkGhostType`
 * cell array (bit 1 = duplicate cell owned by another piece, bit 32 = hidden cell that must not
 * be drawn) and global point ids when the piece is one of many.
 *
 * The struct is open for reading; modify it only through these functions. Coordinates are
 * kept as read: stages that need local precision (UTM offsets of 1e6 m) subtract an origin
 * themselves (sv_mesh_origin).
 */
#pragma once

#include "supervox/status.h"

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Cell types, numbered as VTK numbers them. */
typedef enum sv_cell_type {
  SV_TETRA = 10,
  SV_HEXAHEDRON = 12,
  SV_WEDGE = 13,
  SV_PYRAMID = 14
} sv_cell_type;

/* Scalar types of arrays, as in VTK XML's `type` attribute. */
typedef enum sv_scalar_type {
  SV_INT8, SV_UINT8, SV_INT16, SV_UINT16, SV_INT32, SV_UINT32, SV_INT64, SV_UINT64,
  SV_FLOAT32, SV_FLOAT64
} sv_scalar_type;

typedef enum sv_assoc { SV_POINT_DATA = 0, SV_CELL_DATA = 1 } sv_assoc;

/* vtkGhostType bits (vtkDataSetAttributes::CellGhostTypes / PointGhostTypes). */
enum {
  SV_GHOST_DUPLICATE_CELL = 1,
  SV_GHOST_HIDDEN_CELL = 32,
  SV_GHOST_DUPLICATE_POINT = 1,
  SV_GHOST_HIDDEN_POINT = 2
};

#define SV_MAX_COMPONENTS 9

typedef struct sv_array {
  char *name;
  sv_assoc assoc;
  sv_scalar_type type;
  int ncomp;          /* 1..SV_MAX_COMPONENTS */
  int64_t ntuples;    /* points or cells of the mesh */
  void *data;         /* ntuples * ncomp values, components interleaved */
} sv_array;

/* What a reader left out, so a caller can report it. */
typedef struct sv_mesh_skipped {
  int64_t lower_dimensional; /* vertices, lines, triangles, quads, ... */
  int64_t polyhedra;         /* VTK_POLYHEDRON */
  int64_t quadratic;         /* read by their corners (not skipped, counted) */
  int64_t ghost_duplicates;  /* duplicate ghost cells dropped when pieces were merged */
} sv_mesh_skipped;

typedef struct sv_mesh {
  int64_t npoints;
  double *points;            /* 3 * npoints */
  int64_t ncells;
  uint8_t *cell_types;       /* sv_cell_type per cell */
  int64_t *cell_offsets;     /* ncells + 1; cell c uses cell_conn[cell_offsets[c] .. [c+1]) */
  int64_t *cell_conn;
  int narrays;
  sv_array **arrays;         /* each array is its own allocation: pointers stay valid */
  int64_t *global_point_ids; /* NULL, or one per point when this piece is one of many */
  double time;               /* time value of this step (0 if the file gives none) */
  int has_time;
  int piece;                 /* this piece's index in its dataset, and the piece count */
  int npieces;
  sv_mesh_skipped skipped;
} sv_mesh;

/* Number of nodes of a linear cell type (0 for anything else). */
SV_API int sv_cell_nodes(int type);
/* "tetra", "pyramid", "wedge", "hexahedron" (VTK's names), or NULL. */
SV_API const char *sv_cell_type_name(int type);

/* Bytes per value of a scalar type, and its VTK XML name ("Float32"). */
SV_API size_t sv_scalar_size(sv_scalar_type t);
SV_API const char *sv_scalar_name(sv_scalar_type t);
/* Parses a VTK XML type name; SV_ERR_UNSUPPORTED for String, Bit and unknown names. */
SV_API sv_status sv_scalar_parse(const char *name, sv_scalar_type *out);

/* An empty mesh. Destroy accepts NULL and nulls the handle. */
SV_API sv_status sv_mesh_create(sv_mesh **out);
SV_API void sv_mesh_destroy(sv_mesh **mesh);

/* Allocates points (uninitialized) and cells (types, offsets, connectivity of nconn ids). */
SV_API sv_status sv_mesh_alloc_points(sv_mesh *m, int64_t npoints);
SV_API sv_status sv_mesh_alloc_cells(sv_mesh *m, int64_t ncells, int64_t nconn);

/* Adds an array of ntuples = npoints or ncells, zero-filled; *out (if out is not NULL) stays
 * valid until the array is removed or the mesh destroyed. A name already used in that
 * association is SV_ERR_ARG. */
SV_API sv_status sv_mesh_add_array(sv_mesh *m, const char *name, sv_assoc assoc, sv_scalar_type type,
                                   int ncomp, sv_array **out);
/* Takes ownership of data (malloc'ed, ntuples*ncomp values of type) on success. */
SV_API sv_status sv_mesh_adopt_array(sv_mesh *m, const char *name, sv_assoc assoc, sv_scalar_type type,
                                     int ncomp, void *data);
/* Finds an array by name in an association (or in either when assoc < 0); NULL if absent. */
SV_API sv_array *sv_mesh_find_array(const sv_mesh *m, const char *name, int assoc);
SV_API sv_status sv_mesh_get_array(const sv_mesh *m, const char *name, int assoc, sv_array **out);
SV_API void sv_mesh_remove_array(sv_mesh *m, const char *name, sv_assoc assoc);

/* The vtkGhostType cell array as bytes, or NULL when the mesh has none. */
SV_API const uint8_t *sv_mesh_cell_ghosts(const sv_mesh *m);
/* 1 if cell c is to be drawn and probed (not hidden). */
SV_API int sv_mesh_cell_visible(const sv_mesh *m, int64_t c);

/* Value of component comp of tuple i as a double. */
SV_API double sv_array_get(const sv_array *a, int64_t i, int comp);
/* Range of a component (comp < 0: of the magnitude); NaN and Inf are left out and counted. */
SV_API void sv_array_range(const sv_array *a, int comp, double *lo, double *hi, int64_t *nonfinite);

/* Checks what every later stage relies on: cell types known, offsets increasing with the right
 * node counts, ids in [0, npoints), array sizes. `name` goes into messages. */
SV_API sv_status sv_mesh_validate(const sv_mesh *m, const char *name);

/* Axis-aligned bounds [xmin, xmax, ymin, ymax, zmin, zmax] of the points cells use (all points
 * when there are no cells). An empty mesh gives an inverted box (min > max). */
SV_API void sv_mesh_bounds(const sv_mesh *m, double bounds[6]);
/* The centre of the bounds: an origin to subtract for precision in single-precision stages. */
SV_API void sv_mesh_origin(const sv_mesh *m, double origin[3]);

/* Merges pieces into one mesh (*out, new). Arrays present in every piece with the same type
 * and components are kept; others are dropped with a warning. When every piece has global
 * point ids, points with the same id become one point (their coordinates must agree). With
 * drop_duplicate_ghosts, cells marked SV_GHOST_DUPLICATE_CELL are left out: when all pieces
 * of a dataset are merged each of them is owned, unmarked, by another piece. */
SV_API sv_status sv_mesh_merge(const sv_mesh *const *pieces, int npieces, int drop_duplicate_ghosts,
                               const char *name, sv_mesh **out);

/* Removes cells for which keep[c] == 0, and points no remaining cell uses; arrays follow. */
SV_API sv_status sv_mesh_extract_cells(sv_mesh *m, const uint8_t *keep);

/* Bytes held by the points, cells and arrays (the "raw size" memory is measured against). */
SV_API size_t sv_mesh_bytes(const sv_mesh *m);

#ifdef __cplusplus
}
#endif
