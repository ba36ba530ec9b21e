//! Illuminance queries: lux at arbitrary points with normals, gathered from the element
//! hierarchy with shadow rays (DESIGN §5, `provis illuminance`).

use glam::Vec3;
use rayon::prelude::*;

use crate::direct::Subdivision;
use crate::element::Element;
use crate::form_factor::form_factor_point_polygon;
use crate::quadrature::{GaussLegendre, PolygonNodes};
use crate::solver::Solver;

/// An element is used as a whole when its size over its distance to the query point is
/// below this; otherwise its children are visited.
const OPENING: f32 = 0.5;

impl Solver {
    /// Illuminance (lux = lm/m², per channel) at `x` on a surface with unit normal `n`,
    /// direct and indirect apart (a final gather):
    ///
    /// - the self-emitted light of every emitting surface, exactly: `M F_vis(x → P)` with
    ///   the visible part of its polygon resolved by adaptive subdivision
    ///   ([`crate::direct`]);
    /// - the light of point, spot, measured and distant lights, with one shadow ray each
    ///   (their shadows are sharp);
    /// - the reflected light, `Σ (B_e − M_e) F(x → e) V(x, e)` over elements chosen
    ///   top-down from every side's quadtree (an element is opened while it looks large
    ///   from `x`; leaves are always accepted), with `F` the exact point-to-polygon form
    ///   factor and `V` the visible fraction of 2×2 shadow rays.
    pub fn illuminance(&self, x: Vec3, n: Vec3) -> [f32; 3] {
        let d = self.direct_illuminance(x, n);
        let r = self.reflected_illuminance(x, n);
        [0, 1, 2].map(|c| d[c] + r[c])
    }

    /// The direct part of [`Solver::illuminance`]: the self-emitted light of every
    /// emitting surface (exact, [`crate::direct`]), and the light of point, spot,
    /// measured and distant lights and the sky, with their shadows.
    pub fn direct_illuminance(&self, x: Vec3, n: Vec3) -> [f32; 3] {
        self.direct_illuminance_with(x, n, Subdivision::POINTS)
    }

    /// [`Solver::direct_illuminance`] with emitters split for visibility down to `how`.
    pub fn direct_illuminance_with(&self, x: Vec3, n: Vec3, how: Subdivision) -> [f32; 3] {
        let mut e = [0.0f32; 3];
        for side in (0..self.sides.len()).filter(|&s| !self.is_removed(s)) {
            if self.sides[side].e.iter().any(|&m| m > 0.0) {
                let d = self.direct_from_emitter(x, n, side, how);
                for c in 0..3 {
                    e[c] += d[c];
                }
            }
        }
        for l in &self.lights {
            let l = match l {
                crate::input::Source::Point(l) => l,
                crate::input::Source::Distant(d) if d.sky.is_some() => {
                    let s = d
                        .sky
                        .as_ref()
                        .map_or([0.0; 3], |p| self.direct_from_sky(x, n, p, how));
                    for c in 0..3 {
                        e[c] += s[c];
                    }
                    continue;
                }
                crate::input::Source::Distant(d) => {
                    // E = E⊥ cos θ where the light is seen (DESIGN §4).
                    let cos = (-n.dot(d.direction)).max(0.0);
                    let seen = cos > 0.0
                        && !(self.settings.shadows
                            && (self.visibility).distant_occluded(x, -d.direction, u32::MAX));
                    if seen {
                        for c in 0..3 {
                            e[c] += cos * d.illuminance[c];
                        }
                    }
                    continue;
                }
            };
            let d = x - l.position;
            let d2 = d.length_squared();
            if d2 <= 0.0 {
                continue;
            }
            let w = d / d2.sqrt();
            let cos = (-n.dot(w)).max(0.0);
            if cos <= 0.0 {
                continue;
            }
            if self.settings.shadows
                && (self.visibility).light_occluded(l.position, x, u32::MAX, l.body())
            {
                continue;
            }
            let k = l.intensity_per_lumen(w) * cos / d2;
            for c in 0..3 {
                e[c] += k * l.flux[c];
            }
        }
        e
    }

    /// The reflected part of [`Solver::illuminance`]: `Σ (B_e − M_e) F(x → e) V(x, e)`
    /// over elements chosen top-down from every side's quadtree.
    pub fn reflected_illuminance(&self, x: Vec3, n: Vec3) -> [f32; 3] {
        let mut e = [0.0f32; 3];
        let rule = GaussLegendre::new(2);
        let mut stack: Vec<u32> = Vec::with_capacity(64);
        for side in (0..self.sides.len()).filter(|&s| !self.is_removed(s)) {
            let emitted = self.sides[side].e;
            let root = self.side_info[side].root.0;
            stack.clear();
            stack.push(root);
            while let Some(id) = stack.pop() {
                let el: &Element = &self.elements.elements[id as usize];
                let p = &el.polygon;
                if p.normal.dot(x - p.vertices[0]) <= 0.0 {
                    continue; // x behind this (one-sided) element
                }
                let reflected = [0, 1, 2].map(|c| el.b[c] - emitted[c]);
                if reflected.iter().all(|&b| b <= 0.0) && el.is_leaf() {
                    continue;
                }
                let size = p.aabb().diagonal();
                let dist = (p.centroid() - x).length();
                if !el.is_leaf() && size > OPENING * dist {
                    stack.extend(el.children());
                    continue;
                }
                let f = form_factor_point_polygon(x, n, p.verts(), p.normal);
                if f <= 0.0 {
                    continue;
                }
                let v = if self.settings.shadows {
                    let prim = self.sides[el.side as usize].input;
                    let nodes = PolygonNodes::new(p, &rule);
                    let visible = nodes
                        .iter()
                        .filter(|(y, _)| !self.visibility.occluded(*y, x, prim, u32::MAX))
                        .count();
                    visible as f32 / nodes.len as f32
                } else {
                    1.0
                };
                for c in 0..3 {
                    e[c] += reflected[c] * f * v;
                }
            }
        }
        e
    }

    /// [`Solver::illuminance`] for many points (in parallel; results in input order).
    pub fn illuminance_many(&self, points: &[(Vec3, Vec3)]) -> Vec<[f32; 3]> {
        points
            .par_iter()
            .map(|&(x, n)| self.illuminance(x, n))
            .collect()
    }
}
