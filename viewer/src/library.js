// The library panel of the Constructeur: the components the server's `add-component` can
// place (`GET /api/library`, under the project's base path), a search box filtering them by id
// and name, each row with its name, mass, power and luminous flux, a "doc" link showing the
// component's page (`docs/component/ID/`, framed in the panel: the server allows
// `frame-ancestors 'self'`) and a "place" action for the roles that may assemble (designers,
// admins; disabled for the others, with the reason). Text from the server always goes through
// textContent.
import { ROLES } from './session.js';
import { el } from './panels.js';

/** Whether `role` may add components (the rights table: assemble, designers and admins). */
export function canAssemble(role) {
  return ROLES.indexOf(role) >= ROLES.indexOf('designer');
}

/** Why `role` has no place action, or null when it may place. */
export function placeRefusal(role) {
  if (canAssemble(role)) return null;
  return role === 'viewer' ? 'You joined as a viewer: you can look, not place components.' : `Components are placed by designers; your role is ${role || 'unknown'}.`;
}

/** A quantity for the panel: "6 kg", "30 W", "3500 lm"; "–" when absent or not a number. */
export function quantity(value, unit) {
  if (value == null || !Number.isFinite(value)) return '–';
  const text = Number.isInteger(value) ? String(value) : String(Number(value.toFixed(2)));
  return `${text} ${unit}`;
}

/**
 * The panel's rows for the components of `/api/library` whose id or name contains every word
 * of `query` (case-insensitive), in the server's order: id, name, mass, power and flux as
 * shown, and the documentation URL under `base`. Components without a string id are dropped.
 * @param {unknown} components the listing's `components`
 * @param {string} query
 * @param {string} base the project's base path (`/` or `/p/NAME/`)
 * @returns {Array<{id: string, name: string, mass: string, power: string, flux: string, docs: string | null}>}
 */
export function libraryRows(components, query, base = '/') {
  if (!Array.isArray(components)) return [];
  const words = String(query || '')
    .toLowerCase()
    .split(/\s+/)
    .filter(Boolean);
  const out = [];
  for (const c of components) {
    if (!c || typeof c.id !== 'string' || !c.id) continue;
    const name = typeof c.name === 'string' ? c.name : c.id;
    const hay = `${c.id} ${name}`.toLowerCase();
    if (!words.every((w) => hay.includes(w))) continue;
    const docs = typeof c.documentation === 'string' && !/^[a-z]+:|^\/\//i.test(c.documentation) ? `${base}${c.documentation.replace(/^\/+/, '')}` : null;
    out.push({
      id: c.id,
      name,
      mass: quantity(c.mass_kg, 'kg'),
      power: quantity(c.power_w, 'W'),
      flux: c.flux_lm != null ? quantity(c.flux_lm, 'lm') : c.photometry ? 'photometry' : '–',
      docs,
    });
  }
  return out;
}

/**
 * The library component `name` is an instance of: its own `component`, or its only child's
 * (an instance is a group holding the component's model, which carries the key). Null for
 * anything else.
 * @param {Map<string, {name: string, parent: string | null, component?: string}>} objects the session's
 * @param {string} name
 */
export function componentOf(objects, name) {
  const o = objects.get(name);
  if (!o) return null;
  if (typeof o.component === 'string') return o.component;
  // The group an add-component made holds the model's instance, and maybe what was put on
  // it since (a lamp placed on a desk): the one child that is an instance.
  let only = null;
  for (const c of objects.values()) {
    if (c.parent !== name || typeof c.component !== 'string') continue;
    if (only) return null;
    only = c;
  }
  return only ? only.component : null;
}

/** Extensions of files sent as text in an upload (the rest goes as Base64). */
const TEXT_FILES = /\.(toml|wrl|md|txt|ies|ldt|json|csv)$/i;

/** Base64 of bytes (in chunks: `String.fromCharCode` takes a bounded argument list). */
function base64(bytes) {
  let s = '';
  for (let i = 0; i < bytes.length; i += 0x8000) s += String.fromCharCode(...bytes.subarray(i, i + 0x8000));
  return btoa(s);
}

/**
 * The body of `POST api/library` for the files of one component folder chosen in the
 * browser (viewer/SERVER_API.md): `{id, files}`, the id being the folder's name, text files
 * as they are and the others as `base64:…`; or `{error}` when the choice is not one
 * component folder (files of several folders, a sub-folder, no manifest).
 * @param {Array<{path: string, bytes: Uint8Array}>} entries each file's path relative to the
 *   chosen folder's parent (`webkitRelativePath`: `my-lamp/component.toml`)
 */
export function uploadBody(entries) {
  if (!entries.length) return { error: 'choose a component folder' };
  let id = null;
  const files = {};
  for (const { path, bytes } of entries) {
    const parts = path.split('/').filter((p) => p);
    if (parts.length === 1) return { error: `${path}: choose the component's folder, not single files` };
    if (parts.length > 2) return { error: `${path}: a component folder holds files only, no sub-folder` };
    if (id != null && parts[0] !== id) return { error: `${path}: files of one folder only (${id})` };
    id = parts[0];
    const name = parts[1];
    files[name] = TEXT_FILES.test(name) ? new TextDecoder().decode(bytes) : `base64:${base64(bytes)}`;
  }
  if (!('component.toml' in files)) return { error: `${id}/ has no component.toml` };
  return { id, files };
}

/** The library panel: the listing, the search, the documentation frame and the place actions. */
export class LibraryPanel {
  /**
   * @param {object} o
   * @param {import('./session.js').Session} o.session whose role decides the place action
   * @param {HTMLElement} o.box the panel
   * @param {string} o.base the project's base path
   * @param {(id: string) => void} o.onPlace "place" was chosen for component `id`
   * @param {(text: string) => void} o.toast
   * @param {(id: string, e: PointerEvent) => void} [o.onDragStart] a press on component `id`'s
   *   row (not on a button), for those who may place: a drag into the view may follow
   * @param {import('./thumbnails.js').Thumbnails | null} [o.thumbnails] each row's image
   */
  constructor({ session, box, base, onPlace, toast, onDragStart = () => {}, thumbnails = null }) {
    this.onDragStart = onDragStart;
    this.thumbnails = thumbnails;
    this.session = session;
    this.box = box;
    this.base = base;
    this.onPlace = onPlace;
    this.toast = toast;
    this.open = false;
    /** The components of `/api/library` (the server's JSON), once loaded. */
    this.components = [];
    /** 'idle', 'loading', 'ok', 'error'. */
    this.state = 'idle';
    this.message = '';
    this.query = '';
    /** The rows shown. */
    this.rows = [];
    /** The component whose documentation the frame shows, or null. */
    this.docsOf = null;
    this.search = box.querySelector('input[type=search]');
    this.list = box.querySelector('.library-list');
    this.frame = box.querySelector('iframe');
    this.search.addEventListener('input', () => {
      this.query = this.search.value;
      this.render();
    });
    box.querySelector('.docs-close').addEventListener('click', () => this.showDocs(null));
    /** What the last upload said. */
    this.uploadMessage = '';
    const chooser = box.querySelector('.library-upload input[type=file]');
    if (chooser) {
      chooser.addEventListener('change', () => {
        this.upload([...chooser.files]).finally(() => {
          chooser.value = '';
        });
      });
    }
  }

  /**
   * Uploads a component folder chosen in the browser (designers): its files as
   * `uploadBody` makes them; on success the listing is loaded again.
   * @param {File[]} chosen
   */
  async upload(chosen) {
    const status = this.box.querySelector('.upload-status');
    const say = (text, bad = false) => {
      this.uploadMessage = text;
      if (status) {
        status.textContent = text;
        status.className = bad ? 'upload-status hint blocked' : 'upload-status hint';
      }
    };
    const entries = await Promise.all(
      chosen.map(async (f) => ({ path: f.webkitRelativePath || f.name, bytes: new Uint8Array(await f.arrayBuffer()) })),
    );
    const body = uploadBody(entries);
    if (body.error) return say(body.error, true);
    say(`uploading ${body.id}…`);
    try {
      const r = await fetch(`${this.base}api/library`, {
        method: 'POST',
        headers: { 'Content-Type': 'application/json' },
        body: JSON.stringify(body),
      });
      const answer = await r.json().catch(() => ({}));
      if (r.status !== 201) return say(`${body.id} refused: ${answer.error || `HTTP ${r.status}`}`, true);
      say(`${body.id} added to the library`);
      this.toast(`${body.id} added to the library`);
      await this.load();
    } catch (e) {
      say(`${body.id}: ${e.message}`, true);
    }
  }

  /** Opens (true), closes (false) or toggles the panel; resolves once the listing loaded. */
  toggle(open = !this.open) {
    this.open = open;
    this.box.hidden = !open;
    if (!open) return Promise.resolve();
    return this.state === 'ok' ? Promise.resolve(this.render()) : this.load();
  }

  /** Loads `/api/library` and shows it. */
  async load() {
    this.state = 'loading';
    this.render();
    try {
      const r = await fetch(`${this.base}api/library`, { cache: 'no-store' });
      if (!r.ok) throw new Error(`HTTP ${r.status}`);
      const body = await r.json();
      this.components = Array.isArray(body?.components) ? body.components : [];
      this.state = 'ok';
    } catch (e) {
      this.state = 'error';
      this.message = `cannot load the library: ${e.message}`;
    }
    this.render();
  }

  /** The component of the listing named `id`, or null. */
  component(id) {
    return this.components.find((c) => c && c.id === id) || null;
  }

  /** Shows component `id`'s documentation in the panel's frame (null hides it). */
  showDocs(id) {
    const row = id ? this.rows.find((r) => r.id === id) || libraryRows(this.components, '', this.base).find((r) => r.id === id) : null;
    const pane = this.frame.parentElement;
    if (!row || !row.docs) {
      this.docsOf = null;
      pane.hidden = true;
      this.frame.removeAttribute('src');
      return;
    }
    this.docsOf = id;
    pane.hidden = false;
    pane.querySelector('.docs-title').textContent = row.name;
    const link = pane.querySelector('a.docs-tab');
    link.href = row.docs;
    this.frame.src = row.docs;
  }

  /** Renders the rows (after a search, a load, a role change). */
  render() {
    const list = this.list;
    list.replaceChildren();
    if (this.state === 'loading' || this.state === 'idle') {
      list.appendChild(el('p', 'hint', 'loading…'));
      this.rows = [];
      return;
    }
    if (this.state === 'error') {
      list.appendChild(el('p', 'hint blocked', this.message));
      this.rows = [];
      return;
    }
    this.rows = libraryRows(this.components, this.query, this.base);
    const refusal = placeRefusal(this.session.role);
    const adds = this.box.querySelector('.library-upload');
    if (adds) adds.hidden = Boolean(refusal);
    const why = this.box.querySelector('.library-why');
    why.textContent = refusal || 'Drag a row into the view, or "place" then click a floor or a desk top (Esc cancels).';
    why.className = refusal ? 'library-why hint blocked' : 'library-why hint';
    if (!this.rows.length) {
      list.appendChild(el('p', 'hint', this.components.length ? 'No component matches.' : 'The library is empty.'));
      return;
    }
    const table = el('table');
    for (const row of this.rows) {
      const tr = el('tr');
      tr.dataset.component = row.id;
      if (!refusal) {
        tr.className = 'draggable';
        tr.title = `Drag ${row.id} into the view to place it`;
        tr.addEventListener('pointerdown', (e) => {
          if (e.button !== 0 || e.target.closest('button, a, input')) return;
          e.preventDefault(); // no text selection while dragging
          this.onDragStart(row.id, e);
        });
      }
      const thumb = el('td', 'thumb');
      if (this.thumbnails) {
        const img = el('img');
        img.alt = '';
        img.width = img.height = 48;
        img.draggable = false;
        const url = this.thumbnails.cached(row.id);
        if (url) img.src = url;
        else this.thumbnails.get(row.id).then((u) => (img.src = u), () => img.classList.add('none'));
        thumb.appendChild(img);
      }
      tr.appendChild(thumb);
      const name = el('td', 'name');
      name.appendChild(el('b', null, row.name));
      name.appendChild(el('span', 'id', row.id));
      tr.appendChild(name);
      tr.appendChild(el('td', 'num', row.mass));
      tr.appendChild(el('td', 'num', row.power));
      tr.appendChild(el('td', 'num', row.flux));
      const actions = el('td', 'actions');
      if (row.docs) {
        const doc = el('button', 'doc', 'doc');
        doc.type = 'button';
        doc.title = `The documentation of ${row.id}`;
        doc.addEventListener('click', () => this.showDocs(row.id));
        actions.appendChild(doc);
      }
      if (!refusal) {
        const place = el('button', 'place', 'place');
        place.type = 'button';
        place.title = `Place ${row.id}: click a surface in the view`;
        place.addEventListener('click', () => this.onPlace(row.id));
        actions.appendChild(place);
      }
      tr.appendChild(actions);
      table.appendChild(tr);
    }
    list.appendChild(table);
  }
}
