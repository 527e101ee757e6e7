// Inside each module: the library functions it calls (sv_error, the atomic files, ...) are the
// library's own, reached through the table it passed to SV_MODULE_ENTRY (sv_module_abi.h), so
// an error recorded here is the caller's sv_last_error(). Hidden, like everything in a module
// but the entry point.
#include "module_entry.h"

#include <cstdarg>

namespace {
const sv_module_host *host = nullptr;
}

extern "C" {

#define SV_X_(ret, name, params, args) \
  ret name params { return host->name args; }
SV_MODULE_HOST_FUNCTIONS(SV_X_)
#undef SV_X_

sv_status sv_error(sv_status code, const char *fmt, ...)
{
  va_list ap;
  va_start(ap, fmt);
  const sv_status st = host->sv_verror(code, fmt, ap);
  va_end(ap);
  return st;
}

} // extern "C"

int sv_module_accept(int host_abi, const sv_module_host *library, const void *table, const void **api) noexcept
{
  *api = nullptr;
  if (host_abi != SV_MODULE_ABI || !library)
    return SV_MODULE_ABI;
  host = library;
  *api = table;
  return SV_MODULE_ABI;
}
