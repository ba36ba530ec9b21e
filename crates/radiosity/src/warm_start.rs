//! A warm start: a new solver takes the radiosity of an earlier one as its initial guess.

use crate::input::Side;
use crate::solver::Solver;

/// For every side of `new`, a side of `old` with the same polygon — the same vertices,
/// bit for bit, in the same order (so the same face of a two-sided polygon) — each used
/// once ([`Solver::warm_start`] after objects were added or removed).
fn same_polygons(old: &[Side], new: &[Side]) -> Vec<Option<usize>> {
    let key = |s: &Side| -> Vec<u32> {
        s.polygon
            .verts()
            .iter()
            .flat_map(|v| v.to_array())
            .map(f32::to_bits)
            .collect()
    };
    let mut by_polygon: std::collections::HashMap<Vec<u32>, Vec<usize>> =
        std::collections::HashMap::with_capacity(old.len());
    // Reversed, so that popping takes the first of equal polygons.
    for (k, s) in old.iter().enumerate().rev() {
        by_polygon.entry(key(s)).or_default().push(k);
    }
    new.iter()
        .map(|s| by_polygon.get_mut(&key(s)).and_then(Vec::pop))
        .collect()
}

impl Solver {
    /// Warm start: takes the side radiosities of `previous`, an earlier
    /// solution of the scene, as the initial guess, so that the first gather already
    /// carries the indirect light instead of starting from the emitters alone. When both
    /// have the same sides from the same input polygons (e.g. before an object moved),
    /// side by side; otherwise (objects added or removed) every side takes the radiosity
    /// of a side of `previous` with the same vertices in the same order, if there is
    /// one — the sides of the objects that stayed where they were. Returns how many
    /// sides took a radiosity (0: nothing changed; also after the first iteration). Call
    /// it before the first iteration.
    pub fn warm_start(&mut self, previous: &Solver) -> usize {
        if self.iterations > 0 {
            return 0;
        }
        let same = previous.sides.len() == self.sides.len()
            && previous
                .sides
                .iter()
                .zip(&self.sides)
                .all(|(a, b)| a.input == b.input);
        let from: Vec<Option<usize>> = if same {
            (0..self.sides.len()).map(Some).collect()
        } else {
            // The previous solver's live sides only (not its tombstones).
            let live: Vec<usize> = (0..previous.sides.len())
                .filter(|&k| !previous.is_removed(k))
                .collect();
            let sides: Vec<Side> = live.iter().map(|&k| previous.sides[k].clone()).collect();
            same_polygons(&sides, &self.sides)
                .into_iter()
                .map(|k| k.map(|k| live[k]))
                .collect()
        };
        let mut taken = 0;
        // Roots come first in both arenas, one per side in side order.
        for (side, old_side) in from.iter().enumerate() {
            let Some(old_side) = *old_side else { continue };
            let (a, b) = (
                previous.side_info[old_side].root.0 as usize,
                self.side_info[side].root.0 as usize,
            );
            let old = previous.elements.elements[a];
            let e = &mut self.elements.elements[b];
            e.b = old.b;
            if self.settings.basis == previous.settings.basis {
                e.b_lin = old.b_lin;
            }
            taken += 1;
        }
        taken
    }
}
