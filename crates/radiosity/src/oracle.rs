//! The refinement oracle: BF refinement relative to the emitted power, with a minimum
//! element area (§3.2.2 of the paper, [HSA91], [BW96 §4.2]).

use crate::element::ElementId;
use crate::link::{Link, Node};
use crate::params::Norm;
use crate::solver::Solver;

/// What to do with a link.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    /// Accurate enough (or nothing left to split).
    Keep,
    /// Replace by links from the receiver's children.
    SplitReceiver,
    /// Replace by links to the source's children.
    SplitSource,
    /// A cluster self-link: replace by every ordered pair of children, children's
    /// self-links included [SILL95 §III-B].
    SplitSelf,
}

impl Solver {
    /// The error a link may cause at its receiver (max over channels), in the oracle's
    /// norm: power (lm) or radiosity (lm/m²).
    ///
    /// Element links: `A_r · max_c(ρ_r,c · B_s,c) · ΔK` (power), with `ΔK` the
    /// constant-basis link error (Eq. (13) estimated with the constant basis), the larger
    /// of its receiver-side and source-side estimates. Cluster
    /// links: `ρ_max · P̂`, with `P̂` a bound of the power they can carry whatever the
    /// orientations and visibility inside the two ends (every source surface facing every
    /// receiving surface across the gap between their boxes, [SAG94]); divided by `A_r` in
    /// the radiosity norm. The α estimate itself is not an error bound: seen along one
    /// direction a side face gets nothing. A cluster end's `Σ B A` is the one summed at
    /// the start of the last fold or refinement (the radiosities the oracle judges).
    pub fn link_error(&self, l: &Link) -> f32 {
        match (l.receiver, l.source) {
            (Node::Element(r), Node::Element(s)) => {
                let e = self.element_link_error(l, r, s);
                match self.settings.norm {
                    Norm::Power => e * self.elements.get(r).polygon.area,
                    Norm::Radiosity => e,
                }
            }
            _ => {
                let rho = match l.receiver {
                    Node::Element(r) => self.sides[self.elements.get(r).side as usize].rho,
                    Node::Cluster(c) => self.clusters.clusters[c.0 as usize].rho_max,
                };
                let p = self.cluster_transfer_bound(l);
                let e = (0..3).map(|c| rho[c] * p[c]).fold(0.0, f32::max);
                match self.settings.norm {
                    Norm::Power => e,
                    Norm::Radiosity => e / self.node_area(l.receiver),
                }
            }
        }
    }

    /// Is an element link's contribution negligible whatever its relative error? In the
    /// radiosity norm: `ρ B_s ΔK ≤ floor · ε · B_ref`, so that small elements do not
    /// escape the relative criterion just by being small (their errors add up along
    /// the chain of their ancestors' links).
    fn negligible(&self, l: &Link, threshold: f32) -> bool {
        let (Node::Element(r), Node::Element(s)) = (l.receiver, l.source) else {
            return false;
        };
        self.element_link_error(l, r, s) <= self.relative_floor(threshold)
    }

    /// `max_c(ρ_r,c · B_s,c) · ΔK` of the element link `l` from `s` to `r`: the error it
    /// may cause at its receiver in the radiosity norm, with `ΔK` the larger of its
    /// receiver-side and source-side estimates (Eq. (13) estimated with the constant
    /// basis).
    fn element_link_error(&self, l: &Link, r: ElementId, s: ElementId) -> f32 {
        let er = self.elements.get(r);
        let bs = self.elements.get(s).b;
        let rho = self.sides[er.side as usize].rho;
        (0..3).map(|c| rho[c] * bs[c]).fold(0.0, f32::max) * l.error.max(l.error_source)
    }

    /// The error below which an element link is accepted whatever its relative error
    /// ([`crate::Settings::relative_floor`] times the threshold, in the radiosity norm
    /// even when the oracle's is the power norm).
    fn relative_floor(&self, threshold: f32) -> f32 {
        match self.settings.norm {
            Norm::Power => self.settings.relative_floor * self.settings.accuracy * self.b_ref,
            Norm::Radiosity => self.settings.relative_floor * threshold,
        }
    }

    /// The refinement threshold `ε·Φ` (or `ε·B_ref`) in the oracle's norm.
    pub(crate) fn threshold(&self) -> f32 {
        self.settings.accuracy
            * match self.settings.norm {
                Norm::Power => self.phi,
                Norm::Radiosity => self.b_ref,
            }
    }

    /// A split the budget may not defer: cluster self-links and cluster links whose ends
    /// overlap (they carry no energy or no valid bound until split).
    pub(crate) fn forced_split(&self, l: &Link) -> bool {
        if l.receiver == l.source {
            return true;
        }
        !l.is_element_link()
            && self
                .node_bounds(l.receiver)
                .overlaps(&self.node_bounds(l.source), 0.0)
    }

    /// How far a link is from acceptance, for the refinement budget: the larger of its
    /// error over the threshold and, for element links failing only the relative
    /// criterion, its error over the floor below which that criterion is waived. Above 1
    /// for every link the oracle wants split (forced splits aside).
    pub(crate) fn split_priority(&self, l: &Link, threshold: f32) -> f32 {
        let mut p = self.link_error(l) / threshold.max(f32::MIN_POSITIVE);
        if let (Node::Element(r), Node::Element(s)) = (l.receiver, l.source) {
            let e = self.element_link_error(l, r, s);
            p = p.max(e / self.relative_floor(threshold).max(f32::MIN_POSITIVE));
        }
        p
    }

    /// The oracle's decision for one link against `threshold = ε·Φ`.
    pub(crate) fn decide(&self, l: &Link, threshold: f32) -> Action {
        if l.receiver == l.source {
            return match l.receiver {
                Node::Cluster(_) => Action::SplitSelf,
                Node::Element(_) => Action::Keep,
            };
        }
        let r_cluster = matches!(l.receiver, Node::Cluster(_));
        let s_cluster = matches!(l.source, Node::Cluster(_));
        if r_cluster || s_cluster {
            // Overlapping ends cannot use the α bounds: always refine the cluster end.
            let (br, bs) = (self.node_bounds(l.receiver), self.node_bounds(l.source));
            if br.overlaps(&bs, 0.0) {
                return if r_cluster && (!s_cluster || br.diagonal() >= bs.diagonal()) {
                    Action::SplitReceiver
                } else {
                    Action::SplitSource
                };
            }
        }
        let err = self.link_error(l);
        // Cluster links carry no visibility and one direction: their whole power is their
        // error, and like element links with a large relative error they are accepted
        // only below the floor.
        let relative_ok = if l.is_element_link() {
            l.error.max(l.error_source) <= self.settings.relative_error * l.k
                || self.negligible(l, threshold)
        } else {
            err <= self.settings.relative_floor * threshold
        };
        if err <= threshold && relative_ok {
            return Action::Keep;
        }
        let can = |n: Node| match n {
            Node::Cluster(_) => true,
            Node::Element(e) => self.can_split(e),
        };
        let (cr, cs) = (can(l.receiver), can(l.source));
        // Split where the kernel varies most: by the two error estimates for element
        // links, by area otherwise [HSA91].
        let receiver_first = if l.is_element_link() {
            l.error >= l.error_source
        } else {
            self.node_area(l.receiver) >= self.node_area(l.source)
        };
        if cr && (receiver_first || !cs) {
            Action::SplitReceiver
        } else if cs {
            Action::SplitSource
        } else {
            Action::Keep
        }
    }
}
