/* Surfaces for rays: the triangles in single precision about their centre (so float keeps the
 * detail of a model far from the origin), colours per vertex, and Embree's hierarchy over them. */
#include "supervox/scene.h"

#include "core/alloc.h"

#include <embree3/rtcore.h>
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct sv_scene {
  RTCDevice device;
  RTCScene scene;
  int committed, translucent;
  int64_t nverts, ntris, cap_verts, cap_tris;
  double *xyz;     /* 3 a vertex, as added */
  float *normal;   /* 3 a vertex; 0, 0, 0: the triangle's own */
  float *rgba;     /* 4 a vertex, straight (not premultiplied) */
  uint32_t *tris;  /* 3 a triangle */
  double centre[3];
  double diagonal; /* of the triangles' box: a hit this near the last one is that one again */
};

sv_status sv_scene_create(sv_scene **out)
{
  *out = NULL;
  sv_scene *sc;
  SV_CALL(SV_CALLOC(sc, 1, "a scene"));
  *out = sc;
  return SV_OK;
}

void sv_scene_destroy(sv_scene **scp)
{
  sv_scene *sc = scp ? *scp : NULL;
  if (!sc)
    return;
  if (sc->scene)
    rtcReleaseScene(sc->scene);
  if (sc->device)
    rtcReleaseDevice(sc->device);
  free(sc->xyz);
  free(sc->normal);
  free(sc->rgba);
  free(sc->tris);
  free(sc);
  *scp = NULL;
}

/* *p resized to hold n entries of per bytes. */
static sv_status resize(void **p, int64_t n, size_t per)
{
  void *q = realloc(*p, per * (size_t)n);
  SV_CHECK(q, SV_ERR_NOMEM, "out of memory for %lld scene entries", (long long)n);
  *p = q;
  return SV_OK;
}

/* A capacity of at least need, doubling. */
static int64_t capacity(int64_t cap, int64_t need)
{
  int64_t n = cap ? cap : 1024;
  while (n < need)
    n *= 2;
  return n;
}

sv_status sv_scene_add(sv_scene *sc, const sv_surface *s, const sv_scene_style *style)
{
  SV_CHECK(!sc->committed, SV_ERR_ARG, "the scene is committed: no more surfaces");
  SV_CHECK(style && style->opacity > 0 && style->opacity <= 1, SV_ERR_ARG, "surface opacity %g is not in (0, 1]",
           style ? (double)style->opacity : 0.0);
  for (int k = 0; !style->colors && k < 3; ++k)
    SV_CHECK(style->rgb[k] >= 0 && style->rgb[k] <= 1, SV_ERR_ARG, "surface colour %g is not in [0, 1]",
             (double)style->rgb[k]);
  for (int k = 0; style->has_nan && k < 3; ++k)
    SV_CHECK(style->nan_rgb[k] >= 0 && style->nan_rgb[k] <= 1, SV_ERR_ARG, "NaN colour %g is not in [0, 1]",
             (double)style->nan_rgb[k]);
  const int64_t nv = sc->nverts + s->nverts, nt = sc->ntris + s->ntris;
  SV_CHECK(nv < UINT32_MAX && nt < (INT64_C(1) << 31), SV_ERR_RANGE,
           "%lld vertices and %lld triangles are more than a scene holds (2^32, 2^31)", (long long)nv,
           (long long)nt);
  for (int64_t i = 0; i < 3 * s->nverts; ++i)
    SV_CHECK(isfinite(s->xyz[i]), SV_ERR_ARG, "surface vertex %lld is not finite", (long long)(i / 3));
  for (int64_t i = 0; i < 3 * s->ntris; ++i)
    SV_CHECK(s->tris[i] >= 0 && s->tris[i] < s->nverts, SV_ERR_ARG, "triangle %lld names vertex %lld of %lld",
             (long long)(i / 3), (long long)s->tris[i], (long long)s->nverts);
  if (nv > sc->cap_verts) {
    const int64_t c = capacity(sc->cap_verts, nv);
    SV_CALL(resize((void **)&sc->xyz, c, 3 * sizeof(double)));
    SV_CALL(resize((void **)&sc->normal, c, 3 * sizeof(float)));
    SV_CALL(resize((void **)&sc->rgba, c, 4 * sizeof(float)));
    sc->cap_verts = c;
  }
  if (nt > sc->cap_tris) {
    const int64_t c = capacity(sc->cap_tris, nt);
    SV_CALL(resize((void **)&sc->tris, c, 3 * sizeof(uint32_t)));
    sc->cap_tris = c;
  }
  const int64_t v0 = sc->nverts;
  memcpy(sc->xyz + 3 * v0, s->xyz, sizeof(double) * 3 * (size_t)s->nverts);
  for (int64_t i = 0; i < s->nverts; ++i) {
    float *n = sc->normal + 3 * (v0 + i), *c = sc->rgba + 4 * (v0 + i);
    for (int k = 0; k < 3; ++k)
      n[k] = s->normal && isfinite(s->normal[3 * i + k]) ? (float)s->normal[3 * i + k] : 0.0f;
    const double *val = s->color ? s->color : s->value;
    if (style->colors && val && isfinite(val[i])) {
      double rgb[3], sigma;
      sv_transfer_eval(style->colors, val[i], rgb, &sigma);
      for (int k = 0; k < 3; ++k)
        c[k] = (float)rgb[k];
    } else if (style->colors) { /* no value (NaN): the map's NaN colour, else grey */
      for (int k = 0; k < 3; ++k)
        c[k] = style->has_nan ? style->nan_rgb[k] : 0.5f;
    } else {
      for (int k = 0; k < 3; ++k)
        c[k] = style->rgb[k];
    }
    c[3] = style->opacity;
  }
  for (int64_t i = 0; i < 3 * s->ntris; ++i)
    sc->tris[3 * sc->ntris + i] = (uint32_t)(v0 + s->tris[i]);
  sc->nverts = nv;
  sc->ntris = nt;
  sc->translucent |= style->opacity < 1;
  return SV_OK;
}

static sv_status embree_error(RTCDevice d, const char *what)
{
  const enum RTCError e = rtcGetDeviceError(d);
  return sv_error(SV_ERR_EXTERNAL, "Embree: %s failed (error %d)", what, (int)e);
}

sv_status sv_scene_commit(sv_scene *sc)
{
  SV_CHECK(!sc->committed, SV_ERR_ARG, "the scene is committed already");
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (int64_t i = 0; i < sc->nverts; ++i)
    for (int k = 0; k < 3; ++k) {
      lo[k] = fmin(lo[k], sc->xyz[3 * i + k]);
      hi[k] = fmax(hi[k], sc->xyz[3 * i + k]);
    }
  sc->diagonal = 0;
  for (int k = 0; k < 3; ++k) {
    sc->centre[k] = sc->nverts ? 0.5 * (lo[k] + hi[k]) : 0;
    sc->diagonal += sc->nverts ? (hi[k] - lo[k]) * (hi[k] - lo[k]) : 0;
  }
  sc->diagonal = sqrt(sc->diagonal);
  char config[64]; /* the build's threads: this rank's share of the cores, as OpenMP has it */
  snprintf(config, sizeof config, "threads=%d", omp_get_max_threads());
  sc->device = rtcNewDevice(config);
  SV_CHECK(sc->device, SV_ERR_EXTERNAL, "Embree: no device (error %d)", (int)rtcGetDeviceError(NULL));
  sc->scene = rtcNewScene(sc->device);
  if (!sc->scene)
    return embree_error(sc->device, "a new scene");
  rtcSetSceneFlags(sc->scene, RTC_SCENE_FLAG_ROBUST);
  if (sc->ntris > 0) {
    RTCGeometry g = rtcNewGeometry(sc->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    if (!g)
      return embree_error(sc->device, "a triangle geometry");
    float *vb = rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                        (size_t)sc->nverts);
    uint32_t *ib = rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(uint32_t),
                                           (size_t)sc->ntris);
    if (!vb || !ib) {
      rtcReleaseGeometry(g);
      return embree_error(sc->device, "geometry buffers");
    }
    for (int64_t i = 0; i < sc->nverts; ++i)
      for (int k = 0; k < 3; ++k)
        vb[3 * i + k] = (float)(sc->xyz[3 * i + k] - sc->centre[k]);
    memcpy(ib, sc->tris, sizeof(uint32_t) * 3 * (size_t)sc->ntris);
    rtcCommitGeometry(g);
    rtcAttachGeometry(sc->scene, g);
    rtcReleaseGeometry(g);
  }
  rtcCommitScene(sc->scene);
  if (rtcGetDeviceError(sc->device) != RTC_ERROR_NONE)
    return embree_error(sc->device, "building the scene's hierarchy");
  sc->committed = 1;
  return SV_OK;
}

int64_t sv_scene_triangles(const sv_scene *sc) { return sc ? sc->ntris : 0; }
int sv_scene_translucent(const sv_scene *sc) { return sc && sc->translucent; }

/* The hit's colour: the vertices' interpolated, lit by a headlight from both sides. */
static void shade_hit(const sv_scene *sc, const struct RTCHit *h, const double d[3], const sv_render_options *o, float out[4])
{
  const uint32_t *tri = sc->tris + 3 * h->primID;
  const float w[3] = {1 - h->u - h->v, h->u, h->v};
  float c[4] = {0, 0, 0, 0}, n[3] = {0, 0, 0};
  for (int j = 0; j < 3; ++j) {
    for (int k = 0; k < 4; ++k)
      c[k] += w[j] * sc->rgba[4 * tri[j] + k];
    for (int k = 0; k < 3; ++k)
      n[k] += w[j] * sc->normal[3 * tri[j] + k];
  }
  float n2 = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
  if (!(n2 > 1e-12f)) { /* no smooth normal here: the triangle's own */
    n[0] = h->Ng_x;
    n[1] = h->Ng_y;
    n[2] = h->Ng_z;
    n2 = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
  }
  const float nl = n2 > 0 ? fabsf((float)(n[0] * d[0] + n[1] * d[1] + n[2] * d[2])) / sqrtf(n2) : 1.0f;
  const float lit = o->ambient + o->diffuse * nl, spec = o->specular * powf(nl, o->shininess);
  /* opaque where its corners are (the interpolation can round just below 1, which would not end the ray) */
  const int opaque = sc->rgba[4 * tri[0] + 3] >= 1 && sc->rgba[4 * tri[1] + 3] >= 1 && sc->rgba[4 * tri[2] + 3] >= 1;
  const float a = opaque ? 1 : c[3] < 0 ? 0 : c[3] > 1 ? 1 : c[3];
  for (int k = 0; k < 3; ++k) {
    const float x = c[k] * lit + spec;
    out[k] = a * (x < 1 ? x : 1);
  }
  out[3] = a;
}

int sv_scene_trace(const sv_scene *sc, const double o[3], const double d[3], double tmin, double tmax,
                   const sv_render_options *shading, sv_scene_hit *hits, int max)
{
  if (!sc || !sc->committed || sc->ntris == 0 || max <= 0 || !(tmax >= tmin))
    return 0;
  struct RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  /* from where the ray's interval begins, in double, about the scene's centre: float keeps the
   * detail however far the eye is */
  const double base = tmin > 0 ? tmin : 0, span = tmax - base;
  const double org[3] = {o[0] + base * d[0] - sc->centre[0], o[1] + base * d[1] - sc->centre[1],
                         o[2] + base * d[2] - sc->centre[2]};
  /* past a hit by a millionth of the scene: the same point on an edge two triangles share, found
   * again a rounding further on, is not another hit */
  const double gap = 1e-6 * sc->diagonal;
  int n = 0;
  float tnear = 0;
  while (n < max && tnear <= span) {
    struct RTCRayHit rh;
    rh.ray.org_x = (float)org[0];
    rh.ray.org_y = (float)org[1];
    rh.ray.org_z = (float)org[2];
    rh.ray.dir_x = (float)d[0];
    rh.ray.dir_y = (float)d[1];
    rh.ray.dir_z = (float)d[2];
    rh.ray.tnear = tnear;
    rh.ray.tfar = (float)span;
    rh.ray.time = 0;
    rh.ray.mask = UINT32_MAX;
    rh.ray.id = 0;
    rh.ray.flags = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(sc->scene, &ctx, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID)
      break;
    sv_scene_hit *h = &hits[n++];
    h->t = base + rh.ray.tfar;
    shade_hit(sc, &rh.hit, d, shading, h->rgba);
    if (h->rgba[3] >= 1)
      break;
    const float next = (float)(rh.ray.tfar + gap);
    tnear = next > rh.ray.tfar ? next : nextafterf(rh.ray.tfar, INFINITY);
  }
  return n;
}
