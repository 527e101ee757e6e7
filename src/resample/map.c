/* The sample -> (cell, parametric coordinates) map, built cell by cell. */
#include "supervox/resample.h"

#include "supervox/cell.h"
#include "supervox/log.h"

#include "core/alloc.h"
#include "resample/cell_samples.h"
#include "resample/map_impl.h"

#include <float.h>
#include <math.h>
#include <omp.h>
#include <string.h>

/* fmin/fmax are library calls (NaN rules); these are not, and no NaN reaches them here. */
#define MIN2(a, b) ((a) < (b) ? (a) : (b))
#define MAX2(a, b) ((a) > (b) ? (a) : (b))

/* Parametric tolerance for "inside", as the locator's: samples on shared faces and on the
 * boundary belong to a cell. */
#define MAP_TOL 1e-9

const sv_resample_stats *sv_resample_map_stats(const sv_resample_map *map) { return &map->stats; }
int sv_resample_map_blocks(const sv_resample_map *map) { return map->nblocks; }
int sv_resample_map_supervoxel(const sv_resample_map *map, int b) { return map->blocks[b].supervoxel; }

int64_t sv_resample_map_cell(const sv_resample_map *map, int b, int64_t s, float pc[3])
{
  const map_block *mb = &map->blocks[b];
  if (pc)
    memcpy(pc, &mb->pc[3 * s], 3 * sizeof(float));
  return mb->cell[s];
}

size_t sv_resample_map_bytes(const sv_resample_map *map)
{
  size_t n = 0;
  for (int b = 0; b < map->nblocks; ++b)
    n += (size_t)map->blocks[b].nsamples * (sizeof(int32_t) + 3 * sizeof(float));
  return n;
}

void sv_resample_map_destroy(sv_resample_map **mp)
{
  sv_resample_map *m = mp ? *mp : NULL;
  if (!m)
    return;
  free(m->cells);
  free(m->pcs);
  free(m->blocks);
  sv_layout_release(m->layout);
  free(m);
  *mp = NULL;
}

/* ---- binning cells into supervoxels ---- */

/* Supervoxels a box may touch: for automatic layouts through the lattice, else all boxes. */
typedef struct binner {
  const sv_layout *l;
  const int *block_of_sv; /* supervoxel id -> block index, or -1 when not filled */
  int counts[3];
  int64_t *starts[3];     /* lattice index where each supervoxel along an axis starts */
  int32_t *sv_at[3];      /* lattice index -> the supervoxel along the axis starting at or before it */
} binner;

/* The last supervoxel along axis d starting at or before position x (a table lookup by the
 * lattice index below x). */
static int axis_index(const binner *b, int d, double x)
{
  const sv_supervoxel *s0 = &b->l->sv[0];
  double idx = floor((x - s0->origin[d]) / s0->spacing[d]);
  const int64_t last = b->l->global_dims[d] - 1;
  const int64_t i = idx < 0 ? 0 : idx > (double)last ? last : (int64_t)idx;
  return b->sv_at[d][i];
}

/* Lookup tables from lattice index to supervoxel along each axis (uniform layouts). */
static void binner_init(binner *b, const sv_layout *l, const int *block_of_sv)
{
  memset(b, 0, sizeof *b);
  b->l = l;
  b->block_of_sv = block_of_sv;
  if (!l->uniform || l->n < 1)
    return;
  const int *n = l->counts;
  if ((int64_t)n[0] * n[1] * n[2] != l->n)
    return;
  for (int d = 0; d < 3; ++d) {
    b->counts[d] = n[d];
    b->starts[d] = malloc(sizeof(int64_t) * (size_t)n[d]);
    if (!b->starts[d]) {
      for (int e = 0; e < 3; ++e) {
        free(b->starts[e]);
        b->starts[e] = NULL;
      }
      return;
    }
  }
  for (int i = 0; i < n[0]; ++i)
    b->starts[0][i] = l->sv[i].offset[0];
  for (int j = 0; j < n[1]; ++j)
    b->starts[1][j] = l->sv[j * n[0]].offset[1];
  for (int k = 0; k < n[2]; ++k)
    b->starts[2][k] = l->sv[k * n[0] * n[1]].offset[2];
  for (int d = 0; d < 3; ++d) {
    b->sv_at[d] = malloc(sizeof(int32_t) * (size_t)l->global_dims[d]);
    if (!b->sv_at[d]) {
      for (int e = 0; e < 3; ++e) {
        free(b->starts[e]);
        free(b->sv_at[e]);
        b->starts[e] = NULL;
        b->sv_at[e] = NULL;
      }
      return; /* no table: every box is tested instead */
    }
    for (int64_t i = 0, a = 0; i < l->global_dims[d]; ++i) {
      while (a + 1 < n[d] && b->starts[d][a + 1] <= i)
        ++a;
      b->sv_at[d][i] = (int32_t)a;
    }
  }
}

static void binner_free(binner *b)
{
  for (int d = 0; d < 3; ++d) {
    free(b->starts[d]);
    free(b->sv_at[d]);
  }
}

typedef void (*block_visit)(int block, void *ctx);

/* Calls visit for each filled block whose box meets [lo, hi]: through the lattice for
 * automatic layouts, by testing every box otherwise. */
static void for_blocks_meeting(const binner *bn, const double lo[3], const double hi[3], block_visit visit, void *ctx)
{
  const sv_layout *l = bn->l;
  if (l->uniform && bn->starts[0] && bn->sv_at[0]) {
    int a0[3], a1[3];
    for (int d = 0; d < 3; ++d) {
      if (hi[d] < l->bounds[2 * d] || lo[d] > l->bounds[2 * d + 1])
        return;
      a0[d] = axis_index(bn, d, lo[d]);
      a1[d] = axis_index(bn, d, hi[d]);
      /* A box starting on a shared plane also meets the supervoxel before it (the plane's
       * samples belong to both). */
      const double plane = l->sv[0].origin[d] + (double)bn->starts[d][a0[d]] * l->sv[0].spacing[d];
      if (a0[d] > 0 && lo[d] <= plane)
        a0[d]--;
    }
    for (int k = a0[2]; k <= a1[2]; ++k)
      for (int j = a0[1]; j <= a1[1]; ++j)
        for (int i = a0[0]; i <= a1[0]; ++i) {
          const int blk = bn->block_of_sv[i + bn->counts[0] * (j + bn->counts[1] * k)];
          if (blk >= 0)
            visit(blk, ctx);
        }
    return;
  }
  for (int s = 0; s < l->n; ++s) {
    const sv_supervoxel *sv = &l->sv[s];
    const int blk = bn->block_of_sv[s];
    if (blk >= 0 && hi[0] >= sv->lo[0] && lo[0] <= sv->hi[0] && hi[1] >= sv->lo[1] && lo[1] <= sv->hi[1] &&
        hi[2] >= sv->lo[2] && lo[2] <= sv->hi[2])
      visit(blk, ctx);
  }
}

typedef struct bin_pairs {
  int32_t *block, *cell;
  int64_t n, cap;
} bin_pairs;

typedef struct bin_ctx {
  bin_pairs *pairs;
  int64_t *count; /* this thread's count per block */
  int32_t cell;
  int oom;
  const sv_layout *l;
  const sv_resample_map *map;
  const double *lo, *hi; /* the cell's padded box */
} bin_ctx;

static void pairs_free(bin_pairs *p, int n)
{
  for (int t = 0; p && t < n; ++t) {
    free(p[t].block);
    free(p[t].cell);
  }
  free(p);
}

/* From the lattice's origin, which is near lo and hi: their difference is exact even far from 0
 * (coordinates of 1e12), where origin + offset * spacing would round to a hundredth of a
 * spacing and lose the samples on a block's first face. */
static void sample_range(const sv_supervoxel *sv, int d, double lo, double hi, double pad, int64_t *a, int64_t *b)
{
  const double off = (double)sv->offset[d];
  double fa = ceil((lo - sv->origin[d] - pad) / sv->spacing[d] - off - 1e-9),
         fb = floor((hi - sv->origin[d] + pad) / sv->spacing[d] - off + 1e-9);
  *a = fa < 0 ? 0 : (int64_t)fa;
  *b = fb > sv->dims[d] - 1 ? sv->dims[d] - 1 : (int64_t)fb;
}

static void bin_visit(int blk, void *ctx)
{
  bin_ctx *c = ctx;
  /* a cell whose box holds none of the block's samples has nothing to give it (most cells, when
   * the lattice is coarser than the mesh); the box is padded more than fill_block's, so no cell
   * it would use is left out */
  const sv_supervoxel *sv = &c->l->sv[c->map->blocks[blk].supervoxel];
  for (int d = 0; d < 3; ++d) {
    const double pad = 1e-7 * (c->hi[d] - c->lo[d]) + 1e-11 * sv->spacing[d];
    int64_t i0, i1;
    sample_range(sv, d, c->lo[d], c->hi[d], pad, &i0, &i1);
    if (i0 > i1)
      return;
  }
  bin_pairs *p = c->pairs;
  if (p->n == p->cap) {
    int64_t cap = p->cap ? 2 * p->cap : 4096;
    int32_t *b = realloc(p->block, sizeof(int32_t) * (size_t)cap), *q = b ? realloc(p->cell, sizeof(int32_t) * (size_t)cap) : NULL;
    if (b)
      p->block = b;
    if (!b || !q) {
      c->oom = 1;
      return;
    }
    p->cell = q;
    p->cap = cap;
  }
  p->block[p->n] = blk;
  p->cell[p->n++] = c->cell;
  c->count[blk]++;
}

/* ---- locating the samples of one cell in one block ---- */

/* Sample index range [a, b] of the block along axis d covered by [lo, hi]; empty if a > b. */

/* Fills one block from its cell list, in cell order (cells with no volume leave no samples). */
static void fill_block(const sv_mesh *m, cell_scan *w, const int64_t *cells, int64_t ncells)
{
  for (int64_t q = 0; q < ncells; ++q) {
    const int64_t c = cells[q];
    const int type = m->cell_types[c];
    const double *corner = &m->points[3 * m->cell_conn[m->cell_offsets[c]]];
    double X[SV_CELL_MAX_NODES][3];
    const int nv = sv_mesh_cell_coords(m, c, corner, X);
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (int v = 0; v < nv; ++v)
      for (int d = 0; d < 3; ++d) {
        lo[d] = MIN2(lo[d], X[v][d] + corner[d]);
        hi[d] = MAX2(hi[d], X[v][d] + corner[d]);
      }
    int64_t r[3][2];
    int empty = 0;
    for (int d = 0; d < 3; ++d) {
      /* pad by the tolerance so samples on the cell's faces are tested */
      const double pad = 1e-7 * (hi[d] - lo[d]) + 1e-12 * w->sv->spacing[d];
      sample_range(w->sv, d, lo[d], hi[d], pad, &r[d][0], &r[d][1]);
      empty |= r[d][0] > r[d][1];
    }
    cell_affine a;
    if (empty || !cell_affine_init(type, (const double(*)[3])X, &a))
      continue;
    cell_samples(w, c, (const double(*)[3])X, &a, corner, (const int64_t(*)[2])r);
  }
}

/* Far from the origin a double resolves coordinates to |x| 2^-52: the file's points are already
 * rounded so, and cells of a size near that lose their shape. Resampling itself keeps full
 * precision there (local origins, cell_samples.c); the mesh must still be resolved. */
enum { RESOLUTION_WARN_PPM = 1000, RESOLUTION_REFUSE_PPM = 100000 };
static sv_status check_resolution(const sv_mesh *m)
{
  if (m->ncells == 0)
    return SV_OK;
  double b[6], far = 0, extent = 0;
  sv_mesh_bounds(m, b);
  for (int d = 0; d < 3; ++d) {
    far = MAX2(far, MAX2(fabs(b[2 * d]), fabs(b[2 * d + 1])));
    extent = MAX2(extent, b[2 * d + 1] - b[2 * d]);
  }
  const double cell = extent / cbrt((double)m->ncells), resolved = far * DBL_EPSILON;
  if (!(cell > 0))
    return SV_OK; /* a flat or empty extent: the cells' own checks speak */
  const double ratio = resolved / cell;
  SV_CHECK(ratio <= RESOLUTION_REFUSE_PPM * 1e-6, SV_ERR_RANGE,
           "points lie up to %g from the origin, where double precision resolves only %.2g, %.0f%% of a typical cell "
           "(%.3g): the cells lose their shape (the bound is %d%%); subtract an origin from the coordinates",
           far, resolved, 100 * ratio, cell, RESOLUTION_REFUSE_PPM / 10000);
  if (ratio > RESOLUTION_WARN_PPM * 1e-6)
    SV_WARN("points lie up to %g from the origin, where double precision resolves only %.2g, %.2f%% of a typical "
            "cell (%.3g): the cells are rounded that much (in the input itself)",
            far, resolved, 100 * ratio, cell);
  return SV_OK;
}

sv_status sv_resample_map_build(const sv_mesh *m, const sv_layout *l, const int *which, int n,
                                sv_resample_map **out)
{
  return map_build(m, l, which, n, NULL, NULL, out);
}

sv_status map_build(const sv_mesh *m, const sv_layout *l, const int *which, int n, const gather_ctx *g, sv_volume *v,
                    sv_resample_map **out)
{
  *out = NULL;
  const double t0 = sv_time_now();
  if (!which)
    n = l->n;
  SV_CHECK(n >= 0 && n <= l->n, SV_ERR_ARG, "%d supervoxels asked of a layout of %d", n, l->n);
  /* Cell indices are kept in 32 bits (16 bytes a sample): a rank's piece stays below 2^31 cells. */
  SV_CHECK(m->ncells < INT32_MAX, SV_ERR_UNSUPPORTED,
           "%lld cells in one piece; resampling takes pieces of up to 2^31 - 1 cells (split it)", (long long)m->ncells);
  SV_CALL(check_resolution(m));
  sv_status st = SV_OK;
  sv_resample_map *map = NULL;
  int *block_of_sv = NULL;
  int64_t *counts = NULL, *start = NULL, *fill = NULL, *list = NULL;
  bin_pairs *pairs = NULL;
  const int nthreads = omp_get_max_threads();
  uint8_t *used = NULL;
  binner bn = {0};
  SV_TRY(st, SV_CALLOC(map, 1, "a resampling map"), fail);
  map->layout = sv_layout_retain(l);
  SV_TRY(st, SV_CALLOC(map->blocks, (size_t)(n ? n : 1), "map blocks"), fail);
  map->nblocks = n;
  SV_TRY(st, SV_ALLOC(block_of_sv, (size_t)l->n, "a block index"), fail);
  for (int s = 0; s < l->n; ++s)
    block_of_sv[s] = -1;
  for (int b = 0; b < n; ++b) {
    const int s = which ? which[b] : b;
    SV_TRY_CHECK(st, s >= 0 && s < l->n && block_of_sv[s] < 0, fail, SV_ERR_ARG,
                 "supervoxel %d is not in the layout or listed twice", s);
    block_of_sv[s] = b;
    map->blocks[b].supervoxel = s;
    const sv_supervoxel *sv = &l->sv[s];
    map->blocks[b].nsamples = (int64_t)sv->dims[0] * sv->dims[1] * sv->dims[2];
    map->stats.samples += map->blocks[b].nsamples;
  }
  binner_init(&bn, l, block_of_sv);

  /* Bin in one pass: each thread takes a contiguous chunk of cells and notes (block, cell)
   * pairs; the pairs are then placed block by block, thread 0's first, so each block's list
   * comes out in cell order whatever the thread count. */
  const uint8_t *ghosts = sv_mesh_cell_ghosts(m);
  SV_TRY(st, SV_CALLOC(pairs, (size_t)nthreads, "bin pairs"), fail);
  SV_TRY(st, SV_CALLOC(counts, (size_t)nthreads * (size_t)(n ? n : 1), "bin counts"), fail);
  SV_TRY(st, SV_CALLOC(used, (size_t)(m->ncells ? m->ncells : 1), "cell flags"), fail);
  int64_t nghost = 0, zero = 0, inverted = 0;
  int oom = 0;
#pragma omp parallel num_threads(nthreads) reduction(+ : nghost, zero, inverted) reduction(| : oom)
  {
    const int t = omp_get_thread_num();
    bin_ctx ctx = {&pairs[t], &counts[(size_t)t * (size_t)n], 0, 0, l, map, NULL, NULL};
    /* room for this thread's share plus the cells that straddle supervoxels: no regrowth */
    const int64_t guess = (m->ncells / nthreads + 1) * 5 / 4 + 1024;
    pairs[t].block = malloc(sizeof(int32_t) * (size_t)guess);
    pairs[t].cell = malloc(sizeof(int32_t) * (size_t)guess);
    pairs[t].cap = pairs[t].block && pairs[t].cell ? guess : 0;
#pragma omp for schedule(static)
    for (int64_t c = 0; c < m->ncells; ++c) {
      if (ghosts && (ghosts[c] & (SV_GHOST_HIDDEN_CELL | SV_GHOST_DUPLICATE_CELL))) {
        nghost++;
        continue;
      }
      double X[SV_CELL_MAX_NODES][3];
      const double *corner = &m->points[3 * m->cell_conn[m->cell_offsets[c]]];
      const int nv = sv_mesh_cell_coords(m, c, corner, X);
      double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0}, h = 0;
      for (int v = 1; v < nv; ++v)
        for (int d = 0; d < 3; ++d) {
          lo[d] = MIN2(lo[d], X[v][d]);
          hi[d] = MAX2(hi[d], X[v][d]);
          h = MAX2(h, fabs(X[v][d]));
        }
      for (int d = 0; d < 3; ++d) { /* the padding fill_block uses too */
        const double pad = 1e-7 * (hi[d] - lo[d]);
        lo[d] += corner[d] - pad;
        hi[d] += corner[d] + pad;
      }
      ctx.cell = (int32_t)c;
      ctx.lo = lo;
      ctx.hi = hi;
      const int64_t before = ctx.pairs->n;
      for_blocks_meeting(&bn, lo, hi, bin_visit, &ctx);
      if (ctx.pairs->n == before)
        continue;
      used[c] = 1;
      /* zero-volume and inverted cells among those used, as `supervox info` counts them */
      const double vol = sv_cell_signed_volume(m->cell_types[c], (const double(*)[3])X);
      if (fabs(vol) <= 1e-12 * h * h * h)
        zero++;
      else
        inverted += vol < 0;
    }
    oom |= ctx.oom;
  }
  SV_TRY_CHECK(st, !oom, fail, SV_ERR_NOMEM, "out of memory binning %lld cells", (long long)m->ncells);
  SV_TRY(st, SV_ALLOC(start, (size_t)n + 1, "bin starts"), fail);
  SV_TRY(st, SV_ALLOC(fill, (size_t)nthreads * (size_t)(n ? n : 1), "bin cursors"), fail);
  int64_t total = 0;
  for (int b = 0; b < n; ++b) {
    start[b] = total;
    for (int t = 0; t < nthreads; ++t) {
      fill[(size_t)t * (size_t)n + (size_t)b] = total;
      total += counts[(size_t)t * (size_t)n + (size_t)b];
    }
  }
  start[n] = total;
  SV_TRY(st, SV_ALLOC(list, (size_t)(total ? total : 1), "bin lists"), fail);
  /* one task per first team's thread: the runtime may give this region fewer threads */
#pragma omp parallel for schedule(static, 1) num_threads(nthreads)
  for (int t = 0; t < nthreads; ++t) {
    int64_t *cursor = &fill[(size_t)t * (size_t)n];
    for (int64_t q = 0; q < pairs[t].n; ++q)
      list[cursor[pairs[t].block[q]]++] = pairs[t].cell[q];
  }
  pairs_free(pairs, nthreads);
  pairs = NULL;
  for (int64_t c = 0; c < m->ncells; ++c)
    map->stats.cells_used += used[c];
  /* One allocation for all blocks: big enough for huge pages, no page fault storm. */
  SV_TRY(st, SV_ALLOC(map->cells, (size_t)(map->stats.samples ? map->stats.samples : 1), "the resampling map"), fail);
  SV_TRY(st, SV_ALLOC(map->pcs, (size_t)(map->stats.samples ? map->stats.samples : 1) * 3, "the resampling map"), fail);
  int64_t o = 0;
  for (int b = 0; b < n; ++b) {
    map->blocks[b].cell = map->cells + o;
    map->blocks[b].pc = map->pcs + 3 * o;
    o += map->blocks[b].nsamples;
  }
  map->stats.cells_ghost = nghost;
  map->stats.cells_degenerate = zero;
  map->stats.cells_inverted = inverted;
  const double t1 = sv_time_now();
  map->stats.seconds_bin = t1 - t0;

  /* Locate, block by block (each block has one thread: no conflicts, a fixed cell order). */
  int64_t tests = 0, newton = 0, active = 0;
  sv_progress bar;
  sv_progress_begin(&bar, "resampling map", n);
  int done_blocks = 0;
#pragma omp parallel for schedule(dynamic, 1) reduction(+ : tests, newton, active)
  for (int b = 0; b < n; ++b) {
    map_block *mb = &map->blocks[b];
    for (int64_t s = 0; s < mb->nsamples; ++s)
      mb->cell[s] = -1;
    cell_scan w = {&l->sv[mb->supervoxel], mb->cell, mb->pc, MAP_TOL, 0, 0};
    fill_block(m, &w, &list[start[b]], start[b + 1] - start[b]);
    tests += w.tests;
    newton += w.newton;
    int64_t a = 0;
    for (int64_t s = 0; s < mb->nsamples; ++s)
      a += mb->cell[s] >= 0;
    mb->active = a;
    active += a;
    if (g)
      gather_block(g, mb, &v->blocks[b]);
#pragma omp atomic
    done_blocks++;
    if (omp_get_thread_num() == 0)
      sv_progress_update(&bar, done_blocks);
  }
  sv_progress_end(&bar);
  map->stats.tests = tests;
  map->stats.newton = newton;
  map->stats.active = active;
  map->stats.seconds_locate = sv_time_now() - t1;
  binner_free(&bn);
  free(block_of_sv);
  free(counts);
  free(start);
  free(fill);
  free(list);
  free(used);
  *out = map;
  return SV_OK;
fail:
  pairs_free(pairs, nthreads);
  binner_free(&bn);
  free(block_of_sv);
  free(counts);
  free(start);
  free(fill);
  free(list);
  free(used);
  sv_resample_map_destroy(&map);
  return st;
}
