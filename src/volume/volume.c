/* Volumes: blocks of samples over a layout's supervoxels, and their trees. */
#include "supervox/volume.h"

#include "core/alloc.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

sv_volume *sv_volume_retain(const sv_volume *v)
{
  if (v) /* the count is not part of the volume's value: a const volume may be retained */
    __atomic_fetch_add(&((sv_volume *)v)->refs_, 1, __ATOMIC_RELAXED);
  return (sv_volume *)v;
}

int sv_volume_unshared(const sv_volume *v)
{
  return __atomic_load_n(&v->refs_, __ATOMIC_ACQUIRE) == 1;
}

sv_status sv_volume_take_tree(sv_volume *v, int b, sv_bono **out)
{
  sv_bono *t = v->blocks[b].tree;
  *out = NULL;
  if (!t)
    return SV_OK;
  if (sv_volume_unshared(v)) {
    v->blocks[b].tree = NULL;
    *out = t;
    return SV_OK;
  }
  sv_bono *c = NULL;
  SV_CALL(SV_CALLOC(c, 1, "a tree"));
  *c = *t;
  c->nodes = NULL;
  if (SV_ALLOC(c->nodes, (size_t)(t->nnodes ? t->nnodes : 1), "tree nodes") != SV_OK) {
    free(c);
    return SV_ERR_NOMEM;
  }
  memcpy(c->nodes, t->nodes, sizeof *t->nodes * (size_t)t->nnodes);
  *out = c;
  return SV_OK;
}

void sv_volume_destroy(sv_volume **vp)
{
  sv_volume *v = vp ? *vp : NULL;
  if (!v)
    return;
  *vp = NULL;
  if (__atomic_sub_fetch(&v->refs_, 1, __ATOMIC_ACQ_REL) != 0)
    return;
  for (int b = 0; b < v->nblocks; ++b)
    sv_bono_destroy(&v->blocks[b].tree);
  free(v->values);
  free(v->gradients);
  free(v->blocks);
  sv_layout_release(v->layout);
  free(v);
}

sv_status sv_volume_build_trees(sv_volume *v, int leaf, float tol)
{
  sv_error_state err = {SV_OK, ""};
#pragma omp parallel for schedule(dynamic, 1)
  for (int b = 0; b < v->nblocks; ++b) {
    sv_bono_destroy(&v->blocks[b].tree);
    sv_status r = sv_bono_build(v->blocks[b].values, v->layout->sv[v->blocks[b].supervoxel].dims, leaf, tol,
                                &v->blocks[b].tree);
    if (r != SV_OK) {
#pragma omp critical(sv_trees_error)
      if (err.code == SV_OK)
        sv_error_save(r, &err);
    }
  }
  return err.code == SV_OK ? SV_OK : sv_error_restore(&err);
}

sv_status sv_volume_create(const sv_layout *l, const int *which, int n, int with_gradients, sv_volume **out)
{
  *out = NULL;
  if (!which)
    n = l->n;
  for (int b = 0; b < n; ++b)
    SV_CHECK(!which || (which[b] >= 0 && which[b] < l->n), SV_ERR_ARG, "supervoxel %d is not in the layout (0..%d)",
             which[b], l->n - 1);
  sv_volume *v;
  SV_CALL(SV_CALLOC(v, 1, "a volume"));
  v->refs_ = 1;
  v->layout = sv_layout_retain(l);
  int64_t total = 0;
  for (int b = 0; b < n; ++b) {
    const int32_t *d = l->sv[which ? which[b] : b].dims;
    total += (int64_t)d[0] * d[1] * d[2]; /* each below 2^48: no overflow before the check */
    if (total > ((int64_t)1 << 40)) {
      sv_volume_destroy(&v);
      return sv_error(SV_ERR_RANGE, "a volume of more than 2^40 samples");
    }
  }
  sv_status st = SV_CALLOC(v->blocks, (size_t)(n ? n : 1), "volume blocks");
  if (st == SV_OK)
    st = SV_ALLOC(v->values, (size_t)(total ? total : 1), "resampled values"); /* one allocation: huge pages */
  if (st == SV_OK && with_gradients)
    st = SV_ALLOC(v->gradients, (size_t)(total ? total : 1) * 3, "sample gradients");
  if (st != SV_OK) {
    sv_volume_destroy(&v);
    return st;
  }
  v->nblocks = n;
  int64_t off = 0;
  for (int b = 0; b < n; ++b) {
    const int sv = which ? which[b] : b;
    const int32_t *d = l->sv[sv].dims;
    v->blocks[b].supervoxel = sv;
    v->blocks[b].values = v->values + off;
    v->blocks[b].gradient = v->gradients ? v->gradients + 3 * off : NULL;
    off += (int64_t)d[0] * d[1] * d[2];
  }
  *out = v;
  return SV_OK;
}

void sv_volume_finish(sv_volume *v)
{
  int64_t active = 0, nonfinite = 0;
  double lo = INFINITY, hi = -INFINITY;
  for (int b = 0; b < v->nblocks; ++b) {
    const sv_block *blk = &v->blocks[b];
    active += blk->active;
    nonfinite += blk->nonfinite;
    if (blk->active) {
      lo = fmin(lo, blk->vmin);
      hi = fmax(hi, blk->vmax);
    }
  }
  v->active = active;
  v->nonfinite = nonfinite;
  v->range[0] = active ? lo : NAN;
  v->range[1] = active ? hi : NAN;
}

int sv_volume_block_of(const sv_volume *v, int supervoxel)
{
  for (int b = 0; b < v->nblocks; ++b)
    if (v->blocks[b].supervoxel == supervoxel)
      return b;
  return -1;
}

int64_t sv_volume_samples(const sv_volume *v)
{
  int64_t n = 0;
  for (int b = 0; b < v->nblocks; ++b) {
    const int32_t *d = v->layout->sv[v->blocks[b].supervoxel].dims;
    n += (int64_t)d[0] * d[1] * d[2];
  }
  return n;
}

size_t sv_volume_bytes(const sv_volume *v)
{
  const size_t n = (size_t)sv_volume_samples(v);
  size_t bytes = sizeof *v + sizeof(sv_block) * (size_t)v->nblocks + sizeof(float) * n * (v->gradients ? 4 : 1);
  for (int b = 0; b < v->nblocks; ++b)
    if (v->blocks[b].tree)
      bytes += sizeof(sv_bono) + sizeof(sv_bono_node) * (size_t)v->blocks[b].tree->nnodes;
  return bytes;
}

static const char *const gradient_names[] = {"none", "vertex", "central", "auto"};

sv_status sv_gradients_parse(const char *text, sv_gradients *out)
{
  for (int g = 0; g < 4; ++g)
    if (text && !strcmp(text, gradient_names[g])) {
      *out = (sv_gradients)g;
      return SV_OK;
    }
  return sv_error(SV_ERR_ARG, "gradients '%s' are not none, vertex, central or auto", text ? text : "(null)");
}

const char *sv_gradients_name(sv_gradients g)
{
  return (unsigned)g < 4 ? gradient_names[g] : "?";
}

sv_status sv_compression_parse(const char *text, sv_compression *out)
{
  static const char *const names[] = {"blosc", "zip", "none"};
  for (int i = 0; i < 3; ++i)
    if (text && !strcmp(text, names[i])) {
      *out = (sv_compression)i;
      return SV_OK;
    }
  return sv_error(SV_ERR_ARG, "compression '%s' is none of blosc, zip, none", text ? text : "(null)");
}
