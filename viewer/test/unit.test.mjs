// Unit tests of the viewer's pure parts, run by `node --test viewer/test/` (scripts/e2e.sh):
// the snapshot VRML reader, the rights check, the texture decoder and the latest-version
// table, picking and the object panel's hint, the drag's orders and lease tints, the status
// bar's lighting line and the exposure, the PNG decoder; the reconnection (back-off, what is
// a drop, resume in hello, a resumed or a snapshot welcome), undo keys, history rows, the
// objects of added fragments; the project's base path and switcher; protection profiles
// (inheritance, who passes a rule, the panel's rows, the editor's profile, the see rule); the session
// under see rules (hidden events, an object hidden and shown again) and a drag whose object went;
// the legend's visibility, a newcomer's start beside the others, the framing from bounds, the
// gizmo's size near the viewport's edges; the Constructeur: the library panel's rows and who may
// place, the surface test, the snapping, the parent rule, the transforms in the parent's frame,
// the wall test, the typed values, the command line's grammar and completion, the outliner's rows; the Expert panel's rows, outlines and focus;
// driving a mechanism (ray → hinge angle, ray → slider travel, the clamp, the drive's orders), a component model's bounds and
// geometry, the library drag's slop and ghost colour, the thumbnail's camera, prototype links, the view state, anchor snapping;
// the Lux tool (its labels' figures, the normal towards the eye, the query and its answer, labels kept, cleared and asked again);
// the calculation grids (the report's ramp and round scale, legend ticks, the cells' label layout, the cells' quads, the outlines,
// the luminance scale over the texels) and the surfaces query.
import test from 'node:test';
import assert from 'node:assert/strict';
import zlib from 'node:zlib';
import { readScene, tokenize, axisAngleToQuaternion } from '../src/vrml.js';
import { canMove, Session, fragmentObjects } from '../src/session.js';
import { backoffDelay, isDrop, connectionLabel, Reconnector, refusalMessage, BACKOFF_MAX_MS } from '../src/reconnect.js';
import { undoKeyAction, formatTime, historyRow, canRestore } from '../src/history.js';
import { decodeTexture, TextureFormatError } from '../src/radiosity_material.js';
import { Textures, bands } from '../src/textures.js';
import { parseTexture, applyRects, rgb9e5Value, rgb9e5ToHalf, toHalf, FORMAT_RGB9E5, FORMAT_F16 } from '../src/texture_codec.js';
import { DataUtils } from 'three';
import { pickTarget, moveHint, screenRect, objectDocs } from '../src/selection.js';
import { canAssemble, placeRefusal, quantity, libraryRows, componentOf, uploadBody } from '../src/library.js';
import {
  isStandable,
  snapDegrees,
  cameraYaw,
  placementParent,
  placementTransform,
  movedTransform,
  yawOf,
  footprintBox,
  isWallBox,
  boxesOverlap,
  wallInTheWay,
  fieldValues,
  readFields,
  DEFAULT_FOOTPRINT,
  mountOf,
  surfaceFits,
  wallPlacement,
  thingInTheWay,
  Constructeur,
} from '../src/constructeur.js';
import { parseCommand, completeCommand, parseNumber, VERBS } from '../src/commandline.js';
import { outlineRows, ancestorsOf } from '../src/outliner.js';
import { Mover, leaseTints, gizmoSize, GIZMO_SIZE, GIZMO_MIN_SIZE, snapSettings } from '../src/drag.js';
import { lightingLine, exposureScale, exposureLabel, legendShown } from '../src/panels.js';
import { clearStart } from '../src/avatars.js';
import { frameBounds, World } from '../src/world.js';
import { effectiveRule, ruleAllows, describeRule, roleAllows, profileVerdict, protectionRows, parseUsers, editorFields, profileFromFields, authorOf, localUser } from '../src/protection.js';
import { basePath, projectOf, joinBase, projectPath, switcherEntries, showSwitcher, pageTitle, Project, parseLink, objectLink } from '../src/project.js';
import { expertRows, findingFigures, fmtNumber, offendingObjects, focusView } from '../src/expert.js';
import { canSetRules, rulesSource, offsetOf } from '../src/rules.js';
import { figureValues, figuresOrder } from '../src/figures.js';
import { payloadBounds, payloadGeometry } from '../src/models.js';
import { ViewState, viewStateKey, readViewState, writeViewState, underAny } from '../src/viewstate.js';
import { thumbnailView } from '../src/thumbnails.js';
import { anchorSnap, linkKinds } from '../src/anchors.js';
import { dragStarted, ghostColour, GHOST_OK, GHOST_REFUSED } from '../src/dragdrop.js';
import { movingPart, rayHingeAngle, raySliderTravel, angleStep, clampJoint, roundJoint, driveHint, JointMover } from '../src/mechanism.js';
import { LuxTool, luxLabel, formatFigure, facingNormal, staleAfter, MAX_MARKERS } from '../src/lux.js';
import { RAMP, falseColour, hex, niceStep, scaleMax, legendTicks, labelLayout, LABEL_MIN_PX, darkText, cellQuads, outlineSegments, verdict, luminanceScaleMax, LIFT_M, recheckAfterReport } from '../src/grids.js';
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

/** A `PVTD` delta (viewer/SERVER_API.md): rects [{x, y, width, height, values}], u32 texels (RGB9E5). */
function pvtd(width, height, since, version, rects) {
  const size = 40 + rects.reduce((n, r) => n + 16 + 4 * r.width * r.height, 0);
  const buf = new ArrayBuffer(size);
  const h = new DataView(buf);
  'PVTD'.split('').forEach((c, i) => h.setUint8(i, c.charCodeAt(0)));
  [width, height, FORMAT_RGB9E5].forEach((v, i) => h.setUint32(4 + 4 * i, v, true));
  h.setBigUint64(16, BigInt(since), true);
  h.setBigUint64(24, BigInt(version), true);
  h.setUint32(32, rects.length, true);
  let at = 40;
  for (const r of rects) {
    [r.x, r.y, r.width, r.height].forEach((v, i) => h.setUint32(at + 4 * i, v, true));
    at += 16;
    r.values.forEach((v, i) => h.setUint32(at + 4 * i, v, true));
    at += 4 * r.values.length;
  }
  return buf;
}

/** A whole RGB9E5 atlas of u32 texels. */
function pvtx9(width, height, values) {
  const buf = new ArrayBuffer(16 + 4 * width * height);
  const h = new DataView(buf);
  'PVTX'.split('').forEach((c, i) => h.setUint8(i, c.charCodeAt(0)));
  [width, height, FORMAT_RGB9E5].forEach((v, i) => h.setUint32(4 + 4 * i, v, true));
  values.forEach((v, i) => h.setUint32(16 + 4 * i, v, true));
  return buf;
}

test('texture codec: RGB9E5 values (as the server encodes them), half floats, atlases and deltas', () => {
  // crates/provis/src/server/texture.rs: 1.0 is mantissa 256, exponent 16.
  const one = (256 | (16 << 27)) >>> 0;
  assert.deepEqual(rgb9e5Value(one), [1, 0, 0]);
  assert.deepEqual(rgb9e5Value(0), [0, 0, 0]);
  assert.deepEqual(rgb9e5Value(511 | (511 << 9) | (511 << 18) | (31 << 27)), [65408, 65408, 65408]);
  // 2 = 256 · 2^(17 − 24) in green, 0.5 = 64 · 2^(17 − 24) in blue.
  assert.deepEqual(rgb9e5Value((256 << 9) | (64 << 18) | (17 << 27)), [0, 2, 0.5]);
  assert.deepEqual([1, 2, 0.5, 65504, 1e6, 0, -2, 1 / 3].map(toHalf), [0x3c00, 0x4000, 0x3800, 0x7bff, 0x7bff, 0, 0xc000, 0x3555]);
  const full = parseTexture(pvtx9(2, 1, [one, 7]));
  assert.equal(full.kind, 'full');
  assert.equal(full.format, FORMAT_RGB9E5);
  assert.ok(full.data instanceof Uint32Array);
  assert.deepEqual([...full.data], [one, 7]);
  const d = parseTexture(pvtd(4, 3, 5, 7, [{ x: 1, y: 1, width: 2, height: 2, values: [1, 2, 3, 4] }, { x: 0, y: 0, width: 1, height: 1, values: [9] }]));
  assert.equal(d.kind, 'delta');
  assert.deepEqual([d.width, d.height, d.since, d.version, d.rects.length], [4, 3, 5, 7, 2]);
  assert.deepEqual([...d.rects[0].data], [1, 2, 3, 4]);
  const target = new Uint32Array(12);
  applyRects(target, 4, d.rects, 1);
  assert.deepEqual([...target], [9, 0, 0, 0, 0, 1, 2, 0, 0, 3, 4, 0]);
  // RGBA elements: a 1 × 1 rectangle of four values at (1, 0) of a 2-wide atlas.
  const rgba = new Float32Array(8);
  applyRects(rgba, 2, [{ x: 1, y: 0, width: 1, height: 1, data: Float32Array.of(1, 2, 3, 4) }], 4);
  assert.deepEqual([...rgba], [0, 0, 0, 0, 1, 2, 3, 4]);
  // Rectangles outside the atlas, truncated deltas: typed errors, no texels written.
  assert.throws(() => parseTexture(pvtd(4, 3, 5, 7, [{ x: 3, y: 0, width: 2, height: 1, values: [1, 2] }])), TextureFormatError);
  assert.throws(() => parseTexture(pvtd(4, 3, 5, 7, [{ x: 0, y: 0, width: 2, height: 2, values: [1, 2, 3, 4] }]).slice(0, 60)), TextureFormatError);
  assert.throws(() => parseTexture(pvtd(4, 3, 5, 7, []).slice(0, 30)), TextureFormatError);
  assert.throws(() => parseTexture(pvtx9(2, 2, [1, 2, 3, 4]).slice(0, 28)), TextureFormatError);
  // RGB9E5 → binary16, exactly, over every exponent and mantissa.
  for (let e = 0; e < 32; e++) {
    for (const m of [0, 1, 2, 3, 255, 256, 257, 300, 511]) {
      const packed = (m | ((m >> 1) << 9) | (((m * 3) & 0x1ff) << 18) | (e << 27)) >>> 0;
      const h = rgb9e5ToHalf(Uint32Array.of(packed));
      const want = rgb9e5Value(packed);
      assert.deepEqual([0, 1, 2].map((c) => DataUtils.fromHalfFloat(h[c])), want, `e ${e} m ${m}`);
      assert.equal(h[3], 0x3c00);
    }
  }
  const halves = parseTexture(pvtd(4, 3, 5, 7, [{ x: 1, y: 1, width: 1, height: 1, values: [one] }]), { halfFloats: true });
  assert.equal(halves.format, FORMAT_F16);
  assert.deepEqual([...halves.rects[0].data], [0x3c00, 0, 0, 0x3c00]);
  const tex = decodeTexture(pvtx9(2, 1, [one, 7]), true);
  assert.equal(tex.userData.format, FORMAT_RGB9E5);
  assert.throws(() => decodeTexture(pvtd(4, 3, 5, 7, []), true), TextureFormatError);
});

test('texture uploads: bands within the budget, deltas as sub-rectangles, a version shown once all of it is up', async () => {
  assert.deepEqual(bands([2, 3, 10, 5], 25), [[2, 3, 10, 2], [2, 5, 10, 2], [2, 7, 10, 1]]);
  assert.deepEqual(bands([0, 0, 100, 2], 10), [[0, 0, 100, 1], [0, 1, 100, 1]]);
  const calls = [];
  const renderer = {
    initTexture: (t) => calls.push(['init', t.image.width, t.image.height]),
    copyTextureToTexture: (src, dst, box, at) => {
      assert.equal(src.image.data, dst.image.data, 'the staging texture shares the texels');
      calls.push(['copy', box.min.x, box.min.y, box.max.x - box.min.x, box.max.y - box.min.y, at.x, at.y]);
    },
  };
  const answers = new Map([
    ['/textures/wall/1?format=rgb9e5', pvtx9(32, 32, new Array(32 * 32).fill(1))],
    ['/textures/wall/2?format=rgb9e5&since=1', pvtd(32, 32, 1, 2, [{ x: 16, y: 0, width: 16, height: 16, values: new Array(256).fill(5) }])],
    // A delta from another version than the one held: fetched again whole.
    ['/textures/wall/3?format=rgb9e5&since=2', pvtd(32, 32, 1, 3, [{ x: 0, y: 0, width: 1, height: 1, values: [9] }])],
    ['/textures/wall/3?format=rgb9e5', pvtx9(32, 32, new Array(32 * 32).fill(3))],
  ]);
  const urls = [];
  const load = async (url) => {
    urls.push(url);
    return { status: 200, parsed: parseTexture(answers.get(url).slice(0)) };
  };
  const t = new Textures(() => undefined, true, '/', { renderer, load, budget: 128 });
  const changes = [];
  t.onChange = (name, version) => changes.push([name, version]);
  const settle = async () => {
    while (t.busy.size) await new Promise((r) => setTimeout(r, 1));
  };
  t.announce('wall', 1);
  await settle();
  assert.deepEqual(changes, [], 'not shown before it is uploaded');
  assert.equal(t.flush(), 32 * 32, 'a new atlas goes up whole, whatever the budget');
  assert.deepEqual(calls.splice(0), [['init', 32, 32]]);
  assert.deepEqual(changes.splice(0), [['wall', 1]]);
  t.announce('wall', 2);
  await settle();
  assert.equal(t.textures.get('wall').image.data[16], 5, 'the delta is in the texels');
  assert.equal(t.textures.get('wall').image.data[15], 1);
  // 16 × 16 in bands of 8 rows (128 texels): two frames.
  assert.equal(t.flush(), 128);
  assert.deepEqual(changes, []);
  assert.equal(t.flush(), 128);
  assert.equal(t.flush(), 0);
  assert.deepEqual(calls.splice(0), [['copy', 16, 0, 16, 8, 16, 0], ['copy', 16, 8, 16, 8, 16, 8]]);
  assert.deepEqual(changes.splice(0), [['wall', 2]]);
  t.announce('wall', 3);
  await settle();
  assert.deepEqual(urls.slice(-2), ['/textures/wall/3?format=rgb9e5&since=2', '/textures/wall/3?format=rgb9e5']);
  while (t.flush());
  assert.equal(t.textures.get('wall').image.data[0], 3);
  assert.equal(calls.filter((c) => c[0] === 'copy').length, 8, 'the whole, same size, in bands of 4 rows');
  assert.deepEqual(changes.splice(0), [['wall', 3]]);
  assert.deepEqual(t.versions(), { wall: 3 });
  assert.equal(t.failures, 1);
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
    assert.deepEqual(fetched, ['/textures/wall/1?format=rgb9e5', '/textures/missing/0?format=rgb9e5', '/textures/wall/3?format=rgb9e5&since=1']);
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
  // A protection profile: before the lease, since no lease would help.
  const byDesk = { allowed: false, text: 'designers and above, and Dana', from: 'Desk1' };
  assert.deepEqual(moveHint({ role: 'participant', cls: 'luminaire', allowed: true, blocking: ana, own: false, profile: byDesk, name: 'DeskLamp' }), {
    lease: 'held by Ana',
    blocked: true,
    hint: 'Protected: only designers and above, and Dana may move it (the profile of Desk1).',
  });
  assert.equal(moveHint({ role: 'participant', cls: 'furniture', allowed: true, blocking: null, own: false, profile: { ...byDesk, from: 'Desk1' }, name: 'Desk1' }).hint, 'Protected: only designers and above, and Dana may move it.');
  assert.equal(moveHint({ role: 'participant', cls: 'furniture', allowed: true, blocking: null, own: false, profile: { allowed: true, text: 'x', from: 'Desk1' }, name: 'Desk1' }).blocked, false);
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

function fakeSession({ role = 'participant', blocking = null, refuse = null, profiles = {} } = {}) {
  const orders = [];
  return {
    orders,
    role,
    user: 1,
    askedName: 'Bob',
    users: new Map([[1, { id: 1, name: 'Bob', role }]]),
    profiles: new Map(Object.entries(profiles)),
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
  // A protection profile the server would enforce: no acquire is sent.
  const guarded = fakeSession({ profiles: { Lamp: { move: { role: 'designer' } } } });
  await assert.rejects(new Mover(guarded, () => null, () => {}).begin('Lamp'), (e) => e.code === 'forbidden' && e.reason === "'Lamp' is protected: only designers and above may move it");
  assert.deepEqual(guarded.orders, []);
  const named = fakeSession({ profiles: { Lamp: { move: { role: 'designer', users: ['Bob'] } } } });
  await new Mover(named, () => null, () => {}).begin('Lamp');
  assert.deepEqual(named.orders, [{ type: 'acquire', object: 'Lamp' }]);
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

test('back-off: 0.5 s doubling to 10 s, jitter within ±20 %, capped', () => {
  const low = () => 0;
  const mid = () => 0.5;
  const high = () => 0.999999;
  assert.deepEqual([0, 1, 2, 3, 4, 5, 9].map((a) => backoffDelay(a, mid)), [500, 1000, 2000, 4000, 8000, 10000, 10000]);
  assert.equal(backoffDelay(0, low), 400);
  assert.equal(backoffDelay(0, high), 600);
  assert.equal(backoffDelay(3, low), 3200);
  assert.equal(backoffDelay(20, high), BACKOFF_MAX_MS);
  assert.equal(backoffDelay(20, low), 8000);
  for (let a = 0; a < 12; a++) {
    const d = backoffDelay(a);
    assert.ok(d >= 400 && d <= BACKOFF_MAX_MS, `attempt ${a}: ${d}`);
  }
});

test('a drop is any close of a joined connection but a leave, a kick or a final refusal', () => {
  const base = { welcomed: true, leaving: false, kicked: false, refusal: null };
  assert.equal(isDrop(base), true);
  assert.equal(isDrop({ ...base, leaving: true }), false);
  assert.equal(isDrop({ ...base, kicked: true }), false);
  assert.equal(isDrop({ ...base, refusal: 'forbidden' }), false);
  assert.equal(isDrop({ ...base, refusal: 'unauthorized' }), false);
  assert.equal(isDrop({ ...base, refusal: 'session-full' }), true);
  assert.equal(isDrop({ ...base, welcomed: false }), false);
});

test('connection label: countdown, attempt under way, reconnected for 3 s, gave up', () => {
  const s = { connected: false, joined: true, state: 'waiting', retryAt: 10000, since: 0, now: 6100 };
  assert.equal(connectionLabel(s), 'reconnecting in 4 s…');
  assert.equal(connectionLabel({ ...s, now: 9990 }), 'reconnecting in 1 s…');
  assert.equal(connectionLabel({ ...s, state: 'connecting' }), 'reconnecting…');
  assert.equal(connectionLabel({ ...s, state: 'reconnected', connected: true, since: 5000 }), 'reconnected');
  assert.equal(connectionLabel({ ...s, state: 'reconnected', connected: true, since: 0 }), 'connected');
  assert.equal(connectionLabel({ ...s, state: 'gave-up' }), 'disconnected (gave up reconnecting)');
  assert.equal(connectionLabel({ ...s, state: 'idle' }), 'disconnected');
  assert.equal(connectionLabel({ ...s, state: 'idle', joined: false }), 'connecting…');
  assert.equal(connectionLabel({ ...s, state: 'idle', connected: true }), 'connected');
  assert.equal(connectionLabel({ ...s, state: 'idle', joined: false, failed: 'This server lets in its users only' }), 'not connected');
});

/** A Reconnector on a fake clock: `run()` fires the next timer. */
function fakeReconnector(results, maxAttempts) {
  let t = 0;
  const timers = [];
  const calls = [];
  const states = [];
  const r = new Reconnector({
    connect: () => {
      calls.push(t);
      const next = results.shift();
      return next instanceof Error ? Promise.reject(next) : Promise.resolve(next);
    },
    onChange: (s) => states.push(s),
    schedule: (fn, ms) => {
      timers.push({ fn, at: t + ms });
      return timers.length;
    },
    cancel: () => {},
    now: () => t,
    random: () => 0.5,
    maxAttempts,
  });
  const run = async () => {
    const timer = timers.shift();
    assert.ok(timer, 'a timer is set');
    t = timer.at;
    await timer.fn();
  };
  return { r, run, calls, states, timers };
}

test('reconnector: backs off between failed attempts, resets after success', async () => {
  const refusedFull = Object.assign(new Error('session-full: 64 users'), { code: 'session-full' });
  const { r, run, calls, states, timers } = fakeReconnector([new Error('cannot connect'), refusedFull, { type: 'welcome', resumed: true }]);
  r.dropped();
  assert.equal(r.state, 'waiting');
  assert.equal(r.retryAt, 500);
  r.dropped(); // a second close while waiting changes nothing
  assert.equal(timers.length, 1);
  await run();
  await run();
  await run();
  assert.deepEqual(calls, [500, 1500, 3500]); // waits of 0.5, 1 and 2 s
  assert.equal(r.state, 'reconnected');
  assert.equal(r.reconnects, 1);
  assert.equal(r.attempt, 0);
  assert.deepEqual(states, ['waiting', 'connecting', 'waiting', 'connecting', 'waiting', 'connecting', 'reconnected']);
  assert.deepEqual(r.lastWelcome, { type: 'welcome', resumed: true });
  // The next drop starts from the first wait again.
  r.dropped();
  assert.equal(r.retryAt - 3500, 500);
  assert.equal(r.drops, 2);
});

test('reconnector: gives up after its attempts, stops on a final refusal, restarts on demand', async () => {
  const fail = () => new Error('cannot connect');
  const a = fakeReconnector([fail(), fail(), fail(), { type: 'welcome' }], 3);
  a.r.dropped();
  for (let i = 0; i < 3; i++) await a.run();
  assert.equal(a.r.state, 'gave-up');
  assert.equal(a.timers.length, 0);
  await a.r.restart();
  assert.equal(a.r.state, 'reconnected');
  assert.equal(a.calls.length, 4);

  const kicked = Object.assign(new Error('forbidden'), { code: 'forbidden' });
  const b = fakeReconnector([kicked]);
  b.r.dropped();
  await b.run();
  assert.equal(b.r.state, 'refused');
  assert.equal(b.timers.length, 0);
  assert.equal(b.r.lastError.code, 'forbidden');
});

test('refusal messages: the invitation link for unauthorized, the reason otherwise', () => {
  assert.equal(refusalMessage({ code: 'unauthorized', reason: 'x' }), 'This server lets in its users only: open your invitation link.');
  assert.equal(refusalMessage({ code: 'forbidden', reason: 'an admin removed you from this session' }), 'You cannot join: an admin removed you from this session.');
  assert.equal(refusalMessage({ code: 'session-full', reason: '64 users are present' }), 'cannot join: 64 users are present');
  assert.equal(refusalMessage(new Error('cannot connect to ws://x/ws')), 'cannot join: cannot connect to ws://x/ws');
});

/** A WebSocket stand-in: records what is sent, lets the test play the server. */
class FakeSocket {
  static OPEN = 1;
  static made = [];
  constructor(url) {
    this.url = url;
    this.sent = [];
    this.readyState = 0;
    FakeSocket.made.push(this);
  }
  send(text) {
    this.sent.push(JSON.parse(text));
  }
  close() {
    this.serverClose(1000);
  }
  open() {
    this.readyState = 1;
    this.onopen();
  }
  receive(msg) {
    this.onmessage({ data: JSON.stringify(msg) });
  }
  serverClose(code) {
    this.readyState = 3;
    this.onclose({ code });
  }
}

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

function ev(revision, body) {
  return { type: 'event', event: { revision, at: revision, body } };
}

test('session: a drop rejects pending orders and resumes with the epoch and last revision; a resumed welcome keeps the state', async () => {
  const saved = globalThis.WebSocket;
  globalThis.WebSocket = FakeSocket;
  FakeSocket.made = [];
  try {
    const s = new Session('ws://x/ws', 'Ana', 'participant');
    const closes = [];
    s.on('close', (e, info) => closes.push(info));
    const joined = s.connect();
    const ws = FakeSocket.made[0];
    ws.open();
    assert.deepEqual(ws.sent[0], { type: 'hello', v: 1, name: 'Ana', role: 'participant' });
    ws.receive({ type: 'welcome', v: 1, user: 1, role: 'participant', epoch: 'e1', snapshot: SNAP });
    await joined;
    ws.receive(ev(11, { type: 'chat', line: { from: 1, name: 'Ana', text: 'hi', at: 11 } }));
    const pending = s.order({ type: 'undo' });
    ws.serverClose(1006);
    await assert.rejects(pending, (e) => e.code === 'closed');
    assert.deepEqual(closes, [{ welcomed: true, drop: true }]);

    const again = s.connect();
    const ws2 = FakeSocket.made[1];
    ws2.open();
    assert.deepEqual(ws2.sent[0].resume, { epoch: 'e1', revision: 11 });
    ws2.receive({ type: 'welcome', v: 1, user: 2, role: 'participant', epoch: 'e1', resumed: true });
    await again;
    assert.equal(s.resumed, true);
    assert.equal(s.user, 2);
    assert.equal(s.revision, 11);
    assert.equal(s.chat.length, 1); // kept
    ws2.receive(ev(12, { type: 'left', user: 1, reason: 'disconnected' }));
    ws2.receive(ev(13, { type: 'joined', avatar: { id: 2, name: 'Ana', role: 'participant', colour: '#e6194b', camera: null, joined_at: 13 } }));
    assert.deepEqual([...s.users.keys()], [2]);
    // A kick is no drop; nor is one's own bye.
    ws2.receive(ev(14, { type: 'left', user: 2, reason: 'kicked' }));
    ws2.serverClose(1005);
    assert.deepEqual(closes[1], { welcomed: true, drop: false });

    const third = s.connect();
    const ws3 = FakeSocket.made[2];
    ws3.open();
    ws3.receive({ type: 'welcome', v: 1, user: 3, role: 'participant', epoch: 'e2', snapshot: { ...SNAP, revision: 3, chat: [] } });
    await third;
    assert.equal(s.resumed, false);
    assert.equal(s.revision, 3);
    assert.equal(s.chat.length, 0);
    assert.equal(s.epoch, 'e2');
    s.close();
    assert.deepEqual(ws3.sent.at(-1), { type: 'bye' });
    assert.deepEqual(closes[2], { welcomed: true, drop: false });

    // hello refused: the promise says why, and the close is no drop.
    const fourth = s.connect();
    const ws4 = FakeSocket.made[3];
    ws4.open();
    ws4.receive({ type: 'error', id: null, code: 'unauthorized', reason: 'this server lets in its users only' });
    ws4.serverClose(1005);
    await assert.rejects(fourth, (e) => e.code === 'unauthorized');
    assert.deepEqual(closes[3], { welcomed: false, drop: false });
  } finally {
    globalThis.WebSocket = saved;
  }
});

// The subtree of an AddSubtree as the server sends it (a restore, an undone removal).
const FRAGMENT = {
  root: 0,
  objects: [
    { name: 'root', parent: null, children: [1, 3], transform: null },
    { name: 'Desk', parent: 0, children: [2], transform: { translation: [1, 0, 0], rotation: [0, 0, 0, 1], scale: [1, 1, 1], scale_orientation: [0, 0, 0, 1], center: [0, 0, 0] } },
    { name: 'Lamp', parent: 1, children: [], transform: { translation: [0, 0.75, 0], rotation: [0, 0, 0, 1], scale: [1, 1, 1], scale_orientation: [0, 0, 0, 1], center: [0, 0, 0] }, component: { id: 'desk-lamp', mass_kg: 1.8 } },
    { name: 'NewChair', parent: 0, children: [], transform: null },
    null,
  ],
};

test('fragment objects: the root\'s children under the parent, parents first, with their transforms', () => {
  const o = fragmentObjects('Room', FRAGMENT);
  assert.deepEqual(o.map((x) => [x.name, x.parent]), [['Desk', 'Room'], ['NewChair', 'Room'], ['Lamp', 'Desk']]);
  assert.deepEqual(o[2].transform.translation, [0, 0.75, 0]);
  assert.deepEqual(o.map((x) => x.component), [null, null, 'desk-lamp'], "an instance's model root names its component");
  assert.deepEqual(fragmentObjects('Room', { root: 0, objects: [] }), []);
});

test('session objects follow a restore: removed subtrees go, added ones come back with their classes', () => {
  const s = new Session('ws://x/ws', 'Ana', 'designer');
  s.applyWelcome({ type: 'welcome', user: 1, role: 'designer', epoch: 'e', snapshot: SNAP });
  s.applyEvent({ revision: 11, at: 0, body: { type: 'applied', by: 1, verb: 'restore', scene_revision: 3, batch: [{ Remove: { object: 'Desk' } }], changes: {} } });
  assert.deepEqual([...s.objects.keys()], ['root', 'Room']);
  s.applyEvent({ revision: 12, at: 0, body: { type: 'applied', by: 1, verb: 'undo', scene_revision: 4, batch: [{ AddSubtree: { parent: 'Room', subtree: FRAGMENT } }], changes: {} } });
  assert.deepEqual(s.objects.get('Lamp'), { name: 'Lamp', parent: 'Desk', class: 'luminaire', component: 'desk-lamp' });
  assert.equal(s.objects.get('Desk').parent, 'Room');
  assert.equal(s.objects.get('NewChair').class, 'structure'); // unknown, under structure
  assert.equal(s.sceneRevision, 4);
});

test('session objects follow attach, set-joint and detach: the parent moves, the joint is kept', () => {
  const s = new Session('ws://x/ws', 'Ana', 'designer');
  s.applyWelcome({ type: 'welcome', user: 1, role: 'designer', epoch: 'e', snapshot: SNAP });
  const hinge = { kind: 'hinge', axis: [1, 0, 0], limits: [-45, 45], value: 0, anchor: 'top' };
  const tr = { translation: [0, 0.75, 0], rotation: [0, 0, 0, 1], scale: [1, 1, 1], scale_orientation: [0, 0, 0, 1], center: [0, 0, 0] };
  s.applyEvent({ revision: 11, at: 0, body: { type: 'applied', by: 1, verb: 'attach', scene_revision: 3, batch: [{ Reparent: { object: 'Desk', parent: 'root', transform: tr } }, { SetJoint: { object: 'Desk', joint: hinge } }], changes: {} } });
  assert.equal(s.objects.get('Desk').parent, 'root');
  assert.deepEqual(s.objects.get('Desk').joint, hinge);
  s.applyEvent({ revision: 12, at: 0, body: { type: 'applied', by: 1, verb: 'set-joint', scene_revision: 4, batch: [{ SetTransform: { object: 'Desk', transform: tr } }, { SetJoint: { object: 'Desk', joint: { ...hinge, value: 30 } } }], changes: {} } });
  assert.equal(s.objects.get('Desk').joint.value, 30);
  s.applyEvent({ revision: 13, at: 0, body: { type: 'applied', by: 1, verb: 'detach', scene_revision: 5, batch: [{ Reparent: { object: 'Desk', parent: 'Room', transform: tr } }, { SetJoint: { object: 'Desk', joint: null } }], changes: {} } });
  assert.equal(s.objects.get('Desk').parent, 'Room');
  assert.equal(s.objects.get('Desk').joint, undefined);
  assert.equal(s.sceneRevision, 5);
});

test('an added door set keeps its leaf\'s hinge in the session objects', () => {
  const hinge = { kind: 'hinge', axis: [0, 1, 0], limits: [0, 90], value: 0, anchor: 'hinge' };
  const subtree = {
    root: 0,
    objects: [
      { name: 'component', parent: null, children: [1] },
      { name: 'door-900', parent: 0, children: [2] },
      { name: 'Door900', parent: 1, children: [3], component: { id: 'door-900' } },
      { name: 'DoorLeaf', parent: 2, children: [], joint: hinge },
    ],
  };
  const added = fragmentObjects('world', subtree);
  assert.deepEqual(added.map((o) => [o.name, o.parent, o.component, o.joint]), [
    ['door-900', 'world', null, null],
    ['Door900', 'door-900', 'door-900', null],
    ['DoorLeaf', 'Door900', null, hinge],
  ]);
  const s = new Session('ws://x/ws', 'Ana', 'designer');
  s.applyWelcome({ type: 'welcome', user: 1, role: 'designer', epoch: 'e', snapshot: SNAP });
  s.applyEvent({ revision: 11, at: 0, body: { type: 'applied', by: 1, verb: 'add-component', scene_revision: 3, batch: [{ AddSubtree: { parent: 'root', subtree } }], changes: {} } });
  assert.deepEqual(s.objects.get('DoorLeaf').joint, hinge);
  assert.equal(s.objects.get('Door900').joint, undefined);
});

test('an upload is one component folder: text files as text, the others in Base64', () => {
  const enc = (t) => new TextEncoder().encode(t);
  const body = uploadBody([
    { path: 'my-lamp/component.toml', bytes: enc('id = "my-lamp"\n') },
    { path: 'my-lamp/my-lamp.wrl', bytes: enc('#VRML V2.0 utf8\n') },
    { path: 'my-lamp/photo.png', bytes: new Uint8Array([0x89, 0x50, 0x4e, 0x47]) },
  ]);
  assert.deepEqual(body, {
    id: 'my-lamp',
    files: { 'component.toml': 'id = "my-lamp"\n', 'my-lamp.wrl': '#VRML V2.0 utf8\n', 'photo.png': 'base64:iVBORw==' },
  });
  assert.match(uploadBody([]).error, /choose a component folder/);
  assert.match(uploadBody([{ path: 'component.toml', bytes: enc('') }]).error, /not single files/);
  assert.match(uploadBody([{ path: 'a/img/x.png', bytes: enc('') }]).error, /no sub-folder/);
  assert.match(uploadBody([{ path: 'a/component.toml', bytes: enc('') }, { path: 'b/README.md', bytes: enc('') }]).error, /one folder only/);
  assert.match(uploadBody([{ path: 'a/README.md', bytes: enc('') }]).error, /no component.toml/);
});

test('textures after a snapshot: versions replaced, a different one fetched again even if lower', async () => {
  const fetched = [];
  const saved = globalThis.fetch;
  globalThis.fetch = async (url) => {
    fetched.push(url);
    return { ok: true, status: 200, arrayBuffer: async () => pvtx(1, 1, 1, [1, 1, 1, 1]) };
  };
  try {
    const t = new Textures(() => undefined, true);
    t.announce('wall', 5);
    t.announce('old', 1);
    while (t.busy.size) await new Promise((resolve) => setTimeout(resolve, 5));
    t.resync({ wall: 2, lamp: 0 }); // a restarted server counts again
    while (t.busy.size) await new Promise((resolve) => setTimeout(resolve, 5));
    assert.deepEqual(fetched, ['/textures/wall/5?format=rgb9e5', '/textures/old/1?format=rgb9e5', '/textures/wall/2?format=rgb9e5', '/textures/lamp/0?format=rgb9e5']);
    assert.deepEqual(Object.fromEntries(t.latest), { wall: 2, lamp: 0 });
    assert.equal(t.versions().wall, 2);
  } finally {
    globalThis.fetch = saved;
  }
});

test('undo keys: Ctrl+Z, Ctrl+Shift+Z and Ctrl+Y (Cmd on macOS), not while typing, not with Alt', () => {
  const k = (key, mods = {}) => ({ key, code: `Key${key.toUpperCase()}`, ctrlKey: false, metaKey: false, shiftKey: false, altKey: false, ...mods });
  assert.equal(undoKeyAction(k('z', { ctrlKey: true })), 'undo');
  assert.equal(undoKeyAction(k('Z', { ctrlKey: true, shiftKey: true })), 'redo');
  assert.equal(undoKeyAction(k('y', { ctrlKey: true })), 'redo');
  assert.equal(undoKeyAction(k('z')), null);
  assert.equal(undoKeyAction(k('z', { ctrlKey: true }), { typing: true }), null);
  assert.equal(undoKeyAction(k('z', { ctrlKey: true, altKey: true })), null);
  assert.equal(undoKeyAction(k('z', { metaKey: true })), null); // Cmd is not Ctrl off macOS
  assert.equal(undoKeyAction(k('z', { metaKey: true }), { mac: true }), 'undo');
  assert.equal(undoKeyAction(k('z', { metaKey: true, shiftKey: true }), { mac: true }), 'redo');
  assert.equal(undoKeyAction(k('z', { ctrlKey: true }), { mac: true }), null);
  // AZERTY: the key typing Z sits at QWERTY's W; a Cyrillic layout types я at KeyZ.
  assert.equal(undoKeyAction({ key: 'z', code: 'KeyW', ctrlKey: true }), 'undo');
  assert.equal(undoKeyAction({ key: 'w', code: 'KeyZ', ctrlKey: true }), null);
  assert.equal(undoKeyAction({ key: 'я', code: 'KeyZ', ctrlKey: true }), 'undo');
  assert.equal(undoKeyAction(k('s', { ctrlKey: true })), null);
});

test('history rows: local time (date when not today), author, verb, the first targets', () => {
  const now = new Date(2026, 11, 24, 18, 0, 0).getTime();
  const today = new Date(2026, 11, 24, 9, 5, 7).getTime();
  const before = new Date(2026, 0, 2, 23, 59, 1).getTime();
  assert.equal(formatTime(today, now), '09:05:07');
  assert.equal(formatTime(before, now), '2026-01-02 23:59:01');
  assert.deepEqual(historyRow({ revision: 49, scene_revision: 1, at_ms: today, author: 'Ana', verb: 'move', targets: ['DeskLamp'] }, now), {
    revision: 49,
    sceneRevision: 1,
    time: '09:05:07',
    author: 'Ana',
    verb: 'move',
    targets: 'DeskLamp',
    allTargets: 'DeskLamp',
    open: '/api/revisions/49.wrl',
  });
  const r = historyRow({ revision: 185, scene_revision: 9, at_ms: before, author: null, verb: 'restore', targets: ['A', 'B', 'C', 'D', 'E'] }, now);
  assert.equal(r.targets, 'A, B, C +2 more');
  assert.equal(r.allTargets, 'A, B, C, D, E');
  assert.equal(r.author, '–');
  assert.equal(canRestore('participant'), false);
  assert.equal(canRestore('designer'), true);
  assert.equal(canRestore('admin'), true);
});

test('history rows of a project under /p/NAME/ open its own revisions', () => {
  const r = historyRow({ revision: 7, scene_revision: 2, at_ms: 0, author: 'Ana', verb: 'move', targets: [] }, 0, '/p/box/');
  assert.equal(r.open, '/p/box/api/revisions/7.wrl');
});

test('base path: /p/NAME/ when the page is under it, else the root (the default project)', () => {
  assert.equal(basePath('/'), '/');
  assert.equal(basePath(''), '/');
  assert.equal(basePath('/index.html'), '/');
  assert.equal(basePath('/p/office/'), '/p/office/');
  assert.equal(basePath('/p/office/index.html'), '/p/office/');
  assert.equal(basePath('/p/my-box_2/'), '/p/my-box_2/');
  assert.equal(basePath('/p/office'), '/'); // the server redirects it to /p/office/
  assert.equal(basePath('/p//'), '/');
  assert.equal(basePath('/api/p/office/'), '/');
  assert.equal(projectOf('/p/office/'), 'office');
  assert.equal(projectOf('/p/caf%C3%A9/'), 'café');
  assert.equal(projectOf('/p/%E0%A4/'), '%E0%A4'); // undecodable: as it is
  assert.equal(projectOf('/'), null);
  assert.equal(joinBase('/', 'api/scene'), '/api/scene');
  assert.equal(joinBase('/p/box/', 'ws'), '/p/box/ws');
  assert.equal(joinBase('/p/box/', '/textures/Floor/3'), '/p/box/textures/Floor/3');
  assert.equal(projectPath('box'), '/p/box/');
  const p = new Project('/p/box/');
  assert.equal(p.url('api/lighting'), '/p/box/api/lighting');
  assert.equal(p.wsUrl({ protocol: 'http:', host: '127.0.0.1:8080' }), 'ws://127.0.0.1:8080/p/box/ws');
  assert.equal(new Project('/').wsUrl({ protocol: 'https:', host: 'h' }), 'wss://h/ws');
  assert.equal(pageTitle('box'), 'box · Provis');
  assert.equal(pageTitle(null), 'Provis');
});

test('project switcher: entries link to /p/NAME/, the shown one marked; hidden for one project or none', () => {
  const list = [
    { name: 'office', revision: 12, role: 'designer' },
    { name: 'box', revision: 0, role: 'viewer' },
    { name: 42 },
    null,
  ];
  assert.deepEqual(switcherEntries(list, 'box'), [
    { name: 'office', href: '/p/office/', role: 'designer', revision: 12, current: false },
    { name: 'box', href: '/p/box/', role: 'viewer', revision: 0, current: true },
  ]);
  // At the root nothing is marked unless the server says which is the default.
  assert.deepEqual(switcherEntries(list, null).map((e) => e.current), [false, false]);
  assert.deepEqual(switcherEntries([{ name: 'a' }, { name: 'b', default: true }], null).map((e) => e.current), [false, true]);
  assert.deepEqual(switcherEntries({ not: 'a list' }, null), []);
  // The server's own link when it is a path on this origin.
  assert.deepEqual(switcherEntries([{ name: 'a', url: '/p/a/' }, { name: 'b', url: 'https://evil.example/' }, { name: 'c', url: '//evil.example/' }], null).map((e) => e.href), ['/p/a/', '/p/b/', '/p/c/']);
  assert.equal(showSwitcher(switcherEntries(list, null)), true);
  assert.equal(showSwitcher(switcherEntries([{ name: 'office' }], null)), false);
  assert.equal(showSwitcher([]), false);
});

test('project listing: 404 is a server in memory, one project at the root names it, errors keep the switcher hidden', async () => {
  const answer = (status, body) => async (url) => {
    assert.equal(url, '/api/projects');
    return { status, ok: status >= 200 && status < 300, json: async () => body };
  };
  const memory = new Project('/');
  await memory.load(answer(404, null));
  assert.equal(memory.state, 'none');
  assert.deepEqual(memory.entries, []);
  assert.equal(memory.name, null);
  const single = new Project('/');
  await single.load(answer(200, [{ name: 'office', revision: 3, role: 'admin' }]));
  assert.equal(single.state, 'ok');
  assert.equal(single.name, 'office');
  assert.equal(single.entries[0].current, true);
  const two = new Project('/p/box/');
  await two.load(answer(200, [{ name: 'office' }, { name: 'box' }]));
  assert.equal(two.name, 'box');
  assert.deepEqual(two.entries.map((e) => [e.name, e.current]), [['office', false], ['box', true]]);
  const root = new Project('/');
  await root.load(answer(200, [{ name: 'office' }, { name: 'box' }]));
  assert.equal(root.name, null);
  const broken = new Project('/');
  await broken.load(answer(500, null));
  assert.equal(broken.state, 'error');
  const offline = new Project('/');
  await offline.load(async () => {
    throw new Error('offline');
  });
  assert.equal(offline.state, 'error');
  const notJson = new Project('/');
  await notJson.load(async () => ({ status: 200, ok: true, json: async () => { throw new SyntaxError('x'); } }));
  assert.equal(notJson.state, 'error');
});

// The office's tree, as the snapshot's objects give it.
const TREE = new Map([
  ['root', null],
  ['Room', 'root'],
  ['Desk1', 'Room'],
  ['DeskLamp', 'Desk1'],
  ['LampShade', 'DeskLamp'],
  ['Chair', 'Room'],
]);
const parentOf = (n) => TREE.get(n) ?? null;

test('protection: the nearest profile on the object or an ancestor that sets the action decides', () => {
  const profiles = new Map([
    ['Room', { move: { role: 'designer' }, remove: { users: ['Dana'] } }],
    ['Desk1', { move: { role: 'participant', users: ['Carl'] } }],
    ['DeskLamp', { modify: { role: 'admin' } }],
  ]);
  assert.deepEqual(effectiveRule(profiles, parentOf, 'LampShade', 'move'), { rule: { role: 'participant', users: ['Carl'] }, from: 'Desk1' });
  assert.deepEqual(effectiveRule(profiles, parentOf, 'LampShade', 'modify'), { rule: { role: 'admin' }, from: 'DeskLamp' });
  assert.deepEqual(effectiveRule(profiles, parentOf, 'LampShade', 'remove'), { rule: { users: ['Dana'] }, from: 'Room' });
  assert.deepEqual(effectiveRule(profiles, parentOf, 'Chair', 'move'), { rule: { role: 'designer' }, from: 'Room' });
  assert.equal(effectiveRule(profiles, parentOf, 'Chair', 'modify'), null);
  assert.equal(effectiveRule(profiles, parentOf, 'root', 'move'), null);
  assert.equal(effectiveRule(profiles, parentOf, 'Unknown', 'move'), null);
  // A plain object of profiles (the snapshot's form) works too; a cycle does not hang.
  assert.deepEqual(effectiveRule({ Room: { move: {} } }, parentOf, 'Desk1', 'move'), { rule: {}, from: 'Room' });
  assert.equal(effectiveRule(new Map(), (n) => n, 'A', 'move'), null);
});

test('protection: who passes a rule — admins always, a role and above, the named accounts', () => {
  const rule = { role: 'designer', users: ['Ana'] };
  assert.equal(ruleAllows(rule, { role: 'admin', author: 'Zoe' }), true);
  assert.equal(ruleAllows(rule, { role: 'designer', author: 'Dana' }), true);
  assert.equal(ruleAllows(rule, { role: 'participant', author: 'Ana' }), true);
  assert.equal(ruleAllows(rule, { role: 'participant', author: 'Bob' }), false);
  assert.equal(ruleAllows(rule, { role: 'participant', author: null }), false);
  assert.equal(ruleAllows({}, { role: 'designer', author: 'Dana' }), false, 'an empty rule: admins only');
  assert.equal(ruleAllows({}, { role: 'admin', author: 'Zoe' }), true);
  assert.equal(ruleAllows({ role: 'viewer' }, { role: 'viewer', author: 'Carl' }), true);
  assert.equal(ruleAllows({ role: 'nonsense' }, { role: 'designer', author: 'Dana' }), false);
  assert.equal(ruleAllows(null, { role: 'viewer', author: null }), true);
  // The name a rule matches: the account's (a server with accounts), else the avatar's.
  assert.equal(authorOf({ name: 'Ana (2)', account: 'Ana' }), 'Ana');
  assert.equal(authorOf({ name: 'Bob' }), 'Bob');
  assert.equal(authorOf(null), null);
  const session = { role: 'participant', user: 3, askedName: 'Guest', users: new Map([[3, { id: 3, name: 'Ana (2)', account: 'Ana' }]]) };
  assert.deepEqual(localUser(session), { role: 'participant', author: 'Ana' });
  assert.deepEqual(localUser({ ...session, users: new Map() }), { role: 'participant', author: 'Guest' });
  assert.equal(describeRule(rule), 'designers and above, and Ana');
  assert.equal(describeRule({ role: 'participant' }), 'participants and above');
  assert.equal(describeRule({ users: ['Ana', 'Bob'] }), 'Ana, Bob (and admins)');
  assert.equal(describeRule({}), 'admins only');
  assert.equal(describeRule({ role: 'admin' }), 'admins only');
  assert.equal(describeRule({ role: 'viewer' }), 'everyone');
});

test('protection: the verdict words a refusal as the server does, naming the profile\'s object', () => {
  const profiles = new Map([['Desk1', { move: { role: 'designer', users: ['Dana'] } }]]);
  const bob = { role: 'participant', author: 'Bob' };
  assert.deepEqual(profileVerdict(profiles, parentOf, 'DeskLamp', 'move', bob), {
    allowed: false,
    rule: { role: 'designer', users: ['Dana'] },
    from: 'Desk1',
    text: 'designers and above, and Dana',
    reason: "'DeskLamp' is protected: only designers and above, and Dana may move it (by the profile of 'Desk1')",
  });
  assert.equal(profileVerdict(profiles, parentOf, 'Desk1', 'move', bob).reason, "'Desk1' is protected: only designers and above, and Dana may move it");
  assert.equal(profileVerdict(profiles, parentOf, 'DeskLamp', 'move', { role: 'participant', author: 'Dana' }).allowed, true);
  assert.deepEqual(profileVerdict(profiles, parentOf, 'Chair', 'move', bob), { allowed: true, rule: null, from: null, text: null, reason: null });
});

test('protection rows: per action the rule, own or inherited, and a lock where the role or the profile says no', () => {
  const profiles = new Map([
    ['Desk1', { move: { role: 'designer' }, remove: { users: ['Bob'] } }],
    ['DeskLamp', { modify: { role: 'participant' } }],
  ]);
  const bob = { role: 'participant', author: 'Bob' };
  const rows = protectionRows(profiles, parentOf, 'DeskLamp', bob, 'luminaire');
  assert.deepEqual(rows.map((r) => [r.action, r.text, r.source, r.from, r.allowed, r.why]), [
    ['move', 'designers and above', 'inherited', 'Desk1', false, 'profile'],
    ['modify', 'participants and above', 'own', 'DeskLamp', true, null],
    // Named, but a participant cannot remove anything: a profile never grants more.
    ['remove', 'Bob (and admins)', 'inherited', 'Desk1', false, 'role'],
  ]);
  const dana = protectionRows(profiles, parentOf, 'DeskLamp', { role: 'designer', author: 'Dana' }, 'luminaire');
  assert.deepEqual(dana.map((r) => r.allowed), [true, true, false]);
  const zoe = protectionRows(profiles, parentOf, 'DeskLamp', { role: 'admin', author: 'Zoe' }, 'luminaire');
  assert.deepEqual(zoe.map((r) => r.allowed), [true, true, true]);
  const chair = protectionRows(profiles, parentOf, 'Chair', bob, 'furniture');
  assert.deepEqual(chair.map((r) => [r.action, r.text, r.source, r.allowed]), [
    ['move', 'no profile', 'none', true],
    ['modify', 'no profile', 'none', false],
    ['remove', 'no profile', 'none', false],
  ]);
  // An action the server adds (`see`) shows when some profile sets it.
  const seen = protectionRows(new Map([['Room', { see: { role: 'designer' } }]]), parentOf, 'Chair', bob, 'furniture');
  assert.deepEqual(seen.map((r) => [r.action, r.source, r.allowed]), [
    ['move', 'none', true],
    ['modify', 'none', false],
    ['remove', 'none', false],
    ['see', 'inherited', false],
  ]);
  assert.equal(roleAllows('viewer', 'move', 'furniture'), false);
  assert.equal(roleAllows('participant', 'move', 'structure'), false);
  assert.equal(roleAllows('designer', 'move', 'structure'), true);
  assert.equal(roleAllows('participant', 'modify', 'luminaire'), true);
  assert.equal(roleAllows('participant', 'modify', 'furniture'), false);
  assert.equal(roleAllows('viewer', 'see', 'furniture'), true);
});

test('protection editor: fields from the own profile, and the profile the fields make (null clears)', () => {
  assert.deepEqual(editorFields(null), {
    move: { choice: 'inherit', users: '' },
    modify: { choice: 'inherit', users: '' },
    remove: { choice: 'inherit', users: '' },
    see: { choice: 'inherit', users: '' },
  });
  assert.deepEqual(editorFields({ move: { role: 'designer', users: ['Ana', 'Bob'] }, remove: {}, modify: { role: 'admin' } }), {
    move: { choice: 'designer', users: 'Ana, Bob' },
    modify: { choice: 'admins', users: '' },
    remove: { choice: 'admins', users: '' },
    see: { choice: 'inherit', users: '' },
  });
  assert.deepEqual(parseUsers(' Ana, Bob  Carl,,Ana '), ['Ana', 'Bob', 'Carl']);
  assert.deepEqual(parseUsers(''), []);
  const fields = {
    move: { choice: 'designer', users: 'Dana' },
    modify: { choice: 'inherit', users: 'ignored' },
    remove: { choice: 'admins', users: '' },
  };
  assert.deepEqual(profileFromFields(fields), { move: { role: 'designer', users: ['Dana'] }, remove: {} });
  assert.deepEqual(profileFromFields({ move: { choice: 'admins', users: 'Ana' } }), { move: { users: ['Ana'] } });
  assert.equal(profileFromFields({ move: { choice: 'inherit', users: '' } }), null);
  // Rules of actions the editor does not know (a newer server's) are kept; those it sets are its fields'.
  assert.deepEqual(profileFromFields({ move: { choice: 'inherit', users: '' } }, { lend: { role: 'designer' }, move: { role: 'viewer' } }), { lend: { role: 'designer' } });
  // Round trip.
  const profile = { move: { role: 'participant', users: ['Ana'] }, modify: {} };
  assert.deepEqual(profileFromFields(editorFields(profile)), profile);
});

test('protection editor: the see rule, a role and named users like the others', () => {
  // Kept to Olga (and admins): no role, her name.
  assert.deepEqual(editorFields({ see: { users: ['Olga'] } }).see, { choice: 'admins', users: 'Olga' });
  assert.deepEqual(editorFields({ see: { role: 'designer', users: ['Ana'] } }).see, { choice: 'designer', users: 'Ana' });
  assert.deepEqual(editorFields({ see: { role: 'viewer' } }).see, { choice: 'viewer', users: '' });
  const blank = editorFields(null);
  assert.deepEqual(profileFromFields({ ...blank, see: { choice: 'admins', users: 'Olga' } }), { see: { users: ['Olga'] } });
  assert.deepEqual(profileFromFields({ ...blank, see: { choice: 'designer', users: 'Ana, Bob' } }), { see: { role: 'designer', users: ['Ana', 'Bob'] } });
  assert.deepEqual(profileFromFields({ ...blank, see: { choice: 'admins', users: '' } }), { see: {} }, 'admins only');
  // With the other rules; set to inherit, the see rule goes (the rest stays, or the profile clears).
  const both = { move: { role: 'designer' }, see: { users: ['Olga'] } };
  const fields = editorFields(both);
  assert.deepEqual(profileFromFields(fields, both), both);
  assert.deepEqual(profileFromFields({ ...fields, see: { choice: 'inherit', users: 'Olga' } }, both), { move: { role: 'designer' } });
  assert.equal(profileFromFields({ ...blank, see: { choice: 'inherit', users: '' } }, { see: { users: ['Olga'] } }), null);
  // The panel shows it, kept to whom it names (one left out never has the object).
  const rows = protectionRows(new Map([['DeskLamp', { see: { users: ['Olga'] } }]]), parentOf, 'LampShade', { role: 'admin', author: 'Olga' }, 'furniture');
  assert.deepEqual(rows.find((r) => r.action === 'see'), { action: 'see', text: 'Olga (and admins)', source: 'inherited', from: 'DeskLamp', allowed: true, why: null, reason: null });
});

test('session keeps the snapshot\'s profiles and follows protected events', () => {
  const s = new Session('ws://x/ws', 'Ana', null);
  s.applyWelcome({ type: 'welcome', v: 1, user: 1, role: 'admin', epoch: 'e', snapshot: { revision: 5, scene_revision: 1, vrml: '', objects: [], users: [], leases: [], textures: {}, chat: [], profiles: { Piano: { move: { users: ['Ana'] } } } } });
  assert.deepEqual([...s.profiles], [['Piano', { move: { users: ['Ana'] } }]]);
  s.applyEvent({ revision: 6, at: 0, body: { type: 'protected', object: 'Desk1', profile: { remove: {} } } });
  s.applyEvent({ revision: 7, at: 0, body: { type: 'protected', object: 'Piano', profile: null } });
  assert.deepEqual([...s.profiles], [['Desk1', { remove: {} }]]);
  // A snapshot without profiles (an older server): none.
  s.applyWelcome({ type: 'welcome', v: 1, user: 1, role: 'admin', epoch: 'f', snapshot: { revision: 1, scene_revision: 0, vrml: '', objects: [], users: [], leases: [], textures: {}, chat: [] } });
  assert.equal(s.profiles.size, 0);
});

test('session under see rules: a hidden event moves the revision only; an object hidden by protect goes with its leases, and comes back', () => {
  const s = new Session('ws://x/ws', 'Ana', null);
  const objects = [
    { name: 'Room', parent: null, class: 'structure' },
    { name: 'DeskLamp', parent: 'Room', class: 'luminaire' },
    { name: 'LampShade', parent: 'DeskLamp', class: 'luminaire' },
    { name: 'Chair', parent: 'Room', class: 'furniture' },
  ];
  const leases = [
    { object: 'LampShade', holder: 2, holder_name: 'Bob', expires: 10000, since: 0 },
    { object: 'DeskLamp', holder: 1, holder_name: 'Ana', expires: 10000, since: 0 },
    { object: 'Chair', holder: 2, holder_name: 'Bob', expires: 10000, since: 0 },
  ];
  s.applyWelcome({ type: 'welcome', v: 1, user: 1, role: 'participant', epoch: 'e', snapshot: { revision: 10, scene_revision: 2, vrml: '', objects, users: [], leases, textures: {}, chat: [], profiles: {} } });
  const seen = [];
  s.on('hidden', (b, event) => seen.push(event.revision));
  s.applyEvent({ revision: 11, at: 5, body: { type: 'hidden' } });
  assert.equal(s.revision, 11);
  assert.equal(s.gaps, 0);
  assert.equal(s.hiddenEvents, 1);
  assert.deepEqual(seen, [11]);
  assert.equal(s.objects.size, 4);
  assert.equal(s.leases.size, 3);
  // Olga keeps the lamp to herself: the lamp and its shade go, with their leases (their ends come as hidden).
  s.applyEvent({ revision: 12, at: 6, body: { type: 'applied', by: 0, verb: 'protect', scene_revision: 2, batch: [{ Remove: { object: 'DeskLamp' } }], changes: { changed: [], added: [], removed: ['DeskLamp', 'LampShade'], materials: [] } } });
  assert.deepEqual([...s.objects.keys()], ['Room', 'Chair']);
  assert.deepEqual([...s.leases.keys()], ['Chair']);
  assert.equal(s.blockingLease('DeskLamp'), null);
  s.applyEvent({ revision: 13, at: 7, body: { type: 'hidden' } });
  // An applied with nothing left to show (a move of the hidden lamp).
  s.applyEvent({ revision: 14, at: 8, body: { type: 'applied', by: 3, verb: 'move', scene_revision: 3, batch: [], changes: { changed: [], added: [], removed: [], materials: [] } } });
  assert.equal(s.sceneRevision, 3);
  assert.equal(s.hiddenEvents, 2);
  // Shown again: added under its parent, with the class it had.
  const subtree = { root: 0, objects: [{ name: '', parent: null, children: [1] }, { name: 'DeskLamp', parent: 0, children: [2], transform: null }, { name: 'LampShade', parent: 1, children: [], transform: null }], materials: [] };
  s.applyEvent({ revision: 15, at: 9, body: { type: 'applied', by: 0, verb: 'protect', scene_revision: 3, batch: [{ AddSubtree: { parent: 'Room', subtree } }], changes: { changed: [], added: ['DeskLamp', 'LampShade'], removed: [], materials: [] } } });
  assert.deepEqual(s.objects.get('LampShade'), { name: 'LampShade', parent: 'DeskLamp', class: 'luminaire' });
  assert.equal(s.objects.get('DeskLamp').class, 'luminaire');
  assert.equal(s.revision, 15);
  assert.equal(s.gaps, 0);
});

test('a drag whose object went ends without orders, not even release', async () => {
  const session = fakeSession();
  const toasts = [];
  const mover = new Mover(session, (name) => ({ name }), (t) => toasts.push(t));
  await mover.begin('Lamp');
  mover.lastSent = performance.now(); // a move just went: the next one waits
  mover.update('Lamp');
  assert.ok(mover.timer, 'a move is due');
  assert.equal(mover.abandon(), 'Lamp');
  assert.equal(mover.active, null);
  assert.equal(mover.timer, null);
  mover.update('Lamp');
  await mover.end('Lamp');
  await new Promise((r) => setTimeout(r, 150));
  assert.deepEqual(session.orders, [{ type: 'acquire', object: 'Lamp' }]);
  // A refusal of a move already under way is not toasted again and again.
  mover.fail(new Error('unknown-object'));
  assert.deepEqual(toasts, []);
  assert.equal(mover.abandon(), null, 'nothing under way');
  // The next drag starts afresh.
  await mover.begin('Lamp');
  assert.equal(mover.failed, false);
});

test('the lux legend shows in the lux mode only, and hides again when leaving it', () => {
  assert.equal(legendShown(1), true);
  assert.equal(legendShown('1'), true);
  assert.equal(legendShown(0), false);
  assert.equal(legendShown('0'), false);
  assert.equal(legendShown(undefined), false);
});

test('a newcomer starts beside, not inside, the others', () => {
  const far = (p, others) => others.every((o) => Math.hypot(...p.map((v, i) => v - o.position[i])) >= 1);
  // Nobody near: the start stays.
  assert.deepEqual(clearStart([0, 1.6, 0], [{ position: [5, 1.6, 0], orientation: [0, 0, 0, 1] }]), [0, 1.6, 0]);
  assert.deepEqual(clearStart([0, 1.6, 0], []), [0, 1.6, 0]);
  // At the same pose as someone looking down −Z: 1.2 m along their right (+X), same height.
  const p = clearStart([0, 1.6, 0], [{ position: [0, 1.6, 0], orientation: [0, 0, 0, 1] }]);
  assert.ok(Math.abs(p[0] - 1.2) < 1e-9 && p[1] === 1.6 && Math.abs(p[2]) < 1e-9, `got ${p}`);
  // Someone turned 90° left (looking down −X): their right is −Z.
  const s = Math.SQRT1_2;
  const q = clearStart([1, 1.6, 1], [{ position: [1, 1.6, 1.2], orientation: [0, s, 0, s] }]);
  assert.ok(Math.abs(q[0] - 1) < 1e-9 && Math.abs(q[2] - (1 - 1.2)) < 1e-9, `got ${q}`);
  // Two in a row along the right: stepped until clear of both.
  const row = [
    { position: [0, 1.6, 0], orientation: [0, 0, 0, 1] },
    { position: [1.2, 1.6, 0], orientation: [0, 0, 0, 1] },
  ];
  const r = clearStart([0, 1.6, 0], row);
  assert.ok(far(r, row), `got ${r}`);
  assert.ok(Math.abs(r[0] - 2.4) < 1e-9, `got ${r}`);
  // A pose looking straight down (right still horizontal) and one without an orientation.
  const down = clearStart([0, 1.6, 0], [{ position: [0, 1.6, 0], orientation: [-s, 0, 0, s] }]);
  assert.ok(far(down, [{ position: [0, 1.6, 0] }]), `got ${down}`);
  const bare = clearStart([0, 1.6, 0], [{ position: [0.2, 1.6, 0] }]);
  assert.ok(far(bare, [{ position: [0.2, 1.6, 0] }]), `got ${bare}`);
  // Poses without a position are ignored; the input is not changed.
  const start = [0, 1.6, 0];
  assert.deepEqual(clearStart(start, [null, { orientation: [0, 0, 0, 1] }]), [0, 1.6, 0]);
  clearStart(start, row);
  assert.deepEqual(start, [0, 1.6, 0]);
});

test('a scene without a Viewpoint is framed from inside its room, across its longest extent', () => {
  // A room 8 m along X, 5 m along Z, 3 m high: eye height 1.6 m, near the −X end, looking to +X.
  const a = frameBounds([0, 0, 0], [8, 3, 5]);
  assert.deepEqual(a.position.map((v) => +v.toFixed(6)), [0.8, 1.6, 2.5]);
  assert.equal(a.target[0], 7.2);
  assert.equal(a.target[2], 2.5);
  assert.ok(a.target[1] < a.position[1] && a.target[1] > 1, `target ${a.target}`);
  // Inside the bounds.
  for (const p of [a.position, a.target]) for (let i = 0; i < 3; i++) assert.ok(p[i] > [0, 0, 0][i] && p[i] < [8, 3, 5][i]);
  // Longest along Z, the floor not at 0: across Z, 1.6 m above the floor.
  const b = frameBounds([-2, 1, -10], [2, 4, 10]);
  assert.equal(b.position[0], 0);
  assert.ok(Math.abs(b.position[1] - 2.6) < 1e-9);
  assert.ok(Math.abs(b.position[2] - -8) < 1e-9 && Math.abs(b.target[2] - 8) < 1e-9, `got ${JSON.stringify(b)}`);
  // A low room: eye at 60 % of its height.
  const c = frameBounds([0, 0, 0], [6, 2, 4]);
  assert.ok(Math.abs(c.position[1] - 1.2) < 1e-9);
  // A small object: seen from outside, looking at its centre.
  const d = frameBounds([0, 0, 0], [1, 0.5, 1]);
  assert.deepEqual(d.target, [0.5, 0.25, 0.5]);
  assert.ok(d.position[0] > 1 && d.position[1] > 0.5 && d.position[2] > 1, `got ${d.position}`);
});

test("the gizmo shrinks near the viewport's edges so that its handles stay on screen", () => {
  const reach = ((0.6 * 1.9) / 8) * 700; // pixels per unit of size, 700 px high
  // In the middle: the full size.
  assert.equal(gizmoSize([512, 350], 1024, 700), GIZMO_SIZE);
  // Near the right edge: handles reaching just to it.
  const s = gizmoSize([1024 - 40, 350], 1024, 700);
  assert.ok(s < GIZMO_SIZE && s >= GIZMO_MIN_SIZE, `size ${s}`);
  assert.ok(Math.abs(s * reach - 40) < 1e-9 || s === GIZMO_MIN_SIZE, `size ${s}`);
  const t = gizmoSize([60, 350], 1024, 700);
  assert.ok(Math.abs(t * reach - 60) < 1e-9, `size ${t}`);
  // Nearer the top edge than any other: the top decides.
  assert.ok(Math.abs(gizmoSize([512, 50], 1024, 700) * reach - 50) < 1e-9);
  // Smaller as it nears the edge, never below the minimum.
  assert.ok(gizmoSize([1024 - 20, 350], 1024, 700) <= s);
  assert.equal(gizmoSize([1024 - 1, 350], 1024, 700), GIZMO_MIN_SIZE);
  // On, beyond the edge, or behind the camera: the minimum.
  for (const p of [[1024, 350], [1100, 350], [-5, 10], [512, 800]]) assert.equal(gizmoSize(p, 1024, 700), GIZMO_MIN_SIZE);
  assert.equal(gizmoSize([512, 350], 1024, 700, false), GIZMO_MIN_SIZE);
  assert.equal(gizmoSize(null, 1024, 700), GIZMO_MIN_SIZE);
  assert.equal(gizmoSize([512, 350], 0, 0), GIZMO_MIN_SIZE);
});

// --- the Constructeur ----------------------------------------------------------------------

const LIBRARY = [
  { id: 'floor-lamp', name: 'LED uplighter floor lamp, 3500 lm', mass_kg: 6, power_w: 30, flux_lm: 3500, documentation: 'docs/component/floor-lamp/' },
  { id: 'desk-lamp', name: 'LED desk lamp 500 lm', mass_kg: 1.8, power_w: 6, flux_lm: 500, documentation: 'docs/component/desk-lamp/' },
  { id: 'desk-1600', name: 'Office desk 1600 × 800', mass_kg: 32, power_w: 0, documentation: 'docs/component/desk-1600/' },
  { id: 'pendant', name: 'Pendant', mass_kg: 2.8, power_w: 22, photometry: 'docs/component/pendant/p.ies', documentation: 'https://elsewhere.example/' },
  { name: 'no id' },
  null,
];

test('the library panel lists the components matching every word of the search, with their figures', () => {
  assert.deepEqual(
    libraryRows(LIBRARY, '', '/').map((r) => r.id),
    ['floor-lamp', 'desk-lamp', 'desk-1600', 'pendant'],
  );
  const lamps = libraryRows(LIBRARY, 'LAMP', '/p/office/');
  assert.deepEqual(lamps.map((r) => r.id), ['floor-lamp', 'desk-lamp']);
  assert.deepEqual(lamps[0], { id: 'floor-lamp', name: 'LED uplighter floor lamp, 3500 lm', mass: '6 kg', power: '30 W', flux: '3500 lm', docs: '/p/office/docs/component/floor-lamp/' });
  // By name words, in any order; by part of the id.
  assert.deepEqual(libraryRows(LIBRARY, 'lm uplighter', '/').map((r) => r.id), ['floor-lamp']);
  assert.deepEqual(libraryRows(LIBRARY, '1600', '/').map((r) => r.id), ['desk-1600']);
  assert.deepEqual(libraryRows(LIBRARY, 'sofa', '/'), []);
  const desk = libraryRows(LIBRARY, 'desk-1600', '/')[0];
  assert.equal(desk.flux, '–');
  const pendant = libraryRows(LIBRARY, 'pendant', '/')[0];
  assert.equal(pendant.flux, 'photometry');
  assert.equal(pendant.docs, null, 'an absolute documentation URL is not framed');
  assert.equal(quantity(1.8, 'kg'), '1.8 kg');
  assert.equal(quantity(2.345, 'kg'), '2.35 kg');
  assert.equal(quantity(null, 'W'), '–');
  assert.equal(quantity(NaN, 'W'), '–');
  assert.deepEqual(libraryRows({ components: [] }, '', '/'), []);
});

test('designers and admins may place components; the others are told why not', () => {
  assert.equal(canAssemble('designer'), true);
  assert.equal(canAssemble('admin'), true);
  assert.equal(canAssemble('participant'), false);
  assert.equal(canAssemble('viewer'), false);
  assert.equal(canAssemble(null), false);
  assert.equal(placeRefusal('designer'), null);
  assert.match(placeRefusal('viewer'), /viewer/);
  assert.match(placeRefusal('participant'), /designers; your role is participant/);
});

test("an instance's documentation is its component's page, found on it or on its only child", () => {
  const objects = new Map(
    [
      { name: 'world', parent: null },
      { name: 'floor-lamp', parent: 'world' },
      { name: 'FloorLamp', parent: 'floor-lamp', component: 'floor-lamp' },
      { name: 'FloorLamp/LOD1', parent: 'FloorLamp' },
      { name: 'Desk1', parent: 'world' },
      { name: 'Desk1/Top', parent: 'Desk1' },
      { name: 'Desk1/Legs', parent: 'Desk1' },
    ].map((o) => [o.name, o]),
  );
  assert.equal(componentOf(objects, 'floor-lamp'), 'floor-lamp');
  assert.equal(componentOf(objects, 'FloorLamp'), 'floor-lamp');
  assert.equal(componentOf(objects, 'FloorLamp/LOD1'), null);
  assert.equal(componentOf(objects, 'Desk1'), null, 'two children, neither an instance');
  // A desk's group with a lamp's group put in it: still the desk.
  objects.set('desk-1600', { name: 'desk-1600', parent: 'world' });
  objects.set('Desk1600', { name: 'Desk1600', parent: 'desk-1600', component: 'desk-1600' });
  objects.set('desk-lamp', { name: 'desk-lamp', parent: 'desk-1600' });
  objects.set('DeskLamp', { name: 'DeskLamp', parent: 'desk-lamp', component: 'desk-lamp' });
  assert.equal(componentOf(objects, 'desk-1600'), 'desk-1600');
  assert.equal(componentOf(objects, 'desk-lamp'), 'desk-lamp');
  assert.equal(componentOf(objects, 'nothing'), null);
  assert.equal(objectDocs('/p/office/', 'floor-lamp', 'floor-lamp'), '/p/office/docs/component/floor-lamp/');
  assert.equal(objectDocs('/', 'Desk1', null), '/docs/Desk1');
});

test('a component stands on a surface facing up (within 45°), not on walls or ceilings', () => {
  assert.equal(isStandable([0, 1, 0]), true);
  const tilt = (deg) => [Math.sin((deg * Math.PI) / 180), Math.cos((deg * Math.PI) / 180), 0];
  assert.equal(isStandable(tilt(30)), true);
  assert.equal(isStandable(tilt(44)), true);
  assert.equal(isStandable(tilt(46)), false);
  assert.equal(isStandable([1, 0, 0]), false, 'a wall');
  assert.equal(isStandable([0, -1, 0]), false, 'a ceiling');
  assert.equal(isStandable([0, NaN, 0]), false);
  assert.equal(isStandable(null), false);
  // A ceiling luminaire (an anchor named `ceiling`) hangs from a surface facing down.
  const panel = { id: 'ceiling-panel-600', anchors: [{ name: 'ceiling' }, { name: 'socket' }] };
  assert.equal(mountOf(panel), 'ceiling');
  assert.equal(mountOf({ id: 'floor-lamp', anchors: [{ name: 'base' }] }), 'floor');
  assert.equal(mountOf(null), 'floor');
  assert.equal(surfaceFits([0, -1, 0], 'ceiling'), true);
  assert.equal(surfaceFits([0, 1, 0], 'ceiling'), false);
  assert.equal(surfaceFits(tilt(180 - 30), 'ceiling'), true);
  assert.equal(surfaceFits(tilt(90), 'ceiling'), false);
  assert.equal(surfaceFits([0, 1, 0], 'floor'), true);
  assert.equal(surfaceFits([0, -1, 0], 'floor'), false);
});

test("rotations snap to 15°, and a placement takes the camera's yaw", () => {
  assert.equal(snapDegrees(7.4), 0);
  assert.equal(snapDegrees(7.6), 15);
  assert.equal(snapDegrees(-7.6), -15);
  assert.equal(snapDegrees(172), 165);
  assert.equal(snapDegrees(-173), 180);
  assert.equal(snapDegrees(361), 0);
  assert.equal(snapDegrees(-359), 0);
  assert.equal(snapDegrees(44, 45), 45);
  assert.ok(Object.is(snapDegrees(-3), 0), 'no −0');
  assert.equal(cameraYaw([0, 0, -1]), 0);
  assert.ok(Object.is(cameraYaw([0, -0.5, -1]), 0));
  assert.ok(Math.abs(cameraYaw([-1, 0, 0]) - 90) < 1e-9);
  assert.ok(Math.abs(cameraYaw([1, -1, 0]) + 90) < 1e-9);
  assert.ok(Math.abs(Math.abs(cameraYaw([0, 0, 1])) - 180) < 1e-9);
  assert.equal(cameraYaw([0, -1, 0]), 0, 'looking straight down');
  assert.equal(yawOf([0, 1, 0, 0]), 180, 'half a turn is 180, not −180');
  assert.equal(yawOf([0, 0, 0, 1]), 0);
  // The yaw of a node turned by R_Y(θ) is θ, and the camera looking along R_Y(θ)·(−Z) has yaw θ.
  for (const deg of [0, 15, 90, -45, 135]) {
    const q = new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(0, 1, 0), (deg * Math.PI) / 180);
    assert.ok(Math.abs(yawOf(q.toArray()) - deg) < 1e-9, `yaw of ${deg}°`);
    const f = new THREE.Vector3(0, 0, -1).applyQuaternion(q);
    assert.ok(Math.abs(cameraYaw(f.toArray()) - deg) < 1e-9, `camera yaw ${deg}°`);
  }
});

test('the parent of a placement: the furniture holding the surface, or the root for a room', () => {
  const classes = { world: 'luminaire', Room: 'structure', Floor: 'structure', Desk1: 'furniture', 'Desk1/Top': 'furniture', 'Desk1/Top/Shape1': 'furniture', Rug: 'furniture' };
  const shapes = new Set(['Floor', 'Desk1/Top/Shape1', 'Rug']);
  const parent = (ancestry) => placementParent(ancestry, (n) => classes[n], (n) => shapes.has(n));
  assert.equal(parent(['Floor', 'Room', 'world']), 'world', 'a floor of the room: the root');
  assert.equal(parent(['Desk1/Top/Shape1', 'Desk1/Top', 'Desk1', 'world']), 'Desk1', 'a desk top: the desk');
  assert.equal(parent(['Rug', 'world']), 'world', 'a shape right under the root cannot hold anything');
  assert.equal(parent(['world']), 'world');
  assert.equal(parent([]), null);
});

function composeLocal(tr) {
  return new THREE.Matrix4().compose(new THREE.Vector3().fromArray(tr.translation), new THREE.Quaternion().fromArray(tr.rotation), new THREE.Vector3().fromArray(tr.scale));
}

test("a placement's transform is in the parent's frame: parentWorld⁻¹ · world", () => {
  const identity = new THREE.Matrix4().toArray();
  const onFloor = placementTransform([1, 0, 3], 0, identity);
  assert.deepEqual(onFloor, { translation: [1, 0, 3], rotation: [0, 0, 0, 1], scale: [1, 1, 1], scale_orientation: [0, 0, 0, 1], center: [0, 0, 0] });
  // Under a desk at (2.2, 0, 1.6) turned 180°: the world point comes back through the desk.
  const desk = new THREE.Matrix4().compose(new THREE.Vector3(2.2, 0, 1.6), new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(0, 1, 0), Math.PI), new THREE.Vector3(1, 1, 1));
  const at = [2.5, 0.75, 1.4];
  const tr = placementTransform(at, 30, desk.toArray());
  assert.ok(Math.abs(tr.translation[0] - -0.3) < 1e-9 && Math.abs(tr.translation[1] - 0.75) < 1e-9 && Math.abs(tr.translation[2] - 0.2) < 1e-9, JSON.stringify(tr.translation));
  const world = desk.clone().multiply(composeLocal(tr));
  const p = new THREE.Vector3().setFromMatrixPosition(world);
  assert.ok(p.distanceTo(new THREE.Vector3(...at)) < 1e-9);
  const q = new THREE.Quaternion().setFromRotationMatrix(world);
  assert.ok(Math.abs(yawOf(q.toArray()) - 30) < 1e-6, `world yaw ${yawOf(q.toArray())}`);
  for (const v of [...tr.translation, ...tr.rotation]) assert.ok(Number.isFinite(v));
  assert.ok(Math.abs(Math.hypot(...tr.rotation) - 1) < 1e-12);
});

test('a move by a world offset or to a world point, and a turn about world +Y, in the parent frame', () => {
  const parent = new THREE.Matrix4().compose(new THREE.Vector3(1, 0, 0), new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(0, 1, 0), Math.PI / 2), new THREE.Vector3(1, 1, 1));
  const current = { translation: [0.5, 0, 0], rotation: [0, 0, 0, 1], scale: [1, 1, 1], scale_orientation: [0, 0, 0, 1], center: [0.1, 0, 0] };
  // The pivot (translation + centre = local (0.6, 0, 0)) is at world (1, 0, −0.6).
  const pivot = new THREE.Vector3(0.6, 0, 0).applyMatrix4(parent);
  assert.ok(pivot.distanceTo(new THREE.Vector3(1, 0, -0.6)) < 1e-12);
  const moved = movedTransform(current, [pivot.x + 0.5, pivot.y, pivot.z], 0, parent.toArray());
  // World +X is the parent's +Z (turned 90° about Y): the translation moves along local Z.
  assert.ok(near(moved.translation, [0.5, 0, 0.5], 1e-9), JSON.stringify(moved.translation));
  assert.deepEqual(moved.rotation, [0, 0, 0, 1], 'no turn: the rotation stays');
  const turned = movedTransform(current, pivot.toArray(), 90, parent.toArray());
  assert.ok(near(turned.translation, [0.5, 0, 0], 1e-9), 'a turn about the pivot keeps it in place');
  const worldQ = new THREE.Quaternion().setFromRotationMatrix(parent).multiply(new THREE.Quaternion().fromArray(turned.rotation));
  assert.ok(Math.abs(yawOf(worldQ.toArray()) - 180) < 1e-6 || Math.abs(yawOf(worldQ.toArray()) + 180) < 1e-6, `world yaw ${yawOf(worldQ.toArray())}`);
});

function near(a, b, eps) {
  return a.length === b.length && a.every((v, i) => Math.abs(v - b[i]) <= eps);
}

test("a footprint cutting a wall's box is refused; one beside it is not", () => {
  const foot = footprintBox([1, 0, 3]);
  assert.deepEqual(foot, { min: [0.7, 0.01, 2.7], max: [1.3, 1, 3.3] });
  // Turned 90°, a 1.6 × 0.8 desk's footprint is 0.8 across X and 1.6 across Z.
  const turned = footprintBox([2, 0.75, 2], [1.6, 0.8], 90, 0.5);
  assert.ok(near(turned.min, [1.6, 0.76, 1.2], 1e-9) && near(turned.max, [2.4, 1.25, 2.8], 1e-9), JSON.stringify(turned));
  assert.deepEqual(DEFAULT_FOOTPRINT, [0.6, 0.6]);
  const hung = footprintBox([1, 3, 3], [0.6, 0.6], 0, 0.5, true);
  assert.ok(near(hung.min, [0.7, 2.5, 2.7], 1e-9) && near(hung.max, [1.3, 2.99, 3.3], 1e-9), JSON.stringify(hung));
  const westWall = { min: [0, 0, 0], max: [0, 3, 5] };
  const floor = { min: [0, 0, 0], max: [6, 0, 5] };
  const doorLeaf = { min: [0.02, 0, 3.8], max: [0.06, 2.1, 4.7] };
  const deskTop = { min: [1.4, 0.72, 1.2], max: [3, 0.75, 2] };
  const leg = { min: [1.4, 0, 1.2], max: [1.45, 0.72, 1.25] };
  assert.equal(isWallBox(westWall), true);
  assert.equal(isWallBox(doorLeaf), true);
  assert.equal(isWallBox(floor), false);
  assert.equal(isWallBox(deskTop), false);
  assert.equal(isWallBox(leg), false, 'thin but low');
  const walls = [{ name: 'WestWall', box: westWall }, { name: 'DoorLeaf', box: doorLeaf }];
  assert.equal(wallInTheWay(footprintBox([0.2, 0, 2]), walls)?.name, 'WestWall');
  assert.equal(wallInTheWay(footprintBox([0.35, 0, 4]), walls)?.name, 'DoorLeaf');
  assert.equal(wallInTheWay(footprintBox([0.31, 0, 2]), walls), null, 'beside the wall');
  assert.equal(wallInTheWay(footprintBox([1, 0, 3]), walls), null);
  // Touching is not overlapping; the floor under a footprint is not in its way.
  assert.equal(boxesOverlap({ min: [0, 0, 0], max: [1, 1, 1] }, { min: [1, 0, 0], max: [2, 1, 1] }), false);
  assert.equal(boxesOverlap(footprintBox([1, 0, 3]), floor), false);
});

test("the object panel's typed values: world position and rotation about Y, read back strictly", () => {
  assert.deepEqual(fieldValues([1.5, 1e-9, -3.25], 29.96), { x: '1.500', y: '0.000', z: '-3.250', yaw: '30.0' });
  assert.deepEqual(fieldValues([-0.0001, 0, 0], -0.01), { x: '0.000', y: '0.000', z: '0.000', yaw: '0.0' });
  assert.deepEqual(readFields({ x: '1.5', y: ' 0 ', z: '-3,25', yaw: '90' }), { to: [1.5, 0, -3.25], yaw: 90 });
  assert.deepEqual(readFields({ x: '1e-1', y: '.5', z: '+2', yaw: '-45.5' }), { to: [0.1, 0.5, 2], yaw: -45.5 });
  assert.match(readFields({ x: 'abc', y: '0', z: '0', yaw: '0' }).error, /x is not a number: 'abc'/);
  assert.match(readFields({ x: '1', y: '', z: '0', yaw: '0' }).error, /y is not a number/);
  assert.match(readFields({ x: '1', y: '0', z: '1e999', yaw: '0' }).error, /z is not a number/);
  assert.match(readFields({ x: '1', y: '0', z: '0', yaw: '90°' }).error, /rotation is not a number/);
});

const CTX = {
  objects: ['world', 'Room', 'Floor', 'Desk1', 'Desk1/Top', 'Chair1', 'Chair2', 'Door', 'floor-lamp', 'DeskLamp'],
  components: ['floor-lamp', 'desk-lamp', 'desk-1600'],
  anchors: (name) => ({ 'floor-lamp': ['base', 'socket'], Desk1: ['base', 'top'] })[name] ?? null,
};

test('the command line: every verb parses to an order or a placement/move to resolve', () => {
  const ok = (line) => {
    const r = parseCommand(line, CTX);
    assert.equal(r.ok, true, `${line}: ${r.error}`);
    return r.command;
  };
  assert.deepEqual(ok('place desk-1600 on Floor at 2 0 1.5'), { action: 'place', component: 'desk-1600', on: 'Floor', x: 2, y: 0, z: 1.5 });
  assert.deepEqual(ok('  PLACE floor-lamp ON Desk1 AT 2.2 9 -1.6e0 '), { action: 'place', component: 'floor-lamp', on: 'Desk1', x: 2.2, y: 9, z: -1.6 });
  assert.deepEqual(ok('move Chair1 by 0.5 0 0'), { action: 'move-by', object: 'Chair1', delta: [0.5, 0, 0] });
  assert.deepEqual(ok('move Chair1 to 1 0 -2.5'), { action: 'move-to', object: 'Chair1', to: [1, 0, -2.5] });
  assert.deepEqual(ok('rotate Chair2 -90'), { action: 'rotate', object: 'Chair2', degrees: -90 });
  assert.deepEqual(ok('delete DeskLamp'), { order: { type: 'remove', object: 'DeskLamp' } });
  assert.deepEqual(ok('undo'), { order: { type: 'undo' } });
  assert.deepEqual(ok('redo'), { order: { type: 'redo' } });
  assert.deepEqual(ok('open Door 90'), { order: { type: 'set-joint', object: 'Door', value: 90 } });
  assert.deepEqual(ok('attach floor-lamp.base to Desk1.top'), { order: { type: 'attach', object: 'floor-lamp', to: 'Desk1', anchor: 'top', child_anchor: 'base' } });
  // Objects without known anchors (not instances) take any anchor: the server decides.
  assert.deepEqual(ok('attach DeskLamp.base to Desk1/Top.top'), { order: { type: 'attach', object: 'DeskLamp', to: 'Desk1/Top', anchor: 'top', child_anchor: 'base' } });
  assert.deepEqual(ok('detach floor-lamp'), { order: { type: 'detach', object: 'floor-lamp' } });
  assert.deepEqual(ok('set DeskLamp power 300'), { order: { type: 'set-component', object: 'DeskLamp', power_w: 300 } });
  assert.deepEqual(ok('set Desk1 MASS 31.5'), { order: { type: 'set-component', object: 'Desk1', mass_kg: 31.5 } });
  assert.deepEqual(ok('set floor-lamp flux 3500'), { order: { type: 'set-component', object: 'floor-lamp', flux_lm: 3500 } });
  assert.deepEqual(ok('duplicate Chair1'), { action: 'duplicate', object: 'Chair1', delta: [0.5, 0, 0] });
  assert.deepEqual(ok('duplicate Chair1 by 0 0 -1.2'), { action: 'duplicate', object: 'Chair1', delta: [0, 0, -1.2] });
  assert.deepEqual(ok('group Chair1 Chair2 as Chairs'), { order: { type: 'group', objects: ['Chair1', 'Chair2'], name: 'Chairs' } });
  assert.deepEqual(ok('ungroup Desk1'), { order: { type: 'ungroup', object: 'Desk1' } });
  assert.deepEqual(VERBS, ['place', 'move', 'rotate', 'delete', 'undo', 'redo', 'open', 'attach', 'detach', 'set', 'duplicate', 'group', 'ungroup']);
});

test('the command line: bad numbers, unknown names and wrong shapes are errors, not orders', () => {
  const err = (line) => {
    const r = parseCommand(line, CTX);
    assert.equal(r.ok, false, `${line} parsed: ${JSON.stringify(r.command)}`);
    return r.error;
  };
  assert.match(err(''), /type a command/);
  assert.match(err('fly Chair1'), /unknown command 'fly'/);
  assert.match(err('move Chair1 by 0.5 x 0'), /not a number: 'x'/);
  assert.match(err('move Chair1 by 0.5 0'), /usage: move NAME by DX DY DZ/);
  assert.match(err('move Chair1 towards 1 2 3'), /usage: move/);
  assert.match(err('move Chair9 by 1 0 0'), /no object 'Chair9'/);
  assert.match(err('move Chair1 to 1 0 1e999'), /not a number: '1e999'/);
  assert.match(err('move Chair1 to 1 0 0x10'), /not a number/);
  assert.match(err('move Chair1 to 1 0 NaN'), /not a number/);
  assert.match(err('move Chair1 to 1 0 Infinity'), /not a number/);
  assert.match(err('rotate Chair1 ninety'), /not a number: 'ninety'/);
  assert.match(err('rotate Chair1'), /usage: rotate NAME DEG/);
  assert.match(err('place sofa on Floor at 1 0 1'), /no component 'sofa'/);
  assert.match(err('place floor-lamp on Lawn at 1 0 1'), /no object 'Lawn'/);
  assert.match(err('place floor-lamp at Floor on 1 0 1'), /usage: place ID on OBJECT at X Y Z/);
  assert.match(err('place floor-lamp on Floor at 1 0'), /usage: place/);
  assert.match(err('delete'), /usage: delete NAME/);
  assert.match(err('delete Ghost'), /no object 'Ghost'/);
  assert.match(err('undo twice'), /usage: undo/);
  assert.match(err('open Door wide'), /not a number: 'wide'/);
  assert.match(err('open Gate 90'), /no object 'Gate'/);
  assert.match(err('set DeskLamp power -5'), /not a non-negative number: '-5' \(W\)/);
  assert.match(err('set DeskLamp colour 5'), /'colour' is not a figure/);
  assert.match(err('set DeskLamp power'), /usage: set NAME power\|mass\|flux VALUE/);
  assert.match(err('set Lampe power 5'), /no object 'Lampe'/);
  assert.match(err('duplicate Chair1 by 1 0'), /usage: duplicate NAME \[by DX DY DZ\]/);
  assert.match(err('duplicate Chair9'), /no object 'Chair9'/);
  assert.match(err('group Chair1 Chair2'), /usage: group NAME\.\.\. as NEW/);
  assert.match(err('group as Chairs'), /usage: group/);
  assert.match(err('group Chair1 Sofa as Chairs'), /no object 'Sofa'/);
  assert.match(err('group Chair1 Chair2 as Door'), /'Door' exists already/);
  assert.match(err('ungroup'), /usage: ungroup NAME/);
  assert.match(err('attach floor-lamp to Desk1.top'), /CHILD.ANCHOR must be OBJECT.ANCHOR/);
  assert.match(err('attach floor-lamp.base to Desk1.'), /PARENT.ANCHOR must be OBJECT.ANCHOR/);
  assert.match(err('attach floor-lamp.foot to Desk1.top'), /floor-lamp has no anchor 'foot' \(anchors: base, socket\)/);
  assert.match(err('attach floor-lamp.base to Desk1.side'), /Desk1 has no anchor 'side'/);
  assert.match(err('attach Ghost.base to Desk1.top'), /no object 'Ghost'/);
  assert.match(err('attach floor-lamp.base onto Desk1.top'), /usage: attach/);
  assert.match(err('attach floor-lamp.base to floor-lamp.socket'), /cannot be attached to itself/);
  assert.equal(parseNumber('-1.5e-3'), -0.0015);
  assert.equal(parseNumber('1.'), 1);
  assert.equal(parseNumber(''), null);
  assert.equal(parseNumber('1_000'), null);
});

test('the command line completes verbs, component ids, object names, keywords and anchors', () => {
  const c = (line) => completeCommand(line, CTX);
  assert.deepEqual(c('pl'), { line: 'place ', options: ['place'] });
  assert.deepEqual(c('re'), { line: 'redo ', options: ['redo'] });
  assert.deepEqual(c('r').options, ['redo', 'rotate']);
  assert.equal(c('r').line, 'r', 'ambiguous: the common prefix only');
  assert.deepEqual(c('place d'), { line: 'place desk-', options: ['desk-1600', 'desk-lamp'] });
  assert.deepEqual(c('place floor'), { line: 'place floor-lamp ', options: ['floor-lamp'] });
  assert.deepEqual(c('place floor-lamp o'), { line: 'place floor-lamp on ', options: ['on'] });
  assert.deepEqual(c('place floor-lamp on Fl'), { line: 'place floor-lamp on Floor ', options: ['Floor'] });
  assert.deepEqual(c('place floor-lamp on Floor '), { line: 'place floor-lamp on Floor at ', options: ['at'] });
  assert.deepEqual(c('move Ch'), { line: 'move Chair', options: ['Chair1', 'Chair2'] });
  assert.deepEqual(c('move Chair1 '), { line: 'move Chair1 ', options: ['by', 'to'] });
  assert.deepEqual(c('move Chair1 b'), { line: 'move Chair1 by ', options: ['by'] });
  assert.deepEqual(c('move Chair1 by 0.'), { line: 'move Chair1 by 0.', options: [] }, 'numbers are not completed');
  assert.deepEqual(c('delete Desk'), { line: 'delete Desk', options: ['Desk1', 'Desk1/Top', 'DeskLamp'] });
  assert.deepEqual(c('open D'), { line: 'open D', options: ['Desk1', 'Desk1/Top', 'DeskLamp', 'Door'] });
  assert.deepEqual(c('attach floor'), { line: 'attach floor-lamp.', options: ['floor-lamp'] }, 'an object goes on with its anchor');
  assert.deepEqual(c('attach floor-lamp.'), { line: 'attach floor-lamp.', options: ['base', 'socket'] });
  assert.deepEqual(c('attach floor-lamp.s'), { line: 'attach floor-lamp.socket ', options: ['socket'] });
  assert.deepEqual(c('attach floor-lamp.socket t'), { line: 'attach floor-lamp.socket to ', options: ['to'] });
  assert.deepEqual(c('attach floor-lamp.socket to Desk1.t'), { line: 'attach floor-lamp.socket to Desk1.top ', options: ['top'] });
  assert.deepEqual(c('zz'), { line: 'zz', options: [] });
  assert.deepEqual(c('').options, [...VERBS].sort());
});

test("the outliner: the object tree without the root, opened by hand, searched with the matches' ancestors", () => {
  const objects = [
    { name: 'world', parent: null, class: 'luminaire' },
    { name: 'Room', parent: 'world', class: 'structure' },
    { name: 'Floor', parent: 'Room', class: 'structure' },
    { name: 'NorthWall', parent: 'Room', class: 'structure' },
    { name: 'Desk1', parent: 'world', class: 'furniture' },
    { name: 'Desk1/Top', parent: 'Desk1', class: 'furniture' },
    { name: 'Desk1/Top/Shape1', parent: 'Desk1/Top', class: 'furniture' },
    { name: 'DeskLamp', parent: 'world', class: 'luminaire' },
  ];
  const names = (r) => r.rows.map((x) => `${'  '.repeat(x.depth)}${x.name}${x.children ? (x.open ? '-' : '+') : ''}`);
  assert.deepEqual(names(outlineRows(objects)), ['Room+', 'Desk1+', 'DeskLamp']);
  const open = outlineRows(objects, { expanded: new Set(['Desk1', 'Desk1/Top']), selected: 'Desk1/Top/Shape1' });
  assert.deepEqual(names(open), ['Room+', 'Desk1-', '  Desk1/Top-', '    Desk1/Top/Shape1', 'DeskLamp']);
  assert.deepEqual(open.rows.filter((r) => r.selected).map((r) => r.name), ['Desk1/Top/Shape1']);
  assert.equal(open.rows[0].cls, 'structure');
  // A search shows the matches and their ancestors, open; the matches are marked.
  const found = outlineRows(objects, { query: 'top' });
  assert.deepEqual(names(found), ['Desk1-', '  Desk1/Top-', '    Desk1/Top/Shape1']);
  assert.deepEqual(found.rows.map((r) => r.match), [false, true, true]);
  assert.deepEqual(names(outlineRows(objects, { query: 'WALL' })), ['Room-', '  NorthWall']);
  assert.deepEqual(outlineRows(objects, { query: 'sofa' }).rows, []);
  // A big scene: at most `limit` rows, the rest counted.
  const many = [{ name: 'world', parent: null }, ...Array.from({ length: 50 }, (_, i) => ({ name: `Chair${i}`, parent: 'world' }))];
  const capped = outlineRows(many, { limit: 10 });
  assert.equal(capped.rows.length, 10);
  assert.equal(capped.more, 40);
  // An object whose parent is unknown is a root of its own (its children at depth 0).
  assert.deepEqual(names(outlineRows([{ name: 'Orphan', parent: 'Gone' }, { name: 'Child', parent: 'Orphan' }])), ['Child']);
  const byName = new Map(objects.map((o) => [o.name, o]));
  assert.deepEqual(ancestorsOf(byName, 'Desk1/Top/Shape1'), ['Desk1/Top', 'Desk1', 'world']);
  assert.deepEqual(ancestorsOf(byName, 'world'), []);
  assert.deepEqual(ancestorsOf(byName, 'nothing'), []);
});

const EXPERT_REPORT = {
  findings: [
    { rule: 'power-budget', severity: 'error', objects: ['Heater', 'Lamp'], value: 400, limit: 200, unit: 'W', message: 'the total electrical power is 400 W, over the budget of 200 W (Heater 300 W, Lamp 100 W)' },
    { rule: 'support', severity: 'warning', objects: ['Heater'], value: 812.4, limit: 5, unit: 'mm', message: 'Heater touches nothing and hangs from nothing: it floats, 812 mm from anything' },
    { rule: 'collision', severity: 'error', objects: ['Cabinet', 'EastWall'], value: 50, limit: 5, unit: 'mm', message: 'Cabinet is sunk 50 mm into EastWall (more than 5 mm)' },
    { rule: 'collision', severity: 'error', objects: ['Desk1', 'Desk2'], value: 12.25, limit: 5, unit: 'mm', message: 'Desk1 and Desk2 interpenetrate by 12 mm (more than 5 mm)' },
  ],
  passed: ['floor-load'],
  skipped: [{ rule: 'clearance', reason: 'disabled' }],
};

test('Expert panel: a row per rule in the Expert\'s order, values against limits, errors over warnings', () => {
  assert.equal(fmtNumber(156), '156');
  assert.equal(fmtNumber(12.25), '12.3');
  assert.equal(fmtNumber(0.04), '0');
  assert.equal(fmtNumber(null), '–');
  assert.equal(findingFigures({ rule: 'power-budget', value: 156, limit: 150, unit: 'W' }), '156 W of 150 W');
  assert.equal(findingFigures({ rule: 'floor-load', value: 1600, limit: 306, unit: 'kg/m²' }), '1600 kg/m² of 306 kg/m²');
  assert.equal(findingFigures({ rule: 'collision', value: 50, limit: 5, unit: 'mm' }), '50 mm (limit 5 mm)');
  assert.equal(findingFigures({ rule: 'clearance', value: 30, limit: 90, unit: '°' }), '30° (limit 90°)');
  const rows = expertRows(EXPERT_REPORT);
  assert.deepEqual(rows.map((r) => [r.rule, r.state]), [
    ['power-budget', 'fail'],
    ['floor-load', 'pass'],
    ['collision', 'fail'],
    ['support', 'warn'],
    ['clearance', 'skipped'],
  ]);
  assert.equal(rows[0].text, 'power-budget: 400 W of 200 W');
  assert.deepEqual(rows[0].findings[0].objects, ['Heater', 'Lamp']);
  assert.equal(rows[1].text, 'floor-load: passed');
  assert.equal(rows[2].text, 'collision: 50 mm (limit 5 mm) (+1 more)');
  assert.equal(rows[2].findings.length, 2);
  assert.equal(rows[4].text, 'clearance: not run (disabled)');
  assert.deepEqual(expertRows(null), []);
  assert.deepEqual(expertRows({ findings: [], passed: ['support'] }).map((r) => r.state), ['pass']);
});

test('Expert outlines: every offending object this viewer has, an error wins over a warning', () => {
  const known = new Map([['Heater', {}], ['Lamp', {}], ['Cabinet', {}], ['Desk1', {}]]);
  const out = offendingObjects(EXPERT_REPORT, known);
  assert.deepEqual(Object.fromEntries(out), { Heater: 'error', Lamp: 'error', Cabinet: 'error', Desk1: 'error' });
  const warnings = offendingObjects({ findings: [EXPERT_REPORT.findings[1]] }, known);
  assert.deepEqual(Object.fromEntries(warnings), { Heater: 'warning' });
  assert.equal(offendingObjects(null, known).size, 0);
  assert.equal(offendingObjects(EXPERT_REPORT, new Map()).size, 0, 'names it does not have are not outlined');
});

test('Expert focus: the camera looks at the box\'s centre from the same side, far enough to see it whole', () => {
  const min = [1, 0, 1];
  const max = [2, 1, 2];
  const { position, target } = focusView(min, max, [10, 1.5, 1.5], 55);
  assert.deepEqual(target, [1.5, 0.5, 1.5]);
  const d = Math.hypot(...position.map((p, i) => p - target[i]));
  const radius = Math.hypot(1, 1, 1) / 2;
  assert.ok(radius / d <= Math.sin(THREE.MathUtils.degToRad(55) / 2), 'the box fits the field of view');
  assert.ok(d >= 1);
  assert.ok(position[0] > target[0] && Math.abs(position[2] - target[2]) < 1e-9, 'seen from where the camera was');
  // From the centre itself: a default direction, never NaN.
  const inside = focusView(min, max, [1.5, 0.5, 1.5], 55);
  assert.ok(inside.position.every(Number.isFinite));
  // A tiny object: at least 1 m away.
  const small = focusView([0, 0, 0], [0.01, 0.01, 0.01], [5, 0, 0], 55);
  assert.ok(Math.abs(Math.hypot(...small.position.map((p, i) => p - small.target[i])) - 1) < 1e-9);
});

test('rules pane: who may set them, where they come from, where an error points', () => {
  assert.deepEqual(['viewer', 'participant', 'designer', 'admin'].map(canSetRules), [false, false, true, true]);
  assert.equal(rulesSource({ source: 'server', toml: '' }), "The server's rules: every rule's defaults (no power budget).");
  assert.equal(rulesSource({ source: 'server', toml: '[power-budget]\nlimit_w = 200\n' }), "The server's rules (provis serve --rules).");
  assert.equal(
    rulesSource({ source: 'project', toml: 'x', version: 3, author: 'Ana', at_ms: Date.UTC(2026, 11, 25, 2, 30) }),
    "The project's own rules, version 3, set by Ana on 2026-12-25 02:30 UTC.",
  );
  const text = '[power-budget]\nlimit_x = 5\n';
  assert.equal(offsetOf(text, 1, 1), 0);
  assert.equal(offsetOf(text, 2, 1), 15);
  assert.equal(text.slice(offsetOf(text, 2, 7)), 'x = 5\n');
  assert.equal(offsetOf(text, 2, 99), 26, 'clamped to the line');
  assert.equal(offsetOf(text, 9, 1), text.length, 'clamped to the text');
});

test('figures: the fields of an entry, and the set-component order of what changed', () => {
  const lamp = { name: 'DeskLamp', component: 'desk-lamp', power_w: 60, mass_kg: 2.5 };
  assert.deepEqual(figureValues(lamp), { power_w: '60', mass_kg: '2.5', flux_lm: '' });
  assert.deepEqual(figureValues(null), { power_w: '', mass_kg: '', flux_lm: '' });
  assert.deepEqual(figuresOrder('DeskLamp', lamp, { power_w: '300', mass_kg: '2.5', flux_lm: '' }), { order: { type: 'set-component', object: 'DeskLamp', power_w: 300 } });
  assert.deepEqual(figuresOrder('DeskLamp', lamp, { power_w: '60', mass_kg: '2,75', flux_lm: '800' }), { order: { type: 'set-component', object: 'DeskLamp', mass_kg: 2.75, flux_lm: 800 } });
  assert.deepEqual(figuresOrder('DeskLamp', lamp, { power_w: '60', mass_kg: '2.5', flux_lm: '' }), { none: true });
  assert.match(figuresOrder('DeskLamp', lamp, { power_w: '-1', mass_kg: '', flux_lm: '' }).error, /power is not a non-negative number: '-1' \(W\)/);
  assert.match(figuresOrder('DeskLamp', lamp, { power_w: '1e999', mass_kg: '', flux_lm: '' }).error, /power/);
  assert.match(figuresOrder('DeskLamp', lamp, { power_w: '60', mass_kg: 'heavy', flux_lm: '' }).error, /mass is not/);
});

test('gizmo snapping: a grid step and 15° turns, or none', () => {
  assert.deepEqual(snapSettings('0.1'), { translation: 0.1, rotation: Math.PI / 12 });
  assert.deepEqual(snapSettings(0.5), { translation: 0.5, rotation: Math.PI / 12 });
  for (const off of ['0', 0, '', 'x', -1, null, undefined]) assert.deepEqual(snapSettings(off), { translation: null, rotation: null }, String(off));
});

test('doors and windows are set in walls: facing the clicker, in the mid-plane, a door down to the floor', () => {
  const door = { id: 'door-900', anchors: [{ name: 'base', position: [0, 0, 0] }, { name: 'wall', position: [0, 1.045, 0] }, { name: 'hinge' }] };
  assert.equal(mountOf(door), 'wall');
  assert.equal(surfaceFits([1, 0, 0], 'wall'), true);
  assert.equal(surfaceFits([0, 1, 0], 'wall'), false);
  assert.equal(surfaceFits([0.2, 0.98, 0], 'wall'), false);
  // The east wall of a room: x ∈ [3.95, 4.05], a face at x = 3.95 facing −X (into the room).
  const wall = { min: [3.95, 0, 0], max: [4.05, 2.5, 4] };
  const p = wallPlacement([3.95, 1.2, 1.5], [-1, 0, 0], wall, [0, 1.045, 0], true);
  assert.equal(p.yaw, -90, 'its +Z towards the room (−X)');
  assert.deepEqual(p.at.map((v) => Math.round(v * 1000) / 1000), [4, 0, 1.5], 'in the mid-plane, on the floor');
  // A window (no base): its `wall` anchor, 0.7 m above its origin, where it was clicked.
  const w = wallPlacement([2, 1.6, 0.05], [0, 0, 1], { min: [0, 0, -0.05], max: [4, 2.5, 0.05] }, [0, 0.7, 0], false);
  assert.equal(w.yaw, 0);
  assert.deepEqual(w.at.map((v) => Math.round(v * 1000) / 1000), [2, 0.9, 0]);
  // A wall with an anchor off the axis: the offset turns with the yaw.
  const off = wallPlacement([3.95, 1, 1], [-1, 0, 0], wall, [0.2, 0, 0], false);
  assert.deepEqual(off.at.map((v) => Math.round(v * 1000) / 1000), [4, 1, 0.8], 'the anchor, 0.2 m along the turned +X (world +Z), lands on the click');
});

test('a placement collides with furniture in the way, not with what carries it', () => {
  const top = { name: 'Desk1', box: { min: [1, 0.72, 1], max: [2.6, 0.75, 1.8] }, under: ['Desk1/Top', 'Desk1'] };
  const leg = { name: 'Desk1', box: { min: [1, 0, 1], max: [1.05, 0.72, 1.05] }, under: ['Desk1/Leg', 'Desk1'] };
  const chair = { name: 'Chair1', box: { min: [3, 0, 1], max: [3.5, 0.9, 1.5] }, under: ['Chair1/Seat', 'Chair1'] };
  const things = [top, leg, chair];
  const onDesk = footprintBox([1.5, 0.75, 1.4], [0.3, 0.3]);
  assert.equal(thingInTheWay(onDesk, things, new Set(['Desk1/Top', 'Desk1'])), null, 'a lamp on the desk');
  assert.equal(thingInTheWay(footprintBox([1.5, 0, 1.4]), things, new Set(['Floor', 'Room'])).name, 'Desk1', 'under the desk top');
  assert.equal(thingInTheWay(footprintBox([1.5, 0, 1.4], [0.3, 0.3], 0, 0.5), things, new Set(['Floor'])), null, 'a low box between the legs');
  assert.equal(thingInTheWay(footprintBox([3.3, 0, 1.3]), things, new Set(['Floor'])).name, 'Chair1');
  assert.equal(thingInTheWay(footprintBox([5, 0, 5]), things, new Set(['Floor'])), null, 'a free spot');
});

test('a drag on a moving part: the first hinge or slider up the ancestry drives, not a fixed link', () => {
  const joints = { Leaf: { kind: 'hinge', limits: [0, 90] }, Lamp: { kind: 'fixed' }, Drawer: { kind: 'slider', limits: [0, 0.4] } };
  const jointOf = (n) => joints[n];
  assert.equal(movingPart(['Handle', 'Leaf', 'Door', 'world'], jointOf), 'Leaf');
  assert.equal(movingPart(['Shade', 'Lamp', 'Desk', 'world'], jointOf), null);
  assert.equal(movingPart(['Front', 'Drawer', 'Unit'], jointOf), 'Drawer');
  assert.equal(movingPart([], jointOf), null);
});

test('ray → hinge angle: counter-clockwise about the axis, on the plane through the grab point', () => {
  const close = (a, b, eps = 1e-9) => assert.ok(Math.abs(a - b) < eps, `${a} ≠ ${b}`);
  // A vertical hinge at the origin; rays straight down.
  const down = [0, -1, 0];
  close(rayHingeAngle([1, 5, 0], down, [0, 0, 0], [0, 1, 0]), 0);
  // +X turned +90° about +Y is −Z (the door leaf's opening).
  close(rayHingeAngle([0, 5, -1], down, [0, 0, 0], [0, 1, 0]), 90);
  close(rayHingeAngle([-1, 5, 0], down, [0, 0, 0], [0, 1, 0]), 180);
  close(rayHingeAngle([0, 5, 1], down, [0, 0, 0], [0, 1, 0]), -90);
  // An oblique ray meets the plane through the grab point (y = 1), not the hinge's (y = 0).
  close(rayHingeAngle([0, 3, 1], [0, -2, -2].map((v) => v / Math.hypot(2, 2)), [0, 0, 0], [0, 1, 0], [0.5, 1, 0]), 90);
  // The axis reversed turns the other way.
  close(rayHingeAngle([0, 5, -1], down, [0, 0, 0], [0, -1, 0]), -90);
  // Along the plane, behind the eye, on the axis: no angle.
  assert.equal(rayHingeAngle([1, 0, 0], [1, 0, 0], [0, 0, 0], [0, 1, 0]), null);
  assert.equal(rayHingeAngle([1, 5, 0], [0, 1, 0], [0, 0, 0], [0, 1, 0]), null);
  assert.equal(rayHingeAngle([0, 5, 0], down, [0, 0, 0], [0, 1, 0]), null);
  // Turns add up across ±180° (unwrapped by angleStep).
  close(angleStep(170, -170), 20);
  close(angleStep(-170, 170), -20);
  close(angleStep(10, 30), 20);
  close(angleStep(0, 180), 180);
});

test('ray → slider travel: the closest point of the axis line to the ray', () => {
  const close = (a, b, eps = 1e-9) => assert.ok(Math.abs(a - b) < eps, `${a} ≠ ${b}`);
  // A drawer sliding along +Z from (0, 0.5, 0); rays straight down at z = 0.3.
  close(raySliderTravel([0, 2, 0.3], [0, -1, 0], [0, 0.5, 0], [0, 0, 1]), 0.3);
  close(raySliderTravel([0.7, 2, -0.2], [0, -1, 0], [0, 0.5, 0], [0, 0, 1]), -0.2);
  // Not normalised: the same answer.
  close(raySliderTravel([0, 2, 0.3], [0, -3, 0], [0, 0.5, 0], [0, 0, 2]), 0.3);
  // An oblique ray crossing the line at z = 0.25.
  close(raySliderTravel([0, 1.5, -0.75], [0, -1, 1], [0, 0.5, 0], [0, 0, 1]), 0.25);
  // A ray along the line: none.
  assert.equal(raySliderTravel([0, 0.5, -3], [0, 0, 1], [0, 0.5, 0], [0, 0, 1]), null);
});

test("a drive's value stops at the joint's limits, rounded as sent, and the status line says so", () => {
  assert.deepEqual(clampJoint(45, [0, 90]), { value: 45, limit: null });
  assert.deepEqual(clampJoint(130, [0, 90]), { value: 90, limit: 'max' });
  assert.deepEqual(clampJoint(90, [0, 90]), { value: 90, limit: 'max' });
  assert.deepEqual(clampJoint(-5, [0, 90]), { value: 0, limit: 'min' });
  assert.deepEqual(clampJoint(0.55, [0, 0.4]), { value: 0.4, limit: 'max' });
  assert.equal(roundJoint(44.96, 'hinge'), 45);
  assert.equal(roundJoint(0.12345, 'slider'), 0.123);
  assert.ok(Object.is(roundJoint(-0.01, 'hinge'), 0));
  assert.equal(driveHint('DoorLeaf', 'hinge', 45, [0, 90], null), 'DoorLeaf 45° (hinge 0–90°)');
  assert.equal(driveHint('DoorLeaf', 'hinge', 90, [0, 90], 'max'), 'DoorLeaf 90°: its upper limit (hinge 0–90°)');
  assert.equal(driveHint('Drawer', 'slider', 0, [0, 0.4], 'min'), 'Drawer 0.000 m: its lower limit (slider 0–0.4 m)');
});

test("a drive's orders: acquire, set-joint (the value asked for, never twice), release; the server refuses, not the viewer", async () => {
  const session = fakeSession({ role: 'viewer' });
  session.objects.set('Leaf', { name: 'Leaf', class: 'structure', joint: { kind: 'hinge', value: 0, limits: [0, 90] } });
  let value = 0;
  const mover = new JointMover(session, () => value, () => {});
  await mover.begin('Leaf'); // a viewer: no check of the viewer's own, the acquire goes
  value = 30;
  await mover.send('Leaf');
  await mover.send('Leaf'); // the same value: nothing
  value = 60;
  await mover.end('Leaf');
  assert.deepEqual(session.orders, [
    { type: 'acquire', object: 'Leaf' },
    { type: 'set-joint', object: 'Leaf', value: 30 },
    { type: 'set-joint', object: 'Leaf', value: 60 },
    { type: 'release', object: 'Leaf' },
  ]);
  assert.equal(mover.accepted, 2);
  const refused = fakeSession({ refuse: { type: 'acquire', error: new Error('a viewer cannot operate mechanisms') } });
  refused.objects.set('Leaf', { name: 'Leaf', joint: { kind: 'hinge', value: 0, limits: [0, 90] } });
  await assert.rejects(new JointMover(refused, () => 10, () => {}).begin('Leaf'), /cannot operate/);
});

test("a component's model: its bounds and one geometry of its objects, the reflectance as colour", () => {
  const payload = {
    scene_revision: 0,
    objects: [
      { name: 'Top', positions: [-0.8, 0.72, -0.4, 0.8, 0.72, -0.4, 0.8, 0.75, 0.4], normals: [0, 1, 0, 0, 1, 0, 0, 1, 0], uvs: [0, 0, 0, 0, 0, 0], reflectance: [0.5, 0.4, 0.3, 0.5, 0.4, 0.3, 0.5, 0.4, 0.3] },
      { name: 'Leg', positions: [-0.75, 0, -0.35, -0.7, 0, -0.35, -0.7, 0.72, -0.35], normals: [0, 0, 1, 0, 0, 1, 0, 0, 1], uvs: [0, 0, 0, 0, 0, 0] },
      { name: 'Bad', positions: [9, 9, 9, 9, 9, 9, 9, 9, 9], normals: [0, 1, 0] },
    ],
  };
  const b = payloadBounds({ objects: payload.objects.slice(0, 2) });
  assert.deepEqual(b, { min: [-0.8, 0, -0.4], max: [0.8, 0.75, 0.4] });
  assert.equal(payloadBounds({ objects: [] }), null);
  assert.equal(payloadBounds(null), null);
  const g = payloadGeometry(payload);
  assert.equal(g.attributes.position.count, 6); // the inconsistent object left out
  assert.deepEqual([...g.attributes.color.array.slice(0, 3)].map((v) => +v.toFixed(3)), [0.5, 0.4, 0.3]);
  assert.deepEqual([...g.attributes.color.array.slice(9, 12)].map((v) => +v.toFixed(3)), [0.7, 0.7, 0.7]);
});

test('a library row drags past 4 px; its ghost is red where the placement is refused', () => {
  assert.equal(dragStarted([100, 100], [103, 102]), false);
  assert.equal(dragStarted([100, 100], [105, 100]), true);
  assert.equal(ghostColour({ at: [0, 0, 0], yaw: 0, parent: 'world' }), GHOST_OK);
  assert.equal(ghostColour({ refused: 'not a surface to stand on' }), GHOST_REFUSED);
  assert.equal(ghostColour(null), GHOST_OK);
});

test("a prototype's link: #object=NAME and #component=ID, under the project's base path", () => {
  assert.deepEqual(parseLink('#object=Desk1'), { object: 'Desk1' });
  assert.deepEqual(parseLink('#component=desk-lamp'), { component: 'desk-lamp' });
  assert.deepEqual(parseLink('#object=Caf%C3%A9%20table'), { object: 'Café table' });
  assert.deepEqual(parseLink('object=Desk1'), { object: 'Desk1' });
  assert.deepEqual(parseLink('#object=%E0%A4'), { object: '%E0%A4' }); // not decodable: as written
  for (const h of ['', '#', '#object=', '#camera=1', '#objects=Desk1', null]) assert.equal(parseLink(h), null, String(h));
  assert.equal(objectLink('http://127.0.0.1:8080', '/p/house/', 'Desk1'), 'http://127.0.0.1:8080/p/house/#object=Desk1');
  assert.equal(objectLink('http://h', '/', 'Café table'), 'http://h/#object=Caf%C3%A9%20table');
  assert.deepEqual(parseLink(new URL(objectLink('http://h', '/p/x/', 'a/b c')).hash), { object: 'a/b c' });
});

test('the view state: hidden and locked names per project, kept in storage, covering subtrees', () => {
  const store = new Map();
  const storage = { getItem: (k) => store.get(k) ?? null, setItem: (k, v) => store.set(k, String(v)) };
  assert.equal(viewStateKey('/p/house/'), 'provis.view:/p/house/');
  const v = new ViewState(storage, viewStateKey('/p/house/'));
  assert.deepEqual([v.hidden.size, v.locked.size], [0, 0]);
  assert.equal(v.toggle('hidden', 'Desk1'), true);
  assert.equal(v.toggle('locked', 'Room'), true);
  assert.equal(store.get('provis.view:/p/house/'), '{"hidden":["Desk1"],"locked":["Room"]}');
  // A subtree goes with its root: the desk's top is hidden, the room's lamp unpickable.
  assert.equal(v.shown(['Desk1/Top', 'Desk1', 'world']), false);
  assert.equal(v.pickable(['Desk1/Top', 'Desk1', 'world']), false);
  assert.equal(v.shown(['Lamp', 'Room', 'world']), true);
  assert.equal(v.pickable(['Lamp', 'Room', 'world']), false);
  assert.equal(v.pickable(['Chair', 'world']), true);
  // Kept: another page of the same project reads it; another project does not.
  const again = new ViewState(storage, viewStateKey('/p/house/'));
  assert.deepEqual([[...again.hidden], [...again.locked]], [['Desk1'], ['Room']]);
  assert.equal(new ViewState(storage, viewStateKey('/')).hidden.size, 0);
  assert.equal(again.toggle('hidden', 'Desk1'), false);
  assert.equal(new ViewState(storage, viewStateKey('/p/house/')).hidden.size, 0);
  // Garbage or a refusing storage: an empty state, toggles still hold for the page.
  assert.deepEqual(readViewState('{"hidden": [1, "", "A"], "locked": "B"}'), { hidden: new Set(['A']), locked: new Set() });
  assert.deepEqual(readViewState('not json'), { hidden: new Set(), locked: new Set() });
  const refusing = { getItem: () => { throw new Error('denied'); }, setItem: () => { throw new Error('denied'); } };
  const r = new ViewState(refusing, 'k');
  assert.equal(r.toggle('hidden', 'A'), true);
  assert.equal(r.shown(['A']), false);
  assert.equal(underAny(['a', 'b'], new Set()), false);
  assert.equal(writeViewState({ hidden: new Set(['b', 'a']), locked: new Set() }), '{"hidden":["a","b"],"locked":[]}');
});

test("a thumbnail's camera: a 3/4 view from above the model's +Z side, its bounding sphere in view", () => {
  const b = { min: [-0.8, 0, -0.4], max: [0.8, 0.75, 0.4] };
  const v = thumbnailView(b, 30);
  assert.deepEqual(v.target, [0, 0.375, 0]);
  const d = v.position.map((p, i) => p - v.target[i]);
  const dist = Math.hypot(...d);
  const radius = Math.hypot(1.6, 0.75, 0.8) / 2;
  assert.ok(Math.abs(dist - (1.05 * radius) / Math.sin(THREE.MathUtils.degToRad(15))) < 1e-9);
  assert.ok(d[0] > 0 && d[1] > 0 && d[2] > 0, 'from above, on the +X +Z side');
  assert.ok(v.near > 0 && v.near < dist - radius && v.far > dist + radius);
});

test('anchor snapping: the closest pair within 0.1 m whose links share a kind, and the offset that joins them', () => {
  const k = (...kinds) => new Set(kinds);
  const lamp = [
    { name: 'base', position: [1.03, 0.76, 2.0], kinds: k('fixed') },
    { name: 'socket', position: [1.1, 0.8, 2.0], kinds: k('power') },
  ];
  const others = [
    { object: 'Desk1', name: 'top', position: [1.0, 0.75, 2.0], kinds: k('fixed') },
    { object: 'Desk2', name: 'top', position: [1.05, 0.75, 2.0], kinds: k('fixed') },
    { object: 'Door', name: 'hinge', position: [1.1, 0.8, 2.0], kinds: k('hinge') }, // on the socket, but no common kind
  ];
  const s = anchorSnap(lamp, others);
  assert.equal(s.anchor, 'base');
  assert.equal(s.object, 'Desk2'); // 0.022 m away; Desk1's top is 0.032 m
  assert.equal(s.to, 'top');
  assert.equal(s.kind, 'fixed');
  assert.deepEqual(s.offset.map((v) => +v.toFixed(6)), [0.02, -0.01, 0]);
  assert.ok(Math.abs(s.distance - Math.hypot(0.02, 0.01)) < 1e-9);
  // Beyond 0.1 m, or nothing compatible: no snap.
  assert.equal(anchorSnap([{ name: 'base', position: [0, 0, 0], kinds: k('fixed') }], [{ object: 'D', name: 'top', position: [0.11, 0, 0], kinds: k('fixed') }]), null);
  assert.equal(anchorSnap([{ name: 'base', position: [0, 0, 0], kinds: k('fixed') }], [{ object: 'D', name: 'hinge', position: [0.01, 0, 0], kinds: k('hinge', 'slider') }]), null);
  assert.equal(anchorSnap([], others), null);
  // A link accepted among several kinds.
  assert.equal(anchorSnap([{ name: 'side', position: [0, 0, 0], kinds: k('hinge', 'fixed') }], [{ object: 'P', name: 'side', position: [0, 0.05, 0], kinds: k('fixed') }]).kind, 'fixed');
  assert.deepEqual([...linkKinds({ links: [{ kind: 'fixed' }, { kind: 'hinge', axis: [0, 1, 0] }, null] })], ['fixed', 'hinge']);
  assert.equal(linkKinds({}).size, 0);
});

test("the drag's verdict: the same judge as a click, the footprint from the model's bounds once loaded", () => {
  // A floor (y = 0, facing up) and a wall 0.1 m thick at x = 2, both structure, in a room.
  const quad = (a, b, c, d, n) => ({ positions: [...a, ...b, ...c, ...a, ...c, ...d], normals: Array(6).fill(n).flat(), uvs: Array(12).fill(0) });
  const box = (min, max) => {
    const [x0, y0, z0] = min;
    const [x1, y1, z1] = max;
    const faces = [
      quad([x1, y0, z0], [x1, y1, z0], [x1, y1, z1], [x1, y0, z1], [1, 0, 0]),
      quad([x0, y0, z1], [x0, y1, z1], [x0, y1, z0], [x0, y0, z0], [-1, 0, 0]),
      quad([x0, y1, z0], [x0, y1, z1], [x1, y1, z1], [x1, y1, z0], [0, 1, 0]),
    ];
    return { positions: faces.flatMap((f) => f.positions), normals: faces.flatMap((f) => f.normals), uvs: faces.flatMap((f) => f.uvs) };
  };
  const floor = quad([-3, 0, -3], [-3, 0, 3], [3, 0, 3], [3, 0, -3], [0, 1, 0]);
  const objects = [
    { name: 'world', parent: null, class: 'furniture' },
    { name: 'Room', parent: 'world', class: 'structure' },
    { name: 'Floor', parent: 'Room', class: 'structure' },
    { name: 'Wall', parent: 'Room', class: 'structure' },
  ];
  const world = new World(new THREE.Group());
  world.buildNodes(objects, new Map());
  world.setGeometry({ scene_revision: 0, objects: [{ name: 'Floor', ...floor }, { name: 'Wall', ...box([2, 0, -3], [2.1, 2.5, 3]) }] });
  const session = { objects: new Map(objects.map((o) => [o.name, o])) };
  const camera = new THREE.PerspectiveCamera(55, 1, 0.05, 100);
  camera.position.set(1.5, 3, 0.001);
  camera.lookAt(1.5, 0, 0);
  camera.updateMatrixWorld();
  let bounds = null;
  const c = new Constructeur({ camera, dom: {}, world, session, drag: null, toast: () => {}, component: () => ({ id: 'desk', anchors: [] }), modelBounds: () => bounds });
  const ray = new THREE.Raycaster(new THREE.Vector3(1.5, 3, 0), new THREE.Vector3(0, -1, 0));
  const hit = ray.intersectObjects(c.targets(), false)[0];
  assert.equal(hit.object.userData.object, 'Floor');
  // The default footprint (0.6 m) at x = 1.5 stays clear of the wall at x = 2.
  const ok = c.judge('desk', hit);
  assert.equal(ok.refused, undefined);
  assert.equal(ok.parent, 'world');
  assert.deepEqual(ok.at.map((v) => +v.toFixed(6)), [1.5, 0, 0]);
  // A 1.6 m wide model reaches into it: refused, and the verdict keeps where it would be.
  bounds = { min: [-0.8, 0, -0.4], max: [0.8, 0.75, 0.4] };
  const no = c.judge('desk', hit);
  assert.match(no.refused, /would stand in Wall/);
  assert.deepEqual(no.at.map((v) => +v.toFixed(6)), [1.5, 0, 0]);
  // A wall's face is no surface to stand on; a locked floor is no target.
  const side = new THREE.Raycaster(new THREE.Vector3(0, 1, 0), new THREE.Vector3(1, 0, 0)).intersectObjects(c.targets(), false)[0];
  assert.equal(c.judge('desk', side).refused, 'not a surface to stand on');
  const locked = new Constructeur({ camera, dom: {}, world, session, drag: null, toast: () => {}, component: () => null, pickable: (n) => n !== 'Floor' });
  assert.deepEqual(locked.targets().map((m) => m.userData.object), ['Wall']);
});

test("the Lux tool's labels: lux and cd/m², whole from 10, one decimal from 1, two digits below", () => {
  assert.equal(luxLabel({ lux: 412.4, luminance: 38.2 }), '412 lx · 38 cd/m²');
  assert.equal(luxLabel({ lux: 412.6, luminance: null }), '413 lx');
  assert.equal(luxLabel({ lux: 3.14, luminance: 0.2861 }), '3.1 lx · 0.29 cd/m²');
  assert.deepEqual([9.96, 9.94, 1, 0.0423, 0, -12.4, NaN, null].map(formatFigure), ['10', '9.9', '1.0', '0.042', '0', '-12', '–', '–']);
});

test('the Lux tool asks with the normal turned towards the eye', () => {
  assert.deepEqual(facingNormal([0, 1, 0], [0, -1, 0]), [0, 1, 0]); // seen from above
  assert.deepEqual(facingNormal([0, 1, 0], [0.3, 0.9, 0]), [-0, -1, -0]); // from below: its other side
  assert.deepEqual(facingNormal([1, 0, 0], [0, -1, 0]), [1, 0, 0]); // grazing: as it is
  // A marker is asked again after a final solution of a later scene only.
  assert.equal(staleAfter(3, { state: 'converged', scene_revision: 4 }), true);
  assert.equal(staleAfter(3, { state: 'not-converged', scene_revision: 4 }), true);
  assert.equal(staleAfter(3, { state: 'budget', scene_revision: 4 }), false);
  assert.equal(staleAfter(3, { state: 'converged', scene_revision: 3 }), false);
  assert.equal(staleAfter(null, { state: 'converged', scene_revision: 4 }), false);
});

test('session: illuminance queries are settled by their answer or their error, and by an old server\'s malformed', async () => {
  const saved = globalThis.WebSocket;
  globalThis.WebSocket = FakeSocket;
  FakeSocket.made = [];
  try {
    const s = new Session('ws://x/ws', 'Vic', 'viewer');
    const joined = s.connect();
    const ws = FakeSocket.made[0];
    ws.open();
    ws.receive({ type: 'welcome', v: 1, user: 1, role: 'viewer', epoch: 'e1', snapshot: SNAP });
    await joined;
    const asked = s.illuminance([3.2, 0, 2.5, 9], [0, 1, 0]);
    const q = ws.sent.at(-1);
    assert.deepEqual(q, { type: 'illuminance', id: q.id, point: [3.2, 0, 2.5], normal: [0, 1, 0] });
    // Another answer (not this id) settles nothing.
    ws.receive({ type: 'illuminance', id: q.id + 100, scene_revision: 2, lux: 1, rgb: [1, 1, 1], luminance: null, reflectance: null });
    const answer = { type: 'illuminance', id: q.id, scene_revision: 2, lux: 412.5, rgb: [430, 409, 390], luminance: 39.4, reflectance: 0.3 };
    ws.receive(answer);
    assert.deepEqual(await asked, answer);
    const bad = s.illuminance([0, 0, 0], [0, 0, 0]);
    ws.receive({ type: 'error', id: ws.sent.at(-1).id, code: 'invalid', reason: 'the normal is zero: give the unit normal of the surface' });
    await assert.rejects(bad, (e) => e.code === 'invalid' && /normal is zero/.test(e.reason));
    const old = s.illuminance([0, 0, 0], [0, 1, 0]);
    ws.receive({ type: 'error', id: null, code: 'malformed', reason: 'not a message of the Provis protocol: unknown variant `illuminance`' });
    await assert.rejects(old, (e) => e.code === 'malformed');
    assert.equal(s.pending.size, 0);
    assert.equal(s.listeners.get('error').length, 0, 'no listener left behind');
    // Not connected: refused at once.
    ws.serverClose(1006);
    await assert.rejects(s.illuminance([0, 0, 0], [0, 1, 0]), (e) => e.code === 'closed');
  } finally {
    globalThis.WebSocket = saved;
  }
});

test('the Lux tool: a click on the floor asks for its lighting and pins the answer there; off or Esc clears', async () => {
  const quad = (a, b, c, d, n) => ({ positions: [...a, ...b, ...c, ...a, ...c, ...d], normals: Array(6).fill(n).flat(), uvs: Array(12).fill(0) });
  const objects = [
    { name: 'world', parent: null, class: 'furniture' },
    { name: 'Floor', parent: 'world', class: 'structure' },
  ];
  const world = new World(new THREE.Group());
  world.buildNodes(objects, new Map());
  world.setGeometry({ scene_revision: 0, objects: [{ name: 'Floor', ...quad([-3, 0, -3], [-3, 0, 3], [3, 0, 3], [3, 0, -3], [0, 1, 0]) }] });
  const camera = new THREE.PerspectiveCamera(55, 1, 0.05, 100);
  camera.position.set(1, 1, 3);
  camera.lookAt(1, 0, 0.5);
  camera.updateMatrixWorld();
  // The server's side: answers by the queue, or refuses.
  const asked = [];
  let reply = (point) => Promise.resolve({ id: asked.length, scene_revision: 4, lux: 400 + point[0], rgb: [0, 0, 0], luminance: 38.2, reflectance: 0.28 });
  const session = {
    illuminance: (point, normal) => {
      asked.push({ point, normal });
      return reply(point);
    },
  };
  const made = [];
  const label = () => {
    const e = { className: '', textContent: '', title: '', hidden: false, style: {}, removed: false, remove: () => (e.removed = true) };
    made.push(e);
    return e;
  };
  const toasts = [];
  const toggled = [];
  const tool = new LuxTool({ camera, world, session, layer: { appendChild: () => {} }, toast: (t) => toasts.push(t), makeLabel: label, onToggle: (on) => toggled.push(on) });
  // Off: the click is the selection's.
  assert.equal(tool.click([0, 0]), false);
  assert.equal(asked.length, 0);
  assert.equal(tool.toggle(), true);
  // The middle of the view looks at (1, 0, 0.5).
  assert.equal(tool.click([0, 0]), true);
  assert.equal(asked.length, 1);
  assert.deepEqual(asked[0].point.map((v) => +v.toFixed(6)), [1, 0, 0.5]);
  assert.deepEqual(asked[0].normal.map((v) => +v.toFixed(6)), [0, 1, 0]);
  assert.equal(tool.markers[0].text, '… lx');
  await Promise.resolve();
  await Promise.resolve();
  assert.equal(tool.state.markers[0].text, '401 lx · 38 cd/m²');
  assert.equal(made[0].textContent, '401 lx · 38 cd/m²');
  assert.equal(tool.state.markers[0].object, 'Floor');
  // Its label sits at the point's projection: the middle of a 800 × 600 view.
  tool.update(800, 600);
  assert.deepEqual(tool.state.markers[0].at.map(Math.round), [400, 300]);
  assert.equal(tool.state.markers[0].shown, true);
  // Above the horizon: nothing to hit, nothing asked, a toast.
  assert.equal(tool.click([0, 0.99]), true);
  assert.equal(asked.length, 1);
  assert.match(toasts.at(-1), /no surface/);
  // A refusal shows on its label and in a toast.
  reply = () => Promise.reject(Object.assign(new Error('x'), { code: 'unavailable', reason: 'no illuminance: no lighting solution yet' }));
  const refused = await tool.pin([0, 0, 0], [0, 1, 0]);
  assert.equal(refused.text, '? lx');
  assert.match(refused.error, /no lighting solution yet/);
  assert.match(toasts.at(-1), /no lighting solution yet/);
  // A final solution of a later scene: the answered marker is asked again, the refused one not.
  reply = (point) => Promise.resolve({ id: 9, scene_revision: 5, lux: 500 + point[0], rgb: [0, 0, 0], luminance: null, reflectance: null });
  tool.relight({ state: 'budget', scene_revision: 5 });
  assert.equal(asked.length, 2);
  tool.relight({ state: 'converged', scene_revision: 5 });
  assert.equal(asked.length, 3);
  await Promise.resolve();
  await Promise.resolve();
  assert.equal(tool.state.markers[0].text, '501 lx');
  assert.equal(tool.state.markers[0].asked, 2);
  // Several stay, up to MAX_MARKERS: the oldest goes first.
  for (let k = 0; k < MAX_MARKERS; k++) tool.pin([k, 0, 0], [0, 1, 0]);
  assert.equal(tool.markers.length, MAX_MARKERS);
  assert.equal(made[0].removed && made[1].removed, true);
  // Off: every label goes.
  assert.equal(tool.toggle(), false);
  assert.equal(tool.markers.length, 0);
  assert.ok(made.every((e) => e.removed));
  assert.deepEqual(toggled, [true, false]);
});

test('grids: the false-colour ramp is the report\'s (report/plot.rs), its scale tops at a round value', () => {
  assert.deepEqual(falseColour(0), RAMP[0]);
  assert.deepEqual(falseColour(1), RAMP[6]);
  assert.deepEqual(falseColour(-3), RAMP[0]);
  assert.deepEqual(falseColour(NaN), RAMP[0]);
  assert.deepEqual(falseColour(0.5), RAMP[3]);
  // Halfway between the second and third stops, rounded half up as Rust's `round`.
  assert.deepEqual(falseColour(0.25), [37, 141, 209]);
  assert.equal(hex([255, 0, 16]), '#ff0010');
  assert.equal(niceStep(430, 5), 100);
  assert.equal(niceStep(0.9, 5), 0.2);
  assert.equal(niceStep(0, 5), 1);
  assert.equal(scaleMax(430), 500);
  assert.equal(scaleMax(500), 500);
  assert.equal(scaleMax(612), 800); // steps of 200
  assert.ok(scaleMax(0) > 0);
  assert.equal(verdict(true), 'meets');
  assert.equal(verdict(false), 'fails');
});

test('grids: legend ticks are the round steps from 0 to the top, with the decimals the step needs', () => {
  assert.deepEqual(legendTicks(500).map((t) => [t.text, t.t]), [['0', 0], ['100', 0.2], ['200', 0.4], ['300', 0.6], ['400', 0.8], ['500', 1]]);
  assert.deepEqual(legendTicks(800).map((t) => t.text), ['0', '200', '400', '600', '800']);
  assert.deepEqual(legendTicks(1).map((t) => t.text), ['0', '0.2', '0.4', '0.6', '0.8', '1.0']);
  assert.deepEqual(legendTicks(0.05).map((t) => t.text), ['0', '0.01', '0.02', '0.03', '0.04', '0.05']);
  assert.deepEqual(legendTicks(0), []);
  assert.deepEqual(legendTicks(NaN), []);
});

test('grids: a cell shows its value from LABEL_MIN_PX on screen, in a font a third of it (10 to 14 px); text dark on light colours', () => {
  assert.deepEqual(labelLayout(LABEL_MIN_PX - 1), { show: false, fontPx: 10 });
  assert.deepEqual(labelLayout(LABEL_MIN_PX), { show: true, fontPx: 10 });
  assert.deepEqual(labelLayout(40), { show: true, fontPx: 12 });
  assert.deepEqual(labelLayout(400), { show: true, fontPx: 14 });
  assert.equal(labelLayout(NaN).show, false);
  assert.equal(darkText(RAMP[0]), false, 'white on dark blue');
  assert.equal(darkText(RAMP[4]), true, 'black on yellow');
});

test('grids: a surface\'s cells are quads 2 mm above its plane in its own false colour; outlines go round rectangles', () => {
  // A 2 × 1 m grid of 2 × 1 cells from (1, 0.75, 2) along +x and +z; one cell measured (a
  // surrounding's band leaves cells out).
  const surface = {
    name: 'Desk', kind: 'task', emax_lux: 430, emin_lux: 200, em_lux: 315,
    grid: { counts: [2, 1], origin: [1, 0.75, 2], u: [1, 0, 0], v: [0, 0, 1], size_m: [2, 1], spacing_m: [1, 1], hole: null },
    points: [{ i: 1, j: 0, x: 2.5, y: 0.751, z: 2.5, lux: 250 }],
    isolines: [],
  };
  const q = cellQuads(surface);
  assert.equal(q.cells, 1);
  assert.equal(q.hi, 500);
  assert.deepEqual(Array.from(q.indices), [0, 1, 2, 0, 2, 3]);
  const corners = [];
  for (let k = 0; k < 4; k++) corners.push(Array.from(q.positions.slice(3 * k, 3 * k + 3)).map((v) => +v.toFixed(4)));
  const y = +(0.75 + LIFT_M).toFixed(4);
  assert.deepEqual(corners, [[2, y, 2], [3, y, 2], [3, y, 3], [2, y, 3]]);
  // 250 of 500: the ramp's middle, as linear vertex colours of its sRGB.
  const c = new THREE.Color().fromArray(q.colours, 0).getRGB(new THREE.Color(), THREE.SRGBColorSpace);
  assert.deepEqual([c.r, c.g, c.b].map((v) => Math.round(v * 255)), RAMP[3]);
  const o = outlineSegments(surface.grid, [0, 0, 2, 1], 0);
  assert.equal(o.length, 24);
  assert.deepEqual(o.slice(0, 6), [1, 0.75, 2, 3, 0.75, 2]);
  assert.deepEqual(o.slice(18), [1, 0.75, 3, 1, 0.75, 2]);
});

test('grids: the luminance scale tops at a round value above the 99th percentile of the texels', () => {
  // 1000 texels of 0 to 99.9 cd/m² and a few luminaires at 5000: the luminaires do not count.
  const values = Array.from({ length: 1000 }, (_, k) => k / 10).concat([5000, 5000, 5000, NaN, -1, 0]);
  assert.equal(luminanceScaleMax(values), 100);
  assert.equal(luminanceScaleMax([0.27, 0.42]), 0.3); // the lower of two: index ⌊0.99⌋
  assert.equal(scaleMax(0.3), 0.3);
  assert.equal(luminanceScaleMax([]), 1);
  assert.equal(luminanceScaleMax([0, NaN]), 1);
});

test('grids: asked again after an Expert report of the revision they measured (new rules), not of another', () => {
  assert.equal(recheckAfterReport(4, 4), true);
  assert.equal(recheckAfterReport(4, 5), false);
  assert.equal(recheckAfterReport(null, 4), false);
  assert.equal(recheckAfterReport(4, undefined), false);
});

test('session: the surfaces query is settled by its answer or its error', async () => {
  const saved = globalThis.WebSocket;
  globalThis.WebSocket = FakeSocket;
  FakeSocket.made = [];
  try {
    const s = new Session('ws://x/ws', 'Vic', 'viewer');
    const joined = s.connect();
    const ws = FakeSocket.made[0];
    ws.open();
    ws.receive({ type: 'welcome', v: 1, user: 1, role: 'viewer', epoch: 'e1', snapshot: SNAP });
    await joined;
    const asked = s.surfaces();
    const q = ws.sent.at(-1);
    assert.deepEqual(q, { type: 'surfaces', id: q.id });
    const answer = { type: 'surfaces', id: q.id, scene_revision: 3, surfaces: [] };
    ws.receive(answer);
    assert.deepEqual(await asked, answer);
    const gone = s.surfaces();
    ws.receive({ type: 'error', id: ws.sent.at(-1).id, code: 'invalid', reason: 'no calculation surfaces: no object named Desk1' });
    await assert.rejects(gone, (e) => e.code === 'invalid' && /Desk1/.test(e.reason));
    assert.equal(s.pending.size, 0);
    assert.equal(s.listeners.get('error').length, 0, 'no listener left behind');
  } finally {
    globalThis.WebSocket = saved;
  }
});
