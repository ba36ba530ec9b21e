//! The convex hull of two polygons: the exact shaft of an element pair.
//!
//! Every shadow ray of a link joins a point of its source to a point of its receiver, so
//! it lies inside the convex hull of the two polygons (cubature nodes are convex
//! combinations of a polygon's vertices, also on warped quads). When no primitive of the
//! scene enters that hull, every ray is unblocked and none need be cast [Haines &
//! Wallace 1991, "Shaft culling for efficient ray-cast radiosity": the shaft as a proof
//! of visibility]. [`crate::shaft::Shaft`] bounds the segments between two *boxes* (for
//! scene updates); this hull is tighter for polygons that are not axis-aligned, and its
//! test of a primitive is exact up to a slack, not only a box test.
//!
//! The hull's faces are found among the planes through three of the (at most 8)
//! vertices — the two polygons' own planes and those through an edge of one and a vertex
//! of the other — a plane bounding the hull when every vertex lies on one side of it
//! (within the slack).
//! A primitive misses the hull's interior when one of the hull's planes or its own plane
//! separates them (the separating-axis test restricted to face normals: it may say
//! "meets" for a primitive that misses, near an edge of both, never the reverse). A
//! primitive that only touches the hull's boundary — a neighbour sharing an edge with an
//! end, a floor around a floor element — does not enter it.

use glam::{Vec3, Vec4};

use crate::geometry::{Aabb, Polygon};

/// At most this many bounding planes (the hull of 8 points has at most 12 faces).
const MAX_PLANES: usize = 16;

/// The convex hull of two polygons as bounding planes `n · x ≤ d`.
#[derive(Clone, Copy, Debug)]
pub struct ConvexHull {
    /// Its bounding box.
    pub extent: Aabb,
    points: [Vec3; 8],
    len: u8,
    /// The points by coordinate, four per lane group (padded with the first point).
    px: [Vec4; 2],
    py: [Vec4; 2],
    pz: [Vec4; 2],
    normals: [Vec3; MAX_PLANES],
    offsets: [f32; MAX_PLANES],
    /// Per plane, `max(n, 0)` and `min(n, 0)` by component.
    positive: [Vec3; MAX_PLANES],
    negative: [Vec3; MAX_PLANES],
    /// The planes by coordinate, four per lane group (padded with `0 · x ≤ f32::MAX`).
    nx: [Vec4; MAX_PLANES / 4],
    ny: [Vec4; MAX_PLANES / 4],
    nz: [Vec4; MAX_PLANES / 4],
    d: [Vec4; MAX_PLANES / 4],
    count: u8,
    /// Slack of the tests (round-off of the coordinates), m.
    pub tol: f32,
}

impl ConvexHull {
    /// The hull of `a` and `b`; `None` when it is flat (the two polygons coplanar) or has
    /// more faces than the fixed capacity (then cast the rays).
    ///
    /// A face of the hull of two planar convex polygons is the plane of one of them or
    /// holds an edge of one and a vertex of the other, so only those planes are tried
    /// (34 for two quads); a warped quad makes every triple of vertices a candidate.
    pub fn of(a: &Polygon, b: &Polygon) -> Option<ConvexHull> {
        let (na, nb) = (a.verts().len(), b.verts().len());
        let len = na + nb;
        let mut points = [Vec3::ZERO; 8];
        points[..na].copy_from_slice(a.verts());
        points[na..len].copy_from_slice(b.verts());
        let mut h = ConvexHull::empty(&points[..len]);
        let tol = h.tol;
        let diagonal = h.extent.diagonal();
        // Triples whose normal is shorter than this (relative) are collinear.
        let tiny = 1e-6 * diagonal * diagonal;
        let planar =
            |p: &Polygon| p.len == 3 || p.normal.dot(p.vertices[3] - p.vertices[0]).abs() <= tol;
        if planar(a) && planar(b) {
            h.face(0, 1, 2, tiny)?;
            h.face(na, na + 1, na + 2, tiny)?;
            for (first, n, other, m) in [(0, na, na, nb), (na, nb, 0, na)] {
                for e in 0..n {
                    let (i, j) = (first + e, first + (e + 1) % n);
                    for k in other..other + m {
                        h.face(i, j, k, tiny)?;
                    }
                }
            }
        } else {
            h.all_faces(len, tiny)?;
        }
        h.finish()
    }

    /// The hull of up to 8 points (every plane through three of them that bounds the
    /// others is a face); `None` when flat, or for fewer than 4 points.
    pub fn of_points(points: &[Vec3]) -> Option<ConvexHull> {
        if points.len() < 4 || points.len() > 8 {
            return None;
        }
        let mut h = ConvexHull::empty(points);
        let diagonal = h.extent.diagonal();
        h.all_faces(points.len(), 1e-6 * diagonal * diagonal)?;
        h.finish()
    }

    /// Every plane through three of the first `len` points that bounds them all.
    fn all_faces(&mut self, len: usize, tiny: f32) -> Option<()> {
        for i in 0..len {
            for j in i + 1..len {
                for k in j + 1..len {
                    self.face(i, j, k, tiny)?;
                }
            }
        }
        Some(())
    }

    /// The planes by lanes; `None` for fewer than four (a flat hull).
    fn finish(mut self) -> Option<ConvexHull> {
        for m in 0..self.count as usize {
            let (g, lane) = (m / 4, m % 4);
            self.nx[g][lane] = self.normals[m].x;
            self.ny[g][lane] = self.normals[m].y;
            self.nz[g][lane] = self.normals[m].z;
            self.d[g][lane] = self.offsets[m];
            self.positive[m] = self.normals[m].max(Vec3::ZERO);
            self.negative[m] = self.normals[m].min(Vec3::ZERO);
        }
        (self.count >= 4).then_some(self)
    }

    /// The points (at most 8) with no plane yet.
    fn empty(pts: &[Vec3]) -> ConvexHull {
        let mut points = [Vec3::ZERO; 8];
        let len = pts.len().min(8);
        points[..len].copy_from_slice(&pts[..len]);
        let extent = Aabb::from_points(&points[..len]);
        let magnitude = extent.min.abs().max(extent.max.abs()).max_element();
        let diagonal = extent.diagonal();
        let tol = 16.0 * f32::EPSILON * magnitude + 1e-6 * diagonal;
        let lanes = |k: usize| {
            let c = |i: usize| points[if i < len { i } else { 0 }][k];
            [
                Vec4::new(c(0), c(1), c(2), c(3)),
                Vec4::new(c(4), c(5), c(6), c(7)),
            ]
        };
        ConvexHull {
            extent,
            points,
            len: len as u8,
            px: lanes(0),
            py: lanes(1),
            pz: lanes(2),
            normals: [Vec3::ZERO; MAX_PLANES],
            offsets: [0.0; MAX_PLANES],
            positive: [Vec3::ZERO; MAX_PLANES],
            negative: [Vec3::ZERO; MAX_PLANES],
            nx: [Vec4::ZERO; MAX_PLANES / 4],
            ny: [Vec4::ZERO; MAX_PLANES / 4],
            nz: [Vec4::ZERO; MAX_PLANES / 4],
            d: [Vec4::splat(f32::MAX); MAX_PLANES / 4],
            count: 0,
            tol,
        }
    }

    /// The smallest and largest of `n · p − d` over the points `p`.
    fn spread(&self, n: Vec3, d: f32) -> (f32, f32) {
        let s = |g: usize| self.px[g] * n.x + self.py[g] * n.y + self.pz[g] * n.z - Vec4::splat(d);
        let (a, b) = (s(0), s(1));
        (a.min(b).min_element(), a.max(b).max_element())
    }

    /// Adds the plane through points `i, j, k` if it bounds the hull (every point on one
    /// side) and is new. `None`: every point lies in it (a flat hull), or no room is left.
    fn face(&mut self, i: usize, j: usize, k: usize, tiny: f32) -> Option<()> {
        let p = &self.points[..self.len as usize];
        let n = (p[j] - p[i]).cross(p[k] - p[i]);
        let l = n.length();
        if l <= tiny {
            return Some(());
        }
        let n = n / l;
        let d = n.dot(p[i]);
        let (lo, hi) = self.spread(n, d);
        let tol = self.tol;
        let (n, d) = if hi <= tol && lo < -tol {
            (n, d)
        } else if lo >= -tol && hi > tol {
            (-n, -d)
        } else if hi <= tol && lo >= -tol {
            return None;
        } else {
            return Some(());
        };
        let c = self.count as usize;
        let seen = (0..c)
            .any(|m| self.normals[m].dot(n) >= 1.0 - 1e-6 && (self.offsets[m] - d).abs() <= tol);
        if !seen {
            if c == MAX_PLANES {
                return None;
            }
            self.normals[c] = n;
            self.offsets[c] = d;
            self.count += 1;
        }
        Some(())
    }

    /// Which of four boxes (`min[axis][lane]`, `max[axis][lane]`, a node of the BVH) can
    /// meet the hull: a mask of lanes, clear where a box is outside the extent box or
    /// wholly outside one bounding plane.
    pub fn overlaps_boxes(&self, min: &[Vec4; 3], max: &[Vec4; 3]) -> u32 {
        let t = self.tol;
        let mut inside = glam::BVec4A::splat(true);
        for k in 0..3 {
            let (lo, hi) = (self.extent.min[k] - t, self.extent.max[k] + t);
            inside &= min[k].cmple(Vec4::splat(hi)) & max[k].cmpge(Vec4::splat(lo));
        }
        for m in 0..self.count as usize {
            // The corner of each box furthest inside (smallest n · x), without a branch:
            // the positive part of the normal meets the box's minimum, the negative part
            // its maximum.
            let (p, q) = (self.positive[m], self.negative[m]);
            let v = min[0] * p.x
                + max[0] * q.x
                + (min[1] * p.y + max[1] * q.y)
                + (min[2] * p.z + max[2] * q.z);
            inside &= v.cmple(Vec4::splat(self.offsets[m] + t));
        }
        inside.bitmask()
    }

    /// Number of bounding planes.
    pub fn planes(&self) -> usize {
        self.count as usize
    }

    /// Is `x` inside (within the slack)?
    pub fn contains(&self, x: Vec3) -> bool {
        (0..self.count as usize).all(|m| self.normals[m].dot(x) <= self.offsets[m] + self.tol)
    }

    /// Can the polygon `v` (a triangle, or a quad taken as the triangles `v₀v₁v₂` and
    /// `v₀v₂v₃`, warped or not) enter the hull's interior (deeper than the slack)? False
    /// when one of the hull's planes has all of it on or outside it, or each triangle's
    /// plane has the whole hull on or to one side of it.
    pub fn meets_polygon(&self, v: &[Vec3]) -> bool {
        let t = Vec4::splat(self.tol);
        for g in 0..(self.count as usize).div_ceil(4) {
            // Per plane, the vertex furthest inside.
            let inner = v
                .iter()
                .map(|x| self.nx[g] * x.x + self.ny[g] * x.y + self.nz[g] * x.z)
                .reduce(Vec4::min)
                .unwrap_or(Vec4::ZERO);
            if inner.cmpge(self.d[g] - t).any() {
                return false;
            }
        }
        let splits: &[[usize; 3]] = if v.len() == 4 {
            &[[0, 1, 2], [0, 2, 3]]
        } else {
            &[[0, 1, 2]]
        };
        splits.iter().any(|&[a, b, c]| {
            let n = (v[b] - v[a]).cross(v[c] - v[a]);
            let l = n.length();
            if l <= 0.0 {
                return true;
            }
            let n = n / l;
            let (lo, hi) = self.spread(n, n.dot(v[a]));
            !(lo >= -self.tol || hi <= self.tol)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_scenes::Rng;

    fn quad(o: Vec3, u: Vec3, v: Vec3) -> Polygon {
        Polygon::new(&[o, o + u, o + u + v, o + v])
    }

    /// [`ConvexHull::overlaps_boxes`] for one box (in every lane).
    fn overlaps_box(h: &ConvexHull, min: Vec3, max: Vec3) -> bool {
        let lanes = |p: Vec3| [Vec4::splat(p.x), Vec4::splat(p.y), Vec4::splat(p.z)];
        let mask = h.overlaps_boxes(&lanes(min), &lanes(max));
        assert!(mask == 0 || mask == 0b1111);
        mask != 0
    }

    impl Rng {
        fn point(&mut self) -> Vec3 {
            Vec3::new(self.f(), self.f(), self.f()) * 4.0 - 2.0
        }
    }

    /// Every segment between points of the two polygons lies inside; points well outside
    /// the polygons' hull (beyond a sampled face) are outside.
    #[test]
    fn segments_between_the_polygons_lie_inside() {
        let mut rng = Rng(0x2545f4914f6cdd1d);
        let mut built = 0;
        for _ in 0..300 {
            let a = Polygon::new(&[rng.point(), rng.point(), rng.point()]);
            let o = rng.point();
            let b = quad(o, rng.point() * 0.5, rng.point() * 0.5);
            if a.area <= 1e-3 || b.area <= 1e-3 {
                continue;
            }
            let Some(h) = ConvexHull::of(&a, &b) else {
                continue;
            };
            built += 1;
            for _ in 0..40 {
                let (mut s, mut t, u) = (rng.f(), rng.f(), rng.f());
                if s + t > 1.0 {
                    (s, t) = (1.0 - s, 1.0 - t);
                }
                let x = a.point(s, t);
                let y = b.point(rng.f(), rng.f());
                assert!(h.contains(x + (y - x) * u), "{a:?} {b:?}");
            }
            // The centroid pushed out along each face normal is outside.
            let c = 0.5 * (a.centroid() + b.centroid());
            for m in 0..h.planes() {
                let far = c + h.normals[m] * (h.offsets[m] - h.normals[m].dot(c) + 0.1);
                assert!(!h.contains(far));
            }
        }
        assert!(built > 200, "{built}");
    }

    /// A floor tile and a wall tile meeting at an edge: the floor around the tile, the
    /// wall around the wall tile and a far wall do not enter; a box on the floor between
    /// them does, and a triangle across the hull does.
    #[test]
    fn neighbours_touch_and_occluders_enter() {
        let (x, y, z) = (Vec3::X, Vec3::Y, Vec3::Z);
        let floor_tile = quad(Vec3::new(1.0, 1.0, 0.0), x, y);
        let wall_tile = quad(Vec3::new(1.0, 3.0, 0.5), z, x);
        let h = ConvexHull::of(&floor_tile, &wall_tile).expect("a solid hull");
        let tri = |p: &Polygon| [p.vertices[0], p.vertices[1], p.vertices[2]];
        let tri2 = |p: &Polygon| [p.vertices[0], p.vertices[2], p.vertices[3]];
        let floor = quad(Vec3::ZERO, 4.0 * x, 3.0 * y);
        let wall = quad(Vec3::new(0.0, 3.0, 0.0), 2.5 * z, 4.0 * x);
        let far = quad(Vec3::new(4.0, 0.0, 0.0), 3.0 * y, 2.5 * z);
        for p in [&floor, &wall, &far, &floor_tile, &wall_tile] {
            assert!(!h.meets_polygon(&tri(p)) && !h.meets_polygon(&tri2(p)));
        }
        // The top of a crate standing between the tiles.
        let top = quad(Vec3::new(1.2, 2.0, 0.4), 0.5 * x, 0.5 * y);
        assert!(h.meets_polygon(&tri(&top)) || h.meets_polygon(&tri2(&top)));
        assert!(overlaps_box(
            &h,
            Vec3::new(1.2, 2.0, 0.0),
            Vec3::new(1.7, 2.5, 0.4)
        ));
        assert!(!overlaps_box(
            &h,
            Vec3::new(3.0, 0.0, 1.0),
            Vec3::new(3.5, 0.5, 2.0)
        ));
        // Coplanar polygons have a flat hull.
        assert!(ConvexHull::of(&floor_tile, &quad(Vec3::new(3.0, 0.0, 0.0), x, y)).is_none());
    }

    /// The hull of a point set holds every segment between its points and no point
    /// beyond; a polygon across it enters it, one beside it does not; flat or too small
    /// sets have none.
    #[test]
    fn hull_of_points_holds_the_segments_between_them() {
        let mut rng = Rng(17);
        for _ in 0..50 {
            let n = 4 + (rng.f() * 4.0) as usize % 5;
            let points: Vec<Vec3> = (0..n).map(|_| rng.point()).collect();
            let Some(h) = ConvexHull::of_points(&points) else {
                continue;
            };
            for _ in 0..20 {
                let (a, b) = (
                    points[(rng.f() * n as f32) as usize % n],
                    points[(rng.f() * n as f32) as usize % n],
                );
                let t = rng.f();
                assert!(h.contains(a + (b - a) * t));
            }
            // A point far beyond the extent is outside.
            assert!(!h.contains(h.extent.max + Vec3::splat(1.0)));
        }
        let tetra = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
        let h = ConvexHull::of_points(&tetra).unwrap();
        let across = [
            Vec3::new(-1.0, -1.0, 0.2),
            Vec3::new(2.0, -1.0, 0.2),
            Vec3::new(2.0, 2.0, 0.2),
            Vec3::new(-1.0, 2.0, 0.2),
        ];
        assert!(h.meets_polygon(&across));
        let beside = across.map(|v| v + Vec3::new(0.0, 0.0, 1.5));
        assert!(!h.meets_polygon(&beside));
        assert!(ConvexHull::of_points(&tetra[..3]).is_none());
        let flat = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.0)];
        assert!(ConvexHull::of_points(&flat).is_none());
    }
}
