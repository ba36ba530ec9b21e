//! A compact bounding volume hierarchy over the scene's polygons (triangles and planar
//! convex quads) for any-hit shadow-ray queries.
//!
//! Built top-down with the surface area heuristic (SAH) over sorted centroids; traversal
//! uses a fixed-size stack, so queries allocate nothing.

use glam::Vec3;

use crate::geometry::{Aabb, Polygon};

/// Leaves hold at most this many primitives.
const MAX_LEAF: usize = 4;
/// Traversal stack depth (the build never gets deeper than this).
const STACK: usize = 64;

#[derive(Clone, Copy, Debug)]
struct Node {
    bounds: Aabb,
    /// Leaf: first primitive in `order`; inner: index of the left child (right = left + 1).
    first: u32,
    /// Leaf: primitive count (> 0); inner: 0.
    count: u32,
}

/// One primitive as stored for intersection: its vertices and its id (the caller's index).
#[derive(Clone, Copy, Debug)]
struct Prim {
    v: [Vec3; 4],
    len: u8,
    id: u32,
}

/// BVH over polygons; primitive ids are the indices of the slice given to [`Bvh::build`].
#[derive(Clone, Debug)]
pub struct Bvh {
    nodes: Vec<Node>,
    prims: Vec<Prim>,
}

impl Bvh {
    /// Builds the hierarchy (SAH on each axis over the sorted centroids).
    pub fn build(polygons: &[Polygon]) -> Bvh {
        let mut items: Vec<(Aabb, Vec3, u32)> = polygons
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let b = p.aabb();
                (b, b.center(), i as u32)
            })
            .collect();
        let mut nodes = Vec::with_capacity(2 * items.len().max(1));
        nodes.push(Node {
            bounds: Aabb::EMPTY,
            first: 0,
            count: 0,
        });
        if !items.is_empty() {
            let n = items.len();
            build_node(&mut nodes, 0, &mut items, 0, n, 0);
        }
        let prims = items
            .iter()
            .map(|&(_, _, id)| {
                let p = &polygons[id as usize];
                Prim {
                    v: p.vertices,
                    len: p.len,
                    id,
                }
            })
            .collect();
        Bvh { nodes, prims }
    }

    /// Number of primitives.
    pub fn len(&self) -> usize {
        self.prims.len()
    }

    /// True when there are no primitives.
    pub fn is_empty(&self) -> bool {
        self.prims.is_empty()
    }

    /// Any-hit query: is there a primitive, other than the ids in `exclude`, hit by
    /// `origin + t·dir` for `t` in `(t_min, t_max)`? `dir` need not be unit length.
    pub fn occluded(
        &self,
        origin: Vec3,
        dir: Vec3,
        t_min: f32,
        t_max: f32,
        exclude: [u32; 2],
    ) -> bool {
        if self.prims.is_empty() {
            return false;
        }
        let inv = Vec3::ONE / dir;
        let mut stack = [0u32; STACK];
        let mut sp = 1usize;
        stack[0] = 0;
        while sp > 0 {
            sp -= 1;
            let node = &self.nodes[stack[sp] as usize];
            if !slab(&node.bounds, origin, inv, t_min, t_max) {
                continue;
            }
            if node.count > 0 {
                let s = node.first as usize;
                for p in &self.prims[s..s + node.count as usize] {
                    if p.id == exclude[0] || p.id == exclude[1] {
                        continue;
                    }
                    if hit_polygon(p, origin, dir, t_min, t_max) {
                        return true;
                    }
                }
            } else if sp + 2 <= STACK {
                stack[sp] = node.first;
                stack[sp + 1] = node.first + 1;
                sp += 2;
            }
        }
        false
    }
}

impl Bvh {
    /// Refits the hierarchy to `polygons` (the same primitives, moved): the topology is
    /// kept and every box recomputed bottom-up (children come after their parents in the
    /// node array). Queries stay exact; only the tree's quality degrades with large moves.
    pub fn refit(&mut self, polygons: &[Polygon]) {
        for p in &mut self.prims {
            if let Some(q) = polygons.get(p.id as usize) {
                p.v = q.vertices;
                p.len = q.len;
            }
        }
        for i in (0..self.nodes.len()).rev() {
            let n = self.nodes[i];
            let bounds = if n.count > 0 {
                let s = n.first as usize;
                let mut b = Aabb::EMPTY;
                for p in &self.prims[s..s + n.count as usize] {
                    for v in &p.v[..p.len as usize] {
                        b.grow(*v);
                    }
                }
                b
            } else if (n.first as usize) + 1 < self.nodes.len() && n.first as usize > i {
                let (l, r) = (n.first as usize, n.first as usize + 1);
                self.nodes[l].bounds.union(&self.nodes[r].bounds)
            } else {
                n.bounds
            };
            self.nodes[i].bounds = bounds;
        }
    }

    /// Calls `f` with the id of every primitive whose box overlaps `b` (grown by `tol`).
    pub fn for_each_overlapping(&self, b: &Aabb, tol: f32, mut f: impl FnMut(u32)) {
        if self.prims.is_empty() {
            return;
        }
        let mut stack = [0u32; STACK];
        let mut sp = 1usize;
        while sp > 0 {
            sp -= 1;
            let node = &self.nodes[stack[sp] as usize];
            if !node.bounds.overlaps(b, tol) {
                continue;
            }
            if node.count > 0 {
                let s = node.first as usize;
                for p in &self.prims[s..s + node.count as usize] {
                    let mut pb = Aabb::EMPTY;
                    for v in &p.v[..p.len as usize] {
                        pb.grow(*v);
                    }
                    if pb.overlaps(b, tol) {
                        f(p.id);
                    }
                }
            } else if sp + 2 <= STACK {
                stack[sp] = node.first;
                stack[sp + 1] = node.first + 1;
                sp += 2;
            }
        }
    }
}

fn build_node(
    nodes: &mut Vec<Node>,
    at: usize,
    items: &mut [(Aabb, Vec3, u32)],
    start: usize,
    end: usize,
    depth: usize,
) {
    let slice = &mut items[start..end];
    let bounds = slice.iter().fold(Aabb::EMPTY, |b, it| b.union(&it.0));
    let n = slice.len();
    if n <= MAX_LEAF || depth + 2 >= STACK {
        nodes[at] = Node {
            bounds,
            first: start as u32,
            count: n as u32,
        };
        return;
    }
    // SAH over sorted centroids on each axis; keep the best (axis, split).
    let mut best = (f32::INFINITY, 0usize, n / 2);
    let mut right_area = vec![0.0f32; n];
    for axis in 0..3 {
        slice.sort_by(|a, b| a.1[axis].total_cmp(&b.1[axis]).then(a.2.cmp(&b.2)));
        let mut acc = Aabb::EMPTY;
        for i in (1..n).rev() {
            acc = acc.union(&slice[i].0);
            right_area[i] = acc.surface_area();
        }
        let mut acc = Aabb::EMPTY;
        for i in 1..n {
            acc = acc.union(&slice[i - 1].0);
            let cost = acc.surface_area() * i as f32 + right_area[i] * (n - i) as f32;
            if cost < best.0 {
                best = (cost, axis, i);
            }
        }
    }
    let axis = best.1;
    slice.sort_by(|a, b| a.1[axis].total_cmp(&b.1[axis]).then(a.2.cmp(&b.2)));
    let mid = start + best.2;
    let left = nodes.len();
    let empty = Node {
        bounds: Aabb::EMPTY,
        first: 0,
        count: 0,
    };
    nodes.push(empty);
    nodes.push(empty);
    nodes[at] = Node {
        bounds,
        first: left as u32,
        count: 0,
    };
    build_node(nodes, left, items, start, mid, depth + 1);
    build_node(nodes, left + 1, items, mid, end, depth + 1);
}

fn slab(b: &Aabb, o: Vec3, inv: Vec3, t_min: f32, t_max: f32) -> bool {
    let (mut enter, mut exit) = (t_min, t_max);
    for k in 0..3 {
        if inv[k].is_infinite() {
            // Parallel to this slab: inside it or never (also for an origin on its face).
            if o[k] < b.min[k] || o[k] > b.max[k] {
                return false;
            }
            continue;
        }
        let t0 = (b.min[k] - o[k]) * inv[k];
        let t1 = (b.max[k] - o[k]) * inv[k];
        enter = enter.max(t0.min(t1));
        exit = exit.min(t0.max(t1));
    }
    enter <= exit + 4.0 * f32::EPSILON * exit.abs()
}

fn hit_polygon(p: &Prim, o: Vec3, d: Vec3, t_min: f32, t_max: f32) -> bool {
    hit_triangle(p.v[0], p.v[1], p.v[2], o, d, t_min, t_max)
        || (p.len == 4 && hit_triangle(p.v[0], p.v[2], p.v[3], o, d, t_min, t_max))
}

/// Möller–Trumbore ray–triangle test, two-sided.
pub fn hit_triangle(a: Vec3, b: Vec3, c: Vec3, o: Vec3, d: Vec3, t_min: f32, t_max: f32) -> bool {
    let e1 = b - a;
    let e2 = c - a;
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() <= f32::MIN_POSITIVE {
        return false;
    }
    let inv = 1.0 / det;
    let s = o - a;
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return false;
    }
    let q = s.cross(e1);
    let v = d.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return false;
    }
    let t = e2.dot(q) * inv;
    t > t_min && t < t_max
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn occlusion_matches_brute_force() {
        // A grid of small quads at several heights.
        let mut polys = Vec::new();
        for i in 0..6 {
            for j in 0..6 {
                let (x, y, z) = (i as f32, j as f32, ((i * 7 + j * 3) % 5) as f32 * 0.3);
                polys.push(Polygon::new(&[
                    Vec3::new(x, y, z),
                    Vec3::new(x + 0.8, y, z),
                    Vec3::new(x + 0.8, y + 0.8, z),
                    Vec3::new(x, y + 0.8, z),
                ]));
            }
        }
        let bvh = Bvh::build(&polys);
        let mut hits = 0;
        for k in 0..400 {
            let o = Vec3::new((k % 20) as f32 * 0.3, (k / 20) as f32 * 0.3, 3.0);
            let d = Vec3::new(
                0.1 * ((k % 7) as f32 - 3.0),
                0.05 * ((k % 5) as f32 - 2.0),
                -4.0,
            );
            let brute = polys.iter().enumerate().any(|(i, p)| {
                let pr = Prim {
                    v: p.vertices,
                    len: p.len,
                    id: i as u32,
                };
                i != 3 && hit_polygon(&pr, o, d, 1e-4, 1.0)
            });
            assert_eq!(
                bvh.occluded(o, d, 1e-4, 1.0, [3, u32::MAX]),
                brute,
                "ray {k}"
            );
            hits += brute as u32;
        }
        assert!(hits > 50 && hits < 400);
    }
}
