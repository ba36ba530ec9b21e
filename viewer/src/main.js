// The Provis viewer: joins the session (docs/protocol.md), shows the scene with its
// radiosity textures (viewer/SERVER_API.md), lets the user walk or orbit, select and drag
// objects (leases, rights and protection profiles honoured), see the others' avatars, chat,
// undo and redo, browse and restore the history, switch projects, place components from the
// library and type commands (the Constructeur), read the Expert's report. This file wires the
// parts together: the session's events to the world, the textures, the avatars, the selection
// (selection.js), the gizmo (drag.js), the panels (panels.js), the protection section
// (protection.js), the history (history.js), the reconnection (reconnect.js), the project's
// URLs and links (project.js), the library panel (library.js) with its thumbnails
// (thumbnails.js) and drag-and-drop (dragdrop.js, models.js), the placements and moves
// (constructeur.js), the mechanisms driven by dragging (mechanism.js), anchor snapping
// (anchors.js), what this view hides and locks (viewstate.js), the command line
// (commandline.js), the Expert's report (expert.js), the Lux tool's readouts (lux.js) and the
// calculation grids (grids.js).
import * as THREE from 'three';
import { Session, OrderError, fragmentObjects } from './session.js';
import { readScene } from './vrml.js';
import { World, frameBounds } from './world.js';
import { Textures, workerLoader } from './textures.js';
import { Avatars, clearStart } from './avatars.js';
import { Navigation, isTyping } from './navigation.js';
import { Drag } from './drag.js';
import { Selection, screenRect } from './selection.js';
import { Panels } from './panels.js';
import { Reconnector, connectionLabel, refusalMessage } from './reconnect.js';
import { HistoryPanel, undoKeyAction } from './history.js';
import { Project, parseLink, objectLink } from './project.js';
import { ProtectionPanel } from './protection.js';
import { LibraryPanel, componentOf } from './library.js';
import { Constructeur, PlacementFields } from './constructeur.js';
import { CommandLine } from './commandline.js';
import { Outliner } from './outliner.js';
import { ExpertPanel, focusView } from './expert.js';
import { RulesPane } from './rules.js';
import { FiguresForm, FIGURE_FIELDS } from './figures.js';
import { MechanismDrag } from './mechanism.js';
import { ComponentModels } from './models.js';
import { LibraryDrop } from './dragdrop.js';
import { Thumbnails } from './thumbnails.js';
import { ViewState, viewStateKey } from './viewstate.js';
import { AnchorSnapper } from './anchors.js';
import { LuxTool } from './lux.js';
import { GridsView, luminanceScaleMax } from './grids.js';
import { MODE_FALSE_COLOUR_LUMINANCE, sharedUniforms } from './radiosity_material.js';

const POSE_INTERVAL_MS = 100; // camera poses at most 10 Hz

const params = new URLSearchParams(location.search);
const userName = (params.get('name') || `Guest ${Math.floor(Math.random() * 900 + 100)}`).slice(0, 40);
// Only a role the URL asks for: a server with accounts grants the account's role unless
// asked for less (an invited designer asking for nothing stays a designer), an open server
// grants participant.
const askedRole = params.get('role') || null;
const isMac = /Mac|iPhone|iPad/.test(navigator.platform || navigator.userAgent);
// The project of this page: `/p/NAME/…` or the default one at `/`; every URL goes under it.
const project = new Project(location.pathname);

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
// `?textures=f16|f32` asks another format than RGB9E5, `?upload=rgb9e5` uploads RGB9E5 as it
// comes rather than as half floats (for comparisons: viewer/test/bench-live.mjs).
const textureFormat = ['f16', 'f32'].includes(params.get('textures')) ? params.get('textures') : 'rgb9e5';
const textures = new Textures((name) => world.materials.get(name), floatLinear, project.base, {
  renderer,
  load: workerLoader(),
  format: textureFormat,
  halfFloats: params.get('upload') !== 'rgb9e5',
});

window.addEventListener('resize', () => {
  camera.aspect = window.innerWidth / window.innerHeight;
  camera.updateProjectionMatrix();
  renderer.setSize(window.innerWidth, window.innerHeight);
});

// What this viewer hides and locks (the outliner's eye and padlock; local, viewstate.js).
const viewState = new ViewState(window.localStorage ?? null, viewStateKey(project.base));
/** Whether object `name`'s meshes may be picked in this view (neither hidden nor locked). */
const pickable = (name) => viewState.pickable(world.ancestry(name));
/** Draws the meshes of what this view hides no more, and hides the others. */
function applyViewState() {
  for (const [name, mesh] of world.meshes) mesh.visible = viewState.shown(world.ancestry(name));
}

// --- the session, the panels, the gizmo and the selection --------------------------------
const session = new Session(project.wsUrl(location), userName, askedRole);
let vrmlInfo = { transforms: new Map(), materials: new Map(), viewpoint: null };

let joinFailure = null; // why the viewer could not join, for good (provis.failed too)
const reconnector = new Reconnector({ connect: () => session.connect(), onChange: (state) => reconnectChanged(state) });
const panels = new Panels({
  session,
  world,
  textures,
  onNavMode: (mode) => nav.setMode(mode),
  onGizmoMode: (mode) => drag.setMode(mode),
  connection: () =>
    connectionLabel({ connected: session.connected, joined: session.joined, state: reconnector.state, retryAt: reconnector.retryAt, since: reconnector.since, now: Date.now(), failed: joinFailure }),
  onUndo: () => undoRedo('undo').catch(() => {}),
  onRedo: () => undoRedo('redo').catch(() => {}),
  onHistory: (open) => toggleHistory(open),
  onSignOut: () => {
    reconnector.stop();
    session.close();
  },
});
const toast = (text) => panels.toast(text);
const historyPanel = new HistoryPanel({ session, toast, box: document.getElementById('history-panel'), body: document.getElementById('history-body'), base: project.base });
const drag = new Drag({
  camera,
  dom: renderer.domElement,
  scene,
  world,
  session,
  nav,
  toast,
  selected: () => selection.selected,
  onMoved: () => selection.refresh(),
  onMoving: () => selection.updateBox(),
  snap: (name) => anchorSnapper.snap(name),
  onSnap: (name, snap, released) => anchorSnapped(name, snap, released),
});
// Anchor-to-anchor snapping in the gizmo's drags (anchors.js).
const anchorSnapper = new AnchorSnapper(world, session, (id) => library.component(id));
/** The last snap offered for an `attach` after a release: {object, to, anchor, child_anchor, kind}, or null. */
let attachOffer = null;

/** The status line follows a drag's snap; after the release it offers to `attach` the two anchors. */
let snapShown = false; // the status line shows a snap (its own to clear)
function anchorSnapped(name, snap, released) {
  if (!snap) {
    if (snapShown) statusHint(null);
    snapShown = false;
    return;
  }
  snapShown = true;
  if (!released) {
    statusHint(`${name}.${snap.anchor} snaps to ${snap.object}.${snap.to} (${snap.kind})`);
    return;
  }
  const order = { type: 'attach', object: name, to: snap.object, anchor: snap.to, child_anchor: snap.anchor, kind: snap.kind };
  attachOffer = order;
  statusHint(`${name}.${snap.anchor} is on ${snap.object}.${snap.to}.`, {
    label: `attach (${snap.kind})`,
    run: () =>
      orderOrMalformed(order).then(
        () => {
          attachOffer = null;
          statusHint(null);
          toast(`${name}.${snap.anchor} attached to ${snap.object}.${snap.to}`);
        },
        (e) => toast(`attach refused: ${e.reason || e.message}`),
      ),
  });
}
const protection = new ProtectionPanel({ session, toast, box: document.getElementById('object-protection') });
const selection = new Selection({
  camera,
  dom: renderer.domElement,
  scene,
  world,
  session,
  drag,
  showObject: (info) => {
    panels.showObject(info);
    protection.render(info ? info.name : null, info ? info.cls : null);
    placementFields.show(info ? info.name : null, !!info && !info.blocked);
    const entry = info ? session.objects.get(info.name) : null;
    figuresForm.show(info ? info.name : null, !!entry && (entry.component || FIGURE_FIELDS.some(([k]) => Number.isFinite(entry[k]))));
    outliner.setSelected(info ? info.name : null);
    showObjectLink(info ? info.name : null);
  },
  base: project.base,
  // An armed placement first, then the Lux tool: neither selects.
  claimClick: (ndc) => constructeur.click(ndc) || luxTool.click(ndc),
  pickable,
});

// --- the Constructeur: the library panel, placements, typed values, the command line -------
// The components' models: the drag's ghost, the footprint, the thumbnails (models.js).
const models = new ComponentModels(project.base);
const library = new LibraryPanel({
  session,
  box: document.getElementById('library-panel'),
  base: project.base,
  toast,
  onPlace: (id) => constructeur.arm(id),
  onDragStart: (id, e) => libraryDrop.begin(id, e),
  thumbnails: new Thumbnails(models),
});
const placeHint = document.getElementById('place-hint');
const constructeur = new Constructeur({
  camera,
  dom: renderer.domElement,
  world,
  session,
  drag,
  toast,
  component: (id) => library.component(id),
  modelBounds: (id) => models.boundsOf(id),
  pickable,
  onArmed: (id) => statusHint(id ? `Click a floor or a desk top to place ${id} (Esc cancels).` : null),
});

/**
 * The gestures' status line (a placement armed, a mechanism driven, an anchor snapped):
 * `text`, or hidden (null); `action` ({label, run}) adds a button, and a dismiss.
 */
function statusHint(text, action = null) {
  placeHint.hidden = !text;
  // Below the toolbar, however many rows it wraps to.
  if (text) placeHint.style.top = `${Math.round(document.getElementById('toolbar').getBoundingClientRect().bottom) + 8}px`;
  placeHint.replaceChildren(document.createTextNode(text || ''));
  if (!text || !action) {
    attachOffer = null;
    return;
  }
  const go = document.createElement('button');
  go.type = 'button';
  go.className = 'hint-action';
  go.textContent = action.label;
  go.addEventListener('click', () => action.run());
  const no = document.createElement('button');
  no.type = 'button';
  no.className = 'hint-dismiss';
  no.textContent = '×';
  no.title = 'Dismiss';
  no.addEventListener('click', () => statusHint(null));
  placeHint.append(' ', go, ' ', no);
}

// A drag on a hinged or sliding part drives its joint (mechanism.js).
const mechanism = new MechanismDrag({
  camera,
  dom: renderer.domElement,
  world,
  session,
  nav,
  toast,
  busy: () => drag.engaged || !!constructeur.armed,
  pickable,
  hint: (text) => statusHint(text ?? (constructeur.armed ? `Click a floor or a desk top to place ${constructeur.armed} (Esc cancels).` : luxTool.active ? LUX_HINT : null)),
});
// The Lux tool: a click reads the lighting of the surface under it (lux.js).
const LUX_HINT = 'Lux: click a surface to read its lux and cd/m² (L or Esc ends).';
const luxTool = new LuxTool({
  camera,
  world,
  session,
  layer: document.getElementById('lux-labels'),
  toast,
  pickable,
  onToggle: (on) => {
    document.getElementById('lux-toggle').setAttribute('aria-pressed', String(on));
    document.body.classList.toggle('lux-mode', on);
    if (on) statusHint(LUX_HINT);
    else if (!placeHint.hidden && placeHint.textContent === LUX_HINT) statusHint(null);
  },
});
document.getElementById('lux-toggle').addEventListener('click', () => luxTool.toggle());
session.on('lighting', (msg) => luxTool.relight(msg.status));
// The calculation grids (grids.js): the task areas' grids drawn in the scene, the panel.
const gridsView = new GridsView({
  camera,
  parent: scene,
  session,
  layer: document.getElementById('grid-labels'),
  panel: document.getElementById('grids-panel'),
  toast,
  onToggle: (on) => document.getElementById('grids-toggle').setAttribute('aria-pressed', String(on)),
});
document.getElementById('grids-toggle').addEventListener('click', () => gridsView.toggle());
document.querySelector('#grids-panel .close').addEventListener('click', () => gridsView.toggle(false));
session.on('lighting', (msg) => gridsView.relight(msg.status));
session.on('expert', (msg) => gridsView.reported(msg.scene_revision));
renderer.domElement.addEventListener('pointermove', (e) => {
  if (!gridsView.active) return;
  const r = renderer.domElement.getBoundingClientRect();
  gridsView.pointer([((e.clientX - r.left) / r.width) * 2 - 1, -((e.clientY - r.top) / r.height) * 2 + 1]);
});
renderer.domElement.addEventListener('pointerleave', () => gridsView.pointer(null));
// The "False colour" display (key F): the luminance in cd/m² on the report's ramp, its scale
// topped at a round value above the textures' 99th percentile (grids.js), and back.
let displayBeforeFalseColour = 0;
function rescaleLuminance() {
  // The luminaires' own surfaces (those that emit) are left out: their atlases may be many
  // texels for little area, and a scale up to their luminance would leave the room dark blue.
  const emitting = new Set();
  for (const mesh of world.meshes.values()) {
    const m = mesh.geometry.getAttribute('exitance');
    if (m && m.array.some((v) => v > 0)) emitting.add(mesh.userData.texture);
  }
  panels.setLuminanceScale(luminanceScaleMax(textures.luminances(200000, (name) => emitting.has(name))));
}
function toggleFalseColour(on = sharedUniforms.mode.value !== MODE_FALSE_COLOUR_LUMINANCE) {
  const now = sharedUniforms.mode.value === MODE_FALSE_COLOUR_LUMINANCE;
  if (on && !now) {
    displayBeforeFalseColour = sharedUniforms.mode.value;
    rescaleLuminance();
    panels.setDisplayMode(MODE_FALSE_COLOUR_LUMINANCE);
  } else if (!on && now) {
    panels.setDisplayMode(displayBeforeFalseColour === MODE_FALSE_COLOUR_LUMINANCE ? 0 : displayBeforeFalseColour);
  }
  showFalseColour();
  return on;
}
function showFalseColour() {
  document.getElementById('false-colour-toggle').setAttribute('aria-pressed', String(sharedUniforms.mode.value === MODE_FALSE_COLOUR_LUMINANCE));
}
document.getElementById('false-colour-toggle').addEventListener('click', () => toggleFalseColour());
document.getElementById('display-mode').addEventListener('change', () => {
  if (sharedUniforms.mode.value === MODE_FALSE_COLOUR_LUMINANCE) rescaleLuminance();
  showFalseColour();
});
let rescaleTimer = null;
// A library row dragged into the view, with its ghost (dragdrop.js).
const libraryDrop = new LibraryDrop({ camera, dom: renderer.domElement, scene, world, constructeur, models, hint: (text) => statusHint(text) });
// Esc ends the drag before anything else takes the key (the search box may have the focus).
window.addEventListener(
  'keydown',
  (e) => {
    if (e.key === 'Escape' && libraryDrop.cancel()) {
      e.preventDefault();
      e.stopImmediatePropagation();
    }
  },
  { capture: true },
);
const placementFields = new PlacementFields({ form: document.getElementById('object-place'), constructeur, toast });
document.getElementById('snap').addEventListener('change', (e) => drag.setSnap(e.target.value));
const figuresForm = new FiguresForm({ form: document.getElementById('object-figures'), session, toast });
const commandLine = new CommandLine({
  box: document.getElementById('command-bar'),
  context: () => ({
    objects: [...session.objects.keys()],
    components: library.components.map((c) => c.id),
    anchors: (name) => anchorsOf(name),
  }),
  run: (command) => runCommand(command),
});

/**
 * The anchor names of `name` when it is a component instance (it, or its only child, carries
 * `component`: the instance's group holds the model), else null.
 */
function anchorsOf(name) {
  const id = componentOf(session.objects, name);
  const entry = id ? library.component(id) : null;
  return entry && Array.isArray(entry.anchors) ? entry.anchors.map((a) => a.name) : null;
}

/**
 * Sends an order a server may not know (set-joint, attach): its refusal as malformed comes
 * without the order's id, so the first such error while it is pending rejects it too.
 */
function orderOrMalformed(order) {
  return new Promise((resolve, reject) => {
    const onError = (msg) => {
      if (msg.id != null) return;
      session.off('error', onError);
      reject(new OrderError(msg.code, msg.reason));
    };
    session.on('error', onError);
    session.order(order).then(
      (r) => {
        session.off('error', onError);
        resolve(r);
      },
      (e) => {
        session.off('error', onError);
        reject(e);
      },
    );
  });
}

/** Runs a parsed command line (commandline.js): an order, or a placement or move to resolve. */
async function runCommand(command) {
  if (command.order) {
    const o = command.order;
    if (o.type === 'undo' || o.type === 'redo') return undoRedo(o.type);
    try {
      return await (o.type === 'set-joint' || o.type === 'attach' ? orderOrMalformed(o) : session.order(o));
    } catch (e) {
      toast(`${o.type} refused: ${e.reason || e.message}`);
      throw e;
    }
  }
  switch (command.action) {
    case 'place':
      if (!library.components.length) await library.load();
      return constructeur.placeOn(command.component, command.on, command.x, command.z, command.y);
    case 'move-by':
      return constructeur.moveBy(command.object, command.delta);
    case 'move-to':
      return constructeur.moveTo(command.object, command.to);
    case 'rotate':
      return constructeur.rotateBy(command.object, command.degrees);
    case 'duplicate':
      return constructeur.duplicate(command.object, command.delta);
    default:
      throw new OrderError('invalid', `unknown command ${JSON.stringify(command)}`);
  }
}

const outliner = new Outliner({
  session,
  box: document.getElementById('outliner-panel'),
  onSelect: (name) => selection.select(name),
  view: viewState,
  onView: () => {
    applyViewState();
    // What may no longer be picked is no longer selected.
    if (selection.selected && !pickable(selection.selected)) selection.select(null);
  },
});

/** Opens (true), closes (false) or toggles the outliner; the history and the library panels take its place. */
function toggleOutliner(open) {
  outliner.toggle(open);
  document.getElementById('outliner-toggle').setAttribute('aria-pressed', String(outliner.open));
  if (outliner.open) {
    toggleHistory(false);
    if (library.open) toggleLibrary(false);
    document.getElementById('outliner-panel').style.top = `${Math.round(document.getElementById('toolbar').getBoundingClientRect().bottom) + 8}px`;
  }
}
document.getElementById('outliner-toggle').addEventListener('click', () => toggleOutliner());
document.getElementById('outliner-panel').querySelector('.close').addEventListener('click', () => toggleOutliner(false));

function toggleLibrary(open) {
  const done = library.toggle(open);
  document.getElementById('library-toggle').setAttribute('aria-pressed', String(library.open));
  if (library.open) {
    toggleHistory(false);
    if (outliner.open) toggleOutliner(false);
    document.getElementById('library-panel').style.top = `${Math.round(document.getElementById('toolbar').getBoundingClientRect().bottom) + 8}px`;
  }
  return done;
}
document.getElementById('library-toggle').addEventListener('click', () => toggleLibrary());
document.getElementById('library-panel').querySelector('.close').addEventListener('click', () => toggleLibrary(false));

const rulesPane = new RulesPane({ box: document.getElementById('rules-pane'), base: project.base, role: () => session.role, toast });
const expertPanel = new ExpertPanel({
  scene,
  world,
  box: document.getElementById('expert-panel'),
  focus: (names) => focusObjects(names),
  onRules: () => (rulesPane.isOpen ? rulesPane.close() : rulesPane.open()),
});
expertPanel.render();

/** Selects the first of `names` and frames them all (a click on an Expert finding). */
function focusObjects(names) {
  const known = names.filter((n) => world.nodes.has(n));
  if (!known.length) return;
  selection.select(known[0]);
  const box = new THREE.Box3();
  for (const n of known) box.union(world.boundsOf(n));
  if (box.isEmpty()) return;
  const { position, target } = focusView(box.min.toArray(), box.max.toArray(), camera.position.toArray(), camera.fov);
  nav.lookAt(position, target);
}

// --- links to a prototype (R12): #object=NAME, #component=ID -------------------------------
/** The object panel's "link": the URL that opens this viewer on `name`, shown and copied on demand. */
function showObjectLink(name) {
  const box = document.getElementById('object-link');
  if (!name) {
    box.replaceChildren(document.createTextNode('–'));
    return;
  }
  const url = objectLink(location.origin, project.base, name);
  const button = document.createElement('button');
  button.type = 'button';
  button.className = 'link';
  button.textContent = 'link';
  button.title = 'Copy the link that opens the viewer on this object';
  const shown = document.createElement('input');
  shown.readOnly = true;
  shown.className = 'object-url';
  shown.value = url;
  shown.hidden = true;
  button.addEventListener('click', () => {
    shown.hidden = false;
    shown.select();
    const copied = navigator.clipboard?.writeText(url);
    if (copied) copied.then(() => toast(`link copied: ${url}`), () => toast(`copy the link: ${url}`));
    else toast(`copy the link: ${url}`);
  });
  box.replaceChildren(button, shown);
}

/**
 * Opens what the address's fragment names: `#object=NAME` selects NAME and frames it (as a
 * click on an Expert finding does), `#component=ID` opens the library panel on ID's page.
 * Resolves with what it did ({object} / {component}), or null.
 */
async function openLink(hash = location.hash) {
  const link = parseLink(hash);
  if (!link) return null;
  if (link.object) {
    if (!world.nodes.has(link.object)) {
      toast(`no object '${link.object}' in this project`);
      return null;
    }
    focusObjects([link.object]);
    return link;
  }
  await toggleLibrary(true);
  if (!library.component(link.component)) {
    toast(`no component '${link.component}' in the library`);
    return null;
  }
  library.showDocs(link.component);
  return link;
}
window.addEventListener('hashchange', () => {
  if (provis.ready) openLink().then((l) => (provis.linked = l), () => {});
});

/**
 * The live image's timeline (viewer/test/bench-live.mjs), epoch milliseconds
 * (`performance.timeOrigin + performance.now()`, comparable between pages of one machine):
 * `events`, the `texture` events received; `lighting`, the lighting statuses; `shown`, the
 * frames that first drew a texture version (after its upload); `uploads`, the frames that
 * uploaded texels (how many, and the milliseconds `Textures.flush` took); `textures`, the
 * texture table's figures (bytes fetched, deltas, texels uploaded). The last 4000 of each.
 */
const live = { events: [], lighting: [], shown: [], uploads: [], textures: textures.stats, drawn: [] };
function liveLog(list, entry) {
  list.push({ ...entry, at: performance.timeOrigin + performance.now() });
  if (list.length > 4000) list.splice(0, list.length - 4000);
}

/** The test hook (viewer/test/e2e.mjs) and a console handle. */
const provis = {
  live,
  ready: false,
  session,
  world,
  frames: 0,
  lastChat: null,
  get lighting() {
    return panels.lighting;
  },
  errors: panels.errors,
  textureVersions: {},
  get state() {
    return {
      user: session.user,
      role: session.role,
      revision: session.revision,
      sceneRevision: session.sceneRevision,
      geometryRevision: world.sceneRevision,
      connected: session.connected,
      selected: selection.selected,
      users: [...session.users.values()].map((a) => ({ id: a.id, name: a.name, role: a.role, colour: a.colour })),
      leases: [...session.leases.values()],
      textures: Object.fromEntries(textures.latest),
      meshes: world.meshes.size,
      mismatches: world.mismatches,
      gaps: session.gaps,
      hidden: session.hiddenEvents,
    };
  },
  /** Moves an object's translation (parent frame, metres) through the drag path. */
  moveObject: (name, position, rotation) => drag.moveObject(name, position, rotation),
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
  screenRect: (name) => screenRect(world.boundsOf(name), camera, window.innerWidth, window.innerHeight),
  /** The CSS-pixel position of a world point. */
  project: (p) => {
    camera.updateMatrixWorld(); // a pose just set (setCamera) counts
    const v = new THREE.Vector3().fromArray(p).project(camera);
    return [((v.x + 1) / 2) * window.innerWidth, ((1 - v.y) / 2) * window.innerHeight];
  },
  setCamera: (position, target) => nav.lookAt(position, target),
  setExposure: (ev) => panels.setExposure(ev),
  setDisplayMode: (m) => panels.setDisplayMode(m),
  sendChat: (text) => session.order({ type: 'chat', text }),
  /** The undo and redo orders (the buttons' and keys' path): resolve with the revision, reject with the OrderError (toasted). */
  undo: () => undoRedo('undo'),
  redo: () => undoRedo('redo'),
  /** Opens (true), closes (false) or toggles the history panel; resolves once it loaded. */
  showHistory: (open) => toggleHistory(open),
  /** The history panel: open, state ('ok', 'none', 'error'…), message, the rows shown, loads done. */
  get history() {
    return { open: historyPanel.open, state: historyPanel.state, message: historyPanel.message, rows: historyPanel.rows.slice(), loads: historyPanel.loads };
  },
  /** This page's project: base path, name, the listing's state ('ok', 'none', 'error') and entries, whether the switcher shows. */
  get projectInfo() {
    return { base: project.base, name: project.name, state: project.state, entries: project.entries.slice(), switcher: !document.getElementById('project-switcher').hidden };
  },
  /** The reconnection: state, attempts since the drop, drops and reconnections so far, whether the last welcome resumed, the status bar's word, and the revision of this connection's own `joined`. */
  get reconnect() {
    return {
      state: reconnector.state,
      attempt: reconnector.attempt,
      drops: reconnector.drops,
      reconnects: reconnector.reconnects,
      resumed: session.resumed,
      label: panels.connection(),
      joinedRevision: ownJoinRevision,
      epoch: session.epoch,
    };
  },
  select: (name) => selection.select(name),
  /** The Expert panel: the report's scene revision, its rows (expert.js expertRows), the outlined objects (name → severity), reports received. */
  get expert() {
    return {
      sceneRevision: expertPanel.latest ? expertPanel.latest.scene_revision : null,
      rows: expertPanel.rows.map((r) => ({ ...r, findings: r.findings.map((f) => ({ ...f })) })),
      outlined: Object.fromEntries(expertPanel.outlined),
      received: expertPanel.received,
    };
  },
  /** The selected object's protection section: its rows (action, text, source own/inherited/none, from, allowed, why, reason), whether the editor is open. */
  get protection() {
    return { object: protection.name, rows: protection.rows.map((r) => ({ ...r })), editing: protection.editing, profiles: Object.fromEntries(session.profiles) };
  },
  /** Sets (a profile) or clears (null) an object's protection profile, the editor's path: resolves with the revision, rejects with the OrderError (toasted). */
  protect: (name, profile) => protection.protect(profile, name),
  /** Opens (true), closes (false) or toggles the library panel; resolves once it loaded. */
  showLibrary: (open) => toggleLibrary(open),
  /** The library panel: open, state ('ok', 'error'…), the rows shown, the component whose documentation shows, whether this user may place, and why not; the components listed; what the last upload said. */
  get library() {
    return {
      open: library.open,
      state: library.state,
      rows: library.rows.map((r) => ({ ...r, thumb: document.querySelector(`#library-panel tr[data-component="${CSS.escape(r.id)}"] td.thumb img`)?.getAttribute('src') ?? null })),
      docsOf: library.docsOf,
      canPlace: !!document.getElementById('library-panel').querySelector('button.place'),
      why: document.getElementById('library-panel').querySelector('.library-why').textContent,
      components: library.components.map((c) => ({ id: c.id, name: c.name })),
      uploadMessage: library.uploadMessage,
    };
  },
  /** The placement: the component armed for the next click (or null), and the last placement ({component, parent, at, yaw, transform, revision} or {refused}). */
  get placement() {
    return { armed: constructeur.armed, last: constructeur.last };
  },
  /** The mechanism drive under way ({name, kind, value, limit, refused…}) or null; the last one's outcome; the set-joint orders of drives accepted so far; the status line. */
  get mechanism() {
    const s = mechanism.state;
    return { active: s ? { name: s.name, kind: s.kind, value: s.value, limit: s.limit, refused: s.refused, grab: s.grab, axis: s.axis } : null, last: mechanism.last ? { ...mechanism.last } : null, accepted: mechanism.mover.accepted, hint: placeHint.hidden ? null : placeHint.textContent };
  },
  /** The library row's drag into the view: under way ({id, started, over, at, yaw, refused, surface}) or null, the ghost (visible, colour), the last drop. */
  get libraryDrop() {
    const s = libraryDrop.state;
    const j = s?.judged;
    return {
      active: s ? { id: s.id, started: s.started, over: s.over, at: j?.at ?? null, yaw: j?.yaw ?? null, refused: j?.refused ?? null, surface: j?.surface ?? null } : null,
      ghost: { visible: libraryDrop.ghost.visible, colour: libraryDrop.material.color.getHex(), position: libraryDrop.ghost.position.toArray() },
      last: libraryDrop.last ? { id: libraryDrop.last.id, at: libraryDrop.last.at ?? null, cancelled: !!libraryDrop.last.cancelled } : null,
    };
  },
  /** The object whose mesh is under CSS pixel [x, y] of the view (the first hit), or null. */
  pickAt: ([x, y]) => {
    camera.updateMatrixWorld();
    const ray = new THREE.Raycaster();
    ray.setFromCamera(new THREE.Vector2((x / window.innerWidth) * 2 - 1, -(y / window.innerHeight) * 2 + 1), camera);
    const hit = ray.intersectObjects(world.pickMeshes(), false)[0];
    return hit ? hit.object.userData.object : null;
  },
  /** Opens (true), closes (false) or toggles the outliner. */
  showOutliner: (open) => toggleOutliner(open),
  /** Turns the Lux tool on (true), off (false, its labels cleared) or over; returns whether it is on. */
  toggleLux: (on) => luxTool.toggle(on),
  /** The Lux tool: whether it is on, and its markers (point, normal, object, text, shown, at: CSS pixels, pending, asked, error, answer). */
  get lux() {
    return luxTool.state;
  },
  /** Turns the calculation grids on (true), off (false) or over; resolves with whether they are on, once their answer is drawn. */
  toggleGrids: async (on) => {
    const active = gridsView.toggle(on);
    if (gridsView.pending) await gridsView.pending;
    return active;
  },
  /** The calculation grids: whether on, the answer's scene revision, per surface its cells, triangles, isoline segments, scale and panel rows. */
  get grids() {
    return gridsView.state;
  },
  /** Asks the server for the calculation surfaces of the project's rules (the Grids' path): the `surfaces` answer. */
  surfaces: () => session.surfaces(),
  /** Turns the luminance false colour (cd/m²) on (true), off (false) or over; returns whether it is on. */
  toggleFalseColour: (on) => toggleFalseColour(on),
  /** The display: its mode (0 luminance, 1 lux in false colour, 2 cd/m² in false colour) and the luminance scale's top. */
  get display() {
    const legend = document.getElementById('legend');
    return { mode: sharedUniforms.mode.value, lumMax: sharedUniforms.lumMax.value, legend: legend.hidden ? null : legend.textContent };
  },
  /** Asks the server for the lighting at a point facing a normal (the tool's path without a label): the `illuminance` answer. */
  illuminance: (point, normal) => session.illuminance(point, normal),
  /** The gizmo drag's anchor snap in force ({anchor, object, to, kind, distance, offset}) or null, and the attach offered after the release (its order) or null. */
  get snap() {
    return { snapped: drag.snapped ? { ...drag.snapped } : null, offer: attachOffer ? { ...attachOffer } : null };
  },
  /** What this view hides and locks (names), and whether an object's meshes are drawn and pickable. */
  get view() {
    return { hidden: [...viewState.hidden], locked: [...viewState.locked] };
  },
  /** Whether `name`'s meshes (those of its subtree) are drawn: [drawn, not drawn] counts. */
  meshesShown: (name) => {
    const out = [0, 0];
    world.nodes.get(name)?.pivot.traverse((o) => {
      if (o.isMesh) out[o.visible ? 0 : 1]++;
    });
    return out;
  },
  pickable: (name) => pickable(name),
  /** The outliner: open, the search, the rows drawn (name, depth, cls, children, open, match, selected, hidden, locked) and how many more there are. */
  get outliner() {
    return { open: outliner.open, query: outliner.query, rows: outliner.rows.map((r) => ({ ...r })), more: outliner.more };
  },
  /** Runs a command line (the bar's Enter): resolves with {line, ok, message}. */
  command: (line) => commandLine.submit(line),
  /** The command line: whether it is open, its hint, the lines run. */
  get commandLine() {
    return { open: commandLine.open, hint: commandLine.hint.textContent, log: commandLine.log.map((e) => ({ ...e })) };
  },
  /** Resolves after the next rendered frame. */
  frame: () => new Promise((resolve) => frameWaiters.push(resolve)),
  avatarPosition: (id) => avatars.positionOf(id),
  /** One's own camera pose {position, orientation}, navigation mode, and whether a drag suspends the navigation. */
  get camera() {
    return { position: camera.position.toArray(), orientation: camera.quaternion.toArray(), mode: nav.mode, suspended: !!nav.suspended };
  },
  /** The gizmo: the object it is on, the handle under the pointer, whether it drags, and the object whose move is under way (its orders). */
  get gizmo() {
    const gizmo = drag.gizmo;
    return { object: gizmo.object ? gizmo.object.name : null, axis: gizmo.axis, dragging: gizmo.dragging, mode: gizmo.mode, size: gizmo.size, moving: drag.active };
  },
};
window.provis = provis;
const frameWaiters = [];
let ownJoinRevision = null;

// --- the scene's geometry ----------------------------------------------------------------
async function loadScene() {
  const response = await fetch(project.url('api/scene'), { cache: 'no-store' });
  if (!response.ok) throw new Error(`${project.url('api/scene')}: HTTP ${response.status}`);
  const payload = await response.json();
  world.setGeometry(payload);
  applyViewState();
  textures.applyAll(world.materials.keys());
  drag.refreshTints(); // on the new meshes
  selection.refresh();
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

async function loadLighting() {
  const r = await fetch(project.url('api/lighting'), { cache: 'no-store' });
  if (r.ok) {
    const status = await r.json();
    if (status && !panels.lighting) panels.setLighting(status);
  }
}

// --- the session's events ----------------------------------------------------------------
let welcomedBefore = false;
session.on('welcome', (msg) => {
  // Every connection is a new avatar, at the server's default pose: send ours again.
  lastPose = null;
  outliner.scheduleRender();
  if (session.resumed) {
    // The state stays; the missed events follow as usual.
    avatars.sync(session.users, session.user);
    panels.showUsers();
    panels.showStatus();
    return;
  }
  const again = welcomedBefore;
  welcomedBefore = true;
  vrmlInfo = readScene(session.vrml || '');
  world.shapeMaterials = vrmlInfo.materials;
  // A snapshot after a drop replaces the state: objects removed meanwhile go, the rest take
  // the snapshot's transforms, and the geometry is loaded again.
  if (again) {
    world.remove([...world.nodes.keys()].filter((n) => !session.objects.has(n)));
    drag.forgetGone();
  }
  world.buildNodes([...session.objects.values()], vrmlInfo.transforms);
  avatars.sync(session.users, session.user);
  const me = session.users.get(session.user);
  if (me) panels.showSignOut(!!me.account); // a server with accounts names them
  if (again) textures.resync(msg.snapshot.textures);
  else for (const [name, version] of Object.entries(msg.snapshot.textures)) textures.announce(name, version);
  panels.showUsers();
  panels.showChat();
  provis.lastChat = session.chat.length ? session.chat[session.chat.length - 1] : null;
  if (again) {
    reloadScene(); // the server sends its lighting status right after welcome
    drag.refreshTints();
    if (selection.selected && !world.nodes.has(selection.selected)) selection.select(null);
    else selection.refresh();
    historyPanel.scheduleRefresh();
  }
  panels.showStatus();
});

session.on('applied', (b) => {
  let refetch = false;
  let removed = false;
  // In the batch's order: a restore removes objects and adds them back under the same names.
  for (const m of b.batch) {
    const kind = Object.keys(m)[0];
    const body = m[kind];
    if (kind === 'SetTransform') {
      const mine = b.by === session.user && drag.active === body.object;
      if (!mine) world.setTransform(body.object, body.transform);
    } else if (kind === 'Remove') {
      world.remove([body.object]);
      removed = true;
    } else if (kind === 'AddSubtree') {
      // Nodes with their own transforms, so that the meshes of the scene loaded next are
      // brought into the right frames (and a later move of them moves them right).
      const added = fragmentObjects(body.parent, body.subtree);
      for (const o of added) {
        world.ensureNode(o.name, o.parent, session.objects.get(o.name)?.class, o.transform);
        world.attach(o.name, o.parent); // parents come first
      }
      world.root.updateMatrixWorld(true);
      refetch = true;
    } else if (kind === 'Reparent') {
      // attach / detach: the node moves under its new parent with its new local transform
      // (its world pose is what the server computed), no reload.
      world.attach(body.object, body.parent);
      world.setTransform(body.object, body.transform);
      world.root.updateMatrixWorld(true);
    } else if (kind !== 'SetLight' && kind !== 'SetJoint' && kind !== 'SetComponent') {
      // (A SetJoint is data: the motion comes as the SetTransform beside it; a
      // SetComponent is figures, kept in session.objects.)
      refetch = true;
    }
  }
  const c = b.changes || {};
  // What went (removed, or hidden from this user by a `see` rule: verb `protect`) is no
  // longer selected, and a drag of it ends there, its orders with it.
  if (selection.selected && !world.nodes.has(selection.selected)) selection.select(null);
  if (removed) {
    const ended = drag.forgetGone();
    if (ended) toast(`${ended} ${b.verb === 'protect' ? 'is no longer shown to you' : 'was removed'}: your move of it ended`);
    drag.refreshTints(); // its leases went with it (session.js)
  }
  if (refetch || (c.added && c.added.length) || (c.materials && c.materials.length)) reloadScene();
  else if (world.sceneRevision >= 0) world.sceneRevision = b.scene_revision; // moved in place
  applyViewState(); // a node re-parented may come under (or out of) a hidden one
  selection.refresh();
  panels.showStatus();
  historyPanel.scheduleRefresh();
  outliner.scheduleRender();
});

session.on('texture', (b) => {
  liveLog(live.events, { name: b.name, version: b.version, sceneRevision: b.scene_revision });
  textures.announce(b.name, b.version);
});
session.on('lighting', (msg) => liveLog(live.lighting, { state: msg.status.state, sceneRevision: msg.status.scene_revision }));
// `hidden`: something this user may not see happened; nothing to show (the status bar's
// revision moves, by the 'event' listener below).
textures.onChange = (name, version) => {
  live.drawn.push({ name, version });
  provis.textureVersions = textures.versions();
  panels.showStatus();
  // New lighting: the luminance scale follows (at most twice a second).
  if (sharedUniforms.mode.value === MODE_FALSE_COLOUR_LUMINANCE && !rescaleTimer) {
    rescaleTimer = setTimeout(() => {
      rescaleTimer = null;
      rescaleLuminance();
    }, 500);
  }
};

session.on('joined', (b, event) => {
  if (b.avatar.id === session.user) {
    ownJoinRevision = event.revision;
    panels.showSignOut(!!b.avatar.account);
  }
  avatars.sync(session.users, session.user);
  panels.showUsers();
});
session.on('left', () => {
  avatars.sync(session.users, session.user);
  panels.showUsers();
});
session.on('camera', (b) => avatars.setPose(b.user, b.pose));
session.on('protected', () => selection.refresh());
session.on('role-changed', () => {
  panels.showUsers();
  selection.refresh();
  historyPanel.render();
  if (library.open) library.render();
});
session.on('chat', (b) => {
  provis.lastChat = b.line;
  panels.showChat();
});
for (const kind of ['lease-acquired', 'lease-released']) {
  session.on(kind, () => {
    drag.refreshTints();
    selection.refresh();
  });
}
session.on('lighting', (msg) => panels.setLighting(msg.status));
session.on('expert', (msg) => expertPanel.setReport(msg));
session.on('event', () => panels.showStatus());
session.on('close', (ev, { welcomed, drop }) => {
  panels.showStatus();
  // A failed attempt: the reconnector (or start) says why.
  if (!welcomed) return;
  if (drop) {
    reconnector.dropped();
  } else if (session.kicked) {
    panels.showNotice('An admin removed you from this session: you can join again once the server restarts.');
  } else if (!session.leaving) {
    toast('disconnected from the session');
  }
});

// --- reconnection --------------------------------------------------------------------------
let countdown = null;
function reconnectChanged(state) {
  // The status bar counts the seconds down while waiting.
  if (state === 'waiting' && !countdown) countdown = setInterval(() => panels.showStatus(), 250);
  if (state !== 'waiting' && countdown) {
    clearInterval(countdown);
    countdown = null;
  }
  if (state === 'reconnected') {
    panels.hideReconnect();
    setTimeout(() => panels.showStatus(), 3100); // "reconnected" becomes "connected"
  } else if (state === 'gave-up') {
    toast('cannot reach the session: reconnect when the server is back');
    panels.offerReconnect(() => reconnector.restart());
  } else if (state === 'refused') {
    refused(reconnector.lastError);
  }
  panels.showStatus();
}

/** The viewer cannot join (`hello` refused, or no connection at the start): says why, for good. */
function refused(e) {
  const text = refusalMessage(e);
  panels.showNotice(text); // it stays: no toast
  panels.errors.push(text);
  provis.failed = joinFailure = text;
  panels.showStatus();
}

// --- undo, redo, history -------------------------------------------------------------------
/** Sends `undo` or `redo`; a refusal ("nothing to undo", a lease in the way) is toasted. */
function undoRedo(type) {
  return session.order({ type }).catch((e) => {
    toast(`${type} refused: ${e.reason || e.message}`);
    throw e;
  });
}

function toggleHistory(open) {
  const done = historyPanel.toggle(open);
  panels.showHistoryOpen(historyPanel.open);
  // They take the same place.
  if (historyPanel.open && library.open) toggleLibrary(false);
  if (historyPanel.open && outliner.open) toggleOutliner(false);
  return done;
}

// --- keys --------------------------------------------------------------------------------
window.addEventListener('keydown', (e) => {
  const action = undoKeyAction(e, { mac: isMac, typing: isTyping(e) });
  if (action) {
    e.preventDefault();
    // Not in the middle of a drag: the undo would race the drag's own moves.
    if (!drag.gizmo.dragging) undoRedo(action).catch(() => {});
    return;
  }
  // Ctrl+D (⌘D): duplicate the selected object beside it.
  if (e.code === 'KeyD' && (isMac ? e.metaKey : e.ctrlKey) && !e.altKey && !e.shiftKey && !isTyping(e)) {
    e.preventDefault();
    if (selection.selected && !drag.gizmo.dragging) constructeur.duplicate(selection.selected).catch(() => {});
    return;
  }
  if (isTyping(e) || e.ctrlKey || e.metaKey || e.altKey) return;
  if (e.code === 'KeyT' || e.code === 'KeyR') {
    const mode = e.code === 'KeyT' ? 'translate' : 'rotate';
    drag.setMode(mode);
    panels.showGizmoMode(mode);
  } else if (e.key === '/') {
    e.preventDefault();
    commandLine.show();
  } else if (e.code === 'KeyL') {
    luxTool.toggle();
  } else if (e.code === 'KeyG') {
    gridsView.toggle();
  } else if (e.code === 'KeyF') {
    toggleFalseColour();
  } else if (e.code === 'Escape') {
    if (constructeur.armed) constructeur.cancel();
    else if (luxTool.active || luxTool.markers.length) luxTool.toggle(false);
    else selection.select(null);
  }
});

// --- own camera pose, ≤ 10 Hz ------------------------------------------------------------
let lastPose = null;
let lastPoseAt = 0;
let placed = false; // no pose before the start is placed (beside the others' avatars)
function sendPose(now) {
  if (!placed || !session.connected || session.user == null || now - lastPoseAt < POSE_INTERVAL_MS) return;
  const p = camera.position;
  const q = camera.quaternion;
  const pose = { position: [p.x, p.y, p.z], orientation: [q.x, q.y, q.z, q.w] };
  if (lastPose && pose.position.every((v, i) => Math.abs(v - lastPose.position[i]) < 1e-3) && pose.orientation.every((v, i) => Math.abs(v - lastPose.orientation[i]) < 1e-4)) return;
  lastPose = pose;
  lastPoseAt = now;
  session.order({ type: 'camera', pose }).catch((e) => console.warn('provis: camera pose refused', e));
}

// --- start -------------------------------------------------------------------------------
/** The first Viewpoint, or a view framed from the scene's bounds (world.js frameBounds). */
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
  const { position, target } = frameBounds(box.min.toArray(), box.max.toArray());
  nav.lookAt(position, target);
}

/** Moves the start beside, not inside, the others' avatars (avatars.js clearStart). */
function placeBesideOthers() {
  const others = [...session.users.values()].filter((a) => a.id !== session.user && a.camera).map((a) => a.camera);
  const p = clearStart(camera.position.toArray(), others);
  if (p.every((v, i) => v === camera.position.getComponent(i))) return;
  camera.position.fromArray(p);
  nav.setMode(nav.mode); // the orbit's target follows
}

let lastTime = performance.now();
function animate(now) {
  requestAnimationFrame(animate);
  const dt = Math.min((now - lastTime) / 1000, 0.1);
  lastTime = now;
  nav.update(dt);
  sendPose(now);
  drag.fitGizmo(window.innerWidth, window.innerHeight);
  luxTool.update(window.innerWidth, window.innerHeight);
  gridsView.update(window.innerWidth, window.innerHeight);
  if (expertPanel.hasFindings()) expertPanel.refreshOutlines(); // objects move, meshes load
  const flushStart = performance.now();
  const uploaded = textures.flush(); // the texture uploads waiting, a budget of texels a frame
  const renderStart = performance.now();
  renderer.render(scene, camera);
  if (uploaded) liveLog(live.uploads, { texels: uploaded, ms: renderStart - flushStart, renderMs: performance.now() - renderStart });
  provis.frames++;
  // The live image's timeline: the versions uploaded since the last frame are shown now.
  for (const d of live.drawn.splice(0)) liveLog(live.shown, d);
  while (frameWaiters.length) frameWaiters.shift()();
}

async function start() {
  panels.showProject(project);
  // The switcher, beside the join (a server in memory answers 404: no switcher).
  project.load().then(() => panels.showProject(project));
  panels.setExposure(params.get('ev') ?? 0);
  panels.setDisplayMode(params.get('display') ?? 0);
  panels.showStatus();
  requestAnimationFrame(animate);
  try {
    await session.connect();
    library.load(); // for the command line's ids and completion, beside the scene
    await loadScene();
    placeCamera();
    placeBesideOthers();
    placed = true;
    await loadLighting();
    provis.linked = await openLink().catch(() => null);
    provis.ready = true;
  } catch (e) {
    refused(e);
  }
  panels.showStatus();
}
start();
