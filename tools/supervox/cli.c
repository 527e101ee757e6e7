#include "cli.h"
#include "cli_mpi.h"

#include <getopt.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

/* o's value from text, or a usage error said as the command says it. */
static int set_value(const cli_command *cmd, const sv_option *o, const char *text)
{
  if (sv_option_set(o, text) == SV_OK)
    return 0;
  cli_say("supervox %s: %s\n", cmd->name, sv_last_error());
  return -1;
}

void cli_print_help(const cli_command *cmd, FILE *out)
{
  fprintf(out, "usage: supervox %s %s\n\n%s\n\noptions:\n", cmd->name, cmd->usage, cmd->summary);
  for (const sv_option *o = cmd->options; o && o->name; ++o) {
    char left[96];
    if (o->kind == SV_OPTION_FLAG)
      snprintf(left, sizeof left, "%s%c%s--%s", o->short_name ? "-" : "", o->short_name ? o->short_name : ' ',
               o->short_name ? ", " : "  ", o->name);
    else
      snprintf(left, sizeof left, "%s%c%s--%s %s", o->short_name ? "-" : "", o->short_name ? o->short_name : ' ',
               o->short_name ? ", " : "  ", o->name, o->arg ? o->arg : "VALUE");
    fprintf(out, "  %-28s %s", left, o->help);
    if (o->def && o->kind != SV_OPTION_FLAG)
      fprintf(out, " (default %s)", o->def);
    fputc('\n', out);
  }
  fprintf(out, "  %-28s %s\n", "-h, --help", "show this help");
  if (cmd->details)
    fprintf(out, "\n%s\n", cmd->details);
}

/* " (did you mean --NAME?)" for an unknown long option given as arg ("--rnage" or "--rnage=1,2"),
 * or "" when none is near. */
static void suggest_option(const cli_command *cmd, const char *arg, char *out, size_t cap)
{
  out[0] = '\0';
  if (strncmp(arg, "--", 2) != 0)
    return;
  char word[64];
  snprintf(word, sizeof word, "%.*s", (int)strcspn(arg + 2, "="), arg + 2);
  const char *names[256];
  int n = 0;
  for (const sv_option *o = cmd->options; o && o->name && n < 255; ++o)
    names[n++] = o->name;
  names[n++] = "help";
  const char *best = sv_closest_name(word, names, n);
  if (best)
    snprintf(out, cap, "; did you mean --%s?", best);
}

int cli_parse(const cli_command *cmd, int argc, char **argv, char ***pos, int *npos)
{
  int n = 0;
  for (const sv_option *o = cmd->options; o && o->name; ++o)
    ++n;
  struct option *lo = calloc((size_t)n + 2, sizeof *lo);
  char **given = malloc(sizeof(char *) * ((size_t)argc + 1)); /* argv as given: getopt permutes it */
  if (!lo || !given) {
    free(lo);
    free(given);
    cli_say("supervox %s: out of memory\n", cmd->name);
    return -1;
  }
  memcpy(given, argv, sizeof(char *) * (size_t)argc);
  char shorts[128] = "h";
  size_t ns = 1;
  for (int i = 0; i < n; ++i) {
    const sv_option *o = &cmd->options[i];
    if (o->def && set_value(cmd, o, o->def) != 0) {
      free(lo);
      free(given);
      return -1;
    }
    lo[i] = (struct option){o->name, o->kind == SV_OPTION_FLAG ? no_argument : required_argument, NULL, 256 + i};
    if (o->short_name && ns + 3 < sizeof shorts) {
      shorts[ns++] = o->short_name;
      if (o->kind != SV_OPTION_FLAG)
        shorts[ns++] = ':';
    }
  }
  lo[n] = (struct option){"help", no_argument, NULL, 'h'};
  shorts[ns] = '\0';
  optind = 0; /* 0, not 1: glibc then resets its state inside a cluster of short options too */
  opterr = 0;
  int result = 0;
  for (;;) {
    int c = getopt_long(argc, argv, shorts, lo, NULL);
    if (c == -1)
      break;
    if (c == 'h') {
      if (cli_mpi_get()->rank == 0)
        cli_print_help(cmd, stdout);
      result = 1;
      break;
    }
    const sv_option *o = NULL;
    if (c >= 256)
      o = &cmd->options[c - 256];
    for (int i = 0; !o && i < n; ++i)
      if (cmd->options[i].short_name == c)
        o = &cmd->options[i];
    if (!o) {
      if (optopt && optopt < 256)
        cli_say("supervox %s: unknown or incomplete option '-%c' (see --help)\n", cmd->name, optopt);
      else {
        char hint[96];
        suggest_option(cmd, argv[optind - 1], hint, sizeof hint);
        cli_say("supervox %s: unknown or incomplete option '%s'%s (see --help)\n", cmd->name, argv[optind - 1], hint);
      }
      result = -1;
      break;
    }
    if (set_value(cmd, o, o->kind == SV_OPTION_FLAG ? NULL : optarg) != 0) {
      result = -1;
      break;
    }
  }
  free(lo);
  if (result != 0) {
    free(given);
    return result;
  }
  *pos = argv + optind;
  *npos = argc - optind;
  if (*npos > cmd->max_args) {
    /* getopt moved the arguments; in the order given, what came before the first extra one */
    const char *extra = (*pos)[cmd->max_args], *before = NULL;
    for (int i = 1; i < argc; ++i)
      if (given[i] == extra)
        before = given[i - 1];
    const sv_option *flag = NULL;
    for (const sv_option *o = cmd->options; before && !strncmp(before, "--", 2) && o->name; ++o)
      if (o->kind == SV_OPTION_FLAG && !strcmp(before + 2, o->name))
        flag = o;
    if (flag)
      cli_say("supervox %s: %s takes no value, but '%s' follows it (a flag: give it alone, or true in a control "
              "file)\n", cmd->name, before, extra);
    else
      cli_say("supervox %s: unexpected argument '%s'; expected %s (see --help)\n", cmd->name, extra, cmd->usage);
    free(given);
    return -1;
  }
  free(given);
  if (*npos < cmd->min_args) {
    cli_say("supervox %s: expected %s (see --help)\n", cmd->name, cmd->usage);
    return -1;
  }
  return 0;
}

static _Thread_local char *capture_buf; /* cli_capture: messages into a buffer, not stderr */
static _Thread_local size_t capture_cap;

void cli_capture(char *buf, size_t cap)
{
  capture_buf = cap ? buf : NULL;
  capture_cap = cap;
  if (capture_buf)
    capture_buf[0] = '\0';
}

void cli_say(const char *fmt, ...)
{
  va_list ap;
  va_start(ap, fmt);
  if (capture_buf) { /* every rank: a server answers with the message, rank 0 sends it */
    const size_t at = strlen(capture_buf);
    if (at + 1 < capture_cap)
      vsnprintf(capture_buf + at, capture_cap - at, fmt, ap);
  } else if (cli_mpi_get()->rank == 0) {
    vfprintf(stderr, fmt, ap);
  }
  va_end(ap);
}
