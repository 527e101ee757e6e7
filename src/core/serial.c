#include "core/serial.h"

static uint64_t last = 0;

uint64_t sv_serial_next(void) { return __atomic_add_fetch(&last, 1, __ATOMIC_RELAXED); }
