/* The mesh's boundary surface (its faces that only one cell has), clipped by planes: a plane, or
 * the six of a box (supervox/surface.h). Quadrilaterals split as the isosurfaces split them (the
 * diagonal from the smallest global id); a triangle is clipped polygon by polygon (Sutherland-
 * Hodgman), each cut point computed from its segment's ends in a fixed order, so neighbours
 * cut their shared edge at the same point and the vertices, made unique by position, join. */
#include "supervox/surface.h"

#include "core/alloc.h"
#include "supervox/cell.h"
#include "surface/surface_impl.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct face_rec {
  int64_t key[4]; /* its sorted point ids (a triangle: -1 last) */
  int64_t cell;
  int face;
} face_rec;

static int rec_cmp(const void *x, const void *y)
{
  const face_rec *a = x, *b = y;
  for (int k = 0; k < 4; ++k)
    if (a->key[k] != b->key[k])
      return a->key[k] < b->key[k] ? -1 : 1;
  return (a->cell > b->cell) - (a->cell < b->cell);
}

/* A polygon vertex: where, the colour there, and what it lies on: a mesh point (a == b, its
 * id), a face edge between points a < b, or the inside of triangle t (a == b == -1 - t). Two
 * vertices are one when they lie on the same and at the same place: the sides of a fault (two
 * points at one place) stay apart. */
typedef struct pv {
  int64_t a, b;
  double x[3], c;
} pv;

static int pv_less(const pv *a, const pv *b)
{
  if (a->a != b->a)
    return a->a < b->a;
  if (a->b != b->b)
    return a->b < b->b;
  for (int k = 0; k < 3; ++k)
    if (a->x[k] != b->x[k])
      return a->x[k] < b->x[k];
  return 0;
}

/* The order of a cut's ends: by place alone, so neighbours compute it alike. */
static int place_less(const pv *a, const pv *b)
{
  for (int k = 0; k < 3; ++k)
    if (a->x[k] != b->x[k])
      return a->x[k] < b->x[k];
  return 0;
}

/* What the segment p-q lies on: the face edge both lie on, else the triangle's inside. */
static void segment_on(const pv *p, const pv *q, int64_t inside, int64_t *a, int64_t *b)
{
  const int64_t ids[4] = {p->a, p->b, q->a, q->b};
  int64_t u[4];
  int n = 0;
  for (int i = 0; i < 4; ++i) {
    int seen = 0;
    for (int j = 0; j < n; ++j)
      seen |= u[j] == ids[i];
    if (!seen)
      u[n++] = ids[i];
  }
  if (n == 2 && u[0] >= 0 && u[1] >= 0) {
    *a = u[0] < u[1] ? u[0] : u[1];
    *b = u[0] < u[1] ? u[1] : u[0];
  } else {
    *a = *b = inside;
  }
}

/* The signed distance (times |n|) of x from the plane, 0 within rounding of its coordinates, so a
 * point on the plane is on it for every triangle that has it. */
static double side(const double plane[6], const double x[3])
{
  double d = 0, scale = 0;
  for (int k = 0; k < 3; ++k) {
    d += plane[3 + k] * (x[k] - plane[k]);
    scale += fabs(plane[3 + k]) * (fabs(x[k]) + fabs(plane[k]));
  }
  return fabs(d) <= 1e-13 * scale ? 0 : d;
}

/* Clips polygon in (n corners, at most 9) of a triangle (inside: its own key) to n.(x - o) <= 0;
 * returns the corners left. */
static int clip_polygon(const pv *in, int n, const double plane[6], int64_t inside, pv *out)
{
  int m = 0;
  for (int i = 0; i < n; ++i) {
    const pv *a = &in[i], *b = &in[(i + 1) % n];
    const double da = side(plane, a->x), db = side(plane, b->x);
    if (da <= 0)
      out[m++] = *a;
    if ((da < 0 && db > 0) || (da > 0 && db < 0)) { /* the cut, from the segment's lesser end */
      const pv *p = place_less(a, b) ? a : b, *q = p == a ? b : a;
      const double dp = p == a ? da : db, dq = p == a ? db : da, t = dp / (dp - dq);
      pv cut;
      for (int k = 0; k < 3; ++k)
        cut.x[k] = p->x[k] + t * (q->x[k] - p->x[k]);
      cut.c = p->c + t * (q->c - p->c);
      for (int k = 0; k < 3; ++k) /* a plane square to an axis (a box's side): on it exactly */
        if (plane[3 + k] != 0 && plane[3 + (k + 1) % 3] == 0 && plane[3 + (k + 2) % 3] == 0)
          cut.x[k] = plane[k];
      segment_on(p, q, inside, &cut.a, &cut.b);
      out[m++] = cut;
    }
  }
  return m;
}

static int xyz_cmp(const void *x, const void *y)
{
  const pv *a = x, *b = y;
  return pv_less(a, b) ? -1 : pv_less(b, a) ? 1 : 0;
}

sv_status sv_boundary_surface(const sv_mesh *m, const double *planes, int nplanes, const sv_array *color,
                              sv_surface *out)
{
  memset(out, 0, sizeof *out);
  SV_CHECK(nplanes >= 0 && nplanes <= 6, SV_ERR_ARG, "%d clipping planes (0 to 6)", nplanes);
  SV_CHECK(!color || (color->assoc == SV_POINT_DATA && color->ntuples == m->npoints), SV_ERR_ARG,
           "a surface is coloured by a point array");
  const uint8_t *ghosts = sv_mesh_cell_ghosts(m);
  const int64_t *gid = m->global_point_ids;
  int64_t left = 0, boundary_cells = 0; /* a mesh of mostly left-handed cells: its faces turned */
  int64_t nf = 0;
  for (int64_t c = 0; c < m->ncells; ++c) {
    const int (*faces)[4];
    const int *nfn;
    nf += sv_cell_faces(m->cell_types[c], &faces, &nfn);
  }
  face_rec *rec = NULL;
  SV_CALL(SV_ALLOC(rec, (size_t)nf + 1, "faces"));
  int64_t r = 0;
  for (int64_t c = 0; c < m->ncells; ++c) {
    const int (*faces)[4];
    const int *nfn;
    const int n = sv_cell_faces(m->cell_types[c], &faces, &nfn);
    const int64_t *v = &m->cell_conn[m->cell_offsets[c]];
    for (int f = 0; f < n; ++f, ++r) {
      int64_t *k = rec[r].key;
      for (int i = 0; i < 4; ++i)
        k[i] = i < nfn[f] ? v[faces[f][i]] : INT64_MAX;
      for (int i = 1; i < 4; ++i) /* sorted: the face whichever cell lists it */
        for (int j = i; j > 0 && k[j] < k[j - 1]; --j) {
          const int64_t t = k[j];
          k[j] = k[j - 1];
          k[j - 1] = t;
        }
      rec[r].cell = c;
      rec[r].face = f;
    }
  }
  qsort(rec, (size_t)nf, sizeof *rec, rec_cmp);
  /* the boundary's triangles, clipped, as polygons fanned into triangles of positions */
  pv *tri = NULL;
  int64_t ntri = 0, cap = 0;
  sv_status st = SV_OK;
  for (int64_t i = 0; i < nf && st == SV_OK;) {
    int64_t j = i + 1;
    while (j < nf && !memcmp(rec[j].key, rec[i].key, sizeof rec[i].key))
      ++j;
    /* the face's cells but the hidden ones: a boundary when one is left and it is no ghost */
    int64_t shown = 0, c = -1;
    for (int64_t q = i; q < j; ++q)
      if (!(ghosts && (ghosts[rec[q].cell] & SV_GHOST_HIDDEN_CELL))) {
        ++shown;
        c = rec[q].cell;
        rec[i].face = rec[q].face;
      }
    if (shown == 1 && !(ghosts && (ghosts[c] & SV_GHOST_DUPLICATE_CELL))) {
      const int nn = sv_cell_nodes(m->cell_types[c]);
      double X[8][3];
      for (int k = 0; k < nn; ++k)
        memcpy(X[k], &m->points[3 * m->cell_conn[m->cell_offsets[c] + k]], sizeof X[k]);
      left += sv_cell_signed_volume(m->cell_types[c], (const double(*)[3])X) < 0;
      ++boundary_cells;
      const int (*faces)[4];
      const int *nfn;
      sv_cell_faces(m->cell_types[c], &faces, &nfn);
      const int f = rec[i].face, n = nfn[f];
      const int64_t *v = &m->cell_conn[m->cell_offsets[c]];
      int64_t q[4] = {0, 0, 0, 0};
      for (int k = 0; k < n; ++k)
        q[k] = v[faces[f][k]];
      int lo = 0; /* a quadrilateral: the diagonal from its smallest global id */
      for (int k = 1; k < n; ++k)
        if ((gid ? gid[q[k]] : q[k]) < (gid ? gid[q[lo]] : q[lo]))
          lo = k;
      const int d = n == 4 ? lo & 1 : 0;
      const int64_t tris[2][3] = {{q[d], q[(d + 1) % n], q[(d + 2) % n]}, {q[d], q[(d + 2) % 4], q[(d + 3) % 4]}};
      for (int t = 0; t < (n == 4 ? 2 : 1) && st == SV_OK; ++t) {
        pv poly[2][10];
        int np = 3, cur = 0;
        for (int k = 0; k < 3; ++k) {
          memcpy(poly[0][k].x, &m->points[3 * tris[t][k]], sizeof poly[0][k].x);
          poly[0][k].c = color ? sv_array_get(color, tris[t][k], 0) : 0;
          poly[0][k].a = poly[0][k].b = tris[t][k];
        }
        const int64_t inside = -1 - (2 * i + t); /* this triangle's own: no other shares its inside */
        for (int p = 0; p < nplanes && np >= 3; ++p) {
          np = clip_polygon(poly[cur], np, &planes[6 * p], inside, poly[1 - cur]);
          cur = 1 - cur;
        }
        for (int k = 1; k + 1 < np && st == SV_OK; ++k) { /* the (convex) polygon as a fan */
          if (ntri == cap) {
            cap = cap ? 2 * cap : 1024;
            st = SV_REALLOC(tri, 3 * (size_t)cap, "boundary triangles");
            if (st != SV_OK)
              break;
          }
          tri[3 * ntri] = poly[cur][0], tri[3 * ntri + 1] = poly[cur][k], tri[3 * ntri + 2] = poly[cur][k + 1];
          ++ntri;
        }
      }
    }
    i = j;
  }
  free(rec);
  /* vertices: the distinct positions */
  pv *uniq = NULL;
  int64_t nv = 0;
  if (st == SV_OK)
    st = SV_ALLOC(uniq, 3 * (size_t)ntri + 1, "boundary vertices");
  if (st == SV_OK) {
    memcpy(uniq, tri, sizeof *tri * 3 * (size_t)ntri);
    qsort(uniq, 3 * (size_t)ntri, sizeof *uniq, xyz_cmp);
    for (int64_t i = 0; i < 3 * ntri; ++i)
      if (nv == 0 || xyz_cmp(&uniq[nv - 1], &uniq[i]) != 0)
        uniq[nv++] = uniq[i];
  }
  if (st == SV_OK)
    st = SV_ALLOC(out->xyz, 3 * (size_t)nv + 1, "vertex positions");
  if (st == SV_OK)
    st = SV_CALLOC(out->value, (size_t)nv + 1, "vertex values");
  if (st == SV_OK && color)
    st = SV_ALLOC(out->color, (size_t)nv + 1, "vertex colours");
  if (st == SV_OK)
    st = SV_ALLOC(out->tris, 3 * (size_t)ntri + 1, "triangles");
  if (st == SV_OK)
    st = SV_CALLOC(out->tri_iso, (size_t)ntri + 1, "triangle marks");
  if (st == SV_OK) {
    for (int64_t i = 0; i < nv; ++i) {
      memcpy(&out->xyz[3 * i], uniq[i].x, sizeof uniq[i].x);
      if (color)
        out->color[i] = uniq[i].c;
    }
    int64_t kept = 0;
    for (int64_t t = 0; t < ntri; ++t) {
      int64_t id[3];
      for (int k = 0; k < 3; ++k)
        id[k] = (const pv *)bsearch(&tri[3 * t + k], uniq, (size_t)nv, sizeof *uniq, xyz_cmp) - uniq;
      if (id[0] == id[1] || id[1] == id[2] || id[0] == id[2])
        continue; /* a sliver the clip left at a corner */
      memcpy(&out->tris[3 * kept++], id, sizeof id);
    }
    ntri = kept;
  }
  free(tri);
  free(uniq);
  if (st != SV_OK) {
    sv_surface_free(out);
    return st;
  }
  out->nverts = nv;
  out->ntris = ntri;
  out->cells = sv_own_cells(m);
  if (2 * left > boundary_cells) /* faces list outward for right-handed cells: turned for the others */
    for (int64_t t = 0; t < ntri; ++t) {
      const int64_t tmp = out->tris[3 * t + 1];
      out->tris[3 * t + 1] = out->tris[3 * t + 2];
      out->tris[3 * t + 2] = tmp;
    }
  st = sv_surface_face_normals(out, 0);
  if (st != SV_OK)
    sv_surface_free(out);
  return st;
}

sv_status sv_clip_parse(const char *text, double *planes, int *n)
{
  *n = 0;
  double p[6];
  SV_CHECK(text, SV_ERR_ARG, "a clip needs a description");
  if (!strncmp(text, "plane:", 6)) {
    sv_slice_kind kind;
    double q[7];
    SV_CALL(sv_slice_parse(text, &kind, q));
    memcpy(planes, q, 6 * sizeof *planes);
    *n = 1;
    return SV_OK;
  }
  SV_CHECK(!strncmp(text, "box:", 4), SV_ERR_ARG, "clip '%s' is neither plane:ox,oy,oz,nx,ny,nz nor box:x0,x1,y0,y1,z0,z1",
           text);
  const char *s = text + 4;
  for (int k = 0; k < 6; ++k) {
    char *end;
    p[k] = strtod(s, &end);
    SV_CHECK(end != s && isfinite(p[k]) && (k == 5 ? *end == '\0' : *end == ','), SV_ERR_ARG,
             "clip '%s' is not box:x0,x1,y0,y1,z0,z1 (finite numbers)", text);
    s = end + 1;
  }
  for (int a = 0; a < 3; ++a) {
    SV_CHECK(p[2 * a] < p[2 * a + 1], SV_ERR_ARG, "clip '%s': the box is empty along axis %d", text, a);
    for (int e = 0; e < 2; ++e) { /* the box's side: keep where n.(x - o) <= 0 */
      double *q = &planes[6 * (2 * a + e)];
      memset(q, 0, 6 * sizeof *q);
      q[a] = p[2 * a + e];
      q[3 + a] = e ? 1 : -1;
    }
  }
  *n = 6;
  return SV_OK;
}
