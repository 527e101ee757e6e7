// What the vdbwrap translation units share: the handle and the exception guard.
#pragma once

#include "sv_vdb.h"

#include <openvdb/openvdb.h>

#include <new>
#include <string>

struct sv_vdb_grid {
  openvdb::GridBase::Ptr base;
  openvdb::FloatGrid::Ptr f;  // exactly one of f and v is set
  openvdb::Vec3SGrid::Ptr v;
  std::string name;           // getName() returns a temporary: keep a copy for the C side
};

namespace svvdb {

// Runs f, turning every exception into a status with a message that starts with `what`.
template <class F> sv_status guarded(const char *what, F &&f)
{
  try {
    return f();
  } catch (const std::bad_alloc &) {
    return sv_error(SV_ERR_NOMEM, "%s: out of memory in OpenVDB", what);
  } catch (const std::exception &e) {
    return sv_error(SV_ERR_EXTERNAL, "%s: OpenVDB: %s", what, e.what());
  } catch (...) {
    return sv_error(SV_ERR_EXTERNAL, "%s: OpenVDB failed", what);
  }
}

// A handle for a grid read from a file or a stream; NULL (and a message) for other value types.
sv_status wrap(openvdb::GridBase::Ptr base, const char *what, sv_vdb_grid **out);

} // namespace svvdb
