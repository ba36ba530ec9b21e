// Radiosity textures, fetched live: the server announces `texture` events carrying only a
// logical name and a version (the paper's §3.1.2); the pixels are at
// /textures/{name}/{version} (under the project's base path, project.js), in RGB9E5 (4
// bytes a texel; the loader converts them exactly to RGBA half floats for the upload, or
// they go up as they come: `halfFloats`). One fetch at a time per name;
// versions announced meanwhile are skipped to the latest. A texture held already is brought
// up to date by a delta (`?since=`: only the 16 × 16 blocks that changed), written into
// its texels and uploaded as sub-rectangles. The fetch and the parse run in a module worker
// (texture_worker.js, `workerLoader`); the uploads wait in a queue that the frame loop
// empties a budget of texels at a time (`flush`), so that no frame uploads much. A version
// counts as shown once all of it is uploaded. The viewer's one table of the latest version
// per name is here (`Textures.latest`): the session's snapshot and its `texture` events
// announce them.
import { Box2, DataTexture, DataUtils, Vector2 } from 'three';
import { makeTexture } from './radiosity_material.js';
import { applyRects, parseTexture, rgb9e5Value, texelElements, FORMAT_F16, FORMAT_F32, FORMAT_RGB9E5 } from './texture_codec.js';

/** Texels uploaded per frame at most (beyond one piece: a piece is never split further). */
export const UPLOAD_BUDGET = 1 << 18;

/**
 * Fetches and parses one texture URL in this thread: `{status, parsed}`, `{status}` for an
 * HTTP refusal, `{status, error}` when the fetch or the payload failed.
 * @param {string} url
 * @param {boolean} halfFloats float32 texels to half floats (texture_codec.js parseTexture)
 */
export async function fetchTexture(url, halfFloats) {
  let response;
  try {
    response = await fetch(url);
  } catch (e) {
    return { status: 0, error: String(e) };
  }
  if (!response.ok) return { status: response.status };
  try {
    const buffer = await response.arrayBuffer();
    return { status: response.status, bytes: buffer.byteLength, parsed: parseTexture(buffer, { halfFloats }) };
  } catch (e) {
    return { status: response.status, error: e.message };
  }
}

/**
 * A loader with `fetchTexture`'s answers, run by a module worker (texture_worker.js), the
 * texels transferred back; in this thread if the worker cannot run.
 */
export function workerLoader() {
  let worker = null;
  try {
    worker = new Worker(new URL('./texture_worker.js', import.meta.url), { type: 'module' });
  } catch (e) {
    console.warn(`provis: no texture worker (${e.message}): textures decoded on the main thread`);
  }
  const waiting = new Map();
  let next = 0;
  if (worker) {
    worker.onmessage = (e) => {
      const w = waiting.get(e.data.id);
      waiting.delete(e.data.id);
      if (w) w.resolve(e.data);
    };
    worker.onerror = (e) => {
      console.warn(`provis: the texture worker failed (${e.message}): textures decoded on the main thread`);
      worker = null;
      for (const w of waiting.values()) fetchTexture(w.url, w.halfFloats).then(w.resolve);
      waiting.clear();
    };
  }
  return (url, halfFloats) => {
    const absolute = new URL(url, location.href).href;
    if (!worker) return fetchTexture(absolute, halfFloats);
    return new Promise((resolve) => {
      const id = next++;
      waiting.set(id, { resolve, url: absolute, halfFloats });
      worker.postMessage({ id, url: absolute, halfFloats });
    });
  };
}

/** `[x, y, w, h]` cut into bands of whole rows of at most `budget` texels (one row at least). */
export function bands([x, y, w, h], budget) {
  const rows = Math.max(1, Math.floor(budget / w));
  const out = [];
  for (let r = y; r < y + h; r += rows) out.push([x, r, w, Math.min(rows, y + h - r)]);
  return out;
}

/** The displayed radiosity textures, by logical name. */
export class Textures {
  /**
   * @param {(name: string) => import('three').ShaderMaterial | undefined} materialOf
   * @param {boolean} floatLinear whether float32 textures can be filtered linearly (for `format: 'f32'`)
   * @param {string} [base] the project's base path (`/` or `/p/NAME/`, project.js)
   * @param {object} [o]
   * @param {import('three').WebGLRenderer} [o.renderer] uploads through it, `budget` texels
   *   a `flush`; without one (tests) every upload is left to three.js at once
   * @param {(url: string, halfFloats: boolean) => Promise<{status: number, parsed?: object, error?: string}>} [o.load]
   *   the fetch and parse (`fetchTexture`, `workerLoader()`)
   * @param {string} [o.format] the `?format=` asked: `rgb9e5` (default), `f16`, `f32`
   * @param {number} [o.budget] texels uploaded per `flush`
   * @param {boolean} [o.halfFloats] upload RGBA half floats (converted in the loader) rather
   *   than the format fetched; always for float32 without float32 linear filtering
   */
  constructor(materialOf, floatLinear, base = '/', { renderer = null, load = fetchTexture, format = 'rgb9e5', budget = UPLOAD_BUDGET, halfFloats = false } = {}) {
    this.materialOf = materialOf;
    this.floatLinear = floatLinear;
    this.base = base;
    this.renderer = renderer;
    this.load = load;
    this.format = format;
    this.budget = budget;
    this.halfFloats = halfFloats || (!floatLinear && format === 'f32');
    /** The newest version announced, by name. */
    this.latest = new Map();
    this.shown = new Map(); // name -> version displayed (all of it uploaded)
    this.textures = new Map(); // name -> DataTexture displayed
    this.held = new Map(); // name -> {tex, version}: the texels fetched last (maybe not all uploaded yet)
    this.queue = []; // uploads: {name, version, tex, rect: [x, y, w, h] | null (the whole, new)}
    this.queued = new Map(); // name -> uploads waiting
    this.busy = new Set();
    this.failures = 0;
    /** Figures: deltas and whole atlases taken, bytes fetched (the bodies), texels uploaded. */
    this.stats = { deltas: 0, full: 0, bytes: 0, texels: 0 };
    this.onChange = () => {};
    this.box = new Box2();
    this.at = new Vector2();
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
   * shown that differs is fetched again, whole. The textures shown stay until their
   * replacements arrive.
   * @param {Record<string, number>} versions
   */
  resync(versions) {
    const next = new Map(Object.entries(versions));
    for (const name of [...this.latest.keys()]) if (!next.has(name)) this.latest.delete(name);
    for (const [name, version] of next) {
      this.latest.set(name, version);
      if (this.held.has(name) && this.held.get(name).version !== version) {
        this.held.delete(name);
        this.shown.delete(name);
      }
      if (!this.busy.has(name)) this.pump(name);
    }
  }

  async pump(name) {
    this.busy.add(name);
    try {
      while ((this.held.get(name)?.version ?? -1) < this.latest.get(name)) {
        const version = this.latest.get(name);
        const since = this.held.get(name)?.version;
        const query = `?format=${this.format}${since != null && since < version ? `&since=${since}` : ''}`;
        const url = `${this.base}textures/${encodeURIComponent(name)}/${version}${query}`;
        const r = await this.load(url, this.halfFloats);
        this.stats.bytes += r.bytes ?? 0;
        if (r.status === 200 && r.parsed) {
          if (!this.take(name, version, r.parsed)) {
            // A delta from another version than the one held: fetch the whole atlas.
            this.failures++;
            console.warn(`provis: texture ${name}/${version}: a delta that does not fit, fetching it whole`);
            this.held.get(name).version = null; // its texture is kept for the whole atlas
          }
          continue;
        }
        this.failures++;
        console.warn(`provis: texture ${name}/${version}: ${r.error || `HTTP ${r.status}`}`);
        // 404: the version was dropped already (only the last few are kept); a newer one is
        // announced or will be. Anything else: wait for the next announcement.
        if (r.status !== 404 || this.latest.get(name) === version) break;
      }
    } finally {
      this.busy.delete(name);
    }
  }

  /** Takes a fetched atlas or delta of `name` at `version` into its texels and queues its uploads; false for a delta that does not fit. */
  take(name, version, p) {
    const held = this.held.get(name);
    const fits = held && held.tex.image.width === p.width && held.tex.image.height === p.height && held.tex.userData.format === p.format;
    let tex;
    let rects;
    if (p.kind === 'delta') {
      if (!fits || held.version !== p.since) return false;
      tex = held.tex;
      applyRects(tex.image.data, p.width, p.rects, texelElements(p.format));
      rects = p.rects.map((r) => [r.x, r.y, r.width, r.height]);
      this.stats.deltas++;
    } else if (fits) {
      tex = held.tex;
      tex.image.data.set(p.data);
      rects = [[0, 0, p.width, p.height]];
      this.stats.full++;
    } else {
      tex = makeTexture(p);
      rects = [null];
      this.stats.full++;
    }
    this.held.set(name, { tex, version });
    const pieces = rects.flatMap((rect) => (rect ? bands(rect, this.budget) : [null]));
    // No texel changed (in the encoding): a piece of nothing, shown after what waits before it.
    if (!pieces.length) pieces.push([0, 0, 0, 0]);
    for (const rect of pieces) this.queue.push({ name, version, tex, rect });
    this.queued.set(name, (this.queued.get(name) ?? 0) + pieces.length);
    if (!this.renderer) this.flush(Infinity);
    return true;
  }

  /**
   * Uploads what waits, up to `budget` texels (the first piece whatever its size); a
   * version whose last piece went up is shown. Call it once a frame, before rendering.
   * @returns {number} the texels uploaded
   */
  flush(budget = this.budget) {
    let spent = 0;
    while (this.queue.length) {
      const e = this.queue[0];
      const cost = e.rect ? e.rect[2] * e.rect[3] : e.tex.image.width * e.tex.image.height;
      if (spent > 0 && spent + cost > budget) break;
      this.queue.shift();
      spent += cost;
      this.upload(e);
      const left = this.queued.get(e.name) - 1;
      if (left > 0) this.queued.set(e.name, left);
      else {
        this.queued.delete(e.name);
        this.show(e.name, e.tex, e.version);
      }
    }
    this.stats.texels += spent;
    return spent;
  }

  upload({ tex, rect }) {
    if (!this.renderer) {
      if (rect && (!rect[2] || !rect[3])) return;
      tex.needsUpdate = true;
      return;
    }
    if (!rect) {
      this.renderer.initTexture(tex);
      return;
    }
    if (!rect[2] || !rect[3]) return;
    // A source sharing the texels, never uploaded itself: three.js then copies from its
    // data with texSubImage2D (UNPACK_ROW_LENGTH and SKIP_* select the rectangle).
    const { width, height, data } = tex.image;
    if (!tex.userData.staging) tex.userData.staging = new DataTexture(data, width, height, tex.format, tex.type);
    const [x, y, w, h] = rect;
    this.box.min.set(x, y);
    this.box.max.set(x + w, y + h);
    this.renderer.copyTextureToTexture(tex.userData.staging, tex, this.box, this.at.set(x, y));
  }

  /** `tex` holds all of `name`'s `version`: it is displayed. */
  show(name, tex, version) {
    const old = this.textures.get(name);
    if (old !== tex) {
      this.textures.set(name, tex);
      this.apply(name);
      if (old) old.dispose();
    }
    this.shown.set(name, version);
    this.onChange(name, version);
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
   * shown, about `limit` of them evenly taken over every atlas (RGB9E5, float32 or
   * half-float data), but those of the names `skip` leaves out.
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
      const format = tex.userData.format ?? (d instanceof Uint16Array ? FORMAT_F16 : FORMAT_F32);
      const n = tex.image.width * tex.image.height;
      for (let i = 0; i < n; i += stride) {
        let rgb;
        if (format === FORMAT_RGB9E5) rgb = rgb9e5Value(d[i]);
        else if (format === FORMAT_F16) rgb = [0, 1, 2].map((c) => DataUtils.fromHalfFloat(d[4 * i + c]));
        else rgb = [d[4 * i], d[4 * i + 1], d[4 * i + 2]];
        out.push((0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2]) / Math.PI);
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
