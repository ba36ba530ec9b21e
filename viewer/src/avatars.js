// Other users' avatars (the paper's §2.1 "clones"): a body in the user's colour standing
// under their eye, a cone pointing where they look, and their name above.
import * as THREE from 'three';

const EYE_HEIGHT = 1.6; // metres above the feet when the pose does not say

function label(text, colour) {
  const canvas = document.createElement('canvas');
  const ctx = canvas.getContext('2d');
  const font = '600 40px system-ui, sans-serif';
  ctx.font = font;
  const w = Math.ceil(ctx.measureText(text).width) + 32;
  canvas.width = w;
  canvas.height = 64;
  ctx.font = font;
  ctx.fillStyle = 'rgba(20,20,28,0.75)';
  ctx.fillRect(0, 0, w, 64);
  ctx.fillStyle = colour;
  ctx.fillRect(0, 58, w, 6);
  ctx.fillStyle = '#fff';
  ctx.textBaseline = 'middle';
  ctx.fillText(text, 16, 30);
  const tex = new THREE.CanvasTexture(canvas);
  tex.colorSpace = THREE.SRGBColorSpace;
  const sprite = new THREE.Sprite(new THREE.SpriteMaterial({ map: tex, depthTest: false }));
  sprite.scale.set((0.25 * w) / 64, 0.25, 1);
  sprite.renderOrder = 10;
  return sprite;
}

function safeColour(c) {
  return /^#[0-9a-fA-F]{6}$/.test(c || '') ? c : '#888888';
}

/** The avatars of every present user but oneself. */
export class Avatars {
  constructor(scene) {
    this.scene = scene;
    this.group = new THREE.Group();
    this.group.name = 'avatars';
    scene.add(this.group);
    this.avatars = new Map(); // user id -> {root, head, body, name}
  }

  /** Adds, updates or removes avatars to match `users` (Map id -> avatar), skipping `self`. */
  sync(users, self) {
    for (const [id, a] of users) {
      if (id === self) continue;
      if (!this.avatars.has(id)) this.add(a);
      if (a.camera) this.setPose(id, a.camera);
    }
    for (const id of [...this.avatars.keys()]) {
      if (!users.has(id) || id === self) this.remove(id);
    }
  }

  add(a) {
    const colour = safeColour(a.colour);
    const material = new THREE.MeshBasicMaterial({ color: colour });
    const root = new THREE.Group();
    root.name = `avatar ${a.name}`;
    // The head frame carries the pose: at the eye, looking down −Z (the VRML and three.js
    // camera convention).
    const head = new THREE.Group();
    const skull = new THREE.Mesh(new THREE.SphereGeometry(0.12, 16, 12), material);
    head.add(skull);
    const cone = new THREE.Mesh(new THREE.ConeGeometry(0.07, 0.3, 16), new THREE.MeshBasicMaterial({ color: colour, transparent: true, opacity: 0.8 }));
    cone.rotation.x = -Math.PI / 2; // the cone's apex (+Y) now points along −Z
    cone.position.z = -0.25;
    head.add(cone);
    root.add(head);
    const body = new THREE.Mesh(new THREE.CylinderGeometry(0.18, 0.22, 1, 16), material);
    root.add(body);
    const tag = label(a.name, colour);
    root.add(tag);
    this.group.add(root);
    this.avatars.set(a.id, { root, head, body, tag, name: a.name });
  }

  remove(id) {
    const av = this.avatars.get(id);
    if (!av) return;
    av.root.removeFromParent();
    av.root.traverse((o) => {
      if (o.geometry) o.geometry.dispose();
      if (o.material) {
        if (o.material.map) o.material.map.dispose();
        o.material.dispose();
      }
    });
    this.avatars.delete(id);
  }

  /** Places an avatar at a camera pose {position, orientation}. */
  setPose(id, pose) {
    const av = this.avatars.get(id);
    if (!av || !pose) return;
    const [x, y, z] = pose.position;
    av.head.position.set(x, y, z);
    av.head.quaternion.fromArray(pose.orientation).normalize();
    // The body stands from the floor (eye height below the eye, at least 0.2 m) to the neck.
    const feet = y - EYE_HEIGHT;
    const height = Math.max(EYE_HEIGHT - 0.2, 0.2);
    av.body.scale.set(1, height, 1);
    av.body.position.set(x, feet + height / 2, z);
    av.tag.position.set(x, y + 0.35, z);
  }

  /** World position of a user's avatar head, or null. */
  positionOf(id) {
    const av = this.avatars.get(id);
    return av ? av.head.position.toArray() : null;
  }
}

/** Rotates the vector `v` by the unit quaternion `q` [x, y, z, w]. */
function rotate(q, v) {
  const [qx, qy, qz, qw] = q;
  const [vx, vy, vz] = v;
  // t = 2 q × v; v' = v + w t + q × t
  const tx = 2 * (qy * vz - qz * vy);
  const ty = 2 * (qz * vx - qx * vz);
  const tz = 2 * (qx * vy - qy * vx);
  return [vx + qw * tx + (qy * tz - qz * ty), vy + qw * ty + (qz * tx - qx * tz), vz + qw * tz + (qx * ty - qy * tx)];
}

/**
 * Where a newcomer's camera starts so that it is not inside another's avatar: `start`
 * [x, y, z] as is when every pose of `others` ({position, orientation}) is at least
 * `minDistance` away, otherwise moved sideways by `step` metres along the right vector of
 * the pose it is too near (its camera's +X, kept horizontal), again until clear (at most
 * `maxSteps` times). Pure: the viewer applies it before its first camera pose is sent.
 */
export function clearStart(start, others, { minDistance = 1, step = 1.2, maxSteps = 20 } = {}) {
  const p = [...start];
  const poses = others.filter((o) => o && Array.isArray(o.position) && o.position.length === 3);
  for (let i = 0; i < maxSteps; i++) {
    const near = poses.find((o) => Math.hypot(p[0] - o.position[0], p[1] - o.position[1], p[2] - o.position[2]) < minDistance);
    if (!near) return p;
    let r = Array.isArray(near.orientation) && near.orientation.length === 4 ? rotate(near.orientation, [1, 0, 0]) : [1, 0, 0];
    let len = Math.hypot(r[0], r[2]);
    if (!(len > 1e-6)) {
      r = [1, 0, 0];
      len = 1;
    }
    p[0] += (r[0] / len) * step;
    p[2] += (r[2] / len) * step;
  }
  return p;
}
