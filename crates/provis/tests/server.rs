//! The session server end to end: a real `Server` bound to 127.0.0.1:0, real WebSocket
//! clients (tokio-tungstenite), real HTTP requests, the bundled office example and the
//! lighting entity solving it (coarse settings so the debug build is quick).

use std::path::{Path, PathBuf};
use std::time::Duration;

use provis::server::client::WsClient;
use provis::server::{Server, ServerConfig, DELTA_MAGIC, TEXTURE_MAGIC};
use serde_json::{json, Value};
use tokio::io::{AsyncReadExt, AsyncWriteExt};

const WAIT: Duration = Duration::from_secs(120);
const SHORT: Duration = Duration::from_secs(10);

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn office() -> scene::Scene {
    scene::load(&repo().join("examples/office.wrl")).expect("the office example loads")
}

fn config() -> ServerConfig {
    let mut config = ServerConfig {
        addr: "127.0.0.1:0".parse().unwrap(),
        ..ServerConfig::default()
    };
    config.lighting.settings.accuracy = 1e-2;
    config
}

async fn server() -> Server {
    Server::start(office(), config())
        .await
        .expect("server starts")
}

/// A move order of `object` to `translation` (the rest of the transform neutral).
fn move_to(object: &str, translation: [f32; 3], rotation: [f32; 4]) -> Value {
    json!({"type": "move", "object": object, "transform": {
        "translation": translation, "rotation": rotation, "scale": [1, 1, 1],
        "scale_orientation": [0, 0, 0, 1], "center": [0, 0, 0]}})
}

/// Waits for the `lighting` message saying the solution of `revision` (or later)
/// converged; returns the texture versions announced on the way (name → version).
async fn converged(c: &mut WsClient, revision: u64) -> (Value, Vec<(String, u64, Value)>) {
    let mut textures = Vec::new();
    loop {
        let m = c.recv(WAIT).await.expect("a message before convergence");
        let body = &m["event"]["body"];
        if m["type"] == "event" && body["type"] == "texture" {
            textures.push((
                body["name"].as_str().unwrap().to_string(),
                body["version"].as_u64().unwrap(),
                body["scene_revision"].clone(),
            ));
        }
        if m["type"] == "lighting"
            && m["status"]["scene_revision"].as_u64() >= Some(revision)
            && m["status"]["state"] == "converged"
        {
            return (m, textures);
        }
    }
}

async fn error_code(c: &mut WsClient) -> Value {
    let m = c.recv_type("error", SHORT).await.expect("an error reply");
    m["code"].clone()
}

async fn still_usable(c: &mut WsClient, id: u64) {
    c.send_json(&json!({"type": "ping", "id": id}))
        .await
        .unwrap();
    let pong = c
        .recv_type("pong", SHORT)
        .await
        .expect("pong after an error");
    assert_eq!(pong["id"], id);
}

/// A plain HTTP/1.1 GET: status, headers (lower-case names), body.
async fn get(addr: std::net::SocketAddr, path: &str) -> (u16, Vec<(String, String)>, Vec<u8>) {
    let mut s = tokio::net::TcpStream::connect(addr).await.unwrap();
    let request = format!("GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n");
    s.write_all(request.as_bytes()).await.unwrap();
    let mut raw = Vec::new();
    s.read_to_end(&mut raw).await.unwrap();
    let split = raw
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .expect("an HTTP head");
    let head = String::from_utf8_lossy(&raw[..split]).to_string();
    let mut body = raw[split + 4..].to_vec();
    let mut lines = head.lines();
    let status = lines
        .next()
        .unwrap()
        .split(' ')
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_ascii_lowercase(), v.trim().to_string()))
        .collect();
    if headers
        .iter()
        .any(|(k, v)| k == "transfer-encoding" && v == "chunked")
    {
        let mut out = Vec::new();
        let mut rest = &body[..];
        loop {
            let eol = rest.windows(2).position(|w| w == b"\r\n").unwrap();
            let n = usize::from_str_radix(std::str::from_utf8(&rest[..eol]).unwrap().trim(), 16)
                .unwrap();
            if n == 0 {
                break;
            }
            out.extend_from_slice(&rest[eol + 2..eol + 2 + n]);
            rest = &rest[eol + 2 + n + 2..];
        }
        body = out;
    }
    (status, headers, body)
}

fn header<'a>(headers: &'a [(String, String)], name: &str) -> Option<&'a str> {
    headers
        .iter()
        .find(|(k, _)| k == name)
        .map(|(_, v)| v.as_str())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn join_move_broadcast_and_revisions() {
    let server = server().await;
    let addr = server.local_addr();
    let (mut a, wa) = WsClient::join(addr, "Ana", "participant").await.unwrap();
    assert_eq!(wa["v"], 1);
    assert_eq!(wa["role"], "participant");
    let (mut b, wb) = WsClient::join(addr, "Bob", "participant").await.unwrap();
    let users: Vec<&str> = wb["snapshot"]["users"]
        .as_array()
        .unwrap()
        .iter()
        .map(|u| u["name"].as_str().unwrap())
        .collect();
    assert_eq!(users, ["Ana", "Bob"], "Bob's snapshot has both avatars");
    let joined = a
        .recv_until(SHORT, |m| m["event"]["body"]["type"] == "joined")
        .await
        .unwrap();
    assert_eq!(joined["event"]["body"]["avatar"]["name"], "Bob");
    let before = wb["snapshot"]["revision"].as_u64().unwrap();

    a.order(7, move_to("Chair1", [1.0, 0.0, 2.0], [0.0, 0.0, 0.0, 1.0]))
        .await
        .unwrap();
    let applied = b
        .recv_until(SHORT, |m| m["event"]["body"]["type"] == "applied")
        .await
        .unwrap();
    let body = &applied["event"]["body"];
    assert_eq!(body["by"], wa["user"]);
    assert_eq!(body["verb"], "move");
    assert_eq!(body["changes"]["changed"], json!(["Chair1"]));
    assert_eq!(body["scene_revision"], 1);
    let revision = applied["event"]["revision"].as_u64().unwrap();
    assert!(revision > before, "the move comes after the snapshot");
    let accepted = a.recv_type("accepted", SHORT).await.unwrap();
    assert_eq!(accepted["id"], 7);
    assert_eq!(accepted["revision"], revision);

    a.order(8, move_to("Chair1", [1.5, 0.0, 2.0], [0.0, 0.0, 0.0, 1.0]))
        .await
        .unwrap();
    let accepted = a.recv_type("accepted", SHORT).await.unwrap();
    // Later than the first move; texture events of the lighting entity may come between
    // the two moves (each takes a revision), so not necessarily the next one.
    let second = accepted["revision"].as_u64().unwrap();
    assert!(second > revision, "{second} after {revision}");
    let applied = b
        .recv_until(SHORT, |m| {
            m["event"]["body"]["type"] == "applied" && m["event"]["body"]["scene_revision"] == 2
        })
        .await
        .unwrap();
    assert_eq!(applied["event"]["revision"].as_u64(), Some(second));

    // The scene route follows the moves: Chair1's seat now sits around x = 1.5.
    let (status, headers, body) = get(addr, "/api/scene").await;
    assert_eq!(status, 200);
    assert_eq!(header(&headers, "content-type"), Some("application/json"));
    let mesh: Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(mesh["scene_revision"], 2);
    let seat = mesh["objects"]
        .as_array()
        .unwrap()
        .iter()
        .find(|o| o["name"] == "Chair1/Seat/Shape1")
        .expect("the seat is listed");
    let xs: Vec<f64> = seat["positions"]
        .as_array()
        .unwrap()
        .iter()
        .step_by(3)
        .map(|x| x.as_f64().unwrap())
        .collect();
    let mean = xs.iter().sum::<f64>() / xs.len() as f64;
    assert!(
        (mean - 1.5).abs() < 0.3,
        "seat centred near x = 1.5: {mean}"
    );
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn leases_conflict_and_release() {
    let server = server().await;
    let addr = server.local_addr();
    let (mut a, _) = WsClient::join(addr, "Ana", "participant").await.unwrap();
    let (mut b, _) = WsClient::join(addr, "Bob", "participant").await.unwrap();
    a.order(1, json!({"type": "acquire", "object": "DeskLamp"}))
        .await
        .unwrap();
    a.recv_type("accepted", SHORT).await.unwrap();
    let lease = b
        .recv_until(SHORT, |m| m["event"]["body"]["type"] == "lease-acquired")
        .await
        .unwrap();
    assert_eq!(lease["event"]["body"]["lease"]["holder_name"], "Ana");

    b.order(
        2,
        move_to("DeskLamp", [1.0, 0.75, 1.45], [0.0, 0.0, 0.0, 1.0]),
    )
    .await
    .unwrap();
    let e = b.recv_type("error", SHORT).await.unwrap();
    assert_eq!(e["code"], "leased");
    assert_eq!(e["id"], 2);
    assert!(e["reason"].as_str().unwrap().contains("Ana"), "{e}");
    // A lease covers ancestors and descendants: the lamp's stem is held too.
    b.order(3, json!({"type": "acquire", "object": "LampStem"}))
        .await
        .unwrap();
    assert_eq!(error_code(&mut b).await, "leased");
    b.order(4, json!({"type": "release", "object": "DeskLamp"}))
        .await
        .unwrap();
    assert_eq!(error_code(&mut b).await, "not-holder");

    a.order(5, json!({"type": "release", "object": "DeskLamp"}))
        .await
        .unwrap();
    a.recv_type("accepted", SHORT).await.unwrap();
    b.order(
        6,
        move_to("DeskLamp", [1.0, 0.75, 1.45], [0.0, 0.0, 0.0, 1.0]),
    )
    .await
    .unwrap();
    let ok = b.recv_type("accepted", SHORT).await.unwrap();
    assert_eq!(ok["id"], 6);

    // A lease ends when its holder disconnects.
    a.order(7, json!({"type": "acquire", "object": "Chair2"}))
        .await
        .unwrap();
    a.recv_type("accepted", SHORT).await.unwrap();
    drop(a);
    let released = b
        .recv_until(SHORT, |m| m["event"]["body"]["type"] == "lease-released")
        .await
        .unwrap();
    assert_eq!(released["event"]["body"]["reason"], "disconnected");
    assert_eq!(released["event"]["body"]["object"], "Chair2");
    let left = b
        .recv_until(SHORT, |m| m["event"]["body"]["type"] == "left")
        .await
        .unwrap();
    assert_eq!(left["event"]["body"]["reason"], "disconnected");
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn access_rights() {
    let server = server().await;
    let addr = server.local_addr();
    let (mut v, w) = WsClient::join(addr, "Vera", "viewer").await.unwrap();
    assert_eq!(w["role"], "viewer");
    v.order(1, move_to("Chair1", [1.0, 0.0, 2.0], [0.0, 0.0, 0.0, 1.0]))
        .await
        .unwrap();
    let e = v.recv_type("error", SHORT).await.unwrap();
    assert_eq!(
        (e["id"].clone(), e["code"].clone()),
        (json!(1), json!("forbidden"))
    );
    v.order(2, json!({"type": "acquire", "object": "Chair1"}))
        .await
        .unwrap();
    assert_eq!(error_code(&mut v).await, "forbidden");
    // A viewer may still chat.
    v.order(3, json!({"type": "chat", "text": "bonjour"}))
        .await
        .unwrap();
    assert_eq!(v.recv_type("accepted", SHORT).await.unwrap()["id"], 3);

    // A participant may not move structure.
    let (mut p, _) = WsClient::join(addr, "Paul", "participant").await.unwrap();
    p.order(
        4,
        move_to("NorthWall", [0.0, 0.0, 0.1], [0.0, 0.0, 0.0, 1.0]),
    )
    .await
    .unwrap();
    assert_eq!(error_code(&mut p).await, "forbidden");

    // The server grants at most designer (its default policy): admin is not given.
    let (_, w) = WsClient::join(addr, "Ada", "admin").await.unwrap();
    assert_eq!(w["role"], "designer");
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_messages_get_errors_and_the_connection_stays() {
    let server = server().await;
    let addr = server.local_addr();
    let mut c = WsClient::connect(addr).await.unwrap();
    // Before hello.
    c.order(1, json!({"type": "chat", "text": "hi"}))
        .await
        .unwrap();
    let e = c.recv_type("error", SHORT).await.unwrap();
    assert_eq!(
        (e["id"].clone(), e["code"].clone()),
        (json!(1), json!("not-joined"))
    );
    c.send_json(&json!({"type": "hello", "v": 1, "name": "Ana"}))
        .await
        .unwrap();
    let welcome = c.recv_type("welcome", SHORT).await.unwrap();
    assert_eq!(welcome["role"], "participant", "no role asked: participant");

    c.send_text("this is not JSON").await.unwrap();
    let e = c.recv_type("error", SHORT).await.unwrap();
    assert_eq!(e["code"], "malformed");
    assert_eq!(e["id"], Value::Null);
    still_usable(&mut c, 10).await;

    c.send_text(r#"{"type":"dance","id":3}"#).await.unwrap();
    assert_eq!(error_code(&mut c).await, "malformed");
    still_usable(&mut c, 11).await;

    c.send_text(r#"{"type":"order","id":4,"order":{"type":"move","object":"Chair1"}}"#)
        .await
        .unwrap();
    assert_eq!(error_code(&mut c).await, "malformed");

    c.order(5, move_to("NoSuchThing", [0.0; 3], [0.0, 0.0, 0.0, 1.0]))
        .await
        .unwrap();
    assert_eq!(error_code(&mut c).await, "unknown-object");

    c.send_json(&json!({"type": "hello", "v": 1, "name": "Ana"}))
        .await
        .unwrap();
    assert_eq!(error_code(&mut c).await, "already-joined");

    // Over 1 MiB: refused before parsing; the connection goes on.
    let big = format!(
        r#"{{"type":"order","id":6,"order":{{"type":"chat","text":"{}"}}}}"#,
        "a".repeat(1024 * 1024 + 10)
    );
    c.send_text(big).await.unwrap();
    let e = c.recv_type("error", SHORT).await.unwrap();
    assert_eq!(e["code"], "too-large");
    still_usable(&mut c, 12).await;

    c.send_binary(vec![1, 2, 3]).await.unwrap();
    let e = c.recv_type("error", SHORT).await.unwrap();
    assert_eq!(e["code"], "malformed");
    assert!(e["reason"].as_str().unwrap().contains("binary"), "{e}");
    still_usable(&mut c, 13).await;

    // A version the server does not speak: error, then the server closes.
    let mut old = WsClient::connect(addr).await.unwrap();
    old.send_json(&json!({"type": "hello", "v": 99, "name": "Old"}))
        .await
        .unwrap();
    assert_eq!(error_code(&mut old).await, "unsupported-version");
    assert!(
        old.closed_within(SHORT).await,
        "closed after unsupported-version"
    );

    // bye closes; the others see the user leave.
    c.send_json(&json!({"type": "bye"})).await.unwrap();
    assert!(c.closed_within(SHORT).await, "closed after bye");
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn desk_lamp_move_bumps_textures_and_late_joiner_sees_it() {
    let server = server().await;
    let addr = server.local_addr();
    let (mut a, _) = WsClient::join(addr, "Ana", "participant").await.unwrap();
    let (_, initial) = converged(&mut a, 0).await;
    assert!(
        initial.len() > 10,
        "the first solution announces a texture per object: {initial:?}"
    );
    // Version 1 at the time budget, maybe 2 at convergence; all of scene revision 0.
    assert!(initial
        .iter()
        .all(|(_, v, r)| (1..=2).contains(v) && *r == 0));
    let desk = "Desk1/Top/Shape1";
    assert!(initial.iter().any(|(n, _, _)| n == desk));

    a.order(
        1,
        move_to("DeskLamp", [1.1, 0.75, 1.45], [0.0, 0.0, 0.0, 1.0]),
    )
    .await
    .unwrap();
    let (status, textures) = converged(&mut a, 1).await;
    assert_eq!(status["status"]["scene_revision"], 1);
    assert!(status["status"]["residual"].as_f64().unwrap() < 1e-3);
    let desk_version = textures
        .iter()
        .filter(|(n, _, _)| n == desk)
        .map(|(_, v, _)| *v)
        .max()
        .expect("the desk top under the lamp changed");
    assert!(desk_version >= 2, "{desk_version}");
    assert!(textures
        .iter()
        .all(|(_, v, r)| *v >= 2 && r.as_u64() == Some(1)));
    // A far wall hardly changes: not every texture is re-sent.
    assert!(
        textures.len() < initial.len() * 3,
        "{} versions for {} textures",
        textures.len(),
        initial.len()
    );

    // A late joiner: the moved lamp, the current texture versions, the presence.
    let (mut late_client, welcome) = WsClient::join(addr, "Late", "viewer").await.unwrap();
    let next = late_client.recv(SHORT).await.unwrap();
    assert_eq!(
        next["type"], "lighting",
        "the status follows the welcome: {next}"
    );
    assert_eq!(next["status"]["scene_revision"], 1);
    assert_eq!(next["status"]["state"], "converged");
    let snap = &welcome["snapshot"];
    assert_eq!(snap["scene_revision"], 1);
    assert_eq!(snap["textures"][desk], desk_version);
    assert_eq!(snap["users"].as_array().unwrap().len(), 2);
    let world = vrml97::load_str(
        "snapshot.wrl",
        snap["vrml"].as_str().unwrap(),
        &Default::default(),
    )
    .unwrap();
    let late = scene::vrml::from_world(&world, None, &Default::default()).unwrap();
    let lamp = late.get(late.find("DeskLamp").unwrap()).unwrap();
    assert!((lamp.transform.translation.x - 1.1).abs() < 1e-5);

    // The texture route: the announced version's pixels; 404 for what is not there.
    let (code, headers, body) = get(addr, &format!("/textures/{desk}/{desk_version}")).await;
    assert_eq!(code, 200);
    assert_eq!(
        header(&headers, "cache-control"),
        Some("private, max-age=31536000, immutable")
    );
    assert_eq!(&body[..4], TEXTURE_MAGIC);
    let w = u32::from_le_bytes(body[4..8].try_into().unwrap()) as usize;
    let h = u32::from_le_bytes(body[8..12].try_into().unwrap()) as usize;
    assert_eq!(u32::from_le_bytes(body[12..16].try_into().unwrap()), 1);
    assert_eq!(body.len(), 16 + w * h * 16);
    let texel = |i: usize| -> [f32; 4] {
        std::array::from_fn(|c| {
            let at = 16 + 16 * i + 4 * c;
            f32::from_le_bytes(body[at..at + 4].try_into().unwrap())
        })
    };
    let peak = (0..w * h).map(|i| texel(i)[0]).fold(0.0f32, f32::max);
    assert!(peak > 10.0, "the lit desk top is bright: {peak} lm/m²");
    assert!((0..w * h).all(|i| texel(i)[3] == 1.0 && texel(i)[0].is_finite()));
    let (code, _, half) = get(addr, &format!("/textures/{desk}/{desk_version}?format=f16")).await;
    assert_eq!(code, 200);
    assert_eq!(half.len(), 16 + w * h * 8);
    // RGB9E5, and the delta from the version before: applied to that version's texels it
    // gives this one's (the whole atlas when the delta would not be smaller).
    let (code, _, packed) = get(
        addr,
        &format!("/textures/{desk}/{desk_version}?format=rgb9e5"),
    )
    .await;
    assert_eq!((code, packed.len()), (200, 16 + w * h * 4));
    let since = desk_version - 1;
    let (code, _, mut before) = get(addr, &format!("/textures/{desk}/{since}?format=rgb9e5")).await;
    assert_eq!(code, 200);
    let (code, _, delta) = get(
        addr,
        &format!("/textures/{desk}/{desk_version}?format=rgb9e5&since={since}"),
    )
    .await;
    assert_eq!(code, 200);
    let u32_at = |b: &[u8], o: usize| u32::from_le_bytes(b[o..o + 4].try_into().unwrap()) as usize;
    if &delta[..4] == DELTA_MAGIC {
        assert_eq!(
            [u32_at(&delta, 4), u32_at(&delta, 8), u32_at(&delta, 12)],
            [w, h, 3]
        );
        assert_eq!(u64::from_le_bytes(delta[16..24].try_into().unwrap()), since);
        let mut at = 40;
        for _ in 0..u32_at(&delta, 32) {
            let [x, y, rw, rh] = [0, 4, 8, 12].map(|o| u32_at(&delta, at + o));
            at += 16;
            for row in y..y + rh {
                let to = 16 + 4 * (row * w + x);
                before[to..to + 4 * rw].copy_from_slice(&delta[at..at + 4 * rw]);
                at += 4 * rw;
            }
        }
        assert_eq!(at, delta.len());
        assert_eq!(
            before, packed,
            "the delta brings version {since} to {desk_version}"
        );
    } else {
        assert_eq!(delta, packed);
    }
    for bad in ["since=x", &format!("since={desk_version}"), "since=-1"] {
        let (code, _, body) = get(addr, &format!("/textures/{desk}/{desk_version}?{bad}")).await;
        assert_eq!(code, 400, "{bad}: {}", String::from_utf8_lossy(&body));
        assert!(String::from_utf8_lossy(&body).contains("since"));
    }
    assert_eq!(
        get(
            addr,
            &format!("/textures/{desk}/{desk_version}.png?since=1")
        )
        .await
        .0,
        400
    );
    let (code, headers, png) = get(addr, &format!("/textures/{desk}/{desk_version}.png")).await;
    assert_eq!(code, 200);
    assert_eq!(header(&headers, "content-type"), Some("image/png"));
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let encoded = desk.replace('/', "%2F");
    let (code, _, same) = get(addr, &format!("/textures/{encoded}/{desk_version}")).await;
    assert_eq!(
        (code, same.len()),
        (200, body.len()),
        "percent-encoded names work too"
    );
    assert_eq!(get(addr, "/textures/NoSuchObject/1").await.0, 404);
    assert_eq!(get(addr, "/textures/1").await.0, 404);
    assert_eq!(get(addr, &format!("/textures/{desk}/999")).await.0, 404);
    assert_eq!(get(addr, &format!("/textures/{desk}/latest")).await.0, 404);
    assert_eq!(get(addr, "/docs/DeskLamp").await.0, 404);

    // The status route matches what the clients were told.
    let (code, _, body) = get(addr, "/api/lighting").await;
    assert_eq!(code, 200);
    let lighting: Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(lighting["scene_revision"], 1);
    assert_eq!(lighting["state"], "converged");
    server.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn serves_the_viewer_files_and_node_modules() {
    let dir = std::env::temp_dir().join(format!("provis-viewer-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("node_modules/three/build")).unwrap();
    std::fs::write(
        dir.join("index.html"),
        "<!doctype html><title>Provis</title>",
    )
    .unwrap();
    std::fs::write(
        dir.join("node_modules/three/build/three.module.js"),
        "export const REVISION = 'test';",
    )
    .unwrap();
    let mut config = config();
    config.viewer_dir = dir.clone();
    let server = Server::start(office(), config).await.unwrap();
    let addr = server.local_addr();
    let (code, headers, body) = get(addr, "/").await;
    assert_eq!(code, 200);
    assert!(header(&headers, "content-type")
        .unwrap()
        .starts_with("text/html"));
    assert!(String::from_utf8_lossy(&body).contains("<title>Provis</title>"));
    let (code, headers, body) = get(addr, "/node_modules/three/build/three.module.js").await;
    assert_eq!(code, 200);
    assert!(header(&headers, "content-type")
        .unwrap()
        .contains("javascript"));
    assert_eq!(body, b"export const REVISION = 'test';");
    assert_eq!(get(addr, "/missing.js").await.0, 404);
    assert_eq!(get(addr, "/../Cargo.toml").await.0 / 100, 4);
    server.stop().await;
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_kicked_user_is_disconnected_and_their_leases_end() {
    let mut config = config();
    config.max_role = provis::session::Role::Admin;
    let server = Server::start(office(), config).await.unwrap();
    let addr = server.local_addr();
    let (mut admin, _) = WsClient::join(addr, "Ada", "admin").await.unwrap();
    let (mut bob, wb) = WsClient::join(addr, "Bob", "participant").await.unwrap();
    bob.order(1, json!({"type": "acquire", "object": "Chair1"}))
        .await
        .unwrap();
    bob.recv_type("accepted", SHORT).await.unwrap();
    admin
        .order(2, json!({"type": "kick", "user": wb["user"]}))
        .await
        .unwrap();
    let released = admin
        .recv_until(SHORT, |m| m["event"]["body"]["type"] == "lease-released")
        .await
        .unwrap();
    assert_eq!(released["event"]["body"]["object"], "Chair1");
    let left = admin
        .recv_until(SHORT, |m| m["event"]["body"]["type"] == "left")
        .await
        .unwrap();
    assert_eq!(left["event"]["body"]["reason"], "kicked");
    assert_eq!(admin.recv_type("accepted", SHORT).await.unwrap()["id"], 2);
    assert!(
        bob.closed_within(SHORT).await,
        "the kicked user's connection is closed"
    );
    // The chair is free again for the others.
    admin
        .order(3, json!({"type": "acquire", "object": "Chair1"}))
        .await
        .unwrap();
    assert_eq!(admin.recv_type("accepted", SHORT).await.unwrap()["id"], 3);
    server.stop().await;
}

/// `/docs` serves `DATA/docs/` and nothing outside it: a symbolic link there (to the
/// system's password file) and `..` are refused with 404.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn docs_never_leave_the_data_folder() {
    let data = std::env::temp_dir().join(format!("provis-data-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&data);
    std::fs::create_dir_all(data.join("docs/DeskLamp")).unwrap();
    std::fs::write(data.join("docs/DeskLamp/manual.md"), "# The desk lamp\n").unwrap();
    std::fs::write(data.join("outside.txt"), "not a document").unwrap();
    std::os::unix::fs::symlink("/etc/passwd", data.join("docs/passwd")).unwrap();
    std::os::unix::fs::symlink(&data, data.join("docs/up")).unwrap();
    let mut config = config();
    config.data_dir = Some(data.clone());
    let server = Server::start(office(), config)
        .await
        .expect("server starts");
    let addr = server.local_addr();
    let (code, headers, body) = get(addr, "/docs/DeskLamp/manual.md").await;
    assert_eq!(code, 200);
    assert_eq!(body, b"# The desk lamp\n");
    assert!(header(&headers, "content-type").is_some_and(|t| t.starts_with("text/markdown")));
    for refused in [
        "/docs/passwd",
        "/docs/up/outside.txt",
        "/docs/../outside.txt",
        "/docs/%2E%2E/outside.txt",
        "/docs/DeskLamp/..%2F..%2Foutside.txt",
        "/docs/DeskLamp",
        "/docs/missing.md",
    ] {
        let (code, _, body) = get(addr, refused).await;
        assert_eq!(code, 404, "{refused}");
        assert!(
            !String::from_utf8_lossy(&body).contains("root:"),
            "{refused}"
        );
    }
    drop(server);
    std::fs::remove_dir_all(&data).unwrap();
}

/// The status line of a raw HTTP/1.1 request of `path` with the given extra headers.
async fn status_of(addr: std::net::SocketAddr, path: &str, headers: &str) -> String {
    let mut s = tokio::net::TcpStream::connect(addr).await.unwrap();
    let request = format!("GET {path} HTTP/1.1\r\n{headers}Connection: close\r\n\r\n");
    s.write_all(request.as_bytes()).await.unwrap();
    // The status line comes first (a 101's connection then stays open: read what came).
    let mut raw = vec![0u8; 4096];
    let n = tokio::time::timeout(SHORT, s.read(&mut raw))
        .await
        .map_or(0, |r| r.unwrap_or(0));
    let text = String::from_utf8_lossy(&raw[..n]).to_string();
    text.lines().next().unwrap_or_default().to_string()
}

/// Another web page cannot join (its `Origin`), nor read the routes through DNS rebinding
/// (its `Host`): 403; the server's own origin and host, and clients that send no
/// `Origin`, are served.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn foreign_origins_and_hosts_are_refused() {
    let server = server().await;
    let addr = server.local_addr();
    let port = addr.port();
    let upgrade = "Upgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Version: 13\r\n\
                   Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n";
    let ws = |host: String, origin: Option<&str>| {
        let origin = origin
            .map(|o| format!("Origin: {o}\r\n"))
            .unwrap_or_default();
        format!("Host: {host}\r\n{origin}{upgrade}")
    };
    let own = format!("http://127.0.0.1:{port}");
    let local = format!("127.0.0.1:{port}");
    for (headers, expected) in [
        (ws(local.clone(), Some(&own)), "101"),
        (
            ws(
                format!("localhost:{port}"),
                Some(&format!("http://localhost:{port}")),
            ),
            "101",
        ),
        (ws(local.clone(), None), "101"),
        (ws(local.clone(), Some("http://evil.example")), "403"),
        (ws(local.clone(), Some("null")), "403"),
        (
            ws(
                format!("evil.example:{port}"),
                Some(&format!("http://evil.example:{port}")),
            ),
            "403",
        ),
    ] {
        let line = status_of(addr, "/ws", &headers).await;
        assert!(line.contains(expected), "{headers:?}: {line}");
    }
    for (host, expected) in [
        (local.clone(), "200"),
        (format!("evil.example:{port}"), "403"),
    ] {
        let line = status_of(addr, "/api/lighting", &format!("Host: {host}\r\n")).await;
        assert!(line.contains(expected), "{host}: {line}");
    }
    let line = status_of(addr, "/api/lighting", "").await;
    assert!(!line.contains("200"), "no Host: {line}");
}

/// A flood of orders and of chat lines is cut by the rate limits (`rate-limited` errors,
/// not silence), the connection stays usable once the client slows down, and the others
/// are served meanwhile.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn floods_are_rate_limited() {
    let server = server().await;
    let addr = server.local_addr();
    let (mut a, _) = WsClient::join(addr, "Ana", "participant").await.unwrap();
    let (mut b, _) = WsClient::join(addr, "Bob", "viewer").await.unwrap();
    // 600 moves at once (a drag sends 10 a second).
    for k in 0..600u64 {
        let x = 1.0 + 0.001 * k as f32;
        a.order(k, move_to("Chair1", [x, 0.0, 2.0], [0.0, 0.0, 0.0, 1.0]))
            .await
            .unwrap();
    }
    let (mut accepted, mut limited) = (0, 0);
    while accepted + limited < 600 {
        let m = a.recv(WAIT).await.expect("a reply to every order");
        match m["type"].as_str() {
            Some("accepted") => accepted += 1,
            Some("error") if m["code"] == "rate-limited" => limited += 1,
            Some("error") => panic!("unexpected error {m}"),
            _ => {}
        }
    }
    assert!(
        limited > 0 && accepted >= 200,
        "accepted {accepted}, limited {limited}"
    );
    assert!(limited >= 300, "most of the flood is refused: {limited}");
    // Another user is served meanwhile.
    still_usable(&mut b, 1).await;
    // A chat flood: the first lines go through, then `rate-limited`.
    tokio::time::sleep(Duration::from_millis(2500)).await;
    for k in 0..40u64 {
        a.order(
            1000 + k,
            json!({"type": "chat", "text": format!("line {k}")}),
        )
        .await
        .unwrap();
    }
    let (mut said, mut refused) = (0, 0);
    while said + refused < 40 {
        let m = a.recv(WAIT).await.expect("a reply to every chat line");
        match m["type"].as_str() {
            Some("accepted") => said += 1,
            Some("error") if m["code"] == "rate-limited" => refused += 1,
            _ => {}
        }
    }
    assert!((10..=12).contains(&said), "said {said}, refused {refused}");
    // Slowed down, the connection goes on.
    tokio::time::sleep(Duration::from_millis(1200)).await;
    still_usable(&mut a, 2).await;
}

/// A socket that connects and never says `hello` is closed after `hello_timeout` (with a
/// `not-joined` error first); one that joined stays.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn silent_sockets_are_closed() {
    let mut config = config();
    config.hello_timeout = Duration::from_millis(300);
    let server = Server::start(office(), config)
        .await
        .expect("server starts");
    let addr = server.local_addr();
    let (mut joined, _) = WsClient::join(addr, "Ana", "participant").await.unwrap();
    let mut silent = WsClient::connect(addr).await.unwrap();
    let m = silent
        .recv_type("error", SHORT)
        .await
        .expect("an error before the close");
    assert_eq!(m["code"], "not-joined");
    assert!(
        silent.closed_within(SHORT).await,
        "the silent socket is closed"
    );
    tokio::time::sleep(Duration::from_millis(400)).await;
    still_usable(&mut joined, 1).await;
}

/// A joined peer from which nothing arrives, not even the pongs to the server's pings (a
/// laptop closed, a network lost), is closed after `idle_timeout` and leaves the session,
/// giving its place back; a peer that answers the pings stays however quiet it is.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn dead_peers_are_closed() {
    let mut config = config();
    config.ping_interval = Duration::from_millis(100);
    config.idle_timeout = Duration::from_millis(700);
    let server = Server::start(office(), config)
        .await
        .expect("server starts");
    let addr = server.local_addr();
    let (mut ana, _) = WsClient::join(addr, "Ana", "participant").await.unwrap();
    let (mut bob, welcome) = WsClient::join(addr, "Bob", "participant").await.unwrap();
    let bob_id = welcome["user"].clone();
    // Ana reads, so her client answers the pings; Bob's reads nothing.
    let started = std::time::Instant::now();
    let left = ana
        .recv_until(SHORT, |m| m["event"]["body"]["type"] == "left")
        .await
        .expect("Bob leaves");
    assert_eq!(left["event"]["body"]["user"], bob_id, "{left}");
    assert!(
        started.elapsed() >= Duration::from_millis(600),
        "not before the idle timeout: {:?}",
        started.elapsed()
    );
    assert!(bob.closed_within(SHORT).await, "Bob's socket is closed");
    // Ana, quiet but answering, is still in after several idle timeouts.
    let quiet = ana
        .recv_until(Duration::from_millis(2_000), |_| false)
        .await;
    let why = format!("{:#}", quiet.expect_err("nothing is wanted"));
    assert!(why.contains("no message within"), "still open: {why}");
    still_usable(&mut ana, 1).await;
    server.stop().await;
}

/// A modification tree that takes longer than the session's time budget to read is
/// refused with `too-large` once the budget is spent, and the connection goes on.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_slow_modification_tree_is_refused_in_time() {
    let mut config = config();
    config.session.max_tree_ms = 1;
    let server = Server::start(office(), config)
        .await
        .expect("server starts");
    let (mut c, _) = WsClient::join(server.local_addr(), "Ana", "designer")
        .await
        .unwrap();
    // 2,000 boxes: well inside the budgets of bytes, objects and polygons, but longer
    // than a millisecond to read.
    let mut tree = String::from("#VRML V2.0 utf8\n");
    for i in 0..2_000 {
        tree.push_str(&format!(
            "DEF Crate{i} Transform {{ translation {} 0.25 2 children [ Shape {{ geometry Box {{ size 0.1 0.1 0.1 }} }} ] }}\n",
            i as f32 * 0.001
        ));
    }
    let started = std::time::Instant::now();
    c.order(1, json!({"type": "edit", "tree": tree}))
        .await
        .unwrap();
    let e = c.recv_until(SHORT, |m| m["id"] == 1).await.unwrap();
    assert_eq!(e["code"], "too-large", "{e}");
    assert!(e["reason"].as_str().unwrap().contains("within 1 ms"), "{e}");
    assert!(
        started.elapsed() < Duration::from_secs(1),
        "refused quickly"
    );
    still_usable(&mut c, 2).await;
    server.stop().await;
}

/// A reconnecting client of the same server run gets only the events it missed (its own
/// join last), in order and without a gap; one from another run, or claiming a revision
/// the session has not reached, gets a snapshot.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_reconnecting_client_resumes_from_its_revision() {
    let s = server().await;
    let addr = s.local_addr();
    let (a, welcome) = WsClient::join(addr, "Ana", "participant").await.unwrap();
    let epoch = welcome["epoch"].as_str().expect("an epoch").to_string();
    assert_eq!(epoch.len(), 16);
    let seen = welcome["snapshot"]["revision"].as_u64().unwrap();
    drop(a); // the connection breaks
    let (mut b, wb) = WsClient::join(addr, "Bob", "participant").await.unwrap();
    let ana_there = wb["snapshot"]["users"]
        .as_array()
        .unwrap()
        .iter()
        .any(|u| u["name"] == "Ana");
    if ana_there {
        // The server has not seen the close yet: wait for Ana's departure.
        b.recv_until(WAIT, |m| m["event"]["body"]["type"] == "left")
            .await
            .unwrap();
    }
    b.order(1, move_to("Chair1", [0.5, 0.0, 2.0], [0.0, 0.0, 0.0, 1.0]))
        .await
        .unwrap();
    b.recv_type("accepted", WAIT).await.unwrap();

    let mut a = WsClient::connect(addr).await.unwrap();
    a.send_json(&json!({"type": "hello", "v": 1, "name": "Ana",
        "resume": {"epoch": epoch, "revision": seen}}))
        .await
        .unwrap();
    let welcome = a.recv_type("welcome", WAIT).await.unwrap();
    assert_eq!(welcome["resumed"], true, "{welcome}");
    assert!(welcome.get("snapshot").is_none());
    let me = welcome["user"].clone();
    let mut next = seen + 1;
    let mut kinds = Vec::new();
    loop {
        let m = a.recv_until(WAIT, |m| m["type"] == "event").await.unwrap();
        let e = &m["event"];
        assert_eq!(e["revision"], next, "no gap: {m}");
        next += 1;
        kinds.push(e["body"]["type"].as_str().unwrap().to_string());
        if e["body"]["type"] == "joined" && e["body"]["avatar"]["id"] == me {
            break;
        }
    }
    for kind in ["left", "joined", "applied"] {
        assert!(kinds.iter().any(|k| k == kind), "{kind} in {kinds:?}");
    }

    // Another run's epoch, or a revision from the future: a snapshot.
    for resume in [
        json!({"epoch": "0000000000000000", "revision": seen}),
        json!({"epoch": welcome["epoch"], "revision": 1_000_000}),
    ] {
        let mut c = WsClient::connect(addr).await.unwrap();
        c.send_json(&json!({"type": "hello", "v": 1, "name": "Carl", "resume": resume}))
            .await
            .unwrap();
        let w = c.recv_type("welcome", WAIT).await.unwrap();
        assert!(w.get("resumed").is_none(), "{w}");
        assert!(w["snapshot"]["revision"].as_u64().is_some());
    }
    s.stop().await;
}

/// A request whose headers never end is closed at the header-read timeout; connections
/// beyond the cap per IP address are closed at once, and a freed place is taken again.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn slow_headers_and_too_many_connections_are_closed() {
    let mut c = config();
    c.connections = provis::server::Limits {
        header_timeout: Duration::from_secs(1),
        per_ip: 4,
    };
    let s = Server::start(office(), c).await.expect("server starts");
    let addr = s.local_addr();
    async fn closed_within(stream: &mut tokio::net::TcpStream, limit: Duration) -> bool {
        let mut buf = [0u8; 1024];
        matches!(
            tokio::time::timeout(limit, stream.read(&mut buf)).await,
            Ok(Ok(0)) | Ok(Err(_))
        )
    }
    // Headers that never end.
    let mut slow = tokio::net::TcpStream::connect(addr).await.unwrap();
    slow.write_all(format!("GET /api/lighting HTTP/1.1\r\nHost: {addr}\r\n").as_bytes())
        .await
        .unwrap();
    let started = std::time::Instant::now();
    assert!(
        closed_within(&mut slow, Duration::from_secs(5)).await,
        "closed"
    );
    let took = started.elapsed();
    assert!(
        took >= Duration::from_millis(900),
        "not before the timeout: {took:?}"
    );

    // Four silent connections take the four places; a fifth is closed at once.
    let mut held = Vec::new();
    for _ in 0..4 {
        held.push(tokio::net::TcpStream::connect(addr).await.unwrap());
    }
    tokio::time::sleep(Duration::from_millis(100)).await;
    let mut fifth = tokio::net::TcpStream::connect(addr).await.unwrap();
    assert!(
        closed_within(&mut fifth, Duration::from_millis(500)).await,
        "over the cap"
    );
    // The held ones time out too (they sent nothing); then a request is served.
    for h in &mut held {
        assert!(closed_within(h, Duration::from_secs(5)).await);
    }
    tokio::time::sleep(Duration::from_millis(100)).await;
    let (status, _, _) = get(addr, "/api/lighting").await;
    assert_eq!(status, 200);
    s.stop().await;
}
