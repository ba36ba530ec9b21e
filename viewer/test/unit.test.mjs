// Unit tests of the viewer's pure parts, run by `node --test viewer/test/` (scripts/e2e.sh):
// the snapshot VRML reader, the rights check, the texture decoder and the latest-version
// table, picking and the object panel's hint, the drag's orders and lease tints, the status
// bar's lighting line and the exposure, the PNG decoder; the objects of added fragments.
import test from 'node:test';
import assert from 'node:assert/strict';
import zlib from 'node:zlib';
import { readScene, tokenize, axisAngleToQuaternion } from '../src/vrml.js';
import { canMove, Session, fragmentObjects } from '../src/session.js';
import { decodeTexture, TextureFormatError } from '../src/radiosity_material.js';
import { Textures } from '../src/textures.js';
import { pickTarget, moveHint, screenRect } from '../src/selection.js';
import { Mover, leaseTints } from '../src/drag.js';
import { lightingLine, exposureScale, exposureLabel } from '../src/panels.js';
import * as THREE from 'three';
import { decodePng } from './png.mjs';

const SNAPSHOT = `#VRML V2.0 utf8
# a comment { with braces }
DEF Entrance Viewpoint { position 0.8 1.6 4.4 orientation 0 -1 0 0.87 fieldOfView 0.9 description "Entrance {" }
DEF Desk2 Transform {
  translation 4.2 0 3.4
  rotation 0 1 0 3.14159265
  scale 2 1 1
  scaleOrientation 1 0 0 1.5707963
  center 0.5 0 0
  children [
    DEF Desk2/Top Transform {
      translation 0 0.735 0
      children [ DEF Desk2/Top/Shape1 Shape { appearance Appearance { material DEF Wood Material { diffuseColor 0.7 0.7 0.68 } } } ]
    }
    DEF Desk2/Leg Shape { appearance Appearance { material USE Wood } }
  ]
}
DEF Lamp Transform { translation 1 2 3 }
`;

test('tokenizer skips comments and keeps strings whole', () => {
  const t = tokenize('# x { y\nDEF A Transform { } "a { b"');
  assert.deepEqual(t.slice(0, 5), ['DEF', 'A', 'Transform', '{', '}']);
  assert.deepEqual(t[5], { string: 'a { b' });
});

test('reads every DEF Transform with its decomposition, materials and the viewpoint', () => {
  const s = readScene(SNAPSHOT);
  const d = s.transforms.get('Desk2');
  assert.deepEqual(d.translation, [4.2, 0, 3.4]);
  assert.deepEqual(d.scale, [2, 1, 1]);
  assert.deepEqual(d.center, [0.5, 0, 0]);
  assert.ok(Math.abs(d.rotation[1] - 1) < 1e-8 && Math.abs(d.rotation[3]) < 1e-8, `rotation ${d.rotation}`);
  assert.ok(Math.abs(d.scale_orientation[0] - Math.SQRT1_2) < 1e-7, `scale orientation ${d.scale_orientation}`);
  assert.deepEqual(s.transforms.get('Desk2/Top').translation, [0, 0.735, 0]);
  assert.deepEqual(s.transforms.get('Desk2/Top').rotation, [0, 0, 0, 1]);
  assert.deepEqual(s.transforms.get('Lamp').translation, [1, 2, 3]);
  assert.equal(s.materials.get('Desk2/Top/Shape1'), 'Wood');
  assert.equal(s.materials.get('Desk2/Leg'), 'Wood');
  assert.deepEqual(s.viewpoint.position, [0.8, 1.6, 4.4]);
  assert.equal(s.viewpoint.fieldOfView, 0.9);
});

test('reading never throws on garbage', () => {
  for (const text of ['', '{{{{', 'DEF', 'DEF A Transform { translation x y z }', '}}} ]]] DEF B Transform {']) {
    const s = readScene(text);
    assert.ok(s.transforms instanceof Map);
  }
  assert.deepEqual(readScene('DEF A Transform { translation x y z }').transforms.get('A').translation, [0, 0, 0]);
});

test('axis-angle to quaternion: unit, identity for a zero axis', () => {
  const q = axisAngleToQuaternion([0, 2, 0, Math.PI / 2]);
  assert.ok(Math.abs(Math.hypot(...q) - 1) < 1e-12);
  assert.ok(Math.abs(q[1] - Math.SQRT1_2) < 1e-12);
  assert.deepEqual(axisAngleToQuaternion([0, 0, 0, 1]), [0, 0, 0, 1]);
});

test('rights: viewers move nothing, participants furniture and luminaires, designers structure', () => {
  assert.equal(canMove('viewer', 'furniture'), false);
  assert.equal(canMove('participant', 'luminaire'), true);
  assert.equal(canMove('participant', 'structure'), false);
  assert.equal(canMove('designer', 'structure'), true);
  assert.equal(canMove('admin', 'structure'), true);
});

function pvtx(width, height, format, values) {
  const bytes = format === 1 ? 4 : 2;
  const buf = new ArrayBuffer(16 + width * height * 4 * bytes);
  const h = new DataView(buf);
  'PVTX'.split('').forEach((c, i) => h.setUint8(i, c.charCodeAt(0)));
  h.setUint32(4, width, true);
  h.setUint32(8, height, true);
  h.setUint32(12, format, true);
  values.forEach((v, i) => (format === 1 ? h.setFloat32(16 + 4 * i, v, true) : h.setUint16(16 + 2 * i, v, true)));
  return buf;
}

test('texture decoder: float32 as is or as half floats, float16, and typed errors', () => {
  const values = [1, 2, 3, 1, 100000, 0.5, 0, 1];
  const f = decodeTexture(pvtx(2, 1, 1, values), true);
  assert.equal(f.image.width, 2);
  assert.deepEqual([...f.image.data], [1, 2, 3, 1, 100000, 0.5, 0, 1]);
  const h = decodeTexture(pvtx(2, 1, 1, values), false);
  assert.ok(h.image.data instanceof Uint16Array);
  assert.equal(h.image.data[0], 0x3c00); // 1.0 in binary16
  assert.equal(h.image.data[4], 0x7bff); // clamped to 65504, the largest binary16
  const g = decodeTexture(pvtx(1, 1, 2, [0x3c00, 0x4000, 0, 0x3c00]), true);
  assert.equal(g.image.data[1], 0x4000);
  assert.throws(() => decodeTexture(new ArrayBuffer(8), true), TextureFormatError);
  assert.throws(() => decodeTexture(pvtx(2, 2, 1, []).slice(0, 40), true), TextureFormatError);
  assert.throws(() => decodeTexture(pvtx(1, 1, 7, []), true), TextureFormatError);
  const bad = pvtx(1, 1, 1, [0, 0, 0, 0]);
  new DataView(bad).setUint8(0, 0x51);
  assert.throws(() => decodeTexture(bad, true), TextureFormatError);
});

test('textures: one fetch at a time per name, skipping to the latest announced', async () => {
  const fetched = [];
  const saved = globalThis.fetch;
  globalThis.fetch = async (url) => {
    fetched.push(url);
    await new Promise((resolve) => setTimeout(resolve, 5));
    if (url.startsWith('/textures/missing/')) return { ok: false, status: 404 };
    return { ok: true, status: 200, arrayBuffer: async () => pvtx(1, 1, 1, [1, 1, 1, 1]) };
  };
  try {
    const t = new Textures(() => undefined, true);
    const changes = [];
    t.onChange = (name, version) => changes.push([name, version]);
    t.announce('wall', 1);
    t.announce('wall', 2);
    t.announce('wall', 3);
    t.announce('wall', 2); // older than the latest: nothing
    t.announce('missing', 0);
    assert.deepEqual(Object.fromEntries(t.latest), { wall: 3, missing: 0 });
    assert.deepEqual(t.progress(), { current: 0, announced: 2 });
    while (t.busy.size) await new Promise((resolve) => setTimeout(resolve, 5));
    assert.deepEqual(fetched, ['/textures/wall/1', '/textures/missing/0', '/textures/wall/3']);
    assert.deepEqual(changes, [['wall', 1], ['wall', 3]]);
    assert.deepEqual(t.versions(), { wall: 3 });
    assert.deepEqual(t.progress(), { current: 1, announced: 2 });
    assert.equal(t.failures, 1);
  } finally {
    globalThis.fetch = saved;
  }
});

test('picking: the outermost object first, then one level down per click, the innermost stays', () => {
  const chain = ['Desk', 'Desk/Top', 'Desk/Top/Shape1'];
  assert.equal(pickTarget(chain, null, 'Desk/Top/Shape1'), 'Desk');
  assert.equal(pickTarget(chain, 'Lamp', 'Desk/Top/Shape1'), 'Desk');
  assert.equal(pickTarget(chain, 'Desk', 'Desk/Top/Shape1'), 'Desk/Top');
  assert.equal(pickTarget(chain, 'Desk/Top', 'Desk/Top/Shape1'), 'Desk/Top/Shape1');
  assert.equal(pickTarget(chain, 'Desk/Top/Shape1', 'Desk/Top/Shape1'), 'Desk/Top/Shape1');
  assert.equal(pickTarget([], null, 'Floor'), 'Floor');
});

test('object panel: the lease and the hint name who may move it and who holds it', () => {
  const ana = { holder_name: 'Ana' };
  assert.deepEqual(moveHint({ role: 'viewer', cls: 'furniture', allowed: false, blocking: null, own: false }), {
    lease: 'free',
    blocked: true,
    hint: 'You joined as a viewer: you can look, not move.',
  });
  assert.deepEqual(moveHint({ role: 'participant', cls: 'structure', allowed: false, blocking: ana, own: false }), {
    lease: 'held by Ana',
    blocked: true,
    hint: 'structure is moved by designers; your role is participant.',
  });
  assert.deepEqual(moveHint({ role: 'participant', cls: 'luminaire', allowed: true, blocking: ana, own: false }), {
    lease: 'held by Ana',
    blocked: true,
    hint: 'Held by Ana: you cannot move it until they let go.',
  });
  assert.deepEqual(moveHint({ role: 'designer', cls: 'furniture', allowed: true, blocking: null, own: true }), {
    lease: 'held by you',
    blocked: false,
    hint: 'Drag the gizmo to move it (T: move, R: rotate).',
  });
});

test('screen rectangle of a box seen straight on, and none for an empty box', () => {
  const camera = new THREE.OrthographicCamera(-1, 1, 1, -1, 0.1, 10);
  camera.position.set(0, 0, 5);
  camera.updateMatrixWorld();
  const box = new THREE.Box3(new THREE.Vector3(-0.5, 0, -0.5), new THREE.Vector3(0.5, 0.5, 0.5));
  const r = screenRect(box, camera, 200, 100);
  for (const [k, v] of Object.entries({ x: 50, y: 25, width: 100, height: 25 })) assert.ok(Math.abs(r[k] - v) < 1e-9, `${k} ${r[k]}`);
  assert.equal(screenRect(new THREE.Box3(), camera, 200, 100), null);
});

test('lease tints: others\' leases in the holder\'s colour, orange for an unknown holder, none for one\'s own', () => {
  const leases = [
    { object: 'Lamp', holder: 1 },
    { object: 'Desk', holder: 2 },
    { object: 'Chair', holder: 9 },
  ];
  const users = new Map([
    [1, { colour: '#112233' }],
    [2, { colour: '#445566' }],
  ]);
  assert.deepEqual([...leaseTints(leases, users, 1)], [
    ['Desk', '#445566'],
    ['Chair', '#ff8800'],
  ]);
});

function fakeSession({ role = 'participant', blocking = null, refuse = null } = {}) {
  const orders = [];
  return {
    orders,
    role,
    objects: new Map([['Lamp', { name: 'Lamp', parent: null, class: 'luminaire' }], ['Wall', { name: 'Wall', parent: null, class: 'structure' }]]),
    blockingLease: () => blocking,
    order(o) {
      orders.push(o);
      if (refuse && o.type === refuse.type) return Promise.reject(refuse.error);
      return Promise.resolve(orders.length);
    },
  };
}

test('a drag\'s orders: acquire, the final move, release', async () => {
  const session = fakeSession();
  const toasts = [];
  const mover = new Mover(session, (name) => ({ name, translation: [1, 2, 3] }), (t) => toasts.push(t));
  await mover.begin('Lamp');
  assert.equal(mover.active, 'Lamp');
  await mover.end('Lamp');
  assert.equal(mover.active, null);
  assert.deepEqual(session.orders, [
    { type: 'acquire', object: 'Lamp' },
    { type: 'move', object: 'Lamp', transform: { name: 'Lamp', translation: [1, 2, 3] } },
    { type: 'release', object: 'Lamp' },
  ]);
  assert.deepEqual(toasts, []);
});

test('a drag refused: held by another, not the role\'s to move, or the acquire refused', async () => {
  const held = fakeSession({ blocking: { object: 'Lamp', holder_name: 'Ana' } });
  await assert.rejects(new Mover(held, () => null, () => {}).begin('Lamp'), (e) => e.code === 'leased' && /held by Ana/.test(e.reason));
  assert.deepEqual(held.orders, []);
  const viewer = fakeSession({ role: 'viewer' });
  await assert.rejects(new Mover(viewer, () => null, () => {}).begin('Lamp'), (e) => e.code === 'forbidden');
  const participant = fakeSession();
  await assert.rejects(new Mover(participant, () => null, () => {}).begin('Wall'), (e) => e.code === 'forbidden' && /cannot move structure/.test(e.reason));
  assert.deepEqual([...viewer.orders, ...participant.orders], []);
  const refused = fakeSession({ refuse: { type: 'acquire', error: new Error('leased') } });
  const mover = new Mover(refused, () => null, () => {});
  await assert.rejects(mover.begin('Lamp'), /leased/);
  assert.equal(mover.active, null);
});

test('status bar lighting line: state words, error before residual, work done', () => {
  assert.deepEqual(lightingLine(null), { text: 'lighting: no solution yet', className: '' });
  assert.deepEqual(
    lightingLine({ state: 'budget', scene_revision: 4, error: 0.000123, residual: 0.5, pending: 12, iterations: 3, elements: 544, links: 18925, seconds: 1.5 }),
    { text: 'lighting: best so far, refining… · of scene 4 · error 1.2e-4 · 12 links to refine · 3 iterations · 544 elements · 18925 links · 1.50 s', className: 'budget' },
  );
  assert.deepEqual(lightingLine({ state: 'converged', residual: 0.25, pending: 0 }), { text: 'lighting: converged · residual 0.25', className: 'converged' });
  assert.deepEqual(lightingLine({ state: 'odd', message: 'why' }), { text: 'lighting: odd · why', className: 'odd' });
});

test('exposure: 2^EV / 250 cd/m², written with its sign', () => {
  assert.equal(exposureScale(0), 1 / 250);
  assert.equal(exposureScale(2), 4 / 250);
  assert.equal(exposureLabel(0), '+0.0 EV');
  assert.equal(exposureLabel(1.25), '+1.3 EV');
  assert.equal(exposureLabel(-2), '-2.0 EV');
});

function crcTable() {
  const t = [];
  for (let n = 0; n < 256; n++) {
    let c = n;
    for (let k = 0; k < 8; k++) c = c & 1 ? 0xedb88320 ^ (c >>> 1) : c >>> 1;
    t.push(c >>> 0);
  }
  return t;
}
const CRC = crcTable();
function chunk(type, data) {
  const len = Buffer.alloc(4);
  len.writeUInt32BE(data.length);
  const td = Buffer.concat([Buffer.from(type, 'latin1'), data]);
  let c = 0xffffffff;
  for (const b of td) c = CRC[(c ^ b) & 255] ^ (c >>> 8);
  const crc = Buffer.alloc(4);
  crc.writeUInt32BE((c ^ 0xffffffff) >>> 0);
  return Buffer.concat([len, td, crc]);
}

test('PNG decoder undoes every filter type', () => {
  // 3×5 RGB, one row per filter type 0–4, each pixel (x·40 + y, 200 − x·30, y·50).
  const w = 3;
  const h = 5;
  const px = (x, y) => [x * 40 + y, 200 - x * 30, y * 50];
  const rows = [];
  let prev = new Array(w * 3).fill(0);
  for (let y = 0; y < h; y++) {
    const cur = [];
    for (let x = 0; x < w; x++) cur.push(...px(x, y));
    const filtered = cur.map((v, i) => {
      const a = i >= 3 ? cur[i - 3] : 0;
      const b = prev[i];
      const c = i >= 3 ? prev[i - 3] : 0;
      const pred = [0, a, b, (a + b) >> 1, (() => {
        const p = a + b - c;
        const pa = Math.abs(p - a), pb = Math.abs(p - b), pc = Math.abs(p - c);
        return pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
      })()][y];
      return (v - pred) & 255;
    });
    rows.push(Buffer.from([y, ...filtered]));
    prev = cur;
  }
  const ihdr = Buffer.alloc(13);
  ihdr.writeUInt32BE(w, 0);
  ihdr.writeUInt32BE(h, 4);
  ihdr[8] = 8;
  ihdr[9] = 2;
  const png = Buffer.concat([
    Buffer.from([137, 80, 78, 71, 13, 10, 26, 10]),
    chunk('IHDR', ihdr),
    chunk('IDAT', zlib.deflateSync(Buffer.concat(rows))),
    chunk('IEND', Buffer.alloc(0)),
  ]);
  const img = decodePng(png);
  assert.equal(img.width, w);
  assert.equal(img.height, h);
  for (let y = 0; y < h; y++) {
    for (let x = 0; x < w; x++) {
      const o = (y * w + x) * 4;
      assert.deepEqual([...img.rgba.slice(o, o + 4)], [...px(x, y), 255], `pixel ${x},${y}`);
    }
  }
  assert.throws(() => decodePng(Buffer.from('not a png')), /not a PNG/);
});

const SNAP = {
  revision: 10,
  scene_revision: 2,
  vrml: '',
  objects: [
    { name: 'root', parent: null, class: 'furniture' },
    { name: 'Room', parent: 'root', class: 'structure' },
    { name: 'Desk', parent: 'root', class: 'furniture' },
    { name: 'Lamp', parent: 'Desk', class: 'luminaire' },
  ],
  users: [{ id: 1, name: 'Ana', role: 'participant', colour: '#e6194b', camera: null, joined_at: 0 }],
  leases: [],
  textures: {},
  chat: [],
};

// The subtree of an AddSubtree as the server sends it (a restore, an undone removal).
const FRAGMENT = {
  root: 0,
  objects: [
    { name: 'root', parent: null, children: [1, 3], transform: null },
    { name: 'Desk', parent: 0, children: [2], transform: { translation: [1, 0, 0], rotation: [0, 0, 0, 1], scale: [1, 1, 1], scale_orientation: [0, 0, 0, 1], center: [0, 0, 0] } },
    { name: 'Lamp', parent: 1, children: [], transform: { translation: [0, 0.75, 0], rotation: [0, 0, 0, 1], scale: [1, 1, 1], scale_orientation: [0, 0, 0, 1], center: [0, 0, 0] } },
    { name: 'NewChair', parent: 0, children: [], transform: null },
    null,
  ],
};

test('fragment objects: the root\'s children under the parent, parents first, with their transforms', () => {
  const o = fragmentObjects('Room', FRAGMENT);
  assert.deepEqual(o.map((x) => [x.name, x.parent]), [['Desk', 'Room'], ['NewChair', 'Room'], ['Lamp', 'Desk']]);
  assert.deepEqual(o[2].transform.translation, [0, 0.75, 0]);
  assert.deepEqual(fragmentObjects('Room', { root: 0, objects: [] }), []);
});

test('session objects follow a restore: removed subtrees go, added ones come back with their classes', () => {
  const s = new Session('ws://x/ws', 'Ana', 'designer');
  s.applyWelcome({ type: 'welcome', user: 1, role: 'designer', snapshot: SNAP });
  s.applyEvent({ revision: 11, at: 0, body: { type: 'applied', by: 1, verb: 'restore', scene_revision: 3, batch: [{ Remove: { object: 'Desk' } }], changes: {} } });
  assert.deepEqual([...s.objects.keys()], ['root', 'Room']);
  s.applyEvent({ revision: 12, at: 0, body: { type: 'applied', by: 1, verb: 'undo', scene_revision: 4, batch: [{ AddSubtree: { parent: 'Room', subtree: FRAGMENT } }], changes: {} } });
  assert.deepEqual(s.objects.get('Lamp'), { name: 'Lamp', parent: 'Desk', class: 'luminaire' });
  assert.equal(s.objects.get('Desk').parent, 'Room');
  assert.equal(s.objects.get('NewChair').class, 'structure'); // unknown, under structure
  assert.equal(s.sceneRevision, 4);
});
