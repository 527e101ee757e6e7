#!/usr/bin/python3
"""Camera paths and movies as a user meets them: the frames of a path are, at its keys, the
pictures of those cameras bit for bit; a movie (.mp4, .webm) decoded back with FFmpeg has every
frame, in order, each within a stated error of the same frame written as PNG; a time series and
a camera path together; the control file's key frames; the --json record replays a path; and
clear errors (a bad path, a path whose camera cannot look, no ffmpeg) that leave an earlier movie
as it was.

usage: test_animation.py SUPERVOX WORKDIR
"""
import json
import os
import shutil
import sys

from cli_util import check, compare, finish, run


def probe(path):
    """(codec, width, height, frames decoded) by ffprobe."""
    r = run('ffprobe', '-v', 'error', '-count_frames', '-select_streams', 'v:0', '-show_entries',
            'stream=codec_name,width,height,nb_read_frames', '-of', 'json', path)
    if r.returncode != 0:
        check(False, 'ffprobe %s: %s' % (path, r.stderr))
        return None, 0, 0, 0
    s = json.loads(r.stdout)['streams'][0]
    return s['codec_name'], s['width'], s['height'], int(s['nb_read_frames'])


def decode(path, prefix, size):
    """The movie's frames as PNG (cropped to size: an odd side was padded), prefix_001.png ..."""
    r = run('ffmpeg', '-v', 'error', '-y', '-i', path, '-vf', 'format=rgb24,crop=%d:%d:0:0' % size,
            prefix + '_%03d.png')
    check(r.returncode == 0, 'decode %s: %s' % (path, r.stderr))
    return sorted(f for f in os.listdir('.') if f.startswith(prefix + '_') and f.endswith('.png'))


def in_order(sv, decoded, frames, what, tolerance):
    """Each decoded frame nearest its own PNG frame, within tolerance (RMSE), and nearer it than
    the frames before and after it (the order kept)."""
    check(len(decoded) == len(frames), '%s: %d frames decoded, %d written' % (what, len(decoded), len(frames)))
    worst = 0
    for i, (d, f) in enumerate(zip(decoded, frames)):
        own = compare(sv, d, f)['rmse']
        worst = max(worst, own)
        for j in (i - 1, i + 1):
            if 0 <= j < len(frames):
                other = compare(sv, d, frames[j])['rmse']
                check(own < other, '%s: decoded frame %d is nearer PNG frame %d (%g) than its own (%g)' %
                      (what, i, j, other, own))
    check(worst <= tolerance, '%s: decoded frames within RMSE %g of the PNG frames, worst %g' %
          (what, tolerance, worst))
    return worst


def main():
    sv, work = (os.path.abspath(a) for a in sys.argv[1:3])
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    os.chdir(work)
    run(sv, 'gen', '--shape', 'box', '--cells', '8000', '-o', 'box.vtu')
    base = ['render', 'box.vtu', '-f', 'smooth', '-r', '32', '--size', '64x48', '--range', '-1,1', '--no-store',
            '--opacity', '-1:0,0:0.05,1:0.9']
    keys = 'eye=3,-2,1.5 at=0.5,0.5,0.5; eye=-2,-2,2; eye=-2,3,1 fov=40'

    # the frames of a path: at the keys the pictures of those cameras, bit for bit
    r = run(sv, *base, '--frames', 3, '--camera-path', keys, '-o', 'path.png', '--json')
    check(r.returncode == 0, 'a camera path: ' + r.stderr)
    record = json.loads(r.stdout) if r.returncode == 0 else {}
    for i, cam in enumerate((['--eye', '3,-2,1.5', '--at', '0.5,0.5,0.5'], ['--eye', '-2,-2,2', '--at', '0.5,0.5,0.5'],
                             ['--eye', '-2,3,1', '--at', '0.5,0.5,0.5', '--fov', 40])):
        run(sv, *base, *cam, '-o', 'key%d.png' % i)
        c = compare(sv, 'key%d.png' % i, 'path_%04d.png' % i)
        check(c['max'] == 0, 'frame %d of the path against its key camera: %s' % (i, c))
    check(compare(sv, 'path_0000.png', 'path_0001.png')['rmse'] > 0.01, 'the path does not move the camera')
    # the record replays the path
    with open('path.json', 'w') as f:
        json.dump(record, f)
    r = run(sv, 'render', '--replay', 'path.json', '-o', 'replayed.png')
    check(r.returncode == 0 and compare(sv, 'path_0001.png', 'replayed_0001.png')['max'] == 0,
          'a replayed path: ' + r.stderr)

    # a movie: every frame, in order, each within RMSE 0.02 of the PNG frame (H.264 at CRF 18,
    # 4:2:0 colour)
    n = 8
    r = run(sv, *base, '--frames', n, '--camera-path', keys, '-o', 'seq.png')
    check(r.returncode == 0, 'the PNG frames: ' + r.stderr)
    seq = ['seq_%04d.png' % i for i in range(n)]
    r = run(sv, *base, '--frames', n, '--camera-path', keys, '-o', 'flight.mp4', '--fps', 12)
    check(r.returncode == 0 and not [f for f in os.listdir('.') if '.tmp-' in f], 'a movie: ' + r.stderr)
    codec, w, h, frames = probe('flight.mp4')
    check((codec, w, h, frames) == ('h264', 64, 48, n), 'flight.mp4: %s %dx%d, %d frames' % (codec, w, h, frames))
    rate = run('ffprobe', '-v', 'error', '-select_streams', 'v:0', '-show_entries', 'stream=r_frame_rate', '-of',
               'csv=p=0', 'flight.mp4').stdout.strip()
    check(rate == '12/1', 'flight.mp4 at %s frames a second, not 12' % rate)
    mp4_err = in_order(sv, decode('flight.mp4', 'mp4', (64, 48)), seq, 'mp4', 0.02)

    # .webm (VP9), an odd size (padded to even, cropped back)
    odd = [a if a != '64x48' else '65x47' for a in base]
    r = run(sv, *odd, '--frames', n, '--camera-path', keys, '-o', 'odd.png')
    r = run(sv, *odd, '--frames', n, '--camera-path', keys, '-o', 'flight.webm')
    check(r.returncode == 0, 'a webm: ' + r.stderr)
    codec, w, h, frames = probe('flight.webm')
    check((codec, w, h, frames) == ('vp9', 66, 48, n), 'flight.webm: %s %dx%d, %d frames' % (codec, w, h, frames))
    webm_err = in_order(sv, decode('flight.webm', 'webm', (65, 47)), ['odd_%04d.png' % i for i in range(n)], 'webm',
                        0.03)

    # a time series and a camera path together: one path over every frame of every step
    run(sv, 'gen', '--shape', 'box', '--cells', '4000', '--steps', '3', '-o', 'series.pvd')
    sargs = ['render', 'series.pvd', '-f', 'smooth', '-r', '24', '--size', '48x40', '--range', '-1,1', '--no-store',
             '--time-steps', 'all', '--frames', 2, '--camera-path', 'eye=3,-3,2 at=0.5,0.5,0.5; eye=-3,-3,2; eye=-3,3,2',
             '--time-label']
    r = run(sv, *sargs, '-o', 'series.png')
    check(r.returncode == 0, 'series frames: ' + r.stderr)
    sframes = ['series_t%04d_%04d.png' % (t, f) for t in range(3) for f in range(2)]
    check(all(os.path.exists(f) for f in sframes), 'series frames: %s' % sorted(os.listdir('.')))
    r = run(sv, *sargs, '-o', 'series.mp4')
    check(r.returncode == 0 and probe('series.mp4')[3] == 6, 'a series movie of 3 steps x 2 frames: ' + r.stderr)
    in_order(sv, decode('series.mp4', 'smp4', (48, 40)), sframes, 'series mp4', 0.03)
    # the last frame of the series is the last key's camera on the last step
    run(sv, 'render', 'series.pvd', '-f', 'smooth', '-r', '24', '--size', '48x40', '--range', '-1,1', '--no-store',
        '--step', 2, '--eye', '-3,3,2', '--at', '0.5,0.5,0.5', '--time-label', '-o', 'series_last.png')
    c = compare(sv, 'series_last.png', 'series_t0002_0001.png')
    check(c['max'] == 0, 'the series path ends at its last key on the last step: %s' % c)

    # the control file's key frames are the command line's
    with open('control.json', 'w') as f:
        f.write('''{"datasets": [{"file": "box.vtu", "field": "smooth", "resolution": 32, "images": [
  {"output": "ctl.png", "size": [64, 48], "range": [-1, 1], "no_store": true, "opacity": "-1:0,0:0.05,1:0.9",
   "frames": 3,
   "camera_path": [{"eye": [3, -2, 1.5], "at": [0.5, 0.5, 0.5]}, {"eye": [-2, -2, 2]}, {"eye": [-2, 3, 1], "fov": 40}]}
]}]}''')
    r = run(sv, 'render', 'control.json')
    check(r.returncode == 0 and all(compare(sv, 'path_%04d.png' % i, 'ctl_%04d.png' % i)['max'] == 0 for i in range(3)),
          'key frames of a control file: ' + r.stderr)

    # errors: the path's own (exit 2, before any work), no ffmpeg (exit 1, the earlier movie kept)
    r = run(sv, *base, '--camera-path', 'eye=1,2', '-o', 'bad.png')
    check(r.returncode == 2 and 'key 1: eye must be X,Y,Z' in r.stderr, 'a malformed path: ' + r.stderr)
    r = run(sv, *base, '--camera-path', 'eye=0.5,0.5,5 at=0.5,0.5,0.5', '-o', 'bad.png')
    check(r.returncode == 2 and 'frame 0' in r.stderr and not os.path.exists('bad.png'),
          'a path whose camera looks along up: ' + r.stderr)
    r = run(sv, *base, '--camera-path', 'eye=3,0,1; eye=1e12,0,1', '--frames', 3, '-o', 'far.png')
    check(r.returncode == 2 and 'of 3' in r.stderr and 'diagonal' in r.stderr and not os.path.exists('far_0000.png'),
          'a path whose eye goes beyond what rays resolve: ' + r.stderr)
    with open('mixed.json', 'w') as f:
        f.write('{"datasets": [{"file": "box.vtu", "field": "smooth", "images": [{"output": "m.png", '
                '"camera_path": [{"fov": 30}, 5]}]}]}')
    r = run(sv, 'render', 'mixed.json')
    check(r.returncode == 2 and 'camera_path' in r.stderr, 'key frames mixed with a number: ' + r.stderr)
    r = run(sv, *base, '--reference', '-o', 'ref.mp4')
    check(r.returncode == 2 and 'not movies' in r.stderr, 'a reference movie: ' + r.stderr)
    with open('kept.mp4', 'wb') as f:
        f.write(b'an earlier movie')
    env = dict(os.environ, PATH='/nonexistent')
    r = run(sv, *base, '--frames', 2, '-o', 'kept.mp4', env=env)
    check(r.returncode == 1 and 'ffmpeg' in r.stderr and open('kept.mp4', 'rb').read() == b'an earlier movie' and
          not [f for f in os.listdir('.') if '.tmp-' in f], 'no ffmpeg: %d %s' % (r.returncode, r.stderr))
    r = run(sv, *base, '-o', 'movie.avi')
    check(r.returncode == 2, 'a movie format nothing writes: ' + r.stderr)

    print('decoded against PNG frames: mp4 RMSE <= %.4f, webm <= %.4f' % (mp4_err, webm_err))
    finish()


if __name__ == '__main__':
    main()
