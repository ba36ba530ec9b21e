//! The linear Galerkin basis: exact for what it can represent, closer to the closed form
//! than the constant basis on the same mesh, and energy-conserving.

use glam::Vec3;
use radiosity::form_factor::form_factor_point_polygon;
use radiosity::{Basis, Settings, Solver};

use crate::util::{box_faces, input, rect};

/// A black 1 × 1 m emitter (E = 1000) 0.5 m above a receiver (ρ = 0.5), offset by half
/// its width: `B(x) = ρ E F(x → emitter)` exactly (one bounce: the emitter is black and
/// the receiver sees nothing else). Returns the relative L2 error of the reconstructed
/// radiosity over a 64 × 64 grid of the receiver, and the receiver's mean error.
fn offset_plates(basis: Basis, depth: u8) -> (f64, f64) {
    let receiver = rect(Vec3::ZERO, Vec3::X, Vec3::Y);
    let emitter = rect(Vec3::new(0.5, 0.0, 0.5), Vec3::Y, Vec3::X);
    assert!(emitter.normal.z < 0.0);
    let inp = input(
        &[receiver, emitter],
        0.5,
        |i| if i == 1 { 1000.0 } else { 0.0 },
        |i| i as u32,
    );
    let mut inp = inp;
    inp.patches[1].reflectance = [0.0; 3];
    let mut s = Solver::new(
        &inp,
        Settings {
            basis,
            accuracy: 1e-9,
            relative_error: 1e-6,
            min_area_fraction: 0.0,
            min_area_max: 0.0,
            tolerance: 1e-7,
            ..Settings::default()
        },
    )
    .unwrap();
    s.set_max_depth(depth);
    s.solve();
    let n = 64;
    let (mut num, mut den, mut mean) = (0.0f64, 0.0f64, 0.0f64);
    for j in 0..n {
        for i in 0..n {
            let (u, v) = ((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
            let x = receiver.point(u, v);
            let exact = 0.5
                * 1000.0
                * form_factor_point_polygon(x, Vec3::Z, emitter.verts(), emitter.normal);
            let got = s.radiosity_at(0, false, u, v).unwrap()[0];
            num += ((got - exact) as f64).powi(2);
            den += (exact as f64).powi(2);
            mean += exact as f64;
        }
    }
    mean /= (n * n) as f64;
    let b = s.patch_radiosity(0, false).unwrap()[0] as f64;
    ((num / den).sqrt(), (b - mean).abs() / mean)
}

#[test]
fn linear_basis_beats_constant_on_the_same_mesh() {
    let mut last: Option<(f64, f64)> = None;
    for depth in [1u8, 2, 3] {
        let (ec, mc) = offset_plates(Basis::Constant, depth);
        let (el, ml) = offset_plates(Basis::Linear, depth);
        // Convergence orders: halving the element size halves the constant basis's error
        // (O(h)) and quarters the linear basis's (O(h²)).
        if let Some((pc, pl)) = last {
            assert!(
                pc / ec > 1.7 && pc / ec < 2.5,
                "constant order: {pc} -> {ec}"
            );
            assert!(pl / el > 3.3, "linear order: {pl} -> {el}");
        }
        last = Some((ec, el));
        eprintln!(
            "depth {depth}: relative L2 error constant {ec:.3e}, linear {el:.3e} (ratio {:.2}); mean error {mc:.1e} / {ml:.1e}",
            el / ec
        );
        assert!(el < 0.4 * ec, "depth {depth}: linear {el} vs constant {ec}");
        assert!(mc < 2e-3 && ml < 2e-3, "means {mc} {ml}");
    }
}

#[test]
fn linear_basis_keeps_the_furnace() {
    let faces = box_faces(Vec3::ZERO, Vec3::new(1.0, 2.0, 1.5), true);
    let rho = 0.8;
    let inp = input(&faces, rho, |_| 100.0, |_| 0);
    let mut s = Solver::new(
        &inp,
        Settings {
            basis: Basis::Linear,
            tolerance: 1e-6,
            max_iterations: 300,
            ..Settings::default()
        },
    )
    .unwrap();
    s.solve();
    assert!(s.converged());
    let exact = 100.0 / (1.0 - rho);
    let mut worst = 0.0f32;
    for e in s.elements().iter().filter(|e| e.is_leaf()) {
        for (u, v) in [(0.1, 0.1), (0.5, 0.5), (0.9, 0.2)] {
            let b = e.radiosity_at(u, v)[0];
            worst = worst.max((b - exact).abs() / exact);
        }
    }
    eprintln!("linear furnace: worst point error over leaves {worst:.2e}");
    assert!(worst < 0.01, "{worst}");
}

/// Radius, flux and reflectance of [`point_light_sphere`].
const SPHERE_R: f32 = 1.0;
const SPHERE_PHI: f64 = 1000.0;
const SPHERE_RHO: f32 = 0.5;

/// The inside of a sphere of radius [`SPHERE_R`], tessellated by latitude and longitude:
/// `rings` bands of `segments` patches, triangles at the poles and planar isosceles
/// trapezoids between (not parallelograms: the general quad of real meshes, where the
/// bilinear parameters' Jacobian varies over the element), all facing the centre.
fn sphere_inside(rings: usize, segments: usize) -> Vec<radiosity::geometry::Polygon> {
    use radiosity::geometry::Polygon;
    let p = |i: usize, j: usize| {
        let th = std::f32::consts::PI * i as f32 / rings as f32;
        let ph = 2.0 * std::f32::consts::PI * j as f32 / segments as f32;
        SPHERE_R * Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos())
    };
    let mut out = Vec::new();
    for i in 0..rings {
        for j in 0..segments {
            let (a, b, c, d) = (p(i, j), p(i, j + 1), p(i + 1, j + 1), p(i + 1, j));
            // Outward front would be a, d, c, b; reversed to face inwards.
            let poly = if i == 0 {
                Polygon::new(&[a, c, d])
            } else if i + 1 == rings {
                Polygon::new(&[a, b, d])
            } else {
                Polygon::new(&[a, b, c, d])
            };
            out.push(poly);
        }
    }
    for poly in &out {
        assert!(poly.normal.dot(poly.centroid()) < 0.0, "facing inwards");
    }
    out
}

/// What [`point_light_sphere`] measures, each relative to its closed form (0 = exact).
#[derive(Debug)]
struct SphereFigures {
    /// The light links' flux `Σ k A Φ` against `Φ` (every ray lands inside).
    direct: f64,
    /// The last iteration's `EnergyBalance::reflected` against `Φ ρ / (1 − ρ)`.
    reflected: f64,
    /// The area integral of the leaves' radiosity functions (cubature of
    /// `Element::radiosity_at`, not `Σ A b₀`) against `Φ ρ / (1 − ρ)`.
    integral: f64,
    /// Worst leaf-mean radiosity against the true sphere's uniform
    /// `B = Φ ρ / ((1 − ρ) 4π R²)` (the facets are flat, so only approximate).
    worst_leaf: f64,
    leaves: usize,
}

/// An isotropic point light of flux Φ at the centre of the closed sphere of
/// [`sphere_inside`] (ρ = ½): every ray stays inside, so the first bounce brings `Φ`
/// and the surfaces' total radiosity is `∫B dA = Φ ρ / (1 − ρ)` whatever the mesh; on the
/// true sphere `B = Φ ρ / ((1 − ρ) 4π R²)` everywhere.
fn point_light_sphere(basis: Basis, accuracy: f32, clustering: bool) -> SphereFigures {
    let polys = sphere_inside(8, 16);
    let mut inp = input(&polys, SPHERE_RHO, |_| 0.0, |_| 0);
    inp.point_lights.push(radiosity::PointLight::isotropic(
        Vec3::ZERO,
        [SPHERE_PHI as f32; 3],
    ));
    let mut s = Solver::new(
        &inp,
        Settings {
            basis,
            accuracy,
            clustering,
            tolerance: 1e-6,
            max_iterations: 300,
            ..Settings::default()
        },
    )
    .unwrap();
    s.solve();
    assert!(s.converged(), "{basis:?} {accuracy}");
    let els = s.elements();
    let direct: f64 = s
        .light_links()
        .iter()
        .map(|l| l.k as f64 * els[l.receiver.0 as usize].polygon.area as f64 * SPHERE_PHI)
        .sum();
    let total = SPHERE_PHI * SPHERE_RHO as f64 / (1.0 - SPHERE_RHO as f64);
    let uniform = total / (4.0 * std::f64::consts::PI * (SPHERE_R as f64).powi(2));
    let reflected = s.reports().last().unwrap().energy.reflected[0];
    let g = radiosity::quadrature::GaussLegendre::new(4);
    let (mut integral, mut worst_leaf, mut leaves) = (0.0f64, 0.0f64, 0);
    for e in els.iter().filter(|e| e.is_leaf()) {
        let nodes = radiosity::quadrature::PolygonNodes::new(&e.polygon, &g);
        for q in 0..nodes.len {
            let [u, v] = nodes.st[q];
            integral += nodes.w[q] as f64 * e.radiosity_at(u, v)[0] as f64;
        }
        worst_leaf = worst_leaf.max((e.b[0] as f64 - uniform).abs() / uniform);
        leaves += 1;
    }
    SphereFigures {
        direct: direct / SPHERE_PHI - 1.0,
        reflected: reflected / total - 1.0,
        integral: integral / total - 1.0,
        worst_leaf,
        leaves,
    }
}

/// Issue 25: the linear basis created energy around point lights. On this sphere,
/// unclustered, it reflected +1.60 / +2.17 / +0.98 / +0.45 % too much at ε = 1e-2 … 1e-5
/// (the leaves' `∫B dA`: +2.22 / +2.38 / +1.19 / +0.67 %), against ≤ 0.001 % with the
/// constant basis; on the same sphere cut into triangles only it was exact. The
/// trapezoids' reference functions `φ₁, φ₂` did not have mean zero over the element (the
/// bilinear parameters' Jacobian varies), so the linear coefficients carried power that
/// `b₀` did not know of (`radiosity::basis::mean_offsets`).
///
/// Without clustering both bases are within 2e-5 at every accuracy. With it, cluster
/// links (α transfer, [SILL95]) move power by their own model error, the same for both
/// bases, accepted by the oracle as within ε: +2.2 % at ε = 1e-2 and 1e-3, −0.3 % at
/// 1e-4, 0.000 % at 1e-5 (the excess is exactly the cluster links' transfer of a unit
/// radiosity against the exact form factors of their surfaces). So: unclustered, every
/// figure within 0.1 % at every accuracy; clustered, the linear basis within 0.02 % of
/// the constant basis at every accuracy and both within 0.1 % at 1e-5.
#[test]
fn point_light_in_a_sphere_conserves_energy() {
    for clustering in [false, true] {
        for accuracy in [1e-2, 1e-3, 1e-4, 1e-5] {
            let c = point_light_sphere(Basis::Constant, accuracy, clustering);
            let l = point_light_sphere(Basis::Linear, accuracy, clustering);
            for (basis, f) in [("constant", &c), ("linear", &l)] {
                eprintln!(
                    "sphere, clustering {clustering}, {basis}, ε = {accuracy:.0e}: direct {:+.4} %, reflected {:+.4} %, ∫B dA {:+.4} %, worst leaf {:.2} % ({} leaves)",
                    100.0 * f.direct,
                    100.0 * f.reflected,
                    100.0 * f.integral,
                    100.0 * f.worst_leaf,
                    f.leaves
                );
                assert!(f.direct.abs() < 1e-3, "{basis} {accuracy}: {f:?}");
                // The elements' functions integrate to what the balance counts.
                assert!((f.integral - f.reflected).abs() < 1e-4, "{basis}: {f:?}");
                if !clustering || accuracy <= 1e-5 {
                    assert!(f.reflected.abs() < 1e-3, "{basis} {accuracy}: {f:?}");
                    assert!(f.integral.abs() < 1e-3, "{basis} {accuracy}: {f:?}");
                }
            }
            assert!(
                (l.reflected - c.reflected).abs() < 2e-4,
                "ε = {accuracy}, clustering {clustering}: linear {l:?} vs constant {c:?}"
            );
        }
    }
}
