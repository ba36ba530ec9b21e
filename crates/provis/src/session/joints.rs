//! Mechanical links between objects (`attach`, `detach`, `set-joint`): each order becomes a
//! batch of [`Modification::Reparent`], [`Modification::SetJoint`] and
//! [`Modification::SetTransform`], checked and applied by the session like any other (all
//! or nothing, undoable, stored).
//!
//! Anchors come from the library manifest of each instance's `provis:component`
//! ([`Session::add_anchors`]). Attaching `object` to `to` at anchors makes the child's
//! anchor frame coincide with the parent's: with `W` world transforms, `A` the parent's
//! anchor frame in its instance's frame and `C` the child's in its own, the rigid motion
//! `D = rigid(W(parent instance) · A) · rigid(W(child instance) · C)⁻¹` (scales left out:
//! the child keeps its own) takes the child there, and its new transform under `to` is
//! `T = W(to)⁻¹ · D · W(object)`. That pose is the joint's value 0; the joint's pivot (the
//! `Transform`'s `center`) is put on the child's anchor, so a hinge turns about the
//! anchors' common origin (the motion convention is [`scene::Joint`]'s).

use glam::{DMat4, DQuat, DVec3, Mat4, Quat, Vec3};
use scene::{Joint, JointKind, Modification, ObjectId, Transform};

use super::{invalid, Avatar, ErrorCode, Millis, Reject, Session};
use crate::library::{Anchor, Link, LinkKind};

/// How far (metres, or unit-free for rotations) a pose computed for a link may be from the
/// one its transform expresses.
const POSE_TOLERANCE: f32 = 1e-4;

impl Session {
    /// Declares the anchors of a library component (its manifest's), by component id: the
    /// anchors of every instance whose `provis:component` is `component_id`, used by the
    /// `attach` order.
    pub fn add_anchors(&mut self, component_id: &str, anchors: Vec<Anchor>) {
        self.anchors.insert(component_id.to_string(), anchors);
    }

    /// The anchors known for component `component_id`.
    pub fn anchors(&self, component_id: &str) -> Option<&[Anchor]> {
        self.anchors.get(component_id).map(Vec::as_slice)
    }

    /// The component instance `id` stands for, with its component id: itself when it is
    /// one, else its one child that is an instance (the group an `add-component` order makes
    /// around the instance, whatever else was put in it since).
    fn own_instance(&self, id: ObjectId) -> Option<(ObjectId, String)> {
        let o = self.scene.get(id)?;
        if let Some(c) = o.component.as_ref().and_then(|c| c.id.clone()) {
            return Some((id, c));
        }
        // The one child that is an instance; what is attached to the group, or was put in
        // it since (a lamp placed on the desk, an instance only inside its own group), does
        // not count.
        let mut own = o.children.iter().filter_map(|&c| {
            let x = self.scene.get(c)?;
            let id = x.component.as_ref()?.id.clone()?;
            x.joint.is_none().then_some((c, id))
        });
        let (Some(only), None) = (own.next(), own.next()) else {
            return None;
        };
        Some(only)
    }

    /// The component instance `id` stands for ([`Session::own_instance`]) or, failing
    /// that, the nearest one above it.
    fn instance_of(&self, id: ObjectId) -> Option<(ObjectId, String)> {
        if let Some(i) = self.own_instance(id) {
            return Some(i);
        }
        let mut at = self.scene.get(id)?.parent;
        while let Some(cur) = at {
            let o = self.scene.get(cur)?;
            if let Some(c) = o.component.as_ref().and_then(|c| c.id.clone()) {
                return Some((cur, c));
            }
            at = o.parent;
        }
        None
    }

    /// The anchor `name` of the instance `id` stands for (`own`: only its own, else
    /// [`Session::instance_of`]'s), with the instance's id; a refusal that says which
    /// anchors there are otherwise.
    fn anchor(&self, id: ObjectId, name: &str, own: bool) -> Result<(ObjectId, &Anchor), Reject> {
        let object = self.name_of(id);
        let instance = if own {
            self.own_instance(id)
        } else {
            self.instance_of(id)
        };
        let Some((instance, component)) = instance else {
            return Err(invalid(format!(
                "'{object}' is not a component instance: it has no anchor '{name}'"
            )));
        };
        let Some(anchors) = self.anchors.get(&component) else {
            return Err(invalid(format!(
                "the anchors of component '{component}' ('{object}') are unknown to the session"
            )));
        };
        match anchors.iter().find(|a| a.name == name) {
            Some(a) => Ok((instance, a)),
            None => Err(invalid(format!(
                "'{object}' ({component}) has no anchor '{name}'; it has {}",
                anchors
                    .iter()
                    .map(|a| a.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ))),
        }
    }

    pub(super) fn name_of(&self, id: ObjectId) -> String {
        self.scene.get(id).map_or(String::new(), |o| o.name.clone())
    }

    /// The batch of an `attach` order (see the module documentation).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn attach(
        &self,
        avatar: &Avatar,
        object: &str,
        to: &str,
        anchor: Option<String>,
        child_anchor: Option<String>,
        kind: Option<JointKind>,
        value: Option<f32>,
        now: Millis,
    ) -> Result<Vec<Modification>, Reject> {
        let id = self.lookup_as(avatar, object)?;
        let parent = self.lookup_as(avatar, to)?;
        // Rights before validity, as for a move.
        self.check_move(avatar, id, now)?;
        if id == self.scene.root {
            return Err(invalid("the root cannot be attached to anything"));
        }
        if id == parent {
            return Err(invalid(format!("'{object}' cannot be attached to itself")));
        }
        if self.scene.subtree(id).contains(&parent) {
            return Err(invalid(format!(
                "'{object}' cannot be attached to '{to}': '{to}' is part of '{object}' (a cycle)"
            )));
        }
        let o = self
            .scene
            .get(id)
            .ok_or_else(|| super::unknown_object(object))?;
        if !matches!(o.kind, scene::ObjectKind::Group) {
            return Err(invalid(format!(
                "'{object}' is not a group: only a group (a Transform) is attached"
            )));
        }
        if o.joint.is_some() {
            let current = o.parent.map(|p| self.name_of(p)).unwrap_or_default();
            return Err(invalid(format!(
                "'{object}' is already attached to '{current}': detach it first"
            )));
        }
        let world_parent = self.scene.world_transform(parent);
        let Some(anchor_name) = anchor else {
            // No anchors: a rigid link keeping the world pose.
            if child_anchor.is_some() {
                return Err(invalid(
                    "a child_anchor needs the parent's anchor too (anchor)",
                ));
            }
            if kind.is_some_and(|k| k != JointKind::Fixed) || value.is_some_and(|v| v != 0.0) {
                return Err(invalid(
                    "without anchors a link is fixed: a hinge or slider needs the parent's anchor that gives its axis",
                ));
            }
            let matrix = world_parent.inverse() * self.scene.world_transform(id);
            let transform = transform_for(matrix, o.transform.center).ok_or_else(|| {
                invalid(format!(
                    "the pose of '{object}' under '{to}' is not a VRML transform (a shear)"
                ))
            })?;
            return Ok(relink(object, to, transform, Some(Joint::fixed())));
        };
        let (instance, a) = self.anchor(parent, &anchor_name, false)?;
        // The child's anchor: the one named, else its `base` when it has one, else its
        // origin.
        let child = match &child_anchor {
            Some(name) => Some(self.anchor(id, name, true)?),
            None => self.anchor(id, "base", true).ok(),
        };
        let child_name = child.map(|(_, c)| c.name.clone());
        let link: &Link = match kind {
            None => a.links.first().ok_or_else(|| {
                invalid(format!("anchor '{to}.{anchor_name}' accepts no link"))
            })?,
            Some(k) => a.links.iter().find(|l| same_kind(l.kind, k)).ok_or_else(|| {
                let accepts: Vec<&str> = a.links.iter().map(|l| kind_name(l.kind)).collect();
                invalid(format!(
                    "anchor '{to}.{anchor_name}' accepts {} links; '{object}.{}' cannot be linked to it by a {} link",
                    accepts.join(" or "),
                    child_name.as_deref().unwrap_or("origin"),
                    k.as_str()
                ))
            })?,
        };
        // In double precision: the rigid motion D that takes the child's anchor frame onto
        // the parent's (scales left out, so the child keeps its own), the child's new pose
        // under `to`, `T = W(to)⁻¹ · D · W(object)`, and the pivot on the child's anchor.
        let rigid = |m: DMat4| {
            let (_, r, t) = m.to_scale_rotation_translation();
            DMat4::from_rotation_translation(r.normalize(), t)
        };
        let dmat = |id: ObjectId| self.scene.world_transform(id).as_dmat4();
        let world_anchor = dmat(instance) * frame(a);
        let world_object = dmat(id);
        let world_child = child.map_or(world_object, |(inst, c)| dmat(inst) * frame(c));
        let motion = rigid(world_anchor) * rigid(world_child).inverse();
        let parent_inverse = world_parent.as_dmat4().inverse();
        let rest = (parent_inverse * motion * world_object).as_mat4();
        let pivot = world_object
            .inverse()
            .transform_point3(world_child.w_axis.truncate())
            .as_vec3();
        let rest = transform_for(rest, pivot).ok_or_else(|| {
            invalid(format!(
                "the pose of '{object}' at '{to}.{anchor_name}' is not a VRML transform (a shear)"
            ))
        })?;
        // The axis, given in the parent's anchor frame, in `to`'s frame.
        let parent_from_anchor = parent_inverse * world_anchor;
        let mut joint = match link.kind {
            LinkKind::Fixed => Joint::fixed(),
            LinkKind::Hinge | LinkKind::Slider => {
                let axis = DVec3::from(link.axis.unwrap_or([0.0, 1.0, 0.0]));
                let [min, max] = link.limits.unwrap_or([0.0, 0.0]);
                Joint {
                    kind: if link.kind == LinkKind::Hinge {
                        JointKind::Hinge
                    } else {
                        JointKind::Slider
                    },
                    axis: parent_from_anchor
                        .transform_vector3(axis)
                        .normalize()
                        .as_vec3(),
                    limits: [min as f32, max as f32],
                    value: 0.0f32.clamp(min as f32, (max as f32).max(min as f32)),
                    ..Joint::fixed()
                }
            }
        };
        joint.anchor = Some(anchor_name.clone());
        joint.child_anchor = child_name;
        let start = joint.value;
        let target = value.unwrap_or(start);
        joint
            .check_value(target)
            .map_err(|e| invalid(format!("attach '{object}' to '{to}.{anchor_name}': {e}")))?;
        // `rest` is value 0; the joint starts at `target`.
        let at_zero = Joint {
            value: 0.0,
            ..joint.clone()
        };
        let transform = at_zero.moved(&rest, target);
        joint.value = target;
        Ok(relink(object, to, transform, Some(joint)))
    }

    /// The batch of a `detach` order: the object goes under the nearest ancestor that is
    /// neither a component instance nor inside one (the room, the world), keeping its world
    /// pose; its joint is removed.
    pub(super) fn detach(
        &self,
        avatar: &Avatar,
        object: &str,
        now: Millis,
    ) -> Result<Vec<Modification>, Reject> {
        let (id, o) = self.movable(avatar, object, now)?;
        if o.joint.is_none() {
            return Err(invalid(format!("'{object}' is not attached to anything")));
        }
        if self.own_instance(id).is_none() {
            if let Some((_, c)) = o.parent.and_then(|p| self.instance_of(p)) {
                return Err(invalid(format!(
                    "'{object}' is a moving part of a component ({c}): its joint cannot be detached"
                )));
            }
        }
        // The nearest ancestor that neither stands for a component instance nor is inside
        // one.
        let mut target = self.scene.root;
        let mut at = o.parent;
        while let Some(cur) = at {
            if self.instance_of(cur).is_none() {
                target = cur;
                break;
            }
            at = self.scene.get(cur).and_then(|p| p.parent);
        }
        let matrix = self.scene.world_transform(target).inverse() * self.scene.world_transform(id);
        let transform = transform_for(matrix, o.transform.center).ok_or_else(|| {
            invalid(format!(
                "'the world pose of '{object}' is not a VRML transform (a shear)"
            ))
        })?;
        Ok(relink(object, &self.name_of(target), transform, None))
    }

    /// The object named `object` as `avatar` sees it, once they may move it (rights before
    /// validity, as for a move).
    fn movable(
        &self,
        avatar: &Avatar,
        object: &str,
        now: Millis,
    ) -> Result<(ObjectId, &scene::Object), Reject> {
        let id = self.lookup_as(avatar, object)?;
        self.check_move(avatar, id, now)?;
        let o = self
            .scene
            .get(id)
            .ok_or_else(|| super::unknown_object(object))?;
        Ok((id, o))
    }

    /// The batch of a `set-joint` order: the object's transform moved to `value` by its
    /// joint's motion, and the joint's new value. Refused beyond the limits (nothing is
    /// clamped) and for a fixed joint.
    pub(super) fn set_joint(
        &self,
        avatar: &Avatar,
        object: &str,
        value: f32,
        now: Millis,
    ) -> Result<Vec<Modification>, Reject> {
        let (_, o) = self.movable(avatar, object, now)?;
        let Some(joint) = &o.joint else {
            return Err(invalid(format!("'{object}' has no joint: attach it first")));
        };
        if joint.kind == JointKind::Fixed {
            return Err(invalid(format!(
                "'{object}' is fixed to its parent: a fixed joint does not move"
            )));
        }
        joint
            .check_value(value)
            .map_err(|e| invalid(format!("'{object}': {e}; nothing changed")))?;
        Ok(vec![
            Modification::SetTransform {
                object: object.to_string(),
                transform: joint.moved(&o.transform, value),
            },
            Modification::SetJoint {
                object: object.to_string(),
                joint: Some(Joint {
                    value,
                    ..joint.clone()
                }),
            },
        ])
    }

    /// Refuses a plain `move` of a hinge's or slider's moving part: it moves by
    /// `set-joint` only (a part fixed to its parent may be moved on it).
    pub(super) fn check_free_to_move(&self, avatar: &Avatar, object: &str) -> Result<(), Reject> {
        // (An object hidden from the user is refused later, as an unknown one.)
        let joint = self
            .find_as(avatar, object)
            .and_then(|id| self.scene.get(id))
            .and_then(|o| o.joint.as_ref());
        match joint {
            Some(j) if j.kind != JointKind::Fixed => Err(Reject::new(
                ErrorCode::Invalid,
                format!(
                    "'{object}' moves on its {} only: send set-joint (limits [{}, {}] {})",
                    j.kind.as_str(),
                    j.limits[0],
                    j.limits[1],
                    j.kind.unit()
                ),
            )),
            _ => Ok(()),
        }
    }
}

/// The batch that puts `object` under `parent` at `transform` with `joint`.
fn relink(
    object: &str,
    parent: &str,
    transform: Transform,
    joint: Option<Joint>,
) -> Vec<Modification> {
    vec![
        Modification::Reparent {
            object: object.to_string(),
            parent: parent.to_string(),
            transform,
        },
        Modification::SetJoint {
            object: object.to_string(),
            joint,
        },
    ]
}

fn same_kind(l: LinkKind, k: JointKind) -> bool {
    matches!(
        (l, k),
        (LinkKind::Fixed, JointKind::Fixed)
            | (LinkKind::Hinge, JointKind::Hinge)
            | (LinkKind::Slider, JointKind::Slider)
    )
}

fn kind_name(l: LinkKind) -> &'static str {
    match l {
        LinkKind::Fixed => "fixed",
        LinkKind::Hinge => "hinge",
        LinkKind::Slider => "slider",
    }
}

/// An anchor's frame (`component_from_anchor`).
fn frame(a: &Anchor) -> DMat4 {
    let [x, y, z, angle] = a.orientation;
    let rotation = DQuat::from_axis_angle(DVec3::new(x, y, z).normalize(), angle);
    DMat4::from_rotation_translation(rotation, DVec3::from(a.position))
}

/// The VRML transform with centre `center` (and no scale orientation) whose matrix is
/// `m`, when there is one (no shear): `m = T(t + c) · R · S · T(−c)`, so `t = p − c + R·S·c`
/// with `p` the translation of `m`.
pub(super) fn transform_for(m: Mat4, center: Vec3) -> Option<Transform> {
    let (scale, rotation, p) = m.to_scale_rotation_translation();
    let rotation = Quat::normalize(rotation);
    let t = Transform {
        translation: p - center + rotation * (scale * center),
        rotation,
        scale,
        scale_orientation: Quat::IDENTITY,
        center,
    };
    let ok = t.matrix().abs_diff_eq(
        m,
        POSE_TOLERANCE
            * m.abs()
                .to_cols_array()
                .iter()
                .fold(1.0f32, |a, b| a.max(*b)),
    );
    ok.then_some(t)
}
