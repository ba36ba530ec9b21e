//! The hierarchical solver: refine → gather → push–pull, iterated until the residual and
//! the link errors are within tolerance (Figure 9 of the paper; [HSA91]).

use glam::Vec3;
use serde::Serialize;

use crate::cluster::{ClusterId, ClusterTree, SideInfo};
use crate::element::{Element, ElementId, ElementSet};
use crate::error::{Error, Warning};
use crate::form_factor::{
    form_factor_polygon_polygon, form_factor_polygon_polygon_linear, FormFactorEstimate,
};
use crate::input::{Input, PointLight, Side};
use crate::link::{LightLink, Link, Node};
use crate::params::{Basis, Settings};
use crate::quadrature::PolygonNodes;
use crate::state::{
    Changes, GatherState, LinkOrder, LinkRanges, RefineState, RowGuard, RowScaleAge, Rules,
    ViewImportance,
};
use crate::visibility::Visibility;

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
    /// (they had left their clusters, [`crate::Solver::update`]), and the links that
    /// took over their share of their old ancestors' links.
    #[serde(default)]
    pub reinserted: (usize, usize),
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

/// A hierarchical radiosity solution in progress: the model (sides, element quadtrees,
/// clusters, links, lights, the BVH) and the state each stage of the solver owns
/// ([`crate::state`]).
pub struct Solver {
    pub(crate) settings: Settings,
    pub(crate) lights: Vec<PointLight>,
    pub(crate) sides: Vec<Side>,
    pub(crate) side_info: Vec<SideInfo>,
    pub(crate) side_of_input: Vec<[u32; 2]>,
    pub(crate) elements: ElementSet,
    pub(crate) clusters: ClusterTree,
    pub(crate) links: Vec<Link>,
    /// Linear basis: the element links' coefficients other than `K_00`, by
    /// [`Link::lin`] (an arena: a link re-evaluated writes its slot again, a new one takes
    /// a new slot, and [`Solver::collect_k_lin`] drops the slots of links gone).
    pub(crate) link_lin: Vec<[f32; 8]>,
    pub(crate) light_links: Vec<LightLink>,
    /// Where the links lie (sorted by receiver).
    pub(crate) order: LinkOrder,
    pub(crate) visibility: Visibility,
    pub(crate) rules: Rules,
    /// Emitted power Φ (max over channels), lm.
    pub(crate) phi: f32,
    /// Reference radiosity of the radiosity norm: the largest self-emitted exitance, or
    /// the lights' flux spread over the whole surface if larger.
    pub(crate) b_ref: f32,
    pub(crate) min_area: f32,
    pub(crate) rays: u64,
    pub(crate) iterations: usize,
    pub(crate) warnings: Vec<Warning>,
    pub(crate) reports: Vec<IterationReport>,
    /// Elements are never split deeper than this.
    pub(crate) max_depth: u8,
    /// The last iteration met the stopping rule and nothing changed since.
    pub(crate) settled: bool,
    /// Reports recorded before the last change (the iteration limit of
    /// [`Solver::run`] counts from there).
    pub(crate) iterations_at_change: usize,
    /// Per side: hidden under a polygon stacked on it ([`Visibility::hidden`]); such a
    /// side gets no element links (every ray from or to it is blocked). Made from the
    /// visibility, like it not stored.
    pub(crate) hidden: Vec<bool>,
    /// Per side: a tombstone, its object removed by an update ([`crate::structural`]);
    /// empty: none.
    pub(crate) removed: Vec<bool>,
    /// The refinement oracle's memory.
    pub(crate) refine: RefineState,
    /// The row-sum guard.
    pub(crate) rows: RowGuard,
    /// What the gather keeps between iterations.
    pub(crate) gather: GatherState,
    /// What updates leave for the next iterations.
    pub(crate) changes: Changes,
    /// What the users see.
    pub(crate) view: ViewImportance,
}

/// Killed links wait in place until they are more than one in this many links
/// ([`Solver::iterate`]).
const DEAD_LINKS_SHARE: usize = 64;

/// The oracle looks again at the accepted links of a source once its radiosity (or a
/// cluster's power) has grown by this factor since they were accepted. A link's error is
/// proportional to its source's radiosity, so an accepted link stays within this factor of
/// the threshold; links whose sources did not brighten are not re-examined at every
/// iteration (issue #3: the tail iterations of office3 re-ran the oracle on all 960k
/// links to split a few hundred).
pub const RECHECK_GROWTH: f32 = 1.05;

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

/// Refinement's new links stay sorted apart ([`Solver::sort_refined`]) while they are at
/// most this fraction (`1/TAIL_SHARE`) of the links.
pub(crate) const TAIL_SHARE: usize = 32;

/// The emitted power Φ (max over channels, lm) and the reference radiosity of the
/// radiosity norm (the largest self-emitted exitance, or the lights' flux spread over the
/// whole surface if larger).
/// For every side of `new`, a side of `old` with the same polygon — the same vertices,
/// bit for bit, in the same order (so the same face of a two-sided polygon) — each used
/// once ([`Solver::warm_start`] after objects were added or removed).
fn same_polygons(old: &[Side], new: &[Side]) -> Vec<Option<usize>> {
    let key = |s: &Side| -> Vec<u32> {
        s.polygon
            .verts()
            .iter()
            .flat_map(|v| v.to_array())
            .map(f32::to_bits)
            .collect()
    };
    let mut by_polygon: std::collections::HashMap<Vec<u32>, Vec<usize>> =
        std::collections::HashMap::with_capacity(old.len());
    // Reversed, so that popping takes the first of equal polygons.
    for (k, s) in old.iter().enumerate().rev() {
        by_polygon.entry(key(s)).or_default().push(k);
    }
    new.iter()
        .map(|s| by_polygon.get_mut(&key(s)).and_then(Vec::pop))
        .collect()
}

pub(crate) fn references(sides: &[Side], removed: &[bool], lights: &[PointLight]) -> (f32, f32) {
    let live = |k: usize| !removed.get(k).copied().unwrap_or(false);
    let total_area: f32 = (sides.iter().enumerate())
        .filter(|&(k, _)| live(k))
        .map(|(_, s)| s.polygon.area)
        .sum();
    let mut emitted = [0.0f64; 3];
    for s in sides {
        for (c, em) in emitted.iter_mut().enumerate() {
            *em += (s.e[c] * s.polygon.area) as f64;
        }
    }
    for l in lights {
        for (c, em) in emitted.iter_mut().enumerate() {
            *em += l.flux[c] as f64;
        }
    }
    let phi = emitted.iter().copied().fold(0.0, f64::max) as f32;
    let e_max = sides.iter().flat_map(|s| s.e).fold(0.0f32, f32::max);
    let light_flux = lights.iter().flat_map(|l| l.flux).fold(0.0f32, f32::max);
    (
        phi,
        e_max.max(light_flux / total_area.max(f32::MIN_POSITIVE)),
    )
}

impl Solver {
    /// Validates the input and builds the element roots, the BVH, the cluster hierarchy
    /// and the initial links (the root cluster's self-link when clustering).
    pub fn new(input: &Input, settings: Settings) -> Result<Solver, Error> {
        settings.check()?;
        let v = input.validate()?;
        let mut elements = ElementSet::default();
        let mut side_info = Vec::with_capacity(v.sides.len());
        let mut side_of_input = vec![[u32::MAX; 2]; input.patches.len()];
        for (i, s) in v.sides.iter().enumerate() {
            let root = elements.push_root(s.polygon, i as u32, s.e);
            let slot = &mut side_of_input[s.input as usize];
            if slot[0] == u32::MAX {
                slot[0] = i as u32;
            } else {
                slot[1] = i as u32;
            }
            side_info.push(SideInfo {
                bounds: s.polygon.aabb(),
                area: s.polygon.area,
                rho: s.rho,
                object: s.object,
                root,
            });
        }
        let (phi, b_ref) = references(&v.sides, &[], &input.point_lights);
        let total_area: f32 = v.sides.iter().map(|s| s.polygon.area).sum();
        let clusters = if settings.clustering {
            ClusterTree::build(&side_info)
        } else {
            ClusterTree::default()
        };
        let mut s = Solver {
            settings,
            lights: input.point_lights.clone(),
            visibility: Visibility::new(
                &v.prims,
                &input
                    .patches
                    .iter()
                    .map(|p| p.two_sided)
                    .collect::<Vec<_>>(),
            ),
            sides: v.sides,
            side_info,
            side_of_input,
            elements,
            clusters,
            links: Vec::new(),
            link_lin: Vec::new(),
            light_links: Vec::new(),
            order: LinkOrder::default(),
            rules: Rules::new(&settings),
            phi,
            b_ref,
            min_area: (settings.min_area_fraction * total_area).min(settings.min_area_max),
            rays: 0,
            iterations: 0,
            warnings: v.warnings,
            reports: Vec::new(),
            max_depth: 30,
            settled: false,
            iterations_at_change: 0,
            hidden: Vec::new(),
            removed: Vec::new(),
            refine: RefineState::default(),
            rows: RowGuard::default(),
            gather: GatherState::default(),
            changes: Changes::default(),
            view: ViewImportance::default(),
        };
        s.hidden = s.find_hidden_sides();
        if phi > 0.0 {
            s.initial_links();
        }
        Ok(s)
    }

    fn initial_links(&mut self) {
        let mut new = Vec::new();
        if self.settings.clustering {
            if let Some(Node::Cluster(c)) = self.clusters.root {
                new.push(Link::new(Node::Cluster(c), Node::Cluster(c)));
            }
        } else {
            let n = self.sides.len() as u32;
            for r in 0..n {
                for s in 0..n {
                    self.push_candidate(
                        &mut new,
                        Node::Element(ElementId(r)),
                        Node::Element(ElementId(s)),
                    );
                }
            }
        }
        self.links = self.evaluate_new(new);
        let mut ll = Vec::new();
        for (li, l) in self.lights.iter().enumerate() {
            for (si, s) in self.sides.iter().enumerate() {
                if !self.hidden[si]
                    && s.polygon.normal.dot(l.position - s.polygon.vertices[0]) > 0.0
                {
                    ll.push(LightLink {
                        light: li as u32,
                        receiver: ElementId(si as u32),
                        k: 0.0,
                        error: 0.0,
                        k_lin: [0.0; 2],
                    });
                }
            }
        }
        self.light_links = self.evaluate_light_links(ll);
        self.sort_links();
    }

    /// Evaluates the coefficients of new links (in parallel; the result does not depend on
    /// the thread count) and drops element links that carry nothing.
    pub(crate) fn evaluate_new(&mut self, new: Vec<Link>) -> Vec<Link> {
        self.evaluate_new_with(new, true)
    }

    /// [`Solver::evaluate_new`]; without `cluster_visibility` the visibility of cluster
    /// links is left unmeasured (`NaN`) for [`Solver::measure_cluster_visibility`]: the
    /// refinement decides cluster links without it (their error is a bound over every
    /// visibility), so only the links it keeps need their shadow rays.
    pub(crate) fn evaluate_new_with(
        &mut self,
        mut new: Vec<Link>,
        cluster_visibility: bool,
    ) -> Vec<Link> {
        use rayon::prelude::*;
        let est: Vec<Option<(FormFactorEstimate, [f32; 8])>> = new
            .par_iter()
            .with_min_len(8)
            .map(|l| match (l.receiver, l.source) {
                (Node::Element(r), Node::Element(s)) => Some(self.element_form_factor(r, s)),
                _ => None,
            })
            .collect();
        // Cluster links: visibility between the two ends from shadow rays between up to
        // 4 × 4 surface centroids, stored once (they carry no other precomputed term).
        let cluster_vis: Vec<(f32, u32)> = new
            .par_iter()
            .with_min_len(8)
            .map(|l| {
                if l.is_element_link() || !self.settings.shadows {
                    (1.0, 0)
                } else if !cluster_visibility {
                    (f32::NAN, 0)
                } else {
                    self.cluster_visibility(l)
                }
            })
            .collect();
        for (l, &(v, rays)) in new.iter_mut().zip(&cluster_vis) {
            if !l.is_element_link() {
                l.visibility = v;
                l.visibility_uncertainty = v.min(1.0 - v);
                self.rays += rays as u64;
            }
        }
        for (l, e) in new.iter_mut().zip(&est) {
            if let Some((e, _)) = e {
                l.k = e.f;
                l.visibility = e.visibility;
                l.visibility_uncertainty = e.visibility_uncertainty;
                l.error = e.error;
                l.error_source = e.error_source;
                self.rays += e.rays as u64;
            }
        }
        let mut kept = Vec::with_capacity(new.len());
        for (mut l, e) in new.into_iter().zip(est) {
            if e.is_none() || l.k > 0.0 || l.error > 0.0 || l.error_source > 0.0 {
                if let Some((_, k_lin)) = e {
                    self.store_k_lin(&mut l, k_lin);
                }
                kept.push(l);
            }
        }
        kept
    }

    /// The linear-basis coefficients of element link `l` other than `K_00`
    /// (`K_01, K_02, K_10, K_11, K_12, K_20, K_21, K_22`, normalised like [`Link::k`]);
    /// all zero with the constant basis and for cluster links.
    pub fn k_lin(&self, l: &Link) -> [f32; 8] {
        self.link_lin
            .get(l.lin as usize)
            .copied()
            .unwrap_or([0.0; 8])
    }

    /// The linear coefficients stored for `l` (`None`: all zero, none stored).
    pub(crate) fn stored_k_lin(&self, l: &Link) -> Option<&[f32; 8]> {
        self.link_lin.get(l.lin as usize)
    }

    /// Slots of the linear coefficients' arena, live and left behind (a test of
    /// [`Solver::collect_k_lin`]: memory follows the links).
    #[doc(hidden)]
    pub fn k_lin_slots(&self) -> usize {
        self.link_lin.len()
    }

    /// Stores the linear coefficients of `l` (in its slot, or a new one; none while they
    /// are all zero).
    pub(crate) fn store_k_lin(&mut self, l: &mut Link, k_lin: [f32; 8]) {
        match self.link_lin.get_mut(l.lin as usize) {
            Some(slot) => *slot = k_lin,
            None if k_lin == [0.0; 8] => l.lin = crate::link::NO_LIN,
            None => {
                l.lin = self.link_lin.len() as u32;
                self.link_lin.push(k_lin);
            }
        }
    }

    /// Drops the slots of [`Solver::link_lin`] no link holds once they are more than
    /// twice the links (links split, folded or removed leave theirs behind), keeping the
    /// others' values: memory follows the links.
    pub(crate) fn collect_k_lin(&mut self) {
        if self.link_lin.len() <= 2 * self.links.len() + 1024 {
            return;
        }
        let mut packed = Vec::with_capacity(self.links.len());
        for l in &mut self.links {
            if let Some(k) = self.link_lin.get(l.lin as usize) {
                l.lin = packed.len() as u32;
                packed.push(*k);
            } else {
                l.lin = crate::link::NO_LIN;
            }
        }
        self.link_lin = packed;
    }

    /// Measures the visibility of the cluster links left unmeasured by
    /// [`Solver::evaluate_new_with`] among `links[from..]` (in parallel, in link order:
    /// deterministic).
    pub(crate) fn measure_cluster_visibility(&mut self, from: usize) {
        use rayon::prelude::*;
        let todo: Vec<usize> = (from..self.links.len())
            .into_par_iter()
            .with_min_len(4096)
            .filter(|&i| self.links[i].visibility.is_nan())
            .collect();
        let vis: Vec<(f32, u32)> = todo
            .par_iter()
            .with_min_len(8)
            .map(|&i| self.cluster_visibility(&self.links[i]))
            .collect();
        for (&i, &(v, rays)) in todo.iter().zip(&vis) {
            let l = &mut self.links[i];
            l.visibility = v;
            l.visibility_uncertainty = v.min(1.0 - v);
            self.rays += rays as u64;
        }
    }

    /// Up to four representative surfaces of a node (spread over its side order; a pick
    /// that falls on a hidden side takes the next visible one: a hidden side's rays are
    /// all blocked).
    pub(crate) fn sample_surfaces(&self, n: Node) -> ([ElementId; 4], usize) {
        match n {
            Node::Element(e) => ([e; 4], 1),
            Node::Cluster(c) => {
                let mut out = [ElementId(0); 4];
                let mut found = 0;
                for scan in self.sample_scans(c) {
                    if let Some(&s) = scan.last().filter(|&&s| !self.is_hidden(s)) {
                        out[found] = self.side_info[s as usize].root;
                        found += 1;
                    }
                }
                (out, found)
            }
        }
    }

    /// The sides each pick of [`Solver::sample_surfaces`] looks at in cluster `c`: from
    /// its spread position in the side order up to the first visible side (the pick),
    /// or to the end when all are hidden.
    fn sample_scans(&self, c: ClusterId) -> impl Iterator<Item = &[u32]> + '_ {
        let sides = self.clusters.sides_of(c);
        let k = sides.len().min(4);
        (0..k).map(move |i| {
            let first = i * (sides.len() - 1) / (k - 1).max(1);
            let rest = &sides[first..];
            let end = rest
                .iter()
                .position(|&s| !self.is_hidden(s))
                .map_or(rest.len(), |p| p + 1);
            &rest[..end]
        })
    }

    /// Could the representative surfaces of `n` ([`Solver::sample_surfaces`]) or their
    /// pick depend on a side flagged in `changed` (per side)? True when a flagged side is
    /// among the sides a pick looks at, so a change of a flagged side's place or of its
    /// hiding cannot move a ray of the cluster visibility otherwise.
    pub(crate) fn samples_may_change(&self, n: Node, changed: &[bool]) -> bool {
        match n {
            Node::Element(e) => changed[self.elements.get(e).side as usize],
            Node::Cluster(c) => self
                .sample_scans(c)
                .any(|scan| scan.iter().any(|&s| changed[s as usize])),
        }
    }

    /// The convex hull holding every shadow ray of the link `r ← s`: of the two polygons
    /// for an element pair, of the representative surfaces' centroids
    /// [`Solver::cluster_visibility`] joins otherwise (`None`: degenerate, no hull). A
    /// polygon changes one of the link's rays only by entering it.
    pub(crate) fn ray_hull(&self, r: Node, s: Node) -> Option<crate::hull::ConvexHull> {
        use crate::hull::ConvexHull;
        match (r, s) {
            (Node::Element(a), Node::Element(b)) => {
                ConvexHull::of(&self.elements.get(a).polygon, &self.elements.get(b).polygon)
            }
            _ => {
                let mut points = [glam::Vec3::ZERO; 8];
                let mut n = 0;
                for end in [s, r] {
                    let (samples, k) = self.sample_surfaces(end);
                    for e in &samples[..k] {
                        points[n] = self.elements.get(*e).polygon.centroid();
                        n += 1;
                    }
                }
                ConvexHull::of_points(&points[..n])
            }
        }
    }

    /// Fraction of unblocked shadow rays between representative surface centroids of the
    /// two ends of a cluster link (each ray excludes its own two polygons).
    pub(crate) fn cluster_visibility(&self, l: &Link) -> (f32, u32) {
        let (src, ns) = self.sample_surfaces(l.source);
        let (rcv, nr) = self.sample_surfaces(l.receiver);
        let (mut vis, mut rays) = (0u32, 0u32);
        let memo = crate::visibility::CoverMemo::default();
        for s in &src[..ns] {
            let es = self.elements.get(*s);
            let ys = es.polygon.centroid();
            for r in &rcv[..nr] {
                let er = self.elements.get(*r);
                let xr = er.polygon.centroid();
                rays += 1;
                let (ps, pr) = (
                    self.sides[es.side as usize].input,
                    self.sides[er.side as usize].input,
                );
                if !self.visibility.occluded_memo(ys, xr, ps, pr, &memo) {
                    vis += 1;
                }
            }
        }
        (vis as f32 / rays.max(1) as f32, rays)
    }

    /// The form factor of an element link, and its linear-basis coefficients (zero with
    /// the constant basis).
    pub(crate) fn element_form_factor(
        &self,
        r: ElementId,
        s: ElementId,
    ) -> (FormFactorEstimate, [f32; 8]) {
        let er = self.elements.get(r);
        let es = self.elements.get(s);
        let pr = self.sides[er.side as usize].input;
        let ps = self.sides[es.side as usize].input;
        let vis = &self.visibility;
        let rays = crate::visibility::PairRays::new(vis, &er.polygon, &es.polygon, pr, ps);
        let occ = |y: Vec3, x: Vec3| rays.occluded(y, x);
        let occ_ref: &dyn Fn(Vec3, Vec3) -> bool = &occ;
        let occ = if self.settings.shadows {
            Some(occ_ref)
        } else {
            None
        };
        let mut out = match self.settings.basis {
            Basis::Constant => (
                form_factor_polygon_polygon(
                    &er.polygon,
                    &es.polygon,
                    &self.rules.receiver,
                    &self.rules.source,
                    Some(&self.rules.near),
                    occ,
                ),
                [0.0; 8],
            ),
            Basis::Linear => form_factor_polygon_polygon_linear(
                &er.polygon,
                &es.polygon,
                &self.rules.receiver,
                &self.rules.source,
                Some(&self.rules.near),
                occ,
            ),
        };
        // Count the rays traced, not those the hull answered.
        out.0.rays -= rays.skipped();
        out
    }

    /// Per side, whether it is hidden under a stacked polygon ([`Visibility::hidden`]).
    pub(crate) fn find_hidden_sides(&self) -> Vec<bool> {
        self.sides
            .iter()
            .enumerate()
            .map(|(k, s)| self.is_removed(k) || self.visibility.hidden(s.input, &s.polygon))
            .collect()
    }

    /// Evaluates point-light links (parallel, deterministic); drops empty ones.
    pub(crate) fn evaluate_light_links(&mut self, mut new: Vec<LightLink>) -> Vec<LightLink> {
        use rayon::prelude::*;
        let est: Vec<(f32, f32, u32, [f32; 2])> = new
            .par_iter()
            .with_min_len(8)
            .map(|l| self.light_irradiance(l.light, l.receiver))
            .collect();
        for (l, &(k, err, rays, k_lin)) in new.iter_mut().zip(&est) {
            l.k = k;
            l.k_lin = k_lin;
            l.error = err;
            self.rays += rays as u64;
        }
        new.retain(|l| l.k > 0.0 || l.error > 0.0);
        new
    }

    /// Mean irradiance per lumen over an element from a point light, by Gauss–Legendre
    /// cubature with one shadow ray per node: `E(x) = I(ω) cosθ V / d²` (inverse-square
    /// cosine law), and the spread of `E(x)` over the nodes.
    ///
    /// Returns the mean, its error, the rays cast and (linear basis) the projections of
    /// `E(x)` on `φ₁, φ₂`.
    pub(crate) fn light_irradiance(&self, light: u32, r: ElementId) -> (f32, f32, u32, [f32; 2]) {
        let l = &self.lights[light as usize];
        let e = self.elements.get(r);
        let prim = self.sides[e.side as usize].input;
        let n = e.polygon.normal;
        let unoccluded = |x: Vec3| {
            let d = x - l.position;
            let d2 = d.length_squared();
            if d2 <= 0.0 {
                return 0.0;
            }
            let dir = d / d2.sqrt();
            let cos = (-n.dot(dir)).max(0.0);
            l.intensity_per_lumen(dir) * cos / d2
        };
        let nodes = PolygonNodes::new(&e.polygon, &self.rules.receiver);
        let (mut sum, mut sum_unocc, mut lo, mut hi, mut rays) =
            (0.0f64, 0.0f64, f32::INFINITY, 0.0f32, 0u32);
        let mut any_visible = false;
        let linear = self.settings.basis == Basis::Linear;
        let mut lin = [0.0f64; 2];
        for (q, (x, w)) in nodes.iter().enumerate() {
            let mut irr = unoccluded(x);
            sum_unocc += (w * irr) as f64;
            if irr > 0.0 && self.settings.shadows {
                rays += 1;
                if self.visibility.occluded(l.position, x, u32::MAX, prim) {
                    irr = 0.0;
                } else {
                    any_visible = true;
                }
            }
            sum += (w * irr) as f64;
            if linear {
                let st = nodes.st[q];
                let phi = crate::basis::linear_basis(e.polygon.is_triangle(), st[0], st[1]);
                lin[0] += (w * irr * phi[1]) as f64;
                lin[1] += (w * irr * phi[2]) as f64;
            }
            lo = lo.min(irr);
            hi = hi.max(irr);
        }
        let k = (sum / e.polygon.area as f64) as f32;
        let k_lin = lin.map(|v| (v / e.polygon.area as f64) as f32);
        // Peaks the nodes may miss: the foot of the perpendicular from the light and the
        // spot axis's hit on the plane (inside the element), and the vertices.
        let p0 = e.polygon.vertices[0];
        let bounds = e.polygon.aabb();
        let inside = |x: Vec3| {
            let t = 1e-4 * bounds.diagonal();
            x.cmpge(bounds.min - Vec3::splat(t)).all() && x.cmple(bounds.max + Vec3::splat(t)).all()
        };
        let foot = l.position - n * n.dot(l.position - p0);
        let mut probe = |x: Vec3| hi = hi.max(unoccluded(x));
        if inside(foot) {
            probe(foot);
        }
        if let Some(s) = &l.spot {
            let denom = n.dot(s.direction);
            if denom < 0.0 {
                let hit = l.position + s.direction * (n.dot(p0 - l.position) / denom);
                if inside(hit) {
                    probe(hit);
                }
            }
        }
        for &v in e.polygon.verts() {
            probe(v);
        }
        let mut err = (hi - k).max(k - lo).max(0.0);
        if rays > 0 && !any_visible {
            err += (sum_unocc / e.polygon.area as f64) as f32 / rays as f32;
        }
        (k, err, rays, k_lin)
    }

    pub(crate) fn light_irradiance_pub(&self, light: u32, r: ElementId) -> (f32, f32, u32) {
        let (k, err, rays, _) = self.light_irradiance(light, r);
        (k, err, rays)
    }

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

    /// One iteration: lazy refinement with the current radiosity, gather, push–pull.
    pub fn iterate(&mut self) -> IterationReport {
        self.iterations += 1;
        // Folding and refinement change links: consistent again after the gather.
        self.gather.h_gathered = false;
        let mut report = IterationReport {
            iteration: self.iterations,
            ..Default::default()
        };
        if self.phi > 0.0 {
            // Folding, compaction and refinement need no order: one sort after them.
            let mut lap = {
                let mut last = std::time::Instant::now();
                move || {
                    let now = std::time::Instant::now();
                    let ms = (now - last).as_secs_f32() * 1e3;
                    last = now;
                    ms
                }
            };
            let mut unsorted = std::mem::take(&mut self.order.unsorted);
            report.reevaluated = self.reevaluate_deferred();
            self.changes.ends.clear();
            // Killed links (an update's removals, refinement's splits) are dropped after an
            // update — by the fold's pass over the links when it folds anything, else
            // here — or once they are more than 1/64 of the links; until then they stay
            // in place, inert (either way the receivers' ranges move when they go).
            // Objects removed by updates leave tombstones (`crate::structural`), dropped
            // once they are a share of the sides — with the killed links first.
            let tombstones = self.tombstones_due();
            let reinsert = std::mem::take(&mut self.changes.reinsert_pending);
            let drop = self.order.dead > 0
                && (tombstones
                    || !reinsert.is_empty()
                    || self.changes.fold_pending
                    || self.order.dead * DEAD_LINKS_SHARE > self.links.len());
            unsorted |= drop;
            let compact = std::mem::take(&mut self.changes.fold_pending);
            if compact {
                let stale: Vec<bool> = self.links.iter().map(|l| l.stale).collect();
                let (folded, _) = self.fold(&stale, &[]);
                unsorted |= folded > 0;
                self.rows.age.links_changed += folded;
                report.folded = folded;
            }
            if drop {
                self.drop_dead_links();
            }
            // Moved objects that left their clusters (`crate::reinsert`), then the
            // tombstones of removed ones (`crate::structural`).
            if !reinsert.is_empty() {
                report.reinserted = self.reinsert(&reinsert);
                unsorted = true;
            }
            if tombstones {
                self.drop_tombstones();
                unsorted = true;
            }
            report.timings.fold = lap();
            let created_from;
            (report.refined, report.pending, created_from) = self.refine();
            report.timings.refine = lap();
            if compact {
                // After refinement, which links again the subdivision of a moved object's
                // elements (the update removed their links): compacted before, it would
                // be dropped and split again.
                let removed = self.compact();
                unsorted |= removed > 0;
                report.timings.fold += lap();
            }
            if unsorted {
                // Folding, compaction or an update moved links.
                self.sort_links_after(None);
            } else if report.refined > 0 {
                // Sorted before refinement: the new links are sorted apart.
                self.sort_refined(created_from);
            }
            report.timings.sort = lap();
            report.clamped = self.update_row_scale(report.refined);
            report.timings.rows = lap();
            report.energy = self.gather_and_push_pull(&mut report.residual);
            report.timings.gather = lap();
            report.gathered = self.gather.cache.fresh_links;
        }
        self.changes.ends.clear();
        report.links = self.links.len() - self.order.dead;
        report.elements = self.elements.len();
        report.rays = self.rays;
        self.settled = self.phi <= 0.0 || report.meets_stopping_rule(self.settings.tolerance);
        if self.settled && self.iterations_at_change > 0 {
            // A solver that is updated, converged: the next update's scans read the
            // packed ends (an update that comes before convergence packs them itself).
            self.refresh_ends();
        }
        self.reports.push(report);
        report
    }

    /// True when the last [`Solver::solve`] met its stopping rule.
    pub fn converged(&self) -> bool {
        !self
            .warnings
            .iter()
            .any(|w| matches!(w, Warning::NotConverged { .. }))
    }

    /// Warm start (issue #4): takes the side radiosities of `previous`, an earlier
    /// solution of the scene, as the initial guess, so that the first gather already
    /// carries the indirect light instead of starting from the emitters alone. When both
    /// have the same sides from the same input polygons (e.g. before an object moved),
    /// side by side; otherwise (objects added or removed) every side takes the radiosity
    /// of a side of `previous` with the same vertices in the same order, if there is
    /// one — the sides of the objects that stayed where they were. Returns how many
    /// sides took a radiosity (0: nothing changed; also after the first iteration). Call
    /// it before the first iteration.
    pub fn warm_start(&mut self, previous: &Solver) -> usize {
        if self.iterations > 0 {
            return 0;
        }
        let same = previous.sides.len() == self.sides.len()
            && previous
                .sides
                .iter()
                .zip(&self.sides)
                .all(|(a, b)| a.input == b.input);
        let from: Vec<Option<usize>> = if same {
            (0..self.sides.len()).map(Some).collect()
        } else {
            // The previous solver's live sides only (not its tombstones).
            let live: Vec<usize> = (0..previous.sides.len())
                .filter(|&k| !previous.is_removed(k))
                .collect();
            let sides: Vec<Side> = live.iter().map(|&k| previous.sides[k].clone()).collect();
            same_polygons(&sides, &self.sides)
                .into_iter()
                .map(|k| k.map(|k| live[k]))
                .collect()
        };
        let mut taken = 0;
        // Roots come first in both arenas, one per side in side order.
        for (side, old_side) in from.iter().enumerate() {
            let Some(old_side) = *old_side else { continue };
            let (a, b) = (
                previous.side_info[old_side].root.0 as usize,
                self.side_info[side].root.0 as usize,
            );
            let old = previous.elements.elements[a];
            let e = &mut self.elements.elements[b];
            e.b = old.b;
            if self.settings.basis == previous.settings.basis {
                e.b_lin = old.b_lin;
            }
            taken += 1;
        }
        taken
    }

    /// Sets [`Settings::regather`] (selective gathering) for the next iterations.
    /// Ignored unless finite and non-negative.
    pub fn set_regather(&mut self, regather: f32) {
        if regather.is_finite() && regather >= 0.0 {
            self.settings.regather = regather;
        }
    }

    /// Caps the quadtree depth (in addition to the minimum area), e.g. to compare with a
    /// uniform mesh of that depth.
    pub fn set_max_depth(&mut self, depth: u8) {
        self.max_depth = depth;
    }

    /// Warnings so far (input checks, budgets, convergence).
    pub fn warnings(&self) -> &[Warning] {
        &self.warnings
    }

    pub(crate) fn warn(&mut self, w: Warning) {
        if !self.warnings.contains(&w) {
            self.warnings.push(w);
        }
    }

    /// Every iteration's report.
    pub fn reports(&self) -> &[IterationReport] {
        &self.reports
    }

    /// Settings in use.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Pairs of coincident polygons where one hides part of the other
    /// ([`crate::visibility`]).
    pub fn coincident_pairs(&self) -> usize {
        self.visibility.coincident_pairs()
    }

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
    fn leaf_sums(&self, mut k: Vec<f32>) -> Vec<f32> {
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
    fn update_row_scale(&mut self, refined: usize) -> usize {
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

    /// Counts.
    pub fn stats(&self) -> Stats {
        Stats {
            sides: self.sides.len(),
            elements: self.elements.len(),
            leaves: self
                .elements
                .elements
                .iter()
                .filter(|e| e.is_leaf())
                .count(),
            clusters: self.clusters.clusters.len(),
            links: self.links.len() - self.order.dead,
            cluster_links: self
                .links
                .iter()
                .filter(|l| !l.is_element_link() && !l.dead)
                .count(),
            light_links: self.light_links.len(),
            iterations: self.iterations,
            rays: self.rays,
        }
    }

    /// All elements (roots first, one per side).
    pub fn elements(&self) -> &[Element] {
        &self.elements.elements
    }

    /// All links, and among them links removed in place, inert and marked
    /// [`Link::dead`]: an update's until the next iteration, refinement's split links
    /// until they are 1/64 of the links or an update follows.
    pub fn links(&self) -> &[Link] {
        &self.links
    }

    /// All point-light links.
    pub fn light_links(&self) -> &[LightLink] {
        &self.light_links
    }

    /// The side (element root) of input polygon `patch`: its front, or with `back` the
    /// back face of a two-sided polygon.
    pub fn side(&self, patch: usize, back: bool) -> Option<ElementId> {
        let s = *self.side_of_input.get(patch)?;
        let id = s[back as usize];
        (id != u32::MAX).then_some(ElementId(id))
    }

    /// Area-average radiosity (lm/m²) of a side of an input polygon.
    pub fn patch_radiosity(&self, patch: usize, back: bool) -> Option<[f32; 3]> {
        self.side(patch, back).map(|e| self.elements.get(e).b)
    }

    /// Radiosity (lm/m²) at parameters `(s, t)` of a side of an input polygon (see
    /// [`crate::geometry::Polygon::point`]), from the deepest element containing it (its
    /// mean with the constant basis, its linear function with the linear basis).
    pub fn radiosity_at(&self, patch: usize, back: bool, s: f32, t: f32) -> Option<[f32; 3]> {
        let mut e = self.elements.get(self.side(patch, back)?);
        let (mut s, mut t) = (s, t);
        while !e.is_leaf() {
            let (k, s2, t2) = e.polygon.child_of(s, t);
            e = &self.elements.elements[(e.first_child + k as u32) as usize];
            s = s2;
            t = t2;
        }
        Some(e.radiosity_at(s, t))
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
