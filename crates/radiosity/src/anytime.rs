//! View importance: what the users see is lit first ([`Solver::set_view_importance`];
//! how the solve loop uses it: [`Solver::run`]).

use crate::solver::Solver;

impl Solver {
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
            self.view.per_side.clear();
            self.view.sweep_order.clear();
            return;
        }
        let mut order: Vec<u32> = (0..imp.len() as u32).collect();
        // Stable: equal importance keeps side order (deterministic).
        order.sort_by(|a, b| imp[*b as usize].total_cmp(&imp[*a as usize]));
        self.view.per_side = imp;
        self.view.sweep_order = order;
    }

    /// The view importance per side (empty: none set).
    pub fn view_importance(&self) -> &[f32] {
        &self.view.per_side
    }
}
