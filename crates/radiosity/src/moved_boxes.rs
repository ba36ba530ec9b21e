//! The boxes an update moved objects through, kept for the next iteration's
//! re-evaluation of the links from non-emitting sources (`update`, step 4).

use rayon::prelude::*;
use serde::Serialize;

use crate::bvh::Bvh;
use crate::geometry::{Aabb, Polygon};
use crate::shaft::ExtentSieve;

/// The boxes an update moved objects through, kept until the links from non-emitting
/// sources have been examined against them ([`Solver::reevaluate_deferred`]).
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub(crate) struct MovedBoxes {
    /// Per moved object, its bounding box before the move, then after it.
    pub(crate) boxes: Vec<Aabb>,
    /// Per entry of `boxes`, the object's polygons then (a chair's box is mostly air: a
    /// shaft through the box between its legs meets none of them).
    pub(crate) polygons: Vec<Vec<Polygon>>,
    /// The sides whose own rays may change (moved, uncovered, newly hidden, or with a
    /// moved coverer), sorted.
    pub(crate) sides: Vec<u32>,
    /// The union of `boxes`: a link whose extent misses it misses each of them.
    pub(crate) all: Aabb,
    /// When every moved side moved by one rigid motion: the links between two of them
    /// are examined against the static polygons near them instead of these boxes.
    #[serde(default)]
    pub(crate) rigid: Option<RigidMove>,
}

/// What the links inside a rigidly moved object are examined against
/// ([`MovedBoxes::rigid`]): their ends moved along, so only a static polygon near the
/// object, or a change of an end's coverage, can change one of their rays.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub(crate) struct RigidMove {
    /// Per side: moved by the motion.
    pub(crate) moved: Vec<bool>,
    /// Per side: moved, and its coverage by stacked polygons changed.
    pub(crate) recovered: Vec<bool>,
    /// The static polygons near the object before (carried into the object's new frame
    /// by the motion) and after the move.
    pub(crate) near: Vec<Polygon>,
}

impl MovedBoxes {
    pub(crate) fn new(
        boxes: Vec<Aabb>,
        polygons: Vec<Vec<Polygon>>,
        sides: Vec<u32>,
    ) -> MovedBoxes {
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
    pub(crate) fn sieve_bits(&self, node_boxes: &[Aabb]) -> Vec<u8> {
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
    pub(crate) fn changed_flags(&self, sides: usize) -> Vec<bool> {
        let mut flag = vec![false; sides];
        for &s in &self.sides {
            flag[s as usize] = true;
        }
        flag
    }

    /// The hierarchy of every moved polygon, before and after, for
    /// [`MovedBoxes::meets`].
    pub(crate) fn polygon_bvh(&self) -> Bvh {
        let all: Vec<Polygon> = self.polygons.iter().flatten().copied().collect();
        Bvh::build_median(&all)
    }
}
