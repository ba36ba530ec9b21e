//! Point-light links: the irradiance an element receives from a point light, by
//! cubature with one shadow ray per node.

use glam::Vec3;

use crate::element::ElementId;
use crate::geometry::Polygon;
use crate::input::{DistantLight, Source};
use crate::link::LightLink;
use crate::params::Basis;
use crate::quadrature::PolygonNodes;
use crate::solver::Solver;

impl Solver {
    /// Evaluates point-light links (parallel, deterministic); drops empty ones.
    pub(crate) fn evaluate_light_links(&mut self, mut new: Vec<LightLink>) -> Vec<LightLink> {
        use rayon::prelude::*;
        let est: Vec<(f32, f32, u32, [f32; 2])> = new
            .par_iter()
            .with_min_len(8)
            .map(|l| self.light_irradiance(l.light, l.receiver))
            .collect();
        for (l, &(k, err, rays, k_lin)) in new.iter_mut().zip(&est) {
            l.k = k;
            l.k_lin = k_lin;
            l.error = err;
            self.rays += rays as u64;
        }
        new.retain(|l| l.k > 0.0 || l.error > 0.0);
        new
    }

    /// Mean irradiance per lumen over an element from a point light, by Gauss–Legendre
    /// cubature with one shadow ray per node: `E(x) = I(ω) cosθ V / d²` (inverse-square
    /// cosine law), and the spread of `E(x)` over the nodes. For a distant light, per lux
    /// of its illuminance E⊥: `E(x) = cosθ V` (DESIGN §4).
    ///
    /// Returns the mean, its error, the rays cast and (linear basis) the projections of
    /// `E(x)` on `φ₁, φ₂`.
    pub(crate) fn light_irradiance(&self, light: u32, r: ElementId) -> (f32, f32, u32, [f32; 2]) {
        let e = self.elements.get(r);
        let prim = self.sides[e.side as usize].input;
        let n = e.polygon.normal;
        let l = match &self.lights[light as usize] {
            Source::Point(l) => l,
            Source::Distant(d) => return self.distant_irradiance(d, r),
        };
        let unoccluded = |x: Vec3| {
            let d = x - l.position;
            let d2 = d.length_squared();
            if d2 <= 0.0 {
                return 0.0;
            }
            let dir = d / d2.sqrt();
            let cos = (-n.dot(dir)).max(0.0);
            l.intensity_per_lumen(dir) * cos / d2
        };
        let nodes = PolygonNodes::new(&e.polygon, &self.rules.receiver);
        let (mut sum, mut sum_unocc, mut lo, mut hi, mut rays) =
            (0.0f64, 0.0f64, f32::INFINITY, 0.0f32, 0u32);
        let mut any_visible = false;
        let linear = self.settings.basis == Basis::Linear;
        let m = crate::basis::mean_offsets(&e.polygon);
        let mut lin = [0.0f64; 2];
        for (q, (x, w)) in nodes.iter().enumerate() {
            let mut irr = unoccluded(x);
            sum_unocc += (w * irr) as f64;
            if irr > 0.0 && self.settings.shadows {
                rays += 1;
                if self
                    .visibility
                    .light_occluded(l.position, x, prim, l.body())
                {
                    irr = 0.0;
                } else {
                    any_visible = true;
                }
            }
            sum += (w * irr) as f64;
            if linear {
                project_linear(&mut lin, &e.polygon, m, nodes.st[q], w * irr);
            }
            lo = lo.min(irr);
            hi = hi.max(irr);
        }
        let k = (sum / e.polygon.area as f64) as f32;
        let k_lin = lin.map(|v| (v / e.polygon.area as f64) as f32);
        // Peaks the nodes may miss: the foot of the perpendicular from the light and the
        // hit of the spot's (or a measured luminaire's) axis on the plane (inside the
        // element), and the vertices.
        let p0 = e.polygon.vertices[0];
        let bounds = e.polygon.aabb();
        let inside = |x: Vec3| {
            let t = 1e-4 * bounds.diagonal();
            x.cmpge(bounds.min - Vec3::splat(t)).all() && x.cmple(bounds.max + Vec3::splat(t)).all()
        };
        let foot = l.position - n * n.dot(l.position - p0);
        let mut probe = |x: Vec3| hi = hi.max(unoccluded(x));
        if inside(foot) {
            probe(foot);
        }
        if let Some(axis) = l.axis() {
            let denom = n.dot(axis);
            if denom < 0.0 {
                let hit = l.position + axis * (n.dot(p0 - l.position) / denom);
                if inside(hit) {
                    probe(hit);
                }
            }
        }
        for &v in e.polygon.verts() {
            probe(v);
        }
        let mut err = (hi - k).max(k - lo).max(0.0);
        if rays > 0 && !any_visible {
            err += (sum_unocc / e.polygon.area as f64) as f32 / rays as f32;
        }
        (k, err, rays, k_lin)
    }

    /// [`Solver::light_irradiance`] for a distant light: `cos θ` is the same over the
    /// element, so the mean is `cos θ` times the fraction of the cubature nodes that see
    /// the light (one ray each, towards it), and the error the spread of that visibility.
    fn distant_irradiance(&self, d: &DistantLight, r: ElementId) -> (f32, f32, u32, [f32; 2]) {
        let e = self.elements.get(r);
        let prim = self.sides[e.side as usize].input;
        let cos = (-e.polygon.normal.dot(d.direction)).max(0.0);
        if cos <= 0.0 {
            return (0.0, 0.0, 0, [0.0; 2]);
        }
        let nodes = PolygonNodes::new(&e.polygon, &self.rules.receiver);
        let linear = self.settings.basis == Basis::Linear;
        let m = crate::basis::mean_offsets(&e.polygon);
        let (mut sum, mut lin, mut rays, mut seen, mut hidden) =
            (0.0f64, [0.0f64; 2], 0u32, 0u32, 0u32);
        for (q, (x, w)) in nodes.iter().enumerate() {
            let visible = !self.settings.shadows || {
                rays += 1;
                !self.visibility.distant_occluded(x, -d.direction, prim)
            };
            if !visible {
                hidden += 1;
                continue;
            }
            seen += 1;
            sum += (w * cos) as f64;
            if linear {
                project_linear(&mut lin, &e.polygon, m, nodes.st[q], w * cos);
            }
        }
        let area = e.polygon.area as f64;
        let k = (sum / area) as f32;
        // Partly shadowed: E(x) is somewhere between 0 and cos θ over it, as far as k from
        // either. Wholly hidden: a node's worth, as for a point light, so that a gap
        // between the nodes is still looked for.
        // Seen from every node: exact when nothing can enter the swept prism towards the
        // light, else a node's worth again (a shadow may pass between the nodes).
        let err = if seen > 0 && hidden > 0 {
            k.max(cos - k)
        } else if seen == 0
            || (self.settings.shadows
                && (self.visibility).distant_may_shadow(&e.polygon, -d.direction, prim))
        {
            cos / rays.max(1) as f32
        } else {
            0.0
        };
        (k, err, rays, lin.map(|v| (v / area) as f32))
    }
}

/// Adds a weighted node value `wv` (at the node's parameters `st`) projected on the
/// element's linear functions `φ̃₁, φ̃₂` (means `m`, [`crate::basis::element_basis`]) to
/// `lin`: `(1/A) ∫ E φ̃ᵢ dA`. On the reference `φᵢ` a tapered quad's projection carried
/// `⟨E⟩⟨φᵢ⟩` of power beside the mean `k = (1/A) ∫ E dA` (issue 25).
fn project_linear(lin: &mut [f64; 2], poly: &Polygon, m: [f32; 2], st: [f32; 2], wv: f32) {
    let phi = crate::basis::element_basis(poly.is_triangle(), m, st[0], st[1]);
    lin[0] += (wv * phi[1]) as f64;
    lin[1] += (wv * phi[2]) as f64;
}
