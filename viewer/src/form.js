// The object panel's small forms (typed placement, figures): Enter sends what the fields
// say, Esc in a field gives the object's values back.

/**
 * Wires `form`: its submit (Enter) calls `submit()` — whose rejection the caller has already
 * reported (a toast) — and Esc in one of its fields calls `restore()` without closing
 * anything else.
 * @param {HTMLFormElement} form
 * @param {() => Promise<unknown>} submit
 * @param {() => void} restore
 */
export function bindForm(form, submit, restore) {
  form.addEventListener('submit', (e) => {
    e.preventDefault();
    submit().catch(() => {});
  });
  form.addEventListener('keydown', (e) => {
    if (e.key === 'Escape') {
      e.stopPropagation();
      restore();
    }
  });
}
