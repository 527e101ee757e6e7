/* A program using the installed supervox: a hybrid mesh built in memory (hexahedra, wedges, a
 * pyramid and tetrahedra sharing faces, an analytic point field), resampled into supervoxels,
 * ray-cast and written as a PNG through the pipeline (pipeline.h); the mesh is also written as
 * a .vtu, so that
 *
 *   supervox render hybrid.vtu --field temperature --resolution 96x32x32 --supervoxels 3x2x2
 *     --size 200x120 --azimuth 30 --elevation 20 --fov 30 --colormap viridis --range 0,1
 *     --opacity 0:0.05,1:0.8 --opacity-unit 0.5 --no-store -o cli.png
 *
 * draws the same picture. Usage: hybrid_render OUT.png OUT.vtu
 */
#include "supervox/image.h"
#include "supervox/io.h"
#include "supervox/pipeline.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

/* Stops with supervox's message when a call fails. */
#define CALL(expr)                                                                      \
  do {                                                                                  \
    sv_status st_ = (expr);                                                             \
    if (st_ != SV_OK) {                                                                 \
      fprintf(stderr, "%s: %s: %s\n", #expr, sv_status_name(st_), sv_last_error());     \
      exit(1);                                                                          \
    }                                                                                   \
  } while (0)

enum { WIDTH = 200, HEIGHT = 120 };

/* The box [0,3] x [0,1] x [0,1]: two hexahedra in [0,1], two wedges in [1,2], and in [2,3] a
 * pyramid on the wedges' face with its apex at the cube's centre, and two tetrahedra on each
 * other face of that cube. Corner (i, j, k) is at (xs[i], j, k); point 20 is the centre. */
static const double xs[5] = {0, 0.5, 1, 2, 3};
static int64_t P(int i, int j, int k) { return i + 5 * (j + 2 * k); }
enum { CENTRE = 20, NPOINTS = 21, NCELLS = 15, NCONN = 2 * 8 + 2 * 6 + 5 + 10 * 4 };

static double temperature(const double *x) { return 0.5 + 0.5 * sin(1.7 * x[0]) * cos(2 * x[1] - x[2]); }

/* Appends a cell (nodes in VTK's order) to m. */
static void add_cell(sv_mesh *m, int64_t *c, sv_cell_type type, const int64_t *nodes)
{
  const int n = sv_cell_nodes(type);
  m->cell_types[*c] = (uint8_t)type;
  for (int i = 0; i < n; ++i)
    m->cell_conn[m->cell_offsets[*c] + i] = nodes[i];
  m->cell_offsets[*c + 1] = m->cell_offsets[*c] + n;
  ++*c;
}

static sv_mesh *hybrid_mesh(void)
{
  sv_mesh *m = NULL;
  CALL(sv_mesh_create(&m));
  CALL(sv_mesh_alloc_points(m, NPOINTS));
  CALL(sv_mesh_alloc_cells(m, NCELLS, NCONN));
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 2; ++j)
      for (int i = 0; i < 5; ++i) {
        double *x = &m->points[3 * P(i, j, k)];
        x[0] = xs[i], x[1] = j, x[2] = k;
      }
  m->points[3 * CENTRE] = 2.5, m->points[3 * CENTRE + 1] = 0.5, m->points[3 * CENTRE + 2] = 0.5;

  int64_t c = 0;
  m->cell_offsets[0] = 0;
  for (int i = 0; i < 2; ++i) /* bottom counter-clockwise seen from above, then the top */
    add_cell(m, &c, SV_HEXAHEDRON, (int64_t[]){P(i, 0, 0), P(i + 1, 0, 0), P(i + 1, 1, 0), P(i, 1, 0),
                                               P(i, 0, 1), P(i + 1, 0, 1), P(i + 1, 1, 1), P(i, 1, 1)});
  /* the cube [1,2] cut along its xy diagonal; VTK's wedge lists the bottom clockwise */
  add_cell(m, &c, SV_WEDGE, (int64_t[]){P(2, 0, 0), P(3, 1, 0), P(3, 0, 0), P(2, 0, 1), P(3, 1, 1), P(3, 0, 1)});
  add_cell(m, &c, SV_WEDGE, (int64_t[]){P(2, 0, 0), P(2, 1, 0), P(3, 1, 0), P(2, 0, 1), P(2, 1, 1), P(3, 1, 1)});
  /* the base (face x = 2) turns counter-clockwise seen from the apex */
  add_cell(m, &c, SV_PYRAMID, (int64_t[]){P(3, 0, 0), P(3, 1, 0), P(3, 1, 1), P(3, 0, 1), CENTRE});
  /* the other faces of the cube [2,3], counter-clockwise seen from outside, each two tetrahedra
   * with the centre (VTK: nodes 0, 1, 2 turn counter-clockwise seen from node 3) */
  const int64_t faces[5][4] = {{P(4, 0, 0), P(4, 1, 0), P(4, 1, 1), P(4, 0, 1)},
                               {P(3, 0, 0), P(4, 0, 0), P(4, 0, 1), P(3, 0, 1)},
                               {P(3, 1, 0), P(3, 1, 1), P(4, 1, 1), P(4, 1, 0)},
                               {P(3, 0, 0), P(3, 1, 0), P(4, 1, 0), P(4, 0, 0)},
                               {P(3, 0, 1), P(4, 0, 1), P(4, 1, 1), P(3, 1, 1)}};
  for (int f = 0; f < 5; ++f) {
    const int64_t *q = faces[f];
    add_cell(m, &c, SV_TETRA, (int64_t[]){q[0], q[2], q[1], CENTRE});
    add_cell(m, &c, SV_TETRA, (int64_t[]){q[0], q[3], q[2], CENTRE});
  }

  sv_array *t = NULL;
  CALL(sv_mesh_add_array(m, "temperature", SV_POINT_DATA, SV_FLOAT64, 1, &t));
  for (int64_t p = 0; p < NPOINTS; ++p)
    ((double *)t->data)[p] = temperature(&m->points[3 * p]);
  CALL(sv_mesh_validate(m, "hybrid mesh"));
  return m;
}

int main(int argc, char **argv)
{
  if (argc != 3) {
    fprintf(stderr, "usage: %s OUT.png OUT.vtu\n", argv[0]);
    return 2;
  }
  sv_mesh *m = hybrid_mesh();
  CALL(sv_vtu_write(m, argv[2], SV_VTU_APPENDED));

  /* a source over the mesh in memory (alone: no communicator): 3 x 2 x 2 supervoxels on a
   * lattice of 96 x 32 x 32 samples over the mesh's bounds, no store */
  sv_source_options so;
  sv_source_options_init(&so);
  so.field = "temperature";
  const int counts[3] = {3, 2, 2}, resolution[3] = {96, 32, 32};
  for (int d = 0; d < 3; ++d)
    so.layout.counts[d] = counts[d], so.layout.resolution[d] = resolution[d];
  sv_source *src = NULL;
  CALL(sv_source_create_mesh(MPI_COMM_NULL, m, "hybrid", &so, &src));
  const sv_volume *v = NULL;
  CALL(sv_source_volume(src, 0, &v)); /* resampled with the cells' shape functions, BONO trees built */
  const sv_resample_stats *rs = &sv_source_last(src)->stats;
  printf("cells used %lld, degenerate %lld, inverted %lld; active samples %lld of %lld\n",
         (long long)rs->cells_used, (long long)rs->cells_degenerate, (long long)rs->cells_inverted,
         (long long)rs->active, (long long)rs->samples);

  /* viridis over [0, 1] (the colormap's own values), opacity from 0.05 to 0.8, unit 0.5 */
  const double *cx;
  const float *rgb;
  int nc;
  CALL(sv_colormap("viridis", &cx, &rgb, &nc));
  const double ox[2] = {0, 1};
  const float oa[2] = {0.05f, 0.8f};
  sv_transfer *tf = NULL;
  CALL(sv_transfer_create(cx, rgb, nc, ox, oa, 2, 0.5, 0, 1, &tf));

  sv_camera cam;
  sv_camera_fit(sv_source_layout(src)->bounds, 30, 20, 30, WIDTH, HEIGHT, &cam);
  sv_frame_options fo;
  sv_frame_options_init(&fo);
  sv_frame *frame = NULL;
  CALL(sv_frame_create(MPI_COMM_NULL, &fo, &frame));
  float *rgba = malloc(sizeof(float) * 4 * WIDTH * HEIGHT), *image = malloc(sizeof(float) * 3 * WIDTH * HEIGHT);
  if (!rgba || !image)
    return 1;
  sv_frame_stats stats;
  CALL(sv_frame_render(frame, src, tf, &cam, rgba, &stats));
  const float black[3] = {0, 0, 0};
  sv_image_over_background(rgba, WIDTH, HEIGHT, black, image);
  CALL(sv_image_write(argv[1], WIDTH, HEIGHT, 3, image));
  printf("%s: %dx%d, %d supervoxels drawn\n", argv[1], WIDTH, HEIGHT, stats.render.supervoxels_drawn);

  free(rgba);
  free(image);
  sv_transfer_destroy(&tf);
  sv_frame_destroy(&frame);
  sv_source_destroy(&src); /* before the mesh it reads */
  sv_mesh_destroy(&m);
  return 0;
}
