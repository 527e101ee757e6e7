/* supervox: generated hybrid meshes with analytic fields, for tests, demos and benchmarks.
 *
 * Every shape is a lattice of hexahedra, some kept, some split into two wedges, some into six
 * pyramids around their centre (pyramids facing another such hexahedron are split again into
 * two tetrahedra), so each mesh is conforming: neighbouring cells share whole faces.
 *
 *   box    [0,1]^3. Columns with x < 1/3 are wedges; hexahedra whose centre lies within 0.3 of
 *          (0.65, 0.5, 0.5) are pyramids and tetrahedra; the rest hexahedra. All four types.
 *   shell  A spherical shell (radii 3.48e6 m to 6.371e6 m, the Earth's mantle) on a cubed
 *          sphere: hexahedra, with the two polar panels as wedges; `hemisphere` keeps z >= 0.
 *   fault  A crustal block in UTM-like coordinates, [4.0e5, 4.4e5] x [3.9e6, 3.93e6] x
 *          [-1.5e4, 0] m, in three layers (hexahedra above z = -3000 m, wedges down to
 *          z = -8000 m, pyramids and tetrahedra below), cut by a plane fault dipping 60 degrees
 *          (x_f(z) = 4.2e5 + (z + 7500) / tan(60 deg)) with split nodes, so point fields may jump
 *          across it. Points with x < x_f(z) lie above the plane: the hanging wall.
 *
 * Fields (point data unless said, Float64, t = time): with c the shape's centre and L its size
 * (box: c = (0.5, 0.5, 0.5), L = 0.5; shell: c = 0, L = 6.371e6; fault: c = (4.2e5, 3.915e6,
 * -7500), L = 2e4) and (u, v, w) = (x - c) / L:
 *   linear   = 1 + 2u + 3v - w + 0.5t                       (exact under interpolation)
 *   smooth   = sin(pi u + 0.3t) cos(pi v) cos(pi w / 2)
 *   blob     = exp(-|(u, v, w) - b(t)|^2 / (2 * 0.12^2)),  b(t) = (0.3 cos 0.5t, 0.3 sin 0.5t, 0.2)
 *              on the box and the fault; on the shell b(t) = (0, 0, 0.75) rotated by 0.5t about x
 *   velocity = (-v, u, 0.25 + 0.1t)                          (3 components, linear)
 *   tensor   = [[u, v, w], [v, 2u, -w], [w, -w, u + v]] + t  (9 components, linear)
 *   slip     fault only: +0.5 on the hanging wall, -0.5 on the foot wall, times
 *            exp(-((z + 7500) / 7500)^2); it jumps by exp(...) across the fault.
 *   region   cell data (Int32): box 0 hexahedra, 1 wedges, 2 pyramids and tetrahedra; shell the
 *            cube panel 0..5 (+x, -x, +y, -y, +z, -z); fault layer 0..2, +10 on the hanging wall.
 *
 * Everything is deterministic: the same options give the same bytes, whatever the thread count.
 */
#pragma once

#include "supervox/io.h"
#include "supervox/mesh.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum sv_gen_shape { SV_GEN_BOX = 0, SV_GEN_SHELL = 1, SV_GEN_FAULT = 2 } sv_gen_shape;

typedef struct sv_gen_options {
  sv_gen_shape shape;
  int64_t cells;     /* target cell count; the result is within a few percent (default 100000) */
  uint64_t seed;     /* for jitter (default 1) */
  double jitter;     /* interior points move up to jitter * local spacing per axis (default 0);
                        above about 0.35 some cells come out inverted or degenerate */
  int hemisphere;    /* shell: keep z >= 0 only */
  int steps;         /* time steps, t = 0, 1, ..., steps - 1 (default 1) */
  int pieces;        /* pieces written (.pvtu) (default 1) */
  int overlap;       /* layers of duplicate ghost cells around each piece, GeoFEM style (0 or 1) */
} sv_gen_options;

SV_API void sv_gen_options_init(sv_gen_options *o);
/* Parses "box", "shell", "fault". */
SV_API sv_status sv_gen_shape_parse(const char *name, sv_gen_shape *out);
SV_API const char *sv_gen_shape_name(sv_gen_shape s);

/* Builds the mesh with every field at time t. */
SV_API sv_status sv_gen_mesh(const sv_gen_options *o, double t, sv_mesh **out);

/* Recomputes the point and cell fields of a generated mesh for time t (geometry unchanged). */
SV_API sv_status sv_gen_fields(const sv_gen_options *o, sv_mesh *m, double t);

/* The exact value of a field at a point: values gets ncomp numbers. For `slip` and `region`
 * the side of the fault (or the region) follows from the point itself, so points within
 * rounding of an internal boundary may disagree with the mesh. SV_ERR_NOT_FOUND for unknown
 * names. */
SV_API sv_status sv_gen_field_eval(sv_gen_shape shape, const char *field, const double x[3], double t,
                                   double *values, int *ncomp);

/* The exact gradient (world units) of the scalar fields linear, smooth and blob at a point. */
SV_API sv_status sv_gen_field_gradient(sv_gen_shape shape, const char *field, const double x[3], double t, double g[3]);

/* Splits m into npieces pieces (recursive coordinate bisection of cell centres) with global
 * point ids; overlap = 1 adds the cells that share a point with a piece as duplicate ghosts. */
SV_API sv_status sv_gen_partition(const sv_mesh *m, int npieces, int overlap, sv_mesh ***pieces);

/* Generates and writes: a .vtu (one piece, one step), a .pvtu with its pieces in a folder
 * beside it, or a .pvd with one file (or .pvtu) per step. path's extension must match. */
SV_API sv_status sv_gen_write(const sv_gen_options *o, const char *path, sv_vtu_encoding encoding);

#ifdef __cplusplus
}
#endif
