//! `floor-load`: the mass of each component standing on a floor over its footprint.
//!
//! For every furniture or luminaire item with a mass m (`provis:mass-kg`) that rests on a
//! structure item (a piece of it touches, within the contact tolerance g, a structure piece
//! whose top is at most g above the item's bottom — see the `model` module):
//!
//! q = m / A, with A the area of the **convex hull of the item's vertices projected on the
//! horizontal plane** (x–z; Andrew's monotone chain, then the shoelace formula), floored at
//! 1 cm² so that a knife-edge footprint gives a large, finite load. A finding when
//! q > `limit_kg_m2`. The load is spread over the whole hull, as a distributed imposed load
//! (EN 1991-1-1 q_k; the default limit, 306 kg/m², is its 3.0 kN/m² for offices); the
//! concentrated load under a leg (Q_k) is not checked. Masses do not add up through stacks:
//! a safe on a desk loads the desk, not the floor, in this rule.

use glam::Vec2;

use crate::fmt;
use crate::model::Model;
use crate::report::Finding;
use crate::rules::FloorLoad;

/// Smallest footprint area used, m².
pub const MIN_FOOTPRINT_M2: f64 = 1e-4;

/// Area (m²) of the convex hull of `points` (Andrew's monotone chain, shoelace formula).
pub fn hull_area(points: &[Vec2]) -> f64 {
    let mut p: Vec<Vec2> = points.to_vec();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    p.dedup();
    if p.len() < 3 {
        return 0.0;
    }
    let cross = |o: Vec2, a: Vec2, b: Vec2| (a - o).perp_dot(b - o);
    let mut hull: Vec<Vec2> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let seq: Box<dyn Iterator<Item = &Vec2>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in seq {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    let mut twice = 0.0f64;
    for i in 0..hull.len() {
        let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
        twice += a.x as f64 * b.y as f64 - b.x as f64 * a.y as f64;
    }
    0.5 * twice.abs()
}

/// Runs the rule; `Err(reason)` when it is not run.
pub(crate) fn check(model: &Model, rules: &FloorLoad) -> Result<Vec<Finding>, String> {
    if !rules.enabled {
        return Err("disabled".into());
    }
    let mut out = Vec::new();
    for (k, item) in model.items.iter().enumerate() {
        if item.is_structure() {
            continue;
        }
        let Some(m) = item.component.as_ref().and_then(|c| c.mass_kg) else {
            continue;
        };
        let floor = model
            .touches_of(k)
            .filter(|(o, _, on)| *on && model.items[*o].is_structure())
            .map(|(o, _, _)| o)
            .next();
        let Some(floor) = floor else { continue };
        let projected: Vec<Vec2> = item.vertices.iter().map(|v| Vec2::new(v.x, v.z)).collect();
        let area = hull_area(&projected).max(MIN_FOOTPRINT_M2);
        let q = m as f64 / area;
        if q > rules.limit_kg_m2 {
            out.push(Finding {
                rule: "floor-load".into(),
                severity: rules.severity,
                objects: vec![item.name.clone(), model.name(floor).to_string()],
                value: q,
                limit: rules.limit_kg_m2,
                unit: "kg/m²".into(),
                message: format!(
                    "{} puts {} kg on a footprint of {} m² of {}: {} kg/m², over the limit of {} kg/m²",
                    item.name,
                    fmt(m as f64, 1),
                    fmt(area, 3),
                    model.name(floor),
                    fmt(q, 0),
                    fmt(rules.limit_kg_m2, 0)
                ),
            });
        }
    }
    Ok(out)
}
