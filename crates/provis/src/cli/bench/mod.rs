//! `provis bench …`: benchmarks run from the command line, so that figures in BENCHMARKS.md
//! come with the exact command that produced them. Timings are medians over repeated runs
//! (this machine is shared and noisy).

mod session;

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use provis::lighting::LightingConfig;

use super::options::Budget;
use super::read;

/// Which benchmark.
#[derive(clap::Subcommand, Debug)]
pub enum Which {
    /// Parse + tessellate throughput: read each file, build the scene, report MB/s and
    /// polygons/s (median of `--runs` runs after one warm-up).
    Load {
        /// Scene files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Timed runs per file.
        #[arg(long, default_value_t = 7)]
        runs: usize,
        /// One JSON object per file.
        #[arg(long)]
        json: bool,
    },
    /// The Expert's time per revision: `expert::check` with default rules (plus a
    /// project power budget, so every rule runs) on each file's scene, median of `--runs`
    /// runs after one warm-up; items, pieces and findings counted. With `--moved NAME`:
    /// the session's checker (`expert::Checker`, which keeps its geometry) on successive
    /// revisions that each move that one object by 1 cm, the check of one moved object.
    Expert {
        /// Scene files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Timed runs per file.
        #[arg(long, default_value_t = 21)]
        runs: usize,
        /// Time revisions that move this object (a DEF name) instead of whole checks.
        #[arg(long, value_name = "NAME")]
        moved: Option<String>,
        /// One JSON object per file.
        #[arg(long)]
        json: bool,
    },
    /// Session latency: a real server on 127.0.0.1 and real WebSocket clients; user A
    /// moves an object N times, and for each move the time from A's order to user B
    /// receiving the new texture versions (the first lighting publication of that scene
    /// revision) and to the converged textures; p50 and p95, alone and with idle
    /// clients connected; the process's RSS and CPU time. The server keeps a temporary
    /// store (every move committed) unless `--ephemeral`.
    Session {
        /// Scene file (the bundled office by default).
        scene: Option<PathBuf>,
        /// The object A moves.
        #[arg(long, default_value = "DeskLamp")]
        object: String,
        /// Moves per configuration.
        #[arg(long, default_value_t = 30)]
        moves: usize,
        /// Idle clients connected besides A and B, one configuration per value.
        #[arg(long, value_delimiter = ',', default_value = "0,20")]
        clients: Vec<usize>,
        /// Lighting budget, with its unit (as `provis serve --budget`).
        #[arg(long, value_name = "TIME", default_value_t = Budget(LightingConfig::default().budget))]
        budget: Budget,
        /// Serve from memory instead of a (temporary) store: without the commits of
        /// accepted orders, for comparison.
        #[arg(long)]
        ephemeral: bool,
        /// One JSON object per configuration.
        #[arg(long)]
        json: bool,
    },
}

/// Runs a benchmark.
pub fn run(which: Which) -> anyhow::Result<ExitCode> {
    match which {
        Which::Load { files, runs, json } => load_throughput(&files, runs.max(1), json),
        Which::Expert {
            files,
            runs,
            moved,
            json,
        } => expert_time(&files, runs.max(1), moved.as_deref(), json),
        Which::Session {
            scene,
            object,
            moves,
            clients,
            budget,
            ephemeral,
            json,
        } => session::run(
            scene,
            &object,
            moves.max(1),
            &clients,
            budget,
            ephemeral,
            json,
        ),
    }
}

fn load_throughput(files: &[PathBuf], runs: usize, json: bool) -> anyhow::Result<ExitCode> {
    if !json {
        println!(
            "{:<44} {:>10} {:>9} {:>10} {:>9} {:>12}",
            "file", "bytes", "polygons", "median ms", "MB/s", "polygons/s"
        );
    }
    for f in files {
        let bytes = std::fs::metadata(f)
            .with_context(|| format!("reading {}", f.display()))?
            .len();
        let warm = read::load(f, &Default::default()).map_err(|e| anyhow::anyhow!("{e}"))?;
        let polygons = warm.stats().polygons;
        drop(warm);
        let mut times = Vec::with_capacity(runs);
        for _ in 0..runs {
            let t = Instant::now();
            let s = read::load(f, &Default::default()).map_err(|e| anyhow::anyhow!("{e}"))?;
            times.push(t.elapsed().as_secs_f64());
            std::hint::black_box(&s);
        }
        times.sort_by(f64::total_cmp);
        let median = times[times.len() / 2];
        let mbps = bytes as f64 / 1e6 / median;
        let pps = polygons as f64 / median;
        if json {
            println!(
                "{}",
                serde_json::json!({
                    "file": f, "bytes": bytes, "polygons": polygons, "runs": runs,
                    "median_s": median, "min_s": times[0], "max_s": times[times.len()-1],
                    "mb_per_s": mbps, "polygons_per_s": pps,
                })
            );
        } else {
            let name = f.file_name().map(|n| n.to_string_lossy().into_owned());
            println!(
                "{:<44} {:>10} {:>9} {:>10.2} {:>9.1} {:>12.0}",
                name.unwrap_or_default(),
                bytes,
                polygons,
                median * 1e3,
                mbps,
                pps
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn expert_time(
    files: &[PathBuf],
    runs: usize,
    moved: Option<&str>,
    json: bool,
) -> anyhow::Result<ExitCode> {
    let mut rules = expert::Rules::default();
    rules.power_budget.limit_w = Some(1e9);
    if !json {
        println!(
            "{:<44} {:>9} {:>9} {:>10} {:>10}",
            "file", "polygons", "findings", "median ms", "max ms"
        );
    }
    for f in files {
        let mut scene = read::load(f, &Default::default()).map_err(|e| anyhow::anyhow!("{e}"))?;
        let polygons = scene.stats().polygons;
        let findings = expert::check(&scene, &rules).findings.len();
        let mut times = Vec::with_capacity(runs);
        match moved {
            None => {
                for _ in 0..runs {
                    let t = Instant::now();
                    std::hint::black_box(expert::check(&scene, &rules));
                    times.push(t.elapsed().as_secs_f64());
                }
            }
            Some(name) => {
                let id = scene
                    .find(name)
                    .with_context(|| format!("{}: no object '{name}' to move", f.display()))?;
                let start = scene.get(id).map(|o| o.transform).unwrap_or_default();
                let mut checker = expert::Checker::new();
                let none = Default::default();
                checker.check(&scene, &none, &rules);
                for k in 0..runs {
                    let mut to = start;
                    to.translation.x += if k % 2 == 0 { 0.01 } else { -0.01 };
                    scene.apply(&[scene::Modification::SetTransform {
                        object: name.to_string(),
                        transform: to,
                    }])?;
                    let t = Instant::now();
                    std::hint::black_box(checker.check(&scene, &none, &rules));
                    times.push(t.elapsed().as_secs_f64());
                }
            }
        }
        times.sort_by(f64::total_cmp);
        let median = times[times.len() / 2];
        if json {
            println!(
                "{}",
                serde_json::json!({
                    "file": f, "polygons": polygons, "findings": findings, "runs": runs,
                    "median_s": median, "min_s": times[0], "max_s": times[times.len() - 1],
                })
            );
        } else {
            let name = f.file_name().map(|n| n.to_string_lossy().into_owned());
            println!(
                "{:<44} {:>9} {:>9} {:>10.3} {:>10.3}",
                name.unwrap_or_default(),
                polygons,
                findings,
                median * 1e3,
                times[times.len() - 1] * 1e3
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
