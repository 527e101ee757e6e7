#!/usr/bin/python3
"""supervox render under mpirun as a user meets it: the same command at 1, 2, 3, 4 and 8 ranks
(oversubscribed) x 1 and 2 threads gives the picture of a plain run within 1/255 per channel,
for a .pvtu (each rank reads its pieces) and a .vtu (rank 0 cuts it into METIS pieces; or
coordinate bisection, or every rank reads it whole); an orbit's frames too, with shading
(gradients across ranks), binary swap, load repartition (blocks sent, or read from the volume
store), the volume store (read by each rank, written by rank 0 when the key is a single
process's) and time series; a failure on the ranks is reported once, by rank 0,
with exit status 1; a serial command (gen) runs once; `supervox partition` writes pieces
that give the same picture.

usage: test_mpi_cli.py SUPERVOX MPIEXEC WORKDIR
"""
import json
import os
import shutil
import subprocess
import sys

failures = []


def check(cond, msg):
    if not cond:
        failures.append(msg)
        print('FAIL', msg, file=sys.stderr)


def run(*args, env=None):
    return subprocess.run([str(a) for a in args], capture_output=True, text=True, env=env, timeout=300)


def mpi_env(threads):
    e = dict(os.environ)
    e.update({'OMPI_ALLOW_RUN_AS_ROOT': '1', 'OMPI_ALLOW_RUN_AS_ROOT_CONFIRM': '1', 'OMP_NUM_THREADS': str(threads)})
    return e


def max_difference(sv, a, b):
    r = run(sv, 'compare', a, b, '--json')
    if r.returncode != 0:
        check(False, 'compare %s %s: %s' % (a, b, r.stderr))
        return 1.0
    return json.loads(r.stdout)['max']


def same_as_plain(sv, mpirun, mesh, args, rank_counts, stem, what):
    """The command at each rank count gives the plain run's picture within 1/255."""
    r = run(sv, 'render', mesh, *args, '--no-store', '-o', stem + '_plain.exr')
    check(r.returncode == 0, 'plain run, %s: %s' % (what, r.stderr))
    for ranks in rank_counts:
        out = '%s_%d.exr' % (stem, ranks)
        r = run(*mpirun, ranks, sv, 'render', mesh, *args, '--no-store', '-o', out, env=mpi_env(1))
        check(r.returncode == 0, '%s at %d ranks: %s' % (what, ranks, r.stderr))
        if r.returncode == 0:
            d = max_difference(sv, stem + '_plain.exr', out)
            check(d <= 1 / 255, '%s at %d ranks: %g from the plain run' % (what, ranks, d))


def main():
    sv, mpiexec, work = sys.argv[1], sys.argv[2], os.path.abspath(sys.argv[3])
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    os.chdir(work)
    mpirun = [mpiexec, '--oversubscribe', '--bind-to', 'none', '-np']

    # a serial command under mpirun: rank 0 alone writes the file, once
    r = run(*mpirun, 3, sv, 'gen', '--shape', 'fault', '--cells', '8000', '--pieces', '5', '--overlap', '1',
            '-o', 'fault.pvtu', env=mpi_env(1))
    check(r.returncode == 0 and r.stderr.count('wrote fault.pvtu') + r.stdout.count('wrote fault.pvtu') == 1,
          'gen under mpirun: %d, %r' % (r.returncode, r.stdout + r.stderr))
    run(sv, 'gen', '--shape', 'shell', '--cells', '8000', '-o', 'shell.vtu')

    # float images (EXR), so 1/255 is a bound on the render and not on 8-bit rounding
    scenes = {
        'fault.pvtu': ['-f', 'smooth', '-r', '40', '-s', '3x2x2', '--size', '83x61', '--azimuth', '40',
                       '--opacity', '-1:0.05,1:0.8', '--shade', '--gradients', 'central'],
        'shell.vtu': ['-f', 'blob', '-r', '36', '--supervoxels', '3', '--size', '64x47', '--elevation', '35'],
    }
    for mesh, args in scenes.items():
        stem = mesh.split('.')[0]
        r = run(sv, 'render', mesh, *args, '--no-store', '-o', stem + '_plain.exr')
        check(r.returncode == 0, 'plain render of %s: %s' % (mesh, r.stderr))
        for ranks in (1, 2, 3, 4, 8):
            for threads in (1, 2):
                out = '%s_%dx%d.exr' % (stem, ranks, threads)
                r = run(*mpirun, ranks, sv, 'render', mesh, *args, '--no-store', '-o', out, '--json',
                        env=mpi_env(threads))
                ok = r.returncode == 0
                check(ok, '%s at %d ranks x %d threads: %s' % (mesh, ranks, threads, r.stderr))
                if not ok:
                    continue
                j = json.loads(r.stdout)  # rank 0 alone prints
                check(j['ranks'] == ranks, '%s: %s ranks reported, %d run' % (mesh, j['ranks'], ranks))
                want = 'none' if ranks == 1 else 'pieces' if mesh.endswith('.pvtu') else 'metis'
                check(j['partition'] == want, '%s at %d ranks: partition %s, not %s' % (mesh, ranks, j['partition'], want))
                d = max_difference(sv, stem + '_plain.exr', out)
                check(d <= 1 / 255, '%s at %d ranks x %d threads: %g from the plain run (at most 1/255)' %
                      (mesh, ranks, threads, d))

    # binary swap (supervoxels in k-d boxes per rank), including rank counts that are not powers of two
    for ranks in (2, 3, 4, 8):
        out = 'fault_bs_%d.exr' % ranks
        r = run(*mpirun, ranks, sv, 'render', 'fault.pvtu', *scenes['fault.pvtu'], '--no-store', '--compositing',
                'binary-swap', '-o', out, '--json', env=mpi_env(1))
        check(r.returncode == 0 and json.loads(r.stdout)['compositing'] == 'binary-swap',
              'binary swap at %d ranks: %s' % (ranks, r.stderr))
        if r.returncode == 0:
            d = max_difference(sv, 'fault_plain.exr', out)
            check(d <= 1 / 255, 'binary swap at %d ranks: %g from the plain run' % (ranks, d))
    r = run(*mpirun, 2, sv, 'render', 'fault.pvtu', '-f', 'smooth', '--compositing', 'radix', '-o', 'x.png',
            env=mpi_env(1))
    check(r.returncode == 2 and 'compositing' in r.stderr, '--compositing radix: %r' % r.stderr)
    r = run(*mpirun, 2, sv, 'render', 'fault.pvtu', '-f', 'smooth', '-o', 'x.qqq', env=mpi_env(1))
    check(r.returncode == 2 and r.stderr.count('no image format') == 1 and 'rank 0' not in r.stderr,
          'a format nothing writes, over 2 ranks: %d %r' % (r.returncode, r.stderr))
    r = run(*mpirun, 2, sv, 'render', 'fault.pvtu', '-f', 'smooth', '--compositing', 'binary-swap', '--ownership',
            'round-robin', '-o', 'x.png', env=mpi_env(1))
    check(r.returncode == 2 and 'ownership kd' in r.stderr, 'binary swap over round robin: %r' % r.stderr)
    r = run(*mpirun, 3, sv, 'render', 'fault.pvtu', *scenes['fault.pvtu'], '--no-store', '--ownership', 'kd',
            '-o', 'fault_kd.exr', env=mpi_env(1))
    check(r.returncode == 0 and max_difference(sv, 'fault_plain.exr', 'fault_kd.exr') <= 1 / 255,
          'direct send over k-d owners: %s' % r.stderr)

    # vertex gradients across pieces (the overlap gives every boundary vertex its whole star; a
    # rank holding several pieces keeps each cell once): no seams
    vargs = scenes['fault.pvtu'][:-1] + ['vertex']
    check(vargs[-2] == '--gradients', 'the fault scene changed: %r' % vargs)
    same_as_plain(sv, mpirun, 'fault.pvtu', vargs, (2, 3, 5), 'vertex', 'vertex gradients')

    # a single file cut at rank 0 by coordinate bisection, or read whole by every rank: the same
    # picture; vertex gradients through the METIS pieces' overlap: no seams
    for how in ('rcb', 'replicate'):
        out = 'shell_%s.exr' % how
        r = run(*mpirun, 3, sv, 'render', 'shell.vtu', *scenes['shell.vtu'], '--no-store', '--partition', how, '-o',
                out, '--json', env=mpi_env(1))
        check(r.returncode == 0 and json.loads(r.stdout)['partition'] == how, '--partition %s: %s' % (how, r.stderr))
        if r.returncode == 0:
            d = max_difference(sv, 'shell_plain.exr', out)
            check(d <= 1 / 255, '--partition %s at 3 ranks: %g from the plain run' % (how, d))
    r = run(*mpirun, 2, sv, 'render', 'shell.vtu', '-f', 'blob', '--partition', 'scotch', '-o', 'x.png', env=mpi_env(1))
    check(r.returncode == 2 and r.stderr.count('--partition must be') == 1, '--partition scotch: %r' % r.stderr)
    same_as_plain(sv, mpirun, 'shell.vtu', scenes['shell.vtu'] + ['--shade', '--gradients', 'vertex'], (2, 4),
                  'shell_vertex', 'METIS pieces, vertex gradients')

    # the cut written ahead (`supervox partition`, GeoFEM's preprocessing): each rank reads only its
    # pieces; the same picture; vertex gradients through the written overlap
    r = run(sv, 'partition', 'shell.vtu', '-o', 'shell_parts.pvtu', '--pieces', 4)
    check(r.returncode == 0 and '4 pieces by metis' in r.stderr, 'partition: %r' % r.stderr)
    for ranks in (2, 4):
        out = 'shell_parts_%d.exr' % ranks
        r = run(*mpirun, ranks, sv, 'render', 'shell_parts.pvtu', *scenes['shell.vtu'], '--no-store', '-o', out,
                '--json', env=mpi_env(1))
        check(r.returncode == 0 and json.loads(r.stdout)['partition'] == 'pieces', 'partitioned file: ' + r.stderr)
        if r.returncode == 0:
            d = max_difference(sv, 'shell_plain.exr', out)
            check(d <= 1 / 255, 'partitioned file at %d ranks: %g from the plain run' % (ranks, d))
    r = run(*mpirun, 4, sv, 'render', 'shell_parts.pvtu', *scenes['shell.vtu'], '--shade', '--gradients', 'vertex',
            '--no-store', '-o', 'shell_parts_vertex.exr', env=mpi_env(1))
    check(r.returncode == 0 and max_difference(sv, 'shell_vertex_plain.exr', 'shell_parts_vertex.exr') <= 1 / 255,
          'partitioned file, vertex gradients: ' + r.stderr)
    for bad, why in ((['--pieces', 1], '--pieces'), (['--pieces', 3, '-o', 'x.vtu'], '.pvtu'),
                     (['--pieces', 3, '--method', 'scotch'], '--method')):
        argv = ['partition', 'shell.vtu', '-o', 'bad.pvtu'] + [str(x) for x in bad]
        r = run(sv, *argv)
        check(r.returncode == 2 and why in r.stderr, '%s: %d %r' % (' '.join(argv), r.returncode, r.stderr))
    r = run(sv, 'partition', 'no_such.vtu', '-o', 'bad.pvtu', '--pieces', 2)
    check(r.returncode == 1 and 'no_such.vtu' in r.stderr, 'partition of a missing file: %r' % r.stderr)

    # the volume store: a plain run writes it, ranks each load the blocks they own (no reading,
    # no resampling)
    stargs = scenes['fault.pvtu'] + ['--store', 'st_mpi', '--json']
    r = run(sv, 'render', 'fault.pvtu', *stargs, '-o', 'store_plain.exr')
    check(r.returncode == 0 and json.loads(r.stdout)['from_store'] is False, 'plain run into the store: ' + r.stderr)
    r = run(*mpirun, 3, sv, 'render', 'fault.pvtu', *stargs, '-o', 'store_3.exr', env=mpi_env(1))
    j = json.loads(r.stdout) if r.returncode == 0 else {}
    check(j.get('from_store') is True and j['seconds']['read'] == 0 and j['seconds']['resample'] == 0,
          'ranks from the store: %s %s' % (j.get('from_store'), r.stderr))
    if j:
        d = max_difference(sv, 'store_plain.exr', 'store_3.exr')
        check(d <= 1 / 255, 'ranks from the store: %g from the plain run' % d)
    # a run over ranks that misses the store writes it when its key is the one a single process
    # would make (rank 0 gathers the blocks): with the whole mesh on every rank, or pieces whose
    # record the store knows from an earlier run; pieces never seen (each rank knows only its
    # own) are not written
    r = run(*mpirun, 2, sv, 'render', 'fault.pvtu', *scenes['fault.pvtu'], '--store', 'st_empty', '-o', 'x.exr',
            env=mpi_env(1))
    ls = run(sv, 'store', 'ls', '--store', 'st_empty')
    check(r.returncode == 0 and '0 entries' in ls.stdout, 'unseen pieces over ranks were stored: %r' % ls.stdout)
    rep = scenes['shell.vtu']
    r = run(*mpirun, 3, sv, 'render', 'shell.vtu', *rep, '--partition', 'replicate', '--store', 'st_rep', '-o',
            'rep_3.exr', '--json', env=mpi_env(1))
    check(r.returncode == 0 and json.loads(r.stdout)['from_store'] is False, 'replicated run into the store: ' + r.stderr)
    r = run(sv, 'render', 'shell.vtu', *rep, '--store', 'st_rep', '-o', 'rep_plain.exr', '--json')
    check(r.returncode == 0 and json.loads(r.stdout)['from_store'] is True, 'the ranks\' entry not found: ' + r.stderr)
    check(max_difference(sv, 'shell_plain.exr', 'rep_plain.exr') == 0, 'the ranks\' entry is not the plain volume')
    # a file cut at rank 0 is not stored: on faces between cells of different ranks the merge
    # picks by rank, a single process by cell
    r = run(*mpirun, 3, sv, 'render', 'shell.vtu', *rep, '--store', 'st_cut', '-o', 'cut_3.exr', env=mpi_env(1))
    ls = run(sv, 'store', 'ls', '--store', 'st_cut')
    check(r.returncode == 0 and '0 entries' in ls.stdout, 'a cut file was stored: %r %s' % (ls.stdout, r.stderr))
    kargs2 = ['-f', 'smooth', '-r', '44', '-s', '3', '--size', '64x48']
    run(sv, 'render', 'fault.pvtu', '-f', 'smooth', '-r', '30', '--store', 'st_known', '-o', 'x.exr')
    r = run(*mpirun, 3, sv, 'render', 'fault.pvtu', *kargs2, '--store', 'st_known', '-o', 'known_3.exr', env=mpi_env(1))
    check(r.returncode == 0, 'pieces with a known record: ' + r.stderr)
    r = run(sv, 'render', 'fault.pvtu', *kargs2, '--store', 'st_known', '-o', 'known_plain.exr', '--json')
    check(r.returncode == 0 and json.loads(r.stdout)['from_store'] is True, 'pieces\' entry not found: ' + r.stderr)
    r = run(sv, 'render', 'fault.pvtu', *kargs2, '--no-store', '-o', 'known_fresh.exr')
    check(max_difference(sv, 'known_fresh.exr', 'known_plain.exr') == 0, 'the pieces\' entry is not the plain volume')
    v = run(sv, 'store', 'verify', '--store', 'st_known')
    check(v.returncode == 0 and '0 damaged' in v.stdout, 'store verify after ranks wrote: %r' % v.stdout)

    # load repartition on a skewed scene (only the blob's core visible): supervoxels move off the
    # loaded ranks, the picture stays the same
    kargs = ['-f', 'blob', '-r', '48', '-s', '4', '--size', '64x48', '--opacity', '0:0,0.6:0,1:0.9', '--no-store']
    r = run(*mpirun, 4, sv, 'render', 'fault.pvtu', *kargs, '-o', 'skew.exr', '--json', env=mpi_env(1))
    check(r.returncode == 0, 'skewed scene at 4 ranks: ' + r.stderr)
    lb = json.loads(r.stdout).get('rebalance', {}) if r.returncode == 0 else {}
    check(lb.get('imbalance_before', 0) > 0.05 and lb.get('moved', 0) > 0 and
          lb.get('imbalance_after', 9) < lb.get('imbalance_before', 0), 'no repartition: %r' % lb)
    r = run(*mpirun, 4, sv, 'render', 'fault.pvtu', *kargs, '--no-rebalance', '-o', 'skew_fixed.exr', '--json',
            env=mpi_env(1))
    check(r.returncode == 0 and 'rebalance' not in json.loads(r.stdout), '--no-rebalance: ' + r.stderr)
    check(lb.get('cuts', 0) > 0, 'no supervoxel cut on the skewed scene: %r' % lb)
    # the cuts change the picture only by rounding (one more compositing step); whole moves not at all
    check(max_difference(sv, 'skew.exr', 'skew_fixed.exr') <= 1e-5, 'the repartition changed the picture')
    r = run(*mpirun, 4, sv, 'render', 'fault.pvtu', *kargs, '--cuts', '0', '-o', 'skew_whole.exr', '--json',
            env=mpi_env(1))
    j = json.loads(r.stdout) if r.returncode == 0 else {}
    lw = j.get('rebalance', {})
    check(lw.get('cuts') == 0 and lw.get('moved', 0) > 0 and lw.get('imbalance_after', 0) >= lb.get('imbalance_after', 9),
          '--cuts 0: %r against %r (%s)' % (lw, lb, r.stderr))
    check(max_difference(sv, 'skew_whole.exr', 'skew_fixed.exr') == 0, 'moving whole supervoxels changed the picture')
    # with the volume from the store, each moved supervoxel is read there by its new rank
    check(kargs[-1] == '--no-store', 'the skewed scene changed: %r' % kargs)
    r = run(sv, 'render', 'fault.pvtu', *kargs[:-1], '--store', 'st_skew', '-o', 'skew_into_store.exr')
    check(r.returncode == 0, 'plain skewed run into the store: ' + r.stderr)
    r = run(*mpirun, 4, sv, 'render', 'fault.pvtu', *kargs[:-1], '--store', 'st_skew', '-o', 'skew_store.exr', '--json',
            env=mpi_env(1))
    j = json.loads(r.stdout) if r.returncode == 0 else {}
    lb = j.get('rebalance', {})
    check(j.get('from_store') is True and lb.get('moved', 0) > 0 and lb.get('loaded_from_store', 0) > 0,
          'repartition from the store: %r %s' % (lb, r.stderr))
    check(max_difference(sv, 'skew.exr', 'skew_store.exr') == 0, 'the repartition from the store changed the picture')

    # an orbit: every frame written once, each the plain run's
    args = scenes['fault.pvtu']
    r = run(sv, 'render', 'fault.pvtu', *args, '--no-store', '--frames', '3', '-o', 'orbit_plain.exr')
    check(r.returncode == 0, 'plain orbit: ' + r.stderr)
    r = run(*mpirun, 3, sv, 'render', 'fault.pvtu', *args, '--no-store', '--frames', '3', '-o', 'orbit.exr',
            env=mpi_env(1))
    check(r.returncode == 0, 'orbit at 3 ranks: ' + r.stderr)
    for f in range(3):
        name = 'orbit_%04d.exr' % f
        check(os.path.exists(name), name + ' not written')
        if os.path.exists(name):
            d = max_difference(sv, 'orbit_plain_%04d.exr' % f, name)
            check(d <= 1 / 255, 'orbit frame %d: %g from the plain run' % (f, d))

    # a time series over 3 ranks, each reading its pieces of every step: each step's picture
    run(sv, 'gen', '--shape', 'box', '--cells', '6000', '--steps', '3', '--pieces', '4', '-o', 'series.pvd')
    sargs = ['-f', 'blob', '-r', '30', '-s', '2', '--size', '60x50', '--range', '0,1', '--no-store']
    r = run(*mpirun, 3, sv, 'render', 'series.pvd', *sargs, '--time-steps', 'all', '-o', 'series.exr',
            env=mpi_env(1))
    check(r.returncode == 0, 'series at 3 ranks: ' + r.stderr)
    for t in range(3):
        r = run(sv, 'render', 'series.pvd', *sargs, '--step', t, '-o', 'step_%d.exr' % t)
        check(r.returncode == 0, 'plain step %d: %s' % (t, r.stderr))
        d = max_difference(sv, 'step_%d.exr' % t, 'series_t%04d.exr' % t)
        check(d <= 1 / 255, 'series step %d at 3 ranks: %g from the plain run' % (t, d))
    check(max_difference(sv, 'step_0.exr', 'step_2.exr') > 0.01, 'the steps look alike: the test shows nothing')

    # a series of single files: each step cut the same way at rank 0, mapped once
    run(sv, 'gen', '--shape', 'box', '--cells', '6000', '--steps', '3', '-o', 'single.pvd')
    r = run(*mpirun, 3, sv, 'render', 'single.pvd', *sargs, '--time-steps', 'all', '-o', 'single.exr', '--json',
            env=mpi_env(1))
    check(r.returncode == 0 and json.loads(r.stdout)['partition'] == 'metis', 'single-file series at 3 ranks: ' + r.stderr)
    check('other cells' not in r.stderr, 'a step of the single-file series was mapped anew: ' + r.stderr)
    for t in range(3):
        r = run(sv, 'render', 'single.pvd', *sargs, '--step', t, '-o', 'single_step_%d.exr' % t)
        check(r.returncode == 0, 'plain single-file step %d: %s' % (t, r.stderr))
        d = max_difference(sv, 'single_step_%d.exr' % t, 'single_t%04d.exr' % t)
        check(d <= 1 / 255, 'single-file series step %d at 3 ranks: %g from the plain run' % (t, d))

    # failures: one clear message from rank 0, exit status 1, no hang (the timeout would say so)
    r = run(*mpirun, 4, sv, 'render', 'fault.pvtu', '-f', 'no_such_field', '--no-store', '-o', 'x.png',
            env=mpi_env(1))
    check(r.returncode != 0 and r.stderr.count('supervox: error:') == 1 and 'no_such_field' in r.stderr,
          'missing field at 4 ranks: %d, %r' % (r.returncode, r.stderr))
    os.remove('fault/fault_2.vtu')
    r = run(*mpirun, 3, sv, 'render', 'fault.pvtu', '-f', 'smooth', '--no-store', '-o', 'x.png', env=mpi_env(1))
    check(r.returncode != 0 and 'fault_2.vtu' in r.stderr and r.stderr.count('supervox: error:') == 1,
          'missing piece at 3 ranks: %d, %r' % (r.returncode, r.stderr))

    print('%d failures' % len(failures))
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
