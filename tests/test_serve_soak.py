#!/usr/bin/python3
"""A bounded soak of supervox serve on 127.0.0.1: 8 clients for SECONDS seconds (default 15),
each with its own session, dragging (interactive frames, new viewpoints), editing the transfer
function, switching fields and steps, and now and then sending malformed requests (garbage,
truncated JSON, absurd sizes, unknown keys and datasets, wrong methods, raw bytes on the socket).
Every well-formed request must be answered 200 (or 409 when its session moved on), every
malformed one 4xx, none 5xx, no connection may fail, the resident memory must stay within the
budget, and the server must stop cleanly on SIGTERM.

usage: test_serve_soak.py SUPERVOX WORKDIR [SECONDS]
"""
import json
import os
import random
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request

CLIENTS = 8
BUDGET = 64 << 20


def request(base, path, body=None, headers=None, method=None):
    data = body.encode() if isinstance(body, str) else body
    req = urllib.request.Request(base + path, data=data, headers=headers or {}, method=method)
    try:
        with urllib.request.urlopen(req, timeout=60) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.read()


def raw_socket(port, payload):
    """Bytes that are not HTTP at all: the server must close or answer 400, and live on."""
    with socket.create_connection(('127.0.0.1', port), timeout=10) as s:
        s.sendall(payload)
        try:
            s.recv(4096)
        except (socket.timeout, ConnectionResetError):
            pass


def client(k, base, port, until, tally, lock):
    rng = random.Random(k)
    session = 'soak-%d' % k
    azimuth = rng.uniform(0, 360)
    while time.monotonic() < until:
        r = rng.random()
        if r < 0.12:  # malformed, each kind in turn
            kind = rng.randrange(7)
            bodies = ['{"dataset": "box"', 'garbage \x00\xff', '{"dataset": "box", "size": [99999, 99999]}',
                      '{"dataset": "box", "nope": 1}', '{"dataset": "../../etc/passwd"}', '[]']
            if kind < 6:
                status, _ = request(base, '/api/render', bodies[kind])
                want = 404 if kind == 4 else 400
            else:
                raw_socket(port, bytes(rng.randrange(256) for _ in range(200)))
                status, want = None, None
            with lock:
                tally['malformed'] += 1
                if status is not None and status != want:
                    tally['bad'].append('malformed %d: %s, want %s' % (kind, status, want))
            continue
        azimuth += rng.uniform(5, 30)
        body = {'dataset': 'box' if r < 0.8 else 'series', 'session': session, 'azimuth': azimuth % 360,
                'elevation': rng.uniform(-60, 60), 'size': [rng.choice([96, 128, 160]), 120]}
        if body['dataset'] == 'box':
            body['field'] = rng.choice(['smooth', 'smooth', 'blob', 'linear'])
            body['opacity'] = '%g:0,%g:0.8' % (rng.uniform(-1, 0), rng.uniform(0.2, 1))
            body['range'] = [-1, 1]
        else:
            body['step'] = rng.randrange(2)
        if rng.random() < 0.5:
            body['quality'] = 'interactive'
        if rng.random() < 0.2:
            body['shade'] = True
        if rng.random() < 0.1:
            body['format'] = 'jpeg'
        status, data = request(base, '/api/render', json.dumps(body), headers={'X-Session': session})
        with lock:
            tally['requests'] += 1
            tally[status] = tally.get(status, 0) + 1
            if status not in (200, 409) or (status == 200 and data[:2] not in (b'\x89P', b'\xff\xd8')):
                tally['bad'].append('%s: %s %s' % (json.dumps(body), status, data[:200]))


def rss_mib(pid):
    with open('/proc/%d/status' % pid) as f:
        m = re.search(r'VmRSS:\s+(\d+) kB', f.read())
    return int(m.group(1)) / 1024 if m else 0


def main():
    sv, work = sys.argv[1], os.path.abspath(sys.argv[2])
    seconds = float(sys.argv[3]) if len(sys.argv) > 3 else 15
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    os.chdir(work)
    subprocess.run([sv, 'gen', '--shape', 'box', '--cells', '20000', '-o', 'box.vtu'], check=True, capture_output=True)
    subprocess.run([sv, 'gen', '--shape', 'box', '--cells', '8000', '--steps', '2', '-o', 'series.pvd'], check=True,
                   capture_output=True)
    with open('soak.json', 'w') as f:
        json.dump({'listen': '127.0.0.1:0', 'no-store': True, 'memory': BUDGET,
                   'datasets': {'box': {'file': 'box.vtu', 'field': 'smooth', 'resolution': 48},
                                'series': {'file': 'series.pvd', 'field': 'blob', 'resolution': 32}}}, f)
    log = open('soak.log', 'w+')
    p = subprocess.Popen([sv, 'serve', 'soak.json'], stdout=log, stderr=subprocess.STDOUT)
    failures = []
    try:
        base = None
        for _ in range(600):
            log.seek(0)
            m = re.search(r'listening on (http://127\.0\.0\.1:(\d+))/', log.read())
            if m:
                base, port = m.group(1), int(m.group(2))
                break
            time.sleep(0.1)
        if not base:
            log.seek(0)
            print('FAIL the server did not start:', log.read())
            return 1
        tally = {'requests': 0, 'malformed': 0, 'bad': []}
        lock = threading.Lock()
        until = time.monotonic() + seconds
        threads = [threading.Thread(target=client, args=(k, base, port, until, tally, lock)) for k in range(CLIENTS)]
        peak = 0
        for t in threads:
            t.start()
        while any(t.is_alive() for t in threads):
            peak = max(peak, rss_mib(p.pid))
            time.sleep(0.25)
        for t in threads:
            t.join()
        status, data = request(base, '/api/stats')
        stats = json.loads(data) if status == 200 else {}
        print('%d requests (%s), %d malformed; server peak %.0f MiB; stats %s' %
              (tally['requests'], {k: v for k, v in tally.items() if isinstance(k, int)}, tally['malformed'], peak,
               json.dumps(stats.get('render_seconds'))))
        if tally['bad']:
            failures.append('%d wrong answers, e.g. %s' % (len(tally['bad']), tally['bad'][:3]))
        if tally.get(200, 0) < CLIENTS:
            failures.append('only %d renders answered in %g s' % (tally.get(200, 0), seconds))
        if stats.get('answers', {}).get('5xx', 1) != 0:
            failures.append('5xx answers: %s' % stats.get('answers'))
        resident = stats.get('resident', {})
        if not resident or resident['bytes'] > BUDGET:
            failures.append('resident %s beyond the budget %d' % (resident, BUDGET))
        # the process: the budget, plus what a process of its kind holds besides volumes
        if peak > BUDGET / 2**20 + 400:
            failures.append('the server peaked at %.0f MiB with a %d MiB budget' % (peak, BUDGET >> 20))
    finally:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
        try:
            code = p.wait(timeout=60)
        except subprocess.TimeoutExpired:
            p.kill()
            code = p.wait()
            failures.append('the server did not stop on SIGTERM')
        log.seek(0)
        out = log.read()
        if code != 0 or 'stopped after' not in out:
            failures.append('exit %s: %s' % (code, out[-400:]))
    for f in failures:
        print('FAIL', f)
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
