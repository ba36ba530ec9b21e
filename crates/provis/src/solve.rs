//! `provis solve SCENE [-o DIR] [--accuracy E] [--budget SECONDS] [--basis constant|linear]
//! [--threads N] [--json]` (DESIGN §5): a radiosity solution of a scene, its statistics and,
//! with `-o DIR`, its files (`solution.bin`, textures, `scene.glb`, `scene.wrl`).

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use serde::Serialize;

use crate::inspect::{self, ReadOptions};

/// Galerkin basis, as given on the command line.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BasisArg {
    /// Constant basis (classic radiosity).
    #[default]
    Constant,
    /// Linear basis (Bekaert–Willems 1996).
    Linear,
}

/// Options shared by `solve` and by `illuminance` when it solves.
#[derive(clap::Args, Clone, Debug)]
pub struct SolveOptions {
    /// Refinement threshold ε of the oracle (relative to the emitted power); smaller is
    /// more accurate and slower.
    #[arg(long, value_name = "E")]
    pub accuracy: Option<f32>,
    /// Wall-time budget in seconds: no iteration starts after it is spent (the current
    /// one finishes), and the solution so far is kept.
    #[arg(long, value_name = "SECONDS")]
    pub budget: Option<f64>,
    /// Galerkin basis.
    #[arg(long, value_enum, default_value_t = BasisArg::Constant)]
    pub basis: BasisArg,
    /// Worker threads (default: one per core).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
}

/// What a solve did.
#[derive(Clone, Debug, Serialize)]
pub struct Outcome {
    /// Elements (all quadtree nodes).
    pub elements: usize,
    /// Surface and cluster links.
    pub links: usize,
    /// Iterations done.
    pub iterations: usize,
    /// Residual of the last iteration.
    pub residual: f32,
    /// Shadow rays cast.
    pub rays: u64,
    /// Wall time of the iterations, seconds.
    pub seconds: f64,
    /// The stopping rule held (residual and link errors within tolerance).
    pub converged: bool,
    /// Stopped because the `--budget` was spent.
    pub budget_exhausted: bool,
    /// The energy balance of the last iteration.
    pub energy_balance: radiosity::EnergyBalance,
}

/// Engine settings from the command-line options.
pub fn settings(o: &SolveOptions) -> anyhow::Result<radiosity::Settings> {
    let mut s = radiosity::Settings::default();
    if let Some(e) = o.accuracy {
        if !(e.is_finite() && e > 0.0) {
            bail!("--accuracy {e}: must be a positive number");
        }
        s.accuracy = e;
    }
    if let Some(b) = o.budget {
        if !(b.is_finite() && b > 0.0) {
            bail!("--budget {b}: must be a positive number of seconds");
        }
    }
    s.basis = match o.basis {
        BasisArg::Constant => radiosity::Basis::Constant,
        BasisArg::Linear => radiosity::Basis::Linear,
    };
    Ok(s)
}

/// Builds rayon's global pool with `--threads` (once per process).
pub fn init_threads(o: &SolveOptions) -> anyhow::Result<()> {
    if let Some(n) = o.threads {
        if n == 0 {
            bail!("--threads 0: give at least one thread");
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("--threads: could not build the thread pool")?;
    }
    Ok(())
}

/// Iterates `solver` with the stopping rule of [`radiosity::Solver::solve`] (residual
/// below the tolerance and no link split or pending), its iteration limit, and the
/// wall-time `budget`; `on_iteration` sees every report.
pub fn iterate(
    solver: &mut radiosity::Solver,
    budget: Option<Duration>,
    mut on_iteration: impl FnMut(&radiosity::IterationReport),
) -> Outcome {
    let start = Instant::now();
    let tolerance = solver.settings().tolerance;
    let max_iterations = solver.settings().max_iterations.max(1);
    let mut converged = false;
    let mut budget_exhausted = false;
    let mut done = 0usize;
    // An input without emitters needs one iteration only (the solution is zero).
    let no_emitter = solver
        .warnings()
        .iter()
        .any(|w| matches!(w, radiosity::Warning::NoEmitter));
    let last = loop {
        let r = solver.iterate();
        done += 1;
        on_iteration(&r);
        if no_emitter || r.meets_stopping_rule(tolerance) {
            converged = true;
            break r;
        }
        if done >= max_iterations {
            break r;
        }
        if budget.is_some_and(|b| start.elapsed() >= b) {
            budget_exhausted = true;
            break r;
        }
    };
    let st = solver.stats();
    Outcome {
        elements: st.elements,
        links: st.links,
        iterations: st.iterations,
        residual: last.residual,
        rays: st.rays,
        seconds: start.elapsed().as_secs_f64(),
        converged,
        budget_exhausted,
        energy_balance: last.energy,
    }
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

/// Loads a scene with the CLI's error display (file:line:column and a snippet).
pub fn load_scene(path: &Path, read: &ReadOptions) -> anyhow::Result<scene::Scene> {
    inspect::load(path, read).map_err(|e| {
        if e.rendered.is_empty() {
            anyhow::anyhow!("{e}")
        } else {
            anyhow::anyhow!("{}", e.rendered.trim_end())
        }
    })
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

/// Everything `provis solve` was asked besides the scene and output folder.
#[derive(Clone, Debug)]
pub struct Run {
    /// Solver options.
    pub options: SolveOptions,
    /// A solution file to continue from.
    pub resume: Option<PathBuf>,
    /// Texture and display options of the exports.
    pub export: crate::output::ExportOptions,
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

/// Runs `provis solve`.
pub fn run(
    scene_path: &Path,
    out_dir: Option<&Path>,
    run: &Run,
    json: bool,
    read: &ReadOptions,
) -> anyhow::Result<ExitCode> {
    let options = &run.options;
    let settings = settings(options)?;
    run.export.check()?;
    init_threads(options)?;
    let scene = load_scene(scene_path, read)?;
    let input = radiosity::from_scene(&scene);
    let mut solver = match &run.resume {
        Some(path) => {
            if options.accuracy.is_some() || options.basis != BasisArg::Constant {
                eprintln!(
                    "warning: --accuracy and --basis are ignored with --resume (the solution keeps its settings)"
                );
            }
            read_solution(path, scene_path, &input)?
        }
        None => radiosity::Solver::new(&input, settings).with_context(|| {
            format!(
                "{}: the lighting engine refused the scene or the settings",
                scene_path.display()
            )
        })?,
    };
    let pb = progress(json);
    let outcome = iterate(
        &mut solver,
        options.budget.map(Duration::from_secs_f64),
        |r| pb.set_message(progress_message(r)),
    );
    pb.finish_and_clear();
    let mut outputs = Vec::new();
    if let Some(dir) = out_dir {
        outputs = crate::write_outputs(dir, &scene, &input, &solver, &run.export)?;
    }
    if !json {
        print_warnings(&solver);
    }
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if json {
        let report = Report {
            scene: scene_path,
            outcome: &outcome,
            warnings: solver.warnings(),
            outputs,
        };
        writeln!(out, "{}", serde_json::to_string(&report)?)?;
    } else {
        print_human(&mut out, scene_path, &outcome, &outputs)?;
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
    let why = if o.converged {
        ""
    } else if o.budget_exhausted {
        " (time budget spent)"
    } else {
        " (iteration limit)"
    };
    writeln!(
        out,
        "  converged       {}{why}",
        if o.converged { "yes" } else { "no" }
    )?;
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
