/* A slice cut straight through the cells: in each cell the polygon of the points where its
 * edges cross the shape (no tetrahedra), linked face by face, fanned into triangles. Each thread
 * an equal run of the cells into its own buffer, so the triangles come in cell order on any
 * thread count; their corners are keys (an edge, or a point on the slice), numbered into the
 * vertices as isosurfaces number theirs. */
#include "core/alloc.h"
#include "surface/slice_impl.h"
#include "surface/surface_impl.h"
#include "supervox/cell.h"

#include <math.h>
#include <omp.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

enum { MOST_TRIS = 12, SLOTS = 64 }; /* a cell's triangles at most; its edges as (a, b) slots a * 8 + b */
typedef struct slice_cases slice_cases;

/* A cell's polygons as triangles of its own keys: keys[0..nkeys), tri[0..n) indices into them. */
typedef struct cell_cut {
  vkey keys[MOST_TRIS + 2];
  int nkeys;
  int tri[MOST_TRIS][3];
  int n;
} cell_cut;

/* The slice's function at a point, snapped to 0 within snap (that point is on the slice). */
static inline double value_at(const slice_shape *s, const double *x, double snap)
{
  const double f = slice_value(s, x);
  return fabs(f) <= snap ? 0 : f;
}

/* Node order by global id (a piece's own ids elsewhere): the same choice in every piece. */
static inline int64_t gid_of(const sv_mesh *m, int64_t p) { return m->global_point_ids ? m->global_point_ids[p] : p; }

static int key_before(const sv_mesh *m, const vkey *p, const vkey *q)
{
  int64_t pa = gid_of(m, p->a), pb = gid_of(m, p->b), qa = gid_of(m, q->a), qb = gid_of(m, q->b);
  if (pa > pb) {
    const int64_t t = pa;
    pa = pb, pb = t;
  }
  if (qa > qb) {
    const int64_t t = qa;
    qa = qb, qb = t;
  }
  return pa != qa ? pa < qa : pb < qb;
}

/* The key of the crossing on the cell's edge (i inside, o outside): that edge's, or o itself when
 * it is on the slice. */
static vkey crossing_key(const int64_t *v, int i, int o, const double *f)
{
  vkey k = {0, 0, 0, 0};
  if (f[o] == 0)
    k.a = k.b = v[o];
  else
    k.a = v[i] < v[o] ? v[i] : v[o], k.b = v[i] < v[o] ? v[o] : v[i];
  return k;
}

/* One directed loop of the cell's keys (indices): repeats in a row dropped, fanned from its first
 * key (every piece holding the cell walks it alike), or, when all its keys are points on the
 * slice (a face there, which two cells may give), from the one of smallest global id, so both
 * give the same triangles and cancel. */
static void emit_loop(const sv_mesh *m, const int *loop, int n, cell_cut *cut)
{
  const vkey *K = cut->keys;
  int q[MOST_TRIS + 2], k = 0;
  for (int j = 0; j < n; ++j)
    if (!k || !key_eq(&K[q[k - 1]], &K[loop[j]]))
      q[k++] = loop[j];
  while (k > 1 && key_eq(&K[q[k - 1]], &K[q[0]]))
    --k;
  if (k < 3)
    return;
  int first = 0, at_nodes = 1;
  for (int j = 0; j < k && at_nodes; ++j)
    at_nodes = K[q[j]].a == K[q[j]].b;
  for (int j = 1; at_nodes && j < k; ++j) /* only a face on the slice can come from two cells */
    if (key_before(m, &K[q[j]], &K[q[first]]))
      first = j;
  const int a = q[first];
  for (int j = 1; j + 1 < k && cut->n < MOST_TRIS; ++j) {
    const int jb = first + j < k ? first + j : first + j - k, jc = jb + 1 < k ? jb + 1 : 0;
    const int b = q[jb], c = q[jc];
    if (key_eq(&K[b], &K[c]) || key_eq(&K[a], &K[b]) || key_eq(&K[a], &K[c]))
      continue; /* a key met twice in the loop (a collapsed cell): no sliver */
    cut->tri[cut->n][0] = a, cut->tri[cut->n][1] = b, cut->tri[cut->n][2] = c;
    ++cut->n;
  }
}

/* The loops of a cell cut with inside corners in (bit k: corner k has f < 0): on each face,
 * traversed outward, a crossing from outside to inside leads to the next crossing from inside to
 * outside; those links close into loops around the cell, turned so that in a right-handed cell
 * their normal points out of the inside (along the gradient). A quadrilateral crossed four times
 * pairs its crossings by the sign at its centre (f's four values summed in increasing order, the
 * same from both cells; f NULL: none is, and *ambiguous says so). Edges are slots a * 8 + b
 * (a < b); the loops go one after another into slot[] (lengths in len[]), each from its smallest
 * slot. Returns the number of loops. */
typedef struct cut_loops {
  signed char slot[MOST_TRIS + 2], len[MOST_TRIS / 3 + 2];
  int nloops, total;
} cut_loops;

static int walk_faces(int type, unsigned in, const double *f, cut_loops *out, int *ambiguous)
{
  const int (*faces)[4];
  const int *nfn;
  const int nf = sv_cell_faces(type, &faces, &nfn);
  signed char next[SLOTS];
  uint64_t linked = 0;
  *ambiguous = 0;
#define IN(k) ((in >> (k)) & 1u)
#define SLOT(a, b) ((a) < (b) ? (a) * 8 + (b) : (b) * 8 + (a))
#define LINK(from, to) (next[from] = (signed char)(to), linked |= 1ull << (from))
  for (int fi = 0; fi < nf; ++fi) {
    const int *q = faces[fi], k = nfn[fi];
    int enter[2], leave[2], ne = 0, nl = 0;
    for (int j = 0; j < k; ++j) {
      const int a = q[j], b = q[j + 1 < k ? j + 1 : 0];
      if (IN(a) == IN(b))
        continue;
      if (IN(b))
        enter[ne++] = SLOT(a, b);
      else
        leave[nl++] = SLOT(a, b);
    }
    if (ne == 1) {
      LINK(enter[0], leave[0]);
    } else if (ne == 2) { /* corners in, out, in, out: the centre decides which pair is cut off */
      *ambiguous = 1;
      if (!f)
        continue;
      double w[4] = {f[q[0]], f[q[1]], f[q[2]], f[q[3]]};
      for (int a = 1; a < 4; ++a)
        for (int b = a; b > 0 && w[b] < w[b - 1]; --b) {
          const double t = w[b];
          w[b] = w[b - 1], w[b - 1] = t;
        }
      const unsigned centre_in = ((w[0] + w[1]) + w[2]) + w[3] < 0;
      for (int j = 0; j < 4; ++j) {
        const int p = q[(j + 3) % 4], o = q[j], n = q[(j + 1) % 4];
        if (IN(o) == centre_in)
          continue;
        if (IN(o)) /* an inside corner cut off: in across (p, o), out across (o, n) */
          LINK(SLOT(p, o), SLOT(o, n));
        else
          LINK(SLOT(o, n), SLOT(p, o));
      }
    }
  }
#undef LINK
#undef SLOT
#undef IN
  out->nloops = out->total = 0;
  for (uint64_t todo = linked; todo && out->nloops < MOST_TRIS / 3 + 2;) {
    int n = 0;
    for (int e = __builtin_ctzll(todo); out->total < MOST_TRIS + 2 && ((todo >> e) & 1); e = next[e]) {
      todo &= ~(1ull << e);
      out->slot[out->total++] = (signed char)e;
      ++n;
    }
    out->len[out->nloops++] = (signed char)n;
  }
  return out->nloops;
}

/* Every cell type's loops for every set of inside corners, walked once:
 * those with a quadrilateral crossed four times are walked again for each cell, with its values. */
struct slice_cases {
  cut_loops loops[4][256];
  unsigned char ambiguous[4][256];
};

static int type_index(int type)
{
  return type == SV_TETRA ? 0 : type == SV_PYRAMID ? 1 : type == SV_WEDGE ? 2 : 3;
}

static void build_cases(slice_cases *t)
{
  static const int types[4] = {SV_TETRA, SV_PYRAMID, SV_WEDGE, SV_HEXAHEDRON};
  for (int k = 0; k < 4; ++k) {
    const int nv = sv_cell_nodes(types[k]);
    for (unsigned in = 1; in + 1 < 1u << nv; ++in) {
      int ambiguous;
      walk_faces(types[k], in, NULL, &t->loops[k][in], &ambiguous);
      t->ambiguous[k][in] = (unsigned char)ambiguous;
    }
  }
}

/* The table, built by the first slice (any thread; read-only after). */
static const slice_cases *the_cases(void)
{
  static slice_cases table;
  static atomic_int built;
  if (!atomic_load_explicit(&built, memory_order_acquire)) {
#pragma omp critical(sv_slice_cases)
    if (!atomic_load_explicit(&built, memory_order_relaxed)) {
      build_cases(&table);
      atomic_store_explicit(&built, 1, memory_order_release);
    }
  }
  return &table;
}

/* Cell c's cut: 0 when its corners do not span the slice; its loops from the table (or walked with
 * its values), their crossings as keys, fanned. */
static int cut_cell(const sv_mesh *m, const slice_shape *s, double snap, const slice_cases *cases, int64_t c,
                    cell_cut *cut)
{
  const int64_t *v = &m->cell_conn[m->cell_offsets[c]];
  const int nv = (int)(m->cell_offsets[c + 1] - m->cell_offsets[c]);
  double f[SV_CELL_MAX_NODES];
  unsigned in = 0;
  for (int k = 0; k < nv; ++k) {
    f[k] = value_at(s, &m->points[3 * v[k]], snap);
    if (!(f[k] - f[k] == 0))
      return 0; /* a point not finite: nothing there */
    in |= (unsigned)(f[k] < 0) << k;
  }
  if (!in || in == (1u << nv) - 1)
    return 0;
  const int ti = type_index(m->cell_types[c]);
  const cut_loops *l = &cases->loops[ti][in];
  cut_loops walked;
  if (cases->ambiguous[ti][in]) {
    int ambiguous;
    walk_faces(m->cell_types[c], in, f, &walked, &ambiguous);
    l = &walked;
  }
  /* each crossing a key of its own (a crossing edge is in one loop once), but a point on the
   * slice one key however many edges reach it; keys alike in a collapsed cell are told by value */
  cut->nkeys = cut->n = 0;
  int node_key[SV_CELL_MAX_NODES];
  unsigned nodes = 0;
  for (int q = 0, at = 0; q < l->nloops; at += l->len[q++]) {
    int loop[MOST_TRIS + 2];
    for (int j = 0; j < l->len[q]; ++j) {
      const int e = l->slot[at + j], i = (in >> (e / 8)) & 1u ? e / 8 : e % 8, o = e / 8 + e % 8 - i;
      if (f[o] == 0 && ((nodes >> o) & 1u)) {
        loop[j] = node_key[o];
        continue;
      }
      if (f[o] == 0)
        nodes |= 1u << o, node_key[o] = cut->nkeys;
      cut->keys[cut->nkeys] = crossing_key(v, i, o, f);
      loop[j] = cut->nkeys++;
    }
    emit_loop(m, loop, l->len[q], cut);
  }
  return 1;
}

/* A thread's triangles: corners index its keys, repeats found through its recent keys. */
typedef struct cut_buffer {
  int64_t *corner;
  vkey *keys;
  recent_key *recent;
  int64_t n, cap, nk, kcap;
  int64_t spanned;
  int failed;
} cut_buffer;

static int buffer_cut(cut_buffer *b, const cell_cut *cut)
{
  int64_t tc = b->cap;
  if (!surface_grow((void **)&b->corner, &tc, b->n + cut->n, 3 * sizeof(int64_t)) ||
      !surface_grow((void **)&b->keys, &b->kcap, b->nk + cut->nkeys, sizeof(vkey)))
    return 0;
  b->cap = tc;
  int64_t at[MOST_TRIS + 2];
  for (int j = 0; j < cut->nkeys; ++j) {
    recent_key *r = &b->recent[recent_slot(&cut->keys[j])];
    if (r->index < 0 || !key_eq(&r->key, &cut->keys[j])) {
      r->key = cut->keys[j];
      r->index = b->nk;
      b->keys[b->nk++] = cut->keys[j];
    }
    at[j] = r->index;
  }
  for (int t = 0; t < cut->n; ++t)
    for (int j = 0; j < 3; ++j)
      b->corner[3 * (b->n + t) + j] = at[cut->tri[t][j]];
  b->n += cut->n;
  return 1;
}

/* Where key e lies (on its edge from the end of the smaller global id: the same digits in every
 * piece holding the edge), the weight of its node b, its normal and colour. */
static void place(const sv_mesh *m, const slice_shape *s, double snap, const vkey *e, const sv_array *color,
                  sv_surface *out, int64_t i)
{
  double *p = &out->xyz[3 * i];
  double t = 0;
  if (e->a == e->b) {
    memcpy(p, &m->points[3 * e->a], 3 * sizeof *p);
  } else {
    const int swap = gid_of(m, e->b) < gid_of(m, e->a);
    const int64_t u = swap ? e->b : e->a, w = swap ? e->a : e->b;
    const double *pu = &m->points[3 * u], *pw = &m->points[3 * w];
    const double fu = value_at(s, pu, snap), fw = value_at(s, pw, snap), r = fu / (fu - fw);
    for (int j = 0; j < 3; ++j)
      p[j] = pu[j] + r * (pw[j] - pu[j]);
    t = swap ? 1 - r : r;
  }
  out->value[i] = 0;
  out->edge[2 * i] = e->a, out->edge[2 * i + 1] = e->b;
  out->weight[i] = t;
  slice_normal(s, p, &out->normal[3 * i]);
  if (color) {
    const double ca = surface_scalar(color, e->a, -1), cb = surface_scalar(color, e->b, -1);
    out->color[i] = ca + t * (cb - ca);
  }
}

/* The thread's run of cells cut into its buffer. */
static void cut_run(const sv_mesh *m, const slice_shape *s, double snap, const slice_cases *cases,
                    const int64_t *cells, int64_t i0, int64_t i1, cut_buffer *mine)
{
  cut_buffer local = *mine, *b = &local; /* the threads' buffers share cache lines: work on a copy */
  cell_cut cut;
  /* room for what a run usually gives (a cell its bins pass by: about 1.2 triangles, 2 keys),
   * so the buffers seldom move */
  int64_t tc = b->cap;
  b->recent = malloc(sizeof *b->recent * SV_RECENT_KEYS);
  b->failed = !b->recent || !surface_grow((void **)&b->corner, &tc, 1024 + 3 * (i1 - i0) / 2, 3 * sizeof(int64_t));
  b->failed |= !surface_grow((void **)&b->keys, &b->kcap, 1024 + 2 * (i1 - i0), sizeof(vkey));
  b->cap = tc;
  for (int k = 0; b->recent && k < SV_RECENT_KEYS; ++k)
    b->recent[k].index = -1;
  for (int64_t i = i0; i < i1 && !b->failed; ++i) {
    const int64_t c = cells[i];
    /* the cells ahead fetched in stages (offsets, corners, points): their reads overlap */
    if (i + 24 < i1)
      __builtin_prefetch(&m->cell_offsets[cells[i + 24]]);
    if (i + 12 < i1)
      __builtin_prefetch(&m->cell_conn[m->cell_offsets[cells[i + 12]]]);
    if (i + 6 < i1) {
      const int64_t d = cells[i + 6], *v = &m->cell_conn[m->cell_offsets[d]];
      for (int64_t k = 0; k < m->cell_offsets[d + 1] - m->cell_offsets[d]; ++k)
        __builtin_prefetch(&m->points[3 * v[k]]);
    }
    if (!cut_cell(m, s, snap, cases, c, &cut))
      continue;
    ++b->spanned;
    b->failed = !buffer_cut(b, &cut);
  }
  *mine = local;
}

/* A mesh of left-handed cells (as some writers order them) turns every loop the other way: if
 * most of up to 4096 triangles, evenly spread, face against the gradient, all are turned. */
static void turn_along_gradient(sv_surface *out)
{
  const int64_t stride = out->ntris / 4096 + 1;
  int64_t against = 0, sampled = 0;
  for (int64_t t = 0; t < out->ntris; t += stride) {
    const int64_t *v = &out->tris[3 * t];
    const double *a = &out->xyz[3 * v[0]], *b = &out->xyz[3 * v[1]], *c = &out->xyz[3 * v[2]], *n = &out->normal[3 * v[0]];
    const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    const double x[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
    const double d = x[0] * n[0] + x[1] * n[1] + x[2] * n[2];
    against += d < 0, sampled += d != 0;
  }
  if (2 * against <= sampled)
    return;
#pragma omp parallel for schedule(static)
  for (int64_t t = 0; t < out->ntris; ++t) {
    const int64_t k = out->tris[3 * t + 1];
    out->tris[3 * t + 1] = out->tris[3 * t + 2], out->tris[3 * t + 2] = k;
  }
}

/* The buffers' triangles joined in thread order, their keys numbered into vertices and placed. */
static sv_status join(const sv_mesh *m, const slice_shape *s, double snap, cut_buffer *buf, int nt,
                      const sv_array *color, sv_surface *out)
{
  int64_t ntri = 0, nk = 0;
  for (int t = 0; t < nt; ++t) {
    ntri += buf[t].n, nk += buf[t].nk;
    out->cells_visited += buf[t].spanned;
  }
  vkey *keys = NULL, *uniq = NULL;
  int64_t *vertex = NULL, nv = 0;
  sv_status st = SV_ALLOC(keys, (size_t)nk + 1, "slice vertices");
  if (st == SV_OK)
    st = SV_ALLOC(vertex, (size_t)nk + 1, "slice vertices");
  if (st == SV_OK)
    st = SV_ALLOC(out->tris, 3 * (size_t)ntri + 1, "triangles");
  if (st == SV_OK)
    st = SV_CALLOC(out->tri_iso, (size_t)ntri + 1, "triangle isovalues");
  int64_t *tri_at = calloc(2 * ((size_t)nt + 1), sizeof *tri_at), *key_at = tri_at + nt + 1;
  if (st == SV_OK && !tri_at)
    st = sv_error(SV_ERR_NOMEM, "out of memory for a slice's offsets");
  for (int t = 0; tri_at && t < nt; ++t)
    tri_at[t + 1] = tri_at[t] + buf[t].n, key_at[t + 1] = key_at[t] + buf[t].nk;
  if (st == SV_OK) {
#pragma omp parallel for schedule(static, 1)
    for (int t = 0; t < nt; ++t)
      if (buf[t].nk)
        memcpy(keys + key_at[t], buf[t].keys, sizeof *keys * (size_t)buf[t].nk);
    st = surface_number_vertices(keys, nk, vertex, &uniq, &nv);
  }
  if (st == SV_OK) {
#pragma omp parallel for schedule(static, 1)
    for (int t = 0; t < nt; ++t)
      for (int64_t q = 0; q < buf[t].n; ++q)
        for (int j = 0; j < 3; ++j)
          out->tris[3 * (tri_at[t] + q) + j] = vertex[key_at[t] + buf[t].corner[3 * q + j]];
  }
  free(tri_at);
  free(keys);
  free(vertex);
  if (st == SV_OK)
    st = surface_alloc_vertices(out, nv, color != NULL, 1);
  if (st == SV_OK) {
#pragma omp parallel for schedule(static)
    for (int64_t i = 0; i < nv; ++i)
      place(m, s, snap, &uniq[i], color, out, i);
    out->nverts = nv;
    out->ntris = ntri;
    turn_along_gradient(out);
  }
  free(uniq);
  return st;
}

sv_status slice_cut(const sv_mesh *m, const slice_shape *s, double snap, const int64_t *cells, int64_t n,
                    const sv_array *color, sv_surface *out)
{
  const int nthreads = omp_get_max_threads();
  cut_buffer *buf = calloc((size_t)nthreads, sizeof *buf);
  SV_CHECK(buf, SV_ERR_NOMEM, "out of memory for slice buffers");
  const slice_cases *cases = the_cases();
  int used = 1;
#pragma omp parallel
  {
    const int t = omp_get_thread_num(), T = omp_get_num_threads();
#pragma omp single
    used = T;
    cut_run(m, s, snap, cases, cells, n * t / T, n * (t + 1) / T, &buf[t]);
  }
  int failed = 0;
  for (int t = 0; t < used; ++t)
    failed |= buf[t].failed;
  sv_status st = failed ? sv_error(SV_ERR_NOMEM, "out of memory for a slice's triangles") : SV_OK;
  if (st == SV_OK)
    st = join(m, s, snap, buf, used, color, out);
  for (int t = 0; t < nthreads; ++t) {
    free(buf[t].corner);
    free(buf[t].keys);
    free(buf[t].recent);
  }
  free(buf);
  if (st == SV_OK)
    st = surface_cancel_sheets(out);
  if (st != SV_OK)
    sv_surface_free(out);
  else
    out->cells = sv_own_cells(m);
  return st;
}
