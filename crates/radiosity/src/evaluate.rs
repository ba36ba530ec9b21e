//! Link evaluation: the form factor, visibility and error of new and re-evaluated links
//! (element pairs by Gauss–Legendre cubature with shadow rays, cluster links through
//! their representative surfaces), and the linear basis' coefficient arena.

use glam::Vec3;

use crate::cluster::ClusterId;
use crate::element::ElementId;
use crate::form_factor::{
    form_factor_polygon_polygon, form_factor_polygon_polygon_linear, FormFactorEstimate,
};
use crate::link::{Link, Node};
use crate::params::Basis;
use crate::solver::Solver;

impl Solver {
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
    pub(crate) fn sample_scans(&self, c: ClusterId) -> impl Iterator<Item = &[u32]> + '_ {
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
}
