//! Calculation grids of the live lighting (issue 25) on a real server: a WebSocket client
//! asks for the calculation surfaces of the project's rules with `surfaces`, the lighting
//! entity measures them on its solver and the hub answers that client only; the values are
//! those `provis report` gives with the same rules, there are none without rules, the errors
//! are typed, and a task area hidden by a `see` rule keeps its grids to those who see it.

use std::time::Duration;

mod common;
use common::{local_config, provis, repo, scratch};
use provis::server::client::WsClient;
use provis::server::Server;
use serde_json::{json, Value};

const WAIT: Duration = Duration::from_secs(120);
const SHORT: Duration = Duration::from_secs(10);
/// The server's lighting and the command line solve at the same accuracy.
const ACCURACY: f32 = 1e-2;

/// Desk1 of the office, with a 0.5 m surrounding, maintained at 0.8.
const RULES: &str = "[lighting]\nmaintenance_factor = 0.8\n\
    [[task-area]]\nobject = \"Desk1\"\nem_lux = 500\nu0 = 0.6\nsurrounding_m = 0.5\n";

fn office() -> scene::Scene {
    scene::load(&repo().join("examples/office.wrl")).expect("the office example loads")
}

/// Waits until the lighting of the scene has converged.
async fn converged(c: &mut WsClient) {
    c.recv_until(WAIT, |m| {
        m["type"] == "lighting" && m["status"]["state"] == "converged"
    })
    .await
    .expect("the office is lit");
}

/// Asks for the surfaces; the answer or error naming `id`.
async fn ask(c: &mut WsClient, id: u64) -> Value {
    common::answer(
        c,
        json!({"type": "surfaces", "id": id}),
        "surfaces",
        id,
        WAIT,
    )
    .await
}

/// Everything `c` receives until the pong of a ping `id`.
async fn until_pong(c: &mut WsClient, id: u64) -> Vec<Value> {
    common::until_pong(c, id, SHORT).await
}

use common::number;

/// `PUT /api/rules` on an open server: the status.
async fn put_rules(addr: std::net::SocketAddr, text: &str) -> u16 {
    let response = common::http("PUT", &format!("http://{addr}/api/rules"), &[], text).await;
    common::status(&response)
}

/// `provis report` of the office with [`RULES`], at the server's accuracy: its
/// `report.json`.
fn cli_report() -> Value {
    let rules = scratch("grids", "rules.toml");
    std::fs::write(&rules, RULES).expect("rules written");
    let out_dir = scratch("grids", "report");
    let accuracy = ACCURACY.to_string();
    let out = provis(&[
        "report",
        "examples/office.wrl",
        "--rules",
        rules.to_str().expect("a UTF-8 path"),
        "-o",
        out_dir.to_str().expect("a UTF-8 path"),
        "--no-pdf",
        "--view-size",
        "0x0",
        "--accuracy",
        &accuracy,
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(out_dir.join("report.json")).expect("report.json");
    serde_json::from_str(&text).expect("JSON")
}

/// Two illuminances agree within 1 % (of 10 lx at least: a point in the desk lamp's
/// shadow has next to none).
fn agree(a: f64, b: f64) -> bool {
    (a - b).abs() <= 0.01 * b.abs().max(10.0)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_desk_s_grids_are_measured_as_the_report_measures_them_for_the_asker_only() {
    let server = Server::start(office(), local_config(ACCURACY))
        .await
        .expect("server starts");
    let addr = server.local_addr();
    let (mut ana, _) = WsClient::join(addr, "Ana", "participant").await.unwrap();
    // A viewer may read the lighting: it changes nothing.
    let (mut vic, welcome) = WsClient::join(addr, "Vic", "viewer").await.unwrap();
    assert_eq!(welcome["role"], "viewer");
    converged(&mut vic).await;

    // No task area in the server's rules: no surface, at once.
    let none = ask(&mut vic, 1).await;
    assert_eq!(none["type"], "surfaces", "{none}");
    assert_eq!(none["surfaces"], json!([]), "{none}");
    assert_eq!(none["scene_revision"], 0, "{none}");

    // The project's rules name Desk1.
    assert_eq!(put_rules(addr, RULES).await, 200);
    let answer = ask(&mut vic, 2).await;
    assert_eq!(answer["type"], "surfaces", "{answer}");
    assert_eq!(answer["scene_revision"], 0);
    let surfaces = answer["surfaces"].as_array().expect("a list");
    let names: Vec<&str> = surfaces
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["Desk1", "Desk1 surrounding"]);

    let report = tokio::task::spawn_blocking(cli_report)
        .await
        .expect("the command ran");
    assert_eq!(report["maintenance_factor"], 0.8);
    for (s, r) in surfaces.iter().zip(report["surfaces"].as_array().unwrap()) {
        assert_eq!(s["name"], r["name"]);
        assert_eq!(s["kind"], r["kind"]);
        assert_eq!(s["grid"]["counts"], r["grid"]["counts"], "{}", s["name"]);
        assert_eq!(s["grid"]["hole"], r["grid"]["hole"], "{}", s["name"]);
        assert_eq!(s["required"], r["required"], "{}", s["name"]);
        let (points, expected) = (
            s["points"].as_array().unwrap(),
            r["points"].as_array().unwrap(),
        );
        assert_eq!(points.len(), expected.len(), "{}", s["name"]);
        for (p, q) in points.iter().zip(expected) {
            for k in ["i", "j", "x", "y", "z"] {
                assert_eq!(p[k], q[k], "{}: {p} and {q}", s["name"]);
            }
            let (a, b) = (number(&p["lux"]), number(&q["lux"]));
            assert!(
                agree(a, b),
                "{}: the server {a} lx, the report {b} lx",
                s["name"]
            );
        }
        let (em, em_report) = (number(&s["em_lux"]), number(&r["em_lux"]));
        assert!(
            agree(em, em_report),
            "{}: Ē_m {em} and {em_report}",
            s["name"]
        );
        assert_eq!(s["em_pass"], json!(em >= number(&s["required"]["em_lux"])));
        // Ē_m is the mean of the points (maintained), U₀ the minimum over the mean.
        let values: Vec<f64> = points.iter().map(|p| number(&p["lux"])).collect();
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        let min = values.iter().copied().fold(f64::INFINITY, f64::min);
        assert!((mean - em).abs() < 1e-6 * em, "{}", s["name"]);
        assert!((number(&s["emin_lux"]) - min).abs() < 1e-9);
        assert!((number(&s["u0"]) - min / mean).abs() < 1e-9);
    }

    // The task area: every cell of its 10 × 5 grid, on the desk's top; the surrounding
    // leaves the task area's cells out.
    let desk = &surfaces[0];
    assert_eq!(desk["grid"]["counts"], json!([10, 5]));
    assert_eq!(desk["points"].as_array().unwrap().len(), 50);
    let band = &surfaces[1];
    let counts = &band["grid"]["counts"];
    assert!(
        band["points"].as_array().unwrap().len()
            < (number(&counts[0]) * number(&counts[1])) as usize
    );
    // The isolines of the task area lie on the grid's plane, within its rectangle, at round levels between
    // E_min and E_max.
    for s in surfaces {
        let g = &s["grid"];
        let o: Vec<f64> = g["origin"].as_array().unwrap().iter().map(number).collect();
        let u: Vec<f64> = g["u"].as_array().unwrap().iter().map(number).collect();
        let v: Vec<f64> = g["v"].as_array().unwrap().iter().map(number).collect();
        let size = [number(&g["size_m"][0]), number(&g["size_m"][1])];
        let lines = s["isolines"].as_array().unwrap();
        // (The surrounding's band is one cell wide: no square of four values to cross.)
        assert_eq!(lines.is_empty(), s["kind"] != "task", "{}", s["name"]);
        for line in lines {
            let lux = number(&line["lux"]);
            assert!(lux > number(&s["emin_lux"]) && lux < number(&s["emax_lux"]));
            assert_eq!(lux, (lux / 10.0).round() * 10.0, "a round level: {lux}");
            for seg in line["segments"].as_array().unwrap() {
                let seg: Vec<f64> = seg.as_array().unwrap().iter().map(number).collect();
                for p in [&seg[0..3], &seg[3..6]] {
                    let d: Vec<f64> = (0..3).map(|c| p[c] - o[c]).collect();
                    let a = d[0] * u[0] + d[1] * u[1] + d[2] * u[2];
                    let b = d[0] * v[0] + d[1] * v[1] + d[2] * v[2];
                    assert!((p[1] - o[1]).abs() < 1e-4, "{p:?} on the plane");
                    assert!(a > -1e-4 && a < size[0] + 1e-4, "{p:?} within");
                    assert!(b > -1e-4 && b < size[1] + 1e-4, "{p:?} within");
                }
            }
        }
    }

    // The answer went to Vic only.
    let seen = until_pong(&mut ana, 1).await;
    assert!(
        seen.iter().all(|m| m["type"] != "surfaces"),
        "Ana got someone else's answer: {seen:?}"
    );
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_queries_and_a_task_area_gone_get_typed_errors() {
    let mut config = local_config(ACCURACY);
    config.expert.rules = expert::Rules::from_toml(RULES).expect("the rules parse");
    config.expert.text = RULES.into();
    let server = Server::start(office(), config)
        .await
        .expect("server starts");
    let addr = server.local_addr();

    // Before hello: not joined, with the query's id.
    let mut stranger = WsClient::connect(addr).await.unwrap();
    stranger
        .send_json(&json!({"type": "surfaces", "id": 3}))
        .await
        .unwrap();
    let e = stranger.recv_type("error", SHORT).await.unwrap();
    assert_eq!(
        (e["id"].clone(), e["code"].clone()),
        (json!(3), json!("not-joined"))
    );

    let (mut bob, _) = WsClient::join(addr, "Bob", "designer").await.unwrap();
    // Not a query of the protocol: malformed.
    for text in [
        r#"{"type":"surfaces"}"#,
        r#"{"type":"surfaces","id":"one"}"#,
        r#"{"type":"surfaces","id":4,"object":"Desk1"}"#,
    ] {
        bob.send_text(text).await.unwrap();
        let e = bob.recv_type("error", SHORT).await.unwrap();
        assert_eq!(e["code"], "malformed", "{text}: {e}");
    }

    // The server's rules in force: Desk1 is measured.
    converged(&mut bob).await;
    let answer = ask(&mut bob, 5).await;
    assert_eq!(answer["type"], "surfaces", "{answer}");
    assert_eq!(answer["surfaces"].as_array().unwrap().len(), 2, "{answer}");

    // Desk1 removed: its grid cannot be laid, an invalid query naming it.
    bob.order(6, json!({"type": "remove", "object": "Desk1"}))
        .await
        .unwrap();
    let accepted = bob
        .recv_until(SHORT, |m| m["id"] == 6)
        .await
        .expect("an answer to the order");
    assert_eq!(accepted["type"], "accepted", "{accepted}");
    let gone = ask(&mut bob, 7).await;
    assert_eq!(
        (gone["type"].clone(), gone["code"].clone()),
        (json!("error"), json!("invalid")),
        "{gone}"
    );
    assert!(gone["reason"].as_str().unwrap().contains("Desk1"), "{gone}");

    // The connection goes on.
    let seen = until_pong(&mut bob, 8).await;
    assert!(seen.iter().all(|m| m["type"] != "error"), "{seen:?}");
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_task_area_hidden_by_a_see_rule_keeps_its_grids_to_those_who_see_it() {
    let mut config = local_config(ACCURACY);
    config.max_role = provis::session::Role::Admin;
    config.expert.rules = expert::Rules::from_toml(RULES).expect("the rules parse");
    config.expert.text = RULES.into();
    let server = Server::start(office(), config)
        .await
        .expect("server starts");
    let addr = server.local_addr();
    let (mut ada, _) = WsClient::join(addr, "Ada", "admin").await.unwrap();
    let (mut bob, _) = WsClient::join(addr, "Bob", "designer").await.unwrap();
    converged(&mut bob).await;
    let before = ask(&mut bob, 1).await;
    assert_eq!(before["surfaces"].as_array().unwrap().len(), 2, "{before}");

    let protect = json!({"type": "protect", "object": "Desk1",
        "profile": {"see": {"users": ["Ada"]}}});
    ada.order(1, protect).await.unwrap();
    let accepted = ada
        .recv_until(SHORT, |m| m["id"] == 1 && m["type"] != "surfaces")
        .await
        .unwrap();
    assert_eq!(accepted["type"], "accepted", "{accepted}");

    // Bob no longer sees Desk1: none of its surfaces; Ada, who does, gets them.
    let hidden = ask(&mut bob, 2).await;
    assert_eq!(hidden["type"], "surfaces", "{hidden}");
    assert_eq!(hidden["surfaces"], json!([]), "{hidden}");
    let seen = ask(&mut ada, 3).await;
    assert_eq!(seen["surfaces"].as_array().unwrap().len(), 2, "{seen}");
    server.stop().await;
}
