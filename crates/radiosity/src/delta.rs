//! The first updated solution by differences (Drettakis & Sillion 1997 §4.3,
//! "the modified links are gathered"): after an update, the irradiance every receiver
//! holds from its last gather is corrected by the links the update changed —
//!
//! `h_r ← h_r + Σ_changed (K'_rs − K_rs) B_s`
//!
//! (Eq. (9) of the gather per link; `K` before the update, `K'` after; a removed link has
//! `K' = 0`, a created one `K = 0`; a cluster receiver's deposits on each of its surfaces
//! likewise) — instead of gathering again every link of every side the change reaches
//! (after office3's desk lamp moves, 23k changed links against the ~400k links of the
//! 18.6k sides it lights). The sources' radiosity is the current one on both sides of
//! the difference: the change of the unchanged links' sources since their gather is the
//! indirect light the next iterations bring, as in the gathering pass
//! ([`Solver::gather_and_push_pull_local`]).
//!
//! Valid while every element's `h` is the sum of its links' gathers
//! ([`Solver::h_gathered`]): after a full gather, and after a pass by differences
//! (which applies every difference, on the sides it pushes and pulls or not). Sides
//! whose geometry, material, hidden state or point-light links changed are gathered in
//! full instead (`Deltas::full`).

use rayon::prelude::*;

use crate::cluster::ClusterId;
use crate::link::{Link, Node};
use crate::selective::Coefficients;
use crate::solver::Solver;
use crate::update::scan::{Before, LinkScan, EMITS, INSIDE, MIXED};

#[cfg(test)]
thread_local! {
    /// Tests: no differences — the first updated solution gathers its sides again.
    pub(crate) static GATHERED_FIRST_UPDATE: std::cell::Cell<bool> =
        const { std::cell::Cell::new(false) };
}

/// Tests: the first updated solution gathers ([`GATHERED_FIRST_UPDATE`]).
pub(crate) fn gathered_first_update() -> bool {
    #[cfg(test)]
    return GATHERED_FIRST_UPDATE.with(|e| e.get());
    #[cfg(not(test))]
    false
}

/// An update's changes to the links, for [`Solver::link_differences`].
pub(crate) struct Deltas {
    /// The links the update changed in place or removed, as they were (position, link,
    /// linear coefficients), in link order.
    pub before: Vec<Before>,
    /// The same links after the update (removed: killed, [`Link::dead`]), in the same
    /// order.
    pub now: Vec<Link>,
    /// The links the update created.
    pub new: Vec<Link>,
    /// Per side: gathered in full, not by differences (moved, uncovered, newly hidden,
    /// its material or its point-light links changed).
    pub full: Vec<bool>,
    /// The old shares of the changed links with a moved end ([`Solver::old_shares`]).
    pub old: OldShares,
}

/// The shares of the links an update is about to change whose transfer reads the
/// moved geometry, taken before it moves ([`Solver::old_shares`]): a cluster end's
/// transfer is computed from its surfaces as they are, not stored, so the share a link
/// from a moved luminaire's cluster left in a receiver's `h` cannot be computed again
/// once the luminaire moved. By link position, increasing.
#[derive(Default)]
pub(crate) struct OldShares {
    positions: Vec<u32>,
    shares: Vec<Share>,
}

/// One link's share of its receiver's irradiance.
enum Share {
    /// An element receiver's coefficients.
    Element(Coefficients),
    /// A cluster receiver's deposits on each of its packed surfaces.
    Cluster(Vec<[f32; 3]>),
}

impl OldShares {
    fn get(&self, position: u32) -> Option<&Share> {
        let k = self.positions.binary_search(&position).ok()?;
        Some(&self.shares[k])
    }
}

/// The differences of [`Deltas`] on the receivers outside the full sides, computed
/// before anything is pushed and pulled ([`Solver::apply_differences`]).
pub(crate) struct Differences {
    /// Per element receiver, in order of the changes.
    elements: Vec<(u32, Coefficients)>,
    /// Per cluster receiver: the first of its packed surfaces and the deposits' change
    /// on each.
    clusters: Vec<(usize, Vec<[f32; 3]>)>,
}

impl Solver {
    /// Before the sides of `scan` move (nothing else changed yet): the shares of
    /// the links the update will remove or change in place whose transfer reads the
    /// moved geometry — a cluster end with a moved surface inside, and either a source
    /// inside a moved node (removed) or a mixed end and an emitting source (evaluated
    /// again) — into receivers outside the moved nodes ([`OldShares`]). Element-to-
    /// element links keep their coefficients: their old share is computed afterwards.
    pub(crate) fn old_shares(&mut self, scan: &LinkScan) -> OldShares {
        if self.gather.surfaces.len() != self.clusters.side_order.len() {
            self.refresh_surfaces();
        }
        let ne = self.elements.len();
        let class = &scan.class;
        let positions: Vec<u32> = scan
            .candidates
            .par_iter()
            .with_min_len(4096)
            .copied()
            .filter(|&i| {
                let (rs, ss) = crate::link::slots(self.changes.ends[i as usize], ne);
                let (r, s) = (class[rs], class[ss]);
                r & INSIDE == 0
                    && (rs >= ne || ss >= ne)
                    && (s & INSIDE != 0 || ((r | s) & MIXED != 0 && s & EMITS != 0))
            })
            .collect();
        let linear = self.settings.basis == crate::Basis::Linear;
        let shares = positions
            .par_iter()
            .with_min_len(64)
            .map(|&i| {
                let l = &self.links[i as usize];
                match l.receiver {
                    Node::Element(_) => {
                        let mut h = [[0.0f32; 3]; 3];
                        let k = linear.then(|| self.k_lin(l));
                        self.gather_link(l, k.as_ref(), &mut h);
                        Share::Element(h)
                    }
                    Node::Cluster(c) => {
                        let d =
                            self.cluster_deposits_of(c, std::iter::once(l), &self.gather.surfaces);
                        Share::Cluster(
                            (0..d[0].len())
                                .map(|j| [d[0][j], d[1][j], d[2][j]])
                                .collect(),
                        )
                    }
                }
            })
            .collect();
        OldShares { positions, shares }
    }

    /// The differences the changed links make to their receivers' irradiance
    /// (module docs), with the current radiosity of the sources and the current packed
    /// surfaces ([`Solver::refresh_surfaces`]); in parallel, deterministic.
    pub(crate) fn link_differences(&self, d: &Deltas) -> Differences {
        let linear = self.settings.basis == crate::Basis::Linear;
        let full = |n: Node| match n {
            Node::Element(e) => d.full[self.elements.get(e).side as usize],
            Node::Cluster(_) => false,
        };
        // (old, new) pairs — changed in place, removed (new killed, its ends kept),
        // created (no old) — into receivers outside the full sides.
        let pairs: Vec<(Option<usize>, &Link)> = (0..d.before.len())
            .map(|i| (Some(i), &d.now[i]))
            .chain(d.new.iter().map(|l| (None, l)))
            .filter(|(_, l)| !full(l.receiver))
            .collect();
        let elements: Vec<(u32, Coefficients)> = pairs
            .par_iter()
            .with_min_len(256)
            .filter_map(|&(old, l)| {
                let Node::Element(r) = l.receiver else {
                    return None;
                };
                let mut h = [[0.0f32; 3]; 3];
                if let Some(i) = old {
                    let Before {
                        at,
                        link: old,
                        k_lin,
                    } = &d.before[i];
                    match d.old.get(*at) {
                        Some(Share::Element(share)) => h = *share,
                        _ => {
                            let k = linear.then(|| k_lin.unwrap_or([0.0; 8]));
                            self.gather_link(old, k.as_ref(), &mut h);
                        }
                    }
                    for row in &mut h {
                        for x in row {
                            *x = -*x;
                        }
                    }
                }
                let k = linear.then(|| self.k_lin(l));
                self.gather_link(l, k.as_ref(), &mut h);
                Some((r.0, h))
            })
            .collect();
        // Cluster receivers: grouped by cluster (stable: in order of the changes).
        let mut into_clusters: Vec<(u32, usize)> = pairs
            .iter()
            .enumerate()
            .filter_map(|(k, (_, l))| match l.receiver {
                Node::Cluster(c) => Some((c.0, k)),
                Node::Element(_) => None,
            })
            .collect();
        into_clusters.sort_by_key(|x| x.0);
        let groups: Vec<&[(u32, usize)]> = into_clusters.chunk_by(|a, b| a.0 == b.0).collect();
        let clusters: Vec<(usize, Vec<[f32; 3]>)> = groups
            .par_iter()
            .map(|group| {
                let c = ClusterId(group[0].0);
                let olds = group
                    .iter()
                    .filter_map(|&(_, k)| pairs[k].0.map(|i| &d.before[i]));
                // Those taken before the move, the others computed now.
                let (taken, now): (Vec<&Before>, Vec<&Before>) =
                    olds.partition(|b| d.old.get(b.at).is_some());
                let old =
                    self.cluster_deposits_of(c, now.iter().map(|b| &b.link), &self.gather.surfaces);
                let news = group.iter().map(|&(_, k)| pairs[k].1);
                let new = self.cluster_deposits_of(c, news, &self.gather.surfaces);
                let lo = self.clusters.clusters[c.0 as usize].sides.0 as usize;
                let mut change: Vec<[f32; 3]> = (0..old[0].len())
                    .map(|j| [0, 1, 2].map(|ch| new[ch][j] - old[ch][j]))
                    .collect();
                for b in taken {
                    if let Some(Share::Cluster(share)) = d.old.get(b.at) {
                        for (x, s) in change.iter_mut().zip(share) {
                            for ch in 0..3 {
                                x[ch] -= s[ch];
                            }
                        }
                    }
                }
                (lo, change)
            })
            .collect();
        Differences { elements, clusters }
    }

    /// Adds [`Solver::link_differences`] to the receivers outside the `full` sides (a
    /// cluster's deposits on their side roots); an irradiance below zero by round-off
    /// is clamped.
    pub(crate) fn apply_differences(&mut self, diff: Differences, full: &[bool]) {
        for (r, h) in diff.elements {
            let e = &mut self.elements.elements[r as usize];
            for c in 0..3 {
                e.h[c] = (e.h[c] + h[0][c]).max(0.0);
                e.h_lin[0][c] += h[1][c];
                e.h_lin[1][c] += h[2][c];
            }
        }
        for (lo, change) in diff.clusters {
            for (j, dh) in change.iter().enumerate() {
                let side = self.clusters.side_order[lo + j] as usize;
                if full[side] {
                    continue;
                }
                let e = &mut self.elements.elements[self.gather.surfaces.id(lo + j) as usize];
                for c in 0..3 {
                    e.h[c] = (e.h[c] + dh[c]).max(0.0);
                }
            }
        }
    }
}
