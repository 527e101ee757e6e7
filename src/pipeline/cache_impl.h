/* The cache's side for sources: the input records it keeps beside the volumes, so a running
 * process finds a file's volume from the file's identity (fingerprint) without reading it. */
#pragma once

#include "supervox/pipeline.h"

/* SV_OK with *rec, or SV_ERR_NOT_FOUND. */
sv_status pl_cache_record_get(sv_cache *c, const sv_key *fingerprint, sv_input_record *rec);
void pl_cache_record_put(sv_cache *c, const sv_key *fingerprint, const sv_input_record *rec);
/* Another reference (a source keeps one); sv_cache_destroy drops one, the last frees the cache. */
sv_cache *pl_cache_retain(sv_cache *c);
