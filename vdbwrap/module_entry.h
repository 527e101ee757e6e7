// Inside each module: how its entry point answers the library (see sv_module_abi.h).
#pragma once

#include "sv_module_abi.h"

// The one symbol a module exports.
#define SV_MODULE_EXPORT extern "C" __attribute__((visibility("default")))

// Keeps the library's table and gives it `table` when the ABIs agree; returns this ABI.
int sv_module_accept(int host_abi, const sv_module_host *library, const void *table, const void **api) noexcept;
