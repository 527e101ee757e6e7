/* libFuzzer target: collection files (.pvtu, .pvd) on arbitrary bytes, opened as a dataset from
 * a file in a folder of its own. Never a crash, a hang or a leak; and a dataset that opens
 * names no piece or step outside that folder (absolute paths and paths climbing out of it are
 * refused: issue 13), nor the same piece twice. */
#include "supervox/io.h"
#include "supervox/log.h"

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* Depth below the start of rel after "." and ".." (lexically); -1 once it climbs above. */
static int depth_of(const char *rel)
{
  int depth = 0;
  for (const char *p = rel; *p;) {
    const char *q = strchr(p, '/');
    const size_t n = q ? (size_t)(q - p) : strlen(p);
    if (n == 2 && p[0] == '.' && p[1] == '.') {
      if (--depth < 0)
        return -1;
    } else if (n > 0 && !(n == 1 && p[0] == '.')) {
      ++depth;
    }
    p += n + (q != NULL);
  }
  return depth;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
  static char dir[64] = "";
  if (!dir[0]) {
    snprintf(dir, sizeof dir, "%s/svfuzz-XXXXXX", getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp");
    if (!mkdtemp(dir))
      abort();
  }
  sv_log_set_level(SV_LOG_QUIET);
  char path[128];
  snprintf(path, sizeof path, "%s/input", dir);
  FILE *f = fopen(path, "wb");
  if (!f || fwrite(data, 1, size, f) != size || fclose(f) != 0)
    abort();
  sv_dataset *ds = NULL;
  if (sv_dataset_open(path, NULL, &ds) == SV_OK) {
    const size_t n = strlen(dir);
    for (int s = 0; s < sv_dataset_steps(ds); ++s)
      for (int p = 0; p < sv_dataset_pieces(ds, s); ++p) {
        const char *piece = sv_dataset_piece_path(ds, s, p);
        if (strncmp(piece, dir, n) || piece[n] != '/' || depth_of(piece + n + 1) < 1)
          abort(); /* a piece outside the collection's folder was let through */
        for (int q = 0; q < p && !strcmp(sv_dataset_kind(ds), "pvtu"); ++q)
          if (!strcmp(piece, sv_dataset_piece_path(ds, s, q)))
            abort(); /* the same piece twice */
      }
    sv_dataset_destroy(&ds);
  }
  return 0;
}
