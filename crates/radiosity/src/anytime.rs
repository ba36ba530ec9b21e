//! Anytime solving (issue #4, the paper's fig. 10): [`Solver::run_for`] works towards
//! the converged solution for at most a time budget and returns the best solution so
//! far with an error estimate, so that an interactive caller can publish it, handle new
//! changes first ([`Solver::update`]) and call again.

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

    /// True when the last iteration met the stopping rule of [`Solver::solve`] and no
    /// change came since.
    pub fn is_settled(&self) -> bool {
        self.settled
    }
}
