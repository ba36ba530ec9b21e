// The Expert's rules of the project (`/api/rules`, viewer/SERVER_API.md): a pane opened
// from the Expert panel shows the rules file in force and where it comes from (the
// project's own version, or the server's); designers and admins edit it and save it
// (PUT), or go back to the server's rules (DELETE). The server parses and checks it; a
// refusal is shown with its line and column, the cursor put there, and nothing changes.
// The Expert's new report follows as an `expert` message. Text from the server goes
// through textContent and the textarea's value.
import { canAssemble } from './library.js';

/** Whether `role` may set the project's rules (the rights table: designers and admins). */
export function canSetRules(role) {
  return canAssemble(role);
}

/** The pane's line saying where the rules come from, for a `GET /api/rules` body. */
export function rulesSource(body) {
  if (!body) return '';
  if (body.source === 'project') {
    const when = Number.isFinite(body.at_ms) && body.at_ms > 0 ? ` on ${new Date(body.at_ms).toISOString().slice(0, 16).replace('T', ' ')} UTC` : '';
    return `The project's own rules, version ${body.version}, set by ${body.author}${when}.`;
  }
  return body.toml && body.toml.trim() ? "The server's rules (provis serve --rules)." : "The server's rules: every rule's defaults (no power budget).";
}

/** The offset in `text` of 1-based `line` and `column` (clamped to the text). */
export function offsetOf(text, line, column) {
  let offset = 0;
  for (let l = 1; l < line; l++) {
    const next = text.indexOf('\n', offset);
    if (next < 0) return text.length;
    offset = next + 1;
  }
  const end = text.indexOf('\n', offset);
  const lineEnd = end < 0 ? text.length : end;
  return Math.min(offset + Math.max(0, (column || 1) - 1), lineEnd);
}

/** The rules pane. */
export class RulesPane {
  /**
   * @param {object} o
   * @param {HTMLElement} o.box the pane (hidden until opened)
   * @param {string} o.base the project's base path (`/` or `/p/NAME/`)
   * @param {() => string} o.role the user's role now
   * @param {(text: string) => void} o.toast
   */
  constructor({ box, base, role, toast }) {
    this.box = box;
    this.base = base;
    this.role = role;
    this.toast = toast;
    /** The latest `GET /api/rules` body, or null. */
    this.current = null;
    /** The latest refusal's text, or ''. */
    this.error = '';
    this.build();
  }

  build() {
    const box = this.box;
    box.replaceChildren();
    const head = document.createElement('div');
    head.className = 'head';
    head.textContent = 'Expert rules';
    const close = document.createElement('button');
    close.type = 'button';
    close.className = 'close';
    close.textContent = '×';
    close.title = 'Close';
    close.addEventListener('click', () => this.close());
    head.appendChild(close);
    this.source = document.createElement('div');
    this.source.className = 'source';
    this.text = document.createElement('textarea');
    this.text.id = 'rules-text';
    this.text.spellcheck = false;
    this.text.rows = 14;
    this.errorLine = document.createElement('div');
    this.errorLine.className = 'error';
    this.errorLine.id = 'rules-error';
    const actions = document.createElement('div');
    actions.className = 'actions';
    this.save = document.createElement('button');
    this.save.type = 'button';
    this.save.id = 'rules-save';
    this.save.textContent = 'Save';
    this.save.addEventListener('click', () => this.submit('PUT', this.text.value));
    this.reset = document.createElement('button');
    this.reset.type = 'button';
    this.reset.id = 'rules-server';
    this.reset.textContent = "Use the server's";
    this.reset.addEventListener('click', () => this.submit('DELETE', ''));
    actions.append(this.save, this.reset);
    box.append(head, this.source, this.text, this.errorLine, actions);
  }

  /** Whether the pane is open. */
  get isOpen() {
    return !this.box.hidden;
  }

  /** Opens the pane on the rules in force. */
  async open() {
    this.box.hidden = false;
    this.refreshRights();
    await this.load();
  }

  close() {
    this.box.hidden = true;
  }

  /** Editable for designers and admins only; the others read. */
  refreshRights() {
    const may = canSetRules(this.role());
    this.text.readOnly = !may;
    this.save.hidden = !may;
    this.reset.hidden = !may;
    this.text.title = may ? '' : 'The rules are set by designers and admins.';
  }

  async load() {
    try {
      const r = await fetch(`${this.base}api/rules`, { cache: 'no-store' });
      if (!r.ok) throw new Error(`${r.status} ${await r.text()}`);
      this.show(await r.json());
    } catch (e) {
      this.showError(`cannot read the rules: ${e.message}`);
    }
  }

  show(body) {
    this.current = body;
    this.source.textContent = rulesSource(body);
    this.text.value = body.toml || '';
    this.showError('');
  }

  showError(text) {
    this.error = text;
    this.errorLine.textContent = text;
  }

  /** Sends the rules (PUT) or goes back to the server's (DELETE). */
  async submit(method, text) {
    let r;
    try {
      r = await fetch(`${this.base}api/rules`, {
        method,
        headers: { 'Content-Type': 'application/toml' },
        body: method === 'PUT' ? text : undefined,
      });
    } catch (e) {
      this.showError(`not sent: ${e.message}`);
      return false;
    }
    let body = null;
    try {
      body = await r.json();
    } catch {
      body = null;
    }
    if (!r.ok) {
      this.showError((body && body.error) || `refused (${r.status})`);
      if (body && body.line) {
        const at = offsetOf(this.text.value, body.line, body.column);
        this.text.focus();
        this.text.setSelectionRange(at, at);
      }
      return false;
    }
    this.show(body);
    this.toast(method === 'PUT' ? `Rules saved (version ${body.version}); the Expert checks again.` : "Back to the server's rules; the Expert checks again.");
    return true;
  }
}
