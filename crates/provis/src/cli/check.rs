//! `provis check SCENE [--rules FILE] [--json]`, or `provis check --project NAME[@REV]
//! [--data DIR]` for a stored project (with its own rules unless `--rules` is given): the
//! Expert offline (DESIGN §5, `docs/expert.md`). When the rules name task areas, the scene's lighting is solved first
//! (the options of `provis solve`) and the lighting rules measure its illuminance. Exit status: 0 when no finding is an error (warnings allowed), 3 when
//! one is, 1 when the scene or the rules cannot be read (the error names file:line:column),
//! 2 for usage errors (clap's).

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;

use super::options::SolveOptions;
use super::read::{load_scene, ReadOptions};
use super::solve;

/// Exit status when a finding has severity `error`.
pub const EXIT_FINDINGS: u8 = 3;

/// The arguments of `provis check`.
#[derive(clap::Args, Debug)]
pub struct CheckArgs {
    /// Scene file (VRML97 .wrl/.wrl.gz or MGF .mgf).
    #[arg(required_unless_present = "project", conflicts_with = "project")]
    pub scene: Option<PathBuf>,
    /// A stored project instead of a file: as it is now, or `NAME@REV` as it was at
    /// session revision REV (`provis history` lists them).
    #[arg(long, value_name = "NAME[@REV]")]
    pub project: Option<String>,
    /// The data folder holding the store (with `--project`).
    #[arg(long, value_name = "DIR", default_value = "provis-data")]
    pub data: PathBuf,
    /// Rules file (TOML; see docs/expert.md). Default: a stored project's own rules, else
    /// every rule with its default settings (the power budget is not run without a limit).
    #[arg(long, value_name = "FILE")]
    pub rules: Option<PathBuf>,
    /// Print `{"findings": [...], "passed": [...], "skipped": [...]}` instead of a table.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub read: ReadOptions,
    /// How the lighting is solved when a lighting rule needs it.
    #[command(flatten)]
    pub solve: SolveOptions,
}

/// Solves the scene's lighting to convergence (the progress on stderr when it is a
/// terminal).
fn solve_lighting(
    scene: &scene::Scene,
    options: &SolveOptions,
    path: &std::path::Path,
    quiet: bool,
) -> anyhow::Result<radiosity::Solver> {
    options.init_threads()?;
    let input = radiosity::from_scene(scene);
    let mut solver = solve::new_solver(&input, options.settings(), path)?;
    solve::solve_showing(&mut solver, &radiosity::Until::converged(), quiet, true);
    Ok(solver)
}

/// Reads a rules file (TOML, docs/expert.md); `None`: the defaults. Errors name the
/// file, line and column.
pub fn read_rules(path: Option<&std::path::Path>) -> anyhow::Result<expert::Rules> {
    Ok(read_rules_text(path)?.0)
}

/// [`read_rules`] with the file's text (empty without a file).
pub fn read_rules_text(path: Option<&std::path::Path>) -> anyhow::Result<(expert::Rules, String)> {
    let Some(path) = path else {
        return Ok((expert::Rules::default(), String::new()));
    };
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read the rules file {}", path.display()))?;
    let rules = expert::Rules::from_toml(&text).map_err(|e| match e.location {
        Some((line, column)) => {
            anyhow::anyhow!("{}:{line}:{column}: {}", path.display(), e.message)
        }
        None => anyhow::anyhow!("{}: {}", path.display(), e.message),
    })?;
    Ok((rules, text))
}

/// Runs `check`.
pub fn run(args: &CheckArgs) -> anyhow::Result<ExitCode> {
    let (scene, rules, source, label) = match (&args.scene, &args.project) {
        (Some(path), _) => {
            let rules = read_rules(args.rules.as_deref())?;
            let label = path.display().to_string();
            (load_scene(path, &args.read)?, rules, path.clone(), label)
        }
        (None, Some(spec)) => stored(args, spec)?,
        (None, None) => anyhow::bail!("give a SCENE file or --project NAME"),
    };
    if let Err(e) = rules.validate_against(&scene) {
        let file = args
            .rules
            .as_ref()
            .map_or(String::new(), |p| format!("{}: ", p.display()));
        anyhow::bail!("{file}{}", e.message);
    }
    let lit = if rules.task_area.is_empty() {
        None
    } else {
        Some(solve_lighting(&scene, &args.solve, &source, args.json)?)
    };
    // The lux of the report's surfaces (the final gather, Rec. 709).
    let solved = lit.as_ref().map(provis::report::Solved);
    let light = solved.as_ref().map(|l| l as &dyn expert::Illuminance);
    let report = expert::check_lit(&scene, &Default::default(), &rules, light);
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if args.json {
        writeln!(out, "{}", serde_json::to_string(&report)?)?;
    } else {
        print_table(&mut out, &label, &report)?;
    }
    Ok(if report.has_errors() {
        ExitCode::from(EXIT_FINDINGS)
    } else {
        ExitCode::SUCCESS
    })
}

/// A scene to check: the scene, its rules, the file its textures are read beside, the
/// name the table shows.
type Checked = (scene::Scene, expert::Rules, PathBuf, String);

/// The scene of stored project `spec` (`NAME` or `NAME@REV`), the rules it is checked
/// with (`--rules`, else its own, else the defaults), where it was imported from.
fn stored(args: &CheckArgs, spec: &str) -> anyhow::Result<Checked> {
    let store = super::project::open(&args.data)?;
    let (name, revision) = super::project::split_revision(spec)?;
    let Some(info) = store.project(name)? else {
        anyhow::bail!("{} has no project '{name}'", args.data.display());
    };
    let scene = match revision {
        Some(r) => store.scene_at(name, r)?,
        None => store.load(name, 0)?.scene,
    };
    let rules = match (&args.rules, store.rules(info.id)?) {
        (Some(path), _) => read_rules(Some(path))?,
        (None, Some(own)) => expert::Rules::from_toml(&own.toml).map_err(|e| {
            anyhow::anyhow!("project '{name}': its rules version {}: {e}", own.version)
        })?,
        (None, None) => expert::Rules::default(),
    };
    // Textures and photometry are read beside the file the project was imported from.
    let source = info
        .source
        .clone()
        .unwrap_or_else(|| args.data.join(provis::store::FILE_NAME));
    Ok((scene, rules, source, format!("project {spec}")))
}

fn print_table(out: &mut impl Write, label: &str, r: &expert::Report) -> std::io::Result<()> {
    writeln!(out, "{label}")?;
    if r.findings.is_empty() {
        writeln!(out, "  no findings")?;
    } else {
        writeln!(
            out,
            "  {:<8} {:<13} {:>10} {:>10} {:<6} objects: message",
            "severity", "rule", "value", "limit", "unit"
        )?;
        for f in &r.findings {
            writeln!(
                out,
                "  {:<8} {:<13} {:>10.1} {:>10.1} {:<6} {}: {}",
                f.severity.as_str(),
                f.rule,
                f.value,
                f.limit,
                f.unit,
                f.objects.join(", "),
                f.message
            )?;
        }
    }
    writeln!(
        out,
        "  passed: {}",
        list(r.passed.iter().map(String::as_str))
    )?;
    for s in &r.skipped {
        writeln!(out, "  not run: {} ({})", s.rule, s.reason)?;
    }
    Ok(())
}

fn list<'a>(items: impl Iterator<Item = &'a str>) -> String {
    let v: Vec<&str> = items.collect();
    if v.is_empty() {
        "none".into()
    } else {
        v.join(", ")
    }
}
