// The Expert panel: the `expert` report (docs/protocol.md) of the latest checked scene
// revision, one row per rule (pass / fail / not run) with each finding's value against its
// limit, the offending objects outlined in 3D (red boxes for errors, amber for warnings:
// not the selection's blue box, not the lease tints), and a click on a finding selects and
// frames its objects. It updates with every report. Text from the server goes through
// textContent.
import * as THREE from 'three';

/** Outline colours by severity. */
export const OUTLINE_COLOURS = { error: 0xff4040, warning: 0xffb020 };

/** The rules in the order the Expert runs them (crates/expert RULE_IDS); others follow. */
const RULE_ORDER = ['power-budget', 'floor-load', 'collision', 'support'];

/** A number as the Expert's messages write it: at most `digits` decimals, trailing zeros dropped. */
export function fmtNumber(x, digits = 1) {
  if (x == null || !Number.isFinite(x)) return '–';
  const s = x.toFixed(digits);
  return s.includes('.') ? s.replace(/0+$/, '').replace(/\.$/, '') : s;
}

/**
 * One finding's figures: `156 W of 150 W` for budgets and loads, `50 mm (limit 5 mm)` for the
 * geometric rules (a depth or a clearance against a tolerance).
 */
export function findingFigures(f) {
  // Degrees close up to the number (30°), other units after a space (50 mm).
  const sep = f.unit === '°' ? '' : ' ';
  const v = `${fmtNumber(f.value)}${sep}${f.unit}`;
  const l = `${fmtNumber(f.limit)}${sep}${f.unit}`;
  return f.rule === 'power-budget' || f.rule === 'floor-load' ? `${v} of ${l}` : `${v} (limit ${l})`;
}

/**
 * The panel's rows for a report ({findings, passed, skipped}): one per rule, in the Expert's
 * order, each {rule, state: 'fail' | 'warn' | 'pass' | 'skipped', text, findings: [{text,
 * severity, objects, message}]}; `fail` when a finding is an error, `warn` when all are
 * warnings. The text of a failing rule is its first finding's (`power-budget: 156 W of 150 W`)
 * and how many more there are.
 */
export function expertRows(report) {
  if (!report) return [];
  const byRule = new Map();
  const row = (rule) => {
    if (!byRule.has(rule)) byRule.set(rule, { rule, state: 'pass', text: `${rule}: passed`, findings: [] });
    return byRule.get(rule);
  };
  for (const id of report.passed || []) row(id);
  for (const s of report.skipped || []) Object.assign(row(s.rule), { state: 'skipped', text: `${s.rule}: not run (${s.reason})` });
  for (const f of report.findings || []) {
    const r = row(f.rule);
    r.findings.push({ text: `${f.rule}: ${findingFigures(f)}`, severity: f.severity, objects: f.objects.slice(), message: f.message });
  }
  for (const r of byRule.values()) {
    if (!r.findings.length) continue;
    r.state = r.findings.some((f) => f.severity === 'error') ? 'fail' : 'warn';
    r.text = r.findings[0].text + (r.findings.length > 1 ? ` (+${r.findings.length - 1} more)` : '');
  }
  const rank = (rule) => {
    const i = RULE_ORDER.indexOf(rule);
    return i < 0 ? RULE_ORDER.length : i;
  };
  return [...byRule.values()].sort((a, b) => rank(a.rule) - rank(b.rule) || a.rule.localeCompare(b.rule));
}

/**
 * The objects to outline: name → severity (`error` wins over `warning`), for the names in
 * `known` (objects this viewer has).
 */
export function offendingObjects(report, known) {
  const out = new Map();
  for (const f of (report && report.findings) || []) {
    for (const name of f.objects) {
      if (!known.has(name)) continue;
      if (out.get(name) !== 'error') out.set(name, f.severity === 'error' ? 'error' : 'warning');
    }
  }
  return out;
}

/**
 * Where the camera goes to frame a box (world `min`, `max`) seen from `from`: the same
 * direction from the box's centre, far enough that a sphere round the box fits the vertical
 * field of view `fovDeg` with room around it (at least 1 m away). {position, target}.
 */
export function focusView(min, max, from, fovDeg) {
  const centre = [0, 1, 2].map((i) => (min[i] + max[i]) / 2);
  const radius = Math.max(Math.hypot(max[0] - min[0], max[1] - min[1], max[2] - min[2]) / 2, 0.05);
  let dir = [0, 1, 2].map((i) => from[i] - centre[i]);
  let len = Math.hypot(...dir);
  if (len < 1e-6) {
    dir = [0, 0.5, 1];
    len = Math.hypot(...dir);
  }
  const half = THREE.MathUtils.degToRad(fovDeg) / 2;
  const distance = Math.max(1, (1.6 * radius) / Math.sin(half));
  const position = dir.map((d, i) => centre[i] + (d / len) * distance);
  return { position, target: centre };
}

/** The Expert panel and its outlines. */
export class ExpertPanel {
  /**
   * @param {object} o
   * @param {import('three').Scene} o.scene where the outlines are drawn
   * @param {import('./world.js').World} o.world
   * @param {HTMLElement} o.box the panel
   * @param {(names: string[]) => void} o.focus selects and frames a finding's objects
   * @param {() => void} [o.onRules] opens the rules pane (a "Rules…" button in the head)
   */
  constructor({ scene, world, box, focus, onRules }) {
    this.world = world;
    this.box = box;
    this.focus = focus;
    this.onRules = onRules;
    /** The latest `expert` message ({scene_revision, report}), or null. */
    this.latest = null;
    /** The rows shown (expertRows). */
    this.rows = [];
    /** Outlined objects: name → severity. */
    this.outlined = new Map();
    /** Reports received. */
    this.received = 0;
    this.group = new THREE.Group();
    this.group.name = 'expert-outlines';
    scene.add(this.group);
    this.helpers = new Map(); // name -> Box3Helper
  }

  /** Takes an `expert` message: the rows and the outlines follow it. */
  setReport(msg) {
    this.latest = msg;
    this.received++;
    this.rows = expertRows(msg.report);
    this.render();
    this.refreshOutlines();
  }

  /** Whether the latest report has findings (whose objects are outlined). */
  hasFindings() {
    return !!(this.latest && this.latest.report && this.latest.report.findings && this.latest.report.findings.length) || this.helpers.size > 0;
  }

  /** Brings the outlines up to date with the report and the objects' places. */
  refreshOutlines() {
    this.outlined = offendingObjects(this.latest && this.latest.report, this.world.nodes);
    for (const [name, helper] of this.helpers) {
      if (!this.outlined.has(name)) {
        this.group.remove(helper);
        helper.dispose();
        this.helpers.delete(name);
      }
    }
    for (const [name, severity] of this.outlined) {
      let helper = this.helpers.get(name);
      if (!helper) {
        helper = new THREE.Box3Helper(new THREE.Box3(), OUTLINE_COLOURS[severity]);
        helper.name = `expert:${name}`;
        this.helpers.set(name, helper);
        this.group.add(helper);
      }
      helper.material.color.setHex(OUTLINE_COLOURS[severity]);
      const bounds = this.world.boundsOf(name);
      // A little larger than the object, so that it does not hide under the selection's box.
      if (!bounds.isEmpty()) bounds.expandByScalar(0.02);
      helper.box.copy(bounds);
      helper.visible = !bounds.isEmpty();
    }
  }

  render() {
    const box = this.box;
    box.replaceChildren();
    const head = document.createElement('div');
    head.className = 'head';
    const fails = this.rows.filter((r) => r.state === 'fail').length;
    const warns = this.rows.filter((r) => r.state === 'warn').length;
    head.textContent = this.latest
      ? `Expert · scene ${this.latest.scene_revision} · ${fails ? `${fails} failed` : warns ? `${warns} with warnings` : 'all passed'}`
      : 'Expert · no report yet';
    head.className = `head ${fails ? 'fail' : warns ? 'warn' : 'pass'}`;
    box.appendChild(head);
    if (this.onRules) {
      const rules = document.createElement('button');
      rules.type = 'button';
      rules.id = 'expert-rules';
      rules.textContent = 'Rules…';
      rules.title = "The project's Expert rules";
      rules.addEventListener('click', () => this.onRules());
      head.appendChild(rules);
    }
    const list = document.createElement('ul');
    for (const r of this.rows) {
      const li = document.createElement('li');
      li.className = `rule ${r.state}`;
      li.dataset.rule = r.rule;
      const body = document.createElement('div');
      body.className = 'body';
      li.appendChild(body);
      if (!r.findings.length) {
        body.textContent = r.text;
      } else {
        for (const f of r.findings) {
          const b = document.createElement('button');
          b.type = 'button';
          b.className = `finding ${f.severity}`;
          b.textContent = `${f.text}${f.objects.length ? ` — ${f.objects.join(', ')}` : ''}`;
          b.title = f.message;
          b.addEventListener('click', () => this.focus(f.objects));
          body.appendChild(b);
        }
      }
      list.appendChild(li);
    }
    box.appendChild(list);
  }
}
