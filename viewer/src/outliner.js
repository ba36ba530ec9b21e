// The outliner: the scene's object tree (the session's objects, by parent) with a search box;
// a click on a row selects the object in the view, and the object selected in the view is the
// highlighted row (its ancestors opened, scrolled to). Names go through textContent.
import { el } from './panels.js';

/** At most this many rows are drawn (a big scene has thousands of objects). */
export const OUTLINE_LIMIT = 400;

/**
 * The outliner's rows, depth first in the session's order, the root left out (its children
 * are depth 0). Without a query, a node's children show when it is in `expanded`; with one
 * (case-insensitive, part of the name), the rows are the matching objects and their
 * ancestors, all open. At most `limit` rows; `more` counts the rest.
 * @param {Iterable<{name: string, parent: string | null, class?: string}>} objects
 * @param {{query?: string, expanded?: Set<string>, selected?: string | null, limit?: number}} [o]
 * @returns {{rows: Array<{name: string, depth: number, cls: string | null, children: number, open: boolean, match: boolean, selected: boolean}>, more: number}}
 */
export function outlineRows(objects, { query = '', expanded = new Set(), selected = null, limit = OUTLINE_LIMIT } = {}) {
  const byName = new Map();
  const children = new Map();
  const roots = [];
  for (const o of objects) {
    if (!o || typeof o.name !== 'string') continue;
    byName.set(o.name, o);
  }
  for (const o of byName.values()) {
    if (o.parent != null && byName.has(o.parent)) {
      if (!children.has(o.parent)) children.set(o.parent, []);
      children.get(o.parent).push(o.name);
    } else {
      roots.push(o.name);
    }
  }
  const q = String(query || '').trim().toLowerCase();
  // What is shown: with a query, the matches and their ancestors; else everything reachable.
  let shown = null;
  if (q) {
    shown = new Set();
    for (const name of byName.keys()) {
      if (!name.toLowerCase().includes(q)) continue;
      for (let n = name, guard = 0; n != null && !shown.has(n) && guard < 10000; guard++) {
        shown.add(n);
        n = byName.get(n)?.parent ?? null;
      }
    }
  }
  const rows = [];
  let more = 0;
  const visit = (name, depth) => {
    const kids = (children.get(name) || []).filter((c) => !shown || shown.has(c));
    const open = q ? true : expanded.has(name);
    if (depth >= 0) {
      if (rows.length < limit) {
        const o = byName.get(name);
        rows.push({ name, depth, cls: o.class ?? null, children: kids.length, open: open && kids.length > 0, match: !!q && name.toLowerCase().includes(q), selected: name === selected });
      } else {
        more++;
      }
    }
    if (depth < 0 || open) for (const c of kids) visit(c, depth + 1);
  };
  // The root (one, normally: `world`) is not a row; its children are depth 0.
  for (const r of roots) if (!shown || shown.has(r)) visit(r, -1);
  return { rows, more };
}

/** The ancestors of `name` (its parent first), from the session's objects by name. */
export function ancestorsOf(objects, name) {
  const out = [];
  let n = objects.get(name)?.parent ?? null;
  for (let guard = 0; n != null && guard < 10000; guard++) {
    out.push(n);
    n = objects.get(n)?.parent ?? null;
  }
  return out;
}

/** The outliner panel. */
export class Outliner {
  /**
   * @param {object} o
   * @param {import('./session.js').Session} o.session whose objects it lists
   * @param {HTMLElement} o.box the panel (a search input, a `.outline-list`)
   * @param {(name: string) => void} o.onSelect a row was clicked
   * @param {import('./viewstate.js').ViewState | null} [o.view] what this view hides and locks (the rows' eye and padlock)
   * @param {(kind: string, name: string) => void} [o.onView] an eye ('hidden') or a padlock ('locked') was toggled
   */
  constructor({ session, box, onSelect, view = null, onView = () => {} }) {
    this.view = view;
    this.onView = onView;
    this.session = session;
    this.box = box;
    this.onSelect = onSelect;
    this.open = false;
    this.query = '';
    this.expanded = new Set();
    this.selected = null;
    /** The rows drawn. */
    this.rows = [];
    this.more = 0;
    this.list = box.querySelector('.outline-list');
    this.search = box.querySelector('input[type=search]');
    this.search.addEventListener('input', () => {
      this.query = this.search.value;
      this.render();
    });
    this.scheduled = false;
  }

  /** Opens (true), closes (false) or toggles the panel. */
  toggle(open = !this.open) {
    this.open = open;
    this.box.hidden = !open;
    if (open) this.render(true);
  }

  /** The object selected in the view (null: none): its row is highlighted, shown (its ancestors opened) and scrolled to. */
  setSelected(name) {
    if (name === this.selected) return;
    this.selected = name;
    if (name) for (const a of ancestorsOf(this.session.objects, name)) this.expanded.add(a);
    if (this.open) this.render(true);
  }

  /** Draws again at the next frame (the objects changed). */
  scheduleRender() {
    if (!this.open || this.scheduled) return;
    this.scheduled = true;
    requestAnimationFrame(() => {
      this.scheduled = false;
      this.render();
    });
  }

  /** Draws the rows; `reveal`: scrolls the selected row into view. */
  render(reveal = false) {
    if (!this.open) return;
    const { rows, more } = outlineRows(this.session.objects.values(), { query: this.query, expanded: this.expanded, selected: this.selected });
    const view = this.view;
    for (const row of rows) {
      row.hidden = !!view && view.hidden.has(row.name);
      row.locked = !!view && view.locked.has(row.name);
    }
    this.rows = rows;
    this.more = more;
    const list = this.list;
    list.replaceChildren();
    let selectedRow = null;
    for (const row of rows) {
      const li = el('div', `row${row.selected ? ' selected' : ''}${row.match ? ' match' : ''}`);
      li.dataset.object = row.name;
      li.style.paddingLeft = `${row.depth * 12 + 2}px`;
      const twisty = el('span', 'twisty', row.children ? (row.open ? '▾' : '▸') : '');
      if (row.children && !this.query) {
        twisty.addEventListener('click', (e) => {
          e.stopPropagation();
          if (row.open) this.expanded.delete(row.name);
          else this.expanded.add(row.name);
          this.render();
        });
      }
      li.appendChild(twisty);
      li.appendChild(el('span', 'label', row.name));
      if (row.cls) li.appendChild(el('span', 'cls', row.cls));
      if (view) {
        for (const [kind, on, off, what] of [
          ['hidden', '◌', '👁', 'Show or hide it and what it holds, in this view only'],
          ['locked', '🔒', '🔓', 'Lock or unlock it and what it holds for picking, in this view only'],
        ]) {
          const set = row[kind];
          const b = el('button', `toggle ${kind}${set ? ' on' : ''}`, set ? on : off);
          b.type = 'button';
          b.title = what;
          b.setAttribute('aria-pressed', String(set));
          b.addEventListener('click', (e) => {
            e.stopPropagation();
            view.toggle(kind, row.name);
            this.onView(kind, row.name);
            this.render();
          });
          li.appendChild(b);
        }
      }
      li.addEventListener('click', () => this.onSelect(row.name));
      list.appendChild(li);
      if (row.selected) selectedRow = li;
    }
    if (!rows.length) list.appendChild(el('p', 'hint', this.query ? 'No object matches.' : 'No objects.'));
    if (more) list.appendChild(el('p', 'hint', `… and ${more} more: search to narrow.`));
    if (reveal && selectedRow) selectedRow.scrollIntoView({ block: 'nearest' });
  }
}
