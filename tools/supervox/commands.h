/* The subcommands of the supervox command. Each returns the process exit status:
 * 0 success, 1 failure (message printed), 2 usage error. */
#pragma once

#include "supervox/io.h"

int cmd_info(int argc, char **argv);
int cmd_probe(int argc, char **argv);
int cmd_gen(int argc, char **argv);
int cmd_partition(int argc, char **argv);
int cmd_resample(int argc, char **argv);
int cmd_store(int argc, char **argv);
int cmd_export(int argc, char **argv);
int cmd_render(int argc, char **argv);
int cmd_serve(int argc, char **argv);
int cmd_compare(int argc, char **argv);
int cmd_colormaps(int argc, char **argv);
int cmd_surface(int argc, char **argv);

/* supervox render CONTROL.json: every image a control file lists (tools/supervox/control.c). */
int run_control(const char *path);

/* --encoding raw|zlib|ascii; 0 after printing a usage error for cmd. */
int parse_encoding(const char *cmd, const char *text, sv_vtu_encoding *enc);

/* Prints "supervox: error: <last error>" and returns 1. */
int report_failure(void);
