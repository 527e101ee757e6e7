/* VTK's structured grids (ImageData, StructuredGrid) as supervox meshes: the points of an image
 * from its origin, spacing and direction, and a hexahedron for each cell of an extent, in VTK's
 * order (i fastest, then j, then k) and with VTK's corner order, so cell data keeps its place. */
#pragma once

#include "supervox/mesh.h"

/* "x0 x1 y0 y1 z0 z1" into ext; SV_ERR_FORMAT naming file and what for anything else, an
 * extent of no 3D cells (a side of one point: 2D or 1D data) or one too large. */
sv_status sv_structured_extent(const char *text, const char *file, const char *what, int64_t ext[6]);
/* The points and cells an extent has. */
int64_t sv_structured_points(const int64_t ext[6]);
int64_t sv_structured_cells(const int64_t ext[6]);
/* m's points: point (i, j, k) of ext at origin + direction (row-major 3x3) * (i sx, j sy, k sz). */
sv_status sv_structured_image_points(const int64_t ext[6], const double origin[3], const double spacing[3],
                                     const double direction[9], sv_mesh *m);
/* m's cells as VTK arrays (offsets with a leading 0, connectivity, VTK_HEXAHEDRON types), for
 * sv_vtk_cells_convert. mirrored: the grid's axes are left-handed in space (an image whose
 * direction and spacing reflect), so each cell's corners are taken mirrored in i, right-handed. */
sv_status sv_structured_hexahedra(const int64_t ext[6], int mirrored, sv_mesh *m);
/* 1 when an image of this direction and spacing has left-handed axes (det < 0). */
int sv_structured_image_mirrored(const double spacing[3], const double direction[9]);
/* 1 when a structured grid's points (3 a point, i fastest) have left-handed index axes at its
 * first cell (the grid's handedness, as a whole: a grid folding over itself stays inverted). */
int sv_structured_grid_mirrored(const int64_t ext[6], const double *points);
