//! `clearance`: a door's swing and the space in front of it free of furniture.
//!
//! Every **hinged part of the building** — a part classed as structure ([`scene::class`]),
//! not inside a piece of furniture (a cabinet's doors are the cabinet's), with a hinge
//! [`scene::Joint`]: a door leaf or a casement sash — must be able to turn
//! through its whole range: the region it sweeps from its lower limit to its upper one is
//! the union of the convex hulls of its bounding box at successive angles at most 5° apart
//! (a chord of the arc: for a 0.9 m leaf the hull is at most 0.9 mm inside the true arc).
//! A piece of furniture or a luminaire that enters that region deeper than `tolerance_mm`
//! stops the leaf: the finding's value is the angle the leaf reaches, against its limit (°).
//!
//! A **door** (a hinged part whose name, or a component id or name above it, says `door` or
//! `porte`) also needs the space **in front** of it: its closed leaf's box extended by
//! `front_m` (1.0 m by default; DIN 18040-1 asks 1.5 m × 1.5 m in front of doors for
//! wheelchair users) on both faces, from the bottom to the top of the leaf. Furniture in it
//! deeper than `tolerance_mm` is a finding of value the depth (mm).
//!
//! Furniture items are the topmost furniture or luminaire objects (none of their ancestors
//! is furniture or a luminaire), each as the convex hull of its world vertices (one cannot walk under a desk
//! either); the depth is `parry3d`'s contact depth between the two hulls. What hangs from
//! the leaf itself (its handle) and its ancestors (the frame) are not checked against it.

use std::collections::{BTreeMap, HashSet};

use glam::{Mat4, Vec3};
use parry3d::math::Pose;
use parry3d::query;
use parry3d::shape::ConvexPolyhedron;
use scene::class::{classify_all, ObjectClass};
use scene::{JointKind, ObjectId, Scene};
use serde::{Deserialize, Serialize};

use crate::fmt;
use crate::report::{Finding, Severity};

/// `[clearance]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Clearance {
    /// Run the rule (default true).
    pub enabled: bool,
    /// Depth of the free space in front of each face of a door, m (default 1.0).
    pub front_m: f64,
    /// Deepest intrusion that is still free, mm (default 5).
    pub tolerance_mm: f64,
    /// Default `error`.
    pub severity: Severity,
}

impl Default for Clearance {
    fn default() -> Self {
        Clearance {
            enabled: true,
            front_m: 1.0,
            tolerance_mm: 5.0,
            severity: Severity::Error,
        }
    }
}

/// The largest angle between two poses of a swept leaf, degrees.
const STEP_DEG: f32 = 5.0;

/// A furniture item: its name and the hull of its vertices.
struct Obstacle {
    name: String,
    subtree: HashSet<ObjectId>,
    hull: ConvexPolyhedron,
}

/// The vertices of `id`'s subtree, in world coordinates (active shapes only).
fn world_vertices(scene: &Scene, ids: &HashSet<ObjectId>) -> Vec<Vec3> {
    let mut out = Vec::new();
    scene.for_each_shape(|id, shape, world| {
        if ids.contains(&id) {
            out.extend(
                shape
                    .mesh
                    .positions
                    .iter()
                    .map(|&p| world.transform_point3(p)),
            );
        }
    });
    out
}

/// Whether a name says door (English or French).
fn says_door(text: &str) -> bool {
    let t = text.to_ascii_lowercase();
    t.contains("door") || t.contains("porte")
}

/// The eight corners of the box `[lo, hi]` through `m`.
fn corners(m: Mat4, lo: Vec3, hi: Vec3) -> [Vec3; 8] {
    let mut out = [Vec3::ZERO; 8];
    for (k, c) in out.iter_mut().enumerate() {
        let p = Vec3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        );
        *c = m.transform_point3(p);
    }
    out
}

/// Interpenetration depth of two hulls, m (0 when apart or touching).
fn depth(a: &ConvexPolyhedron, b: &ConvexPolyhedron) -> f32 {
    let pose = Pose::IDENTITY;
    match query::contact(&pose, a, &pose, b, 0.0) {
        Ok(Some(c)) if c.dist < 0.0 => -c.dist,
        _ => 0.0,
    }
}

/// The findings of `clearance` (module docs), objects classed with the session's
/// `overrides` as [`classify_all`] takes them.
pub fn check(
    scene: &Scene,
    overrides: &BTreeMap<String, ObjectClass>,
    rules: &Clearance,
) -> Result<Vec<Finding>, String> {
    if !rules.enabled {
        return Err("disabled".into());
    }
    let classes = classify_all(scene, overrides);
    let class = |id: ObjectId| classes.get(&id).copied().unwrap_or(ObjectClass::Furniture);
    let movable = |id: ObjectId| class(id) != ObjectClass::Structure;
    // Whether an ancestor (below the root) is furniture or a luminaire.
    let inside_movable = |id: ObjectId| {
        let mut at = scene.get(id).and_then(|o| o.parent);
        while let Some(p) = at.filter(|&p| p != scene.root) {
            if movable(p) {
                return true;
            }
            at = scene.get(p).and_then(|o| o.parent);
        }
        false
    };
    // Building parts: structure that is not part of a piece of furniture (a cabinet's
    // door is the cabinet's).
    let building = |id: ObjectId| class(id) == ObjectClass::Structure && !inside_movable(id);
    let hinged = scene.objects().any(|(id, o)| {
        o.joint.as_ref().is_some_and(|j| j.kind == JointKind::Hinge) && building(id)
    });
    if !hinged {
        return Err("no hinged door or window".into());
    }
    // Topmost furniture: movable, with no movable ancestor.
    let mut obstacles = Vec::new();
    for (id, o) in scene.objects() {
        if id == scene.root || !movable(id) || inside_movable(id) {
            continue;
        }
        let subtree: HashSet<ObjectId> = scene.subtree(id).into_iter().collect();
        let vertices = world_vertices(scene, &subtree);
        if let Some(hull) = ConvexPolyhedron::from_convex_hull(&vertices) {
            obstacles.push(Obstacle {
                name: o.name.clone(),
                subtree,
                hull,
            });
        }
    }
    let tolerance = (rules.tolerance_mm / 1000.0) as f32;
    let mut findings = Vec::new();
    for (id, o) in scene.objects() {
        let Some(joint) = o.joint.as_ref().filter(|j| j.kind == JointKind::Hinge) else {
            continue;
        };
        if !building(id) {
            continue;
        }
        let leaf: HashSet<ObjectId> = scene.subtree(id).into_iter().collect();
        // The leaf's box in its own frame.
        let world = scene.world_transform(id);
        let local_from_world = world.inverse();
        let points: Vec<Vec3> = world_vertices(scene, &leaf)
            .into_iter()
            .map(|p| local_from_world.transform_point3(p))
            .collect();
        if points.is_empty() {
            continue;
        }
        let lo = points.iter().copied().fold(Vec3::INFINITY, Vec3::min);
        let hi = points.iter().copied().fold(Vec3::NEG_INFINITY, Vec3::max);
        let parent_world = o
            .parent
            .map_or(Mat4::IDENTITY, |p| scene.world_transform(p));
        let pose_at = |angle: f32| parent_world * joint.moved(&o.transform, angle).matrix();
        let mut above: HashSet<ObjectId> = HashSet::new();
        let mut at = o.parent;
        while let Some(p) = at {
            above.insert(p);
            at = scene.get(p).and_then(|q| q.parent);
        }
        let against: Vec<&Obstacle> = obstacles
            .iter()
            .filter(|b| {
                b.subtree.is_disjoint(&leaf) && !b.subtree.iter().any(|i| above.contains(i))
            })
            .collect();

        // The swing, sector by sector from the lower limit.
        let [min, max] = joint.limits;
        let steps = (((max - min) / STEP_DEG).ceil() as usize).max(1);
        let angle = |k: usize| min + (max - min) * k as f32 / steps as f32;
        let mut stopped: Vec<(String, f32)> = Vec::new();
        for b in &against {
            for k in 0..steps {
                let mut sector = corners(pose_at(angle(k)), lo, hi).to_vec();
                sector.extend(corners(pose_at(angle(k + 1)), lo, hi));
                let Some(hull) = ConvexPolyhedron::from_convex_hull(&sector) else {
                    continue;
                };
                if depth(&hull, &b.hull) > tolerance {
                    stopped.push((b.name.clone(), angle(k)));
                    break;
                }
            }
        }
        stopped.sort_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((_, reached)) = stopped.first() {
            let mut objects = vec![o.name.clone()];
            objects.extend(stopped.iter().map(|(n, _)| n.clone()));
            findings.push(Finding {
                rule: "clearance".into(),
                severity: rules.severity,
                objects,
                value: f64::from(*reached),
                limit: f64::from(max),
                unit: "°".into(),
                message: format!(
                    "{} opens only to {}° of {}°: {} in its swing",
                    o.name,
                    fmt(f64::from(*reached), 0),
                    fmt(f64::from(max), 0),
                    stopped
                        .iter()
                        .map(|(n, _)| n.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            });
        }

        // The space in front of a door: the closed leaf's box, its thinnest side extended.
        let named_door = says_door(&o.name)
            || above.iter().chain(std::iter::once(&id)).any(|&a| {
                scene.get(a).is_some_and(|q| {
                    says_door(&q.name)
                        || q.component
                            .as_ref()
                            .and_then(|c| c.id.as_deref())
                            .is_some_and(says_door)
                })
            });
        if !named_door {
            continue;
        }
        let size = hi - lo;
        let thin = if size.x <= size.y && size.x <= size.z {
            Vec3::X
        } else if size.z <= size.y {
            Vec3::Z
        } else {
            Vec3::Y
        };
        let front = thin * rules.front_m as f32;
        let zone = corners(pose_at(min), lo - front, hi + front);
        let Some(zone) = ConvexPolyhedron::from_convex_hull(&zone) else {
            continue;
        };
        for b in &against {
            let d = depth(&zone, &b.hull);
            if d > tolerance {
                findings.push(Finding {
                    rule: "clearance".into(),
                    severity: rules.severity,
                    objects: vec![o.name.clone(), b.name.clone()],
                    value: f64::from(d) * 1000.0,
                    limit: rules.tolerance_mm,
                    unit: "mm".into(),
                    message: format!(
                        "{} stands {} mm into the {} m in front of {}",
                        b.name,
                        fmt(f64::from(d) * 1000.0, 0),
                        fmt(rules.front_m, 2),
                        o.name
                    ),
                });
            }
        }
    }
    Ok(findings)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A wall with a door whose leaf (0.9 m × 2 m × 40 mm, origin on its hinge line at the
    /// frame's left) opens by 0–90° towards −Z, and `extra` VRML.
    fn room(extra: &str) -> Scene {
        let text = format!(
            "#VRML V2.0 utf8\n\
             DEF Floor Shape {{ geometry IndexedFaceSet {{ coord Coordinate {{ point [ -3 0 -3, -3 0 3, 3 0 3, 3 0 -3 ] }} coordIndex [ 0 1 2 3 ] }} }}\n\
             DEF Door Transform {{ children [\n\
               DEF DoorLeaf Transform {{ children [\n\
                 WorldInfo {{ info [ \"provis:joint=hinge\" \"provis:joint-axis=0 1 0\" \"provis:joint-limits=0 90\" ] }}\n\
                 Transform {{ translation 0.45 1 0 children Shape {{ geometry Box {{ size 0.9 2 0.04 }} }} }} ] }} ] }}\n\
             {extra}"
        );
        let world = vrml97::load_str("room.wrl", &text, &Default::default()).unwrap();
        scene::vrml::from_world(&world, None, &Default::default()).unwrap()
    }

    fn cabinet(name: &str, at: [f32; 3]) -> String {
        format!(
            "DEF {name} Transform {{ translation {} {} {} children Shape {{ geometry Box {{ size 0.5 1 0.5 }} }} }}\n",
            at[0], at[1], at[2]
        )
    }

    fn run(scene: &Scene) -> Vec<Finding> {
        check(scene, &BTreeMap::new(), &Clearance::default()).unwrap()
    }

    #[test]
    fn a_free_door_passes_and_a_room_without_one_is_not_checked() {
        assert!(run(&room(&cabinet("Cabinet", [2.0, 0.5, -2.0]))).is_empty());
        let world = vrml97::load_str(
            "r.wrl",
            "#VRML V2.0 utf8\nDEF Desk Shape { geometry Box { size 1 1 1 } }",
            &Default::default(),
        )
        .unwrap();
        let none = scene::vrml::from_world(&world, None, &Default::default()).unwrap();
        let r = check(&none, &BTreeMap::new(), &Clearance::default());
        assert!(r.unwrap_err().contains("no hinged door"));
    }

    #[test]
    fn furniture_in_the_swing_stops_the_leaf_where_it_meets_it() {
        // The cabinet's near corner (0.75, −0.25) is 0.79 m from the hinge at atan(1/3) =
        // 18.4°: the leaf (20 mm half-thickness) meets it just before.
        // (It stands in front of the door too: a second finding, in mm.)
        let f = run(&room(&cabinet("Cabinet", [0.5, 0.5, -0.5])));
        assert_eq!(f.len(), 2, "{f:?}");
        assert_eq!(f[1].unit, "mm");
        assert_eq!(f[0].rule, "clearance");
        assert_eq!(f[0].objects, ["DoorLeaf", "Cabinet"]);
        assert_eq!((f[0].limit, f[0].unit.as_str()), (90.0, "°"));
        assert!(f[0].value >= 10.0 && f[0].value <= 18.4, "{f:?}");
        assert!(f[0].message.contains("opens only to"), "{}", f[0].message);
        // Beyond the leaf's reach (its corner 1.1 m from the hinge) and beside the door,
        // it is free.
        assert!(run(&room(&cabinet("Cabinet", [1.4, 0.5, -0.3]))).is_empty());
    }

    #[test]
    fn the_space_in_front_of_a_door_is_free_on_both_faces() {
        // On the side the leaf does not swing to, 0.3 m in front of it: inside the 1 m.
        let f = run(&room(&cabinet("Cabinet", [0.45, 0.5, 0.55])));
        assert_eq!(f.len(), 1, "{f:?}");
        assert_eq!(f[0].unit, "mm");
        assert_eq!(f[0].objects, ["DoorLeaf", "Cabinet"]);
        assert!(f[0].value > 100.0, "{f:?}");
        // 1.5 m away it is not; with a wheelchair's 1.5 m it is.
        let far = room(&cabinet("Cabinet", [0.45, 0.5, 1.3]));
        assert!(run(&far).is_empty());
        let wide = Clearance {
            front_m: 1.5,
            ..Clearance::default()
        };
        let f = check(&far, &BTreeMap::new(), &wide).unwrap();
        assert_eq!(f.len(), 1, "{f:?}");
    }

    #[test]
    fn a_cabinets_own_door_is_not_a_building_door() {
        let world = vrml97::load_str(
            "c.wrl",
            "#VRML V2.0 utf8\n\
             DEF Cabinet Transform { children [ Shape { geometry Box { size 1 1 0.5 } }\n\
               DEF CabinetFlap Transform { translation -0.5 0 0.25 children [\n\
                 WorldInfo { info [ \"provis:joint=hinge\" \"provis:joint-axis=0 1 0\" \"provis:joint-limits=0 90\" ] }\n\
                 Transform { translation 0.25 0 0.01 children Shape { geometry Box { size 0.5 1 0.02 } } } ] } ] }\n\
             DEF Chair Transform { translation -0.3 0 0.6 children Shape { geometry Box { size 0.4 0.8 0.4 } } }\n",
            &Default::default(),
        )
        .unwrap();
        let s = scene::vrml::from_world(&world, None, &Default::default()).unwrap();
        let r = check(&s, &BTreeMap::new(), &Clearance::default());
        assert!(r.is_err(), "furniture's flaps are not checked: {r:?}");
    }
}
