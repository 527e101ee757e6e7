#!/usr/bin/python3
"""supervox against the real meshes in ../shared/realdata (skips, exit 77, when absent).

1. `supervox info --json` gives every dataset's counts, cell types, bounds, arrays and ranges,
   and its quality figures (inverted and zero-volume cells, duplicate points, boundary and
   non-manifold faces) as its meta.json records them.
2. `supervox probe` agrees with VTK's own vtkProbeFilter at random points.
3. `supervox resample` agrees with vtkResampleToImage on the same lattice.
4. (exodus) the Exodus II originals read directly (libexodusii) are the meshes VTK's Exodus
   reader made of them: counts, cell types, bounds, no inverted cell, and the same picture.
5. (surface) `supervox surface` against VTK on the real meshes: an isosurface at the middle of a
   point field's range with vtkContourFilter's area (1e-6 on tetrahedra, else 3%), and a plane
   through the middle with vtkCutter's (1e-6); no edge in more than two triangles.
Every disagreement must have a reason VTK's own cell evaluation confirms.

usage: test_realdata.py SUPERVOX REALDATA [info|probe|resample|render|exodus|surface WORKDIR]
"""
import json
import math
import os
import subprocess
import sys

import numpy as np

from cli_util import poly_area

SKIP = 77
failures = []


def fail(msg):
    failures.append(msg)
    print('FAIL', msg, file=sys.stderr)


def close(a, b, rel):
    return abs(a - b) <= rel * max(1.0, abs(b))


def info(sv, path):
    r = subprocess.run([sv, 'info', '--json', path], capture_output=True, text=True)
    if r.returncode != 0:
        fail('%s: supervox info failed: %s' % (path, r.stderr))
        return None
    return json.loads(r.stdout)


def check_info(sv, root):
    names = sorted(d for d in os.listdir(root) if os.path.exists(os.path.join(root, d, 'meta.json')))
    checked = 0
    for name in names:
        meta = json.load(open(os.path.join(root, name, 'meta.json')))
        vtu = os.path.join(root, name, name + '.vtu')
        if not os.path.exists(vtu):
            continue
        o = info(sv, vtu)
        if o is None:
            continue
        checked += 1
        s = meta['summary']
        for k in ('points', 'cells'):
            if o[k] != s[k]:
                fail('%s: %s %s, meta.json says %s' % (name, k, o[k], s[k]))
        for t, n in s['cell_types'].items():
            if o['cell_types'].get(t) != n:
                fail('%s: %s cells %s, meta.json says %s' % (name, t, o['cell_types'].get(t), n))
        # meta.json rounds bounds to 6 decimals and ranges to 6 significant digits
        if any(abs(a - b) > 1e-6 + 1e-12 * abs(b) for a, b in zip(o['bounds'], s['bounds'])):
            fail('%s: bounds %s, meta.json says %s' % (name, o['bounds'], s['bounds']))
        for assoc in ('point_data', 'cell_data'):
            mine = {a['name']: a for a in o[assoc]}
            for a in s[assoc]:
                m = mine.get(a['name'])
                if m is None:
                    fail('%s: no %s array %s' % (name, assoc, a['name']))
                    continue
                if m['ncomp'] != a['ncomp']:
                    fail('%s: %s has %d components, meta.json says %d' % (name, a['name'], m['ncomp'], a['ncomp']))
                if a['range'] and any(abs(x - y) > 1e-5 * abs(y) + 1e-300 for x, y in zip(m['range'], a['range'])):
                    fail('%s: %s range %s, meta.json says %s' % (name, a['name'], m['range'], a['range']))
        q = o['quality']
        for t, v in meta['orientation'].items():
            inv, zero = q['inverted'][t], q['zero_volume'][t]
            if name == 'unisim2_reservoir':
                # meta.json counts only volumes that are exactly 0.0; supervox counts |V| <= 1e-12 h^3,
                # which also takes in 866 flat cells whose volume is rounding noise (|V|/h^3 ~ 1e-19)
                # at these UTM coordinates, and those have either sign in meta.json's count.
                if not (zero >= v['n_zero'] and inv <= v['n_neg'] <= inv + zero - v['n_zero']):
                    fail('%s: %s inverted %d zero %d vs meta.json %d %d' % (name, t, inv, zero, v['n_neg'], v['n_zero']))
            elif inv != v['n_neg'] or zero != v['n_zero']:
                fail('%s: %s inverted %d zero-volume %d, meta.json says %d %d' % (name, t, inv, zero, v['n_neg'], v['n_zero']))
        if q['duplicate_points'] != meta['coincident_duplicate_points']:
            fail('%s: duplicate points %d, meta.json says %d' % (name, q['duplicate_points'], meta['coincident_duplicate_points']))
        f = meta['faces']
        for mine, theirs in (('faces', 'faces_total_unique'), ('boundary_faces', 'boundary_faces'),
                             ('nonmanifold_faces', 'nonmanifold_faces')):
            if q[mine] != f[theirs]:
                fail('%s: %s %d, meta.json says %d' % (name, mine, q[mine], f[theirs]))
    # The published pieces of the blood vessel set, read as one .pvtu: interface points stay
    # duplicated (no global ids), so points = the sum over pieces.
    pvtu = os.path.join(root, 'pvtu_blood_vessels', 'pieces', 'pvtu_blood_vessels.pvtu')
    if os.path.exists(pvtu):
        meta = json.load(open(os.path.join(root, 'pvtu_blood_vessels', 'meta.json')))
        o = info(sv, pvtu)
        if o:
            if o['pieces'] != len(meta['pieces']) or o['cells'] != sum(p['cells'] for p in meta['pieces']) or \
                    o['points'] != sum(p['points'] for p in meta['pieces']):
                fail('pvtu_blood_vessels.pvtu: %s pieces %s cells %s points' % (o['pieces'], o['cells'], o['points']))
    uni = os.path.join(root, 'unisim2_reservoir', 'unisim2_reservoir.vtu')
    if os.path.exists(uni):
        o = info(sv, uni)
        if o and o['quality']['hidden_cells'] != 14775:
            fail('unisim2: %d hidden cells, README says 14775' % o['quality']['hidden_cells'])
    print('info: %d datasets compared with meta.json' % checked, file=sys.stderr)
    return checked


PROBES = [  # dataset, array, association
    ('vtk_disk_out_ref', 'Temp', 'point'),
    ('vtk_disk_out_ref', 'V', 'point'),
    ('gwb_sphere_plume', 'Temperature', 'point'),
    ('vtk_post_tets', 'Pressure', 'point'),
    ('pyvista_notch', 'Nodal Stress', 'point'),
    ('vtk_can', 'DISPL', 'point'),
    ('specfem3d_mount_st_helens', 'vp', 'cell'),
    ('pyvista_fea_bracket', 'Equivalent (von-Mises) Stress (psi)', 'cell'),
    ('vtk_cgns_sqnz', 'Density', 'cell'),
    ('pylith_crustal_strikeslip3d', 'gmsh_physical', 'cell'),
    ('meshio_flac3d_mixed', 'zone_group', 'cell'),
]


def vtk_probe(vtu, pts):
    import vtk
    from vtk.util.numpy_support import numpy_to_vtk, vtk_to_numpy
    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(vtu)
    r.Update()
    p = vtk.vtkPoints()
    p.SetData(numpy_to_vtk(pts, deep=1))
    poly = vtk.vtkPolyData()
    poly.SetPoints(p)
    pr = vtk.vtkProbeFilter()
    pr.SetInputData(poly)
    pr.SetSourceData(r.GetOutput())
    pr.Update()
    out = pr.GetOutput()
    valid = vtk_to_numpy(out.GetPointData().GetArray(pr.GetValidPointMaskArrayName())).astype(bool)
    return out, valid, r.GetOutput()


def cell_depth(grid, p):
    """How deep p lies inside the closest cell, in parametric units (negative outside), by VTK's
    own cell evaluation; and whether a cell was found at distance 0."""
    import vtk
    if not hasattr(cell_depth, 'locators'):
        cell_depth.locators = {}
    loc = cell_depth.locators.get(id(grid))
    if loc is None:
        loc = vtk.vtkCellLocator()
        loc.SetDataSet(grid)
        loc.BuildLocator()
        cell_depth.locators[id(grid)] = (loc, grid)
    else:
        loc = loc[0]
    cp, cid, sid, d2 = [0.0] * 3, vtk.reference(0), vtk.reference(0), vtk.reference(0.0)
    loc.FindClosestPoint(list(p), cp, cid, sid, d2)
    cell = grid.GetCell(cid.get())
    pc, w = [0.0] * 3, [0.0] * cell.GetNumberOfPoints()
    cell.EvaluatePosition(list(p), [0.0] * 3, vtk.reference(0), pc, vtk.reference(0.0), w)
    r, s_, t = pc
    kind = cell.GetCellType()
    if kind == vtk.VTK_TETRA:
        depth = min(r, s_, t, 1 - r - s_ - t)
    elif kind == vtk.VTK_WEDGE:
        depth = min(r, s_, 1 - r - s_, t, 1 - t)
    else:
        depth = min(r, 1 - r, s_, 1 - s_, t, 1 - t)
    return depth, d2.get() == 0.0


def cells_holding(grid, p, tol=1e-9):
    """The cells whose own evaluation (VTK's) puts p inside within tol (parametric)."""
    import vtk
    if not hasattr(cells_holding, 'loc'):
        cells_holding.loc = {}
    loc = cells_holding.loc.get(id(grid))
    if loc is None:
        loc = vtk.vtkCellLocator()
        loc.SetDataSet(grid)
        loc.BuildLocator()
        cells_holding.loc[id(grid)] = loc
    ids = vtk.vtkIdList()
    e = 1e-6 * max(grid.GetLength(), 1e-300)
    loc.FindCellsWithinBounds([p[0] - e, p[0] + e, p[1] - e, p[1] + e, p[2] - e, p[2] + e], ids)
    out = []
    for q in range(ids.GetNumberOfIds()):
        c = grid.GetCell(ids.GetId(q))
        pc, w = [0.0] * 3, [0.0] * c.GetNumberOfPoints()
        sub, d2 = vtk.reference(0), vtk.reference(0.0)
        c.EvaluatePosition(list(p), [0.0] * 3, sub, pc, d2, w)
        r, s_, t = pc
        k = c.GetCellType()
        depth = min(r, s_, t, 1 - r - s_ - t) if k == vtk.VTK_TETRA else min(r, s_, 1 - r - s_, t, 1 - t) \
            if k == vtk.VTK_WEDGE else min(r, 1 - r, s_, 1 - s_, t, 1 - t)
        if depth >= -tol:
            out.append(ids.GetId(q))
    return out


def value_in_cell(grid, cid, p, array, assoc):
    """The array's value at p by VTK's own interpolation in cell cid (magnitude for vectors)."""
    import vtk
    c = grid.GetCell(cid)
    if assoc == 'cell':
        a = grid.GetCellData().GetArray(array)
        t = [a.GetComponent(cid, q) for q in range(a.GetNumberOfComponents())]
    else:
        pc, w = [0.0] * 3, [0.0] * c.GetNumberOfPoints()
        c.EvaluatePosition(list(p), [0.0] * 3, vtk.reference(0), pc, vtk.reference(0.0), w)
        a = grid.GetPointData().GetArray(array)
        t = [sum(w[n] * a.GetComponent(c.GetPointId(n), q) for n in range(len(w))) for q in range(a.GetNumberOfComponents())]
    return float(np.linalg.norm(t)) if len(t) > 1 else t[0]


def check_probe(sv, root):
    from vtk.util.numpy_support import vtk_to_numpy
    rng = np.random.default_rng(7)
    checked = 0
    for name, array, assoc in PROBES:
        vtu = os.path.join(root, name, name + '.vtu')
        if not os.path.exists(vtu):
            continue
        meta = json.load(open(os.path.join(root, name, 'meta.json')))
        b = np.array(meta['summary']['bounds'])
        n = 4000
        lo, hi = b[0::2], b[1::2]
        pts = lo + (hi - lo) * rng.random((n, 3))
        out, valid, grid = vtk_probe(vtu, pts)
        theirs = vtk_to_numpy(out.GetPointData().GetArray(array)).reshape(n, -1).astype(np.float64)
        text = '\n'.join('%.17g %.17g %.17g' % tuple(p) for p in pts)
        r = subprocess.run([sv, 'probe', vtu, '--field', array, '--points', '-'], input=text,
                           capture_output=True, text=True)
        if r.returncode != 0:
            fail('%s: supervox probe failed: %s' % (name, r.stderr))
            continue
        mine = np.array([[float(x) for x in line.split()] for line in r.stdout.splitlines()])
        inside = ~np.isnan(mine[:, 0])
        both = inside & valid
        src = grid.GetPointData() if assoc == 'point' else grid.GetCellData()
        rng_a = src.GetArray(array).GetRange(-1)
        scale = max(abs(rng_a[0]), abs(rng_a[1]), 1e-300)
        err = np.zeros(n)
        err[both] = np.abs(mine[both] - theirs[both]).max(axis=1) / scale
        # Same interpolation for point data; for cell data either cell of a shared face is right.
        differ = both & (err > (1e-6 if assoc == 'point' else 1e-9))
        disagree = inside != valid
        # Every disagreement must have a reason that VTK's own cell evaluation confirms:
        # - VTK's probe takes points up to ~1e-3 (parametric) outside a cell as inside;
        # - VTK's probe misses points that its own vtkCell::EvaluatePosition puts inside a cell
        #   (crushed, self-intersecting hexahedra in vtk_can);
        # - near a face (within VTK's 1e-3 tolerance) two cells compete for a value.
        unexplained = 0
        reasons = {'vtk tolerance zone': 0, 'vtk probe missed': 0, 'near a face': 0}
        for i in np.nonzero(disagree | differ)[0]:
            depth, found = cell_depth(grid, pts[i])
            if disagree[i] and valid[i] and -2e-3 < depth < 0:
                reasons['vtk tolerance zone'] += 1
            elif disagree[i] and inside[i] and found and depth >= -1e-9:
                reasons['vtk probe missed'] += 1
            elif differ[i] and abs(depth) < 2e-3:
                reasons['near a face'] += 1
            else:
                unexplained += 1
        print('probe %-28s %-36s inside %5d/%d (VTK %5d), in/out differ %3d, values differ %3d, %s, unexplained %d' %
              (name, array[:36], int(inside.sum()), n, int(valid.sum()), int(disagree.sum()), int(differ.sum()),
               ', '.join('%s %d' % kv for kv in reasons.items() if kv[1]), unexplained), file=sys.stderr)
        if unexplained:
            fail('%s %s: %d disagreements with VTK have no explanation' % (name, array, unexplained))
        checked += 1
    return checked


RESAMPLES = [  # dataset, array, association
    ('vtk_disk_out_ref', 'Temp', 'point'),
    ('gwb_sphere_plume', 'Temperature', 'point'),
    ('pyvista_notch', 'Nodal Stress-0', 'point'),
    ('vtk_post_tets', 'Pressure', 'point'),
    ('vtk_can', 'EQPS', 'cell'),
    ('specfem3d_mount_st_helens', 'vs', 'cell'),
    ('pyvista_fea_bracket', 'Equivalent (von-Mises) Stress (psi)', 'cell'),
    ('meshio_flac3d_mixed', 'zone_group', 'cell'),
]


def check_resample(sv, root, work):
    """supervox resample against vtkResampleToImage on the same lattice."""
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
    os.makedirs(work, exist_ok=True)
    checked = 0
    for name, array, assoc in RESAMPLES:
        vtu = os.path.join(root, name, name + '.vtu')
        if not os.path.exists(vtu):
            continue
        raw = os.path.join(work, name + '.raw')
        r = subprocess.run([sv, 'resample', vtu, '--field', array, '--resolution', '41x37x33', '--supervoxels', '3x2x2',
                            '--raw', raw, '--json', '--no-store'], capture_output=True, text=True)
        if r.returncode != 0:
            fail('%s: supervox resample failed: %s' % (name, r.stderr))
            continue
        o = json.loads(r.stdout)
        nx, ny, nz = o['lattice']
        mine = np.fromfile(raw, dtype=np.float32).reshape(nz, ny, nx)
        rd = vtk.vtkXMLUnstructuredGridReader()
        rd.SetFileName(vtu)
        rd.Update()
        f = vtk.vtkResampleToImage()
        f.SetInputConnection(rd.GetOutputPort())
        f.SetSamplingDimensions(nx, ny, nz)
        f.SetUseInputBounds(False)
        f.SetSamplingBounds(*o['bounds'])
        f.Update()
        img = f.GetOutput()
        theirs = vtk_to_numpy(img.GetPointData().GetArray(array)).astype(np.float64)
        if theirs.ndim > 1:
            theirs = np.linalg.norm(theirs, axis=1)
        theirs = theirs.reshape(nz, ny, nx)
        valid = vtk_to_numpy(img.GetPointData().GetArray('vtkValidPointMask')).astype(bool).reshape(nz, ny, nx)
        inside = ~np.isnan(mine)
        both = inside & valid
        lo, hi = o['range']
        scale = max(abs(lo), abs(hi), 1e-300)
        err = np.zeros_like(theirs)
        err[both] = np.abs(mine[both] - theirs[both]) / scale
        differ = both & (err > (1e-5 if assoc == 'point' else 1e-6))
        disagree = inside != valid
        # Differences are allowed only where VTK's own cell evaluation puts the sample within
        # its 1e-3 tolerance zone of a face (as for probing).
        unexplained = 0
        idx = np.argwhere(differ | disagree)
        b = o['bounds']
        for k, j, i in idx:
            p = (b[0] + (b[1] - b[0]) * i / (nx - 1), b[2] + (b[3] - b[2]) * j / (ny - 1), b[4] + (b[5] - b[4]) * k / (nz - 1))
            depth, found = cell_depth(img_source(rd), p)
            if disagree[k, j, i] and valid[k, j, i] and -2e-3 < depth < 0:
                continue  # VTK's tolerance zone
            if disagree[k, j, i] and inside[k, j, i] and found and depth >= -1e-9:
                continue  # VTK missed a point its own cell holds
            if differ[k, j, i] and abs(depth) < 2e-3:
                continue  # on a face: either cell's value
            holding = cells_holding(rd.GetOutput(), p)
            if differ[k, j, i] and len(holding) > 1:
                continue  # inside overlapping cells (a crushed mesh): either is right
            if len(holding) == 1 and abs(value_in_cell(rd.GetOutput(), holding[0], p, array, assoc) - mine[k, j, i]) \
                    <= 1e-5 * scale:
                continue  # VTK's resampler took a neighbour within its tolerance; the cell holding p agrees with us
            if unexplained < 3:
                print('  unexplained at %s: supervox %s, VTK %s (valid %d), depth %.3g, holding cells %s' %
                      (p, mine[k, j, i], theirs[k, j, i], valid[k, j, i], depth, cells_holding(rd.GetOutput(), p)),
                      file=sys.stderr)
            unexplained += 1
        print('resample %-28s %-12s %dx%dx%d: active %6d (VTK %6d), in/out differ %4d, values differ %4d, '
              'max error %.2g, unexplained %d' % (name, array[:12], nx, ny, nz, int(inside.sum()), int(valid.sum()),
                                                  int(disagree.sum()), int(differ.sum()),
                                                  float(err.max()), unexplained), file=sys.stderr)
        if unexplained:
            fail('%s: %d resampled values differ from vtkResampleToImage without explanation' % (name, unexplained))
        checked += 1
    return checked


def check_render(sv, root, work):
    """The resampled renderer against the reference through the cells on every real mesh: the
    same camera, transfer function, value range and step; PSNR above a floor (point data are
    smooth between nodes; cell data jump at cell faces, which a lattice blurs over a sample)."""
    os.makedirs(work, exist_ok=True)
    found = 0
    for name, array, assoc in RESAMPLES:
        vtu = os.path.join(root, name, name + '.vtu')
        if not os.path.exists(vtu):
            continue
        found += 1
        o = info(sv, vtu)
        arrays = o['point_data' if assoc == 'point' else 'cell_data']
        rng = [a for a in arrays if a['name'] == array][0]['range']
        b = o['bounds']
        diag = math.sqrt(sum((b[2 * k + 1] - b[2 * k]) ** 2 for k in range(3)))
        common = ['render', vtu, '--field', array, '--size', '64x48', '--range', '%.17g,%.17g' % tuple(rng),
                  '--opacity', '%.17g:0.05,%.17g:0.6' % tuple(rng), '--opacity-unit', '%.17g' % (diag / 10),
                  '--ray-step', '%.17g' % (diag / 300), '--no-store', '--termination', '0']
        ref, img = os.path.join(work, name + '_ref.png'), os.path.join(work, name + '.png')
        r1 = subprocess.run([sv] + common + ['--reference', '-o', ref], capture_output=True, text=True)
        r2 = subprocess.run([sv] + common + ['--resolution', '96', '-o', img], capture_output=True, text=True)
        if r1.returncode or r2.returncode:
            fail('%s: render failed: %s %s' % (name, r1.stderr, r2.stderr))
            continue
        c = subprocess.run([sv, 'compare', ref, img, '--json'], capture_output=True, text=True)
        psnr = json.loads(c.stdout)['psnr'] if c.returncode == 0 else 0
        floor = 40 if assoc == 'point' else 35
        print('%-28s %-40s PSNR %.1f dB (floor %d)' % (name, array, psnr, floor), file=sys.stderr)
        if psnr < floor:
            fail('%s: resampled rendering of %s is %.1f dB from the reference (floor %d)' % (name, array, psnr, floor))
    return found


EXODUS = [('exodus_fs8_wedges', 'mesh_fs8.exo', 'ObjectId'), ('pylith_ridgecrest3d', '3D_Ridgecrest_mesh_tri.exo', None),
          ('vtk_disk_out_ref', 'disk_out_ref.ex2', 'Temp')]


def check_exodus(sv, root, work):
    os.makedirs(work, exist_ok=True)
    found = 0
    for name, orig, field in EXODUS:
        exo, vtu = os.path.join(root, name, 'orig', orig), os.path.join(root, name, name + '.vtu')
        if not (os.path.exists(exo) and os.path.exists(vtu)):
            continue
        found += 1
        a, b = info(sv, exo), info(sv, vtu)
        if not a or not b:
            continue
        for key in ('points', 'cells', 'cell_types'):
            if a.get(key) != b.get(key):
                fail('%s: %s %s from the Exodus file, %s from VTK\'s reading of it' % (orig, key, a.get(key), b.get(key)))
        if any(not close(x, y, 1e-7) for x, y in zip(a['bounds'], b['bounds'])):
            fail('%s: bounds %s, VTK %s' % (orig, a['bounds'], b['bounds']))
        q = a.get('quality', {})
        inverted, flat = q.get('inverted', {}).get('total', 1), q.get('zero_volume', {}).get('total', 1)
        if inverted or flat:
            fail('%s: %s inverted, %s flat cells' % (orig, inverted, flat))
        if field:
            imgs = []
            for src in (exo, vtu):
                img = os.path.join(work, '%s_%s.png' % (name, 'exo' if src == exo else 'vtu'))
                r = subprocess.run([sv, 'render', src, '--field', field, '--size', '64x48', '--resolution', '48',
                                    '--no-store', '-o', img], capture_output=True, text=True)
                if r.returncode:
                    fail('%s: render failed: %s' % (src, r.stderr))
                imgs.append(img)
            c = subprocess.run([sv, 'compare', imgs[0], imgs[1], '--json'], capture_output=True, text=True)
            worst = json.loads(c.stdout)['max'] if c.returncode == 0 else 1
            print('%-26s %-28s %s: picture within %.4f of VTK\'s reading' % (name, orig, field, worst), file=sys.stderr)
            if worst > 1 / 255:
                fail('%s: the picture of %s differs from the .vtu\'s by %g' % (orig, field, worst))
    return found


SURFACES = [('vtk_disk_out_ref', 'Temp'), ('gwb_sphere_plume', 'Temperature'), ('vtk_post_tets', 'Pressure'),
            ('pyvista_notch', 'Nodal Stress-0'), ('vtk_can', 'DISPL')]


def check_surface(sv, root, work):
    """Isosurfaces and plane slices against VTK's own filters on the same cells. Both put their
    vertices on the mesh's edges alike; between them VTK contours a hexahedron by marching cubes
    and supervox by tetrahedra through its centre and face diagonals, which differ where cells
    are warped (disk_out_ref's isosurface 2.0%, vtk_can's crushed hexahedra 1.0% for a plane):
    within 3% (all-tetrahedron meshes: 1e-6, VTK's output points being floats)."""
    import collections
    import vtk
    os.makedirs(work, exist_ok=True)
    found = 0
    for name, array in SURFACES:
        vtu = os.path.join(root, name, name + '.vtu')
        if not os.path.exists(vtu):
            continue
        found += 1
        ug = vtk.vtkXMLUnstructuredGridReader()
        ug.SetFileName(vtu)
        ug.Update()
        grid = ug.GetOutput()
        a = grid.GetPointData().GetArray(array)
        lo, hi = a.GetRange(-1 if a.GetNumberOfComponents() > 1 else 0)
        iso = 0.5 * (lo + hi)
        b = grid.GetBounds()
        centre = [0.5 * (b[2 * k] + b[2 * k + 1]) for k in range(3)]
        tets_only = all(grid.GetCellType(c) == 10 for c in range(grid.GetNumberOfCells()))
        for kind in ('iso', 'slice'):
            out = os.path.join(work, '%s_%s.vtp' % (name, kind))
            args = (['--isosurface', '%s:%.17g' % (array, iso)] if kind == 'iso' else
                    ['--slice', 'plane:%.17g,%.17g,%.17g,1,0.7,0.3' % tuple(centre)])
            r = subprocess.run([sv, 'surface', vtu, *args, '-o', out], capture_output=True, text=True)
            if r.returncode:
                fail('%s: surface %s failed: %s' % (name, kind, r.stderr))
                continue
            reader = vtk.vtkXMLPolyDataReader()
            reader.SetFileName(out)
            reader.Update()
            ours = reader.GetOutput()
            if kind == 'iso':
                if a.GetNumberOfComponents() > 1:
                    mag = vtk.vtkArrayCalculator()
                    mag.SetInputData(grid)
                    mag.AddVectorArrayName(array)
                    mag.SetFunction('mag(%s)' % array)
                    mag.SetResultArrayName('mag')
                    mag.Update()
                    src = mag.GetOutput()
                    src.GetPointData().SetActiveScalars('mag')
                else:
                    src = grid
                    src.GetPointData().SetActiveScalars(array)
                f = vtk.vtkContourFilter()
                f.SetInputData(src)
                f.SetValue(0, iso)
            else:
                plane = vtk.vtkPlane()
                plane.SetOrigin(*centre)
                plane.SetNormal(1, 0.7, 0.3)
                f = vtk.vtkCutter()
                f.SetInputData(grid)
                f.SetCutFunction(plane)
            f.Update()
            mine, theirs = poly_area(ours), poly_area(f.GetOutput())
            # a slice is cut as vtkCutter cuts linear cells (edge crossings joined face by face): its
            # area to VTK's float output; an isosurface through centre tetrahedra only on tetrahedra
            tol = 1e-6 if tets_only or kind == 'slice' else 0.03
            edges = collections.Counter()
            for c in range(ours.GetNumberOfCells()):
                ids = ours.GetCell(c).GetPointIds()
                for k in range(3):
                    x, y = ids.GetId(k), ids.GetId((k + 1) % 3)
                    edges[(min(x, y), max(x, y))] += 1
            over = sum(1 for n in edges.values() if n > 2)
            rel = abs(mine / theirs - 1) if theirs > 0 else 1
            print('%-26s %-5s %-16s area %.6g, VTK %.6g (%.2g%%, tolerance %.2g%%), %d edges in >2 triangles' %
                  (name, kind, array, mine, theirs, 100 * rel, 100 * tol, over), file=sys.stderr)
            if rel > tol or over:
                fail('%s %s: area %.9g against VTK %.9g (%.3g%%), %d edges in more than two triangles' %
                     (name, kind, mine, theirs, 100 * rel, over))
    return found


def img_source(reader):
    return reader.GetOutput()


def main():
    sv, root = sys.argv[1], sys.argv[2]
    what = sys.argv[3] if len(sys.argv) > 3 else 'info'
    if not os.path.isdir(root):
        print('skipped: %s is absent' % root, file=sys.stderr)
        return SKIP
    if what == 'info':
        n = check_info(sv, root)
    elif what == 'probe':
        n = check_probe(sv, root)
    elif what == 'render':
        n = check_render(sv, root, sys.argv[4] if len(sys.argv) > 4 else '/tmp/sv_render')
    elif what == 'surface':
        n = check_surface(sv, root, sys.argv[4] if len(sys.argv) > 4 else '/tmp/sv_surface')
    elif what == 'exodus':
        n = check_exodus(sv, root, sys.argv[4] if len(sys.argv) > 4 else '/tmp/sv_exodus')
    else:
        n = check_resample(sv, root, sys.argv[4] if len(sys.argv) > 4 else '/tmp/sv_resample')
    if n == 0:
        print('skipped: no datasets found in %s' % root, file=sys.stderr)
        return SKIP
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
