/* What the store's files share. */
#pragma once

#include "supervox/store.h"

#include <limits.h>
#include <stddef.h>

struct sv_store {
  char dir[PATH_MAX];
  sv_store_options o;
  int refs; /* sv_store_retain */
};

/* entries/HEX */
sv_status store_entry_dir(const sv_store *s, const sv_key *key, char *buf, size_t cap);
/* Reads a whole file of at most max bytes (else SV_ERR_CORRUPT) into a malloc'ed buffer
 * (NUL-terminated, not counted in *size). */
sv_status store_read_file(const char *path, size_t max, char **buf, size_t *size);
/* Moves an entry directory into trash/ (atomically) and deletes it. */
sv_status store_remove_dir(const sv_store *s, const char *dir);
/* Removes a directory and what it holds (or a plain file), never following links. */
sv_status store_remove_tree(const char *dir);
/* A name unique to this process and call, for tmp/ and trash/: STEM.PID.N.NSEC@HOST, so a
 * later process can tell whose it is. */
void store_unique_name(const char *stem, char *buf, size_t cap);
/* This machine's name (truncated, "." and "@" replaced), for store_unique_name. */
void store_host_name(char *buf, size_t cap);

/* 1 when dir holds a whole entry of key: its index naming it, checksummed, its data file of the
 * size the index says (the voxels' own checksums are read on load). */
int store_entry_whole_at(const char *dir, const sv_key *key);

/* ---- cleanup.c: what interrupted writers leave ---- */
/* A writer's hold on its directory in tmp/: an exclusive flock for as long as it writes (the
 * fd, or -1 with a message). Closing the fd lets go. */
int store_tmp_hold(const char *dir);
/* Removes tmp/ directories whose writer is gone (their lock is free, and their process has
 * ended or they are older than a minute), trash/ leftovers, and input records' and surface
 * indexes' temporaries older than an hour. Never fails: what cannot be removed now is left for the next time. */
void store_remove_leftovers(sv_store *s);
/* Removes what is in entries/ but is no entry: names that are not keys, plain files, and
 * directories without an index. Counts them into *removed and *freed. */
sv_status store_remove_debris(sv_store *s, int *removed, int64_t *freed);
/* Bytes of the plain files in a directory. */
int64_t store_dir_bytes(const char *dir);
/* sv_store_gc that never removes entry or index `keep` (NULL: none), nor (keep_entries) any
 * volume entry. Surface indexes go first, then entries, each least recently used first. */
sv_status store_gc_except(sv_store *s, int64_t max_bytes, const sv_key *keep, int keep_entries, int *removed,
                          int64_t *freed);
