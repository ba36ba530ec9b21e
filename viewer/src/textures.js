// Radiosity textures, fetched live: the server announces `texture` events carrying only a
// logical name and a version (the paper's §3.1.2); the pixels are at
// /textures/{name}/{version} (under the project's base path, project.js). One fetch at a
// time per name; versions announced meanwhile are skipped to the latest. The viewer's one table of the latest version per name is
// here (`Textures.latest`): the session's snapshot and its `texture` events announce them.
import { DataUtils } from 'three';
import { decodeTexture } from './radiosity_material.js';

/** The displayed radiosity textures, by logical name. */
export class Textures {
  /**
   * @param {(name: string) => import('three').ShaderMaterial | undefined} materialOf
   * @param {boolean} floatLinear whether float32 textures can be filtered linearly
   * @param {string} [base] the project's base path (`/` or `/p/NAME/`, project.js)
   */
  constructor(materialOf, floatLinear, base = '/') {
    this.materialOf = materialOf;
    this.floatLinear = floatLinear;
    this.base = base;
    /** The newest version announced, by name. */
    this.latest = new Map();
    this.shown = new Map(); // name -> version displayed
    this.textures = new Map(); // name -> DataTexture
    this.busy = new Set();
    this.failures = 0;
    this.onChange = () => {};
  }

  /** The server has `version` of `name`. */
  announce(name, version) {
    if ((this.latest.get(name) ?? -1) >= version) return;
    this.latest.set(name, version);
    if (!this.busy.has(name)) this.pump(name);
  }

  /**
   * The versions of a new snapshot (a connection that could not resume): they replace the
   * table, since a restarted server need not continue the old run's numbers; a version
   * shown that differs is fetched again. The textures shown stay until their replacements
   * arrive.
   * @param {Record<string, number>} versions
   */
  resync(versions) {
    const next = new Map(Object.entries(versions));
    for (const name of [...this.latest.keys()]) if (!next.has(name)) this.latest.delete(name);
    for (const [name, version] of next) {
      this.latest.set(name, version);
      if (this.shown.has(name) && this.shown.get(name) !== version) this.shown.delete(name);
      if (!this.busy.has(name)) this.pump(name);
    }
  }

  async pump(name) {
    this.busy.add(name);
    try {
      while ((this.shown.get(name) ?? -1) < this.latest.get(name)) {
        const version = this.latest.get(name);
        let response;
        try {
          response = await fetch(`${this.base}textures/${encodeURIComponent(name)}/${version}`);
        } catch (e) {
          this.failures++;
          console.warn(`provis: texture ${name}/${version}: ${e}`);
          break;
        }
        if (!response.ok) {
          // 404: the version was dropped already (only the last few are kept); a newer
          // one is announced or will be.
          this.failures++;
          console.warn(`provis: texture ${name}/${version}: HTTP ${response.status}`);
          if (this.latest.get(name) === version) break;
          continue;
        }
        const buffer = await response.arrayBuffer();
        let tex;
        try {
          tex = decodeTexture(buffer, this.floatLinear);
        } catch (e) {
          this.failures++;
          console.warn(`provis: texture ${name}/${version}: ${e.message}`);
          break;
        }
        const old = this.textures.get(name);
        this.textures.set(name, tex);
        this.shown.set(name, version);
        this.apply(name);
        if (old) old.dispose();
        this.onChange(name, version);
      }
    } finally {
      this.busy.delete(name);
    }
  }

  /** Gives `name`'s material its texture (after the meshes were rebuilt, say). */
  apply(name) {
    const material = this.materialOf(name);
    const tex = this.textures.get(name);
    if (!material) return;
    material.uniforms.map.value = tex || null;
    material.uniforms.hasMap.value = !!tex;
  }

  applyAll(names) {
    for (const name of names) this.apply(name);
  }

  /**
   * The luminances (cd/m²: the Rec. 709 luminance of the radiosity B over π) of the texels
   * shown, about `limit` of them evenly taken over every atlas (float32 or half-float data),
   * but those of the names `skip` leaves out.
   * @param {number} [limit]
   * @param {(name: string) => boolean} [skip]
   * @returns {Float32Array}
   */
  luminances(limit = 200000, skip = () => false) {
    const kept = [...this.textures].filter(([name]) => !skip(name)).map(([, tex]) => tex);
    let total = 0;
    for (const tex of kept) total += tex.image.width * tex.image.height;
    const stride = Math.max(1, Math.ceil(total / limit));
    const out = [];
    for (const tex of kept) {
      const d = tex.image.data;
      const half = d instanceof Uint16Array;
      const at = (k) => (half ? DataUtils.fromHalfFloat(d[k]) : d[k]);
      for (let i = 0; i < d.length / 4; i += stride) {
        out.push((0.2126 * at(4 * i) + 0.7152 * at(4 * i + 1) + 0.0722 * at(4 * i + 2)) / Math.PI);
      }
    }
    return Float32Array.from(out);
  }

  /** Versions displayed, by name. */
  versions() {
    return Object.fromEntries(this.shown);
  }

  /** How many announced textures show their latest version, of how many announced. */
  progress() {
    let current = 0;
    for (const [name, version] of this.latest) if ((this.shown.get(name) ?? -1) >= version) current++;
    return { current, announced: this.latest.size };
  }
}
