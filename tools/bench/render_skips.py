#!/usr/bin/python3
"""What each skip saves: a new viewpoint rendered from the store with screen-rectangle culling,
BONO empty-space skipping, long homogeneous steps and early ray termination turned off one at
a time (and all together), interleaved repetitions, medians; with the error each one costs
against the image with all of them on.

usage: tools/bench/render_skips.py [--cells N] [--resolution R] [--size S] [--reps K]
Prints a markdown table for docs/benchmarks.md.
"""
import argparse
import json
import os
import statistics
import subprocess

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SV = os.path.join(ROOT, 'build', 'tools', 'supervox', 'supervox')


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--cells', type=int, default=2000000)
    ap.add_argument('--resolution', type=int, default=256)
    ap.add_argument('--size', type=int, default=512)
    ap.add_argument('--reps', type=int, default=3)
    ap.add_argument('--workdir', default=os.path.join(ROOT, 'build', 'bench', 'render'))
    a = ap.parse_args()
    os.makedirs(a.workdir, exist_ok=True)
    os.chdir(a.workdir)
    mesh = 'box_%d.vtu' % a.cells
    if not os.path.exists(mesh):
        subprocess.run([SV, 'gen', '--shape', 'box', '--cells', str(a.cells), '-o', mesh], check=True, capture_output=True)
    # a plume: most of the box transparent, an opaque core that stops rays
    base = [SV, 'render', mesh, '-f', 'blob', '-r', str(a.resolution), '-s', '8', '--store', 'store_skips',
            '--size', '%dx%d' % (a.size, a.size), '--opacity', '0:0,0.3:0,0.6:0.4,1:1', '--opacity-unit', '0.02',
            '--colormap', 'inferno', '--azimuth', '40', '--elevation', '25', '--json']
    variants = (('all on', []), ('no culling', ['--no-cull']), ('no BONO skipping', ['--no-skip']),
                ('no long homogeneous steps', ['--no-adaptive']), ('no early termination', ['--termination', '0']),
                ('all off', ['--no-cull', '--no-skip', '--no-adaptive', '--termination', '0']))
    subprocess.run(base + ['-o', 'skip_warm.png'], check=True, capture_output=True)  # fill the store
    times = {k: [] for k, _ in variants}
    stats = {}
    for _ in range(a.reps):
        for name, extra in variants:
            r = subprocess.run(base + extra + ['-o', 'skip_%s.png' % name.replace(' ', '_')], check=True,
                               capture_output=True, text=True)
            o = json.loads(r.stdout)
            times[name].append(o['seconds']['render'])
            stats[name] = o
    ref = times['all on']
    print('| rendering | time (s) | slower by | rays | samples | error against all on (max, 8-bit) |')
    print('|---|---:|---:|---:|---:|---:|')
    for name, _ in variants:
        c = subprocess.run([SV, 'compare', 'skip_all_on.png', 'skip_%s.png' % name.replace(' ', '_'), '--json'],
                           capture_output=True, text=True, check=True)
        err = json.loads(c.stdout)['max']
        t = statistics.median(times[name])
        print('| %s | %.3f | %.2f× | %d | %d | %.4f |' % (name, t, t / statistics.median(ref), stats[name]['rays'],
                                                      stats[name]['samples'], err))
    print('\n%d interleaved repetitions, medians; %d-cell box, field blob, %d³ lattice in 8³ supervoxels, %dx%d.' %
          (a.reps, a.cells, a.resolution, a.size, a.size))


if __name__ == '__main__':
    main()
