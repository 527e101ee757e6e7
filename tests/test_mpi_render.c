/* The distributed pipeline at any rank count: supervoxels owned by ranks and resampled once,
 * from the cell a single process would use (bit for bit, whether each rank holds its pieces
 * of a .pvtu or the whole mesh); frames composited by direct send equal the single-process
 * sub-image composite bit for bit, and the single-process ray walk within 1/255; a failure on
 * one rank reaches all of them. Run under mpiexec at 1, 2, 3, 4 and 8 ranks, each at 1 and 2
 * OpenMP threads. */
#include "supervox/gen.h"
#include "supervox/gradient.h"
#include "supervox/log.h"
#include "supervox/par.h"
#include "supervox/render.h"

#include "test_mpi_util.h"

#include <omp.h>
#include <string.h>
#include <sys/stat.h>

/* Bit for bit, NaN (inactive) included. */
static int64_t blocks_differ(const sv_volume *part, const sv_volume *whole)
{
  int64_t wrong = 0;
  for (int b = 0; b < part->nblocks; ++b) {
    const sv_block *x = &part->blocks[b];
    const int w = sv_volume_block_of(whole, x->supervoxel);
    if (w < 0)
      return -1;
    const int32_t *d = part->layout->sv[x->supervoxel].dims;
    wrong += memcmp(x->values, whole->blocks[w].values, sizeof(float) * (size_t)d[0] * d[1] * d[2]) != 0;
    wrong += x->active != whole->blocks[w].active;
  }
  return wrong;
}

/* Ranks whose supervoxels (owner[i] == rank) do not fill a box of the grid of counts c. */
static int64_t parts_not_boxes(const int *owner, int n, const int c[3])
{
  int64_t wrong = 0;
  for (int r = 0; r < size; ++r) {
    int lo[3] = {1 << 30, 1 << 30, 1 << 30}, hi[3] = {-1, -1, -1}, count = 0;
    for (int i = 0; i < n; ++i)
      if (owner[i] == r) {
        const int g[3] = {i % c[0], (i / c[0]) % c[1], i / (c[0] * c[1])};
        for (int d = 0; d < 3; ++d) {
          lo[d] = g[d] < lo[d] ? g[d] : lo[d];
          hi[d] = g[d] > hi[d] ? g[d] : hi[d];
        }
        ++count;
      }
    wrong += count && (hi[0] - lo[0] + 1) * (hi[1] - lo[1] + 1) * (hi[2] - lo[2] + 1) != count;
  }
  return wrong;
}

static float max_difference(const float *a, const float *b, int64_t n)
{
  float m = 0;
  for (int64_t i = 0; i < n; ++i)
    m = fmaxf(m, fabsf(a[i] - b[i]));
  return m;
}

/* A bad camera on the last rank stops all of them with its message (naming that rank). */
static void bad_camera_stops_all(const sv_volume *v, const sv_transfer *tf, const sv_camera *cam,
                                 const sv_render_options *o, float *img, const char *what)
{
  int rank, size;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  sv_camera bad = *cam;
  if (rank == size - 1)
    bad.width = 0;
  const sv_status st = sv_par_render(MPI_COMM_WORLD, v, tf, &bad, o, SV_PAR_DIRECT_SEND, 0, img, NULL, NULL);
  char want[32];
  snprintf(want, sizeof want, "rank %d:", size - 1);
  CHECK(st != SV_OK && (size == 1 || strstr(sv_last_error(), want)), "%s, rank %d: %s (%s)", what, rank,
        sv_status_name(st), sv_last_error());
}

int main(int argc, char **argv)
{
  mpi_test_start(&argc, &argv);
  char dir[256], path[512];
  snprintf(dir, sizeof dir, "mpi_render_%d", size);
  snprintf(path, sizeof path, "%s/pieces.pvtu", dir);
  sv_gen_options go;
  sv_gen_options_init(&go);
  go.shape = SV_GEN_SHELL; /* a hole in the middle: inactive samples, empty supervoxels */
  go.cells = 6000;
  go.pieces = 5;
  go.overlap = 1;
  if (rank == 0) {
    mkdir(dir, 0755);
    REQUIRE_OK(sv_gen_write(&go, path, SV_VTU_APPENDED));
  }
  MPI_Barrier(MPI_COMM_WORLD);

  /* every rank: all pieces in one process (the reference), and its own pieces */
  sv_mesh *all = NULL, *mine = NULL;
  sv_dataset *ds = NULL;
  REQUIRE_OK(sv_dataset_open(path, NULL, &ds));
  REQUIRE_OK(sv_dataset_read(ds, 0, NULL, &all));
  sv_dataset_destroy(&ds);
  REQUIRE_OK(sv_par_read(MPI_COMM_WORLD, path, 0, NULL, &mine));
  double b[6], ball[6];
  REQUIRE_OK(sv_par_bounds(MPI_COMM_WORLD, mine, b));
  sv_mesh_bounds(all, ball);
  CHECK(!memcmp(b, ball, sizeof b), "bounds over ranks [%g %g] x ... against [%g %g] x ...", b[0], b[1], ball[0],
        ball[1]);
  sv_layout_options lo;
  sv_layout_options_init(&lo);
  const int counts[3] = {3, 3, 2};
  for (int d = 0; d < 3; ++d) {
    lo.counts[d] = counts[d];
    lo.resolution[d] = 25;
  }
  sv_layout *l = NULL;
  REQUIRE_OK(sv_layout_create(ball, &lo, &l));
  const sv_field f = {"smooth", -1, -1};
  sv_resample_map *map = NULL;
  sv_volume *ref = NULL, *spread = NULL, *replicated = NULL;
  REQUIRE_OK(sv_resample_first(all, l, NULL, 0, &f, &map, &ref));
  sv_resample_map_destroy(&map);
  sv_resample_map *spread_map = NULL;
  int *rr = malloc(sizeof(int) * (size_t)l->n), *kd = malloc(sizeof(int) * (size_t)l->n);
  REQUIRE_OK(sv_par_assign(l, size, SV_PAR_ROUND_ROBIN, rr));
  REQUIRE_OK(sv_par_assign(l, size, SV_PAR_KD, kd));
  REQUIRE_OK(sv_par_resample(MPI_COMM_WORLD, mine, 1, l, rr, &f, &spread_map, &spread, NULL));
  REQUIRE_OK(sv_par_resample(MPI_COMM_WORLD, all, 0, l, rr, &f, &map, &replicated, NULL));
  CHECK(map != NULL || replicated->nblocks == 0, "no map for the replicated mesh");

  /* another field (as another time step) through the maps: the same as resampling it anew */
  const sv_field f2 = {"blob", -1, -1};
  for (int distributed = 0; distributed < 2; ++distributed) {
    sv_volume *again = NULL, *anew = NULL;
    const sv_mesh *m = distributed ? mine : all;
    REQUIRE_OK(
        sv_par_resample_again(MPI_COMM_WORLD, distributed ? spread_map : map, m, distributed, l, rr, &f2, &again));
    REQUIRE_OK(sv_par_resample(MPI_COMM_WORLD, m, distributed, l, rr, &f2, NULL, &anew, NULL));
    CHECK(again->nblocks == anew->nblocks && blocks_differ(again, anew) == 0 && again->range[0] == anew->range[0] &&
              again->range[1] == anew->range[1],
          "rank %d, distributed %d: through the map, %d blocks (%lld differ) against %d", rank, distributed,
          again->nblocks, (long long)blocks_differ(again, anew), anew->nblocks);
    sv_volume_destroy(&again);
    sv_volume_destroy(&anew);
  }
  sv_resample_map_destroy(&map);

  /* ownership: every supervoxel on exactly one rank */
  int held = spread->nblocks, total = 0;
  MPI_Allreduce(&held, &total, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD);
  CHECK(total == l->n, "%d blocks over %d ranks for %d supervoxels", total, size, l->n);
  for (int k = 0; k < spread->nblocks; ++k)
    CHECK(rr[spread->blocks[k].supervoxel] == rank, "rank %d holds supervoxel %d", rank,
          spread->blocks[k].supervoxel);
  CHECK(blocks_differ(spread, ref) == 0, "rank %d: %lld blocks from its pieces differ from one process's", rank,
        (long long)blocks_differ(spread, ref));
  CHECK(blocks_differ(replicated, ref) == 0, "rank %d: %lld blocks from the whole mesh differ", rank,
        (long long)blocks_differ(replicated, ref));
  CHECK(spread->range[0] == ref->range[0] && spread->range[1] == ref->range[1] && spread->active == ref->active,
        "whole-volume range [%g, %g] (%lld active) against [%g, %g] (%lld)", spread->range[0], spread->range[1],
        (long long)spread->active, ref->range[0], ref->range[1], (long long)ref->active);

  /* central gradients across faces whose two sides are on different ranks: as in one process */
  REQUIRE_OK(sv_par_gradients_central(MPI_COMM_WORLD, spread, rr));
  REQUIRE_OK(sv_volume_gradients_central(ref));
  int64_t seams = 0;
  for (int k = 0; k < spread->nblocks; ++k) {
    const int w = sv_volume_block_of(ref, spread->blocks[k].supervoxel);
    const int32_t *d = l->sv[spread->blocks[k].supervoxel].dims;
    for (int64_t q = 0; q < 3 * (int64_t)d[0] * d[1] * d[2]; ++q) {
      const float a = spread->blocks[k].gradient[q], c = ref->blocks[w].gradient[q];
      seams += a != c && !(a != a && c != c);
    }
  }
  CHECK(seams == 0, "rank %d: %lld gradient components differ from one process's", rank, (long long)seams);
  /* vertex gradients through the pieces' overlap: the single-process ones up to the order of
   * the sums (each vertex's star is whole on the rank whose cells use it) */
  {
    const sv_array *fa = sv_mesh_find_array(all, "smooth", SV_POINT_DATA);
    double *vg_all = malloc(sizeof(double) * 3 * (size_t)all->npoints);
    double *vg_mine = malloc(sizeof(double) * 3 * (size_t)(mine->npoints + 1));
    REQUIRE_OK(sv_vertex_gradients(all, fa, -1, SV_GRADIENT_ATOMIC, NULL, vg_all));
    if (mine->ncells)
      REQUIRE_OK(sv_vertex_gradients(mine, sv_mesh_find_array(mine, "smooth", SV_POINT_DATA), -1, SV_GRADIENT_ATOMIC,
                                     NULL, vg_mine));
    sv_volume *vref = NULL, *vpar = NULL;
    sv_resample_map *rmap = NULL;
    REQUIRE_OK(sv_resample_first(all, l, NULL, 0, &f, &rmap, &vref));
    REQUIRE_OK(sv_volume_gradients_interpolated(vref, rmap, all, vg_all));
    REQUIRE_OK(sv_par_resample(MPI_COMM_WORLD, mine, 1, l, rr, &f, NULL, &vpar, NULL));
    REQUIRE_OK(sv_par_vertex_gradients(MPI_COMM_WORLD, spread_map, mine, 1, &f, vg_mine, vpar, rr));
    double worst, gmax;
    const int64_t nan_mismatch = gradient_error(vpar, vref, &worst, &gmax);
    CHECK(nan_mismatch == 0 && worst <= 1e-5 * gmax, "rank %d: vertex gradients %g off (largest %g), %lld NaN apart",
          rank, worst, gmax, (long long)nan_mismatch);
    sv_volume_destroy(&vref);
    sv_volume_destroy(&vpar);
    sv_resample_map_destroy(&rmap);
    free(vg_all);
    free(vg_mine);
  }
  sv_resample_map_destroy(&spread_map);
  REQUIRE_OK(sv_volume_build_trees(spread, 4, 0));
  REQUIRE_OK(sv_volume_build_trees(ref, 4, 0));
  /* the whole volume gathered at one rank (what the store writes): the single process's, with
   * gradients and trees */
  {
    sv_volume *whole = NULL;
    const int root = size - 1;
    REQUIRE_OK(sv_par_gather_volume(MPI_COMM_WORLD, spread, root, &whole));
    CHECK((rank == root) == (whole != NULL), "rank %d: a gathered volume %p", rank, (void *)whole);
    if (whole) {
      int64_t trees_wrong = 0, grads_wrong = 0;
      for (int k = 0; k < whole->nblocks; ++k) {
        const sv_block *a = &whole->blocks[k], *c = &ref->blocks[sv_volume_block_of(ref, a->supervoxel)];
        const int32_t *d = l->sv[a->supervoxel].dims;
        trees_wrong += !a->tree || a->tree->nnodes != c->tree->nnodes;
        for (int64_t q = 0; q < 3 * (int64_t)d[0] * d[1] * d[2]; ++q)
          grads_wrong += memcmp(&a->gradient[q], &c->gradient[q], sizeof(float)) != 0;
      }
      CHECK(whole->nblocks == l->n && blocks_differ(whole, ref) == 0 && trees_wrong == 0 && grads_wrong == 0,
            "gathered %d blocks of %d: %lld differ, %lld trees, %lld gradients wrong", whole->nblocks, l->n,
            (long long)blocks_differ(whole, ref), (long long)trees_wrong, (long long)grads_wrong);
      CHECK(whole->range[0] == ref->range[0] && whole->range[1] == ref->range[1] && whole->active == ref->active,
            "gathered range [%g, %g]", whole->range[0], whole->range[1]);
    }
    sv_volume_destroy(&whole);
  }
  const double cx[3] = {-1, 0, 1};
  const float rgb[9] = {0.23f, 0.30f, 0.75f, 0.87f, 0.87f, 0.87f, 0.71f, 0.02f, 0.15f};
  const double ox[3] = {-1, 0, 1};
  const float oa[3] = {0.1f, 0.6f, 0.9f};
  sv_transfer *tf = NULL;
  REQUIRE_OK(sv_transfer_create(cx, rgb, 3, ox, oa, 3, 0.1 * (b[1] - b[0]), ref->range[0], ref->range[1], &tf));
  sv_camera cam;
  sv_camera_fit(b, 35, 25, 30, 97, 61, &cam); /* odd sizes: 61 rows do not split evenly */
  const int64_t np = 4 * (int64_t)cam.width * cam.height;
  float *img = malloc(sizeof(float) * (size_t)np), *walk = malloc(sizeof(float) * (size_t)np),
        *subs = malloc(sizeof(float) * (size_t)np);
  sv_render_options o;
  sv_render_options_init(&o);
  if (rank == 0) {
    REQUIRE_OK(sv_render(ref, tf, &cam, &o, walk, NULL));
    o.subimages = 1;
    REQUIRE_OK(sv_render(ref, tf, &cam, &o, subs, NULL));
    o.subimages = 0;
  }
  for (int threads = 1; threads <= 2; ++threads) {
    omp_set_num_threads(threads);
    memset(img, 0xff, sizeof(float) * (size_t)np); /* NaN: every pixel must be written */
    sv_render_stats rs;
    sv_par_composite_stats cs;
    REQUIRE_OK(sv_par_render(MPI_COMM_WORLD, spread, tf, &cam, &o, SV_PAR_DIRECT_SEND, 0, img, &rs, &cs));
    if (rank == 0) {
      const float dw = max_difference(img, walk, np);
      CHECK(dw <= 1.0f / 255, "%d ranks x %d threads: %g from the single-process walk (at most 1/255)", size, threads,
            (double)dw);
      if (size > 1)
        CHECK(!memcmp(img, subs, sizeof(float) * (size_t)np), "%d ranks x %d threads: not the sub-image composite "
              "bit for bit (max %g)", size, threads, (double)max_difference(img, subs, np));
      else
        CHECK(!memcmp(img, walk, sizeof(float) * (size_t)np), "1 rank: not sv_render bit for bit");
      CHECK(rs.supervoxels_drawn + rs.supervoxels_transparent + rs.supervoxels_offscreen == l->n,
            "frame counts over ranks: %d + %d + %d supervoxels of %d", rs.supervoxels_drawn,
            rs.supervoxels_transparent, rs.supervoxels_offscreen, l->n);
    }
    if (size > 1 && spread->nblocks > 0 && rank > 0)
      CHECK(cs.bytes_sent > 0, "rank %d sent nothing", rank);
  }

  /* image-space refinement over ranks: every rank refines the whole image in lockstep, each
   * round's pixels composited everywhere, so every rank takes the same decisions, the same at 1
   * and 2 threads. Without early ray termination they are one process's decisions; with it a
   * fragment ends on its own transmittance, not the ray's (as direct send), which can tip a
   * decision near the tolerance: then within a few tolerances of one process's picture. */
  {
    sv_render_options ro = o;
    ro.image_tolerance = 0.01f;
    const int64_t npx = (int64_t)cam.width * cam.height;
    float *one = malloc(sizeof(float) * (size_t)np), *first = malloc(sizeof(float) * (size_t)np);
    for (int pass = 0; pass < 2; ++pass) {
      ro.termination = pass == 0 ? 0.0f : o.termination;
      sv_render_stats r1;
      memset(&r1, 0, sizeof r1);
      if (rank == 0)
        REQUIRE_OK(sv_render(ref, tf, &cam, &ro, one, &r1));
      for (int threads = 1; threads <= 2; ++threads) {
        omp_set_num_threads(threads);
        memset(img, 0xff, sizeof(float) * (size_t)np);
        sv_render_stats rs;
        sv_par_composite_stats cs;
        REQUIRE_OK(sv_par_render(MPI_COMM_WORLD, spread, tf, &cam, &ro, SV_PAR_DIRECT_SEND, 0, img, &rs, &cs));
        if (rank != 0)
          continue;
        const float d1 = max_difference(img, one, np);
        /* measured: 3e-7 without termination; 0 with it here (0.027 on a 320 x 200 view) */
        const float bound = pass == 0 ? 1e-5f : 3 * ro.image_tolerance + 2e-3f;
        CHECK(d1 <= bound, "refined (termination %g), %d ranks x %d threads: %g from one process's refined picture",
              (double)ro.termination, size, threads, (double)d1);
        CHECK(rs.pixels_cast < npx / 2 && rs.pixels_cast + rs.pixels_interpolated >= npx &&
                  (pass == 1 || size == 1 ||
                   (rs.pixels_cast == r1.pixels_cast && rs.pixels_interpolated == r1.pixels_interpolated)),
              "refined (termination %g), %d ranks: %lld cast, %lld interpolated of %lld (one process: %lld, %lld)",
              (double)ro.termination, size, (long long)rs.pixels_cast, (long long)rs.pixels_interpolated,
              (long long)npx, (long long)r1.pixels_cast, (long long)r1.pixels_interpolated);
        if (threads == 1)
          memcpy(first, img, sizeof(float) * (size_t)np);
        else
          CHECK(!memcmp(first, img, sizeof(float) * (size_t)np), "refined, %d ranks: 1 and 2 threads differ by %g",
                size, (double)max_difference(first, img, np));
      }
    }
    /* with sub-images, as on one rank, every pixel is cast */
    ro.subimages = 1;
    sv_render_stats rs;
    REQUIRE_OK(sv_par_render(MPI_COMM_WORLD, spread, tf, &cam, &ro, SV_PAR_DIRECT_SEND, 0, img, &rs, NULL));
    if (rank == 0)
      CHECK(rs.pixels_interpolated == 0 && max_difference(img, subs, np) == 0,
            "refined with sub-images, %d ranks: %lld interpolated, %g from every pixel cast", size,
            (long long)rs.pixels_interpolated, (double)max_difference(img, subs, np));
    ro.subimages = 0;
    bad_camera_stops_all(spread, tf, &cam, &ro, img, "refined"); /* refined too */
    sv_status st;
    /* refinement on some ranks only: an error everywhere, not ranks in different collectives */
    if (size > 1) {
      sv_render_options mixed = ro;
      mixed.image_tolerance = rank == 0 ? 0.01f : 0;
      st = sv_par_render(MPI_COMM_WORLD, spread, tf, &cam, &mixed, SV_PAR_DIRECT_SEND, 0, img, NULL, NULL);
      CHECK(st == SV_ERR_ARG && strstr(sv_last_error(), "disagree"), "rank %d, mixed refinement: %s (%s)", rank,
            sv_status_name(st), sv_last_error());
    }
    /* the refinement's options differing between refining ranks: an error, not a crash */
    if (size > 1) {
      sv_render_options coarse = ro;
      coarse.image_tolerance = rank == 0 ? 0.001f : 0.2f;
      st = sv_par_render(MPI_COMM_WORLD, spread, tf, &cam, &coarse, SV_PAR_DIRECT_SEND, 0, img, NULL, NULL);
      CHECK(st == SV_ERR_ARG && strstr(sv_last_error(), "disagree") && strstr(sv_last_error(), "rank 0:"),
            "rank %d, tolerances differing: %s (%s)", rank, sv_status_name(st), sv_last_error());
      /* another valid root on the last rank, or another compositing: an error, not a hang */
      for (int k = 0; k < 2; ++k) {
        const int r = k == 0 && rank == size - 1 ? 1 : 0;
        const sv_par_compositing how = k == 1 && rank == size - 1 ? SV_PAR_BINARY_SWAP : SV_PAR_DIRECT_SEND;
        st = sv_par_render(MPI_COMM_WORLD, spread, tf, &cam, &o, how, r, img, NULL, NULL);
        CHECK(st == SV_ERR_ARG && strstr(sv_last_error(), "disagree"), "rank %d, %s differing: %s (%s)", rank,
              k == 0 ? "roots" : "compositing", sv_status_name(st), sv_last_error());
      }
    }
    /* a root that is no rank, or no compositing: an error, not a picture nobody takes */
    const int roots[2] = {size, -1};
    for (int k = 0; k < 2; ++k) {
      st = sv_par_render(MPI_COMM_WORLD, spread, tf, &cam, &ro, SV_PAR_DIRECT_SEND, roots[k], img, NULL, NULL);
      CHECK(st == SV_ERR_ARG && strstr(sv_last_error(), "root"), "rank %d, root %d: %s (%s)", rank, roots[k],
            sv_status_name(st), sv_last_error());
    }
    st = sv_par_render(MPI_COMM_WORLD, spread, tf, &cam, &ro, (sv_par_compositing)7, 0, img, NULL, NULL);
    CHECK(st == SV_ERR_ARG && strstr(sv_last_error(), "compositing"), "rank %d, compositing 7: %s (%s)", rank,
          sv_status_name(st), sv_last_error());
    free(one);
    free(first);
  }

  /* load repartition on a skewed transfer function (only the top of the range visible): loads
   * as even as whole supervoxels allow, every supervoxel still on one rank, the same picture */
  {
    const double sx[3] = {ref->range[0], 0.7 * ref->range[1] + 0.3 * ref->range[0], ref->range[1]};
    const float sa[3] = {0, 0, 0.9f};
    sv_transfer *skew = NULL;
    REQUIRE_OK(sv_transfer_create(cx, rgb, 3, sx, sa, 3, 0.1 * (b[1] - b[0]), ref->range[0], ref->range[1], &skew));
    float *before = malloc(sizeof(float) * (size_t)np);
    REQUIRE_OK(sv_par_render(MPI_COMM_WORLD, spread, skew, &cam, &o, SV_PAR_DIRECT_SEND, 0, before, NULL, NULL));
    int64_t *cost = malloc(sizeof(int64_t) * (size_t)(spread->nblocks + 1));
    REQUIRE_OK(sv_render_block_costs(spread, skew, &cam, &o, cost));
    sv_par_balance_stats bs;
    REQUIRE_OK(sv_par_rebalance(MPI_COMM_WORLD, &spread, rr, cost, 0.05, NULL, &bs));
    free(cost);
    CHECK(bs.imbalance_after <= bs.imbalance_before, "imbalance %g -> %g", bs.imbalance_before, bs.imbalance_after);
    CHECK(size == 1 || bs.imbalance_before <= 0.05 || bs.moved > 0, "%d ranks, imbalance %g, nothing moved", size,
          bs.imbalance_before);
    held = spread->nblocks;
    MPI_Allreduce(&held, &total, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD);
    CHECK(total == l->n, "after repartition %d blocks for %d supervoxels", total, l->n);
    for (int k = 0; k < spread->nblocks; ++k)
      CHECK(rr[spread->blocks[k].supervoxel] == rank && spread->blocks[k].tree, "rank %d: supervoxel %d", rank,
            spread->blocks[k].supervoxel);
    CHECK(blocks_differ(spread, ref) == 0, "rank %d: moved blocks differ", rank);
    /* the loads the moves promised are the loads the blocks now give */
    cost = malloc(sizeof(int64_t) * (size_t)(spread->nblocks + 1));
    REQUIRE_OK(sv_render_block_costs(spread, skew, &cam, &o, cost));
    int64_t mine_load = 0, loads[2];
    for (int k = 0; k < spread->nblocks; ++k)
      mine_load += cost[k];
    MPI_Allreduce(&mine_load, &loads[0], 1, MPI_INT64_T, MPI_MAX, MPI_COMM_WORLD);
    MPI_Allreduce(&mine_load, &loads[1], 1, MPI_INT64_T, MPI_SUM, MPI_COMM_WORLD);
    const double measured = loads[1] ? (double)loads[0] * size / (double)loads[1] - 1 : 0;
    CHECK(fabs(measured - bs.imbalance_after) < 1e-9, "imbalance %g after, %g measured", bs.imbalance_after, measured);
    free(cost);
    REQUIRE_OK(sv_par_render(MPI_COMM_WORLD, spread, skew, &cam, &o, SV_PAR_DIRECT_SEND, 0, img, NULL, NULL));
    if (rank == 0) {
      CHECK(!memcmp(img, before, sizeof(float) * (size_t)np), "the picture changed with the repartition (max %g)",
            (double)max_difference(img, before, np));
      fprintf(stderr, "%d ranks: imbalance %.3f -> %.3f, %d supervoxels moved\n", size, bs.imbalance_before,
              bs.imbalance_after, bs.moved);
    }
    /* cutting heavy supervoxels when whole moves cannot balance: a fresh volume on the owners
     * the moves left; the cut halves hold the very samples, and the loads get closer still */
    int *cut_owner = malloc(sizeof(int) * (size_t)l->n);
    memcpy(cut_owner, rr, sizeof(int) * (size_t)l->n);
    sv_volume *cutv = NULL;
    REQUIRE_OK(sv_par_resample(MPI_COMM_WORLD, mine, 1, l, cut_owner, &f, NULL, &cutv, NULL));
    REQUIRE_OK(sv_volume_build_trees(cutv, 4, 0));
    cost = malloc(sizeof(int64_t) * (size_t)(cutv->nblocks + 1));
    REQUIRE_OK(sv_render_block_costs(cutv, skew, &cam, &o, cost));
    sv_layout *cl = NULL;
    int ncuts = 0;
    REQUIRE_OK(sv_par_split_heavy(MPI_COMM_WORLD, &cutv, &cut_owner, &cost, 0.05, 2 * size, skew, &cam, &o, &cl,
                                  &ncuts));
    sv_par_balance_stats cb;
    REQUIRE_OK(sv_par_rebalance(MPI_COMM_WORLD, &cutv, cut_owner, cost, 0.05, NULL, &cb));
    free(cost);
    CHECK((ncuts > 0) == (cl != NULL) && (cl == NULL || cutv->layout == cl), "%d cuts, layout %p", ncuts, (void *)cl);
    CHECK(size == 1 || bs.imbalance_after <= 0.05 || ncuts > 0, "%d ranks: imbalance %g left and nothing cut", size,
          bs.imbalance_after);
    CHECK(cb.imbalance_after <= bs.imbalance_after + 1e-9, "%d ranks: with cuts imbalance %g, with whole moves %g",
          size, cb.imbalance_after, bs.imbalance_after);
    const sv_layout *lc = cutv->layout;
    held = cutv->nblocks;
    MPI_Allreduce(&held, &total, 1, MPI_INT, MPI_SUM, MPI_COMM_WORLD);
    CHECK(total == lc->n && lc->n == l->n + ncuts, "after cuts %d blocks for %d supervoxels (%d cut)", total, lc->n,
          ncuts);
    int64_t cut_wrong = 0;
    for (int k = 0; k < cutv->nblocks; ++k) { /* each sample against the one-process sample at its lattice place */
      const sv_supervoxel *s = &lc->sv[cutv->blocks[k].supervoxel];
      CHECK(cut_owner[s->id] == rank && cutv->blocks[k].tree, "rank %d: cut supervoxel %d", rank, s->id);
      for (int32_t z = 0; z < s->dims[2]; ++z)
        for (int32_t y = 0; y < s->dims[1]; ++y)
          for (int32_t x = 0; x < s->dims[0]; ++x) {
            const int64_t g[3] = {s->offset[0] + x, s->offset[1] + y, s->offset[2] + z};
            int w = -1;
            for (int i = 0; i < l->n && w < 0; ++i) {
              const sv_supervoxel *t = &l->sv[i];
              int in = 1;
              for (int d = 0; d < 3; ++d)
                in = in && g[d] >= t->offset[d] && g[d] < t->offset[d] + t->dims[d];
              w = in ? i : -1;
            }
            const sv_supervoxel *t = &l->sv[w];
            const float a = cutv->blocks[k].values[x + (int64_t)s->dims[0] * (y + (int64_t)s->dims[1] * z)];
            const float c = ref->blocks[sv_volume_block_of(ref, w)]
                                .values[(g[0] - t->offset[0]) +
                                        t->dims[0] * ((g[1] - t->offset[1]) + t->dims[1] * (g[2] - t->offset[2]))];
            cut_wrong += memcmp(&a, &c, sizeof a) != 0;
          }
    }
    CHECK(cut_wrong == 0, "rank %d: %lld samples of cut supervoxels differ from one process's", rank,
          (long long)cut_wrong);
    /* the halves were costed as the final volume's blocks are: the promised balance is the real one */
    cost = malloc(sizeof(int64_t) * (size_t)(cutv->nblocks + 1));
    REQUIRE_OK(sv_render_block_costs(cutv, skew, &cam, &o, cost));
    int64_t cut_load = 0, cut_loads[2];
    for (int k = 0; k < cutv->nblocks; ++k)
      cut_load += cost[k];
    free(cost);
    MPI_Allreduce(&cut_load, &cut_loads[0], 1, MPI_INT64_T, MPI_MAX, MPI_COMM_WORLD);
    MPI_Allreduce(&cut_load, &cut_loads[1], 1, MPI_INT64_T, MPI_SUM, MPI_COMM_WORLD);
    const double cut_measured = cut_loads[1] ? (double)cut_loads[0] * size / (double)cut_loads[1] - 1 : 0;
    CHECK(fabs(cut_measured - cb.imbalance_after) < 1e-9, "with cuts: imbalance %g promised, %g measured",
          cb.imbalance_after, cut_measured);
    REQUIRE_OK(sv_par_render(MPI_COMM_WORLD, cutv, skew, &cam, &o, SV_PAR_DIRECT_SEND, 0, img, NULL, NULL));
    if (rank == 0) {
      const float dc = max_difference(img, before, np);
      CHECK(dc <= 1e-5f, "%d cuts changed the picture by %g", ncuts, (double)dc);
      fprintf(stderr, "%d ranks: with %d cuts, imbalance %.3f -> %.3f\n", size, ncuts, cb.imbalance_before,
              cb.imbalance_after);
    }
    sv_volume_destroy(&cutv);
    sv_layout_destroy(&cl);
    free(cut_owner);
    free(before);
    sv_transfer_destroy(&skew);
  }

  /* k-d boxes per rank and binary swap: every box of supervoxels on one rank, the same samples,
   * the picture within 1/255 */
  const int64_t boxes_wrong = parts_not_boxes(kd, l->n, counts);
  CHECK(boxes_wrong == 0, "%d ranks: %lld k-d parts are not boxes", size, (long long)boxes_wrong);
  sv_volume *boxed = NULL;
  REQUIRE_OK(sv_par_resample(MPI_COMM_WORLD, mine, 1, l, kd, &f, NULL, &boxed, NULL));
  CHECK(blocks_differ(boxed, ref) == 0, "rank %d: k-d blocks differ from one process's", rank);
  REQUIRE_OK(sv_volume_build_trees(boxed, 4, 0));
  for (int threads = 1; threads <= 2; ++threads) {
    omp_set_num_threads(threads);
    memset(img, 0xff, sizeof(float) * (size_t)np);
    sv_par_composite_stats cs;
    REQUIRE_OK(sv_par_render(MPI_COMM_WORLD, boxed, tf, &cam, &o, SV_PAR_BINARY_SWAP, 0, img, NULL, &cs));
    if (rank == 0) {
      const float dw = max_difference(img, walk, np);
      CHECK(dw <= 1.0f / 255, "binary swap, %d ranks x %d threads: %g from the single-process walk", size, threads,
            (double)dw);
    }
    CHECK(size == 1 || cs.bytes_sent > 0, "binary swap: rank %d sent nothing", rank);
  }
  /* binary swap over ranks whose supervoxels are not boxes would be a wrong picture: an error */
  if (parts_not_boxes(rr, l->n, counts) > 0) {
    const sv_status bs = sv_par_render(MPI_COMM_WORLD, spread, tf, &cam, &o, SV_PAR_BINARY_SWAP, 0, img, NULL, NULL);
    CHECK(bs == SV_ERR_ARG && strstr(sv_last_error(), "box"), "binary swap over round-robin owners: %s (%s)",
          sv_status_name(bs), sv_last_error());
  }
  sv_volume_destroy(&boxed);

  bad_camera_stops_all(spread, tf, &cam, &o, img, "every pixel");

  free(rr);
  free(kd);
  free(img);
  free(walk);
  free(subs);
  sv_transfer_destroy(&tf);
  sv_volume_destroy(&ref);
  sv_volume_destroy(&spread);
  sv_volume_destroy(&replicated);
  sv_layout_destroy(&l);
  sv_mesh_destroy(&all);
  sv_mesh_destroy(&mine);
  return mpi_test_end();
}
