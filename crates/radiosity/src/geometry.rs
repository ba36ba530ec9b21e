//! Planar polygons (triangles and convex quads), their parametrisation, midpoint
//! subdivision and axis-aligned boxes.

use glam::Vec3;

/// A planar triangle or convex quadrilateral, counter-clockwise seen from its front.
///
/// Quads are parametrised bilinearly, `P(u, v) = (1−u)(1−v)v₀ + u(1−v)v₁ + uv·v₂ + (1−u)v·v₃`;
/// triangles barycentrically, `P(b₁, b₂) = v₀ + b₁(v₁ − v₀) + b₂(v₂ − v₀)`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Polygon {
    /// Vertices; only the first `len` are used.
    pub vertices: [Vec3; 4],
    /// 3 or 4.
    pub len: u8,
    /// Unit normal (Newell), pointing to the front.
    pub normal: Vec3,
    /// Area in m².
    pub area: f32,
}

impl Polygon {
    /// Builds a polygon from 3 or 4 vertices; the normal and area come from Newell's method.
    pub fn new(vertices: &[Vec3]) -> Polygon {
        debug_assert!(vertices.len() == 3 || vertices.len() == 4);
        let mut v = [Vec3::ZERO; 4];
        v[..vertices.len()].copy_from_slice(vertices);
        let (normal, area) = newell(&v[..vertices.len()]);
        Polygon {
            vertices: v,
            len: vertices.len() as u8,
            normal,
            area,
        }
    }

    /// The used vertices.
    pub fn verts(&self) -> &[Vec3] {
        &self.vertices[..self.len as usize]
    }

    /// True for a triangle.
    pub fn is_triangle(&self) -> bool {
        self.len == 3
    }

    /// Vertex average.
    pub fn centroid(&self) -> Vec3 {
        let s: Vec3 = self.verts().iter().copied().sum();
        s / self.len as f32
    }

    /// The point at parameters `(s, t)` ∈ [0,1]² (quad: bilinear; triangle: barycentric
    /// `(b₁, b₂)`, valid for `s + t ≤ 1`).
    pub fn point(&self, s: f32, t: f32) -> Vec3 {
        let v = &self.vertices;
        if self.is_triangle() {
            v[0] + s * (v[1] - v[0]) + t * (v[2] - v[0])
        } else {
            (1.0 - s) * (1.0 - t) * v[0]
                + s * (1.0 - t) * v[1]
                + s * t * v[2]
                + (1.0 - s) * t * v[3]
        }
    }

    /// Area element `|∂P/∂s × ∂P/∂t|` of [`Polygon::point`] at `(s, t)`.
    pub fn jacobian(&self, s: f32, t: f32) -> f32 {
        let v = &self.vertices;
        if self.is_triangle() {
            2.0 * self.area
        } else {
            let ps = (1.0 - t) * (v[1] - v[0]) + t * (v[2] - v[3]);
            let pt = (1.0 - s) * (v[3] - v[0]) + s * (v[2] - v[1]);
            ps.cross(pt).length()
        }
    }

    /// The four children of the regular midpoint split, in the order of
    /// [`Polygon::child_of`]: quads into the four parameter quarters
    /// (`(0,0)`, `(½,0)`, `(½,½)`, `(0,½)`), triangles into three corner triangles and the
    /// central one.
    pub fn split(&self) -> [Polygon; 4] {
        let v = &self.vertices;
        if self.is_triangle() {
            let m01 = 0.5 * (v[0] + v[1]);
            let m12 = 0.5 * (v[1] + v[2]);
            let m20 = 0.5 * (v[2] + v[0]);
            [
                self.child(&[v[0], m01, m20]),
                self.child(&[m01, v[1], m12]),
                self.child(&[m20, m12, v[2]]),
                self.child(&[m12, m20, m01]),
            ]
        } else {
            let p = |s, t| self.point(s, t);
            let (a, b, c, d) = (p(0.0, 0.0), p(0.5, 0.0), p(1.0, 0.0), p(1.0, 0.5));
            let (e, f, g, h, m) = (
                p(1.0, 1.0),
                p(0.5, 1.0),
                p(0.0, 1.0),
                p(0.0, 0.5),
                p(0.5, 0.5),
            );
            [
                self.child(&[a, b, m, h]),
                self.child(&[b, c, d, m]),
                self.child(&[m, d, e, f]),
                self.child(&[h, m, f, g]),
            ]
        }
    }

    fn child(&self, vertices: &[Vec3]) -> Polygon {
        let mut c = Polygon::new(vertices);
        // Children of a planar parent keep its exact normal (no round-off drift).
        c.normal = self.normal;
        c
    }

    /// Which child of [`Polygon::split`] contains parameters `(s, t)`, and the parameters
    /// within that child.
    pub fn child_of(&self, s: f32, t: f32) -> (usize, f32, f32) {
        if self.is_triangle() {
            if s >= 0.5 {
                (1, 2.0 * s - 1.0, 2.0 * t)
            } else if t >= 0.5 {
                (2, 2.0 * s, 2.0 * t - 1.0)
            } else if s + t < 0.5 {
                (0, 2.0 * s, 2.0 * t)
            } else {
                (3, 1.0 - 2.0 * s, 1.0 - 2.0 * t)
            }
        } else {
            let (i, s2) = if s >= 0.5 {
                (1, 2.0 * s - 1.0)
            } else {
                (0, 2.0 * s)
            };
            let (j, t2) = if t >= 0.5 {
                (1, 2.0 * t - 1.0)
            } else {
                (0, 2.0 * t)
            };
            let child = match (i, j) {
                (0, 0) => 0,
                (1, 0) => 1,
                (1, _) => 2,
                _ => 3,
            };
            (child, s2, t2)
        }
    }

    /// Bounding box.
    pub fn aabb(&self) -> Aabb {
        let mut b = Aabb::EMPTY;
        for &v in self.verts() {
            b.grow(v);
        }
        b
    }
}

/// Newell's normal and area of a planar polygon.
///
/// The sum of `vᵢ × vᵢ₊₁` is taken about the first vertex: with absolute coordinates its
/// terms grow with the distance from the origin while the result grows with the
/// polygon's area, and in `f32` a 5 mm triangle 10 m away got a normal 0.01 rad off
/// (the hospital's small polygons: coincident faces then missed each other's coverage).
pub fn newell(v: &[Vec3]) -> (Vec3, f32) {
    let mut n = Vec3::ZERO;
    let o = v.first().copied().unwrap_or(Vec3::ZERO);
    for i in 0..v.len() {
        let a = v[i] - o;
        let b = v[(i + 1) % v.len()] - o;
        n += a.cross(b);
    }
    let len = n.length();
    if len > 0.0 && len.is_finite() {
        (n / len, 0.5 * len)
    } else {
        (Vec3::ZERO, 0.0)
    }
}

/// Axis-aligned bounding box.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Aabb {
    /// Minimum corner.
    pub min: Vec3,
    /// Maximum corner.
    pub max: Vec3,
}

impl Aabb {
    /// The empty box (grows from nothing).
    pub const EMPTY: Aabb = Aabb {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    /// The box of `points`.
    pub fn from_points(points: &[Vec3]) -> Aabb {
        let mut b = Aabb::EMPTY;
        for p in points {
            b.grow(*p);
        }
        b
    }

    /// Distance from `p` to the box (0 inside).
    pub fn distance(&self, p: Vec3) -> f32 {
        (self.min - p).max(p - self.max).max(Vec3::ZERO).length()
    }

    /// Adds a point.
    pub fn grow(&mut self, p: Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    /// The union of two boxes.
    pub fn union(&self, o: &Aabb) -> Aabb {
        Aabb {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    /// Centre.
    pub fn center(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    /// Edge lengths (zero for an empty box).
    pub fn extent(&self) -> Vec3 {
        (self.max - self.min).max(Vec3::ZERO)
    }

    /// Surface area (for the SAH).
    pub fn surface_area(&self) -> f32 {
        let e = self.extent();
        2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
    }

    /// Area of the box's silhouette seen along unit direction `w`: the sum of its three
    /// face areas weighted by `|cos|` (exact for a convex box).
    pub fn projected_area(&self, w: Vec3) -> f32 {
        let e = self.extent();
        w.x.abs() * e.y * e.z + w.y.abs() * e.z * e.x + w.z.abs() * e.x * e.y
    }

    /// True when the boxes share a point, with tolerance `tol`.
    pub fn overlaps(&self, o: &Aabb, tol: f32) -> bool {
        self.min.x <= o.max.x + tol
            && o.min.x <= self.max.x + tol
            && self.min.y <= o.max.y + tol
            && o.min.y <= self.max.y + tol
            && self.min.z <= o.max.z + tol
            && o.min.z <= self.max.z + tol
    }

    /// Length of the diagonal.
    pub fn diagonal(&self) -> f32 {
        self.extent().length()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_preserves_area_and_child_of_is_consistent() {
        let q = Polygon::new(&[
            Vec3::ZERO,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(1.5, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ]);
        let t = Polygon::new(&[Vec3::ZERO, Vec3::X, Vec3::Y]);
        for p in [q, t] {
            let c = p.split();
            let sum: f32 = c.iter().map(|c| c.area).sum();
            assert!((sum - p.area).abs() < 1e-5 * p.area);
            for &(s, tt) in &[(0.1, 0.2), (0.7, 0.1), (0.2, 0.6), (0.3, 0.3)] {
                let x = p.point(s, tt);
                let (k, s2, t2) = p.child_of(s, tt);
                assert!((c[k].point(s2, t2) - x).length() < 1e-5, "{k}");
            }
        }
    }

    /// The hospital's triangle from the commit that fixed `newell`: 5 mm across, 10 m
    /// from the origin. Its normal (against the `f64` cross product of its edges) and
    /// area stay accurate, as do a quad's far out.
    #[test]
    fn newell_is_accurate_far_from_the_origin() {
        let v = [
            [4.2096553, 0.064526506, -9.502816],
            [4.210617, 0.064526506, -9.497981],
            [4.197981, 0.06704, -9.497981],
        ];
        let d = |i: usize, j: usize| {
            glam::DVec3::from(v[j].map(f64::from)) - glam::DVec3::from(v[i].map(f64::from))
        };
        let exact = d(0, 1).cross(d(0, 2));
        let p = Polygon::new(&v.map(Vec3::from));
        assert!(
            p.normal.as_dvec3().dot(exact.normalize()) > 1.0 - 1e-8,
            "{}",
            p.normal
        );
        assert!(
            (p.area as f64 / (0.5 * exact.length()) - 1.0).abs() < 1e-3,
            "{}",
            p.area
        );
        let o = Vec3::new(-250.0, 130.0, 75.0);
        let q = Polygon::new(&[
            o,
            o + 1e-3 * Vec3::X,
            o + 1e-3 * (Vec3::X + Vec3::Z),
            o + 1e-3 * Vec3::Z,
        ]);
        assert!(q.normal.dot(-Vec3::Y) > 1.0 - 1e-6, "{}", q.normal);
        assert!((q.area / 1e-6 - 1.0).abs() < 1e-2, "{}", q.area);
    }
}
