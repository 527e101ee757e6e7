/* supervox's own communicator (src/par/par_comm.c): one per user communicator, made on the
 * first call and found again on later ones, freed with the user's; MPI errors inside library
 * calls come back as SV_ERR_MPI with MPI's message instead of aborting, and never reach the
 * user's error handler. */
#include "par/par_impl.h"

#include "test_mpi_util.h"

#include <string.h>

static int user_handler_calls = 0;

static void count_errors(MPI_Comm *comm, int *code, ...)
{
  (void)comm, (void)code;
  ++user_handler_calls;
}

static int same_handler(MPI_Comm c, MPI_Errhandler want)
{
  MPI_Errhandler eh;
  MPI_Comm_get_errhandler(c, &eh);
  const int same = eh == want;
  MPI_Errhandler_free(&eh);
  return same;
}

static void once_per_communicator(void)
{
  MPI_Comm user, copy;
  MPI_Comm_dup(MPI_COMM_WORLD, &user);
  const int live = par_comm_live();
  MPI_Comm a, b, c;
  REQUIRE_OK(par_comm_get(user, &a));
  REQUIRE_OK(par_comm_get(user, &b));
  CHECK(a == b && a != user, "two calls on one communicator give one inner communicator");
  CHECK(par_comm_live() == live + 1, "%d inner communicators alive, want %d", par_comm_live(), live + 1);
  int cmp = -1;
  MPI_Comm_compare(a, user, &cmp);
  CHECK(cmp == MPI_CONGRUENT, "the inner communicator is a duplicate (compare gives %d)", cmp);
  REQUIRE_OK(par_comm_get(a, &c));
  CHECK(c == a && par_comm_live() == live + 1, "the inner communicator passed back finds itself");
  CHECK(same_handler(a, MPI_ERRORS_RETURN), "the inner communicator returns errors");
  CHECK(same_handler(user, MPI_ERRORS_ARE_FATAL), "the user's error handler is left as it was");

  /* library calls on it make no more */
  double b6[6];
  sv_mesh *m = NULL;
  REQUIRE_OK(sv_mesh_create(&m));
  CHECK(sv_par_agree(user, SV_OK) == SV_OK && sv_par_bounds(user, m, b6) == SV_OK && sv_par_agree(a, SV_OK) == SV_OK,
        "calls on the user's and the inner communicator: %s", sv_last_error());
  CHECK(par_comm_live() == live + 1, "%d inner communicators alive after library calls, want %d", par_comm_live(),
        live + 1);
  sv_mesh_destroy(&m);

  /* a copy of the user's communicator does not inherit the attribute: its own inner one */
  MPI_Comm_dup(user, &copy);
  MPI_Comm d;
  REQUIRE_OK(par_comm_get(copy, &d));
  CHECK(d != a && par_comm_live() == live + 2, "a copy gets its own inner communicator");
  MPI_Comm_free(&user);
  CHECK(par_comm_live() == live + 1, "freeing the user's communicator frees its inner one (%d alive, want %d)",
        par_comm_live(), live + 1);
  MPI_Comm_free(&copy);
  CHECK(par_comm_live() == live, "%d alive, want %d", par_comm_live(), live);

  MPI_Comm w1, w2;
  REQUIRE_OK(par_comm_get(MPI_COMM_WORLD, &w1));
  REQUIRE_OK(par_comm_get(MPI_COMM_WORLD, &w2));
  CHECK(w1 == w2 && w1 != MPI_COMM_WORLD, "MPI_COMM_WORLD has one inner communicator (freed at MPI_Finalize)");
  CHECK(par_comm_get(MPI_COMM_NULL, &w1) == SV_ERR_ARG && w1 == MPI_COMM_NULL, "MPI_COMM_NULL: %s", sv_last_error());
}

/* A collective whose root no rank is: every rank's MPI_Gatherv fails on its own (MPI checks the
 * root before any message), so the error is deterministic and nothing waits. */
static void check_bad_root(MPI_Comm comm, const char *name)
{
  float out[4 * 3 * 2];
  char want[MPI_MAX_ERROR_STRING];
  int len = 0;
  MPI_Error_string(MPI_ERR_ROOT, want, &len);
  const sv_status st = sv_par_composite(comm, NULL, 0, 3, 2, size + 1, out, NULL);
  const char *msg = sv_last_error();
  CHECK(st == SV_ERR_MPI && strstr(msg, "MPI_Gatherv") && strstr(msg, want),
        "%s, root %d of %d ranks: %s, '%s' (want SV_ERR_MPI naming MPI_Gatherv and '%s')", name, size + 1, size,
        sv_status_name(st), msg, want);
  /* the communicator still works: every rank returned */
  CHECK(sv_par_agree(comm, SV_OK) == SV_OK, "%s after the error: %s", name, sv_last_error());
  float img[4 * 3 * 2];
  CHECK(sv_par_composite(comm, NULL, 0, 3, 2, 0, img, NULL) == SV_OK, "%s, root 0: %s", name, sv_last_error());
}

static void errors_return(void)
{
  /* MPI_COMM_WORLD's handler is MPI_ERRORS_ARE_FATAL: the error would have aborted the job */
  check_bad_root(MPI_COMM_WORLD, "MPI_COMM_WORLD");
  /* a user's handler is not the library's: it hears nothing of supervox's failures */
  MPI_Comm user;
  MPI_Errhandler eh;
  MPI_Comm_dup(MPI_COMM_WORLD, &user);
  MPI_Comm_create_errhandler(count_errors, &eh);
  MPI_Comm_set_errhandler(user, eh);
  check_bad_root(user, "a communicator with the user's handler");
  CHECK(user_handler_calls == 0, "the user's error handler was called %d times", user_handler_calls);
  MPI_Errhandler_free(&eh);
  MPI_Comm_free(&user);
}

int main(int argc, char **argv)
{
  mpi_test_start(&argc, &argv);
  once_per_communicator();
  errors_return();
  return mpi_test_end();
}
