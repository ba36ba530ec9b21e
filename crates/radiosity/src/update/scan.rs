//! The classes of the link ends an update scans for (inside a moved node, mixed,
//! emitting), and the links as they were before the update changed them.

use rayon::prelude::*;

use crate::cluster::ClusterId;
use crate::link::{slots, Link, DEAD_ENDS};
use crate::solver::Solver;

/// The class bits of a node ([`Solver::scan_link_ends`]): inside a moved node (every
/// surface of it moved), mixed (some), its surfaces include an emitter.
pub(crate) const INSIDE: u8 = 1;
pub(crate) const MIXED: u8 = 2;
pub(crate) const EMITS: u8 = 4;

/// The links an update has something to do with, found from the node classes alone
/// (before anything moves, [`Solver::scan_link_ends`]).
pub(crate) struct LinkScan {
    /// Per node ([`Solver::node_slot`]): [`INSIDE`], [`MIXED`], [`EMITS`].
    pub class: Vec<u8>,
    /// The positions of the links with an end inside or mixed or an emitting source (a
    /// tenth of office3's after a desk lamp moved), increasing.
    pub candidates: Vec<u32>,
}

/// A link as it was before an update changed it in place (removed it, or re-evaluated
/// it with a different result): its position, the link and its linear coefficients
/// (with the linear basis). The first updated solution corrects a cluster receiver's
/// cached deposits by these ([`Solver::gather_and_push_pull_local`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Before {
    /// Its position in the links.
    pub at: u32,
    /// The link as it was.
    pub link: Link,
    /// Its linear coefficients then (linear basis).
    pub k_lin: Option<[f32; 8]>,
}

impl Solver {
    /// The node classes for the sides flagged `moved` and the links with something to
    /// do ([`LinkScan`]): a tight loop over the packed ends (through a call per link,
    /// twice as long).
    pub(crate) fn scan_link_ends(&mut self, moved: &[bool]) -> LinkScan {
        self.refresh_ends();
        let count = self.count_sides(moved);
        let emits = self.emitting_nodes();
        let class: Vec<u8> = (self.elements.elements.iter())
            .map(|e| if moved[e.side as usize] { INSIDE } else { 0 })
            .chain(count.iter().enumerate().map(|(c, &m)| {
                let t = self.clusters.sides_of(ClusterId(c as u32)).len() as u32;
                match m {
                    0 => 0,
                    m if m == t => INSIDE,
                    _ => MIXED,
                }
            }))
            .zip(&emits)
            .map(|(place, &emits)| place | if emits { EMITS } else { 0 })
            .collect();
        let n_elements = self.elements.len();
        let may_change = |e: crate::link::Ends| {
            if e == DEAD_ENDS {
                return false;
            }
            let (rs, ss) = slots(e, n_elements);
            (class[rs] | class[ss]) & (INSIDE | MIXED) != 0 || class[ss] & EMITS != 0
        };
        const SCAN: usize = 1 << 14;
        let candidates: Vec<u32> = self
            .changes
            .ends
            .par_chunks(SCAN)
            .enumerate()
            .flat_map_iter(|(k, chunk)| {
                let may_change = &may_change;
                chunk
                    .iter()
                    .enumerate()
                    .filter(move |&(_, &e)| may_change(e))
                    .map(move |(j, _)| (k * SCAN + j) as u32)
            })
            .collect();
        LinkScan { class, candidates }
    }

    /// Per cluster, how many of its sides have `flag` set: a cluster's sides are one
    /// run of the packed side order, so the count is a difference of prefix sums over
    /// that order, O(clusters + sides) in one sequential pass (no walk over the
    /// clusters' children and the elements they name).
    pub(crate) fn count_sides(&self, flag: &[bool]) -> Vec<u32> {
        let order = &self.clusters.side_order;
        let mut prefix = Vec::with_capacity(order.len() + 1);
        let mut sum = 0u32;
        prefix.push(0);
        for &s in order {
            sum += flag[s as usize] as u32;
            prefix.push(sum);
        }
        self.clusters
            .clusters
            .iter()
            .map(|c| prefix[c.sides.1 as usize] - prefix[c.sides.0 as usize])
            .collect()
    }

    /// Per side: it emits (`E > 0` in some channel).
    pub(crate) fn emitting_sides(&self) -> Vec<bool> {
        self.sides
            .iter()
            .map(|s| s.e.iter().any(|&e| e > 0.0))
            .collect()
    }

    /// Per node (`node_slot` order): its surfaces include an emitter (`E > 0`).
    pub(crate) fn emitting_nodes(&self) -> Vec<bool> {
        let side_emits = self.emitting_sides();
        let in_cluster = self.count_sides(&side_emits);
        self.elements
            .elements
            .iter()
            .map(|e| side_emits[e.side as usize])
            .chain(in_cluster.iter().map(|&k| k > 0))
            .collect()
    }
}
