/* The C side of the Fortran module (src/fortran/supervox_insitu.f90): a communicator handle as
 * Fortran holds it. */
#include "supervox/insitu.h"

#include <mpi.h>

sv_status sv_insitu_init_fortran(int comm, const char *control, const char *output_dir, sv_insitu **out)
{
  int inited = 0;
  MPI_Initialized(&inited);
  return sv_insitu_init_in(inited ? MPI_Comm_f2c((MPI_Fint)comm) : MPI_COMM_NULL, control, output_dir, out);
}
