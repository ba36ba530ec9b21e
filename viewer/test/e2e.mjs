// End-to-end test of the viewer with the real server in a real browser (issue #5):
// starts `provis serve examples/office.wrl`, opens two pages in Debian's Chromium (WebGL on
// SwiftShader) as users Ana and Bob, and checks that
//   1. both join and show the office with its radiosity textures; Bob, second, starts beside
//      Ana's avatar, not inside it,
//   2. Bob sees Ana's avatar,
//   3. Bob selects the lamp by a click, and a lease Ana holds blocks him (his move is
//      refused, his object panel names her),
//   4. Ana drags the desk lamp (DeskLamp) with the gizmo's X handle (the mouse), then moves
//      it through the test hook (the same acquire/move/release orders), and Bob sees the
//      lamp at its new place and the lighting change (pixels of the lit desk region differ
//      between his screenshots before and after, above a threshold),
//   5. Bob receives Ana's chat line, typed in her chat panel; a 200-character unbroken line
//      wraps inside his chat panel; his lux legend shows in the lux view only; his Lux tool
//      (key L) pins the server's lux and cd/m² where he clicks the floor, and Esc clears it,
//   6. Ana undoes her move with Ctrl+Z (not while typing in the chat) and redoes it with
//      Ctrl+Shift+Z, both see the lamp go back and forth; Bob's Ctrl+Z with nothing to undo
//      is refused with a toast; Ana's history panel lists her changes, with her name, and
//      the scene of a past revision opens,
//   7. Bob walks with W in the walk mode and Ana sees his avatar follow,
//   8. Bob's connection drops (a close he did not ask for) while he is offline; Ana moves the
//      lamp meanwhile; Bob reconnects by himself, resumed (no snapshot), and shows the lamp
//      where Ana put it; then a drop that cannot resume (an epoch of another run) rebuilds
//      his scene from a snapshot,
//   9. Dana, a designer, restores a past revision from her history panel: she and Ana show
//      the lamp back there, the objects in the server's frames; the Expert (a 150 W budget,
//      --rules) passes in both panels, Dana adds a 300 W heater and both panels turn the
//      power rule red (300 W of 150 W, the heater outlined), Ana's click on the finding
//      selects and frames the heater, Dana removes it and the rule passes again,
//  9c. mechanisms: Dana places a desk and a desk lamp with her command line; Ana, a
//      participant, may not place but attaches the lamp's base to the desk's top (it lands
//      on the anchor); Dana moves the desk and Ana sees the lamp follow; Dana places a door
//      set and Ana opens its leaf 90° (Dana sees it turned; Ana may not move the door set;
//      120° is past the hinge's limit; first Ana drags the leaf with the mouse: Dana sees it
//      turn, and a drag past 90° stops at 90°, 9d); a viewer can do none of these edits; all
//      undone; a desk's link (#object=) opens a third page on it selected, #component= opens
//      the library on a page (9f); the library's rows have thumbnails and a row dragged into
//      the view shows a ghost (red over a wall) and is placed where dropped (9e); the
//      outliner's eye and padlock hide and lock an object in one view only (9g); the gizmo's
//      drag snaps a lamp's base onto a desk's top and offers to attach them (9h); a drawer
//      pulled out by the mouse slides, and stops at its limit (9i),
//  9j. the project's rules and figures: Dana gives the lamp 60 W (`/set`), saves a 50 W
//      budget in the rules pane (Ana reads it only) and both power rules turn red; rules
//      with a misspelt key are refused with their line; 40 W typed in the object panel
//      pass; back to the server's rules; `/duplicate` makes a copy Ana sees; a door set
//      goes in the south wall, a lamp under a desk is refused; all undone,
//  9k. calculation grids and false colour: with project rules naming Desk1 a task area, Dana's
//      G draws its grid and its surrounding's in the scene (a mesh of one quad per point,
//      isolines, the values in the cells) and the panel gives the server's Ē_m; her F shows
//      the luminance in cd/m² in false colour with its legend, and both go off again,
//  9a. the Constructeur: Dana opens the library panel, searches "lamp", opens the floor lamp's
//      documentation (its page in the panel's frame, titled with its name), places the floor
//      lamp by a click on the floor (she and Ana see `floor-lamp` standing on it, ±2 cm),
//      moves it with the command line (`/move floor-lamp by 0.5 0 0`: Ana sees it 0.5 m
//      further), selects it from the outliner (its panel links its component's page) and
//      undoes both on the command line; she adds a component folder of her own from the panel
//      (a copy of the desk lamp as e2e-lamp: the listing shows it); a viewer's library panel
//      has no place action,
//  10. Olga, an admin, protects the lamp with the object panel's editor (move: designers and
//      Dana); Ana sees the rule on its shade, inherited, and on the lamp, locked, gets no
//      gizmo, and her move is refused by her viewer and by the server; Olga clears it and
//      Ana may move again; then, while Ana drags the lamp with the gizmo, Olga keeps it to
//      herself (see: Olga) with the editor: Ana's viewer loses it (no node, no mesh, no
//      lease; her selection and drag end), her /api/scene lacks it, her order on it is
//      'unknown-object', Olga's moves of it reach her as `hidden` events with no revision
//      gap, and Olga still has it; Olga clears the rule and Ana gets the lamp back;
//      Ana's gizmo shrinks with the lamp near the edge of her view, and grows back,
//  11. a viewer-role user cannot move anything, then signs out, and the page says that
//      only invited users come in,
//  12. the store's second project (the Cornell box, `box`) opens at /p/box/ (/p/box is
//      redirected), loads and is lit with every URL under /p/box/, the project switcher
//      lists both and its link opens /p/office/; an invitation on the box only lands there,
//  13. on a server without a store (--ephemeral), the history panel says there is none and
//      there is no project switcher.
// Exit status 0 when all hold; otherwise 1 with a message saying which failed.
//
// Environment: PROVIS_BIN (default target/debug/provis), E2E_ACCURACY (the server's
// --accuracy, default 0.01), CHROMIUM (default
// /usr/bin/chromium), PROVIS_URL (use a running server instead of starting one; for
// development), E2E_TIMEOUT_S (overall, default 1200), E2E_OUTPUT (screenshots, default
// viewer/test/output).
import { execFileSync, spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';
import { decodePng } from './png.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const repo = path.resolve(here, '..', '..');
const bin = process.env.PROVIS_BIN || path.join(repo, 'target', 'debug', 'provis');
const chromiumPath = process.env.CHROMIUM || '/usr/bin/chromium';
const outDir = process.env.E2E_OUTPUT || path.join(here, 'output');
const overallTimeout = Number(process.env.E2E_TIMEOUT_S || 1200) * 1000;
const sceneFile = path.join(repo, 'examples', 'office.wrl');
const boxFile = path.join(repo, 'examples', 'cornell-box.wrl');
const OFFICE = 'office'; // the default project: the scene file's name
const BOX = 'box'; // the second project of the store

const LAMP = 'DeskLamp';
const LAMP_TO = [2.6, 0.75, 1.75]; // on Desk1 (top at y = 0.75, x 1.45–2.95, z 1.2–2.0)
const LAMP_AWAY = [2.2, 0.75, 1.35]; // where Ana puts it while Bob is disconnected
const LAMP_SNAP = [1.9, 0.75, 1.6]; // … and while his reconnection cannot resume
const DESK_TOP = 'Desk1/Top';
// Bob looks down at Desk1 from the side.
const BOB_EYE = [2.2, 2.3, 3.4];
const BOB_TARGET = [2.2, 0.75, 1.6];
const ANA_EYE = [1.2, 1.7, 2.7];
// The Lux tool's spot: the office's carpet between the ceiling panels, clear of desks and
// chairs, seen from above it.
const LUX_SPOT = [3.3, 0, 2.5];
const LUX_EYE = [3.3, 1.8, 4.2];
// Mean absolute luma difference (0–255) over the lit region, outside the lamp's own
// footprint, that counts as "the lighting changed".
const MIN_MEAN_DIFFERENCE = 0.5;
const CHAT = 'la lampe est trop basse';
const MIN_MESHES = Number(process.env.E2E_MIN_MESHES || 10); // the office has dozens
// The lighting engine's ε: 0.01 (coarser than the default 0.003) keeps the debug build's
// solves to seconds and gives one converged stage per change (viewer/SERVER_API.md).
const ACCURACY = process.env.E2E_ACCURACY || '0.01';
// The Expert's rules of the run (`provis serve --rules`): the office draws nothing, so a
// 150 W budget passes until a 300 W heater comes (on the floor, clear of everything).
const RULES = 'power-budget.limit_w = 150\n';
const HEATER = 'Heater';
const HEATER_TREE = `#VRML V2.0 utf8
DEF Heater Transform { translation 3.0 0.2 4.5 children [
  WorldInfo { info [ "provis:power-w=300" ] }
  Shape { appearance Appearance { material Material { diffuseColor 0.8 0.3 0.2 } } geometry Box { size 0.6 0.4 0.2 } } ] }
`;

const started = Date.now();
let dataDir = null;
const servers = []; // every server started
let browser = null;
const pages = [];
const serverLogs = []; // each server's output

class TestFailure extends Error {}

function fail(message) {
  throw new TestFailure(message);
}

function log(message) {
  console.log(`e2e [${((Date.now() - started) / 1000).toFixed(1)} s] ${message}`);
}

/**
 * Starts `provis serve` on the office with the run's store (made once; the second project is
 * imported into it first) or in memory (`--ephemeral`); resolves with its URL.
 */
function startServer({ ephemeral = false } = {}) {
  if (!fs.existsSync(bin)) fail(`no provis binary at ${bin} (build it: cargo build -p provis)`);
  return new Promise((resolve, reject) => {
    // A store of its own: the run starts from the scene file, and leaves nothing behind.
    if (!ephemeral && !dataDir) dataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'provis-e2e-'));
    // --viewer: this checkout's viewer, whatever the binary was built from.
    const store = ephemeral ? ['--ephemeral'] : ['--data', dataDir];
    const rules = path.join(fs.mkdtempSync(path.join(os.tmpdir(), 'provis-e2e-rules-')), 'rules.toml');
    fs.writeFileSync(rules, RULES);
    const server = spawn(bin, ['serve', sceneFile, '--addr', '127.0.0.1:0', '--accuracy', ACCURACY, ...store, '--rules', rules, '--viewer', path.join(repo, 'viewer')], { cwd: repo, stdio: ['ignore', 'pipe', 'pipe'] });
    servers.push(server);
    const serverLog = [];
    serverLogs.push(serverLog);
    let found = false;
    const timer = setTimeout(() => {
      if (!found) reject(new TestFailure(`the server printed no URL within 60 s:\n${serverLog.join('')}`));
    }, 60000);
    const onData = (chunk) => {
      const text = chunk.toString();
      serverLog.push(text);
      const m = !found && serverLog.join('').match(/https?:\/\/(?:127\.0\.0\.1|localhost|\[::1\]|0\.0\.0\.0):(\d+)/);
      if (m) {
        found = true;
        clearTimeout(timer);
        resolve(`http://127.0.0.1:${m[1]}`);
      }
    };
    server.stdout.on('data', onData);
    server.stderr.on('data', onData);
    server.on('exit', (code, signal) => {
      if (!found) {
        clearTimeout(timer);
        reject(new TestFailure(`the server exited (code ${code}, signal ${signal}) before printing its URL:\n${serverLog.join('')}`));
      }
    });
  });
}

/** Stops a server this test started (SIGTERM, then SIGKILL after 3 s). */
async function stopServer(server) {
  if (server.exitCode !== null || server.signalCode !== null) return;
  server.kill('SIGTERM');
  await new Promise((r) => {
    const t = setTimeout(() => {
      server.kill('SIGKILL');
      r();
    }, 3000);
    server.on('exit', () => {
      clearTimeout(t);
      r();
    });
  });
}

/** Puts a second project into the run's store (`provis import`; the server serves it at /p/NAME/). */
function importProject(project, scene) {
  if (!dataDir) dataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'provis-e2e-'));
  try {
    execFileSync(bin, ['import', '--data', dataDir, scene, '--project', project], { encoding: 'utf8', stdio: ['ignore', 'pipe', 'pipe'] });
  } catch (e) {
    fail(`provis import ${project} failed: ${e.stderr || e.message}`);
  }
  log(`project '${project}' imported from ${path.relative(repo, scene)}`);
}

/**
 * A user in a browser of their own (a context: their own cookies). On the server this test
 * started, they sign in as a real user would: an invitation link made by
 * `provis user invite --role ROLE` (`--project P`: on that project only, and the sign-in
 * lands on its `/p/P/`), the form, a name; the session cookie then carries who they are.
 * Against PROVIS_URL (a server started `--open`), they join by name.
 */
async function openUser(base, name, role, invite = dataDir != null, { project = null } = {}) {
  const context = await browser.newContext({ viewport: { width: 1024, height: 700 } });
  const page = await context.newPage();
  pages.push(page);
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));
  page.on('console', (m) => {
    // ERR_INTERNET_DISCONNECTED: the reconnection attempts while the test keeps Bob offline.
    if (m.type() === 'error' && !/favicon|Failed to load resource|ERR_INTERNET_DISCONNECTED/.test(m.text())) errors.push(m.text());
  });
  page.userErrors = errors;
  if (invite) {
    const only = project ? ['--project', project] : [];
    const out = execFileSync(bin, ['user', 'invite', '--role', role || 'participant', ...only, '--data', dataDir, '--url', base], { encoding: 'utf8' });
    const link = out.trim().split('\n').pop();
    if (!link.startsWith(`${base}/invite/`)) fail(`provis user invite printed no link: ${out}`);
    await page.goto(link);
    await page.fill('input[name=name]', name);
    const landing = project ? `${base}/p/${project}/` : `${base}/`;
    await Promise.all([page.waitForURL(landing).catch(() => fail(`${name}'s sign-in did not land on ${landing} (at ${page.url()})`)), page.click('button')]);
    const cookies = await context.cookies();
    const session = cookies.find((c) => c.name === 'provis_session');
    if (!session || !session.httpOnly || session.sameSite !== 'Strict') fail(`${name}'s session cookie is missing or unsafe: ${JSON.stringify(cookies)}`);
    if (await page.evaluate(() => document.cookie.includes('provis_session'))) fail('the session cookie is readable by scripts');
  } else {
    await page.goto(`${base}/?name=${encodeURIComponent(name)}${role ? `&role=${role}` : ''}`);
  }
  await waitReady(page, name);
  return page;
}

/** Waits until `name`'s viewer joined and loaded its scene (after a navigation too). */
async function waitReady(page, name) {
  try {
    await page.waitForFunction(() => window.provis && (window.provis.ready || window.provis.failed), null, { timeout: 60000 });
  } catch {
    fail(`${name}'s viewer did not get ready in 60 s at ${page.url()} (page errors: ${page.userErrors.join(' | ') || 'none'})`);
  }
  const failed = await page.evaluate(() => window.provis.failed || null);
  if (failed) fail(`${name}'s viewer could not join at ${page.url()}: ${failed}`);
}

/**
 * Checks that `who`'s page had no errors, and closes it: every page renders all the time
 * (SwiftShader, on the CPU), so one no longer needed only slows the others down.
 */
async function closeUser(page, who) {
  if (page.userErrors.length) fail(`${who}'s page had errors: ${page.userErrors.join(' | ')}`);
  pages.splice(pages.indexOf(page), 1);
  await page.context().close();
}

/** Waits until every texture the session announced is displayed, and the lighting has settled. */
async function waitForLighting(page, who, minSceneRevision, timeoutMs) {
  try {
    await page.waitForFunction(
      (min) => {
        const p = window.provis;
        const s = p.state;
        const names = Object.keys(s.textures);
        const shown = names.length > 0 && names.every((n) => (p.textureVersions[n] ?? -1) >= s.textures[n]);
        const l = p.lighting;
        if (l && l.state === 'failed') return true;
        // A final solution: converged, or stopped at the iteration limit. (`budget` is the
        // anytime delivery of the best so far while refinement goes on; `converging` a
        // solve under way.)
        const settled = l && (l.state === 'converged' || l.state === 'not-converged') && l.scene_revision >= min;
        return shown && settled;
      },
      minSceneRevision,
      { timeout: timeoutMs, polling: 250 },
    );
  } catch {
    const state = await page.evaluate(() => ({ lighting: window.provis.lighting, textures: window.provis.state.textures, shown: window.provis.textureVersions }));
    fail(`${who}: the lighting of scene revision ${minSceneRevision} was not shown within ${timeoutMs / 1000} s: ${JSON.stringify(state).slice(0, 800)}`);
  }
  const l = await page.evaluate(() => window.provis.lighting);
  if (l.state === 'failed') fail(`${who}: the lighting failed: ${l.message}`);
  return l;
}

async function screenshot(page, file) {
  await page.evaluate(() => window.provis.frame());
  await page.evaluate(() => window.provis.frame());
  const png = await page.screenshot({ path: path.join(outDir, file) });
  return decodePng(png);
}

/** Mean absolute luma difference inside `rect`, outside every rectangle of `holes`. */
function meanDifference(a, b, rect, holes) {
  if (a.width !== b.width || a.height !== b.height) fail('screenshots of different sizes');
  const x0 = Math.max(0, Math.floor(rect.x));
  const y0 = Math.max(0, Math.floor(rect.y));
  const x1 = Math.min(a.width, Math.ceil(rect.x + rect.width));
  const y1 = Math.min(a.height, Math.ceil(rect.y + rect.height));
  let sum = 0;
  let n = 0;
  let changed = 0;
  for (let y = y0; y < y1; y++) {
    for (let x = x0; x < x1; x++) {
      if (holes.some((h) => x >= h.x && x < h.x + h.width && y >= h.y && y < h.y + h.height)) continue;
      const o = (y * a.width + x) * 4;
      const la = 0.2126 * a.rgba[o] + 0.7152 * a.rgba[o + 1] + 0.0722 * a.rgba[o + 2];
      const lb = 0.2126 * b.rgba[o] + 0.7152 * b.rgba[o + 1] + 0.0722 * b.rgba[o + 2];
      const d = Math.abs(la - lb);
      sum += d;
      if (d > 2) changed++;
      n++;
    }
  }
  if (n < 100) fail(`the lit region has only ${n} pixels outside the lamp (rect ${JSON.stringify(rect)})`);
  return { mean: sum / n, changed: changed / n, pixels: n };
}

function grow(r, px) {
  return r ? { x: r.x - px, y: r.y - px, width: r.width + 2 * px, height: r.height + 2 * px } : null;
}

function near(a, b, eps) {
  return a && b && a.length === b.length && a.every((v, i) => Math.abs(v - b[i]) <= eps);
}

/**
 * Puts `who`'s pointer on the X handle of the gizmo on `name` (searched along the object's X
 * axis on screen); resolves with where it is and a 12-pixel step along that axis.
 */
async function xHandle(page, who, name) {
  const [o, ox] = await page.evaluate((n) => {
    const p = window.provis.pivotPosition(n);
    return [window.provis.project(p), window.provis.project([p[0] + 0.3, p[1], p[2]])];
  }, name);
  const dir = [ox[0] - o[0], ox[1] - o[1]];
  const len = Math.hypot(dir[0], dir[1]);
  for (let t = 8; t <= 160; t += 4) {
    const at = [o[0] + (dir[0] / len) * t, o[1] + (dir[1] / len) * t];
    await page.mouse.move(at[0], at[1]);
    if ((await page.evaluate(() => window.provis.gizmo.axis)) === 'X') return { grip: at, step: [(dir[0] / len) * 12, (dir[1] / len) * 12] };
  }
  fail(`${who}'s pointer found no X handle on the gizmo along ${name}'s X axis`);
}

/** Waits until `who` shows `name` at the local translation `to`. */
async function waitForPosition(page, who, name, to, what, timeout = 10000) {
  try {
    await page.waitForFunction(([n, p]) => {
      const q = window.provis.objectPosition(n);
      return q && q.every((v, i) => Math.abs(v - p[i]) < 1e-4);
    }, [name, to], { timeout });
  } catch {
    fail(`${who} does not show ${name} at ${JSON.stringify(to)} ${what} (shows ${JSON.stringify(await page.evaluate((n) => window.provis.objectPosition(n), name))})`);
  }
}

/**
 * 9a. The Constructeur (one step, self-contained: it leaves the scene as it found it). Dana, a
 * designer, opens the library panel and searches "lamp"; the floor lamp's documentation loads
 * in the panel's frame; she places the floor lamp by a click on the floor, and she and Ana see
 * the new `floor-lamp` standing on the floor (its origin and its lowest point at the floor's
 * top, ±2 cm); her command line's `move floor-lamp by 0.5 0 0` moves it 0.5 m along X for
 * Ana too; two `undo` lines take both back. A viewer's library panel offers no place action,
 * and says why.
 */
async function constructeurStep(base, dana, ana) {
  const FLOOR_LAMP = 'floor-lamp';
  const FLOOR_SPOT = [1.0, 0, 3.0]; // the office's floor (y = 0), clear of furniture and walls
  await dana.click('#library-toggle');
  await dana.waitForFunction(() => window.provis.library.state === 'ok', null, { timeout: 10000 }).catch(async () => fail(`Dana's library panel did not load: ${JSON.stringify(await dana.evaluate(() => window.provis.library))}`));
  await dana.fill('#library-panel input[type=search]', 'lamp');
  const found = await dana.evaluate(() => window.provis.library);
  const ids = found.rows.map((r) => r.id);
  if (!ids.includes(FLOOR_LAMP) || !found.rows.every((r) => /lamp/i.test(`${r.id} ${r.name}`)) || ids.includes('desk-1600')) fail(`Dana's library search for "lamp": ${JSON.stringify(ids)}`);
  const row = found.rows.find((r) => r.id === FLOOR_LAMP);
  if (row.mass !== '6 kg' || row.power !== '30 W' || row.flux !== '3500 lm') fail(`the floor lamp's row: ${JSON.stringify(row)}`);
  if (!found.canPlace) fail(`Dana, a designer, has no place action: ${found.why}`);
  // Its documentation, in the panel's frame.
  await dana.click(`#library-panel tr[data-component="${FLOOR_LAMP}"] button.doc`);
  const frame = await (await dana.waitForSelector('#library-panel .library-docs:not([hidden]) iframe', { timeout: 10000 })).contentFrame();
  await dana.waitForFunction(() => window.provis.library.docsOf === 'floor-lamp', null, { timeout: 10000 });
  await frame.waitForLoadState('load');
  await frame.waitForFunction(() => document.title && document.title.length > 0, null, { timeout: 10000 }).catch(() => fail(`the floor lamp's documentation did not load in the frame (at ${frame.url()})`));
  const docTitle = await frame.title();
  if (docTitle !== row.name || !frame.url().endsWith(`/docs/component/${FLOOR_LAMP}/`)) fail(`the floor lamp's documentation frame: '${docTitle}' at ${frame.url()}`);
  await screenshot(dana, 'dana-library.png');
  log(`Dana's library: "lamp" finds ${ids.join(', ')}; the floor lamp's page '${docTitle}' loads in the panel`);

  // Place it by a click on the floor, seen from above.
  await dana.evaluate(([eye, at]) => window.provis.setCamera(eye, at), [[1.0, 2.2, 4.6], FLOOR_SPOT]);
  await dana.evaluate(() => window.provis.frame());
  await dana.click(`#library-panel tr[data-component="${FLOOR_LAMP}"] button.place`);
  if ((await dana.evaluate(() => window.provis.placement.armed)) !== FLOOR_LAMP) fail("Dana's place action armed no placement");
  const spot = await dana.evaluate((p) => window.provis.project(p), FLOOR_SPOT);
  await dana.mouse.click(spot[0], spot[1]);
  await dana.waitForFunction(() => window.provis.placement.last, null, { timeout: 15000 }).catch(() => fail("Dana's click on the floor placed nothing"));
  const placed = await dana.evaluate(() => window.provis.placement.last);
  if (placed.refused) fail(`Dana's placement on the floor was refused: ${placed.refused}`);
  if (placed.surface !== 'Floor' || placed.parent !== 'world' || !near(placed.at, FLOOR_SPOT, 0.05)) fail(`Dana's placement: ${JSON.stringify(placed)}`);
  const standing = {};
  for (const [who, page] of [['Dana', dana], ['Ana', ana]]) {
    await page.waitForFunction((n) => window.provis.world.nodes.has(n) && !window.provis.world.boundsOf(n).isEmpty(), FLOOR_LAMP, { timeout: 20000 }).catch(() => fail(`${who} does not see the placed ${FLOOR_LAMP}`));
    const at = await page.evaluate((n) => {
      const b = window.provis.world.boundsOf(n);
      return { pivot: window.provis.pivotPosition(n), bottom: b.min.y, top: b.max.y };
    }, FLOOR_LAMP);
    if (Math.abs(at.pivot[1] - FLOOR_SPOT[1]) > 0.02 || Math.abs(at.bottom - FLOOR_SPOT[1]) > 0.02 || Math.abs(at.pivot[0] - FLOOR_SPOT[0]) > 0.05 || Math.abs(at.pivot[2] - FLOOR_SPOT[2]) > 0.05) fail(`${who} sees ${FLOOR_LAMP} off the floor: ${JSON.stringify(at)}`);
    standing[who] = at;
  }
  log(`Dana placed ${FLOOR_LAMP} by a click on the floor: both see it at ${JSON.stringify(standing.Ana.pivot.map((v) => +v.toFixed(3)))}, from y ${standing.Ana.bottom.toFixed(3)} to ${standing.Ana.top.toFixed(2)}`);

  // The command line: `/`, a move by 0.5 m along X, Enter.
  await dana.mouse.move(spot[0], spot[1] - 200); // off the lamp: the keys go to the page
  await dana.keyboard.press('/');
  await dana.waitForFunction(() => window.provis.commandLine.open && document.activeElement?.id === 'command-input', null, { timeout: 5000 }).catch(() => fail("Dana's '/' did not open the command line"));
  await dana.keyboard.type(`move ${FLOOR_LAMP} by 0.5 0 0`);
  await dana.keyboard.press('Enter');
  await dana.waitForFunction(() => window.provis.commandLine.log.length > 0, null, { timeout: 15000 }).catch(() => fail("Dana's command line ran nothing"));
  const ran = await dana.evaluate(() => window.provis.commandLine.log.at(-1));
  if (!ran.ok) fail(`Dana's command '${ran.line}' failed: ${ran.message}`);
  const movedTo = [standing.Ana.pivot[0] + 0.5, standing.Ana.pivot[1], standing.Ana.pivot[2]];
  await ana.waitForFunction(([n, p]) => {
    const q = window.provis.pivotPosition(n);
    return q && q.every((v, i) => Math.abs(v - p[i]) < 1e-3);
  }, [FLOOR_LAMP, movedTo], { timeout: 10000 }).catch(async () => fail(`Ana does not see ${FLOOR_LAMP} 0.5 m further (at ${JSON.stringify(await ana.evaluate((n) => window.provis.pivotPosition(n), FLOOR_LAMP))}, expected ${JSON.stringify(movedTo)})`));
  await screenshot(dana, 'dana-placed.png');
  log(`Dana's command line moved ${FLOOR_LAMP} by 0.5 m: Ana sees it at ${JSON.stringify(movedTo.map((v) => +v.toFixed(3)))}`);

  // The outliner finds it by name; a click on its row selects it in the view, whose object
  // panel links its component's page and shows its world position in the typed values.
  await dana.evaluate(() => window.provis.showOutliner(true));
  await dana.fill('#outliner-panel input[type=search]', FLOOR_LAMP);
  await dana.click(`#outliner-panel .row[data-object="${FLOOR_LAMP}"]`);
  await dana.waitForFunction((n) => window.provis.state.selected === n && window.provis.outliner.rows.some((r) => r.name === n && r.selected), FLOOR_LAMP, { timeout: 5000 }).catch(async () => fail(`Dana's outliner row did not select ${FLOOR_LAMP}: ${JSON.stringify(await dana.evaluate(() => ({ selected: window.provis.state.selected, rows: window.provis.outliner.rows })))}`));
  await dana.waitForSelector('#object-docs a', { timeout: 5000 }).catch(() => fail(`no documentation link in Dana's object panel for ${FLOOR_LAMP}`));
  const panel = await dana.evaluate(() => ({ docs: document.querySelector('#object-docs a').getAttribute('href'), x: document.querySelector('#object-place input[name=x]').value }));
  if (!panel.docs.endsWith(`docs/component/${FLOOR_LAMP}/`) || Number(panel.x) !== +movedTo[0].toFixed(3)) fail(`Dana's object panel for ${FLOOR_LAMP}: ${JSON.stringify(panel)}`);
  await dana.evaluate(() => window.provis.showOutliner(false));
  await dana.evaluate(() => window.provis.select(null));
  await dana.focus('#command-input');
  log(`Dana's outliner selected ${FLOOR_LAMP}: its panel links ${panel.docs} and shows x ${panel.x}`);

  // Two undos on the command line take the move and the placement back.
  for (const line of ['undo', 'undo']) {
    const n = await dana.evaluate(() => window.provis.commandLine.log.length);
    await dana.keyboard.type(line);
    await dana.keyboard.press('Enter');
    await dana.waitForFunction((k) => window.provis.commandLine.log.length > k, n, { timeout: 15000 });
    const r = await dana.evaluate(() => window.provis.commandLine.log.at(-1));
    if (!r.ok) fail(`Dana's '${line}' failed: ${r.message}`);
  }
  for (const [who, page] of [['Dana', dana], ['Ana', ana]]) {
    await page.waitForFunction((n) => !window.provis.world.nodes.has(n), FLOOR_LAMP, { timeout: 10000 }).catch(() => fail(`${who} still sees ${FLOOR_LAMP} after Dana's two undos`));
  }
  await dana.keyboard.press('Escape');
  if (await dana.evaluate(() => window.provis.commandLine.open)) fail("Esc did not close Dana's command line");
  await dana.evaluate(() => window.provis.showLibrary(false));
  log(`Dana's command line undid the move and the placement: ${FLOOR_LAMP} is gone for both`);

  // A component folder of her own, added from the panel (POST api/library): a copy of the
  // desk lamp under another id; the listing shows it at once.
  const own = path.join(fs.mkdtempSync(path.join(os.tmpdir(), 'provis-e2e-upload-')), 'e2e-lamp');
  fs.mkdirSync(own);
  const lampDir = path.join(repo, 'library', 'desk-lamp');
  fs.writeFileSync(path.join(own, 'component.toml'), fs.readFileSync(path.join(lampDir, 'component.toml'), 'utf8').replace('id = "desk-lamp"', 'id = "e2e-lamp"').replace('model = "desk-lamp.wrl"', 'model = "e2e-lamp.wrl"'));
  fs.writeFileSync(path.join(own, 'e2e-lamp.wrl'), fs.readFileSync(path.join(lampDir, 'desk-lamp.wrl'), 'utf8').replace('provis:component=desk-lamp', 'provis:component=e2e-lamp'));
  fs.copyFileSync(path.join(lampDir, 'README.md'), path.join(own, 'README.md'));
  fs.copyFileSync(path.join(lampDir, 'desk-lamp.ies'), path.join(own, 'desk-lamp.ies'));
  await dana.evaluate(() => window.provis.showLibrary(true));
  await dana.setInputFiles('#library-panel .library-upload input[type=file]', own);
  await dana.waitForFunction(() => window.provis.library.state === 'ok' && window.provis.library.components.some((c) => c.id === 'e2e-lamp'), null, { timeout: 20000 }).catch(async () => fail(`Dana's upload of e2e-lamp did not reach the listing: ${await dana.evaluate(() => window.provis.library.uploadMessage)}`));
  await dana.evaluate(() => window.provis.showLibrary(false));
  log(`Dana added a component folder of her own from the panel: '${await dana.evaluate(() => window.provis.library.uploadMessage)}'`);

  // A viewer's panel lists the components, with no place action, and says why.
  const vic = await openUser(base, 'Vic', 'viewer');
  await vic.evaluate(() => window.provis.showLibrary(true));
  await vic.waitForFunction(() => window.provis.library.state === 'ok' && window.provis.library.rows.length > 0, null, { timeout: 10000 }).catch(() => fail("Vic's library panel did not load"));
  const vicLibrary = await vic.evaluate(() => ({ ...window.provis.library, places: document.querySelectorAll('#library-panel button.place').length, docs: document.querySelectorAll('#library-panel button.doc').length }));
  if (vicLibrary.canPlace || vicLibrary.places || !vicLibrary.docs || !/viewer/.test(vicLibrary.why)) fail(`a viewer's library panel: ${JSON.stringify({ canPlace: vicLibrary.canPlace, places: vicLibrary.places, docs: vicLibrary.docs, why: vicLibrary.why })}`);
  log(`a viewer's library panel lists ${vicLibrary.rows.length} components with no place action: '${vicLibrary.why}'`);
  await closeUser(vic, 'Vic');
}

/**
 * 9c. Mechanisms (issue #24's two users): Dana places a desk and a desk lamp from the library
 * with her command line; Ana, a participant, may not place but attaches the lamp's base to
 * the desk's top (the lamp lands on the anchor); Dana moves the desk and Ana sees the lamp
 * follow; Dana places a door set and Ana opens its leaf 90° (a participant operates the
 * building's door, though she may not move the door set; Dana sees it turned; 120° is past
 * the hinge's limit); a viewer can do none of these edits; everything is undone.
 */
async function mechanismStep(base, dana, ana) {
  const DESK = 'desk-1600';
  const DESK_LAMP = 'desk-lamp';
  const DOOR = 'door-900';
  const DESK_AT = [1.2, 0, 3.3];
  const cmd = async (page, who, line, ok = true) => {
    const r = await page.evaluate((l) => window.provis.command(l), line);
    if (Boolean(r.ok) !== ok) fail(`${who}'s '/${line}' ${ok ? 'failed' : 'was not refused'}: ${r.message}`);
    return r;
  };
  const near3 = (a, b, tol) => a && b && a.every((v, i) => Math.abs(v - b[i]) <= tol);
  const waitPivot = async (page, who, name, at, tol, what) => {
    await page
      .waitForFunction(([n, p, t]) => {
        const q = window.provis.pivotPosition(n);
        return q && q.every((v, i) => Math.abs(v - p[i]) <= t);
      }, [name, at, tol], { timeout: 15000 })
      .catch(async () => fail(`${who} does not see ${name} ${what}: at ${JSON.stringify(await page.evaluate((n) => window.provis.pivotPosition(n), name))}, expected ${JSON.stringify(at)}`));
  };

  await cmd(dana, 'Dana', `place ${DESK} on Floor at ${DESK_AT.join(' ')}`);
  await waitPivot(ana, 'Ana', DESK, DESK_AT, 0.02, 'on the floor');
  // (Its meshes come with the scene Dana's viewer loads next: the lamp's ray needs them.)
  await dana.waitForFunction((n) => window.provis.world.nodes.has(n) && !window.provis.world.boundsOf(n).isEmpty(), DESK, { timeout: 20000 }).catch(() => fail(`Dana's viewer has no meshes of ${DESK}`));
  await linkStep(base, dana, DESK);
  await cmd(dana, 'Dana', `place ${DESK_LAMP} on ${DESK} at ${DESK_AT.join(' ')}`);
  await cmd(ana, 'Ana', `place floor-lamp on Floor at 4 0 1`, false); // placing is assembling
  // Ana attaches the lamp's base to the desk's top: it lands on the anchor (0.75 m up).
  await cmd(ana, 'Ana', `attach ${DESK_LAMP}.base to ${DESK}.top`);
  const onTop = [DESK_AT[0], 0.75, DESK_AT[2]];
  for (const [who, page] of [['Ana', ana], ['Dana', dana]]) await waitPivot(page, who, DESK_LAMP, onTop, 0.01, "on the desk's top");
  const joint = await dana.evaluate((n) => window.provis.session.objects.get(n)?.joint ?? null, DESK_LAMP);
  if (!joint || joint.kind !== 'fixed' || joint.anchor !== 'top') fail(`the lamp's link in Dana's viewer: ${JSON.stringify(joint)}`);
  log(`Ana attached ${DESK_LAMP} to ${DESK}'s top: both see it at ${JSON.stringify(onTop)} (${joint.kind} link)`);
  // Dana moves the desk: the lamp follows.
  await cmd(dana, 'Dana', `move ${DESK} by 0.5 0 0`);
  const followed = [onTop[0] + 0.5, onTop[1], onTop[2]];
  await waitPivot(ana, 'Ana', DESK_LAMP, followed, 1e-3, 'follow the desk');
  log(`Dana moved ${DESK} by 0.5 m: Ana sees the lamp follow to ${JSON.stringify(followed)}`);

  // The door set: its leaf opens 90°, no further; a participant may not open it.
  await cmd(dana, 'Dana', `place ${DOOR} on Floor at 3.2 0 4.3`);
  await ana.waitForFunction((d) => window.provis.world.nodes.has(d), DOOR, { timeout: 15000 }).catch(() => fail(`Ana does not see ${DOOR}`));
  const leaf = await dana.evaluate((d) => {
    const s = window.provis.session;
    const under = (n) => {
      for (let o = s.objects.get(n); o; o = s.objects.get(o.parent)) if (o.name === d) return true;
      return false;
    };
    return [...s.objects.values()].find((o) => o.joint?.kind === 'hinge' && under(o.name))?.name ?? null;
  }, DOOR);
  if (!leaf) fail(`no hinged leaf under ${DOOR} in Dana's viewer`);
  // Ana, a participant, may not move the door set (structure) but opens its leaf.
  const refusedAna = await cmd(ana, 'Ana', `move ${DOOR} by 0.2 0 0`, false);
  await driveStep(dana, ana, leaf);
  await cmd(ana, 'Ana', `open ${leaf} 90`);
  // Dana sees it turned: the leaf's X axis across the door set's.
  await dana
    .waitForFunction(([l, d]) => {
      const w = window.provis.world;
      const o = window.provis.session.objects.get(l);
      const a = w.nodes.get(l)?.pivot.matrixWorld.elements;
      const b = w.nodes.get(d)?.pivot.matrixWorld.elements;
      if (!o || o.joint?.value !== 90 || !a || !b) return false;
      const ax = [a[0], a[1], a[2]];
      const bx = [b[0], b[1], b[2]];
      const dot = (ax[0] * bx[0] + ax[1] * bx[1] + ax[2] * bx[2]) / Math.hypot(...ax) / Math.hypot(...bx);
      return Math.abs(dot) < 0.02;
    }, [leaf, DOOR], { timeout: 15000 })
    .catch(async () => fail(`Dana does not see ${leaf} open at 90°: ${JSON.stringify(await dana.evaluate((l) => window.provis.session.objects.get(l), leaf))}`));
  const past = await cmd(ana, 'Ana', `open ${leaf} 120`, false);
  if (!/90/.test(past.message)) fail(`the refusal past the hinge names no limit: ${past.message}`);
  await screenshot(dana, 'dana-mechanisms.png');
  log(`Ana opened ${leaf} 90° and Dana sees it turned; 120° refused: '${past.message}'; moving the door set: '${refusedAna.message}'`);

  // A viewer can do none of these edits.
  const val = await openUser(base, 'Val', 'viewer');
  await val.waitForFunction((d) => window.provis.world.nodes.has(d), DESK, { timeout: 20000 }).catch(() => fail(`Val does not see ${DESK}`));
  for (const line of [`open ${leaf} 45`, `detach ${DESK_LAMP}`, `attach ${DESK_LAMP} to ${DOOR}`, `move ${DESK} by 1 0 0`, `place ${DESK} on Floor at 4 0 1`]) {
    const r = await val.evaluate((l) => window.provis.command(l), line);
    if (r.ok) fail(`Val, a viewer, did '/${line}'`);
  }
  // Nor drive the leaf by dragging it: the server's refusal is shown, the leaf stays.
  await val.waitForFunction((l) => window.provis.world.nodes.has(l) && !window.provis.world.boundsOf(l).isEmpty(), leaf, { timeout: 20000 }).catch(() => fail(`Val has no meshes of ${leaf}`));
  const valAim = await aimAtLeaf(val, 'Val', leaf);
  const before = await dana.evaluate((l) => window.provis.session.objects.get(l).joint.value, leaf);
  await val.mouse.move(valAim.grab[0], valAim.grab[1]);
  await val.mouse.down();
  for (const deg of [-20, -40]) {
    const [x, y] = await val.evaluate((p) => window.provis.project(p), valAim.turned(deg));
    await val.mouse.move(x, y);
  }
  await val.mouse.up();
  await val.waitForFunction(() => window.provis.mechanism.last?.refused, null, { timeout: 10000 }).catch(async () => fail(`Val's drag of ${leaf} was not refused: ${JSON.stringify(await val.evaluate(() => window.provis.mechanism))}`));
  const valDrive = await val.evaluate(() => window.provis.mechanism);
  if (!/viewer|cannot|may not/i.test(valDrive.last.refused) || !valDrive.hint?.includes(valDrive.last.refused) || valDrive.accepted !== 0) fail(`Val's refused drive: ${JSON.stringify(valDrive)}`);
  if ((await dana.evaluate((l) => window.provis.session.objects.get(l).joint.value, leaf)) !== before) fail(`Val's refused drag moved ${leaf}`);
  log(`Val, a viewer, can open, attach, detach, move and place nothing; her drag on ${leaf} is refused: '${valDrive.last.refused}'`);
  await closeUser(val, 'Val');

  // Undone: Ana's opening and link, then Dana's door, move and placements.
  for (let k = 0; k < 2; k++) await cmd(ana, 'Ana', 'undo');
  for (let k = 0; k < 4; k++) await cmd(dana, 'Dana', 'undo');
  for (const [who, page] of [['Ana', ana], ['Dana', dana]]) {
    await page.waitForFunction(([a, b]) => !window.provis.world.nodes.has(a) && !window.provis.world.nodes.has(b), [DESK, DOOR], { timeout: 15000 }).catch(() => fail(`${who} still sees the desk or the door after the undos`));
  }
  log('the link, the door, the move and the placements are undone for both');
}

/**

 * 9j. The project's rules and a component's figures: Dana gives the desk lamp 60 W with her
 * command line; both see the figure in the snapshot's objects; Ana, a participant, reads the
 * rules pane but cannot edit it; Dana saves a 50 W budget there and both panels turn the
 * power rule red (60 W of 50 W); rules that do not parse are refused with their line and the
 * budget stays; Dana types 40 W in the object panel and the rule passes; "Use the server's"
 * brings the 150 W back; Dana duplicates the lamp beside itself (Ana sees the copy); all is
 * undone.
 */
async function rulesStep(dana, ana) {
  const cmd = async (page, who, line, ok = true) => {
    const r = await page.evaluate((l) => window.provis.command(l), line);
    if (Boolean(r.ok) !== ok) fail(`${who}'s '/${line}' ${ok ? 'failed' : 'was not refused'}: ${r.message}`);
    return r;
  };
  const power = (page) => page.evaluate(() => window.provis.expert.rows.find((r) => r.rule === 'power-budget') || null);
  const waitPower = async (page, who, want, what) => {
    await page
      .waitForFunction((w) => {
        const row = window.provis.expert.rows.find((r) => r.rule === 'power-budget');
        return row && (w === 'pass' ? row.state === 'pass' : row.state === 'fail' && row.text === w);
      }, want, { timeout: 20000 })
      .catch(async () => fail(`${who}'s power rule is not '${want}' ${what}: ${JSON.stringify(await power(page))}`));
  };
  await cmd(dana, 'Dana', `set ${LAMP} power 60`);
  for (const [who, page] of [['Ana', ana], ['Dana', dana]]) {
    await page.waitForFunction((n) => window.provis.session.objects.get(n)?.power_w === 60, LAMP, { timeout: 10000 }).catch(() => fail(`${who}'s viewer does not know the lamp's 60 W`));
  }
  // Ana reads the rules: the server's, and she may not edit them.
  await ana.click('#expert-rules');
  await ana.waitForFunction(() => /limit_w = 150/.test(document.getElementById('rules-text').value), null, { timeout: 10000 }).catch(async () => fail(`Ana's rules pane: ${await ana.evaluate(() => document.getElementById('rules-pane').textContent)}`));
  const anaPane = await ana.evaluate(() => ({ readOnly: document.getElementById('rules-text').readOnly, save: !document.getElementById('rules-save').hidden, source: document.querySelector('#rules-pane .source').textContent }));
  if (!anaPane.readOnly || anaPane.save || !/server's rules/.test(anaPane.source)) fail(`a participant's rules pane: ${JSON.stringify(anaPane)}`);
  // Dana saves a 50 W budget: 60 W of 50 W for both.
  await dana.click('#expert-rules');
  await dana.waitForFunction(() => /limit_w = 150/.test(document.getElementById('rules-text').value), null, { timeout: 10000 }).catch(() => fail("Dana's rules pane shows no rules"));
  await dana.fill('#rules-text', '[power-budget]\nlimit_w = 50\n');
  await dana.click('#rules-save');
  await dana.waitForFunction(() => /project's own rules, version \d+, set by Dana/.test(document.querySelector('#rules-pane .source').textContent), null, { timeout: 10000 }).catch(async () => fail(`Dana's saved rules: ${await dana.evaluate(() => document.getElementById('rules-pane').textContent)}`));
  for (const [who, page] of [['Ana', ana], ['Dana', dana]]) await waitPower(page, who, 'power-budget: 60 W of 50 W', 'under the 50 W rules');
  // A misspelt key is refused where it is; the 50 W stay.
  await dana.fill('#rules-text', '[power-budget]\nlimit = 10\n');
  await dana.click('#rules-save');
  await dana.waitForFunction(() => /^rules\.toml:2:/.test(document.getElementById('rules-error').textContent), null, { timeout: 10000 }).catch(async () => fail(`Dana's refused rules: '${await dana.textContent('#rules-error')}'`));
  await waitPower(dana, 'Dana', 'power-budget: 60 W of 50 W', 'after refused rules');
  log(`Dana's 50 W rules turned the power rule red for both (60 W of 50 W); Ana reads them only; bad rules: '${await dana.textContent('#rules-error')}'`);
  // Dana types 40 W in the object panel: the rule passes.
  await dana.evaluate((n) => window.provis.select(n), LAMP);
  await dana.waitForSelector('#object-figures:not([hidden])', { timeout: 5000 }).catch(() => fail("Dana's object panel shows no figures for the lamp"));
  await dana.fill('#object-figures input[name="power_w"]', '40');
  await dana.press('#object-figures input[name="power_w"]', 'Enter');
  for (const [who, page] of [['Ana', ana], ['Dana', dana]]) await waitPower(page, who, 'pass', 'at 40 W of 50 W');
  // Back to the server's rules, and a copy of the lamp beside it.
  await dana.click('#rules-server');
  await dana.waitForFunction(() => /server's rules/.test(document.querySelector('#rules-pane .source').textContent), null, { timeout: 10000 }).catch(() => fail("Dana's pane did not go back to the server's rules"));
  await cmd(dana, 'Dana', `duplicate ${LAMP} by 0.3 0 0`);
  const copy = `${LAMP}_2`;
  const at = await dana.evaluate((n) => window.provis.pivotPosition(n), LAMP);
  await ana
    .waitForFunction(([c, p]) => {
      const q = window.provis.pivotPosition(c);
      return q && Math.abs(q[0] - p[0] - 0.3) < 0.01 && Math.abs(q[1] - p[1]) < 0.01 && Math.abs(q[2] - p[2]) < 0.01;
    }, [copy, at], { timeout: 15000 })
    .catch(async () => fail(`Ana does not see ${copy} 0.3 m from the lamp: ${JSON.stringify(await ana.evaluate((c) => window.provis.pivotPosition(c), copy))}`));
  log(`40 W typed in Dana's object panel passes the rule; back to the server's rules; Ana sees Dana's ${copy} 0.3 m beside the lamp`);
  // A door set goes in the south wall (z = 0, facing the room): its frame in the wall's
  // plane, standing on the floor, its +Z towards the room. A desk lamp may not stand
  // inside the desk it would collide with.
  const placed = await cmd(dana, 'Dana', 'place door-900 on SouthWall at 3 1 0');
  const door = await dana.evaluate(() => window.provis.placement.last?.transform ?? null);
  if (!door || Math.abs(door.translation[0] - 3) > 0.01 || Math.abs(door.translation[1]) > 0.01 || Math.abs(door.translation[2]) > 0.01 || Math.abs(door.rotation[1]) > 1e-6) fail(`the door set in the south wall: ${JSON.stringify(door)} (${placed.message})`);
  await ana.waitForFunction(() => [...window.provis.session.objects.values()].some((o) => o.component === 'door-900'), null, { timeout: 15000 }).catch(() => fail('Ana does not see the door set in the wall'));
  const blocked = await cmd(dana, 'Dana', 'place desk-lamp on Floor at 2.2 0 1.6', false);
  if (!/collide with/.test(blocked.message)) fail(`a lamp under the desk was refused for another reason: ${blocked.message}`);
  log(`Dana set a door in SouthWall at [3, 0, 0] facing the room; a lamp under Desk1 is refused: '${blocked.message}'`);
  for (let k = 0; k < 4; k++) await cmd(dana, 'Dana', 'undo');
  await ana.waitForFunction(([c, n]) => !window.provis.world.nodes.has(c) && window.provis.session.objects.get(n)?.power_w === undefined, [copy, LAMP], { timeout: 15000 }).catch(() => fail('the copy or the figures are still there after the undos'));
  await dana.click('#expert-rules');
  await ana.click('#expert-rules');
  log('the copy and the figures are undone');
}

// The task area of the grids' step: Desk1 (its top 1.6 m × 0.8 m at y = 0.75), with a 0.5 m
// surrounding, added to the run's rules; a camera above the desk, in front of it.
const GRID_RULES = '[lighting]\nmaintenance_factor = 0.8\n[[task-area]]\nobject = "Desk1"\nem_lux = 500\nu0 = 0.6\nsurrounding_m = 0.5\n';
const GRID_EYE = [2.2, 2.4, 2.7];
const GRID_TARGET = [2.2, 0.75, 1.6];

/**
 * 9k. Calculation grids and false colour: Dana's project rules name Desk1 (the run's budget
 * kept); her G asks the server for the surfaces and draws Desk1's 10 × 5 grid and its
 * surrounding's band in the scene, one quad (two triangles) per point, with the isolines and
 * the values in the cells; the panel's Ē_m is the server's; F turns the lit model's
 * luminance into false colour with its legend in cd/m² (and the pixels change); F and G turn
 * both off, and the project goes back to the server's rules.
 */
async function gridsStep(dana) {
  const rules = (method, text) =>
    dana.evaluate(async ([m, t]) => {
      const r = await fetch(`${window.provis.projectInfo.base}api/rules`, { method: m, headers: { 'Content-Type': 'application/toml' }, body: m === 'PUT' ? t : undefined });
      return { status: r.status, body: await r.text() };
    }, [method, text]);
  const put = await rules('PUT', RULES + GRID_RULES);
  if (put.status !== 200) fail(`Dana's rules with a task area were refused: ${put.status} ${put.body}`);
  await dana.evaluate(([eye, target]) => window.provis.setCamera(eye, target), [GRID_EYE, GRID_TARGET]);
  await dana.evaluate(() => document.activeElement && document.activeElement.blur());
  const before = await screenshot(dana, 'dana-before-grids.png');
  await dana.keyboard.press('g');
  await dana
    .waitForFunction(() => {
      const g = window.provis.grids;
      return g.active && !g.pending && g.surfaces.length === 2;
    }, null, { timeout: 60000 })
    .catch(async () => fail(`Dana's G drew no grids: ${JSON.stringify(await dana.evaluate(() => window.provis.grids))}`));
  if ((await dana.getAttribute('#grids-toggle', 'aria-pressed')) !== 'true') fail("the toolbar's Grids button does not show the grids on");
  await dana.evaluate(() => window.provis.frame());
  const grids = await dana.evaluate(() => window.provis.grids);
  const answer = await dana.evaluate(() => window.provis.surfaces());
  if (answer.type !== 'surfaces' || answer.surfaces.length !== 2) fail(`the server's surfaces: ${JSON.stringify(answer).slice(0, 400)}`);
  const [desk, band] = grids.surfaces;
  if (desk.name !== 'Desk1' || band.name !== 'Desk1 surrounding') fail(`the grids drawn: ${JSON.stringify(grids.surfaces.map((s) => s.name))}`);
  if (desk.cells !== 50 || desk.triangles !== 100) fail(`Desk1's grid mesh has ${desk.cells} cells and ${desk.triangles} triangles, not 10 × 5 and 100`);
  for (const [k, s] of grids.surfaces.entries()) {
    const server = answer.surfaces[k];
    if (s.cells !== server.points.length || s.triangles !== 2 * server.points.length) fail(`${s.name}: ${s.cells} cells drawn of the server's ${server.points.length} points`);
    // The panel's Ē_m is the server's, as the panel rounds it.
    const em = s.panel && s.panel.em ? Number(s.panel.em[1].replace(/ lx$/, '')) : NaN;
    if (!(Math.abs(em - server.em_lux) <= 0.5)) fail(`${s.name}: the panel's Ē_m '${s.panel && s.panel.em}' is not the server's ${server.em_lux} lx`);
    const verdict = server.em_pass ? 'meets' : 'fails';
    if (s.panel.em[3] !== verdict) fail(`${s.name}: the panel says '${s.panel.em[3]}' of Ē_m ${server.em_lux} lx against ${server.required.em_lux}`);
    const iso = server.isolines.reduce((n, l) => n + l.segments.length, 0);
    if (s.isolineSegments !== iso) fail(`${s.name}: ${s.isolineSegments} isoline segments drawn of the server's ${iso}`);
  }
  if (!(desk.isolineSegments > 0)) fail("Desk1's grid has no isolines");
  if (!(grids.labelsShown > 0)) fail('no value shows in the cells seen from above the desk');
  const labels = await dana.evaluate(() => [...document.querySelectorAll('#grid-labels .grid-label')].filter((e) => !e.hidden).length);
  if (labels !== grids.labelsShown) fail(`${labels} cell labels show, the grids say ${grids.labelsShown}`);
  const withGrids = await screenshot(dana, 'dana-grids.png');
  const view = { x: 0, y: 60, width: withGrids.width, height: withGrids.height - 120 };
  const gridChange = meanDifference(before, withGrids, view, []).mean;
  if (!(gridChange > MIN_MEAN_DIFFERENCE)) fail(`Dana's view hardly changed with the grids (${gridChange.toFixed(2)})`);
  const panelText = await dana.textContent('#grids-panel');
  log(`Dana's G drew Desk1's grid (${desk.cells} cells, ${desk.isolineSegments} isoline segments, ${grids.labelsShown} values shown) and its surrounding's (${band.cells} cells); her panel: ${panelText.replace(/\s+/g, ' ').slice(0, 160)}`);

  // F: the luminance in false colour with its legend in cd/m².
  await dana.keyboard.press('f');
  const display = await dana.evaluate(() => window.provis.display);
  if (display.mode !== 2 || !display.legend || !/cd\/m²/.test(display.legend) || !(display.lumMax > 0)) fail(`Dana's F did not show the luminance in false colour with its legend: ${JSON.stringify(display)}`);
  if ((await dana.getAttribute('#false-colour-toggle', 'aria-pressed')) !== 'true') fail("the toolbar's False colour button does not show it on");
  await dana.waitForSelector('#legend', { state: 'visible', timeout: 5000 }).catch(() => fail("Dana's luminance legend does not show"));
  const falseColour = await screenshot(dana, 'dana-false-colour.png');
  const shaderChange = meanDifference(withGrids, falseColour, view, []).mean;
  if (!(shaderChange > MIN_MEAN_DIFFERENCE)) fail(`Dana's view hardly changed in false colour (${shaderChange.toFixed(2)})`);
  log(`Dana's F shows the luminance in false colour, 0 to ${display.lumMax} cd/m² (legend '${display.legend}'; the view changed by ${shaderChange.toFixed(1)})`);
  await dana.keyboard.press('f');
  await dana.keyboard.press('g');
  const off = await dana.evaluate(() => ({ display: window.provis.display, grids: window.provis.grids.active, panel: document.getElementById('grids-panel').hidden }));
  if (off.display.mode !== 0 || off.display.legend !== null || off.grids || !off.panel) fail(`F and G did not turn both off: ${JSON.stringify(off)}`);
  const back = await rules('DELETE');
  if (back.status !== 200) fail(`back to the server's rules: ${back.status} ${back.body}`);
  log("F and G turned both off; the project is back on the server's rules");
}

/**
 * Puts `who`'s camera above and in front of the door leaf `leaf` (whichever side shows its
 * face under the middle of the view): resolves with the pixel of the leaf's centre and the
 * world point that centre goes to when the leaf turns θ degrees about its (vertical) hinge.
 */
async function aimAtLeaf(page, who, leaf) {
  const g = await page.evaluate((l) => {
    const node = window.provis.world.nodes.get(l);
    node.pivot.updateMatrixWorld(true);
    const e = node.pivot.matrixWorld.elements;
    const axis = window.provis.session.objects.get(l).joint.axis; // (0, 1, 0): the door stands upright
    return { pivot: window.provis.pivotPosition(l), centre: window.provis.worldCentre(l), normal: [e[8], e[9], e[10]], axis };
  }, leaf);
  if (Math.abs(g.axis[1]) < 0.99) fail(`the leaf's hinge is not vertical: ${JSON.stringify(g.axis)}`);
  const turned = (deg) => {
    const a = (deg * Math.PI) / 180;
    const x = g.centre[0] - g.pivot[0];
    const z = g.centre[2] - g.pivot[2];
    const s = Math.sign(g.axis[1]);
    return [g.pivot[0] + x * Math.cos(a) + s * z * Math.sin(a), g.centre[1], g.pivot[2] - s * x * Math.sin(a) + z * Math.cos(a)];
  };
  const seen = [];
  for (const side of [1, -1]) {
    const eye = [g.centre[0] + side * 2.2 * g.normal[0], g.centre[1] + 1.6, g.centre[2] + side * 2.2 * g.normal[2]];
    await page.evaluate(([p, t]) => window.provis.setCamera(p, t), [eye, g.centre]);
    await page.evaluate(() => window.provis.frame());
    const at = await page.evaluate((p) => window.provis.project(p), g.centre);
    const { element, picked } = await page.evaluate(([x, y]) => {
      const e = document.elementFromPoint(x, y);
      return { element: e ? `${e.tagName}#${e.id}.${e.className}` : null, picked: e?.tagName === 'CANVAS' ? window.provis.pickAt([x, y]) : null };
    }, at);
    seen.push({ side, at, element, picked });
    if (picked && (await page.evaluate(([o, l]) => window.provis.world.ancestry(o).includes(l), [picked, leaf]))) return { grab: at, turned };
  }
  fail(`${who}'s view shows the leaf ${leaf} from neither side of the door: ${JSON.stringify(seen)}`);
}

/**
 * 9d. Driving a mechanism by dragging its moving part: Ana (a participant) drags the door
 * set's leaf with the mouse, around its hinge on her screen; Dana sees the leaf's angle change
 * while Ana drags, and a drag past 90° stops at 90° (Ana's status line says it is the limit).
 * Ana's drag is then undone by one undo (one gesture), the leaf closed again for both.
 */
async function driveStep(dana, ana, leaf) {
  await ana.evaluate(() => window.provis.select(null));
  // Her history panel (open since step 6) would cover the middle of her view.
  const historyOpen = await ana.evaluate(() => window.provis.history.open);
  await ana.evaluate(() => window.provis.showHistory(false));
  const saved = await ana.evaluate(() => window.provis.camera);
  const { grab, turned } = await aimAtLeaf(ana, 'Ana', leaf);
  const screenAt = (deg) => ana.evaluate((p) => window.provis.project(p), turned(deg));
  await ana.mouse.move(grab[0], grab[1]);
  await ana.mouse.down();
  for (const deg of [10, 20, 30, 40, 45]) {
    const [x, y] = await screenAt(deg);
    await ana.mouse.move(x, y);
  }
  const mid = await ana.evaluate(([x, y]) => ({ ...window.provis.mechanism, under: document.elementFromPoint(x, y)?.tagName, picked: window.provis.pickAt([x, y]), gizmo: window.provis.gizmo, armed: window.provis.placement.armed }), grab);
  if (!mid.active || mid.active.name !== leaf || mid.active.refused || Math.abs(mid.active.value - 45) > 5) fail(`Ana's drag on ${leaf} does not drive its hinge to ~45°: ${JSON.stringify(mid)}`);
  await dana
    .waitForFunction((l) => {
      const v = window.provis.session.objects.get(l)?.joint?.value;
      return v > 20 && v < 70;
    }, leaf, { timeout: 10000 })
    .catch(async () => fail(`Dana does not see ${leaf} turning while Ana drags it: ${JSON.stringify(await dana.evaluate((l) => window.provis.session.objects.get(l)?.joint, leaf))}`));
  const seenMid = await dana.evaluate((l) => window.provis.session.objects.get(l).joint.value, leaf);
  for (const deg of [60, 75, 90, 105, 120, 135]) {
    const [x, y] = await screenAt(deg);
    await ana.mouse.move(x, y);
  }
  const past = await ana.evaluate(() => window.provis.mechanism);
  if (!past.active || past.active.value !== 90 || past.active.limit !== 'max' || !/limit/.test(past.hint || '')) fail(`Ana's drag past 90° does not stop at the limit: ${JSON.stringify(past)}`);
  await ana.mouse.up();
  await dana.waitForFunction((l) => window.provis.session.objects.get(l)?.joint?.value === 90, leaf, { timeout: 10000 }).catch(async () => fail(`Dana does not see ${leaf} stopped at 90°: ${JSON.stringify(await dana.evaluate((l) => window.provis.session.objects.get(l)?.joint, leaf))}`));
  await ana.waitForFunction(() => window.provis.mechanism.last?.accepted != null && !window.provis.state.leases.some((l) => l.holder === window.provis.state.user), null, { timeout: 10000 }).catch(async () => fail(`Ana's drive did not end (released): ${JSON.stringify(await ana.evaluate(() => window.provis.mechanism))}`));
  const { accepted } = await ana.evaluate(() => window.provis.mechanism);
  await screenshot(dana, 'dana-driven.png');
  log(`Ana dragged ${leaf} about its hinge: Dana saw it at ${seenMid}° on the way and stopped at 90° ('${past.hint}'); ${accepted} set-joint orders`);
  // The drag is one gesture (one lease): one undo closes the leaf again.
  const r = await ana.evaluate(() => window.provis.command('undo'));
  if (!r.ok) fail(`Ana's undo of her drive: ${r.message}`);
  await dana.waitForFunction((l) => window.provis.session.objects.get(l)?.joint?.value === 0, leaf, { timeout: 10000 }).catch(async () => fail(`Dana does not see ${leaf} closed again after Ana's one undo of ${accepted} set-joint orders: ${JSON.stringify(await dana.evaluate((l) => window.provis.session.objects.get(l)?.joint, leaf))}`));
  await restoreCamera(ana, saved);
  if (historyOpen) await ana.evaluate(() => window.provis.showHistory(true));
}

/**
 * 9f. A prototype's link (R12): Dana's object panel gives the link of the placed desk
 * (`…/#object=desk-1600`, under the project's base); a third page, Lea's, opened at it has the
 * desk selected and framed; a change of the fragment to `#component=desk-lamp` opens her
 * library panel on the desk lamp's page, and one to `#object=Desk1` selects Desk1.
 */
async function linkStep(base, dana, desk) {
  await dana.evaluate((d) => window.provis.select(d), desk);
  await dana.click('#object-link button.link');
  const url = await dana.evaluate(() => document.querySelector('#object-link input.object-url').value);
  const shown = await dana.evaluate(() => !document.querySelector('#object-link input.object-url').hidden);
  const expected = `${base}/#object=${desk}`;
  if (url !== expected || !shown) fail(`Dana's link to ${desk}: '${url}' (shown: ${shown}), expected '${expected}'`);
  await dana.evaluate(() => window.provis.select(null));
  const lea = await openUser(base, 'Lea', 'participant');
  await lea.goto(url); // the same page with a fragment: a hashchange
  await lea.reload(); // and a page opened at it
  await waitReady(lea, 'Lea');
  const opened = await lea.evaluate((d) => ({ selected: window.provis.state.selected, linked: window.provis.linked, at: window.provis.project(window.provis.worldCentre(d)), eye: window.provis.camera.position, centre: window.provis.worldCentre(d), w: window.innerWidth, h: window.innerHeight }), desk);
  const away = Math.hypot(...opened.eye.map((v, i) => v - opened.centre[i]));
  if (opened.selected !== desk || opened.linked?.object !== desk) fail(`Lea's page opened at ${url} has not ${desk} selected: ${JSON.stringify(opened)}`);
  if (!(opened.at[0] > 0 && opened.at[0] < opened.w && opened.at[1] > 0 && opened.at[1] < opened.h) || away > 5) fail(`Lea's page opened at ${url} does not frame ${desk}: ${JSON.stringify(opened)}`);
  await lea.evaluate(() => (location.hash = '#component=desk-lamp'));
  await lea.waitForFunction(() => window.provis.library.open && window.provis.library.docsOf === 'desk-lamp', null, { timeout: 10000 }).catch(async () => fail(`Lea's #component=desk-lamp did not open the library on its page: ${JSON.stringify(await lea.evaluate(() => ({ open: window.provis.library.open, docsOf: window.provis.library.docsOf })))}`));
  await lea.evaluate(() => (location.hash = '#object=Desk1'));
  await lea.waitForFunction(() => window.provis.state.selected === 'Desk1', null, { timeout: 10000 }).catch(() => fail("Lea's #object=Desk1 did not select Desk1"));
  log(`Dana's link ${url} opens Lea's viewer with ${desk} selected and framed (${away.toFixed(2)} m); #component=desk-lamp opens its page, #object=Desk1 selects Desk1`);
  await closeUser(lea, 'Lea');
}

/**
 * 9i. A slider driven by dragging: Dana places a mobile pedestal; Ana pulls its top drawer out
 * by its front with the mouse (the point grabbed following the pointer along the drawer's
 * axis): Dana sees it 0.2 m out on the way, and a pull past 0.45 m stops there (the limit).
 * Undone.
 */
async function sliderStep(dana, ana) {
  const UNIT = 'drawer-unit';
  const AT = [1.0, 0, 3.0];
  const r = await dana.evaluate(() => window.provis.command('place drawer-unit on Floor at 1.0 0 3.0'));
  if (!r.ok) fail(`Dana's placement of the pedestal: ${r.message}`);
  await ana.waitForFunction((u) => window.provis.world.nodes.has(u) && !window.provis.world.boundsOf(u).isEmpty() && [...window.provis.session.objects.values()].some((o) => o.joint?.kind === 'slider'), UNIT, { timeout: 20000 }).catch(() => fail(`Ana does not see the pedestal's drawers`));
  // The top drawer: the slider whose pivot is highest.
  const d = await ana.evaluate((u) => {
    const s = window.provis.session;
    const w = window.provis.world;
    const drawers = [...s.objects.values()].filter((o) => o.joint?.kind === 'slider' && w.ancestry(o.name).includes(u));
    drawers.sort((a, b) => window.provis.pivotPosition(b.name)[1] - window.provis.pivotPosition(a.name)[1]);
    const top = drawers[0];
    const b = w.boundsOf(top.name);
    const e = w.nodes.get(u).pivot.matrixWorld.elements;
    return { name: top.name, front: [e[8], e[9], e[10]], side: [e[0], e[1], e[2]], centre: [(b.min.x + b.max.x) / 2, (b.min.y + b.max.y) / 2, (b.min.z + b.max.z) / 2], size: [b.max.x - b.min.x, b.max.y - b.min.y, b.max.z - b.min.z] };
  }, UNIT);
  // In front of the pedestal, above and to one side; the press on the drawer's front face.
  const depth = Math.abs(d.size[0] * d.front[0]) + Math.abs(d.size[2] * d.front[2]);
  const face = d.centre.map((c, i) => c + (d.front[i] * depth) / 2);
  const eye = face.map((c, i) => c + 1.4 * d.front[i] + 0.8 * d.side[i] + (i === 1 ? 0.9 : 0));
  const saved = await ana.evaluate(() => ({ camera: window.provis.camera, history: window.provis.history.open }));
  await ana.evaluate(() => window.provis.showHistory(false)); // it would cover the middle of her view
  await ana.evaluate(([p, t]) => window.provis.setCamera(p, t), [eye, face]);
  await ana.evaluate(() => window.provis.select(null));
  await ana.evaluate(() => window.provis.frame());
  const press = await ana.evaluate((p) => window.provis.project(p), face);
  const under = await ana.evaluate(([x, y]) => ({ element: document.elementFromPoint(x, y)?.tagName, picked: window.provis.pickAt([x, y]) }), press);
  if (under.element !== 'CANVAS' || !(await ana.evaluate(([o, n]) => o && window.provis.world.ancestry(o).includes(n), [under.picked, d.name]))) fail(`Ana's pointer is not on ${d.name}'s front: ${JSON.stringify(under)}`);
  await ana.mouse.move(press[0], press[1]);
  await ana.mouse.down();
  const grab = (await ana.evaluate(() => window.provis.mechanism.active))?.grab;
  if (!grab) fail(`Ana's press on ${d.name} began no drive`);
  const pull = async (m) => {
    const [x, y] = await ana.evaluate((p) => window.provis.project(p), grab.map((g, i) => g + m * d.front[i]));
    await ana.mouse.move(x, y);
  };
  for (const m of [0.05, 0.1, 0.15, 0.2]) await pull(m);
  const mid = await ana.evaluate(() => window.provis.mechanism.active);
  if (!mid || mid.kind !== 'slider' || Math.abs(mid.value - 0.2) > 0.01) fail(`Ana's pull of ${d.name} does not drive its slider to 0.2 m: ${JSON.stringify(mid)}`);
  await dana.waitForFunction((n) => Math.abs((window.provis.session.objects.get(n)?.joint?.value ?? 0) - 0.2) < 0.011, d.name, { timeout: 10000 }).catch(async () => fail(`Dana does not see ${d.name} 0.2 m out: ${JSON.stringify(await dana.evaluate((n) => window.provis.session.objects.get(n)?.joint, d.name))}`));
  for (const m of [0.3, 0.4, 0.5, 0.6]) await pull(m);
  const past = await ana.evaluate(() => window.provis.mechanism);
  if (past.active?.value !== 0.45 || past.active.limit !== 'max') fail(`Ana's pull past 0.45 m does not stop at the limit: ${JSON.stringify(past)}`);
  await ana.mouse.up();
  await dana.waitForFunction((n) => window.provis.session.objects.get(n)?.joint?.value === 0.45, d.name, { timeout: 10000 }).catch(() => fail(`Dana does not see ${d.name} out at its limit, 0.45 m`));
  await ana.waitForFunction(() => window.provis.mechanism.last?.accepted != null && !window.provis.state.leases.some((l) => l.holder === window.provis.state.user), null, { timeout: 10000 });
  log(`Ana pulled ${d.name} out by its front: Dana saw it 0.2 m out, and at 0.45 m, its limit ('${past.hint}')`);
  for (let k = 0; k < 60 && (await dana.evaluate((u) => window.provis.world.nodes.has(u), UNIT)); k++) {
    const page = (await ana.evaluate((n) => window.provis.session.objects.get(n)?.joint?.value ?? 0, d.name)) !== 0 ? ana : dana;
    const u = await page.evaluate(() => window.provis.command('undo'));
    if (!u.ok) fail(`an undo after the pull: ${u.message}`);
    await page.waitForTimeout(200);
  }
  await ana.waitForFunction((u) => !window.provis.world.nodes.has(u), UNIT, { timeout: 15000 }).catch(() => fail('Ana still sees the pedestal after the undos'));
  await restoreCamera(ana, saved.camera);
  if (saved.history) await ana.evaluate(() => window.provis.showHistory(true));
}

/** Puts `page`'s camera back where `c` (a `provis.camera`) says. */
async function restoreCamera(page, c) {
  await page.evaluate((cam) => {
    const [x, y, z, w] = cam.orientation;
    // The camera looks along −Z turned by its orientation.
    const f = [-(2 * (x * z + w * y)), -(2 * (y * z - w * x)), -(1 - 2 * (x * x + y * y))];
    window.provis.setCamera(cam.position, cam.position.map((v, i) => v + 2 * f[i]));
  }, c);
}

/**
 * 9h. Anchor-to-anchor snapping in the gizmo's drag: Dana places a desk and, 0.3 m off its
 * centre, a desk lamp on it; she drags the lamp with the gizmo's X handle (the mouse) towards
 * the centre: within 0.1 m of the desk's `top` anchor the lamp's `base` snaps onto it (its
 * position held there, the status line naming both); after the release the status line offers
 * `attach`, whose button links them (Ana sees the fixed link and the lamp on the anchor).
 * Undone.
 */
async function anchorSnapStep(dana, ana) {
  const DESK = 'desk-1600';
  const LAMP = 'desk-lamp';
  const AT = [1.2, 0, 3.3]; // the desk's top anchor is 0.75 m above
  const cmd = async (line) => {
    const r = await dana.evaluate((l) => window.provis.command(l), line);
    if (!r.ok) fail(`Dana's '/${line}' failed: ${r.message}`);
  };
  await cmd(`place ${DESK} on Floor at ${AT.join(' ')}`);
  await dana.waitForFunction((n) => window.provis.world.nodes.has(n) && !window.provis.world.boundsOf(n).isEmpty(), DESK, { timeout: 20000 }).catch(() => fail(`Dana's viewer has no meshes of ${DESK}`));
  await cmd(`place ${LAMP} on ${DESK} at ${AT[0] + 0.3} 0 ${AT[2]}`);
  await dana.waitForFunction((n) => window.provis.world.nodes.has(n) && !window.provis.world.boundsOf(n).isEmpty(), LAMP, { timeout: 20000 }).catch(() => fail(`Dana's viewer has no meshes of ${LAMP}`));
  await dana.evaluate(([eye, at]) => window.provis.setCamera(eye, at), [[AT[0] + 0.1, 1.9, AT[2] + 1.3], [AT[0] + 0.1, 0.75, AT[2]]]);
  await dana.evaluate((n) => window.provis.select(n), LAMP);
  await dana.evaluate(() => window.provis.frame());
  const { grip } = await xHandle(dana, 'Dana', LAMP);
  // Screen pixels per metre along world X at the lamp.
  const [o, ox] = await dana.evaluate((n) => {
    const p = window.provis.pivotPosition(n);
    return [window.provis.project(p), window.provis.project([p[0] + 1, p[1], p[2]])];
  }, LAMP);
  const perM = [ox[0] - o[0], ox[1] - o[1]];
  await dana.mouse.down();
  let snapped = null;
  for (let k = 1; k <= 12 && !snapped; k++) {
    const d = -0.03 * k; // towards the desk's centre, 3 cm a step
    await dana.mouse.move(grip[0] + perM[0] * d, grip[1] + perM[1] * d);
    const s = await dana.evaluate((n) => ({ snap: window.provis.snap.snapped, pivot: window.provis.pivotPosition(n), hint: window.provis.mechanism.hint }), LAMP);
    if (s.snap) snapped = { ...s, k };
  }
  const top = [AT[0], 0.75, AT[2]];
  if (!snapped || snapped.snap.anchor !== 'base' || snapped.snap.object !== DESK || snapped.snap.to !== 'top' || !near(snapped.pivot, top, 1e-3) || !/snaps to desk-1600\.top/.test(snapped.hint || '')) fail(`Dana's drag of ${LAMP} did not snap onto ${DESK}.top: ${JSON.stringify(snapped)}`);
  if (snapped.k * 0.03 < 0.3 - 0.1 - 0.031) fail(`the lamp snapped ${(0.3 - snapped.k * 0.03).toFixed(2)} m away from the anchor`);
  await dana.mouse.up();
  await dana.waitForSelector('#place-hint button.hint-action', { timeout: 5000 }).catch(() => fail("Dana's status line offers no attach after the snap"));
  const offer = await dana.evaluate(() => window.provis.snap.offer);
  if (!offer || offer.object !== LAMP || offer.to !== DESK || offer.anchor !== 'top' || offer.child_anchor !== 'base') fail(`Dana's attach offer: ${JSON.stringify(offer)}`);
  await dana.click('#place-hint button.hint-action');
  await ana
    .waitForFunction(([n, p]) => {
      const j = window.provis.session.objects.get(n)?.joint;
      const q = window.provis.pivotPosition(n);
      return j && j.kind === 'fixed' && j.anchor === 'top' && q && q.every((v, i) => Math.abs(v - p[i]) < 1e-3);
    }, [LAMP, top], { timeout: 15000 })
    .catch(async () => fail(`Ana does not see ${LAMP} attached on ${DESK}.top: ${JSON.stringify(await ana.evaluate((n) => [window.provis.session.objects.get(n), window.provis.pivotPosition(n)], LAMP))}`));
  log(`Dana's gizmo drag snapped ${LAMP}.base onto ${DESK}.top ${(0.3 - snapped.k * 0.03).toFixed(2)} m before it ('${snapped.hint}'); her status line's attach linked them, and Ana sees the fixed link`);
  await dana.evaluate(() => window.provis.select(null));
  for (let k = 0; k < 60 && (await dana.evaluate((n) => window.provis.world.nodes.has(n), DESK)); k++) {
    const r = await dana.evaluate(() => window.provis.command('undo'));
    if (!r.ok) fail(`Dana's undo ${k + 1}: ${r.message}`);
    await dana.waitForTimeout(200);
  }
  await ana.waitForFunction((n) => !window.provis.world.nodes.has(n), DESK, { timeout: 15000 }).catch(() => fail(`Ana still sees ${DESK} after Dana's undos`));
}

/**
 * 9g. The outliner's eye and padlock, local to one viewer: Dana hides Desk1 (its meshes are
 * no longer drawn, a click where it was does not select it) while Ana still sees it; shown
 * again and locked, it is drawn but not picked; both are kept in her browser's storage for the
 * project, and undone.
 */
async function viewStateStep(dana, ana) {
  const DESK = 'Desk1';
  await dana.evaluate(() => window.provis.showOutliner(true));
  await dana.fill('#outliner-panel input[type=search]', DESK);
  const row = `#outliner-panel .row[data-object="${DESK}"]`;
  await dana.click(`${row} button.toggle.hidden`);
  const hidden = await dana.evaluate((d) => ({ shown: window.provis.meshesShown(d), pickable: window.provis.pickable(d), view: window.provis.view, row: window.provis.outliner.rows.find((r) => r.name === d), stored: localStorage.getItem('provis.view:/') }), DESK);
  if (hidden.shown[0] !== 0 || hidden.shown[1] < 1 || hidden.pickable || !hidden.row?.hidden || !hidden.view.hidden.includes(DESK) || !JSON.parse(hidden.stored || '{}').hidden?.includes(DESK)) fail(`Dana's eye on ${DESK} did not hide it: ${JSON.stringify(hidden)}`);
  const anaSees = await ana.evaluate((d) => window.provis.meshesShown(d), DESK);
  if (anaSees[1] !== 0 || anaSees[0] < 1) fail(`Dana's hiding of ${DESK} reached Ana: ${JSON.stringify(anaSees)}`);
  // A click where the desk's top is selects something else (or nothing), not the desk.
  await dana.evaluate(() => window.provis.showOutliner(false));
  await dana.evaluate(([eye, at]) => window.provis.setCamera(eye, at), [[2.2, 2.3, 3.4], [2.2, 0.75, 1.6]]);
  await dana.evaluate(() => window.provis.frame());
  const at = await dana.evaluate(() => window.provis.project([2.2, 0.75, 1.6]));
  const target = await dana.evaluate(([x, y]) => ({ element: document.elementFromPoint(x, y)?.tagName, under: window.provis.pickAt([x, y]) }), at);
  if (target.element !== 'CANVAS') fail(`the desk's top is under a panel in Dana's view: ${JSON.stringify(target)}`);
  await dana.mouse.click(at[0], at[1]);
  await dana.waitForTimeout(300);
  const picked = await dana.evaluate(() => window.provis.state.selected);
  if (picked === DESK) fail(`Dana's click selected ${DESK}, hidden in her view`);
  // Shown again and locked: drawn, not picked.
  await dana.evaluate(() => window.provis.showOutliner(true));
  await dana.click(`${row} button.toggle.hidden`);
  await dana.click(`${row} button.toggle.locked`);
  const locked = await dana.evaluate((d) => ({ shown: window.provis.meshesShown(d), pickable: window.provis.pickable(d), view: window.provis.view }), DESK);
  if (locked.shown[1] !== 0 || locked.pickable || !locked.view.locked.includes(DESK) || locked.view.hidden.length) fail(`Dana's padlock on ${DESK}: ${JSON.stringify(locked)}`);
  await dana.evaluate(() => window.provis.showOutliner(false));
  await dana.evaluate(() => window.provis.select(null));
  await dana.mouse.click(at[0], at[1]);
  await dana.waitForTimeout(300);
  const pickedLocked = await dana.evaluate(() => window.provis.state.selected);
  if (pickedLocked === DESK) fail(`Dana's click selected ${DESK}, locked in her view`);
  await dana.evaluate(() => window.provis.showOutliner(true));
  await dana.click(`${row} button.toggle.locked`);
  const back = await dana.evaluate((d) => ({ pickable: window.provis.pickable(d), view: window.provis.view, stored: localStorage.getItem('provis.view:/') }), DESK);
  if (!back.pickable || back.view.locked.length || back.view.hidden.length) fail(`Dana's view state after unlocking: ${JSON.stringify(back)}`);
  await dana.fill('#outliner-panel input[type=search]', '');
  await dana.evaluate(() => window.provis.showOutliner(false));
  await dana.evaluate(() => window.provis.select(null));
  log(`Dana's eye hid ${DESK} in her view only (${hidden.shown[1]} meshes not drawn, not picked: her click selected ${picked ?? 'nothing'}); her padlock kept it drawn but not picked (${pickedLocked ?? 'nothing'}); stored as ${hidden.stored}`);
}

/**
 * 9e. The library panel's thumbnails and its drag-and-drop: Dana's rows each show an image of
 * the component (rendered in her browser, not one flat colour); she drags the office chair's
 * row into the view (the mouse): its ghost follows the surface under the pointer, red over a
 * wall, and the drop on the floor places the chair where it was let go (within 1 cm) for Ana
 * too; Esc cancels another drag; the placement is undone.
 */
async function libraryDropStep(dana, ana) {
  const CHAIR = 'office-chair';
  const SPOT = [1.0, 0, 3.0]; // the office's floor, clear of furniture and walls
  await dana.evaluate(() => window.provis.showLibrary(true));
  await dana.fill('#library-panel input[type=search]', ''); // every component
  await dana.waitForFunction(() => window.provis.library.state === 'ok' && window.provis.library.rows.length >= 12, null, { timeout: 10000 }).catch(async () => fail(`Dana's library lists ${await dana.evaluate(() => window.provis.library.rows.length)} components`));
  await dana
    .waitForFunction(() => window.provis.library.rows.every((r) => r.thumb && r.thumb.startsWith('data:image/png;base64,')), null, { timeout: 30000 })
    .catch(async () => fail(`Dana's library rows have no thumbnails: ${JSON.stringify(await dana.evaluate(() => window.provis.library.rows.map((r) => [r.id, (r.thumb || '').slice(0, 30)])))}`));
  const thumbs = await dana.evaluate(() => window.provis.library.rows.map((r) => [r.id, r.thumb]));
  for (const [id, url] of thumbs) {
    const png = decodePng(Buffer.from(url.split(',')[1], 'base64'));
    const colours = new Set();
    for (let i = 0; i < png.rgba.length; i += 4) colours.add((png.rgba[i] << 16) | (png.rgba[i + 1] << 8) | png.rgba[i + 2]);
    if (colours.size < 4) fail(`${id}'s thumbnail is ${colours.size === 1 ? 'one colour' : `${colours.size} colours`} (${png.width}×${png.height})`);
  }
  log(`Dana's library shows a thumbnail on each of its ${thumbs.length} rows, rendered in her browser`);

  // The chair's row, dragged into the view: inside the room, looking at the floor spot.
  await dana.fill('#library-panel input[type=search]', 'chair');
  await dana.evaluate(([eye, at]) => window.provis.setCamera(eye, at), [[1.0, 1.6, 4.7], SPOT]);
  await dana.evaluate(() => window.provis.frame());
  const box = await (await dana.$(`#library-panel tr[data-component="${CHAIR}"] td.name`)).boundingBox();
  const press = async () => {
    await dana.mouse.move(box.x + 10, box.y + 10);
    await dana.mouse.down();
    await dana.mouse.move(box.x + 30, box.y + 12, { steps: 3 });
  };
  await press();
  // Over a wall (the far one, at the top of her view): the ghost is red.
  let red = null;
  for (let y = 60; y < 400 && !red; y += 20) {
    await dana.mouse.move(600, y);
    const st = await dana.evaluate(() => window.provis.libraryDrop);
    if (st.active?.refused) red = st;
  }
  if (!red || !red.ghost.visible || red.ghost.colour !== 0xff3b30) fail(`Dana's ghost is not red over a wall: ${JSON.stringify(red)}`);
  const spot = await dana.evaluate((p) => window.provis.project(p), SPOT);
  await dana.mouse.move(spot[0], spot[1], { steps: 5 });
  const over = await dana.evaluate(() => window.provis.libraryDrop);
  if (!over.active?.started || over.active.refused || over.active.surface !== 'Floor' || !over.ghost.visible || over.ghost.colour !== 0x4da3ff || !near(over.ghost.position, SPOT, 0.01)) fail(`Dana's ghost over the floor: ${JSON.stringify(over)}`);
  await screenshot(dana, 'dana-drag-ghost.png');
  await dana.mouse.up();
  await dana.waitForFunction(() => window.provis.placement.last, null, { timeout: 10000 });
  const placed = await dana.evaluate(() => window.provis.placement.last);
  if (placed.refused || placed.component !== CHAIR || !near(placed.at, SPOT, 0.01)) fail(`Dana's drop placed: ${JSON.stringify(placed)}`);
  for (const [who, page] of [['Dana', dana], ['Ana', ana]]) {
    await page
      .waitForFunction(([n, p]) => {
        const q = window.provis.pivotPosition(n);
        return q && q.every((v, i) => Math.abs(v - p[i]) <= 0.01);
      }, [CHAIR, SPOT], { timeout: 15000 })
      .catch(async () => fail(`${who} does not see ${CHAIR} where Dana dropped it: ${JSON.stringify(await page.evaluate((n) => window.provis.pivotPosition(n), CHAIR))}`));
  }
  log(`Dana dragged ${CHAIR} from the library (ghost red over the wall: '${red.active.refused}') and dropped it at ${JSON.stringify(placed.at.map((v) => +v.toFixed(3)))}: both see it there`);
  // Esc cancels a drag: nothing placed.
  const revision = await dana.evaluate(() => window.provis.state.revision);
  await press();
  await dana.mouse.move(spot[0] + 40, spot[1], { steps: 3 });
  await dana.keyboard.press('Escape');
  await dana.mouse.up();
  const after = await dana.evaluate(() => ({ drop: window.provis.libraryDrop, revision: window.provis.state.revision }));
  if (after.drop.active || !after.drop.last?.cancelled || after.drop.ghost.visible) fail(`Esc did not cancel Dana's drag: ${JSON.stringify(after)}`);
  await dana.waitForTimeout(500);
  if ((await dana.evaluate(() => window.provis.state.revision)) !== revision) fail('a cancelled drag changed the scene');
  const r = await dana.evaluate(() => window.provis.command('undo'));
  if (!r.ok) fail(`Dana's undo of the drop: ${r.message}`);
  for (const [who, page] of [['Dana', dana], ['Ana', ana]]) await page.waitForFunction((n) => !window.provis.world.nodes.has(n), CHAIR, { timeout: 10000 }).catch(() => fail(`${who} still sees ${CHAIR} after Dana's undo`));
  await dana.fill('#library-panel input[type=search]', '');
  await dana.evaluate(() => window.provis.showLibrary(false));
  log('Esc cancelled a second drag (nothing placed); the drop is undone');
}

async function run() {
  fs.mkdirSync(outDir, { recursive: true });
  if (!fs.existsSync(chromiumPath)) fail(`no Chromium at ${chromiumPath} (apt-get install -y chromium)`);
  // The store holds a second project before the server starts (it serves every project of its store).
  if (!process.env.PROVIS_URL) importProject(BOX, boxFile);
  const base = process.env.PROVIS_URL ? process.env.PROVIS_URL.replace(/\/$/, '') : await startServer();
  log(`server at ${base}`);
  browser = await chromium.launch({
    executablePath: chromiumPath,
    headless: true,
    args: [
      '--no-sandbox',
      '--disable-gpu',
      '--disable-quic',
      '--no-first-run',
      '--disable-background-networking',
      '--disable-component-update',
      '--disable-sync',
      '--enable-unsafe-swiftshader',
      '--use-angle=swiftshader',
    ],
  });

  // 1. Both join and show the office lit.
  const ana = await openUser(base, 'Ana');
  const bob = await openUser(base, 'Bob');
  const anaState = await ana.evaluate(() => window.provis.state);
  const bobState = await bob.evaluate(() => window.provis.state);
  log(`Ana is user ${anaState.user} (${anaState.role}), Bob is user ${bobState.user} (${bobState.role}); ${bobState.meshes} meshes`);
  if (anaState.role !== 'participant' || bobState.role !== 'participant') fail(`expected two participants, got ${anaState.role} and ${bobState.role}`);
  if (bobState.meshes < MIN_MESHES) fail(`Bob's viewer shows only ${bobState.meshes} meshes of the office`);
  if (bobState.mismatches) fail(`Bob's viewer placed ${bobState.mismatches} objects elsewhere than the server's world matrices`);
  for (const name of [LAMP, DESK_TOP]) {
    if (!(await bob.evaluate((n) => window.provis.world.nodes.has(n), name))) fail(`Bob's scene has no object '${name}'`);
  }
  // 1a. Bob, who came second, starts beside Ana's avatar, not inside it (both open at the
  // office's Entrance viewpoint), and his first pose sent is that start.
  try {
    await bob.waitForFunction((id) => window.provis.avatarPosition(id) !== null, anaState.user, { timeout: 10000 });
    await ana.waitForFunction((id) => window.provis.avatarPosition(id) !== null, bobState.user, { timeout: 10000 });
  } catch {
    fail("Ana's and Bob's viewers do not show each other's avatars after they joined");
  }
  const starts = {
    anaCamera: (await ana.evaluate(() => window.provis.camera.position)),
    bobCamera: (await bob.evaluate(() => window.provis.camera.position)),
    anaSeenByBob: await bob.evaluate((id) => window.provis.avatarPosition(id), anaState.user),
    bobSeenByAna: await ana.evaluate((id) => window.provis.avatarPosition(id), bobState.user),
  };
  const apart = (a, b) => Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
  if (apart(starts.bobCamera, starts.anaSeenByBob) < 1 || apart(starts.anaCamera, starts.bobSeenByAna) < 1) fail(`Bob started inside Ana's avatar: ${JSON.stringify(starts)}`);
  log(`Bob starts ${apart(starts.bobCamera, starts.anaCamera).toFixed(2)} m beside Ana`);
  const initial = await waitForLighting(bob, 'Bob', 0, 240000);
  log(`Bob shows the initial lighting (${initial.state}, ${initial.elements} elements, ${initial.links} links, ${initial.seconds} s)`);

  // 2. Bob sees Ana's avatar (she sends her camera pose when it changes).
  await ana.evaluate(() => window.provis.setCamera([0.9, 1.6, 4.3], [2.2, 0.8, 1.6]));
  try {
    await bob.waitForFunction((id) => window.provis.avatarPosition(id) !== null, anaState.user, { timeout: 10000 });
    await bob.waitForFunction(
      (id) => {
        const p = window.provis.avatarPosition(id);
        return p && Math.abs(p[0] - 0.9) < 0.01 && Math.abs(p[2] - 4.3) < 0.01;
      },
      anaState.user,
      { timeout: 10000 },
    );
  } catch {
    fail(`Bob does not see Ana's avatar at her camera (${JSON.stringify(await bob.evaluate((id) => window.provis.avatarPosition(id), anaState.user))})`);
  }
  log("Bob sees Ana's avatar where her camera is");

  // 3. A lease Ana holds blocks Bob.
  await bob.evaluate(([eye, target]) => window.provis.setCamera(eye, target), [BOB_EYE, BOB_TARGET]);
  await ana.evaluate((n) => window.provis.session.order({ type: 'acquire', object: n }), LAMP);
  await bob.waitForFunction((n) => window.provis.session.blockingLease(n) !== null, LAMP, { timeout: 10000 });
  const refused = await bob.evaluate((n) => window.provis.moveObject(n, [2, 0.75, 1.5]).then(() => null, (e) => e.code || e.message), LAMP);
  if (refused !== 'leased') fail(`Bob's move of the lamp Ana holds was not refused as leased (got ${refused})`);
  // Bob selects the lamp by clicking its shade (the viewer picks the outermost object).
  const shade = await bob.evaluate(() => window.provis.project(window.provis.worldCentre('LampShade')));
  await bob.mouse.click(shade[0], shade[1]);
  const picked = await bob.evaluate(() => window.provis.state.selected);
  if (picked !== LAMP) fail(`Bob's click on the lamp shade at ${shade.map(Math.round)} selected ${picked}, not ${LAMP}`);
  const leaseText = await bob.textContent('#object-lease');
  if (!/Ana/.test(leaseText || '')) fail(`Bob's object panel does not say who holds the lamp: '${leaseText}'`);
  await bob.evaluate(() => window.provis.select(null));
  await ana.evaluate((n) => window.provis.session.order({ type: 'release', object: n }), LAMP);
  await bob.waitForFunction((n) => window.provis.session.blockingLease(n) === null, LAMP, { timeout: 10000 });
  log(`a lease held by Ana blocks Bob (panel: '${leaseText}')`);

  // 4. Bob's view before Ana moves the lamp (Ana's avatar already where it stays).
  await ana.evaluate(([eye, target]) => window.provis.setCamera(eye, target), [ANA_EYE, BOB_TARGET]);
  await bob.waitForFunction(([id, eye]) => {
    const p = window.provis.avatarPosition(id);
    return p && p.every((v, i) => Math.abs(v - eye[i]) < 1e-3);
  }, [anaState.user, ANA_EYE], { timeout: 10000 }).catch(() => fail("Bob does not see Ana's avatar move"));
  await waitForLighting(bob, 'Bob', 0, 60000);
  const before = await screenshot(bob, 'bob-before.png');
  const lampBefore = await bob.evaluate((n) => window.provis.screenRect(n), LAMP);
  const lampFrom = await bob.evaluate((n) => window.provis.objectPosition(n), LAMP);
  const deskRect = await bob.evaluate((n) => window.provis.screenRect(n), DESK_TOP);
  if (!deskRect || !lampBefore) fail(`Bob's view has no desk or lamp on screen (${JSON.stringify({ deskRect, lampBefore })})`);

  // 4a. Ana drags the lamp with the gizmo along its X handle (the mouse, as a user would).
  await ana.evaluate((n) => window.provis.select(n), LAMP);
  await ana.evaluate(() => window.provis.frame());
  const gizmoOn = await ana.evaluate(() => window.provis.gizmo.object);
  if (gizmoOn !== LAMP) fail(`Ana selected the lamp but the gizmo is on ${gizmoOn}`);
  const xBefore = (await ana.evaluate((n) => window.provis.objectPosition(n), LAMP))[0];
  const { grip, step } = await xHandle(ana, 'Ana', LAMP);
  await ana.mouse.down();
  for (let k = 1; k <= 5; k++) await ana.mouse.move(grip[0] + step[0] * k, grip[1] + step[1] * k);
  await ana.mouse.up();
  const gizmoTo = await ana.evaluate((n) => window.provis.objectPosition(n), LAMP);
  const xAfter = gizmoTo[0];
  if (!(xAfter > xBefore + 0.01)) fail(`Ana's gizmo drag did not move the lamp along +X (${xBefore} → ${xAfter})`);
  try {
    await bob.waitForFunction(([n, x]) => Math.abs(window.provis.objectPosition(n)[0] - x) < 1e-4, [LAMP, xAfter], { timeout: 10000 });
  } catch {
    fail(`Bob does not see the lamp where Ana's gizmo put it (x ${xAfter}; he has ${JSON.stringify(await bob.evaluate((n) => window.provis.objectPosition(n), LAMP))})`);
  }
  await ana.waitForFunction((n) => !window.provis.session.leases.has(n), LAMP, { timeout: 10000 }).catch(() => fail('the lease of the gizmo drag was not released'));
  await ana.evaluate(() => window.provis.select(null));
  log(`Ana dragged the lamp with the gizmo from x = ${xBefore.toFixed(3)} to ${xAfter.toFixed(3)}; Bob sees it`);

  // 4b. Ana moves the lamp to its place (the test hook, through the same orders); Bob sees
  // it move and the lighting change.

  let moved;
  try {
    moved = await ana.evaluate(([n, to]) => window.provis.moveObject(n, to), [LAMP, LAMP_TO]);
  } catch (e) {
    fail(`Ana's move of the lamp failed: ${e.message}`);
  }
  const sceneRevision = await ana.evaluate(() => window.provis.state.sceneRevision);
  log(`Ana moved the lamp from ${JSON.stringify(lampFrom)} to ${JSON.stringify(moved.translation)} (scene revision ${sceneRevision})`);
  try {
    await bob.waitForFunction(([n, to]) => {
      const p = window.provis.objectPosition(n);
      return p && p.every((v, i) => Math.abs(v - to[i]) < 1e-4);
    }, [LAMP, LAMP_TO], { timeout: 10000 });
  } catch {
    fail(`Bob does not see the lamp at ${JSON.stringify(LAMP_TO)} (he has ${JSON.stringify(await bob.evaluate((n) => window.provis.objectPosition(n), LAMP))})`);
  }
  const bobCentre = await bob.evaluate((n) => window.provis.worldCentre(n), LAMP);
  log(`Bob sees the lamp at ${JSON.stringify(LAMP_TO)} (world centre of its meshes ${JSON.stringify(bobCentre.map((v) => +v.toFixed(3)))})`);
  if (!near([bobCentre[0], bobCentre[2]], [LAMP_TO[0], LAMP_TO[2]], 0.05)) fail(`Bob's lamp meshes are not at the new place: ${JSON.stringify(bobCentre)}`);

  const relit = await waitForLighting(bob, 'Bob', sceneRevision, 240000);
  log(`Bob shows the lighting of scene revision ${relit.scene_revision} (${relit.state}, ${relit.seconds} s)`);
  const after = await screenshot(bob, 'bob-after.png');
  const lampAfter = await bob.evaluate((n) => window.provis.screenRect(n), LAMP);
  const diff = meanDifference(before, after, deskRect, [grow(lampBefore, 6), grow(lampAfter, 6)]);
  log(`lit region ${deskRect.width.toFixed(0)}×${deskRect.height.toFixed(0)} px: mean luma difference ${diff.mean.toFixed(2)}, ${(100 * diff.changed).toFixed(1)} % of ${diff.pixels} pixels changed by more than 2`);
  // For people (logged, not asserted: it depends on the engine's resolution): the mean luma
  // of the desk in a ring 0.12–0.3 m around the lamp's old and new places.
  const ringAt = async (c) => bob.evaluate(([x, y, z]) => {
    const pts = [];
    for (let r = 0.12; r <= 0.3; r += 0.03) for (let a = 0; a < 2 * Math.PI; a += Math.PI / 12) pts.push(window.provis.project([x + r * Math.cos(a), y + 0.002, z + r * Math.sin(a)]));
    return pts;
  }, c);
  const ringLuma = (img, pts, holes) => {
    let sum = 0;
    let n = 0;
    for (const [px, py] of pts) {
      const x = Math.round(px);
      const y = Math.round(py);
      if (x < 0 || y < 0 || x >= img.width || y >= img.height || holes.some((h) => x >= h.x && x < h.x + h.width && y >= h.y && y < h.y + h.height)) continue;
      const o = (y * img.width + x) * 4;
      sum += 0.2126 * img.rgba[o] + 0.7152 * img.rgba[o + 1] + 0.0722 * img.rgba[o + 2];
      n++;
    }
    return n ? sum / n : NaN;
  };
  const holes = [grow(lampBefore, 4), grow(lampAfter, 4)];
  const oldRing = await ringAt([lampFrom[0], 0.75, lampFrom[2]]);
  const newRing = await ringAt([LAMP_TO[0], 0.75, LAMP_TO[2]]);
  log(`desk luma around the lamp's old place ${ringLuma(before, oldRing, holes).toFixed(1)} → ${ringLuma(after, oldRing, holes).toFixed(1)}, around its new place ${ringLuma(before, newRing, holes).toFixed(1)} → ${ringLuma(after, newRing, holes).toFixed(1)}`);
  if (!(diff.mean > MIN_MEAN_DIFFERENCE)) fail(`the lighting Bob sees did not change after the move: mean difference ${diff.mean.toFixed(3)} ≤ ${MIN_MEAN_DIFFERENCE} (screenshots in ${outDir})`);

  // 5. Ana chats through her panel; Bob receives it.
  await ana.fill('#chat-input', CHAT);
  await ana.press('#chat-input', 'Enter');
  try {
    await bob.waitForFunction((text) => window.provis.lastChat && window.provis.lastChat.text === text, CHAT, { timeout: 10000 });
  } catch {
    fail(`Bob did not receive Ana's chat line (last: ${JSON.stringify(await bob.evaluate(() => window.provis.lastChat))})`);
  }
  const line = await bob.evaluate(() => window.provis.lastChat);
  if (line.name !== 'Ana') fail(`the chat line is from '${line.name}', not Ana`);
  if (!((await bob.textContent('#chat-log')) || '').includes(CHAT)) fail("Bob's chat panel does not show Ana's line");
  log(`Bob received "${line.text}" from ${line.name}`);
  // 5a. A 200-character unbroken line wraps inside Bob's chat panel (the hook: Ana's focus
  // stays in her chat input for 6).
  const panelWidth = await bob.evaluate(() => document.getElementById('chat-panel').getBoundingClientRect().width);
  const LONG = 'x'.repeat(200);
  await ana.evaluate((text) => window.provis.sendChat(text), LONG);
  await bob.waitForFunction((text) => window.provis.lastChat && window.provis.lastChat.text === text && document.getElementById('chat-log').textContent.includes(text), LONG, { timeout: 10000 }).catch(() => fail("Bob did not receive Ana's long chat line"));
  const wrap = await bob.evaluate(() => {
    const panel = document.getElementById('chat-panel').getBoundingClientRect();
    const log = document.getElementById('chat-log');
    const row = log.lastElementChild.getBoundingClientRect();
    return { panel: panel.width, panelRight: panel.right, rowRight: row.right, rowWidth: row.width, rowHeight: row.height, scroll: log.scrollWidth, client: log.clientWidth };
  });
  if (Math.abs(wrap.panel - panelWidth) > 0.5 || wrap.rowRight > wrap.panelRight + 0.5 || wrap.scroll > wrap.client) fail(`a 200-character chat line overflows Bob's chat panel (${panelWidth} px wide before): ${JSON.stringify(wrap)}`);
  if (!(wrap.rowHeight > 30)) fail(`the 200-character chat line does not wrap in Bob's panel: ${JSON.stringify(wrap)}`);
  log(`a 200-character chat line wraps in Bob's ${wrap.panel} px chat panel (${Math.round(wrap.rowHeight)} px high)`);
  // For people: Ana's view (Bob's avatar in it) and Bob's in false colour.
  await ana.evaluate(() => window.provis.frame());
  await ana.screenshot({ path: path.join(outDir, 'ana.png') });
  // 5b. The lux legend shows in the lux view only (the toolbar's select), and hides again.
  if (await bob.isVisible('#legend')) fail("Bob's lux legend shows in the luminance view");
  await bob.selectOption('#display-mode', '1');
  await bob.waitForSelector('#legend', { state: 'visible', timeout: 5000 }).catch(() => fail("Bob's lux legend does not show in the lux view"));
  await screenshot(bob, 'bob-lux.png');
  await bob.selectOption('#display-mode', '0');
  await bob.waitForSelector('#legend', { state: 'hidden', timeout: 5000 }).catch(() => fail("Bob's lux legend stays when he leaves the lux view"));
  await bob.selectOption('#display-mode', '1');
  await bob.waitForSelector('#legend', { state: 'visible', timeout: 5000 }).catch(() => fail("Bob's lux legend does not show again in the lux view"));
  await bob.selectOption('#display-mode', '0');
  await bob.waitForSelector('#legend', { state: 'hidden', timeout: 5000 }).catch(() => fail("Bob's lux legend stays when he leaves the lux view again"));
  log('the lux legend shows in the lux view and hides when Bob leaves it');

  // 5c. The Lux tool: Bob turns it on with L and clicks the office's floor; a label pins the
  // server's figures at the point (its illuminance, and the carpet's luminance); the click
  // selects nothing; Esc clears the label and ends the tool, the toolbar's button turns it on.
  await bob.evaluate(([eye, target]) => window.provis.setCamera(eye, target), [LUX_EYE, LUX_SPOT]);
  await bob.evaluate(() => document.activeElement && document.activeElement.blur());
  await bob.keyboard.press('l');
  if (!(await bob.evaluate(() => window.provis.lux.active))) fail("Bob's L did not turn the Lux tool on");
  if ((await bob.getAttribute('#lux-toggle', 'aria-pressed')) !== 'true') fail("the toolbar's Lux button does not show the tool on");
  await bob.evaluate(() => window.provis.frame());
  const spotAt = await bob.evaluate((p) => window.provis.project(p), LUX_SPOT);
  await bob.mouse.click(spotAt[0], spotAt[1]);
  await bob.waitForFunction(() => {
    const m = window.provis.lux.markers;
    return m.length === 1 && !m[0].pending;
  }, null, { timeout: 30000 }).catch(async () => fail(`Bob's click on the floor in lux mode got no answer: ${JSON.stringify(await bob.evaluate(() => window.provis.lux))}`));
  await bob.evaluate(() => window.provis.frame());
  const luxMarker = (await bob.evaluate(() => window.provis.lux)).markers[0];
  if (luxMarker.error) fail(`the server refused Bob's lux query: ${luxMarker.error}`);
  if (!(Math.abs(luxMarker.point[1]) < 0.01 && near([luxMarker.point[0], luxMarker.point[2]], [LUX_SPOT[0], LUX_SPOT[2]], 0.05))) fail(`Bob's lux click hit ${JSON.stringify(luxMarker.point)}, not the floor at ${JSON.stringify(LUX_SPOT)}`);
  if (!(luxMarker.normal[1] > 0.999) || luxMarker.object !== 'Floor') fail(`Bob's lux query was not on the floor facing up: ${JSON.stringify(luxMarker)}`);
  if (await bob.evaluate(() => window.provis.state.selected)) fail('a click of the Lux tool selected something');
  const labelText = (await bob.textContent('#lux-labels .lux-label')) || '';
  const labelBox = await bob.evaluate(() => document.querySelector('#lux-labels .lux-label').getBoundingClientRect().toJSON());
  // The label stands just above the point clicked.
  if (!(Math.abs(labelBox.x + labelBox.width / 2 - spotAt[0]) < 3 && labelBox.bottom < spotAt[1] && labelBox.bottom > spotAt[1] - 20)) fail(`Bob's lux label is not at the point clicked (${JSON.stringify(spotAt)}): ${JSON.stringify(labelBox)}`);
  // The server's answer at the same point, asked again: the label gives it.
  const luxAnswer = await bob.evaluate(([p, n]) => window.provis.illuminance(p, n), [luxMarker.point, luxMarker.normal]);
  const figures = /^(\d+) lx · ([\d.]+) cd\/m²$/.exec(labelText);
  if (!figures) fail(`Bob's lux label reads '${labelText}', not 'N lx · L cd/m²'`);
  const [shownLux, shownLuminance] = [Number(figures[1]), Number(figures[2])];
  if (!(luxAnswer.lux > 50 && luxAnswer.lux < 3000)) fail(`an implausible illuminance on the office's floor: ${JSON.stringify(luxAnswer)}`);
  if (shownLux !== Math.round(luxAnswer.lux) || Math.abs(shownLuminance - luxAnswer.luminance) > 0.051 * Math.max(1, luxAnswer.luminance)) fail(`Bob's lux label '${labelText}' is not the server's answer ${JSON.stringify(luxAnswer)}`);
  // The carpet is Lambertian: L = ρE/π (its ρ is 0.28 under the white panels).
  const lambert = (luxAnswer.reflectance * luxAnswer.lux) / Math.PI;
  if (!(Math.abs(luxAnswer.luminance - lambert) < 0.02 * lambert)) fail(`the floor's luminance ${luxAnswer.luminance} cd/m² is not ρE/π = ${lambert.toFixed(2)}`);
  await screenshot(bob, 'bob-lux-label.png');
  await bob.keyboard.press('Escape');
  await bob.waitForFunction(() => !window.provis.lux.active && document.querySelectorAll('#lux-labels .lux-label').length === 0, null, { timeout: 5000 }).catch(() => fail("Bob's Esc did not clear the lux label and end the tool"));
  await bob.click('#lux-toggle');
  if (!(await bob.evaluate(() => window.provis.lux.active))) fail("the toolbar's Lux button did not turn the tool on");
  await bob.click('#lux-toggle');
  if (await bob.evaluate(() => window.provis.lux.active)) fail("the toolbar's Lux button did not turn the tool off");
  await bob.evaluate(([eye, target]) => window.provis.setCamera(eye, target), [BOB_EYE, BOB_TARGET]);
  log(`Bob's Lux tool reads '${labelText}' on the floor at ${luxMarker.point.map((v) => v.toFixed(2)).join(' ')} (the server: ${luxAnswer.lux.toFixed(1)} lx, ${luxAnswer.luminance.toFixed(2)} cd/m², ρ ${luxAnswer.reflectance.toFixed(3)}); Esc clears it`);

  // 6. Undo and redo with the keys. Ana's focus is still in the chat input, whose Ctrl+Z is
  // the text's own: the scene stays.
  if (!(await ana.evaluate(() => document.activeElement && document.activeElement.id === 'chat-input'))) await ana.focus('#chat-input');
  await ana.keyboard.press('Control+z');
  await ana.waitForTimeout(400);
  if (!near(await ana.evaluate((n) => window.provis.objectPosition(n), LAMP), LAMP_TO, 1e-4)) fail('Ctrl+Z typed in the chat input undid the move');
  await ana.evaluate(() => document.activeElement && document.activeElement.blur());
  await ana.keyboard.press('Control+z');
  await waitForPosition(ana, 'Ana', LAMP, gizmoTo, 'after her Ctrl+Z');
  await waitForPosition(bob, 'Bob', LAMP, gizmoTo, "after Ana's Ctrl+Z");
  log(`Ana's Ctrl+Z took the lamp back to ${JSON.stringify(gizmoTo.map((v) => +v.toFixed(3)))} for both`);
  await ana.keyboard.press('Control+Shift+z');
  await waitForPosition(ana, 'Ana', LAMP, LAMP_TO, 'after her Ctrl+Shift+Z');
  await waitForPosition(bob, 'Bob', LAMP, LAMP_TO, "after Ana's Ctrl+Shift+Z");
  log(`Ana's Ctrl+Shift+Z moved it to ${JSON.stringify(LAMP_TO)} again for both`);
  // Bob changed nothing: his Ctrl+Z is refused, and the toast gives the server's reason.
  await bob.evaluate(() => document.activeElement && document.activeElement.blur());
  await bob.keyboard.press('Control+z');
  await bob.waitForFunction(() => window.provis.errors.some((t) => /^undo refused: .*nothing to undo/.test(t)), null, { timeout: 10000 }).catch(async () => {
    fail(`Bob's Ctrl+Z with nothing to undo shows no refusal (toasts: ${JSON.stringify(await bob.evaluate(() => window.provis.errors))})`);
  });
  if (!near(await bob.evaluate((n) => window.provis.objectPosition(n), LAMP), LAMP_TO, 1e-4)) fail("Bob's refused undo moved the lamp");
  log(`Bob's Ctrl+Z is refused: '${(await bob.evaluate(() => window.provis.errors)).filter((t) => /^undo/.test(t)).pop()}'`);

  // The history panel (the toolbar's button) lists the changes, newest first, with names.
  await ana.click('#history-toggle');
  await ana.waitForFunction(() => window.provis.history.state === 'ok' && window.provis.history.rows.length >= 4, null, { timeout: 10000 }).catch(async () => {
    fail(`Ana's history panel did not load (${JSON.stringify(await ana.evaluate(() => window.provis.history)).slice(0, 600)})`);
  });
  const rows = await ana.evaluate(() => window.provis.history.rows);
  const [redoRow, undoRow] = rows;
  const redoRevision = redoRow.revision;
  if (redoRow.verb !== 'redo' || undoRow.verb !== 'undo' || redoRow.author !== 'Ana' || undoRow.author !== 'Ana') fail(`the newest history rows are not Ana's redo and undo: ${JSON.stringify(rows.slice(0, 3))}`);
  if (rows.filter((r) => r.verb === 'undo').length !== 1) fail(`the history has ${rows.filter((r) => r.verb === 'undo').length} undos, not one (the chat's Ctrl+Z must not count): ${JSON.stringify(rows.slice(0, 4))}`);
  const moveRow = rows.find((r) => r.verb === 'move' && r.author === 'Ana' && r.targets.includes(LAMP));
  if (!moveRow) fail(`the history lists no move of ${LAMP} by Ana: ${JSON.stringify(rows.slice(0, 6))}`);
  const panelText = (await ana.textContent('#history-panel')) || '';
  if (!panelText.includes('Ana') || !panelText.includes(LAMP) || !panelText.includes('move')) fail(`the history panel does not show Ana's move: '${panelText.slice(0, 300)}'`);
  if (await ana.$('#history-panel button.restore')) fail('a participant is offered restore in the history panel');
  const opened = await ana.evaluate(async (rev) => {
    const a = document.querySelector(`#history-panel tr[data-revision="${rev}"] a.open`);
    if (!a || a.target !== '_blank') return { error: 'no link opening in a new tab' };
    const r = await fetch(a.href);
    return { href: a.getAttribute('href'), status: r.status, text: (await r.text()).slice(0, 20) };
  }, moveRow.revision);
  if (opened.status !== 200 || !opened.text.startsWith('#VRML V2.0')) fail(`the history's 'open' link of revision ${moveRow.revision} gives no scene: ${JSON.stringify(opened)}`);
  await ana.screenshot({ path: path.join(outDir, 'ana-history.png') });
  log(`Ana's history panel lists ${rows.length} changes: ${rows.slice(0, 3).map((r) => `${r.revision} ${r.author} ${r.verb} ${r.targets}`).join('; ')}; 'open' ${opened.href} is VRML`);

  // 7. Bob walks (the walk mode of the toolbar, W held): Ana sees his avatar follow.
  await bob.selectOption('#nav-mode', 'walk');
  const walkFrom = await bob.evaluate(() => window.provis.camera);
  if (walkFrom.mode !== 'walk') fail(`Bob's navigation mode is ${walkFrom.mode}, not walk`);
  await bob.evaluate(() => document.activeElement && document.activeElement.blur());
  // Hold W until Bob has walked 0.3 m (at 1.4 m/s; slow frames on a loaded machine take longer).
  await bob.keyboard.down('KeyW');
  await bob
    .waitForFunction((from) => {
      const p = window.provis.camera.position;
      return Math.hypot(p[0] - from[0], p[2] - from[2]) > 0.3;
    }, walkFrom.position, { timeout: 10000, polling: 50 })
    .catch(() => {});
  await bob.keyboard.up('KeyW');
  const walkTo = await bob.evaluate(() => window.provis.camera);
  const walked = Math.hypot(walkTo.position[0] - walkFrom.position[0], walkTo.position[2] - walkFrom.position[2]);
  if (!(walked > 0.2) || Math.abs(walkTo.position[1] - walkFrom.position[1]) > 1e-6) {
    fail(`W did not walk Bob forward on the floor plane (${JSON.stringify(walkFrom.position)} → ${JSON.stringify(walkTo.position)})`);
  }
  try {
    await ana.waitForFunction(([id, p]) => {
      const a = window.provis.avatarPosition(id);
      return a && a.every((v, i) => Math.abs(v - p[i]) < 1e-3);
    }, [bobState.user, walkTo.position], { timeout: 10000 });
  } catch {
    fail(`Ana does not see Bob's avatar where he walked (${JSON.stringify(await ana.evaluate((id) => window.provis.avatarPosition(id), bobState.user))} vs ${JSON.stringify(walkTo.position)})`);
  }
  log(`Bob walked ${walked.toFixed(2)} m; Ana sees his avatar there`);

  // 8. Bob's connection drops: a close his viewer did not ask for. He is offline at first, so
  // his first attempts fail and Ana's move happens while he is away.
  await bob.selectOption('#nav-mode', 'orbit');
  const bobOld = await bob.evaluate(() => ({ user: window.provis.state.user, epoch: window.provis.reconnect.epoch }));
  await bob.evaluate(() => new Promise((resolve) => {
    const ws = window.provis.session.ws;
    ws.addEventListener('close', () => resolve());
    ws.close(4000, 'test');
  }));
  await bob.context().setOffline(true);
  await ana.waitForFunction((id) => !window.provis.state.users.some((u) => u.id === id), bobOld.user, { timeout: 10000 }).catch(() => fail("Ana does not see Bob's dropped connection leave"));
  await ana.evaluate(([n, to]) => window.provis.moveObject(n, to), [LAMP, LAMP_AWAY]);
  const awayRevision = await ana.evaluate(() => window.provis.state.revision);
  // Waiting after a failed attempt, the status bar counting down (checked at one instant:
  // on a loaded machine the next attempt may start between two looks).
  await bob.waitForFunction(() => {
    const r = window.provis.reconnect;
    return r.state === 'waiting' && r.attempt >= 1 && /^reconnecting in \d+ s…$/.test(document.getElementById('status-connection').textContent);
  }, null, { timeout: 10000, polling: 50 }).catch(async () => {
    fail(`Bob's viewer made no reconnection attempt while offline, or its status bar does not count down (${JSON.stringify(await bob.evaluate(() => ({ ...window.provis.reconnect, shown: document.getElementById('status-connection').textContent })))})`);
  });
  await bob.screenshot({ path: path.join(outDir, 'bob-reconnecting.png') });
  await bob.context().setOffline(false);
  try {
    await bob.waitForFunction(() => window.provis.reconnect.reconnects === 1 && window.provis.state.connected, null, { timeout: 20000 });
  } catch {
    fail(`Bob's viewer did not reconnect by itself (${JSON.stringify(await bob.evaluate(() => window.provis.reconnect))})`);
  }
  const back = await bob.evaluate(() => ({ ...window.provis.reconnect, state: window.provis.state, shown: document.getElementById('status-connection').textContent }));
  if (!back.resumed) fail(`Bob's reconnection got a snapshot instead of resuming: ${JSON.stringify(back).slice(0, 400)}`);
  if (back.state.user === bobOld.user || back.epoch !== bobOld.epoch) fail(`Bob's reconnection: user ${bobOld.user} → ${back.state.user}, epoch ${bobOld.epoch} → ${back.epoch}`);
  if (!(back.joinedRevision > awayRevision)) fail(`Bob's new join (revision ${back.joinedRevision}) is not after Ana's move (revision ${awayRevision}): the test did not make him miss it`);
  if (!/^(re)?connected$/.test(back.shown)) fail(`Bob's status bar says '${back.shown}' once reconnected`);
  await waitForPosition(bob, 'Bob', LAMP, LAMP_AWAY, 'after resuming (Ana moved it while he was away)');
  if (back.state.gaps) fail(`Bob's session saw ${back.state.gaps} revision gaps`);
  if (back.state.users.filter((u) => u.name === 'Bob').length !== 1) fail(`Bob's users list after resuming: ${JSON.stringify(back.state.users)}`);
  await ana.waitForFunction((id) => window.provis.state.users.filter((u) => u.name === 'Bob').length === 1 && window.provis.avatarPosition(id) !== null, back.state.user, { timeout: 10000 }).catch(async () => {
    fail(`Ana does not see Bob's new avatar alone (${JSON.stringify(await ana.evaluate(() => window.provis.state.users))})`);
  });
  // Ana's open history panel caught up with the move (an applied event refreshes it).
  await ana.waitForFunction((n) => {
    const h = window.provis.history;
    return h.rows.length && h.rows[0].verb === 'move' && h.rows[0].targets.includes(n);
  }, LAMP, { timeout: 10000 }).catch(() => fail("Ana's open history panel did not refresh after her move"));
  log(`Bob's dropped connection came back by itself after ${back.drops} drop(s): resumed (user ${bobOld.user} → ${back.state.user}, joined at revision ${back.joinedRevision} > Ana's move at ${awayRevision}), lamp at ${JSON.stringify(LAMP_AWAY)}, status '${back.shown}'`);

  // A drop that cannot resume (an epoch of another run, as after a server restart): the
  // welcome brings a snapshot and Bob's viewer rebuilds from it.
  const meshesBefore = back.state.meshes;
  await bob.evaluate(() => {
    window.provis.session.epoch = 'another-run';
    window.provis.session.ws.close(4000, 'test');
  });
  await ana.evaluate(([n, to]) => window.provis.moveObject(n, to), [LAMP, LAMP_SNAP]);
  try {
    await bob.waitForFunction(() => window.provis.reconnect.reconnects === 2 && window.provis.state.connected, null, { timeout: 20000 });
  } catch {
    fail(`Bob's viewer did not reconnect after the second drop (${JSON.stringify(await bob.evaluate(() => window.provis.reconnect))})`);
  }
  if (await bob.evaluate(() => window.provis.reconnect.resumed)) fail('a resume with a wrong epoch was resumed');
  await waitForPosition(bob, 'Bob', LAMP, LAMP_SNAP, 'after reconnecting with a snapshot');
  await bob.waitForFunction(() => window.provis.state.geometryRevision === window.provis.state.sceneRevision, null, { timeout: 10000 }).catch(() => fail("Bob's viewer did not load the scene again after the snapshot"));
  const rebuilt = await bob.evaluate(() => window.provis.state);
  if (rebuilt.meshes !== meshesBefore || rebuilt.mismatches) fail(`Bob's rebuilt scene: ${rebuilt.meshes} meshes (had ${meshesBefore}), ${rebuilt.mismatches} misplaced`);
  await waitForLighting(bob, 'Bob', rebuilt.sceneRevision, 60000);
  log(`a drop that could not resume: Bob rebuilt from a snapshot (${rebuilt.meshes} meshes, all in place, lit), lamp at ${JSON.stringify(LAMP_SNAP)}`);
  await closeUser(bob, 'Bob');

  // 9. Dana, a designer, restores the revision of Ana's redo from her history panel.
  const dana = await openUser(base, 'Dana', 'designer');
  await dana.evaluate(() => window.provis.showHistory(true));
  const restoreButton = `#history-panel tr[data-revision="${redoRevision}"] button.restore`;
  await dana.waitForSelector(restoreButton, { timeout: 10000 }).catch(async () => {
    fail(`Dana's history panel offers no restore of revision ${redoRevision} (${JSON.stringify(await dana.evaluate(() => window.provis.history)).slice(0, 500)})`);
  });
  let asked = null;
  dana.once('dialog', (d) => {
    asked = d.message();
    d.accept();
  });
  await dana.click(restoreButton);
  for (const [who, page] of [['Ana', ana], ['Dana', dana]]) {
    await waitForPosition(page, who, LAMP, LAMP_TO, `after Dana restored revision ${redoRevision}`);
    await page.waitForFunction(() => window.provis.state.geometryRevision === window.provis.state.sceneRevision, null, { timeout: 10000 }).catch(() => fail(`${who}'s viewer did not load the restored scene`));
    const st = await page.evaluate(() => window.provis.state);
    if (st.mismatches || st.meshes !== meshesBefore) fail(`${who}'s viewer after the restore: ${st.meshes} meshes (had ${meshesBefore}), ${st.mismatches} placed elsewhere than the server's world matrices`);
  }
  if (!asked || !asked.includes(String(redoRevision))) fail(`Dana was not asked to confirm the restore (dialog: ${asked})`);
  await dana.waitForFunction(() => window.provis.history.rows[0]?.verb === 'restore' && window.provis.history.rows[0]?.author === 'Dana', null, { timeout: 10000 }).catch(() => fail("Dana's history does not show her restore first"));
  log(`Dana restored revision ${redoRevision} from her history panel: she and Ana show the lamp at ${JSON.stringify(LAMP_TO)}, ${meshesBefore} meshes in the server's frames`);
  await constructeurStep(base, dana, ana);

  // 9b. The Expert: the power budget passes in both panels; Dana adds a 300 W heater and both
  // panels turn the power rule red, naming the heater, outlined in 3D; Ana's click on the
  // finding selects it and frames it; Dana removes it and the rule passes again.
  const powerRow = (page) => page.evaluate(() => {
    const e = window.provis.expert;
    const row = e.rows.find((r) => r.rule === 'power-budget') || null;
    const li = document.querySelector('#expert-panel li[data-rule="power-budget"]');
    return { sceneRevision: e.sceneRevision, row, outlined: e.outlined, dom: li ? { className: li.className, text: li.textContent } : null };
  });
  const waitPower = async (page, who, state, minScene, what) => {
    await page
      .waitForFunction(([st, min]) => {
        const e = window.provis.expert;
        const row = e.rows.find((r) => r.rule === 'power-budget');
        return e.sceneRevision != null && e.sceneRevision >= min && row && row.state === st;
      }, [state, minScene], { timeout: 20000 })
      .catch(async () => fail(`${who}'s Expert panel does not show the power rule ${state} ${what}: ${JSON.stringify(await powerRow(page)).slice(0, 600)}`));
    return powerRow(page);
  };
  for (const [who, page] of [['Ana', ana], ['Dana', dana]]) await waitPower(page, who, 'pass', 0, 'before the heater');
  await dana.evaluate((tree) => window.provis.session.order({ type: 'edit', tree }), HEATER_TREE);
  const heaterScene = await dana.evaluate(() => window.provis.state.sceneRevision);
  for (const [who, page] of [['Ana', ana], ['Dana', dana]]) {
    const seen = await waitPower(page, who, 'fail', heaterScene, 'after the heater came');
    const finding = seen.row.findings[0];
    if (seen.row.text !== 'power-budget: 300 W of 150 W' || finding.objects[0] !== HEATER || finding.severity !== 'error') fail(`${who}'s power row: ${JSON.stringify(seen.row)}`);
    if (!seen.dom || !/\bfail\b/.test(seen.dom.className) || !seen.dom.text.includes('300 W of 150 W')) fail(`${who}'s panel does not show the power rule red: ${JSON.stringify(seen.dom)}`);
    await page.waitForFunction((h) => window.provis.expert.outlined[h] === 'error', HEATER, { timeout: 10000 }).catch(() => fail(`${who}'s viewer does not outline the heater`));
  }
  await ana.click('#expert-panel li[data-rule="power-budget"] button.finding');
  await ana.waitForFunction((h) => window.provis.state.selected === h, HEATER, { timeout: 5000 }).catch(() => fail("Ana's click on the power finding did not select the heater"));
  const framed = await ana.evaluate((h) => {
    const c = window.provis.worldCentre(h);
    return { centre: c, screen: window.provis.project(c), eye: window.provis.camera.position, width: window.innerWidth, height: window.innerHeight };
  }, HEATER);
  const away = Math.hypot(...framed.eye.map((v, i) => v - framed.centre[i]));
  const [sx, sy] = framed.screen;
  if (!(sx > 0 && sx < framed.width && sy > 0 && sy < framed.height) || away > 4) fail(`Ana's click did not frame the heater: ${JSON.stringify(framed)}`);
  await screenshot(ana, 'ana-expert.png');
  log(`both panels turned the power rule red at scene revision ${heaterScene} (300 W of 150 W, the heater outlined); Ana's click selected it and framed it from ${away.toFixed(2)} m`);
  await dana.evaluate((h) => window.provis.session.order({ type: 'remove', object: h }), HEATER);
  const removedScene = await dana.evaluate(() => window.provis.state.sceneRevision);
  for (const [who, page] of [['Ana', ana], ['Dana', dana]]) {
    const seen = await waitPower(page, who, 'pass', removedScene, 'after the heater went');
    if (Object.keys(seen.outlined).length) fail(`${who}'s viewer still outlines ${JSON.stringify(seen.outlined)}`);
  }
  await ana.evaluate(([eye, target]) => window.provis.setCamera(eye, target), [ANA_EYE, BOB_TARGET]);
  log('Dana removed the heater: the power rule passes again in both panels');
  await mechanismStep(base, dana, ana);
  await libraryDropStep(dana, ana);
  await viewStateStep(dana, ana);
  await anchorSnapStep(dana, ana);
  await sliderStep(dana, ana);
  await rulesStep(dana, ana);
  await gridsStep(dana);
  await closeUser(dana, 'Dana');

  // 10. Protection profiles (R12): Olga, an admin, protects the lamp with her object panel's
  // editor (only designers, and Dana, may move it and what it holds). Ana, a participant,
  // sees the rule on its shade, inherited from the lamp, with a lock, and on the lamp its own;
  // her viewer offers no gizmo and refuses the move, and so does the server. Olga clears it:
  // Ana may move again.
  const SHADE = 'LampShade'; // a part of the lamp
  const olga = await openUser(base, 'Olga', 'admin');
  if ((await olga.evaluate(() => window.provis.state.role)) !== 'admin') fail(`Olga was invited as an admin and is a ${await olga.evaluate(() => window.provis.state.role)}`);
  await olga.evaluate((n) => window.provis.select(n), LAMP);
  await olga.click('#object-protection button.protection-edit');
  await olga.selectOption('#object-protection select[name="move-choice"]', 'designer');
  await olga.fill('#object-protection input[name="move-users"]', 'Dana');
  await olga.screenshot({ path: path.join(outDir, 'olga-protect.png') });
  await olga.click('#object-protection button.protection-save');
  await ana.waitForFunction((n) => window.provis.protection.profiles[n], LAMP, { timeout: 10000 }).catch(async () => {
    fail(`Ana did not get the profile Olga set on the lamp (Olga's toasts: ${JSON.stringify(await olga.evaluate(() => window.provis.errors))})`);
  });
  const lampProfile = await ana.evaluate((n) => window.provis.protection.profiles[n], LAMP);
  if (JSON.stringify(lampProfile) !== JSON.stringify({ move: { role: 'designer', users: ['Dana'] } })) fail(`the profile Olga's editor set on the lamp: ${JSON.stringify(lampProfile)}`);
  await olga.waitForFunction(() => {
    const r = window.provis.protection.rows.find((x) => x.action === 'move');
    return r && r.source === 'own' && r.allowed && !window.provis.protection.editing;
  }, null, { timeout: 10000 }).catch(async () => fail(`Olga's panel does not show the lamp's own rule open to her: ${JSON.stringify(await olga.evaluate(() => window.provis.protection))}`));
  const panelOf = (page) => page.evaluate(() => {
    const tr = document.querySelector('#object-protection tr[data-action="move"]');
    return {
      shown: !document.getElementById('object-protection').hidden,
      text: tr ? [...tr.querySelectorAll('td, span')].filter((e) => !e.children.length).map((e) => e.textContent).join(' · ') : null,
      locked: !!tr && tr.classList.contains('locked') && !!tr.querySelector('td.lock svg'),
      hint: document.getElementById('object-hint').textContent,
      edit: !document.querySelector('#object-protection button.protection-edit').hidden,
      gizmo: window.provis.gizmo.object,
    };
  });
  const moveRowIs = (page, want) => page.waitForFunction((w) => {
    const r = window.provis.protection.rows.find((x) => x.action === 'move');
    return r && window.provis.protection.object === w.object && r.source === w.source && r.from === w.from && r.allowed === w.allowed;
  }, want, { timeout: 10000 }).catch(async () => fail(`Ana's protection section is not ${JSON.stringify(want)}: ${JSON.stringify(await page.evaluate(() => window.provis.protection))}`));
  await ana.evaluate((n) => window.provis.select(n), SHADE);
  await moveRowIs(ana, { object: SHADE, source: 'inherited', from: LAMP, allowed: false });
  const onShade = await panelOf(ana);
  if (!onShade.shown || !onShade.locked || !/designers and above, and Dana/.test(onShade.text) || !onShade.text.includes(`from ${LAMP}`)) fail(`Ana's protection section for the shade: ${JSON.stringify(onShade)}`);
  if (onShade.hint !== `Protected: only designers and above, and Dana may move it (the profile of ${LAMP}).`) fail(`Ana's hint for the protected shade: '${onShade.hint}'`);
  if (onShade.gizmo !== null) fail(`Ana's viewer offers a gizmo on the protected shade (on ${onShade.gizmo})`);
  if (onShade.edit) fail('a participant is offered the protection editor');
  await ana.evaluate((n) => window.provis.select(n), LAMP);
  await moveRowIs(ana, { object: LAMP, source: 'own', from: LAMP, allowed: false });
  const onLamp = await panelOf(ana);
  if (!onLamp.locked || !onLamp.text.includes('own profile') || onLamp.gizmo !== null) fail(`Ana's protection section for the lamp: ${JSON.stringify(onLamp)}`);
  const localRefusal = await ana.evaluate((n) => window.provis.moveObject(n, [2, 0.75, 1.5]).then(() => null, (e) => ({ code: e.code, reason: e.reason })), LAMP);
  if (!localRefusal || localRefusal.code !== 'forbidden' || !localRefusal.reason.includes(`'${LAMP}' is protected`)) fail(`Ana's viewer did not refuse the protected move: ${JSON.stringify(localRefusal)}`);
  // The server refuses it too: the lamp's own profile, and through it its shade's.
  const serverRefusals = await ana.evaluate(([lamp, shade]) => {
    const p = window.provis;
    const t = p.world.transformOf(lamp);
    const refusal = (e) => ({ code: e.code, reason: e.reason });
    return Promise.all([
      p.session.order({ type: 'acquire', object: lamp }).then(() => null, refusal),
      p.session.order({ type: 'move', object: lamp, transform: { ...t, translation: [2, 0.75, 1.5] } }).then(() => null, refusal),
      p.session.order({ type: 'acquire', object: shade }).then(() => null, refusal),
    ]);
  }, [LAMP, SHADE]);
  if (serverRefusals.some((r) => !r || r.code !== 'forbidden' || !/protected/.test(r.reason)) || !serverRefusals[2].reason.includes(LAMP)) fail(`the server did not refuse Ana's protected acquire and move: ${JSON.stringify(serverRefusals)}`);
  await waitForPosition(olga, 'Olga', LAMP, LAMP_TO, "after Ana's refused moves");
  const anaProtect = await ana.evaluate((n) => window.provis.protect(n, null).then(() => null, (e) => e.code), LAMP);
  if (anaProtect !== 'forbidden') fail(`a participant's protect order was not refused (got ${anaProtect})`);
  if (!(await ana.evaluate(() => window.provis.errors.some((t) => /^protect refused: /.test(t))))) fail("Ana's refused protect order shows no toast");
  await ana.screenshot({ path: path.join(outDir, 'ana-protected.png') });
  log(`Olga protected the lamp from her editor; Ana sees '${onShade.text}' on the shade, no gizmo, hint '${onShade.hint}'; her viewer and the server refuse the move ('${serverRefusals[2].reason}')`);
  await olga.click('#object-protection button.protection-edit');
  await olga.click('#object-protection button.protection-clear');
  await ana.waitForFunction((n) => {
    const p = window.provis;
    const r = p.protection.rows.find((x) => x.action === 'move');
    return !p.protection.profiles[n] && r && r.source === 'none' && r.allowed && p.gizmo.object === n;
  }, LAMP, { timeout: 10000 }).catch(async () => fail(`Ana's panel after Olga cleared the profile: ${JSON.stringify(await ana.evaluate(() => ({ ...window.provis.protection, gizmo: window.provis.gizmo.object })))}`));
  await ana.evaluate(() => window.provis.select(null));
  log('Olga cleared the profile: Ana sees no rule on the lamp and gets the gizmo back');

  // 10b. The see rule: while Ana drags the lamp with the gizmo, Olga keeps it to herself
  // with her editor (see: Olga, and admins). Ana's viewer loses it (nodes, meshes, lease, her
  // selection and drag, which end without a word to the server), her /api/scene lacks it,
  // her orders on it are refused as on an unknown object, and what Olga does to it reaches
  // her as `hidden` events; Olga still has it. Olga clears the rule: Ana gets it back.
  const lampParts = await olga.evaluate((n) => [...window.provis.world.meshes.keys()].filter((m) => window.provis.world.ancestry(m).includes(n)), LAMP);
  if (!lampParts.length) fail(`Olga's lamp has no meshes of its own: ${JSON.stringify(lampParts)}`);
  const anaSees = await ana.evaluate(() => window.provis.state);
  const lampClass = await ana.evaluate((n) => window.provis.session.objects.get(n).class, LAMP);
  await ana.evaluate((n) => window.provis.select(n), LAMP);
  await ana.waitForFunction((n) => window.provis.gizmo.object === n, LAMP, { timeout: 10000 }).catch(() => fail('Ana selected the lamp again and got no gizmo'));
  await ana.evaluate(() => window.provis.frame());
  const { grip: anaGrip, step: anaStep } = await xHandle(ana, 'Ana', LAMP);
  await ana.mouse.down();
  for (let k = 1; k <= 3; k++) await ana.mouse.move(anaGrip[0] + anaStep[0] * k, anaGrip[1] + anaStep[1] * k);
  await ana.waitForFunction((n) => {
    const p = window.provis;
    const l = p.session.leases.get(n);
    return p.gizmo.dragging && p.gizmo.moving === n && l && l.holder === p.session.user;
  }, LAMP, { timeout: 10000 }).catch(async () => fail(`Ana's gizmo drag of the lamp did not take its lease: ${JSON.stringify(await ana.evaluate(() => ({ gizmo: window.provis.gizmo, leases: window.provis.state.leases })))}`));
  log(`Ana drags the lamp with the gizmo (her lease on it), ${anaSees.meshes} meshes`);
  await olga.evaluate((n) => window.provis.select(n), LAMP);
  await olga.click('#object-protection button.protection-edit');
  const seeField = () => olga.evaluate(() => ({ choice: document.querySelector('#object-protection select[name="see-choice"]')?.value, users: document.querySelector('#object-protection input[name="see-users"]')?.value }));
  const seeBlank = await seeField();
  if (seeBlank.choice !== 'inherit' || seeBlank.users !== '') fail(`Olga's editor on the unprotected lamp: see ${JSON.stringify(seeBlank)}`);
  await olga.selectOption('#object-protection select[name="see-choice"]', 'admins');
  await olga.fill('#object-protection input[name="see-users"]', 'Olga');
  await olga.click('#object-protection button.protection-save');
  await olga.waitForFunction((n) => JSON.stringify(window.provis.protection.profiles[n]) === JSON.stringify({ see: { users: ['Olga'] } }), LAMP, { timeout: 10000 }).catch(async () => {
    fail(`the see rule Olga's editor set: ${JSON.stringify(await olga.evaluate(() => ({ profiles: window.provis.protection.profiles, toasts: window.provis.errors })))}`);
  });
  await ana.waitForFunction(([n, parts]) => {
    const p = window.provis;
    const w = p.world;
    return !w.nodes.has(n) && parts.every((m) => !w.meshes.has(m) && !w.nodes.has(m)) && !p.session.objects.has(n) && !p.session.leases.has(n) && p.state.selected === null && p.gizmo.object === null && !p.gizmo.dragging && p.gizmo.moving === null && !p.camera.suspended;
  }, [LAMP, lampParts], { timeout: 10000 }).catch(async () => {
    fail(`Ana's viewer did not lose the lamp Olga keeps to herself, or her drag of it goes on: ${JSON.stringify(await ana.evaluate((n) => ({ node: window.provis.world.nodes.has(n), object: window.provis.session.objects.has(n), selected: window.provis.state.selected, gizmo: window.provis.gizmo, camera: window.provis.camera, leases: window.provis.state.leases }), LAMP))}`);
  });
  log("Olga's see rule reached Ana: the lamp and her drag of it are gone");
  // The rest of her drag (the pointer still down) does nothing.
  const anaRevision = await ana.evaluate(() => window.provis.state.revision);
  for (let k = 4; k <= 6; k++) await ana.mouse.move(anaGrip[0] + anaStep[0] * k, anaGrip[1] + anaStep[1] * k);
  await ana.mouse.up();
  const anaHid = await ana.evaluate(() => ({ state: window.provis.state, gizmo: window.provis.gizmo, toasts: window.provis.errors }));
  if (anaHid.state.meshes !== anaSees.meshes - lampParts.length || anaHid.state.selected !== null || anaHid.gizmo.dragging || anaHid.gizmo.moving !== null) fail(`Ana's viewer after the lamp was hidden from her: ${JSON.stringify({ meshes: anaHid.state.meshes, had: anaSees.meshes, lampParts, selected: anaHid.state.selected, gizmo: anaHid.gizmo })}`);
  if (!anaHid.toasts.some((t) => t === `${LAMP} is no longer shown to you: your move of it ended`)) fail(`Ana was not told her drag of the hidden lamp ended: ${JSON.stringify(anaHid.toasts.slice(-5))}`);
  const sceneNames = (page) => page.evaluate(async () => {
    const r = await fetch(`${window.provis.projectInfo.base}api/scene`, { cache: 'no-store' });
    return (await r.json()).objects.map((o) => o.name);
  });
  const anaScene = await sceneNames(ana);
  if (anaScene.some((n) => lampParts.includes(n)) || anaScene.length < anaHid.state.meshes) fail(`Ana's /api/scene under Olga's see rule: ${JSON.stringify(anaScene)}`);
  const anaHidden = await ana.evaluate(async (n) => {
    window.provis.select(n);
    const selected = window.provis.state.selected;
    const order = await window.provis.session.order({ type: 'acquire', object: n }).then(() => null, (e) => e.code);
    return { selected, order };
  }, LAMP);
  if (anaHidden.selected !== null || anaHidden.order !== 'unknown-object') fail(`Ana could select or order the hidden lamp: ${JSON.stringify(anaHidden)}`);
  // Olga still has it, and sees her own rule on it.
  const olgaSees = await olga.evaluate(([n, parts]) => ({
    node: window.provis.world.nodes.has(n),
    meshes: parts.filter((m) => window.provis.world.meshes.has(m)).length,
    see: window.provis.protection.rows.find((r) => r.action === 'see'),
  }), [LAMP, lampParts]);
  if (!olgaSees.node || olgaSees.meshes !== lampParts.length || !olgaSees.see || olgaSees.see.source !== 'own' || !olgaSees.see.allowed || olgaSees.see.text !== 'Olga (and admins)') fail(`Olga's view of the lamp she keeps to herself: ${JSON.stringify(olgaSees)}`);
  const olgaScene = await sceneNames(olga);
  if (!lampParts.every((n) => olgaScene.includes(n))) fail(`Olga's /api/scene lacks the lamp: ${JSON.stringify(olgaScene)}`);
  // Ana's drag may have moved it: Olga puts it back (what her acquire, move and release do
  // to the hidden lamp reaches Ana as hidden events and an empty change, revisions in a row).
  await olga.waitForFunction((n) => !window.provis.session.leases.has(n), LAMP, { timeout: 10000 }).catch(() => fail("Ana's lease on the lamp she may no longer see did not end"));
  await olga.evaluate(([n, to]) => window.provis.moveObject(n, to), [LAMP, LAMP_TO]);
  const olgaRevision = await olga.evaluate(() => window.provis.state.revision);
  await ana.waitForFunction((rev) => window.provis.state.revision >= rev, olgaRevision, { timeout: 10000 }).catch(() => fail(`Ana's viewer did not follow the revisions to ${olgaRevision}`));
  const anaFollowed = await ana.evaluate(() => window.provis.state);
  if (anaFollowed.gaps || !(anaFollowed.hidden >= anaHid.state.hidden + 2) || anaFollowed.meshes !== anaHid.state.meshes) fail(`Ana's viewer while Olga moved the hidden lamp: ${JSON.stringify({ gaps: anaFollowed.gaps, hidden: [anaHid.state.hidden, anaFollowed.hidden], meshes: anaFollowed.meshes, revision: [anaRevision, anaFollowed.revision] })}`);
  await ana.screenshot({ path: path.join(outDir, 'ana-lamp-hidden.png') });
  log(`Olga kept the lamp to herself from her editor while Ana dragged it: Ana's viewer lost its ${lampParts.length} meshes, her drag and selection ended, her /api/scene lacks it, her acquire is 'unknown-object'; Olga's moves reached her as ${anaFollowed.hidden - anaHid.state.hidden} hidden events`);
  await olga.click('#object-protection button.protection-edit');
  const seeSet = await seeField();
  if (seeSet.choice !== 'admins' || seeSet.users !== 'Olga') fail(`Olga's editor on the lamp she keeps to herself: see ${JSON.stringify(seeSet)}`);
  await olga.selectOption('#object-protection select[name="see-choice"]', 'inherit');
  await olga.click('#object-protection button.protection-save');
  await ana.waitForFunction(([n, parts, to, cls]) => {
    const p = window.provis;
    const s = p.state;
    const at = p.objectPosition(n);
    return parts.every((m) => p.world.meshes.has(m)) && p.session.objects.get(n)?.class === cls && s.geometryRevision === s.sceneRevision && at && at.every((v, i) => Math.abs(v - to[i]) < 1e-4);
  }, [LAMP, lampParts, LAMP_TO, lampClass], { timeout: 20000 }).catch(async () => {
    fail(`Ana did not get the lamp back when Olga cleared the see rule: ${JSON.stringify(await ana.evaluate(([n, parts]) => ({ meshes: parts.filter((m) => window.provis.world.meshes.has(m)), object: window.provis.session.objects.get(n), at: window.provis.objectPosition(n), state: window.provis.state }), [LAMP, lampParts]))}`);
  });
  const anaBack = await ana.evaluate(() => window.provis.state);
  if (anaBack.meshes !== anaSees.meshes || anaBack.mismatches || anaBack.gaps) fail(`Ana's scene with the lamp back: ${anaBack.meshes} meshes (had ${anaSees.meshes}), ${anaBack.mismatches} misplaced, ${anaBack.gaps} revision gaps`);
  if (await olga.evaluate((n) => window.provis.protection.profiles[n] ?? null, LAMP)) fail("Olga's editor set to inherit did not clear the lamp's profile");
  const anaSceneBack = await sceneNames(ana);
  if (!lampParts.every((n) => anaSceneBack.includes(n))) fail(`Ana's /api/scene lacks the lamp shown again: ${JSON.stringify(anaSceneBack)}`);
  await ana.evaluate((n) => window.provis.select(n), LAMP);
  await ana.waitForFunction((n) => window.provis.gizmo.object === n, LAMP, { timeout: 10000 }).catch(() => fail('Ana gets no gizmo on the lamp shown again'));
  await ana.evaluate(() => window.provis.select(null));
  log(`Olga cleared the see rule: Ana has the lamp back (${lampParts.length} meshes, at ${JSON.stringify(LAMP_TO)}, ${anaBack.meshes} in all) and may move it`);
  await closeUser(olga, 'Olga');

  // 10a. The gizmo stays on screen: with the lamp's pivot ~50 px from the right edge of Ana's
  // view, the gizmo shrinks (its handles reach the edge, not beyond), and grows back when the
  // lamp is in the middle again.
  await ana.evaluate((n) => window.provis.select(n), LAMP);
  await ana.waitForFunction((n) => window.provis.gizmo.object === n, LAMP, { timeout: 10000 }).catch(() => fail('Ana gets no gizmo on the lamp'));
  const edge = await ana.evaluate(async ([n, eye]) => {
    const p = window.provis;
    const pivot = p.pivotPosition(n);
    // Turn the view left (the target moves left of the lamp) until the lamp nears the right edge.
    const dir = [pivot[0] - eye[0], 0, pivot[2] - eye[2]];
    const left = [dir[2], 0, -dir[0]];
    const len = Math.hypot(left[0], left[2]);
    for (let k = 0; k < 400; k++) {
      const t = (k * 0.01) / len;
      p.setCamera(eye, [pivot[0] + left[0] * t, pivot[1], pivot[2] + left[2] * t]);
      const [x] = p.project(pivot);
      if (x > window.innerWidth - 50) {
        await p.frame();
        await p.frame();
        return { x: p.project(pivot)[0], width: window.innerWidth, height: window.innerHeight };
      }
    }
    return null;
  }, [LAMP, ANA_EYE]);
  if (!edge || edge.x >= edge.width) fail(`Ana's view cannot put the lamp near its right edge: ${JSON.stringify(edge)}`);
  const expected = (edge.width - edge.x) / (((0.6 * 1.9) / 8) * edge.height);
  await ana.waitForFunction((s) => Math.abs(window.provis.gizmo.size - s) < 0.02, Math.max(0.3, Math.min(0.8, expected)), { timeout: 10000 }).catch(async () => fail(`Ana's gizmo did not shrink near the edge (size ${await ana.evaluate(() => window.provis.gizmo.size)}, expected ${expected.toFixed(3)}, pivot at x ${edge.x.toFixed(1)} of ${edge.width})`));
  const shrunk = await ana.evaluate(() => window.provis.gizmo.size);
  await ana.evaluate(([eye, n]) => window.provis.setCamera(eye, window.provis.pivotPosition(n)), [ANA_EYE, LAMP]);
  await ana.waitForFunction(() => Math.abs(window.provis.gizmo.size - 0.8) < 1e-9, null, { timeout: 10000 }).catch(() => fail("Ana's gizmo did not grow back with the lamp in the middle"));
  await ana.evaluate(() => window.provis.select(null));
  log(`Ana's gizmo shrank to ${shrunk.toFixed(2)} with the lamp ${Math.round(edge.width - edge.x)} px from the edge, and grew back to 0.8`);

  // 11. A viewer cannot move.
  const carl = await openUser(base, 'Carl', 'viewer');
  const carlRole = await carl.evaluate(() => window.provis.state.role);
  if (carlRole !== 'viewer') fail(`Carl asked for the viewer role and got ${carlRole}`);
  const carlMove = await carl.evaluate((n) => window.provis.moveObject(n, [2, 0.75, 1.5]).then(() => null, (e) => e.code || e.message), LAMP);
  if (carlMove !== 'forbidden') fail(`a viewer's move was not refused as forbidden (got ${carlMove})`);
  const direct = await carl.evaluate((n) => window.provis.session.order({ type: 'acquire', object: n }).then(() => null, (e) => e.code), LAMP);
  if (direct !== 'forbidden') fail(`the server let a viewer take a lease (got ${direct})`);
  await carl.screenshot({ path: path.join(outDir, 'carl.png') });
  log('a viewer cannot move (refused by the viewer and by the server)');

  // Carl signs out: the page comes back without a session, and says how to come in.
  if (dataDir) {
    await Promise.all([carl.waitForNavigation(), carl.click('#signout')]);
    await carl.waitForFunction(() => window.provis && window.provis.failed, null, { timeout: 20000 }).catch(() => fail('after signing out, Carl\'s viewer did not fail to join'));
    const notice = await carl.evaluate(() => ({ failed: window.provis.failed, text: document.getElementById('notice').textContent, hidden: document.getElementById('notice').hidden }));
    if (notice.hidden || !/lets in its users only: open your invitation link/.test(notice.text) || notice.failed !== notice.text) fail(`Carl's page after signing out: ${JSON.stringify(notice)}`);
    if ((await carl.context().cookies()).some((c) => c.name === 'provis_session' && c.value)) fail('the session cookie is still there after signing out');
    await ana.waitForFunction(() => !window.provis.state.users.some((u) => u.name === 'Carl'), null, { timeout: 10000 }).catch(() => fail('Carl is still among the users after signing out'));
    await carl.screenshot({ path: path.join(outDir, 'carl-signed-out.png') });
    log(`Carl signed out; his page says '${notice.text}'`);
  }

  for (const [who, page] of [['Ana', ana], ['Carl', carl]]) await closeUser(page, who);

  // 12. Several projects per server (issue #23): the store holds a second project, the
  // Cornell box. Fay (invited on every project) lands on the default project at the root,
  // where the switcher lists both; /p/box is redirected to /p/box/, whose scene loads and is
  // lit with every URL of the page under /p/box/; the switcher's office link opens
  // /p/office/. Gus, invited on the box only, lands on /p/box/.
  if (!process.env.PROVIS_URL) {
    const fay = await openUser(base, 'Fay', 'participant');
    await fay.waitForFunction(() => window.provis.projectInfo.state !== 'idle', null, { timeout: 10000 }).catch(() => fail("Fay's viewer never got /api/projects"));
    const atRoot = await fay.evaluate(() => window.provis.projectInfo);
    const rootNames = atRoot.entries.map((e) => e.name);
    if (atRoot.state !== 'ok' || atRoot.base !== '/' || !atRoot.switcher || !rootNames.includes(OFFICE) || !rootNames.includes(BOX)) fail(`Fay's project switcher at the root: ${JSON.stringify(atRoot)}`);
    // The listing marks the default project: the root names it.
    const rootShown = await fay.evaluate(() => ({ shown: document.getElementById('project-name').textContent, title: document.title }));
    if (atRoot.name !== OFFICE || rootShown.shown !== OFFICE || rootShown.title !== `${OFFICE} · Provis`) fail(`Fay's page at the root does not name the default project: ${JSON.stringify({ ...rootShown, atRoot })}`);
    const requests = [];
    fay.on('request', (r) => requests.push(r.url()));
    fay.on('websocket', (ws) => requests.push(ws.url()));
    await fay.goto(`${base}/p/${BOX}`);
    if (fay.url() !== `${base}/p/${BOX}/`) fail(`/p/${BOX} was not redirected to /p/${BOX}/ (at ${fay.url()})`);
    await waitReady(fay, 'Fay');
    await fay.evaluate(() => window.provis.select('TallBlock'));
    const inBox = await fay.evaluate(() => ({
      state: window.provis.state,
      project: window.provis.projectInfo,
      title: document.title,
      shown: document.getElementById('project-name').textContent,
      ws: window.provis.session.url,
      nodes: ['Box', 'TallBlock', 'DeskLamp'].map((n) => window.provis.world.nodes.has(n)),
    }));
    if (inBox.project.base !== `/p/${BOX}/` || inBox.project.name !== BOX || inBox.shown !== BOX || inBox.title !== `${BOX} · Provis`) fail(`Fay's page at /p/${BOX}/ does not name its project: ${JSON.stringify({ project: inBox.project, shown: inBox.shown, title: inBox.title })}`);
    if (!inBox.ws.endsWith(`/p/${BOX}/ws`)) fail(`Fay's WebSocket at /p/${BOX}/ is ${inBox.ws}`);
    if (JSON.stringify(inBox.nodes) !== '[true,true,false]' || inBox.state.meshes < 3 || inBox.state.mismatches) fail(`Fay's scene at /p/${BOX}/ is not the box: ${JSON.stringify({ nodes: inBox.nodes, meshes: inBox.state.meshes, mismatches: inBox.state.mismatches })}`);
    const boxLit = await waitForLighting(fay, 'Fay', 0, 240000);
    const boxTextures = Object.keys(await fay.evaluate(() => window.provis.textureVersions)).length;
    if (!boxTextures) fail(`Fay's box shows no radiosity texture (lighting ${JSON.stringify(boxLit)})`);
    await fay.evaluate(() => window.provis.showHistory(true));
    await fay.waitForFunction(() => window.provis.history.state === 'ok', null, { timeout: 10000 }).catch(async () => fail(`the box's history panel: ${JSON.stringify(await fay.evaluate(() => window.provis.history))}`));
    const boxSwitcher = await fay.evaluate(() => window.provis.projectInfo);
    const current = boxSwitcher.entries.filter((e) => e.current).map((e) => e.name);
    if (!boxSwitcher.switcher || JSON.stringify(current) !== JSON.stringify([BOX]) || !boxSwitcher.entries.some((e) => e.name === OFFICE && e.href === `/p/${OFFICE}/`)) fail(`Fay's project switcher at /p/${BOX}/: ${JSON.stringify(boxSwitcher)}`);
    await screenshot(fay, 'fay-box.png');
    // Every URL of the project went under /p/box/ (the listing and the viewer's files are the root's).
    const paths = requests.map((u) => new URL(u).pathname);
    const stray = paths.filter((p) => /^\/(ws|api\/(scene|lighting|history|revisions)|textures|docs)(\/|$)/.test(p));
    if (stray.length) fail(`Fay's page at /p/${BOX}/ fetched the default project's URLs: ${JSON.stringify(stray.slice(0, 10))}`);
    for (const want of ['ws', 'api/scene', 'api/lighting', 'api/history', 'textures/', 'docs/TallBlock']) {
      if (!paths.some((p) => p.startsWith(`/p/${BOX}/${want}`))) fail(`Fay's page at /p/${BOX}/ never asked for /p/${BOX}/${want} (asked ${JSON.stringify([...new Set(paths)].slice(0, 30))})`);
    }
    log(`Fay opened /p/${BOX}/: ${inBox.state.meshes} meshes lit (${boxLit.state}, ${boxTextures} textures), every project URL under /p/${BOX}/, the switcher lists ${boxSwitcher.entries.map((e) => `${e.name}${e.current ? '*' : ''} (${e.role})`).join(', ')}`);
    await fay.click('#project-switcher summary');
    await Promise.all([fay.waitForURL(`${base}/p/${OFFICE}/`, { timeout: 20000 }).catch(() => fail(`the switcher's ${OFFICE} link did not open /p/${OFFICE}/ (at ${fay.url()})`)), fay.click(`#project-list li[data-project="${OFFICE}"] a`)]);
    await waitReady(fay, 'Fay');
    const inOffice = await fay.evaluate((n) => ({ lamp: window.provis.world.nodes.has(n), name: window.provis.projectInfo.name, at: window.provis.objectPosition(n) }), LAMP);
    if (!inOffice.lamp || inOffice.name !== OFFICE || !near(inOffice.at, LAMP_TO, 1e-4)) fail(`Fay's page at /p/${OFFICE}/ is not the default project as it is: ${JSON.stringify(inOffice)}`);
    log(`the switcher's link opened /p/${OFFICE}/: the default project, the lamp where Dana restored it`);
    await closeUser(fay, 'Fay');
    const gus = await openUser(base, 'Gus', 'participant', true, { project: BOX });
    await gus.waitForFunction(() => window.provis.projectInfo.state !== 'idle', null, { timeout: 10000 }).catch(() => fail("Gus's viewer never got /api/projects"));
    const gusProject = await gus.evaluate(() => ({ ...window.provis.projectInfo, role: window.provis.state.role, box: window.provis.world.nodes.has('TallBlock') }));
    if (gusProject.base !== `/p/${BOX}/` || !gusProject.box || gusProject.role !== 'participant') fail(`Gus, invited on ${BOX} only: ${JSON.stringify(gusProject)}`);
    // No other project is open to him: one project listed, no switcher.
    if (JSON.stringify(gusProject.entries.map((e) => e.name)) !== JSON.stringify([BOX]) || gusProject.switcher) fail(`Gus's project listing (${BOX} only): ${JSON.stringify(gusProject)}`);
    log(`Gus, invited on ${BOX} only, landed on /p/${BOX}/ as a ${gusProject.role}`);
    await closeUser(gus, 'Gus');
  }

  // 13. A server without a store keeps no history: the panel says so (its /api/history is
  // 404), lists no projects (no switcher), and there is no account to sign out of.
  if (!process.env.PROVIS_URL) {
    const memory = await startServer({ ephemeral: true });
    const eve = await openUser(memory, 'Eve', null, false);
    await eve.click('#history-toggle');
    await eve.waitForFunction(() => window.provis.history.state === 'none', null, { timeout: 10000 }).catch(async () => {
      fail(`the history panel of a server without a store: ${JSON.stringify(await eve.evaluate(() => window.provis.history))}`);
    });
    const none = (await eve.textContent('#history-body')) || '';
    if (!/keeps no history/.test(none)) fail(`the history panel of a server without a store says '${none}'`);
    if (await eve.isVisible('#signout')) fail('a server without accounts offers to sign out');
    await eve.waitForFunction(() => window.provis.projectInfo.state !== 'idle', null, { timeout: 10000 }).catch(() => fail("Eve's viewer never got an answer from /api/projects"));
    const eveProject = await eve.evaluate(() => window.provis.projectInfo);
    if (eveProject.state !== 'none' || eveProject.switcher) fail(`the project switcher of a server without a store: ${JSON.stringify(eveProject)}`);
    await closeUser(eve, 'Eve');
    log(`on a server without a store the history panel says '${none}'`);
  }
}

async function cleanup(failed) {
  if (browser && failed) {
    // What each user saw when it failed.
    for (const [i, page] of pages.entries()) {
      await page.screenshot({ path: path.join(outDir, `failure-${i}.png`) }).catch(() => {});
    }
  }
  if (browser) await browser.close().catch(() => {});
  for (const server of servers) await stopServer(server);
  if (dataDir) {
    fs.rmSync(dataDir, { recursive: true, force: true });
    dataDir = null;
  }
}

const watchdog = setTimeout(() => {
  console.error(`e2e FAILED: timed out after ${overallTimeout / 1000} s`);
  cleanup().finally(() => process.exit(1));
}, overallTimeout);

try {
  await run();
  log('PASSED');
  await cleanup();
  clearTimeout(watchdog);
  process.exit(0);
} catch (e) {
  console.error(`e2e FAILED: ${e instanceof TestFailure ? e.message : e.stack || e}`);
  for (const serverLog of serverLogs) {
    if (serverLog.length) console.error(`--- server output (last 4000 chars) ---\n${serverLog.join('').slice(-4000)}`);
  }
  await cleanup(true);
  clearTimeout(watchdog);
  process.exit(1);
}
