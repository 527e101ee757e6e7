/* Isosurfaces on the cells by marching tetrahedra (supervox/surface.h): the cells to contour (a
 * scan of every cell's corner range, or the interval structure), each thread an equal run of
 * them into its own buffer, so the triangles come in cell order on any thread count; their
 * corners are keys (an edge and an isovalue, or a point), numbered into the vertices. */
#include "supervox/surface.h"

#include "core/alloc.h"
#include "surface/surface_impl.h"
#include "supervox/cell.h"

#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

/* Below this many items a loop runs on one thread: waking the others costs more than they save
 * (the same results either way). */
enum { SMALL_WORK = 131072 };

typedef struct ctx {
  const sv_mesh *m;
  const double *f;      /* the contoured scalar a point */
  const double *isos;
  const double *snap;   /* an isovalue's: a node this near it is at it (a node's test alone: crack-free) */
  int niso;
  int flip;             /* most cells spanning an isovalue are left-handed: every triangle turned */
  const uint8_t *ghosts;
} ctx;

/* The triangles of a cell's faces, each face's order (outward), quadrilaterals split along the
 * diagonal from their smallest (global) point id as a neighbour across them splits them. */
static int face_triangles(const sv_mesh *m, const int64_t *v, const int (*faces)[4], const int *nfn, int nf,
                          int64_t tri[][3])
{
  const int64_t *gid = m->global_point_ids;
  int n = 0;
  for (int f = 0; f < nf; ++f) {
    if (nfn[f] == 3) {
      tri[n][0] = v[faces[f][0]], tri[n][1] = v[faces[f][1]], tri[n][2] = v[faces[f][2]];
      ++n;
      continue;
    }
    int lo = 0;
    for (int k = 1; k < 4; ++k) {
      const int64_t a = gid ? gid[v[faces[f][k]]] : v[faces[f][k]], b = gid ? gid[v[faces[f][lo]]] : v[faces[f][lo]];
      if (a < b)
        lo = k;
    }
    const int d = lo & 1; /* diagonal 0-2 or 1-3 */
    const int64_t q[4] = {v[faces[f][d]], v[faces[f][d + 1]], v[faces[f][(d + 2) & 3]], v[faces[f][(d + 3) & 3]]};
    tri[n][0] = q[0], tri[n][1] = q[1], tri[n][2] = q[2];
    ++n;
    tri[n][0] = q[0], tri[n][1] = q[2], tri[n][2] = q[3];
    ++n;
  }
  return n;
}

/* A tetrahedron of these four nodes, oriented as the others: its fourth node, then a face
 * triangle of the cell it holds (in the face's order). */
static void orient(const int64_t tri[][3], int ntri, const int64_t s[4], int64_t out[4])
{
  for (int t = 0; t < ntri; ++t) {
    int in = 0, missing = -1;
    for (int k = 0; k < 4; ++k) {
      const int here = s[k] == tri[t][0] || s[k] == tri[t][1] || s[k] == tri[t][2];
      in += here;
      if (!here)
        missing = k;
    }
    if (in == 3 && missing >= 0) {
      out[0] = s[missing], out[1] = tri[t][0], out[2] = tri[t][1], out[3] = tri[t][2];
      return;
    }
  }
  memcpy(out, s, 4 * sizeof *out); /* a collapsed cell (repeated nodes): nothing comes of it */
}

/* A pyramid as two tetrahedra (its apex over the base's two triangles), a wedge as three
 * (Dompierre et al. 1999: from its smallest point id, which every diagonal of its faces through
 * it starts at), with the faces split as the neighbours split them: no point at the centre. */
static int split_tets(const ctx *x, int64_t c, const int64_t *v, const int (*faces)[4], const int *nfn, int nf,
                      int64_t tets[][4])
{
  (void)c;
  const sv_mesh *m = x->m;
  int64_t tri[8][3];
  const int ntri = face_triangles(m, v, faces, nfn, nf, tri);
  if (m->cell_types[c] == SV_PYRAMID) { /* the base is face 0: its two triangles first */
    for (int t = 0; t < 2; ++t)
      tets[t][0] = v[4], tets[t][1] = tri[t][0], tets[t][2] = tri[t][1], tets[t][3] = tri[t][2];
    return 2;
  }
  const int64_t *gid = m->global_point_ids;
#define ID(k) (gid ? gid[v[k]] : v[k])
  int mn = 0;
  for (int k = 1; k < 6; ++k)
    if (ID(k) < ID(mn))
      mn = k;
  /* the wedge relabelled so its smallest point is 0: bottom 0, 1, 2 and 3, 4, 5 above them */
  int P[6];
  const int j = mn % 3, top = mn >= 3;
  for (int k = 0; k < 3; ++k) {
    P[k] = (j + k) % 3 + (top ? 3 : 0);
    P[k + 3] = (j + k) % 3 + (top ? 0 : 3);
  }
  /* the face (1, 2, 5, 4) away from 0: split along 1-5 or 2-4, whichever holds its smallest id */
  int lo = 1;
  const int quad[4] = {1, 2, 5, 4};
  for (int k = 0; k < 4; ++k)
    if (ID(P[quad[k]]) < ID(P[lo]))
      lo = quad[k];
#undef ID
  static const int along15[3][4] = {{0, 1, 2, 5}, {0, 1, 5, 4}, {0, 4, 5, 3}};
  static const int along24[3][4] = {{0, 1, 2, 4}, {0, 2, 5, 4}, {0, 4, 5, 3}};
  const int (*sets)[4] = lo == 1 || lo == 5 ? along15 : along24;
  for (int t = 0; t < 3; ++t) {
    const int64_t s4[4] = {v[P[sets[t][0]]], v[P[sets[t][1]]], v[P[sets[t][2]]], v[P[sets[t][3]]]};
    orient((const int64_t(*)[3])tri, ntri, s4, tets[t]);
  }
  return 3;
}

/* The tetrahedra of cell c: 4 node ids each (points, or npoints + c for its centre), each in
 * positive order for a right-handed cell (a tetrahedron as VTK orders it; the others (centre,
 * then a triangle of an outward face), whose face turns away from the centre). */
static int cell_tets(const ctx *x, int64_t c, int64_t tets[][4])
{
  const sv_mesh *m = x->m;
  const int type = m->cell_types[c];
  const int64_t *v = &m->cell_conn[m->cell_offsets[c]];
  if (type == SV_TETRA) {
    memcpy(tets[0], v, 4 * sizeof(int64_t));
    return 1;
  }
  const int (*faces)[4];
  const int *nfn;
  const int nf = sv_cell_faces(type, &faces, &nfn);
  int distinct = 1; /* a collapsed cell (a node twice, as some meshers write a pyramid as a wedge) */
  const int nv = sv_cell_nodes(type);
  for (int a = 0; a < nv; ++a)
    for (int b = a + 1; b < nv; ++b)
      distinct &= v[a] != v[b];
  if ((type == SV_PYRAMID || type == SV_WEDGE) && distinct)
    return split_tets(x, c, v, faces, nfn, nf, tets);
  /* a hexahedron, or a collapsed cell: its centre over each triangle of its faces (a collapsed
   * face's pieces have no volume) */
  int64_t tri[12][3];
  const int n = face_triangles(m, v, faces, nfn, nf, tri);
  for (int t = 0; t < n; ++t)
    tets[t][0] = m->npoints + c, tets[t][1] = tri[t][0], tets[t][2] = tri[t][1], tets[t][3] = tri[t][2];
  return n;
}

/* The value of node id (a point, or a cell's centre: the mean of its corners). */
static double node_value(const ctx *x, int64_t id)
{
  double v;
  sv_node_mean(x->m, x->f, 1, id, &v);
  return v;
}

static void node_position(const sv_mesh *m, int64_t id, double p[3]) { sv_node_mean(m, m->points, 3, id, p); }

/* The vertex on edge (in, out) at iso: fin < iso <= fout; at the outer node itself when its
 * value is the isovalue. */
static vkey edge_key(int64_t in, int64_t out, double fout, double iso, int k)
{
  vkey e;
  if (fout == iso)
    e.a = e.b = out;
  else
    e.a = in < out ? in : out, e.b = in < out ? out : in;
  e.iso = k;
  e.pad = 0;
  return e;
}

/* Where a key lies, with the weight of its node b (a point: 0). */
static void key_place(const ctx *x, const vkey *e, double p[3], double *t)
{
  if (e->a == e->b) {
    node_position(x->m, e->a, p);
    *t = 0;
    return;
  }
  /* from the end of the smaller global id (cell centres last): the same digits in every piece
   * that holds the edge, so the pieces' surfaces meet exactly */
  const int64_t *gid = x->m->global_point_ids, np = x->m->npoints;
  const int64_t ga = e->a < np ? (gid ? gid[e->a] : e->a) : INT64_MAX, gb = e->b < np ? (gid ? gid[e->b] : e->b) : INT64_MAX;
  const int64_t u = ga <= gb ? e->a : e->b, v = ga <= gb ? e->b : e->a;
  const double fu = node_value(x, u), fv = node_value(x, v), iso = x->isos[e->iso];
  const double s = (iso - fu) / (fv - fu);
  double pu[3], pv[3];
  node_position(x->m, u, pu);
  node_position(x->m, v, pv);
  for (int j = 0; j < 3; ++j)
    p[j] = pu[j] + s * (pv[j] - pu[j]);
  *t = v == e->b ? s : 1 - s; /* the weight of e->b */
}

/* A triangle of keys as given (flip: the other way round); none when two corners are one. */
static int emit(vkey tri[3], int flip, vkey *out)
{
  if (key_eq(&tri[0], &tri[1]) || key_eq(&tri[1], &tri[2]) || key_eq(&tri[0], &tri[2]))
    return 0; /* two corners at one node: nothing there */
  if (out) {
    out[0] = tri[0];
    out[1] = flip ? tri[2] : tri[1];
    out[2] = flip ? tri[1] : tri[2];
  }
  return 1;
}

/* For a corner j of a positive tetrahedron, the other three in the order that keeps it
 * positive with j first (an even permutation): their triangle turns away from j. */
static const int OTHERS[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};

/* Cell c's triangles at every isovalue: counted (out NULL) or written at out, turned from the
 * tetrahedra's order alone (no rounding decides it), so the winding is coherent over the whole
 * surface: in right-handed cells the normal points from where f < iso to where f >= iso (in a
 * warped cell's inverted pieces the geometry folds, the winding stays its neighbours'). */
static int64_t cell_triangles(const ctx *x, int64_t c, vkey *out, int *tri_iso)
{
  int64_t tets[12][4];
  const int nt = cell_tets(x, c, tets);
  const int left = x->flip; /* one way round for the whole surface */
  const int64_t np = x->m->npoints;
  int centred = 0; /* a hexahedron's (or a collapsed cell's) tetrahedra have its centre: its value once */
  for (int t = 0; t < nt && !centred; ++t)
    centred = tets[t][0] >= np;
  const double fc = centred ? node_value(x, np + c) : 0;
  int64_t n = 0;
  for (int k = 0; k < x->niso; ++k) {
    const double iso = x->isos[k];
    for (int t = 0; t < nt; ++t) {
      const int64_t *q = tets[t];
      double f[4];
      int nin = 0;
      for (int j = 0; j < 4; ++j) {
        f[j] = q[j] < np ? x->f[q[j]] : fc;
        if (fabs(f[j] - iso) <= x->snap[k])
          f[j] = iso; /* at the isovalue (within rounding): the vertex is the node */
        nin += f[j] < iso;
      }
      if (nin == 0 || nin == 4)
        continue;
      vkey tri[3];
      if (nin == 1 || nin == 3) { /* one corner apart: a triangle on its three edges */
        int s = 0;
        while ((f[s] < iso) != (nin == 1))
          ++s;
        for (int e = 0; e < 3; ++e) {
          const int o = OTHERS[s][e];
          const int in = nin == 1 ? s : o, outside = nin == 1 ? o : s;
          tri[e] = edge_key(q[in], q[outside], f[outside], iso, k);
        }
        /* it turns away from s: right when s is inside */
        const int got = emit(tri, (nin == 3) ^ left, out ? out + 3 * n : NULL);
        if (got && tri_iso)
          tri_iso[n] = k;
        n += got;
      } else { /* two and two: in0, in1, out0, out1 in positive order, a quadrilateral between them */
        int i[2], o[2], ni = 0, no = 0;
        for (int j = 0; j < 4; ++j) {
          if (f[j] < iso)
            i[ni++] = j;
          else
            o[no++] = j;
        }
        /* (i0, i1, o0, o1) is even when the pairs interleave as 0,1|2,3 / 0,2|1,3 ... : test by
         * counting inversions of the sequence */
        const int seq[4] = {i[0], i[1], o[0], o[1]};
        int inversions = 0;
        for (int a = 0; a < 4; ++a)
          for (int b = a + 1; b < 4; ++b)
            inversions += seq[a] > seq[b];
        if (inversions & 1) {
          const int tmp = o[0];
          o[0] = o[1];
          o[1] = tmp;
        }
        const vkey qd[4] = {edge_key(q[i[0]], q[o[0]], f[o[0]], iso, k), edge_key(q[i[0]], q[o[1]], f[o[1]], iso, k),
                            edge_key(q[i[1]], q[o[1]], f[o[1]], iso, k), edge_key(q[i[1]], q[o[0]], f[o[0]], iso, k)};
        for (int h = 0; h < 2; ++h) {
          tri[0] = qd[0], tri[1] = qd[1 + h], tri[2] = qd[2 + h];
          const int got = emit(tri, left, out ? out + 3 * n : NULL);
          if (got && tri_iso)
            tri_iso[n] = k;
          n += got;
        }
      }
    }
  }
  return n;
}

/* A triangle's corners in increasing order, and which way round it was. */
typedef struct tri_key {
  int64_t v[3];
  int64_t index;
  int odd;
} tri_key;

static int tri_cmp(const void *x, const void *y)
{
  const tri_key *p = x, *q = y;
  for (int k = 0; k < 3; ++k)
    if (p->v[k] != q->v[k])
      return p->v[k] < q->v[k] ? -1 : 1;
  return (p->index > q->index) - (p->index < q->index);
}

/* A sheet of nodes at the isovalue with lower values on both sides comes from the cells on
 * either side, once each way round: no boundary there, so both go; a triangle given twice the
 * same way round stays once. Then the vertices no triangle uses go, the rest keep their order. */
sv_status surface_cancel_sheets(sv_surface *s)
{
  /* only a triangle whose corners are all nodes can come twice (one with a vertex inside an edge
   * belongs to the one tetrahedron holding its three edges): none, nothing to do */
  int64_t at_nodes = 0;
#pragma omp parallel for schedule(static) reduction(+ : at_nodes) if (s->ntris >= SMALL_WORK)
  for (int64_t t = 0; t < s->ntris; ++t) {
    const int64_t *v = &s->tris[3 * t];
    at_nodes += s->edge[2 * v[0]] == s->edge[2 * v[0] + 1] && s->edge[2 * v[1]] == s->edge[2 * v[1] + 1] &&
                s->edge[2 * v[2]] == s->edge[2 * v[2] + 1];
  }
  if (at_nodes == 0)
    return SV_OK;
  tri_key *k = NULL;
  uint8_t *drop = NULL;
  int64_t *remap = NULL;
  sv_status st = SV_ALLOC(k, (size_t)s->ntris, "triangle keys");
  if (st == SV_OK)
    st = SV_CALLOC(drop, (size_t)s->ntris, "triangle marks");
  if (st == SV_OK)
    st = SV_ALLOC(remap, (size_t)s->nverts + 1, "vertex numbers");
  if (st != SV_OK) {
    free(k);
    free(drop);
    return st;
  }
  for (int64_t t = 0; t < s->ntris; ++t) {
    int64_t *v = k[t].v;
    memcpy(v, &s->tris[3 * t], 3 * sizeof *v);
    int odd = 0;
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2 - a; ++b)
        if (v[b] > v[b + 1]) {
          const int64_t tmp = v[b];
          v[b] = v[b + 1];
          v[b + 1] = tmp;
          odd ^= 1;
        }
    k[t].index = t;
    k[t].odd = odd;
  }
  qsort(k, (size_t)s->ntris, sizeof *k, tri_cmp);
  int64_t dropped = 0;
  for (int64_t i = 0; i < s->ntris;) {
    int64_t j = i;
    int ways[2] = {0, 0};
    while (j < s->ntris && !memcmp(k[j].v, k[i].v, sizeof k[i].v))
      ways[k[j++].odd] = 1;
    for (int64_t q = i; q < j; ++q)
      if ((ways[0] && ways[1]) || q > i) { /* both ways: all go; one way: the first stays */
        drop[k[q].index] = 1;
        ++dropped;
      }
    i = j;
  }
  if (dropped) {
    int64_t n = 0;
    for (int64_t v = 0; v < s->nverts; ++v)
      remap[v] = -1;
    for (int64_t t = 0; t < s->ntris; ++t)
      if (!drop[t]) {
        memmove(&s->tris[3 * n], &s->tris[3 * t], 3 * sizeof *s->tris);
        s->tri_iso[n] = s->tri_iso[t];
        for (int c = 0; c < 3; ++c)
          remap[s->tris[3 * n + c]] = 0;
        ++n;
      }
    s->ntris = n;
    int64_t nv = 0;
    for (int64_t v = 0; v < s->nverts; ++v)
      if (remap[v] == 0) {
        remap[v] = nv;
        memmove(&s->xyz[3 * nv], &s->xyz[3 * v], 3 * sizeof *s->xyz);
        s->value[nv] = s->value[v];
        s->edge[2 * nv] = s->edge[2 * v], s->edge[2 * nv + 1] = s->edge[2 * v + 1];
        s->weight[nv] = s->weight[v];
        if (s->normal)
          memmove(&s->normal[3 * nv], &s->normal[3 * v], 3 * sizeof *s->normal);
        if (s->color)
          s->color[nv] = s->color[v];
        ++nv;
      }
    s->nverts = nv;
    for (int64_t t = 0; t < 3 * s->ntris; ++t)
      s->tris[t] = remap[s->tris[t]];
  }
  free(k);
  free(drop);
  free(remap);
  return SV_OK;
}

sv_status surface_alloc_vertices(sv_surface *out, int64_t nv, int color, int normals)
{
  SV_CALL(SV_ALLOC(out->xyz, 3 * (size_t)nv + 1, "vertex positions"));
  if (normals)
    SV_CALL(SV_ALLOC(out->normal, 3 * (size_t)nv + 1, "vertex normals"));
  SV_CALL(SV_ALLOC(out->value, (size_t)nv + 1, "vertex values"));
  if (color)
    SV_CALL(SV_ALLOC(out->color, (size_t)nv + 1, "vertex colours"));
  SV_CALL(SV_ALLOC(out->edge, 2 * (size_t)nv + 1, "vertex edges"));
  return SV_ALLOC(out->weight, (size_t)nv + 1, "vertex weights");
}

void sv_surface_free(sv_surface *s)
{
  free(s->xyz);
  free(s->value);
  free(s->color);
  free(s->tris);
  free(s->tri_iso);
  free(s->normal);
  free(s->edge);
  free(s->weight);
  memset(s, 0, sizeof *s);
}

/* Component comp of a's tuple i, or its magnitude (comp < 0 or a has one component: its value). */
double surface_scalar(const sv_array *a, int64_t i, int comp)
{
  if (a->ncomp == 1)
    return sv_array_get(a, i, 0);
  if (comp >= 0)
    return sv_array_get(a, i, comp);
  double s = 0;
  for (int k = 0; k < a->ncomp; ++k)
    s += sv_array_get(a, i, k) * sv_array_get(a, i, k);
  return sqrt(s);
}

/* The field's values a point as doubles: the array's own when it is that already. */
sv_status surface_field_values(const sv_mesh *m, const sv_array *field, int comp, const double **f, double **owned)
{
  *owned = NULL;
  if (field->type == SV_FLOAT64 && field->ncomp == 1) {
    *f = field->data;
    return SV_OK;
  }
  SV_CALL(SV_ALLOC(*owned, (size_t)(m->npoints ? m->npoints : 1), "field values"));
#pragma omp parallel for schedule(static)
  for (int64_t p = 0; p < m->npoints; ++p)
    (*owned)[p] = surface_scalar(field, p, comp);
  *f = *owned;
  return SV_OK;
}

/* The finite range of f over the points. */
void surface_finite_range(const double *f, int64_t n, double *lo, double *hi)
{
  double a = INFINITY, b = -INFINITY;
#pragma omp parallel for schedule(static) reduction(min : a) reduction(max : b)
  for (int64_t p = 0; p < n; ++p) {
    const double v = f[p];
    if (v - v == 0) { /* finite */
      a = v < a ? v : a;
      b = v > b ? v : b;
    }
  }
  *lo = a;
  *hi = b;
}

/* Cell c's corner values' range; 0 when one is not finite. */
int surface_cell_range(const sv_mesh *m, const double *f, int64_t c, double *lo, double *hi)
{
  const int64_t *v = &m->cell_conn[m->cell_offsets[c]];
  const int nv = (int)(m->cell_offsets[c + 1] - m->cell_offsets[c]);
  double a = INFINITY, b = -INFINITY;
  int finite = 1;
  for (int k = 0; k < nv; ++k) {
    const double x = f[v[k]];
    finite &= x - x == 0;
    a = x < a ? x : a;
    b = x > b ? x : b;
  }
  *lo = a;
  *hi = b;
  return finite;
}

/* A cell spans an isovalue: a corner below it and one at or above it, nodes snapped as cells do. */
int surface_spans(double lo, double hi, const double *isos, const double *snap, int niso)
{
  int s = 0;
  for (int k = 0; k < niso; ++k)
    s |= lo < isos[k] - snap[k] && hi >= isos[k] - snap[k];
  return s;
}

/* The cells to contour, found by looking at every cell: marks[c] 1 for each. */
void surface_scan(const sv_mesh *m, const double *f, const double *isos, const double *snap, int niso,
                  uint8_t *marks, int64_t *nonfinite)
{
  const uint8_t *ghosts = sv_mesh_cell_ghosts(m);
  int64_t bad = 0;
#pragma omp parallel for schedule(static) reduction(+ : bad)
  for (int64_t c = 0; c < m->ncells; ++c) {
    marks[c] = 0;
    if (ghosts && (ghosts[c] & (SV_GHOST_DUPLICATE_CELL | SV_GHOST_HIDDEN_CELL)))
      continue; /* a ghost (another piece's) or hidden cell emits nothing */
    double lo, hi;
    if (!surface_cell_range(m, f, c, &lo, &hi)) {
      ++bad;
      continue;
    }
    marks[c] = (uint8_t)surface_spans(lo, hi, isos, snap, niso);
  }
  *nonfinite = bad;
}

/* ---- the interval structure: every cell's range, sorted by its low end ---- */

/* A float's bits as an unsigned integer in the float's order. */
static inline uint32_t float_order(float x)
{
  uint32_t u;
  memcpy(&u, &x, sizeof u);
  return u & 0x80000000u ? ~u : u | 0x80000000u;
}

sv_status sv_intervals_build(const sv_mesh *m, const sv_array *field, int comp, sv_intervals **out)
{
  *out = NULL;
  SV_CHECK(field && field->assoc == SV_POINT_DATA && field->ntuples == m->npoints, SV_ERR_ARG,
           "an interval structure is of a point array");
  SV_CHECK(comp < field->ncomp, SV_ERR_ARG, "'%s' has %d components, not %d", field->name, field->ncomp, comp + 1);
  const double *f;
  double *owned;
  SV_CALL(surface_field_values(m, field, comp, &f, &owned));
  sv_intervals *iv = NULL;
  typedef struct {
    uint32_t key;
    int64_t cell;
  } item;
  item *a = NULL, *b = NULL;
  float *lo = NULL, *hi = NULL;
  const int64_t nc = m->ncells;
  sv_status st = SV_CALLOC(iv, 1, "an interval structure");
  if (st == SV_OK)
    st = SV_ALLOC(lo, (size_t)nc + 1, "cell ranges");
  if (st == SV_OK)
    st = SV_ALLOC(hi, (size_t)nc + 1, "cell ranges");
  if (st == SV_OK)
    st = SV_ALLOC(a, (size_t)nc + 1, "cell ranges");
  if (st == SV_OK)
    st = SV_ALLOC(b, (size_t)nc + 1, "cell ranges");
  if (st != SV_OK) {
    free(iv), free(lo), free(hi), free(a), free(b), free(owned);
    return st;
  }
  const uint8_t *ghosts = sv_mesh_cell_ghosts(m);
  int64_t bad = 0;
#pragma omp parallel for schedule(static) reduction(+ : bad)
  for (int64_t c = 0; c < nc; ++c) {
    double l, h;
    a[c].cell = -1;
    if (ghosts && (ghosts[c] & (SV_GHOST_DUPLICATE_CELL | SV_GHOST_HIDDEN_CELL)))
      continue;
    if (!surface_cell_range(m, f, c, &l, &h)) {
      ++bad;
      continue;
    }
    lo[c] = surface_below(l);
    hi[c] = surface_above(h);
    a[c].key = float_order(lo[c]);
    a[c].cell = c;
  }
  int64_t n = 0; /* the cells with a range, in cell order */
  for (int64_t c = 0; c < nc; ++c)
    if (a[c].cell >= 0)
      a[n++] = a[c];
  /* least significant digit first, 8 bits a pass: stable, so equal lows stay in cell order */
  for (int shift = 0; shift < 32; shift += 8) {
    int64_t count[257] = {0};
    for (int64_t i = 0; i < n; ++i)
      ++count[((a[i].key >> shift) & 255) + 1];
    for (int d = 0; d < 256; ++d)
      count[d + 1] += count[d];
    for (int64_t i = 0; i < n; ++i)
      b[count[(a[i].key >> shift) & 255]++] = a[i];
    item *t = a;
    a = b;
    b = t;
  }
  iv->ncells = nc;
  iv->npoints = m->npoints;
  iv->comp = comp;
  iv->n = n;
  iv->nonfinite = bad;
  surface_finite_range(f, m->npoints, &iv->flo, &iv->fhi);
  st = SV_ALLOC(iv->lo, (size_t)n + 1, "cell ranges");
  if (st == SV_OK)
    st = SV_ALLOC(iv->hi, (size_t)n + 1, "cell ranges");
  if (st == SV_OK)
    st = SV_ALLOC(iv->cell, (size_t)n + 1, "cell ranges");
  for (int64_t i = 0; st == SV_OK && i < n; ++i) {
    iv->cell[i] = a[i].cell;
    iv->lo[i] = lo[a[i].cell];
    iv->hi[i] = hi[a[i].cell];
  }
  free(a), free(b), free(lo), free(hi), free(owned);
  if (st != SV_OK) {
    sv_intervals_destroy(&iv);
    return st;
  }
  *out = iv;
  return SV_OK;
}

void sv_intervals_destroy(sv_intervals **ivp)
{
  sv_intervals *iv = ivp ? *ivp : NULL;
  if (!iv)
    return;
  free(iv->lo);
  free(iv->hi);
  free(iv->cell);
  free(iv);
  *ivp = NULL;
}

size_t sv_intervals_bytes(const sv_intervals *iv)
{
  return iv ? sizeof *iv + (size_t)iv->n * (2 * sizeof(float) + sizeof(int64_t)) : 0;
}

/* The cells to contour from the structure: those whose low end is below a threshold (a prefix,
 * found by bisection) and whose high end is at or above it. */
static void query_cells(const sv_intervals *iv, const double *isos, const double *snap, int niso, uint8_t *marks)
{
  memset(marks, 0, (size_t)iv->ncells);
  for (int k = 0; k < niso; ++k) {
    const double t = isos[k] - snap[k];
    int64_t lo = 0, hi = iv->n; /* the first whose low end is at or above t */
    while (lo < hi) {
      const int64_t mid = lo + (hi - lo) / 2;
      if ((double)iv->lo[mid] < t)
        lo = mid + 1;
      else
        hi = mid;
    }
#pragma omp parallel for schedule(static)
    for (int64_t i = 0; i < lo; ++i)
      if ((double)iv->hi[i] >= t)
        marks[iv->cell[i]] = 1;
  }
}

/* A thread's triangles, in the order of its cells: each corner a vertex shared with other cells
 * (on a mesh edge, a face's diagonal, at a mesh point: an index into shared, numbered over all
 * cells later) or inside its cell (on an edge to the cell's centre: -1 - an index into inner,
 * its own vertex, nothing to look up). */
typedef struct tri_buffer {
  int64_t *corner;
  int *iso;
  int64_t n, cap;
  vkey *shared, *inner;
  recent_key *recent; /* the shared keys met last */
  int64_t ns, scap, ni, icap;
  int64_t left, sampled;
  int failed;
} tri_buffer;

/* Room for more triangles and as many new vertices of each kind. */
static int buffer_room(tri_buffer *b, int64_t more)
{
  int64_t c = b->cap;
  int ok = surface_grow((void **)&b->corner, &c, b->n + more, 3 * sizeof(int64_t));
  if (ok) {
    c = b->cap;
    ok = surface_grow((void **)&b->iso, &c, b->n + more, sizeof(int));
    if (ok)
      b->cap = c;
  }
  return ok && surface_grow((void **)&b->shared, &b->scap, b->ns + 3 * more, sizeof(vkey)) &&
         surface_grow((void **)&b->inner, &b->icap, b->ni + 3 * more, sizeof(vkey));
}

/* A cell's triangles (keys, iso) into b: each key once in the cell, inner or shared. */
static void buffer_cell(tri_buffer *b, const vkey *keys, const int *iso, int64_t n, int64_t npoints)
{
  const int64_t s0 = b->ns, i0 = b->ni;
  for (int64_t t = 0; t < n; ++t) {
    for (int j = 0; j < 3; ++j) {
      const vkey *k = &keys[3 * t + j];
      const int inner = k->a >= npoints || k->b >= npoints; /* on an edge to the centre, or the centre */
      recent_key *r = inner ? NULL : &b->recent[recent_slot(k)];
      if (r && r->index >= 0 && key_eq(&r->key, k)) { /* met in this cell or one just before */
        b->corner[3 * (b->n + t) + j] = r->index;
        continue;
      }
      vkey *list = inner ? b->inner : b->shared;
      const int64_t from = inner ? i0 : s0, to = inner ? b->ni : b->ns;
      int64_t at = to - 1; /* this cell's keys of this kind at this isovalue, newest first */
      while (at >= from && list[at].iso == k->iso && !key_eq(&list[at], k))
        --at;
      if (at >= from && list[at].iso != k->iso)
        at = from - 1;
      if (at < from) {
        at = to;
        list[at] = *k;
        if (inner)
          ++b->ni;
        else
          ++b->ns;
      }
      b->corner[3 * (b->n + t) + j] = inner ? -1 - at : at;
      if (r)
        r->key = *k, r->index = at;
    }
    b->iso[b->n + t] = iso[t];
  }
  b->n += n;
}

/* A key's hash, for the open addressing that numbers the vertices. */
static inline uint64_t key_hash(const vkey *k)
{
  uint64_t h = (uint64_t)k->a * 0x9E3779B97F4A7C15ull ^ ((uint64_t)k->b + 0x632BE59BD9B4E019ull) * 0xC2B2AE3D27D4EB4Full;
  h ^= (uint64_t)(uint32_t)k->iso * 0x165667B19E3779F9ull;
  h ^= h >> 29;
  h *= 0xBF58476D1CE4E5B9ull;
  return h ^ (h >> 32);
}

/* The keys are split by their hash into a fixed number of parts, each numbered by first
 * appearance (a table of its own, a thread a part), the parts one after another: the same
 * numbers on any thread count. */
enum { VERTEX_PARTS = 256 };
sv_status surface_number_vertices(const vkey *keys, int64_t nk, int64_t *tris, vkey **uniq, int64_t *nv)
{
  *uniq = NULL;
  *nv = 0;
  const int T = omp_get_max_threads();
  uint8_t *part = NULL;
  int64_t *order = NULL, *start = NULL, *ustart = NULL;
  vkey *u = NULL;
  sv_status st = SV_ALLOC(part, (size_t)nk + 1, "vertex parts");
  if (st == SV_OK)
    st = SV_ALLOC(order, (size_t)nk + 1, "vertex order");
  if (st == SV_OK)
    st = SV_CALLOC(start, (size_t)(VERTEX_PARTS + 1) * (size_t)(T + 1), "vertex part counts");
  if (st == SV_OK)
    st = SV_CALLOC(ustart, VERTEX_PARTS + 1, "vertex part counts");
  int failed = 0;
  int used = 1;
  if (st == SV_OK) {
#pragma omp parallel reduction(| : failed) if (nk >= SMALL_WORK)
    {
      const int t = omp_get_thread_num(), nt = omp_get_num_threads();
      const int64_t i0 = nk * t / nt, i1 = nk * (t + 1) / nt;
      int64_t *mine = start + (size_t)t * VERTEX_PARTS; /* this thread's count of each part */
      for (int64_t i = i0; i < i1; ++i) {
        part[i] = (uint8_t)(key_hash(&keys[i]) >> 56);
        ++mine[part[i]];
      }
#pragma omp barrier
#pragma omp single
      { /* where each thread's keys of each part go: parts in order, threads in order within */
        used = nt;
        int64_t at = 0;
        for (int q = 0; q < VERTEX_PARTS; ++q)
          for (int k = 0; k < nt; ++k) {
            const int64_t n = start[(size_t)k * VERTEX_PARTS + q];
            start[(size_t)k * VERTEX_PARTS + q] = at;
            at += n;
          }
      }
      for (int64_t i = i0; i < i1; ++i)
        order[mine[part[i]]++] = i;
#pragma omp barrier
      /* each part numbered alone, its keys in their order */
      int64_t *table = NULL;
      size_t tcap = 0;
#pragma omp for schedule(dynamic, 4)
      for (int q = 0; q < VERTEX_PARTS; ++q) {
        const int64_t b0 = q ? start[(size_t)(nt - 1) * VERTEX_PARTS + q - 1] : 0,
                      b1 = start[(size_t)(nt - 1) * VERTEX_PARTS + q];
        size_t cap = 16;
        while (cap < 2 * (size_t)(b1 - b0))
          cap *= 2;
        if (cap > tcap) {
          free(table);
          table = malloc(sizeof *table * cap);
          tcap = table ? cap : 0;
        }
        if (!table) {
          failed = 1;
          continue;
        }
        memset(table, 0xff, sizeof *table * cap);
        /* the part's n-th vertex's first key goes to order[b0 + n], a place already read */
        int64_t n = 0;
        for (int64_t r = b0; r < b1; ++r) {
          const int64_t i = order[r];
          for (size_t h = key_hash(&keys[i]) & (cap - 1);; h = (h + 1) & (cap - 1)) {
            const int64_t j = table[h];
            if (j < 0) {
              order[b0 + n] = i;
              table[h] = n;
              tris[i] = n++;
              break;
            }
            if (key_eq(&keys[order[b0 + j]], &keys[i])) {
              tris[i] = j;
              break;
            }
          }
        }
        ustart[q + 1] = n;
      }
      free(table);
    }
  }
  if (st == SV_OK && failed)
    st = sv_error(SV_ERR_NOMEM, "out of memory for a vertex table");
  int64_t total = 0;
  for (int q = 0; st == SV_OK && q < VERTEX_PARTS; ++q) {
    ustart[q + 1] += ustart[q];
  }
  if (st == SV_OK) {
    total = ustart[VERTEX_PARTS];
    st = SV_ALLOC(u, (size_t)total + 1, "surface vertices");
  }
  if (st == SV_OK) {
    const int64_t *last = start + (size_t)(used - 1) * VERTEX_PARTS; /* each part's end among the keys */
#pragma omp parallel for schedule(dynamic, 4) if (nk >= SMALL_WORK)
    for (int q = 0; q < VERTEX_PARTS; ++q) {
      const int64_t b0 = q ? last[q - 1] : 0;
      for (int64_t j = 0; j < ustart[q + 1] - ustart[q]; ++j)
        u[ustart[q] + j] = keys[order[b0 + j]];
    }
#pragma omp parallel for schedule(static) if (nk >= SMALL_WORK)
    for (int64_t i = 0; i < nk; ++i)
      tris[i] += ustart[part[i]];
  }
  free(part);
  free(order);
  free(start);
  free(ustart);
  if (st != SV_OK) {
    free(u);
    return st;
  }
  *uniq = u;
  *nv = total;
  return SV_OK;
}

sv_status surface_marked(const uint8_t *marks, int64_t ncells, int64_t **out, int64_t *n)
{
  *out = NULL;
  *n = 0;
  const int nthreads = omp_get_max_threads();
  int64_t *cells = NULL, *runs = calloc((size_t)nthreads + 1, sizeof *runs);
  if (!runs || SV_ALLOC(cells, (size_t)ncells + 1, "cells to contour") != SV_OK) {
    free(runs);
    return sv_error(SV_ERR_NOMEM, "out of memory for the cells to contour");
  }
  int used = 1;
#pragma omp parallel
  { /* each thread counts its run, then writes at its place */
    const int t = omp_get_thread_num(), T = omp_get_num_threads();
    const int64_t c0 = ncells * t / T, c1 = ncells * (t + 1) / T;
    int64_t k = 0;
    for (int64_t c = c0; c < c1; ++c)
      k += marks[c] != 0;
    runs[t + 1] = k;
#pragma omp barrier
#pragma omp single
    {
      used = T;
      for (int q = 0; q < T; ++q)
        runs[q + 1] += runs[q];
    }
    int64_t at = runs[t];
    for (int64_t c = c0; c < c1; ++c)
      if (marks[c])
        cells[at++] = c;
  }
  *n = runs[used];
  free(runs);
  *out = cells;
  return SV_OK;
}

/* The isosurfaces of f on cells[0..ncand) (increasing), in cell order. */
sv_status surface_contour(const sv_mesh *m, const double *f, const double *isovalues, const double *snap, int niso,
                          const int64_t *cells, int64_t ncand, const sv_array *color, sv_surface *out)
{
  ctx x = {m, f, isovalues, snap, niso, 0, sv_mesh_cell_ghosts(m)};
  const int nthreads = omp_get_max_threads();
  tri_buffer *buf = calloc((size_t)nthreads, sizeof *buf);
  SV_CHECK(buf, SV_ERR_NOMEM, "out of memory for triangle buffers");
  const int64_t most = (int64_t)niso * 24; /* triangles a cell may give */
  const int64_t visited = ncand;
  int nt_used = nthreads;
  const int64_t stride = (visited + 4095) / 4096; /* at most 4096 cells' handedness */
  /* each thread an equal run of those cells: its triangles in cell order, the runs in thread order */
#pragma omp parallel num_threads(nt_used)
  {
    const int t = omp_get_thread_num(), T = omp_get_num_threads();
    tri_buffer local = buf[t], *b = &local; /* the threads' buffers share cache lines: work on a copy */
    const int64_t i0 = visited * t / T, i1 = visited * (t + 1) / T;
    vkey *scratch = malloc(sizeof *scratch * 3 * (size_t)most);
    int *scratch_iso = malloc(sizeof *scratch_iso * (size_t)most);
    b->recent = malloc(sizeof *b->recent * SV_RECENT_KEYS);
    b->failed = !scratch || !scratch_iso || !b->recent;
    for (int k = 0; b->recent && k < SV_RECENT_KEYS; ++k)
      b->recent[k].index = -1;
    for (int64_t i = i0; i < i1 && !b->failed; ++i) {
      const int64_t c = cells[i];
      if (!buffer_room(b, most)) {
        b->failed = 1;
        break;
      }
      buffer_cell(b, scratch, scratch_iso, cell_triangles(&x, c, scratch, scratch_iso), m->npoints);
      if (i % stride)
        continue; /* which way round the cells are: from up to 4096 of them, evenly spread */
      ++b->sampled;
      const int type = m->cell_types[c];
      const int64_t *v = &m->cell_conn[m->cell_offsets[c]];
      const int nv = (int)(m->cell_offsets[c + 1] - m->cell_offsets[c]);
      double X[8][3];
      for (int k = 0; k < nv; ++k)
        memcpy(X[k], &m->points[3 * v[k]], sizeof X[k]);
      b->left += sv_cell_signed_volume(type, (const double(*)[3])X) < 0;
    }
    free(scratch);
    free(scratch_iso);
    free(b->recent);
    b->recent = NULL;
    buf[t] = local;
  }
  int64_t ntri = 0, left = 0, sampled = 0;
  int failed = 0;
  for (int t = 0; t < nt_used; ++t) {
    ntri += buf[t].n;
    left += buf[t].left;
    sampled += buf[t].sampled;
    failed |= buf[t].failed;
  }
  const int flip = 2 * left > sampled; /* a mesh of left-handed cells (as some writers order them): outward still */
  int64_t ns = 0, ni = 0;
  for (int t = 0; t < nt_used; ++t) {
    ns += buf[t].ns;
    ni += buf[t].ni;
  }
  vkey *shared = NULL, *uniq = NULL;
  int64_t *shared_vertex = NULL, nvs = 0;
  sv_status st = failed ? sv_error(SV_ERR_NOMEM, "out of memory for triangles") : SV_OK;
  if (st == SV_OK)
    st = SV_ALLOC(shared, (size_t)ns + 1, "shared surface vertices");
  if (st == SV_OK)
    st = SV_ALLOC(shared_vertex, (size_t)ns + 1, "shared surface vertices");
  if (st == SV_OK)
    st = SV_ALLOC(out->tri_iso, (size_t)ntri + 1, "triangle isovalues");
  if (st == SV_OK)
    st = SV_ALLOC(out->tris, 3 * (size_t)ntri + 1, "triangles");
  for (int64_t t = 0, at = 0; st == SV_OK && t < nt_used; at += buf[t].ns, ++t)
    if (buf[t].ns) /* a thread without cells has no buffers */
      memcpy(shared + at, buf[t].shared, sizeof *shared * (size_t)buf[t].ns);
  /* the shared vertices numbered over all cells, the inner ones after them in cell order */
  if (st == SV_OK)
    st = surface_number_vertices(shared, ns, shared_vertex, &uniq, &nvs);
  const int64_t nv = nvs + ni;
  if (st == SV_OK) {
    vkey *all = realloc(uniq, sizeof *all * (size_t)(nv + 1));
    st = all ? SV_OK : sv_error(SV_ERR_NOMEM, "out of memory for surface vertices");
    if (all)
      uniq = all;
  }
  if (st == SV_OK) {
    int64_t tri_at = 0, s_at = 0, i_at = nvs;
    for (int t = 0; t < nt_used; ++t) {
      const tri_buffer *b = &buf[t];
      if (b->ni)
        memcpy(uniq + i_at, b->inner, sizeof *uniq * (size_t)b->ni);
      if (b->n)
        memcpy(out->tri_iso + tri_at, b->iso, sizeof(int) * (size_t)b->n);
      for (int64_t q = 0; q < b->n; ++q)
        for (int j = 0; j < 3; ++j) {
          const int64_t c = b->corner[3 * q + j];
          /* turned (corners 1 and 2 swapped) for a mesh of left-handed cells: outward still */
          const int to = flip && j ? 3 - j : j;
          out->tris[3 * (tri_at + q) + to] = c >= 0 ? shared_vertex[s_at + c] : i_at + (-1 - c);
        }
      tri_at += b->n;
      s_at += b->ns;
      i_at += b->ni;
    }
  }
  for (int t = 0; t < nthreads; ++t) {
    free(buf[t].corner);
    free(buf[t].iso);
    free(buf[t].shared);
    free(buf[t].inner);
  }
  free(buf);
  free(shared);
  free(shared_vertex);
  if (st == SV_OK)
    st = surface_alloc_vertices(out, nv, color != NULL, 0);
  if (st == SV_OK) {
#pragma omp parallel for schedule(static)
    for (int64_t i = 0; i < nv; ++i) {
      double t;
      key_place(&x, &uniq[i], &out->xyz[3 * i], &t);
      out->value[i] = isovalues[uniq[i].iso];
      out->edge[2 * i] = uniq[i].a, out->edge[2 * i + 1] = uniq[i].b;
      out->weight[i] = t;
      if (color) { /* the colour field along the same edge (a cell's centre: its corners' mean) */
        double ca = 0, cb = 0;
        for (int e = 0; e < 2; ++e) {
          const int64_t id = e ? uniq[i].b : uniq[i].a;
          double cv = 0;
          if (id < m->npoints) {
            cv = surface_scalar(color, id, -1);
          } else {
            const int64_t c = id - m->npoints, *v = &m->cell_conn[m->cell_offsets[c]];
            const int n = (int)(m->cell_offsets[c + 1] - m->cell_offsets[c]);
            for (int k = 0; k < n; ++k)
              cv += surface_scalar(color, v[k], -1) / n;
          }
          *(e ? &cb : &ca) = cv;
        }
        out->color[i] = ca + t * (cb - ca);
      }
    }
  }
  free(uniq);
  if (st != SV_OK) {
    sv_surface_free(out);
    return st;
  }
  out->nverts = nv;
  out->ntris = ntri;
  out->cells_visited = visited;
  out->cells = sv_own_cells(m);
  st = surface_cancel_sheets(out);
  if (st != SV_OK)
    sv_surface_free(out);
  return st;
}

static sv_status check_request(const sv_mesh *m, const sv_array *field, int comp, const double *isovalues, int niso,
                               const sv_array *color)
{
  SV_CHECK(field && field->assoc == SV_POINT_DATA && field->ntuples == m->npoints, SV_ERR_ARG,
           "an isosurface needs a point array (a cell array: contour its point average)");
  SV_CHECK(comp < field->ncomp, SV_ERR_ARG, "'%s' has %d components, not %d", field->name, field->ncomp, comp + 1);
  SV_CHECK(!color || (color->assoc == SV_POINT_DATA && color->ntuples == m->npoints), SV_ERR_ARG,
           "a surface is coloured by a point array");
  SV_CHECK(niso >= 1 && niso <= 1024, SV_ERR_ARG, "%d isovalues (1 to 1024)", niso);
  for (int k = 0; k < niso; ++k)
    SV_CHECK(isfinite(isovalues[k]), SV_ERR_ARG, "isovalue %d is %g", k + 1, isovalues[k]);
  return SV_OK;
}

/* A few ulps of the values' scale: a node this near an isovalue is at it. */
static void snaps(const double *isovalues, int niso, double flo, double fhi, double *snap)
{
  for (int k = 0; k < niso; ++k)
    snap[k] = 1e-12 * fmax(fabs(isovalues[k]), fhi > flo ? fhi - flo : 0);
}

/* The isosurfaces of field through iv (NULL: every cell looked at). */
static sv_status isosurface_any(const sv_mesh *m, const sv_array *field, int comp, const sv_intervals *iv,
                                const double *isovalues, int niso, const sv_array *color, sv_surface *out)
{
  memset(out, 0, sizeof *out);
  SV_CALL(check_request(m, field, comp, isovalues, niso, color));
  SV_CHECK(!iv || (iv->ncells == m->ncells && iv->npoints == m->npoints && iv->comp == comp), SV_ERR_ARG,
           "the interval structure is of another mesh or component (%lld cells, component %d; this %lld, %d)",
           iv ? (long long)iv->ncells : 0LL, iv ? iv->comp : 0, (long long)m->ncells, comp);
  const double *f;
  double *owned;
  SV_CALL(surface_field_values(m, field, comp, &f, &owned));
  double flo, fhi, snap[1024];
  if (iv)
    flo = iv->flo, fhi = iv->fhi;
  else
    surface_finite_range(f, m->npoints, &flo, &fhi);
  snaps(isovalues, niso, flo, fhi, snap);
  uint8_t *marks = NULL;
  int64_t nonfinite = iv ? iv->nonfinite : 0;
  sv_status st = SV_ALLOC(marks, (size_t)m->ncells + 1, "cell marks");
  if (st == SV_OK) {
    if (iv)
      query_cells(iv, isovalues, snap, niso, marks);
    else
      surface_scan(m, f, isovalues, snap, niso, marks, &nonfinite);
    int64_t *cells = NULL, n = 0;
    st = surface_marked(marks, m->ncells, &cells, &n);
    if (st == SV_OK && iv) { /* the float ranges hold a few more: the scan's own test on those, so the same cells */
      int64_t kept = 0;
      for (int64_t i = 0; i < n; ++i) {
        double lo, hi;
        if (surface_cell_range(m, f, cells[i], &lo, &hi) && surface_spans(lo, hi, isovalues, snap, niso))
          cells[kept++] = cells[i];
      }
      n = kept;
    }
    if (st == SV_OK)
      st = surface_contour(m, f, isovalues, snap, niso, cells, n, color, out);
    free(cells);
  }
  if (st == SV_OK)
    out->cells_nonfinite = nonfinite;
  free(marks);
  free(owned);
  return st;
}

sv_status sv_isosurface_indexed(const sv_mesh *m, const sv_array *field, int comp, const sv_intervals *iv,
                                const double *isovalues, int niso, const sv_array *color, sv_surface *out)
{
  return isosurface_any(m, field, comp, iv, isovalues, niso, color, out);
}

sv_status sv_isosurface(const sv_mesh *m, const sv_array *field, int comp, const double *isovalues, int niso,
                        const sv_array *color, sv_surface *out)
{
  return isosurface_any(m, field, comp, NULL, isovalues, niso, color, out);
}
