// The library panel's thumbnails: each component's model (models.js) rendered in the browser
// by one shared offscreen three.js renderer, from a fixed three-quarter view framed on the
// model's bounds, kept per id as a PNG data URL. Lazy and a few at a time: the panel shows its
// rows at once and the images come as their models arrive.
import * as THREE from 'three';

/** The thumbnails' side (CSS px; rendered at twice that). */
export const THUMB_SIZE = 48;
/** Models fetched and drawn at the same time. */
export const THUMB_CONCURRENCY = 3;
/** The camera's field of view (degrees) and direction from the model's centre (a 3/4 view from its +Z side, above). */
const FOV = 30;
const VIEW_DIR = [0.62, 0.5, 0.9];

/**
 * The camera of a thumbnail: {position, target, near, far}, looking along −VIEW_DIR at the
 * centre of the bounds {min, max}, far enough back for their bounding sphere to fit the
 * `fovDeg` view (with a 5 % margin).
 */
export function thumbnailView(bounds, fovDeg = FOV) {
  const { min, max } = bounds;
  const target = [0, 1, 2].map((i) => (min[i] + max[i]) / 2);
  const radius = Math.max(Math.hypot(max[0] - min[0], max[1] - min[1], max[2] - min[2]) / 2, 0.01);
  const distance = (1.05 * radius) / Math.sin(THREE.MathUtils.degToRad(fovDeg) / 2);
  const len = Math.hypot(...VIEW_DIR);
  const position = target.map((c, i) => c + (VIEW_DIR[i] / len) * distance);
  return { position, target, near: Math.max(distance - 2 * radius, distance / 100), far: distance + 2 * radius };
}

/** The thumbnails of the library's components, rendered on demand and cached by id. */
export class Thumbnails {
  /** @param {import('./models.js').ComponentModels} models */
  constructor(models, size = THUMB_SIZE) {
    this.models = models;
    this.size = size;
    /** id → data URL, once rendered */
    this.urls = new Map();
    /** id → Promise<data URL> */
    this.pending = new Map();
    this.queue = [];
    this.running = 0;
    this.renderer = null; // made at the first thumbnail
  }

  /** Component `id`'s thumbnail if rendered, else null. */
  cached(id) {
    return this.urls.get(id) ?? null;
  }

  /** Component `id`'s thumbnail (a PNG data URL): queued, a few at a time. */
  get(id) {
    if (this.urls.has(id)) return Promise.resolve(this.urls.get(id));
    let p = this.pending.get(id);
    if (!p) {
      p = new Promise((resolve, reject) => this.queue.push({ id, resolve, reject }));
      p.catch(() => this.pending.delete(id));
      this.pending.set(id, p);
      this.pump();
    }
    return p;
  }

  pump() {
    while (this.running < THUMB_CONCURRENCY && this.queue.length) {
      const job = this.queue.shift();
      this.running++;
      this.models
        .load(job.id)
        .then(({ geometry, bounds }) => {
          if (!bounds) throw new Error(`${job.id} has no geometry`);
          const url = this.draw(geometry, bounds);
          this.urls.set(job.id, url);
          job.resolve(url);
        })
        .catch((e) => job.reject(e))
        .finally(() => {
          this.running--;
          this.pump();
        });
    }
  }

  /** Renders one model with the shared renderer; returns the PNG data URL. */
  draw(geometry, bounds) {
    if (!this.renderer) {
      const px = this.size * 2;
      this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
      this.renderer.setPixelRatio(1);
      this.renderer.setSize(px, px, false);
      this.scene = new THREE.Scene();
      this.scene.background = new THREE.Color(0x1b1d22);
      this.scene.add(new THREE.HemisphereLight(0xffffff, 0x445066, 1.6));
      const sun = new THREE.DirectionalLight(0xffffff, 2.2);
      sun.position.set(0.5, 1, 0.8);
      this.scene.add(sun);
      this.camera = new THREE.PerspectiveCamera(FOV, 1, 0.01, 100);
      this.mesh = new THREE.Mesh(new THREE.BufferGeometry(), new THREE.MeshLambertMaterial({ vertexColors: true, side: THREE.DoubleSide }));
      this.scene.add(this.mesh);
    }
    const v = thumbnailView(bounds, FOV);
    this.camera.position.fromArray(v.position);
    this.camera.near = v.near;
    this.camera.far = v.far;
    this.camera.updateProjectionMatrix();
    this.camera.lookAt(new THREE.Vector3().fromArray(v.target));
    this.mesh.geometry = geometry;
    this.renderer.render(this.scene, this.camera);
    return this.renderer.domElement.toDataURL('image/png');
  }
}
