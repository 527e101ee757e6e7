#!/usr/bin/python3
"""The volume store on 2M-cell meshes at 256^3: (1) time before ray casting, first run (read,
resample, BONO, store write) against the second (load from the store), side by side in one run;
(2) store and export sizes against the dense array and the input file, for each compression and
half floats, for a field with no empty voxels (box) and one with mostly empty ones (hemisphere
shell), with write and load times and the half-float error.

usage: tools/bench/store_bench.py [--cells N] [--resolution R] [--reps K]
Prints markdown tables for docs/benchmarks.md.
"""
import argparse
import json
import os
import shutil
import statistics
import subprocess
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SV = os.path.join(ROOT, 'build', 'tools', 'supervox', 'supervox')


def sv_json(*args):
    t = time.perf_counter()
    r = subprocess.run([SV] + [str(a) for a in args] + ['--json'], capture_output=True, text=True, check=True)
    o = json.loads(r.stdout)
    o['wall'] = time.perf_counter() - t
    return o


def mesh(work, shape, cells, extra=()):
    path = os.path.join(work, '%s_%d%s.vtu' % (shape, cells, ''.join(extra).replace('-', '')))
    if not os.path.exists(path):
        subprocess.run([SV, 'gen', '--shape', shape, '--cells', str(cells), *extra, '-o', path], check=True,
                       capture_output=True)
    return path


def second_run(a, work):
    path = mesh(work, 'box', a.cells)
    store = os.path.join(work, 'store_timing')
    base = [path, '-f', 'smooth', '-r', a.resolution, '-s', '8', '--store', store]
    first, second, plain = [], [], []
    for _ in range(a.reps):
        shutil.rmtree(store, ignore_errors=True)
        plain.append(sv_json('resample', *base[:-2], '--no-store'))
        first.append(sv_json('resample', *base))
        second.append(sv_json('resample', *base))
        assert second[-1]['store']['hit'] and not first[-1]['store']['hit']
    med = lambda xs, k: statistics.median(x['seconds'][k] for x in xs)
    medw = lambda xs: statistics.median(x['wall'] for x in xs)
    print('| run | read (s) | resample (s) | BONO (s) | store write (s) | fingerprint + load (s) | before ray casting (s) | process wall (s) |')
    print('|---|---:|---:|---:|---:|---:|---:|---:|')
    for label, xs in (('no store', plain), ('first (store empty)', first), ('second (from the store)', second)):
        print('| %s | %.3f | %.3f | %.3f | %.3f | %.3f | **%.3f** | %.2f |' % (
            label, med(xs, 'read'), med(xs, 'resample'), med(xs, 'bono'), med(xs, 'store'),
            med(xs, 'fingerprint') + med(xs, 'load'), med(xs, 'before_render'), medw(xs)))
    print('\nfirst / second before ray casting: **%.1f×** (no store / second: %.1f×); process wall %.1f×; '
          '%d interleaved repetitions, medians.\n' % (
              med(first, 'before_render') / med(second, 'before_render'),
              med(plain, 'before_render') / med(second, 'before_render'), medw(first) / medw(second), a.reps))


def sizes(a, work):
    cases = (('box (no voxel empty)', mesh(work, 'box', a.cells), 'smooth'),
             ('hemisphere shell (most voxels empty)', mesh(work, 'shell', a.cells, ('--hemisphere',)), 'blob'))
    print('| field | active / lattice | input file (MB) | dense float32 (MB) | store: compression | entry (MB) | entry / dense | write (s) | load (s) | max error | export .vdb (MB) |')
    print('|---|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|')
    for label, path, field in cases:
        ref = os.path.join(work, 'ref.raw')
        for comp, half in (('blosc', False), ('zip', False), ('none', False), ('blosc', True)):
            store = os.path.join(work, 'store_size')
            shutil.rmtree(store, ignore_errors=True)
            args = [path, '-f', field, '-r', a.resolution, '-s', '8', '--store', store, '--compression', comp]
            if half:
                args.append('--half')
            first = sv_json('resample', *args, '--raw', ref if not half and comp == 'blosc' else os.path.join(work, 'x.raw'))
            loads = []
            for _ in range(a.reps):
                loads.append(sv_json('resample', *args, '--raw', os.path.join(work, 'y.raw')))
            err = 0.0
            if half:
                r = np.fromfile(ref, dtype=np.float32)
                y = np.fromfile(os.path.join(work, 'y.raw'), dtype=np.float32)
                m = ~np.isnan(r)
                err = float(np.max(np.abs(r[m] - y[m])))
            entry = json.loads(subprocess.run([SV, 'store', 'ls', '--store', store, '--json'], capture_output=True,
                                              text=True, check=True).stdout)[0]['bytes']
            lattice = a.resolution ** 3
            dense = lattice * 4
            vdb = os.path.join(work, 'x.vdb')
            ex = ['export', path, '-f', field, '-r', a.resolution, '-s', '8', '--store', store, '--compression', comp,
                  '-o', vdb] + (['--half'] if half else [])
            subprocess.run([SV] + [str(x) for x in ex], check=True, capture_output=True)
            print('| %s | %.0f %% | %.1f | %.1f | %s%s | %.1f | %.2f | %.3f | %.3f | %s | %.1f |' % (
                label, 100.0 * first['active'] / first['samples'], os.path.getsize(path) / 1e6, dense / 1e6, comp,
                ' + half' if half else '', entry / 1e6, entry / dense, first['seconds']['store'],
                statistics.median(x['seconds']['load'] for x in loads), '%.1e' % err if half else 'exact',
                os.path.getsize(vdb) / 1e6))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--cells', type=int, default=2000000)
    ap.add_argument('--resolution', type=int, default=256)
    ap.add_argument('--reps', type=int, default=3)
    ap.add_argument('--workdir', default=os.path.join(ROOT, 'build', 'bench'))
    a = ap.parse_args()
    os.makedirs(a.workdir, exist_ok=True)
    second_run(a, a.workdir)
    sizes(a, a.workdir)


if __name__ == '__main__':
    main()
