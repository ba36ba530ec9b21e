//! The solve loop: [`Solver::run`] iterates refine → gather → push–pull
//! ([`Solver::iterate`], Figure 9 of the paper) until the stopping rule holds, the
//! iteration limit or the time budget is reached, or the caller stops it. Every caller
//! (`provis solve`, `illuminance`, `replay`, the lighting entity, the tests) runs this one
//! loop, so they all stop by the same rules.
//!
//! **Anytime** (the paper's fig. 10, DESIGN R5): with a time budget the run returns the
//! best solution so far, so that an interactive caller can publish it, handle new
//! changes first ([`Solver::update`]) and run again. **View importance**
//! ([`Solver::set_view_importance`]): the surfaces the users see come first. The
//! Gauss–Seidel sweep visits sides by decreasing importance (seen surfaces gather the
//! freshest radiosity of the sweep), and when a full iteration no longer fits in the
//! budget, a local pass over the seen sides alone (gather and push–pull, the local pass
//! of [`Solver::update`]) brings them the indirect light computed so far. Importance
//! orders work; it never changes the converged solution.

use std::ops::ControlFlow;
use std::time::{Duration, Instant};

use serde::Serialize;

use crate::error::Warning;
use crate::report::IterationReport;
use crate::solver::Solver;

/// When a [`Solver::run`] stops, besides the stopping rule
/// ([`IterationReport::meets_stopping_rule`] at [`crate::Settings::tolerance`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Until {
    /// Wall-time budget: no iteration starts that would end past it, predicted from the
    /// previous iteration's duration. The first iteration of a run always starts (an
    /// iteration cannot be interrupted), so repeated runs always progress. `None`: no
    /// budget.
    pub budget: Option<Duration>,
    /// Iteration limit, counted since the last change ([`Solver::update`]) or since the
    /// start for a solver never updated — so runs cut short by a budget or by the caller
    /// share it. `None`: [`crate::Settings::max_iterations`].
    pub max_iterations: Option<usize>,
}

impl Until {
    /// Until converged, within the settings' iteration limit.
    pub fn converged() -> Until {
        Until::default()
    }

    /// Until converged or until the next iteration would not fit in `budget`.
    pub fn budget(budget: Duration) -> Until {
        Until {
            budget: Some(budget),
            ..Until::default()
        }
    }
}

/// Why a [`Solver::run`] stopped.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Stop {
    /// The stopping rule holds (a scene that emits nothing holds it after one iteration):
    /// nothing is left to do until the next change.
    #[default]
    Converged,
    /// The iteration limit was reached first (recorded as [`Warning::NotConverged`]).
    IterationLimit,
    /// The next iteration would not have fitted in the time budget.
    Budget,
    /// The caller's `on_iteration` returned [`ControlFlow::Break`].
    Caller,
}

/// What a [`Solver::run`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Progress {
    /// Iterations done by this run.
    pub iterations: usize,
    /// Why it stopped.
    pub stop: Stop,
    /// The solution meets the stopping rule: nothing is left to do until the next
    /// change ([`Solver::is_settled`]).
    pub converged: bool,
    /// Relative L1 change of radiosity in the last iteration, the error estimate
    /// (infinite before any iteration).
    pub residual: f32,
    /// Links the oracle wants split but the refinement budget deferred.
    pub pending: usize,
    /// Time spent by this run.
    pub elapsed: Duration,
    /// Sides of the local pass over the seen surfaces when a full iteration did not fit
    /// (0: none).
    pub local_sides: usize,
}

impl Solver {
    /// Iterates until the stopping rule holds or `until` says stop; `on_iteration` sees
    /// the solver and every report, and stops the run by returning
    /// [`ControlFlow::Break`]. A settled solver ([`Solver::is_settled`]) returns at once
    /// ([`Solver::update`] wakes it up). At the iteration limit a
    /// [`Warning::NotConverged`] is recorded. When the budget stops the run and view
    /// importance is set, the seen surfaces get a local pass (module docs).
    pub fn run(
        &mut self,
        until: &Until,
        mut on_iteration: impl FnMut(&Solver, &IterationReport) -> ControlFlow<()>,
    ) -> Progress {
        let start = Instant::now();
        let max_iterations = until.max_iterations.unwrap_or(self.settings.max_iterations);
        let mut p = Progress {
            residual: self.reports().last().map_or(f32::INFINITY, |r| r.residual),
            ..Progress::default()
        };
        let mut last_iteration = Duration::ZERO;
        p.stop = loop {
            if self.settled {
                break Stop::Converged;
            }
            if self.reports().len() >= max_iterations + self.iterations_at_change {
                // Once per change, however many runs reach the limit.
                self.warnings
                    .retain(|w| !matches!(w, Warning::NotConverged { .. }));
                self.warnings.push(Warning::NotConverged {
                    iterations: self.reports().len() - self.iterations_at_change,
                    residual: p.residual,
                });
                break Stop::IterationLimit;
            }
            if let Some(budget) = until.budget {
                if p.iterations > 0 && start.elapsed() + last_iteration > budget {
                    // No room for another sweep: the seen surfaces get the latest values.
                    if !self.view.per_side.is_empty() {
                        let seen: Vec<bool> =
                            self.view.per_side.iter().map(|&w| w >= 0.5).collect();
                        let tail = self.order.tail.clone().unwrap_or_default();
                        p.local_sides = self.gather_and_push_pull_local(&seen, &tail, None).0;
                    }
                    break Stop::Budget;
                }
            }
            let t = Instant::now();
            let r = self.iterate();
            last_iteration = t.elapsed();
            p.iterations += 1;
            p.residual = r.residual;
            p.pending = r.pending;
            if on_iteration(self, &r).is_break() {
                break Stop::Caller;
            }
        };
        p.converged = self.settled;
        p.elapsed = start.elapsed();
        p
    }

    /// Runs to convergence within the settings' iteration limit ([`Solver::run`] with
    /// [`Until::converged`]) and returns the reports of the iterations it did.
    pub fn solve(&mut self) -> Vec<IterationReport> {
        let first = self.reports().len();
        self.run(&Until::converged(), |_, _| ControlFlow::Continue(()));
        self.reports()[first..].to_vec()
    }

    /// True when the last iteration met the stopping rule
    /// ([`IterationReport::meets_stopping_rule`]) and no change came since.
    pub fn is_settled(&self) -> bool {
        self.settled
    }

    /// True when the last [`Solver::solve`] met its stopping rule.
    pub fn converged(&self) -> bool {
        !self
            .warnings
            .iter()
            .any(|w| matches!(w, Warning::NotConverged { .. }))
    }
}
