/* Volumes through the cache and the store: fingerprint the input, look up the entry, load it or
 * make it (read, resample, gradients, trees) and keep it. */
#include "pipeline/pipeline_impl.h"

#include "core/alloc.h"
#include "supervox/files.h"
#include "pipeline/cache_impl.h"

#include "supervox/gradient.h"
#include "supervox/io.h"
#include "supervox/log.h"
#include "supervox/par.h"
#include "sv_vdb.h"

#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#define XXH_STATIC_LINKING_ONLY /* XXH3_state_t on the stack */
#include <xxhash.h>

int sv_file_is_vdb(const char *path)
{
  FILE *f = NULL;
  if (sv_fopen_input(path, &f) != SV_OK) { /* reading it as a mesh says what is wrong */
    sv_error_clear();
    return 0;
  }
  unsigned char m[8] = {0};
  const size_t n = fread(m, 1, 8, f);
  fclose(f);
  /* OpenVDB files start with the int64 0x56444220 ("VDB "), little-endian */
  return n == 8 && m[0] == 0x20 && m[1] == 0x42 && m[2] == 0x44 && m[3] == 0x56 && !m[4] && !m[5] && !m[6] && !m[7];
}

static int rank_of(const pl_request *r)
{
  int rank = 0;
  if (r->nranks > 1)
    MPI_Comm_rank(r->comm, &rank);
  return rank;
}

/* Over several ranks every stage ends with all of them agreeing on its status, so a rank that
 * fails (a missing piece, a field absent from one) stops the others instead of leaving them
 * waiting in the next collective. */
static sv_status agreed(const pl_request *r, sv_status st)
{
  return r->nranks > 1 ? sv_par_agree(r->comm, st) : st;
}

/* Every rank's ints reduced by op (MIN: all agree), a failed call an SV_ERR_MPI. */
static sv_status all_ints(const pl_request *r, int *v, int n, MPI_Op op)
{
  if (r->nranks <= 1)
    return SV_OK;
  const int rc = MPI_Allreduce(MPI_IN_PLACE, v, n, MPI_INT, op, r->comm);
  return rc == MPI_SUCCESS ? SV_OK : sv_error(SV_ERR_MPI, "%s: agreeing over the ranks failed (MPI error %d)", r->name, rc);
}

/* Rank 0's bytes to every rank. */
static sv_status from_rank0(const pl_request *r, void *buf, int bytes)
{
  if (r->nranks <= 1)
    return SV_OK;
  const int rc = MPI_Bcast(buf, bytes, MPI_BYTE, 0, r->comm);
  return rc == MPI_SUCCESS ? SV_OK : sv_error(SV_ERR_MPI, "%s: a broadcast from rank 0 failed (MPI error %d)", r->name, rc);
}

/* The points and cells of m, hashed: a next step maps through the same map only when they match
 * (the caller's mesh in memory may be freed or changed in place between steps). In a fixed
 * number of pieces hashed side by side (a simulation's step pays it), whatever the threads. */
static sv_key geometry_of(const sv_mesh *m)
{
  enum { PIECES = 16 };
  const int64_t counts[2] = {m->npoints, m->ncells};
  /* the ghost flags too: the map leaves out the duplicate cells, so other flags are other cells */
  const uint8_t *ghosts = sv_mesh_cell_ghosts(m);
  const void *at[5] = {m->points, m->cell_offsets, m->cell_conn, m->cell_types, ghosts};
  const size_t len[5] = {m->npoints > 0 ? sizeof(double) * 3 * (size_t)m->npoints : 0,
                         m->ncells > 0 ? sizeof(int64_t) * (size_t)(m->ncells + 1) : 0,
                         m->ncells > 0 ? sizeof(int64_t) * (size_t)m->cell_offsets[m->ncells] : 0,
                         m->ncells > 0 ? (size_t)m->ncells : 0, ghosts && m->ncells > 0 ? (size_t)m->ncells : 0};
  size_t total = 0;
  for (int r = 0; r < 5; ++r)
    total += len[r];
  XXH128_hash_t part[PIECES];
  const size_t each = total / PIECES + 1;
#pragma omp parallel for schedule(static) if (total > ((size_t)8 << 20))
  for (int p = 0; p < PIECES; ++p) { /* bytes [p each, (p + 1) each) of the regions one after another */
    XXH3_state_t st;
    XXH3_128bits_reset(&st);
    const size_t lo = (size_t)p * each < total ? (size_t)p * each : total, hi = lo + each < total ? lo + each : total;
    size_t base = 0;
    for (int r = 0; r < 5; base += len[r], ++r) { /* region r is bytes [base, base + len[r]) */
      const size_t a = lo > base ? lo : base, b = hi < base + len[r] ? hi : base + len[r];
      if (a < b)
        XXH3_128bits_update(&st, (const char *)at[r] + (a - base), b - a);
    }
    part[p] = XXH3_128bits_digest(&st);
  }
  XXH3_state_t st;
  XXH3_128bits_reset(&st);
  XXH3_128bits_update(&st, counts, sizeof counts);
  XXH3_128bits_update(&st, len, sizeof len);
  XXH3_128bits_update(&st, part, sizeof part);
  XXH128_canonical_t c;
  XXH128_canonicalFromHash(&c, XXH3_128bits_digest(&st));
  sv_key k;
  memcpy(k.bytes, c.digest, sizeof k.bytes);
  return k;
}

/* Over ranks holding pieces, each rank's key is of its own pieces: the volume's key combines all
 * of them (rank order), so a rank without cells, whose own key says nothing, still names the step. */
static sv_status combine_keys(const pl_request *r, sv_key *key)
{
  if (r->nranks <= 1)
    return SV_OK;
  sv_key *all = malloc(sizeof *all * (size_t)r->nranks);
  SV_CHECK(all, SV_ERR_NOMEM, "out of memory for the ranks' keys");
  const int rc = MPI_Allgather(key, (int)sizeof *key, MPI_BYTE, all, (int)sizeof *key, MPI_BYTE, r->comm);
  if (rc == MPI_SUCCESS) {
    XXH128_canonical_t c;
    XXH128_canonicalFromHash(&c, XXH3_128bits(all, sizeof *all * (size_t)r->nranks));
    memcpy(key->bytes, c.digest, sizeof key->bytes);
  }
  free(all);
  return rc == MPI_SUCCESS ? SV_OK : sv_error(SV_ERR_MPI, "%s: gathering the ranks' keys failed (MPI error %d)", r->name, rc);
}

void pl_result_free(pl_result *r)
{
  sv_coloring_destroy(&r->coloring);
  free(r->owner);
  sv_volume_destroy(&r->v);
  sv_store_entry_close(&r->entry);
  sv_resample_map_destroy(&r->map);
  sv_layout_destroy(&r->own_layout);
  sv_mesh_destroy(&r->mesh);
  sv_par_split_destroy(&r->split);
  memset(r, 0, sizeof *r);
}

/* ---- meshes ---- */

/* With several ranks and several pieces, each rank reads its own pieces; a single file is cut
 * into pieces at rank 0 (or read whole by every rank); one rank reads the whole mesh. */
static sv_status read_mesh(const pl_request *r, sv_dataset *ds, pl_result *out)
{
  if (r->memory) { /* the caller's: each rank its part when there are several */
    out->use = r->memory;
    out->distributed = r->nranks > 1;
    return SV_OK;
  }
  const char *names[1] = {r->field};
  sv_read_options ro;
  sv_read_options_init(&ro);
  ro.arrays = names;
  ro.narrays = 1;
  ro.allow_outside_pieces = r->allow_outside_pieces;
  const double t = sv_time_now();
  if (r->nranks > 1 && sv_dataset_pieces(ds, r->step) > 1) {
    out->distributed = 1;
    SV_CALL(sv_par_read(r->comm, r->path, r->step, &ro, &out->mesh));
  } else if (r->nranks > 1 && r->partition >= 0) {
    out->distributed = 1;
    SV_CALL(sv_par_read_split(r->comm, r->path, r->step, &ro, (sv_partition_method)r->partition, &out->split,
                              &out->mesh));
  } else if (r->nranks > 1) {
    SV_CALL(sv_par_agree(r->comm, sv_dataset_read(ds, r->step, &ro, &out->mesh)));
  } else {
    SV_CALL(sv_dataset_read(ds, r->step, &ro, &out->mesh));
  }
  out->t.read += sv_time_now() - t;
  out->use = out->mesh;
  /* nothing to resample is said as such, not later as a field without finite values */
  int64_t cells[2] = {out->use->ncells, out->use->skipped.lower_dimensional + out->use->skipped.polyhedra};
  if (r->nranks > 1 && out->distributed)
    SV_CHECK(MPI_Allreduce(MPI_IN_PLACE, cells, 2, MPI_INT64_T, MPI_SUM, r->comm) == MPI_SUCCESS, SV_ERR_MPI,
             "counting cells over the ranks failed");
  SV_CHECK(cells[0] > 0 || cells[1] == 0, SV_ERR_ARG,
           "%s: no volume cells to resample: its %lld cells are all lower-dimensional (triangles, lines, ...) or "
           "polyhedra, which supervox skips",
           r->name, (long long)cells[1]);
  SV_CHECK(cells[0] > 0, SV_ERR_ARG, "%s: the mesh has no cells to resample", r->name);
  return SV_OK;
}

/* A field that changes by more than 3.4e38 per unit length has gradients no float holds: they
 * are infinite, and shading leaves those samples unshaded. Said, not hidden. */
static void warn_gradient_overflow(const sv_volume *v)
{
  int64_t over = 0;
  for (int b = 0; v->gradients && b < v->nblocks; ++b) {
    const int32_t *d = v->layout->sv[v->blocks[b].supervoxel].dims;
    const int64_t n = (int64_t)d[0] * d[1] * d[2];
    const float *g = v->blocks[b].gradient, *x = v->blocks[b].values;
    for (int64_t i = 0; i < n; ++i)
      over += !isnan(x[i]) && (isinf(g[3 * i]) || isinf(g[3 * i + 1]) || isinf(g[3 * i + 2]));
  }
  if (over)
    SV_WARN("%lld samples have gradients beyond 32-bit floats (the field changes by more than 3.4e38 per unit "
            "length): shading leaves them unshaded",
            (long long)over);
}

/* The gradients the request asks for, of out->v; vertex gradients color the mesh's elements
 * once (out->coloring) and reuse the coloring for later time steps. */
static sv_status gradients_of(const pl_request *r, pl_result *out)
{
  const double t = sv_time_now();
  const sv_mesh *m = out->use;
  int mode = r->gradients == SV_GRADIENTS_VERTEX ? 1 : r->gradients == SV_GRADIENTS_CENTRAL ? 2
             : r->gradients == SV_GRADIENTS_AUTO ? 3 : 0;
  const sv_array *a = sv_mesh_find_array(m, r->field, SV_POINT_DATA);
  if (mode == 3) /* with pieces each rank would judge its own: central, the same everywhere */
    mode = out->distributed || sv_gradient_prefer_central(m, out->layout) || !a ? 2 : 1;
  out->gradients_used = mode == 1 ? SV_GRADIENTS_VERTEX : mode == 2 ? SV_GRADIENTS_CENTRAL : SV_GRADIENTS_NONE;
  if (mode == 1) {
    const int empty = out->distributed && m->ncells == 0; /* a rank left without pieces */
    sv_status st = empty || a ? SV_OK : sv_error(SV_ERR_ARG, "--gradients vertex needs point data; '%s' is cell data",
                                                  r->field);
    double *vg = NULL;
    if (st == SV_OK && !empty && !(vg = malloc(sizeof(double) * 3 * (size_t)(m->npoints ? m->npoints : 1))))
      st = sv_error(SV_ERR_NOMEM, "out of memory for vertex gradients");
    if (st == SV_OK && !empty && !out->coloring)
      st = sv_coloring_create(m, &out->coloring);
    if (st == SV_OK && !empty)
      st = sv_vertex_gradients(m, a, r->component, SV_GRADIENT_COLORING, out->coloring, vg);
    const sv_field fd = {r->field, -1, r->component};
    if (r->nranks > 1) { /* every rank reaches the exchange, or learns why one did not */
      st = sv_par_agree(r->comm, st);
      if (st == SV_OK)
        st = sv_par_vertex_gradients(r->comm, out->map, m, out->distributed, &fd, vg, out->v, out->owner);
    } else if (st == SV_OK) {
      st = sv_volume_gradients_interpolated(out->v, out->map, m, vg);
    }
    free(vg);
    SV_CALL(st);
  } else if (mode == 2) {
    SV_CALL(r->nranks > 1 ? sv_par_gradients_central(r->comm, out->v, out->owner) : sv_volume_gradients_central(out->v));
  }
  warn_gradient_overflow(out->v);
  out->t.gradients += sv_time_now() - t;
  return SV_OK;
}

static sv_status resample_mesh(const pl_request *r, pl_result *out)
{
  const sv_mesh *m = out->use;
  sv_field fd = {r->field, -1, r->component};
  double t = sv_time_now();
  if (r->nranks > 1) {
    SV_CALL(sv_par_resample(r->comm, m, out->distributed, out->layout, out->owner, &fd, &out->map, &out->v, &out->stats));
  } else {
    SV_CALL(sv_resample_first(m, out->layout, NULL, 0, &fd, &out->map, &out->v));
    out->stats = *sv_resample_map_stats(out->map);
  }
  out->t.resample = sv_time_now() - t;
  t = sv_time_now();
  out->geometry = geometry_of(m); /* for the next step's match (a hash: counted as hashing) */
  out->t.hash += sv_time_now() - t;
  return gradients_of(r, out);
}

/* ---- .vdb grids ---- */

static sv_status hash_file(const char *path, sv_key *out)
{
  FILE *f = NULL;
  SV_CALL(sv_fopen_input(path, &f));
  XXH3_state_t *s = XXH3_createState();
  enum { CHUNK = 1 << 20 };
  char *buf = malloc(CHUNK); /* not static: sources in two threads hash at once */
  if (!s || !buf) {
    XXH3_freeState(s);
    free(buf);
    fclose(f);
    return sv_error(SV_ERR_NOMEM, "%s: out of memory for hashing", path);
  }
  size_t n;
  XXH3_128bits_reset(s);
  while ((n = fread(buf, 1, CHUNK, f)) > 0)
    XXH3_128bits_update(s, buf, n);
  free(buf);
  const int bad = ferror(f);
  fclose(f);
  XXH128_canonical_t c;
  XXH128_canonicalFromHash(&c, XXH3_128bits_digest(s));
  XXH3_freeState(s);
  SV_CHECK(!bad, SV_ERR_IO, "%s: read failed", path);
  memcpy(out->bytes, c.digest, 16);
  return SV_OK;
}

/* The record of a float grid: the file's content hash, its active voxels' index box and its
 * transform (the clip window is applied in grid_layout, not recorded). */
static sv_status grid_record(const pl_request *r, sv_vdb_grid *g, sv_input_record *rec)
{
  memset(rec, 0, sizeof *rec);
  sv_vdb_info info;
  SV_CALL(sv_vdb_grid_info(g, &info));
  SV_CHECK(info.type == SV_VDB_FLOAT, SV_ERR_UNSUPPORTED, "%s: grid '%s' is not a float grid", r->path, r->field);
  SV_CHECK(info.axis_aligned, SV_ERR_UNSUPPORTED,
           "%s: grid '%s' has a rotated or perspective transform; supervox reads axis-aligned grids", r->path, r->field);
  SV_CHECK(info.active > 0, SV_ERR_ARG, "%s: grid '%s' has no active voxels", r->path, r->field);
  for (int d = 0; d < 3; ++d) {
    rec->index_lo[d] = info.bbox[d];
    rec->index_dims[d] = info.bbox[3 + d] - info.bbox[d] + 1;
    rec->origin[d] = info.origin[d];
    rec->voxel[d] = info.voxel[d];
    rec->bounds[2 * d] = info.origin[d] + info.voxel[d] * (double)info.bbox[d];
    rec->bounds[2 * d + 1] = info.origin[d] + info.voxel[d] * (double)info.bbox[3 + d];
  }
  rec->kind = 1;
  rec->ncomp = 1;
  rec->assoc = SV_POINT_DATA;
  double t = 0;
  if (sv_vdb_meta_get_double(g, "supervox:time", &t) == SV_OK)
    rec->time = t;
  sv_error_clear();
  XXH128_hash_t h = XXH3_128bits(r->field, strlen(r->field));
  XXH128_canonical_t c;
  XXH128_canonicalFromHash(&c, h);
  memcpy(rec->field.bytes, c.digest, 16);
  return hash_file(r->path, &rec->mesh);
}

/* The voxels the volume covers: the active box, cut to the voxels whose centres lie in the
 * clip window. */
static sv_status grid_box(const pl_request *r, const sv_input_record *rec, int32_t lo[3], int32_t dims[3])
{
  for (int d = 0; d < 3; ++d) {
    double a = rec->index_lo[d], b = (double)rec->index_lo[d] + rec->index_dims[d] - 1;
    if (r->layout.has_clip) {
      a = fmax(a, ceil((r->layout.clip[2 * d] - rec->origin[d]) / rec->voxel[d]));
      b = fmin(b, floor((r->layout.clip[2 * d + 1] - rec->origin[d]) / rec->voxel[d]));
    }
    SV_CHECK(b - a >= 1, SV_ERR_ARG, "%s: grid '%s' has fewer than 2 voxels along %c%s", r->path, r->field, "xyz"[d],
             r->layout.has_clip ? " inside the clip window" : "");
    lo[d] = (int32_t)a;
    dims[d] = (int32_t)(b - a + 1);
  }
  return SV_OK;
}

/* The grid's lattice, cut into supervoxels: sample (i, j, k) of supervoxel s is grid voxel
 * lo + s.offset + (i, j, k), lo from grid_box. */
static sv_status grid_layout(const pl_request *r, const int32_t lo[3], const int32_t dims[3],
                             const sv_input_record *rec, sv_layout **out)
{
  sv_layout_options o = r->layout;
  o.has_clip = 0; /* already in the box */
  o.voxel_size = 0;
  double bounds[6];
  for (int d = 0; d < 3; ++d) {
    o.resolution[d] = dims[d];
    if (o.counts[d] > dims[d] - 1)
      o.counts[d] = dims[d] - 1;
    bounds[2 * d] = rec->origin[d] + rec->voxel[d] * (double)lo[d];
    bounds[2 * d + 1] = rec->origin[d] + rec->voxel[d] * ((double)lo[d] + dims[d] - 1);
  }
  return sv_layout_create(bounds, &o, out);
}

static sv_status import_grid(const pl_request *r, const int32_t lo[3], sv_vdb_grid *g, pl_result *out)
{
  SV_CHECK(sv_vdb_grid_type(g) == SV_VDB_FLOAT, SV_ERR_UNSUPPORTED, "%s: grid '%s' is not a float grid", r->path,
           r->field);
  double t = sv_time_now();
  if (r->nranks > 1) { /* each rank its own supervoxels */
    int rank, *owned = NULL, n = 0;
    MPI_Comm_rank(r->comm, &rank);
    sv_status st = sv_par_owned(out->layout, out->owner, rank, &owned, &n);
    if (st == SV_OK)
      st = sv_volume_create(out->layout, owned, n, 0, &out->v);
    free(owned);
    SV_CALL(sv_par_agree(r->comm, st)); /* before the ranks part ways */
  } else {
    SV_CALL(sv_volume_create(out->layout, NULL, 0, 0, &out->v));
  }
  snprintf(out->v->field, sizeof out->v->field, "%s", r->field);
  sv_error_state err = {SV_OK, ""};
#pragma omp parallel for schedule(dynamic, 1)
  for (int b = 0; b < out->v->nblocks; ++b) {
    sv_block *blk = &out->v->blocks[b];
    const sv_supervoxel *s = &out->layout->sv[blk->supervoxel];
    const int32_t ijk0[3] = {lo[0] + (int32_t)s->offset[0], lo[1] + (int32_t)s->offset[1],
                             lo[2] + (int32_t)s->offset[2]};
    sv_status st = sv_vdb_grid_get_dense(g, ijk0, s->dims, blk->values, NULL);
    int64_t active = 0, nonfinite = 0;
    float lo = INFINITY, hi = -INFINITY;
    const int64_t n = (int64_t)s->dims[0] * s->dims[1] * s->dims[2];
    for (int64_t i = 0; st == SV_OK && i < n; ++i) {
      const float x = blk->values[i];
      if (isnan(x))
        continue;
      if (!isfinite(x)) { /* an infinite voxel is left out, as a non-finite input is when resampling */
        blk->values[i] = NAN;
        ++nonfinite;
        continue;
      }
      ++active;
      lo = fminf(lo, x);
      hi = fmaxf(hi, x);
    }
    blk->active = active;
    blk->nonfinite = nonfinite;
    blk->vmin = active ? lo : NAN;
    blk->vmax = active ? hi : NAN;
    if (st != SV_OK) {
#pragma omp critical(sv_import_error)
      if (err.code == SV_OK)
        sv_error_save(st, &err);
    }
  }
  sv_status st = err.code != SV_OK ? sv_error_restore(&err) : SV_OK;
  if (r->nranks > 1)
    st = sv_par_agree(r->comm, st);
  SV_CALL(st);
  sv_volume_finish(out->v);
  if (r->nranks > 1)
    SV_CALL(sv_par_volume_totals(r->comm, out->v));
  out->t.resample = sv_time_now() - t;
  t = sv_time_now();
  SV_CHECK(r->gradients != SV_GRADIENTS_VERTEX, SV_ERR_ARG, "%s: a grid has no vertices: use --gradients central",
           r->path);
  out->gradients_used = SV_GRADIENTS_NONE;
  if (r->gradients != SV_GRADIENTS_NONE) {
    SV_CALL(r->nranks > 1 ? sv_par_gradients_central(r->comm, out->v, out->owner) : sv_volume_gradients_central(out->v));
    out->gradients_used = SV_GRADIENTS_CENTRAL;
  }
  out->t.gradients = sv_time_now() - t;
  return SV_OK;
}

/* ---- both ---- */

/* Half-float storage: round the samples first, so the trees and ranges describe the values the
 * store gives back, bit for bit. Blocks with values beyond the half range stay in full. */
static void round_half(pl_result *out)
{
  sv_volume *v = out->v;
  int64_t beyond = 0;
  for (int b = 0; b < v->nblocks; ++b) {
    const int32_t *d = out->layout->sv[v->blocks[b].supervoxel].dims;
    const size_t n = (size_t)d[0] * (size_t)d[1] * (size_t)d[2];
    sv_block *blk = &v->blocks[b];
    if (sv_vdb_max_abs(blk->values, n) > SV_VDB_HALF_MAX ||
        (blk->gradient && sv_vdb_max_abs(blk->gradient, 3 * n) > SV_VDB_HALF_MAX)) {
      ++beyond;
      continue;
    }
    sv_vdb_round_half(blk->values, n);
    if (blk->gradient)
      sv_vdb_round_half(blk->gradient, 3 * n);
    float lo = INFINITY, hi = -INFINITY;
    for (size_t i = 0; i < n; ++i)
      if (!isnan(blk->values[i])) {
        lo = fminf(lo, blk->values[i]);
        hi = fmaxf(hi, blk->values[i]);
      }
    blk->vmin = blk->active ? lo : NAN;
    blk->vmax = blk->active ? hi : NAN;
  }
  sv_volume_finish(v);
  if (beyond)
    SV_WARN("%lld supervoxels hold values beyond the half-float range (65504): stored in full precision",
            (long long)beyond);
}

static sv_status finish(const pl_request *r, pl_result *out)
{
  if (r->half && r->store)
    round_half(out);
  double t = sv_time_now();
  SV_CALL(agreed(r, sv_volume_build_trees(out->v, r->leaf, (float)r->tol))); /* before the gather below */
  out->t.bono = sv_time_now() - t;
  if (r->store && (r->nranks <= 1 || out->key_global)) {
    /* over ranks the blocks come together at rank 0, which writes the entry a single process would */
    t = sv_time_now();
    sv_volume *whole = NULL;
    sv_status st = r->nranks > 1 ? sv_par_gather_volume(r->comm, out->v, 0, &whole) : SV_OK;
    if (st == SV_OK && rank_of(r) == 0) {
      char real[4096];
      st = sv_store_put(r->store, &out->key, whole ? whole : out->v,
                        r->path && realpath(r->path, real) ? real : r->name,
                        out->time);
      out->stored = st == SV_OK;
    }
    if (st != SV_OK) {
      SV_WARN("the volume was not stored: %s", sv_last_error());
      out->store_failed = 1;
    }
    sv_volume_destroy(&whole);
    out->t.store = sv_time_now() - t;
  }
  return SV_OK;
}

/* Loads the entry when the store has it; 0 with out->v NULL when not (or when it was damaged). */
/* Over several ranks each loads the blocks it owns; the entry counts only if every rank got its
 * blocks (a damaged copy is then left to a single process to rebuild). */
static sv_status try_store_ranks(const pl_request *r, pl_result *out)
{
  const double t = sv_time_now();
  int rank, *owned = NULL, n = 0;
  MPI_Comm_rank(r->comm, &rank);
  sv_status st = sv_store_open_entry(r->store, &out->key, &out->entry);
  if (st == SV_OK)
    st = sv_par_owned(out->layout, out->owner, rank, &owned, &n);
  if (st == SV_OK)
    st = sv_store_load(out->entry, owned, n, &out->v);
  free(owned);
  int got[2] = {st == SV_OK, st == SV_ERR_CORRUPT}; /* loaded everywhere, damaged somewhere */
  got[1] = -got[1];
  if (all_ints(r, got, 2, MPI_MIN) != SV_OK) {
    sv_volume_destroy(&out->v);
    sv_store_entry_close(&out->entry);
    return SV_ERR_MPI;
  }
  const int loaded = got[0], damaged = got[1] < 0;
  out->t.load = sv_time_now() - t;
  if (!loaded) {
    if (st != SV_OK && st != SV_ERR_NOT_FOUND)
      SV_WARN("the store entry cannot be used on every rank, resampling: %s", sv_last_error());
    if (damaged && rank == 0) { /* rank 0 writes the entry again: its copy goes first */
      if (out->entry)
        sv_store_discard(r->store, out->entry);
      else
        sv_store_discard_broken(r->store, &out->key);
    }
    sv_volume_destroy(&out->v);
    sv_store_entry_close(&out->entry);
    sv_error_clear();
    return SV_OK;
  }
  out->layout = sv_store_entry_layout(out->entry);
  out->from_store = 1;
  out->origin = SV_ORIGIN_STORE;
  out->gradients_used = r->gradients;
  return sv_par_volume_totals(r->comm, out->v); /* the whole volume's range on every rank */
}

static sv_status try_store(const pl_request *r, pl_result *out)
{
  if (!r->store)
    return SV_OK;
  if (r->nranks > 1)
    return try_store_ranks(r, out);
  const double t = sv_time_now();
  sv_status st = sv_store_open_entry(r->store, &out->key, &out->entry);
  if (st == SV_OK)
    st = sv_store_load(out->entry, NULL, 0, &out->v);
  out->t.load = sv_time_now() - t;
  if (st == SV_OK) {
    out->layout = sv_store_entry_layout(out->entry);
    out->from_store = 1;
    out->origin = SV_ORIGIN_STORE;
    out->gradients_used = r->gradients;
    return SV_OK;
  }
  if (st == SV_ERR_NOT_FOUND) {
    sv_store_entry_close(&out->entry);
    sv_error_clear();
    return SV_OK;
  }
  if (st == SV_ERR_CORRUPT) {
    SV_WARN("damaged store entry, rebuilding it: %s", sv_last_error());
    if (out->entry)
      sv_store_discard(r->store, out->entry); /* this copy only: another process may have written a good one */
    else
      sv_store_discard_broken(r->store, &out->key); /* the index itself is unreadable, or another key's */
    sv_store_entry_close(&out->entry);
    sv_error_clear();
    return SV_OK;
  }
  sv_store_entry_close(&out->entry);
  return st;
}

/* The cache holds this process's blocks: over ranks, those of its rank under that split. */
static sv_key cache_key(const pl_request *r, const pl_result *out)
{
  if (r->nranks <= 1)
    return out->key;
  int rank = 0;
  MPI_Comm_rank(r->comm, &rank);
  const int who[4] = {rank, r->nranks, (int)r->ownership, out->distributed};
  unsigned char buf[sizeof out->key.bytes + sizeof who];
  memcpy(buf, out->key.bytes, sizeof out->key.bytes);
  memcpy(buf + sizeof out->key.bytes, who, sizeof who);
  XXH128_canonical_t c;
  XXH128_canonicalFromHash(&c, XXH3_128bits(buf, sizeof buf));
  sv_key k;
  memcpy(k.bytes, c.digest, sizeof k.bytes);
  return k;
}

/* The resident volume of out->key, when every rank has its part in its cache. */
static sv_status try_resident(const pl_request *r, pl_result *out)
{
  if (!r->cache)
    return SV_OK;
  const sv_key k = cache_key(r, out);
  sv_volume *v = sv_cache_get(r->cache, &k);
  int hit = v != NULL;
  const sv_status st = all_ints(r, &hit, 1, MPI_MIN);
  if (st != SV_OK || !hit) {
    sv_volume_destroy(&v);
    return st;
  }
  out->v = v;
  out->layout = v->layout;
  out->from_cache = 1;
  out->origin = SV_ORIGIN_RESIDENT;
  out->gradients_used = r->gradients;
  return SV_OK;
}

static void keep_resident(const pl_request *r, const pl_result *out)
{
  if (r->cache && out->v && !out->from_cache) {
    const sv_key k = cache_key(r, out);
    if (sv_cache_put(r->cache, &k, out->v) != SV_OK) /* not kept: the next request resamples */
      SV_WARN("%s", sv_last_error());
  }
}

static void make_key(const pl_request *r, const sv_input_record *rec, const sv_layout *l, sv_key *key)
{
  sv_volume_params p = {rec, r->field, r->component, l, r->gradients, r->leaf, (float)r->tol, r->half};
  sv_volume_key(&p, key);
}


/* A failure about the mesh's content (a field out of range), named by the input's file. */
static sv_status of_input(const pl_request *r, sv_status st)
{
  if (st != SV_OK && strncmp(sv_last_error(), r->name, strlen(r->name)))
    return sv_error_prefix(st, "%s", r->name);
  return st;
}

/* Over several ranks, which one owns each supervoxel of out->layout. */
static sv_status assign_owners(const pl_request *r, pl_result *out)
{
  if (r->nranks <= 1)
    return SV_OK;
  SV_CALL(SV_ALLOC(out->owner, (size_t)(out->layout->n ? out->layout->n : 1), "supervoxel owners"));
  return sv_par_assign(out->layout, r->nranks, r->ownership, out->owner);
}

/* The record of an input from the cache or the store, when either has one for its fingerprint. */
static int known_record(const pl_request *r, const sv_key *fp, int kind, sv_input_record *rec)
{
  int have = r->cache && pl_cache_record_get(r->cache, fp, rec) == SV_OK && rec->kind == kind;
  if (!have && r->store)
    have = sv_store_input_get(r->store, fp, rec) == SV_OK && rec->kind == kind;
  sv_error_clear();
  return have;
}

static void keep_record(const pl_request *r, const sv_key *fp, const sv_input_record *rec)
{
  if (r->cache)
    pl_cache_record_put(r->cache, fp, rec);
  if (r->store && sv_store_input_put(r->store, fp, rec) != SV_OK)
    SV_WARN("%s", sv_last_error());
}

/* Rank 0's lookup of the input (its fingerprint, whether the cache or store knows it, and the
 * record), to every rank: the files' identity may differ between nodes. */
static sv_status share_lookup(const pl_request *r, sv_key *fp, int *have, sv_input_record *rec)
{
  SV_CALL(from_rank0(r, fp, (int)sizeof *fp));
  SV_CALL(from_rank0(r, have, (int)sizeof *have));
  return from_rank0(r, rec, (int)sizeof *rec);
}

static sv_status get_grid(const pl_request *r, pl_result *out)
{
  out->is_grid = 1;
  sv_input_record rec;
  memset(&rec, 0, sizeof rec);
  sv_key fp;
  int have = 0;
  double t = sv_time_now();
  const char *files[1] = {r->path};
  memset(&fp, 0, sizeof fp);
  if (r->store || r->cache) {
    sv_status st = SV_OK;
    if (rank_of(r) == 0) {
      st = sv_input_fingerprint(files, 1, r->field, 0, &fp);
      have = st == SV_OK && known_record(r, &fp, 1, &rec);
    }
    SV_CALL(agreed(r, st));
    SV_CALL(share_lookup(r, &fp, &have, &rec));
  }
  out->t.fingerprint = sv_time_now() - t;
  sv_vdb_grid *g = NULL;
  if (!have) {
    t = sv_time_now();
    SV_CALL(agreed(r, sv_vdb_read(r->path, r->field, NULL, &g)));
    out->t.read = sv_time_now() - t;
    t = sv_time_now();
    sv_status st = agreed(r, grid_record(r, g, &rec));
    out->t.hash = sv_time_now() - t;
    if (st == SV_OK && (r->store || r->cache) && rank_of(r) == 0)
      keep_record(r, &fp, &rec);
    else if (st == SV_OK && r->cache)
      pl_cache_record_put(r->cache, &fp, &rec);
    if (st != SV_OK) {
      sv_vdb_grid_destroy(&g);
      return st;
    }
  }
  out->time = rec.time;
  int32_t lo[3], dims[3];
  sv_status st = grid_box(r, &rec, lo, dims);
  if (st == SV_OK)
    st = grid_layout(r, lo, dims, &rec, &out->own_layout);
  st = agreed(r, st);
  if (st == SV_OK) {
    out->layout = out->own_layout;
    st = agreed(r, assign_owners(r, out));
  }
  if (st == SV_OK) {
    make_key(r, &rec, out->layout, &out->key);
    out->key_global = 1; /* from the file's bytes, the same on every rank */
    st = try_resident(r, out);
    if (st == SV_OK && !out->v)
      st = try_store(r, out);
  }
  if (st == SV_OK && !out->v) {
    if (!g) {
      t = sv_time_now();
      st = agreed(r, sv_vdb_read(r->path, r->field, NULL, &g));
      out->t.read += sv_time_now() - t;
    }
    if (st == SV_OK)
      st = import_grid(r, lo, g, out);
    if (st == SV_OK)
      st = agreed(r, finish(r, out));
  }
  if (st == SV_OK)
    keep_resident(r, out);
  sv_vdb_grid_destroy(&g);
  return st;
}

/* The fingerprint of a file's step: the files' identities (sizes, times, inodes), not their bytes. */
static sv_status file_fingerprint(const pl_request *r, sv_dataset *ds, sv_key *fp)
{
  const int np = sv_dataset_pieces(ds, r->step);
  const char **files = malloc(sizeof *files * (size_t)(np + 1));
  SV_CHECK(files, SV_ERR_NOMEM, "out of memory");
  files[0] = r->path;
  for (int i = 0; i < np; ++i)
    files[i + 1] = sv_dataset_piece_path(ds, r->step, i);
  const sv_status st = sv_input_fingerprint(files, np + 1, r->field, r->step, fp);
  free(files);
  return st;
}

static sv_status get_mesh(const pl_request *r, pl_result *out)
{
  sv_dataset *ds = NULL;
  if (!r->memory)
    SV_CALL(agreed(r, sv_dataset_open(r->path, &(sv_read_options){.allow_outside_pieces = r->allow_outside_pieces}, &ds)));
  sv_status st = SV_OK;
  sv_input_record rec;
  memset(&rec, 0, sizeof rec);
  sv_key fp;
  memset(&fp, 0, sizeof fp);
  int have = 0;
  double t = sv_time_now();
  if (ds && (r->store || r->cache)) {
    if (rank_of(r) == 0) { /* one rank asks: the files' identity may differ between nodes */
      st = file_fingerprint(r, ds, &fp);
      have = st == SV_OK && known_record(r, &fp, 0, &rec);
    }
    SV_TRY(st, agreed(r, st), done);
    SV_TRY(st, share_lookup(r, &fp, &have, &rec), done);
  }
  out->t.fingerprint = sv_time_now() - t;
  if (!have) {
    SV_TRY(st, read_mesh(r, ds, out), done);
    t = sv_time_now();
    /* a rank left without pieces (more ranks than pieces) has no arrays to describe */
    if (!(out->distributed && out->use->ncells == 0))
      SV_TRY(st, agreed(r, sv_input_record_of(out->use, r->field, &rec)), done);
    else
      SV_TRY(st, agreed(r, SV_OK), done);
    if (out->distributed)
      rec.time = ds ? sv_dataset_time(ds, r->step) : r->memory_time;
    else if (r->memory)
      rec.time = r->memory_time;
    out->t.hash = sv_time_now() - t;
    /* pieces over ranks give each rank a record of its own pieces: only a whole mesh's is kept */
    if (ds && (r->store || r->cache) && !out->distributed && rank_of(r) == 0)
      keep_record(r, &fp, &rec);
    else if (ds && r->cache && !out->distributed)
      pl_cache_record_put(r->cache, &fp, &rec);
  }
  /* a single process's key: the whole mesh here, or pieces read as one process merges them (each
   * sample from the lowest rank is from the lowest cell). A cut file's merge breaks ties between
   * cells on a shared face by rank, not by cell: its volume is not quite a single process's. */
  const int cut = ds && r->nranks > 1 && r->partition >= 0 && sv_dataset_pieces(ds, r->step) == 1;
  out->key_global = !cut && (have || !out->distributed);
  out->time = rec.time;
  if (out->distributed && !have) /* the layout covers every rank's pieces */
    SV_TRY(st, sv_par_bounds(r->comm, out->use, rec.bounds), done);
  SV_TRY(st, agreed(r, sv_layout_create(rec.bounds, &r->layout, &out->own_layout)), done);
  out->layout = out->own_layout;
  SV_TRY(st, agreed(r, assign_owners(r, out)), done);
  make_key(r, &rec, out->layout, &out->key);
  if (out->distributed && !out->key_global)
    SV_TRY(st, combine_keys(r, &out->key), done);
  SV_TRY(st, try_resident(r, out), done);
  if (!out->v)
    SV_TRY(st, try_store(r, out), done);
  if (out->v)
    goto done;
  if (!out->use)
    SV_TRY(st, read_mesh(r, ds, out), done);
  SV_TRY(st, agreed(r, of_input(r, resample_mesh(r, out))), done);
  SV_TRY(st, agreed(r, finish(r, out)), done);
done:
  if (st == SV_OK)
    keep_resident(r, out);
  sv_dataset_destroy(&ds);
  return st;
}

sv_status pl_get(const pl_request *r, pl_result *out)
{
  memset(out, 0, sizeof *out);
  int vdb = !r->memory && rank_of(r) == 0 && sv_file_is_vdb(r->path); /* rank 0 decides the path for all */
  sv_status st = from_rank0(r, &vdb, (int)sizeof vdb);
  if (st == SV_OK)
    st = vdb ? get_grid(r, out) : get_mesh(r, out);
  if (st != SV_OK)
    pl_result_free(out);
  return st;
}

/* The whole way again, for a volume that has nothing to reuse. */
static sv_status again(const pl_request *r, pl_result *out)
{
  pl_result_free(out);
  return pl_get(r, out);
}

sv_status pl_next(const pl_request *r, pl_result *out)
{
  /* every rank reuses its map, or every rank goes the whole way: the paths' collectives differ.
   * Over ranks, one that fills no supervoxel has no map, and needs none. */
  int reuse = !(out->from_store || out->from_cache || out->is_grid || !out->use || (!out->map && r->nranks <= 1));
  sv_status st = all_ints(r, &reuse, 1, MPI_MIN);
  if (st != SV_OK || !reuse) {
    if (st != SV_OK)
      pl_result_free(out);
    return st != SV_OK ? st : again(r, out);
  }
  if (r->cache && !r->memory) { /* a resident volume of a known file costs no read */
    pl_result probe;
    memset(&probe, 0, sizeof probe);
    sv_input_record rec;
    memset(&rec, 0, sizeof rec);
    sv_key fp;
    memset(&fp, 0, sizeof fp);
    int have = 0;
    if (rank_of(r) == 0) {
      sv_dataset *ds = NULL;
      if (sv_dataset_open(r->path, &(sv_read_options){.allow_outside_pieces = r->allow_outside_pieces}, &ds) == SV_OK &&
          file_fingerprint(r, ds, &fp) == SV_OK)
        have = known_record(r, &fp, 0, &rec);
      sv_error_clear(); /* not known: read below, which says what is wrong */
      sv_dataset_destroy(&ds);
    }
    st = share_lookup(r, &fp, &have, &rec);
    if (st == SV_OK && have) {
      probe.distributed = out->distributed;
      make_key(r, &rec, out->layout, &probe.key);
      st = try_resident(r, &probe);
      if (st == SV_OK && probe.v) { /* keep the map and mesh for the steps after */
        sv_volume_destroy(&out->v);
        out->v = probe.v;
        out->key = probe.key;
        out->time = rec.time;
        out->origin = SV_ORIGIN_RESIDENT;
        out->stored = 0;
        out->t = (sv_stage_times){0};
        return SV_OK;
      }
    }
    if (st != SV_OK) {
      pl_result_free(out);
      return st;
    }
  }
  sv_dataset *ds = NULL;
  if (!r->memory) {
    st = agreed(r, sv_dataset_open(r->path, &(sv_read_options){.allow_outside_pieces = r->allow_outside_pieces}, &ds));
    if (st != SV_OK) {
      pl_result_free(out);
      return st;
    }
  }
  pl_result next;
  memset(&next, 0, sizeof next);
  next.distributed = out->distributed;
  next.split = out->split; /* cut the same way as the step before */
  out->split = NULL;
  st = agreed(r, read_mesh(r, ds, &next));
  out->split = next.split;
  next.split = NULL;
  /* the same cells on every rank, or every rank maps again (a moving or adapted mesh); by their
   * hash, since the caller's previous mesh in memory may be gone or changed in place */
  sv_key geometry;
  memset(&geometry, 0, sizeof geometry);
  if (st == SV_OK)
    geometry = geometry_of(next.use);
  int same = st == SV_OK && !memcmp(&geometry, &out->geometry, sizeof geometry) && next.distributed == out->distributed;
  if (st == SV_OK)
    st = all_ints(r, &same, 1, MPI_MIN);
  if (st == SV_OK && !same) {
    SV_INFO("%s: step %d has other cells than the step before: resampling it from the start", r->name, r->step);
    sv_mesh_destroy(&next.mesh);
    sv_dataset_destroy(&ds);
    return again(r, out);
  }
  /* from here on out keeps its layout, map and coloring, and takes the new mesh and volume */
  if (st == SV_OK) {
    if (next.mesh) {
      sv_mesh_destroy(&out->mesh);
      out->mesh = next.mesh;
      next.mesh = NULL;
    }
    out->use = next.use;
    out->geometry = geometry;
    out->t = (sv_stage_times){.read = next.t.read}; /* the rest is this step's, below */
    out->time = r->memory ? r->memory_time : sv_dataset_steps(ds) > 1 ? sv_dataset_time(ds, r->step) : out->use->time;
    sv_volume_destroy(&out->v);
    out->stored = out->store_failed = 0;
    out->origin = SV_ORIGIN_GATHERED;
    const sv_field fd = {r->field, -1, r->component};
    const double t = sv_time_now();
    st = r->nranks > 1 ? sv_par_resample_again(r->comm, out->map, out->use, out->distributed, out->layout, out->owner, &fd,
                                               &out->v)
                       : sv_resample(out->map, out->use, &fd, &out->v);
    st = of_input(r, st);
    out->t.resample = sv_time_now() - t;
  }
  /* the key of this step: from the whole mesh, which pieces over ranks do not have */
  out->key_global = r->nranks <= 1 || !out->distributed;
  if (st == SV_OK && (r->store || r->cache)) {
    sv_input_record rec;
    memset(&rec, 0, sizeof rec);
    const int empty = out->distributed && out->use->ncells == 0; /* a rank left without pieces */
    st = agreed(r, empty ? SV_OK : sv_input_record_of(out->use, r->field, &rec));
    if (st == SV_OK) {
      make_key(r, &rec, out->layout, &out->key);
      if (out->distributed && !out->key_global)
        st = combine_keys(r, &out->key);
    }
  }
  if (st == SV_OK)
    st = agreed(r, gradients_of(r, out));
  if (st == SV_OK)
    st = agreed(r, finish(r, out));
  if (st == SV_OK)
    keep_resident(r, out);
  sv_mesh_destroy(&next.mesh); /* NULL once taken */
  sv_dataset_destroy(&ds);
  if (st != SV_OK)
    pl_result_free(out);
  return st;
}
