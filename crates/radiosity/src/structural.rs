//! Objects added and removed as updates: the structure of the
//! solver — its sides, element roots and cluster tree — grows and shrinks without a
//! rebuild, so that [`Solver::update`] treats a removed object as one moved to nowhere
//! and an added one as one moved from nowhere (Drettakis & Sillion 1997, §5: insertion
//! and deletion are the two halves of a move).
//!
//! - **Sides are slots.** A removed object's sides stay in every per-side array as
//!   *tombstones* ([`Solver::removed`]): hidden for good (no element links, no rays, a
//!   zero normal in the cluster transfers), reflectance and exitance zero, out of the
//!   clusters' boxes and areas, out of the outputs; their input patch is
//!   [`NO_INPUT`]. The links with an end inside them are removed like those of a moved
//!   object and nothing links them again.
//! - **Additions are appended.** New sides go at the end of the sides; their element
//!   roots are inserted after the existing roots (every other element id moves up by the
//!   number added, keeping "root id = side index" and the arena's parents-first order);
//!   the new objects get a cluster subtree of their own, and a new root joins it to the
//!   old one ([`crate::cluster::ClusterTree::graft`]). Every per-element and per-cluster
//!   cache follows. The update then links the new subtree like a moved node: with no
//!   link above it, it is linked against the whole scene by two coarse links that lazy
//!   refinement grows.
//! - **Matching.** The new input's sides are matched to the solver's by object: an
//!   object whose sides keep their number and shapes (triangle or quad, one- or
//!   two-sided) keeps its sides, whatever its vertices do (a move); any other object is
//!   removed and added. The maps between sides and input patches are rewritten for the
//!   new input's numbering.
//!
//! Tombstones cost a side, a root element and their share of the per-side arrays; once
//! they are one in [`TOMBSTONE_SHARE`] sides, an iteration drops them
//! ([`Solver::drop_tombstones`]: every side, element and cluster renumbered in its old
//! order, the clusters left empty dropped, a cluster left with one child cluster
//! replaced by it — the levels of additions whose objects left), so memory follows the
//! objects present however often they come and go (tested).

use std::collections::BTreeMap;

use crate::cluster::{ClusterTree, SideInfo};
use crate::element::{Element, NONE};
use crate::geometry::Aabb;
use crate::input::Side;
use crate::link::Node;
use crate::solver::Solver;

/// The input patch of a removed side (a tombstone has none).
pub(crate) const NO_INPUT: u32 = u32::MAX;

/// How the sides of a new input map onto a solver's ([`Solver::plan_structure`]).
#[derive(Debug, Default)]
pub(crate) struct Plan {
    /// Per current side: the index of its side in the new input's validated sides;
    /// `None` for a side removed now or earlier.
    pub old_to_new: Vec<Option<u32>>,
    /// The new input's sides matched by no current side, in input order: added.
    pub added: Vec<u32>,
}

/// The shape of an object's run of sides that a move keeps: per side, a triangle or a
/// quad, and whether it is the back face of the previous one (same patch).
fn shape(sides: &[&Side]) -> Vec<(bool, bool)> {
    sides
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let back = k > 0 && sides[k - 1].input == s.input;
            (s.polygon.is_triangle(), back)
        })
        .collect()
}

impl Solver {
    /// Is side `s` a tombstone (its object removed)?
    #[inline]
    pub(crate) fn is_removed(&self, s: usize) -> bool {
        self.removed.get(s).copied().unwrap_or(false)
    }

    /// The number of tombstones.
    pub(crate) fn removed_count(&self) -> usize {
        self.removed.iter().filter(|&&r| r).count()
    }

    /// When the new input has the current structure — the same patches, each with
    /// the same sides of the same object and shape — the index of every current side
    /// among its validated sides `new` (`None`: a tombstone). One pass, the common case
    /// of [`Solver::update`].
    pub(crate) fn same_structure(&self, new: &[Side], patches: usize) -> Option<Vec<Option<u32>>> {
        if patches != self.side_of_input.len()
            || new.len() + self.removed_count() != self.sides.len()
        {
            return None;
        }
        let mut map = vec![None; self.sides.len()];
        let mut j = 0;
        while j < new.len() {
            let p = new[j].input as usize;
            let two = j + 1 < new.len() && new[j + 1].input as usize == p;
            let slot = self.side_of_input[p];
            if (slot[1] != u32::MAX) != two {
                return None;
            }
            for k in 0..1 + two as usize {
                let s = slot[k] as usize;
                let (a, b) = (self.sides.get(s)?, &new[j + k]);
                if a.input as usize != p
                    || a.object != b.object
                    || a.polygon.is_triangle() != b.polygon.is_triangle()
                    || map[s].is_some()
                {
                    return None;
                }
                map[s] = Some((j + k) as u32);
            }
            j += 1 + two as usize;
        }
        Some(map)
    }

    /// Matches the validated sides `new` of a new input to the current sides (module
    /// docs): by object, keeping an object's sides when their number and shapes stay.
    pub(crate) fn plan_structure(&self, new: &[Side]) -> Plan {
        let mut old_by_object: BTreeMap<u32, Vec<usize>> = BTreeMap::new();
        for (s, side) in self.sides.iter().enumerate() {
            if !self.is_removed(s) {
                old_by_object.entry(side.object).or_default().push(s);
            }
        }
        let mut new_by_object: BTreeMap<u32, Vec<usize>> = BTreeMap::new();
        for (j, side) in new.iter().enumerate() {
            new_by_object.entry(side.object).or_default().push(j);
        }
        let mut old_to_new = vec![None; self.sides.len()];
        let mut matched = vec![false; new.len()];
        for (object, old) in &old_by_object {
            let Some(now) = new_by_object.get(object) else {
                continue;
            };
            let a: Vec<&Side> = old.iter().map(|&s| &self.sides[s]).collect();
            let b: Vec<&Side> = now.iter().map(|&j| &new[j]).collect();
            if shape(&a) != shape(&b) {
                continue;
            }
            for (&s, &j) in old.iter().zip(now) {
                old_to_new[s] = Some(j as u32);
                matched[j] = true;
            }
        }
        Plan {
            old_to_new,
            added: (0..new.len())
                .filter(|&j| !matched[j])
                .map(|j| j as u32)
                .collect(),
        }
    }

    /// Appends `new` (sides of the new input, in input order) as sides, with their
    /// element roots after the existing roots and their cluster subtree under a new root
    /// (module docs). Returns the first new side. Every element id at or above the old
    /// side count moves up by `new.len()`: in the links, the point-light links, the
    /// arena's own parent and child indices, the cluster tree and every per-element
    /// cache; the packed link ends are dropped (rebuilt by the next scan).
    pub(crate) fn append_sides(&mut self, new: &[Side]) -> usize {
        let n = self.sides.len();
        let k = new.len() as u32;
        if k == 0 {
            return n;
        }
        // Element renumbering: roots stay, every other element moves up by k.
        let shift = |e: u32| {
            if e == NONE || e < n as u32 {
                e
            } else {
                e + k
            }
        };
        for e in &mut self.elements.elements {
            e.parent = shift(e.parent);
            e.first_child = shift(e.first_child);
        }
        for l in &mut self.links {
            for end in [&mut l.receiver, &mut l.source] {
                if let Node::Element(e) = end {
                    e.0 = shift(e.0);
                }
            }
        }
        for l in &mut self.light_links {
            l.receiver.0 = shift(l.receiver.0);
        }
        for c in &mut self.clusters.children {
            if let Node::Element(e) = c {
                e.0 = shift(e.0);
            }
        }
        self.changes.ends.clear();
        let roots: Vec<Element> = new
            .iter()
            .enumerate()
            .map(|(i, s)| Element {
                polygon: s.polygon,
                side: n as u32 + i as u32,
                parent: NONE,
                first_child: NONE,
                depth: 0,
                b: s.e,
                h: [0.0; 3],
                b_lin: [[0.0; 3]; 2],
                h_lin: [[0.0; 3]; 2],
            })
            .collect();
        let n_el = self.elements.len();
        self.elements.elements.splice(n..n, roots);
        // The old id of every element now (`NONE`: new), for the caches.
        let old_ids: Vec<u32> = (0..n as u32)
            .chain(std::iter::repeat_n(NONE, k as usize))
            .chain(n as u32..n_el as u32)
            .collect();
        self.gather
            .cache
            .insert_elements(&old_ids, &self.elements.elements);
        self.rows.follow_elements(&old_ids);
        self.refine.checked.follow_elements(&old_ids);
        // Sides.
        for (i, s) in new.iter().enumerate() {
            self.side_info.push(SideInfo {
                bounds: s.polygon.aabb(),
                area: s.polygon.area,
                rho: s.rho,
                object: s.object,
                root: crate::element::ElementId(n as u32 + i as u32),
            });
            self.sides.push(s.clone());
        }
        let total = self.sides.len();
        if !self.removed.is_empty() {
            self.removed.resize(total, false);
        }
        self.order.side_ranges.resize(total, (0, 0));
        if !self.view.per_side.is_empty() {
            self.view.per_side.resize(total, 0.0);
        }
        if !self.view.sweep_order.is_empty() {
            self.view.sweep_order.extend(n as u32..total as u32);
        }
        for m in &mut self.changes.deferred_moves {
            m.grow_sides(total);
        }
        // Clusters.
        if self.settings.clustering {
            let added: Vec<u32> = (n as u32..total as u32).collect();
            self.clusters.graft(&self.side_info, &added);
            self.refine
                .checked
                .grow_clusters(self.clusters.clusters.len());
        }
        self.gather.cache.clusters_changed();
        self.gather.cluster_power.clear();
        n
    }

    /// Rewrites the maps between sides and input patches for a new input of
    /// `patches` patches, `new_side[s]` being side `s`'s index in its validated sides
    /// `new` (`None`: removed).
    pub(crate) fn remap_inputs(&mut self, new_side: &[Option<u32>], new: &[Side], patches: usize) {
        let mut side_of_new = vec![u32::MAX; new.len()];
        for (s, j) in new_side.iter().enumerate() {
            match j {
                Some(j) => {
                    self.sides[s].input = new[*j as usize].input;
                    side_of_new[*j as usize] = s as u32;
                }
                None => self.sides[s].input = NO_INPUT,
            }
        }
        // The validated sides are in input order, a patch's front before its back.
        let mut side_of_input = vec![[u32::MAX; 2]; patches];
        for (j, &s) in side_of_new.iter().enumerate() {
            let slot = &mut side_of_input[new[j].input as usize];
            if slot[0] == u32::MAX {
                slot[0] = s;
            } else {
                slot[1] = s;
            }
        }
        self.side_of_input = side_of_input;
    }

    /// Makes side `s` a tombstone (module docs): its material zeroed, its box empty.
    /// (Hidden by [`Solver::find_hidden_sides`]; its links are removed by the update.)
    pub(crate) fn tombstone(&mut self, s: usize) {
        if self.removed.is_empty() {
            self.removed = vec![false; self.sides.len()];
        }
        self.removed[s] = true;
        self.sides[s].rho = [0.0; 3];
        self.sides[s].e = [0.0; 3];
        let info = &mut self.side_info[s];
        info.rho = [0.0; 3];
        info.bounds = Aabb::EMPTY;
        info.area = 0.0;
        // Its radiosity stays until the update's push–pull of it (ρ = E = 0): the first
        // solution by differences reads it to take the light of its links away.
    }

    /// The live sides in the order a fresh validation of the current input lists them
    /// (by input patch, front before back): what solution files hash and check.
    pub(crate) fn sides_in_input_order(&self) -> Vec<Side> {
        self.side_order_of_input()
            .map(|s| self.sides[s].clone())
            .collect()
    }

    /// The indices of the live sides, by input patch, front before back.
    pub(crate) fn side_order_of_input(&self) -> impl Iterator<Item = usize> + '_ {
        self.side_of_input
            .iter()
            .flat_map(|slot| slot.iter().filter(|&&s| s != u32::MAX))
            .map(|&s| s as usize)
    }
}

impl ClusterTree {
    /// Joins the sides `added` (their roots already in the arena, root id = side index)
    /// to the tree: a subtree over them, built like the tree itself (by object, then by
    /// median splits), and a new root over the old root and that subtree. Their sides
    /// take the end of the side order; every existing cluster keeps its id, children and
    /// side range, and children still come before their parents.
    pub(crate) fn graft(&mut self, sides: &[SideInfo], added: &[u32]) {
        if added.is_empty() {
            return;
        }
        let sub = self.build_subtree(sides, added);
        let mut order = std::mem::take(&mut self.side_order);
        self.assign_sides(sub, &mut order);
        self.side_order = order;
        let root = match self.root {
            None => sub,
            Some(old) => self.join(old, sub, sides),
        };
        self.root = Some(root);
    }
}

/// Tombstones are dropped once they are at least one in this many sides
/// ([`Solver::drop_tombstones`]).
pub(crate) const TOMBSTONE_SHARE: usize = 8;

impl Solver {
    /// Are there enough tombstones to drop them ([`TOMBSTONE_SHARE`])?
    pub(crate) fn tombstones_due(&self) -> bool {
        let k = self.removed_count();
        k > 0 && k * TOMBSTONE_SHARE >= self.sides.len() && self.changes.deferred_moves.is_empty()
    }

    /// Drops the tombstones (module docs) and what only they needed: every side, element
    /// and cluster is renumbered in its old order, without the removed sides, their
    /// elements and the clusters left with no live surface; a cluster left with a
    /// single child cluster gives way to it (the levels added by additions whose
    /// objects were removed again). Memory then follows the objects present, whatever
    /// was added and removed before. Called by [`Solver::iterate`] with no killed
    /// link left; the per-cluster caches start afresh.
    pub(crate) fn drop_tombstones(&mut self) {
        debug_assert_eq!(self.order.dead, 0);
        let n = self.sides.len();
        if self.removed.len() != n {
            return;
        }
        // Sides.
        let mut side_new = vec![u32::MAX; n];
        let mut kept_sides = Vec::with_capacity(n);
        for s in (0..n).filter(|&s| !self.removed[s]) {
            side_new[s] = kept_sides.len() as u32;
            kept_sides.push(s);
        }
        let m = kept_sides.len();
        // Elements: the kept roots first (root id = side index), then the other
        // elements of kept sides in their order (a monotone renumbering: children stay
        // contiguous and after their parents).
        let els = &self.elements.elements;
        let mut old_ids: Vec<u32> = kept_sides.iter().map(|&s| s as u32).collect();
        old_ids.extend(
            (n as u32..els.len() as u32).filter(|&e| !self.removed[els[e as usize].side as usize]),
        );
        let mut el_new = vec![NONE; els.len()];
        for (i, &o) in old_ids.iter().enumerate() {
            el_new[o as usize] = i as u32;
        }
        let map_el = |e: u32| if e == NONE { NONE } else { el_new[e as usize] };
        let elements: Vec<Element> = old_ids
            .iter()
            .map(|&o| {
                let mut e = els[o as usize];
                e.side = side_new[e.side as usize];
                e.parent = map_el(e.parent);
                e.first_child = map_el(e.first_child);
                e
            })
            .collect();
        // Clusters: without the dead ones; a cluster whose only child is a cluster
        // stands for it.
        let ClusterCompaction {
            stands_for,
            cl_new,
            clusters,
            children,
            root,
        } = self.compact_clusters(&el_new);
        let live_child = |x: Node, stands_for: &[Option<Node>], cl_new: &[u32]| -> Option<Node> {
            live_node(x, &el_new, stands_for, cl_new)
        };
        // Links: a link can still end at a cluster all of whose surfaces went in
        // several updates (each time it was mixed, and kept with a zero transfer): it
        // carries nothing and goes. The others (the update removed those with a removed
        // end, and killed links are gone) follow their ends.
        let map = |x: Node| live_child(x, &stands_for, &cl_new);
        let before = self.links.len();
        self.links
            .retain(|l| map(l.receiver).is_some() && map(l.source).is_some());
        if self.links.len() < before {
            self.collect_k_lin();
        }
        // A link whose end gave way to its only child cluster keeps the same surfaces
        // but other representative ones ([`Solver::sample_surfaces`]): evaluated again
        // below.
        let gave_way =
            |x: Node| matches!(x, Node::Cluster(c) if stands_for[c.0 as usize].is_some());
        let mut renamed = Vec::new();
        for (i, l) in self.links.iter_mut().enumerate() {
            if gave_way(l.receiver) || gave_way(l.source) {
                renamed.push(i);
            }
            l.receiver = map(l.receiver).expect("kept above");
            l.source = map(l.source).expect("kept above");
        }
        for l in &mut self.light_links {
            l.receiver.0 = el_new[l.receiver.0 as usize];
        }
        // Per-element state follows its element, per-cluster state starts afresh.
        self.elements.elements = elements;
        self.follow_element_renumbering(&old_ids, &cl_new, clusters.len());
        // Sides and their maps.
        self.hidden = (kept_sides.iter())
            .map(|&s| self.hidden.get(s).copied().unwrap_or(false))
            .collect();
        if !self.view.per_side.is_empty() {
            self.view.per_side = kept_sides.iter().map(|&s| self.view.per_side[s]).collect();
        }
        self.view.sweep_order = (self.view.sweep_order.iter())
            .filter(|&&s| !self.removed[s as usize])
            .map(|&s| side_new[s as usize])
            .collect();
        self.sides = kept_sides.iter().map(|&s| self.sides[s].clone()).collect();
        self.side_info = kept_sides
            .iter()
            .enumerate()
            .map(|(i, &s)| SideInfo {
                root: crate::element::ElementId(i as u32),
                ..self.side_info[s]
            })
            .collect();
        for slot in &mut self.side_of_input {
            for s in slot.iter_mut().filter(|s| **s != u32::MAX) {
                *s = side_new[*s as usize];
            }
        }
        self.removed.clear();
        self.order.side_ranges = vec![(0, 0); m];
        self.order.tail = None;
        // The tree, its side order and ranges.
        self.clusters.clusters = clusters;
        self.clusters.children = children;
        self.clusters.root = root;
        let mut order = Vec::with_capacity(m);
        if let Some(r) = root {
            self.clusters.assign_sides(r, &mut order);
        }
        self.clusters.side_order = order;
        self.order.unsorted = true;
        self.reevaluate_at(&renamed);
    }

    /// The cluster tree without the clusters left with no live surface (`el_new`: the
    /// elements' new ids, [`NONE`] for removed ones); a cluster left with a single child
    /// cluster stands for it.
    fn compact_clusters(&self, el_new: &[u32]) -> ClusterCompaction {
        let nc = self.clusters.clusters.len();
        let mut stands_for: Vec<Option<Node>> = vec![None; nc];
        let mut cl_new = vec![u32::MAX; nc];
        let mut clusters = Vec::with_capacity(nc);
        let mut children = Vec::with_capacity(self.clusters.children.len());
        let live_child = |x: Node, stands_for: &[Option<Node>], cl_new: &[u32]| -> Option<Node> {
            live_node(x, el_new, stands_for, cl_new)
        };
        for c in 0..nc {
            let kids: Vec<Node> = self
                .clusters
                .children_of(crate::cluster::ClusterId(c as u32))
                .iter()
                .filter_map(|&x| live_child(x, &stands_for, &cl_new))
                .collect();
            match kids.as_slice() {
                [] => {}
                [only @ Node::Cluster(_)] => stands_for[c] = Some(*only),
                _ => {
                    let mut cl = self.clusters.clusters[c];
                    let start = children.len() as u32;
                    children.extend_from_slice(&kids);
                    cl.children = (start, children.len() as u32);
                    cl_new[c] = clusters.len() as u32;
                    clusters.push(cl);
                }
            }
        }
        let root = self
            .clusters
            .root
            .and_then(|r| live_child(r, &stands_for, &cl_new));
        ClusterCompaction {
            stands_for,
            cl_new,
            clusters,
            children,
            root,
        }
    }

    /// After the elements were renumbered (`old_ids[i]`: the old id of element `i`) and
    /// the clusters (`cl_new`: old → new, `u32::MAX` for gone; `n_clusters` left):
    /// per-element state follows its element, per-cluster state starts afresh.
    fn follow_element_renumbering(&mut self, old_ids: &[u32], cl_new: &[u32], n_clusters: usize) {
        let old_clusters: Vec<u32> = {
            let mut v = vec![u32::MAX; n_clusters];
            for (c, &k) in cl_new.iter().enumerate() {
                if k != u32::MAX {
                    v[k as usize] = c as u32;
                }
            }
            v
        };
        self.gather.cache.remap_elements(old_ids);
        self.gather.cache.clusters_changed();
        self.rows.follow_elements(old_ids);
        self.rows.cache.forget();
        self.refine.checked.follow_elements(old_ids);
        if !self.refine.checked.clusters.is_empty() {
            self.refine.checked.clusters = crate::element::follow_compaction(
                &self.refine.checked.clusters,
                &old_clusters,
                0.0,
            );
        }
        self.gather.cluster_power.clear();
        self.gather.surfaces = Default::default();
        self.gather.surface_of_side.clear();
        self.changes.ends.clear();
    }

    /// Evaluates the links at `positions` again in place (their ends' surfaces or
    /// representatives changed), stale for the oracle.
    pub(crate) fn reevaluate_at(&mut self, positions: &[usize]) {
        use rayon::prelude::*;
        let fresh: Vec<(crate::link::Link, u32, [f32; 8])> = positions
            .par_iter()
            .with_min_len(8)
            .map(|&i| self.reevaluate(self.links[i]))
            .collect();
        for (&i, f) in positions.iter().zip(&fresh) {
            self.store_reevaluated(i, f, true);
        }
    }
}

/// The cluster tree after [`Solver::drop_tombstones`] dropped the dead clusters.
struct ClusterCompaction {
    /// Per old cluster: the node it gave way to (its only child cluster).
    stands_for: Vec<Option<Node>>,
    /// Per old cluster: its new id (`u32::MAX`: gone or given way).
    cl_new: Vec<u32>,
    /// The clusters kept, in their old order.
    clusters: Vec<crate::cluster::Cluster>,
    /// Their children, renumbered.
    children: Vec<Node>,
    /// The new root.
    root: Option<Node>,
}

/// `x` after the renumbering of [`Solver::drop_tombstones`] (`None`: gone).
fn live_node(x: Node, el_new: &[u32], stands_for: &[Option<Node>], cl_new: &[u32]) -> Option<Node> {
    match x {
        Node::Element(e) => {
            let k = el_new[e.0 as usize];
            (k != NONE).then_some(Node::Element(crate::element::ElementId(k)))
        }
        Node::Cluster(c) => stands_for[c.0 as usize].or_else(|| {
            let k = cl_new[c.0 as usize];
            (k != u32::MAX).then_some(Node::Cluster(crate::cluster::ClusterId(k)))
        }),
    }
}
