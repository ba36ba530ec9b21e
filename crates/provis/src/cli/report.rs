//! `provis report SCENE [--rules FILE] -o DIR`: the lighting report (docs/report.md). The
//! scene's lighting is solved to convergence (the options of `provis solve`), the rules'
//! task areas are measured as calculation surfaces ([`provis::report`]), and DIR gets
//! `report.json`, `report.html` and, when Chromium is installed, `report.pdf` (its
//! headless print of the page). Exit status 0 when written (whatever the surfaces
//! measure: `provis check` is the pass/fail), 1 when the scene or the rules cannot be
//! read or DIR cannot be written.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

use anyhow::Context;

use super::check::read_rules;
use super::options::SolveOptions;
use super::read::{load_scene, ReadOptions};
use super::solve;

/// The arguments of `provis report`.
#[derive(clap::Args, Debug)]
pub struct ReportArgs {
    /// Scene file (VRML97 .wrl/.wrl.gz or MGF .mgf).
    pub scene: PathBuf,
    /// Rules file (TOML, docs/expert.md): its `[[task-area]]`s are the calculation
    /// surfaces, `[lighting]` their maintenance factor. Default: no surface (the schedule,
    /// the Expert and the method only).
    #[arg(long, value_name = "FILE")]
    pub rules: Option<PathBuf>,
    /// The folder to write report.json, report.html (and report.pdf) in; made if missing.
    #[arg(short = 'o', long = "out", value_name = "DIR")]
    pub out: PathBuf,
    /// Do not print the PDF even when Chromium is installed.
    #[arg(long)]
    pub no_pdf: bool,
    /// The size of the views (each `Viewpoint` of the scene rendered in false colour),
    /// pixels; `0x0` for none.
    #[arg(long, value_name = "WxH", default_value = "480x360")]
    pub view_size: String,
    #[command(flatten)]
    pub read: ReadOptions,
    /// How the lighting is solved.
    #[command(flatten)]
    pub solve: SolveOptions,
}

/// Runs `report`.
pub fn run(args: &ReportArgs) -> anyhow::Result<ExitCode> {
    let view_at = view_size(&args.view_size)?;
    let rules = read_rules(args.rules.as_deref())?;
    let scene = load_scene(&args.scene, &args.read)?;
    if let Err(e) = rules.validate_against(&scene) {
        let file = args
            .rules
            .as_ref()
            .map_or(String::new(), |p| format!("{}: ", p.display()));
        anyhow::bail!("{file}{}", e.message);
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot make the folder {}", args.out.display()))?;
    args.solve.init_threads()?;
    let input = radiosity::from_scene(&scene);
    let settings = args.solve.settings();
    let mut solver = solve::new_solver(&input, settings, &args.scene)?;
    let outcome = solve::solve_showing(&mut solver, &radiosity::Until::converged(), false, true);
    let basis = match settings.basis {
        radiosity::Basis::Constant => "constant",
        radiosity::Basis::Linear => "linear",
    };
    let stop = serde_json::to_value(outcome.stop)?
        .as_str()
        .unwrap_or_default()
        .to_string();
    let method = provis::report::Method {
        engine: "hierarchical Galerkin radiosity with clustering (Provis)".into(),
        basis: basis.into(),
        accuracy: f64::from(settings.accuracy),
        residual: f64::from(outcome.residual),
        iterations: outcome.iterations,
        converged: outcome.converged,
        stop,
        elements: outcome.elements,
        links: outcome.links,
        seconds: outcome.seconds,
        points: "final gather: the emitters' direct light computed at each point (shadows \
                 resolved per point), the interreflected light from the hierarchical solution"
            .into(),
    };
    let name = args.scene.display().to_string();
    let mut report = provis::report::build(
        &scene,
        &name,
        &rules,
        &provis::report::Solved(&solver),
        method,
    )
    .map_err(|e| {
        anyhow::anyhow!(
            "{}: {e}",
            args.rules
                .as_ref()
                .map_or(name.clone(), |p| p.display().to_string())
        )
    })?;
    let mut images = Vec::new();
    if let Some(size) = view_at {
        for (view, png) in provis::report::views::render_views(&scene, &solver, size) {
            write(&args.out.join(&view.file), &png)?;
            report.views.push(view);
            images.push(png);
        }
    }
    let json = args.out.join("report.json");
    let html = args.out.join("report.html");
    write(&json, serde_json::to_string_pretty(&report)?.as_bytes())?;
    write(
        &html,
        provis::report::html::page(&report, &images).as_bytes(),
    )?;
    println!("wrote {}", json.display());
    println!("wrote {}", html.display());
    if !args.no_pdf {
        let pdf = args.out.join("report.pdf");
        match chromium() {
            None => eprintln!(
                "note: no Chromium found (chromium, chromium-browser, google-chrome or $PROVIS_CHROMIUM): {} not written",
                pdf.display()
            ),
            Some(browser) => match print_pdf(&browser, &html, &pdf) {
                Ok(()) => println!("wrote {}", pdf.display()),
                Err(e) => eprintln!("warning: {} not written: {e:#}", pdf.display()),
            },
        }
    }
    for s in &report.surfaces {
        println!(
            "  {:<28} Ē_m {:>7} lx (≥ {:>4})  U₀ {:.2} (≥ {:.2})  {}",
            s.name,
            provis::report::html::lux(s.em_lux),
            provis::report::html::lux(s.required.em_lux),
            s.u0,
            s.required.u0,
            if s.em_pass && s.u0_pass {
                "meets"
            } else {
                "fails"
            }
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// `--view-size`: `None` for `0x0`.
fn view_size(spec: &str) -> anyhow::Result<Option<(u32, u32)>> {
    let size: Option<(u32, u32)> = spec
        .split_once(['x', 'X'])
        .and_then(|(w, h)| Some((w.trim().parse().ok()?, h.trim().parse().ok()?)));
    match size {
        Some((0, 0)) => Ok(None),
        Some((w, h)) if (1..=4096).contains(&w) && (1..=4096).contains(&h) => Ok(Some((w, h))),
        _ => anyhow::bail!(
            "--view-size {spec}: give WIDTHxHEIGHT (1 to 4096 each), or 0x0 for no views"
        ),
    }
}

fn write(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    std::fs::write(path, bytes).with_context(|| format!("cannot write {}", path.display()))
}

/// The Chromium to print with: `$PROVIS_CHROMIUM`, else the first of the usual names on
/// the PATH.
fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("PROVIS_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    [
        "chromium",
        "chromium-browser",
        "google-chrome",
        "google-chrome-stable",
    ]
    .iter()
    .flat_map(|name| std::env::split_paths(&path).map(move |d| d.join(name)))
    .find(|p| p.is_file())
}

/// How long Chromium may take to print.
const PRINT_TIMEOUT: Duration = Duration::from_secs(90);

/// Prints `html` to `pdf` with headless Chromium.
fn print_pdf(browser: &Path, html: &Path, pdf: &Path) -> anyhow::Result<()> {
    let html = std::fs::canonicalize(html)?;
    // A PDF of an earlier run must not pass for this one's.
    let _ = std::fs::remove_file(pdf);
    let profile = std::env::temp_dir().join(format!("provis-report-{}", std::process::id()));
    let mut child = Command::new(browser)
        .args([
            "--headless",
            "--disable-gpu",
            "--no-sandbox",
            "--no-first-run",
            "--no-pdf-header-footer",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--print-to-pdf={}", pdf.display()))
        .arg(format!("file://{}", html.display()))
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .with_context(|| format!("cannot run {}", browser.display()))?;
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait()? {
            break s;
        }
        if start.elapsed() > PRINT_TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            let _ = std::fs::remove_dir_all(&profile);
            anyhow::bail!("{} took over {PRINT_TIMEOUT:?}", browser.display());
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let _ = std::fs::remove_dir_all(&profile);
    let written = std::fs::metadata(pdf).map(|m| m.len()).unwrap_or(0);
    if !status.success() || written == 0 {
        anyhow::bail!("{} exited with {status}", browser.display());
    }
    Ok(())
}
