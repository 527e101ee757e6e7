#include "core/select.h"

#include <stdlib.h>

static int before(const double *centre, int axis, int64_t a, int64_t b)
{
  const double x = centre[3 * a + axis], y = centre[3 * b + axis];
  return x < y || (x == y && a < b);
}

static void swap(int64_t *a, int64_t *b)
{
  int64_t t = *a;
  *a = *b;
  *b = t;
}

/* Quickselect with a median-of-three pivot (so sorted input stays linear). */
void sv_select_kth(int64_t *it, int64_t lo, int64_t hi, int64_t k, const double *centre, int axis)
{
  while (hi - lo > 1) {
    const int64_t mid = lo + (hi - lo) / 2, last = hi - 1;
    if (before(centre, axis, it[mid], it[lo]))
      swap(&it[mid], &it[lo]);
    if (before(centre, axis, it[last], it[lo]))
      swap(&it[last], &it[lo]);
    if (before(centre, axis, it[mid], it[last]))
      swap(&it[mid], &it[last]);
    const int64_t pivot = it[last];
    int64_t store = lo;
    for (int64_t i = lo; i < last; ++i)
      if (before(centre, axis, it[i], pivot))
        swap(&it[i], &it[store++]);
    it[last] = it[store];
    it[store] = pivot;
    if (store == k)
      return;
    if (k < store)
      hi = store;
    else
      lo = store + 1;
  }
}
