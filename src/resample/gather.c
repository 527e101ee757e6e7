/* Field values at the mapped samples: a sparse gather, the same for every time step. */
#include "supervox/cell.h"
#include "supervox/log.h"
#include "supervox/resample.h"

#include "core/alloc.h"
#include "resample/map_impl.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

/* The field as contiguous doubles: one value per tuple (a component, or a scalar), or all
 * components when the magnitude is wanted. Converted once, so the gather reads plain arrays.
 * Samples are floats: a finite value (or magnitude) beyond float range is refused here, by
 * name, rather than becoming a hole labelled NaN. Interpolation cannot leave the range of the
 * nodes' values (the weights are convex), so checking the nodes is enough. */
static sv_status field_values(const sv_array *a, int comp, const double **out, double **own, int *k)
{
  const int all = comp < 0 && a->ncomp > 1;
  *k = all ? a->ncomp : 1;
  const int c0 = comp < 0 ? 0 : comp;
  /* doubles laid out as the gather reads them (a simulation's, in situ) are read where they lie */
  const int as_is = a->type == SV_FLOAT64 && (a->ncomp == 1 || all);
  double *v = NULL;
  if (!as_is)
    SV_CALL(SV_ALLOC(v, (size_t)a->ntuples * (size_t)*k, "field values"));
  const double *in = as_is ? a->data : NULL;
  const int kk = *k;
  double largest = 0;
#pragma omp parallel for schedule(static) reduction(max : largest)
  for (int64_t i = 0; i < a->ntuples; ++i) {
    double s2 = 0, m = 0;
    for (int c = 0; c < kk; ++c) {
      const double x = in ? in[i * kk + c] : sv_array_get(a, i, all ? c : c0);
      if (v)
        v[i * kk + c] = x;
      m = fmax(m, isfinite(x) ? fabs(x) : 0);
      s2 += isfinite(x) ? (x / FLT_MAX) * (x / FLT_MAX) : 0; /* scaled: the sum of squares of 1e300s overflows */
    }
    largest = fmax(largest, kk > 1 ? fmax(m, sqrt(s2) * FLT_MAX) : m);
  }
  if (largest > FLT_MAX || (largest > 0 && largest < FLT_MIN)) {
    free(v);
    return sv_error(SV_ERR_RANGE,
                    "array '%s': finite values up to %g%s are %s 32-bit floats (%s), which resampled volumes hold: "
                    "rescale the field (another unit)",
                    a->name, largest, kk > 1 ? " (magnitude)" : "", largest > FLT_MAX ? "beyond" : "below the range of",
                    largest > FLT_MAX ? "3.4e38" : "their smallest normal value is 1.2e-38");
  }
  *out = as_is ? in : v;
  *own = v;
  return SV_OK;
}

/* The shape function weights of a cell type at pc (float, as the map keeps it); returns the
 * node count. */
static inline int weights(int type, const float *pcf, double w[SV_CELL_MAX_NODES])
{
  const double r = pcf[0], s = pcf[1], t = pcf[2];
  switch (type) {
  case SV_TETRA:
    w[0] = 1.0 - r - s - t; w[1] = r; w[2] = s; w[3] = t;
    return 4;
  case SV_HEXAHEDRON: {
    const double rm = 1.0 - r, sm = 1.0 - s, tm = 1.0 - t;
    w[0] = rm * sm * tm; w[1] = r * sm * tm; w[2] = r * s * tm; w[3] = rm * s * tm;
    w[4] = rm * sm * t; w[5] = r * sm * t; w[6] = r * s * t; w[7] = rm * s * t;
    return 8;
  }
  case SV_WEDGE: { /* as sv_cell_shape: the triangle's barycentric weights times t's */
    const double u = 1.0 - r - s, tm = 1.0 - t;
    w[0] = u * tm; w[1] = r * tm; w[2] = s * tm; w[3] = u * t; w[4] = r * t; w[5] = s * t;
    return 6;
  }
  default: {
    const double pc[3] = {r, s, t};
    sv_cell_shape(type, pc, w);
    return sv_cell_nodes(type);
  }
  }
}

/* Checks field f of m and makes the volume for the n blocks of layout l (supervoxel which[b],
 * or b when which is NULL), values unset. */
static sv_status gather_begin(const sv_mesh *m, const sv_field *f, const sv_layout *l, const int *which, int n,
                       gather_ctx *g, sv_volume **out)
{
  *out = NULL;
  memset(g, 0, sizeof *g);
  sv_array *a = NULL;
  SV_CALL(sv_mesh_get_array(m, f->name, f->assoc, &a));
  SV_CHECK(f->component < a->ncomp, SV_ERR_ARG, "array '%s' has %d components; component %d does not exist", f->name,
           a->ncomp, f->component);
  SV_CHECK(a->ntuples == (a->assoc == SV_POINT_DATA ? m->npoints : m->ncells), SV_ERR_ARG,
           "array '%s' does not belong to this mesh", f->name);
  g->m = m;
  g->name = a->name;
  g->cell_data = a->assoc == SV_CELL_DATA;
  SV_CALL(field_values(a, f->component, &g->vals, &g->own, &g->k));
  sv_volume *v = NULL;
  sv_status st = sv_volume_create(l, which, n, 0, &v);
  if (st != SV_OK) {
    free(g->own);
    return st;
  }
  snprintf(v->field, sizeof v->field, "%s", f->name);
  v->component = a->ncomp == 1 ? 0 : f->component;
  *out = v;
  return SV_OK;
}

void gather_block(const gather_ctx *g, const map_block *mb, sv_block *blk)
{
  const sv_mesh *m = g->m;
  const int k = g->k;
  const double *vals = g->vals;
  float bmin = INFINITY, bmax = -INFINITY;
  int64_t bact = 0, bbad = 0;
  /* the last cell's node values: neighbouring samples mostly share a cell */
  int64_t prev = -1;
  int type = 0;
  double node[SV_CELL_MAX_NODES * SV_MAX_COMPONENTS];
  const int64_t n = mb->nsamples;
  for (int64_t s = 0; s < n; ++s) {
    const int64_t cell = mb->cell[s];
    if (!g->cell_data) { /* the cells ahead: their node lists (and the offsets that find them) are misses */
      const int64_t far = s + 32 < n ? mb->cell[s + 32] : -1, near = s + 16 < n ? mb->cell[s + 16] : -1;
      if (far >= 0)
        __builtin_prefetch(&m->cell_offsets[far]);
      if (near >= 0)
        __builtin_prefetch(&m->cell_conn[m->cell_offsets[near]]);
    }
    if (cell < 0) {
      blk->values[s] = NAN;
      continue;
    }
    double comps[SV_MAX_COMPONENTS] = {0};
    if (g->cell_data) {
      memcpy(comps, &vals[cell * k], sizeof(double) * (size_t)k);
    } else {
      if (cell != prev) {
        type = m->cell_types[cell];
        const int64_t *ids = &m->cell_conn[m->cell_offsets[cell]];
        const int nv = sv_cell_nodes(type);
        if (k == 1)
          for (int i = 0; i < nv; ++i)
            node[i] = vals[ids[i]];
        else
          for (int i = 0; i < nv; ++i)
            for (int c = 0; c < k; ++c)
              node[i * k + c] = vals[ids[i] * k + c];
        prev = cell;
      }
      double w[SV_CELL_MAX_NODES];
      const int nv = weights(type, &mb->pc[3 * s], w);
      if (k == 1) { /* the common case: one accumulator */
        double acc = 0.0;
        for (int i = 0; i < nv; ++i)
          acc += w[i] * node[i];
        comps[0] = acc;
      } else {
        for (int i = 0; i < nv; ++i)
          for (int c = 0; c < k; ++c)
            comps[c] += w[i] * node[i * k + c];
      }
    }
    double val = comps[0];
    if (k > 1) {
      double s2 = 0;
      for (int c = 0; c < k; ++c)
        s2 += comps[c] * comps[c];
      val = sqrt(s2);
    }
    const float x = (float)val;
    if (!isfinite(val) || !isfinite(x)) { /* NaN or Inf in (field_values refused finite values beyond float) */
      blk->values[s] = NAN;
      bbad++;
      continue;
    }
    blk->values[s] = x;
    bmin = x < bmin ? x : bmin;
    bmax = x > bmax ? x : bmax;
    bact++;
  }
  blk->active = bact;
  blk->nonfinite = bbad;
  blk->vmin = bact ? bmin : NAN;
  blk->vmax = bact ? bmax : NAN;
}

/* The volume's totals from its blocks; frees what gather_begin took. */
static void gather_end(gather_ctx *g, sv_volume *v)
{
  free(g->own);
  g->own = NULL;
  g->vals = NULL;
  if (!v)
    return;
  sv_volume_finish(v);
  const int64_t nonfinite = v->nonfinite;
  if (nonfinite)
    SV_WARN("field '%s': %lld samples left out because their input values are NaN or Inf", g->name,
            (long long)nonfinite);
}

sv_status sv_resample(const sv_resample_map *map, const sv_mesh *m, const sv_field *f, sv_volume **out)
{
  *out = NULL;
  int *which;
  SV_CALL(SV_ALLOC(which, (size_t)(map->nblocks ? map->nblocks : 1), "a block list"));
  for (int b = 0; b < map->nblocks; ++b)
    which[b] = map->blocks[b].supervoxel;
  gather_ctx g;
  sv_volume *v = NULL;
  sv_status st = gather_begin(m, f, map->layout, which, map->nblocks, &g, &v);
  free(which);
  SV_CALL(st);
#pragma omp parallel for schedule(dynamic, 1)
  for (int b = 0; b < map->nblocks; ++b)
    gather_block(&g, &map->blocks[b], &v->blocks[b]);
  gather_end(&g, v);
  *out = v;
  return SV_OK;
}

sv_status sv_resample_first(const sv_mesh *m, const sv_layout *l, const int *which, int n, const sv_field *f,
                            sv_resample_map **map, sv_volume **out)
{
  *map = NULL;
  *out = NULL;
  gather_ctx g;
  sv_volume *v = NULL;
  SV_CALL(gather_begin(m, f, l, which, which ? n : l->n, &g, &v));
  sv_status st = map_build(m, l, which, n, &g, v, map);
  gather_end(&g, st == SV_OK ? v : NULL);
  if (st != SV_OK) {
    sv_volume_destroy(&v);
    return st;
  }
  *out = v;
  return SV_OK;
}
