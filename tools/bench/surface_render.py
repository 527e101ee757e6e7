#!/usr/bin/python3
"""Surfaces drawn in the volume: the frame's cost against the volume alone, side by side in one run.

  The generator's box (--cells, field smooth) resampled at 256^3 into the store once, then
  `supervox render --repeat K --json` at 512x512 (the median frame of each run, the first one
  paying for fresh buffers left out): the volume alone; with an opaque isosurface (smooth = 0.5);
  the same isosurface at opacity 0.5 (the volume behind shows through); with a plane slice. The
  runs alternate, --rounds times, and each case's median over the rounds is reported with its
  ratio to the volume alone. Error: each frame against the same frame at a quarter of the ray
  step (supervox compare: RMSE and the largest difference, over the 8-bit picture).

usage: tools/bench/surface_render.py [--cells N] [--repeat K] [--rounds R]
Prints a markdown table for docs/benchmarks.md.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SV = os.path.join(ROOT, 'build', 'tools', 'supervox', 'supervox')

CASES = [('volume alone', []),
         ('+ opaque isosurface', ['--isosurface', 'smooth:0.5']),
         ('+ isosurface at opacity 0.5', ['--isosurface', 'smooth:0.5', '--surface-opacity', '0.5']),
         ('+ plane slice', ['--slice', 'plane:0.5,0.5,0.5,1,0.7,0.3'])]


def render(mesh, store, extra, out, repeat, step=None):
    args = [SV, 'render', mesh, '-f', 'smooth', '-r', '256', '--store', store, '--size', '512x512',
            '--opacity', '-1:0,0:0.05,1:0.6', '--repeat', str(repeat), '--json', '-o', out] + extra
    if step:
        args += ['--ray-step', str(step)]
    r = subprocess.run(args, capture_output=True, text=True)
    if r.returncode:
        sys.exit('render failed: ' + r.stderr)
    return json.loads(r.stdout)


def compare(a, b):
    r = subprocess.run([SV, 'compare', a, b, '--json'], capture_output=True, text=True)
    return json.loads(r.stdout)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--cells', type=int, default=2000000)
    ap.add_argument('--repeat', type=int, default=5)
    ap.add_argument('--rounds', type=int, default=3)
    a = ap.parse_args()
    work = tempfile.mkdtemp(prefix='sv_surface_render_')
    mesh, store = os.path.join(work, 'box.vtu'), os.path.join(work, 'store')
    subprocess.run([SV, 'gen', '--shape', 'box', '--cells', str(a.cells), '-o', mesh], check=True, capture_output=True)
    first = render(mesh, store, [], os.path.join(work, 'warm.png'), 1)  # the store filled once
    step = 1.0 / 256 / 4
    times = {name: [] for name, _ in CASES}
    tris = {}
    for _ in range(a.rounds):
        for k, (name, extra) in enumerate(CASES):
            j = render(mesh, store, extra, os.path.join(work, 'f%d.png' % k), a.repeat)
            times[name].append(j['seconds']['render'])
            tris[name] = j.get('surface_triangles', 0)
    errs = {}
    for k, (name, extra) in enumerate(CASES):
        render(mesh, store, extra, os.path.join(work, 'ref%d.png' % k), 1, step)
        errs[name] = compare(os.path.join(work, 'f%d.png' % k), os.path.join(work, 'ref%d.png' % k))
    base = statistics.median(times['volume alone'])
    print('the generator\'s box of about %d cells, 256^3 from the store (%d supervoxels), 512x512, median frame of '
          '%d renders, median of %d rounds' % (a.cells, first.get('supervoxels', 0), a.repeat, a.rounds))
    print()
    print('| frame | seconds | / volume alone | triangles drawn | RMSE against a quarter step | max |')
    print('|---|---|---|---|---|---|')
    for name, _ in CASES:
        t = statistics.median(times[name])
        e = errs[name]
        print('| %s | %.4f | %.2f | %d | %.2g | %.3f |' % (name, t, t / base, tris[name], e['rmse'], e['max']))


if __name__ == '__main__':
    main()
