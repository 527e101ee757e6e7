/* GET /api/datasets/{name}/surface.glb?isosurface=FIELD:V1,V2 (or slice=SHAPE), color-by,
 * colormap, step: the surface `supervox surface` writes, as glTF bytes, so a web client shows and
 * turns it without a round trip a frame. Rank 0 alone, from the dataset's file (docs/server.md). */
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
  if (json_parse_text(body, "the request", &req) != SV_OK || !cJSON_IsObject(req)) {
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
  const char *want[2] = {iso ? field : color_by, color_by};
  sv_read_options ro;
  sv_read_options_init(&ro);
  ro.arrays = want;
  ro.narrays = iso ? (color_by ? 2 : 1) : (color_by ? 1 : 0);
  sv_dataset *ds = NULL;
  sv_mesh *m = NULL;
  sv_array *f = NULL, *c = NULL;
  sv_surface surf = {0};
  int code = 500;
  const char *what = "surface";
  sv_status st = sv_dataset_open(d->file, &ro, &ds);
  if (st == SV_OK)
    st = sv_dataset_read(ds, (int)step, &ro, &m);
  if (st != SV_OK) /* a step that is not there, a field the file lacks (named by the reader), a bad file */
    code = st == SV_ERR_ARG ? 400 : st == SV_ERR_NOT_FOUND ? 404 : 500,
    what = st == SV_ERR_ARG ? "step" : st == SV_ERR_NOT_FOUND ? "field" : "file";
  if (st == SV_OK && iso && (st = sv_mesh_get_array(m, field, -1, &f)) != SV_OK)
    code = 404, what = "isosurface";
  if (st == SV_OK && color_by && (st = sv_mesh_get_array(m, color_by, -1, &c)) != SV_OK)
    code = 404, what = "color-by";
  if (st == SV_OK && f && f->assoc == SV_CELL_DATA)
    st = sv_mesh_point_average(m, f, "(point average)", &f);
  if (st == SV_OK && c && c->assoc == SV_CELL_DATA)
    st = sv_mesh_point_average(m, c, "(colour point average)", &c);
  if (st == SV_OK && iso) {
    st = sv_isosurface(m, f, -1, values, niso, c, &surf);
    if (st == SV_OK)
      st = sv_surface_normals(m, f, -1, &surf);
  } else if (st == SV_OK) {
    st = sv_slice(m, kind, shape, c, &surf);
  }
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
  sv_mesh_destroy(&m);
  sv_dataset_destroy(&ds);
  cJSON_Delete(req);
  (void)s;
}
