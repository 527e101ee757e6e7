#!/usr/bin/python3
"""supervox surface as a user meets it: an isosurface of the generator's box written as .vtp,
.ply and .glb, read back by VTK (vtkXMLPolyDataReader, vtkPLYReader, vtkGLTFReader) with the
counts the command says;
its area within 0.5% of VTK's vtkContourFilter on the same cells and every vertex within a
fifth of the mesh spacing of VTK's surface; a plane slice with the area of vtkCutter's; a
colour field and normals carried; a cell field through its point average; clear errors.

usage: test_surface_cli.py SUPERVOX WORKDIR
"""
import json
import math
import os
import shutil
import sys

import vtk

from cli_util import check, finish, poly_area as area, run


def main():
    sv, work = (os.path.abspath(a) for a in sys.argv[1:3])
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    os.chdir(work)
    run(sv, 'gen', '--shape', 'box', '--cells', '30000', '--jitter', '0.2', '-o', 'box.vtu')
    r = run(sv, 'surface', 'box.vtu', '--isosurface', 'smooth:0.5', '--color-by', 'blob', '-o', 's.vtp', '--json')
    check(r.returncode == 0, 'surface: ' + r.stderr)
    got = json.loads(r.stdout) if r.returncode == 0 else {}
    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName('s.vtp')
    reader.Update()
    ours = reader.GetOutput()
    check(ours.GetNumberOfPoints() == got.get('vertices') and ours.GetNumberOfCells() == got.get('triangles') and
          ours.GetPointData().GetArray('blob') is not None and ours.GetPointData().GetArray('value') is not None and
          ours.GetPointData().GetNormals() is not None,  # the shading normals, as the attribute ParaView uses
          'the .vtp as VTK reads it: %d points, %d cells, %s' % (ours.GetNumberOfPoints(), ours.GetNumberOfCells(), got))
    check(0 < got.get('cells_visited', 0) < got.get('cells', 0) / 5, 'cells visited: %s' % got)
    # against VTK's own contour of the same cells
    ug = vtk.vtkXMLUnstructuredGridReader()
    ug.SetFileName('box.vtu')
    ug.Update()
    ug.GetOutput().GetPointData().SetActiveScalars('smooth')
    contour = vtk.vtkContourFilter()
    contour.SetInputData(ug.GetOutput())
    contour.SetValue(0, 0.5)
    contour.Update()
    theirs = contour.GetOutput()
    a, b = area(ours), area(theirs)
    check(abs(a / b - 1) < 0.005, 'area %.6f, vtkContourFilter %.6f' % (a, b))
    dist = vtk.vtkImplicitPolyDataDistance()
    dist.SetInput(theirs)
    worst = max(abs(dist.EvaluateFunction(ours.GetPoint(i))) for i in range(ours.GetNumberOfPoints()))
    h = (1.0 / 30000) ** (1 / 3)
    # vertices on mesh edges are VTK's own; those inside hexahedra and wedges (through their centre)
    # differ from VTK's marching cubes by a fraction of a cell
    check(worst < 0.2 * h, 'vertices within %.3g of VTK\'s surface (a fifth of the spacing %.3g)' % (worst, h))
    print('area %.6f vs vtkContourFilter %.6f (%.3f%%), vertices within %.2g of its surface' %
          (a, b, 100 * (a / b - 1), worst))
    # PLY, several isovalues, a cell field through its point average
    r = run(sv, 'surface', 'box.vtu', '--isosurface', 'smooth:-0.5,0.5', '-o', 's.ply', '--json')
    ply = vtk.vtkPLYReader()
    ply.SetFileName('s.ply')
    ply.Update()
    got = json.loads(r.stdout) if r.returncode == 0 else {}
    check(r.returncode == 0 and ply.GetOutput().GetNumberOfPoints() == got.get('vertices') and
          ply.GetOutput().GetNumberOfCells() == got.get('triangles'), 'the .ply as VTK reads it: ' + r.stderr)
    r = run(sv, 'surface', 'box.vtu', '--isosurface', 'region:0.5', '-o', 'region.vtp')
    check(r.returncode == 0 and 'triangles' in r.stdout, 'a cell field: ' + r.stderr)
    # binary glTF, read back by VTK's own vtkGLTFReader: the same triangles where the .vtp has them
    r = run(sv, 'surface', 'box.vtu', '--isosurface', 'smooth:0.5', '--color-by', 'blob', '--colormap', 'inferno', '-o',
            's.glb', '--json')
    got = json.loads(r.stdout) if r.returncode == 0 else {}
    gltf = vtk.vtkGLTFReader()
    gltf.SetFileName('s.glb')
    gltf.Update()
    it = gltf.GetOutput().NewIterator()
    it.InitTraversal()
    glb = it.GetCurrentDataObject() if not it.IsDoneWithTraversal() else None
    ok = glb is not None and glb.GetNumberOfPoints() == got.get('vertices') and glb.GetNumberOfCells() == got.get('triangles')
    if ok:
        names = [glb.GetPointData().GetArrayName(i) for i in range(glb.GetPointData().GetNumberOfArrays())]
        ok = all(n in names for n in ('NORMAL', 'COLOR_0', '_VALUE'))
        bounds_err = max(abs(x - y) for x, y in zip(glb.GetBounds(), ours.GetBounds()))
        ok = ok and bounds_err < 1e-6
    check(ok, 'the .glb as vtkGLTFReader reads it: %s %s' % (r.stderr, got))
    # a colour field with NaN in it: every _VALUE finite, every NORMAL unit length (glTF's rules)
    grid = vtk.vtkXMLUnstructuredGridReader()
    grid.SetFileName('box.vtu')
    grid.Update()
    g = grid.GetOutput()
    nanf = vtk.vtkDoubleArray()
    nanf.SetName('nanf')
    for i in range(g.GetNumberOfPoints()):
        nanf.InsertNextValue(float('nan') if g.GetPoint(i)[0] > 0.7 else g.GetPoint(i)[0])
    g.GetPointData().AddArray(nanf)
    w = vtk.vtkXMLUnstructuredGridWriter()
    w.SetInputData(g)
    w.SetFileName('nan.vtu')
    w.Write()
    r = run(sv, 'surface', 'nan.vtu', '--isosurface', 'nanf:0.5', '--color-by', 'nanf', '-o', 'nan.glb')
    gltf = vtk.vtkGLTFReader()
    gltf.SetFileName('nan.glb')
    gltf.Update()
    it = gltf.GetOutput().NewIterator()
    it.InitTraversal()
    pd = it.GetCurrentDataObject() if not it.IsDoneWithTraversal() else None
    ok = r.returncode == 0 and pd is not None
    if ok:
        vals, nrm = pd.GetPointData().GetArray('_VALUE'), pd.GetPointData().GetArray('NORMAL')
        ok = all(math.isfinite(vals.GetValue(i)) for i in range(vals.GetNumberOfTuples())) and all(
            abs(sum(c * c for c in nrm.GetTuple3(i)) - 1) < 1e-5 for i in range(nrm.GetNumberOfTuples()))
    check(ok, 'a .glb of a field with NaN: finite values, unit normals: ' + r.stderr)
    r = run(sv, 'surface', 'box.vtu', '--isosurface', 'smooth:0.5', '--colormap', 'nosuch', '-o', 'x.glb')
    check(r.returncode == 2 and 'nosuch' in r.stderr, 'an unknown colormap: ' + r.stderr)
    # a plane slice against vtkCutter on the same cells (an unjittered box: its tetrahedra tile it)
    run(sv, 'gen', '--shape', 'box', '--cells', '30000', '-o', 'flat.vtu')
    r = run(sv, 'surface', 'flat.vtu', '--slice', 'plane:0.5,0.5,0.5,1,2,0.5', '--color-by', 'smooth', '-o', 'cut.vtp')
    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName('cut.vtp')
    reader.Update()
    cut = reader.GetOutput()
    ug2 = vtk.vtkXMLUnstructuredGridReader()
    ug2.SetFileName('flat.vtu')
    ug2.Update()
    plane = vtk.vtkPlane()
    plane.SetOrigin(0.5, 0.5, 0.5)
    plane.SetNormal(1, 2, 0.5)
    cutter = vtk.vtkCutter()
    cutter.SetInputData(ug2.GetOutput())
    cutter.SetCutFunction(plane)
    cutter.Update()
    a, b = area(cut), area(cutter.GetOutput())
    check(r.returncode == 0 and abs(a / b - 1) < 1e-9 and cut.GetPointData().GetArray('Normals') is not None and
          cut.GetPointData().GetArray('smooth') is not None,
          'a plane slice: area %.12f, vtkCutter %.12f; %s' % (a, b, r.stderr))
    print('plane slice area %.12f vs vtkCutter %.12f' % (a, b))
    r = run(sv, 'surface', 'box.vtu', '--slice', 'sphere:0.5,0.5,0.5,0', '-o', 'x.vtp')
    check(r.returncode == 2 and 'radius' in r.stderr, 'a sphere of radius 0: ' + r.stderr)
    r = run(sv, 'surface', 'box.vtu', '--slice', 'plane:0.5,0.5,0.5,1,0,0', '--isosurface', 'smooth:0', '-o', 'x.vtp')
    check(r.returncode == 2, 'a slice and an isosurface at once: ' + r.stderr)
    # the boundary, clipped: VTK reads the area supervox says it is
    r = run(sv, 'surface', 'flat.vtu', '--boundary', '--clip', 'plane:0.25,0,0,1,0,0', '--color-by', 'smooth', '-o',
            'bd.vtp')
    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName('bd.vtp')
    reader.Update()
    check(r.returncode == 0 and abs(area(reader.GetOutput()) - 2.0) < 1e-9, 'the clipped boundary: area %.12f (2): %s' %
          (area(reader.GetOutput()), r.stderr))
    for args, words in ((['--boundary', '--clip', 'box:1,0,0,1,0,1'], 'empty'), (['--slice', 'plane:0,0,0,1,0,0', '--clip',
                        'box:0,1,0,1,0,1'], 'with --boundary'), (['--boundary', '--slice', 'plane:0,0,0,1,0,0'], 'one of')):
        r = run(sv, 'surface', 'flat.vtu', *args, '-o', 'x.vtp')
        check(r.returncode == 2 and words in r.stderr, '%s: %s' % (' '.join(args), r.stderr))
    # errors
    os.makedirs('adir.vtp', exist_ok=True)
    for args, code, words in ((['--isosurface', 'smooth', '-o', 'x.vtp'], 2, 'FIELD:V1'),
                              (['--isosurface', 'smooth:nan', '-o', 'x.vtp'], 2, 'FIELD:V1'),
                              (['--isosurface', 'smooth:0.5', '-o', 'x.obj'], 2, '.vtp, .ply or .glb'),
                              (['--isosurface', 'nosuch:1', '-o', 'x.vtp'], 1, 'nosuch'),
                              (['--isosurface', 'smooth:0.5', '-o', 'adir.vtp'], 1, 'adir.vtp')):
        r = run(sv, 'surface', 'box.vtu', *args)
        check(r.returncode == code and words in r.stderr, '%s: exit %d: %s' % (' '.join(args), r.returncode, r.stderr))
    finish()


if __name__ == '__main__':
    main()
