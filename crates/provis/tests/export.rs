//! End-to-end tests of `provis solve -o DIR` exports with the real binary: the glTF
//! binary passes the Khronos validator (npm `gltf-validator` in tools/gltf-validator),
//! the textured VRML97 loads back in our reader, the textures decode.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn provis(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_provis"))
        .args(args)
        .current_dir(repo())
        .output()
        .expect("run provis")
}

/// Solves `scene` coarsely into a fresh folder; returns it.
fn export(scene: &str, tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("provis-export-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = provis(&[
        "solve",
        scene,
        "-o",
        dir.to_str().unwrap(),
        "--accuracy",
        "1e-2",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let outputs: Vec<&str> = r["outputs"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|v| v.as_str())
        .collect();
    for f in ["solution.bin", "scene.glb", "scene.wrl", "index.json"] {
        assert!(outputs.iter().any(|o| o.ends_with(f)), "{f} in {outputs:?}");
        assert!(
            outputs.iter().all(|o| Path::new(o).is_file()),
            "{outputs:?}"
        );
    }
    dir
}

/// Shape object names and polygon count of a scene file.
fn shapes(path: &Path) -> (Vec<String>, usize) {
    let s = scene::load(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut names: Vec<String> = s
        .objects()
        .filter(|(_, o)| matches!(o.kind, scene::ObjectKind::Shape(_)))
        .map(|(_, o)| o.name.clone())
        .collect();
    names.sort();
    let polys = s.world_polygons();
    let sides = polys.iter().map(|p| 1 + p.two_sided as usize).sum();
    (names, sides)
}

fn check_vrml_round_trip(scene: &str, dir: &Path) {
    let (orig_names, orig_sides) = shapes(&repo().join(scene));
    let (names, polygons) = shapes(&dir.join("scene.wrl"));
    // One face per side of every original polygon (two-sided ones give two faces).
    assert_eq!(polygons, orig_sides, "{scene}");
    let ids = provis::export::names::vrml_identifiers(orig_names.iter().map(String::as_str));
    let mut ids = ids;
    ids.sort();
    assert_eq!(names, ids, "{scene}: DEF names are the object names");
    let text = std::fs::read_to_string(dir.join("scene.wrl")).unwrap();
    let urls: Vec<&str> = text
        .lines()
        .filter_map(|l| l.split("url \"").nth(1))
        .map(|r| r.split('"').next().unwrap())
        .collect();
    assert_eq!(urls.len(), names.len());
    for u in urls {
        assert!(dir.join(u).is_file(), "{u}");
        assert!(dir.join(u.replace(".png", ".exr")).is_file(), "{u}");
    }
}

fn check_glb_names(scene: &str, dir: &Path) {
    let glb = std::fs::read(dir.join("scene.glb")).unwrap();
    let (json, bin) = provis::export::glb::parse(&glb).expect("a GLB");
    let (mut orig, _) = shapes(&repo().join(scene));
    let mut nodes: Vec<String> = json["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n["name"].as_str().unwrap().to_owned())
        .collect();
    nodes.sort();
    orig.sort();
    assert_eq!(nodes, orig, "node names = object names");
    assert!(bin.len() > 1000);
    assert_eq!(json["extensionsUsed"][0], "KHR_materials_unlit");
    let k = json["asset"]["extras"]["provis"]["exposure"]
        .as_f64()
        .unwrap();
    assert!(k > 0.0 && k.is_finite());
}

/// Runs the Khronos validator; `None` (skipped) when it is not installed, except on CI.
fn validate(files: &[PathBuf]) -> Option<Vec<serde_json::Value>> {
    let tool = repo().join("tools/gltf-validator");
    if !tool.join("node_modules/gltf-validator").is_dir() {
        let msg = "gltf-validator not installed (run `npm ci --prefix tools/gltf-validator`)";
        assert!(std::env::var("CI").as_deref() != Ok("true"), "on CI: {msg}");
        eprintln!("skipped: {msg}");
        return None;
    }
    let out = Command::new("node")
        .arg(tool.join("validate.mjs"))
        .args(files)
        .output()
        .expect("run node");
    let reports: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(
        reports.len(),
        files.len(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(reports)
}

#[test]
fn cornell_box_and_office_exports() {
    let mut glbs = Vec::new();
    for (scene, tag) in [
        ("examples/cornell-box.wrl", "cornell"),
        ("examples/office.wrl", "office"),
    ] {
        let dir = export(scene, tag);
        check_vrml_round_trip(scene, &dir);
        check_glb_names(scene, &dir);
        glbs.push(dir.join("scene.glb"));
    }
    if let Some(reports) = validate(&glbs) {
        for r in &reports {
            assert_eq!(r["errors"], 0, "{r}");
            assert_eq!(r["warnings"], 0, "{r}");
            eprintln!(
                "gltf-validator: {} errors, {} warnings, {} infos: {}",
                r["errors"], r["warnings"], r["infos"], r["file"]
            );
        }
    }
}

#[test]
fn validator_reports_errors_on_a_broken_glb() {
    // The validator check can fail: a GLB whose JSON lies about its buffer is refused.
    let dir = std::env::temp_dir().join(format!("provis-export-{}-broken", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let json = br#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":64}]}"#;
    let mut glb = Vec::new();
    let pad = (4 - json.len() % 4) % 4;
    let total = 12 + 8 + json.len() + pad;
    for v in [
        0x4654_6C67u32,
        2,
        total as u32,
        (json.len() + pad) as u32,
        0x4E4F_534A,
    ] {
        glb.extend_from_slice(&v.to_le_bytes());
    }
    glb.extend_from_slice(json);
    glb.extend(std::iter::repeat_n(b' ', pad));
    let f = dir.join("broken.glb");
    std::fs::write(&f, glb).unwrap();
    if let Some(reports) = validate(&[f]) {
        assert!(reports[0]["errors"].as_u64().unwrap() > 0, "{}", reports[0]);
    }
}
