use glam::Vec3;

/// Coefficients of `atan(t)/t ≈ Σ cₖ (t²)ᵏ` on `t ∈ [0, 1]`: a minimax fit (Lawson's
/// iteratively reweighted least squares over 4,000 Chebyshev nodes, degree 9 in `t²`);
/// its error is at most 2.2e-9, so `atan t` is within a relative 3e-9 of the truth —
/// below the `f32` round-off of the vectors the angles come from.
const ATAN: [f64; 10] = [
    0.999_999_997_881_803_3,
    -0.333_332_877_080_075_86,
    0.199_983_748_019_609_6,
    -0.142_630_528_526_373_78,
    0.109_478_032_299_727_11,
    -0.083_940_258_218_835_4,
    0.057_836_166_404_264_6,
    -0.031_085_961_504_077_05,
    0.010_877_200_588_089_263,
    -0.001_787_358_587_280_480_5,
];

/// `atan2(y, x)` for `y ≥ 0` (an angle in `[0, π]`), by the polynomial [`ATAN`] after
/// reduction to `[0, 1]`: `atan(t)` with `t = min/max` of `y, |x|`, reflected about π/4
/// and π/2. A fifth of libm's cost; the contour integral calls it once per edge (libm's
/// `atan2` was 12–20 % of a solve's time).
#[inline]
pub(crate) fn angle_atan2(y: f64, x: f64) -> f64 {
    let ax = x.abs();
    let (lo, hi) = if y <= ax { (y, ax) } else { (ax, y) };
    if hi == 0.0 {
        return 0.0;
    }
    let t = lo / hi;
    // Estrin's scheme: a dependency chain of four multiply–adds instead of nine.
    let c = &ATAN;
    let u = t * t;
    let (u2, u4) = (u * u, u * u * (u * u));
    let p01 = c[0] + c[1] * u;
    let p23 = c[2] + c[3] * u;
    let p45 = c[4] + c[5] * u;
    let p67 = c[6] + c[7] * u;
    let p89 = c[8] + c[9] * u;
    let p = (p01 + u2 * p23) + u4 * ((p45 + u2 * p67) + u4 * p89);
    let mut a = t * p;
    if y > ax {
        a = std::f64::consts::FRAC_PI_2 - a;
    }
    if x < 0.0 {
        a = std::f64::consts::PI - a;
    }
    a
}

/// Form factor from a differential area at `x` with unit normal `n` to a planar polygon
/// `poly` (counter-clockwise seen from its front, unit normal `src_normal`), unoccluded:
///
/// `F = 1/(2π) Σᵢ γᵢ · n·(Rᵢ × Rᵢ₊₁)/|Rᵢ × Rᵢ₊₁|`, `Rᵢ = vᵢ − x`, `γᵢ` the angle between
/// `Rᵢ` and `Rᵢ₊₁` (Lambert's contour integral; Howell's catalogue, case B-4; [BW96 §7]).
///
/// The polygon is first clipped to the receiver's upper half-space `n·(y − x) ≥ 0`, so the
/// result is right for polygons that straddle the horizon. A polygon seen from its back
/// (one-sided source) gives 0. Always finite and in [0, 1], also when `x` touches the
/// polygon's edge or its plane.
pub fn form_factor_point_polygon(x: Vec3, n: Vec3, poly: &[Vec3], src_normal: Vec3) -> f32 {
    if poly.len() < 3 || src_normal.dot(x - poly[0]) <= 0.0 {
        return 0.0;
    }
    // Sutherland–Hodgman against the receiver's tangent plane: at most len + 1 vertices.
    let mut clipped = [Vec3::ZERO; 8];
    let mut m = 0usize;
    let k = poly.len();
    for i in 0..k {
        let a = poly[i] - x;
        let b = poly[(i + 1) % k] - x;
        let (da, db) = (n.dot(a), n.dot(b));
        if da >= 0.0 {
            clipped[m] = a;
            m += 1;
        }
        if (da >= 0.0) != (db >= 0.0) {
            let t = da / (da - db);
            clipped[m] = a + t * (b - a);
            m += 1;
        }
    }
    if m < 3 {
        return 0.0;
    }
    let mut sum = 0.0f64;
    for i in 0..m {
        let a = clipped[i];
        let b = clipped[(i + 1) % m];
        let c = a.cross(b);
        let s = c.length();
        if s <= 1e-30 {
            continue;
        }
        let gamma = angle_atan2(s as f64, a.dot(b) as f64);
        sum += gamma * (n.dot(c) / s) as f64;
    }
    // Counter-clockwise seen from the front, which faces x: the contour runs clockwise
    // about n, so the sum is negative.
    ((-sum / (2.0 * std::f64::consts::PI)) as f32).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::angle_atan2;

    /// The polynomial angle agrees with libm's `atan2` to a relative 4e-9 over the
    /// upper half-plane, near the axes and the diagonals too.
    #[test]
    fn angle_atan2_matches_libm() {
        let mut worst = 0.0f64;
        for i in 0..=2000 {
            let phi = std::f64::consts::PI * i as f64 / 2000.0;
            for r in [1e-6, 1.0, 3.7e4] {
                let (y, x) = (r * phi.sin().max(0.0), r * phi.cos());
                let (a, b) = (angle_atan2(y, x), y.atan2(x));
                worst = worst.max((a - b).abs() / b.abs().max(1e-300));
                assert!(
                    (a - b).abs() <= 4e-9 * b.abs() + 1e-15,
                    "{y} {x}: {a} vs {b}"
                );
            }
        }
        for (y, x) in [
            (0.0, 1.0),
            (0.0, -1.0),
            (1.0, 0.0),
            (1e-30, 1.0),
            (1.0, 1.0),
            (0.0, 0.0),
        ] {
            let (a, b) = (angle_atan2(y, x), f64::atan2(y, x));
            assert!(
                (a - b).abs() <= 4e-9 * b.abs() + 1e-15,
                "{y} {x}: {a} vs {b}"
            );
        }
        assert!(worst > 0.0, "the comparison ran");
    }
}
