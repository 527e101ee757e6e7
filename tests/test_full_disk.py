#!/usr/bin/python3
"""A full disk (a small tmpfs, filled): every output supervox writes - PNG, EXR, TIFF, .vdb,
raw, meshes, pieces, store entries - fails with a non-zero exit and a message, and the earlier
file stays whole (PNG and VDB used to exit 0 with a 0-byte or truncated file). Skips (77) when
no tmpfs can be mounted here, and says so.

usage: test_full_disk.py SUPERVOX WORKDIR
"""
import json
import os
import shutil
import subprocess
import sys

failures = []


def check(cond, msg):
    if not cond:
        failures.append(msg)
        print('FAIL', msg, file=sys.stderr)


def run(*args):
    return subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=300)


def fill(folder):
    """Writes zeros until the file system refuses; returns the filler's path."""
    path = os.path.join(folder, 'filler')
    try:
        with open(path, 'wb') as f:
            while True:
                f.write(b'\0' * 4096)
                f.flush()
                os.fsync(f.fileno())
    except OSError:
        pass
    return path


def free_bytes(folder):
    s = os.statvfs(folder)
    return s.f_bavail * s.f_frsize


def main():
    sv, work = os.path.abspath(sys.argv[1]), sys.argv[2]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    os.chdir(work)
    disk = os.path.abspath('disk')
    os.makedirs(disk)
    if subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=8m', 'tmpfs', disk], capture_output=True).returncode != 0:
        print('skipped: cannot mount a tmpfs here (needs root and CAP_SYS_ADMIN)')
        return 77
    try:
        run(sv, 'gen', '--shape', 'box', '--cells', '6000', '-o', 'box.vtu')
        base = ['box.vtu', '-f', 'smooth', '-r', '24', '--no-store']
        render = ['render', *base, '--size', '64x64', '-o']
        # the earlier, good outputs, written while there is room
        made = {
            'a.png': render, 'a.exr': render, 'a.tif': render,
            'a.vdb': ['export', *base, '-o'],
            'a.raw': ['resample', *base, '--raw'],
            'a.vtu': ['gen', '--shape', 'box', '--cells', '2000', '-o'],
            'p.pvtu': ['partition', 'box.vtu', '--pieces', '2', '-o'],
        }
        for name, args in made.items():
            r = run(sv, *args, os.path.join(disk, name))
            check(r.returncode == 0, 'writing %s with room: %s' % (name, r.stderr))
        before = {}
        for root, _, files in os.walk(disk):
            for f in files:
                p = os.path.join(root, f)
                before[p] = open(p, 'rb').read()
        filler = fill(disk)
        for name, args in made.items():
            r = run(sv, *args, os.path.join(disk, name))
            check(r.returncode != 0 and 'error' in r.stderr, '%s on a full disk: exit %d, %r' % (name, r.returncode,
                                                                                         r.stderr.strip()))
        for p, data in before.items():
            check(os.path.exists(p) and open(p, 'rb').read() == data, '%s changed on a full disk' % p)
        # room for about one piece of three: pieces and their .pvtu appear together, or none does
        os.remove(filler)
        piece = os.path.getsize(os.path.join(disk, 'p', 'p_0.vtu'))
        with open(filler, 'wb') as f:
            f.write(b'\0' * max(0, free_bytes(disk) - int(1.5 * piece)))
        r = run(sv, 'partition', 'box.vtu', '--pieces', '3', '-o', os.path.join(disk, 'p.pvtu'))
        check(r.returncode != 0, 'a partition with room for one piece of three: exit %d' % r.returncode)
        for p, data in before.items():
            check(os.path.exists(p) and open(p, 'rb').read() == data, '%s changed by a partition cut short' % p)
        check(not os.path.exists(os.path.join(disk, 'p', 'p_2.vtu')), 'a piece of the failed partition appeared')
        os.remove(filler)
        filler = fill(disk)
        left = [f for f in os.listdir(disk) if '.tmp' in f]
        check(not left, 'temporaries left on the full disk: %s' % left)
        # the store on a full disk: the volume is made, not stored, and the JSON says so
        os.remove(filler)
        r = run(sv, 'resample', 'box.vtu', '-f', 'linear', '-r', '12', '--store', os.path.join(disk, 'st'))
        check(r.returncode == 0, 'a store with room: %s' % r.stderr)
        fill(disk)
        r = run(sv, 'resample', 'box.vtu', '-f', 'smooth', '-r', '40', '--store', os.path.join(disk, 'st'), '--json')
        stored = json.loads(r.stdout)['store']['written'] if r.stdout.strip() else None
        check(r.returncode == 1 and stored is False and 'not stored' in r.stderr,
              'store on a full disk: exit %d, written=%s, %s' % (r.returncode, stored, r.stderr))
        r = run(sv, 'store', 'verify', '--store', os.path.join(disk, 'st'))
        check(r.returncode == 0 and '1 entries checked, 0 damaged' in r.stdout, 'the store after a full disk: %s' % r.stdout)
    finally:
        subprocess.run(['umount', disk])
    print('%d failures' % len(failures))
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
