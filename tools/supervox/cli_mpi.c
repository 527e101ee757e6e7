/* MPI for the command line: see cli_mpi.h. */
#include "cli_mpi.h"

#include <stdlib.h>

static cli_mpi state = {0, 0, 1, MPI_COMM_NULL};

/* Open MPI, PMIx (Open MPI 4, Slurm) and MPICH's Hydra say so in the environment. */
static int launched(void)
{
  static const char *vars[] = {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE"};
  for (size_t i = 0; i < sizeof vars / sizeof vars[0]; ++i)
    if (getenv(vars[i]))
      return 1;
  return 0;
}

void cli_mpi_start(int *argc, char ***argv)
{
  if (!launched())
    return;
  int provided;
  if (MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS)
    return;
  state.active = 1;
  state.comm = MPI_COMM_WORLD;
  MPI_Comm_rank(state.comm, &state.rank);
  MPI_Comm_size(state.comm, &state.size);
}

const cli_mpi *cli_mpi_get(void)
{
  return &state;
}

void cli_mpi_stop(void)
{
  if (state.active)
    MPI_Finalize();
  state.active = 0;
}
