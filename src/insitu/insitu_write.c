/* The simulation's mesh and fields as VTK files (sv_insitu_write, insitu.h). */
#include "insitu_impl.h"

#include "supervox/io.h"
#include "supervox/par.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

sv_status sv_insitu_write(sv_insitu *ctx, const char *path)
{
  SV_CHECK(ctx && path, SV_ERR_ARG, "sv_insitu_write: no context or no path");
  const char *dot = strrchr(path, '.');
  const int pvtu = dot && !strcmp(dot, ".pvtu");
  sv_status st = ctx->have_mesh ? SV_OK : sv_error(SV_ERR_ARG, "%s: no mesh given (sv_insitu_mesh)", path);
  if (st == SV_OK && !pvtu && !(dot && !strcmp(dot, ".vtu")))
    st = sv_error(SV_ERR_ARG, "%s: write a .pvtu (or, alone, a .vtu)", path);
  if (st == SV_OK && !pvtu && ctx->size > 1)
    st = sv_error(SV_ERR_ARG, "%s: over %d ranks the mesh is pieces: write a .pvtu", path, ctx->size);
  SV_CALL(ctx->size > 1 ? sv_par_agree(ctx->comm, st) : st);
  if (!pvtu)
    return sv_vtu_write(&ctx->mesh, path, SV_VTU_APPENDED);
  const int stem = (int)(dot - path);
  const char *slash = strrchr(path, '/');
  const char *base = slash ? slash + 1 : path;
  const int base_stem = (int)(dot - base);
  char file[4096];
  st = snprintf(file, sizeof file, "%.*s_%d.vtu", stem, path, ctx->rank) < (int)sizeof file
           ? sv_vtu_write(&ctx->mesh, file, SV_VTU_APPENDED)
           : sv_error(SV_ERR_ARG, "%s: name too long", path);
  SV_CALL(ctx->size > 1 ? sv_par_agree(ctx->comm, st) : st); /* every piece there before the .pvtu names them */
  if (ctx->rank == 0) {
    char **names = calloc((size_t)ctx->size, sizeof *names);
    st = names ? SV_OK : sv_error(SV_ERR_NOMEM, "%s: out of memory", path);
    for (int r = 0; st == SV_OK && r < ctx->size; ++r) {
      const size_t n = (size_t)base_stem + 32;
      if (!(names[r] = malloc(n)))
        st = sv_error(SV_ERR_NOMEM, "%s: out of memory", path);
      else
        snprintf(names[r], n, "%.*s_%d.vtu", base_stem, base, r);
    }
    if (st == SV_OK)
      st = sv_pvtu_write(path, &ctx->mesh, ctx->size, (const char *const *)names, ctx->ghost_array != NULL);
    for (int r = 0; names && r < ctx->size; ++r)
      free(names[r]);
    free(names);
  }
  return ctx->size > 1 ? sv_par_agree(ctx->comm, st) : st;
}
