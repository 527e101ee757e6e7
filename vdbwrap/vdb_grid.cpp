// OpenVDB grids behind the C API of sv_vdb.h: creation, dense blocks in and out, statistics,
// metadata. Nothing here may throw past an entry point.
#include "vdb_impl.h"

#include <openvdb/math/Half.h>
#include <openvdb/math/Maps.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>

using namespace openvdb;

namespace {

std::once_flag init_once;

inline bool is_active_value(const float *p, int ncomp)
{
  for (int c = 0; c < ncomp; ++c)
    if (std::isnan(p[c]))
      return false;
  return true;
}

inline void put(float &dst, const float *p) { dst = p[0]; }
inline void put(Vec3f &dst, const float *p) { dst = Vec3f(p[0], p[1], p[2]); }
inline void get(const float &src, float *p) { p[0] = src; }
inline void get(const Vec3f &src, float *p)
{
  p[0] = src[0];
  p[1] = src[1];
  p[2] = src[2];
}

// Leaf-aligned blocks covering [lo, lo + dims): for each, the block's origin.
template <class Fn> void for_leaf_blocks(const int32_t lo[3], const int32_t dims[3], Fn &&fn)
{
  auto floor8 = [](int32_t x) { return x & ~7; };
  for (int32_t z = floor8(lo[2]); z < lo[2] + dims[2]; z += 8)
    for (int32_t y = floor8(lo[1]); y < lo[1] + dims[1]; y += 8)
      for (int32_t x = floor8(lo[0]); x < lo[0] + dims[0]; x += 8)
        fn(Coord(x, y, z));
}

template <class GridT>
void set_dense(GridT &grid, const int32_t ijk0[3], const int32_t dims[3], const float *values, const uint8_t *active,
               int ncomp)
{
  using LeafT = typename GridT::TreeType::LeafNodeType;
  using ValueT = typename GridT::ValueType;
  auto &tree = grid.tree();
  const int64_t nx = dims[0], ny = dims[1];
  ValueT buf[512];
  uint16_t on[512];
  for_leaf_blocks(ijk0, dims, [&](const Coord &o) {
    int n = 0;
    const int32_t x0 = std::max(o.x(), ijk0[0]), x1 = std::min(o.x() + 8, ijk0[0] + dims[0]);
    const int32_t y0 = std::max(o.y(), ijk0[1]), y1 = std::min(o.y() + 8, ijk0[1] + dims[1]);
    const int32_t z0 = std::max(o.z(), ijk0[2]), z1 = std::min(o.z() + 8, ijk0[2] + dims[2]);
    for (int32_t z = z0; z < z1; ++z)
      for (int32_t y = y0; y < y1; ++y)
        for (int32_t x = x0; x < x1; ++x) {
          const int64_t s = (x - ijk0[0]) + nx * ((y - ijk0[1]) + ny * (int64_t)(z - ijk0[2]));
          const float *p = values + ncomp * s;
          if (active ? active[s] == 0 : !is_active_value(p, ncomp))
            continue;
          const uint16_t off = (uint16_t)LeafT::coordToOffset(Coord(x, y, z));
          put(buf[n], p);
          on[n++] = off;
        }
    if (n == 0)
      return;
    LeafT *leaf = tree.touchLeaf(o);
    for (int i = 0; i < n; ++i)
      leaf->setValueOn(on[i], buf[i]);
  });
}

// Every voxel of the box is written once: from its leaf (value or NaN by the leaf's mask), from
// an active tile, or NaN where the tree has neither.
template <class GridT>
int64_t get_dense(const GridT &grid, const int32_t ijk0[3], const int32_t dims[3], float *values, int ncomp)
{
  using LeafT = typename GridT::TreeType::LeafNodeType;
  const auto &tree = grid.tree();
  auto acc = grid.getConstAccessor();
  const int64_t nx = dims[0], ny = dims[1];
  const float nan = std::numeric_limits<float>::quiet_NaN();
  int64_t active = 0;
  for_leaf_blocks(ijk0, dims, [&](const Coord &o) {
    const int32_t x0 = std::max(o.x(), ijk0[0]), x1 = std::min(o.x() + 8, ijk0[0] + dims[0]);
    const int32_t y0 = std::max(o.y(), ijk0[1]), y1 = std::min(o.y() + 8, ijk0[1] + dims[1]);
    const int32_t z0 = std::max(o.z(), ijk0[2]), z1 = std::min(o.z() + 8, ijk0[2] + dims[2]);
    const LeafT *leaf = tree.probeConstLeaf(o);
    typename GridT::ValueType tile;
    const bool tile_on = !leaf && acc.probeValue(o, tile); // a tile covers the whole aligned block
    float fill[3] = {nan, nan, nan};
    if (tile_on)
      get(tile, fill);
    const auto *data = leaf ? leaf->buffer().data() : nullptr;
    for (int32_t z = z0; z < z1; ++z)
      for (int32_t y = y0; y < y1; ++y) {
        float *row = values + ncomp * ((x0 - ijk0[0]) + nx * ((y - ijk0[1]) + ny * (int64_t)(z - ijk0[2])));
        if (!leaf) {
          for (int32_t x = x0; x < x1; ++x, row += ncomp)
            for (int c = 0; c < ncomp; ++c)
              row[c] = fill[c];
          active += tile_on ? x1 - x0 : 0;
          continue;
        }
        // in a leaf, x is the slowest index: offset = (x & 7) << 6 | (y & 7) << 3 | (z & 7)
        const Index base = ((y & 7) << 3) | (z & 7);
        for (int32_t x = x0; x < x1; ++x, row += ncomp) {
          const Index off = ((Index)(x & 7) << 6) | base;
          if (leaf->valueMask().isOn(off)) {
            get(data[off], row);
            ++active;
          } else {
            for (int c = 0; c < ncomp; ++c)
              row[c] = nan;
          }
        }
      }
  });
  return active;
}

inline double magnitude(float v) { return v; }
inline double magnitude(const Vec3f &v) { return v.length(); }

template <class GridT> void value_range(const GridT &grid, double *lo, double *hi)
{
  double a = INFINITY, b = -INFINITY;
  for (auto it = grid.cbeginValueOn(); it; ++it) {
    const double m = magnitude(*it);
    a = std::min(a, m);
    b = std::max(b, m);
  }
  *lo = a <= b ? a : NAN;
  *hi = a <= b ? b : NAN;
}

// Built by scaling and translating a unit transform: constructing a Transform from a map goes
// through an affine matrix, which rounds the scale when the translation is large (UTM).
math::Transform::Ptr scale_translate(const double voxel[3], const double origin[3])
{
  const bool uniform = voxel[1] == voxel[0] && voxel[2] == voxel[0];
  math::Transform::Ptr xf = math::Transform::createLinearTransform(uniform ? voxel[0] : 1.0);
  if (!uniform)
    xf->postScale(Vec3d(voxel[0], voxel[1], voxel[2]));
  xf->postTranslate(Vec3d(origin[0], origin[1], origin[2]));
  return xf;
}

bool axis_aligned(const math::Transform &xf)
{
  const Name type = xf.mapType();
  return type == math::ScaleMap::mapType() || type == math::ScaleTranslateMap::mapType() ||
         type == math::UniformScaleMap::mapType() || type == math::UniformScaleTranslateMap::mapType() ||
         type == math::TranslationMap::mapType();
}

// voxelSize() differences two mapped points, which loses digits far from the origin (UTM
// coordinates): take the scale from the map itself when there is one.
Vec3d exact_voxel_size(const math::Transform &xf)
{
  if (auto m = xf.constMap<math::UniformScaleTranslateMap>())
    return m->getScale();
  if (auto m = xf.constMap<math::ScaleTranslateMap>())
    return m->getScale();
  if (auto m = xf.constMap<math::UniformScaleMap>())
    return m->getScale();
  if (auto m = xf.constMap<math::ScaleMap>())
    return m->getScale();
  return xf.voxelSize();
}

} // namespace

sv_status svvdb::wrap(GridBase::Ptr base, const char *what, sv_vdb_grid **out)
{
  *out = nullptr;
  auto f = gridPtrCast<FloatGrid>(base);
  auto v = f ? Vec3SGrid::Ptr() : gridPtrCast<Vec3SGrid>(base);
  if (!f && !v)
    return sv_error(SV_ERR_UNSUPPORTED, "%s: grid '%s' holds %s values; supervox reads float and vec3s grids", what,
                    base->getName().c_str(), base->valueType().c_str());
  *out = new sv_vdb_grid{base, f, v, base->getName()};
  return SV_OK;
}

extern "C" sv_status sv_vdb_initialize(void)
{
  return svvdb::guarded("initializing OpenVDB", [] {
    std::call_once(init_once, [] { openvdb::initialize(); });
    return SV_OK;
  });
}

extern "C" sv_status sv_vdb_grid_create(const char *name, sv_vdb_type type, const double voxel[3],
                                        const double origin[3], sv_vdb_grid **out)
{
  *out = nullptr;
  for (int d = 0; d < 3; ++d) {
    if (!(voxel[d] > 0.0) || !std::isfinite(voxel[d]))
      return sv_error(SV_ERR_ARG, "voxel size %g must be positive and finite", voxel[d]);
    if (!std::isfinite(origin[d]))
      return sv_error(SV_ERR_ARG, "grid origin %g is not finite", origin[d]);
  }
  if (type != SV_VDB_FLOAT && type != SV_VDB_VEC3)
    return sv_error(SV_ERR_ARG, "grid type %d is neither float nor vec3", (int)type);
  SV_CALL(sv_vdb_initialize());
  return svvdb::guarded("creating a grid", [&] {
    GridBase::Ptr base;
    if (type == SV_VDB_FLOAT) {
      auto g = FloatGrid::create(0.0f);
      g->setGridClass(GRID_FOG_VOLUME);
      base = g;
    } else {
      auto g = Vec3SGrid::create(Vec3f(0.0f));
      g->setVectorType(VEC_COVARIANT); // gradients
      base = g;
    }
    base->setName(name ? name : "");
    base->setTransform(scale_translate(voxel, origin));
    return svvdb::wrap(base, "creating a grid", out);
  });
}

extern "C" void sv_vdb_grid_destroy(sv_vdb_grid **g)
{
  if (g && *g) {
    delete *g;
    *g = nullptr;
  }
}

extern "C" sv_status sv_vdb_grid_set_dense(sv_vdb_grid *g, const int32_t ijk0[3], const int32_t dims[3],
                                           const float *values, const uint8_t *active)
{
  if (dims[0] < 0 || dims[1] < 0 || dims[2] < 0)
    return sv_error(SV_ERR_ARG, "negative block size");
  for (int d = 0; d < 3; ++d)
    if ((int64_t)ijk0[d] + dims[d] > INT32_MAX - 8)
      return sv_error(SV_ERR_RANGE, "block at %d of %d voxels leaves the index space", ijk0[d], dims[d]);
  return svvdb::guarded("filling a grid", [&] {
    if (g->f)
      set_dense(*g->f, ijk0, dims, values, active, 1);
    else
      set_dense(*g->v, ijk0, dims, values, active, 3);
    return SV_OK;
  });
}

extern "C" sv_status sv_vdb_grid_get_dense(const sv_vdb_grid *g, const int32_t ijk0[3], const int32_t dims[3],
                                           float *values, int64_t *active)
{
  if (dims[0] < 0 || dims[1] < 0 || dims[2] < 0)
    return sv_error(SV_ERR_ARG, "negative block size");
  for (int d = 0; d < 3; ++d)
    if ((int64_t)ijk0[d] + dims[d] > INT32_MAX - 8)
      return sv_error(SV_ERR_RANGE, "block at %d of %d voxels leaves the index space", ijk0[d], dims[d]);
  return svvdb::guarded("reading a grid", [&] {
    const int64_t n = g->f ? get_dense(*g->f, ijk0, dims, values, 1) : get_dense(*g->v, ijk0, dims, values, 3);
    if (active)
      *active = n;
    return SV_OK;
  });
}

extern "C" sv_status sv_vdb_grid_get(const sv_vdb_grid *g, const int32_t ijk[3], float *value, int *active)
{
  if (!g->f)
    return sv_error(SV_ERR_ARG, "grid '%s' is not a float grid", g->name.c_str());
  return svvdb::guarded("reading a voxel", [&] {
    auto acc = g->f->getConstAccessor();
    const Coord c(ijk[0], ijk[1], ijk[2]);
    *value = acc.getValue(c);
    if (active)
      *active = acc.isValueOn(c) ? 1 : 0;
    return SV_OK;
  });
}

extern "C" sv_status sv_vdb_grid_info(const sv_vdb_grid *g, sv_vdb_info *info)
{
  memset(info, 0, sizeof *info);
  return svvdb::guarded("grid statistics", [&] {
    info->type = g->f ? SV_VDB_FLOAT : SV_VDB_VEC3;
    info->active = (int64_t)g->base->activeVoxelCount();
    const CoordBBox bb = g->base->evalActiveVoxelBoundingBox();
    for (int d = 0; d < 3; ++d) {
      info->bbox[d] = bb.min()[d];
      info->bbox[3 + d] = bb.max()[d];
    }
    if (g->f)
      value_range(*g->f, &info->vmin, &info->vmax);
    else
      value_range(*g->v, &info->vmin, &info->vmax);
    const math::Transform &xf = g->base->transform();
    const Vec3d vs = exact_voxel_size(xf), o = xf.indexToWorld(Vec3d(0.0));
    for (int d = 0; d < 3; ++d) {
      info->voxel[d] = vs[d];
      info->origin[d] = o[d];
    }
    info->axis_aligned = axis_aligned(xf) ? 1 : 0;
    info->memory_bytes = (size_t)g->base->memUsage();
    return SV_OK;
  });
}

extern "C" const char *sv_vdb_grid_name(const sv_vdb_grid *g) { return g->name.c_str(); }

extern "C" sv_vdb_type sv_vdb_grid_type(const sv_vdb_grid *g) { return g->f ? SV_VDB_FLOAT : SV_VDB_VEC3; }

extern "C" int64_t sv_vdb_round_half(float *x, size_t n)
{
  int64_t beyond = 0;
  for (size_t i = 0; i < n; ++i) {
    if (std::isnan(x[i]))
      continue;
    if (std::fabs(x[i]) > SV_VDB_HALF_MAX) {
      ++beyond;
      continue;
    }
    x[i] = static_cast<float>(math::half(x[i]));
  }
  return beyond;
}

extern "C" sv_status sv_vdb_grid_set_name(sv_vdb_grid *g, const char *name)
{
  return svvdb::guarded("naming a grid", [&] {
    g->base->setName(name);
    g->name = name;
    return SV_OK;
  });
}

extern "C" sv_status sv_vdb_meta_set_string(sv_vdb_grid *g, const char *key, const char *value)
{
  return svvdb::guarded(key, [&] {
    g->base->insertMeta(key, StringMetadata(value));
    return SV_OK;
  });
}

extern "C" sv_status sv_vdb_meta_set_double(sv_vdb_grid *g, const char *key, double value)
{
  return svvdb::guarded(key, [&] {
    g->base->insertMeta(key, DoubleMetadata(value));
    return SV_OK;
  });
}

extern "C" sv_status sv_vdb_meta_set_int(sv_vdb_grid *g, const char *key, int64_t value)
{
  return svvdb::guarded(key, [&] {
    g->base->insertMeta(key, Int64Metadata(value));
    return SV_OK;
  });
}

namespace {
template <class MetaT> sv_status meta_get(const sv_vdb_grid *g, const char *key, typename MetaT::Ptr *out)
{
  Metadata::ConstPtr any = (*g->base)[key];
  if (!any)
    return sv_error(SV_ERR_NOT_FOUND, "grid '%s' has no metadata '%s'", g->name.c_str(), key);
  *out = g->base->getMetadata<MetaT>(key);
  if (!*out)
    return sv_error(SV_ERR_FORMAT, "grid '%s': metadata '%s' is a %s, not a %s", g->name.c_str(), key,
                    any->typeName().c_str(), MetaT::staticTypeName().c_str());
  return SV_OK;
}
} // namespace

extern "C" sv_status sv_vdb_meta_get_string(const sv_vdb_grid *g, const char *key, char *buf, size_t cap)
{
  return svvdb::guarded(key, [&] {
    StringMetadata::Ptr m;
    SV_CALL(meta_get<StringMetadata>(g, key, &m));
    const std::string &s = m->value();
    if (s.size() + 1 > cap)
      return sv_error(SV_ERR_RANGE, "grid '%s': metadata '%s' is longer than %zu bytes", g->name.c_str(), key, cap);
    memcpy(buf, s.c_str(), s.size() + 1);
    return SV_OK;
  });
}

extern "C" sv_status sv_vdb_meta_get_double(const sv_vdb_grid *g, const char *key, double *value)
{
  return svvdb::guarded(key, [&] {
    DoubleMetadata::Ptr m;
    SV_CALL(meta_get<DoubleMetadata>(g, key, &m));
    *value = m->value();
    return SV_OK;
  });
}

extern "C" sv_status sv_vdb_meta_get_int(const sv_vdb_grid *g, const char *key, int64_t *value)
{
  return svvdb::guarded(key, [&] {
    Int64Metadata::Ptr m;
    SV_CALL(meta_get<Int64Metadata>(g, key, &m));
    *value = m->value();
    return SV_OK;
  });
}
