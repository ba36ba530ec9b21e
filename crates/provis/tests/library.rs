//! `provis library list` end to end (DESIGN §5, library/README.md, issue #24): the bundled
//! library as JSON, a folder with a bad component beside a good one (exit 1, the good one
//! still listed), and `provis check` of examples/library-room.wrl, the twelve components
//! placed in an office (no collision: legs on the floor, the lamp on the desk, the
//! luminaires on the ceiling are contact).

use std::path::PathBuf;

mod common;
use common::{provis, repo};

fn tmp(name: &str) -> PathBuf {
    common::scratch("library-cli", name)
}

fn json(out: &std::process::Output) -> serde_json::Value {
    common::stdout_json(out)
}

#[test]
fn library_list_json_gives_every_bundled_component() {
    let out = provis(&["library", "list", "--json"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = json(&out);
    assert_eq!(v["errors"].as_array().unwrap().len(), 0);
    let components = v["components"].as_array().unwrap();
    assert!(components.len() >= 12, "{}", components.len());
    for c in components {
        for key in [
            "id",
            "name",
            "mass_kg",
            "power_w",
            "anchors",
            "lods",
            "documentation",
        ] {
            assert!(!c[key].is_null(), "{key} missing in {c}");
        }
        assert!(c["lods"].as_u64().unwrap() >= 2);
    }
    let lamp = components.iter().find(|c| c["id"] == "desk-lamp").unwrap();
    assert_eq!(lamp["flux_lm"], 500.0);
    assert_eq!(lamp["power_w"], 6.0);
    let arm = lamp["anchors"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["name"] == "arm")
        .unwrap();
    assert_eq!(arm["links"][0]["kind"], "hinge");
    assert_eq!(arm["links"][0]["limits"], serde_json::json!([-45.0, 45.0]));
    let door = components.iter().find(|c| c["id"] == "door-900").unwrap();
    assert_eq!(door["protection"]["move"]["role"], "designer");
    // an explicit folder, the text table
    let out = provis(&["library", "list", "library"]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("drawer-1 (slider)"), "{text}");
    assert!(text.contains("12 components, 0 invalid"), "{text}");
}

#[test]
fn a_bad_component_fails_the_listing_but_not_the_others() {
    let dir = tmp("lib");
    for id in ["desk-1600", "floor-lamp"] {
        let to = dir.join(id);
        std::fs::create_dir_all(&to).unwrap();
        for f in std::fs::read_dir(repo().join("library").join(id)).unwrap() {
            let f = f.unwrap().path();
            std::fs::copy(&f, to.join(f.file_name().unwrap())).unwrap();
        }
    }
    let manifest = dir.join("floor-lamp/component.toml");
    let text = std::fs::read_to_string(&manifest).unwrap();
    std::fs::write(
        &manifest,
        text.replace("flux_lm = 3500", "flux_lm = 3500\ncolour = \"black\""),
    )
    .unwrap();
    let out = provis(&["library", "list", dir.to_str().unwrap(), "--json"]);
    assert_eq!(out.status.code(), Some(1));
    let v = json(&out);
    assert_eq!(v["components"].as_array().unwrap().len(), 1);
    assert_eq!(v["components"][0]["id"], "desk-1600");
    let e = &v["errors"][0];
    assert_eq!(e["line"], 9);
    assert_eq!(e["column"], 1);
    assert!(e["message"].as_str().unwrap().contains("colour"), "{e}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("floor-lamp/component.toml:9:1: "),
        "{stderr}"
    );
    // a missing folder is an error too
    let out = provis(&["library", "list", "no-such-library"]);
    assert_eq!(out.status.code(), Some(1));
}

#[test]
fn the_library_room_passes_the_expert() {
    let out = provis(&["check", "examples/library-room.wrl", "--json"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = json(&out);
    assert_eq!(v["findings"], serde_json::json!([]), "{v}");
    let passed = v["passed"].as_array().unwrap();
    for rule in ["collision", "support", "floor-load"] {
        assert!(passed.iter().any(|p| p == rule), "{rule}: {v}");
    }
    // the instances' keys are those of the library: 6 + 32 + 22 + 30 W
    let rules = tmp("budget.toml");
    std::fs::write(&rules, "[power-budget]\nlimit_w = 80\n").unwrap();
    let out = provis(&[
        "check",
        "examples/library-room.wrl",
        "--rules",
        rules.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(3));
    let v = json(&out);
    let f = &v["findings"][0];
    assert_eq!(f["rule"], "power-budget");
    assert!((f["value"].as_f64().unwrap() - 90.0).abs() < 1e-3, "{f}");
    // the check sees the components' geometry: the lamp sunk 5 cm into the desk collides
    let room = std::fs::read_to_string(repo().join("examples/library-room.wrl")).unwrap();
    let sunk = tmp("sunk.wrl");
    std::fs::write(
        &sunk,
        room.replace("translation 1.4 0.75 1.3", "translation 1.4 0.70 1.3"),
    )
    .unwrap();
    let out = provis(&["check", sunk.to_str().unwrap(), "--json"]);
    assert_eq!(out.status.code(), Some(3));
    let v = json(&out);
    let f = &v["findings"][0];
    assert_eq!(f["rule"], "collision");
    let objects = f["objects"].as_array().unwrap();
    assert!(objects.iter().any(|o| o == "DeskLamp1"), "{f}");
    assert!(objects.iter().any(|o| o == "Desk1"), "{f}");
    assert!(f["value"].as_f64().unwrap() > 5.0, "{f}");
}
