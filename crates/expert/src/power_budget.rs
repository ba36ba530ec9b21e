//! `power-budget`: the electrical power of the components against a budget.
//!
//! P = Σᵢ Pᵢ over the active component instances i with `provis:power-w` (an instance in
//! an unchosen `Switch` choice or a coarser `LOD` level does not count); a finding when
//! P > `limit_w`. Per room (`[[power-budget.room]]`): the sum runs over the instances whose
//! centre — the centre of the bounding box of their shapes, or their origin when they have
//! none — lies inside the room object's bounding box (so furniture counts in the room it
//! stands in whether or not it is a child of the room in the scene tree).

use glam::{Mat4, Vec3};
use scene::{ObjectId, Scene};

use crate::fmt;
use crate::report::Finding;
use crate::rules::{PowerBudget, Rules, RulesError};

/// The world bounding box of the active shapes under `id`, if any.
pub(crate) fn subtree_box(scene: &Scene, id: ObjectId) -> Option<(Vec3, Vec3)> {
    let parent = scene
        .get(id)
        .and_then(|o| o.parent)
        .map_or(Mat4::IDENTITY, |p| scene.world_transform(p));
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    let mut stack = vec![(id, parent)];
    while let Some((i, m)) = stack.pop() {
        let Some(o) = scene.get(i) else { continue };
        if scene.inactive.contains(&i) {
            continue;
        }
        let world = m * o.transform.matrix();
        if let scene::ObjectKind::Shape(s) = &o.kind {
            for p in &s.mesh.positions {
                let w = world.transform_point3(*p);
                lo = lo.min(w);
                hi = hi.max(w);
            }
        }
        stack.extend(o.children.iter().map(|&c| (c, world)));
    }
    (lo.x <= hi.x).then_some((lo, hi))
}

/// (name, power W, centre) of every active component instance with a power.
fn consumers(scene: &Scene) -> Vec<(String, f64, Vec3)> {
    let mut out: Vec<(String, f64, Vec3)> = scene
        .objects()
        .filter(|(id, _)| scene.is_active(*id))
        .filter_map(|(id, o)| {
            let p = o.component.as_ref()?.power_w?;
            let centre = subtree_box(scene, id)
                .map(|(lo, hi)| 0.5 * (lo + hi))
                .unwrap_or_else(|| scene.world_transform(id).transform_point3(Vec3::ZERO));
            Some((o.name.clone(), p as f64, centre))
        })
        .collect();
    out.sort_by(|a, b| b.1.total_cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
    out
}

fn finding(
    rules: &PowerBudget,
    mut objects: Vec<String>,
    room: Option<&str>,
    parts: &[&(String, f64, Vec3)],
    total: f64,
    limit: f64,
) -> Finding {
    let list: Vec<String> = parts
        .iter()
        .take(5)
        .map(|(n, p, _)| format!("{n} {} W", fmt(*p, 1)))
        .collect();
    let more = if parts.len() > 5 { ", …" } else { "" };
    let what = match room {
        Some(r) => {
            objects.insert(0, r.to_string());
            format!("the electrical power in {r}")
        }
        None => "the total electrical power".to_string(),
    };
    Finding {
        rule: "power-budget".into(),
        severity: rules.severity,
        objects,
        value: total,
        limit,
        unit: "W".into(),
        message: format!(
            "{what} is {} W, over the budget of {} W ({}{more})",
            fmt(total, 1),
            fmt(limit, 1),
            list.join(", ")
        ),
    }
}

/// Runs the rule; `Err(reason)` when it is not run.
pub(crate) fn check(scene: &Scene, rules: &PowerBudget) -> Result<Vec<Finding>, String> {
    if !rules.enabled {
        return Err("disabled".into());
    }
    if rules.limit_w.is_none() && rules.room.is_empty() {
        return Err("no budget: give [power-budget] limit_w or [[power-budget.room]]".into());
    }
    let all = consumers(scene);
    let mut out = Vec::new();
    if let Some(limit) = rules.limit_w {
        let total: f64 = all.iter().map(|c| c.1).sum();
        if total > limit {
            let parts: Vec<_> = all.iter().collect();
            let names = all.iter().map(|c| c.0.clone()).collect();
            out.push(finding(rules, names, None, &parts, total, limit));
        }
    }
    for room in &rules.room {
        let Some((lo, hi)) = scene
            .find(&room.object)
            .and_then(|id| subtree_box(scene, id))
        else {
            continue;
        };
        let inside: Vec<_> = all
            .iter()
            .filter(|c| c.2.cmpge(lo).all() && c.2.cmple(hi).all())
            .collect();
        let total: f64 = inside.iter().map(|c| c.1).sum();
        if total > room.limit_w {
            let names = inside.iter().map(|c| c.0.clone()).collect();
            out.push(finding(
                rules,
                names,
                Some(&room.object),
                &inside,
                total,
                room.limit_w,
            ));
        }
    }
    Ok(out)
}

impl Rules {
    /// Checks that the objects the rules name exist in `scene` (rooms of
    /// `[[power-budget.room]]`, task areas, the patterns of `[[assembly]]`); [`crate::check`]
    /// ignores those that do not.
    pub fn validate_against(&self, scene: &Scene) -> Result<(), RulesError> {
        for r in &self.power_budget.room {
            if scene.find(&r.object).is_none() {
                return Err(RulesError {
                    location: None,
                    message: format!(
                        "[[power-budget.room]] object = \"{}\": no object of that name in the scene",
                        r.object
                    ),
                });
            }
        }
        for a in &self.task_area {
            if scene.find(&a.object).is_none() {
                return Err(RulesError {
                    location: None,
                    message: format!(
                        "[[task-area]] object = \"{}\": no object of that name in the scene",
                        a.object
                    ),
                });
            }
        }
        crate::assembly::validate_against(&self.assembly, scene)
    }
}
