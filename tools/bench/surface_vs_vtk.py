#!/usr/bin/python3
"""Surfaces from the cells: supervox against VTK 9.1 on the same mesh, side by side in one run.

  isosurface, one value and three, and a plane slice, of the generator's box (field smooth):
    supervox: tools/bench/bench_surface on the mesh read once, median of --repeat calls (normals
              off: VTK's filters compute none for unstructured grids): every cell looked at, and
              through the interval structure (isosurfaces) or the cell bins (the slice), their build
              time once; and `supervox surface --json`'s extraction time in a fresh process (the
              first call pays for fresh memory);
    VTK:      vtkContourFilter (1 and 3 values) and vtkCutter (a plane), on the grid read once,
              median and fastest of --repeat Update() calls on fresh filters (VTK's times here
              spread 1-5x between calls: both are given, and the ratios against both).
  The error of each against the other: the relative difference of their areas (vtkMassProperties).
  Isovalues avoid values the lattice's points take exactly (smooth is 0 on planes of points), where
  the two treat a sheet of points at the isovalue differently.

usage: tools/bench/surface_vs_vtk.py [--cells N] [--repeat K]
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

import vtk

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SV = os.path.join(ROOT, 'build', 'tools', 'supervox', 'supervox')
BENCH = os.path.join(ROOT, 'build', 'tools', 'bench', 'bench_surface')
sys.path.insert(0, os.path.join(ROOT, 'tests'))
from cli_util import poly_area  # noqa: E402

PLANE = ((0.5, 0.5, 0.5), (1.0, 0.7, 0.3))


def ours(mesh, args, out, repeat):
    """The command's extraction time in a fresh process, its triangles and the area of its .vtp."""
    r = subprocess.run([SV, 'surface', mesh, *args, '--no-normals', '-o', out, '--json'], capture_output=True, text=True)
    if r.returncode:
        sys.exit('supervox surface failed: ' + r.stderr)
    got = json.loads(r.stdout)
    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName(out)
    reader.Update()
    return got['seconds']['extract'], got['triangles'], poly_area(reader.GetOutput())


def warm(mesh, isovalues, repeat):
    """bench_surface's medians: scan, interval build, indexed, slice."""
    r = subprocess.run([BENCH, mesh, 'smooth', ','.join('%g' % v for v in isovalues), str(repeat)], capture_output=True,
                       text=True)
    if r.returncode:
        sys.exit('bench_surface failed: ' + r.stderr)
    return json.loads(r.stdout)


def theirs(grid, make, repeat):
    times, poly = [], None
    for _ in range(repeat):
        f = make()
        f.SetInputData(grid)
        t = time.perf_counter()
        f.Update()
        times.append(time.perf_counter() - t)
        poly = f.GetOutput()
    return statistics.median(times), min(times), poly.GetNumberOfCells(), poly_area(poly)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--cells', type=int, default=2000000)
    ap.add_argument('--repeat', type=int, default=5)
    a = ap.parse_args()
    work = tempfile.mkdtemp(prefix='sv_surface_bench_')
    mesh = os.path.join(work, 'box.vtu')
    subprocess.run([SV, 'gen', '--shape', 'box', '--cells', str(a.cells), '-o', mesh], check=True, capture_output=True)
    reader = vtk.vtkXMLUnstructuredGridReader()
    reader.SetFileName(mesh)
    reader.Update()
    grid = reader.GetOutput()
    grid.GetPointData().SetActiveScalars('smooth')

    def contour(values):
        def make():
            f = vtk.vtkContourFilter()
            for i, v in enumerate(values):
                f.SetValue(i, v)
            return f
        return make

    def cutter():
        plane = vtk.vtkPlane()
        plane.SetOrigin(*PLANE[0])
        plane.SetNormal(*PLANE[1])
        f = vtk.vtkCutter()
        f.SetCutFunction(plane)
        return f

    cases = [('isosurface, 1 value', ['--isosurface', 'smooth:0.5'], contour([0.5]), [0.5]),
             ('isosurface, 3 values', ['--isosurface', 'smooth:-0.45,0.05,0.45'], contour([-0.45, 0.05, 0.45]),
              [-0.45, 0.05, 0.45]),
             ('plane slice', ['--slice', 'plane:%g,%g,%g,%g,%g,%g' % (PLANE[0] + PLANE[1])], cutter, None)]
    print('%d cells (%s), median of %d, side by side in one run' % (grid.GetNumberOfCells(), os.path.basename(mesh),
                                                                   a.repeat))
    print()
    print('| case | supervox, every cell | supervox, interval structure or cell bins (its build) | command, fresh process '
          '| triangles | VTK median (fastest) | triangles | VTK / supervox (every cell, structure) | area difference |')
    print('|---|---|---|---|---|---|---|---|---|')
    for name, args, make, isos in cases:
        t_cmd, n_ours, a_ours = ours(mesh, args, os.path.join(work, 's.vtp'), a.repeat)
        w = warm(mesh, isos or [0.5], a.repeat)
        t_vtk, t_best, n_vtk, a_vtk = theirs(grid, make, a.repeat)
        if isos:
            t_scan, t_idx = w['scan_seconds'], w['indexed_seconds']
            idx = '%.4f s (%.3f s)' % (t_idx, w['intervals_build_seconds'])
        else:
            t_scan, t_idx = w['slice_seconds'], w['slice_bins_seconds']
            idx = '%.4f s (%.3f s)' % (t_idx, w['bins_build_seconds'])
        ratio = '%.1f, %.1f (fastest: %.1f, %.1f)' % (t_vtk / t_scan, t_vtk / t_idx, t_best / t_scan, t_best / t_idx)
        print('| %s | %.4f s | %s | %.3f s | %d | %.4f s (%.4f s) | %d | %s | %.2g%% |' % (
            name, t_scan, idx, t_cmd, n_ours, t_vtk, t_best, n_vtk, ratio, 100 * abs(a_ours / a_vtk - 1)))


if __name__ == '__main__':
    main()
