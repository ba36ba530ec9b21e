//! Galerkin bases on elements and their two-scale (push–pull) filters.
//!
//! Radiosity on an element is `B(s, t) = Σᵢ bᵢ φᵢ(s, t)` over its parameters
//! ([`crate::geometry::Polygon::point`]). The functions are orthonormal for the *mean*
//! inner product `⟨f, g⟩ = (1/A) ∫ f g dA`, so `b₀` is the element's mean radiosity (the
//! constant basis of [HSA91]) and `b₁, b₂` its linear variation [Zatz 1993; Gortler et
//! al. 1993, "Wavelet radiosity"; RenderPark's Galerkin bases, Bekaert 1999]:
//!
//! - quads (bilinear parameters; orthonormal when the Jacobian is uniform, i.e. for
//!   parallelograms, an approximation for other convex quads): `φ₀ = 1`,
//!   `φ₁ = √3 (2s − 1)`, `φ₂ = √3 (2t − 1)`;
//! - triangles (barycentric `(s, t) = (b₁, b₂)`, uniform measure): `φ₀ = 1`,
//!   `φ₁ = √18 (s − ⅓)`, `φ₂ = √24 (t − ⅓ + (s − ⅓)/2)` (Gram–Schmidt of `1, s, t`:
//!   `Var s = 1/18`, `Cov(s, t) = −1/36`).
//!
//! **Non-parallelogram quads.** On a general planar quad the area element of the
//! bilinear parameters is not uniform but linear, `dA = J(s, t) ds dt` with
//! `J = J₀ + α s + β t` (`a = v₁ − v₀`, `b = v₃ − v₀`, `d = v₀ − v₁ + v₂ − v₃`:
//! `J₀ = n·(a × b)`, `α = n·(a × d)`, `β = n·(d × b)`), so `φ₁, φ₂` above are not
//! orthogonal to `φ₀` in the mean inner product: `⟨φ₁⟩ = α / (2√3 A)`,
//! `⟨φ₂⟩ = β / (2√3 A)` with `A = J₀ + (α + β)/2`. Then `b₀` is not the element's mean
//! and `∫ B dA = A (b₀ + b₁⟨φ₁⟩ + b₂⟨φ₂⟩)`: the linear coefficients carry power that the
//! constant one (what the energy balance, the clusters and the oracle read) does not
//! know of, and a closed room created energy (a point light in a lat-long sphere: +0.45 %
//! of the reflected power on a fixed mesh, issue 25). The Galerkin coefficients are
//! projections only in the surface's own measure, Jacobian included [Zatz 1993, §3;
//! Bekaert & Willems 1996]. So the functions an element uses are
//! `φ̃ᵢ = φᵢ − ⟨φᵢ⟩` ([`element_basis`], the means from [`mean_offsets`]; zero on
//! triangles and parallelograms): `⟨φ̃ᵢ⟩ = 0` exactly, `b₀` is the mean again and
//! `∫ B dA = A b₀` whatever `b₁, b₂`. (`φ̃₁, φ̃₂` stay orthonormal only up to the quad's
//! taper, as before: that approximates the linear part, never the power.)
//!
//! **Two-scale filters.** A parent function restricted to child `c` is linear there, so
//! push is exact: `b_c = P_c b_p` with `P_c[k][i] = ⟨φᵢᵖ|_c, φₖᶜ⟩_c`. Pull is the
//! projection back, its adjoint: `b_p = Σ_c (A_c/A_p) P_cᵀ b_c`. Pull after push is the
//! identity (tested). The matrices are computed once with quadrature rules exact for the
//! products of two linear functions (2 × 2 Gauss–Legendre on quads, edge midpoints on
//! triangles).

use std::sync::OnceLock;

/// Number of basis functions of the linear basis.
pub const LINEAR: usize = 3;

const SQRT3: f32 = 1.732_050_8;
const SQRT18: f32 = 4.242_640_7;
const SQRT24: f32 = 4.898_979_5;

/// `[φ₀, φ₁, φ₂]` at parameters `(s, t)` of a triangle or quad.
pub fn linear_basis(triangle: bool, s: f32, t: f32) -> [f32; LINEAR] {
    if triangle {
        let third = 1.0 / 3.0;
        [
            1.0,
            SQRT18 * (s - third),
            SQRT24 * (t - third + 0.5 * (s - third)),
        ]
    } else {
        [1.0, SQRT3 * (2.0 * s - 1.0), SQRT3 * (2.0 * t - 1.0)]
    }
}

/// Area means `[⟨φ₁⟩, ⟨φ₂⟩]` over `poly` of the reference functions of
/// [`linear_basis`] (see the module's documentation): zero for triangles (barycentric
/// parameters are affine) and parallelograms; for a planar quad, exactly
/// `⟨φ₁⟩ = α / (2√3 A)`, `⟨φ₂⟩ = β / (2√3 A)` from its Jacobian `J₀ + α s + β t`.
pub fn mean_offsets(poly: &crate::geometry::Polygon) -> [f32; 2] {
    if poly.is_triangle() {
        return [0.0; 2];
    }
    let v = &poly.vertices;
    let d = v[0] - v[1] + v[2] - v[3];
    if d == glam::Vec3::ZERO {
        return [0.0; 2];
    }
    let (a, b, n) = (v[1] - v[0], v[3] - v[0], poly.normal);
    let j0 = n.dot(a.cross(b));
    let alpha = n.dot(a.cross(d));
    let beta = n.dot(d.cross(b));
    let area = j0 + 0.5 * (alpha + beta);
    if area == 0.0 || !area.is_finite() {
        return [0.0; 2];
    }
    let k = 1.0 / (2.0 * SQRT3 * area);
    [alpha * k, beta * k]
}

/// The functions of an element: `[1, φ₁ − m₁, φ₂ − m₂]` at `(s, t)`, `m` its
/// [`mean_offsets`] (mean zero over the element, so `b₀` is its mean).
#[inline]
pub fn element_basis(triangle: bool, m: [f32; 2], s: f32, t: f32) -> [f32; LINEAR] {
    let phi = linear_basis(triangle, s, t);
    [phi[0], phi[1] - m[0], phi[2] - m[1]]
}

/// Parameters in the parent of parameters `(s, t)` of child `k` of
/// [`crate::geometry::Polygon::split`] (the inverse of `Polygon::child_of`).
pub fn child_to_parent(triangle: bool, k: usize, s: f32, t: f32) -> (f32, f32) {
    if triangle {
        match k {
            0 => (0.5 * s, 0.5 * t),
            1 => (0.5 * (s + 1.0), 0.5 * t),
            2 => (0.5 * s, 0.5 * (t + 1.0)),
            _ => (0.5 * (1.0 - s), 0.5 * (1.0 - t)),
        }
    } else {
        match k {
            0 => (0.5 * s, 0.5 * t),
            1 => (0.5 * (s + 1.0), 0.5 * t),
            2 => (0.5 * (s + 1.0), 0.5 * (t + 1.0)),
            _ => (0.5 * s, 0.5 * (t + 1.0)),
        }
    }
}

/// Push matrices `P_c` of the four children (`[child][k][i]`).
pub type PushMatrices = [[[f32; LINEAR]; LINEAR]; 4];

fn compute_push(triangle: bool) -> PushMatrices {
    // Mean-value quadrature over the reference domain, exact for quadratics.
    let g = 0.5 / 3f64.sqrt();
    let quad_nodes = [
        (0.5 - g, 0.5 - g),
        (0.5 + g, 0.5 - g),
        (0.5 - g, 0.5 + g),
        (0.5 + g, 0.5 + g),
    ];
    let tri_nodes = [(0.5, 0.0), (0.0, 0.5), (0.5, 0.5)];
    let nodes: &[(f64, f64)] = if triangle { &tri_nodes } else { &quad_nodes };
    let w = 1.0 / nodes.len() as f64;
    let mut p = [[[0.0f32; LINEAR]; LINEAR]; 4];
    for (c, pc) in p.iter_mut().enumerate() {
        let mut m = [[0.0f64; LINEAR]; LINEAR];
        for &(s, t) in nodes {
            let child = linear_basis(triangle, s as f32, t as f32);
            let (ps, pt) = child_to_parent(triangle, c, s as f32, t as f32);
            let parent = linear_basis(triangle, ps, pt);
            for k in 0..LINEAR {
                for i in 0..LINEAR {
                    m[k][i] += w * parent[i] as f64 * child[k] as f64;
                }
            }
        }
        for k in 0..LINEAR {
            for i in 0..LINEAR {
                pc[k][i] = m[k][i] as f32;
            }
        }
    }
    p
}

/// The push matrices of quads (`triangle = false`) or triangles.
pub fn push_matrices(triangle: bool) -> &'static PushMatrices {
    static QUAD: OnceLock<PushMatrices> = OnceLock::new();
    static TRI: OnceLock<PushMatrices> = OnceLock::new();
    if triangle {
        TRI.get_or_init(|| compute_push(true))
    } else {
        QUAD.get_or_init(|| compute_push(false))
    }
}

/// `P b` per channel: coefficients `b[i][channel]` of a parent to those of a child.
pub fn push(p: &[[f32; LINEAR]; LINEAR], b: &[[f32; 3]; LINEAR]) -> [[f32; 3]; LINEAR] {
    let mut out = [[0.0f32; 3]; LINEAR];
    for k in 0..LINEAR {
        for i in 0..LINEAR {
            for c in 0..3 {
                out[k][c] += p[k][i] * b[i][c];
            }
        }
    }
    out
}

/// `acc += w Pᵀ b` per channel (one child's share of the pull).
pub fn pull_add(
    p: &[[f32; LINEAR]; LINEAR],
    b: &[[f32; 3]; LINEAR],
    w: f32,
    acc: &mut [[f32; 3]; LINEAR],
) {
    for k in 0..LINEAR {
        for i in 0..LINEAR {
            for c in 0..3 {
                acc[i][c] += w * p[k][i] * b[k][c];
            }
        }
    }
}

/// The coefficients on [`linear_basis`] of the function with coefficients `b` on an
/// element's [`element_basis`] (means `m`): `b₀ − m₁b₁ − m₂b₂, b₁, b₂` (`U b`).
#[inline]
fn to_reference(m: [f32; 2], b: &[[f32; 3]; LINEAR]) -> [[f32; 3]; LINEAR] {
    let mut r = *b;
    for c in 0..3 {
        r[0][c] -= m[0] * b[1][c] + m[1] * b[2][c];
    }
    r
}

/// The inverse of [`to_reference`] (`S r`): `r₀ + m₁r₁ + m₂r₂, r₁, r₂`.
#[inline]
fn from_reference(m: [f32; 2], r: &[[f32; 3]; LINEAR]) -> [[f32; 3]; LINEAR] {
    let mut b = *r;
    for c in 0..3 {
        b[0][c] += m[0] * r[1][c] + m[1] * r[2][c];
    }
    b
}

/// Push on elements' own functions ([`element_basis`]): the parent's function (means
/// `mp`) restricted to child `c` (means `mc`) is `S_c P_c U_p b` — exact, like [`push`],
/// and the child's mean is the parent function's mean over the child.
pub fn push_element(
    p: &[[f32; LINEAR]; LINEAR],
    mp: [f32; 2],
    mc: [f32; 2],
    b: &[[f32; 3]; LINEAR],
) -> [[f32; 3]; LINEAR] {
    from_reference(mc, &push(p, &to_reference(mp, b)))
}

/// One child's share of the pull on elements' own functions, the adjoint of
/// [`push_element`]: `acc += w P_cᵀ S_cᵀ b_c` (`mc` the child's means); after every
/// child, [`pull_finish`] applies `U_pᵀ`. The constant coefficient is exactly the
/// area-weighted mean `Σ (A_c/A_p) b₀_c` (`P_c`'s and `S_c`'s first columns are `e₀`).
pub fn pull_add_element(
    p: &[[f32; LINEAR]; LINEAR],
    mc: [f32; 2],
    b: &[[f32; 3]; LINEAR],
    w: f32,
    acc: &mut [[f32; 3]; LINEAR],
) {
    let mut y = *b;
    for c in 0..3 {
        y[1][c] += mc[0] * b[0][c];
        y[2][c] += mc[1] * b[0][c];
    }
    pull_add(p, &y, w, acc);
}

/// The end of the pull on elements' own functions: `U_pᵀ acc` (`mp` the parent's means).
pub fn pull_finish(mp: [f32; 2], acc: &[[f32; 3]; LINEAR]) -> [[f32; 3]; LINEAR] {
    let mut b = *acc;
    for c in 0..3 {
        b[1][c] -= mp[0] * acc[0][c];
        b[2][c] -= mp[1] * acc[0][c];
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Mean-value quadrature exact for degree 2 over the reference domain.
    fn inner(triangle: bool, f: impl Fn(f32, f32) -> f32) -> f32 {
        if triangle {
            [(0.5, 0.0), (0.0, 0.5), (0.5, 0.5)]
                .iter()
                .map(|&(s, t)| f(s, t))
                .sum::<f32>()
                / 3.0
        } else {
            let g = 0.5 / 3f32.sqrt();
            [
                (0.5 - g, 0.5 - g),
                (0.5 + g, 0.5 - g),
                (0.5 - g, 0.5 + g),
                (0.5 + g, 0.5 + g),
            ]
            .iter()
            .map(|&(s, t)| f(s, t))
            .sum::<f32>()
                / 4.0
        }
    }

    #[test]
    fn bases_are_orthonormal() {
        for tri in [false, true] {
            for i in 0..LINEAR {
                for j in 0..LINEAR {
                    let v = inner(tri, |s, t| {
                        linear_basis(tri, s, t)[i] * linear_basis(tri, s, t)[j]
                    });
                    let want = if i == j { 1.0 } else { 0.0 };
                    assert!((v - want).abs() < 1e-5, "tri={tri} ⟨φ{i},φ{j}⟩ = {v}");
                }
            }
        }
    }

    #[test]
    fn push_is_exact_and_pull_inverts_it() {
        for tri in [false, true] {
            let p = push_matrices(tri);
            let b = [[2.0, -1.0, 0.5], [0.3, 0.7, -0.2], [-0.4, 0.1, 0.9]];
            let f = |s: f32, t: f32, c: usize| {
                let phi = linear_basis(tri, s, t);
                (0..LINEAR).map(|i| b[i][c] * phi[i]).sum::<f32>()
            };
            let mut back = [[0.0f32; 3]; LINEAR];
            for (k, pk) in p.iter().enumerate() {
                let child = push(pk, &b);
                // The child's function equals the parent's restricted to it.
                for &(s, t) in &[(0.1, 0.2), (0.6, 0.3), (0.25, 0.25)] {
                    let (ps, pt) = child_to_parent(tri, k, s, t);
                    let phi = linear_basis(tri, s, t);
                    for c in 0..3 {
                        let v: f32 = (0..LINEAR).map(|i| child[i][c] * phi[i]).sum();
                        assert!((v - f(ps, pt, c)).abs() < 1e-5, "tri={tri} child {k}");
                    }
                }
                pull_add(pk, &child, 0.25, &mut back);
            }
            for i in 0..LINEAR {
                for c in 0..3 {
                    assert!((back[i][c] - b[i][c]).abs() < 1e-5, "tri={tri} {back:?}");
                }
            }
        }
    }

    /// A tapered quad (an isosceles trapezoid, as a lat-long sphere's bands have) and a
    /// general convex one.
    fn tapered() -> [crate::geometry::Polygon; 2] {
        use crate::geometry::Polygon;
        use glam::Vec3;
        [
            Polygon::new(&[
                Vec3::ZERO,
                Vec3::new(2.0, 0.0, 0.0),
                Vec3::new(1.5, 1.0, 0.0),
                Vec3::new(0.5, 1.0, 0.0),
            ]),
            Polygon::new(&[
                Vec3::new(0.1, -0.2, 0.0),
                Vec3::new(1.7, 0.1, 0.0),
                Vec3::new(1.2, 1.3, 0.0),
                Vec3::new(-0.3, 0.8, 0.0),
            ]),
        ]
    }

    /// `(1/A) ∫ f dA` over `poly` by 4 × 4 Gauss–Legendre (exact for the degrees here).
    fn area_mean(poly: &crate::geometry::Polygon, f: impl Fn(f32, f32) -> f32) -> f64 {
        let g = crate::quadrature::GaussLegendre::new(4);
        let nodes = crate::quadrature::PolygonNodes::new(poly, &g);
        let mut sum = 0.0f64;
        for q in 0..nodes.len {
            let [s, t] = nodes.st[q];
            sum += nodes.w[q] as f64 * f(s, t) as f64;
        }
        sum / poly.area as f64
    }

    #[test]
    fn element_functions_have_mean_zero_on_tapered_quads() {
        for poly in tapered() {
            let m = mean_offsets(&poly);
            let mut taper = 0.0f64;
            for i in 1..LINEAR {
                let reference = area_mean(&poly, |s, t| linear_basis(false, s, t)[i]);
                let own = area_mean(&poly, |s, t| element_basis(false, m, s, t)[i]);
                taper = taper.max(reference.abs());
                assert!((reference - m[i - 1] as f64).abs() < 1e-6, "m{i} {m:?}");
                assert!(own.abs() < 1e-6, "⟨φ̃{i}⟩ = {own}");
            }
            assert!(taper > 0.05, "the taper shows: {taper}");
        }
        let square = crate::geometry::Polygon::new(&[
            glam::Vec3::ZERO,
            glam::Vec3::X,
            glam::Vec3::new(1.0, 1.0, 0.0),
            glam::Vec3::Y,
        ]);
        assert_eq!(mean_offsets(&square), [0.0; 2]);
    }

    /// On a tapered quad, push is exact on the elements' own functions, the children's
    /// means are the parent function's means over them (so `Σ A_c b₀_c = A_p b₀_p`: no
    /// power created), and pull brings `b₀` back exactly.
    #[test]
    fn push_and_pull_keep_the_power_on_tapered_quads() {
        for poly in tapered() {
            let p = push_matrices(false);
            let mp = mean_offsets(&poly);
            let b = [[2.0, -1.0, 0.5], [0.3, 0.7, -0.2], [-0.4, 0.1, 0.9]];
            let f = |s: f32, t: f32, c: usize| {
                let phi = element_basis(false, mp, s, t);
                (0..LINEAR).map(|i| b[i][c] * phi[i]).sum::<f32>()
            };
            let mut acc = [[0.0f32; 3]; LINEAR];
            let mut power = [0.0f64; 3];
            for (k, child) in poly.split().iter().enumerate() {
                let mc = mean_offsets(child);
                let cb = push_element(&p[k], mp, mc, &b);
                for &(s, t) in &[(0.1, 0.2), (0.6, 0.3), (0.9, 0.85)] {
                    let (ps, pt) = child_to_parent(false, k, s, t);
                    let phi = element_basis(false, mc, s, t);
                    for c in 0..3 {
                        let v: f32 = (0..LINEAR).map(|i| cb[i][c] * phi[i]).sum();
                        assert!((v - f(ps, pt, c)).abs() < 1e-5, "child {k}");
                    }
                }
                for c in 0..3 {
                    power[c] += child.area as f64 * cb[0][c] as f64;
                }
                pull_add_element(&p[k], mc, &cb, child.area / poly.area, &mut acc);
            }
            let back = pull_finish(mp, &acc);
            for c in 0..3 {
                let want = poly.area as f64 * area_mean(&poly, |s, t| f(s, t, c));
                assert!(
                    (power[c] - want).abs() < 1e-5 * want.abs(),
                    "{power:?} {want}"
                );
                assert!((want / poly.area as f64 - b[0][c] as f64).abs() < 1e-5);
                assert!((back[0][c] - b[0][c]).abs() < 1e-5, "b₀ {back:?}");
            }
        }
    }

    #[test]
    fn child_to_parent_inverts_child_of() {
        use crate::geometry::Polygon;
        use glam::Vec3;
        let quad = Polygon::new(&[
            Vec3::ZERO,
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ]);
        let tri = Polygon::new(&[
            Vec3::ZERO,
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ]);
        for (poly, is_tri) in [(quad, false), (tri, true)] {
            for &(s, t) in &[(0.1, 0.2), (0.7, 0.1), (0.2, 0.6), (0.3, 0.35), (0.9, 0.8)] {
                if is_tri && s + t > 1.0 {
                    continue;
                }
                let (k, cs, ct) = poly.child_of(s, t);
                let (ps, pt) = child_to_parent(is_tri, k, cs, ct);
                assert!((ps - s).abs() < 1e-6 && (pt - t).abs() < 1e-6, "{s},{t}");
                // And the child polygon's own parametrisation agrees.
                let child = poly.split()[k];
                assert!((child.point(cs, ct) - poly.point(s, t)).length() < 1e-6);
            }
        }
    }
}
