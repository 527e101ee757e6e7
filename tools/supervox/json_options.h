/* JSON objects as command-line options: the control file's and the server's way of saying what
 * a command line says. A key is a long option (underscores or dashes); a value that is an array
 * becomes comma-separated ("eye": [1, 2, 3] is --eye 1,2,3), except size ([w, h] is WxH),
 * resolution and supervoxels ([a, b, c] is AxBxC); true is a flag, false leaves it out. JSON
 * may carry // and block comments. A list of lists of numbers is points, "v:a,v:a"
 * ("opacity": [[-1, 0], [1, 0.8]] is --opacity -1:0,1:0.8). A list of objects is key frames
 * ("camera-path": [{"eye": [3, 0, 1], "fov": 30}, {"t": 1, ...}] is "eye=3,0,1 fov=30; t=1 ..."). */
#pragma once

#include "supervox/options.h"

#include <cjson/cJSON.h>
#include <stddef.h>

enum { JSON_ARGV_MAX = 256 };

/* An argument vector being built (argv[argc] is NULL); free it with json_argv_free. */
typedef struct json_argv {
  char *argv[JSON_ARGV_MAX + 1];
  int argc;
} json_argv;

void json_argv_free(json_argv *b);
/* Appends a copy of text; 0 when full or out of memory. */
int json_argv_push(json_argv *b, const char *text);
/* Appends dir/path (path itself when absolute or dir is empty); 0 when it cannot. */
int json_argv_push_path(json_argv *b, const char *dir, const char *path);
/* Appends the options of object o, leaving out the keys in skip (NULL-terminated, may be NULL).
 * SV_ERR_ARG naming `where` and the key for a value that is no option (an object, a mixed array). */
sv_status json_argv_options(json_argv *b, const cJSON *o, const char *where, const char *const *skip);
