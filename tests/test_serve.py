#!/usr/bin/python3
"""supervox serve as a client meets it, on 127.0.0.1 only: the API's images are `supervox render`'s
for the same options (1 and 3 ranks), datasets are described, volumes stay resident, bad requests
get a 4xx with a JSON {error, where}, a token is required when set and beyond loopback, SIGTERM
stops the server cleanly. Every server is bounded in time and stopped by the test.

usage: test_serve.py SUPERVOX MPIEXEC WORKDIR
"""
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request

failures = []
checks = [0]


def check(cond, msg):
    checks[0] += 1
    if not cond:
        failures.append(msg)
        print('FAIL', msg, file=sys.stderr)
    return cond


def run(*args, **kw):
    return subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=300, **kw)


def compare(sv, a, b):
    r = run(sv, 'compare', a, b, '--json')
    if not check(r.returncode == 0, 'compare %s %s: %s' % (a, b, r.stderr)):
        return {'rmse': 1, 'max': 1}
    return json.loads(r.stdout)


class Server:
    """A supervox serve process on 127.0.0.1 and a port of its choosing; killed if it outlives the test."""

    def __init__(self, cmd, log, env=None):
        self.log = open(log, 'w+')
        self.p = subprocess.Popen([str(c) for c in cmd], stdout=self.log, stderr=subprocess.STDOUT, env=env,
                                  start_new_session=True)
        self.base = None
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and self.p.poll() is None:
            self.log.seek(0)
            m = re.search(r'listening on (http://127\.0\.0\.1:\d+)/', self.log.read())
            if m:
                self.base = m.group(1)
                break
            time.sleep(0.1)
        check(self.base is not None, 'the server did not start: %s' % self.output())

    def output(self):
        self.log.seek(0)
        return self.log.read()

    def request(self, path, body=None, headers=None, method=None):
        """(status, headers, bytes) of one request."""
        data = body.encode() if isinstance(body, str) else body
        req = urllib.request.Request(self.base + path, data=data, headers=headers or {}, method=method)
        try:
            with urllib.request.urlopen(req, timeout=120) as r:
                return r.status, dict(r.headers), r.read()
        except urllib.error.HTTPError as e:
            return e.code, dict(e.headers), e.read()

    def render(self, name, body, **kw):
        status, headers, data = self.request('/api/render', json.dumps(body), **kw)
        if check(status == 200 and data[:8] == b'\x89PNG\r\n\x1a\n', 'render %s: %d %s' % (name, status, data[:300])):
            with open(name, 'wb') as f:
                f.write(data)
        return status, headers

    def stop(self, ranks=False):
        """SIGTERM: the exit status and what it printed. With ranks, to the launcher's children (the
        ranks, which stop together); mpiexec itself exits 1 when signalled, whatever its ranks do."""
        if self.p.poll() is None:
            kids = run('pgrep', '-P', self.p.pid).stdout.split() if ranks else []
            for k in kids:
                os.kill(int(k), signal.SIGTERM)
            if not kids:
                os.killpg(self.p.pid, signal.SIGTERM)
        try:
            self.p.wait(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(self.p.pid, signal.SIGKILL)
            self.p.wait()
            check(False, 'the server did not stop on SIGTERM')
        return self.p.returncode, self.output()


def error_of(status, data, want, what):
    """A 4xx answer with a JSON {error, where}."""
    try:
        j = json.loads(data)
    except ValueError:
        j = {}
    check(status == want and 'error' in j and 'where' in j, '%s: want %d with {error, where}, got %d %s' %
          (what, want, status, data[:300]))
    return j.get('error', '')


VIEW = {'field': 'smooth', 'size': [160, 120], 'azimuth': 40, 'elevation': 25, 'opacity': '-1:0,0:0,0.5:0.3,1:0.8',
        'range': [-1, 1], 'opacity-unit': 0.1}


def cli_args(view):
    """The render command's options for a request's keys."""
    out = []
    for k, v in view.items():
        if v is True:
            out.append('--' + k)
        elif isinstance(v, list):
            out.append('--%s=%s' % (k, ('x' if k == 'size' else ',').join(str(x) for x in v)))
        else:
            out.append('--%s=%s' % (k, v))
    return out


def same_grids(a, b):
    """The largest difference between the first grids of two .vdb files, voxel by voxel over
    the first's active box, and whether their voxel sizes and active counts agree (pyopenvdb,
    OpenVDB's own Python reader)."""
    import numpy as np
    import pyopenvdb as vdb
    ga, gb = vdb.readAll(a)[0][0], vdb.readAll(b)[0][0]
    lo, hi = ga.evalActiveVoxelBoundingBox()
    shape = tuple(h - l + 1 for l, h in zip(lo, hi))
    x, y = np.zeros(shape, np.float32), np.zeros(shape, np.float32)
    ga.copyToArray(x, ijk=lo)
    gb.copyToArray(y, ijk=lo)
    same = ga.activeVoxelCount() == gb.activeVoxelCount() and ga.transform.voxelSize() == gb.transform.voxelSize()
    return same, float(np.abs(x - y).max())


def check_grid(s, sv, name):
    """GET volume.vdb of box against `supervox export` of the same volume."""
    status, headers, data = s.request('/api/datasets/box/volume.vdb?field=smooth')
    if not check(status == 200 and data[:4] == b' BDV' and 'box_smooth_t0.vdb' in headers.get('Content-Disposition', ''),
                 'volume.vdb: %d %s %s' % (status, headers.get('Content-Disposition'), data[:60])):
        return
    with open(name, 'wb') as f:
        f.write(data)
    try:
        same, diff = same_grids(name, 'cli_box.vdb')
        check(same and diff == 0, '%s against supervox export: same shape %s, largest difference %g' % (name, same, diff))
    except ImportError:
        print('pyopenvdb missing: the grid is not compared voxel by voxel')


def main():
    sv, mpiexec, work = sys.argv[1], sys.argv[2], os.path.abspath(sys.argv[3])
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    os.chdir(work)
    run(sv, 'gen', '--shape', 'box', '--cells', '12000', '-o', 'box.vtu')
    run(sv, 'gen', '--shape', 'box', '--cells', '6000', '--steps', '2', '-o', 'series.pvd')
    with open('serve.json', 'w') as f:
        f.write('''{
  // the test's server: two datasets, a small store, small limits
  "listen": "127.0.0.1:0",
  "store": "store",
  "memory": "256M",
  "limits": {"body": 4096, "side": 1024, "pixels": 400000},
  "datasets": {
    "box": {"file": "box.vtu", "field": "smooth", "resolution": 40, "gradients": "central"},
    "series": {"file": "series.pvd", "field": "blob", "resolution": [32, 32, 32]}
  }
}''')
    ANNOTATED = dict(VIEW, outline=True, axes=True, title='Box')
    # surfaces in the volume: a translucent isosurface and an opaque slice coloured by another field
    SURFACES = dict(VIEW, isosurface='smooth:0.5', slice='plane:0.5,0.5,0.4,0,0,1', **{'color-by': 'blob'})
    for k, v in (('box', VIEW), ('shaded', dict(VIEW, shade=True)), ('annotated', ANNOTATED),
                 ('surfaces', SURFACES), ('translucent', dict(VIEW, isosurface='smooth:-0.5,0.5',
                                                              **{'surface-opacity': 0.5}))):
        r = run(sv, 'render', 'box.vtu', '-r', '40', '--gradients', 'central', '--no-store', *cli_args(v), '-o',
                'cli_%s.png' % k)
        check(r.returncode == 0, 'render %s: %s' % (k, r.stderr))
    PRESET = [{'Name': 'two', 'RGBPoints': [-1, 0, 0, 1, 0, 1, 1, 1, 1, 1, 0, 0],
               'Points': [-1, 0, 0.5, 0, 0, 0.1, 0.5, 0, 1, 0.9, 0.5, 0]}]
    with open('preset.json', 'w') as f:
        json.dump(PRESET, f)
    preset_view = {k: v for k, v in VIEW.items() if k != 'opacity'}
    r = run(sv, 'render', 'box.vtu', '-r', '40', '--gradients', 'central', '--no-store', *cli_args(preset_view),
            '--preset', 'preset.json', '-o', 'cli_preset.png')
    check(r.returncode == 0, 'render with a preset: %s' % r.stderr)
    r = run(sv, 'render', 'box.vtu', '-r', '40', '--gradients', 'central', '--no-store', *cli_args(VIEW), '-o',
            'cli_box.exr')
    check(r.returncode == 0, 'render exr: %s' % r.stderr)
    r = run(sv, 'export', 'box.vtu', '-f', 'smooth', '-r', '40', '--gradients', 'central', '--no-store', '-o',
            'cli_box.vdb')
    check(r.returncode == 0, 'export: %s' % r.stderr)
    r = run(sv, 'render', 'series.pvd', '-f', 'blob', '-r', '32', '--step', '1', '--no-store', '--size', '96x96',
            '-o', 'cli_series1.png')
    check(r.returncode == 0, 'render series step 1: %s' % r.stderr)

    # ---- one process ----
    s = Server([sv, 'serve', 'serve.json'], 'serve1.log')
    if s.base:
        status, _, data = s.request('/api/health')
        check(status == 200 and json.loads(data)['status'] == 'ok', 'health: %d %s' % (status, data))
        status, _, data = s.request('/api/datasets')
        names = [d['name'] for d in json.loads(data)['datasets']] if status == 200 else []
        check(names == ['box', 'series'], 'datasets: %s' % names)
        status, _, data = s.request('/api/datasets/box')
        info = json.loads(data) if status == 200 else {}
        mesh = json.loads(run(sv, 'info', 'box.vtu', '--json').stdout)
        check(info.get('cells') == mesh['cells'] and info.get('points') == mesh['points'] and
              info.get('bounds') == mesh['bounds'], 'describe box: %s against info %s' % (data[:300], mesh['cells']))
        fields = {f['name']: f for f in info.get('fields', [])}
        check('smooth' in fields and abs(fields['smooth']['range'][0] + 1) < 0.05 and
              abs(fields['smooth']['range'][1] - 1) < 0.05, 'describe box: smooth range %s' % fields.get('smooth'))
        status, _, data = s.request('/api/datasets/series')
        check(status == 200 and json.loads(data).get('steps') == 2, 'describe series: %s' % data[:200])

        _, h1 = s.render('api_box.png', dict(VIEW, dataset='box'))
        c = compare(sv, 'cli_box.png', 'api_box.png')
        check(c['max'] <= 1 / 255, 'POST /api/render against supervox render: max %g' % c['max'])
        check(h1.get('X-Supervox-Origin') in ('resampled', 'store'), 'first render origin %s' % h1.get('X-Supervox-Origin'))
        # the issue's own example form: opacity as points
        s.render('api_points.png', dict(VIEW, dataset='box', opacity=[[-1, 0], [0, 0], [0.5, 0.3], [1, 0.8]]))
        check(compare(sv, 'api_box.png', 'api_points.png')['rmse'] == 0, 'opacity as points is not opacity as text')
        status, _, data = s.request('/api/datasets/box')
        stored = json.loads(data).get('stored', []) if status == 200 else []
        check(any(e.get('field') == 'smooth' and e.get('lattice') == [40, 40, 40] and e.get('bytes', 0) > 0
                  for e in stored), 'what the store holds of box: %s' % stored)
        _, h2 = s.render('api_box2.png', dict(VIEW, dataset='box', azimuth=120))
        check(h2.get('X-Supervox-Origin') == 'resident', 'a new viewpoint: origin %s' % h2.get('X-Supervox-Origin'))
        _, _ = s.render('api_shaded.png', dict(VIEW, dataset='box', shade=True))
        c = compare(sv, 'cli_shaded.png', 'api_shaded.png')
        check(c['max'] <= 1 / 255, 'shaded against supervox render: max %g' % c['max'])
        s.render('api_annotated.png', dict(ANNOTATED, dataset='box'))
        c = compare(sv, 'cli_annotated.png', 'api_annotated.png')
        check(c['max'] <= 1 / 255 and compare(sv, 'cli_box.png', 'cli_annotated.png')['max'] > 0.5,
              'outline, axes and title against supervox render: max %g' % c['max'])
        q = '&'.join('%s=%s' % (k, ('x' if k == 'size' else ',').join(map(str, v)) if isinstance(v, list) else v)
                     for k, v in VIEW.items())
        status, _, data = s.request('/api/render?dataset=box&' + q)
        if check(status == 200, 'GET /api/render: %d %s' % (status, data[:200])):
            with open('api_get.png', 'wb') as f:
                f.write(data)
            check(compare(sv, 'api_box.png', 'api_get.png')['rmse'] == 0, 'GET and POST differ')
        _, h3 = s.render('api_series1.png', {'dataset': 'series', 'step': 1, 'size': [96, 96]})
        c = compare(sv, 'cli_series1.png', 'api_series1.png')
        check(c['max'] <= 1 / 255, 'series step 1 against supervox render: max %g' % c['max'])
        _, h4 = s.render('api_series0.png', {'dataset': 'series', 'step': 0, 'size': [96, 96]})
        check(h4.get('X-Supervox-Origin') == 'gathered', 'another step of a mapped mesh: origin %s' %
              h4.get('X-Supervox-Origin'))

        # formats and an interactive frame: a quarter of the samples, close to the still frame
        def raw(name, body):
            status, headers, data = s.request('/api/render', json.dumps(body))
            with open(name, 'wb') as f:
                f.write(data)
            return status, headers, data
        status, hj, data = raw('api_box.jpg', dict(VIEW, dataset='box', format='jpeg'))
        check(status == 200 and hj.get('Content-Type') == 'image/jpeg' and data[:3] == b'\xff\xd8\xff',
              'jpeg: %d %s' % (status, hj.get('Content-Type')))
        c = compare(sv, 'api_box.png', 'api_box.jpg')
        check(c['rmse'] < 0.02, 'jpeg against the png: rmse %g' % c['rmse'])
        status, he, data = raw('api_box.exr', dict(VIEW, dataset='box', format='exr'))
        check(status == 200 and he.get('Content-Type') == 'image/x-exr' and data[:4] == b'\x76\x2f\x31\x01',
              'exr: %d %s' % (status, he.get('Content-Type')))
        check(compare(sv, 'cli_box.exr', 'api_box.exr')['rmse'] == 0, 'exr against supervox render -o .exr')
        status, hi, data = raw('api_interactive.png', dict(VIEW, dataset='box', quality='interactive'))
        still = int(h1.get('X-Supervox-Samples', 0))
        fast = int(hi.get('X-Supervox-Samples', 0)) if status == 200 else -1
        check(status == 200 and hi.get('X-Supervox-Quality') == 'interactive' and
              hi.get('X-Supervox-Rendered-Size') == '80x60' and 0 < fast <= still / 4,
              'interactive: %d, %s, %s samples against %d still' % (status, hi.get('X-Supervox-Rendered-Size'), fast, still))
        check(hi.get('X-Supervox-Display-Size') == '160x120', 'interactive display size %s' %
              hi.get('X-Supervox-Display-Size'))
        # it is the still frame of half the size a side, twice the step (the lattice's spacing 1/39)
        # and image tolerance 0.01; a request's own image-tolerance wins
        half = dict(VIEW, dataset='box', size=[80, 60], **{'ray-step': 2 * (1.0 / 39)})
        s.render('api_half.png', dict(half, **{'image-tolerance': 0.01}))
        c = compare(sv, 'api_half.png', 'api_interactive.png')
        check(c['max'] <= 1 / 255, 'the interactive frame against the half-size still one: max %g' % c['max'])
        s.render('api_half_full.png', half)
        raw('api_interactive_full.png', dict(VIEW, dataset='box', quality='interactive', **{'image-tolerance': 0}))
        c = compare(sv, 'api_half_full.png', 'api_interactive_full.png')
        check(c['max'] <= 1 / 255, 'an interactive frame with image-tolerance 0 against the still one: max %g' % c['max'])
        c = compare(sv, 'api_half_full.png', 'api_interactive.png')
        check(0 < c['rmse'] <= 0.01, 'the refined interactive frame against every pixel: %s' % c)

        # an interactive frame of a small request leaves its scalar bar to the still frame
        status, _, _ = raw('api_small_bar.png', dict(VIEW, dataset='box', size=[64, 64], quality='interactive',
                                                      **{'scalar-bar': True}))
        check(status == 200, 'a small interactive frame with a scalar bar: %d' % status)
        # a blank picture says why; a picture that shows says nothing
        status, hb, _ = raw('api_blank.png', dict(VIEW, dataset='box', opacity='-1:0,1:0'))
        check(status == 200 and 'transparent' in hb.get('X-Supervox-Empty', '') and
              'X-Supervox-Empty' not in h1, 'an empty picture: %d %s' % (status, hb.get('X-Supervox-Empty')))
        renders_extra = 6  # the small interactive frame, the blank one, the annotated one, three with surfaces

        # a ParaView preset inline: the picture of the same preset as a file
        s.render('api_preset.png', dict(preset_view, dataset='box', preset=PRESET))
        c = compare(sv, 'cli_preset.png', 'api_preset.png')
        check(c['max'] <= 1 / 255, 'an inline preset against --preset FILE: max %g' % c['max'])
        status, _, data = s.request('/api/render', json.dumps({'dataset': 'box', 'preset': {'RGBPoints': [0, 1]}}))
        err = error_of(status, data, 400, 'a broken inline preset')
        check('inline preset' in err and '/tmp' not in err, 'a broken preset is named as the request\'s: %s' % err)
        leftovers = [f for f in os.listdir(os.environ.get('TMPDIR', '/tmp')) if f.startswith('supervox-preset-')]
        check(not leftovers, 'inline presets left behind: %s' % leftovers)

        # bad requests: 4xx with {error, where}, never a crash
        bad = [('not JSON', 'nope', 400), ('an array', '[1]', 400), ('no dataset', '{"field": "smooth"}', 400),
               ('unknown dataset', '{"dataset": "nosuch"}', 404),
               ('a path as dataset', '{"dataset": "../box.vtu"}', 404),
               ('unknown key', '{"dataset": "box", "bogus": 1}', 400),
               ('a preset file', '{"dataset": "box", "preset": "/etc/passwd"}', 400),
               ('help', '{"dataset": "box", "help": true}', 400),
               ('NaN eye', '{"dataset": "box", "eye": "nan,0,0", "at": [0, 0, 0]}', 400),
               ('absurd size', '{"dataset": "box", "size": [100000, 2]}', 400),
               ('over the limits', '{"dataset": "box", "size": [1000, 1000]}', 400),
               ('an endless ray step', '{"dataset": "box", "ray-step": 1e-12}', 400),
               ('a prefix naming a file', '{"dataset": "box", "p": "/etc/passwd"}', 400),
               ('a key with a value', '{"dataset": "box", "preset=/etc/passwd": true}', 400),
               ('a prefix of help', '{"dataset": "box", "he": true}', 400),
               ('short options in a value', '{"dataset": "box", "shade": "-zq"}', 400),
               ('unknown field', '{"dataset": "box", "field": "nosuch"}', 404),
               ('step beyond', '{"dataset": "series", "step": 7}', 400),
               ('format', '{"dataset": "box", "format": "gif"}', 400),
               ('quality', '{"dataset": "box", "quality": "best"}', 400),
               ('opacity', '{"dataset": "box", "opacity": "x:y"}', 400),
               ('too big a body', '{"dataset": "box", "pad": "%s"}' % ('x' * 5000), 413)]
        for what, body, want in bad:
            status, _, data = s.request('/api/render', body)
            err = error_of(status, data, want, what)
            if what == 'unknown field':
                check('nosuch' in err and 'smooth' in err, 'unknown field: the message names it and the fields: %s' % err)
        check_grid(s, sv, 'served.vdb')
        status, _, data = s.request('/api/datasets/nosuch/volume.vdb')
        error_of(status, data, 404, 'volume.vdb of no dataset')
        # a surface as glTF: the bytes `supervox surface` writes for the same options
        run(sv, 'surface', 'box.vtu', '--isosurface', 'smooth:0.5', '--color-by', 'blob', '-o', 'cli_surface.glb')
        status, hs, data = s.request('/api/datasets/box/surface.glb?isosurface=smooth:0.5&color-by=blob')
        with open('cli_surface.glb', 'rb') as f:
            want = f.read()
        check(status == 200 and hs.get('Content-Type') == 'model/gltf-binary' and data == want and
              int(hs.get('X-Supervox-Triangles', 0)) > 0,
              'surface.glb against supervox surface: %d, %d bytes (want %d)' % (status, len(data), len(want)))
        # the cells kept for the next request: another isovalue (its interval structure built now)
        # and a third, each the command's bytes
        for value in ('0.3', '-0.2'):
            run(sv, 'surface', 'box.vtu', '--isosurface', 'smooth:' + value, '--color-by', 'blob', '-o', 'cli_s.glb')
            status, _, data = s.request('/api/datasets/box/surface.glb?isosurface=smooth:%s&color-by=blob' % value)
            with open('cli_s.glb', 'rb') as f:
                check(status == 200 and data == f.read(), 'surface.glb at %s (cells kept) against the command' % value)
        # the interval structure built at the second isovalue is in the store for later runs: listed
        # as a surface index and verified
        r = run(sv, 'store', 'ls', '--store', 'store', '--json')
        kinds = [e.get('kind') for e in json.loads(r.stdout)] if r.returncode == 0 else []
        v = run(sv, 'store', 'verify', '--store', 'store')
        check(kinds.count('surface index') == 1 and v.returncode == 0 and '1 surface indexes checked, 0 damaged' in v.stdout,
              'the server\'s interval structure in the store: %s; %s' % (kinds, v.stdout[-200:]))
        status, _, data = s.request('/api/datasets/box/surface.glb?slice=plane:0.5,0.5,0.5,0,0,1')
        check(status == 200 and data[:4] == b'glTF', 'a slice as glTF: %d %s' % (status, data[:60]))
        # a step of a series: that step's surface, as the command gives it
        run(sv, 'surface', 'series.pvd', '--isosurface', 'blob:0.3', '--step', '1', '-o', 'cli_step1.glb')
        status, _, data = s.request('/api/datasets/series/surface.glb?isosurface=blob:0.3&step=1')
        status0, _, data0 = s.request('/api/datasets/series/surface.glb?isosurface=blob:0.3&step=0')
        with open('cli_step1.glb', 'rb') as f:
            want1 = f.read()
        check(status == 200 and status0 == 200 and data == want1 and data != data0,
              'surface.glb of step 1: %d %d, the command\'s %s, step 0\'s differs %s' % (status, status0, data == want1,
                                                                                   data != data0))
        for query, want_status, what in (('?isosurface=blob:0.3&step=-1', 400, 'a negative step'),
                                         ('?isosurface=blob:0.3&step=1.5', 400, 'a fractional step')):
            status, _, data = s.request('/api/datasets/series/surface.glb' + query)
            error_of(status, data, want_status, 'surface.glb, ' + what)
        for query, want_status, what in (('', 400, 'no surface named'), ('?isosurface=smooth', 400, 'a bad isosurface'),
                                         ('?isosurface=nosuch:1', 404, 'an unknown field'),
                                         ('?isosurface=smooth:9', 404, 'an empty surface'),
                                         ('?slice=cube:1', 400, 'a bad slice')):
            status, _, data = s.request('/api/datasets/box/surface.glb' + query)
            error_of(status, data, want_status, 'surface.glb, ' + what)
        # surfaces drawn in a render request: the command's picture; made once, drawn again from
        # another viewpoint; a request's errors said
        _, h = s.render('api_surfaces.png', dict(SURFACES, dataset='box'))
        c = compare(sv, 'cli_surfaces.png', 'api_surfaces.png')
        check(c['max'] <= 1 / 255 and compare(sv, 'cli_box.png', 'cli_surfaces.png')['max'] > 0.3 and
              int(h.get('X-Supervox-Surface-Triangles', 0)) > 0 and float(h.get('X-Supervox-Surface-Seconds', 0)) > 0,
              'surfaces against supervox render: max %g, headers %s' % (c['max'], h))
        _, h = s.render('api_surfaces2.png', dict(SURFACES, dataset='box', azimuth=120))
        check(float(h.get('X-Supervox-Surface-Seconds', 1)) == 0 and
              h.get('X-Supervox-Surface-Triangles') == h.get('X-Supervox-Surface-Triangles'),
              'another viewpoint extracts the surfaces again: %s' % h)
        s.render('api_translucent.png', dict(VIEW, dataset='box', isosurface='smooth:-0.5,0.5',
                                             **{'surface-opacity': 0.5}))
        c = compare(sv, 'cli_translucent.png', 'api_translucent.png')
        check(c['max'] <= 1 / 255, 'translucent isosurfaces against supervox render: max %g' % c['max'])
        for body, want_status, what in (({'isosurface': 'nosuch:1'}, 404, 'an isosurface of no field'),
                                        ({'isosurface': 'smooth'}, 400, 'an isosurface without values'),
                                        ({'slice': 'cube:1'}, 400, 'a bad slice'),
                                        ({'surface-only': True}, 400, 'surface-only without a surface'),
                                        ({'isosurface': 'smooth:0.5', 'surface-opacity': 0}, 400, 'opacity 0')):
            status, _, data = s.request('/api/render', json.dumps(dict(body, dataset='box')))
            err = error_of(status, data, want_status, 'render, ' + what)
            if want_status == 404:
                check('nosuch' in err, 'the unknown field named: %s' % err)
        status, _, data = s.request('/api/datasets/box/volume.vdb?field=nosuch')
        error_of(status, data, 404, 'volume.vdb of no field')
        status, _, data = s.request('/api/datasets/box/volume.vdb?dataset=series&dataset=series&field=smooth')
        if check(status == 200, 'volume.vdb of box with dataset=series in the query: %d' % status):
            with open('served_dup.vdb', 'wb') as f:
                f.write(data)
            try:
                same, diff = same_grids('served_dup.vdb', 'cli_box.vdb')
                check(same and diff == 0, 'the query\'s dataset won over the path\'s: %s %g' % (same, diff))
            except ImportError:
                pass
        status, _, data = s.request('/api/datasets/..%2Fbox.vtu')
        error_of(status, data, 404, 'a path in the URL')
        status, _, data = s.request('/api/nothing')
        error_of(status, data, 404, 'an unknown resource')
        status, _, data = s.request('/api/health', '{}', method='POST')
        error_of(status, data, 405, 'POST /api/health')
        # latest wins within a session: while a slow picture renders, three requests of one session
        # queue; the first two are answered 409, the newest is rendered; requests without a session
        # are never dropped
        import threading
        results = {}

        def fire(key, body, headers):
            results[key] = s.request('/api/render', json.dumps(body), headers=headers)[0]
        slow = threading.Thread(target=fire, args=('slow', dict(VIEW, dataset='box', size=[600, 600],
                                                                **{'ray-step': 0.0002}), {}))
        slow.start()
        time.sleep(0.3)
        drag = []
        for k in range(3):
            t = threading.Thread(target=fire, args=('drag%d' % k, dict(VIEW, dataset='box', azimuth=10 * k),
                                                    {'X-Session': 'user-1'}))
            t.start()
            drag.append(t)
            time.sleep(0.05)
        plain = threading.Thread(target=fire, args=('plain', dict(VIEW, dataset='box'), {}))
        plain.start()
        for t in [slow, plain] + drag:
            t.join(120)
        check(results.get('slow') == 200 and results.get('plain') == 200 and results.get('drag2') == 200,
              'latest wins: the slow, the newest and the sessionless requests are rendered: %s' % results)
        check(results.get('drag0') == 409 and results.get('drag1') == 409,
              'latest wins: the older requests of the session are answered 409: %s' % results)
        status, _, data = s.request('/api/colormaps')
        maps = {m['name']: m['points'] for m in json.loads(data)['colormaps']} if status == 200 else {}
        check('viridis' in maps and len(maps['viridis'][0]) == 4, 'colormaps: %s' % list(maps))
        hist = fields.get('smooth', {}).get('histogram', [])
        check(len(hist) == 64 and sum(hist) == mesh['points'], 'smooth histogram: %d bins, %d of %d points' %
              (len(hist), sum(hist), mesh['points']))
        _, h5 = s.render('api_after.png', dict(VIEW, dataset='box'))  # still serving after all that
        check(compare(sv, 'api_box.png', 'api_after.png')['rmse'] == 0, 'the picture moved after bad requests')
        status, _, data = s.request('/api/stats')
        st = json.loads(data) if status == 200 else {}
        renders_ok = sum(1 for k, v in results.items() if v == 200) + 15 + renders_extra  # and the other renders above
        check(st.get('renders') == renders_ok and st['answers']['4xx'] >= len(bad) and st['superseded'] == 2 and
              st['volumes']['resident'] >= 5 and 0 < st['render_seconds']['p50'] <= st['render_seconds']['max'] and
              st['resident']['bytes'] > 0 and st['in_flight'] == 0, 'stats: %s (want %d renders)' % (data, renders_ok))
        status, headers, data = s.request('/metrics')
        text = data.decode()
        m = dict(re.findall(r'^(supervox_[a-z_]+(?:\{[^}]*\})?) ([0-9.e+-]+)$', text, re.M))
        check(status == 200 and headers.get('Content-Type', '').startswith('text/plain') and
              float(m.get('supervox_requests_total{class="2xx"}', -1)) >= renders_ok and
              float(m.get('supervox_superseded_total', -1)) == 2 and float(m.get('supervox_resident_bytes', 0)) > 0,
              '/metrics: %s' % text[:600])
        code, out = s.stop()
        check(code == 0 and 'stopped after' in out, 'SIGTERM: exit %s, %s' % (code, out[-300:]))

    # ---- kill -9 while the first request resamples and writes the store: the store stays clean ----
    import threading
    for delay in (0.05, 0.3, 0.8):
        with open('kill.json', 'w') as f:
            json.dump({'listen': '127.0.0.1:0', 'store': 'store_kill',
                       'datasets': {'box': {'file': 'box.vtu', 'field': 'smooth', 'resolution': 64}}}, f)
        s = Server([sv, 'serve', 'kill.json'], 'serve_kill.log')
        if s.base:
            t = threading.Thread(target=lambda: s.request('/api/render', json.dumps(dict(VIEW, dataset='box'))))
            t.daemon = True
            t.start()
            time.sleep(delay)
            os.killpg(s.p.pid, signal.SIGKILL)
            s.p.wait()
            t.join(30)
        r = run(sv, 'store', 'verify', '--store', 'store_kill')
        check(r.returncode == 0, 'store verify after kill -9 at %g s: %d %s %s' % (delay, r.returncode, r.stdout, r.stderr))

    # ---- a token; beyond loopback only with one ----
    s = Server([sv, 'serve', 'box.vtu', '--field', 'smooth', '-r', '24', '--no-store', '--listen', '127.0.0.1:0',
                '--token', 's3cret'], 'serve_token.log')
    if s.base:
        status, _, data = s.request('/api/health')
        error_of(status, data, 401, 'no token')
        status, _, data = s.request('/api/health', headers={'Authorization': 'Bearer wrong'})
        error_of(status, data, 401, 'a wrong token')
        status, _, _ = s.request('/api/health', headers={'Authorization': 'Bearer s3cret'})
        check(status == 200, 'the token: %d' % status)
        s.stop()
    r = run(sv, 'serve', 'box.vtu', '--listen', '0.0.0.0:0', '--no-store')
    check(r.returncode == 2 and 'token' in r.stderr, 'beyond loopback without a token: %d %s' % (r.returncode, r.stderr))
    for cfg, want in (('{"datasets": {}}', 'datasets'), ('{"datasets": {"a/b": {"file": "box.vtu"}}}', 'name'),
                      ('{"listen": "127.0.0.1:99999", "datasets": {"b": {"file": "box.vtu"}}}', 'listen'),
                      ('{"datasets": {"b": {"file": "box.vtu", "colour": 1}}}', 'colour'),
                      ('{"datasets": {"b": {"file": "box.vtu"}}, "extra": 1}', 'extra')):
        with open('bad.json', 'w') as f:
            f.write(cfg)
        r = run(sv, 'serve', 'bad.json')
        check(r.returncode == 2 and want in r.stderr, 'configuration %s: %d %s' % (cfg, r.returncode, r.stderr))

    # ---- three ranks: rank 0 answers, every rank renders ----
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT='1', OMPI_ALLOW_RUN_AS_ROOT_CONFIRM='1', OMPI_MCA_rmaps_base_oversubscribe='1')
    s = Server([mpiexec, '--oversubscribe', '-n', '3', sv, 'serve', 'serve.json'], 'serve3.log', env=env)
    if s.base:
        status, _, data = s.request('/api/health')
        check(status == 200 and json.loads(data)['ranks'] == 3, 'health at 3 ranks: %s' % data)
        for k, v in (('box', VIEW), ('shaded', dict(VIEW, shade=True)), ('annotated', ANNOTATED),
                     ('surfaces', SURFACES)):
            _, h = s.render('api3_%s.png' % k, dict(v, dataset='box'))
            check(h.get('X-Supervox-Ranks') == '3', 'ranks header %s' % h.get('X-Supervox-Ranks'))
            c = compare(sv, 'cli_%s.png' % k, 'api3_%s.png' % k)
            check(c['max'] <= 1 / 255, '%s at 3 ranks against one process: max %g' % (k, c['max']))
        s.render('api3_series1.png', {'dataset': 'series', 'step': 1, 'size': [96, 96]})
        c = compare(sv, 'cli_series1.png', 'api3_series1.png')
        check(c['max'] <= 1 / 255, 'series step 1 at 3 ranks: max %g' % c['max'])
        status, _, data = s.request('/api/render', '{"dataset": "box", "field": "nosuch"}')
        error_of(status, data, 404, 'unknown field at 3 ranks')
        check_grid(s, sv, 'served3.vdb')
        s.render('api3_after.png', dict(VIEW, dataset='box'))
        check(compare(sv, 'api3_box.png', 'api3_after.png')['rmse'] == 0, 'the ranks went on after a failure')
        code, out = s.stop(ranks=True)
        check(code == 0 and 'stopped after' in out, 'SIGTERM at 3 ranks: exit %s, %s' % (code, out[-300:]))
    s = Server([mpiexec, '--oversubscribe', '-n', '3', sv, 'serve', 'serve.json', '--compositing', 'binary-swap',
                '--no-store'], 'serve3_swap.log', env=env)
    if s.base:
        s.render('api3_swap.png', dict(VIEW, dataset='box'))
        c = compare(sv, 'cli_box.png', 'api3_swap.png')
        check(c['max'] <= 1 / 255, 'binary swap at 3 ranks against one process: max %g' % c['max'])
        s.stop(ranks=True)

    print('%d checks, %d failure(s)' % (checks[0], len(failures)))
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
