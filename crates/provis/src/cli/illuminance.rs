//! `provis illuminance SCENE --points FILE [--solution FILE] [--json]` and the options of
//! `provis solve` (DESIGN §5):
//! illuminance in lux at points with normals, from a fresh solve or a saved solution.
//!
//! Lux is photometric: the engine's three channels are each in lm/m² (DESIGN §4: an
//! emitter's `emissiveColor × S` per channel, so a white emitter gives S in every
//! channel), and the illuminance of a point is their luminance-weighted sum with the
//! Rec. 709 weights `Y = 0.2126 R + 0.7152 G + 0.0722 B` (DESIGN §4, "Photometric values
//! (lux, cd/m²) use the luminance weights of Rec. 709"). For white light the three
//! channels are equal and Y is that value.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{bail, Context};
use glam::Vec3;
use provis::export::tone::luminance;
use serde::Serialize;

use super::options::{BudgetOption, SolveOptions};
use super::read::{load_scene, ReadOptions};
use super::solve;

/// One query point: position (m) and unit normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Point {
    /// Position, metres.
    pub x: Vec3,
    /// Unit normal (normalised from the file's).
    pub n: Vec3,
}

/// Parses the points file: CSV rows `x,y,z,nx,ny,nz`; blank lines and lines starting
/// with `#` are skipped, and so is a first row that is not numeric (a header). Errors
/// name the line (1-based).
pub fn parse_points(text: &str) -> Result<Vec<Point>, String> {
    let mut out = Vec::new();
    let mut seen_row = false;
    for (i, line) in text.lines().enumerate() {
        let lineno = i + 1;
        let l = line.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = l.split(',').map(str::trim).collect();
        let nums: Vec<Option<f32>> = fields.iter().map(|f| f.parse::<f32>().ok()).collect();
        if !seen_row && nums.iter().all(Option::is_none) {
            seen_row = true; // a header
            continue;
        }
        seen_row = true;
        if fields.len() != 6 {
            return Err(format!(
                "line {lineno}: expected 6 values x,y,z,nx,ny,nz, found {}",
                fields.len()
            ));
        }
        let mut v = [0.0f32; 6];
        for (k, (f, n)) in fields.iter().zip(&nums).enumerate() {
            match n {
                Some(x) if x.is_finite() => v[k] = *x,
                _ => {
                    return Err(format!(
                        "line {lineno}: value {} ({:?}) is not a finite number",
                        k + 1,
                        f
                    ))
                }
            }
        }
        let n = Vec3::new(v[3], v[4], v[5]);
        let len = n.length();
        if !(len.is_finite() && len > 1e-12) {
            return Err(format!("line {lineno}: the normal is zero"));
        }
        out.push(Point {
            x: Vec3::new(v[0], v[1], v[2]),
            n: n / len,
        });
    }
    Ok(out)
}

#[derive(Serialize)]
struct PointJson {
    x: f32,
    y: f32,
    z: f32,
    nx: f32,
    ny: f32,
    nz: f32,
    lux: f32,
    rgb: [f32; 3],
}

#[derive(Serialize)]
struct Stats<'a> {
    solution: Option<&'a Path>,
    #[serde(skip_serializing_if = "Option::is_none")]
    solve: Option<&'a solve::Outcome>,
    elements: usize,
    links: usize,
    iterations: usize,
    points: usize,
}

#[derive(Serialize)]
struct Report<'a> {
    scene: &'a Path,
    points: Vec<PointJson>,
    stats: Stats<'a>,
}

/// The arguments of `provis illuminance`.
#[derive(clap::Args, Clone, Debug)]
pub struct IlluminanceArgs {
    /// Scene file (.wrl, .wrl.gz or .mgf).
    pub scene: PathBuf,
    /// CSV file of points and normals.
    #[arg(long, value_name = "FILE")]
    pub points: PathBuf,
    /// A solution written by `provis solve -o DIR` (DIR/solution.bin) for this scene,
    /// used instead of solving.
    #[arg(long, value_name = "FILE")]
    pub solution: Option<PathBuf>,
    #[command(flatten)]
    pub solve: SolveOptions,
    #[command(flatten)]
    pub budget: BudgetOption,
    /// A JSON object with the points and the solve's statistics.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub read: ReadOptions,
}

/// Runs `provis illuminance`.
pub fn run(args: &IlluminanceArgs) -> anyhow::Result<ExitCode> {
    let (scene_path, points_path, json) = (&args.scene, &args.points, args.json);
    let text = std::fs::read_to_string(points_path)
        .with_context(|| format!("cannot read {}", points_path.display()))?;
    let points =
        parse_points(&text).map_err(|e| anyhow::anyhow!("{}:{e}", points_path.display()))?;
    args.solve.init_threads()?;
    let scene = load_scene(scene_path, &args.read)?;
    let input = radiosity::from_scene(&scene);
    let mut outcome = None;
    let solver = match &args.solution {
        Some(path) => solve::read_solution(path, scene_path, &input)?,
        None => {
            let mut s = solve::new_solver(&input, args.solve.settings(), scene_path)?;
            let until = radiosity::Until {
                budget: args.budget.budget.map(|b| b.0),
                max_iterations: None,
            };
            outcome = Some(solve::solve_showing(&mut s, &until, json, !json));
            s
        }
    };
    if !json {
        solve::print_warnings(&solver);
    }
    let queries: Vec<(Vec3, Vec3)> = points.iter().map(|p| (p.x, p.n)).collect();
    let rgb = solver.illuminance_many(&queries);
    if rgb.iter().flatten().any(|v| !v.is_finite()) {
        bail!("the engine returned a non-finite illuminance (please report this scene)");
    }
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    if json {
        let st = solver.stats();
        let report = Report {
            scene: scene_path,
            points: points
                .iter()
                .zip(&rgb)
                .map(|(p, &c)| PointJson {
                    x: p.x.x,
                    y: p.x.y,
                    z: p.x.z,
                    nx: p.n.x,
                    ny: p.n.y,
                    nz: p.n.z,
                    lux: luminance(c),
                    rgb: c,
                })
                .collect(),
            stats: Stats {
                solution: args.solution.as_deref(),
                solve: outcome.as_ref(),
                elements: st.elements,
                links: st.links,
                iterations: st.iterations,
                points: points.len(),
            },
        };
        writeln!(out, "{}", serde_json::to_string(&report)?)?;
    } else {
        for (p, &c) in points.iter().zip(&rgb) {
            writeln!(out, "{},{},{},{:.4}", p.x.x, p.x.y, p.x.z, luminance(c))?;
        }
    }
    out.flush()?;
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_comments_and_blank_lines() {
        let p = parse_points("x,y,z,nx,ny,nz\n\n# desk\n1, 2, 3, 0, 0, 2\n4,5,6,0,1,0\n").unwrap();
        assert_eq!(p.len(), 2);
        assert_eq!(p[0].x, Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(p[0].n, Vec3::Z, "normal normalised");
        assert_eq!(p[1].n, Vec3::Y);
    }

    #[test]
    fn bad_rows_name_their_line() {
        let e = parse_points("1,2,3,0,0,1\n\n1,2,3,0,0\n").unwrap_err();
        assert!(e.starts_with("line 3:"), "{e}");
        let e = parse_points("1,2,3,0,0,0\n").unwrap_err();
        assert_eq!(e, "line 1: the normal is zero");
        let e = parse_points("# c\n1,2,3,0,0,1\n1,x,3,0,0,1\n").unwrap_err();
        assert!(e.starts_with("line 3: value 2"), "{e}");
        let e = parse_points("1,2,nan,0,0,1\n").unwrap_err();
        assert!(e.starts_with("line 1: value 3"), "{e}");
        // A non-numeric row after the first data row is not a header.
        assert!(parse_points("1,2,3,0,0,1\nx,y,z,nx,ny,nz\n").is_err());
    }

    #[test]
    fn rec709_luminance() {
        assert!((luminance([100.0; 3]) - 100.0).abs() < 1e-4);
        assert!((luminance([0.0, 1.0, 0.0]) - 0.7152).abs() < 1e-7);
    }
}
