/* The supervox command's option tables: one table per subcommand drives parsing, defaults
 * and --help, so what --help prints is what the command does. */
#pragma once

#include "supervox/options.h"

#include <stdint.h>
#include <stdio.h>


typedef struct cli_command {
  const char *name;
  const char *usage;    /* "FILE [options]" */
  const char *summary;  /* one line */
  const char *details;  /* paragraphs after the options, or NULL */
  sv_option *options;  /* terminated by {0} */
  int min_args, max_args;
} cli_command;

/* Parses argv (argv[0] is the subcommand). Sets defaults first. Positional arguments are
 * returned in pos/npos. Returns 0 on success, 1 after printing help (exit 0), -1 on a usage
 * error (printed). */
int cli_parse(const cli_command *cmd, int argc, char **argv, char ***pos, int *npos);
void cli_print_help(const cli_command *cmd, FILE *out);
/* Prints to stderr on rank 0 only: usage errors, which every rank of an MPI job finds alike,
 * are said once. */
void cli_say(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
/* This thread's cli_say messages go into buf (cap bytes, NUL-terminated, cut when full) instead
 * of stderr, until cli_capture(NULL, 0): a server answers a bad request with what the command
 * line would have said. */
void cli_capture(char *buf, size_t cap);
