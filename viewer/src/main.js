// The Provis viewer: joins the session (docs/protocol.md), shows the scene with its
// radiosity textures (viewer/SERVER_API.md), lets the user walk or orbit, select and drag
// objects (leases and rights honoured), see the others' avatars, and chat.
import * as THREE from 'three';
import { TransformControls } from 'three/addons/controls/TransformControls.js';
import { Session, OrderError, canMove } from './session.js';
import { readScene } from './vrml.js';
import { World } from './world.js';
import { Textures } from './textures.js';
import { Avatars } from './avatars.js';
import { Navigation, isTyping } from './navigation.js';
import { sharedUniforms, LUX_MIN, LUX_MAX } from './radiosity_material.js';
import * as ui from './ui.js';

const POSE_INTERVAL_MS = 100; // camera poses at most 10 Hz
const MOVE_INTERVAL_MS = 100; // drag updates at most 10 Hz
const LEASE_RENEW_MS = 5000; // leases lapse after 10 s: renew well before
const REFERENCE_LUMINANCE = 250; // cd/m² that maps to 1 before tone mapping at 0 EV

const params = new URLSearchParams(location.search);
const userName = (params.get('name') || `Guest ${Math.floor(Math.random() * 900 + 100)}`).slice(0, 40);
const askedRole = params.get('role') || 'participant';

// --- three.js set-up ---------------------------------------------------------------------
const container = document.getElementById('view');
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
renderer.setSize(window.innerWidth, window.innerHeight);
renderer.outputColorSpace = THREE.SRGBColorSpace; // our shader writes sRGB itself
container.appendChild(renderer.domElement);
const floatLinear = renderer.extensions.has('OES_texture_float_linear');

const scene = new THREE.Scene();
scene.background = new THREE.Color(0x2a2c33);
const camera = new THREE.PerspectiveCamera(55, window.innerWidth / window.innerHeight, 0.05, 500);
camera.position.set(3, 2, 8);
const worldRoot = new THREE.Group();
worldRoot.name = 'world';
scene.add(worldRoot);
const world = new World(worldRoot);
const avatars = new Avatars(scene);
const nav = new Navigation(camera, renderer.domElement);
const textures = new Textures((name) => world.materials.get(name), floatLinear);

const gizmo = new TransformControls(camera, renderer.domElement);
gizmo.setSize(0.8);
const gizmoHelper = gizmo.getHelper ? gizmo.getHelper() : gizmo;
scene.add(gizmoHelper);
const selectionBox = new THREE.Box3Helper(new THREE.Box3(), 0x66b3ff);
selectionBox.visible = false;
scene.add(selectionBox);

window.addEventListener('resize', () => {
  camera.aspect = window.innerWidth / window.innerHeight;
  camera.updateProjectionMatrix();
  renderer.setSize(window.innerWidth, window.innerHeight);
});

// --- the session -------------------------------------------------------------------------
const wsUrl = `${location.protocol === 'https:' ? 'wss:' : 'ws:'}//${location.host}/ws`;
const session = new Session(wsUrl, userName, askedRole);
let vrmlInfo = { transforms: new Map(), materials: new Map(), viewpoint: null };
let selected = null;
let lighting = null;

/** The test hook (viewer/test/e2e.mjs) and a console handle. */
const provis = {
  ready: false,
  session,
  world,
  frames: 0,
  lastChat: null,
  lighting: null,
  errors: [],
  textureVersions: {},
  get state() {
    return {
      user: session.user,
      role: session.role,
      revision: session.revision,
      sceneRevision: session.sceneRevision,
      geometryRevision: world.sceneRevision,
      connected: session.connected,
      selected,
      users: [...session.users.values()].map((a) => ({ id: a.id, name: a.name, role: a.role, colour: a.colour })),
      leases: [...session.leases.values()],
      textures: Object.fromEntries(textures.latest),
      meshes: world.meshes.size,
      mismatches: world.mismatches,
    };
  },
  /** Moves an object's translation (parent frame, metres) through the drag path. */
  moveObject: (name, position, rotation) => moveObject(name, position, rotation),
  /** An object's local translation [x, y, z]. */
  objectPosition: (name) => world.transformOf(name)?.translation ?? null,
  /** World position of an object's pivot (its translation + centre), where the gizmo sits. */
  pivotPosition: (name) => world.nodes.get(name)?.pivot.getWorldPosition(new THREE.Vector3()).toArray() ?? null,
  /** World-space centre of an object's bounds. */
  worldCentre: (name) => {
    const b = world.boundsOf(name);
    return b.isEmpty() ? null : b.getCenter(new THREE.Vector3()).toArray();
  },
  /** The projected screen rectangle (CSS pixels) of an object's bounds, or null. */
  screenRect: (name) => screenRect(world.boundsOf(name)),
  /** The CSS-pixel position of a world point. */
  project: (p) => {
    const v = new THREE.Vector3().fromArray(p).project(camera);
    return [((v.x + 1) / 2) * window.innerWidth, ((1 - v.y) / 2) * window.innerHeight];
  },
  setCamera: (position, target) => nav.lookAt(position, target),
  setExposure: (ev) => setExposure(ev),
  setDisplayMode: (m) => setDisplayMode(m),
  sendChat: (text) => session.order({ type: 'chat', text }),
  select: (name) => select(name),
  /** Resolves after the next rendered frame. */
  frame: () => new Promise((resolve) => frameWaiters.push(resolve)),
  avatarPosition: (id) => avatars.positionOf(id),
  /** One's own camera pose {position, orientation} and navigation mode. */
  get camera() {
    return { position: camera.position.toArray(), orientation: camera.quaternion.toArray(), mode: nav.mode };
  },
  /** The gizmo: the object it is on, the handle under the pointer, whether it drags. */
  get gizmo() {
    return { object: gizmo.object ? gizmo.object.name : null, axis: gizmo.axis, dragging: gizmo.dragging, mode: gizmo.mode };
  },
};
window.provis = provis;
const frameWaiters = [];

function toast(text) {
  ui.toast(text);
  provis.errors.push(text);
}

async function loadScene() {
  const response = await fetch('/api/scene', { cache: 'no-store' });
  if (!response.ok) throw new Error(`/api/scene: HTTP ${response.status}`);
  const payload = await response.json();
  world.setGeometry(payload);
  textures.applyAll(world.materials.keys());
  refreshSelection();
  // Geometry older than the transforms already applied from events would be brought into
  // the wrong local frames: fetch again.
  if (payload.scene_revision < session.sceneRevision) setTimeout(() => reloadScene(), 0);
  return payload;
}

let reloading = null;
let reloadAgain = false;
function reloadScene() {
  if (reloading) {
    reloadAgain = true;
    return reloading;
  }
  reloading = loadScene()
    .catch((e) => toast(`cannot load the scene: ${e.message}`))
    .finally(() => {
      reloading = null;
      if (reloadAgain) {
        reloadAgain = false;
        reloadScene();
      }
    });
  return reloading;
}

session.on('welcome', (msg) => {
  vrmlInfo = readScene(session.vrml || '');
  world.shapeMaterials = vrmlInfo.materials;
  world.buildNodes([...session.objects.values()], vrmlInfo.transforms);
  avatars.sync(session.users, session.user);
  for (const [name, version] of Object.entries(msg.snapshot.textures)) textures.announce(name, version);
  ui.renderUsers(session);
  ui.renderChat(session.chat, session.users);
  provis.lastChat = session.chat.length ? session.chat[session.chat.length - 1] : null;
  updateStatus();
});

session.on('applied', (b) => {
  let refetch = false;
  for (const m of b.batch) {
    const kind = Object.keys(m)[0];
    const body = m[kind];
    if (kind === 'SetTransform') {
      const mine = b.by === session.user && mover.active === body.object;
      if (!mine) world.setTransform(body.object, body.transform);
    } else if (kind !== 'SetLight') {
      refetch = true;
    }
  }
  const c = b.changes || {};
  if (c.removed && c.removed.length) {
    world.remove(c.removed);
    for (const n of c.removed) session.objects.delete(n);
    if (selected && !world.nodes.has(selected)) select(null);
  }
  if (refetch || (c.added && c.added.length) || (c.materials && c.materials.length)) reloadScene();
  else if (world.sceneRevision >= 0) world.sceneRevision = b.scene_revision; // moved in place
  refreshSelection();
  updateStatus();
});

session.on('texture', (b) => textures.announce(b.name, b.version));
textures.onChange = () => {
  provis.textureVersions = textures.versions();
  updateStatus();
};

session.on('joined', () => {
  avatars.sync(session.users, session.user);
  ui.renderUsers(session);
});
session.on('left', () => {
  avatars.sync(session.users, session.user);
  ui.renderUsers(session);
});
session.on('camera', (b) => avatars.setPose(b.user, b.pose));
session.on('role-changed', () => {
  ui.renderUsers(session);
  refreshSelection();
});
session.on('chat', (b) => {
  provis.lastChat = b.line;
  ui.renderChat(session.chat, session.users);
});
for (const kind of ['lease-acquired', 'lease-released']) {
  session.on(kind, () => {
    refreshLeaseTints();
    refreshSelection();
  });
}
session.on('lighting', (msg) => setLighting(msg.status));
session.on('event', () => updateStatus());
session.on('close', () => {
  updateStatus();
  toast('disconnected from the session');
  ui.showReconnect(() => location.reload());
});

function setLighting(status) {
  lighting = status;
  provis.lighting = status;
  updateStatus();
}

function updateStatus() {
  ui.renderStatus({ session, lighting, geometryRevision: world.sceneRevision, textures });
}

// --- leases and dragging -----------------------------------------------------------------
let tinted = new Set();
function refreshLeaseTints() {
  for (const name of tinted) world.tint(name, null);
  tinted = new Set();
  for (const lease of session.leases.values()) {
    const holder = session.users.get(lease.holder);
    if (lease.holder === session.user) continue;
    world.tint(lease.object, holder ? holder.colour : '#ff8800');
    tinted.add(lease.object);
  }
}

/** Orders for one drag: acquire the lease, move (≤ 10 Hz), release. */
class Mover {
  constructor() {
    this.active = null;
    this.lastSent = 0;
    this.lastRenew = 0;
    this.timer = null;
    this.failed = false;
  }

  /** Takes the lease on `name`; rejects (OrderError) when someone else holds one. */
  async begin(name) {
    const blocking = session.blockingLease(name);
    if (blocking) throw new OrderError('leased', `'${blocking.object}' is held by ${blocking.holder_name}`);
    const cls = session.objects.get(name)?.class ?? 'furniture';
    if (!canMove(session.role, cls)) throw new OrderError('forbidden', `a ${session.role} cannot move ${cls}`);
    this.active = name;
    this.failed = false;
    try {
      await session.order({ type: 'acquire', object: name });
    } catch (e) {
      this.active = null;
      throw e;
    }
    this.lastRenew = performance.now();
  }

  /** Sends the object's current transform, at most every MOVE_INTERVAL_MS. */
  update(name) {
    if (this.active !== name || this.failed) return;
    const now = performance.now();
    const wait = MOVE_INTERVAL_MS - (now - this.lastSent);
    if (wait > 0) {
      if (!this.timer) this.timer = setTimeout(() => {
        this.timer = null;
        this.update(name);
      }, wait);
      return;
    }
    this.send(name).catch((e) => this.fail(e));
  }

  send(name) {
    this.lastSent = performance.now();
    if (this.lastSent - this.lastRenew > LEASE_RENEW_MS) {
      this.lastRenew = this.lastSent;
      session.order({ type: 'acquire', object: name }).catch((e) => this.fail(e));
    }
    return session.order({ type: 'move', object: name, transform: world.transformOf(name) }).then(() => {
      this.lastRenew = performance.now();
    });
  }

  fail(e) {
    this.failed = true;
    toast(`move refused: ${e.reason || e.message}`);
  }

  /** Sends the final transform and releases the lease. */
  async end(name) {
    if (this.timer) {
      clearTimeout(this.timer);
      this.timer = null;
    }
    if (this.active !== name) return;
    try {
      if (!this.failed) await this.send(name);
    } finally {
      this.active = null;
      await session.order({ type: 'release', object: name }).catch((e) => console.warn('provis: release', e));
    }
  }
}
const mover = new Mover();

async function moveObject(name, position, rotation) {
  const tr = world.transformOf(name);
  if (!tr) throw new OrderError('unknown-object', `no object '${name}'`);
  const before = world.transformOf(name);
  await mover.begin(name);
  try {
    world.setTransform(name, { ...tr, translation: position, rotation: rotation || tr.rotation });
    await mover.end(name);
  } catch (e) {
    world.setTransform(name, before);
    throw e;
  }
  refreshSelection();
  return world.transformOf(name);
}

let dragStart = null;
gizmo.addEventListener('dragging-changed', (e) => {
  nav.suspend(e.value);
  const name = selected;
  if (!name) return;
  if (e.value) {
    dragStart = world.transformOf(name);
    mover.begin(name).catch((err) => {
      toast(`cannot move ${name}: ${err.reason || err.message}`);
      mover.failed = true;
      if (dragStart) world.setTransform(name, dragStart);
    });
  } else {
    const start = dragStart;
    if (mover.failed || mover.active !== name) {
      if (start) world.setTransform(name, start);
      mover.active = null;
    } else {
      mover.end(name).catch((err) => toast(`move refused: ${err.reason || err.message}`));
    }
    refreshSelection();
  }
});
gizmo.addEventListener('objectChange', () => {
  if (!selected) return;
  if (mover.failed && dragStart) {
    world.setTransform(selected, dragStart);
    return;
  }
  mover.update(selected);
  updateSelectionBox();
});

// --- selection ---------------------------------------------------------------------------
const raycaster = new THREE.Raycaster();
let downAt = null;
renderer.domElement.addEventListener('pointerdown', (e) => {
  downAt = [e.clientX, e.clientY];
});
renderer.domElement.addEventListener('pointerup', (e) => {
  if (!downAt || e.button !== 0) return;
  const moved = Math.hypot(e.clientX - downAt[0], e.clientY - downAt[1]);
  downAt = null;
  if (moved > 4 || gizmo.dragging || gizmo.axis) return;
  const rect = renderer.domElement.getBoundingClientRect();
  const ndc = new THREE.Vector2(((e.clientX - rect.left) / rect.width) * 2 - 1, -((e.clientY - rect.top) / rect.height) * 2 + 1);
  raycaster.setFromCamera(ndc, camera);
  const hits = raycaster.intersectObjects([...world.meshes.values()], false);
  if (!hits.length) {
    select(null);
    return;
  }
  select(pickTarget(hits[0].object.userData.object));
});

/** Clicking selects the outermost object under the root; clicking again goes one level down. */
function pickTarget(hitName) {
  const chain = world.ancestry(hitName).filter((n) => {
    const node = world.nodes.get(n);
    return node && node.parent != null;
  });
  const candidates = chain.reverse(); // outermost first
  const i = candidates.indexOf(selected);
  if (i >= 0 && i + 1 < candidates.length) return candidates[i + 1];
  if (i >= 0) return candidates[i];
  return candidates[0] ?? hitName;
}

function select(name) {
  selected = name && world.nodes.has(name) ? name : null;
  refreshSelection();
}

function refreshSelection() {
  const name = selected;
  if (!name) {
    gizmo.detach();
    selectionBox.visible = false;
    ui.renderObject(null);
    return;
  }
  const node = world.nodes.get(name);
  const cls = session.objects.get(name)?.class ?? node?.cls ?? 'furniture';
  const blocking = session.blockingLease(name);
  const own = [...session.leases.values()].find((l) => l.holder === session.user && l.object === name);
  const allowed = canMove(session.role, cls);
  let hint;
  if (!allowed) {
    hint = session.role === 'viewer'
      ? 'You joined as a viewer: you can look, not move.'
      : `${cls} is moved by designers; your role is ${session.role}.`;
  } else if (blocking) {
    hint = `Held by ${blocking.holder_name}: you cannot move it until they let go.`;
  } else {
    hint = 'Drag the gizmo to move it (T: move, R: rotate).';
  }
  // Attach or detach only on a change: a detach in the middle of a drag would end it.
  const target = allowed && !blocking && node ? node.pivot : null;
  if (gizmo.object !== target) {
    if (target) gizmo.attach(target);
    else gizmo.detach();
  }
  const materials = new Set();
  if (node) {
    node.pivot.traverse((o) => {
      if (o.isMesh) {
        const m = world.shapeMaterials.get(o.userData.object);
        if (m) materials.add(m);
      }
    });
  }
  ui.renderObject({
    name,
    cls,
    path: world.ancestry(name).reverse().join(' › '),
    materials: [...materials],
    lease: blocking ? `held by ${blocking.holder_name}` : own ? 'held by you' : 'free',
    blocked: !!blocking || !allowed,
    hint,
    docs: `/docs/${encodeURIComponent(name)}`,
  });
  updateSelectionBox();
}

function updateSelectionBox() {
  if (!selected) return;
  const box = world.boundsOf(selected);
  selectionBox.visible = !box.isEmpty();
  selectionBox.box.copy(box);
}

function screenRect(box) {
  if (box.isEmpty()) return null;
  let x0 = Infinity;
  let y0 = Infinity;
  let x1 = -Infinity;
  let y1 = -Infinity;
  for (let i = 0; i < 8; i++) {
    const p = new THREE.Vector3(i & 1 ? box.max.x : box.min.x, i & 2 ? box.max.y : box.min.y, i & 4 ? box.max.z : box.min.z);
    p.project(camera);
    const x = ((p.x + 1) / 2) * window.innerWidth;
    const y = ((1 - p.y) / 2) * window.innerHeight;
    x0 = Math.min(x0, x);
    y0 = Math.min(y0, y);
    x1 = Math.max(x1, x);
    y1 = Math.max(y1, y);
  }
  return { x: x0, y: y0, width: x1 - x0, height: y1 - y0 };
}

// --- controls ----------------------------------------------------------------------------
function setExposure(ev) {
  const v = Number(ev);
  if (!Number.isFinite(v)) return;
  sharedUniforms.exposure.value = Math.pow(2, v) / REFERENCE_LUMINANCE;
  ui.byId('exposure').value = String(v);
  ui.byId('exposure-value').textContent = `${v >= 0 ? '+' : ''}${v.toFixed(1)} EV`;
}
function setDisplayMode(m) {
  const mode = Number(m) === 1 ? 1 : 0;
  sharedUniforms.mode.value = mode;
  ui.byId('display-mode').value = String(mode);
  ui.renderLegend(mode === 1, LUX_MIN, LUX_MAX);
}
ui.byId('exposure').addEventListener('input', (e) => setExposure(e.target.value));
ui.byId('display-mode').addEventListener('change', (e) => setDisplayMode(e.target.value));
ui.byId('nav-mode').addEventListener('change', (e) => nav.setMode(e.target.value));
ui.byId('gizmo-mode').addEventListener('change', (e) => gizmo.setMode(e.target.value));
window.addEventListener('keydown', (e) => {
  if (isTyping(e)) return;
  if (e.code === 'KeyT') {
    gizmo.setMode('translate');
    ui.byId('gizmo-mode').value = 'translate';
  } else if (e.code === 'KeyR') {
    gizmo.setMode('rotate');
    ui.byId('gizmo-mode').value = 'rotate';
  } else if (e.code === 'Escape') {
    select(null);
  }
});
ui.byId('chat-form').addEventListener('submit', (e) => {
  e.preventDefault();
  const input = ui.byId('chat-input');
  const text = input.value.trim();
  if (!text) return;
  session
    .order({ type: 'chat', text })
    .then(() => {
      input.value = '';
    })
    .catch((err) => toast(`chat refused: ${err.reason || err.message}`));
});

// --- own camera pose, ≤ 10 Hz ------------------------------------------------------------
let lastPose = null;
let lastPoseAt = 0;
function sendPose(now) {
  if (!session.connected || session.user == null || now - lastPoseAt < POSE_INTERVAL_MS) return;
  const p = camera.position;
  const q = camera.quaternion;
  const pose = { position: [p.x, p.y, p.z], orientation: [q.x, q.y, q.z, q.w] };
  if (lastPose && pose.position.every((v, i) => Math.abs(v - lastPose.position[i]) < 1e-3) && pose.orientation.every((v, i) => Math.abs(v - lastPose.orientation[i]) < 1e-4)) return;
  lastPose = pose;
  lastPoseAt = now;
  session.order({ type: 'camera', pose }).catch((e) => console.warn('provis: camera pose refused', e));
}

// --- start -------------------------------------------------------------------------------
function placeCamera() {
  const vp = vrmlInfo.viewpoint;
  if (vp) {
    camera.position.fromArray(vp.position);
    camera.quaternion.fromArray(vp.orientation);
    camera.fov = THREE.MathUtils.radToDeg(vp.fieldOfView);
    camera.updateProjectionMatrix();
    nav.setMode(nav.mode);
    return;
  }
  const box = world.bounds();
  if (box.isEmpty()) return;
  const c = box.getCenter(new THREE.Vector3());
  const r = box.getSize(new THREE.Vector3()).length();
  nav.lookAt([c.x + r * 0.4, c.y + r * 0.3, c.z + r * 0.6], c.toArray());
}

let lastTime = performance.now();
function animate(now) {
  requestAnimationFrame(animate);
  const dt = Math.min((now - lastTime) / 1000, 0.1);
  lastTime = now;
  nav.update(dt);
  sendPose(now);
  renderer.render(scene, camera);
  provis.frames++;
  while (frameWaiters.length) frameWaiters.shift()();
}

async function start() {
  setExposure(params.get('ev') ?? 0);
  setDisplayMode(params.get('display') ?? 0);
  updateStatus();
  requestAnimationFrame(animate);
  try {
    await session.connect();
    await loadScene();
    placeCamera();
    const r = await fetch('/api/lighting', { cache: 'no-store' });
    if (r.ok) {
      const status = await r.json();
      if (status && !lighting) setLighting(status);
    }
    provis.ready = true;
  } catch (e) {
    toast(`cannot join: ${e.message}`);
    provis.failed = e.message;
  }
  updateStatus();
}
start();
