/* Partial ordering of ids by a coordinate: what median splits (BVH nodes, coordinate
 * bisection of pieces) need. */
#pragma once

#include <stdint.h>

/* Rearranges ids[lo..hi) so that ids[k] is where a full sort would put it and everything
 * before it is not greater, everything after not smaller. The order is by
 * centre[3 * id + axis], ties broken by id, so the result is deterministic. */
void sv_select_kth(int64_t *ids, int64_t lo, int64_t hi, int64_t k, const double *centre, int axis);
