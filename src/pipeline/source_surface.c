/* Surfaces of a source's cells: each rank extracts from its own cells (its pieces; a mesh in
 * memory, each rank's part; a file of one piece, rank 0 alone), and the surfaces are joined over
 * the ranks. The cells read for a surface are kept for the next one of the same step. */
#include "pipeline/pipeline_impl.h"

#include "supervox/io.h"
#include "supervox/par.h"

#include <stdio.h>
#include <string.h>

/* The arrays' names joined, to know the kept cells hold them. */
static void arrays_key(const char *const *names, int n, char *key, size_t cap)
{
  key[0] = 0;
  for (int i = 0; i < n; ++i) {
    strncat(key, names[i], cap - strlen(key) - 2);
    strncat(key, "\n", cap - strlen(key) - 1);
  }
}

/* This rank's cells for the surface (NULL: none here), read unless kept, and which cells they
 * are (*cells: a number no other cells read for surfaces get; 0 for the volume's own cells and a
 * mesh in memory, of which nothing is kept). */
static sv_status cells_of(sv_source *s, int step, const char **names, int n, int whole, const sv_mesh **out,
                         int64_t *cells)
{
  *out = NULL;
  *cells = 0;
  int rank = 0;
  if (s->nranks > 1)
    MPI_Comm_rank(s->comm, &rank);
  if (s->memory) {
    *out = s->memory;
    return SV_OK;
  }
  /* the volume's own cells when they hold every array the surface reads (the volume's field) */
  const sv_mesh *vm = sv_source_mesh(s);
  int all = !whole && vm && s->step == step && (s->nranks == 1 || s->res.distributed);
  for (int i = 0; all && i < n; ++i)
    all = sv_mesh_find_array(vm, names[i], -1) != NULL;
  if (s->nranks > 1 && /* every rank the same way (one without a piece has no volume cells) */
      MPI_Allreduce(MPI_IN_PLACE, &all, 1, MPI_INT, MPI_MIN, s->comm) != MPI_SUCCESS)
    return sv_error(SV_ERR_MPI, "%s: agreeing on the cells for a surface failed", s->name);
  if (all) {
    *out = vm; /* its life is the volume's: nothing kept of it (*cells 0) */
    return SV_OK;
  }
  char key[sizeof s->surface_arrays];
  arrays_key(names, n, key, sizeof key);
  if (whole) /* rank 0's whole mesh, not this rank's pieces */
    strncat(key, "(whole)", sizeof key - strlen(key) - 1);
  if (s->surface_step == step && !strcmp(key, s->surface_arrays)) {
    *out = s->surface_mesh;
    *cells = -s->surface_reads;
    return SV_OK;
  }
  sv_mesh_destroy(&s->surface_mesh);
  s->surface_step = -1;
  sv_read_options ro;
  sv_read_options_init(&ro);
  ro.arrays = names;
  ro.narrays = n;
  ro.allow_outside_pieces = s->o.allow_outside_pieces;
  sv_dataset *ds = NULL;
  sv_status st = sv_dataset_open(s->path, &ro, &ds);
  int pieces = st == SV_OK ? sv_dataset_pieces(ds, step) : 1;
  if (s->nranks > 1) { /* rank 0's count decides the way for all */
    st = sv_par_agree(s->comm, st);
    if (st == SV_OK && MPI_Bcast(&pieces, 1, MPI_INT, 0, s->comm) != MPI_SUCCESS)
      st = sv_error(SV_ERR_MPI, "%s: sharing the piece count failed", s->name);
  }
  if (st == SV_OK && s->nranks > 1 && pieces > 1 && !whole)
    st = sv_par_read(s->comm, s->path, step, &ro, &s->surface_mesh);
  else if (st == SV_OK && rank == 0)
    st = sv_dataset_read(ds, step, &ro, &s->surface_mesh);
  sv_dataset_destroy(&ds);
  if (s->nranks > 1)
    st = sv_par_agree(s->comm, st);
  SV_CALL(st);
  s->surface_step = step;
  snprintf(s->surface_arrays, sizeof s->surface_arrays, "%s", key);
  *out = s->surface_mesh;
  *cells = -++s->surface_reads;
  return SV_OK;
}

sv_status sv_source_surface(sv_source *s, int step, const sv_surface_spec *spec, int root, sv_surface *out)
{
  memset(out, 0, sizeof *out);
  SV_CHECK(step >= 0 && step < s->steps, SV_ERR_ARG, "%s: no step %d (it has %d)", s->name, step, s->steps);
  SV_CHECK(s->path == NULL || !sv_file_is_vdb(s->path), SV_ERR_ARG,
           "%s: a .vdb file has no cells to extract surfaces from", s->name);
  if (s->memory)
    step = 0;
  const char *names[2];
  const int n = sv_surface_spec_arrays(spec, names);
  const sv_mesh *m = NULL;
  int64_t cells = 0;
  /* a boundary from pieces would have the faces between them: rank 0 takes the whole mesh's */
  const int whole = spec->kind == SV_SURFACE_BOUNDARY && s->nranks > 1;
  SV_CALL(cells_of(s, step, names, n, whole, &m, &cells));
  sv_status st = SV_OK;
  const int keep = s->path && m && cells != 0;
  if (keep && cells != s->cache_cells) { /* other cells: nothing kept holds */
    sv_surface_cache_clear(s->surface_cache);
    s->cache_cells = cells;
  }
  if (keep && !s->surface_cache) {
    st = sv_surface_cache_create(&s->surface_cache);
    if (st == SV_OK) /* its interval structures kept for later runs too */
      sv_surface_cache_set_store(s->surface_cache, s->o.store);
  }
  sv_surface mine;
  memset(&mine, 0, sizeof mine);
  if (st == SV_OK && m && m->ncells > 0)
    st = sv_surface_extract_cached(m, spec, keep ? s->surface_cache : NULL, &mine);
  if (st != SV_OK && m) { /* which input, as the other readers say */
    char msg[1024];
    snprintf(msg, sizeof msg, "%s", sv_last_error());
    st = sv_error(st, "%s: %s", s->name, msg);
  }
  if (s->nranks > 1)
    st = sv_par_agree(s->comm, st);
  if (st != SV_OK || s->nranks == 1) {
    if (st == SV_OK)
      *out = mine;
    else
      sv_surface_free(&mine);
    return st;
  }
  st = sv_par_surface_gather(s->comm, &mine, root, out);
  sv_surface_free(&mine);
  return st;
}
