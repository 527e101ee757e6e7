/* JSON objects as command-line options (json_options.h). */
#include "json_options.h"

#include "supervox/options.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void json_argv_free(json_argv *b)
{
  for (int i = 0; i < b->argc; ++i)
    free(b->argv[i]);
  b->argc = 0;
}

int json_argv_push(json_argv *b, const char *text)
{
  if (b->argc >= JSON_ARGV_MAX)
    return 0;
  b->argv[b->argc] = strdup(text);
  if (!b->argv[b->argc])
    return 0;
  b->argv[++b->argc] = NULL;
  return 1;
}

int json_argv_push_path(json_argv *b, const char *dir, const char *path)
{
  if (path[0] == '/' || !dir[0])
    return json_argv_push(b, path);
  char buf[8192];
  if (snprintf(buf, sizeof buf, "%s/%s", dir, path) >= (int)sizeof buf)
    return 0;
  return json_argv_push(b, buf);
}

static sv_status push_option(const char *name, const char *value, void *user)
{
  json_argv *b = user;
  char flag[160];
  SV_CHECK(snprintf(flag, sizeof flag, "--%s", name) < (int)sizeof flag, SV_ERR_ARG, "key '%s' too long", name);
  SV_CHECK(json_argv_push(b, flag) && (!value || json_argv_push(b, value)), SV_ERR_RANGE, "too many options");
  return SV_OK;
}

sv_status json_argv_options(json_argv *b, const cJSON *o, const char *where, const char *const *skip)
{
  const sv_status st = sv_json_options(o, where, skip, push_option, b);
  if (st == SV_ERR_RANGE)
    return sv_error(SV_ERR_RANGE, "%s: too many options", where);
  return st;
}
