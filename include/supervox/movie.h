/* supervox: movies (.mp4: H.264; .webm: VP9) written frame by frame through Debian's ffmpeg
 * program, atomically (into a temporary file beside the target, renamed when ffmpeg has
 * finished well). Frames are RGB floats as sv_image_write takes them, stored as 8 bits in
 * 4:2:0 YUV; a side of odd length is padded by one row or column of black (4:2:0 needs even
 * sides). Not collective; one handle per thread. */
#pragma once

#include "supervox/status.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct sv_movie sv_movie;

/* 1 when path names a movie (.mp4, .webm, any case), else 0. */
SV_API int sv_movie_is_movie(const char *path);
/* SV_OK when the ffmpeg program runs and has path's encoder: for checking an output before the
 * work; SV_ERR_EXTERNAL naming what is missing otherwise. Writes nothing. */
SV_API sv_status sv_movie_check(const char *path);
/* Starts ffmpeg writing frames of width x height at fps (0 < fps <= 240) into path. */
SV_API sv_status sv_movie_open(const char *path, int width, int height, double fps, sv_movie **out);
/* Appends a frame: width x height RGB floats, row by row from the top. */
SV_API sv_status sv_movie_frame(sv_movie *m, const float *rgb);
/* Ends the movie, waits for ffmpeg and renames the file into place; frees *m in every case. A
 * failure (ffmpeg's own message in it) leaves an earlier file of that name as it was. */
SV_API sv_status sv_movie_close(sv_movie **m);
/* Stops ffmpeg and removes the temporary file; frees *m. Accepts NULL. */
SV_API void sv_movie_abort(sv_movie **m);

#ifdef __cplusplus
}
#endif
