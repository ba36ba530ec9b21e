//! Every call `provis replay` makes into the engine for one incremental step, and the
//! comparison of two solutions.

use radiosity::{Input, Solver};
use serde::Serialize;

/// How [`incremental_update`] brings a solution to a new input (reported by `provis
/// replay`, so figures say what they measured).
pub const ENGINE: &str = "incremental (Solver::update)";

pub use radiosity::UpdateReport;

/// An update and how it was done.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Update {
    /// What the engine reported.
    #[serde(flatten)]
    pub report: UpdateReport,
    /// The engine refused the change as an update (objects added or removed without
    /// clustering): a new solver was built, warm-started from the old one where it
    /// could be. (Otherwise additions and removals are updates: `sides_added`,
    /// `sides_removed`.)
    pub structural: bool,
}

/// Brings `solver` to `input`: ALL the engine calls of an incremental step are here.
///
/// [`Solver::update`] keeps the hierarchy and every link still valid and ends with the
/// local gather of the changed sides — objects added and removed included; only when the
/// engine refuses the change ([`radiosity::Error::Structural`]: objects added or removed
/// without clustering) a new solver of `input` with the same settings is built instead,
/// its initial guess the old solution where the polygons match ([`Solver::warm_start`]).
pub fn incremental_update(solver: &mut Solver, input: &Input) -> Result<Update, radiosity::Error> {
    match solver.update(input) {
        Ok(report) => Ok(Update {
            report,
            structural: false,
        }),
        Err(radiosity::Error::Structural { .. }) => {
            let mut fresh = Solver::new(input, *solver.settings())?;
            fresh.warm_start(solver);
            *solver = fresh;
            Ok(Update {
                report: UpdateReport::default(),
                structural: true,
            })
        }
        Err(e) => Err(e),
    }
}

/// Radiosity samples per side of a polygon: a 4 × 4 grid of sub-cells (quads) or the 16
/// sub-triangles of two midpoint subdivisions (triangles), sampled at their centres.
pub const SAMPLES_PER_SIDE: usize = 16;

/// `(s, t)` of the samples of a quad and of a triangle (see
/// [`radiosity::geometry::Polygon::point`]); each stands for 1/16 of the area (exactly
/// for parallelograms and triangles, the parametrisation being affine).
fn sample_points(triangle: bool) -> [(f32, f32); SAMPLES_PER_SIDE] {
    let mut out = [(0.0, 0.0); SAMPLES_PER_SIDE];
    let n = 4;
    let mut k = 0;
    for i in 0..n {
        for j in 0..n {
            let (fi, fj) = (i as f32, j as f32);
            if !triangle {
                out[k] = ((fi + 0.5) / 4.0, (fj + 0.5) / 4.0);
                k += 1;
            } else if i + j < n {
                // The upward cell (i, j), and the downward one beside it.
                out[k] = ((fi + 1.0 / 3.0) / 4.0, (fj + 1.0 / 3.0) / 4.0);
                k += 1;
                if i + j + 1 < n {
                    out[k] = ((fi + 2.0 / 3.0) / 4.0, (fj + 2.0 / 3.0) / 4.0);
                    k += 1;
                }
            }
        }
    }
    out
}

/// Rec. 709 luminance weights (DESIGN §4).
const LUMINANCE: [f64; 3] = [0.2126, 0.7152, 0.0722];

/// Luminance-weighted radiosity samples of every side of every input polygon, with
/// their area weights, in a fixed order (so two solutions of one input compare sample by
/// sample).
#[derive(Clone, Debug, Default)]
pub struct Samples {
    /// Per sample, the radiosity per channel, lm/m².
    pub b: Vec<[f32; 3]>,
    /// Per sample, the area it stands for, m².
    pub area: Vec<f32>,
}

impl Samples {
    /// Samples `solver`'s solution of `input` (reusing the buffers).
    pub fn take(&mut self, solver: &Solver, input: &Input) {
        self.b.clear();
        self.area.clear();
        let (quad, tri) = (sample_points(false), sample_points(true));
        for (i, p) in input.patches.iter().enumerate() {
            let (_, area) = radiosity::geometry::newell(&p.vertices[..(p.len as usize).min(4)]);
            let points = if p.len == 3 { &tri } else { &quad };
            for back in [false, true] {
                if solver.side(i, back).is_none() {
                    continue;
                }
                for &(s, t) in points {
                    let b = solver.radiosity_at(i, back, s, t).unwrap_or([0.0; 3]);
                    self.b.push(b);
                    self.area.push(area / SAMPLES_PER_SIDE as f32);
                }
            }
        }
    }

    /// The area-weighted relative L1 difference from `reference`,
    /// `Σ A_k Σ_c w_c |B_kc − B'_kc| / Σ A_k Σ_c w_c B'_kc` over the samples k and the
    /// channels c with the luminance weights w (so a grey difference counts as its
    /// luminance); `None` when the two do not sample the same sides or the reference is
    /// black.
    pub fn relative_l1(&self, reference: &Samples) -> Option<f64> {
        if self.b.len() != reference.b.len() {
            return None;
        }
        let (mut num, mut den) = (0.0f64, 0.0f64);
        for ((b, r), a) in self.b.iter().zip(&reference.b).zip(&reference.area) {
            for c in 0..3 {
                let w = LUMINANCE[c] * *a as f64;
                num += w * (b[c] as f64 - r[c] as f64).abs();
                den += w * r[c] as f64;
            }
        }
        (den > 0.0).then_some(num / den)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_points_cover_the_polygon_evenly() {
        for triangle in [false, true] {
            let pts = sample_points(triangle);
            // All distinct and inside; their mean is the centroid.
            let (mut ms, mut mt) = (0.0, 0.0);
            for (k, &(s, t)) in pts.iter().enumerate() {
                assert!(s > 0.0 && t > 0.0 && s < 1.0 && t < 1.0, "{s} {t}");
                if triangle {
                    assert!(s + t < 1.0, "{s} {t}");
                }
                assert!(pts[..k].iter().all(|&q| q != (s, t)));
                ms += s / 16.0;
                mt += t / 16.0;
            }
            let c = if triangle { 1.0 / 3.0 } else { 0.5 };
            assert!((ms - c).abs() < 1e-6 && (mt - c).abs() < 1e-6, "{ms} {mt}");
        }
    }

    #[test]
    fn relative_l1_of_samples() {
        let r = Samples {
            b: vec![[10.0; 3], [20.0; 3]],
            area: vec![1.0, 3.0],
        };
        let s = Samples {
            b: vec![[11.0; 3], [20.0; 3]],
            area: vec![1.0, 3.0],
        };
        // |1| · 1 m² over (10 · 1 + 20 · 3), grey so the weights sum to 1.
        let e = s.relative_l1(&r).unwrap();
        assert!((e - 1.0 / 70.0).abs() < 1e-6, "{e}");
        assert_eq!(r.relative_l1(&r), Some(0.0));
        assert_eq!(Samples::default().relative_l1(&r), None);
    }
}
