/* Content hashes and keys (XXH3, 128 bits). Keys hash bytes as this machine lays them out: a
 * store is a cache for one kind of machine, not an exchange format. */
#include "supervox/store.h"

#include <stdio.h>
#include <string.h>
#define XXH_STATIC_LINKING_ONLY /* XXH3_state_t on the stack */
#include <xxhash.h>

static void key_from(XXH128_hash_t h, sv_key *out)
{
  XXH128_canonical_t c;
  XXH128_canonicalFromHash(&c, h);
  memcpy(out->bytes, c.digest, 16);
}

void sv_key_hex(const sv_key *k, char out[33])
{
  static const char hex[] = "0123456789abcdef";
  for (int i = 0; i < 16; ++i) {
    out[2 * i] = hex[k->bytes[i] >> 4];
    out[2 * i + 1] = hex[k->bytes[i] & 15];
  }
  out[32] = 0;
}

sv_status sv_key_parse(const char *hex, sv_key *out)
{
  SV_CHECK(strlen(hex) == 32, SV_ERR_ARG, "'%s' is not a key (32 hex digits)", hex);
  for (int i = 0; i < 16; ++i) {
    unsigned v;
    SV_CHECK(sscanf(hex + 2 * i, "%2x", &v) == 1, SV_ERR_ARG, "'%s' is not a key (32 hex digits)", hex);
    out->bytes[i] = (uint8_t)v;
  }
  return SV_OK;
}

static void add(XXH3_state_t *s, const void *p, size_t n) { XXH3_128bits_update(s, p, n); }
static void add_i64(XXH3_state_t *s, int64_t x) { add(s, &x, sizeof x); }
static void add_f64(XXH3_state_t *s, double x) { add(s, &x, sizeof x); }
static void add_str(XXH3_state_t *s, const char *t)
{
  add_i64(s, (int64_t)strlen(t)); /* length first: "ab","c" differs from "a","bc" */
  add(s, t, strlen(t));
}

void sv_hash_mesh(const sv_mesh *m, sv_key *out)
{
  XXH3_state_t s;
  XXH3_128bits_reset(&s);
  add_str(&s, "mesh");
  add_i64(&s, m->npoints);
  add_i64(&s, m->ncells);
  add(&s, m->points, sizeof(double) * 3 * (size_t)m->npoints);
  add(&s, m->cell_types, (size_t)m->ncells);
  if (m->ncells > 0) {
    add(&s, m->cell_offsets, sizeof(int64_t) * (size_t)(m->ncells + 1));
    add(&s, m->cell_conn, sizeof(int64_t) * (size_t)m->cell_offsets[m->ncells]);
  }
  const uint8_t *ghosts = sv_mesh_cell_ghosts(m);
  add_i64(&s, ghosts != NULL);
  if (ghosts)
    add(&s, ghosts, (size_t)m->ncells);
  key_from(XXH3_128bits_digest(&s), out);
}

void sv_hash_array(const sv_array *a, sv_key *out)
{
  XXH3_state_t s;
  XXH3_128bits_reset(&s);
  add_str(&s, "array");
  add_str(&s, a->name);
  add_i64(&s, a->assoc);
  add_i64(&s, a->type);
  add_i64(&s, a->ncomp);
  add_i64(&s, a->ntuples);
  add(&s, a->data, sv_scalar_size(a->type) * (size_t)a->ncomp * (size_t)a->ntuples);
  key_from(XXH3_128bits_digest(&s), out);
}

sv_status sv_input_record_of(const sv_mesh *m, const char *field, sv_input_record *out)
{
  memset(out, 0, sizeof *out);
  sv_array *a = NULL;
  SV_CALL(sv_mesh_get_array(m, field, -1, &a));
  sv_hash_mesh(m, &out->mesh);
  sv_hash_array(a, &out->field);
  out->assoc = a->assoc;
  out->ncomp = a->ncomp;
  sv_mesh_bounds(m, out->bounds);
  out->time = m->time;
  return SV_OK;
}

void sv_volume_key(const sv_volume_params *p, sv_key *out)
{
  XXH3_state_t s;
  XXH3_128bits_reset(&s);
  add_str(&s, "volume");
  add_i64(&s, SV_STORE_FORMAT_VERSION);
  add_i64(&s, SV_RESAMPLER_VERSION);
  add(&s, p->input->mesh.bytes, 16);
  add(&s, p->input->field.bytes, 16);
  add_i64(&s, p->input->kind);
  add_str(&s, p->field);
  add_i64(&s, p->input->assoc);
  add_i64(&s, p->input->ncomp == 1 ? 0 : p->component); /* a scalar's "magnitude" is itself */
  add_str(&s, sv_gradients_name(p->gradients)); /* by name: keys stay as they were */
  add_i64(&s, p->leaf);
  add_f64(&s, (double)p->tol);
  add_i64(&s, p->half != 0);
  const sv_layout *l = p->layout;
  add_i64(&s, l->n);
  add_i64(&s, l->uniform);
  for (int d = 0; d < 3; ++d) {
    add_i64(&s, l->global_dims[d]);
    add_i64(&s, l->counts[d]);
  }
  for (int i = 0; i < l->n; ++i) {
    const sv_supervoxel *v = &l->sv[i];
    for (int d = 0; d < 3; ++d) {
      add_f64(&s, v->lo[d]);
      add_f64(&s, v->hi[d]);
      add_i64(&s, v->dims[d]);
      add_f64(&s, v->origin[d]);
      add_f64(&s, v->spacing[d]);
      add_i64(&s, v->offset[d]);
    }
  }
  key_from(XXH3_128bits_digest(&s), out);
}

void sv_surface_index_key(const char *kind, const sv_key *mesh, const sv_key *field, int comp, sv_key *out)
{
  XXH3_state_t s;
  XXH3_128bits_reset(&s);
  add_str(&s, "supervox surface index 1");
  add_str(&s, kind);
  add(&s, mesh->bytes, sizeof mesh->bytes);
  add(&s, field ? field->bytes : (const uint8_t *)"", field ? sizeof field->bytes : 0);
  add_i64(&s, comp);
  key_from(XXH3_128bits_digest(&s), out);
}
