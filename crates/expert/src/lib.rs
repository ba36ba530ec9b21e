//! # expert — the Expert's rules (DESIGN R11, paper §2.3)
//!
//! The Expert checks a prototype against the rules of the trade. This crate is its core: a
//! pure function of a [`scene::Scene`] and [`Rules`] to a [`Report`] — no files, sockets
//! or users — cheap enough to run on every revision of a session.
//!
//! | rule id | what | value, limit |
//! |---|---|---|
//! | `power-budget` | total electrical power of the components, project-wide and per room | W |
//! | `floor-load` | mass over footprint of each component standing on a floor | kg/m² |
//! | `collision` | interpenetration between objects deeper than a tolerance | mm |
//! | `support` | furniture or luminaire touching nothing and nested in nothing | mm (clearance) |
//! | `clearance` | a door's or sash's swing, and the space in front of a door, free of furniture | ° reached, mm |
//! | `task-illuminance` | maintained illuminance of each task area (EN 12464-1 grid) | lx |
//! | `uniformity` | E_min / Ē of each task area | — |
//!
//! A session checks successive revisions with a [`Checker`], which keeps the geometry of
//! its last check and, when a revision only moved objects, recomputes the contacts of the
//! items that moved only (same report).
//!
//! Each rule's equations and thresholds are documented in its module ([`power_budget`],
//! [`floor_load`], [`collision`], [`support`], [`clearance`], [`task_area`]); the lighting rules need the
//! illuminance at points, which the caller gives ([`check_lit`], [`Illuminance`]); the geometry they share (items, convex
//! pieces, contacts through `parry3d`) in the `model` module; the rules file in
//! `docs/expert.md`.
//!
//! ```
//! let text = "#VRML V2.0 utf8\n\
//!     DEF Floor Shape { geometry IndexedFaceSet { coord Coordinate { point [ 0 0 0, 0 0 4, 4 0 4, 4 0 0 ] } coordIndex [ 0 1 2 3 ] } }\n\
//!     DEF Lamp Transform { translation 1 1 1 children [\n\
//!       WorldInfo { info [ \"provis:power-w=300\" ] }\n\
//!       Shape { geometry Box { size 0.2 0.2 0.2 } } ] }";
//! let world = vrml97::load_str("room.wrl", text, &Default::default()).unwrap();
//! let scene = scene::vrml::from_world(&world, None, &Default::default()).unwrap();
//! let rules = expert::Rules::from_toml("[power-budget]\nlimit_w = 200").unwrap();
//! let report = expert::check(&scene, &rules);
//! let rules_found: Vec<&str> = report.findings.iter().map(|f| f.rule.as_str()).collect();
//! assert_eq!(rules_found, ["power-budget", "support"]); // 300 W > 200 W; the lamp floats
//! assert_eq!(report.passed, ["floor-load", "collision"]);
//! ```

pub mod assembly;
pub mod clearance;
pub mod collision;
pub mod floor_load;
mod model;
pub mod power_budget;
pub mod report;
pub mod rules;
pub mod support;
pub mod surfaces;
pub mod task_area;

#[cfg(test)]
mod tests;

use std::collections::BTreeMap;

pub use report::{Finding, Report, Severity, Skipped};
pub use rules::{Rules, RulesError};
use scene::class::ObjectClass;
use scene::Scene;
pub use task_area::Illuminance;

/// The rule ids, in the order they run and report.
pub const RULE_IDS: &[&str] = &[
    "power-budget",
    "floor-load",
    "collision",
    "support",
    "clearance",
];

/// Checks `scene` against `rules`, classing objects by [`scene::class`] without overrides.
pub fn check(scene: &Scene, rules: &Rules) -> Report {
    check_with_classes(scene, &BTreeMap::new(), rules)
}

/// [`check`] with the session's class overrides (object name → class), as
/// [`scene::class::classify_all`] takes them.
pub fn check_with_classes(
    scene: &Scene,
    overrides: &BTreeMap<String, ObjectClass>,
    rules: &Rules,
) -> Report {
    let model = model::Model::build(scene, overrides, contact_tolerance(rules));
    report_of(scene, overrides, &model, rules)
}

/// The contact tolerance g of the model: the support's gap, m (penetrations of any depth
/// are found within it).
fn contact_tolerance(rules: &Rules) -> f32 {
    ((rules.support.gap_mm / 1000.0) as f32).max(0.0)
}

/// The Expert of a session: checks successive revisions of one scene, keeping the geometry
/// of its last check, so that a revision that only moved objects costs the pieces and
/// contacts of the items that moved instead of the whole scene. Its report is the one
/// [`check_with_classes`] gives (the same model is reached); anything else than moves (an
/// object added or removed, a class changed) is checked from scratch.
#[derive(Default)]
pub struct Checker {
    model: Option<model::Model>,
}

impl Checker {
    /// A checker with nothing kept.
    pub fn new() -> Checker {
        Checker::default()
    }

    /// Checks `scene` as [`check_with_classes`] does.
    pub fn check(
        &mut self,
        scene: &Scene,
        overrides: &BTreeMap<String, ObjectClass>,
        rules: &Rules,
    ) -> Report {
        let g = contact_tolerance(rules);
        let kept = match self.model.as_mut() {
            Some(m) => m.update(scene, overrides, g),
            None => false,
        };
        if !kept {
            self.model = Some(model::Model::build(scene, overrides, g));
        }
        match &self.model {
            Some(model) => report_of(scene, overrides, model, rules),
            None => unreachable!("a model was just made"),
        }
    }

    /// Drops the kept geometry: the next check builds it anew.
    pub fn forget(&mut self) {
        self.model = None;
    }
}

fn report_of(
    scene: &Scene,
    overrides: &BTreeMap<String, ObjectClass>,
    model: &model::Model,
    rules: &Rules,
) -> Report {
    let depth = (rules.collision.depth_mm / 1000.0) as f32;
    let mut report = Report::default();
    let mut outcome = |id: &str, result: Result<Vec<Finding>, String>| report.record(id, result);
    outcome(
        "power-budget",
        power_budget::check(scene, &rules.power_budget),
    );
    outcome("floor-load", floor_load::check(model, &rules.floor_load));
    outcome(
        "collision",
        collision::check(model, &rules.collision, &rules.assembly, depth),
    );
    outcome(
        "support",
        support::check(model, &rules.support, &rules.assembly),
    );
    outcome(
        "clearance",
        clearance::check(scene, overrides, &rules.clearance),
    );
    // The lighting rules need a solution, which only [`check_lit`]'s caller has.
    if !rules.task_area.is_empty() {
        for id in LIGHTING_RULES {
            report.record(id, Err(NEEDS_LIGHTING.to_string()));
        }
    }
    report
}

/// The rules [`check_lit`] measures on a lighting solution.
const LIGHTING_RULES: [&str; 2] = ["task-illuminance", "uniformity"];

/// Why the lighting rules are not run without a solution.
const NEEDS_LIGHTING: &str = "needs the lighting solution (provis check solves it)";

/// [`check_with_classes`] with the lighting rules (`task-illuminance`, `uniformity`)
/// measured with `light` when `rules` name task areas. Without a light (and in
/// [`check_with_classes`], [`Checker`]) they are reported as not run; without task areas
/// they are not mentioned.
pub fn check_lit(
    scene: &Scene,
    overrides: &BTreeMap<String, ObjectClass>,
    rules: &Rules,
    light: Option<&dyn Illuminance>,
) -> Report {
    let mut report = check_with_classes(scene, overrides, rules);
    let Some(light) = light.filter(|_| !rules.task_area.is_empty()) else {
        return report;
    };
    report
        .skipped
        .retain(|s| !LIGHTING_RULES.contains(&s.rule.as_str()));
    let (illuminance, uniformity) =
        task_area::check(scene, &rules.task_area, &rules.lighting, light);
    report.record(LIGHTING_RULES[0], illuminance);
    report.record(LIGHTING_RULES[1], uniformity);
    report
}

/// Formats a number for a message: at most `digits` decimals, trailing zeros dropped.
pub(crate) fn fmt(x: f64, digits: usize) -> String {
    let s = format!("{x:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}
