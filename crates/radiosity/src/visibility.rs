//! Shadow rays between points of two patches, through the BVH of the whole scene, and
//! the coverage of coincident surfaces.
//!
//! **Coincident surfaces.** Models often lay polygons on top of others in the same plane
//! (papers on a desk, a rug on a floor, duplicated faces). Coplanar surfaces do not
//! occlude each other along rays, and every shadow ray excludes its own end polygons, so a
//! receiver facing both would see the overlapped area twice: along its leaves the form
//! factors summed to 1.79 in office3 (`ρ ΣK > 1`, a diverging solution). Here each polygon
//! knows the coplanar, parallel polygons that lie *on top* of it — the smaller one, or
//! the later one of two of equal area (a duplicate) — and a ray leaving a point of a
//! polygon through a face that a covering polygon also presents is blocked when the point
//! lies inside that covering polygon. The hidden part then neither receives nor sends
//! light, as in reality.

use glam::Vec3;

use crate::bvh::Bvh;
use crate::geometry::Polygon;

/// Relative shortening of a shadow segment at each end (RenderPark's (1 − ε)).
pub const SHORTEN: f32 = 1e-4;

/// Normals of coincident polygons agree to this (|n₁·n₂| ≥ 1 − it).
const PARALLEL: f32 = 1e-4;

/// Occlusion tester over the scene's BVH.
#[derive(Clone, Debug)]
pub struct Visibility {
    /// The BVH (primitive ids are input patch indices).
    pub bvh: Bvh,
    /// Per primitive, `cover_start[i]..cover_start[i + 1]` indexes its coverers in `cover`.
    cover_start: Vec<u32>,
    /// Covering polygons: (its plane normal, both faces?, vertices).
    cover: Vec<Cover>,
}

#[derive(Clone, Copy, Debug)]
struct Cover {
    polygon: Polygon,
    two_sided: bool,
}

/// Tolerance of "in the plane": `1e-3` of the size plus 16 ulps of the coordinates
/// (the same as the link culling of `refine.rs`).
fn plane_tolerance(a: &Polygon, b: &Polygon) -> f32 {
    let scale = a.aabb().union(&b.aabb()).diagonal();
    let magnitude = a
        .verts()
        .iter()
        .chain(b.verts())
        .map(|q| q.abs().max_element())
        .fold(0.0, f32::max);
    1e-3 * scale + 16.0 * f32::EPSILON * magnitude
}

fn coplanar(a: &Polygon, b: &Polygon) -> bool {
    if a.normal.dot(b.normal).abs() < 1.0 - PARALLEL {
        return false;
    }
    let tol = plane_tolerance(a, b);
    let p = a.vertices[0];
    b.verts().iter().all(|q| a.normal.dot(*q - p).abs() <= tol)
}

/// Is `x` (in the plane of convex `p`) inside `p`?
fn inside(p: &Polygon, x: Vec3) -> bool {
    let v = p.verts();
    (0..v.len()).all(|i| {
        let (a, b) = (v[i], v[(i + 1) % v.len()]);
        (b - a).cross(x - a).dot(p.normal) >= 0.0
    })
}

impl Visibility {
    /// Builds the BVH over `prims` (input patch order; zero-area placeholders allowed)
    /// and the coverage of coincident surfaces (module docs). `two_sided[i]`: both faces
    /// of primitive `i` are surfaces.
    pub fn new(prims: &[Polygon], two_sided: &[bool]) -> Visibility {
        let bvh = Bvh::build(prims);
        let mut cover_start = Vec::with_capacity(prims.len() + 1);
        let mut cover = Vec::new();
        let mut found = Vec::new();
        for (q, pq) in prims.iter().enumerate() {
            cover_start.push(cover.len() as u32);
            if pq.area <= 0.0 {
                continue;
            }
            found.clear();
            let tol = plane_tolerance(pq, pq);
            bvh.for_each_overlapping(&pq.aabb(), tol, |p| {
                let pp = &prims[p as usize];
                let on_top = pp.area < pq.area || (pp.area == pq.area && p as usize > q);
                if p as usize != q && pp.area > 0.0 && on_top && coplanar(pq, pp) {
                    found.push(p);
                }
            });
            found.sort_unstable();
            cover.extend(found.iter().map(|&p| Cover {
                polygon: prims[p as usize],
                two_sided: two_sided.get(p as usize).copied().unwrap_or(false),
            }));
        }
        cover_start.push(cover.len() as u32);
        Visibility {
            bvh,
            cover_start,
            cover,
        }
    }

    /// Is point `x` of primitive `prim`, seen along `d` (pointing away from `prim`),
    /// hidden under a coincident polygon on top of it?
    pub fn covered(&self, prim: u32, x: Vec3, d: Vec3) -> bool {
        let Some(range) = self.cover_start.get(prim as usize..prim as usize + 2) else {
            return false;
        };
        self.cover[range[0] as usize..range[1] as usize]
            .iter()
            .any(|c| (c.two_sided || c.polygon.normal.dot(d) > 0.0) && inside(&c.polygon, x))
    }

    /// Number of (covered, covering) pairs of coincident polygons.
    pub fn coincident_pairs(&self) -> usize {
        self.cover.len()
    }

    /// Is the segment from `from` (on primitive `a`) to `to` (on primitive `b`) blocked?
    /// Both end primitives are excluded and the segment is shortened by `SHORTEN` at
    /// each end, so that coplanar neighbours and the ends' own surfaces do not self-hit;
    /// an end hidden under a coincident polygon blocks it (module docs). Traced source →
    /// receiver. `u32::MAX` for an end on no primitive (a light, a query point).
    pub fn occluded(&self, from: Vec3, to: Vec3, a: u32, b: u32) -> bool {
        let d = to - from;
        if !self.cover.is_empty() && (self.covered(a, from, d) || self.covered(b, to, -d)) {
            return true;
        }
        self.bvh.occluded(from, d, SHORTEN, 1.0 - SHORTEN, [a, b])
    }
}
