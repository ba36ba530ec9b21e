//! Smooth reconstruction of a side's radiosity for display: nodal averaging over the
//! element quadtree [Cohen & Wallace 1993, *Radiosity and Realistic Image Synthesis*
//! §9.2.1, "Gouraud shading" of element-vertex radiosities].
//!
//! The solution is piecewise constant (or piecewise linear, discontinuous between
//! elements): drawn as it is, every leaf shows as a block with hard edges. Here each leaf
//! gets a value at each of its corners, the average of the leaves meeting there — each
//! evaluated at the corner (its mean, or its linear function there), weighted by the
//! angle it covers, found by probing a hair from the corner into every sector between
//! the subdivision lines (four for quads, six for triangles: a T-junction's big leaf
//! counts for its two sectors) — and the radiosity inside the leaf interpolates its
//! corners (bilinearly on quads, linearly on triangles). Neighbours that share a corner
//! and agree give it one value, so the field is continuous there.
//!
//! **Sharp shadows stay sharp.** A leaf's corner averages only the neighbours whose value
//! there is within a factor [`SHARP_RATIO`] of its own: where refinement resolved a
//! jump (a shadow's hard edge, a contact line), each side of it keeps its own corner
//! values, and the discontinuity stays where the solver put it instead of being smeared
//! over the elements beside it.
//!
//! Averaging stays within one side of one input polygon: light never bleeds across an
//! edge between polygons (a wall's foot and the floor keep their own values).
//!
//! The reconstruction may move an element's mean slightly (a bright leaf among dark ones
//! is dimmed at its corners); the solution itself is untouched. It can be cut at any
//! depth (`depth`): elements at that depth are taken as leaves, for the coarser levels
//! of a texture pyramid.

use std::collections::HashMap;

use crate::element::Element;

/// Neighbours whose radiosity at a shared corner is more than this factor apart (in the
/// sum of their channels) do not average: the jump is kept.
pub const SHARP_RATIO: f32 = 3.0;

/// The leaf (of the cut) containing a point, and the affine map from its own parameters
/// to the side's: `root = origin + scale · local` (a triangle's central child has a
/// negative scale).
#[derive(Clone, Copy, Debug)]
struct Located {
    id: u32,
    u: f32,
    v: f32,
    origin: [f32; 2],
    scale: f32,
}

/// What a field reconstructs: the value of element `id` at its own parameters `(u, v)`,
/// or `None` where it has none (it then takes no part in its neighbours' corners).
pub(crate) trait ElementValues {
    /// The value of element `id` (`e`) at `(u, v)`.
    fn value(&self, e: &Element, id: u32, u: f32, v: f32) -> Option<[f32; 3]>;
}

/// The solution's radiosity ([`Element::radiosity_at`]).
pub(crate) struct Radiosity;

impl ElementValues for Radiosity {
    fn value(&self, e: &Element, _: u32, u: f32, v: f32) -> Option<[f32; 3]> {
        Some(e.radiosity_at(u, v))
    }
}

/// One value per element (constant over it), indexed by element.
impl ElementValues for &[[f32; 3]] {
    fn value(&self, _: &Element, id: u32, _: f32, _: f32) -> Option<[f32; 3]> {
        self.get(id as usize).copied()
    }
}

/// One side's smooth field, its quadtree cut at a depth (module docs): of the radiosity,
/// or of other values per element (`V`). Corner values are computed on first use and
/// kept, so sampling a whole texture costs about one descent per sample.
pub(crate) struct SmoothField<'a, V: ElementValues = Radiosity> {
    elements: &'a [Element],
    root: u32,
    depth: u32,
    triangle: bool,
    corners: HashMap<u32, [[f32; 3]; 4]>,
    values: V,
}

impl<'a> SmoothField<'a, Radiosity> {
    /// The radiosity field of the side whose root element is `root`, cut at `depth`
    /// levels below it.
    pub(crate) fn new(elements: &'a [Element], root: u32, depth: u32) -> SmoothField<'a> {
        SmoothField::of(elements, root, depth, Radiosity)
    }
}

impl<'a, V: ElementValues> SmoothField<'a, V> {
    /// The field of `values` over the side whose root element is `root`, cut at `depth`.
    pub(crate) fn of(
        elements: &'a [Element],
        root: u32,
        depth: u32,
        values: V,
    ) -> SmoothField<'a, V> {
        SmoothField {
            elements,
            root,
            depth,
            triangle: elements[root as usize].polygon.is_triangle(),
            corners: HashMap::new(),
            values,
        }
    }

    /// Whether `(s, t)` lies in the side's parameter domain.
    fn inside(&self, s: f32, t: f32) -> bool {
        s >= 0.0
            && t >= 0.0
            && if self.triangle {
                s + t <= 1.0
            } else {
                s <= 1.0 && t <= 1.0
            }
    }

    /// The leaf of the cut containing `(s, t)` (side parameters).
    fn locate(&self, s: f32, t: f32) -> Located {
        let mut at = Located {
            id: self.root,
            u: s,
            v: t,
            origin: [0.0; 2],
            scale: 1.0,
        };
        for _ in 0..self.depth {
            let e = &self.elements[at.id as usize];
            if e.is_leaf() {
                break;
            }
            let (k, u, v) = e.polygon.child_of(at.u, at.v);
            // Child k's parameter (0, 0) in its parent's, and its scale
            // ([`crate::geometry::Polygon::split`]).
            let (off, sign) = if self.triangle {
                [
                    ([0.0, 0.0], 1.0),
                    ([0.5, 0.0], 1.0),
                    ([0.0, 0.5], 1.0),
                    ([0.5, 0.5], -1.0),
                ][k]
            } else {
                [
                    ([0.0, 0.0], 1.0),
                    ([0.5, 0.0], 1.0),
                    ([0.5, 0.5], 1.0),
                    ([0.0, 0.5], 1.0),
                ][k]
            };
            at.origin = [
                at.origin[0] + at.scale * off[0],
                at.origin[1] + at.scale * off[1],
            ];
            at.scale *= 0.5 * sign;
            at.id = e.first_child + k as u32;
            at.u = u;
            at.v = v;
        }
        at
    }

    /// The local parameters of a leaf's corners: quads `(0,0), (1,0), (1,1), (0,1)`,
    /// triangles `(0,0), (1,0), (0,1)`.
    fn corner_params(&self) -> &'static [[f32; 2]] {
        if self.triangle {
            &[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]
        } else {
            &[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
        }
    }

    /// The value at its corners of the leaf `at` (module docs).
    fn corners_of(&mut self, at: &Located) -> [[f32; 3]; 4] {
        if let Some(c) = self.corners.get(&at.id) {
            return *c;
        }
        // Probe directions: the bisectors of the sectors between the subdivision lines
        // through a corner (quads: s, t = const; triangles: also s + t = const).
        const QUAD: [[f32; 2]; 4] = [[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]];
        const TRI: [[f32; 2]; 6] = [
            [1.0, 1.0],
            [-1.0, 2.0],
            [-2.0, 1.0],
            [-1.0, -1.0],
            [1.0, -2.0],
            [2.0, -1.0],
        ];
        let dirs: &[[f32; 2]] = if self.triangle { &TRI } else { &QUAD };
        let own = &self.elements[at.id as usize];
        let eps = at.scale.abs() / 64.0;
        let mut out = [[0.0f32; 3]; 4];
        for (k, c) in self.corner_params().iter().enumerate() {
            let mine = (self.values)
                .value(own, at.id, c[0], c[1])
                .unwrap_or([0.0; 3]);
            let p = [
                at.origin[0] + at.scale * c[0],
                at.origin[1] + at.scale * c[1],
            ];
            let (mut sum, mut n) = ([0.0f32; 3], 0u32);
            for d in dirs {
                let q = [p[0] + eps * d[0], p[1] + eps * d[1]];
                if !self.inside(q[0], q[1]) {
                    continue;
                }
                let other = self.locate(q[0], q[1]);
                // The corner in the neighbour's own parameters.
                let local = [
                    (p[0] - other.origin[0]) / other.scale,
                    (p[1] - other.origin[1]) / other.scale,
                ];
                let e = &self.elements[other.id as usize];
                let Some(theirs) = self.values.value(e, other.id, local[0], local[1]) else {
                    continue;
                };
                if other.id == at.id || agree(mine, theirs) {
                    for ch in 0..3 {
                        sum[ch] += theirs[ch];
                    }
                    n += 1;
                }
            }
            out[k] = if n == 0 {
                mine
            } else {
                sum.map(|x| (x / n as f32).max(0.0))
            };
        }
        self.corners.insert(at.id, out);
        out
    }

    /// The smooth field at side parameters `(s, t)`, per channel (the radiosity: lm/m²).
    pub(crate) fn at(&mut self, s: f32, t: f32) -> [f32; 3] {
        let at = self.locate(s, t);
        let c = self.corners_of(&at);
        let (u, v) = (at.u.clamp(0.0, 1.0), at.v.clamp(0.0, 1.0));
        let w: [f32; 4] = if self.triangle {
            [1.0 - u - v, u, v, 0.0]
        } else {
            [(1.0 - u) * (1.0 - v), u * (1.0 - v), u * v, (1.0 - u) * v]
        };
        let mut b = [0.0f32; 3];
        for (wk, ck) in w.iter().zip(&c) {
            for ch in 0..3 {
                b[ch] += wk * ck[ch];
            }
        }
        b
    }
}

/// Whether two radiosities at one corner are within [`SHARP_RATIO`] of each other (in
/// the sum of their channels); two blacks agree.
fn agree(a: [f32; 3], b: [f32; 3]) -> bool {
    let (x, y) = (
        a.iter().sum::<f32>().max(0.0),
        b.iter().sum::<f32>().max(0.0),
    );
    let (lo, hi) = (x.min(y), x.max(y));
    hi <= 0.0 || hi <= SHARP_RATIO * lo
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::element::ElementSet;
    use crate::geometry::Polygon;
    use glam::Vec3;

    fn unit_square() -> Polygon {
        Polygon::new(&[
            Vec3::ZERO,
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ])
    }

    /// A square split once, its four children 1, 2, 3, 4 (lm/m²) in the order of
    /// `child_of`: the centre is the mean of all four, each outer corner its own leaf's
    /// value, an edge midpoint the mean of the two leaves along it.
    #[test]
    fn corners_average_the_leaves_meeting_there() {
        let mut set = ElementSet::default();
        let root = set.push_root(unit_square(), 0, [0.0; 3]);
        let first = set.subdivide(root);
        for (k, v) in [1.0f32, 2.0, 3.0, 2.5].iter().enumerate() {
            set.elements[first as usize + k].b = [*v; 3];
        }
        let mut f = SmoothField::new(&set.elements, root.0, 8);
        let close = |a: [f32; 3], b: f32| (a[0] - b).abs() < 1e-5;
        assert!(close(f.at(0.5, 0.5), (1.0 + 2.0 + 3.0 + 2.5) / 4.0));
        assert!(close(f.at(0.0, 0.0), 1.0));
        assert!(close(f.at(1.0, 1.0), 3.0));
        assert!(close(f.at(0.5, 0.0), 1.5));
        assert!(close(f.at(0.0, 0.5), (1.0 + 2.5) / 2.0));
        // Continuous across the inner edge s = ½.
        for t in [0.1f32, 0.3, 0.7, 0.9] {
            let (a, b) = (f.at(0.5 - 1e-4, t), f.at(0.5 + 1e-4, t));
            assert!((a[0] - b[0]).abs() < 1e-2, "t {t}: {a:?} vs {b:?}");
        }
        // Cut at depth 0: the root alone, its own (zero) value everywhere.
        let mut coarse = SmoothField::new(&set.elements, root.0, 0);
        assert!(close(coarse.at(0.3, 0.6), 0.0));
    }

    /// A jump of more than `SHARP_RATIO` between two leaves stays a jump.
    #[test]
    fn a_sharp_jump_is_kept() {
        let mut set = ElementSet::default();
        let root = set.push_root(unit_square(), 0, [0.0; 3]);
        let first = set.subdivide(root);
        // Left half lit (100), right half in shadow (10).
        for (k, v) in [100.0f32, 10.0, 10.0, 100.0].iter().enumerate() {
            set.elements[first as usize + k].b = [*v; 3];
        }
        let mut f = SmoothField::new(&set.elements, root.0, 8);
        for t in [0.1f32, 0.5, 0.9] {
            assert!((f.at(0.5 - 1e-4, t)[0] - 100.0).abs() < 0.1);
            assert!((f.at(0.5 + 1e-4, t)[0] - 10.0).abs() < 0.1);
        }
    }

    /// A T-junction: a big leaf beside two small ones. The small leaves' shared corner on
    /// the big leaf's edge counts the big leaf for two sectors of four.
    #[test]
    fn a_t_junction_weighs_by_angle() {
        let mut set = ElementSet::default();
        let root = set.push_root(unit_square(), 0, [0.0; 3]);
        let first = set.subdivide(root);
        // Child 1 (s ≥ ½, t < ½) split again; the others stay leaves.
        for (k, v) in [4.0f32, 0.0, 4.0, 4.0].iter().enumerate() {
            set.elements[first as usize + k].b = [*v; 3];
        }
        let grand = set.subdivide(crate::element::ElementId(first + 1));
        for k in 0..4 {
            set.elements[grand as usize + k].b = [2.0; 3];
        }
        let mut f = SmoothField::new(&set.elements, root.0, 8);
        // (½, ¼): the big leaf 0 (4) on its left two sectors, grandchildren 0 and 3 (2).
        assert!((f.at(0.5 + 1e-6, 0.25)[0] - 3.0).abs() < 1e-3);
    }

    /// Triangles: the central child (negative scale) interpolates its own corners.
    #[test]
    fn triangles_interpolate_linearly() {
        let mut set = ElementSet::default();
        let tri = Polygon::new(&[Vec3::ZERO, Vec3::X, Vec3::Y]);
        let root = set.push_root(tri, 0, [0.0; 3]);
        let first = set.subdivide(root);
        for k in 0..4 {
            set.elements[first as usize + k].b = [2.0; 3];
        }
        let mut f = SmoothField::new(&set.elements, root.0, 8);
        for &(s, t) in &[(0.1f32, 0.1f32), (0.3, 0.3), (0.6, 0.2), (0.2, 0.7)] {
            assert!((f.at(s, t)[0] - 2.0).abs() < 1e-5, "({s}, {t})");
        }
        // The central triangle's corners are the edge midpoints.
        set.elements[first as usize + 3].b = [5.0; 3];
        let mut f = SmoothField::new(&set.elements, root.0, 8);
        // The midpoint of edge v0–v1, (½, 0): of its three sectors inside the side, child
        // 0 covers one, the central child one, child 1 one.
        let m = f.at(0.5, 1e-6)[0];
        assert!((m - 3.0).abs() < 1e-3, "{m}");
        // Continuous across the edge between the central child and child 0.
        let (a, b) = (
            f.at(0.25 - 1e-4, 0.25 - 1e-4)[0],
            f.at(0.25 + 1e-4, 0.25 + 1e-4)[0],
        );
        assert!((a - b).abs() < 0.05, "{a} vs {b}");
    }
}
