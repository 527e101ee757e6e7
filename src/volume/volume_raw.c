/* A volume as one raw float32 lattice. */
#include "supervox/volume.h"

#include "supervox/atomic_file.h"

#include <math.h>
#include <stdlib.h>

sv_status sv_volume_write_raw(const sv_volume *v, const char *path)
{
  const sv_layout *l = v->layout;
  SV_CHECK(l->uniform, SV_ERR_ARG, "%s: a raw lattice needs an automatic layout (one lattice)", path);
  const int64_t nx = l->global_dims[0], ny = l->global_dims[1], nz = l->global_dims[2];
  float *all = malloc(sizeof(float) * (size_t)(nx * ny * nz));
  SV_CHECK(all, SV_ERR_NOMEM, "out of memory for a %lldx%lldx%lld lattice", (long long)nx, (long long)ny, (long long)nz);
  for (int64_t i = 0; i < nx * ny * nz; ++i)
    all[i] = NAN;
  for (int b = 0; b < v->nblocks; ++b) {
    const sv_supervoxel *s = &l->sv[v->blocks[b].supervoxel];
    for (int64_t k = 0; k < s->dims[2]; ++k)
      for (int64_t j = 0; j < s->dims[1]; ++j)
        for (int64_t i = 0; i < s->dims[0]; ++i)
          all[(s->offset[0] + i) + nx * ((s->offset[1] + j) + ny * (s->offset[2] + k))] =
              v->blocks[b].values[i + s->dims[0] * (j + s->dims[1] * k)];
  }
  sv_atomic_file *f = NULL;
  sv_status st = sv_atomic_open(&f, path);
  if (st == SV_OK)
    st = sv_atomic_write(f, all, sizeof(float) * (size_t)(nx * ny * nz));
  if (st == SV_OK)
    st = sv_atomic_commit(&f);
  sv_atomic_abort(&f);
  free(all);
  return st;
}

