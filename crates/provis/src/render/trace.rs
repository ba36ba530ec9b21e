//! The first surface along a ray: the scene's world polygons as one triangle mesh in
//! `parry3d`'s bounding-volume hierarchy, each triangle remembering its polygon.

use glam::Vec3;
use parry3d::query::{Ray, RayCast};
use parry3d::shape::{FeatureId, TriMesh};
use scene::WorldPolygon;

/// What a ray met.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// The polygon's index in the scene's [`scene::Scene::world_polygons`] (the engine's
    /// input patch of the same index).
    pub polygon: u32,
    /// Distance along the (unit) ray, m.
    pub t: f32,
    /// The point.
    pub point: Vec3,
}

/// The polygons, ready for rays.
pub struct Tracer {
    mesh: Option<TriMesh>,
    /// Each triangle's polygon.
    polygon_of: Vec<u32>,
}

impl Tracer {
    /// The tracer of `polygons` (triangles, and quads as two triangles).
    pub fn new(polygons: &[WorldPolygon]) -> Tracer {
        let mut vertices = Vec::with_capacity(polygons.len() * 4);
        let mut indices = Vec::with_capacity(polygons.len() * 2);
        let mut polygon_of = Vec::with_capacity(polygons.len() * 2);
        for (k, p) in polygons.iter().enumerate() {
            let base = vertices.len() as u32;
            vertices.extend_from_slice(&p.vertices[..p.len as usize]);
            for i in 1..p.len as u32 - 1 {
                indices.push([base, base + i, base + i + 1]);
                polygon_of.push(k as u32);
            }
        }
        let mesh = (!indices.is_empty())
            .then(|| TriMesh::new(vertices, indices).ok())
            .flatten();
        Tracer { mesh, polygon_of }
    }

    /// The nearest polygon along the ray from `origin` in unit direction `dir`.
    pub fn first_hit(&self, origin: Vec3, dir: Vec3) -> Option<Hit> {
        let mesh = self.mesh.as_ref()?;
        let ray = Ray::new(origin, dir);
        let hit = mesh.cast_local_ray_and_get_normal(&ray, f32::MAX, false)?;
        let FeatureId::Face(face) = hit.feature else {
            return None;
        };
        // A back face of a triangle is numbered after the front faces.
        let n = self.polygon_of.len() as u32;
        let tri = if face >= n { face - n } else { face };
        Some(Hit {
            polygon: *self.polygon_of.get(tri as usize)?,
            t: hit.time_of_impact,
            point: origin + dir * hit.time_of_impact,
        })
    }
}

/// The parameters `(s, t)` of `x` on polygon `v` as [`radiosity::geometry::Polygon::point`]
/// defines them: barycentric `(b₁, b₂)` on a triangle, bilinear on a quad (inverted by
/// Newton's method from the parallelogram's solution; a planar convex quad converges in
/// a few steps). Clamped to the polygon.
pub fn parameters(v: &[Vec3], x: Vec3) -> (f32, f32) {
    let solve2 = |a: Vec3, b: Vec3, r: Vec3| {
        // Least squares of s a + t b = r.
        let (aa, ab, bb) = (a.dot(a), a.dot(b), b.dot(b));
        let (ar, br) = (a.dot(r), b.dot(r));
        let det = aa * bb - ab * ab;
        if det.abs() <= f32::EPSILON * aa * bb {
            return (0.0, 0.0);
        }
        ((bb * ar - ab * br) / det, (aa * br - ab * ar) / det)
    };
    if v.len() == 3 {
        let (s, t) = solve2(v[1] - v[0], v[2] - v[0], x - v[0]);
        let (s, t) = (s.clamp(0.0, 1.0), t.clamp(0.0, 1.0));
        let sum = s + t;
        return if sum > 1.0 {
            (s / sum, t / sum)
        } else {
            (s, t)
        };
    }
    let point = |s: f32, t: f32| {
        (1.0 - s) * (1.0 - t) * v[0] + s * (1.0 - t) * v[1] + s * t * v[2] + (1.0 - s) * t * v[3]
    };
    let (mut s, mut t) = solve2(v[1] - v[0], v[3] - v[0], x - v[0]);
    for _ in 0..6 {
        let ps = (1.0 - t) * (v[1] - v[0]) + t * (v[2] - v[3]);
        let pt = (1.0 - s) * (v[3] - v[0]) + s * (v[2] - v[1]);
        let (ds, dt) = solve2(ps, pt, x - point(s, t));
        s += ds;
        t += dt;
        if ds.abs() + dt.abs() < 1e-6 {
            break;
        }
    }
    (s.clamp(0.0, 1.0), t.clamp(0.0, 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_invert_the_polygons_maps() {
        let quad = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(2.5, 0.0, 1.5),
            Vec3::new(-0.2, 0.0, 1.0),
        ];
        let point = |s: f32, t: f32| {
            (1.0 - s) * (1.0 - t) * quad[0]
                + s * (1.0 - t) * quad[1]
                + s * t * quad[2]
                + (1.0 - s) * t * quad[3]
        };
        for &(s, t) in &[(0.1, 0.2), (0.5, 0.5), (0.9, 0.05), (0.3, 0.95)] {
            let (a, b) = parameters(&quad, point(s, t));
            assert!(
                (a - s).abs() < 1e-4 && (b - t).abs() < 1e-4,
                "{s} {t}: {a} {b}"
            );
        }
        let tri = [
            Vec3::ZERO,
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let (s, t) = parameters(&tri, Vec3::new(0.25, 0.5, 0.0));
        assert!((s - 0.25).abs() < 1e-6 && (t - 0.5).abs() < 1e-6);
    }
}
