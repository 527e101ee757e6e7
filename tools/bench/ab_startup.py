#!/usr/bin/python3
"""Start-up of two builds of supervox side by side, as whole processes (issue 14): `--version`,
`info` on small generated meshes, and a new viewpoint of a 1M-cell shell from the volume store
(256x256). Runs are interleaved A B A B ...; it prints each one's median wall seconds, the
median of the pair-by-pair ratios B/A, its peak resident memory (GNU time's %M, the median of
three runs) and how many shared objects the process maps. A is the build before a change, B
after.

usage: ab_startup.py A_SUPERVOX B_SUPERVOX [--rounds K] [--work DIR]
"""
import argparse
import os
import statistics
import subprocess
import time


def run(cmd):
    """Wall seconds of one whole process, its output thrown away."""
    t = time.monotonic()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.monotonic() - t


def peak_mib(cmd):
    """Peak resident memory of the process (GNU time: a small parent, so none of Python's)."""
    got = []
    for _ in range(3):
        err = subprocess.run(['/usr/bin/time', '-f', 'peak %M'] + cmd, stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE, text=True, check=True).stderr
        got.append(int(err.strip().splitlines()[-1].split()[1]) / 1024.0)
    return statistics.median(got)


def objects_loaded(cmd):
    """Shared objects the dynamic loader maps over the whole run (at start and by dlopen)."""
    env = dict(os.environ, LD_DEBUG='files')
    err = subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True).stderr
    return sum(1 for line in err.splitlines() if 'generating link map' in line)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('a')
    ap.add_argument('b')
    ap.add_argument('--rounds', type=int, default=10)
    ap.add_argument('--work', default='/tmp/ab_startup')
    o = ap.parse_args()
    os.makedirs(o.work, exist_ok=True)
    w = lambda name: os.path.join(o.work, name)
    meshes = {'box1k.vtu': ['-n', '1000'], 'box10k.vtu': ['-n', '10000'], 'shell1m.vtu': ['-s', 'shell', '-n', '1000000']}
    for name, args in meshes.items():
        if not os.path.exists(w(name)):
            subprocess.run([o.b, 'gen'] + args + ['-o', w(name)], check=True, capture_output=True)
    store = w('store')
    render = ['render', w('shell1m.vtu'), '-f', 'blob', '--size', '256x256', '--store', store]
    subprocess.run([o.b] + render + ['-o', w('fill.png')], check=True, capture_output=True)  # fills the store
    cases = [('--version', ['--version']), ('info 1k cells', ['info', w('box1k.vtu')]),
             ('info 10k cells', ['info', w('box10k.vtu')]),
             ('render from the store', render + ['--azimuth', '60', '-o', None])]
    print('%d interleaved rounds (one warm-up each)' % o.rounds)
    print('%-22s %9s %9s %7s %9s %9s %6s %6s' % ('command', 'A s', 'B s', 'B/A', 'A MiB', 'B MiB', 'A .so', 'B .so'))
    for label, args in cases:
        cmd = {}
        for who, sv in (('A', o.a), ('B', o.b)):
            cmd[who] = [sv] + [x if x is not None else w('%s.png' % who) for x in args]
            run(cmd[who])
        walls = {'A': [], 'B': []}
        ratios = []
        for _ in range(o.rounds):
            for who in ('A', 'B'):
                walls[who].append(run(cmd[who]))
            ratios.append(walls['B'][-1] / walls['A'][-1])
        med = statistics.median
        print('%-22s %9.3f %9.3f %7.3f %9.1f %9.1f %6d %6d' % (label, med(walls['A']), med(walls['B']), med(ratios),
                                                            peak_mib(cmd['A']), peak_mib(cmd['B']),
                                                            objects_loaded(cmd['A']), objects_loaded(cmd['B'])))
    same = subprocess.run(['cmp', w('A.png'), w('B.png')], capture_output=True).returncode == 0
    print('the two renders are %s' % ('the same bytes' if same else 'DIFFERENT'))


if __name__ == '__main__':
    main()
