/* The command's MPI: started only when a launcher (mpirun, mpiexec, srun) started the process,
 * so a plain run pays nothing for it (an Open MPI singleton start takes 0.4 s here). */
#pragma once

#include <mpi.h>

typedef struct cli_mpi {
  int active;    /* MPI is initialized: comm is valid */
  int rank, size;
  MPI_Comm comm; /* MPI_COMM_WORLD: the job's ranks */
} cli_mpi;

/* Initializes MPI when launched by an MPI launcher; else rank 0 of 1, inactive. */
void cli_mpi_start(int *argc, char ***argv);
/* The state cli_mpi_start left. */
const cli_mpi *cli_mpi_get(void);
/* Finalizes MPI when it was started. */
void cli_mpi_stop(void);
