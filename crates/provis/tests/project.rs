//! Stored projects through a real server and the real command line: a restart loads the
//! lighting solution kept for the scene's revision instead of solving again; the history,
//! past revisions and exports of `provis history`, `provis projects` and `provis export`.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use provis::server::client::WsClient;
use provis::server::{Project, Server, ServerConfig};
use serde_json::{json, Value};

const ROOM: &str = r#"#VRML V2.0 utf8
DEF Room Transform { children [
  DEF Floor Shape { geometry Box { size 6 0.1 6 } }
  DEF Ceiling Transform { translation 0 3 0 children [ Shape { geometry Box { size 6 0.1 6 } } ] }
] }
DEF Lamp Transform { translation 0 2.5 0 children [ DEF Bulb PointLight { intensity 1 } ] }
DEF Chair Transform { children [ Shape { geometry Box { size 0.4 0.4 0.4 } } ] }
"#;

const WAIT: Duration = Duration::from_secs(120);

struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> TempDir {
        let dir = std::env::temp_dir().join(format!("provis-project-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("temp dir");
        TempDir(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn room() -> anyhow::Result<scene::Scene> {
    let world = vrml97::load_str("room.wrl", ROOM, &Default::default())?;
    Ok(scene::vrml::from_world(&world, None, &Default::default())?)
}

fn config() -> ServerConfig {
    let mut config = ServerConfig {
        addr: "127.0.0.1:0".parse().unwrap(),
        ..ServerConfig::default()
    };
    config.lighting.settings.accuracy = 0.2;
    config
}

async fn serve(data: &Path) -> Server {
    let project = Project::open(data, "room", 50, room).expect("the project opens");
    Server::start_project(project, config())
        .await
        .expect("the server starts")
}

/// A GET over a raw TCP connection (HTTP/1.0: the server closes after the body); the
/// body.
async fn http_get(url: &str) -> String {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let rest = url.strip_prefix("http://").expect("http URL");
    let (host, path) = rest.split_at(rest.find('/').expect("a path"));
    let mut stream = tokio::net::TcpStream::connect(host)
        .await
        .expect("connects");
    let request = format!("GET {path} HTTP/1.0\r\nHost: {host}\r\n\r\n");
    stream.write_all(request.as_bytes()).await.expect("sent");
    let mut response = String::new();
    stream.read_to_string(&mut response).await.expect("read");
    response
        .split_once("\r\n\r\n")
        .map_or(response.clone(), |(_, body)| body.to_string())
}

fn move_chair(x: f32) -> Value {
    json!({"type": "move", "object": "Chair", "transform": {
        "translation": [x, 0, 0], "rotation": [0, 0, 0, 1], "scale": [1, 1, 1],
        "scale_orientation": [0, 0, 0, 1], "center": [0, 0, 0]}})
}

/// Waits for a `lighting` message of state `converged` at scene revision ≥ `revision`.
async fn converged(c: &mut WsClient, revision: u64) -> Value {
    c.recv_until(WAIT, |m| {
        m["type"] == "lighting"
            && m["status"]["state"] == "converged"
            && m["status"]["scene_revision"].as_u64() >= Some(revision)
    })
    .await
    .expect("the lighting converges")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_restart_loads_the_kept_lighting_and_the_history_is_there() {
    let dir = TempDir::new("restart");
    let data = dir.0.join("data");

    // First run: the room is imported, lit, changed, lit again.
    let server = serve(&data).await;
    let (mut ana, welcome) = WsClient::join(server.local_addr(), "Ana", "designer")
        .await
        .expect("joins");
    assert_eq!(
        welcome["snapshot"]["revision"], 1,
        "a new project starts at 0"
    );
    let first = converged(&mut ana, 0).await;
    assert_ne!(first["status"]["message"], "loaded from the store");
    ana.order(1, move_chair(1.5)).await.expect("sent");
    let accepted = ana.recv_type("accepted", WAIT).await.expect("accepted");
    let revision = accepted["revision"].as_u64().expect("revision");
    let lit = converged(&mut ana, 1).await;
    let scene_revision = lit["status"]["scene_revision"]
        .as_u64()
        .expect("scene revision");
    ana.order(2, json!({"type": "chat", "text": "chair by the window"}))
        .await
        .expect("sent");
    let chat = ana.recv_type("accepted", WAIT).await.expect("accepted");
    // The solution is written right after the converged status, in the same slice of the
    // entity, which `stop` joins.
    drop(ana);
    server.stop().await;

    // Second run: the scene, the chat and the lighting come from the store.
    let server = serve(&data).await;
    let (mut bob, welcome) = WsClient::join(server.local_addr(), "Bob", "viewer")
        .await
        .expect("joins");
    let snapshot = &welcome["snapshot"];
    assert!(
        snapshot["revision"].as_u64() > chat["revision"].as_u64(),
        "revisions continue: {} after {}",
        snapshot["revision"],
        chat["revision"]
    );
    assert!(snapshot["vrml"]
        .as_str()
        .unwrap()
        .contains("translation 1.5 0 0"));
    assert_eq!(snapshot["chat"][0]["text"], "chair by the window");
    // The history and a past revision over HTTP.
    let base = format!("http://{}", server.local_addr());
    let rows = http_get(&format!("{base}/api/history")).await;
    let rows: Value = serde_json::from_str(&rows).expect("JSON");
    assert_eq!(rows[0]["verb"], "move");
    assert_eq!(rows[0]["revision"], revision);
    let then = http_get(&format!("{base}/api/revisions/0.wrl")).await;
    assert!(
        then.contains("DEF Chair") && !then.contains("translation 1.5 0 0"),
        "{then}"
    );
    let missing = http_get(&format!("{base}/api/revisions/99999.wrl")).await;
    assert!(missing.contains("has no revision"), "{missing}");
    let status = converged(&mut bob, scene_revision).await;
    assert_eq!(
        status["status"]["message"], "loaded from the store",
        "{status}"
    );
    assert_eq!(status["status"]["scene_revision"], scene_revision);
    drop(bob);
    server.stop().await;

    // The command line reads the same store.
    let history = common::provis(&[
        "history",
        "--data",
        data.to_str().unwrap(),
        "room",
        "--json",
    ]);
    assert!(history.status.success(), "{history:?}");
    let rows: Vec<Value> = String::from_utf8_lossy(&history.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("JSON"))
        .collect();
    assert_eq!(rows.len(), 1, "one scene change (the chat is not one)");
    assert_eq!(rows[0]["revision"], revision);
    assert_eq!(rows[0]["author"], "Ana");
    assert_eq!(rows[0]["verb"], "move");
    assert_eq!(rows[0]["targets"], json!(["Chair"]));

    let projects = common::provis(&["projects", "--data", data.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&projects.stdout);
    assert!(
        projects.status.success() && text.starts_with("room "),
        "{text}"
    );

    // Exports: now, and the import (revision 0); an unknown revision is an error.
    for (spec, x) in [("room", "1.5"), ("room@0", "")] {
        let out = dir.0.join("out.wrl");
        let run = common::provis(&[
            "export",
            "--data",
            data.to_str().unwrap(),
            spec,
            out.to_str().unwrap(),
        ]);
        assert!(run.status.success(), "{run:?}");
        let vrml = std::fs::read_to_string(&out).expect("exported");
        let moved = vrml.contains("translation 1.5 0 0");
        assert_eq!(moved, !x.is_empty(), "{spec}: {vrml}");
        let world = vrml97::load_str("out.wrl", &vrml, &Default::default()).expect("parses");
        let reread = scene::vrml::from_world(&world, None, &Default::default()).expect("imports");
        assert!(reread.find("Chair").is_some(), "{spec} reads back");
    }
    let bad = common::provis(&["export", "--data", data.to_str().unwrap(), "room@999", "-"]);
    assert_eq!(bad.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("has no revision 999"));
    let none = Command::new(env!("CARGO_BIN_EXE_provis"))
        .args(["history", "--data"])
        .arg(dir.0.join("nothing"))
        .arg("room")
        .output()
        .expect("runs");
    assert_eq!(none.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&none.stderr).contains("has no store"));
    assert!(
        !dir.0.join("nothing").exists(),
        "reading never creates a store"
    );
}
