/* Datasets: one mesh file, a .pvtu of pieces, a .pvd time series of either, or an Exodus II file
 * (its time steps the dataset's).
 * Opening parses only the small collection files; meshes are read on demand. */
#include "io/readers.h"

#include "core/alloc.h"
#include "supervox/files.h"

#include <expat.h>
#include <libgen.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

typedef struct ds_step {
  double time;
  int npieces;
  char **paths;
  int file_step; /* the step within each piece's file (an Exodus file's time steps), else 0 */
} ds_step;

struct sv_dataset {
  char kind[8];
  char *path;
  int nsteps;
  ds_step *steps;
  int ncollections;    /* the .pvtu files a .pvd's steps are */
  char **collections;
};

void sv_read_options_init(sv_read_options *o) { memset(o, 0, sizeof *o); }

void sv_pieces_of_rank(int npieces, int rank, int nranks, int *first, int *count)
{
  int64_t a = (int64_t)npieces * rank / nranks, b = (int64_t)npieces * (rank + 1) / nranks;
  *first = (int)a;
  *count = (int)(b - a);
}

/* ---- format sniffing ---- */

typedef enum file_kind { KIND_VTU, KIND_PVTU, KIND_PVD, KIND_LEGACY, KIND_VTI, KIND_VTS, KIND_EXODUS } file_kind;

static sv_status sniff(const sv_bytes *src, file_kind *kind)
{
  char head[4097];
  size_t got;
  SV_CALL(sv_bytes_read_some(src, 0, head, sizeof head - 1, &got));
  head[got] = '\0';
  for (size_t i = 0; i < got; ++i)
    if (head[i] == '\0')
      head[i] = ' ';
  if (strncmp(head, "# vtk DataFile", 14) == 0) {
    *kind = KIND_LEGACY;
    return SV_OK;
  }
  if (sv_is_exodus_header((const unsigned char *)head, got)) {
    *kind = KIND_EXODUS;
    return SV_OK;
  }
  const char *tag = strstr(head, "<VTKFile");
  SV_CHECK(tag, SV_ERR_FORMAT, "%s: neither a VTK XML file (no <VTKFile> in its first 4 KiB) nor a legacy VTK file",
           src->name);
  /* The attribute `type`, not the end of `header_type`. */
  const char *t = tag;
  while ((t = strstr(t + 1, "type=")) && !(t[-1] == ' ' || t[-1] == '\t' || t[-1] == '\n' || t[-1] == '\r'))
    ;
  const char *close = strchr(tag, '>');
  SV_CHECK(t && (!close || t < close) && (t[5] == '"' || t[5] == '\''), SV_ERR_FORMAT,
           "%s: <VTKFile> has no type", src->name);
  char type[64];
  size_t n = 0;
  for (const char *c = t + 6; *c && *c != t[5] && n + 1 < sizeof type; ++c)
    type[n++] = *c;
  type[n] = '\0';
  if (strcmp(type, "UnstructuredGrid") == 0)
    *kind = KIND_VTU;
  else if (strcmp(type, "ImageData") == 0)
    *kind = KIND_VTI;
  else if (strcmp(type, "StructuredGrid") == 0)
    *kind = KIND_VTS;
  else if (strcmp(type, "PUnstructuredGrid") == 0)
    *kind = KIND_PVTU;
  else if (strcmp(type, "Collection") == 0)
    *kind = KIND_PVD;
  else
    return sv_error(SV_ERR_UNSUPPORTED, "%s: a VTK XML '%s' file; supervox reads UnstructuredGrid, "
                    "PUnstructuredGrid, ImageData, StructuredGrid and Collection (.vtu, .pvtu, .vti, .vts, .pvd)",
                    src->name, type);
  return SV_OK;
}

/* Recognises the format from the first bytes and calls the reader. */
static sv_status read_mesh_bytes(const sv_bytes *src, const sv_read_options *o, sv_mesh **out)
{
  file_kind k;
  SV_CALL(sniff(src, &k));
  if (k == KIND_LEGACY)
    return sv_read_legacy(src, o, out);
  SV_CHECK(k != KIND_EXODUS, SV_ERR_UNSUPPORTED, "%s: an Exodus II file is read from its path, not from memory",
           src->name);
  SV_CHECK(k == KIND_VTU || k == KIND_VTI || k == KIND_VTS, SV_ERR_ARG, "%s: a collection, not a mesh file",
           src->name);
  return sv_read_vtu(src, o, out);
}

sv_status sv_mesh_read_memory(const void *data, size_t size, const char *name, const sv_read_options *o,
                              sv_mesh **out)
{
  sv_bytes src;
  sv_bytes_open_memory(&src, data, size, name);
  return read_mesh_bytes(&src, o, out);
}

/* ---- collections (.pvtu, .pvd) ---- */

typedef struct coll_entry {
  double time;
  int part;
  int order;
  char *file;
} coll_entry;

typedef struct coll_parser {
  const char *file;
  XML_Parser xp;
  sv_status status;
  int want_pvd;
  int depth, seen_root;
  coll_entry *entries;
  int nentries;
} coll_parser;

static const char *attr(const XML_Char **atts, const char *key)
{
  for (int i = 0; atts[i]; i += 2)
    if (strcmp(atts[i], key) == 0)
      return atts[i + 1];
  return NULL;
}

static void coll_fail(coll_parser *c, sv_status st)
{
  if (c->status == SV_OK)
    c->status = st;
  XML_StopParser(c->xp, XML_FALSE);
}

static void XMLCALL coll_start(void *user, const XML_Char *name, const XML_Char **atts)
{
  coll_parser *c = user;
  if (c->status != SV_OK)
    return;
  c->depth++;
  long line = (long)XML_GetCurrentLineNumber(c->xp);
  if (c->depth == 1) {
    if (strcmp(name, "VTKFile") != 0) {
      coll_fail(c, sv_error(SV_ERR_FORMAT, "%s: the root element is <%s>, not <VTKFile>", c->file, name));
      return;
    }
    c->seen_root = 1;
    return;
  }
  const int entry = c->want_pvd ? strcmp(name, "DataSet") == 0 : strcmp(name, "Piece") == 0;
  if (!entry)
    return;
  const char *f = attr(atts, c->want_pvd ? "file" : "Source");
  if (!f || !f[0]) {
    coll_fail(c, sv_error(SV_ERR_FORMAT, "%s: line %ld: <%s> without a %s", c->file, line, name,
                          c->want_pvd ? "file" : "Source"));
    return;
  }
  if (c->nentries >= 1 << 20 || SV_REALLOC(c->entries, (size_t)c->nentries + 1, "collection entries") != SV_OK) {
    coll_fail(c, sv_error(SV_ERR_NOMEM, "%s: too many entries", c->file));
    return;
  }
  coll_entry *e = &c->entries[c->nentries];
  memset(e, 0, sizeof *e);
  e->order = c->nentries;
  if (c->want_pvd) {
    const char *ts = attr(atts, "timestep"), *part = attr(atts, "part");
    char *end;
    e->time = ts ? strtod(ts, &end) : (double)c->nentries;
    if (ts && (*end != '\0' || !isfinite(e->time))) {
      coll_fail(c, sv_error(SV_ERR_FORMAT, "%s: line %ld: timestep '%s' is not a number", c->file, line, ts));
      return;
    }
    e->part = part ? atoi(part) : 0;
  }
  if (sv_strdup(&e->file, f) != SV_OK) {
    coll_fail(c, SV_ERR_NOMEM);
    return;
  }
  c->nentries++;
}

static void XMLCALL coll_end(void *user, const XML_Char *name)
{
  (void)name;
  ((coll_parser *)user)->depth--;
}

static sv_status parse_collection(const sv_bytes *src, int pvd, coll_entry **entries, int *n)
{
  coll_parser c = {.file = src->name, .want_pvd = pvd};
  c.xp = XML_ParserCreate(NULL);
  SV_CHECK(c.xp, SV_ERR_NOMEM, "%s: cannot create an XML parser", src->name);
  XML_SetUserData(c.xp, &c);
  XML_SetElementHandler(c.xp, coll_start, coll_end);
  char buf[1 << 14];
  int64_t pos = 0;
  sv_status st = SV_OK;
  for (;;) {
    size_t got;
    st = sv_bytes_read_some(src, pos, buf, sizeof buf, &got);
    if (st != SV_OK)
      break;
    pos += (int64_t)got;
    if (XML_Parse(c.xp, buf, (int)got, got == 0) != XML_STATUS_OK) {
      st = c.status != SV_OK ? c.status
                             : sv_error(SV_ERR_FORMAT, "%s: line %lu, column %lu: %s", src->name,
                                        (unsigned long)XML_GetCurrentLineNumber(c.xp),
                                        (unsigned long)XML_GetCurrentColumnNumber(c.xp),
                                        XML_ErrorString(XML_GetErrorCode(c.xp)));
      break;
    }
    if (got == 0)
      break;
  }
  XML_ParserFree(c.xp);
  if (st == SV_OK && c.nentries == 0)
    st = sv_error(SV_ERR_FORMAT, "%s: lists no %s", src->name, pvd ? "DataSet" : "Piece");
  if (st != SV_OK) {
    for (int i = 0; i < c.nentries; ++i)
      free(c.entries[i].file);
    free(c.entries);
    return st;
  }
  *entries = c.entries;
  *n = c.nentries;
  return SV_OK;
}

/* rel with "." and "x/.." taken out, into buf; -1 when it climbs above its start (or does
 * not fit), else the depth it ends at. */
static int normalize_relative(const char *rel, char *buf, size_t cap)
{
  size_t at = 0;
  int depth = 0;
  buf[0] = '\0';
  for (const char *p = rel; *p;) {
    const char *q = strchr(p, '/');
    const size_t n = q ? (size_t)(q - p) : strlen(p);
    if (n == 2 && p[0] == '.' && p[1] == '.') {
      if (--depth < 0)
        return -1;
      while (at > 0 && buf[at - 1] != '/')
        --at;
      if (at > 0)
        --at; /* the slash before the dropped component */
      buf[at] = '\0';
    } else if (n > 0 && !(n == 1 && p[0] == '.')) {
      if (at + n + 2 > cap)
        return -1;
      if (at > 0)
        buf[at++] = '/';
      memcpy(buf + at, p, n);
      at += n;
      buf[at] = '\0';
      ++depth;
    }
    p += n + (q != NULL);
  }
  return depth;
}

/* A collection's entry, relative to the collection's folder. Absolute names and names that
 * climb out of that folder are refused unless allowed: a .pvtu from elsewhere must not make
 * supervox open any file on the machine, nor tell by its errors whether one exists. */
/* 1 when path, its links resolved, lies inside the folder whose real path is root. A path that
 * does not exist is judged by its deepest existing ancestor, so that a link out of the folder
 * is caught whether or not the file behind it exists (and the answer tells nothing about that). */
static int resolves_inside(const char *root, const char *path)
{
  char probe[PATH_MAX], real[PATH_MAX];
  if (snprintf(probe, sizeof probe, "%s", path) >= (int)sizeof probe)
    return 0;
  while (!realpath(probe, real)) {
    char *slash = strrchr(probe, '/');
    if (!slash || slash == probe)
      return 0;
    *slash = '\0';
  }
  const size_t n = strlen(root);
  /* the folder itself is where a missing piece's search stops; root "/" holds everything */
  return n == 1 || (!strncmp(real, root, n) && (real[n] == '/' || real[n] == '\0'));
}

static sv_status outside(const char *collection, const char *what, const char *rel)
{
  return sv_error(SV_ERR_FORMAT, "%s: %s '%s' lies outside the folder of %s (--allow-outside-pieces to read it anyway)",
                  collection, what, rel, collection);
}

static sv_status entry_path(const char *collection, const char *what, const char *rel, int allow, char **out)
{
  char norm[4096];
  if (!allow) {
    SV_CHECK(rel[0] != '/', SV_ERR_FORMAT,
             "%s: %s '%s' is an absolute path; supervox reads only files inside the folder of %s "
             "(--allow-outside-pieces to read it anyway)",
             collection, what, rel, collection);
    if (normalize_relative(rel, norm, sizeof norm) <= 0)
      return outside(collection, what, rel);
  }
  if (rel[0] == '/')
    return sv_strdup(out, rel);
  char copy[4096], root[PATH_MAX];
  snprintf(copy, sizeof copy, "%s", collection);
  const char *dir = dirname(copy);
  size_t n = strlen(dir) + strlen(rel) + 2;
  SV_CALL(sv_alloc((void **)out, n, 1, "a path"));
  snprintf(*out, n, "%s/%s", dir, rel);
  /* the text stays inside; links in the folder must not lead out of it either */
  if (!allow && (!realpath(dir, root) || !resolves_inside(root, *out))) {
    free(*out);
    *out = NULL;
    return outside(collection, what, rel);
  }
  return SV_OK;
}

typedef struct file_id {
  dev_t dev;
  ino_t ino;
  int index;
} file_id;

static int by_id(const void *a, const void *b)
{
  const file_id *x = a, *y = b;
  return x->dev != y->dev ? (x->dev < y->dev ? -1 : 1) : x->ino != y->ino ? (x->ino < y->ino ? -1 : 1) : x->index - y->index;
}

/* The same piece by another name (a link, a hard link): the same device and inode. */
static sv_status check_distinct_files(const char *path, char *const *paths, int n)
{
  file_id *ids = NULL;
  SV_CALL(SV_CALLOC(ids, (size_t)(n ? n : 1), "piece identities"));
  int k = 0;
  for (int i = 0; i < n; ++i) {
    struct stat sb;
    if (stat(paths[i], &sb) == 0) /* a missing piece is said when it is read */
      ids[k++] = (file_id){sb.st_dev, sb.st_ino, i};
  }
  qsort(ids, (size_t)k, sizeof *ids, by_id);
  sv_status st = SV_OK;
  for (int i = 1; i < k && st == SV_OK; ++i)
    if (ids[i].dev == ids[i - 1].dev && ids[i].ino == ids[i - 1].ino)
      st = sv_error(SV_ERR_FORMAT, "%s: pieces %d and %d are the same file (%s)", path, ids[i - 1].index,
                    ids[i].index, paths[ids[i].index]);
  free(ids);
  return st;
}

static int by_name(const void *a, const void *b) { return strcmp(*(char *const *)a, *(char *const *)b); }

/* A .pvtu listing one piece twice would read its cells twice: refused, naming it. */
static sv_status check_unique_pieces(const char *path, const coll_entry *e, int n)
{
  char **names = NULL;
  SV_CALL(SV_CALLOC(names, (size_t)(n ? n : 1), "piece names"));
  sv_status st = SV_OK;
  for (int i = 0; i < n && st == SV_OK; ++i) {
    char norm[4096];
    const int ok = e[i].file[0] == '/' ? snprintf(norm, sizeof norm, "%s", e[i].file) < (int)sizeof norm
                                         : normalize_relative(e[i].file, norm, sizeof norm) >= 0;
    st = sv_strdup(&names[i], ok ? norm : e[i].file);
  }
  if (st == SV_OK) {
    qsort(names, (size_t)n, sizeof *names, by_name);
    for (int i = 1; i < n && st == SV_OK; ++i)
      if (!strcmp(names[i], names[i - 1])) {
        int times = 2;
        while (i + times - 1 < n && !strcmp(names[i + times - 1], names[i]))
          ++times;
        st = sv_error(SV_ERR_FORMAT, "%s: piece '%s' is listed %d times", path, names[i], times);
      }
  }
  for (int i = 0; i < n; ++i)
    free(names[i]);
  free(names);
  return st;
}

static int entry_cmp(const void *a, const void *b)
{
  const coll_entry *x = a, *y = b;
  if (x->time != y->time)
    return x->time < y->time ? -1 : 1;
  if (x->part != y->part)
    return x->part < y->part ? -1 : 1;
  return x->order - y->order;
}

static sv_status step_add_path(ds_step *s, char *path)
{
  SV_CALL(SV_REALLOC(s->paths, (size_t)s->npieces + 1, "piece paths"));
  s->paths[s->npieces++] = path;
  return SV_OK;
}

/* Adds the pieces of one file to a step: a .pvtu's pieces, or the file itself. */
static sv_status add_file_pieces(sv_dataset *ds, ds_step *s, const char *path, int depth, int allow)
{
  sv_bytes src;
  SV_CALL(sv_bytes_open_file(&src, path));
  file_kind k;
  sv_status st = sniff(&src, &k);
  if (st == SV_OK && k == KIND_PVD)
    st = sv_error(SV_ERR_FORMAT, "%s: a .pvd inside a collection", path);
  if (st == SV_OK && k == KIND_EXODUS && strcmp(ds->path, path)) { /* a collection's entry: one step of it */
    double *times = NULL;
    int n = 0;
    st = sv_exodus_times(path, &n, &times);
    free(times);
    if (st == SV_OK && n > 1)
      st = sv_error(SV_ERR_UNSUPPORTED, "%s: an Exodus file of %d time steps named by %s: open the Exodus file itself "
                    "for its steps", path, n, ds->path);
  }
  if (st == SV_OK && k == KIND_PVTU) {
    coll_entry *e = NULL;
    int n = 0;
    st = depth > 0 ? sv_error(SV_ERR_FORMAT, "%s: collections nested too deep", path)
                   : parse_collection(&src, 0, &e, &n);
    if (st == SV_OK && strcmp(ds->path, path)) { /* a step of a .pvd: remembered as an input */
      char *copy = NULL;
      st = SV_REALLOC(ds->collections, (size_t)ds->ncollections + 1, "collection names");
      if (st == SV_OK && (st = sv_strdup(&copy, path)) == SV_OK)
        ds->collections[ds->ncollections++] = copy;
    }
    if (st == SV_OK)
      st = check_unique_pieces(path, e, n);
    const int first = s->npieces;
    for (int i = 0; i < n; ++i) {
      char *p = NULL;
      if (st == SV_OK)
        st = entry_path(path, "piece", e[i].file, allow, &p);
      if (st == SV_OK && (st = step_add_path(s, p)) != SV_OK)
        free(p);
      free(e[i].file);
    }
    free(e);
    if (st == SV_OK)
      st = check_distinct_files(path, s->paths + first, s->npieces - first);
  } else if (st == SV_OK) {
    char *p;
    st = sv_strdup(&p, path);
    if (st == SV_OK && (st = step_add_path(s, p)) != SV_OK)
      free(p);
  }
  sv_bytes_close(&src);
  return st;
}

sv_status sv_dataset_open(const char *path, const sv_read_options *o, sv_dataset **out)
{
  const int allow = o && o->allow_outside_pieces;
  *out = NULL;
  sv_dataset *ds;
  SV_CALL(SV_CALLOC(ds, 1, "a dataset"));
  sv_status st = sv_strdup(&ds->path, path);
  sv_bytes src;
  int src_open = 0;
  file_kind k = KIND_VTU;
  if (st == SV_OK && (st = sv_bytes_open_file(&src, path)) == SV_OK)
    src_open = 1;
  if (st == SV_OK)
    st = sniff(&src, &k);
  if (st == SV_OK && k == KIND_EXODUS) { /* one file, its own time steps */
    snprintf(ds->kind, sizeof ds->kind, "exo");
    double *times = NULL;
    int n = 0;
    st = sv_exodus_times(path, &n, &times);
    if (st == SV_OK)
      st = SV_CALLOC(ds->steps, (size_t)n, "time steps");
    for (int i = 0; st == SV_OK && i < n; ++i) {
      ds->steps[i] = (ds_step){.time = times[i], .file_step = i};
      ds->nsteps = i + 1;
      char *copy = NULL;
      st = sv_strdup(&copy, path);
      if (st == SV_OK && (st = step_add_path(&ds->steps[i], copy)) != SV_OK)
        free(copy);
    }
    free(times);
  } else if (st == SV_OK && k == KIND_PVD) {
    snprintf(ds->kind, sizeof ds->kind, "pvd");
    coll_entry *e = NULL;
    int n = 0;
    st = parse_collection(&src, 1, &e, &n);
    if (st == SV_OK) {
      qsort(e, (size_t)n, sizeof *e, entry_cmp);
      for (int i = 0; i < n && st == SV_OK; ++i) {
        if (ds->nsteps == 0 || ds->steps[ds->nsteps - 1].time != e[i].time) {
          st = SV_REALLOC(ds->steps, (size_t)ds->nsteps + 1, "time steps");
          if (st != SV_OK)
            break;
          ds->steps[ds->nsteps++] = (ds_step){.time = e[i].time};
        }
        char *p = NULL;
        st = entry_path(path, "time step", e[i].file, allow, &p);
        if (st == SV_OK)
          st = add_file_pieces(ds, &ds->steps[ds->nsteps - 1], p, 0, allow);
        free(p);
      }
    }
    for (int i = 0; i < n; ++i)
      free(e[i].file);
    free(e);
  } else if (st == SV_OK) {
    snprintf(ds->kind, sizeof ds->kind, "%s",
             k == KIND_PVTU     ? "pvtu"
             : k == KIND_LEGACY ? "vtk"
             : k == KIND_VTI    ? "vti"
             : k == KIND_VTS    ? "vts"
                                : "vtu");
    st = SV_CALLOC(ds->steps, 1, "a time step");
    if (st == SV_OK) {
      ds->nsteps = 1;
      st = add_file_pieces(ds, &ds->steps[0], path, 0, allow);
    }
  }
  if (src_open)
    sv_bytes_close(&src);
  if (st != SV_OK) {
    sv_dataset_destroy(&ds);
    return st;
  }
  *out = ds;
  return SV_OK;
}

void sv_dataset_destroy(sv_dataset **dp)
{
  sv_dataset *ds = dp ? *dp : NULL;
  if (!ds)
    return;
  for (int s = 0; s < ds->nsteps; ++s) {
    for (int i = 0; i < ds->steps[s].npieces; ++i)
      free(ds->steps[s].paths[i]);
    free(ds->steps[s].paths);
  }
  free(ds->steps);
  for (int i = 0; i < ds->ncollections; ++i)
    free(ds->collections[i]);
  free(ds->collections);
  free(ds->path);
  free(ds);
  *dp = NULL;
}

const char *sv_dataset_kind(const sv_dataset *ds) { return ds->kind; }
int sv_dataset_steps(const sv_dataset *ds) { return ds->nsteps; }
double sv_dataset_time(const sv_dataset *ds, int step)
{
  return step >= 0 && step < ds->nsteps ? ds->steps[step].time : NAN;
}
int sv_dataset_pieces(const sv_dataset *ds, int step)
{
  return step >= 0 && step < ds->nsteps ? ds->steps[step].npieces : 0;
}
const char *sv_dataset_piece_path(const sv_dataset *ds, int step, int piece)
{
  if (step < 0 || step >= ds->nsteps || piece < 0 || piece >= ds->steps[step].npieces)
    return NULL;
  return ds->steps[step].paths[piece];
}

int sv_dataset_uses_file(const sv_dataset *ds, const char *path)
{
  if (sv_same_file(ds->path, path))
    return 1;
  for (int i = 0; i < ds->ncollections; ++i)
    if (sv_same_file(ds->collections[i], path))
      return 1;
  for (int s = 0; s < ds->nsteps; ++s)
    for (int i = 0; i < ds->steps[s].npieces; ++i)
      if (sv_same_file(ds->steps[s].paths[i], path))
        return 1;
  return 0;
}

static sv_status read_piece_file(const char *path, int file_step, const sv_read_options *o, sv_mesh **out)
{
  sv_bytes src;
  SV_CALL(sv_bytes_open_file(&src, path));
  file_kind k;
  sv_status st = sniff(&src, &k);
  if (st == SV_OK && k == KIND_EXODUS) {
    sv_bytes_close(&src);
    return sv_read_exodus(path, file_step, o, out);
  }
  if (st == SV_OK)
    st = read_mesh_bytes(&src, o, out);
  sv_bytes_close(&src);
  return st;
}

sv_status sv_dataset_read(const sv_dataset *ds, int step, const sv_read_options *o, sv_mesh **out)
{
  *out = NULL;
  SV_CHECK(step >= 0 && step < ds->nsteps, SV_ERR_ARG, "%s: time step %d does not exist (the dataset has %d)",
           ds->path, step, ds->nsteps);
  const ds_step *s = &ds->steps[step];
  int n = o && o->pieces ? o->npieces : s->npieces;
  SV_CHECK(n >= 1, SV_ERR_ARG, "%s: no pieces to read", ds->path);
  int *which;
  SV_CALL(SV_ALLOC(which, (size_t)n, "piece list"));
  for (int i = 0; i < n; ++i) {
    which[i] = o && o->pieces ? o->pieces[i] : i;
    if (which[i] < 0 || which[i] >= s->npieces) {
      free(which);
      return sv_error(SV_ERR_ARG, "%s: piece %d does not exist (the dataset has %d)", ds->path,
                      o->pieces[i], s->npieces);
    }
    for (int k = 0; k < i; ++k)
      if (which[k] == which[i]) {
        int dup = which[i];
        free(which);
        return sv_error(SV_ERR_ARG, "%s: piece %d is asked for twice", ds->path, dup);
      }
  }
  sv_mesh **meshes = NULL;
  sv_status st = SV_CALLOC(meshes, (size_t)n, "pieces");
  sv_error_state err = {SV_OK, ""};
  if (st == SV_OK) {
#pragma omp parallel for schedule(dynamic, 1) if (n > 1)
    for (int i = 0; i < n; ++i) {
      sv_status r = read_piece_file(s->paths[which[i]], s->file_step, o, &meshes[i]);
      if (r != SV_OK) {
#pragma omp critical(sv_dataset_read_error)
        if (err.code == SV_OK)
          sv_error_save(r, &err);
      } else {
        meshes[i]->piece = which[i];
        meshes[i]->npieces = s->npieces;
      }
    }
    if (err.code != SV_OK)
      st = sv_error_restore(&err);
  }
  if (st == SV_OK) {
    if (n == 1) {
      *out = meshes[0];
      meshes[0] = NULL;
    } else {
      st = sv_mesh_merge((const sv_mesh *const *)meshes, n, n == s->npieces, ds->path, out);
      if (st == SV_OK) {
        (*out)->npieces = s->npieces;
        (*out)->piece = which[0];
      }
    }
  }
  if (st == SV_OK && !strcmp(ds->kind, "pvd")) { /* an Exodus file's reader gives its own times */
    (*out)->time = s->time;
    (*out)->has_time = 1;
  }
  if (meshes)
    for (int i = 0; i < n; ++i)
      sv_mesh_destroy(&meshes[i]);
  free(meshes);
  free(which);
  return st;
}

sv_status sv_mesh_read(const char *path, const sv_read_options *o, sv_mesh **out)
{
  sv_dataset *ds;
  *out = NULL;
  SV_CALL(sv_dataset_open(path, o, &ds));
  sv_status st = sv_dataset_read(ds, 0, o, out);
  sv_dataset_destroy(&ds);
  return st;
}
