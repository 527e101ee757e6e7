/* Reading with MPI: each rank its own pieces; failures agreed on by all ranks. */
#include "par/par_impl.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

sv_status sv_par_agree(MPI_Comm user_comm, sv_status local)
{
  MPI_Comm comm;
  int rank, size;
  SV_CALL(par_comm(user_comm, &comm, &rank, &size));
  int mine = local == SV_OK ? INT32_MAX : rank, first = INT32_MAX;
  PAR_MPI(MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, comm), "MPI_Allreduce while agreeing on a status");
  if (first == INT32_MAX)
    return SV_OK;
  struct {
    int code;
    char message[1024];
  } msg;
  if (rank == first) {
    msg.code = (int)local;
    char prefix[32];
    snprintf(prefix, sizeof prefix, "rank %d: ", rank);
    const char *m = sv_last_error(); /* agreed on before (nested stages): said once */
    snprintf(msg.message, sizeof msg.message, "%s%s", strncmp(m, prefix, strlen(prefix)) ? prefix : "", m);
  }
  PAR_MPI(MPI_Bcast(&msg, (int)sizeof msg, MPI_BYTE, first, comm), "MPI_Bcast while agreeing on a status");
  msg.message[sizeof msg.message - 1] = '\0';
  return sv_error((sv_status)msg.code, "%s", msg.message);
}

sv_status sv_par_read(MPI_Comm user_comm, const char *path, int step, const sv_read_options *o, sv_mesh **out)
{
  *out = NULL;
  MPI_Comm comm;
  int rank, size;
  SV_CALL(par_comm(user_comm, &comm, &rank, &size));
  sv_dataset *ds = NULL;
  sv_mesh *m = NULL;
  sv_status st = sv_dataset_open(path, o, &ds);
  if (st == SV_OK) {
    int first, count;
    sv_pieces_of_rank(sv_dataset_pieces(ds, step), rank, size, &first, &count);
    if (count > 0) {
      int *mine = malloc(sizeof(int) * (size_t)count);
      if (!mine) {
        st = sv_error(SV_ERR_NOMEM, "out of memory for a piece list");
      } else {
        for (int i = 0; i < count; ++i)
          mine[i] = first + i;
        sv_read_options ro;
        if (o)
          ro = *o;
        else
          sv_read_options_init(&ro);
        ro.pieces = mine;
        ro.npieces = count;
        st = sv_dataset_read(ds, step, &ro, &m);
        free(mine);
      }
    } else {
      st = sv_mesh_create(&m);
      if (st == SV_OK) {
        m->npieces = sv_dataset_pieces(ds, step);
        m->piece = -1;
      }
    }
  }
  sv_dataset_destroy(&ds);
  st = sv_par_agree(comm, st);
  if (st != SV_OK) {
    sv_mesh_destroy(&m);
    return st;
  }
  *out = m;
  return SV_OK;
}
