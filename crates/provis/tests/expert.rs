//! The Expert as a live entity on a real server with a store and accounts, and real
//! WebSocket clients: a change that breaks a rule reaches both users as an `expert` message
//! at the change's scene revision, the fix as passed; a burst of moves is checked a few
//! times, the last time at the last revision; what a `see` rule hides from Ben is not in
//! his reports (WebSocket and `/api/expert`); after a restart `/api/expert` gives the kept
//! reports.

use std::time::Duration;

mod common;
use common::{get_with_token as get, local_config, scene_of, TempDir};
use provis::server::client::WsClient;
use provis::server::{Project, Server, ServerConfig};
use provis::session::Role;
use serde_json::{json, Value};

/// A floor, and a 100 W lamp standing on it.
const ROOM: &str = r#"#VRML V2.0 utf8
DEF Floor Shape { geometry IndexedFaceSet { coord Coordinate { point [ -3 0 -3, -3 0 3, 3 0 3, 3 0 -3 ] } coordIndex [ 0 1 2 3 ] } }
DEF Lamp Transform { translation 0 0.1 0 children [
  WorldInfo { info [ "provis:power-w=100" ] }
  Shape { geometry Box { size 0.2 0.2 0.2 } } ] }
"#;

/// A 300 W heater floating 1 m above the floor.
const HEATER: &str = r#"#VRML V2.0 utf8
DEF Heater Transform { translation 1 1 1 children [
  WorldInfo { info [ "provis:power-w=300" ] }
  Shape { geometry Box { size 0.4 0.4 0.4 } } ] }
"#;

const WAIT: Duration = Duration::from_secs(120);

fn room() -> anyhow::Result<scene::Scene> {
    scene_of(ROOM)
}

fn config() -> ServerConfig {
    let mut config = local_config(0.5);
    config.expert.rules = expert::Rules::from_toml("[power-budget]\nlimit_w = 200").unwrap();
    config
}

async fn serve(data: &std::path::Path) -> Server {
    let project = Project::open(data, "room", 50, room).expect("the project opens");
    Server::start_project(project, config())
        .await
        .expect("the server starts")
}

fn move_to(object: &str, x: f32) -> Value {
    json!({"type": "move", "object": object, "transform": {
        "translation": [x, 0.1, 0], "rotation": [0, 0, 0, 1], "scale": [1, 1, 1],
        "scale_orientation": [0, 0, 0, 1], "center": [0, 0, 0]}})
}

/// Sends an order and waits for its own `applied` event: its scene revision.
async fn applied(c: &mut WsClient, id: u64, order: Value) -> u64 {
    c.order(id, order.clone()).await.expect("sent");
    let mut scene_revision = None;
    loop {
        let m = c.recv(WAIT).await.expect("a reply");
        if m["type"] == "event" && m["event"]["body"]["type"] == "applied" {
            scene_revision = m["event"]["body"]["scene_revision"].as_u64();
        }
        if m["id"] == id {
            assert_eq!(m["type"], "accepted", "{order}: {m}");
            return scene_revision.expect("the order's applied event came first");
        }
    }
}

/// The `expert` message of scene revision `revision` (and how many came before it).
async fn report_at(c: &mut WsClient, revision: u64) -> (Value, usize) {
    let mut before = 0;
    loop {
        let m = c
            .recv_until(WAIT, |m| m["type"] == "expert")
            .await
            .unwrap_or_else(|e| panic!("no report of scene revision {revision}: {e:#}"));
        let at = m["scene_revision"].as_u64().expect("scene_revision");
        assert!(at <= revision, "a report of {at} past {revision}: {m}");
        if at == revision {
            return (m, before);
        }
        before += 1;
    }
}

fn findings<'a>(m: &'a Value, rule: &str) -> Vec<&'a Value> {
    m["report"]["findings"]
        .as_array()
        .expect("findings")
        .iter()
        .filter(|f| f["rule"] == rule)
        .collect()
}

fn passed(m: &Value, rule: &str) -> bool {
    m["report"]["passed"]
        .as_array()
        .expect("passed")
        .iter()
        .any(|r| r == rule)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_expert_reports_each_revision_to_every_user_as_each_may_see_it() {
    let dir = TempDir::new("expert-live");
    let data = dir.0.join("data");
    let mut store = provis::store::Store::open(&data).expect("store");
    let (_, ada_token) = store.add_user("Ada", Role::Admin).expect("Ada");
    let (_, ana_token) = store.add_user("Ana", Role::Designer).expect("Ana");
    let (_, ben_token) = store.add_user("Ben", Role::Designer).expect("Ben");
    drop(store);
    let server = serve(&data).await;
    let addr = server.local_addr();
    let base = format!("http://{addr}");

    let (mut ana, welcome) = WsClient::join_with_token(addr, "Ana", "designer", &ana_token)
        .await
        .expect("Ana joins");
    let (mut ben, _) = WsClient::join_with_token(addr, "Ben", "designer", &ben_token)
        .await
        .expect("Ben joins");
    let start = welcome["snapshot"]["scene_revision"].as_u64().expect("rev");
    for c in [&mut ana, &mut ben] {
        let (m, _) = report_at(c, start).await;
        assert!(passed(&m, "power-budget"), "100 W of 200 W: {m}");
        assert!(
            m["report"]["findings"].as_array().unwrap().is_empty(),
            "{m}"
        );
    }

    // Ana adds a 300 W heater: 400 W of 200 W, and it floats.
    let broke = applied(&mut ana, 1, json!({"type": "edit", "tree": HEATER})).await;
    for c in [&mut ana, &mut ben] {
        let (m, _) = report_at(c, broke).await;
        let power = findings(&m, "power-budget");
        assert_eq!(power.len(), 1, "{m}");
        assert_eq!(power[0]["value"], 400.0);
        assert_eq!(power[0]["limit"], 200.0);
        assert_eq!(power[0]["unit"], "W");
        assert_eq!(power[0]["severity"], "error");
        assert_eq!(power[0]["objects"], json!(["Heater", "Lamp"]));
        assert_eq!(findings(&m, "support")[0]["objects"], json!(["Heater"]));
    }

    // The fix: the heater removed.
    let fixed = applied(&mut ana, 2, json!({"type": "remove", "object": "Heater"})).await;
    for c in [&mut ana, &mut ben] {
        let (m, _) = report_at(c, fixed).await;
        assert!(passed(&m, "power-budget") && passed(&m, "support"), "{m}");
    }
    let (status, body) = get(&format!("{base}/api/expert"), &ben_token).await;
    assert_eq!(status, 200, "{body}");
    let latest: Value = serde_json::from_str(&body).expect("JSON");
    assert_eq!(latest["scene_revision"], fixed);

    // A burst of moves, sent without waiting: a few checks, the last one on the last
    // revision.
    const MOVES: u64 = 20;
    for k in 0..MOVES {
        ana.order(100 + k, move_to("Lamp", 0.05 * k as f32))
            .await
            .expect("sent");
    }
    let mut last = fixed;
    loop {
        let m = ana.recv(WAIT).await.expect("replies");
        if m["type"] == "event" && m["event"]["body"]["type"] == "applied" {
            last = m["event"]["body"]["scene_revision"].as_u64().unwrap();
        }
        if m["id"] == 100 + MOVES - 1 {
            assert_eq!(m["type"], "accepted", "{m}");
            break;
        }
    }
    assert_eq!(last, fixed + MOVES);
    let (_, checks) = report_at(&mut ben, last).await;
    assert!(
        checks < (MOVES / 2) as usize,
        "{checks} checks before the last of {MOVES} moves"
    );

    // Ada hides the heater (added again) from all but Ana.
    let (mut ada, _) = WsClient::join_with_token(addr, "Ada", "admin", &ada_token)
        .await
        .expect("Ada joins");
    let again = applied(&mut ana, 3, json!({"type": "edit", "tree": HEATER})).await;
    let protect = json!({"type": "protect", "object": "Heater",
        "profile": {"see": {"users": ["Ana"]}}});
    ada.order(1, protect).await.expect("sent");
    ada.recv_until(WAIT, |m| m["id"] == 1 && m["type"] == "accepted")
        .await
        .expect("protected");
    let moved = applied(&mut ana, 4, move_to("Lamp", 0.5)).await;
    assert!(moved > again);
    let (m, _) = report_at(&mut ana, moved).await;
    assert_eq!(
        findings(&m, "power-budget")[0]["objects"],
        json!(["Heater", "Lamp"])
    );
    assert_eq!(findings(&m, "support").len(), 1);
    let (m, _) = report_at(&mut ben, moved).await;
    let power = findings(&m, "power-budget");
    assert_eq!(power[0]["objects"], json!(["Lamp"]), "{m}");
    assert_eq!(power[0]["value"], 400.0);
    assert!(findings(&m, "support").is_empty(), "the heater's own: {m}");
    assert!(!m.to_string().contains("Heater"), "{m}");
    let (_, body) = get(&format!("{base}/api/expert"), &ben_token).await;
    assert!(body.contains("Lamp") && !body.contains("Heater"), "{body}");
    let (_, body) = get(&format!("{base}/api/expert"), &ana_token).await;
    assert!(body.contains("Heater"), "{body}");
    // A newcomer under Ben's name gets his view after the welcome.
    drop(ben);
    let (mut ben, _) = WsClient::join_with_token(addr, "Ben", "designer", &ben_token)
        .await
        .expect("Ben joins again");
    let m = ben.recv_type("expert", WAIT).await.expect("a report");
    assert!(!m.to_string().contains("Heater"), "{m}");

    // After a restart: the reports kept with their revisions.
    drop((ana, ben, ada));
    server.stop().await;
    let server = serve(&data).await;
    let base = format!("http://{}", server.local_addr());
    let (status, body) = get(&format!("{base}/api/expert?revision={broke}"), &ana_token).await;
    assert_eq!(status, 200, "{body}");
    let kept: Value = serde_json::from_str(&body).expect("JSON");
    assert_eq!(kept["scene_revision"], broke);
    assert_eq!(findings(&kept, "power-budget")[0]["value"], 400.0);
    let (status, body) = get(&format!("{base}/api/expert?revision={fixed}"), &ana_token).await;
    assert_eq!(status, 200, "{body}");
    assert!(passed(
        &serde_json::from_str(&body).unwrap(),
        "power-budget"
    ));
    let (status, _) = get(&format!("{base}/api/expert?revision=999999"), &ana_token).await;
    assert_eq!(status, 404);
    let (status, body) = get(&format!("{base}/api/expert"), &ben_token).await;
    assert_eq!(status, 200);
    let latest: Value = serde_json::from_str(&body).expect("JSON");
    assert_eq!(latest["scene_revision"], moved, "{body}");
    assert!(!body.contains("Heater"), "{body}");
    let (status, _) = get(&format!("{base}/api/expert"), "not-a-token").await;
    assert_eq!(status, 401);
    server.stop().await;
}

/// A `PUT`/`DELETE` of `/api/rules` with a Bearer token: (status, JSON body).
async fn rules_request(method: &str, url: &str, token: &str, body: &str) -> (u16, Value) {
    let response = common::http(
        method,
        url,
        &[format!("Authorization: Bearer {token}")],
        body,
    )
    .await;
    let json = serde_json::from_str(common::body(&response)).unwrap_or(Value::Null);
    (common::status(&response), json)
}

/// The next `expert` message (whatever its revision).
async fn next_report(c: &mut WsClient) -> Value {
    c.recv_until(WAIT, |m| m["type"] == "expert")
        .await
        .expect("an expert message")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_projects_own_rules_are_set_live_kept_and_survive_a_restart() {
    let dir = TempDir::new("expert-rules");
    let data = dir.0.join("data");
    let mut store = provis::store::Store::open(&data).expect("store");
    let (_, ana_token) = store.add_user("Ana", Role::Designer).expect("Ana");
    let (_, pia_token) = store.add_user("Pia", Role::Participant).expect("Pia");
    drop(store);
    let serve_with_text = || async {
        let project = Project::open(&data, "room", 50, room).expect("the project opens");
        let mut config = config();
        config.expert.text = "[power-budget]\nlimit_w = 200\n".into();
        Server::start_project(project, config)
            .await
            .expect("the server starts")
    };
    let server = serve_with_text().await;
    let addr = server.local_addr();
    let url = format!("http://{addr}/api/rules");

    let (mut ana, welcome) = WsClient::join_with_token(addr, "Ana", "designer", &ana_token)
        .await
        .expect("Ana joins");
    let start = welcome["snapshot"]["scene_revision"].as_u64().expect("rev");
    let (m, _) = report_at(&mut ana, start).await;
    assert!(
        passed(&m, "power-budget"),
        "100 W of the server's 200 W: {m}"
    );

    // The server's rules are in force, shown to anyone who sees the project.
    let (code, body) = get(&url, &pia_token).await;
    assert_eq!(code, 200, "{body}");
    let shown: Value = serde_json::from_str(&body).unwrap();
    assert_eq!(shown["source"], "server");
    assert_eq!(shown["toml"], "[power-budget]\nlimit_w = 200\n");

    // A participant may not set them.
    let (code, refusal) =
        rules_request("PUT", &url, &pia_token, "[power-budget]\nlimit_w = 1").await;
    assert_eq!(code, 403, "{refusal}");
    assert!(refusal["error"].as_str().unwrap().contains("participant"));

    // Ana sets the project's own: 50 W. The Expert checks the revision as it is at once.
    let tight = "# the client's budget\n[power-budget]\nlimit_w = 50\n";
    let (code, set) = rules_request("PUT", &url, &ana_token, tight).await;
    assert_eq!(code, 200, "{set}");
    assert_eq!(set["source"], "project");
    assert_eq!(set["version"], 1);
    assert_eq!(set["author"], "Ana");
    assert_eq!(set["toml"], tight);
    let m = next_report(&mut ana).await;
    assert_eq!(m["scene_revision"].as_u64(), Some(start), "{m}");
    let power = findings(&m, "power-budget");
    assert_eq!(power.len(), 1, "{m}");
    assert_eq!(power[0]["limit"], 50.0);

    // Rules that cannot be used are refused with their line and column, and nothing
    // changes; so are rules naming an object the scene lacks.
    let (code, bad) = rules_request("PUT", &url, &ana_token, "[power-budget]\nlimit_x = 5\n").await;
    assert_eq!(code, 422, "{bad}");
    assert!(
        bad["error"].as_str().unwrap().starts_with("rules.toml:2:"),
        "{bad}"
    );
    assert_eq!(bad["line"], 2);
    let absent = "[[task-area]]\nobject = \"Nothing\"\nem_lux = 500\n";
    let (code, bad) = rules_request("PUT", &url, &ana_token, absent).await;
    assert_eq!(code, 422, "{bad}");
    assert!(bad["error"].as_str().unwrap().contains("Nothing"), "{bad}");
    let (_, body) = get(&url, &ana_token).await;
    let shown: Value = serde_json::from_str(&body).unwrap();
    assert_eq!(shown["version"], 1, "{shown}");

    // A restart keeps them: the first report is checked with 50 W.
    drop(ana);
    server.stop().await;
    let server = serve_with_text().await;
    let addr = server.local_addr();
    let url = format!("http://{addr}/api/rules");
    let (_, body) = get(&url, &ana_token).await;
    let shown: Value = serde_json::from_str(&body).unwrap();
    assert_eq!(
        (shown["source"].as_str(), shown["version"].as_u64()),
        (Some("project"), Some(1))
    );
    assert_eq!(shown["toml"], tight);
    let (mut ana, welcome) = WsClient::join_with_token(addr, "Ana", "designer", &ana_token)
        .await
        .expect("Ana joins again");
    let at = welcome["snapshot"]["scene_revision"].as_u64().expect("rev");
    let report = loop {
        // The kept report comes first, then the check of the restarted Expert.
        let m = next_report(&mut ana).await;
        if m["scene_revision"].as_u64() == Some(at) && !findings(&m, "power-budget").is_empty() {
            break m;
        }
    };
    assert_eq!(findings(&report, "power-budget")[0]["limit"], 50.0);

    // Back to the server's rules: 100 W of 200 W passes again.
    let (code, back) = rules_request("DELETE", &url, &ana_token, "").await;
    assert_eq!(code, 200, "{back}");
    assert_eq!(back["source"], "server");
    let report = loop {
        let m = next_report(&mut ana).await;
        if passed(&m, "power-budget") {
            break m;
        }
    };
    assert!(findings(&report, "power-budget").is_empty(), "{report}");
    drop(ana);
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_lamps_new_power_turns_the_budget_red_and_its_undo_back() {
    let dir = TempDir::new("expert-figures");
    let data = dir.0.join("data");
    let mut store = provis::store::Store::open(&data).expect("store");
    let (_, ana_token) = store.add_user("Ana", Role::Designer).expect("Ana");
    let (_, pia_token) = store.add_user("Pia", Role::Participant).expect("Pia");
    drop(store);
    let server = serve(&data).await;
    let addr = server.local_addr();
    let (mut ana, welcome) = WsClient::join_with_token(addr, "Ana", "designer", &ana_token)
        .await
        .expect("Ana joins");
    let lamp = welcome["snapshot"]["objects"]
        .as_array()
        .unwrap()
        .iter()
        .find(|o| o["name"] == "Lamp")
        .expect("the lamp")
        .clone();
    assert_eq!(
        lamp["power_w"], 100.0,
        "the snapshot carries the figures: {lamp}"
    );
    let (mut pia, _) = WsClient::join_with_token(addr, "Pia", "participant", &pia_token)
        .await
        .expect("Pia joins");
    let power = |w: f32| json!({"type": "set-component", "object": "Lamp", "power_w": w});
    pia.order(1, power(300.0)).await.expect("sent");
    let refused = pia.recv_type("error", WAIT).await.expect("refused");
    assert_eq!(refused["code"], "forbidden", "{refused}");
    let red = applied(&mut ana, 2, power(300.0)).await;
    let (m, _) = report_at(&mut pia, red).await;
    let over = findings(&m, "power-budget");
    assert_eq!(over.len(), 1, "{m}");
    assert_eq!(
        (over[0]["value"].as_f64(), over[0]["limit"].as_f64()),
        (Some(300.0), Some(200.0))
    );
    let back = applied(&mut ana, 3, json!({"type": "undo"})).await;
    let (m, _) = report_at(&mut pia, back).await;
    assert!(passed(&m, "power-budget"), "{m}");
    drop((ana, pia));
    server.stop().await;
}
