//! The lighting report (`provis report`, `docs/report.md`): the calculation surfaces of
//! the rules' task areas measured in the solved lighting (Ē_m, E_min, E_max, U₀ against
//! EN 12464-1), the luminaire schedule, the Expert's findings and the method, as data
//! ([`Report`], written as `report.json`) and as a page ([`html::page`], `report.html`).
//!
//! Rooms: this file (the data and how it is measured), [`schedule`] (the luminaires),
//! [`plot`] (false colour, isolines), [`views`] (the viewpoints in false colour), [`html`]
//! (the page).

pub mod html;
pub mod plot;
pub mod schedule;
pub mod views;

use std::cell::RefCell;
use std::collections::HashMap;

use expert::surfaces::{self, Kind, Summary};
use expert::Illuminance;
use glam::Vec3;
use scene::Scene;
use serde::Serialize;

pub use schedule::{LuminaireType, Schedule};
pub use views::View;

/// How the lighting was computed, for the report's method section.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Method {
    /// The engine, in words.
    pub engine: String,
    /// The Galerkin basis (`constant`, `linear`).
    pub basis: String,
    /// The accuracy asked (`--accuracy`: the link error tolerance relative to the
    /// scene's light).
    pub accuracy: f64,
    /// The residual of the last iteration (relative change of the radiosity).
    pub residual: f64,
    /// Iterations.
    pub iterations: usize,
    /// Whether the stopping rule held.
    pub converged: bool,
    /// Why the solve stopped (`converged`, `iteration-limit`, `budget`).
    pub stop: String,
    /// Elements of the hierarchy.
    pub elements: usize,
    /// Links.
    pub links: usize,
    /// Wall time of the solve, s.
    pub seconds: f64,
    /// How the illuminance at the grid points is computed.
    pub points: String,
}

/// The grid of a surface, as laid (EN 12464-1 §5.2.3).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GridInfo {
    /// Points along `u` and `v` of the full rectangle.
    pub counts: [usize; 2],
    /// A corner of the rectangle, world metres (at the points' height).
    pub origin: [f32; 3],
    /// Its first side's unit direction.
    pub u: [f32; 3],
    /// Its second side's unit direction.
    pub v: [f32; 3],
    /// The sides' lengths, m.
    pub size_m: [f64; 2],
    /// The spacing along each side, m.
    pub spacing_m: [f64; 2],
    /// The height of the points above the world's origin, m.
    pub height_m: f32,
    /// For a surrounding, the task area's rectangle left out, `[a0, b0, a1, b1]` in metres
    /// along `u` and `v`.
    pub hole: Option<[f64; 4]>,
}

/// One grid point and its maintained value.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Point {
    /// World position, m.
    pub x: f32,
    /// World position, m.
    pub y: f32,
    /// World position, m.
    pub z: f32,
    /// Its cell: column along `u`.
    pub i: u32,
    /// Its cell: row along `v`.
    pub j: u32,
    /// Maintained illuminance there, lx (horizontal, or cylindrical for such a surface).
    pub lux: f64,
}

/// A surface's requirement.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Required {
    /// Ē_m, lx.
    pub em_lux: f64,
    /// U₀.
    pub u0: f64,
}

/// One calculation surface, measured.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SurfaceResult {
    /// `OBJECT`, `OBJECT surrounding`, `OBJECT cylindrical`.
    pub name: String,
    /// The task area's object.
    pub object: String,
    /// `task`, `surrounding`, `cylindrical`.
    pub kind: Kind,
    /// The quantity in words.
    pub quantity: String,
    /// Maintained mean illuminance Ē_m = MF · Ē, lx (the mean of `points`).
    pub em_lux: f64,
    /// Maintained minimum, lx.
    pub emin_lux: f64,
    /// Maintained maximum, lx.
    pub emax_lux: f64,
    /// Uniformity E_min / Ē.
    pub u0: f64,
    /// The new installation's mean (before the maintenance factor), lx.
    pub mean_new_lux: f64,
    /// What EN 12464-1 (through the rules) asks.
    pub required: Required,
    /// Ē_m reaches the requirement.
    pub em_pass: bool,
    /// U₀ reaches the requirement.
    pub u0_pass: bool,
    /// The grid.
    pub grid: GridInfo,
    /// The points, row by row.
    pub points: Vec<Point>,
    /// Whether it is a working plane over a floor (`height_m > 0`), counted in the
    /// power density.
    pub working_plane: bool,
    /// Its area, m² (a working plane's with its border; a surrounding's band).
    pub area_m2: f64,
}

/// The whole report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    /// The scene, as named on the command line.
    pub scene: String,
    /// When it was made, UTC (`YYYY-MM-DD HH:MM UTC`).
    pub date: String,
    /// The program and its version.
    pub program: String,
    /// The maintenance factor applied to the computed illuminance.
    pub maintenance_factor: f64,
    /// Where it comes from, in words.
    pub maintenance: String,
    /// The calculation surfaces, in the rules' order.
    pub surfaces: Vec<SurfaceResult>,
    /// The scene's viewpoints rendered with their luminance in false colour (filled by
    /// the caller, who has the solver: [`views::render_views`]).
    pub views: Vec<View>,
    /// The luminaires.
    pub luminaires: Schedule,
    /// The method.
    pub method: Method,
    /// The Expert's check of the same scene and rules.
    pub expert: expert::Report,
}

/// The illuminance of `light` remembered per query: the Expert's check asks for the very
/// points the report measured, and gets them without a second gather.
struct Remembered<'a> {
    light: &'a dyn Illuminance,
    seen: RefCell<HashMap<[u32; 6], f64>>,
}

fn key(p: Vec3, n: Vec3) -> [u32; 6] {
    [p.x, p.y, p.z, n.x, n.y, n.z].map(f32::to_bits)
}

impl Illuminance for Remembered<'_> {
    fn lux(&self, points: &[(Vec3, Vec3)]) -> Vec<f64> {
        let missing: Vec<(Vec3, Vec3)> = {
            let seen = self.seen.borrow();
            points
                .iter()
                .filter(|&&(p, n)| !seen.contains_key(&key(p, n)))
                .copied()
                .collect()
        };
        if !missing.is_empty() {
            let values = self.light.lux(&missing);
            let mut seen = self.seen.borrow_mut();
            for (&(p, n), v) in missing.iter().zip(values) {
                seen.insert(key(p, n), v);
            }
        }
        let seen = self.seen.borrow();
        points.iter().map(|&(p, n)| seen[&key(p, n)]).collect()
    }
}

/// The calculation surfaces of a scene's task areas, measured ([`measure`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Measured {
    /// The maintenance factor applied to the computed illuminance.
    pub maintenance_factor: f64,
    /// Where it comes from, in words.
    pub maintenance: String,
    /// The surfaces, in the rules' order.
    pub surfaces: Vec<SurfaceResult>,
}

/// The lighting of a solver as the report measures it: lux as the Rec. 709 luminance of
/// the final gather's three channels ([`radiosity::Solver::illuminance_many`], DESIGN §4).
pub struct Solved<'a>(pub &'a radiosity::Solver);

impl Illuminance for Solved<'_> {
    fn lux(&self, points: &[(Vec3, Vec3)]) -> Vec<f64> {
        self.0
            .illuminance_many(points)
            .into_iter()
            .map(|c| f64::from(crate::export::tone::luminance(c)))
            .collect()
    }
}

/// Measures the calculation surfaces of `rules`' task areas in `light`: each point's
/// maintained illuminance (the rules' maintenance factor applied), Ē_m, E_min, E_max and
/// U₀ against the requirement. An error names a task area whose grid cannot be laid.
pub fn measure(
    scene: &Scene,
    rules: &expert::Rules,
    light: &dyn Illuminance,
) -> Result<Measured, String> {
    let (mf, maintenance) = expert::task_area::maintenance_factor(scene, &rules.lighting);
    let mut out = Vec::new();
    for area in &rules.task_area {
        for s in surfaces::of_area(scene, area)? {
            let values: Vec<f64> = surfaces::measure(&s, light);
            let new = Summary::of(&values);
            let kept = Summary::of(&values.iter().map(|v| mf * v).collect::<Vec<_>>());
            let g = &s.grid;
            let (a, b) = g.plane.size;
            let working_plane = s.kind == Kind::Task && area.height_m > 0.0;
            let area_m2 = match s.kind {
                Kind::Task if working_plane => {
                    (a + 2.0 * area.border_m) * (b + 2.0 * area.border_m)
                }
                Kind::Surrounding => {
                    let h = s.hole.unwrap_or([0.0; 4]);
                    a * b - (h[2] - h[0]) * (h[3] - h[1])
                }
                _ => a * b,
            };
            out.push(SurfaceResult {
                name: s.name.clone(),
                object: s.object.clone(),
                kind: s.kind,
                quantity: s.kind.quantity().to_string(),
                em_lux: kept.mean,
                emin_lux: kept.min,
                emax_lux: kept.max,
                u0: new.u0,
                mean_new_lux: new.mean,
                required: Required {
                    em_lux: s.em_lux,
                    u0: s.u0,
                },
                em_pass: kept.mean >= s.em_lux,
                u0_pass: new.u0 >= s.u0,
                grid: GridInfo {
                    counts: [g.counts.0, g.counts.1],
                    origin: g.plane.origin.to_array(),
                    u: g.plane.u.to_array(),
                    v: g.plane.v.to_array(),
                    size_m: [a, b],
                    spacing_m: [a / g.counts.0 as f64, b / g.counts.1 as f64],
                    height_m: g.plane.origin.y,
                    hole: s.hole,
                },
                points: g
                    .points
                    .iter()
                    .zip(&g.cells)
                    .zip(&values)
                    .map(|((p, &(i, j)), v)| Point {
                        x: p.x,
                        y: p.y,
                        z: p.z,
                        i,
                        j,
                        lux: mf * v,
                    })
                    .collect(),
                working_plane,
                area_m2,
            });
        }
    }
    Ok(Measured {
        maintenance_factor: mf,
        maintenance,
        surfaces: out,
    })
}

/// Measures the calculation surfaces of `rules`' task areas in `light` ([`measure`]) and
/// checks the scene with the Expert. `scene_name` and `method` are reported as given. An
/// error names a task area whose grid cannot be laid.
pub fn build(
    scene: &Scene,
    scene_name: &str,
    rules: &expert::Rules,
    light: &dyn Illuminance,
    method: Method,
) -> Result<Report, String> {
    let light = Remembered {
        light,
        seen: RefCell::new(HashMap::new()),
    };
    let measured = measure(scene, rules, &light)?;
    let planes: Vec<(f64, f64)> = measured
        .surfaces
        .iter()
        .filter(|s| s.working_plane)
        .map(|s| (s.area_m2, s.em_lux))
        .collect();
    let luminaires = schedule::schedule(scene, &planes);
    let expert = expert::check_lit(scene, &Default::default(), rules, Some(&light));
    Ok(Report {
        scene: scene_name.to_string(),
        date: utc_now(),
        program: format!("Provis {}", env!("CARGO_PKG_VERSION")),
        maintenance_factor: measured.maintenance_factor,
        maintenance: measured.maintenance,
        surfaces: measured.surfaces,
        views: Vec::new(),
        luminaires,
        method,
        expert,
    })
}

/// The time now, UTC, as `YYYY-MM-DD HH:MM UTC`.
fn utc_now() -> String {
    let text = crate::clock::utc(crate::clock::now_ms());
    format!("{} UTC", &text[..16])
}
