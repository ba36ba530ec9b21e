//! `provis report` end to end (docs/report.md): the calculation surfaces of a black room
//! under one point light against the closed forms, the summary against the points, the
//! luminaire schedule against its definitions, the page's tables, plans and isolines, the
//! PDF through Chromium where it is installed, and the errors.

use std::path::{Path, PathBuf};

mod common;
use common::provis;

/// A black 4 m × 4 m floor (top at y = 0) and a black 1.6 m × 0.8 m desk (top at 0.75 m),
/// both centred on (2, 2), under a 10,000 lm isotropic point light at (2, 2.75, 2.5) that is
/// a component of 80 W. Nothing reflects: every value is the direct light, and no point
/// of any surface is shadowed (they are all above the desk's top).
const ROOM: &str = "#VRML V2.0 utf8\n\
    DEF Floor Transform { translation 2 -0.05 2 children [\n\
      Shape { appearance Appearance { material Material { diffuseColor 0 0 0 } }\n\
              geometry Box { size 4 0.1 4 } } ] }\n\
    DEF Desk Transform { translation 2 0.725 2 children [\n\
      Shape { appearance Appearance { material Material { diffuseColor 0 0 0 } }\n\
              geometry Box { size 1.6 0.05 0.8 } } ] }\n\
    DEF Lamp Transform { translation 2 2.75 2.5 children [\n\
      WorldInfo { info [ \"provis:component=test-point\" \"provis:power-w=80\" \"provis:flux-lm=10000\" ] }\n\
      PointLight { intensity 10 } ] }\n";

const RULES: &str = "[support]\nenabled = false\n\
    [lighting]\nmaintenance_factor = 0.8\n\
    [[task-area]]\nobject = \"Desk\"\nem_lux = 500\nu0 = 0.6\nsurrounding_m = 0.5\n\
    [[task-area]]\nobject = \"Floor\"\nem_lux = 300\nu0 = 0.4\nheight_m = 0.75\nborder_m = 0.5\n\
    cylindrical_m = 1.2\nez_lux = 150\n";

const LIGHT: [f64; 3] = [2.0, 2.75, 2.5];

fn dir(name: &str) -> PathBuf {
    common::scratch("report", name)
}

/// Writes the room and its rules, runs `provis report … -o DIR` with `extra`.
fn report(tag: &str, rules: &str, extra: &[&str]) -> (std::process::Output, PathBuf) {
    let scene = dir(&format!("{tag}.wrl"));
    let rules_path = dir(&format!("{tag}.toml"));
    std::fs::write(&scene, ROOM).unwrap();
    std::fs::write(&rules_path, rules).unwrap();
    let out_dir = dir(&format!("{tag}-out"));
    let _ = std::fs::remove_dir_all(&out_dir);
    let mut args = vec![
        "report",
        scene.to_str().unwrap(),
        "--rules",
        rules_path.to_str().unwrap(),
        "-o",
        out_dir.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    (provis(&args), out_dir)
}

fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("report.json written"))
        .expect("report.json is JSON")
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("{v} is not a number"))
}

/// The closed forms at a grid point (intensity I = Φ / 4π): horizontal E = I cos θ / d²,
/// cylindrical E_z = I sin ε / (π d²) (ε from the vertical).
fn exact(p: &serde_json::Value, cylindrical: bool) -> f64 {
    let i = 10_000.0 / (4.0 * std::f64::consts::PI);
    let d = [
        LIGHT[0] - f(&p["x"]),
        LIGHT[1] - f(&p["y"]),
        LIGHT[2] - f(&p["z"]),
    ];
    let d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    if cylindrical {
        i * (d[0] * d[0] + d[2] * d[2]).sqrt() / d2.sqrt() / (std::f64::consts::PI * d2)
    } else {
        i * d[1] / d2.sqrt() / d2
    }
}

#[test]
fn every_surface_matches_the_closed_form_and_the_page_shows_it() {
    let (out, out_dir) = report("room", RULES, &["--no-pdf"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(!out_dir.join("report.pdf").exists(), "--no-pdf writes none");
    let r = read_json(&out_dir.join("report.json"));
    assert_eq!(r["maintenance_factor"], 0.8);
    let surfaces = r["surfaces"].as_array().unwrap();
    let names: Vec<&str> = surfaces
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        ["Desk", "Desk surrounding", "Floor", "Floor cylindrical"]
    );
    for s in surfaces {
        let name = s["name"].as_str().unwrap();
        let cylindrical = s["kind"] == "cylindrical";
        let points = s["points"].as_array().unwrap();
        assert!(!points.is_empty(), "{name}");
        // Horizontal: the final gather's point light is exact up to single precision;
        // cylindrical: 24 directions, at most 0.6 % (docs/expert.md).
        let tolerance = if cylindrical { 0.007 } else { 1e-3 };
        let mut values = Vec::new();
        for p in points {
            let want = 0.8 * exact(p, cylindrical);
            let got = f(&p["lux"]);
            assert!(
                (got / want - 1.0).abs() < tolerance,
                "{name}: {got} lx vs {want} lx at {p}"
            );
            values.push(got);
        }
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        let min = values.iter().copied().fold(f64::INFINITY, f64::min);
        let max = values.iter().copied().fold(0.0, f64::max);
        assert!((f(&s["em_lux"]) - mean).abs() < 1e-9 * mean, "{name}");
        assert!((f(&s["emin_lux"]) - min).abs() < 1e-9 * mean, "{name}");
        assert!((f(&s["emax_lux"]) - max).abs() < 1e-9 * mean, "{name}");
        assert!((f(&s["u0"]) - min / mean).abs() < 1e-9, "{name}");
        assert!((f(&s["mean_new_lux"]) * 0.8 - mean).abs() < 1e-9 * mean);
        assert_eq!(s["em_pass"], mean >= f(&s["required"]["em_lux"]), "{name}");
        assert_eq!(
            s["u0_pass"],
            min / mean >= f(&s["required"]["u0"]),
            "{name}"
        );
    }
    // The grids (EN 12464-1 §5.2.3): the desk 10 × 5; the floor's plane 3 m × 3 m inside
    // its 0.5 m border, 7 × 7; the surrounding over the 2.6 m × 1.8 m grown desk, its
    // points outside the desk; the cylinder 1.2 m over the floor.
    let counts = |s: &serde_json::Value| {
        (
            s["grid"]["counts"][0].as_u64().unwrap(),
            s["grid"]["counts"][1].as_u64().unwrap(),
        )
    };
    assert_eq!(counts(&surfaces[0]), (10, 5));
    assert_eq!(surfaces[0]["points"].as_array().unwrap().len(), 50);
    assert_eq!(counts(&surfaces[2]), (7, 7));
    assert_eq!(surfaces[2]["working_plane"], true);
    assert!((f(&surfaces[2]["area_m2"]) - 16.0).abs() < 1e-4);
    for p in surfaces[1]["points"].as_array().unwrap() {
        let (x, z) = (f(&p["x"]), f(&p["z"]));
        let on_desk = (1.2..=2.8).contains(&x) && (1.6..=2.4).contains(&z);
        assert!(
            !on_desk && (0.7..3.3).contains(&x) && (1.1..2.9).contains(&z),
            "{p}"
        );
    }
    assert_eq!(surfaces[1]["required"]["em_lux"], 300.0);
    assert_eq!(surfaces[1]["required"]["u0"], 0.4);
    for p in surfaces[3]["points"].as_array().unwrap() {
        assert!((f(&p["y"]) - 1.201).abs() < 1e-4, "{p}");
    }
    assert_eq!(surfaces[3]["required"]["u0"], 0.1);

    // The schedule: one 80 W, 10,000 lm luminaire over the 16 m² working plane.
    let l = &r["luminaires"];
    assert_eq!(l["count"], 1);
    let t = &l["types"][0];
    assert_eq!(t["name"], "test-point");
    assert_eq!(t["objects"], serde_json::json!(["Lamp"]));
    assert_eq!((f(&t["power_w"]), f(&t["flux_lm"])), (80.0, 10_000.0));
    assert_eq!(f(&t["efficacy_lm_per_w"]), 125.0);
    assert!((f(&l["power_density_w_m2"]) - 5.0).abs() < 1e-4);
    let floor_em = f(&surfaces[2]["em_lux"]);
    assert!((f(&l["normalised_w_m2_100lx"]) - 5.0 / (floor_em / 100.0)).abs() < 1e-6);

    // The Expert saw the same values: a finding for each surface below its Ē_m.
    let low: Vec<String> = r["expert"]["findings"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|f| f["rule"] == "task-illuminance")
        .map(|f| f["message"].as_str().unwrap().to_string())
        .collect();
    let failing = surfaces.iter().filter(|s| s["em_pass"] == false).count();
    assert_eq!(low.len(), failing, "{low:?}");
    assert!(
        failing >= 3,
        "the black room lights no surface to its target"
    );
    assert!(
        low.iter().any(|m| m.contains("in the surrounding")),
        "{low:?}"
    );
    assert!(low.iter().any(|m| m.contains("Ē_m,z")), "{low:?}");

    // The method.
    assert_eq!(r["method"]["converged"], true);
    assert_eq!(r["method"]["basis"], "constant");

    // The page: a plan per surface with its isolines and legend, the tables.
    let html = std::fs::read_to_string(out_dir.join("report.html")).unwrap();
    assert_eq!(html.matches("<svg").count(), 4, "no viewpoint: no view");
    assert_eq!(r["views"], serde_json::json!([]));
    assert!(
        html.matches("class=\"isoline\"").count() >= 4,
        "isolines drawn"
    );
    assert!(html.contains("Luminaire schedule") && html.contains("test-point"));
    assert!(html.contains("W/m²/100 lx"));
    let desk_em = format!("{:.0}", f(&surfaces[0]["em_lux"]));
    assert!(
        html.contains(&format!("<td>{desk_em}</td>")),
        "Ē_m {desk_em} in the table"
    );
    // Each desk point's value is written in its cell.
    for p in surfaces[0]["points"].as_array().unwrap() {
        let v = format!(">{:.0}</text>", f(&p["lux"]));
        assert!(html.contains(&v), "{v}");
    }
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("report.html") && stdout.contains("Desk surrounding"));
}

#[test]
fn the_pdf_is_printed_where_chromium_is_installed() {
    let chromium = ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
        .into_iter()
        .find(|p| Path::new(p).is_file());
    let Some(_) = chromium else {
        if std::env::var_os("CI").is_some() {
            panic!("CI installs Chromium (.ci/run): the PDF must be tested there");
        }
        eprintln!("skipped: no Chromium at /usr/bin/chromium");
        return;
    };
    let (out, out_dir) = report("pdf", RULES, &[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let pdf = std::fs::read(out_dir.join("report.pdf")).unwrap_or_else(|e| panic!("{e}: {stderr}"));
    assert!(pdf.starts_with(b"%PDF-"), "a PDF");
    assert!(pdf.len() > 10_000, "{} bytes", pdf.len());
}

#[test]
fn bad_rules_are_refused_with_their_file() {
    let (out, out_dir) = report(
        "bad",
        "[[task-area]]\nobject = \"Nowhere\"\nem_lux = 500\n",
        &["--no-pdf"],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("Nowhere") && stderr.contains("bad.toml"),
        "{stderr}"
    );
    assert!(
        !out_dir.join("report.json").exists(),
        "nothing half-written"
    );

    let (out, _) = report("syntax", "[[task-area]]\nobject = 3\n", &["--no-pdf"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("syntax.toml:2:"),
        "file:line:column: {stderr}"
    );

    let (out, _) = report(
        "negative",
        "[[task-area]]\nobject = \"Desk\"\nem_lux = 500\ncylindrical_m = -1\n",
        &["--no-pdf"],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("cylindrical_m"), "{stderr}");
}

/// The bundled room of the library's luminaires, with its rules: every surface measured,
/// the schedule naming the four luminaire components.
#[test]
fn the_library_room_reports_its_surfaces_and_luminaires() {
    let out_dir = dir("library-room-out");
    let _ = std::fs::remove_dir_all(&out_dir);
    let out = provis(&[
        "report",
        "examples/library-room.wrl",
        "--rules",
        "examples/library-room.toml",
        "-o",
        out_dir.to_str().unwrap(),
        "--no-pdf",
        "--accuracy",
        "1e-2",
        "--view-size",
        "40x30",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let r = read_json(&out_dir.join("report.json"));
    let names: Vec<&str> = r["surfaces"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        ["Desk1", "Desk1 surrounding", "Floor", "Floor cylindrical"]
    );
    for s in r["surfaces"].as_array().unwrap() {
        assert!(
            f(&s["em_lux"]) > 10.0,
            "{} is lit: {}",
            s["name"],
            s["em_lux"]
        );
        assert!(f(&s["u0"]) > 0.0 && f(&s["u0"]) <= 1.0);
    }
    let mut types: Vec<&str> = r["luminaires"]["types"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["name"].as_str().unwrap())
        .collect();
    types.sort_unstable();
    assert_eq!(
        types,
        [
            "ceiling-panel-600",
            "desk-lamp",
            "floor-lamp",
            "pendant-luminaire"
        ]
    );
    // Its one viewpoint, rendered in false colour, in the folder and in the page.
    let views = r["views"].as_array().unwrap();
    assert_eq!(views.len(), 1);
    assert_eq!(views[0]["name"], "Entrance");
    assert_eq!(
        (views[0]["width"].as_u64(), views[0]["height"].as_u64()),
        (Some(40), Some(30))
    );
    let png = std::fs::read(out_dir.join(views[0]["file"].as_str().unwrap())).unwrap();
    assert!(png.starts_with(b"\x89PNG"));
    assert!(f(&views[0]["mean_cd_m2"]) > 1.0);
    assert!(f(&views[0]["scale_max_cd_m2"]) >= f(&views[0]["mean_cd_m2"]));
    let html = std::fs::read_to_string(out_dir.join("report.html")).unwrap();
    assert!(html.contains("Views in false colour") && html.contains("data:image/png;base64,"));
    // 32 + 6 + 30 + 22 W.
    assert_eq!(f(&r["luminaires"]["power_w"]), 90.0);
    assert!(f(&r["luminaires"]["power_density_w_m2"]) > 0.0);
}
