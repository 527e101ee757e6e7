#!/usr/bin/python3
"""The web viewer (tools/viewer) in headless Chromium, driven through Selenium against a
`supervox serve` on 127.0.0.1: the page shows a picture; a drag on it, an opacity point dragged on
the editor's canvas, a colormap, shading and an isosurface change the picture, the wheel zooms and a shift-drag
pans; a long drag never has two renders in flight; the page's URL reproduces the picture on a
fresh load; the PNG the page shows is, within 1/255, the one the API gives for the
request the page reports (window.viewerState()); the first view is the server's default camera.
Exits 77 (skipped) without chromium, chromedriver or selenium. The server and the browser are
stopped whatever happens.

usage: test_viewer.py SUPERVOX WORKDIR
"""
import base64
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import urllib.request

CHROMEDRIVER = '/usr/bin/chromedriver'
WAIT = 60  # seconds for any one thing the page does

failures = []
checks = [0]


def check(cond, msg):
    checks[0] += 1
    if not cond:
        failures.append(msg)
        print('FAIL', msg, file=sys.stderr)
    return cond


def run(*args):
    return subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=120)


def compare(sv, a, b):
    r = run(sv, 'compare', a, b, '--json')
    if not check(r.returncode == 0, 'compare %s %s: %s' % (a, b, r.stderr)):
        return {'rmse': 1, 'max': 1}
    return json.loads(r.stdout)


def start_server(sv, log):
    """supervox serve on 127.0.0.1 and a port of its choosing, serving this source tree's viewer."""
    viewer = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'tools', 'viewer')
    env = dict(os.environ, SUPERVOX_VIEWER_DIR=os.path.abspath(viewer))
    out = open(log, 'w+')
    p = subprocess.Popen([sv, 'serve', 'box.vtu', '--field', 'smooth', '--resolution', '48', '--no-store',
                          '--listen', '127.0.0.1:0'], stdout=out, stderr=subprocess.STDOUT, env=env,
                         start_new_session=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and p.poll() is None:
        out.seek(0)
        m = re.search(r'listening on (http://127\.0\.0\.1:\d+)/', out.read())
        if m:
            return p, m.group(1)
        time.sleep(0.1)
    out.seek(0)
    check(False, 'the server did not start: %s' % out.read())
    return p, None


def stop_server(p):
    if p.poll() is None:
        os.killpg(p.pid, signal.SIGTERM)
        try:
            p.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def api_render(base, body, path):
    req = urllib.request.Request(base + '/api/render', data=json.dumps(body).encode(), method='POST')
    with urllib.request.urlopen(req, timeout=60) as r:
        data = r.read()
    with open(path, 'wb') as f:
        f.write(data)
    return data


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    sv, work = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.options import Options
        from selenium.webdriver.chrome.service import Service
        from selenium.webdriver.common.action_chains import ActionChains
        from selenium.webdriver.common.actions.action_builder import ActionBuilder
        from selenium.webdriver.common.actions.wheel_input import ScrollOrigin
        from selenium.webdriver.common.by import By
        from selenium.webdriver.common.keys import Keys
        from selenium.webdriver.support.ui import Select, WebDriverWait
    except ImportError:
        print('test_viewer: skipped: no selenium (tools/deps installs python3-selenium)')
        return 77
    chromium = shutil.which('chromium') or shutil.which('chromium-browser')
    if not chromium or not os.access(CHROMEDRIVER, os.X_OK):
        print('test_viewer: skipped: no chromium or %s (tools/deps installs them)' % CHROMEDRIVER)
        return 77

    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    os.chdir(work)
    r = run(sv, 'gen', '--shape', 'box', '--cells', '8000', '-o', 'box.vtu')
    if not check(r.returncode == 0, 'gen: %s' % r.stderr):
        return 1

    started = time.monotonic()
    server, driver = None, None
    try:
        server, base = start_server(sv, 'serve.log')
        if not base:
            return 1
        opts = Options()
        opts.binary_location = chromium
        for a in ('--headless=new', '--no-sandbox', '--disable-gpu', '--window-size=1280,900',
                  '--no-proxy-server', '--disable-dev-shm-usage'):
            opts.add_argument(a)
        driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)
        driver.set_page_load_timeout(WAIT)
        driver.set_script_timeout(WAIT)

        def settle(after):
            """Waits until the render loop is quiet with a picture newer than serial `after`."""
            WebDriverWait(driver, WAIT).until(lambda d: d.execute_script(
                'return !!window.viewerIdle && viewerIdle() && viewerSerial() > arguments[0]', after))
            return driver.execute_script('return viewerSerial()')

        def shown(name):
            """The bytes of the PNG the page shows (its blob URL, fetched in the page), saved as name."""
            b64 = driver.execute_async_script('''
                const done = arguments[arguments.length - 1];
                fetch(document.getElementById('view').src).then((r) => r.arrayBuffer()).then((b) => {
                  const u = new Uint8Array(b);
                  let s = '';
                  for (let i = 0; i < u.length; i += 0x8000)
                    s += String.fromCharCode.apply(null, u.subarray(i, i + 0x8000));
                  done(btoa(s));
                }).catch((e) => done('ERROR ' + e));''')
            if not check(not b64.startswith('ERROR'), 'reading the shown image: %s' % b64):
                return b''
            data = base64.b64decode(b64)
            with open(name, 'wb') as f:
                f.write(data)
            return data

        state = lambda: driver.execute_script('return viewerState()')

        # ---- the page loads and shows a picture of the server's default view ----
        driver.get(base + '/')
        serial = settle(0)
        img = driver.find_element(By.ID, 'view')
        png0 = shown('first.png')
        check(png0[:8] == b'\x89PNG\r\n\x1a\n', 'the shown image is not a PNG: %r' % png0[:16])
        size = driver.execute_script('const i = document.getElementById("view"); return [i.naturalWidth, i.naturalHeight]')
        s0 = state()
        check(size == s0['size'] == [512, 512], 'image size %s, state %s' % (size, s0['size']))
        with urllib.request.urlopen(base + '/api/datasets/box', timeout=WAIT) as r:
            smooth = next(f for f in json.load(r)['fields'] if f['name'] == 'smooth')
        check(s0['dataset'] == 'box' and s0['field'] == 'smooth' and s0['step'] == 0 and
              all(abs(a - b) <= 1e-6 * abs(b) for a, b in zip(s0['range'], smooth['range'])),
              'first state: %s (the field: %s)' % (s0, smooth['range']))
        status = driver.find_element(By.ID, 'status').text
        check(re.search(r'render [\d.]+ ms', status) and 'resampled' in status, 'status line: %r' % status)
        bar = driver.execute_script('''const c = document.getElementById("scalarbar");
            const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
            let n = 0; for (let i = 3; i < d.length; i += 4) n += d[i] > 0; return n;''')
        check(bar > 1000, 'the scalar bar is blank (%d pixels drawn)' % bar)
        # the fitted camera is the server's own default (azimuth 30, elevation 20, fitted)
        default = {k: v for k, v in s0.items() if k not in ('eye', 'at', 'up')}
        api_render(base, default, 'default_api.png')
        c = compare(sv, 'first.png', 'default_api.png')
        check(c['max'] <= 2 / 255, 'first view against the server\'s default camera: %s' % c)

        # ---- a drag on the image orbits, one render in flight at most ----
        driver.execute_script('''
            const fetch0 = window.fetch;
            window.renders = {now: 0, max: 0, sent: 0};
            window.fetch = async (url, opts) => {
              const r = String(url).endsWith('/api/render') ? window.renders : {};
              r.now++; r.sent++; r.max = Math.max(r.max, r.now);
              try { return await fetch0(url, opts); } finally { r.now--; }
            };''')
        drag = ActionChains(driver).move_to_element(img).click_and_hold()
        for _ in range(24):
            drag.move_by_offset(5, 1)
        drag.release().perform()
        serial = settle(serial)
        renders = driver.execute_script('return window.renders')
        check(renders['sent'] >= 1 and renders['max'] == 1, 'renders during a drag: %s' % renders)
        s1 = state()
        png1 = shown('orbit.png')
        check(s1['eye'] != s0['eye'] and s1['at'] == s0['at'], 'orbit: eye %s -> %s' % (s0['eye'], s1['eye']))
        check(compare(sv, 'first.png', 'orbit.png')['rmse'] > 0.005, 'the drag did not change the picture')

        # ---- the wheel zooms (the eye nears the focus), a shift-drag pans (the focus moves) ----
        dist = lambda s: sum((e - a) ** 2 for e, a in zip(s['eye'], s['at'])) ** 0.5
        ActionChains(driver).scroll_from_origin(ScrollOrigin.from_element(img), 0, -300).perform()
        serial = settle(serial)
        sz = state()
        check(dist(sz) < 0.9 * dist(s1) and sz['at'] == s1['at'], 'zoom: distance %g -> %g' % (dist(s1), dist(sz)))
        ActionChains(driver).key_down(Keys.SHIFT).move_to_element(img).click_and_hold().move_by_offset(40, -30) \
            .release().key_up(Keys.SHIFT).perform()
        serial = settle(serial)
        sp = state()
        check(sp['at'] != sz['at'] and abs(dist(sp) - dist(sz)) < 1e-4 * dist(sz), 'pan: at %s -> %s' % (sz['at'], sp['at']))
        s1 = sp
        shown('orbit.png')

        # ---- an opacity point dragged up on the editor's canvas ----
        p = driver.execute_script('return viewerOpacityPoint(1)')
        x, y = int(round(p['x'])), int(round(p['y']))
        ab = ActionBuilder(driver)
        ab.pointer_action.move_to_location(x, y).pointer_down().move_to_location(x, y - 30) \
            .move_to_location(x, y - 60).pointer_up()
        ab.perform()
        serial = settle(serial)
        s2 = state()
        shown('opacity.png')
        check(s2['opacity'] != s1['opacity'] and s2['eye'] == s1['eye'], 'opacity: %s -> %s' % (s1['opacity'], s2['opacity']))
        a_before, a_after = (float(s['opacity'].split(',')[1].split(':')[1]) for s in (s1, s2))
        check(a_after > a_before + 0.2, 'the middle point rose from %g to %g only' % (a_before, a_after))
        check(compare(sv, 'orbit.png', 'opacity.png')['rmse'] > 0.002, 'the opacity edit did not change the picture')

        # ---- a colormap and shading, through the page's own controls ----
        names = [o.get_attribute('value') for o in Select(driver.find_element(By.ID, 'colormap')).options]
        other = next((n for n in names if n != s2['colormap']), None)
        if check(other is not None, 'only one colormap: %s' % names):
            Select(driver.find_element(By.ID, 'colormap')).select_by_value(other)
            serial = settle(serial)
            shown('colormap.png')
            check(state()['colormap'] == other, 'colormap state: %s' % state()['colormap'])
            check(compare(sv, 'opacity.png', 'colormap.png')['rmse'] > 0.002, 'the colormap did not change the picture')
        driver.find_element(By.ID, 'shade').click()
        serial = settle(serial)
        s3 = state()
        shown('shaded.png')
        check(s3.get('shade') is True, 'shading state: %s' % s3)
        check(compare(sv, 'colormap.png', 'shaded.png')['rmse'] > 0.002, 'shading did not change the picture')
        # ---- an isosurface drawn in the volume, through the page's surface controls ----
        iso = driver.find_element(By.ID, 'iso')
        iso.clear()
        iso.send_keys('0.5' + Keys.TAB)
        serial = settle(serial)
        so = driver.find_element(By.ID, 'surface-opacity')
        so.send_keys(Keys.CONTROL, 'a')  # typed over, as a user would (clear() fires a change of its own)
        so.send_keys('0.7' + Keys.TAB)
        WebDriverWait(driver, WAIT).until(lambda d: (state() or {}).get('surface-opacity') == 0.7 and
                                          d.execute_script('return viewerIdle()'))
        serial = driver.execute_script('return viewerSerial()')
        s3 = state()
        shown('surface.png')
        check(s3.get('isosurface') == s3.get('field', '') + ':0.5' and s3.get('surface-opacity') == 0.7,
              'isosurface state: %s' % s3)
        check(compare(sv, 'shaded.png', 'surface.png')['rmse'] > 0.002, 'the isosurface did not change the picture')

        # ---- the URL reproduces the picture on a fresh load ----
        url = driver.current_url
        check('#' in url and 'eye=' in url and 'opacity=' in url, 'the URL holds no state: %s' % url)
        driver.get('about:blank')
        driver.get(url)
        settle(0)
        s4 = state()
        shown('reloaded.png')
        check(s4 == s3, 'the reloaded state differs: %s against %s' % (s4, s3))
        c = compare(sv, 'surface.png', 'reloaded.png')
        check(c['max'] <= 1 / 255, 'the reloaded picture differs: %s' % c)

        # ---- the page's PNG is the API's for the request the page reports ----
        api_render(base, s4, 'api.png')
        c = compare(sv, 'reloaded.png', 'api.png')
        check(c['max'] <= 1 / 255, 'the page\'s picture against the API\'s: %s' % c)
    except Exception as e:  # a timeout or a browser failure is a failure, with the page's log
        check(False, 'browser session: %s: %s' % (type(e).__name__, e))
        if driver:
            try:
                for entry in driver.get_log('browser'):
                    print('browser:', entry, file=sys.stderr)
            except Exception:
                pass
    finally:
        if driver:
            try:
                driver.quit()
            except Exception:
                pass
            proc = getattr(getattr(driver, 'service', None), 'process', None)
            if proc and proc.poll() is None:
                proc.kill()
        if server:
            stop_server(server)

    print('%d checks, %d failure(s) in %.1f s' % (checks[0], len(failures), time.monotonic() - started))
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
