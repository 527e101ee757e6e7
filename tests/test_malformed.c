/* Bad input: truncated and corrupted files, wrong counts, bad ids, unsupported cells, missing
 * files. Each must give the right error code and a message naming the file and the problem;
 * none may crash or return a mesh that fails validation. */
#include "supervox/io.h"
#include "supervox/log.h"

#include "test_util.h"

#include <string.h>
#include <sys/stat.h>

static char *slurp(const char *name, size_t *n)
{
  char path[4096];
  snprintf(path, sizeof path, "%s/%s", SV_FIXTURES, name);
  FILE *f = fopen(path, "rb");
  if (!f) {
    fprintf(stderr, "missing fixture %s\n", path);
    exit(1);
  }
  fseek(f, 0, SEEK_END);
  *n = (size_t)ftell(f);
  fseek(f, 0, SEEK_SET);
  char *buf = malloc(*n + 1);
  if (fread(buf, 1, *n, f) != *n)
    exit(1);
  fclose(f);
  return buf;
}

/* Same points and cells, and every array of a equal to b's array of that name. */
static int subset_of(const sv_mesh *a, const sv_mesh *b)
{
  if (a->npoints != b->npoints || memcmp(a->points, b->points, sizeof(double) * 3 * (size_t)a->npoints))
    return 0;
  if (a->ncells && (a->ncells != b->ncells || memcmp(a->cell_conn, b->cell_conn, sizeof(int64_t) * (size_t)a->cell_offsets[a->ncells])))
    return 0;
  for (int i = 0; i < a->narrays; ++i) {
    const sv_array *x = a->arrays[i], *y = sv_mesh_find_array(b, x->name, (int)x->assoc);
    if (!y || y->type != x->type || y->ncomp != x->ncomp || x->ntuples != y->ntuples ||
        memcmp(x->data, y->data, sv_scalar_size(x->type) * (size_t)(x->ntuples * x->ncomp)))
      return 0;
  }
  return 1;
}

/* Every strict prefix must fail, or (cut only in trailing text) give the complete mesh. The
 * legacy format has no end marker and no sizes: a file cut exactly between two sections is a
 * valid smaller file, so there the mesh read must be a correct part of the whole. */
static void truncations(const char *name)
{
  const int legacy = strstr(name, ".vtk") != NULL;
  size_t n;
  char *buf = slurp(name, &n);
  sv_mesh *full = NULL;
  REQUIRE_OK(sv_mesh_read_memory(buf, n, name, NULL, &full));
  int64_t accepted = 0, wrong = 0, unnamed = 0;
  for (size_t len = 0; len < n; len += len < 4096 ? 1 : 13) {
    sv_mesh *m = NULL;
    sv_status st = sv_mesh_read_memory(buf, len, name, NULL, &m);
    if (st == SV_OK) {
      accepted++;
      if (legacy)
        wrong += !subset_of(m, full) || sv_mesh_validate(m, name) != SV_OK;
      else
        wrong += m->npoints != full->npoints || m->ncells != full->ncells || m->narrays != full->narrays ||
                 sv_mesh_validate(m, name) != SV_OK;
      sv_mesh_destroy(&m);
    } else {
      unnamed += strstr(sv_last_error(), name) == NULL;
    }
  }
  CHECK(wrong == 0, "%s: %lld truncated copies read as a different mesh", name, (long long)wrong);
  CHECK(unnamed == 0, "%s: %lld errors do not name the file (last: %s)", name, (long long)unnamed, sv_last_error());
  /* Only the last few bytes (closing tags, newlines) may go unnoticed. */
  CHECK(legacy || accepted < 40, "%s: %lld truncated copies accepted", name, (long long)accepted);
  sv_mesh_destroy(&full);
  free(buf);
}

/* Flipped bytes: no crash; a mesh that comes back must validate. */
static void corruptions(const char *name, int count)
{
  size_t n;
  char *orig = slurp(name, &n);
  char *buf = malloc(n);
  uint64_t s = 12345;
  int64_t bad = 0, errors = 0;
  for (int k = 0; k < count; ++k) {
    memcpy(buf, orig, n);
    int flips = 1 + k % 4;
    for (int f = 0; f < flips; ++f) {
      s = s * 6364136223846793005ULL + 1442695040888963407ULL;
      size_t at = (size_t)(s >> 20) % n;
      buf[at] = (char)(buf[at] ^ (1 + (int)((s >> 8) & 0x7f)));
    }
    sv_mesh *m = NULL;
    if (sv_mesh_read_memory(buf, n, name, NULL, &m) == SV_OK) {
      bad += sv_mesh_validate(m, name) != SV_OK;
      sv_mesh_destroy(&m);
    } else {
      errors++;
    }
  }
  CHECK(bad == 0, "%s: %lld corrupted copies gave invalid meshes", name, (long long)bad);
  CHECK(errors > 0, "%s: no corruption was noticed at all", name);
  free(buf);
  free(orig);
}

/* An ascii .vtu around given pieces of XML. */
static sv_status read_text(const char *text, sv_mesh **m) { return sv_mesh_read_memory(text, strlen(text), "bad.vtu", NULL, m); }

static void expect(const char *label, const char *text, sv_status code, const char *words)
{
  sv_mesh *m = NULL;
  sv_status st = read_text(text, &m);
  CHECK(st == code, "%s: status %s, want %s (%s)", label, sv_status_name(st), sv_status_name(code), sv_last_error());
  if (st != SV_OK) {
    CHECK(strstr(sv_last_error(), "bad.vtu") != NULL, "%s: message does not name the file: %s", label, sv_last_error());
    CHECK(strstr(sv_last_error(), words) != NULL, "%s: message lacks '%s': %s", label, words, sv_last_error());
  }
  sv_mesh_destroy(&m);
}

#define HEAD "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\">\n<UnstructuredGrid>\n"
#define TAIL "</UnstructuredGrid>\n</VTKFile>\n"
#define PTS4 "<Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">0 0 0 1 0 0 0 1 0 0 0 1</DataArray></Points>\n"
#define CELLS(conn, offs, types)                                                                        \
  "<Cells><DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">" conn "</DataArray>"         \
  "<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">" offs "</DataArray>"                     \
  "<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">" types "</DataArray></Cells>\n"

static void handmade(void)
{
  expect("good", HEAD "<Piece NumberOfPoints=\"4\" NumberOfCells=\"1\">" PTS4 CELLS("0 1 2 3", "4", "10") "</Piece>" TAIL,
         SV_OK, "");
  expect("header_type before type",
         "<VTKFile header_type=\"UInt64\" type=\"UnstructuredGrid\"><UnstructuredGrid><Piece NumberOfPoints=\"4\" "
         "NumberOfCells=\"1\">" PTS4 CELLS("0 1 2 3", "4", "10") "</Piece>" TAIL,
         SV_OK, "");
  expect("not xml", "hello world", SV_ERR_FORMAT, "neither");
  expect("garbage xml", HEAD "<Piece NumberOfPoints=\"4\" NumberOfCells=\"1\"><Points><<<" TAIL, SV_ERR_FORMAT, "line");
  expect("rectilinear grid", "<VTKFile type=\"RectilinearGrid\"><RectilinearGrid/></VTKFile>", SV_ERR_UNSUPPORTED,
         "RectilinearGrid");
  expect("image data without pieces", "<VTKFile type=\"ImageData\"><ImageData/></VTKFile>", SV_ERR_FORMAT, "no <Piece>");
  expect("image of no extent", "<VTKFile type=\"ImageData\"><ImageData><Piece/></ImageData></VTKFile>", SV_ERR_FORMAT,
         "no extent");
  expect("image extent of letters", "<VTKFile type=\"ImageData\"><ImageData><Piece Extent=\"0 1 a b 0 1\"/></ImageData></VTKFile>",
         SV_ERR_FORMAT, "not six integers");
  expect("image extent backwards", "<VTKFile type=\"ImageData\"><ImageData><Piece Extent=\"0 1 3 2 0 1\"/></ImageData></VTKFile>",
         SV_ERR_FORMAT, "runs backwards");
  expect("image of absurd extent",
         "<VTKFile type=\"ImageData\"><ImageData><Piece Extent=\"0 100000 0 100000 0 100000\"/></ImageData></VTKFile>",
         SV_ERR_FORMAT, "too large");
  expect("image spacing zero", "<VTKFile type=\"ImageData\"><ImageData Spacing=\"1 0 1\"><Piece Extent=\"0 1 0 1 0 1\"/></ImageData></VTKFile>",
         SV_ERR_FORMAT, "Spacing");
  expect("image origin nan", "<VTKFile type=\"ImageData\"><ImageData Origin=\"0 nan 1\"><Piece Extent=\"0 1 0 1 0 1\"/></ImageData></VTKFile>",
         SV_ERR_FORMAT, "Origin");
  expect("image direction short", "<VTKFile type=\"ImageData\"><ImageData Direction=\"1 0 0\"><Piece Extent=\"0 1 0 1 0 1\"/></ImageData></VTKFile>",
         SV_ERR_FORMAT, "Direction");
  expect("an image of no data", "<VTKFile type=\"ImageData\"><ImageData><Piece Extent=\"0 1 0 1 0 1\"/></ImageData></VTKFile>",
         SV_ERR_FORMAT, "nothing to render");
  expect("an image of one cell", "<VTKFile type=\"ImageData\"><ImageData><Piece Extent=\"0 1 0 1 0 1\"><CellData>"
         "<DataArray type=\"Float64\" Name=\"c\">7</DataArray></CellData></Piece></ImageData></VTKFile>", SV_OK, "");
  expect("an image claiming millions of points it holds no data for",
         "<VTKFile type=\"ImageData\"><ImageData><Piece Extent=\"0 269 0 269 0 269\"/></ImageData></VTKFile>",
         SV_ERR_FORMAT, "more than a 94-byte file can hold");
  expect("image direction singular",
         "<VTKFile type=\"ImageData\"><ImageData Direction=\"0 0 0 0 0 0 0 0 0\"><Piece Extent=\"0 1 0 1 0 1\"/></ImageData></VTKFile>",
         SV_ERR_FORMAT, "singular");
  expect("structured grid without points",
         "<VTKFile type=\"StructuredGrid\"><StructuredGrid><Piece Extent=\"0 1 0 1 0 1\"/></StructuredGrid></VTKFile>",
         SV_ERR_FORMAT, "no Points");
  expect("structured grid, too few points",
         "<VTKFile type=\"StructuredGrid\"><StructuredGrid><Piece Extent=\"0 1 0 1 0 1\"><Points>"
         "<DataArray type=\"Float64\" NumberOfComponents=\"3\">0 0 0 1 0 0</DataArray></Points></Piece>"
         "</StructuredGrid></VTKFile>",
         SV_ERR_FORMAT, "expected 24");
  expect("id out of range", HEAD "<Piece NumberOfPoints=\"4\" NumberOfCells=\"1\">" PTS4 CELLS("0 1 2 9", "4", "10") "</Piece>" TAIL,
         SV_ERR_RANGE, "point id 9");
  expect("negative id", HEAD "<Piece NumberOfPoints=\"4\" NumberOfCells=\"1\">" PTS4 CELLS("0 1 -2 3", "4", "10") "</Piece>" TAIL,
         SV_ERR_RANGE, "point id -2");
  expect("offsets decrease",
         HEAD "<Piece NumberOfPoints=\"4\" NumberOfCells=\"2\">" PTS4 CELLS("0 1 2 3", "4 2", "10 10") "</Piece>" TAIL,
         SV_ERR_FORMAT, "decrease");
  expect("last offset", HEAD "<Piece NumberOfPoints=\"4\" NumberOfCells=\"1\">" PTS4 CELLS("0 1 2 3", "5", "10") "</Piece>" TAIL,
         SV_ERR_FORMAT, "last cell offset");
  expect("too few points", HEAD "<Piece NumberOfPoints=\"5\" NumberOfCells=\"1\">" PTS4 CELLS("0 1 2 3", "4", "10") "</Piece>" TAIL,
         SV_ERR_FORMAT, "expected 15");
  expect("too many points", HEAD "<Piece NumberOfPoints=\"3\" NumberOfCells=\"1\">" PTS4 CELLS("0 1 2 3", "4", "10") "</Piece>" TAIL,
         SV_ERR_FORMAT, "more values");
  expect("unknown cell type", HEAD "<Piece NumberOfPoints=\"4\" NumberOfCells=\"1\">" PTS4 CELLS("0 1 2 3", "4", "200") "</Piece>" TAIL,
         SV_ERR_FORMAT, "VTK type 200");
  expect("type out of range", HEAD "<Piece NumberOfPoints=\"4\" NumberOfCells=\"1\">" PTS4 CELLS("0 1 2 3", "4", "300") "</Piece>" TAIL,
         SV_ERR_RANGE, "300");
  expect("pentagonal prism",
         HEAD "<Piece NumberOfPoints=\"4\" NumberOfCells=\"1\">" PTS4 CELLS("0 1 2 3 0 1 2 3 0 1", "10", "15") "</Piece>" TAIL,
         SV_ERR_UNSUPPORTED, "pentagonal prism");
  expect("wrong node count", HEAD "<Piece NumberOfPoints=\"4\" NumberOfCells=\"1\">" PTS4 CELLS("0 1 2", "3", "10") "</Piece>" TAIL,
         SV_ERR_FORMAT, "has 3 nodes");
  expect("nan coordinate",
         HEAD "<Piece NumberOfPoints=\"4\" NumberOfCells=\"1\"><Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" "
              "format=\"ascii\">0 0 0 1 0 0 0 nan 0 0 0 1</DataArray></Points>" CELLS("0 1 2 3", "4", "10") "</Piece>" TAIL,
         SV_ERR_RANGE, "non-finite");
  expect("not a number",
         HEAD "<Piece NumberOfPoints=\"4\" NumberOfCells=\"1\">" PTS4 CELLS("0 1 two 3", "4", "10") "</Piece>" TAIL,
         SV_ERR_FORMAT, "'two'");
  expect("bad count", HEAD "<Piece NumberOfPoints=\"four\" NumberOfCells=\"1\">" PTS4 "</Piece>" TAIL, SV_ERR_FORMAT,
         "NumberOfPoints");
  expect("absurd count", HEAD "<Piece NumberOfPoints=\"900000000000000\" NumberOfCells=\"1\">" PTS4 "</Piece>" TAIL,
         SV_ERR_FORMAT, "more than");
  expect("no cells arrays", HEAD "<Piece NumberOfPoints=\"4\" NumberOfCells=\"1\">" PTS4 "</Piece>" TAIL, SV_ERR_FORMAT,
         "lacks its connectivity");
  expect("missing appended", HEAD "<Piece NumberOfPoints=\"4\" NumberOfCells=\"0\"><Points><DataArray type=\"Float64\" "
                             "NumberOfComponents=\"3\" format=\"appended\" offset=\"0\"/></Points></Piece>" TAIL,
         SV_ERR_FORMAT, "no <AppendedData>");
  expect("appended past the end",
         HEAD "<Piece NumberOfPoints=\"1\" NumberOfCells=\"0\"><Points><DataArray type=\"Float64\" "
              "NumberOfComponents=\"3\" format=\"appended\" offset=\"1000\"/></Points></Piece></UnstructuredGrid>"
              "<AppendedData encoding=\"raw\">_abc</AppendedData></VTKFile>",
         SV_ERR_FORMAT, "past the end");
  expect("bad base64",
         HEAD "<Piece NumberOfPoints=\"1\" NumberOfCells=\"0\"><Points><DataArray type=\"Float64\" "
              "NumberOfComponents=\"3\" format=\"binary\">GAAA**AA</DataArray></Points></Piece>" TAIL,
         SV_ERR_FORMAT, "base64");
  expect("binary size", HEAD "<Piece NumberOfPoints=\"1\" NumberOfCells=\"0\"><Points><DataArray type=\"Float64\" "
                        "NumberOfComponents=\"3\" format=\"binary\">CAAAAAAAAAAAAAAAAAAAAA==</DataArray></Points></Piece>" TAIL,
         SV_ERR_FORMAT, "holds 8 bytes, expected 24");
  expect("unknown compressor", "<VTKFile type=\"UnstructuredGrid\" compressor=\"vtkZstdDataCompressor\"><UnstructuredGrid/></VTKFile>",
         SV_ERR_UNSUPPORTED, "vtkZstdDataCompressor");
  expect("no piece", HEAD TAIL, SV_ERR_FORMAT, "no <Piece>");
  expect("two points arrays", HEAD "<Piece NumberOfPoints=\"4\" NumberOfCells=\"0\">" PTS4 PTS4 "</Piece>" TAIL,
         SV_ERR_FORMAT, "second");
  expect("points components", HEAD "<Piece NumberOfPoints=\"4\" NumberOfCells=\"0\"><Points><DataArray type=\"Float64\" "
                              "NumberOfComponents=\"2\" format=\"ascii\">0 0 1 0 0 1 1 1</DataArray></Points></Piece>" TAIL,
         SV_ERR_FORMAT, "3");
  /* Legacy. */
  const char *legacy_short = "# vtk DataFile Version 3.0\nx\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 4 float\n0 0 0 1 0 0\n";
  sv_mesh *m = NULL;
  CHECK(sv_mesh_read_memory(legacy_short, strlen(legacy_short), "bad.vtk", NULL, &m) == SV_ERR_FORMAT &&
            strstr(sv_last_error(), "bad.vtk") && strstr(sv_last_error(), "POINTS"),
        "legacy short points: %s", sv_last_error());
  const char *legacy_poly = "# vtk DataFile Version 3.0\nx\nASCII\nDATASET POLYDATA\nPOINTS 0 float\n";
  CHECK(sv_mesh_read_memory(legacy_poly, strlen(legacy_poly), "bad.vtk", NULL, &m) == SV_ERR_UNSUPPORTED &&
            strstr(sv_last_error(), "POLYDATA"),
        "legacy polydata: %s", sv_last_error());
  const char *legacy_kw = "# vtk DataFile Version 3.0\nx\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTZ 4 float\n";
  CHECK(sv_mesh_read_memory(legacy_kw, strlen(legacy_kw), "bad.vtk", NULL, &m) == SV_ERR_FORMAT &&
            strstr(sv_last_error(), "POINTZ"),
        "legacy keyword: %s", sv_last_error());
  const char *legacy_cells = "# vtk DataFile Version 3.0\nx\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 4 float\n"
                             "0 0 0 1 0 0 0 1 0 0 0 1\nCELLS 1 5\n4 0 1 2 3\nCELL_TYPES 2\n10 10\n";
  CHECK(sv_mesh_read_memory(legacy_cells, strlen(legacy_cells), "bad.vtk", NULL, &m) == SV_ERR_FORMAT &&
            strstr(sv_last_error(), "cell types"),
        "legacy cell count: %s", sv_last_error());
  CHECK(m == NULL, "a mesh came back from a failure");
}

static void files(void)
{
  sv_mesh *m = NULL;
  CHECK(sv_mesh_read("/nonexistent/x.vtu", NULL, &m) == SV_ERR_IO && strstr(sv_last_error(), "/nonexistent/x.vtu"),
        "missing file: %s", sv_last_error());
  CHECK(sv_mesh_read(SV_FIXTURES, NULL, &m) == SV_ERR_IO && strstr(sv_last_error(), "not a regular file"),
        "directory: %s", sv_last_error());
  FILE *f = fopen("missing_piece.pvtu", "w");
  fputs("<VTKFile type=\"PUnstructuredGrid\"><PUnstructuredGrid><Piece Source=\"nope_0.vtu\"/></PUnstructuredGrid></VTKFile>", f);
  fclose(f);
  CHECK(sv_mesh_read("missing_piece.pvtu", NULL, &m) == SV_ERR_IO && strstr(sv_last_error(), "nope_0.vtu"),
        "missing piece: %s", sv_last_error());
  f = fopen("bad_time.pvd", "w");
  fputs("<VTKFile type=\"Collection\"><Collection><DataSet timestep=\"soon\" file=\"x.vtu\"/></Collection></VTKFile>", f);
  fclose(f);
  sv_dataset *ds = NULL;
  CHECK(sv_dataset_open("bad_time.pvd", NULL, &ds) == SV_ERR_FORMAT && strstr(sv_last_error(), "soon"),
        "bad timestep: %s", sv_last_error());
  f = fopen("empty.pvd", "w");
  fputs("<VTKFile type=\"Collection\"><Collection></Collection></VTKFile>", f);
  fclose(f);
  CHECK(sv_dataset_open("empty.pvd", NULL, &ds) == SV_ERR_FORMAT && strstr(sv_last_error(), "DataSet"),
        "empty collection: %s", sv_last_error());
  CHECK(ds == NULL && m == NULL, "objects came back from failures");
  remove("missing_piece.pvtu");
  remove("bad_time.pvd");
  remove("empty.pvd");
}

int main(void)
{
  sv_log_set_level(SV_LOG_QUIET);
  handmade();
  files();
  const char *names[] = {"mixed_appended_raw.vtu", "mixed_appended_raw_zlib.vtu", "mixed_appended_b64_zlib.vtu",
                         "mixed_appended_lz4.vtu", "mixed_appended_lzma.vtu", "mixed_binary_zlib.vtu",
                         "mixed_ascii.vtu", "mixed_legacy_binary.vtk", "mixed_legacy_ascii.vtk",
                         "mixed_legacy42_binary.vtk"};
  for (size_t i = 0; i < sizeof names / sizeof names[0]; ++i) {
    truncations(names[i]);
    corruptions(names[i], 1500);
  }
  TEST_END();
}
