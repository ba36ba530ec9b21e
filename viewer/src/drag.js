// Moving objects: the gizmo (TransformControls) on the selected object, the orders of one
// drag (`acquire` at the start, `move` at most 10 Hz with the lease renewed, `release` at the
// end), the revert when an order is refused, and the tints of the objects others hold. No
// drag starts that the role or a protection profile (protection.js) forbids. A drag whose
// object goes (removed, or hidden from this user by a `see` rule) ends there, without orders.
import { Vector3 } from 'three';
import { TransformControls } from 'three/addons/controls/TransformControls.js';
import { OrderError, canMove } from './session.js';
import { sessionVerdict } from './protection.js';

const MOVE_INTERVAL_MS = 100; // drag updates at most 10 Hz
const LEASE_RENEW_MS = 5000; // leases lapse after 10 s: renew well before
const UNKNOWN_HOLDER_COLOUR = '#ff8800';

/**
 * The tint of each object leased by someone other than `me`: the holder's colour, or orange
 * when the holder is not among `users`.
 * @param {Iterable<{object: string, holder: number}>} leases
 * @param {Map<number, {colour: string}>} users
 * @param {number | null} me
 * @returns {Map<string, string>} object -> colour
 */
export const GIZMO_SIZE = 0.8; // TransformControls' size, away from the viewport's edges
export const GIZMO_MIN_SIZE = 0.3;
// The reach of TransformControls' handles (arrow tips at ~0.6 handle units, the rotation
// rings at 0.5) on screen, per unit of size, as a fraction of the viewport's height: a handle
// unit is distance · 1.9 · tan(fov/2) · size / 4 in the world, the viewport 2 · distance ·
// tan(fov/2) high.
const GIZMO_REACH = (0.6 * 1.9) / 8;

/**
 * The gizmo's size so that its handles stay on screen: GIZMO_SIZE when the pivot (CSS pixels
 * [x, y], `inFront` of the camera) is far enough from every edge of the `width` × `height`
 * viewport, smaller as it nears an edge (handles reaching just to it), never below
 * GIZMO_MIN_SIZE (a pivot at or beyond an edge, or behind the camera).
 */
export function gizmoSize(point, width, height, inFront = true) {
  if (!inFront || !point || !(width > 0) || !(height > 0)) return GIZMO_MIN_SIZE;
  const [x, y] = point;
  const margin = Math.min(x, y, width - x, height - y);
  if (!(margin > 0)) return GIZMO_MIN_SIZE;
  const reach = GIZMO_REACH * height; // per unit of size, in pixels
  return Math.min(GIZMO_SIZE, Math.max(GIZMO_MIN_SIZE, margin / reach));
}

export function leaseTints(leases, users, me) {
  const tints = new Map();
  for (const lease of leases) {
    if (lease.holder === me) continue;
    const holder = users.get(lease.holder);
    tints.set(lease.object, holder ? holder.colour : UNKNOWN_HOLDER_COLOUR);
  }
  return tints;
}

/** Orders for one drag: acquire the lease, move (≤ 10 Hz), release. */
export class Mover {
  /**
   * @param {import('./session.js').Session} session where the orders go
   * @param {(name: string) => object | null} transformOf an object's current local transform
   * @param {(text: string) => void} toast tells the user a move was refused
   */
  constructor(session, transformOf, toast) {
    this.session = session;
    this.transformOf = transformOf;
    this.toast = toast;
    this.active = null;
    this.lastSent = 0;
    this.lastRenew = 0;
    this.timer = null;
    this.failed = false;
    /** What a refusal's toast calls one step ("move refused: …"). */
    this.verb = 'move';
  }

  /**
   * Refuses (throws an OrderError) a drag of `name` the viewer already knows the server would
   * refuse: a lease of someone else's, the role's rights, a protection profile.
   */
  check(name) {
    const session = this.session;
    const blocking = session.blockingLease(name);
    if (blocking) throw new OrderError('leased', `'${blocking.object}' is held by ${blocking.holder_name}`);
    const cls = session.objects.get(name)?.class ?? 'furniture';
    if (!canMove(session.role, cls)) throw new OrderError('forbidden', `a ${session.role} cannot move ${cls}`);
    // A protection profile the server would enforce (the server decides anyway).
    const verdict = sessionVerdict(session, name, 'move');
    if (!verdict.allowed) throw new OrderError('forbidden', verdict.reason);
  }

  /** The order one step of the drag sends: a `move` to the object's current transform. */
  order(name) {
    return { type: 'move', object: name, transform: this.transformOf(name) };
  }

  /** Takes the lease on `name`; rejects (OrderError) when someone else holds one. */
  async begin(name) {
    const session = this.session;
    this.check(name);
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
      this.session.order({ type: 'acquire', object: name }).catch((e) => this.fail(e));
    }
    return this.session.order(this.order(name)).then(() => {
      this.lastRenew = performance.now();
    });
  }

  fail(e) {
    if (this.failed) return; // one toast per drag
    this.failed = true;
    this.toast(`${this.verb} refused: ${e.reason || e.message}`);
  }

  /**
   * Ends the drag of an object that went (removed, or hidden from this user): no more
   * orders, not even `release` (the server ended the lease with the object; on a hidden one
   * it would be refused as unknown). Returns the object, or null when there was no drag.
   */
  abandon() {
    if (this.timer) {
      clearTimeout(this.timer);
      this.timer = null;
    }
    const name = this.active;
    this.active = null;
    this.failed = true;
    return name;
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
      await this.session.order({ type: 'release', object: name }).catch((e) => console.warn('provis: release', e));
    }
  }
}

/** The snapping of the toolbar's choice `step` (m; 0 or not a number: none): {translation, rotation} for TransformControls (metres, radians, or null). */
export function snapSettings(step) {
  const v = Number(step);
  if (!Number.isFinite(v) || v <= 0) return { translation: null, rotation: null };
  return { translation: v, rotation: (15 * Math.PI) / 180 };
}

/** The gizmo and the moves it makes. */
export class Drag {
  /**
   * @param {object} o
   * @param {import('three').Camera} o.camera
   * @param {HTMLElement} o.dom the canvas the gizmo listens on
   * @param {import('three').Scene} o.scene where the gizmo is drawn
   * @param {import('./world.js').World} o.world
   * @param {import('./session.js').Session} o.session
   * @param {import('./navigation.js').Navigation} o.nav suspended while dragging
   * @param {(text: string) => void} o.toast
   * @param {() => string | null} o.selected the selected object, the one the gizmo drags
   * @param {() => void} o.onMoved after a drag or a move ended (its object's state changed)
   * @param {() => void} o.onMoving while the gizmo moves its object
   * @param {(name: string) => {offset: number[]} | null} [o.snap] the anchor snap of an object
   *   the gizmo moves (anchors.js): its position moves by `offset` (world)
   * @param {(name: string, snap: object | null, released: boolean) => void} [o.onSnap] the
   *   snap changed while dragging, or the drag ended (`released`) with it
   */
  constructor({ camera, dom, scene, world, session, nav, toast, selected, onMoved, onMoving, snap = () => null, onSnap = () => {} }) {
    this.snap = snap;
    this.onSnap = onSnap;
    /** The anchor snap in force in the drag under way, or null. */
    this.snapped = null;
    this.world = world;
    this.session = session;
    this.toast = toast;
    this.selected = selected;
    this.onMoved = onMoved;
    this.gizmo = new TransformControls(camera, dom);
    this.camera = camera;
    this.gizmo.setSize(GIZMO_SIZE);
    scene.add(this.gizmo.getHelper ? this.gizmo.getHelper() : this.gizmo);
    this.mover = new Mover(session, (name) => world.transformOf(name), toast);
    this.tinted = new Set();

    let dragStart = null;
    /** The object of the gizmo's drag under way (the one it began on), or null. */
    this.dragging = null;
    this.gizmo.addEventListener('dragging-changed', (e) => {
      nav.suspend(e.value);
      const name = e.value ? selected() : this.dragging;
      this.dragging = e.value ? name : null;
      if (!name) return;
      const mover = this.mover;
      if (e.value) {
        dragStart = world.transformOf(name);
        mover.begin(name).catch((err) => {
          if (!world.nodes.has(name)) return; // it went meanwhile (forgetGone)
          toast(`cannot move ${name}: ${err.reason || err.message}`);
          mover.failed = true;
          if (dragStart) world.setTransform(name, dragStart);
        });
      } else {
        const start = dragStart;
        const snapped = this.snapped;
        this.snapped = null;
        this.onSnap(name, mover.failed ? null : snapped, true);
        if (mover.failed || mover.active !== name) {
          if (start) world.setTransform(name, start);
          mover.active = null;
        } else {
          mover.end(name).catch((err) => toast(`move refused: ${err.reason || err.message}`));
        }
        onMoved();
      }
    });
    this.gizmo.addEventListener('objectChange', () => {
      const name = selected();
      if (!name) return;
      if (this.mover.failed && dragStart) {
        world.setTransform(name, dragStart);
        return;
      }
      if (this.gizmo.mode === 'translate' && this.gizmo.dragging) this.applySnap(name);
      this.mover.update(name);
      onMoving();
    });
  }

  /** Moves the dragged `name` so that its anchor meets the nearest compatible one (`snap`). */
  applySnap(name) {
    const node = this.world.nodes.get(name);
    node?.pivot.updateMatrixWorld(true); // where the gizmo just put it: its anchors follow
    const s = node ? this.snap(name) : null;
    if (s) {
      const pivot = node.pivot;
      const to = pivot.getWorldPosition(new Vector3()).add(new Vector3().fromArray(s.offset));
      pivot.position.copy(pivot.parent ? pivot.parent.worldToLocal(to) : to);
      pivot.updateMatrixWorld(true);
    }
    const was = this.snapped;
    this.snapped = s;
    if ((was && was.object) !== (s && s.object) || (was && was.anchor + was.to) !== (s && s.anchor + s.to)) this.onSnap(name, s, false);
  }

  /** The object being dragged or moved by this user, or null. */
  get active() {
    return this.mover.active;
  }

  /**
   * After objects went from the world (an `applied` removal: removed, or hidden from this
   * user): a drag or a move of one of them ends at once, the gizmo lets go (the pointer's
   * later moves and release do nothing), and no order follows. Returns the object whose drag
   * ended, or null.
   */
  forgetGone() {
    const name = this.mover.active ?? this.dragging;
    if (!name || this.world.nodes.has(name)) return null;
    this.mover.abandon();
    const held = this.gizmo.object?.userData?.node;
    if (held && !this.world.nodes.has(held.name)) this.gizmo.detach();
    // Ends the gizmo's drag as a pointer release would ('dragging-changed' follows).
    if (this.gizmo.dragging) this.gizmo.pointerUp(null);
    this.dragging = null;
    return name;
  }

  /** Whether the pointer is on the gizmo (a handle under it, or dragging). */
  get engaged() {
    return !!(this.gizmo.dragging || this.gizmo.axis);
  }

  /**
   * Puts the gizmo on `target` (an Object3D), or takes it away (null). Only on a change: a
   * detach in the middle of a drag would end it.
   */
  grip(target) {
    if (this.gizmo.object === target) return;
    if (target) this.gizmo.attach(target);
    else this.gizmo.detach();
  }

  /**
   * Keeps the gizmo's handles on the `width` × `height` (CSS pixels) viewport: smaller when its
   * object's pivot nears an edge (gizmoSize); not while it drags (the handle under the pointer
   * stays put). Called every frame.
   */
  fitGizmo(width, height) {
    const o = this.gizmo.object;
    if (!o || this.gizmo.dragging) return;
    const p = o.getWorldPosition(new Vector3());
    const inFront = p.clone().applyMatrix4(this.camera.matrixWorldInverse).z < 0;
    p.project(this.camera);
    const size = gizmoSize([((p.x + 1) / 2) * width, ((1 - p.y) / 2) * height], width, height, inFront);
    if (Math.abs(size - this.gizmo.size) > 0.01) this.gizmo.setSize(size);
  }

  /** 'translate' or 'rotate'. */
  setMode(mode) {
    this.gizmo.setMode(mode);
  }

  /** The gizmo's snapping: a grid of `step` metres for moves and 15° for turns (0: free). */
  setSnap(step) {
    const s = snapSettings(step);
    this.gizmo.setTranslationSnap(s.translation);
    this.gizmo.setRotationSnap(s.rotation);
    this.snap = s;
  }

  /** Tints the objects others hold a lease on, in the holder's colour. */
  refreshTints() {
    for (const name of this.tinted) this.world.tint(name, null);
    const tints = leaseTints(this.session.leases.values(), this.session.users, this.session.user);
    for (const [name, colour] of tints) this.world.tint(name, colour);
    this.tinted = new Set(tints.keys());
  }

  /**
   * Moves `name` to `position` (parent frame, metres; `rotation` axis-angle, kept when absent)
   * through the drag's orders: acquire, move, release. Reverts and rejects when refused.
   */
  async moveObject(name, position, rotation) {
    const world = this.world;
    const tr = world.transformOf(name);
    if (!tr) throw new OrderError('unknown-object', `no object '${name}'`);
    const before = world.transformOf(name);
    await this.mover.begin(name);
    try {
      world.setTransform(name, { ...tr, translation: position, rotation: rotation || tr.rotation });
      await this.mover.end(name);
    } catch (e) {
      world.setTransform(name, before);
      throw e;
    }
    // It went meanwhile (removed, or hidden from this user): the move ended with it.
    if (!world.nodes.has(name)) throw new OrderError('unknown-object', `'${name}' is gone`);
    this.onMoved();
    return world.transformOf(name);
  }
}
