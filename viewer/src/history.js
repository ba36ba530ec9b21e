// Undo, redo and the project's history: the keys (Ctrl+Z, Ctrl+Shift+Z, Ctrl+Y; Cmd on
// macOS) that send the `undo` and `redo` orders (docs/protocol.md), and the history panel:
// the stored changes of `GET /api/history` (viewer/SERVER_API.md), each with a link to the
// scene as it was (`/api/revisions/{rev}.wrl`) and, for designers and admins, `restore`.
// Text from users (authors, object names) always goes through textContent.
import { ROLES } from './session.js';

export const HISTORY_LIMIT = 100; // rows per request (the server allows up to 500)
const REFRESH_DEBOUNCE_MS = 400; // a burst of changes (a drag's moves) costs one request
const TARGETS_SHOWN = 3; // a restore names every object: the row shows the first few

/**
 * The letter a key event types, lower case: the layout's (AZERTY's Z is where QWERTY's W
 * is), or for a layout without Latin letters the key's place (`KeyZ`).
 */
function keyLetter(e) {
  const k = typeof e.key === 'string' ? e.key.toLowerCase() : '';
  if (/^[a-z]$/.test(k)) return k;
  const m = /^Key([A-Z])$/.exec(e.code || '');
  return m ? m[1].toLowerCase() : null;
}

/**
 * What a key press asks of the history: 'undo' (Ctrl+Z), 'redo' (Ctrl+Shift+Z, Ctrl+Y), or
 * null. On macOS Cmd takes Ctrl's place. Never while typing (the chat's own undo), never with
 * Alt (AltGr is Ctrl+Alt on Windows, and types letters).
 * @param {{key?: string, code?: string, ctrlKey?: boolean, metaKey?: boolean, shiftKey?: boolean, altKey?: boolean}} e
 * @param {{mac?: boolean, typing?: boolean}} [o]
 * @returns {'undo' | 'redo' | null}
 */
export function undoKeyAction(e, { mac = false, typing = false } = {}) {
  if (typing || e.altKey) return null;
  const mod = mac ? e.metaKey && !e.ctrlKey : e.ctrlKey && !e.metaKey;
  if (!mod) return null;
  const letter = keyLetter(e);
  if (letter === 'z') return e.shiftKey ? 'redo' : 'undo';
  if (letter === 'y' && !e.shiftKey) return 'redo';
  return null;
}

function pad(x) {
  return String(x).padStart(2, '0');
}

/**
 * A change's time in local time: "14:03:27" today, "2026-12-23 14:03:27" before.
 * @param {number} ms Unix milliseconds
 * @param {number} now
 */
export function formatTime(ms, now = Date.now()) {
  const d = new Date(ms);
  const n = new Date(now);
  const time = `${pad(d.getHours())}:${pad(d.getMinutes())}:${pad(d.getSeconds())}`;
  if (d.getFullYear() === n.getFullYear() && d.getMonth() === n.getMonth() && d.getDate() === n.getDate()) return time;
  return `${d.getFullYear()}-${pad(d.getMonth() + 1)}-${pad(d.getDate())} ${time}`;
}

/**
 * One row of the panel for an `/api/history` entry.
 * @param {{revision: number, scene_revision: number, at_ms: number, author: string | null, verb: string, targets: string[]}} e
 * @param {number} now
 * @param {string} [base] the project's base path (`/` or `/p/NAME/`, project.js)
 */
export function historyRow(e, now = Date.now(), base = '/') {
  const targets = Array.isArray(e.targets) ? e.targets : [];
  const first = targets.slice(0, TARGETS_SHOWN).join(', ');
  return {
    revision: e.revision,
    sceneRevision: e.scene_revision,
    time: formatTime(e.at_ms, now),
    author: e.author || '–',
    verb: e.verb,
    targets: targets.length > TARGETS_SHOWN ? `${first} +${targets.length - TARGETS_SHOWN} more` : first,
    allTargets: targets.join(', '),
    open: `${base}api/revisions/${encodeURIComponent(e.revision)}.wrl`,
  };
}

/** Whether `role` may restore a past revision (the order needs the right to assemble). */
export function canRestore(role) {
  return ROLES.indexOf(role) >= ROLES.indexOf('designer');
}

function el(tag, cls, text) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (text != null) e.textContent = text;
  return e;
}

/** The history panel: hidden until toggled; refreshed while open when changes arrive. */
export class HistoryPanel {
  /**
   * @param {object} o
   * @param {import('./session.js').Session} o.session where `restore` goes, whose role decides the buttons
   * @param {(text: string) => void} o.toast
   * @param {HTMLElement} o.box the panel
   * @param {HTMLElement} o.body where the rows go
   * @param {string} [o.base] the project's base path (`/` or `/p/NAME/`, project.js)
   */
  constructor({ session, toast, box, body, base = '/' }) {
    this.session = session;
    this.base = base;
    this.toast = toast;
    this.box = box;
    this.body = body;
    this.open = false;
    /** The rows shown, newest first (historyRow's form). */
    this.rows = [];
    /** 'idle', 'loading', 'ok', 'none' (a server without a store), 'error'. */
    this.state = 'idle';
    this.message = '';
    this.more = false;
    this.timer = null;
    this.loads = 0; // completed loads (for tests: a refresh happened)
    this.generation = 0; // a newer load supersedes an older one still under way
  }

  /** Opens or closes the panel (toggles when `open` is not a boolean); loads when opened. */
  toggle(open) {
    this.open = typeof open === 'boolean' ? open : !this.open;
    this.box.hidden = !this.open;
    if (this.open) return this.refresh();
    return Promise.resolve();
  }

  /** Loads the newest changes again, when open, after a pause (changes come in bursts). */
  scheduleRefresh() {
    if (!this.open) return;
    if (this.timer) clearTimeout(this.timer);
    this.timer = setTimeout(() => {
      this.timer = null;
      this.refresh();
    }, REFRESH_DEBOUNCE_MS);
  }

  /** Loads the newest HISTORY_LIMIT changes. */
  async refresh() {
    const generation = ++this.generation;
    if (!this.rows.length) {
      this.state = 'loading';
      this.render();
    }
    const result = await this.load(null);
    if (generation !== this.generation) return;
    if (result.rows) {
      this.rows = result.rows;
      this.more = result.rows.length === HISTORY_LIMIT;
    }
    this.finish(result);
  }

  /** Loads the changes before the oldest shown. */
  async older() {
    const oldest = this.rows.length ? this.rows[this.rows.length - 1].revision : null;
    if (oldest == null) return;
    const generation = ++this.generation;
    const result = await this.load(oldest);
    if (generation !== this.generation) return;
    if (result.rows) {
      this.rows = this.rows.concat(result.rows);
      this.more = result.rows.length === HISTORY_LIMIT;
    }
    this.finish(result);
  }

  finish(result) {
    this.state = result.state;
    this.message = result.message || '';
    this.loads++;
    this.render();
  }

  /** One request: {state, rows} or {state, message}. */
  async load(before) {
    const url = `${this.base}api/history?limit=${HISTORY_LIMIT}${before != null ? `&before=${encodeURIComponent(before)}` : ''}`;
    let response;
    try {
      response = await fetch(url, { cache: 'no-store' });
    } catch (e) {
      return { state: 'error', message: `cannot load the history: ${e.message}` };
    }
    if (response.status === 404) return { state: 'none', message: 'This session keeps no history (the server runs without a store).' };
    if (response.status === 401) return { state: 'error', message: 'Sign in to see the history (open your invitation link).' };
    if (!response.ok) return { state: 'error', message: `cannot load the history: HTTP ${response.status}` };
    let entries;
    try {
      entries = await response.json();
    } catch (e) {
      return { state: 'error', message: `the history is not JSON: ${e.message}` };
    }
    if (!Array.isArray(entries)) return { state: 'error', message: 'the history is not a list' };
    const now = Date.now();
    return { state: 'ok', rows: entries.map((e) => historyRow(e, now, this.base)) };
  }

  /** Asks, then brings the scene back to `revision` (one new, undoable change). */
  restore(revision) {
    if (!window.confirm(`Bring the whole scene back to revision ${revision}? (This is one new change: undo takes it back.)`)) {
      return Promise.resolve(null);
    }
    return this.session.order({ type: 'restore', revision }).catch((e) => {
      this.toast(`restore refused: ${e.reason || e.message}`);
      throw e;
    });
  }

  /** The rows, or what the panel has instead of rows. */
  render() {
    if (!this.open) return;
    const body = this.body;
    body.replaceChildren();
    if (this.state === 'loading' && !this.rows.length) {
      body.appendChild(el('p', 'hint', 'loading…'));
      return;
    }
    if (this.state === 'none' || (this.state === 'error' && !this.rows.length)) {
      body.appendChild(el('p', this.state === 'none' ? 'hint none' : 'hint blocked', this.message));
      return;
    }
    if (this.state === 'error') body.appendChild(el('p', 'hint blocked', this.message));
    if (!this.rows.length) {
      body.appendChild(el('p', 'hint', 'No changes yet.'));
      return;
    }
    const restore = canRestore(this.session.role);
    const table = el('table');
    const head = el('tr');
    for (const h of ['rev', 'time', 'author', 'change', 'objects', '']) head.appendChild(el('th', null, h));
    table.appendChild(head);
    for (const row of this.rows) {
      const tr = el('tr');
      tr.dataset.revision = String(row.revision);
      tr.appendChild(el('td', 'rev', String(row.revision)));
      tr.appendChild(el('td', 'time', row.time));
      tr.appendChild(el('td', 'author', row.author));
      tr.appendChild(el('td', 'verb', row.verb));
      const targets = el('td', 'targets', row.targets);
      targets.title = row.allTargets;
      tr.appendChild(targets);
      const actions = el('td', 'actions');
      const open = el('a', 'open', 'open');
      open.href = row.open;
      open.target = '_blank';
      open.rel = 'noopener';
      open.title = `the scene at revision ${row.revision} (VRML97, read-only)`;
      actions.appendChild(open);
      if (restore) {
        const b = el('button', 'restore', 'restore');
        b.title = `bring the scene back to revision ${row.revision}`;
        b.addEventListener('click', () => this.restore(row.revision).catch(() => {}));
        actions.appendChild(b);
      }
      tr.appendChild(actions);
      table.appendChild(tr);
    }
    body.appendChild(table);
    if (this.more) {
      const b = el('button', 'older', 'older changes');
      b.addEventListener('click', () => this.older());
      body.appendChild(b);
    }
  }
}
