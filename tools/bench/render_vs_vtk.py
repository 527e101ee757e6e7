#!/usr/bin/python3
"""Volume rendering of a 2M-cell hybrid mesh at 512x512: supervox against VTK, side by side in
one run, every image's error measured against supervox's reference renderer (rays through the
cells, exact interpolation, double precision).

  supervox: cold (read, resample, BONO, render, through an empty store) and a new viewpoint
            from the store (median of 3 renders in one process, and that process's first),
            for several lattice resolutions and ray steps;
  VTK 9.1:  vtkResampleToImage + vtkFixedPointVolumeRayCastMapper (the same lattice, the same
            step; the new viewpoint: median of 3 second-view Render() calls), and vtkUnstructuredGridVolumeRayCastMapper on the tetrahedralised mesh.

Same camera, same transfer function (ParaView semantics: piecewise-linear colour and opacity,
scalar opacity unit distance), black background, images compared as 8-bit PNG (PSNR, peak 1).

usage: xvfb-run -a tools/bench/render_vs_vtk.py [--cells N] [--size S] [--out docs/img/render_vs_vtk.png]
Prints markdown tables for docs/benchmarks.md and writes the plot.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SV = os.path.join(ROOT, 'build', 'tools', 'supervox', 'supervox')

# the scene: the box's smooth field, half of it transparent
RANGE = (-1.0, 1.0)
COLORS = [(-1.0, 0.23137, 0.29804, 0.75294), (0.0, 0.865, 0.865, 0.865), (1.0, 0.70588, 0.01569, 0.14902)]
OPACITY = [(-1.0, 0.0), (0.0, 0.0), (0.5, 0.3), (1.0, 0.8)]
UNIT = 0.05
EYE, AT, UP, FOV = (2.2, -1.6, 1.5), (0.5, 0.5, 0.5), (0, 0, 1), 30.0
EYE2 = (-1.4, -1.9, 1.2)  # the new viewpoint

VTK = r'''
import json, sys, time, vtk
path, field, res, step, size, out, out2, mode = sys.argv[1:9]
res, step, size = int(res), float(step), int(size)
cfg = json.loads(sys.argv[9])
t0 = time.perf_counter()
r = vtk.vtkXMLUnstructuredGridReader(); r.SetFileName(path); r.Update()
g = r.GetOutput(); g.GetPointData().SetActiveScalars(field)
t_read = time.perf_counter() - t0
t = time.perf_counter()
if mode == 'fixed':
    f = vtk.vtkResampleToImage(); f.SetInputDataObject(g); f.SetSamplingDimensions(res, res, res)
    f.SetUseInputBounds(True); f.Update()
    img = f.GetOutput(); img.GetPointData().SetActiveScalars(field)
    mapper = vtk.vtkFixedPointVolumeRayCastMapper(); mapper.SetInputData(img)
    mapper.SetAutoAdjustSampleDistances(0); mapper.SetSampleDistance(step)
    mapper.SetLockSampleDistanceToInputSpacing(0)
else:
    tf = vtk.vtkDataSetTriangleFilter(); tf.SetInputDataObject(g); tf.Update()
    tets = tf.GetOutput(); tets.GetPointData().SetActiveScalars(field)
    mapper = vtk.vtkUnstructuredGridVolumeRayCastMapper(); mapper.SetInputData(tets)
t_prep = time.perf_counter() - t
ctf = vtk.vtkColorTransferFunction()
for x, rr, gg, bb in cfg['colors']:
    ctf.AddRGBPoint(x, rr, gg, bb)
otf = vtk.vtkPiecewiseFunction()
for x, a in cfg['opacity']:
    otf.AddPoint(x, a)
prop = vtk.vtkVolumeProperty(); prop.SetColor(ctf); prop.SetScalarOpacity(otf)
prop.SetScalarOpacityUnitDistance(cfg['unit']); prop.SetInterpolationTypeToLinear(); prop.ShadeOff()
vol = vtk.vtkVolume(); vol.SetMapper(mapper); vol.SetProperty(prop)
ren = vtk.vtkRenderer(); ren.AddVolume(vol); ren.SetBackground(0, 0, 0)
win = vtk.vtkRenderWindow(); win.AddRenderer(ren); win.SetSize(size, size); win.SetMultiSamples(0)
cam = ren.GetActiveCamera()
def shoot(eye, name):
    cam.SetPosition(*eye); cam.SetFocalPoint(*cfg['at']); cam.SetViewUp(*cfg['up']); cam.SetViewAngle(cfg['fov'])
    ren.ResetCameraClippingRange()
    t = time.perf_counter(); win.Render(); dt = time.perf_counter() - t
    w2i = vtk.vtkWindowToImageFilter(); w2i.SetInput(win); w2i.ReadFrontBufferOff(); w2i.Update()
    wr = vtk.vtkPNGWriter(); wr.SetFileName(name); wr.SetInputConnection(w2i.GetOutputPort()); wr.Write()
    return dt
first = shoot(cfg['eye'], out)
second = sorted(shoot(cfg['eye2'], out2) for _ in range(3))[1]  # median of 3, as for supervox
print(json.dumps({"read": t_read, "prepare": t_prep, "first": first, "second": second}))
'''


def sv_json(*args):
    r = subprocess.run([SV] + [str(a) for a in args] + ['--json'], capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit('supervox failed: %s' % r.stderr)
    return json.loads(r.stdout)


def psnr(a, b):
    r = subprocess.run([SV, 'compare', a, b, '--json'], capture_output=True, text=True, check=True)
    return json.loads(r.stdout)['psnr']


def scene_args(size, eye):
    return ['--eye', '%g,%g,%g' % eye, '--at', '%g,%g,%g' % AT, '--up', '%g,%g,%g' % UP, '--fov', FOV,
            '--size', '%dx%d' % (size, size), '--range', '%g,%g' % RANGE,
            '--opacity', ','.join('%g:%g' % p for p in OPACITY), '--opacity-unit', UNIT,
            '--preset', 'scene_preset.json', '--termination', '0.001']


def supervoxels(res):
    """Supervoxels per axis: the default (blocks of about 32 samples a side: 1 up to 48³, 2 at
    64³, 4 at 128³, 8 at 256³)."""
    return 'auto'


def refined_name(refine):
    return 'supervox, image tolerance %s, stride %s' % tuple(refine.split(':'))


def equal_error(rows):
    """For each VTK image, the fastest supervox new viewpoint at least as close to the reference
    (PSNR of the second view), and how many times faster it is."""
    out = []
    for w in rows:
        if w['who'].startswith('supervox'):
            continue
        better = [x for x in rows if x['who'].startswith('supervox') and x['psnr2'] >= w['psnr2']]
        if better:
            b = min(better, key=lambda x: x['view'])
            out.append((w, b, w['view'] / b['view']))
        else:
            out.append((w, None, None))
    return out


def measure(a):
    """Runs everything; the rows of the tables."""
    os.makedirs(a.workdir, exist_ok=True)
    os.chdir(a.workdir)
    mesh = os.path.join(a.workdir, 'box_%d.vtu' % a.cells)
    if not os.path.exists(mesh):
        subprocess.run([SV, 'gen', '--shape', 'box', '--cells', str(a.cells), '-o', mesh], check=True, capture_output=True)
    with open('scene_preset.json', 'w') as f:
        json.dump([{'Name': 'scene', 'RGBPoints': [x for p in COLORS for x in p]}], f)
    cfg = json.dumps({'colors': COLORS, 'opacity': OPACITY, 'unit': UNIT, 'eye': EYE, 'eye2': EYE2, 'at': AT,
                      'up': UP, 'fov': FOV})
    S = a.size
    t = time.perf_counter()
    ref = sv_json('render', mesh, '-f', 'smooth', *scene_args(S, EYE), '--reference', '--ray-step', a.ref_step,
                  '-o', 'ref.png')
    sv_json('render', mesh, '-f', 'smooth', *scene_args(S, EYE2), '--reference', '--ray-step', a.ref_step,
            '-o', 'ref2.png')
    print('reference: %.1f s per image (step %g)' % ((time.perf_counter() - t) / 2, a.ref_step), file=sys.stderr)
    rows = []
    for res in a.resolutions:
        spacing = 1.0 / (res - 1)
        for mult in (0.5, 1.0, 1.5, 2.0, 4.0):
            step = mult * spacing
            store = os.path.join(a.workdir, 'store')
            shutil.rmtree(store, ignore_errors=True)
            t = time.perf_counter()
            counts = supervoxels(res)
            cold = sv_json('render', mesh, '-f', 'smooth', '-r', res, '-s', counts, '--store',
                           store, *scene_args(S, EYE), '--ray-step', step, '-o', 'sv.png')
            cold_wall = time.perf_counter() - t
            # the new viewpoint: a process that loads the volume from the store and renders the view 3
            # times; the median is what a warm process (a server) sees, as VTK's median second Render()
            # and with image-space refinement (the cold row is the full image's)
            for refine in ['0:4'] + a.refine:
                tol, stride = float(refine.split(':')[0]), int(refine.split(':')[1])
                warm = sv_json('render', mesh, '-f', 'smooth', '-r', res, '-s', counts, '--store', store,
                               *scene_args(S, EYE2), '--ray-step', step, '--repeat', a.repeat, '--image-tolerance', tol,
                               '--image-stride', stride, '-o', 'sv2.png')
                rows.append({'who': 'supervox' if tol == 0 else refined_name(refine), 'res': res,
                             'step': step, 'tol': tol, 'stride': stride, 'cold': cold['seconds']['total'],
                             'cold_wall': cold_wall,
                             'view': warm['seconds']['render'], 'view_first': warm['seconds']['render_first'],
                             'samples': warm['samples'], 'ns_per_sample': warm.get('core_ns_per_sample'),
                             'psnr': psnr('ref.png', 'sv.png'), 'psnr2': psnr('ref2.png', 'sv2.png')})
                print(rows[-1], file=sys.stderr)
            if mult > 2:
                continue  # coarser than VTK is run at
            r = subprocess.run(['/usr/bin/python3', '-c', VTK, mesh, 'smooth', str(res), str(step), str(S), 'vtk.png',
                                'vtk2.png', 'fixed', cfg], capture_output=True, text=True)
            if r.returncode != 0:
                sys.exit('VTK failed: ' + r.stderr[-2000:])
            o = json.loads(r.stdout.strip().splitlines()[-1])
            rows.append({'who': 'VTK fixed-point', 'res': res, 'step': step,
                         'cold': o['read'] + o['prepare'] + o['first'], 'view': o['second'],
                         'psnr': psnr('ref.png', 'vtk.png'), 'psnr2': psnr('ref2.png', 'vtk2.png'), 'read': o['read'],
                         'prepare': o['prepare']})
            print(rows[-1], file=sys.stderr)
    if a.unstructured:
        r = subprocess.run(['/usr/bin/python3', '-c', VTK, mesh, 'smooth', '0', '0', str(S), 'vtku.png', 'vtku2.png',
                            'unstructured', cfg], capture_output=True, text=True)
        if r.returncode == 0:
            o = json.loads(r.stdout.strip().splitlines()[-1])
            rows.append({'who': 'VTK unstructured', 'res': 0, 'step': 0, 'cold': o['read'] + o['prepare'] + o['first'],
                         'view': o['second'], 'psnr': psnr('ref.png', 'vtku.png'), 'psnr2': psnr('ref2.png', 'vtku2.png'),
                         'read': o['read'], 'prepare': o['prepare']})
        else:
            print('vtkUnstructuredGridVolumeRayCastMapper failed: ' + r.stderr[-500:], file=sys.stderr)
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--cells', type=int, default=2000000)
    ap.add_argument('--size', type=int, default=512)
    ap.add_argument('--resolutions', type=int, nargs='*', default=[16, 32, 48, 64, 128, 256])
    ap.add_argument('--ref-step', type=float, default=0.002)
    ap.add_argument('--refine', nargs='*', default=['0.004:4', '0.004:8'], metavar='E:N',
                    help='supervox new viewpoints also with --image-tolerance E --image-stride N')
    ap.add_argument('--repeat', type=int, default=5, help='renders per new viewpoint (the median is reported)')
    ap.add_argument('--unstructured', action='store_true', help='also vtkUnstructuredGridVolumeRayCastMapper')
    ap.add_argument('--workdir', default=os.path.join(ROOT, 'build', 'bench', 'render'))
    ap.add_argument('--out', default=os.path.join(ROOT, 'docs', 'img', 'render_vs_vtk.png'))
    ap.add_argument('--replot', metavar='JSON', help="tables and plot again from a run's render_vs_vtk.json")
    a = ap.parse_args()
    if a.replot:
        with open(a.replot) as f:
            rows = json.load(f)
    else:
        rows = measure(a)
        with open(os.path.join(a.workdir, 'render_vs_vtk.json'), 'w') as f:
            json.dump(rows, f, indent=1)
    S = a.size
    print('| renderer | lattice | ray step | cold: read to image (s) | new viewpoint, warm (s) | its first render in a fresh process (s) | PSNR view 1 (dB) | PSNR view 2 (dB) |')
    print('|---|---:|---:|---:|---:|---:|---:|---:|')
    for w in rows:
        print('| %s | %s | %s | %.2f | %.3f | %s | %.1f | %.1f |' % (
            w['who'], '%d³' % w['res'] if w['res'] else 'cells', '%.4f' % w['step'] if w['step'] else '—', w['cold'],
            w['view'], '%.3f' % w['view_first'] if 'view_first' in w else '—', w['psnr'], w['psnr2']))
    print('\n| VTK image | VTK new viewpoint (s) | VTK PSNR (dB) | fastest supervox at least as close | its time (s) | its PSNR (dB) | faster by |')
    print('|---|---:|---:|---|---:|---:|---:|')
    for w, b, ratio in equal_error(rows):
        name = '%s %s' % (w['who'], '%d³ h=%.4f' % (w['res'], w['step']) if w['res'] else 'cells')
        if b is None:
            print('| %s | %.3f | %.1f | none | — | — | — |' % (name, w['view'], w['psnr2']))
        else:
            print('| %s | %.3f | %.1f | %d³ h=%.4f | %.3f | %.1f | %.1f× |' % (
                name, w['view'], w['psnr2'], b['res'], b['step'], b['view'], b['psnr2'], ratio))
    refs = [r for r in a.refine] if not a.replot else sorted({'%g:%d' % (w['tol'], w['stride']) for w in rows
                                                            if w.get('tol')})
    print('\n| lattice | ray step | VTK new viewpoint (s) | VTK PSNR (dB) | supervox (s) | PSNR (dB) | faster by |' +
          ''.join(' E %s, N %s (s) | PSNR (dB) | faster by |' % tuple(r.split(':')) for r in refs))
    print('|---:|---:|---:|---:|---:|---:|---:|' + '---:|---:|---:|' * len(refs))
    for w in rows:  # the same lattice, step, transfer function and camera
        if w['who'] != 'VTK fixed-point':
            continue
        same = [x for x in rows if x['who'].startswith('supervox') and x['res'] == w['res'] and abs(x['step'] - w['step']) < 1e-12]
        cells = []
        for x in [x for x in same if not x.get('tol')][:1] + [x for x in same if x.get('tol')]:
            cells += ['%.3f' % x['view'], '%.1f' % x['psnr2'], '%.1f×' % (w['view'] / x['view'])]
        print('| %d³ | %.4f | %.3f | %.1f | %s |' % (w['res'], w['step'], w['view'], w['psnr2'], ' | '.join(cells)))
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    whos = [('supervox', 'o')] + [(n, m) for n, m in zip(sorted({w['who'] for w in rows if w.get('tol')}), 'Dv<>')] + \
        [('VTK fixed-point', 's'), ('VTK unstructured', '^')]
    for i, (who, mark) in enumerate(whos):
        pts = [w for w in rows if w['who'] == who]
        if not pts:
            continue
        refined = bool(pts[0].get('tol'))
        ax[0].scatter([w['view'] for w in pts], [w['psnr2'] for w in pts], marker=mark, label=who, color='C%d' % i)
        if not refined:  # a refined row's cold run is its full image's
            ax[1].scatter([w['cold'] for w in pts], [w['psnr'] for w in pts], marker=mark, label=who, color='C%d' % i)
        for w in pts:  # labels on each renderer's best trade-offs only, for legibility
            if w['res'] and not refined and not any(x['view'] < w['view'] and x['psnr2'] >= w['psnr2'] for x in pts):
                ax[0].annotate('%d³ h=%.2g' % (w['res'], w['step']), (w['view'], w['psnr2']), fontsize=7)
            if w['res'] and not refined and not any(x['cold'] < w['cold'] and x['psnr'] >= w['psnr'] for x in pts):
                ax[1].annotate('%d³ h=%.2g' % (w['res'], w['step']), (w['cold'], w['psnr']), fontsize=7)
    ax[0].set_xscale('log')
    ax[1].set_xscale('log')
    ax[0].set_xlabel('new viewpoint: render time (s)')
    ax[1].set_xlabel('cold: read + resample + render (s)')
    for x in ax:
        x.set_ylabel('PSNR against the reference (dB)')
        x.grid(True, alpha=0.3)
        x.legend()
    fig.suptitle('%d-cell hybrid mesh, %dx%d, 2 cores' % (a.cells, S, S))
    fig.tight_layout()
    os.makedirs(os.path.dirname(a.out), exist_ok=True)
    fig.savefig(a.out, dpi=110)
    print('\nplot: %s' % os.path.relpath(a.out, ROOT))


if __name__ == '__main__':
    main()
