#!/usr/bin/python3
"""The MPI benchmarks of docs/benchmarks.md (issue 6), all through `supervox render` under mpirun:

  stages:      pure MPI (2 ranks x 1 thread, each reading its piece of a 2-piece .pvtu) against
               hybrid (1 rank x 2 threads, the same .pvtu) on the 2M-cell box: read, resample,
               gradients, BONO, render (the median of 3 renders; composite: the last one's), as in
               Figure 8 of the GeoFEM paper;
  partition:   a single 2M-cell .vtu over 2 ranks x 1 thread: cut at rank 0 by METIS or by
               coordinate bisection and sent as pieces, or read whole by both ranks, against 1 rank x 2
               threads: read (with the cut and the sends), resample, vertex gradients, the whole run,
               and the largest and smallest resident set of a rank;
  compositing: the time of compositing and the bytes each rank sends, against the rank count
               (1..8, oversubscribed beyond the 2 cores) and the image size (512..2048), direct
               send against binary swap, on a smaller mesh (the third of 3 renders in the process: the
               first pays page faults on its fresh image buffers);
  repartition: a skewed scene over many time steps (the box's `blob`, a ball that circles in one
               part of the domain, with only its core visible), supervoxels owned as a spatial
               (k-d) partition as GeoFEM's were: time per frame with and without load repartition.

Medians of interleaved repetitions. Prints markdown for docs/benchmarks.md and writes the plot.
usage: tools/bench/mpi_bench.py [--reps 3] [--out docs/img/mpi_compositing.png] [--quick]
                                [--only stages|partition|compositing|repartition]
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SV = os.path.join(ROOT, 'build', 'tools', 'supervox', 'supervox')
WORK = os.path.join(ROOT, 'build', 'bench', 'mpi')


def env(threads):
    e = dict(os.environ)
    e.update({'OMPI_ALLOW_RUN_AS_ROOT': '1', 'OMPI_ALLOW_RUN_AS_ROOT_CONFIRM': '1', 'OMP_NUM_THREADS': str(threads)})
    return e


def render(ranks, threads, *args, rss=False):
    """The run's --json; with rss, also the largest resident set of any rank in MiB (GNU time)."""
    timer = ['/usr/bin/time', '-f', 'maxrss_kib=%M'] if rss else []
    cmd = ['mpirun', '--oversubscribe', '--bind-to', 'none', '-np', str(ranks)] + timer + [SV, 'render'] + \
          [str(a) for a in args]
    r = subprocess.run(cmd + ['--json', '--no-store'], capture_output=True, text=True, env=env(threads))
    if r.returncode != 0:
        sys.exit('failed: %s\n%s' % (' '.join(cmd), r.stderr))
    j = json.loads(r.stdout)
    if rss:
        kib = [int(k) for k in re.findall(r'maxrss_kib=(\d+)', r.stderr)]
        if not kib:
            sys.exit('no resident set size from %s:\n%s' % (' '.join(cmd), r.stderr))
        j['maxrss_mib'] = max(kib) / 1024
        j['minrss_mib'] = min(kib) / 1024
    return j


def gen(name, *args):
    path = os.path.join(WORK, name)
    if not os.path.exists(path):
        subprocess.run([SV, 'gen', '-o', path] + [str(a) for a in args], check=True, capture_output=True)
    return path


def stages(a):
    mesh = gen('box_2000000_2.pvtu', '--shape', 'box', '--cells', 2000000, '--pieces', 2)
    args = [mesh, '-f', 'smooth', '-r', 128, '--gradients', 'central', '--shade', '--size', '512x512',
            '--opacity', '-1:0,0:0,0.5:0.3,1:0.8', '--range', '-1,1', '--no-rebalance', '--repeat', 3, '-o',
            'stages.png']
    runs = {'pure MPI, 2 ranks x 1 thread': (2, 1), 'hybrid, 1 rank x 2 threads': (1, 2)}
    got = {k: [] for k in runs}
    for _ in range(a.reps):
        for k, (ranks, threads) in runs.items():
            got[k].append(render(ranks, threads, *args))
    keys = ['read', 'resample', 'gradients', 'bono', 'render', 'composite', 'total']
    print('\n| run | ' + ' | '.join(keys) + ' |')
    print('|---|' + '---:|' * len(keys))
    for k, js in got.items():
        med = {x: statistics.median(j['seconds'][x] for j in js) for x in keys}
        print('| %s | %s |' % (k, ' | '.join('%.3f' % med[x] for x in keys)))
    return got


def partition(a):
    mesh = gen('box_2000000.vtu', '--shape', 'box', '--cells', 2000000)
    args = [mesh, '-f', 'smooth', '-r', 128, '--gradients', 'vertex', '--size', '512x512', '--range', '-1,1',
            '--opacity', '-1:0,0:0,0.5:0.3,1:0.8', '--no-rebalance', '-o', 'partition.png']
    runs = {'2 ranks x 1 thread, METIS pieces (default)': (2, 1, ['--partition', 'metis']),
            '2 ranks x 1 thread, coordinate bisection': (2, 1, ['--partition', 'rcb']),
            '2 ranks x 1 thread, whole file on each rank': (2, 1, ['--partition', 'replicate']),
            '1 rank x 2 threads': (1, 2, [])}
    got = {k: [] for k in runs}
    for _ in range(a.reps):
        for k, (ranks, threads, extra) in runs.items():
            got[k].append(render(ranks, threads, *args, *extra, rss=True))
    keys = ['read', 'resample', 'gradients', 'total']
    print('\n| single .vtu, 2M cells, 128^3 | ' + ' | '.join(keys) + ' | RSS, largest rank (MiB) | smallest (MiB) |')
    print('|---|' + '---:|' * (len(keys) + 2))
    for k, js in got.items():
        med = {x: statistics.median(j['seconds'][x] for j in js) for x in keys}
        print('| %s | %s | %.0f | %.0f |' % (k, ' | '.join('%.2f' % med[x] for x in keys),
                                           statistics.median(j['maxrss_mib'] for j in js),
                                           statistics.median(j['minrss_mib'] for j in js)))
    return got


def compositing(a):
    mesh = gen('box_200000.vtu', '--shape', 'box', '--cells', 200000)
    sizes = [512, 1024, 2048] if not a.quick else [512]
    ranks = [1, 2, 3, 4, 6, 8] if not a.quick else [1, 2, 4]
    rows = []
    for size in sizes:
        for n in ranks:
            for how in ('direct', 'binary-swap'):
                if n == 1 and how == 'binary-swap':
                    continue
                t, sent_max, sent_mean = [], 0, 0
                for _ in range(a.reps):
                    j = render(n, 1, mesh, '-f', 'smooth', '-r', 96, '--size', '%dx%d' % (size, size), '--compositing',
                               how, '--no-rebalance', '--opacity', '-1:0,0:0,0.5:0.3,1:0.8', '--repeat', 3, '-o', 'c.exr')
                    t.append(j['seconds']['composite'])
                    sent_max, sent_mean = j['bytes_sent_max'], j['bytes_sent_mean']
                rows.append({'size': size, 'ranks': n, 'how': how, 'composite': statistics.median(t),
                             'sent_max': sent_max, 'sent_mean': sent_mean})
    print('\n| image | ranks | compositing | composite (s) | MB sent, mean per rank | MB sent, most by one rank |')
    print('|---:|---:|---|---:|---:|---:|')
    for w in rows:
        print('| %d² | %d | %s | %.4f | %.2f | %.2f |' % (w['size'], w['ranks'], w['how'] if w['ranks'] > 1 else '—',
                                                      w['composite'], w['sent_mean'] / 1e6, w['sent_max'] / 1e6))
    return rows


def repartition(a):
    steps = 12 if not a.quick else 3
    mesh = gen('blob_series.pvd', '--shape', 'box', '--cells', 400000, '--steps', steps, '--pieces', 2)
    args = [mesh, '-f', 'blob', '-r', 128, '--time-steps', 'all', '--ownership', 'kd', '--range', '0,1',
            '--opacity', '0:0,0.02:0,1:0.3', '--opacity-unit', 1, '--ray-step', 0.002, '--size', '1024x1024',
            '-o', 'skew.png']
    runs = {'without repartition': ['--no-rebalance'], 'whole supervoxels moved (1/20)': ['--cuts', 0],
            'supervoxels cut and moved (1/20, the default)': []}
    got = {k: [] for k in runs}
    for _ in range(a.reps):
        for k, extra in runs.items():
            got[k].append(render(2, 1, *args, *extra))
    print('\n| 2 ranks x 1 thread, %d time steps | cast, slowest rank (s) | render (s) | repartition (s) |'
          ' per frame, all (s) | imbalance, first frame | supervoxels moved | cut |' % steps)
    print('|---|---:|---:|---:|---:|---:|---:|---:|')
    for k, js in got.items():
        cast = statistics.median(j['seconds']['cast'] / steps for j in js)
        per = statistics.median(j['seconds']['render'] / steps for j in js)
        t_lb = statistics.median(j['seconds']['rebalance'] / steps for j in js)
        lb = js[0].get('rebalance', {})
        imb = ('%.2f → %.3f' % (lb['imbalance_before'], lb['imbalance_after'])) if lb else '—'
        print('| %s | %.4f | %.4f | %.4f | %.4f | %s | %s | %s |' % (k, cast, per, t_lb, per + t_lb, imb,
                                                               lb.get('moved', 0), lb.get('cuts', 0)))
    # the imbalance alone (exact, whatever the cores) at more ranks, one frame: whole moves against cuts
    print('\n| ranks (oversubscribed), first frame | imbalance before | whole moves | with cuts | cuts |')
    print('|---:|---:|---:|---:|---:|')
    one = args[:args.index('--time-steps')] + \
        args[args.index('--time-steps') + 2:]
    for ranks in (2, 4, 8) if not a.quick else (4,):
        whole = render(ranks, 1, *one, '--cuts', 0)['rebalance']
        cut = render(ranks, 1, *one)['rebalance']
        print('| %d | %.3f | %.3f | %.3f | %d |' % (ranks, whole['imbalance_before'], whole['imbalance_after'],
                                                 cut['imbalance_after'], cut['cuts']))
    return got


def plot(rows, out):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    for size in sorted({w['size'] for w in rows}):
        for how, style in (('direct', '-o'), ('binary-swap', '--s')):
            pts = [w for w in rows if w['size'] == size and (w['how'] == how or w['ranks'] == 1)]
            ax[0].plot([w['ranks'] for w in pts], [w['composite'] for w in pts], style, label='%d² %s' % (size, how))
            ax[1].plot([w['ranks'] for w in pts], [w['sent_mean'] / 1e6 for w in pts], style, label='%d² %s' % (size, how))
    ax[0].set_xlabel('ranks (2 cores: oversubscribed beyond 2)')
    ax[0].set_ylabel('compositing (s)')
    ax[1].set_xlabel('ranks')
    ax[1].set_ylabel('MB sent per rank (mean)')
    for x in ax:
        x.grid(alpha=0.3)
        x.legend(fontsize=7)
    fig.suptitle('supervox: direct send against binary swap')
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--reps', type=int, default=3)
    ap.add_argument('--out', default=os.path.join(ROOT, 'docs', 'img', 'mpi_compositing.png'))
    ap.add_argument('--quick', action='store_true', help='fewer sizes, ranks and steps (a smoke run)')
    ap.add_argument('--only', choices=['stages', 'partition', 'compositing', 'repartition'])
    a = ap.parse_args()
    os.makedirs(WORK, exist_ok=True)
    os.chdir(WORK)
    if a.only in (None, 'stages'):
        stages(a)
    if a.only in (None, 'partition'):
        partition(a)
    if a.only in (None, 'compositing'):
        plot(compositing(a), a.out)
    if a.only in (None, 'repartition'):
        repartition(a)


if __name__ == '__main__':
    main()
