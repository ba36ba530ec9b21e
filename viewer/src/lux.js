// The Lux tool (issue 25): while it is on (the toolbar's "Lux", key L), a click on a surface
// asks the server for the lighting there — `illuminance` with the hit point and the world
// normal of the face hit, turned towards the camera (docs/protocol.md) — and pins a label at
// the point: "412 lx · 38 cd/m²" (illuminance, and the luminance of the surface seen). Labels
// stay until the tool is turned off or Esc; each is asked again when a newer solution of the
// scene converges, so that it follows the lighting. The figures are the server's final gather
// at that very point (the same as `provis illuminance`), not the textures' texels.
import * as THREE from 'three';

/** Most labels kept at once; the oldest goes first. */
export const MAX_MARKERS = 40;

/**
 * A figure for a label: whole numbers from 10 up, one decimal from 1, two significant digits
 * below (0.042), "0" for zero; `–` for what is not a finite number.
 * @param {number} v
 */
export function formatFigure(v) {
  if (typeof v !== 'number' || !Number.isFinite(v)) return '–';
  const a = Math.abs(v);
  if (a === 0) return '0';
  if (a >= 9.95) return String(Math.round(v));
  if (a >= 1) return (Math.round(v * 10) / 10).toFixed(1);
  return String(Number(v.toPrecision(2)));
}

/**
 * The label of an `illuminance` answer: "412 lx · 38 cd/m²", or "412 lx" when the point is on
 * no surface (its luminance is null).
 * @param {{lux: number, luminance: number | null}} answer
 */
export function luxLabel(answer) {
  const lux = `${formatFigure(answer.lux)} lx`;
  return answer.luminance == null ? lux : `${lux} · ${formatFigure(answer.luminance)} cd/m²`;
}

/**
 * The normal to ask with: `normal` (unit, world) turned towards the eye, i.e. against the
 * ray's `direction` (a face seen from behind, a two-sided one, is lit on the side seen).
 * @param {number[]} normal
 * @param {number[]} direction the ray's direction, from the eye
 * @returns {number[]}
 */
export function facingNormal(normal, direction) {
  const d = normal[0] * direction[0] + normal[1] * direction[1] + normal[2] * direction[2];
  return d > 0 ? normal.map((v) => -v) : normal.slice();
}

/**
 * Whether a marker answered for scene revision `answered` should be asked again after the
 * lighting `status`: a final solution (converged or at the iteration limit) of a later scene.
 * @param {number | null} answered
 * @param {{state: string, scene_revision: number} | null} status
 */
export function staleAfter(answered, status) {
  if (answered == null || !status) return false;
  const final = status.state === 'converged' || status.state === 'not-converged';
  return final && status.scene_revision > answered;
}

/** The tool: its on/off state, the markers and their labels. */
export class LuxTool {
  /**
   * @param {object} o
   * @param {import('three').Camera} o.camera
   * @param {import('./world.js').World} o.world
   * @param {import('./session.js').Session} o.session asks (`session.illuminance`)
   * @param {HTMLElement} o.layer where the labels go (over the view, not taking the pointer)
   * @param {(text: string) => void} o.toast
   * @param {(name: string) => boolean} [o.pickable] what a click may hit (not hidden or locked in this view)
   * @param {(on: boolean) => void} [o.onToggle] the tool went on or off
   * @param {() => HTMLElement} [o.makeLabel] a new label element (a `div` of the page)
   */
  constructor({ camera, world, session, layer, toast, pickable = () => true, onToggle = () => {}, makeLabel = () => document.createElement('div') }) {
    this.makeLabel = makeLabel;
    this.camera = camera;
    this.world = world;
    this.session = session;
    this.layer = layer;
    this.toast = toast;
    this.pickable = pickable;
    this.onToggle = onToggle;
    /** Whether clicks read the lighting. */
    this.active = false;
    /** {point, normal, object, element, text, answer, error, pending, asked}, oldest first. */
    this.markers = [];
    this.raycaster = new THREE.Raycaster();
  }

  /** Turns the tool on (true), off (false) or over (no argument); off clears the labels. */
  toggle(on = !this.active) {
    const was = this.active;
    this.active = !!on;
    if (!this.active) this.clear();
    if (was !== this.active) this.onToggle(this.active);
    return this.active;
  }

  /** Removes every label. */
  clear() {
    for (const m of this.markers) m.element.remove();
    this.markers = [];
  }

  /**
   * A click at `ndc` (normalised device coordinates): while on, asks for the lighting of the
   * surface under it and pins a label there. Returns whether it took the click (then the
   * selection ignores it).
   */
  click(ndc) {
    if (!this.active) return false;
    this.raycaster.setFromCamera(new THREE.Vector2(ndc[0], ndc[1]), this.camera);
    const hit = this.raycaster.intersectObjects(this.world.pickMeshes(this.pickable), false)[0];
    if (!hit || !hit.face) {
      this.toast('Lux: no surface under the pointer');
      return true;
    }
    const n = hit.face.normal.clone().applyNormalMatrix(new THREE.Matrix3().getNormalMatrix(hit.object.matrixWorld)).normalize();
    const normal = facingNormal(n.toArray(), this.raycaster.ray.direction.toArray());
    this.pin(hit.point.toArray(), normal, hit.object.userData.object ?? null);
    return true;
  }

  /**
   * Pins a label at `point` (world) facing `normal` and asks the server for it; resolves with
   * the marker once answered (or refused: its `error`).
   */
  pin(point, normal, object = null) {
    const element = this.makeLabel();
    element.className = 'lux-label pending';
    element.textContent = '… lx';
    this.layer.appendChild(element);
    const marker = { point, normal, object, element, text: element.textContent, answer: null, error: null, pending: false, asked: 0 };
    this.markers.push(marker);
    while (this.markers.length > MAX_MARKERS) this.markers.shift().element.remove();
    return this.ask(marker);
  }

  /** Asks for `marker`'s lighting (again) and shows the answer. */
  ask(marker) {
    marker.pending = true;
    marker.asked++;
    return this.session.illuminance(marker.point, marker.normal).then(
      (answer) => {
        marker.pending = false;
        marker.answer = answer;
        marker.error = null;
        marker.text = luxLabel(answer);
        marker.element.className = 'lux-label';
        marker.element.textContent = marker.text;
        marker.element.title = `${answer.lux} lx at ${marker.point.map((v) => v.toFixed(2)).join(' ')}${answer.reflectance == null ? '' : ` · ρ ${answer.reflectance.toFixed(2)}`} (scene revision ${answer.scene_revision})`;
        return marker;
      },
      (e) => {
        marker.pending = false;
        marker.error = e.reason || e.message;
        marker.text = '? lx';
        marker.element.className = 'lux-label refused';
        marker.element.textContent = marker.text;
        marker.element.title = marker.error;
        if (this.markers.includes(marker)) this.toast(`Lux: ${marker.error}`);
        return marker;
      },
    );
  }

  /** A lighting status arrived: markers of an older scene are asked again once it is final. */
  relight(status) {
    for (const m of this.markers) {
      if (!m.pending && staleAfter(m.answer ? m.answer.scene_revision : null, status)) this.ask(m);
    }
  }

  /** Places the labels at their points' projections (every frame); hides those behind the eye. */
  update(width, height) {
    if (!this.markers.length) return;
    const v = new THREE.Vector3();
    for (const m of this.markers) {
      v.fromArray(m.point).project(this.camera);
      const shown = v.z > -1 && v.z < 1 && Math.abs(v.x) <= 1.2 && Math.abs(v.y) <= 1.2;
      m.element.hidden = !shown;
      if (!shown) continue;
      m.element.style.left = `${((v.x + 1) / 2) * width}px`;
      m.element.style.top = `${((1 - v.y) / 2) * height}px`;
    }
  }

  /** For the test hook: the tool's state and its markers' figures. */
  get state() {
    return {
      active: this.active,
      markers: this.markers.map((m) => ({
        point: m.point.slice(),
        normal: m.normal.slice(),
        object: m.object,
        text: m.text,
        shown: !m.element.hidden,
        at: [parseFloat(m.element.style.left), parseFloat(m.element.style.top)],
        pending: m.pending,
        asked: m.asked,
        error: m.error,
        answer: m.answer ? { ...m.answer } : null,
      })),
    };
  }
}
