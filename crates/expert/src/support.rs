//! `support`: furniture and luminaires that float.
//!
//! An item that is not structure is supported when it touches another item (signed
//! distance d ≤ g = `gap_mm` over some pair of their pieces: it stands on it, hangs from
//! it, leans on it or is sunk into it) or is nested in another item in the scene tree (a
//! component attached to another, as joints are written). Otherwise it floats: a finding
//! whose value is its clearance, the distance to the nearest other item (mm), against the
//! limit g. Support is not transitive: a lamp on a floating desk is supported; the desk is
//! the finding. The parts of an `[[assembly]]` are one object: it is supported when one
//! of its parts touches an item outside it (or is nested in one), and a floating assembly
//! is one finding naming all its parts.

use crate::assembly::{self, Assembly};
use crate::fmt;
use crate::model::Model;
use crate::report::Finding;
use crate::rules::Support;

/// Runs the rule; `Err(reason)` when it is not run.
pub(crate) fn check(
    model: &Model,
    rules: &Support,
    assemblies: &[Assembly],
) -> Result<Vec<Finding>, String> {
    if !rules.enabled {
        return Err("disabled".into());
    }
    let part_of = assembly::parts(model, assemblies);
    let mut out = Vec::new();
    for (k, item) in model.items.iter().enumerate() {
        if item.is_structure() || !item.ancestors.is_empty() || part_of[k].is_some() {
            continue;
        }
        if model.touches_of(k).next().is_some() {
            continue;
        }
        out.push(floating(model, rules, &[k], &item.name));
    }
    for (x, a) in assemblies.iter().enumerate() {
        let parts: Vec<usize> = (0..model.items.len())
            .filter(|&k| part_of[k] == Some(x))
            .collect();
        let held = |k: usize| {
            let item = &model.items[k];
            item.is_structure()
                || !item.ancestors.is_empty()
                || model.touches_of(k).any(|(o, _, _)| part_of[o] != Some(x))
        };
        if parts.is_empty() || parts.iter().any(|&k| held(k)) {
            continue;
        }
        out.push(floating(model, rules, &parts, &a.name));
    }
    Ok(out)
}

/// The finding for the items `ks` (one item, or an assembly's parts) floating, `name`
/// being what they make.
fn floating(model: &Model, rules: &Support, ks: &[usize], name: &str) -> Finding {
    let clearance = model.clearance_of(ks);
    let (value, away) = if clearance.is_finite() {
        let mm = clearance as f64 * 1000.0;
        (mm, format!(", {} mm from anything", fmt(mm, 0)))
    } else {
        (0.0, " (there is nothing else)".to_string())
    };
    Finding {
        rule: "support".into(),
        severity: rules.severity,
        objects: ks.iter().map(|&k| model.name(k).to_string()).collect(),
        value,
        limit: rules.gap_mm,
        unit: "mm".into(),
        message: format!("{name} touches nothing and hangs from nothing: it floats{away}"),
    }
}
