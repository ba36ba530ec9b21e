//! The lighting entity's report: where a solve stands, sent to clients as the `lighting`
//! message (docs/protocol.md) and travelling on the bus as its report stimulus.

use radiosity::IterationReport;
use serde::{Deserialize, Serialize};

/// Where a solve stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LightingState {
    /// A solve of `scene_revision` is under way; the figures are the previous solution's
    /// when it starts, then, every [`super::LightingConfig::progress`] of a long solve, this
    /// solve's so far.
    Converging,
    /// The solution of `scene_revision` met the solver's stopping rule.
    Converged,
    /// The time budget ran out first: the textures are the best so far and refinement
    /// goes on.
    Budget,
    /// The iteration limit was reached without meeting the stopping rule.
    NotConverged,
    /// The scene could not be lit (`message` says why); textures unchanged.
    Failed,
}

/// The lighting entity's report, sent to clients as the `lighting` message.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightingStatus {
    /// The scene revision the figures (and the latest textures) are of.
    pub scene_revision: u64,
    /// Where the solve stands.
    pub state: LightingState,
    /// Relative L1 change of leaf radiosity in the last iteration, `Σ A|ΔB| / Σ A·B`:
    /// the engine's error estimate for now (`None` before any iteration).
    pub residual: Option<f32>,
    /// Links above the oracle's threshold still waiting to be refined.
    pub pending: usize,
    /// Iterations of this solve.
    pub iterations: usize,
    /// Elements in the hierarchy.
    pub elements: usize,
    /// Links.
    pub links: usize,
    /// Wall time of this solve so far, seconds.
    pub seconds: f64,
    /// Why it failed, or a warning.
    #[serde(default)]
    pub message: Option<String>,
}

impl LightingStatus {
    /// The status of a solution of `scene_revision` after `iterations` iterations of this
    /// solve, with the figures of its last iteration's `report`, `seconds` into it.
    pub fn of_report(
        scene_revision: u64,
        state: LightingState,
        report: &IterationReport,
        iterations: usize,
        seconds: f64,
    ) -> LightingStatus {
        LightingStatus {
            scene_revision,
            state,
            residual: Some(report.residual),
            pending: report.pending,
            iterations,
            elements: report.elements,
            links: report.links,
            seconds,
            message: None,
        }
    }
}
