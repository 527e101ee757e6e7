/* What the store's files share. */
#pragma once

#include "supervox/store.h"

#include <limits.h>
#include <stddef.h>

struct sv_store {
  char dir[PATH_MAX];
  sv_store_options o;
};

/* entries/HEX */
sv_status store_entry_dir(const sv_store *s, const sv_key *key, char *buf, size_t cap);
/* Reads a whole file of at most max bytes (else SV_ERR_CORRUPT) into a malloc'ed buffer
 * (NUL-terminated, not counted in *size). */
sv_status store_read_file(const char *path, size_t max, char **buf, size_t *size);
/* Moves an entry directory into trash/ (atomically) and deletes it. */
sv_status store_remove_dir(const sv_store *s, const char *dir);
/* Removes a directory of plain files (one level). */
sv_status store_remove_tree(const char *dir);
/* A name unique to this process and call, for tmp/ and trash/. */
void store_unique_name(const char *stem, char *buf, size_t cap);
/* Bytes of the plain files in a directory. */
int64_t store_dir_bytes(const char *dir);
/* sv_store_gc that never removes entry `keep` (NULL: none). */
sv_status store_gc_except(sv_store *s, int64_t max_bytes, const sv_key *keep, int *removed, int64_t *freed);
