//! The row sums of the transport operator (`ΣK` per leaf, the row-sum guard of
//! [`crate::ROW_SUM_LIMIT`]), with the cluster links' part cached per receiver run.
//!
//! A cluster link's form factor to each receiving surface is its oriented transfer of a
//! unit radiosity ([`Solver::cluster_transfer_surfaces`]): a sum over every surface of
//! both ends, the expensive part of the row sums (office3: 266k cluster links, 21M
//! surface terms). It depends on the links of a receiver (their ends and visibility)
//! and on the geometry of their ends only, so each receiver run keeps what it gave with a
//! fingerprint of those: after an update moved a chair, or after a few hundred splits,
//! the runs whose fingerprint is unchanged reuse their sums and only the others are
//! transferred again. The geometry enters the fingerprint through epochs, bumped by
//! [`Solver::update`] for every side that moved or changed its hiding and every cluster
//! holding one. The sums are the same, bit for bit, whether a run's are reused or made
//! again: they are made in link order either way and added in run order.

use rayon::prelude::*;

use crate::element::ElementId;
use crate::error::Warning;
use crate::link::{Link, Node};
use crate::selective::mix;
use crate::solver::Solver;
use crate::state::RowScaleAge;

impl Solver {
    /// A node's code and geometry epoch, one word for the fingerprints; an element by
    /// its stable id ([`crate::selective::GatherCache::uid`]: the sums survive the
    /// arena's compaction).
    fn row_word(&self, n: Node) -> u64 {
        let (epoch, code) = match n {
            Node::Element(e) => {
                let side = self.elements.get(e).side as usize;
                let epoch = self.rows.cache.side_epoch.get(side).copied().unwrap_or(0);
                (
                    epoch,
                    self.gather.cache.uid(e.0) & !crate::link::CLUSTER_BIT,
                )
            }
            Node::Cluster(c) => (
                self.rows
                    .cache
                    .cluster_epoch
                    .get(c.0 as usize)
                    .copied()
                    .unwrap_or(0),
                n.code(),
            ),
        };
        ((epoch as u64) << 32) | code as u64
    }

    /// The fingerprint of the `links` into `receiver`: their ends' codes and epochs,
    /// their visibility (never 0).
    fn row_fingerprint<'a>(&self, receiver: Node, links: impl Iterator<Item = &'a Link>) -> u64 {
        let mut fp = mix(0x243F_6A88_85A3_08D3, self.row_word(receiver));
        for l in links {
            fp = mix(fp, self.row_word(l.source));
            fp = mix(fp, l.visibility.to_bits() as u64);
        }
        fp.max(1)
    }

    /// Per element, the sum of the form factors of the links it receives directly
    /// (element links' `K`; a cluster link's deposit for a unit source radiosity, cached
    /// per receiver run: module docs). The same values as
    /// [`Solver::direct_form_factor_sums`] up to the order of the additions.
    pub(crate) fn direct_form_factor_sums_cached(&mut self) -> Vec<f32> {
        // Stable element ids for the fingerprints.
        self.ensure_gather_cache();
        let n = self.elements.len();
        let nc = self.clusters.clusters.len();
        let mut cache = std::mem::take(&mut self.rows.cache);
        if self.order.unsorted {
            // A receiver's links may be in two runs: nothing reused (each run's sums are
            // stored and added at once).
            cache.forget();
        }
        cache.c_fp.resize(nc, 0);
        cache.c_k.resize(nc, Vec::new());
        cache.e_fp.resize(n, 0);
        cache.e_k.resize(n, 0.0);
        self.rows.cache = cache;
        let unit = self.unit_surfaces();
        // Sorted links: the cluster receivers' runs first, then the element receivers'
        // (else every run anywhere).
        let cle = if self.order.unsorted {
            0
        } else {
            (self.order.cluster_links_end as usize).min(self.links.len())
        };
        let cluster_runs: Vec<(u32, u32)> = if self.order.unsorted {
            crate::gather::receiver_runs(&self.links, 0, self.links.len())
                .into_iter()
                .filter(|&(a, _)| matches!(self.links[a as usize].receiver, Node::Cluster(_)))
                .collect()
        } else {
            self.cluster_receiver_runs()
        };
        // One pass over the element receivers' links: element links summed in link
        // order, the positions of those from clusters kept, grouped by receiver.
        let mut k = vec![0.0f32; n];
        let mut from_clusters: Vec<(u32, u32)> = Vec::new();
        let mut at: Vec<u32> = Vec::new();
        for (i, l) in self.links.iter().enumerate().skip(cle) {
            match (l.receiver, l.source) {
                (Node::Element(r), Node::Element(_)) => k[r.0 as usize] += l.k,
                (Node::Element(r), Node::Cluster(_)) if !l.dead => {
                    let same = at
                        .last()
                        .is_some_and(|&j| self.links[j as usize].receiver == l.receiver);
                    if !same {
                        from_clusters.push((r.0, at.len() as u32));
                    }
                    at.push(i as u32);
                }
                _ => {}
            }
        }
        let groups: Vec<(u32, &[u32])> = (0..from_clusters.len())
            .map(|g| {
                let (r, a) = from_clusters[g];
                let b = from_clusters.get(g + 1).map_or(at.len() as u32, |x| x.1);
                (r, &at[a as usize..b as usize])
            })
            .collect();
        let cache = &self.rows.cache;
        // Per cluster run: its fingerprint and, when it changed, fresh deposits.
        let cluster_sums: Vec<(u32, u64, Option<Vec<f32>>)> = cluster_runs
            .par_iter()
            .with_min_len(16)
            .filter_map(|&(a, b)| {
                let run = &self.links[a as usize..b as usize];
                let Node::Cluster(c) = run[0].receiver else {
                    return None;
                };
                let (lo, hi) = self.clusters.clusters[c.0 as usize].sides;
                let fp = self.row_fingerprint(run[0].receiver, run.iter());
                let j = c.0 as usize;
                if cache.c_fp[j] == fp && cache.c_k[j].len() == (hi - lo) as usize {
                    return Some((c.0, fp, None));
                }
                let mut acc = vec![0.0f32; (hi - lo) as usize];
                for l in run.iter().filter(|l| !l.dead) {
                    self.cluster_transfer_packed(l, &unit, true, |j, _, h| acc[j] += h[0]);
                }
                Some((c.0, fp, Some(acc)))
            })
            .collect();
        // Per element receiver with links from clusters: the same for their sum.
        let element_sums: Vec<(u32, u64, Option<f32>)> = groups
            .par_iter()
            .with_min_len(16)
            .map(|&(r, at)| {
                let links = at.iter().map(|&i| &self.links[i as usize]);
                let fp = self.row_fingerprint(Node::Element(ElementId(r)), links.clone());
                if cache.e_fp[r as usize] == fp {
                    return (r, fp, None);
                }
                let mut k = 0.0f32;
                for l in links {
                    self.cluster_transfer_packed(l, &unit, true, |_, _, h| k += h[0]);
                }
                (r, fp, Some(k))
            })
            .collect();
        // The cluster links' sums, run by run, then the element receivers'; the fresh
        // ones are cached after all are added (a receiver with links in both sorted runs,
        // `Solver::tail`, reads its cache before either is stored).
        for (c, _, fresh) in &cluster_sums {
            let c = *c as usize;
            let lo = self.clusters.clusters[c].sides.0 as usize;
            for (j, x) in fresh
                .as_ref()
                .unwrap_or(&self.rows.cache.c_k[c])
                .iter()
                .enumerate()
            {
                k[unit.id(lo + j) as usize] += x;
            }
        }
        for &(r, _, fresh) in &element_sums {
            k[r as usize] += fresh.unwrap_or(self.rows.cache.e_k[r as usize]);
        }
        for (c, fp, fresh) in cluster_sums {
            if let Some(acc) = fresh {
                self.rows.cache.c_fp[c as usize] = fp;
                self.rows.cache.c_k[c as usize] = acc;
            }
        }
        for (r, fp, fresh) in element_sums {
            if let Some(x) = fresh {
                self.rows.cache.e_fp[r as usize] = fp;
                self.rows.cache.e_k[r as usize] = x;
            }
        }
        k
    }
}

/// Stability guard: a leaf whose reflected row sum `ρ ΣK` exceeds this gets its
/// irradiance scaled down to it.
///
/// Physically `ΣK ≤ 1` at every point (the hemisphere is seen once), so `ρ ΣK < 1` and
/// the iteration contracts. Estimated rows exceed that in two ways: visibility measured
/// with a few shadow rays between elements that are at the minimum area and therefore
/// never refined — in practice tiny polygons of interpenetrating objects (office3's chair
/// tubes and their rings: element links alone sum to 1.8) — and the oriented (α)
/// transfer of cluster links near such geometry, which treats a cluster as a point.
/// A row with `ρ ΣK > 1` makes the iteration diverge (office3 did, slowly). Capping
/// every row with `ΣK > 1.01` at `ρ ΣK ≤` this bounds the ∞-norm of the transport
/// operator below 1 (rows with `ΣK ≤ 1.01` have `ρ ΣK < 1` for `ρ ≤ 0.99`, as the
/// importers clamp it), so Jacobi
/// and Gauss–Seidel converge whatever the geometry; rows of sound geometry (`ΣK ≤ 1.01`)
/// are never touched. Counted in [`IterationReport::clamped`]
/// and [`Warning::RowSumClamped`].
pub const ROW_SUM_LIMIT: f32 = 0.98;

impl Solver {
    /// Per element: for a leaf, the sum of the form factors of the links that reach it
    /// and its ancestors (`ΣK` of its row of the transport operator; a cluster link
    /// counts with its oriented transfer of a unit radiosity); 0 for inner elements. Energy conservation needs `ΣK ≤ 1` up to
    /// the kernel error: a larger value means some area is seen twice (a geometry or
    /// visibility bug) and `ρ ΣK > 1` makes the iteration diverge.
    pub fn leaf_form_factor_sums(&self) -> Vec<f32> {
        // A cluster link's form factor to each receiving surface is its deposit for a
        // unit source radiosity.
        self.leaf_sums(self.direct_form_factor_sums())
    }

    /// The leaves' row sums from every element's direct sums `k`.
    pub(crate) fn leaf_sums(&self, mut k: Vec<f32>) -> Vec<f32> {
        let els = &self.elements.elements;
        // Parents come before children in the arena: accumulate top-down.
        for i in 0..els.len() {
            let p = els[i].parent;
            if p != crate::element::NONE {
                k[i] += k[p as usize];
            }
        }
        for (i, e) in els.iter().enumerate() {
            if !e.is_leaf() {
                k[i] = 0.0;
            }
        }
        k
    }

    /// Recomputes `row_scale` after refinement; returns the number of leaves capped.
    ///
    /// Row sums depend on the links only (not on radiosity), and a full recomputation
    /// visits every cluster link's receiving surfaces: it is redone when more than 1 % of
    /// the links were refined since the last one, or every 8 iterations. In between, new
    /// elements inherit their parent's scale.
    pub(crate) fn update_row_scale(&mut self, refined: usize) -> usize {
        let age = self.rows.age;
        let changed = age.links_changed + refined;
        let fresh =
            !self.rows.scale.is_empty() && age.iterations < 8 && changed * 100 <= self.links.len();
        if fresh {
            for i in self.rows.scale.len()..self.elements.len() {
                let p = self.elements.elements[i].parent as usize;
                let inherited = self.rows.scale.get(p).copied().unwrap_or(1.0);
                self.rows.scale.push(inherited);
            }
            self.rows.age = RowScaleAge {
                iterations: age.iterations + 1,
                links_changed: changed,
                capped: age.capped,
            };
            return age.capped;
        }
        // The cluster links' part cached per receiver run (`rows`): after an update or a
        // few hundred splits most runs reuse theirs.
        let direct = self.direct_form_factor_sums_cached();
        let sums = self.leaf_sums(direct);
        let (mut n, mut worst) = (0usize, 0.0f32);
        self.rows.scale.clear();
        for (k, e) in sums.iter().zip(&self.elements.elements) {
            let rho = self.sides[e.side as usize].rho;
            let rk = k * rho[0].max(rho[1]).max(rho[2]);
            // Only unphysical rows (ΣK above 1 beyond the kernel error) are capped: a
            // sound row with a very high ρ still contracts.
            self.rows.scale.push(if rk > ROW_SUM_LIMIT && *k > 1.01 {
                n += 1;
                worst = worst.max(*k);
                ROW_SUM_LIMIT / rk
            } else {
                1.0
            });
        }
        if n > 0 {
            self.warnings
                .retain(|w| !matches!(w, Warning::RowSumClamped { .. }));
            self.warnings
                .push(Warning::RowSumClamped { leaves: n, worst });
        }
        self.rows.age = RowScaleAge {
            iterations: 0,
            links_changed: 0,
            capped: n,
        };
        n
    }
}

#[cfg(test)]
mod tests {
    use crate::test_scenes::cluttered_panel_room;
    use crate::{Settings, Solver};

    /// The cached sums against sums made afresh (bit for bit) and against the uncached
    /// computation (up to the order of the additions).
    fn check(s: &mut Solver, what: &str) -> (usize, usize) {
        let e_before = s.rows.cache.e_fp.clone();
        let cached = s.direct_form_factor_sums_cached();
        let reused = s.rows.cache.c_fp.iter().filter(|&&f| f != 0).count();
        let e_reused = (s.rows.cache.e_fp.iter().zip(&e_before))
            .filter(|&(a, b)| a == b && *a != 0)
            .count();
        s.rows.cache.forget();
        let fresh = s.direct_form_factor_sums_cached();
        assert_eq!(cached, fresh, "{what}: reused sums differ from fresh ones");
        let plain = s.direct_form_factor_sums();
        for (a, b) in fresh.iter().zip(&plain) {
            assert!(
                (a - b).abs() <= 1e-5 * (1.0 + b.abs()),
                "{what}: {a} vs {b}"
            );
        }
        (reused, e_reused)
    }

    #[test]
    fn cached_row_sums_follow_moves_and_refinement() {
        let room = |dx: f32| cluttered_panel_room(dx, 0.0);
        let mut s = Solver::new(&room(0.0), Settings::default()).unwrap();
        s.solve();
        assert!(check(&mut s, "solved").0 > 0);
        // A panel pair moves: the runs with an end in it, or in a cluster holding it,
        // are summed again (a stale epoch would reuse a sum of the old geometry); the
        // iteration after it compacts the element arena, and the element receivers'
        // sums follow their elements.
        for (k, dx) in [0.4f32, 0.9, 0.2].iter().enumerate() {
            s.direct_form_factor_sums_cached();
            s.update(&room(*dx)).unwrap();
            check(&mut s, &format!("move {k}"));
            s.iterate();
            let (_, e_reused) = check(&mut s, &format!("move {k}, iterated"));
            assert!(
                e_reused > 0,
                "move {k}: no element receiver's sum was reused"
            );
        }
    }

    /// The per-element sums follow a compaction of the arena; elements the cache never
    /// held (created since) have none.
    #[test]
    fn row_sums_follow_a_compaction() {
        let mut c = crate::row_cache::RowCache {
            e_fp: vec![10, 11, 12, 13],
            e_k: vec![0.5, 1.5, 2.5, 3.5],
            ..Default::default()
        };
        c.remap_elements(&[0, 2, 3]);
        assert_eq!(
            (c.e_fp.clone(), c.e_k.clone()),
            (vec![10, 12, 13], vec![0.5, 2.5, 3.5])
        );
        c.remap_elements(&[2, 5]);
        assert_eq!((c.e_fp, c.e_k), (vec![13, 0], vec![3.5, 0.0]));
    }
}
