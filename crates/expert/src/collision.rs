//! `collision`: objects that interpenetrate.
//!
//! For every pair of items, at least one of them furniture or a luminaire and neither
//! nested in the other, the penetration depth is δ = −min d over their piece pairs, d the
//! signed distance of [`parry3d::query::contact`] (see the `model` module); a finding when
//! δ > `depth_mm`. Touching (δ ≈ 0: desk legs on the floor, a lamp on a desk, a panel on
//! the ceiling) and shallow overlaps up to the tolerance are contact, not collision. An
//! object sunk into a wall, floor or ceiling is a collision with that structure item.
//! Two parts of one `[[assembly]]` are never a collision.

use crate::assembly::{self, Assembly};
use crate::fmt;
use crate::model::Model;
use crate::report::Finding;
use crate::rules::Collision;

/// Runs the rule; `Err(reason)` when it is not run. `depth` is `depth_mm` in metres.
pub(crate) fn check(
    model: &Model,
    rules: &Collision,
    assemblies: &[Assembly],
    depth: f32,
) -> Result<Vec<Finding>, String> {
    if !rules.enabled {
        return Err("disabled".into());
    }
    let part_of = assembly::parts(model, assemblies);
    let mut out = Vec::new();
    for (&(a, b), t) in &model.touches {
        if t.dist >= -depth || part_of[a].is_some_and(|x| part_of[b] == Some(x)) {
            continue;
        }
        // Furniture first, structure second.
        let (a, b) = if model.items[a].is_structure() {
            (b, a)
        } else {
            (a, b)
        };
        let mm = -t.dist as f64 * 1000.0;
        let message = if model.items[b].is_structure() {
            format!(
                "{} is sunk {} mm into {} (more than {} mm)",
                model.name(a),
                fmt(mm, 0),
                model.name(b),
                fmt(rules.depth_mm, 1)
            )
        } else {
            format!(
                "{} and {} interpenetrate by {} mm (more than {} mm)",
                model.name(a),
                model.name(b),
                fmt(mm, 0),
                fmt(rules.depth_mm, 1)
            )
        };
        out.push(Finding {
            rule: "collision".into(),
            severity: rules.severity,
            objects: vec![model.name(a).to_string(), model.name(b).to_string()],
            value: mm,
            limit: rules.depth_mm,
            unit: "mm".into(),
            message,
        });
    }
    Ok(out)
}
