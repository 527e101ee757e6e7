/* The VTK XML UnstructuredGrid reader, and of ImageData and StructuredGrid (.vti, .vts), whose
 * cells become hexahedra (io/structured.h).
 *
 * expat parses the XML; inline data (ascii or base64) is decoded as its characters arrive.
 * For appended data the parser stops at <AppendedData>, whose binary bytes are not XML, and
 * each array is then read at its offset: raw arrays of the right type straight into their
 * final buffers, so the arrays are never held twice. Offsets are read before connectivity so
 * the connectivity can be allocated exactly. */
#include "io/binblock.h"
#include "io/readers.h"
#include "io/structured.h"
#include "io/vtk_cells.h"

#include "supervox/log.h"

#include "core/alloc.h"

#include <expat.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { MAX_DEPTH = 64, CHUNK = 1 << 16 };

typedef enum da_role {
  ROLE_POINTS, ROLE_CONN, ROLE_OFFSETS, ROLE_TYPES, ROLE_POINT_DATA, ROLE_CELL_DATA, ROLE_TIME,
  ROLE_IGNORE
} da_role;

typedef enum da_encoding { ENC_ASCII, ENC_BINARY, ENC_APPENDED } da_encoding;

typedef struct da_decl {
  da_role role;
  int piece;
  char name[256];
  sv_scalar_type type;
  int ncomp;
  da_encoding enc;
  int64_t offset;
  long line;
  char what[320];     /* "DataArray 'name' (line 12)" */
  /* result */
  void *data;
  int64_t count;
  int done;
} da_decl;

/* What the file's grid is. */
typedef enum grid_kind { GRID_UNSTRUCTURED, GRID_IMAGE, GRID_STRUCTURED } grid_kind;
static const char *const GRID_NAMES[] = {"UnstructuredGrid", "ImageData", "StructuredGrid"};

typedef struct vtu_piece {
  int64_t npoints, ncells;
  int64_t extent[6]; /* structured grids: the piece's extent */
  long line;
  char global_ids[256];
  int has_points, has_conn, has_offsets, has_types;
} vtu_piece;

typedef struct vtu_parser {
  const sv_bytes *src;
  const char *file;
  const sv_read_options *opts;
  XML_Parser xp;
  sv_status status;
  int depth;
  char stack[MAX_DEPTH][24];
  /* <VTKFile> */
  int seen_file, seen_grid, swap, width;
  grid_kind grid;
  double origin[3], spacing[3], direction[9]; /* ImageData's */
  vtk_compressor comp;
  /* structure */
  vtu_piece *pieces;
  int npieces;
  da_decl *decls;
  int ndecls;
  int section; /* the role arrays in the current element get */
  /* inline decoding of the current DataArray */
  int cur;     /* decl index or -1 */
  value_sink sink;
  b64_stream b64;
  binblock bb;
  int inline_active;
  int inline_depth; /* the DataArray's depth: its own text, not its InformationKey children */
  /* <AppendedData> */
  int appended;
  int appended_base64;
  int64_t appended_start;
  sv_name_list seen; /* point and cell arrays declared, read or not */
} vtu_parser;

static sv_status fail(vtu_parser *p, sv_status st)
{
  if (p->status == SV_OK)
    p->status = st;
  XML_StopParser(p->xp, XML_FALSE);
  return st;
}

static const char *attr(const XML_Char **atts, const char *key)
{
  for (int i = 0; atts[i]; i += 2)
    if (strcmp(atts[i], key) == 0)
      return atts[i + 1];
  return NULL;
}

static long line_of(vtu_parser *p) { return (long)XML_GetCurrentLineNumber(p->xp); }

static sv_status parse_count(vtu_parser *p, const char *text, const char *what, int64_t *out)
{
  char *end;
  long long v = text ? strtoll(text, &end, 10) : -1;
  SV_CHECK(text && end != text && *end == '\0' && v >= 0, SV_ERR_FORMAT,
           "%s: line %ld: %s is '%s', not a count", p->file, line_of(p), what, text ? text : "(missing)");
  /* Every point and cell takes at least one byte somewhere in the file, even compressed. */
  SV_CHECK(v <= p->src->size * (int64_t)SV_MAX_COMPRESSION_RATIO, SV_ERR_FORMAT,
           "%s: line %ld: %s = %lld is more than a %lld-byte file can hold", p->file, line_of(p), what,
           v, (long long)p->src->size);
  *out = v;
  return SV_OK;
}

static const char *parent(const vtu_parser *p, int up) /* up = 1: the element we are in */
{
  return p->depth - up >= 0 ? p->stack[p->depth - up] : "";
}

static sv_status on_vtkfile(vtu_parser *p, const XML_Char **atts)
{
  const char *type = attr(atts, "type");
  SV_CHECK(type, SV_ERR_FORMAT, "%s: <VTKFile> has no type", p->file);
  int known = 0;
  for (int g = 0; g < 3; ++g)
    if (strcmp(type, GRID_NAMES[g]) == 0) {
      p->grid = (grid_kind)g;
      known = 1;
    }
  SV_CHECK(known, SV_ERR_UNSUPPORTED,
           "%s: a VTK XML '%s' file; supervox reads UnstructuredGrid, ImageData and StructuredGrid", p->file, type);
  const char *order = attr(atts, "byte_order");
  const int little = 1 == *(const unsigned char *)&(const int){1};
  if (order && strcmp(order, "BigEndian") == 0)
    p->swap = little;
  else if (!order || strcmp(order, "LittleEndian") == 0)
    p->swap = !little;
  else
    return sv_error(SV_ERR_FORMAT, "%s: unknown byte_order '%s'", p->file, order);
  const char *ht = attr(atts, "header_type");
  if (!ht || strcmp(ht, "UInt32") == 0)
    p->width = 4;
  else if (strcmp(ht, "UInt64") == 0)
    p->width = 8;
  else
    return sv_error(SV_ERR_FORMAT, "%s: header_type '%s' (UInt32 or UInt64 expected)", p->file, ht);
  SV_CALL(vtk_compressor_parse(attr(atts, "compressor"), &p->comp, p->file));
  p->seen_file = 1;
  return SV_OK;
}

/* n numbers of text (an attribute) into out; SV_ERR_FORMAT naming it otherwise. */
static sv_status parse_numbers(vtu_parser *p, const char *text, const char *what, double *out, int n)
{
  const char *s = text;
  for (int i = 0; s && i < n; ++i) {
    char *end;
    out[i] = strtod(s, &end);
    SV_CHECK(end != s && isfinite(out[i]), SV_ERR_FORMAT, "%s: line %ld: %s '%s' is not %d finite numbers", p->file,
             line_of(p), what, text, n);
    s = end;
  }
  while (s && (*s == ' ' || *s == '\t' || *s == '\n' || *s == '\r'))
    ++s;
  SV_CHECK(s && *s == '\0', SV_ERR_FORMAT, "%s: line %ld: %s '%s' is not %d finite numbers", p->file, line_of(p),
           what, text ? text : "(missing)", n);
  return SV_OK;
}

/* <ImageData Origin Spacing Direction>: where its points are. */
static sv_status on_image(vtu_parser *p, const XML_Char **atts)
{
  static const double identity[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  memcpy(p->direction, identity, sizeof identity);
  p->spacing[0] = p->spacing[1] = p->spacing[2] = 1;
  const char *o = attr(atts, "Origin"), *sp = attr(atts, "Spacing"), *dir = attr(atts, "Direction");
  if (o)
    SV_CALL(parse_numbers(p, o, "Origin", p->origin, 3));
  if (sp)
    SV_CALL(parse_numbers(p, sp, "Spacing", p->spacing, 3));
  if (dir)
    SV_CALL(parse_numbers(p, dir, "Direction", p->direction, 9));
  for (int d = 0; d < 3; ++d)
    SV_CHECK(p->spacing[d] != 0, SV_ERR_FORMAT, "%s: line %ld: Spacing '%s' has a zero", p->file, line_of(p), sp);
  const double *m = p->direction;
  const double det = m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) +
                     m[2] * (m[3] * m[7] - m[4] * m[6]);
  SV_CHECK(fabs(det) > 1e-12, SV_ERR_FORMAT, "%s: line %ld: Direction '%s' is singular (flat cells)", p->file,
           line_of(p), dir);
  return SV_OK;
}

static sv_status on_piece(vtu_parser *p, const XML_Char **atts)
{
  SV_CHECK(p->npieces < 1 << 20, SV_ERR_FORMAT, "%s: too many pieces", p->file);
  SV_CALL(SV_REALLOC(p->pieces, (size_t)p->npieces + 1, "pieces"));
  vtu_piece *pc = &p->pieces[p->npieces];
  memset(pc, 0, sizeof *pc);
  pc->line = line_of(p);
  if (p->grid == GRID_UNSTRUCTURED) {
    SV_CALL(parse_count(p, attr(atts, "NumberOfPoints"), "NumberOfPoints", &pc->npoints));
    SV_CALL(parse_count(p, attr(atts, "NumberOfCells"), "NumberOfCells", &pc->ncells));
  } else { /* the extent says both */
    char what[64];
    snprintf(what, sizeof what, "line %ld: Piece", pc->line);
    SV_CALL(sv_structured_extent(attr(atts, "Extent"), p->file, what, pc->extent));
    const int64_t np = sv_structured_points(pc->extent);
    /* every point takes at least one byte somewhere (an image's points none: its values do) */
    SV_CHECK(np <= p->src->size * (int64_t)SV_MAX_COMPRESSION_RATIO, SV_ERR_FORMAT,
             "%s: line %ld: an extent of %lld points is more than a %lld-byte file can hold", p->file, pc->line,
             (long long)np, (long long)p->src->size);
    pc->npoints = np;
    pc->ncells = sv_structured_cells(pc->extent);
  }
  p->npieces++;
  return SV_OK;
}

static da_role role_for(vtu_parser *p, const char *name)
{
  const char *sec = parent(p, 1);
  if (strcmp(sec, "Points") == 0)
    return ROLE_POINTS;
  if (strcmp(sec, "Cells") == 0) {
    if (strcmp(name, "connectivity") == 0) return ROLE_CONN;
    if (strcmp(name, "offsets") == 0) return ROLE_OFFSETS;
    if (strcmp(name, "types") == 0) return ROLE_TYPES;
    return ROLE_IGNORE; /* faces, faceoffsets of polyhedra */
  }
  if (strcmp(sec, "PointData") == 0) {
    const int gids = p->npieces > 0 && strcmp(p->pieces[p->npieces - 1].global_ids, name) == 0;
    return gids || sv_read_wants_array(p->opts, name) ? ROLE_POINT_DATA : ROLE_IGNORE;
  }
  if (strcmp(sec, "CellData") == 0)
    return sv_read_wants_array(p->opts, name) ? ROLE_CELL_DATA : ROLE_IGNORE;
  if (strcmp(sec, "FieldData") == 0 && strcmp(name, "TimeValue") == 0)
    return ROLE_TIME;
  return ROLE_IGNORE;
}

/* Values the array must have, or -1 when only the data says (connectivity, field data). */
static int64_t expected_values(const vtu_parser *p, const da_decl *d)
{
  const vtu_piece *pc = d->piece >= 0 ? &p->pieces[d->piece] : NULL;
  switch (d->role) {
  case ROLE_POINTS: return pc->npoints * 3;
  case ROLE_OFFSETS: case ROLE_TYPES: return pc->ncells;
  case ROLE_POINT_DATA: return pc->npoints * d->ncomp;
  case ROLE_CELL_DATA: return pc->ncells * d->ncomp;
  default: return -1;
  }
}

static sv_scalar_type stored_type(const da_decl *d)
{
  switch (d->role) {
  case ROLE_POINTS: case ROLE_TIME: return SV_FLOAT64;
  case ROLE_CONN: case ROLE_OFFSETS: return SV_INT64;
  case ROLE_TYPES: return SV_UINT8;
  default: return d->type;
  }
}

static sv_status on_dataarray(vtu_parser *p, const XML_Char **atts)
{
  const char *sec = parent(p, 1);
  const int in_piece = strcmp(parent(p, 2), "Piece") == 0;
  const int field = strcmp(sec, "FieldData") == 0;
  p->cur = -1;
  if (!field && !in_piece)
    return SV_OK; /* PPointData-like declarations or unknown places: nothing to read */
  const char *name = attr(atts, "Name");
  if (!name)
    name = strcmp(sec, "Points") == 0 ? "Points" : "";
  if (strcmp(sec, "PointData") == 0 || strcmp(sec, "CellData") == 0)
    SV_CALL(sv_name_list_add(&p->seen, name));
  da_role role = role_for(p, name);
  const char *type_name = attr(atts, "type");
  SV_CHECK(type_name, SV_ERR_FORMAT, "%s: line %ld: DataArray '%s' has no type", p->file, line_of(p), name);
  sv_scalar_type type;
  if (sv_scalar_parse(type_name, &type) != SV_OK) {
    SV_CHECK(role == ROLE_POINT_DATA || role == ROLE_CELL_DATA || role == ROLE_IGNORE ||
                 role == ROLE_TIME,
             SV_ERR_FORMAT, "%s: line %ld: DataArray '%s' has type '%s'", p->file, line_of(p), name, type_name);
    if (role != ROLE_IGNORE && strcmp(type_name, "String") != 0)
      SV_WARN("%s: line %ld: array '%s' of type %s skipped", p->file, line_of(p), name, type_name);
    return SV_OK;
  }
  if (role == ROLE_IGNORE)
    return SV_OK;
  SV_CHECK(p->npieces > 0 || field, SV_ERR_FORMAT, "%s: line %ld: DataArray outside a Piece", p->file, line_of(p));
  const char *nc = attr(atts, "NumberOfComponents");
  int ncomp = nc ? atoi(nc) : 1;
  if (role == ROLE_POINT_DATA || role == ROLE_CELL_DATA) {
    if (ncomp < 1 || ncomp > SV_MAX_COMPONENTS) {
      SV_CHECK(ncomp >= 1, SV_ERR_FORMAT, "%s: line %ld: DataArray '%s' has %s components", p->file,
               line_of(p), name, nc);
      SV_WARN("%s: line %ld: array '%s' has %d components (supervox handles 1 to %d); skipped",
              p->file, line_of(p), name, ncomp, SV_MAX_COMPONENTS);
      return SV_OK;
    }
  } else if (role == ROLE_POINTS) {
    SV_CHECK(ncomp == 3, SV_ERR_FORMAT, "%s: line %ld: Points have %d components, expected 3", p->file,
             line_of(p), ncomp);
  } else {
    SV_CHECK(ncomp == 1, SV_ERR_FORMAT, "%s: line %ld: DataArray '%s' has %d components, expected 1",
             p->file, line_of(p), name, ncomp);
  }
  const char *fmt = attr(atts, "format");
  da_encoding enc;
  if (!fmt || strcmp(fmt, "ascii") == 0)
    enc = ENC_ASCII;
  else if (strcmp(fmt, "binary") == 0)
    enc = ENC_BINARY;
  else if (strcmp(fmt, "appended") == 0)
    enc = ENC_APPENDED;
  else
    return sv_error(SV_ERR_FORMAT, "%s: line %ld: DataArray '%s' has format '%s'", p->file, line_of(p), name, fmt);
  int64_t offset = 0;
  if (enc == ENC_APPENDED) {
    const char *o = attr(atts, "offset");
    char *end;
    long long v = o ? strtoll(o, &end, 10) : -1;
    SV_CHECK(o && end != o && *end == '\0' && v >= 0, SV_ERR_FORMAT,
             "%s: line %ld: DataArray '%s' has a bad offset '%s'", p->file, line_of(p), name, o ? o : "(missing)");
    offset = v;
  }
  SV_CHECK(p->ndecls < 1 << 20, SV_ERR_FORMAT, "%s: too many arrays", p->file);
  SV_CALL(SV_REALLOC(p->decls, (size_t)p->ndecls + 1, "array declarations"));
  da_decl *d = &p->decls[p->ndecls];
  memset(d, 0, sizeof *d);
  d->role = role;
  d->piece = field ? -1 : p->npieces - 1;
  snprintf(d->name, sizeof d->name, "%s", name);
  d->type = type;
  d->ncomp = ncomp;
  d->enc = enc;
  d->offset = offset;
  d->line = line_of(p);
  snprintf(d->what, sizeof d->what, "DataArray '%s' (line %ld)", name, d->line);
  vtu_piece *pc = d->piece >= 0 ? &p->pieces[d->piece] : NULL;
  if (pc) {
    int *seen = role == ROLE_POINTS ? &pc->has_points
                : role == ROLE_CONN ? &pc->has_conn
                : role == ROLE_OFFSETS ? &pc->has_offsets
                : role == ROLE_TYPES ? &pc->has_types
                                     : NULL;
    if (seen) {
      SV_CHECK(!*seen, SV_ERR_FORMAT, "%s: line %ld: a second '%s' array in one piece", p->file, d->line, name);
      *seen = 1;
    }
  }
  p->cur = p->ndecls++;
  return SV_OK;
}

/* Sink for one declaration; buffers of known size are allocated here. */
static sv_status open_sink(vtu_parser *p, da_decl *d, value_sink *s, int64_t known)
{
  int64_t n = known;
  if (n < 0)
    n = expected_values(p, d);
  void *buf = NULL;
  if (n >= 0) {
    /* Offsets get one slot in front for the leading 0. */
    SV_CALL(sv_alloc(&buf, (size_t)n + (d->role == ROLE_OFFSETS), sv_scalar_size(stored_type(d)), d->what));
    d->data = buf;
    if (d->role == ROLE_OFFSETS)
      buf = (int64_t *)buf + 1;
  }
  sink_init(s, d->type, p->swap, stored_type(d), buf, n < 0 ? 0 : n, n < 0, p->file, d->what);
  return SV_OK;
}

static sv_status close_sink(vtu_parser *p, da_decl *d, value_sink *s)
{
  SV_CALL(sink_finish(s));
  int64_t want = expected_values(p, d);
  if (want >= 0)
    SV_CHECK(s->count == want, SV_ERR_FORMAT, "%s: %s has %lld values, expected %lld", p->file, d->what,
             (long long)s->count, (long long)want);
  if (s->growable) {
    d->data = s->data;
    s->growable = 0; /* ownership moves to the declaration */
  }
  d->count = s->count;
  d->done = 1;
  return SV_OK;
}

static sv_status feed_binblock(void *user, const unsigned char *bytes, size_t n)
{
  binblock *bb = user;
  size_t used = 0;
  if (binblock_done(bb))
    return SV_OK; /* bytes after the array (padding of the last run) */
  return binblock_feed(bb, bytes, n, &used);
}

static sv_status begin_inline(vtu_parser *p)
{
  da_decl *d = &p->decls[p->cur];
  int64_t n = expected_values(p, d);
  if (d->enc == ENC_ASCII) {
    if (n >= 0)
      SV_CHECK(n <= p->src->size, SV_ERR_FORMAT, "%s: %s: %lld ascii values cannot fit in the file",
               p->file, d->what, (long long)n);
    SV_CALL(open_sink(p, d, &p->sink, -1));
  } else {
    /* The size comes from the binary header, so allocation waits for it (binblock). */
    if (n >= 0)
      SV_CHECK(n <= p->src->size * (int64_t)SV_MAX_COMPRESSION_RATIO, SV_ERR_FORMAT,
               "%s: %s: %lld values cannot fit in the file", p->file, d->what, (long long)n);
    SV_CALL(open_sink(p, d, &p->sink, -1));
    int64_t expect = n >= 0 ? n * (int64_t)sv_scalar_size(d->type) : -1;
    binblock_init(&p->bb, p->width, p->swap, p->comp, &p->sink, expect, p->src->size, p->file, d->what);
    b64_init(&p->b64, feed_binblock, &p->bb, p->file, d->what);
  }
  p->inline_active = 1;
  return SV_OK;
}

static sv_status end_inline(vtu_parser *p)
{
  da_decl *d = &p->decls[p->cur];
  sv_status st = SV_OK;
  if (d->enc == ENC_BINARY) {
    st = b64_finish(&p->b64);
    if (st == SV_OK && !binblock_done(&p->bb))
      st = sv_error(SV_ERR_FORMAT, "%s: %s: binary data ends early", p->file, d->what);
    binblock_free(&p->bb);
  }
  if (st == SV_OK)
    st = close_sink(p, d, &p->sink);
  if (st != SV_OK)
    sink_release(&p->sink);
  p->inline_active = 0;
  return st;
}

static void XMLCALL on_start(void *user, const XML_Char *name, const XML_Char **atts)
{
  vtu_parser *p = user;
  if (p->status != SV_OK)
    return;
  sv_status st = SV_OK;
  if (p->depth >= MAX_DEPTH) {
    fail(p, sv_error(SV_ERR_FORMAT, "%s: line %ld: elements nested too deep", p->file, line_of(p)));
    return;
  }
  if (p->depth == 0 && strcmp(name, "VTKFile") != 0) {
    fail(p, sv_error(SV_ERR_FORMAT, "%s: the root element is <%s>, not <VTKFile>", p->file, name));
    return;
  }
  if (strcmp(name, "VTKFile") == 0 && p->depth == 0)
    st = on_vtkfile(p, atts);
  else if (p->depth == 1 && p->seen_file && strcmp(name, GRID_NAMES[p->grid]) == 0) {
    p->seen_grid = 1;
    if (p->grid == GRID_IMAGE)
      st = on_image(p, atts);
  } else if (strcmp(name, "Piece") == 0 && p->depth == 2 && strcmp(parent(p, 1), GRID_NAMES[p->grid]) == 0)
    st = on_piece(p, atts);
  else if (strcmp(name, "DataArray") == 0) {
    if (p->inline_active) {
      fail(p, sv_error(SV_ERR_FORMAT, "%s: line %ld: a DataArray inside a DataArray", p->file, line_of(p)));
      return;
    }
    st = on_dataarray(p, atts);
    if (st == SV_OK && p->cur >= 0 && p->decls[p->cur].enc != ENC_APPENDED)
      st = begin_inline(p);
  } else if (strcmp(name, "AppendedData") == 0 && p->depth == 1) {
    const char *enc = attr(atts, "encoding");
    if (enc && strcmp(enc, "raw") == 0) {
      p->appended_base64 = 0;
    } else if (enc && strcmp(enc, "base64") == 0) {
      p->appended_base64 = 1;
    } else {
      fail(p, sv_error(SV_ERR_FORMAT, "%s: line %ld: AppendedData encoding '%s'", p->file, line_of(p),
                       enc ? enc : "(missing)"));
      return;
    }
    p->appended = 1;
    p->appended_start = (int64_t)XML_GetCurrentByteIndex(p->xp) + XML_GetCurrentByteCount(p->xp);
    XML_StopParser(p->xp, XML_FALSE); /* what follows is not XML */
    return;
  }
  if (st != SV_OK) {
    fail(p, st);
    return;
  }
  snprintf(p->stack[p->depth], sizeof p->stack[0], "%s", name);
  p->depth++;
  if (p->inline_active && strcmp(name, "DataArray") == 0)
    p->inline_depth = p->depth;
}

static void XMLCALL on_end(void *user, const XML_Char *name)
{
  vtu_parser *p = user;
  if (p->status != SV_OK)
    return;
  if (strcmp(name, "DataArray") == 0 && p->cur >= 0) {
    if (p->inline_active) {
      sv_status st = end_inline(p);
      if (st != SV_OK) {
        fail(p, st);
        return;
      }
    }
    p->cur = -1;
  }
  p->depth--;
}

static void XMLCALL on_text(void *user, const XML_Char *s, int len)
{
  vtu_parser *p = user;
  if (p->status != SV_OK || !p->inline_active || p->depth != p->inline_depth)
    return;
  da_decl *d = &p->decls[p->cur];
  sv_status st = d->enc == ENC_ASCII ? sink_text(&p->sink, s, (size_t)len) : b64_feed(&p->b64, s, (size_t)len);
  if (st != SV_OK)
    fail(p, st);
}

/* ---- appended data ---- */

static sv_status read_appended(vtu_parser *p, da_decl *d, int64_t data_start)
{
  SV_CHECK(d->offset <= p->src->size - data_start, SV_ERR_FORMAT,
           "%s: %s: appended offset %lld is past the end of the file (truncated?)", p->file, d->what,
           (long long)d->offset);
  int64_t pos = data_start + d->offset;
  int64_t n = expected_values(p, d);
  if (d->role == ROLE_CONN) {
    /* Offsets were read first: their last value is the connectivity length. */
    const da_decl *off = NULL;
    for (int i = 0; i < p->ndecls; ++i)
      if (p->decls[i].piece == d->piece && p->decls[i].role == ROLE_OFFSETS)
        off = &p->decls[i];
    if (off && off->done && off->count > 0)
      n = ((const int64_t *)off->data)[off->count];
  }
  value_sink s;
  if (n >= 0)
    SV_CHECK(n <= p->src->size * (int64_t)SV_MAX_COMPRESSION_RATIO, SV_ERR_FORMAT,
             "%s: %s: %lld values cannot fit in the file", p->file, d->what, (long long)n);
  SV_CALL(open_sink(p, d, &s, n >= 0 ? n : -1));
  const int64_t expect = n >= 0 ? n * (int64_t)sv_scalar_size(d->type) : -1;
  binblock bb;
  binblock_init(&bb, p->width, p->swap, p->comp, &s, expect, p->src->size - pos, p->file, d->what);
  b64_stream b64;
  b64_init(&b64, feed_binblock, &bb, p->file, d->what);
  sv_status st = SV_OK;
  unsigned char *chunk = NULL;
  SV_TRY(st, SV_ALLOC(chunk, CHUNK, "a read buffer"), done);
  while (!binblock_done(&bb)) {
    uint64_t raw = binblock_raw_remaining(&bb);
    if (!p->appended_base64 && raw > 0 && !s.swap && s.src == s.dst && s.ncarry == 0) {
      /* Straight into the destination: no copy. */
      size_t w = sv_scalar_size(s.src);
      SV_TRY(st, sv_bytes_read(p->src, pos, (char *)s.data + (size_t)s.count * w, (size_t)raw), done);
      s.count += (int64_t)(raw / w);
      pos += (int64_t)raw;
      bb.remaining = 0;
      bb.state = BB_DONE;
      break;
    }
    size_t got;
    SV_TRY(st, sv_bytes_read_some(p->src, pos, chunk, CHUNK, &got), done);
    SV_TRY_CHECK(st, got > 0, done, SV_ERR_FORMAT, "%s: %s: the file ends inside the data (truncated)",
                 p->file, d->what);
    if (!p->appended_base64) {
      size_t used;
      SV_TRY(st, binblock_feed(&bb, chunk, got, &used), done);
      pos += (int64_t)used;
      continue;
    }
    /* Base64: feed no more quads than the bytes still needed, so the next array's text (or
     * the closing tag) is never read as ours. */
    uint64_t need = binblock_bytes_needed(&bb);
    uint64_t max_chars = 4 * ((need + 2) / 3) - (uint64_t)b64.nquad;
    size_t i = 0, nb64 = 0;
    while (i < got && nb64 < max_chars) {
      char c = (char)chunk[i++];
      if (c == ' ' || c == '\n' || c == '\r' || c == '\t')
        continue;
      SV_TRY_CHECK(st, c != '<' && c != '_', done, SV_ERR_FORMAT, "%s: %s: base64 data ends early",
                   p->file, d->what);
      ++nb64;
    }
    SV_TRY(st, b64_feed(&b64, (const char *)chunk, i), done);
    pos += (int64_t)i;
  }
  SV_TRY(st, close_sink(p, d, &s), done);
done:
  free(chunk);
  binblock_free(&bb);
  if (st != SV_OK)
    sink_release(&s);
  return st;
}

/* ---- assembly ---- */

static da_decl *find_decl(vtu_parser *p, int piece, da_role role)
{
  for (int i = 0; i < p->ndecls; ++i)
    if (p->decls[i].piece == piece && p->decls[i].role == role)
      return &p->decls[i];
  return NULL;
}

static sv_status build_piece(vtu_parser *p, int k, sv_mesh **out)
{
  vtu_piece *pc = &p->pieces[k];
  sv_mesh *m = NULL;
  sv_status st = SV_OK;
  da_decl *pts = find_decl(p, k, ROLE_POINTS), *conn = find_decl(p, k, ROLE_CONN),
          *off = find_decl(p, k, ROLE_OFFSETS), *typ = find_decl(p, k, ROLE_TYPES);
  SV_CHECK(pc->npoints == 0 || (pts && pts->done) || p->grid == GRID_IMAGE, SV_ERR_FORMAT,
           "%s: line %ld: piece %d has %lld points but no Points array", p->file, pc->line, k,
           (long long)pc->npoints);
  if (p->grid == GRID_IMAGE) { /* its points cost the file nothing: its arrays, read, bound them */
    int read = 0;
    for (int i = 0; i < p->ndecls; ++i)
      read |= p->decls[i].piece == k && p->decls[i].done &&
              (p->decls[i].role == ROLE_POINT_DATA || p->decls[i].role == ROLE_CELL_DATA);
    SV_CHECK(read, SV_ERR_FORMAT, "%s: line %ld: an image piece of %lld points with no point or cell data read: "
             "nothing to render", p->file, pc->line, (long long)pc->npoints);
  }
  SV_CALL(sv_mesh_create(&m));
  if (p->grid == GRID_IMAGE) { /* an image's points from its origin, spacing and direction */
    SV_TRY(st, sv_structured_image_points(pc->extent, p->origin, p->spacing, p->direction, m), fail);
  } else {
    m->npoints = pc->npoints;
    if (pts) {
      m->points = pts->data;
      pts->data = NULL;
    }
  }
  if (p->grid != GRID_UNSTRUCTURED) { /* a structured grid's cells: hexahedra from its extent */
    const int mirrored = p->grid == GRID_IMAGE ? sv_structured_image_mirrored(p->spacing, p->direction)
                                               : m->points && sv_structured_grid_mirrored(pc->extent, m->points);
    SV_TRY(st, sv_structured_hexahedra(pc->extent, mirrored, m), fail);
  } else if (pc->ncells > 0) {
    SV_TRY_CHECK(st, conn && conn->done && off && off->done && typ && typ->done, fail, SV_ERR_FORMAT,
                 "%s: line %ld: piece %d has %lld cells but lacks its connectivity, offsets or types", p->file,
                 pc->line, k, (long long)pc->ncells);
    m->ncells = pc->ncells;
    m->cell_offsets = off->data;
    off->data = NULL;
    m->cell_offsets[0] = 0;
    m->cell_conn = conn->data;
    conn->data = NULL;
    m->cell_types = typ->data;
    typ->data = NULL;
    SV_TRY(st, sv_vtk_offsets_check(m->cell_offsets, m->ncells, conn->count, p->file), fail);
  }
  for (int i = 0; i < p->ndecls; ++i) {
    da_decl *d = &p->decls[i];
    if (d->piece != k || (d->role != ROLE_POINT_DATA && d->role != ROLE_CELL_DATA) || !d->done)
      continue;
    sv_assoc assoc = d->role == ROLE_POINT_DATA ? SV_POINT_DATA : SV_CELL_DATA;
    if (sv_mesh_find_array(m, d->name, (int)assoc)) {
      SV_WARN("%s: %s: a second array named '%s'; the first is kept", p->file, d->what, d->name);
      continue;
    }
    /* Arrays must exist before cells are converted so cell data is compacted alike. */
    SV_TRY(st, sv_mesh_adopt_array(m, d->name, assoc, d->type, d->ncomp, d->data), fail);
    d->data = NULL;
  }
  if (m->ncells > 0)
    SV_TRY(st, sv_vtk_cells_convert(m, p->file), fail);
  m->piece = k;
  SV_TRY(st, sv_read_finish_mesh(m, pc->global_ids, p->file), fail);
  *out = m;
  return SV_OK;
fail:
  sv_mesh_destroy(&m);
  return st;
}

static void XMLCALL on_start_pdata(void *user, const XML_Char *name, const XML_Char **atts)
{
  /* PointData's GlobalIds attribute names the global point id array. */
  vtu_parser *p = user;
  if (strcmp(name, "PointData") == 0 && p->status == SV_OK && p->npieces > 0 &&
      strcmp(parent(p, 1), "Piece") == 0) {
    const char *g = attr(atts, "GlobalIds");
    if (g)
      snprintf(p->pieces[p->npieces - 1].global_ids, sizeof p->pieces[0].global_ids, "%s", g);
  }
  on_start(user, name, atts);
}

static sv_status parse_xml(vtu_parser *p)
{
  sv_status st = SV_OK;
  char *chunk = NULL;
  SV_CALL(SV_ALLOC(chunk, CHUNK, "a read buffer"));
  p->xp = XML_ParserCreate(NULL);
  SV_TRY_CHECK(st, p->xp, done, SV_ERR_NOMEM, "%s: cannot create an XML parser", p->file);
  XML_SetUserData(p->xp, p);
  XML_SetElementHandler(p->xp, on_start_pdata, on_end);
  XML_SetCharacterDataHandler(p->xp, on_text);
  int64_t pos = 0;
  for (;;) {
    size_t got;
    SV_TRY(st, sv_bytes_read_some(p->src, pos, chunk, CHUNK, &got), done);
    pos += (int64_t)got;
    const int last = got == 0;
    if (XML_Parse(p->xp, chunk, (int)got, last) != XML_STATUS_OK) {
      if (p->status != SV_OK) {
        st = p->status;
      } else if (p->appended) {
        st = SV_OK;
      } else {
        st = sv_error(SV_ERR_FORMAT, "%s: line %lu, column %lu: %s", p->file,
                      (unsigned long)XML_GetCurrentLineNumber(p->xp),
                      (unsigned long)XML_GetCurrentColumnNumber(p->xp),
                      XML_ErrorString(XML_GetErrorCode(p->xp)));
      }
      break;
    }
    if (last)
      break;
  }
  if (st == SV_OK && p->status != SV_OK)
    st = p->status;
  if (st == SV_OK) {
    SV_TRY_CHECK(st, p->seen_file && p->seen_grid, done, SV_ERR_FORMAT,
                 "%s: no <VTKFile type=\"%s\"> with an <%s>", p->file, GRID_NAMES[p->grid], GRID_NAMES[p->grid]);
  }
done:
  if (p->inline_active) {
    sink_release(&p->sink);
    binblock_free(&p->bb);
    p->inline_active = 0;
  }
  if (p->xp)
    XML_ParserFree(p->xp);
  p->xp = NULL;
  free(chunk);
  return st;
}

/* The data after <AppendedData ...> starts after an underscore. */
static sv_status find_appended_start(vtu_parser *p, int64_t *start)
{
  unsigned char buf[256];
  size_t got;
  SV_CALL(sv_bytes_read_some(p->src, p->appended_start, buf, sizeof buf, &got));
  for (size_t i = 0; i < got; ++i) {
    if (buf[i] == '_') {
      *start = p->appended_start + (int64_t)i + 1;
      return SV_OK;
    }
    SV_CHECK(buf[i] == ' ' || buf[i] == '\n' || buf[i] == '\r' || buf[i] == '\t', SV_ERR_FORMAT,
             "%s: byte %lld: <AppendedData> must be followed by '_'", p->file,
             (long long)(p->appended_start + (int64_t)i));
  }
  return sv_error(SV_ERR_FORMAT, "%s: no '_' after <AppendedData> (truncated?)", p->file);
}

static sv_status check_tail(vtu_parser *p)
{
  char buf[512];
  int64_t from = p->src->size > (int64_t)sizeof buf - 1 ? p->src->size - (int64_t)sizeof buf + 1 : 0;
  size_t got;
  SV_CALL(sv_bytes_read_some(p->src, from, buf, sizeof buf - 1, &got));
  buf[got] = '\0';
  for (size_t i = 0; i < got; ++i)
    if (buf[i] == '\0')
      buf[i] = ' ';
  SV_CHECK(strstr(buf, "</VTKFile>"), SV_ERR_FORMAT,
           "%s: truncated: the file does not end with </VTKFile>", p->file);
  return SV_OK;
}

static void parser_free(vtu_parser *p)
{
  for (int i = 0; i < p->ndecls; ++i)
    free(p->decls[i].data);
  free(p->decls);
  free(p->pieces);
  sv_name_list_free(&p->seen);
}

sv_status sv_read_vtu(const sv_bytes *src, const sv_read_options *o, sv_mesh **out)
{
  *out = NULL;
  vtu_parser p;
  memset(&p, 0, sizeof p);
  p.src = src;
  p.file = src->name;
  p.opts = o;
  p.cur = -1;
  sv_status st = SV_OK;
  sv_mesh **meshes = NULL;
  SV_TRY(st, parse_xml(&p), done);
  int needs_appended = 0;
  for (int i = 0; i < p.ndecls; ++i)
    needs_appended |= p.decls[i].enc == ENC_APPENDED;
  SV_TRY_CHECK(st, !needs_appended || p.appended, done, SV_ERR_FORMAT,
               "%s: arrays refer to appended data but there is no <AppendedData> (truncated?)", p.file);
  if (p.appended) {
    int64_t data_start = 0;
    SV_TRY(st, check_tail(&p), done);
    SV_TRY(st, find_appended_start(&p, &data_start), done);
    /* Offsets before connectivity, so the connectivity's size is known. */
    sv_progress bar;
    sv_progress_begin(&bar, "reading", p.src->size);
    for (int pass = 0; pass < 2; ++pass)
      for (int i = 0; i < p.ndecls; ++i) {
        da_decl *d = &p.decls[i];
        if (d->enc == ENC_APPENDED && !d->done && (pass == 1 || d->role == ROLE_OFFSETS)) {
          st = read_appended(&p, d, data_start);
          if (st != SV_OK) {
            sv_progress_end(&bar);
            goto done;
          }
          sv_progress_update(&bar, data_start + d->offset);
        }
      }
    sv_progress_end(&bar);
  }
  SV_TRY_CHECK(st, p.npieces > 0, done, SV_ERR_FORMAT, "%s: no <Piece> in the file", p.file);
  SV_TRY(st, sv_read_check_requested(o, &p.seen, p.file), done);
  SV_TRY(st, SV_CALLOC(meshes, (size_t)p.npieces, "pieces"), done);
  for (int k = 0; k < p.npieces; ++k)
    SV_TRY(st, build_piece(&p, k, &meshes[k]), done);
  da_decl *t = find_decl(&p, -1, ROLE_TIME);
  if (p.npieces == 1) {
    *out = meshes[0];
    meshes[0] = NULL;
  } else {
    SV_TRY(st, sv_mesh_merge((const sv_mesh *const *)meshes, p.npieces, 0, p.file, out), done);
  }
  if (t && t->done && t->count > 0) {
    (*out)->time = ((const double *)t->data)[0];
    (*out)->has_time = 1;
  }
done:
  if (meshes)
    for (int k = 0; k < p.npieces; ++k)
      sv_mesh_destroy(&meshes[k]);
  free(meshes);
  parser_free(&p);
  return st;
}
