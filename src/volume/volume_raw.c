/* A volume as one raw float32 lattice. */
#include "volume/volume_lattice.h"

#include "supervox/atomic_file.h"

#include <math.h>
#include <stdlib.h>

sv_status volume_lattice(const sv_volume *v, int ncomp, const char *path, float **out)
{
  *out = NULL;
  const sv_layout *l = v->layout;
  SV_CHECK(l->uniform, SV_ERR_ARG, "%s: a whole lattice needs an automatic layout (one lattice)", path);
  SV_CHECK(ncomp == 1 || v->gradients, SV_ERR_ARG, "%s: the volume has no gradients", path);
  const int64_t nx = l->global_dims[0], ny = l->global_dims[1], nz = l->global_dims[2], n = nx * ny * nz * ncomp;
  float *all = malloc(sizeof(float) * (size_t)n);
  SV_CHECK(all, SV_ERR_NOMEM, "out of memory for a %lldx%lldx%lld lattice", (long long)nx, (long long)ny, (long long)nz);
  for (int64_t i = 0; i < n; ++i)
    all[i] = NAN;
  for (int b = 0; b < v->nblocks; ++b) {
    const sv_supervoxel *s = &l->sv[v->blocks[b].supervoxel];
    const float *src = ncomp == 1 ? v->blocks[b].values : v->blocks[b].gradient;
    for (int64_t k = 0; src && k < s->dims[2]; ++k)
      for (int64_t j = 0; j < s->dims[1]; ++j)
        for (int64_t i = 0; i < s->dims[0]; ++i)
          for (int c = 0; c < ncomp; ++c)
            all[ncomp * ((s->offset[0] + i) + nx * ((s->offset[1] + j) + ny * (s->offset[2] + k))) + c] =
                src[ncomp * (i + s->dims[0] * (j + s->dims[1] * k)) + c];
  }
  *out = all;
  return SV_OK;
}

sv_status sv_volume_write_raw(const sv_volume *v, const char *path)
{
  float *all = NULL;
  SV_CALL(volume_lattice(v, 1, path, &all));
  const sv_layout *l = v->layout;
  const size_t bytes = sizeof(float) * (size_t)(l->global_dims[0] * l->global_dims[1] * l->global_dims[2]);
  sv_atomic_file *f = NULL;
  sv_status st = sv_atomic_open(&f, path);
  if (st == SV_OK)
    st = sv_atomic_write(f, all, bytes);
  if (st == SV_OK)
    st = sv_atomic_commit(&f);
  sv_atomic_abort(&f);
  free(all);
  return st;
}
