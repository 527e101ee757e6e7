#include "outputs.h"

#include "supervox/atomic_file.h"
#include "supervox/files.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

void cli_inputs_add(cli_inputs *in, const char *path)
{
  if (path && in->nfiles < (int)(sizeof in->files / sizeof in->files[0]))
    in->files[in->nfiles++] = path;
}

void cli_inputs_add_dataset(cli_inputs *in, const char *path, const sv_read_options *o)
{
  sv_dataset *ds = NULL;
  if (in->ndatasets < (int)(sizeof in->datasets / sizeof in->datasets[0]) && sv_dataset_open(path, o, &ds) == SV_OK)
  {
    in->dataset_paths[in->ndatasets] = path;
    in->datasets[in->ndatasets++] = ds;
  } else {
    sv_error_clear(); /* reading it later says what is wrong with it */
    cli_inputs_add(in, path);
  }
}

void cli_inputs_free(cli_inputs *in)
{
  for (int i = 0; i < in->ndatasets; ++i)
    sv_dataset_destroy(&in->datasets[i]);
  memset(in, 0, sizeof *in);
}

sv_status cli_output_check(const cli_inputs *in, const char *out)
{
  for (int i = 0; i < in->nfiles; ++i)
    SV_CHECK(!sv_same_file(in->files[i], out), SV_ERR_ARG, "%s: would replace the input %s; not written", out,
             in->files[i]);
  for (int i = 0; i < in->ndatasets; ++i)
    SV_CHECK(!sv_dataset_uses_file(in->datasets[i], out), SV_ERR_ARG, "%s: would replace %s %s; not written", out,
             sv_same_file(in->dataset_paths[i], out) ? "the input" : "a file of the input", in->dataset_paths[i]);
  SV_CALL(sv_check_replaceable(out));
  /* its folder, before the work rather than after it */
  char dir[4096];
  const char *slash = strrchr(out, '/');
  snprintf(dir, sizeof dir, "%.*s", slash ? (int)(slash - out) + (slash == out) : 1, slash ? out : ".");
  SV_CHECK(access(dir, W_OK) == 0, SV_ERR_IO, "%s: cannot write into %s: %s", out, dir, strerror(errno));
  return SV_OK;
}

sv_status cli_output_check_of(const char *input, int allow_outside_pieces, const char *out)
{
  cli_inputs in = {0};
  cli_inputs_add_dataset(&in, input, &(sv_read_options){.allow_outside_pieces = allow_outside_pieces});
  const sv_status st = cli_output_check(&in, out);
  cli_inputs_free(&in);
  return st;
}
