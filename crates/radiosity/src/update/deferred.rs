//! Re-evaluation of links whose shaft a moved box meets: at once for links from emitters
//! (the update), at the start of the next iteration for the others (step 4).

use rayon::prelude::*;

use crate::bvh::Bvh;
use crate::cluster::ClusterId;
use crate::geometry::Aabb;
use crate::link::{slots, unpack, Link, Node, DEAD_ENDS};
use crate::moved_boxes::MovedBoxes;
use crate::shaft::ExtentSieve;
use crate::solver::Solver;

impl Solver {
    /// Step 4 of the module docs for the links an update deferred: every link from a
    /// source that emits nothing whose shaft meets a box moved since it was last
    /// examined gets its form factor and visibility evaluated again. Called at the
    /// start of [`Solver::iterate`]; returns the links re-evaluated.
    pub(crate) fn reevaluate_deferred(&mut self) -> usize {
        if self.changes.deferred_moves.is_empty() {
            return 0;
        }
        let moves = std::mem::take(&mut self.changes.deferred_moves);
        let mut sides: Vec<u32> = moves.iter().flat_map(|m| m.sides.iter().copied()).collect();
        sides.sort_unstable();
        sides.dedup();
        // The links inside a rigidly moved object are examined against the static
        // polygons near it after a single update; after several (their near polygons
        // in different frames), against the moved boxes like the others.
        let rigid = match moves.as_slice() {
            [one] => one.rigid.clone(),
            _ => None,
        };
        let mut merged = MovedBoxes::new(
            moves.iter().flat_map(|m| m.boxes.iter().copied()).collect(),
            moves
                .iter()
                .flat_map(|m| m.polygons.iter().cloned())
                .collect(),
            sides,
        );
        merged.rigid = rigid;
        let changed_flags = merged.changed_flags(self.sides.len());
        self.refresh_ends();
        let emits = self.emitting_nodes();
        let boxes = self.node_boxes();
        let sieve = merged.sieve_bits(&boxes);
        // Per node: every side of it moved rigidly.
        let rigid_node: Vec<bool> = match &merged.rigid {
            Some(rigid) => {
                let count = self.count_sides(&rigid.moved);
                self.elements
                    .elements
                    .iter()
                    .map(|e| rigid.moved[e.side as usize])
                    .chain(count.iter().enumerate().map(|(c, &k)| {
                        k > 0 && k as usize == self.clusters.sides_of(ClusterId(c as u32)).len()
                    }))
                    .collect()
            }
            None => Vec::new(),
        };
        let near = Bvh::build_median(merged.rigid.as_ref().map_or(&[][..], |r| &r.near[..]));
        let moved_bvh = merged.polygon_bvh();
        let n_elements = self.elements.len();
        let re: Vec<usize> = self
            .changes
            .ends
            .par_iter()
            .enumerate()
            .with_min_len(1024)
            .filter(|&(_, &e)| {
                if e == DEAD_ENDS {
                    return false;
                }
                // Links from emitters were examined by the update itself.
                let (rs, ss) = slots(e, n_elements);
                if emits[ss] {
                    return false;
                }
                let (r, s) = unpack(e);
                if let Some(rigid) = merged
                    .rigid
                    .as_ref()
                    .filter(|_| rigid_node[rs] && rigid_node[ss])
                {
                    // Moved along with the object (`Fate::KeepInside`).
                    return rigid.meets(self, &near, r, s, &boxes[rs], &boxes[ss]);
                }
                ExtentSieve::passes(sieve[rs], sieve[ss])
                    && merged.meets(
                        self,
                        &changed_flags,
                        &moved_bvh,
                        r,
                        s,
                        &boxes[rs],
                        &boxes[ss],
                    )
            })
            .map(|(i, _)| i)
            .collect();
        let fresh: Vec<(Link, u32, [f32; 8])> = re
            .par_iter()
            .with_min_len(8)
            .map(|&i| self.reevaluate(self.links[i]))
            .collect();
        let mut changed = 0;
        for (&i, f) in re.iter().zip(&fresh) {
            changed += self.store_reevaluated(i, f, false) as usize;
        }
        self.changes.fold_pending |= changed > 0;
        self.rows.age.links_changed += changed;
        re.len()
    }

    /// Every node's bounding box by [`Solver::node_slot`]: the elements' (in parallel),
    /// then the clusters'.
    pub(crate) fn node_boxes(&self) -> Vec<Aabb> {
        let mut boxes: Vec<Aabb> = self
            .elements
            .elements
            .par_iter()
            .with_min_len(4096)
            .map(|e| e.polygon.aabb())
            .collect();
        boxes.extend(self.clusters.clusters.iter().map(|c| c.bounds));
        boxes
    }

    /// Stores the fresh evaluation `f` of link `i` ([`Solver::reevaluate`]) and counts its
    /// rays; returns whether it changed — beyond round-off ([`Link::same_evaluation`]),
    /// or `changed` given — which leaves the link stale for the oracle.
    pub(crate) fn store_reevaluated(
        &mut self,
        i: usize,
        f: &(Link, u32, [f32; 8]),
        changed: bool,
    ) -> bool {
        let (l, rays, k_lin) = f;
        let old = self.links[i];
        let changed = changed || !old.same_evaluation(l, &self.k_lin(&old), k_lin);
        let mut l = Link {
            stale: old.stale || changed,
            ..*l
        };
        self.store_k_lin(&mut l, *k_lin);
        self.links[i] = l;
        self.rays += *rays as u64;
        changed
    }

    /// A link evaluated again with the current geometry (its ends unchanged); returns
    /// it, the rays cast and its linear coefficients (for [`Solver::store_k_lin`]).
    pub(crate) fn reevaluate(&self, mut l: Link) -> (Link, u32, [f32; 8]) {
        match (l.receiver, l.source) {
            (Node::Element(r), Node::Element(s)) => {
                let (e, k_lin) = self.element_form_factor(r, s);
                l.k = e.f;
                l.visibility = e.visibility;
                l.visibility_uncertainty = e.visibility_uncertainty;
                l.error = e.error;
                l.error_source = e.error_source;
                (l, e.rays, k_lin)
            }
            _ => {
                let (v, rays) = if self.settings.shadows {
                    self.cluster_visibility(&l)
                } else {
                    (1.0, 0)
                };
                l.visibility = v;
                l.visibility_uncertainty = v.min(1.0 - v);
                (l, rays, [0.0; 8])
            }
        }
    }
}
