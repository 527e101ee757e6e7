/* vdbwrap: OpenVDB through a plain C API.
 *
 * Opaque handles, sv_status codes with messages, no C++ type in sight; every entry point
 * catches every exception. sv_vdb_initialize() (called by every entry point that needs it)
 * runs openvdb::initialize() once per process.
 *
 * Threads: a grid handle may be read (get, copy out, info, metadata, serialize, write) from
 * many threads at once; changing a grid (set_dense, set metadata) is for one thread at a time
 * with no reader. Different handles are independent, so OpenMP over supervoxels, each with its
 * own grid, is safe.
 *
 * Index and world space follow OpenVDB: voxel (i, j, k) sits at origin + voxel * (i, j, k)
 * (indexToWorld), so a node-centred lattice maps onto the voxels one to one.
 */
#pragma once

#include "supervox/status.h"

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct sv_vdb_grid sv_vdb_grid;

typedef enum sv_vdb_type { SV_VDB_FLOAT = 1, SV_VDB_VEC3 = 3 } sv_vdb_type;

/* openvdb::initialize() once (thread safe). */
sv_status sv_vdb_initialize(void);

/* An empty grid of float or Vec3f values, background 0, with a scale-and-translate transform
 * (voxel: the spacing per axis, > 0 and finite; origin: the world position of voxel 0,0,0). */
sv_status sv_vdb_grid_create(const char *name, sv_vdb_type type, const double voxel[3], const double origin[3],
                             sv_vdb_grid **out);
void sv_vdb_grid_destroy(sv_vdb_grid **grid);

/* Copies a dense block (x fastest; `type` values per voxel) into the grid at index offset
 * ijk0, as active voxels, built leaf by leaf. Voxels with active[i] == 0, or (when active is
 * NULL) a NaN value in any component, stay inactive and are not stored. */
sv_status sv_vdb_grid_set_dense(sv_vdb_grid *g, const int32_t ijk0[3], const int32_t dims[3], const float *values,
                                const uint8_t *active);
/* The box [ijk0, ijk0 + dims) out of the grid into a dense block: active voxels (and active
 * tiles) get their values, inactive ones NaN. Returns the active count in *active (may be NULL). */
sv_status sv_vdb_grid_get_dense(const sv_vdb_grid *g, const int32_t ijk0[3], const int32_t dims[3], float *values,
                                int64_t *active);
/* Value and activity of one voxel (float grids). */
sv_status sv_vdb_grid_get(const sv_vdb_grid *g, const int32_t ijk[3], float *value, int *active);

typedef struct sv_vdb_info {
  sv_vdb_type type;
  int64_t active;            /* active voxels, tiles counted voxel by voxel */
  int32_t bbox[6];           /* index bounding box of the active voxels: lo x,y,z, hi x,y,z (inclusive) */
  double vmin, vmax;         /* over active values (float: the value; vec3: the length); NaN if none */
  double voxel[3];           /* spacing per axis */
  double origin[3];          /* world position of voxel 0,0,0 */
  int axis_aligned;          /* 1 if the transform is a scale and a translation only */
  size_t memory_bytes;       /* in memory */
} sv_vdb_info;
sv_status sv_vdb_grid_info(const sv_vdb_grid *g, sv_vdb_info *info);
const char *sv_vdb_grid_name(const sv_vdb_grid *g);
sv_vdb_type sv_vdb_grid_type(const sv_vdb_grid *g);
sv_status sv_vdb_grid_set_name(sv_vdb_grid *g, const char *name);

/* Rounds n floats to the nearest 16-bit half (what a half-float write stores), in place, so
 * what is computed from them (ranges, trees) holds for what is stored. Values beyond the half
 * range (|x| > 65504) are left as they are and counted in the return value: a block with any
 * of them is written in full precision. NaN stays NaN. */
int64_t sv_vdb_round_half(float *x, size_t n);
/* The largest finite |x| over n floats (0 if none): whether a block fits in half floats. */
float sv_vdb_max_abs(const float *x, size_t n);
#define SV_VDB_HALF_MAX 65504.0f

/* Typed metadata on a grid. Getting a missing key is SV_ERR_NOT_FOUND, another type SV_ERR_FORMAT. */
sv_status sv_vdb_meta_set_string(sv_vdb_grid *g, const char *key, const char *value);
sv_status sv_vdb_meta_set_double(sv_vdb_grid *g, const char *key, double value);
sv_status sv_vdb_meta_set_int(sv_vdb_grid *g, const char *key, int64_t value);
sv_status sv_vdb_meta_get_string(const sv_vdb_grid *g, const char *key, char *buf, size_t cap);
sv_status sv_vdb_meta_get_double(const sv_vdb_grid *g, const char *key, double *value);
sv_status sv_vdb_meta_get_int(const sv_vdb_grid *g, const char *key, int64_t *value);

/* How grids are written: compression (OpenVDB's Blosc, zip, or none; the active mask is
 * always compressed) and float values stored as 16-bit halves. */
typedef enum sv_vdb_compression { SV_VDB_BLOSC = 0, SV_VDB_ZIP = 1, SV_VDB_NONE = 2 } sv_vdb_compression;
typedef struct sv_vdb_write_options {
  sv_vdb_compression compression;
  int half;
} sv_vdb_write_options;
void sv_vdb_write_options_init(sv_vdb_write_options *o);
/* "blosc", "zip", "none" -> compression. */
sv_status sv_vdb_parse_compression(const char *text, sv_vdb_compression *out);

/* Writes grids to one .vdb file atomically (temporary file, fsync, rename). o may be NULL. */
sv_status sv_vdb_write(const char *path, sv_vdb_grid *const *grids, int ngrids, const sv_vdb_write_options *o);
/* Reads the grid called name (any of the two types) from a .vdb file; with world_box (xmin,
 * xmax, ymin, ymax, zmin, zmax) not NULL, only the leaves that meet that box. */
sv_status sv_vdb_read(const char *path, const char *name, const double *world_box, sv_vdb_grid **out);

/* The grids of a file: *names is a malloc'ed array of n malloc'ed names, types[i] their
 * types (0 for a grid of another value type). Free with sv_vdb_names_free. */
sv_status sv_vdb_list(const char *path, char ***names, sv_vdb_type **types, int *n);
void sv_vdb_names_free(char **names, sv_vdb_type *types, int n);

/* The same as a .vdb file's bytes, in memory (to send over MPI or to checksum before
 * writing). *buf is malloc'ed. Reading takes the grid called name (NULL: the first). */
sv_status sv_vdb_serialize(sv_vdb_grid *const *grids, int ngrids, const sv_vdb_write_options *o, void **buf,
                           size_t *size);
/* Damaged bytes fail with a message, never a crash; OpenVDB 10 may leak the node it was
 * reading when a stream ends early, so callers check a checksum first (the store does). */
sv_status sv_vdb_deserialize(const void *buf, size_t size, const char *name, const char *what, sv_vdb_grid **out);

#ifdef __cplusplus
}
#endif
