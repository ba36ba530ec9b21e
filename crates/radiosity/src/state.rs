//! The state each stage of the solver owns, as plain data. [`crate::Solver`] holds the
//! model (sides, element quadtrees, clusters, links, lights) and one of each of these;
//! the stages (`refine`, `gather`, `pushpull`, `rows`, `update`, `reinsert`, …) are
//! `impl Solver` blocks that work on the model and on their own state. What a solution
//! file keeps of them is listed in `solution` (its format does not follow this layout).

use crate::element::follow_compaction;
use crate::link::Ends;
use crate::moved_boxes::MovedBoxes;
use crate::quadrature::GaussLegendre;
use crate::row_cache::RowCache;
use crate::selective::GatherCache;
use crate::surfaces::Surfaces;

/// Where the links lie in [`crate::Solver`]'s link array (the sorting stage: links are
/// sorted by receiver, [`crate::Solver::sort_links`]).
#[derive(Clone, Debug, Default)]
pub(crate) struct LinkOrder {
    /// Per side, the range of its element receivers' links (sorted by receiver side);
    /// clusters' links come first, before `cluster_links_end` (refinement's newest links
    /// may be sorted apart after them, `tail`).
    pub side_ranges: Vec<(u32, u32)>,
    /// End of the links with a cluster receiver.
    pub cluster_links_end: u32,
    /// Refinement's newest links, sorted apart at the end of the links instead of merged
    /// into the sweep order ([`crate::Solver::sort_refined`]): their ranges
    /// (`clusters.0` is where they start). The gathers read both runs. (Links an update,
    /// a fold or the dropping of killed links moved are merged in: sorted apart too,
    /// their receivers' cached gathers would not survive to the next update, whose first
    /// solution gathers a tail afresh.)
    pub tail: Option<LinkRanges>,
    /// An update appended links out of order ([`crate::Solver::sort_appended`]): the next
    /// iteration sorts them in.
    pub unsorted: bool,
    /// Links killed in place by an update ([`crate::link::Link::dead`]), dropped by the
    /// next iteration.
    pub dead: usize,
}

/// Where the links of each receiver lie in a run of links sorted by receiver.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub(crate) struct LinkRanges {
    /// The links with a cluster receiver, `[start, end)`.
    pub clusters: (u32, u32),
    /// Per side, its element receivers' links `[start, end)` (empty: none).
    pub sides: Vec<(u32, u32)>,
}

/// The Gauss–Legendre rules of the form factors ([`crate::Settings`]'s orders).
#[derive(Clone, Debug)]
pub(crate) struct Rules {
    /// Over the receiver (`receiver_order`² nodes).
    pub receiver: GaussLegendre,
    /// Over the source, for shadow rays (`visibility_order`² nodes).
    pub source: GaussLegendre,
    /// Outer rule for near element pairs (`near_order`).
    pub near: GaussLegendre,
}

impl Rules {
    /// The rules of `settings`.
    pub fn new(settings: &crate::Settings) -> Rules {
        Rules {
            receiver: GaussLegendre::new(settings.receiver_order),
            source: GaussLegendre::new(settings.visibility_order),
            near: GaussLegendre::new(settings.near_order),
        }
    }
}

/// What the refinement oracle remembers between iterations (`refine`).
#[derive(Clone, Debug, Default)]
pub(crate) struct RefineState {
    /// The radiosities below which the oracle accepted every link from a source.
    pub checked: Checked,
    /// Refinement stopped at [`crate::Settings::max_links`] (warned once per change).
    pub link_limit_hit: bool,
}

/// Per element and per cluster: a radiosity (max channel; for a cluster its emitted
/// power `Σ B A`) at or below which the oracle accepted every non-stale link from it
/// (`refine`). Empty: unknown, every link is examined. Saved, so that a resumed solve
/// examines the same links.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub(crate) struct Checked {
    /// Per element.
    pub elements: Vec<f32>,
    /// Per cluster.
    pub clusters: Vec<f32>,
}

impl Checked {
    /// Forgets every source: the oracle examines every link again.
    pub fn clear(&mut self) {
        self.elements.clear();
        self.clusters.clear();
    }

    /// The elements were renumbered (`old_ids[i]`: the old id of element `i`, `NONE` for a
    /// new one, which is examined in full): the per-element levels follow.
    pub fn follow_elements(&mut self, old_ids: &[u32]) {
        if !self.elements.is_empty() {
            self.elements = follow_compaction(&self.elements, old_ids, 0.0);
        }
    }

    /// The cluster tree has `n` clusters now (new ones appended): they are examined in full.
    pub fn grow_clusters(&mut self, n: usize) {
        if !self.clusters.is_empty() {
            self.clusters.resize(n, 0.0);
        }
    }
}

/// The row-sum guard ([`crate::ROW_SUM_LIMIT`], `rows`).
#[derive(Clone, Debug, Default)]
pub(crate) struct RowGuard {
    /// Per element, the factor applied to a leaf's irradiance: `LIMIT/(ρ ΣK)` where its
    /// reflected row sum exceeds [`crate::ROW_SUM_LIMIT`], else 1 (empty: all 1).
    pub scale: Vec<f32>,
    /// How old `scale` is.
    pub age: RowScaleAge,
    /// The row sums' cluster parts per receiver run.
    pub cache: RowCache,
}

impl RowGuard {
    /// The elements were renumbered (`old_ids[i]`: the old id of element `i`, `NONE` for a
    /// new one, which is not capped): the per-element scales and cached sums follow.
    pub fn follow_elements(&mut self, old_ids: &[u32]) {
        self.cache.remap_elements(old_ids);
        if !self.scale.is_empty() {
            self.scale = follow_compaction(&self.scale, old_ids, 1.0);
        }
    }
}

/// How much changed since [`RowGuard::scale`] was last computed from all links.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct RowScaleAge {
    /// Iterations since.
    pub iterations: u32,
    /// Links refined, re-evaluated, created or removed since.
    pub links_changed: usize,
    /// Leaves it capped then.
    pub capped: usize,
}

/// What the gather keeps between iterations (`gather`, `selective`, `pushpull`).
#[derive(Clone, Debug, Default)]
pub(crate) struct GatherState {
    /// The side roots packed for the oriented transfer, in the clusters' side order;
    /// rebuilt at the start of every gather.
    pub surfaces: Surfaces,
    /// Per side, its position in `surfaces`.
    pub surface_of_side: Vec<u32>,
    /// Per cluster, `Σ B A` per channel ([`crate::Solver::refresh_cluster_power`]).
    pub cluster_power: Vec<[f32; 3]>,
    /// Selective gathering: what each receiver last gathered and when each source last
    /// changed (`selective`). Saved, so that a resumed solve reuses the same gathers.
    pub cache: GatherCache,
    /// Every element's irradiance `h` is the sum of its links' gathers (after a full
    /// gather, and kept by an update's first solution by differences, `delta`); false
    /// while links changed since (refinement, an update gathered otherwise).
    pub h_gathered: bool,
}

/// What updates leave for the next iterations (`update`, `fold`, `reinsert`).
#[derive(Clone, Debug, Default)]
pub(crate) struct Changes {
    /// [`crate::Solver::update`] changed links: the next iteration folds the sibling
    /// groups of the stale links before refining and compacts the elements after.
    pub fold_pending: bool,
    /// Boxes moved by updates whose links from non-emitting sources the next iteration
    /// examines (`update`, step 4).
    pub deferred_moves: Vec<MovedBoxes>,
    /// Clusters of moved objects to re-insert in the hierarchy at the start of the next
    /// iteration (`reinsert`).
    pub reinsert_pending: Vec<u32>,
    /// Per link, its packed ends ([`crate::link::Ends`]), for the scans of an update;
    /// valid when it is as long as the links. Rebuilt when a solver that has seen an
    /// update converges (else by the next update), kept up to date by the update itself,
    /// cleared by everything else that changes links.
    pub ends: Vec<Ends>,
}

/// What the users see ([`crate::Solver::set_view_importance`]): not saved.
#[derive(Clone, Debug, Default)]
pub(crate) struct ViewImportance {
    /// Per side, in [0, 1]; empty: none.
    pub per_side: Vec<f32>,
    /// Gauss–Seidel order of the sides (by decreasing importance); empty: side order.
    pub sweep_order: Vec<u32>,
}
