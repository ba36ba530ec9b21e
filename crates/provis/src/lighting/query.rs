//! Point queries of the live lighting: the illuminance at a point with a normal and the
//! luminance of the surface there, asked on the bus ([`super::BusOrder::Illuminance`]) and
//! answered by the lighting entity ([`super::Report::Illuminance`]) from the solver it
//! works on.
//!
//! - Illuminance `E` (lux) is [`radiosity::Solver::illuminance`] (a final gather with the
//!   emitters' light exact, shadows resolved per point), reduced to one photometric value
//!   with the Rec. 709 weights (DESIGN §4, [`crate::export::tone::luminance`]).
//! - Luminance `L` (cd/m²) of the Lambertian surface at the point, per channel
//!   `L = (ρ E + M) / π`: ρ the surface's diffuse reflectance, `M` its self-emitted exitance
//!   (lm/m²), so that `ρ E + M` is its radiosity at that very point, and a Lambertian
//!   surface of radiosity `B` has luminance `B / π` in every direction. The same `E` as the
//!   illuminance (not the element's mean radiosity `B`) so that the two figures agree with
//!   each other and a shadow edge inside an element shows in both.

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::export::tone::luminance;

/// A point is on a polygon when it is within this distance of its plane (metres): a
/// viewer's ray hit lies on its mesh up to single-precision rounding.
pub const ON_SURFACE_M: f32 = 1e-3;

/// An illuminance query on the bus: which one (the asker's number), where, facing where.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct IlluminanceQuery {
    /// The asker's number for it, echoed in the answer.
    pub query: u64,
    /// The point, world metres.
    pub point: [f32; 3],
    /// The unit normal of the surface there (the side lit).
    pub normal: [f32; 3],
}

/// The lighting at one point ([`IlluminanceAnswer::result`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointLighting {
    /// The scene revision of the solution that answered.
    pub scene_revision: u64,
    /// Illuminance, lux (Rec. 709 luminance of `rgb`).
    pub lux: f32,
    /// Illuminance per channel, lm/m².
    pub rgb: [f32; 3],
    /// Luminance of the surface at the point, cd/m²: `(ρ E + M) / π` ([module docs](self));
    /// `None` when the point is on no surface facing the normal.
    pub luminance: Option<f32>,
    /// The Rec. 709 luminance of that surface's reflectance ρ; `None` likewise.
    pub reflectance: Option<f32>,
    /// The name of the shape object of that surface (so that a server hides what a `see`
    /// rule hides from the asker); `None` likewise.
    pub object: Option<String>,
}

impl PointLighting {
    /// The answer without the surface: the illuminance only (for an asker from whom the
    /// surface's object is hidden, as if the point were on none).
    pub fn without_surface(mut self) -> PointLighting {
        self.luminance = None;
        self.reflectance = None;
        self.object = None;
        self
    }
}

/// The lighting entity's answer to an [`IlluminanceQuery`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IlluminanceAnswer {
    /// The query's number.
    pub query: u64,
    /// The lighting there, or why there is none (no solution yet, the scene cannot be lit).
    pub result: Result<PointLighting, String>,
}

impl IlluminanceQuery {
    /// A query of `point` facing `normal` as a client sent them: every value finite, the
    /// point within the engine's coordinates ([`radiosity::MAX_COORDINATE`]), the normal
    /// not zero (it is made unit). The error says what is wrong, for people.
    pub fn checked(query: u64, point: [f64; 3], normal: [f64; 3]) -> Result<Self, String> {
        if let Some(v) = point.iter().chain(&normal).find(|v| !v.is_finite()) {
            return Err(format!("{v} is not a finite number"));
        }
        let limit = f64::from(radiosity::MAX_COORDINATE);
        if let Some(v) = point.iter().find(|v| v.abs() > limit) {
            return Err(format!(
                "the point's coordinate {v} is beyond ±{limit} m (no scene reaches there)"
            ));
        }
        let len = normal.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !(len.is_finite() && len > 1e-9) {
            return Err("the normal is zero: give the unit normal of the surface".into());
        }
        Ok(IlluminanceQuery {
            query,
            point: point.map(|v| v as f32),
            normal: normal.map(|v| (v / len) as f32),
        })
    }
}

/// The side of a scene polygon a query lies on: its reflectance and exitance.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceAt {
    /// The name of the shape object the polygon belongs to.
    pub object: String,
    /// Diffuse reflectance ρ, linear RGB.
    pub reflectance: [f32; 3],
    /// Self-emitted exitance `M`, lm/m² per channel.
    pub exitance: [f32; 3],
}

/// The surface side at `x` facing `n`: the polygon whose plane is nearest `x` (within
/// [`ON_SURFACE_M`]) among those containing its projection, seen from the side `n` points
/// to (its front, or the back of a two-sided polygon).
pub fn surface_at(scene: &scene::Scene, x: Vec3, n: Vec3) -> Option<SurfaceAt> {
    let polygons = scene.world_polygons();
    let mut best: Option<(f32, &scene::WorldPolygon)> = None;
    for p in &polygons {
        let facing = p.normal.dot(n);
        if !(facing > 0.0 || (p.two_sided && facing < 0.0)) {
            continue;
        }
        let d = p.normal.dot(x - p.vertices[0]).abs();
        if d > ON_SURFACE_M || best.is_some_and(|(b, _)| b <= d) {
            continue;
        }
        if contains(&p.vertices[..p.len as usize], p.normal, x) {
            best = Some((d, p));
        }
    }
    best.map(|(_, p)| {
        let m = scene.material(p.material);
        SurfaceAt {
            object: scene
                .get(p.object)
                .map_or_else(String::new, |o| o.name.clone()),
            reflectance: m.reflectance,
            exitance: m.exitance,
        }
    })
}

/// Whether the projection of `x` on the plane of the convex polygon `v` (unit normal `n`)
/// lies inside it or on its edges (with a tolerance of [`ON_SURFACE_M`]).
fn contains(v: &[Vec3], n: Vec3, x: Vec3) -> bool {
    (0..v.len()).all(|i| {
        let (a, b) = (v[i], v[(i + 1) % v.len()]);
        let edge = b - a;
        let len = edge.length();
        // Signed distance of x from the edge, positive inside (counter-clockwise winding).
        len <= 0.0 || n.cross(edge).dot(x - a) / len >= -ON_SURFACE_M
    })
}

/// The answer of `solver` (of scene revision `scene_revision`) at `x` facing `n`, with the
/// luminance of `surface` when the point is on one.
pub fn point_lighting(
    solver: &radiosity::Solver,
    scene_revision: u64,
    x: Vec3,
    n: Vec3,
    surface: Option<SurfaceAt>,
) -> PointLighting {
    let rgb = solver.illuminance(x, n);
    let lum = surface.as_ref().map(|s| {
        let b = [0, 1, 2].map(|c| s.reflectance[c] * rgb[c] + s.exitance[c]);
        luminance(b) / std::f32::consts::PI
    });
    PointLighting {
        scene_revision,
        lux: luminance(rgb),
        rgb,
        luminance: lum,
        reflectance: surface.as_ref().map(|s| luminance(s.reflectance)),
        object: surface.map(|s| s.object),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FLOOR: &str = "#VRML V2.0 utf8\n\
        DEF Floor Transform { children [ Shape {\n\
          appearance Appearance { material Material { diffuseColor 0.5 0.5 0.5 } }\n\
          geometry IndexedFaceSet { coord Coordinate { point [ -1 0 1, 1 0 1, 1 0 -1, -1 0 -1 ] }\n\
            coordIndex [ 0 1 2 3 -1 ] } } ] }\n";

    fn floor() -> scene::Scene {
        let world = vrml97::load_str("floor.wrl", FLOOR, &Default::default()).expect("parses");
        scene::vrml::from_world(&world, None, &Default::default()).expect("imports")
    }

    #[test]
    fn queries_are_checked_and_their_normal_made_unit() {
        let q = IlluminanceQuery::checked(7, [1.0, 2.0, 3.0], [0.0, 2.0, 0.0]).expect("valid");
        assert_eq!(
            (q.query, q.point, q.normal),
            (7, [1.0, 2.0, 3.0], [0.0, 1.0, 0.0])
        );
        let e = IlluminanceQuery::checked(1, [0.0; 3], [0.0; 3]).unwrap_err();
        assert!(e.contains("normal is zero"), "{e}");
        let e = IlluminanceQuery::checked(1, [f64::NAN, 0.0, 0.0], [0.0, 1.0, 0.0]).unwrap_err();
        assert!(e.contains("not a finite number"), "{e}");
        let e = IlluminanceQuery::checked(1, [0.0; 3], [0.0, f64::INFINITY, 0.0]).unwrap_err();
        assert!(e.contains("not a finite number"), "{e}");
        let e = IlluminanceQuery::checked(1, [0.0, 2e6, 0.0], [0.0, 1.0, 0.0]).unwrap_err();
        assert!(e.contains("beyond"), "{e}");
        // Tiny but not zero: still a direction.
        assert!(IlluminanceQuery::checked(1, [0.0; 3], [0.0, 1e-6, 0.0]).is_ok());
    }

    #[test]
    fn the_surface_under_a_point_is_found_from_its_lit_side_only() {
        let scene = floor();
        let on = surface_at(&scene, Vec3::new(0.3, 0.0, -0.2), Vec3::Y).expect("on the floor");
        assert_eq!(on.reflectance, [0.5; 3]);
        assert_eq!(on.exitance, [0.0; 3]);
        assert_eq!(
            on.object,
            scene
                .get(scene.world_polygons()[0].object)
                .expect("shape")
                .name
        );
        // Within the tolerance of the plane, on an edge.
        assert!(surface_at(&scene, Vec3::new(1.0, 0.0005, 0.0), Vec3::Y).is_some());
        // Above the floor, beside it, or from below a one-sided floor: no surface.
        assert!(surface_at(&scene, Vec3::new(0.0, 0.01, 0.0), Vec3::Y).is_none());
        assert!(surface_at(&scene, Vec3::new(1.2, 0.0, 0.0), Vec3::Y).is_none());
        assert!(surface_at(&scene, Vec3::new(0.0, 0.0, 0.0), Vec3::NEG_Y).is_none());
    }
}
