//! End-to-end tests of `provis replay` with the real binary on the bundled office.

use std::path::PathBuf;
use std::process::Output;

mod common;
use common::{provis, usage_error};

const OFFICE: &str = "examples/office.wrl";

fn tmp(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("provis-replay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// Fails with exit status 1, a message containing every one of `what`, and no panic.
fn fails_with(out: &Output, what: &[&str]) {
    assert_eq!(out.status.code(), Some(1), "{}", stderr(out));
    let e = stderr(out);
    for w in what {
        assert!(e.contains(w), "expected {w:?} in {e:?}");
    }
    assert!(!e.contains("panicked"), "{e}");
}

/// Two generated steps (the chair slides and turns), then one explicit move order of
/// the wire protocol (the door swings open 30°).
const THREE_STEPS: &str = r#"[
  { "object": "Chair1", "steps": 2, "translate": [0.1, 0, 0], "rotate_deg": [0, 10, 0] },
  [ { "type": "move", "object": "Door", "transform": {
      "translation": [0.02, 0, 3.8], "rotation": [0, 0.25881904, 0, 0.9659258],
      "scale": [1, 1, 1], "scale_orientation": [0, 0, 0, 1], "center": [0, 0, 0] } } ]
]"#;

#[test]
fn replay_json_reports_every_step() {
    let changes = tmp("three.json", THREE_STEPS);
    let out = provis(&[
        "replay",
        OFFICE,
        changes.to_str().unwrap(),
        "--json",
        "--accuracy",
        "0.01",
        "--budget",
        "10s",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text.lines().count(), 1, "one JSON document");
    let r: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert!(r["initial"]["links"].as_u64().unwrap() > 100, "{r}");
    assert_eq!(r["initial"]["converged"], true, "{r}");
    let steps = r["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 3);
    for (k, s) in steps.iter().enumerate() {
        assert_eq!(s["step"], k + 1, "{s}");
        let first = s["first_ms"].as_f64().unwrap();
        let conv = s["converged_ms"].as_f64().unwrap();
        assert!(first > 0.0 && conv >= first, "{s}");
        assert!(s["iterations"].as_u64().unwrap() >= 1, "{s}");
        assert_eq!(s["converged"], true, "{s}");
        assert_eq!(s["within_budget"], true, "{s}");
        assert!(s["links"].as_u64().unwrap() > 100, "{s}");
        // The moved object's polygons moved, and nothing else did.
        let u = &s["update"];
        assert!(u["moved_patches"].as_u64().unwrap() > 0, "{s}");
        assert_eq!(u["material_patches"], 0, "{s}");
        assert_eq!(u["lights_changed"], 0, "{s}");
        assert_eq!(u["structural"], false, "{s}");
        // The engine's own update (issue #4): every link's shaft tested, the moved
        // object's links removed and re-linked from coarse ones, the changed sides
        // gathered at once.
        for f in [
            "links_visited",
            "links_removed",
            "links_created",
            "sides_updated",
        ] {
            assert!(u[f].as_u64().unwrap() > 0, "{f}: {s}");
        }
        assert!(u["links_visited"].as_u64().unwrap() > 100, "{s}");
        assert!(u["links_reevaluated"].is_u64(), "{s}");
        let scratch = &s["scratch"];
        assert!(scratch["ms"].as_f64().unwrap() > 0.0, "{s}");
        assert!(scratch["links"].as_u64().unwrap() > 100, "{s}");
        assert!(s["ratio"].as_f64().unwrap() > 0.0, "{s}");
        // The update lands on the from-scratch answer: close, and not identically (the
        // two refine from different guesses), the first update within a few per cent.
        let error = s["error"].as_f64().unwrap();
        assert!(error > 0.0 && error < 0.02, "{s}");
        let error_first = s["error_first"].as_f64().unwrap();
        assert!(error_first > 0.0 && error_first < 0.1, "{s}");
    }
    let moved = |k: usize| steps[k]["changed"].as_array().unwrap().clone();
    assert_eq!(moved(0), vec![serde_json::json!("Chair1")]);
    assert_eq!(moved(2), vec![serde_json::json!("Door")]);
    // A chair is 6 + 6 + 4 × 6 box faces; the door leaf one box.
    assert_eq!(steps[2]["update"]["moved_patches"], 6, "{}", steps[2]);
    assert!(steps[0]["update"]["moved_patches"].as_u64().unwrap() >= 30);
    let sum = &r["summary"];
    assert_eq!(sum["steps"], 3);
    assert_eq!(sum["within_budget"], 3);
    assert_eq!(r["budget_ms"], 10000.0, "{r}");
    assert!(sum["first_ms"].as_f64().unwrap() > 0.0, "{sum}");
    assert!(sum["ratio"].as_f64().unwrap() > 0.0, "{sum}");
    assert!(sum["error"].as_f64().unwrap() < 0.02, "{sum}");
}

#[test]
fn replay_table_and_no_reference() {
    let out = provis(&[
        "replay",
        OFFICE,
        "examples/replay/office-lamp.json",
        "--accuracy",
        "0.02",
        "--no-reference",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("initial solve from scratch"), "{text}");
    let rows: Vec<&str> = text
        .lines()
        .filter(|l| {
            l.split_whitespace()
                .next()
                .is_some_and(|w| w.parse::<u32>().is_ok())
        })
        .collect();
    assert_eq!(rows.len(), 30, "{text}");
    // No reference: scratch, ratio and errors are dashes.
    for row in &rows {
        let cols: Vec<&str> = row.split_whitespace().collect();
        assert_eq!(cols[10..14], ["-", "-", "-", "-"], "{row}");
        // The lamp's polygons moved (base, stem, shade, diffuser).
        assert!(cols[4].parse::<u32>().unwrap() > 10, "{row}");
    }
    assert!(text.contains("medians over 30 steps"), "{text}");
}

#[test]
fn replay_takes_the_solve_options() {
    let changes = tmp("limit.json", THREE_STEPS);
    let c = changes.to_str().unwrap();
    // The iteration limit of `provis solve`, counted from each change.
    let out = provis(&[
        "replay",
        OFFICE,
        c,
        "--json",
        "--no-reference",
        "--steps",
        "1",
        "--accuracy",
        "0.01",
        "--max-iterations",
        "1",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["initial"]["iterations"], 1, "{r}");
    assert_eq!(r["initial"]["converged"], false, "{r}");
    assert!(r["steps"][0]["iterations"].as_u64().unwrap() <= 1, "{r}");
    // Validated as `solve` validates them; a budget needs its unit.
    for (option, value, what) in [
        ("--accuracy", "-1", "positive"),
        ("--max-iterations", "0", "at least 1"),
        ("--threads", "0", "at least 1"),
        ("--budget", "50", "50ms"),
    ] {
        let arg = format!("{option}={value}");
        usage_error(&provis(&["replay", OFFICE, c, &arg]), option, what);
    }
}

#[test]
fn a_json_syntax_error_names_file_line_and_column() {
    let bad = tmp(
        "bad.json",
        "[\n  [ { \"type\": \"move\" \"object\": \"Door\" } ]\n]\n",
    );
    let out = provis(&["replay", OFFICE, bad.to_str().unwrap()]);
    fails_with(&out, &[&format!("{}:2:", bad.display())]);
    // A wrong order type is located too, and its list of valid types is given.
    let bad = tmp(
        "verb.json",
        "[\n  [\n    { \"type\": \"teleport\", \"object\": \"Door\" } ] ]",
    );
    let out = provis(&["replay", OFFICE, bad.to_str().unwrap()]);
    fails_with(
        &out,
        &[&format!("{}:3:", bad.display()), "teleport", "move"],
    );
}

#[test]
fn an_unknown_object_names_the_step() {
    let bad = tmp(
        "unknown.json",
        "[ { \"object\": \"Door\", \"steps\": 2, \"rotate_deg\": [0, 5, 0] },\n  { \"object\": \"Chiar1\", \"steps\": 1, \"translate\": [0.1, 0, 0] } ]",
    );
    let out = provis(&[
        "replay",
        OFFICE,
        bad.to_str().unwrap(),
        "--accuracy",
        "0.01",
    ]);
    fails_with(&out, &["step 3", "Chiar1", ":2:3:"]);
    // Found before any solve: nothing on standard output.
    assert!(
        out.stdout.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    // The same through an order, with the session's reason.
    let bad = tmp(
        "unknown-order.json",
        "[ [ { \"type\": \"remove\", \"object\": \"Nobody\" } ] ]",
    );
    let out = provis(&["replay", OFFICE, bad.to_str().unwrap()]);
    fails_with(&out, &["step 1", "unknown-object", "Nobody"]);
}

#[test]
fn a_chat_order_is_refused() {
    let bad = tmp(
        "chat.json",
        "[ [ { \"type\": \"set-material\", \"target\": \"Oak\", \"patch\": { \"reflectance\": [0.5, 0.4, 0.3] } } ],\n  [ { \"type\": \"chat\", \"text\": \"hello\" } ] ]",
    );
    let out = provis(&["replay", OFFICE, bad.to_str().unwrap()]);
    fails_with(&out, &["step 2", "`chat`", "does not change the scene"]);
}

#[test]
fn material_light_and_structural_steps() {
    // A material change (oak: the door leaf and the bookshelf, 6 faces each), the desk
    // lamp dimmed through its emissive material, a modification tree, a removal, and an
    // addition (a new node of a modification tree): all updates of the same solver.
    let changes = tmp(
        "material.json",
        r##"[
  [ { "type": "set-material", "target": "Oak", "patch": { "reflectance": [0.3, 0.2, 0.1] } } ],
  [ { "type": "set-material", "target": "LampLight", "patch": { "emissive_color": [0.5, 0.45, 0.4] } } ],
  [ { "type": "edit", "tree": "#VRML V2.0 utf8\nDEF Bookshelf Transform { translation 1.5 1.0 4.8 }\n" } ],
  [ { "type": "remove", "object": "Cabinet" } ],
  [ { "type": "edit", "tree": "#VRML V2.0 utf8\nDEF Crate Transform { translation 2.0 0.25 2.0 children [ Shape { appearance Appearance { material Material { diffuseColor 0.5 0.5 0.5 } } geometry Box { size 0.5 0.5 0.5 } } ] }\n" } ]
]"##,
    );
    let out = provis(&[
        "replay",
        OFFICE,
        changes.to_str().unwrap(),
        "--json",
        "--accuracy",
        "0.01",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let steps = r["steps"].as_array().unwrap();
    let u = |k: usize| &steps[k]["update"];
    assert_eq!(u(0)["material_patches"], 12, "{}", steps[0]);
    assert_eq!(u(0)["moved_patches"], 0, "{}", steps[0]);
    assert_eq!(u(1)["material_patches"], 1, "{}", steps[1]);
    // A modification tree moving the bookshelf (one box).
    assert_eq!(u(2)["moved_patches"], 6, "{}", steps[2]);
    assert_eq!(steps[2]["changed"], serde_json::json!(["Bookshelf"]));
    // Objects removed and added are updates too (`radiosity::Solver::update`): the
    // cabinet's six faces become tombstones, the crate's six are appended.
    assert_eq!(u(3)["structural"], false, "{}", steps[3]);
    assert_eq!(u(3)["sides_removed"], 6, "{}", steps[3]);
    assert_eq!(u(3)["sides_added"], 0, "{}", steps[3]);
    let removed = steps[3]["changed"].as_array().unwrap();
    assert!(
        removed.contains(&serde_json::json!("Cabinet")),
        "{removed:?}"
    );
    assert_eq!(u(4)["structural"], false, "{}", steps[4]);
    assert_eq!(u(4)["sides_added"], 6, "{}", steps[4]);
    assert!(u(4)["links_created"].as_u64().unwrap() > 0, "{}", steps[4]);
    assert!(steps[3]["links"].as_u64().unwrap() > 100, "{}", steps[3]);
    for s in steps {
        let error = s["error"].as_f64().unwrap();
        assert!(error > 0.0 && error < 0.02, "{s}");
    }
    // The first updated solution after a removal or an addition keeps the light of
    // what stayed (a cold solve, direct light only, is 23 % off here).
    for s in &steps[3..] {
        let first = s["error_first"].as_f64().unwrap();
        assert!(first > 0.0 && first < 0.05, "{s}");
    }
}

#[test]
fn bundled_removal_and_addition_are_updates() {
    let out = provis(&[
        "replay",
        OFFICE,
        "examples/replay/office-remove-add.json",
        "--json",
        "--accuracy",
        "0.02",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let steps = r["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 2);
    let (removed, added) = (&steps[0]["update"], &steps[1]["update"]);
    assert_eq!(removed["structural"], false, "{}", steps[0]);
    assert!(
        removed["sides_removed"].as_u64().unwrap() > 0,
        "{}",
        steps[0]
    );
    assert!(
        removed["links_removed"].as_u64().unwrap() > 0,
        "{}",
        steps[0]
    );
    assert_eq!(added["sides_added"], 6, "{}", steps[1]);
    for s in steps {
        assert!(s["error"].as_f64().unwrap() < 0.02, "{s}");
    }
}
