/* The interval structure as bytes, for the volume store (supervox/surface.h): a header (what it
 * was built on), then the low ends, high ends and cells, little-endian as in memory. Decoding
 * checks the bytes against the mesh and the field themselves (the cells listed and their ranges
 * as the builder makes them, to a 64-bit sum of mixes; the field's range recomputed), so bytes
 * that are not this field's structure are refused; a pass over the cells, without the sort. */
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

/* A cell's id and rounded range mixed into 64 bits (splitmix64 steps). */
static inline uint64_t mix(uint64_t x)
{
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

static inline uint64_t entry_mix(int64_t c, float lo, float hi)
{
  uint32_t a, b;
  memcpy(&a, &lo, 4);
  memcpy(&b, &hi, 4);
  return mix(mix(mix((uint64_t)c) ^ a) ^ ((uint64_t)b << 17));
}

/* Whether iv is the structure sv_intervals_build makes of field (component comp) on m: the
 * visible, non-ghost cells with finite corners, as many as listed, the others counted, and the
 * listed (cell, range) pairs those cells' own rounded ranges — compared as sums of their 64-bit
 * mixes, both in one pass each, in memory order (no lookup by cell) — and the field's range
 * recomputed. 0 when not. */
static sv_status check_against(const sv_mesh *m, const sv_array *field, sv_intervals *iv, int *ok)
{
  const double *f;
  double *owned;
  *ok = 0;
  SV_CALL(surface_field_values(m, field, iv->comp, &f, &owned));
  const uint8_t *ghosts = sv_mesh_cell_ghosts(m);
  int64_t listed = 0, nonfinite = 0;
  uint64_t want = 0, have = 0;
#pragma omp parallel for schedule(static) reduction(+ : listed, nonfinite, want)
  for (int64_t c = 0; c < m->ncells; ++c) {
    double l, h;
    if (ghosts && (ghosts[c] & (SV_GHOST_DUPLICATE_CELL | SV_GHOST_HIDDEN_CELL)))
      continue;
    if (!surface_cell_range(m, f, c, &l, &h)) {
      ++nonfinite;
      continue;
    }
    want += entry_mix(c, surface_below(l), surface_above(h));
    ++listed;
  }
#pragma omp parallel for schedule(static) reduction(+ : have)
  for (int64_t i = 0; i < iv->n; ++i)
    have += entry_mix(iv->cell[i], iv->lo[i], iv->hi[i]);
  *ok = listed == iv->n && nonfinite == iv->nonfinite && want == have;
  surface_finite_range(f, m->npoints, &iv->flo, &iv->fhi);
  free(owned);
  return SV_OK;
}

sv_status sv_intervals_decode(const sv_mesh *m, const sv_array *field, int comp, const void *bytes, size_t size,
                              sv_intervals **out)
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
  SV_CHECK(field && field->assoc == SV_POINT_DATA && field->ntuples == m->npoints && comp < field->ncomp, SV_ERR_ARG,
           "an interval structure is of a point array of the mesh");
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
  /* sorted by the low end, every range a range, every cell one of the mesh's */
  int64_t bad = INT64_MAX;
#pragma omp parallel for schedule(static) reduction(min : bad)
  for (int64_t i = 0; i < h.n; ++i) {
    const int64_t c = iv->cell[i];
    if (!(iv->lo[i] <= iv->hi[i]) || (i && !(iv->lo[i - 1] <= iv->lo[i])) || c < 0 || c >= h.ncells)
      bad = i < bad ? i : bad;
  }
  int same = 0;
  if (bad != INT64_MAX)
    st = sv_error(SV_ERR_CORRUPT, "an interval structure whose cell %lld (of %lld) is out of order or no cell of the mesh",
                  (long long)bad, (long long)h.n);
  else if ((st = check_against(m, field, iv, &same)) == SV_OK && !same)
    st = sv_error(SV_ERR_CORRUPT,
                  "an interval structure that is not the field's: its cells or their ranges differ from '%s' on "
                  "these cells",
                  field->name);
  if (st != SV_OK) {
    sv_intervals_destroy(&iv);
    return st;
  }
  *out = iv;
  return SV_OK;
}
