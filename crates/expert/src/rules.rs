//! The rules' settings, read from TOML (`docs/expert.md`). Every section and key is
//! optional; an absent one takes the default documented on its field.

use serde::{Deserialize, Serialize};

use crate::assembly::Assembly;
use crate::clearance::Clearance;
use crate::report::Severity;
use crate::task_area::{Lighting, TaskArea};

/// The settings of every rule.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Rules {
    /// `[power-budget]`.
    #[serde(rename = "power-budget")]
    pub power_budget: PowerBudget,
    /// `[floor-load]`.
    #[serde(rename = "floor-load")]
    pub floor_load: FloorLoad,
    /// `[collision]`.
    pub collision: Collision,
    /// `[support]`.
    pub support: Support,
    /// `[clearance]`: door swings and the space in front of doors.
    pub clearance: Clearance,
    /// `[lighting]`: the maintenance factor of the lighting rules.
    pub lighting: Lighting,
    /// `[[task-area]]`: the areas the lighting rules measure (none by default: the rules
    /// are then not run).
    #[serde(rename = "task-area")]
    pub task_area: Vec<TaskArea>,
    /// `[[assembly]]`: parts that make one object though the file does not group them
    /// (never a collision between two of them).
    pub assembly: Vec<Assembly>,
}

/// `[power-budget]`: total electrical power against a budget.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PowerBudget {
    /// Run the rule (default true).
    pub enabled: bool,
    /// Budget for the whole project, W. None (the default): no project-wide budget.
    pub limit_w: Option<f64>,
    /// `[[power-budget.room]]`: budgets per room.
    pub room: Vec<RoomBudget>,
    /// Default `error`.
    pub severity: Severity,
}

impl Default for PowerBudget {
    fn default() -> Self {
        PowerBudget {
            enabled: true,
            limit_w: None,
            room: Vec::new(),
            severity: Severity::Error,
        }
    }
}

/// `[[power-budget.room]]`: the components whose bounding-box centre lies in `object`'s
/// bounding box share `limit_w`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoomBudget {
    /// DEF name of the room (a group of walls, floor and ceiling).
    pub object: String,
    /// Budget, W.
    pub limit_w: f64,
}

/// `[floor-load]`: mass over footprint of each object standing on a floor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FloorLoad {
    /// Run the rule (default true).
    pub enabled: bool,
    /// Most mass per footprint area, kg/m². Default 306: the imposed load of EN 1991-1-1
    /// for offices (category B, q_k = 3.0 kN/m²) divided by g = 9.81 m/s².
    pub limit_kg_m2: f64,
    /// Default `error`.
    pub severity: Severity,
}

impl Default for FloorLoad {
    fn default() -> Self {
        FloorLoad {
            enabled: true,
            limit_kg_m2: 306.0,
            severity: Severity::Error,
        }
    }
}

/// `[collision]`: interpenetration between objects.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Collision {
    /// Run the rule (default true).
    pub enabled: bool,
    /// Deepest interpenetration that is still contact, mm (default 5).
    pub depth_mm: f64,
    /// Default `error`.
    pub severity: Severity,
}

impl Default for Collision {
    fn default() -> Self {
        Collision {
            enabled: true,
            depth_mm: 5.0,
            severity: Severity::Error,
        }
    }
}

/// `[support]`: furniture and luminaires touching nothing.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Support {
    /// Run the rule (default true).
    pub enabled: bool,
    /// Widest gap that still counts as contact, mm (default 5; also the contact tolerance
    /// of `floor-load`).
    pub gap_mm: f64,
    /// Default `warning`.
    pub severity: Severity,
}

impl Default for Support {
    fn default() -> Self {
        Support {
            enabled: true,
            gap_mm: 5.0,
            severity: Severity::Warning,
        }
    }
}

/// A rules file that cannot be used: where and why.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{}{message}", location.map(|(l, c)| format!("{l}:{c}: ")).unwrap_or_default())]
pub struct RulesError {
    /// 1-based line and column, when the TOML reader knows them.
    pub location: Option<(usize, usize)>,
    /// What was expected.
    pub message: String,
}

impl Rules {
    /// Reads rules from TOML text. Unknown sections and keys are errors (a misspelt
    /// `limit_w` must not silently leave the default in force), as are negative or
    /// non-finite limits.
    pub fn from_toml(text: &str) -> Result<Rules, RulesError> {
        let rules: Rules = toml::from_str(text).map_err(|e| RulesError {
            location: e.span().map(|s| line_column(text, s.start)),
            message: e.message().trim_end().to_string(),
        })?;
        rules.validate()?;
        Ok(rules)
    }

    fn validate(&self) -> Result<(), RulesError> {
        let mut limits = vec![
            ("floor-load.limit_kg_m2", self.floor_load.limit_kg_m2),
            ("collision.depth_mm", self.collision.depth_mm),
            ("support.gap_mm", self.support.gap_mm),
            ("clearance.front_m", self.clearance.front_m),
            ("clearance.tolerance_mm", self.clearance.tolerance_mm),
        ];
        if let Some(l) = self.power_budget.limit_w {
            limits.push(("power-budget.limit_w", l));
        }
        for r in &self.power_budget.room {
            limits.push(("power-budget.room.limit_w", r.limit_w));
        }
        for a in &self.task_area {
            limits.push(("task-area.height_m", a.height_m));
            limits.push(("task-area.border_m", a.border_m));
            limits.push(("task-area.surrounding_m", a.surrounding_m));
            limits.push(("task-area.ez_lux", a.ez_lux));
            if let Some(h) = a.cylindrical_m {
                limits.push(("task-area.cylindrical_m", h));
            }
        }
        for (key, v) in limits {
            if !(v.is_finite() && v >= 0.0) {
                return Err(RulesError {
                    location: None,
                    message: format!("{key} = {v}: expected a non-negative number"),
                });
            }
        }
        let within = |key: &str, v: f64, lo_open: bool, hi: f64| {
            let above = if lo_open { v > 0.0 } else { v >= 0.0 };
            if v.is_finite() && above && v <= hi {
                Ok(())
            } else {
                let lo = if lo_open { "(0" } else { "[0" };
                Err(RulesError {
                    location: None,
                    message: format!("{key} = {v}: expected a number in {lo}, {hi}]"),
                })
            }
        };
        within(
            "lighting.maintenance_factor",
            self.lighting.maintenance_factor,
            true,
            1.0,
        )?;
        for a in &self.task_area {
            within("task-area.em_lux", a.em_lux, true, 1e5)?;
            within("task-area.u0", a.u0, false, 1.0)?;
        }
        crate::assembly::validate(&self.assembly)?;
        Ok(())
    }
}

/// 1-based line and column (in characters) of byte `offset` of `text`.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}
