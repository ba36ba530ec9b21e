//! `support`: furniture and luminaires that float.
//!
//! An item that is not structure is supported when it touches another item (signed
//! distance d ≤ g = `gap_mm` over some pair of their pieces: it stands on it, hangs from
//! it, leans on it or is sunk into it) or is nested in another item in the scene tree (a
//! component attached to another, as joints are written). Otherwise it floats: a finding
//! whose value is its clearance, the distance to the nearest other item (mm), against the
//! limit g. Support is not transitive: a lamp on a floating desk is supported; the desk is
//! the finding.

use crate::fmt;
use crate::model::Model;
use crate::report::Finding;
use crate::rules::Support;

/// Runs the rule; `Err(reason)` when it is not run.
pub(crate) fn check(model: &Model, rules: &Support) -> Result<Vec<Finding>, String> {
    if !rules.enabled {
        return Err("disabled".into());
    }
    let mut out = Vec::new();
    for (k, item) in model.items.iter().enumerate() {
        if item.is_structure() || !item.ancestors.is_empty() {
            continue;
        }
        if model.touches_of(k).next().is_some() {
            continue;
        }
        let clearance = model.clearance(k);
        let (value, away) = if clearance.is_finite() {
            let mm = clearance as f64 * 1000.0;
            (mm, format!(", {} mm from anything", fmt(mm, 0)))
        } else {
            (0.0, " (there is nothing else)".to_string())
        };
        out.push(Finding {
            rule: "support".into(),
            severity: rules.severity,
            objects: vec![item.name.clone()],
            value,
            limit: rules.gap_mm,
            unit: "mm".into(),
            message: format!(
                "{} touches nothing and hangs from nothing: it floats{away}",
                item.name
            ),
        });
    }
    Ok(out)
}
