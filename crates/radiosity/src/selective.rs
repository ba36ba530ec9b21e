//! Selective gathering: a receiver gathers again only when something it gathers from has
//! changed enough since it last gathered.
//!
//! Gathering is linear in the sources' radiosities, and an interaction's contribution is
//! `K·B_s` with `K ≥ 0`: if every source of a receiver `r` is within a relative `δ` of the
//! value `r` last gathered, `r`'s gathered irradiance is within `δ` of what a new gather
//! would give. So each node keeps
//!
//! - as a **source**, a reference radiosity and the step of its last *significant change*:
//!   after every push–pull, an element whose coefficients moved by more than
//!   `δ (‖B_ref‖ + B_floor)` (channel sums) from its reference takes its current value as
//!   the new reference and is stamped; a cluster accumulates the drift `Σ A_p |ΔB_p|` of
//!   its surfaces (a bound on the change of its oriented intensity in every direction,
//!   `I(ω) = Σ B_p A_p cos_p / π`) and is stamped when the drift exceeds
//!   `δ (Σ A_p B_p + B_floor A)`;
//! - as a **receiver**, the step of its last gather, a fingerprint of its links (sources,
//!   coefficients, visibility) and what that gather produced: the irradiance coefficients
//!   of an element, or the deposits on every surface of a receiving cluster.
//!
//! A receiver whose links have the same fingerprint and whose sources were all stamped
//! before its last gather reuses its cached result; any other gathers afresh. Every
//! source is within `2δ` of the value its receivers used, so the iteration converges to
//! within about `2δ ρ/(1 − ρ)` of the full Gauss–Seidel solution; `δ` is
//! [`crate::Settings::regather`] times the residual tolerance (the tolerance itself by
//! default), the accuracy the stopping rule asks for anyway. With `regather = 0` only receivers whose sources did not
//! change at all (bit for bit) reuse their result, which is then exact.
//!
//! In the tail of a solve, and after a local change (a moved chair), most of the scene is
//! converged: its receivers keep their gathers, and an iteration costs one scan of the
//! links (the fingerprints) plus the receivers that really changed. [`crate::Solver::update`]
//! invalidates the receivers and sources whose geometry moved; the element arena's
//! compaction carries the per-element state along ([`GatherCache::remap_elements`]).
//!
//! The first updated solution after a change (the local pass of
//! [`crate::Solver::update`]) relaxes reuse to "the same links": its sources' change since
//! the last gather is the indirect light the next iterations bring. A cluster receiver
//! whose links the update changed in place (a moved lamp's few links into a room's
//! clusters) corrects its cached deposits by the difference of those links, with their
//! earlier versions kept by the update, instead of gathering all its links again.
//!
//! The cache is part of the solver's state and is saved in solution files, so that a
//! resumed solve reuses the same gathers as the saved one (bit-identical resumption).

use serde::{Deserialize, Serialize};

use crate::link::{Link, Node};

/// Irradiance coefficients of an element receiver (`h`, `h_lin`).
pub(crate) type Coefficients = [[f32; 3]; 3];

/// Per-node state of selective gathering (module documentation).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub(crate) struct GatherCache {
    /// Step counter: every batch of gathers happens at one step, every stamp after it at
    /// a later one. Starts at 1; a receiver gathered at 0 has never gathered.
    pub step: u64,
    /// Area-weighted mean of the leaves' channel-summed radiosity after the last
    /// iteration; the floor of the change test is a tenth of it.
    pub mean_b: f32,
    /// Next element uid (uids survive the arena's compaction; fingerprints use them).
    next_uid: u32,
    /// Per element: a stable id for fingerprints.
    uid: Vec<u32>,
    /// Per element: reference coefficients `[b₀, b₁, b₂]` of the change test.
    e_ref: Vec<Coefficients>,
    /// Per element: step of its last significant change as a source.
    pub e_changed: Vec<u64>,
    /// Per element: step of its last gather as a receiver (0: never).
    pub e_gathered: Vec<u64>,
    /// Per element: fingerprint of its links at that gather.
    pub e_fp: Vec<u64>,
    /// Per element: what that gather produced.
    pub e_h: Vec<Coefficients>,
    /// Per cluster: power `Σ A B` of its surfaces (channel sums), kept up to date.
    c_power: Vec<f32>,
    /// Per cluster: surface drift `Σ A |ΔB|` since its last stamp.
    c_drift: Vec<f32>,
    /// Per cluster: step of its last significant change as a source.
    pub c_changed: Vec<u64>,
    /// Per cluster: step of its last gather as a receiver (0: never).
    pub c_gathered: Vec<u64>,
    /// Per cluster: fingerprint of its links at that gather.
    pub c_fp: Vec<u64>,
    /// Per cluster: its deposits at that gather, one per surface of its slice of the
    /// packed surfaces (empty: none cached).
    pub c_h: Vec<Vec<[f32; 3]>>,
    /// Parent cluster of every cluster, then of every side (`u32::MAX`: none); derived.
    #[serde(skip)]
    parents: Vec<u32>,
    /// Reused stack of the element walks.
    #[serde(skip)]
    stack: Vec<u32>,
    /// Links gathered afresh since the counter was last reset (statistics).
    #[serde(skip)]
    pub fresh_links: usize,
}

/// Mixes one word into a fingerprint (multiply–rotate; not cryptographic, 64 bits).
#[inline]
pub(crate) fn mix(h: u64, x: u64) -> u64 {
    (h ^ x).wrapping_mul(0x9E37_79B9_7F4A_7C15).rotate_left(27)
}

const FP_SEED: u64 = 0x243F_6A88_85A3_08D3;

impl GatherCache {
    /// Brings the per-node arrays to the current arena sizes: new elements (appended by
    /// subdivision) get a uid, their current coefficients as reference, and count as
    /// changed and never gathered; clusters are set up once (`power` per cluster from
    /// its surfaces' current radiosity). An arena that shrank without
    /// [`GatherCache::remap_elements`] resets the element state.
    pub fn ensure(
        &mut self,
        elements: &[crate::element::Element],
        cluster_power: impl FnOnce() -> Vec<f32>,
        parents: impl FnOnce() -> Vec<u32>,
    ) {
        if self.step == 0 {
            self.step = 1;
        }
        if self.uid.len() > elements.len() {
            self.reset_elements();
        }
        for e in &elements[self.uid.len()..] {
            self.uid.push(self.next_uid);
            self.next_uid = self.next_uid.wrapping_add(1);
            self.e_ref.push(e.coefficients());
            self.e_changed.push(self.step);
            self.e_gathered.push(0);
            self.e_fp.push(0);
            self.e_h.push([[0.0; 3]; 3]);
        }
        if self.c_power.is_empty() {
            self.c_power = cluster_power();
            let n = self.c_power.len();
            self.c_drift = vec![0.0; n];
            self.c_changed = vec![self.step; n];
            self.c_gathered = vec![0; n];
            self.c_fp = vec![0; n];
            self.c_h = vec![Vec::new(); n];
        }
        if self.parents.is_empty() {
            self.parents = parents();
        }
    }

    /// Parent cluster of every cluster, then of every side (`u32::MAX`: none); empty
    /// before the first [`GatherCache::ensure`].
    pub fn parents(&self) -> &[u32] {
        &self.parents
    }

    /// The stable id of element `e` (it survives the arena's compaction); call
    /// [`GatherCache::ensure`] first.
    pub fn uid(&self, e: u32) -> u32 {
        self.uid[e as usize]
    }

    /// Forgets the per-element state (every element then counts as new).
    fn reset_elements(&mut self) {
        self.uid.clear();
        self.e_ref.clear();
        self.e_changed.clear();
        self.e_gathered.clear();
        self.e_fp.clear();
        self.e_h.clear();
    }

    /// After the element arena was compacted: `old_ids[i]` is the old id of new element
    /// `i`; every per-element entry follows its element.
    pub fn remap_elements(&mut self, old_ids: &[u32]) {
        if self.uid.is_empty() {
            return;
        }
        fn remap<T: Copy + Default>(v: &mut Vec<T>, old_ids: &[u32]) {
            *v = crate::element::follow_compaction(v, old_ids, T::default());
        }
        if old_ids.iter().any(|&o| o as usize >= self.uid.len()) {
            // Elements the cache never saw: start the element state afresh.
            self.reset_elements();
            return;
        }
        remap(&mut self.uid, old_ids);
        remap(&mut self.e_ref, old_ids);
        remap(&mut self.e_changed, old_ids);
        remap(&mut self.e_gathered, old_ids);
        remap(&mut self.e_fp, old_ids);
        remap(&mut self.e_h, old_ids);
    }

    /// After elements were inserted into the arena ([`crate::Solver::update`] adding
    /// objects): `old_ids[i]` is the old id of element `i`, [`crate::element::NONE`] for a
    /// new one — which gets a fresh uid and has never gathered, like an element created
    /// by refinement.
    pub fn insert_elements(&mut self, old_ids: &[u32], elements: &[crate::element::Element]) {
        if self.uid.is_empty() {
            return;
        }
        if old_ids
            .iter()
            .any(|&o| o != crate::element::NONE && o as usize >= self.uid.len())
        {
            self.reset_elements();
            return;
        }
        let mut uid = Vec::with_capacity(old_ids.len());
        let mut e_ref = Vec::with_capacity(old_ids.len());
        let mut e_changed = Vec::with_capacity(old_ids.len());
        let mut e_gathered = Vec::with_capacity(old_ids.len());
        let mut e_fp = Vec::with_capacity(old_ids.len());
        let mut e_h = Vec::with_capacity(old_ids.len());
        for (i, &o) in old_ids.iter().enumerate() {
            if o == crate::element::NONE {
                uid.push(self.next_uid);
                self.next_uid = self.next_uid.wrapping_add(1);
                e_ref.push(elements[i].coefficients());
                e_changed.push(self.step);
                e_gathered.push(0);
                e_fp.push(0);
                e_h.push([[0.0; 3]; 3]);
            } else {
                let o = o as usize;
                uid.push(self.uid[o]);
                e_ref.push(self.e_ref[o]);
                e_changed.push(self.e_changed[o]);
                e_gathered.push(self.e_gathered[o]);
                e_fp.push(self.e_fp[o]);
                e_h.push(self.e_h[o]);
            }
        }
        (
            self.uid,
            self.e_ref,
            self.e_changed,
            self.e_gathered,
            self.e_fp,
            self.e_h,
        ) = (uid, e_ref, e_changed, e_gathered, e_fp, e_h);
    }

    /// The cluster tree changed shape (clusters added): the per-cluster state starts
    /// afresh at the next [`GatherCache::ensure`] (every cluster receiver gathers once).
    pub fn clusters_changed(&mut self) {
        self.c_power.clear();
        self.parents.clear();
    }

    /// The fingerprint of a receiver's links and the newest stamp of their sources;
    /// `lin`: the solver's linear coefficients ([`crate::Solver::k_lin`]), with the
    /// linear basis.
    pub fn key(&self, links: &[Link], lin: Option<&[[f32; 8]]>) -> (u64, u64) {
        self.key_of(
            links
                .iter()
                .map(|l| (l, lin.and_then(|lin| lin.get(l.lin as usize)))),
        )
    }

    /// [`GatherCache::key`] of links given with their linear coefficients (`None`:
    /// constant basis, or none stored).
    pub fn key_of<'a>(
        &self,
        links: impl Iterator<Item = (&'a Link, Option<&'a [f32; 8]>)>,
    ) -> (u64, u64) {
        let mut fp = FP_SEED;
        let mut newest = 0u64;
        let mut n = 0u64;
        for (l, k_lin) in links {
            n += 1;
            let (src, changed) = match l.source {
                Node::Element(e) => (self.uid[e.0 as usize] as u64, self.e_changed[e.0 as usize]),
                Node::Cluster(c) => ((1 << 32) | c.0 as u64, self.c_changed[c.0 as usize]),
            };
            newest = newest.max(changed);
            fp = mix(fp, src);
            fp = mix(
                fp,
                ((l.k.to_bits() as u64) << 32) | l.visibility.to_bits() as u64,
            );
            if let Some(k) = k_lin {
                for p in k.chunks_exact(2) {
                    fp = mix(fp, ((p[0].to_bits() as u64) << 32) | p[1].to_bits() as u64);
                }
            }
        }
        fp = mix(fp, n);
        (fp.max(1), newest)
    }

    /// True when element receiver `r` may reuse its cached gather.
    pub fn element_valid(&self, r: u32, fp: u64, newest: u64) -> bool {
        let r = r as usize;
        let g = self.e_gathered[r];
        g != 0 && self.e_fp[r] == fp && newest <= g
    }

    /// True when element receiver `r` has a cached gather made over links of
    /// fingerprint `fp` (whatever its sources did since).
    pub fn element_same_links(&self, r: u32, fp: u64) -> bool {
        let r = r as usize;
        self.e_gathered[r] != 0 && self.e_fp[r] == fp
    }

    /// True when cluster receiver `c` may reuse its cached deposits.
    pub fn cluster_valid(&self, c: u32, fp: u64, newest: u64) -> bool {
        self.cluster_same_links(c, fp) && newest <= self.c_gathered[c as usize]
    }

    /// The fingerprint of cluster receiver `c`'s cached deposits (`None`: none cached).
    pub fn cluster_cached_fp(&self, c: u32) -> Option<u64> {
        let c = c as usize;
        (self.c_gathered[c] != 0 && !self.c_h[c].is_empty()).then_some(self.c_fp[c])
    }

    /// True when cluster receiver `c` has cached deposits made over links of
    /// fingerprint `fp` (whatever its sources did since).
    pub fn cluster_same_links(&self, c: u32, fp: u64) -> bool {
        let c = c as usize;
        self.c_gathered[c] != 0 && self.c_fp[c] == fp && !self.c_h[c].is_empty()
    }

    /// After a side's push–pull: stamps the elements of its quadtree (rooted at `root`)
    /// that changed significantly, and adds its root's change (`old` → `new`, area
    /// `area`) to the drift of its clusters.
    #[allow(clippy::too_many_arguments)]
    pub fn note_side(
        &mut self,
        elements: &[crate::element::Element],
        clusters: &[crate::cluster::Cluster],
        side: usize,
        root: u32,
        area: f32,
        old: [f32; 3],
        delta: f32,
    ) {
        let floor = 0.1 * self.mean_b;
        let step = self.step;
        let mut stack = std::mem::take(&mut self.stack);
        stack.clear();
        stack.push(root);
        while let Some(id) = stack.pop() {
            let e = &elements[id as usize];
            let cur = e.coefficients();
            let r = &mut self.e_ref[id as usize];
            let mut d = 0.0f32;
            for i in 0..3 {
                for c in 0..3 {
                    d += (cur[i][c] - r[i][c]).abs();
                }
            }
            let m: f32 = r[0].iter().map(|x| x.abs()).sum();
            if d > delta * (m + floor) {
                *r = cur;
                self.e_changed[id as usize] = step;
            }
            stack.extend(e.children());
        }
        self.stack = stack;
        let new = elements[root as usize].b;
        let (mut change, mut drift) = (0.0f32, 0.0f32);
        for c in 0..3 {
            change += new[c] - old[c];
            drift += (new[c] - old[c]).abs();
        }
        if drift == 0.0 {
            return;
        }
        let nc = clusters.len();
        let mut p = self.parents.get(nc + side).copied().unwrap_or(u32::MAX);
        while p != u32::MAX {
            let k = p as usize;
            self.c_power[k] += area * change;
            self.c_drift[k] += area * drift;
            if self.c_drift[k] > delta * (self.c_power[k].abs() + floor * clusters[k].area) {
                self.c_changed[k] = step;
                self.c_drift[k] = 0.0;
            }
            p = self.parents[k];
        }
    }

    /// A side's geometry changed (a move): its elements must gather again and count as
    /// changed sources, and so must every cluster above it (their boxes and surfaces
    /// changed). Call after [`GatherCache::ensure`].
    pub fn invalidate_side(
        &mut self,
        elements: &[crate::element::Element],
        clusters: usize,
        side: usize,
        root: u32,
    ) {
        debug_assert_eq!(self.uid.len(), elements.len(), "call ensure first");
        let step = self.step;
        let mut stack = std::mem::take(&mut self.stack);
        stack.clear();
        stack.push(root);
        while let Some(id) = stack.pop() {
            self.e_changed[id as usize] = step;
            self.e_gathered[id as usize] = 0;
            stack.extend(elements[id as usize].children());
        }
        self.stack = stack;
        let mut p = self
            .parents
            .get(clusters + side)
            .copied()
            .unwrap_or(u32::MAX);
        while p != u32::MAX {
            self.c_changed[p as usize] = step;
            self.c_gathered[p as usize] = 0;
            p = self.parents[p as usize];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::GatherCache;
    use crate::{Settings, Solver};

    fn scene(dx: f32) -> crate::Input {
        crate::test_scenes::panel_room(dx)
    }

    fn bits(s: &Solver) -> Vec<[u32; 3]> {
        s.elements
            .elements
            .iter()
            .map(|e| e.b.map(f32::to_bits))
            .collect()
    }

    /// The merge of appended links in `sort_links` gives the order of a full stable sort.
    #[test]
    fn sort_links_merge_matches_a_full_stable_sort() {
        let mut s = Solver::new(&scene(0.0), Settings::default()).unwrap();
        for _ in 0..3 {
            s.iterate();
        }
        let key = |l: &crate::link::Link, s: &Solver| {
            let side = match l.receiver {
                crate::link::Node::Cluster(_) => 0,
                crate::link::Node::Element(e) => s.elements.get(e).side + 1,
            };
            (side, l.receiver)
        };
        // Move every 13th link to the end (out of order), then sort.
        let n = s.links.len();
        assert!(n > 200, "{n}");
        let (mut keep, mut moved): (Vec<_>, Vec<_>) = (Vec::new(), Vec::new());
        for (i, l) in s.links.iter().enumerate() {
            if i % 13 == 5 {
                moved.push(*l);
            } else {
                keep.push(*l);
            }
        }
        moved.reverse();
        keep.extend(moved);
        let mut expected = keep.clone();
        expected.sort_by_key(|l| key(l, &s));
        s.links = keep;
        s.sort_links();
        assert_eq!(s.links, expected);
        for (side, &(a, b)) in s.order.side_ranges.iter().enumerate() {
            assert!(s.links[a as usize..b as usize]
                .iter()
                .all(|l| key(l, &s).0 == side as u32 + 1));
        }
    }

    /// The merge's galloping search finds the partition point a binary search does.
    #[test]
    fn galloping_from_the_end_finds_the_partition_point() {
        let mut s = Solver::new(&scene(0.0), Settings::default()).unwrap();
        s.iterate();
        s.drop_dead_links();
        s.sort_links();
        let keys = crate::sort::LinkKeys::new(&s);
        let links = &s.links;
        let n = links.len();
        let mut probes = 0;
        for end in [0, 1, 2, n / 3, n] {
            for j in (0..n).step_by(7).chain([0, n - 1]) {
                let t = keys.key(&links[j]);
                for t in [t - 1, t, t + 1] {
                    let pred = |l: &crate::link::Link| keys.key(l) <= t;
                    assert_eq!(
                        crate::sort::gallop_back(&links[..end], pred),
                        links[..end].partition_point(pred),
                        "end {end}, key {t}"
                    );
                    probes += 1;
                }
            }
        }
        assert!(probes > 100);
    }

    /// Links sorted apart at the end (`Solver::tail`, refinement's newest) are gathered
    /// like merged ones: the same radiosity, up to the order of the additions, as the
    /// same links in one sorted run, through iterations and a move.
    #[test]
    fn links_sorted_apart_gather_like_merged_ones() {
        let room = |dx: f32| crate::test_scenes::cluttered_panel_room(dx, 0.0);
        let solved = || {
            let mut s = Solver::new(&room(0.0), Settings::default()).unwrap();
            s.solve();
            // (Refinement's killed links waiting in place would make the next
            // iteration sort everything.)
            s.drop_dead_links();
            s.sort_links();
            s
        };
        let (mut apart, mut merged) = (solved(), solved());
        // Every 97th link moved to the end and sorted apart, and some of the cluster
        // receivers'.
        let (mut keep, mut moved) = (Vec::new(), Vec::new());
        let cluster_links = apart.order.cluster_links_end as usize;
        assert!(cluster_links > 10, "{cluster_links} cluster-receiver links");
        for (i, l) in apart.links.iter().enumerate() {
            if i % 97 == 7 || (i < cluster_links && i % 23 == 3) {
                moved.push(*l);
            } else {
                keep.push(*l);
            }
        }
        let p = keep.len();
        apart.links = keep;
        apart.sort_links();
        apart.links.extend(moved);
        apart.sort_refined(p);
        assert!(
            apart.order.tail.is_some(),
            "the moved links are sorted apart"
        );
        assert!(apart.links_in_gather_order());
        // The row sums see both runs.
        let (cached, plain) = (
            apart.direct_form_factor_sums_cached(),
            apart.direct_form_factor_sums(),
        );
        for (a, b) in cached.iter().zip(&plain) {
            assert!(
                (a - b).abs() <= 1e-5 * (1.0 + b.abs()),
                "row sum {a} vs {b}"
            );
        }
        let compare = |a: &Solver, b: &Solver, what: &str| {
            for p in 0..room(0.0).patches.len() {
                let (x, y) = (
                    a.patch_radiosity(p, false).unwrap(),
                    b.patch_radiosity(p, false).unwrap(),
                );
                for c in 0..3 {
                    assert!(
                        (x[c] - y[c]).abs() <= 1e-4 * y[c].abs().max(1.0),
                        "{what}, patch {p}: {x:?} vs {y:?}"
                    );
                }
            }
        };
        for k in 0..3 {
            apart.iterate();
            merged.iterate();
            assert!(apart.order.tail.is_some(), "iteration {k}: still apart");
            compare(&apart, &merged, &format!("iteration {k}"));
        }
        // A move merges everything (`sort_appended`), then both solve alike.
        apart.update(&room(0.2)).unwrap();
        merged.update(&room(0.2)).unwrap();
        assert!(apart.order.tail.is_none());
        apart.solve();
        merged.solve();
        compare(&apart, &merged, "after a move");
    }

    /// With `regather = 0` a reused gather is the gather that would have been done: the
    /// same bits as a solver whose cache is emptied before every iteration, through
    /// refinement and an update (a move), for both bases.
    #[test]
    fn exact_reuse_gives_the_same_bits_as_gathering_everything() {
        for basis in [crate::Basis::Constant, crate::Basis::Linear] {
            let settings = Settings {
                regather: 0.0,
                accuracy: 1e-3,
                basis,
                ..Settings::default()
            };
            let mut a = Solver::new(&scene(0.0), settings).unwrap();
            let mut b = Solver::new(&scene(0.0), settings).unwrap();
            let mut reused = 0;
            for step in 0..3 {
                if step > 0 {
                    let moved = scene(0.05 * step as f32);
                    a.update(&moved).unwrap();
                    b.update(&moved).unwrap();
                }
                for _ in 0..12 {
                    b.gather.cache = GatherCache::default();
                    let (ra, rb) = (a.iterate(), b.iterate());
                    assert_eq!(bits(&a), bits(&b), "{basis:?}, step {step}");
                    // (Killed links waiting in place count with their receivers' runs.)
                    assert_eq!(
                        rb.gathered,
                        b.links().len(),
                        "an empty cache gathers everything"
                    );
                    // (`gathered` counts the killed links waiting in runs too.)
                    reused += a.links().len() - ra.gathered;
                }
            }
            assert!(reused > 0, "{basis:?}: some gathers were reused");
        }
    }
}
