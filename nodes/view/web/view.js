// The POM view: the memory drawn with three.js (Debian's libjs-three, r111), fed by the
// pom_view node's event stream (/api/events). World frame, metres, z up. No build step: a
// plain ES module. window.pomView exposes the page's state (tests read it).
import * as THREE from '/three/build/three.module.js';
import { OrbitControls } from '/three/examples/jsm/controls/OrbitControls.js';
import { CSS2DRenderer, CSS2DObject } from '/three/examples/jsm/renderers/CSS2DRenderer.js';

const MAX_LABELS = 300;     // labels are DOM elements: beyond this only the filtered first ones
const MAX_LIST_ROWS = 500;  // rows of the object list drawn at once
const FRUSTUM_DEPTH_M = 0.6;

const $ = (id) => document.getElementById(id);
const now_ms = () => performance.timeOrigin + performance.now();

// --- state ---------------------------------------------------------------------------------
const live = new Map();     // id -> entry, as the owner published it
let shown = live;           // what is drawn: live, or the memory at a time of the history
let trajectory = [];        // [{frame, stamp, t, R}]
let keyframe = null;        // {frame, stamp, t, R, camera}
let owner = { alive: false, who: '' };
let streamOpen = false;
let version = 0;
let selected = null;
let dirty = true;
let historyAt = null;       // null = live, else the stamp shown
let timeline = { first: 0, last: 0 };
const latencies = [];       // ms from the owner's publication to this page, per entry
let fps = 0;

// --- scene -------------------------------------------------------------------------------
const container = $('scene');
// No antialiasing: on a machine without a GPU (SwiftShader) it costs most of the frame.
const renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio);
container.appendChild(renderer.domElement);
const labels = new CSS2DRenderer();
labels.domElement.style.position = 'absolute';
labels.domElement.style.top = '0';
labels.domElement.style.pointerEvents = 'none';
container.appendChild(labels.domElement);

const scene = new THREE.Scene();
scene.background = new THREE.Color(0x15181d);
THREE.Object3D.DefaultUp.set(0, 0, 1);
const camera = new THREE.PerspectiveCamera(55, 1, 0.05, 500);
camera.up.set(0, 0, 1);
camera.position.set(6, -8, 7);
const controls = new OrbitControls(camera, renderer.domElement);
controls.target.set(0, 0, 0.5);
controls.update();
scene.add(new THREE.HemisphereLight(0xffffff, 0x404048, 1.0));
const sun = new THREE.DirectionalLight(0xffffff, 0.5);
sun.position.set(3, -5, 10);
scene.add(sun);

// The floor grid, z = 0, 1 m cells over 40 x 40 m, made of 1 m segments: a line with one end
// behind the camera is dropped whole by some GL implementations (SwiftShader), short ones are
// not.
function floorGrid(half) {
  const pos = [];
  const col = [];
  const axis = new THREE.Color(0x7a8494);
  const line = new THREE.Color(0x3a424e);
  for (let k = -half; k <= half; ++k) {
    for (let s = -half; s < half; ++s) {
      pos.push(s, k, 0, s + 1, k, 0, k, s, 0, k, s + 1, 0);
      const c = k === 0 ? axis : line;
      for (let i = 0; i < 4; ++i) col.push(c.r, c.g, c.b);
    }
  }
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.Float32BufferAttribute(pos, 3));
  g.setAttribute('color', new THREE.Float32BufferAttribute(col, 3));
  return new THREE.LineSegments(g, new THREE.LineBasicMaterial({ vertexColors: THREE.VertexColors }));
}
scene.add(floorGrid(20));
scene.add(new THREE.AxesHelper(1));

// Boxes: one instanced unit cube, a matrix (centre, size) and a colour per object.
const unitBox = new THREE.BoxBufferGeometry(1, 1, 1);
const boxMaterial = new THREE.MeshLambertMaterial({
  vertexColors: THREE.VertexColors, transparent: true, opacity: 0.8 });
let boxes = null;
let boxIds = [];            // instance index -> object id
function ensureCapacity(n) {
  if (boxes && boxes.userData.capacity >= n) return;
  const capacity = Math.max(1024, 2 ** Math.ceil(Math.log2(Math.max(1, n))));
  if (boxes) { scene.remove(boxes); boxes.geometry.dispose(); }
  const geometry = unitBox.clone();
  geometry.setAttribute('color',
    new THREE.InstancedBufferAttribute(new Float32Array(capacity * 3), 3));
  boxes = new THREE.InstancedMesh(geometry, boxMaterial, capacity);
  boxes.userData.capacity = capacity;
  boxes.frustumCulled = false;  // the unit cube's bounds say nothing of the instances
  boxes.count = 0;
  scene.add(boxes);
}

const relationLines = new THREE.LineSegments(new THREE.BufferGeometry(),
  new THREE.LineBasicMaterial({ vertexColors: THREE.VertexColors }));
relationLines.frustumCulled = false;
scene.add(relationLines);
const trajectoryLine = new THREE.Line(new THREE.BufferGeometry(),
  new THREE.LineBasicMaterial({ color: 0x4fc3f7 }));
trajectoryLine.frustumCulled = false;
scene.add(trajectoryLine);
const frustum = new THREE.LineSegments(new THREE.BufferGeometry(),
  new THREE.LineBasicMaterial({ color: 0xffeb3b }));
frustum.frustumCulled = false;
scene.add(frustum);
const highlight = new THREE.Box3Helper(new THREE.Box3(), new THREE.Color(0xffd54f));
highlight.visible = false;
scene.add(highlight);
const labelObjects = new Map();  // id -> CSS2DObject

// --- colours -----------------------------------------------------------------------------
const categoryColours = new Map();
function colourOf(category) {
  let c = categoryColours.get(category);
  if (!c) {
    // FNV-1a of the name, spread over the hue circle by the golden ratio: the same category
    // has the same colour in every session, and neighbouring hashes differ in hue.
    let h = 2166136261;
    for (const ch of category) h = Math.imul(h ^ ch.charCodeAt(0), 16777619) >>> 0;
    c = new THREE.Color().setHSL((h * 0.6180339887) % 1, 0.7, 0.55);
    categoryColours.set(category, c);
  }
  return c;
}

// --- entries -----------------------------------------------------------------------------
function withGeometry(e) {
  e.center = [0, 1, 2].map((i) => (e.min[i] + e.max[i]) / 2);
  e.size = [0, 1, 2].map((i) => Math.max(0.01, e.max[i] - e.min[i]));
  return e;
}
function present(e) { return e.status !== 'absent'; }

function filters() {
  return {
    text: $('search').value.trim().toLowerCase(),
    category: $('f-category').value,
    state: $('f-state').value,
    dynamic: $('f-dynamic').value,
    presence: $('f-presence').value,
  };
}
function matches(e, f) {
  if (f.category && e.category !== f.category) return false;
  if (f.state && e.state !== f.state) return false;
  if (f.dynamic && (f.dynamic === 'yes') !== e.dynamic) return false;
  if (f.presence && (f.presence === 'present') !== present(e)) return false;
  if (f.text && !(String(e.id) === f.text || e.category.toLowerCase().includes(f.text))) {
    return false;
  }
  return true;
}

// --- drawing -----------------------------------------------------------------------------
const m4 = new THREE.Matrix4();
const q0 = new THREE.Quaternion();
const v3 = new THREE.Vector3();
const s3 = new THREE.Vector3();

let fitted = false;  // the camera is placed once, on the first memory that has objects
function rebuild() {
  dirty = false;
  if (!fitted && shown.size) { fitCamera(); fitted = true; }
  const f = filters();
  const visible = [];
  for (const e of shown.values()) if (matches(e, f)) visible.push(e);
  visible.sort((a, b) => a.id - b.id);
  ensureCapacity(visible.length);
  const colours = boxes.geometry.attributes.color;
  boxIds = new Array(visible.length);
  visible.forEach((e, i) => {
    m4.compose(v3.fromArray(e.center), q0, s3.fromArray(e.size));
    boxes.setMatrixAt(i, m4);
    const c = colourOf(e.category);
    const k = present(e) ? 1 : 0.35;  // an absent object is drawn dim
    colours.setXYZ(i, c.r * k, c.g * k, c.b * k);
    boxIds[i] = e.id;
  });
  boxes.count = visible.length;
  boxes.instanceMatrix.needsUpdate = true;
  colours.needsUpdate = true;
  drawRelations(visible);
  drawLabels(visible);
  drawList(visible);
  drawEntry();
  drawTrajectory();
  $('counts').textContent = `${shown.size} objects` +
    (visible.length !== shown.size ? ` (${visible.length} shown)` : '') + ` · version ${version}`;
}

function drawRelations(visible) {
  const ids = new Set(visible.map((e) => e.id));
  const pos = [];
  const col = [];
  const on = new THREE.Color(0xffffff);
  const inside = new THREE.Color(0xff8a65);
  for (const e of visible) {
    for (const r of e.relations || []) {
      if (r.relation !== 'on' && r.relation !== 'in') continue;  // uphold / contain: inverses
      const o = shown.get(r.id);
      if (!o || !ids.has(o.id)) continue;
      pos.push(...e.center, ...o.center);
      const c = r.relation === 'on' ? on : inside;
      col.push(c.r, c.g, c.b, c.r, c.g, c.b);
    }
  }
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.Float32BufferAttribute(pos, 3));
  g.setAttribute('color', new THREE.Float32BufferAttribute(col, 3));
  relationLines.geometry.dispose();
  relationLines.geometry = g;
}

function drawLabels(visible) {
  const want = new Set(visible.slice(0, MAX_LABELS).map((e) => e.id));
  if (selected !== null && shown.has(selected)) want.add(selected);
  for (const [id, obj] of labelObjects) {
    if (!want.has(id)) { scene.remove(obj); labelObjects.delete(id); }
  }
  for (const id of want) {
    const e = shown.get(id);
    let obj = labelObjects.get(id);
    if (!obj) {
      const div = document.createElement('div');
      div.className = 'label';
      div.dataset.id = String(id);
      obj = new CSS2DObject(div);
      labelObjects.set(id, obj);
      scene.add(obj);
    }
    obj.element.textContent = `${e.id} ${e.category}`;
    obj.element.classList.toggle('selected', id === selected);
    obj.position.set(e.center[0], e.center[1], e.max[2] + 0.05);
  }
}

function drawList(visible) {
  const list = $('list');
  list.textContent = '';
  for (const e of visible.slice(0, MAX_LIST_ROWS)) {
    const li = document.createElement('li');
    li.dataset.id = String(e.id);
    if (e.id === selected) li.className = 'selected';
    const sw = document.createElement('span');
    sw.className = 'swatch';
    sw.style.background = '#' + colourOf(e.category).getHexString();
    li.append(sw, `${e.id} ${e.category}` + (e.state !== 'normal' ? ` · ${e.state}` : '') +
      (e.dynamic ? ' · dynamic' : '') + (present(e) ? '' : ' · absent'));
    li.onclick = () => select(e.id);
    list.appendChild(li);
  }
  $('list-count').textContent = visible.length > MAX_LIST_ROWS
    ? `first ${MAX_LIST_ROWS} of ${visible.length}` : `${visible.length} listed`;
  const cats = [...new Set([...shown.values()].map((e) => e.category))].sort();
  const sel = $('f-category');
  const have = [...sel.options].slice(1).map((o) => o.value);
  if (cats.join('\n') !== have.join('\n')) {
    const keep = sel.value;
    sel.length = 1;
    for (const c of cats) sel.add(new Option(c, c));
    sel.value = keep;
  }
}

function fmt(v) { return v.map((x) => x.toFixed(2)).join(', '); }
function drawEntry() {
  const box = $('entry');
  const e = selected !== null ? shown.get(selected) : null;
  highlight.visible = !!e;
  if (!e) { box.hidden = true; return; }
  highlight.box.min.fromArray(e.min);
  highlight.box.max.fromArray(e.max);
  box.hidden = false;
  const rel = (e.relations || []).map((r) => {
    const o = shown.get(r.id);
    return `<a data-id="${r.id}">${r.relation} ${r.id}${o ? ' ' + o.category : ''}</a>`;
  }).join(', ') || '—';
  const rows = [
    ['STATE', e.state], ['presence', e.status], ['dynamic', e.dynamic ? 'yes' : 'no'],
    ['relations', rel], ['observations', e.observations ?? '—'],
    ['first seen', e.first_seen_frame !== undefined ? `frame ${e.first_seen_frame}` : '—'],
    ['last seen', e.last_seen_frame !== undefined ? `frame ${e.last_seen_frame}` : '—'],
    ['centre (m)', fmt(e.center)], ['size (m)', fmt(e.size)],
  ];
  box.innerHTML = `<h3>${e.id} ${escapeHtml(e.category)}</h3><table>` +
    rows.map(([k, v]) => `<tr><td>${k}</td><td>${k === 'relations' ? v : escapeHtml(String(v))}` +
      '</td></tr>').join('') + '</table>';
  box.querySelectorAll('a').forEach((a) => { a.onclick = () => select(Number(a.dataset.id)); });
}
function escapeHtml(s) {
  return s.replace(/[&<>"']/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;',
    "'": '&#39;' })[c]);
}

function drawTrajectory() {
  const poses = historyAt === null ? trajectory : historyTrajectory;
  const pos = [];
  for (const p of poses) pos.push(...p.t);
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.Float32BufferAttribute(pos, 3));
  trajectoryLine.geometry.dispose();
  trajectoryLine.geometry = g;
  drawFrustum(poses.length ? poses[poses.length - 1] : null);
}

function drawFrustum(pose) {
  const g = new THREE.BufferGeometry();
  if (pose) {
    const k = (keyframe && keyframe.camera) ||
      { fx: 525, fy: 525, cx: 320, cy: 240, width: 640, height: 480 };
    const R = pose.R;
    const world = (u, v) => {
      const d = [(u - k.cx) / k.fx * FRUSTUM_DEPTH_M, (v - k.cy) / k.fy * FRUSTUM_DEPTH_M,
        FRUSTUM_DEPTH_M];
      return [0, 1, 2].map((i) => R[3 * i] * d[0] + R[3 * i + 1] * d[1] + R[3 * i + 2] * d[2] +
        pose.t[i]);
    };
    const c = [[0, 0], [k.width, 0], [k.width, k.height], [0, k.height]].map(([u, v]) => world(u, v));
    const pos = [];
    for (let i = 0; i < 4; ++i) pos.push(...pose.t, ...c[i], ...c[i], ...c[(i + 1) % 4]);
    g.setAttribute('position', new THREE.Float32BufferAttribute(pos, 3));
  }
  frustum.geometry.dispose();
  frustum.geometry = g;
}

function select(id) {
  selected = id;
  dirty = true;
}

// Picking: the nearest box the ray enters (a slab test per shown object).
const raycaster = new THREE.Raycaster();
const ndc = new THREE.Vector2();
let downAt = null;
renderer.domElement.addEventListener('pointerdown', (ev) => { downAt = [ev.clientX, ev.clientY]; });
renderer.domElement.addEventListener('pointerup', (ev) => {
  if (!downAt || Math.hypot(ev.clientX - downAt[0], ev.clientY - downAt[1]) > 4) return;
  const r = renderer.domElement.getBoundingClientRect();
  ndc.set(((ev.clientX - r.left) / r.width) * 2 - 1, -((ev.clientY - r.top) / r.height) * 2 + 1);
  raycaster.setFromCamera(ndc, camera);
  const hit = pick(raycaster.ray);
  if (hit !== null) select(hit);
});
const box3 = new THREE.Box3();
const hitPoint = new THREE.Vector3();
function pick(ray) {
  let best = null;
  let bestD = Infinity;
  for (const id of boxIds) {
    const e = shown.get(id);
    box3.min.fromArray(e.min);
    box3.max.fromArray(e.max);
    if (ray.intersectBox(box3, hitPoint)) {
      const d = hitPoint.distanceTo(ray.origin);
      if (d < bestD) { bestD = d; best = id; }
    }
  }
  return best;
}

function fitCamera() {
  if (!shown.size) return;
  const b = new THREE.Box3();
  for (const e of shown.values()) {
    b.expandByPoint(v3.fromArray(e.min));
    b.expandByPoint(v3.fromArray(e.max));
  }
  const c = b.getCenter(new THREE.Vector3());
  const r = Math.max(2, b.getSize(new THREE.Vector3()).length() / 2);
  controls.target.copy(c);
  camera.position.set(c.x + r * 0.8, c.y - r * 1.1, c.z + r * 1.0);
  controls.update();
  needsRender = true;
}

// --- the event stream --------------------------------------------------------------------
function setStatus() {
  const el = $('status');
  const connected = streamOpen && owner.alive;
  el.className = 'status ' + (historyAt !== null ? 'history' : connected ? 'live' : 'disconnected');
  el.textContent = !streamOpen ? 'disconnected' : !owner.alive ? 'disconnected (no memory owner)'
    : historyAt !== null ? 'history' : 'live';
  el.title = owner.who || '';
}

function applySnapshot(s) {
  live.clear();
  for (const e of s.objects) live.set(e.id, withGeometry(e));
  trajectory = s.trajectory;
  keyframe = s.keyframe;
  owner = s.owner;
  version = s.version;
  timeline = s.timeline;
  updateKeyframe();
  pomView.snapshots += 1;
  setTimeline();
  setStatus();
  dirty = true;
}

function applyObjects(d) {
  const t = now_ms();
  for (const e of d.upserts) {
    live.set(e.id, withGeometry(e));
    if (e.published_ns > 0) latencies.push(t - e.published_ns / 1e6);
  }
  for (const r of d.removed) {
    live.delete(r.id);
    if (r.published_ns > 0) latencies.push(t - r.published_ns / 1e6);
  }
  if (latencies.length > 20000) latencies.splice(0, latencies.length - 20000);
  version = Math.max(version, d.version);
  pomView.updates += 1;
  if (historyAt === null) dirty = true;
}

function updateKeyframe() {
  const img = $('keyframe');
  if (!keyframe) return;
  img.src = `/api/keyframe.jpg?frame=${keyframe.frame}`;
  dirty = true;  // the frustum takes the keyframe's camera
  img.hidden = false;
  $('keyframe-label').textContent = `keyframe of frame ${keyframe.frame}`;
}

function connect() {
  const source = new EventSource('/api/events');
  source.onopen = () => { streamOpen = true; setStatus(); };
  source.onerror = () => { streamOpen = false; pomView.disconnects += 1; setStatus(); };
  source.addEventListener('snapshot', (ev) => applySnapshot(JSON.parse(ev.data)));
  source.addEventListener('objects', (ev) => applyObjects(JSON.parse(ev.data)));
  source.addEventListener('reset', () => { live.clear(); dirty = true; });
  source.addEventListener('owner', (ev) => { owner = JSON.parse(ev.data); setStatus(); });
  source.addEventListener('frame', (ev) => {
    const p = JSON.parse(ev.data);
    trajectory.push(p);
    if (trajectory.length > 20000) trajectory.splice(0, trajectory.length - 20000);
    timeline.last = Math.max(timeline.last, p.stamp);
    if (!timeline.first) timeline.first = p.stamp;
    setTimeline();
    if (historyAt === null) dirty = true;
  });
  source.addEventListener('keyframe', (ev) => { keyframe = JSON.parse(ev.data); updateKeyframe(); });
}

// --- the time slider ---------------------------------------------------------------------
let historyTrajectory = [];
function setTimeline() {
  const slider = $('time');
  slider.disabled = !(timeline.last > timeline.first);
  if (historyAt === null) slider.value = slider.max;
}
function stampOf(v) {
  return Math.round(timeline.first + (timeline.last - timeline.first) * (v / 1000));
}
async function showAt(stamp) {
  const r = await fetch(`/api/at?stamp=${stamp}`);
  if (!r.ok) return;
  const s = await r.json();
  const m = new Map();
  for (const e of s.objects) m.set(e.id, withGeometry(e));
  historyAt = stamp;
  shown = m;
  historyTrajectory = s.trajectory;
  $('time-label').textContent = `${((stamp - timeline.first) / 1e9).toFixed(1)} s`;
  $('live').disabled = false;
  setStatus();
  dirty = true;
}
function goLive() {
  historyAt = null;
  shown = live;
  $('time-label').textContent = 'live';
  $('live').disabled = true;
  setTimeline();
  setStatus();
  dirty = true;
}
$('time').addEventListener('input', (ev) => {
  const v = Number(ev.target.value);
  if (v >= 1000) goLive(); else showAt(stampOf(v));
});
$('live').addEventListener('click', goLive);
for (const id of ['search', 'f-category', 'f-state', 'f-dynamic', 'f-presence']) {
  $(id).addEventListener('input', () => { dirty = true; });
}

// --- the loop ----------------------------------------------------------------------------
function resize() {
  const w = container.clientWidth;
  const h = container.clientHeight;
  renderer.setSize(w, h);
  labels.setSize(w, h);
  camera.aspect = w / Math.max(1, h);
  camera.updateProjectionMatrix();
}
window.addEventListener('resize', () => { resize(); needsRender = true; });
resize();

// A frame is drawn only when something changed (the memory, the camera, the window): an idle
// page costs nothing. fps counts the frames drawn in the last second of drawing.
let needsRender = true;
controls.addEventListener('change', () => { needsRender = true; });
let frames = 0;
let since = performance.now();
function loop() {
  requestAnimationFrame(loop);
  if (dirty) { rebuild(); needsRender = true; }
  const t = performance.now();
  if (needsRender) {
    needsRender = false;
    renderer.render(scene, camera);
    labels.render(scene, camera);
    frames += 1;
  }
  if (t - since >= 1000) {
    if (frames > 0) fps = (frames * 1000) / (t - since);
    $('fps').textContent = frames > 0 ? `${fps.toFixed(0)} fps` : 'idle';
    frames = 0;
    since = t;
  }
}

// What a test (or a curious user in the console) reads.
const pomView = {
  snapshots: 0,
  updates: 0,
  disconnects: 0,
  get connected() { return streamOpen && owner.alive; },
  get streamOpen() { return streamOpen; },
  get ownerAlive() { return owner.alive; },
  get fps() { return fps; },
  get version() { return version; },
  get count() { return shown.size; },
  get instances() { return boxes ? boxes.count : 0; },
  get labels() { return labelObjects.size; },
  get selected() { return selected; },
  get historyAt() { return historyAt; },
  get timeline() { return timeline; },
  get trajectoryLength() { return trajectory.length; },
  get keyframeFrame() { return keyframe ? keyframe.frame : null; },
  latencies,
  object(id) {
    const e = shown.get(id);
    return e ? { id: e.id, category: e.category, state: e.state, status: e.status,
      center: e.center, size: e.size, relations: e.relations } : null;
  },
  ids() { return [...shown.keys()]; },
  select,
  showAt,
  goLive,
  fitCamera,
  orbit(angle) {  // the camera on a circle around its target (benchmarks: every frame new)
    const t = controls.target;
    const r = Math.hypot(camera.position.x - t.x, camera.position.y - t.y);
    camera.position.set(t.x + r * Math.cos(angle), t.y + r * Math.sin(angle), camera.position.z);
    camera.lookAt(t);
    needsRender = true;
  },
  screenPoint(id) {  // where an object's centre is drawn, in page pixels (clicks in tests)
    const e = shown.get(id);
    if (!e) return null;
    const p = v3.fromArray(e.center).project(camera);
    const r = renderer.domElement.getBoundingClientRect();
    return [r.left + (p.x + 1) / 2 * r.width, r.top + (1 - p.y) / 2 * r.height];
  },
};
window.pomView = pomView;
connect();
loop();
