//! Shafts: the convex volume of all segments between two boxes [Haines & Wallace,
//! *Shaft culling for efficient ray-cast radiosity*, EGWR 1991].
//!
//! A link's light travels along segments from its source to its receiver, so only an
//! object meeting the convex hull of the two ends can change the link's visibility. When
//! an object moves, a link whose shaft misses the object's old and new bounding boxes
//! keeps its visibility ([`crate::Solver::update`]; Drettakis & Sillion 1997's
//! line-space traversal tests the same shafts).
//!
//! The shaft of two boxes `A` and `B` is their extent box (the box of `A ∪ B`) cut by
//! bridge planes. Seen along an axis `k`, the two boxes project to rectangles in the plane
//! of the other two axes `(i, j)`; at a corner of the extent rectangle — `(min or max of
//! i, min or max of j)` — where one box gives the extreme along `i` and the other along
//! `j`, the hull of the rectangles has an edge joining the two boxes' corners of that
//! kind, and the plane through it parallel to `k` bounds the shaft. Each such prism
//! contains every segment between the boxes (its projection lies in the hull of the two
//! rectangles), so the intersection is conservative: it contains the convex hull, and is
//! equal to it for boxes (at most 12 planes, usually 4 to 8).
//!
//! A box is tested against a plane with its corner nearest to the plane's outside, one
//! dot product per plane [Haines & Wallace §4]: the box is outside the shaft when it is
//! outside the extent box or wholly outside one plane. The test may say "overlaps" for a
//! box just outside the shaft near one of its edges, never "misses" for a box inside.

use glam::Vec3;

use crate::geometry::Aabb;

/// Most bridge planes: 3 axis pairs × 4 corners.
const MAX_PLANES: usize = 12;

/// A plane `n · x ≤ d` bounding a shaft (inside is `≤`).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Plane {
    n: Vec3,
    d: f32,
}

/// The convex volume of all segments between two boxes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shaft {
    /// The box of both ends.
    pub extent: Aabb,
    planes: [Plane; MAX_PLANES],
    count: u8,
    /// Slack of the tests (round-off of the coordinates), m.
    tol: f32,
}

/// The slack of the tests of a shaft with this extent box (round-off of coordinates).
fn slack(extent: &Aabb) -> f32 {
    let magnitude = extent.min.abs().max(extent.max.abs()).max_element();
    16.0 * f32::EPSILON * magnitude + 1e-6 * extent.diagonal()
}

/// The cheap first stage of [`Shaft::overlaps`] without building the shaft: can any of
/// `boxes` meet the extent box of `a` and `b`? When false, none meets their shaft.
pub fn extent_meets_any(a: &Aabb, b: &Aabb, boxes: &[Aabb]) -> bool {
    let extent = a.union(b);
    let tol = slack(&extent);
    boxes.iter().any(|c| extent.overlaps(c, tol))
}

/// A sieve for the extent test of many pairs of boxes against one box (an update's
/// scan of every link against the moved objects' bounds): each box is reduced once to six
/// bits — per axis, does its min side reach below the target's max, does its max side
/// reach above the target's min — and the extent box of a pair can meet the target only
/// when the two boxes' bits together cover all six. Per link the scan then reads one byte
/// per end instead of two boxes.
///
/// Conservative: the bits use the slack of the whole world box, at least the slack of any
/// pair's extent inside it, so a pair that [`extent_meets_any`] accepts always passes;
/// a pair that passes still takes the exact test.
#[derive(Clone, Copy, Debug)]
pub struct ExtentSieve {
    target: Aabb,
    tol: f32,
}

impl ExtentSieve {
    /// All six bits: both sides of the three axes reach the target.
    pub const ALL: u8 = 0b11_1111;

    /// The sieve for pairs of boxes lying in `world` against `target`.
    pub fn new(target: Aabb, world: &Aabb) -> ExtentSieve {
        // Slack grows with the extent's magnitude and diagonal: the world's bounds both.
        ExtentSieve {
            target,
            tol: 1.001 * slack(world),
        }
    }

    /// The six bits of box `b` (which must lie in the world box).
    #[inline]
    pub fn bits(&self, b: &Aabb) -> u8 {
        let (t, tol) = (&self.target, self.tol);
        let mut m = 0u8;
        for axis in 0..3 {
            m |= ((b.min[axis] <= t.max[axis] + tol) as u8) << (2 * axis);
            m |= ((t.min[axis] <= b.max[axis] + tol) as u8) << (2 * axis + 1);
        }
        m
    }

    /// Can the extent box of two boxes with bits `a` and `b` meet the target?
    #[inline]
    pub fn passes(a: u8, b: u8) -> bool {
        (a | b) & Self::ALL == Self::ALL
    }
}

impl Shaft {
    /// The shaft between boxes `a` and `b` (either may be a point, `min == max`).
    pub fn between(a: &Aabb, b: &Aabb) -> Shaft {
        let extent = a.union(b);
        let tol = slack(&extent);
        let mut s = Shaft {
            extent,
            planes: [Plane {
                n: Vec3::ZERO,
                d: 0.0,
            }; MAX_PLANES],
            count: 0,
            tol,
        };
        for (i, j) in [(0usize, 1usize), (1, 2), (2, 0)] {
            // The four corners of the projected extent rectangle: sign −1 is the min side.
            for (si, sj) in [(-1.0f32, -1.0f32), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
                let pick = |bx: &Aabb, axis: usize, sign: f32| {
                    if sign < 0.0 {
                        bx.min[axis]
                    } else {
                        bx.max[axis]
                    }
                };
                let (ai, aj) = (pick(a, i, si), pick(a, j, sj));
                let (bi, bj) = (pick(b, i, si), pick(b, j, sj));
                // Which box is extreme along i (further in the direction `si`) and j.
                let a_ext_i = si * (ai - bi) > 0.0;
                let b_ext_i = si * (bi - ai) > 0.0;
                let a_ext_j = sj * (aj - bj) > 0.0;
                let b_ext_j = sj * (bj - aj) > 0.0;
                if !((a_ext_i && b_ext_j) || (b_ext_i && a_ext_j)) {
                    continue;
                }
                // The edge from a's corner to b's corner; the outward normal is
                // perpendicular to it in the (i, j) plane, pointing towards the corner.
                let (ei, ej) = (bi - ai, bj - aj);
                let (mut ni, mut nj) = (ej, -ei);
                if ni * si + nj * sj < 0.0 {
                    ni = -ni;
                    nj = -nj;
                }
                let len = (ni * ni + nj * nj).sqrt();
                if len <= 0.0 {
                    continue;
                }
                let mut n = Vec3::ZERO;
                n[i] = ni / len;
                n[j] = nj / len;
                let d = n[i] * ai + n[j] * aj;
                s.planes[s.count as usize] = Plane { n, d };
                s.count += 1;
            }
        }
        s
    }

    /// The shaft between a point (a light) and a box.
    pub fn from_point(p: Vec3, b: &Aabb) -> Shaft {
        Shaft::between(&Aabb { min: p, max: p }, b)
    }

    /// Number of bridge planes.
    pub fn planes(&self) -> usize {
        self.count as usize
    }

    /// Is the point inside the shaft (within its slack)?
    pub fn contains(&self, x: Vec3) -> bool {
        let t = self.tol;
        if x.cmplt(self.extent.min - Vec3::splat(t)).any()
            || x.cmpgt(self.extent.max + Vec3::splat(t)).any()
        {
            return false;
        }
        self.planes[..self.count as usize]
            .iter()
            .all(|p| p.n.dot(x) <= p.d + t)
    }

    /// Can the box meet the shaft? False only when it is outside the extent box or wholly
    /// outside one bridge plane (module docs: conservative).
    pub fn overlaps(&self, b: &Aabb) -> bool {
        if !self.extent.overlaps(b, self.tol) {
            return false;
        }
        for p in &self.planes[..self.count as usize] {
            // The corner of `b` furthest inside (smallest n·x).
            let c = Vec3::select(p.n.cmpge(Vec3::ZERO), b.min, b.max);
            if p.n.dot(c) > p.d + self.tol {
                return false;
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bx(min: [f32; 3], max: [f32; 3]) -> Aabb {
        Aabb {
            min: Vec3::from(min),
            max: Vec3::from(max),
        }
    }

    use crate::test_scenes::Rng;

    /// Random boxes and points for the randomised checks.
    impl Rng {
        fn boxed(&mut self, scale: f32) -> Aabb {
            let c = Vec3::new(self.f(), self.f(), self.f()) * 10.0 - 5.0;
            let h = Vec3::new(self.f(), self.f(), self.f()) * scale;
            Aabb {
                min: c - h,
                max: c + h,
            }
        }
        fn inside(&mut self, b: &Aabb) -> Vec3 {
            b.min + (b.max - b.min) * Vec3::new(self.f(), self.f(), self.f())
        }
    }

    #[test]
    fn every_segment_between_the_boxes_lies_inside() {
        let mut rng = Rng(0x9e3779b97f4a7c15);
        for _ in 0..300 {
            let (a, b) = (rng.boxed(2.0), rng.boxed(2.0));
            let s = Shaft::between(&a, &b);
            for _ in 0..50 {
                let (p, q, t) = (rng.inside(&a), rng.inside(&b), rng.f());
                let x = p + (q - p) * t;
                assert!(s.contains(x), "{a:?} {b:?} {x}");
                // A tiny box around a point of a segment overlaps the shaft.
                let tiny = bx((x - 1e-3).into(), (x + 1e-3).into());
                assert!(s.overlaps(&tiny));
            }
        }
    }

    #[test]
    fn boxes_off_the_diagonal_are_culled() {
        // Two unit boxes along the diagonal of the xy plane: the extent box's two empty
        // corners are outside the hull.
        let a = bx([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]);
        let b = bx([9.0, 9.0, 0.0], [10.0, 10.0, 1.0]);
        let s = Shaft::between(&a, &b);
        assert!(s.planes() >= 2);
        assert!(!s.overlaps(&bx([8.0, 0.0, 0.0], [9.0, 1.0, 1.0])));
        assert!(!s.overlaps(&bx([0.0, 8.0, 0.0], [1.0, 9.0, 1.0])));
        assert!(s.overlaps(&bx([4.5, 4.5, 0.4], [5.5, 5.5, 0.6])));
        // Outside the extent box.
        assert!(!s.overlaps(&bx([4.5, 4.5, 2.0], [5.5, 5.5, 3.0])));
        // Beside the hull but inside the extent box: culled by a bridge plane.
        assert!(!s.overlaps(&bx([6.0, 1.0, 0.0], [7.0, 2.0, 1.0])));
    }

    #[test]
    fn randomised_culling_is_conservative_and_useful() {
        // Brute force: a box that contains a point of some segment must overlap; count
        // how many boxes away from every segment are culled (the shaft is useful).
        let mut rng = Rng(12345);
        let (mut culled, mut missed) = (0, 0);
        for _ in 0..200 {
            let (a, b) = (rng.boxed(1.0), rng.boxed(1.0));
            let s = Shaft::between(&a, &b);
            for _ in 0..20 {
                let c = rng.boxed(0.5);
                let mut hit = false;
                for _ in 0..200 {
                    let (p, q, t) = (rng.inside(&a), rng.inside(&b), rng.f());
                    let x = p + (q - p) * t;
                    if x.cmpge(c.min).all() && x.cmple(c.max).all() {
                        hit = true;
                        break;
                    }
                }
                if hit {
                    assert!(s.overlaps(&c), "{a:?} {b:?} {c:?}");
                } else if s.extent.overlaps(&c, 0.0) {
                    // Inside the extent box but met by no sampled segment: the bridge
                    // planes should cull most of these.
                    missed += 1;
                    culled += !s.overlaps(&c) as usize;
                }
            }
        }
        assert!(missed > 100 && 2 * culled > missed, "{culled}/{missed}");
    }

    #[test]
    fn the_extent_sieve_keeps_every_pair_the_extent_test_keeps() {
        // Boxes touching the target within round-off included: pairs the sieve rejects
        // are rejected by the exact test; it still rejects most pairs far from it.
        let mut rng = Rng(0x5eed);
        let world = bx([-6.0, -6.0, -6.0], [6.0, 6.0, 6.0]);
        let (mut kept, mut rejected) = (0, 0);
        for _ in 0..100 {
            let target = rng.boxed(0.3);
            let sieve = ExtentSieve::new(target, &world);
            let near = bx(
                (target.max + Vec3::new(0.0, -0.1, -0.1)).into(),
                (target.max + 0.5).into(),
            );
            for k in 0..200 {
                let a = if k == 0 { near } else { rng.boxed(0.5) };
                let b = rng.boxed(0.5);
                let exact = extent_meets_any(&a, &b, &[target]);
                let sieved = ExtentSieve::passes(sieve.bits(&a), sieve.bits(&b));
                assert!(sieved || !exact, "{a:?} {b:?} {target:?}");
                kept += (sieved && !exact) as usize;
                rejected += !sieved as usize;
            }
        }
        // Conservative only by the slack: nearly every pair it keeps is met.
        assert!(
            rejected > 5_000 && kept < 100,
            "{rejected} rejected, {kept} kept wrongly"
        );
    }

    #[test]
    fn point_shafts_for_lights() {
        let s = Shaft::from_point(
            Vec3::new(0.0, 0.0, 3.0),
            &bx([-1.0, -1.0, 0.0], [1.0, 1.0, 0.0]),
        );
        assert!(s.overlaps(&bx([-0.1, -0.1, 1.5], [0.1, 0.1, 1.6])));
        assert!(!s.overlaps(&bx([0.9, 0.9, 2.5], [1.0, 1.0, 2.6])));
    }
}
