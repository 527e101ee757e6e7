/* Sources: an input and its volume options, as an object that remembers what it made (the map,
 * the coloring, the owners) so the next step or field costs a gather. */
#include "pipeline/pipeline_impl.h"

#include "core/serial.h"

#include "core/alloc.h"
#include "pipeline/cache_impl.h"

#include "supervox/io.h"

#include <stdlib.h>
#include <string.h>


void sv_source_options_init(sv_source_options *o)
{
  memset(o, 0, sizeof *o);
  o->component = -1;
  sv_layout_options_init(&o->layout);
  o->leaf = 8;
  o->distribution = SV_DISTRIBUTE_METIS;
}

/* Alone when there is no communicator, MPI is not running, or it has one rank. */
static sv_status take_comm(MPI_Comm comm, sv_source *s)
{
  s->comm = MPI_COMM_NULL;
  s->nranks = 1;
  int up = 0, size = 1;
  if (comm == MPI_COMM_NULL || MPI_Initialized(&up) != MPI_SUCCESS || !up)
    return SV_OK;
  SV_CHECK(MPI_Comm_size(comm, &size) == MPI_SUCCESS, SV_ERR_MPI, "MPI_Comm_size failed");
  if (size <= 1)
    return SV_OK;
  SV_CALL(sv_par_comm(comm, &s->comm));
  s->nranks = size;
  return SV_OK;
}

static sv_status check_options(const sv_source_options *o, const char *name)
{
  SV_CHECK(o && o->field && *o->field, SV_ERR_ARG, "%s: no field named for the volume", name);
  SV_CHECK(o->component >= -1, SV_ERR_ARG, "%s: component %d is not -1 (magnitude) or a component", name, o->component);
  SV_CHECK(o->tol >= 0 && o->tol <= 1e30, SV_ERR_ARG, "%s: BONO tolerance %g is not in [0, 1e30]", name, o->tol);
  SV_CHECK((unsigned)o->gradients <= SV_GRADIENTS_AUTO, SV_ERR_ARG, "%s: no such gradients choice (%d)", name,
           (int)o->gradients);
  SV_CHECK((unsigned)o->distribution <= SV_DISTRIBUTE_REPLICATE, SV_ERR_ARG, "%s: no such distribution (%d)", name,
           (int)o->distribution);
  SV_CHECK(o->ownership == SV_PAR_ROUND_ROBIN || o->ownership == SV_PAR_KD, SV_ERR_ARG, "%s: no such ownership (%d)",
           name, (int)o->ownership);
  SV_CHECK(o->leaf == 0 || (o->leaf >= 2 && o->leaf <= 64 && !(o->leaf & (o->leaf - 1))), SV_ERR_ARG,
           "%s: BONO leaf %d is not a power of two in [2, 64]", name, o->leaf);
  return SV_OK;
}

static sv_status make(MPI_Comm comm, const char *path, const sv_mesh *m, const char *name,
                      const sv_source_options *o, sv_source **out)
{
  *out = NULL;
  SV_CALL(check_options(o, name));
  sv_source *s;
  SV_CALL(SV_CALLOC(s, 1, "a source"));
  sv_status st = take_comm(comm, s);
  s->o = *o;
  if (!s->o.leaf)
    s->o.leaf = 8;
  s->path = path ? strdup(path) : NULL;
  s->name = strdup(name);
  s->field = strdup(o->field);
  if (st == SV_OK && ((path && !s->path) || !s->name || !s->field))
    st = sv_error(SV_ERR_NOMEM, "out of memory");
  s->o.field = s->field;
  s->o.store = sv_store_retain(o->store);
  s->o.cache = o->cache ? pl_cache_retain(o->cache) : NULL;
  s->memory = m;
  s->memory_time = m ? m->time : 0;
  s->steps = 1;
  s->surface_step = -1;
  if (st == SV_OK && path && !sv_file_is_vdb(path)) { /* its steps, and that it is a dataset at all */
    sv_dataset *ds = NULL;
    st = sv_dataset_open(path, &(sv_read_options){.allow_outside_pieces = o->allow_outside_pieces}, &ds);
    if (st == SV_OK)
      s->steps = sv_dataset_steps(ds);
    sv_dataset_destroy(&ds);
  }
  if (s->nranks > 1)
    st = sv_par_agree(s->comm, st);
  if (st == SV_OK && s->nranks > 1 && /* the ranks' views of a growing series agree on its steps */
      MPI_Allreduce(MPI_IN_PLACE, &s->steps, 1, MPI_INT, MPI_MIN, s->comm) != MPI_SUCCESS)
    st = sv_error(SV_ERR_MPI, "%s: agreeing on the steps over the ranks failed", s->name);
  if (st != SV_OK) {
    sv_source_destroy(&s);
    return st;
  }
  *out = s;
  return SV_OK;
}

sv_status sv_source_create_file(MPI_Comm comm, const char *path, const sv_source_options *o, sv_source **out)
{
  *out = NULL;
  SV_CHECK(path && *path, SV_ERR_ARG, "no input file named");
  return make(comm, path, NULL, path, o, out);
}

sv_status sv_source_create_mesh(MPI_Comm comm, const sv_mesh *m, const char *name, const sv_source_options *o,
                                sv_source **out)
{
  *out = NULL;
  SV_CHECK(m, SV_ERR_ARG, "no mesh given");
  return make(comm, NULL, m, name && *name ? name : "mesh in memory", o, out);
}

sv_status sv_source_set_mesh(sv_source *s, const sv_mesh *m, double time)
{
  SV_CHECK(s->memory, SV_ERR_ARG, "%s: a source made from a file takes no mesh", s->name);
  SV_CHECK(m, SV_ERR_ARG, "%s: no mesh given", s->name);
  s->memory = m;
  s->memory_time = time;
  s->memory_changed = 1;
  s->mesh_replaced = 1;
  s->surface_step = -1; /* surfaces from the new mesh */
  return SV_OK;
}

void sv_source_destroy(sv_source **sp)
{
  sv_source *s = sp ? *sp : NULL;
  if (!s)
    return;
  pl_result_free(&s->res);
  sv_mesh_destroy(&s->surface_mesh);
  sv_surface_cache_destroy(&s->surface_cache);
  sv_store_close(&s->o.store);
  sv_cache_destroy(&s->o.cache);
  free(s->path);
  free(s->name);
  free(s->field);
  free(s);
  *sp = NULL;
}

static void request_of(const sv_source *s, int step, pl_request *r)
{
  memset(r, 0, sizeof *r);
  r->path = s->path;
  r->memory = s->memory;
  r->name = s->name;
  r->memory_time = s->memory_time;
  r->field = s->field;
  r->component = s->o.component;
  r->step = s->memory ? 0 : step;
  r->layout = s->o.layout;
  r->gradients = s->o.gradients;
  r->leaf = s->o.leaf;
  r->tol = s->o.tol;
  r->store = s->o.store;
  r->cache = s->o.cache;
  r->half = s->o.store ? sv_store_half(s->o.store) : 0;
  r->nranks = s->nranks;
  r->comm = s->comm;
  r->ownership = s->o.ownership;
  r->partition = s->o.distribution == SV_DISTRIBUTE_REPLICATE ? -1
                 : s->o.distribution == SV_DISTRIBUTE_RCB     ? SV_PARTITION_RCB
                                                              : SV_PARTITION_METIS;
  r->allow_outside_pieces = s->o.allow_outside_pieces;
}

static void report(sv_source *s)
{
  const pl_result *x = &s->res;
  sv_source_report *p = &s->rep;
  memset(p, 0, sizeof *p);
  p->origin = x->origin;
  p->stored = x->stored;
  p->store_failed = x->store_failed;
  p->is_grid = x->is_grid;
  p->distributed = x->distributed;
  p->split = x->split != NULL;
  p->gradients = x->gradients_used;
  p->time = x->time;
  p->key = x->key;
  p->stats = x->stats;
  p->map_bytes = x->map ? sv_resample_map_bytes(x->map) : 0;
  p->seconds = x->t;
}

sv_status sv_source_volume(sv_source *s, int step, const sv_volume **out)
{
  *out = NULL;
  SV_CHECK(step >= 0 && step < s->steps, SV_ERR_ARG, "%s: no step %d (it has %d)", s->name, step, s->steps);
  if (s->memory)
    step = 0;
  const sv_status pending = s->pending; /* a local failure since (select) stops every rank here, once */
  s->pending = SV_OK;
  SV_CALL(s->nranks > 1 ? sv_par_agree(s->comm, pending) : pending);
  pl_request r;
  request_of(s, step, &r);
  sv_status st;
  if (s->have && step == s->step && !s->memory_changed) { /* nothing changed: the same volume */
    s->res.origin = SV_ORIGIN_RESIDENT;
    s->res.t = (sv_stage_times){0};
    s->res.stored = s->res.store_failed = 0;
    st = SV_OK;
  } else if (s->have) {
    st = pl_next(&r, &s->res);
  } else {
    st = pl_get(&r, &s->res);
  }
  s->have = st == SV_OK;
  s->step = step;
  s->memory_changed = 0;
  s->mesh_replaced = 0;
  s->generation = (int64_t)sv_serial_next(); /* unique in the process: a frame tells volumes apart by it */
  SV_CALL(st);
  report(s);
  *out = s->res.v;
  return SV_OK;
}

sv_status sv_source_select(sv_source *s, const char *field, int component)
{
  SV_CHECK(field && *field, SV_ERR_ARG, "%s: no field named", s->name);
  SV_CHECK(component >= -1, SV_ERR_ARG, "%s: component %d is not -1 (magnitude) or a component", s->name, component);
  if (!strcmp(field, s->field) && component == s->o.component)
    return SV_OK;
  char *f = strdup(field);
  if (!f) /* the ranks must not go on with different fields: the next sv_source_volume fails on all */
    return s->pending = sv_error(SV_ERR_NOMEM, "%s: out of memory selecting field '%s'", s->name, field);
  free(s->field);
  s->field = f;
  s->o.field = f;
  s->o.component = component;
  s->memory_changed = 1; /* the next volume is another field's: a gather through the map, or the whole way */
  return SV_OK;
}

int sv_source_steps(const sv_source *s) { return s->steps; }
const sv_source_report *sv_source_last(const sv_source *s) { return &s->rep; }
const sv_layout *sv_source_layout(const sv_source *s) { return s->have ? s->res.layout : NULL; }
const int *sv_source_owners(const sv_source *s) { return s->have ? s->res.owner : NULL; }
const sv_mesh *sv_source_mesh(const sv_source *s)
{
  const int made = s->res.origin == SV_ORIGIN_RESAMPLED || s->res.origin == SV_ORIGIN_GATHERED;
  return s->have && made && !s->res.is_grid && !s->mesh_replaced ? s->res.use : NULL;
}
const char *sv_source_name(const sv_source *s) { return s->name; }

const sv_store_entry *pl_source_entry(const sv_source *s) { return s->have && s->res.from_store ? s->res.entry : NULL; }

void pl_source_take_owners(sv_source *s, const int *owner, int n)
{
  if (s->have && s->res.owner && s->res.distributed && n >= s->res.layout->n)
    memcpy(s->res.owner, owner, sizeof(int) * (size_t)s->res.layout->n);
}

int64_t pl_source_generation(const sv_source *s) { return s->generation; }
int pl_source_ranks(const sv_source *s) { return s->nranks; }
const sv_volume *pl_source_volume(const sv_source *s) { return s->have ? s->res.v : NULL; }
