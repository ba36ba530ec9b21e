//! One iteration of the solver: refine → gather → push–pull (Figure 9 of the paper;
//! [HSA91]), with the housekeeping updates leave for it.

use crate::report::IterationReport;
use crate::solver::Solver;
use crate::sort::DEAD_LINKS_SHARE;

impl Solver {
    /// One iteration: lazy refinement with the current radiosity, gather, push–pull.
    pub fn iterate(&mut self) -> IterationReport {
        self.iterations += 1;
        // Folding and refinement change links: consistent again after the gather.
        self.gather.h_gathered = false;
        let mut report = IterationReport {
            iteration: self.iterations,
            ..Default::default()
        };
        if self.phi > 0.0 {
            // Folding, compaction and refinement need no order: one sort after them.
            let mut lap = {
                let mut last = std::time::Instant::now();
                move || {
                    let now = std::time::Instant::now();
                    let ms = (now - last).as_secs_f32() * 1e3;
                    last = now;
                    ms
                }
            };
            let mut unsorted = std::mem::take(&mut self.order.unsorted);
            report.reevaluated = self.reevaluate_deferred();
            self.changes.ends.clear();
            // Killed links (an update's removals, refinement's splits) are dropped after an
            // update — by the fold's pass over the links when it folds anything, else
            // here — or once they are more than 1/64 of the links; until then they stay
            // in place, inert (either way the receivers' ranges move when they go).
            // Objects removed by updates leave tombstones (`crate::structural`), dropped
            // once they are a share of the sides — with the killed links first.
            let tombstones = self.tombstones_due();
            let reinsert = std::mem::take(&mut self.changes.reinsert_pending);
            let drop = self.order.dead > 0
                && (tombstones
                    || !reinsert.is_empty()
                    || self.changes.fold_pending
                    || self.order.dead * DEAD_LINKS_SHARE > self.links.len());
            unsorted |= drop;
            let compact = std::mem::take(&mut self.changes.fold_pending);
            if compact {
                let stale: Vec<bool> = self.links.iter().map(|l| l.stale).collect();
                let (folded, _) = self.fold(&stale, &[]);
                unsorted |= folded > 0;
                self.rows.age.links_changed += folded;
                report.folded = folded;
            }
            if drop {
                self.drop_dead_links();
            }
            // Moved objects that left their clusters (`crate::reinsert`), then the
            // tombstones of removed ones (`crate::structural`).
            if !reinsert.is_empty() {
                report.reinserted = self.reinsert(&reinsert);
                unsorted = true;
            }
            if tombstones {
                self.drop_tombstones();
                unsorted = true;
            }
            report.timings.fold = lap();
            let created_from;
            (report.refined, report.pending, created_from) = self.refine();
            report.timings.refine = lap();
            if compact {
                // After refinement, which links again the subdivision of a moved object's
                // elements (the update removed their links): compacted before, it would
                // be dropped and split again.
                let removed = self.compact();
                unsorted |= removed > 0;
                report.timings.fold += lap();
            }
            if unsorted {
                // Folding, compaction or an update moved links.
                self.sort_links_after(None);
            } else if report.refined > 0 {
                // Sorted before refinement: the new links are sorted apart.
                self.sort_refined(created_from);
            }
            report.timings.sort = lap();
            report.clamped = self.update_row_scale(report.refined);
            report.timings.rows = lap();
            report.energy = self.gather_and_push_pull(&mut report.residual);
            report.timings.gather = lap();
            report.gathered = self.gather.cache.fresh_links;
        }
        self.changes.ends.clear();
        report.links = self.links.len() - self.order.dead;
        report.elements = self.elements.len();
        report.rays = self.rays;
        self.settled = self.phi <= 0.0 || report.meets_stopping_rule(self.settings.tolerance);
        if self.settled && self.iterations_at_change > 0 {
            // A solver that is updated, converged: the next update's scans read the
            // packed ends (an update that comes before convergence packs them itself).
            self.refresh_ends();
        }
        self.reports.push(report);
        report
    }
}
