/* supervox: gradients, on the mesh and in the supervoxels.
 *
 * Vertex gradients come from the cells' own shape functions: every cell evaluates the gradient
 * of its interpolant at each of its vertices (J^-T times the parametric gradient), and a vertex
 * takes the volume-weighted average over its cells. Linear fields get their exact gradient.
 * Accumulating into shared vertices from many threads races; multi-coloring removes the race:
 * the cells are cut into chunks of consecutive cells (for memory locality), chunks are colored
 * so that two chunks of one color share no vertex, and each color is one race-free parallel
 * loop over its chunks (each chunk done by one thread, in cell order). The sums then come out
 * in the same order whatever the thread count (bitwise reproducible). Atomics
 * and per-thread buffers are kept for comparison (tools/bench/bench_gradient.c); their sums
 * depend on the thread count in the last bits.
 */
#pragma once

#include "supervox/mesh.h"
#include "supervox/resample.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Chunks grouped by color: color k is chunks[start[k] .. start[k+1]), ascending; chunk q is
 * the cells [q * chunk, (q + 1) * chunk). */
typedef struct sv_coloring {
  int ncolors;
  int64_t *start;
  int64_t *chunks;
  int64_t nchunks;
  int chunk;        /* cells per chunk */
  int max_degree;   /* the most chunks any vertex touches: a lower bound on the colors needed */
} sv_coloring;

/* Greedy coloring in chunk order (each chunk takes the smallest color no earlier chunk it
 * shares a vertex with has). Computed once per mesh; not collective. */
SV_API sv_status sv_coloring_create(const sv_mesh *m, sv_coloring **out);
SV_API void sv_coloring_destroy(sv_coloring **c);
/* 1 if no two chunks of one color share a vertex. */
SV_API int sv_coloring_valid(const sv_mesh *m, const sv_coloring *c);

typedef enum sv_gradient_method {
  SV_GRADIENT_COLORING = 0,       /* race-free by colors (needs a coloring) */
  SV_GRADIENT_ATOMIC = 1,         /* every accumulation an atomic add */
  SV_GRADIENT_THREAD_BUFFERS = 2  /* one accumulation array per thread, summed after */
} sv_gradient_method;

/* Gradients of component comp of point array a (-1: of the magnitude at the vertices, the
 * value itself for scalars) at every point into grad (3 per point, world units); points no
 * usable cell touches get NaN. coloring may be NULL for the other methods. A vertex where a
 * degenerate cell's map is singular (a collapsed edge) takes the gradient just inside. */
SV_API sv_status sv_vertex_gradients(const sv_mesh *m, const sv_array *a, int comp, sv_gradient_method method,
                                     const sv_coloring *coloring, double *grad);

/* Voxel gradients for shading, into v->gradients (3 floats per sample, NaN where inactive):
 * from vertex gradients interpolated with the map's shape functions, or by central
 * differences of the samples (one-sided at the domain's edge; across supervoxel boundaries
 * through the neighbour's samples when the layout is one lattice). */
SV_API sv_status sv_volume_gradients_interpolated(sv_volume *v, const sv_resample_map *map, const sv_mesh *m,
                                                  const double *vertex_grad);
SV_API sv_status sv_volume_gradients_central(sv_volume *v);
/* Room for 3 gradient floats per sample of every block (replacing any), uninitialized. */
SV_API sv_status sv_volume_alloc_gradients(sv_volume *v);

/* Which sample gradients are the more accurate here (docs/benchmarks.md): central
 * differences once the mesh's cells are no larger than 1.5 sample spacings (the samples then
 * resolve the field better than the mesh's first-order vertex gradients), interpolated vertex
 * gradients for coarser meshes. Returns 1 for central differences. */
SV_API int sv_gradient_prefer_central(const sv_mesh *m, const sv_layout *l);

#ifdef __cplusplus
}
#endif
