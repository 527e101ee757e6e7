// .vdb files and in-memory streams behind the C API of sv_vdb.h. Files are written through
// sv_core's atomic files (OpenVDB's own io::File writes through an ofstream it never checks, so
// a full disk gave a truncated file and no error); streams read with delayed loading off (see
// TOOLCHAIN.md: lazily loaded grids read from a stream that goes away leave garbage).
#include "module_entry.h"
#include "vdb_impl.h"

#include "supervox/atomic_file.h"
#include "supervox/files.h"

#include <openvdb/io/File.h>
#include <openvdb/io/Stream.h>

#include <cstdlib>
#include <cstring>
#include <istream>
#include <sstream>
#include <streambuf>
#include <vector>

using namespace openvdb;

namespace {

uint32_t compression_flags(const sv_vdb_write_options *o)
{
  const sv_vdb_compression c = o ? o->compression : SV_VDB_BLOSC;
  uint32_t flags = io::COMPRESS_ACTIVE_MASK;
  if (c == SV_VDB_BLOSC && io::Archive::hasBloscCompression())
    flags |= io::COMPRESS_BLOSC;
  else if (c == SV_VDB_BLOSC || c == SV_VDB_ZIP)
    flags |= io::COMPRESS_ZIP;
  return flags;
}

// Shallow copies (sharing the trees) carrying the half-float flag, so the callers' grids
// are never modified: several threads may write the same grid at once.
GridCPtrVec prepared(sv_vdb_grid *const *grids, int n, const sv_vdb_write_options *o)
{
  GridCPtrVec vec;
  for (int i = 0; i < n; ++i) {
    GridBase::Ptr g = grids[i]->base->copyGrid();
    g->setSaveFloatAsHalf(o && o->half);
    vec.push_back(g);
  }
  return vec;
}

// An ostream's bytes into an atomic file: every write checked there, seeks (for the offsets
// OpenVDB fills in after each grid) through its position.
struct atomic_buf : std::streambuf {
  explicit atomic_buf(sv_atomic_file *f) : f(f) {}
  std::streamsize xsputn(const char *s, std::streamsize n) override
  {
    return sv_atomic_write(f, s, (size_t)n) == SV_OK ? n : 0;
  }
  int_type overflow(int_type c) override
  {
    if (traits_type::eq_int_type(c, traits_type::eof()))
      return traits_type::not_eof(c);
    const char ch = traits_type::to_char_type(c);
    return sv_atomic_write(f, &ch, 1) == SV_OK ? c : traits_type::eof();
  }
  pos_type seekoff(off_type off, std::ios_base::seekdir dir, std::ios_base::openmode) override
  {
    const int64_t base = dir == std::ios_base::beg ? 0 : dir == std::ios_base::cur ? sv_atomic_tell(f) : sv_atomic_size(f);
    const int64_t to = base + off;
    const bool tell_only = dir == std::ios_base::cur && off == 0; // tellp(): no flush
    if (to < 0 || (!tell_only && sv_atomic_seek(f, to) != SV_OK))
      return pos_type(off_type(-1));
    return pos_type(to);
  }
  pos_type seekpos(pos_type pos, std::ios_base::openmode m) override { return seekoff(off_type(pos), std::ios_base::beg, m); }
  sv_atomic_file *f;
};

// io::File's way of writing (a seekable archive: grid offsets, so readers can read one grid),
// onto any stream.
struct archive_writer : io::Archive {
  void write_to(std::ostream &os, const GridCPtrVec &grids) const { io::Archive::write(os, grids, /*seekable=*/true); }
};

// A read-only streambuf over caller memory: no copy of a buffer that may be 100 MB.
struct memory_buf : std::streambuf {
  memory_buf(const void *p, size_t n)
  {
    char *b = const_cast<char *>(static_cast<const char *>(p));
    setg(b, b, b + n);
  }
  pos_type seekoff(off_type off, std::ios_base::seekdir dir, std::ios_base::openmode) override
  {
    char *target = dir == std::ios_base::beg ? eback() + off : dir == std::ios_base::cur ? gptr() + off : egptr() + off;
    if (target < eback() || target > egptr())
      return pos_type(off_type(-1));
    setg(eback(), target, egptr());
    return pos_type(target - eback());
  }
  pos_type seekpos(pos_type pos, std::ios_base::openmode m) override
  {
    return seekoff(off_type(pos), std::ios_base::beg, m);
  }
};

} // namespace

extern "C" sv_status sv_vdb_write(const char *path, sv_vdb_grid *const *grids, int ngrids,
                                  const sv_vdb_write_options *o)
{
  SV_CALL(sv_vdb_initialize());
  sv_atomic_file *f = nullptr;
  SV_CALL(sv_atomic_open(&f, path));
  sv_status st = svvdb::guarded(path, [&] {
    atomic_buf buf(f);
    std::ostream os(&buf);
    archive_writer w;
    w.setCompression(compression_flags(o));
    w.write_to(os, prepared(grids, ngrids, o));
    os.flush();
    return os.good() ? SV_OK : sv_error(SV_ERR_IO, "%s: OpenVDB's stream failed", path);
  });
  if (st != SV_OK)
    sv_atomic_fail(f, st, sv_last_error());
  return sv_atomic_commit(&f); // fails with the first failure: a write's own ("no space") before OpenVDB's
}

extern "C" sv_status sv_vdb_read(const char *path, const char *name, const double *box, sv_vdb_grid **out)
{
  *out = nullptr;
  SV_CALL(sv_vdb_initialize());
  SV_CALL(sv_check_input(path)); // io::File would block on a FIFO
  return svvdb::guarded(path, [&] {
    io::File file(path);
    file.open(false); // no delayed loading: the file may be replaced while we hold the grid
    if (!file.hasGrid(name)) {
      file.close();
      return sv_error(SV_ERR_NOT_FOUND, "%s: no grid named '%s'", path, name);
    }
    GridBase::Ptr base = box ? file.readGrid(name, BBoxd(Vec3d(box[0], box[2], box[4]), Vec3d(box[1], box[3], box[5])))
                             : file.readGrid(name);
    file.close();
    return svvdb::wrap(base, path, out);
  });
}

extern "C" sv_status sv_vdb_list(const char *path, char ***names, sv_vdb_type **types, int *n)
{
  *names = nullptr;
  *types = nullptr;
  *n = 0;
  SV_CALL(sv_vdb_initialize());
  SV_CALL(sv_check_input(path));
  return svvdb::guarded(path, [&] {
    io::File file(path);
    file.open(false);
    GridPtrVecPtr all = file.readAllGridMetadata();
    file.close();
    const int count = (int)all->size();
    char **nm = static_cast<char **>(calloc(count ? count : 1, sizeof(char *)));
    sv_vdb_type *ty = static_cast<sv_vdb_type *>(calloc(count ? count : 1, sizeof(sv_vdb_type)));
    if (!nm || !ty) {
      free(nm);
      free(ty);
      return sv_error(SV_ERR_NOMEM, "%s: out of memory listing grids", path);
    }
    for (int i = 0; i < count; ++i) {
      const GridBase &g = *(*all)[i];
      nm[i] = strdup(g.getName().c_str());
      ty[i] = g.isType<FloatGrid>() ? SV_VDB_FLOAT : g.isType<Vec3SGrid>() ? SV_VDB_VEC3 : (sv_vdb_type)0;
      if (!nm[i]) {
        sv_vdb_names_free(nm, ty, i);
        return sv_error(SV_ERR_NOMEM, "%s: out of memory listing grids", path);
      }
    }
    *names = nm;
    *types = ty;
    *n = count;
    return SV_OK;
  });
}

extern "C" sv_status sv_vdb_serialize(sv_vdb_grid *const *grids, int ngrids, const sv_vdb_write_options *o,
                                      void **buf, size_t *size)
{
  *buf = nullptr;
  *size = 0;
  SV_CALL(sv_vdb_initialize());
  return svvdb::guarded("serializing grids", [&] {
    std::ostringstream os(std::ios_base::binary);
    io::Stream stream(os);
    stream.setCompression(compression_flags(o));
    stream.write(prepared(grids, ngrids, o));
    const std::string bytes = os.str();
    void *p = malloc(bytes.size() ? bytes.size() : 1);
    if (!p)
      return sv_error(SV_ERR_NOMEM, "out of memory for %zu bytes of serialized grids", bytes.size());
    memcpy(p, bytes.data(), bytes.size());
    *buf = p;
    *size = bytes.size();
    return SV_OK;
  });
}

extern "C" sv_status sv_vdb_deserialize(const void *buf, size_t size, const char *name, const char *what,
                                        sv_vdb_grid **out)
{
  *out = nullptr;
  SV_CALL(sv_vdb_initialize());
  return svvdb::guarded(what, [&] {
    memory_buf mb(buf, size);
    std::istream is(&mb);
    is.exceptions(std::ios_base::badbit | std::ios_base::failbit); // a short read throws, not zeros
    io::Stream stream(is, false);
    GridPtrVecPtr grids = stream.getGrids();
    for (const GridBase::Ptr &g : *grids)
      if (!name || g->getName() == name)
        return svvdb::wrap(g, what, out);
    return sv_error(SV_ERR_NOT_FOUND, "%s: no grid named '%s'", what, name ? name : "(any)");
  });
}

// The OpenVDB module's entry point: its functions of sv_vdb.h as a table (sv_module_abi.h).
SV_MODULE_EXPORT int sv_module_entry(int host_abi, const sv_module_host *library, const void **api) noexcept
{
  static const sv_vdb_api table = {
#define SV_X_(name, params, args) name,
      SV_VDB_STATUS_FUNCTIONS(SV_X_)
#undef SV_X_
      sv_vdb_grid_destroy, sv_vdb_grid_name, sv_vdb_grid_type, sv_vdb_round_half,
  };
  return sv_module_accept(host_abi, library, &table, api);
}
