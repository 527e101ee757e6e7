#!/usr/bin/python3
"""Colours between a transfer function's points against VTK's own vtkColorTransferFunction (what
ParaView draws): RGB, HSV, Lab, Diverging and Step, 1000 values per map, through the library
(ctypes on libsupervox.so: sv_transfer_create, sv_transfer_set_color_space, sv_transfer_eval);
then every ParaView preset built into the library (sv_preset_builtin) against VTK the same way,
its values checked at anchors ParaView and matplotlib publish, the categorical ones against
vtkLookupTable's indexed lookup; then the command: a preset's ColorSpace, --color-space, the
built-in cool-to-warm drawn as ParaView's (diverging), a built-in preset by its ParaView name as
the same preset from a file, a categorical map of an integer field (every pixel one of its
categories' colours), bad names.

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


class Preset(ctypes.Structure):
    """sv_preset (supervox/render.h)."""
    _fields_ = [('cx', ctypes.POINTER(ctypes.c_double)), ('rgb', ctypes.POINTER(ctypes.c_float)), ('nc', ctypes.c_int),
                ('ox', ctypes.POINTER(ctypes.c_double)), ('a', ctypes.POINTER(ctypes.c_float)), ('no', ctypes.c_int),
                ('space', ctypes.c_int), ('indexed', ctypes.POINTER(ctypes.c_float)), ('nindexed', ctypes.c_int),
                ('annotated', ctypes.POINTER(ctypes.c_double)), ('nannotated', ctypes.c_int),
                ('has_nan', ctypes.c_int), ('nan_rgb', ctypes.c_float * 3)]


def library(path):
    lib = ctypes.CDLL(path)
    lib.sv_preset_builtin.argtypes = [ctypes.c_char_p, ctypes.POINTER(Preset)]
    lib.sv_preset_builtin_name.argtypes = [ctypes.c_int]
    lib.sv_preset_builtin_name.restype = ctypes.c_char_p
    lib.sv_preset_free.argtypes = [ctypes.POINTER(Preset)]
    lib.sv_preset_categories.argtypes = [ctypes.POINTER(Preset), ctypes.c_double, ctypes.c_double,
                                         ctypes.POINTER(ctypes.POINTER(ctypes.c_double)),
                                         ctypes.POINTER(ctypes.POINTER(ctypes.c_float)), ctypes.POINTER(ctypes.c_int)]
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
    f.AllowDuplicateScalarsOn()  # as ParaView's lookup tables: two points at one value are a jump
    for p in pts:
        f.AddRGBPoint(*p)
    getattr(f, 'SetColorSpaceTo' + SPACES[space])()
    return np.array([f.GetColor(v) for v in values])


NAN_COLORS = {}


def builtin_presets(lib):
    """{name: (points [(v, r, g, b)], space, indexed colours [(r, g, b)], annotated values)}"""
    out = {}
    i = 0
    while lib.sv_preset_builtin_name(i):
        name = lib.sv_preset_builtin_name(i).decode()
        p = Preset()
        check(lib.sv_preset_builtin(name.encode(), ctypes.byref(p)) == 0, 'sv_preset_builtin %s' % name)
        pts = [(p.cx[k], p.rgb[3 * k], p.rgb[3 * k + 1], p.rgb[3 * k + 2]) for k in range(p.nc)]
        idx = [tuple(p.indexed[3 * k + c] for c in range(3)) for k in range(p.nindexed)]
        out[name] = (pts, p.space, idx, [p.annotated[k] for k in range(p.nannotated)])
        NAN_COLORS[name] = tuple(p.nan_rgb) if p.has_nan else None
        lib.sv_preset_free(ctypes.byref(p))
        i += 1
    return out


def categories(lib, name, lo, hi):
    """sv_preset_categories' step points for the built-in preset name over [lo, hi]."""
    p = Preset()
    lib.sv_preset_builtin(name.encode(), ctypes.byref(p))
    cx, rgb, n = ctypes.POINTER(ctypes.c_double)(), ctypes.POINTER(ctypes.c_float)(), ctypes.c_int()
    st = lib.sv_preset_categories(ctypes.byref(p), lo, hi, ctypes.byref(cx), ctypes.byref(rgb), ctypes.byref(n))
    lib.sv_preset_free(ctypes.byref(p))
    check(st == 0, 'sv_preset_categories %s over [%g, %g]' % (name, lo, hi))
    return [(cx[k], rgb[3 * k], rgb[3 * k + 1], rgb[3 * k + 2]) for k in range(n.value)] if st == 0 else []


def check_builtin(lib):
    presets = builtin_presets(lib)
    check(len(presets) >= 40, '%d built-in presets' % len(presets))
    # the values as published: matplotlib's viridis and magma ends, Jet's, Turbo's, KAAMS's first colours
    anchors = {'Viridis (matplotlib)': [(0, 0.267004, 0.004874, 0.329415), (-1, 0.993248, 0.906157, 0.143936)],
               'Magma (matplotlib)': [(0, 0.001462, 0.000466, 0.013866), (-1, 0.987053, 0.991438, 0.749504)],
               'Jet': [(0, 0, 0, 0.5625), (-1, 0.5, 0, 0)],
               'Cool to Warm': [(0, 0.23137254902, 0.298039215686, 0.752941176471),
                                (1, 0.865, 0.865, 0.865), (-1, 0.705882352941, 0.0156862745098, 0.149019607843)]}
    for name, want in anchors.items():
        pts = presets.get(name, ([], 0, [], []))[0]
        for k, *rgb in want:
            got = pts[k][1:] if pts else None
            check(got is not None and max(abs(a - b) for a, b in zip(got, rgb)) < 1e-6,
                  '%s point %d: %s, ParaView says %s' % (name, k, got, rgb))
    check(NAN_COLORS.get('Viridis (matplotlib)') == (1, 0, 0) and NAN_COLORS.get('Cool to Warm') == (1, 1, 0) and
          NAN_COLORS.get('Jet', 0) is None, 'NanColor as ParaView gives it: %s' % {k: NAN_COLORS.get(k) for k in
                                                                                 ('Viridis (matplotlib)', 'Cool to Warm', 'Jet')})
    check(presets.get('KAAMS', ([], 0, [], []))[2][:3] == [(1, 1, 1), (1, 0, 0), (0, 1, 0)],
          'KAAMS colours: %s' % presets.get('KAAMS', ([], 0, [], []))[2][:3])
    worst_all = 0
    for name, (pts, space, idx, annotated) in presets.items():
        if pts:  # continuous: 1000 values against vtkColorTransferFunction in the preset's space
            values = np.linspace(pts[0][0], pts[-1][0], 1000)
            worst = np.abs(ours(lib, pts, space, values) - theirs(pts, space, values)).max()
            worst_all = max(worst_all, worst)
            check(worst <= 1 / 255, 'built-in %s (%s): %.2f/255 from VTK' % (name, SPACES[space], 255 * worst))
        else:  # categorical: each integer value's colour as vtkLookupTable's indexed lookup gives it
            lo, hi = (min(annotated), max(annotated)) if annotated else (0, 9)
            steps = categories(lib, name, lo, hi)
            lut = vtk.vtkLookupTable()
            lut.IndexedLookupOn()
            values = annotated if annotated else list(range(10))
            lut.SetNumberOfTableValues(len(idx))
            for k, c in enumerate(idx):
                lut.SetTableValue(k, c[0], c[1], c[2], 1)
            for v in values:
                lut.SetAnnotation(vtk.vtkVariant(v), str(v))
            mine = ours(lib, steps, SPACES.index('Step'), values) if steps else np.zeros((len(values), 3))
            want = []
            for v in values:
                c = [0.0, 0.0, 0.0]
                lut.GetColor(v, c)
                want.append(c)
            want = np.array(want)
            worst = np.abs(mine - want).max()
            check(worst <= 1 / 255, 'categorical %s: %.2f/255 from vtkLookupTable' % (name, 255 * worst))
    return presets, worst_all


def run(*args):
    return subprocess.run([str(a) for a in args], capture_output=True, text=True)


def compare(sv, a, b):
    r = run(sv, 'compare', a, b, '--json')
    return json.loads(r.stdout) if r.returncode == 0 else {'rmse': 1, 'max': 1}


def read_exr(lib, path):
    """RGBA floats of an image through the library (sv_image_read), as an (n, 4) array."""
    lib.sv_image_read.argtypes = [ctypes.c_char_p, ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_int),
                                  ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.POINTER(ctypes.c_float))]
    w, h, c, px = ctypes.c_int(), ctypes.c_int(), ctypes.c_int(), ctypes.POINTER(ctypes.c_float)()
    if lib.sv_image_read(path.encode(), ctypes.byref(w), ctypes.byref(h), ctypes.byref(c), ctypes.byref(px)) != 0:
        check(False, 'read %s' % path)
        return None
    n = w.value * h.value * c.value
    arr = np.ctypeslib.as_array(px, shape=(n,)).copy().reshape(-1, c.value)
    ctypes.CDLL(None).free(px)
    return arr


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
    presets, worst = check_builtin(lib)
    print('%d built-in presets, continuous ones within %.3f/255 of VTK' % (len(presets), 255 * worst))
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
    # a built-in preset by its ParaView name is that preset from a file (rescaled to the range alike)
    pts, space, _, _ = presets['Blue Orange (divergent)']
    with open('bo.json', 'w') as f:
        json.dump([{'Name': 'Blue Orange (divergent)', 'ColorSpace': SPACES[space],
                    'RGBPoints': [x for p in pts for x in p]}], f)
    r1 = run(sv, *base, '--colormap', 'Blue Orange (divergent)', '-o', 'bo_builtin.png')
    r2 = run(sv, *base, '--preset', 'bo.json', '-o', 'bo_file.png')
    c = compare(sv, 'bo_builtin.png', 'bo_file.png')
    check(r1.returncode == 0 and r2.returncode == 0 and c['max'] == 0, 'a built-in preset against its file: %s %s %s' %
          (c, r1.stderr, r2.stderr))
    check(compare(sv, 'bo_builtin.png', 'builtin.png')['max'] > 0.1, 'Blue Orange looks like cool-to-warm')
    r = run(sv, *base, '--colormap', 'Viridis matplotlib', '-o', 'x.png')
    check(r.returncode == 2 and "did you mean 'Viridis (matplotlib)'" in r.stderr, 'a near preset name: ' + r.stderr)
    # a categorical map of the integer field region (0 hexahedra, 1 wedge columns at x < 1/3, 2 a
    # ball of pyramids and tetrahedra inside), cut open at y = 0.5 and seen from -y, opaque at
    # once: every covered pixel one of the first three colours of the set, each of them there
    set1 = presets['Brewer Qualitative Set1'][2]
    r = run(sv, 'render', 'box.vtu', '-f', 'region', '-r', '48', '--size', '80x80', '--no-store', '--colormap',
            'Brewer Qualitative Set1', '--opacity-unit', '1e-4', '--azimuth', '0', '--elevation', '0', '--clip',
            '0,1,0.5,1,0,1', '-o', 'region.exr')
    check(r.returncode == 0 and 'over [0, 2]' in r.stdout, 'a categorical render: ' + r.stderr + r.stdout)
    img = read_exr(lib, 'region.exr')
    if img is not None:
        alpha = img[:, 3]
        cover = img[alpha > 0.999, :3]
        near = [np.abs(cover - np.array(c)).max(axis=1) <= 2 / 255 for c in set1[:3]]
        share = np.mean(np.logical_or.reduce(near)) if len(cover) else 0
        each = [float(np.mean(n)) for n in near]
        check(len(cover) > 1000 and share >= 0.97 and min(each) > 0.02,
              'region: %d opaque pixels, %.3f of them a category\'s colour, shares %s' % (len(cover), share, each))
    # categories the ray caster's table cannot tell apart: a usage error, before any work
    r = run(sv, 'render', 'box.vtu', '-f', 'region', '--colormap', 'Brewer Qualitative Set1', '--range', '0,5000',
            '-o', 'x.png')
    check(r.returncode == 2 and '5001 integers (1 to 1024)' in r.stderr, 'a categorical map of 5001 values: ' + r.stderr)
    # an opacity-only preset takes its colours from --colormap, ParaView's names included
    with open('op.json', 'w') as f:
        json.dump({'Points': [-1, 0, 0.5, 0, 1, 0.8, 0.5, 0]}, f)
    plain = [a for a in base if a not in ('--opacity', '-1:0.5,1:0.5')]
    r1 = run(sv, *plain, '--preset', 'op.json', '--colormap', 'Viridis (matplotlib)', '-o', 'op_vir.png')
    r2 = run(sv, *plain, '--opacity', '-1:0,1:0.8', '--colormap', 'Viridis (matplotlib)', '-o', 'vir_op.png')
    c = compare(sv, 'op_vir.png', 'vir_op.png')
    check(r1.returncode == 0 and r2.returncode == 0 and c['max'] <= 1 / 255,
          'an opacity-only preset with a ParaView colormap: %s %s %s' % (c, r1.stderr, r2.stderr))
    with open('badnan.json', 'w') as f:
        json.dump({'RGBPoints': [x for p in pts for x in p], 'NanColor': [2, 0, 0]}, f)
    r = run(sv, *base, '--preset', 'badnan.json', '-o', 'x.png')
    check(r.returncode == 1 and 'badnan.json' in r.stderr and 'NanColor' in r.stderr, 'a NanColor of 2: ' + r.stderr)
    r = run(sv, *base, '--preset', 'ctw_Bogus.json', '-o', 'x.png')
    check(r.returncode == 1 and 'ColorSpace' in r.stderr and 'Bogus' in r.stderr, 'a bad ColorSpace: ' + r.stderr)
    r = run(sv, *base, '--color-space', 'CMYK', '-o', 'x.png')
    check(r.returncode == 2 and 'CMYK' in r.stderr, '--color-space CMYK: ' + r.stderr)
    print('%d failures' % len(failures))
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
