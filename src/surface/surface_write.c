/* Surfaces as files: VTK XML PolyData (.vtp, appended raw) and binary PLY (supervox/surface.h),
 * written atomically. */
#include "supervox/surface.h"

#include "core/xml.h"
#include "supervox/atomic_file.h"

#include <ctype.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

/* One appended block: its byte count (UInt64), then the bytes. */
static sv_status block(sv_atomic_file *f, const void *data, uint64_t bytes)
{
  SV_CALL(sv_atomic_write(f, &bytes, sizeof bytes));
  return bytes ? sv_atomic_write(f, data, (size_t)bytes) : SV_OK;
}

static sv_status write_vtp(sv_atomic_file *f, const sv_surface *s, const char *color_name)
{
  const uint64_t nv = (uint64_t)s->nverts, nt = (uint64_t)s->ntris;
  const uint64_t sizes[7] = {8 * nv, s->color ? 8 * nv : 0, 24 * nv, 24 * nt, 8 * nt, 8 * nt, s->normal ? 24 * nv : 0};
  uint64_t off[7], at = 0;
  for (int i = 0; i < 7; ++i) {
    off[i] = at;
    at += sizes[i] ? 8 + sizes[i] : 0;
  }
  SV_CALL(sv_atomic_printf(f,
                           "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" "
                           "header_type=\"UInt64\">\n<PolyData>\n<Piece NumberOfPoints=\"%llu\" NumberOfVerts=\"0\" "
                           "NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"%llu\">\n<PointData Scalars=\"value\"%s>\n"
                           "<DataArray type=\"Float64\" Name=\"value\" format=\"appended\" offset=\"%llu\"/>\n",
                           (unsigned long long)nv, (unsigned long long)nt,
                           s->normal ? " Normals=\"Normals\"" : "", /* ParaView shades with them */
                           (unsigned long long)off[0]));
  char normals[160] = ""; /* smooth-shading normals, when the surface has them */
  if (s->normal)
    snprintf(normals, sizeof normals,
             "<DataArray type=\"Float64\" Name=\"Normals\" NumberOfComponents=\"3\" format=\"appended\" offset=\"%llu\"/>\n",
             (unsigned long long)off[6]);
  if (s->color) {
    char name[1024]; /* XML-escaped: the field's name as written */
    sv_xml_escape(name, sizeof name, color_name);
    SV_CALL(sv_atomic_printf(f, "<DataArray type=\"Float64\" Name=\"%s\" format=\"appended\" offset=\"%llu\"/>\n",
                             name, (unsigned long long)off[1]));
  }
  SV_CALL(sv_atomic_printf(f,
                           "%s</PointData>\n<CellData Scalars=\"isovalue\">\n<DataArray type=\"Float64\" Name=\"isovalue\" "
                           "format=\"appended\" offset=\"%llu\"/>\n</CellData>\n<Points>\n<DataArray type=\"Float64\" "
                           "NumberOfComponents=\"3\" format=\"appended\" offset=\"%llu\"/>\n</Points>\n<Polys>\n"
                           "<DataArray type=\"Int64\" Name=\"connectivity\" format=\"appended\" offset=\"%llu\"/>\n"
                           "<DataArray type=\"Int64\" Name=\"offsets\" format=\"appended\" offset=\"%llu\"/>\n</Polys>\n"
                           "</Piece>\n</PolyData>\n<AppendedData encoding=\"raw\">\n_",
                           normals, (unsigned long long)off[5], (unsigned long long)off[2], (unsigned long long)off[3],
                           (unsigned long long)off[4]));
  SV_CALL(block(f, s->value, sizes[0]));
  if (s->color)
    SV_CALL(block(f, s->color, sizes[1]));
  SV_CALL(block(f, s->xyz, sizes[2]));
  SV_CALL(block(f, s->tris, sizes[3]));
  int64_t buf[1024];
  SV_CALL(sv_atomic_write(f, &sizes[4], sizeof sizes[4]));
  for (uint64_t i = 0; i < nt; i += 1024) { /* offsets: 3, 6, 9, ... */
    const uint64_t n = nt - i < 1024 ? nt - i : 1024;
    for (uint64_t k = 0; k < n; ++k)
      buf[k] = 3 * (int64_t)(i + k + 1);
    SV_CALL(sv_atomic_write(f, buf, n * sizeof buf[0]));
  }
  double vals[1024];
  SV_CALL(sv_atomic_write(f, &sizes[5], sizeof sizes[5]));
  for (uint64_t i = 0; i < nt; i += 1024) { /* each triangle's isovalue: its first vertex's value */
    const uint64_t n = nt - i < 1024 ? nt - i : 1024;
    for (uint64_t k = 0; k < n; ++k)
      vals[k] = s->value[s->tris[3 * (i + k)]];
    SV_CALL(sv_atomic_write(f, vals, n * sizeof vals[0]));
  }
  if (s->normal)
    SV_CALL(block(f, s->normal, sizeof(double) * 3 * nv));
  return sv_atomic_printf(f, "\n</AppendedData>\n</VTKFile>\n");
}

static sv_status write_ply(sv_atomic_file *f, const sv_surface *s, const char *color_name)
{
  char name[80];
  snprintf(name, sizeof name, "%s", color_name);
  for (char *c = name; *c; ++c) /* a PLY property name is one word */
    if (!isalnum((unsigned char)*c) && *c != '_')
      *c = '_';
  if (!strcmp(name, "x") || !strcmp(name, "y") || !strcmp(name, "z") || !strcmp(name, "value"))
    strcat(name, "_field"); /* not one of the vertex's own properties */
  SV_CALL(sv_atomic_printf(f, "ply\nformat binary_little_endian 1.0\ncomment supervox isosurface\nelement vertex %lld\n"
                              "property double x\nproperty double y\nproperty double z\nproperty float value\n",
                           (long long)s->nverts));
  if (s->normal)
    SV_CALL(sv_atomic_printf(f, "property float nx\nproperty float ny\nproperty float nz\n"));
  if (s->color)
    SV_CALL(sv_atomic_printf(f, "property float %s\n", name));
  SV_CALL(sv_atomic_printf(f, "element face %lld\nproperty list uchar int vertex_indices\nend_header\n",
                           (long long)s->ntris));
  for (int64_t i = 0; i < s->nverts; ++i) { /* double coordinates: UTM-sized ones keep their triangles */
    float v[5], *w = v;
    *w++ = (float)s->value[i];
    for (int k = 0; s->normal && k < 3; ++k)
      *w++ = (float)s->normal[3 * i + k];
    if (s->color)
      *w++ = (float)s->color[i];
    SV_CALL(sv_atomic_write(f, &s->xyz[3 * i], 3 * sizeof(double)));
    SV_CALL(sv_atomic_write(f, v, sizeof(float) * (size_t)(w - v)));
  }
  for (int64_t t = 0; t < s->ntris; ++t) {
    unsigned char rec[13];
    rec[0] = 3;
    for (int k = 0; k < 3; ++k) {
      const int32_t id = (int32_t)s->tris[3 * t + k];
      memcpy(rec + 1 + 4 * k, &id, 4);
    }
    SV_CALL(sv_atomic_write(f, rec, sizeof rec));
  }
  return SV_OK;
}

sv_status sv_surface_write(const char *path, const sv_surface *s, const char *color_name)
{
  const char *dot = strrchr(path, '.');
  const int vtp = dot && !strcasecmp(dot, ".vtp"), ply = dot && !strcasecmp(dot, ".ply");
  SV_CHECK(vtp || ply, SV_ERR_UNSUPPORTED, "%s: a surface is written as .vtp or .ply", path);
  SV_CHECK(!ply || s->nverts < INT32_MAX, SV_ERR_ARG, "%s: %lld vertices are more than PLY's int indices hold", path,
           (long long)s->nverts);
  sv_atomic_file *f = NULL;
  SV_CALL(sv_atomic_open(&f, path));
  const sv_status st = vtp ? write_vtp(f, s, color_name ? color_name : "color") : write_ply(f, s, color_name ? color_name : "color");
  if (st != SV_OK) {
    sv_atomic_abort(&f);
    return st;
  }
  return sv_atomic_commit(&f);
}
