/* libFuzzer target: the VTK XML reader on arbitrary bytes. Any input must give a mesh that
 * passes validation or an error; never a crash, a hang or a leak. */
#include "io/readers.h"
#include "supervox/log.h"

#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
  sv_log_set_level(SV_LOG_QUIET);
  sv_bytes src;
  sv_bytes_open_memory(&src, data, size, "fuzz.vtu");
  sv_mesh *m = NULL;
  if (sv_read_vtu(&src, NULL, &m) == SV_OK) {
    if (sv_mesh_validate(m, "fuzz.vtu") != SV_OK)
      abort(); /* a reader must never return a mesh that fails validation */
    sv_mesh_destroy(&m);
  }
  return 0;
}
