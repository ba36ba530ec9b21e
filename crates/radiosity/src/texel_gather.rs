//! The final gather at texels: the direct light computed at each texel, the indirect
//! light from the hierarchical solution.
//!
//! The elements hold the direct light as means (or linear functions) over areas the
//! oracle found good enough for the *power* they exchange, not for a picture: a leaf
//! across a shadow's edge holds one value for a light that is sharp inside it, and the
//! smooth reconstruction ([`crate::smooth`]) of means misses the fall-off near edges and
//! corners. With the gather, every texel's direct light is computed at the texel itself,
//! exactly ([`Solver::direct_illuminance`]: every emitter's visible form factor by
//! adaptive subdivision, every point and distant light and the sky with their shadows),
//! and the texel takes
//!
//! ```text
//! B(x) = M + ρ (E_d(x) + Ĩ(x))
//! ```
//!
//! with `M` the side's exitance, `ρ` its reflectance, `E_d(x)` the exact direct
//! illuminance at the texel and `Ĩ` the smooth reconstruction of the solution's reflected
//! (indirect) irradiance, which is smooth by nature: per leaf, what it received, `(B −
//! M)/ρ`, less the direct part its links carried ([`Solver::indirect_irradiance`]). The
//! solver's own estimate of the direct light — means over elements, visibility from a
//! few rays per link — is replaced by the exact one; its reflected light is kept ("final
//! gather" in the sense of [Lischinski, Tampieri & Greenberg 1992, *Discontinuity meshing
//! for accurate radiosity*, §5; Smits, Arvo & Greenberg 1994]: the hierarchical solution
//! for the indirect light, the direct light evaluated where the picture needs it).
//!
//! **Penumbra elements** get the texels to show their shadows: a side holding one
//! ([`Solver::penumbra_marks`]) is textured at `detail_texels_per_metre` all over. A
//! penumbra element receives direct light through a link that is not wholly visible: an
//! element link from an emitting element (or from a cluster holding one) whose
//! visibility is below 1 or uncertain, at the element or any ancestor; or a point or
//! distant light whose shadow rays to the element's corners and centre disagree. Sky
//! patches are not looked at (the sky's shadows are soft by nature), nor links into
//! clusters (they carry little light, or they would have been refined).

use glam::Vec3;
use rayon::prelude::*;

use crate::direct::Subdivision;
use crate::input::Source;
use crate::link::Node;
use crate::smooth::SmoothField;
use crate::solver::Solver;

/// How far above a texel's surface its direct light is gathered, m (so that the surface
/// does not shadow its own point).
const LIFT: f32 = 1e-3;

impl Solver {
    /// Per element: whether it (or an ancestor, or a descendant) is a penumbra element
    /// (module docs). Marks propagate down (an ancestor's link covers its children) and
    /// up (a texture coarser than the elements cuts the quadtree above them).
    pub(crate) fn penumbra_marks(&self) -> Vec<bool> {
        let el = &self.elements.elements;
        let mut mark = vec![false; el.len()];
        let emits = |side: u32| self.sides[side as usize].e.iter().any(|&m| m > 0.0);
        let cluster_emits: Vec<bool> = (0..self.clusters.clusters.len())
            .map(|c| {
                (self
                    .clusters
                    .sides_of(crate::cluster::ClusterId(c as u32))
                    .iter())
                .any(|&s| emits(s))
            })
            .collect();
        for l in &self.links {
            if l.dead || (l.visibility >= 1.0 && l.visibility_uncertainty <= 0.0) {
                continue;
            }
            let Node::Element(r) = l.receiver else {
                continue;
            };
            let lit = match l.source {
                Node::Element(s) => emits(el[s.0 as usize].side),
                Node::Cluster(c) => cluster_emits.get(c.0 as usize).copied().unwrap_or(false),
            };
            if lit && (l.visibility > 0.0 || l.visibility_uncertainty > 0.0) {
                mark[r.0 as usize] = true;
            }
        }
        if self.settings.shadows {
            let partial: Vec<u32> = self
                .light_links
                .par_iter()
                .filter(|ll| ll.k > 0.0 && self.light_partly_seen(ll.light, ll.receiver.0))
                .map(|ll| ll.receiver.0)
                .collect();
            for r in partial {
                mark[r as usize] = true;
            }
        }
        // Down: parents come before their children in the arena.
        for i in 0..el.len() {
            if mark[i] {
                for c in el[i].children() {
                    mark[c as usize] = true;
                }
            }
        }
        // Up.
        for i in (0..el.len()).rev() {
            if mark[i] {
                let p = el[i].parent;
                if p != crate::element::NONE {
                    mark[p as usize] = true;
                }
            }
        }
        mark
    }

    /// Whether the shadow rays from element `id`'s corners (a hair inside) and centre to
    /// light `light` disagree: the light's shadow edge crosses the element.
    fn light_partly_seen(&self, light: u32, id: u32) -> bool {
        let p = &self.elements.elements[id as usize].polygon;
        let c = p.centroid();
        let lift = p.normal * LIFT;
        let blocked = |x: Vec3| match &self.lights[light as usize] {
            Source::Point(l) => {
                (self.visibility).light_occluded(l.position, x + lift, u32::MAX, l.body())
            }
            Source::Distant(d) if d.sky.is_none() => {
                (self.visibility).distant_occluded(x + lift, -d.direction, u32::MAX)
            }
            Source::Distant(_) => false,
        };
        let first = blocked(c);
        p.verts()
            .iter()
            .any(|&v| blocked(v + (c - v) * 1e-2) != first)
    }

    /// Per element, the direct irradiance the solution gathered at that level (lm/m²
    /// per channel, before ρ): the emitted part of what its links carry — an element
    /// link's `K · M_s` from an emitting source element, a cluster link's oriented
    /// transfer of its sources' emission ([`Solver::cluster_transfer_packed`] over the
    /// surfaces radiating their `M`), deposits into clusters on their surfaces — and its
    /// point and distant lights' `k Φ`. In parallel over fixed chunks of links, added in
    /// chunk order (deterministic).
    fn direct_irradiance_of_links(&self) -> Vec<[f32; 3]> {
        const CHUNK: usize = 1 << 16;
        let n = self.elements.len();
        let el = &self.elements.elements;
        let mut emission = crate::surfaces::Surfaces::default();
        for &s in &self.clusters.side_order {
            let id = self.side_info[s as usize].root;
            let mut x = crate::surfaces::Surface::of(id, self.elements.get(id), &self.hidden);
            x.b = self.sides[s as usize].e;
            emission.push(x);
        }
        let emits = |side: u32| self.sides[side as usize].e;
        let cluster_emits: Vec<bool> = (0..self.clusters.clusters.len())
            .map(|c| {
                (self
                    .clusters
                    .sides_of(crate::cluster::ClusterId(c as u32))
                    .iter())
                .any(|&s| emits(s).iter().any(|&m| m > 0.0))
            })
            .collect();
        let parts: Vec<Vec<[f32; 3]>> = self
            .links
            .par_chunks(CHUNK)
            .map(|chunk| {
                let mut h = vec![[0.0f32; 3]; n];
                for l in chunk.iter().filter(|l| !l.dead) {
                    match (l.receiver, l.source) {
                        (Node::Element(r), Node::Element(s)) => {
                            let m = emits(el[s.0 as usize].side);
                            for c in 0..3 {
                                h[r.0 as usize][c] += l.k * m[c];
                            }
                        }
                        (_, Node::Element(s)) => {
                            let m = emits(el[s.0 as usize].side);
                            if m.iter().any(|&x| x > 0.0) {
                                // A unit radiosity at the source element, times its M.
                                self.cluster_transfer_packed(l, &emission, true, |_, id, d| {
                                    for c in 0..3 {
                                        h[id as usize][c] += d[c] * m[c];
                                    }
                                });
                            }
                        }
                        (_, Node::Cluster(c)) => {
                            if cluster_emits.get(c.0 as usize).copied().unwrap_or(false) {
                                self.cluster_transfer_packed(l, &emission, true, |_, id, d| {
                                    for c in 0..3 {
                                        h[id as usize][c] += d[c];
                                    }
                                });
                            }
                        }
                    }
                }
                h
            })
            .collect();
        let mut h = vec![[0.0f32; 3]; n];
        for p in &parts {
            for (a, b) in h.iter_mut().zip(p) {
                for c in 0..3 {
                    a[c] += b[c];
                }
            }
        }
        for l in &self.light_links {
            let flux = self.lights[l.light as usize].flux();
            for c in 0..3 {
                h[l.receiver.0 as usize][c] += l.k * flux[c];
            }
        }
        h
    }

    /// Per element, the reflected (indirect) irradiance of the solution, lm/m² per
    /// channel: at a leaf, what it received, `(B − M)/ρ`, less its direct part (its own
    /// and its ancestors' [`Solver::direct_irradiance_of_links`]), at least 0; above, the
    /// area-weighted mean of the children.
    pub(crate) fn indirect_irradiance(&self) -> Vec<[f32; 3]> {
        let el = &self.elements.elements;
        let mut down = self.direct_irradiance_of_links();
        // Parents come before their children in the arena: push the direct part down.
        for i in 0..el.len() {
            if !el[i].is_leaf() {
                let d = down[i];
                for c in el[i].children() {
                    for k in 0..3 {
                        down[c as usize][k] += d[k];
                    }
                }
            }
        }
        let mut out = vec![[0.0f32; 3]; el.len()];
        for i in (0..el.len()).rev() {
            let e = &el[i];
            if e.is_leaf() {
                let side = &self.sides[e.side as usize];
                out[i] = [0, 1, 2].map(|c| {
                    if side.rho[c] > 0.0 {
                        ((e.b[c] - side.e[c]) / side.rho[c] - down[i][c]).max(0.0)
                    } else {
                        0.0
                    }
                });
            } else {
                let inv = 1.0 / e.polygon.area.max(f32::MIN_POSITIVE);
                let mut m = [0.0f32; 3];
                for c in e.children() {
                    let w = el[c as usize].polygon.area * inv;
                    for k in 0..3 {
                        m[k] += w * out[c as usize][k];
                    }
                }
                out[i] = m;
            }
        }
        out
    }

    /// The gathered radiosity at a side's texture samples (module docs): at every sample
    /// `(s, t)` of the side (its parameters), `M + ρ (E_d + Ĩ)`, `E_d` gathered at the
    /// sample (in parallel), `Ĩ` the smooth reconstruction over the side's quadtree cut
    /// at `depth` below `root` of the elements' `indirect` irradiance — or, with
    /// `indirect` `None` ([`crate::TexelGather::Full`]), the reflected irradiance gathered
    /// at the sample too ([`Solver::reflected_illuminance`]).
    pub(crate) fn gathered_radiosity(
        &self,
        side: usize,
        (root, depth): (u32, u32),
        samples: &[(f32, f32)],
        indirect: Option<&[[f32; 3]]>,
    ) -> Vec<[f32; 3]> {
        let (rho, m) = (self.sides[side].rho, self.sides[side].e);
        let poly = self.sides[side].polygon;
        let lift = poly.normal * LIFT;
        let gathered: Vec<[f32; 3]> = if rho.iter().any(|&r| r > 0.0) {
            samples
                .par_iter()
                .with_min_len(16)
                .map(|&(s, t)| {
                    let x = poly.point(s, t) + lift;
                    let d = self.direct_illuminance_with(x, poly.normal, Subdivision::TEXELS);
                    if indirect.is_some() {
                        return d;
                    }
                    let r = self.reflected_illuminance(x, poly.normal);
                    [0, 1, 2].map(|c| d[c] + r[c])
                })
                .collect()
        } else {
            vec![[0.0; 3]; samples.len()]
        };
        let mut smooth = indirect.map(|i| SmoothField::of(&self.elements.elements, root, depth, i));
        samples
            .iter()
            .zip(&gathered)
            .map(|(&(s, t), e)| {
                let i = smooth.as_mut().map_or([0.0; 3], |f| f.at(s, t));
                [0, 1, 2].map(|c| m[c] + rho[c] * (e[c] + i[c]))
            })
            .collect()
    }
}
