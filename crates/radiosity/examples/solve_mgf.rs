//! Solves a scene (MGF or VRML97) and prints one line per iteration, then a summary.
//!
//! `cargo run --release -p radiosity --example solve_mgf -- <scene> [max_iterations]
//! [max_splits_per_iteration] [--threads N] [--basis constant|linear] [--accuracy E] [--tolerance T] [--regather R] [--quiet] [--textures N]`
//!
//! `--textures N` then times the radiosity textures of the solution (`Solver::atlases`, the
//! packed atlases the viewer and the exports get) N times each as blocks, smooth (the
//! default) and with the final gather at texels (direct, full), and prints the medians and
//! the texel counts.
//!
//! `--threads N` sizes rayon's global pool (default: rayon's, i.e. `RAYON_NUM_THREADS` or
//! the number of CPUs). The summary line ends with `key=value` pairs (seconds, iterations,
//! links, elements, rays, residual, converged) that scripts can parse; measure peak memory
//! from outside, e.g. with `/usr/bin/time -v`.

use std::process::ExitCode;
use std::time::Instant;

use radiosity::{from_scene, Basis, Settings, Solver, TexelGather, TextureSettings, Warning};

const USAGE: &str = "usage: solve_mgf <scene> [max_iterations] [max_splits_per_iteration] \
                     [--threads N] [--basis constant|linear] [--accuracy E] [--tolerance T] [--regather R] [--quiet] [--textures N]";

/// Command-line options of this example.
struct Options {
    path: String,
    settings: Settings,
    threads: Option<usize>,
    quiet: bool,
    textures: usize,
}

fn parse() -> Result<Options, String> {
    let mut settings = Settings::default();
    let mut path = None;
    let mut positional = 0;
    let mut threads = None;
    let mut quiet = false;
    let mut textures = 0;
    let mut args = std::env::args().skip(1);
    fn value<T: std::str::FromStr>(flag: &str, v: Option<String>) -> Result<T, String> {
        let v = v.ok_or_else(|| format!("{flag} needs a value"))?;
        v.parse().map_err(|_| format!("{flag}: not a number: {v}"))
    }
    while let Some(a) = args.next() {
        match a.as_str() {
            "--threads" => threads = Some(value("--threads", args.next())?),
            "--accuracy" => settings.accuracy = value("--accuracy", args.next())?,
            "--basis" => {
                settings.basis = match args.next().as_deref() {
                    Some("constant") => Basis::Constant,
                    Some("linear") => Basis::Linear,
                    other => return Err(format!("--basis: constant or linear, not {other:?}")),
                }
            }
            "--tolerance" => settings.tolerance = value("--tolerance", args.next())?,
            "--regather" => settings.regather = value("--regather", args.next())?,
            "--quiet" => quiet = true,
            "--textures" => textures = value("--textures", args.next())?,
            _ if a.starts_with("--") => return Err(format!("unknown flag {a}")),
            _ => {
                match positional {
                    0 => path = Some(a),
                    1 => settings.max_iterations = value("max_iterations", Some(a))?,
                    2 => {
                        settings.max_splits_per_iteration =
                            value("max_splits_per_iteration", Some(a))?
                    }
                    _ => return Err(format!("unexpected argument {a}")),
                }
                positional += 1;
            }
        }
    }
    Ok(Options {
        path: path.ok_or("missing scene")?,
        settings,
        threads,
        quiet,
        textures,
    })
}

/// A warning in one short phrase (patch lists are summarised by their length).
fn brief(w: &Warning) -> String {
    match w {
        Warning::DegeneratePatches(p) => format!("{} degenerate patches", p.len()),
        Warning::NonPlanarQuads(p) => format!("{} non-planar quads", p.len()),
        other => format!("{other:?}"),
    }
}

fn main() -> ExitCode {
    let o = match parse() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("{e}\n{USAGE}");
            return ExitCode::FAILURE;
        }
    };
    if let Some(n) = o.threads {
        if let Err(e) = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
        {
            eprintln!("--threads: {e}");
            return ExitCode::FAILURE;
        }
    }
    let path = &o.path;
    let scene = match scene::load(std::path::Path::new(path)) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{path}: {e}");
            return ExitCode::FAILURE;
        }
    };
    let input = from_scene(&scene);
    let t = Instant::now();
    let mut s = match Solver::new(&input, o.settings) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{path}: {e}");
            return ExitCode::FAILURE;
        }
    };
    s.solve();
    let secs = t.elapsed().as_secs_f64();
    if !o.quiet {
        for r in s.reports() {
            println!(
                "it {:3}: residual {:.2e}, refined {:6}, pending {:6}, links {:8}, elements {:7}, transfer ratio {:.4}, leaving/emitted {:.4} | ms: refine {:.0}, sort {:.0}, rows {:.0}, gather {:.0} ({} links gathered)",
                r.iteration,
                r.residual,
                r.refined,
                r.pending,
                r.links,
                r.elements,
                r.energy.transfer_ratio,
                r.energy.leaving_before[0] / r.energy.emitted[0],
                r.timings.refine,
                r.timings.sort,
                r.timings.rows,
                r.timings.gather,
                r.gathered,
            );
        }
    }
    let st = s.stats();
    let residual = s.reports().last().map_or(0.0, |r| r.residual);
    println!(
        "{path}: {secs:.2} s, {} iterations, {} links, {} elements, residual {residual:.2e}, converged {}, warnings [{}]",
        st.iterations,
        st.links,
        st.elements,
        s.converged(),
        s.warnings()
            .iter()
            .map(brief)
            .collect::<Vec<_>>()
            .join(", ")
    );
    println!(
        "summary seconds={secs:.3} iterations={} links={} elements={} rays={} residual={residual:.3e} converged={} threads={} basis={:?}",
        st.iterations,
        st.links,
        st.elements,
        st.rays,
        s.converged(),
        rayon::current_num_threads(),
        o.settings.basis
    );
    if o.textures > 0 {
        time_textures(&s, o.textures);
    }
    ExitCode::SUCCESS
}

/// Times `Solver::atlases` `runs` times in each mode and prints the medians.
fn time_textures(s: &Solver, runs: usize) {
    let blocks = TextureSettings {
        smooth: false,
        ..TextureSettings::default()
    };
    let direct = TextureSettings {
        gather: TexelGather::Direct,
        ..TextureSettings::default()
    };
    let full = TextureSettings {
        gather: TexelGather::Full,
        ..TextureSettings::default()
    };
    for (name, ts) in [
        ("blocks", blocks),
        ("smooth", TextureSettings::default()),
        ("gather direct", direct),
        ("gather full", full),
    ] {
        let mut times = Vec::with_capacity(runs);
        let mut texels = 0;
        for _ in 0..runs {
            let t = Instant::now();
            let atlases = s.atlases(&ts);
            times.push(t.elapsed().as_secs_f64());
            texels = atlases
                .iter()
                .map(|a| a.image.width as usize * a.image.height as usize)
                .sum::<usize>();
        }
        times.sort_by(f64::total_cmp);
        println!(
            "textures {name}: median {:.1} ms of {runs} (min {:.1}, max {:.1}), {texels} texels in the atlases",
            1e3 * times[runs / 2],
            1e3 * times[0],
            1e3 * times[runs - 1],
        );
    }
}
