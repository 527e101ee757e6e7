/* The pipeline (pipeline.h) at 1..4 ranks: sources from files and from memory give the volume a
 * single process resamples; the store is hit, missed and rebuilt when damaged; a new step or
 * field of a mapped mesh is a gather with the same values; the resident cache answers a second
 * source; a frame over ranks gives the single process's image within 1/255. */
#include "supervox/gen.h"
#include "supervox/pipeline.h"

#include "test_mpi_util.h"

#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

enum { SIZE = 96 };

/* Rank r's blocks of v against the same supervoxels of the single-process volume ref, bit for
 * bit (NaN where inactive on both sides). Returns the samples that differ. */
static int64_t differ(const sv_volume *v, const sv_volume *ref)
{
  int64_t bad = 0;
  for (int b = 0; b < v->nblocks; ++b) {
    const int w = sv_volume_block_of(ref, v->blocks[b].supervoxel);
    if (w < 0)
      return -1;
    const int32_t *d = v->layout->sv[v->blocks[b].supervoxel].dims;
    const int64_t n = (int64_t)d[0] * d[1] * d[2];
    for (int64_t i = 0; i < n; ++i) {
      const float a = v->blocks[b].values[i], c = ref->blocks[w].values[i];
      bad += !(a == c || (a != a && c != c));
    }
  }
  return bad;
}

static void options(sv_source_options *o, const char *field)
{
  sv_source_options_init(o);
  o->field = field;
  o->layout.resolution[0] = o->layout.resolution[1] = o->layout.resolution[2] = 40;
  o->distribution = SV_DISTRIBUTE_REPLICATE;
}

/* The single-process volume of a file's step and field, as a new reference. */
static sv_volume *alone(const char *path, const char *field, int step)
{
  sv_source_options o;
  options(&o, field);
  sv_source *s = NULL;
  const sv_volume *v = NULL;
  REQUIRE_OK(sv_source_create_file(MPI_COMM_NULL, path, &o, &s));
  REQUIRE_OK(sv_source_volume(s, step, &v));
  sv_volume *keep = sv_volume_retain(v);
  sv_source_destroy(&s); /* the retained volume outlives its source */
  return keep;
}

static void file_steps_and_fields(const char *pvd)
{
  sv_volume *ref0 = alone(pvd, "smooth", 0), *ref1 = alone(pvd, "smooth", 1), *blob = alone(pvd, "blob", 1);
  sv_source_options o;
  options(&o, "smooth");
  sv_source *s = NULL;
  const sv_volume *v = NULL;
  REQUIRE_OK(sv_source_create_file(MPI_COMM_WORLD, pvd, &o, &s));
  CHECK(sv_source_steps(s) == 2, "%d steps", sv_source_steps(s));
  REQUIRE_OK(sv_source_volume(s, 0, &v));
  CHECK(sv_source_last(s)->origin == SV_ORIGIN_RESAMPLED, "origin %s", sv_origin_name(sv_source_last(s)->origin));
  CHECK(differ(v, ref0) == 0, "step 0 over %d ranks is not the single process's", size);
  CHECK(sv_source_last(s)->seconds.resample > 0, "no resampling time reported");
  REQUIRE_OK(sv_source_volume(s, 1, &v));
  CHECK(sv_source_last(s)->origin == SV_ORIGIN_GATHERED, "step 1: origin %s", sv_origin_name(sv_source_last(s)->origin));
  CHECK(differ(v, ref1) == 0, "step 1 through the map is not step 1 resampled");
  REQUIRE_OK(sv_source_select(s, "blob", -1));
  REQUIRE_OK(sv_source_volume(s, 1, &v));
  CHECK(sv_source_last(s)->origin == SV_ORIGIN_GATHERED, "blob: origin %s", sv_origin_name(sv_source_last(s)->origin));
  CHECK(differ(v, blob) == 0, "another field through the map is not that field resampled");
  CHECK(!strcmp(v->field, "blob"), "field %s", v->field);
  REQUIRE_OK(sv_source_volume(s, 1, &v)); /* nothing changed */
  CHECK(sv_source_last(s)->origin == SV_ORIGIN_RESIDENT, "again: origin %s", sv_origin_name(sv_source_last(s)->origin));
  CHECK(sv_source_volume(s, 2, &v) == SV_ERR_ARG, "step 2 of 2 accepted");
  CHECK(sv_source_select(s, "", -1) == SV_ERR_ARG, "an empty field name accepted");
  sv_source_destroy(&s);
  sv_volume_destroy(&ref0);
  sv_volume_destroy(&ref1);
  sv_volume_destroy(&blob);
}

/* The data file of the store's only entry. */
static int entry_data(const char *store, char *buf, size_t cap)
{
  char cmd[512];
  snprintf(cmd, sizeof cmd, "ls -d %s/entries/*/volume.svs 2>/dev/null | head -1", store);
  FILE *p = popen(cmd, "r");
  const int ok = p && fgets(buf, (int)cap, p) != NULL;
  if (p)
    pclose(p);
  buf[strcspn(buf, "\n")] = 0;
  return ok && *buf;
}

static sv_origin store_run(const char *vtu, const char *dir, const sv_volume *ref)
{
  sv_store_options so;
  sv_store_options_init(&so);
  so.dir = dir;
  sv_store *store = NULL;
  REQUIRE_OK(sv_store_open(&so, &store));
  sv_source_options o;
  options(&o, "smooth");
  o.store = store;
  sv_source *s = NULL;
  const sv_volume *v = NULL;
  REQUIRE_OK(sv_source_create_file(MPI_COMM_WORLD, vtu, &o, &s));
  sv_store_close(&store); /* the source holds its own reference */
  REQUIRE_OK(sv_source_volume(s, 0, &v));
  CHECK(differ(v, ref) == 0, "a volume through the store is not the single process's");
  const sv_origin origin = sv_source_last(s)->origin;
  sv_source_destroy(&s);
  MPI_Barrier(MPI_COMM_WORLD);
  return origin;
}

static void store_hit_miss_damaged(const char *vtu)
{
  const char *dir = "pipeline_store";
  if (rank == 0)
    (void)!system("rm -rf pipeline_store");
  MPI_Barrier(MPI_COMM_WORLD);
  sv_volume *ref = alone(vtu, "smooth", 0);
  CHECK(store_run(vtu, dir, ref) == SV_ORIGIN_RESAMPLED, "an empty store was hit");
  CHECK(store_run(vtu, dir, ref) == SV_ORIGIN_STORE, "the store was missed the second time");
  char data[1024] = "";
  if (rank == 0 && entry_data(dir, data, sizeof data)) { /* a flipped byte in the middle */
    struct stat sb;
    stat(data, &sb);
    FILE *f = fopen(data, "r+b");
    fseek(f, sb.st_size / 2, SEEK_SET);
    fputs("XYZ", f);
    fclose(f);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  CHECK(store_run(vtu, dir, ref) == SV_ORIGIN_RESAMPLED, "a damaged entry was used");
  CHECK(store_run(vtu, dir, ref) == SV_ORIGIN_STORE, "the damaged entry was not rebuilt");
  sv_volume_destroy(&ref);
}

static void cache(const char *vtu)
{
  sv_cache *c = NULL;
  REQUIRE_OK(sv_cache_create((size_t)1 << 30, &c));
  sv_source_options o;
  options(&o, "smooth");
  o.cache = c;
  sv_source *a = NULL, *b = NULL;
  const sv_volume *va = NULL, *vb = NULL;
  REQUIRE_OK(sv_source_create_file(MPI_COMM_WORLD, vtu, &o, &a));
  REQUIRE_OK(sv_source_volume(a, 0, &va));
  CHECK(sv_source_last(a)->origin == SV_ORIGIN_RESAMPLED, "a: origin %s", sv_origin_name(sv_source_last(a)->origin));
  REQUIRE_OK(sv_source_create_file(MPI_COMM_WORLD, vtu, &o, &b));
  REQUIRE_OK(sv_source_volume(b, 0, &vb));
  CHECK(sv_source_last(b)->origin == SV_ORIGIN_RESIDENT, "b: origin %s", sv_origin_name(sv_source_last(b)->origin));
  CHECK(va == vb, "the resident volume is not the one made");
  CHECK(sv_source_last(b)->seconds.read == 0 && sv_source_last(b)->seconds.resample == 0, "a resident volume read or resampled");
  sv_cache_stats cs;
  sv_cache_stats_get(c, &cs);
  CHECK(cs.volumes == 1 && cs.hits == 1 && cs.bytes > 0 && cs.bytes <= cs.budget, "%d volumes, %lld hits, %zu bytes",
        cs.volumes, (long long)cs.hits, cs.bytes);
  sv_cache_destroy(&c); /* the sources keep it */
  sv_source_destroy(&a);
  sv_source_destroy(&b);
  /* a budget smaller than one volume keeps nothing */
  REQUIRE_OK(sv_cache_create(16, &c));
  o.cache = c;
  REQUIRE_OK(sv_source_create_file(MPI_COMM_WORLD, vtu, &o, &a));
  REQUIRE_OK(sv_source_volume(a, 0, &va));
  REQUIRE_OK(sv_source_create_file(MPI_COMM_WORLD, vtu, &o, &b));
  REQUIRE_OK(sv_source_volume(b, 0, &vb));
  CHECK(sv_source_last(b)->origin == SV_ORIGIN_RESAMPLED, "over budget: origin %s",
        sv_origin_name(sv_source_last(b)->origin));
  sv_cache_stats_get(c, &cs);
  CHECK(cs.volumes == 0 && cs.bytes == 0, "over budget: %d volumes kept", cs.volumes);
  sv_source_destroy(&a);
  sv_source_destroy(&b);
  sv_cache_destroy(&c);
}

/* A mesh in memory (the whole mesh on every rank) against the file it was written to. */
static void memory(const char *vtu)
{
  sv_gen_options g;
  sv_gen_options_init(&g);
  g.cells = 3000;
  sv_mesh *m = NULL;
  REQUIRE_OK(sv_gen_mesh(&g, 0.0, &m));
  sv_volume *ref = alone(vtu, "smooth", 0);
  sv_source_options o;
  options(&o, "smooth");
  sv_source *s = NULL;
  const sv_volume *v = NULL;
  REQUIRE_OK(sv_source_create_mesh(MPI_COMM_NULL, m, "box", &o, &s));
  REQUIRE_OK(sv_source_volume(s, 0, &v));
  CHECK(differ(v, ref) == 0, "a mesh in memory is not its file");
  REQUIRE_OK(sv_gen_fields(&g, m, 1.0)); /* the simulation moves on */
  REQUIRE_OK(sv_source_set_mesh(s, m, 1.0));
  REQUIRE_OK(sv_source_volume(s, 0, &v));
  CHECK(sv_source_last(s)->origin == SV_ORIGIN_GATHERED, "origin %s", sv_origin_name(sv_source_last(s)->origin));
  CHECK(sv_source_last(s)->time == 1.0, "time %g", sv_source_last(s)->time);
  sv_source *fresh = NULL;
  const sv_volume *w = NULL;
  REQUIRE_OK(sv_source_create_mesh(MPI_COMM_NULL, m, "box", &o, &fresh));
  REQUIRE_OK(sv_source_volume(fresh, 0, &w));
  CHECK(differ(v, w) == 0, "the gathered step is not the step resampled");
  CHECK(differ(v, ref) > 0, "the new step has the old values");
  sv_source_destroy(&fresh);
  /* a new mesh object of the same cells, the old one freed at once: still a gather */
  sv_mesh *m2 = NULL;
  REQUIRE_OK(sv_gen_mesh(&g, 0.0, &m2));
  REQUIRE_OK(sv_source_set_mesh(s, m2, 2.0));
  sv_mesh_destroy(&m);
  CHECK(sv_source_mesh(s) == NULL, "the replaced mesh is still given out");
  REQUIRE_OK(sv_source_volume(s, 0, &v));
  CHECK(sv_source_last(s)->origin == SV_ORIGIN_GATHERED, "a new mesh of the same cells: origin %s",
        sv_origin_name(sv_source_last(s)->origin));
  CHECK(differ(v, ref) == 0, "the step-0 values through the map of a freed mesh");
  CHECK(sv_source_mesh(s) == m2, "the mesh of the last volume");
  /* the same object with its points moved in place: mapped again, not gathered through a stale map */
  for (int64_t p = 0; p < m2->npoints; ++p)
    m2->points[3 * p] += 0.25;
  REQUIRE_OK(sv_source_set_mesh(s, m2, 3.0));
  REQUIRE_OK(sv_source_volume(s, 0, &v));
  CHECK(sv_source_last(s)->origin == SV_ORIGIN_RESAMPLED, "cells moved in place: origin %s",
        sv_origin_name(sv_source_last(s)->origin));
  REQUIRE_OK(sv_source_create_mesh(MPI_COMM_NULL, m2, "box", &o, &fresh));
  REQUIRE_OK(sv_source_volume(fresh, 0, &w));
  CHECK(differ(v, w) == 0, "the moved mesh is not what a new source makes of it");
  sv_source_destroy(&fresh);
  sv_source_destroy(&s);
  sv_volume_destroy(&ref);
  sv_mesh_destroy(&m2);
  /* bad options are said, not used */
  o.field = NULL;
  CHECK(sv_source_create_mesh(MPI_COMM_NULL, m, "box", &o, &s) == SV_ERR_ARG, "no mesh accepted");
  CHECK(sv_source_create_file(MPI_COMM_NULL, vtu, &o, &s) == SV_ERR_ARG && !s, "no field accepted");
  options(&o, "smooth");
  o.leaf = 3;
  CHECK(sv_source_create_file(MPI_COMM_NULL, vtu, &o, &s) == SV_ERR_ARG, "leaf 3 accepted");
  options(&o, "smooth");
  o.tol = NAN;
  CHECK(sv_source_create_file(MPI_COMM_NULL, vtu, &o, &s) == SV_ERR_ARG, "a NaN tolerance accepted");
  options(&o, "no-such-field");
  REQUIRE_OK(sv_source_create_file(MPI_COMM_NULL, vtu, &o, &s));
  CHECK(sv_source_volume(s, 0, &v) != SV_OK && strstr(sv_last_error(), "no-such-field"), "a missing field: %s",
        sv_last_error());
  sv_source_destroy(&s);
}

/* The image of a frame over the ranks against one process's, at rank 0. */
static void frames(const char *pvtu)
{
  sv_source_options o;
  options(&o, "smooth");
  o.distribution = SV_DISTRIBUTE_METIS;
  sv_source *s = NULL;
  const sv_volume *v = NULL;
  REQUIRE_OK(sv_source_create_file(MPI_COMM_WORLD, pvtu, &o, &s));
  REQUIRE_OK(sv_source_volume(s, 0, &v));
  sv_transfer *tf = NULL;
  const double cx[2] = {v->range[0], v->range[1]}, ox[2] = {v->range[0], v->range[1]};
  const float rgb[6] = {0, 0, 1, 1, 0, 0}, a[2] = {0.1f, 0.9f};
  REQUIRE_OK(sv_transfer_create(cx, rgb, 2, ox, a, 2, 0.1, v->range[0], v->range[1], &tf));
  sv_camera cam;
  sv_camera_fit(sv_source_layout(s)->bounds, 30, 20, 30, SIZE, SIZE, &cam);
  float *img = calloc(4 * SIZE * SIZE, sizeof *img), *ref = calloc(4 * SIZE * SIZE, sizeof *ref);
  for (int comp = 0; comp < 2; ++comp) {
    sv_frame_options fo;
    sv_frame_options_init(&fo);
    fo.compositing = comp ? SV_PAR_BINARY_SWAP : SV_PAR_DIRECT_SEND;
    fo.rebalance = !comp;
    sv_frame *f = NULL;
    if (comp) { /* binary swap needs boxes of supervoxels per rank */
      sv_source_destroy(&s);
      o.ownership = SV_PAR_KD;
      REQUIRE_OK(sv_source_create_file(MPI_COMM_WORLD, pvtu, &o, &s));
      REQUIRE_OK(sv_source_volume(s, 0, &v));
    }
    REQUIRE_OK(sv_frame_create(MPI_COMM_WORLD, &fo, &f));
    sv_frame_stats st;
    REQUIRE_OK(sv_frame_render(f, s, tf, &cam, img, &st));
    REQUIRE_OK(sv_frame_render(f, s, tf, &cam, img, &st)); /* again: the balance it found holds */
    if (rank == 0) {
      sv_source_options oa = o;
      oa.ownership = SV_PAR_ROUND_ROBIN;
      sv_source *sa = NULL;
      const sv_volume *va = NULL;
      sv_frame *fa = NULL;
      REQUIRE_OK(sv_source_create_file(MPI_COMM_NULL, pvtu, &oa, &sa));
      REQUIRE_OK(sv_source_volume(sa, 0, &va));
      REQUIRE_OK(sv_frame_create(MPI_COMM_NULL, &fo, &fa));
      REQUIRE_OK(sv_frame_render(fa, sa, tf, &cam, ref, NULL));
      double worst = 0, sum = 0;
      for (int i = 0; i < 4 * SIZE * SIZE; ++i) {
        worst = fmax(worst, fabs((double)img[i] - ref[i]));
        sum += ref[i];
      }
      CHECK(worst <= 1.0 / 255, "%s over %d ranks: %.3g from one process", comp ? "binary swap" : "direct send", size,
            worst);
      CHECK(sum > 100, "an empty reference image (%g)", sum);
      sv_frame_destroy(&fa);
      sv_source_destroy(&sa);
    }
    sv_frame_destroy(&f);
  }
  sv_frame_options fo;
  sv_frame_options_init(&fo);
  fo.root = size;
  sv_frame *f = NULL;
  CHECK(sv_frame_create(MPI_COMM_WORLD, &fo, &f) == (size > 1 ? SV_ERR_ARG : SV_OK), "root %d of %d ranks", size, size);
  sv_frame_destroy(&f);
  free(img);
  free(ref);
  sv_transfer_destroy(&tf);
  sv_source_destroy(&s);
}

int main(int argc, char **argv)
{
  mpi_test_start(&argc, &argv);
  CHECK(!strcmp(sv_version(), SV_VERSION_EXPECTED), "version %s", sv_version());
  char vtu[64], pvd[64], pvtu[64];
  snprintf(vtu, sizeof vtu, "pipeline_box_%d.vtu", size);
  snprintf(pvd, sizeof pvd, "pipeline_box_%d.pvd", size);
  snprintf(pvtu, sizeof pvtu, "pipeline_box_%d.pvtu", size);
  if (rank == 0) {
    sv_gen_options g;
    sv_gen_options_init(&g);
    g.cells = 3000;
    REQUIRE_OK(sv_gen_write(&g, vtu, SV_VTU_APPENDED));
    g.pieces = 3;
    g.overlap = 1;
    REQUIRE_OK(sv_gen_write(&g, pvtu, SV_VTU_APPENDED));
    g.steps = 2;
    REQUIRE_OK(sv_gen_write(&g, pvd, SV_VTU_APPENDED));
  }
  MPI_Barrier(MPI_COMM_WORLD);
  file_steps_and_fields(pvd);
  store_hit_miss_damaged(vtu);
  cache(vtu);
  memory(vtu);
  frames(pvtu);
  return mpi_test_end();
}
