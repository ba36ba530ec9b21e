// Two ways to move one's own camera: orbit (OrbitControls around a target) and walk-through
// (WASD on the floor plane, Q/E down and up, mouse drag to look around, Shift to run).
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

const WALK_SPEED = 1.4; // m/s, a walking pace
const LOOK_SPEED = 0.004; // radians per pixel

/** Orbit and walk navigation of `camera` on `dom`. */
export class Navigation {
  constructor(camera, dom) {
    this.camera = camera;
    this.dom = dom;
    this.mode = 'orbit';
    this.orbit = new OrbitControls(camera, dom);
    this.orbit.enableDamping = false;
    this.keys = new Set();
    this.looking = false;
    this.last = null;
    this.listeners = [];
    this.euler = new THREE.Euler(0, 0, 0, 'YXZ');
    this.dir = new THREE.Vector3(); // scratch vectors of update(), which runs every frame
    this.side = new THREE.Vector3();
    window.addEventListener('keydown', (e) => {
      if (isTyping(e)) return;
      this.keys.add(e.code);
    });
    window.addEventListener('keyup', (e) => this.keys.delete(e.code));
    window.addEventListener('blur', () => this.keys.clear());
    dom.addEventListener('pointerdown', (e) => {
      if (this.mode !== 'walk' || this.suspended) return;
      this.looking = true;
      this.last = [e.clientX, e.clientY];
    });
    window.addEventListener('pointerup', () => {
      this.looking = false;
    });
    window.addEventListener('pointermove', (e) => {
      if (!this.looking || this.mode !== 'walk' || this.suspended) return;
      const dx = e.clientX - this.last[0];
      const dy = e.clientY - this.last[1];
      this.last = [e.clientX, e.clientY];
      this.euler.setFromQuaternion(this.camera.quaternion);
      this.euler.y -= dx * LOOK_SPEED;
      this.euler.x = THREE.MathUtils.clamp(this.euler.x - dy * LOOK_SPEED, -1.5, 1.5);
      this.euler.z = 0;
      this.camera.quaternion.setFromEuler(this.euler);
    });
  }

  /** 'orbit' or 'walk'. */
  setMode(mode) {
    if (mode !== 'orbit' && mode !== 'walk') return;
    this.mode = mode;
    this.orbit.enabled = mode === 'orbit' && !this.suspended;
    if (mode === 'orbit') {
      // Orbit around the point 2 m ahead of the eye.
      const ahead = new THREE.Vector3(0, 0, -2).applyQuaternion(this.camera.quaternion);
      this.orbit.target.copy(this.camera.position).add(ahead);
      this.orbit.update();
    } else {
      // Level the view.
      this.euler.setFromQuaternion(this.camera.quaternion);
      this.euler.z = 0;
      this.camera.quaternion.setFromEuler(this.euler);
    }
  }

  /** Suspends mouse navigation (while a gizmo drags). */
  suspend(on) {
    this.suspended = on;
    this.orbit.enabled = this.mode === 'orbit' && !on;
    if (on) this.looking = false;
  }

  /** Puts the camera at `position` looking at `target` (world, metres). */
  lookAt(position, target) {
    this.camera.position.fromArray(position);
    this.camera.lookAt(new THREE.Vector3().fromArray(target));
    this.orbit.target.fromArray(target);
    this.orbit.update();
  }

  /** Advances walking by `dt` seconds. */
  update(dt) {
    if (this.mode !== 'walk') return;
    const k = this.keys;
    const forward = (k.has('KeyW') || k.has('ArrowUp') ? 1 : 0) - (k.has('KeyS') || k.has('ArrowDown') ? 1 : 0);
    const right = (k.has('KeyD') || k.has('ArrowRight') ? 1 : 0) - (k.has('KeyA') || k.has('ArrowLeft') ? 1 : 0);
    const up = (k.has('KeyE') ? 1 : 0) - (k.has('KeyQ') ? 1 : 0);
    if (!forward && !right && !up) return;
    const speed = WALK_SPEED * (k.has('ShiftLeft') || k.has('ShiftRight') ? 3 : 1) * dt;
    const dir = this.dir;
    this.camera.getWorldDirection(dir);
    dir.y = 0;
    if (dir.lengthSq() < 1e-8) dir.set(0, 0, -1);
    dir.normalize();
    const side = this.side.set(-dir.z, 0, dir.x);
    this.camera.position.addScaledVector(dir, forward * speed);
    this.camera.position.addScaledVector(side, right * speed);
    this.camera.position.y += up * speed;
  }
}

/** Whether a key event goes to a text field (chat) rather than to navigation. */
export function isTyping(e) {
  const t = e.target;
  return t && (t.tagName === 'INPUT' || t.tagName === 'TEXTAREA' || t.isContentEditable);
}
