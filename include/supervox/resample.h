/* supervox: resampling an unstructured mesh into supervoxels.
 *
 * Two steps, so that time steps and fields after the first cost a sparse gather only:
 *
 *  1. sv_resample_map_build: for every sample of every supervoxel, the cell that holds it and
 *     its parametric coordinates there. Cell-driven: each cell visits only the samples its
 *     bounding box covers, in its own frame (first corner at 0), tetrahedra by their affine
 *     barycentric coordinates, other cells by Newton's method warm-started from the previous
 *     sample. Samples outside every cell stay inactive (a shell's hole, a mesh's gaps); hidden
 *     ghost cells and duplicate ghost cells (owned by another piece) are not used; cells with
 *     no volume are skipped and counted. Where a sample lies on a face shared by two cells the
 *     first cell by index wins, so the map does not depend on the thread count.
 *  2. sv_resample: the values of one field (point data through the cell's shape functions,
 *     cell data as the cell's value; a vector's magnitude or one component) at every active
 *     sample. A sample whose inputs are NaN or Inf becomes inactive and is counted.
 *
 * Both take the supervoxels to fill (a rank's own, in the MPI case); both run with OpenMP over
 * supervoxels and are not collective.
 */
#pragma once

#include "supervox/layout.h"
#include "supervox/mesh.h"
#include "supervox/volume.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct sv_resample_stats {
  int64_t cells_used;        /* cells whose box holds at least one sample of a supervoxel */
  int64_t cells_degenerate;  /* skipped: (nearly) no volume */
  int64_t cells_inverted;    /* used, with negative volume by VTK's convention */
  int64_t cells_ghost;       /* skipped: hidden, or duplicates owned by another piece */
  int64_t samples;           /* in the supervoxels filled */
  int64_t active;            /* samples inside a cell */
  int64_t tests;             /* sample-in-cell tests made */
  int64_t newton;            /* of which refined by Newton's method (cells that are not affine) */
  double seconds_bin, seconds_locate;
} sv_resample_stats;

typedef struct sv_resample_map sv_resample_map;

/* Maps the supervoxels listed in `which` (n of them; NULL for all) of layout l (the map keeps a
 * reference to it) to cells of m. */
SV_API sv_status sv_resample_map_build(const sv_mesh *m, const sv_layout *l, const int *which, int n,
                                       sv_resample_map **out);
SV_API void sv_resample_map_destroy(sv_resample_map **map);
SV_API const sv_resample_stats *sv_resample_map_stats(const sv_resample_map *map);
/* The blocks the map holds, and sample s of block b: its cell (-1 if inactive) and its
 * parametric coordinates. */
SV_API int sv_resample_map_blocks(const sv_resample_map *map);
SV_API int sv_resample_map_supervoxel(const sv_resample_map *map, int b);
SV_API int64_t sv_resample_map_cell(const sv_resample_map *map, int b, int64_t s, float pc[3]);
/* Bytes the map holds (a 32-bit cell index and three float parametric coordinates per sample). */
SV_API size_t sv_resample_map_bytes(const sv_resample_map *map);

/* Resamples field f of m (the mesh the map was built on, at any time step) into a new volume. */
SV_API sv_status sv_resample(const sv_resample_map *map, const sv_mesh *m, const sv_field *f, sv_volume **out);

/* sv_resample_map_build and sv_resample of the first field in one pass: each block is gathered
 * right after it is mapped, while its map is in cache. The same map and values, bit for bit,
 * as the two calls; a field that is missing or wrong fails before any work. */
SV_API sv_status sv_resample_first(const sv_mesh *m, const sv_layout *l, const int *which, int n, const sv_field *f,
                                   sv_resample_map **map, sv_volume **out);
#ifdef __cplusplus
}
#endif
