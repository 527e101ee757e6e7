/* Supervoxel layouts: automatic (one global lattice cut into blocks) or user boxes. */
#include "supervox/layout.h"

#include "core/alloc.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { MAX_SAMPLES_PER_AXIS = 65536, MAX_SUPERVOXELS = 1 << 20 };

void sv_layout_options_init(sv_layout_options *o)
{
  memset(o, 0, sizeof *o);
  /* counts 0: automatic (SV_LAYOUT_AUTO_SIDE samples a side) */
  o->resolution[0] = o->resolution[1] = o->resolution[2] = 128;
}

const sv_layout *sv_layout_retain(const sv_layout *l)
{
  if (l) /* the count is not part of the layout's value: a const layout may be retained */
    __atomic_fetch_add(&((sv_layout *)l)->refs_, 1, __ATOMIC_RELAXED);
  return l;
}

void sv_layout_release(const sv_layout *l)
{
  sv_layout *m = (sv_layout *)l;
  if (m && __atomic_sub_fetch(&m->refs_, 1, __ATOMIC_ACQ_REL) == 0) {
    free(m->sv);
    free(m);
  }
}

void sv_layout_destroy(sv_layout **lp)
{
  if (!lp || !*lp)
    return;
  sv_layout_release(*lp);
  *lp = NULL;
}

void sv_supervoxel_sample(const sv_supervoxel *s, int64_t i, int64_t j, int64_t k, double x[3])
{
  const int64_t ijk[3] = {i, j, k};
  for (int d = 0; d < 3; ++d)
    x[d] = s->origin[d] + (double)(s->offset[d] + ijk[d]) * s->spacing[d];
}

static void finish_box(sv_supervoxel *s)
{
  for (int d = 0; d < 3; ++d) {
    s->lo[d] = s->origin[d] + (double)s->offset[d] * s->spacing[d];
    s->hi[d] = s->origin[d] + (double)(s->offset[d] + s->dims[d] - 1) * s->spacing[d];
  }
}

static void layout_bounds(sv_layout *l)
{
  for (int d = 0; d < 3; ++d) {
    l->bounds[2 * d] = INFINITY;
    l->bounds[2 * d + 1] = -INFINITY;
  }
  for (int i = 0; i < l->n; ++i)
    for (int d = 0; d < 3; ++d) {
      l->bounds[2 * d] = fmin(l->bounds[2 * d], l->sv[i].lo[d]);
      l->bounds[2 * d + 1] = fmax(l->bounds[2 * d + 1], l->sv[i].hi[d]);
    }
}

static sv_status check_box(const double b[6], const char *what)
{
  for (int d = 0; d < 3; ++d) {
    SV_CHECK(isfinite(b[2 * d]) && isfinite(b[2 * d + 1]), SV_ERR_ARG, "%s has a non-finite bound", what);
    SV_CHECK(b[2 * d] < b[2 * d + 1], SV_ERR_ARG, "%s is empty along %c: [%g, %g]", what, "xyz"[d], b[2 * d],
             b[2 * d + 1]);
  }
  return SV_OK;
}

/* A layout with room for n supervoxels (zeroed). */
static sv_status layout_alloc(int64_t n, sv_layout **out)
{
  sv_layout *l;
  SV_CALL(SV_CALLOC(l, 1, "a layout"));
  const sv_status st = SV_CALLOC(l->sv, (size_t)n, "supervoxels");
  if (st != SV_OK) {
    free(l);
    return st;
  }
  l->n = (int)n;
  l->refs_ = 1;
  *out = l;
  return SV_OK;
}

sv_status sv_layout_create(const double bounds[6], const sv_layout_options *o, sv_layout **out)
{
  *out = NULL;
  double b[6];
  memcpy(b, bounds, sizeof b);
  SV_CALL(check_box(b, "the data's bounding box"));
  if (o->has_clip) {
    SV_CALL(check_box(o->clip, "the clip window"));
    for (int d = 0; d < 3; ++d) {
      b[2 * d] = fmax(b[2 * d], o->clip[2 * d]);
      b[2 * d + 1] = fmin(b[2 * d + 1], o->clip[2 * d + 1]);
    }
    SV_CHECK(b[0] < b[1] && b[2] < b[3] && b[4] < b[5], SV_ERR_ARG,
             "the clip window [%g, %g] x [%g, %g] x [%g, %g] does not meet the data", o->clip[0], o->clip[1],
             o->clip[2], o->clip[3], o->clip[4], o->clip[5]);
  }
  SV_CHECK(o->voxel_size >= 0 && isfinite(o->voxel_size), SV_ERR_ARG, "voxel size %g must be positive", o->voxel_size);
  int64_t N[3];
  int counts[3];
  for (int d = 0; d < 3; ++d) {
    const double extent = b[2 * d + 1] - b[2 * d];
    if (o->voxel_size > 0) {
      const double n = ceil(extent / o->voxel_size) + 1.0;
      SV_CHECK(n <= MAX_SAMPLES_PER_AXIS, SV_ERR_ARG,
               "voxel size %g gives %.0f samples along %c; at most %d are allowed", o->voxel_size, n, "xyz"[d],
               MAX_SAMPLES_PER_AXIS);
      N[d] = n < 2 ? 2 : (int64_t)n;
    } else {
      SV_CHECK(o->resolution[d] >= 2 && o->resolution[d] <= MAX_SAMPLES_PER_AXIS, SV_ERR_ARG,
               "resolution %d along %c is outside [2, %d]", o->resolution[d], "xyz"[d], MAX_SAMPLES_PER_AXIS);
      N[d] = o->resolution[d];
    }
    SV_CHECK(o->counts[d] >= 0, SV_ERR_ARG, "%d supervoxels along %c", o->counts[d], "xyz"[d]);
    counts[d] = o->counts[d];
    if (counts[d] == 0) { /* automatic: blocks about SV_LAYOUT_AUTO_SIDE samples a side */
      const int64_t c = (N[d] - 1 + SV_LAYOUT_AUTO_SIDE / 2) / SV_LAYOUT_AUTO_SIDE;
      counts[d] = c < 1 ? 1 : (int)c;
    }
    SV_CHECK(counts[d] <= N[d] - 1, SV_ERR_ARG, "%d supervoxels along %c need at least %d samples there, not %lld",
             counts[d], "xyz"[d], counts[d] + 1, (long long)N[d]);
  }
  const int64_t count = (int64_t)counts[0] * counts[1] * counts[2];
  SV_CHECK(count <= MAX_SUPERVOXELS, SV_ERR_ARG, "%lld supervoxels; at most %d are allowed", (long long)count,
           MAX_SUPERVOXELS);
  sv_layout *l;
  SV_CALL(layout_alloc(count, &l));
  l->uniform = 1;
  for (int d = 0; d < 3; ++d) {
    l->global_dims[d] = N[d];
    l->counts[d] = counts[d];
  }
  for (int k = 0; k < counts[2]; ++k)
    for (int j = 0; j < counts[1]; ++j)
      for (int i = 0; i < counts[0]; ++i) {
        const int id = i + counts[0] * (j + counts[1] * k);
        sv_supervoxel *s = &l->sv[id];
        const int ijk[3] = {i, j, k};
        s->id = id;
        for (int d = 0; d < 3; ++d) {
          const int64_t a = (int64_t)ijk[d] * (N[d] - 1) / counts[d];
          const int64_t e = (int64_t)(ijk[d] + 1) * (N[d] - 1) / counts[d];
          s->origin[d] = b[2 * d];
          s->spacing[d] = (b[2 * d + 1] - b[2 * d]) / (double)(N[d] - 1);
          s->offset[d] = a;
          s->dims[d] = (int32_t)(e - a + 1);
        }
        finish_box(s);
      }
  layout_bounds(l);
  *out = l;
  return SV_OK;
}

sv_status sv_layout_create_boxes(int nboxes, const double *boxes, const int32_t *dims, const double *clip,
                                 sv_layout **out)
{
  *out = NULL;
  SV_CHECK(nboxes >= 1 && nboxes <= MAX_SUPERVOXELS, SV_ERR_ARG, "%d boxes", nboxes);
  if (clip)
    SV_CALL(check_box(clip, "the clip window"));
  for (int i = 0; i < nboxes; ++i) {
    char what[64];
    snprintf(what, sizeof what, "box %d", i);
    SV_CALL(check_box(&boxes[6 * i], what));
    for (int d = 0; d < 3; ++d)
      SV_CHECK(dims[3 * i + d] >= 2 && dims[3 * i + d] <= MAX_SAMPLES_PER_AXIS, SV_ERR_ARG,
               "box %d: %d samples along %c is outside [2, %d]", i, dims[3 * i + d], "xyz"[d], MAX_SAMPLES_PER_AXIS);
    for (int k = 0; k < i; ++k) {
      int overlap = 1;
      for (int d = 0; d < 3; ++d)
        overlap &= boxes[6 * i + 2 * d] < boxes[6 * k + 2 * d + 1] && boxes[6 * k + 2 * d] < boxes[6 * i + 2 * d + 1];
      SV_CHECK(!overlap, SV_ERR_ARG, "boxes %d and %d overlap; supervoxels may only touch", k, i);
    }
  }
  sv_layout *l;
  SV_CALL(layout_alloc(nboxes, &l));
  l->n = 0; /* boxes the clip window keeps are counted as they come */
  for (int i = 0; i < nboxes; ++i) {
    const double *b = &boxes[6 * i];
    sv_supervoxel s = {0};
    int keep = 1;
    for (int d = 0; d < 3; ++d) {
      s.origin[d] = b[2 * d];
      s.spacing[d] = (b[2 * d + 1] - b[2 * d]) / (double)(dims[3 * i + d] - 1);
      int64_t a = 0, e = dims[3 * i + d] - 1;
      if (clip) {
        /* Keep the box's own samples inside the clip window: its lattice stays the same. */
        while (a <= e && b[2 * d] + (double)a * s.spacing[d] < clip[2 * d])
          ++a;
        while (e >= a && b[2 * d] + (double)e * s.spacing[d] > clip[2 * d + 1])
          --e;
      }
      if (e - a < 1)
        keep = 0;
      s.offset[d] = a;
      s.dims[d] = (int32_t)(e - a + 1);
      if (nboxes == 1) { /* its own lattice is the samples left */
        s.origin[d] += (double)a * s.spacing[d];
        s.offset[d] = 0;
      }
    }
    if (!keep)
      continue;
    s.id = l->n;
    finish_box(&s);
    l->sv[l->n++] = s;
  }
  if (l->n == 0) {
    sv_layout_destroy(&l);
    return sv_error(SV_ERR_ARG, "no box has two samples per axis inside the clip window");
  }
  l->uniform = nboxes == 1;
  for (int d = 0; d < 3 && l->uniform; ++d) {
    l->global_dims[d] = l->sv[0].dims[d];
    l->counts[d] = 1;
  }
  layout_bounds(l);
  *out = l;
  return SV_OK;
}

int64_t sv_layout_samples(const sv_layout *l)
{
  int64_t n = 0;
  for (int i = 0; i < l->n; ++i)
    n += (int64_t)l->sv[i].dims[0] * l->sv[i].dims[1] * l->sv[i].dims[2];
  return n;
}

sv_status sv_parse_triple(const char *text, int out[3], const char *what)
{
  char *end;
  long a = strtol(text, &end, 10);
  if (*end == '\0' && end != text) {
    out[0] = out[1] = out[2] = (int)a;
    SV_CHECK(a >= 1 && a <= 1 << 20, SV_ERR_ARG, "%s '%s' is out of range", what, text);
    return SV_OK;
  }
  long v[3];
  const char *p = text;
  for (int d = 0; d < 3; ++d) {
    v[d] = strtol(p, &end, 10);
    SV_CHECK(end != p && v[d] >= 1 && v[d] <= 1 << 20 && (d == 2 ? *end == '\0' : *end == 'x'), SV_ERR_ARG,
             "%s '%s' is not N or NxNxN", what, text);
    p = end + 1;
  }
  for (int d = 0; d < 3; ++d)
    out[d] = (int)v[d];
  return SV_OK;
}

sv_status sv_parse_box(const char *text, double out[6], const char *what)
{
  const char *p = text;
  for (int i = 0; i < 6; ++i) {
    char *end;
    out[i] = strtod(p, &end);
    SV_CHECK(end != p && isfinite(out[i]) && (i == 5 ? *end == '\0' : *end == ','), SV_ERR_ARG,
             "%s '%s' is not xmin,xmax,ymin,ymax,zmin,zmax", what, text);
    p = end + 1;
  }
  return check_box(out, what);
}

sv_status sv_layout_create_from(int n, const sv_supervoxel *sv, int uniform, const int64_t global_dims[3],
                                const int counts[3], sv_layout **out)
{
  *out = NULL;
  SV_CHECK(n >= 1 && n <= (1 << 24), SV_ERR_ARG, "%d supervoxels", n);
  for (int i = 0; i < n; ++i) {
    SV_CHECK(sv[i].id == i, SV_ERR_ARG, "supervoxel %d has id %d", i, sv[i].id);
    for (int d = 0; d < 3; ++d) {
      SV_CHECK(sv[i].dims[d] >= 2 && sv[i].dims[d] <= 65536, SV_ERR_ARG, "supervoxel %d: %d samples along %c", i,
               sv[i].dims[d], "xyz"[d]);
      SV_CHECK(isfinite(sv[i].origin[d]) && isfinite(sv[i].spacing[d]) && sv[i].spacing[d] > 0 &&
                   sv[i].offset[d] >= 0 && sv[i].offset[d] < (1 << 30),
               SV_ERR_ARG, "supervoxel %d: bad lattice along %c", i, "xyz"[d]);
    }
  }
  if (uniform) { /* one lattice: every supervoxel inside it, the counts matching */
    SV_CHECK((int64_t)counts[0] * counts[1] * counts[2] == n && counts[0] >= 1 && counts[1] >= 1 && counts[2] >= 1,
             SV_ERR_ARG, "%d x %d x %d supervoxels in a layout of %d", counts[0], counts[1], counts[2], n);
    for (int i = 0; i < n; ++i)
      for (int d = 0; d < 3; ++d)
        SV_CHECK(global_dims[d] >= 2 && global_dims[d] <= MAX_SAMPLES_PER_AXIS &&
                     sv[i].offset[d] + sv[i].dims[d] <= global_dims[d],
                 SV_ERR_ARG, "supervoxel %d leaves the %lld-sample lattice along %c", i, (long long)global_dims[d],
                 "xyz"[d]);
  }
  sv_layout *l;
  SV_CALL(layout_alloc(n, &l));
  memcpy(l->sv, sv, sizeof *sv * (size_t)n);
  for (int i = 0; i < n; ++i)
    finish_box(&l->sv[i]); /* from the lattice, as the layout that made them did */
  l->uniform = uniform != 0;
  for (int d = 0; d < 3; ++d) {
    l->global_dims[d] = uniform ? global_dims[d] : 0;
    l->counts[d] = uniform ? counts[d] : 0;
  }
  layout_bounds(l);
  *out = l;
  return SV_OK;
}

int sv_layout_is_grid(const sv_layout *l)
{
  return l->uniform && l->n >= 1 && (int64_t)l->counts[0] * l->counts[1] * l->counts[2] == l->n;
}

sv_status sv_layout_split(const sv_layout *l, int s, int axis, int32_t at, sv_layout **out)
{
  *out = NULL;
  SV_CHECK(s >= 0 && s < l->n && axis >= 0 && axis < 3, SV_ERR_ARG, "no supervoxel %d, axis %d, to split", s, axis);
  const sv_supervoxel *a = &l->sv[s];
  SV_CHECK(at >= 1 && at < a->dims[axis] - 1, SV_ERR_ARG, "supervoxel %d: cannot split its %d samples along %c at %d",
           s, a->dims[axis], "xyz"[axis], at);
  SV_CHECK(l->n < (1 << 24), SV_ERR_ARG, "%d supervoxels: too many to split more", l->n);
  sv_layout *n = NULL;
  SV_CALL(layout_alloc(l->n + 1, &n));
  memcpy(n->sv, l->sv, sizeof *l->sv * (size_t)l->n);
  sv_supervoxel *lower = &n->sv[s], *upper = &n->sv[l->n];
  *upper = *lower;
  upper->id = l->n;
  lower->dims[axis] = at + 1; /* both keep sample plane `at` */
  upper->dims[axis] -= at;
  upper->offset[axis] += at;
  finish_box(lower);
  finish_box(upper);
  n->uniform = l->uniform;
  for (int d = 0; d < 3; ++d) {
    n->global_dims[d] = l->global_dims[d];
    n->counts[d] = 0; /* one lattice still, but no longer a grid of supervoxels */
  }
  layout_bounds(n);
  *out = n;
  return SV_OK;
}
