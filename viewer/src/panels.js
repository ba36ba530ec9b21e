// The viewer's panels: the toolbar (the project and its switcher, navigation, gizmo, display
// mode, exposure, undo, redo, history, sign out) with the false-colour legend, users and
// chat, the selected object, the status bar with the connection and the lighting status,
// toasts, and the notice that says why the viewer cannot join. Text from users always goes through textContent.
import { sharedUniforms, LUX_MIN, LUX_MAX, MODE_FALSE_COLOUR_LUMINANCE } from './radiosity_material.js';
import { legendElement } from './grids.js';
import { pageTitle, showSwitcher } from './project.js';

const REFERENCE_LUMINANCE = 250; // cd/m² that maps to 1 before tone mapping at 0 EV

/** document.getElementById, failing loudly when the page lacks an element. */
function byId(id) {
  const el = document.getElementById(id);
  if (!el) throw new Error(`viewer page lacks #${id}`);
  return el;
}

/** A new element `tag` of class `cls` holding `text` (as text, never HTML). */
export function el(tag, cls, text) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (text != null) e.textContent = text;
  return e;
}

function safeColour(c) {
  return /^#[0-9a-fA-F]{6}$/.test(c || '') ? c : '#888888';
}

/** Shows a message for a few seconds. */
function showToast(text) {
  const box = byId('toasts');
  const t = el('div', null, text);
  box.appendChild(t);
  setTimeout(() => t.remove(), 5000);
}

/** The present users, oneself marked. */
function renderUsers(session) {
  const box = byId('users');
  box.replaceChildren();
  for (const a of session.users.values()) {
    const u = el('span', 'user', `${a.name}${a.id === session.user ? ' (you)' : ''} · ${a.role}`);
    u.style.setProperty('--c', safeColour(a.colour));
    box.appendChild(u);
  }
}

/** The chat log, newest at the bottom. */
function renderChat(lines, users) {
  const log = byId('chat-log');
  log.replaceChildren();
  for (const line of lines.slice(-100)) {
    const row = el('div', 'line');
    const who = el('b', null, `${line.name}: `);
    const colour = users && users.get(line.from) ? users.get(line.from).colour : null;
    if (colour) who.style.setProperty('--c', safeColour(colour));
    row.appendChild(who);
    row.appendChild(document.createTextNode(line.text));
    log.appendChild(row);
  }
  log.scrollTop = log.scrollHeight;
}

const docsKnown = new Map(); // url -> Promise<boolean>

/** The object panel for `info` ({name, cls, path, materials, lease, blocked, hint, docs}) or null. */
function renderObject(info) {
  byId('object-name').textContent = info ? info.name : 'No selection';
  byId('object-class').textContent = info ? info.cls : '–';
  byId('object-path').textContent = info ? info.path : '–';
  byId('object-material').textContent = info && info.materials.length ? info.materials.join(', ') : '–';
  const lease = byId('object-lease');
  lease.textContent = info ? info.lease : '–';
  lease.className = info && info.lease.startsWith('held by') && info.lease !== 'held by you' ? 'blocked' : '';
  const hint = byId('object-hint');
  hint.textContent = info ? info.hint : 'Click an object to select it; click again to select the part under it.';
  hint.className = info && info.blocked ? 'hint blocked' : 'hint';
  const docs = byId('object-docs');
  docs.replaceChildren(document.createTextNode(info ? 'checking…' : '–'));
  if (!info) return;
  const url = info.docs;
  if (!docsKnown.has(url)) {
    docsKnown.set(url, fetch(url, { method: 'HEAD' }).then((r) => r.ok, () => false));
  }
  docsKnown.get(url).then((ok) => {
    if (byId('object-name').textContent !== info.name) return;
    if (ok) {
      const a = el('a', null, 'documentation');
      a.href = url;
      a.target = '_blank';
      a.rel = 'noopener';
      docs.replaceChildren(a);
    } else {
      docs.replaceChildren(document.createTextNode('none'));
    }
  });
}

function fmt(x, digits = 2) {
  if (x == null || !Number.isFinite(x)) return '–';
  if (x !== 0 && (Math.abs(x) < 1e-2 || Math.abs(x) >= 1e5)) return x.toExponential(digits - 1);
  return x.toFixed(digits);
}

const LIGHTING_WORDS = {
  converging: 'solving…',
  converged: 'converged',
  budget: 'best so far, refining…',
  'not-converged': 'not converged (iteration limit)',
  failed: 'failed',
};

/**
 * The status bar's lighting line for a `lighting` status (docs/protocol.md), or for none yet:
 * its text and its class (the state, for the colour).
 * @returns {{text: string, className: string}}
 */
export function lightingLine(lighting) {
  if (!lighting) return { text: 'lighting: no solution yet', className: '' };
  const parts = [`lighting: ${LIGHTING_WORDS[lighting.state] || lighting.state}`];
  if (lighting.scene_revision != null) parts.push(`of scene ${lighting.scene_revision}`);
  if (lighting.error != null) parts.push(`error ${fmt(lighting.error)}`);
  else if (lighting.residual != null) parts.push(`residual ${fmt(lighting.residual)}`);
  if (lighting.pending) parts.push(`${lighting.pending} links to refine`);
  if (lighting.iterations != null) parts.push(`${lighting.iterations} iterations`);
  if (lighting.elements != null) parts.push(`${lighting.elements} elements`);
  if (lighting.links != null) parts.push(`${lighting.links} links`);
  if (lighting.seconds != null) parts.push(`${fmt(lighting.seconds)} s`);
  if (lighting.message) parts.push(lighting.message);
  return { text: parts.join(' · '), className: lighting.state };
}

/** The status bar: connection, revisions, textures shown, lighting (state, error estimate, work). */
function renderStatus({ session, connection, lighting, geometryRevision, textures }) {
  const conn = byId('status-connection');
  conn.textContent = connection;
  conn.className = /^reconnecting/.test(connection) ? 'reconnecting' : /^disconnected/.test(connection) ? 'failed' : '';
  // The avatar's name: on a server with accounts it is the account's, not the URL's.
  const name = session.users.get(session.user)?.name ?? session.askedName;
  byId('status-user').textContent = session.user != null ? `${name} (user ${session.user} · ${session.role})` : '';
  byId('status-revision').textContent = `revision ${session.revision} · scene ${session.sceneRevision}${geometryRevision >= 0 && geometryRevision !== session.sceneRevision ? ` (shown ${geometryRevision})` : ''}`;
  const { current, announced } = textures.progress();
  byId('status-textures').textContent = `textures ${current}/${announced}`;
  const light = byId('status-lighting');
  const line = lightingLine(lighting);
  light.textContent = line.text;
  light.className = line.className;
}

/**
 * Whether the false-colour legend shows in display mode `mode` (0 luminance, 1 lux in false
 * colour, 2 luminance in false colour): in the false-colour modes only.
 */
export function legendShown(mode) {
  return Number(mode) === 1 || Number(mode) === 2;
}

/**
 * The false-colour legend: of lux on a log scale (mode 1), or of cd/m² from 0 to `lumMax` on
 * the report's ramp (mode 2); hidden otherwise.
 */
function renderLegend(mode, luxMin, luxMax, lumMax) {
  const box = byId('legend');
  box.hidden = !legendShown(mode);
  const key = mode === MODE_FALSE_COLOUR_LUMINANCE ? `cd:${lumMax}` : 'lux';
  if (box.hidden || box.dataset.key === key) return;
  box.textContent = '';
  box.dataset.key = key;
  if (mode === MODE_FALSE_COLOUR_LUMINANCE) {
    box.appendChild(legendElement(lumMax, 'cd/m²'));
    return;
  }
  const wrap = el('div');
  const bar = el('div', 'bar');
  bar.style.background = 'linear-gradient(to right, #2020a0, #00c0ff, #00e060, #ffe000, #ff2000)';
  const ticks = el('div', 'ticks');
  const lo = Math.log10(luxMin);
  const hi = Math.log10(luxMax);
  for (const v of [10, 30, 100, 300, 1000, 3000]) {
    if (Math.log10(v) < lo - 1e-9 || Math.log10(v) > hi + 1e-9) continue;
    ticks.appendChild(el('span', null, String(v)));
  }
  wrap.appendChild(bar);
  wrap.appendChild(ticks);
  box.appendChild(el('span', null, 'lux'));
  box.appendChild(wrap);
}

/**
 * The project's name in the toolbar and the title, and the switcher: the projects of
 * `/api/projects`, each a link to its `/p/NAME/`, the shown one marked; hidden when there is
 * one project or none listed (a server in memory answers 404).
 * @param {import('./project.js').Project} project
 */
function renderProject(project) {
  // At the root the name is known when the listing says (one project, or one marked default).
  byId('project-name').textContent = project.name ?? (project.state === 'idle' ? '…' : 'default project');
  document.title = pageTitle(project.name);
  const box = byId('project-switcher');
  const list = byId('project-list');
  list.replaceChildren();
  box.hidden = !showSwitcher(project.entries);
  if (box.hidden) {
    box.open = false;
    return;
  }
  for (const entry of project.entries) {
    const li = el('li', entry.current ? 'current' : null);
    li.dataset.project = entry.name;
    const a = el('a', null, entry.name);
    a.href = entry.href;
    if (entry.current) a.setAttribute('aria-current', 'page');
    li.appendChild(a);
    if (entry.role) li.appendChild(el('span', 'role', entry.role));
    list.appendChild(li);
  }
}

/** Offers to join again (after the automatic attempts gave up). */
function showReconnect(onClick) {
  const bar = byId('status');
  if (bar.querySelector('button.reconnect')) return;
  const b = el('button', 'reconnect', 'Reconnect');
  b.addEventListener('click', () => {
    b.remove();
    onClick();
  });
  bar.prepend(b);
}

/** The factor the shader's exposure uniform takes for `ev` stops. */
export function exposureScale(ev) {
  return Math.pow(2, ev) / REFERENCE_LUMINANCE;
}

/** How the toolbar writes `ev` stops: "+1.5 EV", "-2.0 EV". */
export function exposureLabel(ev) {
  return `${ev >= 0 ? '+' : ''}${ev.toFixed(1)} EV`;
}

/** The panels' state (the latest lighting status, the toasts shown) and their controls. */
export class Panels {
  /**
   * @param {object} o
   * @param {import('./session.js').Session} o.session
   * @param {import('./world.js').World} o.world whose geometry revision the status shows
   * @param {import('./textures.js').Textures} o.textures whose progress the status shows
   * @param {(mode: string) => void} o.onNavMode the navigation select changed
   * @param {(mode: string) => void} o.onGizmoMode the gizmo select changed
   * @param {() => string} o.connection the status bar's connection word
   * @param {() => void} o.onUndo the undo button
   * @param {() => void} o.onRedo the redo button
   * @param {() => void} o.onHistory the history button
   * @param {() => void} o.onSignOut the sign-out form is being sent (the session should end first)
   */
  constructor({ session, world, textures, onNavMode, onGizmoMode, connection, onUndo, onRedo, onHistory, onSignOut }) {
    this.session = session;
    this.world = world;
    this.textures = textures;
    this.connection = connection;
    /** The latest lighting status, or null. */
    this.lighting = null;
    /** Every message toasted, oldest first. */
    this.errors = [];
    byId('exposure').addEventListener('input', (e) => this.setExposure(e.target.value));
    byId('display-mode').addEventListener('change', (e) => this.setDisplayMode(e.target.value));
    byId('nav-mode').addEventListener('change', (e) => onNavMode(e.target.value));
    byId('gizmo-mode').addEventListener('change', (e) => onGizmoMode(e.target.value));
    byId('undo').addEventListener('click', () => onUndo());
    byId('redo').addEventListener('click', () => onRedo());
    byId('history-toggle').addEventListener('click', () => onHistory());
    byId('history-close').addEventListener('click', () => onHistory(false));
    // A plain form: the server clears the cookie and sends the browser back to `/`.
    byId('signout-form').addEventListener('submit', () => onSignOut());
    byId('chat-form').addEventListener('submit', (e) => {
      e.preventDefault();
      const input = byId('chat-input');
      const text = input.value.trim();
      if (!text) return;
      session
        .order({ type: 'chat', text })
        .then(() => {
          input.value = '';
        })
        .catch((err) => this.toast(`chat refused: ${err.reason || err.message}`));
    });
  }

  /** Shows `text` for a few seconds, and keeps it in `errors`. */
  toast(text) {
    showToast(text);
    this.errors.push(text);
  }

  /** The users list. */
  showUsers() {
    renderUsers(this.session);
  }

  /** The chat log. */
  showChat() {
    renderChat(this.session.chat, this.session.users);
  }

  /** The object panel for `info` ({name, cls, path, materials, lease, blocked, hint, docs}) or null. */
  showObject(info) {
    renderObject(info);
  }

  /** Keeps and shows a lighting status. */
  setLighting(status) {
    this.lighting = status;
    this.showStatus();
  }

  /** The status bar. */
  showStatus() {
    renderStatus({ session: this.session, connection: this.connection(), lighting: this.lighting, geometryRevision: this.world.sceneRevision, textures: this.textures });
  }

  /** Sets the exposure to `ev` stops (ignored when not a number), slider and label too. */
  setExposure(ev) {
    const v = Number(ev);
    if (!Number.isFinite(v)) return;
    sharedUniforms.exposure.value = exposureScale(v);
    byId('exposure').value = String(v);
    byId('exposure-value').textContent = exposureLabel(v);
  }

  /**
   * Shows luminance (0), illuminance in false colour (1) or luminance in false colour (2),
   * the last two with their legend. Returns the mode shown.
   */
  setDisplayMode(m) {
    const mode = [0, 1, 2].includes(Number(m)) ? Number(m) : 0;
    sharedUniforms.mode.value = mode;
    byId('display-mode').value = String(mode);
    renderLegend(mode, LUX_MIN, LUX_MAX, sharedUniforms.lumMax.value);
    return mode;
  }

  /** The top of the luminance false colour's scale, cd/m² (its legend follows). */
  setLuminanceScale(max) {
    if (!(Number.isFinite(max) && max > 0)) return;
    sharedUniforms.lumMax.value = max;
    renderLegend(sharedUniforms.mode.value, LUX_MIN, LUX_MAX, max);
  }

  /** Shows the gizmo mode chosen with a key. */
  showGizmoMode(mode) {
    byId('gizmo-mode').value = mode;
  }

  /** Offers to join again (`onClick`) when the automatic attempts gave up. */
  offerReconnect(onClick) {
    showReconnect(onClick);
  }

  /** Takes the offer to reconnect away (the connection is back). */
  hideReconnect() {
    const b = byId('status').querySelector('button.reconnect');
    if (b) b.remove();
  }

  /** Whether the history button shows the panel open; the panel goes under the toolbar (which wraps on narrow windows). */
  showHistoryOpen(open) {
    byId('history-toggle').setAttribute('aria-pressed', String(open));
    if (open) byId('history-panel').style.top = `${Math.round(byId('toolbar').getBoundingClientRect().bottom) + 8}px`;
  }

  /** The project's name (toolbar, title) and the project switcher. */
  showProject(project) {
    renderProject(project);
  }

  /** Shows the sign-out control (on a server with accounts). */
  showSignOut(show) {
    byId('signout-form').hidden = !show;
  }

  /** A message that stays in the middle of the view (why the viewer cannot join), or none. */
  showNotice(text) {
    const box = byId('notice');
    box.textContent = text || '';
    box.hidden = !text;
  }
}
