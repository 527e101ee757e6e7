#!/usr/bin/python3
"""The supervox command as a user meets it: help, info (text and JSON), probe, gen, and the
errors and exit codes for bad input (0 success, 1 failure, 2 usage).

usage: test_cli.py SUPERVOX FIXTURES WORKDIR
"""
import json
import math
import os
import subprocess
import sys

failures = []


def fail(msg):
    failures.append(msg)
    print('FAIL', msg, file=sys.stderr)


def run(sv, *args, stdin=None):
    return subprocess.run([sv] + list(args), input=stdin, capture_output=True, text=True)


def expect(r, code, label, words=()):
    if r.returncode != code:
        fail('%s: exit %d, want %d; stderr: %s' % (label, r.returncode, code, r.stderr.strip()))
    for w in words:
        if w not in r.stdout + r.stderr:
            fail('%s: output lacks %r: %s' % (label, w, (r.stdout + r.stderr).strip()[:300]))


def linear(shape, p, t=0.0):
    c, L = {'box': ((0.5, 0.5, 0.5), 0.5), 'shell': ((0, 0, 0), 6.371e6),
            'fault': ((4.2e5, 3.915e6, -7500.0), 2e4)}[shape]
    u = [(p[i] - c[i]) / L for i in range(3)]
    return 1 + 2 * u[0] + 3 * u[1] - u[2] + 0.5 * t


def main():
    sv, fixtures, work = (os.path.abspath(a) for a in sys.argv[1:4])
    os.makedirs(work, exist_ok=True)
    os.chdir(work)

    # help
    r = run(sv, '--help')
    expect(r, 0, '--help', ('info', 'probe', 'gen'))
    for cmd in ('info', 'probe', 'gen'):
        expect(run(sv, cmd, '--help'), 0, cmd + ' --help', ('usage: supervox ' + cmd,))
    expect(run(sv, 'gen', '--help'), 0, 'gen --help defaults', ('(default 100000)', '(default box)'))
    expect(run(sv), 2, 'no command')
    expect(run(sv, 'frobnicate'), 2, 'unknown command', ('unknown command',))
    expect(run(sv, 'rendr'), 2, 'a mistyped command', ("did you mean 'render'",))

    # info on a VTK-written fixture
    expected = json.load(open(os.path.join(fixtures, 'expected.json')))
    r = run(sv, 'info', os.path.join(fixtures, 'mixed_appended_raw_zlib.vtu'), '--json')
    expect(r, 0, 'info --json')
    o = json.loads(r.stdout) if r.returncode == 0 else {}
    for k in ('points', 'cells', 'cell_types', 'bounds'):
        if o.get(k) != expected[k]:
            fail('info --json %s: %s, want %s' % (k, o.get(k), expected[k]))
    names = {a['name']: a for a in o.get('point_data', [])}
    if set(names) != {'linear', 'vec', 'tensor'} or names['tensor']['ncomp'] != 9 or len(names['vec']['component_ranges']) != 3:
        fail('info --json point_data: %s' % o.get('point_data'))
    if o.get('quality', {}).get('hidden_cells') != 1:
        fail('info --json: hidden cells %s' % o.get('quality'))
    if o.get('time_steps') != [2.5]:
        fail('info --json time_steps %s' % o.get('time_steps'))
    expect(run(sv, 'info', os.path.join(fixtures, 'mixed_legacy_binary.vtk')), 0, 'info text',
           ('points      40', 'hexahedron 4', 'quality'))
    expect(run(sv, 'info', os.path.join(fixtures, 'quadratic.vtu')), 0, 'info quadratic', ('read by corners',))
    r = run(sv, 'info', os.path.join(fixtures, 'mixed_series.pvd'), '--json')
    expect(r, 0, 'info pvd')
    if r.returncode == 0:
        o = json.loads(r.stdout)
        lin = [a for a in o['point_data'] if a['name'] == 'linear'][0]
        # the range covers both steps: step 1 adds 0.5
        r0 = json.loads(run(sv, 'info', os.path.join(fixtures, 'mixed_series_0.vtu'), '--json').stdout)
        l0 = [a for a in r0['point_data'] if a['name'] == 'linear'][0]
        if o['time_steps'] != [0, 0.5] or abs(lin['range'][1] - (l0['range'][1] + 0.5)) > 1e-12:
            fail('info pvd: steps %s range %s vs %s' % (o['time_steps'], lin['range'], l0['range']))

    # info errors
    expect(run(sv, 'info', 'no_such.vtu'), 1, 'info missing file', ('no_such.vtu', 'cannot open'))
    expect(run(sv, 'info'), 2, 'info without file')
    expect(run(sv, 'info', 'a.vtu', '--bogus'), 2, 'info bad option', ('--bogus',))
    with open('garbage.vtu', 'w') as f:
        f.write('<VTKFile type="UnstructuredGrid"><UnstructuredGrid><Piece NumberOfPoints="2"')
    expect(run(sv, 'info', 'garbage.vtu'), 1, 'info garbage', ('garbage.vtu', 'line'))

    # gen: the three shapes, time steps and pieces
    for shape in ('box', 'shell', 'fault'):
        r = run(sv, 'gen', '--shape', shape, '--cells', '3000', '-o', shape + '.vtu')
        expect(r, 0, 'gen ' + shape)
        r = run(sv, 'info', shape + '.vtu', '--json')
        expect(r, 0, 'info ' + shape)
        if r.returncode:
            continue
        o = json.loads(r.stdout)
        if abs(o['cells'] - 3000) > 600 or o['quality']['inverted']['total'] or o['quality']['nonmanifold_faces']:
            fail('gen %s: %s cells, quality %s' % (shape, o['cells'], o['quality']))
        # probe the linear field at cell-free random points through stdin
        b = o['bounds']
        pts = []
        for i in range(50):
            f = [(i * 0.618 + k * 0.27) % 1 for k in range(3)]
            pts.append([b[0] + (b[1] - b[0]) * (0.1 + 0.8 * f[0]), b[2] + (b[3] - b[2]) * (0.1 + 0.8 * f[1]),
                        b[4] + (b[5] - b[4]) * (0.1 + 0.8 * f[2])])
        text = '# x y z\n' + '\n'.join('%.17g %.17g %.17g' % tuple(p) for p in pts) + '\n\n'
        r = run(sv, 'probe', shape + '.vtu', '--field', 'linear', '--points', '-', stdin=text)
        expect(r, 0, 'probe ' + shape)
        vals = r.stdout.split('\n')[:-1]
        if len(vals) != len(pts):
            fail('probe %s: %d lines for %d points' % (shape, len(vals), len(pts)))
            continue
        for p, v in zip(pts, vals):
            if v == 'nan':
                if shape != 'shell':  # the shell has a hole and a faceted outside
                    fail('probe %s: nan at %s' % (shape, p))
                continue
            if abs(float(v) - linear(shape, p)) > 1e-10 * max(1, abs(linear(shape, p))):
                fail('probe %s at %s: %s, want %.17g' % (shape, p, v, linear(shape, p)))
    r = run(sv, 'probe', 'box.vtu', '--field', 'velocity', '--points', '-', stdin='0.5 0.5 0.5\n7 7 7\n')
    expect(r, 0, 'probe vector')
    lines = r.stdout.split('\n')
    if len(lines) < 2 or len(lines[0].split()) != 3 or lines[1] != 'nan nan nan':
        fail('probe vector output: %r' % r.stdout)
    expect(run(sv, 'probe', 'box.vtu', '--field', 'nope', '--points', '-', stdin='0 0 0\n'), 1, 'probe missing field',
           ("'nope'", 'linear'))
    expect(run(sv, 'probe', 'box.vtu', '--field', 'linear', '--points', '-', stdin='0 0 0\n1 2\n'), 1,
           'probe bad points', ('line 2',))
    expect(run(sv, 'probe', 'box.vtu', '--field', 'linear'), 2, 'probe without points')

    r = run(sv, 'gen', '--shape', 'fault', '--cells', '4000', '--steps', '3', '-o', 'series.pvd')
    expect(r, 0, 'gen steps')
    r = run(sv, 'info', 'series.pvd', '--json')
    expect(r, 0, 'info series')
    if r.returncode == 0 and json.loads(r.stdout)['time_steps'] != [0, 1, 2]:
        fail('gen steps: time steps %s' % json.loads(r.stdout)['time_steps'])
    # the linear field moves by 0.5 per step, at a fixed point
    p = '4.1e5 3.91e6 -5000\n'
    vals = []
    for step in range(3):
        r = run(sv, 'probe', 'series.pvd', '--field', 'linear', '--points', '-', '--step', str(step), stdin=p)
        vals.append(float(r.stdout) if r.returncode == 0 else math.nan)
    want = [linear('fault', (4.1e5, 3.91e6, -5000), t) for t in range(3)]
    if any(abs(a - b) > 1e-10 for a, b in zip(vals, want)):
        fail('probe over steps: %s, want %s' % (vals, want))

    r = run(sv, 'gen', '--shape', 'box', '--cells', '3000', '--pieces', '3', '--overlap', '1', '-o', 'pieces.pvtu')
    expect(r, 0, 'gen pieces')
    a = json.loads(run(sv, 'info', 'box.vtu', '--json').stdout)
    b = json.loads(run(sv, 'info', 'pieces.pvtu', '--json').stdout)
    if b['pieces'] != 3 or b['cells'] != a['cells'] or b['points'] != a['points'] or \
            b['skipped']['duplicate_ghost_cells_dropped'] == 0:
        fail('pieces: %s vs %s' % ({k: b[k] for k in ('pieces', 'cells', 'points', 'skipped')},
                                   {k: a[k] for k in ('cells', 'points')}))
    # probing a multi-piece dataset (global ids, overlap) gives the single file's values
    text = '0.31 0.47 0.52\n0.9 0.1 0.77\n'
    one = run(sv, 'probe', 'box.vtu', '--field', 'linear', '--points', '-', stdin=text)
    many = run(sv, 'probe', 'pieces.pvtu', '--field', 'linear', '--points', '-', stdin=text)
    expect(many, 0, 'probe pieces')
    if one.stdout != many.stdout:
        fail('probe pieces: %r vs %r' % (many.stdout, one.stdout))
    # the same options give the same bytes
    run(sv, 'gen', '--shape', 'box', '--cells', '3000', '-o', 'again.vtu')
    if open('box.vtu', 'rb').read() != open('again.vtu', 'rb').read():
        fail('gen is not deterministic')
    run(sv, 'gen', '--shape', 'box', '--cells', '3000', '--encoding', 'ascii', '-o', 'ascii.vtu')
    c = json.loads(run(sv, 'info', 'ascii.vtu', '--json').stdout)
    if c['cells'] != a['cells'] or c['point_data'] != a['point_data']:
        fail('ascii encoding reads back differently')

    # gen errors
    expect(run(sv, 'gen', '--cells', '0', '-o', 'x.vtu'), 2, 'gen 0 cells', ('--cells',))
    expect(run(sv, 'gen', '--cells', 'lots', '-o', 'x.vtu'), 2, 'gen bad number', ('integer',))
    expect(run(sv, 'gen', '--shape', 'torus', '-o', 'x.vtu'), 2, 'gen bad shape', ('torus',))
    expect(run(sv, 'gen', '--steps', '2', '-o', 'x.vtu'), 1, 'gen steps into vtu', ('.pvd',))
    expect(run(sv, 'gen', '--jitter', 'nan', '-o', 'x.vtu'), 2, 'gen nan jitter', ('finite',))
    expect(run(sv, 'gen'), 2, 'gen without output', ('-o',))
    expect(run(sv, 'gen', '-o', '/nonexistent/dir/x.vtu'), 1, 'gen unwritable', ('/nonexistent/dir/x.vtu',))
    if os.path.exists('x.vtu'):
        fail('a failed gen left x.vtu behind')
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
