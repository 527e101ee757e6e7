/* A volume's blocks gathered into its one global lattice (uniform layouts), for the files that
 * hold a whole lattice (raw, VTK image data). */
#pragma once

#include "supervox/volume.h"

/* ncomp 1: the values; 3: the gradients. *out is malloc'ed, NaN where no block has a sample.
 * SV_ERR_ARG naming path when the layout is not one lattice. */
sv_status volume_lattice(const sv_volume *v, int ncomp, const char *path, float **out);
