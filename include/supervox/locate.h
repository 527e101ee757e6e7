/* supervox: finding the cell that holds a point, and probing fields at points.
 *
 * A locator is a bounding-volume hierarchy over the visible cells of one mesh (hidden ghost
 * cells are left out). It is read-only once built: sv_locator_find may be called from many
 * threads at once. Coordinates are taken relative to the mesh's origin inside, so UTM-sized
 * coordinates lose no precision.
 */
#pragma once

#include "supervox/cell.h"
#include "supervox/mesh.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct sv_locator sv_locator;

/* Builds a locator over m (which must outlive it). Not collective. */
SV_API sv_status sv_locator_create(const sv_mesh *m, sv_locator **out);
SV_API void sv_locator_destroy(sv_locator **loc);

/* Statistics of the last build: cells indexed, cells skipped as degenerate-sized boxes. */
SV_API int64_t sv_locator_cells(const sv_locator *loc);

/* The cell holding p (world coordinates), or -1. Where p lies on a face shared by several
 * cells, the first in the hierarchy's order wins (deterministic). pc and w may be NULL. */
SV_API int64_t sv_locator_find(const sv_locator *loc, const double p[3], double pc[3], double w[SV_CELL_MAX_NODES]);

/* Values of array a (all components) at n points (3 doubles each) into values (n * ncomp):
 * point data interpolated with the containing cell's shape functions, cell data copied from
 * the containing cell, NaN outside the mesh. Runs with OpenMP threads. Not collective. */
SV_API sv_status sv_probe(const sv_locator *loc, const sv_array *a, const double *points, int64_t n,
                          double *values, int64_t *outside);

#ifdef __cplusplus
}
#endif
