// armplan's live view: the arm from the server's URDF (urdf-loader on three.js), the hub's
// telemetry as Server-Sent Events (/api/events), and the buttons, which POST to the server's
// own gRPC API (/api/home, /api/grab, /api/place, /api/stop). docs/VIEW.md describes it.
//
// window.armplanView exposes what the page shows, for tests: jointNames, jointAnglesRad (the
// rendered angles, API order), jointStampMs (Date.now() when they were set), jointTiming (the
// read behind them: [read by the server, sent by the server, received here] as Date.now() ms),
// renderAtMs and renderMs (the last frame's start and duration), softwareWebGl, grabEvents,
// grabOutcome, ready.
import * as THREE from 'three';
import {OrbitControls} from 'three/examples/jsm/controls/OrbitControls.js';
import URDFLoader from 'urdf-loader';

const view = (window.armplanView = {
  ready: false,
  jointNames: [],
  jointAnglesRad: [],
  jointStampMs: 0,
  jointTiming: [0, 0, 0],
  renderAtMs: 0,
  renderMs: 0,
  grabEvents: [],
  grabOutcome: null,
  messages: 0,
  topics: {},
});
const $ = (id) => document.getElementById(id);
let token = sessionStorage.getItem('armplan.token') || '';
let info = {token_required: false, sim: false, telemetry: false, ground_z_m: -0.1};

// ---- Scene: REP-103 frames, z up; the URDF's root link sits at the scene origin ----
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x16181c);
const camera = new THREE.PerspectiveCamera(45, 1, 0.01, 20);
camera.up.set(0, 0, 1);
camera.position.set(0.7, -0.8, 0.55);
// WebGL drawn in software (SwiftShader or llvmpipe: a headless browser, a machine without a GPU)
// takes its pixels from the same CPU as the live data: there, no multisampling (4x the pixel
// work) and one pixel per CSS pixel. In headless Chromium on 2 busy cores, multisampled frames
// kept the GPU process, and the page's main thread waiting on it, 60-140 ms at a grab's start.
function softwareWebGl() {
  try {
    const gl = document.createElement('canvas').getContext('webgl2');
    if (!gl) return false;
    const info = gl.getExtension('WEBGL_debug_renderer_info');
    const name = gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER);
    const lose = gl.getExtension('WEBGL_lose_context');
    if (lose) lose.loseContext();
    return /swiftshader|llvmpipe|softpipe|software/i.test(String(name));
  } catch (e) {
    return false;
  }
}
view.softwareWebGl = softwareWebGl();
const renderer =
    new THREE.WebGLRenderer({antialias: !view.softwareWebGl, preserveDrawingBuffer: true});
renderer.setPixelRatio(view.softwareWebGl ? 1 : window.devicePixelRatio);
$('view').appendChild(renderer.domElement);
const controls = new OrbitControls(camera, renderer.domElement);
controls.target.set(0.08, 0, 0.08);
controls.update();
scene.add(new THREE.HemisphereLight(0xffffff, 0x303040, 2.0));
const sun = new THREE.DirectionalLight(0xffffff, 1.5);
sun.position.set(1, -1, 2);
scene.add(sun);
scene.add(new THREE.AxesHelper(0.1));

const layers = {};  // topic -> THREE.Group of its entities
for (const topic of ['/scan', '/targets', '/plan', '/truth']) {
  layers[topic] = new THREE.Group();
  scene.add(layers[topic]);
}
let robot = null;

// Compiles the telemetry's materials now rather than when their first message comes: a first
// compile in a software-GL browser stalls the page (and the joint angles it shows) ~100 ms, at
// the start of a motion, when the plan's line arrives.
function warmUpShaders() {
  const g = new THREE.Group();
  const line = new THREE.BufferGeometry().setFromPoints(
      [new THREE.Vector3(), new THREE.Vector3(0, 0, 0.01)]);
  g.add(new THREE.Line(line, new THREE.LineBasicMaterial()));
  g.add(new THREE.Points(line, new THREE.PointsMaterial({size: 0.008})));
  const box = new THREE.BoxGeometry(0.01, 0.01, 0.01);
  g.add(new THREE.Mesh(box, material({r: 1, g: 1, b: 1, a: 1})));
  g.add(new THREE.Mesh(box, material({r: 1, g: 1, b: 1, a: 0.5})));
  scene.add(g);
  renderer.compile(scene, camera);
  scene.remove(g);
  line.dispose();
  box.dispose();
}

let dirty = true, lastRenderMs = 0;  // a frame is due; when the last one was drawn [ms]
function resize() {
  const el = $('view');
  renderer.setSize(el.clientWidth, el.clientHeight);
  camera.aspect = el.clientWidth / Math.max(1, el.clientHeight);
  camera.updateProjectionMatrix();
  dirty = true;
}
window.addEventListener('resize', resize);
resize();
// Render when something changed, at most kMaxFps: a software-rendered (headless) page would
// otherwise spend the CPU the live data needs.
const kMaxFps = 30;
const markDirty = () => {
  dirty = true;
};
controls.addEventListener('change', markDirty);
renderer.setAnimationLoop(() => {
  const now = performance.now();
  if (!dirty || now - lastRenderMs < 1000 / kMaxFps) return;
  dirty = false;
  lastRenderMs = now;
  view.renderAtMs = Date.now();
  renderer.render(scene, camera);
  view.renderMs = performance.now() - now;
});

// ---- Calls ----
function headers(extra = {}) {
  return token ? {...extra, Authorization: `Bearer ${token}`} : extra;
}
function say(text) {
  $('message').textContent = text;
}
async function errorText(res) {
  try {
    const e = await res.json();
    return `${e.error}: ${e.message}`;
  } catch {
    return `HTTP ${res.status}`;
  }
}
async function post(path, body) {
  return fetch(path, {
    method: 'POST',
    headers: headers({'Content-Type': 'application/json'}),
    body: body === undefined ? '' : JSON.stringify(body)
  });
}

// ---- The arm ----
function frameMatrix(frameId) {
  const link = robot && (robot.links[frameId] || robot.frames[frameId]);
  return link ? link.matrixWorld : new THREE.Matrix4();
}

function setJoints(names, positions) {
  if (!robot) return;
  for (let i = 0; i < names.length && i < positions.length; i++) {
    if (robot.joints[names[i]]) robot.setJointValue(names[i], positions[i]);
  }
  robot.updateMatrixWorld(true);
  view.jointAnglesRad = view.jointNames.map((n) => robot.joints[n].angle);
  view.jointStampMs = Date.now();
  $('joints').textContent =
      view.jointNames.map((n, i) => `${n} ${view.jointAnglesRad[i].toFixed(3)}`).join('  ');
}

async function loadRobot() {
  const res = await fetch('/api/robot_description', {headers: headers()});
  if (!res.ok) throw new Error(await errorText(res));
  const description = await res.json();
  robot = new URDFLoader().parse(description.urdf);
  for (const joint of Object.values(robot.joints)) joint.ignoreLimits = true;  // show what is
  scene.add(robot);
  dirty = true;
  view.jointNames = description.joint_names;
  const grid = new THREE.GridHelper(2, 40, 0x556070, 0x333a44);
  grid.rotation.x = Math.PI / 2;  // into the x-y plane
  grid.position.z = info.ground_z_m;
  scene.add(grid);
}

// ---- Telemetry (foxglove JSON messages from the hub) ----
function color(c, fallback = 0xcccccc) {
  return c ? new THREE.Color(c.r, c.g, c.b) : new THREE.Color(fallback);
}
function place(object, pose) {
  if (!pose) return object;
  const p = pose.position || {}, q = pose.orientation || {};
  object.position.set(p.x || 0, p.y || 0, p.z || 0);
  object.quaternion.set(q.x || 0, q.y || 0, q.z || 0, q.w === undefined ? 1 : q.w);
  return object;
}
function material(c) {
  return new THREE.MeshStandardMaterial(
      {color: color(c), transparent: !!c && c.a < 1, opacity: c && c.a !== undefined ? c.a : 1});
}

// One foxglove.SceneEntity as a group in its frame; metadata becomes the hover text.
function entityObject(e) {
  const g = new THREE.Group();
  for (const c of e.cylinders || []) {
    const geometry = new THREE.CylinderGeometry(
        0.5 * c.size.x * (c.top_scale ?? 1), 0.5 * c.size.x * (c.bottom_scale ?? 1), c.size.z, 24);
    geometry.rotateX(Math.PI / 2);  // three's cylinders run along y, foxglove's along z
    g.add(place(new THREE.Mesh(geometry, material(c.color)), c.pose));
  }
  for (const c of e.cubes || []) {
    const geometry = new THREE.BoxGeometry(c.size.x, c.size.y, c.size.z);
    g.add(place(new THREE.Mesh(geometry, material(c.color)), c.pose));
  }
  for (const s of e.spheres || []) {
    const geometry = new THREE.SphereGeometry(0.5 * s.size.x, 16, 12);
    g.add(place(new THREE.Mesh(geometry, material(s.color)), s.pose));
  }
  for (const l of e.lines || []) {
    const points = (l.points || []).map((p) => new THREE.Vector3(p.x, p.y, p.z));
    const geometry = new THREE.BufferGeometry().setFromPoints(points);
    const m = new THREE.LineBasicMaterial({color: color(l.color, 0xff7043)});
    const Kind = l.type === 2 ? THREE.LineSegments : l.type === 1 ? THREE.LineLoop : THREE.Line;
    g.add(place(new Kind(geometry, m), l.pose));
  }
  g.matrixAutoUpdate = false;
  g.matrix.copy(frameMatrix(e.frame_id));
  const meta = Object.fromEntries((e.metadata || []).map((kv) => [kv.key, kv.value]));
  g.userData = {id: e.id, meta};
  g.traverse((o) => {
    o.userData.entity = g;
  });
  return g;
}

// Removes an object from its layer and frees its GPU buffers (geometries and materials): the
// scene layers are rebuilt at 5-10 Hz for as long as the page is open.
function discard(layer, obj) {
  layer.remove(obj);
  obj.traverse((o) => {
    if (o.geometry) o.geometry.dispose();
    for (const m of [].concat(o.material || [])) m.dispose();
  });
}

function sceneUpdate(topic, msg) {
  const layer = layers[topic];
  const byId = (id) => layer.children.find((c) => c.userData.id === id);
  for (const d of msg.deletions || []) {
    if (d.type === 1) {
      for (const old of [...layer.children]) discard(layer, old);
    } else if (byId(d.id)) {
      discard(layer, byId(d.id));
    }
  }
  for (const e of msg.entities || []) {
    const old = byId(e.id);
    if (old) discard(layer, old);
    layer.add(entityObject(e));
  }
  if (topic === '/targets') listTargets(layer);
}

function listTargets(layer) {
  const ul = $('targets');
  ul.replaceChildren();
  for (const g of layer.children) {
    const m = g.userData.meta;
    const li = document.createElement('li');
    li.className = m.chosen === 'true' ? 'chosen' : m.verdict === 'graspable' ? '' : 'refused';
    li.textContent = `${g.userData.id}: ${m.verdict || ''}${m.reason ? ' - ' + m.reason : ''}`;
    ul.appendChild(li);
  }
}

function laserScan(msg) {
  const layer = layers['/scan'];
  const n = msg.ranges.length;
  const positions = [];
  const step = n > 1 ? (msg.end_angle - msg.start_angle) / (n - 1) : 0;
  for (let i = 0; i < n; i++) {
    const r = msg.ranges[i];
    if (!Number.isFinite(r) || r <= 0) continue;
    const a = msg.start_angle + i * step;
    positions.push(r * Math.cos(a), r * Math.sin(a), 0);
  }
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.Float32BufferAttribute(positions, 3));
  const points =
      new THREE.Points(geometry, new THREE.PointsMaterial({color: 0x4fc3f7, size: 0.008}));
  place(points, msg.pose);
  const g = new THREE.Group();
  g.add(points);
  g.matrixAutoUpdate = false;
  g.matrix.copy(frameMatrix(msg.frame_id));
  for (const old of [...layer.children]) discard(layer, old);
  layer.add(g);
}

let pageGrabRunning = false;
function onMessage(topic, msg) {
  view.messages++;
  dirty = true;
  view.topics[topic] = (view.topics[topic] || 0) + 1;
  if (topic === '/joint_states')
    setJoints(msg.name, msg.position);
  else if (topic === '/scan')
    laserScan(msg);
  else if (topic in layers)
    sceneUpdate(topic, msg);
  else if (topic === '/grab' && !pageGrabRunning)
    addTimeline(msg.message, false, msg.level >= 4);
}

function connectEvents() {
  const url = '/api/events' + (token ? `?token=${encodeURIComponent(token)}` : '');
  const source = new EventSource(url);
  source.onmessage = (ev) => {
    const receivedMs = Date.now();
    const m = JSON.parse(ev.data);
    if (m.topic === '/joint_states')
      view.jointTiming = [m.timestamp_ns / 1e6, m.sent_ns / 1e6, receivedMs];
    onMessage(m.topic, m.message);
  };
  source.onopen = () => {
    $('state').textContent = 'live';
  };
}

// ---- The grab timeline ----
let timelineStartS = null;
function addTimeline(text, final, bad) {
  const li = document.createElement('li');
  li.textContent = text;
  if (final)
    li.classList.add('final', bad ? 'bad' : 'good');
  else if (bad)
    li.classList.add('bad');
  $('timeline').appendChild(li);
  li.scrollIntoView({block: 'nearest'});
}
function grabEvent(e) {
  view.grabEvents.push(e);
  if (e.error) {
    addTimeline(`${e.error}: ${e.message}`, true, true);
    return;
  }
  if (timelineStartS === null) timelineStartS = e.time_s;
  const state = e.state.replace('GRAB_STATE_', '');
  let text = `+${(e.time_s - timelineStartS).toFixed(1)} s ${state}`;
  if (e.condition) text += ` (${e.condition})`;
  if (e.message) text += `: ${e.message}`;
  if (e.final) {
    view.grabOutcome = e.outcome.replace('GRAB_OUTCOME_', '');
    text += ` -> ${view.grabOutcome}`;
  }
  addTimeline(text, e.final, e.final && e.outcome !== 'GRAB_OUTCOME_SUCCEEDED');
  $('state').textContent = state.toLowerCase();
}

async function grab() {
  const body = {nearest: true};
  const x = parseFloat($('place-x').value), y = parseFloat($('place-y').value);
  if (Number.isFinite(x) && Number.isFinite(y)) {
    body.place = {x_m: x, y_m: y, z_m: parseFloat($('place-z').value) || 0};
  }
  $('timeline').replaceChildren();
  timelineStartS = null;
  view.grabEvents = [];
  view.grabOutcome = null;
  view.grabStreamEnded = false;
  pageGrabRunning = true;  // the hub's /grab lines would repeat this grab's events
  const res = await post('/api/grab', body);
  if (!res.ok) {
    pageGrabRunning = false;
    say(`grab refused: ${await errorText(res)}`);
    view.grabOutcome = 'REFUSED';
    return;
  }
  say(body.place ? 'grabbing' : 'grabbing; waits in PLACE for a place position');
  const reader = res.body.getReader();
  const decoder = new TextDecoder();
  let buffered = '';
  try {
    for (;;) {
      const {value, done} = await reader.read();
      if (done) break;
      buffered += decoder.decode(value, {stream: true});
      let nl;
      while ((nl = buffered.indexOf('\n')) >= 0) {
        const line = buffered.slice(0, nl).trim();
        buffered = buffered.slice(nl + 1);
        if (line) grabEvent(JSON.parse(line));
      }
    }
  } finally {
    pageGrabRunning = false;
    view.grabStreamEnded = true;
  }
  say(view.grabOutcome ? `grab ${view.grabOutcome.toLowerCase()}` : 'grab stream ended');
}

// ---- Buttons ----
$('home').onclick = async () => {
  say('homing');
  const res = await post('/api/home');
  say(res.ok ? (await res.json()).message || 'homed' : `home refused: ${await errorText(res)}`);
};
$('grab').onclick = () => {
  grab();
};
$('place').onclick = async () => {
  const p = {
    x_m: parseFloat($('place-x').value),
    y_m: parseFloat($('place-y').value),
    z_m: parseFloat($('place-z').value) || 0
  };
  const res = await post('/api/place', {place: p});
  say(res.ok ? 'placing' : `place refused: ${await errorText(res)}`);
};
$('stop').onclick = async () => {
  const res = await post('/api/stop');
  say(res.ok ? ((await res.json()).motion_was_running ? 'stopped the running motion' :
                                                        'stopped (no motion was running)') :
               `stop failed: ${await errorText(res)}`);
};

// ---- Hover: a target's verdict and reason ----
const raycaster = new THREE.Raycaster();
renderer.domElement.addEventListener('pointermove', (ev) => {
  const rect = renderer.domElement.getBoundingClientRect();
  const ndc = new THREE.Vector2(
      ((ev.clientX - rect.left) / rect.width) * 2 - 1,
      -((ev.clientY - rect.top) / rect.height) * 2 + 1);
  raycaster.setFromCamera(ndc, camera);
  const hits = raycaster.intersectObjects([layers['/targets'], layers['/truth']], true);
  const tip = $('tooltip');
  const entity = hits.length ? hits[0].object.userData.entity : null;
  if (!entity) {
    tip.hidden = true;
    return;
  }
  tip.textContent = [
    entity.userData.id, ...Object.entries(entity.userData.meta).map(([k, v]) => `${k}: ${v}`)
  ].join('\n');
  tip.style.left = `${ev.clientX + 14}px`;
  tip.style.top = `${ev.clientY + 14}px`;
  tip.hidden = false;
});

// ---- Start: the token when the server wants one, then the arm, then the live data ----
async function start() {
  try {
    await loadRobot();
  } catch (e) {
    say(`cannot load the arm: ${e.message}`);
    $('token-section').hidden = !info.token_required;
    return;
  }
  $('token-section').hidden = true;
  warmUpShaders();
  if (info.telemetry)
    connectEvents();
  else
    $('state').textContent = 'no telemetry';
  view.ready = true;
}

$('token-use').onclick = () => {
  token = $('token').value.trim();
  sessionStorage.setItem('armplan.token', token);
  start();
};

info = await (await fetch('/api/info')).json();
if (info.token_required && !token) {
  $('token-section').hidden = false;
  say('enter the token to see the arm and use the buttons (Stop works without it)');
} else {
  start();
}
