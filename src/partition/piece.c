/* One piece of a mesh from the owners of its cells, with GeoFEM-style overlap. */
#include "supervox/partition.h"

#include "core/alloc.h"

#include <stdlib.h>
#include <string.h>

static void copy_tuple(sv_array *dst, int64_t di, const sv_array *src, int64_t si)
{
  const size_t w = sv_scalar_size(src->type) * (size_t)src->ncomp;
  memcpy((char *)dst->data + (size_t)di * w, (const char *)src->data + (size_t)si * w, w);
}

enum { OUT = 0, OWNED = 1, GHOST = 2 };             /* what a cell is to the piece */
enum { UNUSED = -1, OWNED_POINT = -2, GHOST_POINT = -3 }; /* point marks before numbering */

/* Marks the piece's cells and points; numbers the points in m's order. Returns the cells and
 * corners it keeps. */
static int64_t pick(const sv_mesh *m, const int32_t *owner, int p, int overlap, uint8_t *cell_in, int64_t *pmap,
                    int64_t *nconn, int64_t *npoints)
{
  for (int64_t v = 0; v < m->npoints; ++v)
    pmap[v] = UNUSED;
  for (int64_t c = 0; c < m->ncells; ++c) {
    cell_in[c] = owner[c] == p ? OWNED : OUT;
    if (cell_in[c] == OWNED)
      for (int64_t k = m->cell_offsets[c]; k < m->cell_offsets[c + 1]; ++k)
        pmap[m->cell_conn[k]] = OWNED_POINT;
  }
  if (overlap)
    for (int64_t c = 0; c < m->ncells; ++c)
      if (cell_in[c] == OUT)
        for (int64_t k = m->cell_offsets[c]; k < m->cell_offsets[c + 1]; ++k)
          if (pmap[m->cell_conn[k]] == OWNED_POINT) {
            cell_in[c] = GHOST;
            break;
          }
  int64_t nc = 0, nk = 0;
  for (int64_t c = 0; c < m->ncells; ++c)
    if (cell_in[c] != OUT) {
      nc++;
      nk += m->cell_offsets[c + 1] - m->cell_offsets[c];
      if (cell_in[c] == GHOST)
        for (int64_t k = m->cell_offsets[c]; k < m->cell_offsets[c + 1]; ++k)
          if (pmap[m->cell_conn[k]] == UNUSED)
            pmap[m->cell_conn[k]] = GHOST_POINT;
    }
  *nconn = nk;
  *npoints = 0;
  for (int64_t v = 0; v < m->npoints; ++v)
    if (pmap[v] != UNUSED)
      ++*npoints;
  return nc;
}

/* The piece's own vtkGhostType array of assoc: m's bits, kept (hidden cells stay hidden), or
 * zeros; NULL without overlap. */
static sv_status ghost_array(sv_mesh *q, sv_assoc assoc, int overlap, uint8_t **out)
{
  *out = NULL;
  if (!overlap)
    return SV_OK;
  sv_array *a = sv_mesh_find_array(q, "vtkGhostType", (int)assoc);
  if (a && (a->type != SV_UINT8 || a->ncomp != 1)) {
    sv_mesh_remove_array(q, "vtkGhostType", assoc);
    a = NULL;
  }
  if (!a)
    SV_CALL(sv_mesh_add_array(q, "vtkGhostType", assoc, SV_UINT8, 1, &a));
  *out = a->data;
  return SV_OK;
}

static sv_status fill(const sv_mesh *m, const uint8_t *cell_in, int64_t *pmap, int overlap, sv_mesh *q)
{
  int64_t np = 0;
  for (int64_t v = 0; v < m->npoints; ++v) {
    if (pmap[v] == UNUSED)
      continue;
    memcpy(&q->points[3 * np], &m->points[3 * v], 3 * sizeof(double));
    q->global_point_ids[np] = v;
    np++;
  }
  int64_t co = 0, ko = 0;
  for (int64_t c = 0; c < m->ncells; ++c) {
    if (cell_in[c] == OUT)
      continue;
    q->cell_types[co] = m->cell_types[c];
    for (int64_t k = m->cell_offsets[c]; k < m->cell_offsets[c + 1]; ++k)
      q->cell_conn[ko++] = m->cell_conn[k]; /* renumbered below */
    q->cell_offsets[++co] = ko;
  }
  for (int a = 0; a < m->narrays; ++a) {
    const sv_array *src = m->arrays[a];
    if (!strcmp(src->name, "vtkOriginalCellIds") && src->assoc == SV_CELL_DATA)
      continue; /* made anew below */
    sv_array *dst;
    SV_CALL(sv_mesh_add_array(q, src->name, src->assoc, src->type, src->ncomp, &dst));
    int64_t k = 0;
    if (src->assoc == SV_POINT_DATA) {
      for (int64_t v = 0; v < m->npoints; ++v)
        if (pmap[v] != UNUSED)
          copy_tuple(dst, k++, src, v);
    } else {
      for (int64_t c = 0; c < m->ncells; ++c)
        if (cell_in[c] != OUT)
          copy_tuple(dst, k++, src, c);
    }
  }
  sv_array *orig = NULL;
  uint8_t *pg = NULL, *cg = NULL;
  SV_CALL(sv_mesh_add_array(q, "vtkOriginalCellIds", SV_CELL_DATA, SV_INT64, 1, &orig));
  SV_CALL(ghost_array(q, SV_CELL_DATA, overlap, &cg));
  SV_CALL(ghost_array(q, SV_POINT_DATA, overlap, &pg));
  np = 0;
  for (int64_t v = 0; v < m->npoints; ++v) {
    if (pmap[v] == UNUSED)
      continue;
    if (pg && pmap[v] == GHOST_POINT)
      pg[np] |= SV_GHOST_DUPLICATE_POINT;
    pmap[v] = np++;
  }
  for (int64_t k = 0; k < ko; ++k)
    q->cell_conn[k] = pmap[q->cell_conn[k]];
  co = 0;
  for (int64_t c = 0; c < m->ncells; ++c) {
    if (cell_in[c] == OUT)
      continue;
    ((int64_t *)orig->data)[co] = c;
    if (cg && cell_in[c] == GHOST)
      cg[co] |= SV_GHOST_DUPLICATE_CELL;
    co++;
  }
  return SV_OK;
}

sv_status sv_partition_piece(const sv_mesh *m, const int32_t *owner, int p, int npieces, int overlap,
                             sv_mesh **out)
{
  *out = NULL;
  SV_CHECK(p >= 0 && p < npieces, SV_ERR_ARG, "piece %d of %d", p, npieces);
  uint8_t *cell_in = NULL;
  int64_t *pmap = NULL;
  sv_mesh *q = NULL;
  sv_status st = SV_OK;
  SV_TRY(st, SV_ALLOC(cell_in, (size_t)(m->ncells ? m->ncells : 1), "a cell mask"), done);
  SV_TRY(st, SV_ALLOC(pmap, (size_t)(m->npoints ? m->npoints : 1), "a point map"), done);
  int64_t nk, np;
  const int64_t nc = pick(m, owner, p, overlap, cell_in, pmap, &nk, &np);
  SV_TRY(st, sv_mesh_create(&q), done);
  SV_TRY(st, sv_mesh_alloc_points(q, np), done);
  SV_TRY(st, sv_mesh_alloc_cells(q, nc, nk), done);
  SV_TRY(st, SV_ALLOC(q->global_point_ids, (size_t)(np ? np : 1), "global point ids"), done);
  SV_TRY(st, fill(m, cell_in, pmap, overlap, q), done);
  q->piece = p;
  q->npieces = npieces;
  q->time = m->time;
  q->has_time = m->has_time;
  *out = q;
  q = NULL;
done:
  sv_mesh_destroy(&q);
  free(cell_in);
  free(pmap);
  return st;
}
