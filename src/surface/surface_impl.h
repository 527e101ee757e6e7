/* What the surface module's files share (private). */
#pragma once

#include "supervox/mesh.h"
#include "supervox/surface.h"

#include <math.h>
#include <stdlib.h>

/* The ncomp values of node id: a point's (values + ncomp * id), or cell (id - npoints)'s centre,
 * the mean of its corners'. */
static inline void sv_node_mean(const sv_mesh *m, const double *values, int ncomp, int64_t id, double *out)
{
  if (id < m->npoints) {
    for (int j = 0; j < ncomp; ++j)
      out[j] = values[ncomp * id + j];
    return;
  }
  const int64_t c = id - m->npoints, *v = &m->cell_conn[m->cell_offsets[c]];
  const int n = (int)(m->cell_offsets[c + 1] - m->cell_offsets[c]);
  for (int j = 0; j < ncomp; ++j)
    out[j] = 0;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < ncomp; ++j)
      out[j] += values[ncomp * v[k] + j] / n;
}

/* A surface vertex before it has an index: on the segment between nodes a < b (point ids, or
 * npoints + c for cell c's centre) at isovalue iso; a == b when it is that node itself. */
typedef struct vkey {
  int64_t a, b;
  int32_t iso, pad;
} vkey;

static inline int key_eq(const vkey *p, const vkey *q) { return p->a == q->a && p->b == q->b && p->iso == q->iso; }

/* A thread's table of the keys it met last (an edge is shared by the cells around it, which come
 * close together): most repeats get their first index from it, so fewer keys reach the numbering;
 * a key it has forgotten comes again and is merged there. Only later repeats are dropped, so the
 * first appearances, and the vertices' numbers, stay the same. */
enum { SV_RECENT_KEYS = 4096 };
typedef struct recent_key {
  vkey key;
  int64_t index; /* into the thread's keys; -1: empty */
} recent_key;

static inline uint64_t recent_slot(const vkey *k)
{
  uint64_t h = (uint64_t)k->a * 0x9E3779B97F4A7C15ull ^ (uint64_t)k->b * 0xC2B2AE3D27D4EB4Full ^
               (uint64_t)(uint32_t)k->iso * 0x165667B19E3779F9ull;
  return (h ^ (h >> 31)) & (SV_RECENT_KEYS - 1);
}

/* isosurface.c, for the other surfaces that are contours (slices): */
/* Point i's value of a: component comp, or (comp < 0) the magnitude of a vector. */
double surface_scalar(const sv_array *a, int64_t i, int comp);
/* The field's values a point as doubles (*owned: a copy to free, or NULL: the array's own). */
sv_status surface_field_values(const sv_mesh *m, const sv_array *field, int comp, const double **f, double **owned);
/* The finite range of f over n points. */
void surface_finite_range(const double *f, int64_t n, double *lo, double *hi);
/* x as a float rounded down, and up: a cell's range in the interval structure holds its own. */
static inline float surface_below(double x)
{
  float y = (float)x;
  return (double)y > x ? nextafterf(y, -INFINITY) : y;
}
static inline float surface_above(double x)
{
  float y = (float)x;
  return (double)y < x ? nextafterf(y, INFINITY) : y;
}
/* Cell c's corner values' range; 0 when one is not finite. */
int surface_cell_range(const sv_mesh *m, const double *f, int64_t c, double *lo, double *hi);
/* A range [lo, hi] holds a corner below an isovalue and one at or above it (nodes within snap
 * of it are at it). */
int surface_spans(double lo, double hi, const double *isos, const double *snap, int niso);
/* marks[c] 1 for every visible, non-ghost cell whose corner values span an isovalue; the cells
 * with a non-finite corner counted. */
void surface_scan(const sv_mesh *m, const double *f, const double *isos, const double *snap, int niso,
                  uint8_t *marks, int64_t *nonfinite);
/* The marked cells (marks[c] != 0), in increasing order, malloc'ed. */
sv_status surface_marked(const uint8_t *marks, int64_t ncells, int64_t **cells, int64_t *n);
/* The contours of f (read at these cells' corners only) on cells[0..n) (increasing), in cell
 * order, the same on any thread count; out->cells_visited is n. */
sv_status surface_contour(const sv_mesh *m, const double *f, const double *isovalues, const double *snap, int niso,
                          const int64_t *cells, int64_t n, const sv_array *color, sv_surface *out);

/* The vertices: keys[0..nk) numbered into tris (each key's vertex), the distinct keys into
 * *uniq (malloc'ed) in the order of their numbers; the same numbers on any thread count. */
sv_status surface_number_vertices(const vkey *keys, int64_t nk, int64_t *tris, vkey **uniq, int64_t *nv);
/* *p (*cap items of per bytes) grown to hold need (doubling, from 4096); 0 when out of memory. */
static inline int surface_grow(void **p, int64_t *cap, int64_t need, size_t per)
{
  if (need <= *cap)
    return 1;
  int64_t c = *cap ? 2 * *cap : 4096;
  while (c < need)
    c *= 2;
  void *q = realloc(*p, per * (size_t)c);
  if (!q)
    return 0;
  *p = q;
  *cap = c;
  return 1;
}

/* out's vertex arrays for nv vertices (a colour, normals when asked); freed by sv_surface_free. */
sv_status surface_alloc_vertices(sv_surface *out, int64_t nv, int color, int normals);
/* A sheet of nodes at the isovalue with lower values on both sides comes from the cells on
 * either side, once each way round: both go (a triangle twice the same way round stays once),
 * and the vertices no triangle uses. */
sv_status surface_cancel_sheets(sv_surface *s);

/* The interval structure (sv_intervals_build; encoded for the store by intervals_io.c). */
struct sv_intervals {
  int64_t ncells, npoints; /* of the mesh it was built on */
  int comp;
  int64_t n;               /* cells with a range (visible, not a duplicate ghost, finite corners) */
  float *lo, *hi;          /* sorted by lo; rounded outwards */
  int64_t *cell;
  int64_t nonfinite;
  double flo, fhi;         /* the field's finite range at the points */
};

/* m's own cells: all but the duplicate ghosts (another piece's copies), so the pieces' counts
 * add up to the whole mesh's. */
static inline int64_t sv_own_cells(const sv_mesh *m)
{
  const uint8_t *g = sv_mesh_cell_ghosts(m);
  int64_t n = m->ncells;
  for (int64_t c = 0; g && c < m->ncells; ++c)
    n -= (g[c] & SV_GHOST_DUPLICATE_CELL) != 0;
  return n;
}
