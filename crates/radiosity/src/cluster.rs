//! The cluster hierarchy over objects and surfaces, up to one root [SAG94; SILL95].
//!
//! Sides are grouped by object first (each object with several sides gets its own
//! subtree), then objects by a median k-d split of their box centres. Leaf clusters hold
//! at most [`LEAF`] side roots. Every cluster's sides are a contiguous range of
//! [`ClusterTree::side_order`], so visiting a cluster's surfaces is a slice.

use std::collections::BTreeMap;

use glam::Vec3;

use crate::element::ElementId;
use crate::geometry::Aabb;
use crate::link::Node;

/// Index of a [`Cluster`].
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub struct ClusterId(pub u32);

/// Most children of a leaf cluster (surfaces); inner clusters are binary.
pub const LEAF: usize = 4;

/// A group of surfaces.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct Cluster {
    /// Bounding box of its surfaces.
    pub bounds: Aabb,
    /// Total surface area (m²).
    pub area: f32,
    /// Largest reflectance of its surfaces per channel.
    pub rho_max: [f32; 3],
    /// Range of its children in [`ClusterTree::children`].
    pub children: (u32, u32),
    /// Range of its sides in [`ClusterTree::side_order`].
    pub sides: (u32, u32),
}

/// Per-side facts the hierarchy needs.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub(crate) struct SideInfo {
    pub bounds: Aabb,
    pub area: f32,
    pub rho: [f32; 3],
    pub object: u32,
    pub root: ElementId,
}

/// All clusters.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct ClusterTree {
    /// Clusters; the root is the last one.
    pub clusters: Vec<Cluster>,
    /// Children lists.
    pub children: Vec<Node>,
    /// Side indices in depth-first order.
    pub side_order: Vec<u32>,
    /// The root node (a cluster, or the only element when there is one side).
    pub root: Option<Node>,
}

#[derive(Clone, Copy)]
struct Item {
    center: Vec3,
    bounds: Aabb,
    node: Node,
}

impl ClusterTree {
    pub(crate) fn build(sides: &[SideInfo]) -> ClusterTree {
        let mut t = ClusterTree::default();
        if sides.is_empty() {
            return t;
        }
        let all: Vec<u32> = (0..sides.len() as u32).collect();
        let root = t.build_subtree(sides, &all);
        t.root = Some(root);
        // Depth-first side order and ranges.
        let mut order = Vec::with_capacity(sides.len());
        t.assign_sides(root, &mut order);
        t.side_order = order;
        t
    }

    /// The clusters over the sides `of` (not empty): each object with several sides
    /// its own subtree, then the objects by median splits. Returns its top node (side
    /// ranges not assigned).
    pub(crate) fn build_subtree(&mut self, sides: &[SideInfo], of: &[u32]) -> Node {
        let mut by_object: BTreeMap<u32, Vec<Item>> = BTreeMap::new();
        for &k in of {
            let s = &sides[k as usize];
            by_object.entry(s.object).or_default().push(Item {
                center: s.bounds.center(),
                bounds: s.bounds,
                node: Node::Element(s.root),
            });
        }
        let mut objects: Vec<Item> = Vec::with_capacity(by_object.len());
        for (_, mut items) in by_object {
            let node = self.build_rec(&mut items, sides);
            let bounds = items.iter().fold(Aabb::EMPTY, |b, i| b.union(&i.bounds));
            objects.push(Item {
                center: bounds.center(),
                bounds,
                node,
            });
        }
        self.build_rec(&mut objects, sides)
    }

    /// A new cluster over the nodes `a` and `b`, whose sides are two adjacent runs of
    /// the side order (`a`'s first), up to its end.
    pub(crate) fn join(&mut self, a: Node, b: Node, sides: &[SideInfo]) -> Node {
        let joined = self.cluster_of(&[a, b], sides);
        let start = match a {
            Node::Cluster(c) => self.clusters[c.0 as usize].sides.0,
            Node::Element(_) => 0,
        };
        let Node::Cluster(j) = joined else {
            unreachable!("cluster_of makes a cluster")
        };
        self.clusters[j.0 as usize].sides = (start, self.side_order.len() as u32);
        joined
    }

    fn build_rec(&mut self, items: &mut [Item], sides: &[SideInfo]) -> Node {
        if items.len() == 1 {
            return items[0].node;
        }
        let all_elements = items.iter().all(|i| matches!(i.node, Node::Element(_)));
        let children: Vec<Node> = if all_elements && items.len() <= LEAF {
            items.iter().map(|i| i.node).collect()
        } else {
            let cb = items.iter().fold(Aabb::EMPTY, |mut b, i| {
                b.grow(i.center);
                b
            });
            let e = cb.extent();
            let axis = if e.x >= e.y && e.x >= e.z {
                0
            } else if e.y >= e.z {
                1
            } else {
                2
            };
            items.sort_by(|a, b| {
                a.center[axis]
                    .total_cmp(&b.center[axis])
                    .then(a.node.cmp(&b.node))
            });
            let mid = items.len() / 2;
            let (l, r) = items.split_at_mut(mid);
            vec![self.build_rec(l, sides), self.build_rec(r, sides)]
        };
        self.cluster_of(&children, sides)
    }

    /// A new cluster over `children`, its box, area and reflectance from theirs (side
    /// range not assigned).
    pub(crate) fn cluster_of(&mut self, children: &[Node], sides: &[SideInfo]) -> Node {
        let mut bounds = Aabb::EMPTY;
        let mut area = 0.0;
        let mut rho_max = [0.0f32; 3];
        for c in children {
            let (b, a, r) = match *c {
                Node::Element(e) => {
                    // Side roots are the first elements: root id = side index.
                    let s = &sides[e.0 as usize];
                    (s.bounds, s.area, s.rho)
                }
                Node::Cluster(c) => {
                    let c = &self.clusters[c.0 as usize];
                    (c.bounds, c.area, c.rho_max)
                }
            };
            bounds = bounds.union(&b);
            area += a;
            for k in 0..3 {
                rho_max[k] = rho_max[k].max(r[k]);
            }
        }
        let start = self.children.len() as u32;
        self.children.extend_from_slice(children);
        self.clusters.push(Cluster {
            bounds,
            area,
            rho_max,
            children: (start, self.children.len() as u32),
            sides: (0, 0),
        });
        Node::Cluster(ClusterId(self.clusters.len() as u32 - 1))
    }

    pub(crate) fn assign_sides(&mut self, node: Node, order: &mut Vec<u32>) {
        match node {
            Node::Element(e) => {
                // Side roots are the first elements: root id = side index.
                order.push(e.0);
            }
            Node::Cluster(c) => {
                let start = order.len() as u32;
                let (a, b) = self.clusters[c.0 as usize].children;
                for i in a..b {
                    let child = self.children[i as usize];
                    self.assign_sides(child, order);
                }
                self.clusters[c.0 as usize].sides = (start, order.len() as u32);
            }
        }
    }

    /// Children of a cluster.
    pub fn children_of(&self, c: ClusterId) -> &[Node] {
        let (a, b) = self.clusters[c.0 as usize].children;
        &self.children[a as usize..b as usize]
    }

    /// Sides (patch indices) inside a cluster.
    pub fn sides_of(&self, c: ClusterId) -> &[u32] {
        let (a, b) = self.clusters[c.0 as usize].sides;
        &self.side_order[a as usize..b as usize]
    }
}
