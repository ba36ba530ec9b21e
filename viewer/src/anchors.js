// Anchor-to-anchor snapping while the gizmo drags an instance: when one of its component's
// anchors (library/README.md; from `/api/library`) comes within 0.1 m of a compatible anchor
// of another instance — the two accept a link of the same kind — the drag's position snaps
// so that they coincide, and the status line names them; after the release, an `attach` of
// the two is offered. The matching (`anchorSnap`) is pure, for the unit tests.
import * as THREE from 'three';
import { componentOf } from './library.js';

/** Anchors closer than this (m) snap together. */
export const SNAP_DISTANCE = 0.1;

/** The link kinds an anchor of the library accepts (`links[].kind`). */
export function linkKinds(anchor) {
  return new Set((Array.isArray(anchor?.links) ? anchor.links : []).map((l) => l && l.kind).filter((k) => typeof k === 'string'));
}

/**
 * The snap of a dragged instance's anchors onto the others': the closest pair within `max`
 * (metres, world) whose link kinds share one, or null.
 * @param {Array<{name: string, position: number[], kinds: Set<string>}>} moving the dragged
 *   instance's anchors, world positions
 * @param {Array<{object: string, name: string, position: number[], kinds: Set<string>}>} others
 * @returns {{anchor: string, object: string, to: string, kind: string, distance: number, offset: number[]} | null}
 *   `offset`: what the drag's position moves by (world) for the anchors to coincide
 */
export function anchorSnap(moving, others, max = SNAP_DISTANCE) {
  let best = null;
  for (const a of moving) {
    for (const b of others) {
      const kind = [...a.kinds].find((k) => b.kinds.has(k));
      if (!kind) continue;
      const offset = [0, 1, 2].map((i) => b.position[i] - a.position[i]);
      const distance = Math.hypot(...offset);
      if (distance > max || (best && distance >= best.distance)) continue;
      best = { anchor: a.name, object: b.object, to: b.name, kind, distance, offset };
    }
  }
  return best;
}

/** The instances' anchors in the 3D view, and the snap of a dragged one. */
export class AnchorSnapper {
  /**
   * @param {import('./world.js').World} world
   * @param {import('./session.js').Session} session
   * @param {(id: string) => object | null} component the library's entry for a component id
   */
  constructor(world, session, component) {
    this.world = world;
    this.session = session;
    this.component = component;
  }

  /**
   * The anchors of instance `name` (it, or its only child, carries `component`) in world
   * coordinates: [{name, position, kinds}], the moving parts' own anchors (`part`) left out.
   */
  anchorsOf(name) {
    const objects = this.session.objects;
    const id = componentOf(objects, name);
    const entry = id ? this.component(id) : null;
    if (!entry || !Array.isArray(entry.anchors)) return [];
    // The model's frame: the object carrying the key (the instance's group holds it).
    let model = name;
    if (typeof objects.get(name)?.component !== 'string') {
      for (const o of objects.values()) if (o.parent === name && typeof o.component === 'string') model = o.name;
    }
    const node = this.world.nodes.get(model);
    if (!node) return [];
    node.inner.updateMatrixWorld(true);
    const out = [];
    for (const a of entry.anchors) {
      if (!a || a.part || !Array.isArray(a.position)) continue;
      const p = new THREE.Vector3().fromArray(a.position).applyMatrix4(node.inner.matrixWorld);
      out.push({ name: a.name, position: p.toArray(), kinds: linkKinds(a) });
    }
    return out;
  }

  /**
   * The snap of `name` (being dragged) onto another instance: the others are every instance
   * outside `name`'s subtree (what holds it counts: a lamp snaps to the desk it stands on),
   * but the group of `name`'s own instance.
   */
  snap(name) {
    const moving = this.anchorsOf(name);
    if (!moving.length) return null;
    const world = this.world;
    const objects = this.session.objects;
    const others = [];
    const own = objects.get(name);
    const ownGroup = own && typeof own.component === 'string' && componentOf(objects, own.parent) === own.component ? own.parent : null;
    for (const o of objects.values()) {
      if (o.name === ownGroup || world.ancestry(o.name).includes(name)) continue;
      // An instance is the group an add-component made (its model inside) or a model alone.
      const parent = objects.get(o.parent);
      if (typeof o.component === 'string' && parent && componentOf(objects, parent.name) === o.component) continue;
      for (const a of this.anchorsOf(o.name)) others.push({ object: o.name, ...a });
    }
    return anchorSnap(moving, others);
  }
}
