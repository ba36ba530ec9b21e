//! `provis replay SCENE CHANGES [--budget TIME] [--json]` and the options of `provis
//! solve`: applies a scripted sequence of scene modifications and measures, for every
//! step, the incremental update of the lighting against a from-scratch solve of the same
//! configuration.
//!
//! A step, in order (docs/replay.md has the same in prose):
//!
//! 1. its orders are applied to the scene by the session ([`changes::Replay`]), then
//!    `radiosity::from_scene` gives the new engine input (`apply_ms`, not in the
//!    lighting times);
//! 2. **first update**: [`engine::incremental_update`] (`Solver::update`, which ends
//!    with a local gather and push–pull of the changed sides: the solution the lighting
//!    entity publishes first; one `iterate()` more when objects were added or removed
//!    and a new solver was built), timed (`first_ms`); with `--budget MS`,
//!    `within_budget` says whether it took at most MS;
//! 3. **converged**: further iterations until `Solver::solve`'s stopping rule (residual
//!    below the tolerance, no link split or pending) or its iteration limit;
//!    `converged_ms` is the wall time from the start of the update, first update
//!    included; `iterations` counts them all;
//! 4. **from scratch** (unless `--no-reference`): `Solver::new` + the same iterations on
//!    the same input, timed (`scratch_ms`); `ratio` = `scratch_ms / converged_ms`,
//!    `ratio_first` = `scratch_ms / first_ms`; `error` and `error_first` are the
//!    area-weighted relative L1 differences ([`engine::Samples::relative_l1`]) of the
//!    converged and first incremental solutions from the from-scratch one, sampled at
//!    16 points per side of every input polygon.
//!
//! The initial configuration is solved from scratch first (`initial`), and that
//! solution is what step 1 updates.

mod changes;
mod engine;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use radiosity::{Input, Solver};
use serde::Serialize;

use super::options::{Budget, SolveOptions};
use super::read::{load_scene, ReadOptions};
use super::solve;
use engine::{Samples, Update};

/// `provis replay --help`: what a step measures.
pub const LONG_ABOUT: &str = "\
Replay a scripted sequence of scene changes and measure the incremental lighting update.

The scene is solved from scratch first. Then, for every step of CHANGES:
  1. its orders are applied to the scene (as the session applies clients' orders) and the
     engine input is rebuilt (apply ms, not counted below);
  2. first update = the incremental update of the previous solution + one iteration
     (first ms; with --budget TIME, e.g. 50ms, whether it took at most that);
  3. converged = further iterations until the stopping rule of `provis solve` (conv ms
     counts from the start of the update, first update included; iter counts them all;
     --max-iterations counts from the change);
  4. from scratch (unless --no-reference) = a new solve of the same configuration
     (scratch ms); ratio = scratch ms / conv ms; error = area-weighted relative L1
     difference (luminance-weighted channels, 16 samples per polygon side) of the
     incremental solution from the from-scratch one, after the first update (err first)
     and converged (error).
Columns moved/visited/removed/reeval/created: patches and lights changed, links whose
shaft was tested, removed, re-evaluated, created (0 while updates are warm-started
rebuilds). A summary of medians follows; --json prints one JSON document instead.

CHANGES is a JSON list of steps. A step is a list of session orders, the JSON of
docs/protocol.md (move, set-material, set-light, remove, edit; other orders are refused),
or a generator of N steps of relative moves:
  {\"object\": \"Chair1\", \"steps\": 30, \"translate\": [0.02, 0, 0], \"rotate_deg\": [0, 3, 0]}
(\"objects\": [..] moves several together; \"pivot\": [x, y, z] is the centre of rotation in
the parent frame, default the object's own centre). Examples: examples/replay/*.json.";

/// The arguments of `provis replay`.
#[derive(clap::Args, Debug)]
pub struct ReplayArgs {
    /// Scene file (.wrl, .wrl.gz or .mgf).
    scene: PathBuf,
    /// CHANGES file: a JSON list of steps, each a list of session orders (the JSON of
    /// docs/protocol.md: move, set-material, set-light, remove, edit) or a generator
    /// `{"object": NAME, "steps": N, "translate": [dx,dy,dz], "rotate_deg": [ax,ay,az],
    /// "pivot": [x,y,z]}` of N relative moves (docs/replay.md).
    changes: PathBuf,
    /// Time budget of a first update, with its unit (`50ms`, `0.1s`): each step reports
    /// whether it fitted.
    #[arg(long, value_name = "TIME")]
    budget: Option<Budget>,
    /// One JSON document (initial solve, steps, summary) instead of the table.
    #[arg(long)]
    json: bool,
    /// Replay only the first N steps of CHANGES (all are still checked).
    #[arg(long, value_name = "N")]
    steps: Option<usize>,
    /// Skip the from-scratch solve of every step (no ratio, no error): it is the slow
    /// part on large scenes.
    #[arg(long)]
    no_reference: bool,
    #[command(flatten)]
    solve: SolveOptions,
    #[command(flatten)]
    read: ReadOptions,
}

/// A from-scratch solve.
#[derive(Clone, Copy, Debug, Serialize)]
struct Scratch {
    /// `Solver::new` and the iterations to the stopping rule, ms.
    ms: f64,
    /// Iterations.
    iterations: usize,
    /// The stopping rule held.
    converged: bool,
    /// Links at the end.
    links: usize,
    /// Elements at the end.
    elements: usize,
}

/// One step's measurements (see the module documentation).
#[derive(Clone, Debug, Serialize)]
struct StepReport {
    step: usize,
    /// Objects the step changed, added or removed.
    changed: Vec<String>,
    apply_ms: f64,
    first_ms: f64,
    converged_ms: f64,
    iterations: usize,
    converged: bool,
    within_budget: Option<bool>,
    residual: f32,
    links: usize,
    elements: usize,
    update: Update,
    scratch: Option<Scratch>,
    ratio: Option<f64>,
    ratio_first: Option<f64>,
    error_first: Option<f64>,
    error: Option<f64>,
}

/// Medians over the steps.
#[derive(Clone, Debug, Default, Serialize)]
struct Summary {
    steps: usize,
    first_ms: f64,
    converged_ms: f64,
    iterations: f64,
    links_visited: f64,
    links_changed: f64,
    scratch_ms: Option<f64>,
    scratch_iterations: Option<f64>,
    ratio: Option<f64>,
    ratio_first: Option<f64>,
    error_first: Option<f64>,
    error: Option<f64>,
    /// The largest error of a converged update.
    error_max: Option<f64>,
    /// Steps whose first update fitted `--budget`.
    within_budget: Option<usize>,
    /// Steps that did not meet the stopping rule.
    not_converged: usize,
}

#[derive(Serialize)]
struct Report<'a> {
    scene: &'a Path,
    changes: &'a Path,
    /// How an update is computed.
    engine: &'static str,
    accuracy: f32,
    basis: &'static str,
    budget_ms: Option<f64>,
    initial: Scratch,
    steps: &'a [StepReport],
    summary: Summary,
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// A from-scratch solve of `input`, timed.
fn from_scratch(input: &Input, settings: radiosity::Settings) -> anyhow::Result<(Solver, Scratch)> {
    let t = Instant::now();
    let mut solver = Solver::new(input, settings)?;
    let o = solve::solve(&mut solver, &radiosity::Until::converged(), |_| {});
    let st = solver.stats();
    let s = Scratch {
        ms: ms(t),
        iterations: o.iterations,
        converged: o.converged,
        links: st.links,
        elements: st.elements,
    };
    Ok((solver, s))
}

/// Runs `provis replay`.
pub fn run(args: &ReplayArgs) -> anyhow::Result<ExitCode> {
    let settings = args.solve.settings();
    args.solve.init_threads()?;
    let budget_ms = args.budget.map(|b| b.0.as_secs_f64() * 1e3);
    let scene = load_scene(&args.scene, &args.read)?;
    let steps = changes::read(&args.changes)?;
    // Every step is applied once before any solve, so a bad name in step 30 is an error
    // now rather than after 29 solves.
    let mut check = changes::Replay::new(scene.clone(), &args.changes);
    for (k, step) in steps.iter().enumerate() {
        check.apply(k + 1, step)?;
    }
    drop(check);
    let steps = match args.steps {
        Some(0) => anyhow::bail!("--steps 0: give at least one step"),
        Some(n) => &steps[..n.min(steps.len())],
        None => &steps[..],
    };

    let pb = solve::progress(false);
    pb.set_message("initial solve…");
    let mut input = radiosity::from_scene(&scene);
    let (mut solver, initial) = from_scratch(&input, settings).with_context(|| {
        format!(
            "{}: the lighting engine refused the scene or the settings",
            args.scene.display()
        )
    })?;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if !args.json {
        pb.suspend(|| print_header(&mut out, args, &initial, steps.len()))?;
    }
    let mut replay = changes::Replay::new(scene, &args.changes);
    let (mut first_samples, mut samples, mut reference) =
        (Samples::default(), Samples::default(), Samples::default());
    let mut reports = Vec::with_capacity(steps.len());
    for (k, step) in steps.iter().enumerate() {
        let number = k + 1;
        pb.set_message(format!("step {number}/{}", steps.len()));
        let t = Instant::now();
        let changed = replay.apply(number, step)?;
        let next = radiosity::from_scene(replay.scene());
        let apply_ms = ms(t);
        let engine_failed = || format!("step {number}: the lighting engine refused the new scene");

        // First update, then convergence.
        let t = Instant::now();
        let update = engine::incremental_update(&mut solver, &next).with_context(engine_failed)?;
        // A new solver (objects added or removed) has no solution before an iteration;
        // an update's own local gather is its first updated solution.
        let mut iterations = 0;
        if update.structural {
            iterations += 1;
            solver.iterate();
        }
        let first_ms = ms(t);
        // Sampled outside the timings (the rest is timed by `solve::solve`).
        if !args.no_reference {
            first_samples.take(&solver, &next);
        }
        // Converged: the engine's loop, which returns at once when the first update
        // already meets the stopping rule.
        let rest = solve::solve(&mut solver, &radiosity::Until::converged(), |_| {
            iterations += 1
        });
        let converged_ms = first_ms + rest.seconds * 1e3;
        input = next;
        let st = solver.stats();

        let mut report = StepReport {
            step: number,
            changed,
            apply_ms,
            first_ms,
            converged_ms,
            iterations,
            converged: rest.converged,
            within_budget: budget_ms.map(|b| first_ms <= b),
            residual: rest.residual,
            links: st.links,
            elements: st.elements,
            update,
            scratch: None,
            ratio: None,
            ratio_first: None,
            error_first: None,
            error: None,
        };
        if !args.no_reference {
            let (fresh, scratch) = from_scratch(&input, settings).with_context(engine_failed)?;
            samples.take(&solver, &input);
            reference.take(&fresh, &input);
            report.ratio = Some(scratch.ms / converged_ms.max(1e-9));
            report.ratio_first = Some(scratch.ms / first_ms.max(1e-9));
            report.error_first = first_samples.relative_l1(&reference);
            report.error = samples.relative_l1(&reference);
            report.scratch = Some(scratch);
        }
        if !args.json {
            pb.suspend(|| print_row(&mut out, &report))?;
        }
        reports.push(report);
    }
    pb.finish_and_clear();
    let summary = summarise(&reports);
    if args.json {
        let report = Report {
            scene: &args.scene,
            changes: &args.changes,
            engine: engine::ENGINE,
            accuracy: settings.accuracy,
            basis: match settings.basis {
                radiosity::Basis::Constant => "constant",
                radiosity::Basis::Linear => "linear",
            },
            budget_ms,
            initial,
            steps: &reports,
            summary,
        };
        writeln!(out, "{}", serde_json::to_string(&report)?)?;
    } else {
        print_summary(&mut out, &summary, budget_ms)?;
    }
    Ok(ExitCode::SUCCESS)
}

fn summarise(steps: &[StepReport]) -> Summary {
    let all = |f: &dyn Fn(&StepReport) -> f64| median(steps.iter().map(f).collect());
    let some = |f: &dyn Fn(&StepReport) -> Option<f64>| {
        median(steps.iter().filter_map(f).collect::<Vec<_>>())
    };
    let u = |s: &StepReport| s.update.report;
    Summary {
        steps: steps.len(),
        first_ms: all(&|s| s.first_ms).unwrap_or(0.0),
        converged_ms: all(&|s| s.converged_ms).unwrap_or(0.0),
        iterations: all(&|s| s.iterations as f64).unwrap_or(0.0),
        links_visited: all(&|s| u(s).links_visited as f64).unwrap_or(0.0),
        links_changed: all(&|s| {
            let r = u(s);
            (r.links_removed + r.links_reevaluated + r.links_created) as f64
        })
        .unwrap_or(0.0),
        scratch_ms: some(&|s| s.scratch.map(|x| x.ms)),
        scratch_iterations: some(&|s| s.scratch.map(|x| x.iterations as f64)),
        ratio: some(&|s| s.ratio),
        ratio_first: some(&|s| s.ratio_first),
        error_first: some(&|s| s.error_first),
        error: some(&|s| s.error),
        error_max: steps.iter().filter_map(|s| s.error).reduce(f64::max),
        within_budget: steps
            .iter()
            .map(|s| s.within_budget.map(usize::from))
            .sum::<Option<usize>>(),
        not_converged: steps.iter().filter(|s| !s.converged).count(),
    }
}

fn print_header(
    out: &mut impl Write,
    args: &ReplayArgs,
    initial: &Scratch,
    steps: usize,
) -> std::io::Result<()> {
    writeln!(
        out,
        "{} + {}: {steps} steps; updates: {}",
        args.scene.display(),
        args.changes.display(),
        engine::ENGINE
    )?;
    writeln!(
        out,
        "initial solve from scratch: {:.1} ms, {} iterations, {} links, {} elements{}",
        initial.ms,
        initial.iterations,
        initial.links,
        initial.elements,
        if initial.converged {
            ""
        } else {
            " (not converged)"
        }
    )?;
    writeln!(
        out,
        "{:>4} {:>9} {:>9} {:>4} {:>6} {:>8} {:>8} {:>8} {:>8} {:>9} {:>10} {:>7} {:>9} {:>9}",
        "step",
        "first ms",
        "conv ms",
        "iter",
        "moved",
        "visited",
        "removed",
        "reeval",
        "created",
        "links",
        "scratch ms",
        "ratio",
        "err first",
        "error"
    )
}

fn opt(v: Option<f64>, f: impl Fn(f64) -> String) -> String {
    v.map_or_else(|| "-".to_string(), f)
}

fn print_row(out: &mut impl Write, s: &StepReport) -> std::io::Result<()> {
    let u = &s.update.report;
    let mark = match (s.converged, s.within_budget) {
        (false, _) => " (not converged)",
        (true, Some(false)) => " (over budget)",
        _ => "",
    };
    writeln!(
        out,
        "{:>4} {:>9.1} {:>9.1} {:>4} {:>6} {:>8} {:>8} {:>8} {:>8} {:>9} {:>10} {:>7} {:>9} {:>9}{}{mark}",
        s.step,
        s.first_ms,
        s.converged_ms,
        s.iterations,
        u.moved_patches + u.material_patches + u.lights_changed,
        u.links_visited,
        u.links_removed,
        u.links_reevaluated,
        u.links_created,
        s.links,
        opt(s.scratch.map(|x| x.ms), |v| format!("{v:.1}")),
        opt(s.ratio, |v| format!("{v:.2}")),
        opt(s.error_first, |v| format!("{v:.2e}")),
        opt(s.error, |v| format!("{v:.2e}")),
        if s.update.structural { " (rebuilt)" } else { "" },
    )
}

fn print_summary(out: &mut impl Write, s: &Summary, budget: Option<f64>) -> std::io::Result<()> {
    writeln!(out, "medians over {} steps:", s.steps)?;
    writeln!(out, "  first update    {:.1} ms", s.first_ms)?;
    writeln!(
        out,
        "  converged       {:.1} ms ({} iterations)",
        s.converged_ms, s.iterations
    )?;
    writeln!(
        out,
        "  links           {} visited, {} changed",
        s.links_visited, s.links_changed
    )?;
    writeln!(
        out,
        "  from scratch    {}{}",
        opt(s.scratch_ms, |v| format!("{v:.1} ms")),
        opt(s.scratch_iterations, |v| format!(" ({v} iterations)"))
    )?;
    writeln!(
        out,
        "  ratio           {} (scratch / converged), {} (scratch / first)",
        opt(s.ratio, |v| format!("{v:.2}")),
        opt(s.ratio_first, |v| format!("{v:.2}"))
    )?;
    writeln!(
        out,
        "  error           {} converged (max {}), {} first update",
        opt(s.error, |v| format!("{v:.2e}")),
        opt(s.error_max, |v| format!("{v:.2e}")),
        opt(s.error_first, |v| format!("{v:.2e}"))
    )?;
    if let (Some(b), Some(n)) = (budget, s.within_budget) {
        writeln!(out, "  within budget   {n} of {} steps ({b} ms)", s.steps)?;
    }
    if s.not_converged > 0 {
        writeln!(
            out,
            "  not converged   {} steps (iteration limit)",
            s.not_converged
        )?;
    }
    Ok(())
}
