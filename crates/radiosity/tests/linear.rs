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
