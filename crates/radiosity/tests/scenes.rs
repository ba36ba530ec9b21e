//! The `scene` adapter on real files, and timings on RenderPark's benchmark scenes.
//!
//! The benchmark is `#[ignore]`d (run it with `cargo test --release -- --ignored
//! --nocapture benchmark`); it reads `shared/scenes/mgf`, which is kept out of the repo.

use std::path::Path;
use std::time::Instant;

use radiosity::{from_scene, Settings, Solver};

fn solve_file(path: &Path, settings: Settings) -> Option<(Solver, f64)> {
    let scene = scene::load(path).ok()?;
    let input = from_scene(&scene);
    let t = Instant::now();
    let mut s = Solver::new(&input, settings).expect("valid input");
    s.solve();
    Some((s, t.elapsed().as_secs_f64()))
}

#[test]
fn cornell_box_from_vrml() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/cornell-box.wrl");
    let scene = scene::load(&path).expect("example scene loads");
    let input = from_scene(&scene);
    assert!(!input.patches.is_empty());
    let settings = Settings {
        accuracy: 1e-2,
        ..Settings::default()
    };
    let mut s = Solver::new(&input, settings).expect("valid input");
    let reports = s.solve();
    let st = s.stats();
    eprintln!(
        "cornell-box.wrl: {} patches, {} lights, {:?}, last {:?}",
        input.patches.len(),
        input.point_lights.len(),
        st,
        reports
            .last()
            .map(|r| (r.residual, r.energy.transfer_ratio))
    );
    assert!(s
        .elements()
        .iter()
        .all(|e| e.b.iter().all(|b| b.is_finite() && *b >= 0.0)));
    for r in &reports {
        assert!(r.energy.transfer_ratio <= 1.0 + 1e-3, "{r:?}");
    }
}

#[test]
#[ignore = "benchmark on shared/scenes; run in release"]
fn benchmark_renderpark_scenes() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/scenes/mgf");
    let env = |k: &str, d: f32| {
        std::env::var(k)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(d)
    };
    let settings = Settings {
        accuracy: env("RADIOSITY_EPS", 1e-4),
        relative_error: env("RADIOSITY_REL", 0.1),
        max_iterations: env("RADIOSITY_ITERS", 200.0) as usize,
        clustering: env("RADIOSITY_CLUSTERING", 1.0) > 0.0,
        shadows: env("RADIOSITY_SHADOWS", 1.0) > 0.0,
        basis: if env("RADIOSITY_LINEAR", 0.0) > 0.0 {
            radiosity::Basis::Linear
        } else {
            radiosity::Basis::Constant
        },
        method: if env("RADIOSITY_JACOBI", 0.0) > 0.0 {
            radiosity::Method::Jacobi
        } else {
            radiosity::Method::GaussSeidel
        },
        ..Settings::default()
    };
    let files =
        std::env::var("RADIOSITY_SCENES").unwrap_or("cornell.mgf,office2/office2.mgf".into());
    for file in files.split(',') {
        let Some((s, secs)) = solve_file(&root.join(file), settings) else {
            eprintln!("{file}: not available");
            continue;
        };
        let st = s.stats();
        eprintln!(
            "{file}: {secs:.2} s, {} sides, {} elements, {} links ({} cluster), {} rays, {} iterations, {} bytes per link",
            st.sides,
            st.elements,
            st.links,
            st.cluster_links,
            st.rays,
            st.iterations,
            std::mem::size_of::<radiosity::link::Link>()
        );
        for r in s.reports() {
            eprintln!(
                "  it {}: residual {:.2e}, refined {}, links {}, elements {}, transfer ratio {:.4}",
                r.iteration, r.residual, r.refined, r.links, r.elements, r.energy.transfer_ratio
            );
        }
    }
}

/// office3 (LBNL Building 90): coincident surfaces and interpenetrating tubes made it
/// diverge (`ρ ΣK > 1`); with the coverage of coincident polygons and the row-sum guard
/// it converges. Minutes in release, so `#[ignore]`d.
#[test]
#[ignore = "office3 on shared/scenes; run in release (about a minute)"]
fn office3_converges() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/scenes/mgf/office3/office.mgf");
    let Some((s, secs)) = solve_file(&path, Settings::default()) else {
        eprintln!(
            "{}: not available (shared/ absent), skipped",
            path.display()
        );
        return;
    };
    let st = s.stats();
    eprintln!(
        "office3: {secs:.1} s, {} iterations, {} links, {} elements, {} coincident pairs, warnings {:?}",
        st.iterations,
        st.links,
        st.elements,
        s.coincident_pairs(),
        s.warnings()
            .iter()
            .filter(|w| !matches!(w, radiosity::Warning::NonPlanarQuads(_)))
            .collect::<Vec<_>>()
    );
    assert!(s.converged(), "office3 did not converge");
    let last = s.reports().last().unwrap();
    assert!(last.residual < 1e-4);
    // The power leaving the surfaces stays bounded (it grew without limit when diverging).
    let ratio = last.energy.leaving_before[0] / last.energy.emitted[0];
    assert!(ratio > 1.0 && ratio < 2.0, "leaving/emitted {ratio}");
    assert!(s.coincident_pairs() > 1000);
}
