//! `task-illuminance` and `uniformity`: the lighting of task areas against EN 12464-1.
//!
//! A task area is the top surface of a named object (a desk top, a bench) or, with
//! `height_m`, a working plane that high above it (the floor of a room at 0.75 m, with a
//! `border_m` band left out along the walls). The Expert lays the calculation grid of
//! EN 12464-1:2021 §5.2.3 (the 2011 edition's §4.4) over it and asks the lighting for the
//! horizontal illuminance at each point; then
//!
//! - **maintained illuminance** Ē_m = MF · Ē, with Ē the arithmetic mean over the grid of the
//!   (new-installation) illuminance the radiosity solution gives and MF the maintenance
//!   factor (`[lighting] maintenance_factor`, 0.8 by default: CIE 97:2005's clean office
//!   with LED luminaires and a three-year cleaning cycle), must reach `em_lux`. When the
//!   scene's components declare their own (`provis:maintenance-factor`), the lighting has
//!   applied those to their flux already and the rules' factor is not applied again;
//! - **uniformity** U₀ = E_min / Ē (MF cancels) must reach `u0`.
//!
//! The grid (§5.2.3): for an area of sides `a ≥ b`, `d = a`, or `d = b` when `a / b ≥ 2`;
//! the largest cell size is `p = 0.2 · 5^log₁₀(d)` m (at most 10 m); `n = d / p` rounded to
//! the nearest whole number (at least 1) points along `d`, spacing `s = d / n`; the other
//! side gets its length over `s` rounded likewise; the points are the cells' centres. An
//! area of 5 m × 4 m thus gets 8 × 6 points, a 1.6 m × 0.8 m desk 10 × 5.
//!
//! The rectangle of an object: its up-facing polygons (normal within 25° of +Y) highest in
//! the subtree (within 1 cm of the highest), bounded by the smallest rectangle along one of
//! their edges' directions, so that a turned desk gets a turned grid. On the top itself (`height_m = 0`) only the grid points over one of those
//! polygons are kept (an L-shaped top has no points in its notch); the points are 1 mm
//! above the surface so that the surface does not shadow its own points.

use glam::{Vec2, Vec3};
use scene::Scene;
use serde::{Deserialize, Serialize};

use crate::fmt;
use crate::report::{Finding, Severity};
use crate::surfaces::{self, Kind, Summary};

/// The lighting the rules measure: horizontal illuminance in lux (photometric) at points
/// with their unit normals, in the points' order. `provis check` implements it with the
/// radiosity solution (`radiosity::Solver::illuminance_many`, Rec. 709 luminance of the
/// three channels).
pub trait Illuminance {
    /// Lux at each `(point, normal)`.
    fn lux(&self, points: &[(Vec3, Vec3)]) -> Vec<f64>;
}

/// `[lighting]`: what every task area shares.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Lighting {
    /// Maintenance factor MF in (0, 1]: maintained = MF × new (default 0.8).
    pub maintenance_factor: f64,
    /// Default `error`.
    pub severity: Severity,
}

impl Default for Lighting {
    fn default() -> Self {
        Lighting {
            maintenance_factor: 0.8,
            severity: Severity::Error,
        }
    }
}

/// `[[task-area]]`: one area with its requirements (EN 12464-1 Table 5.x: offices,
/// writing and reading, Ē_m = 500 lx, U₀ = 0.60).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskArea {
    /// DEF name of the object whose top surface is the area.
    pub object: String,
    /// Required maintained illuminance Ē_m, lx.
    pub em_lux: f64,
    /// Required uniformity U₀ = E_min / Ē (default 0.4, EN 12464-1's lowest).
    #[serde(default = "default_u0")]
    pub u0: f64,
    /// The working plane's height above the top surface, m (default 0: on it).
    #[serde(default)]
    pub height_m: f64,
    /// A band this wide along the area's edges is left out, m (default 0; 0.5 for a
    /// room's floor).
    #[serde(default)]
    pub border_m: f64,
    /// The immediate surrounding: a band this wide around the area, on its plane, m
    /// (default 0: none; EN 12464-1 asks for at least 0.5 m). Its required Ē_m follows
    /// from the area's (EN 12464-1:2011 Table 1, [`crate::surfaces::surrounding_lux`]), its U₀ is 0.40.
    #[serde(default)]
    pub surrounding_m: f64,
    /// The cylindrical illuminance Ē_z is measured over the area's grid this high above
    /// its top surface, m (1.2 for people seated, 1.6 standing, over a floor). Default:
    /// not measured.
    #[serde(default)]
    pub cylindrical_m: Option<f64>,
    /// Required maintained cylindrical illuminance Ē_m,z, lx (EN 12464-1:2021's tables:
    /// 150 lx where visual communication matters, offices among them); its U₀ is 0.10.
    #[serde(default = "default_ez_lux")]
    pub ez_lux: f64,
}

fn default_ez_lux() -> f64 {
    150.0
}

fn default_u0() -> f64 {
    0.4
}

/// A calculation grid laid over a task area.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    /// Points along the area's first (longer) side and along the other.
    pub counts: (usize, usize),
    /// The world points (1 mm above the plane), row by row.
    pub points: Vec<Vec3>,
    /// Each point's cell (column along `plane.u`, row along `plane.v`).
    pub cells: Vec<(u32, u32)>,
    /// The rectangle the cells tile.
    pub plane: Plane,
}

/// A horizontal rectangle in the world: `origin` a corner, `u` and `v` its unit sides
/// (horizontal, `v` = `u` turned a quarter), `size` their lengths in metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// The corner (at the points' height).
    pub origin: Vec3,
    /// The first side's direction.
    pub u: Vec3,
    /// The second side's direction.
    pub v: Vec3,
    /// The sides' lengths, m.
    pub size: (f64, f64),
}

impl Plane {
    /// The world point at plane coordinates (a, b), metres along `u` and `v`.
    pub fn at(&self, a: f64, b: f64) -> Vec3 {
        self.origin + self.u * a as f32 + self.v * b as f32
    }

    /// This rectangle grown by `d` metres on every side.
    pub fn grown(&self, d: f64) -> Plane {
        Plane {
            origin: self.at(-d, -d),
            size: (self.size.0 + 2.0 * d, self.size.1 + 2.0 * d),
            ..*self
        }
    }
}

/// The number of points along sides `a` and `b` (m) of EN 12464-1's grid (module docs).
pub fn grid_counts(a: f64, b: f64) -> (usize, usize) {
    let (long, short) = if a >= b { (a, b) } else { (b, a) };
    // (2:1 within 0.01 %: sides measured in single precision from a turned model.)
    let d = if short > 0.0 && long >= 2.0 * short * (1.0 - 1e-4) {
        short
    } else {
        long
    };
    let p = (0.2 * 5f64.powf(d.log10())).min(10.0);
    let n = ((d / p).round() as usize).max(1);
    let s = d / n as f64;
    let count = |side: f64| ((side / s).round() as usize).max(1);
    (count(a), count(b))
}

/// The top rectangle of `object`: its up-facing polygons highest in its subtree, as
/// (origin corner, unit side directions u and v on the plane, lengths, height, the
/// polygons projected on the plane as (u, v) outlines).
struct Top {
    corner: Vec2,
    u: Vec2,
    v: Vec2,
    size: (f64, f64),
    height: f32,
    outlines: Vec<Vec<Vec2>>,
}

/// Up-facing: the normal within 25° of +Y.
const UP_COS: f32 = 0.906;

fn top_of(scene: &Scene, object: &str) -> Result<Top, String> {
    let id = scene
        .find(object)
        .ok_or_else(|| format!("no object '{object}' in the scene"))?;
    let subtree: std::collections::HashSet<_> = scene.subtree(id).into_iter().collect();
    let up: Vec<_> = scene
        .world_polygons()
        .into_iter()
        .filter(|p| subtree.contains(&p.object) && p.normal.y >= UP_COS)
        .collect();
    let centre_y = |p: &scene::WorldPolygon| {
        p.vertices[..p.len as usize]
            .iter()
            .map(|v| v.y)
            .sum::<f32>()
            / p.len as f32
    };
    let height = up.iter().map(centre_y).fold(f32::NEG_INFINITY, f32::max);
    if !height.is_finite() {
        return Err(format!("'{object}' has no up-facing surface"));
    }
    let top: Vec<_> = up
        .into_iter()
        .filter(|p| centre_y(p) >= height - 0.01)
        .collect();
    let flat = |v: Vec3| Vec2::new(v.x, v.z);
    let projected: Vec<Vec<Vec2>> = top
        .iter()
        .map(|p| {
            p.vertices[..p.len as usize]
                .iter()
                .map(|&v| flat(v))
                .collect()
        })
        .collect();
    // The smallest rectangle along one of the polygons' edges (a box's top, split into
    // triangles or not, gives its own sides).
    let bounds = |u: Vec2| {
        let v = u.perp();
        let (mut lo, mut hi) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
        for q in projected.iter().flatten() {
            let r = Vec2::new(q.dot(u), q.dot(v));
            lo = lo.min(r);
            hi = hi.max(r);
        }
        (lo, hi)
    };
    let mut best: Option<(f32, Vec2)> = None;
    for outline in &projected {
        for k in 0..outline.len() {
            let Some(u) = (outline[(k + 1) % outline.len()] - outline[k]).try_normalize() else {
                continue;
            };
            let (lo, hi) = bounds(u);
            let area = (hi - lo).x * (hi - lo).y;
            if best.is_none_or(|(a, _)| area < a - 1e-6) {
                best = Some((area, u));
            }
        }
    }
    let u = best.map_or(Vec2::X, |(_, u)| u);
    // The longer side first.
    let (lo, hi) = bounds(u);
    let u = if (hi - lo).y > (hi - lo).x {
        u.perp()
    } else {
        u
    };
    let v = u.perp();
    let (lo, hi) = bounds(u);
    let outlines = projected
        .iter()
        .map(|o| o.iter().map(|q| Vec2::new(q.dot(u), q.dot(v))).collect())
        .collect();
    Ok(Top {
        corner: lo,
        u,
        v,
        size: ((hi.x - lo.x) as f64, (hi.y - lo.y) as f64),
        height,
        outlines,
    })
}

/// Whether `q` lies in the convex or concave polygon `outline` (even–odd rule).
fn inside(outline: &[Vec2], q: Vec2) -> bool {
    let mut odd = false;
    let n = outline.len();
    for k in 0..n {
        let (a, b) = (outline[k], outline[(k + 1) % n]);
        if (a.y > q.y) != (b.y > q.y) {
            let x = a.x + (q.y - a.y) / (b.y - a.y) * (b.x - a.x);
            if q.x < x {
                odd = !odd;
            }
        }
    }
    odd
}

/// The calculation grid of a task area (module docs).
pub fn grid(scene: &Scene, area: &TaskArea) -> Result<Grid, String> {
    let top = top_of(scene, &area.object)?;
    let border = area.border_m.max(0.0);
    let (a, b) = (top.size.0 - 2.0 * border, top.size.1 - 2.0 * border);
    if a <= 0.0 || b <= 0.0 {
        return Err(format!(
            "'{}' ({} m × {} m) is too small for a border of {} m",
            area.object,
            fmt(top.size.0, 2),
            fmt(top.size.1, 2),
            fmt(border, 2)
        ));
    }
    let on_top = area.height_m == 0.0;
    let y = top.height + area.height_m as f32 + 0.001;
    let corner = top.corner + Vec2::splat(border as f32);
    let world = |q: Vec2| {
        let xz = top.u * q.x + top.v * q.y;
        Vec3::new(xz.x, y, xz.y)
    };
    let plane = Plane {
        origin: world(corner),
        u: Vec3::new(top.u.x, 0.0, top.u.y),
        v: Vec3::new(top.v.x, 0.0, top.v.y),
        size: (a, b),
    };
    let grid = lay(plane, |a, b| {
        let q = corner + Vec2::new(a as f32, b as f32);
        !on_top || top.outlines.iter().any(|o| inside(o, q))
    });
    if grid.points.is_empty() {
        return Err(format!("no grid point falls on '{}'", area.object));
    }
    Ok(grid)
}

/// EN 12464-1's grid over `plane` (cell centres, [`grid_counts`]), keeping the points at
/// plane coordinates (a, b) where `keep(a, b)`.
pub fn lay(plane: Plane, keep: impl Fn(f64, f64) -> bool) -> Grid {
    let (a, b) = plane.size;
    let counts = grid_counts(a, b);
    let (mut points, mut cells) = (Vec::new(), Vec::new());
    for j in 0..counts.1 {
        for i in 0..counts.0 {
            let (s, t) = (
                (i as f64 + 0.5) * a / counts.0 as f64,
                (j as f64 + 0.5) * b / counts.1 as f64,
            );
            if keep(s, t) {
                points.push(plane.at(s, t));
                cells.push((i as u32, j as u32));
            }
        }
    }
    Grid {
        counts,
        points,
        cells,
        plane,
    }
}

/// The maintenance factor to apply to the lighting's illuminance, with how a message
/// names it. Components that declare their own (`provis:maintenance-factor`) have it
/// applied by the lighting already (their flux is maintained): the rules' factor is then
/// not applied again, and the factor is 1.
pub fn maintenance_factor(scene: &Scene, lighting: &Lighting) -> (f64, String) {
    let declared = scene.objects().any(|(_, o)| {
        o.component
            .as_ref()
            .is_some_and(|c| c.maintenance_factor.is_some())
    });
    if declared {
        (1.0, "the luminaires' own maintenance factors".to_string())
    } else {
        (
            lighting.maintenance_factor,
            format!("MF {}", fmt(lighting.maintenance_factor, 2)),
        )
    }
}

/// The findings of both rules over every task area: (`task-illuminance`, `uniformity`),
/// or why the rules cannot be run (no task area; an area without a top).
#[allow(clippy::type_complexity, reason = "two rules' outcomes side by side")]
pub fn check(
    scene: &Scene,
    areas: &[TaskArea],
    lighting: &Lighting,
    light: &dyn Illuminance,
) -> (Result<Vec<Finding>, String>, Result<Vec<Finding>, String>) {
    if areas.is_empty() {
        let none = || Err("no [[task-area]] is given".to_string());
        return (none(), none());
    }
    let (mf, mf_text) = maintenance_factor(scene, lighting);
    let (mut low, mut uneven) = (Vec::new(), Vec::new());
    for area in areas {
        let surfaces = match surfaces::of_area(scene, area) {
            Ok(s) => s,
            Err(e) => return (Err(e.clone()), Err(e)),
        };
        for surface in &surfaces {
            let lux = surfaces::measure(surface, light);
            let Summary { mean, min, u0, .. } = Summary::of(&lux);
            let maintained = mf * mean;
            let grid = &surface.grid;
            let where_ = match surface.kind {
                Kind::Task => String::new(),
                Kind::Surrounding => " in the surrounding".to_string(),
                // The quantity says it already.
                Kind::Cylindrical => String::new(),
            };
            let grid_text = format!(
                "{} points of a {} × {} grid",
                grid.points.len(),
                grid.counts.0,
                grid.counts.1
            );
            if maintained < surface.em_lux {
                low.push(Finding {
                    rule: "task-illuminance".into(),
                    severity: lighting.severity,
                    objects: vec![area.object.clone()],
                    value: maintained,
                    limit: surface.em_lux,
                    unit: "lx".into(),
                    message: format!(
                        "{} = {} lx{where_} ({mf_text} × Ē {} lx over {grid_text}) below the required {} lx",
                        surface.kind.quantity(),
                        fmt(maintained, 0),
                        fmt(mean, 0),
                        fmt(surface.em_lux, 0)
                    ),
                });
            }
            if u0 < surface.u0 {
                uneven.push(Finding {
                    rule: "uniformity".into(),
                    severity: lighting.severity,
                    objects: vec![area.object.clone()],
                    value: u0,
                    limit: surface.u0,
                    unit: String::new(),
                    message: format!(
                        "uniformity U₀ = E_min / Ē = {} / {} lx = {}{where_} below the required {} ({grid_text})",
                        fmt(min, 0),
                        fmt(mean, 0),
                        fmt(u0, 2),
                        fmt(surface.u0, 2)
                    ),
                });
            }
        }
    }
    (Ok(low), Ok(uneven))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene_of(text: &str) -> Scene {
        let world = vrml97::load_str("t.wrl", text, &Default::default()).unwrap();
        scene::vrml::from_world(&world, None, &Default::default()).unwrap()
    }

    fn area(object: &str, em_lux: f64, u0: f64) -> TaskArea {
        TaskArea {
            object: object.into(),
            em_lux,
            u0,
            height_m: 0.0,
            border_m: 0.0,
            surrounding_m: 0.0,
            cylindrical_m: None,
            ez_lux: 150.0,
        }
    }

    /// A light given by a formula of the point.
    struct Field(fn(Vec3) -> f64);

    impl Illuminance for Field {
        fn lux(&self, points: &[(Vec3, Vec3)]) -> Vec<f64> {
            points
                .iter()
                .map(|&(p, n)| {
                    assert_eq!(n, Vec3::Y, "horizontal illuminance");
                    (self.0)(p)
                })
                .collect()
        }
    }

    #[test]
    fn the_grid_follows_en_12464_1() {
        // 5 m × 4 m: d = 5, p = 0.2 · 5^log10(5) = 0.616 m, n = round(8.1) = 8, s = 0.625,
        // round(4 / 0.625) = 6 (the worked example of frudawski's egrid).
        assert_eq!(grid_counts(5.0, 4.0), (8, 6));
        assert_eq!(grid_counts(4.0, 5.0), (6, 8));
        // 1.6 m × 0.8 m: a / b = 2, so d = 0.8, p = 0.171, n = round(4.68) = 5, s = 0.16.
        assert_eq!(grid_counts(1.6, 0.8), (10, 5));
        // 10 m × 10 m: p = 1 m, 10 points a side; p is at most 10 m (a 2 km site).
        assert_eq!(grid_counts(10.0, 10.0), (10, 10));
        assert_eq!(grid_counts(2000.0, 1500.0), (200, 150));
        assert_eq!(grid_counts(0.05, 0.05), (2, 2));
        assert_eq!(grid_counts(0.01, 0.01), (1, 1), "at least one point");
    }

    #[test]
    fn a_turned_desk_gets_a_turned_grid_on_its_top() {
        let s = scene_of(
            "#VRML V2.0 utf8\nDEF Desk Transform { translation 2 0.725 1 rotation 0 1 0 0.5 children [\n\
             DEF Top Shape { geometry Box { size 1.6 0.05 0.8 } } ] }",
        );
        let g = grid(&s, &area("Desk", 500.0, 0.6)).unwrap();
        assert_eq!(g.counts, (10, 5));
        assert_eq!(g.points.len(), 50);
        let (c, s30) = (0.5f32.cos(), 0.5f32.sin());
        for p in &g.points {
            assert!((p.y - 0.751).abs() < 1e-4, "1 mm above the top: {p}");
            // In the desk's frame (VRML: +angle turns +X towards −Z).
            let d = *p - Vec3::new(2.0, 0.0, 1.0);
            let (u, v) = (d.x * c - d.z * s30, d.x * s30 + d.z * c);
            assert!(
                u.abs() < 0.8 && v.abs() < 0.4,
                "{p} is on the top ({u}, {v})"
            );
        }
        // Cell centres: the corner point is half a cell (0.08 m) in from both edges.
        let near = g
            .points
            .iter()
            .map(|p| {
                let d = *p - Vec3::new(2.0, 0.0, 1.0);
                ((d.x * c - d.z * s30).abs(), (d.x * s30 + d.z * c).abs())
            })
            .fold((0.0f32, 0.0f32), |m, q| (m.0.max(q.0), m.1.max(q.1)));
        assert!(
            (near.0 - 0.72).abs() < 1e-3 && (near.1 - 0.32).abs() < 1e-3,
            "{near:?}"
        );
    }

    #[test]
    fn an_l_shaped_top_has_no_points_in_its_notch_and_a_border_shrinks_the_grid() {
        let s = scene_of(
            "#VRML V2.0 utf8\nDEF Bench Group { children [\n\
             Transform { translation 1 0.7 0.5 children Shape { geometry Box { size 2 0.1 1 } } }\n\
             Transform { translation 0.5 0.7 1.5 children Shape { geometry Box { size 1 0.1 1 } } } ] }",
        );
        let g = grid(&s, &area("Bench", 500.0, 0.6)).unwrap();
        assert!(!g.points.is_empty());
        for p in &g.points {
            assert!(!(p.x > 1.0 && p.z > 1.0), "{p} is in the notch");
        }
        let full = g.counts.0 * g.counts.1;
        assert!(g.points.len() < full && g.points.len() >= full / 2);
        let floor = scene_of("#VRML V2.0 utf8\nDEF Floor Shape { geometry Box { size 5 0.1 4 } }");
        let mut room = area("Floor", 500.0, 0.6);
        room.height_m = 0.75;
        room.border_m = 0.5;
        let g = grid(&floor, &room).unwrap();
        assert_eq!(g.counts, grid_counts(4.0, 3.0));
        assert!(g
            .points
            .iter()
            .all(|p| (p.y - 0.801).abs() < 1e-4 && p.x.abs() < 2.0));
        room.border_m = 2.5;
        assert!(grid(&floor, &room).unwrap_err().contains("too small"));
    }

    #[test]
    fn maintained_illuminance_and_uniformity_against_their_limits() {
        let s = scene_of(
            "#VRML V2.0 utf8\nDEF Desk Transform { translation 0.5 0.7 0.5 children [\n\
             Shape { geometry Box { size 1 0.1 1 } } ] }",
        );
        let lighting = Lighting::default();
        // Uniform 600 lx: Ē_m = 0.8 × 600 = 480 < 500; U₀ = 1.
        let (low, even) = check(
            &s,
            &[area("Desk", 500.0, 0.6)],
            &lighting,
            &Field(|_| 600.0),
        );
        let low = low.unwrap();
        assert_eq!(low.len(), 1);
        assert!((low[0].value - 480.0).abs() < 1e-9 && low[0].limit == 500.0);
        assert_eq!(low[0].unit, "lx");
        assert!(low[0].message.contains("480 lx"), "{}", low[0].message);
        assert!(even.unwrap().is_empty());
        // E = 200 + 800 x over x ∈ [0, 1]: the grid's mean is its centre's 600 lx (cells
        // symmetric about it), so Ē_m = 480; E_min at the first column's centre.
        let (n, _) = grid_counts(1.0, 1.0);
        let x0 = 0.5 / n as f64;
        let (low, uneven) = check(
            &s,
            &[area("Desk", 400.0, 0.6)],
            &lighting,
            &Field(|p| 200.0 + 800.0 * f64::from(p.x)),
        );
        assert!(low.unwrap().is_empty(), "480 lx ≥ 400 lx");
        let uneven = uneven.unwrap();
        assert_eq!(uneven.len(), 1);
        let u0 = (200.0 + 800.0 * x0) / 600.0;
        assert!(
            (uneven[0].value - u0).abs() < 1e-4,
            "{} vs {u0}",
            uneven[0].value
        );
        // A turned-off MF (1) and a generous limit pass both.
        let lenient = Lighting {
            maintenance_factor: 1.0,
            ..Lighting::default()
        };
        let (low, uneven) = check(
            &s,
            &[area("Desk", 500.0, 0.3)],
            &lenient,
            &Field(|p| 200.0 + 800.0 * f64::from(p.x)),
        );
        assert!(low.unwrap().is_empty() && uneven.unwrap().is_empty());
        // An object without a top cannot be measured.
        let lamp = scene_of("#VRML V2.0 utf8\nDEF Lamp PointLight { }");
        let (a, b) = check(
            &lamp,
            &[area("Lamp", 500.0, 0.6)],
            &lighting,
            &Field(|_| 1.0),
        );
        assert!(a.unwrap_err().contains("no up-facing surface") && b.is_err());
    }
}
