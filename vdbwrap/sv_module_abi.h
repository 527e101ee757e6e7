/* vdbwrap: what the library and its two loadable modules exchange (private to supervox).
 *
 * OpenVDB and OpenImageIO live in shared modules (sv_openvdb.so, sv_openimageio.so) that the
 * library opens with dlopen the first time they are needed (src/module/module.h), so a process
 * that never touches a grid or a non-PNG image never maps them. Each module exports one C
 * function, SV_MODULE_ENTRY; the library passes it the table of the library functions the
 * module calls (errors, atomic files: one copy of each, the library's, so an error message a
 * module records is the caller's sv_last_error()), and gets back the module's table.
 *
 * Both sides are built from these lists, so a table's layout cannot drift from its functions;
 * SV_MODULE_ABI changes whenever a list or a signature in it does. */
#pragma once

#include "supervox/atomic_file.h"
#include "supervox/files.h"
#include "supervox/status.h"
#include "sv_vdb.h"

#include <stdarg.h>

#ifdef __cplusplus
extern "C" {
#endif

#define SV_MODULE_ABI 2
#define SV_MODULE_ENTRY "sv_module_entry"
#define SV_MODULE_OPENVDB "sv_openvdb.so"
#define SV_MODULE_OPENIMAGEIO "sv_openimageio.so"

/* The library functions a module calls: X(return type, name, (parameters), (arguments)).
 * sv_error itself is variadic: a module's sv_error forwards to sv_verror. */
#define SV_MODULE_HOST_FUNCTIONS(X)                                                                          \
  X(sv_status, sv_verror, (sv_status code, const char *fmt, va_list ap), (code, fmt, ap))                   \
  X(const char *, sv_last_error, (void), ())                                                                \
  X(sv_status, sv_atomic_open, (sv_atomic_file **out, const char *path), (out, path))                      \
  X(sv_status, sv_atomic_write, (sv_atomic_file *f, const void *data, size_t n), (f, data, n))             \
  X(sv_status, sv_atomic_pwrite, (sv_atomic_file *f, const void *data, size_t n, int64_t offset),          \
    (f, data, n, offset))                                                                                   \
  X(sv_status, sv_atomic_seek, (sv_atomic_file *f, int64_t offset), (f, offset))                           \
  X(int64_t, sv_atomic_tell, (const sv_atomic_file *f), (f))                                                \
  X(int64_t, sv_atomic_size, (const sv_atomic_file *f), (f))                                                \
  X(const char *, sv_atomic_temp_path, (const sv_atomic_file *f), (f))                                      \
  X(void, sv_atomic_fail, (sv_atomic_file *f, sv_status code, const char *message), (f, code, message))    \
  X(sv_status, sv_atomic_commit, (sv_atomic_file **f), (f))                                                \
  X(sv_status, sv_check_input, (const char *path), (path))

/* The OpenVDB module's functions of sv_vdb.h that return an sv_status (the library's
 * trampolines load the module, then call through). The pure ones (write options, compression
 * names, max_abs, names_free) are compiled into both sides (vdb_plain.c); grid_destroy,
 * grid_name, grid_type and round_half are in the table too, by hand. */
#define SV_VDB_STATUS_FUNCTIONS(X)                                                                            \
  X(sv_vdb_initialize, (void), ())                                                                           \
  X(sv_vdb_grid_create,                                                                                      \
    (const char *name, sv_vdb_type type, const double voxel[3], const double origin[3], sv_vdb_grid **out),  \
    (name, type, voxel, origin, out))                                                                        \
  X(sv_vdb_grid_set_dense,                                                                                   \
    (sv_vdb_grid *g, const int32_t ijk0[3], const int32_t dims[3], const float *values,                     \
     const uint8_t *active),                                                                                 \
    (g, ijk0, dims, values, active))                                                                         \
  X(sv_vdb_grid_get_dense,                                                                                   \
    (const sv_vdb_grid *g, const int32_t ijk0[3], const int32_t dims[3], float *values, int64_t *active),    \
    (g, ijk0, dims, values, active))                                                                         \
  X(sv_vdb_grid_get, (const sv_vdb_grid *g, const int32_t ijk[3], float *value, int *active),                \
    (g, ijk, value, active))                                                                                 \
  X(sv_vdb_grid_info, (const sv_vdb_grid *g, sv_vdb_info *info), (g, info))                                  \
  X(sv_vdb_grid_set_name, (sv_vdb_grid *g, const char *name), (g, name))                                    \
  X(sv_vdb_meta_set_string, (sv_vdb_grid *g, const char *key, const char *value), (g, key, value))          \
  X(sv_vdb_meta_set_double, (sv_vdb_grid *g, const char *key, double value), (g, key, value))               \
  X(sv_vdb_meta_set_int, (sv_vdb_grid *g, const char *key, int64_t value), (g, key, value))                 \
  X(sv_vdb_meta_get_string, (const sv_vdb_grid *g, const char *key, char *buf, size_t cap),                  \
    (g, key, buf, cap))                                                                                      \
  X(sv_vdb_meta_get_double, (const sv_vdb_grid *g, const char *key, double *value), (g, key, value))         \
  X(sv_vdb_meta_get_int, (const sv_vdb_grid *g, const char *key, int64_t *value), (g, key, value))           \
  X(sv_vdb_write, (const char *path, sv_vdb_grid *const *grids, int ngrids, const sv_vdb_write_options *o),  \
    (path, grids, ngrids, o))                                                                                \
  X(sv_vdb_read, (const char *path, const char *name, const double *world_box, sv_vdb_grid **out),           \
    (path, name, world_box, out))                                                                            \
  X(sv_vdb_list, (const char *path, char ***names, sv_vdb_type **types, int *n), (path, names, types, n))    \
  X(sv_vdb_serialize,                                                                                        \
    (sv_vdb_grid *const *grids, int ngrids, const sv_vdb_write_options *o, void **buf, size_t *size),        \
    (grids, ngrids, o, buf, size))                                                                           \
  X(sv_vdb_deserialize, (const void *buf, size_t size, const char *name, const char *what, sv_vdb_grid **out), \
    (buf, size, name, what, out))

typedef struct sv_module_host {
#define SV_X_(ret, name, params, args) ret(*name) params;
  SV_MODULE_HOST_FUNCTIONS(SV_X_)
#undef SV_X_
} sv_module_host;

typedef struct sv_vdb_api {
#define SV_X_(name, params, args) sv_status(*name) params;
  SV_VDB_STATUS_FUNCTIONS(SV_X_)
#undef SV_X_
  void (*sv_vdb_grid_destroy)(sv_vdb_grid **grid);
  const char *(*sv_vdb_grid_name)(const sv_vdb_grid *g);
  sv_vdb_type (*sv_vdb_grid_type)(const sv_vdb_grid *g);
  int64_t (*sv_vdb_round_half)(float *x, size_t n);
} sv_vdb_api;

/* The OpenImageIO module: image files of every format but PNG (which the library writes and
 * reads itself, with libpng), with the contract of supervox/image.h. */
typedef struct sv_oiio_api {
  sv_status (*write)(const char *path, int width, int height, int channels, const float *pixels);
  sv_status (*read)(const char *path, int *width, int *height, int *channels, float **pixels);
  sv_status (*writes)(const char *path); /* SV_OK when a writer for path's format exists */
} sv_oiio_api;

/* What each module exports as SV_MODULE_ENTRY: given the library's ABI and table, it keeps
 * the table, points *api at its own (an sv_vdb_api or an sv_oiio_api) and returns its ABI.
 * When the two ABIs differ it touches nothing and leaves *api NULL. */
typedef int (*sv_module_entry_fn)(int host_abi, const sv_module_host *host, const void **api);

#ifdef __cplusplus
}
#endif
