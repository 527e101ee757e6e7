/* JSON objects as options, and JSON files with comments (options.h). */
#include "supervox/options.h"

#include "supervox/files.h"

#include <cjson/cJSON.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Appends printf text at buf[*at]; 0 when it does not fit cap. */
__attribute__((format(printf, 4, 5))) static int append(char *buf, size_t cap, size_t *at, const char *fmt, ...)
{
  va_list ap;
  va_start(ap, fmt);
  const int k = vsnprintf(buf + *at, cap - *at, fmt, ap);
  va_end(ap);
  if (k < 0 || (size_t)k >= cap - *at)
    return 0;
  *at += (size_t)k;
  return 1;
}

/* One key's value as option text; 0 when it cannot be one (nested objects, mixed arrays). */
static int value_text(const char *key, const cJSON *v, char *buf, size_t cap)
{
  if (cJSON_IsString(v))
    return snprintf(buf, cap, "%s", v->valuestring) < (int)cap;
  if (cJSON_IsNumber(v))
    return snprintf(buf, cap, "%.17g", v->valuedouble) < (int)cap;
  if (!cJSON_IsArray(v))
    return 0;
  const char *sep = !strcmp(key, "size") || !strcmp(key, "resolution") || !strcmp(key, "supervoxels") ? "x" : ",";
  size_t at = 0;
  buf[0] = '\0';
  const cJSON *x;
  int i = 0;
  const int frames = cJSON_IsObject(v->child); /* key frames, all of them, or none */
  cJSON_ArrayForEach(x, v)
  {
    if (frames != cJSON_IsObject(x))
      return 0; /* a mixed array */
    const cJSON *y;
    int j = 0;
    if (frames) { /* key frames: [{"eye": [3, 0, 1], "fov": 30}, ...] is "eye=3,0,1 fov=30; ..." */
      cJSON_ArrayForEach(y, x)
      {
        char part[1024];
        if (cJSON_IsObject(y) || !value_text("", y, part, sizeof part) ||
            !append(buf, cap, &at, "%s%s=%s", j++ ? " " : i ? "; " : "", y->string, part))
          return 0;
      }
    } else if (cJSON_IsArray(x)) { /* points: [[-1, 0], [0.5, 0.3]] is -1:0,0.5:0.3 (opacity) */
      cJSON_ArrayForEach(y, x)
      {
        if (!cJSON_IsNumber(y) || !append(buf, cap, &at, "%s%.17g", j++ ? ":" : i ? "," : "", y->valuedouble))
          return 0;
      }
    } else { /* a list of numbers */
      if (!cJSON_IsNumber(x) || !append(buf, cap, &at, "%s%.17g", i ? sep : "", x->valuedouble))
        return 0;
      j = 1;
    }
    if (j == 0)
      return 0; /* an empty key frame or point */
    ++i;
  }
  return i > 0;
}

static int skipped(const char *key, const char *const *skip)
{
  for (; skip && *skip; ++skip)
    if (!strcmp(key, *skip))
      return 1;
  return 0;
}

sv_status sv_json_options(const cJSON *o, const char *where, const char *const *skip, sv_option_visit visit, void *user)
{
  const cJSON *v;
  cJSON_ArrayForEach(v, o)
  {
    const char *key = v->string;
    if (skipped(key, skip))
      continue;
    char name[128], text[16384];
    SV_CHECK(snprintf(name, sizeof name, "%s", key) < (int)sizeof name, SV_ERR_ARG, "%s: key '%s' too long", where, key);
    for (char *p = name; *p; ++p)
      *p = *p == '_' ? '-' : *p;
    if (cJSON_IsBool(v)) {
      if (cJSON_IsTrue(v))
        SV_CALL(visit(name, NULL, user));
      continue;
    }
    SV_CHECK(value_text(key, v, text, sizeof text), SV_ERR_ARG,
             "%s: \"%s\" must be a string, a number, true/false, an array of numbers, of points or of key frames", where, key);
    SV_CALL(visit(name, text, user));
  }
  return SV_OK;
}

/* Comments turned into spaces, outside strings, newlines kept: the parser's error position is
 * then a place in the file as written. */
static void blank_comments(char *t)
{
  int in_string = 0;
  for (char *p = t; *p; ++p) {
    if (in_string) {
      if (*p == '\\' && p[1])
        ++p;
      else if (*p == '"')
        in_string = 0;
    } else if (*p == '"') {
      in_string = 1;
    } else if (p[0] == '/' && p[1] == '/') {
      for (; *p && *p != '\n'; ++p)
        *p = ' ';
      if (!*p)
        break;
    } else if (p[0] == '/' && p[1] == '*') {
      p[0] = p[1] = ' '; /* the opening pair first: in slash-star-slash the star opens, it does not close */
      for (p += 2; *p && !(p[0] == '*' && p[1] == '/'); ++p)
        *p = *p == '\n' ? '\n' : ' ';
      if (!*p)
        break;
      p[0] = p[1] = ' ';
      ++p;
    }
  }
}

sv_status sv_json_parse_text(char *text, const char *name, cJSON **out)
{
  *out = NULL;
  blank_comments(text);
  cJSON *root = cJSON_Parse(text);
  if (!root) {
    const char *err = cJSON_GetErrorPtr();
    long line = 1;
    for (const char *p = text; err && p < err && *p; ++p)
      line += *p == '\n';
    return sv_error(SV_ERR_FORMAT, "%s: line %ld: not JSON (comments // and /* */ are allowed)", name, line);
  }
  *out = root;
  return SV_OK;
}

sv_status sv_json_read_file(const char *path, cJSON **out)
{
  char *text = NULL;
  size_t n = 0;
  SV_CALL(sv_read_whole_file(path, (size_t)64 << 20, &text, &n));
  const sv_status st = sv_json_parse_text(text, path, out);
  free(text);
  return st;
}
