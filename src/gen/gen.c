/* The generator's driver: shape -> lattice -> cells -> fields -> files. */
#include "gen/gen_impl.h"
#include "io/writers.h"

#include "supervox/io.h"
#include "supervox/log.h"

#include "core/alloc.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

void sv_gen_options_init(sv_gen_options *o)
{
  memset(o, 0, sizeof *o);
  o->shape = SV_GEN_BOX;
  o->cells = 100000;
  o->seed = 1;
  o->steps = 1;
  o->pieces = 1;
}

static const char *shape_names[] = {"box", "shell", "fault"};

sv_status sv_gen_shape_parse(const char *name, sv_gen_shape *out)
{
  for (int s = 0; s < 3; ++s)
    if (strcmp(name, shape_names[s]) == 0) {
      *out = (sv_gen_shape)s;
      return SV_OK;
    }
  return sv_error(SV_ERR_ARG, "unknown shape '%s' (box, shell or fault)", name);
}

const char *sv_gen_shape_name(sv_gen_shape s) { return s >= 0 && s <= 2 ? shape_names[s] : "?"; }

static sv_status check_options(const sv_gen_options *o)
{
  SV_CHECK(o->shape >= SV_GEN_BOX && o->shape <= SV_GEN_FAULT, SV_ERR_ARG, "unknown shape %d", (int)o->shape);
  SV_CHECK(o->cells >= 1 && o->cells <= (int64_t)2000000000, SV_ERR_ARG,
           "--cells %lld is outside [1, 2e9]", (long long)o->cells);
  SV_CHECK(o->jitter >= 0.0 && o->jitter <= 1.0, SV_ERR_ARG, "--jitter %g is outside [0, 1]", o->jitter);
  SV_CHECK(o->steps >= 1 && o->steps <= 100000, SV_ERR_ARG, "--steps %d is outside [1, 100000]", o->steps);
  SV_CHECK(o->pieces >= 1 && o->pieces <= 65536, SV_ERR_ARG, "--pieces %d is outside [1, 65536]", o->pieces);
  SV_CHECK(o->overlap == 0 || o->overlap == 1, SV_ERR_ARG, "--overlap %d must be 0 or 1", o->overlap);
  return SV_OK;
}

sv_status sv_gen_mesh(const sv_gen_options *o, double t, sv_mesh **out)
{
  *out = NULL;
  SV_CALL(check_options(o));
  sv_mesh *m;
  SV_CALL(sv_mesh_create(&m));
  gen_shape_out lat = {0};
  sv_status st = o->shape == SV_GEN_BOX     ? gen_box(o, m, &lat)
                 : o->shape == SV_GEN_SHELL ? gen_shell(o, m, &lat)
                                            : gen_fault(o, m, &lat);
  if (st == SV_OK)
    st = lattice_build(m, lat.hex, lat.nhex);
  free(lat.hex);
  if (st == SV_OK)
    st = sv_gen_fields(o, m, t);
  if (st == SV_OK)
    st = sv_mesh_validate(m, "generated mesh");
  if (st != SV_OK) {
    sv_mesh_destroy(&m);
    return st;
  }
  *out = m;
  return SV_OK;
}

static const char *ext_of(const char *path)
{
  const char *dot = strrchr(path, '.');
  const char *slash = strrchr(path, '/');
  return dot && (!slash || dot > slash) ? dot : "";
}

/* "dir/name.pvd" -> "dir/name" and "name". */
static sv_status split_base(const char *path, char *stem, size_t cap, char *leaf, size_t lcap)
{
  const char *ext = ext_of(path);
  SV_CALL(sv_format(stem, cap, "%.*s", (int)(ext - path), path));
  const char *slash = strrchr(stem, '/');
  return sv_format(leaf, lcap, "%s", slash ? slash + 1 : stem);
}

static sv_status ensure_dir(const char *dir)
{
  if (mkdir(dir, 0755) == 0 || errno == EEXIST)
    return SV_OK;
  return sv_error(SV_ERR_IO, "%s: cannot create directory: %s", dir, strerror(errno));
}

/* Writes one step: path is a .vtu, or a .pvtu with pieces in data_dir. */
static sv_status write_step(const sv_gen_options *o, const sv_mesh *m, sv_mesh **pieces, const char *path,
                            const char *data_dir, const char *data_rel, const char *piece_stem,
                            sv_vtu_encoding enc, sv_atomic_set *set)
{
  if (o->pieces == 1)
    return vtu_write_into(m, path, enc, set);
  return pvtu_pieces_into(path, data_dir, data_rel, piece_stem, (const sv_mesh *const *)pieces, o->pieces, o->overlap,
                          enc, set);
}

/* Copies the fields of the whole mesh into the pieces (through their global point ids and
 * the cells' original index in `cell_origin`). */
static void refresh_piece_fields(const sv_mesh *m, sv_mesh *piece)
{
  const sv_array *origin = sv_mesh_find_array(piece, "vtkOriginalCellIds", SV_CELL_DATA);
  for (int a = 0; a < m->narrays; ++a) {
    const sv_array *src = m->arrays[a];
    sv_array *dst = sv_mesh_find_array(piece, src->name, (int)src->assoc);
    if (!dst || dst->type != SV_FLOAT64)
      continue;
    const double *s = src->data;
    double *d = dst->data;
    for (int64_t i = 0; i < dst->ntuples; ++i) {
      int64_t from = src->assoc == SV_POINT_DATA ? piece->global_point_ids[i]
                                                 : ((const int64_t *)origin->data)[i];
      memcpy(&d[i * src->ncomp], &s[from * src->ncomp], sizeof(double) * (size_t)src->ncomp);
    }
  }
  piece->time = m->time;
  piece->has_time = m->has_time;
}

sv_status sv_gen_write(const sv_gen_options *o, const char *path, sv_vtu_encoding enc)
{
  SV_CALL(check_options(o));
  const char *ext = ext_of(path);
  const char *want = o->steps > 1 ? ".pvd" : o->pieces > 1 ? ".pvtu" : ".vtu";
  SV_CHECK(strcmp(ext, want) == 0, SV_ERR_ARG, "%s: with %d step(s) and %d piece(s) the output must be a %s file",
           path, o->steps, o->pieces, want);
  char stem[4096], leaf[1024], dir[4096];
  SV_CALL(split_base(path, stem, sizeof stem, leaf, sizeof leaf));
  SV_CALL(sv_format(dir, sizeof dir, "%s", stem));
  if (o->steps > 1 || o->pieces > 1)
    SV_CALL(ensure_dir(dir));

  sv_mesh *m = NULL, **pieces = NULL;
  char **files = NULL;
  double *times = NULL;
  sv_atomic_set *set = NULL; /* every file of the output appears at once, or none */
  sv_status st = sv_atomic_set_create(&set);
  if (st == SV_OK)
    st = sv_gen_mesh(o, 0.0, &m);
  if (st == SV_OK && o->pieces > 1)
    st = sv_gen_partition(m, o->pieces, o->overlap, &pieces);
  if (st == SV_OK) {
    st = SV_CALLOC(files, (size_t)o->steps, "step names");
    if (st == SV_OK)
      st = SV_ALLOC(times, (size_t)o->steps, "step times");
  }
  sv_progress bar = {0}; /* one step: the writer shows its own progress */
  if (o->steps > 1)
    sv_progress_begin(&bar, "writing steps", o->steps);
  for (int s = 0; s < o->steps && st == SV_OK; ++s) {
    const double t = (double)s;
    times[s] = t;
    if (s > 0) {
      st = sv_gen_fields(o, m, t);
      for (int p = 0; st == SV_OK && pieces && p < o->pieces; ++p)
        refresh_piece_fields(m, pieces[p]);
    }
    char step_path[4096], step_rel[4096], step_stem[4096];
    if (o->steps == 1) {
      if (st == SV_OK)
        st = write_step(o, m, pieces, path, dir, leaf, leaf, enc, set);
    } else {
      const char *ext = o->pieces > 1 ? ".pvtu" : ".vtu";
      if (st == SV_OK)
        st = sv_format(step_stem, sizeof step_stem, "%s_t%04d", leaf, s);
      if (st == SV_OK)
        st = sv_format(step_rel, sizeof step_rel, "%s/%s%s", leaf, step_stem, ext);
      if (st == SV_OK)
        st = sv_format(step_path, sizeof step_path, "%s/%s%s", dir, step_stem, ext);
      /* Pieces of a step sit beside the step's .pvtu: relative to it, in "." */
      if (st == SV_OK)
        st = write_step(o, m, pieces, step_path, dir, ".", step_stem, enc, set);
      if (st == SV_OK)
        st = sv_strdup(&files[s], step_rel);
    }
    sv_progress_update(&bar, s + 1);
  }
  sv_progress_end(&bar);
  if (st == SV_OK && o->steps > 1)
    st = pvd_write_into(path, o->steps, times, (const char *const *)files, set);
  if (st == SV_OK)
    st = sv_atomic_set_commit(&set);
  sv_atomic_set_abort(&set);
  for (int s = 0; files && s < o->steps; ++s)
    free(files[s]);
  free(files);
  free(times);
  for (int p = 0; pieces && p < o->pieces; ++p)
    sv_mesh_destroy(&pieces[p]);
  free(pieces);
  sv_mesh_destroy(&m);
  return st;
}
