#!/usr/bin/python3
"""VTK image data and structured grids (.vti, .vts) as a user meets them: VTK writes a field on
an image (with a Direction) and on a curvilinear grid; supervox renders each as the same cells
written by VTK as a .vtu (within 1/255), probes them where VTK's vtkProbeFilter does (within
1e-6: VTK's own cell inversion stops near 1e-8), describes them, reads them in a .pvd series,
and says what is wrong with a 2D image.

usage: test_structured_cli.py SUPERVOX WORKDIR
"""
import json
import math
import os
import shutil
import sys

import vtk
from vtk.util.numpy_support import numpy_to_vtk
import numpy as np

from cli_util import check, compare, finish, run


def field(x, y, z):
    return math.sin(3 * x) * math.cos(2 * y) + 0.5 * z


def with_field(ds):
    vals = np.array([field(*ds.GetPoint(i)) for i in range(ds.GetNumberOfPoints())])
    a = numpy_to_vtk(vals, deep=1)
    a.SetName('f')
    ds.GetPointData().AddArray(a)
    return ds


def write(ds, writer, path):
    w = writer()
    w.SetInputData(ds)
    w.SetFileName(path)
    w.SetDataModeToAppended()
    w.SetCompressorTypeToZLib()
    assert w.Write() == 1, path


def as_vtu(ds, path):
    """The same cells as an unstructured grid, through VTK's own conversion."""
    app = vtk.vtkAppendFilter()
    app.AddInputData(ds)
    app.Update()
    write(app.GetOutput(), vtk.vtkXMLUnstructuredGridWriter, path)


def main():
    sv, work = (os.path.abspath(a) for a in sys.argv[1:3])
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    os.chdir(work)
    # an image turned by its Direction (a quarter turn about x), anisotropic spacing
    im = vtk.vtkImageData()
    im.SetExtent(0, 20, -3, 14, 1, 16)
    im.SetOrigin(-0.5, 0.25, -1.0)
    im.SetSpacing(0.06, 0.07, 0.08)
    m = vtk.vtkMatrix3x3()
    for r, row in enumerate([[1, 0, 0], [0, 0, -1], [0, 1, 0]]):
        for c, v in enumerate(row):
            m.SetElement(r, c, v)
    im.SetDirectionMatrix(m)
    with_field(im)
    write(im, vtk.vtkXMLImageDataWriter, 'image.vti')
    as_vtu(im, 'image.vtu')
    # a curvilinear grid: a sector of a ring (radius, angle, height)
    sg = vtk.vtkStructuredGrid()
    nr, nt, nz = 9, 17, 7
    sg.SetDimensions(nr, nt, nz)
    pts = vtk.vtkPoints()
    pts.SetDataTypeToDouble()
    for k in range(nz):
        for j in range(nt):
            for i in range(nr):
                r, t = 0.5 + 0.06 * i, 0.1 * j
                pts.InsertNextPoint(r * math.cos(t), r * math.sin(t), 0.1 * k)
    sg.SetPoints(pts)
    with_field(sg)
    write(sg, vtk.vtkXMLStructuredGridWriter, 'ring.vts')
    as_vtu(sg, 'ring.vtu')

    for name, cells in (('image', 20 * 17 * 15), ('ring', 8 * 16 * 6)):
        r = run(sv, 'info', name + '.' + ('vti' if name == 'image' else 'vts'), '--json')
        info = json.loads(r.stdout) if r.returncode == 0 else {}
        check(r.returncode == 0 and info.get('cells') == cells, '%s info: %s %s' % (name, r.stderr, r.stdout[:300]))
        ext = 'vti' if name == 'image' else 'vts'
        base = ['-f', 'f', '-r', '40', '--size', '96x80', '--no-store', '--range', '-1.5,1.5',
                '--opacity', '-1.5:0.1,1.5:0.9', '--azimuth', '35', '--elevation', '25']
        r1 = run(sv, 'render', '%s.%s' % (name, ext), *base, '-o', '%s_%s.png' % (name, ext))
        r2 = run(sv, 'render', '%s.vtu' % name, *base, '-o', '%s_vtu.png' % name)
        c = compare(sv, '%s_%s.png' % (name, ext), '%s_vtu.png' % name)
        check(r1.returncode == 0 and r2.returncode == 0 and c['max'] <= 1 / 255,
              '%s.%s against the same cells as .vtu: %s %s %s' % (name, ext, c, r1.stderr, r2.stderr))
        # probe: supervox's interpolation where vtkProbeFilter's is
        ds = im if name == 'image' else sg
        b = ds.GetBounds()
        rng = np.random.default_rng(7)
        probe_pts = [(b[0] + (b[1] - b[0]) * rng.uniform(0.1, 0.9), b[2] + (b[3] - b[2]) * rng.uniform(0.1, 0.9),
                      b[4] + (b[5] - b[4]) * rng.uniform(0.1, 0.9)) for _ in range(20)]
        pp = vtk.vtkPoints()
        for p in probe_pts:
            pp.InsertNextPoint(*p)
        poly = vtk.vtkPolyData()
        poly.SetPoints(pp)
        pf = vtk.vtkProbeFilter()
        pf.SetInputData(poly)
        pf.SetSourceData(ds)
        pf.Update()
        valid = pf.GetOutput().GetPointData().GetArray('vtkValidPointMask')
        theirs = pf.GetOutput().GetPointData().GetArray('f')
        with open('%s_pts.txt' % name, 'w') as f:
            f.write('\n'.join('%.17g %.17g %.17g' % p for p in probe_pts) + '\n')
        r = run(sv, 'probe', '%s.%s' % (name, ext), '-f', 'f', '--points', '%s_pts.txt' % name)
        vals = [float(line.split()[0]) for line in r.stdout.split('\n') if line.strip()] if r.returncode == 0 else []
        worst, compared = 0, 0
        for i in range(min(len(probe_pts), len(vals))):
            if valid.GetValue(i) and not math.isnan(vals[i]):
                worst = max(worst, abs(vals[i] - theirs.GetValue(i)))
                compared += 1
        check(r.returncode == 0 and compared >= 10 and worst <= 1e-6,  # VTK's own inversion stops at ~1e-8
              '%s probe: %d points against vtkProbeFilter, worst %g (%s)' % (name, compared, worst, r.stderr))

    # a series of .vti steps
    with open('steps.pvd', 'w') as f:
        f.write('<VTKFile type="Collection" version="0.1"><Collection>\n'
                '<DataSet timestep="0" file="image.vti"/><DataSet timestep="1" file="image.vti"/>\n'
                '</Collection></VTKFile>\n')
    r = run(sv, 'info', 'steps.pvd')
    check(r.returncode == 0 and '2 time step' in r.stdout, 'a .pvd of .vti steps: ' + r.stderr + r.stdout[:200])
    # a 2D image: said, not drawn
    flat = vtk.vtkImageData()
    flat.SetDimensions(5, 4, 1)
    with_field(flat)
    write(flat, vtk.vtkXMLImageDataWriter, 'flat.vti')
    r = run(sv, 'render', 'flat.vti', '-f', 'f', '--no-store', '-o', 'flat.png')
    check(r.returncode == 1 and 'flat.vti' in r.stderr and 'no 3D cells' in r.stderr, 'a 2D image: ' + r.stderr)
    finish()


if __name__ == '__main__':
    main()
