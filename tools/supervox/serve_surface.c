/* GET /api/datasets/{name}/surface.glb?isosurface=FIELD:V1,V2 (or slice=SHAPE), color-by,
 * colormap, step: the surface `supervox surface` writes, as glTF bytes, so a web client shows and
 * turns it without a round trip a frame. Rank 0 alone, from the dataset's file, whose cells it keeps
 * for the next request of the same step (and their interval structures: docs/server.md). */
#include "json_options.h"
#include "serve.h"

#include "supervox/io.h"
#include "supervox/render.h"
#include "supervox/surface.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *string_of(const cJSON *req, const char *key)
{
  const cJSON *v = cJSON_GetObjectItemCaseSensitive(req, key);
  return cJSON_IsString(v) ? v->valuestring : NULL;
}


void serve_surface(serve_state *s, char *body, serve_answer *a)
{
  memset(a, 0, sizeof *a);
  cJSON *req = NULL;
  if (sv_json_parse_text(body, "the request", &req) != SV_OK || !cJSON_IsObject(req)) {
    serve_answer_error(a, 400, "query", "not a set of parameters");
    cJSON_Delete(req);
    return;
  }
  const char *name = string_of(req, "dataset"), *iso = string_of(req, "isosurface"), *slice = string_of(req, "slice");
  const char *color_by = string_of(req, "color-by"), *colormap = string_of(req, "colormap");
  const cJSON *step_item = cJSON_GetObjectItemCaseSensitive(req, "step"); /* the query's numbers come as numbers */
  serve_dataset *d = name ? serve_config_find(s->config, name) : NULL;
  char field[256] = "";
  double values[64], shape[7];
  int niso = 0;
  sv_slice_kind kind = SV_SLICE_PLANE;
  const double *cmx;
  const float *cmrgb;
  int cmn;
  const double step_value = cJSON_IsNumber(step_item) ? step_item->valuedouble : 0;
  const long step = (long)step_value;
  const int step_ok = !step_item || (cJSON_IsNumber(step_item) && step_value >= 0 && step_value <= 1e9 &&
                                     step_value == (double)step);
  if (!d) {
    serve_answer_error(a, 404, "dataset", "no such dataset");
  } else if (!iso == !slice) {
    serve_answer_error(a, 400, "surface", "give one of isosurface=FIELD:V1,V2 or slice=plane:ox,oy,oz,nx,ny,nz (or sphere:, cylinder:)");
  } else if (iso && sv_isovalues_parse(iso, field, sizeof field, values, 64, &niso) != SV_OK) {
    serve_answer_error(a, 400, "isosurface", sv_last_error());
  } else if (slice && sv_slice_parse(slice, &kind, shape) != SV_OK) {
    serve_answer_error(a, 400, "slice", sv_last_error());
  } else if (colormap && sv_colormap(colormap, &cmx, &cmrgb, &cmn) != SV_OK) {
    serve_answer_error(a, 400, "colormap", sv_last_error());
  } else if (!step_ok) {
    serve_answer_error(a, 400, "step", "step is a whole number >= 0");
  }
  if (a->status) {
    cJSON_Delete(req);
    return;
  }
  sv_surface_spec spec;
  sv_surface_spec_init(&spec);
  spec.kind = iso ? SV_SURFACE_ISOSURFACE : SV_SURFACE_SLICE;
  snprintf(spec.field, sizeof spec.field, "%s", field);
  memcpy(spec.values, values, sizeof(double) * (size_t)niso);
  spec.nvalues = niso;
  spec.slice = kind;
  memcpy(spec.shape, shape, sizeof shape);
  snprintf(spec.color_by, sizeof spec.color_by, "%s", color_by ? color_by : "");
  const char *want[2];
  const int nwant = sv_surface_spec_arrays(&spec, want);
  sv_surface surf = {0};
  int code = 500;
  const char *what = "surface";
  sv_status st = SV_OK;
  /* the cells read last, when they are of this step and hold these arrays; else read again */
  int kept = d->glb_mesh && d->glb_step == (int)step;
  for (int i = 0; kept && i < nwant; ++i)
    kept = sv_mesh_find_array(d->glb_mesh, want[i], -1) != NULL;
  if (!kept) {
    sv_mesh_destroy(&d->glb_mesh);
    sv_surface_cache_clear(d->glb_cache); /* what was kept of the last cells goes with them */
    sv_read_options ro;
    sv_read_options_init(&ro);
    ro.arrays = want;
    ro.narrays = nwant;
    sv_dataset *ds = NULL;
    st = sv_dataset_open(d->file, &ro, &ds);
    if (st == SV_OK)
      st = sv_dataset_read(ds, (int)step, &ro, &d->glb_mesh);
    sv_dataset_destroy(&ds);
    if (st != SV_OK) /* a step that is not there, a field the file lacks (named by the reader), a bad file */
      code = st == SV_ERR_ARG ? 400 : st == SV_ERR_NOT_FOUND ? 404 : 500,
      what = st == SV_ERR_ARG ? "step" : st == SV_ERR_NOT_FOUND ? "field" : "file";
    d->glb_step = (int)step;
  }
  if (st == SV_OK && !d->glb_cache && (st = sv_surface_cache_create(&d->glb_cache)) == SV_OK)
    sv_surface_cache_set_store(d->glb_cache, s->store); /* interval structures for later runs too */
  if (st == SV_OK && (st = sv_surface_extract_cached(d->glb_mesh, &spec, d->glb_cache, &surf)) != SV_OK)
    code = st == SV_ERR_NOT_FOUND ? 404 : st == SV_ERR_ARG ? 400 : 500, what = iso ? "isosurface" : "slice";
  void *bytes = NULL;
  size_t n = 0;
  if (st == SV_OK && surf.ntris == 0) { /* an empty surface is an answer, not a failure */
    serve_answer_error(a, 404, what, "the surface is empty: no cell spans that value or meets that shape");
  } else if (st == SV_OK && (st = sv_surface_encode_glb(&surf, colormap, &bytes, &n)) == SV_OK) {
    a->status = 200;
    a->type = "model/gltf-binary";
    a->body = bytes;
    a->size = n;
    snprintf(a->headers, sizeof a->headers, "X-Supervox-Triangles: %lld\nX-Supervox-Cells-Visited: %lld\n",
             (long long)surf.ntris, (long long)surf.cells_visited);
  }
  if (st != SV_OK)
    serve_answer_error(a, code, what, sv_last_error());
  sv_surface_free(&surf);
  cJSON_Delete(req);
  (void)s;
}
