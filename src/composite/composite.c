/* Front-to-back compositing: per pixel, the fragments sorted by where they begin on the ray. */
#include "supervox/composite.h"

#include "core/alloc.h"

#include <math.h>
#include <string.h>

enum { TILE = 32, MAX_FRAGMENTS = 4096 };

typedef struct fragment {
  float depth;
  int order;
  const float *rgba;
} fragment;

sv_status sv_composite(const sv_subimage *subs, int n, int width, int height, float *out)
{
  SV_CHECK(width > 0 && height > 0, SV_ERR_ARG, "image of %d x %d pixels", width, height);
  const int tx = (width + TILE - 1) / TILE, ty = (height + TILE - 1) / TILE, ntiles = tx * ty;
  /* sub-images per tile, as a CSR list */
  int *count = NULL, *start = NULL, *list = NULL;
  sv_status st = SV_CALLOC(count, (size_t)ntiles + 1, "tile counts");
  if (st == SV_OK)
    st = SV_CALLOC(start, (size_t)ntiles + 1, "tile starts");
  for (int pass = 0; st == SV_OK && pass < 2; ++pass) {
    for (int s = 0; s < n; ++s) {
      const sv_subimage *u = &subs[s];
      if (u->w <= 0 || u->h <= 0)
        continue;
      for (int j = u->y0 / TILE; j <= (u->y0 + u->h - 1) / TILE && j < ty; ++j)
        for (int i = u->x0 / TILE; i <= (u->x0 + u->w - 1) / TILE && i < tx; ++i) {
          if (pass == 0)
            ++count[j * tx + i];
          else
            list[start[j * tx + i] + count[j * tx + i]++] = s;
        }
    }
    if (pass == 0) {
      for (int t = 0; t < ntiles; ++t)
        start[t + 1] = start[t] + count[t];
      st = SV_ALLOC(list, (size_t)start[ntiles] + 1, "tile lists");
      memset(count, 0, sizeof *count * (size_t)ntiles);
    }
  }
  if (st != SV_OK) {
    free(count);
    free(start);
    free(list);
    return st;
  }
  int overflow = 0;
#pragma omp parallel for schedule(dynamic, 1) reduction(| : overflow)
  for (int t = 0; t < ntiles; ++t) {
    fragment frag[MAX_FRAGMENTS];
    const int i0 = (t % tx) * TILE, j0 = (t / tx) * TILE;
    for (int j = j0; j < j0 + TILE && j < height; ++j)
      for (int i = i0; i < i0 + TILE && i < width; ++i) {
        int nf = 0;
        for (int q = start[t]; q < start[t] + count[t]; ++q) {
          const sv_subimage *u = &subs[list[q]];
          if (i < u->x0 || i >= u->x0 + u->w || j < u->y0 || j >= u->y0 + u->h)
            continue;
          const int64_t p = (int64_t)(j - u->y0) * u->w + (i - u->x0);
          if (!(u->depth[p] < INFINITY) || u->rgba[4 * p + 3] <= 0.0f)
            continue;
          if (nf == MAX_FRAGMENTS) {
            overflow = 1;
            break;
          }
          /* insertion sort: a handful of fragments per pixel; ties (no overlap) by order, so
           * the result does not depend on the order the sub-images came in */
          const float z = u->depth[p];
          int k = nf++;
          while (k > 0 && (frag[k - 1].depth > z || (frag[k - 1].depth == z && frag[k - 1].order > u->order))) {
            frag[k] = frag[k - 1];
            --k;
          }
          frag[k].depth = z;
          frag[k].order = u->order;
          frag[k].rgba = &u->rgba[4 * p];
        }
        float c[4] = {0, 0, 0, 0};
        for (int k = 0; k < nf && c[3] < 1.0f; ++k) {
          const float w = 1.0f - c[3];
          for (int ch = 0; ch < 4; ++ch)
            c[ch] += w * frag[k].rgba[ch];
        }
        memcpy(&out[4 * ((int64_t)j * width + i)], c, sizeof c);
      }
  }
  free(count);
  free(start);
  free(list);
  SV_CHECK(!overflow, SV_ERR_RANGE, "more than %d fragments on one pixel", MAX_FRAGMENTS);
  return SV_OK;
}

void sv_subimage_crop(sv_subimage *u)
{
  int x0 = u->w, x1 = -1, y0 = u->h, y1 = -1;
  for (int y = 0; y < u->h; ++y)
    for (int x = 0; x < u->w; ++x)
      if (u->rgba[4 * ((int64_t)y * u->w + x) + 3] > 0.0f) {
        x0 = x < x0 ? x : x0;
        x1 = x > x1 ? x : x1;
        y0 = y < y0 ? y : y0;
        y1 = y > y1 ? y : y1;
      }
  if (x1 < 0) { /* nothing to show */
    u->w = u->h = 0;
    return;
  }
  const int w = x1 - x0 + 1, h = y1 - y0 + 1;
  /* in place, row by row: each row moves to an earlier place (or stays) */
  for (int y = 0; y < h; ++y) {
    memmove(&u->rgba[4 * (int64_t)y * w], &u->rgba[4 * ((int64_t)(y + y0) * u->w + x0)], sizeof(float) * 4 * (size_t)w);
    memmove(&u->depth[(int64_t)y * w], &u->depth[(int64_t)(y + y0) * u->w + x0], sizeof(float) * (size_t)w);
  }
  u->x0 += x0;
  u->y0 += y0;
  u->w = w;
  u->h = h;
}
