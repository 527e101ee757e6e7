/* supervox: mesh quality, as `supervox info` reports it.
 *
 * Volumes follow VTK's outward-face convention (sv_cell_signed_volume): a cell is inverted
 * when its signed volume is negative, zero-volume when |V| <= 1e-12 h^3 (h its largest extent).
 * A cell is warped when one of its quadrilateral faces bends by more than warp_tol degrees:
 * the angle between the normals of the two triangles either diagonal cuts it into. Duplicate
 * points are points with exactly the coordinates of another point. Faces are matched by their
 * point ids: a boundary face belongs to one cell, a non-manifold face to more than two.
 */
#pragma once

#include "supervox/mesh.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Index 0..3 = tetra, pyramid, wedge, hexahedron. */
typedef struct sv_mesh_quality {
  int64_t cells[4];
  int64_t inverted[4];
  int64_t zero_volume[4];
  int64_t warped[4];
  double warp_tolerance_deg;
  double max_warp_deg;
  double volume;            /* sum of |V| */
  double min_volume, max_volume; /* signed, over all cells */
  int64_t duplicate_points;
  int64_t unused_points;
  int64_t faces;            /* distinct faces */
  int64_t boundary_faces;
  int64_t nonmanifold_faces;
  int64_t hidden_cells;     /* vtkGhostType & 32 */
  int64_t ghost_cells;      /* vtkGhostType & 1 */
} sv_mesh_quality;

/* Index of a cell type in sv_mesh_quality's arrays (-1 for others). */
SV_API int sv_quality_type_index(int cell_type);

/* Computes everything above (OpenMP). Not collective. */
SV_API sv_status sv_mesh_quality_compute(const sv_mesh *m, double warp_tol_deg, sv_mesh_quality *q);

#ifdef __cplusplus
}
#endif
