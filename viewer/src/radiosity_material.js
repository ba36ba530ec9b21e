// Display of radiosity textures: a three.js ShaderMaterial that reads the linear HDR atlas
// (radiosity B in lm/m² per channel), and shows either the luminance the eye would see,
// tone-mapped with an exposure, the illuminance in lux in false colour (log scale), or the
// luminance in cd/m² in false colour (the "False colour" display, key F): the texel's linear
// radiosity B over π, its Rec. 709 luminance on the report's ramp (grids.js `RAMP`, from
// crates/provis/src/report/plot.rs) from 0 to `lumMax`.
import * as THREE from 'three';
import { RAMP } from './grids.js';
import { parseTexture, TextureFormatError, FORMAT_F32, FORMAT_RGB9E5 } from './texture_codec.js';

/** Display modes. */
export const MODE_TONE_MAPPED = 0;
export const MODE_FALSE_COLOUR_LUX = 1;
export const MODE_FALSE_COLOUR_LUMINANCE = 2;

/** The false-colour scale: log10 of lux from `LUX_MIN` to `LUX_MAX`. */
export const LUX_MIN = 10;
export const LUX_MAX = 3000;

/** Uniforms shared by every radiosity material (one slider moves them all). */
export const sharedUniforms = {
  // Luminance (cd/m²) that maps to 1 before tone mapping: exposure = 2^EV / referenceLuminance.
  exposure: { value: 1 / 250 },
  mode: { value: MODE_TONE_MAPPED },
  luxMin: { value: Math.log10(LUX_MIN) },
  luxMax: { value: Math.log10(LUX_MAX) },
  // The top of the luminance scale, cd/m² (grids.js `luminanceScaleMax` of the textures).
  lumMax: { value: 100 },
};

/** The ramp's stops as GLSL: `const vec3 RAMP[7] = vec3[7](…)` in [0, 1] sRGB. */
const rampGlsl = `const int RAMP_N = ${RAMP.length};
vec3 rampStop(int i) {
${RAMP.map((c, i) => `  if (i == ${i}) return vec3(${c.map((v) => (v / 255).toFixed(6)).join(', ')});`).join('\n')}
  return vec3(0.0);
}
// The report's false colour of t in [0, 1] (clamped), sRGB, linear between the stops.
vec3 rampColour(float t) {
  float x = clamp(t, 0.0, 1.0) * float(RAMP_N - 1);
  int i = int(min(floor(x), float(RAMP_N - 2)));
  return mix(rampStop(i), rampStop(i + 1), x - float(i));
}`;

const vertexShader = /* glsl */ `
attribute vec3 reflectance;
attribute vec3 exitance;
varying vec2 vUv;
varying vec3 vReflectance;
varying vec3 vExitance;
varying vec3 vNormal;
void main() {
  vUv = uv;
  vReflectance = reflectance;
  vExitance = exitance;
  vNormal = normalize(mat3(modelMatrix) * normal);
  gl_Position = projectionMatrix * modelViewMatrix * vec4(position, 1.0);
}
`;

// Tone mapping: ACES filmic, the fit of Narkowicz (2015), "ACES Filmic Tone Mapping Curve".
// Luminance: B / π cd/m² for a Lambertian surface of radiosity B (DESIGN §4).
// Illuminance: E = (B − M) / ρ per channel (radiosity equation B = M + ρE), weighted with
// the Rec. 709 luminance weights (0.2126, 0.7152, 0.0722).
const fragmentShader = /* glsl */ `
uniform sampler2D map;
uniform bool hasMap;
uniform float exposure;
uniform int mode;
uniform float luxMin;
uniform float luxMax;
uniform float lumMax;
uniform vec3 highlight;
varying vec2 vUv;
varying vec3 vReflectance;
varying vec3 vExitance;
varying vec3 vNormal;

const float PI = 3.141592653589793;
const vec3 REC709 = vec3(0.2126, 0.7152, 0.0722);

vec3 aces(vec3 x) {
  return clamp((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0);
}
vec3 srgb(vec3 c) {
  return mix(c * 12.92, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(0.0031308, c));
}
// A perceptual rainbow (blue → cyan → green → yellow → red), t in [0, 1].
vec3 falseColour(float t) {
  t = clamp(t, 0.0, 1.0);
  vec3 c = vec3(
    smoothstep(0.5, 0.75, t),
    smoothstep(0.0, 0.25, t) * (1.0 - smoothstep(0.75, 1.0, t)),
    1.0 - smoothstep(0.25, 0.5, t));
  return c * (0.35 + 0.65 * smoothstep(0.0, 0.08, t)) ;
}
${rampGlsl}
void main() {
  vec3 B;
  if (hasMap) {
    B = texture2D(map, vUv).rgb;
  } else {
    // No solution yet: a flat, lit-from-above look from the reflectance.
    float shade = 0.55 + 0.45 * max(vNormal.y, 0.0);
    B = vExitance + vReflectance * 300.0 * shade;
  }
  vec3 colour;
  if (mode == 1) {
    float rho = dot(vReflectance, REC709);
    if (rho < 1e-3 || !hasMap) {
      colour = vec3(0.25);
    } else {
      float E = max(dot(max(B - vExitance, vec3(0.0)), REC709) / rho, 1e-6);
      float t = (log(E) / log(10.0) - luxMin) / (luxMax - luxMin);
      colour = srgb(falseColour(t));
    }
  } else if (mode == 2) {
    // Luminance L = B / π of the Lambertian surface (cd/m²), on the report's ramp.
    colour = hasMap ? rampColour(dot(max(B, vec3(0.0)), REC709) / PI / lumMax) : vec3(0.25);
  } else {
    colour = srgb(aces(B / PI * exposure));
  }
  colour = mix(colour, highlight, length(highlight) > 0.0 ? 0.25 : 0.0);
  gl_FragColor = vec4(colour, 1.0);
}
`;

/** A radiosity material for one object; `setTexture` swaps its atlas. */
export function createRadiosityMaterial() {
  const material = new THREE.ShaderMaterial({
    uniforms: {
      map: { value: null },
      hasMap: { value: false },
      highlight: { value: new THREE.Color(0, 0, 0) },
      exposure: sharedUniforms.exposure,
      mode: sharedUniforms.mode,
      luxMin: sharedUniforms.luxMin,
      luxMax: sharedUniforms.luxMax,
      lumMax: sharedUniforms.lumMax,
    },
    vertexShader,
    fragmentShader,
    side: THREE.FrontSide,
  });
  return material;
}

export { TextureFormatError };

/**
 * A DataTexture of a parsed whole atlas (texture_codec.js `parseTexture`): RGB9E5 as
 * three.js's `RGBFormat` + `UnsignedInt5999Type` (WebGL2's filterable `RGB9_E5`), RGBA
 * float32 or half floats otherwise; linear filtering, no mipmaps, no flip. Its
 * `userData.format` is the wire format.
 * @param {{width: number, height: number, format: number, data: ArrayBufferView}} p
 */
export function makeTexture({ width, height, format, data }) {
  const tex =
    format === FORMAT_RGB9E5
      ? new THREE.DataTexture(data, width, height, THREE.RGBFormat, THREE.UnsignedInt5999Type)
      : new THREE.DataTexture(data, width, height, THREE.RGBAFormat, format === FORMAT_F32 ? THREE.FloatType : THREE.HalfFloatType);
  tex.colorSpace = THREE.NoColorSpace;
  tex.magFilter = THREE.LinearFilter;
  tex.minFilter = THREE.LinearFilter;
  tex.generateMipmaps = false;
  tex.wrapS = tex.wrapT = THREE.ClampToEdgeWrapping;
  tex.flipY = false;
  tex.userData.format = format;
  tex.needsUpdate = true;
  return tex;
}

/**
 * Decodes a whole `/textures/{name}/{version}` payload (viewer/SERVER_API.md: `PVTX`,
 * width, height, format 1 = RGBA float32, 2 = RGBA float16 or 3 = RGB9E5, little-endian)
 * into a DataTexture. Float32 data is converted to half floats when float32 linear
 * filtering is unavailable.
 */
export function decodeTexture(buffer, floatLinear) {
  const parsed = parseTexture(buffer, { halfFloats: !floatLinear });
  if (parsed.kind !== 'full') throw new TextureFormatError('a delta is not a whole texture');
  return makeTexture(parsed);
}
