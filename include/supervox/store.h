/* supervox: the volume store, resampled supervoxels kept on disk for later runs.
 *
 * A store is a directory:
 *   manifest              "supervox-store" and the format version
 *   inputs/FP.rec         what a set of input files holds (content hashes, bounds, time), keyed
 *                         by the files' identities (path, device, inode, size, mtime, ctime), so
 *                         a later run knows the content without reading the mesh
 *   entries/KEY/index     one resampled volume: JSON with the layout, and for every supervoxel
 *                         its box, value range, active count and BONO summary (what a renderer
 *                         needs to skip work without opening the voxels), the byte ranges of its
 *                         grid and tree in the data file, and their XXH3 checksums; the last line
 *                         is the checksum of the rest
 *   entries/KEY/volume.svs  each supervoxel's sparse OpenVDB grid ("values", and a vec3
 *                         "gradient" grid when there are gradients; OpenVDB stream format) and
 *                         its BONO tree, one after the other
 *   tmp/, trash/          entries being written or removed
 *
 * KEY hashes everything that determines the voxels: the content of the mesh's geometry and of
 * the field's array (not a path or a date), the field's name, association and component, the
 * supervoxel layout (boxes, sample counts, clip), the gradient mode, the BONO parameters, and
 * the resampler's and the store's versions. A changed input never returns stale voxels.
 *
 * Writes are atomic: an entry is written in tmp/, fsynced, then renamed into entries/; when two
 * processes write the same key, the first rename wins and the other's copy is dropped, so
 * concurrent writers leave a correct store. A failure mid-write (a full disk) leaves the store
 * as it was. Reading checks every checksum; a bad entry is reported as SV_ERR_CORRUPT and is not
 * loaded. Entries record their last use (the index's mtime), which eviction goes by.
 *
 * Nothing here is collective; every function is safe to call from several processes at once on
 * one store. One sv_store handle is for one thread at a time; loading an entry uses OpenMP.
 */
#pragma once

#include "supervox/layout.h"
#include "supervox/mesh.h"
#include "supervox/volume.h"

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Bumped whenever the resampler's output for the same input could change. */
#define SV_RESAMPLER_VERSION 4
#define SV_STORE_FORMAT_VERSION 1

typedef struct sv_key {
  uint8_t bytes[16];
} sv_key;

/* 32 lower-case hex digits and a NUL. */
SV_API void sv_key_hex(const sv_key *k, char out[33]);
SV_API sv_status sv_key_parse(const char *hex, sv_key *out);

/* Content hashes (XXH3, 128 bits): a mesh's geometry (points, cell types, offsets,
 * connectivity, ghost flags) and one array (name, association, type, components, values). */
SV_API void sv_hash_mesh(const sv_mesh *m, sv_key *out);
SV_API void sv_hash_array(const sv_array *a, sv_key *out);

/* What an input holds, recorded so the next run need not read it. */
typedef struct sv_input_record {
  sv_key mesh;        /* sv_hash_mesh */
  sv_key field;       /* sv_hash_array of the field */
  int assoc;          /* the field's association and components */
  int ncomp;
  double bounds[6];   /* sv_mesh_bounds (grids: of the active voxels' centres) */
  double time;
  int kind;           /* 0: a mesh; 1: a float grid of a .vdb file */
  int32_t index_lo[3], index_dims[3];  /* grids: the active voxels' index box */
  double origin[3], voxel[3];          /* grids: index (0,0,0) in world space, and the spacing */
} sv_input_record;

/* The identity of a set of files (each path's real path, device, inode, size, mtime and ctime
 * in nanoseconds) with a field name and a step. SV_ERR_IO names a file that cannot be stat'ed. */
SV_API sv_status sv_input_fingerprint(const char *const *paths, int n, const char *field, int step, sv_key *out);
/* The record of a mesh read for a field (the array must exist). */
SV_API sv_status sv_input_record_of(const sv_mesh *m, const char *field, sv_input_record *out);

/* What a volume is keyed by. */
typedef struct sv_volume_params {
  const sv_input_record *input;
  const char *field;
  int component;
  const sv_layout *layout;
  sv_gradients gradients;
  int leaf;
  float tol;
  int half;               /* stored as 16-bit floats: other voxels, another key */
} sv_volume_params;
SV_API void sv_volume_key(const sv_volume_params *p, sv_key *out);
/* What a surface index (kind "intervals": of a field's component; "bins": of the mesh alone, field
 * NULL) is keyed by. */
SV_API void sv_surface_index_key(const char *kind, const sv_key *mesh, const sv_key *field, int comp, sv_key *out);

/* ---- the store ---- */

typedef struct sv_store sv_store;

typedef struct sv_store_options {
  const char *dir;        /* NULL: $SUPERVOX_STORE, else $XDG_CACHE_HOME/supervox, else ~/.cache/supervox */
  int64_t max_bytes;      /* > 0: after each write, least recently used entries go until the rest fit */
  sv_compression compression;
  int half;               /* write values as 16-bit floats (lossy: key such volumes with sv_volume_params.half) */
} sv_store_options;
SV_API void sv_store_options_init(sv_store_options *o);

/* Opens (creating it and its manifest if needed) a store. SV_ERR_UNSUPPORTED for a directory
 * with another format version, SV_ERR_CORRUPT for a manifest that is not one. */
SV_API sv_status sv_store_open(const sv_store_options *o, sv_store **out);
/* Another reference (a source keeps one); sv_store_close drops one, the last closes the store. */
SV_API sv_store *sv_store_retain(sv_store *s);
SV_API void sv_store_close(sv_store **s);
SV_API const char *sv_store_dir(const sv_store *s);
/* 1 when the store writes 16-bit floats (sv_store_options.half). */
SV_API int sv_store_half(const sv_store *s);
/* The directory sv_store_open uses when o->dir is NULL, into buf. */
SV_API sv_status sv_store_default_dir(char *buf, size_t cap);
/* Parses "500M", "2G", "1.5T", "4096" (bytes) into bytes. */
SV_API sv_status sv_parse_size(const char *text, int64_t *out);

/* Input records: SV_ERR_NOT_FOUND when none (or a damaged one, which is removed). */
SV_API sv_status sv_store_input_get(sv_store *s, const sv_key *fingerprint, sv_input_record *rec);
SV_API sv_status sv_store_input_put(sv_store *s, const sv_key *fingerprint, const sv_input_record *rec);

/* Writes volume v (its blocks, trees and gradients, if any) as entry key (made with the
 * store's half setting in sv_volume_params). `source` (a path) and
 * the time go into the entry's provenance. SV_OK also when another process wrote it first. */
SV_API sv_status sv_store_put(sv_store *s, const sv_key *key, const sv_volume *v, const char *source, double time);

/* One block as bytes: its grid(s) as an OpenVDB stream ("values", and "gradient" when it has
 * one) in the lattice's index space, and its BONO tree (tree_bytes 0: none). The store's data
 * file holds these; a block moving between ranks travels as them. */
typedef struct sv_block_bytes {
  void *grid, *tree;
  size_t grid_bytes, tree_bytes;
} sv_block_bytes;
/* half: 16-bit floats where every value fits. */
SV_API sv_status sv_block_encode(const sv_volume *v, int b, sv_compression compression, int half, sv_block_bytes *out);
SV_API void sv_block_bytes_free(sv_block_bytes *b);
/* blk's values (and gradient, when blk->gradient is not NULL) from the grid bytes of supervoxel
 * s; its tree from tree bytes. Damaged bytes: SV_ERR_CORRUPT, naming `what`; *active (may be
 * NULL): the active voxels the grid holds. */
SV_API sv_status sv_block_decode_grid(const void *grid, size_t bytes, const sv_supervoxel *s, const char *what, sv_block *blk,
                                      int64_t *active);
SV_API sv_status sv_block_decode_tree(const void *tree, size_t bytes, const sv_supervoxel *s, const char *what, sv_block *blk);

/* What an entry says about one supervoxel, read from its index alone. */
typedef struct sv_store_block_info {
  sv_supervoxel sv;
  float vmin, vmax;          /* NaN when no sample is active */
  int64_t active, nonfinite;
  int32_t bono_nodes, bono_leaves, bono_empty, bono_homogeneous;
} sv_store_block_info;

typedef struct sv_store_entry sv_store_entry;

/* Opens an entry's index (checking its checksum) and marks the entry used. SV_ERR_NOT_FOUND when
 * there is none, SV_ERR_CORRUPT (naming the file) when the index is damaged. */
SV_API sv_status sv_store_open_entry(sv_store *s, const sv_key *key, sv_store_entry **out);
/* The same without marking it used (listing, checking). */
SV_API sv_status sv_store_peek_entry(sv_store *s, const sv_key *key, sv_store_entry **out);
SV_API void sv_store_entry_close(sv_store_entry **e);
/* The layout the entry was made on (owned by the entry), its blocks, and its provenance. */
SV_API const sv_layout *sv_store_entry_layout(const sv_store_entry *e);
SV_API int sv_store_entry_blocks(const sv_store_entry *e);
SV_API const sv_store_block_info *sv_store_entry_block(const sv_store_entry *e, int b);
SV_API const char *sv_store_entry_field(const sv_store_entry *e);
SV_API const char *sv_store_entry_source(const sv_store_entry *e);
SV_API int64_t sv_store_entry_bytes(const sv_store_entry *e);
/* Reads the supervoxels listed (ids; NULL and 0: all the entry has) into a new volume on the
 * entry's layout (the volume holds a reference to it), with their trees and gradients,
 * verifying every checksum: SV_ERR_CORRUPT names the file and the supervoxel. OpenMP over
 * supervoxels. */
SV_API sv_status sv_store_load(const sv_store_entry *e, const int *which, int n, sv_volume **out);
/* The ids of the entry's supervoxels that can contribute inside a world box (xmin, xmax, ymin,
 * ymax, zmin, zmax): whose box meets it and which have active samples. From the index alone,
 * for loading only what a clipped or partly visible scene shows. *ids is malloc'ed. */
SV_API sv_status sv_store_entry_select(const sv_store_entry *e, const double box[6], int **ids, int *n);
/* Checks every checksum and decodes every grid and tree without keeping them. */
SV_API sv_status sv_store_entry_verify(const sv_store_entry *e);

/* Removes the copy of an entry that e was opened from, if it is still there (not one another
 * process has written since): for an entry found damaged. */
SV_API sv_status sv_store_discard(sv_store *s, const sv_store_entry *e);
/* Removes entries/KEY when it is no whole entry of that key (damaged, debris, another key's), and
 * leaves it when it is (a writer may have published it since it was found broken): for an
 * entry that could not even be opened. */
SV_API sv_status sv_store_discard_broken(sv_store *s, const sv_key *key);
/* Removes an entry (atomically: readers holding files open keep reading them). */
SV_API sv_status sv_store_remove(sv_store *s, const sv_key *key);

typedef enum sv_store_kind {
  SV_STORE_VOLUME, /* a volume entry: entries/HEX */
  SV_STORE_INDEX   /* a surface index: indexes/HEX.svx */
} sv_store_kind;
typedef struct sv_store_item {
  sv_key key;
  int64_t bytes;       /* on disk */
  double last_used;    /* seconds since the epoch */
  int no_index;        /* debris under the key's name: no index (a broken write), or a plain file */
  sv_store_kind kind;
} sv_store_item;
/* Every entry, least recently used first, debris under an entry's name included (no_index).
 * *items is malloc'ed. */
SV_API sv_status sv_store_list(sv_store *s, sv_store_item **items, int *n);
/* Removes debris (what is in entries/ but is no entry, see sv_store_item.no_index), leftovers of
 * writers that are gone, then least recently used entries and surface indexes until the rest
 * take at most max_bytes. Reports what went (entries, indexes and debris). */
SV_API sv_status sv_store_gc(sv_store *s, int64_t max_bytes, int *removed, int64_t *freed);

/* Surface indexes (an isosurface's interval structure over the cells, a slice's cell bins): bytes
 * another module encodes, keyed by what they were built from (content hashes, so a changed mesh
 * or field is another key), kept in indexes/ beside the entries: written atomically (then the
 * least recently used go, as after an entry), listed, verified and evicted with them. */
SV_API sv_status sv_store_index_put(sv_store *s, const sv_key *key, const void *bytes, size_t n);
/* The bytes (malloc'ed) of index key, now the last to be evicted; SV_ERR_NOT_FOUND when there is
 * none, or a damaged one (its frame, size or checksum: removed, with a warning). */
SV_API sv_status sv_store_index_get(sv_store *s, const sv_key *key, void **bytes, size_t *n);
/* SV_ERR_CORRUPT (naming the file and what is wrong) for a damaged index; removes nothing. */
SV_API sv_status sv_store_index_verify(sv_store *s, const sv_key *key);
SV_API sv_status sv_store_index_remove(sv_store *s, const sv_key *key);
/* Every surface index (kind SV_STORE_INDEX), in no order; *items is malloc'ed. */
SV_API sv_status sv_store_index_list(sv_store *s, sv_store_item **items, int *n);

#ifdef __cplusplus
}
#endif
