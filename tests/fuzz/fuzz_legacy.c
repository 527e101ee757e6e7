/* libFuzzer target: the legacy VTK reader on arbitrary bytes. */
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
  sv_bytes_open_memory(&src, data, size, "fuzz.vtk");
  sv_mesh *m = NULL;
  if (sv_read_legacy(&src, NULL, &m) == SV_OK) {
    if (sv_mesh_validate(m, "fuzz.vtk") != SV_OK)
      abort();
    sv_mesh_destroy(&m);
  }
  return 0;
}
