//! Mechanical links over the wire, with a real server and real WebSocket clients: Ana
//! attaches the lamp to the desk and opens the door; Bob, a viewer, receives both as
//! `applied` events and may do neither; after a restart of the stored project the links,
//! the door's angle and the nesting are still there.

mod common;

use std::path::Path;
use std::time::Duration;

use provis::server::client::WsClient;
use provis::server::{Project, Server, ServerConfig};
use serde_json::{json, Value};

const ROOM: &str = r#"#VRML V2.0 utf8
DEF Room Transform { children [
  DEF Floor Shape { geometry Box { size 6 0.1 6 } }
  DEF Desk Transform { translation 1 0 0 children [
    DEF DeskTop Transform { translation 0 0.72 0 children [ Shape { geometry Box { size 1.6 0.05 0.8 } } ] }
  ] }
  DEF Lamp Transform { translation 1.2 0.75 0.1 children [ Shape { geometry Box { size 0.1 0.4 0.1 } } ] }
  DEF Door Transform { translation -2 0 -2.9 children [
    DEF DoorLeaf Transform {
      translation -0.44 0 0
      children [
        WorldInfo { info [ "provis:joint=hinge" "provis:joint-axis=0 1 0" "provis:joint-limits=0 90" ] }
        Transform { translation 0.44 1 0 children [ Shape { geometry Box { size 0.88 2 0.04 } } ] }
      ]
    }
  ] }
] }
DEF Sun DirectionalLight { direction 0 -1 0 intensity 0.5 }
"#;

const WAIT: Duration = Duration::from_secs(60);

fn room() -> anyhow::Result<scene::Scene> {
    let world = vrml97::load_str("room.wrl", ROOM, &Default::default())?;
    Ok(scene::vrml::from_world(&world, None, &Default::default())?)
}

async fn serve(data: &Path) -> Server {
    let mut config = ServerConfig {
        addr: "127.0.0.1:0".parse().unwrap(),
        ..ServerConfig::default()
    };
    config.lighting.settings.accuracy = 0.3;
    let project = Project::open(data, "room", 50, room).expect("the project opens");
    Server::start_project(project, config)
        .await
        .expect("the server starts")
}

fn object<'a>(snapshot: &'a Value, name: &str) -> &'a Value {
    snapshot["objects"]
        .as_array()
        .and_then(|o| o.iter().find(|o| o["name"] == name))
        .unwrap_or_else(|| panic!("no {name} in {snapshot}"))
}

/// Bob's next `applied` event.
async fn applied(c: &mut WsClient) -> Value {
    c.recv_until(WAIT, |m| m["event"]["body"]["type"] == "applied")
        .await
        .expect("an applied event")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn attach_and_set_joint_over_the_wire_and_after_a_restart() {
    let accounts = common::AnaAndBob::new("joints-wire");
    let (data, ana_token, bob_token) = (
        accounts.data.clone(),
        accounts.ana.clone(),
        accounts.bob.clone(),
    );

    let server = serve(&data).await;
    let addr = server.local_addr();
    let (mut ana, welcome) = WsClient::join_with_token(addr, "Ana", "designer", &ana_token)
        .await
        .expect("Ana joins");
    // The welcome's objects carry the door leaf's joint.
    let leaf = object(&welcome["snapshot"], "DoorLeaf");
    assert_eq!(leaf["joint"]["kind"], "hinge", "{leaf}");
    assert_eq!(leaf["joint"]["axis"], json!([0.0, 1.0, 0.0]));
    assert_eq!(leaf["joint"]["limits"], json!([0.0, 90.0]));
    assert_eq!(leaf["joint"]["value"], 0.0);
    assert!(object(&welcome["snapshot"], "Lamp").get("joint").is_none());
    let (mut bob, _) = WsClient::join_with_token(addr, "Bob", "viewer", &bob_token)
        .await
        .expect("Bob joins");

    // Ana attaches the lamp to the desk (no anchors: a fixed link, the lamp stays put).
    ana.order(1, json!({"type": "attach", "object": "Lamp", "to": "Desk"}))
        .await
        .expect("sent");
    let accepted = ana.recv_type("accepted", WAIT).await.expect("accepted");
    assert_eq!(accepted["id"], 1, "{accepted}");
    let event = applied(&mut bob).await;
    let body = &event["event"]["body"];
    assert_eq!(body["verb"], "attach", "{body}");
    let reparent = &body["batch"][0]["Reparent"];
    assert_eq!(reparent["object"], "Lamp", "{body}");
    assert_eq!(reparent["parent"], "Desk");
    // World (1.2, 0.75, 0.1) under the desk at (1, 0, 0).
    let t = reparent["transform"]["translation"].as_array().unwrap();
    let x = t[0].as_f64().unwrap();
    assert!((x - 0.2).abs() < 1e-5, "{t:?}");
    assert_eq!(body["batch"][1]["SetJoint"]["joint"]["kind"], "fixed");
    assert_eq!(body["changes"]["changed"], json!(["Lamp"]));

    // Ana opens the door; beyond the hinge's limit she is refused.
    ana.order(
        2,
        json!({"type": "set-joint", "object": "DoorLeaf", "value": 90}),
    )
    .await
    .expect("sent");
    ana.recv_type("accepted", WAIT).await.expect("accepted");
    let event = applied(&mut bob).await;
    let body = &event["event"]["body"];
    assert_eq!(body["verb"], "set-joint", "{body}");
    assert!(body["batch"][0]["SetTransform"].is_object(), "{body}");
    assert_eq!(body["batch"][1]["SetJoint"]["joint"]["value"], 90.0);
    ana.order(
        3,
        json!({"type": "set-joint", "object": "DoorLeaf", "value": 91}),
    )
    .await
    .expect("sent");
    let e = ana.recv_type("error", WAIT).await.expect("refused");
    assert_eq!(e["code"], "invalid", "{e}");
    assert!(
        e["reason"].as_str().unwrap_or_default().contains("[0, 90]"),
        "{e}"
    );

    // Bob, a viewer, may do neither.
    for (k, order) in [
        json!({"type": "set-joint", "object": "DoorLeaf", "value": 10}),
        json!({"type": "detach", "object": "Lamp"}),
    ]
    .into_iter()
    .enumerate()
    {
        bob.order(10 + k as u64, order).await.expect("sent");
        let e = bob.recv_type("error", WAIT).await.expect("refused");
        assert_eq!(e["code"], "forbidden", "{e}");
    }
    drop(ana);
    drop(bob);
    server.stop().await;

    // After a restart: the lamp is the desk's, attached; the door is open.
    let server = serve(&data).await;
    let (bob, welcome) =
        WsClient::join_with_token(server.local_addr(), "Bob", "viewer", &bob_token)
            .await
            .expect("Bob joins again");
    let snapshot = &welcome["snapshot"];
    let lamp = object(snapshot, "Lamp");
    assert_eq!(lamp["parent"], "Desk", "{lamp}");
    assert_eq!(lamp["joint"]["kind"], "fixed");
    let leaf = object(snapshot, "DoorLeaf");
    assert_eq!(leaf["joint"]["value"], 90.0, "{leaf}");
    let vrml = snapshot["vrml"].as_str().unwrap();
    assert!(vrml.contains("\"provis:joint-value=90\""), "{vrml}");
    // The VRML the viewer reads nests the lamp in the desk.
    let desk = vrml.find("DEF Desk Transform").expect("the desk");
    let lamp_at = vrml.find("DEF Lamp Transform").expect("the lamp");
    let door = vrml.find("DEF Door Transform").expect("the door");
    assert!(desk < lamp_at && lamp_at < door, "{vrml}");
    drop(bob);
    server.stop().await;
}
