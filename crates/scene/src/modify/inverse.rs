//! The inverse of a modification batch (undo): computed on the scene *before* the batch is
//! applied, it brings every object and material the batch touches back to its state then.
//!
//! | modification | inverse |
//! |---|---|
//! | `SetTransform` | `SetTransform` to the old transform |
//! | `SetMaterial` | `SetMaterial` with every field's old value (of the material by that name, or of the shape's) |
//! | `SetLight` | `SetLight` with the old switch, intensity, colour and the geometry of its kind |
//! | `Remove` | `AddSubtree` of a copy of the removed subtree under its old parent (names kept; it comes back as the parent's last child) |
//! | `AddSubtree` | `Remove` of each added top object |
//! | `Reparent` | `Reparent` under the old parent with the old transform (it comes back as the parent's last child) |
//! | `SetJoint` | `SetJoint` to the old joint (or none) |
//! | `SetComponent` | `SetComponent` to the old component data (or none) |
//!
//! The inverses come in reverse order. Whether an inverse still applies later (the object
//! may have been removed since) is for [`Scene::apply`], which is transactional, to say.

use std::collections::{HashMap, HashSet};

use super::{LightPatch, MaterialPatch, Modification};
use crate::model::*;

impl Scene {
    /// The batch that undoes `batch`, computed on the scene before `batch` is applied
    /// (module documentation). Modifications naming nothing that exists are skipped (the
    /// batch itself would be refused).
    pub fn inverse(&self, batch: &[Modification]) -> Vec<Modification> {
        let mut out = Vec::with_capacity(batch.len());
        for (k, m) in batch.iter().enumerate().rev() {
            match m {
                Modification::SetTransform { object, .. } => {
                    if let Some(o) = self.find(object).and_then(|id| self.get(id)) {
                        out.push(Modification::SetTransform {
                            object: object.clone(),
                            transform: o.transform,
                        });
                    }
                }
                Modification::SetMaterial { target, .. } => {
                    let material = match self.find(target).and_then(|id| self.get(id)) {
                        Some(Object {
                            kind: ObjectKind::Shape(shape),
                            ..
                        }) => self.materials.get(shape.material.0 as usize),
                        Some(_) => None,
                        None => self.materials.iter().find(|m| &m.name == target),
                    };
                    if let Some(m) = material {
                        out.push(Modification::SetMaterial {
                            target: target.clone(),
                            patch: MaterialPatch {
                                reflectance: Some(m.reflectance),
                                specular: Some(m.specular),
                                transmittance: Some(m.transmittance),
                                shininess: Some(m.shininess),
                                emissive_color: Some(m.emissive_color),
                                exitance: Some(m.exitance),
                            },
                        });
                    }
                }
                Modification::SetLight { object, .. } => {
                    if let Some(ObjectKind::Light(light)) = self
                        .find(object)
                        .and_then(|id| self.get(id))
                        .map(|o| &o.kind)
                    {
                        let mut patch = LightPatch {
                            on: Some(light.on),
                            intensity: Some(light.intensity),
                            color: Some(light.color),
                            ..LightPatch::default()
                        };
                        match light.kind {
                            LightKind::Point { location } => patch.location = Some(location),
                            LightKind::Spot {
                                location,
                                direction,
                                beam_width,
                                cut_off_angle,
                            } => {
                                patch.location = Some(location);
                                patch.direction = Some(direction);
                                patch.beam_width = Some(beam_width);
                                patch.cut_off_angle = Some(cut_off_angle);
                            }
                            LightKind::Directional { direction } => {
                                patch.direction = Some(direction)
                            }
                        }
                        out.push(Modification::SetLight {
                            object: object.clone(),
                            patch,
                        });
                    }
                }
                Modification::Remove { object } => {
                    let Some(id) = self.find(object) else {
                        continue;
                    };
                    let Some(parent) = self
                        .get(id)
                        .and_then(|o| o.parent)
                        .and_then(|p| self.get(p))
                    else {
                        continue;
                    };
                    // What the batch moved elsewhere before removing this (an ungroup:
                    // its children go to its parent first) is not in it when it goes.
                    let left: HashSet<ObjectId> = batch[..k]
                        .iter()
                        .filter_map(|m| match m {
                            Modification::Reparent { object, .. } => self.find(object),
                            _ => None,
                        })
                        .collect();
                    out.push(Modification::AddSubtree {
                        parent: parent.name.clone(),
                        subtree: Box::new(self.fragment_without(id, &left)),
                    });
                }
                Modification::Reparent { object, .. } => {
                    let Some(o) = self.find(object).and_then(|id| self.get(id)) else {
                        continue;
                    };
                    let Some(parent) = o.parent.and_then(|p| self.get(p)) else {
                        continue;
                    };
                    out.push(Modification::Reparent {
                        object: object.clone(),
                        parent: parent.name.clone(),
                        transform: o.transform,
                    });
                }
                Modification::SetJoint { object, .. } => {
                    if let Some(o) = self.find(object).and_then(|id| self.get(id)) {
                        out.push(Modification::SetJoint {
                            object: object.clone(),
                            joint: o.joint.clone(),
                        });
                    }
                }
                Modification::SetComponent { object, .. } => {
                    if let Some(o) = self.find(object).and_then(|id| self.get(id)) {
                        out.push(Modification::SetComponent {
                            object: object.clone(),
                            component: o.component.clone().unwrap_or_default(),
                        });
                    }
                }
                Modification::AddSubtree { subtree, .. } => {
                    // Removed in the reverse of the order they were added.
                    let tops: Vec<String> = subtree
                        .get(subtree.root)
                        .map(|r| {
                            r.children
                                .iter()
                                .filter_map(|&c| subtree.get(c).map(|o| o.name.clone()))
                                .collect()
                        })
                        .unwrap_or_default();
                    for name in tops.into_iter().rev() {
                        out.push(Modification::Remove { object: name });
                    }
                }
            }
        }
        out
    }

    /// A copy of the subtree of `id` as a scene fragment: a root holding the copy of `id`
    /// (names, transforms, inactive subtrees kept) and the materials its shapes use.
    pub fn fragment(&self, id: ObjectId) -> Scene {
        self.fragment_without(id, &HashSet::new())
    }

    /// [`Scene::fragment`] without the subtrees of the objects in `left` (other than `id`).
    pub fn fragment_without(&self, id: ObjectId, left: &HashSet<ObjectId>) -> Scene {
        let mut out = Scene::new("fragment");
        out.units = self.units;
        let mut materials: HashMap<MaterialId, MaterialId> = HashMap::new();
        let mut stack = vec![(id, out.root)];
        while let Some((from, parent)) = stack.pop() {
            let Some(o) = self.get(from) else { continue };
            let mut copy = o.clone();
            if let ObjectKind::Shape(shape) = &mut copy.kind {
                let m = *materials
                    .entry(shape.material)
                    .or_insert_with(|| out.add_material(self.material(shape.material).clone()));
                shape.material = m;
            }
            let Some(new) = out.insert(parent, copy) else {
                continue;
            };
            if self.inactive.contains(&from) {
                out.set_active(new, false);
            }
            for &c in o.children.iter().rev() {
                if !left.contains(&c) {
                    stack.push((c, new));
                }
            }
        }
        out
    }
}
