//! Gauss–Legendre rules and product cubature over polygons.
//!
//! Nodes are interior (never on an edge or a vertex), which keeps the point-to-polygon
//! kernel bounded where elements touch (pitfall 1 of the implementation notes).

use glam::Vec3;

use crate::geometry::Polygon;

/// Largest 1-D order supported.
pub const MAX_ORDER: usize = 12;
/// Largest node count of a product rule over a polygon.
pub const MAX_NODES: usize = MAX_ORDER * MAX_ORDER;

/// A Gauss–Legendre rule on [0, 1] (weights sum to 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaussLegendre {
    /// Number of nodes.
    pub order: usize,
    /// Nodes in (0, 1).
    pub x: [f64; MAX_ORDER],
    /// Weights.
    pub w: [f64; MAX_ORDER],
}

impl GaussLegendre {
    /// The `order`-point rule (clamped to 1..=[`MAX_ORDER`]), nodes found by Newton's method
    /// on the Legendre polynomial `P_n` (three-term recurrence).
    pub fn new(order: usize) -> GaussLegendre {
        let n = order.clamp(1, MAX_ORDER);
        let mut x = [0.0; MAX_ORDER];
        let mut w = [0.0; MAX_ORDER];
        for i in 0..n {
            // Chebyshev-like initial guess of the i-th root on [-1, 1].
            let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0f64, z);
                for k in 2..=n {
                    let p2 = ((2 * k - 1) as f64 * z * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                let pn = if n == 1 { z } else { p1 };
                let pnm1 = if n == 1 { 1.0 } else { p0 };
                dp = n as f64 * (z * pn - pnm1) / (z * z - 1.0);
                let dz = pn / dp;
                z -= dz;
                if dz.abs() < 1e-15 {
                    break;
                }
            }
            x[i] = 0.5 * (1.0 - z);
            w[i] = 1.0 / ((1.0 - z * z) * dp * dp);
        }
        GaussLegendre { order: n, x, w }
    }
}

/// Cubature nodes over one polygon: points and area weights (weights sum to its area).
/// Allocation-free (fixed arrays).
#[derive(Clone, Debug)]
pub struct PolygonNodes {
    /// Number of nodes.
    pub len: usize,
    /// World points.
    pub p: [Vec3; MAX_NODES],
    /// Area weights (m²).
    pub w: [f32; MAX_NODES],
    /// Parameters `(s, t)` of each node ([`Polygon::point`]).
    pub st: [[f32; 2]; MAX_NODES],
}

impl Default for PolygonNodes {
    fn default() -> PolygonNodes {
        PolygonNodes {
            len: 0,
            p: [Vec3::ZERO; MAX_NODES],
            w: [0.0; MAX_NODES],
            st: [[0.0; 2]; MAX_NODES],
        }
    }
}

impl PolygonNodes {
    /// Product Gauss–Legendre nodes over `poly`: bilinear map for quads, the collapsed
    /// (Duffy) map `(b₁, b₂) = (s(1−t), st)` with Jacobian `2A·s` for triangles.
    pub fn new(poly: &Polygon, rule: &GaussLegendre) -> PolygonNodes {
        let mut out = PolygonNodes::default();
        out.fill(poly, rule);
        out
    }

    /// [`PolygonNodes::new`] in place: only the first `len` entries are written (the
    /// arrays hold up to [`MAX_NODES`]; form factors reuse one set per thread instead of
    /// zeroing and copying 3.5 kB a node set for every element pair).
    pub fn fill(&mut self, poly: &Polygon, rule: &GaussLegendre) {
        let out = self;
        out.len = 0;
        let n = rule.order;
        let mut sum = 0.0f64;
        for i in 0..n {
            for j in 0..n {
                let (s, t) = (rule.x[i], rule.x[j]);
                let ww = rule.w[i] * rule.w[j];
                let (p, jac, st) = if poly.is_triangle() {
                    let (b1, b2) = (s * (1.0 - t), s * t);
                    (
                        poly.point(b1 as f32, b2 as f32),
                        2.0 * poly.area as f64 * s,
                        [b1 as f32, b2 as f32],
                    )
                } else {
                    (
                        poly.point(s as f32, t as f32),
                        poly.jacobian(s as f32, t as f32) as f64,
                        [s as f32, t as f32],
                    )
                };
                out.p[out.len] = p;
                out.st[out.len] = st;
                out.w[out.len] = (ww * jac) as f32;
                sum += ww * jac;
                out.len += 1;
            }
        }
        // Renormalise so the weights sum to the exact area (bilinear Jacobians of a planar
        // quad are integrated exactly from order 2; this only removes round-off).
        if sum > 0.0 {
            let k = poly.area as f64 / sum;
            for w in &mut out.w[..out.len] {
                *w = (*w as f64 * k) as f32;
            }
        }
    }

    /// Iterates `(point, weight)`.
    pub fn iter(&self) -> impl Iterator<Item = (Vec3, f32)> + '_ {
        self.p[..self.len]
            .iter()
            .copied()
            .zip(self.w[..self.len].iter().copied())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_integrates_polynomials_exactly() {
        for n in 1..=MAX_ORDER {
            let r = GaussLegendre::new(n);
            for deg in 0..(2 * n) {
                let s: f64 = (0..n).map(|i| r.w[i] * r.x[i].powi(deg as i32)).sum();
                assert!(
                    (s - 1.0 / (deg as f64 + 1.0)).abs() < 1e-12,
                    "n={n} deg={deg}"
                );
            }
        }
    }

    #[test]
    fn triangle_nodes_sum_to_area_and_centroid() {
        let t = Polygon::new(&[
            Vec3::ZERO,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ]);
        let nodes = PolygonNodes::new(&t, &GaussLegendre::new(3));
        let a: f32 = nodes.iter().map(|(_, w)| w).sum();
        let c: Vec3 = nodes.iter().map(|(p, w)| p * w).sum::<Vec3>() / a;
        assert!((a - 1.0).abs() < 1e-6);
        assert!((c - t.centroid()).length() < 1e-6);
    }
}
