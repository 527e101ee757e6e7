/* Each MPI rank reads its own pieces of a .pvtu with GeoFEM-style overlap: owned cells add up
 * to the whole on any rank count, overlap cells are flagged, and a failure on one rank reaches
 * every rank with that rank's message instead of a hang. Run under mpiexec at 1..4 ranks. */
#include "supervox/gen.h"
#include "supervox/log.h"
#include "supervox/par.h"

#include "test_mpi_util.h"

#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

int main(int argc, char **argv)
{
  mpi_test_start(&argc, &argv);
  sv_log_set_rank(rank, 0);
  char dir[256], path[512];
  snprintf(dir, sizeof dir, "mpi_read_%d", size);
  snprintf(path, sizeof path, "%s/pieces.pvtu", dir);
  sv_gen_options o;
  sv_gen_options_init(&o);
  o.shape = SV_GEN_FAULT;
  o.cells = 6000;
  o.pieces = 5;
  o.overlap = 1;
  if (rank == 0) {
    mkdir(dir, 0755);
    REQUIRE_OK(sv_gen_write(&o, path, SV_VTU_ZLIB));
  }
  MPI_Barrier(MPI_COMM_WORLD);

  sv_mesh *whole = NULL, *mine = NULL;
  REQUIRE_OK(sv_gen_mesh(&o, 0.0, &whole)); /* every rank: the reference, in global point order */
  REQUIRE_OK(sv_par_read(MPI_COMM_WORLD, path, 0, NULL, &mine));
  const uint8_t *g = sv_mesh_cell_ghosts(mine);
  long long owned = 0, ghosts = 0;
  for (int64_t c = 0; c < mine->ncells; ++c) {
    if (g && (g[c] & SV_GHOST_DUPLICATE_CELL))
      ghosts++;
    else
      owned++;
  }
  long long total = 0, total_ghosts = 0;
  MPI_Allreduce(&owned, &total, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  MPI_Allreduce(&ghosts, &total_ghosts, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
  CHECK(total == whole->ncells, "%d ranks: owned cells add up to %lld, the whole has %lld", size, total,
        (long long)whole->ncells);
  /* One rank reads every piece: the overlap is dropped; more ranks keep theirs. */
  if (size == 1)
    CHECK(total_ghosts == 0, "1 rank: %lld overlap cells left after merging all pieces", total_ghosts);
  else
    CHECK(total_ghosts > 0, "%d ranks: no overlap cells at all", size);
  CHECK(mine->npieces == 5, "rank %d: npieces %d", rank, mine->npieces);
  /* Global ids map the rank's points onto the whole: same coordinates. */
  int64_t wrong = 0;
  for (int64_t i = 0; mine->ncells && i < mine->npoints; ++i) {
    int64_t gid = mine->global_point_ids[i];
    wrong += memcmp(&mine->points[3 * i], &whole->points[3 * gid], 3 * sizeof(double)) != 0;
  }
  CHECK(wrong == 0, "rank %d: %lld points differ from their global point", rank, (long long)wrong);

  /* One rank fails: every rank learns it, with that rank's message. */
  sv_status local = rank == size - 1 ? sv_error(SV_ERR_FORMAT, "piece.vtu: broken on purpose") : SV_OK;
  sv_status agreed = sv_par_agree(MPI_COMM_WORLD, local);
  char want[64];
  snprintf(want, sizeof want, "rank %d: piece.vtu", size - 1);
  CHECK(agreed == SV_ERR_FORMAT && strstr(sv_last_error(), want), "rank %d: agreed %s: %s", rank,
        sv_status_name(agreed), sv_last_error());
  sv_mesh *none = NULL;
  sv_status st = sv_par_read(MPI_COMM_WORLD, rank == 0 ? "does_not_exist.pvtu" : path, 0, NULL, &none);
  CHECK(st == SV_ERR_IO && strstr(sv_last_error(), "rank 0: does_not_exist.pvtu"), "rank %d: %s", rank,
        sv_last_error());
  CHECK(none == NULL, "a mesh came back from a failed read");
  sv_mesh_destroy(&mine);
  sv_mesh_destroy(&whole);
  return mpi_test_end();
}
