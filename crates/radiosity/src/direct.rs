//! Direct light at a point, exactly: the final gather of the self-emitted light at the
//! points a designer looks at (`provis illuminance`, the Expert's grids).
//!
//! For each emitting side, `E_direct(x) = M F_vis(x → P)`, M its self-emitted exitance and
//! `F_vis` the form factor from the point to the part of its polygon P that `x` sees.
//! `F_vis` is found by subdividing P adaptively [Hanrahan, Salzman & Aupperle 1991 §4;
//! Lischinski, Tampieri & Greenberg 1992 on resolving shadows at points]: a piece whose
//! hull with `x` no primitive enters is wholly visible, and counts with its exact form
//! factor (Lambert's contour integral in double precision,
//! [`crate::form_factor::form_factor_point_polygon_f64`]); a piece that may be partly
//! hidden is split in four, down to pieces worth [`PIECE`] of the emitter's unoccluded
//! form factor (or [`MAX_DEPTH`] splits), whose visible fraction is then estimated by
//! 3 × 3 shadow rays — or, from [`SURE_DEPTH`] splits on, as soon as those rays agree
//! (all seen, all hidden: the inside of an umbra is not split). The error is thus
//! confined to the pieces along the penumbra's edges, each under [`PIECE`] of the
//! emitter's light.
//!
//! The sky is gathered the same way, patch by patch ([`crate::SkyPatch`]): a patch is the
//! polygon along its corner directions from the point, beyond the scene, so that it
//! subtends from the point exactly its solid angle; `E = π L F_vis`, its rays traced from
//! the point out of the scene.

use glam::Vec3;

use crate::form_factor::form_factor_point_polygon_wide;
use crate::geometry::Polygon;
use crate::hull::ConvexHull;
use crate::input::SkyPatch;
use crate::quadrature::{GaussLegendre, PolygonNodes};
use crate::solver::Solver;

/// The smallest piece of an emitter subdivided for visibility, as a fraction of the
/// emitter's unoccluded form factor from the point.
pub const PIECE: f64 = 2e-4;

/// The most times an emitter's polygon is split in four for one point.
pub const MAX_DEPTH: u32 = 9;

/// From this depth on, a piece whose 3 × 3 shadow rays all agree is not split further.
pub const SURE_DEPTH: u32 = 2;

/// How finely an emitter is split for the visibility of its light at one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Subdivision {
    /// The smallest piece, as a fraction of the emitter's unoccluded form factor.
    pub piece: f64,
    /// The most splits in four.
    pub max_depth: u32,
}

impl Subdivision {
    /// For the points a designer reads ([`PIECE`], [`MAX_DEPTH`]).
    pub const POINTS: Subdivision = Subdivision {
        piece: PIECE,
        max_depth: MAX_DEPTH,
    };

    /// For texels (the final gather of textures, [`crate::texel_gather`]): pieces of 1 %
    /// of the emitter, 5 splits — a texel's shadow edge within about a per cent.
    pub const TEXELS: Subdivision = Subdivision {
        piece: 1e-2,
        max_depth: 5,
    };
}

impl Solver {
    /// The self-emitted light of side `side` reaching `x` (normal `n`), lux per channel.
    pub(crate) fn direct_from_emitter(
        &self,
        x: Vec3,
        n: Vec3,
        side: usize,
        how: Subdivision,
    ) -> [f32; 3] {
        let s = &self.sides[side];
        let f0 = unoccluded(x, n, &s.polygon);
        if f0 <= 0.0 {
            return [0.0; 3];
        }
        let f = if self.settings.shadows {
            let toward = Toward::Surface(s.input);
            self.visible_form_factor(x, n, &s.polygon, toward, (f0, f0), 0, how)
        } else {
            f0
        };
        s.e.map(|m| (m as f64 * f) as f32)
    }

    /// The light of a patch of sky reaching `x` (normal `n`), lux per channel:
    /// `L F_vis(x → patch)` with `π L F` the illuminance of a uniform patch; the patch is
    /// the polygon whose corners lie along its corner directions from `x`, beyond the
    /// scene (so that it subtends from `x` exactly the patch's solid angle).
    pub(crate) fn direct_from_sky(
        &self,
        x: Vec3,
        n: Vec3,
        patch: &SkyPatch,
        how: Subdivision,
    ) -> [f32; 3] {
        let reach = 2.0 * self.visibility.escape(x).map_or(1.0, |(_, r)| r);
        let mut v = [Vec3::ZERO; 4];
        for (d, c) in v.iter_mut().zip(&patch.corners[..patch.len as usize]) {
            *d = x + c.normalize() * reach;
        }
        let len = patch.len as usize;
        let mut p = Polygon::new(&v[..len]);
        if p.normal.dot(x - p.vertices[0]) < 0.0 {
            v[..len].reverse();
            p = Polygon::new(&v[..len]);
        }
        let f0 = unoccluded(x, n, &p);
        if f0 <= 0.0 {
            return [0.0; 3];
        }
        let f = if self.settings.shadows {
            self.visible_form_factor(x, n, &p, Toward::Sky, (f0, f0), 0, how)
        } else {
            f0
        };
        // A Lambertian patch of luminance L has exitance π L: E = π L F.
        patch
            .luminance
            .map(|l| (std::f64::consts::PI * l as f64 * f) as f32)
    }

    /// `F_vis(x → p)` by adaptive subdivision (module docs, down to `how`); `f` is `p`'s
    /// unoccluded form factor, `total` the whole emitter's.
    #[allow(clippy::too_many_arguments, reason = "one recursion's state")]
    fn visible_form_factor(
        &self,
        x: Vec3,
        n: Vec3,
        p: &Polygon,
        toward: Toward,
        (f, total): (f64, f64),
        depth: u32,
        how: Subdivision,
    ) -> f64 {
        if f <= 0.0 {
            return 0.0;
        }
        let prim = match toward {
            Toward::Surface(prim) => prim,
            Toward::Sky => u32::MAX,
        };
        let mut points = [x; 5];
        points[1..1 + p.len as usize].copy_from_slice(p.verts());
        let proven = ConvexHull::of_points(&points[..1 + p.len as usize])
            .is_some_and(|h| !self.visibility.bvh.meets_hull(&h, [prim, u32::MAX]));
        if proven {
            return f;
        }
        let blocked = |y: Vec3| match toward {
            Toward::Surface(prim) => self.visibility.occluded(y, x, prim, u32::MAX),
            Toward::Sky => {
                let d = (y - x).normalize_or_zero();
                self.visibility.distant_occluded(x, d, u32::MAX)
            }
        };
        let nodes = PolygonNodes::new(p, &GaussLegendre::new(3));
        let (mut seen, mut all) = (0.0f64, 0.0f64);
        for (y, w) in nodes.iter() {
            all += w as f64;
            if !blocked(y) {
                seen += w as f64;
            }
        }
        let fraction = if all > 0.0 { seen / all } else { 0.0 };
        // Past the first splits, a piece whose rays agree is taken as they say: the
        // splitting follows the penumbra's edges, not the inside of an umbra. The rays
        // to its corners (a hair inside) take part: a shadow's straight edge across a
        // convex piece parts its corners, however near the side it passes.
        let c = p.centroid();
        let agree = (seen == 0.0 || seen == all)
            && p.verts()
                .iter()
                .all(|&v| blocked(v + (c - v) * 1e-3) == (seen == 0.0));
        if depth >= how.max_depth || f <= how.piece * total || (depth >= SURE_DEPTH && agree) {
            return f * fraction;
        }
        p.split()
            .iter()
            .map(|c| {
                let fc = unoccluded(x, n, c);
                self.visible_form_factor(x, n, c, toward, (fc, total), depth + 1, how)
            })
            .sum()
    }
}

/// What the pieces are of: an emitting surface (its primitive), or the sky (a polygon
/// beyond the scene, whose rays are traced out of it from the point).
#[derive(Clone, Copy)]
enum Toward {
    Surface(u32),
    Sky,
}

/// The exact unoccluded form factor from `x` (normal `n`) to `p`, in double precision.
fn unoccluded(x: Vec3, n: Vec3, p: &Polygon) -> f64 {
    form_factor_point_polygon_wide(x, n, p.verts(), p.normal)
}
