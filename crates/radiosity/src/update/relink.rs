//! Links with an end inside a moved object: removed, kept inside a rigid motion, or
//! re-evaluated; the moved nodes linked again from the top of the hierarchy (step 3 of
//! the module docs of `update`).

use rayon::prelude::*;

use super::{Before, LinkScan, Rigid, UpdateReport, EMITS, INSIDE, MIXED};
use crate::bvh::Bvh;
use crate::cluster::ClusterId;
use crate::element::{ElementId, NONE};
use crate::link::{slots, unpack, Link, Node, DEAD_ENDS};
use crate::moved_boxes::{MovedBoxes, RigidMove};
use crate::shaft::ExtentSieve;
use crate::solver::Solver;

/// What happens to one link.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Fate {
    Keep,
    Reevaluate,
    Remove,
    /// Both ends inside the rigidly moved object: kept as is (examined against the
    /// static polygons near it, [`RigidMove`], by the next iteration unless its source
    /// emits).
    KeepInside,
}

/// Per cluster: how many of its sides moved, and how many it has (all moved: inside a
/// moved node; some: a mixed cluster, an ancestor of a moved node).
struct MovedIn(Vec<(usize, usize)>);

impl MovedIn {
    fn count(solver: &Solver, moved: &[bool]) -> MovedIn {
        MovedIn(
            solver
                .count_sides(moved)
                .iter()
                .enumerate()
                .map(|(c, &m)| {
                    (
                        m as usize,
                        solver.clusters.sides_of(ClusterId(c as u32)).len(),
                    )
                })
                .collect(),
        )
    }

    /// Every surface of `n` moved.
    fn inside(&self, n: Node, els: &crate::element::ElementSet, moved: &[bool]) -> bool {
        match n {
            Node::Element(e) => moved[els.get(e).side as usize],
            Node::Cluster(c) => {
                let (m, t) = self.0[c.0 as usize];
                m == t && t > 0
            }
        }
    }

    /// Some but not all surfaces of `n` moved.
    fn mixed(&self, n: Node) -> bool {
        match n {
            Node::Element(_) => false,
            Node::Cluster(c) => {
                let (m, t) = self.0[c.0 as usize];
                m > 0 && m < t
            }
        }
    }
}

impl Solver {
    /// Steps 3 and 4 of the module docs for the surface and cluster links.
    ///
    /// Returns, per link after the change, whether it was re-evaluated with a different
    /// result or created; and what every link changed in place (removed, or re-evaluated
    /// with a different result) was before, by position.
    ///
    /// `rigid`: every moved side moved by this one rigid motion, with the sides whose
    /// coverage by stacked polygons changed (`recovered`): links between two moved nodes
    /// are then kept, re-evaluated only where a static polygon comes near them. `moves`:
    /// the moved boxes and polygons; `scan`: the links to look at, found before the move
    /// for the same moved sides (`None`: found here).
    pub(crate) fn relink_moved(
        &mut self,
        moved: &[bool],
        moves: MovedBoxes,
        rigid: Option<(Rigid, &[bool])>,
        scan: Option<LinkScan>,
        report: &mut UpdateReport,
    ) -> (Vec<bool>, Vec<Before>) {
        self.refresh_ends();
        let moved_in = MovedIn::count(self, moved);
        let turned = rigid.is_some_and(|(motion, _)| motion.turns());
        let is_rigid = rigid.is_some();
        let marked = self.mark_links(moved, moves, rigid, scan, report);
        let moved_nodes = self.maximal_moved_nodes(moved, &moved_in);
        let (mut touched, before, removed_at) =
            self.reevaluate_and_remove(&marked, &moved_in, turned, report);
        let new = self.relink_candidates(
            moved,
            &moved_in,
            &moved_nodes,
            &marked,
            &removed_at,
            is_rigid,
        );
        let new = self.evaluate_new(new);
        report.links_created += new.len();
        // The new links count as changed (the first updated solution gathers them).
        touched.resize(touched.len() + new.len(), true);
        self.changes.ends.extend(new.iter().map(Link::ends));
        self.links.extend(new);
        (touched, before)
    }

    /// Per link with something to do (in link order), its fate and whether it is kept
    /// with a mixed end (an ancestor cluster of a moved node); the moved boxes go to the
    /// next iteration's re-evaluation (`reevaluate_deferred`) with the rigid motion's
    /// near polygons.
    fn mark_links(
        &mut self,
        moved: &[bool],
        mut moves: MovedBoxes,
        rigid: Option<(Rigid, &[bool])>,
        scan: Option<LinkScan>,
        report: &mut UpdateReport,
    ) -> Vec<(u32, Fate, bool)> {
        // Node boxes, computed once (the scan reads two per link it tests).
        let boxes = self.node_boxes();
        let LinkScan { class, candidates } = match scan {
            Some(scan) => scan,
            None => self.scan_link_ends(moved),
        };
        let moved_boxes = moves.boxes.clone();
        let changed_flags = moves.changed_flags(self.sides.len());
        let sieve = moves.sieve_bits(&boxes);
        // A rigid motion: the static polygons near the moved object, before (carried
        // into the object's new frame) and after, are all that can change a ray between
        // two of its points.
        moves.rigid = rigid.map(|(motion, recovered)| {
            let mut near = Vec::new();
            for s in (0..moved.len()).filter(|&s| !moved[s]) {
                let b = self.side_info[s].bounds;
                let p = self.sides[s].polygon;
                let pairs = || moved_boxes.chunks(2);
                if pairs().any(|pair| b.overlaps(&pair[1], 0.0)) {
                    near.push(p);
                }
                if pairs().any(|pair| b.overlaps(&pair[0], 0.0)) {
                    near.push(motion.carry_polygon(&p));
                }
            }
            RigidMove {
                moved: moved.to_vec(),
                recovered: (0..moved.len()).map(|s| moved[s] && recovered[s]).collect(),
                near,
            }
        });
        // Surfaces removed now (`crate::structural`).
        let removal = (0..moved.len()).any(|s| moved[s] && self.is_removed(s));
        let near = Bvh::build_median(moves.rigid.as_ref().map_or(&[][..], |r| &r.near[..]));
        let moved_bvh = moves.polygon_bvh();
        // Per link its fate, and whether it is kept with a mixed end (an ancestor cluster
        // of a moved node: the re-linking below reads those links only) — listed for the
        // links with something to do only (3 % of office3's for a chair), in link order.
        let n_elements = self.elements.len();
        let fate_of = |e: crate::link::Ends| -> (Fate, bool) {
            if e == DEAD_ENDS {
                // Killed by an earlier update not yet followed by an iteration.
                return (Fate::Keep, false);
            }
            let (rs, ss) = slots(e, n_elements);
            let (r, s) = (class[rs], class[ss]);
            if (r | s) & (INSIDE | MIXED) == 0 && s & EMITS == 0 {
                // Most links: static ends, indirect light (the common case first).
                return (Fate::Keep, false);
            }
            let (rn, sn) = unpack(e);
            let mixed = (r | s) & MIXED != 0;
            if let (true, Some(rigid)) = (r & s & INSIDE != 0, &moves.rigid) {
                // Both ends moved with the object: the same form factor; the same
                // visibility unless a static polygon comes into its shaft or an
                // end's coverage changed — examined now for direct light, by the
                // next iteration otherwise (`reevaluate_deferred`).
                if s & EMITS != 0 && rigid.meets(self, &near, rn, sn, &boxes[rs], &boxes[ss]) {
                    (Fate::Reevaluate, false)
                } else {
                    (Fate::KeepInside, false)
                }
            } else if (r | s) & INSIDE != 0 {
                (Fate::Remove, false)
            } else if mixed && removal {
                // A cluster end lost surfaces: its box and representative surfaces
                // shrank away from the moved boxes, which no longer tell (now).
                (Fate::Reevaluate, true)
            } else if s & EMITS == 0 {
                // Indirect light only: its visibility waits for the next iteration
                // (`Solver::reevaluate_deferred`), after the first updated solution.
                (Fate::Keep, mixed)
            } else if mixed
                || (ExtentSieve::passes(sieve[rs], sieve[ss])
                    && moves.meets(
                        self,
                        &changed_flags,
                        &moved_bvh,
                        rn,
                        sn,
                        &boxes[rs],
                        &boxes[ss],
                    ))
            {
                (Fate::Reevaluate, mixed)
            } else {
                (Fate::Keep, false)
            }
        };
        let marked: Vec<(u32, Fate, bool)> = candidates
            .par_iter()
            .with_min_len(1024)
            .filter_map(|&i| {
                let (fate, mixed) = fate_of(self.changes.ends[i as usize]);
                (fate != Fate::Keep || mixed).then_some((i, fate, mixed))
            })
            .collect();
        report.links_visited += self.links.len();
        self.changes.deferred_moves.push(moves);
        marked
    }

    /// The maximal moved nodes, top down, sorted (nodes of removed surfaces only are
    /// not linked again).
    fn maximal_moved_nodes(&self, moved: &[bool], moved_in: &MovedIn) -> Vec<Node> {
        let inside = |n: Node, els: &crate::element::ElementSet| moved_in.inside(n, els, moved);
        let mixed = |n: Node| moved_in.mixed(n);
        let mut moved_nodes = Vec::new();
        let mut stack: Vec<Node> = self.top_nodes();
        while let Some(x) = stack.pop() {
            if inside(x, &self.elements) {
                // Nodes of removed surfaces only are not linked again.
                let removed = match x {
                    Node::Element(e) => self.is_removed(self.elements.get(e).side as usize),
                    Node::Cluster(_) => self.is_dead(x),
                };
                if !removed {
                    moved_nodes.push(x);
                }
            } else if mixed(x) {
                if let Node::Cluster(c) = x {
                    stack.extend_from_slice(self.clusters.children_of(c));
                }
            }
        }
        moved_nodes.sort();

        moved_nodes
    }

    /// Re-evaluates the marked links in place (in parallel), then kills the removed
    /// ones. Returns per link whether it changed, what every link changed in place was
    /// before (by position), and the positions of the links removed.
    fn reevaluate_and_remove(
        &mut self,
        marked: &[(u32, Fate, bool)],
        moved_in: &MovedIn,
        turned: bool,
        report: &mut UpdateReport,
    ) -> (Vec<bool>, Vec<Before>, Vec<usize>) {
        let mixed = |n: Node| moved_in.mixed(n);
        let re: Vec<usize> = marked
            .iter()
            .filter(|m| m.1 == Fate::Reevaluate)
            .map(|m| m.0 as usize)
            .collect();
        report.links_reevaluated += re.len();
        let fresh: Vec<(Link, u32, [f32; 8])> = re
            .par_iter()
            .with_min_len(8)
            .map(|&i| self.reevaluate(self.links[i]))
            .collect();
        // A re-evaluated link whose coefficients came out the same (its shaft met a
        // moved box but no shadow ray changed) is left alone: not stale, its receiver
        // not re-gathered, its group not examined for folding. Links with a mixed end
        // always changed (their transfer depends on the moved surfaces).
        let mut changed = vec![false; self.links.len()];
        let linear = self.settings.basis == crate::Basis::Linear;
        let before_of = |s: &Solver, i: usize| -> Before {
            let l = s.links[i];
            let k_lin = linear.then(|| s.stored_k_lin(&l).copied()).flatten();
            Before {
                at: i as u32,
                link: l,
                k_lin,
            }
        };
        let mut before = Vec::new();
        for (&i, f) in re.iter().zip(&fresh) {
            let old = before_of(self, i);
            changed[i] =
                self.store_reevaluated(i, f, mixed(old.link.receiver) || mixed(old.link.source));
            report.links_changed += changed[i] as usize;
            if changed[i] {
                before.push(old);
            }
        }
        // Removal is lazy: the links stay where they are, inert, so that the others keep
        // their positions (and their receivers' ranges); the next iteration drops them.
        // Their earlier versions kept, they are killed in parallel over fixed chunks of
        // the links (a lamp's 21k links scattered over the million: a cache miss each).
        let removed_at: Vec<usize> = marked
            .iter()
            .filter(|m| m.1 == Fate::Remove)
            .map(|m| m.0 as usize)
            .collect();
        let removed_before: Vec<Before> = removed_at
            .par_iter()
            .with_min_len(1024)
            .map(|&i| before_of(self, i))
            .collect();
        const CHUNK: usize = 1 << 14;
        self.links
            .par_chunks_mut(CHUNK)
            .zip(self.changes.ends.par_chunks_mut(CHUNK))
            .enumerate()
            .for_each(|(k, (links, ends))| {
                let lo = k * CHUNK;
                let a = removed_at.partition_point(|&i| i < lo);
                let b = removed_at.partition_point(|&i| i < lo + links.len());
                for &i in &removed_at[a..b] {
                    links[i - lo] = links[i - lo].killed();
                    ends[i - lo] = DEAD_ENDS;
                }
            });
        for &(i, f, _) in marked {
            if f == Fate::KeepInside {
                report.links_kept_inside += 1;
                // Turned: a cluster end's box changed shape, the oracle looks again.
                if turned {
                    let l = &mut self.links[i as usize];
                    l.stale |= !l.is_element_link();
                }
            }
        }
        self.order.dead += removed_at.len();
        // Two runs in link order, the changed and the removed: merged.
        let before = {
            let mut merged = Vec::with_capacity(before.len() + removed_before.len());
            let mut removed = removed_before.into_iter().peekable();
            for b in before {
                while let Some(r) = removed.next_if(|r| r.at < b.at) {
                    merged.push(r);
                }
                merged.push(b);
            }
            merged.extend(removed);
            merged
        };
        let touched = changed;
        report.links_removed += removed_at.len();

        (touched, before, removed_at)
    }

    /// Links the moved nodes again (module docs, step 3): the new links, not yet
    /// evaluated.
    fn relink_candidates(
        &self,
        moved: &[bool],
        moved_in: &MovedIn,
        moved_nodes: &[Node],
        marked: &[(u32, Fate, bool)],
        removed_at: &[usize],
        rigid: bool,
    ) -> Vec<Link> {
        let inside = |n: Node, els: &crate::element::ElementSet| moved_in.inside(n, els, moved);
        let mixed = |n: Node| moved_in.mixed(n);
        let parents = self.cluster_parents();
        // Link the moved nodes again (module docs, step 3). One scan of the links
        // collects, for every moved node, the sources of the links into its ancestor
        // clusters and the receivers of the links out of them.
        let nc = self.clusters.clusters.len();
        let mut ancestor_of: Vec<Vec<u32>> = vec![Vec::new(); nc];
        for (k, &m) in moved_nodes.iter().enumerate() {
            for c in self.ancestors(m, &parents) {
                ancestor_of[c.0 as usize].push(k as u32);
            }
        }
        let of = |n: Node| match n {
            Node::Cluster(c) => ancestor_of[c.0 as usize].as_slice(),
            Node::Element(_) => &[],
        };
        let mut sources: Vec<Vec<Node>> = vec![Vec::new(); moved_nodes.len()];
        let mut receivers: Vec<Vec<Node>> = vec![Vec::new(); moved_nodes.len()];
        let mut new = Vec::new();
        if rigid {
            // The pairs between two moved nodes are covered by the links kept inside,
            // and by those removed links between a node inside and a mixed one: each of
            // these is replaced by links from (or to) the moved nodes in the mixed end,
            // at the inside end's level (its static part is linked again below).
            for s in &mut sources {
                s.extend_from_slice(moved_nodes);
            }
            let inside_of = |x: Node| -> Vec<Node> {
                let mut out = Vec::new();
                let mut stack = vec![x];
                while let Some(y) = stack.pop() {
                    if moved_nodes.binary_search(&y).is_ok() {
                        out.push(y);
                    } else if let (true, Node::Cluster(c)) = (mixed(y), y) {
                        stack.extend_from_slice(self.clusters.children_of(c));
                    }
                }
                out
            };
            for &i in removed_at {
                // Killed in place, its ends kept.
                let l = self.links[i];
                let (r_in, s_in) = (
                    inside(l.receiver, &self.elements),
                    inside(l.source, &self.elements),
                );
                if r_in && mixed(l.source) {
                    for m in inside_of(l.source) {
                        self.push_candidate(&mut new, l.receiver, m);
                    }
                } else if s_in && mixed(l.receiver) {
                    for m in inside_of(l.receiver) {
                        self.push_candidate(&mut new, m, l.source);
                    }
                }
            }
        }
        // The strict ancestors of moved nodes are the mixed clusters: only links with a
        // mixed end can reach them.
        let with_mixed_end = marked.iter().filter(|m| m.2).map(|m| m.0 as usize);
        for l in with_mixed_end.map(|i| &self.links[i]) {
            for &k in of(l.receiver) {
                sources[k as usize].push(l.source);
            }
            for &k in of(l.source) {
                receivers[k as usize].push(l.receiver);
            }
        }
        for (k, &m) in moved_nodes.iter().enumerate() {
            // As receiver: sources not yet gathered by an ancestor of `m`.
            for x in self.uncovered(&sources[k], &parents) {
                self.push_candidate(&mut new, m, x);
            }
            // As source: receivers (outside every moved node) not yet gathering from an
            // ancestor of `m`.
            let covered = &mut receivers[k];
            covered.extend_from_slice(moved_nodes);
            for x in self.uncovered(covered, &parents) {
                self.push_candidate(&mut new, x, m);
            }
        }
        new
    }

    /// The nodes the hierarchy starts from: the root cluster, or every side root without
    /// clustering.
    pub(crate) fn top_nodes(&self) -> Vec<Node> {
        match self.clusters.root {
            Some(r) => vec![r],
            None => (0..self.sides.len())
                .map(|s| Node::Element(self.side_info[s].root))
                .collect(),
        }
    }

    /// The parent cluster of every cluster (`u32::MAX` for the root) and of every side
    /// root, indexed `[clusters…, sides…]`.
    pub(crate) fn cluster_parents(&self) -> Vec<u32> {
        let nc = self.clusters.clusters.len();
        let mut p = vec![u32::MAX; nc + self.sides.len()];
        for c in 0..nc {
            for &ch in self.clusters.children_of(ClusterId(c as u32)) {
                match ch {
                    Node::Cluster(k) => p[k.0 as usize] = c as u32,
                    Node::Element(e) => p[nc + self.elements.get(e).side as usize] = c as u32,
                }
            }
        }
        p
    }

    /// The parent of a node in the combined hierarchy (element quadtrees under the
    /// cluster tree).
    pub(crate) fn parent(&self, n: Node, parents: &[u32]) -> Option<Node> {
        let nc = self.clusters.clusters.len();
        let up = |c: u32| (c != u32::MAX).then_some(Node::Cluster(ClusterId(c)));
        match n {
            Node::Element(e) => {
                let el = self.elements.get(e);
                if el.parent != NONE {
                    Some(Node::Element(ElementId(el.parent)))
                } else {
                    up(parents[nc + el.side as usize])
                }
            }
            Node::Cluster(c) => up(parents[c.0 as usize]),
        }
    }

    /// The strict ancestor clusters of a node.
    pub(crate) fn ancestors(&self, n: Node, parents: &[u32]) -> Vec<ClusterId> {
        let mut out = Vec::new();
        let mut x = n;
        while let Some(p) = self.parent(x, parents) {
            if let Node::Cluster(c) = p {
                out.push(c);
            }
            x = p;
        }
        out
    }

    /// The maximal nodes of the hierarchy that neither are nor lie inside nor contain
    /// a node of `covered` — with `covered` the nodes some links already reach, the
    /// nodes still to be linked.
    pub(crate) fn uncovered(&self, covered: &[Node], parents: &[u32]) -> Vec<Node> {
        // Flags per node (elements, then clusters): HIT (in `covered`), BELOW (an
        // ancestor of a covered node).
        const HIT: u8 = 1;
        const BELOW: u8 = 2;
        let slot = |n: Node| self.node_slot(n);
        let mut flags = vec![0u8; self.node_count()];
        for &c in covered {
            flags[slot(c)] |= HIT;
        }
        for &c in covered {
            let mut x = c;
            while let Some(p) = self.parent(x, parents) {
                let f = &mut flags[slot(p)];
                if *f & BELOW != 0 {
                    break;
                }
                *f |= BELOW;
                x = p;
            }
        }
        let mut out = Vec::new();
        let mut stack = self.top_nodes();
        while let Some(x) = stack.pop() {
            let f = flags[slot(x)];
            if f & HIT != 0 {
                continue;
            }
            if f & BELOW == 0 {
                out.push(x);
                continue;
            }
            match x {
                Node::Cluster(c) => stack.extend_from_slice(self.clusters.children_of(c)),
                Node::Element(e) => {
                    for c in self.elements.get(e).children() {
                        stack.push(Node::Element(ElementId(c)));
                    }
                }
            }
        }
        out.sort();
        out
    }
}
