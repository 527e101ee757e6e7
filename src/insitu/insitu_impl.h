/* What the in situ files share: the control file's plan and the context. */
#pragma once

#include "supervox/insitu.h"
#include "supervox/picture.h"
#include "supervox/pipeline.h"
#include "supervox/source_options.h"

#include <mpi.h>

/* The settings of one image (or of a dataset: its first image's, less the picture), the targets
 * of the option rows (insitu_control.c). */
typedef struct insitu_args {
  sv_picture_args pic;
  const char *field, *counts, *resolution, *clip, *gradients, *store_dir, *store_max, *compositing, *name, *output;
  int component, step, outside, no_store, no_rebalance, max_cuts, every;
  double voxel_size, imbalance;
} insitu_args;

typedef struct insitu_image {
  char *output;          /* the control file's, relative to its folder */
  int vdb;               /* .vdb: the volume, not a picture */
  char *field;           /* NULL: the dataset's */
  int component;
  sv_picture pic;
  sv_frame *frame;       /* made at the first image */
  sv_scene *scene;       /* this step's surfaces */
  int warned_empty;      /* an empty picture was said */
} insitu_image;

typedef struct insitu_dataset {
  char where[32];        /* "datasets[0]" */
  char *name;            /* in messages and the store */
  int every;
  sv_source_options o;   /* o.field is field */
  char *field;
  sv_par_compositing compositing;
  int rebalance, max_cuts;
  double imbalance;
  insitu_image *images;
  int nimages;
  sv_source *src;        /* made at the first execute that is due */
  size_t volume_bytes;   /* of its last volume */
} insitu_dataset;

struct sv_insitu {
  MPI_Comm comm;         /* supervox's own of the caller's, or MPI_COMM_NULL alone */
  int rank, size;
  char *control;
  insitu_dataset *datasets;
  int ndatasets;
  char **strings;        /* option values kept for the args (sv_option_set keeps pointers) */
  int nstrings, cap_strings;
  /* the caller's mesh, as supervox reads it: its pointers, or copies where the layout differs */
  sv_mesh mesh;
  int have_mesh;
  int64_t *own_offsets, *own_conn; /* copies (numbered from 1 in the caller's) */
  sv_array *ghost_array;
  sv_array **fields;     /* the arrays mesh.arrays lists: the ghost flags first, then the fields */
  int nfields, cap_fields;
  int64_t executes;      /* calls of sv_insitu_execute */
  int64_t fields_step;   /* the executes before the fields in fields were given (a step's: the next forgets them) */
  sv_status pending;     /* a failure of sv_insitu_mesh or _field, for the next execute to return everywhere */
  char pending_message[1024];
  float *rgba, *rgb;     /* the root's image buffers */
  size_t image_pixels;
  sv_insitu_stats last;
};

/* insitu.c: a failure of a call that is not collective, kept for the next execute to return on
 * every rank; returns st. */
sv_status insitu_pend(sv_insitu *ctx, sv_status st);

/* insitu_control.c: the control file's datasets and images into ctx (every rank alike). */
/* outputs relative to output_dir (NULL: the control file's folder) */
sv_status insitu_control_read(sv_insitu *ctx, const char *path, const char *output_dir);
void insitu_control_free(sv_insitu *ctx);
