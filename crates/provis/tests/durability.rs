//! Durable projects (issue #23): the real `provis serve` binary on a real SQLite store,
//! killed with SIGKILL at random moments while three clients stream orders over real
//! WebSockets, then restarted. After every restart: each order whose `accepted` was
//! received is there, an order whose reply never came is there whole or not at all (an
//! edit adding two objects adds both or neither), revisions continue after the stored
//! ones, and the chat kept is the chat accepted.
//!
//! `PROVIS_KILL_CYCLES` sets the number of kill cycles (50 by default; the benchmark run is
//! `PROVIS_KILL_CYCLES=500 cargo test --release -p provis --test durability`).

use std::collections::{BTreeMap, BTreeSet};
use std::io::{BufRead, BufReader};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use provis::server::client::WsClient;
use serde_json::{json, Value};

const ROOM: &str = r#"#VRML V2.0 utf8
DEF Room Transform { children [
  DEF Floor Shape { geometry Box { size 6 0.1 6 } }
  DEF Ceiling Transform { translation 0 3 0 children [ Shape { geometry Box { size 6 0.1 6 } } ] }
] }
DEF Lamp Transform { translation 0 2.5 0 children [ DEF Bulb PointLight { intensity 1 } ] }
DEF Chair0 Transform { children [ Shape { geometry Box { size 0.4 0.4 0.4 } } ] }
DEF Chair1 Transform { children [ Shape { geometry Box { size 0.4 0.4 0.4 } } ] }
DEF Chair2 Transform { children [ Shape { geometry Box { size 0.4 0.4 0.4 } } ] }
"#;

const CLIENTS: usize = 3;

/// A data folder under the system's temporary folder, removed at the end.
struct TempDir(PathBuf);

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Starts `provis serve` on the room, kept in `data`; returns the child and its address.
fn start(scene: &Path, data: &Path) -> (Child, SocketAddr) {
    let log_path = data.with_file_name("server.log");
    let log = std::fs::File::create(&log_path).expect("server log");
    let mut child = Command::new(env!("CARGO_BIN_EXE_provis"))
        .args(["serve", "--addr", "127.0.0.1:0", "--accuracy", "0.5"])
        .arg(scene)
        .arg("--data")
        .arg(data)
        .arg("--viewer")
        .arg(repo().join("viewer"))
        .stdout(Stdio::piped())
        .stderr(log.try_clone().expect("log"))
        .spawn()
        .expect("provis serve starts");
    let stdout = child.stdout.take().expect("stdout");
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if let Some(at) = line.find("http://") {
                let rest = &line[at + 7..];
                let addr = rest.split('/').next().unwrap_or("").to_string();
                let _ = tx.send(addr);
            }
        }
    });
    let Ok(addr) = rx.recv_timeout(Duration::from_secs(60)) else {
        let _ = child.kill();
        let log = std::fs::read_to_string(&log_path).unwrap_or_default();
        panic!("the server printed no URL within 60 s; it said:\n{log}");
    };
    (child, addr.parse().expect("an address"))
}

/// Power-cut style: the server is frozen (SIGSTOP) in the middle of its writes, its store
/// copied with the WAL torn at a random byte after its last commit (the tail a power cut
/// may lose: synchronous=FULL made the rest durable),
/// and the copy must open and load: SQLite recovers the last whole transaction.
fn torn_copy(pid: u32, data: &Path, copy: &Path, rng: &mut fastrand::Rng, cycle: usize, seed: u64) {
    let signal = |sig: &str| {
        let ok = Command::new("kill")
            .args([sig, &pid.to_string()])
            .status()
            .is_ok_and(|s| s.success());
        assert!(ok, "kill {sig} {pid}");
    };
    signal("-STOP");
    let _ = std::fs::remove_dir_all(copy);
    std::fs::create_dir_all(copy).expect("copy folder");
    let file = provis::store::FILE_NAME;
    std::fs::copy(data.join(file), copy.join(file)).expect("copy the store");
    let wal = std::fs::read(data.join(format!("{file}-wal"))).unwrap_or_default();
    signal("-CONT");
    // What fsync made durable ends with the last commit frame; a power cut loses at most
    // what follows it.
    let durable = last_commit_end(&wal);
    let cut = durable + rng.usize(..=wal.len() - durable);
    std::fs::write(copy.join(format!("{file}-wal")), &wal[..cut]).expect("torn WAL");
    let store = provis::store::Store::open(copy)
        .unwrap_or_else(|e| panic!("cycle {cycle}: a torn copy does not open: {e} [seed {seed}]"));
    let loaded = store.load("room", 50).unwrap_or_else(|e| {
        panic!(
            "cycle {cycle}: a torn copy (WAL cut at {cut} of {}) does not load: {e} [seed {seed}]",
            wal.len()
        )
    });
    assert!(loaded.scene.find("Chair0").is_some());
}

/// The end of the WAL's last commit frame (SQLite's WAL format: a 32-byte header with the
/// page size at bytes 8..12, then frames of a 24-byte header and a page; a frame whose
/// header's bytes 4..8 are not zero ends a transaction). 0 when there is none.
fn last_commit_end(wal: &[u8]) -> usize {
    if wal.len() < 32 {
        return 0;
    }
    let page = u32::from_be_bytes([wal[8], wal[9], wal[10], wal[11]]) as usize;
    let frame = 24 + page;
    let mut end = 0;
    let mut at = 32;
    while at + frame <= wal.len() {
        if wal[at + 4..at + 8] != [0, 0, 0, 0] {
            end = at + frame;
        }
        at += frame;
    }
    end
}

/// What one client did in one cycle.
#[derive(Debug, Default)]
struct Script {
    /// x of the last move of its chair that was accepted.
    accepted_x: Option<f64>,
    /// x of a move sent whose reply never came.
    pending_x: Option<f64>,
    /// Edits accepted (the two names each adds).
    accepted_edits: Vec<(String, String)>,
    /// Every edit sent (accepted, refused or unanswered).
    sent_edits: Vec<(String, String)>,
    /// Chat lines accepted, with their revision.
    accepted_chat: Vec<(u64, String)>,
    /// The highest revision of an accepted order.
    max_revision: u64,
}

/// Client `i`'s order stream until the connection breaks: moves of its chair, every fourth
/// order an edit adding two objects, every third a chat line.
async fn client(addr: SocketAddr, i: usize, cycle: usize, seed: u64, token: String) -> Script {
    let mut script = Script::default();
    let Ok((mut c, _)) =
        WsClient::join_with_token(addr, &format!("client{i}"), "designer", &token).await
    else {
        return script;
    };
    let mut rng = fastrand::Rng::with_seed(seed);
    for k in 1u64.. {
        let (order, what) = match k % 4 {
            0 => {
                let a = format!("P{i}_{cycle}_{k}a");
                let b = format!("P{i}_{cycle}_{k}b");
                let tree = format!(
                    "#VRML V2.0 utf8\nDEF {a} Transform {{ translation 0 0.2 0 children [ Shape {{ geometry Box {{ size 0.1 0.1 0.1 }} }} ] }}\nDEF {b} Transform {{ children [ Shape {{ geometry Sphere {{ radius 0.05 }} }} ] }}\n"
                );
                script.sent_edits.push((a.clone(), b.clone()));
                (json!({"type": "edit", "tree": tree}), Some((a, b)))
            }
            3 => (
                json!({"type": "chat", "text": format!("c{i} {cycle} {k}")}),
                None,
            ),
            _ => {
                let x = (cycle as f64) + (k as f64) * 1e-3 + (rng.u64(..1000) as f64) * 1e-7;
                let x = (x * 1e6).round() / 1e6;
                script.pending_x = Some(x);
                (
                    json!({"type": "move", "object": format!("Chair{i}"), "transform": {
                        "translation": [x, 0, i], "rotation": [0, 1, 0, 0], "scale": [1, 1, 1],
                        "scale_orientation": [0, 0, 1, 0], "center": [0, 0, 0]}}),
                    None,
                )
            }
        };
        let chat = order["type"] == "chat";
        let text = order["text"].as_str().map(str::to_string);
        if c.order(k, order).await.is_err() {
            return script;
        }
        let reply = c
            .recv_until(Duration::from_secs(30), |m| {
                (m["type"] == "accepted" || m["type"] == "error") && m["id"] == k
            })
            .await;
        let Ok(reply) = reply else {
            return script; // killed: this order's fate is unknown
        };
        if reply["type"] != "accepted" {
            script.pending_x = None;
            continue;
        }
        let revision = reply["revision"].as_u64().expect("a revision");
        script.max_revision = script.max_revision.max(revision);
        if let Some(x) = script.pending_x.take() {
            script.accepted_x = Some(x);
        }
        if let Some(edit) = what {
            script.accepted_edits.push(edit);
        }
        if chat {
            script
                .accepted_chat
                .push((revision, text.unwrap_or_default()));
        }
    }
    script
}

/// The chairs' x and the objects' names, from a welcome's snapshot.
fn state(welcome: &Value) -> (BTreeMap<String, f32>, BTreeSet<String>) {
    let snapshot = &welcome["snapshot"];
    let vrml = snapshot["vrml"].as_str().expect("the snapshot's VRML");
    let world = vrml97::load_str("snapshot.wrl", vrml, &vrml97::LoadOptions::default())
        .expect("the snapshot parses");
    let scene =
        scene::vrml::from_world(&world, None, &Default::default()).expect("the snapshot imports");
    let mut chairs = BTreeMap::new();
    for i in 0..CLIENTS {
        let name = format!("Chair{i}");
        let id = scene.find(&name).expect("the chair is there");
        let x = scene.get(id).expect("object").transform.translation.x;
        chairs.insert(name, x);
    }
    let names = snapshot["objects"]
        .as_array()
        .expect("objects")
        .iter()
        .filter_map(|o| o["name"].as_str().map(str::to_string))
        .collect();
    (chairs, names)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn accepted_orders_survive_kill_9() {
    let cycles: usize = std::env::var("PROVIS_KILL_CYCLES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(50);
    let seed: u64 = std::env::var("PROVIS_KILL_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| {
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(7, |d| d.as_nanos() as u64)
        });
    eprintln!("kill -9 test: {cycles} cycles, PROVIS_KILL_SEED={seed}");
    let mut rng = fastrand::Rng::with_seed(seed);
    let dir = TempDir(std::env::temp_dir().join(format!("provis-kill-{}", std::process::id())));
    let _ = std::fs::remove_dir_all(&dir.0);
    std::fs::create_dir_all(&dir.0).expect("temp dir");
    let scene = dir.0.join("room.wrl");
    std::fs::write(&scene, ROOM).expect("scene written");
    let data = dir.0.join("data");
    // One account per client, made by the command line (the token is its last line).
    let tokens: Vec<String> = (0..CLIENTS)
        .map(|i| {
            let out = Command::new(env!("CARGO_BIN_EXE_provis"))
                .args([
                    "user",
                    "add",
                    &format!("client{i}"),
                    "--role",
                    "designer",
                    "--data",
                ])
                .arg(&data)
                .output()
                .expect("provis user add");
            assert!(out.status.success(), "{out:?}");
            let stdout = String::from_utf8(out.stdout).expect("UTF-8");
            stdout.lines().last().expect("a token").trim().to_string()
        })
        .collect();

    // What must be there after the next restart.
    let mut chairs_ok: Vec<BTreeSet<u32>> = vec![BTreeSet::from([0f32.to_bits()]); CLIENTS];
    let mut must_have: BTreeSet<String> = BTreeSet::new();
    let mut pairs: Vec<(String, String)> = Vec::new();
    let mut chat: Vec<(u64, String)> = Vec::new();
    let mut max_revision = 0u64;
    let mut accepted_total = 0usize;

    for cycle in 0..=cycles {
        let (mut child, addr) = start(&scene, &data);
        // Check what the last cycle left.
        let (check, welcome) = WsClient::join_with_token(addr, "checker", "viewer", &tokens[0])
            .await
            .expect("the checker joins");
        let (chairs, names) = state(&welcome);
        for (i, ok) in chairs_ok.iter().enumerate() {
            let x = chairs[&format!("Chair{i}")];
            assert!(
                ok.contains(&x.to_bits()),
                "cycle {cycle}: Chair{i} is at x = {x}, expected one of {:?} [seed {seed}]",
                ok.iter().map(|b| f32::from_bits(*b)).collect::<Vec<_>>()
            );
        }
        for name in &must_have {
            assert!(
                names.contains(name),
                "cycle {cycle}: accepted '{name}' is lost [seed {seed}]"
            );
        }
        for (a, b) in &pairs {
            assert_eq!(
                names.contains(a),
                names.contains(b),
                "cycle {cycle}: the edit adding {a} and {b} is half applied [seed {seed}]"
            );
        }
        let revision = welcome["snapshot"]["revision"].as_u64().expect("revision");
        assert!(
            revision >= max_revision,
            "cycle {cycle}: the session restarted at revision {revision}, before the accepted {max_revision} [seed {seed}]"
        );
        let kept: Vec<String> = welcome["snapshot"]["chat"]
            .as_array()
            .expect("chat")
            .iter()
            .map(|l| l["text"].as_str().unwrap_or("").to_string())
            .collect();
        // The store gives the newest lines: every accepted line newer than the oldest
        // accepted line kept is kept (and all of them while fewer than 50 are kept).
        let oldest = if kept.len() < 50 {
            0
        } else {
            chat.iter()
                .filter(|(_, t)| kept.contains(t))
                .map(|(r, _)| *r)
                .min()
                .unwrap_or(u64::MAX)
        };
        for (r, t) in &chat {
            assert!(
                *r < oldest || kept.contains(t),
                "cycle {cycle}: accepted chat line '{t}' (revision {r}) is lost [seed {seed}]"
            );
        }
        tokio::spawn(check.drain());
        if cycle == cycles {
            let _ = child.kill();
            let _ = child.wait();
            break;
        }

        // A stream of orders, killed at a random moment.
        let tasks: Vec<_> = (0..CLIENTS)
            .map(|i| tokio::spawn(client(addr, i, cycle + 1, rng.u64(..), tokens[i].clone())))
            .collect();
        tokio::time::sleep(Duration::from_millis(20 + rng.u64(..400))).await;
        if cycle % 5 == 4 {
            torn_copy(
                child.id(),
                &data,
                &dir.0.join("copy"),
                &mut rng,
                cycle,
                seed,
            );
        }
        child.kill().expect("SIGKILL");
        let _ = child.wait();
        for (i, task) in tasks.into_iter().enumerate() {
            let s = task.await.expect("client task");
            // The server keeps f32: the nearest to what was sent.
            let key = |x: f64| (x as f32).to_bits();
            if let Some(x) = s.accepted_x {
                chairs_ok[i] = BTreeSet::from([key(x)]);
            }
            if let Some(x) = s.pending_x {
                chairs_ok[i].insert(key(x));
            }
            accepted_total += s.accepted_edits.len() + s.accepted_chat.len();
            for (a, b) in &s.accepted_edits {
                must_have.insert(a.clone());
                must_have.insert(b.clone());
            }
            pairs.extend(s.sent_edits);
            chat.extend(s.accepted_chat);
            max_revision = max_revision.max(s.max_revision);
        }
        chat.sort();
    }
    assert!(
        accepted_total > cycles,
        "the clients got few orders accepted ({accepted_total} in {cycles} cycles): the test tested little"
    );
    eprintln!("kill -9 test: {accepted_total} edits and chat lines accepted, all kept");
}
