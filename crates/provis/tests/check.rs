//! `provis check` end to end (DESIGN §5, docs/expert.md): the room of known violations,
//! the office example (nothing found: furniture standing on the floor is contact, not
//! collision), a changed office, bad rules files, the exit statuses.

use std::path::PathBuf;

mod common;
use common::{provis, repo, shared};

fn tmp(name: &str) -> PathBuf {
    common::scratch("check", name)
}

fn json(out: &std::process::Output) -> serde_json::Value {
    common::stdout_json(out)
}

fn finding<'a>(report: &'a serde_json::Value, rule: &str) -> Vec<&'a serde_json::Value> {
    report["findings"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|f| f["rule"] == rule)
        .collect()
}

fn close(v: &serde_json::Value, expected: f64, tolerance: f64) -> bool {
    (v.as_f64().unwrap() - expected).abs() <= tolerance
}

#[test]
fn the_check_room_breaks_each_rule_once() {
    let out = provis(&[
        "check",
        "examples/check-room.wrl",
        "--rules",
        "examples/check-room.toml",
        "--json",
    ]);
    assert_eq!(
        out.status.code(),
        Some(3),
        "error findings exit 3: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r = json(&out);
    assert_eq!(r["findings"].as_array().unwrap().len(), 4, "{r:#}");
    assert_eq!(r["passed"], serde_json::json!([]));

    let p = finding(&r, "power-budget");
    assert_eq!(p.len(), 1, "the room's own 400 W budget holds: {r:#}");
    assert_eq!(p[0]["severity"], "error");
    assert_eq!(
        p[0]["objects"],
        serde_json::json!(["DeskLamp", "CeilingLight"])
    );
    assert_eq!(
        (p[0]["value"].as_f64(), p[0]["limit"].as_f64()),
        (Some(340.0), Some(200.0))
    );
    assert_eq!(p[0]["unit"], "W");

    let f = finding(&r, "floor-load");
    assert_eq!(
        f.len(),
        1,
        "the desk (36 kg/m²) and cabinet (200 kg/m²) are within 500"
    );
    assert_eq!(f[0]["objects"], serde_json::json!(["Safe", "Floor"]));
    assert!(close(&f[0]["value"], 1600.0, 0.1), "{}", f[0]);
    assert_eq!(f[0]["limit"], 500.0);
    assert_eq!(f[0]["unit"], "kg/m²");

    let c = finding(&r, "collision");
    assert_eq!(
        c.len(),
        1,
        "desk legs on the floor, lamp on the desk: contact only"
    );
    assert_eq!(c[0]["objects"], serde_json::json!(["Cabinet", "EastWall"]));
    assert!(close(&c[0]["value"], 50.0, 0.5), "{}", c[0]);
    assert_eq!(c[0]["limit"], 5.0);
    assert_eq!(c[0]["unit"], "mm");

    let s = finding(&r, "support");
    assert_eq!(
        s.len(),
        1,
        "the lamp on the desk and the ceiling light are supported"
    );
    assert_eq!(s[0]["objects"], serde_json::json!(["Chair"]));
    assert_eq!(s[0]["severity"], "warning");
    assert!(close(&s[0]["value"], 300.0, 0.5), "{}", s[0]);

    // The table says the same.
    let out = provis(&[
        "check",
        "examples/check-room.wrl",
        "--rules",
        "examples/check-room.toml",
    ]);
    assert_eq!(out.status.code(), Some(3));
    let table = String::from_utf8_lossy(&out.stdout);
    for text in [
        "power-budget",
        "Safe, Floor",
        "Cabinet is sunk 50 mm into EastWall",
        "Chair touches nothing",
    ] {
        assert!(table.contains(text), "{text:?} in {table}");
    }
}

#[test]
fn the_office_passes() {
    let out = provis(&["check", "examples/office.wrl", "--json"]);
    assert_eq!(out.status.code(), Some(0));
    let r = json(&out);
    assert_eq!(r["findings"], serde_json::json!([]), "{r:#}");
    assert_eq!(
        r["passed"],
        serde_json::json!(["floor-load", "collision", "support"])
    );
    assert_eq!(r["skipped"][0]["rule"], "power-budget", "no budget given");
}

#[test]
fn office3s_parts_assembled_by_the_rules_do_not_collide() {
    // RenderPark's office3 (../shared/scenes/mgf/office3) models each piece of furniture as
    // sibling objects whose parts overlap where they join.
    let Some(shared) = shared() else { return };
    let office3 = shared.join("scenes/mgf/office3/office.mgf");
    let scene = office3.to_str().unwrap();
    let out = provis(&["check", scene, "--json"]);
    let alone = json(&out);
    let pairs = finding(&alone, "collision");
    assert!(pairs.len() > 40, "{alone:#}");
    assert!(pairs
        .iter()
        .any(|f| f["objects"] == serde_json::json!(["chair2.arm", "chair2.arm.cap.right"])));
    let out = provis(&[
        "check",
        scene,
        "--rules",
        "examples/office3-rules.toml",
        "--json",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r = json(&out);
    assert!(finding(&r, "collision").is_empty(), "{r:#}");
    assert!(r["passed"]
        .as_array()
        .unwrap()
        .contains(&"collision".into()));
    // What is left is the file's own: a lamp 20 mm below anything, hanging from nothing.
    let floating = finding(&r, "support");
    assert_eq!(floating.len(), 1, "{r:#}");
    assert_eq!(floating[0]["objects"], serde_json::json!(["lamp_2"]));
}

#[test]
fn a_desk_sunk_into_the_office_floor_collides_and_its_lamp_floats() {
    let office = std::fs::read_to_string(repo().join("examples/office.wrl")).unwrap();
    let changed = office.replace(
        "DEF Desk1 Desk { position 2.2 0 1.6 }",
        "DEF Desk1 Desk { position 2.2 -0.05 1.6 }",
    );
    assert_ne!(changed, office);
    let path = tmp("office-sunk.wrl");
    std::fs::write(&path, changed).unwrap();
    let out = provis(&["check", path.to_str().unwrap(), "--json"]);
    assert_eq!(out.status.code(), Some(3));
    let r = json(&out);
    let c = finding(&r, "collision");
    assert_eq!(c.len(), 1, "{r:#}");
    assert_eq!(c[0]["objects"], serde_json::json!(["Desk1", "Floor"]));
    assert!(close(&c[0]["value"], 50.0, 0.5), "{}", c[0]);
    let s = finding(&r, "support");
    assert_eq!(s.len(), 1, "{r:#}");
    assert_eq!(s[0]["objects"], serde_json::json!(["DeskLamp"]));
    assert!(close(&s[0]["value"], 50.0, 0.5), "{}", s[0]);
}

#[test]
fn bad_rules_exit_1_with_file_line_and_column() {
    let rules = tmp("bad.toml");
    std::fs::write(&rules, "[collision]\ndepth_mm = 5\ndepth = 3\n").unwrap();
    let out = provis(&[
        "check",
        "examples/check-room.wrl",
        "--rules",
        rules.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.toml:3:1"), "{err}");
    assert!(err.contains("depth"), "{err}");
    assert!(out.stdout.is_empty());

    std::fs::write(
        &rules,
        "[[power-budget.room]]\nobject = \"Attic\"\nlimit_w = 10\n",
    )
    .unwrap();
    let out = provis(&[
        "check",
        "examples/check-room.wrl",
        "--rules",
        rules.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("Attic"));

    let out = provis(&["check", "examples/no-such.wrl"]);
    assert_eq!(out.status.code(), Some(1));
}

/// `task-illuminance` and `uniformity` on the radiosity solution against the closed form:
/// a black 1.6 m × 0.8 m desk top 2 m under an isotropic 10,000 lm point light (nothing
/// reflects, so the illuminance is the direct E = I h / r³, I = Φ / 4π), measured on the
/// EN 12464-1 grid of 10 × 5 cell centres (docs/expert.md).
#[test]
fn task_areas_are_measured_on_the_solved_lighting_as_the_closed_form_says() {
    let scene = tmp("task-desk.wrl");
    std::fs::write(
        &scene,
        "#VRML V2.0 utf8\n\
         DEF Desk Transform { translation 0 0.725 0 children [\n\
           Shape { appearance Appearance { material Material { diffuseColor 0 0 0 } }\n\
                   geometry Box { size 1.6 0.05 0.8 } } ] }\n\
         DEF Lamp Transform { translation 0 2.75 0 children [ PointLight { intensity 10 } ] }\n",
    )
    .unwrap();
    let rules = tmp("task-desk.toml");
    // `provis check --json` of the desk under the rules `text`: (exit status, report).
    let check = |text: &str| {
        std::fs::write(&rules, text).unwrap();
        let out = provis(&[
            "check",
            scene.to_str().unwrap(),
            "--rules",
            rules.to_str().unwrap(),
            "--json",
        ]);
        let stderr = String::from_utf8_lossy(&out.stderr).to_string();
        let report = (out.status.code() != Some(1)).then(|| json(&out));
        (out.status.code(), report, stderr)
    };
    let (code, r, stderr) = check(
        "[support]\nenabled = false\n\
         [[task-area]]\nobject = \"Desk\"\nem_lux = 10000\nu0 = 1.0\n",
    );
    assert_eq!(code, Some(3), "{stderr}");
    let r = r.unwrap();

    let intensity = 10_000.0 / (4.0 * std::f64::consts::PI);
    let h = 2.75 - 0.751;
    let mut lux = Vec::new();
    for j in 0..5 {
        for i in 0..10 {
            let (x, z) = (
                -0.8 + (i as f64 + 0.5) * 0.16,
                -0.4 + (j as f64 + 0.5) * 0.16,
            );
            let r2: f64 = x * x + z * z + h * h;
            lux.push(intensity * h / r2.powf(1.5));
        }
    }
    let mean = lux.iter().sum::<f64>() / lux.len() as f64;
    let min = lux.iter().copied().fold(f64::INFINITY, f64::min);

    let e = finding(&r, "task-illuminance");
    assert_eq!(e.len(), 1, "{r:#}");
    assert_eq!(e[0]["objects"], serde_json::json!(["Desk"]));
    assert_eq!(e[0]["unit"], "lx");
    assert!(
        close(&e[0]["value"], 0.8 * mean, 1e-4 * mean),
        "{} vs 0.8 × {mean}",
        e[0]["value"]
    );
    assert!(
        e[0]["message"].as_str().unwrap().contains("10 × 5 grid"),
        "{r:#}"
    );
    let u = finding(&r, "uniformity");
    assert_eq!(u.len(), 1, "{r:#}");
    assert!(
        close(&u[0]["value"], min / mean, 1e-4),
        "{} vs {}",
        u[0]["value"],
        min / mean
    );

    // Limits the desk meets pass both rules (exit 0).
    let (code, r, stderr) = check(&format!(
        "[support]\nenabled = false\n[lighting]\nmaintenance_factor = 0.9\n\
         [[task-area]]\nobject = \"Desk\"\nem_lux = {}\nu0 = {}\n",
        (0.9 * mean * 0.98).round(),
        min / mean * 0.98
    ));
    assert_eq!(code, Some(0), "{stderr}");
    let r = r.unwrap();
    let passed: Vec<&str> = r["passed"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|v| v.as_str())
        .collect();
    assert!(
        passed.contains(&"task-illuminance") && passed.contains(&"uniformity"),
        "{r:#}"
    );

    // An area naming no object is an error of the rules file (exit 1).
    let (code, _, stderr) = check("[[task-area]]\nobject = \"Nowhere\"\nem_lux = 500\n");
    assert_eq!(code, Some(1));
    assert!(stderr.contains("Nowhere"), "{stderr}");
}
