//! The Constructeur's editing orders that make or unmake objects from others (paper §2.2:
//! the Constructeur turns users' high-level commands into changes of the prototype):
//!
//! - `duplicate`: a copy of an object with its subtree, as a sibling with fresh names;
//! - `group`: sibling objects gathered under a new group (moving the group moves them);
//! - `ungroup`: a plain group dissolved, its children under its parent where they were.
//!
//! Each is one batch of the scene's modifications (`AddSubtree`, `Reparent`, `Remove`),
//! checked against the rights, profiles and leases like any other, all-or-nothing, and
//! undoable as one change: undo brings every object back under its parent at its pose (its
//! order among its siblings may differ).

use std::collections::HashSet;

use scene::{Modification, ObjectId, ObjectKind, Scene, Transform};

use super::joints::transform_for;
use super::{invalid, Avatar, Reject, Session};

/// Whether `name` may name a new object: not empty, no whitespace or control character
/// (so that it survives a VRML `DEF` and the command line).
pub(super) fn valid_name(name: &str) -> bool {
    !name.is_empty() && !name.chars().any(|c| c.is_whitespace() || c.is_control())
}

impl Session {
    /// The batch of `duplicate`: `object` copied with its subtree as the last child of its
    /// parent, named `name` (free) or afresh (`Chair_2`), at `transform` (default: the
    /// original's, in the same parent frame); with the copy's top-level name.
    pub(super) fn duplicate(
        &self,
        avatar: &Avatar,
        object: &str,
        name: Option<String>,
        transform: Option<Transform>,
    ) -> Result<(Vec<Modification>, String), Reject> {
        let id = self.lookup_as(avatar, object)?;
        let o = self
            .scene
            .get(id)
            .ok_or_else(|| invalid("no such object"))?;
        let Some(parent) = o.parent.and_then(|p| self.scene.get(p)) else {
            return Err(invalid("the root cannot be duplicated"));
        };
        let mut taken: HashSet<String> = HashSet::new();
        if let Some(n) = &name {
            if self.scene.find(n).is_some() {
                return Err(invalid(format!("an object named '{n}' already exists")));
            }
            if !valid_name(n) {
                return Err(invalid(format!("'{n}' is not a valid object name")));
            }
            taken.insert(n.clone());
        }
        let fragment = self.scene.fragment(id);
        let mut out = Scene::new("duplicate");
        out.units = self.scene.units;
        for m in &fragment.materials {
            out.add_material(m.clone());
        }
        let root = out.root;
        let tops = self.copy_renamed(&fragment, &mut out, root, name, &mut taken)?;
        let top = *tops.first().ok_or_else(|| invalid("nothing to copy"))?;
        if let (Some(t), Some(copy)) = (transform, out.get_mut(top)) {
            copy.transform = t;
        }
        let copy_name = out.get(top).map(|c| c.name.clone()).unwrap_or_default();
        Ok((
            vec![Modification::AddSubtree {
                parent: parent.name.clone(),
                subtree: Box::new(out),
            }],
            copy_name,
        ))
    }

    /// The batch of `group`: a new group `name` (an identity `Transform`) as the last child
    /// of the objects' common parent, and each object moved under it, in the order given,
    /// with its transform unchanged (so nothing moves in the world).
    pub(super) fn group(
        &self,
        avatar: &Avatar,
        objects: &[String],
        name: &str,
    ) -> Result<Vec<Modification>, Reject> {
        if objects.is_empty() {
            return Err(invalid("group needs at least one object"));
        }
        if !valid_name(name) {
            return Err(invalid(format!("'{name}' is not a valid object name")));
        }
        if self.scene.find(name).is_some() {
            return Err(invalid(format!("an object named '{name}' already exists")));
        }
        let mut seen = HashSet::new();
        let mut parent: Option<ObjectId> = None;
        let mut moves = Vec::with_capacity(objects.len());
        for n in objects {
            if !seen.insert(n.as_str()) {
                return Err(invalid(format!("'{n}' is named twice")));
            }
            let id = self.lookup_as(avatar, n)?;
            let o = self
                .scene
                .get(id)
                .ok_or_else(|| invalid("no such object"))?;
            let Some(p) = o.parent else {
                return Err(invalid("the root cannot be grouped"));
            };
            match parent {
                None => parent = Some(p),
                Some(q) if q != p => {
                    return Err(invalid(format!(
                        "'{n}' is under '{}', not under '{}' as '{}' is: only siblings are grouped",
                        self.name_of(p),
                        self.name_of(q),
                        objects[0]
                    )))
                }
                Some(_) => {}
            }
            moves.push(Modification::Reparent {
                object: n.clone(),
                parent: name.to_string(),
                transform: o.transform,
            });
        }
        let parent = parent.map(|p| self.name_of(p)).unwrap_or_default();
        let mut group = Scene::new("group");
        group.units = self.scene.units;
        let root = group.root;
        group.insert(
            root,
            scene::Object::new(name.to_string(), ObjectKind::Group, "Transform"),
        );
        let mut batch = vec![Modification::AddSubtree {
            parent,
            subtree: Box::new(group),
        }];
        batch.extend(moves);
        Ok(batch)
    }

    /// The batch of `ungroup`: each child of group `object` moved under the group's parent
    /// with the transform that keeps its world pose, then the group removed. Refused for
    /// what is more than a plain `Transform` or `Group`: a shape or a light, a component
    /// instance (its figures would be lost), a moving part, an `LOD` or a `Switch`.
    pub(super) fn ungroup(
        &self,
        avatar: &Avatar,
        object: &str,
    ) -> Result<Vec<Modification>, Reject> {
        let id = self.lookup_as(avatar, object)?;
        let o = self
            .scene
            .get(id)
            .ok_or_else(|| invalid("no such object"))?;
        let Some(parent) = o.parent else {
            return Err(invalid("the root cannot be ungrouped"));
        };
        if !matches!(o.kind, ObjectKind::Group) {
            return Err(invalid(format!("'{object}' is not a group")));
        }
        if o.component.is_some() {
            return Err(invalid(format!(
                "'{object}' is a component instance: ungrouping it would lose its figures (detach or delete its parts instead)"
            )));
        }
        if o.joint.is_some() {
            return Err(invalid(format!(
                "'{object}' is linked to its parent by a joint: detach it first"
            )));
        }
        if o.source_type != "Transform" && o.source_type != "Group" {
            return Err(invalid(format!(
                "'{object}' is a {} node, not a plain group",
                o.source_type
            )));
        }
        let parent_name = self.name_of(parent);
        let mut batch = Vec::with_capacity(o.children.len() + 1);
        for &c in &o.children {
            let Some(child) = self.scene.get(c) else {
                continue;
            };
            if self.find_as(avatar, &child.name).is_none() {
                return Err(invalid(format!(
                    "'{object}' holds what you may not see: it cannot be ungrouped by you"
                )));
            }
            let m = self.scene.world_transform(parent).inverse() * self.scene.world_transform(c);
            let transform = transform_for(m, child.transform.center).ok_or_else(|| {
                invalid(format!(
                    "the world pose of '{}' is not a VRML transform (a shear): '{object}' cannot be ungrouped",
                    child.name
                ))
            })?;
            batch.push(Modification::Reparent {
                object: child.name.clone(),
                parent: parent_name.clone(),
                transform,
            });
        }
        batch.push(Modification::Remove {
            object: object.to_string(),
        });
        Ok(batch)
    }
}
