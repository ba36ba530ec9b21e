// A component's declared figures in the object panel: mass (kg), electrical power (W) and
// luminous flux (lm), from the snapshot's objects (docs/protocol.md) and kept up to date by
// `SetComponent` modifications. Designers and admins edit them: Enter sends one
// `set-component` order with the fields that changed (the Expert's power, load and lighting
// rules follow); the others read them. Shown for groups only (the figures belong to a
// component instance, a DEF-named Transform).
import { bindForm } from './form.js';
import { canAssemble } from './library.js';

/** The fields: `set-component` key, label, unit. */
export const FIGURE_FIELDS = [
  ['power_w', 'power', 'W'],
  ['mass_kg', 'mass', 'kg'],
  ['flux_lm', 'flux', 'lm'],
];

/** The fields' text for an object entry: '' for a figure it does not declare. */
export function figureValues(entry) {
  const out = {};
  for (const [key] of FIGURE_FIELDS) {
    const v = entry ? entry[key] : null;
    out[key] = Number.isFinite(v) ? String(Math.round(v * 1000) / 1000) : '';
  }
  return out;
}

/**
 * The `set-component` order for the fields `values` (text by key) of object `name` whose entry
 * is `entry`: `{order}` with the figures that changed, `{none: true}` when none did, or
 * `{error}` for a field that is not a non-negative number (a decimal comma is read as a point).
 * An emptied field is left as it was (the protocol sets figures; it does not clear them).
 */
export function figuresOrder(name, entry, values) {
  const order = { type: 'set-component', object: name };
  let changed = false;
  for (const [key, label, unit] of FIGURE_FIELDS) {
    const text = String(values[key] ?? '').trim().replace(',', '.');
    if (!text) continue;
    const v = /^[+]?(\d+(\.\d*)?|\.\d+)([eE][-+]?\d+)?$/.test(text) ? Number(text) : NaN;
    if (!Number.isFinite(v)) return { error: `${label} is not a non-negative number: '${values[key]}' (${unit})` };
    const before = entry ? entry[key] : undefined;
    if (Number.isFinite(before) && Math.abs(before - v) < 1e-6) continue;
    order[key] = v;
    changed = true;
  }
  return changed ? { order } : { none: true };
}

/** The object panel's figures form. */
export class FiguresForm {
  /**
   * @param {object} o
   * @param {HTMLFormElement} o.form with inputs named power_w, mass_kg, flux_lm
   * @param {import('./session.js').Session} o.session
   * @param {(text: string) => void} o.toast
   */
  constructor({ form, session, toast }) {
    this.form = form;
    this.session = session;
    this.toast = toast;
    /** The object shown, or null. */
    this.name = null;
    bindForm(form, () => this.submit(), () => this.fill(true));
  }

  /** Shows the figures of `name` (null, or an object that is not a group: hidden). */
  show(name, isGroup) {
    const changed = name !== this.name;
    this.name = name && isGroup ? name : null;
    this.form.hidden = !this.name;
    const may = canAssemble(this.session.role);
    for (const input of this.form.querySelectorAll('input')) {
      input.readOnly = !may;
      input.title = may ? 'Enter sets it (set-component)' : 'Figures are set by designers and admins.';
    }
    this.fill(changed);
  }

  /** Puts the object's figures in the fields (not over what the user is typing, unless `force`). */
  fill(force = false) {
    if (!this.name) return;
    if (!force && this.form.contains(document.activeElement)) return;
    const v = figureValues(this.session.objects.get(this.name));
    for (const [key] of FIGURE_FIELDS) this.form.elements[key].value = v[key];
  }

  /** Sends the changed figures; a refusal is toasted and the fields reset. */
  async submit() {
    if (!this.name) return null;
    const values = Object.fromEntries(FIGURE_FIELDS.map(([key]) => [key, this.form.elements[key].value]));
    const r = figuresOrder(this.name, this.session.objects.get(this.name), values);
    if (r.error) {
      this.toast(r.error);
      this.fill(true);
      throw new Error(r.error);
    }
    if (r.none) return null;
    try {
      return await this.session.order(r.order);
    } catch (e) {
      this.toast(`refused: ${e.message || e}`);
      throw e;
    } finally {
      this.fill(true);
    }
  }
}
