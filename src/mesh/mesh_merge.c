/* Merging the pieces of a dataset into one mesh, and extracting cells. */
#include "supervox/log.h"
#include "supervox/mesh.h"

#include "core/alloc.h"

#include <math.h>
#include <string.h>

typedef struct gid_entry {
  int64_t gid;
  int64_t local;
  int32_t piece;
} gid_entry;

static int gid_entry_cmp(const void *a, const void *b)
{
  const gid_entry *x = a, *y = b;
  if (x->gid != y->gid)
    return x->gid < y->gid ? -1 : 1;
  if (x->piece != y->piece)
    return x->piece < y->piece ? -1 : 1;
  return (x->local > y->local) - (x->local < y->local);
}

static int array_matches(const sv_array *a, const sv_array *b)
{
  return b && a->type == b->type && a->ncomp == b->ncomp;
}

/* point_map[p][i] = output point of piece p's point i (or -1 when unused). */
static sv_status map_points_by_gid(const sv_mesh *const *pieces, int n, int64_t **point_map,
                                   int64_t *nout, int64_t **rep_piece_local, const char *name)
{
  int64_t total = 0;
  for (int p = 0; p < n; ++p)
    total += pieces[p]->npoints;
  gid_entry *e;
  SV_CALL(SV_ALLOC(e, (size_t)total, "global point ids"));
  int64_t k = 0;
  for (int p = 0; p < n; ++p)
    for (int64_t i = 0; i < pieces[p]->npoints; ++i)
      e[k++] = (gid_entry){pieces[p]->global_point_ids[i], i, p};
  qsort(e, (size_t)total, sizeof *e, gid_entry_cmp);
  /* Mark each group's first entry as its representative in point_map (value -2). */
  for (int64_t a = 0; a < total;) {
    int64_t b = a + 1;
    while (b < total && e[b].gid == e[a].gid)
      ++b;
    const double *x0 = &pieces[e[a].piece]->points[3 * e[a].local];
    for (int64_t j = a + 1; j < b; ++j) {
      const double *x1 = &pieces[e[j].piece]->points[3 * e[j].local];
      double d = fabs(x1[0] - x0[0]) + fabs(x1[1] - x0[1]) + fabs(x1[2] - x0[2]);
      double s = fabs(x0[0]) + fabs(x0[1]) + fabs(x0[2]) + 1e-300;
      if (d > 1e-9 * s) {
        sv_status st = sv_error(SV_ERR_FORMAT,
                                "%s: global point id %lld is at (%g, %g, %g) in piece %d but at "
                                "(%g, %g, %g) in piece %d",
                                name, (long long)e[a].gid, x0[0], x0[1], x0[2], e[a].piece, x1[0],
                                x1[1], x1[2], e[j].piece);
        free(e);
        return st;
      }
    }
    point_map[e[a].piece][e[a].local] = -2;
    a = b;
  }
  /* Number representatives in piece order, so the merged points keep the pieces' order. */
  int64_t next = 0;
  for (int p = 0; p < n; ++p)
    for (int64_t i = 0; i < pieces[p]->npoints; ++i)
      if (point_map[p][i] == -2)
        point_map[p][i] = next++;
  sv_status st = SV_ALLOC(*rep_piece_local, (size_t)next * 2, "merged points");
  if (st == SV_OK) {
    for (int64_t a = 0; a < total;) {
      int64_t b = a + 1;
      while (b < total && e[b].gid == e[a].gid)
        ++b;
      int64_t id = point_map[e[a].piece][e[a].local];
      (*rep_piece_local)[2 * id] = e[a].piece;
      (*rep_piece_local)[2 * id + 1] = e[a].local;
      for (int64_t j = a + 1; j < b; ++j)
        point_map[e[j].piece][e[j].local] = id;
      a = b;
    }
    *nout = next;
  }
  free(e);
  return st;
}

static void copy_tuple(sv_array *dst, int64_t di, const sv_array *src, int64_t si)
{
  size_t w = sv_scalar_size(src->type) * (size_t)src->ncomp;
  memcpy((char *)dst->data + (size_t)di * w, (const char *)src->data + (size_t)si * w, w);
}

/* Cell c's points, sorted: the same cell from two pieces gives the same list. */
static int sorted_points(const sv_mesh *m, int64_t c, int64_t *ids)
{
  const int64_t a = m->cell_offsets[c], n = m->cell_offsets[c + 1] - a;
  if (n > 64)
    return -1;
  for (int64_t i = 0; i < n; ++i) {
    int64_t x = m->cell_conn[a + i], j = i;
    for (; j > 0 && ids[j - 1] > x; --j)
      ids[j] = ids[j - 1];
    ids[j] = x;
  }
  return (int)n;
}

static uint64_t hash_points(const int64_t *ids, int n)
{
  uint64_t h = 0x9E3779B97F4A7C15u ^ (uint64_t)n;
  for (int i = 0; i < n; ++i) {
    h ^= (uint64_t)ids[i] + 0x9E3779B97F4A7C15u + (h << 6) + (h >> 2);
    h *= 0xBF58476D1CE4E5B9u;
  }
  return h ^ (h >> 31);
}

/* A duplicate ghost cell whose twin (the same points: the owned cell, or another piece's ghost
 * copy) is among the merged pieces is one cell twice: it goes, or a vertex's star would count
 * the cell twice (vertex gradients at the seams between the pieces a rank holds). */
static sv_status drop_twins(sv_mesh *m, int64_t *dropped)
{
  const uint8_t *g = sv_mesh_cell_ghosts(m);
  *dropped = 0;
  if (!g || m->ncells == 0)
    return SV_OK;
  size_t cap = 2;
  while (cap < 2 * (size_t)m->ncells)
    cap <<= 1;
  int64_t *slot = NULL;
  uint8_t *keep = NULL;
  sv_status st = SV_ALLOC(slot, cap, "a cell table");
  if (st == SV_OK)
    st = SV_ALLOC(keep, (size_t)m->ncells, "a cell mask");
  if (st != SV_OK) {
    free(slot);
    return st;
  }
  for (size_t i = 0; i < cap; ++i)
    slot[i] = -1;
  int64_t ids[64], other[64];
  for (int64_t c = 0; c < m->ncells; ++c) {
    keep[c] = 1;
    const int n = g[c] & SV_GHOST_DUPLICATE_CELL ? -1 : sorted_points(m, c, ids);
    if (n < 0)
      continue;
    size_t h = (size_t)hash_points(ids, n) & (cap - 1);
    while (slot[h] >= 0)
      h = (h + 1) & (cap - 1);
    slot[h] = c;
  }
  /* then the ghosts: each goes if an owned cell or an earlier ghost (two pieces can hold a copy
   * of the same cell of a third) has its points, else it joins the table */
  for (int64_t c = 0; c < m->ncells; ++c) {
    const int n = g[c] & SV_GHOST_DUPLICATE_CELL ? sorted_points(m, c, ids) : -1;
    if (n < 0)
      continue;
    size_t h = (size_t)hash_points(ids, n) & (cap - 1);
    for (; slot[h] >= 0; h = (h + 1) & (cap - 1))
      if (m->cell_types[slot[h]] == m->cell_types[c] && sorted_points(m, slot[h], other) == n &&
          !memcmp(ids, other, sizeof(int64_t) * (size_t)n)) {
        keep[c] = 0;
        ++*dropped;
        break;
      }
    if (keep[c])
      slot[h] = c;
  }
  free(slot);
  if (*dropped)
    st = sv_mesh_extract_cells(m, keep);
  free(keep);
  return st;
}

sv_status sv_mesh_merge(const sv_mesh *const *pieces, int n, int drop_ghosts, const char *name,
                        sv_mesh **out)
{
  *out = NULL;
  SV_CHECK(n >= 1, SV_ERR_ARG, "%s: no pieces to merge", name);
  sv_status st = SV_OK;
  sv_mesh *m = NULL;
  int64_t **point_map = NULL, *rep = NULL;
  int by_gid = 1;
  for (int p = 0; p < n; ++p)
    by_gid &= pieces[p]->global_point_ids != NULL;

  SV_TRY(st, SV_CALLOC(point_map, (size_t)n, "piece maps"), done);
  int64_t npoints = 0;
  for (int p = 0; p < n; ++p) {
    SV_TRY(st, SV_ALLOC(point_map[p], (size_t)pieces[p]->npoints, "a point map"), done);
    for (int64_t i = 0; i < pieces[p]->npoints; ++i)
      point_map[p][i] = by_gid ? -1 : npoints + i;
    npoints += pieces[p]->npoints;
  }
  if (by_gid) {
    SV_TRY(st, map_points_by_gid(pieces, n, point_map, &npoints, &rep, name), done);
  } else {
    SV_TRY(st, SV_ALLOC(rep, (size_t)npoints * 2, "merged points"), done);
    int64_t k = 0;
    for (int p = 0; p < n; ++p)
      for (int64_t i = 0; i < pieces[p]->npoints; ++i, ++k) {
        rep[2 * k] = p;
        rep[2 * k + 1] = i;
      }
  }

  int64_t ncells = 0, nconn = 0, dropped = 0;
  for (int p = 0; p < n; ++p) {
    const sv_mesh *s = pieces[p];
    const uint8_t *g = drop_ghosts ? sv_mesh_cell_ghosts(s) : NULL;
    for (int64_t c = 0; c < s->ncells; ++c) {
      if (g && (g[c] & SV_GHOST_DUPLICATE_CELL)) {
        dropped++;
        continue;
      }
      ncells++;
      nconn += s->cell_offsets[c + 1] - s->cell_offsets[c];
    }
  }

  SV_TRY(st, sv_mesh_create(&m), done);
  SV_TRY(st, sv_mesh_alloc_points(m, npoints), done);
  SV_TRY(st, sv_mesh_alloc_cells(m, ncells, nconn), done);
  if (by_gid)
    SV_TRY(st, SV_ALLOC(m->global_point_ids, (size_t)npoints, "global point ids"), done);
  for (int64_t i = 0; i < npoints; ++i) {
    const sv_mesh *s = pieces[rep[2 * i]];
    memcpy(&m->points[3 * i], &s->points[3 * rep[2 * i + 1]], 3 * sizeof(double));
    if (by_gid)
      m->global_point_ids[i] = s->global_point_ids[rep[2 * i + 1]];
  }
  int64_t c_out = 0, k_out = 0;
  for (int p = 0; p < n; ++p) {
    const sv_mesh *s = pieces[p];
    const uint8_t *g = drop_ghosts ? sv_mesh_cell_ghosts(s) : NULL;
    for (int64_t c = 0; c < s->ncells; ++c) {
      if (g && (g[c] & SV_GHOST_DUPLICATE_CELL))
        continue;
      m->cell_types[c_out] = s->cell_types[c];
      for (int64_t j = s->cell_offsets[c]; j < s->cell_offsets[c + 1]; ++j)
        m->cell_conn[k_out++] = point_map[p][s->cell_conn[j]];
      m->cell_offsets[++c_out] = k_out;
    }
  }

  /* Arrays present in every piece alike. */
  for (int i = 0; i < pieces[0]->narrays; ++i) {
    const sv_array *a0 = pieces[0]->arrays[i];
    int everywhere = 1;
    for (int p = 1; p < n; ++p)
      everywhere &= array_matches(a0, sv_mesh_find_array(pieces[p], a0->name, (int)a0->assoc));
    if (!everywhere) {
      SV_WARN("%s: %s array '%s' is not in every piece with the same type; left out", name,
              a0->assoc == SV_POINT_DATA ? "point" : "cell", a0->name);
      continue;
    }
    sv_array *d;
    SV_TRY(st, sv_mesh_add_array(m, a0->name, a0->assoc, a0->type, a0->ncomp, &d), done);
    if (a0->assoc == SV_POINT_DATA) {
      for (int64_t q = 0; q < npoints; ++q) {
        const sv_mesh *s = pieces[rep[2 * q]];
        copy_tuple(d, q, sv_mesh_find_array(s, a0->name, SV_POINT_DATA), rep[2 * q + 1]);
      }
    } else {
      int64_t co = 0;
      for (int p = 0; p < n; ++p) {
        const sv_mesh *s = pieces[p];
        const sv_array *sa = sv_mesh_find_array(s, a0->name, SV_CELL_DATA);
        const uint8_t *g = drop_ghosts ? sv_mesh_cell_ghosts(s) : NULL;
        for (int64_t c = 0; c < s->ncells; ++c)
          if (!(g && (g[c] & SV_GHOST_DUPLICATE_CELL)))
            copy_tuple(d, co++, sa, c);
      }
    }
    /* Once all pieces are merged, nothing is a duplicate of another piece's point any more. */
    if (drop_ghosts && a0->assoc == SV_POINT_DATA && a0->type == SV_UINT8 && a0->ncomp == 1 &&
        strcmp(a0->name, "vtkGhostType") == 0)
      for (int64_t q = 0; q < npoints; ++q)
        ((uint8_t *)d->data)[q] &= (uint8_t)~SV_GHOST_DUPLICATE_POINT;
  }

  m->time = pieces[0]->time;
  m->has_time = pieces[0]->has_time;
  m->piece = 0;
  m->npieces = 1;
  for (int p = 0; p < n; ++p) {
    m->skipped.lower_dimensional += pieces[p]->skipped.lower_dimensional;
    m->skipped.polyhedra += pieces[p]->skipped.polyhedra;
    m->skipped.quadratic += pieces[p]->skipped.quadratic;
    m->skipped.ghost_duplicates += pieces[p]->skipped.ghost_duplicates;
  }
  m->skipped.ghost_duplicates += dropped;

  if (dropped > 0 && !by_gid) {
    /* Points only the dropped ghost cells used are left over; remove them. */
    uint8_t *keep = NULL;
    SV_TRY(st, SV_ALLOC(keep, (size_t)m->ncells, "a cell mask"), done);
    memset(keep, 1, (size_t)m->ncells);
    st = sv_mesh_extract_cells(m, keep);
    free(keep);
    if (st != SV_OK)
      goto done;
  }
  if (!drop_ghosts && by_gid && n > 1) { /* some pieces, not all: keep the overlap, once */
    int64_t twins = 0;
    SV_TRY(st, drop_twins(m, &twins), done);
    m->skipped.ghost_duplicates += twins;
  }
  *out = m;
  m = NULL;
done:
  if (point_map)
    for (int p = 0; p < n; ++p)
      free(point_map[p]);
  free(point_map);
  free(rep);
  sv_mesh_destroy(&m);
  return st;
}

sv_status sv_mesh_extract_cells(sv_mesh *m, const uint8_t *keep)
{
  int64_t *pmap = NULL;
  SV_CALL(SV_ALLOC(pmap, (size_t)m->npoints + 1, "a point map"));
  for (int64_t i = 0; i < m->npoints; ++i)
    pmap[i] = -1;
  int64_t nc = 0, nk = 0;
  for (int64_t c = 0; c < m->ncells; ++c) {
    if (!keep[c])
      continue;
    for (int64_t j = m->cell_offsets[c]; j < m->cell_offsets[c + 1]; ++j)
      pmap[m->cell_conn[j]] = 0;
  }
  int64_t np = 0;
  for (int64_t i = 0; i < m->npoints; ++i)
    if (pmap[i] == 0)
      pmap[i] = np++;
  /* Compact in place: new index <= old index for points, cells and connectivity. */
  for (int64_t i = 0; i < m->npoints; ++i)
    if (pmap[i] >= 0) {
      memmove(&m->points[3 * pmap[i]], &m->points[3 * i], 3 * sizeof(double));
      if (m->global_point_ids)
        m->global_point_ids[pmap[i]] = m->global_point_ids[i];
    }
  for (int a = 0; a < m->narrays; ++a) {
    sv_array *arr = m->arrays[a];
    size_t w = sv_scalar_size(arr->type) * (size_t)arr->ncomp;
    char *d = arr->data;
    if (arr->assoc == SV_POINT_DATA) {
      for (int64_t i = 0; i < m->npoints; ++i)
        if (pmap[i] >= 0)
          memmove(d + (size_t)pmap[i] * w, d + (size_t)i * w, w);
      arr->ntuples = np;
    } else {
      int64_t o = 0;
      for (int64_t c = 0; c < m->ncells; ++c)
        if (keep[c])
          memmove(d + (size_t)(o++) * w, d + (size_t)c * w, w);
      arr->ntuples = o;
    }
  }
  nc = 0;
  int64_t begin = 0;
  for (int64_t c = 0; c < m->ncells; ++c) {
    int64_t end = m->cell_offsets[c + 1]; /* read before slot c+1 can be overwritten */
    if (keep[c]) {
      m->cell_types[nc] = m->cell_types[c];
      for (int64_t j = begin; j < end; ++j)
        m->cell_conn[nk++] = pmap[m->cell_conn[j]];
      m->cell_offsets[++nc] = nk;
    }
    begin = end;
  }
  m->ncells = nc;
  m->npoints = np;
  free(pmap);
  return SV_OK;
}
