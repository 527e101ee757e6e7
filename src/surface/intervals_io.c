/* The interval structure as bytes, for the volume store (supervox/surface.h): a header (what it
 * was built on), then the low ends, high ends and cells, little-endian as in memory. Decoding
 * checks everything a damaged or foreign file could get wrong before anything uses it. */
#include "supervox/surface.h"

#include "core/alloc.h"
#include "surface/surface_impl.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static const char intervals_magic[8] = {'S', 'V', 'I', 'V', 'A', 'L', 'S', '1'};

typedef struct intervals_header {
  char magic[8];
  int64_t ncells, npoints, n, nonfinite;
  int64_t comp;
  double flo, fhi;
} intervals_header;

sv_status sv_intervals_encode(const sv_intervals *iv, void **bytes, size_t *size)
{
  *bytes = NULL;
  *size = 0;
  const size_t n = (size_t)iv->n, total = sizeof(intervals_header) + n * (2 * sizeof(float) + sizeof(int64_t));
  unsigned char *buf = NULL;
  SV_CALL(SV_ALLOC(buf, total, "an encoded interval structure"));
  intervals_header h;
  memset(&h, 0, sizeof h);
  memcpy(h.magic, intervals_magic, sizeof h.magic);
  h.ncells = iv->ncells, h.npoints = iv->npoints, h.n = iv->n, h.nonfinite = iv->nonfinite;
  h.comp = iv->comp, h.flo = iv->flo, h.fhi = iv->fhi;
  memcpy(buf, &h, sizeof h);
  unsigned char *p = buf + sizeof h;
  if (n) {
    memcpy(p, iv->lo, n * sizeof(float));
    memcpy(p + n * sizeof(float), iv->hi, n * sizeof(float));
    memcpy(p + 2 * n * sizeof(float), iv->cell, n * sizeof(int64_t));
  }
  *bytes = buf;
  *size = total;
  return SV_OK;
}

sv_status sv_intervals_decode(const sv_mesh *m, int comp, const void *bytes, size_t size, sv_intervals **out)
{
  *out = NULL;
  intervals_header h;
  SV_CHECK(size >= sizeof h, SV_ERR_CORRUPT, "an interval structure of %zu bytes: shorter than its header", size);
  memcpy(&h, bytes, sizeof h);
  SV_CHECK(!memcmp(h.magic, intervals_magic, sizeof h.magic), SV_ERR_CORRUPT,
           "not an interval structure (or one of another version)");
  SV_CHECK(h.ncells == m->ncells && h.npoints == m->npoints, SV_ERR_CORRUPT,
           "an interval structure of %lld cells and %lld points, not this mesh's %lld and %lld", (long long)h.ncells,
           (long long)h.npoints, (long long)m->ncells, (long long)m->npoints);
  SV_CHECK(h.comp == comp, SV_ERR_CORRUPT, "an interval structure of component %lld, not %d", (long long)h.comp, comp);
  SV_CHECK(h.n >= 0 && h.n <= h.ncells && h.nonfinite >= 0 && h.nonfinite <= h.ncells &&
               size == sizeof h + (size_t)h.n * (2 * sizeof(float) + sizeof(int64_t)),
           SV_ERR_CORRUPT, "an interval structure of %zu bytes for %lld cells: not its size", size, (long long)h.n);
  const size_t n = (size_t)h.n;
  const unsigned char *p = (const unsigned char *)bytes + sizeof h;
  sv_intervals *iv = NULL;
  sv_status st = SV_CALLOC(iv, 1, "an interval structure");
  if (st == SV_OK)
    st = SV_ALLOC(iv->lo, n + 1, "cell ranges");
  if (st == SV_OK)
    st = SV_ALLOC(iv->hi, n + 1, "cell ranges");
  if (st == SV_OK)
    st = SV_ALLOC(iv->cell, n + 1, "cell ranges");
  if (st != SV_OK) {
    sv_intervals_destroy(&iv);
    return st;
  }
  if (n) {
    memcpy(iv->lo, p, n * sizeof(float));
    memcpy(iv->hi, p + n * sizeof(float), n * sizeof(float));
    memcpy(iv->cell, p + 2 * n * sizeof(float), n * sizeof(int64_t));
  }
  iv->ncells = h.ncells, iv->npoints = h.npoints, iv->n = h.n, iv->nonfinite = h.nonfinite;
  iv->comp = comp, iv->flo = h.flo, iv->fhi = h.fhi;
  /* sorted by the low end, every range a range, every cell one of the mesh's and there once */
  int64_t bad = -1;
  uint8_t *seen = NULL;
  st = SV_CALLOC(seen, (size_t)h.ncells + 1, "cell marks");
  for (int64_t i = 0; st == SV_OK && i < h.n && bad < 0; ++i) {
    const int64_t c = iv->cell[i];
    if (!(iv->lo[i] <= iv->hi[i]) || (i && !(iv->lo[i - 1] <= iv->lo[i])) || c < 0 || c >= h.ncells || seen[c]++)
      bad = i;
  }
  free(seen);
  if (st == SV_OK && (bad >= 0 || !(h.flo <= h.fhi || (isinf(h.flo) && isinf(h.fhi)))))
    st = sv_error(SV_ERR_CORRUPT, "an interval structure whose cell %lld (of %lld) is out of order or no cell of the mesh",
                  (long long)bad, (long long)h.n);
  if (st != SV_OK) {
    sv_intervals_destroy(&iv);
    return st;
  }
  *out = iv;
  return SV_OK;
}
