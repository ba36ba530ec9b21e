//! End-to-end tests of `provis solve -o DIR` exports with the real binary: the glTF
//! binary passes the Khronos validator (npm `gltf-validator` in tools/gltf-validator),
//! the textured VRML97 loads back in our reader, the textures decode.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::{provis, repo};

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
    let all = json["nodes"].as_array().unwrap();
    let mut nodes: Vec<String> = all
        .iter()
        .filter(|n| n.get("mesh").is_some())
        .map(|n| n["name"].as_str().unwrap().to_owned())
        .collect();
    nodes.sort();
    orig.sort();
    assert_eq!(nodes, orig, "mesh node names = object names");
    // The nodes nest as the scene's objects: each node's parent node is its object's
    // parent (top-level nodes are the root's children).
    let s = scene::load(&repo().join(scene)).unwrap();
    let mut parent: Vec<Option<usize>> = vec![None; all.len()];
    for (k, n) in all.iter().enumerate() {
        for c in n["children"].as_array().into_iter().flatten() {
            let c = c.as_u64().unwrap() as usize;
            assert!(parent[c].is_none(), "node {c} has one parent");
            parent[c] = Some(k);
        }
    }
    let top: Vec<usize> = json["scenes"][0]["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_u64().unwrap() as usize)
        .collect();
    let mut nested = 0;
    for (k, n) in all.iter().enumerate() {
        let object = s
            .get(scene::ObjectId(
                n["extras"]["provis"]["object"].as_u64().unwrap() as u32,
            ))
            .unwrap();
        let scene_parent = object.parent.filter(|&p| p != s.root);
        match parent[k] {
            Some(p) => {
                nested += 1;
                let p = all[p]["extras"]["provis"]["object"].as_u64().unwrap() as u32;
                assert_eq!(scene_parent, Some(scene::ObjectId(p)), "{}", object.name);
            }
            None => {
                assert!(top.contains(&k), "{}: a top-level node", object.name);
                assert_eq!(scene_parent, None, "{}", object.name);
            }
        }
    }
    assert_eq!(top.len() + nested, all.len(), "every node once");
    assert!(nested > 0, "{scene}: its shapes are nested in Transforms");
    assert!(bin.len() > 1000);
    assert_eq!(json["extensionsUsed"][0], "KHR_materials_unlit");
    let k = json["asset"]["extras"]["provis"]["exposure"]
        .as_f64()
        .unwrap();
    assert!(k > 0.0 && k.is_finite());
}

/// Runs a node script of tools/gltf-validator on `files`, one JSON line each; `None`
/// (skipped) when its npm packages are not installed, except on CI.
fn node_tool(script: &str, package: &str, files: &[PathBuf]) -> Option<Vec<serde_json::Value>> {
    let tool = repo().join("tools/gltf-validator");
    if !tool.join("node_modules").join(package).is_dir() {
        let msg = format!("{package} not installed (run `npm ci --prefix tools/gltf-validator`)");
        assert!(std::env::var("CI").as_deref() != Ok("true"), "on CI: {msg}");
        eprintln!("skipped: {msg}");
        return None;
    }
    let out = Command::new("node")
        .arg(tool.join(script))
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

/// The Khronos glTF validator's reports.
fn validate(files: &[PathBuf]) -> Option<Vec<serde_json::Value>> {
    node_tool("validate.mjs", "gltf-validator", files)
}

/// Texels of an EXR file as the `exr` crate reads them (row 0 first).
fn read_exr(path: &Path) -> (usize, usize, Vec<[f32; 3]>) {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgb_channels(
            |res, _| (res.width(), vec![[0.0f32; 3]; res.width() * res.height()]),
            |px: &mut (usize, Vec<[f32; 3]>), pos, (r, g, b): (f32, f32, f32)| {
                let w = px.0;
                px.1[pos.y() * w + pos.x()] = [r, g, b];
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .unwrap();
    let size = image.layer_data.size;
    (
        size.width(),
        size.height(),
        image.layer_data.channel_data.pixels.1,
    )
}

/// three.js's EXRLoader reads every texture with the values the `exr` crate reads, rows
/// in the opposite order.
fn check_exr_in_three(dir: &Path) {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir.join("textures"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "exr"))
        .collect();
    files.sort();
    assert!(!files.is_empty());
    let Some(reports) = node_tool("exr.mjs", "three", &files) else {
        return;
    };
    for (f, r) in files.iter().zip(&reports) {
        assert!(r.get("error").is_none(), "{r}");
        let (w, h, texels) = read_exr(f);
        assert_eq!(
            (r["width"].as_u64(), r["height"].as_u64()),
            (Some(w as u64), Some(h as u64))
        );
        let rgb: Vec<f32> = r["rgb"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap() as f32)
            .collect();
        // EXRLoader returns rows bottom-first (OpenGL's convention): our last row first.
        let ours: Vec<f32> = texels
            .chunks(w)
            .rev()
            .flatten()
            .flatten()
            .copied()
            .collect();
        assert_eq!(rgb, ours, "{}", f.display());
        assert!(ours.iter().any(|&v| v > 0.0), "{}: lit", f.display());
    }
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
        check_exr_in_three(&dir);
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
