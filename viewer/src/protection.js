// Protection profiles (the paper's R12; docs/protocol.md, "order", `protect`): per object, and
// inherited down the tree, who may move it, modify it (materials, lights, what is added under
// it) and remove it, and who may see it (`see`: the server leaves the object out of what the
// others get, and removes it from their copy when a rule comes to hide it: main.js ends
// their selection and drag of it). The welcome snapshot's `profiles` (object name → profile)
// and the `protected` event keep `Session.profiles`; for each action the nearest profile on the object
// or an ancestor that sets a rule decides: users of at least the rule's `role`, and the
// `users` it names (account names), may; admins pass every rule. A profile never grants more
// than the role's rights. The server stays the authority: the viewer only shows the rules,
// marks what the local user may not do, and does not offer a drag the server would refuse.
//
// The pure functions come first (unit-tested); `ProtectionPanel` is the object panel's
// section: the effective rule per action and where it comes from, a lock on what one may
// not do, and for admins a small editor that sends `protect`. Names from users always go
// through textContent.
import { ROLES } from './session.js';

/** The actions a profile governs, always shown, in the order shown. */
export const ACTIONS = ['move', 'modify', 'remove'];
/**
 * Actions shown only when some profile sets them: `see` (who sees the object; one who may
 * not never has it, so the row only ever tells whom it is kept to).
 */
export const OPTIONAL_ACTIONS = ['see'];
/** The actions the admin editor sets, in its order. */
export const EDITOR_ACTIONS = ACTIONS.concat(OPTIONAL_ACTIONS);

const MAX_DEPTH = 10000; // a guard against a cycle in a broken object table

function rank(role) {
  return ROLES.indexOf(role);
}

function get(profiles, name) {
  if (!profiles) return undefined;
  if (profiles instanceof Map) return profiles.get(name);
  return Object.prototype.hasOwnProperty.call(profiles, name) ? profiles[name] : undefined;
}

/**
 * The rule that decides `action` on `name`: the nearest profile on the object or an ancestor
 * that sets one.
 * @param {Map<string, object> | Record<string, object>} profiles object name → profile
 * @param {(name: string) => string | null | undefined} parentOf
 * @param {string} name
 * @param {string} action `move`, `modify`, `remove` (or `see`)
 * @returns {{rule: {role?: string, users?: string[]}, from: string} | null} null: no profile says
 */
export function effectiveRule(profiles, parentOf, name, action) {
  let n = name;
  for (let depth = 0; n != null && depth < MAX_DEPTH; depth++) {
    const p = get(profiles, n);
    if (p && p[action] != null && typeof p[action] === 'object') return { rule: p[action], from: n };
    n = parentOf(n);
  }
  return null;
}

/** The name a rule's `users` match for an avatar: its account's on a server with accounts, else its name. */
export function authorOf(avatar) {
  if (!avatar) return null;
  return avatar.account ?? avatar.name ?? null;
}

/**
 * Whether a user passes `rule`: an admin, a role at least the rule's, or named in it.
 * @param {{role?: string, users?: string[]}} rule
 * @param {{role: string, author: string | null}} user
 */
export function ruleAllows(rule, user) {
  if (!rule) return true;
  if (user.role === 'admin') return true;
  if (rule.role && rank(rule.role) >= 0 && rank(user.role) >= rank(rule.role)) return true;
  return Array.isArray(rule.users) && user.author != null && rule.users.includes(user.author);
}

/** "designers and above, and Ana, Bob", "Ana", "admins only" (the server's words in its refusals). */
export function describeRule(rule) {
  const users = Array.isArray(rule.users) ? rule.users : [];
  const role = rule.role && rank(rule.role) >= 0 ? rule.role : null;
  if (role === 'admin') return users.length ? `admins, and ${users.join(', ')}` : 'admins only';
  if (role === 'viewer' && !users.length) return 'everyone';
  if (role && users.length) return `${role}s and above, and ${users.join(', ')}`;
  if (role) return `${role}s and above`;
  if (users.length) return `${users.join(', ')} (and admins)`;
  return 'admins only';
}

/**
 * Whether the role's own rights allow `action` on an object of class `cls` (the rights table:
 * a profile only narrows it). Modify is a designer's (materials, light parameters, adding
 * under it), but a participant may switch and dim a luminaire.
 */
export function roleAllows(role, action, cls) {
  const r = rank(role);
  switch (action) {
    case 'see':
      return r >= 0;
    case 'move':
      return cls === 'structure' ? r >= rank('designer') : r >= rank('participant');
    case 'modify':
      return cls === 'luminaire' ? r >= rank('participant') : r >= rank('designer');
    case 'remove':
      return r >= rank('designer');
    default:
      return false;
  }
}

/**
 * What the profiles say of `user` doing `action` on `name`.
 * @returns {{allowed: boolean, rule: object | null, from: string | null, text: string | null, reason: string | null}}
 *   `reason`: the refusal as the server words it, when not allowed
 */
export function profileVerdict(profiles, parentOf, name, action, user) {
  const found = effectiveRule(profiles, parentOf, name, action);
  if (!found) return { allowed: true, rule: null, from: null, text: null, reason: null };
  const text = describeRule(found.rule);
  const allowed = ruleAllows(found.rule, user);
  const through = found.from === name ? '' : ` (by the profile of '${found.from}')`;
  return { allowed, rule: found.rule, from: found.from, text, reason: allowed ? null : `'${name}' is protected: only ${text} may ${action} it${through}` };
}

/**
 * The rows of the object panel's protection section: per action, the effective rule, where it
 * comes from (`own`, `inherited` from an ancestor, or `none`), and whether the user may
 * (`allowed`; `why`: `role` when the role's rights say no, `profile` when the profile does).
 * Optional actions (`see`) only when some profile sets them.
 * @param {Map<string, object> | Record<string, object>} profiles
 * @param {(name: string) => string | null | undefined} parentOf
 * @param {string} name
 * @param {{role: string, author: string | null}} user
 * @param {string} cls the object's class
 */
export function protectionRows(profiles, parentOf, name, user, cls = 'furniture') {
  const rows = [];
  const actions = ACTIONS.concat(OPTIONAL_ACTIONS.filter((a) => effectiveRule(profiles, parentOf, name, a)));
  for (const action of actions) {
    const v = profileVerdict(profiles, parentOf, name, action, user);
    const byRole = roleAllows(user.role, action, cls);
    rows.push({
      action,
      text: v.text ?? 'no profile',
      source: v.from == null ? 'none' : v.from === name ? 'own' : 'inherited',
      from: v.from,
      allowed: byRole && v.allowed,
      why: !byRole ? 'role' : v.allowed ? null : 'profile',
      reason: v.reason,
    });
  }
  return rows;
}

/** Splits "Ana, Bob  Carl" into ["Ana", "Bob", "Carl"] (commas or whitespace; no duplicates). */
export function parseUsers(text) {
  const out = [];
  for (const u of String(text || '').split(/[,\s]+/)) if (u && !out.includes(u)) out.push(u);
  return out;
}

/** The editor's choice for one action: `inherit` (no rule here), a role (and above), or `admins`. */
export const EDITOR_CHOICES = ['inherit', 'viewer', 'participant', 'designer', 'admins'];

/**
 * The editor's fields for an object's own profile: per action `{choice, users}` (users as text).
 * @param {object | null | undefined} profile
 */
export function editorFields(profile) {
  const fields = {};
  for (const action of EDITOR_ACTIONS) {
    const rule = profile ? profile[action] : null;
    if (!rule) {
      fields[action] = { choice: 'inherit', users: '' };
      continue;
    }
    const choice = rule.role && rule.role !== 'admin' && rank(rule.role) >= 0 ? rule.role : 'admins';
    fields[action] = { choice, users: (rule.users || []).join(', ') };
  }
  return fields;
}

/**
 * The profile the editor's fields make, for the `protect` order: a rule per action not left to
 * inherit (`{role}` and/or `{users}`; `{}` is admins only), the rules of actions the editor
 * does not know (in `previous`, from a newer server) kept; null when nothing is left (clears
 * the profile).
 * @param {Record<string, {choice: string, users: string}>} fields
 * @param {object | null} [previous] the object's profile now
 * @returns {object | null}
 */
export function profileFromFields(fields, previous = null) {
  const profile = {};
  if (previous) for (const [k, v] of Object.entries(previous)) if (!EDITOR_ACTIONS.includes(k) && v != null) profile[k] = v;
  for (const action of EDITOR_ACTIONS) {
    const f = fields[action];
    if (!f || f.choice === 'inherit') continue;
    const rule = {};
    if (f.choice !== 'admins') rule.role = f.choice;
    const users = parseUsers(f.users);
    if (users.length) rule.users = users;
    profile[action] = rule;
  }
  return Object.keys(profile).length ? profile : null;
}

/** The local user as the rules see them: the session's role, the avatar's account or name. */
export function localUser(session) {
  const me = session.users.get(session.user);
  return { role: session.role, author: authorOf(me) ?? session.askedName ?? null };
}

/** `profileVerdict` for the session's local user. */
export function sessionVerdict(session, name, action) {
  return profileVerdict(session.profiles, (n) => session.objects.get(n)?.parent ?? null, name, action, localUser(session));
}

function el(tag, cls, text) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (text != null) e.textContent = text;
  return e;
}

/** A padlock (an inline SVG: no emoji font needed). */
function lockIcon() {
  const ns = 'http://www.w3.org/2000/svg';
  const svg = document.createElementNS(ns, 'svg');
  svg.setAttribute('viewBox', '0 0 12 14');
  svg.setAttribute('width', '11');
  svg.setAttribute('height', '13');
  svg.setAttribute('class', 'lock-icon');
  const shackle = document.createElementNS(ns, 'path');
  shackle.setAttribute('d', 'M3 6V4a3 3 0 0 1 6 0v2');
  shackle.setAttribute('fill', 'none');
  shackle.setAttribute('stroke', 'currentColor');
  shackle.setAttribute('stroke-width', '1.6');
  const body = document.createElementNS(ns, 'rect');
  body.setAttribute('x', '1');
  body.setAttribute('y', '6');
  body.setAttribute('width', '10');
  body.setAttribute('height', '7.5');
  body.setAttribute('rx', '1.2');
  body.setAttribute('fill', 'currentColor');
  svg.appendChild(shackle);
  svg.appendChild(body);
  return svg;
}

const ACTION_WORDS = { move: 'move', modify: 'modify', remove: 'remove', see: 'see' };
const CHOICE_WORDS = { inherit: 'inherit', viewer: 'everyone', participant: 'participants +', designer: 'designers +', admins: 'admins only' };

/**
 * The object panel's protection section: the rules of the selected object and, for admins,
 * the editor (kept while the same object stays selected: the panel is drawn again on every
 * change, the form only when opened).
 */
export class ProtectionPanel {
  /**
   * @param {object} o
   * @param {import('./session.js').Session} o.session where `protect` goes
   * @param {(text: string) => void} o.toast
   * @param {HTMLElement} o.box the section
   */
  constructor({ session, toast, box }) {
    this.session = session;
    this.toast = toast;
    this.box = box;
    this.name = null;
    this.rows = [];
    this.editing = false;
    this.rowsBox = el('table', 'protection-rows');
    this.editButton = el('button', 'protection-edit', 'edit protection');
    this.editButton.type = 'button';
    this.editButton.addEventListener('click', () => this.edit(!this.editing));
    this.form = el('form', 'protection-editor');
    this.form.hidden = true;
    this.form.addEventListener('submit', (e) => {
      e.preventDefault();
      this.save().catch(() => {});
    });
    box.replaceChildren(el('h3', null, 'protection'), this.rowsBox, this.editButton, this.form);
    this.render(null, 'furniture');
  }

  /** Draws the rules of `name` (null: nothing selected) of class `cls`. */
  render(name, cls) {
    if (name !== this.name) {
      this.name = name;
      this.edit(false);
    }
    const session = this.session;
    this.box.hidden = !name;
    if (!name) {
      this.rows = [];
      return;
    }
    this.rows = protectionRows(session.profiles, (n) => session.objects.get(n)?.parent ?? null, name, localUser(session), cls);
    this.rowsBox.replaceChildren();
    for (const row of this.rows) {
      const tr = el('tr');
      tr.dataset.action = row.action;
      tr.appendChild(el('td', 'action', ACTION_WORDS[row.action] || row.action));
      const rule = el('td', 'rule');
      rule.appendChild(el('span', 'text', row.text));
      if (row.source !== 'none') rule.appendChild(el('span', 'from', row.source === 'own' ? 'own profile' : `from ${row.from}`));
      tr.appendChild(rule);
      const lock = el('td', 'lock');
      if (!row.allowed) {
        tr.classList.add('locked');
        tr.dataset.why = row.why;
        lock.appendChild(lockIcon());
        lock.title = row.why === 'profile' ? row.reason : `your role (${session.role}) may not ${row.action} it`;
        lock.setAttribute('aria-label', `locked: ${lock.title}`);
      }
      tr.appendChild(lock);
      this.rowsBox.appendChild(tr);
    }
    const admin = session.role === 'admin';
    this.editButton.hidden = !admin;
    if (!admin && this.editing) this.edit(false);
  }

  /** Opens (true) or closes the editor, filled with the object's own profile. */
  edit(open) {
    this.editing = !!open && this.name != null && this.session.role === 'admin';
    this.form.hidden = !this.editing;
    this.editButton.textContent = this.editing ? 'close editor' : 'edit protection';
    this.form.replaceChildren();
    if (!this.editing) return;
    const fields = editorFields(this.session.profiles.get(this.name));
    for (const action of EDITOR_ACTIONS) {
      const row = el('div', 'protection-field');
      row.dataset.action = action;
      row.appendChild(el('span', 'action', action));
      if (action === 'see') row.title = 'who sees it and what it holds: the others lose it from their scene (admins see everything)';
      const select = el('select');
      select.name = `${action}-choice`;
      for (const c of EDITOR_CHOICES) {
        const o = el('option', null, CHOICE_WORDS[c]);
        o.value = c;
        select.appendChild(o);
      }
      select.value = fields[action].choice;
      const users = el('input');
      users.name = `${action}-users`;
      users.placeholder = 'and users (names)';
      users.value = fields[action].users;
      users.disabled = select.value === 'inherit';
      select.addEventListener('change', () => {
        users.disabled = select.value === 'inherit';
      });
      row.appendChild(select);
      row.appendChild(users);
      this.form.appendChild(row);
    }
    const buttons = el('div', 'protection-buttons');
    const save = el('button', 'protection-save', 'set profile');
    save.type = 'submit';
    const clear = el('button', 'protection-clear', 'clear profile');
    clear.type = 'button';
    clear.addEventListener('click', () => this.protect(null).catch(() => {}));
    buttons.appendChild(save);
    buttons.appendChild(clear);
    this.form.appendChild(buttons);
  }

  /** The editor's fields as they are. */
  fields() {
    const fields = {};
    for (const action of EDITOR_ACTIONS) {
      fields[action] = {
        choice: this.form.querySelector(`select[name="${action}-choice"]`)?.value ?? 'inherit',
        users: this.form.querySelector(`input[name="${action}-users"]`)?.value ?? '',
      };
    }
    return fields;
  }

  /** Sends the profile the editor's fields make (null when all inherit: cleared). */
  save() {
    return this.protect(profileFromFields(this.fields(), this.session.profiles.get(this.name) ?? null));
  }

  /** Sets (or clears, null) the selected object's profile; a refusal is toasted. Resolves with the revision. */
  protect(profile, name = this.name) {
    if (!name) return Promise.reject(new Error('nothing selected'));
    return this.session.order({ type: 'protect', object: name, profile }).then(
      (revision) => {
        if (name === this.name) this.edit(false);
        return revision;
      },
      (e) => {
        this.toast(`protect refused: ${e.reason || e.message}`);
        throw e;
      },
    );
  }
}
