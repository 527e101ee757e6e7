/* Value conversion, base64 streams and block decompression for the VTK readers. */
#include "io/decode.h"

#include "core/alloc.h"

#include <errno.h>
#include <lz4.h>
#include <lzma.h>
#include <math.h>
#include <sodium.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

void sink_init(value_sink *s, sv_scalar_type src, int swap, sv_scalar_type dst, void *data,
               int64_t capacity, int growable, const char *file, const char *what)
{
  memset(s, 0, sizeof *s);
  s->src = src;
  s->swap = swap && sv_scalar_size(src) > 1;
  s->dst = dst;
  s->data = data;
  s->capacity = data ? capacity : 0;
  s->growable = growable;
  s->file = file;
  s->what = what;
}

void sink_release(value_sink *s)
{
  if (s->growable) {
    free(s->data);
    s->data = NULL;
  }
}

static sv_status ensure_room(value_sink *s, int64_t more)
{
  if (s->count + more <= s->capacity)
    return SV_OK;
  SV_CHECK(s->growable, SV_ERR_FORMAT, "%s: %s has more values than the %lld expected", s->file,
           s->what, (long long)s->capacity);
  int64_t cap = s->capacity < 1024 ? 1024 : s->capacity + s->capacity / 2;
  if (cap < s->count + more)
    cap = s->count + more;
  SV_CALL(sv_realloc(&s->data, (size_t)cap, sv_scalar_size(s->dst), s->what));
  s->capacity = cap;
  return SV_OK;
}

/* A value on its way from the file to the destination. */
typedef struct num {
  int is_float;
  int is_unsigned_big; /* a UInt64 above INT64_MAX */
  double d;
  int64_t i;
  uint64_t u;
} num;

static num load(sv_scalar_type t, const unsigned char *p)
{
  num v = {0};
  switch (t) {
  case SV_INT8: { int8_t x; memcpy(&x, p, 1); v.i = x; break; }
  case SV_UINT8: v.i = p[0]; break;
  case SV_INT16: { int16_t x; memcpy(&x, p, 2); v.i = x; break; }
  case SV_UINT16: { uint16_t x; memcpy(&x, p, 2); v.i = x; break; }
  case SV_INT32: { int32_t x; memcpy(&x, p, 4); v.i = x; break; }
  case SV_UINT32: { uint32_t x; memcpy(&x, p, 4); v.i = x; break; }
  case SV_INT64: { int64_t x; memcpy(&x, p, 8); v.i = x; break; }
  case SV_UINT64: {
    uint64_t x;
    memcpy(&x, p, 8);
    if (x > (uint64_t)INT64_MAX) {
      v.is_unsigned_big = 1;
      v.u = x;
    } else {
      v.i = (int64_t)x;
    }
    break;
  }
  case SV_FLOAT32: { float x; memcpy(&x, p, 4); v.is_float = 1; v.d = x; break; }
  case SV_FLOAT64: { double x; memcpy(&x, p, 8); v.is_float = 1; v.d = x; break; }
  }
  return v;
}

static double num_double(num v)
{
  return v.is_float ? v.d : v.is_unsigned_big ? (double)v.u : (double)v.i;
}

static sv_status store(value_sink *s, num v)
{
  unsigned char *p = (unsigned char *)s->data + (size_t)s->count * sv_scalar_size(s->dst);
  if (s->dst == SV_FLOAT64) {
    double d = num_double(v);
    memcpy(p, &d, 8);
  } else if (s->dst == SV_FLOAT32) {
    float f = (float)num_double(v);
    memcpy(p, &f, 4);
  } else if (s->dst == SV_UINT64 && (v.is_unsigned_big || (!v.is_float && v.i >= 0))) {
    uint64_t u = v.is_unsigned_big ? v.u : (uint64_t)v.i;
    memcpy(p, &u, 8);
  } else {
    int64_t i;
    if (v.is_float) {
      SV_CHECK(isfinite(v.d) && v.d == floor(v.d) && fabs(v.d) < 9.2e18, SV_ERR_FORMAT,
               "%s: %s: value %g at index %lld is not an integer", s->file, s->what, v.d,
               (long long)s->count);
      i = (int64_t)v.d;
    } else {
      SV_CHECK(!v.is_unsigned_big, SV_ERR_RANGE, "%s: %s: value %llu at index %lld is too large",
               s->file, s->what, (unsigned long long)v.u, (long long)s->count);
      i = v.i;
    }
    static const int64_t lo[] = {[SV_INT8] = INT8_MIN, [SV_UINT8] = 0, [SV_INT16] = INT16_MIN,
                                 [SV_UINT16] = 0, [SV_INT32] = INT32_MIN, [SV_UINT32] = 0,
                                 [SV_INT64] = INT64_MIN, [SV_UINT64] = 0};
    static const int64_t hi[] = {[SV_INT8] = INT8_MAX, [SV_UINT8] = UINT8_MAX, [SV_INT16] = INT16_MAX,
                                 [SV_UINT16] = UINT16_MAX, [SV_INT32] = INT32_MAX,
                                 [SV_UINT32] = UINT32_MAX, [SV_INT64] = INT64_MAX,
                                 [SV_UINT64] = INT64_MAX};
    SV_CHECK(i >= lo[s->dst] && i <= hi[s->dst], SV_ERR_RANGE,
             "%s: %s: value %lld at index %lld does not fit in %s", s->file, s->what, (long long)i,
             (long long)s->count, sv_scalar_name(s->dst));
    switch (s->dst) {
    case SV_INT8: case SV_UINT8: { uint8_t x = (uint8_t)i; memcpy(p, &x, 1); break; }
    case SV_INT16: { int16_t x = (int16_t)i; memcpy(p, &x, 2); break; }
    case SV_UINT16: { uint16_t x = (uint16_t)i; memcpy(p, &x, 2); break; }
    case SV_INT32: { int32_t x = (int32_t)i; memcpy(p, &x, 4); break; }
    case SV_UINT32: { uint32_t x = (uint32_t)i; memcpy(p, &x, 4); break; }
    default: memcpy(p, &i, 8); break;
    }
  }
  s->count++;
  return SV_OK;
}

static void swap_bytes(unsigned char *p, size_t w)
{
  for (size_t a = 0, b = w - 1; a < b; ++a, --b) {
    unsigned char t = p[a];
    p[a] = p[b];
    p[b] = t;
  }
}

/* Whole values: fast paths for the layouts that matter for speed, a checked path for the rest. */
static sv_status store_values(value_sink *s, const unsigned char *p, int64_t nvalues)
{
  SV_CALL(ensure_room(s, nvalues));
  const size_t w = sv_scalar_size(s->src);
  if (!s->swap && s->src == s->dst) {
    memcpy((unsigned char *)s->data + (size_t)s->count * w, p, (size_t)nvalues * w);
    s->count += nvalues;
    return SV_OK;
  }
  if (!s->swap && s->src == SV_FLOAT32 && s->dst == SV_FLOAT64) {
    double *d = (double *)s->data + s->count;
    for (int64_t k = 0; k < nvalues; ++k) {
      float f;
      memcpy(&f, p + 4 * k, 4);
      d[k] = f;
    }
    s->count += nvalues;
    return SV_OK;
  }
  if (!s->swap && s->src == SV_INT32 && s->dst == SV_INT64) {
    int64_t *d = (int64_t *)s->data + s->count;
    for (int64_t k = 0; k < nvalues; ++k) {
      int32_t x;
      memcpy(&x, p + 4 * k, 4);
      d[k] = x;
    }
    s->count += nvalues;
    return SV_OK;
  }
  for (int64_t k = 0; k < nvalues; ++k) {
    unsigned char tmp[8];
    memcpy(tmp, p + (size_t)k * w, w);
    if (s->swap)
      swap_bytes(tmp, w);
    SV_CALL(store(s, load(s->src, tmp)));
  }
  return SV_OK;
}

sv_status sink_bytes(value_sink *s, const unsigned char *bytes, size_t n)
{
  const size_t w = sv_scalar_size(s->src);
  if (s->ncarry) {
    size_t need = w - (size_t)s->ncarry, k = n < need ? n : need;
    memcpy(s->carry + s->ncarry, bytes, k);
    s->ncarry += (int)k;
    bytes += k;
    n -= k;
    if ((size_t)s->ncarry < w)
      return SV_OK;
    s->ncarry = 0;
    SV_CALL(store_values(s, s->carry, 1));
  }
  size_t whole = n / w;
  if (whole)
    SV_CALL(store_values(s, bytes, (int64_t)whole));
  size_t rest = n - whole * w;
  memcpy(s->carry, bytes + whole * w, rest);
  s->ncarry = (int)rest;
  return SV_OK;
}

static int is_space(char c) { return c == ' ' || c == '\n' || c == '\r' || c == '\t' || c == '\f' || c == '\v'; }

static sv_status parse_token(value_sink *s, const char *tok)
{
  num v = {0};
  char *end;
  errno = 0;
  const int src_float = s->src == SV_FLOAT32 || s->src == SV_FLOAT64;
  if (!src_float) {
    if (s->src == SV_UINT64 && tok[0] != '-') {
      unsigned long long u = strtoull(tok, &end, 10);
      if (u > (unsigned long long)INT64_MAX) {
        v.is_unsigned_big = 1;
        v.u = u;
      } else {
        v.i = (int64_t)u;
      }
    } else {
      v.i = strtoll(tok, &end, 10);
    }
    if (*end != '\0' || errno == ERANGE) { /* "1.0" or "1e3" in an integer array */
      v = (num){.is_float = 1};
      v.d = strtod(tok, &end);
    }
  } else {
    v.is_float = 1;
    v.d = strtod(tok, &end);
  }
  SV_CHECK(end != tok && *end == '\0', SV_ERR_FORMAT, "%s: %s: '%.40s' at value %lld is not a number",
           s->file, s->what, tok, (long long)s->count);
  SV_CALL(ensure_room(s, 1));
  /* Ascii values keep the file's type semantics: a Float32 array stores what was written. */
  return store(s, v);
}

sv_status sink_text(value_sink *s, const char *text, size_t n)
{
  for (size_t i = 0; i < n; ++i) {
    char c = text[i];
    if (is_space(c)) {
      if (s->ntext) {
        s->text[s->ntext] = '\0';
        s->ntext = 0;
        SV_CALL(parse_token(s, s->text));
      }
      continue;
    }
    SV_CHECK(s->ntext < (int)sizeof s->text - 1, SV_ERR_FORMAT, "%s: %s: a token longer than %zu characters",
             s->file, s->what, sizeof s->text - 1);
    s->text[s->ntext++] = c;
  }
  return SV_OK;
}

sv_status sink_finish(value_sink *s)
{
  if (s->ntext) {
    s->text[s->ntext] = '\0';
    s->ntext = 0;
    SV_CALL(parse_token(s, s->text));
  }
  SV_CHECK(s->ncarry == 0, SV_ERR_FORMAT, "%s: %s: data ends inside a value", s->file, s->what);
  return SV_OK;
}

/* ---- base64 ---- */

void b64_init(b64_stream *b, b64_out out, void *user, const char *file, const char *what)
{
  memset(b, 0, sizeof *b);
  b->out = out;
  b->user = user;
  b->file = file;
  b->what = what;
}

static int is_b64(char c)
{
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '+' || c == '/';
}

/* Decodes complete quads from text (no whitespace), flushing through the callback. */
static sv_status b64_quads(b64_stream *b, const char *q, size_t nchars)
{
  unsigned char buf[3 * 1024];
  size_t off = 0;
  while (off < nchars) {
    size_t take = nchars - off;
    if (take > 4 * 1024)
      take = 4 * 1024;
    size_t got = 0;
    const char *end = NULL;
    if (sodium_base642bin(buf, sizeof buf, q + off, take, NULL, &got, &end,
                          sodium_base64_VARIANT_ORIGINAL) != 0)
      return sv_error(SV_ERR_FORMAT, "%s: %s: invalid base64 data", b->file, b->what);
    SV_CHECK(end > q + off, SV_ERR_FORMAT, "%s: %s: invalid base64 data", b->file, b->what);
    if (got)
      SV_CALL(b->out(b->user, buf, got));
    off = (size_t)(end - q);
  }
  return SV_OK;
}

sv_status b64_feed(b64_stream *b, const char *text, size_t n)
{
  char clean[4096];
  size_t nc = 0;
  for (size_t i = 0; i < n; ++i) {
    if (b->nquad == 0 && nc == 0) {
      /* Bulk: whole quads up to the next whitespace go straight to the decoder, which checks
       * the characters itself. */
      size_t j = i;
      while (j < n && !is_space(text[j]))
        ++j;
      size_t whole = (j - i) / 4 * 4;
      if (whole >= 64) {
        SV_CALL(b64_quads(b, text + i, whole));
        i += whole - 1;
        continue;
      }
    }
    char c = text[i];
    if (is_space(c))
      continue;
    SV_CHECK(is_b64(c) || c == '=', SV_ERR_FORMAT, "%s: %s: '%c' is not a base64 character",
             b->file, b->what, c);
    b->quad[b->nquad++] = c;
    if (b->nquad == 4) {
      /* '=' may only end a quad: "ab==" or "abc=". */
      SV_CHECK(b->quad[0] != '=' && b->quad[1] != '=' && !(b->quad[2] == '=' && b->quad[3] != '='),
               SV_ERR_FORMAT, "%s: %s: misplaced base64 padding", b->file, b->what);
      memcpy(clean + nc, b->quad, 4);
      nc += 4;
      b->nquad = 0;
      if (nc == sizeof clean) {
        SV_CALL(b64_quads(b, clean, nc));
        nc = 0;
      }
    }
  }
  if (nc)
    SV_CALL(b64_quads(b, clean, nc));
  return SV_OK;
}

sv_status b64_finish(b64_stream *b)
{
  SV_CHECK(b->nquad == 0, SV_ERR_FORMAT, "%s: %s: base64 data ends in the middle of a group", b->file, b->what);
  return SV_OK;
}

/* ---- compression ---- */

sv_status vtk_compressor_parse(const char *name, vtk_compressor *out, const char *file)
{
  if (!name || !name[0]) {
    *out = VTK_COMPRESS_NONE;
    return SV_OK;
  }
  if (strcmp(name, "vtkZLibDataCompressor") == 0)
    *out = VTK_COMPRESS_ZLIB;
  else if (strcmp(name, "vtkLZ4DataCompressor") == 0)
    *out = VTK_COMPRESS_LZ4;
  else if (strcmp(name, "vtkLZMADataCompressor") == 0)
    *out = VTK_COMPRESS_LZMA;
  else
    return sv_error(SV_ERR_UNSUPPORTED, "%s: compressor '%s' is not supported (zlib, LZ4 and LZMA are)",
                    file, name);
  return SV_OK;
}

sv_status vtk_decompress(vtk_compressor c, const unsigned char *in, size_t nin, unsigned char *out,
                         size_t expect, const char *file, const char *what)
{
  switch (c) {
  case VTK_COMPRESS_ZLIB: {
    uLongf got = (uLongf)expect;
    int r = uncompress(out, &got, in, (uLong)nin);
    SV_CHECK(r == Z_OK && got == expect, SV_ERR_FORMAT,
             "%s: %s: zlib block does not decompress to %zu bytes (%s)", file, what, expect,
             r == Z_OK ? "wrong size" : zError(r));
    return SV_OK;
  }
  case VTK_COMPRESS_LZ4: {
    SV_CHECK(nin <= INT32_MAX && expect <= INT32_MAX, SV_ERR_FORMAT, "%s: %s: LZ4 block too large", file, what);
    int r = LZ4_decompress_safe((const char *)in, (char *)out, (int)nin, (int)expect);
    SV_CHECK(r >= 0 && (size_t)r == expect, SV_ERR_FORMAT,
             "%s: %s: LZ4 block does not decompress to %zu bytes", file, what, expect);
    return SV_OK;
  }
  case VTK_COMPRESS_LZMA: {
    uint64_t memlimit = UINT64_MAX;
    size_t in_pos = 0, out_pos = 0;
    lzma_ret r = lzma_stream_buffer_decode(&memlimit, 0, NULL, in, &in_pos, nin, out, &out_pos, expect);
    SV_CHECK(r == LZMA_OK && out_pos == expect, SV_ERR_FORMAT,
             "%s: %s: LZMA block does not decompress to %zu bytes (code %d)", file, what, expect, (int)r);
    return SV_OK;
  }
  default:
    return sv_error(SV_ERR_INTERNAL, "%s: no compressor", file);
  }
}

uint64_t header_word(const unsigned char *p, int width, int swap)
{
  unsigned char tmp[8];
  memcpy(tmp, p, (size_t)width);
  if (swap)
    swap_bytes(tmp, (size_t)width);
  if (width == 4) {
    uint32_t x;
    memcpy(&x, tmp, 4);
    return x;
  }
  uint64_t x;
  memcpy(&x, tmp, 8);
  return x;
}
