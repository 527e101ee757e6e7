#!/usr/bin/python3
"""What a hostile review found, as a user meets it (issue 13): outputs that would replace an
input or something other than a regular file are refused and leave it as it was; .pvtu pieces
outside the collection's folder are refused unless allowed; a FIFO given as an input is refused
at once; store entries that are another key's, or debris, are never served; a writer killed
mid-write leaves nothing for long; a ParaView preset of 400 000 points is read in linear time;
absurd options get messages that name the real problem.

usage: test_safety_cli.py SUPERVOX WORKDIR
"""
import json
import os
import shutil
import signal
import stat
import subprocess
import sys
import time

failures = []
HOSTILE = os.path.join(os.path.dirname(os.path.abspath(__file__)), 'fixtures', 'hostile')


def fail(msg):
    failures.append(msg)
    print('FAIL', msg, file=sys.stderr)


def check(cond, msg):
    if not cond:
        fail(msg)


def run(*args, timeout=300):
    try:
        return subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        fail('%s: still running after %d s (blocked?)' % (' '.join(map(str, args)), timeout))
        return subprocess.CompletedProcess(args, -1, '', '')


def refused(r, *words, code=1):
    """r failed with exit `code` and a message holding every word."""
    return r.returncode == code and all(w in r.stderr for w in words)


def content(path):
    with open(path, 'rb') as f:
        return f.read()


def outputs_over_inputs(sv):
    shutil.copy('box.vtu', 'in.vtu')
    before = content('in.vtu')
    os.link('in.vtu', 'hard.vtu')
    os.symlink('in.vtu', 'soft.vtu')
    base = ['-f', 'smooth', '-r', '16', '--no-store']
    for args in (['export', 'in.vtu', *base, '-o', 'in.vtu'],
                 ['resample', 'in.vtu', *base, '--raw', 'in.vtu'],
                 ['export', 'in.vtu', *base, '-o', 'hard.vtu'],
                 ['render', 'soft.vtu', *base, '-o', 'hard.vtu']):
        r = run(sv, *args)
        check(refused(r, 'would replace the input'), '%s: exit %d, %s' % (' '.join(args), r.returncode, r.stderr))
    check(content('in.vtu') == before, 'an output replaced its own input')
    # a piece of a .pvtu, and the .pvtu itself
    run(sv, 'gen', '--shape', 'box', '--cells', '2000', '--pieces', '2', '-o', 'pieces.pvtu')
    piece = 'pieces/pieces_0.vtu'
    before = content(piece)
    r = run(sv, 'export', 'pieces.pvtu', *base, '-o', piece)
    check(refused(r, 'a file of the input pieces.pvtu'), 'export over a piece: %s' % r.stderr)
    r = run(sv, 'partition', 'pieces.pvtu', '--pieces', '2', '-o', 'pieces.pvtu')
    check(refused(r, 'would replace'), 'partition over its input: %s' % r.stderr)
    check(content(piece) == before, 'a piece was replaced')
    run(sv, 'render', 'box.vtu', *base, '--size', '8x8', '-o', 'a.png')
    r = run(sv, 'compare', 'a.png', 'a.png', '--diff', 'a.png')
    check(refused(r, 'would replace the input'), 'compare --diff over an input: %s' % r.stderr)
    with open('self.json', 'w') as f:
        json.dump({'datasets': [{'file': 'box.vtu', 'field': 'smooth', 'no_store': True,
                                 'images': [{'output': 'self.json'}]}]}, f)
    before = content('self.json')
    r = run(sv, 'render', 'self.json')
    check(r.returncode != 0 and 'control file itself' in r.stderr and content('self.json') == before,
          'a control file written over by its own image: %s' % r.stderr)


def non_regular_targets(sv):
    with open('victim.txt', 'w') as f:
        f.write('precious')
    os.symlink('victim.txt', 'planted.png')
    os.mkfifo('pipe.png')
    base = ['render', 'box.vtu', '-f', 'smooth', '-r', '16', '--size', '8x8', '--no-store', '-o']
    for target, kind in (('planted.png', 'symbolic link'), ('pipe.png', 'FIFO'), ('/dev/full', 'device'),
                         ('/dev/null', 'device')):
        r = run(sv, *base, target)
        check(refused(r, kind), '-o %s: exit %d: %s' % (target, r.returncode, r.stderr))
    check(content('victim.txt') == b'precious', 'a link target was written through')
    check(stat.S_ISFIFO(os.lstat('pipe.png').st_mode), 'the FIFO was replaced')
    check(stat.S_ISCHR(os.lstat('/dev/full').st_mode), '/dev/full was replaced')
    # frames into a folder with a dot in its name: numbered in the file's name, not the folder's
    os.makedirs('out.d')
    r = run(sv, *base, 'out.d/frame.png', '--frames', '2')
    check(r.returncode == 0 and os.path.exists('out.d/frame_0001.png'), 'frames in out.d/: %s' % os.listdir('out.d'))
    r = run(sv, *base, 'no_such_folder/x.png')
    check(refused(r, 'no_such_folder') and 'time ' not in r.stdout, 'a missing folder found after the work: %s' % r.stderr)
    # nothing but the outputs asked for is left beside them
    left = [n for n in os.listdir('.') if '.tmp' in n]
    check(not left, 'temporaries left: %s' % left)


def outside_pieces(sv):
    os.makedirs('esc')
    run(sv, 'gen', '--shape', 'box', '--cells', '2000', '--pieces', '2', '-o', 'esc/p.pvtu')
    text = open('esc/p.pvtu').read()
    secret = os.path.abspath('secret.vtu')
    shutil.copy('esc/p/p_0.vtu', secret)
    cases = {'up.pvtu': text.replace('p/p_0.vtu', '../secret.vtu'),
             'abs.pvtu': text.replace('p/p_0.vtu', secret),
             'missing.pvtu': text.replace('p/p_0.vtu', '../no_such_file.vtu'),
             'twice.pvtu': text.replace('p/p_1.vtu', 'p/p_0.vtu'),
             'thrice.pvtu': text.replace('<Piece Source="p/p_1.vtu"/>',
                                         '<Piece Source="p/p_0.vtu"/><Piece Source="./p/x/../p_0.vtu"/>')}
    for name, t in cases.items():
        with open('esc/' + name, 'w') as f:
            f.write(t)
    for name, word in (('up.pvtu', 'outside the folder'), ('abs.pvtu', 'absolute path'),
                       ('missing.pvtu', 'outside the folder'), ('twice.pvtu', 'listed 2 times'),
                       ('thrice.pvtu', 'listed 3 times')):
        for cmd in (['info'], ['render', '-f', 'smooth', '-r', '12', '--size', '8x8', '--no-store', '-o', 'x.png']):
            r = run(sv, cmd[0], 'esc/' + name, *cmd[1:])
            check(refused(r, word), '%s %s: exit %d: %s' % (cmd[0], name, r.returncode, r.stderr))
    # refused alike whether or not the file exists: the message tells nothing about the machine
    a = run(sv, 'info', 'esc/up.pvtu').stderr.replace('secret', 'X')
    b = run(sv, 'info', 'esc/missing.pvtu').stderr.replace('no_such_file', 'X').replace('missing', 'up')
    check(a == b, 'messages differ with existence: %r vs %r' % (a, b))
    for name in ('up.pvtu', 'abs.pvtu'):
        r = run(sv, 'info', 'esc/' + name, '--allow-outside-pieces')
        check(r.returncode == 0 and 'pvtu, 2 piece(s)' in r.stdout, '%s allowed: %s' % (name, r.stderr))
    # links inside the folder lead out of it: refused alike, whether what they reach exists or not
    os.symlink('/', 'esc/root')
    os.makedirs('outside/deep')
    shutil.copy('esc/p/p_0.vtu', 'outside/box.vtu')
    os.symlink('../outside/deep', 'esc/lnk')
    os.symlink('p', 'esc/p2')
    os.link('esc/p/p_1.vtu', 'esc/p/p_1_hard.vtu')
    for source, word in (('root' + secret, 'outside the folder'), ('root/etc/no_such_file', 'outside the folder'),
                         ('lnk/../box.vtu', 'outside the folder'), ('p2/p_1.vtu', 'same file'),
                         ('p/p_1_hard.vtu', 'same file')):
        with open('esc/link.pvtu', 'w') as f:
            f.write(text.replace('p/p_0.vtu', source))
        r = run(sv, 'info', 'esc/link.pvtu')
        check(refused(r, word), 'piece %s: exit %d: %s' % (source, r.returncode, r.stderr))


def fifo_inputs(sv):
    os.mkfifo('in.fifo')
    for args in (['info', 'in.fifo'], ['render', 'in.fifo', '-f', 'smooth', '-o', 'f.png', '--no-store'],
                 ['render', 'box.vtu', '-f', 'smooth', '-r', '12', '--no-store', '--preset', 'in.fifo', '-o', 'f.png']):
        r = run(sv, *args, timeout=60)
        check(refused(r, 'FIFO'), '%s: exit %d: %s' % (' '.join(args), r.returncode, r.stderr))
    # points are a stream: a pipe is read (--points <(...)), a FIFO nobody writes reads as empty
    r = run(sv, 'probe', 'box.vtu', '-f', 'smooth', '--points', 'in.fifo', timeout=60)
    check(r.returncode == 0 and r.stdout == '', 'probe of a FIFO nobody writes: exit %d: %s' % (r.returncode, r.stderr))
    r = subprocess.run(['bash', '-c', '"$0" probe box.vtu -f smooth --points <(echo 0.5 0.5 0.5; echo 0.2 0.3 0.4)', sv],
                       capture_output=True, text=True, timeout=60)
    check(r.returncode == 0 and len(r.stdout.split()) == 2, 'probe of a pipe: exit %d: %r %s' % (r.returncode, r.stdout,
                                                                                           r.stderr))


def big_preset(sv):
    """400 000 points of a line: read in linear time (quadratic took hours) and the same
    picture as the line's two points."""
    n = 400000
    xs = [-1 + 2 * i / (n - 1) for i in range(n)]
    big = {'Name': 'line', 'RGBPoints': [], 'Points': []}
    for x in xs:
        t = (x + 1) / 2
        big['RGBPoints'] += [x, t, 0.5, 1 - t]
        big['Points'] += [x, 0.6 * t, 0.5, 0]
    small = {'Name': 'line', 'RGBPoints': [-1, 0, 0.5, 1, 1, 1, 0.5, 0], 'Points': [-1, 0, 0.5, 0, 1, 0.6, 0.5, 0]}
    for name, p in (('big.json', [big]), ('small.json', [small])):
        with open(name, 'w') as f:
            json.dump(p, f)
    base = ['render', 'box.vtu', '-f', 'smooth', '-r', '24', '--size', '48x48', '--range', '-1,1', '--no-store']
    t = time.time()
    r = run(sv, *base, '--preset', 'big.json', '-o', 'big.png', timeout=600)
    seconds = time.time() - t
    check(r.returncode == 0, 'big preset: %s' % r.stderr)
    run(sv, *base, '--preset', 'small.json', '-o', 'small.png')
    c = run(sv, 'compare', 'big.png', 'small.png', '--json')
    psnr = json.loads(c.stdout)['psnr'] if c.returncode == 0 else 0
    check(psnr >= 50, 'big preset: %.1f dB from its two-point line' % psnr)
    print('a preset of %d points rendered in %.1f s, %.1f dB from two points' % (n, seconds, psnr))


def messages(sv):
    base = ['render', 'box.vtu', '-f', 'smooth', '-r', '12', '--size', '8x8', '--no-store', '-o', 'm.png']
    for extra, words, code in ((['--eye', '1e200,0.5,0.5', '--at', '0.5,0.5,0.5'], ['diagonal'], 1),
                               (['--opacity-unit', '1e-300'], ['opacity unit', 'too small'], 1),
                               (['--range=-1e308,1e308'], ['value range', '32-bit'], 1),
                               (['--range=-1e-36,1e-36'], ['narrower'], 1),
                               (['--background', '2,2,2'], ['--background', '[0, 1]'], 2),
                               (['--range', '3,1'], ['--range', 'LO'], 2)):
        r = run(sv, *base, *extra)
        check(refused(r, *words, code=code) and 'parallel' not in r.stderr and 'opacity point' not in r.stderr
              and 'colour point' not in r.stderr, '%s: exit %d: %s' % (' '.join(extra), r.returncode, r.stderr))
    # meshes VTK wrote (tests/fixtures/make_fixtures.py, hostile())
    h = os.path.join(HOSTILE, '%s')
    for args, words in ((['render', h % 'triangles.vtu', '-f', 'f'], ['triangles.vtu', 'no volume cells', 'lower-dim']),
                        (['resample', h % 'no_cells.vtu', '-f', 'f'], ['no_cells.vtu', 'no cells']),
                        (['render', h % 'huge_values.vtu', '-f', 'huge'], ['huge_values.vtu', "'huge'", '1e+39', '32-bit']),
                        (['render', h % 'huge_values.vtu', '-f', 'extreme'], ['1e+308', '32-bit']),
                        (['render', h % 'far_points.vtu', '-f', 'f'], ['far_points.vtu', '1e+15', 'subtract an origin']),
                        (['render', h % 'far_points.vtk', '-f', 'f'], ['far_points.vtk', 'subtract an origin'])):
        out = ['--size', '8x8', '-o', 'm.png'] if args[0] == 'render' else []
        r = run(sv, *args, '-r', '12', '--no-store', *out)
        check(refused(r, *words) and 'no finite values' not in r.stderr and 'NaN or Inf' not in r.stderr,
              '%s: exit %d: %s' % (' '.join(args[:2]), r.returncode, r.stderr))
    for args, warning in ((['huge_values.vtu', '-f', 'tiny'], None), (['nonfinite.vtu', '-f', 'holes'], 'NaN or Inf')):
        r = run(sv, 'render', h % args[0], *args[1:], '-r', '12', '--size', '8x8', '--no-store', '-o', 'm.png')
        check(r.returncode == 0 and (warning is None or warning in r.stderr), '%s: %s' % (args[0], r.stderr))
    with open('flag.json', 'w') as f:
        json.dump({'datasets': [{'file': 'box.vtu', 'field': 'smooth', 'no_store': True, 'resolution': 12,
                                 'images': [{'output': 'flag.png', 'size': [8, 8], 'shade': 'yes'}]}]}, f)
    r = run(sv, 'render', 'flag.json')
    check(refused(r, '--shade', 'takes no value', "'yes'", code=2), 'a flag with a value in a control file: %s' % r.stderr)


def store_defects(sv):
    store = 'st'
    base = ['box.vtu', '-r', '20', '--store', store, '--json']
    a = json.loads(run(sv, 'resample', *base, '-f', 'smooth').stdout)
    b = json.loads(run(sv, 'resample', *base, '-f', 'linear').stdout)
    ka, kb = a['store']['key'], b['store']['key']
    # the smooth entry's folder replaced by the linear one's: not served, rebuilt
    shutil.rmtree('%s/entries/%s' % (store, ka))
    shutil.copytree('%s/entries/%s' % (store, kb), '%s/entries/%s' % (store, ka))
    r = run(sv, 'store', 'verify', '--store', store)
    check(r.returncode == 1 and ('damaged  %s' % ka) in r.stdout and 'moved or copied' in r.stdout,
          'verify missed a swapped entry: %s' % r.stdout)
    rargs = ['render', 'box.vtu', '-f', 'smooth', '-r', '20', '--size', '32x32']
    run(sv, *rargs, '--no-store', '-o', 'fresh.png')
    r = run(sv, *rargs, '--store', store, '-o', 'stored.png')
    check(r.returncode == 0 and content('fresh.png') == content('stored.png'),
          'a swapped entry served another field: %s' % r.stderr)
    # an entry without its index: listed, verified as damaged, written over, removed by gc
    os.remove('%s/entries/%s/index' % (store, kb))
    r = run(sv, 'store', 'ls', '--store', store)
    check(kb in r.stdout and 'no index' in r.stdout, 'ls does not show debris: %s' % r.stdout)
    r = run(sv, 'store', 'verify', kb, '--store', store)
    check(r.returncode == 1 and 'damaged' in r.stdout, 'verify of debris: %s' % r.stdout)
    c = json.loads(run(sv, 'resample', *base, '-f', 'linear').stdout)
    check(c['store']['written'] is True and run(sv, 'store', 'verify', '--store', store).returncode == 0,
          'debris blocked the next write: %s' % c.get('store'))
    # a FIFO planted as an entry's data: never waited on, the entry rebuilt
    data = '%s/entries/%s/volume.svs' % (store, ka)
    run(sv, *rargs, '--store', store, '-o', 'stored.png')
    os.remove(data)
    os.mkfifo(data)
    r = run(sv, *rargs, '--store', store, '-o', 'stored.png', timeout=60)
    check(r.returncode == 0 and 'not a regular file' in r.stderr and content('fresh.png') == content('stored.png'),
          'a FIFO as entry data: exit %d: %s' % (r.returncode, r.stderr))
    os.makedirs('%s/entries/%s' % (store, '0' * 32))
    with open('%s/entries/%s/volume.svs' % (store, '0' * 32), 'wb') as f:
        f.write(b'\0' * 100000)
    r = run(sv, 'store', 'gc', '--store', store)
    check(r.returncode == 0 and 'removed 1 entries' in r.stdout and not os.path.exists('%s/entries/%s' % (store, '0' * 32)),
          'gc did not remove debris: %s' % r.stdout)


def killed_writer(sv):
    """kill -9 during a store write; the next writer removes what it left in tmp/."""
    run(sv, 'gen', '--shape', 'box', '--cells', '400000', '-o', 'big.vtu')
    store = 'kst'
    caught = False
    for attempt in range(4):
        shutil.rmtree(store, ignore_errors=True)
        p = subprocess.Popen([sv, 'resample', 'big.vtu', '-f', 'smooth', '-r', '200', '--store', store,
                              '--compression', 'none'], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        t0 = time.time()
        while p.poll() is None and time.time() - t0 < 120:
            tmp = os.path.join(store, 'tmp')
            if os.path.isdir(tmp) and any(os.listdir(os.path.join(tmp, d)) for d in os.listdir(tmp)):
                os.kill(p.pid, signal.SIGKILL)
                caught = True
                break
            time.sleep(0.002)
        p.wait()
        if caught:
            break
    if not caught:
        print('note: no writer was caught mid-write in 4 tries; the unit test covers leftovers (test_store)')
        return
    left = os.listdir(os.path.join(store, 'tmp'))
    check(left, 'the killed writer left nothing to clean (the test did not test)')
    r = run(sv, 'resample', 'box.vtu', '-f', 'smooth', '-r', '12', '--store', store)
    check(r.returncode == 0 and os.listdir(os.path.join(store, 'tmp')) == [],
          'the next writer left a dead writer\'s %s' % left)


def main():
    sv, work = os.path.abspath(sys.argv[1]), sys.argv[2]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    os.chdir(work)
    run(sv, 'gen', '--shape', 'box', '--cells', '6000', '-o', 'box.vtu')
    for t in (outputs_over_inputs, non_regular_targets, outside_pieces, fifo_inputs, big_preset, messages,
              store_defects, killed_writer):
        t(sv)
    print('%d failures' % len(failures))
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
