/* Numbers unique within the process, for telling objects apart where an address may be reused
 * (a freed source and a new one at the same place). Thread safe. */
#pragma once

#include <stdint.h>

uint64_t sv_serial_next(void);
