//! Calculation surfaces: what a lighting design is measured on (EN 12464-1).
//!
//! Each `[[task-area]]` makes up to three surfaces, each with EN 12464-1's grid
//! ([`task_area::grid_counts`]) and its own requirement:
//!
//! - the **task area** itself: horizontal illuminance, Ē_m and U₀ as the rules say;
//! - with `surrounding_m`, its **immediate surrounding**: a band that wide around the area,
//!   on the area's plane, the grid laid over the grown rectangle and the points over the
//!   area left out. Its required Ē_m follows from the task's (EN 12464-1:2011 Table 1,
//!   [`surrounding_lux`]), its U₀ is 0.40;
//! - with `cylindrical_m`, the **cylindrical illuminance** over the area's grid that high
//!   above its top: Ē_m,z ≥ `ez_lux` (150 lx by default) and U₀ ≥ 0.10 (EN 12464-1:2011
//!   §4.6.2; the 2021 edition gives Ē_m,z per task in its tables).
//!
//! The cylindrical illuminance at a point is E_z = (1/π) ∫ L sin ε dω, ε the angle from the
//! vertical; it is the mean over horizontal directions φ of the vertical illuminance
//! E_v(φ) = ∫ L sin ε max(0, cos(φ' − φ)) dω, since the mean of max(0, cos) over a turn is
//! 1/π. It is taken as the mean of E_v over [`CYLINDER_DIRECTIONS`] equally spaced
//! directions: for light from one horizontal direction the error is at most 0.6 %, for
//! smooth (diffuse) light far less.

use glam::Vec3;
use scene::Scene;
use serde::Serialize;

use crate::task_area::{self, Grid, Illuminance, TaskArea};

/// What a surface measures, and against which requirement.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    /// The task area: horizontal illuminance.
    Task,
    /// The band around it: horizontal illuminance.
    Surrounding,
    /// Cylindrical illuminance over the area's grid.
    Cylindrical,
}

impl Kind {
    /// The quantity in words, as the Expert's messages and the report say it.
    pub fn quantity(self) -> &'static str {
        match self {
            Kind::Task | Kind::Surrounding => "maintained illuminance Ē_m",
            Kind::Cylindrical => "maintained cylindrical illuminance Ē_m,z",
        }
    }

    /// The kebab-case name (`task`, `surrounding`, `cylindrical`).
    pub fn as_str(self) -> &'static str {
        match self {
            Kind::Task => "task",
            Kind::Surrounding => "surrounding",
            Kind::Cylindrical => "cylindrical",
        }
    }
}

/// One calculation surface with its grid and requirement.
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    /// The area's object for a task area; `OBJECT surrounding`, `OBJECT cylindrical`.
    pub name: String,
    /// The task area's object (a DEF name).
    pub object: String,
    /// What is measured.
    pub kind: Kind,
    /// Required maintained illuminance, lx.
    pub em_lux: f64,
    /// Required uniformity E_min / Ē.
    pub u0: f64,
    /// The points.
    pub grid: Grid,
    /// For a surrounding, the task area it goes round, in its plane's coordinates:
    /// `[a0, b0, a1, b1]` (metres along `u` and `v`).
    pub hole: Option<[f64; 4]>,
}

/// Horizontal directions over which the cylindrical illuminance is averaged (module docs).
pub const CYLINDER_DIRECTIONS: usize = 24;

/// Uniformity required of an immediate surrounding (EN 12464-1:2011 Table 1).
pub const SURROUNDING_U0: f64 = 0.40;

/// Uniformity required of the cylindrical illuminance (EN 12464-1:2011 §4.6.2).
pub const CYLINDRICAL_U0: f64 = 0.10;

/// The maintained illuminance required of the immediate surrounding of a task area that
/// requires `task_lux` (EN 12464-1:2011 Table 1): 500 lx from 750 lx up, 300 lx for
/// 500 lx, 200 lx for 300 lx, the task's own below. Between the table's rows, the row
/// below applies.
pub fn surrounding_lux(task_lux: f64) -> f64 {
    if task_lux >= 750.0 {
        500.0
    } else if task_lux >= 500.0 {
        300.0
    } else if task_lux >= 300.0 {
        200.0
    } else {
        task_lux
    }
}

/// The calculation surfaces of `area` (module docs), the task area first.
pub fn of_area(scene: &Scene, area: &TaskArea) -> Result<Vec<Surface>, String> {
    let task = task_area::grid(scene, area)?;
    let mut out = Vec::with_capacity(3);
    if area.surrounding_m > 0.0 {
        let s = area.surrounding_m;
        let (a, b) = task.plane.size;
        let outside = |p: f64, q: f64| p < s || p > s + a || q < s || q > s + b;
        let band = task_area::lay(task.plane.grown(s), outside);
        out.push(Surface {
            name: format!("{} surrounding", area.object),
            object: area.object.clone(),
            kind: Kind::Surrounding,
            em_lux: surrounding_lux(area.em_lux),
            u0: SURROUNDING_U0,
            grid: band,
            hole: Some([s, s, s + a, s + b]),
        });
    }
    if let Some(h) = area.cylindrical_m {
        let lift = Vec3::Y * (h - area.height_m) as f32;
        let mut grid = task.clone();
        grid.plane.origin += lift;
        for p in &mut grid.points {
            *p += lift;
        }
        out.push(Surface {
            name: format!("{} cylindrical", area.object),
            object: area.object.clone(),
            kind: Kind::Cylindrical,
            em_lux: area.ez_lux,
            u0: CYLINDRICAL_U0,
            grid,
            hole: None,
        });
    }
    out.insert(
        0,
        Surface {
            name: area.object.clone(),
            object: area.object.clone(),
            kind: Kind::Task,
            em_lux: area.em_lux,
            u0: area.u0,
            grid: task,
            hole: None,
        },
    );
    Ok(out)
}

/// The (new-installation) illuminance at each of `surface`'s points, lux: horizontal, or
/// cylindrical as the module docs say.
pub fn measure(surface: &Surface, light: &dyn Illuminance) -> Vec<f64> {
    let points = &surface.grid.points;
    match surface.kind {
        Kind::Task | Kind::Surrounding => {
            let queries: Vec<(Vec3, Vec3)> = points.iter().map(|&p| (p, Vec3::Y)).collect();
            light.lux(&queries)
        }
        Kind::Cylindrical => {
            let normals: Vec<Vec3> = (0..CYLINDER_DIRECTIONS)
                .map(|k| {
                    let phi = std::f32::consts::TAU * k as f32 / CYLINDER_DIRECTIONS as f32;
                    Vec3::new(phi.cos(), 0.0, phi.sin())
                })
                .collect();
            let queries: Vec<(Vec3, Vec3)> = points
                .iter()
                .flat_map(|&p| normals.iter().map(move |&n| (p, n)))
                .collect();
            light
                .lux(&queries)
                .chunks(CYLINDER_DIRECTIONS)
                .map(|c| c.iter().sum::<f64>() / CYLINDER_DIRECTIONS as f64)
                .collect()
        }
    }
}

/// Mean, minimum, maximum and uniformity U₀ = E_min / Ē of a surface's values (U₀ = 0
/// when Ē is 0).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// Ē.
    pub mean: f64,
    /// E_min.
    pub min: f64,
    /// E_max.
    pub max: f64,
    /// E_min / Ē.
    pub u0: f64,
}

impl Summary {
    /// The summary of `values` (not empty).
    pub fn of(values: &[f64]) -> Summary {
        let mean = values.iter().sum::<f64>() / values.len().max(1) as f64;
        let min = values.iter().copied().fold(f64::INFINITY, f64::min);
        let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Summary {
            mean,
            min,
            max,
            u0: if mean > 0.0 { min / mean } else { 0.0 },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene_of(text: &str) -> Scene {
        let world = vrml97::load_str("t.wrl", text, &Default::default()).unwrap();
        scene::vrml::from_world(&world, None, &Default::default()).unwrap()
    }

    fn desk(surrounding_m: f64, cylindrical_m: Option<f64>) -> TaskArea {
        TaskArea {
            object: "Desk".into(),
            em_lux: 500.0,
            u0: 0.6,
            height_m: 0.0,
            border_m: 0.0,
            surrounding_m,
            cylindrical_m,
            ez_lux: 150.0,
        }
    }

    /// Point light of intensity I at `at`: E = I cos θ / d² on a plane of normal n.
    struct Point(Vec3, f64);

    impl Illuminance for Point {
        fn lux(&self, points: &[(Vec3, Vec3)]) -> Vec<f64> {
            points
                .iter()
                .map(|&(p, n)| {
                    let d = self.0 - p;
                    let cos = f64::from(n.dot(d.normalize())).max(0.0);
                    self.1 * cos / f64::from(d.length_squared())
                })
                .collect()
        }
    }

    #[test]
    fn surrounding_requirements_follow_the_table() {
        assert_eq!(surrounding_lux(1000.0), 500.0);
        assert_eq!(surrounding_lux(750.0), 500.0);
        assert_eq!(surrounding_lux(500.0), 300.0);
        assert_eq!(surrounding_lux(300.0), 200.0);
        assert_eq!(surrounding_lux(200.0), 200.0);
        assert_eq!(surrounding_lux(100.0), 100.0);
    }

    #[test]
    fn a_desk_has_its_band_and_its_cylinder() {
        let s = scene_of(
            "#VRML V2.0 utf8\nDEF Desk Transform { translation 0.8 0.7 0.4 children [\n\
             Shape { geometry Box { size 1.6 0.1 0.8 } } ] }",
        );
        let surfaces = of_area(&s, &desk(0.5, Some(1.2))).unwrap();
        let kinds: Vec<Kind> = surfaces.iter().map(|s| s.kind).collect();
        assert_eq!(kinds, [Kind::Task, Kind::Surrounding, Kind::Cylindrical]);
        let (task, band, cyl) = (&surfaces[0], &surfaces[1], &surfaces[2]);
        assert_eq!(task.grid.counts, (10, 5));
        // The band: 2.6 m × 1.8 m grown, its points all off the desk top, none beyond 0.5 m.
        let size = band.grid.plane.size;
        assert!(
            (size.0 - 2.6).abs() < 1e-5 && (size.1 - 1.8).abs() < 1e-5,
            "{size:?}"
        );
        assert_eq!(band.em_lux, 300.0);
        assert!(!band.grid.points.is_empty());
        for p in &band.grid.points {
            let on_top = (0.0..=1.6).contains(&p.x) && (0.0..=0.8).contains(&p.z);
            assert!(!on_top, "{p} is on the desk");
            assert!(p.x > -0.5 && p.x < 2.1 && p.z > -0.5 && p.z < 1.3, "{p}");
            assert!((p.y - 0.751).abs() < 1e-4);
        }
        let full = band.grid.counts.0 * band.grid.counts.1;
        assert_eq!(band.grid.points.len(), band.grid.cells.len());
        assert!(band.grid.points.len() < full);
        // The cylinder: the task grid 1.2 m above the top.
        assert_eq!(cyl.grid.counts, task.grid.counts);
        for (c, t) in cyl.grid.points.iter().zip(&task.grid.points) {
            assert!((c.y - t.y - 1.2).abs() < 1e-5);
            assert_eq!((c.x, c.z), (t.x, t.z));
        }
        // Without the options, the task area alone.
        assert_eq!(of_area(&s, &desk(0.0, None)).unwrap().len(), 1);
    }

    #[test]
    fn cylindrical_illuminance_of_a_point_source_is_i_sin_over_pi_d2() {
        // E_z = I sin ε / (π d²) for a point source at angle ε from the vertical.
        let s = scene_of(
            "#VRML V2.0 utf8\nDEF Desk Transform { translation 0 0.7 0 children [\n\
             Shape { geometry Box { size 1.6 0.1 0.8 } } ] }",
        );
        let surfaces = of_area(&s, &desk(0.0, Some(1.2))).unwrap();
        let cyl = &surfaces[1];
        let light = Point(Vec3::new(0.3, 3.0, -0.2), 1000.0);
        let values = measure(cyl, &light);
        assert_eq!(values.len(), cyl.grid.points.len());
        for (v, p) in values.iter().zip(&cyl.grid.points) {
            let d = light.0 - *p;
            let sin = f64::from((d.x * d.x + d.z * d.z).sqrt() / d.length());
            let exact = 1000.0 * sin / (std::f64::consts::PI * f64::from(d.length_squared()));
            assert!((v / exact - 1.0).abs() < 0.006, "{v} vs {exact} at {p}");
        }
        // Horizontal on the task: I cos θ / d².
        let task = measure(&surfaces[0], &light);
        let p = surfaces[0].grid.points[0];
        let d = light.0 - p;
        let exact = 1000.0 * f64::from(d.y / d.length()) / f64::from(d.length_squared());
        assert!((task[0] / exact - 1.0).abs() < 1e-6);
        let sum = Summary::of(&task);
        assert!(sum.min <= sum.mean && sum.mean <= sum.max && sum.u0 > 0.0 && sum.u0 <= 1.0);
    }
}
