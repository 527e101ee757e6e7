/* supervox: surfaces extracted from the cells of a mesh — isosurfaces of a point field, on
 * tetrahedra, pyramids, wedges and hexahedra alike. Each cell is cut into tetrahedra (a
 * tetrahedron as it is; a pyramid into two, a wedge into three (Dompierre et al. 1999); a
 * hexahedron, or a cell with a node twice, into one per triangle of its faces and a point at its
 * centre; each quadrilateral face split along the diagonal from its smallest point id, so the
 * two cells sharing a face split it alike), and the tetrahedra are contoured (marching
 * tetrahedra): the surface is crack-free across cells of any types, a vertex on a mesh edge is
 * one vertex whichever cells meet there (vertices are keyed by the edge, or by the point when
 * its value is the isovalue to within 1e-12 of the values' scale), and triangles face up the
 * field (their normal along its gradient, each tetrahedron's own way round). A sheet of points
 * at the isovalue with lower values on both sides is no boundary: it is left out. Two cells
 * sharing a quadrilateral face must agree on it (a face split along the other diagonal by
 * tetrahedra on one side cracks there: the mesh's own non-conformity). Not collective. */
#pragma once

#include "supervox/mesh.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct sv_surface {
  int64_t nverts;
  double *xyz;          /* 3 a vertex */
  double *value;        /* a vertex: the contoured field's value there (its isovalue) */
  double *color;        /* a vertex: the colour field's value, NULL without one */
  double *normal;       /* a vertex: the unit gradient of the contoured field (sv_surface_normals), or NULL */
  int64_t *edge;        /* a vertex: the two nodes it lies between (point ids, or npoints + c for cell c's
                           centre: a hexahedron's; the same node twice at a node), */
  double *weight;       /* and the weight of the second (for carrying other fields on) */
  int64_t ntris;
  int64_t *tris;        /* 3 vertex indices a triangle */
  int *tri_iso;         /* a triangle: which isovalue it belongs to */
  /* what was done: cells whose range spans some isovalue (visited), cells skipped for a NaN or
   * infinite value at a corner, and cells of the mesh (its own: duplicate ghost cells, another
   * piece's, not counted) */
  int64_t cells_visited, cells_nonfinite, cells;
} sv_surface;

SV_API void sv_surface_free(sv_surface *s);

/* The isosurfaces of component comp (-1: the magnitude) of the point array field at the
 * niso isovalues, in one pass; color (a point array, component 0 or its magnitude; NULL: none)
 * interpolated onto the vertices. Hidden ghost cells emit nothing. SV_ERR_ARG for a cell array
 * (give its point average), non-finite isovalues or none. OpenMP over cells; the same surface,
 * vertex for vertex, on any thread count. */
SV_API sv_status sv_isosurface(const sv_mesh *m, const sv_array *field, int comp, const double *isovalues, int niso,
                               const sv_array *color, sv_surface *out);

/* An interval structure over the cells for one point field (component comp): every visible,
 * non-ghost cell's range of corner values (rounded outwards to float), sorted by its low end, so
 * an isosurface visits only the cells whose range spans an isovalue without looking at the
 * others (a bisection, then a scan of the lower ends' prefix for the high ends). Built once per
 * field (O(cells), a radix sort); kept for the next isosurfaces of the same mesh and field. */
typedef struct sv_intervals sv_intervals;
SV_API sv_status sv_intervals_build(const sv_mesh *m, const sv_array *field, int comp, sv_intervals **out);
SV_API void sv_intervals_destroy(sv_intervals **iv);
SV_API size_t sv_intervals_bytes(const sv_intervals *iv);
/* iv as bytes (malloc'ed), and back for mesh m's point array field (component comp): SV_ERR_CORRUPT
 * saying what is wrong unless the bytes are exactly what sv_intervals_build makes of them (checked
 * against the cells and the field: a pass over the cells, no sort). The volume store keeps them. */
SV_API sv_status sv_intervals_encode(const sv_intervals *iv, void **bytes, size_t *size);
/* The kind of an interval structure in the store's keys (sv_surface_index_key): it names the
 * builder's version, bumped whenever the builder changes. */
#define SV_INTERVALS_KIND "intervals 1"
SV_API sv_status sv_intervals_decode(const sv_mesh *m, const sv_array *field, int comp, const void *bytes, size_t size,
                                     sv_intervals **out);
/* sv_isosurface through iv (built from this mesh and field; NULL: sv_isosurface): the same surface. */
SV_API sv_status sv_isosurface_indexed(const sv_mesh *m, const sv_array *field, int comp, const sv_intervals *iv,
                                       const double *isovalues, int niso, const sv_array *color, sv_surface *out);

/* s->normal: at each vertex the field's gradient at its nodes (sv_vertex_gradients; a cell
 * centre: the mean of its corners'), interpolated along its edge and made unit length, so it
 * points up the field (smooth shading). field and comp as for sv_isosurface. */
SV_API sv_status sv_surface_normals(const sv_mesh *m, const sv_array *field, int comp, sv_surface *s);
/* s->normal from its triangles (area-weighted, by their winding): every vertex's (only_missing
 * 0), or those the gradient left zero (1); a vertex of slivers alone gets (0, 0, 1). */
SV_API sv_status sv_surface_face_normals(sv_surface *s, int only_missing);

/* A cross-section of the mesh: the zero set of a function of the position (a plane's signed
 * distance, a sphere's or cylinder's distance less its radius), cut straight through each cell
 * whose corners span it: the points where its edges cross (by linear interpolation along the
 * edge; keyed by the edge, or by a point within 1e-12 of the points' scale of the slice) joined
 * face by face into the cell's polygon (a quadrilateral crossed four times paired by the sign at
 * its centre), fanned from its first crossing (from its point of smallest global id when all its
 * vertices are points on the slice). Crack-free across cells of any types (a face's crossings are
 * its own), planar faces cut exactly; the winding follows the cells' faces, so triangles face
 * along the function's gradient in right-handed cells (and in a mesh of left-handed ones: most
 * of a sample facing against it turns them all; cells written the other way round among right-
 * handed ones keep their reversed triangles); coloured by color (a point array, or NULL), with
 * normals (the shape's own, exactly). Hidden and duplicate ghost cells emit nothing. Not
 * collective; the same surface, vertex for vertex, on any thread count. */
typedef enum sv_slice_kind {
  SV_SLICE_PLANE,    /* p: origin x, y, z, normal x, y, z */
  SV_SLICE_SPHERE,   /* p: centre x, y, z, radius (a depth d below a sphere of radius R: radius R - d) */
  SV_SLICE_CYLINDER  /* p: a point on the axis x, y, z, the axis direction x, y, z, radius */
} sv_slice_kind;
/* "FIELD:V1,V2,..." into the field's name (name, cap bytes) and its values (at most max, finite);
 * SV_ERR_ARG saying what is wrong. */
SV_API sv_status sv_isovalues_parse(const char *text, char *name, size_t cap, double *values, int max, int *n);
/* "plane:ox,oy,oz,nx,ny,nz", "sphere:cx,cy,cz,r", "cylinder:px,py,pz,ax,ay,az,r" into kind and
 * p[7]; SV_ERR_ARG saying what is wrong (a zero normal or axis, a radius not above 0). */
SV_API sv_status sv_slice_parse(const char *text, sv_slice_kind *kind, double p[7]);
SV_API sv_status sv_slice(const sv_mesh *m, sv_slice_kind kind, const double p[7], const sv_array *color,
                          sv_surface *out);

/* A uniform grid of bins over the cells, for slices: each visible, non-ghost cell in the bin of
 * its box's centre (about 64 cells a bin), each bin the box of its cells, so a slice looks only
 * at the cells of the bins it passes through (any shape, any position). Built once per mesh
 * (O(cells)); kept for the next slices of the same cells. */
typedef struct sv_cell_bins sv_cell_bins;
SV_API sv_status sv_cell_bins_build(const sv_mesh *m, sv_cell_bins **out);
SV_API void sv_cell_bins_destroy(sv_cell_bins **b);
SV_API size_t sv_cell_bins_bytes(const sv_cell_bins *b);
/* sv_slice through bins (built from this mesh; NULL: sv_slice): the same surface. */
SV_API sv_status sv_slice_indexed(const sv_mesh *m, const sv_cell_bins *bins, sv_slice_kind kind, const double p[7],
                                  const sv_array *color, sv_surface *out);

/* The mesh's boundary surface: the faces only one (visible, non-ghost) cell has, quadrilaterals
 * split as isosurfaces split them, clipped to the side n.(x - o) <= 0 of each of nplanes planes
 * (6 numbers each: o, then n; 0 to 6 planes), coloured by color (a point array, or NULL). Vertices
 * are unique by position; no normals. */
SV_API sv_status sv_boundary_surface(const sv_mesh *m, const double *planes, int nplanes, const sv_array *color,
                                     sv_surface *out);
/* "plane:ox,oy,oz,nx,ny,nz" (the part behind the normal kept) or "box:x0,x1,y0,y1,z0,z1" (its
 * inside kept, as six planes) into planes (at most 6 x 6 numbers) and their count n. */
SV_API sv_status sv_clip_parse(const char *text, double *planes, int *n);

/* The point average of a cell array (each point the mean over the cells using it; NaN at a
 * point no cell uses), added to m as point array name. */
SV_API sv_status sv_mesh_point_average(sv_mesh *m, const sv_array *cells, const char *name, sv_array **out);

/* A surface as the command, the control file and the server ask for it. */
typedef enum sv_surface_kind {
  SV_SURFACE_ISOSURFACE, /* field at values */
  SV_SURFACE_SLICE,      /* slice, shape */
  SV_SURFACE_BOUNDARY    /* the mesh's boundary, clipped by planes */
} sv_surface_kind;
enum { SV_SURFACE_MAX_VALUES = 256 };
typedef struct sv_surface_spec {
  sv_surface_kind kind;
  char field[256];       /* the contoured field (a cell field: its point average) */
  int component;         /* of a vector field; -1: its magnitude */
  double values[SV_SURFACE_MAX_VALUES];
  int nvalues;
  sv_slice_kind slice;
  double shape[7];
  double planes[36];     /* a boundary's clip planes, 6 numbers each */
  int nplanes;
  char color_by[256];    /* a point or cell field carried on the vertices ("": none) */
  int no_normals;        /* an isosurface without its gradient normals */
} sv_surface_spec;
SV_API void sv_surface_spec_init(sv_surface_spec *spec);
/* "FIELD:V1,V2" (sv_isovalues_parse) or a slice's shape (sv_slice_parse) into spec; SV_ERR_ARG
 * saying what is wrong. */
SV_API sv_status sv_surface_spec_isosurface(sv_surface_spec *spec, const char *text);
SV_API sv_status sv_surface_spec_slice(sv_surface_spec *spec, const char *text);
/* The arrays spec reads from a mesh (the contoured field, the colour field), at most 2, into names. */
SV_API int sv_surface_spec_arrays(const sv_surface_spec *spec, const char **names);
/* spec's surface of m (cell fields through their point average, m left as it is): SV_ERR_NOT_FOUND
 * naming a field m lacks. */
SV_API sv_status sv_surface_extract(const sv_mesh *m, const sv_surface_spec *spec, sv_surface *out);

/* Structures kept for the next surfaces of one mesh: the interval structure of each contoured
 * field (built the second time an isosurface of it is asked for; up to 8 fields) and the cell
 * bins (built at the second slice). Clear it when the mesh changes. */
typedef struct sv_surface_cache sv_surface_cache;
SV_API sv_status sv_surface_cache_create(sv_surface_cache **out);
SV_API void sv_surface_cache_clear(sv_surface_cache *c);
SV_API void sv_surface_cache_destroy(sv_surface_cache **c);
/* Keep c's interval structures in a volume store too (NULL: none; c holds a reference): the second
 * isosurface of a field takes the store's instead of building one (keyed by the mesh's and the
 * field's content, so it fits these cells or is not found; a damaged one is removed with a warning
 * and built again), and one built is put there for later runs. (The first looks at every cell:
 * faster than reading the structure back.) */
typedef struct sv_store sv_store;
SV_API void sv_surface_cache_set_store(sv_surface_cache *c, sv_store *store);
/* How many interval structures c built and how many it took from the store, in its life. */
SV_API void sv_surface_cache_counts(const sv_surface_cache *c, int *built, int *loaded);
/* sv_surface_extract through the structures c keeps for m (NULL: sv_surface_extract): the same surface. */
SV_API sv_status sv_surface_extract_cached(const sv_mesh *m, const sv_surface_spec *spec, sv_surface_cache *c,
                                           sv_surface *out);

/* Writes s atomically as VTK XML PolyData (.vtp: point data "value", the isovalue, and, with a
 * colour field, that field by its name; cell data "isovalue") or binary little-endian PLY (.ply:
 * double x, y, z, float value and the colour field by its name made one word), by the
 * extension. color_name names the colour array (NULL: "color"). */
SV_API sv_status sv_surface_write(const char *path, const sv_surface *s, const char *color_name);
/* Writes s atomically as binary glTF 2.0 (.glb; Blender, three.js): float positions relative to
 * the surface's centre (the node's translation, in double precision), NORMAL (when s has
 * normals), COLOR_0 from colormap (a built-in name; NULL: viridis) over the colour field's range
 * (else the isovalues'), the field as the attribute _VALUE, 32-bit indices, a two-sided matte
 * material. */
SV_API sv_status sv_surface_write_glb(const char *path, const sv_surface *s, const char *colormap);
/* The same .glb bytes into malloc'ed memory (*bytes; free it): for answering over a network. */
SV_API sv_status sv_surface_encode_glb(const sv_surface *s, const char *colormap, void **bytes, size_t *size);

#ifdef __cplusplus
}
#endif
