//! Calculation grids of the live lighting: the calculation surfaces of the rules' task
//! areas (EN 12464-1, [`expert::surfaces`]) measured on the solver the lighting entity
//! works on, asked on the bus ([`super::BusOrder::Surfaces`], with the project's rules) and
//! answered with [`super::Report::Surfaces`].
//!
//! The values are those of `provis report` ([`crate::report::measure`]): each point's
//! maintained illuminance (the rules' maintenance factor applied), Ē_m, E_min, E_max and
//! U₀ against the requirement, and the isolines at round levels
//! ([`crate::report::plot::surface_isolines`]) in world coordinates, so that a viewer only
//! draws them.

use serde::{Deserialize, Serialize};

use crate::report::plot::{surface_isolines, Isoline};
use crate::report::{Required, SurfaceResult};

/// A grid query on the bus: which one (the asker's number) and the rules whose task areas
/// to measure.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SurfacesQuery {
    /// The asker's number for it, echoed in the answer.
    pub query: u64,
    /// The project's rules in force.
    pub rules: Box<expert::Rules>,
}

/// The grid of a surface as laid (EN 12464-1 §5.2.3): a rectangle of `counts` cells.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    /// Cells along `u` and `v`.
    pub counts: [usize; 2],
    /// A corner of the rectangle, world metres (at the points' height).
    pub origin: [f32; 3],
    /// Its first side's unit direction.
    pub u: [f32; 3],
    /// Its second side's unit direction.
    pub v: [f32; 3],
    /// The sides' lengths, m.
    pub size_m: [f64; 2],
    /// The cells' size along each side, m.
    pub spacing_m: [f64; 2],
    /// For a surrounding, the task area's rectangle left out, `[a0, b0, a1, b1]` in metres
    /// along `u` and `v`; `null` otherwise.
    pub hole: Option<[f64; 4]>,
}

/// A grid point: its cell and its maintained value.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridPoint {
    /// Its cell's column along `u`.
    pub i: u32,
    /// Its cell's row along `v`.
    pub j: u32,
    /// World position (the cell's centre, 1 mm above the plane), m.
    pub x: f32,
    /// World position, m.
    pub y: f32,
    /// World position, m.
    pub z: f32,
    /// Maintained illuminance there, lx (horizontal, or cylindrical for such a surface).
    pub lux: f64,
}

/// One calculation surface, measured, as a viewer draws it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridSurface {
    /// `OBJECT`, `OBJECT surrounding`, `OBJECT cylindrical`.
    pub name: String,
    /// The task area's object.
    pub object: String,
    /// `task`, `surrounding`, `cylindrical`.
    pub kind: String,
    /// The quantity in words.
    pub quantity: String,
    /// Maintained mean illuminance Ē_m, lx.
    pub em_lux: f64,
    /// Maintained minimum, lx.
    pub emin_lux: f64,
    /// Maintained maximum, lx.
    pub emax_lux: f64,
    /// Uniformity E_min / Ē.
    pub u0: f64,
    /// What the rules ask.
    pub required: Requirement,
    /// Ē_m reaches the requirement.
    pub em_pass: bool,
    /// U₀ reaches the requirement.
    pub u0_pass: bool,
    /// The grid.
    pub grid: Grid,
    /// The points, row by row.
    pub points: Vec<GridPoint>,
    /// The isolines at round levels between E_min and E_max, through the cells' centres.
    pub isolines: Vec<Isoline>,
}

/// A surface's requirement.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Requirement {
    /// Ē_m, lx.
    pub em_lux: f64,
    /// U₀.
    pub u0: f64,
}

impl From<Required> for Requirement {
    fn from(r: Required) -> Self {
        Requirement {
            em_lux: r.em_lux,
            u0: r.u0,
        }
    }
}

impl GridSurface {
    /// The surface as measured by the report, with its isolines.
    pub fn of(s: &SurfaceResult) -> GridSurface {
        let g = &s.grid;
        GridSurface {
            name: s.name.clone(),
            object: s.object.clone(),
            kind: s.kind.as_str().to_string(),
            quantity: s.quantity.clone(),
            em_lux: s.em_lux,
            emin_lux: s.emin_lux,
            emax_lux: s.emax_lux,
            u0: s.u0,
            required: s.required.into(),
            em_pass: s.em_pass,
            u0_pass: s.u0_pass,
            grid: Grid {
                counts: g.counts,
                origin: g.origin,
                u: g.u,
                v: g.v,
                size_m: g.size_m,
                spacing_m: g.spacing_m,
                hole: g.hole,
            },
            points: s
                .points
                .iter()
                .map(|p| GridPoint {
                    i: p.i,
                    j: p.j,
                    x: p.x,
                    y: p.y,
                    z: p.z,
                    lux: p.lux,
                })
                .collect(),
            isolines: surface_isolines(s),
        }
    }
}

/// The measured surfaces of one scene revision ([`SurfacesAnswer::result`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Surfaces {
    /// The scene revision of the solution measured.
    pub scene_revision: u64,
    /// The surfaces, in the rules' order (the task area first, then its surrounding and
    /// its cylindrical surface).
    pub surfaces: Vec<GridSurface>,
}

/// Why a grid query has no answer.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "why", content = "reason", rename_all = "kebab-case")]
pub enum SurfacesError {
    /// No lighting solution to measure (none yet, or the scene cannot be lit).
    Unavailable(String),
    /// A task area's grid cannot be laid in the scene as it is (its object is gone, or
    /// has no top).
    Invalid(String),
}

/// The lighting entity's answer to a [`SurfacesQuery`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SurfacesAnswer {
    /// The query's number.
    pub query: u64,
    /// The surfaces, or why there are none.
    pub result: Result<Surfaces, SurfacesError>,
}

/// The surfaces of `rules`' task areas measured in `solver`'s lighting of `scene`.
pub fn measure(
    scene: &scene::Scene,
    rules: &expert::Rules,
    solver: &radiosity::Solver,
) -> Result<Surfaces, SurfacesError> {
    let measured = crate::report::measure(scene, rules, &crate::report::Solved(solver))
        .map_err(SurfacesError::Invalid)?;
    Ok(Surfaces {
        scene_revision: scene.revision,
        surfaces: measured.surfaces.iter().map(GridSurface::of).collect(),
    })
}
