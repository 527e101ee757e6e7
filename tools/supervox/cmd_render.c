/* supervox render: volume rendering of a field, through the store, into image files. */
#include "cli.h"
#include "cli_mpi.h"
#include "commands.h"
#include "json_options.h"
#include "outputs.h"
#include "series.h"

#include "supervox/annotate.h"
#include "supervox/camera_path.h"
#include "supervox/image.h"
#include "supervox/io.h"
#include "supervox/log.h"
#include "supervox/movie.h"
#include "supervox/pipeline.h"
#include "supervox/picture.h"
#include "supervox/source_options.h"

#include <cjson/cJSON.h>
#include <limits.h>
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void rotate(double v[3], char axis, double ca, double sa)
{
  const int i = axis == 'x' ? 1 : axis == 'y' ? 2 : 0, j = axis == 'x' ? 2 : axis == 'y' ? 0 : 1;
  const double vi = v[i], vj = v[j];
  v[i] = ca * vi - sa * vj;
  v[j] = sa * vi + ca * vj;
}

/* The eye and the up vector turned about the axis through the look-at point. */
static void orbit(sv_camera *c, const double base_eye[3], const double base_up[3], char axis, double degrees)
{
  const double a = degrees * M_PI / 180.0, ca = cos(a), sa = sin(a);
  double r[3];
  for (int k = 0; k < 3; ++k) {
    r[k] = base_eye[k] - c->at[k];
    c->up[k] = base_up[k];
  }
  rotate(r, axis, ca, sa);
  rotate(c->up, axis, ca, sa);
  for (int k = 0; k < 3; ++k)
    c->eye[k] = c->at[k] + r[k];
}


/* key's value in a record, replaced. */
static void record_set(cJSON *o, const char *key, cJSON *value)
{
  cJSON_DeleteItemFromObjectCaseSensitive(o, key);
  cJSON_AddItemToObject(o, key, value);
}

/* --replay RECORD.json: the run its "reproduce" object describes (the file and the options as
 * resolved: camera, range, opacity unit), with the options given here after them (they win). */
static int replay(const char *record, int argc, char **argv)
{
  static const char *const not_replayed[] = {"output", "json", "repeat", NULL}; /* this run's own */
  cJSON *j = NULL;
  if (sv_json_read_file(record, &j) != SV_OK) {
    cli_say("supervox render: --replay %s\n", sv_last_error());
    return 2;
  }
  const cJSON *r = cJSON_GetObjectItemCaseSensitive(j, "reproduce");
  const cJSON *file = cJSON_GetObjectItemCaseSensitive(r, "file"), *o = cJSON_GetObjectItemCaseSensitive(r, "options");
  json_argv b = {{0}, 0};
  int status = 2;
  if (!cJSON_IsString(file) || !cJSON_IsObject(o)) {
    cli_say("supervox render: --replay %s: no \"reproduce\" record (write one with render --json)\n", record);
  } else if (cJSON_GetObjectItemCaseSensitive(o, "replay")) {
    cli_say("supervox render: --replay %s: a record does not replay another\n", record);
  } else if (!json_argv_push(&b, "render") || !json_argv_push(&b, file->valuestring) ||
             json_argv_options(&b, o, record, not_replayed) != SV_OK) {
    cli_say("supervox render: --replay %s: %s\n", record, sv_last_error());
  } else {
    int ok = 1;
    for (int i = 1; i < argc && ok; ++i) /* the options given here, less --replay itself */
      if (!strcmp(argv[i], "--replay"))
        ++i;
      else if (strncmp(argv[i], "--replay=", 9) != 0)
        ok = json_argv_push(&b, argv[i]);
    if (ok)
      status = cmd_render(b.argc, b.argv);
    else
      cli_say("supervox render: --replay: too many options\n");
  }
  json_argv_free(&b);
  cJSON_Delete(j);
  return status;
}

int cmd_render(int argc, char **argv)
{
  for (int i = 1; i < argc; ++i) /* before anything: the record's options, then these */
    if (!strcmp(argv[i], "--replay") || !strncmp(argv[i], "--replay=", 9)) {
      if (argv[i][8] == '=' || i + 1 < argc)
        return replay(argv[i][8] == '=' ? argv[i] + 9 : argv[i + 1], argc, argv);
      cli_say("supervox render: --replay needs RECORD.json\n");
      return 2;
    }
  const char *field = NULL, *counts = NULL, *res = NULL, *clip = NULL, *out = NULL, *store_dir = NULL;
  const char *orbit_axis = NULL, *gradients = "none", *store_max = NULL;
  const char *time_steps = NULL, *compositing = "direct", *ownership = NULL, *partition = "metis";
  const char *camera_path = NULL;
  double fps = 24;
  int step_n = 0, component = -1, outside = 0, no_store = 0, json = 0, reference = 0;
  int frames = 1, repeat = 1, no_rebalance = 0, max_cuts = -1;
  double imbalance = 0.05, voxel_size = 0;
  const char *replay_record = NULL; /* handled before parsing (replay): here for --help */
  sv_picture_args vw;
  memset(&vw, 0, sizeof vw);
  sv_option opts[] = {
    {"field", 'f', SV_OPTION_STRING, &field, NULL, "NAME", "point or cell array (or grid of a .vdb) (required)", 1, 0},
    {"output", 'o', SV_OPTION_STRING, &out, NULL, "OUT", "image file: .png, .tif, .jpg (colour over the background) or .exr (premultiplied RGBA); or a movie of every frame: .mp4 (H.264) or .webm (VP9), through the ffmpeg program", 1, 0},
    SV_VOLUME_LATTICE_OPTIONS(component, step_n, res, voxel_size, counts, clip, outside),
    SV_PICTURE_OPTIONS(vw),
    {"compositing", 0, SV_OPTION_STRING, &compositing, "direct", "HOW", "with several MPI ranks: direct (each rank composites a strip; supervoxels dealt round robin) or binary-swap (supervoxels in k-d boxes per rank)", 1, 0},
    {"ownership", 0, SV_OPTION_STRING, &ownership, NULL, "HOW", "with several MPI ranks: round-robin or kd (boxes of supervoxels per rank, as a spatial partition; binary-swap needs it) (default: round-robin for direct, kd for binary-swap)", 1, 0},
    {"partition", 0, SV_OPTION_STRING, &partition, "metis", "HOW", "with several MPI ranks and a single mesh file: metis (rank 0 reads it and sends each rank a METIS piece with one layer of overlapping cells), rcb (the same by coordinate bisection) or replicate (every rank reads the whole file)", 1, 0},
    {"imbalance", 0, SV_OPTION_DOUBLE, &imbalance, "0.05", "T", "with several MPI ranks (direct compositing): before each frame, move supervoxels off ranks that render more than 1 + T times the average", 0, 1e6},
    {"cuts", 0, SV_OPTION_INT, &max_cuts, "-1", "N", "with several MPI ranks: supervoxels a repartition may cut in two per frame when moving whole ones cannot balance (-1: twice the ranks; 0: none)", -1, 1 << 20},
    {"no-rebalance", 0, SV_OPTION_FLAG, &no_rebalance, NULL, NULL, "keep every supervoxel on the rank that resampled it", 1, 0},
    SV_PICTURE_DETAIL_OPTIONS(vw),
    {"reference", 0, SV_OPTION_FLAG, &reference, NULL, NULL, "ray-cast straight through the cells, exactly, in double precision (slow; the ground truth)", 1, 0},
    {"frames", 0, SV_OPTION_INT, &frames, "1", "N", "N images turning once around --orbit, or along --camera-path (OUT_0000.png, ...)", 1, 100000},
    {"camera-path", 0, SV_OPTION_STRING, &camera_path, NULL, "KEYS", "key frames 'eye=X,Y,Z at=X,Y,Z up=X,Y,Z fov=DEG t=T; ...' (each part the previous key's unless given; the first's the camera's) the frames follow, a spline through them; with --time-steps the path spans the whole series", 1, 0},
    {"fps", 0, SV_OPTION_DOUBLE, &fps, "24", "N", "frames a second of a movie (-o .mp4 or .webm)", 0.1, 240},
    {"time-steps", 0, SV_OPTION_STRING, &time_steps, NULL, "all|A:B", "render these steps of a series (OUT_t0000.png, ...), mapping the cells once; the colormap keeps the first step's range unless --range", 1, 0},
    {"orbit", 0, SV_OPTION_STRING, &orbit_axis, "z", "AXIS", "x, y or z: the axis through --at the frames turn about", 1, 0},
    {"repeat", 0, SV_OPTION_INT, &repeat, "1", "K", "render each frame K times and time the median (a warm process, as a server sees it)", 1, 1000},
    {"gradients", 'g', SV_OPTION_STRING, &gradients, "none", "HOW", "sample gradients kept with the volume (none, vertex, central, auto)", 1, 0},
    SV_VOLUME_STORE_OPTIONS(store_dir, no_store, store_max),
    {"json", 'j', SV_OPTION_FLAG, &json, NULL, NULL, "print a summary with stage times as JSON, and what reproduces the run", 1,
     0},
    {"replay", 0, SV_OPTION_STRING, &replay_record, NULL, "RECORD.json",
     "render what a --json record reproduces (its file, camera, transfer function, range, lattice); options given "
     "too win",
     1, 0},
    {0},
  };
  const cli_command cmd = {"render", "FILE --field NAME -o OUT [options]   or   supervox render CONTROL.json",
                           "Volume-render a field: resample it into supervoxels (or load them from the store), "
                           "ray-cast each into a sub-image and composite them front to back.",
                           "Emission-absorption: a slab of thickness L (--opacity-unit) at opacity a lets 1 - a "
                           "through. Outside the mesh nothing is emitted or absorbed. docs/rendering.md has the "
                           "contract.\n\nA control file (JSON, comments allowed) lists datasets and, for each, "
                           "images; its keys are these options' long names (docs/control.md). Under mpirun every "
                           "rank takes part: each resamples and casts its own supervoxels.",
                           opts, 1, 1};
  const char *dot = argc == 2 ? strrchr(argv[1], '.') : NULL;
  if (dot && (!strcmp(dot, ".json") || !strcmp(dot, ".jsonc")))
    return run_control(argv[1]);
  char **pos;
  int npos;
  int r = cli_parse(&cmd, argc, argv, &pos, &npos);
  if (r != 0)
    return r > 0 ? 0 : 2;
  if (!field || !out) {
    cli_say("supervox render: --field and -o are required (see --help)\n");
    return 2;
  }
  sv_source_options rq;
  const sv_volume_args va = {field, counts, res, clip, gradients, component, step_n, voxel_size, outside};
  if (sv_volume_args_parse(&va, &rq) != SV_OK) {
    cli_say("supervox render: %s\n", sv_last_error());
    return 2;
  }
  if (reference && (clip || vw.shade || vw.jitter || time_steps || vw.isosurface || vw.slice)) {
    cli_say("supervox render: --reference takes neither --clip, --shade, --jitter, --time-steps, --isosurface nor "
            "--slice\n");
    return 2;
  }
  int step_first = step_n, step_last = step_n, series = 0;
  if (time_steps) {
    int nsteps = 1;
    if (!sv_file_is_vdb(pos[0])) {
      sv_dataset *ds = NULL;
      if (sv_dataset_open(pos[0], &(sv_read_options){.allow_outside_pieces = outside}, &ds) != SV_OK)
        return report_failure();
      nsteps = sv_dataset_steps(ds);
      sv_dataset_destroy(&ds);
    }
    if (!parse_steps(time_steps, nsteps, &step_first, &step_last)) {
      cli_say("supervox render: --time-steps '%s' is not all, A:B or N within the %d step(s) of %s\n",
              time_steps, nsteps, pos[0]);
      return 2;
    }
    series = 1;
  }
  if ((int64_t)frames * (step_last - step_first + 1) > 10000000) {
    cli_say("supervox render: %d frames of %d steps: more than 10^7 images\n", frames, step_last - step_first + 1);
    return 2;
  }
  if (vw.shade && rq.gradients == SV_GRADIENTS_NONE)
    rq.gradients = SV_GRADIENTS_AUTO;
  const cli_mpi *mpi = cli_mpi_get();
  if (reference && mpi->rank > 0)
    return 0; /* the reference runs on rank 0 alone: it is the ground truth, not the fast path */
  const int spread = mpi->size > 1 && !reference; /* the volume spread over the ranks */
  const MPI_Comm comm = spread ? mpi->comm : MPI_COMM_NULL;
  sv_par_compositing how;
  if (sv_compositing_parse(compositing, &how) != SV_OK) {
    cli_say("supervox render: --compositing must be direct or binary-swap\n");
    return 2;
  }
  rq.ownership = how == SV_PAR_BINARY_SWAP ? SV_PAR_KD : SV_PAR_ROUND_ROBIN;
  if (ownership && sv_ownership_parse(ownership, &rq.ownership) != SV_OK) {
    cli_say("supervox render: --ownership must be kd or round-robin\n");
    return 2;
  }
  if (sv_distribution_parse(partition, &rq.distribution) != SV_OK) {
    cli_say("supervox render: --partition must be metis, rcb or replicate\n");
    return 2;
  }
  if (how == SV_PAR_BINARY_SWAP && rq.ownership != SV_PAR_KD) {
    cli_say("supervox render: binary-swap compositing needs --ownership kd\n");
    return 2;
  }

  sv_picture v;
  if (sv_picture_parse(&vw, &v) != SV_OK) {
    cli_say("supervox render: %s\n", sv_last_error());
    return 2;
  }
  if (strlen(orbit_axis) != 1 || !strchr("xyz", orbit_axis[0])) {
    cli_say("supervox render: --orbit is x, y or z\n");
    return 2;
  }
  sv_camera_path path = {0};
  if (camera_path && sv_camera_path_parse(camera_path, &path) != SV_OK) {
    cli_say("supervox render: --camera-path: %s\n", sv_last_error());
    return 2;
  }
  const int movie_out = sv_movie_is_movie(out);
  if (movie_out && reference) {
    sv_camera_path_free(&path);
    cli_say("supervox render: --reference writes images, not movies\n");
    return 2;
  }
  sv_camera cam;
  const int wh[2] = {v.width, v.height};
  /* the outputs are checked before any work, and each again when it is written */
  cli_inputs in = {0};
  cli_inputs_add_dataset(&in, pos[0], &(sv_read_options){.allow_outside_pieces = outside});
  cli_inputs_add(&in, vw.preset);
  char first_name[4096];
  sv_status ost = movie_out ? (snprintf(first_name, sizeof first_name, "%s", out) < (int)sizeof first_name
                                   ? SV_OK
                                   : sv_error(SV_ERR_ARG, "-o %s: name too long", out))
                            : frame_name(out, series ? step_first : -1, frames, 0, first_name, sizeof first_name);
  if (ost == SV_OK && mpi->rank == 0)
    ost = cli_output_check(&in, first_name);
  if (ost == SV_OK && mpi->rank == 0 && movie_out) /* ffmpeg and its encoder, before the work */
    ost = sv_movie_check(out);
  /* a format nothing writes is a usage error, found before the work (rank 0 tells the others) */
  int bad_format = ost == SV_OK && mpi->rank == 0 && !movie_out &&
                   sv_image_check_format(first_name) == SV_ERR_UNSUPPORTED;
  char format_said[1024] = "";
  if (bad_format)
    snprintf(format_said, sizeof format_said, "%s", sv_last_error());
  if (spread)
    MPI_Bcast(&bad_format, 1, MPI_INT, 0, mpi->comm);
  if (bad_format) {
    cli_inputs_free(&in);
    sv_camera_path_free(&path);
    cli_say("supervox render: -o %s\n", format_said);
    return 2;
  }
  if (spread)
    ost = sv_par_agree(mpi->comm, ost);
  if (ost != SV_OK) {
    cli_inputs_free(&in);
    sv_camera_path_free(&path);
    return report_failure();
  }
  sv_store *store = NULL;
  sv_movie *movie = NULL;
  sv_source *src = NULL;
  sv_frame *frame = NULL;
  sv_scene *scene = NULL;
  const sv_volume *vol = NULL;
  sv_transfer *tf = NULL;
  sv_mesh *mesh = NULL;
  float *rgba = NULL, *rgb = NULL;
  int status = 0;
  double t_render = 0, t_first = 0, t_write = 0, t_cast = 0, t_comp = 0;
  sv_render_stats total;
  memset(&total, 0, sizeof total);
  double bounds[6], lo, hi;
  const double t0 = sv_time_now();
  if (reference) { /* through the cells: the mesh itself, no resampling, no store */
    const char *names[1] = {field};
    sv_read_options ro;
    sv_read_options_init(&ro);
    ro.arrays = names;
    ro.narrays = 1;
    ro.allow_outside_pieces = outside;
    sv_dataset *ds = NULL;
    sv_status st = sv_dataset_open(pos[0], &ro, &ds);
    if (st == SV_OK)
      st = sv_dataset_read(ds, step_n, &ro, &mesh);
    sv_dataset_destroy(&ds);
    if (st != SV_OK) {
      status = report_failure();
      goto done;
    }
    sv_mesh_bounds(mesh, bounds);
    int64_t nf = 0;
    const sv_array *fa = sv_mesh_find_array(mesh, field, -1);
    if (!fa) {
      cli_say("supervox: error: %s: no array '%s'\n", pos[0], field);
      status = 1;
      goto done;
    }
    /* the value itself for scalars (as the renderers take it), the magnitude for vectors */
    sv_array_range(fa, fa->ncomp == 1 ? 0 : component, &lo, &hi, &nf);
  } else {
    const sv_status ost = sv_volume_open_store(store_dir, no_store, store_max, "blosc", 0, &store);
    if ((spread ? sv_par_agree(mpi->comm, ost) : ost) != SV_OK) { /* every rank has the store, or none goes on */
      status = report_failure();
      goto done;
    }
    rq.store = store;
    if (sv_source_create_file(comm, pos[0], &rq, &src) != SV_OK || sv_source_volume(src, step_first, &vol) != SV_OK) {
      status = report_failure();
      goto done;
    }
    memcpy(bounds, vol->layout->bounds, sizeof bounds);
    lo = vol->range[0];
    hi = vol->range[1];
  }
  double rg[2];
  int warned_empty = 0;
  sv_picture_range(&v, lo, hi, rg);
  lo = rg[0];
  hi = rg[1];
  if (!isfinite(lo) || !isfinite(hi)) {
    cli_say("supervox: error: '%s' has no finite values to render\n", field);
    status = 1;
    goto done;
  }
  if (sv_picture_transfer(&v, bounds, rg, &tf) != SV_OK || sv_picture_camera(&v, bounds, &cam) != SV_OK) {
    status = report_failure();
    goto done;
  }
  const int writer = mpi->rank == 0; /* gathers the image, writes and reports */
  if (writer) {
    rgba = malloc(sizeof(float) * 4 * (size_t)wh[0] * (size_t)wh[1]);
    rgb = malloc(sizeof(float) * 3 * (size_t)wh[0] * (size_t)wh[1]);
  }
  sv_status ist = writer && (!rgba || !rgb) ? sv_error(SV_ERR_NOMEM, "out of memory for a %dx%d image", wh[0], wh[1])
                                             : SV_OK;
  if ((spread ? sv_par_agree(mpi->comm, ist) : ist) != SV_OK) { /* every rank stops, not only rank 0 */
    status = report_failure();
    goto done;
  }
  /* the surfaces drawn with the volume, from the cells of the step (every rank's part) */
  int64_t surface_triangles = 0;
  double t_surfaces = 0;
  if (!reference && v.nsurfaces) {
    const double t = sv_time_now();
    const sv_status sst = sv_picture_scene(&v, src, step_first, field, component, tf, bounds, &scene, &surface_triangles);
    if ((spread ? sv_par_agree(mpi->comm, sst) : sst) != SV_OK) { /* every rank stops, not only the one that failed */
      status = report_failure();
      goto done;
    }
    t_surfaces += sv_time_now() - t;
    v.render.scene = scene;
  }
  const sv_render_options o = v.render;
  const double base_eye[3] = {cam.eye[0], cam.eye[1], cam.eye[2]}, base_up[3] = {cam.up[0], cam.up[1], cam.up[2]};
  const sv_camera base_cam = cam;
  const int nframes = frames * (step_last - step_first + 1); /* a camera path spans them all (checked < 2^31) */
  double centre[3], diag = 0;
  for (int k = 0; k < 3; ++k) {
    centre[k] = 0.5 * (bounds[2 * k] + bounds[2 * k + 1]);
    diag += (bounds[2 * k + 1] - bounds[2 * k]) * (bounds[2 * k + 1] - bounds[2 * k]);
  }
  diag = sqrt(diag);
  for (int g = 0; camera_path && g < nframes; ++g) { /* every frame's camera can look, before the work */
    sv_camera c;
    sv_status pst = sv_camera_path_at(&path, &base_cam, nframes > 1 ? (double)g / (nframes - 1) : 0, &c);
    double far = 0; /* as the renderer refuses an eye beyond a billion diagonals */
    for (int k = 0; k < 3; ++k)
      far = fmax(far, fabs(c.eye[k] - centre[k]));
    if (pst == SV_OK && !reference && far > 1e9 * diag)
      pst = sv_error(SV_ERR_ARG, "the eye is %.3g times the volume's diagonal away (at most 1e9)", far / diag);
    if (pst != SV_OK) {
      cli_say("supervox render: --camera-path: frame %d of %d: %s\n", g, nframes, sv_last_error());
      status = 2;
      goto done;
    }
  }
  if (writer && movie_out && sv_movie_open(out, wh[0], wh[1], fps, &movie) != SV_OK)
    ist = SV_ERR_EXTERNAL;
  if ((spread ? sv_par_agree(mpi->comm, ist) : ist) != SV_OK) {
    status = report_failure();
    goto done;
  }
  sv_par_composite_stats cs_total;
  memset(&cs_total, 0, sizeof cs_total);
  /* load repartition: blocks move between ranks for rendering; resampling keeps its owners */
  const int rebalance = spread && !no_rebalance && how == SV_PAR_DIRECT_SEND;
  sv_frame_options fo;
  sv_frame_options_init(&fo);
  fo.render = o;
  fo.compositing = how;
  fo.rebalance = rebalance;
  fo.imbalance = imbalance;
  fo.max_cuts = max_cuts;
  if (!reference && sv_frame_create(mpi->active ? mpi->comm : MPI_COMM_NULL, &fo, &frame) != SV_OK) {
    status = report_failure();
    goto done;
  }
  int moved = 0;
  double imbalance_first = 0, imbalance_balanced = 0, t_balance = 0;
  int64_t balance_bytes = 0;
  int loaded = 0; /* supervoxels this rank took from the store in repartitions */
  int cuts = 0;    /* supervoxels cut in two by repartitions */
  sv_progress bar;
  sv_progress_begin(&bar, "render", frames * (step_last - step_first + 1));
  sv_source_report sum; /* stage times over the steps */
  memset(&sum, 0, sizeof sum);
  if (src)
    sum = *sv_source_last(src);
  for (int ts = step_first; ts <= step_last; ++ts) {
    if (ts > step_first) {
      if (sv_source_volume(src, ts, &vol) != SV_OK) {
        sv_progress_end(&bar);
        status = report_failure();
        goto done;
      }
      const sv_source_report *p = sv_source_last(src);
      sv_stage_times_add(&sum.seconds, &p->seconds);
      if (scene) { /* this step's surfaces */
        const double t = sv_time_now();
        sv_scene *next = NULL;
        const sv_status sst = sv_picture_scene(&v, src, ts, field, component, tf, bounds, &next, &surface_triangles);
        if ((spread ? sv_par_agree(mpi->comm, sst) : sst) != SV_OK) {
          sv_scene_destroy(&next);
          sv_progress_end(&bar);
          status = report_failure();
          goto done;
        }
        t_surfaces += sv_time_now() - t;
        sv_render_options ro = o;
        ro.scene = next;
        sv_frame_set_render(frame, &ro);
        sv_scene_destroy(&scene);
        scene = next;
      }
    }
    for (int f = 0; f < frames; ++f) {
      const int g = (ts - step_first) * frames + f;
      if (camera_path)
        sv_camera_path_at(&path, &base_cam, nframes > 1 ? (double)g / (nframes - 1) : 0, &cam); /* checked above */
      else
        orbit(&cam, base_eye, base_up, orbit_axis[0], 360.0 * f / frames);
      char name[4096];
      sv_render_stats rs;
      memset(&rs, 0, sizeof rs);
      sv_status st = SV_OK;
      double times[1000];
      for (int k = 0; k < repeat && st == SV_OK; ++k) {
        const double t = sv_time_now();
        sv_frame_stats fs;
        memset(&fs, 0, sizeof fs);
        if (reference)
          st = sv_render_reference(mesh, sv_mesh_find_array(mesh, field, -1), component, tf, &cam,
                                   o.step > 0 ? o.step : sv_transfer_unit(tf) / 50.0, rgba);
        else
          st = sv_frame_render(frame, src, tf, &cam, rgba, &fs);
        rs = fs.render;
        if (k == 0 && rebalance) { /* the repartition of this view (repeats find it balanced) */
          if (ts == step_first && f == 0) {
            imbalance_first = fs.balance.imbalance_before;
            imbalance_balanced = fs.balance.imbalance_after;
          }
          moved += fs.balance.moved;
          loaded += fs.balance.loaded;
          balance_bytes += fs.balance.bytes_sent;
          cuts += fs.cuts;
          t_balance += fs.seconds_balance;
        }
        if (k == repeat - 1) { /* the last, warm render: the first one pays page faults on fresh buffers */
          cs_total.bytes_sent += fs.composite.bytes_sent;
          cs_total.bytes_received += fs.composite.bytes_received;
          cs_total.seconds_exchange += fs.composite.seconds_exchange;
          cs_total.seconds += fs.composite.seconds;
        }
        times[k] = sv_time_now() - t - (k == 0 ? fs.seconds_balance : 0);
      }
      t_first += times[0];
      t_render += sv_median(times, repeat);
      double t;
      t_cast += rs.seconds_cast;
      t_comp += rs.seconds_composite;
      total.rays += rs.rays;
      total.samples += rs.samples;
      total.skipped += rs.skipped;
      total.terminated += rs.terminated;
      total.pixels_cast += rs.pixels_cast;
      total.pixels_interpolated += rs.pixels_interpolated;
      total.supervoxels_drawn = rs.supervoxels_drawn;
      total.supervoxels_transparent = rs.supervoxels_transparent;
      total.supervoxels_offscreen = rs.supervoxels_offscreen;
      t = sv_time_now();
      if (st == SV_OK && movie_out)
        snprintf(name, sizeof name, "%s", out);
      else if (st == SV_OK)
        st = frame_name(out, series ? ts : -1, frames, f, name, sizeof name);
      if (st == SV_OK && writer && !movie)
        st = cli_output_check(&in, name);
      const char *empty = st == SV_OK && writer && !warned_empty ? sv_picture_empty(rgba, wh[0], wh[1], &rs, reference) : NULL;
      if (empty) { /* once: a blank picture is never silent */
        cli_say("supervox render: warning: %s is empty (every pixel the background): %s (values drawn over [%g, %g])\n",
                name, empty, rg[0], rg[1]);
        warned_empty = 1;
      }
      if (st == SV_OK && writer)
        st = sv_picture_write_image(&v, name, &cam, rgba, rgb, tf, rg, field, src ? sv_source_last(src)->time : 0, bounds,
                                 movie);
      if (spread) /* a file rank 0 cannot write stops every rank */
        st = sv_par_agree(mpi->comm, st);
      t_write += sv_time_now() - t;
      if (st != SV_OK) {
        sv_progress_end(&bar);
        status = report_failure();
        goto done;
      }
      sv_progress_update(&bar, (ts - step_first) * frames + f + 1);
    }
  }
  sv_progress_end(&bar);
  if (movie_out) { /* the frames all in: ffmpeg ends the file, which takes its place */
    const double t = sv_time_now();
    const sv_status mst = movie ? sv_movie_close(&movie) : SV_OK;
    t_write += sv_time_now() - t;
    if ((spread ? sv_par_agree(mpi->comm, mst) : mst) != SV_OK) {
      status = report_failure();
      goto done;
    }
  }
  /* bytes every rank sent, for the report */
  int64_t bytes_max = cs_total.bytes_sent, bytes_sum = cs_total.bytes_sent;
  int loaded_all = loaded;
  if (spread) {
    MPI_Allreduce(MPI_IN_PLACE, &loaded_all, 1, MPI_INT, MPI_SUM, mpi->comm);
    MPI_Allreduce(MPI_IN_PLACE, &bytes_max, 1, MPI_INT64_T, MPI_MAX, mpi->comm);
    MPI_Allreduce(MPI_IN_PLACE, &bytes_sum, 1, MPI_INT64_T, MPI_SUM, mpi->comm);
  }
  if (!writer)
    goto done;
  const double before = sv_stage_times_total(&sum.seconds);
  if (json) {
    cJSON *j = cJSON_CreateObject();
    cJSON_AddStringToObject(j, "file", pos[0]);
    /* what reproduces this run: the options as parsed, the camera, range and unit as resolved */
    static const char *const not_kept[] = {"output", "json", "repeat", "replay", "azimuth", "elevation", NULL};
    cJSON *rep = cJSON_AddObjectToObject(j, "reproduce"), *ro = sv_options_json(opts, not_kept);
    char abs_path[PATH_MAX], buf[160];
    cJSON_AddStringToObject(rep, "file", realpath(pos[0], abs_path) ? abs_path : pos[0]);
    snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g", base_eye[0], base_eye[1], base_eye[2]);
    record_set(ro, "eye", cJSON_CreateString(buf));
    snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g", base_cam.at[0], base_cam.at[1], base_cam.at[2]);
    record_set(ro, "at", cJSON_CreateString(buf)); /* the camera before any path or orbit moved it */
    snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g", base_up[0], base_up[1], base_up[2]);
    record_set(ro, "up", cJSON_CreateString(buf));
    record_set(ro, "fov", cJSON_CreateNumber(base_cam.fov));
    static const char *const files[] = {"preset", "font", "store", NULL}; /* a replay from elsewhere finds them */
    for (const char *const *k = files; *k; ++k) {
      const cJSON *given = cJSON_GetObjectItemCaseSensitive(ro, *k);
      char full[PATH_MAX];
      if (cJSON_IsString(given) && realpath(given->valuestring, full))
        record_set(ro, *k, cJSON_CreateString(full));
    }
    record_set(ro, "ortho", cJSON_CreateNumber(base_cam.ortho_height));
    snprintf(buf, sizeof buf, "%.17g,%.17g", rg[0], rg[1]);
    record_set(ro, "range", cJSON_CreateString(buf));
    if (tf)
      record_set(ro, "opacity-unit", cJSON_CreateNumber(sv_transfer_unit(tf)));
    cJSON_AddItemToObject(rep, "options", ro);
    cJSON *ver = cJSON_AddObjectToObject(rep, "versions");
    cJSON_AddStringToObject(ver, "supervox", sv_version());
    cJSON_AddStringToObject(j, "output", out);
    cJSON_AddNumberToObject(j, "frames", frames);
    cJSON_AddNumberToObject(j, "ranks", spread ? mpi->size : 1);
    cJSON_AddStringToObject(j, "compositing", spread ? compositing : "none");
    const sv_source_report *rp = src ? sv_source_last(src) : NULL;
    const int from_store = rp && rp->origin == SV_ORIGIN_STORE;
    cJSON_AddStringToObject(j, "partition", !spread || rp->is_grid || from_store ? "none" : rp->split ? partition : rp->distributed ? "pieces" : "replicate");
    if (rebalance) {
      cJSON *lb = cJSON_AddObjectToObject(j, "rebalance");
      cJSON_AddNumberToObject(lb, "threshold", imbalance);
      cJSON_AddNumberToObject(lb, "imbalance_before", imbalance_first); /* first frame */
      cJSON_AddNumberToObject(lb, "imbalance_after", imbalance_balanced);
      cJSON_AddNumberToObject(lb, "moved", moved);
      cJSON_AddNumberToObject(lb, "bytes_sent_rank0", (double)balance_bytes);
      cJSON_AddNumberToObject(lb, "loaded_from_store", loaded_all);
      cJSON_AddNumberToObject(lb, "cuts", cuts);
    }
    cJSON_AddNumberToObject(j, "bytes_sent_max", (double)bytes_max); /* compositing, first render of each frame */
    cJSON_AddNumberToObject(j, "bytes_sent_mean", spread ? (double)bytes_sum / mpi->size : 0);
    cJSON_AddBoolToObject(j, "reference", reference);
    if (!reference) {
      cJSON_AddBoolToObject(j, "from_store", from_store);
      cJSON_AddNumberToObject(j, "supervoxels", sv_source_layout(src)->n);
    }
    cJSON_AddNumberToObject(j, "supervoxels_drawn", total.supervoxels_drawn);
    cJSON_AddNumberToObject(j, "supervoxels_transparent", total.supervoxels_transparent);
    cJSON_AddNumberToObject(j, "supervoxels_offscreen", total.supervoxels_offscreen);
    cJSON_AddNumberToObject(j, "rays", (double)total.rays);
    cJSON_AddNumberToObject(j, "samples", (double)total.samples);
    cJSON_AddNumberToObject(j, "skipped", (double)total.skipped);
    cJSON_AddNumberToObject(j, "terminated", (double)total.terminated);
    cJSON_AddNumberToObject(j, "pixels_cast", (double)total.pixels_cast);
    cJSON_AddNumberToObject(j, "pixels_interpolated", (double)total.pixels_interpolated);
    cJSON_AddNumberToObject(j, "surface_triangles", (double)surface_triangles);
    /* the cast's time per sample, of the frame and of all the cores that cast it */
    const double cores = (double)omp_get_max_threads() * (spread ? mpi->size : 1);
    cJSON_AddNumberToObject(j, "ns_per_sample", total.samples > 0 ? 1e9 * t_cast / (double)total.samples : 0);
    cJSON_AddNumberToObject(j, "core_ns_per_sample", total.samples > 0 ? 1e9 * t_cast * cores / (double)total.samples : 0);
    cJSON *tm = cJSON_AddObjectToObject(j, "seconds");
    cJSON_AddNumberToObject(tm, "read", sum.seconds.read);
    cJSON_AddNumberToObject(tm, "load", sum.seconds.fingerprint + sum.seconds.load);
    cJSON_AddNumberToObject(tm, "resample", sum.seconds.resample);
    cJSON_AddNumberToObject(tm, "gradients", sum.seconds.gradients);
    cJSON_AddNumberToObject(tm, "bono", sum.seconds.bono);
    cJSON_AddNumberToObject(tm, "store", sum.seconds.store);
    cJSON_AddNumberToObject(tm, "surfaces", t_surfaces);
    cJSON_AddNumberToObject(tm, "before_render", before);
    cJSON_AddNumberToObject(tm, "render", t_render);
    cJSON_AddNumberToObject(tm, "render_first", t_first);
    cJSON_AddNumberToObject(tm, "cast", t_cast);
    cJSON_AddNumberToObject(tm, "composite", spread ? cs_total.seconds : t_comp);
    cJSON_AddNumberToObject(tm, "exchange", cs_total.seconds_exchange);
    cJSON_AddNumberToObject(tm, "rebalance", t_balance);
    cJSON_AddNumberToObject(tm, "write", t_write);
    cJSON_AddNumberToObject(tm, "total", sv_time_now() - t0);
    char *text = cJSON_Print(j);
    puts(text);
    free(text);
    cJSON_Delete(j);
  } else {
    printf("%s: %d frame(s) of %dx%d, field '%s' over [%.6g, %.6g]%s\n", out, frames, wh[0], wh[1], field, lo, hi,
           reference                                                   ? ", reference (through the cells)"
           : sv_source_last(src)->origin == SV_ORIGIN_STORE ? ", volume from the store"
                                                                       : "");
    if (surface_triangles)
      printf("surfaces     %lld triangles, extracted in %.3f s\n", (long long)surface_triangles, t_surfaces);
    printf("time         before rendering %.3f s, render %.3f s (%.1f ms per frame), write %.3f s\n", before,
           t_render, 1e3 * t_render / frames, t_write);
    if (!reference)
      printf("supervoxels  %d drawn, %d transparent, %d off screen; %lld rays, %lld samples, %lld jumps, %lld stopped early\n",
             total.supervoxels_drawn, total.supervoxels_transparent, total.supervoxels_offscreen, (long long)total.rays,
             (long long)total.samples, (long long)total.skipped, (long long)total.terminated);
  }
done:
  sv_movie_abort(&movie);
  sv_camera_path_free(&path);
  cli_inputs_free(&in);
  free(rgba);
  free(rgb);
  sv_transfer_destroy(&tf);
  sv_mesh_destroy(&mesh);
  sv_frame_destroy(&frame);
  sv_scene_destroy(&scene);
  sv_source_destroy(&src);
  sv_store_close(&store);
  return status;
}
