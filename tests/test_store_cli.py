#!/usr/bin/python3
"""The volume store and OpenVDB export/import as a user meets them: a second run loads instead
of resampling, any change of input content, field or layout makes a new entry, damaged entries
are found and rebuilt, eviction, and .vdb files read back by independent readers (vdb_print
from libopenvdb-tools, pyopenvdb) and written by them.

usage: test_store_cli.py SUPERVOX WORKDIR
"""
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pyopenvdb as vdb

failures = []


def fail(msg):
    failures.append(msg)
    print('FAIL', msg, file=sys.stderr)


def check(cond, msg):
    if not cond:
        fail(msg)


def run(*args):
    return subprocess.run([str(a) for a in args], capture_output=True, text=True)


def resample(sv, *args):
    r = run(sv, 'resample', *args, '--json')
    if r.returncode != 0:
        fail('resample %s: exit %d: %s' % (' '.join(map(str, args)), r.returncode, r.stderr.strip()))
        return {}, r
    return json.loads(r.stdout), r


def linear(p):  # the box's `linear` field (docs/generator.md)
    u = [(p[i] - 0.5) / 0.5 for i in range(3)]
    return 1 + 2 * u[0] + 3 * u[1] - u[2]


def store_cycle(sv, store):
    if not os.path.exists('box.vtu'):
        run(sv, 'gen', '--shape', 'box', '--cells', '20000', '-o', 'box.vtu')
    base = ['box.vtu', '-f', 'smooth', '-r', '40', '-s', '3', '--store', store]
    a, _ = resample(sv, *base, '--raw', 'a.raw')
    b, _ = resample(sv, *base, '--raw', 'b.raw')
    check(a.get('store', {}).get('hit') is False and a['store'].get('written') is True, 'first run: %s' % a.get('store'))
    check(b.get('store', {}).get('hit') is True, 'second run did not load from the store: %s' % b.get('store'))
    check(b.get('seconds', {}).get('read', 1) == 0 and b['seconds'].get('resample', 1) == 0,
          'second run read or resampled: %s' % b.get('seconds'))
    check(open('a.raw', 'rb').read() == open('b.raw', 'rb').read(), 'loaded volume differs from the resampled one')
    key = a.get('store', {}).get('key')

    # the same content under a new mtime: re-hashed, same entry
    os.utime('box.vtu')
    c, _ = resample(sv, *base)
    check(c.get('store', {}).get('hit') is True and c['seconds']['read'] > 0,
          'touched file: hit %s, read %s' % (c.get('store'), c.get('seconds')))
    # a changed field, layout, clip, gradients, or a changed file: new entries
    for extra, label in ((['-f', 'blob'], 'field'), (['-r', '41'], 'resolution'), (['-s', '2'], 'supervoxels'),
                         (['--clip', '0,0.5,0,1,0,1'], 'clip'), (['-g', 'central'], 'gradients')):
        args = list(base)
        if extra[0] in args:
            args[args.index(extra[0]) + 1] = extra[1]
        else:
            args += extra
        d, _ = resample(sv, *args)
        check(d.get('store', {}).get('hit') is False and d['store'].get('key') != key,
              'changed %s reused the entry' % label)
    shutil.copy('box.vtu', 'box_orig.vtu')
    run(sv, 'gen', '--shape', 'box', '--cells', '20000', '--jitter', '0.2', '-o', 'box.vtu')
    d, _ = resample(sv, *base, '--raw', 'd.raw')
    check(d.get('store', {}).get('hit') is False, 'a rewritten input returned stale voxels')
    check(open('a.raw', 'rb').read() != open('d.raw', 'rb').read(), 'the jittered mesh resampled the same')
    shutil.copy('box_orig.vtu', 'box.vtu')

    # ls, info, verify, damage, rebuild
    r = run(sv, 'store', 'ls', '--store', store, '--json')
    entries = json.loads(r.stdout) if r.returncode == 0 else []
    check(len(entries) == 7 and any(e['key'] == key for e in entries), 'store ls: %d entries' % len(entries))
    r = run(sv, 'store', 'info', key, '--store', store)
    check(r.returncode == 0 and 'smooth' in r.stdout and '40 x 40 x 40' in r.stdout, 'store info: ' + r.stdout + r.stderr)
    r = run(sv, 'store', 'verify', '--store', store)
    check(r.returncode == 0 and '7 entries checked, 0 damaged' in r.stdout, 'verify: ' + r.stdout + r.stderr)
    data = os.path.join(store, 'entries', key, 'volume.svs')
    with open(data, 'r+b') as f:
        f.seek(os.path.getsize(data) // 3)
        f.write(b'\x00\xff\x00\xff')
    r = run(sv, 'store', 'verify', key, '--store', store)
    check(r.returncode == 1 and 'damaged' in r.stdout and 'checksum' in r.stdout, 'damage not found: ' + r.stdout)
    e, rr = resample(sv, *base, '--raw', 'e.raw')
    check(e.get('store', {}).get('hit') is False and e['store'].get('written') is True and 'damaged' in rr.stderr,
          'damaged entry: %s %s' % (e.get('store'), rr.stderr))
    check(open('a.raw', 'rb').read() == open('e.raw', 'rb').read(), 'rebuilt entry differs')
    r = run(sv, 'store', 'verify', '--store', store)
    check(r.returncode == 0, 'after the rebuild: ' + r.stdout)
    r = run(sv, 'store', 'gc', '--max', '0', '--store', store)
    check(r.returncode == 0 and 'removed 7 entries' in r.stdout, 'gc: ' + r.stdout + r.stderr)
    r = run(sv, 'store', 'ls', '--store', store, '--json')
    check(r.returncode == 0 and json.loads(r.stdout) == [], 'entries after gc --max 0: ' + r.stdout)
    check(run(sv, 'store', 'frobnicate', '--store', store).returncode == 2, 'unknown store action')
    check(run(sv, 'store', 'info', 'nothex', '--store', store).returncode == 1, 'bad key')
    with open(os.path.join(store, 'manifest'), 'w') as f:
        f.write('supervox-store\nversion 42\n')
    r = run(sv, 'resample', *base)
    check(r.returncode == 1 and 'version 42' in r.stderr, 'future store version: ' + r.stderr)


def export(sv, store):
    r = run(sv, 'export', 'box.vtu', '-f', 'linear', '-r', '33x29x25', '-o', 'lin.vdb', '--units', 'K', '--store', store,
            '-g', 'central')
    check(r.returncode == 0, 'export: ' + r.stderr)
    # vdb_print, OpenVDB's own tool
    p = run('vdb_print', '-l', '-m', 'lin.vdb')
    check(p.returncode == 0 and 'Name: linear' in p.stdout and 'Name: linear_gradient' in p.stdout,
          'vdb_print: ' + p.stdout[:400] + p.stderr)
    active_line = [l for l in p.stdout.splitlines() if 'Number of active voxels' in l]
    printed = int(active_line[0].split(':')[1].replace(',', '')) if active_line else -1
    check(printed == 33 * 29 * 25, 'vdb_print counts %d active voxels, want %d (the box is full)' % (printed, 33 * 29 * 25))
    check('units: K' in p.stdout and 'supervox:field: linear' in p.stdout, 'metadata in vdb_print')
    # supervox info reads .vdb files too: each grid, its voxels, box, values and units
    r = run(sv, 'info', 'lin.vdb', '--json')
    info = json.loads(r.stdout) if r.returncode == 0 else {}
    g = {x['name']: x for x in info.get('grids', [])}
    lin = g.get('linear', {})
    check(r.returncode == 0 and set(g) == {'linear', 'linear_gradient'} and lin.get('type') == 'float' and
          lin.get('active_voxels') == 33 * 29 * 25 and lin.get('units') == 'K' and
          max(abs(a - b) for a, b in zip(lin.get('bounds', [9] * 6), [0, 1, 0, 1, 0, 1])) < 1e-9 and
          max(abs(a - b) for a, b in zip(lin.get('range', [9, 9]), [-5, 7])) < 1e-5 and
          g['linear_gradient'].get('type') == 'vec3', 'info of a .vdb: %s %s' % (r.stderr, info))
    r = run(sv, 'info', 'lin.vdb')
    check(r.returncode == 0 and 'OpenVDB, 2 grid(s)' in r.stdout and 'values [-5, 7] K' in r.stdout,
          'info of a .vdb as text: ' + r.stdout + r.stderr)
    # and probe: trilinear in the grid's voxels, the linear field exactly; nan outside
    with open('probe_pts.txt', 'w') as f:
        f.write('0.5 0.5 0.5\n0.13 0.71 0.29\n1 0 1\n1.5 0.5 0.5\n')
    r = run(sv, 'probe', 'lin.vdb', '-f', 'linear', '--points', 'probe_pts.txt')
    got = r.stdout.split() if r.returncode == 0 else []
    want = [-3 + 4 * x + 6 * y - 2 * z for x, y, z in ((0.5, 0.5, 0.5), (0.13, 0.71, 0.29), (1, 0, 1))]
    check(len(got) == 4 and all(abs(float(a) - b) < 1e-5 for a, b in zip(got, want)) and got[3] == 'nan',
          'probe of a .vdb: %s (want %s, nan)' % (got, want))
    r = run(sv, 'probe', 'lin.vdb', '-f', 'nothing', '--points', 'probe_pts.txt')
    check(r.returncode == 1 and "no grid named 'nothing'" in r.stderr, 'probe of a missing grid: ' + r.stderr)
    # pyopenvdb, an independent reader
    grids, meta = vdb.readAll('lin.vdb')
    names = sorted(g.name for g in grids)
    check(names == ['linear', 'linear_gradient'], 'pyopenvdb grids: %s' % names)
    g = vdb.read('lin.vdb', 'linear')
    check(g.activeVoxelCount() == 33 * 29 * 25, 'pyopenvdb active %d' % g.activeVoxelCount())
    lo, hi = g.evalActiveVoxelBoundingBox()
    check(tuple(lo) == (0, 0, 0) and tuple(hi) == (32, 28, 24), 'index box %s %s' % (lo, hi))
    x0 = g.transform.indexToWorld((0, 0, 0))
    x1 = g.transform.indexToWorld((32, 28, 24))
    check(max(abs(a - b) for a, b in zip(x0, (0, 0, 0))) < 1e-12 and max(abs(a - b) for a, b in zip(x1, (1, 1, 1))) < 1e-12,
          'transform corners %s %s' % (x0, x1))
    a = np.zeros((33, 29, 25), dtype=np.float32)
    g.copyToArray(a, ijk=(0, 0, 0))
    worst = 0.0
    for i, j, k in ((0, 0, 0), (32, 28, 24), (5, 17, 3), (16, 14, 12), (31, 1, 22)):
        want = linear(g.transform.indexToWorld((i, j, k)))
        worst = max(worst, abs(a[i, j, k] - want) / max(1.0, abs(want)))
    check(worst < 1e-5, 'values at known points off by %g' % worst)
    check(g['units'] == 'K' and g['supervox:field'] == 'linear' and g['supervox:time'] == 0.0, 'metadata %s' % g.metadata)
    gg = vdb.read('lin.vdb', 'linear_gradient')
    ga = np.zeros((33, 29, 25, 3), dtype=np.float32)
    gg.copyToArray(ga, ijk=(0, 0, 0))
    # d(linear)/dx = 2/0.5 = 4, d/dy = 6, d/dz = -2
    check(np.allclose(ga[16, 14, 12], (4, 6, -2), rtol=1e-4), 'gradient %s' % ga[16, 14, 12])
    # a shell: inactive outside the mesh, a Blender name, and a second export from the store
    run(sv, 'gen', '--shape', 'shell', '--cells', '20000', '-o', 'shell.vtu')
    for attempt in range(2):
        r = run(sv, 'export', 'shell.vtu', '-f', 'smooth', '-r', '48', '-o', 'shell.vdb', '--grid-name', 'density',
                '--store', store, '--half')
        check(r.returncode == 0 and ('from the store' in r.stdout) == (attempt == 1), 'shell export: ' + r.stdout + r.stderr)
    s = vdb.read('shell.vdb', 'density')
    n = s.activeVoxelCount()
    check(0.2 * 48 ** 3 < n < 0.7 * 48 ** 3, 'shell: %d of %d voxels active' % (n, 48 ** 3))
    check(not s.getConstAccessor().isValueOn((24, 24, 24)), 'the shell centre is active')
    check(s.saveFloatAsHalf, 'half floats not recorded')
    check(run(sv, 'export', 'box.vtu', '-f', 'nothing', '-o', 'x.vdb', '--store', store).returncode == 1,
          'missing field exported')
    check(not os.path.exists('x.vdb'), 'a failed export left a file')


def export_vti(sv, store):
    """VTK XML image data read back by VTK's own reader: the lattice, the analytic values, the
    gradient, NaN outside the mesh, and a refused layout."""
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
    r = run(sv, 'export', 'box.vtu', '-f', 'linear', '-r', '33x29x25', '-o', 'lin.vti', '--store', store, '-g', 'central')
    check(r.returncode == 0 and 'VTK image data' in r.stdout, 'export .vti: ' + r.stdout + r.stderr)
    rd = vtk.vtkXMLImageDataReader()
    rd.SetFileName('lin.vti')
    rd.Update()
    im = rd.GetOutput()
    check(im.GetDimensions() == (33, 29, 25) and max(abs(a - b) for a, b in zip(im.GetSpacing(), (1 / 32, 1 / 28, 1 / 24)))
          < 1e-12 and im.GetOrigin() == (0, 0, 0), 'vti lattice: %s %s %s' % (im.GetDimensions(), im.GetSpacing(),
                                                                              im.GetOrigin()))
    arr = im.GetPointData().GetArray('linear')
    grad = im.GetPointData().GetArray('linear_gradient')
    if arr is None or grad is None:
        fail('vti arrays: %s' % [im.GetPointData().GetArrayName(i) for i in range(im.GetPointData().GetNumberOfArrays())])
        return
    a, g = vtk_to_numpy(arr), vtk_to_numpy(grad)
    pts = np.array([im.GetPoint(i) for i in range(im.GetNumberOfPoints())])
    want = -3 + 4 * pts[:, 0] + 6 * pts[:, 1] - 2 * pts[:, 2]  # the generator's linear field on the unit box
    check(np.max(np.abs(a - want)) < 1e-5 and np.max(np.abs(g - [4, 6, -2])) < 1e-3,
          'vti values off by %g, gradients by %g' % (np.max(np.abs(a - want)), np.max(np.abs(g - [4, 6, -2]))))
    r = run(sv, 'export', 'box.vtu', '-f', 'linear', '-r', '9', '-o', 'lin.raw', '--store', store)
    check(r.returncode == 2 and '.vdb' in r.stderr and not os.path.exists('lin.raw'), 'export to .raw: ' + r.stderr)
    r = run(sv, 'export', 'box.vtu', '-f', 'linear', '-r', '9', '-o', 'long.vti', '--store', store, '--grid-name', '&' * 400)
    check(r.returncode == 1 and 'too long' in r.stderr and not os.path.exists('long.vti'), 'a name too long: ' + r.stderr)
    run(sv, 'gen', '--shape', 'shell', '--cells', '20000', '-o', 'shell_vti.vtu')
    r = run(sv, 'export', 'shell_vti.vtu', '-f', 'smooth', '-r', '24', '-o', 'shell.vti', '--no-store')
    rd.SetFileName('shell.vti')
    rd.Update()
    s = vtk_to_numpy(rd.GetOutput().GetPointData().GetArray('smooth'))
    nan = int(np.isnan(s).sum())
    check(r.returncode == 0 and 0.2 * s.size < nan < 0.8 * s.size and np.nanmax(np.abs(s)) <= 1,
          'shell .vti: %d of %d NaN (outside the mesh)' % (nan, s.size))


def export_series(sv, store):
    """--time-steps: one file a step, each with its step and time, the steps different."""
    run(sv, 'gen', '--shape', 'fault', '--cells', '3000', '--steps', '3', '-o', 'ser.pvd')
    r = run(sv, 'export', 'ser.pvd', '-f', 'smooth', '-r', '16', '-o', 'ser.vdb', '--store', store, '--time-steps', 'all')
    check(r.returncode == 0 and all(os.path.exists('ser_t%04d.vdb' % t) for t in range(3)) and
          not os.path.exists('ser.vdb'), 'a .vdb series: ' + r.stdout + r.stderr)
    arrays = []
    for t in range(3):
        if not os.path.exists('ser_t%04d.vdb' % t):
            return
        g, meta = vdb.readAll('ser_t%04d.vdb' % t)
        a = np.zeros((16, 16, 16), dtype=np.float32)
        g[0].copyToArray(a)
        arrays.append(a)
        check(g[0].metadata.get('supervox:step') == t, 'step %d records step %s' % (t, g[0].metadata.get('supervox:step')))
    check(np.abs(arrays[1] - arrays[2]).max() > 1e-3, 'the steps of the series are the same')
    r = run(sv, 'export', 'ser.pvd', '-f', 'smooth', '-r', '16', '-o', 'ser.vti', '--store', store, '--time-steps', '1:2')
    check(r.returncode == 0 and os.path.exists('ser_t0002.vti') and not os.path.exists('ser_t0000.vti'),
          'a .vti series: ' + r.stderr)
    r = run(sv, 'export', 'ser.pvd', '-f', 'smooth', '-r', '16', '-o', 'x.vdb', '--store', store, '--time-steps', '3')
    check(r.returncode == 2 and 'time-steps' in r.stderr, '--time-steps beyond the series: ' + r.stderr)


def import_grid(sv, store):
    # a grid written by pyopenvdb: a linear ramp in an anisotropic, translated lattice, plus an
    # active tile (filled region, not voxels)
    g = vdb.FloatGrid()
    g.name = 'ramp'
    a = np.fromfunction(lambda i, j, k: 0.5 * i + 2.0 * j - k, (20, 18, 12), dtype=np.float32)
    g.copyFromArray(a, ijk=(-4, 3, 8))
    g.fill((32, 32, 32), (47, 47, 47), 7.0, True)
    xf = vdb.createLinearTransform(0.25)
    xf.translate((100.0, 200.0, -50.0))
    g.transform = xf
    vec = vdb.Vec3SGrid()
    vec.name = 'wind'
    vec.copyFromArray(np.ones((4, 4, 4, 3), dtype=np.float32))
    vdb.write('ext.vdb', grids=[g, vec])
    o, _ = resample(sv, 'ext.vdb', '-f', 'ramp', '-s', '2', '--store', store, '--raw', 'ext.raw')
    if not o:
        return
    lat = o['lattice']
    check(lat == [52, 45, 40], 'lattice of the active box: %s' % lat)
    raw = np.fromfile('ext.raw', dtype=np.float32).reshape(lat[2], lat[1], lat[0])  # z, y, x
    # raw index (x, y, z) is grid voxel (-4, 3, 8) + (x, y, z); what is active there, pyopenvdb
    # says (copyFromArray leaves the ramp's zeros inactive)
    acc = g.getConstAccessor()
    want = np.full(raw.shape, np.nan, dtype=np.float32)
    for x in range(lat[0]):
        for y in range(lat[1]):
            for z in range(lat[2]):
                v, on = acc.probeValue((x - 4, y + 3, z + 8))
                if on:
                    want[z, y, x] = v
    same = np.array_equal(np.isnan(raw), np.isnan(want)) and np.array_equal(raw[~np.isnan(raw)], want[~np.isnan(want)])
    check(same, 'imported values differ: %d active, want %d' % ((~np.isnan(raw)).sum(), (~np.isnan(want)).sum()))
    check((~np.isnan(want)).sum() == g.activeVoxelCount(), 'the reference misses voxels')
    check(o['range'] == [float(np.nanmin(want)), float(np.nanmax(want))], 'import range %s' % o.get('range'))
    p, _ = resample(sv, 'ext.vdb', '-f', 'ramp', '-s', '2', '--store', store)
    check(p.get('store', {}).get('hit') is True, 'second import not from the store')
    # a clip window: the voxels whose centres lie in it (x 100..102 is voxels 0..8), then none again
    c, _ = resample(sv, 'ext.vdb', '-f', 'ramp', '-s', '2', '--store', store, '--clip', '100,102,-1e9,1e9,-1e9,1e9')
    check(c.get('lattice') == [9, 45, 40] and c.get('store', {}).get('hit') is False, 'clipped import: %s' % c.get('lattice'))
    u, _ = resample(sv, 'ext.vdb', '-f', 'ramp', '-s', '2', '--store', store)
    check(u.get('lattice') == lat and u.get('store', {}).get('hit') is True, 'after a clipped run: %s' % u.get('lattice'))
    r = run(sv, 'resample', 'ext.vdb', '-f', 'wind', '--store', store)
    check(r.returncode == 1 and 'not a float grid' in r.stderr, 'vec3 grid: ' + r.stderr)
    r = run(sv, 'resample', 'ext.vdb', '-f', 'nothing', '--store', store)
    check(r.returncode == 1 and "no grid named 'nothing'" in r.stderr, 'missing grid: ' + r.stderr)
    r = run(sv, 'export', 'ext.vdb', '-f', 'ramp', '-o', 'back.vdb', '--store', store)
    check(r.returncode == 0, 'export of an imported grid: ' + r.stderr)
    if r.returncode == 0:
        b = vdb.read('back.vdb', 'ramp')
        check(b.activeVoxelCount() == g.activeVoxelCount(), 'round trip through supervox: %d vs %d active' %
              (b.activeVoxelCount(), g.activeVoxelCount()))


def main():
    sv, work = (os.path.abspath(a) for a in sys.argv[1:3])
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    os.chdir(work)
    for cmd in ('resample', 'export', 'store'):
        r = run(sv, cmd, '--help')
        check(r.returncode == 0 and 'usage: supervox ' + cmd in r.stdout and '--store' in r.stdout, cmd + ' --help')
    store_cycle(sv, os.path.join(work, 'store'))
    # half floats: the first run already gives what later runs load, bit for bit
    hs = os.path.join(work, 'store_half')
    h1, _ = resample(sv, 'box.vtu', '-f', 'smooth', '-r', '30', '--store', hs, '--half', '-g', 'central', '--raw', 'h1.raw')
    h2, _ = resample(sv, 'box.vtu', '-f', 'smooth', '-r', '30', '--store', hs, '--half', '-g', 'central', '--raw', 'h2.raw')
    full, _ = resample(sv, 'box.vtu', '-f', 'smooth', '-r', '30', '--no-store', '--raw', 'h0.raw')
    check(h2.get('store', {}).get('hit') is True and open('h1.raw', 'rb').read() == open('h2.raw', 'rb').read(),
          'half floats: the loaded volume differs from the first run')
    a0, a1 = np.fromfile('h0.raw', dtype=np.float32), np.fromfile('h1.raw', dtype=np.float32)
    err = float(np.nanmax(np.abs(a0 - a1)))
    check(0 < err <= 2.0 ** -11, 'half floats: error %g' % err)
    export(sv, os.path.join(work, 'store2'))
    export_vti(sv, os.path.join(work, 'store2'))
    export_series(sv, os.path.join(work, 'store2'))
    import_grid(sv, os.path.join(work, 'store3'))
    print('%d failures' % len(failures))
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
