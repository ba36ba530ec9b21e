//! Anytime solving (issue #4, the paper's fig. 10): [`Solver::run_for`] works towards
//! the converged solution for at most a time budget and returns the best solution so
//! far with an error estimate, so that an interactive caller can publish it, handle new
//! changes first ([`Solver::update`]) and call again.
//!
//! **View importance** ([`Solver::set_view_importance`]): the surfaces the users see
//! come first. The Gauss–Seidel sweep visits sides by decreasing importance (seen
//! surfaces gather the freshest radiosity of the sweep), and when a full iteration no
//! longer fits in a [`Solver::run_for`] budget, a local pass over the seen sides alone
//! (gather and push–pull, the local pass of [`Solver::update`]) brings them the indirect
//! light computed so far. Importance orders work; it never changes the converged
//! solution.

use std::time::{Duration, Instant};

use serde::Serialize;

use crate::solver::Solver;

/// Where the solution stands after [`Solver::run_for`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Progress {
    /// Iterations done by this call.
    pub iterations: usize,
    /// The stopping rule of [`Solver::solve`] holds: nothing is left to do until the
    /// next change.
    pub converged: bool,
    /// Relative L1 change of radiosity in the last iteration, the error estimate.
    pub residual: f32,
    /// Links the oracle wants split but the refinement budget deferred.
    pub pending: usize,
    /// Time spent by this call.
    pub elapsed: Duration,
    /// Sides of the local pass over the seen surfaces when a full iteration did not fit
    /// (0: none).
    pub local_sides: usize,
}

impl Solver {
    /// Iterates until converged or until the next iteration would not fit in `budget`
    /// (predicted from the previous one's duration). One iteration runs whenever the
    /// solution is not converged, even if it alone exceeds the budget (an iteration
    /// cannot be interrupted), so repeated calls always progress. A converged solver
    /// returns at once; [`Solver::update`] wakes it up.
    pub fn run_for(&mut self, budget: Duration) -> Progress {
        let start = Instant::now();
        let mut p = Progress {
            converged: self.settled,
            residual: self.reports().last().map_or(f32::INFINITY, |r| r.residual),
            ..Progress::default()
        };
        while !self.settled {
            let elapsed = start.elapsed();
            if p.iterations > 0 && elapsed + self.last_iteration_time > budget {
                // No room for another sweep: the seen surfaces get the latest values.
                if !self.importance.is_empty() {
                    let seen: Vec<bool> = self.importance.iter().map(|&w| w >= 0.5).collect();
                    let tail = self.tail.clone().unwrap_or_default();
                    p.local_sides = self.gather_and_push_pull_local(&seen, &tail, None).0;
                }
                break;
            }
            if self.reports().len() >= self.settings.max_iterations + self.iterations_at_change {
                break;
            }
            let t = Instant::now();
            let r = self.iterate();
            self.last_iteration_time = t.elapsed();
            p.iterations += 1;
            p.residual = r.residual;
            p.pending = r.pending;
        }
        p.converged = self.settled;
        p.elapsed = start.elapsed();
        p
    }

    /// Sets the view importance of every input patch (index as in [`crate::Input`]),
    /// in [0, 1]: 1 for what a user's camera sees, 0 for what nobody sees (module docs).
    /// An empty slice (or all equal values) clears it. Values beyond the patch count are
    /// ignored, missing ones are 0; NaN counts as 0.
    pub fn set_view_importance(&mut self, per_patch: &[f32]) {
        let w = |p: u32| {
            per_patch
                .get(p as usize)
                .copied()
                .filter(|x| x.is_finite())
                .unwrap_or(0.0)
                .clamp(0.0, 1.0)
        };
        let imp: Vec<f32> = self.sides.iter().map(|s| w(s.input)).collect();
        let uniform = imp.windows(2).all(|x| x[0] == x[1]);
        if per_patch.is_empty() || uniform {
            self.importance.clear();
            self.sweep_order.clear();
            return;
        }
        let mut order: Vec<u32> = (0..imp.len() as u32).collect();
        // Stable: equal importance keeps side order (deterministic).
        order.sort_by(|a, b| imp[*b as usize].total_cmp(&imp[*a as usize]));
        self.importance = imp;
        self.sweep_order = order;
    }

    /// The view importance per side (empty: none set).
    pub fn view_importance(&self) -> &[f32] {
        &self.importance
    }

    /// True when the last iteration met the stopping rule of [`Solver::solve`] and no
    /// change came since.
    pub fn is_settled(&self) -> bool {
        self.settled
    }
}
