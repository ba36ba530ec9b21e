// The viewer's copy of the scene: one three.js node per named object, mirroring the
// session's object tree, with the radiosity-textured meshes of /api/scene under them.
//
// A node is two Object3Ds, so that a gizmo can drag it and the protocol's transform comes
// straight out of it. The VRML97 Transform (ISO/IEC 14772-1 §6.52) is
//   parent_from_local = T(t) · T(c) · R(r) · R(sr) · S(s) · R(sr)⁻¹ · T(−c)
// so the `pivot` holds position t + c and quaternion r (what TransformControls edits), and
// its child `inner` the fixed rest R(sr) · S(s) · R(sr)⁻¹ · T(−c). Children objects and
// meshes hang under `inner`.
import * as THREE from 'three';
import { createRadiosityMaterial } from './radiosity_material.js';
import { identityTransform } from './vrml.js';

function innerMatrix(tr) {
  const sr = new THREE.Quaternion().fromArray(tr.scale_orientation);
  const m = new THREE.Matrix4().makeRotationFromQuaternion(sr);
  m.multiply(new THREE.Matrix4().makeScale(tr.scale[0], tr.scale[1], tr.scale[2]));
  m.multiply(new THREE.Matrix4().makeRotationFromQuaternion(sr.clone().invert()));
  m.multiply(new THREE.Matrix4().makeTranslation(-tr.center[0], -tr.center[1], -tr.center[2]));
  return m;
}

/** The scene's objects and meshes in a three.js graph. */
export class World {
  /** @param {THREE.Object3D} root where the world hangs */
  constructor(root) {
    this.root = root;
    this.nodes = new Map(); // name -> {pivot, inner, transform, cls, parent}
    this.meshes = new Map(); // geometry object name -> Mesh
    this.materials = new Map(); // texture name -> ShaderMaterial (kept across rebuilds)
    this.shapeMaterials = new Map(); // shape object name -> material name (from the VRML)
    this.sceneRevision = -1;
    this.mismatches = 0;
  }

  /** Creates the nodes of `objects` ({name, parent, class}) with the VRML `transforms`. */
  buildNodes(objects, transforms) {
    for (const o of objects) this.ensureNode(o.name, o.parent, o.class, transforms.get(o.name));
    // Link in a second pass: the list need not put parents first.
    for (const o of objects) this.attach(o.name, o.parent);
    this.root.updateMatrixWorld(true);
  }

  ensureNode(name, parent, cls, transform) {
    let node = this.nodes.get(name);
    if (!node) {
      const pivot = new THREE.Object3D();
      pivot.name = name;
      const inner = new THREE.Object3D();
      inner.matrixAutoUpdate = false;
      pivot.add(inner);
      node = { name, pivot, inner, transform: identityTransform(), cls: cls || 'furniture', parent: parent ?? null };
      pivot.userData.node = node;
      this.nodes.set(name, node);
      this.root.add(pivot);
    }
    if (cls) node.cls = cls;
    if (parent !== undefined) node.parent = parent;
    this.setTransform(name, transform || identityTransform());
    return node;
  }

  attach(name, parent) {
    const node = this.nodes.get(name);
    const p = parent != null ? this.nodes.get(parent) : null;
    const target = p ? p.inner : this.root;
    if (node && node.pivot.parent !== target) target.add(node.pivot);
  }

  /** Sets an object's local transform (the protocol's form); its subtree follows. */
  setTransform(name, tr) {
    const node = this.nodes.get(name);
    if (!node) return false;
    node.transform = {
      translation: tr.translation.slice(),
      rotation: tr.rotation.slice(),
      scale: tr.scale.slice(),
      scale_orientation: tr.scale_orientation.slice(),
      center: tr.center.slice(),
    };
    node.pivot.position.set(
      tr.translation[0] + tr.center[0],
      tr.translation[1] + tr.center[1],
      tr.translation[2] + tr.center[2],
    );
    node.pivot.quaternion.fromArray(tr.rotation).normalize();
    node.inner.matrix.copy(innerMatrix(tr));
    node.pivot.updateMatrixWorld(true);
    return true;
  }

  /** An object's local transform as the pivot now holds it (after a gizmo drag, say). */
  transformOf(name) {
    const node = this.nodes.get(name);
    if (!node) return null;
    const c = node.transform.center;
    const p = node.pivot.position;
    const q = node.pivot.quaternion.clone().normalize();
    return {
      translation: [p.x - c[0], p.y - c[1], p.z - c[2]],
      rotation: [q.x, q.y, q.z, q.w],
      scale: node.transform.scale.slice(),
      scale_orientation: node.transform.scale_orientation.slice(),
      center: c.slice(),
    };
  }

  /**
   * Removes objects (and their subtrees' nodes and meshes). Their materials stay (by texture
   * name: an object that comes back shows its texture at once), untinted.
   */
  remove(names) {
    for (const name of names) {
      const node = this.nodes.get(name);
      if (!node) continue;
      node.pivot.removeFromParent();
      node.pivot.traverse((o) => {
        if (o.userData.node) this.nodes.delete(o.userData.node.name);
        if (o.isMesh) {
          this.meshes.delete(o.userData.object);
          o.geometry.dispose();
          o.material.uniforms?.highlight?.value.set(0x000000);
        }
      });
    }
  }

  /**
   * Replaces the meshes with those of an /api/scene payload (viewer/SERVER_API.md):
   * world-space triangles, brought into their node's frame so that moving an ancestor
   * moves them.
   */
  setGeometry(payload) {
    for (const mesh of this.meshes.values()) {
      mesh.removeFromParent();
      mesh.geometry.dispose();
    }
    this.meshes.clear();
    this.mismatches = 0;
    this.root.updateMatrixWorld(true);
    const serverWorld = new THREE.Matrix4();
    for (const o of payload.objects) {
      let node = this.nodes.get(o.name);
      if (!node) {
        node = this.ensureNode(o.name, o.parent ?? null, null, null);
        this.attach(o.name, o.parent ?? null);
        node.pivot.updateMatrixWorld(true);
      }
      const n = Math.floor(o.positions.length / 3);
      if (n === 0 || o.normals.length !== 3 * n || o.uvs.length !== 2 * n) {
        console.warn(`provis: object '${o.name}' has inconsistent geometry arrays; skipped`);
        continue;
      }
      const localFromWorld = node.inner.matrixWorld.clone().invert();
      if (Array.isArray(o.world) && o.world.length === 16) {
        serverWorld.fromArray(o.world);
        const d = serverWorld.elements.reduce((m, v, i) => Math.max(m, Math.abs(v - node.inner.matrixWorld.elements[i])), 0);
        if (d > 1e-3) {
          this.mismatches++;
          console.warn(`provis: world matrix of '${o.name}' differs from the server's by ${d.toFixed(4)}`);
        }
      }
      const geometry = new THREE.BufferGeometry();
      geometry.setAttribute('position', new THREE.Float32BufferAttribute(o.positions, 3));
      geometry.setAttribute('normal', new THREE.Float32BufferAttribute(o.normals, 3));
      geometry.setAttribute('uv', new THREE.Float32BufferAttribute(o.uvs, 2));
      geometry.setAttribute('reflectance', new THREE.Float32BufferAttribute(fill(o.reflectance, n, 0.8), 3));
      geometry.setAttribute('exitance', new THREE.Float32BufferAttribute(fill(o.exitance, n, 0), 3));
      geometry.applyMatrix4(localFromWorld);
      geometry.computeBoundingBox();
      geometry.computeBoundingSphere();
      const texName = o.texture || o.name;
      let material = this.materials.get(texName);
      if (!material) {
        material = createRadiosityMaterial();
        this.materials.set(texName, material);
      }
      const mesh = new THREE.Mesh(geometry, material);
      mesh.name = `${o.name} (mesh)`;
      mesh.userData.object = o.name;
      mesh.userData.texture = texName;
      node.inner.add(mesh);
      this.meshes.set(o.name, mesh);
    }
    this.sceneRevision = payload.scene_revision;
    this.root.updateMatrixWorld(true);
  }

  /**
   * The meshes a pointer may hit: drawn (not hidden in this view) and whose object passes
   * `pickable` (not locked in this view).
   * @param {(name: string) => boolean} [pickable]
   */
  pickMeshes(pickable = () => true) {
    return [...this.meshes.values()].filter((m) => m.visible && pickable(m.userData.object));
  }

  /** The names from `name` up to the root, `name` first. */
  ancestry(name) {
    const out = [];
    let n = name;
    for (let guard = 0; n != null && guard < 10000; guard++) {
      out.push(n);
      const node = this.nodes.get(n);
      n = node ? node.parent : null;
    }
    return out;
  }

  /** World-space bounding box of an object and its subtree (empty when it has no mesh). */
  boundsOf(name) {
    const node = this.nodes.get(name);
    const box = new THREE.Box3();
    if (node) {
      node.pivot.updateMatrixWorld(true);
      node.pivot.traverse((o) => {
        if (o.isMesh) box.expandByObject(o);
      });
    }
    return box;
  }

  /** World-space bounds of everything. */
  bounds() {
    const box = new THREE.Box3();
    for (const mesh of this.meshes.values()) box.expandByObject(mesh);
    return box;
  }

  /** Tints an object's meshes (selection, leases); `colour` null clears. */
  tint(name, colour) {
    const node = this.nodes.get(name);
    if (!node) return;
    node.pivot.traverse((o) => {
      if (o.isMesh) o.material.uniforms.highlight.value.set(colour ?? 0x000000);
    });
  }
}

function fill(values, n, dflt) {
  if (Array.isArray(values) && values.length === 3 * n) return values;
  return new Array(3 * n).fill(dflt);
}

/**
 * The starting camera of a scene without a Viewpoint, from its bounds `min`, `max` ([x, y, z],
 * Y up): {position, target}. A room (at least 2 m high and 2 m across) is seen from inside,
 * at eye height (1.6 m above its floor, or 60 % of its height when lower), a tenth of its
 * length in from one end of its longest horizontal extent, looking across it to the other
 * end, so that it does not open facing an outside wall. Anything smaller is seen from
 * outside, from above and to the side, as a whole.
 */
export function frameBounds(min, max) {
  const size = [max[0] - min[0], max[1] - min[1], max[2] - min[2]];
  const centre = [(min[0] + max[0]) / 2, (min[1] + max[1]) / 2, (min[2] + max[2]) / 2];
  const long = size[0] >= size[2] ? 0 : 2; // the longest horizontal axis
  if (size[1] >= 2 && size[long] >= 2) {
    const eye = min[1] + Math.min(1.6, 0.6 * size[1]);
    const inset = Math.max(0.1 * size[long], Math.min(0.3, size[long] / 4));
    const position = [centre[0], eye, centre[2]];
    const target = [centre[0], eye - 0.25, centre[2]];
    position[long] = min[long] + inset;
    target[long] = max[long] - inset;
    return { position, target };
  }
  const r = Math.hypot(size[0], size[1], size[2]) || 1;
  return { position: [centre[0] + r * 0.4, centre[1] + r * 0.3, centre[2] + r * 0.6], target: centre };
}
