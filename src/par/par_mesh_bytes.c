/* A mesh as one run of bytes, to send it to another rank: counts, then points, cells, global
 * ids and arrays, each in native byte order (both ends are the same build). */
#include "par/par_impl.h"

#include "core/alloc.h"

#include <stdlib.h>
#include <string.h>

typedef struct mesh_header {
  int64_t npoints, ncells, nconn, has_gids;
  int32_t narrays, piece, npieces, has_time;
  double time;
} mesh_header;

typedef struct array_header {
  int64_t ntuples;
  int32_t name_bytes, assoc, type, ncomp;
} array_header;

static size_t array_bytes(const sv_array *a)
{
  return sizeof(array_header) + strlen(a->name) + sv_scalar_size(a->type) * (size_t)a->ncomp * (size_t)a->ntuples;
}

static char *put(char *p, const void *src, size_t n)
{
  if (n)
    memcpy(p, src, n);
  return p + n;
}

sv_status par_mesh_pack(const sv_mesh *m, void **bytes, size_t *size)
{
  *bytes = NULL;
  *size = 0;
  const mesh_header h = {m->npoints, m->ncells, m->ncells ? m->cell_offsets[m->ncells] : 0, m->global_point_ids != NULL,
                         m->narrays, m->piece, m->npieces, m->has_time, m->time};
  size_t n = sizeof h + sizeof(double) * 3 * (size_t)h.npoints + (size_t)h.ncells +
             sizeof(int64_t) * ((size_t)h.ncells + 1 + (size_t)h.nconn) + (h.has_gids ? sizeof(int64_t) * (size_t)h.npoints : 0);
  for (int a = 0; a < m->narrays; ++a)
    n += array_bytes(m->arrays[a]);
  char *buf = NULL;
  SV_CALL(SV_ALLOC(buf, n, "a mesh to send"));
  char *p = put(buf, &h, sizeof h);
  p = put(p, m->points, sizeof(double) * 3 * (size_t)h.npoints);
  p = put(p, m->cell_types, (size_t)h.ncells);
  if (h.ncells)
    p = put(p, m->cell_offsets, sizeof(int64_t) * ((size_t)h.ncells + 1));
  else {
    const int64_t zero = 0;
    p = put(p, &zero, sizeof zero);
  }
  p = put(p, m->cell_conn, sizeof(int64_t) * (size_t)h.nconn);
  if (h.has_gids)
    p = put(p, m->global_point_ids, sizeof(int64_t) * (size_t)h.npoints);
  for (int a = 0; a < m->narrays; ++a) {
    const sv_array *x = m->arrays[a];
    const array_header ah = {x->ntuples, (int32_t)strlen(x->name), (int32_t)x->assoc, (int32_t)x->type, x->ncomp};
    p = put(p, &ah, sizeof ah);
    p = put(p, x->name, (size_t)ah.name_bytes);
    p = put(p, x->data, sv_scalar_size(x->type) * (size_t)x->ncomp * (size_t)x->ntuples);
  }
  *bytes = buf;
  *size = n;
  return SV_OK;
}

/* Reads n bytes at *p if they are there. */
static int take(const char **p, const char *end, void *dst, size_t n)
{
  if ((size_t)(end - *p) < n)
    return 0;
  if (n)
    memcpy(dst, *p, n);
  *p += n;
  return 1;
}

sv_status par_mesh_unpack(const void *bytes, size_t size, const char *name, sv_mesh **out)
{
  *out = NULL;
  const char *p = bytes, *end = p + size;
  mesh_header h;
  SV_CHECK(take(&p, end, &h, sizeof h) && h.npoints >= 0 && h.ncells >= 0 && h.nconn >= 0 && h.narrays >= 0,
           SV_ERR_FORMAT, "%s: a mesh message with a bad header", name);
  /* every count is bounded by the message: no allocation beyond what arrived */
  SV_CHECK((uint64_t)h.npoints <= size / 24 && (uint64_t)h.ncells <= size && (uint64_t)h.nconn <= size / 8,
           SV_ERR_FORMAT, "%s: a mesh message shorter than its counts", name);
  sv_mesh *m = NULL;
  sv_status st = SV_OK;
  SV_TRY(st, sv_mesh_create(&m), fail);
  SV_TRY(st, sv_mesh_alloc_points(m, h.npoints), fail);
  SV_TRY(st, sv_mesh_alloc_cells(m, h.ncells, h.nconn), fail);
  int ok = take(&p, end, m->points, sizeof(double) * 3 * (size_t)h.npoints) &&
           take(&p, end, m->cell_types, (size_t)h.ncells) &&
           take(&p, end, m->cell_offsets, sizeof(int64_t) * ((size_t)h.ncells + 1)) &&
           take(&p, end, m->cell_conn, sizeof(int64_t) * (size_t)h.nconn);
  if (ok && h.has_gids) {
    SV_TRY(st, SV_ALLOC(m->global_point_ids, (size_t)(h.npoints ? h.npoints : 1), "global point ids"), fail);
    ok = take(&p, end, m->global_point_ids, sizeof(int64_t) * (size_t)h.npoints);
  }
  for (int a = 0; ok && a < h.narrays; ++a) {
    array_header ah;
    char aname[256];
    ok = take(&p, end, &ah, sizeof ah) && ah.name_bytes > 0 && ah.name_bytes < (int32_t)sizeof aname &&
         take(&p, end, aname, (size_t)ah.name_bytes) && ah.type >= SV_INT8 && ah.type <= SV_FLOAT64 &&
         ah.ncomp >= 1 && ah.ncomp <= SV_MAX_COMPONENTS && (ah.assoc == SV_POINT_DATA || ah.assoc == SV_CELL_DATA) &&
         ah.ntuples == (ah.assoc == SV_POINT_DATA ? h.npoints : h.ncells);
    if (!ok)
      break;
    aname[ah.name_bytes] = '\0';
    sv_array *x;
    SV_TRY(st, sv_mesh_add_array(m, aname, (sv_assoc)ah.assoc, (sv_scalar_type)ah.type, ah.ncomp, &x), fail);
    ok = take(&p, end, x->data, sv_scalar_size(x->type) * (size_t)x->ncomp * (size_t)x->ntuples);
  }
  if (!ok || p != end) {
    st = sv_error(SV_ERR_FORMAT, "%s: a mesh message of %zu bytes does not match its counts", name, size);
    goto fail;
  }
  m->piece = h.piece;
  m->npieces = h.npieces;
  m->has_time = h.has_time;
  m->time = h.time;
  SV_TRY(st, sv_mesh_validate(m, name), fail);
  *out = m;
  return SV_OK;
fail:
  sv_mesh_destroy(&m);
  return st;
}
