/* A uniform grid of bins over the cells (supervox/surface.h): each visible, non-ghost cell in
 * the bin of its box's centre, each bin the box of its cells and each
 * cell its box in 8 bits a side within its bin's (rounded outwards), so a slice reads only the
 * cells of the bins it passes through and then the corners of the cells whose boxes it meets. */
#include "core/alloc.h"
#include "surface/slice_impl.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

struct sv_cell_bins {
  int64_t ncells, npoints; /* of the mesh it was built on */
  int n[3];
  int64_t nbins;
  int64_t *start;          /* bin b's cells: cells[start[b] .. start[b + 1]), increasing */
  int64_t *cells;
  double *box;             /* 6 a bin: lo, then hi (an empty bin: lo > hi) */
  uint8_t *cell_box;       /* 6 a cell of cells[]: lo, hi in 255ths of its bin's box (rounded outwards) */
  double scale;            /* the diagonal of the points' box */
  int everything;          /* a box too large to measure (its extent overflows): every cell a candidate */
};

enum { CELLS_PER_BIN = 64 };

/* Cell c's box; 0 when a corner is not finite. */
static int cell_box(const sv_mesh *m, int64_t c, double lo[3], double hi[3])
{
  const int64_t *v = &m->cell_conn[m->cell_offsets[c]];
  const int nv = (int)(m->cell_offsets[c + 1] - m->cell_offsets[c]);
  int finite = 1;
  for (int j = 0; j < 3; ++j)
    lo[j] = INFINITY, hi[j] = -INFINITY;
  for (int k = 0; k < nv; ++k)
    for (int j = 0; j < 3; ++j) {
      const double x = m->points[3 * v[k] + j];
      finite &= x - x == 0;
      lo[j] = x < lo[j] ? x : lo[j];
      hi[j] = x > hi[j] ? x : hi[j];
    }
  return finite;
}

/* The bins along each axis: about ncells / CELLS_PER_BIN in all, shared by the box's extents (an
 * extent below a thousandth of the largest counted as that: a thin mesh gets no more bins). */
static void bin_counts(const double lo[3], const double hi[3], int64_t ncells, int n[3])
{
  const double want = fmax(1, (double)ncells / CELLS_PER_BIN);
  double e[3], vol = 1, emax = 0;
  int dims = 0;
  for (int j = 0; j < 3; ++j)
    e[j] = hi[j] - lo[j], emax = fmax(emax, e[j]);
  for (int j = 0; j < 3; ++j)
    if (e[j] > 0)
      vol *= fmax(e[j], 1e-3 * emax), ++dims;
  const double per = dims ? pow(want / vol, 1.0 / dims) : 0; /* bins a unit of length */
  for (int j = 0; j < 3; ++j)
    n[j] = e[j] > 0 ? (int)fmin(1024, fmax(1, floor(e[j] * per + 0.5))) : 1;
  while ((double)n[0] * n[1] * n[2] > 4 * want + 8) { /* never many more than asked */
    const int k = n[0] >= n[1] && n[0] >= n[2] ? 0 : n[1] >= n[2] ? 1 : 2;
    n[k] = (n[k] + 1) / 2;
  }
}

double slice_points_box(const sv_mesh *m, double lo[3], double hi[3])
{
  double x0 = INFINITY, y0 = INFINITY, z0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY, z1 = -INFINITY;
#pragma omp parallel for schedule(static) reduction(min : x0, y0, z0) reduction(max : x1, y1, z1)
  for (int64_t i = 0; i < m->npoints; ++i) { /* each coordinate that is finite */
    const double *p = &m->points[3 * i];
    if (p[0] - p[0] == 0)
      x0 = p[0] < x0 ? p[0] : x0, x1 = p[0] > x1 ? p[0] : x1;
    if (p[1] - p[1] == 0)
      y0 = p[1] < y0 ? p[1] : y0, y1 = p[1] > y1 ? p[1] : y1;
    if (p[2] - p[2] == 0)
      z0 = p[2] < z0 ? p[2] : z0, z1 = p[2] > z1 ? p[2] : z1;
  }
  lo[0] = x0, lo[1] = y0, lo[2] = z0, hi[0] = x1, hi[1] = y1, hi[2] = z1;
  double e[3], big = 0;
  for (int j = 0; j < 3; ++j)
    e[j] = hi[j] > lo[j] ? hi[j] - lo[j] : 0, big = fmax(big, e[j]);
  if (!(big > 0) || !isfinite(big))
    return 0; /* one point, none, or a box whose extent overflows */
  const double d = big * sqrt((e[0] / big) * (e[0] / big) + (e[1] / big) * (e[1] / big) + (e[2] / big) * (e[2] / big));
  return isfinite(d) ? d : 0;
}

sv_status sv_cell_bins_build(const sv_mesh *m, sv_cell_bins **out)
{
  *out = NULL;
  double lo[3], hi[3];
  sv_cell_bins *b = calloc(1, sizeof *b);
  SV_CHECK(b, SV_ERR_NOMEM, "out of memory for cell bins");
  b->ncells = m->ncells, b->npoints = m->npoints;
  b->scale = slice_points_box(m, lo, hi);
  int wide = 0; /* an extent that overflows: one bin, every cell a candidate */
  for (int j = 0; j < 3; ++j)
    wide |= !(hi[j] >= lo[j]) || !isfinite(hi[j] - lo[j]) || !isfinite((hi[j] - lo[j]) / 255);
  b->everything = wide;
  if (!(b->scale > 0) || wide)
    for (int j = 0; j < 3; ++j)
      lo[j] = hi[j] = 0;
  bin_counts(lo, hi, m->ncells, b->n);
  b->nbins = (int64_t)b->n[0] * b->n[1] * b->n[2];
  int32_t *bin = NULL;
  sv_status st = SV_ALLOC(bin, (size_t)m->ncells + 1, "cell bins");
  if (st == SV_OK)
    st = SV_CALLOC(b->start, (size_t)b->nbins + 2, "cell bins");
  if (st == SV_OK)
    st = SV_ALLOC(b->box, 6 * (size_t)b->nbins, "cell bin boxes");
  if (st != SV_OK) {
    free(bin);
    sv_cell_bins_destroy(&b);
    return st;
  }
  const uint8_t *ghosts = sv_mesh_cell_ghosts(m);
#pragma omp parallel for schedule(static)
  for (int64_t c = 0; c < m->ncells; ++c) {
    double clo[3], chi[3];
    bin[c] = -1; /* a ghost (another piece's), hidden, or with a point not finite: in no bin */
    if ((ghosts && (ghosts[c] & (SV_GHOST_DUPLICATE_CELL | SV_GHOST_HIDDEN_CELL))) || !cell_box(m, c, clo, chi))
      continue;
    int64_t at = 0;
    for (int j = 2; j >= 0; --j) {
      const double u = hi[j] > lo[j] ? (0.5 * (clo[j] + chi[j]) - lo[j]) / (hi[j] - lo[j]) : 0;
      const int k = (int)fmin(b->n[j] - 1, fmax(0, floor(u * b->n[j])));
      at = at * b->n[j] + k;
    }
    bin[c] = (int32_t)at;
  }
  int64_t kept = 0;
  for (int64_t c = 0; c < m->ncells; ++c)
    if (bin[c] >= 0)
      ++b->start[bin[c] + 2], ++kept;
  for (int64_t q = 0; q < b->nbins; ++q)
    b->start[q + 2] += b->start[q + 1];
  st = SV_ALLOC(b->cells, (size_t)kept + 1, "cell bins");
  if (st != SV_OK) {
    free(bin);
    sv_cell_bins_destroy(&b);
    return st;
  }
  for (int64_t c = 0; c < m->ncells; ++c) /* start[q + 1] runs over bin q: cells stay increasing */
    if (bin[c] >= 0)
      b->cells[b->start[bin[c] + 1]++] = c;
  free(bin);
  st = SV_ALLOC(b->cell_box, 6 * (size_t)kept + 1, "cell boxes");
  if (st != SV_OK) {
    sv_cell_bins_destroy(&b);
    return st;
  }
#pragma omp parallel for schedule(dynamic, 256)
  for (int64_t q = 0; q < b->nbins; ++q) {
    double blo[3] = {INFINITY, INFINITY, INFINITY}, bhi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (int64_t i = b->start[q]; i < b->start[q + 1]; ++i) {
      double clo[3], chi[3];
      cell_box(m, b->cells[i], clo, chi);
      for (int j = 0; j < 3; ++j)
        blo[j] = fmin(blo[j], clo[j]), bhi[j] = fmax(bhi[j], chi[j]);
    }
    for (int j = 0; j < 3; ++j)
      b->box[6 * q + j] = b->start[q] < b->start[q + 1] ? blo[j] : 1, /* empty: lo > hi */
          b->box[6 * q + 3 + j] = b->start[q] < b->start[q + 1] ? bhi[j] : 0;
    for (int64_t i = b->start[q]; i < b->start[q + 1]; ++i) {
      double clo[3], chi[3];
      cell_box(m, b->cells[i], clo, chi);
      uint8_t *qb = &b->cell_box[6 * i];
      for (int j = 0; j < 3; ++j) {
        const double lo = b->box[6 * q + j], step = (b->box[6 * q + 3 + j] - lo) / 255;
        qb[j] = step > 0 ? (uint8_t)fmax(0, fmin(255, floor((clo[j] - lo) / step))) : 0;
        qb[3 + j] = step > 0 ? (uint8_t)fmax(0, fmin(255, ceil((chi[j] - lo) / step))) : 255;
      }
    }
  }
  *out = b;
  return SV_OK;
}

void sv_cell_bins_destroy(sv_cell_bins **bp)
{
  if (!bp || !*bp)
    return;
  free((*bp)->start);
  free((*bp)->cells);
  free((*bp)->box);
  free((*bp)->cell_box);
  free(*bp);
  *bp = NULL;
}

size_t sv_cell_bins_bytes(const sv_cell_bins *b)
{
  return b ? sizeof *b + sizeof(int64_t) * (size_t)(b->nbins + 2 + b->start[b->nbins]) +
                 sizeof(double) * 6 * (size_t)b->nbins + 6 * (size_t)b->start[b->nbins]
           : 0;
}

int cell_bins_fit(const sv_cell_bins *b, const sv_mesh *m) { return b->ncells == m->ncells && b->npoints == m->npoints; }

double cell_bins_scale(const sv_cell_bins *b) { return b->scale; }

/* Bin q's cells whose boxes the slice may meet, into out (increasing); their count. A plane's
 * reach over a cell's box is linear in its 8-bit corners: its least and most from the bin's
 * corner in steps along each axis. */
static int64_t bin_candidates(const sv_cell_bins *b, int64_t q, const slice_shape *s, double margin, int64_t *out)
{
  const double *box = &b->box[6 * q];
  double step[3];
  for (int j = 0; j < 3; ++j)
    step[j] = (box[3 + j] - box[j]) / 255;
  int64_t n = 0;
  if (b->everything) { /* boxes too large to measure: every cell goes to the cut's own test */
    for (int64_t i = b->start[q]; i < b->start[q + 1]; ++i)
      out[n++] = b->cells[i];
    return n;
  }
  if (s->kind == SV_SLICE_PLANE) {
    const double lo[3] = {box[0], box[1], box[2]}, f0 = slice_value(s, lo);
    double d[3];
    int neg[3];
    for (int j = 0; j < 3; ++j)
      d[j] = s->u[j] * step[j], neg[j] = d[j] < 0;
    for (int64_t i = b->start[q]; i < b->start[q + 1]; ++i) {
      const uint8_t *qb = &b->cell_box[6 * i];
      double least = f0, most = f0;
      for (int j = 0; j < 3; ++j)
        least += d[j] * qb[3 * neg[j] + j], most += d[j] * qb[3 * !neg[j] + j];
      if (least <= margin && most >= -margin)
        out[n++] = b->cells[i];
    }
    return n;
  }
  for (int64_t i = b->start[q]; i < b->start[q + 1]; ++i) {
    const uint8_t *qb = &b->cell_box[6 * i];
    double lo[3], hi[3];
    for (int j = 0; j < 3; ++j) /* within rounding of the true box: margin covers it */
      lo[j] = box[j] + qb[j] * step[j], hi[j] = box[j] + qb[3 + j] * step[j];
    if (slice_meets_box_d(s, lo, hi, margin))
      out[n++] = b->cells[i];
  }
  return n;
}

/* LSD radix sort of n cell ids below ncells, 11 bits a pass (tmp: room for n more). */
static void sort_cells(int64_t *a, int64_t *tmp, int64_t n, int64_t ncells)
{
  int bits = 1;
  while (bits < 63 && ((int64_t)1 << bits) < ncells)
    ++bits;
  int64_t *from = a, *to = tmp;
  for (int shift = 0; shift < bits; shift += 11) {
    int64_t count[2049] = {0};
    for (int64_t i = 0; i < n; ++i)
      ++count[((from[i] >> shift) & 2047) + 1];
    for (int d = 0; d < 2048; ++d)
      count[d + 1] += count[d];
    for (int64_t i = 0; i < n; ++i)
      to[count[(from[i] >> shift) & 2047]++] = from[i];
    int64_t *t = from;
    from = to, to = t;
  }
  if (from != a)
    memcpy(a, from, sizeof *a * (size_t)n);
}

/* Bins [q0, q1) the slice meets into met; their cells' count. */
static int64_t run_bins(const sv_cell_bins *b, int64_t q0, int64_t q1, const slice_shape *s, double margin, int64_t *met,
                        int64_t *nmet)
{
  int64_t nm = 0, cells = 0;
  for (int64_t q = q0; q < q1; ++q) {
    const double *box = &b->box[6 * q];
    if (box[0] <= box[3] && (b->everything || slice_meets_box_d(s, box, box + 3, margin))) {
      met[nm++] = q;
      cells += b->start[q + 1] - b->start[q];
    }
  }
  *nmet = nm;
  return cells;
}

sv_status cell_bins_candidates(const sv_cell_bins *b, const slice_shape *s, double margin, int64_t **cells, int64_t *n)
{
  *cells = NULL;
  *n = 0;
  /* the bins in runs: those met (each run at its own bins' place), then their cells written
   * compactly, one run after another (no memory but what they fill: fresh pages cost) */
  enum { RUNS = 64 };
  int64_t room[RUNS + 1] = {0}, nmet[RUNS], got[RUNS];
  int64_t *met = NULL, *out = NULL;
  SV_CALL(SV_ALLOC(met, (size_t)b->nbins + 1, "slice bins"));
#pragma omp parallel for schedule(dynamic, 1)
  for (int r = 0; r < RUNS; ++r) {
    const int64_t q0 = b->nbins * r / RUNS, q1 = b->nbins * (r + 1) / RUNS;
    room[r + 1] = run_bins(b, q0, q1, s, margin, met + q0, &nmet[r]);
  }
  for (int r = 0; r < RUNS; ++r)
    room[r + 1] += room[r];
  sv_status st = SV_ALLOC(out, 2 * (size_t)room[RUNS] + 1, "slice cells");
  if (st != SV_OK) {
    free(met);
    return st;
  }
#pragma omp parallel for schedule(dynamic, 1)
  for (int r = 0; r < RUNS; ++r) {
    const int64_t *mine = met + b->nbins * r / RUNS;
    int64_t k = 0;
    for (int64_t i = 0; i < nmet[r]; ++i) {
      if (i + 4 < nmet[r]) { /* the bins ahead fetched early: their reads overlap */
        __builtin_prefetch(&b->cell_box[6 * b->start[mine[i + 4]]]);
        __builtin_prefetch(&b->cells[b->start[mine[i + 4]]]);
      }
      k += bin_candidates(b, mine[i], s, margin, out + room[r] + k);
    }
    got[r] = k;
  }
  free(met);
  int64_t at = 0;
  for (int r = 0; r < RUNS; ++r) {
    memmove(out + at, out + room[r], sizeof *out * (size_t)got[r]);
    at += got[r];
  }
  sort_cells(out, out + room[RUNS], at, b->ncells);
  *cells = out;
  *n = at;
  return SV_OK;
}
