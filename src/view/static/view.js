// mavswarm live view: a top-down map in metres around home (x east, y
// north), the vehicle list and the clock's controls. Live: frames from
// GET /view/stream (server-sent events, delta-encoded integer arrays, see
// src/view/frame.rs); every action through the control endpoint's routes.
// Replay (mavswarm view DIR): the whole recording from GET /view/replay,
// drawn at the slider's time (#t=SECONDS in the address).
//
// Everything is drawn on one canvas; labels are placed so that no two
// overlap (the boxes drawn are kept in S.drawn for the tests), dense
// groups get one count badge each, collisions get a fading mark of their
// own. No library, nothing fetched from elsewhere.
'use strict';

const FIELDS = 7; // n dm, e dm, up dm, yaw deg, speed dm/s, state byte, battery %
const SLOW = 4;   // x: link byte, mission item, mission items, mission state
const F_ARMED = 1, F_AIR = 2, F_FAILSAFE = 4, F_CRASHED = 8;
const L_LOST = 1, L_CUT = 2, L_IMPAIRED = 4;
const COLOURS = { disarmed: '#8a8f98', armed: '#d9a400', air: '#1f7ae0', failsafe: '#f06a00', crashed: '#b00020' };
const COLLISION_COLOUR = '#c51acb';
const CRASH_COLOUR = '#b00020';
const FADE_S = 5;            // a collision's mark fades over this many seconds
const HEIGHT_MAX_M = 120;    // the top of the height ramp
const RAMP = ['#440154', '#3b528b', '#21918c', '#5ec962', '#fde725'];
const CLUSTER_CELL_PX = 96;  // clustering cell, CSS pixels
const CLUSTER_MIN = 6;       // vehicles in a cell that make it a group
const HIST_DT = 0.2, HIST_N = 300; // strip chart samples: 60 s at 5 Hz
const CHART_COLOURS = ['#1f77b4', '#2ca02c', '#9467bd', '#ff7f0e', '#17becf', '#8c564b', '#e377c2', '#7f7f7f'];
const MODE_SHOW = {
  manual: 'Manual', stabilized: 'Stabilized', althold: 'AltHold', poshold: 'PosHold', guided: 'Guided',
  mission: 'Mission', takeoff: 'Takeoff', land: 'Land', returntolaunch: 'RTL', hold: 'Hold', orbit: 'Orbit', follow: 'Follow',
};
const KIND_RANK = { plane: 0, multirotor: 1, boat: 2, rover: 3 };
const $ = (id) => document.getElementById(id);

const S = {
  mode: 'live',
  hz: 10,
  gen: null,
  modes: [],
  meta: [],          // [id, network, sysid, kind, airframe, flavor, gcs, api]
  rowOf: new Map(),  // id -> row
  vals: [],          // absolute integers, FIELDS per vehicle
  ground: [],        // ground under each vehicle, dm above home
  slow: [],          // SLOW integers per vehicle
  faults: [],        // per vehicle: [[unit, type, instance], ...]
  targets: [],       // [row, n dm, e dm, up dm] flattened
  clock: null,
  frames: 0,
  bytes: 0,
  trails: new Map(), // id -> [[n, e], ...]
  lastTrailT: -1,
  hist: new Map(),   // id -> {t, a, s: Float32Array(HIST_N), n, head}
  lastHistT: -1,
  world: null,
  plans: null,
  known: new Map(),  // id -> {sb, slow, fk}: what the events were derived from
  events: [],        // {t, id, sysid, net, kind, text, key?}
  groups: new Map(), // collision pair -> {t0, t, contacts: Set, a, b, obstacle, ...}
  eventsNext: 0,
  collisions: [],    // marks: {n, e, t, key}
  crashes: [],       // marks: {n, e, t, sysid}
  contactSeen: new Set(),
  sel: [],           // selected vehicle ids, the first is the one detailed
  view: { cx: 0, cy: 0, scale: 2 }, // metres at the centre, CSS pixels per metre
  autoFit: true,     // keep the fleet in view until the user pans or zooms
  dirty: true,
  replay: null,
  sort: { key: null, dir: 1 },
  colourBy: 'state',
  perf: { draw: 0, labels: 0, avg: 0, frameTimes: [], applied: 0 },
  drawn: { labels: [], clusters: [], xy: null, ids: [], collisions: 0, crashes: 0, w: 0, h: 0 },
  evDirty: true,
  networks: 1,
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
const STATE_SHOW = { crashed: 'crashed', failsafe: 'failsafe', air: 'in air', armed: 'armed', disarmed: 'off' };

function modeShow(name) {
  const k = String(name || '').toLowerCase().replace(/_/g, '');
  return MODE_SHOW[k] || name || '?';
}

function linkShow(l) {
  if (l & L_CUT) return 'cut';
  if (l & L_LOST) return 'lost';
  if (l & L_IMPAIRED) return 'impaired';
  return 'ok';
}

// "motor 1 off" as a person says it: "motor 1 failed"; cleared: "motor 1 restored".
function faultName(unit, instance) { return instance ? `${unit.replace(/_/g, ' ')} ${instance}` : unit.replace(/_/g, ' '); }
function faultText(unit, type, instance) {
  const u = faultName(unit, instance);
  if (type === 'ok') return `${u} restored`;
  if (type === 'off') return `${u} failed`;
  return `${u} ${type}`;
}
function faultsShow(list) {
  return (list || []).map(([u, t, i]) => `${faultName(u, i)} ${t}`).join(', ');
}

function vehicle(i) {
  const b = i * FIELDS, v = S.vals, m = S.meta[i], sl = i * SLOW;
  const up = v[b + 2] / 10, g = (S.ground[i] || 0) / 10;
  return {
    i, id: m[0], network: m[1], sysid: m[2], kind: m[3], airframe: m[4], flavor: m[5], gcs: m[6], api: m[7],
    n: v[b] / 10, e: v[b + 1] / 10, up, agl: up - g, yaw: v[b + 3], speed: v[b + 4] / 10,
    flags: v[b + 5] & 15, mode: S.modes[v[b + 5] >> 4] || '?', batt: v[b + 6],
    link: S.slow[sl] | 0, item: S.slow[sl + 1] | 0, items: S.slow[sl + 2] | 0, mstate: S.slow[sl + 3] | 0,
    faults: S.faults[i] || [],
  };
}

function count() { return S.meta.length; }
function indexOfId(id) { const r = S.rowOf.get(id); return r === undefined ? -1 : r; }
function who(net, sysid) { return S.networks > 1 ? `${net}:${sysid}` : String(sysid); }
function whoRow(i) { return who(S.meta[i][1], S.meta[i][2]); }
function now() { return S.clock ? S.clock.sim_time_s : 0; }
function dpr() { return window.devicePixelRatio || 1; }

// ---------- events ----------
// One list for both sources (GET /events and the differences between
// frames live; events.jsonl in a replay), each with a sentence.
function addEvent(e) {
  S.events.push(e);
  if (S.events.length > 5000) S.events.splice(0, S.events.length - 4000);
  S.evDirty = true;
}

// A collision: both vehicles of a pair report one contact; counted once
// per pair and instant, grouped by pair, one fading mark per contact.
function noteCollision(t, net, sysid, other, obstacle, pos, rel) {
  const isObs = other === undefined || other === null;
  const key = isObs ? `${sysid}|obstacle ${obstacle ?? '?'}` : (sysid < other ? `${sysid}|${other}` : `${other}|${sysid}`);
  const contact = `${key}@${t.toFixed(3)}`;
  let g = S.groups.get(key);
  if (!g) {
    g = { key, t0: t, t, contacts: new Set(), a: isObs ? sysid : Math.min(sysid, other), b: isObs ? null : Math.max(sysid, other), obstacle: isObs ? (obstacle ?? null) : undefined, net, rel: 0 };
    S.groups.set(key, g);
  }
  if (!g.contacts.has(contact)) {
    g.contacts.add(contact);
    g.t = Math.max(g.t, t);
    if (rel !== undefined && rel !== null) g.rel = Math.max(g.rel, rel);
    if (pos) S.collisions.push({ n: pos[0], e: pos[1], t, key });
    if (S.collisions.length > 5000) S.collisions.splice(0, S.collisions.length - 4000);
  }
  S.evDirty = true;
}

function groupText(g) {
  const n = g.contacts.size;
  const with_ = g.b !== null ? String(g.b) : g.obstacle === null ? 'an obstacle' : `obstacle ${g.obstacle}`;
  const sp = g.rel > 0 ? ` · up to ${g.rel.toFixed(1)} m/s` : '';
  return `collision ${who(g.net, g.a)} ↔ ${g.b !== null ? who(g.net, g.b) : with_}: ${n} contact${n === 1 ? '' : 's'}${n > 1 ? ` since ${g.t0.toFixed(1)} s` : ''}${sp}`;
}

function liveWorldEvent(e) {
  const sysid = e.sysid, net = e.network || 0;
  const base = { t: e.t_s, sysid, net };
  if (e.kind === 'collision') {
    noteCollision(e.t_s, net, sysid, e.other_sysid, e.obstacle, e.pos_ned_m, e.rel_speed_mps);
  } else if (e.kind === 'crash') {
    S.crashes.push({ n: e.pos_ned_m[0], e: e.pos_ned_m[1], t: e.t_s, sysid });
    addEvent({ ...base, kind: 'crash', text: `crashed: ${e.reason || ''}` });
  } else if (e.kind === 'stopped') {
    addEvent({ ...base, kind: 'crash', text: `stopped: ${e.reason || ''}` });
  } else if (e.kind === 'fence_breach') {
    addEvent({ ...base, kind: 'failsafe', text: `fence breached: ${e.reason || ''}` });
  }
  // Faults come with the frames (their list per vehicle), not from here.
}

// What changed for one vehicle between two frames, as events.
function diffVehicle(i, t, prev) {
  const b = i * FIELDS, sb = S.vals[b + 5], sl = i * SLOW;
  const net = S.meta[i][1], sysid = S.meta[i][2];
  const base = { t, sysid, net };
  if (prev.sb !== sb) {
    const m0 = prev.sb >> 4, m1 = sb >> 4, f0 = prev.sb & 15, f1 = sb & 15;
    if (m0 !== m1) addEvent({ ...base, kind: 'mode', text: `mode ${modeShow(S.modes[m0])} → ${modeShow(S.modes[m1])}` });
    if ((f0 ^ f1) & F_ARMED) addEvent({ ...base, kind: 'arm', text: f1 & F_ARMED ? 'armed' : 'disarmed' });
    if ((f0 ^ f1) & F_AIR) addEvent({ ...base, kind: 'arm', text: f1 & F_AIR ? 'took off' : 'landed' });
    if ((f0 ^ f1) & F_FAILSAFE) addEvent({ ...base, kind: 'failsafe', text: f1 & F_FAILSAFE ? 'failsafe (link lost or fence breached)' : 'failsafe cleared' });
    prev.sb = sb;
  }
  const s1 = [S.slow[sl] | 0, S.slow[sl + 1] | 0, S.slow[sl + 2] | 0, S.slow[sl + 3] | 0], s0 = prev.slow;
  if (s0[0] !== s1[0]) {
    const was = linkShow(s0[0]), is = linkShow(s1[0]);
    if (was !== is) addEvent({ ...base, kind: 'link', text: is === 'ok' ? `link ok again (was ${was})` : `link ${is}` });
  }
  if (s0[2] !== s1[2]) {
    addEvent({ ...base, kind: 'mission', text: s1[2] ? `mission of ${s1[2]} items uploaded` : 'mission cleared' });
  } else if (s1[2] > 0 && s0[1] !== s1[1]) {
    if (s1[1] === s0[1] + 1) addEvent({ ...base, kind: 'mission', text: `item ${s0[1] + 1} of ${s1[2]} reached` });
    else addEvent({ ...base, kind: 'mission', text: `current item ${s1[1] + 1} of ${s1[2]}` });
  }
  if (s1[3] === 4 && s0[3] !== 4 && s1[2] > 0) addEvent({ ...base, kind: 'mission', text: `item ${s1[2]} of ${s1[2]} reached: mission complete` });
  prev.slow = s1;
  const fl = S.faults[i] || [], fk = JSON.stringify(fl);
  if (prev.fk !== fk) {
    const had = new Set(JSON.parse(prev.fk).map((f) => JSON.stringify(f)));
    const has = new Set(fl.map((f) => JSON.stringify(f)));
    for (const f of fl) if (!had.has(JSON.stringify(f))) addEvent({ ...base, kind: 'fault', text: faultText(f[0], f[1], f[2]) });
    for (const s of had) if (!has.has(s)) {
      const [u, , n] = JSON.parse(s);
      if (!fl.some((f) => f[0] === u && f[2] === n)) addEvent({ ...base, kind: 'fault', text: faultText(u, 'ok', n) });
    }
    prev.fk = fk;
  }
}

function knownOf(i) {
  const sl = i * SLOW;
  return { sysid: S.meta[i][2], net: S.meta[i][1], sb: S.vals[i * FIELDS + 5], slow: [S.slow[sl] | 0, S.slow[sl + 1] | 0, S.slow[sl + 2] | 0, S.slow[sl + 3] | 0], fk: JSON.stringify(S.faults[i] || []) };
}

function eventWho(e) { return who(e.net || 0, e.sysid); }

function renderEvents() {
  if (!S.evDirty) return;
  S.evDirty = false;
  const type = $('ev-type').value, vq = $('ev-vehicle').value.trim();
  const match = (e) => {
    if (type && e.kind !== type) return false;
    if (!vq) return true;
    if (e.kind === 'collision') return [String(e.g.a), String(e.g.b), who(e.g.net, e.g.a), who(e.g.net, e.g.b)].includes(vq);
    return eventWho(e) === vq || String(e.sysid) === vq;
  };
  const t = S.mode === 'replay' && S.replay ? S.replay.t : Infinity;
  const lines = [];
  for (const g of S.groups.values()) {
    if (g.t0 > t) continue;
    lines.push({ t: g.t, sysid: g.a, net: g.net, kind: 'collision', g });
  }
  for (const e of S.events) if (e.t <= t) lines.push(e);
  const shown = lines.filter(match).sort((a, b) => b.t - a.t);
  const box = $('events');
  box.textContent = '';
  const frag = document.createDocumentFragment();
  for (const e of shown.slice(0, 200)) {
    const d = document.createElement('div');
    d.className = `ev ${e.kind}`;
    d.setAttribute('role', 'listitem');
    d.dataset.kind = e.kind;
    d.dataset.sysid = String(e.sysid);
    const tt = document.createElement('span'); tt.className = 't'; tt.textContent = `${e.t.toFixed(1)} s`;
    const w = document.createElement('span'); w.className = 'who'; w.textContent = e.kind === 'collision' ? '' : eventWho(e);
    const what = document.createElement('span'); what.className = 'what';
    if (e.g) {
      // In a replay only the contacts up to the slider's time count.
      let n = 0;
      if (t === Infinity) n = e.g.contacts.size; else for (const c of e.g.contacts) if (Number(c.split('@')[1]) <= t + 1e-9) n++;
      const g = { ...e.g, contacts: { size: n } };
      what.textContent = groupText(g);
      d.dataset.count = String(n);
      d.dataset.pair = e.g.key;
    } else {
      what.textContent = e.text;
    }
    d.append(tt, w, what);
    frag.appendChild(d);
  }
  box.appendChild(frag);
  $('events-more').textContent = shown.length > 200 ? `latest 200 of ${shown.length}` : (type || vq ? `${shown.length} of ${lines.length}` : '');
}

// ---------- live stream ----------
function applyFrame(text) {
  const t0 = performance.now();
  const f = JSON.parse(text);
  S.bytes = text.length;
  const first = S.frames === 0;
  const reset = S.clock && f.clock.sim_time_s + 1e-9 < S.clock.sim_time_s;
  if (reset) {
    S.trails.clear(); S.lastTrailT = -1; S.collisions = []; S.crashes = []; S.hist.clear(); S.lastHistT = -1;
    S.groups.clear(); S.known.clear();
  }
  S.clock = f.clock;
  const t = f.clock.sim_time_s;
  let changed = null; // rows whose state byte changed, in a delta frame
  if (f.key) {
    S.meta = f.meta;
    S.modes = f.modes;
    S.vals = f.v;
    S.gen = f.gen;
    const n = S.meta.length;
    S.rowOf = new Map(S.meta.map((m, i) => [m[0], i]));
    S.networks = 1 + S.meta.reduce((a, m) => Math.max(a, m[1]), 0);
    S.ground = new Int32Array(n);
    S.slow = new Int32Array(n * SLOW);
    S.faults = new Array(n).fill(null);
    for (const id of [...S.trails.keys()]) if (!S.rowOf.has(id)) S.trails.delete(id);
    for (const id of [...S.hist.keys()]) if (!S.rowOf.has(id)) S.hist.delete(id);
    S.sel = S.sel.filter((id) => S.rowOf.has(id));
  } else {
    const v = S.vals, d = f.v;
    if (d.length !== v.length) return; // a key frame follows a fleet change
    changed = [];
    for (let k = 0; k < d.length; k++) v[k] += d[k];
    for (let i = 5; i < d.length; i += FIELDS) if (d[i] !== 0) changed.push((i - 5) / FIELDS);
  }
  const g = f.g || [], x = f.x || [], fl = f.fl || [];
  for (let k = 0; k + 1 < g.length; k += 2) S.ground[g[k]] = g[k + 1];
  const slowRows = [];
  for (let k = 0; k + SLOW < x.length; k += SLOW + 1) {
    const r = x[k];
    for (let j = 0; j < SLOW; j++) S.slow[r * SLOW + j] = x[k + 1 + j];
    slowRows.push(r);
  }
  for (const [r, list] of fl) { S.faults[r] = list.length ? list : null; slowRows.push(r); }
  S.targets = f.tg;
  // Events from what changed (none for the state the page opened on).
  if (first || reset) {
    S.known.clear();
    for (let i = 0; i < count(); i++) S.known.set(S.meta[i][0], knownOf(i));
  } else if (f.key) {
    const ids = new Set();
    for (let i = 0; i < count(); i++) {
      const id = S.meta[i][0];
      ids.add(id);
      const k = S.known.get(id);
      if (!k) {
        S.known.set(id, knownOf(i));
        addEvent({ t, sysid: S.meta[i][2], net: S.meta[i][1], kind: 'fleet', text: `spawned (${S.meta[i][4]}, ${S.meta[i][5]})` });
      } else diffVehicle(i, t, k);
    }
    for (const [id, k] of [...S.known]) if (!ids.has(id)) {
      S.known.delete(id);
      addEvent({ t, sysid: k.sysid, net: k.net, kind: 'fleet', text: `removed (vehicle ${id})` });
    }
  } else {
    const rows = new Set([...changed, ...slowRows]);
    for (const i of rows) { const k = S.known.get(S.meta[i][0]); if (k) diffVehicle(i, t, k); }
  }
  S.frames++;
  S.perf.frameTimes.push(performance.now());
  if (S.perf.frameTimes.length > 30) S.perf.frameTimes.shift();
  noteTrails(t);
  noteHistory(t);
  if (count() > 0 && S.autoFit && (first || f.key || !fleetInView())) fitAll(true);
  S.dirty = true;
  S.perf.applied = performance.now() - t0;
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
  S.trailVersion = (S.trailVersion || 0) + 1;
}

// The strip chart's last minute, for every vehicle (so that one selected
// later has its minute too): height above ground and ground speed.
function noteHistory(t) {
  if (S.lastHistT >= 0 && t - S.lastHistT < HIST_DT - 1e-6) return;
  S.lastHistT = t;
  for (let i = 0; i < count(); i++) {
    const id = S.meta[i][0], b = i * FIELDS;
    let h = S.hist.get(id);
    if (!h) { h = { t: new Float32Array(HIST_N), a: new Float32Array(HIST_N), s: new Float32Array(HIST_N), n: 0, head: 0 }; S.hist.set(id, h); }
    h.t[h.head] = t; h.a[h.head] = (S.vals[b + 2] - S.ground[i]) / 10; h.s[h.head] = S.vals[b + 4] / 10;
    h.head = (h.head + 1) % HIST_N; h.n = Math.min(HIST_N, h.n + 1);
  }
}

async function pollEvents() {
  const page = await api('GET', `/events?since=${S.eventsNext}`);
  if (page) {
    S.eventsNext = page.next;
    for (const e of page.events) liveWorldEvent(e);
    if (page.events.length) S.dirty = true;
    if (page.events.length >= 1000) setTimeout(pollEvents, 0);
  }
}

async function pollPlans() {
  const p = await api('GET', '/view/plans');
  if (p) { S.plans = p; S.plansVersion = (S.plansVersion || 0) + 1; S.dirty = true; }
}

// ---------- map ----------
const canvas = $('map');
let ctx = canvas.getContext('2d');

function resize() {
  const r = canvas.getBoundingClientRect();
  canvas.width = Math.max(1, Math.round(r.width * dpr()));
  canvas.height = Math.max(1, Math.round(r.height * dpr()));
  S.dirty = true;
}

// World (north, east) to device pixels.
function toScreen(n, e) {
  const k = S.view.scale * dpr();
  return [canvas.width / 2 + (e - S.view.cx) * k, canvas.height / 2 - (n - S.view.cy) * k];
}

// CSS pixels to world (north, east).
function toWorld(px, py) {
  const d = dpr(), k = S.view.scale * d;
  return [S.view.cy - (py * d - canvas.height / 2) / k, S.view.cx + (px * d - canvas.width / 2) / k];
}

// The part of the map not under the tool bar, the replay bar and the
// legend, CSS pixels.
function safeArea() {
  const r = canvas.getBoundingClientRect();
  const over = (id) => { const el = $(id); if (!el || el.hidden || el.offsetParent === null) return null; return el.getBoundingClientRect(); };
  let top = 8, bottom = r.height - 8;
  for (const id of ['maptools', 'replay-bar', 'debug']) { const b = over(id); if (b) top = Math.max(top, b.bottom - r.top + 6); }
  const lg = over('legend');
  if (lg) bottom = Math.min(bottom, lg.top - r.top - 6);
  if (bottom - top < r.height * 0.4) { top = 8; bottom = r.height - 8; }
  return { left: 24, right: r.width - 24, top: top + 8, bottom: bottom - 8 };
}

function fitBounds(nmin, nmax, emin, emax) {
  if (!isFinite(nmin)) { nmin = nmax = emin = emax = 0; }
  const a = safeArea();
  const w = Math.max(40, a.right - a.left), h = Math.max(40, a.bottom - a.top);
  const sn = Math.max(nmax - nmin, 10), se = Math.max(emax - emin, 10);
  S.view.scale = Math.min(w / (se * 1.08), h / (sn * 1.08), 400);
  // Centre the bounds in the safe area (which need not be centred).
  const r = canvas.getBoundingClientRect();
  const offX = ((a.left + a.right) / 2 - r.width / 2) / S.view.scale, offY = ((a.top + a.bottom) / 2 - r.height / 2) / S.view.scale;
  S.view.cx = (emin + emax) / 2 - offX;
  S.view.cy = (nmin + nmax) / 2 + offY;
  S.dirty = true;
}

function fleetBounds() {
  let nmin = Infinity, nmax = -Infinity, emin = Infinity, emax = -Infinity;
  for (let i = 0; i < count(); i++) {
    const b = i * FIELDS, n = S.vals[b] / 10, e = S.vals[b + 1] / 10;
    if (n < nmin) nmin = n; if (n > nmax) nmax = n; if (e < emin) emin = e; if (e > emax) emax = e;
  }
  return [nmin, nmax, emin, emax];
}

function fitAll(keepFollowing) {
  if (S.mode === 'replay' && S.replay) fitBounds(...S.replay.bounds);
  else fitBounds(...fleetBounds());
  S.autoFit = S.mode !== 'replay' && keepFollowing !== false;
  $('follow').textContent = S.autoFit ? 'following the fleet' : '';
}

function fleetInView() {
  const a = safeArea(), d = dpr();
  for (let i = 0; i < count(); i++) {
    const b = i * FIELDS, [x, y] = toScreen(S.vals[b] / 10, S.vals[b + 1] / 10);
    if (x / d < a.left - 16 || x / d > a.right + 16 || y / d < a.top - 16 || y / d > a.bottom + 16) return false;
  }
  return true;
}

function userMoved() {
  if (S.autoFit) { S.autoFit = false; $('follow').textContent = ''; }
}

function zoom(f, px, py) {
  const r = canvas.getBoundingClientRect();
  if (px === undefined) { px = r.width / 2; py = r.height / 2; }
  const [n0, e0] = toWorld(px, py);
  S.view.scale = Math.min(2000, Math.max(1e-4, S.view.scale * f));
  const [n1, e1] = toWorld(px, py);
  S.view.cx += e0 - e1; S.view.cy += n0 - n1;
  userMoved();
  S.dirty = true;
}

function centreOn(i) {
  const b = i * FIELDS;
  S.view.cx = S.vals[b + 1] / 10; S.view.cy = S.vals[b] / 10;
  userMoved();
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
  const shape = SHAPES[kind];
  if (!shape) {
    path.moveTo(x + 5 * size, y);
    path.arc(x, y, 5 * size, 0, 2 * Math.PI);
    path.moveTo(x, y); path.lineTo(x + 8 * s * size, y - 8 * c * size);
    return;
  }
  for (let k = 0; k < shape.length; k++) {
    const f = shape[k][0], r = shape[k][1];
    const px = x + (f * s + r * c) * size, py = y + (-f * c + r * s) * size;
    if (k === 0) path.moveTo(px, py); else path.lineTo(px, py);
  }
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
  const k = S.view.scale * dpr();
  p.arc(x, y, Math.max(1, r * k), 0, 2 * Math.PI);
  return p;
}

function niceStep(x) {
  const p = Math.pow(10, Math.floor(Math.log10(x)));
  for (const m of [1, 2, 5, 10]) if (m * p >= x) return m * p;
  return 10 * p;
}

function drawGrid(d) {
  const w = canvas.width, h = canvas.height, k = S.view.scale * d;
  const step = niceStep(80 * d / k);
  const [nTop, eLeft] = toWorld(0, 0), [nBot, eRight] = toWorld(w / d, h / d);
  ctx.strokeStyle = '#dde2d6'; ctx.lineWidth = 1;
  ctx.beginPath();
  for (let e = Math.ceil(eLeft / step) * step; e <= eRight; e += step) { const [x] = toScreen(0, e); ctx.moveTo(x, 0); ctx.lineTo(x, h); }
  for (let n = Math.ceil(nBot / step) * step; n <= nTop; n += step) { const [, y] = toScreen(n, 0); ctx.moveTo(0, y); ctx.lineTo(w, y); }
  ctx.stroke();
  $('scale').textContent = `grid ${step} m`;
  // Home.
  const [hx, hy] = toScreen(0, 0);
  ctx.strokeStyle = '#556'; ctx.lineWidth = 1.5 * d;
  ctx.beginPath(); ctx.moveTo(hx - 8 * d, hy); ctx.lineTo(hx + 8 * d, hy); ctx.moveTo(hx, hy - 8 * d); ctx.lineTo(hx, hy + 8 * d); ctx.stroke();
}

// Terrain contours by marching squares over the sampled grid (cached per
// zoom and centre: the grid is static).
function drawTerrain(d) {
  const t = S.world && S.world.terrain;
  if (!t) return;
  const n = t.n, hgt = t.heights_m;
  let lo = Infinity, hi = -Infinity;
  for (const v of hgt) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  const step = niceStep((hi - lo) / 12);
  const at = (i, j) => hgt[i * n + j];
  const pos = (i, j) => [t.north_m - i * t.step_m, t.west_m + j * t.step_m];
  ctx.lineWidth = 1 * d;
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

function drawWorld(d) {
  const w = S.world;
  if (!w) return;
  ctx.fillStyle = '#a9d3f2'; ctx.strokeStyle = '#5a9bd0'; ctx.lineWidth = 1 * d;
  for (const a of w.water) {
    let p = null;
    if (a.poly) p = polyPath(a.poly);
    else if (a.circle) p = circlePath(a.circle[0], a.circle[1], a.circle[2]);
    else if (a.below && w.terrain) {
      const t = w.terrain, k = S.view.scale * d, s = t.step_m * k + 1;
      for (let i = 0; i < t.n; i++) for (let j = 0; j < t.n; j++) {
        if (t.heights_m[i * t.n + j] < a.level_m) {
          const [x, y] = toScreen(t.north_m - i * t.step_m, t.west_m + j * t.step_m);
          ctx.fillRect(x - s / 2, y - s / 2, s, s);
        }
      }
    }
    if (p) { ctx.fill(p); ctx.stroke(p); }
  }
  drawTerrain(d);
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

function drawPlans(d) {
  const p = S.plans;
  if (!p) return;
  ctx.lineWidth = 1.5 * d;
  ctx.setLineDash([6 * d, 4 * d]);
  for (const f of p.fences) {
    ctx.strokeStyle = '#2e7d32';
    for (const z of f.inc) ctx.stroke(drawZone(z));
    ctx.strokeStyle = '#c62828';
    for (const z of f.exc) ctx.stroke(drawZone(z));
  }
  ctx.setLineDash([3 * d, 3 * d]);
  ctx.strokeStyle = '#6a1b9a'; ctx.fillStyle = '#6a1b9a';
  const few = p.vehicles.length <= 200;
  for (const v of p.vehicles) {
    if (!v.wp.length) continue;
    const path = new Path2D();
    v.wp.forEach(([n, e], k) => { const [x, y] = toScreen(n, e); if (k === 0) path.moveTo(x, y); else path.lineTo(x, y); });
    ctx.stroke(path);
    if (few) v.wp.forEach(([n, e]) => { const [x, y] = toScreen(n, e); ctx.fillRect(x - 2.5 * d, y - 2.5 * d, 5 * d, 5 * d); });
  }
  ctx.setLineDash([]);
}

function drawTrails(g, d, trails) {
  // Four strokes, oldest faintest: one path per age quarter for the fleet;
  // a trail that stayed within a pixel is left out.
  g.lineWidth = 1.2 * d;
  const still = 1 / S.view.scale;
  const moving = trails.filter((tr) => {
    const m = tr.length;
    if (m < 2) return false;
    const [n1, e1] = tr[m - 1];
    for (let k = 0; k < m - 1; k++) if (Math.abs(tr[k][0] - n1) + Math.abs(tr[k][1] - e1) > still) return true;
    return false;
  });
  for (let q = 0; q < 4; q++) {
    const path = new Path2D();
    for (const tr of moving) {
      const m = tr.length;
      const a = Math.floor((q * (m - 1)) / 4), b = Math.floor(((q + 1) * (m - 1)) / 4);
      for (let k = a; k <= b; k++) {
        const [x, y] = toScreen(tr[k][0], tr[k][1]);
        if (k === a) path.moveTo(x, y); else path.lineTo(x, y);
      }
    }
    g.strokeStyle = `rgba(40, 60, 110, ${0.12 + 0.18 * q})`;
    g.stroke(path);
  }
}

// A replay's whole tracks, faint: where the recording goes, from its
// first frame on.
function drawWholeTracks(d) {
  ctx.lineWidth = 1 * d;
  ctx.strokeStyle = 'rgba(40, 60, 110, 0.32)';
  ctx.setLineDash([4 * d, 3 * d]);
  const path = new Path2D();
  for (const v of S.replay.doc.vehicles) {
    const stride = Math.max(1, Math.floor(v.n.length / 2000));
    let pen = false;
    for (let k = 0; k < v.n.length; k += stride) {
      if (v.n[k] === null || v.e[k] === null) { pen = false; continue; }
      const [x, y] = toScreen(v.n[k], v.e[k]);
      if (pen) path.lineTo(x, y); else path.moveTo(x, y);
      pen = true;
    }
  }
  ctx.stroke(path);
  ctx.setLineDash([]);
}

// Layers redrawn only when what they show changed: the background (grid,
// world, plans) when the view or the plans do, the trails when a point was
// added (twice a simulated second) or the view moved.
const LAYERS = { bg: { c: document.createElement('canvas'), key: '' }, trails: { c: document.createElement('canvas'), key: '' } };

function layer(name, key, paint) {
  const L = LAYERS[name];
  if (L.c.width !== canvas.width || L.c.height !== canvas.height) { L.c.width = canvas.width; L.c.height = canvas.height; L.key = ''; }
  if (L.key !== key) {
    const g = L.c.getContext('2d');
    g.setTransform(1, 0, 0, 1, 0, 0);
    g.clearRect(0, 0, L.c.width, L.c.height);
    paint(g);
    L.key = key;
  }
  ctx.drawImage(L.c, 0, 0);
}

// Markers as sprites, drawn once per kind, colour, size and 10° of
// heading: a thousand vehicles are a thousand image copies.
const SPRITES = new Map();
function sprite(kind, ck, size, yaw) {
  const sb = Math.max(1, Math.round(size * 10)), hb = ((Math.round(yaw / 10) % 36) + 36) % 36;
  const key = `${kind}|${ck}|${sb}|${hb}`;
  let sp = SPRITES.get(key);
  if (sp) return sp;
  if (SPRITES.size > 6000) SPRITES.clear();
  const sz = sb / 10, half = Math.ceil(9 * sz) + 2;
  const c = document.createElement('canvas');
  c.width = c.height = 2 * half;
  const g = c.getContext('2d');
  const p = new Path2D();
  addMarker(p, kind, half, half, hb * 10, sz);
  const col = ck[0] === 'h' ? RAMP16[Number(ck.slice(1))] : COLOURS[ck];
  g.lineWidth = 1.5 * dpr();
  g.fillStyle = col + 'cc'; g.strokeStyle = ck[0] === 'h' ? '#222a' : col;
  g.fill(p); g.stroke(p);
  sp = { c, half };
  SPRITES.set(key, sp);
  return sp;
}

// Collisions: a magenta burst that fades over FADE_S; crashes: a red ×
// that stays.
function drawMarks(d) {
  const t = now(), w = canvas.width, h = canvas.height;
  let shown = 0;
  ctx.lineWidth = 2 * d;
  for (const c of S.collisions) {
    const age = t - c.t;
    if (age < 0 || age >= FADE_S) continue;
    const [x, y] = toScreen(c.n, c.e);
    if (x < -20 || y < -20 || x > w + 20 || y > h + 20) continue;
    const a = 1 - age / FADE_S, r = (7 + 5 * (1 - a)) * d;
    ctx.globalAlpha = a;
    ctx.strokeStyle = COLLISION_COLOUR;
    ctx.beginPath();
    ctx.arc(x, y, r, 0, 2 * Math.PI);
    for (let k = 0; k < 8; k++) {
      const ang = (k * Math.PI) / 4, c1 = Math.cos(ang), s1 = Math.sin(ang);
      ctx.moveTo(x + c1 * (r + 2 * d), y + s1 * (r + 2 * d)); ctx.lineTo(x + c1 * (r + 6 * d), y + s1 * (r + 6 * d));
    }
    ctx.stroke();
    shown++;
  }
  ctx.globalAlpha = 1;
  ctx.strokeStyle = CRASH_COLOUR; ctx.lineWidth = 2.5 * d;
  ctx.beginPath();
  let crashes = 0;
  for (const c of S.crashes) {
    if (c.t > t + 1e-9) continue;
    const [x, y] = toScreen(c.n, c.e);
    ctx.moveTo(x - 7 * d, y - 7 * d); ctx.lineTo(x + 7 * d, y + 7 * d);
    ctx.moveTo(x + 7 * d, y - 7 * d); ctx.lineTo(x - 7 * d, y + 7 * d);
    crashes++;
  }
  ctx.stroke();
  S.drawn.collisions = shown;
  S.drawn.crashes = crashes;
}

// The height ramp in 16 steps on a square-root scale (30 m is the middle),
// so that the usual 5 … 50 m are told apart.
const RAMP_STEPS = 16;
const RAMP16 = (() => {
  const rgb = RAMP.map((h) => [1, 3, 5].map((k) => parseInt(h.slice(k, k + 2), 16)));
  const out = [];
  for (let q = 0; q < RAMP_STEPS; q++) {
    const f = (q / (RAMP_STEPS - 1)) * (rgb.length - 1), a = Math.min(rgb.length - 2, Math.floor(f)), u = f - a;
    out.push(`#${rgb[a].map((c, k) => Math.round(c + u * (rgb[a + 1][k] - c)).toString(16).padStart(2, '0')).join('')}`);
  }
  return out;
})();

function heightColour(agl) {
  const f = Math.sqrt(Math.max(0, Math.min(1, agl / HEIGHT_MAX_M)));
  return Math.round(f * (RAMP_STEPS - 1)); // an index into RAMP16
}

function markerSize(i, d) {
  const b = i * FIELDS;
  if (!(S.vals[b + 5] & F_AIR)) return d;
  const agl = Math.max(0, (S.vals[b + 2] - S.ground[i]) / 10);
  return d * (1 + 0.7 * Math.sqrt(Math.min(agl, HEIGHT_MAX_M) / HEIGHT_MAX_M));
}

// ---------- labels ----------
// A spatial hash of boxes (CSS pixels) to test overlaps in constant time.
class BoxGrid {
  constructor(cell) { this.cell = cell; this.map = new Map(); this.boxes = []; }
  key(cx, cy) { return cx * 65536 + cy; }
  hits(x, y, w, h, skip) {
    const c = this.cell;
    for (let cx = Math.floor(x / c); cx <= Math.floor((x + w) / c); cx++) {
      for (let cy = Math.floor(y / c); cy <= Math.floor((y + h) / c); cy++) {
        const list = this.map.get(this.key(cx, cy));
        if (!list) continue;
        for (const k of list) {
          const b = this.boxes[k];
          if (b[4] === skip) continue;
          if (x < b[0] + b[2] && b[0] < x + w && y < b[1] + b[3] && b[1] < y + h) return true;
        }
      }
    }
    return false;
  }
  add(x, y, w, h, owner) {
    const c = this.cell, k = this.boxes.length;
    this.boxes.push([x, y, w, h, owner]);
    for (let cx = Math.floor(x / c); cx <= Math.floor((x + w) / c); cx++) {
      for (let cy = Math.floor(y / c); cy <= Math.floor((y + h) / c); cy++) {
        const kk = this.key(cx, cy);
        let list = this.map.get(kk);
        if (!list) { list = []; this.map.set(kk, list); }
        list.push(k);
      }
    }
  }
}

const widthCache = new Map();
function textWidth(s) {
  let w = widthCache.get(s);
  if (w === undefined) {
    w = ctx.measureText(s).width / dpr();
    if (widthCache.size > 20000) widthCache.clear();
    widthCache.set(s, w);
  }
  return w;
}

const LABEL_H = 14, LABEL_PAD = 3;

function labelText(i, showHeight) {
  const b = i * FIELDS, base = whoRow(i);
  if (showHeight && S.vals[b + 5] & F_AIR) return `${base} · ${((S.vals[b + 2] - S.ground[i]) / 10).toFixed(0)} m`;
  return base;
}

// Places the labels: the selected vehicles first (always shown), then
// failsafe and crashed ones, then by kind (planes, multirotors, boats,
// rovers) and system ID; a label that overlaps one already placed, or
// another vehicle's marker, tries seven other spots and is dropped if none
// is free. Where too many vehicles share a cell of the screen, one badge
// with their count stands for their labels (a click on it zooms in).
// The band of the map that the tool bar, replay bar and legend leave
// visible, CSS pixels (labels go there).
function labelBand() {
  const r = canvas.getBoundingClientRect();
  let top = 0, bottom = r.height;
  for (const id of ['maptools', 'replay-bar', 'debug']) {
    const el = $(id);
    if (el && !el.hidden && el.offsetParent !== null) top = Math.max(top, el.getBoundingClientRect().bottom - r.top + 2);
  }
  const lg = $('legend');
  if (lg && lg.offsetParent !== null) bottom = Math.min(bottom, lg.getBoundingClientRect().top - r.top - 2);
  if (bottom - top < r.height / 3) { top = 0; bottom = r.height; }
  return [top, bottom, r.width, r.height];
}

function placeLabels(d, xs, ys, vis) {
  const n = count(), [TOP, BOTTOM, W, H] = labelBand();
  const grid = new BoxGrid(40);
  const labels = [], clusters = [];
  const sel = new Set(S.sel);
  const primary = S.sel.length ? indexOfId(S.sel[0]) : -1;
  // Markers are obstacles for other vehicles' labels.
  const msz = new Float32Array(n);
  for (const i of vis) {
    const s = 6 * markerSize(i, 1);
    msz[i] = s;
    grid.add(xs[i] / d - s, ys[i] / d - s, 2 * s, 2 * s, -1 - i);
  }
  // Cells, in world coordinates so that panning keeps them.
  const cellM = CLUSTER_CELL_PX / S.view.scale;
  const cells = new Map();
  for (const i of vis) {
    const b = i * FIELDS;
    const key = `${Math.floor(S.vals[b + 1] / 10 / cellM)},${Math.floor(S.vals[b] / 10 / cellM)}`;
    let c = cells.get(key);
    if (!c) { c = { ids: [], x: 0, y: 0 }; cells.set(key, c); }
    c.ids.push(i); c.x += xs[i] / d; c.y += ys[i] / d;
  }
  const clustered = new Uint8Array(n);
  for (const c of cells.values()) if (c.ids.length >= CLUSTER_MIN) for (const i of c.ids) clustered[i] = 1;
  const showHeight = n <= 100;
  const place = (i, text, force) => {
    const w = textWidth(text) + 2 * LABEL_PAD, h = LABEL_H, x = xs[i] / d, y = ys[i] / d, m = msz[i] + 2;
    const spots = [[x + m, y - h - 1], [x + m, y + 1], [x - m - w, y - h - 1], [x - m - w, y + 1],
      [x - w / 2, y - m - h], [x - w / 2, y + m], [x + m, y - h / 2], [x - m - w, y - h / 2]];
    for (let pass = 0; pass < (force ? 2 : 1); pass++) {
      for (const [bx, by] of spots) {
        if (bx < 0 || bx + w > W || (pass === 0 ? by < TOP || by + h > BOTTOM : by < 0 || by + h > H)) continue;
        if (pass === 0 ? grid.hits(bx, by, w, h, -1 - i) : labelHits(labels, bx, by, w, h)) continue;
        grid.add(bx, by, w, h, i);
        labels.push([bx, by, w, h, text, S.meta[i][0]]);
        return true;
      }
    }
    return false;
  };
  const order = [];
  if (primary >= 0 && vis.includes(primary)) order.push(primary);
  for (const id of S.sel) { const i = indexOfId(id); if (i >= 0 && i !== primary && vis.includes(i)) order.push(i); }
  const urgent = [], rest = [];
  for (const i of vis) {
    if (sel.has(S.meta[i][0])) continue;
    if (S.vals[i * FIELDS + 5] & (F_FAILSAFE | F_CRASHED)) urgent.push(i);
    else if (!clustered[i]) rest.push(i);
  }
  const rank = (i) => (KIND_RANK[S.meta[i][3]] ?? 9) * 1e6 + S.meta[i][1] * 1000 + S.meta[i][2];
  rest.sort((a, b) => rank(a) - rank(b));
  urgent.sort((a, b) => rank(a) - rank(b));
  for (const i of order) place(i, labelText(i, true), true);
  for (const i of urgent) place(i, labelText(i, showHeight), false);
  // Group badges next, then the ordinary labels around them.
  for (const c of cells.values()) {
    if (c.ids.length < CLUSTER_MIN) continue;
    const text = String(c.ids.length), w = textWidth(text) + 12, h = 16;
    const cx = c.x / c.ids.length, cy = c.y / c.ids.length;
    for (const [dx, dy] of [[0, 0], [0, -14], [0, 14], [-16, 0], [16, 0], [-16, -14], [16, 14]]) {
      const bx = cx - w / 2 + dx, by = cy - h / 2 + dy;
      if (bx < 0 || by < TOP || bx + w > W || by + h > BOTTOM) continue;
      if (labelHits(labels, bx, by, w, h) || labelHits(clusters, bx, by, w, h)) continue;
      grid.add(bx, by, w, h, -1e9);
      clusters.push([bx, by, w, h, text, c.ids.length, cx, cy]);
      break;
    }
  }
  for (const i of rest) place(i, labelText(i, showHeight), false);
  return { labels, clusters };
}

function labelHits(list, x, y, w, h) {
  for (const b of list) if (x < b[0] + b[2] && b[0] < x + w && y < b[1] + b[3] && b[1] < y + h) return true;
  return false;
}

function drawLabels(d, placed) {
  ctx.font = `${11 * d}px system-ui, sans-serif`;
  ctx.textBaseline = 'middle';
  ctx.lineJoin = 'round';
  const sel = new Set(S.sel);
  for (const [x, y, w, h, text, id] of placed.labels) {
    ctx.fillStyle = sel.has(id) ? '#fff9c4ee' : '#ffffffcc';
    ctx.fillRect(x * d, y * d, w * d, h * d);
    if (sel.has(id)) { ctx.strokeStyle = '#333'; ctx.lineWidth = 1 * d; ctx.strokeRect(x * d, y * d, w * d, h * d); }
    ctx.fillStyle = '#1d2430';
    ctx.fillText(text, (x + LABEL_PAD) * d, (y + h / 2 + 0.5) * d);
  }
  ctx.font = `600 ${11 * d}px system-ui, sans-serif`;
  for (const [x, y, w, h, text] of placed.clusters) {
    ctx.fillStyle = '#37474fe6';
    const rr = h / 2;
    ctx.beginPath();
    ctx.moveTo((x + rr) * d, y * d); ctx.lineTo((x + w - rr) * d, y * d);
    ctx.arc((x + w - rr) * d, (y + rr) * d, rr * d, -Math.PI / 2, Math.PI / 2);
    ctx.lineTo((x + rr) * d, (y + h) * d);
    ctx.arc((x + rr) * d, (y + rr) * d, rr * d, Math.PI / 2, 1.5 * Math.PI);
    ctx.fill();
    ctx.fillStyle = '#fff';
    ctx.fillText(text, (x + 6) * d, (y + h / 2 + 0.5) * d);
  }
  ctx.textBaseline = 'alphabetic';
}

function draw() {
  const t0 = performance.now();
  S.dirty = false;
  const d = dpr();
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  const vkey = `${S.view.cx}|${S.view.cy}|${S.view.scale}|${canvas.width}|${canvas.height}`;
  layer('bg', `${vkey}|${S.worldVersion || 0}|${S.plansVersion || 0}`, (g) => {
    const keep = ctx;
    ctx = g;
    try {
      ctx.fillStyle = '#eef1ea';
      ctx.fillRect(0, 0, canvas.width, canvas.height);
      drawGrid(d); drawWorld(d); drawPlans(d);
      if (S.mode === 'replay' && S.replay) drawWholeTracks(d);
    } finally { ctx = keep; }
  });
  const tw = performance.now();
  if ($('opt-trails').checked) {
    const version = S.mode === 'replay' ? (S.replay ? S.replay.t : 0) : S.trailVersion || 0;
    layer('trails', `${vkey}|${version}`, (g) => drawTrails(g, d, S.mode === 'replay' ? (S.replay ? replayTrails() : []) : Array.from(S.trails.values())));
  }
  const tt = performance.now();
  const n = count(), w = canvas.width, h = canvas.height;
  const xs = new Float32Array(n), ys = new Float32Array(n), vis = [];
  const k = S.view.scale * d, cx0 = w / 2 - S.view.cx * k, cy0 = h / 2 + S.view.cy * k;
  for (let i = 0; i < n; i++) {
    const b = i * FIELDS;
    const x = cx0 + (S.vals[b + 1] / 10) * k, y = cy0 - (S.vals[b] / 10) * k;
    xs[i] = x; ys[i] = y;
    if (x >= -20 && y >= -20 && x <= w + 20 && y <= h + 20) vis.push(i);
  }
  // Targets: small crosses joined to their vehicle.
  ctx.strokeStyle = '#00897b'; ctx.lineWidth = 1 * d;
  ctx.beginPath();
  for (let q = 0; q + 3 < S.targets.length; q += 4) {
    const row = S.targets[q];
    if (row >= n) continue;
    const [x, y] = toScreen(S.targets[q + 1] / 10, S.targets[q + 2] / 10);
    ctx.moveTo(x - 4 * d, y - 4 * d); ctx.lineTo(x + 4 * d, y + 4 * d);
    ctx.moveTo(x + 4 * d, y - 4 * d); ctx.lineTo(x - 4 * d, y + 4 * d);
    ctx.moveTo(xs[row], ys[row]); ctx.lineTo(x, y);
  }
  ctx.stroke();
  drawMarks(d);
  // Vehicles: one path per colour.
  const byHeight = S.colourBy === 'height';
  const shrink = n > 1000 ? 0.75 : 1;
  const rings = new Path2D();
  for (const i of vis) {
    const b = i * FIELDS, st = S.vals[b + 5] & 15;
    let key;
    if (!byHeight) key = stateOf(st);
    else if (st & F_CRASHED) key = 'crashed';
    else if (st & F_AIR) key = `h${heightColour((S.vals[b + 2] - S.ground[i]) / 10)}`;
    else key = st & F_ARMED ? 'armed' : 'disarmed';
    const size = markerSize(i, d) * shrink;
    const sp = sprite(S.meta[i][3], key, size, S.vals[b + 3]);
    ctx.drawImage(sp.c, xs[i] - sp.half, ys[i] - sp.half);
    if (byHeight && st & F_FAILSAFE && !(st & F_CRASHED)) { rings.moveTo(xs[i] + 9 * size, ys[i]); rings.arc(xs[i], ys[i], 9 * size, 0, 2 * Math.PI); }
  }
  ctx.strokeStyle = COLOURS.failsafe; ctx.lineWidth = 2 * d; ctx.stroke(rings);
  S.sel.forEach((id, k2) => {
    const i = indexOfId(id);
    if (i < 0) return;
    ctx.strokeStyle = S.sel.length > 1 ? CHART_COLOURS[k2 % CHART_COLOURS.length] : '#000'; ctx.lineWidth = 2 * d;
    ctx.beginPath(); ctx.arc(xs[i], ys[i], 12 * d, 0, 2 * Math.PI); ctx.stroke();
  });
  const tl = performance.now();
  let placed = { labels: [], clusters: [] };
  if ($('opt-labels').checked) {
    ctx.font = `${11 * d}px system-ui, sans-serif`;
    placed = placeLabels(d, xs, ys, vis);
    drawLabels(d, placed);
  }
  const te = performance.now();
  // What was drawn, CSS pixels (the tests read it).
  const xy = new Float32Array(2 * n);
  for (let i = 0; i < n; i++) { xy[2 * i] = xs[i] / d; xy[2 * i + 1] = ys[i] / d; }
  S.drawn = { ...S.drawn, labels: placed.labels, clusters: placed.clusters, xy, ids: S.meta.map((m) => m[0]), w: w / d, h: h / d, visible: vis.length };
  S.perf.draw = te - t0;
  S.perf.labels = te - tl;
  S.perf.parts = { background: tw - t0, trails: tt - tw, markers: tl - tt, labels: te - tl };
  S.perf.avg = S.perf.avg ? 0.9 * S.perf.avg + 0.1 * S.perf.draw : S.perf.draw;
  S.drawCount = (S.drawCount || 0) + 1;
}

function loop() {
  if (S.dirty) draw();
  requestAnimationFrame(loop);
}

function renderDebug() {
  const ft = S.perf.frameTimes;
  const fps = S.mode === 'live' && ft.length > 1 ? ((ft.length - 1) * 1000) / (ft[ft.length - 1] - ft[0]) : 0;
  const parts = [`draw ${S.perf.draw.toFixed(1)} ms (avg ${S.perf.avg.toFixed(1)}, labels ${S.perf.labels.toFixed(1)})`, `${count()} vehicles`];
  if (S.mode === 'live') parts.push(`${fps.toFixed(1)} frames/s`, `decode ${S.perf.applied.toFixed(1)} ms`, `${(S.bytes / 1024).toFixed(1)} KiB/frame`);
  $('debug').textContent = parts.join(' · ');
}

// ---------- panel ----------
function fmt(x, dd) { return Number.isFinite(x) ? x.toFixed(dd) : '–'; }

function renderClock() {
  const c = S.clock;
  if (!c) return;
  $('clock-time').textContent = `${c.sim_time_s.toFixed(2)} s`;
  $('clock-paused').textContent = c.paused ? 'paused' : '';
  $('clock-vehicles').textContent = String(count());
  if (S.mode === 'replay') {
    const R = S.replay;
    $('clock-replay').textContent = R ? ` · recording of ${(R.t1 - R.t0).toFixed(1)} s · replay ${R.speed}×` : '';
    return;
  }
  $('clock-speed').textContent = String(c.speed);
  $('clock-rtf').textContent = c.real_time_factor.toFixed(2);
}

const MAX_ROWS = 200;
const COLUMNS = ['sysid', 'kind', 'mode', 'state', 'alt', 'speed', 'soc', 'link', 'faults'];
const STATE_RANK = { crashed: 0, failsafe: 1, air: 2, armed: 3, disarmed: 4 };

function sortValue(v, key) {
  switch (key) {
    case 'sysid': return v.network * 1000 + v.sysid;
    case 'kind': return v.kind;
    case 'mode': return modeShow(v.mode);
    case 'state': return STATE_RANK[stateOf(v.flags)];
    case 'alt': return v.agl;
    case 'speed': return v.speed;
    case 'soc': return v.batt;
    case 'link': return -v.link;
    case 'faults': return -v.faults.length;
    default: return v.i;
  }
}

function renderList() {
  const f = $('filter').value.trim().toLowerCase();
  const tbody = document.querySelector('#vehicle-table tbody');
  let list = [];
  for (let i = 0; i < count(); i++) {
    const v = vehicle(i);
    if (f) {
      const hay = `${who(v.network, v.sysid)} ${v.kind} ${v.mode} ${modeShow(v.mode).toLowerCase()} ${v.airframe} ${v.flavor} ${stateOf(v.flags)} ${linkShow(v.link)} ${faultsShow(v.faults)}`;
      if (!f.split(/\s+/).every((w) => hay.includes(w))) continue;
    }
    list.push(v);
  }
  const matched = list.length;
  if (S.sort.key) {
    const key = S.sort.key, dir = S.sort.dir;
    list.sort((a, b) => {
      const x = sortValue(a, key), y = sortValue(b, key);
      return (x < y ? -1 : x > y ? 1 : a.i - b.i) * dir;
    });
  }
  list = list.slice(0, MAX_ROWS);
  // Reuse row elements: the list redraws twice a second.
  while (tbody.rows.length > list.length) tbody.deleteRow(-1);
  while (tbody.rows.length < list.length) {
    const tr = tbody.insertRow();
    for (const c of COLUMNS) tr.insertCell().className = c;
    tr.addEventListener('click', (ev) => select(Number(tr.dataset.id), ev.shiftKey || ev.ctrlKey || ev.metaKey, true));
  }
  const sel = new Set(S.sel);
  list.forEach((v, k) => {
    const tr = tbody.rows[k];
    tr.dataset.id = String(v.id);
    tr.dataset.sysid = String(v.sysid);
    tr.dataset.network = String(v.network);
    tr.className = sel.has(v.id) ? 'sel' : '';
    const cells = tr.cells;
    const set = (c, t, cls) => { if (cells[c].textContent !== t) cells[c].textContent = t; const cn = `${COLUMNS[c]}${cls ? ` ${cls}` : ''}`; if (cells[c].className !== cn) cells[c].className = cn; };
    const st = stateOf(v.flags), ln = S.mode === 'replay' ? '–' : linkShow(v.link), fs = faultsShow(v.faults);
    set(0, who(v.network, v.sysid));
    set(1, v.kind);
    set(2, modeShow(v.mode));
    set(3, STATE_SHOW[st], st === 'crashed' ? 'bad' : st === 'failsafe' ? 'warn' : '');
    set(4, fmt(v.agl, 1));
    set(5, fmt(v.speed, 1));
    set(6, v.batt < 0 ? '–' : `${v.batt}%`, v.batt >= 0 && v.batt < 20 ? 'bad' : v.batt >= 0 && v.batt < 35 ? 'warn' : '');
    set(7, ln, ln === 'cut' || ln === 'lost' ? 'bad' : ln === 'impaired' ? 'warn' : '');
    set(8, fs || '–', fs ? 'warn' : '');
    cells[8].title = fs;
    cells[0].style.borderLeft = `4px solid ${COLOURS[st]}`;
  });
  $('list-more').textContent = matched > list.length ? `${matched - list.length} more (filter or sort to narrow)` : (f ? `${matched} of ${count()}` : '');
}

function renderDetails() {
  const box = $('details');
  const i = S.sel.length ? indexOfId(S.sel[0]) : -1;
  if (i < 0) { box.hidden = true; return; }
  box.hidden = false;
  const v = vehicle(i);
  $('d-title').textContent = `sysid ${who(v.network, v.sysid)}`;
  const chips = $('d-selection');
  chips.textContent = '';
  S.sel.forEach((id, k) => {
    const j = indexOfId(id);
    if (j < 0) return;
    const c = document.createElement('span');
    c.className = 'chip';
    c.style.background = CHART_COLOURS[k % CHART_COLOURS.length];
    c.textContent = whoRow(j);
    chips.appendChild(c);
  });
  chips.appendChild(document.createTextNode(S.sel.length > 1 ? ' (shift-click to add or remove)' : ' shift-click more vehicles to compare'));
  const ln = S.mode === 'replay' ? '–' : linkShow(v.link);
  const kv = [
    ['id', `${v.id} (network ${v.network})`],
    ['kind', `${v.kind}, ${v.airframe}, ${v.flavor}`],
    ['state', STATE_SHOW[stateOf(v.flags)]],
    ['mode', modeShow(v.mode)],
    ['position', `n ${fmt(v.n, 1)} m, e ${fmt(v.e, 1)} m`],
    ['height', S.mode === 'replay' ? `${fmt(v.up, 1)} m above home` : `${fmt(v.agl, 1)} m above ground, ${fmt(v.up, 1)} m above home`],
    ['heading', `${v.yaw}°`],
    ['ground speed', `${fmt(v.speed, 1)} m/s`],
    ['battery', v.batt < 0 ? 'not modelled' : `${v.batt}%`],
    ['link', ln],
    ['mission', v.items ? `item ${v.item + 1} of ${v.items}${v.mstate === 4 ? ', complete' : ''}` : '–'],
    ['faults', faultsShow(v.faults) || 'none'],
    ['gcs port', v.gcs],
    ['api port', v.api],
  ];
  const t = $('d-telemetry');
  if (t.rows.length !== kv.length) {
    t.textContent = '';
    for (const [k] of kv) { const r = t.insertRow(); r.insertCell().textContent = k; r.insertCell(); }
  }
  kv.forEach(([, val], k) => { const c = t.rows[k].cells[1]; if (c.textContent !== val) c.textContent = val; });
  drawChart();
}

// The strip chart: height above ground (top) and ground speed (bottom)
// of the selected vehicles over the last minute (live) or the whole run
// (replay, with the slider's time marked).
function chartSeries(id) {
  if (S.mode === 'replay') {
    const v = S.replay.byId[id];
    if (!v) return null;
    return { t: v.t, a: v.up, s: v.spd, n: v.t.length, at: (k) => k };
  }
  const h = S.hist.get(id);
  if (!h) return null;
  const start = (h.head - h.n + HIST_N) % HIST_N;
  return { t: h.t, a: h.a, s: h.s, n: h.n, at: (k) => (start + k) % HIST_N };
}

function drawChart() {
  const c = $('chart');
  const r = c.getBoundingClientRect(), d = dpr();
  if (r.width < 10) return;
  if (c.width !== Math.round(r.width * d)) { c.width = Math.round(r.width * d); c.height = Math.round(r.height * d); }
  const g = c.getContext('2d');
  g.setTransform(d, 0, 0, d, 0, 0);
  g.clearRect(0, 0, r.width, r.height);
  const W = r.width, H = r.height, L = 34, R = 6, T = 12, gap = 16, ph = (H - T - gap - 14) / 2;
  let t1 = now(), t0 = t1 - 60;
  if (S.mode === 'replay') { t0 = S.replay.t0; t1 = Math.max(S.replay.t1, t0 + 1); }
  const series = S.sel.slice(0, CHART_COLOURS.length).map((id) => chartSeries(id)).filter(Boolean);
  let amax = 5, smax = 2;
  for (const s of series) for (let k = 0; k < s.n; k++) {
    const j = s.at(k), tt = s.t[j];
    if (tt < t0 || tt > t1) continue;
    if (s.a[j] !== null && s.a[j] > amax) amax = s.a[j];
    if (s.s[j] !== null && s.s[j] > smax) smax = s.s[j];
  }
  amax = niceStep(amax / 4) * 4; smax = niceStep(smax / 4) * 4;
  g.font = '10px system-ui, sans-serif'; g.fillStyle = '#555'; g.strokeStyle = '#e3e5ea'; g.lineWidth = 1;
  const panes = [[T, amax, 'a', S.mode === 'replay' ? 'height above home, m' : 'height above ground, m'], [T + ph + gap, smax, 's', 'ground speed, m/s']];
  for (const [y0, max, , title] of panes) {
    g.strokeRect(L, y0, W - L - R, ph);
    g.fillText(title, L + 4, y0 - 2);
    for (let q = 0; q <= 2; q++) {
      const y = y0 + ph - (q / 2) * ph;
      g.fillText(String(+(max * q / 2).toFixed(1)), 2, y + 3);
      if (q === 1) { g.beginPath(); g.moveTo(L, y); g.lineTo(W - R, y); g.stroke(); }
    }
  }
  const x = (t) => L + ((t - t0) / (t1 - t0)) * (W - L - R);
  g.fillText(S.mode === 'replay' ? `${t0.toFixed(0)} s` : '−60 s', L, H - 2);
  g.fillText(S.mode === 'replay' ? `${t1.toFixed(0)} s` : 'now', W - R - 22, H - 2);
  series.forEach((s, k) => {
    g.strokeStyle = CHART_COLOURS[k % CHART_COLOURS.length]; g.lineWidth = 1.5;
    for (const [y0, max, f] of panes) {
      g.beginPath();
      let pen = false;
      const stride = Math.max(1, Math.floor(s.n / (2 * (W - L - R))));
      for (let q = 0; q < s.n; q += stride) {
        const j = s.at(q), tt = s.t[j], val = s[f][j];
        if (tt < t0 || tt > t1 || val === null) { pen = false; continue; }
        const px = x(tt), py = y0 + ph - Math.max(0, Math.min(1, val / max)) * ph;
        if (pen) g.lineTo(px, py); else g.moveTo(px, py);
        pen = true;
      }
      g.stroke();
    }
  });
  if (S.mode === 'replay') {
    g.strokeStyle = '#000a'; g.lineWidth = 1;
    const px = x(S.replay.t);
    g.beginPath(); g.moveTo(px, T); g.lineTo(px, T + 2 * ph + gap); g.stroke();
  }
}

function select(id, add, centre) {
  if (add) {
    const k = S.sel.indexOf(id);
    if (k >= 0) S.sel.splice(k, 1); else S.sel.push(id);
  } else {
    S.sel = [id];
  }
  const i = indexOfId(id);
  if (i >= 0 && !add) {
    const v = vehicle(i);
    $('tp-n').value = Math.round(v.n); $('tp-e').value = Math.round(v.e);
    $('tp-alt').value = Math.round(v.up); $('tp-yaw').value = v.yaw;
  }
  if (i >= 0 && centre) centreOn(i);
  renderDetails(); renderList(); S.dirty = true;
}

function selected() {
  const i = S.sel.length ? indexOfId(S.sel[0]) : -1;
  return i < 0 ? null : vehicle(i);
}

function netq(v) { return v.network ? `?network=${v.network}` : ''; }

function wireControls() {
  $('btn-pause').onclick = () => api('POST', '/pause');
  $('btn-resume').onclick = () => api('POST', '/resume');
  $('btn-step').onclick = () => api('POST', '/step', { seconds: Number($('step-seconds').value) });
  $('btn-speed').onclick = () => api('POST', '/speed', { speed: Number($('speed-input').value) });
  $('btn-reset').onclick = () => { if (confirm('Reset the fleet to the scenario at time 0?')) api('POST', '/reset'); };
  $('btn-close').onclick = () => { S.sel = []; renderDetails(); renderList(); S.dirty = true; };
  $('btn-teleport').onclick = async () => {
    const v = selected();
    if (!v) return;
    const body = { position_ned_m: [Number($('tp-n').value), Number($('tp-e').value), -Number($('tp-alt').value)], yaw_deg: Number($('tp-yaw').value) };
    if (await api('POST', `/vehicles/${v.sysid}/teleport${netq(v)}`, body)) message(`teleported sysid ${v.sysid}`);
  };
  $('btn-remove').onclick = async () => {
    const v = selected();
    if (!v) return;
    if (await api('DELETE', `/vehicles/${v.sysid}${netq(v)}`)) { message(`removed sysid ${v.sysid}`); S.sel = []; renderDetails(); }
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
  for (const th of document.querySelectorAll('#vehicle-table th')) {
    th.addEventListener('click', () => {
      const key = th.dataset.key;
      if (S.sort.key === key) { if (S.sort.dir === 1) S.sort.dir = -1; else { S.sort.key = null; S.sort.dir = 1; } } else { S.sort.key = key; S.sort.dir = 1; }
      for (const h of document.querySelectorAll('#vehicle-table th')) {
        if (h.dataset.key === S.sort.key) h.setAttribute('aria-sort', S.sort.dir === 1 ? 'ascending' : 'descending'); else h.removeAttribute('aria-sort');
      }
      renderList();
    });
  }
  $('ev-type').onchange = () => { S.evDirty = true; renderEvents(); };
  $('ev-vehicle').oninput = () => { S.evDirty = true; renderEvents(); };
}

function updateLegend() {
  const h = S.colourBy === 'height';
  $('legend-state').hidden = h;
  $('legend-height').hidden = !h;
  $('ramp-labels').textContent = `0 · ${HEIGHT_MAX_M / 4} · ${HEIGHT_MAX_M}+ m`;
  $('height-title').textContent = S.mode === 'replay' ? 'height above home' : 'height above ground';
  $('fade-s').textContent = String(FADE_S);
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
    if (Math.abs(dx) + Math.abs(dy) > 2) { drag.moved = true; userMoved(); }
    S.view.cx -= dx / S.view.scale; S.view.cy += dy / S.view.scale;
    drag.x = ev.clientX; drag.y = ev.clientY;
    S.dirty = true;
  });
  canvas.addEventListener('wheel', (ev) => {
    ev.preventDefault();
    const r = canvas.getBoundingClientRect();
    zoom(ev.deltaY < 0 ? 1.2 : 1 / 1.2, ev.clientX - r.left, ev.clientY - r.top);
  }, { passive: false });
  $('btn-fit').onclick = () => fitAll(true);
  $('btn-zoom-in').onclick = () => zoom(1.5);
  $('btn-zoom-out').onclick = () => zoom(1 / 1.5);
  $('opt-trails').onchange = () => { S.dirty = true; };
  $('opt-labels').onchange = () => { S.dirty = true; };
  $('opt-colour').onchange = () => { S.colourBy = $('opt-colour').value; updateLegend(); S.dirty = true; };
  $('filter').oninput = renderList;
  window.addEventListener('resize', resize);
}

function pick(ev) {
  const r = canvas.getBoundingClientRect(), px = ev.clientX - r.left, py = ev.clientY - r.top;
  // A group badge zooms in on its group.
  for (const c of S.drawn.clusters || []) {
    if (px >= c[0] && px <= c[0] + c[2] && py >= c[1] && py <= c[1] + c[3]) { zoom(2.5, c[6], c[7]); return; }
  }
  const xy = S.drawn.xy;
  if (!xy) return;
  let best = -1, bestD = 12 * 12;
  for (let i = 0; i < count(); i++) {
    const dd = (xy[2 * i] - px) ** 2 + (xy[2 * i + 1] - py) ** 2;
    if (dd < bestD) { bestD = dd; best = i; }
  }
  if (best >= 0) select(S.meta[best][0], ev.shiftKey || ev.ctrlKey || ev.metaKey, false);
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
  const faults = [];
  R.doc.vehicles.forEach((v, i) => {
    const k = bsearch(v.t, t), k1 = Math.min(k + 1, v.t.length - 1);
    const span = v.t[k1] - v.t[k], f = span > 0 ? Math.min(1, Math.max(0, (t - v.t[k]) / span)) : 0;
    const lerp = (a) => (a[k] === null ? 0 : a[k1] === null ? a[k] : a[k] + f * (a[k1] - a[k]));
    let st = v.st[k] | 0;
    if (R.crashAt[v.sysid] !== undefined && t >= R.crashAt[v.sysid]) st |= F_CRASHED;
    vals.push(Math.round(lerp(v.n) * 10), Math.round(lerp(v.e) * 10), Math.round(lerp(v.up) * 10),
      Math.round(((v.yaw[k] || 0) + 360) % 360), Math.round((v.spd[k] || 0) * 10), st | (v.mode[k] << 4), -1);
    if (v.tn[k] !== null && v.te[k] !== null) targets.push(i, Math.round(v.tn[k] * 10), Math.round(v.te[k] * 10), Math.round((v.tu[k] || 0) * 10));
    // Faults in force at t, from the fault events.
    const active = new Map();
    for (const e of R.faultEvents[v.sysid] || []) {
      if (e.t_s > t) break;
      const key = `${e.unit}|${e.instance}`;
      if (e.type === 'ok') { for (const kk of [...active.keys()]) if (kk.startsWith(`${e.unit}|`) && (e.instance === 0 || kk === key)) active.delete(kk); } else active.set(key, [e.unit, e.type, e.instance]);
    }
    faults.push(active.size ? [...active.values()] : null);
  });
  S.vals = vals;
  S.targets = targets;
  S.faults = faults;
  const plans = { vehicles: [], fences: [] };
  for (const [sysid, wp] of Object.entries(R.missions)) {
    const last = wp.filter((m) => m[0] <= t).pop();
    if (last) plans.vehicles.push({ id: Number(sysid), wp: last[1], cur: 0, fence: null });
  }
  S.plans = plans;
  S.plansVersion = (S.plansVersion || 0) + 1;
  S.clock = { sim_time_s: t, speed: R.speed, paused: !R.playing, vehicles: count() };
  $('replay-time').textContent = `${t.toFixed(1)} s / ${R.t1.toFixed(1)} s`;
  $('slider').value = String(Math.round(((t - R.t0) / Math.max(1e-9, R.t1 - R.t0)) * 1000));
  // The address follows the slider (a few times a second at most).
  const nowMs = performance.now();
  if (!R.hashAt || nowMs - R.hashAt > 250 || !R.playing) {
    R.hashAt = nowMs;
    const h = `#t=${t.toFixed(1)}`;
    if (location.hash !== h) { R.ownHash = h; history.replaceState(null, '', h); }
  }
  S.evDirty = true;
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

// The recording's events as sentences: items with their number and the
// mission's length, modes from → to, faults as "motor 1 failed".
function replayEvents(doc, byId) {
  const items = {}, mode = {}, events = [];
  for (const e of doc.events) {
    const base = { t: e.t_s, sysid: e.sysid, net: 0 };
    const add = (kind, text) => events.push({ ...base, kind, text });
    switch (e.event) {
      case 'spawn': add('fleet', `spawned (${e.name || e.kind})`); break;
      case 'removal': add('fleet', `removed: ${e.reason}`); break;
      case 'arm': add('arm', 'armed'); break;
      case 'disarm': add('arm', 'disarmed'); break;
      case 'mode_change': {
        let from = mode[e.sysid];
        if (from === undefined) {
          const v = byId[e.sysid];
          if (v) { const k = bsearch(v.t, e.t_s - 1e-3); from = doc.modes[v.mode[k]]; }
        }
        add('mode', from !== undefined && from !== e.mode ? `mode ${modeShow(from)} → ${modeShow(e.mode)}` : `mode ${modeShow(e.mode)}`);
        mode[e.sysid] = e.mode;
        break;
      }
      case 'command': add('command', `${String(e.command).replace(/^MAV_CMD_/, '')}: ${e.result}`); break;
      case 'mission_uploaded': items[e.sysid] = e.items; add('mission', `mission of ${e.items} items uploaded`); break;
      case 'mission_item_reached': {
        const n = items[e.sysid];
        add('mission', n ? `item ${e.seq + 1} of ${n} reached` : `item ${e.seq + 1} reached`);
        break;
      }
      case 'mission_complete': add('mission', 'mission complete'); break;
      case 'failsafe': {
        const kind = String(e.kind).replace(/_/g, ' ');
        const link = /datalink/.test(e.kind);
        add(link ? 'link' : 'failsafe', e.action && e.action !== 'none' ? `failsafe ${kind} → ${modeShow(e.action)}` : kind);
        break;
      }
      case 'collision': break; // grouped
      case 'fault': add('fault', faultText(e.unit, e.type, e.instance)); break;
      case 'crash': add('crash', `crashed: ${e.reason}`); break;
      case 'text': add('text', `[${e.severity}] ${e.text}`); break;
      default: add('text', e.event);
    }
  }
  return events;
}

function seekToHash() {
  const R = S.replay;
  if (!R) return false;
  const m = /(?:^#|&)t=([0-9.]+)/.exec(location.hash);
  if (!m) return false;
  const t = Math.min(R.t1, Math.max(R.t0, Number(m[1])));
  if (!Number.isFinite(t)) return false;
  replayAt(t);
  renderEvents();
  return true;
}

async function startReplay() {
  document.body.classList.add('replay');
  $('replay-bar').hidden = false;
  $('conn').textContent = 'replay'; $('conn').className = 'ok';
  updateLegend();
  const doc = await api('GET', '/view/replay');
  if (!doc) return;
  let t0 = Infinity, t1 = -Infinity;
  let nmin = Infinity, nmax = -Infinity, emin = Infinity, emax = -Infinity;
  for (const v of doc.vehicles) {
    if (v.t.length) { t0 = Math.min(t0, v.t[0]); t1 = Math.max(t1, v.t[v.t.length - 1]); }
    for (let k = 0; k < v.n.length; k++) {
      const n = v.n[k], e = v.e[k];
      if (n === null || e === null) continue;
      if (n < nmin) nmin = n; if (n > nmax) nmax = n; if (e < emin) emin = e; if (e > emax) emax = e;
    }
  }
  if (!isFinite(t0)) { t0 = 0; t1 = 0; }
  const crashAt = {}, missions = {}, faultEvents = {};
  const byId = {};
  doc.vehicles.forEach((v) => { byId[v.sysid] = v; });
  for (const e of doc.events) {
    if (e.event === 'crash') {
      if (crashAt[e.sysid] === undefined) crashAt[e.sysid] = e.t_s;
      const v = byId[e.sysid];
      if (v) { const k = bsearch(v.t, e.t_s); if (v.n[k] !== null) S.crashes.push({ n: v.n[k], e: v.e[k], t: e.t_s, sysid: e.sysid }); }
    }
    if (e.event === 'collision') {
      const v = byId[e.sysid];
      let pos = null;
      if (v) { const k = bsearch(v.t, e.t_s); if (v.n[k] !== null) pos = [v.n[k], v.e[k]]; }
      noteCollision(e.t_s, 0, e.sysid, e.other_sysid, null, pos);
    }
    if (e.event === 'fault') (faultEvents[e.sysid] = faultEvents[e.sysid] || []).push(e);
    if (e.event === 'mission_uploaded' && e.waypoints_ned_m) {
      (missions[e.sysid] = missions[e.sysid] || []).push([e.t_s, e.waypoints_ned_m.map((p) => [p[0], p[1], -p[2]])]);
    }
  }
  S.events = replayEvents(doc, byId);
  S.modes = doc.modes;
  S.meta = doc.vehicles.map((v) => [v.sysid, 0, v.sysid, v.kind, v.airframe, 'recorded', '–', '–']);
  S.rowOf = new Map(S.meta.map((m, i) => [m[0], i]));
  S.ground = new Int32Array(S.meta.length);
  S.slow = new Int32Array(S.meta.length * SLOW);
  S.replay = { doc, t0, t1, t: t0, playing: false, speed: 1, crashAt, missions, faultEvents, byId, last: null, bounds: [nmin, nmax, emin, emax] };
  if (!seekToHash()) replayAt(t0);
  fitAll(false);
  S.frames = 1;
  document.body.dataset.frames = '1';
  renderEvents();
  window.addEventListener('hashchange', () => { if (location.hash !== S.replay.ownHash) seekToHash(); });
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
    const tnow = performance.now(), dt = ((tnow - R.last) / 1000) * R.speed;
    R.last = tnow;
    const t = Math.min(R.t1, R.t + dt);
    replayAt(t);
    if (t >= R.t1) { R.playing = false; $('btn-play').textContent = 'play'; replayAt(t); }
  }, 100);
}

// ---------- start ----------
async function main() {
  const q = new URLSearchParams(location.search);
  const hz = Number(q.get('hz'));
  if (hz >= 1 && hz <= 30) S.hz = hz;
  resize();
  wireMap();
  wireControls();
  updateLegend();
  requestAnimationFrame(loop);
  setInterval(() => { renderClock(); renderList(); renderDetails(); renderEvents(); renderDebug(); }, 500);
  const info = await api('GET', '/view/info');
  S.mode = info ? info.mode : 'live';
  if (S.mode === 'replay') { await startReplay(); return; }
  const world = await api('GET', '/view/world');
  if (world) { S.world = world; S.worldVersion = 1; S.dirty = true; }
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
