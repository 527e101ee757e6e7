/* Exodus II files (.exo, .e, .ex2: MOOSE, Cubit, PyLith, SEACAS) through Debian's libexodusii
 * (io/readers.h). Element blocks become cells (their corners: quadratic elements are read by
 * them, and counted), the block id the cell array ObjectId as VTK's reader names it; nodal
 * variables point data and element variables cell data (NaN on blocks the truth table leaves
 * out), a variable triple NAME_X, NAME_Y, NAME_Z (or NAMEX...) one vector NAME as VTK groups
 * them; each time step of the file a step of the dataset. libexodusii and netCDF are not thread
 * safe, so every call into them is in one critical section. */
#include "io/readers.h"
#include "io/vtk_cells.h"

#include "core/alloc.h"
#include "supervox/log.h"

#include <ctype.h>
#include <exodusII.h>
#include <math.h>
#include <netcdf.h>
#include <stdint.h>
#include <sys/stat.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

enum { VTK_TETRA = 10, VTK_HEXAHEDRON = 12, VTK_WEDGE = 13, VTK_PYRAMID = 14 };

/* How much more than its size a netCDF-4 (HDF5) file may hold: deflate's best ratio. Classic
 * files store every value uncompressed, so there the size itself bounds what they hold. */
enum { HDF5_MAX_RATIO = 1032 };

/* The first bytes of a netCDF file: classic ("CDF\1", 64-bit offsets "CDF\2", "CDF\5") or
 * netCDF-4 (HDF5's signature). */
int sv_is_exodus_header(const unsigned char *head, size_t n)
{
  static const unsigned char hdf5[8] = {0x89, 'H', 'D', 'F', '\r', '\n', 0x1a, '\n'};
  return (n >= 4 && head[0] == 'C' && head[1] == 'D' && head[2] == 'F' && (head[3] == 1 || head[3] == 2 || head[3] == 5)) ||
         (n >= 8 && memcmp(head, hdf5, 8) == 0);
}

/* A block's element type as VTK's linear cell, its corner count; 0 for what has no volume. */
static int cell_of(const char *type, int64_t nodes, int *corners)
{
  static const struct {
    const char *prefix;
    int vtk, corners;
  } kinds[] = {{"TET", VTK_TETRA, 4}, {"PYR", VTK_PYRAMID, 5}, {"WEDGE", VTK_WEDGE, 6}, {"HEX", VTK_HEXAHEDRON, 8}};
  for (size_t i = 0; i < sizeof kinds / sizeof kinds[0]; ++i)
    if (!strncasecmp(type, kinds[i].prefix, strlen(kinds[i].prefix)) && nodes >= kinds[i].corners) {
      *corners = kinds[i].corners;
      return kinds[i].vtk;
    }
  return 0;
}

typedef struct exo_file {
  int id;
  const char *path;
  ex_init_params init;
  int64_t *block_ids;
  int name_len;
  double budget; /* bytes of values the file can hold (its size, times HDF5_MAX_RATIO for netCDF-4) */
} exo_file;

/* libexodusii's error (a netCDF code, or its own) in words. */
static const char *exo_reason(void)
{
  return exerrval < 0 ? nc_strerror(exerrval) : "libexodusii could not do it";
}

static sv_status exo_fail(const exo_file *f, const char *what)
{
  return sv_error(SV_ERR_FORMAT, "%s: Exodus: %s failed: %s (error %d)", f->path, what, exo_reason(), exerrval);
}

/* ---- the end of a classic netCDF file's data, from its header (CDF-1, -2, -5; big-endian) ---- */

typedef struct cdf_reader {
  FILE *in;
  int wide;   /* CDF-5: 8-byte counts */
  int ok;
} cdf_reader;

static int64_t cdf_int(cdf_reader *r, int bytes)
{
  unsigned char b[8];
  if (!r->ok || fread(b, 1, (size_t)bytes, r->in) != (size_t)bytes) {
    r->ok = 0;
    return 0;
  }
  uint64_t v = 0;
  for (int i = 0; i < bytes; ++i)
    v = v << 8 | b[i];
  return (int64_t)v;
}

static int64_t cdf_count(cdf_reader *r) { return cdf_int(r, r->wide ? 8 : 4); }

static void cdf_skip(cdf_reader *r, int64_t n)
{
  if (r->ok && (n < 0 || n > (1LL << 40) || fseeko(r->in, (off_t)n, SEEK_CUR) != 0))
    r->ok = 0;
}

static void cdf_name(cdf_reader *r) { cdf_skip(r, (cdf_count(r) + 3) / 4 * 4); }

static int cdf_type_size(int64_t t)
{
  static const int sizes[] = {0, 1, 1, 2, 4, 4, 8, 1, 2, 4, 8, 8}; /* NC_BYTE .. NC_UINT64 */
  return t >= 1 && t <= 11 ? sizes[t] : 0;
}

static void cdf_attributes(cdf_reader *r)
{
  const int64_t tag = cdf_int(r, 4), n = cdf_count(r);
  if (tag == 0 || !r->ok)
    return;
  for (int64_t i = 0; i < n && r->ok && i < (1 << 24); ++i) {
    cdf_name(r);
    const int size = cdf_type_size(cdf_int(r, 4));
    const int64_t values = cdf_count(r);
    if (!size)
      r->ok = 0;
    cdf_skip(r, (values * size + 3) / 4 * 4);
  }
}

/* Where the last byte of data lies by the header: the furthest fixed variable, and the records. */
static sv_status classic_data_end(const char *path, int64_t *end, int64_t *nrecs)
{
  cdf_reader r = {fopen(path, "rb"), 0, 1};
  SV_CHECK(r.in, SV_ERR_IO, "%s: cannot open it", path);
  unsigned char magic[4];
  if (fread(magic, 1, 4, r.in) != 4)
    r.ok = 0;
  r.wide = magic[3] == 5;
  const int offset_bytes = magic[3] == 1 ? 4 : 8;
  *nrecs = cdf_count(&r);
  *end = 0;
  const int64_t dim_tag = cdf_int(&r, 4), ndims = cdf_count(&r);
  int64_t *dims = NULL;
  if (r.ok && ndims > 0 && ndims < (1 << 20))
    dims = calloc((size_t)ndims, sizeof *dims);
  for (int64_t i = 0; dim_tag && r.ok && i < ndims; ++i) {
    cdf_name(&r);
    const int64_t len = cdf_count(&r);
    if (dims)
      dims[i] = len;
  }
  cdf_attributes(&r);
  const int64_t var_tag = cdf_int(&r, 4), nvars = cdf_count(&r);
  int64_t record_size = 0, first_record = INT64_MAX, record_vars = 0;
  for (int64_t v = 0; var_tag && r.ok && v < nvars && v < (1 << 24); ++v) {
    cdf_name(&r);
    const int64_t nd = cdf_count(&r);
    int record = 0;
    for (int64_t d = 0; d < nd && r.ok && d < 1024; ++d) {
      const int64_t id = cdf_count(&r);
      if (d == 0 && dims && id >= 0 && id < ndims && dims[id] == 0)
        record = 1; /* the unlimited dimension has length 0 in the header */
    }
    cdf_attributes(&r);
    cdf_int(&r, 4); /* its type */
    const int64_t vsize = cdf_count(&r), begin = cdf_int(&r, offset_bytes);
    if (record) {
      record_size += vsize;
      first_record = begin < first_record ? begin : first_record;
      ++record_vars;
    } else if (begin + vsize > *end) {
      *end = begin + vsize;
    }
  }
  free(dims);
  fclose(r.in);
  SV_CHECK(r.ok, SV_ERR_FORMAT, "%s: a netCDF header supervox cannot read to its end", path);
  /* a lone record variable is not padded to 4 bytes, so allow that much a record */
  if (record_vars > 0 && *nrecs > 0) {
    const int64_t records = first_record + *nrecs * record_size - (record_vars == 1 ? 3 * *nrecs : 0);
    *end = records > *end ? records : *end;
  }
  return SV_OK;
}

/* Opened by netCDF first: a file it cannot open is said in its words (libexodusii would print
 * its own guess to stderr), and its format and size bound the counts its header may claim. */
static sv_status probe_netcdf(exo_file *f)
{
  int nc = -1, format = 0;
  const int e = nc_open(f->path, NC_NOWRITE, &nc);
  SV_CHECK(e == NC_NOERR, SV_ERR_FORMAT, "%s: not a netCDF (Exodus II) file netCDF can open: %s", f->path,
           nc_strerror(e));
  nc_inq_format(nc, &format);
  struct stat sb;
  const int hdf5 = format == NC_FORMAT_NETCDF4 || format == NC_FORMAT_NETCDF4_CLASSIC;
  nc_close(nc);
  SV_CHECK(stat(f->path, &sb) == 0, SV_ERR_IO, "%s: cannot stat it", f->path);
  if (!hdf5) { /* netCDF reads what a truncated classic file lacks as zeros: its header says its end */
    int64_t end = 0, nrecs = 0;
    SV_CALL(classic_data_end(f->path, &end, &nrecs));
    SV_CHECK(end <= (int64_t)sb.st_size, SV_ERR_FORMAT,
             "%s: truncated: its header (%lld time steps) places data up to byte %lld, the file has %lld", f->path,
             (long long)nrecs, (long long)end, (long long)sb.st_size);
  }
  f->budget = (double)sb.st_size * (hdf5 ? HDF5_MAX_RATIO : 1);
  return SV_OK;
}

static sv_status exo_open(const char *path, exo_file *f)
{
  memset(f, 0, sizeof *f);
  f->id = -1;
  f->path = path;
  SV_CALL(probe_netcdf(f));
  ex_opts(EX_DEFAULT); /* errors returned, never printed, never an exit */
  int cpu = 8, io = 0;
  float version = 0;
  f->id = ex_open(path, EX_READ | EX_ALL_INT64_API, &cpu, &io, &version);
  SV_CHECK(f->id >= 0, SV_ERR_FORMAT, "%s: not an Exodus II file libexodusii can open: %s (error %d)", path,
           exo_reason(), exerrval);
  const int64_t used = ex_inquire_int(f->id, EX_INQ_DB_MAX_USED_NAME_LENGTH);
  f->name_len = used > 0 && used < 256 ? (int)used : 32;
  ex_set_max_name_length(f->id, f->name_len);
  if (ex_get_init_ext(f->id, &f->init) < 0)
    return exo_fail(f, "reading its header");
  SV_CHECK(f->init.num_dim == 3, SV_ERR_UNSUPPORTED, "%s: a %lld-dimensional Exodus mesh: supervox renders 3D cells",
           path, (long long)f->init.num_dim);
  SV_CHECK(f->init.num_elem_blk >= 0 && f->init.num_elem_blk < (1 << 20) && f->init.num_nodes >= 0 &&
               f->init.num_elem >= 0,
           SV_ERR_FORMAT, "%s: Exodus header: %lld element blocks, %lld nodes, %lld elements", path,
           (long long)f->init.num_elem_blk, (long long)f->init.num_nodes, (long long)f->init.num_elem);
  /* each node's coordinates take at least 12 bytes (floats), each element's nodes 4 a corner */
  SV_CHECK(12.0 * (double)f->init.num_nodes <= f->budget && 4.0 * (double)f->init.num_elem <= f->budget,
           SV_ERR_FORMAT, "%s: the Exodus header claims %lld nodes and %lld elements, more than the file can hold",
           path, (long long)f->init.num_nodes, (long long)f->init.num_elem);
  if (f->init.num_elem_blk > 0) {
    SV_CALL(SV_ALLOC(f->block_ids, (size_t)f->init.num_elem_blk, "Exodus block ids"));
    if (ex_get_ids(f->id, EX_ELEM_BLOCK, f->block_ids) < 0)
      return exo_fail(f, "reading its element block ids");
  }
  return SV_OK;
}

static void exo_close(exo_file *f)
{
  if (f->id >= 0)
    ex_close(f->id);
  free(f->block_ids);
  f->id = -1;
  f->block_ids = NULL;
}

static sv_status times_of(exo_file *f, int *nsteps, double **times)
{
  *times = NULL;
  const int64_t n = ex_inquire_int(f->id, EX_INQ_TIME);
  SV_CHECK(n >= 0 && n < (1 << 24) && 8.0 * (double)n <= f->budget, SV_ERR_FORMAT,
           "%s: Exodus: %lld time steps, more than the file can hold", f->path, (long long)n);
  *nsteps = n > 0 ? (int)n : 1;
  SV_CALL(SV_CALLOC(*times, (size_t)*nsteps, "time values"));
  if (n > 0 && ex_get_all_times(f->id, *times) < 0) {
    free(*times);
    *times = NULL;
    return exo_fail(f, "reading its time values");
  }
  for (int i = 0; i < n; ++i)
    if (!isfinite((*times)[i])) {
      const double t = (*times)[i];
      free(*times);
      *times = NULL;
      return sv_error(SV_ERR_FORMAT, "%s: Exodus time step %d has time %g", f->path, i + 1, t);
    }
  return SV_OK;
}

sv_status sv_exodus_times(const char *path, int *nsteps, double **times)
{
  sv_status st;
#pragma omp critical(sv_exodus)
  {
    exo_file f;
    st = exo_open(path, &f);
    if (st == SV_OK)
      st = times_of(&f, nsteps, times);
    exo_close(&f);
  }
  return st;
}

/* The variables' names of a kind (NODAL or ELEM_BLOCK): *names[i] malloc'ed. */
static sv_status variable_names(exo_file *f, ex_entity_type kind, int *n, char ***names)
{
  *names = NULL;
  *n = 0;
  int count = 0;
  if (ex_get_variable_param(f->id, kind, &count) < 0)
    return exo_fail(f, "reading its variable count");
  SV_CHECK(count >= 0 && count < 100000, SV_ERR_FORMAT, "%s: Exodus: %d variables", f->path, count);
  if (count == 0)
    return SV_OK;
  char **v = NULL;
  SV_CALL(SV_CALLOC(v, (size_t)count, "variable names"));
  sv_status st = SV_OK;
  for (int i = 0; i < count && st == SV_OK; ++i)
    st = SV_CALLOC(v[i], (size_t)(f->name_len > 40 ? f->name_len : 40) + 1, "a variable name");
  if (st == SV_OK && ex_get_variable_names(f->id, kind, count, v) < 0)
    st = exo_fail(f, "reading its variable names");
  if (st != SV_OK) {
    for (int i = 0; i < count; ++i)
      free(v[i]);
    free(v);
    return st;
  }
  for (int i = 0; i < count; ++i) { /* trailing blanks (Fortran writers) are not part of a name */
    size_t len = strlen(v[i]);
    while (len > 0 && v[i][len - 1] == ' ')
      v[i][--len] = '\0';
    if (len == 0) /* a blank name: the variable's place */
      snprintf(v[i], 41, "%s_%d", kind == EX_NODAL ? "nodal" : "element", i + 1);
  }
  *names = v;
  *n = count;
  return SV_OK;
}

static void free_names(char **names, int n)
{
  for (int i = 0; i < n; ++i)
    free(names[i]);
  free(names);
}

/* How many components variable i starts (3 for NAME_X, NAME_Y, NAME_Z or NAMEX, NAMEY, NAMEZ in
 * a row, any case), and the array's name into out. */
static int group_of(char **names, int n, int i, char *out, size_t cap)
{
  const size_t len = strlen(names[i]);
  if (i + 2 < n && len >= 2 && toupper((unsigned char)names[i][len - 1]) == 'X') {
    int same = 1;
    for (int k = 1; k < 3; ++k)
      same &= strlen(names[i + k]) == len && !strncmp(names[i + k], names[i], len - 1) &&
              toupper((unsigned char)names[i + k][len - 1]) == "XYZ"[k];
    if (same) {
      size_t stem = len - 1;
      if (stem > 1 && names[i][stem - 1] == '_')
        --stem;
      snprintf(out, cap, "%.*s", (int)stem, names[i]);
      return 3;
    }
  }
  snprintf(out, cap, "%s", names[i]);
  return 1;
}

/* The kept blocks' cells, in block order. */
typedef struct exo_cells {
  int64_t ncells, nconn;
  int64_t *block_first; /* per block: its first cell (kept blocks), -1 for a skipped block */
  int64_t *block_count;
} exo_cells;

static sv_status read_cells(exo_file *f, sv_mesh *m, exo_cells *c)
{
  const int64_t nb = f->init.num_elem_blk;
  SV_CALL(SV_CALLOC(c->block_first, (size_t)nb + 1, "blocks"));
  SV_CALL(SV_CALLOC(c->block_count, (size_t)nb + 1, "blocks"));
  char type[MAX_STR_LENGTH + 1];
  int64_t ne, npe, ned, nfa, nat;
  int *corners = NULL, *vtk = NULL;
  int64_t *nodes = NULL;
  SV_CALL(SV_CALLOC(corners, (size_t)nb + 1, "blocks"));
  sv_status st = SV_CALLOC(vtk, (size_t)nb + 1, "blocks");
  if (st == SV_OK)
    st = SV_CALLOC(nodes, (size_t)nb + 1, "blocks");
  for (int64_t b = 0; b < nb && st == SV_OK; ++b) { /* sizes first: one allocation */
    if (ex_get_block(f->id, EX_ELEM_BLOCK, f->block_ids[b], type, &ne, &npe, &ned, &nfa, &nat) < 0) {
      st = exo_fail(f, "reading an element block");
      break;
    }
    if (ne < 0 || npe < 0 || ne > f->init.num_elem || npe > 64) {
      st = sv_error(SV_ERR_FORMAT, "%s: Exodus block %lld: %lld elements of %lld nodes", f->path,
                    (long long)f->block_ids[b], (long long)ne, (long long)npe);
      break;
    }
    nodes[b] = npe;
    vtk[b] = cell_of(type, npe, &corners[b]);
    c->block_count[b] = ne;
    c->block_first[b] = vtk[b] ? c->ncells : -1;
    if (vtk[b]) {
      c->ncells += ne;
      c->nconn += ne * corners[b];
      if (npe > corners[b])
        m->skipped.quadratic += ne;
    } else if (!strncasecmp(type, "NFACED", 6)) {
      m->skipped.polyhedra += ne;
    } else {
      m->skipped.lower_dimensional += ne;
    }
  }
  if (st == SV_OK)
    st = sv_mesh_alloc_cells(m, c->ncells, c->nconn);
  int64_t *conn = NULL;
  for (int64_t b = 0, at = 0, cell = 0; b < nb && st == SV_OK; ++b) {
    if (!vtk[b] || c->block_count[b] == 0)
      continue;
    free(conn);
    conn = NULL;
    if ((st = SV_ALLOC(conn, (size_t)(c->block_count[b] * nodes[b]), "block connectivity")) != SV_OK)
      break;
    if (ex_get_conn(f->id, EX_ELEM_BLOCK, f->block_ids[b], conn, NULL, NULL) < 0) {
      st = exo_fail(f, "reading a block's connectivity");
      break;
    }
    /* Exodus numbers nodes from 1; its wedge runs the other way round from VTK's */
    static const int wedge[6] = {0, 2, 1, 3, 5, 4};
    for (int64_t e = 0; e < c->block_count[b] && st == SV_OK; ++e, ++cell) {
      m->cell_types[cell] = (uint8_t)vtk[b];
      m->cell_offsets[cell] = at;
      for (int k = 0; k < corners[b]; ++k) {
        const int64_t id = conn[e * nodes[b] + (vtk[b] == VTK_WEDGE ? wedge[k] : k)];
        if (id < 1 || id > f->init.num_nodes) {
          st = sv_error(SV_ERR_FORMAT, "%s: Exodus block %lld, element %lld: node %lld of %lld", f->path,
                        (long long)f->block_ids[b], (long long)e + 1, (long long)id, (long long)f->init.num_nodes);
          break;
        }
        m->cell_conn[at++] = id - 1;
      }
    }
    m->cell_offsets[c->ncells] = at;
  }
  free(conn);
  free(corners);
  free(vtk);
  free(nodes);
  return st;
}

/* Nodal variables of a step as point data (those o asks for). */
static sv_status read_nodal(exo_file *f, int step, const sv_read_options *o, sv_mesh *m)
{
  char **names;
  int n;
  SV_CALL(variable_names(f, EX_NODAL, &n, &names));
  sv_status st = SV_OK;
  double *one = NULL;
  if (n > 0)
    st = SV_ALLOC(one, (size_t)(m->npoints ? m->npoints : 1), "a nodal variable");
  for (int i = 0; i < n && st == SV_OK;) {
    char name[300];
    const int ncomp = group_of(names, n, i, name, sizeof name);
    if (sv_read_wants_array(o, name) && sv_mesh_find_array(m, name, SV_POINT_DATA)) {
      SV_WARN("%s: a second nodal variable '%s' (or a vector of that name); the first is kept", f->path, name);
    } else if (sv_read_wants_array(o, name)) {
      sv_array *a = NULL;
      st = sv_mesh_add_array(m, name, SV_POINT_DATA, SV_FLOAT64, ncomp, &a);
      for (int k = 0; k < ncomp && st == SV_OK; ++k) {
        if (ex_get_var(f->id, step + 1, EX_NODAL, i + k + 1, 1, m->npoints, one) < 0) {
          st = exo_fail(f, "reading a nodal variable");
          break;
        }
        double *dst = a->data;
        for (int64_t p = 0; p < m->npoints; ++p)
          dst[p * ncomp + k] = one[p];
      }
    }
    i += ncomp;
  }
  free(one);
  free_names(names, n);
  return st;
}

/* Element variables of a step as cell data (NaN on blocks without them), and ObjectId. */
static sv_status read_elemental(exo_file *f, int step, const sv_read_options *o, const exo_cells *c, sv_mesh *m)
{
  const int64_t nb = f->init.num_elem_blk;
  sv_status st = SV_OK;
  if (sv_read_wants_array(o, "ObjectId")) { /* Int32 as VTK's reader has it, unless an id needs more */
    int wide = 0;
    for (int64_t b = 0; b < nb; ++b)
      wide |= f->block_ids[b] < INT32_MIN || f->block_ids[b] > INT32_MAX;
    sv_array *a = NULL;
    SV_CALL(sv_mesh_add_array(m, "ObjectId", SV_CELL_DATA, wide ? SV_INT64 : SV_INT32, 1, &a));
    for (int64_t b = 0; b < nb; ++b)
      for (int64_t e = 0; c->block_first[b] >= 0 && e < c->block_count[b]; ++e) {
        if (wide)
          ((int64_t *)a->data)[c->block_first[b] + e] = f->block_ids[b];
        else
          ((int32_t *)a->data)[c->block_first[b] + e] = (int32_t)f->block_ids[b];
      }
  }
  char **names;
  int n;
  if (step < 0) /* no time steps: ObjectId alone */
    return SV_OK;
  SV_CALL(variable_names(f, EX_ELEM_BLOCK, &n, &names));
  int *truth = NULL;
  double *one = NULL;
  int64_t most = 1;
  for (int64_t b = 0; b < nb; ++b)
    most = c->block_count[b] > most ? c->block_count[b] : most;
  if (n > 0 && nb > 0) {
    st = SV_ALLOC(truth, (size_t)(n * nb), "a truth table");
    if (st == SV_OK)
      st = SV_ALLOC(one, (size_t)most, "an element variable");
    if (st == SV_OK && ex_get_truth_table(f->id, EX_ELEM_BLOCK, (int)nb, n, truth) < 0)
      st = exo_fail(f, "reading its truth table");
  }
  for (int i = 0; i < n && nb > 0 && st == SV_OK;) {
    char name[300];
    const int ncomp = group_of(names, n, i, name, sizeof name);
    if (sv_read_wants_array(o, name) && sv_mesh_find_array(m, name, SV_CELL_DATA)) {
      SV_WARN("%s: a second element variable '%s' (or ObjectId, or a vector of that name); the first is kept",
              f->path, name);
    } else if (sv_read_wants_array(o, name)) {
      sv_array *a = NULL;
      st = sv_mesh_add_array(m, name, SV_CELL_DATA, SV_FLOAT64, ncomp, &a);
      double *dst = st == SV_OK ? a->data : NULL;
      for (int64_t q = 0; st == SV_OK && q < m->ncells * ncomp; ++q)
        dst[q] = NAN;
      for (int64_t b = 0; b < nb && st == SV_OK; ++b) {
        if (c->block_first[b] < 0 || c->block_count[b] == 0)
          continue;
        for (int k = 0; k < ncomp && st == SV_OK; ++k) {
          if (!truth[b * n + i + k])
            continue; /* not on this block */
          if (ex_get_var(f->id, step + 1, EX_ELEM_BLOCK, i + k + 1, f->block_ids[b], c->block_count[b], one) < 0) {
            st = exo_fail(f, "reading an element variable");
            break;
          }
          for (int64_t e = 0; e < c->block_count[b]; ++e)
            dst[(c->block_first[b] + e) * ncomp + k] = one[e];
        }
      }
    }
    i += ncomp;
  }
  free(one);
  free(truth);
  free_names(names, n);
  return st;
}

/* Step step of the file as a mesh of VTK cells (converted outside the lock). */
static sv_status read_step(exo_file *f, int step, const sv_read_options *o, sv_mesh **out)
{
  const int64_t n = ex_inquire_int(f->id, EX_INQ_TIME);
  SV_CHECK(n >= 0 && n < (1 << 24) && 8.0 * (double)n <= f->budget, SV_ERR_FORMAT,
           "%s: Exodus: %lld time steps, more than the file can hold", f->path, (long long)n);
  const int nsteps = n > 0 ? (int)n : 1;
  SV_CHECK(step >= 0 && step < nsteps, SV_ERR_ARG, "%s: time step %d does not exist (the file has %d)", f->path, step,
           nsteps);
  double time = 0;
  if (n > 0 && ex_get_time(f->id, step + 1, &time) < 0)
    return exo_fail(f, "reading a time value");
  SV_CHECK(isfinite(time), SV_ERR_FORMAT, "%s: Exodus time step %d has time %g", f->path, step + 1, time);
  sv_mesh *m = NULL;
  SV_CALL(sv_mesh_create(&m));
  exo_cells c = {0};
  sv_status st = sv_mesh_alloc_points(m, f->init.num_nodes);
  double *xyz = NULL;
  if (st == SV_OK)
    st = SV_ALLOC(xyz, 3 * (size_t)(f->init.num_nodes ? f->init.num_nodes : 1), "coordinates");
  if (st == SV_OK && f->init.num_nodes > 0 &&
      ex_get_coord(f->id, xyz, xyz + f->init.num_nodes, xyz + 2 * f->init.num_nodes) < 0)
    st = exo_fail(f, "reading its coordinates");
  for (int64_t p = 0; st == SV_OK && p < f->init.num_nodes; ++p)
    for (int k = 0; k < 3; ++k)
      m->points[3 * p + k] = xyz[k * f->init.num_nodes + p];
  free(xyz);
  if (st == SV_OK)
    st = read_cells(f, m, &c);
  if (st == SV_OK && m->ncells == 0)
    st = sv_error(SV_ERR_UNSUPPORTED, "%s: no volume cells (%lld lower-dimensional elements skipped)", f->path,
                  (long long)m->skipped.lower_dimensional);
  if (st == SV_OK && n > 0) /* variables have values only at time steps */
    st = read_nodal(f, step, o, m);
  if (st == SV_OK)
    st = read_elemental(f, n > 0 ? step : -1, o, &c, m);
  free(c.block_first);
  free(c.block_count);
  if (st != SV_OK) {
    sv_mesh_destroy(&m);
    return st;
  }
  m->time = time;
  m->has_time = n > 0;
  *out = m;
  return SV_OK;
}

sv_status sv_read_exodus(const char *path, int step, const sv_read_options *o, sv_mesh **out)
{
  *out = NULL;
  sv_status st;
  sv_mesh *m = NULL;
#pragma omp critical(sv_exodus)
  {
    exo_file f;
    st = exo_open(path, &f);
    if (st == SV_OK)
      st = read_step(&f, step, o, &m);
    exo_close(&f);
  }
  if (st == SV_OK) /* the rest needs no library: outside the lock */
    st = sv_vtk_cells_convert(m, path);
  if (st == SV_OK)
    st = sv_read_finish_mesh(m, NULL, path);
  if (st != SV_OK) {
    sv_mesh_destroy(&m);
    return st;
  }
  *out = m;
  return SV_OK;
}
