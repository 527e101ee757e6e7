#!/usr/bin/python3
"""In situ against post hoc, per step of the heat example (tools/heat), side by side in one run.

  For each mesh (--cells, default 100k and 2M), rank count (1 rank x 2 threads, 2 ranks x 1
  thread: the machine's 2 cores either way) and images a step (1, or 4 viewpoints of the same
  volume; 512x512, the lattice 64^3 for 100k cells and 128^3 for 2M): `heat --steps S` with one
  rendering every 10 steps reports the solver's median step and the median execute after the
  first (which maps the cells, reported apart) with its stages; the in situ share is that
  execute over ten solver steps. The post hoc path of the same step: writing it as .pvtu (each
  rank its piece, sv_insitu_write, timed inside heat) plus `supervox render` of it under the same
  mpirun as a whole process (read, resample, cast, write: --no-store, as a first look at a new
  step is), with the same options. Memory: what supervox holds between steps (maps, volume,
  image buffers) and the peak RSS of rank 0 with and without the control file.
  Error: each in situ picture against the post hoc one (supervox compare), and the image-space
  refinement variant (image_tolerance 0.02) against the full cast.

usage: tools/bench/insitu_bench.py [--cells 100000,2000000] [--steps 40] [--rounds 3]
Prints a markdown table for docs/benchmarks.md.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SV = os.path.join(ROOT, 'build', 'tools', 'supervox', 'supervox')
HEAT = os.path.join(ROOT, 'build', 'tools', 'heat', 'heat')
PICTURE = {'size': [512, 512], 'range': [0, 1], 'colormap': 'inferno', 'opacity': '0:0,0.02:0,0.3:0.3,1:0.9'}


def env(threads):
    e = dict(os.environ)
    e.update({'OMPI_ALLOW_RUN_AS_ROOT': '1', 'OMPI_ALLOW_RUN_AS_ROOT_CONFIRM': '1', 'OMP_NUM_THREADS': str(threads)})
    return e


def mpirun(ranks):
    return ['mpirun', '--oversubscribe', '--bind-to', 'none', '-np', str(ranks)]


def run(cmd, threads):
    r = subprocess.run(cmd, capture_output=True, text=True, env=env(threads))
    if r.returncode:
        sys.exit('%s failed: %s' % (' '.join(cmd), r.stderr[-3000:]))
    return r


def heat(cells, ranks, steps, control, out, vtu_every=0):
    """heat's JSON summary and rank 0's peak RSS (KiB)."""
    # each rank's peak into its own file: on one stream the ranks' lines can interleave
    rss_file = os.path.join(out, 'rss')
    cmd = mpirun(ranks) + ['sh', '-c', 'exec /usr/bin/time -o "$0.$OMPI_COMM_WORLD_RANK" -f %M "$@"', rss_file, HEAT,
                           '--cells', str(cells), '--steps', str(steps), '-o', out, '--json']
    if control:
        cmd += ['--control', control]
    if vtu_every:
        cmd += ['--vtu-every', str(vtu_every)]
    r = run(cmd, 2 // ranks)
    try:
        with open(rss_file + '.0') as f:
            rss = int(f.read().split()[-1])
    except (OSError, ValueError, IndexError) as e:
        sys.exit('no peak RSS of rank 0 from /usr/bin/time (%s): %s' % (e, r.stderr[-2000:]))
    return json.loads(r.stdout.strip().splitlines()[-1]), rss


def options(image, resolution):
    args = ['--field', 'T', '--resolution', str(resolution), '--no-store']
    for k, v in image.items():
        if k == 'output':
            continue
        flag = '--' + k.replace('_', '-')
        args += [flag, 'x'.join(map(str, v)) if k == 'size' else ','.join(map(str, v)) if isinstance(v, list) else str(v)]
    return args


def compare(a, b):
    r = subprocess.run([SV, 'compare', a, b, '--json'], capture_output=True, text=True)
    return json.loads(r.stdout) if r.returncode == 0 else {'max': 1, 'psnr': 0}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--cells', default='100000,2000000')
    ap.add_argument('--steps', type=int, default=40)
    ap.add_argument('--rounds', type=int, default=3)
    a = ap.parse_args()
    work = tempfile.mkdtemp(prefix='insitu_bench_')
    rows = []
    for cells in (int(c) for c in a.cells.split(',')):
        resolution = 64 if cells <= 200000 else 128
        for ranks in (1, 2):
            base = {'solver': [], 'rss': []}
            cases = {}
            for images, tolerance in ((1, 0), (4, 0), (1, 0.02)):
                imgs = [dict(PICTURE, output='v%d.png' % i, azimuth=30 + 90 * i) for i in range(images)]
                if tolerance:
                    for im in imgs:
                        im['image_tolerance'] = tolerance
                control = os.path.join(work, 'c%d_%g.json' % (images, tolerance))
                with open(control, 'w') as f:
                    json.dump({'datasets': [{'field': 'T', 'every': 10, 'resolution': resolution, 'images': imgs}]}, f)
                cases[(images, tolerance)] = (control, imgs, [])
            for rnd in range(a.rounds):  # the cases alternate, round by round
                s, rss = heat(cells, ranks, a.steps, None, work)
                base['solver'].append(s['solver_step'])
                base['rss'].append(rss)
                for key, (control, imgs, got) in cases.items():
                    out = os.path.join(work, 'out_%d_%d_%g_%d' % (cells, ranks, key[1], key[0]))
                    os.makedirs(out, exist_ok=True)
                    s, rss = heat(cells, ranks, a.steps, control, out, vtu_every=10 if key == (1, 0) else 0)
                    s['rss'] = rss
                    if key == (1, 0):  # the post hoc path of step 10: written (in heat), then rendered
                        t = time.time()
                        run(mpirun(ranks) + [SV, 'render', os.path.join(out, 'heat_t0010.pvtu')] +
                            options(imgs[0], resolution) + ['-o', os.path.join(out, 'post.png')], 2 // ranks)
                        s['post_render'] = time.time() - t
                        s['post_write'] = s['vtu_seconds'] / max(1, s['vtu_written'])
                        s['error'] = compare(os.path.join(out, 'v0_t0010.png'), os.path.join(out, 'post.png'))['max']
                    if key == (1, 0.02):
                        last = 'v0_t%04d.png' % (a.steps // 10 * 10)
                        full = os.path.join(work, 'out_%d_%d_0_1' % (cells, ranks), last)
                        s['psnr'] = compare(os.path.join(out, last), full)['psnr']
                    got.append(s)
            solver = statistics.median(base['solver'])
            rss0 = statistics.median(base['rss'])
            for (images, tolerance), (_, _, got) in cases.items():
                med = {k: statistics.median(g[k] for g in got) for k in got[0] if isinstance(got[0][k], (int, float))}
                rows.append((cells, ranks, images, tolerance, solver, med, rss0))
    print('| cells | ranks | images | solver step | in situ execute (volume / gather, cast, composite, write) | '
          'share at 1 in 10 | first execute | post hoc (write + render) | post hoc / in situ | held | RSS + | error |')
    print('|---|---|---|---|---|---|---|---|---|---|---|---|')
    for cells, ranks, images, tol, solver, m, rss0 in rows:
        ex = m['insitu_step']
        share = ex / 10 / solver
        post = '%.2f + %.2f s' % (m['post_write'], m['post_render']) if 'post_render' in m else ''
        ratio = '%.0f×' % ((m['post_write'] + m['post_render']) / ex) if 'post_render' in m else ''
        err = ('max %.3g vs post hoc' % m['error']) if 'error' in m else ''
        if 'psnr' in m:  # over ranks the frame casts every pixel: the same picture
            err = '%.1f dB vs full' % m['psnr'] if m['psnr'] < 900 else 'identical: not refined over ranks'
        print('| %s | %d | %d%s | %.1f ms | %.1f ms (%.1f / %.1f, %.1f, %.1f, %.1f) | %.0f%% | %.2f s | %s | %s | %.0f MB | '
              '%.0f MB | %s |' % ('%dk' % (cells // 1000) if cells < 1e6 else '%gM' % (cells / 1e6), ranks, images,
                                 ' (tol 0.02)' if tol else '', 1e3 * solver, 1e3 * ex, 1e3 * m['insitu_volume'],
                                 1e3 * m['insitu_gather'], 1e3 * m['insitu_cast'], 1e3 * m['insitu_composite'],
                                 1e3 * m['insitu_write'], 100 * share, m['insitu_first'], post, ratio,
                                 m['insitu_bytes'] / 1e6, (m['rss'] - rss0) / 1024, err))
    print('\n(work files in %s)' % work)


if __name__ == '__main__':
    main()
