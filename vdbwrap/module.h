/* vdbwrap: the OpenVDB and OpenImageIO modules, opened on first use (private to supervox).
 *
 * Where a module is looked for, in this order (the first that loads wins):
 *   1. $SUPERVOX_MODULE_DIR, when set and not empty;
 *   2. the directory of the object that holds this code (the supervox executable, or a shared
 *      libsupervox), plus "/supervox", and that directory plus "/../lib/supervox" (an
 *      installed bin/supervox finds lib/supervox/);
 *   3. the install directory configured at build time (${CMAKE_INSTALL_FULL_LIBDIR}/supervox);
 *   4. the build tree's module directory.
 * A file that is there but does not load (a missing dependency, another ABI) is passed over,
 * and the error, when none loads, names every path tried with the reason (dlerror()).
 *
 * Not collective; thread safe: the first call loads, once per process, and the others wait
 * for it. A failure is remembered and returned again (with its message) by every later call. */
#pragma once

#include "sv_module_abi.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum sv_module_id { SV_MODULE_VDB = 0, SV_MODULE_OIIO = 1 } sv_module_id;

/* The module's table (an sv_vdb_api or an sv_oiio_api), loading the module if not yet. */
sv_status sv_module_get(sv_module_id id, const void **api);
/* The module's table if it is loaded already, else NULL (never loads). */
const void *sv_module_loaded(sv_module_id id);

enum { SV_MODULE_MAX_DIRS = 5, SV_MODULE_PATH_CAP = 4096 };
typedef struct sv_module_dirs {
  int n;
  char dir[SV_MODULE_MAX_DIRS][SV_MODULE_PATH_CAP];
} sv_module_dirs;

/* The directories above, in order, as this process sees them now. */
void sv_module_search_dirs(sv_module_dirs *dirs);
/* Opens the module file (SV_MODULE_OPENVDB, SV_MODULE_OPENIMAGEIO) from the first of dirs where
 * it loads and has this ABI, and gives its table; SV_ERR_EXTERNAL naming each path tried and
 * why it failed when none does. (The lookup of sv_module_get, for tests.) */
sv_status sv_module_open(const char *file, const sv_module_dirs *dirs, const void **api);

#ifdef __cplusplus
}
#endif
