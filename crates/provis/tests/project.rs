//! Stored projects through a real server and the real command line: a restart loads the
//! lighting solution kept for the scene's revision instead of solving again; the history,
//! past revisions and exports of `provis history`, `provis projects` and `provis export`.

mod common;
use common::{http, status, TempDir};

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use provis::server::client::WsClient;
use provis::server::{Project, Server, ServerConfig};
use provis::session::Role;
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

fn room() -> anyhow::Result<scene::Scene> {
    common::scene_of(ROOM)
}

fn config() -> ServerConfig {
    common::local_config(0.2)
}

async fn serve(data: &Path) -> Server {
    let project = Project::open(data, "room", 50, room).expect("the project opens");
    Server::start_project(project, config())
        .await
        .expect("the server starts")
}

/// The body of a GET with a Bearer token.
async fn http_get(url: &str, token: &str) -> String {
    let response = http("GET", url, &[format!("Authorization: Bearer {token}")], "").await;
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
    let accounts = common::AnaAndBob::new("project-restart");
    let (dir, data) = (&accounts.dir, accounts.data.clone());
    let (ana_token, bob_token) = (accounts.ana.clone(), accounts.bob.clone());

    // First run: the room is imported, lit, changed, lit again.
    let server = serve(&data).await;
    let (mut ana, welcome) =
        WsClient::join_with_token(server.local_addr(), "Ana", "designer", &ana_token)
            .await
            .expect("joins");
    // The scene starts at revision 0 (the session revision may have moved already, by the
    // lighting entity's textures if it converged before Ana came in).
    let snapshot = &welcome["snapshot"];
    assert_eq!(snapshot["scene_revision"], 0, "a new project starts at 0");
    assert_eq!(
        snapshot["users"].as_array().map(Vec::len),
        Some(1),
        "{snapshot}"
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
    let (mut bob, welcome) =
        WsClient::join_with_token(server.local_addr(), "Bob", "viewer", &bob_token)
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
    let rows = http_get(&format!("{base}/api/history"), &bob_token).await;
    let rows: Value = serde_json::from_str(&rows).expect("JSON");
    assert_eq!(rows[0]["verb"], "move");
    assert_eq!(rows[0]["revision"], revision);
    let then = http_get(&format!("{base}/api/revisions/0.wrl"), &bob_token).await;
    assert!(
        then.contains("DEF Chair") && !then.contains("translation 1.5 0 0"),
        "{then}"
    );
    let missing = http_get(&format!("{base}/api/revisions/99999.wrl"), &bob_token).await;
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

    // `provis import` adds a project beside the server's; a second import under the same
    // name is refused and changes nothing.
    let scene_file = dir.0.join("hall.wrl");
    std::fs::write(&scene_file, ROOM.replace("DEF Chair", "DEF Sofa")).expect("written");
    let rules_file = dir.0.join("hall-rules.toml");
    // `rules`: the project's own Expert rules (`--rules`), checked against the scene first.
    let import_with = |name: &str, rules: Option<&str>| {
        let mut args = vec![
            "import",
            "--data",
            data.to_str().unwrap(),
            scene_file.to_str().unwrap(),
            "--project",
            name,
        ];
        if let Some(rules) = rules {
            std::fs::write(&rules_file, rules).expect("written");
            args.extend(["--rules", rules_file.to_str().unwrap()]);
        }
        common::provis(&args)
    };
    let import = |name: &str| import_with(name, None);
    let run = import("hall");
    assert!(run.status.success(), "{run:?}");
    assert!(String::from_utf8_lossy(&run.stderr).contains("/p/hall/"));
    let again = import("room");
    assert_eq!(again.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&again.stderr).contains("has a project 'room' already"),
        "{again:?}"
    );
    assert_eq!(import("a b").status.code(), Some(1), "not a project name");
    let chair = "[[power-budget.room]]\nobject = \"Chair\"\nlimit_w = 1\n";
    let refused = import_with("lobby", Some(chair));
    assert_eq!(refused.status.code(), Some(1), "{refused:?}");
    let why = String::from_utf8_lossy(&refused.stderr);
    assert!(
        why.contains("hall-rules.toml") && why.contains("\"Chair\""),
        "{why}"
    );
    let refused = import_with("lobby", Some("[power-budget]\nlimit = 1\n"));
    assert!(
        String::from_utf8_lossy(&refused.stderr).contains("hall-rules.toml:2:"),
        "{refused:?}"
    );
    let kept = "[power-budget]\nlimit_w = 150\n";
    let run = import_with("lobby", Some(kept));
    assert!(run.status.success(), "{run:?}");
    {
        let store = provis::store::Store::open(&data).expect("store");
        let lobby = store.project("lobby").expect("reads").expect("imported").id;
        let rules = store.rules(lobby).expect("reads").expect("kept");
        assert_eq!((rules.version, rules.toml.as_str()), (1, kept));
        assert_eq!(rules.author, "provis import");
    }
    // `provis check --project` checks the stored scene with the project's own rules: the
    // power budget runs (no limit, no run, by default).
    let check = |project: &str| {
        common::provis(&[
            "check",
            "--project",
            project,
            "--data",
            data.to_str().unwrap(),
            "--json",
        ])
    };
    let run = check("lobby");
    // (The room's box stands half in the floor: a collision, exit 3.)
    assert_eq!(run.status.code(), Some(3), "{run:?}");
    let report = common::stdout_json(&run);
    assert_eq!(
        report["findings"][0]["objects"],
        json!(["Sofa", "Floor"]),
        "{report}"
    );
    assert!(
        report["passed"]
            .as_array()
            .unwrap()
            .contains(&json!("power-budget")),
        "{report}"
    );
    let run = check("hall");
    let report = common::stdout_json(&run);
    assert_eq!(report["skipped"][0]["rule"], "power-budget", "{report}");
    let run = check("nowhere");
    assert_eq!(run.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&run.stderr).contains("no project 'nowhere'"),
        "{run:?}"
    );
    let projects = common::provis(&["projects", "--data", data.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&projects.stdout);
    let names: Vec<&str> = text.lines().filter_map(|l| l.split(' ').next()).collect();
    assert_eq!(names, ["hall", "lobby", "room"], "{text}");
    assert!(text.lines().nth(2).unwrap().contains("revision"), "{text}");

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

/// Who is who on a server with accounts: credentials on HTTP and on the WebSocket, roles
/// from the store (asking for more gives no more), invitations used once with a safe
/// cookie, kicked and removed users kept out.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn only_the_stores_users_come_in_with_their_roles() {
    let dir = TempDir::new("project-identity");
    let data = dir.0.join("data");
    let mut store = provis::store::Store::open(&data).expect("store");
    let (_, admin) = store.add_user("Ada", Role::Admin).expect("Ada");
    let (_, viewer) = store.add_user("Vic", Role::Viewer).expect("Vic");
    let invitation = store
        .invite(Role::Participant, Some("room"), 3_600_000)
        .expect("invite");
    let server = serve(&data).await;
    let addr = server.local_addr();
    let base = format!("http://{addr}");

    // HTTP: 401 without a credential or with a forged one, 200 with a Bearer token.
    for headers in [
        vec![],
        vec![format!("Authorization: Bearer {}", "0".repeat(64))],
    ] {
        for route in [
            "/api/scene",
            "/api/lighting",
            "/api/history",
            "/textures/Floor/1",
            "/docs/x.html",
        ] {
            let r = http("GET", &format!("{base}{route}"), &headers, "").await;
            assert_eq!(status(&r), 401, "{route} {headers:?}: {r}");
            assert!(r.contains("WWW-Authenticate") || r.contains("www-authenticate"));
        }
    }
    let r = http(
        "GET",
        &format!("{base}/api/scene"),
        &[format!("Authorization: Bearer {viewer}")],
        "",
    )
    .await;
    assert_eq!(status(&r), 200, "{r}");
    // The viewer's own files are public (they hold no project data).
    assert_eq!(
        status(&http("GET", &format!("{base}/"), &[], "").await),
        200
    );

    // WebSocket: no token, a forged token: `unauthorized`, then closed.
    for hello in [
        json!({"type": "hello", "v": 1, "name": "Mallory", "role": "admin"}),
        json!({"type": "hello", "v": 1, "name": "Mallory", "token": "f".repeat(64)}),
    ] {
        let mut c = WsClient::connect(addr).await.expect("connects");
        c.send_json(&hello).await.expect("sent");
        let e = c.recv_type("error", WAIT).await.expect("an error");
        assert_eq!(e["code"], "unauthorized", "{e}");
        assert!(c.closed_within(Duration::from_secs(5)).await, "closed");
    }
    // A viewer asking for admin is a viewer, named by the account.
    let (mut vic, welcome) = WsClient::join_with_token(addr, "Someone Else", "admin", &viewer)
        .await
        .expect("joins");
    assert_eq!(welcome["role"], "viewer");
    let me = welcome["user"].clone();
    let avatar = welcome["snapshot"]["users"]
        .as_array()
        .unwrap()
        .iter()
        .find(|u| u["id"] == me)
        .expect("own avatar")
        .clone();
    assert_eq!(avatar["name"], "Vic");
    vic.order(1, move_chair(1.0)).await.expect("sent");
    let e = vic.recv_type("error", WAIT).await.expect("refused");
    assert_eq!(e["code"], "forbidden");
    // An admin may ask for less.
    let (_ada_low, welcome) = WsClient::join_with_token(addr, "Ada", "participant", &admin)
        .await
        .expect("joins");
    assert_eq!(welcome["role"], "participant");

    // The invitation: a form, then a session cookie (HttpOnly, SameSite=Strict), once.
    let link = format!("{base}/invite/{}", invitation.token);
    let form = http("GET", &link, &[], "").await;
    assert_eq!(status(&form), 200, "{form}");
    assert!(
        form.contains("participant") && form.contains("<form"),
        "{form}"
    );
    let signed = http(
        "POST",
        &link,
        &[
            "Content-Type: application/x-www-form-urlencoded".into(),
            format!("Origin: {base}"),
        ],
        "name=Pat",
    )
    .await;
    assert_eq!(status(&signed), 303, "{signed}");
    let cookie_line = signed
        .lines()
        .find(|l| l.to_ascii_lowercase().starts_with("set-cookie:"))
        .expect("a cookie");
    for flag in ["HttpOnly", "SameSite=Strict", "Path=/"] {
        assert!(cookie_line.contains(flag), "{flag} in {cookie_line}");
    }
    let cookie = cookie_line
        .split_once(':')
        .unwrap()
        .1
        .trim()
        .split(';')
        .next()
        .unwrap()
        .to_string();
    assert!(cookie.starts_with("provis_session="));
    let r = http(
        "GET",
        &format!("{base}/api/scene"),
        &[format!("Cookie: {cookie}")],
        "",
    )
    .await;
    assert_eq!(status(&r), 200, "the cookie opens the data routes");
    let again = http(
        "POST",
        &link,
        &["Content-Type: application/x-www-form-urlencoded".into()],
        "name=Pat2",
    )
    .await;
    assert_eq!(status(&again), 410, "used once: {again}");
    // The cookie on the WebSocket upgrade: a participant on this project, named Pat.
    let mut pat = WsClient::connect_with(addr, &[("Cookie", cookie.as_str())])
        .await
        .expect("connects");
    pat.send_json(&json!({"type": "hello", "v": 1, "name": "x"}))
        .await
        .expect("sent");
    let welcome = pat.recv_type("welcome", WAIT).await.expect("welcome");
    assert_eq!(welcome["role"], "participant");
    let pat_id = welcome["user"].clone();
    pat.order(1, move_chair(0.5)).await.expect("sent");
    let ok = pat.recv_until(WAIT, |m| m["id"] == 1).await.expect("reply");
    assert_eq!(
        ok["type"], "accepted",
        "a participant moves furniture: {ok}"
    );

    // A kicked account cannot come back (until the server restarts).
    let (mut ada, _) = WsClient::join_with_token(addr, "Ada", "admin", &admin)
        .await
        .expect("joins");
    ada.order(1, json!({"type": "kick", "user": pat_id}))
        .await
        .expect("sent");
    let ok = ada.recv_until(WAIT, |m| m["id"] == 1).await.expect("reply");
    assert_eq!(ok["type"], "accepted", "{ok}");
    assert!(pat.closed_within(Duration::from_secs(5)).await);
    let mut back = WsClient::connect_with(addr, &[("Cookie", cookie.as_str())])
        .await
        .expect("connects");
    back.send_json(&json!({"type": "hello", "v": 1, "name": "Pat"}))
        .await
        .expect("sent");
    let e = back.recv_type("error", WAIT).await.expect("refused");
    assert_eq!(e["code"], "forbidden", "{e}");

    // An admin restores the imported scene (revision 0) as a new change, kept by the store.
    ada.order(2, json!({"type": "restore", "revision": 0}))
        .await
        .expect("sent");
    let ok = ada.recv_until(WAIT, |m| m["id"] == 2).await.expect("reply");
    assert_eq!(ok["type"], "accepted", "{ok}");
    ada.order(3, json!({"type": "restore", "revision": 99_999}))
        .await
        .expect("sent");
    let e = ada.recv_until(WAIT, |m| m["id"] == 3).await.expect("reply");
    assert_eq!(e["code"], "invalid", "{e}");
    let (_, welcome) = WsClient::join_with_token(addr, "Ada", "admin", &admin)
        .await
        .expect("joins");
    let vrml = welcome["snapshot"]["vrml"].as_str().unwrap();
    assert!(
        vrml.contains("DEF Chair") && !vrml.contains("translation 0.5 0 0"),
        "{vrml}"
    );
    let history = http_get(&format!("{base}/api/history"), &admin).await;
    let history: Value = serde_json::from_str(&history).expect("JSON");
    assert_eq!(history[0]["verb"], "restore");
    assert_eq!(history[0]["author"], "Ada");

    // A removed user is out within the cache's 5 s.
    let mut store = provis::store::Store::open(&data).expect("store");
    store.remove_user("Vic").expect("removed");
    tokio::time::sleep(Duration::from_millis(5_200)).await;
    let r = http(
        "GET",
        &format!("{base}/api/scene"),
        &[format!("Authorization: Bearer {viewer}")],
        "",
    )
    .await;
    assert_eq!(status(&r), 401, "removed: {r}");
    drop(vic);
    server.stop().await;
}

/// A second project for the store: the room with a sofa instead of the chair.
fn hall() -> scene::Scene {
    let text = ROOM.replace("DEF Chair", "DEF Sofa");
    let world = vrml97::load_str("hall.wrl", &text, &Default::default()).expect("hall");
    scene::vrml::from_world(&world, None, &Default::default()).expect("hall scene")
}

fn move_sofa(x: f32) -> Value {
    let mut order = move_chair(x);
    order["object"] = json!("Sofa");
    order
}

/// Several projects on one server (issue #23): the store's others at `/p/NAME/`, each with
/// its own session, revisions, lighting and history; an account of one project finds no
/// other; a restart serves them all again as they were.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn one_server_serves_every_project_of_its_store() {
    let dir = TempDir::new("project-projects");
    let data = dir.0.join("data");
    let mut store = provis::store::Store::open(&data).expect("store");
    store.create_project("hall", &hall()).expect("hall");
    let (_, ada) = store.add_user("Ada", Role::Admin).expect("Ada");
    let (_, hal) = store
        .add_user_on("Hal", Role::Participant, Some("hall"))
        .expect("Hal");
    drop(store);
    let server = serve(&data).await; // the default project: room
    let addr = server.local_addr();
    let base = format!("http://{addr}");
    let get = |path: &str, token: &str| {
        let url = format!("{base}{path}");
        let header = format!("Authorization: Bearer {token}");
        async move { http("GET", &url, &[header], "").await }
    };

    // The list: every project for Ada, only the hall for Hal, 401 without a credential.
    let list: Value =
        serde_json::from_str(&http_get(&format!("{base}/api/projects"), &ada).await).expect("JSON");
    let names: Vec<&str> = list
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["hall", "room"], "{list}");
    assert_eq!(list[1]["default"], true);
    assert_eq!(list[0]["url"], "/p/hall/");
    let list: Value =
        serde_json::from_str(&http_get(&format!("{base}/api/projects"), &hal).await).expect("JSON");
    assert_eq!(list.as_array().unwrap().len(), 1, "{list}");
    assert_eq!(list[0]["name"], "hall");
    assert_eq!(list[0]["role"], "participant");
    assert_eq!(
        status(&http("GET", &format!("{base}/api/projects"), &[], "").await),
        401
    );

    // The viewer's page under the prefix, and the slash it needs.
    let r = http("GET", &format!("{base}/p/hall"), &[], "").await;
    assert_eq!(status(&r), 308, "{r}");
    assert!(r.to_ascii_lowercase().contains("location: /p/hall/"), "{r}");
    let r = http("GET", &format!("{base}/p/hall/"), &[], "").await;
    assert_eq!(status(&r), 200, "{r}");
    assert!(
        r.contains("<html") || r.contains("<!doctype"),
        "the viewer's page"
    );

    // Each project's scene under its prefix; the default one also at the root.
    let r = get("/p/hall/api/scene", &ada).await;
    assert_eq!(status(&r), 200, "{r}");
    assert!(
        r.contains("Sofa") && !r.contains("Chair"),
        "the hall's scene"
    );
    let r = get("/api/scene", &ada).await;
    assert!(
        r.contains("Chair") && !r.contains("Sofa"),
        "the room's scene"
    );
    assert!(get("/p/room/api/scene", &ada).await.contains("Chair"));
    // Hal has no room; unknown and malformed names are not found either.
    for path in ["/api/scene", "/p/room/api/scene", "/p/room/api/history"] {
        assert_eq!(status(&get(path, &hal).await), 404, "{path} for Hal");
    }
    for path in [
        "/p/nope/api/scene",
        "/p/a%20b/api/scene",
        "/p/%zz/api/scene",
    ] {
        assert_eq!(status(&get(path, &ada).await), 404, "{path}");
    }
    assert_eq!(status(&get("/p/hall/api/scene", &hal).await), 200);

    // WebSocket: Hal joins the hall as a participant; the room lets him not in; a project
    // the server does not have is refused before the upgrade.
    let hall_ws = format!("ws://{addr}/p/hall/ws");
    let (mut hal_ws, welcome) = WsClient::join_url(&hall_ws, "Hal", "admin", &hal)
        .await
        .expect("Hal joins the hall");
    assert_eq!(welcome["role"], "participant");
    let vrml = welcome["snapshot"]["vrml"].as_str().unwrap();
    assert!(vrml.contains("DEF Sofa") && !vrml.contains("DEF Chair"));
    let mut out = WsClient::connect(addr).await.expect("connects");
    out.send_json(&json!({"type": "hello", "v": 1, "name": "Hal", "token": hal}))
        .await
        .expect("sent");
    let e = out.recv_type("error", WAIT).await.expect("refused");
    assert_eq!(e["code"], "unauthorized", "{e}");
    assert!(
        WsClient::connect_url(&format!("ws://{addr}/p/nope/ws"), &[])
            .await
            .is_err()
    );

    // Revisions, sessions and lighting are each project's own.
    let (mut ada_room, _) = WsClient::join_with_token(addr, "Ada", "admin", &ada)
        .await
        .expect("Ada joins the room");
    ada_room.order(1, move_chair(0.5)).await.expect("sent");
    let ok = ada_room
        .recv_until(WAIT, |m| m["id"] == 1)
        .await
        .expect("reply");
    assert_eq!(ok["type"], "accepted", "{ok}");
    hal_ws.order(1, move_sofa(1.5)).await.expect("sent");
    let ok = hal_ws
        .recv_until(WAIT, |m| m["id"] == 1)
        .await
        .expect("reply");
    let moved = ok["revision"].as_u64().expect("a revision");
    assert_eq!(ok["type"], "accepted", "{ok}");
    let lit = hal_ws
        .recv_until(WAIT, |m| {
            let text = m.to_string();
            assert!(
                !text.contains("Chair") && !text.contains("Ada"),
                "a room event in the hall: {text}"
            );
            m["type"] == "lighting"
                && m["status"]["state"] == "converged"
                && m["status"]["scene_revision"].as_u64() >= Some(1)
        })
        .await
        .expect("the hall's lighting converges");
    let lit_revision = lit["status"]["scene_revision"].clone();
    let lit: Value =
        serde_json::from_str(&http_get(&format!("{base}/p/hall/api/lighting"), &hal).await)
            .expect("JSON");
    assert_eq!(lit["scene_revision"], lit_revision, "{lit}");
    // Nothing of the hall reached the room's client.
    while let Ok(m) = ada_room.recv(Duration::from_millis(300)).await {
        assert!(
            !m.to_string().contains("Sofa") && !m.to_string().contains("Hal"),
            "a hall event in the room: {m}"
        );
    }
    let history: Value =
        serde_json::from_str(&http_get(&format!("{base}/p/hall/api/history"), &ada).await)
            .expect("JSON");
    assert_eq!(history.as_array().unwrap().len(), 1, "{history}");
    assert_eq!(history[0]["author"], "Hal");
    assert_eq!(history[0]["targets"][0], "Sofa");
    drop((hal_ws, ada_room, out));
    server.stop().await;

    // After a restart both are served as they were left.
    let server = serve(&data).await;
    let addr = server.local_addr();
    let (_, welcome) = WsClient::join_url(
        &format!("ws://{addr}/p/hall/ws"),
        "Hal",
        "participant",
        &hal,
    )
    .await
    .expect("Hal joins again");
    let vrml = welcome["snapshot"]["vrml"].as_str().unwrap();
    assert!(
        vrml.contains("translation 1.5 0 0"),
        "the sofa where Hal left it: {vrml}"
    );
    assert!(
        welcome["snapshot"]["revision"].as_u64() > Some(moved),
        "the hall's revisions continue: {}",
        welcome["snapshot"]["revision"]
    );
    server.stop().await;
}

/// `provis serve --data DIR` without a scene serves the store's project (here its only
/// one, not the bundled example), and names the others with their URLs.
#[test]
fn serve_without_a_scene_serves_the_stores_projects() {
    use std::io::{BufRead, BufReader};
    use std::process::Stdio;
    let dir = TempDir::new("project-noscene");
    let data = dir.0.join("data");
    let mut store = provis::store::Store::open(&data).expect("store");
    store.create_project("hall", &hall()).expect("hall");
    store.create_project("annex", &hall()).expect("annex");
    drop(store);
    let mut child = Command::new(env!("CARGO_BIN_EXE_provis"))
        .args([
            "serve",
            "--addr",
            "127.0.0.1:0",
            "--accuracy",
            "0.5",
            "--open",
        ])
        .arg("--data")
        .arg(&data)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("provis serve starts");
    let stdout = child.stdout.take().expect("stdout");
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let first = rx.recv_timeout(Duration::from_secs(60));
    let second = rx.recv_timeout(Duration::from_secs(10));
    let _ = child.kill();
    let _ = child.wait();
    let first = first.expect("the server says where it is");
    assert!(
        first.starts_with("Provis session on project 'annex': http://127.0.0.1:"),
        "{first}"
    );
    let second = second.expect("the other project");
    assert!(
        second.contains("also project 'hall'") && second.contains("/p/hall/"),
        "{second}"
    );
    let store = provis::store::Store::open(&data).expect("store");
    let names: Vec<String> = store
        .projects()
        .expect("projects")
        .into_iter()
        .map(|p| p.name)
        .collect();
    assert_eq!(names, ["annex", "hall"], "the example was not imported");
}
