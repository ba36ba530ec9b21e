// The wire formats of /textures/{name}/{version} (viewer/SERVER_API.md), without three.js
// so that a worker can import it (texture_worker.js): the whole atlas (`PVTX`) and the delta
// from an older version (`PVTD`, `?since=`), in RGBA float32, RGBA half floats or RGB9E5
// (OpenGL's shared-exponent format, uploaded as it comes). Little-endian throughout.

/** Texel formats of the header's format field. */
export const FORMAT_F32 = 1;
export const FORMAT_F16 = 2;
export const FORMAT_RGB9E5 = 3;

/** Typed-array elements per texel, by format (RGBA floats, RGBA halves, one u32). */
const ELEMENTS = { [FORMAT_F32]: 4, [FORMAT_F16]: 4, [FORMAT_RGB9E5]: 1 };
/** Bytes per texel, by format. */
const BYTES = { [FORMAT_F32]: 16, [FORMAT_F16]: 8, [FORMAT_RGB9E5]: 4 };

/** The largest atlas side accepted. */
const MAX_SIDE = 16384;

/** Error in a texture payload (bad magic, truncated, unknown format, a rectangle outside). */
export class TextureFormatError extends Error {}

/** Typed-array elements per texel of `format` (4 for RGBA, 1 for RGB9E5). */
export function texelElements(format) {
  return ELEMENTS[format];
}

function magicOf(view) {
  return String.fromCharCode(view.getUint8(0), view.getUint8(1), view.getUint8(2), view.getUint8(3));
}

/** A typed array over `count` texels of `format` at `offset` of `buffer`. */
function texels(buffer, offset, count, format) {
  if (format === FORMAT_F32) return new Float32Array(buffer, offset, count * 4);
  if (format === FORMAT_F16) return new Uint16Array(buffer, offset, count * 4);
  return new Uint32Array(buffer, offset, count);
}

/** float32 → IEEE 754 binary16 bits, rounded to nearest even (values above 65504 are 65504). */
export function toHalf(x) {
  const f = new Float32Array(1);
  const u = new Uint32Array(f.buffer);
  f[0] = Number.isNaN(x) ? x : Math.max(-65504, Math.min(65504, x));
  const bits = u[0];
  const sign = (bits >>> 16) & 0x8000;
  const exp = (bits >>> 23) & 0xff;
  const mant = bits & 0x7fffff;
  if (exp === 0xff) return sign | 0x7c00 | (mant ? 0x200 : 0);
  const e = exp - 127 + 15;
  if (e >= 0x1f) return sign | 0x7bff;
  if (e <= 0) {
    if (e < -10) return sign;
    const m = mant | 0x800000;
    const shift = 14 - e;
    let h = m >>> shift;
    const rest = m & ((1 << shift) - 1);
    const half = 1 << (shift - 1);
    if (rest > half || (rest === half && h & 1)) h++;
    return sign | h;
  }
  let h = (e << 10) | (mant >>> 13);
  const rest = mant & 0x1fff;
  if (rest > 0x1000 || (rest === 0x1000 && h & 1)) h++;
  return sign | h;
}

/** The linear RGB of an RGB9E5 texel (bits 0–8 R, 9–17 G, 18–26 B, 27–31 exponent, bias 15). */
export function rgb9e5Value(packed) {
  const scale = 2 ** ((packed >>> 27) - 24);
  return [(packed & 0x1ff) * scale, ((packed >>> 9) & 0x1ff) * scale, ((packed >>> 18) & 0x1ff) * scale];
}

/** The binary16 bits of every RGB9E5 channel value, by `exponent × 512 + mantissa` (exact:
 * 9 mantissa bits fit in 10, and 2⁻²⁴ … 65408 in binary16's range). */
let halfOfRgb9e5 = null;
function halfTable() {
  if (halfOfRgb9e5) return halfOfRgb9e5;
  halfOfRgb9e5 = new Uint16Array(32 * 512);
  for (let e = 0; e < 32; e++) {
    for (let m = 1; m < 512; m++) {
      const bits = 32 - Math.clz32(m); // 1 … 9
      const exp = bits + e - 10; // binary16's biased exponent of m · 2^(e − 24)
      halfOfRgb9e5[e * 512 + m] = exp >= 1 ? (exp << 10) | ((m << (11 - bits)) & 0x3ff) : m << e;
    }
  }
  return halfOfRgb9e5;
}

/** RGB9E5 texels as RGBA binary16 (A = 1), exactly. */
export function rgb9e5ToHalf(packed) {
  const table = halfTable();
  const out = new Uint16Array(packed.length * 4);
  for (let i = 0; i < packed.length; i++) {
    const p = packed[i];
    const row = (p >>> 27) * 512;
    out[4 * i] = table[row + (p & 0x1ff)];
    out[4 * i + 1] = table[row + ((p >>> 9) & 0x1ff)];
    out[4 * i + 2] = table[row + ((p >>> 18) & 0x1ff)];
    out[4 * i + 3] = 0x3c00;
  }
  return out;
}

/**
 * Parses a `/textures/…` answer. A whole atlas: `{kind: 'full', width, height, format,
 * data}`; a delta: `{kind: 'delta', width, height, format, since, version, rects: [{x, y,
 * width, height, data}]}`, `data` typed arrays over `buffer` (Float32Array, Uint16Array or
 * Uint32Array by format). With `halfFloats`, float32 and RGB9E5 texels are converted to
 * RGBA half floats (format 2 then): for a GPU that cannot filter float32, or one that
 * uploads RGB9E5 slowly (SwiftShader).
 * @param {ArrayBuffer} buffer
 * @param {{halfFloats?: boolean}} [options]
 */
export function parseTexture(buffer, { halfFloats = false } = {}) {
  if (buffer.byteLength < 16) throw new TextureFormatError('texture shorter than its header');
  const h = new DataView(buffer);
  const magic = magicOf(h);
  if (magic !== 'PVTX' && magic !== 'PVTD') throw new TextureFormatError(`bad texture magic '${magic}'`);
  const width = h.getUint32(4, true);
  const height = h.getUint32(8, true);
  const format = h.getUint32(12, true);
  if (width === 0 || height === 0 || width > MAX_SIDE || height > MAX_SIDE) {
    throw new TextureFormatError(`bad texture size ${width}×${height}`);
  }
  if (!BYTES[format]) throw new TextureFormatError(`unknown texture format ${format}`);
  const convert = (t) => {
    if (!halfFloats || format === FORMAT_F16) return t;
    return format === FORMAT_F32 ? Uint16Array.from(t, toHalf) : rgb9e5ToHalf(t);
  };
  const outFormat = halfFloats ? FORMAT_F16 : format;
  if (magic === 'PVTX') {
    if (buffer.byteLength < 16 + width * height * BYTES[format]) throw new TextureFormatError('truncated texture');
    return { kind: 'full', width, height, format: outFormat, data: convert(texels(buffer, 16, width * height, format)) };
  }
  if (buffer.byteLength < 40) throw new TextureFormatError('delta shorter than its header');
  const since = Number(h.getBigUint64(16, true));
  const version = Number(h.getBigUint64(24, true));
  const count = h.getUint32(32, true);
  const rects = [];
  let at = 40;
  for (let i = 0; i < count; i++) {
    if (buffer.byteLength < at + 16) throw new TextureFormatError('truncated delta');
    const [x, y, w, ht] = [0, 4, 8, 12].map((o) => h.getUint32(at + o, true));
    at += 16;
    if (w === 0 || ht === 0 || x + w > width || y + ht > height) {
      throw new TextureFormatError(`delta rectangle ${w}×${ht} at (${x}, ${y}) outside ${width}×${height}`);
    }
    const bytes = w * ht * BYTES[format];
    if (buffer.byteLength < at + bytes) throw new TextureFormatError('truncated delta');
    rects.push({ x, y, width: w, height: ht, data: convert(texels(buffer, at, w * ht, format)) });
    at += bytes;
  }
  return { kind: 'delta', width, height, format: outFormat, since, version, rects };
}

/**
 * Writes a delta's rectangles into `target`, the texels of a `width`-wide atlas in the
 * same format (`elements` typed-array elements per texel).
 */
export function applyRects(target, width, rects, elements) {
  for (const r of rects) {
    const row = r.width * elements;
    for (let j = 0; j < r.height; j++) {
      target.set(r.data.subarray(j * row, (j + 1) * row), ((r.y + j) * width + r.x) * elements);
    }
  }
}

/** The buffers a parsed texture's typed arrays live in (to transfer from a worker). */
export function buffersOf(parsed) {
  const arrays = parsed.kind === 'full' ? [parsed.data] : parsed.rects.map((r) => r.data);
  return [...new Set(arrays.map((a) => a.buffer))];
}
