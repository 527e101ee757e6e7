/* Camera paths: key frames parsed from text (errors naming the key and the item), the camera at
 * each key exactly the key's, two keys a straight line at constant speed, three keys a curve
 * through the middle one at its t, parts not given taken from the previous key (the first's
 * from the base camera), and the field of view linear between keys. */
#include "supervox/camera_path.h"

#include "test_util.h"

#include <string.h>

static sv_status parse_fails(const char *text, const char *says)
{
  sv_camera_path p;
  const sv_status st = sv_camera_path_parse(text, &p);
  CHECK(st == SV_ERR_ARG && strstr(sv_last_error(), says), "'%s': %s (want '%s')", text,
        st == SV_OK ? "accepted" : sv_last_error(), says);
  if (st == SV_OK)
    sv_camera_path_free(&p);
  return st;
}

static double dist(const double a[3], const double b[3])
{
  return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

int main(void)
{
  const sv_camera base = {{0, -5, 0}, {0, 0, 0}, {0, 0, 1}, 30, 0, 64, 48};
  sv_camera_path p;
  sv_camera c;

  /* two keys: a straight line at constant speed, at passes through unchanged, fov linear */
  REQUIRE_OK(sv_camera_path_parse("eye=4,0,0 fov=20; eye=0,4,0 fov=40", &p));
  CHECK(p.n == 2 && p.keys[0].t == 0 && p.keys[1].t == 1, "%d keys at %g, %g", p.n, p.keys[0].t,
        p.n > 1 ? p.keys[1].t : -1);
  for (int i = 0; i <= 4; ++i) {
    const double s = i / 4.0, want[3] = {4 * (1 - s), 4 * s, 0};
    REQUIRE_OK(sv_camera_path_at(&p, &base, s, &c));
    CHECK(dist(c.eye, want) < 1e-12 && dist(c.at, base.at) == 0 && fabs(c.fov - (20 + 20 * s)) < 1e-12 &&
              c.width == 64 && c.height == 48,
          "s %g: eye %g,%g,%g fov %g", s, c.eye[0], c.eye[1], c.eye[2], c.fov);
  }
  REQUIRE_OK(sv_camera_path_at(&p, &base, 7, &c)); /* beyond the ends: the end */
  CHECK(dist(c.eye, (double[3]){0, 4, 0}) == 0, "s 7 is the last key");
  sv_camera_path_free(&p);

  /* three keys with t: the middle key's camera at its t exactly, a smooth curve (not the chord)
   * between, the first key's missing parts from the base camera, later ones from the key before */
  REQUIRE_OK(sv_camera_path_parse("t=0 eye=4,0,1; t=0.25 eye=0,4,1 at=0,0,0.5 up=0,0,1;t=1 eye=-4,0,1;", &p));
  CHECK(p.n == 3, "%d keys (a trailing ';' is no key)", p.n);
  REQUIRE_OK(sv_camera_path_at(&p, &base, 0.25, &c));
  CHECK(dist(c.eye, (double[3]){0, 4, 1}) == 0 && dist(c.at, (double[3]){0, 0, 0.5}) == 0, "the middle key exactly");
  REQUIRE_OK(sv_camera_path_at(&p, &base, 0, &c));
  CHECK(dist(c.at, base.at) == 0 && dist(c.up, base.up) == 0 && c.fov == base.fov, "key 1 from the base camera");
  REQUIRE_OK(sv_camera_path_at(&p, &base, 1, &c));
  CHECK(dist(c.at, (double[3]){0, 0, 0.5}) == 0 && dist(c.eye, (double[3]){-4, 0, 1}) == 0,
        "key 3 keeps key 2's look-at point");
  REQUIRE_OK(sv_camera_path_at(&p, &base, 0.625, &c)); /* halfway from key 2 to key 3: bowed outwards */
  const double chord_mid[3] = {-2, 2, 1};
  CHECK(dist(c.eye, chord_mid) > 0.1 && hypot(c.eye[0], c.eye[1]) > hypot(chord_mid[0], chord_mid[1]),
        "a curve through the keys, not their chord: eye %g,%g,%g", c.eye[0], c.eye[1], c.eye[2]);
  double prev = -1, jump = 0; /* continuous: small steps give small moves */
  for (int i = 0; i <= 400; ++i) {
    REQUIRE_OK(sv_camera_path_at(&p, &base, i / 400.0, &c));
    static double last[3];
    if (prev >= 0)
      jump = fmax(jump, dist(c.eye, last));
    memcpy(last, c.eye, sizeof last);
    prev = i;
  }
  CHECK(jump < 0.1, "largest move between 1/400 steps: %g", jump);
  sv_camera_path_free(&p);

  /* one key: that camera at every s */
  REQUIRE_OK(sv_camera_path_parse("eye=1,2,3", &p));
  REQUIRE_OK(sv_camera_path_at(&p, &base, 0.5, &c));
  CHECK(dist(c.eye, (double[3]){1, 2, 3}) == 0 && dist(c.at, base.at) == 0, "one key");
  sv_camera_path_free(&p);

  /* a camera that cannot look (up along the view) is said */
  REQUIRE_OK(sv_camera_path_parse("eye=0,0,5 up=0,0,1", &p));
  CHECK(sv_camera_path_at(&p, &base, 0, &c) == SV_ERR_ARG, "up along the view: %s", sv_last_error());
  sv_camera_path_free(&p);

  /* bad text */
  parse_fails("", "no key frames");
  parse_fails(" ; ;", "no key frames");
  parse_fails("eye=1,2", "key 1: eye must be X,Y,Z");
  parse_fails("eye=1,2,3 ; eye=1,2,x", "key 2: eye must be X,Y,Z");
  parse_fails("eye=1,2,3,4", "eye must be X,Y,Z");
  parse_fails("eye=1,2,nan", "eye must be X,Y,Z");
  parse_fails("eye=1,2,3 fov=180", "fov 180 is not in [0.01, 179]");
  parse_fails("eye=1,2,3 fov=1e-9", "fov 1e-09 is not in [0.01, 179]");
  parse_fails("t=-1e308 eye=1,2,3; t=1e308 eye=3,2,1", "is no span");
  parse_fails("t=0 eye=1,2,3; t=1e-320 eye=3,2,1; t=1 eye=1,1,1", "too close to key 1's");
  parse_fails("eye=1,2,3 zoom=2", "unknown item 'zoom'");
  parse_fails("eye", "not name=value");
  parse_fails("eye=1,2,3 eye=1,2,3", "eye given twice");
  parse_fails("t=0 eye=1,2,3; eye=3,2,1", "t on 1 of 2 keys");
  parse_fails("t=0.5 eye=1,2,3; t=0.5 eye=3,2,1", "t of key 2 (0.5) is not after key 1's");
  CHECK(sv_camera_path_parse(NULL, &p) == SV_ERR_ARG, "NULL text");
  TEST_END();
}
