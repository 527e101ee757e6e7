/* The functions of sv_vdb.h that need no OpenVDB: compiled into the library and into the
 * OpenVDB module alike (a store write asks for its options before any grid exists). */
#include "sv_vdb.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void sv_vdb_write_options_init(sv_vdb_write_options *o)
{
  o->compression = SV_VDB_BLOSC;
  o->half = 0;
}

sv_status sv_vdb_parse_compression(const char *text, sv_vdb_compression *out)
{
  if (!strcmp(text, "blosc"))
    *out = SV_VDB_BLOSC;
  else if (!strcmp(text, "zip"))
    *out = SV_VDB_ZIP;
  else if (!strcmp(text, "none"))
    *out = SV_VDB_NONE;
  else
    return sv_error(SV_ERR_ARG, "compression '%s' is none of blosc, zip, none", text);
  return SV_OK;
}

float sv_vdb_max_abs(const float *x, size_t n)
{
  float m = 0.0f;
  for (size_t i = 0; i < n; ++i)
    if (isfinite(x[i]) && fabsf(x[i]) > m)
      m = fabsf(x[i]);
  return m;
}

void sv_vdb_names_free(char **names, sv_vdb_type *types, int n)
{
  for (int i = 0; names && i < n; ++i)
    free(names[i]);
  free(names);
  free(types);
}
