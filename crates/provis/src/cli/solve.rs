//! `provis solve SCENE [-o DIR] [--accuracy E] [--budget TIME] [--max-iterations N]
//! [--basis constant|linear] [--threads N] [--json]` (DESIGN §5): a radiosity solution of a
//! scene, its statistics and, with `-o DIR`, its files (`solution.bin`, textures,
//! `scene.glb`, `scene.wrl`).

use std::io::{IsTerminal, Write};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context;
use serde::Serialize;

use super::options::{BasisArg, BudgetOption, SolveOptions};
use super::output::{self, ExportOptions};
use super::read::{load_scene, ReadOptions};

/// What a solve did.
#[derive(Clone, Debug, Serialize)]
pub struct Outcome {
    /// Elements (all quadtree nodes).
    pub elements: usize,
    /// Surface and cluster links.
    pub links: usize,
    /// Iterations of the solver (those of a resumed solution included).
    pub iterations: usize,
    /// Residual of the last iteration.
    pub residual: f32,
    /// Shadow rays cast.
    pub rays: u64,
    /// Wall time of the iterations, seconds.
    pub seconds: f64,
    /// The stopping rule held (residual and link errors within tolerance).
    pub converged: bool,
    /// Why the solve stopped: `converged`, `iteration-limit` or `budget`.
    pub stop: radiosity::Stop,
    /// The iteration limit (`--max-iterations`).
    #[serde(skip)]
    pub max_iterations: usize,
    /// The energy balance of the last iteration.
    pub energy_balance: radiosity::EnergyBalance,
}

impl Outcome {
    /// Why a solve that did not converge stopped, as the plain output says it.
    pub fn why_not_converged(&self) -> String {
        match self.stop {
            radiosity::Stop::Converged => String::new(),
            radiosity::Stop::IterationLimit => {
                format!("stopped at the iteration limit ({})", self.max_iterations)
            }
            radiosity::Stop::Budget => "time budget spent".into(),
            radiosity::Stop::Caller => "stopped".into(),
        }
    }
}

/// Solves with the engine's one loop ([`radiosity::Solver::run`]) until the stopping
/// rule holds or `until` says stop; `on_iteration` sees every report.
pub fn solve(
    solver: &mut radiosity::Solver,
    until: &radiosity::Until,
    mut on_iteration: impl FnMut(&radiosity::IterationReport),
) -> Outcome {
    let progress = solver.run(until, |_, r| {
        on_iteration(r);
        ControlFlow::Continue(())
    });
    let st = solver.stats();
    Outcome {
        elements: st.elements,
        links: st.links,
        iterations: st.iterations,
        residual: progress.residual,
        rays: st.rays,
        seconds: progress.elapsed.as_secs_f64(),
        converged: progress.converged,
        stop: progress.stop,
        max_iterations: until
            .max_iterations
            .unwrap_or(solver.settings().max_iterations),
        energy_balance: solver
            .reports()
            .last()
            .map(|r| r.energy)
            .unwrap_or_default(),
    }
}

/// [`solve`] as the commands that need a solution on the way show it: a progress bar on
/// standard error (unless `hide_bar`), then, when `warn`, a warning there if it did not
/// converge (its residual, its iterations and why).
pub fn solve_showing(
    solver: &mut radiosity::Solver,
    until: &radiosity::Until,
    hide_bar: bool,
    warn: bool,
) -> Outcome {
    let pb = progress(hide_bar);
    let o = solve(solver, until, |r| pb.set_message(progress_message(r)));
    pb.finish_and_clear();
    if warn && !o.converged {
        eprintln!(
            "warning: the solution did not converge (residual {:.2e} after {} iterations): {}",
            o.residual,
            o.iterations,
            o.why_not_converged()
        );
    }
    o
}

/// A progress bar on standard error (hidden when it is not a terminal or `hidden`).
pub fn progress(hidden: bool) -> indicatif::ProgressBar {
    if hidden || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let pb = indicatif::ProgressBar::new_spinner();
    pb.set_style(
        indicatif::ProgressStyle::with_template("{spinner} {elapsed_precise} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
    );
    pb.enable_steady_tick(Duration::from_millis(120));
    pb.set_message("first iteration…");
    pb
}

/// The progress message of one iteration.
pub fn progress_message(r: &radiosity::IterationReport) -> String {
    format!(
        "iteration {}  elements {}  links {}  residual {:.2e}",
        r.iteration, r.elements, r.links, r.residual
    )
}

/// Prints the engine's warnings on standard error.
pub fn print_warnings(solver: &radiosity::Solver) {
    for w in solver.warnings() {
        match w {
            radiosity::Warning::NotConverged { .. } => {}
            radiosity::Warning::NoEmitter => {
                eprintln!("warning: nothing emits light: the solution is zero")
            }
            w => eprintln!("warning: {w:?}"),
        }
    }
}

#[derive(Serialize)]
struct Report<'a> {
    scene: &'a Path,
    #[serde(flatten)]
    outcome: &'a Outcome,
    warnings: &'a [radiosity::Warning],
    outputs: Vec<PathBuf>,
}

/// The arguments of `provis solve`.
#[derive(clap::Args, Clone, Debug)]
pub struct SolveArgs {
    /// Scene file (.wrl, .wrl.gz or .mgf).
    pub scene: PathBuf,
    /// Output folder.
    #[arg(short, long, value_name = "DIR")]
    pub output: Option<PathBuf>,
    #[command(flatten)]
    pub solve: SolveOptions,
    #[command(flatten)]
    pub budget: BudgetOption,
    /// Continue from a solution written by an earlier `solve -o DIR` of this scene
    /// (DIR/solution.bin) instead of starting from scratch; it keeps its settings.
    #[arg(long, value_name = "FILE")]
    pub resume: Option<PathBuf>,
    #[command(flatten)]
    pub export: ExportOptions,
    /// One JSON object of statistics on standard output (no progress bar).
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub read: ReadOptions,
}

/// Reads a solution file for `input` (the scene at `scene_path`).
pub fn read_solution(
    path: &Path,
    scene_path: &Path,
    input: &radiosity::Input,
) -> anyhow::Result<radiosity::Solver> {
    let file =
        std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    radiosity::Solver::read_solution(input, &mut std::io::BufReader::new(file)).with_context(|| {
        format!(
            "{}: cannot use this solution for {}",
            path.display(),
            scene_path.display()
        )
    })
}

/// A new solver of `input` (the scene at `scene_path`).
pub fn new_solver(
    input: &radiosity::Input,
    settings: radiosity::Settings,
    scene_path: &Path,
) -> anyhow::Result<radiosity::Solver> {
    radiosity::Solver::new(input, settings).with_context(|| {
        format!(
            "{}: the lighting engine refused the scene or the settings",
            scene_path.display()
        )
    })
}

/// Runs `provis solve`.
pub fn run(args: &SolveArgs) -> anyhow::Result<ExitCode> {
    let options = &args.solve;
    args.export.check()?;
    options.init_threads()?;
    let scene = load_scene(&args.scene, &args.read)?;
    let input = radiosity::from_scene(&scene);
    let mut solver = match &args.resume {
        Some(path) => {
            if options.engine.accuracy.is_some() || options.basis != BasisArg::Constant {
                eprintln!(
                    "warning: --accuracy and --basis are ignored with --resume (the solution keeps its settings)"
                );
            }
            read_solution(path, &args.scene, &input)?
        }
        None => new_solver(&input, options.settings(), &args.scene)?,
    };
    let pb = progress(args.json);
    // The iteration limit of the command line, also for a resumed solution (which keeps
    // its other settings).
    let until = radiosity::Until {
        budget: args.budget.budget.map(|b| b.0),
        max_iterations: Some(options.engine.max_iterations),
    };
    let outcome = solve(&mut solver, &until, |r| pb.set_message(progress_message(r)));
    pb.finish_and_clear();
    let mut outputs = Vec::new();
    if let Some(dir) = &args.output {
        outputs = output::write_outputs(dir, &scene, &input, &solver, &args.export)?;
    }
    if !args.json {
        print_warnings(&solver);
    }
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if args.json {
        let report = Report {
            scene: &args.scene,
            outcome: &outcome,
            warnings: solver.warnings(),
            outputs,
        };
        writeln!(out, "{}", serde_json::to_string(&report)?)?;
    } else {
        print_human(&mut out, &args.scene, &outcome, &outputs)?;
    }
    Ok(ExitCode::SUCCESS)
}

fn print_human(
    out: &mut impl Write,
    scene: &Path,
    o: &Outcome,
    outputs: &[PathBuf],
) -> std::io::Result<()> {
    let e = &o.energy_balance;
    writeln!(out, "{}", scene.display())?;
    writeln!(out, "  elements        {}", o.elements)?;
    writeln!(out, "  links           {}", o.links)?;
    writeln!(out, "  iterations      {}", o.iterations)?;
    writeln!(out, "  residual        {:.3e}", o.residual)?;
    writeln!(out, "  rays            {}", o.rays)?;
    writeln!(out, "  seconds         {:.3}", o.seconds)?;
    if o.converged {
        writeln!(out, "  converged       yes")?;
    } else {
        writeln!(out, "  converged       no ({})", o.why_not_converged())?;
    }
    let max = |v: [f64; 3]| v.iter().copied().fold(0.0, f64::max);
    writeln!(
        out,
        "  energy balance  emitted {:.4e} lm, received {:.4e} lm, absorbed {:.4e} lm, transfer ratio {:.4}",
        max(e.emitted),
        max(e.received),
        max(e.absorbed),
        e.transfer_ratio
    )?;
    let textures = outputs
        .iter()
        .filter(|p| p.parent().and_then(Path::file_name) == Some("textures".as_ref()))
        .count();
    for p in outputs {
        if p.parent().and_then(Path::file_name) != Some("textures".as_ref()) {
            writeln!(out, "  wrote           {}", p.display())?;
        }
    }
    if textures > 0 {
        writeln!(
            out,
            "  wrote           {textures} files in textures/ (PNG, EXR, index.json)"
        )?;
    }
    Ok(())
}
