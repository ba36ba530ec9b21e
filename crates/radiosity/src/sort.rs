//! The links sorted by receiver (cluster receivers first, then by side) for the
//! Gauss–Seidel sweep, refinement's new links sorted apart, and the lazy dropping of
//! links killed by updates.

use crate::link::{Link, Node};
use crate::solver::Solver;
use crate::state::LinkRanges;

/// Killed links wait in place until they are more than one in this many links
/// ([`Solver::iterate`]).
pub(crate) const DEAD_LINKS_SHARE: usize = 64;

/// Refinement's new links stay sorted apart ([`Solver::sort_refined`]) while they are at
/// most this fraction (`1/TAIL_SHARE`) of the links.
pub(crate) const TAIL_SHARE: usize = 32;

impl Solver {
    /// Sorts links by receiver (cluster receivers first, then by side) and records each
    /// side's range, for the Gauss–Seidel sweep.
    pub(crate) fn sort_links(&mut self) {
        self.sort_links_after(None)
    }

    /// [`Solver::sort_links`], told that `links[..sorted]` already is in order (refinement
    /// keeps the surviving links in order and appends the new ones); `None`: found by a
    /// scan.
    pub(crate) fn sort_links_after(&mut self, sorted: Option<usize>) {
        self.changes.ends.clear();
        let keys = LinkKeys::new(self);
        let key = |l: &Link| keys.key(l);
        let n = self.links.len();
        let p = match sorted {
            Some(p) => {
                debug_assert!(self.links[..p.min(n)]
                    .windows(2)
                    .all(|w| key(&w[0]) <= key(&w[1])));
                p.min(n)
            }
            None => keys.sorted_prefix(&self.links),
        };
        if n - p > n / 8 {
            // A stable sort: keys with their positions, then one permutation (moving the
            // links once instead of at every merge level).
            self.links.sort_by_cached_key(key);
        } else if p < n {
            let mut tail = self.links.split_off(p);
            tail.sort_by_cached_key(key);
            self.links.extend_from_slice(&tail);
            // Refinement and updates keep the surviving links in order and append the
            // new ones: merge the sorted tail in from the back (the same order as a
            // stable sort of everything, in O(n)). Each tail link goes after the old
            // links with keys up to its own; the old links after it move up as a block.
            let mut i = p;
            for j in (0..tail.len()).rev() {
                let t = key(&tail[j]);
                let q = gallop_back(&self.links[..i], |l| key(l) <= t);
                self.links.copy_within(q..i, q + j + 1);
                self.links[q + j] = tail[j];
                i = q;
            }
        }
        (self.order.cluster_links_end, self.order.side_ranges) = keys.ranges(&self.links, 0, n);
        self.order.unsorted = false;
        self.order.tail = None;
    }

    /// After refinement appended `links[created_from..]` to sorted links (and to
    /// refinement's earlier links kept apart, [`Solver::tail`]): sorts those apart, with
    /// their own ranges, instead of merging them in — a merge moves every link after the
    /// first new one (office3: 41 MB for fifty splits). Once they are more than
    /// `1/TAIL_SHARE` of the links, everything is merged.
    pub(crate) fn sort_refined(&mut self, created_from: usize) {
        let n = self.links.len();
        let from = self
            .order
            .tail
            .as_ref()
            .map_or(created_from, |t| t.clusters.0 as usize)
            .min(created_from);
        if (n - from) * TAIL_SHARE > n {
            self.sort_links_after(Some(from));
            return;
        }
        self.changes.ends.clear();
        let keys = LinkKeys::new(self);
        self.links[from..].sort_by_key(|l| keys.key(l));
        let (cluster_end, sides) = keys.ranges(&self.links, from, n);
        self.order.tail = Some(LinkRanges {
            clusters: (from as u32, cluster_end),
            sides,
        });
    }

    /// The ranges of side `side`'s links: in the sweep order, then among refinement's
    /// newest ([`Solver::tail`]; empty when none).
    pub(crate) fn side_link_ranges(&self, side: usize) -> [(usize, usize); 2] {
        let (a, b) = self.order.side_ranges[side];
        let (c, d) = self
            .order
            .tail
            .as_ref()
            .and_then(|t| t.sides.get(side).copied())
            .unwrap_or((0, 0));
        [(a as usize, b as usize), (c as usize, d as usize)]
    }

    /// After an update killed links in place ([`Link::dead`]) and appended `links[p..]`:
    /// sorts only those and returns their ranges; the ranges of the sorted prefix
    /// `links[..p]` in `side_ranges` still stand. The links stay out of order (two
    /// sorted runs) until the next iteration merges them ([`Solver::iterate`]): the
    /// first updated solution gathers both runs ([`Solver::gather_and_push_pull_local`])
    /// instead of moving every link once more.
    ///
    /// Refinement's links kept apart ([`Solver::tail`]) join them (the sorted prefix
    /// keeps its positions). After an earlier update whose links are not merged yet,
    /// everything is sorted instead.
    pub(crate) fn sort_appended(&mut self, p: usize) -> LinkRanges {
        let n = self.links.len();
        if self.order.unsorted {
            self.sort_links_after(None);
            return LinkRanges::default();
        }
        let p = self
            .order
            .tail
            .take()
            .map_or(p, |t| t.clusters.0 as usize)
            .min(p);
        let keys = LinkKeys::new(self);
        self.links[p..].sort_by_key(|l| keys.key(l));
        if self.changes.ends.len() == n {
            for i in p..n {
                self.changes.ends[i] = self.links[i].ends();
            }
        }
        let (cluster_end, sides) = keys.ranges(&self.links, p, n);
        self.order.unsorted = p < n || self.order.dead > 0;
        LinkRanges {
            clusters: (p as u32, cluster_end),
            sides,
        }
    }

    /// Makes [`Solver::ends`] valid (a parallel pass over the links when it is not).
    pub(crate) fn refresh_ends(&mut self) {
        use rayon::prelude::*;
        if self.changes.ends.len() != self.links.len() {
            // With room for the links an update appends (`Solver::update` extends both
            // arrays: without it, a copy of the million ends each time).
            let n = self.links.len();
            let mut ends = Vec::with_capacity(n + n / 16 + 1024);
            ends.par_extend(self.links.par_iter().with_min_len(4096).map(Link::ends));
            self.changes.ends = ends;
        }
    }

    /// True when the links are in the order of the Gauss–Seidel sweep and every side's
    /// recorded range is where its links are — refinement's newest, when sorted apart
    /// (`Solver::tail`), in their own run with their own ranges (a check for tests; a
    /// pass over the links).
    #[doc(hidden)]
    pub fn links_in_gather_order(&self) -> bool {
        let keys = LinkKeys::new(self);
        let n = self.links.len();
        let from = self
            .order
            .tail
            .as_ref()
            .map_or(n, |t| t.clusters.0 as usize);
        let sorted = |links: &[Link]| links.windows(2).all(|w| keys.key(&w[0]) <= keys.key(&w[1]));
        let tail_ok = self.order.tail.as_ref().is_none_or(|t| {
            from <= n && {
                let (cluster_end, sides) = keys.ranges(&self.links, from, n);
                t.clusters.1 == cluster_end && t.sides == sides
            }
        });
        sorted(&self.links[..from])
            && sorted(&self.links[from..])
            && tail_ok
            && !self.order.unsorted
            && keys.ranges(&self.links, 0, from)
                == (self.order.cluster_links_end, self.order.side_ranges.clone())
    }

    /// Drops the links killed in place ([`Link::dead`]: by an update, or split by
    /// refinement), keeping the others' order; returns how many.
    pub(crate) fn drop_dead_links(&mut self) -> usize {
        let n = std::mem::take(&mut self.order.dead);
        if n > 0 {
            self.links.retain(|l| !l.dead);
            self.collect_k_lin();
        }
        n
    }
}

/// The partition point of `links` (sorted: `pred` holds on a prefix) by galloping
/// from the end: a merge's next insertion point is near its last one, so a few probes
/// near the end replace a binary search over everything (a cache miss per level).
pub(crate) fn gallop_back(links: &[Link], pred: impl Fn(&Link) -> bool) -> usize {
    // Invariant: `pred` fails on `links[hi..]`.
    let mut hi = links.len();
    let mut step = 1usize;
    while hi > 0 {
        if pred(&links[hi - 1]) {
            return hi;
        }
        let lo = hi.saturating_sub(step);
        if !pred(&links[lo]) {
            hi = lo;
            step *= 2;
        } else {
            // The point is in `lo + 1..hi`.
            return lo + 1 + links[lo + 1..hi].partition_point(&pred);
        }
    }
    0
}

/// The order of the links for the Gauss–Seidel sweep: by side (cluster receivers
/// first), then by receiver (runs of one receiver for the parallel gather), packed in
/// one integer ordered as `(side + 1, Node)`.
pub(crate) struct LinkKeys {
    /// Every element's side + 1 (the keys are read a few times per link).
    side1: Vec<u32>,
    sides: usize,
}

impl LinkKeys {
    pub(crate) fn new(s: &Solver) -> LinkKeys {
        LinkKeys {
            side1: s.elements.elements.iter().map(|e| e.side + 1).collect(),
            sides: s.sides.len(),
        }
    }

    #[inline]
    pub(crate) fn key(&self, l: &Link) -> u64 {
        self.receiver_key(l.receiver)
    }

    /// The length of the longest prefix of `links` in key order.
    fn sorted_prefix(&self, links: &[Link]) -> usize {
        let n = links.len();
        let mut p = 1.min(n);
        while p < n && self.key(&links[p - 1]) <= self.key(&links[p]) {
            p += 1;
        }
        p
    }

    /// The key of every link into `receiver`.
    #[inline]
    pub(crate) fn receiver_key(&self, receiver: Node) -> u64 {
        match receiver {
            Node::Cluster(c) => (1u64 << 32) | c.0 as u64,
            Node::Element(e) => ((self.side1[e.0 as usize] as u64) << 33) | e.0 as u64,
        }
    }

    /// The end of the cluster-receiver links and every side's range in the sorted
    /// `links[lo..hi]` (absolute positions), by galloping from one range to the next (a
    /// side has a few dozen links: the probes stay near, instead of a pass over every
    /// link).
    fn ranges(&self, links: &[Link], lo: usize, hi: usize) -> (u32, Vec<(u32, u32)>) {
        let side_of = |l: &Link| (self.key(l) >> 33) as u32;
        let end_of = |from: usize, side: u32| -> usize {
            // First position at or after `from` whose side exceeds `side`.
            let mut step = 1usize;
            let mut lo = from;
            while lo + step <= hi && side_of(&links[lo + step - 1]) <= side {
                lo += step;
                step *= 2;
            }
            let end = (lo + step).min(hi);
            lo + links[lo..end].partition_point(|l| side_of(l) <= side)
        };
        let cluster_end = end_of(lo, 0);
        let mut ranges = vec![(0u32, 0u32); self.sides];
        let mut i = cluster_end;
        while i < hi {
            let side = side_of(&links[i]);
            let j = end_of(i, side);
            ranges[(side - 1) as usize] = (i as u32, j as u32);
            i = j;
        }
        (cluster_end as u32, ranges)
    }
}
