// Drag-and-drop from the library panel: a row dragged (pointer events) into the 3D view
// carries a translucent ghost of its component (its model, models.js) over the surface under
// the cursor, placed and turned as a click's placement would place it (the Constructeur's
// `judge`: the same surface test, 15° snapping, parent rule and wall test, the footprint
// being the model's bounds), red where the placement would be refused. The drop sends the
// same `add-component` as "place" (or says why not); Esc cancels.
import * as THREE from 'three';

/** A pointer that moved further than this (CSS px) from its press on a row drags it. */
export const DRAG_SLOP_PX = 4;
/** The ghost's colours: where it may go, and where it may not. */
export const GHOST_OK = 0x4da3ff;
export const GHOST_REFUSED = 0xff3b30;

/** The ghost's colour for a judged placement (`{refused}` or a placement). */
export function ghostColour(judged) {
  return judged && judged.refused ? GHOST_REFUSED : GHOST_OK;
}

/** Whether a pointer at `at` has moved far enough from `from` ([x, y] CSS px) to drag. */
export function dragStarted(from, at, slop = DRAG_SLOP_PX) {
  return Math.hypot(at[0] - from[0], at[1] - from[1]) > slop;
}

/** The library's drag into the view, with its ghost. */
export class LibraryDrop {
  /**
   * @param {object} o
   * @param {import('three').Camera} o.camera
   * @param {HTMLElement} o.dom the canvas
   * @param {import('three').Scene} o.scene where the ghost is drawn
   * @param {import('./world.js').World} o.world
   * @param {import('./constructeur.js').Constructeur} o.constructeur whose `targets`, `judge` and `placeOnHit` it uses
   * @param {import('./models.js').ComponentModels} o.models
   * @param {(text: string | null) => void} o.hint the status line
   */
  constructor({ camera, dom, scene, world, constructeur, models, hint }) {
    this.camera = camera;
    this.dom = dom;
    this.world = world;
    this.constructeur = constructeur;
    this.models = models;
    this.hint = hint;
    this.raycaster = new THREE.Raycaster();
    this.material = new THREE.MeshBasicMaterial({ color: GHOST_OK, transparent: true, opacity: 0.45, depthWrite: false });
    this.ghost = new THREE.Mesh(new THREE.BufferGeometry(), this.material);
    this.ghost.visible = false;
    this.ghost.renderOrder = 10;
    scene.add(this.ghost);
    /** The drag under way: {id, from, started, over, hit, judged}, or null. */
    this.state = null;
    /** The last drop: {id, at, judged} or {id, cancelled}. */
    this.last = null;
    window.addEventListener('pointermove', (e) => this.move(e));
    window.addEventListener('pointerup', (e) => this.drop(e));
    window.addEventListener('pointercancel', () => this.cancel());
  }

  /** Whether a row's drag is under way (past the slop). */
  get active() {
    return !!this.state?.started;
  }

  /** A press on component `id`'s row: a drag may follow. */
  begin(id, e) {
    this.state = { id, from: [e.clientX, e.clientY], started: false, over: false, hit: null, judged: null };
  }

  /** Starts the drag proper: the ghost's model is fetched. */
  startDrag() {
    const s = this.state;
    s.started = true;
    document.body.classList.add('dragging-component');
    this.hint(`Drop ${s.id} on a floor or a desk top (Esc cancels).`);
    this.models
      .load(s.id)
      .then(({ geometry }) => {
        if (this.state !== s) return;
        this.ghost.geometry = geometry;
        this.update();
      })
      .catch(() => {}); // no model: no ghost; the drop still places (default footprint)
  }

  /** Follows the pointer. */
  move(e) {
    const s = this.state;
    if (!s) return;
    if (!s.started) {
      if (!dragStarted(s.from, [e.clientX, e.clientY])) return;
      this.startDrag();
    }
    s.over = document.elementFromPoint(e.clientX, e.clientY) === this.dom;
    s.hit = null;
    if (s.over) {
      const rect = this.dom.getBoundingClientRect();
      const ndc = new THREE.Vector2(((e.clientX - rect.left) / rect.width) * 2 - 1, -((e.clientY - rect.top) / rect.height) * 2 + 1);
      this.raycaster.setFromCamera(ndc, this.camera);
      s.hit = this.raycaster.intersectObjects(this.constructeur.targets(), false)[0] ?? null;
    }
    s.judged = s.hit ? this.constructeur.judge(s.id, s.hit) : null;
    this.update();
  }

  /** The ghost where the judged placement puts it, tinted by the verdict. */
  update() {
    const s = this.state;
    const j = s && s.judged;
    this.ghost.visible = !!j && this.ghost.geometry.attributes.position?.count > 0;
    if (!j) {
      if (s && s.started) this.hint(s.over ? `nothing under the pointer to stand ${s.id} on` : `Drop ${s.id} on a floor or a desk top (Esc cancels).`);
      return;
    }
    this.ghost.position.fromArray(j.at);
    this.ghost.quaternion.setFromAxisAngle(new THREE.Vector3(0, 1, 0), THREE.MathUtils.degToRad(j.yaw));
    this.material.color.setHex(ghostColour(j));
    this.hint(j.refused ? `${s.id}: ${j.refused}` : `${s.id} on ${j.surface} (${j.yaw}°): release to place it (Esc cancels).`);
  }

  /** The pointer let go: a drop on the view places the component (or says why not). */
  drop(e) {
    const s = this.state;
    if (!s) return;
    if (s.started) this.move(e); // where it was let go
    this.end();
    if (!s.started) return; // a click on the row
    if (!s.hit) {
      this.last = { id: s.id, cancelled: true };
      return;
    }
    this.last = { id: s.id, at: s.judged.at, judged: s.judged };
    this.constructeur.placeOnHit(s.id, s.hit).catch(() => {}); // refusals are toasted there
  }

  /** Esc: the drag ends, nothing placed. */
  cancel() {
    if (!this.state) return false;
    const s = this.state;
    this.end();
    this.last = { id: s.id, cancelled: true };
    return s.started;
  }

  end() {
    this.state = null;
    this.ghost.visible = false;
    document.body.classList.remove('dragging-component');
    this.hint(null);
  }
}
