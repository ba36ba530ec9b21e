//! The `see` right of protection profiles (issue #23, R12) on a real server with accounts
//! and real WebSocket clients: what a profile hides from Bob is not in his welcome, his
//! `/api/scene`, his events, his history, his past revisions nor his textures, and his
//! orders on it are refused as on an unknown object; Ana, named, and the admin see all.

use std::time::Duration;

mod common;
use common::{get_with_token as get, TempDir};
use provis::server::client::WsClient;
use provis::server::{Project, Server, ServerConfig};
use provis::session::Role;
use serde_json::{json, Value};

const ROOM: &str = r#"#VRML V2.0 utf8
DEF Room Transform { children [
  DEF Floor Shape { geometry Box { size 6 0.1 6 } }
] }
DEF Lamp Transform { translation 0 2.5 0 children [ DEF Bulb PointLight { intensity 1 } ] }
DEF Chair Transform { children [ DEF Seat Shape { geometry Box { size 0.4 0.4 0.4 } } ] }
"#;

const WAIT: Duration = Duration::from_secs(120);

fn room() -> anyhow::Result<scene::Scene> {
    let world = vrml97::load_str("room.wrl", ROOM, &Default::default())?;
    Ok(scene::vrml::from_world(&world, None, &Default::default())?)
}

fn move_to(object: &str, x: f32) -> Value {
    json!({"type": "move", "object": object, "transform": {
        "translation": [x, 0, 0], "rotation": [0, 0, 0, 1], "scale": [1, 1, 1],
        "scale_orientation": [0, 0, 0, 1], "center": [0, 0, 0]}})
}

/// The next event of revision `revision`.
async fn event_at(c: &mut WsClient, revision: u64) -> Value {
    c.recv_until(WAIT, |m| {
        m["type"] == "event" && m["event"]["revision"].as_u64() == Some(revision)
    })
    .await
    .unwrap_or_else(|e| panic!("no event {revision}: {e:#}"))["event"]
        .clone()
}

/// Sends an order and waits for its `accepted` revision.
async fn accepted(c: &mut WsClient, id: u64, order: Value) -> u64 {
    c.order(id, order.clone()).await.expect("sent");
    let m = c
        .recv_until(WAIT, |m| {
            m["id"] == id && (m["type"] == "accepted" || m["type"] == "error")
        })
        .await
        .expect("a reply");
    assert_eq!(m["type"], "accepted", "{order}: {m}");
    m["revision"].as_u64().expect("revision")
}

/// Sends an order and returns its `error` reply.
async fn refused(c: &mut WsClient, id: u64, order: Value) -> Value {
    c.order(id, order.clone()).await.expect("sent");
    let m = c
        .recv_until(WAIT, |m| {
            m["id"] == id && (m["type"] == "accepted" || m["type"] == "error")
        })
        .await
        .expect("a reply");
    assert_eq!(m["type"], "error", "{order}: {m}");
    m
}

fn names(snapshot: &Value) -> Vec<String> {
    snapshot["objects"]
        .as_array()
        .expect("objects")
        .iter()
        .map(|o| o["name"].as_str().unwrap_or("").to_string())
        .collect()
}

fn mesh_names(body: &str) -> Vec<String> {
    let mesh: Value = serde_json::from_str(body).expect("JSON");
    mesh["objects"]
        .as_array()
        .expect("objects")
        .iter()
        .map(|o| o["name"].as_str().unwrap_or("").to_string())
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn what_a_see_rule_hides_from_bob_he_never_gets() {
    let dir = TempDir::new("see-bob");
    let data = dir.0.join("data");
    let mut store = provis::store::Store::open(&data).expect("store");
    let (_, ada_token) = store.add_user("Ada", Role::Admin).expect("Ada");
    let (_, ana_token) = store.add_user("Ana", Role::Designer).expect("Ana");
    let (_, bob_token) = store.add_user("Bob", Role::Designer).expect("Bob");
    drop(store);
    let mut config = ServerConfig {
        addr: "127.0.0.1:0".parse().unwrap(),
        ..ServerConfig::default()
    };
    config.lighting.settings.accuracy = 0.2;
    let project = Project::open(&data, "room", 50, room).expect("the project opens");
    let server = Server::start_project(project, config)
        .await
        .expect("the server starts");
    let addr = server.local_addr();
    let base = format!("http://{addr}");

    let (mut ada, _) = WsClient::join_with_token(addr, "Ada", "admin", &ada_token)
        .await
        .expect("Ada joins");
    let (mut ana, ana_welcome) = WsClient::join_with_token(addr, "Ana", "designer", &ana_token)
        .await
        .expect("Ana joins");
    let (mut bob, welcome) = WsClient::join_with_token(addr, "Bob", "designer", &bob_token)
        .await
        .expect("Bob joins");
    assert!(names(&welcome["snapshot"]).contains(&"Chair".to_string()));
    let epoch = welcome["epoch"].as_str().expect("epoch").to_string();

    // The chair's texture, lit before it is hidden (before Ana joined, or after).
    let seat_version = match ana_welcome["snapshot"]["textures"]["Seat"].as_u64() {
        Some(version) => version,
        None => ana
            .recv_until(WAIT, |m| {
                m["type"] == "event"
                    && m["event"]["body"]["type"] == "texture"
                    && m["event"]["body"]["name"] == "Seat"
            })
            .await
            .expect("the seat is lit")["event"]["body"]["version"]
            .as_u64()
            .expect("version"),
    };

    // Ada hides the chair from all but Ana.
    let protect = json!({"type": "protect", "object": "Chair",
        "profile": {"see": {"users": ["Ana"]}}});
    let revision = accepted(&mut ada, 1, protect).await;
    let seen = event_at(&mut ana, revision).await;
    assert_eq!(seen["body"]["type"], "protected", "{seen}");
    assert_eq!(seen["body"]["profile"]["see"]["users"], json!(["Ana"]));
    let seen = event_at(&mut bob, revision).await;
    assert_eq!(seen["body"]["type"], "applied", "{seen}");
    assert_eq!(seen["body"]["verb"], "protect");
    assert_eq!(
        seen["body"]["batch"],
        json!([{"Remove": {"object": "Chair"}}]),
        "Bob's copy loses the chair"
    );
    assert_eq!(seen["body"]["changes"]["removed"], json!(["Chair", "Seat"]));

    // Ana moves it: Bob's event keeps the revision, without the move.
    let moved = accepted(&mut ana, 2, move_to("Chair", 1.5)).await;
    let seen = event_at(&mut bob, moved).await;
    assert_eq!(seen["body"]["type"], "applied");
    assert_eq!(seen["body"]["batch"], json!([]), "{seen}");
    assert_eq!(seen["body"]["changes"]["changed"], json!([]));
    let seen = event_at(&mut ada, moved).await;
    assert_eq!(seen["body"]["batch"][0]["SetTransform"]["object"], "Chair");
    // Her lease on it: only the revision moves for Bob.
    let leased = accepted(&mut ana, 3, json!({"type": "acquire", "object": "Chair"})).await;
    let seen = event_at(&mut bob, leased).await;
    assert_eq!(seen["body"], json!({"type": "hidden"}));
    let released = accepted(&mut ana, 4, json!({"type": "release", "object": "Chair"})).await;
    assert_eq!(event_at(&mut bob, released).await["body"]["type"], "hidden");

    // Bob's orders on it: as on an unknown object.
    for (k, order) in [
        move_to("Chair", 3.0),
        json!({"type": "acquire", "object": "Seat"}),
        json!({"type": "remove", "object": "Chair"}),
        json!({"type": "set-material", "target": "Seat", "patch": {"reflectance": [0.5, 0.5, 0.5]}}),
    ]
    .into_iter()
    .enumerate()
    {
        let hidden = refused(&mut bob, 10 + k as u64, order.clone()).await;
        let text = order.to_string();
        let unknown: Value = serde_json::from_str(
            &text
                .replace("\"Chair\"", "\"Nope\"")
                .replace("\"Seat\"", "\"Nope\""),
        )
        .unwrap();
        let unknown = refused(&mut bob, 20 + k as u64, unknown).await;
        assert_eq!(hidden["code"], "unknown-object", "{hidden}");
        assert_eq!(hidden["code"], unknown["code"]);
        let name = if text.contains("Seat") { "Seat" } else { "Chair" };
        assert_eq!(
            hidden["reason"].as_str().unwrap(),
            unknown["reason"].as_str().unwrap().replace("Nope", name)
        );
    }

    // HTTP: the mesh, the texture, the history and the past revisions.
    let (status, scene) = get(&format!("{base}/api/scene"), &bob_token).await;
    assert_eq!(status, 200);
    let bob_mesh = mesh_names(&scene);
    assert!(bob_mesh.contains(&"Floor".to_string()), "{bob_mesh:?}");
    assert!(!bob_mesh.contains(&"Seat".to_string()), "{bob_mesh:?}");
    for token in [&ana_token, &ada_token] {
        let (_, scene) = get(&format!("{base}/api/scene"), token).await;
        assert!(mesh_names(&scene).contains(&"Seat".to_string()));
    }
    let texture = format!("{base}/textures/Seat/{seat_version}");
    let (status, refusal) = get(&texture, &bob_token).await;
    assert_eq!(status, 404, "{refusal}");
    let (_, unknown) = get(&format!("{base}/textures/Nope/{seat_version}"), &bob_token).await;
    assert_eq!(
        refusal,
        unknown.replace("Nope", "Seat"),
        "as for an unknown name"
    );
    assert_eq!(get(&texture, &ana_token).await.0, 200);
    let (_, rows) = get(&format!("{base}/api/history"), &bob_token).await;
    let rows: Value = serde_json::from_str(&rows).expect("JSON");
    assert_eq!(rows[0]["revision"], moved);
    assert_eq!(
        rows[0]["targets"],
        json!([]),
        "Bob's history names no chair"
    );
    let (_, rows) = get(&format!("{base}/api/history"), &ana_token).await;
    let rows: Value = serde_json::from_str(&rows).expect("JSON");
    assert_eq!(rows[0]["targets"], json!(["Chair"]));
    let (status, then) = get(&format!("{base}/api/revisions/0.wrl"), &bob_token).await;
    assert_eq!(status, 200);
    assert!(
        then.contains("DEF Floor") && !then.contains("Chair"),
        "{then}"
    );
    let (_, then) = get(&format!("{base}/api/revisions/0.wrl"), &ana_token).await;
    assert!(then.contains("DEF Chair"), "{then}");

    // Bob drops and resumes: what he missed comes as he may see it.
    // (Bob applied every event up to `released`; resuming there, the later texture
    // events come again, which a client may apply twice.)
    drop(bob);
    let again = accepted(&mut ana, 5, move_to("Chair", 2.0)).await;
    let mut bob = WsClient::connect(addr).await.expect("connects");
    bob.send_json(
        &json!({"type": "hello", "v": 1, "name": "Bob", "token": bob_token,
        "resume": {"epoch": epoch, "revision": released}}),
    )
    .await
    .expect("sent");
    let welcome = bob.recv_type("welcome", WAIT).await.expect("welcome");
    assert_eq!(welcome["resumed"], true, "{welcome}");
    let seen = event_at(&mut bob, again).await;
    assert_eq!(seen["body"]["type"], "applied");
    assert_eq!(seen["body"]["batch"], json!([]), "{seen}");
    // A new welcome: a snapshot without the chair.
    let (_, welcome) = WsClient::join_with_token(addr, "Bob", "designer", &bob_token)
        .await
        .expect("Bob joins again");
    let snapshot = &welcome["snapshot"];
    let objects = names(snapshot);
    assert!(objects.contains(&"Floor".to_string()), "{objects:?}");
    assert!(!objects.contains(&"Chair".to_string()) && !objects.contains(&"Seat".to_string()));
    assert!(!snapshot["vrml"].as_str().unwrap().contains("Chair"));
    assert!(snapshot["textures"].get("Seat").is_none());
    assert!(snapshot["profiles"].get("Chair").is_none());
    let (_, welcome) = WsClient::join_with_token(addr, "Ana", "designer", &ana_token)
        .await
        .expect("Ana joins again");
    assert!(names(&welcome["snapshot"]).contains(&"Seat".to_string()));
    assert!(welcome["snapshot"]["textures"].get("Seat").is_some());

    // Shown again: Bob's copy gets it back, and he may move it.
    let shown = accepted(
        &mut ada,
        6,
        json!({"type": "protect", "object": "Chair", "profile": null}),
    )
    .await;
    let seen = event_at(&mut bob, shown).await;
    assert_eq!(seen["body"]["type"], "applied", "{seen}");
    let root = snapshot["objects"][0]["name"].clone();
    assert_eq!(
        snapshot["objects"][0]["parent"],
        Value::Null,
        "the root first"
    );
    assert_eq!(seen["body"]["batch"][0]["AddSubtree"]["parent"], root);
    assert_eq!(seen["body"]["changes"]["added"], json!(["Chair", "Seat"]));
    accepted(&mut bob, 30, move_to("Chair", 0.5)).await;
    server.stop().await;
}
