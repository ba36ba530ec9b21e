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
