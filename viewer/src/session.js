// The client side of the Provis session protocol, version 1 (docs/protocol.md): one
// WebSocket, JSON text frames. `Session` keeps the session's state as the protocol defines
// it (the `welcome` snapshot, then every event in revision order) and turns orders into
// promises settled by `accepted` or `error`. Texture versions (the snapshot's `textures`,
// `texture` events) are passed on to listeners, not kept: textures.js keeps the latest.
// `connect()` again after a drop resumes (the `welcome` epoch and the last revision): the
// state is kept and the missed events follow, or a snapshot replaces it.
//
// Under `see` rules (docs/protocol.md) the server shows this user only what they may see: an
// event only about a hidden object comes as `hidden` (nothing to apply, the revision moves),
// and an object that comes to be hidden is removed by an `applied` (verb `protect`), its
// leases with it (their end would come as `hidden`).
import { isDrop } from './reconnect.js';

/** The protocol version this viewer speaks. */
export const PROTOCOL_VERSION = 1;

/** The roles, weakest first (docs/protocol.md, "Rights"). */
export const ROLES = ['viewer', 'participant', 'designer', 'admin'];

/** An order the server refused: `code` is the protocol's error code, `reason` for people. */
export class OrderError extends Error {
  constructor(code, reason) {
    super(`${code}: ${reason}`);
    this.code = code;
    this.reason = reason;
  }
}

/**
 * Whether `role` may move (and lease) an object of class `cls` (the rights table: furniture
 * and luminaires from participant up, structure from designer up).
 */
export function canMove(role, cls) {
  const rank = ROLES.indexOf(role);
  if (cls === 'structure') return rank >= ROLES.indexOf('designer');
  return rank >= ROLES.indexOf('participant');
}

/**
 * The objects an `AddSubtree` modification adds, parents first: the children of the
 * fragment's root (which is not added) under `parent`, with their subtrees. The fragment is
 * the scene crate's serialised `Scene`: `objects` (slots, null for a free one) with `parent`
 * and `children` as indices, and `root`; a library instance's model root has `component`
 * (`{id, …}`), kept as its id; a moving part has its `joint`.
 * @param {string} parent
 * @param {{objects: Array<object | null>, root: number}} subtree
 * @returns {Array<{name: string, parent: string, transform: object | null, component: string | null, joint: object | null}>}
 */
export function fragmentObjects(parent, subtree) {
  const objects = (subtree && subtree.objects) || [];
  const root = objects[subtree ? subtree.root ?? 0 : 0];
  const out = [];
  if (!root) return out;
  const queue = (root.children || []).map((i) => [i, parent]);
  const seen = new Set();
  while (queue.length) {
    const [i, parentName] = queue.shift();
    const o = objects[i];
    if (!o || seen.has(i)) continue;
    seen.add(i);
    // A library component's instance: its model's root names it (`component.id`).
    const component = typeof o.component === 'string' ? o.component : typeof o.component?.id === 'string' ? o.component.id : null;
    // A moving part (a door leaf) or an attached object: its joint, as the snapshot gives it.
    const joint = o.joint && typeof o.joint === 'object' ? o.joint : null;
    out.push({ name: o.name, parent: parentName, transform: o.transform || null, component, joint });
    for (const c of o.children || []) queue.push([c, o.name]);
  }
  return out;
}

/** The session state and the socket that keeps it. */
export class Session {
  /**
   * @param {string} url ws:// URL of the server's `/ws`
   * @param {string} name the user's name
   * @param {string} role the role asked for
   */
  constructor(url, name, role) {
    this.url = url;
    this.askedName = name;
    this.askedRole = role;
    this.user = null;
    this.role = null;
    this.revision = 0;
    this.sceneRevision = 0;
    this.objects = new Map(); // name -> {name, parent, class}
    this.users = new Map(); // id -> avatar {id, name, role, colour, camera, joined_at}
    this.leases = new Map(); // object -> {object, holder, holder_name, expires}
    this.chat = []; // {from, name, text, at}
    /** Protection profiles by object name (protection.js): the snapshot's, then `protected` events. */
    this.profiles = new Map();
    this.connected = false;
    this.gaps = 0; // events that did not follow the last revision (lost messages)
    this.hiddenEvents = 0; // `hidden` events: something this user may not see happened
    /** The server run of the last `welcome` (resume asks for it), and whether it resumed. */
    this.epoch = null;
    this.resumed = false;
    /** Welcomed once: later connections resume. */
    this.joined = false;
    /** Why the last connection ended or did not start: the user left, was kicked, or a refusal code. */
    this.leaving = false;
    this.kicked = false;
    this.refusal = null;
    // The class of every object seen (the protocol sends none with added objects): a
    // restored or undone-away object comes back with its old class.
    this.classes = new Map();
    this.listeners = new Map();
    this.pending = new Map(); // order id -> {resolve, reject}
    this.nextId = 1;
    this.ws = null;
  }

  /**
   * Registers `fn` for `kind`: 'welcome', 'event' (every event), an event body type, 'error',
   * 'close' (with the CloseEvent and `{welcomed, drop}`: whether the connection had joined,
   * and whether it is a drop to repair rather than a leave, a kick or a refusal).
   */
  on(kind, fn) {
    if (!this.listeners.has(kind)) this.listeners.set(kind, []);
    this.listeners.get(kind).push(fn);
  }

  /** Unregisters `fn` for `kind` (registered with `on`). */
  off(kind, fn) {
    const list = this.listeners.get(kind);
    if (list && list.includes(fn)) list.splice(list.indexOf(fn), 1);
  }

  emit(kind, ...args) {
    for (const fn of [...(this.listeners.get(kind) || [])]) {
      try {
        fn(...args);
      } catch (e) {
        console.error(`provis: a '${kind}' listener failed`, e);
      }
    }
  }

  /**
   * Opens the socket and joins (resuming when it joined before); resolves with the welcome
   * message, rejects with an OrderError when `hello` is refused, an Error when the socket
   * closes or fails first.
   */
  connect() {
    this.leaving = false;
    this.kicked = false;
    this.refusal = null;
    return new Promise((resolve, reject) => {
      const ws = new WebSocket(this.url);
      this.ws = ws;
      let welcomed = false;
      ws.onopen = () => {
        this.connected = true;
        const hello = { type: 'hello', v: PROTOCOL_VERSION, name: this.askedName };
        if (this.askedRole) hello.role = this.askedRole;
        if (this.joined && this.epoch != null) hello.resume = { epoch: this.epoch, revision: this.revision };
        ws.send(JSON.stringify(hello));
      };
      ws.onmessage = (ev) => {
        let msg;
        try {
          msg = JSON.parse(ev.data);
        } catch (e) {
          console.error('provis: a server frame is not JSON', e);
          return;
        }
        if (msg.type === 'welcome') {
          welcomed = true;
          this.applyWelcome(msg);
          resolve(msg);
        } else if (!welcomed && msg.type === 'error') {
          this.refusal = msg.code;
          reject(new OrderError(msg.code, msg.reason));
        } else {
          this.handle(msg);
        }
      };
      ws.onclose = (ev) => {
        this.connected = false;
        for (const { reject: rej } of this.pending.values()) rej(new OrderError('closed', 'the connection closed'));
        this.pending.clear();
        if (!welcomed) reject(new Error(`the connection closed before welcome (code ${ev.code})`));
        this.emit('close', ev, { welcomed, drop: isDrop({ welcomed, leaving: this.leaving, kicked: this.kicked, refusal: this.refusal }) });
      };
      ws.onerror = () => {
        if (!welcomed) reject(new Error(`cannot connect to ${this.url}`));
      };
    });
  }

  applyWelcome(msg) {
    this.user = msg.user;
    this.role = msg.role;
    this.epoch = msg.epoch ?? null;
    this.joined = true;
    this.resumed = !!msg.resumed && !msg.snapshot;
    if (this.resumed) {
      // The same run kept every event since `revision`: they follow (the old avatar's
      // `left`, its leases' ends, this connection's `joined` last), the state stays.
      this.emit('welcome', msg);
      return;
    }
    const s = msg.snapshot;
    this.revision = s.revision;
    this.sceneRevision = s.scene_revision;
    this.objects = new Map(s.objects.map((o) => [o.name, o]));
    for (const o of s.objects) this.classes.set(o.name, o.class);
    this.users = new Map(s.users.map((a) => [a.id, a]));
    this.leases = new Map(s.leases.map((l) => [l.object, l]));
    this.chat = s.chat.slice();
    this.profiles = new Map(Object.entries(s.profiles || {}));
    this.vrml = s.vrml;
    this.emit('welcome', msg);
  }

  handle(msg) {
    switch (msg.type) {
      case 'event':
        this.applyEvent(msg.event);
        break;
      case 'accepted': {
        const p = this.pending.get(msg.id);
        if (p) {
          this.pending.delete(msg.id);
          p.resolve(msg.revision);
        }
        break;
      }
      case 'error': {
        const p = msg.id != null ? this.pending.get(msg.id) : null;
        if (p) {
          this.pending.delete(msg.id);
          p.reject(new OrderError(msg.code, msg.reason));
        } else {
          console.warn(`provis: server error ${msg.code}: ${msg.reason}`);
        }
        this.emit('error', msg);
        break;
      }
      case 'illuminance':
      case 'surfaces': {
        // The answer to `illuminance` or `surfaces` (docs/protocol.md): settles its promise.
        const p = this.pending.get(msg.id);
        if (p) {
          this.pending.delete(msg.id);
          p.resolve(msg);
        }
        this.emit(msg.type, msg);
        break;
      }
      case 'pong':
        break;
      default:
        this.emit(msg.type, msg);
    }
  }

  applyEvent(event) {
    if (event.revision !== this.revision + 1) {
      this.gaps++;
      console.warn(`provis: revision gap: had ${this.revision}, got ${event.revision}`);
    }
    this.revision = event.revision;
    const b = event.body;
    switch (b.type) {
      case 'joined':
        this.users.set(b.avatar.id, b.avatar);
        break;
      case 'left':
        this.users.delete(b.user);
        if (b.user === this.user && b.reason === 'kicked') this.kicked = true;
        break;
      case 'camera': {
        const a = this.users.get(b.user);
        if (a) a.camera = b.pose;
        break;
      }
      case 'chat':
        this.chat.push(b.line);
        if (this.chat.length > 200) this.chat.shift();
        break;
      case 'lease-acquired':
        this.leases.set(b.lease.object, b.lease);
        break;
      case 'lease-released':
        this.leases.delete(b.object);
        break;
      case 'role-changed': {
        const a = this.users.get(b.user);
        if (a) a.role = b.role;
        if (b.user === this.user) this.role = b.role;
        break;
      }
      case 'protected':
        if (b.profile) this.profiles.set(b.object, b.profile);
        else this.profiles.delete(b.object);
        break;
      case 'applied':
        this.sceneRevision = b.scene_revision;
        this.applyObjects(b.batch || []);
        break;
      case 'hidden':
        this.hiddenEvents++;
        break;
      default:
        break;
    }
    this.emit(b.type, b, event);
    this.emit('event', event);
  }

  /**
   * Keeps `objects` up to date with a batch's removals, additions, re-parentings and joints,
   * in its order. A removed
   * object's leases go with it: the server ends them, and when the object was hidden from
   * this user rather than removed, that end reaches them as a `hidden` event.
   */
  applyObjects(batch) {
    for (const m of batch) {
      if (m.Remove) {
        const gone = [...this.objects.keys()].filter((n) => this.isAncestorOrSelf(m.Remove.object, n));
        for (const n of gone) this.leases.delete(n);
        for (const n of gone) this.objects.delete(n);
      } else if (m.AddSubtree) {
        for (const o of fragmentObjects(m.AddSubtree.parent, m.AddSubtree.subtree)) {
          const cls = this.classOfNew(o.name, o.parent);
          const entry = { name: o.name, parent: o.parent, class: cls };
          if (o.component) entry.component = o.component; // as the snapshot names it
          if (o.joint) entry.joint = o.joint;
          this.objects.set(o.name, entry);
          this.classes.set(o.name, cls);
        }
      } else if (m.Reparent) {
        // attach / detach: the object (with its subtree) goes under another parent.
        const o = this.objects.get(m.Reparent.object);
        if (o) o.parent = m.Reparent.parent;
      } else if (m.SetComponent) {
        // The figures the object panel shows (`set-component`).
        const o = this.objects.get(m.SetComponent.object);
        if (o) {
          const c = m.SetComponent.component || {};
          for (const key of ['mass_kg', 'power_w', 'flux_lm']) {
            if (Number.isFinite(c[key])) o[key] = c[key];
            else delete o[key];
          }
          if (c.id) o.component = c.id;
          else delete o.component;
        }
      } else if (m.SetJoint) {
        // The joint the object panel and the command line drive (`set-joint`).
        const o = this.objects.get(m.SetJoint.object);
        if (o) {
          if (m.SetJoint.joint) o.joint = m.SetJoint.joint;
          else delete o.joint;
        }
      }
    }
  }

  /**
   * The class of an added object, which the protocol does not send: the one it had when
   * seen before (undo and restore bring objects back under their names), else structure
   * under structure, else furniture. The server decides anyway; this is for hints.
   */
  classOfNew(name, parent) {
    if (this.classes.has(name)) return this.classes.get(name);
    return this.objects.get(parent)?.class === 'structure' ? 'structure' : 'furniture';
  }

  /** Sends an order; resolves with its revision on `accepted`, rejects with an OrderError. */
  order(order) {
    if (!this.ws || this.ws.readyState !== WebSocket.OPEN) {
      return Promise.reject(new OrderError('closed', 'not connected'));
    }
    const id = this.nextId++;
    return new Promise((resolve, reject) => {
      this.pending.set(id, { resolve, reject });
      this.ws.send(JSON.stringify({ type: 'order', id, order }));
    });
  }

  /**
   * Asks for the lighting at `point` (world metres) on a surface facing `normal`: resolves
   * with the `illuminance` answer ({id, scene_revision, lux, rgb, luminance, reflectance}),
   * rejects with an OrderError (`invalid`, `unavailable`…). A server that does not know the
   * message answers `malformed` without an id: the first such error while it waits rejects it.
   */
  illuminance(point, normal) {
    return this.query({ type: 'illuminance', point: point.slice(0, 3), normal: normal.slice(0, 3) });
  }

  /**
   * Asks for the calculation surfaces of the project's rules in the live lighting: resolves
   * with the `surfaces` answer ({id, scene_revision, surfaces: [{name, kind, em_lux, …, grid,
   * points, isolines}]}, docs/protocol.md), rejects with an OrderError (`unavailable`,
   * `invalid`…), as `illuminance`.
   */
  surfaces() {
    return this.query({ type: 'surfaces' });
  }

  /**
   * Sends a query of the lighting (`message` without its id) and waits for the answer naming
   * its id (or its error; or the first `malformed` error without an id, from a server that
   * does not know the message).
   */
  query(message) {
    if (!this.ws || this.ws.readyState !== WebSocket.OPEN) {
      return Promise.reject(new OrderError('closed', 'not connected'));
    }
    const id = this.nextId++;
    return new Promise((resolve, reject) => {
      const unknown = (msg) => {
        if (msg.id != null || msg.code !== 'malformed' || !this.pending.has(id)) return;
        this.pending.delete(id);
        done();
        reject(new OrderError(msg.code, msg.reason));
      };
      const done = () => this.off('error', unknown);
      this.on('error', unknown);
      this.pending.set(id, {
        resolve: (v) => {
          done();
          resolve(v);
        },
        reject: (e) => {
          done();
          reject(e);
        },
      });
      this.ws.send(JSON.stringify({ ...message, id }));
    });
  }

  /** The lease on `object` or on an ancestor or descendant held by someone else, if any. */
  blockingLease(object) {
    for (const lease of this.leases.values()) {
      if (lease.holder === this.user) continue;
      if (this.related(lease.object, object)) return lease;
    }
    return null;
  }

  /** Whether `a` and `b` are the same object, or one is an ancestor of the other. */
  related(a, b) {
    return this.isAncestorOrSelf(a, b) || this.isAncestorOrSelf(b, a);
  }

  isAncestorOrSelf(ancestor, name) {
    let n = name;
    for (let guard = 0; n != null && guard < 10000; guard++) {
      if (n === ancestor) return true;
      const o = this.objects.get(n);
      n = o ? o.parent : null;
    }
    return false;
  }

  /** Leaves the session (no reconnection follows). */
  close() {
    this.leaving = true;
    if (this.ws && this.ws.readyState === WebSocket.OPEN) {
      this.ws.send(JSON.stringify({ type: 'bye' }));
      this.ws.close();
    }
  }
}
