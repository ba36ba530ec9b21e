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

/// An IES file (type C, absolute photometry) of the distribution
/// `I = 1000 (1 + ½ sin C sin γ) cos γ` cd up to γ = 60° (every 15° of C, 5° of γ), its
/// luminous opening a point.
fn test_ies() -> String {
    ies_of(
        |c, g| {
            if g > 60.0 {
                0.0
            } else {
                let (cr, gr) = (f64::to_radians(c), f64::to_radians(g));
                1000.0 * (1.0 + 0.5 * cr.sin() * gr.sin()) * gr.cos()
            }
        },
        "0 0",
    )
}

/// An IES file (type C, absolute photometry, every 15° of C and 5° of γ) of the
/// distribution `i(C, γ)` cd, with the luminous opening `opening` ("width length", m).
fn ies_of(i: impl Fn(f64, f64) -> f64, opening: &str) -> String {
    let planes: Vec<f64> = (0..24).map(|k| k as f64 * 15.0).collect();
    let angles: Vec<f64> = (0..=36).map(|k| k as f64 * 5.0).collect();
    let join = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let mut out = format!(
        "IESNA:LM-63-2002\n[TEST] provis\n[LUMCAT] TEST-1\nTILT=NONE\n1 -1 1 {} {} 1 2 {opening} 0\n1 1 25\n{}\n{}\n",
        angles.len(),
        planes.len(),
        join(&angles),
        join(&planes)
    );
    for &c in &planes {
        let row: Vec<f64> = angles.iter().map(|&g| i(c, g)).collect();
        out += &join(&row);
        out += "\n";
    }
    out
}

#[test]
fn a_scenes_measured_luminaire_stands_where_its_transform_puts_it() {
    // A luminaire 2 m above a black floor, turned 90° about +Y (its C = 90°, local −Z,
    // towards world −X), with a housing around its origin and a VRML PointLight inside
    // that the photometry overrides; maintenance factor 0.8.
    let dir = std::env::temp_dir().join(format!("provis-measured-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("ies")).unwrap();
    std::fs::write(dir.join("ies/test.ies"), test_ies()).unwrap();
    let wrl = dir.join("room.wrl");
    std::fs::write(
        &wrl,
        "#VRML V2.0 utf8\n\
         Shape { appearance Appearance { material Material { diffuseColor 0 0 0 } }\n\
           geometry IndexedFaceSet { coord Coordinate { point [ -10 0 -10, -10 0 10, 10 0 10, 10 0 -10 ] } coordIndex [ 0 1 2 3 -1 ] } }\n\
         DEF Downlight Transform { translation 0 2 0 rotation 0 1 0 1.5707963\n\
           children [\n\
             WorldInfo { info [ \"provis:photometry=ies/test.ies\" \"provis:maintenance-factor=0.8\" ] }\n\
             Shape { appearance Appearance { material Material { diffuseColor 0.8 0.8 0.8 } } geometry Box { size 0.3 0.1 0.3 } }\n\
             PointLight { intensity 5 }\n\
           ] }\n",
    )
    .unwrap();
    let scene = scene::load(&wrl).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        scene.warnings.iter().all(|w| w.code != "photometry"),
        "{:?}",
        scene.warnings
    );
    assert_eq!(
        scene.stats().emitters,
        1,
        "the luminaire, not the light inside it"
    );
    let input = from_scene(&scene);
    assert_eq!(
        input.point_lights.len(),
        1,
        "the PointLight inside is overridden"
    );
    let mut s = Solver::new(&input, Settings::default()).unwrap();
    s.solve();
    let e = |x: f32, z: f32| s.illuminance(glam::Vec3::new(x, 0.0, z), glam::Vec3::Y)[0] as f64;
    // Nadir: E = MF · I(γ = 0) / h² (the housing is its own body: no shadow).
    assert!(
        (e(0.0, 0.0) - 0.8 * 1000.0 / 4.0).abs() < 0.01,
        "{}",
        e(0.0, 0.0)
    );
    // 2 m off towards −X: γ = 45°, C = 90° of the luminaire: E = MF · I cos γ / d².
    let g = std::f64::consts::FRAC_PI_4;
    let at_c90 = 0.8 * 1000.0 * (1.0 + 0.5 * g.sin()) * g.cos() * g.cos() / 8.0;
    assert!(
        (e(-2.0, 0.0) - at_c90).abs() < 1e-3 * at_c90,
        "{} vs {at_c90}",
        e(-2.0, 0.0)
    );
    let at_c270 = 0.8 * 1000.0 * (1.0 - 0.5 * g.sin()) * g.cos() * g.cos() / 8.0;
    assert!(
        (e(2.0, 0.0) - at_c270).abs() < 1e-3 * at_c270,
        "{} vs {at_c270}",
        e(2.0, 0.0)
    );
    let at_c0 = 0.8 * 1000.0 * g.cos() * g.cos() / 8.0;
    assert!(
        (e(0.0, -2.0) - at_c0).abs() < 1e-3 * at_c0,
        "C 0° (local +X) towards world −Z"
    );
}

/// A luminaire's luminous opening lights as an area: a Lambertian panel (`I = I₀ cos γ`,
/// 3600 lm) of 0.57 × 0.57 m over a black floor gives, right under it, the closed form of
/// a uniform Lambertian rectangle, `E = M F(point → rectangle)` with `M = Φ / A` [Howell's
/// catalogue, C-11: a point under a corner, four corners summed] — within 2 % at 0.5 m and
/// 1 % at 1 m, where the point source at its centre is 43 % and 11 % over.
#[test]
fn a_luminous_opening_lights_as_an_area() {
    let side = 0.57f64;
    let i0 = 3600.0 / std::f64::consts::PI;
    let ies = ies_of(
        |_, g| {
            if g >= 90.0 {
                0.0
            } else {
                i0 * f64::to_radians(g).cos()
            }
        },
        &format!("{side} {side}"),
    );
    let dir = std::env::temp_dir().join(format!("provis-opening-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("panel.ies"), ies).unwrap();
    let e_at = |h: f64| {
        let wrl = dir.join(format!("room-{h}.wrl"));
        std::fs::write(
            &wrl,
            format!(
                "#VRML V2.0 utf8\n\
                 Shape {{ appearance Appearance {{ material Material {{ diffuseColor 0 0 0 }} }}\n\
                   geometry IndexedFaceSet {{ coord Coordinate {{ point [ -10 0 -10, -10 0 10, 10 0 10, 10 0 -10 ] }} coordIndex [ 0 1 2 3 -1 ] }} }}\n\
                 DEF Panel Transform {{ translation 0 {h} 0 children [ WorldInfo {{ info [ \"provis:photometry=panel.ies\" ] }} ] }}\n"
            ),
        )
        .unwrap();
        let scene = scene::load(&wrl).unwrap();
        let input = from_scene(&scene);
        assert_eq!(input.point_lights.len(), 16, "4 × 4 points over 0.57 m");
        let flux: f32 = input.point_lights.iter().map(|l| l.flux[1]).sum();
        assert!((flux as f64 - 3600.0).abs() < 0.01 * 3600.0, "{flux} lm");
        let mut s = Solver::new(&input, Settings::default()).unwrap();
        s.solve();
        s.illuminance(glam::Vec3::ZERO, glam::Vec3::Y)[1] as f64
    };
    // Under the corner of an X × Y rectangle at distance d: F = (1/2π) [A/√(1+A²)
    // atan(B/√(1+A²)) + B/√(1+B²) atan(A/√(1+B²))], A = X/d, B = Y/d.
    let corner = |x: f64, y: f64, d: f64| {
        let (a, b) = (x / d, y / d);
        let (ra, rb) = ((1.0 + a * a).sqrt(), (1.0 + b * b).sqrt());
        (a / ra * (b / ra).atan() + b / rb * (a / rb).atan()) / (2.0 * std::f64::consts::PI)
    };
    for (h, tol) in [(0.5, 0.02), (1.0, 0.01)] {
        let exact = 3600.0 / (side * side) * 4.0 * corner(side / 2.0, side / 2.0, h);
        let point = i0 / (h * h);
        assert!(
            point > 1.1 * exact,
            "the test tells a point from an area at {h} m"
        );
        let got = e_at(h);
        assert!(
            (got - exact).abs() <= tol * exact,
            "{h} m: {got} lx vs the area's {exact} lx (a point: {point})"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_scene_on_earth_is_lit_by_its_sun_and_its_directional_lights() {
    // A black floor under the noon sun of the equinox at the equator (overhead) of
    // 50 000 lx, and a DirectionalLight of 0.5 × 10 000 lx at 60° from the vertical: the
    // floor gets 50 000 + 5 000 cos 60° lx, and the shadow of a box only where each falls.
    let text = "#VRML V2.0 utf8\n\
        WorldInfo { info [ \"provis:location=0 0\" \"provis:datetime=2026-03-20T12:07:00Z\" \"provis:sun-illuminance=50000\" ] }\n\
        DirectionalLight { intensity 0.5 direction 0.8660254 -0.5 0 }\n\
        Shape { appearance Appearance { material Material { diffuseColor 0 0 0 } }\n\
          geometry IndexedFaceSet { coord Coordinate { point [ -10 0 -10, -10 0 10, 10 0 10, 10 0 -10 ] } coordIndex [ 0 1 2 3 -1 ] } }\n\
        Transform { translation 0 2 0 children Shape { appearance Appearance { material Material { diffuseColor 0 0 0 } } geometry Box { size 1 0.1 1 } } }\n";
    let path = std::env::temp_dir().join(format!("provis-sun-{}.wrl", std::process::id()));
    std::fs::write(&path, text).unwrap();
    let scene = scene::load(&path).unwrap();
    let _ = std::fs::remove_file(&path);
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let input = from_scene(&scene);
    assert_eq!(input.distant_lights.len(), 2);
    let mut s = Solver::new(&input, Settings::default()).unwrap();
    s.solve();
    let e = |x: f32, z: f32| s.illuminance(glam::Vec3::new(x, 0.0, z), glam::Vec3::Y)[0];
    let sun_cos = -input.distant_lights[1].direction.y;
    assert!(sun_cos > 0.999, "the sun is overhead: {sun_cos}");
    let both = 50_000.0 * sun_cos + 5_000.0 * 0.5;
    assert!(
        (e(5.0, 5.0) - both).abs() < 1.0,
        "{} vs {both}",
        e(5.0, 5.0)
    );
    // Under the box: the sun's shadow; the directional light comes in from the side.
    assert!((e(0.0, 0.0) - 2_500.0).abs() < 1.0, "{}", e(0.0, 0.0));
    // The directional light's shadow, 2 m / tan 30° = 3.46 m towards +X (its light
    // travels that way): the sun only.
    let x = 2.0 * 3.0f32.sqrt();
    assert!(
        (e(x, 0.0) - 50_000.0 * sun_cos).abs() < 1.0,
        "{}",
        e(x, 0.0)
    );
}

#[test]
fn a_uniform_sky_lights_a_room_through_its_roof_opening_as_the_opening_says() {
    // The case of CIE 171:2006 §5.9: a black room 4 m × 4 m × 3 m with a 1 m × 1 m
    // opening in the middle of its roof under a uniform sky of E_h = 10 000 lx
    // (L = E_h / π): a floor point gets E = π L F(x → opening) = E_h F.
    let black = "appearance Appearance { material Material { diffuseColor 0 0 0 } }";
    let quad = |v: [[f32; 3]; 4]| {
        let pts: Vec<String> = v
            .iter()
            .map(|p| format!("{} {} {}", p[0], p[1], p[2]))
            .collect();
        format!(
            "Shape {{ {black} geometry IndexedFaceSet {{ coord Coordinate {{ point [ {} ] }} coordIndex [ 0 1 2 3 -1 ] }} }}\n",
            pts.join(", ")
        )
    };
    let ceiling = |x0: f32, x1: f32, z0: f32, z1: f32| {
        quad([[x0, 3.0, z0], [x1, 3.0, z0], [x1, 3.0, z1], [x0, 3.0, z1]])
    };
    let mut text = String::from(
        "#VRML V2.0 utf8\nWorldInfo { info [ \"provis:sky=uniform\" \"provis:sky-horizontal-illuminance=10000\" ] }\n",
    );
    text += &quad([
        [-2.0, 0.0, -2.0],
        [-2.0, 0.0, 2.0],
        [2.0, 0.0, 2.0],
        [2.0, 0.0, -2.0],
    ]);
    text += &ceiling(-2.0, 2.0, -2.0, -0.5);
    text += &ceiling(-2.0, 2.0, 0.5, 2.0);
    text += &ceiling(-2.0, -0.5, -0.5, 0.5);
    text += &ceiling(0.5, 2.0, -0.5, 0.5);
    text += &quad([
        [-2.0, 0.0, -2.0],
        [-2.0, 3.0, -2.0],
        [-2.0, 3.0, 2.0],
        [-2.0, 0.0, 2.0],
    ]);
    text += &quad([
        [2.0, 0.0, 2.0],
        [2.0, 3.0, 2.0],
        [2.0, 3.0, -2.0],
        [2.0, 0.0, -2.0],
    ]);
    text += &quad([
        [-2.0, 0.0, -2.0],
        [2.0, 0.0, -2.0],
        [2.0, 3.0, -2.0],
        [-2.0, 3.0, -2.0],
    ]);
    text += &quad([
        [2.0, 0.0, 2.0],
        [-2.0, 0.0, 2.0],
        [-2.0, 3.0, 2.0],
        [2.0, 3.0, 2.0],
    ]);
    let path = std::env::temp_dir().join(format!("provis-sky-{}.wrl", std::process::id()));
    std::fs::write(&path, text).unwrap();
    let scene = scene::load(&path).unwrap();
    let _ = std::fs::remove_file(&path);
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let input = from_scene(&scene);
    assert!(input.distant_lights.iter().all(|d| d.sky.is_some()));
    let mut s = Solver::new(&input, Settings::default()).unwrap();
    s.solve();
    let opening = [
        glam::DVec3::new(-0.5, 3.0, -0.5),
        glam::DVec3::new(0.5, 3.0, -0.5),
        glam::DVec3::new(0.5, 3.0, 0.5),
        glam::DVec3::new(-0.5, 3.0, 0.5),
    ];
    let mut worst = 0.0f64;
    for (x, z) in [
        (0.0, 0.0),
        (0.3, 0.1),
        (1.0, 0.0),
        (1.5, 1.5),
        (-1.2, 0.7),
        (0.0, -1.9),
    ] {
        let p = glam::DVec3::new(x, 0.0, z);
        let f = radiosity::form_factor::form_factor_point_polygon_f64(
            p,
            glam::DVec3::Y,
            &opening,
            glam::DVec3::NEG_Y,
        );
        let want = 10_000.0 * f;
        let got = s.illuminance(p.as_vec3(), glam::Vec3::Y)[0] as f64;
        let err = (got - want).abs() / want;
        worst = worst.max(err);
        assert!(err < 0.005, "at ({x}, {z}): {got} lx, exact {want} lx");
    }
    eprintln!(
        "roof opening under a uniform sky: worst error {:.3} %",
        100.0 * worst
    );
    // Outside, under the whole sky, a point gets E_h.
    let free = s.illuminance(glam::Vec3::new(0.0, 3.2, 0.0), glam::Vec3::Y)[0] as f64;
    assert!((free / 10_000.0 - 1.0).abs() < 0.01, "{free}");
}

#[test]
fn an_overcast_sky_gives_its_horizontal_illuminance_and_its_vertical_closed_form() {
    // Unobstructed, the CIE overcast sky (L = L_z (1 + 2 cos θ)/3) gives E_h on a
    // horizontal plane, and on a vertical one (no ground) E_v = L_z (π/6 + 4/9), that is
    // E_v / E_h = (π/6 + 4/9) / (7π/9) = 0.3962.
    let text = "#VRML V2.0 utf8\n\
        WorldInfo { info [ \"provis:sky=cie-overcast\" \"provis:sky-horizontal-illuminance=12000\" ] }\n\
        Shape { appearance Appearance { material Material { diffuseColor 0 0 0 } } geometry IndexedFaceSet { coord Coordinate { point [ -1 0 -1, -1 0 1, 1 0 1, 1 0 -1 ] } coordIndex [ 0 1 2 3 -1 ] } }\n";
    let path = std::env::temp_dir().join(format!("provis-overcast-{}.wrl", std::process::id()));
    std::fs::write(&path, text).unwrap();
    let scene = scene::load(&path).unwrap();
    let _ = std::fs::remove_file(&path);
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let mut s = Solver::new(&from_scene(&scene), Settings::default()).unwrap();
    s.solve();
    let up = s.illuminance(glam::Vec3::new(0.0, 0.01, 0.0), glam::Vec3::Y)[0] as f64;
    assert!((up / 12_000.0 - 1.0).abs() < 0.005, "{up}");
    let ratio = (std::f64::consts::PI / 6.0 + 4.0 / 9.0) / (7.0 * std::f64::consts::PI / 9.0);
    for n in [glam::Vec3::X, glam::Vec3::NEG_Z] {
        let side = s.illuminance(glam::Vec3::new(0.0, 0.01, 0.0), n)[0] as f64;
        assert!(
            (side / (12_000.0 * ratio) - 1.0).abs() < 0.01,
            "{n}: {side} vs {}",
            12_000.0 * ratio
        );
    }
}
