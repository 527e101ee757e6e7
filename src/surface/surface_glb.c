/* Surfaces as binary glTF 2.0 (.glb) for Blender, three.js and web clients (supervox/surface.h):
 * positions as floats relative to the surface's centre (the node's translation holds the
 * centre in double precision, so UTM-sized coordinates keep their triangles), normals, vertex
 * colours from a colour map over the colour field (or the isovalues), the field itself as the
 * attribute _VALUE, and 32-bit indices. */
#include "supervox/render.h"
#include "supervox/surface.h"

#include "core/alloc.h"
#include "supervox/atomic_file.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { GLB_MAGIC = 0x46546C67, CHUNK_JSON = 0x4E4F534A, CHUNK_BIN = 0x004E4942 };

/* The vertices' colours: the colour map over the shown values' range (a single value: mid-map). */
static sv_status vertex_colours(const sv_surface *s, const char *colormap, float *rgb)
{
  const double *shown = s->color ? s->color : s->value;
  double lo = INFINITY, hi = -INFINITY;
  for (int64_t i = 0; i < s->nverts; ++i)
    if (isfinite(shown[i])) {
      lo = fmin(lo, shown[i]);
      hi = fmax(hi, shown[i]);
    }
  if (!(lo <= hi))
    lo = 0, hi = 1;
  if (lo == hi)
    lo -= 0.5, hi += 0.5;
  const double *mx;
  const float *mrgb;
  int n;
  SV_CALL(sv_colormap(colormap, &mx, &mrgb, &n));
  double cx[16];
  for (int i = 0; i < n && i < 16; ++i)
    cx[i] = lo + mx[i] * (hi - lo);
  const double ox[2] = {lo, hi};
  const float oa[2] = {1, 1};
  sv_transfer *tf = NULL;
  SV_CALL(sv_transfer_create(cx, mrgb, n < 16 ? n : 16, ox, oa, 2, 1.0, lo, hi, &tf));
  sv_transfer_set_color_space(tf, sv_colormap_space(colormap));
  for (int64_t i = 0; i < s->nverts; ++i) {
    double c[3], sigma;
    sv_transfer_eval(tf, isfinite(shown[i]) ? shown[i] : lo, c, &sigma);
    for (int k = 0; k < 3; ++k) /* COLOR_0 is linear; the colour maps are sRGB */
      rgb[3 * i + k] = (float)(c[k] <= 0.04045 ? c[k] / 12.92 : pow((c[k] + 0.055) / 1.055, 2.4));
  }
  sv_transfer_destroy(&tf);
  return SV_OK;
}

sv_status sv_surface_encode_glb(const sv_surface *s, const char *colormap, void **bytes, size_t *size)
{
  *bytes = NULL;
  *size = 0;
  SV_CHECK(s->nverts > 0 && s->ntris > 0, SV_ERR_ARG, "an empty surface (glTF needs a triangle)");
  SV_CHECK(s->nverts < UINT32_MAX, SV_ERR_ARG, "%lld vertices are more than glTF's 32-bit indices hold",
           (long long)s->nverts);
  const int64_t nv = s->nverts, nt = s->ntris;
  double centre[3], lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (int64_t i = 0; i < nv; ++i)
    for (int k = 0; k < 3; ++k) {
      lo[k] = fmin(lo[k], s->xyz[3 * i + k]);
      hi[k] = fmax(hi[k], s->xyz[3 * i + k]);
    }
  for (int k = 0; k < 3; ++k)
    centre[k] = 0.5 * (lo[k] + hi[k]);
  /* the binary chunk: positions, normals, colours, values (floats), indices (uint32) */
  const size_t vec3 = 12 * (size_t)nv, scal = 4 * (size_t)nv, idx = 12 * (size_t)nt;
  SV_CHECK((double)vec3 * 3 + (double)scal + (double)idx < 4.0e9, SV_ERR_ARG,
           "a surface of %lld vertices and %lld triangles is more than a .glb's 32-bit lengths hold", (long long)nv,
           (long long)nt);
  const size_t off_pos = 0, off_nrm = vec3, off_col = off_nrm + (s->normal ? vec3 : 0), off_val = off_col + vec3,
               off_idx = off_val + scal, bin_len = off_idx + idx;
  unsigned char *bin = NULL;
  SV_CALL(SV_ALLOC(bin, bin_len + 4, "a glTF buffer"));
  float *pos = (float *)(bin + off_pos), *nrm = (float *)(bin + off_nrm), *col = (float *)(bin + off_col),
        *val = (float *)(bin + off_val);
  uint32_t *ind = (uint32_t *)(bin + off_idx);
  float pmin[3] = {INFINITY, INFINITY, INFINITY}, pmax[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (int64_t i = 0; i < nv; ++i) {
    for (int k = 0; k < 3; ++k) {
      pos[3 * i + k] = (float)(s->xyz[3 * i + k] - centre[k]);
      pmin[k] = fminf(pmin[k], pos[3 * i + k]);
      pmax[k] = fmaxf(pmax[k], pos[3 * i + k]);
      if (s->normal)
        nrm[3 * i + k] = (float)s->normal[3 * i + k];
    }
    val[i] = (float)(s->color ? s->color[i] : s->value[i]);
  }
  float vlo = INFINITY; /* glTF floats are finite: a NaN value becomes the lowest one there is */
  for (int64_t i = 0; i < nv; ++i)
    vlo = isfinite(val[i]) ? fminf(vlo, val[i]) : vlo;
  for (int64_t i = 0; i < nv; ++i)
    val[i] = isfinite(val[i]) ? val[i] : isfinite(vlo) ? vlo : 0;
  for (int64_t t = 0; t < 3 * nt; ++t)
    ind[t] = (uint32_t)s->tris[t];
  sv_status st = vertex_colours(s, colormap ? colormap : "viridis", col);
  char *json = NULL;
  if (st == SV_OK)
    st = SV_ALLOC(json, 8192, "glTF JSON");
  int len = 0;
  if (st == SV_OK) {
    char normal_attr[32] = "", normal_view[160] = "", normal_accessor[160] = "";
    const int v_nrm = 1, shift = s->normal ? 1 : 0; /* normals are view and accessor 1 when present */
    if (s->normal) {
      snprintf(normal_attr, sizeof normal_attr, "\"NORMAL\":%d,", v_nrm);
      snprintf(normal_view, sizeof normal_view, "{\"buffer\":0,\"byteOffset\":%zu,\"byteLength\":%zu,\"target\":34962},",
               off_nrm, vec3);
      snprintf(normal_accessor, sizeof normal_accessor,
               "{\"bufferView\":%d,\"componentType\":5126,\"count\":%lld,\"type\":\"VEC3\"},", v_nrm, (long long)nv);
    }
    len = snprintf(
        json, 8192,
        "{\"asset\":{\"version\":\"2.0\",\"generator\":\"supervox\"},\"scene\":0,\"scenes\":[{\"nodes\":[0]}],"
        "\"nodes\":[{\"mesh\":0,\"translation\":[%.17g,%.17g,%.17g]}],"
        "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0,%s\"COLOR_0\":%d,\"_VALUE\":%d},\"indices\":%d,"
        "\"mode\":4,\"material\":0}]}],"
        "\"materials\":[{\"pbrMetallicRoughness\":{\"baseColorFactor\":[1,1,1,1],\"metallicFactor\":0,"
        "\"roughnessFactor\":0.8},\"doubleSided\":true}],"
        "\"buffers\":[{\"byteLength\":%zu}],"
        "\"bufferViews\":[{\"buffer\":0,\"byteOffset\":%zu,\"byteLength\":%zu,\"target\":34962},%s"
        "{\"buffer\":0,\"byteOffset\":%zu,\"byteLength\":%zu,\"target\":34962},"
        "{\"buffer\":0,\"byteOffset\":%zu,\"byteLength\":%zu,\"target\":34962},"
        "{\"buffer\":0,\"byteOffset\":%zu,\"byteLength\":%zu,\"target\":34963}],"
        "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":%lld,\"type\":\"VEC3\","
        "\"min\":[%.9g,%.9g,%.9g],\"max\":[%.9g,%.9g,%.9g]},%s"
        "{\"bufferView\":%d,\"componentType\":5126,\"count\":%lld,\"type\":\"VEC3\"},"
        "{\"bufferView\":%d,\"componentType\":5126,\"count\":%lld,\"type\":\"SCALAR\"},"
        "{\"bufferView\":%d,\"componentType\":5125,\"count\":%lld,\"type\":\"SCALAR\"}]}",
        centre[0], centre[1], centre[2], normal_attr, 1 + shift, 2 + shift, 3 + shift, bin_len, off_pos, vec3,
        normal_view, off_col, vec3, off_val, scal, off_idx, idx, (long long)nv, pmin[0], pmin[1], pmin[2], pmax[0],
        pmax[1], pmax[2], normal_accessor, 1 + shift, (long long)nv, 2 + shift, (long long)nv, 3 + shift,
        (long long)(3 * nt));
    if (len < 0 || len >= 8192)
      st = sv_error(SV_ERR_INTERNAL, "glTF: the JSON does not fit");
  }
  unsigned char *glb = NULL;
  const uint32_t jlen = (uint32_t)((len + 3) & ~3), blen = (uint32_t)((bin_len + 3) & ~(size_t)3);
  const size_t total = 12 + 8 + (size_t)jlen + 8 + blen;
  if (st == SV_OK)
    st = SV_CALLOC(glb, total, "a glTF file");
  if (st == SV_OK) {
    const uint32_t head[5] = {GLB_MAGIC, 2, (uint32_t)total, jlen, CHUNK_JSON}, bin_head[2] = {blen, CHUNK_BIN};
    unsigned char *p = glb;
    memcpy(p, head, sizeof head);
    p += sizeof head;
    memcpy(p, json, (size_t)len);
    memset(p + len, ' ', jlen - (uint32_t)len); /* JSON pads with spaces, the binary chunk with zeros */
    p += jlen;
    memcpy(p, bin_head, sizeof bin_head);
    p += sizeof bin_head;
    memcpy(p, bin, bin_len);
    *bytes = glb;
    *size = total;
  }
  free(json);
  free(bin);
  return st;
}

sv_status sv_surface_write_glb(const char *path, const sv_surface *s, const char *colormap)
{
  void *bytes = NULL;
  size_t n = 0;
  sv_status st = sv_surface_encode_glb(s, colormap, &bytes, &n);
  if (st != SV_OK) {
    char why[512]; /* the message names the file: copied first, sv_error writes where it is */
    snprintf(why, sizeof why, "%s", sv_last_error());
    return sv_error(st, "%s: %s", path, why);
  }
  sv_atomic_file *f = NULL;
  st = sv_atomic_open(&f, path);
  if (st == SV_OK)
    st = sv_atomic_write(f, bytes, n);
  if (st == SV_OK)
    st = sv_atomic_commit(&f);
  else
    sv_atomic_abort(&f);
  free(bytes);
  return st;
}
