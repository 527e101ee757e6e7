/* Option tables: values from text, defaults, lookup by name (options.h). */
#include "supervox/options.h"

#include <cjson/cJSON.h>
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

sv_status sv_option_set(const sv_option *o, const char *text)
{
  char *end;
  errno = 0;
  switch (o->kind) {
  case SV_OPTION_FLAG: /* on (no value, 1, true) or off (0, false): nothing else means either */
    SV_CHECK(!text || !strcmp(text, "1") || !strcmp(text, "0") || !strcmp(text, "true") || !strcmp(text, "false"),
             SV_ERR_ARG, "--%s is a flag: true or false, not '%s'", o->name, text);
    *(int *)o->target = !text || !strcmp(text, "1") || !strcmp(text, "true");
    return SV_OK;
  case SV_OPTION_STRING:
    SV_CHECK(text, SV_ERR_ARG, "--%s takes a value (%s), not true", o->name, o->arg ? o->arg : "text");
    *(const char **)o->target = text;
    return SV_OK;
  case SV_OPTION_INT:
  case SV_OPTION_INT64: {
    SV_CHECK(text, SV_ERR_ARG, "--%s takes a value (an integer), not true", o->name);
    long long v = strtoll(text, &end, 10);
    if (end == text || *end != '\0' || errno) {
      /* "2e6" for counts: exact integers written in floating form */
      const double d = strtod(text, &end);
      SV_CHECK(end != text && *end == '\0' && d == floor(d) && fabs(d) <= 9e18, SV_ERR_ARG,
               "--%s expects an integer, not '%s'", o->name, text);
      v = (long long)d;
    }
    SV_CHECK(!(o->min <= o->max && (v < o->min || v > o->max)), SV_ERR_ARG, "--%s %lld is outside [%.15g, %.15g]",
             o->name, v, o->min, o->max);
    if (o->kind == SV_OPTION_INT)
      *(int *)o->target = (int)v;
    else
      *(int64_t *)o->target = v;
    return SV_OK;
  }
  case SV_OPTION_DOUBLE: {
    SV_CHECK(text, SV_ERR_ARG, "--%s takes a value (a number), not true", o->name);
    const double v = strtod(text, &end);
    SV_CHECK(end != text && *end == '\0' && isfinite(v), SV_ERR_ARG, "--%s expects a finite number, not '%s'", o->name,
             text);
    SV_CHECK(!(o->min <= o->max && (v < o->min || v > o->max)), SV_ERR_ARG, "--%s %g is outside [%g, %g]", o->name, v,
             o->min, o->max);
    *(double *)o->target = v;
    return SV_OK;
  }
  }
  return sv_error(SV_ERR_ARG, "--%s: an option of no known kind", o->name);
}

sv_status sv_options_set_defaults(const sv_option *table)
{
  for (const sv_option *o = table; o && o->name; ++o)
    if (o->def)
      SV_CALL(sv_option_set(o, o->def));
  return SV_OK;
}

const sv_option *sv_option_find(const sv_option *table, const char *name)
{
  for (const sv_option *o = table; o && o->name; ++o) {
    const char *a = o->name, *b = name;
    for (; *a && (*a == *b || (*a == '-' && *b == '_')); ++a, ++b) {
    }
    if (!*a && !*b)
      return o;
  }
  return NULL;
}

/* Optimal string alignment distance, case-insensitive; words longer than 63 are not compared. */
static int edit_distance(const char *a, const char *b)
{
  const size_t na = strlen(a), nb = strlen(b);
  if (na > 63 || nb > 63)
    return 1 << 20;
  int d[64][64];
  for (size_t i = 0; i <= na; ++i)
    d[i][0] = (int)i;
  for (size_t j = 0; j <= nb; ++j)
    d[0][j] = (int)j;
  for (size_t i = 1; i <= na; ++i)
    for (size_t j = 1; j <= nb; ++j) {
      const int same = tolower((unsigned char)a[i - 1]) == tolower((unsigned char)b[j - 1]);
      int v = d[i - 1][j - 1] + !same;
      v = d[i - 1][j] + 1 < v ? d[i - 1][j] + 1 : v;
      v = d[i][j - 1] + 1 < v ? d[i][j - 1] + 1 : v;
      if (i > 1 && j > 1 && tolower((unsigned char)a[i - 1]) == tolower((unsigned char)b[j - 2]) &&
          tolower((unsigned char)a[i - 2]) == tolower((unsigned char)b[j - 1]) && d[i - 2][j - 2] + 1 < v)
        v = d[i - 2][j - 2] + 1; /* two neighbours swapped */
      d[i][j] = v;
    }
  return d[na][nb];
}

const char *sv_closest_name(const char *word, const char *const *names, int n)
{
  const size_t len = strlen(word);
  const int limit = len <= 4 ? 1 : len <= 8 ? 2 : 3;
  const char *best = NULL;
  int best_d = limit + 1;
  for (int i = 0; i < n; ++i) {
    const int dist = edit_distance(word, names[i]);
    if (dist < best_d) {
      best_d = dist;
      best = names[i];
    }
  }
  return best;
}

cJSON *sv_options_json(const sv_option *table, const char *const *skip)
{
  cJSON *o = cJSON_CreateObject();
  for (const sv_option *r = table; o && r->name; ++r) {
    int skipped = 0;
    for (int i = 0; skip && skip[i] && !skipped; ++i)
      skipped = !strcmp(skip[i], r->name);
    if (skipped)
      continue;
    switch (r->kind) {
    case SV_OPTION_FLAG:
      if (*(const int *)r->target)
        cJSON_AddTrueToObject(o, r->name);
      break;
    case SV_OPTION_INT:
      cJSON_AddNumberToObject(o, r->name, *(const int *)r->target);
      break;
    case SV_OPTION_INT64:
      cJSON_AddNumberToObject(o, r->name, (double)*(const int64_t *)r->target);
      break;
    case SV_OPTION_DOUBLE:
      cJSON_AddNumberToObject(o, r->name, *(const double *)r->target);
      break;
    case SV_OPTION_STRING:
      if (*(const char *const *)r->target)
        cJSON_AddStringToObject(o, r->name, *(const char *const *)r->target);
      break;
    }
  }
  return o;
}
