/* Gradients at the samples: interpolated from vertex gradients, or by central differences. */
#include "supervox/cell.h"
#include "supervox/gradient.h"

#include "core/alloc.h"
#include "resample/map_impl.h"

#include <math.h>
#include <string.h>

sv_status sv_volume_alloc_gradients(sv_volume *v)
{
  int64_t total = 0;
  for (int b = 0; b < v->nblocks; ++b) {
    const sv_supervoxel *s = &v->layout->sv[v->blocks[b].supervoxel];
    total += (int64_t)s->dims[0] * s->dims[1] * s->dims[2];
  }
  free(v->gradients);
  SV_CALL(SV_ALLOC(v->gradients, (size_t)(total ? total : 1) * 3, "sample gradients"));
  int64_t off = 0;
  for (int b = 0; b < v->nblocks; ++b) {
    const sv_supervoxel *s = &v->layout->sv[v->blocks[b].supervoxel];
    v->blocks[b].gradient = v->gradients + 3 * off;
    off += (int64_t)s->dims[0] * s->dims[1] * s->dims[2];
  }
  return SV_OK;
}

sv_status sv_volume_gradients_interpolated(sv_volume *v, const sv_resample_map *map, const sv_mesh *m,
                                           const double *vg)
{
  SV_CHECK(map->nblocks == v->nblocks, SV_ERR_ARG, "the volume was not resampled through this map");
  SV_CALL(sv_volume_alloc_gradients(v));
#pragma omp parallel for schedule(dynamic, 1)
  for (int b = 0; b < v->nblocks; ++b) {
    const map_block *mb = &map->blocks[b];
    float *g = v->blocks[b].gradient;
    for (int64_t s = 0; s < mb->nsamples; ++s) {
      const int64_t c = mb->cell[s];
      if (c < 0 || isnan(v->blocks[b].values[s])) {
        g[3 * s] = g[3 * s + 1] = g[3 * s + 2] = NAN;
        continue;
      }
      const double pc[3] = {mb->pc[3 * s], mb->pc[3 * s + 1], mb->pc[3 * s + 2]};
      double w[SV_CELL_MAX_NODES], acc[3] = {0, 0, 0};
      const int type = m->cell_types[c];
      sv_cell_shape(type, pc, w);
      const int64_t *ids = &m->cell_conn[m->cell_offsets[c]];
      for (int i = 0; i < sv_cell_nodes(type); ++i)
        for (int d = 0; d < 3; ++d)
          acc[d] += w[i] * vg[3 * ids[i] + d];
      for (int d = 0; d < 3; ++d)
        g[3 * s + d] = (float)acc[d];
    }
  }
  return SV_OK;
}

/* Samples of neighbouring supervoxels on one lattice, by global lattice index. */
typedef struct lattice_index {
  const sv_volume *v;
  int counts[3];
  int64_t *starts[3];
  int *block_of; /* supervoxel id -> block or -1 */
} lattice_index;

static int lattice_init(lattice_index *L, const sv_volume *v)
{
  memset(L, 0, sizeof *L);
  L->v = v;
  const sv_layout *l = v->layout;
  if (!l->uniform || l->n < 1)
    return 0;
  const int n0 = l->counts[0], n1 = l->counts[1], n2 = l->counts[2];
  if ((int64_t)n0 * n1 * n2 != l->n)
    return 0;
  L->counts[0] = n0;
  L->counts[1] = n1;
  L->counts[2] = n2;
  L->block_of = malloc(sizeof(int) * (size_t)l->n);
  for (int d = 0; d < 3; ++d)
    L->starts[d] = malloc(sizeof(int64_t) * (size_t)L->counts[d]);
  if (!L->block_of || !L->starts[0] || !L->starts[1] || !L->starts[2])
    return 0;
  for (int s = 0; s < l->n; ++s)
    L->block_of[s] = -1;
  for (int b = 0; b < v->nblocks; ++b)
    L->block_of[v->blocks[b].supervoxel] = b;
  for (int i = 0; i < n0; ++i)
    L->starts[0][i] = l->sv[i].offset[0];
  for (int j = 0; j < n1; ++j)
    L->starts[1][j] = l->sv[j * n0].offset[1];
  for (int k = 0; k < n2; ++k)
    L->starts[2][k] = l->sv[k * n0 * n1].offset[2];
  return 1;
}

static void lattice_free(lattice_index *L)
{
  free(L->block_of);
  for (int d = 0; d < 3; ++d)
    free(L->starts[d]);
}

/* The value at global lattice index G, NaN if outside the lattice or not in this volume. */
static float lattice_value(const lattice_index *L, const int64_t G[3])
{
  const sv_layout *l = L->v->layout;
  int a[3];
  for (int d = 0; d < 3; ++d) {
    if (G[d] < 0 || G[d] >= l->global_dims[d])
      return NAN;
    int lo = 0, hi = L->counts[d] - 1;
    while (lo < hi) {
      int mid = (lo + hi + 1) / 2;
      if (L->starts[d][mid] <= G[d])
        lo = mid;
      else
        hi = mid - 1;
    }
    a[d] = lo;
  }
  const int sv = a[0] + L->counts[0] * (a[1] + L->counts[1] * a[2]);
  const int b = L->block_of[sv];
  if (b < 0)
    return NAN;
  const sv_supervoxel *s = &l->sv[sv];
  const int64_t i = G[0] - s->offset[0], j = G[1] - s->offset[1], k = G[2] - s->offset[2];
  if (i < 0 || j < 0 || k < 0 || i >= s->dims[0] || j >= s->dims[1] || k >= s->dims[2])
    return NAN; /* not a sample of the layout */
  return L->v->blocks[b].values[i + s->dims[0] * (j + (int64_t)s->dims[1] * k)];
}

sv_status sv_volume_gradients_central(sv_volume *v)
{
  SV_CALL(sv_volume_alloc_gradients(v));
  lattice_index L;
  const int lattice = lattice_init(&L, v);
#pragma omp parallel for schedule(dynamic, 1)
  for (int b = 0; b < v->nblocks; ++b) {
    const sv_supervoxel *s = &v->layout->sv[v->blocks[b].supervoxel];
    const float *f = v->blocks[b].values;
    float *g = v->blocks[b].gradient;
    const int64_t nx = s->dims[0], ny = s->dims[1], nz = s->dims[2];
    const int64_t stride[3] = {1, nx, nx * ny};
    for (int64_t k = 0; k < nz; ++k)
      for (int64_t j = 0; j < ny; ++j)
        for (int64_t i = 0; i < nx; ++i) {
          const int64_t q = i + nx * (j + ny * k);
          const int64_t ijk[3] = {i, j, k}, n[3] = {nx, ny, nz};
          if (isnan(f[q])) {
            g[3 * q] = g[3 * q + 1] = g[3 * q + 2] = NAN;
            continue;
          }
          for (int d = 0; d < 3; ++d) {
            float lo, hi;
            if (ijk[d] > 0) {
              lo = f[q - stride[d]];
            } else if (lattice) {
              int64_t G[3] = {s->offset[0] + i, s->offset[1] + j, s->offset[2] + k};
              G[d] -= 1;
              lo = lattice_value(&L, G);
            } else {
              lo = NAN;
            }
            if (ijk[d] < n[d] - 1) {
              hi = f[q + stride[d]];
            } else if (lattice) {
              int64_t G[3] = {s->offset[0] + i, s->offset[1] + j, s->offset[2] + k};
              G[d] += 1;
              hi = lattice_value(&L, G);
            } else {
              hi = NAN;
            }
            const double h = s->spacing[d];
            double gd;
            if (!isnan(lo) && !isnan(hi))
              gd = ((double)hi - (double)lo) / (2.0 * h);
            else if (!isnan(hi))
              gd = ((double)hi - (double)f[q]) / h;
            else if (!isnan(lo))
              gd = ((double)f[q] - (double)lo) / h;
            else
              gd = 0.0;
            g[3 * q + d] = (float)gd;
          }
        }
  }
  lattice_free(&L);
  return SV_OK;
}

int sv_gradient_prefer_central(const sv_mesh *m, const sv_layout *l)
{
  double vol = 0;
#pragma omp parallel for schedule(static) reduction(+ : vol)
  for (int64_t c = 0; c < m->ncells; ++c) {
    double X[SV_CELL_MAX_NODES][3];
    sv_mesh_cell_coords(m, c, &m->points[3 * m->cell_conn[m->cell_offsets[c]]], X);
    vol += fabs(sv_cell_signed_volume(m->cell_types[c], (const double(*)[3])X));
  }
  const double cell = m->ncells ? cbrt(vol / (double)m->ncells) : INFINITY;
  double spacing = 0;
  for (int s = 0; s < l->n; ++s)
    spacing += (l->sv[s].spacing[0] + l->sv[s].spacing[1] + l->sv[s].spacing[2]) / 3.0;
  spacing /= l->n > 0 ? l->n : 1;
  return cell <= 1.5 * spacing;
}
