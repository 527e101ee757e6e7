#!/usr/bin/python3
"""Surfaces drawn in the volume, as a user of `supervox render` meets them: an isosurface drawn
alone covers exactly the pixels whose rays meet the .vtp `supervox surface` writes (VTK's
vtkOBBTree casts them); a slice seen head on has the lit colour exactly; an opaque slice hides
the volume behind it and keeps the volume in front; a control file draws what the command
draws; each step of a series its own surface; 1 and 3 ranks the same picture (within 1/255) of
the same triangles, and `supervox surface` under mpirun (2-4 ranks) the same triangle set (a
boundary too); a rank without a piece, supervoxels cut by repartition, image-space refinement
and a far eye keep the picture; clear errors.

usage: test_render_surfaces.py SUPERVOX MPIEXEC WORKDIR
"""
import json
import os
import shutil
import sys

import vtk

from cli_util import check, compare, finish, run

W = 60
DOWN = ['--eye', '0.5,0.5,3', '--at', '0.5,0.5,0', '--up', '0,1,0', '--ortho', '1.2', '--size', '%dx%d' % (W, W),
        '--no-store']


def pixels(path):
    """The 8-bit RGB of a PNG, rows from the top: [row][column] -> (r, g, b)."""
    reader = vtk.vtkPNGReader()
    reader.SetFileName(path)
    reader.Update()
    img = reader.GetOutput()
    w, h, _ = img.GetDimensions()
    sc = img.GetPointData().GetScalars()
    n = sc.GetNumberOfComponents()
    return [[tuple(int(sc.GetComponent((h - 1 - j) * w + i, k)) for k in range(3)) for i in range(w)]
            for j in range(h)] if n >= 3 else []


def triangle_set(path):
    """A .vtp's triangles as a set of their corners' coordinates (sorted within each triangle)."""
    rd = vtk.vtkXMLPolyDataReader()
    rd.SetFileName(path)
    rd.Update()
    poly = rd.GetOutput()
    out = set()
    ids = vtk.vtkIdList()
    for c in range(poly.GetNumberOfCells()):
        poly.GetCellPoints(c, ids)
        out.add(tuple(sorted(poly.GetPoint(ids.GetId(k)) for k in range(ids.GetNumberOfIds()))))
    return out


def centre(i, j):
    """The world x, y of pixel (column i, row j) of the DOWN camera (1.2 wide, centred on 0.5)."""
    return -0.1 + (i + 0.5) * 1.2 / W, 1.1 - (j + 0.5) * 1.2 / W


def main():
    sv, mpiexec, work = sys.argv[1], sys.argv[2], os.path.abspath(sys.argv[3])
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    os.chdir(work)
    run(sv, 'gen', '--shape', 'box', '--cells', '20000', '--jitter', '0.2', '-o', 'box.vtu')

    # an isosurface alone: opaque exactly where VTK's rays meet the same surface
    r = run(sv, 'render', 'box.vtu', '-f', 'smooth', '--isosurface', 'smooth:0.5', '--surface-only',
            '--surface-color', '1,1,1', *DOWN, '-o', 'iso_only.png', '--json')
    check(r.returncode == 0, 'render --isosurface --surface-only: ' + r.stderr)
    got = json.loads(r.stdout) if r.returncode == 0 else {}
    r = run(sv, 'surface', 'box.vtu', '--isosurface', 'smooth:0.5', '-o', 'iso.vtp', '--json')
    tris = json.loads(r.stdout)['triangles'] if r.returncode == 0 else -1
    check(got.get('surface_triangles') == tris and tris > 0, 'triangles drawn %s, of the surface %s' %
          (got.get('surface_triangles'), tris))
    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName('iso.vtp')
    reader.Update()
    tree = vtk.vtkOBBTree()
    tree.SetDataSet(reader.GetOutput())
    tree.BuildLocator()
    img = pixels('iso_only.png')
    wrong = covered = 0
    for j in range(W):
        for i in range(W):
            x, y = centre(i, j)
            pts = vtk.vtkPoints()
            tree.IntersectWithLine((x, y, 3), (x, y, -2), pts, None)
            hit = pts.GetNumberOfPoints() > 0
            covered += hit
            wrong += hit != (max(img[j][i]) > 0) if img else 1
    check(wrong <= 2 and covered > W * W // 10, 'surface alone: %d of %d covered pixels wrong' % (wrong, covered))
    print('isosurface alone: %d pixels covered, %d differ from VTK\'s rays' % (covered, wrong))

    # a slice seen head on: (c (ambient + diffuse) + specular) = c + 0.2, everywhere over the box
    r = run(sv, 'render', 'box.vtu', '-f', 'smooth', '--slice', 'plane:0.5,0.5,0.5,0,0,1', '--surface-only',
            '--surface-color', '0.5,0.25,0', *DOWN, '-o', 'slice_only.png')
    check(r.returncode == 0, 'render --slice: ' + r.stderr)
    img = pixels('slice_only.png')
    want = (0.7 * 255, 0.45 * 255, 0.2 * 255)
    off = inside = outside = 0
    for j in range(W):
        for i in range(W):
            x, y = centre(i, j)
            if 0.01 < x < 0.99 and 0.01 < y < 0.99:
                inside += 1
                off = max(off, max(abs(img[j][i][k] - want[k]) for k in range(3)))
            elif not (-0.01 < x < 1.01 and -0.01 < y < 1.01):
                outside += max(img[j][i]) > 0
    check(off <= 1 and outside == 0 and inside > 2000, 'slice head on: %d pixels within %g of the lit colour, %d lit '
          'outside the box' % (inside, off, outside))

    # an opaque slice in the volume: the volume in front of it kept (brighter than the slice alone),
    # the volume behind it hidden (the same over any volume below it)
    vol = ['-f', 'smooth', '--opacity', '-1:0.3,1:0.3', '--opacity-unit', '0.5', *DOWN]
    cut = ['--slice', 'plane:0.5,0.5,0.5,0,0,1', '--surface-color', '0.5,0.25,0']
    run(sv, 'render', 'box.vtu', *vol, *cut, '-o', 'slice_vol.png')
    run(sv, 'render', 'box.vtu', *vol, *cut, '--clip', '0,1,0,1,0.45,1', '-o', 'slice_vol_clip.png')
    run(sv, 'render', 'box.vtu', *vol, '-o', 'vol.png')
    c_behind = compare(sv, 'slice_vol.png', 'slice_vol_clip.png')
    c_slice = compare(sv, 'slice_vol.png', 'slice_only.png')
    c_vol = compare(sv, 'slice_vol.png', 'vol.png')
    check(c_behind['max'] <= 2 / 255 and c_slice['max'] > 0.05 and c_vol['max'] > 0.05,
          'opaque slice: the volume behind it shows (%g), the volume in front does not (%g), the slice does not (%g)' %
          (c_behind['max'], c_slice['max'], c_vol['max']))

    # a control file draws what the command draws
    opts = ['-f', 'smooth', '--isosurface', 'smooth:-0.5,0.5', '--surface-opacity', '0.6', '--slice',
            'sphere:0.5,0.5,0.5,0.35', '--color-by', 'blob', '--size', '80x64']
    r = run(sv, 'render', 'box.vtu', *opts, '--no-store', '-o', 'cmd.png')
    check(r.returncode == 0, 'render with surfaces: ' + r.stderr)
    with open('control.json', 'w') as f:
        json.dump({'datasets': [{'file': 'box.vtu', 'field': 'smooth', 'no-store': True, 'images': [
            {'output': 'ctl.png', 'isosurface': 'smooth:-0.5,0.5', 'surface-opacity': 0.6,
             'slice': 'sphere:0.5,0.5,0.5,0.35', 'color-by': 'blob', 'size': [80, 64]}]}]}, f)
    r = run(sv, 'render', 'control.json')
    check(r.returncode == 0 and compare(sv, 'cmd.png', 'ctl.png')['max'] == 0,
          'control file against the command: %s' % r.stderr)

    # a series: each step's own surface, the same as that step alone
    run(sv, 'gen', '--shape', 'box', '--cells', '6000', '--steps', '2', '-o', 'series.pvd')
    sargs = ['series.pvd', '-f', 'blob', '--isosurface', 'blob:0.3', '--size', '64x64', '--range', '0,1', '--no-store']
    r = run(sv, 'render', *sargs, '--time-steps', 'all', '-o', 'ser.png')
    check(r.returncode == 0, 'series with surfaces: ' + r.stderr)
    run(sv, 'render', *sargs, '--step', '1', '-o', 'step1.png')
    c1 = compare(sv, 'ser_t0001.png', 'step1.png')
    c01 = compare(sv, 'ser_t0000.png', 'ser_t0001.png')
    check(c1['max'] <= 1 / 255 + 1e-6 and c01['max'] > 0.05, 'series: step 1 %g off the step alone, steps differ by %g' %
          (c1['max'], c01['max']))

    # over ranks: the same picture of the same triangles, pieces and a single file
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT='1', OMPI_ALLOW_RUN_AS_ROOT_CONFIRM='1',
               OMPI_MCA_rmaps_base_oversubscribe='1')
    run(sv, 'gen', '--shape', 'box', '--cells', '20000', '--jitter', '0.2', '--pieces', '4', '--overlap', '1', '-o',
        'pieces.pvtu')
    for name in ('pieces.pvtu', 'box.vtu'):
        args = [name, *opts, '--no-store', '--json']
        one = run(sv, 'render', *args, '-o', 'one.png')
        three = run(mpiexec, '-n', '3', '--oversubscribe', sv, 'render', *args, '-o', 'three.png', env=env)
        t1 = json.loads(one.stdout).get('surface_triangles') if one.returncode == 0 else -1
        t3 = json.loads(three.stdout).get('surface_triangles') if three.returncode == 0 else -2
        c = compare(sv, 'one.png', 'three.png')
        check(c['max'] <= 1 / 255 + 1e-6 and t1 == t3 and t1 > 0, '%s at 3 ranks: max %g, triangles %s and %s %s' %
              (name, c['max'], t1, t3, three.stderr[-300:]))
        r1 = run(sv, 'surface', name, '--isosurface', 'smooth:0.5', '-o', 's1.vtp', '--json')
        one_set = triangle_set('s1.vtp')
        for n in ((2, 3, 4) if name == 'pieces.pvtu' else (3,)):
            rn = run(mpiexec, '-n', str(n), '--oversubscribe', sv, 'surface', name, '--isosurface', 'smooth:0.5',
                     '-o', 's%d.vtp' % n, '--json', env=env)
            jn = json.loads(rn.stdout) if rn.returncode == 0 else {}
            got = triangle_set('s%d.vtp' % n) if rn.returncode == 0 else set()
            j1 = json.loads(r1.stdout) if r1.returncode == 0 else {}
            check(r1.returncode == 0 and rn.returncode == 0 and got == one_set and len(got) > 1000 and
                  jn.get('ranks') == n and jn.get('cells') == j1.get('cells'),
                  'supervox surface %s at %d ranks: %d triangles, %d of one process\'s %d, cells %s and %s %s' %
                  (name, n, len(got), len(got & one_set), len(one_set), jn.get('cells'), j1.get('cells'),
                   rn.stderr[-300:]))

    # a rank without a piece (3 ranks, 2 pieces), supervoxels cut by repartition, the boundary over
    # ranks (the faces between pieces are not the mesh's), image-space refinement, a far eye
    run(sv, 'gen', '--shape', 'box', '--cells', '20000', '--pieces', '2', '-o', 'two.pvtu')
    r = run(sv, 'render', 'two.pvtu', *opts, '--no-store', '-o', 'two1.png')
    r3 = run(mpiexec, '-n', '3', '--oversubscribe', sv, 'render', 'two.pvtu', *opts, '--no-store', '-o', 'two3.png',
             env=env)
    c = compare(sv, 'two1.png', 'two3.png') if r.returncode == 0 and r3.returncode == 0 else {'max': 1}
    check(c['max'] <= 1 / 255 + 1e-6, '3 ranks over 2 pieces: max %g %s' % (c['max'], r3.stderr[-300:]))
    r2 = run(mpiexec, '-n', '2', '--oversubscribe', sv, 'render', 'box.vtu', *opts, '--no-store', '--imbalance', '0',
             '--cuts', '4', '--json', '-o', 'cut.png', env=env)
    cuts = json.loads(r2.stdout).get('rebalance', {}).get('cuts', 0) if r2.returncode == 0 else -1
    c = compare(sv, 'cmd.png', 'cut.png') if r2.returncode == 0 else {'max': 1}
    check(c['max'] <= 1 / 255 + 1e-6 and cuts > 0, 'supervoxels cut at 2 ranks (%d cuts): max %g %s' %
          (cuts, c['max'], r2.stderr[-300:]))
    one_b = run(sv, 'surface', 'pieces.pvtu', '--boundary', '-o', 'b1.vtp')
    two_b = run(mpiexec, '-n', '2', '--oversubscribe', sv, 'surface', 'pieces.pvtu', '--boundary', '-o', 'b2.vtp',
                env=env)
    got = triangle_set('b2.vtp') if two_b.returncode == 0 else set()
    check(one_b.returncode == 0 and got == triangle_set('b1.vtp') and len(got) > 100,
          'the boundary at 2 ranks: %d triangles, one process %d %s' % (len(got), len(triangle_set('b1.vtp')),
                                                                     two_b.stderr[-300:]))
    # a slice one pixel wide, in the column between the coarse grid's corners and middles
    thin = ['-f', 'smooth', '--slice', 'plane:0.509,0.5,0.5,1,0,0.004', '--surface-only',
            *[a if a != '%dx%d' % (W, W) else '200x200' for a in DOWN]]
    run(sv, 'render', 'box.vtu', *thin, '-o', 'thin.png')
    run(sv, 'render', 'box.vtu', *thin, '--image-tolerance', '0.05', '-o', 'thin_refined.png')
    c = compare(sv, 'thin.png', 'thin_refined.png')
    lit = sum(1 for row in pixels('thin.png') for p in row if max(p) > 0)
    check(c['max'] == 0 and lit > 20, 'a thin slice with image-space refinement: max %g, %d pixels lit' %
          (c['max'], lit))
    far = [a if a != '0.5,0.5,3' else '0.5,0.5,1e7' for a in DOWN]
    sphere = ['-f', 'smooth', '--slice', 'sphere:0.5,0.5,0.5,0.3', '--surface-only']
    run(sv, 'render', 'box.vtu', *sphere, *DOWN, '-o', 'near.png')
    run(sv, 'render', 'box.vtu', *sphere, *far, '-o', 'far.png')
    c = compare(sv, 'near.png', 'far.png')
    check(c['max'] <= 2 / 255, 'a sphere slice seen from 1e7 away (orthographic): max %g off the near view' % c['max'])

    # errors
    for args, code, says in (
            (['--isosurface', 'nosuch:1'], 1, 'nosuch'),
            (['--isosurface', 'smooth'], 2, 'isosurface'),
            (['--slice', 'cube:1'], 2, 'slice'),
            (['--surface-only'], 2, 'go with'),
            (['--isosurface', 'smooth:0.5', '--surface-opacity', '0'], 2, 'surface-opacity'),
            (['--isosurface', 'smooth:0.5', '--surface-color', '2,0,0'], 2, 'surface-color'),
            (['--isosurface', 'smooth:0.5', '--surface-color', '1,1,1', '--color-by', 'blob'], 2, 'not both'),
            (['--isosurface', 'smooth:0.5', '--reference'], 2, 'reference')):
        r = run(sv, 'render', 'box.vtu', '-f', 'smooth', '--size', '32x32', '--no-store', *args, '-o', 'bad.png')
        check(r.returncode == code and says in r.stderr, '%s: exit %d (want %d), %s' % (args, r.returncode, code,
                                                                                       r.stderr[-300:]))
    finish()


if __name__ == '__main__':
    main()
