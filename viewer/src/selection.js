// Picking and the selected object: a click selects the outermost object under the root and a
// click again one level down; the selected object gets the gizmo when this user may move it,
// a box around its bounds, and the object panel.
import * as THREE from 'three';
import { canMove } from './session.js';
import { sessionVerdict } from './protection.js';
import { componentOf } from './library.js';
import { DRIVEN } from './mechanism.js';

const CLICK_SLOP_PX = 4; // a pointer that moved further between down and up dragged

/**
 * The object a click on a mesh selects. `candidates` are the hit's objects under the root,
 * outermost first: the outermost, or the one below `selected` when it is among them (the
 * innermost stays selected).
 * @param {string[]} candidates
 * @param {string | null} selected
 * @param {string} hit the mesh's own object, when it has no candidate
 */
export function pickTarget(candidates, selected, hit) {
  const i = candidates.indexOf(selected);
  if (i >= 0 && i + 1 < candidates.length) return candidates[i + 1];
  if (i >= 0) return candidates[i];
  return candidates[0] ?? hit;
}

/**
 * What the object panel says about moving an object: its lease and a hint.
 * @param {object} o
 * @param {string} o.role this user's role
 * @param {string} o.cls the object's class
 * @param {boolean} o.allowed whether the role may move the class
 * @param {{holder_name: string} | null} o.blocking a lease of someone else's in the way
 * @param {boolean} o.own whether this user holds the object's lease
 * @param {{allowed: boolean, text: string | null, from: string | null} | null} [o.profile] what
 *   the protection profiles say of moving it (protection.js `profileVerdict`)
 * @param {string} [o.name] the object's name (to say whose profile protects it)
 * @returns {{lease: string, blocked: boolean, hint: string}}
 */
export function moveHint({ role, cls, allowed, blocking, own, profile = null, name = null }) {
  let hint;
  const protectedBy = profile && !profile.allowed;
  if (!allowed) {
    hint = role === 'viewer' ? 'You joined as a viewer: you can look, not move.' : `${cls} is moved by designers; your role is ${role}.`;
  } else if (protectedBy) {
    hint = `Protected: only ${profile.text} may move it${profile.from && profile.from !== name ? ` (the profile of ${profile.from})` : ''}.`;
  } else if (blocking) {
    hint = `Held by ${blocking.holder_name}: you cannot move it until they let go.`;
  } else {
    hint = 'Drag the gizmo to move it (T: move, R: rotate).';
  }
  return {
    lease: blocking ? `held by ${blocking.holder_name}` : own ? 'held by you' : 'free',
    blocked: !!blocking || !allowed || !!protectedBy,
    hint,
  };
}

/**
 * The documentation URL of object `name` under `base`: its library component's page
 * (`docs/component/ID/`) for an instance, else the project's `docs/NAME`.
 */
export function objectDocs(base, name, component) {
  return component ? `${base}docs/component/${encodeURIComponent(component)}/` : `${base}docs/${encodeURIComponent(name)}`;
}

/** The CSS-pixel rectangle {x, y, width, height} that `box` projects to, or null when empty. */
export function screenRect(box, camera, width, height) {
  if (box.isEmpty()) return null;
  let x0 = Infinity;
  let y0 = Infinity;
  let x1 = -Infinity;
  let y1 = -Infinity;
  for (let i = 0; i < 8; i++) {
    const p = new THREE.Vector3(i & 1 ? box.max.x : box.min.x, i & 2 ? box.max.y : box.min.y, i & 4 ? box.max.z : box.min.z);
    p.project(camera);
    const x = ((p.x + 1) / 2) * width;
    const y = ((1 - p.y) / 2) * height;
    x0 = Math.min(x0, x);
    y0 = Math.min(y0, y);
    x1 = Math.max(x1, x);
    y1 = Math.max(y1, y);
  }
  return { x: x0, y: y0, width: x1 - x0, height: y1 - y0 };
}

/** The selected object, picked by clicks on the canvas. */
export class Selection {
  /**
   * @param {object} o
   * @param {import('three').Camera} o.camera
   * @param {HTMLElement} o.dom the canvas clicked on
   * @param {import('three').Scene} o.scene where the selection box is drawn
   * @param {import('./world.js').World} o.world
   * @param {import('./session.js').Session} o.session
   * @param {import('./drag.js').Drag} o.drag whose gizmo goes on the selected object
   * @param {(info: object | null) => void} o.showObject renders the object panel
   * @param {string} [o.base] the project's base path (`/` or `/p/NAME/`, project.js)
   * @param {(ndc: number[]) => boolean} [o.claimClick] a click at `ndc` (normalised device
   *   coordinates) is someone else's (a placement armed): true, and it selects nothing
   * @param {(name: string) => boolean} [o.pickable] whether a mesh's object may be picked (not
   *   hidden or locked in this view): the others let the click through
   */
  constructor({ camera, dom, scene, world, session, drag, showObject, base = '/', claimClick = () => false, pickable = () => true }) {
    this.base = base;
    this.world = world;
    this.session = session;
    this.drag = drag;
    this.showObject = showObject;
    /** The selected object's name, or null. */
    this.selected = null;
    this.box = new THREE.Box3Helper(new THREE.Box3(), 0x66b3ff);
    this.box.visible = false;
    scene.add(this.box);

    const raycaster = new THREE.Raycaster();
    let downAt = null;
    dom.addEventListener('pointerdown', (e) => {
      downAt = [e.clientX, e.clientY];
    });
    dom.addEventListener('pointerup', (e) => {
      if (!downAt || e.button !== 0) return;
      const moved = Math.hypot(e.clientX - downAt[0], e.clientY - downAt[1]);
      downAt = null;
      if (moved > CLICK_SLOP_PX || drag.engaged) return;
      const rect = dom.getBoundingClientRect();
      const ndc = new THREE.Vector2(((e.clientX - rect.left) / rect.width) * 2 - 1, -((e.clientY - rect.top) / rect.height) * 2 + 1);
      if (claimClick([ndc.x, ndc.y])) return;
      raycaster.setFromCamera(ndc, camera);
      const hits = raycaster.intersectObjects(world.pickMeshes(pickable), false);
      if (!hits.length) {
        this.select(null);
        return;
      }
      this.select(this.pickTarget(hits[0].object.userData.object));
    });
  }

  /** The object a click on `hitName`'s mesh selects (see `pickTarget`). */
  pickTarget(hitName) {
    const chain = this.world.ancestry(hitName).filter((n) => {
      const node = this.world.nodes.get(n);
      return node && node.parent != null;
    });
    return pickTarget(chain.reverse(), this.selected, hitName);
  }

  /** Selects `name` (null, or an unknown object: nothing). */
  select(name) {
    this.selected = name && this.world.nodes.has(name) ? name : null;
    this.refresh();
  }

  /** Brings the gizmo, the box and the object panel up to date with the session. */
  refresh() {
    const name = this.selected;
    const { world, session } = this;
    if (!name) {
      this.drag.grip(null);
      this.box.visible = false;
      this.showObject(null);
      return;
    }
    const node = world.nodes.get(name);
    const cls = session.objects.get(name)?.class ?? node?.cls ?? 'furniture';
    const blocking = session.blockingLease(name);
    const own = [...session.leases.values()].some((l) => l.holder === session.user && l.object === name);
    const allowed = canMove(session.role, cls);
    const profile = sessionVerdict(session, name, 'move');
    // A hinged or sliding part is operated (dragged on itself: mechanism.js), not moved.
    const joint = session.objects.get(name)?.joint;
    const operated = !!joint && DRIVEN.has(joint.kind);
    this.drag.grip(allowed && profile.allowed && !blocking && node && !operated ? node.pivot : null);
    const materials = new Set();
    if (node) {
      node.pivot.traverse((o) => {
        if (o.isMesh) {
          const m = world.shapeMaterials.get(o.userData.object);
          if (m) materials.add(m);
        }
      });
    }
    this.showObject({
      name,
      cls,
      path: world.ancestry(name).reverse().join(' › '),
      materials: [...materials],
      ...moveHint({ role: session.role, cls, allowed, blocking, own, profile, name }),
      ...(operated ? { hint: `Drag it to operate its ${joint.kind} (${joint.limits[0]} to ${joint.limits[1]} ${joint.kind === 'hinge' ? '°' : 'm'}).` } : {}),
      docs: objectDocs(this.base, name, componentOf(session.objects, name)),
    });
    this.updateBox();
  }

  /** Fits the box to the selected object's bounds (after it moved). */
  updateBox() {
    if (!this.selected) return;
    const bounds = this.world.boundsOf(this.selected);
    this.box.visible = !bounds.isEmpty();
    this.box.box.copy(bounds);
  }
}
