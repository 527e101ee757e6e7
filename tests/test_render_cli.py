#!/usr/bin/python3
"""supervox render and compare as a user meets them: images written, the same picture from the
store, culling and skipping change no pixel, the resampled renderer close to the reference
through the cells, orbits, and clear errors for bad options.

usage: test_render_cli.py SUPERVOX WORKDIR
"""
import json
import os
import shutil
import subprocess
import sys

from cli_util import check, compare, failures, run


def main():
    sv, work = (os.path.abspath(a) for a in sys.argv[1:3])
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    os.chdir(work)
    run(sv, 'gen', '--shape', 'box', '--cells', '20000', '--jitter', '0.2', '-o', 'box.vtu')
    # the same value range for both renderers (by default each takes its own data's range)
    # half of the box transparent (skipping has work) and a narrow view (supervoxels off screen)
    base = ['render', 'box.vtu', '-f', 'smooth', '-r', '48', '-s', '3', '--size', '67x45', '--store', 'st',
            '--range', '-1,1', '--ortho', '0.4', '--opacity', '-1:0,0:0,0.5:0.3,1:0.8', '--opacity-unit', '0.3']
    r = run(sv, *base, '-o', 'a.png', '--json')
    check(r.returncode == 0, 'render: ' + r.stderr)
    first = json.loads(r.stdout) if r.returncode == 0 else {}
    r = run(sv, *base, '-o', 'b.png', '--json', '--azimuth', '30')
    second = json.loads(r.stdout) if r.returncode == 0 else {}
    check(first.get('from_store') is False and second.get('from_store') is True, 'second render not from the store')
    check(second.get('seconds', {}).get('read', 1) == 0, 'second render read the mesh')
    c = compare(sv, 'a.png', 'b.png')
    check(c['rmse'] == 0, 'the same scene from the store differs: %s' % c)
    check(first.get('skipped', 0) > 0 and first.get('supervoxels_offscreen', 0) > 0,
          'the scene exercises neither skipping nor culling: %s' % {k: first.get(k) for k in ('skipped', 'supervoxels_offscreen')})
    for flag in ('--no-cull', '--no-skip'):
        if os.path.exists('c.png'):
            os.remove('c.png')
        r = run(sv, *base, '-o', 'c.png', flag)
        check(r.returncode == 0, '%s: %s' % (flag, r.stderr))
        c = compare(sv, 'a.png', 'c.png')
        check(c['rmse'] == 0, '%s changed the picture: %s' % (flag, c))
    # --repeat renders the same picture K times and times their median
    r = run(sv, *base, '-o', 'rep.png', '--repeat', '3', '--json')
    rep = json.loads(r.stdout) if r.returncode == 0 else {}
    t = rep.get('seconds', {})
    check(r.returncode == 0 and compare(sv, 'a.png', 'rep.png')['rmse'] == 0 and t.get('render', 0) > 0 and
          t.get('render_first', 0) > 0, '--repeat 3: %s %s' % (r.stderr, t))
    r = run(sv, *base, '-o', 'rep.png', '--repeat', '0')
    check(r.returncode != 0 and 'repeat' in r.stderr, '--repeat 0 accepted: ' + r.stderr)
    # image-space refinement: fewer rays, near the full image; its counts and the time per sample
    # in the record; a tolerance outside [0, 1] is a usage error
    r = run(sv, *base, '-o', 'tol.png', '--image-tolerance', '0.01', '--json')
    tol = json.loads(r.stdout) if r.returncode == 0 else {}
    c = compare(sv, 'a.png', 'tol.png')
    check(r.returncode == 0 and 0 < tol.get('pixels_cast', 0) < 67 * 45 and tol.get('pixels_interpolated', 0) > 0 and
          first.get('pixels_cast') == 67 * 45 and first.get('pixels_interpolated') == 0 and c['max'] <= 0.05 and
          c['rmse'] > 0, '--image-tolerance 0.01: %s %s %s' % (r.stderr, c, {k: tol.get(k) for k in ('pixels_cast', 'pixels_interpolated')}))
    check(first.get('ns_per_sample', 0) > 0 and first.get('core_ns_per_sample', 0) >= first.get('ns_per_sample', 0),
          'time per sample: %s' % {k: first.get(k) for k in ('ns_per_sample', 'core_ns_per_sample')})
    r = run(sv, *base, '-o', 'tol.png', '--image-tolerance', '2')
    check(r.returncode == 2 and 'image-tolerance' in r.stderr, '--image-tolerance 2 accepted: ' + r.stderr)
    r = run(sv, *base, '-o', 'tol8.png', '--image-tolerance', '0.01', '--image-stride', '8', '--json')
    tol8 = json.loads(r.stdout) if r.returncode == 0 else {}
    check(r.returncode == 0 and 0 < tol8.get('pixels_cast', 0) < tol.get('pixels_cast', 0) and
          compare(sv, 'a.png', 'tol8.png')['max'] <= 0.06, '--image-stride 8: %s %s' % (r.stderr, tol8.get('pixels_cast')))
    for bad in ('3', '32'):
        r = run(sv, *base, '-o', 'tol.png', '--image-tolerance', '0.01', '--image-stride', bad)
        check(r.returncode == 2 and 'image-stride' in r.stderr, '--image-stride %s accepted: %s' % (bad, r.stderr))
    # the --json record reproduces the run: the same picture again from it alone, an option given
    # with it wins, and a file that holds none is a usage error
    with open('rec_preset.json', 'w') as f:  # named relatively: the record holds where it is
        json.dump({'RGBPoints': [0, 0, 0, 1, 1, 1, 1, 0]}, f)
    r = run(sv, *base, '--azimuth', '70', '--preset', 'rec_preset.json', '-o', 'rec.png', '--json')
    with open('rec.json', 'w') as f:
        f.write(r.stdout)
    rec = json.loads(r.stdout).get('reproduce', {}) if r.returncode == 0 else {}
    check(all(k in rec.get('options', {}) for k in ('eye', 'at', 'up', 'fov', 'range', 'opacity-unit', 'preset',
                                                    'resolution', 'supervoxels')) and
          os.path.isabs(rec.get('options', {}).get('preset', '')) and
          rec.get('versions', {}).get('supervox'), 'the record: %s' % rec)
    os.makedirs('elsewhere', exist_ok=True)
    r = subprocess.run([sv, 'render', '--replay', '../rec.json', '-o', 'again.png'], cwd='elsewhere', capture_output=True,
                       text=True)
    check(r.returncode == 0 and compare(sv, 'rec.png', 'elsewhere/again.png')['rmse'] == 0, 'replay: ' + r.stderr)
    r = run(sv, 'render', '--replay', 'rec.json', '-o', 'again_small.png', '--size', '32x24')
    check(r.returncode == 0 and '32x24' in r.stdout, 'replay with --size: ' + r.stdout + r.stderr)
    loop = json.loads(open('rec.json').read())
    loop['reproduce']['options']['replay'] = 'rec_loop.json'
    with open('rec_loop.json', 'w') as f:
        json.dump(loop, f)
    r = run(sv, 'render', '--replay', 'rec_loop.json', '-o', 'x.png')
    check(r.returncode == 2 and 'does not replay another' in r.stderr, 'a record naming --replay: ' + r.stderr)
    with open('norecord.json', 'w') as f:
        f.write('{"file": "box.vtu"}')
    r = run(sv, 'render', '--replay', 'norecord.json', '-o', 'x.png')
    check(r.returncode == 2 and 'no "reproduce" record' in r.stderr, 'replay of a file without a record: ' + r.stderr)
    # annotations: a title and a scalar bar drawn in (PNG and EXR), a missing font named
    run(sv, *base, '-o', 'plain96.png', '--size', '96x72')
    run(sv, *base, '-o', 'plain96.exr', '--size', '96x72')
    r = run(sv, *base, '-o', 'ann.png', '--size', '96x72', '--title', 'Box, smooth', '--scalar-bar', '--scalar-bar-title',
            'smooth (1)')
    c = compare(sv, 'plain96.png', 'ann.png')
    check(r.returncode == 0 and c['max'] > 0.5, 'annotations: %s %s' % (r.stderr, c))
    r = run(sv, *base, '-o', 'ann_box.png', '--size', '96x72', '--outline', '--axes')
    c = compare(sv, 'plain96.png', 'ann_box.png')
    check(r.returncode == 0 and c['max'] > 0.5, '--outline --axes: %s %s' % (r.stderr, c))
    r = run(sv, *base, '-o', 'ann.exr', '--size', '96x72', '--scalar-bar')
    check(r.returncode == 0 and compare(sv, 'plain96.exr', 'ann.exr')['max'] > 0.5, 'annotations in EXR: ' + r.stderr)
    r = run(sv, *base, '-o', 'ann2.png', '--size', '96x72', '--scalar-bar', '--font', 'nofont.ttf')
    check(r.returncode == 1 and 'nofont.ttf' in r.stderr, 'a missing font: ' + r.stderr)
    r = run(sv, *base, '-o', 'ann3.png', '--scalar-bar')
    check(r.returncode == 2 and '48x48' in r.stderr, 'a scalar bar on 67x45: ' + r.stderr)
    # the new viewpoint is a different picture
    run(sv, *base, '-o', 'd.png', '--azimuth', '100')
    check(compare(sv, 'a.png', 'd.png')['rmse'] > 0.005, 'a new viewpoint gave the same picture')
    # EXR holds premultiplied float RGBA; over a black background it is the PNG
    r = run(sv, *base, '-o', 'a.exr')
    check(r.returncode == 0 and compare(sv, 'a.png', 'a.exr')['max'] <= 0.5 / 255 + 1e-6, 'EXR and PNG disagree')
    # against the reference through the cells
    r = run(sv, *base, '-o', 'ref.png', '--reference', '--ray-step', '0.004')
    check(r.returncode == 0, 'reference: ' + r.stderr)
    run(sv, *base, '-o', 'fine.png', '--ray-step', '0.004')
    c = compare(sv, 'ref.png', 'fine.png')
    check(c['psnr'] > 50, 'resampled against reference: PSNR %.1f dB' % c['psnr'])
    # pre-integrated steps at four sample spacings (measured 44 dB; midpoint steps 53: the scene's
    # transfer function is smooth, where linear-between-samples is a trapezoid rule, twice the midpoint's error)
    r = run(sv, *base, '-o', 'pre.png', '--ray-step', '0.085', '--preintegrate')
    run(sv, *base, '-o', 'mid.png', '--ray-step', '0.085')
    cp, cm = compare(sv, 'ref.png', 'pre.png'), compare(sv, 'ref.png', 'mid.png')
    check(r.returncode == 0 and cp['psnr'] > 40 and compare(sv, 'pre.png', 'mid.png')['rmse'] > 0,
          '--preintegrate: %s, PSNR %.1f dB (midpoint %.1f)' % (r.stderr, cp['psnr'], cm['psnr']))
    # without --range both take the field's own range (the value, not its magnitude, for scalars)
    run(sv, *[a for a in base if a not in ('--range', '-1,1')], '-o', 'ref_d.png', '--reference', '--ray-step', '0.004')
    run(sv, *[a for a in base if a not in ('--range', '-1,1')], '-o', 'fine_d.png', '--ray-step', '0.004')
    check(compare(sv, 'ref_d.png', 'fine_d.png')['psnr'] > 40, 'default ranges of the two renderers disagree')
    r = run(sv, 'compare', 'ref.png', 'fine.png', '--diff', 'diff.png')
    check(r.returncode == 0 and 'PSNR' in r.stdout and os.path.exists('diff.png'), 'compare --diff: ' + r.stdout + r.stderr)
    # shading takes gradients (auto when none are asked for) and changes the picture
    r = run(sv, *base, '-o', 'shaded.png', '--shade')
    check(r.returncode == 0 and compare(sv, 'a.png', 'shaded.png')['rmse'] > 0.001, 'shading: ' + r.stderr)
    # a time series: each step of --time-steps is the picture of that step alone (the cells mapped
    # once, vertex gradients colored once); a step with other cells is mapped anew
    run(sv, 'gen', '--shape', 'fault', '--cells', '5000', '--steps', '3', '-o', 'series.pvd')
    sargs = ['render', 'series.pvd', '-f', 'smooth', '-r', '24', '--size', '40x30', '--range', '-1,1',
             '--shade', '--gradients', 'vertex', '--no-store']
    r = run(sv, *sargs, '--time-steps', '1:2', '-o', 'series.exr', '--json')
    check(r.returncode == 0 and not os.path.exists('series_t0000.exr'), 'series 1:2: ' + r.stderr)
    for t in (1, 2):
        run(sv, *sargs, '--step', t, '-o', 'alone_%d.exr' % t)
        check(compare(sv, 'alone_%d.exr' % t, 'series_t%04d.exr' % t)['max'] == 0,
              'series step %d differs from that step rendered alone' % t)
    check(compare(sv, 'alone_1.exr', 'alone_2.exr')['max'] > 0.01, 'steps 1 and 2 look alike')
    # --time-label: the step's time at the top left
    targs = [a for a in sargs if a != '--size' and a != '40x30'] + ['--size', '96x72']
    run(sv, *targs, '--step', 1, '-o', 'nolabel.png')
    r = run(sv, *targs, '--step', 1, '--time-label', '-o', 'label.png')
    check(r.returncode == 0 and compare(sv, 'nolabel.png', 'label.png')['max'] > 0.3, '--time-label: ' + r.stderr)
    run(sv, 'gen', '--shape', 'fault', '--cells', '3000', '-o', 'other.vtu')
    with open('moving.pvd', 'w') as f:
        f.write('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1"><Collection>\n'
                '<DataSet timestep="0" file="series/series_t0000.vtu"/>\n<DataSet timestep="1" file="other.vtu"/>\n'
                '</Collection></VTKFile>\n')
    margs = ['render', 'moving.pvd', '-f', 'smooth', '-r', '24', '--size', '40x30', '--range', '-1,1', '--no-store']
    r = run(sv, *margs, '--time-steps', 'all', '-o', 'moving.exr')
    run(sv, *margs, '--step', '1', '-o', 'moving_alone.exr')
    check(r.returncode == 0 and compare(sv, 'moving_alone.exr', 'moving_t0001.exr')['max'] == 0,
          'a step with other cells: %s' % r.stderr)
    r = run(sv, *margs, '--time-steps', '0:5', '-o', 'x.png')
    check(r.returncode == 2 and 'time-steps' in r.stderr, '--time-steps beyond the series: %s' % r.stderr)

    # a control file: comments, defaults, two images of one dataset (paths relative to the file),
    # each the picture of the same options on the command line
    os.makedirs('ctl', exist_ok=True)
    with open('ctl/run.json', 'w') as f:
        f.write('''// two views of the series, as a batch
{
  "defaults": {"size": [40, 30], "range": [-1, 1], "no_store": true},  /* every image */
  /*/ a comment that starts with a slash, and "a // string" in it */
  "datasets": [
    {"file": "../series.pvd", "field": "smooth", "resolution": 24, "time_steps": "1:2",
     "images": [
       {"output": "front.exr", "azimuth": 0, "shade": true, "gradients": "central", "colormap": "cool-to-warm"},
       {"output": "turn.exr", "frames": 2, "opacity": "-1:0,1:0.8", "eye": [2, -2, 1.5], "at": [0.5, 0.5, 0.5]}
     ]}
  ]
}
''')
    r = run(sv, 'render', 'ctl/run.json')
    check(r.returncode == 0, 'control file: ' + r.stderr)
    same = ['render', 'series.pvd', '-f', 'smooth', '-r', '24', '--time-steps', '1:2', '--size', '40x30',
            '--range', '-1,1', '--no-store']
    run(sv, *same, '--azimuth', '0', '--shade', '--gradients', 'central', '-o', 'cli_front.exr')
    run(sv, *same, '--frames', '2', '--opacity', '-1:0,1:0.8', '--eye', '2,-2,1.5', '--at', '0.5,0.5,0.5',
        '-o', 'cli_turn.exr')
    for name in ('front_t0001', 'front_t0002', 'turn_t0001_0000', 'turn_t0002_0001'):
        cli = 'cli_' + name + '.exr'
        ctl = 'ctl/' + name + '.exr'
        check(os.path.exists(ctl) and compare(sv, cli, ctl)['max'] == 0, 'control file image %s' % name)
    with open('ctl/broken.json', 'w') as f:
        f.write('{\n  // fine so far\n  "datasets": [\n    {"file": "a.vtu",, }\n  ]\n}\n')
    r = run(sv, 'render', 'ctl/broken.json')
    check(r.returncode == 1 and 'broken.json: line 4' in r.stderr, 'malformed control file: %r' % r.stderr)
    with open('ctl/unknown.json', 'w') as f:
        f.write('{"datasets": [{"file": "../series.pvd", "images": [{"output": "x.png", "field": "smooth", '
                '"sharpness": 3}]}]}')
    r = run(sv, 'render', 'ctl/unknown.json')
    check(r.returncode == 2 and 'sharpness' in r.stderr and 'datasets[0].images[0]' in r.stderr,
          'unknown key in a control file: %r' % r.stderr)
    with open('ctl/empty.json', 'w') as f:
        f.write('{"datasets": []}')
    r = run(sv, 'render', 'ctl/empty.json')
    check(r.returncode == 1 and 'datasets' in r.stderr, 'no datasets: %r' % r.stderr)

    # an orbit
    r = run(sv, *base, '-o', 'orbit.png', '--frames', '3', '--orbit', 'z')
    check(r.returncode == 0 and all(os.path.exists('orbit_%04d.png' % i) for i in range(3)), 'orbit frames')
    check(compare(sv, 'orbit_0000.png', 'a.png')['rmse'] == 0, 'frame 0 of the orbit is not the first view')
    check(compare(sv, 'orbit_0001.png', 'orbit_0002.png')['rmse'] > 0, 'orbit frames are the same')
    # a ParaView preset
    with open('preset.json', 'w') as f:
        json.dump([{'Name': 'p', 'RGBPoints': [-1, 0, 0, 1, 1, 1, 0, 0], 'Points': [-1, 0, 0.5, 0, 1, 0.7, 0.5, 0]}], f)
    r = run(sv, *base[:-4], '--preset', 'preset.json', '-o', 'p.png')
    check(r.returncode == 0, 'preset: ' + r.stderr)
    # rescaled to the range as ParaView does: the same preset over [0, 1] is the picture of it over
    # [-1, 1] (the range), unless --preset-absolute keeps its values
    unit = [{'Name': 'u', 'RGBPoints': [0, 0, 0, 1, 1, 1, 0, 0], 'Points': [0, 0, 0.5, 0, 1, 0.7, 0.5, 0]}]
    with open('unit.json', 'w') as f:
        json.dump(unit, f)
    run(sv, *base[:-4], '--preset', 'unit.json', '-o', 'pu.png')
    run(sv, *base[:-4], '--preset', 'preset.json', '--preset-absolute', '-o', 'pa.png')
    run(sv, *base[:-4], '--preset', 'unit.json', '--preset-absolute', '-o', 'pua.png')
    check(compare(sv, 'pu.png', 'pa.png')['max'] <= 1 / 255 and compare(sv, 'p.png', 'pa.png')['max'] <= 1 / 255 and
          compare(sv, 'pu.png', 'pua.png')['rmse'] > 0.01, 'a preset rescaled to the range')
    # a file of several presets: chosen by name, never the first silently
    with open('many.json', 'w') as f:
        json.dump([{'Name': 'other', 'RGBPoints': [0, 0, 1, 0, 1, 0, 1, 0]}] + unit, f)
    r = run(sv, *base[:-4], '--preset', 'many.json', '-o', 'pm.png')
    check(r.returncode == 2 and 'holds 2 presets (other, u)' in r.stderr, 'several presets, no name: ' + r.stderr)
    r = run(sv, *base[:-4], '--preset', 'many.json', '--preset-name', 'u', '-o', 'pm.png')
    check(r.returncode == 0 and compare(sv, 'pm.png', 'pu.png')['rmse'] == 0, 'a preset by name: ' + r.stderr)
    r = run(sv, *base[:-4], '--preset', 'many.json', '--preset-name', 'v', '-o', 'pm.png')
    check(r.returncode == 2 and "no preset named 'v'" in r.stderr, 'a missing name: ' + r.stderr)
    # an orbit about x turns the up vector too
    r = run(sv, *base, '-o', 'ox.png', '--frames', '4', '--orbit', 'x')
    check(r.returncode == 0, 'orbit about x: ' + r.stderr)
    # errors
    for args, code, words in ((['--size', '0x5'], 2, '--size'), (['--size', '4294967305x9'], 2, '--size'),
                              (['--size', '9x9junk'], 2, '--size'), (['--reference', '--shade'], 2, '--reference'),
                              (['--ray-step', '1e-12'], 1, 'ray step'), (['--eye', '1,2,3'], 2, '--at'),
                              (['--colormap', 'nosuch'], 2, 'viridis'), (['--colormap', 'virdis'], 2, "did you mean 'viridis'"),
                              (['--rnage', '0,1'], 2, 'did you mean --range'), (['-o', 'x.bogus'], 2, 'no image format'),
                              (['--preset', 'missing.json'], 1, 'missing.json'),
                              (['--opacity', '0:0,1'], 2, 'value:opacity'),
                              (['--eye', '0.5,0.5,0.5', '--at', '0.5,0.5,0.5'], 2, 'look-at')):
        r = run(sv, *base, '-o', 'x.png', *args)
        check(r.returncode == code and words in r.stderr, '%s: exit %d, %s' % (args, r.returncode, r.stderr.strip()))
    # no silent blank pictures: a constant field shows (its range widened about the value); an
    # image that comes out as the background alone says so, and why (the one hexahedron below is
    # written here: the generator has no constant field)
    with open('const.vtk', 'w') as f:
        f.write('# vtk DataFile Version 3.0\nconstant\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 8 float\n'
                '0 0 0 1 0 0 1 1 0 0 1 0 0 0 1 1 0 1 1 1 1 0 1 1\nCELLS 1 9\n8 0 1 2 3 4 5 6 7\nCELL_TYPES 1\n12\n'
                'POINT_DATA 8\nSCALARS one float 1\nLOOKUP_TABLE default\n1 1 1 1 1 1 1 1\n')
    cargs = ['render', 'const.vtk', '-f', 'one', '-r', '16', '--size', '48x40', '--no-store']
    r = run(sv, *cargs, '-o', 'const.png')
    run(sv, *cargs, '-o', 'blank.png', '--opacity', '0:0,2:0')
    check(r.returncode == 0 and 'over [0.5, 1.5]' in r.stdout and 'empty' not in r.stderr and
          compare(sv, 'const.png', 'blank.png')['rmse'] > 0.1, 'a constant field: %s %s' % (r.stdout, r.stderr))
    for args, words in ((['--opacity', '0:0,2:0'], 'transparent over every value'),
                        (['--eye', '5,5,5', '--at', '10,10,10'], 'no ray meets the volume'),
                        (['--opacity-unit', '1e9'], 'opacity is too low'),
                        (['--reference', '--eye', '5,5,5', '--at', '10,10,10'], 'camera looks away')):
        r = run(sv, *cargs, '-o', 'empty.png', *args)
        check(r.returncode == 0 and 'empty.png is empty' in r.stderr and words in r.stderr,
              'an empty image with %s: %s' % (args, r.stderr))
    r = run(sv, 'render', 'box.vtu', '-f', 'nothing', '-o', 'x.png', '--no-store')
    check(r.returncode == 1 and 'nothing' in r.stderr, 'missing field: ' + r.stderr)
    r = run(sv, 'compare', 'a.png', 'orbit.png')
    check(r.returncode == 1, 'compare with a missing file')
    print('%d failures' % len(failures))
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
