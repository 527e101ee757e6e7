#!/usr/bin/python3
"""supervox serve measured with a real HTTP client, on 127.0.0.1 (issue 15).

For a box mesh (2M cells by default) at each lattice resolution, 512x512, the scene of
render_vs_vtk.py (field smooth, cool-to-warm over [-1, 1], opacity -1:0,0:0,0.5:0.3,1:0.8, unit
0.05): end-to-end latency (request to last byte) of a new viewpoint, of a transfer-function
change and of an interactive frame, one client, K requests each (p50, p99); 8 clients with
their own sessions for SECONDS seconds (p50, p99, throughput, failures, the server's peak
resident memory against its budget); side by side, the bare render's frame time (supervox
render --repeat, in the process), a fresh `supervox render` process from the store (whole
process), and VTK's fixed-point ray caster re-rendering in a warm Python process (median of
its second Render() calls; xvfb-run when there is no display).

usage: tools/bench/serve_bench.py [--cells N] [--resolutions 128,256] [--requests K] [--seconds S]
       [--work DIR] [--no-vtk] [--image-tolerance E [--image-stride N]]
Prints markdown tables for docs/benchmarks.md.
"""
import argparse
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import threading
import time
import urllib.request

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SV = os.path.join(ROOT, 'build', 'tools', 'supervox', 'supervox')
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import render_vs_vtk as rvv  # noqa: E402  (the scene and VTK's side)

OPACITY = '-1:0,0:0,0.5:0.3,1:0.8'
SCENE = {'field': 'smooth', 'at': list(rvv.AT), 'up': list(rvv.UP), 'fov': rvv.FOV, 'size': [512, 512],
         'colormap': 'cool-to-warm', 'range': [-1, 1], 'opacity': OPACITY, 'opacity-unit': rvv.UNIT}
BUDGET = 4 << 30


def eye_at(azimuth_deg):
    """The scene's eye turned about the vertical axis through the look-at point."""
    import math
    dx, dy = rvv.EYE[0] - rvv.AT[0], rvv.EYE[1] - rvv.AT[1]
    a = math.radians(azimuth_deg)
    return [rvv.AT[0] + dx * math.cos(a) - dy * math.sin(a), rvv.AT[1] + dx * math.sin(a) + dy * math.cos(a), rvv.EYE[2]]


def post(base, body, session=None):
    """(status, seconds end to end, headers)."""
    req = urllib.request.Request(base + '/api/render', json.dumps(body).encode(),
                                 headers={'X-Session': session} if session else {})
    t = time.perf_counter()
    try:
        with urllib.request.urlopen(req, timeout=600) as r:
            r.read()
            return r.status, time.perf_counter() - t, dict(r.headers)
    except urllib.error.HTTPError as e:
        e.read()
        return e.code, time.perf_counter() - t, dict(e.headers)


def pct(xs, p):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(p * (len(xs) - 1) + 0.5))] if xs else float('nan')


def rss_mib(pid):
    with open('/proc/%d/status' % pid) as f:
        return int(re.search(r'VmRSS:\s+(\d+)', f.read()).group(1)) / 1024


def series(base, name, k, make):
    """k sequential requests, each one made by make(i): latencies and the render times the server reported."""
    lat, ren = [], []
    for i in range(k):
        status, s, h = post(base, dict(make(i), dataset=name))
        if status != 200:
            sys.exit('%s request %d: %d' % (name, i, status))
        lat.append(s)
        ren.append(float(h['X-Supervox-Seconds-Render']))
    return lat, ren


def concurrent(base, name, seconds, clients, pid):
    stop = time.monotonic() + seconds
    lat, bad, lock, peak = [], [], threading.Lock(), [0.0]

    def client(c):
        i = 0
        while time.monotonic() < stop:
            status, s, _ = post(base, dict(SCENE, dataset=name, eye=eye_at(37 * c + 11 * i)), session='bench-%d' % c)
            with lock:
                (lat if status == 200 else bad).append(s if status == 200 else status)
            i += 1
    threads = [threading.Thread(target=client, args=(c,)) for c in range(clients)]
    for t in threads:
        t.start()
    while any(t.is_alive() for t in threads):
        peak[0] = max(peak[0], rss_mib(pid))
        time.sleep(0.5)
    return lat, bad, peak[0]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--cells', type=int, default=2000000)
    ap.add_argument('--resolutions', default='128,256')
    ap.add_argument('--requests', type=int, default=20)
    ap.add_argument('--seconds', type=float, default=60)
    ap.add_argument('--work', default='/tmp/serve_bench')
    ap.add_argument('--no-vtk', action='store_true')
    ap.add_argument('--image-tolerance', type=float, default=0,
                    help='still frames (requests, the bare and the fresh command) refined in image space at E')
    ap.add_argument('--image-stride', type=int, default=4, help='and the coarse rays every N pixels')
    a = ap.parse_args()
    if a.image_tolerance > 0:
        SCENE['image-tolerance'] = a.image_tolerance
        SCENE['image-stride'] = a.image_stride
    os.makedirs(a.work, exist_ok=True)
    os.chdir(a.work)
    mesh = os.path.join(a.work, 'box_%d.vtu' % a.cells)
    if not os.path.exists(mesh):
        subprocess.run([SV, 'gen', '--shape', 'box', '--cells', str(a.cells), '-o', mesh], check=True, capture_output=True)
    res = [int(r) for r in a.resolutions.split(',')]
    store = os.path.join(a.work, 'store')
    cfg = {'listen': '127.0.0.1:0', 'store': store, 'memory': BUDGET,
           'datasets': {'box%d' % r: {'file': mesh, 'field': 'smooth', 'resolution': r, 'gradients': 'none'}
                        for r in res}}
    with open('bench.json', 'w') as f:
        json.dump(cfg, f)
    log = open('serve.log', 'w+')
    p = subprocess.Popen([SV, 'serve', 'bench.json'], stdout=log, stderr=subprocess.STDOUT)
    rows, conc = [], []
    try:
        base = None
        while base is None and p.poll() is None:
            log.seek(0)
            m = re.search(r'listening on (http://127\.0\.0\.1:\d+)', log.read())
            base = m.group(1) if m else None
            time.sleep(0.1)
        for r in res:
            name = 'box%d' % r
            post(base, dict(SCENE, dataset=name, eye=list(rvv.EYE)))  # the volume: resampled or loaded, once
            k = a.requests  # the viewpoints of an orbit about the vertical through the look-at point, as --frames
            view_lat, view_ren = series(base, name, k, lambda i: dict(SCENE, eye=eye_at(360.0 * i / k)))
            tf_lat, _ = series(base, name, a.requests, lambda i: dict(SCENE, eye=list(rvv.EYE2),
                                                                       opacity='-1:0,0:0,%g:0.3,1:0.8' % (0.3 + 0.01 * i)))
            plain = {key: v for key, v in SCENE.items() if not key.startswith('image-')}  # interactive: its own default
            int_lat, int_ren = series(base, name, k, lambda i: dict(plain, eye=eye_at(360.0 * i / k),
                                                                    quality='interactive'))
            # the bare render (in its process, warm) and a fresh process from the store, same scene
            scene = ['-f', 'smooth', '-r', str(r), '--gradients', 'none', '--store', store, '--size', '512x512',
                     '--eye', ','.join(map(str, rvv.EYE2)), '--at', ','.join(map(str, rvv.AT)),
                     '--up', ','.join(map(str, rvv.UP)), '--fov', str(rvv.FOV), '--colormap', 'cool-to-warm',
                     '--range=-1,1', '--opacity=' + OPACITY, '--opacity-unit', str(rvv.UNIT),
                     '--image-tolerance', str(a.image_tolerance), '--image-stride', str(a.image_stride)]
            # the same orbit's frames in one warm process: each frame's median of 3, averaged
            orbit = [x if x != ','.join(map(str, rvv.EYE2)) else ','.join(map(str, rvv.EYE)) for x in scene]
            bare = json.loads(subprocess.run([SV, 'render', mesh, *orbit, '--frames', str(k), '--orbit', 'z', '--repeat', '3',
                                              '--json', '-o', 'bare.png'], check=True, capture_output=True,
                                             text=True).stdout)['seconds']['render'] / k
            fresh = []
            for _ in range(5):
                t = time.perf_counter()
                subprocess.run([SV, 'render', mesh, *scene, '-o', 'fresh.png'], check=True, capture_output=True)
                fresh.append(time.perf_counter() - t)
            vtk = float('nan')
            if not a.no_vtk:
                cfgv = json.dumps({'colors': rvv.COLORS, 'opacity': rvv.OPACITY, 'unit': rvv.UNIT, 'eye': rvv.EYE,
                                   'eye2': rvv.EYE2, 'at': rvv.AT, 'up': rvv.UP, 'fov': rvv.FOV})
                cmd = ['/usr/bin/python3', '-c', rvv.VTK, mesh, 'smooth', str(r), str(1.0 / (r - 1)), '512', 'vtk.png',
                       'vtk2.png', 'fixed', cfgv]
                if not os.environ.get('DISPLAY') and shutil.which('xvfb-run'):
                    cmd = ['xvfb-run', '-a'] + cmd
                out = subprocess.run(cmd, capture_output=True, text=True)
                if out.returncode == 0:
                    vtk = json.loads(out.stdout.strip().splitlines()[-1])['second']
                else:
                    print('VTK failed: ' + out.stderr[-500:], file=sys.stderr)
            rows.append((r, view_lat, view_ren, tf_lat, int_lat, int_ren, bare, fresh, vtk))
            print(name, 'done', file=sys.stderr)
        name = 'box%d' % res[0]
        lat, bad, peak = concurrent(base, name, a.seconds, 8, p.pid)
        stats = json.loads(urllib.request.urlopen(base + '/api/stats', timeout=60).read())
        conc = (name, lat, bad, peak, stats['resident'])
    finally:
        p.terminate()
        p.wait(timeout=120)
    ms = lambda x: 1e3 * x
    print('%d cells, 512x512, %d requests each, one client (ms; end to end = request to last byte)\n' %
          (a.cells, a.requests))
    print('| lattice | new viewpoint p50 / p99 | its render p50 | the same frames, bare (command, warm, mean) | TF change p50 / p99 | '
          'interactive p50 / p99 | interactive render p50 | fresh `supervox render` from the store | VTK fixed-point, warm |')
    print('|---|---|---|---|---|---|---|---|---|')
    for r, vl, vr, tl, il, ir, bare, fresh, vtk in rows:
        print('| %d³ | %.1f / %.1f | %.1f | %.1f | %.1f / %.1f | %.1f / %.1f | %.1f | %.0f | %.1f |' %
              (r, ms(pct(vl, .5)), ms(pct(vl, .99)), ms(pct(vr, .5)), ms(bare), ms(pct(tl, .5)), ms(pct(tl, .99)),
               ms(pct(il, .5)), ms(pct(il, .99)), ms(pct(ir, .5)), ms(statistics.median(fresh)), ms(vtk)))
    name, lat, bad, peak, resident = conc
    print('\n8 clients, %s, %g s: %d renders (%.1f per second), p50 %.1f ms, p99 %.1f ms, %d not 200; server peak '
          '%.0f MiB, resident volumes %.0f MiB of a %.0f MiB budget' %
          (name, a.seconds, len(lat), len(lat) / a.seconds, ms(pct(lat, .5)), ms(pct(lat, .99)), len(bad), peak,
           resident['bytes'] / 2**20, resident['budget'] / 2**20))


if __name__ == '__main__':
    main()
