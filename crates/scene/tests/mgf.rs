//! The MGF reader on the shared RenderPark benchmark scenes (`/work/shared/scenes/mgf`,
//! located as `../../../shared/scenes/mgf` from this crate). Skipped, with a message, when
//! the scenes are absent.

use std::path::PathBuf;

use scene::mgf::{load_with, Options, Stats};
use scene::Scene;

fn scenes() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/scenes/mgf");
    if dir.join("cornell.mgf").is_file() {
        Some(dir)
    } else {
        println!(
            "skipping: the shared MGF scenes are not at {} (expected cornell.mgf there)",
            dir.display()
        );
        None
    }
}

fn read(rel: &str) -> Option<(Scene, Stats)> {
    let dir = scenes()?;
    let path = dir.join(rel);
    let t = std::time::Instant::now();
    let r = load_with(&path, &Options::default())
        .unwrap_or_else(|e| panic!("{}: {e}\n{}", path.display(), e.rendered));
    println!("{rel}: {:?} in {:.3} s", r.1, t.elapsed().as_secs_f64());
    Some(r)
}

/// RenderPark's "input polygons" (its patch count with the default `-nqcdivs 4` and
/// `-force-onesided`), as listed in the scenes' README and reproduced by running its reader.
const RENDERPARK: &[(&str, usize)] = &[
    ("cornell.mgf", 16),
    ("office2/office2.mgf", 422),
    ("office3/office.mgf", 12_607),
    ("hospital/hosp.mgf", 24_982),
    ("salon/classroom.mgf", 5_250),
    ("office1/graz.mgf", 13_948),
];

#[test]
fn polygon_counts_match_renderpark() {
    for &(rel, expected) in RENDERPARK {
        let Some((s, st)) = read(rel) else { return };
        assert_eq!(st.polygons, expected, "{rel}: {st:?}");
        assert_eq!(st.triangles + st.quads, st.polygons);
        assert_eq!(s.stats().polygons, expected, "{rel}: scene polygons");
        assert_eq!(
            s.warning_count("degenerate-polygon") as usize,
            st.degenerate_faces
        );
    }
}

#[test]
fn cornell_box() {
    let Some((s, st)) = read("cornell.mgf") else {
        return;
    };
    assert_eq!((st.faces, st.quads, st.triangles), (16, 16, 0));
    let stats = s.stats();
    // The light is one emitter quad of 0.13 × 0.105 m with ed 1000 lm/m².
    assert_eq!(stats.emitters, 1);
    let light = s
        .world_polygons()
        .into_iter()
        .find(|p| s.material(p.material).is_emitter())
        .expect("emitter");
    assert_eq!(light.len, 4);
    assert!((light.area - 0.13 * 0.105).abs() < 1e-5, "{}", light.area);
    let m = s.material(light.material);
    assert_eq!(m.name, "light");
    assert!(
        (scene::luminance(m.exitance) - 1000.0).abs() < 1.0,
        "{:?}",
        m.exitance
    );
    // This Cornell box is modelled with MGF's y as its height (ceiling at y = 0.5488), so
    // after the Z-up → Y-up conversion (x, y, z) → (x, z, −y) its height runs along −Z:
    // the light sits at scene z = −0.548, facing the floor (MGF −y → scene +z).
    assert!(
        (light.vertices[0].z + 0.548).abs() < 1e-5,
        "{:?}",
        light.vertices
    );
    assert!(light.normal.z > 0.99, "{:?}", light.normal);
    let bb = stats.bbox.expect("bbox");
    assert!(
        bb.min[1].abs() < 1e-6 && (bb.max[1] - 0.5592).abs() < 1e-4,
        "{bb:?}"
    );
    assert!(
        bb.max[2].abs() < 1e-6 && (bb.min[2] + 0.5488).abs() < 1e-4,
        "{bb:?}"
    );
    assert!(
        bb.max[0] > 0.55 && bb.max[0] < 0.56 && bb.min[0].abs() < 1e-6,
        "{bb:?}"
    );
    // Five walls of ~0.31 m², two blocks; total ≈ 1.93 m².
    assert!(
        stats.area_m2 > 1.8 && stats.area_m2 < 2.1,
        "{}",
        stats.area_m2
    );
    let white = s.materials.iter().find(|m| m.name == "white").unwrap();
    assert!((scene::luminance(white.reflectance) - 0.75).abs() < 0.01);
}

#[test]
fn office_and_hospital_sanity() {
    let Some((s, st)) = read("office3/office.mgf") else {
        return;
    };
    assert!(st.primitives > 200 && st.emitter_polygons > 0);
    let stats = s.stats();
    assert!(stats.emitters > 0);
    let bb = stats.bbox.unwrap();
    // A room a few metres across (the file is in 0.0762 m units, `xf -s .0762`).
    for k in 0..3 {
        let extent = bb.max[k] - bb.min[k];
        assert!(extent > 2.0 && extent < 10.0, "{bb:?}");
    }
    let Some((s, st)) = read("hospital/hosp.mgf") else {
        return;
    };
    assert!(st.files > 50, "includes followed: {}", st.files);
    let stats = s.stats();
    assert!(stats.emitters >= 10);
    assert!(stats.area_m2 > 100.0 && stats.area_m2 < 10_000.0);
    let bb = stats.bbox.unwrap();
    assert!(
        bb.min[1] >= -0.01 && bb.max[1] < 5.0,
        "floor at 0, Y up: {bb:?}"
    );
}

#[test]
fn large_scenes_load_fast_enough() {
    let Some(dir) = scenes() else { return };
    // Catches a reader gone quadratic, not a slowdown: generous enough for the dev
    // profile on a loaded machine.
    for rel in ["office3/office.mgf", "hospital/hosp.mgf"] {
        let t = std::time::Instant::now();
        load_with(&dir.join(rel), &Options::default()).expect("loads");
        let secs = t.elapsed().as_secs_f64();
        assert!(secs < 20.0, "{rel} took {secs} s");
    }
}
