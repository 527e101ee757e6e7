/* Decoding VTK data arrays: raw bytes in a file's scalar type and byte order become values of
 * the type supervox keeps, streamed chunk by chunk so no second copy of an array is made.
 *
 * A value_sink receives bytes (binary encodings) or text (ascii) and stores converted values.
 * Integer conversions are range-checked: a connectivity id of 2^40 in a UInt64 file is kept,
 * a cell type of 300 is an error, not 44. */
#pragma once

#include "supervox/mesh.h"

#include "core/bytes.h"

#include <stddef.h>
#include <stdint.h>

typedef struct value_sink {
  sv_scalar_type src;      /* type in the file */
  int swap;                /* file byte order differs from ours */
  sv_scalar_type dst;      /* type stored */
  void *data;              /* destination; grown when `growable` */
  int64_t capacity;        /* values that fit */
  int64_t count;           /* values stored */
  int growable;
  unsigned char carry[8];  /* a value split across two chunks */
  int ncarry;
  char text[128];          /* an ascii token split across two chunks */
  int ntext;
  const char *what;        /* for messages: "DataArray 'connectivity'" */
  const char *file;
} value_sink;

/* Sets up a sink. data may be NULL with growable = 1 (the sink allocates). */
void sink_init(value_sink *s, sv_scalar_type src, int swap, sv_scalar_type dst, void *data,
               int64_t capacity, int growable, const char *file, const char *what);
/* Binary input: any number of bytes; values may straddle calls. */
sv_status sink_bytes(value_sink *s, const unsigned char *bytes, size_t n);
/* Ascii input: whitespace-separated numbers; tokens may straddle calls. */
sv_status sink_text(value_sink *s, const char *text, size_t n);
/* Ends input: flushes a pending ascii token; a pending partial binary value is an error. */
sv_status sink_finish(value_sink *s);
/* Frees the buffer if the sink allocated it. */
void sink_release(value_sink *s);

/* Streaming base64 decoding (whitespace ignored, padding allowed between blocks, as VTK
 * writes headers and data as separate base64 runs). Output goes to a callback. */
typedef sv_status (*b64_out)(void *user, const unsigned char *bytes, size_t n);
typedef struct b64_stream {
  char quad[4];
  int nquad;
  int ended;          /* saw padding: the next character starts a new run */
  b64_out out;
  void *user;
  const char *file;
  const char *what;
} b64_stream;
void b64_init(b64_stream *b, b64_out out, void *user, const char *file, const char *what);
sv_status b64_feed(b64_stream *b, const char *text, size_t n);
sv_status b64_finish(b64_stream *b);

/* Compressors VTK writes (vtkZLibDataCompressor, vtkLZ4DataCompressor, vtkLZMADataCompressor). */
typedef enum vtk_compressor { VTK_COMPRESS_NONE, VTK_COMPRESS_ZLIB, VTK_COMPRESS_LZ4, VTK_COMPRESS_LZMA } vtk_compressor;
sv_status vtk_compressor_parse(const char *name, vtk_compressor *out, const char *file);
/* Decompresses one block; *got must equal expect. */
sv_status vtk_decompress(vtk_compressor c, const unsigned char *in, size_t nin, unsigned char *out,
                         size_t expect, const char *file, const char *what);

/* Upper bound on what a compressed block may expand to, so a forged header cannot make us
 * allocate more than the file could ever hold. */
#define SV_MAX_COMPRESSION_RATIO 8192

/* Reads an unsigned header word (4 or 8 bytes, file byte order). */
uint64_t header_word(const unsigned char *p, int width, int swap);
