/* In situ: the simulation's mesh and fields as they lie, the control file's images every N
 * steps (insitu.h). */
#include "insitu_impl.h"

#include "supervox/log.h"
#include "supervox/par.h"
#include "supervox/volume.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Over the context's ranks: every rank the same status (the lowest failing rank's message). */
static sv_status agree(const sv_insitu *ctx, sv_status st)
{
  return ctx->size > 1 ? sv_par_agree(ctx->comm, st) : st;
}

sv_status sv_insitu_init(MPI_Comm comm, const char *control, sv_insitu **out)
{
  return sv_insitu_init_in(comm, control, NULL, out);
}

sv_status sv_insitu_init_in(MPI_Comm comm, const char *control, const char *output_dir, sv_insitu **out)
{
  SV_CHECK(out, SV_ERR_ARG, "sv_insitu_init: no place for the context");
  *out = NULL;
  SV_CHECK(control, SV_ERR_ARG, "sv_insitu_init: no control file");
  sv_insitu *ctx = calloc(1, sizeof *ctx);
  SV_CHECK(ctx, SV_ERR_NOMEM, "sv_insitu_init: out of memory");
  ctx->comm = MPI_COMM_NULL;
  ctx->size = 1;
  int inited = 0;
  MPI_Initialized(&inited);
  sv_status st = SV_OK;
  if (inited && comm != MPI_COMM_NULL) {
    st = sv_par_comm(comm, &ctx->comm);
    if (st == SV_OK) {
      MPI_Comm_rank(ctx->comm, &ctx->rank);
      MPI_Comm_size(ctx->comm, &ctx->size);
    }
  }
  if (st == SV_OK && !(ctx->control = strdup(control)))
    st = sv_error(SV_ERR_NOMEM, "sv_insitu_init: out of memory");
  if (st == SV_OK)
    st = insitu_control_read(ctx, control, output_dir);
  st = ctx->comm != MPI_COMM_NULL ? agree(ctx, st) : st;
  if (st != SV_OK) {
    sv_insitu_finalize(&ctx);
    return st;
  }
  *out = ctx;
  return SV_OK;
}

/* The mesh's array list: the ghost flags, then the fields. */
static void list_arrays(sv_insitu *ctx)
{
  ctx->mesh.arrays = ctx->fields;
  ctx->mesh.narrays = ctx->nfields;
}

static sv_status grow_fields(sv_insitu *ctx)
{
  if (ctx->nfields < ctx->cap_fields)
    return SV_OK;
  const int cap = ctx->cap_fields ? 2 * ctx->cap_fields : 8;
  sv_array **f = realloc(ctx->fields, sizeof *f * (size_t)cap);
  SV_CHECK(f, SV_ERR_NOMEM, "in situ: out of memory for the fields");
  ctx->fields = f;
  ctx->cap_fields = cap;
  return SV_OK;
}

static void drop_ghosts(sv_insitu *ctx)
{
  if (!ctx->ghost_array)
    return;
  for (int i = 0; i < ctx->nfields; ++i)
    if (ctx->fields[i] == ctx->ghost_array) {
      memmove(ctx->fields + i, ctx->fields + i + 1, sizeof *ctx->fields * (size_t)(ctx->nfields - i - 1));
      --ctx->nfields;
      break;
    }
  free(ctx->ghost_array);
  ctx->ghost_array = NULL;
}

/* A failure of a call that is not collective, kept for the next execute to return on every rank
 * (a rank that stopped giving its part must not leave the others waiting in a collective). */
sv_status insitu_pend(sv_insitu *ctx, sv_status st)
{
  if (st != SV_OK && ctx->pending == SV_OK) {
    ctx->pending = st;
    snprintf(ctx->pending_message, sizeof ctx->pending_message, "%s", sv_last_error());
  }
  return st;
}

static sv_status set_mesh(sv_insitu *ctx, int64_t npoints, const double *points, int64_t ncells, const int64_t *offsets,
                          const int64_t *connectivity, const uint8_t *types, const uint8_t *ghosts,
                          const int64_t *global_ids, int base)
{
  SV_CHECK(npoints >= 0 && ncells >= 0, SV_ERR_ARG, "in situ mesh: %lld points, %lld cells", (long long)npoints,
           (long long)ncells);
  SV_CHECK((points || !npoints) && (ncells == 0 || (offsets && connectivity && types)), SV_ERR_ARG,
           "in situ mesh: points, offsets, connectivity and types are required");
  SV_CHECK(base == 0 || base == 1, SV_ERR_ARG, "in situ mesh: numbering from %d (0 or 1)", base);
  free(ctx->own_offsets);
  free(ctx->own_conn);
  ctx->own_offsets = ctx->own_conn = NULL;
  drop_ghosts(ctx);
  ctx->have_mesh = 0;
  const int64_t nconn = ncells ? offsets[ncells] - base : 0;
  SV_CHECK(ncells == 0 || (offsets[0] == base && nconn >= 0), SV_ERR_ARG,
           "in situ mesh: offsets must start at %d and increase (they run from %lld to %lld)", base, (long long)offsets[0],
           (long long)offsets[ncells]);
  if (base) { /* Fortran's numbering: supervox's own copy, from 0 */
    ctx->own_offsets = malloc(sizeof(int64_t) * (size_t)(ncells + 1));
    ctx->own_conn = malloc(sizeof(int64_t) * (size_t)(nconn ? nconn : 1));
    SV_CHECK(ctx->own_offsets && ctx->own_conn, SV_ERR_NOMEM, "in situ mesh: out of memory for a copy of %lld cells",
             (long long)ncells);
    for (int64_t c = 0; c <= ncells; ++c)
      ctx->own_offsets[c] = offsets[c] - 1;
    for (int64_t i = 0; i < nconn; ++i)
      ctx->own_conn[i] = connectivity[i] - 1;
  }
  sv_mesh *m = &ctx->mesh;
  m->npoints = npoints;
  m->points = (double *)points; /* read, never written */
  m->ncells = ncells;
  m->cell_types = (uint8_t *)types;
  m->cell_offsets = base ? ctx->own_offsets : (int64_t *)offsets;
  m->cell_conn = base ? ctx->own_conn : (int64_t *)connectivity;
  m->global_point_ids = (int64_t *)global_ids;
  m->piece = ctx->rank;
  m->npieces = ctx->size;
  if (ghosts) {
    SV_CALL(grow_fields(ctx));
    ctx->ghost_array = calloc(1, sizeof *ctx->ghost_array);
    SV_CHECK(ctx->ghost_array, SV_ERR_NOMEM, "in situ mesh: out of memory");
    *ctx->ghost_array = (sv_array){"vtkGhostType", SV_CELL_DATA, SV_UINT8, 1, ncells, (void *)ghosts};
    memmove(ctx->fields + 1, ctx->fields, sizeof *ctx->fields * (size_t)ctx->nfields);
    ctx->fields[0] = ctx->ghost_array;
    ++ctx->nfields;
  }
  /* the fields given before keep their sizes only if the counts match: else they are dropped */
  for (int i = 0; i < ctx->nfields;) {
    sv_array *a = ctx->fields[i];
    if (a != ctx->ghost_array && a->ntuples != (a->assoc == SV_POINT_DATA ? npoints : ncells)) {
      free(a->name);
      free(a);
      memmove(ctx->fields + i, ctx->fields + i + 1, sizeof *ctx->fields * (size_t)(ctx->nfields - i - 1));
      --ctx->nfields;
    } else {
      ++i;
    }
  }
  list_arrays(ctx);
  char name[64];
  snprintf(name, sizeof name, "in situ mesh of rank %d", ctx->rank);
  for (int64_t i = 0; i < 3 * npoints; ++i) /* as the readers refuse them: no picture from a NaN */
    SV_CHECK(isfinite(points[i]), SV_ERR_RANGE, "%s: point %lld has a non-finite coordinate (%g)", name,
             (long long)(i / 3 + base), points[i]);
  const sv_status st = sv_mesh_validate(m, name);
  if (st != SV_OK && base)
    return sv_error_prefix(st, "numbered from 1 (the numbers below count from 0)");
  SV_CALL(st);
  ctx->have_mesh = 1;
  return SV_OK;
}

sv_status sv_insitu_mesh(sv_insitu *ctx, int64_t npoints, const double *points, int64_t ncells, const int64_t *offsets,
                         const int64_t *connectivity, const uint8_t *types, const uint8_t *ghosts,
                         const int64_t *global_ids, int base)
{
  SV_CHECK(ctx, SV_ERR_ARG, "sv_insitu_mesh: no context");
  return insitu_pend(ctx, set_mesh(ctx, npoints, points, ncells, offsets, connectivity, types, ghosts, global_ids, base));
}

/* The fields of the last step, forgotten at the first field of the next (their arrays may be gone). */
static void forget_fields(sv_insitu *ctx)
{
  int kept = 0;
  for (int i = 0; i < ctx->nfields; ++i)
    if (ctx->fields[i] == ctx->ghost_array) {
      ctx->fields[kept++] = ctx->fields[i];
    } else {
      free(ctx->fields[i]->name);
      free(ctx->fields[i]);
    }
  ctx->nfields = kept;
  list_arrays(ctx);
}

static sv_status set_field(sv_insitu *ctx, const char *name, const double *values, int ncomp, sv_assoc assoc)
{
  SV_CHECK(name && name[0], SV_ERR_ARG, "sv_insitu_field: no name");
  if (ctx->fields_step != ctx->executes) { /* the first field of a new step */
    forget_fields(ctx);
    ctx->fields_step = ctx->executes;
  }
  SV_CHECK(ctx->have_mesh, SV_ERR_ARG, "in situ field %s: give the mesh first (sv_insitu_mesh)", name);
  SV_CHECK(ncomp >= 1 && ncomp <= SV_MAX_COMPONENTS, SV_ERR_ARG, "in situ field %s: %d components (1 to %d)", name, ncomp,
           SV_MAX_COMPONENTS);
  SV_CHECK(assoc == SV_POINT_DATA || assoc == SV_CELL_DATA, SV_ERR_ARG, "in situ field %s: point or cell data", name);
  SV_CHECK(strcmp(name, "vtkGhostType") != 0, SV_ERR_ARG, "in situ field %s: VTK's name for ghost flags", name);
  const int64_t n = assoc == SV_POINT_DATA ? ctx->mesh.npoints : ctx->mesh.ncells;
  SV_CHECK(values || n == 0, SV_ERR_ARG, "in situ field %s: no values", name);
  sv_array *a = NULL;
  for (int i = 0; i < ctx->nfields && !a; ++i)
    if (ctx->fields[i] != ctx->ghost_array && !strcmp(ctx->fields[i]->name, name)) {
      SV_CHECK(ctx->fields[i]->assoc == assoc, SV_ERR_ARG,
               "in situ field %s: given as %s data too (a control file's name must mean one array)", name,
               assoc == SV_POINT_DATA ? "cell" : "point");
      a = ctx->fields[i];
    }
  if (!a) {
    SV_CALL(grow_fields(ctx));
    a = calloc(1, sizeof *a);
    char *copy = strdup(name);
    if (!a || !copy) {
      free(a);
      free(copy);
      return sv_error(SV_ERR_NOMEM, "in situ field %s: out of memory", name);
    }
    a->name = copy;
    ctx->fields[ctx->nfields++] = a;
    list_arrays(ctx);
  }
  a->assoc = assoc;
  a->type = SV_FLOAT64;
  a->ncomp = ncomp;
  a->ntuples = n;
  a->data = (void *)values; /* read, never written */
  return SV_OK;
}

sv_status sv_insitu_field(sv_insitu *ctx, const char *name, const double *values, int ncomp, sv_assoc assoc)
{
  SV_CHECK(ctx, SV_ERR_ARG, "sv_insitu_field: no context");
  return insitu_pend(ctx, set_field(ctx, name, values, ncomp, assoc));
}

static sv_status step_name(const char *out, int64_t step, char *buf, size_t cap)
{
  const char *slash = strrchr(out, '/'), *dot = strrchr(slash ? slash + 1 : out, '.');
  const int stem = dot ? (int)(dot - out) : (int)strlen(out);
  return snprintf(buf, cap, "%.*s_t%04lld%s", stem, out, (long long)step, dot ? dot : "") < (int)cap
             ? SV_OK
             : sv_error(SV_ERR_ARG, "%s: output name too long", out);
}

/* The dataset's source, made at its first due step, and given this step's mesh. */
static sv_status source_of(sv_insitu *ctx, insitu_dataset *d, double time)
{
  if (!d->src)
    SV_CALL(agree(ctx, sv_source_create_mesh(ctx->comm, &ctx->mesh, d->name, &d->o, &d->src)));
  return sv_source_set_mesh(d->src, &ctx->mesh, time);
}

/* The volume of an image's field: gathered (or resampled) once per field and step. */
static sv_status volume_of(sv_insitu *ctx, insitu_dataset *d, const insitu_image *img, const sv_volume **v)
{
  /* not returned early: a failure here fails the collective volume below on every rank */
  (void)sv_source_select(d->src, img->field, img->component);
  const double t = sv_time_now();
  SV_CALL(sv_source_volume(d->src, 0, v));
  const sv_source_report *rep = sv_source_last(d->src);
  if (rep->origin != SV_ORIGIN_RESIDENT) {
    ctx->last.volume += sv_time_now() - t;
    ctx->last.gather += rep->seconds.resample;
    if (rep->origin == SV_ORIGIN_RESAMPLED)
      ctx->last.remapped = 1;
  }
  return SV_OK;
}

/* rgba and rgb at the root for an image of w x h. */
static sv_status image_buffers(sv_insitu *ctx, int w, int h)
{
  const size_t n = (size_t)w * (size_t)h;
  sv_status st = SV_OK;
  if (ctx->rank == 0 && n > ctx->image_pixels) {
    free(ctx->rgba);
    free(ctx->rgb);
    ctx->rgba = malloc(sizeof(float) * 4 * n);
    ctx->rgb = malloc(sizeof(float) * 3 * n);
    ctx->image_pixels = ctx->rgba && ctx->rgb ? n : 0;
    if (!ctx->image_pixels)
      st = sv_error(SV_ERR_NOMEM, "in situ: out of memory for a %dx%d image", w, h);
  }
  return agree(ctx, st);
}

static sv_status write_vdb(sv_insitu *ctx, const sv_volume *v, const char *name)
{
  sv_volume *whole = NULL;
  const sv_volume *one = v;
  sv_status st = SV_OK;
  if (ctx->size > 1) { /* each rank holds its blocks: the grid is written from the root's copy of all */
    st = sv_par_gather_volume(ctx->comm, v, 0, &whole);
    one = whole;
  }
  const double t = sv_time_now();
  if (st == SV_OK && ctx->rank == 0) {
    sv_export_options eo;
    memset(&eo, 0, sizeof eo);
    eo.compression = SV_COMPRESSION_BLOSC;
    st = sv_volume_export_vdb(one, name, &eo, NULL);
  }
  ctx->last.write += sv_time_now() - t;
  sv_volume_destroy(&whole);
  return agree(ctx, st);
}

static sv_status draw(sv_insitu *ctx, insitu_dataset *d, insitu_image *img, const sv_volume *v, int64_t step)
{
  const sv_picture *p = &img->pic;
  const double *bounds = v->layout->bounds;
  double range[2];
  sv_picture_range(p, v->range[0], v->range[1], range);
  SV_CHECK(isfinite(range[0]) && isfinite(range[1]), SV_ERR_ARG, "in situ: step %lld: '%s' has no finite values to draw",
           (long long)step, img->field);
  sv_transfer *tf = NULL;
  sv_camera cam;
  sv_status st = sv_picture_transfer(p, bounds, range, &tf); /* a preset file read on every rank */
  if (st == SV_OK)
    st = sv_picture_camera(p, bounds, &cam);
  st = agree(ctx, st);
  if (st == SV_OK)
    st = image_buffers(ctx, cam.width, cam.height);
  if (st == SV_OK && p->nsurfaces) { /* the step's surfaces, from its cells */
    const double t = sv_time_now();
    sv_scene *next = NULL;
    int64_t triangles = 0;
    st = agree(ctx, sv_picture_scene(p, d->src, 0, img->field, img->component, tf, bounds, &next, &triangles));
    if (st == SV_OK) {
      sv_scene_destroy(&img->scene);
      img->scene = next;
    } else {
      sv_scene_destroy(&next); /* made here, failed elsewhere */
    }
    ctx->last.surfaces += sv_time_now() - t;
  }
  sv_render_options ro = p->render;
  ro.scene = img->scene;
  if (st == SV_OK && !img->frame) {
    sv_frame_options fo;
    sv_frame_options_init(&fo);
    fo.render = ro;
    fo.compositing = d->compositing;
    fo.rebalance = ctx->size > 1 && d->rebalance;
    fo.imbalance = d->imbalance;
    fo.max_cuts = d->max_cuts;
    st = sv_frame_create(ctx->comm, &fo, &img->frame);
  } else if (st == SV_OK) {
    sv_frame_set_render(img->frame, &ro);
  }
  sv_frame_stats fs;
  memset(&fs, 0, sizeof fs);
  if (st == SV_OK)
    st = sv_frame_render(img->frame, d->src, tf, &cam, ctx->rgba, &fs);
  ctx->last.cast += fs.render.seconds_cast;
  ctx->last.composite += ctx->size > 1 ? fs.composite.seconds : fs.render.seconds_composite;
  const double t = sv_time_now();
  char name[4096];
  if (st == SV_OK)
    st = step_name(img->output, step, name, sizeof name);
  if (st == SV_OK && ctx->rank == 0) {
    const char *empty = img->warned_empty ? NULL : sv_picture_empty(ctx->rgba, cam.width, cam.height, &fs.render, 0);
    img->warned_empty |= empty != NULL; /* once an image: a blank picture is never silent, nor said every step */
    if (empty)
      SV_WARN("in situ: %s is empty (every pixel the background): %s (values drawn over [%g, %g])", name, empty,
              range[0], range[1]);
    st = sv_picture_write_image(p, name, &cam, ctx->rgba, ctx->rgb, tf, range, img->field,
                                sv_source_last(d->src)->time, bounds, NULL);
  }
  st = agree(ctx, st);
  ctx->last.write += sv_time_now() - t;
  sv_transfer_destroy(&tf);
  return st;
}

static sv_status run_dataset(sv_insitu *ctx, insitu_dataset *d, int64_t step, double time)
{
  SV_CALL(agree(ctx, source_of(ctx, d, time)));
  ++ctx->last.datasets;
  for (int i = 0; i < d->nimages; ++i) {
    insitu_image *img = &d->images[i];
    const sv_volume *v = NULL;
    char name[4096];
    /* collective, agreed: a field the simulation did not give fails on every rank */
    if (volume_of(ctx, d, img, &v) != SV_OK)
      return sv_error_prefix(SV_ERR_ARG, "in situ step %lld: %s", (long long)step, d->where);
    d->volume_bytes = sv_volume_bytes(v);
    if (img->vdb)
      SV_CALL(agree(ctx, step_name(img->output, step, name, sizeof name)) == SV_OK ? write_vdb(ctx, v, name) : SV_ERR_ARG);
    else
      SV_CALL(draw(ctx, d, img, v, step));
    ++ctx->last.images;
  }
  return SV_OK;
}

sv_status sv_insitu_execute(sv_insitu *ctx, int64_t step, double time)
{
  SV_CHECK(ctx, SV_ERR_ARG, "sv_insitu_execute: no context");
  const double t0 = sv_time_now();
  memset(&ctx->last, 0, sizeof ctx->last);
  ++ctx->executes;
  sv_status st = SV_OK;
  if (ctx->pending != SV_OK) /* said once, on every rank */
    st = sv_error(ctx->pending, "in situ step %lld: %s", (long long)step, ctx->pending_message);
  else if (!ctx->have_mesh)
    st = sv_error(SV_ERR_ARG, "in situ step %lld: no mesh given (sv_insitu_mesh)", (long long)step);
  ctx->pending = SV_OK;
  if (ctx->size > 1) { /* every rank at the same step, or the due outputs' collectives would not match */
    int64_t span[2] = {step, -step};
    if (MPI_Allreduce(MPI_IN_PLACE, span, 2, MPI_INT64_T, MPI_MAX, ctx->comm) != MPI_SUCCESS)
      st = sv_error(SV_ERR_MPI, "in situ step %lld: the ranks could not agree on the step", (long long)step);
    else if (st == SV_OK && span[0] != -span[1])
      st = sv_error(SV_ERR_ARG, "in situ: the ranks gave different steps (%lld to %lld) to one execute",
                    (long long)-span[1], (long long)span[0]);
  }
  st = agree(ctx, st);
  for (int d = 0; st == SV_OK && d < ctx->ndatasets; ++d)
    if (step % ctx->datasets[d].every == 0)
      st = run_dataset(ctx, &ctx->datasets[d], step, time);
  ctx->last.total = sv_time_now() - t0;
  size_t bytes = (ctx->own_offsets ? sizeof(int64_t) * (size_t)(ctx->mesh.ncells + 1) : 0) +
                 (ctx->own_conn && ctx->mesh.ncells ? sizeof(int64_t) * (size_t)ctx->mesh.cell_offsets[ctx->mesh.ncells] : 0) +
                 ctx->image_pixels * 7 * sizeof(float);
  for (int d = 0; d < ctx->ndatasets; ++d)
    if (ctx->datasets[d].src)
      bytes += sv_source_last(ctx->datasets[d].src)->map_bytes + ctx->datasets[d].volume_bytes;
  ctx->last.bytes = bytes;
  return st;
}

void sv_insitu_last(const sv_insitu *ctx, sv_insitu_stats *out)
{
  if (ctx)
    *out = ctx->last;
  else
    memset(out, 0, sizeof *out);
}

void sv_insitu_finalize(sv_insitu **pctx)
{
  sv_insitu *ctx = pctx ? *pctx : NULL;
  if (!ctx)
    return;
  insitu_control_free(ctx);
  free(ctx->own_offsets);
  free(ctx->own_conn);
  for (int i = 0; i < ctx->nfields; ++i)
    if (ctx->fields[i] != ctx->ghost_array) {
      free(ctx->fields[i]->name);
      free(ctx->fields[i]);
    }
  free(ctx->ghost_array);
  free(ctx->fields);
  free(ctx->rgba);
  free(ctx->rgb);
  free(ctx->control);
  free(ctx);
  *pctx = NULL;
}
