#!/usr/bin/python3
"""Two builds of supervox side by side on one mesh: resample, render and store load times (as each
run's --json reports them, inside the process: a warm frame, the median of --repeat), interleaved
A B A B ..., and the median of the pair-by-pair ratios B/A. For "no regression" checks of a
change: A is the build before it, B after. Pictures are compared too (they should not move).

usage: ab_render.py A_SUPERVOX B_SUPERVOX [--cells N] [--resolution R] [--rounds K] [--work DIR]
"""
import argparse
import json
import os
import statistics
import subprocess


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('a')
    ap.add_argument('b')
    ap.add_argument('--cells', type=int, default=200000)
    ap.add_argument('--resolution', type=int, default=128)
    ap.add_argument('--rounds', type=int, default=6)
    ap.add_argument('--work', default='/tmp/ab_render')
    o = ap.parse_args()
    os.makedirs(o.work, exist_ok=True)
    mesh = os.path.join(o.work, 'box_%d.vtu' % o.cells)
    if not os.path.exists(mesh):
        subprocess.run([o.a, 'gen', '--shape', 'box', '--cells', str(o.cells), '-o', mesh], check=True,
                       capture_output=True)
    ratios = {}
    times = {}
    for _ in range(o.rounds):
        got = {}
        for who, sv in (('A', o.a), ('B', o.b)):
            for mode in ('plain', 'shaded'):
                png = os.path.join(o.work, '%s_%s.png' % (who, mode))
                cmd = [sv, 'render', mesh, '-f', 'smooth', '-r', str(o.resolution), '--no-store', '--size', '512x512',
                       '--repeat', '9', '--json', '-o', png] + (['--shade'] if mode == 'shaded' else [])
                s = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)['seconds']
                got[(who, mode)] = (s['render'], s['resample'])
            # the store's load: a volume written by a first run, read by the second (one frame)
            store = os.path.join(o.work, 'store_%s' % who)
            cmd = [sv, 'render', mesh, '-f', 'smooth', '-r', str(o.resolution), '--store', store, '--size', '64x64',
                   '--json', '-o', os.path.join(o.work, '%s_store.png' % who)]
            if not os.path.isdir(store):
                subprocess.run(cmd, check=True, capture_output=True)
            s = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)['seconds']
            got[(who, 'store')] = (s['load'],)
        for mode, stages in (('plain', ('render', 'resample')), ('shaded', ('render', 'resample')), ('store', ('load',))):
            for i, stage in enumerate(stages):
                a, b = got[('A', mode)][i], got[('B', mode)][i]
                ratios.setdefault((mode, stage), []).append(b / a)
                times.setdefault((mode, stage, 'A'), []).append(a)
                times.setdefault((mode, stage, 'B'), []).append(b)
    print('%d cells, %d^3, 512x512, %d interleaved rounds' % (o.cells, o.resolution, o.rounds))
    print('%-8s %-9s %10s %10s %8s' % ('mode', 'stage', 'A ms', 'B ms', 'B/A'))
    for (mode, stage), r in sorted(ratios.items()):
        print('%-8s %-9s %10.1f %10.1f %8.3f' % (mode, stage, 1e3 * statistics.median(times[(mode, stage, 'A')]),
                                                1e3 * statistics.median(times[(mode, stage, 'B')]), statistics.median(r)))
    for mode in ('plain', 'shaded'):
        c = subprocess.run([o.b, 'compare', os.path.join(o.work, 'A_%s.png' % mode),
                            os.path.join(o.work, 'B_%s.png' % mode)], capture_output=True, text=True)
        print('%s pictures: %s' % (mode, c.stdout.strip()))


if __name__ == '__main__':
    main()
