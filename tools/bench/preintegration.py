#!/usr/bin/env python3
"""Error against the reference as the ray step grows, with and without pre-integration.

The box's smooth field (render_vs_vtk.py's scene and its second viewpoint), one lattice, steps
of 0.5 to 8 sample spacings, for the scene's transfer function and for a thin one (a band of
opacity over a twentieth of the range, where midpoint steps miss what lies between samples).
Each image's PSNR against `render --reference` (through the cells) and its new-viewpoint time
(a process loading the volume from the store, median of --repeat renders).

usage: tools/bench/preintegration.py [--cells N] [--resolution R] [--size S]
"""
import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import render_vs_vtk as scene  # noqa: E402  (the scene's constants and helpers)

THIN = [(-1.0, 0.0), (0.45, 0.0), (0.5, 0.9), (0.55, 0.0), (1.0, 0.0)]


def args_of(size, opacity):
    a = scene.scene_args(size, scene.EYE2)
    i = a.index('--opacity')
    a[i + 1] = ','.join('%g:%g' % p for p in opacity)
    return a


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--cells', type=int, default=2000000)
    ap.add_argument('--resolution', type=int, default=128)
    ap.add_argument('--size', type=int, default=256)
    ap.add_argument('--repeat', type=int, default=5)
    ap.add_argument('--ref-step', type=float, default=0.002)
    ap.add_argument('--workdir', default=os.path.join(scene.ROOT, 'build', 'bench', 'render'))
    a = ap.parse_args()
    os.makedirs(a.workdir, exist_ok=True)
    os.chdir(a.workdir)
    mesh = os.path.join(a.workdir, 'box_%d.vtu' % a.cells)
    if not os.path.exists(mesh):
        subprocess.run([scene.SV, 'gen', '--shape', 'box', '--cells', str(a.cells), '-o', mesh], check=True,
                       capture_output=True)
    with open('scene_preset.json', 'w') as f:
        json.dump([{'Name': 'scene', 'RGBPoints': [x for p in scene.COLORS for x in p]}], f)
    spacing = 1.0 / (a.resolution - 1)
    rows = []
    for name, opacity in (('scene', scene.OPACITY), ('thin band', THIN)):
        ref = 'pre_ref_%s_%d.png' % (name.replace(' ', '_'), a.size)
        if not os.path.exists(ref):
            scene.sv_json('render', mesh, '-f', 'smooth', *args_of(a.size, opacity), '--reference', '--ray-step',
                          a.ref_step, '-o', ref)
        for mult in (0.5, 1, 2, 4, 8):
            for pre in (False, True):
                out = 'pre_%s.png' % ('on' if pre else 'off')
                j = scene.sv_json('render', mesh, '-f', 'smooth', '-r', a.resolution, '--store', 'store',
                                  *args_of(a.size, opacity), '--ray-step', mult * spacing, '--repeat', a.repeat,
                                  *(['--preintegrate'] if pre else []), '-o', out)
                rows.append({'tf': name, 'mult': mult, 'pre': pre, 'psnr': scene.psnr(ref, out),
                             'view': j['seconds']['render'], 'samples': j['samples']})
                print(rows[-1], file=sys.stderr)
    print('%d-cell box, %d³ lattice, %dx%d, second viewpoint; PSNR against the reference (dB), new viewpoint (ms)\n'
          % (a.cells, a.resolution, a.size, a.size))
    print('| transfer function | step (spacings) | midpoint PSNR | midpoint ms | pre-integrated PSNR | pre-integrated ms |')
    print('|---|---:|---:|---:|---:|---:|')
    for name in ('scene', 'thin band'):
        for mult in (0.5, 1, 2, 4, 8):
            off = next(r for r in rows if r['tf'] == name and r['mult'] == mult and not r['pre'])
            on = next(r for r in rows if r['tf'] == name and r['mult'] == mult and r['pre'])
            print('| %s | %g | %.1f | %.1f | %.1f | %.1f |' % (name, mult, off['psnr'], 1e3 * off['view'], on['psnr'],
                                                            1e3 * on['view']))
    with open('preintegration.json', 'w') as f:
        json.dump(rows, f, indent=1)


if __name__ == '__main__':
    main()
