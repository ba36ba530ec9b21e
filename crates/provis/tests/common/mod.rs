//! Helpers shared by the end-to-end tests of the `provis` binary.
#![allow(dead_code, reason = "each test binary uses a subset")]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository root (the binary runs from there, like a user following the README).
pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `../shared/` beside the repository (third-party scenes: RenderPark's MGF, the VRML
/// corpus), or `None`, saying on stderr that the test is skipped, when it is absent.
pub fn shared() -> Option<PathBuf> {
    let p = repo().join("../shared");
    if p.is_dir() {
        Some(p)
    } else {
        eprintln!("skipped: ../shared not found beside the repository");
        None
    }
}

/// Runs the real `provis` binary with `args` from the repository root.
pub fn provis(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_provis"))
        .args(args)
        .current_dir(repo())
        .output()
        .expect("run provis")
}

/// Asserts a usage error: clap's exit status 2 (nothing ran), a message naming `option`
/// and containing `what`.
pub fn usage_error(out: &Output, option: &str, what: &str) {
    let e = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{e}");
    assert!(
        e.contains(option) && e.contains(what),
        "expected {option} and {what:?} in {e:?}"
    );
}

/// A folder under the system's temporary folder, made empty, removed at the end.
pub struct TempDir(pub PathBuf);

impl TempDir {
    /// `provis-{tag}-{pid}` (the pid keeps test binaries running at once apart).
    pub fn new(tag: &str) -> TempDir {
        let dir = std::env::temp_dir().join(format!("provis-{tag}-{}", std::process::id()));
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

/// A scene from VRML97 text (named `room.wrl`).
pub fn scene_of(text: &str) -> anyhow::Result<scene::Scene> {
    let world = vrml97::load_str("room.wrl", text, &Default::default())?;
    Ok(scene::vrml::from_world(&world, None, &Default::default())?)
}

/// A server on any free port of 127.0.0.1 whose lighting solves at `accuracy` (coarse:
/// fast).
pub fn local_config(accuracy: f32) -> provis::server::ServerConfig {
    let mut config = provis::server::ServerConfig {
        addr: "127.0.0.1:0".parse().unwrap(),
        ..Default::default()
    };
    config.lighting.settings.accuracy = accuracy;
    config
}

/// A request over a raw TCP connection (HTTP/1.0: the server closes after the body), with
/// extra header lines; the whole response (status line, headers, body).
pub async fn http(method: &str, url: &str, headers: &[String], body: &str) -> String {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let rest = url.strip_prefix("http://").expect("http URL");
    let (host, path) = rest.split_at(rest.find('/').expect("a path"));
    let mut stream = tokio::net::TcpStream::connect(host)
        .await
        .expect("connects");
    let mut request = format!("{method} {path} HTTP/1.0\r\nHost: {host}\r\n");
    for h in headers {
        request.push_str(h);
        request.push_str("\r\n");
    }
    request.push_str(&format!("Content-Length: {}\r\n\r\n{body}", body.len()));
    stream.write_all(request.as_bytes()).await.expect("sent");
    let mut response = Vec::new();
    stream.read_to_end(&mut response).await.expect("read");
    String::from_utf8_lossy(&response).into_owned()
}

/// The status code of a raw response.
pub fn status(response: &str) -> u16 {
    response
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0)
}

/// The body of a raw response.
pub fn body(response: &str) -> &str {
    response.split_once("\r\n\r\n").map_or("", |(_, b)| b)
}

/// The value of header `name` (case-insensitive) in a raw response.
pub fn header<'a>(response: &'a str, name: &str) -> Option<&'a str> {
    let head = response.split_once("\r\n\r\n").map_or(response, |(h, _)| h);
    head.lines().skip(1).find_map(|l| {
        let (k, v) = l.split_once(':')?;
        k.trim().eq_ignore_ascii_case(name).then(|| v.trim())
    })
}

/// A project folder with a store holding two accounts: Ana, a designer, and Bob, a viewer.
pub struct AnaAndBob {
    /// The folder (removed at the end).
    pub dir: TempDir,
    /// The server's data folder in it.
    pub data: PathBuf,
    /// Ana's token.
    pub ana: String,
    /// Bob's token.
    pub bob: String,
}

impl AnaAndBob {
    /// A new folder `provis-{tag}-{pid}` with its store.
    pub fn new(tag: &str) -> AnaAndBob {
        let dir = TempDir::new(tag);
        let data = dir.0.join("data");
        let mut store = provis::store::Store::open(&data).expect("store");
        let mut token = |name: &str, role| store.add_user(name, role).expect("an account").1;
        let ana = token("Ana", provis::session::Role::Designer);
        let bob = token("Bob", provis::session::Role::Viewer);
        AnaAndBob {
            dir,
            data,
            ana,
            bob,
        }
    }
}

/// A GET with a Bearer token: (status, body).
pub async fn get_with_token(url: &str, token: &str) -> (u16, String) {
    let response = http("GET", url, &[format!("Authorization: Bearer {token}")], "").await;
    (status(&response), body(&response).to_string())
}

/// `name` in the folder `provis-{tag}-{pid}` of the system's temporary folder (made if
/// absent; kept: tests of one binary share it).
pub fn scratch(tag: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("provis-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// The JSON a command printed on stdout (the test fails with stdout and stderr otherwise).
pub fn stdout_json(out: &Output) -> serde_json::Value {
    let text = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(text.trim()).unwrap_or_else(|e| {
        panic!(
            "bad JSON {text:?}: {e}; stderr {}",
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

/// The answer of a query sent as `message`: the first message of type `kind`, or an
/// `error`, naming `id` (within `wait`).
pub async fn answer(
    c: &mut provis::server::client::WsClient,
    message: serde_json::Value,
    kind: &str,
    id: u64,
    wait: std::time::Duration,
) -> serde_json::Value {
    c.send_json(&message).await.expect("sent");
    c.recv_until(wait, |m| {
        (m["type"] == kind || m["type"] == "error") && m["id"] == id
    })
    .await
    .unwrap_or_else(|e| panic!("no answer to query {id}: {e:#}"))
}

/// Everything `c` receives until the pong of a ping `id` (each message within `wait`).
pub async fn until_pong(
    c: &mut provis::server::client::WsClient,
    id: u64,
    wait: std::time::Duration,
) -> Vec<serde_json::Value> {
    c.send_json(&serde_json::json!({"type": "ping", "id": id}))
        .await
        .expect("sent");
    let mut seen = Vec::new();
    loop {
        let m = c.recv(wait).await.expect("a message before the pong");
        if m["type"] == "pong" && m["id"] == id {
            return seen;
        }
        seen.push(m);
    }
}

/// A JSON number (the test fails naming the value otherwise).
pub fn number(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}
