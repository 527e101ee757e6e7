/* Lattice hexahedra into cells. Cells are emitted hexahedron by hexahedron in lattice order;
 * per-hexahedron counts and a prefix sum let the filling run in parallel and stay
 * deterministic. */
#include "gen/gen_impl.h"

#include "core/alloc.h"

#include <string.h>

/* VTK hexahedron faces, outward: i-, i+, j-, j+, k-, k+. */
static const int hex_face[6][4] = {{0, 4, 7, 3}, {1, 2, 6, 5}, {0, 1, 5, 4},
                                   {3, 7, 6, 2}, {0, 3, 2, 1}, {4, 5, 6, 7}};

/* Cells one lattice hexahedron becomes (for sizing a lattice to a target count). */
static int lattice_cells_of(const lattice_hex *h)
{
  switch (h->mode) {
  case SPLIT_HEX: return 1;
  case SPLIT_WEDGE_K: case SPLIT_WEDGE_J: return 2;
  default: {
    int n = 0;
    for (int f = 0; f < 6; ++f)
      n += (h->split_face >> f) & 1 ? 2 : 1;
    return n;
  }
  }
}

static int conn_of(const lattice_hex *h)
{
  switch (h->mode) {
  case SPLIT_HEX: return 8;
  case SPLIT_WEDGE_K: case SPLIT_WEDGE_J: return 12;
  default: {
    int n = 0;
    for (int f = 0; f < 6; ++f)
      n += (h->split_face >> f) & 1 ? 8 : 5;
    return n;
  }
  }
}

typedef struct emit {
  uint8_t *type;
  int64_t *off;  /* offsets[c + 1] written */
  int64_t *conn;
  int32_t *region;
  int64_t c, k;  /* next cell, next connectivity slot */
} emit;

static void put(emit *e, int type, const int64_t *ids, int n, int32_t region)
{
  e->type[e->c] = (uint8_t)type;
  memcpy(&e->conn[e->k], ids, sizeof(int64_t) * (size_t)n);
  e->k += n;
  e->region[e->c] = region;
  e->off[++e->c] = e->k;
}

static void emit_hex(emit *e, const lattice_hex *h, int64_t centre)
{
  const int64_t *v = h->v;
  switch (h->mode) {
  case SPLIT_HEX:
    put(e, SV_HEXAHEDRON, v, 8, h->region);
    break;
  case SPLIT_WEDGE_K: {
    /* Bottom quad 0,1,2,3 split along 0-2; VTK wants triangle (0,1,2) facing away from (3,4,5). */
    const int64_t a[6] = {v[0], v[2], v[1], v[4], v[6], v[5]};
    const int64_t b[6] = {v[0], v[3], v[2], v[4], v[7], v[6]};
    put(e, SV_WEDGE, a, 6, h->region);
    put(e, SV_WEDGE, b, 6, h->region);
    break;
  }
  case SPLIT_WEDGE_J: {
    /* Front quad 0,1,5,4 (j-) split along 0-5, extruded to the back quad 3,2,6,7. */
    const int64_t a[6] = {v[0], v[1], v[5], v[3], v[2], v[6]};
    const int64_t b[6] = {v[0], v[5], v[4], v[3], v[6], v[7]};
    put(e, SV_WEDGE, a, 6, h->region);
    put(e, SV_WEDGE, b, 6, h->region);
    break;
  }
  default:
    for (int f = 0; f < 6; ++f) {
      /* The outward face reversed is the pyramid base seen from the centre. */
      const int64_t q[4] = {v[hex_face[f][0]], v[hex_face[f][3]], v[hex_face[f][2]], v[hex_face[f][1]]};
      if (!((h->split_face >> f) & 1)) {
        const int64_t p[5] = {q[0], q[1], q[2], q[3], centre};
        put(e, SV_PYRAMID, p, 5, h->region);
        continue;
      }
      /* Both hexahedra sharing this face pick the diagonal through its smallest point id. */
      int m = 0;
      for (int i = 1; i < 4; ++i)
        if (q[i] < q[m])
          m = i;
      if (m == 0 || m == 2) {
        const int64_t t1[4] = {q[0], q[1], q[2], centre}, t2[4] = {q[0], q[2], q[3], centre};
        put(e, SV_TETRA, t1, 4, h->region);
        put(e, SV_TETRA, t2, 4, h->region);
      } else {
        const int64_t t1[4] = {q[0], q[1], q[3], centre}, t2[4] = {q[1], q[2], q[3], centre};
        put(e, SV_TETRA, t1, 4, h->region);
        put(e, SV_TETRA, t2, 4, h->region);
      }
    }
  }
}

sv_status lattice_build(sv_mesh *m, const lattice_hex *hex, int64_t nhex)
{
  sv_status st = SV_OK;
  int64_t *cstart = NULL, *kstart = NULL, *pstart = NULL;
  SV_TRY(st, SV_ALLOC(cstart, (size_t)nhex + 1, "lattice offsets"), done);
  SV_TRY(st, SV_ALLOC(kstart, (size_t)nhex + 1, "lattice offsets"), done);
  SV_TRY(st, SV_ALLOC(pstart, (size_t)nhex + 1, "lattice offsets"), done);
  cstart[0] = kstart[0] = pstart[0] = 0;
  for (int64_t h = 0; h < nhex; ++h) {
    cstart[h + 1] = cstart[h] + lattice_cells_of(&hex[h]);
    kstart[h + 1] = kstart[h] + conn_of(&hex[h]);
    pstart[h + 1] = pstart[h] + (hex[h].mode == SPLIT_PYRTET);
  }
  /* Centre points of the pyramid hexahedra go after the lattice points. */
  const int64_t np0 = m->npoints, ncentres = pstart[nhex];
  SV_TRY(st, SV_REALLOC(m->points, (size_t)(np0 + ncentres) * 3, "point coordinates"), done);
  m->npoints = np0 + ncentres;
  SV_TRY(st, sv_mesh_alloc_cells(m, cstart[nhex], kstart[nhex]), done);
  sv_array *region;
  SV_TRY(st, sv_mesh_add_array(m, "region", SV_CELL_DATA, SV_INT32, 1, &region), done);
  int32_t *reg = region->data;
#pragma omp parallel for schedule(static)
  for (int64_t h = 0; h < nhex; ++h) {
    int64_t centre = -1;
    if (hex[h].mode == SPLIT_PYRTET) {
      centre = np0 + pstart[h];
      double c[3] = {0, 0, 0};
      for (int i = 0; i < 8; ++i)
        for (int d = 0; d < 3; ++d)
          c[d] += m->points[3 * hex[h].v[i] + d] / 8.0;
      memcpy(&m->points[3 * centre], c, sizeof c);
    }
    emit e = {m->cell_types, m->cell_offsets, m->cell_conn, reg, cstart[h], kstart[h]};
    emit_hex(&e, &hex[h], centre);
  }
done:
  free(cstart);
  free(kstart);
  free(pstart);
  return st;
}
