//! End-to-end tests of `provis solve` and `provis illuminance` (DESIGN §5) with the real
//! binary on the bundled Cornell box.

use std::path::PathBuf;
use std::process::Output;

mod common;
use common::{provis, usage_error};

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("provis-solve-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Fails with exit status 1, a message containing `what`, and no panic.
fn fails_with(out: &Output, what: &str) {
    assert_eq!(out.status.code(), Some(1), "{}", stderr(out));
    let e = stderr(out);
    assert!(e.contains(what), "expected {what:?} in {e:?}");
    assert!(!e.contains("panicked"), "{e}");
}

const BOX: &str = "examples/cornell-box.wrl";

#[test]
fn solve_json_stats_and_solution_reuse() {
    let dir = tmp("cornell");
    let d = dir.to_str().unwrap();
    let out = provis(&["solve", BOX, "-o", d, "--json", "--accuracy", "1e-3"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let lines: Vec<&str> = std::str::from_utf8(&out.stdout).unwrap().lines().collect();
    assert_eq!(lines.len(), 1, "one JSON object");
    let r: serde_json::Value = serde_json::from_str(lines[0]).unwrap();
    assert_eq!(r["converged"], true, "{r}");
    assert!(r["elements"].as_u64().unwrap() >= 32, "{r}");
    assert!(r["links"].as_u64().unwrap() > 100, "{r}");
    assert!(r["iterations"].as_u64().unwrap() >= 2, "{r}");
    assert!(r["rays"].as_u64().unwrap() > 0, "{r}");
    assert!(r["residual"].as_f64().unwrap() < 1e-4, "{r}");
    assert!(r["seconds"].as_f64().unwrap() > 0.0, "{r}");
    let ratio = r["energy_balance"]["transfer_ratio"].as_f64().unwrap();
    assert!(ratio > 0.1 && ratio < 2.0, "{r}");
    let solution = dir.join("solution.bin");
    assert!(solution.is_file());

    // Illuminance from the saved solution equals a fresh solve's with the same settings.
    let pts = tmp("points.csv");
    std::fs::write(
        &pts,
        "x,y,z,nx,ny,nz\n# floor, and mid-air facing the ceiling light\n0.5,0.01,0.5,0,1,0\n\n0.278,0.3,0.28,0,1,0\n",
    )
    .unwrap();
    let p = pts.to_str().unwrap();
    let loaded = provis(&[
        "illuminance",
        BOX,
        "--points",
        p,
        "--solution",
        solution.to_str().unwrap(),
    ]);
    assert!(loaded.status.success(), "{}", stderr(&loaded));
    let fresh = provis(&["illuminance", BOX, "--points", p, "--accuracy", "1e-3"]);
    assert!(fresh.status.success(), "{}", stderr(&fresh));
    assert_eq!(stdout(&loaded), stdout(&fresh));
    let rows: Vec<Vec<f64>> = stdout(&loaded)
        .lines()
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 2);
    assert_eq!(&rows[0][..3], &[0.5, 0.01, 0.5]);
    assert_eq!(&rows[1][..3], &[0.278, 0.3, 0.28]);
    assert!(rows.iter().all(|r| r[3] > 1.0), "lit: {rows:?}");

    // --json: the points and statistics.
    let j = provis(&[
        "illuminance",
        BOX,
        "--points",
        p,
        "--solution",
        solution.to_str().unwrap(),
        "--json",
    ]);
    assert!(j.status.success(), "{}", stderr(&j));
    let v: serde_json::Value = serde_json::from_slice(&j.stdout).unwrap();
    assert_eq!(v["points"].as_array().unwrap().len(), 2);
    assert!((v["points"][0]["lux"].as_f64().unwrap() - rows[0][3]).abs() < 1e-3);
    assert_eq!(v["stats"]["points"], 2);

    // The solution of another scene is refused.
    let office = provis(&[
        "illuminance",
        "examples/office.wrl",
        "--points",
        p,
        "--solution",
        solution.to_str().unwrap(),
    ]);
    fails_with(&office, "another scene");
}

#[test]
fn solve_bad_input_is_an_error() {
    fails_with(&provis(&["solve", "no-such-file.wrl"]), "no-such-file.wrl");
    // The shared options are checked as they are parsed, the same on every command.
    for command in ["solve", "illuminance"] {
        let run = |args: &[&str]| {
            let mut all = vec![command, BOX, "--points", "points.csv"];
            if command == "solve" {
                all.truncate(2);
            }
            all.extend_from_slice(args);
            provis(&all)
        };
        usage_error(&run(&["--accuracy=-1"]), "--accuracy", "positive");
        usage_error(&run(&["--accuracy", "NaN"]), "--accuracy", "positive");
        usage_error(&run(&["--accuracy", "0"]), "--accuracy", "positive");
        usage_error(&run(&["--threads", "0"]), "--threads", "at least 1");
        usage_error(
            &run(&["--max-iterations", "0"]),
            "--max-iterations",
            "at least 1",
        );
        // A budget needs its unit; the message shows the accepted forms.
        for bare in ["0", "5", "1.5"] {
            usage_error(
                &run(&["--budget", bare]),
                "--budget",
                "50ms, 250ms, 5s, 1.5s",
            );
        }
        usage_error(&run(&["--budget", "0s"]), "--budget", "more than zero");
    }
    let bad = tmp("bad.wrl");
    std::fs::write(
        &bad,
        "#VRML V2.0 utf8\nShape { geometry Box { size 1 1 } }\n",
    )
    .unwrap();
    fails_with(&provis(&["solve", bad.to_str().unwrap()]), "bad.wrl:2:");
}

#[test]
fn solve_without_emitter_warns() {
    let dark = tmp("dark.wrl");
    std::fs::write(
        &dark,
        "#VRML V2.0 utf8\nDEF B Shape { appearance Appearance { material Material {} } geometry Box {} }\n",
    )
    .unwrap();
    let out = provis(&["solve", dark.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("nothing emits light"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn illuminance_bad_points_name_the_line() {
    let pts = tmp("bad-points.csv");
    std::fs::write(&pts, "x,y,z,nx,ny,nz\n0,0,0,0,1,0\n0,0,0,0,0,0\n").unwrap();
    fails_with(
        &provis(&["illuminance", BOX, "--points", pts.to_str().unwrap()]),
        "bad-points.csv:line 3: the normal is zero",
    );
    std::fs::write(&pts, "0,0,0,0,1\n").unwrap();
    fails_with(
        &provis(&["illuminance", BOX, "--points", pts.to_str().unwrap()]),
        "line 1: expected 6 values",
    );
    let junk = tmp("junk.bin");
    std::fs::write(&junk, b"PROVISOL but not really a solution").unwrap();
    let pts_ok = tmp("ok.csv");
    std::fs::write(&pts_ok, "0.5,0.01,0.5,0,1,0\n").unwrap();
    fails_with(
        &provis(&[
            "illuminance",
            BOX,
            "--points",
            pts_ok.to_str().unwrap(),
            "--solution",
            junk.to_str().unwrap(),
        ]),
        "solution file",
    );
}

#[test]
fn budget_stops_early_and_threads_do_not_change_the_result() {
    let run = |extra: &[&str]| {
        let mut args = vec!["solve", BOX, "--json"];
        args.extend_from_slice(extra);
        let out = provis(&args);
        assert!(out.status.success(), "{}", stderr(&out));
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    // A budget spent by the first iteration: one iteration, not converged.
    let r = run(&["--budget", "0.001ms"]);
    assert_eq!(r["iterations"], 1, "{r}");
    assert_eq!(r["stop"], "budget", "{r}");
    assert_eq!(r["converged"], false, "{r}");
    // Converged: the stop says so.
    let r = run(&["--budget", "1000s", "--accuracy", "1e-2"]);
    assert_eq!(r["stop"], "converged", "{r}");
    assert_eq!(r["converged"], true, "{r}");
    // One thread or two: the same solution (the engine reduces in a fixed order).
    let one = run(&["--threads", "1", "--accuracy", "1e-3"]);
    let two = run(&["--threads", "2", "--accuracy", "1e-3"]);
    for k in ["elements", "links", "iterations", "residual", "rays"] {
        assert_eq!(one[k], two[k], "{k}");
    }
    assert_eq!(one["energy_balance"], two["energy_balance"]);
}

#[test]
fn the_iteration_limit_is_a_setting() {
    let out = provis(&["solve", BOX, "--json", "--max-iterations", "2"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["iterations"], 2, "{r}");
    assert_eq!(r["converged"], false, "{r}");
    assert_eq!(r["stop"], "iteration-limit", "{r}");
    // The plain output says so.
    let out = provis(&["solve", BOX, "--max-iterations", "2"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(
        text.contains("converged       no (stopped at the iteration limit (2))"),
        "{text}"
    );
    // illuminance solves with the same limit and warns.
    let pts = tmp("limit-points.csv");
    std::fs::write(&pts, "0.5,0.01,0.5,0,1,0\n").unwrap();
    let out = provis(&[
        "illuminance",
        BOX,
        "--points",
        pts.to_str().unwrap(),
        "--max-iterations",
        "2",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("stopped at the iteration limit (2)"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn linear_basis() {
    let out = provis(&[
        "solve",
        BOX,
        "--basis",
        "linear",
        "--accuracy",
        "1e-3",
        "--json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["converged"], true, "{r}");
    // An unknown basis is a usage error (clap's status 2).
    let bad = provis(&["solve", BOX, "--basis", "quadratic"]);
    assert!(!bad.status.success());
    assert!(stderr(&bad).contains("possible values: constant, linear"));
}

#[test]
fn resume_from_a_saved_solution() {
    let dir = tmp("resume");
    let d = dir.to_str().unwrap();
    let first = provis(&["solve", BOX, "-o", d, "--json"]);
    assert!(first.status.success(), "{}", stderr(&first));
    let a: serde_json::Value = serde_json::from_slice(&first.stdout).unwrap();
    let sol = dir.join("solution.bin");
    let again = provis(&["solve", BOX, "--resume", sol.to_str().unwrap(), "--json"]);
    assert!(again.status.success(), "{}", stderr(&again));
    let b: serde_json::Value = serde_json::from_slice(&again.stdout).unwrap();
    // Converged already: nothing is left to do, and the statistics are the saved ones.
    assert_eq!(b["converged"], true, "{b}");
    assert_eq!(b["stop"], "converged", "{b}");
    for k in ["elements", "links", "iterations", "rays", "residual"] {
        assert_eq!(a[k], b[k], "{k}: {a} vs {b}");
    }
    // A solve stopped at its iteration limit continues where it stopped (the limit is
    // the command line's, not the saved one) and ends where an uninterrupted solve ends.
    let part = tmp("resume-part");
    let p = part.to_str().unwrap();
    let cut = provis(&["solve", BOX, "-o", p, "--json", "--max-iterations", "4"]);
    assert!(cut.status.success(), "{}", stderr(&cut));
    let c: serde_json::Value = serde_json::from_slice(&cut.stdout).unwrap();
    assert_eq!(c["stop"], "iteration-limit", "{c}");
    assert_eq!(c["iterations"], 4, "{c}");
    let rest = provis(&[
        "solve",
        BOX,
        "--resume",
        part.join("solution.bin").to_str().unwrap(),
        "--json",
    ]);
    assert!(rest.status.success(), "{}", stderr(&rest));
    let r: serde_json::Value = serde_json::from_slice(&rest.stdout).unwrap();
    assert_eq!(r["stop"], "converged", "{r}");
    for k in ["elements", "links", "iterations", "rays", "residual"] {
        assert_eq!(a[k], r[k], "{k}: {a} vs {r}");
    }
    // A solution of another scene is refused.
    fails_with(
        &provis(&[
            "solve",
            "examples/office.wrl",
            "--resume",
            sol.to_str().unwrap(),
        ]),
        "another scene",
    );
}

#[test]
fn export_options() {
    let dir = tmp("exposure");
    let d = dir.to_str().unwrap();
    let out = provis(&[
        "solve",
        BOX,
        "-o",
        d,
        "--accuracy",
        "1e-2",
        "--exposure",
        "0.002",
        "--texels-per-metre",
        "32",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let index: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("textures/index.json")).unwrap()).unwrap();
    assert_eq!(index["exposure"].as_f64().unwrap() as f32, 0.002);
    // The 0.556 m floor at 32 texels/m: 16 texels (nearest power of two of 17.8).
    let floor = index["objects"]
        .as_array()
        .unwrap()
        .iter()
        .find(|o| o["object"] == "Floor")
        .unwrap();
    assert!(floor["width"].as_u64().unwrap() >= 16 + 2, "{floor}");
    fails_with(
        &provis(&["solve", BOX, "-o", d, "--exposure=-1"]),
        "--exposure",
    );
    fails_with(
        &provis(&["solve", BOX, "-o", d, "--texels-per-metre", "0"]),
        "--texels-per-metre",
    );
}
