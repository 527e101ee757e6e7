/* A single mesh file over ranks (sv_par_read_split): rank 0 cuts it by METIS (or coordinate
 * bisection) and sends each rank its piece with one layer of overlap. The owned cells add up to
 * the whole, every vertex of an owned cell sees all its cells (no seams), the resampled volume
 * and its vertex gradients are the single process's within rounding, a series is cut the same
 * way at every step, and failures (a missing or broken file, a truncated message) reach every
 * rank with their message. Run under mpiexec at 1, 2, 3, 4 and 8 ranks. */
#include "par/par_impl.h"
#include "supervox/gen.h"
#include "supervox/gradient.h"
#include "supervox/log.h"
#include "supervox/par.h"

#include "test_mpi_util.h"

#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

/* Checks piece `mine` of `whole` (global point ids are whole's point numbers); returns its
 * owned cells. */
static int64_t check_piece(const sv_mesh *whole, const sv_mesh *mine, const char *how)
{
  const uint8_t *g = sv_mesh_cell_ghosts(mine);
  const sv_array *orig = sv_mesh_find_array(mine, "vtkOriginalCellIds", SV_CELL_DATA);
  CHECK(orig && orig->type == SV_INT64, "%s, rank %d: no vtkOriginalCellIds", how, rank);
  CHECK(mine->ncells == 0 || mine->global_point_ids, "%s, rank %d: no global point ids", how, rank);
  if (!orig || (mine->ncells && !mine->global_point_ids))
    return 0;
  int64_t owned = 0, wrong_points = 0, wrong_cells = 0, lonely_ghosts = 0, short_stars = 0;
  for (int64_t i = 0; i < mine->npoints; ++i)
    wrong_points += memcmp(&mine->points[3 * i], &whole->points[3 * mine->global_point_ids[i]], 24) != 0;
  /* cells around each whole point, here and in the whole */
  int *star_whole = calloc((size_t)whole->npoints, sizeof(int)), *star_here = calloc((size_t)whole->npoints, sizeof(int));
  unsigned char *owned_point = calloc((size_t)whole->npoints, 1);
  for (int64_t c = 0; c < whole->ncells; ++c)
    for (int64_t k = whole->cell_offsets[c]; k < whole->cell_offsets[c + 1]; ++k)
      star_whole[whole->cell_conn[k]]++;
  for (int64_t c = 0; c < mine->ncells; ++c) {
    const int64_t w = ((const int64_t *)orig->data)[c];
    const int ghost = g && (g[c] & SV_GHOST_DUPLICATE_CELL);
    owned += !ghost;
    const int64_t n = mine->cell_offsets[c + 1] - mine->cell_offsets[c];
    int same = n == whole->cell_offsets[w + 1] - whole->cell_offsets[w] && mine->cell_types[c] == whole->cell_types[w];
    for (int64_t k = 0; same && k < n; ++k) {
      const int64_t v = mine->global_point_ids[mine->cell_conn[mine->cell_offsets[c] + k]];
      same = v == whole->cell_conn[whole->cell_offsets[w] + k];
      star_here[v]++;
      if (!ghost)
        owned_point[v] = 1;
    }
    wrong_cells += !same;
  }
  for (int64_t c = 0; g && c < mine->ncells; ++c) {
    if (!(g[c] & SV_GHOST_DUPLICATE_CELL))
      continue;
    int touches = 0;
    for (int64_t k = mine->cell_offsets[c]; k < mine->cell_offsets[c + 1]; ++k)
      touches |= owned_point[mine->global_point_ids[mine->cell_conn[k]]];
    lonely_ghosts += !touches;
  }
  for (int64_t v = 0; v < whole->npoints; ++v)
    short_stars += owned_point[v] && star_here[v] != star_whole[v];
  CHECK(wrong_points == 0 && wrong_cells == 0, "%s, rank %d: %lld points, %lld cells unlike the whole's", how, rank,
        (long long)wrong_points, (long long)wrong_cells);
  CHECK(lonely_ghosts == 0, "%s, rank %d: %lld overlap cells touch no owned cell", how, rank, (long long)lonely_ghosts);
  CHECK(short_stars == 0, "%s, rank %d: %lld vertices of owned cells miss some of their cells", how, rank,
        (long long)short_stars);
  CHECK(size == 1 || owned > 0, "%s, rank %d: no cells", how, rank);
  CHECK(mine->piece == rank && mine->npieces == size, "%s: piece %d of %d on rank %d of %d", how, mine->piece,
        mine->npieces, rank, size);
  free(star_whole);
  free(star_here);
  free(owned_point);
  return owned;
}

int main(int argc, char **argv)
{
  mpi_test_start(&argc, &argv);
  char dir[256], path[512], series[512], broken[512];
  snprintf(dir, sizeof dir, "mpi_split_%d", size);
  snprintf(path, sizeof path, "%s/whole.vtu", dir);
  snprintf(series, sizeof series, "%s/series.pvd", dir);
  snprintf(broken, sizeof broken, "%s/broken.vtu", dir);
  sv_gen_options go;
  sv_gen_options_init(&go);
  go.shape = SV_GEN_BOX; /* tetra, pyramids, wedges and hexahedra, warped */
  go.cells = 6000;
  go.jitter = 0.2;
  if (rank == 0) {
    mkdir(dir, 0755);
    REQUIRE_OK(sv_gen_write(&go, path, SV_VTU_APPENDED));
    go.steps = 2;
    REQUIRE_OK(sv_gen_write(&go, series, SV_VTU_APPENDED));
    go.steps = 1;
    FILE *f = fopen(broken, "w");
    fputs("<VTKFile type=\"UnstructuredGrid\"><UnstructuredGrid><Piece NumberOfPoints=\"4\"", f);
    fclose(f);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  sv_mesh *whole = NULL;
  REQUIRE_OK(sv_mesh_read(path, NULL, &whole));

  /* the pieces, by both methods */
  sv_mesh *mine = NULL;
  sv_par_split *split = NULL;
  for (int how = SV_PARTITION_METIS; how >= SV_PARTITION_RCB; --how) {
    const char *name = sv_partition_method_name((sv_partition_method)how);
    sv_par_split *s = NULL;
    sv_mesh *m = NULL;
    REQUIRE_OK(sv_par_read_split(MPI_COMM_WORLD, path, 0, NULL, (sv_partition_method)how, &s, &m));
    long long owned = check_piece(whole, m, name), total = 0;
    MPI_Allreduce(&owned, &total, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
    CHECK(total == whole->ncells, "%s, %d ranks: owned cells add up to %lld of %lld", name, size, total,
          (long long)whole->ncells);
    if (how == SV_PARTITION_METIS) {
      mine = m;
      split = s;
    } else {
      sv_mesh_destroy(&m);
      sv_par_split_destroy(&s);
    }
  }

  /* resampled from the pieces: the single process's volume, up to rounding at shared faces */
  double b[6];
  sv_mesh_bounds(whole, b);
  sv_layout_options lo;
  sv_layout_options_init(&lo);
  for (int d = 0; d < 3; ++d) {
    lo.counts[d] = 3;
    lo.resolution[d] = 24;
  }
  sv_layout *l = NULL;
  REQUIRE_OK(sv_layout_create(b, &lo, &l));
  int *owner = malloc(sizeof(int) * (size_t)l->n);
  REQUIRE_OK(sv_par_assign(l, size, SV_PAR_ROUND_ROBIN, owner));
  const sv_field f = {"smooth", -1, -1};
  sv_resample_map *ref_map = NULL, *map = NULL;
  sv_volume *ref = NULL, *v = NULL;
  REQUIRE_OK(sv_resample_first(whole, l, NULL, 0, &f, &ref_map, &ref));
  REQUIRE_OK(sv_par_resample(MPI_COMM_WORLD, mine, 1, l, owner, &f, &map, &v, NULL));
  const double span = ref->range[1] - ref->range[0];
  double worst = 0;
  int64_t nan_apart = 0;
  for (int k = 0; k < v->nblocks; ++k) {
    const int w = sv_volume_block_of(ref, v->blocks[k].supervoxel);
    const int32_t *d = l->sv[v->blocks[k].supervoxel].dims;
    for (int64_t q = 0; q < (int64_t)d[0] * d[1] * d[2]; ++q) {
      const float a = v->blocks[k].values[q], c = ref->blocks[w].values[q];
      nan_apart += (a != a) != (c != c);
      if (a == a && c == c)
        worst = fmax(worst, fabs((double)a - c));
    }
  }
  CHECK(nan_apart == 0 && worst <= 1e-6 * span, "rank %d: resampled %g off (range %g), %lld samples active on one side",
        rank, worst, span, (long long)nan_apart);
  CHECK(v->active == ref->active && v->range[0] == ref->range[0] && v->range[1] == ref->range[1],
        "%lld active in [%g, %g] against %lld in [%g, %g]", (long long)v->active, v->range[0], v->range[1],
        (long long)ref->active, ref->range[0], ref->range[1]);

  /* vertex gradients through the overlap */
  const sv_array *fa = sv_mesh_find_array(whole, "smooth", SV_POINT_DATA);
  double *vg_whole = malloc(sizeof(double) * 3 * (size_t)whole->npoints);
  double *vg_mine = malloc(sizeof(double) * 3 * (size_t)(mine->npoints + 1));
  REQUIRE_OK(sv_vertex_gradients(whole, fa, -1, SV_GRADIENT_ATOMIC, NULL, vg_whole));
  if (mine->ncells)
    REQUIRE_OK(sv_vertex_gradients(mine, sv_mesh_find_array(mine, "smooth", SV_POINT_DATA), -1, SV_GRADIENT_ATOMIC,
                                   NULL, vg_mine));
  REQUIRE_OK(sv_volume_gradients_interpolated(ref, ref_map, whole, vg_whole));
  REQUIRE_OK(sv_par_vertex_gradients(MPI_COMM_WORLD, map, mine, 1, &f, vg_mine, v, owner));
  double gworst, gmax;
  nan_apart = gradient_error(v, ref, &gworst, &gmax);
  CHECK(nan_apart == 0 && gworst <= 1e-5 * gmax, "rank %d: vertex gradients %g off (largest %g), %lld NaN apart", rank,
        gworst, gmax, (long long)nan_apart);

  /* a series: every step cut as the first, so the first step's map fits the next */
  sv_par_split *ss = NULL;
  sv_mesh *s0 = NULL, *s1 = NULL;
  REQUIRE_OK(sv_par_read_split(MPI_COMM_WORLD, series, 0, NULL, SV_PARTITION_METIS, &ss, &s0));
  REQUIRE_OK(sv_par_read_split(MPI_COMM_WORLD, series, 1, NULL, SV_PARTITION_METIS, &ss, &s1));
  const int same = s0->ncells == s1->ncells && s0->npoints == s1->npoints &&
                   !memcmp(s0->points, s1->points, 24 * (size_t)s0->npoints) &&
                   !memcmp(s0->cell_conn, s1->cell_conn, 8 * (size_t)s0->cell_offsets[s0->ncells]);
  CHECK(same, "rank %d: step 1 cut unlike step 0 (%lld and %lld cells)", rank, (long long)s0->ncells,
        (long long)s1->ncells);
  const sv_array *f0 = sv_mesh_find_array(s0, "blob", SV_POINT_DATA), *f1 = sv_mesh_find_array(s1, "blob", SV_POINT_DATA);
  CHECK(f0 && f1 && (s0->npoints == 0 || memcmp(f0->data, f1->data, sv_scalar_size(f0->type) * (size_t)s0->npoints)),
        "rank %d: step 1's blob is step 0's", rank);
  sv_mesh_destroy(&s0);
  sv_mesh_destroy(&s1);
  sv_par_split_destroy(&ss);

  /* failures: every rank returns rank 0's message */
  sv_mesh *none = NULL;
  sv_par_split *ns = NULL;
  sv_status st = sv_par_read_split(MPI_COMM_WORLD, "does_not_exist.vtu", 0, NULL, SV_PARTITION_METIS, &ns, &none);
  CHECK(st == SV_ERR_IO && strstr(sv_last_error(), "rank 0: does_not_exist.vtu") && !none, "rank %d: %s", rank,
        sv_last_error());
  st = sv_par_read_split(MPI_COMM_WORLD, broken, 0, NULL, SV_PARTITION_METIS, &ns, &none);
  CHECK(st != SV_OK && strstr(sv_last_error(), "broken.vtu") && !none, "rank %d: %s (%s)", rank, sv_status_name(st),
        sv_last_error());
  sv_par_split_destroy(&ns);
  /* a piece's bytes cut short, or with a count changed, are refused with the name */
  if (rank == 0) {
    void *bytes = NULL;
    size_t n = 0;
    REQUIRE_OK(par_mesh_pack(mine, &bytes, &n));
    sv_mesh *back = NULL;
    REQUIRE_OK(par_mesh_unpack(bytes, n, "message", &back));
    CHECK(back->ncells == mine->ncells && back->narrays == mine->narrays &&
              !memcmp(back->points, mine->points, 24 * (size_t)mine->npoints),
          "a piece does not come back from its bytes");
    sv_mesh_destroy(&back);
    st = par_mesh_unpack(bytes, n - 3, "message", &back);
    CHECK(st == SV_ERR_FORMAT && strstr(sv_last_error(), "message") && !back, "short: %s", sv_last_error());
    ((int64_t *)bytes)[1] += 1; /* one more cell than sent */
    st = par_mesh_unpack(bytes, n, "message", &back);
    CHECK(st == SV_ERR_FORMAT && !back, "bad count: %s", sv_last_error());
    free(bytes);
  }

  free(vg_whole);
  free(vg_mine);
  free(owner);
  sv_volume_destroy(&ref);
  sv_volume_destroy(&v);
  sv_resample_map_destroy(&ref_map);
  sv_resample_map_destroy(&map);
  sv_layout_destroy(&l);
  sv_par_split_destroy(&split);
  sv_mesh_destroy(&mine);
  sv_mesh_destroy(&whole);
  return mpi_test_end();
}
