// locoman's operator console: the robot in 3D from the scene message (the URDF's shapes, posed each frame by the
// link poses the server computes with the model's forward kinematics), the scene's boxes, footsteps, CoM, ZMP and
// support polygon traces, a HUD, the head camera's view, WebXR where offered, and buttons that send the runtime
// the same events as the gamepad. Message formats: docs/console.md.
import * as THREE from 'three';

const params = new URLSearchParams(location.search);
const maxFps = Number(params.get('fps') || 60);  // tests cap the rendering (software WebGL is costly)
const TRACE = 2000;                              // points per trace

const canvas = document.getElementById('view');
const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio || 1);
renderer.setClearColor(0x1d2127);
const scene = new THREE.Scene();
scene.add(new THREE.HemisphereLight(0xffffff, 0x404050, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 1.8);
sun.position.set(2, -3, 5);
scene.add(sun);
const grid = new THREE.GridHelper(10, 20, 0x5a6470, 0x363c44);
grid.rotation.x = Math.PI / 2;  // the world is z-up
scene.add(grid);

// The operator's view: orbit around the robot (drag: rotate, wheel: zoom).
const camera = new THREE.PerspectiveCamera(50, 1, 0.02, 100);
camera.up.set(0, 0, 1);
const orbit = { azimuth: -2.2, elevation: 0.35, distance: 2.6, target: new THREE.Vector3(0, 0, 0.5) };
let drag = null;
canvas.addEventListener('pointerdown', (e) => { drag = { x: e.clientX, y: e.clientY }; });
window.addEventListener('pointerup', () => { drag = null; });
window.addEventListener('pointermove', (e) => {
  if (!drag) return;
  orbit.azimuth -= 0.005 * (e.clientX - drag.x);
  orbit.elevation = Math.min(1.5, Math.max(-0.2, orbit.elevation + 0.005 * (e.clientY - drag.y)));
  drag = { x: e.clientX, y: e.clientY };
  requestRender();
});
canvas.addEventListener('wheel', (e) => {
  orbit.distance = Math.min(20, Math.max(0.4, orbit.distance * Math.exp(0.001 * e.deltaY)));
  requestRender();
}, { passive: true });

// The robot's head camera: a rig placed at the head link each frame; the camera in it is fixed to the link with the
// rotation that made it look forward (world +x, up +z: every robot starts facing +x) in the first frame, so no
// per-robot axis convention is needed. The head link's own shapes are on layer 1, which the head camera skips.
const headRig = new THREE.Group();
scene.add(headRig);
const headCamera = new THREE.PerspectiveCamera(70, 4 / 3, 0.05, 50);
headRig.add(headCamera);
let headCalibrated = false;
camera.layers.enable(1);
function calibrateHead(q) {
  const look = new THREE.Matrix4().lookAt(new THREE.Vector3(0, 0, 0), new THREE.Vector3(1, 0, 0), new THREE.Vector3(0, 0, 1));
  const wanted = new THREE.Quaternion().setFromRotationMatrix(look);
  headCamera.quaternion.copy(q.clone().invert().multiply(wanted));
  headCalibrated = true;
}

// ---- scene objects ----
const robot = new THREE.Group();
scene.add(robot);
let linkGroups = [];
let objectMeshes = [];
let headLink = -1;
let sole = { length: 0.18, width: 0.07 };

function shapeMesh(s) {
  let geom;
  if (s.kind === 'box') geom = new THREE.BoxGeometry(s.size[0], s.size[1], s.size[2]);
  else if (s.kind === 'cylinder') {
    geom = new THREE.CylinderGeometry(s.radius, s.radius, s.length, 20);
    geom.rotateX(Math.PI / 2);  // three's cylinders lie along y, URDF's along z
  } else if (s.kind === 'sphere') geom = new THREE.SphereGeometry(s.radius, 16, 12);
  else geom = new THREE.BoxGeometry(0.03, 0.03, 0.03);  // a mesh the page does not load: a marker
  const c = s.rgba || [0.7, 0.7, 0.7, 1];
  const mat = new THREE.MeshStandardMaterial({ color: new THREE.Color(c[0], c[1], c[2]), roughness: 0.7,
                                               metalness: 0.05, transparent: c[3] < 1, opacity: c[3] });
  const m = new THREE.Mesh(geom, mat);
  m.position.set(s.xyz[0], s.xyz[1], s.xyz[2]);
  m.quaternion.setFromEuler(new THREE.Euler(s.rpy[0], s.rpy[1], s.rpy[2], 'ZYX'));  // URDF: R = Rz Ry Rx
  return m;
}

function buildScene(msg) {
  robot.clear();
  linkGroups = msg.links.map(() => { const g = new THREE.Group(); robot.add(g); return g; });
  for (const s of msg.shapes) {
    const mesh = shapeMesh(s);
    if (s.link === msg.head_link) mesh.layers.set(1);
    linkGroups[s.link].add(mesh);
  }
  headCalibrated = false;
  for (const m of objectMeshes) scene.remove(m);
  objectMeshes = msg.objects.map((o) => {
    const mesh = new THREE.Mesh(new THREE.BoxGeometry(o.size[0], o.size[1], o.size[2]),
                                new THREE.MeshStandardMaterial({ color: o.fixed ? 0x6d5a46 : 0xc8a060 }));
    scene.add(mesh);
    return mesh;
  });
  headLink = msg.head_link;
  sole = msg.sole;
  document.getElementById('command').textContent = msg.command;
  buildButtons(msg);
  window.__scene = { links: msg.links.length, shapes: msg.shapes.length, objects: msg.objects.length };
}

function makeTrace(color, z) {
  const pos = new Float32Array(3 * TRACE);
  const geom = new THREE.BufferGeometry();
  geom.setAttribute('position', new THREE.BufferAttribute(pos, 3));
  geom.setDrawRange(0, 0);
  const line = new THREE.Line(geom, new THREE.LineBasicMaterial({ color }));
  line.frustumCulled = false;
  scene.add(line);
  return { pos, geom, n: 0, z };
}
function pushTrace(tr, x, y, z) {
  if (tr.n === TRACE) { tr.pos.copyWithin(0, 3); tr.n--; }
  tr.pos.set([x, y, tr.z === undefined ? z : tr.z], 3 * tr.n);
  tr.n++;
  tr.geom.setDrawRange(0, tr.n);
  tr.geom.attributes.position.needsUpdate = true;
}
const comTrace = makeTrace(0xff5a5a);
const comGround = makeTrace(0xff9a9a, 0.002);
const zmpTrace = makeTrace(0x5aff8a, 0.003);
const zmpRefTrace = makeTrace(0x2f8f4f, 0.0025);
const comMarker = new THREE.Mesh(new THREE.SphereGeometry(0.02, 12, 8), new THREE.MeshBasicMaterial({ color: 0xff3030 }));
const zmpMarker = new THREE.Mesh(new THREE.SphereGeometry(0.012, 12, 8), new THREE.MeshBasicMaterial({ color: 0x30ff70 }));
scene.add(comMarker, zmpMarker);
const polyGeom = new THREE.BufferGeometry();
polyGeom.setAttribute('position', new THREE.BufferAttribute(new Float32Array(3 * 8), 3));
const polygon = new THREE.LineLoop(polyGeom, new THREE.LineBasicMaterial({ color: 0xffe066 }));
polygon.frustumCulled = false;
scene.add(polygon);
const footsteps = new THREE.Group();
scene.add(footsteps);
let footstepKey = '';

// Placed footsteps: solid outlines (faded once lifted); planned ones (the IS-MPC's footstep variables and QP2's
// candidates beyond its horizon, re-solved every tick): dashed.
function drawFootsteps(steps, planned) {
  const key = steps.map((f) => f[0] + ':' + f[6]).join(',') + '|' +
              planned.map((f) => f[0] + ':' + f[2].toFixed(3) + ':' + f[3].toFixed(3)).join(',');
  if (key === footstepKey) return;
  footstepKey = key;
  for (const c of footsteps.children) {  // the planned ones move every tick: free their GPU buffers
    c.geometry.dispose();
    c.material.dispose();
  }
  footsteps.clear();
  const outline = (side, x, y, theta, mat) => {
    const r = new THREE.LineSegments(new THREE.EdgesGeometry(new THREE.PlaneGeometry(sole.length, sole.width)), mat);
    r.position.set(x, y, 0.001);
    r.rotation.z = theta;
    if (mat.isLineDashedMaterial) r.computeLineDistances();
    footsteps.add(r);
  };
  for (const [, side, x, y, theta, , tEnd] of steps) {
    outline(side, x, y, theta, new THREE.LineBasicMaterial({ color: side === 'left' ? 0x66b3ff : 0xff8c66,
                                                           transparent: true, opacity: tEnd < 0 ? 1.0 : 0.5 }));
  }
  for (const [, side, x, y, theta] of planned) {
    outline(side, x, y, theta, new THREE.LineDashedMaterial({ color: side === 'left' ? 0x66b3ff : 0xff8c66,
                                                            dashSize: 0.01, gapSize: 0.008 }));
  }
  footsteps.userData.planned = planned.length;
}

// ---- HUD ----
const $ = (id) => document.getElementById(id);
const f3 = (v, d = 3) => (v === null || v === undefined) ? '-' : Number(v).toFixed(d);
function axisBar(v, limit) {
  const w = Math.min(1, Math.abs(v) / limit) * 50;
  return `<span class="axis"><span style="left:${v >= 0 ? 50 : 50 - w}px;width:${w}px"></span></span>`;
}

// ---- stream ----
const stats = { count: 0, gaps: 0, firstSeq: -1, lastSeq: -1, times: [], acks: [], scene: false, lastState: null };
window.__stats = stats;
let last = null;
let ws = null;

function onState(m) {
  if (stats.lastSeq >= 0 && m.seq !== stats.lastSeq + 1) stats.gaps++;
  if (stats.firstSeq < 0) stats.firstSeq = m.seq;
  stats.lastSeq = m.seq;
  stats.count++;
  const now = performance.now();
  stats.times.push(now);
  if (stats.times.length > 400) stats.times.shift();
  stats.lastState = { mode: m.mode, t: m.t, tick: m.tick, com: m.com };
  if (m.repeat) { stats.repeats = (stats.repeats || 0) + 1; return; }  // the loop published nothing new
  last = m;
  for (let i = 0; i < m.links.length && i < linkGroups.length; i++) {
    const p = m.links[i];
    linkGroups[i].position.set(p[0], p[1], p[2]);
    linkGroups[i].quaternion.set(p[3], p[4], p[5], p[6]);
  }
  for (let i = 0; i < m.objects.length && i < objectMeshes.length; i++) {
    const p = m.objects[i];
    objectMeshes[i].position.set(p[0], p[1], p[2]);
    objectMeshes[i].quaternion.set(p[3], p[4], p[5], p[6]);
  }
  pushTrace(comTrace, m.com[0], m.com[1], m.com[2]);
  pushTrace(comGround, m.com[0], m.com[1]);
  if (m.zmp[0] !== null) pushTrace(zmpTrace, m.zmp[0], m.zmp[1]);
  pushTrace(zmpRefTrace, m.zmp_ref[0], m.zmp_ref[1]);
  comMarker.position.set(m.com[0], m.com[1], m.com[2]);
  if (m.zmp[0] !== null) zmpMarker.position.set(m.zmp[0], m.zmp[1], 0.004);
  const pa = polyGeom.attributes.position;
  for (let i = 0; i < 8; i++) {
    const v = m.support[Math.min(i, m.support.length - 1)] || [0, 0];
    pa.setXYZ(i, v[0], v[1], 0.004);
  }
  polyGeom.setDrawRange(0, m.support.length);
  pa.needsUpdate = true;
  drawFootsteps(m.footsteps, m.planned_footsteps || []);
  orbit.target.set(m.base[0], m.base[1], 0.45);
  if (headLink >= 0 && headLink < m.links.length) {
    const p = m.links[headLink];
    headRig.position.set(p[0], p[1], p[2]);
    headRig.quaternion.set(p[3], p[4], p[5], p[6]);
    if (!headCalibrated) calibrateHead(headRig.quaternion);
  }
  requestRender();
}

function updateHud() {
  const m = last;
  if (!m) return;
  $('mode').textContent = m.mode;
  $('switching').textContent = m.switching ? `switching ${f3(m.blend, 2)}` : '';
  $('t').textContent = f3(m.t, 2);
  $('tick').textContent = m.tick;
  $('seq').textContent = m.seq;
  $('gaps').textContent = stats.gaps;
  const ts = stats.times;
  const span = ts.length > 1 ? (ts[ts.length - 1] - ts[0]) / 1000 : 0;
  $('rate').textContent = span > 0 ? ((ts.length - 1) / span).toFixed(1) : '-';
  $('base').textContent = `${f3(m.base[0])} ${f3(m.base[1])} ${f3(m.base[2])} m`;
  $('com').textContent = `${f3(m.com[0])} ${f3(m.com[1])} ${f3(m.com[2])} m (ref ${f3(m.com_ref[0])} ${f3(m.com_ref[1])})`;
  $('zmp').textContent = `${f3(m.zmp[0])} ${f3(m.zmp[1])} m (ref ${f3(m.zmp_ref[0])} ${f3(m.zmp_ref[1])})`;
  $('margin').textContent = m.cop_margin === null ? '-' : `${(1000 * m.cop_margin).toFixed(1)} mm`;
  $('contacts').textContent = `${m.contact[0] ? 'L' : '-'} ${m.contact[1] ? 'R' : '-'}${m.fallen ? '  FALLEN' : ''}`;
  $('joystick').innerHTML = `vx ${axisBar(m.command[0], 0.2)} ${f3(m.command[0], 3)}<br>vy ${axisBar(m.command[1], 0.05)} ` +
    `${f3(m.command[1], 3)}<br>&omega; ${axisBar(m.command[2], 0.3)} ${f3(m.command[2], 3)}${m.device_ok ? '' : ' (device lost)'}`;
  if (m.events.length) $('events').textContent = m.events.join(' ') + ` (t ${f3(m.t, 2)})`;
  $('switches').textContent = m.switches;
  $('refused').textContent = m.refused;
  $('refusals').innerHTML = m.refusals.slice(-4).map((r) =>
    `<div>${f3(r.t, 2)} s ${r.from} &rarr; ${r.to}: ${r.reason}</div>`).join('');
  const tm = m.timing;
  $('timing').textContent = `controller ${(1e6 * tm.controller_s).toFixed(0)} us, tick ${(1e3 * tm.tick_wall_s).toFixed(1)} ms, ` +
    `${f3(tm.real_time_factor, 2)}x real time`;
}

function connect() {
  ws = new WebSocket(`ws://${location.host}/ws`);
  ws.onopen = () => { $('conn').textContent = 'connected'; $('conn').className = ''; };
  ws.onclose = () => { $('conn').textContent = 'disconnected'; $('conn').className = 'bad'; setTimeout(connect, 1000); };
  ws.onmessage = (e) => {
    const m = JSON.parse(e.data);
    if (m.type === 'state') onState(m);
    else if (m.type === 'scene') { buildScene(m); stats.scene = true; }
    else if (m.type === 'ack') {
      stats.acks.push(m);
      $('ack').textContent = m.ok ? 'event accepted by the runtime' : `refused: ${m.error}`;
    }
  };
}

function send(event) {
  if (ws && ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify({ type: 'event', event }));
}

function buildButtons(msg) {
  const box = $('buttons');
  box.innerHTML = '';
  const add = (label, event, cls) => {
    const b = document.createElement('button');
    b.textContent = label;
    b.dataset.event = event;
    if (cls) b.className = cls;
    b.disabled = !msg.accepts_events;
    if (!msg.accepts_events) b.title = msg.events_refused_reason;
    b.addEventListener('click', () => send(event));
    box.appendChild(b);
  };
  add('Standing', 'mode:standing');
  add('Walking', 'mode:walking');
  add('Low level', 'mode:low_level');
  for (const p of msg.primitives) add(p.replaceAll('_', ' '), `primitive:${p}`);
  add('Grip close', 'grip:close');
  add('Grip open', 'grip:open');
  add('Stop', 'stop', 'stop');
}

// ---- rendering, on demand ----
let pending = false;
let lastRender = 0;
function requestRender() {
  if (pending || renderer.xr.isPresenting) return;
  pending = true;
  requestAnimationFrame(renderFrame);
}
function renderFrame(now) {
  if (now - lastRender < 1000 / maxFps - 1) { requestAnimationFrame(renderFrame); return; }
  pending = false;
  lastRender = now;
  updateHud();
  const w = canvas.clientWidth, h = canvas.clientHeight;
  if (canvas.width !== Math.floor(w * renderer.getPixelRatio()) || canvas.height !== Math.floor(h * renderer.getPixelRatio())) {
    renderer.setSize(w, h, false);
  }
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
  const ce = Math.cos(orbit.elevation);
  camera.position.set(orbit.target.x + orbit.distance * ce * Math.cos(orbit.azimuth),
                      orbit.target.y + orbit.distance * ce * Math.sin(orbit.azimuth),
                      orbit.target.z + orbit.distance * Math.sin(orbit.elevation));
  camera.lookAt(orbit.target);
  renderer.setScissorTest(false);
  renderer.setViewport(0, 0, w, h);
  renderer.render(scene, camera);
  // The head camera's inset, bottom right.
  const iw = Math.floor(w * 0.3), ih = Math.floor(iw * 3 / 4);
  renderer.setScissorTest(true);
  renderer.setScissor(w - iw - 8, 8, iw, ih);
  renderer.setViewport(w - iw - 8, 8, iw, ih);
  robot.visible = true;
  renderer.render(scene, headCamera);
  renderer.setScissorTest(false);
}
window.addEventListener('resize', requestRender);

// The number of lit (non-background) pixels of the canvas, for the tests.
window.__countLit = () => {
  const gl = renderer.getContext();
  const w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
  const px = new Uint8Array(4 * w * h);
  gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
  let lit = 0;
  for (let i = 0; i < px.length; i += 4) {
    if (Math.abs(px[i] - 0x1d) + Math.abs(px[i + 1] - 0x21) + Math.abs(px[i + 2] - 0x27) > 30) lit++;
  }
  return { lit, total: w * h, renderer: gl.getParameter(gl.RENDERER) };
};

// ---- WebXR: the operator's headset view from the robot's head, where the browser offers it ----
const xrButton = $('xr');
async function setupXr() {
  if (!navigator.xr || !(await navigator.xr.isSessionSupported('immersive-vr').catch(() => false))) {
    xrButton.textContent = 'VR not available';
    window.__xr = false;
    return;
  }
  window.__xr = true;
  xrButton.textContent = 'Enter VR';
  xrButton.disabled = false;
  renderer.xr.enabled = true;
  renderer.xr.setReferenceSpaceType('local');
  xrButton.addEventListener('click', async () => {
    const session = await navigator.xr.requestSession('immersive-vr', { optionalFeatures: ['local-floor'] });
    await renderer.xr.setSession(session);
    xrButton.textContent = 'In VR';
    // The headset's pose is relative to the head camera's rig, which follows the robot's head link.
    renderer.setAnimationLoop(() => { updateHud(); renderer.render(scene, headCamera); });
    session.addEventListener('end', () => { renderer.setAnimationLoop(null); xrButton.textContent = 'Enter VR'; });
  });
}
setupXr();
connect();
requestRender();
