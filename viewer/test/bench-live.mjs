// The live image's benchmark in a real browser (issue #25, "A live image that keeps up"):
// starts `provis serve SCENE --ephemeral`, opens user B's viewer in Debian's Chromium (WebGL
// on SwiftShader) and, from user A (a bare WebSocket in a second page, no viewer), moves an
// object back and forth; per move it measures, on the one clock of the machine (epoch ms):
//   - server: from A sending the `move` to B receiving the first `texture` event of the
//     moved scene revision (the server's own first update, as B's socket hears it),
//   - first: to B's viewer drawing a frame with the first texture version of that revision
//     uploaded (viewer/src/main.js `provis.live`),
//   - all: to B's frame with every texture of that first update uploaded,
//   - converged: to B's frame with every texture announced up to the converged status,
//   - the long tasks (PerformanceObserver 'longtask', > 50 ms) on B's page from the move to
//     then (+ 300 ms), their count and the longest, B's frame rate over that time, and the
//     bytes B fetched for it (resource timing: /textures/…, /api/scene).
// Prints one line per move, then p50 and p95 (nearest rank); --json prints a JSON summary.
//
//   node viewer/test/bench-live.mjs [--scene FILE] [--object NAME] [--moves N]
//                                   [--step METRES] [--mgf-up z|y] [--viewport WxH]
//                                   [--viewer DIR] [--page-query Q] [--why] [--json]
//                                   [-- serve options]
//
// Default: ../shared/scenes/mgf/office3/office.mgf, chair1, 10 moves of 0.15 m along X (one
// out, the next back), B's viewport 1024x700, this checkout's viewer (`--viewer`: another
// one's, with the `provis.live` hook, for an A/B). Before the moves, B idles 3 s: its frame
// rate and long tasks with no texture arriving (SwiftShader draws on the CPU: most frames
// are long tasks of their own at this size; a smaller --viewport shows the textures' part).
// --page-query adds to B's page URL (`textures=f16`: half floats instead of RGB9E5); --why
// prints each move's longest animation frame (Long Animation Frames API: its rendering time
// and its longest scripts). Environment: PROVIS_BIN (default target/release/provis), CHROMIUM
// (default /usr/bin/chromium). Wrap it in `flock /work/build.lock` on a shared machine.
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const here = path.dirname(fileURLToPath(import.meta.url));
const repo = path.resolve(here, '..', '..');

function parseArgs(argv) {
  const o = {
    scene: path.resolve(repo, '..', 'shared', 'scenes', 'mgf', 'office3', 'office.mgf'),
    object: 'chair1',
    moves: 10,
    step: 0.15,
    mgfUp: 'z',
    json: false,
    serve: [],
    timeout: 60000,
    viewport: [1024, 700],
    viewer: path.join(repo, 'viewer'),
  };
  for (let i = 0; i < argv.length; i++) {
    const a = argv[i];
    const next = () => {
      if (i + 1 >= argv.length) throw new Error(`${a} needs a value`);
      return argv[++i];
    };
    if (a === '--scene') o.scene = path.resolve(next());
    else if (a === '--object') o.object = next();
    else if (a === '--moves') o.moves = Number(next());
    else if (a === '--step') o.step = Number(next());
    else if (a === '--mgf-up') o.mgfUp = next();
    else if (a === '--json') o.json = true;
    else if (a === '--viewport') o.viewport = next().split('x').map(Number);
    else if (a === '--viewer') o.viewer = path.resolve(next());
    else if (a === '--page-query') o.pageQuery = next();
    else if (a === '--why') o.why = true;
    else if (a === '--') o.serve = argv.slice(i + 1), (i = argv.length);
    else throw new Error(`unknown option ${a}`);
  }
  if (!(o.moves >= 1)) throw new Error('--moves must be at least 1');
  return o;
}

const opts = parseArgs(process.argv.slice(2));
const bin = process.env.PROVIS_BIN || path.join(repo, 'target', 'release', 'provis');
const chromiumPath = process.env.CHROMIUM || '/usr/bin/chromium';

function log(message) {
  if (!opts.json) console.log(message);
}

/** `provis serve SCENE --ephemeral` on a free port; resolves with [process, URL]. */
function startServer() {
  if (!fs.existsSync(bin)) throw new Error(`no provis binary at ${bin} (cargo build --release -p provis)`);
  if (!fs.existsSync(opts.scene)) throw new Error(`no scene at ${opts.scene}`);
  const up = opts.scene.toLowerCase().endsWith('.mgf') ? ['--mgf-up', opts.mgfUp] : [];
  const args = ['serve', opts.scene, '--addr', '127.0.0.1:0', '--ephemeral', ...up, '--viewer', opts.viewer, ...opts.serve];
  const server = spawn(bin, args, { cwd: repo, stdio: ['ignore', 'pipe', 'pipe'] });
  const out = [];
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`the server printed no URL in 120 s:\n${out.join('')}`)), 120000);
    const onData = (chunk) => {
      out.push(chunk.toString());
      const m = out.join('').match(/http:\/\/127\.0\.0\.1:(\d+)/);
      if (m) {
        clearTimeout(timer);
        resolve([server, `http://127.0.0.1:${m[1]}`]);
      }
    };
    server.stdout.on('data', onData);
    server.stderr.on('data', onData);
    server.on('exit', (code) => reject(new Error(`the server exited (${code}):\n${out.join('')}`)));
  });
}

/** Observers on B's page before its scripts run: long tasks and resources, kept. */
function instrument() {
  window.__bench = { longtasks: [], resources: [], loaf: [] };
  // Long animation frames (Chromium): what a long frame spent its time on, by script.
  try {
    new PerformanceObserver((l) => {
      for (const e of l.getEntries()) {
        window.__bench.loaf.push({
          at: performance.timeOrigin + e.startTime,
          duration: e.duration,
          render: e.renderStart ? e.startTime + e.duration - e.renderStart : 0,
          scripts: e.scripts.map((x) => ({ what: `${x.invoker}${x.sourceFunctionName ? ` ${x.sourceFunctionName}` : ''} (${(x.sourceURL || '').split('/').pop()})`, duration: x.duration })),
        });
      }
    }).observe({ type: 'long-animation-frame', buffered: true });
  } catch {}
  performance.setResourceTimingBufferSize(100000);
  new PerformanceObserver((l) => {
    for (const e of l.getEntries()) window.__bench.longtasks.push({ at: performance.timeOrigin + e.startTime, duration: e.duration });
  }).observe({ type: 'longtask', buffered: true });
  new PerformanceObserver((l) => {
    for (const e of l.getEntries()) {
      window.__bench.resources.push({ name: e.name, at: performance.timeOrigin + e.startTime, end: performance.timeOrigin + e.responseEnd, bytes: e.transferSize || e.encodedBodySize });
    }
  }).observe({ type: 'resource', buffered: true });
}

/** User A: a WebSocket of a page at the server's origin (no viewer), joined as a participant. */
async function userA(page, base) {
  await page.goto(`${base}/api/lighting`);
  await page.evaluate(
    (url) =>
      new Promise((resolve, reject) => {
        const ws = new WebSocket(url);
        const a = { ws, applied: new Map(), accepted: new Map(), id: 0 };
        window.__a = a;
        ws.onopen = () => ws.send(JSON.stringify({ type: 'hello', v: 1, name: 'A', role: 'participant' }));
        ws.onerror = () => reject(new Error('A: WebSocket error'));
        ws.onmessage = (m) => {
          const msg = JSON.parse(m.data);
          if (msg.type === 'welcome') {
            a.user = msg.user ?? msg.you ?? null;
            resolve();
          } else if (msg.type === 'accepted') a.accepted.set(msg.id, msg.revision);
          else if (msg.type === 'error' && msg.id != null) a.accepted.set(msg.id, `error ${msg.code}: ${msg.reason}`);
          else if (msg.type === 'event' && msg.event.body.type === 'applied') a.applied.set(msg.event.revision, msg.event.body.scene_revision);
        };
      }),
    base.replace(/^http/, 'ws') + '/ws',
  );
}

/** Waits until B shows every texture announced and the lighting of `revision` is final. */
async function settled(page, revision, timeout) {
  await page.waitForFunction(
    (min) => {
      const p = window.provis;
      const s = p.state;
      const shown = Object.keys(s.textures).every((n) => (p.textureVersions[n] ?? -1) >= s.textures[n]);
      const l = p.lighting;
      return shown && l && (l.state === 'converged' || l.state === 'not-converged' || l.state === 'failed') && l.scene_revision >= min;
    },
    revision,
    { timeout, polling: 50 },
  );
}

function quantile(xs, q) {
  const v = xs.filter((x) => Number.isFinite(x)).sort((a, b) => a - b);
  if (!v.length) return NaN;
  return v[Math.min(v.length, Math.max(1, Math.ceil(q * v.length))) - 1];
}

/** The figures of one move from B's timeline, A's send time `t0` and the moved `revision`. */
function figures(t, t0, revision) {
  const events = t.events.filter((e) => e.at >= t0 && e.sceneRevision >= revision);
  const statuses = t.lighting.filter((s) => s.at >= t0 && s.sceneRevision >= revision);
  const firstStatus = statuses.find((s) => s.state !== 'converging');
  const finalStatus = statuses.find((s) => s.state === 'converged' || s.state === 'not-converged' || s.state === 'failed');
  const server = events.length ? events[0].at - t0 : NaN;
  const shownAt = (e) => {
    const s = t.shown.find((d) => d.at >= e.at && d.name === e.name && d.version >= e.version);
    return s ? s.at : NaN;
  };
  const upTo = (status) => (status ? events.filter((e) => e.at <= status.at) : events);
  const firstBatch = upTo(firstStatus);
  const finalBatch = upTo(finalStatus);
  const first = Math.min(...firstBatch.map(shownAt)) - t0;
  const all = Math.max(...firstBatch.map(shownAt)) - t0;
  const converged = Math.max(...finalBatch.map(shownAt)) - t0;
  const end = t0 + Math.max(converged, all, 0) + 300;
  const tasks = t.longtasks.filter((l) => l.at + l.duration >= t0 && l.at <= end);
  const bytes = (re) => t.resources.filter((r) => r.at >= t0 && r.at <= end && re.test(r.name)).reduce((s, r) => s + r.bytes, 0);
  const uploads = (t.uploads || []).filter((u) => u.at >= t0 && u.at <= end);
  // The longest long animation frame of the window and where its time went.
  const frame = t.loaf.filter((l) => l.at + l.duration >= t0 && l.at <= end).sort((a, b) => b.duration - a.duration)[0];
  const why = frame ? `${frame.duration.toFixed(0)} ms: render ${frame.render.toFixed(0)}; ${frame.scripts.sort((a, b) => b.duration - a.duration).slice(0, 3).map((x) => `${x.what} ${x.duration.toFixed(0)}`).join(', ')}` : '';
  return {
    server,
    first,
    all,
    converged,
    overServer: first - server,
    textures: firstBatch.length,
    texturesFinal: finalBatch.length,
    longTasks: tasks.length,
    longestMs: tasks.reduce((m, l) => Math.max(m, l.duration), 0),
    textureBytes: bytes(/\/textures\//),
    uploadFrames: uploads.length,
    uploadMaxMs: uploads.reduce((m, u) => Math.max(m, u.ms), 0),
    renderMaxMs: uploads.reduce((m, u) => Math.max(m, u.renderMs ?? 0), 0),
    longestFrame: why,
    sceneBytes: bytes(/\/api\/scene/),
    end,
  };
}

async function main() {
  const [server, base] = await startServer();
  let browser;
  try {
    browser = await chromium.launch({
      executablePath: chromiumPath,
      headless: true,
      args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync', '--enable-unsafe-swiftshader', '--use-angle=swiftshader', '--enable-precise-memory-info'],
    });
    const bContext = await browser.newContext({ viewport: { width: opts.viewport[0], height: opts.viewport[1] } });
    const b = await bContext.newPage();
    const errors = [];
    b.on('pageerror', (e) => errors.push(e.message));
    await b.addInitScript(instrument);
    const t0 = Date.now();
    await b.goto(`${base}/?name=B&role=viewer${opts.pageQuery ? `&${opts.pageQuery}` : ''}`);
    await b.waitForFunction(() => window.provis && (window.provis.ready || window.provis.failed), null, { timeout: 120000 });
    await settled(b, 0, 600000);
    const load = await b.evaluate(() => ({
      textures: Object.keys(window.provis.state.textures).length,
      meshes: window.provis.state.meshes,
      bytes: window.__bench.resources.reduce((s, r) => s + r.bytes, 0),
    }));
    log(`B loaded ${base} in ${((Date.now() - t0) / 1000).toFixed(1)} s: ${load.meshes} meshes, ${load.textures} textures, ${(load.bytes / 1e6).toFixed(1)} MB`);
    const start = await b.evaluate((name) => window.provis.world.transformOf(name), opts.object);
    if (!start) throw new Error(`the scene has no object ${opts.object}`);
    // Idle: what B's page costs with no texture arriving (SwiftShader draws on the CPU).
    const idle = await b.evaluate(async () => {
      const from = performance.timeOrigin + performance.now();
      const f0 = window.provis.frames;
      await new Promise((r) => setTimeout(r, 3000));
      const to = performance.timeOrigin + performance.now();
      const tasks = window.__bench.longtasks.filter((l) => l.at >= from && l.at <= to);
      return { fps: ((window.provis.frames - f0) / (to - from)) * 1000, longTasks: tasks.length, longestMs: tasks.reduce((m, l) => Math.max(m, l.duration), 0) };
    });
    log(`B idle for 3 s: ${idle.fps.toFixed(1)} fps, ${idle.longTasks} long tasks, the longest ${idle.longestMs.toFixed(0)} ms`);
    const aContext = await browser.newContext();
    const a = await aContext.newPage();
    await userA(a, base);
    const rows = [];
    let fetched0 = await b.evaluate(() => window.provis.live.textures?.bytes ?? 0);
    log('move  server   first     all  conv.  first−server  textures  long tasks  longest  fps   tex MB  scene MB  upload frames  longest upload  their render   (ms from A\'s move; textures: of the first update / until converged)');
    for (let k = 0; k < opts.moves; k++) {
      const transform = { ...start, translation: [start.translation[0] + (k % 2 === 0 ? opts.step : 0), start.translation[1], start.translation[2]] };
      const id = k + 1;
      const frames0 = await b.evaluate(() => window.provis.frames);
      const sent = await a.evaluate(
        ({ id, object, transform }) => {
          const at = performance.timeOrigin + performance.now();
          window.__a.ws.send(JSON.stringify({ type: 'order', id, order: { type: 'move', object, transform } }));
          return at;
        },
        { id, object: opts.object, transform },
      );
      const revision = await a.evaluate(async (id) => {
        const a = window.__a;
        for (let i = 0; i < 1000 && !a.accepted.has(id); i++) await new Promise((r) => setTimeout(r, 10));
        const r = a.accepted.get(id);
        if (typeof r !== 'number') throw new Error(`move ${id}: ${r ?? 'no answer'}`);
        for (let i = 0; i < 1000 && !a.applied.has(r); i++) await new Promise((r) => setTimeout(r, 10));
        return a.applied.get(r);
      }, id);
      await settled(b, revision, opts.timeout);
      await new Promise((r) => setTimeout(r, 400));
      const t = await b.evaluate(() => ({ ...window.provis.live, ...window.__bench, frames: window.provis.frames, fetched: window.provis.live.textures?.bytes }));
      const f = figures(t, sent, revision);
      // Fetches in the texture worker are not in the page's resource timing: its byte count.
      if (t.fetched != null) {
        f.textureBytes += t.fetched - fetched0;
        fetched0 = t.fetched;
      }
      f.fps = ((t.frames - frames0) / Math.max(1, f.end - sent)) * 1000;
      rows.push(f);
      log(
        `${String(k + 1).padStart(4)} ${f.server.toFixed(0).padStart(7)} ${f.first.toFixed(0).padStart(7)} ${f.all.toFixed(0).padStart(7)} ${f.converged.toFixed(0).padStart(6)} ${f.overServer.toFixed(0).padStart(13)} ${`${f.textures}/${f.texturesFinal}`.padStart(9)} ${String(f.longTasks).padStart(11)} ${f.longestMs.toFixed(0).padStart(8)} ${f.fps.toFixed(1).padStart(4)} ${(f.textureBytes / 1e6).toFixed(2).padStart(8)} ${(f.sceneBytes / 1e6).toFixed(2).padStart(9)} ${String(f.uploadFrames).padStart(14)} ${f.uploadMaxMs.toFixed(1).padStart(15)} ${f.renderMaxMs.toFixed(1).padStart(13)}${opts.why ? `  longest frame ${f.longestFrame}` : ''}`,
      );
      await new Promise((r) => setTimeout(r, 300));
    }
    const keys = ['server', 'first', 'all', 'converged', 'overServer', 'textures', 'texturesFinal', 'longTasks', 'longestMs', 'fps', 'textureBytes', 'sceneBytes', 'uploadFrames', 'uploadMaxMs', 'renderMaxMs'];
    const summary = {};
    for (const key of keys) summary[key] = { p50: quantile(rows.map((r) => r[key]), 0.5), p95: quantile(rows.map((r) => r[key]), 0.95) };
    if (opts.json) {
      console.log(JSON.stringify({ scene: path.relative(repo, opts.scene), object: opts.object, moves: opts.moves, load, idle, summary, rows }, null, 1));
    } else {
      for (const q of ['p50', 'p95']) {
        const s = (k, d = 0) => summary[k][q].toFixed(d);
        log(`${q.padStart(4)} ${s('server').padStart(7)} ${s('first').padStart(7)} ${s('all').padStart(7)} ${s('converged').padStart(6)} ${s('overServer').padStart(13)} ${`${s('textures')}/${s('texturesFinal')}`.padStart(9)} ${s('longTasks').padStart(11)} ${s('longestMs').padStart(8)} ${s('fps', 1).padStart(4)} ${(summary.textureBytes[q] / 1e6).toFixed(2).padStart(8)} ${(summary.sceneBytes[q] / 1e6).toFixed(2).padStart(9)} ${s('uploadFrames').padStart(14)} ${s('uploadMaxMs', 1).padStart(15)} ${s('renderMaxMs', 1).padStart(13)}`);
      }
    }
    const stats = await b.evaluate(() => window.provis.live.textures ?? null);
    if (stats) log(`B's texture table over the run: ${stats.deltas} deltas, ${stats.full} whole atlases, ${(stats.bytes / 1e6).toFixed(1)} MB fetched, ${(stats.texels / 1e6).toFixed(1)} M texels uploaded`);
    if (errors.length) console.error(`B's page errors: ${errors.join(' | ')}`);
  } finally {
    if (browser) await browser.close();
    server.kill('SIGTERM');
  }
}

main().then(
  () => process.exit(0),
  (e) => {
    console.error(`bench-live: ${e.stack || e}`);
    process.exit(1);
  },
);
