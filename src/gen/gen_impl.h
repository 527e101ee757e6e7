/* Inside the generator: lattices of hexahedra split into the four cell types. */
#pragma once

#include "supervox/gen.h"

#include <stdint.h>

/* Deterministic uniform numbers from (seed, key): no state, so any thread order gives the
 * same mesh. */
double gen_uniform(uint64_t seed, uint64_t key); /* in [0, 1) */
uint64_t gen_key3(int64_t a, int64_t b, int64_t c, int64_t d);

typedef enum split_mode {
  SPLIT_HEX = 0,    /* one hexahedron */
  SPLIT_WEDGE_K,    /* two wedges; triangles on the k faces (nodes 0-3 and 4-7) */
  SPLIT_WEDGE_J,    /* two wedges; triangles on the j faces (nodes 0,1,5,4 and 3,2,6,7) */
  SPLIT_PYRTET      /* six pyramids on a centre point; pyramids on faces shared with another
                       SPLIT_PYRTET hexahedron become two tetrahedra each */
} split_mode;

typedef struct lattice_hex {
  int64_t v[8];          /* point ids in VTK hexahedron order */
  int32_t region;        /* value of the `region` cell array */
  int8_t mode;           /* split_mode */
  uint8_t split_face;    /* SPLIT_PYRTET: bit f set = split the pyramid on VTK hex face f */
} lattice_hex;

/* Appends cells (and centre points) for nhex lattice hexahedra to m, whose points are set;
 * the `region` cell array is added. */
sv_status lattice_build(sv_mesh *m, const lattice_hex *hex, int64_t nhex);


/* The shapes: points and lattice hexahedra. */
typedef struct gen_shape_out {
  lattice_hex *hex;
  int64_t nhex;
} gen_shape_out;
sv_status gen_box(const sv_gen_options *o, sv_mesh *m, gen_shape_out *out);
sv_status gen_shell(const sv_gen_options *o, sv_mesh *m, gen_shape_out *out);
sv_status gen_fault(const sv_gen_options *o, sv_mesh *m, gen_shape_out *out);

/* Fault geometry (shared by the mesh and the field formulas). */
#define FAULT_X0 4.0e5
#define FAULT_Y0 3.9e6
#define FAULT_LX 4.0e4
#define FAULT_LY 3.0e4
#define FAULT_DEPTH 1.5e4
#define FAULT_DIP_DEG 60.0
double fault_x(double z);          /* x of the fault plane at depth z */
int fault_layer(double z);         /* 0, 1, 2 */
#define SHELL_R_IN 3.48e6
#define SHELL_R_OUT 6.371e6
