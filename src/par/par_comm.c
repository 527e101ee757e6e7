/* supervox's own communicator: one per user communicator, cached on it (as PETSc caches its
 * inner communicator).
 *
 * The first call on a user communicator duplicates it; the duplicate returns errors
 * (MPI_ERRORS_RETURN) instead of aborting, so that the library's checks of MPI's return codes
 * turn failures into SV_ERR_MPI with MPI's message. It is kept as an attribute of the user's
 * communicator and freed by the attribute's delete callback when the user frees theirs; the
 * inner communicator carries an attribute too (a link back), so that passing it in again finds
 * itself. MPI_Comm_dup of a user communicator does not copy the attributes: the copy gets its
 * own inner communicator on first use. MPI_COMM_WORLD and MPI_COMM_SELF are never freed by the
 * user: a callback on MPI_COMM_SELF, run at the start of MPI_Finalize, frees their inner
 * communicators while MPI still works.
 *
 * Threads: the keyvals are created on the first call and the cache is not locked; supervox's
 * MPI calls are made by one thread at a time (the master thread, MPI_THREAD_FUNNELED).
 */
#include "par/par_impl.h"

#include <stdarg.h>
#include <stdio.h>

/* An MPI_Comm kept in an attribute's void * (an int in MPICH, a pointer in Open MPI). */
typedef union comm_word {
  MPI_Comm comm;
  void *ptr;
} comm_word;
_Static_assert(sizeof(MPI_Comm) <= sizeof(void *), "an MPI_Comm fits in an attribute value");

static int inner_keyval = MPI_KEYVAL_INVALID;  /* on a user communicator: its inner communicator */
static int outer_keyval = MPI_KEYVAL_INVALID;  /* on an inner communicator: the user's it serves */
static int finalize_keyval = MPI_KEYVAL_INVALID; /* on MPI_COMM_SELF: cleans up at MPI_Finalize */
static int live = 0;                           /* inner communicators not yet freed */

sv_status par_mpi_check(int rc, const char *fmt, ...)
{
  if (rc == MPI_SUCCESS)
    return SV_OK;
  char what[512], why[MPI_MAX_ERROR_STRING] = "";
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(what, sizeof what, fmt, ap);
  va_end(ap);
  int len = 0;
  if (MPI_Error_string(rc, why, &len) != MPI_SUCCESS)
    snprintf(why, sizeof why, "MPI error code %d", rc);
  return sv_error(SV_ERR_MPI, "%s: %s", what, why);
}

static void *word_of(MPI_Comm c)
{
  comm_word w = {.ptr = NULL};
  w.comm = c;
  return w.ptr;
}

static MPI_Comm comm_of(void *p)
{
  comm_word w = {.ptr = p};
  return w.comm;
}

/* The user's communicator is being freed (or MPI finalized): free its inner one. */
static int delete_inner(MPI_Comm user, int keyval, void *value, void *extra)
{
  (void)user, (void)keyval, (void)extra;
  MPI_Comm inner = comm_of(value);
  --live;
  return MPI_Comm_free(&inner);
}

/* Start of MPI_Finalize, deleting MPI_COMM_SELF's attributes (its inner communicator's too, if
 * any): MPI_COMM_WORLD's inner communicator goes now, then the keyvals (MPI frees a keyval once
 * no attribute uses it). */
static int delete_at_finalize(MPI_Comm self, int keyval, void *value, void *extra)
{
  (void)self, (void)value, (void)extra;
  void *inner = NULL;
  int found = 0, err = MPI_Comm_get_attr(MPI_COMM_WORLD, inner_keyval, &inner, &found);
  if (err == MPI_SUCCESS && found) /* deleting an attribute that is not there is an error */
    err = MPI_Comm_delete_attr(MPI_COMM_WORLD, inner_keyval);
  MPI_Comm_free_keyval(&inner_keyval);
  MPI_Comm_free_keyval(&outer_keyval);
  MPI_Comm_free_keyval(&keyval);
  finalize_keyval = MPI_KEYVAL_INVALID;
  return err;
}

static sv_status create_keyvals(void)
{
  int err = MPI_Comm_create_keyval(MPI_COMM_NULL_COPY_FN, delete_inner, &inner_keyval, NULL);
  if (err == MPI_SUCCESS)
    err = MPI_Comm_create_keyval(MPI_COMM_NULL_COPY_FN, MPI_COMM_NULL_DELETE_FN, &outer_keyval, NULL);
  if (err == MPI_SUCCESS)
    err = MPI_Comm_create_keyval(MPI_COMM_NULL_COPY_FN, delete_at_finalize, &finalize_keyval, NULL);
  if (err == MPI_SUCCESS)
    err = MPI_Comm_set_attr(MPI_COMM_SELF, finalize_keyval, NULL);
  return par_mpi_check(err, "creating supervox's communicator keyvals");
}

sv_status par_comm_get(MPI_Comm user, MPI_Comm *inner)
{
  *inner = MPI_COMM_NULL;
  int started = 0, ended = 0;
  MPI_Initialized(&started);
  MPI_Finalized(&ended);
  SV_CHECK(started && !ended, SV_ERR_MPI, "MPI is %s", started ? "finalized" : "not initialized");
  SV_CHECK(user != MPI_COMM_NULL, SV_ERR_ARG, "the communicator is MPI_COMM_NULL");
  if (finalize_keyval == MPI_KEYVAL_INVALID)
    SV_CALL(create_keyvals());
  void *value = NULL;
  int found = 0;
  PAR_MPI(MPI_Comm_get_attr(user, outer_keyval, &value, &found), "reading supervox's communicator attribute");
  if (found) { /* an inner communicator passed back in */
    *inner = user;
    return SV_OK;
  }
  PAR_MPI(MPI_Comm_get_attr(user, inner_keyval, &value, &found), "reading supervox's communicator attribute");
  if (found) {
    *inner = comm_of(value);
    return SV_OK;
  }
  MPI_Comm c;
  PAR_MPI(MPI_Comm_dup(user, &c), "MPI_Comm_dup of the caller's communicator");
  int err = MPI_Comm_set_errhandler(c, MPI_ERRORS_RETURN);
  if (err == MPI_SUCCESS)
    err = MPI_Comm_set_attr(c, outer_keyval, word_of(user));
  if (err == MPI_SUCCESS)
    err = MPI_Comm_set_attr(user, inner_keyval, word_of(c));
  if (err != MPI_SUCCESS) {
    MPI_Comm_free(&c);
    return par_mpi_check(err, "caching supervox's communicator");
  }
  (void)MPI_Comm_set_name(c, "supervox"); /* for debuggers; nothing depends on it */
  ++live;
  *inner = c;
  return SV_OK;
}

sv_status par_comm(MPI_Comm user, MPI_Comm *comm, int *rank, int *size)
{
  SV_CALL(par_comm_get(user, comm));
  PAR_MPI(MPI_Comm_rank(*comm, rank), "MPI_Comm_rank");
  PAR_MPI(MPI_Comm_size(*comm, size), "MPI_Comm_size");
  return SV_OK;
}

int par_comm_live(void) { return live; }

sv_status sv_par_comm(MPI_Comm comm, MPI_Comm *inner) { return par_comm_get(comm, inner); }
