//! The store on real SQLite files: import, journal, reload, snapshots, past revisions,
//! history, chat, solutions, schema versions and damaged rows.

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};

use glam::Vec3;
use scene::{MaterialPatch, Scene, Transform};

use super::identity;
use super::*;
use crate::session::{Millis, Order, Role, Session, SessionConfig};

const ROOM: &str = r#"#VRML V2.0 utf8
DEF Room Transform { children [
  DEF Floor Shape { geometry Box { size 4 0.1 4 } }
  DEF Table Transform { children [
    DEF TableTop Shape {
      appearance Appearance { material DEF Oak Material { diffuseColor 0.6 0.4 0.2 } }
      geometry Box { size 1 0.05 1 }
    }
  ] }
  DEF Chair Transform { translation 1 0 0 children [ Shape { geometry Box { size 0.4 0.4 0.4 } } ] }
] }
"#;

fn room() -> Scene {
    let world =
        vrml97::load_str("room.wrl", ROOM, &vrml97::LoadOptions::default()).expect("room parses");
    scene::vrml::from_world(&world, None, &Default::default()).expect("room imports")
}

/// A fresh folder under the system's temporary folder (removed when dropped).
pub(crate) struct TempDir(pub PathBuf);

impl TempDir {
    pub(crate) fn new(tag: &str) -> TempDir {
        static NEXT: AtomicU64 = AtomicU64::new(0);
        let dir = std::env::temp_dir().join(format!(
            "provis-store-{tag}-{}-{}",
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&dir);
        TempDir(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn mv(object: &str, x: f32) -> Order {
    Order::Move {
        object: object.into(),
        transform: Transform::from_translation(Vec3::new(x, 0.0, 0.0)),
    }
}

/// A session on the room with one designer, and a store holding the room as `room`.
fn setup(dir: &TempDir) -> (Store, ProjectId, Session, crate::session::UserId) {
    let mut store = Store::open(&dir.0).expect("store opens");
    let scene = room();
    let id = store.create_project("room", &scene).expect("imports");
    let mut session = Session::new(scene, SessionConfig::default());
    let (ana, _) = session
        .join("Ana", Role::Designer, Millis(0))
        .expect("joins");
    (store, id, session, ana)
}

/// Submits and records an order, as the server does.
fn submit(
    store: &mut Store,
    id: ProjectId,
    s: &mut Session,
    user: crate::session::UserId,
    o: Order,
) {
    let accepted = s.submit(user, o, Millis(1)).expect("accepted");
    let names = |u| s.avatar(u).map_or("?".into(), |a| a.name.clone());
    store
        .record(id, &accepted.events, names, s.scene())
        .expect("recorded");
}

#[test]
fn a_project_reloads_as_it_was_left() {
    let dir = TempDir::new("reload");
    let (mut store, id, mut s, ana) = setup(&dir);
    submit(&mut store, id, &mut s, ana, mv("Chair", 2.0));
    submit(
        &mut store,
        id,
        &mut s,
        ana,
        Order::Chat {
            text: "moved the chair".into(),
        },
    );
    submit(
        &mut store,
        id,
        &mut s,
        ana,
        Order::SetMaterial {
            target: "Oak".into(),
            patch: MaterialPatch {
                reflectance: Some([0.2, 0.3, 0.4]),
                ..Default::default()
            },
        },
    );
    submit(
        &mut store,
        id,
        &mut s,
        ana,
        Order::Remove {
            object: "Table".into(),
        },
    );
    // Events that are not kept (a camera move) do not reach the store.
    let camera = s
        .submit(
            ana,
            Order::Camera {
                pose: viper::Pose::default(),
            },
            Millis(2),
        )
        .expect("camera");
    store
        .record(id, &camera.events, |_| "Ana".into(), s.scene())
        .expect("nothing to keep");
    drop(store);

    let store = Store::open(&dir.0).expect("reopens");
    let loaded = store.load("room", 50).expect("loads");
    assert_eq!(loaded.id, id);
    assert_eq!(
        &loaded.scene,
        s.scene(),
        "the rebuilt scene equals the session's"
    );
    assert!(loaded.scene.find("Table").is_none());
    // The last kept revision is the last change's (the camera's event came after it).
    assert_eq!(loaded.revision, s.revision() - 1);
    assert_eq!(loaded.chat.len(), 1);
    assert_eq!(loaded.chat[0].author, "Ana");
    assert_eq!(loaded.chat[0].text, "moved the chair");

    // A session resumed from it continues the revisions.
    let chat = loaded
        .chat
        .iter()
        .map(|c| (c.author.clone(), c.text.clone()));
    let mut resumed = Session::resume(
        loaded.scene,
        SessionConfig::default(),
        loaded.revision,
        chat,
    );
    let (_, events) = resumed.join("Bob", Role::Viewer, Millis(0)).expect("joins");
    assert_eq!(events[0].revision, loaded.revision + 1);
    assert_eq!(resumed.snapshot().chat[0].text, "moved the chair");
}

#[test]
fn history_lists_changes_newest_first_and_past_revisions_rebuild() {
    let dir = TempDir::new("history");
    let (mut store, id, mut s, ana) = setup(&dir);
    let original = s.scene().clone();
    submit(&mut store, id, &mut s, ana, mv("Chair", 2.0));
    let after_first = s.scene().clone();
    let first = s.revision();
    submit(&mut store, id, &mut s, ana, mv("Chair", 3.0));
    submit(
        &mut store,
        id,
        &mut s,
        ana,
        Order::Remove {
            object: "Chair".into(),
        },
    );

    let history = store.history("room", 10, None).expect("history");
    let verbs: Vec<&str> = history.iter().map(|h| h.verb.as_str()).collect();
    assert_eq!(verbs, ["remove", "move", "move"]);
    assert!(history
        .iter()
        .all(|h| h.author == "Ana" && h.targets == ["Chair"]));
    assert!(history.windows(2).all(|w| w[0].revision > w[1].revision));
    // Paging: before the newest.
    let older = store
        .history("room", 10, Some(history[0].revision))
        .expect("page");
    assert_eq!(older.len(), 2);

    assert_eq!(store.scene_at("room", 0).expect("rev 0"), original);
    assert_eq!(store.scene_at("room", first).expect("first"), after_first);
    assert!(store
        .scene_at("room", s.revision())
        .expect("now")
        .find("Chair")
        .is_none());
    assert!(matches!(
        store.scene_at("room", s.revision() + 10),
        Err(StoreError::UnknownRevision { .. })
    ));
    assert!(matches!(
        store.load("nope", 1),
        Err(StoreError::UnknownProject(_))
    ));
    assert!(matches!(
        store.create_project("room", &original),
        Err(StoreError::ProjectExists(_))
    ));
}

#[test]
fn snapshots_are_taken_and_used() {
    let dir = TempDir::new("snapshots");
    let (mut store, id, mut s, ana) = setup(&dir);
    let n = 2 * SNAPSHOT_EVERY + 7;
    for k in 0..n {
        submit(&mut store, id, &mut s, ana, mv("Chair", k as f32 * 0.01));
    }
    let snapshots: i64 = store
        .conn
        .query_row("SELECT COUNT(*) FROM snapshots", [], |r| r.get(0))
        .expect("count");
    assert_eq!(
        snapshots, 3,
        "the import and one per {SNAPSHOT_EVERY} changes"
    );
    let loaded = store.load("room", 5).expect("loads");
    assert_eq!(&loaded.scene, s.scene());
    // A revision between snapshots rebuilds from the one before it.
    let mid = store
        .history("room", 1, Some(SNAPSHOT_EVERY * 2))
        .expect("h")[0]
        .revision;
    let scene = store.scene_at("room", mid).expect("mid");
    let chair = scene.find("Chair").expect("chair");
    let x = scene.get(chair).expect("object").transform.translation.x;
    // Revision 1 is Ana's join; move k has revision k + 2.
    assert!(
        (x - (mid - 2) as f32 * 0.01).abs() < 1e-6,
        "x = {x} at revision {mid}"
    );
}

#[test]
fn solutions_are_kept_per_scene_revision_and_pruned() {
    let dir = TempDir::new("solutions");
    let (mut store, id, _, _) = setup(&dir);
    for r in 0..(KEPT_SOLUTIONS as u64 + 3) {
        store
            .save_solution(id, r, "{}", &[r as u8; 16])
            .expect("saved");
    }
    assert!(store.solution(id, 0).expect("query").is_none(), "pruned");
    let newest = KEPT_SOLUTIONS as u64 + 2;
    let (settings, data) = store.solution(id, newest).expect("query").expect("kept");
    assert_eq!(settings, "{}");
    assert_eq!(data, vec![newest as u8; 16]);
}

#[test]
fn a_newer_schema_and_a_damaged_change_are_refused_clearly() {
    let dir = TempDir::new("damage");
    let (mut store, id, mut s, ana) = setup(&dir);
    submit(&mut store, id, &mut s, ana, mv("Chair", 2.0));
    store
        .conn
        .execute("UPDATE changes SET batch = '[{\"Nope\":1}]'", [])
        .expect("damage");
    let err = store.load("room", 1).expect_err("damaged").to_string();
    assert!(err.contains("does not decode"), "{err}");
    assert!(err.contains(FILE_NAME), "names the file: {err}");
    store
        .conn
        .pragma_update(None, "user_version", schema::VERSION + 1)
        .expect("bump");
    drop(store);
    let err = Store::open(&dir.0).expect_err("newer").to_string();
    assert!(err.contains("newer"), "{err}");
}

#[test]
fn the_store_is_in_wal_mode_with_full_sync() {
    let dir = TempDir::new("pragmas");
    let store = Store::open(&dir.0).expect("opens");
    let mode: String = store
        .conn
        .query_row("PRAGMA journal_mode", [], |r| r.get(0))
        .expect("mode");
    let sync: i64 = store
        .conn
        .query_row("PRAGMA synchronous", [], |r| r.get(0))
        .expect("sync");
    assert_eq!(mode, "wal");
    assert_eq!(sync, 2, "FULL");
}

#[test]
fn users_tokens_and_grants() {
    let dir = TempDir::new("users");
    let mut store = Store::open(&dir.0).expect("opens");
    assert!(!store.has_users().expect("count"));
    let (ana, token) = store.add_user("Ana", Role::Designer).expect("added");
    assert_eq!(token.len(), 64);
    assert!(token.chars().all(|c| c.is_ascii_hexdigit()));
    assert!(store.has_users().expect("count"));
    // Only the hash is kept.
    let stored: Vec<String> = {
        let mut q = store.conn.prepare("SELECT hash FROM tokens").expect("q");
        q.query_map([], |r| r.get(0))
            .expect("rows")
            .collect::<rusqlite::Result<_>>()
            .expect("hashes")
    };
    assert_eq!(stored, [identity::token_hash(&token)]);
    assert_ne!(stored[0], token);
    let bytes = std::fs::read(store.path()).unwrap_or_default();
    let wal = std::fs::read(store.path().with_extension("sqlite-wal")).unwrap_or_default();
    let hay = [bytes, wal].concat();
    assert!(
        !hay.windows(token.len()).any(|w| w == token.as_bytes()),
        "the token is nowhere in the files"
    );

    let who = store.authenticate(&token).expect("query").expect("known");
    assert_eq!(who.user, ana);
    assert_eq!(who.kind, "api");
    assert!(store
        .authenticate(&"0".repeat(64))
        .expect("query")
        .is_none());
    let mut forged = token.clone();
    forged.replace_range(0..1, if &token[0..1] == "a" { "b" } else { "a" });
    assert!(store.authenticate(&forged).expect("query").is_none());

    store.grant("Ana", "office", Role::Viewer).expect("granted");
    let ana = store.user("Ana").expect("q").expect("there");
    assert_eq!(ana.role_on("office"), Some(Role::Viewer));
    assert_eq!(ana.role_on("house"), Some(Role::Designer));
    assert!(matches!(
        store.add_user("Ana", Role::Admin),
        Err(StoreError::UserExists(_))
    ));
    assert!(matches!(
        store.add_user("  ", Role::Admin),
        Err(StoreError::BadName(_))
    ));
    assert!(matches!(
        store.add_user("a\u{7}b", Role::Admin),
        Err(StoreError::BadName(_))
    ));

    store.remove_user("Ana").expect("removed");
    assert!(
        store.authenticate(&token).expect("query").is_none(),
        "tokens go with the user"
    );
    assert!(matches!(
        store.remove_user("Ana"),
        Err(StoreError::UnknownUser(_))
    ));
}

#[test]
fn invitations_are_used_once_and_expire() {
    let dir = TempDir::new("invite");
    let mut store = Store::open(&dir.0).expect("opens");
    let inv = store
        .invite(Role::Participant, Some("office"), 60_000)
        .expect("made");
    assert_eq!(
        store.invitation(&inv.token).expect("q"),
        Some((Role::Participant, Some("office".into())))
    );
    let (bob, session) = store.redeem(&inv.token, "Bob").expect("redeemed");
    assert_eq!(bob.role_on("office"), Some(Role::Participant));
    assert_eq!(
        bob.role_on("house"),
        None,
        "an invitation for one project opens only it"
    );
    let who = store.authenticate(&session).expect("q").expect("a session");
    assert_eq!(who.kind, "session");
    assert!(who.expires_ms.is_some());
    assert!(
        matches!(
            store.redeem(&inv.token, "Carl"),
            Err(StoreError::BadInvitation)
        ),
        "once"
    );
    assert!(store.invitation(&inv.token).expect("q").is_none());

    let expired = store.invite(Role::Admin, None, -1).expect("made");
    assert!(matches!(
        store.redeem(&expired.token, "Eve"),
        Err(StoreError::BadInvitation)
    ));
    assert!(matches!(
        store.redeem(&"f".repeat(64), "Eve"),
        Err(StoreError::BadInvitation)
    ));
    let taken = store.invite(Role::Admin, None, 60_000).expect("made");
    assert!(matches!(
        store.redeem(&taken.token, "Bob"),
        Err(StoreError::UserExists(_))
    ));
    assert!(
        store.invitation(&taken.token).expect("q").is_some(),
        "a refused name does not use it"
    );

    store.end_session(&session).expect("signed out");
    assert!(store.authenticate(&session).expect("q").is_none());
}

#[test]
fn protection_profiles_are_kept() {
    let dir = TempDir::new("profiles");
    let (mut store, id, mut s, _) = setup(&dir);
    let (ada, _) = s.join("Ada", Role::Admin, Millis(0)).expect("joins");
    let profile = crate::session::Protection {
        move_: Some(crate::session::Rule {
            role: None,
            users: vec!["Ana".into()],
        }),
        ..Default::default()
    };
    let set = |p| Order::Protect {
        object: "Chair".into(),
        profile: p,
    };
    submit(&mut store, id, &mut s, ada, set(Some(profile.clone())));
    let loaded = store.load("room", 5).expect("loads");
    assert_eq!(loaded.profiles.get("Chair"), Some(&profile));
    submit(&mut store, id, &mut s, ada, set(None));
    assert!(store.load("room", 5).expect("loads").profiles.is_empty());
}
