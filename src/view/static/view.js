// mavswarm live view: a top-down map in metres around home (x east, y
// north), the vehicle list and the clock's controls. Live: frames from
// GET /view/stream (server-sent events, delta-encoded integer arrays, see
// src/view/frame.rs); every action through the control endpoint's routes.
// Replay (mavswarm view DIR): the whole recording from GET /view/replay,
// drawn at the slider's time.
'use strict';

const FIELDS = 7; // n dm, e dm, up dm, yaw deg, speed dm/s, state byte, battery %
const F_ARMED = 1, F_AIR = 2, F_FAILSAFE = 4, F_CRASHED = 8;
const COLOURS = { disarmed: '#8a8f98', armed: '#d9a400', air: '#1f7ae0', failsafe: '#f06a00', crashed: '#b00020' };
const $ = (id) => document.getElementById(id);

const S = {
  mode: 'live',
  hz: 10,
  gen: null,
  modes: [],
  meta: [],          // [id, network, sysid, kind, airframe, flavor, gcs, api]
  vals: [],          // absolute integers, FIELDS per vehicle
  targets: [],       // [row, n dm, e dm, up dm] flattened
  clock: null,
  frames: 0,
  trails: new Map(), // id -> [[n, e], ...]
  lastTrailT: -1,
  world: null,
  plans: null,
  events: [],
  eventsNext: 0,
  collisions: [],    // [n, e, t]
  sel: null,         // selected vehicle id
  view: { cx: 0, cy: 0, scale: 2 }, // metres at the centre, pixels per metre
  fitted: false,
  dirty: true,
  replay: null,
};

// ---------- helpers ----------
function message(text, bad) {
  const m = $('message');
  m.textContent = text;
  m.style.color = bad ? '#a00' : '#555';
}

async function api(method, path, body) {
  const opts = { method, headers: {} };
  if (body !== undefined) {
    opts.headers['Content-Type'] = 'application/json';
    opts.body = JSON.stringify(body);
  }
  let res;
  try {
    res = await fetch(path, opts);
  } catch (e) {
    message(`${method} ${path}: ${e}`, true);
    return null;
  }
  let data = null;
  try { data = await res.json(); } catch (e) { data = null; }
  if (!res.ok) {
    message(`${method} ${path}: ${res.status} ${data && data.error ? data.error : ''}`, true);
    return null;
  }
  return data;
}

function stateOf(flags) {
  if (flags & F_CRASHED) return 'crashed';
  if (flags & F_FAILSAFE) return 'failsafe';
  if (flags & F_AIR) return 'air';
  if (flags & F_ARMED) return 'armed';
  return 'disarmed';
}

function vehicle(i) {
  const b = i * FIELDS, v = S.vals, m = S.meta[i];
  return {
    i, id: m[0], network: m[1], sysid: m[2], kind: m[3], airframe: m[4], flavor: m[5], gcs: m[6], api: m[7],
    n: v[b] / 10, e: v[b + 1] / 10, up: v[b + 2] / 10, yaw: v[b + 3], speed: v[b + 4] / 10,
    flags: v[b + 5] & 15, mode: S.modes[v[b + 5] >> 4] || '?', batt: v[b + 6],
  };
}

function count() { return S.meta.length; }

function indexOfId(id) {
  for (let i = 0; i < S.meta.length; i++) if (S.meta[i][0] === id) return i;
  return -1;
}

// ---------- live stream ----------
function applyFrame(text) {
  const f = JSON.parse(text);
  if (f.key) {
    S.meta = f.meta;
    S.modes = f.modes;
    S.vals = f.v;
    S.gen = f.gen;
    const ids = new Set(S.meta.map((m) => m[0]));
    for (const id of [...S.trails.keys()]) if (!ids.has(id)) S.trails.delete(id);
  } else {
    const v = S.vals, d = f.v;
    if (d.length !== v.length) return; // a key frame follows a fleet change
    for (let k = 0; k < d.length; k++) v[k] += d[k];
  }
  S.targets = f.tg;
  const reset = S.clock && f.clock.sim_time_s + 1e-9 < S.clock.sim_time_s;
  S.clock = f.clock;
  if (reset) { S.trails.clear(); S.lastTrailT = -1; S.collisions = []; }
  S.frames++;
  noteTrails(S.clock.sim_time_s);
  S.dirty = true;
  if (!S.fitted && count() > 0) { fitAll(); S.fitted = true; }
  document.body.dataset.frames = String(S.frames);
}

function connect() {
  const es = new EventSource(`/view/stream?hz=${S.hz}`);
  es.onopen = () => { $('conn').textContent = 'live'; $('conn').className = 'ok'; };
  es.onmessage = (ev) => { applyFrame(ev.data); };
  es.onerror = () => { $('conn').textContent = 'reconnecting…'; $('conn').className = 'bad'; };
}

// Trails: one point per vehicle every half second of simulated time;
// fewer points for big fleets.
function trailLen() { return count() > 2000 ? 12 : count() > 500 ? 24 : 60; }

function noteTrails(t) {
  if (S.lastTrailT >= 0 && t - S.lastTrailT < 0.5) return;
  S.lastTrailT = t;
  const len = trailLen();
  for (let i = 0; i < count(); i++) {
    const id = S.meta[i][0], b = i * FIELDS;
    let tr = S.trails.get(id);
    if (!tr) { tr = []; S.trails.set(id, tr); }
    tr.push([S.vals[b] / 10, S.vals[b + 1] / 10]);
    if (tr.length > len) tr.splice(0, tr.length - len);
  }
}

async function pollEvents() {
  const page = await api('GET', `/events?since=${S.eventsNext}`);
  if (page) {
    S.eventsNext = page.next;
    for (const e of page.events) {
      S.events.push(e);
      if (e.kind === 'collision' || e.kind === 'crash') S.collisions.push([e.pos_ned_m[0], e.pos_ned_m[1], e.t_s]);
    }
    if (S.events.length > 200) S.events.splice(0, S.events.length - 200);
    if (S.collisions.length > 2000) S.collisions.splice(0, S.collisions.length - 2000);
    if (page.events.length) { renderEvents(); S.dirty = true; }
  }
}

function renderEvents() {
  const ol = $('events');
  ol.textContent = '';
  for (const e of S.events.slice(-50).reverse()) {
    const li = document.createElement('li');
    let what = e.kind;
    if (e.other_sysid !== undefined) what += ` with sysid ${e.other_sysid}`;
    if (e.obstacle !== undefined) what += ` with obstacle ${e.obstacle}`;
    if (e.reason) what += `: ${e.reason}`;
    li.textContent = `${e.t_s.toFixed(1)} s sysid ${e.sysid}: ${what}`;
    ol.appendChild(li);
  }
}

async function pollPlans() {
  const p = await api('GET', '/view/plans');
  if (p) { S.plans = p; S.dirty = true; }
}

// ---------- map ----------
const canvas = $('map');
const ctx = canvas.getContext('2d');

function resize() {
  const r = canvas.getBoundingClientRect();
  const dpr = window.devicePixelRatio || 1;
  canvas.width = Math.max(1, Math.round(r.width * dpr));
  canvas.height = Math.max(1, Math.round(r.height * dpr));
  S.dirty = true;
}

function toScreen(n, e) {
  const w = canvas.width, h = canvas.height, k = S.view.scale * (window.devicePixelRatio || 1);
  return [w / 2 + (e - S.view.cx) * k, h / 2 - (n - S.view.cy) * k];
}

function toWorld(px, py) {
  const dpr = window.devicePixelRatio || 1, k = S.view.scale * dpr;
  return [S.view.cy - (py * dpr - canvas.height / 2) / k, S.view.cx + (px * dpr - canvas.width / 2) / k];
}

function fitAll() {
  let nmin = Infinity, nmax = -Infinity, emin = Infinity, emax = -Infinity;
  for (let i = 0; i < count(); i++) {
    const b = i * FIELDS, n = S.vals[b] / 10, e = S.vals[b + 1] / 10;
    nmin = Math.min(nmin, n); nmax = Math.max(nmax, n); emin = Math.min(emin, e); emax = Math.max(emax, e);
  }
  if (!isFinite(nmin)) { nmin = nmax = emin = emax = 0; }
  const r = canvas.getBoundingClientRect();
  const span = Math.max(nmax - nmin, emax - emin, 20) * 1.3;
  S.view.cx = (emin + emax) / 2;
  S.view.cy = (nmin + nmax) / 2;
  S.view.scale = Math.min(r.width, r.height) / span;
  S.dirty = true;
}

function zoom(f, px, py) {
  const r = canvas.getBoundingClientRect();
  if (px === undefined) { px = r.width / 2; py = r.height / 2; }
  const [n0, e0] = toWorld(px, py);
  S.view.scale = Math.min(2000, Math.max(1e-4, S.view.scale * f));
  const [n1, e1] = toWorld(px, py);
  S.view.cx += e0 - e1; S.view.cy += n0 - n1;
  S.dirty = true;
}

// A marker's outline in its own frame (x forward, y right), pixels.
const SHAPES = {
  multirotor: null, // a circle with a heading tick
  plane: [[7, 0], [-5, 5], [-2, 0], [-5, -5]],
  rover: [[5, 4], [5, -4], [-5, -4], [-5, 4]],
  boat: [[7, 0], [2, 4], [-5, 4], [-5, -4], [2, -4]],
};

function addMarker(path, kind, x, y, yawDeg, size) {
  const a = (yawDeg * Math.PI) / 180, c = Math.cos(a), s = Math.sin(a);
  // Screen: forward (north at yaw 0) is up; x right is east.
  const pt = (f, r) => [x + (f * s + r * c) * size, y + (-f * c + r * s) * size];
  const shape = SHAPES[kind];
  if (!shape) {
    path.moveTo(x + 5 * size, y);
    path.arc(x, y, 5 * size, 0, 2 * Math.PI);
    const [hx, hy] = pt(8, 0);
    path.moveTo(x, y); path.lineTo(hx, hy);
    return;
  }
  shape.forEach(([f, r], k) => { const [px, py] = pt(f, r); if (k === 0) path.moveTo(px, py); else path.lineTo(px, py); });
  path.closePath();
}

function polyPath(pts) {
  const p = new Path2D();
  pts.forEach(([n, e], k) => { const [x, y] = toScreen(n, e); if (k === 0) p.moveTo(x, y); else p.lineTo(x, y); });
  p.closePath();
  return p;
}

function circlePath(n, e, r) {
  const p = new Path2D(), [x, y] = toScreen(n, e);
  const k = S.view.scale * (window.devicePixelRatio || 1);
  p.arc(x, y, Math.max(1, r * k), 0, 2 * Math.PI);
  return p;
}

function niceStep(x) {
  const p = Math.pow(10, Math.floor(Math.log10(x)));
  for (const m of [1, 2, 5, 10]) if (m * p >= x) return m * p;
  return 10 * p;
}

function drawGrid(dpr) {
  const w = canvas.width, h = canvas.height, k = S.view.scale * dpr;
  const step = niceStep(80 * dpr / k);
  const [nTop, eLeft] = toWorld(0, 0), [nBot, eRight] = toWorld(w / dpr, h / dpr);
  ctx.strokeStyle = '#dde2d6'; ctx.lineWidth = 1;
  ctx.beginPath();
  for (let e = Math.ceil(eLeft / step) * step; e <= eRight; e += step) { const [x] = toScreen(0, e); ctx.moveTo(x, 0); ctx.lineTo(x, h); }
  for (let n = Math.ceil(nBot / step) * step; n <= nTop; n += step) { const [, y] = toScreen(n, 0); ctx.moveTo(0, y); ctx.lineTo(w, y); }
  ctx.stroke();
  $('scale').textContent = `grid ${step} m`;
  // Home.
  const [hx, hy] = toScreen(0, 0);
  ctx.strokeStyle = '#556'; ctx.lineWidth = 1.5 * dpr;
  ctx.beginPath(); ctx.moveTo(hx - 8 * dpr, hy); ctx.lineTo(hx + 8 * dpr, hy); ctx.moveTo(hx, hy - 8 * dpr); ctx.lineTo(hx, hy + 8 * dpr); ctx.stroke();
  ctx.fillStyle = '#556'; ctx.font = `${11 * dpr}px system-ui`; ctx.fillText('home', hx + 6 * dpr, hy + 14 * dpr);
}

// Terrain contours by marching squares over the sampled grid.
function drawTerrain(dpr) {
  const t = S.world && S.world.terrain;
  if (!t) return;
  const n = t.n, hgt = t.heights_m;
  let lo = Infinity, hi = -Infinity;
  for (const v of hgt) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  const step = niceStep((hi - lo) / 12);
  const at = (i, j) => hgt[i * n + j];
  const pos = (i, j) => [t.north_m - i * t.step_m, t.west_m + j * t.step_m];
  ctx.lineWidth = 1 * dpr;
  for (let level = Math.ceil(lo / step) * step; level <= hi; level += step) {
    ctx.strokeStyle = Math.abs(level / step) % 5 === 0 ? '#a08a6a' : '#c9b99c';
    ctx.beginPath();
    for (let i = 0; i < n - 1; i++) {
      for (let j = 0; j < n - 1; j++) {
        const c = [at(i, j), at(i, j + 1), at(i + 1, j + 1), at(i + 1, j)];
        const p = [pos(i, j), pos(i, j + 1), pos(i + 1, j + 1), pos(i + 1, j)];
        const pts = [];
        for (let k = 0; k < 4; k++) {
          const a = c[k], b = c[(k + 1) % 4];
          if ((a < level) !== (b < level)) {
            const f = (level - a) / (b - a), pa = p[k], pb = p[(k + 1) % 4];
            pts.push([pa[0] + f * (pb[0] - pa[0]), pa[1] + f * (pb[1] - pa[1])]);
          }
        }
        for (let k = 0; k + 1 < pts.length; k += 2) {
          const [x0, y0] = toScreen(pts[k][0], pts[k][1]), [x1, y1] = toScreen(pts[k + 1][0], pts[k + 1][1]);
          ctx.moveTo(x0, y0); ctx.lineTo(x1, y1);
        }
      }
    }
    ctx.stroke();
  }
}

function drawWorld(dpr) {
  const w = S.world;
  if (!w) return;
  ctx.fillStyle = '#a9d3f2'; ctx.strokeStyle = '#5a9bd0'; ctx.lineWidth = 1 * dpr;
  for (const a of w.water) {
    let p = null;
    if (a.poly) p = polyPath(a.poly);
    else if (a.circle) p = circlePath(a.circle[0], a.circle[1], a.circle[2]);
    else if (a.below && w.terrain) {
      // Water wherever the sampled ground is below the level.
      const t = w.terrain, k = S.view.scale * dpr, s = t.step_m * k + 1;
      for (let i = 0; i < t.n; i++) for (let j = 0; j < t.n; j++) {
        if (t.heights_m[i * t.n + j] < a.level_m) {
          const [x, y] = toScreen(t.north_m - i * t.step_m, t.west_m + j * t.step_m);
          ctx.fillRect(x - s / 2, y - s / 2, s, s);
        }
      }
    }
    if (p) { ctx.fill(p); ctx.stroke(p); }
  }
  drawTerrain(dpr);
  ctx.fillStyle = '#7d7f86aa'; ctx.strokeStyle = '#4b4d55';
  for (const o of w.obstacles) {
    let p;
    if (o.box) {
      const [n, e] = o.box, [hf, hr] = o.half, a = (o.yaw_deg * Math.PI) / 180, c = Math.cos(a), s = Math.sin(a);
      const corner = (f, r) => [n + f * c - r * s, e + f * s + r * c];
      p = polyPath([corner(hf, hr), corner(hf, -hr), corner(-hf, -hr), corner(-hf, hr)]);
    } else if (o.cylinder) p = circlePath(o.cylinder[0], o.cylinder[1], o.cylinder[2]);
    else if (o.sphere) p = circlePath(o.sphere[0], o.sphere[1], o.sphere[2]);
    else if (o.poly) p = polyPath(o.poly);
    if (p) { ctx.fill(p); ctx.stroke(p); }
  }
}

function drawZone(z) {
  return z.poly ? polyPath(z.poly) : circlePath(z.circle[0], z.circle[1], z.circle[2]);
}

function drawPlans(dpr) {
  const p = S.plans;
  if (!p) return;
  ctx.lineWidth = 1.5 * dpr;
  ctx.setLineDash([6 * dpr, 4 * dpr]);
  for (const f of p.fences) {
    ctx.strokeStyle = '#2e7d32';
    for (const z of f.inc) ctx.stroke(drawZone(z));
    ctx.strokeStyle = '#c62828';
    for (const z of f.exc) ctx.stroke(drawZone(z));
  }
  ctx.setLineDash([3 * dpr, 3 * dpr]);
  ctx.strokeStyle = '#6a1b9a'; ctx.fillStyle = '#6a1b9a';
  const few = p.vehicles.length <= 200;
  for (const v of p.vehicles) {
    if (!v.wp.length) continue;
    const path = new Path2D();
    v.wp.forEach(([n, e], k) => { const [x, y] = toScreen(n, e); if (k === 0) path.moveTo(x, y); else path.lineTo(x, y); });
    ctx.stroke(path);
    if (few) {
      v.wp.forEach(([n, e]) => { const [x, y] = toScreen(n, e); ctx.fillRect(x - 2.5 * dpr, y - 2.5 * dpr, 5 * dpr, 5 * dpr); });
    }
  }
  ctx.setLineDash([]);
}

function drawTrails(dpr, trails) {
  // Four strokes, oldest faintest: one path per age quarter for the fleet.
  ctx.lineWidth = 1.2 * dpr;
  for (let q = 0; q < 4; q++) {
    const path = new Path2D();
    for (const tr of trails) {
      const m = tr.length;
      if (m < 2) continue;
      const a = Math.floor((q * (m - 1)) / 4), b = Math.floor(((q + 1) * (m - 1)) / 4);
      for (let k = a; k <= b; k++) {
        const [x, y] = toScreen(tr[k][0], tr[k][1]);
        if (k === a) path.moveTo(x, y); else path.lineTo(x, y);
      }
    }
    ctx.strokeStyle = `rgba(40, 60, 110, ${0.12 + 0.18 * q})`;
    ctx.stroke(path);
  }
}

function draw() {
  S.dirty = false;
  const dpr = window.devicePixelRatio || 1;
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  ctx.fillStyle = '#eef1ea';
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  drawGrid(dpr);
  drawWorld(dpr);
  drawPlans(dpr);
  if ($('opt-trails').checked) drawTrails(dpr, S.mode === 'replay' ? (S.replay ? replayTrails() : []) : Array.from(S.trails.values()));
  // Targets: small crosses joined to their vehicle.
  ctx.strokeStyle = '#00897b'; ctx.lineWidth = 1 * dpr;
  ctx.beginPath();
  for (let k = 0; k + 3 < S.targets.length; k += 4) {
    const row = S.targets[k];
    if (row >= count()) continue;
    const [x, y] = toScreen(S.targets[k + 1] / 10, S.targets[k + 2] / 10);
    const b = row * FIELDS, [vx, vy] = toScreen(S.vals[b] / 10, S.vals[b + 1] / 10);
    ctx.moveTo(x - 4 * dpr, y - 4 * dpr); ctx.lineTo(x + 4 * dpr, y + 4 * dpr);
    ctx.moveTo(x + 4 * dpr, y - 4 * dpr); ctx.lineTo(x - 4 * dpr, y + 4 * dpr);
    ctx.moveTo(vx, vy); ctx.lineTo(x, y);
  }
  ctx.stroke();
  // Collisions and crashes.
  ctx.strokeStyle = '#b00020'; ctx.lineWidth = 2 * dpr;
  ctx.beginPath();
  for (const [n, e] of S.collisions) {
    const [x, y] = toScreen(n, e);
    ctx.moveTo(x - 6 * dpr, y - 6 * dpr); ctx.lineTo(x + 6 * dpr, y + 6 * dpr);
    ctx.moveTo(x + 6 * dpr, y - 6 * dpr); ctx.lineTo(x - 6 * dpr, y + 6 * dpr);
  }
  ctx.stroke();
  // Vehicles: one path per state colour.
  const n = count(), size = (n > 1000 ? 0.7 : 1) * dpr;
  const paths = {};
  for (const k of Object.keys(COLOURS)) paths[k] = new Path2D();
  const w = canvas.width, h = canvas.height;
  for (let i = 0; i < n; i++) {
    const b = i * FIELDS;
    const [x, y] = toScreen(S.vals[b] / 10, S.vals[b + 1] / 10);
    if (x < -20 || y < -20 || x > w + 20 || y > h + 20) continue;
    addMarker(paths[stateOf(S.vals[b + 5] & 15)], S.meta[i][3], x, y, S.vals[b + 3], size);
  }
  ctx.lineWidth = 1.5 * dpr;
  for (const [k, p] of Object.entries(paths)) {
    ctx.fillStyle = COLOURS[k] + 'cc'; ctx.strokeStyle = COLOURS[k];
    ctx.fill(p); ctx.stroke(p);
  }
  const si = S.sel === null ? -1 : indexOfId(S.sel);
  if (si >= 0) {
    const b = si * FIELDS, [x, y] = toScreen(S.vals[b] / 10, S.vals[b + 1] / 10);
    ctx.strokeStyle = '#000'; ctx.lineWidth = 2 * dpr;
    ctx.beginPath(); ctx.arc(x, y, 11 * dpr, 0, 2 * Math.PI); ctx.stroke();
  }
  if ($('opt-labels').checked && (n <= 300 || S.view.scale > 3)) {
    ctx.fillStyle = '#1d2430'; ctx.font = `${11 * dpr}px system-ui`;
    for (let i = 0; i < n; i++) {
      const b = i * FIELDS, [x, y] = toScreen(S.vals[b] / 10, S.vals[b + 1] / 10);
      if (x < -20 || y < -20 || x > w + 20 || y > h + 20) continue;
      const label = n <= 50 && S.vals[b + 5] & F_AIR ? `${S.meta[i][2]} · ${(S.vals[b + 2] / 10).toFixed(0)} m` : String(S.meta[i][2]);
      ctx.fillText(label, x + 8 * dpr, y - 6 * dpr);
    }
  }
}

function loop() {
  if (S.dirty) draw();
  requestAnimationFrame(loop);
}

// ---------- panel ----------
function fmt(x, d) { return Number.isFinite(x) ? x.toFixed(d) : '–'; }

function renderClock() {
  const c = S.clock;
  if (!c) return;
  $('clock-time').textContent = `${c.sim_time_s.toFixed(2)} s`;
  $('clock-paused').textContent = c.paused ? 'paused' : '';
  $('clock-speed').textContent = String(c.speed);
  $('clock-rtf').textContent = c.real_time_factor.toFixed(2);
  $('clock-vehicles').textContent = String(c.vehicles);
}

const MAX_ROWS = 200;

function renderList() {
  const f = $('filter').value.trim().toLowerCase();
  const tbody = document.querySelector('#vehicle-table tbody');
  const rows = [];
  let matched = 0;
  for (let i = 0; i < count(); i++) {
    const v = vehicle(i);
    if (f) {
      const hay = `${v.sysid} ${v.kind} ${v.mode} ${v.airframe} ${v.flavor} ${stateOf(v.flags)}`;
      if (!f.split(/\s+/).every((w) => hay.includes(w))) continue;
    }
    matched++;
    if (rows.length < MAX_ROWS) rows.push(v);
  }
  // Reuse row elements: the list redraws twice a second.
  while (tbody.rows.length > rows.length) tbody.deleteRow(-1);
  while (tbody.rows.length < rows.length) {
    const tr = tbody.insertRow();
    for (const c of ['sysid', 'kind', 'mode', 'armed', 'alt', 'speed', 'batt']) tr.insertCell().className = c;
    tr.addEventListener('click', () => select(Number(tr.dataset.id)));
  }
  rows.forEach((v, k) => {
    const tr = tbody.rows[k];
    tr.dataset.id = String(v.id);
    tr.dataset.sysid = String(v.sysid);
    tr.className = v.id === S.sel ? 'sel' : '';
    const cells = tr.cells;
    const set = (c, t) => { if (cells[c].textContent !== t) cells[c].textContent = t; };
    set(0, String(v.sysid)); set(1, v.kind); set(2, v.mode); set(3, v.flags & F_ARMED ? 'yes' : 'no');
    set(4, fmt(v.up, 1)); set(5, fmt(v.speed, 1)); set(6, v.batt < 0 ? '–' : `${v.batt}%`);
    cells[0].style.borderLeft = `4px solid ${COLOURS[stateOf(v.flags)]}`;
  });
  $('list-more').textContent = matched > rows.length ? `${matched - rows.length} more (filter to narrow)` : (f ? `${matched} of ${count()}` : '');
}

function renderDetails() {
  const box = $('details');
  const i = S.sel === null ? -1 : indexOfId(S.sel);
  if (i < 0) { box.hidden = true; return; }
  box.hidden = false;
  const v = vehicle(i);
  $('d-title').textContent = `sysid ${v.sysid}`;
  const kv = [
    ['id', `${v.id} (network ${v.network})`],
    ['kind', `${v.kind}, ${v.airframe}, ${v.flavor}`],
    ['state', stateOf(v.flags)],
    ['mode', v.mode],
    ['armed', v.flags & F_ARMED ? 'yes' : 'no'],
    ['position', `n ${fmt(v.n, 1)} m, e ${fmt(v.e, 1)} m`],
    ['altitude', `${fmt(v.up, 1)} m above home`],
    ['heading', `${v.yaw}°`],
    ['ground speed', `${fmt(v.speed, 1)} m/s`],
    ['battery', v.batt < 0 ? 'not modelled' : `${v.batt}%`],
    ['gcs port', v.gcs],
    ['api port', v.api],
  ];
  const t = $('d-telemetry');
  if (t.rows.length !== kv.length) {
    t.textContent = '';
    for (const [k] of kv) { const r = t.insertRow(); r.insertCell().textContent = k; r.insertCell(); }
  }
  kv.forEach(([, val], k) => { const c = t.rows[k].cells[1]; if (c.textContent !== val) c.textContent = val; });
}

function select(id) {
  S.sel = id;
  const i = indexOfId(id);
  if (i >= 0) {
    const v = vehicle(i);
    $('tp-n').value = Math.round(v.n); $('tp-e').value = Math.round(v.e);
    $('tp-alt').value = Math.round(v.up); $('tp-yaw').value = v.yaw;
  }
  renderDetails(); renderList(); S.dirty = true;
}

function selected() {
  const i = S.sel === null ? -1 : indexOfId(S.sel);
  return i < 0 ? null : vehicle(i);
}

function netq(v) { return v.network ? `?network=${v.network}` : ''; }

function wireControls() {
  $('btn-pause').onclick = () => api('POST', '/pause');
  $('btn-resume').onclick = () => api('POST', '/resume');
  $('btn-step').onclick = () => api('POST', '/step', { seconds: Number($('step-seconds').value) });
  $('btn-speed').onclick = () => api('POST', '/speed', { speed: Number($('speed-input').value) });
  $('btn-reset').onclick = () => { if (confirm('Reset the fleet to the scenario at time 0?')) api('POST', '/reset'); };
  $('btn-close').onclick = () => { S.sel = null; renderDetails(); S.dirty = true; };
  $('btn-teleport').onclick = async () => {
    const v = selected();
    if (!v) return;
    const body = { position_ned_m: [Number($('tp-n').value), Number($('tp-e').value), -Number($('tp-alt').value)], yaw_deg: Number($('tp-yaw').value) };
    if (await api('POST', `/vehicles/${v.sysid}/teleport${netq(v)}`, body)) message(`teleported sysid ${v.sysid}`);
  };
  $('btn-remove').onclick = async () => {
    const v = selected();
    if (!v) return;
    if (await api('DELETE', `/vehicles/${v.sysid}${netq(v)}`)) { message(`removed sysid ${v.sysid}`); S.sel = null; renderDetails(); }
  };
  $('btn-spawn').onclick = async () => {
    const body = {
      params: $('spawn-params').value,
      flavor: $('spawn-flavor').value,
      position_ned_m: [Number($('spawn-n').value), Number($('spawn-e').value), 0],
      yaw_deg: Number($('spawn-yaw').value),
    };
    const info = await api('POST', '/vehicles', body);
    if (info) {
      const r = $('spawn-result');
      r.textContent = `spawned sysid ${info.sysid} (${info.airframe}): gcs ${info.gcs_local} api ${info.api_local}`;
      r.dataset.sysid = String(info.sysid);
      r.dataset.gcs = info.gcs_local;
      message(r.textContent);
    }
  };
}

function wireMap() {
  let drag = null;
  canvas.addEventListener('mousedown', (ev) => { drag = { x: ev.clientX, y: ev.clientY, moved: false }; canvas.classList.add('dragging'); });
  window.addEventListener('mouseup', (ev) => {
    if (!drag) return;
    canvas.classList.remove('dragging');
    if (!drag.moved) pick(ev);
    drag = null;
  });
  window.addEventListener('mousemove', (ev) => {
    const r = canvas.getBoundingClientRect();
    const [n, e] = toWorld(ev.clientX - r.left, ev.clientY - r.top);
    $('cursor').textContent = `n ${n.toFixed(1)} m, e ${e.toFixed(1)} m`;
    if (!drag) return;
    const dx = ev.clientX - drag.x, dy = ev.clientY - drag.y;
    if (Math.abs(dx) + Math.abs(dy) > 2) drag.moved = true;
    S.view.cx -= dx / S.view.scale; S.view.cy += dy / S.view.scale;
    drag.x = ev.clientX; drag.y = ev.clientY;
    S.dirty = true;
  });
  canvas.addEventListener('wheel', (ev) => {
    ev.preventDefault();
    const r = canvas.getBoundingClientRect();
    zoom(ev.deltaY < 0 ? 1.2 : 1 / 1.2, ev.clientX - r.left, ev.clientY - r.top);
  }, { passive: false });
  $('btn-fit').onclick = fitAll;
  $('btn-zoom-in').onclick = () => zoom(1.5);
  $('btn-zoom-out').onclick = () => zoom(1 / 1.5);
  $('opt-trails').onchange = () => { S.dirty = true; };
  $('opt-labels').onchange = () => { S.dirty = true; };
  $('filter').oninput = renderList;
  window.addEventListener('resize', resize);
}

function pick(ev) {
  const r = canvas.getBoundingClientRect(), dpr = window.devicePixelRatio || 1;
  const px = (ev.clientX - r.left) * dpr, py = (ev.clientY - r.top) * dpr;
  let best = -1, bestD = (12 * dpr) ** 2;
  for (let i = 0; i < count(); i++) {
    const b = i * FIELDS, [x, y] = toScreen(S.vals[b] / 10, S.vals[b + 1] / 10);
    const d = (x - px) ** 2 + (y - py) ** 2;
    if (d < bestD) { bestD = d; best = i; }
  }
  if (best >= 0) select(S.meta[best][0]);
}

// ---------- replay ----------
function bsearch(t, x) {
  let lo = 0, hi = t.length - 1;
  if (hi < 0 || x <= t[0]) return 0;
  if (x >= t[hi]) return hi;
  while (hi - lo > 1) { const m = (lo + hi) >> 1; if (t[m] <= x) lo = m; else hi = m; }
  return lo;
}

function replayAt(t) {
  const R = S.replay;
  R.t = t;
  const vals = [];
  const targets = [];
  R.doc.vehicles.forEach((v, i) => {
    const k = bsearch(v.t, t), k1 = Math.min(k + 1, v.t.length - 1);
    const span = v.t[k1] - v.t[k], f = span > 0 ? Math.min(1, Math.max(0, (t - v.t[k]) / span)) : 0;
    const lerp = (a) => (a[k] === null ? 0 : a[k1] === null ? a[k] : a[k] + f * (a[k1] - a[k]));
    let st = v.st[k] | 0;
    if (R.crashAt[v.sysid] !== undefined && t >= R.crashAt[v.sysid]) st |= F_CRASHED;
    vals.push(Math.round(lerp(v.n) * 10), Math.round(lerp(v.e) * 10), Math.round(lerp(v.up) * 10),
      Math.round(((v.yaw[k] || 0) + 360) % 360), Math.round((v.spd[k] || 0) * 10), st | (v.mode[k] << 4), -1);
    if (v.tn[k] !== null && v.te[k] !== null) targets.push(i, Math.round(v.tn[k] * 10), Math.round(v.te[k] * 10), Math.round((v.tu[k] || 0) * 10));
  });
  S.vals = vals;
  S.targets = targets;
  S.collisions = R.hits.filter((h) => h[2] <= t);
  S.events = R.doc.events.filter((e) => e.t_s <= t).slice(-200).map((e) => ({ t_s: e.t_s, sysid: e.sysid, kind: e.event, reason: e.reason || e.mode || e.text || e.command }));
  const plans = { vehicles: [], fences: [] };
  for (const [sysid, wp] of Object.entries(R.missions)) {
    const last = wp.filter((m) => m[0] <= t).pop();
    if (last) plans.vehicles.push({ id: Number(sysid), wp: last[1], cur: 0, fence: null });
  }
  S.plans = plans;
  S.clock = { sim_time_s: t, speed: R.speed, paused: !R.playing, real_time_factor: R.playing ? R.speed : 0, vehicles: count() };
  $('replay-time').textContent = `${t.toFixed(1)} s / ${R.t1.toFixed(1)} s`;
  $('slider').value = String(Math.round(((t - R.t0) / Math.max(1e-9, R.t1 - R.t0)) * 1000));
  S.dirty = true;
}

function replayTrails() {
  const R = S.replay, out = [];
  for (const v of R.doc.vehicles) {
    const k1 = bsearch(v.t, R.t), k0 = bsearch(v.t, R.t - 30);
    const stride = Math.max(1, Math.floor((k1 - k0) / 60));
    const tr = [];
    for (let k = k0; k <= k1; k += stride) if (v.n[k] !== null) tr.push([v.n[k], v.e[k]]);
    out.push(tr);
  }
  return out;
}

async function startReplay() {
  document.body.classList.add('replay');
  $('replay-bar').hidden = false;
  $('conn').textContent = 'replay'; $('conn').className = 'ok';
  const doc = await api('GET', '/view/replay');
  if (!doc) return;
  let t0 = Infinity, t1 = -Infinity;
  for (const v of doc.vehicles) if (v.t.length) { t0 = Math.min(t0, v.t[0]); t1 = Math.max(t1, v.t[v.t.length - 1]); }
  if (!isFinite(t0)) { t0 = 0; t1 = 0; }
  const crashAt = {}, hits = [], missions = {};
  const byId = {};
  doc.vehicles.forEach((v) => { byId[v.sysid] = v; });
  for (const e of doc.events) {
    if ((e.event === 'crash' && crashAt[e.sysid] === undefined)) crashAt[e.sysid] = e.t_s;
    if (e.event === 'collision' || e.event === 'crash') {
      const v = byId[e.sysid];
      if (v) { const k = bsearch(v.t, e.t_s); if (v.n[k] !== null) hits.push([v.n[k], v.e[k], e.t_s]); }
    }
    if (e.event === 'mission_uploaded' && e.waypoints_ned_m) {
      (missions[e.sysid] = missions[e.sysid] || []).push([e.t_s, e.waypoints_ned_m.map((p) => [p[0], p[1], -p[2]])]);
    }
  }
  S.modes = doc.modes;
  S.meta = doc.vehicles.map((v) => [v.sysid, 0, v.sysid, v.kind, v.airframe, 'recorded', '–', '–']);
  S.replay = { doc, t0, t1, t: t0, playing: false, speed: 1, crashAt, hits, missions, last: null };
  replayAt(t0);
  S.frames = 1;
  document.body.dataset.frames = '1';
  fitAll(); S.fitted = true;
  renderEvents();
  $('slider').oninput = () => { const R = S.replay; replayAt(R.t0 + (Number($('slider').value) / 1000) * (R.t1 - R.t0)); renderEvents(); };
  $('replay-speed').onchange = () => { S.replay.speed = Number($('replay-speed').value); };
  $('btn-play').onclick = () => {
    const R = S.replay;
    R.playing = !R.playing;
    if (R.playing && R.t >= R.t1) replayAt(R.t0);
    R.last = performance.now();
    $('btn-play').textContent = R.playing ? 'pause' : 'play';
  };
  setInterval(() => {
    const R = S.replay;
    if (!R.playing) return;
    const now = performance.now(), dt = ((now - R.last) / 1000) * R.speed;
    R.last = now;
    const t = Math.min(R.t1, R.t + dt);
    replayAt(t);
    if (t >= R.t1) { R.playing = false; $('btn-play').textContent = 'play'; }
  }, 100);
  setInterval(renderEvents, 1000);
}

// ---------- start ----------
async function main() {
  const q = new URLSearchParams(location.search);
  const hz = Number(q.get('hz'));
  if (hz >= 1 && hz <= 30) S.hz = hz;
  resize();
  wireMap();
  wireControls();
  requestAnimationFrame(loop);
  setInterval(() => { renderClock(); renderList(); renderDetails(); }, 500);
  const info = await api('GET', '/view/info');
  S.mode = info ? info.mode : 'live';
  if (S.mode === 'replay') { await startReplay(); return; }
  const world = await api('GET', '/view/world');
  if (world) { S.world = world; S.dirty = true; }
  const frames = document.getElementById('frames');
  if (frames && world && world.local_origin) {
    frames.textContent = world.local_origin === 'fleet'
      ? ' · local frames: one for the fleet, from home'
      : ' · local frames: each vehicle from its spawn point';
  }
  connect();
  pollEvents(); pollPlans();
  setInterval(pollEvents, 1000);
  setInterval(pollPlans, 2000);
}

main();
