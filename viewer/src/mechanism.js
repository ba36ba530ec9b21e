// Driving a mechanism by dragging its moving part: a pointer drag that starts on a part with
// a hinge or a slider joint (a door leaf, a drawer, a lamp's arm) drives the joint instead of
// moving the part. For a hinge, the pointer's ray meets the plane normal to the hinge axis
// through the point grabbed, and the angle it turns about the axis line since the drag began
// is added to the joint's value; for a slider, the ray's closest point on the line along the
// slider's axis through the point grabbed gives the travel. The value is clamped to the joint's limits here (the server refuses
// beyond them), and sent as `set-joint` orders through the gizmo's throttled orders (acquire,
// set-joint at most 10 Hz, release). The server's answer moves the part, for everyone. The
// geometry (ray → hinge angle, ray → slider travel, the clamp) is exported for the unit tests.
import * as THREE from 'three';
import { Mover } from './drag.js';
import { dragStarted } from './dragdrop.js';

/** The joint kinds a drag drives. */
export const DRIVEN = new Set(['hinge', 'slider']);

const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const unit = (a) => {
  const l = Math.hypot(a[0], a[1], a[2]);
  return l > 0 ? [a[0] / l, a[1] / l, a[2] / l] : null;
};

/**
 * The first of `ancestry` (names from the object hit up to the root) whose joint is a hinge
 * or a slider — the moving part a drag on it drives — or null.
 * @param {string[]} ancestry
 * @param {(name: string) => {kind: string} | null | undefined} jointOf
 */
export function movingPart(ancestry, jointOf) {
  for (const name of ancestry) {
    const j = jointOf(name);
    if (j && DRIVEN.has(j.kind) && Array.isArray(j.limits)) return name;
  }
  return null;
}

/**
 * The angle (degrees, in (−180, 180]) about the axis line through `pivot` along `axis` (world,
 * [x, y, z]) of the point where the ray (`origin`, `dir`) meets the plane normal to the axis
 * through `through` (default the pivot): counter-clockwise seen from the axis's tip (the
 * right-hand rule, as a hinge's value turns its part). Null when the ray runs along the plane
 * or meets it behind its origin.
 */
export function rayHingeAngle(origin, dir, pivot, axis, through = pivot) {
  const a = unit(axis);
  if (!a) return null;
  const dn = dot(dir, a);
  if (Math.abs(dn) < 1e-6) return null;
  const t = dot(sub(through, origin), a) / dn;
  if (!(t > 0)) return null;
  const hit = [origin[0] + t * dir[0], origin[1] + t * dir[1], origin[2] + t * dir[2]];
  const v = sub(hit, pivot);
  // A basis of the plane: u ⟂ axis, w = axis × u (u turned +90° about the axis).
  const e = Math.abs(a[0]) < 0.9 ? [1, 0, 0] : [0, 1, 0];
  const u = unit(sub(e, a.map((x) => x * dot(e, a))));
  const w = cross(a, u);
  const x = dot(v, u);
  const y = dot(v, w);
  if (Math.hypot(x, y) < 1e-9) return null; // on the axis: no angle
  return THREE.MathUtils.radToDeg(Math.atan2(y, x));
}

/**
 * The travel (metres along `axis`, from `point`) of the point of the line (`point`, `axis`)
 * closest to the ray (`origin`, `dir`); null when the ray runs along the line.
 */
export function raySliderTravel(origin, dir, point, axis) {
  const a = unit(axis);
  const d = unit(dir);
  if (!a || !d) return null;
  const w0 = sub(point, origin);
  const b = dot(a, d);
  const denom = 1 - b * b;
  if (denom < 1e-9) return null;
  return (b * dot(d, w0) - dot(a, w0)) / denom;
}

/** `to − from` in degrees, wrapped to (−180, 180]: the turn between two angles. */
export function angleStep(from, to) {
  let d = (to - from) % 360;
  if (d > 180) d -= 360;
  if (d <= -180) d += 360;
  return d;
}

/**
 * `value` within the joint's `limits` ([min, max]): `{value, limit}`, `limit` 'min' or 'max'
 * when the value stopped at (or beyond) that limit, else null.
 */
export function clampJoint(value, limits) {
  const [min, max] = limits;
  if (value >= max) return { value: max, limit: 'max' };
  if (value <= min) return { value: min, limit: 'min' };
  return { value, limit: null };
}

/** A joint's value as sent: degrees to 0.1°, metres to 1 mm. */
export function roundJoint(value, kind) {
  const k = kind === 'slider' ? 1000 : 10;
  const r = Math.round(value * k) / k;
  return r === 0 ? 0 : r; // no −0
}

/** The status line of a drive: "DoorLeaf 45° (hinge 0–90°)", "… 90°: its limit (…)". */
export function driveHint(name, kind, value, limits, limit) {
  const f = (v) => (kind === 'slider' ? `${v.toFixed(3)} m` : `${Number(v.toFixed(1))}°`);
  const range = `${kind} ${kind === 'slider' ? `${limits[0]}–${limits[1]} m` : `${limits[0]}–${limits[1]}°`}`;
  return `${name} ${f(value)}${limit ? `: its ${limit === 'max' ? 'upper' : 'lower'} limit` : ''} (${range})`;
}

/**
 * The orders of one drive: `acquire`, `set-joint` at most 10 Hz (the gizmo's throttle, the
 * lease renewed), the final value, `release`. Who may operate the part is the server's to
 * say: its refusal rejects `begin`.
 */
export class JointMover extends Mover {
  /**
   * @param {import('./session.js').Session} session
   * @param {(name: string) => number} valueOf the value the drag asks for now
   * @param {(text: string) => void} toast
   */
  constructor(session, valueOf, toast) {
    super(session, null, toast);
    this.valueOf = valueOf;
    this.verb = 'set-joint';
    /** The last value sent (nothing is sent twice). */
    this.sentValue = null;
    /** The set-joint orders the server accepted. */
    this.accepted = 0;
  }

  /** No check of the viewer's own: the server decides who operates a mechanism. */
  check() {}

  order(name) {
    return { type: 'set-joint', object: name, value: this.valueOf(name) };
  }

  begin(name) {
    this.sentValue = this.session.objects.get(name)?.joint?.value ?? null;
    return super.begin(name);
  }

  send(name) {
    const v = this.valueOf(name);
    if (v === this.sentValue) return Promise.resolve();
    this.sentValue = v;
    return super.send(name).then(() => {
      this.accepted++;
    });
  }
}

/** Drives the joint of the moving part a pointer drag starts on. */
export class MechanismDrag {
  /**
   * @param {object} o
   * @param {import('three').Camera} o.camera
   * @param {HTMLElement} o.dom the canvas
   * @param {import('./world.js').World} o.world
   * @param {import('./session.js').Session} o.session
   * @param {import('./navigation.js').Navigation} o.nav suspended while driving
   * @param {() => boolean} o.busy whether the pointer belongs to something else (the gizmo, a placement)
   * @param {(text: string) => void} o.toast
   * @param {(text: string | null) => void} o.hint the status line
   * @param {(name: string) => boolean} [o.pickable] whether a mesh's object may be picked
   */
  constructor({ camera, dom, world, session, nav, busy, toast, hint, pickable = () => true }) {
    this.camera = camera;
    this.dom = dom;
    this.world = world;
    this.session = session;
    this.nav = nav;
    this.hint = hint;
    this.toast = toast;
    this.pickable = pickable;
    this.raycaster = new THREE.Raycaster();
    /** The drive under way: {name, kind, limits, start, value, limit, …}, or null. */
    this.state = null;
    /** The last drive's outcome: {object, kind, value, limit, refused, accepted}. */
    this.last = null;
    this.mover = new JointMover(session, () => this.state?.value ?? null, toast);
    // Capture: before OrbitControls' own listener, so that suspending it keeps the camera still.
    dom.addEventListener(
      'pointerdown',
      (e) => {
        if (e.button !== 0 || this.state || busy()) return;
        this.start(e);
      },
      { capture: true },
    );
    window.addEventListener('pointermove', (e) => this.drive(e));
    window.addEventListener('pointerup', () => this.finish());
    window.addEventListener('pointercancel', () => this.finish());
  }

  /** The world ray under a pointer event. */
  ray(e) {
    const rect = this.dom.getBoundingClientRect();
    const ndc = new THREE.Vector2(((e.clientX - rect.left) / rect.width) * 2 - 1, -((e.clientY - rect.top) / rect.height) * 2 + 1);
    this.raycaster.setFromCamera(ndc, this.camera);
    return this.raycaster.ray;
  }

  /** The drive's parameter under a pointer event: the hinge's angle or the slider's travel. */
  param(e) {
    const s = this.state;
    const r = this.ray(e);
    const o = r.origin.toArray();
    const d = r.direction.toArray();
    // The grabbed point follows the pointer: about the hinge line, or along the slider's
    // axis through it.
    return s.kind === 'hinge' ? rayHingeAngle(o, d, s.pivot, s.axis, s.grab) : raySliderTravel(o, d, s.grab, s.axis);
  }

  /** A pointer down: on a moving part, a drive may begin (the camera stays still). */
  start(e) {
    this.ray(e);
    const hit = this.raycaster.intersectObjects(this.world.pickMeshes(this.pickable), false)[0];
    if (!hit) return;
    const session = this.session;
    const name = movingPart(this.world.ancestry(hit.object.userData.object), (n) => session.objects.get(n)?.joint);
    const node = name ? this.world.nodes.get(name) : null;
    if (!node) return;
    const joint = session.objects.get(name).joint;
    node.pivot.updateMatrixWorld(true);
    const pivot = node.pivot.getWorldPosition(new THREE.Vector3()).toArray();
    // The axis is in the parent's frame (docs/protocol.md).
    const frame = node.pivot.parent ? node.pivot.parent.matrixWorld : new THREE.Matrix4();
    const axis = new THREE.Vector3().fromArray(joint.axis).transformDirection(frame).toArray();
    this.state = { name, kind: joint.kind, limits: joint.limits.slice(), start: joint.value ?? 0, value: joint.value ?? 0, limit: null, pivot, axis, grab: hit.point.toArray(), turned: 0, refused: null };
    const p0 = this.param(e);
    if (p0 == null) {
      this.state = null;
      return;
    }
    this.state.p0 = p0;
    this.state.prev = p0;
    this.state.from = [e.clientX, e.clientY];
    this.state.begun = false; // no orders for a click: they begin once the pointer moves
    this.nav.suspend(true);
  }

  /** The drive proper, once the pointer moved: the lease, then the values. */
  beginOrders() {
    const s = this.state;
    const name = s.name;
    s.begun = true;
    this.hint(driveHint(name, s.kind, s.value, s.limits, null));
    this.mover.begin(name).then(() => {
      // Set-joint orders once the lease is ours (none before a refusal of it).
      const now = this.state;
      if (now && now.name === name) {
        now.acquired = true;
        this.mover.update(name);
      }
    }, (err) => {
      const reason = err.reason || err.message;
      if (this.state && this.state.name === name) this.state.refused = reason;
      if (this.last && this.last.object === name) this.last.refused = reason;
      this.mover.failed = true;
      this.toast(`cannot operate ${name}: ${reason}`);
      this.hint(`${name}: ${reason}`);
      setTimeout(() => {
        if (!this.state) this.hint(null);
      }, 4000);
    });
  }

  /** A pointer move while driving: the new value, clamped, sent (throttled). */
  drive(e) {
    const s = this.state;
    if (!s || s.refused) return;
    if (!s.begun) {
      if (!dragStarted(s.from, [e.clientX, e.clientY])) return;
      this.beginOrders();
    }
    const p = this.param(e);
    if (p == null) return;
    let raw;
    if (s.kind === 'hinge') {
      s.turned += angleStep(s.prev, p); // unwrapped: a turn past ±180° goes on
      s.prev = p;
      raw = s.start + s.turned;
    } else {
      raw = s.start + (p - s.p0);
    }
    const c = clampJoint(roundJoint(raw, s.kind), s.limits);
    s.value = c.value;
    s.limit = c.limit;
    this.hint(driveHint(s.name, s.kind, s.value, s.limits, s.limit));
    if (s.acquired && this.mover.active === s.name) this.mover.update(s.name);
  }

  /** The pointer let go: the final value, release. */
  finish() {
    const s = this.state;
    if (!s) return;
    this.nav.suspend(false);
    if (!s.begun) {
      this.state = null; // a click: the selection's
      return;
    }
    const mover = this.mover;
    const done = mover.active === s.name ? mover.end(s.name) : Promise.resolve();
    this.last = { object: s.name, kind: s.kind, value: s.value, limit: s.limit, refused: s.refused, accepted: null };
    const last = this.last;
    done
      .catch((err) => mover.fail(err))
      .finally(() => {
        last.accepted = mover.accepted;
      });
    this.state = null;
    setTimeout(() => {
      if (!this.state && !last.refused) this.hint(null); // a refusal's line stays its own time
    }, 1500);
  }
}
