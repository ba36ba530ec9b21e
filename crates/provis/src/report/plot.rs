//! The report's plots: a false-colour scale, round isoline levels and the isolines of a
//! grid of values (marching squares).
//!
//! Marching squares (Lorensen and Cline's marching cubes in two dimensions): each square
//! of four neighbouring grid values is classified by which corners lie above the level;
//! the isoline crosses an edge whose ends differ, at the point found by linear
//! interpolation `t = (level − v₀) / (v₁ − v₀)`. The two saddle cases (opposite corners
//! above) are resolved by the square's mean, as the asymptotic decider's simplest form.

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use super::SurfaceResult;

/// About how many isolines a surface's plan draws ([`levels`]).
pub const ISOLINE_LEVELS: usize = 4;

/// A colour, 8-bit sRGB.
pub type Rgb8 = [u8; 3];

/// The false-colour scale from low to high: a perceptually ordered ramp (dark blue, blue,
/// cyan, green, yellow, orange, red) as lighting reports draw it, evenly spaced stops.
const STOPS: [Rgb8; 7] = [
    [38, 24, 120],
    [33, 102, 212],
    [40, 180, 205],
    [90, 200, 90],
    [235, 220, 60],
    [245, 140, 40],
    [200, 30, 30],
];

/// The colour of `t` in [0, 1] on the scale (clamped), linear between its stops.
pub fn false_colour(t: f64) -> Rgb8 {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (STOPS.len() - 1) as f64;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    [0, 1, 2].map(|c| (f64::from(a[c]) + f * (f64::from(b[c]) - f64::from(a[c]))).round() as u8)
}

/// `#rrggbb` of a colour.
pub fn hex(c: Rgb8) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// A round step for about `n` intervals over `span` (1, 2 or 5 times a power of ten).
pub fn nice_step(span: f64, n: usize) -> f64 {
    if !(span.is_finite() && span > 0.0) {
        return 1.0;
    }
    let raw = span / n.max(1) as f64;
    let p = 10f64.powf(raw.log10().floor());
    let m = raw / p;
    let k = if m <= 1.0 {
        1.0
    } else if m <= 2.0 {
        2.0
    } else if m <= 5.0 {
        5.0
    } else {
        10.0
    };
    k * p
}

/// The isoline levels strictly between `min` and `max`: multiples of a round step, about
/// `n` of them.
pub fn levels(min: f64, max: f64, n: usize) -> Vec<f64> {
    if !(min.is_finite() && max.is_finite() && max > min) {
        return Vec::new();
    }
    let step = nice_step(max - min, n + 1);
    let mut out = Vec::new();
    let mut l = (min / step).floor() * step + step;
    while l < max && out.len() < 4 * n + 4 {
        if l > min {
            out.push(l);
        }
        l += step;
    }
    out
}

/// A segment of an isoline in grid coordinates (column, row; a value's own cell centre
/// is at its indices).
pub type Segment = [(f64, f64); 2];

/// The segments of the isoline at `level` through the values `at(i, j)` of a grid of
/// `cols × rows` (`None` where there is no value: squares touching one are left out).
pub fn isoline(
    cols: usize,
    rows: usize,
    at: impl Fn(usize, usize) -> Option<f64>,
    level: f64,
) -> Vec<Segment> {
    let mut out = Vec::new();
    for j in 0..rows.saturating_sub(1) {
        for i in 0..cols.saturating_sub(1) {
            let (Some(v00), Some(v10), Some(v11), Some(v01)) =
                (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1))
            else {
                continue;
            };
            // Corners counter-clockwise from (i, j), with their values.
            let c = [
                ((i as f64, j as f64), v00),
                ((i as f64 + 1.0, j as f64), v10),
                ((i as f64 + 1.0, j as f64 + 1.0), v11),
                ((i as f64, j as f64 + 1.0), v01),
            ];
            // The crossing on edge k (from corner k to k + 1), if the level separates them.
            let cross = |k: usize| {
                let ((p0, a), (p1, b)) = (c[k], c[(k + 1) % 4]);
                if (a >= level) == (b >= level) {
                    return None;
                }
                let t = (level - a) / (b - a);
                Some((p0.0 + t * (p1.0 - p0.0), p0.1 + t * (p1.1 - p0.1)))
            };
            let crossings: Vec<(usize, (f64, f64))> =
                (0..4).filter_map(|k| cross(k).map(|p| (k, p))).collect();
            match crossings.len() {
                2 => out.push([crossings[0].1, crossings[1].1]),
                4 => {
                    // Saddle: join the edges around the corners on the mean's other side.
                    let mean = (v00 + v10 + v11 + v01) / 4.0;
                    let p: Vec<(f64, f64)> = crossings.iter().map(|&(_, p)| p).collect();
                    if (v00 >= level) == (mean >= level) {
                        // Corner 0's side joins across: cut off corners 1 and 3.
                        out.push([p[0], p[1]]);
                        out.push([p[2], p[3]]);
                    } else {
                        // Cut off corners 0 and 2.
                        out.push([p[3], p[0]]);
                        out.push([p[1], p[2]]);
                    }
                }
                _ => {}
            }
        }
    }
    out
}

/// The top of a surface's false-colour scale for values up to `max`: the next multiple of
/// a round step ([`nice_step`] for 5 intervals) at or above it, at least one step (the
/// scale runs from 0).
pub fn scale_max(max: f64) -> f64 {
    let top = nice_step(max.max(1e-9), 5);
    (max / top).ceil().max(1.0) * top
}

/// An isoline of a surface in the world: its level and its segments.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Isoline {
    /// The level, lx.
    pub lux: f64,
    /// The segments, each `[x0, y0, z0, x1, y1, z1]` in world metres at the points' height.
    pub segments: Vec<[f32; 6]>,
}

/// The isolines of a measured surface at its round [`levels`] between E_min and E_max,
/// through the cells' centres (where its points are), in world coordinates.
pub fn surface_isolines(s: &SurfaceResult) -> Vec<Isoline> {
    let g = &s.grid;
    let values: HashMap<(u32, u32), f64> = s.points.iter().map(|p| ((p.i, p.j), p.lux)).collect();
    let [o, u, v] = [g.origin, g.u, g.v];
    let [sa, sb] = g.spacing_m;
    // Grid coordinates (column, row; a cell's centre at its indices) → world.
    let world = |(i, j): (f64, f64)| {
        let (a, b) = ((i + 0.5) * sa, (j + 0.5) * sb);
        [0, 1, 2].map(|c| (f64::from(o[c]) + f64::from(u[c]) * a + f64::from(v[c]) * b) as f32)
    };
    levels(s.emin_lux, s.emax_lux, ISOLINE_LEVELS)
        .into_iter()
        .filter_map(|level| {
            let segments: Vec<[f32; 6]> = isoline(
                g.counts[0],
                g.counts[1],
                |i, j| values.get(&(i as u32, j as u32)).copied(),
                level,
            )
            .into_iter()
            .map(|[p, q]| {
                let (p, q) = (world(p), world(q));
                [p[0], p[1], p[2], q[0], q[1], q[2]]
            })
            .collect();
            (!segments.is_empty()).then_some(Isoline {
                lux: level,
                segments,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scale_runs_from_its_first_stop_to_its_last() {
        assert_eq!(false_colour(0.0), STOPS[0]);
        assert_eq!(false_colour(1.0), STOPS[6]);
        assert_eq!(false_colour(-3.0), STOPS[0]);
        assert_eq!(false_colour(f64::NAN), STOPS[0]);
        assert_eq!(false_colour(0.5), STOPS[3]);
        assert_eq!(hex([255, 0, 16]), "#ff0010");
    }

    #[test]
    fn levels_are_round_and_inside() {
        assert_eq!(nice_step(430.0, 5), 100.0);
        assert_eq!(nice_step(0.9, 5), 0.2);
        assert_eq!(levels(120.0, 560.0, 4), vec![200.0, 300.0, 400.0, 500.0]);
        assert!(levels(5.0, 5.0, 4).is_empty());
        for l in levels(0.013, 0.4, 5) {
            assert!(l > 0.013 && l < 0.4);
        }
    }

    #[test]
    fn the_isoline_of_a_ramp_is_a_straight_line_where_it_should_be() {
        // v = 100 i: the 250 level crosses at i = 2.5 on every row.
        let segs = isoline(5, 4, |i, _| Some(100.0 * i as f64), 250.0);
        assert_eq!(segs.len(), 3);
        for s in &segs {
            for p in s {
                assert!((p.0 - 2.5).abs() < 1e-12, "{p:?}");
            }
            assert!((s[0].1 - s[1].1).abs() == 1.0);
        }
        // A missing value drops the squares that touch it.
        let holed = isoline(
            5,
            4,
            |i, j| ((i, j) != (2, 1)).then_some(100.0 * i as f64),
            250.0,
        );
        assert_eq!(holed.len(), 1);
    }

    #[test]
    fn a_cone_gives_a_closed_ring_at_the_right_radius() {
        // v = 10 − r about the centre of an 11 × 11 grid: level 6.95 is the circle r = 3.05
        // (a level no grid value equals: at a value on the level the line passes through
        // the grid point, from each square around it).
        let at = |i: usize, j: usize| {
            let (x, y) = (i as f64 - 5.0, j as f64 - 5.0);
            Some(10.0 - (x * x + y * y).sqrt())
        };
        let segs = isoline(11, 11, at, 6.95);
        assert!(segs.len() >= 12);
        for s in &segs {
            for p in s {
                let r = ((p.0 - 5.0).powi(2) + (p.1 - 5.0).powi(2)).sqrt();
                // Linear interpolation along an edge is within a small chord error.
                assert!((r - 3.05).abs() < 0.1, "{p:?} at r = {r}");
            }
        }
        // Closed: every end point is shared by exactly two segments.
        let ends: Vec<(i64, i64)> = segs
            .iter()
            .flat_map(|s| {
                s.iter()
                    .map(|p| ((p.0 * 1e6).round() as i64, (p.1 * 1e6).round() as i64))
            })
            .collect();
        for e in &ends {
            assert_eq!(ends.iter().filter(|f| *f == e).count(), 2, "{e:?}");
        }
    }

    #[test]
    fn the_scale_tops_at_a_round_value_above_the_maximum() {
        assert_eq!(scale_max(430.0), 500.0);
        assert_eq!(scale_max(500.0), 500.0);
        assert_eq!(scale_max(612.0), 800.0); // Steps of 200.
        assert!(scale_max(0.0) > 0.0);
    }

    #[test]
    fn a_surface_s_isolines_are_in_the_world_through_its_cell_centres() {
        use crate::report::{GridInfo, Point, Required, SurfaceResult};
        use expert::surfaces::Kind;
        // A 4 × 2 grid of 0.5 m cells from (1, 0.8, 2) along +x then +z, lux = 100 i.
        let points: Vec<Point> = (0..2u32)
            .flat_map(|j| {
                (0..4u32).map(move |i| Point {
                    x: 1.25 + 0.5 * i as f32,
                    y: 0.8,
                    z: 2.25 + 0.5 * j as f32,
                    i,
                    j,
                    lux: 100.0 * f64::from(i),
                })
            })
            .collect();
        let s = SurfaceResult {
            name: "Desk".into(),
            object: "Desk".into(),
            kind: Kind::Task,
            quantity: String::new(),
            em_lux: 150.0,
            emin_lux: 0.0,
            emax_lux: 300.0,
            u0: 0.0,
            mean_new_lux: 150.0,
            required: Required {
                em_lux: 500.0,
                u0: 0.6,
            },
            em_pass: false,
            u0_pass: false,
            grid: GridInfo {
                counts: [4, 2],
                origin: [1.0, 0.8, 2.0],
                u: [1.0, 0.0, 0.0],
                v: [0.0, 0.0, 1.0],
                size_m: [2.0, 1.0],
                spacing_m: [0.5, 0.5],
                height_m: 0.8,
                hole: None,
            },
            points,
            working_plane: true,
            area_m2: 2.0,
        };
        let lines = surface_isolines(&s);
        assert_eq!(
            lines.iter().map(|l| l.lux).collect::<Vec<_>>(),
            levels(0.0, 300.0, ISOLINE_LEVELS)
        );
        for l in &lines {
            assert_eq!(l.segments.len(), 1, "one square row");
            let seg = l.segments[0];
            // Level L crosses at column L / 100, so x = 1.25 + 0.5 L / 100; from row 0's
            // centre to row 1's.
            let x = 1.25 + 0.5 * l.lux as f32 / 100.0;
            assert!(
                (seg[0] - x).abs() < 1e-5 && (seg[3] - x).abs() < 1e-5,
                "{seg:?}"
            );
            assert_eq!((seg[1], seg[4]), (0.8, 0.8));
            let mut z = [seg[2], seg[5]];
            z.sort_by(f32::total_cmp);
            assert_eq!(z, [2.25, 2.75]);
        }
    }

    #[test]
    fn saddles_give_two_segments() {
        // Corners 0 and 2 high, 1 and 3 low.
        let v = [[1.0, 0.0], [0.0, 1.0]];
        let segs = isoline(2, 2, |i, j| Some(v[j][i]), 0.5);
        assert_eq!(segs.len(), 2);
    }
}
