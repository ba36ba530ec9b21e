//! # radiosity — the Provis lighting engine
//!
//! Hierarchical Galerkin radiosity with clustering (DESIGN R2–R3): pure computation, no
//! I/O, no async, deterministic (no random numbers; parallel sums are reduced in a fixed
//! order), parallel with rayon.
//!
//! - [`Input`] — the engine's own scene description: planar [`InputPatch`]es with
//!   reflectance ρ and exitance E (lm/m²), [`PointLight`]s (lm; isotropic, spot, or a
//!   measured luminaire's distribution, [`Measured`]) and [`DistantLight`]s (lux; the
//!   sun). [`from_scene`] (feature `scene`) builds one from a `scene::Scene`.
//! - [`Solver`] — element quadtrees ([`element`]), the cluster hierarchy ([`cluster`]),
//!   links ([`link`]), form factors ([`form_factor`]) with shadow rays through a BVH
//!   ([`bvh`], [`visibility`]), the refinement oracle ([`oracle`]), gather and push–pull,
//!   and illuminance queries ([`Solver::illuminance`]: a final gather, the direct light of
//!   area sources exact at the point, [`direct`]).
//!
//! ```
//! use glam::Vec3;
//! use radiosity::{Input, InputPatch, Settings, Solver};
//! // A black unit-square emitter facing a parallel square 1 m above it.
//! let quad = |z: f32, up: bool, rho: f32, e: f32| {
//!     let mut v = [Vec3::new(0., 0., z), Vec3::new(1., 0., z), Vec3::new(1., 1., z), Vec3::new(0., 1., z)];
//!     if !up { v.reverse(); }
//!     InputPatch { vertices: v, len: 4, reflectance: [rho; 3], exitance: [e; 3], two_sided: false, object: 0 }
//! };
//! let input = Input { patches: vec![quad(0.0, true, 0.0, 1000.0), quad(1.0, false, 0.5, 0.0)], point_lights: vec![], distant_lights: vec![] };
//! let mut solver = Solver::new(&input, Settings::default()).unwrap();
//! solver.solve();
//! let b = solver.patch_radiosity(1, false).unwrap();
//! // F ≈ 0.1998 (Howell's parallel squares): B ≈ ρ · F · 1000.
//! assert!((b[0] - 0.5 * 0.19982 * 1000.0).abs() < 1.0);
//! ```
//!
//! References: [HSA91] Hanrahan, Salzman, Aupperle, *A rapid hierarchical radiosity
//! algorithm*, SIGGRAPH 1991. [SAG94] Smits, Arvo, Greenberg, *A clustering algorithm for
//! radiosity in complex environments*, SIGGRAPH 1994. [SILL95] Sillion, *A unified
//! hierarchical algorithm for global illumination with scattering volumes and object
//! clusters*, IEEE TVCG 1995. [BW96] Bekaert, Willems, *Error control for radiosity*,
//! EGWR 1996. [SD95] Sillion, Drettakis, *Feature-based control of visibility error: a
//! multi-resolution clustering algorithm for global illumination*, SIGGRAPH 1995 (§6.2,
//! progressive multigridding: the refinement budget). Equation numbers (1)–(13) are those of §3.2 of the Provis paper
//! (shared/seed).

#![allow(
    clippy::needless_range_loop,
    reason = "per-channel RGB loops `for c in 0..3` index several arrays at once"
)]

mod anytime;
pub mod basis;
pub mod bvh;
pub mod cluster;
mod delta;
pub mod dense;
pub mod direct;
pub mod element;
mod error;
mod evaluate;
mod fold;
pub mod form_factor;
mod gather;
pub mod geometry;
pub mod hull;
mod input;
mod iterate;
mod light_links;
pub mod link;
mod moved_boxes;
pub mod oracle;
mod params;
mod pushpull;
pub mod quadrature;
mod query;
mod refine;
mod reinsert;
mod report;
mod row_cache;
mod rows;
mod run;
mod selective;
pub mod shaft;
mod smooth;
mod solution;
mod solver;
mod sort;
mod state;
mod structural;
mod surfaces;
#[cfg(test)]
mod test_scenes;
mod texel_gather;
pub mod texture;
mod update;
pub mod visibility;
mod warm_start;

#[cfg(feature = "scene")]
mod from_scene;

pub use anytime::{view_importance, Camera};
pub use error::{Error, SolutionError, Warning};
#[cfg(feature = "scene")]
pub use from_scene::from_scene;
pub use input::{
    DistantLight, Input, InputPatch, Measured, PointLight, SkyPatch, Spot, MAX_COORDINATE,
};
pub use params::{Basis, Method, Norm, Settings};
pub use refine::RECHECK_GROWTH;
pub use report::{EnergyBalance, IterationReport, IterationTimings, Reinserted, Stats};
pub use rows::ROW_SUM_LIMIT;
pub use run::{Progress, Stop, Until};
pub use smooth::SHARP_RATIO;
pub use solution::{SOLUTION_FORMAT_VERSION, SOLUTION_MAGIC};
pub use solver::Solver;
pub use texture::{Atlas, Image, TexelGather, TextureSettings, Tile};
pub use update::{LinkAudit, PairAudit, UpdateReport, UpdateTimings};
