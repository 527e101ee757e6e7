/* The steps and file names of a series of outputs (series.h). */
#include "series.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* OUT, OUT_0000 (frames of an orbit), OUT_t0003 (time step 3 of a series), OUT_t0003_0000. */
sv_status frame_name(const char *out, int step, int frames, int f, char *buf, size_t cap)
{
  const char *slash = strrchr(out, '/'), *dot = strrchr(slash ? slash + 1 : out, '.');
  const int stem = dot ? (int)(dot - out) : (int)strlen(out);
  char st[32] = "", fr[32] = "";
  if (step >= 0)
    snprintf(st, sizeof st, "_t%04d", step);
  if (frames > 1)
    snprintf(fr, sizeof fr, "_%04d", f);
  return snprintf(buf, cap, "%.*s%s%s%s", stem, out, st, fr, dot ? dot : "") < (int)cap
             ? SV_OK
             : sv_error(SV_ERR_ARG, "output name too long");
}

/* --time-steps: "all", "A:B" (inclusive) or "N", within the nsteps of the input. */
int parse_steps(const char *text, int nsteps, int *first, int *last)
{
  if (!strcmp(text, "all")) {
    *first = 0;
    *last = nsteps - 1;
    return 1;
  }
  char *end;
  const long a = strtol(text, &end, 10);
  long b = a;
  if (end != text && *end == ':')
    b = strtol(end + 1, &end, 10);
  if (end == text || *end || a < 0 || b < a || b >= nsteps)
    return 0;
  *first = (int)a;
  *last = (int)b;
  return 1;
}
