//! The point lighting readout (issue 25) on a real server: a WebSocket client asks for
//! the illuminance at a point with `illuminance`, the lighting entity answers through the
//! hub to that client only, and the figure is the one `provis illuminance` gives at the
//! same point; bad queries get typed errors, and a surface hidden by a `see` rule keeps its
//! luminance to itself.

use std::time::Duration;

mod common;
use common::{local_config, provis, repo, scratch, stdout_json};
use provis::server::client::WsClient;
use provis::server::Server;
use provis::session::Role;
use serde_json::{json, Value};

const WAIT: Duration = Duration::from_secs(120);
const SHORT: Duration = Duration::from_secs(10);
/// The server's lighting and the command line solve at the same accuracy.
const ACCURACY: f32 = 1e-2;

/// On the office's carpet, between the ceiling panels, away from the desks and chairs.
const FLOOR: [f64; 3] = [3.2, 0.0, 2.5];
/// On Desk1's top (y = 0.735 + 0.015), beside the desk lamp.
const DESK: [f64; 3] = [2.6, 0.75, 1.4];
const UP: [f64; 3] = [0.0, 1.0, 0.0];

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

/// Asks for the lighting at `point` facing `normal`; the answer or error naming `id`.
async fn ask(c: &mut WsClient, id: u64, point: [f64; 3], normal: [f64; 3]) -> Value {
    common::answer(
        c,
        json!({"type": "illuminance", "id": id, "point": point, "normal": normal}),
        "illuminance",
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

/// `provis illuminance` on the office at `point` facing up, at the server's accuracy.
fn cli_lux(point: [f64; 3]) -> f64 {
    let points = scratch("lux", "points.csv");
    std::fs::write(
        &points,
        format!(
            "x,y,z,nx,ny,nz\n{},{},{},0,1,0\n",
            point[0], point[1], point[2]
        ),
    )
    .expect("points written");
    let accuracy = ACCURACY.to_string();
    let out = provis(&[
        "illuminance",
        "examples/office.wrl",
        "--points",
        points.to_str().expect("a UTF-8 path"),
        "--accuracy",
        &accuracy,
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    number(&stdout_json(&out)["points"][0]["lux"])
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_point_under_the_lights_gets_its_lux_and_luminance_to_the_asker_only() {
    let server = Server::start(office(), local_config(ACCURACY))
        .await
        .expect("server starts");
    let addr = server.local_addr();
    let (mut ana, _) = WsClient::join(addr, "Ana", "participant").await.unwrap();
    // A viewer may read the lighting: it changes nothing.
    let (mut vic, welcome) = WsClient::join(addr, "Vic", "viewer").await.unwrap();
    assert_eq!(welcome["role"], "viewer");
    converged(&mut vic).await;

    let lit = ask(&mut vic, 7, FLOOR, [0.0, 2.0, 0.0]).await;
    assert_eq!(lit["type"], "illuminance", "{lit}");
    assert_eq!(lit["scene_revision"], 0, "{lit}");
    let lux = number(&lit["lux"]);
    assert!(lux > 50.0 && lux < 5000.0, "{lit}");
    let rgb: Vec<f64> = lit["rgb"].as_array().unwrap().iter().map(number).collect();
    let y = 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2];
    assert!(
        (y - lux).abs() <= 1e-3 * lux,
        "lux is the Rec. 709 luminance of {rgb:?}"
    );
    // The carpet: ρ = (0.30, 0.28, 0.26), and L = ρE/π under the panels' white light.
    let rho = number(&lit["reflectance"]);
    assert!((rho - 0.2829).abs() < 1e-3, "{lit}");
    let luminance = number(&lit["luminance"]);
    let expected = (0.30 * rgb[0] * 0.2126 + 0.28 * rgb[1] * 0.7152 + 0.26 * rgb[2] * 0.0722)
        / std::f64::consts::PI;
    assert!(
        (luminance - expected).abs() <= 1e-3 * expected,
        "{luminance} cd/m² for {expected}"
    );

    // The same point on the command line, solved anew: within 1 %.
    let cli = tokio::task::spawn_blocking(|| cli_lux(FLOOR))
        .await
        .expect("the command ran");
    assert!(
        (lux - cli).abs() <= 0.01 * cli,
        "the server says {lux} lx, provis illuminance {cli} lx"
    );

    // The answer went to Vic only.
    let seen = until_pong(&mut ana, 1).await;
    assert!(
        seen.iter().all(|m| m["type"] != "illuminance"),
        "Ana got someone else's answer: {seen:?}"
    );

    // In the air: an illuminance, but no surface to have a luminance.
    let air = ask(&mut ana, 8, [3.2, 1.5, 2.5], UP).await;
    assert_eq!(air["type"], "illuminance", "{air}");
    assert!(number(&air["lux"]) > 0.0, "{air}");
    assert_eq!(air["luminance"], Value::Null, "{air}");
    assert_eq!(air["reflectance"], Value::Null, "{air}");
    // The floor seen from below (its back, one-sided): no surface either.
    let below = ask(&mut ana, 9, FLOOR, [0.0, -1.0, 0.0]).await;
    assert_eq!(below["type"], "illuminance", "{below}");
    assert_eq!(below["luminance"], Value::Null, "{below}");
    let seen = until_pong(&mut vic, 2).await;
    assert!(
        seen.iter().all(|m| m["type"] != "illuminance"),
        "Vic got Ana's answers: {seen:?}"
    );
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_queries_get_typed_errors_and_the_connection_goes_on() {
    let server = Server::start(office(), local_config(ACCURACY))
        .await
        .expect("server starts");
    let addr = server.local_addr();

    // Before hello: not joined, with the query's id.
    let mut stranger = WsClient::connect(addr).await.unwrap();
    stranger
        .send_json(&json!({"type": "illuminance", "id": 3, "point": FLOOR, "normal": UP}))
        .await
        .unwrap();
    let e = stranger.recv_type("error", SHORT).await.unwrap();
    assert_eq!(
        (e["id"].clone(), e["code"].clone()),
        (json!(3), json!("not-joined"))
    );

    let (mut ana, _) = WsClient::join(addr, "Ana", "participant").await.unwrap();
    let zero = ask(&mut ana, 10, FLOOR, [0.0, 0.0, 0.0]).await;
    assert_eq!(
        (zero["type"].clone(), zero["code"].clone()),
        (json!("error"), json!("invalid"))
    );
    assert!(
        zero["reason"].as_str().unwrap().contains("normal is zero"),
        "{zero}"
    );
    let far = ask(&mut ana, 11, [2e6, 0.0, 0.0], UP).await;
    assert_eq!(
        (far["type"].clone(), far["code"].clone()),
        (json!("error"), json!("invalid"))
    );
    assert!(far["reason"].as_str().unwrap().contains("beyond"), "{far}");

    // Not a query of the protocol: malformed (no id can be read from it).
    for text in [
        r#"{"type":"illuminance","id":12,"point":[1,2],"normal":[0,1,0]}"#,
        r#"{"type":"illuminance","id":13,"point":[1e999,0,0],"normal":[0,1,0]}"#,
        r#"{"type":"illuminance","id":14,"point":[0,0,0]}"#,
        r#"{"type":"illuminance","id":15,"point":[0,0,0],"normal":[0,1,0],"object":"Floor"}"#,
        r#"{"type":"illuminance","id":16,"point":["a",0,0],"normal":[0,1,0]}"#,
    ] {
        ana.send_text(text).await.unwrap();
        let e = ana.recv_type("error", SHORT).await.unwrap();
        assert_eq!(e["code"], "malformed", "{text}: {e}");
    }

    // The connection goes on, and a good query is answered once the office is lit.
    converged(&mut ana).await;
    let lit = ask(&mut ana, 17, FLOOR, UP).await;
    assert_eq!(lit["type"], "illuminance", "{lit}");
    assert!(number(&lit["lux"]) > 0.0, "{lit}");
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_surface_hidden_by_a_see_rule_keeps_its_luminance_to_itself() {
    let mut config = local_config(ACCURACY);
    config.max_role = Role::Admin;
    let server = Server::start(office(), config)
        .await
        .expect("server starts");
    let addr = server.local_addr();
    let (mut ada, _) = WsClient::join(addr, "Ada", "admin").await.unwrap();
    let (mut bob, _) = WsClient::join(addr, "Bob", "designer").await.unwrap();
    converged(&mut bob).await;
    let before = ask(&mut bob, 1, DESK, UP).await;
    assert_eq!(before["type"], "illuminance", "{before}");
    // The desk top: ρ = (0.62, 0.46, 0.30).
    assert!(
        (number(&before["reflectance"]) - 0.4825).abs() < 1e-3,
        "{before}"
    );
    assert!(number(&before["luminance"]) > 0.0, "{before}");

    let protect = json!({"type": "protect", "object": "Desk1",
        "profile": {"see": {"users": ["Ada"]}}});
    ada.order(1, protect).await.unwrap();
    let accepted = ada
        .recv_until(SHORT, |m| m["id"] == 1 && m["type"] != "illuminance")
        .await
        .unwrap();
    assert_eq!(accepted["type"], "accepted", "{accepted}");

    // Bob is answered as on no surface; Ada, who sees the desk, gets it all.
    let hidden = ask(&mut bob, 2, DESK, UP).await;
    assert_eq!(hidden["type"], "illuminance", "{hidden}");
    assert_eq!(hidden["luminance"], Value::Null, "{hidden}");
    assert_eq!(hidden["reflectance"], Value::Null, "{hidden}");
    assert!(number(&hidden["lux"]) > 0.0, "{hidden}");
    let seen = ask(&mut ada, 3, DESK, UP).await;
    assert!(
        (number(&seen["reflectance"]) - 0.4825).abs() < 1e-3,
        "{seen}"
    );
    server.stop().await;
}
