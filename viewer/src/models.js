// Library components' models, as `GET api/library/{id}/scene` gives them (viewer/SERVER_API.md:
// `/api/scene`'s JSON, in the component's own frame, +Y up, its footprint centre at the
// origin): fetched once per id, made into one three.js geometry (positions, normals and the
// reflectance as vertex colours), with their bounds. The library drag's ghost, the placement's
// footprint and the thumbnails use them.
import * as THREE from 'three';

/** The bounds {min, max} ([x, y, z]) of a component scene payload's triangles, or null. */
export function payloadBounds(payload) {
  const min = [Infinity, Infinity, Infinity];
  const max = [-Infinity, -Infinity, -Infinity];
  let any = false;
  for (const o of (payload && Array.isArray(payload.objects) ? payload.objects : [])) {
    const p = Array.isArray(o.positions) ? o.positions : [];
    for (let i = 0; i + 2 < p.length; i += 3) {
      for (let k = 0; k < 3; k++) {
        const v = p[i + k];
        if (!Number.isFinite(v)) continue;
        any = true;
        if (v < min[k]) min[k] = v;
        if (v > max[k]) max[k] = v;
      }
    }
  }
  return any ? { min, max } : null;
}

/**
 * One geometry of every object of a component scene payload: positions, normals, and the
 * reflectance as the vertex colour (grey where missing). Objects whose arrays disagree are
 * left out.
 */
export function payloadGeometry(payload) {
  const pos = [];
  const nor = [];
  const col = [];
  for (const o of (payload && Array.isArray(payload.objects) ? payload.objects : [])) {
    const n = Math.floor((o.positions?.length ?? 0) / 3);
    if (!n || o.normals?.length !== 3 * n) continue;
    pos.push(...o.positions);
    nor.push(...o.normals);
    if (Array.isArray(o.reflectance) && o.reflectance.length === 3 * n) col.push(...o.reflectance);
    else for (let i = 0; i < n; i++) col.push(0.7, 0.7, 0.7);
  }
  const g = new THREE.BufferGeometry();
  g.setAttribute('position', new THREE.Float32BufferAttribute(pos, 3));
  g.setAttribute('normal', new THREE.Float32BufferAttribute(nor, 3));
  g.setAttribute('color', new THREE.Float32BufferAttribute(col, 3));
  g.computeBoundingBox();
  g.computeBoundingSphere();
  return g;
}

/** The models of the library's components, fetched once each. */
export class ComponentModels {
  /** @param {string} base the project's base path (`/` or `/p/NAME/`) */
  constructor(base) {
    this.base = base;
    /** id → Promise<{geometry, bounds}> */
    this.loads = new Map();
    /** id → {min, max}, once loaded */
    this.bounds = new Map();
  }

  /** Component `id`'s model: resolves with {geometry, bounds} (bounds null for an empty model). */
  load(id) {
    let p = this.loads.get(id);
    if (!p) {
      p = fetch(`${this.base}api/library/${encodeURIComponent(id)}/scene`)
        .then((r) => {
          if (!r.ok) throw new Error(`${id}'s model: HTTP ${r.status}`);
          return r.json();
        })
        .then((payload) => {
          const bounds = payloadBounds(payload);
          if (bounds) this.bounds.set(id, bounds);
          return { geometry: payloadGeometry(payload), bounds };
        });
      p.catch(() => this.loads.delete(id)); // a failure may be tried again
      this.loads.set(id, p);
    }
    return p;
  }

  /** Component `id`'s model bounds in its own frame, when loaded, else null. */
  boundsOf(id) {
    return this.bounds.get(id) ?? null;
  }
}
