/* The pipeline's choices by name, as the command line and the control file spell them. */
#include "supervox/pipeline.h"

#include <string.h>

static int index_of(const char *text, const char *const *names, int n)
{
  for (int i = 0; text && i < n; ++i)
    if (!strcmp(text, names[i]))
      return i;
  return -1;
}

static const char *const distributions[] = {"metis", "rcb", "replicate"};
static const char *const compositings[] = {"direct", "binary-swap"};
static const char *const ownerships[] = {"round-robin", "kd"};
static const char *const origins[] = {"resampled", "store", "resident", "gathered"};

sv_status sv_distribution_parse(const char *text, sv_distribution *out)
{
  const int i = index_of(text, distributions, 3);
  SV_CHECK(i >= 0, SV_ERR_ARG, "partition '%s' is not metis, rcb or replicate", text ? text : "(null)");
  *out = (sv_distribution)i;
  return SV_OK;
}

const char *sv_distribution_name(sv_distribution d) { return (unsigned)d < 3 ? distributions[d] : "?"; }

sv_status sv_compositing_parse(const char *text, sv_par_compositing *out)
{
  const int i = index_of(text, compositings, 2);
  SV_CHECK(i >= 0, SV_ERR_ARG, "compositing '%s' is not direct or binary-swap", text ? text : "(null)");
  *out = (sv_par_compositing)i;
  return SV_OK;
}

const char *sv_compositing_name(sv_par_compositing c) { return (unsigned)c < 2 ? compositings[c] : "?"; }

sv_status sv_ownership_parse(const char *text, sv_par_ownership *out)
{
  const int i = index_of(text, ownerships, 2);
  SV_CHECK(i >= 0, SV_ERR_ARG, "ownership '%s' is not kd or round-robin", text ? text : "(null)");
  *out = (sv_par_ownership)i;
  return SV_OK;
}

const char *sv_origin_name(sv_origin o) { return (unsigned)o < 4 ? origins[o] : "?"; }

const char *sv_version(void) { return SV_VERSION; }

double sv_stage_times_total(const sv_stage_times *t)
{
  return t->fingerprint + t->read + t->hash + t->resample + t->gradients + t->bono + t->load + t->store;
}

void sv_stage_times_add(sv_stage_times *a, const sv_stage_times *b)
{
  a->fingerprint += b->fingerprint;
  a->read += b->read;
  a->hash += b->hash;
  a->resample += b->resample;
  a->gradients += b->gradients;
  a->bono += b->bono;
  a->load += b->load;
  a->store += b->store;
}
