/* Volumes through the store: fingerprint the input, look up the entry, load it or make it. */
#include "volume_source.h"
#include "cli.h"

#include "core/alloc.h"
#include "core/files.h"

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
#include <xxhash.h>

int is_vdb_file(const char *path)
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

static int rank_of(const volume_request *r)
{
  int rank = 0;
  if (r->nranks > 1)
    MPI_Comm_rank(r->comm, &rank);
  return rank;
}

void volume_result_free(volume_result *r)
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
static sv_status read_mesh(const volume_request *r, sv_dataset *ds, volume_result *out)
{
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
  out->t_read += sv_time_now() - t;
  /* nothing to resample is said as such, not later as a field without finite values */
  int64_t cells[2] = {out->mesh->ncells, out->mesh->skipped.lower_dimensional + out->mesh->skipped.polyhedra};
  if (r->nranks > 1 && out->distributed)
    SV_CHECK(MPI_Allreduce(MPI_IN_PLACE, cells, 2, MPI_INT64_T, MPI_SUM, r->comm) == MPI_SUCCESS, SV_ERR_MPI,
             "counting cells over the ranks failed");
  SV_CHECK(cells[0] > 0 || cells[1] == 0, SV_ERR_ARG,
           "%s: no volume cells to resample: its %lld cells are all lower-dimensional (triangles, lines, ...) or "
           "polyhedra, which supervox skips",
           r->path, (long long)cells[1]);
  SV_CHECK(cells[0] > 0, SV_ERR_ARG, "%s: the mesh has no cells to resample", r->path);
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
static sv_status gradients_of(const volume_request *r, volume_result *out)
{
  const double t = sv_time_now();
  const sv_mesh *m = out->mesh;
  int mode = !strcmp(r->gradients, "vertex") ? 1 : !strcmp(r->gradients, "central") ? 2 : !strcmp(r->gradients, "auto") ? 3 : 0;
  const sv_array *a = sv_mesh_find_array(m, r->field, SV_POINT_DATA);
  if (mode == 3) /* with pieces each rank would judge its own: central, the same everywhere */
    mode = out->distributed || sv_gradient_prefer_central(m, out->layout) || !a ? 2 : 1;
  out->gradients_used = mode == 1 ? "vertex" : mode == 2 ? "central" : "none";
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
  out->t_gradients += sv_time_now() - t;
  return SV_OK;
}

static sv_status resample_mesh(const volume_request *r, volume_result *out)
{
  const sv_mesh *m = out->mesh;
  sv_field fd = {r->field, -1, r->component};
  double t = sv_time_now();
  if (r->nranks > 1) {
    SV_CALL(sv_par_resample(r->comm, m, out->distributed, out->layout, out->owner, &fd, &out->map, &out->v, &out->stats));
  } else {
    SV_CALL(sv_resample_first(m, out->layout, NULL, 0, &fd, &out->map, &out->v));
    out->stats = *sv_resample_map_stats(out->map);
  }
  out->t_resample = sv_time_now() - t;
  return gradients_of(r, out);
}

/* ---- .vdb grids ---- */

static sv_status hash_file(const char *path, sv_key *out)
{
  FILE *f = NULL;
  SV_CALL(sv_fopen_input(path, &f));
  XXH3_state_t *s = XXH3_createState();
  static char buf[1 << 20];
  size_t n;
  XXH3_128bits_reset(s);
  while ((n = fread(buf, 1, sizeof buf, f)) > 0)
    XXH3_128bits_update(s, buf, n);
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
static sv_status grid_record(const volume_request *r, sv_vdb_grid *g, sv_input_record *rec)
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
static sv_status grid_box(const volume_request *r, const sv_input_record *rec, int32_t lo[3], int32_t dims[3])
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
static sv_status grid_layout(const volume_request *r, const int32_t lo[3], const int32_t dims[3],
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

static sv_status import_grid(const volume_request *r, const int32_t lo[3], sv_vdb_grid *g, volume_result *out)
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
  out->t_resample = sv_time_now() - t;
  t = sv_time_now();
  SV_CHECK(strcmp(r->gradients, "vertex") != 0, SV_ERR_ARG, "%s: a grid has no vertices: use --gradients central",
           r->path);
  out->gradients_used = "none";
  if (strcmp(r->gradients, "none") != 0) {
    SV_CALL(r->nranks > 1 ? sv_par_gradients_central(r->comm, out->v, out->owner) : sv_volume_gradients_central(out->v));
    out->gradients_used = "central";
  }
  out->t_gradients = sv_time_now() - t;
  return SV_OK;
}

/* ---- both ---- */

/* Half-float storage: round the samples first, so the trees and ranges describe the values the
 * store gives back, bit for bit. Blocks with values beyond the half range stay in full. */
static void round_half(volume_result *out)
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

static sv_status finish(const volume_request *r, volume_result *out)
{
  if (r->half && r->store)
    round_half(out);
  double t = sv_time_now();
  SV_CALL(sv_volume_build_trees(out->v, r->leaf, (float)r->tol));
  out->t_bono = sv_time_now() - t;
  if (r->store && (r->nranks <= 1 || out->key_global)) {
    /* over ranks the blocks come together at rank 0, which writes the entry a single process would */
    t = sv_time_now();
    sv_volume *whole = NULL;
    sv_status st = r->nranks > 1 ? sv_par_gather_volume(r->comm, out->v, 0, &whole) : SV_OK;
    if (st == SV_OK && rank_of(r) == 0) {
      char real[4096];
      st = sv_store_put(r->store, &out->key, whole ? whole : out->v, realpath(r->path, real) ? real : r->path,
                        out->time);
      out->stored = st == SV_OK;
    }
    if (st != SV_OK) {
      SV_WARN("the volume was not stored: %s", sv_last_error());
      out->store_failed = 1;
    }
    sv_volume_destroy(&whole);
    out->t_store = sv_time_now() - t;
  }
  return SV_OK;
}

/* Loads the entry when the store has it; 0 with out->v NULL when not (or when it was damaged). */
/* Over several ranks each loads the blocks it owns; the entry counts only if every rank got its
 * blocks (a damaged copy is then left to a single process to rebuild). */
static sv_status try_store_ranks(const volume_request *r, volume_result *out)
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
  int loaded = st == SV_OK;
  MPI_Allreduce(MPI_IN_PLACE, &loaded, 1, MPI_INT, MPI_MIN, r->comm);
  out->t_load = sv_time_now() - t;
  if (!loaded) {
    if (st != SV_OK && st != SV_ERR_NOT_FOUND)
      SV_WARN("the store entry cannot be used on every rank, resampling: %s", sv_last_error());
    sv_volume_destroy(&out->v);
    sv_store_entry_close(&out->entry);
    sv_error_clear();
    return SV_OK;
  }
  out->layout = sv_store_entry_layout(out->entry);
  out->from_store = 1;
  out->gradients_used = r->gradients;
  return sv_par_volume_totals(r->comm, out->v); /* the whole volume's range on every rank */
}

static sv_status try_store(const volume_request *r, volume_result *out)
{
  if (!r->store)
    return SV_OK;
  if (r->nranks > 1)
    return try_store_ranks(r, out);
  const double t = sv_time_now();
  sv_status st = sv_store_open_entry(r->store, &out->key, &out->entry);
  if (st == SV_OK)
    st = sv_store_load(out->entry, NULL, 0, &out->v);
  out->t_load = sv_time_now() - t;
  if (st == SV_OK) {
    out->layout = sv_store_entry_layout(out->entry);
    out->from_store = 1;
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

static void make_key(const volume_request *r, const sv_input_record *rec, const sv_layout *l, sv_key *key)
{
  sv_volume_params p = {rec, r->field, r->component, l, r->gradients, r->leaf, (float)r->tol, r->half};
  sv_volume_key(&p, key);
}

/* Over several ranks every stage ends with all of them agreeing on its status, so a rank that
 * fails (a missing piece, a field absent from one) stops the others instead of leaving them
 * waiting in the next collective. */
static sv_status agreed(const volume_request *r, sv_status st)
{
  return r->nranks > 1 ? sv_par_agree(r->comm, st) : st;
}

/* A failure about the mesh's content (a field out of range), named by the input's file. */
static sv_status of_input(const volume_request *r, sv_status st)
{
  if (st != SV_OK && strncmp(sv_last_error(), r->path, strlen(r->path)))
    return sv_error_prefix(st, "%s", r->path);
  return st;
}

/* Over several ranks, which one owns each supervoxel of out->layout. */
static sv_status assign_owners(const volume_request *r, volume_result *out)
{
  if (r->nranks <= 1)
    return SV_OK;
  SV_CALL(SV_ALLOC(out->owner, (size_t)(out->layout->n ? out->layout->n : 1), "supervoxel owners"));
  return sv_par_assign(out->layout, r->nranks, r->ownership, out->owner);
}

static sv_status get_grid(const volume_request *r, volume_result *out)
{
  out->is_grid = 1;
  sv_input_record rec;
  memset(&rec, 0, sizeof rec);
  sv_key fp;
  int have = 0;
  double t = sv_time_now();
  const char *files[1] = {r->path};
  if (r->store) {
    SV_CALL(sv_input_fingerprint(files, 1, r->field, 0, &fp));
    have = sv_store_input_get(r->store, &fp, &rec) == SV_OK && rec.kind == 1;
    sv_error_clear();
  }
  out->t_fingerprint = sv_time_now() - t;
  sv_vdb_grid *g = NULL;
  if (!have) {
    t = sv_time_now();
    SV_CALL(agreed(r, sv_vdb_read(r->path, r->field, NULL, &g)));
    out->t_read = sv_time_now() - t;
    t = sv_time_now();
    sv_status st = agreed(r, grid_record(r, g, &rec));
    out->t_hash = sv_time_now() - t;
    if (st == SV_OK && r->store && rank_of(r) == 0 && sv_store_input_put(r->store, &fp, &rec) != SV_OK)
      SV_WARN("%s", sv_last_error());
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
  if (st == SV_OK) {
    out->layout = out->own_layout;
    st = agreed(r, assign_owners(r, out));
  }
  if (st == SV_OK) {
    make_key(r, &rec, out->layout, &out->key);
    out->key_global = 1; /* from the file's bytes, the same on every rank */
    st = try_store(r, out);
  }
  if (st == SV_OK && !out->v) {
    if (out->from_store == 0 && !g) {
      t = sv_time_now();
      st = agreed(r, sv_vdb_read(r->path, r->field, NULL, &g));
      out->t_read += sv_time_now() - t;
    }
    if (st == SV_OK)
      st = import_grid(r, lo, g, out);
    if (st == SV_OK)
      st = agreed(r, finish(r, out));
  }
  sv_vdb_grid_destroy(&g);
  return st;
}

static sv_status get_mesh(const volume_request *r, volume_result *out)
{
  sv_dataset *ds = NULL;
  SV_CALL(agreed(r, sv_dataset_open(r->path, &(sv_read_options){.allow_outside_pieces = r->allow_outside_pieces}, &ds)));
  sv_status st = SV_OK;
  sv_input_record rec;
  memset(&rec, 0, sizeof rec);
  sv_key fp;
  int have = 0;
  const char **files = NULL;
  double t = sv_time_now();
  if (r->store) {
    const int np = sv_dataset_pieces(ds, r->step);
    files = malloc(sizeof *files * (size_t)(np + 1));
    SV_TRY(st, agreed(r, files ? SV_OK : sv_error(SV_ERR_NOMEM, "out of memory")), done);
    files[0] = r->path;
    for (int i = 0; i < np; ++i)
      files[i + 1] = sv_dataset_piece_path(ds, r->step, i);
    int rank = 0;
    if (r->nranks > 1)
      MPI_Comm_rank(r->comm, &rank);
    if (rank == 0) { /* one rank asks: the files' identity may differ between nodes */
      st = sv_input_fingerprint(files, np + 1, r->field, r->step, &fp);
      have = st == SV_OK && sv_store_input_get(r->store, &fp, &rec) == SV_OK && rec.kind == 0;
    }
    SV_TRY(st, agreed(r, st), done);
    sv_error_clear();
    if (r->nranks > 1) {
      MPI_Bcast(&have, 1, MPI_INT, 0, r->comm);
      MPI_Bcast(&rec, (int)sizeof rec, MPI_BYTE, 0, r->comm);
    }
  }
  out->t_fingerprint = sv_time_now() - t;
  if (!have) {
    SV_TRY(st, read_mesh(r, ds, out), done);
    t = sv_time_now();
    /* a rank left without pieces (more ranks than pieces) has no arrays to describe */
    if (!(out->distributed && out->mesh->ncells == 0))
      SV_TRY(st, agreed(r, sv_input_record_of(out->mesh, r->field, &rec)), done);
    else
      SV_TRY(st, agreed(r, SV_OK), done);
    if (out->distributed)
      rec.time = sv_dataset_time(ds, r->step);
    out->t_hash = sv_time_now() - t;
    /* pieces over ranks give each rank a record of its own pieces: only a whole mesh's is kept */
    if (r->store && !out->distributed && rank_of(r) == 0 && sv_store_input_put(r->store, &fp, &rec) != SV_OK)
      SV_WARN("%s", sv_last_error());
  }
  /* a single process's key: the whole mesh here, or pieces read as one process merges them (each
   * sample from the lowest rank is from the lowest cell). A cut file's merge breaks ties between
   * cells on a shared face by rank, not by cell: its volume is not quite a single process's. */
  const int cut = r->nranks > 1 && r->partition >= 0 && sv_dataset_pieces(ds, r->step) == 1;
  out->key_global = !cut && (have || !out->distributed);
  out->time = rec.time;
  if (out->distributed && !have) /* the layout covers every rank's pieces */
    SV_TRY(st, sv_par_bounds(r->comm, out->mesh, rec.bounds), done);
  SV_TRY(st, agreed(r, sv_layout_create(rec.bounds, &r->layout, &out->own_layout)), done);
  out->layout = out->own_layout;
  SV_TRY(st, agreed(r, assign_owners(r, out)), done);
  make_key(r, &rec, out->layout, &out->key);
  SV_TRY(st, try_store(r, out), done);
  if (out->v)
    goto done;
  if (!out->mesh)
    SV_TRY(st, read_mesh(r, ds, out), done);
  SV_TRY(st, agreed(r, of_input(r, resample_mesh(r, out))), done);
  SV_TRY(st, agreed(r, finish(r, out)), done);
done:
  free(files);
  sv_dataset_destroy(&ds);
  return st;
}

sv_status volume_get(const volume_request *r, volume_result *out)
{
  memset(out, 0, sizeof *out);
  const sv_status st = is_vdb_file(r->path) ? get_grid(r, out) : get_mesh(r, out);
  if (st != SV_OK)
    volume_result_free(out);
  return st;
}

/* 1 when b has a's points and cells, bit for bit: a's map holds for b. */
static int same_geometry(const sv_mesh *a, const sv_mesh *b)
{
  if (a->npoints != b->npoints || a->ncells != b->ncells)
    return 0;
  if (a->ncells == 0)
    return 1;
  return !memcmp(a->points, b->points, sizeof(double) * 3 * (size_t)a->npoints) &&
         !memcmp(a->cell_offsets, b->cell_offsets, sizeof(int64_t) * (size_t)(a->ncells + 1)) &&
         !memcmp(a->cell_conn, b->cell_conn, sizeof(int64_t) * (size_t)a->cell_offsets[a->ncells]) &&
         !memcmp(a->cell_types, b->cell_types, (size_t)a->ncells);
}

sv_status volume_next_step(const volume_request *r, volume_result *out)
{
  if (out->from_store || out->is_grid || !out->mesh) { /* nothing to reuse: the whole way */
    volume_result_free(out);
    return volume_get(r, out);
  }
  sv_dataset *ds = NULL;
  SV_CALL(agreed(r, sv_dataset_open(r->path, &(sv_read_options){.allow_outside_pieces = r->allow_outside_pieces}, &ds)));
  volume_result next;
  memset(&next, 0, sizeof next);
  next.distributed = out->distributed;
  next.split = out->split; /* cut the same way as the step before */
  out->split = NULL;
  sv_status st = read_mesh(r, ds, &next);
  out->split = next.split;
  next.split = NULL;
  /* the same cells on every rank, or every rank maps again (a moving or adapted mesh) */
  int same = st == SV_OK && same_geometry(out->mesh, next.mesh) && next.distributed == out->distributed;
  if (st == SV_OK && r->nranks > 1)
    MPI_Allreduce(MPI_IN_PLACE, &same, 1, MPI_INT, MPI_MIN, r->comm);
  if (st == SV_OK && !same) {
    SV_INFO("%s: step %d has other cells than the step before: resampling it from the start", r->path, r->step);
    sv_mesh_destroy(&next.mesh);
    sv_dataset_destroy(&ds);
    volume_result_free(out);
    return volume_get(r, out);
  }
  /* from here on out keeps its layout, map and coloring, and takes the new mesh and volume */
  if (st == SV_OK) {
    sv_mesh_destroy(&out->mesh);
    out->mesh = next.mesh;
    next.mesh = NULL;
    out->t_read = next.t_read;
    out->time = sv_dataset_steps(ds) > 1 ? sv_dataset_time(ds, r->step) : out->mesh->time;
    sv_volume_destroy(&out->v);
    out->t_fingerprint = out->t_hash = out->t_load = out->t_store = out->t_bono = out->t_gradients = 0;
    out->stored = 0;
    const sv_field fd = {r->field, -1, r->component};
    const double t = sv_time_now();
    st = r->nranks > 1 ? sv_par_resample_again(r->comm, out->map, out->mesh, out->distributed, out->layout, out->owner, &fd,
                                               &out->v)
                       : sv_resample(out->map, out->mesh, &fd, &out->v);
    st = of_input(r, st);
    out->t_resample = sv_time_now() - t;
  }
  /* the key of this step: from the whole mesh, which pieces over ranks do not have */
  out->key_global = r->nranks <= 1 || !out->distributed;
  if (st == SV_OK && r->store && out->key_global) {
    sv_input_record rec;
    st = sv_input_record_of(out->mesh, r->field, &rec);
    if (st == SV_OK)
      make_key(r, &rec, out->layout, &out->key);
  }
  if (st == SV_OK)
    st = agreed(r, gradients_of(r, out));
  if (st == SV_OK)
    st = agreed(r, finish(r, out));
  sv_dataset_destroy(&ds);
  if (st != SV_OK)
    volume_result_free(out);
  return st;
}

/* The store options every volume command shares. */
sv_status volume_open_store(const char *dir, int no_store, const char *max, const char *compression, int half,
                            sv_store **out)
{
  *out = NULL;
  if (no_store)
    return SV_OK;
  sv_store_options so;
  sv_store_options_init(&so);
  so.dir = dir;
  so.half = half;
  if (max)
    SV_CALL(sv_parse_size(max, &so.max_bytes));
  sv_vdb_compression c;
  SV_CALL(sv_vdb_parse_compression(compression, &c));
  so.compression = (int)c;
  return sv_store_open(&so, out);
}


int volume_request_parse(const char *cmd, const char *path, const volume_args *a, volume_request *rq)
{
  memset(rq, 0, sizeof *rq);
  rq->partition = SV_PARTITION_METIS;
  sv_layout_options_init(&rq->layout);
  rq->layout.voxel_size = a->voxel_size;
  if ((strcmp(a->counts, "auto") && sv_parse_triple(a->counts, rq->layout.counts, "--supervoxels") != SV_OK) ||
      sv_parse_triple(a->resolution, rq->layout.resolution, "--resolution") != SV_OK ||
      (a->clip && sv_parse_box(a->clip, rq->layout.clip, "--clip") != SV_OK)) {
    cli_say("supervox %s: %s\n", cmd, sv_last_error());
    return 2;
  }
  if (strcmp(a->gradients, "vertex") && strcmp(a->gradients, "central") && strcmp(a->gradients, "auto") &&
      strcmp(a->gradients, "none")) {
    cli_say("supervox %s: --gradients must be none, vertex, central or auto\n", cmd);
    return 2;
  }
  rq->layout.has_clip = a->clip != NULL;
  rq->path = path;
  rq->field = a->field;
  rq->allow_outside_pieces = a->allow_outside_pieces;
  rq->component = a->component;
  rq->step = a->step;
  rq->gradients = a->gradients;
  rq->leaf = 8;
  return 0;
}
