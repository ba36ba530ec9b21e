//! Links: interactions between a receiver and a source node, in flat arrays.

use crate::cluster::ClusterId;
use crate::element::ElementId;

/// [`Link::lin`] of a link with no linear coefficients stored (all zero).
pub const NO_LIN: u32 = u32::MAX;

/// A link end: an element of a patch quadtree or a cluster.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub enum Node {
    /// A surface element.
    Element(ElementId),
    /// A cluster (group of surfaces).
    Cluster(ClusterId),
}

/// A gathering link `receiver ← source` [HSA91; SAG94].
///
/// Between two elements, `k` is the constant-basis interaction coefficient of Eq. (7)
/// normalised by the receiver's area (the form factor `F_rs`, visibility included), so
/// that Eq. (9) gathers `h_r += k · B_s`. A link with a cluster at either end carries no
/// stored coefficient: it transfers with oriented (α) bounds evaluated at gather time
/// ([`crate::gather`]), and its error is the power it carries.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Link {
    /// Receiving node.
    pub receiver: Node,
    /// Source node.
    pub source: Node,
    /// `F_rs` with visibility (element links only).
    pub k: f32,
    /// Visibility in [0, 1]; for cluster links the fraction of unblocked rays between up
    /// to 4 × 4 representative surface centroids of the two ends.
    pub visibility: f32,
    /// Uncertainty of the visibility in [0, ½].
    pub visibility_uncertainty: f32,
    /// Error estimate of `k` (constant basis, Eq. (11)–(13)); see
    /// [`crate::form_factor::FormFactorEstimate::error`].
    pub error: f32,
    /// Error estimate over the source end (reciprocity); see
    /// [`crate::form_factor::FormFactorEstimate::error_source`].
    pub error_source: f32,
    /// Linear basis: where the other coefficients `K_ij` are (receiver function i,
    /// source function j; row-major without `K_00 = k`: `K_01, K_02, K_10, K_11, K_12,
    /// K_20, K_21, K_22`, normalised like `k`) in the solver's arena
    /// ([`crate::Solver::k_lin`]); [`NO_LIN`]: all zero (the constant basis, cluster
    /// links). Out of the link: with them a link took 72 bytes instead of 44, zeros in
    /// the constant basis, read by every pass over a million links.
    pub lin: u32,
    /// The oracle has not examined the link since it was created or re-evaluated: the
    /// next refinement looks at it whether or not its source's radiosity grew
    /// ([`crate::Solver::iterate`]).
    pub stale: bool,
    /// Removed — by an update (an end moved), or split by refinement — and left in
    /// place, inert (all coefficients and the visibility zero), so that the other links
    /// keep their positions and their receivers' ranges; dropped by the next pass that
    /// moves the links anyway, or once such links are a noticeable share
    /// ([`crate::Solver::iterate`]).
    pub dead: bool,
}

impl Link {
    /// A link with nothing evaluated yet.
    pub fn new(receiver: Node, source: Node) -> Link {
        Link {
            receiver,
            source,
            k: 0.0,
            visibility: 1.0,
            visibility_uncertainty: 0.0,
            error: 0.0,
            error_source: 0.0,
            lin: NO_LIN,
            stale: true,
            dead: false,
        }
    }

    /// The link made inert, in place of its removal ([`Link::dead`]).
    pub(crate) fn killed(self) -> Link {
        Link {
            k: 0.0,
            visibility: 0.0,
            visibility_uncertainty: 0.0,
            error: 0.0,
            error_source: 0.0,
            lin: NO_LIN,
            stale: false,
            dead: true,
            ..self
        }
    }

    /// The same coefficients, visibility and errors as `other` within round-off (a link
    /// evaluated again that no shadow ray changed). Between two static ends a fresh
    /// evaluation repeats the old one bit for bit; between two ends carried by one rigid
    /// motion it does in exact arithmetic only: `f32` vertices a few metres from the
    /// origin move the form factor of centimetre elements by up to ~1e-4 of itself
    /// (allowed: 1e-3 of the coefficients and errors).
    /// Such a link is not a change (no re-examination by the oracle, no fold, no
    /// gather); a shadow ray that changed moves its visibility by far more than 1e-5.
    /// `lin`, `other_lin`: the two links' linear coefficients.
    pub(crate) fn same_evaluation(
        &self,
        other: &Link,
        lin: &[f32; 8],
        other_lin: &[f32; 8],
    ) -> bool {
        let close = |a: f32, b: f32, scale: f32| (a - b).abs() <= 1e-3 * scale + f32::MIN_POSITIVE;
        let k = self.k.abs().max(other.k.abs());
        (self.visibility - other.visibility).abs() <= 1e-5
            && close(self.k, other.k, k)
            && lin
                .iter()
                .zip(other_lin)
                .all(|(&a, &b)| close(a, b, k + a.abs().max(b.abs())))
            && close(self.error, other.error, self.error.max(other.error))
            && close(
                self.error_source,
                other.error_source,
                self.error_source.max(other.error_source),
            )
    }

    /// True when both ends are elements.
    pub fn is_element_link(&self) -> bool {
        matches!(
            (self.receiver, self.source),
            (Node::Element(_), Node::Element(_))
        )
    }
}

/// A link from a point or spot light to a receiving element: `h_r += k · Φ_light`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LightLink {
    /// Light index in [`crate::Input::point_lights`].
    pub light: u32,
    /// Receiving element.
    pub receiver: ElementId,
    /// Mean irradiance over the receiver per lumen of the light (1/m²), shadows included.
    pub k: f32,
    /// Spread of the point irradiance over the receiver's nodes (1/m²).
    pub error: f32,
    /// Linear basis: the projections on `φ₁, φ₂` of the irradiance per lumen (zero with
    /// the constant basis).
    pub k_lin: [f32; 2],
}

/// Both ends of a link packed in one word, `receiver << 32 | source`, each end its
/// element index or its cluster index with the top bit set: what the scans of an update
/// read for every link (8 bytes instead of the link's 72). [`DEAD_ENDS`] marks a link
/// killed in place.
pub(crate) type Ends = u64;

/// The [`Ends`] of a link killed by an update ([`Link::dead`]).
pub(crate) const DEAD_ENDS: Ends = u64::MAX;

pub(crate) const CLUSTER_BIT: u32 = 1 << 31;

impl Node {
    /// The node as one word (see [`Ends`]).
    #[inline]
    pub(crate) fn code(self) -> u32 {
        match self {
            Node::Element(e) => e.0,
            Node::Cluster(c) => c.0 | CLUSTER_BIT,
        }
    }

    /// The node of a [`Node::code`].
    #[inline]
    pub(crate) fn from_code(code: u32) -> Node {
        if code & CLUSTER_BIT != 0 {
            Node::Cluster(ClusterId(code & !CLUSTER_BIT))
        } else {
            Node::Element(ElementId(code))
        }
    }
}

impl Link {
    /// Its packed [`Ends`].
    #[inline]
    pub(crate) fn ends(&self) -> Ends {
        if self.dead {
            DEAD_ENDS
        } else {
            ((self.receiver.code() as u64) << 32) | self.source.code() as u64
        }
    }
}

/// The [`crate::Solver::node_slot`]s of the receiver and the source of packed [`Ends`]
/// (not [`DEAD_ENDS`]) in a solver of `elements` elements, without a branch on the kind
/// of either end (the scans over every link would mispredict it).
#[inline]
pub(crate) fn slots(e: Ends, elements: usize) -> (usize, usize) {
    let slot = |code: u32| (code & !CLUSTER_BIT) as usize + (code >> 31) as usize * elements;
    (slot((e >> 32) as u32), slot(e as u32))
}

/// The receiver and the source of packed [`Ends`] (not [`DEAD_ENDS`]).
#[inline]
pub(crate) fn unpack(e: Ends) -> (Node, Node) {
    (Node::from_code((e >> 32) as u32), Node::from_code(e as u32))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packed_ends_round_trip_and_mark_dead_links() {
        let nodes = [
            Node::Element(ElementId(0)),
            Node::Element(ElementId(123_456)),
            Node::Cluster(ClusterId(0)),
            Node::Cluster(ClusterId(98_765)),
        ];
        for &r in &nodes {
            for &s in &nodes {
                let l = Link::new(r, s);
                assert_eq!(unpack(l.ends()), (r, s));
                assert_ne!(l.ends(), DEAD_ENDS);
                // The slots of a solver with 200,000 elements (`Solver::node_slot`).
                let slot = |n: Node| match n {
                    Node::Element(e) => e.0 as usize,
                    Node::Cluster(c) => 200_000 + c.0 as usize,
                };
                assert_eq!(slots(l.ends(), 200_000), (slot(r), slot(s)));
                let dead = l.killed();
                assert_eq!(dead.ends(), DEAD_ENDS);
                assert_eq!((dead.receiver, dead.source), (r, s));
                assert!(dead.k == 0.0 && dead.visibility == 0.0 && !dead.stale);
            }
        }
    }

    #[test]
    fn a_link_stays_small() {
        // Every iteration passes over the million links of office3 several times
        // (refinement, sort, gathers): their size is memory traffic.
        assert!(
            std::mem::size_of::<Link>() <= 44,
            "{}",
            std::mem::size_of::<Link>()
        );
    }
}
