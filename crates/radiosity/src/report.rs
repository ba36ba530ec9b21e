//! What the solver reports: per iteration, the power balance and the wall time of its
//! phases; counts of the hierarchy.

use serde::Serialize;

/// Power bookkeeping of one iteration, lumens per channel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct EnergyBalance {
    /// Self-emitted power of surfaces plus the flux of point lights.
    pub emitted: [f64; 3],
    /// Power leaving all surfaces at the start of the iteration, `Σ A·B`.
    pub leaving_before: [f64; 3],
    /// Power arriving at all surfaces during the gather, `Σ A·H` at the leaves.
    pub received: [f64; 3],
    /// Part of `received` reflected, `Σ A·ρ·H`.
    pub reflected: [f64; 3],
    /// Part of `received` absorbed, `Σ A·(1 − ρ)·H`.
    pub absorbed: [f64; 3],
    /// `received / (leaving_before + light flux)`, max over channels. With
    /// [`crate::Method::Jacobi`] it is 1 in a closed environment, less in an open one, and
    /// above 1 the transport created energy. With Gauss–Seidel, sides gather power
    /// reflected earlier in the same sweep, so it exceeds 1 by design.
    pub transfer_ratio: f64,
}

/// What one iteration did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct IterationReport {
    /// 1-based iteration number.
    pub iteration: usize,
    /// Relative L1 change of leaf radiosity, `Σ A|ΔB| / Σ A·B` (all channels).
    pub residual: f32,
    /// Links refined (split) during this iteration's lazy refinement.
    pub refined: usize,
    /// Links above the oracle's threshold that could be split but were deferred by the
    /// per-iteration budget ([`Settings::max_splits_per_iteration`]). Links whose split end is at
    /// the minimum area are accepted, never pending.
    pub pending: usize,
    /// Links after refinement.
    pub links: usize,
    /// Elements after refinement.
    pub elements: usize,
    /// Shadow rays cast so far.
    pub rays: u64,
    /// Leaves whose reflected row sum exceeded [`ROW_SUM_LIMIT`] and was capped.
    pub clamped: usize,
    /// Power balance.
    pub energy: EnergyBalance,
    /// Links folded back into their parents at the start of this iteration (after a
    /// [`Solver::update`], [`crate::UpdateReport::links_folded`]).
    pub folded: usize,
    /// Moved objects re-inserted in the cluster hierarchy at the start of this iteration
    /// (they had left their clusters, [`crate::Solver::update`]).
    #[serde(default)]
    pub reinserted: Reinserted,
    /// Links gathered afresh; the others' receivers reused their last gather, their
    /// sources having changed by less than [`Settings::regather`] × the tolerance
    /// ([`crate::selective`]). Killed links waiting in place ([`Link::dead`]) count with
    /// their receivers' runs, so this may exceed `links`.
    pub gathered: usize,
    /// Links re-evaluated at the start of this iteration: those from non-emitting
    /// sources whose shaft meets a box an update moved an object through (the update
    /// itself re-evaluates the links that carry direct light, [`crate::UpdateReport`]).
    pub reevaluated: usize,
    /// Where the time went (wall clock).
    #[serde(skip)]
    pub timings: IterationTimings,
}

impl IterationReport {
    /// The stopping rule of [`Solver::solve`]: the residual is below `tolerance` and no
    /// link is pending (deferred by the refinement budget).
    ///
    /// The refinement runs before the gather and examines every link it creates in the
    /// same call, so after it every link satisfies the oracle, and the iteration then
    /// gathers over the new links: its residual already contains the effect of its
    /// splits on the receivers. Requiring no split at all ran the tail of office3 on for
    /// dozens of iterations that each split 1–9 links whose source had crept past the
    /// re-examination threshold (each changing the solution by about 1e-6); requiring at
    /// most `tolerance × links` splits (the rule before) still kept an office3 update
    /// iterating twice more after its residual was below tolerance.
    pub fn meets_stopping_rule(&self, tolerance: f32) -> bool {
        self.residual < tolerance && self.pending == 0
    }
}

/// Wall time of the phases of one [`Solver::iterate`], milliseconds (not part of the
/// solution: not saved, and never what makes two reports differ).
#[derive(Clone, Copy, Debug, Default, Serialize, serde::Deserialize)]
pub struct IterationTimings {
    /// Folding the links an update left too fine, and compacting the elements.
    pub fold: f32,
    /// The oracle and the link splits (with their form factors and shadow rays).
    pub refine: f32,
    /// Sorting the links by receiver.
    pub sort: f32,
    /// The row-sum guard (`ROW_SUM_LIMIT`).
    pub rows: f32,
    /// Gathering, push–pull, residual and energy balance.
    pub gather: f32,
}

impl PartialEq for IterationTimings {
    /// Always true: timings measure the run, not the solution, so a resumed solve's
    /// reports equal the saved ones ([`IterationReport`] derives its equality).
    fn eq(&self, _: &IterationTimings) -> bool {
        true
    }
}

/// Counts describing the current hierarchy.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Stats {
    /// Sides (one per face of each input polygon; two-sided polygons count twice),
    /// with the tombstones of objects removed by updates not yet dropped.
    pub sides: usize,
    /// Elements (all quadtree nodes).
    pub elements: usize,
    /// Leaf elements.
    pub leaves: usize,
    /// Clusters.
    pub clusters: usize,
    /// Surface and cluster links.
    pub links: usize,
    /// Links of which one end is a cluster.
    pub cluster_links: usize,
    /// Point-light links.
    pub light_links: usize,
    /// Iterations done.
    pub iterations: usize,
    /// Shadow rays cast.
    pub rays: u64,
}

/// What the re-insertion of moved objects did at the start of an iteration
/// ([`IterationReport::reinserted`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, serde::Deserialize)]
pub struct Reinserted {
    /// Clusters of moved objects re-inserted.
    pub clusters: usize,
    /// Links that took over their share of their old ancestors' links.
    pub links: usize,
}
