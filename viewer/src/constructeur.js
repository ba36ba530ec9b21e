// The Constructeur: high-level commands turned into session orders. A component chosen in the
// library panel is placed ON the surface under the next click in the view (a floor, a desk
// top): the surface must face up, the instance's origin (its footprint centre, +Y up) goes at
// the hit point, turned to the camera's yaw snapped to 15°, under the parent the hit decides,
// and never where its footprint would cut a wall or another piece of furniture; a door set
// or a window (an anchor `wall`) is set in the wall clicked, facing the clicker. The command line's place, move and rotate
// come here too (resolved against the 3D view into `add-component` and `move` orders). The
// pure parts (the surface test, the snapping, the parent rule, the transform in the parent's
// frame, the wall test) are exported for the unit tests.
import * as THREE from 'three';
import { bindForm } from './form.js';
import { OrderError } from './session.js';

/** A surface one may stand a component on: its normal within 45° of +Y (n·Y > 0.7). */
export const STAND_MIN_NY = 0.7;
/**
 * How component `entry` (of `/api/library`) is mounted: 'ceiling' when it has an anchor named
 * `ceiling` (its origin is its back on the ceiling, library/README.md), else 'floor' (its origin
 * is its footprint's centre on what carries it).
 */
export function mountOf(entry) {
  const anchors = entry && Array.isArray(entry.anchors) ? entry.anchors : [];
  if (anchors.some((a) => a && a.name === 'ceiling')) return 'ceiling';
  if (anchors.some((a) => a && a.name === 'wall')) return 'wall';
  return 'floor';
}

/** A wall to set a component in: its normal within 17° of horizontal (|n·Y| < 0.3). */
export const WALL_MAX_NY = 0.3;

/**
 * Where a wall-mounted component (a door set, a window: an anchor named `wall`, the frame's
 * centre in the wall's mid-plane, library/README.md) goes for a click at world `point` on a
 * wall face of world normal `n` whose box is `wallBox` ({min, max}): its `wall` anchor (local
 * `wallAnchor`, [x, y, z]) at the point pushed half the wall's thickness into the wall, the
 * component's +Z along the face's normal (towards the clicker), its yaw snapped to 15°; one
 * that stands (an anchor `base`: a door set) comes down to the wall's foot.
 * @returns {{at: number[], yaw: number}}
 */
export function wallPlacement(point, n, wallBox, wallAnchor = [0, 0, 0], stands = false) {
  const h = Math.hypot(n[0], n[2]) || 1;
  const nx = n[0] / h;
  const nz = n[2] / h;
  const yaw = snapDegrees(THREE.MathUtils.radToDeg(Math.atan2(nx, nz)));
  // The wall's thickness across its face: its box's extent along the normal.
  const thickness = Math.abs(nx) * (wallBox.max[0] - wallBox.min[0]) + Math.abs(nz) * (wallBox.max[2] - wallBox.min[2]);
  const mid = [point[0] - (nx * thickness) / 2, point[1], point[2] - (nz * thickness) / 2];
  // The anchor's offset turned by the yaw, taken off so that the anchor lands on `mid`.
  const a = THREE.MathUtils.degToRad(yaw);
  const ox = wallAnchor[0] * Math.cos(a) + wallAnchor[2] * Math.sin(a);
  const oz = -wallAnchor[0] * Math.sin(a) + wallAnchor[2] * Math.cos(a);
  const y = stands ? wallBox.min[1] : mid[1] - wallAnchor[1];
  return { at: clean([mid[0] - ox, y, mid[2] - oz]), yaw };
}

/**
 * Whether a surface of world normal `n` takes a component mounted `mount`: a floor-mounted one
 * stands on a surface facing up (isStandable), a ceiling-mounted one hangs from a surface
 * facing down within 45° (n·Y < −0.7).
 */
export function surfaceFits(n, mount) {
  if (mount === 'ceiling') return Array.isArray(n) && Number.isFinite(n[1]) && n[1] < -STAND_MIN_NY;
  if (mount === 'wall') return Array.isArray(n) && Number.isFinite(n[1]) && Math.abs(n[1]) < WALL_MAX_NY;
  return isStandable(n);
}

/** Rotations snap to this many degrees. */
export const SNAP_DEG = 15;
/** The footprint assumed for a component with no instance in the scene yet: 0.6 m × 0.6 m. */
export const DEFAULT_FOOTPRINT = [0.6, 0.6];
/** The height of the footprint box tested against walls, above the surface (m). */
export const FOOTPRINT_HEIGHT = 1.0;
/** A wall's box: thinner than this (m) across one horizontal axis… */
export const WALL_MAX_THICKNESS = 0.1;
/** …and at least this high (m). */
export const WALL_MIN_HEIGHT = 1.0;

/** Whether a surface of world normal `n` ([x, y, z], unit) faces up enough to stand on. */
export function isStandable(n) {
  return Array.isArray(n) && Number.isFinite(n[1]) && n[1] > STAND_MIN_NY;
}

/** `deg` snapped to the nearest multiple of `step` degrees, in (−180, 180]. */
export function snapDegrees(deg, step = SNAP_DEG) {
  let s = Math.round(deg / step) * step;
  s = ((s % 360) + 360) % 360;
  if (s > 180) s -= 360;
  return s === 0 ? 0 : s; // no −0
}

/**
 * The yaw (degrees about +Y) of a camera looking along `forward` ([x, y, z]): 0 when it looks
 * along −Z, 90 when along −X. A component turned by it shows the camera its +Z side.
 */
export function cameraYaw(forward) {
  if (Math.hypot(forward[0], forward[2]) < 1e-9) return 0; // looking straight down or up
  const deg = THREE.MathUtils.radToDeg(Math.atan2(-forward[0], -forward[2]));
  return deg === 0 ? 0 : deg; // no −0
}

/**
 * The parent of a component placed on a surface of object `hit`: `ancestry` is the names from
 * the hit's object up to the root, the hit first. The parent is the outermost object under the
 * root holding the surface (a desk for its top: the instance then moves with the desk) — unless
 * that object is structure (a room, its floor: an instance under the room would become
 * structure, movable by designers only, and its lease would cover the room) or is the surface's
 * own shape: then the root.
 * @param {string[]} ancestry
 * @param {(name: string) => string | undefined} classOf an object's class
 * @param {(name: string) => boolean} isShape whether an object is a shape (a geometry object)
 */
export function placementParent(ancestry, classOf, isShape) {
  if (!ancestry.length) return null;
  const root = ancestry[ancestry.length - 1];
  if (ancestry.length < 2) return root;
  const top = ancestry[ancestry.length - 2];
  if (classOf(top) === 'structure' || isShape(top)) return root;
  return top;
}

/**
 * The transform (docs/protocol.md's decomposition) that puts an instance's origin at world
 * point `at`, turned `yawDeg` about +Y, under a parent whose frame (the `inner` node's world
 * matrix, column-major 16 numbers) is `parentWorld`: local = parentWorld⁻¹ · T(at) · R_Y(yaw).
 */
export function placementTransform(at, yawDeg, parentWorld) {
  const world = new THREE.Matrix4().compose(new THREE.Vector3().fromArray(at), new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(0, 1, 0), THREE.MathUtils.degToRad(yawDeg)), new THREE.Vector3(1, 1, 1));
  return localTransform(world, parentWorld);
}

/** The protocol transform of world matrix `world` (a Matrix4) under `parentWorld` (16 numbers). */
function localTransform(world, parentWorld) {
  const local = new THREE.Matrix4().fromArray(parentWorld).invert().multiply(world);
  const t = new THREE.Vector3();
  const q = new THREE.Quaternion();
  const s = new THREE.Vector3();
  local.decompose(t, q, s);
  q.normalize();
  return { translation: clean(t.toArray()), rotation: clean(q.toArray()), scale: clean(s.toArray()), scale_orientation: [0, 0, 0, 1], center: [0, 0, 0] };
}

function clean(v) {
  return v.map((x) => (Math.abs(x) < 1e-12 ? 0 : x));
}

/**
 * A node's new local transform (`current`, the protocol's form) after its pivot moves to world
 * point `pivotTo` and turns by `turnDeg` about world +Y (about the pivot), under a parent of
 * world matrix `parentWorld` (16 numbers). The pivot is translation + centre (world.js).
 * @returns {{translation: number[], rotation: number[]}}
 */
export function movedTransform(current, pivotTo, turnDeg, parentWorld) {
  const parent = new THREE.Matrix4().fromArray(parentWorld);
  const inv = parent.clone().invert();
  const p = new THREE.Vector3().fromArray(pivotTo).applyMatrix4(inv);
  const translation = clean([p.x - current.center[0], p.y - current.center[1], p.z - current.center[2]]);
  let rotation = current.rotation.slice();
  if (turnDeg) {
    // R_local' = R_parent⁻¹ · R_Y(turn) · R_parent · R_local
    const pq = new THREE.Quaternion();
    parent.decompose(new THREE.Vector3(), pq, new THREE.Vector3());
    const turn = new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(0, 1, 0), THREE.MathUtils.degToRad(turnDeg));
    const q = pq.clone().invert().multiply(turn).multiply(pq).multiply(new THREE.Quaternion().fromArray(current.rotation));
    rotation = clean(q.normalize().toArray());
  }
  return { translation, rotation };
}

/**
 * The yaw (degrees about world +Y, in (−180, 180]) of a node whose world rotation is the
 * quaternion `q` ([x, y, z, w]): the heading of its +Z axis projected on the floor.
 */
export function yawOf(q) {
  const z = new THREE.Vector3(0, 0, 1).applyQuaternion(new THREE.Quaternion().fromArray(q));
  if (Math.hypot(z.x, z.z) < 1e-9) return 0;
  const deg = THREE.MathUtils.radToDeg(Math.atan2(z.x, z.z));
  if (deg <= -180 + 1e-9) return 180; // in (−180, 180]
  return Math.abs(deg) < 1e-9 ? 0 : deg;
}

/**
 * The world box ({min, max}: [x, y, z]) a component's footprint takes when placed at `at`:
 * `footprint` ([width, depth] m, turned by `yawDeg`) centred there, from just above the surface
 * (1 cm, so that the floor itself is no obstacle) to `height` above it — or, hung from a
 * ceiling (`below`), from 1 cm to `height` below it.
 */
export function footprintBox(at, footprint = DEFAULT_FOOTPRINT, yawDeg = 0, height = FOOTPRINT_HEIGHT, below = false) {
  const a = THREE.MathUtils.degToRad(yawDeg);
  const c = Math.abs(Math.cos(a));
  const s = Math.abs(Math.sin(a));
  const hx = (footprint[0] * c + footprint[1] * s) / 2;
  const hz = (footprint[0] * s + footprint[1] * c) / 2;
  const [y0, y1] = below ? [at[1] - height, at[1] - 0.01] : [at[1] + 0.01, at[1] + height];
  return { min: [at[0] - hx, y0, at[2] - hz], max: [at[0] + hx, y1, at[2] + hz] };
}

/** Whether the world box `b` ({min, max}) is a wall's: thin across X or Z, and tall. */
export function isWallBox(b) {
  const dx = b.max[0] - b.min[0];
  const dy = b.max[1] - b.min[1];
  const dz = b.max[2] - b.min[2];
  return dy >= WALL_MIN_HEIGHT && Math.min(dx, dz) <= WALL_MAX_THICKNESS;
}

/** Whether boxes `a` and `b` ({min, max}) overlap (touching is not overlapping). */
export function boxesOverlap(a, b) {
  for (let i = 0; i < 3; i++) if (a.max[i] <= b.min[i] || b.max[i] <= a.min[i]) return false;
  return true;
}

/** The first of `walls` ({name, box}) the footprint box `foot` cuts, or null. */
export function wallInTheWay(foot, walls) {
  return walls.find((w) => boxesOverlap(foot, w.box)) || null;
}

/**
 * The first of `things` ({name, box, under}: the meshes of the furniture and luminaires in the
 * scene, each with the name of the object it belongs to and the names above it) the footprint
 * box `foot` overlaps, leaving out those under an object of `carriers` (what the component is
 * placed on, up to the outermost object under the root), or null.
 */
export function thingInTheWay(foot, things, carriers = new Set()) {
  return things.find((t) => !(t.under || [t.name]).some((n) => carriers.has(n)) && boxesOverlap(foot, t.box)) || null;
}

function toBox(b3) {
  return { min: b3.min.toArray(), max: b3.max.toArray() };
}

/** Places components and moves objects for the library panel and the command line. */
export class Constructeur {
  /**
   * @param {object} o
   * @param {import('three').Camera} o.camera
   * @param {HTMLElement} o.dom the canvas
   * @param {import('./world.js').World} o.world
   * @param {import('./session.js').Session} o.session
   * @param {import('./drag.js').Drag} o.drag whose moves (acquire, move, release) are reused
   * @param {(text: string) => void} o.toast
   * @param {(id: string) => object | null} o.component the library's entry for a component id
   * @param {(armed: string | null) => void} [o.onArmed] a placement was armed (its component) or ended
   * @param {(id: string) => {min: number[], max: number[]} | null} [o.modelBounds] a component
   *   model's bounds in its own frame, when loaded (models.js)
   * @param {(name: string) => boolean} [o.pickable] whether a mesh's object may be a target
   *   (not hidden or locked in this view)
   */
  constructor({ camera, dom, world, session, drag, toast, component, onArmed = () => {}, modelBounds = () => null, pickable = () => true }) {
    this.modelBounds = modelBounds;
    this.pickable = pickable;
    this.camera = camera;
    this.dom = dom;
    this.world = world;
    this.session = session;
    this.drag = drag;
    this.toast = toast;
    this.component = component;
    this.onArmed = onArmed;
    /** The component the next click places, or null. */
    this.armed = null;
    /** The last placement: {component, parent, at, yaw, transform, revision} or {refused: reason}. */
    this.last = null;
    this.raycaster = new THREE.Raycaster();
  }

  /** Arms a placement of component `id`: the next click in the view places it (Esc cancels). */
  arm(id) {
    this.armed = id;
    this.dom.style.cursor = id ? 'crosshair' : '';
    this.onArmed(id);
  }

  /** Ends an armed placement without placing. */
  cancel() {
    if (this.armed) this.arm(null);
  }

  /**
   * A click at `ndc` (normalised device coordinates) while armed: places the component on the
   * surface under it. Returns whether it took the click (then selection ignores it).
   */
  click(ndc) {
    if (!this.armed) return false;
    const id = this.armed;
    this.raycaster.setFromCamera(new THREE.Vector2(ndc[0], ndc[1]), this.camera);
    const hits = this.raycaster.intersectObjects(this.targets(), false);
    if (!hits.length) {
      this.refuse('nothing under the pointer to stand on');
      return true;
    }
    this.placeOnHit(id, hits[0]).catch(() => {});
    return true;
  }

  /** The meshes a pointer may place on: drawn, and not locked in this view. */
  targets() {
    return this.world.pickMeshes(this.pickable);
  }

  /** The world normal of a ray hit. */
  hitNormal(hit) {
    const n = hit.face.normal.clone().applyNormalMatrix(new THREE.Matrix3().getNormalMatrix(hit.object.matrixWorld)).normalize();
    return n.toArray();
  }

  /**
   * The footprint [width, depth] of component `id`: its model's bounds (once loaded for a
   * preview or a thumbnail), else an instance's bounds in the scene, else the default.
   */
  footprintOf(id) {
    const model = this.modelBounds(id);
    if (model) return [model.max[0] - model.min[0], model.max[2] - model.min[2]];
    for (const o of this.session.objects.values()) {
      if (o.component !== id) continue;
      const b = this.world.boundsOf(o.name);
      if (b.isEmpty()) continue;
      // Its world box, whatever it is turned by: a footprint that errs on the large side.
      return [b.max.x - b.min.x, b.max.z - b.min.z];
    }
    return DEFAULT_FOOTPRINT;
  }

  /**
   * What a placement must not cut, from one pass over the meshes: `walls`, the structure
   * meshes with a wall's box, as {name, box}; `things`, the meshes of the furniture and
   * luminaires as {name, box, under} — each mesh's world box, named by the outermost object
   * under the root it belongs to, with its ancestry (mesh boxes, not objects': a lamp may go
   * under a table's top, between its legs, only if it is lower than the top). Kept while the
   * scene revision and the meshes stay the same: a drop's preview asks at every pointer move.
   */
  obstacles() {
    const key = `${this.session.sceneRevision}/${this.world.meshes.size}`;
    if (this.obstacleCache?.key === key) return this.obstacleCache;
    const walls = [];
    const things = [];
    for (const [name, mesh] of this.world.meshes) {
      const cls = this.session.objects.get(name)?.class ?? this.world.nodes.get(name)?.cls;
      const box = toBox(new THREE.Box3().setFromObject(mesh));
      if (cls === 'structure') {
        if (isWallBox(box)) walls.push({ name, box });
        continue;
      }
      const under = this.world.ancestry(name);
      const owner = under.length >= 2 ? under[under.length - 2] : name;
      things.push({ name: owner, box, under: under.slice(0, -1) });
    }
    this.obstacleCache = { key, walls, things };
    return this.obstacleCache;
  }

  /** The walls (structure meshes with a wall's box) as {name, box}. */
  walls() {
    return this.obstacles().walls;
  }

  /** The meshes of the furniture and luminaires as {name, box, under} (see `obstacles`). */
  things() {
    return this.obstacles().things;
  }

  /** Refuses a placement: a toast, and the reason kept. */
  refuse(reason) {
    this.last = { refused: reason };
    this.toast(reason);
    return Promise.reject(new OrderError('refused', reason));
  }

  /** The camera's yaw snapped to 15°. */
  snappedYaw() {
    const f = new THREE.Vector3();
    this.camera.getWorldDirection(f);
    return snapDegrees(cameraYaw(f.toArray()));
  }

  /**
   * Where component `id` would go on the surface of a ray hit (three.js intersection), sending
   * nothing: the surface test, the wall and furniture tests (or, for a door set or a window
   * clicked on a wall, its place in the wall), the parent rule and the transform in the
   * parent's frame — `{at, yaw, surface, parent, transform}` — or `{refused: reason}`. The
   * click's placement and the library's drag preview both ask it.
   */
  judge(id, hit) {
    const n = this.hitNormal(hit);
    const entry = this.component(id);
    const stands = !!entry && Array.isArray(entry.anchors) && entry.anchors.some((a) => a.name === 'base');
    let mount = mountOf(entry);
    // A door set also stands free on a floor (its base), as a floor component does.
    if (mount === 'wall' && stands && isStandable(n)) mount = 'floor';
    const world = this.world;
    const surface = hit.object.userData.object;
    let at = hit.point.toArray();
    let yaw = this.snappedYaw();
    if (!surfaceFits(n, mount)) {
      return { refused: mount === 'ceiling' ? 'not a ceiling to hang from' : mount === 'wall' ? 'not a wall to set it in' : 'not a surface to stand on', at, yaw };
    }
    if (mount === 'wall') {
      // Set in the wall: no wall or furniture test (what its swing meets is the Expert's).
      const wall = this.walls().find((w) => w.name === surface);
      if (!wall) return { refused: `${surface} is not a wall: ${id} is set in a wall`, at, yaw };
      const anchor = entry.anchors.find((a) => a.name === 'wall');
      ({ at, yaw } = wallPlacement(at, n, wall.box, anchor.position, stands));
    } else {
      const foot = footprintBox(at, this.footprintOf(id), yaw, FOOTPRINT_HEIGHT, mount === 'ceiling');
      const wall = wallInTheWay(foot, this.walls());
      if (wall) return { refused: `${id} would stand in ${wall.name}: place it further from the wall`, at, yaw };
      const thing = thingInTheWay(foot, this.things(), new Set(world.ancestry(surface).slice(0, -1)));
      if (thing) return { refused: `${id} would collide with ${thing.name}: place it in a free spot`, at, yaw };
    }
    const parent = placementParent(
      world.ancestry(surface),
      (name) => this.session.objects.get(name)?.class ?? world.nodes.get(name)?.cls,
      (name) => world.meshes.has(name),
    );
    const parentNode = world.nodes.get(parent);
    if (!parentNode) return { refused: `no object to hold ${id}`, at, yaw };
    parentNode.inner.updateMatrixWorld(true);
    const transform = placementTransform(at, yaw, parentNode.inner.matrixWorld.toArray());
    return { at, yaw, surface, parent, transform };
  }

  /**
   * Places component `id` on the surface of a ray hit (three.js intersection): where `judge`
   * says, then `add-component`. Resolves with the revision.
   */
  async placeOnHit(id, hit) {
    const j = this.judge(id, hit);
    if (j.refused) return this.refuse(j.refused);
    const { at, yaw, surface, parent, transform } = j;
    this.arm(null);
    try {
      const revision = await this.session.order({ type: 'add-component', component: id, parent, name: null, transform });
      this.last = { component: id, parent, surface, at, yaw, transform, revision };
      return revision;
    } catch (e) {
      this.last = { refused: e.reason || e.message };
      this.toast(`cannot place ${id}: ${e.reason || e.message}`);
      throw e;
    }
  }

  /**
   * Places component `id` on `object`'s top surface under world (x, z): a vertical ray down
   * onto that object's meshes (the command line's `place ID on OBJECT at X Y Z`); a
   * ceiling-mounted component on its surface facing down above (x, z), by a ray up.
   */
  placeOn(id, object, x, z, y = null) {
    const world = this.world;
    const node = world.nodes.get(object);
    if (!node) return this.refuse(`no object '${object}'`);
    const meshes = [];
    node.pivot.traverse((o) => {
      if (o.isMesh) meshes.push(o);
    });
    const bounds = world.boundsOf(object);
    if (!meshes.length || bounds.isEmpty()) return this.refuse(`${object} has no surface to stand on`);
    let mount = mountOf(this.component(id));
    if (mount === 'wall') {
      if (this.walls().some((w) => w.name === object || world.ancestry(w.name).includes(object))) return this.placeInWall(id, object, meshes, bounds, x, y, z);
      mount = 'floor'; // a door set standing on a floor (placeOnHit refuses what cannot stand)
    }
    const up = mount === 'ceiling';
    this.raycaster.set(new THREE.Vector3(x, up ? bounds.min.y - 1 : bounds.max.y + 1, z), new THREE.Vector3(0, up ? 1 : -1, 0));
    const hits = this.raycaster.intersectObjects(meshes, false).filter((h) => surfaceFits(this.hitNormal(h), mount));
    if (!hits.length) return this.refuse(up ? `no surface of ${object} facing down above x ${x}, z ${z}` : `no top surface of ${object} under x ${x}, z ${z}`);
    return this.placeOnHit(id, hits[0]);
  }

  /**
   * The command line's `place ID on WALL at X Y Z` for a wall-mounted component: a horizontal
   * ray at height Y (default: the wall's mid-height) from the (X, Z) side of the wall onto its
   * face; the component's `wall` anchor goes there (a door set comes down to the floor).
   */
  placeInWall(id, wall, meshes, bounds, x, yAt, z) {
    const box = toBox(bounds);
    const alongX = box.max[0] - box.min[0] <= box.max[2] - box.min[2]; // thin across X
    const y = Number.isFinite(yAt) ? yAt : (box.min[1] + box.max[1]) / 2;
    const centre = alongX ? (box.min[0] + box.max[0]) / 2 : (box.min[2] + box.max[2]) / 2;
    const side = (alongX ? x : z) >= centre ? 1 : -1;
    const from = alongX ? new THREE.Vector3(centre + side * 5, y, z) : new THREE.Vector3(x, y, centre + side * 5);
    const dir = alongX ? new THREE.Vector3(-side, 0, 0) : new THREE.Vector3(0, 0, -side);
    this.raycaster.set(from, dir);
    const hits = this.raycaster.intersectObjects(meshes, false);
    if (!hits.length) return this.refuse(`no face of ${wall} at x ${x}, z ${z}`);
    return this.placeOnHit(id, hits[0]);
  }


  /** The world matrix (16 numbers) of `name`'s parent frame. */
  parentFrame(name) {
    const node = this.world.nodes.get(name);
    const parent = node && node.parent != null ? this.world.nodes.get(node.parent) : null;
    const frame = parent ? parent.inner : this.world.root;
    frame.updateMatrixWorld(true);
    return frame.matrixWorld.toArray();
  }

  /** The world position of `name`'s pivot (its translation + centre), or null. */
  pivotOf(name) {
    const node = this.world.nodes.get(name);
    return node ? node.pivot.getWorldPosition(new THREE.Vector3()).toArray() : null;
  }

  /** The world yaw of `name` (degrees about +Y), or null. */
  yawOf(name) {
    const node = this.world.nodes.get(name);
    return node ? yawOf(node.pivot.getWorldQuaternion(new THREE.Quaternion()).toArray()) : null;
  }

  /**
   * Moves `name`'s pivot to world point `to` and turns it by `turnDeg` about world +Y, through
   * the drag's orders (acquire, move, release). Resolves with its new local transform; a
   * refusal is toasted and rejects.
   */
  async moveTo(name, to, turnDeg = 0) {
    const current = this.world.transformOf(name);
    if (!current) return this.refuse(`no object '${name}'`);
    const { translation, rotation } = movedTransform(current, to, turnDeg, this.parentFrame(name));
    try {
      return await this.drag.moveObject(name, translation, rotation);
    } catch (e) {
      this.toast(`cannot move ${name}: ${e.reason || e.message}`);
      throw e;
    }
  }

  /** Moves `name` by world `delta` ([dx, dy, dz] m). */
  moveBy(name, delta) {
    const p = this.pivotOf(name);
    if (!p) return this.refuse(`no object '${name}'`);
    return this.moveTo(name, [p[0] + delta[0], p[1] + delta[1], p[2] + delta[2]]);
  }

  /** Turns `name` by `deg` about world +Y, about its pivot. */
  rotateBy(name, deg) {
    const p = this.pivotOf(name);
    if (!p) return this.refuse(`no object '${name}'`);
    return this.moveTo(name, p, deg);
  }

  /**
   * Duplicates `name` with its subtree (`duplicate`), the copy's pivot `delta` ([dx, dy, dz]
   * world metres; default 0.5 m along +X) from the original's, same orientation: one order,
   * one undo. Resolves with the accepted reply; a refusal is toasted and rejects.
   */
  async duplicate(name, delta = [0.5, 0, 0]) {
    const current = this.world.transformOf(name);
    const p = this.pivotOf(name);
    if (!current || !p) return this.refuse(`no object '${name}'`);
    const to = [p[0] + delta[0], p[1] + delta[1], p[2] + delta[2]];
    const { translation, rotation } = movedTransform(current, to, 0, this.parentFrame(name));
    try {
      return await this.session.order({ type: 'duplicate', object: name, transform: { ...current, translation, rotation } });
    } catch (e) {
      this.toast(`cannot duplicate ${name}: ${e.reason || e.message}`);
      throw e;
    }
  }

  /** Sets `name`'s pivot at world `to` and its world yaw to `yawDeg` (the object panel's fields). */
  setPlacement(name, to, yawDeg) {
    const yaw = this.yawOf(name);
    if (yaw == null) return this.refuse(`no object '${name}'`);
    return this.moveTo(name, to, yawDeg - yaw);
  }
}

/** The object panel's typed values for a pivot at world `p` turned `yawDeg`: x, y, z (mm precision), yaw (0.1°). */
export function fieldValues(p, yawDeg) {
  const f = (v, d) => (Math.abs(v) < 0.5 * 10 ** -d ? 0 : v).toFixed(d);
  return { x: f(p[0], 3), y: f(p[1], 3), z: f(p[2], 3), yaw: f(yawDeg, 1) };
}

/**
 * The placement the object panel's fields ask for: `{to: [x, y, z], yaw}` (world metres,
 * degrees about +Y), or `{error}` naming the first field that is not a number.
 * @param {{x: string, y: string, z: string, yaw: string}} fields
 */
export function readFields(fields) {
  const out = {};
  for (const [key, label] of [['x', 'x'], ['y', 'y'], ['z', 'z'], ['yaw', 'rotation']]) {
    const text = String(fields[key] ?? '').trim().replace(',', '.');
    const v = /^[-+]?(\d+(\.\d*)?|\.\d+)([eE][-+]?\d+)?$/.test(text) ? Number(text) : NaN;
    if (!Number.isFinite(v)) return { error: `${label} is not a number: '${fields[key] ?? ''}'` };
    out[key] = v;
  }
  return { to: [out.x, out.y, out.z], yaw: out.yaw };
}

/** The object panel's position and rotation fields: shown for the selected object, Enter moves it. */
export class PlacementFields {
  /**
   * @param {object} o
   * @param {HTMLFormElement} o.form the fields x, y, z, yaw
   * @param {Constructeur} o.constructeur whose moves the fields send
   * @param {(text: string) => void} o.toast
   */
  constructor({ form, constructeur, toast }) {
    this.form = form;
    this.constructeur = constructeur;
    this.toast = toast;
    /** The object shown, or null. */
    this.name = null;
    bindForm(form, () => this.submit(), () => this.fill(true));
  }

  /** Shows the fields for `name` (null hides them); `movable`: whether this user may move it. */
  show(name, movable) {
    const changed = name !== this.name;
    this.name = name;
    this.form.hidden = !name;
    for (const input of this.form.querySelectorAll('input')) input.disabled = !movable;
    this.fill(changed);
  }

  /** Puts the object's values in the fields (not over what the user is typing, unless `force`). */
  fill(force = false) {
    if (!this.name) return;
    if (!force && this.form.contains(document.activeElement)) return;
    const c = this.constructeur;
    const p = c.pivotOf(this.name);
    if (!p) return;
    const v = fieldValues(p, c.yawOf(this.name));
    for (const key of Object.keys(v)) this.form.elements[key].value = v[key];
  }

  /** Sends the fields' placement (acquire, move, release); a refusal is toasted, the fields reset. */
  async submit() {
    if (!this.name) return null;
    const values = Object.fromEntries(['x', 'y', 'z', 'yaw'].map((k) => [k, this.form.elements[k].value]));
    const read = readFields(values);
    if (read.error) {
      this.toast(read.error);
      throw new Error(read.error);
    }
    try {
      return await this.constructeur.setPlacement(this.name, read.to, read.yaw);
    } finally {
      this.fill(true);
    }
  }
}
