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

#include "json_options.h"
#include "supervox/files.h"
#include "supervox/log.h"

#include <cjson/cJSON.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static sv_status check_object(const cJSON *o, const char *what, const char *path)
{
  SV_CHECK(cJSON_IsObject(o), SV_ERR_FORMAT, "%s: %s must be an object", path, what);
  return SV_OK;
}

/* The keys with places of their own, not options. */
static const char *const control_own_keys[] = {"file", "images", "output", NULL};

int run_control(const char *path)
{
  cJSON *root = NULL;
  if (sv_json_read_file(path, &root) != SV_OK)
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
      json_argv b = {{NULL}, 0};
      sv_status st = cJSON_IsObject(im) && cJSON_IsString(output)
                         ? SV_OK
                         : sv_error(SV_ERR_FORMAT, "%s: an image needs \"output\" (a file name)", where);
      if (st == SV_OK && !(json_argv_push(&b, "render") && json_argv_push_path(&b, dir, file->valuestring) && json_argv_push(&b, "-o") &&
                           json_argv_push_path(&b, dir, output->valuestring)))
        st = sv_error(SV_ERR_RANGE, "%s: too many options", where);
      if (st == SV_OK && sv_same_file(path, b.argv[3]))
        st = sv_error(SV_ERR_ARG, "%s: \"output\" %s would replace the control file itself; not written", where,
                      b.argv[3]);
      /* later objects override earlier ones: the command line takes the last of an option */
      if (st == SV_OK && defaults)
        st = json_argv_options(&b, defaults, where, control_own_keys);
      if (st == SV_OK)
        st = json_argv_options(&b, ds, where, control_own_keys);
      if (st == SV_OK)
        st = json_argv_options(&b, im, where, control_own_keys);
      if (st != SV_OK) { /* a value that is no option's is a usage error, as on the command line */
        status = report_failure();
        if (st == SV_ERR_ARG)
          status = 2;
      } else {
        sv_progress_enable(0); /* each run's bar would overwrite the last */
        status = cmd_render(b.argc, b.argv);
        if (status)
          cli_say("supervox: stopped at %s\n", where);
      }
      json_argv_free(&b);
    }
  }
  cJSON_Delete(root);
  return status;
}
