/* The legacy VTK reader (DATASET UNSTRUCTURED_GRID, ASCII or BINARY, versions 2.0 to 5.1).
 *
 * Binary data is big-endian and follows its keyword line; ascii data is whitespace-separated.
 * Version 5.1 writes cells as OFFSETS and CONNECTIVITY arrays; older versions as
 * [count id id ...] per cell. Array names escape spaces as %20. */
#include "io/decode.h"
#include "io/readers.h"
#include "io/vtk_cells.h"

#include "supervox/log.h"

#include "core/alloc.h"

#include <ctype.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

enum { LEX_BUF = 1 << 16 };

typedef struct lexer {
  const sv_bytes *src;
  const char *file;
  int64_t pos;          /* next byte to deliver */
  int64_t buf_start;
  size_t buf_len;
  unsigned char buf[LEX_BUF];
} lexer;

static int lex_getc(lexer *lx)
{
  if (lx->pos < lx->buf_start || lx->pos >= lx->buf_start + (int64_t)lx->buf_len) {
    size_t got = 0;
    if (sv_bytes_read_some(lx->src, lx->pos, lx->buf, sizeof lx->buf, &got) != SV_OK || got == 0)
      return EOF;
    lx->buf_start = lx->pos;
    lx->buf_len = got;
  }
  return lx->buf[lx->pos++ - lx->buf_start];
}

static int lex_peekc(lexer *lx)
{
  int c = lex_getc(lx);
  if (c != EOF)
    lx->pos--;
  return c;
}

/* Next whitespace-separated word ("" at the end of the file). */
static sv_status lex_word(lexer *lx, char *w, size_t cap)
{
  int c;
  while ((c = lex_getc(lx)) != EOF && isspace(c))
    ;
  size_t n = 0;
  while (c != EOF && !isspace(c)) {
    SV_CHECK(n + 1 < cap, SV_ERR_FORMAT, "%s: byte %lld: a word longer than %zu characters", lx->file,
             (long long)lx->pos, cap - 1);
    w[n++] = (char)c;
    c = lex_getc(lx);
  }
  if (c != EOF)
    lx->pos--; /* leave the separator: binary data starts after the line's end */
  w[n] = '\0';
  return SV_OK;
}

static sv_status lex_line(lexer *lx, char *line, size_t cap)
{
  size_t n = 0;
  int c;
  while ((c = lex_getc(lx)) != EOF && c != '\n') {
    if (n + 1 < cap)
      line[n++] = (char)c;
  }
  while (n > 0 && (line[n - 1] == '\r' || line[n - 1] == ' '))
    n--;
  line[n] = '\0';
  return SV_OK;
}

/* Binary data begins after the newline that ends the keyword line. */
static void lex_skip_to_next_line(lexer *lx)
{
  int c;
  while ((c = lex_getc(lx)) != EOF && c != '\n')
    ;
}

static sv_status lex_count(lexer *lx, const char *what, int64_t *out)
{
  char w[64];
  SV_CALL(lex_word(lx, w, sizeof w));
  char *end;
  long long v = strtoll(w, &end, 10);
  SV_CHECK(w[0] && *end == '\0' && v >= 0, SV_ERR_FORMAT, "%s: byte %lld: %s is '%s', not a count",
           lx->file, (long long)lx->pos, what, w);
  SV_CHECK(v <= lx->src->size, SV_ERR_FORMAT, "%s: byte %lld: %s = %lld is more than the file can hold",
           lx->file, (long long)lx->pos, what, v);
  *out = v;
  return SV_OK;
}

static sv_status legacy_type(lexer *lx, const char *w, sv_scalar_type *t)
{
  static const struct { const char *name; sv_scalar_type t; } table[] = {
    {"char", SV_INT8}, {"signed_char", SV_INT8}, {"unsigned_char", SV_UINT8},
    {"short", SV_INT16}, {"unsigned_short", SV_UINT16}, {"int", SV_INT32},
    {"unsigned_int", SV_UINT32}, {"long", SV_INT64}, {"unsigned_long", SV_UINT64},
    {"vtktypeint64", SV_INT64}, {"vtktypeuint64", SV_UINT64}, {"vtktypeint32", SV_INT32},
    {"vtktypeuint32", SV_UINT32}, {"vtkIdType", SV_INT32}, {"float", SV_FLOAT32},
    {"double", SV_FLOAT64},
  };
  for (size_t i = 0; i < sizeof table / sizeof table[0]; ++i)
    if (strcasecmp(w, table[i].name) == 0) {
      *t = table[i].t;
      return SV_OK;
    }
  return sv_error(SV_ERR_UNSUPPORTED, "%s: byte %lld: data type '%s' is not supported", lx->file,
                  (long long)lx->pos, w);
}

/* "%20" in legacy names stands for a space (any %XX for a byte). */
static void decode_name(char *s)
{
  char *o = s;
  for (char *i = s; *i; ++i) {
    if (i[0] == '%' && isxdigit((unsigned char)i[1]) && isxdigit((unsigned char)i[2])) {
      char hex[3] = {i[1], i[2], 0};
      *o++ = (char)strtol(hex, NULL, 16);
      i += 2;
    } else {
      *o++ = *i;
    }
  }
  *o = '\0';
}

typedef struct legacy {
  lexer lx;
  int binary;
  int version_major, version_minor;
  sv_mesh *m;
  int64_t *offsets;  /* ncells + 1 */
  int64_t noffsets;
  int64_t *conn;
  int64_t nconn;
  uint8_t *types;
  int64_t ntypes;
  int have_points;
  sv_assoc assoc;
  int64_t assoc_n;
  char global_ids[256];
  const sv_read_options *opts;
  sv_name_list seen;
} legacy;

/* Reads n values of type t into dst (NULL: read and drop). */
static sv_status read_values(legacy *L, sv_scalar_type t, sv_scalar_type dst_type, void *dst, int64_t n,
                             const char *what)
{
  lexer *lx = &L->lx;
  const size_t w = sv_scalar_size(t);
  SV_CHECK(n <= lx->src->size - lx->pos + 1, SV_ERR_FORMAT,
           "%s: %s: %lld values cannot fit in the rest of the file (truncated?)", lx->file, what, (long long)n);
  value_sink s;
  void *drop = NULL;
  if (!dst) {
    SV_CALL(sv_alloc(&drop, (size_t)(n ? n : 1), sv_scalar_size(dst_type), what));
    dst = drop;
  }
  /* Legacy binary data is big-endian. */
  const int little_endian_host = 1 == *(const unsigned char *)&(const int){1};
  sink_init(&s, t, little_endian_host, dst_type, dst, n, 0, lx->file, what);
  sv_status st = SV_OK;
  if (L->binary) {
    lex_skip_to_next_line(lx);
    uint64_t bytes = (uint64_t)n * w;
    SV_TRY_CHECK(st, (int64_t)bytes <= lx->src->size - lx->pos, done, SV_ERR_FORMAT,
                 "%s: %s: needs %llu bytes at byte %lld but the file ends first (truncated)", lx->file,
                 what, (unsigned long long)bytes, (long long)lx->pos);
    unsigned char chunk[1 << 15];
    while (bytes > 0) {
      size_t k = bytes < sizeof chunk ? (size_t)bytes : sizeof chunk;
      SV_TRY(st, sv_bytes_read(lx->src, lx->pos, chunk, k), done);
      lx->pos += (int64_t)k;
      SV_TRY(st, sink_bytes(&s, chunk, k), done);
      bytes -= k;
    }
  } else {
    char word[128];
    for (int64_t i = 0; i < n; ++i) {
      SV_TRY(st, lex_word(lx, word, sizeof word), done);
      SV_TRY_CHECK(st, word[0], done, SV_ERR_FORMAT, "%s: %s: the file ends after %lld of %lld values",
                   lx->file, what, (long long)i, (long long)n);
      /* Writers end every line: a number cut off by the end of the file may be cut short. */
      SV_TRY_CHECK(st, lex_peekc(lx) != EOF, done, SV_ERR_FORMAT,
                   "%s: %s: the file ends inside a number (truncated?)", lx->file, what);
      size_t len = strlen(word);
      word[len] = ' ';
      SV_TRY(st, sink_text(&s, word, len + 1), done);
    }
  }
  SV_TRY(st, sink_finish(&s), done);
  SV_TRY_CHECK(st, s.count == n, done, SV_ERR_FORMAT, "%s: %s: %lld values, expected %lld", lx->file, what,
               (long long)s.count, (long long)n);
done:
  free(drop);
  return st;
}

static sv_status read_points(legacy *L)
{
  int64_t n;
  char w[64];
  SV_CALL(lex_count(&L->lx, "POINTS count", &n));
  SV_CALL(lex_word(&L->lx, w, sizeof w));
  sv_scalar_type t = SV_FLOAT64;
  SV_CALL(legacy_type(&L->lx, w, &t));
  SV_CALL(sv_mesh_alloc_points(L->m, n));
  SV_CALL(read_values(L, t, SV_FLOAT64, L->m->points, 3 * n, "POINTS"));
  L->have_points = 1;
  return SV_OK;
}

static sv_status read_cells(legacy *L)
{
  int64_t a = 0, b = 0;
  SV_CALL(lex_count(&L->lx, "CELLS count", &a));
  SV_CALL(lex_count(&L->lx, "CELLS size", &b));
  SV_CHECK(!L->offsets, SV_ERR_FORMAT, "%s: CELLS appears twice", L->lx.file);
  if (L->version_major >= 5) {
    /* CELLS noffsets nconn / OFFSETS type / CONNECTIVITY type */
    char w[64];
    sv_scalar_type t = SV_FLOAT64;
    SV_CHECK(a >= 1, SV_ERR_FORMAT, "%s: CELLS needs at least one offset", L->lx.file);
    SV_CALL(lex_word(&L->lx, w, sizeof w));
    SV_CHECK(strcasecmp(w, "OFFSETS") == 0, SV_ERR_FORMAT, "%s: byte %lld: expected OFFSETS, found '%s'",
             L->lx.file, (long long)L->lx.pos, w);
    SV_CALL(lex_word(&L->lx, w, sizeof w));
    SV_CALL(legacy_type(&L->lx, w, &t));
    SV_CALL(SV_ALLOC(L->offsets, (size_t)a, "cell offsets"));
    L->noffsets = a;
    SV_CALL(read_values(L, t, SV_INT64, L->offsets, a, "OFFSETS"));
    SV_CALL(lex_word(&L->lx, w, sizeof w));
    SV_CHECK(strcasecmp(w, "CONNECTIVITY") == 0, SV_ERR_FORMAT,
             "%s: byte %lld: expected CONNECTIVITY, found '%s'", L->lx.file, (long long)L->lx.pos, w);
    SV_CALL(lex_word(&L->lx, w, sizeof w));
    SV_CALL(legacy_type(&L->lx, w, &t));
    SV_CALL(SV_ALLOC(L->conn, (size_t)(b ? b : 1), "cell connectivity"));
    L->nconn = b;
    SV_CALL(read_values(L, t, SV_INT64, L->conn, b, "CONNECTIVITY"));
    return sv_vtk_offsets_check(L->offsets, a - 1, b, L->lx.file);
  }
  /* Older layout: per cell its node count, then the ids, all as int. */
  int64_t *raw;
  SV_CALL(SV_ALLOC(raw, (size_t)(b ? b : 1), "cells"));
  sv_status st = read_values(L, SV_INT32, SV_INT64, raw, b, "CELLS");
  if (st == SV_OK)
    st = SV_ALLOC(L->offsets, (size_t)a + 1, "cell offsets");
  if (st == SV_OK)
    st = SV_ALLOC(L->conn, (size_t)(b ? b : 1), "cell connectivity");
  int64_t k = 0, o = 0;
  if (st == SV_OK)
    L->offsets[0] = 0;
  for (int64_t c = 0; st == SV_OK && c < a; ++c) {
    if (k >= b) {
      st = sv_error(SV_ERR_FORMAT, "%s: CELLS: cell %lld starts past the %lld listed values", L->lx.file,
                    (long long)c, (long long)b);
      break;
    }
    int64_t nv = raw[k++];
    if (nv < 0 || nv > b - k) {
      st = sv_error(SV_ERR_FORMAT, "%s: CELLS: cell %lld claims %lld nodes", L->lx.file, (long long)c,
                    (long long)nv);
      break;
    }
    memcpy(&L->conn[o], &raw[k], sizeof(int64_t) * (size_t)nv);
    k += nv;
    o += nv;
    L->offsets[c + 1] = o;
  }
  if (st == SV_OK && k != b)
    st = sv_error(SV_ERR_FORMAT, "%s: CELLS: size says %lld values but the cells use %lld", L->lx.file,
                  (long long)b, (long long)k);
  free(raw);
  L->noffsets = a + 1;
  L->nconn = o;
  return st;
}

static sv_status read_cell_types(legacy *L)
{
  int64_t n;
  SV_CALL(lex_count(&L->lx, "CELL_TYPES count", &n));
  SV_CHECK(!L->types, SV_ERR_FORMAT, "%s: CELL_TYPES appears twice", L->lx.file);
  SV_CALL(SV_ALLOC(L->types, (size_t)(n ? n : 1), "cell types"));
  L->ntypes = n;
  return read_values(L, SV_INT32, SV_UINT8, L->types, n, "CELL_TYPES");
}

/* Adds an attribute array (or reads and drops it when not wanted). */
static sv_status read_attribute(legacy *L, const char *name, sv_scalar_type t, int ncomp, int64_t ntuples)
{
  char what[300];
  snprintf(what, sizeof what, "array '%s'", name);
  SV_CALL(sv_name_list_add(&L->seen, name));
  SV_CHECK(ncomp >= 1, SV_ERR_FORMAT, "%s: %s has %d components", L->lx.file, what, ncomp);
  const int gids = L->assoc == SV_POINT_DATA && strcmp(name, L->global_ids) == 0;
  int keep = (gids || sv_read_wants_array(L->opts, name)) && ncomp <= SV_MAX_COMPONENTS &&
             !sv_mesh_find_array(L->m, name, (int)L->assoc);
  if (ncomp > SV_MAX_COMPONENTS)
    SV_WARN("%s: %s has %d components (supervox handles 1 to %d); skipped", L->lx.file, what, ncomp,
            SV_MAX_COMPONENTS);
  SV_CHECK(ntuples == L->assoc_n, SV_ERR_FORMAT, "%s: %s has %lld tuples, but the section has %lld",
           L->lx.file, what, (long long)ntuples, (long long)L->assoc_n);
  if (!keep)
    return read_values(L, t, t, NULL, ntuples * ncomp, what);
  /* The mesh's own counts must agree before arrays are attached. */
  int64_t want = L->assoc == SV_POINT_DATA ? L->m->npoints : L->ntypes;
  SV_CHECK(ntuples == want, SV_ERR_FORMAT, "%s: %s has %lld tuples, expected %lld", L->lx.file, what,
           (long long)ntuples, (long long)want);
  void *data;
  SV_CALL(sv_alloc(&data, (size_t)(ntuples * ncomp > 0 ? ntuples * ncomp : 1), sv_scalar_size(t), what));
  sv_status st = read_values(L, t, t, data, ntuples * ncomp, what);
  if (st == SV_OK) {
    int64_t saved = L->m->ncells;
    L->m->ncells = L->ntypes; /* tuples_for() uses the mesh's counts */
    st = sv_mesh_adopt_array(L->m, name, L->assoc, t, ncomp, data);
    L->m->ncells = saved;
  }
  if (st != SV_OK)
    free(data);
  return st;
}

/* METADATA: the rest of its line and the lines after it up to a blank one. */
static sv_status skip_metadata(legacy *L)
{
  char line[4096];
  lex_skip_to_next_line(&L->lx);
  for (;;) {
    int64_t at = L->lx.pos;
    SV_CALL(lex_line(&L->lx, line, sizeof line));
    if (L->lx.pos == at || line[0] == '\0')
      return SV_OK;
  }
}

static sv_status read_field(legacy *L, int dataset_level)
{
  char w[256];
  int64_t narr;
  SV_CALL(lex_word(&L->lx, w, sizeof w)); /* field name */
  SV_CALL(lex_count(&L->lx, "FIELD array count", &narr));
  for (int64_t i = 0; i < narr; ++i) {
    char name[256], type[64];
    int64_t ncomp, ntuples;
    SV_CALL(lex_word(&L->lx, name, sizeof name));
    if (strcasecmp(name, "METADATA") == 0) { /* follows the previous array's data */
      SV_CALL(skip_metadata(L));
      SV_CALL(lex_word(&L->lx, name, sizeof name));
    }
    SV_CHECK(name[0], SV_ERR_FORMAT, "%s: FIELD ends after %lld of %lld arrays", L->lx.file, (long long)i,
             (long long)narr);
    if (strcmp(name, "NULL_ARRAY") == 0)
      continue;
    decode_name(name);
    SV_CALL(lex_count(&L->lx, "FIELD components", &ncomp));
    SV_CALL(lex_count(&L->lx, "FIELD tuples", &ntuples));
    SV_CALL(lex_word(&L->lx, type, sizeof type));
    sv_scalar_type t = SV_FLOAT64;
    if (strcasecmp(type, "string") == 0 || strcasecmp(type, "utf8_string") == 0 ||
        strcasecmp(type, "bit") == 0 || strcasecmp(type, "variant") == 0)
      return sv_error(SV_ERR_UNSUPPORTED, "%s: byte %lld: FIELD array '%s' of type %s is not supported",
                      L->lx.file, (long long)L->lx.pos, name, type);
    SV_CALL(legacy_type(&L->lx, type, &t));
    SV_CHECK(ncomp * ntuples <= L->lx.src->size, SV_ERR_FORMAT, "%s: FIELD array '%s' is larger than the file",
             L->lx.file, name);
    if (dataset_level) {
      double *v;
      SV_CALL(SV_ALLOC(v, (size_t)(ncomp * ntuples > 0 ? ncomp * ntuples : 1), "field data"));
      sv_status st = read_values(L, t, SV_FLOAT64, v, ncomp * ntuples, name);
      if (st == SV_OK && (strcmp(name, "TimeValue") == 0 || strcmp(name, "TIME") == 0) && ncomp * ntuples > 0) {
        L->m->time = v[0];
        L->m->has_time = 1;
      }
      free(v);
      SV_CALL(st);
    } else {
      SV_CALL(read_attribute(L, name, t, (int)ncomp, ntuples));
    }
  }
  return SV_OK;
}

static sv_status read_attribute_keyword(legacy *L, const char *key)
{
  char name[256], type[64];
  SV_CHECK(L->assoc_n >= 0, SV_ERR_FORMAT, "%s: %s outside POINT_DATA or CELL_DATA", L->lx.file, key);
  SV_CALL(lex_word(&L->lx, name, sizeof name));
  decode_name(name);
  sv_scalar_type t = SV_FLOAT64;
  if (strcasecmp(key, "SCALARS") == 0) {
    SV_CALL(lex_word(&L->lx, type, sizeof type));
    SV_CALL(legacy_type(&L->lx, type, &t));
    /* Optional component count, then an optional LOOKUP_TABLE line. */
    int ncomp = 1;
    int c;
    while ((c = lex_peekc(&L->lx)) == ' ' || c == '\t')
      lex_getc(&L->lx);
    if (c != '\n' && c != '\r' && c != EOF) {
      int64_t n;
      SV_CALL(lex_count(&L->lx, "SCALARS components", &n));
      ncomp = (int)(n > 64 ? 64 : n);
    }
    int64_t save = L->lx.pos;
    char w[256];
    SV_CALL(lex_word(&L->lx, w, sizeof w));
    if (strcasecmp(w, "LOOKUP_TABLE") == 0)
      SV_CALL(lex_word(&L->lx, w, sizeof w));
    else
      L->lx.pos = save;
    return read_attribute(L, name, t, ncomp, L->assoc_n);
  }
  if (strcasecmp(key, "COLOR_SCALARS") == 0) {
    int64_t n;
    SV_CALL(lex_count(&L->lx, "COLOR_SCALARS components", &n));
    return read_attribute(L, name, L->binary ? SV_UINT8 : SV_FLOAT32, (int)(n > 64 ? 64 : n), L->assoc_n);
  }
  if (strcasecmp(key, "TEXTURE_COORDINATES") == 0) {
    int64_t n;
    SV_CALL(lex_count(&L->lx, "TEXTURE_COORDINATES dimension", &n));
    SV_CALL(lex_word(&L->lx, type, sizeof type));
    SV_CALL(legacy_type(&L->lx, type, &t));
    return read_attribute(L, name, t, (int)(n > 64 ? 64 : n), L->assoc_n);
  }
  if (strcasecmp(key, "LOOKUP_TABLE") == 0) {
    int64_t n;
    SV_CALL(lex_count(&L->lx, "LOOKUP_TABLE size", &n));
    return read_values(L, L->binary ? SV_UINT8 : SV_FLOAT32, L->binary ? SV_UINT8 : SV_FLOAT32, NULL, 4 * n,
                       "LOOKUP_TABLE");
  }
  SV_CALL(lex_word(&L->lx, type, sizeof type));
  SV_CALL(legacy_type(&L->lx, type, &t));
  int ncomp = strcasecmp(key, "TENSORS") == 0    ? 9
              : strcasecmp(key, "TENSORS6") == 0 ? 6
              : (strcasecmp(key, "GLOBAL_IDS") == 0 || strcasecmp(key, "PEDIGREE_IDS") == 0) ? 1
                                                                                             : 3;
  if (strcasecmp(key, "GLOBAL_IDS") == 0 && L->assoc == SV_POINT_DATA)
    snprintf(L->global_ids, sizeof L->global_ids, "%s", name);
  return read_attribute(L, name, t, ncomp, L->assoc_n);
}

static sv_status parse(legacy *L)
{
  lexer *lx = &L->lx;
  char line[512], w[256];
  SV_CALL(lex_line(lx, line, sizeof line));
  int maj = 0, min = 0;
  SV_CHECK(sscanf(line, "# vtk DataFile Version %d.%d", &maj, &min) >= 1, SV_ERR_FORMAT,
           "%s: not a legacy VTK file (first line '%.60s')", lx->file, line);
  L->version_major = maj;
  L->version_minor = min;
  SV_CALL(lex_line(lx, line, sizeof line)); /* title */
  SV_CALL(lex_word(lx, w, sizeof w));
  if (strcasecmp(w, "BINARY") == 0)
    L->binary = 1;
  else
    SV_CHECK(strcasecmp(w, "ASCII") == 0, SV_ERR_FORMAT, "%s: line 3 says '%s', not ASCII or BINARY", lx->file, w);
  SV_CALL(lex_word(lx, w, sizeof w));
  SV_CHECK(strcasecmp(w, "DATASET") == 0, SV_ERR_FORMAT, "%s: expected DATASET, found '%s'", lx->file, w);
  SV_CALL(lex_word(lx, w, sizeof w));
  SV_CHECK(strcasecmp(w, "UNSTRUCTURED_GRID") == 0, SV_ERR_UNSUPPORTED,
           "%s: a legacy '%s' dataset; supervox reads UNSTRUCTURED_GRID", lx->file, w);
  L->assoc_n = -1;
  for (;;) {
    SV_CALL(lex_word(lx, w, sizeof w));
    if (!w[0])
      break;
    if (strcasecmp(w, "POINTS") == 0) {
      SV_CHECK(!L->have_points, SV_ERR_FORMAT, "%s: POINTS appears twice", lx->file);
      SV_CALL(read_points(L));
    } else if (strcasecmp(w, "CELLS") == 0) {
      SV_CALL(read_cells(L));
    } else if (strcasecmp(w, "CELL_TYPES") == 0) {
      SV_CALL(read_cell_types(L));
    } else if (strcasecmp(w, "POINT_DATA") == 0 || strcasecmp(w, "CELL_DATA") == 0) {
      L->assoc = strcasecmp(w, "POINT_DATA") == 0 ? SV_POINT_DATA : SV_CELL_DATA;
      SV_CALL(lex_count(lx, w, &L->assoc_n));
      int64_t here = lx->pos;
      char next[64];
      SV_CALL(lex_word(lx, next, sizeof next));
      SV_CHECK(next[0], SV_ERR_FORMAT, "%s: byte %lld: %s with no arrays after it (truncated?)", lx->file,
               (long long)here, w);
      lx->pos = here;
      int64_t want = L->assoc == SV_POINT_DATA ? L->m->npoints : L->ntypes;
      SV_CHECK(L->assoc_n == want, SV_ERR_FORMAT, "%s: %s %lld, but the mesh has %lld", lx->file, w,
               (long long)L->assoc_n, (long long)want);
    } else if (strcasecmp(w, "FIELD") == 0) {
      SV_CALL(read_field(L, L->assoc_n < 0));
    } else if (strcasecmp(w, "METADATA") == 0) {
      SV_CALL(skip_metadata(L));
    } else if (strcasecmp(w, "SCALARS") == 0 || strcasecmp(w, "VECTORS") == 0 ||
               strcasecmp(w, "NORMALS") == 0 || strcasecmp(w, "TENSORS") == 0 ||
               strcasecmp(w, "TENSORS6") == 0 || strcasecmp(w, "GLOBAL_IDS") == 0 ||
               strcasecmp(w, "PEDIGREE_IDS") == 0 || strcasecmp(w, "COLOR_SCALARS") == 0 ||
               strcasecmp(w, "TEXTURE_COORDINATES") == 0 || strcasecmp(w, "LOOKUP_TABLE") == 0) {
      SV_CALL(read_attribute_keyword(L, w));
    } else {
      return sv_error(SV_ERR_FORMAT, "%s: byte %lld: unknown keyword '%.40s'", lx->file, (long long)lx->pos, w);
    }
  }
  SV_CHECK(L->have_points, SV_ERR_FORMAT, "%s: no POINTS section (truncated?)", lx->file);
  const int64_t ncells = L->offsets ? L->noffsets - 1 : 0;
  SV_CHECK(ncells == (L->types ? L->ntypes : 0), SV_ERR_FORMAT, "%s: %lld cells but %lld cell types",
           lx->file, (long long)ncells, (long long)L->ntypes);
  return SV_OK;
}

sv_status sv_read_legacy(const sv_bytes *src, const sv_read_options *o, sv_mesh **out)
{
  *out = NULL;
  legacy *L;
  SV_CALL(SV_CALLOC(L, 1, "a legacy reader"));
  L->lx.src = src;
  L->lx.file = src->name;
  L->lx.buf_start = -1;
  L->opts = o;
  sv_status st = sv_mesh_create(&L->m);
  if (st == SV_OK)
    st = parse(L);
  sv_mesh *m = L->m;
  if (st == SV_OK) {
    m->ncells = L->ntypes;
    m->cell_types = L->types;
    m->cell_offsets = L->offsets;
    m->cell_conn = L->conn;
    L->types = NULL;
    L->offsets = NULL;
    L->conn = NULL;
    if (m->ncells > 0)
      st = sv_vtk_cells_convert(m, src->name);
    if (st == SV_OK)
      st = sv_read_check_requested(o, &L->seen, src->name);
    if (st == SV_OK)
      st = sv_read_finish_mesh(m, L->global_ids, src->name);
  }
  if (st == SV_OK) {
    *out = m;
  } else {
    sv_mesh_destroy(&m);
  }
  free(L->types);
  free(L->offsets);
  free(L->conn);
  sv_name_list_free(&L->seen);
  free(L);
  return st;
}
