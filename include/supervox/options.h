/* supervox: option tables, the one vocabulary of the command line, control files, the server's
 * requests and in situ control files.
 *
 * A table of sv_option rows names each setting once (its long name, kind, target, default,
 * range and help): a command parses argv against it, a control file's or request's JSON keys
 * are looked up in it (underscores or dashes), so every setting has one meaning and one default
 * wherever it is given.
 */
#pragma once

#include "supervox/status.h"

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum sv_option_kind { SV_OPTION_FLAG, SV_OPTION_INT, SV_OPTION_INT64, SV_OPTION_DOUBLE, SV_OPTION_STRING } sv_option_kind;

typedef struct sv_option {
  const char *name;     /* long name, without "--" */
  char short_name;      /* 0 for none */
  sv_option_kind kind;
  void *target;         /* int*, int64_t*, double*, const char** */
  const char *def;      /* default, as text; NULL for none */
  const char *arg;      /* name of the value in --help ("N", "FILE") */
  const char *help;
  double min, max;      /* allowed range for numbers (min > max: unchecked) */
} sv_option;

/* Sets o's target from text: a flag is on for NULL, "1" or "true", off for "0" or "false"; any
 * other option needs a text (NULL, a JSON true, is refused); a string option keeps the pointer
 * (text must outlive the target). SV_ERR_ARG "--NAME expects ...", "... takes a value" or "... is
 * outside [min, max]" otherwise, the target unchanged. */
SV_API sv_status sv_option_set(const sv_option *o, const char *text);
/* Every row's default (a table ends with a row whose name is NULL). */
SV_API sv_status sv_options_set_defaults(const sv_option *table);
/* The row of long name `name` (underscores taken as dashes), or NULL. */
SV_API const sv_option *sv_option_find(const sv_option *table, const char *name);
/* The one of names[0..n) closest to word by edit distance (insertions, deletions, substitutions
 * and swaps of neighbours, any case), if near enough to be a slip (at most 1 for words of up to
 * 4 letters, 2 up to 8, 3 beyond); else NULL. For "did you mean ...?". */
SV_API const char *sv_closest_name(const char *word, const char *const *names, int n);
/* The table's values as set, an object of long names (flags only when set, strings only when
 * given), less the names in skip (NULL-terminated, may be NULL): what reproduces a run. */
struct cJSON;
SV_API struct cJSON *sv_options_json(const sv_option *table, const char *const *skip);

/* ---- JSON as options ----
 * A key is a long option (underscores or dashes); a value that is an array becomes
 * comma-separated ("eye": [1, 2, 3] is --eye 1,2,3), except size ([w, h] is WxH), resolution
 * and supervoxels ([a, b, c] is AxBxC); true is a flag, false leaves it out. A list of lists of
 * numbers is points, "v:a,v:a" ("opacity": [[-1, 0], [1, 0.8]] is -1:0,1:0.8). A list of
 * objects is key frames ("camera-path": [{"eye": [3, 0, 1], "fov": 30}, {"t": 1, ...}] is
 * "eye=3,0,1 fov=30; t=1 ..."). JSON may carry // and block comments. */

/* Called with each option's long name (dashes) and value as text (NULL: a flag that is true). */
typedef sv_status (*sv_option_visit)(const char *name, const char *value, void *user);
/* Visits the options of object o in order, leaving out false flags and the keys in skip
 * (NULL-terminated, may be NULL); stops at the first failure of visit. SV_ERR_ARG naming `where`
 * and the key for a value that is no option's (an object, a mixed array). */
SV_API sv_status sv_json_options(const struct cJSON *o, const char *where, const char *const *skip, sv_option_visit visit,
                                 void *user);
/* A JSON file (at most 64 MiB) with comments; SV_ERR_FORMAT naming the file and the line. */
SV_API sv_status sv_json_read_file(const char *path, struct cJSON **out);
/* The same from text (changed in place: comments become spaces); name goes into messages. */
SV_API sv_status sv_json_parse_text(char *text, const char *name, struct cJSON **out);

#ifdef __cplusplus
}
#endif
