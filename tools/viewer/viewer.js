// The supervox web viewer: pickers, an orbit camera, a transfer-function editor and a render
// loop in which the newest state wins. Plain JavaScript, no build step; served by `supervox serve`.
'use strict';
(() => {
  const $ = (id) => document.getElementById(id);
  const ui = {};
  for (const id of ['dataset', 'field', 'step', 'step-label', 'colormap', 'tf', 'tf-remove', 'tf-reset',
                    'range-lo', 'range-hi', 'scalarbar', 'shade', 'width', 'height', 'camera-reset',
                    'iso', 'slice', 'surface-opacity', 'status', 'view'])
    ui[id] = $(id);

  // One session per page load: the server drops this page's older waiting requests, not others'.
  const session = Math.random().toString(36).slice(2) + Date.now().toString(36);
  let token = sessionStorage.getItem('supervox-token'), askedToken = false;

  let colormaps = [];  // [{name, points: [[x, r, g, b], ...]}], x in 0..1
  let info = null;     // the dataset's description
  let fieldInfo = null;
  const state = {dataset: '', field: '', step: 0, size: [512, 512], eye: [0, -1, 0], at: [0, 0, 0], up: [0, 0, 1],
                 fov: 30, colormap: '', range: [0, 1], opacity: [[0, 0], [1, 1]], shade: false,
                 iso: '', slice: '', surfaceOpacity: 1}; // surfaces drawn in the volume (iso: values of the field)

  // --- small vector helpers -------------------------------------------------------------------
  const add = (a, b) => a.map((x, i) => x + b[i]);
  const sub = (a, b) => a.map((x, i) => x - b[i]);
  const scale = (a, s) => a.map((x) => x * s);
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const norm = (a) => scale(a, 1 / (Math.hypot(...a) || 1));
  const rotate = (v, axis, ang) => { // Rodrigues' formula
    const k = norm(axis), c = Math.cos(ang), s = Math.sin(ang);
    return add(add(scale(v, c), scale(cross(k, v), s)), scale(k, dot(k, v) * (1 - c)));
  };
  // Seven digits: the hash and the request carry the same numbers, so a copied URL is exact.
  const round = (x) => +(+x).toPrecision(7);

  // --- the API ----------------------------------------------------------------------------------
  async function api(path, opts = {}) {
    opts.headers = Object.assign({}, opts.headers, token ? {Authorization: 'Bearer ' + token} : {});
    const r = await fetch(path, opts);
    if (r.status === 401 && !askedToken) { // a server beyond loopback has a token: ask once
      askedToken = true;
      token = prompt('This server needs a token');
      if (token) {
        sessionStorage.setItem('supervox-token', token);
        return api(path, opts);
      }
    }
    return r;
  }
  async function apiJson(path) {
    const r = await api(path);
    const j = await r.json();
    if (!r.ok)
      throw new Error(`${path}: ${j.error || r.status}`);
    return j;
  }
  function say(text, error = false) {
    ui.status.textContent = text;
    ui.status.classList.toggle('error', error);
  }

  // --- the request, the hash and the render loop ------------------------------------------------
  function body() {
    const b = {dataset: state.dataset, field: state.field, step: state.step, size: state.size.slice(),
               eye: state.eye.map(round), at: state.at.map(round), up: state.up.map(round), fov: round(state.fov),
               colormap: state.colormap, range: state.range.map(round),
               opacity: state.opacity.map(([v, a]) => `${round(v)}:${round(a)}`).join(',')};
    if (state.shade)
      b.shade = true;
    if (state.iso)
      b.isosurface = `${state.field}:${state.iso}`;
    if (state.slice)
      b.slice = state.slice;
    if ((state.iso || state.slice) && state.surfaceOpacity < 1)
      b['surface-opacity'] = round(state.surfaceOpacity);
    if (dragged)
      b.quality = 'interactive'; // while a drag goes on: a quarter of the samples, shown at full size
    return b;
  }
  function toHash(b) {
    const keep = (s) => encodeURIComponent(s).replace(/%2C/g, ',').replace(/%3A/g, ':');
    const p = {dataset: b.dataset, field: b.field, step: b.step, size: b.size, eye: b.eye, at: b.at, up: b.up,
               fov: b.fov, colormap: b.colormap, range: b.range, opacity: b.opacity, shade: b.shade ? 1 : 0};
    if (b.isosurface)
      p.iso = b.isosurface.slice(b.isosurface.lastIndexOf(':') + 1);
    if (b.slice)
      p.slice = b.slice;
    if (b['surface-opacity'])
      p['surface-opacity'] = b['surface-opacity'];
    return '#' + Object.entries(p).map(([k, v]) => `${k}=${keep(String(v))}`).join('&');
  }

  // At most one request in flight and one pending: a pending flag, not a queue, so what is sent
  // when the in-flight one returns is always the newest state.
  let inFlight = false, pending = false, shown = null, serial = 0, dragged = false;
  function changed() {
    drawEditor();
    drawScalarBar();
    pending = true;
    pump();
  }
  async function pump() {
    if (inFlight || !pending || !state.dataset)
      return;
    pending = false;
    inFlight = true;
    const b = body();
    history.replaceState(null, '', toHash(b)); // no history entry per drag step
    try {
      const r = await api('/api/render', {method: 'POST', body: JSON.stringify(b),
                                          headers: {'Content-Type': 'application/json', 'X-Session': session}});
      if (r.status === 409) {
        // superseded by a newer request of this session (another tab's?): its picture will come
      } else if (!r.ok) {
        const j = await r.json().catch(() => ({}));
        say(`render failed (${r.status}): ${j.error || r.statusText}`, true);
      } else {
        const url = URL.createObjectURL(await r.blob());
        ui.view.style.width = `${b.size[0]}px`; // an interactive frame comes at half the size: shown at full
        ui.view.style.aspectRatio = `${b.size[0]} / ${b.size[1]}`;
        await new Promise((done) => { ui.view.onload = ui.view.onerror = done; ui.view.src = url; });
        if (shown)
          URL.revokeObjectURL(shown.url);
        shown = {body: b, url};
        serial++;
        const secs = parseFloat(r.headers.get('X-Supervox-Seconds-Render'));
        say(`render ${isNaN(secs) ? '?' : (secs * 1000).toFixed(1) + ' ms'} · ${b.size[0]}×${b.size[1]}\n` +
            `volume: ${r.headers.get('X-Supervox-Origin') || '?'}`);
      }
    } catch (err) {
      say(`render failed: ${err.message}`, true);
    } finally {
      inFlight = false;
      pump();
    }
  }

  // --- the camera -----------------------------------------------------------------------------
  // As the server's default: the centre seen from azimuth 30, elevation 20, the bounding sphere fitted.
  function fitCamera() {
    const b = info.bounds, c = [(b[0] + b[1]) / 2, (b[2] + b[3]) / 2, (b[4] + b[5]) / 2];
    const radius = 0.5 * Math.hypot(b[1] - b[0], b[3] - b[2], b[5] - b[4]) || 1;
    const az = 30 * Math.PI / 180, el = 20 * Math.PI / 180;
    let half = state.fov * Math.PI / 360;
    if (state.size[0] < state.size[1])
      half = Math.atan(Math.tan(half) * state.size[0] / state.size[1]);
    const dir = [Math.sin(az) * Math.cos(el), -Math.cos(az) * Math.cos(el), Math.sin(el)];
    state.at = c;
    state.eye = add(c, scale(dir, radius / Math.sin(half)));
    state.up = [0, 0, 1];
  }
  function frame() { // forward, right and up of the current view
    const fwd = norm(sub(state.at, state.eye)), right = norm(cross(fwd, state.up));
    return {fwd, right, up: cross(right, fwd)};
  }
  function orbit(dx, dy) { // a drag across the image's height turns half a turn
    const k = Math.PI / (ui.view.clientHeight || 512), f = frame();
    let off = sub(state.eye, state.at);
    off = rotate(rotate(off, f.up, -dx * k), f.right, -dy * k);
    state.eye = add(state.at, off);
    state.up = rotate(f.up, f.right, -dy * k);
  }
  function pan(dx, dy) { // the point under the pointer stays under it, at the focus's depth
    const f = frame(), dist = Math.hypot(...sub(state.eye, state.at));
    const perPixel = 2 * dist * Math.tan(state.fov * Math.PI / 360) / (ui.view.clientHeight || 512);
    const move = add(scale(f.right, -dx * perPixel), scale(f.up, dy * perPixel));
    state.eye = add(state.eye, move);
    state.at = add(state.at, move);
  }
  function zoom(factor) {
    state.eye = add(state.at, scale(sub(state.eye, state.at), factor));
  }

  const pointers = new Map(); // pointerId -> last position, for drags and two-finger pinches
  ui.view.addEventListener('pointerdown', (e) => {
    e.preventDefault();
    ui.view.setPointerCapture(e.pointerId);
    pointers.set(e.pointerId, {x: e.clientX, y: e.clientY});
  });
  ui.view.addEventListener('pointermove', (e) => {
    const p = pointers.get(e.pointerId);
    if (!p || !info)
      return;
    const dx = e.clientX - p.x, dy = e.clientY - p.y;
    if (pointers.size === 1) {
      (e.shiftKey || (e.buttons & 2)) ? pan(dx, dy) : orbit(dx, dy);
    } else if (pointers.size === 2) { // pinch: zoom by the change of spread, pan by the midpoint's move
      const q = [...pointers].find(([id]) => id !== e.pointerId)[1];
      const before = Math.hypot(p.x - q.x, p.y - q.y), after = Math.hypot(e.clientX - q.x, e.clientY - q.y);
      if (before > 0 && after > 0)
        zoom(before / after);
      pan(dx / 2, dy / 2);
    }
    p.x = e.clientX;
    p.y = e.clientY;
    dragged = true;
    changed();
  });
  for (const type of ['pointerup', 'pointercancel'])
    ui.view.addEventListener(type, (e) => {
      pointers.delete(e.pointerId);
      if (dragged && pointers.size === 0) { // the drag is over: the still frame of where it ended
        dragged = false;
        changed();
      }
    });
  ui.view.addEventListener('contextmenu', (e) => e.preventDefault()); // right-drag pans
  ui.view.addEventListener('wheel', (e) => {
    e.preventDefault();
    if (!info)
      return;
    zoom(Math.exp(e.deltaY * (e.deltaMode ? 16 : 1) * 0.001));
    changed();
  }, {passive: false});

  // --- the transfer-function editor -------------------------------------------------------------
  const PAD = 8;
  let selected = -1, dragging = false;
  const domain = () => { // the field's whole range: the histogram's
    const [lo, hi] = fieldInfo ? fieldInfo.range : state.range;
    return hi > lo ? [lo, hi] : [lo - 0.5, lo + 0.5];
  };
  const toX = (v) => { const [lo, hi] = domain(); return PAD + (v - lo) / (hi - lo) * (ui.tf.width - 2 * PAD); };
  const toY = (a) => ui.tf.height - PAD - a * (ui.tf.height - 2 * PAD);
  const fromX = (x) => { const [lo, hi] = domain(); return lo + (x - PAD) / (ui.tf.width - 2 * PAD) * (hi - lo); };
  const fromY = (y) => (ui.tf.height - PAD - y) / (ui.tf.height - 2 * PAD);
  const clamp = (x, lo, hi) => Math.min(hi, Math.max(lo, x));
  function canvasXY(e) { // CSS pixels to the canvas's own
    const r = ui.tf.getBoundingClientRect();
    return [(e.clientX - r.left) * ui.tf.width / r.width, (e.clientY - r.top) * ui.tf.height / r.height];
  }
  function pick(x, y) {
    let best = -1, bestD = 8;
    state.opacity.forEach(([v, a], i) => {
      const d = Math.hypot(toX(v) - x, toY(a) - y);
      if (d < bestD) [best, bestD] = [i, d];
    });
    return best;
  }
  function colormapGradient(ctx, x0, x1) {
    const g = ctx.createLinearGradient(x0, 0, x1 > x0 ? x1 : x0 + 1, 0);
    const m = colormaps.find((c) => c.name === state.colormap);
    for (const [x, r, gr, b] of m ? m.points : [[0, 0, 0, 0], [1, 1, 1, 1]])
      g.addColorStop(clamp(x, 0, 1), `rgb(${r * 255},${gr * 255},${b * 255})`);
    return g;
  }
  function drawEditor() {
    const ctx = ui.tf.getContext('2d'), w = ui.tf.width, h = ui.tf.height;
    ctx.clearRect(0, 0, w, h);
    const hist = (fieldInfo && fieldInfo.histogram) || [];
    const top = Math.log1p(Math.max(1, ...hist)), bw = (w - 2 * PAD) / (hist.length || 1);
    ctx.fillStyle = '#3a3f4a'; // log counts: a few bins do not flatten the rest
    hist.forEach((n, i) => {
      const bh = Math.log1p(n) / top * (h - 2 * PAD);
      ctx.fillRect(PAD + i * bw, h - PAD - bh, Math.max(1, bw - 1), bh);
    });
    const pts = state.opacity;
    ctx.beginPath();
    ctx.moveTo(toX(pts[0][0]), toY(0));
    pts.forEach(([v, a]) => ctx.lineTo(toX(v), toY(a)));
    ctx.lineTo(toX(pts[pts.length - 1][0]), toY(0));
    ctx.closePath();
    ctx.globalAlpha = 0.55;
    ctx.fillStyle = colormapGradient(ctx, toX(state.range[0]), toX(state.range[1]));
    ctx.fill();
    ctx.globalAlpha = 1;
    ctx.strokeStyle = '#eee';
    ctx.beginPath();
    pts.forEach(([v, a], i) => (i ? ctx.lineTo : ctx.moveTo).call(ctx, toX(v), toY(a)));
    ctx.stroke();
    pts.forEach(([v, a], i) => {
      ctx.beginPath();
      ctx.arc(toX(v), toY(a), i === selected ? 5 : 4, 0, 2 * Math.PI);
      ctx.fillStyle = i === selected ? '#ffcc33' : '#fff';
      ctx.fill();
    });
  }
  function movePoint(i, x, y) { // between its neighbours, so the points stay in order
    const pts = state.opacity, [lo, hi] = domain();
    const vlo = i > 0 ? pts[i - 1][0] : lo, vhi = i < pts.length - 1 ? pts[i + 1][0] : hi;
    pts[i] = [clamp(fromX(x), vlo, vhi), clamp(fromY(y), 0, 1)];
  }
  function removePoint(i) {
    if (i < 0 || state.opacity.length <= 1)
      return;
    state.opacity.splice(i, 1);
    selected = -1;
    changed();
  }
  ui.tf.addEventListener('pointerdown', (e) => {
    if (e.button !== 0 || !fieldInfo)
      return; // right-click removes, in contextmenu
    const [x, y] = canvasXY(e);
    selected = pick(x, y);
    if (selected < 0) { // a click on empty space adds a point there, grabbed at once
      const [lo, hi] = domain(), v = clamp(fromX(x), lo, hi);
      selected = state.opacity.findIndex(([pv]) => pv > v);
      if (selected < 0)
        selected = state.opacity.length;
      state.opacity.splice(selected, 0, [v, clamp(fromY(y), 0, 1)]);
    }
    dragging = true;
    ui.tf.setPointerCapture(e.pointerId);
    changed();
  });
  ui.tf.addEventListener('pointermove', (e) => {
    if (!dragging)
      return;
    movePoint(selected, ...canvasXY(e));
    changed();
  });
  for (const type of ['pointerup', 'pointercancel'])
    ui.tf.addEventListener(type, () => { dragging = false; });
  ui.tf.addEventListener('contextmenu', (e) => {
    e.preventDefault();
    removePoint(pick(...canvasXY(e)));
  });
  ui['tf-remove'].addEventListener('click', () => removePoint(selected));
  ui['tf-reset'].addEventListener('click', () => {
    state.range = fieldInfo.range.slice();
    state.opacity = defaultOpacity();
    selected = -1;
    syncInputs();
    changed();
  });
  function defaultOpacity() { // transparent at the low end, a little in the middle, dense at the top
    const [lo, hi] = state.range;
    return [[lo, 0], [(lo + hi) / 2, 0.3], [hi, 0.8]];
  }

  function drawScalarBar() {
    const ctx = ui.scalarbar.getContext('2d'), w = ui.scalarbar.width, h = ui.scalarbar.height;
    ctx.clearRect(0, 0, w, h);
    ctx.fillStyle = colormapGradient(ctx, PAD, w - PAD);
    ctx.fillRect(PAD, 4, w - 2 * PAD, 18);
    ctx.fillStyle = '#ccc';
    ctx.font = '11px system-ui, sans-serif';
    const [lo, hi] = state.range, label = (v) => String(+v.toPrecision(4));
    ctx.textAlign = 'left';
    ctx.fillText(label(lo), PAD, h - 6);
    ctx.textAlign = 'center';
    ctx.fillText(label((lo + hi) / 2), w / 2, h - 6);
    ctx.textAlign = 'right';
    ctx.fillText(label(hi), w - PAD, h - 6);
  }

  // --- pickers and loading ----------------------------------------------------------------------
  function fill(select, names) {
    select.replaceChildren(...names.map((n) => new Option(n, n)));
  }
  function syncInputs() {
    ui.dataset.value = state.dataset;
    ui.field.value = state.field;
    ui.step.max = Math.max(0, (info ? info.steps : 1) - 1);
    ui.step.value = state.step;
    const t = info && info.times ? info.times[state.step] : undefined;
    ui['step-label'].textContent = t === undefined ? state.step : `${state.step} (t = ${t})`;
    ui.colormap.value = state.colormap;
    ui['range-lo'].value = round(state.range[0]);
    ui['range-hi'].value = round(state.range[1]);
    ui.shade.checked = state.shade;
    ui.iso.value = state.iso;
    ui.slice.value = state.slice;
    ui['surface-opacity'].value = state.surfaceOpacity;
    ui.width.value = state.size[0];
    ui.height.value = state.size[1];
  }
  const numbers = (s, n) => { // n finite numbers from "a,b,c", else null
    const v = (s || '').split(',').map(Number);
    return v.length === n && v.every(Number.isFinite) ? v : null;
  };

  // A hash (a URLSearchParams) gives what it has; the rest comes from the dataset.
  async function loadDataset(name, hash = new URLSearchParams()) {
    info = await apiJson('/api/datasets/' + encodeURIComponent(name));
    state.dataset = name;
    fill(ui.field, info.fields.map((f) => f.name));
    const step = parseInt(hash.get('step'), 10);
    state.step = step >= 0 && step < info.steps ? step : 0;
    const size = numbers(hash.get('size'), 2);
    if (size && size.every((s) => s >= 1))
      state.size = size.map(Math.round);
    const fov = parseFloat(hash.get('fov'));
    state.fov = fov > 0 && fov < 180 ? fov : 30;
    const eye = numbers(hash.get('eye'), 3), at = numbers(hash.get('at'), 3), up = numbers(hash.get('up'), 3);
    if (eye && at && up)
      [state.eye, state.at, state.up] = [eye, at, up];
    else
      fitCamera();
    const cm = hash.get('colormap');
    state.colormap = colormaps.some((c) => c.name === cm) ? cm : state.colormap || colormaps[0].name;
    state.shade = hash.get('shade') === '1';
    state.iso = (hash.get('iso') || '').replace(/\s+/g, '');
    state.slice = hash.get('slice') || '';
    const so = parseFloat(hash.get('surface-opacity'));
    state.surfaceOpacity = so > 0 && so <= 1 ? so : 1;
    const field = hash.get('field');
    selectField(info.fields.some((f) => f.name === field) ? field : info.field || info.fields[0].name, hash);
  }
  function selectField(name, hash = new URLSearchParams()) {
    fieldInfo = info.fields.find((f) => f.name === name);
    state.field = name;
    state.range = numbers(hash.get('range'), 2) || fieldInfo.range.slice();
    const op = (hash.get('opacity') || '').split(',').map((p) => p.split(':').map(Number));
    const ok = op.length >= 1 && op.every((p) => p.length === 2 && p.every(Number.isFinite));
    state.opacity = ok ? op : defaultOpacity();
    selected = -1;
    syncInputs();
    changed();
  }

  const onInput = (el, fn) => el.addEventListener('change', () => { fn(); syncInputs(); changed(); });
  ui.dataset.addEventListener('change', () => loadDataset(ui.dataset.value).catch((e) => say(e.message, true)));
  ui.field.addEventListener('change', () => selectField(ui.field.value));
  ui.step.addEventListener('input', () => { state.step = +ui.step.value; syncInputs(); changed(); });
  onInput(ui.colormap, () => { state.colormap = ui.colormap.value; });
  onInput(ui['range-lo'], () => { state.range[0] = parseFloat(ui['range-lo'].value) || 0; });
  onInput(ui['range-hi'], () => { state.range[1] = parseFloat(ui['range-hi'].value) || 0; });
  onInput(ui.shade, () => { state.shade = ui.shade.checked; });
  onInput(ui.iso, () => { state.iso = ui.iso.value.replace(/\s+/g, ''); });
  onInput(ui.slice, () => { state.slice = ui.slice.value.trim(); });
  onInput(ui['surface-opacity'], () => {
    const a = parseFloat(ui['surface-opacity'].value);
    state.surfaceOpacity = a > 0 && a <= 1 ? a : 1;
  });
  onInput(ui.width, () => { state.size[0] = clamp(Math.round(+ui.width.value) || 512, 16, 4096); });
  onInput(ui.height, () => { state.size[1] = clamp(Math.round(+ui.height.value) || 512, 16, 4096); });
  ui['camera-reset'].addEventListener('click', () => { if (info) { fitCamera(); changed(); } });
  // A URL pasted into this tab: hash changes of our own (replaceState) fire no event.
  window.addEventListener('hashchange', () => {
    const hash = new URLSearchParams(location.hash.slice(1));
    loadDataset(hash.get('dataset') || state.dataset, hash).catch((e) => say(e.message, true));
  });

  async function start() {
    const hash = new URLSearchParams(location.hash.slice(1));
    colormaps = (await apiJson('/api/colormaps')).colormaps;
    fill(ui.colormap, colormaps.map((c) => c.name));
    const list = (await apiJson('/api/datasets')).datasets;
    fill(ui.dataset, list.map((d) => d.name));
    if (!list.length)
      return say('this server has no datasets', true);
    const name = list.some((d) => d.name === hash.get('dataset')) ? hash.get('dataset') : list[0].name;
    await loadDataset(name, hash);
  }

  // For tests and scripts: the request whose picture is shown, whether the loop is quiet, and
  // where an opacity point is on the page.
  window.viewerState = () => (shown ? JSON.parse(JSON.stringify(shown.body)) : null);
  window.viewerIdle = () => !inFlight && !pending && shown !== null && ui.view.complete;
  window.viewerSerial = () => serial;
  window.viewerOpacityPoint = (i) => {
    const r = ui.tf.getBoundingClientRect(), [v, a] = state.opacity[i];
    return {x: r.left + toX(v) * r.width / ui.tf.width, y: r.top + toY(a) * r.height / ui.tf.height};
  };

  start().catch((e) => say(e.message, true));
})();
