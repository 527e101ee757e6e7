/* The C API of sv_vdb.h on the library's side: each call loads the OpenVDB module the first
 * time (module.h) and goes through its table; callers see sv_vdb.h exactly as it was. */
#include "module.h"

static const sv_vdb_api *vdb_loaded(void)
{
  return (const sv_vdb_api *)sv_module_loaded(SV_MODULE_VDB);
}

#define SV_X_(name, params, args)                          \
  sv_status name params                                    \
  {                                                        \
    const void *api;                                       \
    SV_CALL(sv_module_get(SV_MODULE_VDB, &api));           \
    return ((const sv_vdb_api *)api)->name args;           \
  }
SV_VDB_STATUS_FUNCTIONS(SV_X_)
#undef SV_X_

/* A grid exists only once the module is loaded: these never load it. */
void sv_vdb_grid_destroy(sv_vdb_grid **grid)
{
  const sv_vdb_api *api = vdb_loaded();
  if (api && grid && *grid)
    api->sv_vdb_grid_destroy(grid);
}

const char *sv_vdb_grid_name(const sv_vdb_grid *g)
{
  const sv_vdb_api *api = vdb_loaded();
  return api ? api->sv_vdb_grid_name(g) : "";
}

sv_vdb_type sv_vdb_grid_type(const sv_vdb_grid *g)
{
  const sv_vdb_api *api = vdb_loaded();
  return api ? api->sv_vdb_grid_type(g) : (sv_vdb_type)0;
}

/* Without the module the values stay as they are and all count as beyond the half range (so a
 * caller keeps full precision); the load failure is this thread's error for its next call. */
int64_t sv_vdb_round_half(float *x, size_t n)
{
  const void *api;
  if (sv_module_get(SV_MODULE_VDB, &api) != SV_OK)
    return (int64_t)n;
  return ((const sv_vdb_api *)api)->sv_vdb_round_half(x, n);
}
