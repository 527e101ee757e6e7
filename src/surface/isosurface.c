/* Isosurfaces on the cells by marching tetrahedra (supervox/surface.h). Two passes over the
 * cells: the first counts each cell's triangles, the second writes them at the cell's place, so
 * the triangles come in cell order on any thread count; their corners are keys (an edge and an
 * isovalue, or a point), sorted and made unique into the vertices. */
#include "supervox/surface.h"

#include "core/alloc.h"
#include "surface/surface_impl.h"
#include "supervox/cell.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* A surface vertex before it has an index: on the segment between nodes a < b (point ids, or
 * npoints + c for cell c's centre) at isovalue iso; a == b when it is that node itself. */
typedef struct vkey {
  int64_t a, b;
  int32_t iso, pad;
} vkey;

static int key_cmp(const void *x, const void *y)
{
  const vkey *p = x, *q = y;
  if (p->a != q->a)
    return p->a < q->a ? -1 : 1;
  if (p->b != q->b)
    return p->b < q->b ? -1 : 1;
  return (p->iso > q->iso) - (p->iso < q->iso);
}

static int key_eq(const vkey *p, const vkey *q) { return p->a == q->a && p->b == q->b && p->iso == q->iso; }

typedef struct ctx {
  const sv_mesh *m;
  const double *f;      /* the contoured scalar a point */
  const double *isos;
  const double *snap;   /* an isovalue's: a node this near it is at it (a node's test alone: crack-free) */
  int niso;
  int flip;             /* most cells spanning an isovalue are left-handed: every triangle turned */
  const uint8_t *ghosts;
} ctx;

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
  const int64_t centre = m->npoints + c;
  const int64_t *gid = m->global_point_ids;
  int n = 0;
  for (int f = 0; f < nf; ++f) {
    if (nfn[f] == 3) {
      tets[n][0] = centre, tets[n][1] = v[faces[f][0]], tets[n][2] = v[faces[f][1]], tets[n][3] = v[faces[f][2]];
      ++n;
      continue;
    }
    /* a quadrilateral: split along the diagonal from its smallest (global) point id, as the
     * neighbour across it does */
    int lo = 0;
    for (int k = 1; k < 4; ++k) {
      const int64_t a = gid ? gid[v[faces[f][k]]] : v[faces[f][k]], b = gid ? gid[v[faces[f][lo]]] : v[faces[f][lo]];
      if (a < b)
        lo = k;
    }
    const int d = lo & 1; /* diagonal 0-2 or 1-3 */
    const int64_t q[4] = {v[faces[f][d]], v[faces[f][d + 1]], v[faces[f][(d + 2) & 3]], v[faces[f][(d + 3) & 3]]};
    tets[n][0] = centre, tets[n][1] = q[0], tets[n][2] = q[1], tets[n][3] = q[2];
    ++n;
    tets[n][0] = centre, tets[n][1] = q[0], tets[n][2] = q[2], tets[n][3] = q[3];
    ++n;
  }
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
  int64_t n = 0;
  for (int k = 0; k < x->niso; ++k) {
    const double iso = x->isos[k];
    for (int t = 0; t < nt; ++t) {
      const int64_t *q = tets[t];
      double f[4];
      int nin = 0;
      for (int j = 0; j < 4; ++j) {
        f[j] = node_value(x, q[j]);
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
static sv_status cancel_sheets(sv_surface *s)
{
  if (s->ntris == 0)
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
static double scalar_of(const sv_array *a, int64_t i, int comp)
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

sv_status sv_isosurface(const sv_mesh *m, const sv_array *field, int comp, const double *isovalues, int niso,
                        const sv_array *color, sv_surface *out)
{
  memset(out, 0, sizeof *out);
  SV_CHECK(field && field->assoc == SV_POINT_DATA && field->ntuples == m->npoints, SV_ERR_ARG,
           "an isosurface needs a point array (a cell array: contour its point average)");
  SV_CHECK(comp < field->ncomp, SV_ERR_ARG, "'%s' has %d components, not %d", field->name, field->ncomp, comp + 1);
  SV_CHECK(!color || (color->assoc == SV_POINT_DATA && color->ntuples == m->npoints), SV_ERR_ARG,
           "a surface is coloured by a point array");
  SV_CHECK(niso >= 1 && niso <= 1024, SV_ERR_ARG, "%d isovalues (1 to 1024)", niso);
  for (int k = 0; k < niso; ++k)
    SV_CHECK(isfinite(isovalues[k]), SV_ERR_ARG, "isovalue %d is %g", k + 1, isovalues[k]);
  double *f = NULL;
  int64_t *count = NULL;
  uint8_t *use = NULL; /* a cell: 0 skipped, 1 nonfinite, 2 spans an isovalue */
  SV_CALL(SV_ALLOC(f, (size_t)(m->npoints ? m->npoints : 1), "field values"));
  sv_status st = SV_ALLOC(count, (size_t)m->ncells + 1, "triangle counts");
  if (st == SV_OK)
    st = SV_CALLOC(use, (size_t)m->ncells + 1, "cell marks");
  if (st != SV_OK) {
    free(f);
    free(count);
    return st;
  }
#pragma omp parallel for schedule(static)
  for (int64_t p = 0; p < m->npoints; ++p)
    f[p] = scalar_of(field, p, comp);
  double flo = INFINITY, fhi = -INFINITY, snap[1024];
  for (int64_t p = 0; p < m->npoints; ++p)
    if (isfinite(f[p])) {
      flo = fmin(flo, f[p]);
      fhi = fmax(fhi, f[p]);
    }
  for (int k = 0; k < niso; ++k) /* a few ulps of the values' scale */
    snap[k] = 1e-12 * fmax(fabs(isovalues[k]), fhi > flo ? fhi - flo : 0);
  ctx x = {m, f, isovalues, snap, niso, 0, sv_mesh_cell_ghosts(m)};
  int64_t visited = 0, nonfinite = 0, left = 0;
  /* pass 1: which cells span an isovalue, and how many triangles each gives */
#pragma omp parallel for schedule(dynamic, 256) reduction(+ : visited, nonfinite, left)
  for (int64_t c = 0; c < m->ncells; ++c) {
    count[c] = 0;
    if (x.ghosts && (x.ghosts[c] & (SV_GHOST_DUPLICATE_CELL | SV_GHOST_HIDDEN_CELL)))
      continue; /* a ghost (another piece's) or hidden cell emits nothing */
    const int64_t *v = &m->cell_conn[m->cell_offsets[c]];
    const int nv = (int)(m->cell_offsets[c + 1] - m->cell_offsets[c]);
    double lo = INFINITY, hi = -INFINITY;
    int finite = 1;
    for (int k = 0; k < nv; ++k) {
      finite &= isfinite(f[v[k]]);
      lo = fmin(lo, f[v[k]]);
      hi = fmax(hi, f[v[k]]);
    }
    if (!finite) {
      use[c] = 1;
      ++nonfinite;
      continue;
    }
    int spans = 0; /* a corner below the isovalue and one at or above it, nodes snapped as the cells do */
    for (int k = 0; k < niso; ++k)
      spans |= lo < isovalues[k] - snap[k] && hi >= isovalues[k] - snap[k];
    if (!spans)
      continue;
    use[c] = 2;
    ++visited;
    count[c] = cell_triangles(&x, c, NULL, NULL);
    const int type = m->cell_types[c];
    double X[8][3];
    for (int k = 0; k < nv; ++k)
      memcpy(X[k], &m->points[3 * v[k]], sizeof X[k]);
    left += sv_cell_signed_volume(type, (const double(*)[3])X) < 0;
  }
  x.flip = 2 * left > visited; /* a mesh of left-handed cells (as some writers order them): outward still */
  int64_t ntri = 0;
  for (int64_t c = 0; c < m->ncells; ++c) {
    const int64_t n = count[c];
    count[c] = ntri;
    ntri += n;
  }
  count[m->ncells] = ntri;
  vkey *keys = NULL;
  st = SV_ALLOC(keys, 3 * (size_t)ntri + 1, "surface corners");
  if (st == SV_OK)
    st = SV_ALLOC(out->tri_iso, (size_t)ntri + 1, "triangle isovalues");
  if (st == SV_OK) { /* pass 2: each cell's triangles at its place */
#pragma omp parallel for schedule(dynamic, 256)
    for (int64_t c = 0; c < m->ncells; ++c)
      if (use[c] == 2)
        cell_triangles(&x, c, keys + 3 * count[c], out->tri_iso + count[c]);
  }
  /* the vertices: the distinct keys, in key order */
  vkey *uniq = NULL;
  int64_t nv = 0;
  if (st == SV_OK)
    st = SV_ALLOC(uniq, 3 * (size_t)ntri + 1, "surface vertices");
  if (st == SV_OK) {
    memcpy(uniq, keys, sizeof *keys * 3 * (size_t)ntri);
    qsort(uniq, 3 * (size_t)ntri, sizeof *uniq, key_cmp);
    for (int64_t i = 0; i < 3 * ntri; ++i)
      if (nv == 0 || !key_eq(&uniq[nv - 1], &uniq[i]))
        uniq[nv++] = uniq[i];
  }
  if (st == SV_OK)
    st = SV_ALLOC(out->tris, 3 * (size_t)ntri + 1, "triangles");
  if (st == SV_OK)
    st = SV_ALLOC(out->xyz, 3 * (size_t)nv + 1, "vertex positions");
  if (st == SV_OK)
    st = SV_ALLOC(out->value, (size_t)nv + 1, "vertex values");
  if (st == SV_OK && color)
    st = SV_ALLOC(out->color, (size_t)nv + 1, "vertex colours");
  if (st == SV_OK)
    st = SV_ALLOC(out->edge, 2 * (size_t)nv + 1, "vertex edges");
  if (st == SV_OK)
    st = SV_ALLOC(out->weight, (size_t)nv + 1, "vertex weights");
  if (st == SV_OK) {
#pragma omp parallel for schedule(static)
    for (int64_t i = 0; i < 3 * ntri; ++i) {
      const vkey *hit = bsearch(&keys[i], uniq, (size_t)nv, sizeof *uniq, key_cmp);
      out->tris[i] = hit - uniq;
    }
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
            cv = scalar_of(color, id, -1);
          } else {
            const int64_t c = id - m->npoints, *v = &m->cell_conn[m->cell_offsets[c]];
            const int n = (int)(m->cell_offsets[c + 1] - m->cell_offsets[c]);
            for (int k = 0; k < n; ++k)
              cv += scalar_of(color, v[k], -1) / n;
          }
          *(e ? &cb : &ca) = cv;
        }
        out->color[i] = ca + t * (cb - ca);
      }
    }
  }
  free(keys);
  free(uniq);
  free(use);
  free(count);
  free(f);
  if (st != SV_OK) {
    sv_surface_free(out);
    return st;
  }
  out->nverts = nv;
  out->ntris = ntri;
  out->cells_visited = visited;
  out->cells_nonfinite = nonfinite;
  out->cells = m->ncells;
  st = cancel_sheets(out);
  if (st != SV_OK)
    sv_surface_free(out);
  return st;
}
