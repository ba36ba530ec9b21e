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
