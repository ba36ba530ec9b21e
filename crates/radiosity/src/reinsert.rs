//! Re-insertion of moved objects in the cluster hierarchy (Drettakis &
//! Sillion 1997 §5: a moving object is taken out of the hierarchy and put back where it
//! now is). A moved object stays in its cluster subtree while it moves, its ancestors'
//! boxes refitted around it ([`Solver::update`]); once it has left its parent's other
//! children — its box meets none of theirs — it is taken out and joined to the root by a
//! new root (where it now is: beside everything), so its old ancestors shrink back to
//! what they hold.
//!
//! The links keep partitioning the interactions. A link with an end `A` strictly above
//! the object `N` covered `N`'s pairs through `A`; after `N` leaves, `A` no longer holds
//! it, so each such link `R ← S` gets the links of the ends with `N` in place of the
//! ancestors: `N ← S` (R an ancestor), `R ← N` (S an ancestor), and `N ← N` when both
//! are ancestors — lazy refinement grows them — and is evaluated again (its ends' boxes
//! and representative surfaces changed). A parent left with a single child cluster
//! gives way to it, so an object re-inserted again and again does not deepen the tree.

use crate::cluster::ClusterId;
use crate::geometry::Aabb;
use crate::link::{Link, Node};
use crate::report::Reinserted;
use crate::solver::Solver;

impl Solver {
    /// The clusters to re-insert after an update that moved the sides flagged `moved`:
    /// every maximal cluster of moved sides, not a child of the root, whose box meets
    /// none of its siblings' boxes.
    pub(crate) fn clusters_to_reinsert(&self, moved: &[bool]) -> Vec<u32> {
        let Some(Node::Cluster(root)) = self.clusters.root else {
            return Vec::new();
        };
        let count = self.count_sides(moved);
        let size = |c: ClusterId| self.clusters.sides_of(c).len() as u32;
        let parents = self.cluster_parents();
        let mut out = Vec::new();
        for c in 0..self.clusters.clusters.len() as u32 {
            let p = parents[c as usize];
            if p == u32::MAX || p == root.0 || count[c as usize] == 0 {
                continue;
            }
            let (c, p) = (ClusterId(c), ClusterId(p));
            if count[c.0 as usize] != size(c)
                || count[p.0 as usize] == size(p)
                || self.is_dead(Node::Cluster(c))
            {
                continue;
            }
            let own = self.clusters.clusters[c.0 as usize].bounds;
            let others = self
                .clusters
                .children_of(p)
                .iter()
                .filter(|&&x| x != Node::Cluster(c))
                .fold(Aabb::EMPTY, |b, &x| b.union(&self.node_bounds(x)));
            if !own.overlaps(&others, 0.0) {
                out.push(c.0);
            }
        }
        out
    }

    /// Re-inserts the clusters `nodes` under one new root beside the old one (module
    /// docs); returns those re-inserted and the links created. No killed link may be left
    /// (their ends are not followed).
    pub(crate) fn reinsert(&mut self, nodes: &[u32]) -> Reinserted {
        debug_assert_eq!(self.order.dead, 0);
        let Some(Node::Cluster(root)) = self.clusters.root else {
            return Reinserted::default();
        };
        // Taken out one after the other (each one's share of the links through its
        // ancestors, those the earlier ones were given included), then joined.
        let mut out = Vec::new();
        let mut new = Vec::new();
        let mut through = Vec::new();
        for &n in nodes {
            if self.detach(ClusterId(n), root, &mut new, &mut through) {
                out.push(Node::Cluster(ClusterId(n)));
            }
        }
        if out.is_empty() {
            return Reinserted::default();
        }
        // A new root over the old one and them; the side order and every range anew.
        let mut children = vec![Node::Cluster(root)];
        children.extend_from_slice(&out);
        let joined = self.clusters.cluster_of(&children, &self.side_info);
        self.clusters.root = Some(joined);
        let mut order = Vec::with_capacity(self.clusters.side_order.len());
        self.clusters.assign_sides(joined, &mut order);
        self.clusters.side_order = order;
        self.refit_clusters();
        self.refine
            .checked
            .grow_clusters(self.clusters.clusters.len());
        self.gather.cache.clusters_changed();
        self.rows.cache.forget();
        self.gather.cluster_power.clear();
        self.gather.surfaces = Default::default();
        self.gather.surface_of_side.clear();
        self.changes.ends.clear();
        // The links through the old ancestors, evaluated again in place.
        through.sort_unstable();
        through.dedup();
        self.reevaluate_at(&through);
        let new = self.evaluate_new(new);
        let created = new.len();
        self.links.extend(new);
        self.order.unsorted = true;
        self.order.tail = None;
        Reinserted {
            clusters: out.len(),
            links: created,
        }
    }

    /// Takes cluster `n` out of its parent (module docs): the links through its strict
    /// ancestors give their share of it to new links of it (`new`; their positions go to
    /// `through`), and a parent left with one child cluster gives way to it. False when
    /// `n` is dead, or the root's child (nothing to do).
    fn detach(
        &mut self,
        n: ClusterId,
        root: ClusterId,
        new: &mut Vec<Link>,
        through: &mut Vec<usize>,
    ) -> bool {
        let parents = self.cluster_parents();
        let parent = parents[n.0 as usize];
        if parent == u32::MAX || parent == root.0 || self.is_dead(Node::Cluster(n)) {
            return false;
        }
        // The strict ancestors of `n`.
        let mut above = vec![false; self.clusters.clusters.len()];
        let mut p = parent;
        while p != u32::MAX {
            above[p as usize] = true;
            p = parents[p as usize];
        }
        let is_above = |x: Node| matches!(x, Node::Cluster(c) if above[c.0 as usize]);
        let nn = Node::Cluster(n);
        // The links through an ancestor, kept and new ones alike.
        let mut given = Vec::new();
        let ends: Vec<(Node, Node)> = (self.links.iter().map(|l| (l.receiver, l.source)))
            .chain(new.iter().map(|l| (l.receiver, l.source)))
            .collect();
        for (i, &(r, s)) in ends.iter().enumerate() {
            let (ra, sa) = (is_above(r), is_above(s));
            if !(ra || sa) {
                continue;
            }
            if i < self.links.len() {
                through.push(i);
            }
            if ra {
                self.push_candidate(&mut given, nn, s);
            }
            if sa {
                self.push_candidate(&mut given, r, nn);
            }
            if ra && sa {
                self.push_candidate(&mut given, nn, nn);
            }
        }
        new.append(&mut given);
        // Out of its parent (the children range closes over it).
        let (a, b) = self.clusters.clusters[parent as usize].children;
        let kids = &mut self.clusters.children;
        let k = (a..b)
            .find(|&k| kids[k as usize] == nn)
            .expect("a child of its parent");
        kids.copy_within(k as usize + 1..b as usize, k as usize);
        self.clusters.clusters[parent as usize].children = (a, b - 1);
        // A parent left with one child cluster gives way to it (unless that child holds
        // removed surfaces only, or the parent itself was taken out before).
        let up = parents[parent as usize];
        if let ([only @ Node::Cluster(_)], true) =
            (self.clusters.children_of(ClusterId(parent)), up != u32::MAX)
        {
            let only = *only;
            if self.is_dead(only) {
                return true;
            }
            let gone = Node::Cluster(ClusterId(parent));
            let (a, b) = self.clusters.clusters[up as usize].children;
            for k in a..b {
                if self.clusters.children[k as usize] == gone {
                    self.clusters.children[k as usize] = only;
                }
            }
            // (Same surfaces, other representatives: the kept ones are evaluated again.)
            for (i, l) in self.links.iter_mut().enumerate() {
                if l.receiver == gone || l.source == gone {
                    through.push(i);
                }
            }
            for l in self.links.iter_mut().chain(new.iter_mut()) {
                for end in [&mut l.receiver, &mut l.source] {
                    if *end == gone {
                        *end = only;
                    }
                }
            }
            let c = &mut self.clusters.clusters[parent as usize];
            c.children = (0, 0);
            c.area = 0.0;
            c.bounds = Aabb::EMPTY;
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use crate::link::Node;
    use crate::test_scenes::panel_room;
    use crate::{Input, Settings, Solver};

    /// [`panel_room`] with panel pair `object` moved by `dy` along y.
    fn moved(object: u32, dy: f32) -> Input {
        let mut input = panel_room(0.0);
        for p in input.patches.iter_mut().filter(|p| p.object == object) {
            for v in &mut p.vertices {
                v.y += dy;
            }
        }
        input
    }

    /// Area-weighted relative L1 difference of the patches' mean radiosity.
    fn difference(a: &Solver, b: &Solver, input: &Input) -> f32 {
        let (mut num, mut den) = (0.0, 0.0);
        for (i, p) in input.patches.iter().enumerate() {
            let area = crate::geometry::Polygon::new(&p.vertices[..4]).area;
            let (x, y) = (
                a.patch_radiosity(i, false).unwrap(),
                b.patch_radiosity(i, false).unwrap(),
            );
            num += area * (x[0] - y[0]).abs();
            den += area * y[0];
        }
        num / den
    }

    /// A panel pair moved away from its neighbours in the hierarchy leaves its cluster:
    /// the next iteration puts it under a new root, the links still partition the
    /// interactions, none is stale, and the solution is a from-scratch one's; moved
    /// back and forth, it does not deepen the tree.
    #[test]
    fn an_object_that_left_its_cluster_is_reinserted() {
        let settings = Settings {
            accuracy: 2e-3,
            ..Settings::default()
        };
        let mut reinserted = 0;
        for object in 2..8 {
            let mut s = Solver::new(&panel_room(0.0), settings).unwrap();
            s.solve();
            let away = moved(object, 2.5);
            s.update(&away).unwrap();
            let Some(&c) = s.changes.reinsert_pending.first() else {
                continue;
            };
            reinserted += 1;
            let clusters = s.clusters.clusters.len();
            s.iterate();
            assert!(s.changes.reinsert_pending.is_empty());
            assert_eq!(s.clusters.clusters.len(), clusters + 1);
            assert_eq!(s.reports().last().unwrap().reinserted.clusters, 1);
            let Some(Node::Cluster(root)) = s.clusters.root else {
                panic!("a root cluster")
            };
            assert!(s
                .clusters
                .children_of(root)
                .contains(&Node::Cluster(crate::cluster::ClusterId(c))));
            let pairs = s.audit_pairs();
            assert_eq!(
                (pairs.doubled, pairs.missing),
                (0, 0),
                "object {object}: {pairs:?}"
            );
            s.solve();
            assert!(s.converged());
            assert_eq!(s.audit_links().stale, 0, "object {object}");
            let mut fresh = Solver::new(&away, settings).unwrap();
            fresh.solve();
            let d = difference(&s, &fresh, &away);
            assert!(d < 0.02, "object {object}: {d}");
            // Back and forth: re-inserted at most once more, the tree no deeper.
            for dy in [0.0, 2.5, 0.0] {
                let input = moved(object, dy);
                s.update(&input).unwrap();
                s.solve();
                let pairs = s.audit_pairs();
                assert_eq!(
                    (pairs.doubled, pairs.missing),
                    (0, 0),
                    "object {object}: {pairs:?}"
                );
            }
            assert!(s.clusters.clusters.len() <= clusters + 2, "object {object}");
        }
        assert!(reinserted > 0, "no move left its cluster");
    }

    /// Two objects that left their clusters in one update go under one new root, the
    /// links still a partition, the answer a from-scratch one's.
    #[test]
    fn two_objects_are_reinserted_under_one_root() {
        let settings = Settings {
            accuracy: 2e-3,
            ..Settings::default()
        };
        let mut s = Solver::new(&panel_room(0.0), settings).unwrap();
        s.solve();
        let mut away = moved(2, 2.5);
        for p in away.patches.iter_mut().filter(|p| p.object == 7) {
            for v in &mut p.vertices {
                v.y += 2.5;
            }
        }
        s.update(&away).unwrap();
        assert_eq!(
            s.changes.reinsert_pending.len(),
            2,
            "{:?}",
            s.changes.reinsert_pending
        );
        let clusters = s.clusters.clusters.len();
        let r = s.iterate();
        assert_eq!(r.reinserted.clusters, 2);
        assert!(r.reinserted.links > 0);
        assert_eq!(s.clusters.clusters.len(), clusters + 1);
        let pairs = s.audit_pairs();
        assert_eq!((pairs.doubled, pairs.missing), (0, 0), "{pairs:?}");
        s.solve();
        assert_eq!(s.audit_links().stale, 0);
        let mut fresh = Solver::new(&away, settings).unwrap();
        fresh.solve();
        let d = difference(&s, &fresh, &away);
        assert!(d < 0.02, "{d}");
    }

    /// A cluster waiting to be re-inserted and, from a later update, one inside it: both
    /// are taken out (the inner one from the outer one, which stays whole), the links
    /// still a partition.
    #[test]
    fn nested_reinsertions_keep_the_partition() {
        let settings = Settings {
            accuracy: 2e-3,
            ..Settings::default()
        };
        let shifted = |moves: &[(u32, f32, f32)]| {
            let mut input = panel_room(0.0);
            for &(object, dx, dy) in moves {
                for p in input.patches.iter_mut().filter(|p| p.object == object) {
                    for v in &mut p.vertices {
                        v.x += dx;
                        v.y += dy;
                    }
                }
            }
            input
        };
        let mut nested = 0;
        for k in 2..7 {
            let mut s = Solver::new(&panel_room(0.0), settings).unwrap();
            s.solve();
            s.update(&shifted(&[(k, 0.0, 2.5), (k + 1, 0.0, 2.5)]))
                .unwrap();
            let last = shifted(&[(k, -0.4, 2.5), (k + 1, 0.0, 2.5)]);
            s.update(&last).unwrap();
            let parents = s.cluster_parents();
            let pending = s.changes.reinsert_pending.clone();
            let inside = |c: u32, of: u32| {
                let mut p = parents[c as usize];
                while p != u32::MAX {
                    if p == of {
                        return true;
                    }
                    p = parents[p as usize];
                }
                false
            };
            if pending
                .iter()
                .any(|&c| pending.iter().any(|&o| inside(c, o)))
            {
                nested += 1;
            }
            s.iterate();
            let pairs = s.audit_pairs();
            assert_eq!(
                (pairs.doubled, pairs.missing),
                (0, 0),
                "objects {k}, {}: {pairs:?}",
                k + 1
            );
            s.solve();
            assert_eq!(s.audit_links().stale, 0);
            let mut fresh = Solver::new(&last, settings).unwrap();
            fresh.solve();
            let d = difference(&s, &fresh, &last);
            assert!(d < 0.02, "objects {k}, {}: {d}", k + 1);
        }
        assert!(nested > 0, "no nested re-insertion was tried");
    }
}
