/* What the MPI files share. */
#pragma once

#include "supervox/par.h"

/* MPI_Op "the first value that is not NaN, in rank order" (non-commutative: MPI applies it to
 * the ranks in order), for merging partial blocks: each sample from the lowest rank that has
 * it, which is the first cell by index in the single-process read of the same pieces. Free it
 * with MPI_Op_free. */
sv_status par_first_known_op(MPI_Op *op);

/* The caller's communicator duplicated for supervox's own messages, with this rank and the
 * rank count: every collective here starts with it and frees comm at the end. */
sv_status par_dup(MPI_Comm user_comm, MPI_Comm *comm, int *rank, int *size);

/* A mesh as one malloc'ed run of bytes for a message, and back (checked against its counts and
 * validated; name goes into messages). */
sv_status par_mesh_pack(const sv_mesh *m, void **bytes, size_t *size);
sv_status par_mesh_unpack(const void *bytes, size_t size, const char *name, sv_mesh **out);
