/* Writing VTK XML: .vtu (appended raw, zlib-compressed or ascii), .pvtu and .pvd.
 * Every file is written atomically. */
#include "supervox/io.h"
#include "supervox/log.h"

#include "core/alloc.h"
#include "supervox/atomic_file.h"
#include "io/writers.h"
#include "core/xml.h"

#include <libgen.h>
#include <stdio.h>
#include <string.h>
#include <zlib.h>

enum { BLOCK = 1 << 15 };

typedef struct payload {
  const char *name;
  sv_scalar_type type;
  int ncomp;
  const void *data;
  int64_t nvalues;
  const char *section; /* "PointData", "CellData", "Points", "Cells", "FieldData" */
  /* compressed form */
  unsigned char **blocks;
  uLongf *csize;
  int64_t nblocks;
  int64_t offset; /* in the appended section */
  int64_t bytes;  /* header + data as written */
} payload;

static sv_status compress_payload(payload *p)
{
  const size_t w = sv_scalar_size(p->type);
  const size_t total = (size_t)p->nvalues * w;
  p->nblocks = (int64_t)((total + BLOCK - 1) / BLOCK);
  SV_CALL(SV_CALLOC(p->blocks, (size_t)(p->nblocks ? p->nblocks : 1), "compressed blocks"));
  SV_CALL(SV_CALLOC(p->csize, (size_t)(p->nblocks ? p->nblocks : 1), "compressed sizes"));
  sv_status st = SV_OK;
#pragma omp parallel for schedule(dynamic, 16)
  for (int64_t b = 0; b < p->nblocks; ++b) {
    size_t off = (size_t)b * BLOCK, n = total - off < BLOCK ? total - off : BLOCK;
    uLongf cap = compressBound((uLong)n);
    unsigned char *out = malloc(cap);
    if (!out || compress2(out, &cap, (const Bytef *)p->data + off, (uLong)n, 1) != Z_OK) {
      free(out);
#pragma omp critical(sv_vtu_compress)
      st = SV_ERR_NOMEM;
      continue;
    }
    p->blocks[b] = out;
    p->csize[b] = cap;
  }
  SV_CHECK(st == SV_OK, SV_ERR_NOMEM, "out of memory compressing array '%s'", p->name);
  p->bytes = 8 * (3 + p->nblocks);
  for (int64_t b = 0; b < p->nblocks; ++b)
    p->bytes += (int64_t)p->csize[b];
  return SV_OK;
}

static void payload_free(payload *p)
{
  for (int64_t b = 0; p->blocks && b < p->nblocks; ++b)
    free(p->blocks[b]);
  free(p->blocks);
  free(p->csize);
}

static sv_status write_ascii_values(sv_atomic_file *f, const payload *p)
{
  char line[4096];
  size_t n = 0;
  sv_array view = {.type = p->type, .ncomp = 1, .ntuples = p->nvalues, .data = (void *)p->data};
  for (int64_t i = 0; i < p->nvalues; ++i) {
    double v = sv_array_get(&view, i, 0);
    int k;
    if (p->type == SV_FLOAT64)
      k = snprintf(line + n, sizeof line - n, "%.17g ", v);
    else if (p->type == SV_FLOAT32)
      k = snprintf(line + n, sizeof line - n, "%.9g ", v);
    else if (p->type == SV_UINT64)
      k = snprintf(line + n, sizeof line - n, "%llu ", (unsigned long long)((const uint64_t *)p->data)[i]);
    else if (p->type == SV_INT64)
      k = snprintf(line + n, sizeof line - n, "%lld ", (long long)((const int64_t *)p->data)[i]);
    else
      k = snprintf(line + n, sizeof line - n, "%.0f ", v);
    n += (size_t)k;
    if (n > sizeof line - 64 || (i + 1) % 12 == 0) {
      line[n - 1] = '\n';
      SV_CALL(sv_atomic_write(f, line, n));
      n = 0;
    }
  }
  if (n)
    SV_CALL(sv_atomic_write(f, line, n));
  return SV_OK;
}

static sv_status write_decl(sv_atomic_file *f, const payload *p, sv_vtu_encoding enc, const char *indent)
{
  char name[512];
  sv_xml_escape(name, sizeof name, p->name);
  SV_CALL(sv_atomic_printf(f, "%s<DataArray type=\"%s\" Name=\"%s\"", indent, sv_scalar_name(p->type), name));
  if (p->ncomp != 1)
    SV_CALL(sv_atomic_printf(f, " NumberOfComponents=\"%d\"", p->ncomp));
  if (strcmp(p->section, "FieldData") == 0)
    SV_CALL(sv_atomic_printf(f, " NumberOfTuples=\"%lld\"", (long long)(p->nvalues / p->ncomp)));
  if (enc == SV_VTU_ASCII) {
    SV_CALL(sv_atomic_printf(f, " format=\"ascii\">\n"));
    SV_CALL(write_ascii_values(f, p));
    return sv_atomic_printf(f, "%s</DataArray>\n", indent);
  }
  return sv_atomic_printf(f, " format=\"appended\" offset=\"%lld\"/>\n", (long long)p->offset);
}

static sv_status write_section(sv_atomic_file *f, const payload *pl, int np, const char *section,
                               const char *open_tag, const char *indent, sv_vtu_encoding enc)
{
  char inner[32];
  snprintf(inner, sizeof inner, "%s  ", indent);
  SV_CALL(sv_atomic_printf(f, "%s%s\n", indent, open_tag));
  for (int i = 0; i < np; ++i)
    if (strcmp(pl[i].section, section) == 0)
      SV_CALL(write_decl(f, &pl[i], enc, inner));
  return sv_atomic_printf(f, "%s</%s>\n", indent, section);
}

static sv_status write_appended(sv_atomic_file *f, const payload *p, sv_vtu_encoding enc)
{
  const uint64_t raw = (uint64_t)p->nvalues * sv_scalar_size(p->type);
  if (enc == SV_VTU_APPENDED) {
    SV_CALL(sv_atomic_write(f, &raw, 8));
    return sv_atomic_write(f, p->data, (size_t)raw);
  }
  uint64_t hdr[3] = {(uint64_t)p->nblocks, BLOCK, raw % BLOCK};
  SV_CALL(sv_atomic_write(f, hdr, sizeof hdr));
  for (int64_t b = 0; b < p->nblocks; ++b) {
    uint64_t c = p->csize[b];
    SV_CALL(sv_atomic_write(f, &c, 8));
  }
  for (int64_t b = 0; b < p->nblocks; ++b)
    SV_CALL(sv_atomic_write(f, p->blocks[b], p->csize[b]));
  return SV_OK;
}

sv_status sv_vtu_write(const sv_mesh *m, const char *path, sv_vtu_encoding enc)
{
  return vtu_write_into(m, path, enc, NULL);
}

sv_status vtu_write_into(const sv_mesh *m, const char *path, sv_vtu_encoding enc, sv_atomic_set *set)
{
  sv_status st = SV_OK;
  sv_atomic_file *f = NULL;
  payload *pl = NULL;
  int64_t *vtk_offsets = m->cell_offsets ? m->cell_offsets + 1 : NULL;
  int np = 0;
  const int has_gid_array = sv_mesh_find_array(m, "GlobalPointIds", SV_POINT_DATA) != NULL;
  SV_TRY(st, SV_CALLOC(pl, (size_t)m->narrays + 8, "array list"), done);
  if (m->has_time)
    pl[np++] = (payload){.name = "TimeValue", .type = SV_FLOAT64, .ncomp = 1, .data = &m->time, .nvalues = 1, .section = "FieldData"};
  for (int pass = 0; pass < 2; ++pass) {
    const sv_assoc assoc = pass == 0 ? SV_POINT_DATA : SV_CELL_DATA;
    for (int i = 0; i < m->narrays; ++i) {
      const sv_array *a = m->arrays[i];
      if (a->assoc == assoc)
        pl[np++] = (payload){.name = a->name, .type = a->type, .ncomp = a->ncomp, .data = a->data,
                             .nvalues = a->ntuples * a->ncomp, .section = pass == 0 ? "PointData" : "CellData"};
    }
    if (pass == 0 && m->global_point_ids && !has_gid_array)
      pl[np++] = (payload){.name = "GlobalPointIds", .type = SV_INT64, .ncomp = 1, .data = m->global_point_ids, .nvalues = m->npoints, .section = "PointData"};
  }
  pl[np++] = (payload){.name = "Points", .type = SV_FLOAT64, .ncomp = 3, .data = m->points, .nvalues = 3 * m->npoints, .section = "Points"};
  pl[np++] = (payload){.name = "connectivity", .type = SV_INT64, .ncomp = 1, .data = m->cell_conn, .nvalues = m->ncells ? m->cell_offsets[m->ncells] : 0, .section = "Cells"};
  pl[np++] = (payload){.name = "offsets", .type = SV_INT64, .ncomp = 1, .data = vtk_offsets, .nvalues = m->ncells, .section = "Cells"};
  pl[np++] = (payload){.name = "types", .type = SV_UINT8, .ncomp = 1, .data = m->cell_types, .nvalues = m->ncells, .section = "Cells"};
  int64_t off = 0;
  for (int i = 0; i < np; ++i) {
    if (enc == SV_VTU_ZLIB)
      SV_TRY(st, compress_payload(&pl[i]), done);
    else
      pl[i].bytes = 8 + pl[i].nvalues * (int64_t)sv_scalar_size(pl[i].type);
    pl[i].offset = off;
    off += pl[i].bytes;
  }

  SV_TRY(st, sv_atomic_open(&f, path), done);
  SV_TRY(st, sv_atomic_printf(f, "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" "
                                 "byte_order=\"LittleEndian\" header_type=\"UInt64\"%s>\n  <UnstructuredGrid>\n",
                              enc == SV_VTU_ZLIB ? " compressor=\"vtkZLibDataCompressor\"" : ""), done);
  if (m->has_time)
    SV_TRY(st, write_section(f, pl, np, "FieldData", "<FieldData>", "    ", enc), done);
  SV_TRY(st, sv_atomic_printf(f, "    <Piece NumberOfPoints=\"%lld\" NumberOfCells=\"%lld\">\n",
                              (long long)m->npoints, (long long)m->ncells), done);
  SV_TRY(st, write_section(f, pl, np, "PointData",
                           m->global_point_ids ? "<PointData GlobalIds=\"GlobalPointIds\">" : "<PointData>",
                           "      ", enc), done);
  SV_TRY(st, write_section(f, pl, np, "CellData", "<CellData>", "      ", enc), done);
  SV_TRY(st, write_section(f, pl, np, "Points", "<Points>", "      ", enc), done);
  SV_TRY(st, write_section(f, pl, np, "Cells", "<Cells>", "      ", enc), done);
  SV_TRY(st, sv_atomic_printf(f, "    </Piece>\n  </UnstructuredGrid>\n"), done);
  if (enc != SV_VTU_ASCII) {
    SV_TRY(st, sv_atomic_printf(f, "  <AppendedData encoding=\"raw\">\n   _"), done);
    sv_progress bar;
    sv_progress_begin(&bar, "writing", off);
    for (int i = 0; i < np; ++i) {
      st = write_appended(f, &pl[i], enc);
      sv_progress_update(&bar, pl[i].offset + pl[i].bytes);
      if (st != SV_OK)
        break;
    }
    sv_progress_end(&bar);
    if (st != SV_OK)
      goto done;
    SV_TRY(st, sv_atomic_printf(f, "\n  </AppendedData>\n"), done);
  }
  SV_TRY(st, sv_atomic_printf(f, "</VTKFile>\n"), done);
  SV_TRY(st, sv_atomic_finish(&f, set), done);
done:
  if (st != SV_OK)
    sv_error_prefix(st, "writing %s", path);
  sv_atomic_abort(&f);
  for (int i = 0; pl && i < np; ++i)
    payload_free(&pl[i]);
  free(pl);
  return st;
}

static sv_status pvtu_write_into(const char *path, const sv_mesh *ex, int npieces, const char *const *files,
                                 int ghost_level, sv_atomic_set *set);

sv_status sv_pvtu_write(const char *path, const sv_mesh *ex, int npieces, const char *const *files, int ghost_level)
{
  return pvtu_write_into(path, ex, npieces, files, ghost_level, NULL);
}

static sv_status pvtu_write_into(const char *path, const sv_mesh *ex, int npieces, const char *const *files,
                                 int ghost_level, sv_atomic_set *set)
{
  sv_atomic_file *f;
  SV_CALL(sv_atomic_open(&f, path));
  sv_status st = SV_OK;
  char name[512];
  SV_TRY(st, sv_atomic_printf(f, "<?xml version=\"1.0\"?>\n<VTKFile type=\"PUnstructuredGrid\" version=\"1.0\" "
                                 "byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
                                 "  <PUnstructuredGrid GhostLevel=\"%d\">\n", ghost_level), fail);
  for (int pass = 0; pass < 2; ++pass) {
    const sv_assoc assoc = pass == 0 ? SV_POINT_DATA : SV_CELL_DATA;
    if (pass == 0 && ex->global_point_ids)
      SV_TRY(st, sv_atomic_printf(f, "    <PPointData GlobalIds=\"GlobalPointIds\">\n"), fail);
    else
      SV_TRY(st, sv_atomic_printf(f, "    <%s>\n", pass == 0 ? "PPointData" : "PCellData"), fail);
    for (int i = 0; i < ex->narrays; ++i) {
      const sv_array *a = ex->arrays[i];
      if (a->assoc != assoc)
        continue;
      sv_xml_escape(name, sizeof name, a->name);
      SV_TRY(st, sv_atomic_printf(f, "      <PDataArray type=\"%s\" Name=\"%s\" NumberOfComponents=\"%d\"/>\n",
                                  sv_scalar_name(a->type), name, a->ncomp), fail);
    }
    if (pass == 0 && ex->global_point_ids && !sv_mesh_find_array(ex, "GlobalPointIds", SV_POINT_DATA))
      SV_TRY(st, sv_atomic_printf(f, "      <PDataArray type=\"Int64\" Name=\"GlobalPointIds\"/>\n"), fail);
    SV_TRY(st, sv_atomic_printf(f, "    </%s>\n", pass == 0 ? "PPointData" : "PCellData"), fail);
  }
  SV_TRY(st, sv_atomic_printf(f, "    <PPoints>\n      <PDataArray type=\"Float64\" Name=\"Points\" "
                                 "NumberOfComponents=\"3\"/>\n    </PPoints>\n"), fail);
  for (int i = 0; i < npieces; ++i) {
    sv_xml_escape(name, sizeof name, files[i]);
    SV_TRY(st, sv_atomic_printf(f, "    <Piece Source=\"%s\"/>\n", name), fail);
  }
  SV_TRY(st, sv_atomic_printf(f, "  </PUnstructuredGrid>\n</VTKFile>\n"), fail);
  return sv_atomic_finish(&f, set);
fail:
  sv_atomic_abort(&f);
  return st;
}

sv_status sv_pvd_write(const char *path, int nsteps, const double *times, const char *const *files)
{
  return pvd_write_into(path, nsteps, times, files, NULL);
}

sv_status pvd_write_into(const char *path, int nsteps, const double *times, const char *const *files, sv_atomic_set *set)
{
  sv_atomic_file *f;
  SV_CALL(sv_atomic_open(&f, path));
  sv_status st = SV_OK;
  char name[512];
  SV_TRY(st, sv_atomic_printf(f, "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" "
                                 "byte_order=\"LittleEndian\">\n  <Collection>\n"), fail);
  for (int i = 0; i < nsteps; ++i) {
    sv_xml_escape(name, sizeof name, files[i]);
    SV_TRY(st, sv_atomic_printf(f, "    <DataSet timestep=\"%.17g\" part=\"0\" file=\"%s\"/>\n", times[i], name), fail);
  }
  SV_TRY(st, sv_atomic_printf(f, "  </Collection>\n</VTKFile>\n"), fail);
  return sv_atomic_finish(&f, set);
fail:
  sv_atomic_abort(&f);
  return st;
}

sv_status sv_pvtu_write_pieces(const char *path, const char *data_dir, const char *data_rel, const char *stem,
                               const sv_mesh *const *pieces, int npieces, int ghost_level, sv_vtu_encoding enc)
{
  sv_atomic_set *set = NULL;
  SV_CALL(sv_atomic_set_create(&set));
  const sv_status st = pvtu_pieces_into(path, data_dir, data_rel, stem, pieces, npieces, ghost_level, enc, set);
  if (st != SV_OK) {
    sv_atomic_set_abort(&set);
    return st;
  }
  return sv_atomic_set_commit(&set); /* the pieces, then the .pvtu: none appears before all are written */
}

sv_status pvtu_pieces_into(const char *path, const char *data_dir, const char *data_rel, const char *stem,
                           const sv_mesh *const *pieces, int npieces, int ghost_level, sv_vtu_encoding enc,
                           sv_atomic_set *set)
{
  SV_CHECK(npieces >= 1, SV_ERR_ARG, "%s: %d pieces", path, npieces);
  char file[4096], rel[4096];
  const char **names = NULL;
  SV_CALL(SV_CALLOC(names, (size_t)npieces, "piece names"));
  sv_status st = SV_OK;
  for (int p = 0; p < npieces && st == SV_OK; ++p) {
    st = sv_format(file, sizeof file, "%s/%s_%d.vtu", data_dir, stem, p);
    if (st == SV_OK)
      st = sv_format(rel, sizeof rel, "%s/%s_%d.vtu", data_rel, stem, p);
    if (st == SV_OK)
      st = sv_strdup((char **)&names[p], rel);
    if (st == SV_OK)
      st = vtu_write_into(pieces[p], file, enc, set);
  }
  if (st == SV_OK)
    st = pvtu_write_into(path, pieces[0], npieces, names, ghost_level, set);
  for (int p = 0; p < npieces; ++p)
    free((char *)names[p]);
  free(names);
  return st;
}
