/* The steps of a series a command writes, and the names of its files. */
#pragma once

#include "supervox/status.h"

#include <stddef.h>

/* OUT, OUT_0000 (frame f of an orbit of frames > 1), OUT_t0003 (step 3 of a series, step >= 0),
 * OUT_t0003_0000; SV_ERR_ARG when it does not fit cap. */
sv_status frame_name(const char *out, int step, int frames, int f, char *buf, size_t cap);
/* --time-steps: "all", "A:B" (inclusive) or "N", within the nsteps of the input; 0 when not. */
int parse_steps(const char *text, int nsteps, int *first, int *last);
