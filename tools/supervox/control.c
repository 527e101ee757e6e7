/* Batch control files: `supervox render CONTROL.json` runs what the file lists, as GeoFEM's
 * batch files did. JSON with // and block comments, one schema for the command line and (later)
 * the server: every key is a long option of `supervox render` (underscores or dashes), so
 * every setting has a command-line form and the same defaults.
 *
 *   {
 *     "defaults": { "size": [512, 512], "colormap": "viridis" },   // for every image
 *     "datasets": [
 *       { "file": "series.pvd", "field": "blob", "time_steps": "all", "resolution": 128,
 *         "images": [ { "output": "out/front.png", "azimuth": 0 },
 *                     { "output": "out/turn.png", "frames": 36, "opacity": "0:0,1:0.8" } ] }
 *     ]
 *   }
 *
 * A value that is an array becomes comma-separated ("eye": [1, 2, 3] is --eye 1,2,3), except
 * size ([w, h] is WxH), resolution and supervoxels ([a, b, c] is AxBxC); true is a flag, false
 * leaves it out; a relative file or output is relative to the control file's folder. Each
 * image is one `supervox render` run; a dataset's volume reaches its later images through the
 * volume store. */
#include "cli.h"
#include "commands.h"

#include "supervox/files.h"
#include "supervox/log.h"

#include <cjson/cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { MAX_ARGS = 256 };

typedef struct argv_builder {
  char *argv[MAX_ARGS + 1];
  int argc;
} argv_builder;

static void builder_free(argv_builder *b)
{
  for (int i = 0; i < b->argc; ++i)
    free(b->argv[i]);
  b->argc = 0;
}

static int push(argv_builder *b, const char *text)
{
  if (b->argc >= MAX_ARGS)
    return 0;
  b->argv[b->argc] = strdup(text);
  if (!b->argv[b->argc])
    return 0;
  b->argv[++b->argc] = NULL;
  return 1;
}

/* a path in the control file, relative to its folder */
static int push_path(argv_builder *b, const char *dir, const char *path)
{
  if (path[0] == '/' || !dir[0])
    return push(b, path);
  char buf[8192];
  if (snprintf(buf, sizeof buf, "%s/%s", dir, path) >= (int)sizeof buf)
    return 0;
  return push(b, buf);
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
  cJSON_ArrayForEach(x, v)
  {
    if (!cJSON_IsNumber(x))
      return 0;
    const int k = snprintf(buf + at, cap - at, "%s%.17g", i++ ? sep : "", x->valuedouble);
    if (k < 0 || (size_t)k >= cap - at)
      return 0;
    at += (size_t)k;
  }
  return i > 0;
}

/* The options of one object (not "file", "images", "output", which have their own places). */
static sv_status push_options(argv_builder *b, const cJSON *o, const char *where)
{
  const cJSON *v;
  cJSON_ArrayForEach(v, o)
  {
    const char *key = v->string;
    if (!strcmp(key, "file") || !strcmp(key, "images") || !strcmp(key, "output"))
      continue;
    char name[128], text[4096];
    SV_CHECK(snprintf(name, sizeof name, "--%s", key) < (int)sizeof name, SV_ERR_ARG, "%s: key '%s' too long", where,
             key);
    for (char *p = name + 2; *p; ++p)
      *p = *p == '_' ? '-' : *p;
    if (cJSON_IsBool(v)) {
      if (cJSON_IsTrue(v))
        SV_CHECK(push(b, name), SV_ERR_RANGE, "%s: too many options", where);
      continue;
    }
    SV_CHECK(value_text(key, v, text, sizeof text), SV_ERR_ARG,
             "%s: \"%s\" must be a string, a number, true/false or an array of numbers", where, key);
    SV_CHECK(push(b, name) && push(b, text), SV_ERR_RANGE, "%s: too many options", where);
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

static sv_status read_control(const char *path, cJSON **out)
{
  char *text = NULL;
  size_t n = 0;
  SV_CALL(sv_read_whole_file(path, (size_t)64 << 20, &text, &n));
  blank_comments(text);
  cJSON *root = cJSON_Parse(text);
  if (!root) {
    const char *err = cJSON_GetErrorPtr();
    long line = 1;
    for (const char *p = text; err && p < err && *p; ++p)
      line += *p == '\n';
    free(text);
    return sv_error(SV_ERR_FORMAT, "%s: line %ld: not JSON (comments // and /* */ are allowed)", path, line);
  }
  free(text);
  *out = root;
  return SV_OK;
}

static sv_status check_object(const cJSON *o, const char *what, const char *path)
{
  SV_CHECK(cJSON_IsObject(o), SV_ERR_FORMAT, "%s: %s must be an object", path, what);
  return SV_OK;
}

int run_control(const char *path)
{
  cJSON *root = NULL;
  if (read_control(path, &root) != SV_OK)
    return report_failure();
  char dir[4096] = "";
  const char *slash = strrchr(path, '/');
  if (slash)
    snprintf(dir, sizeof dir, "%.*s", (int)(slash - path), path);
  const cJSON *defaults = cJSON_GetObjectItemCaseSensitive(root, "defaults");
  const cJSON *datasets = cJSON_GetObjectItemCaseSensitive(root, "datasets");
  int status = 0;
  if ((defaults && check_object(defaults, "\"defaults\"", path) != SV_OK) || check_object(root, "the file", path) != SV_OK) {
    status = report_failure();
  } else if (!cJSON_IsArray(datasets) || cJSON_GetArraySize(datasets) == 0) {
    sv_error(SV_ERR_FORMAT, "%s: \"datasets\" must be a list of datasets", path);
    status = report_failure();
  }
  for (int d = 0; !status && d < cJSON_GetArraySize(datasets); ++d) {
    const cJSON *ds = cJSON_GetArrayItem(datasets, d);
    const cJSON *file = cJSON_GetObjectItemCaseSensitive(ds, "file"), *images = cJSON_GetObjectItemCaseSensitive(ds, "images");
    char where[128];
    snprintf(where, sizeof where, "%s: datasets[%d]", path, d);
    if (!cJSON_IsObject(ds) || !cJSON_IsString(file) || !cJSON_IsArray(images) || cJSON_GetArraySize(images) == 0) {
      sv_error(SV_ERR_FORMAT, "%s: a dataset needs \"file\" (a string) and \"images\" (a list)", where);
      status = report_failure();
      break;
    }
    for (int i = 0; !status && i < cJSON_GetArraySize(images); ++i) {
      const cJSON *im = cJSON_GetArrayItem(images, i);
      const cJSON *output = cJSON_GetObjectItemCaseSensitive(im, "output");
      snprintf(where, sizeof where, "%s: datasets[%d].images[%d]", path, d, i);
      argv_builder b = {{NULL}, 0};
      sv_status st = cJSON_IsObject(im) && cJSON_IsString(output)
                         ? SV_OK
                         : sv_error(SV_ERR_FORMAT, "%s: an image needs \"output\" (a file name)", where);
      if (st == SV_OK && !(push(&b, "render") && push_path(&b, dir, file->valuestring) && push(&b, "-o") &&
                           push_path(&b, dir, output->valuestring)))
        st = sv_error(SV_ERR_RANGE, "%s: too many options", where);
      if (st == SV_OK && sv_same_file(path, b.argv[3]))
        st = sv_error(SV_ERR_ARG, "%s: \"output\" %s would replace the control file itself; not written", where,
                      b.argv[3]);
      /* later objects override earlier ones: the command line takes the last of an option */
      if (st == SV_OK && defaults)
        st = push_options(&b, defaults, where);
      if (st == SV_OK)
        st = push_options(&b, ds, where);
      if (st == SV_OK)
        st = push_options(&b, im, where);
      if (st != SV_OK) {
        status = report_failure();
      } else {
        sv_progress_enable(0); /* each run's bar would overwrite the last */
        status = cmd_render(b.argc, b.argv);
        if (status)
          cli_say("supervox: stopped at %s\n", where);
      }
      builder_free(&b);
    }
  }
  cJSON_Delete(root);
  return status;
}
