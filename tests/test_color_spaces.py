#!/usr/bin/python3
"""Colours between a transfer function's points against VTK's own vtkColorTransferFunction (what
ParaView draws): RGB, HSV, Lab, Diverging and Step, 1000 values per map, through the library
(ctypes on libsupervox.so: sv_transfer_create, sv_transfer_set_color_space, sv_transfer_eval);
then the command: a preset's ColorSpace, --color-space, the built-in cool-to-warm drawn as
ParaView's (diverging), bad names.

usage: test_color_spaces.py LIBSUPERVOX.so SUPERVOX WORKDIR
"""
import ctypes
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import vtk

failures = []


def check(cond, msg):
    if not cond:
        failures.append(msg)
        print('FAIL', msg, file=sys.stderr)


SPACES = ('RGB', 'HSV', 'Lab', 'Diverging', 'Step')  # sv_color_space's order
MAPS = {
    'cool to warm': [(-1, 0.23137, 0.29804, 0.75294), (0, 0.865, 0.865, 0.865), (1, 0.70588, 0.01569, 0.14902)],
    'cool to warm, ends': [(-1, 0.23137, 0.29804, 0.75294), (1, 0.70588, 0.01569, 0.14902)],
    'four points': [(0, 0.1, 0.2, 0.9), (0.3, 0.9, 0.9, 0.1), (0.55, 0.0, 0.8, 0.3), (1, 1.0, 0.0, 0.0)],
    'red to magenta (hue wraps)': [(0, 1, 0, 0), (10, 1, 0, 0.9)],
    'black to white': [(0, 0, 0, 0), (1, 1, 1, 1)],
}


def library(path):
    lib = ctypes.CDLL(path)
    dp, fp = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_float)
    lib.sv_transfer_create.argtypes = [dp, fp, ctypes.c_int, dp, fp, ctypes.c_int, ctypes.c_double, ctypes.c_double,
                                       ctypes.c_double, ctypes.POINTER(ctypes.c_void_p)]
    lib.sv_transfer_eval.argtypes = [ctypes.c_void_p, ctypes.c_double, dp, dp]
    lib.sv_transfer_set_color_space.argtypes = [ctypes.c_void_p, ctypes.c_int]
    lib.sv_transfer_destroy.argtypes = [ctypes.POINTER(ctypes.c_void_p)]
    return lib


def ours(lib, pts, space, values):
    n = len(pts)
    cx = (ctypes.c_double * n)(*[p[0] for p in pts])
    rgb = (ctypes.c_float * (3 * n))(*[c for p in pts for c in p[1:]])
    ox = (ctypes.c_double * 2)(pts[0][0], pts[-1][0])
    oa = (ctypes.c_float * 2)(0.5, 0.5)
    t = ctypes.c_void_p()
    if lib.sv_transfer_create(cx, rgb, n, ox, oa, 2, 1.0, pts[0][0], pts[-1][0], ctypes.byref(t)) != 0:
        check(False, 'sv_transfer_create failed')
        return np.zeros((len(values), 3))
    lib.sv_transfer_set_color_space(t, space)
    c, s = (ctypes.c_double * 3)(), ctypes.c_double()
    out = []
    for v in values:
        lib.sv_transfer_eval(t, v, c, ctypes.byref(s))
        out.append(list(c))
    lib.sv_transfer_destroy(ctypes.byref(t))
    return np.array(out)


def theirs(pts, space, values):
    f = vtk.vtkColorTransferFunction()
    for p in pts:
        f.AddRGBPoint(*p)
    getattr(f, 'SetColorSpaceTo' + SPACES[space])()
    return np.array([f.GetColor(v) for v in values])


def run(*args):
    return subprocess.run([str(a) for a in args], capture_output=True, text=True)


def compare(sv, a, b):
    r = run(sv, 'compare', a, b, '--json')
    return json.loads(r.stdout) if r.returncode == 0 else {'rmse': 1, 'max': 1}


def main():
    lib = library(os.path.abspath(sys.argv[1]))
    sv, work = os.path.abspath(sys.argv[2]), os.path.abspath(sys.argv[3])
    for name, pts in MAPS.items():
        values = np.linspace(pts[0][0], pts[-1][0], 1000)
        rgb = ours(lib, pts, 0, values)
        for space in range(len(SPACES)):
            mine = ours(lib, pts, space, values)
            worst = np.abs(mine - theirs(pts, space, values)).max()
            check(worst <= 1 / 255, '%s in %s: %.2f/255 from VTK' % (name, SPACES[space], 255 * worst))
            # the spaces really differ (a black-to-white ramp is the same in RGB and HSV)
            if space and name == 'four points':
                check(np.abs(mine - rgb).max() > 0.02, '%s: %s is RGB' % (name, SPACES[space]))
    # the command: a preset's ColorSpace, --color-space over it, the built-in cool-to-warm
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    os.chdir(work)
    run(sv, 'gen', '--shape', 'box', '--cells', '5000', '-o', 'box.vtu')
    base = ['render', 'box.vtu', '-f', 'smooth', '-r', '24', '--size', '40x30', '--no-store', '--range', '-1,1',
            '--opacity', '-1:0.5,1:0.5', '--opacity-unit', '0.05']
    pts = [x for p in MAPS['cool to warm'] for x in p]
    for space in ('Diverging', 'RGB', 'Bogus'):
        with open('ctw_%s.json' % space, 'w') as f:
            json.dump({'Name': 'Cool to Warm', 'ColorSpace': space, 'RGBPoints': pts}, f)
    r1 = run(sv, *base, '--preset', 'ctw_Diverging.json', '-o', 'div.png')
    r2 = run(sv, *base, '--preset', 'ctw_RGB.json', '-o', 'rgb.png')
    r3 = run(sv, *base, '--preset', 'ctw_Diverging.json', '--color-space', 'RGB', '-o', 'div_as_rgb.png')
    r4 = run(sv, *base, '--colormap', 'cool-to-warm', '-o', 'builtin.png')
    check(all(r.returncode == 0 for r in (r1, r2, r3, r4)), 'renders: %s' % [r.stderr for r in (r1, r2, r3, r4)])
    check(compare(sv, 'div.png', 'rgb.png')['max'] > 4 / 255, 'a preset\'s ColorSpace changes nothing')
    check(compare(sv, 'div_as_rgb.png', 'rgb.png')['max'] == 0, '--color-space RGB over the preset\'s')
    check(compare(sv, 'builtin.png', 'div.png')['max'] <= 1 / 255, 'the built-in cool-to-warm is not ParaView\'s')
    r = run(sv, *base, '--preset', 'ctw_Bogus.json', '-o', 'x.png')
    check(r.returncode == 1 and 'ColorSpace' in r.stderr and 'Bogus' in r.stderr, 'a bad ColorSpace: ' + r.stderr)
    r = run(sv, *base, '--color-space', 'CMYK', '-o', 'x.png')
    check(r.returncode == 2 and 'CMYK' in r.stderr, '--color-space CMYK: ' + r.stderr)
    print('%d failures' % len(failures))
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
