//! The geometry the rules share, built once per check: the scene cut into *items* (the
//! things a person would name — a desk, a wall, a lamp), each made of convex *pieces* in
//! world coordinates, and the contacts between pieces of different items.
//!
//! # Items
//!
//! Every active shape with surfaces belongs to one item:
//!
//! - a shape classed as structure ([`scene::class`]) belongs to its nearest
//!   ancestor-or-self named in the file (a name without the `/` of generated names):
//!   `EastWall`, `DoorLeaf`;
//! - any other shape belongs to its nearest ancestor-or-self that is a component instance
//!   ([`scene::Component`]); failing that, to the first object on its path from the root
//!   that is not a collection (a VRML `Group` without component data): `Desk1` for the
//!   legs of a desk, `Panel1` for a panel under the `CeilingLights` group.
//!
//! # Pieces
//!
//! A shape whose mesh is a closed convex polyhedron (every vertex behind every face plane,
//! within 10⁻⁴ of the mesh's extent, and Σ nᵢAᵢ = 0 within 10⁻³ of Σ Aᵢ — true of `Box`,
//! `Cylinder`, `Cone` and `Sphere` with their caps) is one [`ConvexPolyhedron`], its
//! convex hull. Any other mesh (a wall with an opening, an open cone, a floor quad) is cut
//! into its triangles (a quad into two), each a piece of zero thickness: a box sunk into a
//! wall polygon by d penetrates it by d, the depth to push it out of the plane.
//!
//! # Contacts
//!
//! Pieces of different items are paired by sweep and prune on x (their bounding boxes
//! grown by the contact tolerance g) and each pair's signed distance d is computed by
//! [`parry3d::query::contact`] (GJK, EPA for penetration): d < 0 is the depth of
//! interpenetration. Pairs of two structure items are skipped (walls meet walls), and so
//! are an item and an item nested in it (a component attached to another).

use std::collections::{BTreeMap, HashMap};

use glam::Vec3;
use parry3d::math::Pose;
use parry3d::query;
use parry3d::shape::{ConvexPolyhedron, Shape, Triangle};
use scene::class::{classify_all, ObjectClass};
use scene::{Component, ObjectId, Scene};

/// A convex part of an item, in world coordinates.
pub(crate) struct Piece {
    /// Index into [`Model::items`].
    pub item: usize,
    pub shape: Box<dyn Shape>,
    pub min: Vec3,
    pub max: Vec3,
}

/// A thing a person would name: a desk, a wall, a lamp.
pub(crate) struct Item {
    pub object: ObjectId,
    pub name: String,
    pub class: ObjectClass,
    pub component: Option<Component>,
    pub min: Vec3,
    pub max: Vec3,
    /// World vertices of its shapes (for footprints).
    pub vertices: Vec<Vec3>,
    /// The items it is nested in (ancestors in the scene tree), nearest first.
    pub ancestors: Vec<usize>,
}

impl Item {
    pub fn is_structure(&self) -> bool {
        self.class == ObjectClass::Structure
    }
}

/// The closest approach of two items (over all their piece pairs) within the tolerance.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Touch {
    /// Signed distance, m (negative: interpenetration depth).
    pub dist: f32,
    /// A piece of the first item rests on a piece of the second: the second's top is at
    /// most g above the first piece's bottom, which is at most g above the first item's
    /// bottom, and they touch.
    pub a_on_b: bool,
    /// The same with the items swapped.
    pub b_on_a: bool,
}

/// Items, pieces and contacts of one scene.
pub(crate) struct Model {
    pub items: Vec<Item>,
    pub pieces: Vec<Piece>,
    /// (a, b) with a < b → their closest approach, for pairs within the tolerance.
    pub touches: BTreeMap<(usize, usize), Touch>,
    /// Contact tolerance g, m.
    pub gap: f32,
}

fn is_generated(name: &str) -> bool {
    name.contains('/')
}

/// Is `o` a mere collection (a VRML `Group` without component data)?
fn is_collection(scene: &Scene, id: ObjectId) -> bool {
    id == scene.root
        || scene
            .get(id)
            .is_some_and(|o| o.source_type == "Group" && o.component.is_none())
}

/// The path from the root to `id` (root first).
fn path(scene: &Scene, id: ObjectId) -> Vec<ObjectId> {
    let mut out = Vec::new();
    let mut at = Some(id);
    while let Some(i) = at {
        out.push(i);
        at = scene.get(i).and_then(|o| o.parent);
    }
    out.reverse();
    out
}

fn item_of(scene: &Scene, classes: &HashMap<ObjectId, ObjectClass>, shape: ObjectId) -> ObjectId {
    let path = path(scene, shape);
    if classes.get(&shape) == Some(&ObjectClass::Structure) {
        return path
            .iter()
            .rev()
            .find(|&&i| i != scene.root && scene.get(i).is_some_and(|o| !is_generated(&o.name)))
            .copied()
            .unwrap_or(shape);
    }
    if let Some(&c) = path
        .iter()
        .rev()
        .find(|&&i| scene.get(i).is_some_and(|o| o.component.is_some()))
    {
        return c;
    }
    path.iter()
        .copied()
        .find(|&i| !is_collection(scene, i))
        .unwrap_or(shape)
}

/// Is this closed, convex point set with these faces a convex polyhedron (see the module
/// docs)?
fn is_closed_convex(faces: &[(Vec3, f32, Vec3)], points: &[Vec3]) -> bool {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for p in points {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let extent = (hi - lo).length();
    if faces.len() < 4 || extent <= 0.0 {
        return false;
    }
    let mut sum = Vec3::ZERO;
    let mut area = 0.0;
    for &(n, a, p0) in faces {
        sum += n * a;
        area += a;
        if points.iter().any(|&v| n.dot(v - p0) > 1e-4 * extent) {
            return false;
        }
    }
    sum.length() <= 1e-3 * area
}

impl Model {
    /// Cuts `scene` into items and pieces and finds their contacts within `gap` metres.
    pub fn build(scene: &Scene, overrides: &BTreeMap<String, ObjectClass>, gap: f32) -> Model {
        let classes = classify_all(scene, overrides);
        let mut items: Vec<Item> = Vec::new();
        let mut index: HashMap<ObjectId, usize> = HashMap::new();
        let mut pieces = Vec::new();
        scene.for_each_shape(|id, shape, world| {
            if shape.mesh.polygons.is_empty() {
                return;
            }
            let item_id = item_of(scene, &classes, id);
            let k = *index.entry(item_id).or_insert_with(|| {
                let o = scene.get(item_id);
                items.push(Item {
                    object: item_id,
                    name: o.map(|o| o.name.clone()).unwrap_or_default(),
                    class: classes
                        .get(&item_id)
                        .copied()
                        .unwrap_or(ObjectClass::Furniture),
                    component: o.and_then(|o| o.component.clone()),
                    min: Vec3::splat(f32::INFINITY),
                    max: Vec3::splat(f32::NEG_INFINITY),
                    vertices: Vec::new(),
                    ancestors: Vec::new(),
                });
                items.len() - 1
            });
            let points: Vec<Vec3> = shape
                .mesh
                .positions
                .iter()
                .map(|&p| world.transform_point3(p))
                .collect();
            let mirrored = world.determinant() < 0.0;
            let mut faces = Vec::new();
            let mut triangles = Vec::new();
            for p in &shape.mesh.polygons {
                let mut v: Vec<Vec3> = p.vertices().iter().map(|&i| points[i as usize]).collect();
                if mirrored {
                    v.reverse();
                }
                let (n, a) = scene::newell(v.iter().copied());
                if a > 0.0 {
                    faces.push((n, a, v[0]));
                    for t in 1..v.len() - 1 {
                        triangles.push([v[0], v[t], v[t + 1]]);
                    }
                }
            }
            let used: Vec<Vec3> = {
                let mut u = vec![false; points.len()];
                for p in &shape.mesh.polygons {
                    for &i in p.vertices() {
                        u[i as usize] = true;
                    }
                }
                points
                    .iter()
                    .zip(u)
                    .filter_map(|(p, u)| u.then_some(*p))
                    .collect()
            };
            let item = &mut items[k];
            for p in &used {
                item.min = item.min.min(*p);
                item.max = item.max.max(*p);
            }
            item.vertices.extend_from_slice(&used);
            let hull = is_closed_convex(&faces, &used)
                .then(|| ConvexPolyhedron::from_convex_hull(&used))
                .flatten();
            match hull {
                Some(h) => pieces.push(piece(k, Box::new(h), &used)),
                None => {
                    for t in triangles {
                        pieces.push(piece(k, Box::new(Triangle::new(t[0], t[1], t[2])), &t));
                    }
                }
            }
        });
        for item in &mut items {
            let mut at = scene.get(item.object).and_then(|o| o.parent);
            while let Some(a) = at {
                if let Some(&k) = index.get(&a) {
                    item.ancestors.push(k);
                }
                at = scene.get(a).and_then(|o| o.parent);
            }
        }
        let mut model = Model {
            items,
            pieces,
            touches: BTreeMap::new(),
            gap,
        };
        model.touches = model.contacts();
        model
    }

    /// Is one of `a`, `b` nested in the other?
    pub fn nested(&self, a: usize, b: usize) -> bool {
        self.items[a].ancestors.contains(&b) || self.items[b].ancestors.contains(&a)
    }

    /// Sweep and prune on x, then parry's contact query per candidate pair.
    fn contacts(&self) -> BTreeMap<(usize, usize), Touch> {
        let g = self.gap;
        let mut order: Vec<usize> = (0..self.pieces.len()).collect();
        order.sort_by(|&a, &b| self.pieces[a].min.x.total_cmp(&self.pieces[b].min.x));
        let mut touches: BTreeMap<(usize, usize), Touch> = BTreeMap::new();
        let pose = Pose::IDENTITY;
        for (n, &i) in order.iter().enumerate() {
            let p = &self.pieces[i];
            for &j in &order[n + 1..] {
                let q = &self.pieces[j];
                if q.min.x > p.max.x + g {
                    break;
                }
                let (a, b) = (p.item, q.item);
                if a == b
                    || (self.items[a].is_structure() && self.items[b].is_structure())
                    || self.nested(a, b)
                {
                    continue;
                }
                if q.min.y > p.max.y + g
                    || p.min.y > q.max.y + g
                    || q.min.z > p.max.z + g
                    || p.min.z > q.max.z + g
                {
                    continue;
                }
                let Ok(Some(c)) = query::contact(&pose, &*p.shape, &pose, &*q.shape, g) else {
                    continue;
                };
                let on = |x: &Piece, y: &Piece| {
                    y.max.y <= x.min.y + g && x.min.y <= self.items[x.item].min.y + g
                };
                let (key, x_on_y, y_on_x) = if a < b {
                    ((a, b), on(p, q), on(q, p))
                } else {
                    ((b, a), on(q, p), on(p, q))
                };
                let t = touches.entry(key).or_insert(Touch {
                    dist: f32::INFINITY,
                    a_on_b: false,
                    b_on_a: false,
                });
                t.dist = t.dist.min(c.dist);
                t.a_on_b |= x_on_y;
                t.b_on_a |= y_on_x;
            }
        }
        touches
    }

    /// The contacts of item `k`: (other item, touch, does `k` rest on it).
    pub fn touches_of(&self, k: usize) -> impl Iterator<Item = (usize, Touch, bool)> + '_ {
        self.touches.iter().filter_map(move |(&(a, b), &t)| {
            if a == k {
                Some((b, t, t.a_on_b))
            } else if b == k {
                Some((a, t, t.b_on_a))
            } else {
                None
            }
        })
    }

    /// Distance from item `k` to the nearest piece of another item (not nested in it),
    /// m; infinite when there is none.
    pub fn clearance(&self, k: usize) -> f32 {
        let pose = Pose::IDENTITY;
        let mut best = f32::INFINITY;
        for p in self.pieces.iter().filter(|p| p.item == k) {
            for q in self
                .pieces
                .iter()
                .filter(|q| q.item != k && !self.nested(k, q.item))
            {
                if let Ok(d) = query::distance(&pose, &*p.shape, &pose, &*q.shape) {
                    best = best.min(d);
                }
            }
        }
        best
    }

    /// The DEF name of item `k`.
    pub fn name(&self, k: usize) -> &str {
        &self.items[k].name
    }
}

fn piece(item: usize, shape: Box<dyn Shape>, points: &[Vec3]) -> Piece {
    let (mut min, mut max) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for p in points {
        min = min.min(*p);
        max = max.max(*p);
    }
    Piece {
        item,
        shape,
        min,
        max,
    }
}
