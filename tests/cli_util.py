"""What the command-line tests share: checks that collect failures, running supervox,
comparing images with `supervox compare`, and areas of VTK polygons."""
import json
import subprocess
import sys

failures = []


def check(cond, msg):
    if not cond:
        failures.append(msg)
        print('FAIL', msg, file=sys.stderr)


def run(*args, env=None):
    return subprocess.run([str(a) for a in args], capture_output=True, text=True, env=env)


def compare(sv, a, b):
    """supervox compare's JSON for images a and b (a failure counted when it cannot compare)."""
    r = run(sv, 'compare', a, b, '--json')
    if r.returncode != 0:
        check(False, 'compare %s %s: %s' % (a, b, r.stderr))
        return {'rmse': 1, 'psnr': 0, 'max': 1}
    return json.loads(r.stdout)


def poly_area(poly):
    """The area of a vtkPolyData's polygons, as vtkMassProperties measures it."""
    import vtk
    tri = vtk.vtkTriangleFilter()
    tri.SetInputData(poly)
    mp = vtk.vtkMassProperties()
    mp.SetInputConnection(tri.GetOutputPort())
    mp.Update()
    return mp.GetSurfaceArea()


def finish():
    """Exits 1 after listing the failures, else says all passed."""
    if failures:
        print('%d failure(s)' % len(failures), file=sys.stderr)
        sys.exit(1)
    print('all checks passed')
