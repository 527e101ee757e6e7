/* Input fingerprints: which files, as the file system identifies them. Content is hashed once
 * (sv_input_record_of) and recorded under the fingerprint; a file rewritten in any way changes
 * its ctime (which no user call can set back), so a stale record is never used. */
#include "supervox/store.h"

#include <errno.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#define XXH_STATIC_LINKING_ONLY /* XXH3_state_t on the stack */
#include <xxhash.h>

sv_status sv_input_fingerprint(const char *const *paths, int n, const char *field, int step, sv_key *out)
{
  XXH3_state_t s;
  XXH3_128bits_reset(&s);
  XXH3_128bits_update(&s, "inputs", 6);
  for (int i = 0; i < n; ++i) {
    char real[PATH_MAX];
    struct stat st;
    SV_CHECK(realpath(paths[i], real) && stat(real, &st) == 0, SV_ERR_IO, "%s: cannot stat: %s", paths[i],
             strerror(errno));
    const int64_t id[8] = {(int64_t)st.st_dev,       (int64_t)st.st_ino,        (int64_t)st.st_size,
                           (int64_t)st.st_mtim.tv_sec, (int64_t)st.st_mtim.tv_nsec, (int64_t)st.st_ctim.tv_sec,
                           (int64_t)st.st_ctim.tv_nsec, (int64_t)strlen(real)};
    XXH3_128bits_update(&s, id, sizeof id);
    XXH3_128bits_update(&s, real, strlen(real));
  }
  const int64_t tail[2] = {(int64_t)strlen(field), step};
  XXH3_128bits_update(&s, tail, sizeof tail);
  XXH3_128bits_update(&s, field, strlen(field));
  XXH128_canonical_t c;
  XXH128_canonicalFromHash(&c, XXH3_128bits_digest(&s));
  memcpy(out->bytes, c.digest, 16);
  return SV_OK;
}
