/* supervox in situ: a simulation renders while it runs, as GeoFEM's subsystem did beside its
 * solver, with nothing written to disk but the pictures it asks for.
 *
 *   sv_insitu *vis;
 *   sv_insitu_init(comm, "vis.json", &vis);                    // collective: reads the control file
 *   sv_insitu_mesh(vis, np, xyz, nc, offsets, conn, types, ghosts, gids, 0);  // this rank's part
 *   for (step = 0; ...; ++step) {
 *     solve(...);
 *     sv_insitu_field(vis, "T", temperature, 1, SV_POINT_DATA);  // the values as they lie
 *     sv_insitu_execute(vis, step, time);                     // collective: images every N steps
 *   }
 *   sv_insitu_finalize(&vis);
 *
 * The control file is the batch control file's (docs/control.md): "defaults" and "datasets",
 * each dataset's and image's keys the long options of `supervox render`. A dataset names no
 * file (the simulation is the input); it says which field, on what lattice, and, with "every",
 * every how many steps its images are made. An image's "output" names files per step:
 * out/T.png is out/T_t0010.png at step 10 (.png, .tif, .jpg: the colour over the background;
 * .exr: premultiplied RGBA), relative to the control file's folder; out/T.vdb writes the
 * step's volume as an OpenVDB grid. "store" keeps each step's volume in a volume store. docs/insitu.md lists what in situ takes.
 *
 * Memory: the caller's points, cells, ghost flags, global ids and field values are used where
 * they lie, never copied, when they are laid out as supervox keeps them (points 3 doubles each,
 * offsets and connectivity int64 from 0, types and ghost flags one byte, values double); from 1
 * (Fortran numbering) the offsets and connectivity are copied once, as from 0. The mesh's arrays
 * must stay valid and unchanged (or changed only as the simulation moves its mesh) until the
 * mesh is given again or finalize; a step's fields are those given since the previous execute,
 * and their arrays must stay valid until the next step's first sv_insitu_field (which forgets
 * them) or finalize. The cells are mapped onto the lattice at the first execute; later steps
 * gather through the map while the points, cells and ghost flags hash the same (a changed mesh,
 * given again or changed in place, is mapped anew).
 *
 * Over ranks: each rank gives its own part of the mesh, the cells it shares with other ranks'
 * parts flagged SV_GHOST_DUPLICATE_CELL in ghosts (a layer of overlap, as GeoFEM's partitions
 * have), with global point ids when points are shared. Collective calls must be made by every
 * rank of comm, in the same order; a failure on any rank is returned on every rank (the lowest
 * failing rank's message). The calls that are not collective (mesh, field) return their failure
 * and keep the first one for the next execute, which returns it on every rank: a rank whose part
 * was refused never leaves the others waiting. Nothing here aborts or exits: every failure
 * returns its code, and sv_last_error() says what happened, so the solver decides what to do.
 */
#pragma once

#include "supervox/mesh.h"
#include "supervox/status.h"

#include <mpi.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct sv_insitu sv_insitu;

/* Collective over comm (MPI_COMM_NULL, or MPI not initialized: alone). Reads and checks the
 * control file (every option, preset files, every output's format and folder) on every rank; the caller's comm is
 * duplicated (sv_par_comm) and must stay valid until finalize. */
SV_API sv_status sv_insitu_init(MPI_Comm comm, const char *control, sv_insitu **out);
/* The same with the outputs' relative names taken in output_dir (NULL: the control file's
 * folder), as a run's -o DIR puts them. */
SV_API sv_status sv_insitu_init_in(MPI_Comm comm, const char *control, const char *output_dir, sv_insitu **out);
/* sv_insitu_init_in with the communicator as Fortran holds it (an integer handle), for the
 * Fortran module (use supervox_insitu). */
SV_API sv_status sv_insitu_init_fortran(int comm, const char *control, const char *output_dir, sv_insitu **out);
/* sv_insitu_mesh and sv_insitu_field with the sizes of the Fortran arrays checked against the
 * counts (points(dim, npoints) with dim 3, ncells + 1 offsets, ...) and bit i of not_contiguous
 * set for an argument (in the order given) that is not contiguous: refused, as supervox keeps
 * the address. For the Fortran module. */
SV_API sv_status sv_insitu_mesh_fortran(sv_insitu *ctx, int64_t dim, int64_t npoints, const double *points,
                                        int64_t noffsets, const int64_t *offsets, int64_t nconn,
                                        const int64_t *connectivity, int64_t ncells, const uint8_t *types,
                                        int64_t nghosts, const uint8_t *ghosts, int64_t nids, const int64_t *global_ids,
                                        int base, int not_contiguous);
SV_API sv_status sv_insitu_field_fortran(sv_insitu *ctx, const char *name, int64_t nvalues, const double *values,
                                         int ncomp, sv_assoc assoc, int not_contiguous);
/* Not collective (every rank gives its part). The rank's mesh: npoints points (x, y, z), ncells
 * cells of VTK types (tetra 10, hexahedron 12, wedge 13, pyramid 14) whose nodes are
 * connectivity[offsets[c] - base .. offsets[c + 1] - base) (numbered from base, 0 or 1; offsets
 * has ncells + 1 entries); ghosts (NULL: none) one vtkGhostType byte per cell; global_ids (NULL:
 * none) one id per point. Checked (sv_mesh_validate). Given again, it replaces the last. */
SV_API sv_status sv_insitu_mesh(sv_insitu *ctx, int64_t npoints, const double *points, int64_t ncells,
                                const int64_t *offsets, const int64_t *connectivity, const uint8_t *types,
                                const uint8_t *ghosts, const int64_t *global_ids, int base);
/* Not collective. A field's values at this step: ncomp (1..9) doubles per point (SV_POINT_DATA)
 * or per cell (SV_CELL_DATA), interleaved; given again under the same name, it replaces the last.
 * The first field after an execute starts the next step: the last step's fields are forgotten. */
SV_API sv_status sv_insitu_field(sv_insitu *ctx, const char *name, const double *values, int ncomp, sv_assoc assoc);
/* Collective. The control file's work for simulation step `step` at `time`: every dataset whose
 * "every" divides step makes its volume and its outputs. SV_OK also when nothing was due. Every
 * rank must give the same step (checked: SV_ERR_ARG on every rank otherwise, not a hang). */
SV_API sv_status sv_insitu_execute(sv_insitu *ctx, int64_t step, double time);

/* Collective. The rank's mesh with its fields as they are now, for the post hoc path or a
 * restart: path.pvtu names one piece a rank, written beside it as path_R.vtu (its ghost flags
 * kept, so readers drop the overlap); path.vtu alone. Each file atomic, the .pvtu last. */
SV_API sv_status sv_insitu_write(sv_insitu *ctx, const char *path);

/* What the last execute did, in seconds on this rank (the volume's stages: sv_stage_times). */
typedef struct sv_insitu_stats {
  int datasets, images;     /* made at the last execute */
  int remapped;             /* 1 when a dataset's cells were mapped anew (at the first execute, after a change) */
  double volume;            /* resampling or gathering through the map, trees, gradients, store */
  double gather;            /* ... of which the gather (or the first resampling) */
  double surfaces;          /* isosurfaces and slices drawn with the volume */
  double cast, composite;   /* ray casting, compositing over ranks */
  double write;             /* image and .vdb files (the root rank) */
  double total;             /* the whole execute */
  size_t bytes;             /* held by supervox between steps: maps, volumes, copies, on this rank */
} sv_insitu_stats;
/* Not collective. */
SV_API void sv_insitu_last(const sv_insitu *ctx, sv_insitu_stats *out);

/* Collective. Frees everything (NULL is fine) and nulls the handle. */
SV_API void sv_insitu_finalize(sv_insitu **ctx);

#ifdef __cplusplus
}
#endif
