// Calculation grids in the scene (issue 25): while on (the toolbar's "Grids", key G), the
// viewer asks the server for the calculation surfaces of the project's rules — `surfaces`
// (docs/protocol.md): each task area's EN 12464-1 grid measured on the live lighting as
// `provis report` measures it — and draws each surface where it is: its cells as a quad mesh
// 2 mm above the plane in false colour (the report's ramp, 0 to a round maximum per surface),
// each cell's value as a label when the cells are large enough on screen (else on hover), the
// isolines the server computed, and the task area's outline; the panel lists each surface's
// Ē_m, E_min and U₀ against the requirement with its colour legend. The surfaces are asked
// again after each final lighting of a newer scene, and after an Expert report of the
// revision shown (a check again with new rules).
//
// The false-colour ramp and its round scale are those of crates/provis/src/report/plot.rs,
// so that the viewer's colours are the report's; the luminance view (the "False colour"
// display, key F, radiosity_material.js) uses them too.
import * as THREE from 'three';
import { formatFigure, staleAfter } from './lux.js';

/** The false-colour scale's stops from low to high, 8-bit sRGB (report/plot.rs `STOPS`). */
export const RAMP = [
  [38, 24, 120],
  [33, 102, 212],
  [40, 180, 205],
  [90, 200, 90],
  [235, 220, 60],
  [245, 140, 40],
  [200, 30, 30],
];

/** Height of the cells above their plane, m (the points are 1 mm above it). */
export const LIFT_M = 0.002;

/** Cells at least this many CSS pixels on screen (their smaller side) show their value. */
export const LABEL_MIN_PX = 28;

/** Most cell labels shown at once (the nearest cells first). */
export const MAX_LABELS = 300;

/**
 * The colour of `t` in [0, 1] on the ramp (clamped; not a number: the lowest), linear between
 * its stops, 8-bit sRGB — as report/plot.rs `false_colour`.
 * @param {number} t
 * @returns {number[]}
 */
export function falseColour(t) {
  const x = Number.isFinite(t) ? Math.min(Math.max(t, 0), 1) * (RAMP.length - 1) : 0;
  const i = Math.min(Math.floor(x), RAMP.length - 2);
  const f = x - i;
  return [0, 1, 2].map((c) => Math.round(RAMP[i][c] + f * (RAMP[i + 1][c] - RAMP[i][c])));
}

/** `#rrggbb` of an 8-bit colour. */
export function hex(c) {
  return `#${c.map((v) => v.toString(16).padStart(2, '0')).join('')}`;
}

/**
 * A round step for about `n` intervals over `span` (1, 2 or 5 times a power of ten) — report
 * /plot.rs `nice_step`.
 */
export function niceStep(span, n) {
  if (!(Number.isFinite(span) && span > 0)) return 1;
  const raw = span / Math.max(n, 1);
  const p = 10 ** Math.floor(Math.log10(raw));
  const m = raw / p;
  const k = m <= 1 ? 1 : m <= 2 ? 2 : m <= 5 ? 5 : 10;
  return k * p;
}

/** The top of a scale from 0 for values up to `max`: a multiple of a round step at or above it (report/plot.rs `scale_max`). */
export function scaleMax(max) {
  const top = niceStep(Math.max(max, 1e-9), 5);
  // (To 12 digits: 3 × 0.1 is 0.3, not 0.30000000000000004.)
  return Number((Math.max(Math.ceil(max / top - 1e-9), 1) * top).toPrecision(12));
}

/**
 * The ticks of a legend from 0 to `hi` (a [`scaleMax`]): every round step, with its position
 * `t` in [0, 1] and its text (as many decimals as the step needs).
 * @returns {{value: number, t: number, text: string}[]}
 */
export function legendTicks(hi) {
  if (!(Number.isFinite(hi) && hi > 0)) return [];
  const step = niceStep(hi, 5);
  const digits = step >= 1 ? 0 : Math.min(Math.ceil(-Math.log10(step) - 1e-9), 6);
  const out = [];
  for (let k = 0; k * step <= hi * (1 + 1e-9); k++) {
    const value = k * step;
    out.push({ value, t: value / hi, text: value === 0 ? '0' : value.toFixed(digits) });
  }
  return out;
}

/**
 * How a cell's value shows for a cell `cellPx` CSS pixels on screen (its smaller side): a
 * label inside it from [`LABEL_MIN_PX`], its font a third of the cell (10 to 14 px).
 * @returns {{show: boolean, fontPx: number}}
 */
export function labelLayout(cellPx) {
  const show = Number.isFinite(cellPx) && cellPx >= LABEL_MIN_PX;
  return { show, fontPx: Math.min(Math.max(Math.round(cellPx * 0.3), 10), 14) };
}

/** Whether dark text reads on an 8-bit colour (else white): its Rec. 709 luma, as the report's plans. */
export function darkText(c) {
  return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2] >= 110;
}

/**
 * The quads of a surface's cells, `LIFT_M` above its plane: per point (a cell), its four
 * corners (two triangles) and its colour on the surface's scale, and the cells' indices by
 * triangle. `surface`: a `surfaces` answer's entry.
 * @returns {{positions: Float32Array, colours: Float32Array, indices: Uint32Array, cells: number, hi: number}}
 */
export function cellQuads(surface) {
  const g = surface.grid;
  const [sa, sb] = g.spacing_m;
  const hi = scaleMax(surface.emax_lux);
  const n = surface.points.length;
  const positions = new Float32Array(n * 12);
  const colours = new Float32Array(n * 12);
  const indices = new Uint32Array(n * 6);
  const at = (a, b, out, k) => {
    for (let c = 0; c < 3; c++) out[k + c] = g.origin[c] + g.u[c] * a + g.v[c] * b + (c === 1 ? LIFT_M : 0);
  };
  const colour = new THREE.Color();
  surface.points.forEach((p, q) => {
    const [a, b] = [p.i * sa, p.j * sb];
    at(a, b, positions, q * 12);
    at(a + sa, b, positions, q * 12 + 3);
    at(a + sa, b + sb, positions, q * 12 + 6);
    at(a, b + sb, positions, q * 12 + 9);
    const c = falseColour(p.lux / hi);
    // The renderer writes sRGB: the vertex colours are linear.
    colour.setRGB(c[0] / 255, c[1] / 255, c[2] / 255, THREE.SRGBColorSpace);
    for (let k = 0; k < 4; k++) colour.toArray(colours, q * 12 + k * 3);
    const v = q * 4;
    indices.set([v, v + 1, v + 2, v, v + 2, v + 3], q * 6);
  });
  return { positions, colours, indices, cells: n, hi };
}

/** The outline of a rectangle `[a0, b0, a1, b1]` of a grid's plane, lifted: 4 segments as 24 numbers. */
export function outlineSegments(g, [a0, b0, a1, b1], lift = LIFT_M * 2) {
  const p = (a, b) => [0, 1, 2].map((c) => g.origin[c] + g.u[c] * a + g.v[c] * b + (c === 1 ? lift : 0));
  const c = [p(a0, b0), p(a1, b0), p(a1, b1), p(a0, b1)];
  return [0, 1, 2, 3].flatMap((k) => [...c[k], ...c[(k + 1) % 4]]);
}

/** "meets" or "fails" of a requirement. */
export function verdict(pass) {
  return pass ? 'meets' : 'fails';
}

/**
 * The round top of the luminance scale (cd/m²) over `values` (luminances): the next round
 * value at or above their 99th percentile, so that a few very bright texels (the luminaires)
 * do not flatten the rest — as `provis report`'s views (report/views.rs). Non-finite and
 * non-positive values are left out; none: 1.
 * @param {ArrayLike<number>} values
 */
export function luminanceScaleMax(values) {
  const v = Array.from(values).filter((x) => Number.isFinite(x) && x > 0).sort((a, b) => a - b);
  if (!v.length) return 1;
  const p99 = v[Math.min(v.length - 1, Math.floor(0.99 * (v.length - 1)))];
  return scaleMax(p99);
}

/**
 * Whether grids answered for scene revision `answered` should be asked again after an Expert
 * report of `reported`: a report of the very revision they measured is a check again with
 * other rules (`PUT /api/rules`: no event says so), whose task areas may differ.
 * @param {number | null} answered
 * @param {number | null | undefined} reported
 */
export function recheckAfterReport(answered, reported) {
  return answered != null && reported != null && reported === answered;
}

/** The drawing and the panel of the calculation grids. */
export class GridsView {
  /**
   * @param {object} o
   * @param {import('three').Camera} o.camera
   * @param {import('three').Object3D} o.parent where the grids' meshes go (the scene)
   * @param {{surfaces: () => Promise<object>}} o.session asks (`session.surfaces`)
   * @param {HTMLElement} o.layer where the cells' labels go (over the view, not taking the pointer)
   * @param {HTMLElement} o.panel the panel listing the surfaces
   * @param {(text: string) => void} o.toast
   * @param {(on: boolean) => void} [o.onToggle]
   */
  constructor({ camera, parent, session, layer, panel, toast, onToggle = () => {} }) {
    this.camera = camera;
    this.session = session;
    this.layer = layer;
    this.panel = panel;
    this.toast = toast;
    this.onToggle = onToggle;
    this.active = false;
    /** The last answer ({id, scene_revision, surfaces}) or null. */
    this.answer = null;
    this.error = null;
    this.pending = null;
    this.asked = 0;
    this.group = new THREE.Group();
    this.group.name = 'calculation-grids';
    this.group.visible = false;
    parent.add(this.group);
    /** Per surface: {surface, mesh, cells: [{point, element}]}. */
    this.drawn = [];
    /** The cell under the pointer, shown with its label whatever its size: {surface, index} or null. */
    this.hover = null;
    this.raycaster = new THREE.Raycaster();
    this.labelsShown = 0;
  }

  /** Turns the grids on (true), off (false) or over (no argument). */
  toggle(on = !this.active) {
    const was = this.active;
    this.active = !!on;
    this.group.visible = this.active;
    this.panel.hidden = !this.active;
    this.layer.hidden = !this.active;
    if (this.active && !was) this.ask();
    if (was !== this.active) this.onToggle(this.active);
    return this.active;
  }

  /** Asks the server for the surfaces (again) and draws them; resolves once drawn (or refused). */
  ask() {
    this.asked++;
    const asked = this.session.surfaces().then(
      (answer) => {
        this.answer = answer;
        this.error = null;
        this.draw();
      },
      (e) => {
        this.error = e.reason || e.message;
        this.answer = null;
        this.draw();
        if (this.active) this.toast(`Grids: ${this.error}`);
      },
    );
    const settled = asked.finally(() => {
      if (this.pending === settled) this.pending = null;
    });
    this.pending = settled;
    return settled;
  }

  /** A lighting status arrived: the surfaces of an older scene are asked again once it is final. */
  relight(status) {
    if (this.active && !this.pending && this.answer && staleAfter(this.answer.scene_revision, status)) this.ask();
  }

  /** An Expert report of `sceneRevision` arrived: the rules may have changed ([`recheckAfterReport`]). */
  reported(sceneRevision) {
    if (this.active && !this.pending && this.answer && recheckAfterReport(this.answer.scene_revision, sceneRevision)) this.ask();
  }

  /** Removes the meshes and labels. */
  clear() {
    for (const d of this.drawn) {
      for (const o of d.objects) {
        o.geometry.dispose();
        o.material.dispose();
        this.group.remove(o);
      }
      for (const c of d.cells) c.element.remove();
    }
    this.drawn = [];
  }

  /** Draws the last answer: meshes, isolines, outlines, labels and the panel. */
  draw() {
    this.clear();
    const surfaces = this.answer ? this.answer.surfaces : [];
    for (const s of surfaces) {
      const q = cellQuads(s);
      const geometry = new THREE.BufferGeometry();
      geometry.setAttribute('position', new THREE.BufferAttribute(q.positions, 3));
      geometry.setAttribute('color', new THREE.BufferAttribute(q.colours, 3));
      geometry.setIndex(new THREE.BufferAttribute(q.indices, 1));
      const mesh = new THREE.Mesh(
        geometry,
        new THREE.MeshBasicMaterial({ vertexColors: true, side: THREE.DoubleSide, polygonOffset: true, polygonOffsetFactor: -1, polygonOffsetUnits: -4 }),
      );
      mesh.name = `grid:${s.name}`;
      mesh.userData = { surface: s.name, cells: q.cells };
      mesh.renderOrder = 2;
      const objects = [mesh];
      const lines = (numbers, colour, name) => {
        const g = new THREE.BufferGeometry();
        g.setAttribute('position', new THREE.BufferAttribute(new Float32Array(numbers), 3));
        const l = new THREE.LineSegments(g, new THREE.LineBasicMaterial({ color: colour, depthTest: true }));
        l.name = name;
        l.renderOrder = 3;
        objects.push(l);
      };
      const iso = s.isolines.flatMap((line) => line.segments.flatMap((seg) => [seg[0], seg[1] + LIFT_M * 2, seg[2], seg[3], seg[4] + LIFT_M * 2, seg[5]]));
      if (iso.length) lines(iso, 0x111111, `isolines:${s.name}`);
      const g = s.grid;
      const outline = outlineSegments(g, [0, 0, g.size_m[0], g.size_m[1]]);
      if (g.hole) outline.push(...outlineSegments(g, g.hole));
      lines(outline, 0xffffff, `outline:${s.name}`);
      for (const o of objects) this.group.add(o);
      const cells = s.points.map((p) => {
        const element = document.createElement('div');
        element.className = 'grid-label';
        element.textContent = formatFigure(p.lux);
        const c = falseColour(p.lux / q.hi);
        element.style.color = darkText(c) ? '#000' : '#fff';
        element.hidden = true;
        this.layer.appendChild(element);
        return { point: p, element };
      });
      this.drawn.push({ surface: s, hi: q.hi, objects, cells });
    }
    this.renderPanel();
  }

  /** The panel: each surface's figures against its requirement and its colour legend. */
  renderPanel() {
    const box = this.panel.querySelector('.grids-body') || this.panel;
    box.textContent = '';
    if (this.error) {
      const p = document.createElement('p');
      p.className = 'hint refused';
      p.textContent = this.error;
      box.appendChild(p);
      return;
    }
    if (!this.answer) {
      const p = document.createElement('p');
      p.className = 'hint';
      p.textContent = 'Asking the server…';
      box.appendChild(p);
      return;
    }
    if (!this.drawn.length) {
      const p = document.createElement('p');
      p.className = 'hint';
      p.textContent = 'No calculation surface: the project\u2019s rules name no task area ([[task-area]] in docs/expert.md).';
      box.appendChild(p);
      return;
    }
    for (const d of this.drawn) {
      const s = d.surface;
      const sec = document.createElement('section');
      sec.className = 'grid-surface';
      sec.dataset.surface = s.name;
      const h = document.createElement('h3');
      h.textContent = s.name;
      const table = document.createElement('table');
      const row = (label, value, required, pass, key) => {
        const tr = document.createElement('tr');
        tr.dataset.key = key;
        const cells = [label, value, required, pass == null ? '' : verdict(pass)];
        cells.forEach((text, k) => {
          const td = document.createElement('td');
          td.textContent = text;
          if (k === 3 && pass != null) td.className = pass ? 'meets' : 'fails';
          tr.appendChild(td);
        });
        table.appendChild(tr);
      };
      const z = s.kind === 'cylindrical' ? ',z' : '';
      row(`Ē_m${z}`, `${formatFigure(s.em_lux)} lx`, `≥ ${formatFigure(s.required.em_lux)}`, s.em_pass, 'em');
      row('E_min', `${formatFigure(s.emin_lux)} lx`, '', null, 'emin');
      row('U₀', s.u0.toFixed(2), `≥ ${s.required.u0.toFixed(2)}`, s.u0_pass, 'u0');
      sec.append(h, table, legendElement(d.hi, 'lx'));
      box.appendChild(sec);
    }
  }

  /** The pointer moved to `ndc` (or left the view: null): the cell under it shows its value. */
  pointer(ndc) {
    this.hover = null;
    if (!this.active || !ndc) return;
    this.raycaster.setFromCamera(new THREE.Vector2(ndc[0], ndc[1]), this.camera);
    const meshes = this.drawn.map((d) => d.objects[0]);
    const hit = this.raycaster.intersectObjects(meshes, false)[0];
    if (!hit || hit.faceIndex == null) return;
    const d = this.drawn.find((x) => x.objects[0] === hit.object);
    this.hover = { surface: d.surface.name, index: Math.floor(hit.faceIndex / 2) };
  }

  /** Places the cells' labels (every frame): inside cells large enough on screen, or the hovered one. */
  update(width, height) {
    this.labelsShown = 0;
    if (!this.active || !this.drawn.length) return;
    const v = new THREE.Vector3();
    const w = new THREE.Vector3();
    const candidates = [];
    for (const d of this.drawn) {
      const g = d.surface.grid;
      const [sa, sb] = g.spacing_m;
      d.cells.forEach((c, index) => {
        const p = c.point;
        v.set(p.x, p.y + LIFT_M, p.z).project(this.camera);
        const inView = v.z > -1 && v.z < 1 && Math.abs(v.x) <= 1.05 && Math.abs(v.y) <= 1.05;
        c.element.hidden = true;
        if (!inView) return;
        const sx = ((v.x + 1) / 2) * width;
        const sy = ((1 - v.y) / 2) * height;
        // The cell's on-screen size: the projections of its sides' half-lengths.
        const side = (dir, len) => {
          w.set(p.x + dir[0] * len * 0.5, p.y + LIFT_M, p.z + dir[2] * len * 0.5).project(this.camera);
          return Math.hypot(((w.x + 1) / 2) * width - sx, ((1 - w.y) / 2) * height - sy) * 2;
        };
        const px = Math.min(side(g.u, sa), side(g.v, sb));
        const hovered = this.hover && this.hover.surface === d.surface.name && this.hover.index === index;
        const layout = labelLayout(px);
        if (layout.show || hovered) candidates.push({ c, sx, sy, depth: v.z, fontPx: layout.fontPx, hovered });
      });
    }
    candidates.sort((a, b) => (b.hovered - a.hovered) || a.depth - b.depth);
    for (const k of candidates.slice(0, MAX_LABELS)) {
      k.c.element.hidden = false;
      k.c.element.classList.toggle('hovered', k.hovered);
      k.c.element.style.left = `${k.sx}px`;
      k.c.element.style.top = `${k.sy}px`;
      k.c.element.style.fontSize = `${k.fontPx}px`;
      this.labelsShown++;
    }
  }

  /** For the test hook: whether on, the answer's revision, and per surface what is drawn and shown. */
  get state() {
    return {
      active: this.active,
      asked: this.asked,
      pending: !!this.pending,
      error: this.error,
      scene_revision: this.answer ? this.answer.scene_revision : null,
      labelsShown: this.labelsShown,
      surfaces: this.drawn.map((d) => {
        const mesh = d.objects[0];
        const iso = d.objects.find((o) => o.name.startsWith('isolines:'));
        const sec = this.panel.querySelector(`section[data-surface="${CSS.escape(d.surface.name)}"]`);
        return {
          name: d.surface.name,
          kind: d.surface.kind,
          cells: mesh.userData.cells,
          triangles: mesh.geometry.index.count / 3,
          isolineSegments: iso ? iso.geometry.attributes.position.count / 2 : 0,
          scaleMax: d.hi,
          em_lux: d.surface.em_lux,
          panel: sec ? Object.fromEntries([...sec.querySelectorAll('tr')].map((tr) => [tr.dataset.key, [...tr.children].map((td) => td.textContent)])) : null,
        };
      }),
    };
  }
}

/**
 * A colour legend from 0 to `hi` in `unit`: the ramp as a gradient bar and its round ticks.
 * @returns {HTMLElement}
 */
export function legendElement(hi, unit) {
  const box = document.createElement('div');
  box.className = 'fc-legend';
  const bar = document.createElement('div');
  bar.className = 'bar';
  const stops = [];
  for (let n = 0; n <= 12; n++) stops.push(`${hex(falseColour(n / 12))} ${((n / 12) * 100).toFixed(1)}%`);
  bar.style.background = `linear-gradient(to right, ${stops.join(', ')})`;
  const ticks = document.createElement('div');
  ticks.className = 'ticks';
  for (const t of legendTicks(hi)) {
    const span = document.createElement('span');
    span.textContent = t.text;
    span.style.left = `${(t.t * 100).toFixed(2)}%`;
    ticks.appendChild(span);
  }
  const u = document.createElement('span');
  u.className = 'unit';
  u.textContent = unit;
  box.append(bar, ticks, u);
  box.dataset.max = String(hi);
  return box;
}
