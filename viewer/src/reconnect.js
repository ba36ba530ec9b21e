// Joining again after the connection dropped (docs/protocol.md, the resume paragraph): the
// session's `connect()` sends `hello` with `resume`, so a short outage costs only the events
// missed; a longer one (or a restarted server) gets a snapshot. Attempts back off
// exponentially with jitter, so that a server coming back is not hit by every client at
// once, and stop for good on a refusal that another try would not change.

export const BACKOFF_BASE_MS = 500;
export const BACKOFF_MAX_MS = 10000;
export const BACKOFF_JITTER = 0.2; // ± this fraction of the delay
export const MAX_ATTEMPTS = 10; // then the status bar offers a button
const RECONNECTED_SHOWN_MS = 3000; // "reconnected" stays this long, then "connected"

/**
 * Refusals of `hello` that trying again would only repeat: no valid credential, kicked (until
 * the server restarts), a protocol version the server does not speak.
 */
export const FINAL_REFUSALS = new Set(['unauthorized', 'forbidden', 'unsupported-version']);

/**
 * The wait before reconnection attempt `attempt` (0 for the first): 0.5 s doubling up to
 * 10 s, times a random factor in [0.8, 1.2] (still at most 10 s).
 * @param {number} attempt
 * @param {() => number} random in [0, 1)
 * @returns {number} milliseconds
 */
export function backoffDelay(attempt, random = Math.random) {
  const d = Math.min(BACKOFF_MAX_MS, BACKOFF_BASE_MS * 2 ** Math.max(0, attempt));
  const factor = 1 - BACKOFF_JITTER + 2 * BACKOFF_JITTER * random();
  return Math.round(Math.min(BACKOFF_MAX_MS, d * factor));
}

/**
 * Whether a closed connection is a drop to repair: not when the user left (`bye`), not when
 * an admin removed them, not when `hello` was refused for good. Anything else — the network,
 * a restarting server, a close nobody asked for — is.
 * @param {{welcomed: boolean, leaving: boolean, kicked: boolean, refusal: string | null}} c
 */
export function isDrop({ welcomed, leaving, kicked, refusal }) {
  if (leaving || kicked) return false;
  if (refusal && FINAL_REFUSALS.has(refusal)) return false;
  return welcomed;
}

/**
 * The status bar's connection word for the reconnector's state.
 * @param {object} s
 * @param {boolean} s.connected the socket is open
 * @param {boolean} s.joined the viewer joined once
 * @param {string} s.state the Reconnector's state
 * @param {number | null} s.retryAt when the next attempt starts (ms, `now`'s clock)
 * @param {number} s.since when the state began
 * @param {number} s.now
 * @param {string | null} [s.failed] why the viewer could not join at all
 */
export function connectionLabel({ connected, joined, state, retryAt, since, now, failed = null }) {
  switch (state) {
    case 'waiting':
      return `reconnecting in ${Math.max(1, Math.ceil((retryAt - now) / 1000))} s…`;
    case 'connecting':
      return 'reconnecting…';
    case 'gave-up':
      return 'disconnected (gave up reconnecting)';
    case 'refused':
      return 'disconnected (not admitted)';
    case 'reconnected':
      if (connected && now - since < RECONNECTED_SHOWN_MS) return 'reconnected';
      break;
    default:
      break;
  }
  if (connected) return 'connected';
  if (failed) return 'not connected';
  return joined ? 'disconnected' : 'connecting…';
}

/** Joins again after drops: one attempt at a time, backing off, until it works or it gives up. */
export class Reconnector {
  /**
   * @param {object} o
   * @param {() => Promise<object>} o.connect one attempt; resolves with `welcome`, rejects
   *   with an error whose `code` is the refusal's when `hello` was refused
   * @param {(state: string) => void} [o.onChange]
   * @param {(fn: () => void, ms: number) => any} [o.schedule]
   * @param {(timer: any) => void} [o.cancel]
   * @param {() => number} [o.now]
   * @param {() => number} [o.random]
   * @param {number} [o.maxAttempts]
   */
  constructor({ connect, onChange = () => {}, schedule = (fn, ms) => setTimeout(fn, ms), cancel = (t) => clearTimeout(t), now = () => Date.now(), random = Math.random, maxAttempts = MAX_ATTEMPTS }) {
    Object.assign(this, { connect, onChange, schedule, cancel, now, random, maxAttempts });
    /** 'idle', 'waiting' (for `retryAt`), 'connecting', 'reconnected', 'gave-up', 'refused'. */
    this.state = 'idle';
    this.since = now();
    this.retryAt = null;
    /** Attempts made since the connection dropped. */
    this.attempt = 0;
    /** Connections dropped, and joined again. */
    this.drops = 0;
    this.reconnects = 0;
    /** The last attempt's error, and the last welcome. */
    this.lastError = null;
    this.lastWelcome = null;
    this.timer = null;
  }

  set(state) {
    this.state = state;
    this.since = this.now();
    this.onChange(state);
  }

  /** The connection dropped: try again after the first back-off. */
  dropped() {
    if (this.state === 'waiting' || this.state === 'connecting') return;
    this.drops++;
    this.attempt = 0;
    this.wait();
  }

  wait() {
    if (this.attempt >= this.maxAttempts) {
      this.retryAt = null;
      this.set('gave-up');
      return;
    }
    const delay = backoffDelay(this.attempt, this.random);
    this.retryAt = this.now() + delay;
    this.timer = this.schedule(() => this.tryNow(), delay);
    this.set('waiting');
  }

  /** One attempt now (the timer's, or the user's button after giving up). */
  async tryNow() {
    if (this.state === 'connecting') return;
    if (this.timer != null) this.cancel(this.timer);
    this.timer = null;
    this.retryAt = null;
    this.attempt++;
    this.set('connecting');
    let welcome;
    try {
      welcome = await this.connect();
    } catch (e) {
      this.lastError = e;
      if (e && FINAL_REFUSALS.has(e.code)) this.set('refused');
      else this.wait();
      return;
    }
    this.lastWelcome = welcome;
    this.reconnects++;
    this.attempt = 0;
    this.set('reconnected');
  }

  /** Starts over after giving up (the status bar's button): attempts from the first. */
  restart() {
    this.attempt = 0;
    this.tryNow();
  }

  /** No more attempts (the user leaves). */
  stop() {
    if (this.timer != null) this.cancel(this.timer);
    this.timer = null;
    this.retryAt = null;
    this.set('idle');
  }
}

/**
 * What the viewer says when it cannot join: the refusal of `hello` in words for people (the
 * server's own reason for the rest), or the connection's failure.
 * @param {{code?: string, reason?: string, message?: string} | null} e
 */
export function refusalMessage(e) {
  const code = e && e.code;
  if (code === 'unauthorized') return 'This server lets in its users only: open your invitation link.';
  if (code === 'forbidden') return `You cannot join: ${e.reason || 'forbidden'}.`;
  if (code === 'unsupported-version') return 'This viewer is older than the server: reload the page.';
  if (code) return `cannot join: ${e.reason || code}`;
  return `cannot join: ${(e && e.message) || 'no connection'}`;
}
