//! Solves a scene and prints the illuminance at points, as CSV (the contract of
//! `provis illuminance`, DESIGN §5, until that command exists).
//!
//! ```sh
//! cargo run --release -p radiosity --example illuminance_points -- SCENE \
//!     (--points FILE | --grid N [--height H]) [--basis constant|linear] [--accuracy E] [--tolerance T] \
//!     [--max-iterations K] [--min-area-fraction F] [--near-order N]
//! ```
//!
//! `--points FILE`: CSV rows `x,y,z,nx,ny,nz` (metres, unit normal; lines starting with
//! `#` or a letter are skipped). `--grid N`: an N × N cell-centred grid over the scene's
//! bounding box in x and z, at `H` m (default 0.8) above its lowest point, normal +y (a
//! work plane, DESIGN §4: +Y up). Output: a header, then `x,y,z,nx,ny,nz,lux,r,g,b` per
//! point in order, with lux the Rec. 709 luminance of the per-channel illuminance
//! (0.2126, 0.7152, 0.0722). Solver statistics go to standard error.

use std::process::ExitCode;
use std::time::Instant;

use glam::Vec3;
use radiosity::{from_scene, Basis, Input, Settings, Solver};

/// Rec. 709 luminance weights (DESIGN §4).
const REC709: [f32; 3] = [0.2126, 0.7152, 0.0722];

const USAGE: &str = "usage: illuminance_points SCENE (--points FILE | --grid N [--height H]) \
                     [--basis constant|linear] [--accuracy E] [--tolerance T] [--max-iterations K] [--min-area-fraction F] [--near-order N]";

enum Where {
    Points(String),
    Grid { n: usize, height: f32 },
}

struct Options {
    scene: String,
    at: Where,
    settings: Settings,
}

fn parse() -> Result<Options, String> {
    fn value<T: std::str::FromStr>(flag: &str, v: Option<String>) -> Result<T, String> {
        let v = v.ok_or_else(|| format!("{flag} needs a value"))?;
        v.parse().map_err(|_| format!("{flag}: bad value {v}"))
    }
    let mut scene = None;
    let mut points = None;
    let mut grid = None;
    let mut height = 0.8f32;
    let mut settings = Settings::default();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--points" => points = Some(value::<String>("--points", args.next())?),
            "--grid" => grid = Some(value::<usize>("--grid", args.next())?),
            "--height" => height = value("--height", args.next())?,
            "--accuracy" => settings.accuracy = value("--accuracy", args.next())?,
            "--basis" => {
                settings.basis = match args.next().as_deref() {
                    Some("constant") => Basis::Constant,
                    Some("linear") => Basis::Linear,
                    other => return Err(format!("--basis: constant or linear, not {other:?}")),
                }
            }
            "--tolerance" => settings.tolerance = value("--tolerance", args.next())?,
            "--max-iterations" => settings.max_iterations = value("--max-iterations", args.next())?,
            "--min-area-fraction" => {
                settings.min_area_fraction = value("--min-area-fraction", args.next())?
            }
            "--near-order" => settings.near_order = value("--near-order", args.next())?,
            _ if a.starts_with("--") => return Err(format!("unknown flag {a}")),
            _ if scene.is_none() => scene = Some(a),
            _ => return Err(format!("unexpected argument {a}")),
        }
    }
    let at = match (points, grid) {
        (Some(p), None) => Where::Points(p),
        (None, Some(n)) if n > 0 => Where::Grid { n, height },
        _ => return Err("give exactly one of --points FILE or --grid N (N > 0)".into()),
    };
    Ok(Options {
        scene: scene.ok_or("missing SCENE")?,
        at,
        settings,
    })
}

/// Reads `x,y,z,nx,ny,nz` rows; the normal is normalised.
fn read_points(path: &str) -> Result<Vec<(Vec3, Vec3)>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') || line.starts_with(char::is_alphabetic) {
            continue;
        }
        let v: Vec<f32> = line
            .split(',')
            .map(|t| t.trim().parse::<f32>())
            .collect::<Result<_, _>>()
            .map_err(|e| format!("{path}:{}: {e}", i + 1))?;
        if v.len() < 6 || v.iter().any(|x| !x.is_finite()) {
            return Err(format!("{path}:{}: expected x,y,z,nx,ny,nz", i + 1));
        }
        let n = Vec3::new(v[3], v[4], v[5]);
        if n.length_squared() == 0.0 {
            return Err(format!("{path}:{}: zero normal", i + 1));
        }
        out.push((Vec3::new(v[0], v[1], v[2]), n.normalize()));
    }
    Ok(out)
}

/// An `n × n` cell-centred grid over the x–z extent of the input, `height` above its
/// lowest point, facing +y.
fn work_plane(input: &Input, n: usize, height: f32) -> Vec<(Vec3, Vec3)> {
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for p in &input.patches {
        for v in &p.vertices[..usize::from(p.len.min(4))] {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
    }
    let mut out = Vec::with_capacity(n * n);
    for k in 0..n {
        for i in 0..n {
            let fx = (i as f32 + 0.5) / n as f32;
            let fz = (k as f32 + 0.5) / n as f32;
            let x = Vec3::new(
                lo.x + fx * (hi.x - lo.x),
                lo.y + height,
                lo.z + fz * (hi.z - lo.z),
            );
            out.push((x, Vec3::Y));
        }
    }
    out
}

fn main() -> ExitCode {
    let o = match parse() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("{e}\n{USAGE}");
            return ExitCode::FAILURE;
        }
    };
    let scene = match scene::load(std::path::Path::new(&o.scene)) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{}: {e}", o.scene);
            return ExitCode::FAILURE;
        }
    };
    let input = from_scene(&scene);
    let points = match &o.at {
        Where::Points(p) => match read_points(p) {
            Ok(p) => p,
            Err(e) => {
                eprintln!("{e}");
                return ExitCode::FAILURE;
            }
        },
        Where::Grid { n, height } => work_plane(&input, *n, *height),
    };
    let t = Instant::now();
    let mut solver = match Solver::new(&input, o.settings) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{}: {e}", o.scene);
            return ExitCode::FAILURE;
        }
    };
    solver.solve();
    let st = solver.stats();
    eprintln!(
        "{}: accuracy {:e}, {:.2} s, {} iterations, {} links, {} elements, residual {:.2e}, converged {}",
        o.scene,
        o.settings.accuracy,
        t.elapsed().as_secs_f64(),
        st.iterations,
        st.links,
        st.elements,
        solver.reports().last().map_or(0.0, |r| r.residual),
        solver.converged()
    );
    let e = solver.illuminance_many(&points);
    println!("x,y,z,nx,ny,nz,lux,r,g,b");
    for ((x, n), e) in points.iter().zip(&e) {
        let lux: f32 = e.iter().zip(REC709).map(|(c, w)| c * w).sum();
        println!(
            "{},{},{},{},{},{},{},{},{},{}",
            x.x, x.y, x.z, n.x, n.y, n.z, lux, e[0], e[1], e[2]
        );
    }
    ExitCode::SUCCESS
}
