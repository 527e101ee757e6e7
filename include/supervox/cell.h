/* supervox: shape functions, interpolation and point location in one linear cell.
 *
 * Parametric coordinates follow VTK: tetra r,s,t >= 0 with r+s+t <= 1; hexahedron [0,1]^3;
 * wedge r,s >= 0, r+s <= 1, t in [0,1] (triangle 0,1,2 at t=0); pyramid [0,1]^3 with the
 * quad 0..3 at t=0 and the apex 4 at t=1. The shape functions are VTK's, so values and
 * weights agree with VTK's interpolation, and a field that is linear in x, y, z is reproduced
 * exactly (to rounding) by every cell type, warped hexahedra included.
 *
 * Cell corner coordinates are passed relative to a local origin (the caller subtracts the
 * first corner or a block origin) so that UTM-sized coordinates keep their precision.
 */
#pragma once

#include "supervox/mesh.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SV_CELL_MAX_NODES 8

/* Shape function values w[0..n) at parametric point pc. */
SV_API void sv_cell_shape(int type, const double pc[3], double w[SV_CELL_MAX_NODES]);
/* Derivatives: d[k*n + i] = dN_i / d pc_k, k = 0..2 (n = node count). */
SV_API void sv_cell_shape_derivs(int type, const double pc[3], double d[3 * SV_CELL_MAX_NODES]);
/* Parametric coordinates of node i, and of the cell centre. */
SV_API void sv_cell_node_pcoords(int type, int node, double pc[3]);
SV_API void sv_cell_center_pcoords(int type, double pc[3]);

/* Distance outside the parametric domain (0 inside, positive outside). */
SV_API double sv_cell_pcoords_outside(int type, const double pc[3]);

/* Maps pc to space: x = sum_i N_i(pc) X_i. */
SV_API void sv_cell_map(int type, const double (*X)[3], const double pc[3], double x[3]);

typedef enum sv_locate_result {
  SV_CELL_OUTSIDE = 0,  /* p is not in the cell */
  SV_CELL_INSIDE = 1,   /* p is in the cell (within tolerance); pc and weights are set */
  SV_CELL_DEGENERATE = 2 /* the cell has (nearly) no volume; nothing is set */
} sv_locate_result;

/* Finds pc with x(pc) = p by Newton iteration on the isoparametric map (damped, from the
 * centre), falling back to a search through the cell's tetrahedral decomposition for warped,
 * near-degenerate and inverted cells. tol is the parametric tolerance for "inside" (1e-9 is a
 * good default). On SV_CELL_INSIDE, pc (and w when not NULL) are set; pc may lie up to tol
 * outside the domain (it is not clamped, so linear fields stay exact there too). */
SV_API sv_locate_result sv_cell_locate(int type, const double (*X)[3], const double p[3], double tol,
                                       double pc[3], double w[SV_CELL_MAX_NODES]);

/* The same, with Newton started from pc (on entry: a guess, such as the answer for a nearby
 * point; on success: the answer), and stopped once a step moves less than 1e-10 (enough for
 * parametric coordinates kept in single precision). Falls back to the centre and the
 * decomposition like sv_cell_locate, so a bad guess costs time, not correctness. */
SV_API sv_locate_result sv_cell_locate_from(int type, const double (*X)[3], const double p[3], double tol, double pc[3],
                                            double w[SV_CELL_MAX_NODES]);

/* Signed volume with VTK's outward-face convention: faces fanned into triangles from their
 * first node, tetrahedra formed with the cell's vertex centroid. Negative = inverted. */
SV_API double sv_cell_signed_volume(int type, const double (*X)[3]);

/* Faces of a cell type in VTK's order, each listed counter-clockwise seen from outside:
 * returns the face count; face f has nfn[f] (3 or 4) nodes faces[f][0..nfn[f]). */
SV_API int sv_cell_faces(int type, const int (**faces)[4], const int **nfn);

/* Gathers the corner coordinates of cell c of m relative to origin into X. Returns nodes. */
SV_API int sv_mesh_cell_coords(const sv_mesh *m, int64_t c, const double origin[3], double X[SV_CELL_MAX_NODES][3]);

#ifdef __cplusplus
}
#endif
