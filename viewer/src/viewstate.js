// What this viewer hides and locks (the outliner's eye and padlock, as Blender's): local to
// this browser and project, kept in localStorage, changing no session data. A hidden object
// and its subtree are not drawn and not picked; a locked one and its subtree are drawn but not
// picked (no selection, no drag of a mechanism, no placement on it: the pointer goes through).

/** The localStorage key of a project's view state: per base path (`/`, `/p/NAME/`). */
export function viewStateKey(base) {
  return `provis.view:${base}`;
}

/** A stored view state (JSON text, or anything) as {hidden, locked} sets of names; empty when unreadable. */
export function readViewState(text) {
  let v = null;
  try {
    v = JSON.parse(text);
  } catch {
    v = null;
  }
  const names = (a) => new Set(Array.isArray(a) ? a.filter((n) => typeof n === 'string' && n) : []);
  return { hidden: names(v?.hidden), locked: names(v?.locked) };
}

/** The JSON text kept for a view state ({hidden, locked} sets), names sorted. */
export function writeViewState(state) {
  return JSON.stringify({ hidden: [...state.hidden].sort(), locked: [...state.locked].sort() });
}

/** Whether any of `ancestry` (an object and its ancestors) is in `set`. */
export function underAny(ancestry, set) {
  if (!set.size) return false;
  return ancestry.some((n) => set.has(n));
}

/** One project's view state in a Storage (localStorage), saved at every toggle. */
export class ViewState {
  /**
   * @param {Storage | null} storage (null: kept for this page only)
   * @param {string} key viewStateKey(base)
   */
  constructor(storage, key) {
    this.storage = storage;
    this.key = key;
    let text = null;
    try {
      text = storage ? storage.getItem(key) : null;
    } catch {
      text = null; // storage refused (private mode): nothing kept
    }
    const s = readViewState(text);
    /** Names hidden in this view. */
    this.hidden = s.hidden;
    /** Names locked in this view. */
    this.locked = s.locked;
  }

  /** Toggles `name` in 'hidden' or 'locked'; returns whether it is now set. */
  toggle(kind, name) {
    const set = kind === 'hidden' ? this.hidden : this.locked;
    const on = !set.has(name);
    if (on) set.add(name);
    else set.delete(name);
    try {
      this.storage?.setItem(this.key, writeViewState(this));
    } catch {
      // storage full or refused: the toggle holds for this page
    }
    return on;
  }

  /** Whether an object of `ancestry` (itself first, then its ancestors) is drawn. */
  shown(ancestry) {
    return !underAny(ancestry, this.hidden);
  }

  /** Whether an object of `ancestry` may be picked (shown, and not locked). */
  pickable(ancestry) {
    return !underAny(ancestry, this.hidden) && !underAny(ancestry, this.locked);
  }
}
