//! Incremental updates after scene changes (issue #4; the paper's §3.2.2–3.2.3; Drettakis
//! & Sillion 1997, *Interactive update of global illumination using a line-space
//! hierarchy*; Shaw 1997, *Hierarchical radiosity for dynamic environments*).
//!
//! [`Solver::update`] brings a solver to a new [`Input`]: vertices moved (an object moved,
//! rotated or reshaped), reflectance or exitance changed (a material, a luminaire switched
//! or dimmed), point lights moved, dimmed, added or removed, and objects added or removed
//! ([`crate::structural`]: a removed object's sides become tombstones, moved to nowhere;
//! an added object's sides are appended under a grafted cluster subtree, moved from
//! nowhere — the steps below then treat them as moved). It keeps everything still valid
//! and the current radiosity as the initial guess (warm start), so the following
//! iterations only do the work the change needs:
//!
//! 1. **Material and emission changes** keep every link: only ρ, E, the clusters' ρ_max
//!    and the oracle's reference power change, and the next gather uses them.
//! 2. **Moved polygons**: their element quadtrees keep their subdivision and are re-split
//!    from the new vertices (children are midpoint splits of their parents, so the
//!    hierarchy stays valid for any new shape); the clusters' boxes and the BVH are
//!    refitted bottom up and the coverage of stacked surfaces is recomputed near the
//!    moved polygons ([`crate::visibility::Visibility::update`]). A moved object whose
//!    box has left its siblings' is re-inserted in the cluster hierarchy by the next
//!    iteration ([`crate::reinsert`]).
//! 3. **Links with an end inside a moved object** (a *moved node*: a maximal cluster or
//!    element all of whose surfaces moved) are removed — lazily: killed in place, inert
//!    ([`Link::dead`]), so that the other links keep their positions and their
//!    receivers' ranges, and dropped by the next iteration — and the moved nodes are linked
//!    again from the top of the hierarchy. The links left form a partition of the pairs
//!    (receiving surface point, source surface point) minus the moved nodes' rows and
//!    columns. Those are covered again by coarse links: `N ← X` for every maximal node `X`
//!    not already a source of a link into an ancestor cluster of `N`, and `X ← N` for every
//!    maximal static `X` not already a receiver of a link out of an ancestor of `N`. Lazy
//!    refinement then grows them to the accuracy the oracle wants, so pairs that were
//!    culled before the move (facing away) are linked again after it.
//!
//!    **A rigid motion** (every moved vertex carried by one rotation and translation,
//!    [`Rigid`]: an object moved or turned, not reshaped) keeps the links *inside* the
//!    moved object — both ends moved with it — with their refinement and coefficients:
//!    the form factor between two of its elements does not change, nor does a ray
//!    between them unless a static polygon near the object (before or after) enters
//!    the convex hull of its rays, or an end's coverage changed ([`RigidMove`]: those are
//!    re-evaluated, by the next iteration unless their source emits; the near polygons
//!    are searched through a BVH of their own — office3's desk lamp has 600 of them). A
//!    removed link between a node inside and a mixed cluster is replaced by links to (or
//!    from) the moved nodes in that cluster at the inside end's level, so the pairs
//!    between moved points stay covered exactly once (checked by [`Solver::audit_pairs`]
//!    in the tests). In office3, 13.4k of the chair's 21.2k links are inside it: a move
//!    removes 7.8k links and refinement regrows 4.3k splits instead of 18.6k.
//! 4. **Links whose visibility may change**: a link between static ends whose shaft
//!    ([`crate::shaft`], the convex hull of its two ends' boxes) meets a moved object's
//!    old or new bounding box gets its form factor and visibility re-evaluated; so do
//!    cluster links with an end that contains both moved and static surfaces (its
//!    representative shadow rays and box changed), and point-light links whose shaft
//!    (light position to receiver) meets a moved box. Every other link keeps its
//!    coefficients: an object outside a link's shaft cannot block it. **Direct light
//!    first**: the update itself examines only the links whose source emits (`E > 0`:
//!    5 % of office3's links, the direct light and its shadows); the links from
//!    non-emitting sources carry indirect light and are examined against the moved
//!    boxes at the start of the next [`Solver::iterate`] ([`MovedBoxes`], kept across
//!    several updates until then), after the first updated solution is out. A link whose box
//!    shaft meets a moved box is re-evaluated only when a moved polygon also enters the
//!    convex hull of its rays ([`Solver::ray_hull`]: of the two polygons of an element
//!    pair, of the representative centroids of a cluster link; the moved polygons are
//!    searched through a BVH of their own), unless a representative surface of an end
//!    moved, changed its hiding or has a moved coverer.
//!
//! 5. **Folding** (the `fold` module): the sibling groups of the re-evaluated links
//!    are folded back into their parent where the parent now passes the oracle with
//!    hysteresis (a shadow left), and [`Solver::compact`] drops subdivision no link
//!    reaches — for surface links at the start of the next [`Solver::iterate`], after
//!    the first updated solution is out. Memory follows the current configuration:
//!    back-and-forth motion does not accumulate links or elements (tested).
//! 6. **The first updated solution** ([`Solver::gather_and_push_pull_local`]): before
//!    `update` returns, the sides the changed links reach have their light brought up
//!    to date and are pushed and pulled — by differences ([`crate::delta`]: each changed
//!    link's new gather minus its old one added to its receiver) while every element's
//!    irradiance is the sum of its links' gathers, the moved, uncovered and
//!    re-materialled sides gathered in full.
//!
//! Unlike Drettakis & Sillion, the active links are scanned as one flat array (testing a
//! link's extent box first, then its bridge planes) rather than descending a tree of
//! refined links: on a million links the scan takes a few milliseconds on two cores and
//! needs no passive links in memory.

use rayon::prelude::*;
use serde::Serialize;

use crate::bvh::Bvh;
use crate::cluster::ClusterId;
use crate::element::{ElementId, NONE};
use crate::error::{Error, Warning};
use crate::geometry::{Aabb, Polygon};
use crate::input::Input;
use crate::link::{slots, unpack, LightLink, Link, Node, DEAD_ENDS};
use crate::shaft::{extent_meets_any, ExtentSieve, Shaft};
use crate::solver::Solver;
use crate::structural::NO_INPUT;
use crate::visibility::Visibility;

/// What [`Solver::update`] found and did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct UpdateReport {
    /// Input patches whose vertices changed.
    pub moved_patches: usize,
    /// Input patches whose reflectance or exitance changed.
    pub material_patches: usize,
    /// Sides added (objects added, or reshaped into other polygons:
    /// [`crate::Solver::update`]).
    #[serde(default)]
    pub sides_added: usize,
    /// Sides removed (objects removed or reshaped), left as tombstones.
    #[serde(default)]
    pub sides_removed: usize,
    /// Point lights added, removed, moved, re-aimed or re-dimmed.
    pub lights_changed: usize,
    /// Links whose shaft was tested against the moved boxes.
    pub links_visited: usize,
    /// Links with an end inside a moved object, removed.
    pub links_removed: usize,
    /// Links whose form factor or visibility was recomputed: those from emitting
    /// sources; the links from the others are re-evaluated at the start of the next
    /// iteration ([`crate::IterationReport::reevaluated`]).
    pub links_reevaluated: usize,
    /// Of those, the links whose coefficients changed (the others' shadow rays all gave
    /// the same answer).
    pub links_changed: usize,
    /// Coarse links created to link the moved objects again.
    pub links_created: usize,
    /// Links with both ends inside an object moved rigidly, kept with their refinement
    /// and coefficients (those a static polygon comes near are re-evaluated by the next
    /// iteration; those among them whose source emits are re-evaluated now instead, and
    /// counted in `links_reevaluated`).
    #[serde(default)]
    pub links_kept_inside: usize,
    /// Point-light links removed, created, or recomputed with a different value.
    pub light_links_changed: usize,
    /// Point-light links removed net by folding refinement a change made unnecessary.
    /// Surface links are folded, and elements no link reaches dropped
    /// ([`crate::Solver::compact`]), at the start of the next iteration
    /// ([`crate::IterationReport::folded`]), after the first updated solution.
    pub links_folded: usize,
    /// Sides gathered and pushed–pulled again for the first updated solution.
    pub sides_updated: usize,
    /// Cluster receivers above those sides whose cached deposits were corrected by the
    /// links the update changed, instead of gathering all their links again.
    #[serde(default)]
    pub clusters_corrected: usize,
    /// Changed links the first updated solution applied to their receivers by
    /// differences ([`crate::delta`]) instead of gathering those sides again (0 when it
    /// gathered).
    #[serde(default)]
    pub links_by_differences: usize,
    /// Where the time went, ms (wall clock; not part of the solution).
    pub timings: UpdateTimings,
}

/// Wall time of the phases of one [`crate::Solver::update`], milliseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct UpdateTimings {
    /// Diffing, materials, moved quadtrees, cluster refit, BVH rebuild.
    pub geometry: f32,
    /// Shaft tests, re-evaluation, removal and re-linking of surface and cluster links.
    pub links: f32,
    /// Point-light links.
    pub lights: f32,
    /// Folding point-light links (surface links fold at the next iteration).
    pub fold: f32,
    /// Sorting the new links and the local gather and push–pull of the changed sides.
    pub local: f32,
}

impl UpdateReport {
    /// True when the input was the same: nothing was touched.
    pub fn is_empty(&self) -> bool {
        self.moved_patches == 0
            && self.material_patches == 0
            && self.lights_changed == 0
            && self.sides_added == 0
            && self.sides_removed == 0
    }
}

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

/// The boxes an update moved objects through, kept until the links from non-emitting
/// sources have been examined against them ([`Solver::reevaluate_deferred`]).
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub(crate) struct MovedBoxes {
    /// Per moved object, its bounding box before the move, then after it.
    boxes: Vec<Aabb>,
    /// Per entry of `boxes`, the object's polygons then (a chair's box is mostly air: a
    /// shaft through the box between its legs meets none of them).
    polygons: Vec<Vec<Polygon>>,
    /// The sides whose own rays may change (moved, uncovered, newly hidden, or with a
    /// moved coverer), sorted.
    sides: Vec<u32>,
    /// The union of `boxes`: a link whose extent misses it misses each of them.
    all: Aabb,
    /// When every moved side moved by one rigid motion: the links between two of them
    /// are examined against the static polygons near them instead of these boxes.
    #[serde(default)]
    rigid: Option<RigidMove>,
}

/// What the links inside a rigidly moved object are examined against
/// ([`MovedBoxes::rigid`]): their ends moved along, so only a static polygon near the
/// object, or a change of an end's coverage, can change one of their rays.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub(crate) struct RigidMove {
    /// Per side: moved by the motion.
    moved: Vec<bool>,
    /// Per side: moved, and its coverage by stacked polygons changed.
    recovered: Vec<bool>,
    /// The static polygons near the object before (carried into the object's new frame
    /// by the motion) and after the move.
    near: Vec<Polygon>,
}

impl RigidMove {
    /// Can a ray of the link `r ← s` (ends with boxes `rb`, `sb`), both ends moved with
    /// the object, have changed? `near` is the hierarchy of [`RigidMove::near`]: only a
    /// near polygon entering the hull of the link's rays can (a desk's top is near every
    /// link of the lamp standing on it, and in the hull of the few between its base and
    /// its top) — one whose box meets the box of the two ends, first (most of a chair's
    /// own links are far from the floor it stands on: no hull to build).
    fn meets(&self, solver: &Solver, near: &Bvh, r: Node, s: Node, rb: &Aabb, sb: &Aabb) -> bool {
        if solver.samples_may_change(r, &self.recovered)
            || solver.samples_may_change(s, &self.recovered)
        {
            return true;
        }
        if !near.any_overlapping(&rb.union(sb), 0.0) {
            return false;
        }
        match solver.ray_hull(r, s) {
            Some(hull) => near.meets_hull(&hull, [u32::MAX; 2]),
            None => true,
        }
    }
}

impl MovedBoxes {
    fn new(boxes: Vec<Aabb>, polygons: Vec<Vec<Polygon>>, sides: Vec<u32>) -> MovedBoxes {
        let all = boxes.iter().fold(Aabb::EMPTY, |a, b| a.union(b));
        MovedBoxes {
            boxes,
            polygons,
            sides,
            all,
            rigid: None,
        }
    }

    /// Per node (in `node_boxes`' order), its [`ExtentSieve`] bits against the union of
    /// the moved boxes: a link whose two ends' bits do not pass misses every moved box,
    /// and the scans skip [`MovedBoxes::meets`] for it (one byte read per end).
    fn sieve_bits(&self, node_boxes: &[Aabb]) -> Vec<u8> {
        let world = node_boxes.iter().fold(self.all, |w, b| w.union(b));
        let sieve = ExtentSieve::new(self.all, &world);
        node_boxes
            .par_iter()
            .with_min_len(4096)
            .map(|b| sieve.bits(b))
            .collect()
    }

    /// Sides were appended (objects added): the per-side flags cover them, unset.
    pub(crate) fn grow_sides(&mut self, sides: usize) {
        if let Some(r) = &mut self.rigid {
            r.moved.resize(sides, false);
            r.recovered.resize(sides, false);
        }
    }

    /// Per side, whether it is one of `sides` (for [`MovedBoxes::meets`]).
    fn changed_flags(&self, solver: &Solver) -> Vec<bool> {
        let mut flag = vec![false; solver.sides.len()];
        for &s in &self.sides {
            flag[s as usize] = true;
        }
        flag
    }

    /// The hierarchy of every moved polygon, before and after, for
    /// [`MovedBoxes::meets`].
    fn polygon_bvh(&self) -> Bvh {
        let all: Vec<Polygon> = self.polygons.iter().flatten().copied().collect();
        Bvh::build_median(&all)
    }

    /// Can a moved polygon change a shadow ray of the link `r ← s` (ends with boxes
    /// `rb`, `sb`; `changed` from [`MovedBoxes::changed_flags`]; `moved` from
    /// [`MovedBoxes::polygon_bvh`])? First the shaft of the two boxes against the moved
    /// boxes, then against the moved polygons' boxes (through `moved`: a chair's box is
    /// mostly air); then, for ends whose own rays cannot change otherwise (no changed side
    /// among an element's or a cluster's representative surfaces), the convex hull that
    /// holds every ray of the link ([`Solver::ray_hull`]) against the moved polygons'
    /// hierarchy: a moved polygon changes a ray only by entering that hull. Ends whose
    /// own rays may change are re-evaluated when the shaft meets a moved polygon's box.
    /// (A chair's box meets the box shaft of 13k links of office3; 3 % of them change.)
    #[allow(clippy::too_many_arguments)]
    fn meets(
        &self,
        solver: &Solver,
        changed: &[bool],
        moved: &Bvh,
        r: Node,
        s: Node,
        rb: &Aabb,
        sb: &Aabb,
    ) -> bool {
        if !extent_meets_any(rb, sb, std::slice::from_ref(&self.all))
            || !extent_meets_any(rb, sb, &self.boxes)
        {
            return false;
        }
        let shaft = Shaft::between(rb, sb);
        if !self.boxes.iter().any(|b| shaft.overlaps(b)) || !moved.meets_shaft(&shaft) {
            return false;
        }
        if solver.samples_may_change(r, changed) || solver.samples_may_change(s, changed) {
            return true;
        }
        match solver.ray_hull(r, s) {
            Some(hull) => moved.meets_hull(&hull, [u32::MAX; 2]),
            None => true,
        }
    }
}

/// A link as it was before an update changed it in place (removed it, or re-evaluated
/// it with a different result): its position, the link and its linear coefficients
/// (with the linear basis). The first updated solution corrects a cluster receiver's
/// cached deposits by these ([`Solver::gather_and_push_pull_local`]).
pub(crate) type Before = (u32, Link, Option<[f32; 8]>);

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

/// A rigid motion `x ↦ R x + t` (rotation and translation) that carries every moved
/// vertex to its new place: the moved object keeps its shape, so the form factors
/// between two of its elements do not change.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Rigid {
    r: glam::Mat3,
    t: glam::Vec3,
}

impl Rigid {
    /// The motion carrying each old vertex list onto the new one, if one rigid motion
    /// does within round-off (1e-4 of the object's size): found from three vertices far
    /// apart (an orthonormal frame before and after), then checked on every vertex.
    pub(crate) fn of<'a>(
        pairs: impl Iterator<Item = (&'a [glam::Vec3], &'a [glam::Vec3])> + Clone,
    ) -> Option<Rigid> {
        use glam::{Mat3, Vec3};
        let points = || {
            pairs
                .clone()
                .flat_map(|(a, b)| a.iter().copied().zip(b.iter().copied()))
        };
        let (p0, q0) = points().next()?;
        let (p1, q1) = points().max_by(|x, y| {
            (x.0 - p0)
                .length_squared()
                .total_cmp(&(y.0 - p0).length_squared())
        })?;
        let e1 = (p1 - p0).normalize_or_zero();
        let off = |p: Vec3| (p - p0) - e1 * e1.dot(p - p0);
        let (p2, q2) = points().max_by(|x, y| {
            off(x.0)
                .length_squared()
                .total_cmp(&off(y.0).length_squared())
        })?;
        let size = (p1 - p0).length();
        if size <= 0.0 || off(p2).length() <= 1e-3 * size {
            return None;
        }
        let frame = |a: Vec3, b: Vec3, c: Vec3| {
            let u = (b - a).normalize();
            let w = (c - a) - u * u.dot(c - a);
            let v = w.normalize();
            Mat3::from_cols(u, v, u.cross(v))
        };
        let r = frame(q0, q1, q2) * frame(p0, p1, p2).transpose();
        let t = q0 - r * p0;
        let tol = 1e-4 * size + 16.0 * f32::EPSILON * (p0.abs().max_element() + t.length());
        points()
            .all(|(p, q)| (r * p + t - q).length() <= tol)
            .then_some(Rigid { r, t })
    }

    /// Does it turn (not a translation)?
    pub(crate) fn turns(&self) -> bool {
        (self.r - glam::Mat3::IDENTITY)
            .to_cols_array()
            .iter()
            .any(|x| x.abs() > 1e-6)
    }

    /// The polygon `p` carried by the motion.
    pub(crate) fn carry_polygon(&self, p: &Polygon) -> Polygon {
        let mut v = [glam::Vec3::ZERO; 4];
        for (w, x) in v.iter_mut().zip(p.verts()) {
            *w = self.r * *x + self.t;
        }
        Polygon::new(&v[..p.verts().len()])
    }
}

impl Solver {
    /// Brings the solver to `input`, a new version of the input it was built from
    /// (module docs): objects moved, reshaped, re-materialled, added or removed, lights
    /// changed. An object (`InputPatch::object`) whose sides keep their number and shapes
    /// keeps its sides; any other is removed and added ([`crate::structural`]). Errors:
    /// the input is invalid (as for [`Solver::new`]), or objects come or go without
    /// clustering ([`Error::Structural`]: build a new solver and
    /// [`Solver::warm_start`] it). On error nothing is changed.
    ///
    /// The radiosity stays as it was (the initial guess of the next iterations); call
    /// [`Solver::iterate`] or [`Solver::solve`] afterwards. An identical input changes
    /// nothing at all.
    pub fn update(&mut self, input: &Input) -> Result<UpdateReport, Error> {
        let clock = std::time::Instant::now();
        let mut lap = {
            let mut last = clock;
            move || {
                let now = std::time::Instant::now();
                let ms = (now - last).as_secs_f32() * 1e3;
                last = now;
                ms
            }
        };
        let mut v = input.validate()?;
        // Per current side, its side in the new input (`None`: removed); the new input's
        // sides no current side takes (added: objects added, or reshaped into other
        // polygons).
        let (old_to_new, added) = match self.same_structure(&v.sides, input.patches.len()) {
            Some(map) => (map, Vec::new()),
            None => {
                let plan = self.plan_structure(&v.sides);
                let comes_or_goes = !plan.added.is_empty()
                    || (0..self.sides.len())
                        .any(|s| plan.old_to_new[s].is_none() && !self.is_removed(s));
                if comes_or_goes && !self.settings.clustering {
                    return Err(Error::Structural {
                        what: "objects added or removed without clustering",
                    });
                }
                (plan.old_to_new, plan.added)
            }
        };
        let n_old = self.sides.len();
        let removing: Vec<bool> = (0..n_old)
            .map(|s| old_to_new[s].is_none() && !self.is_removed(s))
            .collect();
        // Objects come or go, or the patches were numbered anew (an object without
        // sides removed, patches reordered): the maps and the BVH follow.
        let renumbered = (0..n_old).any(|s| {
            old_to_new[s].is_some_and(|j| v.sides[j as usize].input != self.sides[s].input)
        });
        let structural = !added.is_empty()
            || removing.iter().any(|&r| r)
            || renumbered
            || self.side_of_input.len() != input.patches.len();
        let mut report = UpdateReport {
            sides_added: added.len(),
            sides_removed: removing.iter().filter(|&&r| r).count(),
            ..UpdateReport::default()
        };
        // What every side becomes: its new-input side; a tombstone stays as it is.
        // (The common case, side for side: the new input's sides themselves.)
        let identity = !structural
            && old_to_new.len() == v.sides.len()
            && (old_to_new.iter().enumerate()).all(|(s, j)| *j == Some(s as u32));
        let mut target: Vec<crate::input::Side> = if identity {
            std::mem::take(&mut v.sides)
        } else {
            (0..n_old)
                .map(|s| match old_to_new[s] {
                    Some(j) => v.sides[j as usize].clone(),
                    None => self.sides[s].clone(),
                })
                .collect()
        };

        // What changed (sides added move from nowhere, sides removed to nowhere).
        let live_moved = |s: usize, target: &[crate::input::Side]| {
            old_to_new[s].is_some() && self.sides[s].polygon.verts() != target[s].polygon.verts()
        };
        let mut moved: Vec<bool> = (0..n_old)
            .map(|s| removing[s] || live_moved(s, &target))
            .collect();
        let material: Vec<bool> = (0..n_old)
            .map(|s| {
                old_to_new[s].is_some()
                    && (self.sides[s].rho != target[s].rho || self.sides[s].e != target[s].e)
            })
            .collect();
        let count_patches = |flags: &[bool]| {
            let mut p: Vec<u32> = (0..n_old)
                .filter(|&s| flags[s] && !removing[s])
                .map(|s| self.sides[s].input)
                .collect();
            p.sort_unstable();
            p.dedup();
            p.len()
        };
        report.moved_patches = count_patches(&moved);
        report.material_patches = count_patches(&material);
        let nl = input.point_lights.len();
        let light_moved: Vec<bool> = (0..nl.max(self.lights.len()))
            .map(|i| match (self.lights.get(i), input.point_lights.get(i)) {
                (Some(a), Some(b)) => a.position != b.position || a.spot != b.spot,
                _ => true,
            })
            .collect();
        report.lights_changed = (0..light_moved.len())
            .filter(|&i| {
                light_moved[i]
                    || self.lights.get(i).map(|l| l.flux)
                        != input.point_lights.get(i).map(|l| l.flux)
            })
            .count();
        if report.is_empty() && !structural {
            return Ok(report);
        }
        // Sides added: appended, with their element roots and clusters (the element ids
        // above the old roots move up), before anything reads node ids.
        let first_added = if added.is_empty() {
            n_old
        } else {
            let new_sides: Vec<crate::input::Side> =
                added.iter().map(|&j| v.sides[j as usize].clone()).collect();
            target.extend(new_sides.iter().cloned());
            moved.resize(n_old + added.len(), true);
            self.hidden.resize(n_old + added.len(), false);
            self.append_sides(&new_sides)
        };
        let n = self.sides.len();
        let material: Vec<bool> = (0..n).map(|s| s < n_old && material[s]).collect();
        let is_added = |s: usize| s >= first_added;
        // The first solution by differences (`crate::delta`) reads the old shares of the
        // links with a moved end: taken now, before anything moves. (Not when materials
        // change with the motion: emission decides which links change.)
        let mut by_differences =
            self.h_gathered && (report.material_patches == 0 || !moved.iter().any(|&m| m));
        let (scan, old_shares) = if by_differences && moved.iter().any(|&m| m) {
            let scan = self.scan_link_ends(&moved);
            let old = self.old_shares(&scan);
            (Some(scan), old)
        } else {
            (None, Default::default())
        };
        // Sides removed become tombstones (`crate::structural`) once their links' old
        // shares are known; their radiosity goes with the next push–pull.
        for s in (0..n_old).filter(|&s| removing[s]) {
            self.tombstone(s);
            target[s] = self.sides[s].clone();
        }

        // Bounding boxes of every moved object before and after (a side added has no
        // before, a side removed no after).
        let gone = |s: usize| s < n_old && removing[s];
        let before_box = |s: &Solver, k: usize| {
            if is_added(k) {
                Aabb::EMPTY
            } else {
                s.sides[k].polygon.aabb()
            }
        };
        let after_box = |k: usize| {
            if gone(k) {
                Aabb::EMPTY
            } else {
                target[k].polygon.aabb()
            }
        };
        let mut boxes: Vec<(u32, Aabb, Aabb)> = Vec::new();
        for s in (0..n).filter(|&s| moved[s]) {
            let (old, new) = (before_box(self, s), after_box(s));
            let obj = self.sides[s].object;
            match boxes.iter_mut().find(|b| b.0 == obj) {
                Some(b) => {
                    b.1 = b.1.union(&old);
                    b.2 = b.2.union(&new);
                }
                None => boxes.push((obj, old, new)),
            }
        }
        let moved_boxes: Vec<Aabb> = boxes.iter().flat_map(|b| [b.1, b.2]).collect();
        // The boxes of the moved polygons themselves, old and new, per entry of
        // `moved_boxes` (a chair's box is mostly air: a shaft through the box between
        // its legs meets none of them).
        let mut moved_parts: Vec<Vec<Polygon>> = vec![Vec::new(); moved_boxes.len()];
        for s in (0..n).filter(|&s| moved[s]) {
            let obj = self.sides[s].object;
            if let Some(k) = boxes.iter().position(|b| b.0 == obj) {
                if !is_added(s) {
                    moved_parts[2 * k].push(self.sides[s].polygon);
                }
                if !gone(s) {
                    moved_parts[2 * k + 1].push(target[s].polygon);
                }
            }
        }

        // One rigid motion for every moved polygon (an object moved or turned): the
        // links inside the moved object keep their coefficients (step 3). (Not when
        // objects come or go.)
        let rigid = Rigid::of(
            (0..n)
                .filter(|&s| moved[s])
                .map(|s| (self.sides[s].polygon.verts(), target[s].polygon.verts())),
        )
        .filter(|_| !structural);

        // Materials, emission and the oracle's references.
        for s in 0..n {
            self.sides[s].rho = target[s].rho;
            self.sides[s].e = target[s].e;
            self.side_info[s].rho = target[s].rho;
        }
        self.lights = input.point_lights.clone();
        let phi = self.phi;
        self.recompute_references();
        if report.material_patches > 0 || self.phi != phi {
            // Receivers' ρ or the threshold changed: the oracle examines every link.
            self.checked.0.clear();
            self.checked.1.clear();
        }

        // Geometry: re-split the moved quadtrees, refit the clusters and the BVH.
        for s in (0..n).filter(|&s| moved[s] && !gone(s) && !is_added(s)) {
            self.sides[s].polygon = target[s].polygon;
            self.side_info[s].bounds = target[s].polygon.aabb();
            self.side_info[s].area = target[s].polygon.area;
            let root = self.side_info[s].root.0;
            self.elements.elements[root as usize].polygon = target[s].polygon;
            let mut stack = vec![root];
            while let Some(id) = stack.pop() {
                let e = self.elements.elements[id as usize];
                if e.first_child != NONE {
                    for (k, p) in e.polygon.split().into_iter().enumerate() {
                        let c = e.first_child + k as u32;
                        self.elements.elements[c as usize].polygon = p;
                        stack.push(c);
                    }
                }
            }
        }
        self.refit_clusters();
        // Sides whose coverage by stacked polygons may change: a moved polygon is among
        // their coverers before or after (their rays' answers change without a moved
        // polygon entering a link's hull: a rug slid over a floor). Before: in the old
        // input's numbering of the patches, for the sides that were there.
        let moved_prims = |s: &Solver, patches: usize, before: bool| -> Vec<bool> {
            let mut f = vec![false; patches];
            let there = |k: usize| s.sides[k].input != NO_INPUT && !(before && is_added(k));
            for k in (0..n).filter(|&k| moved[k] && there(k)) {
                f[s.sides[k].input as usize] = true;
            }
            f
        };
        let covered_by_moved = |s: &Solver, moved_prim: &[bool], live: &dyn Fn(usize) -> bool| {
            (0..n)
                .map(|k| live(k) && s.visibility.covered_by_any(s.sides[k].input, moved_prim))
                .collect::<Vec<bool>>()
        };
        let mut recovered = {
            let f = moved_prims(self, self.side_of_input.len(), true);
            covered_by_moved(self, &f, &|k| {
                !is_added(k) && self.sides[k].input != NO_INPUT
            })
        };
        let two_sided: Vec<bool> = input.patches.iter().map(|p| p.two_sided).collect();
        if structural {
            // The patches are numbered anew: the maps follow, and the BVH is rebuilt
            // over the new input's polygons (a removed one must not cast shadows).
            let new_side: Vec<Option<u32>> = (0..n)
                .map(|s| {
                    if is_added(s) {
                        Some(added[s - first_added])
                    } else {
                        old_to_new[s]
                    }
                })
                .collect();
            // Per old patch its new index (`u32::MAX`: gone), and the kept patches that
            // moved, from the sides matched.
            let mut new_id = vec![u32::MAX; self.side_of_input.len()];
            let mut moved_new = Vec::new();
            for s in (0..n_old).filter(|&s| self.sides[s].input != NO_INPUT) {
                if let Some(j) = old_to_new[s] {
                    let q = v.sides[j as usize].input;
                    new_id[self.sides[s].input as usize] = q;
                    if moved[s] {
                        moved_new.push(q);
                    }
                }
            }
            moved_new.sort_unstable();
            moved_new.dedup();
            self.remap_inputs(&new_side, &v.sides, input.patches.len());
            self.visibility
                .restructure(&v.prims, &two_sided, &new_id, &moved_new);
        } else if !moved_boxes.is_empty() {
            let mut prims: Vec<u32> = (0..n)
                .filter(|&s| moved[s])
                .map(|s| self.sides[s].input)
                .collect();
            prims.sort_unstable();
            prims.dedup();
            // Refit the BVH and recompute the coverage near the moved polygons (the
            // same answers as a rebuild; only the tree's quality degrades with large
            // moves).
            if !self.visibility.update(&v.prims, &two_sided, &prims) {
                self.visibility = Visibility::new(&v.prims, &two_sided);
            }
        }
        // Sides a moved polygon hid and no longer hides have no links: they are linked
        // again like moved ones. (Sides it now hides keep theirs; their rays are blocked.)
        let hidden = self.find_hidden_sides();
        let uncovered: Vec<bool> = (0..n).map(|s| self.hidden[s] && !hidden[s]).collect();
        let after = moved_prims(self, input.patches.len(), false);
        for (s, c) in covered_by_moved(self, &after, &|k| self.sides[k].input != NO_INPUT)
            .into_iter()
            .enumerate()
        {
            recovered[s] |= c || hidden[s] != self.hidden[s];
        }
        // The geometry the row sums' cached transfers depend on (`rows`).
        let reshaped: Vec<bool> = (0..n)
            .map(|s| moved[s] || hidden[s] != self.hidden[s])
            .collect();
        let reshaped_clusters: Vec<bool> =
            self.count_sides(&reshaped).iter().map(|&k| k > 0).collect();
        self.row_cache.moved(&reshaped, &reshaped_clusters);
        // A side hidden or shown changes the transfers of the clusters above it. (Sides
        // added or removed are inside moved nodes: the old shares of their clusters'
        // links were taken.)
        by_differences &= (0..n).all(|s| hidden[s] == self.hidden[s] || gone(s) || is_added(s));
        self.hidden = hidden;
        let moved: Vec<bool> = (0..n).map(|s| moved[s] || uncovered[s]).collect();
        // Every side whose own rays may change: moved, uncovered, newly hidden, or with a
        // moved coverer (`MovedBoxes::meets` is conservative for their links).
        let changed_sides: Vec<u32> = (0..n)
            .filter(|&s| moved[s] || recovered[s])
            .map(|s| s as u32)
            .collect();

        // Links.
        report.timings.geometry = lap();
        let has_moved = moved.iter().any(|&m| m);
        // Sides uncovered were not moved by the motion: the moved nodes are then not
        // rigid as a whole.
        let rigid = rigid.filter(|_| !uncovered.iter().any(|&u| u));
        let (touched, before) = if has_moved {
            self.relink_moved(
                &moved,
                MovedBoxes::new(moved_boxes.clone(), moved_parts, changed_sides),
                rigid.map(|r| (r, recovered.as_slice())),
                // Made before the move, for the same moved sides.
                scan.filter(|_| !uncovered.iter().any(|&u| u)),
                &mut report,
            )
        } else {
            (Vec::new(), Vec::new())
        };
        report.timings.links = lap();
        let (touched_light, dirty_light) =
            self.update_light_links(&moved, &light_moved, &moved_boxes, &mut report);
        // Shadows that left: fold their refinement, then drop unreached subdivision.
        report.timings.lights = lap();
        // Point-light links now; surface links, and the compaction, at the start of the
        // next iteration (`Solver::iterate`), after the first solution is out: folding is
        // memory housekeeping, not light. The changed links are the stale ones then.
        let (_, folded_light) = self.fold(&[], &touched_light);
        report.links_folded = folded_light;
        self.fold_pending |= folded_light > 0 || touched.iter().any(|&t| t);
        report.timings.fold = lap();
        // Selective gathering: what moved gathers again and counts as changed, and so
        // does every cluster above it (boxes and surfaces changed).
        if has_moved {
            self.ensure_gather_cache();
            self.gather_cache.step += 1;
            let nc = self.clusters.clusters.len();
            for s in (0..n).filter(|&s| moved[s]) {
                let root = self.side_info[s].root.0;
                self.gather_cache
                    .invalidate_side(&self.elements.elements, nc, s, root);
            }
        }
        // The row-sum guard is recomputed from all links once the changes add up to 1 %
        // of them (`update_row_scale`); new elements inherit their parent's scale.
        self.row_scale_age.1 += report.links_removed
            + report.links_reevaluated
            + report.links_created
            + report.links_folded;
        self.warnings
            .retain(|w| !matches!(w, Warning::NotConverged { .. } | Warning::LinkBudget(_)));
        self.budget_hit = false;
        self.settled = false;
        self.iterations_at_change = self.reports().len();

        // The first updated solution: the sides reached by a changed link, the moved ones
        // and those whose material changed gather again and are pushed and pulled. A
        // link with a mixed cluster end (static surfaces and moved ones) changed only by
        // the moved surfaces inside that cluster's oriented bound — second order next to
        // the moved object's own links and the shadows it casts; its receivers wait for
        // the next full iteration (else a chair in office3 re-gathers half the scene).
        // Per cluster, once (not per link): mixed (some but not all sides moved), and
        // containing an emitter.
        let node_emits = self.emitting_nodes();
        let moved_count = self.count_sides(&moved);
        let cluster_mixed: Vec<bool> = moved_count
            .iter()
            .enumerate()
            .map(|(c, &m)| {
                m > 0 && (m as usize) < self.clusters.sides_of(ClusterId(c as u32)).len()
            })
            .collect();
        let mixed = |x: Node| matches!(x, Node::Cluster(c) if cluster_mixed[c.0 as usize]);
        let mut dirty: Vec<bool> = (0..n).map(|s| moved[s] || material[s]).collect();
        for s in dirty_light {
            dirty[s as usize] = true;
        }
        // Gathered in full by the first solution by differences (`crate::delta`): these,
        // and the sides newly hidden.
        let full: Vec<bool> = (0..n).map(|s| dirty[s] || reshaped[s]).collect();
        // Likewise a new or changed link into a cluster from a source that emits nothing
        // carries indirect light only (e.g. a moved chair's reflection onto a whole
        // room cluster): the next iteration has it. Links into elements (shadows on a
        // surface, the moved object's own light) and from emitters always count.
        let emits = |x: Node| node_emits[self.node_slot(x)];
        // The links this update changed or created (`touched`), not a scan of all.
        let changed = (0..self.links.len().min(touched.len())).filter(|&i| touched[i]);
        for l in changed.map(|i| &self.links[i]).filter(|l| {
            !mixed(l.receiver)
                && !mixed(l.source)
                && (matches!(l.receiver, Node::Element(_)) || emits(l.source))
        }) {
            match l.receiver {
                Node::Element(e) => dirty[self.elements.get(e).side as usize] = true,
                Node::Cluster(c) => {
                    for &s in self.clusters.sides_of(c) {
                        dirty[s as usize] = true;
                    }
                }
            }
        }
        let moved_clusters: Vec<bool> = moved_count.iter().map(|&m| m > 0).collect();
        // The links kept are in order; the new ones are sorted apart (`sort_appended`).
        // (After the dirty sides: `touched` and `before` are by position, which a full
        // sort — after an earlier update not yet merged — changes; the links' earlier
        // versions are then of no use to the clusters' corrections. Refinement's links
        // sorted apart join the new ones: the sorted prefix keeps its positions.) The
        // differences read the changed links after the update and the new ones before
        // that sort.
        let keep_before = !self.links_unsorted;
        let created = self.links.len() - report.links_created;
        let deltas = crate::delta::Deltas {
            now: before.iter().map(|b| self.links[b.0 as usize]).collect(),
            new: self.links[created..].to_vec(),
            before,
            full,
            old: old_shares,
        };
        let tail = self.sort_appended(created);
        (
            report.sides_updated,
            report.clusters_corrected,
            report.links_by_differences,
        ) = self.gather_and_push_pull_local(
            &dirty,
            &tail,
            Some(crate::pushpull::Moved {
                clusters: &moved_clusters,
                before: if keep_before { &deltas.before } else { &[] },
                deltas: by_differences.then_some(&deltas),
            }),
        );
        report.timings.local = lap();
        // Moved objects that left their place in the hierarchy are re-inserted by the
        // next iteration (`crate::reinsert`).
        if has_moved && self.settings.clustering {
            for c in self.clusters_to_reinsert(&moved) {
                if !self.reinsert_pending.contains(&c) {
                    self.reinsert_pending.push(c);
                }
            }
        }
        Ok(report)
    }

    /// Emitted power Φ and the reference radiosity, as in [`Solver::new`].
    fn recompute_references(&mut self) {
        (self.phi, self.b_ref) =
            crate::solver::references(&self.sides, &self.removed, &self.lights);
    }

    /// Recomputes every cluster's box, area and largest reflectance from its children
    /// (children come before their parents in the arena; removed sides count for
    /// nothing, [`crate::structural`]).
    pub(crate) fn refit_clusters(&mut self) {
        for c in 0..self.clusters.clusters.len() {
            let (mut bounds, mut area, mut rho) = (Aabb::EMPTY, 0.0f32, [0.0f32; 3]);
            for &ch in self.clusters.children_of(ClusterId(c as u32)) {
                let (b, a, r) = match ch {
                    Node::Element(e) => {
                        let s = &self.side_info[self.elements.get(e).side as usize];
                        (s.bounds, s.area, s.rho)
                    }
                    Node::Cluster(k) => {
                        let k = &self.clusters.clusters[k.0 as usize];
                        (k.bounds, k.area, k.rho_max)
                    }
                };
                bounds = bounds.union(&b);
                area += a;
                for k in 0..3 {
                    rho[k] = rho[k].max(r[k]);
                }
            }
            let cl = &mut self.clusters.clusters[c];
            cl.bounds = bounds;
            cl.area = area;
            cl.rho_max = rho;
        }
    }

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
    fn relink_moved(
        &mut self,
        moved: &[bool],
        mut moves: MovedBoxes,
        rigid: Option<(Rigid, &[bool])>,
        scan: Option<LinkScan>,
        report: &mut UpdateReport,
    ) -> (Vec<bool>, Vec<Before>) {
        self.refresh_ends();
        // Per cluster: how many of its sides moved (all: inside a moved node; some: a
        // mixed cluster, an ancestor of a moved node).
        let moved_in: Vec<(usize, usize)> = self
            .count_sides(moved)
            .iter()
            .enumerate()
            .map(|(c, &m)| {
                (
                    m as usize,
                    self.clusters.sides_of(ClusterId(c as u32)).len(),
                )
            })
            .collect();
        let inside = |n: Node, els: &crate::element::ElementSet| match n {
            Node::Element(e) => moved[els.get(e).side as usize],
            Node::Cluster(c) => {
                let (m, t) = moved_in[c.0 as usize];
                m == t && t > 0
            }
        };
        let mixed = |n: Node| match n {
            Node::Element(_) => false,
            Node::Cluster(c) => {
                let (m, t) = moved_in[c.0 as usize];
                m > 0 && m < t
            }
        };
        // Node boxes, computed once (the scan reads two per link it tests).
        let boxes = self.node_boxes();
        let LinkScan { class, candidates } = match scan {
            Some(scan) => scan,
            None => self.scan_link_ends(moved),
        };
        let moved_boxes = moves.boxes.clone();
        let changed_flags = moves.changed_flags(self);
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
        let turned = rigid.is_some_and(|(motion, _)| motion.turns());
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
                let (fate, mixed) = fate_of(self.ends[i as usize]);
                (fate != Fate::Keep || mixed).then_some((i, fate, mixed))
            })
            .collect();
        report.links_visited += self.links.len();
        self.deferred_moves.push(moves);

        // The maximal moved nodes, top down.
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

        // Re-evaluate in place (in parallel), then remove.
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
            (i as u32, l, k_lin)
        };
        let mut before = Vec::new();
        for (&i, f) in re.iter().zip(&fresh) {
            let old = before_of(self, i);
            changed[i] = self.store_reevaluated(i, f, mixed(old.1.receiver) || mixed(old.1.source));
            report.links_changed += changed[i] as usize;
            if changed[i] {
                before.push(old);
            }
        }
        let parents = self.cluster_parents();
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
            .zip(self.ends.par_chunks_mut(CHUNK))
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
        for &(i, f, _) in &marked {
            if f == Fate::KeepInside {
                report.links_kept_inside += 1;
                // Turned: a cluster end's box changed shape, the oracle looks again.
                if turned {
                    let l = &mut self.links[i as usize];
                    l.stale |= !l.is_element_link();
                }
            }
        }
        self.dead_links += removed_at.len();
        // Two runs in link order, the changed and the removed: merged.
        let before = {
            let mut merged = Vec::with_capacity(before.len() + removed_before.len());
            let mut removed = removed_before.into_iter().peekable();
            for b in before {
                while let Some(r) = removed.next_if(|r| r.0 < b.0) {
                    merged.push(r);
                }
                merged.push(b);
            }
            merged.extend(removed);
            merged
        };
        let mut touched = changed;
        report.links_removed += removed_at.len();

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
        if rigid.is_some() {
            // The pairs between two moved nodes are covered by the links kept inside,
            // and by those removed links between a node inside and a mixed one: each of
            // these is replaced by links from (or to) the moved nodes in the mixed end,
            // at the inside end's level (its static part is linked again below).
            for s in &mut sources {
                s.extend_from_slice(&moved_nodes);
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
            for &i in &removed_at {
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
            covered.extend_from_slice(&moved_nodes);
            for x in self.uncovered(covered, &parents) {
                self.push_candidate(&mut new, x, m);
            }
        }
        let new = self.evaluate_new(new);
        report.links_created += new.len();
        // The new links count as changed (the first updated solution gathers them).
        touched.resize(touched.len() + new.len(), true);
        self.ends.extend(new.iter().map(Link::ends));
        self.links.extend(new);
        (touched, before)
    }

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
    fn emitting_sides(&self) -> Vec<bool> {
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

    /// Step 4 of the module docs for the links an update deferred: every link from a
    /// source that emits nothing whose shaft meets a box moved since it was last
    /// examined gets its form factor and visibility evaluated again. Called at the
    /// start of [`Solver::iterate`]; returns the links re-evaluated.
    pub(crate) fn reevaluate_deferred(&mut self) -> usize {
        if self.deferred_moves.is_empty() {
            return 0;
        }
        let moves = std::mem::take(&mut self.deferred_moves);
        let mut sides: Vec<u32> = moves.iter().flat_map(|m| m.sides.iter().copied()).collect();
        sides.sort_unstable();
        sides.dedup();
        // The links inside a rigidly moved object are examined against the static
        // polygons near it after a single update; after several (their near polygons
        // in different frames), against the moved boxes like the others.
        let rigid = match moves.as_slice() {
            [one] => one.rigid.clone(),
            _ => None,
        };
        let mut merged = MovedBoxes::new(
            moves.iter().flat_map(|m| m.boxes.iter().copied()).collect(),
            moves
                .iter()
                .flat_map(|m| m.polygons.iter().cloned())
                .collect(),
            sides,
        );
        merged.rigid = rigid;
        let changed_flags = merged.changed_flags(self);
        self.refresh_ends();
        let emits = self.emitting_nodes();
        let boxes = self.node_boxes();
        let sieve = merged.sieve_bits(&boxes);
        // Per node: every side of it moved rigidly.
        let rigid_node: Vec<bool> = match &merged.rigid {
            Some(rigid) => {
                let count = self.count_sides(&rigid.moved);
                self.elements
                    .elements
                    .iter()
                    .map(|e| rigid.moved[e.side as usize])
                    .chain(count.iter().enumerate().map(|(c, &k)| {
                        k > 0 && k as usize == self.clusters.sides_of(ClusterId(c as u32)).len()
                    }))
                    .collect()
            }
            None => Vec::new(),
        };
        let near = Bvh::build_median(merged.rigid.as_ref().map_or(&[][..], |r| &r.near[..]));
        let moved_bvh = merged.polygon_bvh();
        let n_elements = self.elements.len();
        let re: Vec<usize> = self
            .ends
            .par_iter()
            .enumerate()
            .with_min_len(1024)
            .filter(|&(_, &e)| {
                if e == DEAD_ENDS {
                    return false;
                }
                // Links from emitters were examined by the update itself.
                let (rs, ss) = slots(e, n_elements);
                if emits[ss] {
                    return false;
                }
                let (r, s) = unpack(e);
                if let Some(rigid) = merged
                    .rigid
                    .as_ref()
                    .filter(|_| rigid_node[rs] && rigid_node[ss])
                {
                    // Moved along with the object (`Fate::KeepInside`).
                    return rigid.meets(self, &near, r, s, &boxes[rs], &boxes[ss]);
                }
                ExtentSieve::passes(sieve[rs], sieve[ss])
                    && merged.meets(
                        self,
                        &changed_flags,
                        &moved_bvh,
                        r,
                        s,
                        &boxes[rs],
                        &boxes[ss],
                    )
            })
            .map(|(i, _)| i)
            .collect();
        let fresh: Vec<(Link, u32, [f32; 8])> = re
            .par_iter()
            .with_min_len(8)
            .map(|&i| self.reevaluate(self.links[i]))
            .collect();
        let mut changed = 0;
        for (&i, f) in re.iter().zip(&fresh) {
            changed += self.store_reevaluated(i, f, false) as usize;
        }
        self.fold_pending |= changed > 0;
        self.row_scale_age.1 += changed;
        re.len()
    }

    /// Every node's bounding box by [`Solver::node_slot`]: the elements' (in parallel),
    /// then the clusters'.
    fn node_boxes(&self) -> Vec<Aabb> {
        let mut boxes: Vec<Aabb> = self
            .elements
            .elements
            .par_iter()
            .with_min_len(4096)
            .map(|e| e.polygon.aabb())
            .collect();
        boxes.extend(self.clusters.clusters.iter().map(|c| c.bounds));
        boxes
    }

    /// Stores the fresh evaluation `f` of link `i` ([`Solver::reevaluate`]) and counts its
    /// rays; returns whether it changed — beyond round-off ([`Link::same_evaluation`]),
    /// or `changed` given — which leaves the link stale for the oracle.
    pub(crate) fn store_reevaluated(
        &mut self,
        i: usize,
        f: &(Link, u32, [f32; 8]),
        changed: bool,
    ) -> bool {
        let (l, rays, k_lin) = f;
        let old = self.links[i];
        let changed = changed || !old.same_evaluation(l, &self.k_lin(&old), k_lin);
        let mut l = Link {
            stale: old.stale || changed,
            ..*l
        };
        self.store_k_lin(&mut l, *k_lin);
        self.links[i] = l;
        self.rays += *rays as u64;
        changed
    }

    /// A link evaluated again with the current geometry (its ends unchanged); returns
    /// it, the rays cast and its linear coefficients (for [`Solver::store_k_lin`]).
    pub(crate) fn reevaluate(&self, mut l: Link) -> (Link, u32, [f32; 8]) {
        match (l.receiver, l.source) {
            (Node::Element(r), Node::Element(s)) => {
                let (e, k_lin) = self.element_form_factor(r, s);
                l.k = e.f;
                l.visibility = e.visibility;
                l.visibility_uncertainty = e.visibility_uncertainty;
                l.error = e.error;
                l.error_source = e.error_source;
                (l, e.rays, k_lin)
            }
            _ => {
                let (v, rays) = if self.settings.shadows {
                    self.cluster_visibility(&l)
                } else {
                    (1.0, 0)
                };
                l.visibility = v;
                l.visibility_uncertainty = v.min(1.0 - v);
                (l, rays, [0.0; 8])
            }
        }
    }

    /// The nodes the hierarchy starts from: the root cluster, or every side root without
    /// clustering.
    fn top_nodes(&self) -> Vec<Node> {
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
    fn ancestors(&self, n: Node, parents: &[u32]) -> Vec<ClusterId> {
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
    fn uncovered(&self, covered: &[Node], parents: &[u32]) -> Vec<Node> {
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

    /// Point-light links after lights or polygons changed: the links of moved lights and
    /// of moved surfaces start again from the side roots; the others are re-evaluated
    /// where their shaft meets a moved box. Returns, per light link after the change,
    /// whether it was re-evaluated, and the sides whose light links changed.
    fn update_light_links(
        &mut self,
        moved: &[bool],
        light_moved: &[bool],
        boxes: &[Aabb],
        report: &mut UpdateReport,
    ) -> (Vec<bool>, Vec<u32>) {
        let nl = self.lights.len() as u32;
        let before = self.light_links.len();
        let els = &self.elements;
        let mut dirty = Vec::new();
        self.light_links.retain(|l| {
            let keep = l.light < nl
                && !light_moved[l.light as usize]
                && !moved[els.get(l.receiver).side as usize];
            if !keep {
                dirty.push(els.get(l.receiver).side);
            }
            keep
        });
        let removed = before - self.light_links.len();
        // Shadows of moved objects on static receivers.
        let re: Vec<usize> = (0..self.light_links.len())
            .into_par_iter()
            .with_min_len(1024)
            .filter(|&i| {
                let l = &self.light_links[i];
                let p = self.lights[l.light as usize].position;
                let rb = self.elements.get(l.receiver).polygon.aabb();
                let pb = Aabb { min: p, max: p };
                if !extent_meets_any(&pb, &rb, boxes) {
                    return false;
                }
                let shaft = Shaft::from_point(p, &rb);
                boxes.iter().any(|b| shaft.overlaps(b))
            })
            .collect();
        let fresh: Vec<(f32, f32, u32, [f32; 2])> = re
            .par_iter()
            .with_min_len(8)
            .map(|&i| {
                let l = &self.light_links[i];
                self.light_irradiance(l.light, l.receiver)
            })
            .collect();
        let mut changed = Vec::with_capacity(re.len());
        for (&i, &(k, err, rays, k_lin)) in re.iter().zip(&fresh) {
            let l = &mut self.light_links[i];
            if l.k != k || l.error != err || l.k_lin != k_lin {
                changed.push(i);
            }
            l.k = k;
            l.error = err;
            l.k_lin = k_lin;
            self.rays += rays as u64;
        }
        // Root links of moved lights and of moved surfaces.
        let mut new = Vec::new();
        for (li, l) in self.lights.iter().enumerate() {
            for (si, s) in self.sides.iter().enumerate() {
                if !(light_moved[li] || moved[si]) || self.hidden[si] {
                    continue;
                }
                if s.polygon.normal.dot(l.position - s.polygon.vertices[0]) > 0.0 {
                    new.push(LightLink {
                        light: li as u32,
                        receiver: self.side_info[si].root,
                        k: 0.0,
                        error: 0.0,
                        k_lin: [0.0; 2],
                    });
                }
            }
        }
        let new = self.evaluate_light_links(new);
        report.light_links_changed += removed + changed.len() + new.len();
        let mut touched = vec![false; self.light_links.len() + new.len()];
        for &i in &changed {
            touched[i] = true;
            dirty.push(self.elements.get(self.light_links[i].receiver).side);
        }
        dirty.extend(new.iter().map(|l| self.elements.get(l.receiver).side));
        self.light_links.extend(new);
        (touched, dirty)
    }
}

/// The result of [`Solver::audit_links`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct LinkAudit {
    /// Links and point-light links evaluated again.
    pub checked: usize,
    /// Those whose stored coefficient differs from the fresh one beyond round-off.
    pub stale: usize,
    /// The largest difference found (form factor or visibility, absolute).
    pub worst: f32,
}

impl Solver {
    /// Evaluates every link and point-light link again with the current geometry and
    /// counts those whose stored form factor (element links), visibility (cluster links)
    /// or irradiance per lumen (light links) differs from the fresh value: after
    /// [`Solver::update`] there must be none, or a change of visibility was missed. As
    /// expensive as the initial linking: a diagnostic and a test oracle.
    pub fn audit_links(&self) -> LinkAudit {
        let close = |a: f32, b: f32| (a - b).abs() <= 1e-6 + 1e-4 * a.abs().max(b.abs());
        let diffs: Vec<Option<f32>> = self
            .links
            .par_iter()
            .filter(|l| !l.dead)
            .map(|l| {
                let (fresh, ..) = self.reevaluate(*l);
                let (a, b) = if l.is_element_link() {
                    (l.k, fresh.k)
                } else {
                    (l.visibility, fresh.visibility)
                };
                (!close(a, b)).then_some((a - b).abs())
            })
            .chain(self.light_links.par_iter().map(|l| {
                let (k, ..) = self.light_irradiance(l.light, l.receiver);
                (!close(l.k, k)).then_some((l.k - k).abs())
            }))
            .collect();
        LinkAudit {
            checked: diffs.len(),
            stale: diffs.iter().flatten().count(),
            worst: diffs.iter().flatten().copied().fold(0.0, f32::max),
        }
    }
}

/// What [`Solver::audit_pairs`] found.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PairAudit {
    /// Ordered pairs of leaf elements examined.
    pub pairs: usize,
    /// Pairs reached by more than one link (light counted twice).
    pub doubled: usize,
    /// Pairs of leaves each clearly in front of the other, on different polygons and
    /// not hidden, that no link reaches (light lost).
    pub missing: usize,
}

impl Solver {
    /// Checks that the links partition the interactions: every ordered pair of leaf
    /// elements (receiver point, source point) is reached by at most one link — its
    /// receiver end containing the receiving leaf (the element or an ancestor, or a
    /// cluster holding its side), its source end the source leaf — and by exactly one
    /// when the two leaves face each other. After [`Solver::update`] removed, kept and
    /// re-linked links, a violation means light counted twice or lost. O(leaves² ×
    /// depth²): a test oracle for small scenes.
    #[doc(hidden)]
    pub fn audit_pairs(&self) -> PairAudit {
        // Per pair of ends, how many links join them (twice is already light doubled).
        let mut linked = std::collections::HashMap::<crate::link::Ends, usize>::new();
        for l in self.links.iter().filter(|l| !l.dead) {
            *linked.entry(l.ends()).or_default() += 1;
        }
        let parents = self.cluster_parents();
        let els = &self.elements.elements;
        // Per leaf: the codes of every node containing it.
        let leaves: Vec<u32> = (0..els.len() as u32)
            .filter(|&e| els[e as usize].is_leaf() && !self.is_hidden(els[e as usize].side))
            .collect();
        let containing: Vec<Vec<u32>> = leaves
            .iter()
            .map(|&e| {
                let mut out = Vec::new();
                let mut x = Some(Node::Element(ElementId(e)));
                while let Some(n) = x {
                    out.push(n.code());
                    x = self.parent(n, &parents);
                }
                out
            })
            .collect();
        let facing = |a: &Polygon, b: &Polygon| {
            let size = a.area.sqrt().max(b.area.sqrt());
            a.normal.dot(b.centroid() - a.centroid()) > 0.05 * size
                && b.normal.dot(a.centroid() - b.centroid()) > 0.05 * size
        };
        let (doubled, missing): (usize, usize) = (0..leaves.len())
            .into_par_iter()
            .map(|i| {
                let (mut doubled, mut missing) = (0, 0);
                let er = &els[leaves[i] as usize];
                for (j, &s) in leaves.iter().enumerate() {
                    let es = &els[s as usize];
                    if self.sides[er.side as usize].input == self.sides[es.side as usize].input {
                        continue;
                    }
                    let mut n = 0;
                    for &a in &containing[i] {
                        for &b in &containing[j] {
                            n += linked.get(&(((a as u64) << 32) | b as u64)).unwrap_or(&0);
                        }
                    }
                    doubled += (n > 1) as usize;
                    missing += (n == 0 && facing(&er.polygon, &es.polygon)) as usize;
                }
                (doubled, missing)
            })
            .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
        PairAudit {
            pairs: leaves.len() * leaves.len(),
            doubled,
            missing,
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::test_scenes::panel_room;
    use crate::{Input, Settings, Solver};

    #[test]
    fn a_rigid_motion_is_found_and_a_reshaping_is_not() {
        use super::Rigid;
        use glam::{Mat3, Vec3};
        let old = [
            vec![
                Vec3::new(1.0, 2.0, 0.0),
                Vec3::new(1.5, 2.0, 0.0),
                Vec3::new(1.5, 2.4, 0.0),
            ],
            vec![
                Vec3::new(1.0, 2.0, 0.8),
                Vec3::new(1.2, 2.3, 0.9),
                Vec3::new(1.1, 2.1, 0.3),
            ],
        ];
        let (r, t) = (Mat3::from_rotation_z(0.4), Vec3::new(0.3, -0.2, 0.0));
        let new: Vec<Vec<Vec3>> = old
            .iter()
            .map(|p| p.iter().map(|&v| r * v + t).collect())
            .collect();
        let pairs = || {
            old.iter()
                .zip(&new)
                .map(|(a, b)| (a.as_slice(), b.as_slice()))
        };
        let m = Rigid::of(pairs()).expect("a turn and a shift are rigid");
        assert!(m.turns());
        for v in old.iter().flatten() {
            assert!((m.r * *v + m.t - (r * *v + t)).length() < 1e-5);
        }
        // One polygon shifted twice as far as the other: torn apart, not rigid.
        let torn: Vec<Vec<Vec3>> = old
            .iter()
            .enumerate()
            .map(|(k, p)| p.iter().map(|&v| v + t * (1 + k) as f32).collect())
            .collect();
        assert!(Rigid::of(
            old.iter()
                .zip(&torn)
                .map(|(a, b)| (a.as_slice(), b.as_slice()))
        )
        .is_none());
        // A pure shift does not turn.
        let shifted: Vec<Vec<Vec3>> = old
            .iter()
            .map(|p| p.iter().map(|&v| v + t).collect())
            .collect();
        let m = Rigid::of(
            old.iter()
                .zip(&shifted)
                .map(|(a, b)| (a.as_slice(), b.as_slice())),
        )
        .unwrap();
        assert!(!m.turns());
    }

    /// `count_sides` (prefix sums over the packed side order) counts what a walk of the
    /// cluster tree down to its side roots counts, for every cluster.
    #[test]
    fn side_counts_match_a_walk_of_the_cluster_tree() {
        use crate::cluster::ClusterId;
        use crate::link::Node;
        let s = Solver::new(
            &crate::test_scenes::cluttered_panel_room(0.0, 0.0),
            Settings::default(),
        )
        .unwrap();
        let n = s.sides.len();
        eprintln!("{} clusters, {n} sides", s.clusters.clusters.len());
        assert!(s.clusters.clusters.len() > 3 && n > 10);
        let walk = |c: ClusterId, flag: &[bool]| {
            let mut stack = vec![Node::Cluster(c)];
            let mut count = 0;
            while let Some(x) = stack.pop() {
                match x {
                    Node::Cluster(k) => stack.extend_from_slice(s.clusters.children_of(k)),
                    Node::Element(e) => count += flag[s.elements.get(e).side as usize] as u32,
                }
            }
            count
        };
        for flag in [
            vec![true; n],
            (0..n).map(|k| k % 3 == 1).collect::<Vec<_>>(),
            (0..n).map(|k| k == n - 1).collect(),
        ] {
            let counts = s.count_sides(&flag);
            for c in 0..s.clusters.clusters.len() {
                assert_eq!(counts[c], walk(ClusterId(c as u32), &flag), "cluster {c}");
            }
        }
    }

    /// The cluttered panel room with its lamp moved by `dx`.
    fn lamp_at(dx: f32) -> Input {
        crate::test_scenes::cluttered_panel_room(0.0, dx)
    }

    /// The room with its lamp in place, solved.
    fn solved_lamp_room() -> Solver {
        let mut s = Solver::new(&lamp_at(0.0), Settings::default()).unwrap();
        s.solve();
        s
    }

    /// The area-weighted mean and the largest relative difference of the elements'
    /// radiosity (summed over channels) between two solvers of the same elements, `b`
    /// the reference.
    fn radiosity_difference(a: &Solver, b: &Solver) -> (f32, f32) {
        let (mut worst, mut sum, mut total) = (0.0f32, 0.0f32, 0.0f32);
        for (ea, eb) in a.elements.elements.iter().zip(&b.elements.elements) {
            let (x, y) = (ea.b.iter().sum::<f32>(), eb.b.iter().sum::<f32>());
            worst = worst.max((x - y).abs() / y.max(1.0));
            sum += (x - y).abs() * ea.polygon.area;
            total += y * ea.polygon.area;
        }
        (sum / total, worst)
    }

    /// The first updated solution after a luminaire moved corrects the cached deposits
    /// of the clusters it lights by the difference of their changed links
    /// (`gather_and_push_pull_local`): the radiosity it gives is that of gathering those
    /// clusters' links afresh, within the second-order change of the other sources.
    #[test]
    fn corrected_cluster_deposits_match_a_fresh_gather() {
        let (mut a, mut b) = (solved_lamp_room(), solved_lamp_room());
        // Gathered (not by differences, `crate::delta`), with corrections or without.
        use crate::delta::GATHERED_FIRST_UPDATE;
        use crate::pushpull::EXACT_FIRST_UPDATE;
        GATHERED_FIRST_UPDATE.with(|e| e.set(true));
        let ra = a.update(&lamp_at(0.3)).unwrap();
        EXACT_FIRST_UPDATE.with(|e| e.set(true));
        let rb = b.update(&lamp_at(0.3)).unwrap();
        EXACT_FIRST_UPDATE.with(|e| e.set(false));
        GATHERED_FIRST_UPDATE.with(|e| e.set(false));
        assert!(ra.clusters_corrected > 0, "{ra:?}");
        assert_eq!(rb.clusters_corrected, 0, "{rb:?}");
        assert_eq!(ra.sides_updated, rb.sides_updated);
        let (mean, worst) = radiosity_difference(&a, &b);
        assert!(mean < 1e-5, "mean relative difference {mean}");
        assert!(worst < 5e-3, "largest relative difference {worst}");
        // The light did move: the first updated solution differs from the one before.
        let (moved, _) = radiosity_difference(&a, &solved_lamp_room());
        assert!(moved > 30.0 * mean, "{moved} vs {mean}");
    }

    /// The first updated solution by differences (`crate::delta`: the changed links'
    /// new minus old gathers added to their receivers' irradiance) gives the radiosity
    /// of gathering the sides they reach afresh, within the second-order change of the
    /// other sources — after a luminaire moved, and again after a second move with no
    /// iteration between (the irradiance stays the sum of the links' gathers).
    #[test]
    fn differences_match_a_fresh_gather() {
        let compare = radiosity_difference;
        let (mut a, mut b) = (solved_lamp_room(), solved_lamp_room());
        use crate::pushpull::EXACT_FIRST_UPDATE;
        for (step, dx) in [0.3, 0.5].into_iter().enumerate() {
            let ra = a.update(&lamp_at(dx)).unwrap();
            EXACT_FIRST_UPDATE.with(|e| e.set(true));
            let rb = b.update(&lamp_at(dx)).unwrap();
            EXACT_FIRST_UPDATE.with(|e| e.set(false));
            assert!(ra.links_by_differences > 0, "step {step}: {ra:?}");
            assert_eq!(rb.links_by_differences, 0, "step {step}: {rb:?}");
            assert_eq!(ra.sides_updated, rb.sides_updated);
            let (mean, worst) = compare(&a, &b);
            assert!(mean < 1e-5, "step {step}: mean relative difference {mean}");
            assert!(
                worst < 2e-3,
                "step {step}: largest relative difference {worst}"
            );
            // The light did move: the first updated solution differs from the one before.
            let (moved, _) = compare(&a, &solved_lamp_room());
            assert!(moved > 30.0 * mean, "step {step}: {moved} vs {mean}");
        }
        // An iteration after them gathers everything again.
        a.iterate();
        b.iterate();
        let (mean, _) = compare(&a, &b);
        assert!(mean < 1e-4, "after an iteration: {mean}");
    }

    #[test]
    fn the_pair_audit_sees_light_counted_twice_or_lost() {
        let mut s = Solver::new(&panel_room(0.0), Settings::default()).unwrap();
        s.solve();
        let clean = s.audit_pairs();
        assert!(
            clean.pairs > 100 && clean.doubled == 0 && clean.missing == 0,
            "{clean:?}"
        );
        // A link given twice doubles its pairs; a link taken away loses them.
        let i = (0..s.links.len())
            .find(|&i| s.links[i].is_element_link())
            .unwrap();
        let link = s.links[i];
        s.links.push(link);
        assert!(s.audit_pairs().doubled > 0);
        s.links.pop();
        s.links.remove(i);
        let lost = s.audit_pairs();
        assert!(lost.missing > 0 && lost.doubled == 0, "{lost:?}");
    }
}
