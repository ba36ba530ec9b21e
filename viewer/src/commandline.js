// The Constructeur's command line: `/` opens a one-line input at the bottom of the view, Esc
// closes it, Enter runs the line, Tab completes verbs, object names and component ids. The
// grammar (viewer/README.md):
//   place ID on OBJECT at X Y Z      ID on OBJECT's top surface under world (X, Z) (Y ignored);
//                                    a door or a window in a wall: its frame's centre at Y
//   move NAME by DX DY DZ            by a world offset (metres)
//   move NAME to X Y Z               its pivot to a world point
//   rotate NAME DEG                  by DEG degrees about world +Y
//   delete NAME                      remove
//   undo | redo
//   open NAME DEG                    a joint's value (set-joint)
//   attach CHILD.ANCHOR to PARENT.ANCHOR
//   detach NAME                      its link removed, under the room (detach)
//   set NAME power|mass|flux VALUE   a component's declared W, kg or lm (set-component)
//   duplicate NAME [by DX DY DZ]     a copy beside it (default 0.5 m along +X)
//   group NAME... as NEW             siblings gathered under a new group NEW
//   ungroup NAME                     a plain group dissolved, its parts where they are
// `parseCommand` is pure: a line and what the scene holds in, a command or an error out.

/** The verbs, in the order completion offers them. */
export const VERBS = ['place', 'move', 'rotate', 'delete', 'undo', 'redo', 'open', 'attach', 'detach', 'set', 'duplicate', 'group', 'ungroup'];

/** The figures `set` changes: the word → the `set-component` field (and its unit). */
export const FIGURES = { power: ['power_w', 'W'], mass: ['mass_kg', 'kg'], flux: ['flux_lm', 'lm'] };

const USAGE = {
  place: 'place ID on OBJECT at X Y Z',
  move: 'move NAME by DX DY DZ, or move NAME to X Y Z',
  rotate: 'rotate NAME DEG',
  delete: 'delete NAME',
  undo: 'undo',
  redo: 'redo',
  open: 'open NAME DEG',
  attach: 'attach CHILD.ANCHOR to PARENT.ANCHOR',
  detach: 'detach NAME',
  set: 'set NAME power|mass|flux VALUE',
  duplicate: 'duplicate NAME [by DX DY DZ]',
  group: 'group NAME... as NEW',
  ungroup: 'ungroup NAME',
};

const NUMBER = /^[-+]?(\d+(\.\d*)?|\.\d+)([eE][-+]?\d+)?$/;

/** A number of the command line (decimal, optional exponent), or null. */
export function parseNumber(text) {
  if (!NUMBER.test(text || '')) return null;
  const v = Number(text);
  return Number.isFinite(v) ? v : null;
}

/**
 * What the command line knows of the scene: `objects` (names), `components` (library ids) and
 * `anchors(name)` (the anchor names of an object, or null when it is no component instance).
 * @typedef {{objects: Iterable<string>, components: Iterable<string>, anchors?: (name: string) => string[] | null}} CommandContext
 */

function fail(error) {
  return { ok: false, error };
}

function numbers(tokens, what) {
  const out = [];
  for (const t of tokens) {
    const v = parseNumber(t);
    if (v == null) return { error: `not a number: '${t}' (${what})` };
    out.push(v);
  }
  return { values: out };
}

function anchorRef(text, objects, anchors, role) {
  const dot = text.lastIndexOf('.');
  if (dot <= 0 || dot === text.length - 1) return { error: `${role} must be OBJECT.ANCHOR, not '${text}'` };
  const object = text.slice(0, dot);
  const anchor = text.slice(dot + 1);
  if (!objects.has(object)) return { error: `no object '${object}'` };
  const known = anchors ? anchors(object) : null;
  if (known && !known.includes(anchor)) return { error: `${object} has no anchor '${anchor}' (anchors: ${known.join(', ')})` };
  return { object, anchor };
}

/**
 * Parses one command line. Returns `{ok: true, command}` or `{ok: false, error}`, the error a
 * sentence for the user. A command is either a session order ready to send (`{order}`: delete,
 * undo, redo, open, attach, detach, set, group, ungroup) or an action for the Constructeur to
 * resolve against the view: `{action: 'place', component, on, x, z}`, `{action: 'move-by',
 * object, delta}`, `{action: 'move-to', object, to}`, `{action: 'rotate', object, degrees}`,
 * `{action: 'duplicate', object, delta}`.
 * @param {string} line
 * @param {CommandContext} ctx
 */
export function parseCommand(line, ctx) {
  const tokens = String(line || '')
    .trim()
    .split(/\s+/)
    .filter(Boolean);
  if (!tokens.length) return fail('type a command: ' + VERBS.join(', '));
  const objects = new Set(ctx.objects);
  const components = new Set(ctx.components);
  const [verb, ...args] = tokens;
  const v = verb.toLowerCase();
  if (!VERBS.includes(v)) return fail(`unknown command '${verb}' (commands: ${VERBS.join(', ')})`);
  const usage = `usage: ${USAGE[v]}`;
  const object = (name) => (objects.has(name) ? null : `no object '${name}'`);
  switch (v) {
    case 'undo':
    case 'redo':
      if (args.length) return fail(usage);
      return { ok: true, command: { order: { type: v } } };
    case 'delete':
    case 'detach':
    case 'ungroup': {
      if (args.length !== 1) return fail(usage);
      const e = object(args[0]);
      if (e) return fail(e);
      const type = v === 'delete' ? 'remove' : v;
      return { ok: true, command: { order: { type, object: args[0] } } };
    }
    case 'duplicate': {
      if (args.length !== 1 && (args.length !== 5 || args[1].toLowerCase() !== 'by')) return fail(usage);
      const e = object(args[0]);
      if (e) return fail(e);
      let delta = [0.5, 0, 0];
      if (args.length === 5) {
        const n = numbers(args.slice(2), 'DX DY DZ');
        if (n.error) return fail(n.error);
        delta = n.values;
      }
      return { ok: true, command: { action: 'duplicate', object: args[0], delta } };
    }
    case 'group': {
      const as = args.findIndex((a) => a.toLowerCase() === 'as');
      if (as < 1 || as !== args.length - 2) return fail(usage);
      const names = args.slice(0, as);
      for (const n of names) {
        const e = object(n);
        if (e) return fail(e);
      }
      const name = args[as + 1];
      if (objects.has(name)) return fail(`an object named '${name}' exists already`);
      return { ok: true, command: { order: { type: 'group', objects: names, name } } };
    }
    case 'place': {
      if (args.length !== 7 || args[1].toLowerCase() !== 'on' || args[3].toLowerCase() !== 'at') return fail(usage);
      if (!components.has(args[0])) return fail(`no component '${args[0]}' in the library`);
      const e = object(args[2]);
      if (e) return fail(e);
      const n = numbers(args.slice(4), 'X Y Z');
      if (n.error) return fail(n.error);
      return { ok: true, command: { action: 'place', component: args[0], on: args[2], x: n.values[0], y: n.values[1], z: n.values[2] } };
    }
    case 'move': {
      if (args.length !== 5) return fail(usage);
      const how = args[1].toLowerCase();
      if (how !== 'by' && how !== 'to') return fail(usage);
      const e = object(args[0]);
      if (e) return fail(e);
      const n = numbers(args.slice(2), how === 'by' ? 'DX DY DZ' : 'X Y Z');
      if (n.error) return fail(n.error);
      return { ok: true, command: how === 'by' ? { action: 'move-by', object: args[0], delta: n.values } : { action: 'move-to', object: args[0], to: n.values } };
    }
    case 'rotate':
    case 'open': {
      // NAME DEG
      if (args.length !== 2) return fail(usage);
      const e = object(args[0]);
      if (e) return fail(e);
      const n = numbers(args.slice(1), 'DEG');
      if (n.error) return fail(n.error);
      const [name, deg] = [args[0], n.values[0]];
      return { ok: true, command: v === 'rotate' ? { action: 'rotate', object: name, degrees: deg } : { order: { type: 'set-joint', object: name, value: deg } } };
    }
    case 'set': {
      if (args.length !== 3) return fail(usage);
      const e = object(args[0]);
      if (e) return fail(e);
      const figure = FIGURES[args[1].toLowerCase()];
      if (!figure) return fail(`'${args[1]}' is not a figure (power, mass, flux)`);
      const value = parseNumber(args[2]);
      if (value == null || value < 0) return fail(`not a non-negative number: '${args[2]}' (${figure[1]})`);
      return { ok: true, command: { order: { type: 'set-component', object: args[0], [figure[0]]: value } } };
    }
    case 'attach': {
      if (args.length !== 3 || args[1].toLowerCase() !== 'to') return fail(usage);
      const child = anchorRef(args[0], objects, ctx.anchors, 'CHILD.ANCHOR');
      if (child.error) return fail(child.error);
      const parent = anchorRef(args[2], objects, ctx.anchors, 'PARENT.ANCHOR');
      if (parent.error) return fail(parent.error);
      if (child.object === parent.object) return fail(`${child.object} cannot be attached to itself`);
      return { ok: true, command: { order: { type: 'attach', object: child.object, to: parent.object, anchor: parent.anchor, child_anchor: child.anchor } } };
    }
  }
  return fail(usage);
}

function commonPrefix(words) {
  if (!words.length) return '';
  let p = words[0];
  for (const w of words) while (!w.startsWith(p)) p = p.slice(0, -1);
  return p;
}

/**
 * What the word being typed at the end of `line` may be, by its place in the grammar.
 * @param {string[]} before the complete words before it
 * @param {CommandContext} ctx
 * @returns {{words: string[], prefix?: string}} the candidates (and, for an anchor, the
 *   `OBJECT.` the candidates follow)
 */
function candidates(before, word, ctx) {
  const objects = [...ctx.objects];
  const components = [...ctx.components];
  if (!before.length) return { words: VERBS };
  const verb = before[0].toLowerCase();
  const i = before.length; // the index of the word being typed
  const anchorWords = () => {
    const dot = word.lastIndexOf('.');
    if (dot < 0) return { words: objects };
    const object = word.slice(0, dot);
    const known = ctx.anchors ? ctx.anchors(object) : null;
    return { words: known || [], prefix: `${object}.` };
  };
  switch (verb) {
    case 'place':
      return { words: i === 1 ? components : i === 2 ? ['on'] : i === 3 ? objects : i === 4 ? ['at'] : [] };
    case 'move':
      return { words: i === 1 ? objects : i === 2 ? ['by', 'to'] : [] };
    case 'rotate':
    case 'delete':
    case 'detach':
    case 'ungroup':
    case 'open':
      return { words: i === 1 ? objects : [] };
    case 'duplicate':
      return { words: i === 1 ? objects : i === 2 ? ['by'] : [] };
    case 'group':
      return { words: before.some((w, k) => k > 0 && w.toLowerCase() === 'as') ? [] : i > 1 ? [...objects, 'as'] : objects };
    case 'set':
      return { words: i === 1 ? objects : i === 2 ? Object.keys(FIGURES) : [] };
    case 'attach':
      if (i === 2) return { words: ['to'] };
      return i === 1 || i === 3 ? anchorWords() : { words: [] };
    default:
      return { words: [] };
  }
}

/**
 * Completes the last word of `line` (Tab): `{line, options}`, the line with the word extended
 * as far as the candidates agree (and a space after a word completed whole), and the candidates
 * that remain (sorted; several when the word is ambiguous, none when nothing fits).
 * @param {string} line
 * @param {CommandContext} ctx
 */
export function completeCommand(line, ctx) {
  const text = String(line || '');
  const m = /(\S*)$/.exec(text);
  const word = m[1];
  const head = text.slice(0, text.length - word.length);
  const before = head.trim() ? head.trim().split(/\s+/) : [];
  const { words, prefix = '' } = candidates(before, word, ctx);
  const typed = word.slice(prefix.length);
  const options = [...new Set(words)].filter((w) => w.startsWith(typed)).sort();
  if (!options.length) return { line: text, options };
  if (options.length === 1) {
    // An object name completed inside `attach` may go on with its anchor: no space then.
    const anchorNext = before[0]?.toLowerCase() === 'attach' && !prefix && (before.length === 1 || before.length === 3);
    return { line: `${head}${prefix}${options[0]}${anchorNext ? '.' : ' '}`, options };
  }
  return { line: `${head}${prefix}${commonPrefix(options)}`, options };
}

/** The command line's input at the bottom of the view. */
export class CommandLine {
  /**
   * @param {object} o
   * @param {HTMLElement} o.box the bar (holds an `input` and a `.command-hint`)
   * @param {() => CommandContext} o.context what the scene holds now
   * @param {(command: object) => Promise<unknown>} o.run runs a parsed command (rejects with the reason)
   */
  constructor({ box, context, run }) {
    this.box = box;
    this.input = box.querySelector('input');
    this.hint = box.querySelector('.command-hint');
    this.context = context;
    this.run = run;
    /** The lines run, oldest first, each {line, ok, message}. */
    this.log = [];
    this.input.addEventListener('keydown', (e) => {
      if (e.key === 'Escape') {
        e.preventDefault();
        e.stopPropagation();
        this.close();
      } else if (e.key === 'Tab') {
        e.preventDefault();
        const { line, options } = completeCommand(this.input.value, this.context());
        this.input.value = line;
        this.say(options.length > 1 ? options.join('  ') : options.length ? '' : 'no completion', false);
      } else if (e.key === 'Enter') {
        e.preventDefault();
        this.submit(this.input.value);
      }
    });
  }

  get open() {
    return !this.box.hidden;
  }

  /** Opens the bar and puts the focus in it. */
  show() {
    this.box.hidden = false;
    this.say('Tab completes; Enter runs; Esc closes.', false);
    this.input.focus();
  }

  /** Closes the bar (the focus goes back to the view). */
  close() {
    this.box.hidden = true;
    this.input.blur();
  }

  say(text, error) {
    this.hint.textContent = text;
    this.hint.className = error ? 'command-hint blocked' : 'command-hint';
  }

  /** Runs `line`: parse, then run; the input clears when it was accepted. Resolves with the log entry. */
  async submit(line) {
    const parsed = parseCommand(line, this.context());
    if (!parsed.ok) {
      this.say(parsed.error, true);
      const entry = { line, ok: false, message: parsed.error };
      this.log.push(entry);
      return entry;
    }
    this.say('…', false);
    try {
      await this.run(parsed.command);
      this.input.value = '';
      this.say(`done: ${line.trim()}`, false);
      const entry = { line, ok: true, message: null };
      this.log.push(entry);
      return entry;
    } catch (e) {
      const message = e.reason || e.message || String(e);
      this.say(message, true);
      const entry = { line, ok: false, message };
      this.log.push(entry);
      return entry;
    }
  }
}
