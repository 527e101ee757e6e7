/* supervox: branch-on-need octrees (BONO, Wilhelms & Van Gelder 1992) over supervoxels.
 *
 * The tree covers a supervoxel's cells: cell (i, j, k) spans samples i..i+1, j..j+1, k..k+1.
 * A node at level l covers the aligned 2^l-cube of cells at its origin, cut to the grid; its
 * children are the octants that meet the grid, so grids that are not powers of two make no
 * empty nodes. Nodes of `leaf` cells or fewer per axis are leaves (bricks). Each node keeps
 * the min and max of the active samples at its cells' corners and how many samples it owns
 * (a sample belongs to the node holding it in its half-open range, the grid's last samples to
 * the last nodes), so counts add up without double counting. After the build, nodes whose
 * samples are all active and vary by at most `tol` (homogeneous) and nodes without active
 * samples (empty) become leaves: the renderer takes one long step through them.
 *
 * Queries need an opacity table (max and min opacity of a transfer function over any value
 * interval in constant time): a node is transparent when the max over [vmin, vmax] is 0.
 */
#pragma once

#include "supervox/status.h"

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ---- opacity over value intervals ---- */

typedef struct sv_opacity_table {
  double vmin, vmax;  /* the values the bins cover; values beyond take the end bins */
  int nbins;
  int levels;
  float *max;         /* levels x nbins sparse table: max over bins [i, i + 2^l) */
  float *min;
} sv_opacity_table;

/* From a piecewise-linear opacity function (n points, values ascending; constant beyond the
 * ends), binned over [vmin, vmax] (the data's range). A bin holds the function's exact max and
 * min over its interval. SV_ERR_ARG for unsorted or non-finite points, nbins outside [1, 2^20]. */
SV_API sv_status sv_opacity_table_create(const double *values, const double *opacity, int n, double vmin, double vmax,
                                         int nbins, sv_opacity_table **out);
SV_API void sv_opacity_table_destroy(sv_opacity_table **t);
/* Max (min) opacity over [lo, hi], conservatively: over the bins covering it. O(1). */
SV_API float sv_opacity_max(const sv_opacity_table *t, double lo, double hi);
SV_API float sv_opacity_min(const sv_opacity_table *t, double lo, double hi);

/* ---- the tree ---- */

enum {
  SV_BONO_EMPTY = 1,        /* no active sample */
  SV_BONO_HOMOGENEOUS = 2,  /* all samples active, vmax - vmin <= tol */
  SV_BONO_FULL = 4          /* all samples active */
};

typedef struct sv_bono_node {
  int32_t lo[3], hi[3];   /* cell range [lo, hi) */
  float vmin, vmax;       /* over active samples at its cells' corners (NaN when empty) */
  int32_t first_child;    /* children are first_child .. first_child + nchildren - 1; -1 for a leaf */
  uint8_t nchildren;
  uint8_t flags;
  uint8_t level;
  uint8_t pad;
  int64_t owned_active;   /* active samples this node owns (see above) */
} sv_bono_node;

typedef struct sv_bono {
  int32_t dims[3];        /* samples of the supervoxel */
  int32_t leaf;           /* leaf size in cells per axis (a power of two) */
  float tol;
  int32_t nnodes;
  sv_bono_node *nodes;    /* nodes[0] is the root */
} sv_bono;

/* Builds the tree over samples (x fastest, NaN = inactive). leaf: a power of two in [2, 64]. */
SV_API sv_status sv_bono_build(const float *values, const int32_t dims[3], int leaf, float tol, sv_bono **out);
SV_API void sv_bono_destroy(sv_bono **t);

/* Where a ray stands: the deepest node to descend to at continuous cell coordinates x (in
 * [0, dims - 1]), stopping early at a node that is empty, transparent under t (when t is not
 * NULL) or homogeneous. The renderer steps to that node's exit. Returns the node's index. */
SV_API int32_t sv_bono_find(const sv_bono *tree, const double x[3], const sv_opacity_table *t);
/* 1 if nothing in node n can be seen under t. */
SV_API int sv_bono_transparent(const sv_bono *tree, int32_t n, const sv_opacity_table *t);

/* Active samples whose value has a non-zero opacity under t, each counted once: what load
 * repartition balances. Uses the tree to skip transparent and fully opaque nodes. */
SV_API int64_t sv_bono_rendered_samples(const sv_bono *tree, const float *values, const sv_opacity_table *t);

/* A compact binary form (little-endian, with a CRC-32), and back. Reading checks everything
 * and answers SV_ERR_CORRUPT, naming `name`, for anything inconsistent. buf is malloc'ed. */
SV_API sv_status sv_bono_serialize(const sv_bono *tree, void **buf, size_t *size);
SV_API sv_status sv_bono_deserialize(const void *buf, size_t size, const char *name, sv_bono **out);

#ifdef __cplusplus
}
#endif
