/* Structured extents as hexahedra (io/structured.h). */
#include "io/structured.h"

#include "core/alloc.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

enum { VTK_HEXAHEDRON = 12 };

static int64_t side(const int64_t ext[6], int d) { return ext[2 * d + 1] - ext[2 * d] + 1; }

sv_status sv_structured_extent(const char *text, const char *file, const char *what, int64_t ext[6])
{
  SV_CHECK(text, SV_ERR_FORMAT, "%s: %s has no extent", file, what);
  const char *s = text;
  for (int i = 0; i < 6; ++i) {
    char *end;
    const long long v = strtoll(s, &end, 10);
    SV_CHECK(end != s && v > -(1LL << 40) && v < (1LL << 40), SV_ERR_FORMAT,
             "%s: %s: extent '%s' is not six integers", file, what, text);
    ext[i] = v;
    s = end;
  }
  while (*s == ' ' || *s == '\t' || *s == '\n' || *s == '\r')
    ++s;
  SV_CHECK(*s == '\0', SV_ERR_FORMAT, "%s: %s: extent '%s' is not six integers", file, what, text);
  for (int d = 0; d < 3; ++d)
    SV_CHECK(ext[2 * d + 1] >= ext[2 * d], SV_ERR_FORMAT, "%s: %s: extent '%s' runs backwards", file, what, text);
  SV_CHECK(side(ext, 0) > 1 && side(ext, 1) > 1 && side(ext, 2) > 1, SV_ERR_UNSUPPORTED,
           "%s: %s: extent '%s' has no 3D cells (2D or 1D data: supervox renders volumes)", file, what, text);
  SV_CHECK((double)side(ext, 0) * (double)side(ext, 1) * (double)side(ext, 2) < 1e12, SV_ERR_FORMAT,
           "%s: %s: extent '%s' is too large", file, what, text);
  return SV_OK;
}

int64_t sv_structured_points(const int64_t ext[6]) { return side(ext, 0) * side(ext, 1) * side(ext, 2); }

int64_t sv_structured_cells(const int64_t ext[6])
{
  return (side(ext, 0) - 1) * (side(ext, 1) - 1) * (side(ext, 2) - 1);
}

sv_status sv_structured_image_points(const int64_t ext[6], const double origin[3], const double spacing[3],
                                     const double direction[9], sv_mesh *m)
{
  const int64_t n = sv_structured_points(ext);
  SV_CALL(SV_ALLOC(m->points, 3 * (size_t)n, "image points"));
  int64_t q = 0;
  for (int64_t k = ext[4]; k <= ext[5]; ++k)
    for (int64_t j = ext[2]; j <= ext[3]; ++j)
      for (int64_t i = ext[0]; i <= ext[1]; ++i, ++q) {
        const double ijk[3] = {(double)i * spacing[0], (double)j * spacing[1], (double)k * spacing[2]};
        for (int r = 0; r < 3; ++r)
          m->points[3 * q + r] = origin[r] + direction[3 * r] * ijk[0] + direction[3 * r + 1] * ijk[1] +
                                 direction[3 * r + 2] * ijk[2];
      }
  m->npoints = n;
  return SV_OK;
}

int sv_structured_image_mirrored(const double s[3], const double d[9])
{
  const double det = d[0] * (d[4] * d[8] - d[5] * d[7]) - d[1] * (d[3] * d[8] - d[5] * d[6]) +
                     d[2] * (d[3] * d[7] - d[4] * d[6]);
  return det * s[0] * s[1] * s[2] < 0;
}

int sv_structured_grid_mirrored(const int64_t ext[6], const double *x)
{
  const int64_t nx = side(ext, 0), ny = side(ext, 1), nxy = nx * ny;
  /* the first cell whose index axes span a volume at its first corner (a polar grid's axis
   * cells are flat there) */
  for (int64_t k = 0; k + 1 < side(ext, 2); ++k)
    for (int64_t j = 0; j + 1 < ny; ++j)
      for (int64_t i = 0; i + 1 < nx; ++i) {
        const int64_t p = i + nx * (j + ny * k);
        double e[3][3], len = 0;
        for (int a = 0; a < 3; ++a) {
          const int64_t q = p + (a == 0 ? 1 : a == 1 ? nx : nxy);
          for (int c = 0; c < 3; ++c) {
            e[a][c] = x[3 * q + c] - x[3 * p + c];
            len = fmax(len, fabs(e[a][c]));
          }
        }
        const double det = e[0][0] * (e[1][1] * e[2][2] - e[1][2] * e[2][1]) -
                           e[0][1] * (e[1][0] * e[2][2] - e[1][2] * e[2][0]) +
                           e[0][2] * (e[1][0] * e[2][1] - e[1][1] * e[2][0]);
        if (fabs(det) > 1e-12 * len * len * len)
          return det < 0;
      }
  return 0;
}

sv_status sv_structured_hexahedra(const int64_t ext[6], int mirrored, sv_mesh *m)
{
  const int64_t nx = side(ext, 0), ny = side(ext, 1), nc = sv_structured_cells(ext);
  int64_t *off = NULL, *conn = NULL;
  uint8_t *types = NULL;
  sv_status st = SV_ALLOC(off, (size_t)nc + 1, "cell offsets");
  if (st == SV_OK)
    st = SV_ALLOC(conn, 8 * (size_t)nc, "cell connectivity");
  if (st == SV_OK)
    st = SV_ALLOC(types, (size_t)nc, "cell types");
  if (st != SV_OK) {
    free(off);
    free(conn);
    free(types);
    return st;
  }
  int64_t c = 0;
  off[0] = 0;
  for (int64_t k = 0; k + 1 < side(ext, 2); ++k)
    for (int64_t j = 0; j + 1 < ny; ++j)
      for (int64_t i = 0; i + 1 < nx; ++i, ++c) {
        const int64_t p = i + nx * (j + ny * k), up = nx * ny; /* VTK_HEXAHEDRON's corner order */
        const int64_t a = mirrored ? p + 1 : p, b = mirrored ? p : p + 1; /* i mirrored: right-handed again */
        const int64_t v[8] = {a, b, b + nx, a + nx, a + up, b + up, b + nx + up, a + nx + up};
        for (int e = 0; e < 8; ++e)
          conn[8 * c + e] = v[e];
        off[c + 1] = 8 * (c + 1);
        types[c] = VTK_HEXAHEDRON;
      }
  m->ncells = nc;
  m->cell_offsets = off;
  m->cell_conn = conn;
  m->cell_types = types;
  return SV_OK;
}
