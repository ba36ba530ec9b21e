//! Audits of the link set after updates (tests and debugging): stale links, and pairs of
//! surface points covered twice or not at all.

use rayon::prelude::*;
use serde::Serialize;

use crate::element::ElementId;
use crate::geometry::Polygon;
use crate::link::Node;
use crate::solver::Solver;

/// The result of [`Solver::audit_links`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct LinkAudit {
    /// Links and point-light links evaluated again.
    pub checked: usize,
    /// Those whose stored coefficient differs from the fresh one beyond round-off.
    pub stale: usize,
    /// The largest difference found (form factor or visibility, absolute).
    pub worst: f32,
}

impl Solver {
    /// Evaluates every link and point-light link again with the current geometry and
    /// counts those whose stored form factor (element links), visibility (cluster links)
    /// or irradiance per lumen (light links) differs from the fresh value: after
    /// [`Solver::update`] there must be none, or a change of visibility was missed. As
    /// expensive as the initial linking: a diagnostic and a test oracle.
    pub fn audit_links(&self) -> LinkAudit {
        let close = |a: f32, b: f32| (a - b).abs() <= 1e-6 + 1e-4 * a.abs().max(b.abs());
        let diffs: Vec<Option<f32>> = self
            .links
            .par_iter()
            .filter(|l| !l.dead)
            .map(|l| {
                let (fresh, ..) = self.reevaluate(*l);
                let (a, b) = if l.is_element_link() {
                    (l.k, fresh.k)
                } else {
                    (l.visibility, fresh.visibility)
                };
                (!close(a, b)).then_some((a - b).abs())
            })
            .chain(self.light_links.par_iter().map(|l| {
                let (k, ..) = self.light_irradiance(l.light, l.receiver);
                (!close(l.k, k)).then_some((l.k - k).abs())
            }))
            .collect();
        LinkAudit {
            checked: diffs.len(),
            stale: diffs.iter().flatten().count(),
            worst: diffs.iter().flatten().copied().fold(0.0, f32::max),
        }
    }
}

/// What [`Solver::audit_pairs`] found.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PairAudit {
    /// Ordered pairs of leaf elements examined.
    pub pairs: usize,
    /// Pairs reached by more than one link (light counted twice).
    pub doubled: usize,
    /// Pairs of leaves each clearly in front of the other, on different polygons and
    /// not hidden, that no link reaches (light lost).
    pub missing: usize,
}

impl Solver {
    /// Checks that the links partition the interactions: every ordered pair of leaf
    /// elements (receiver point, source point) is reached by at most one link — its
    /// receiver end containing the receiving leaf (the element or an ancestor, or a
    /// cluster holding its side), its source end the source leaf — and by exactly one
    /// when the two leaves face each other. After [`Solver::update`] removed, kept and
    /// re-linked links, a violation means light counted twice or lost. O(leaves² ×
    /// depth²): a test oracle for small scenes.
    #[doc(hidden)]
    pub fn audit_pairs(&self) -> PairAudit {
        // Per pair of ends, how many links join them (twice is already light doubled).
        let mut linked = std::collections::HashMap::<crate::link::Ends, usize>::new();
        for l in self.links.iter().filter(|l| !l.dead) {
            *linked.entry(l.ends()).or_default() += 1;
        }
        let parents = self.cluster_parents();
        let els = &self.elements.elements;
        // Per leaf: the codes of every node containing it.
        let leaves: Vec<u32> = (0..els.len() as u32)
            .filter(|&e| els[e as usize].is_leaf() && !self.is_hidden(els[e as usize].side))
            .collect();
        let containing: Vec<Vec<u32>> = leaves
            .iter()
            .map(|&e| {
                let mut out = Vec::new();
                let mut x = Some(Node::Element(ElementId(e)));
                while let Some(n) = x {
                    out.push(n.code());
                    x = self.parent(n, &parents);
                }
                out
            })
            .collect();
        let facing = |a: &Polygon, b: &Polygon| {
            let size = a.area.sqrt().max(b.area.sqrt());
            a.normal.dot(b.centroid() - a.centroid()) > 0.05 * size
                && b.normal.dot(a.centroid() - b.centroid()) > 0.05 * size
        };
        let (doubled, missing): (usize, usize) = (0..leaves.len())
            .into_par_iter()
            .map(|i| {
                let (mut doubled, mut missing) = (0, 0);
                let er = &els[leaves[i] as usize];
                for (j, &s) in leaves.iter().enumerate() {
                    let es = &els[s as usize];
                    if self.sides[er.side as usize].input == self.sides[es.side as usize].input {
                        continue;
                    }
                    let mut n = 0;
                    for &a in &containing[i] {
                        for &b in &containing[j] {
                            n += linked.get(&(((a as u64) << 32) | b as u64)).unwrap_or(&0);
                        }
                    }
                    doubled += (n > 1) as usize;
                    missing += (n == 0 && facing(&er.polygon, &es.polygon)) as usize;
                }
                (doubled, missing)
            })
            .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
        PairAudit {
            pairs: leaves.len() * leaves.len(),
            doubled,
            missing,
        }
    }
}
