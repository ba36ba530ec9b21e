//! The NATS transport against a real `nats-server` (feature `nats`): the contract's
//! properties across two connections (as two processes would have), then what only a
//! network has — a server restart, an unreachable server, malformed messages, projects side
//! by side. Each test starts its own server ([`NatsServer`]); without `nats-server` they
//! print `skipped: nats-server not found` and pass, except under `CI=true`.

use std::sync::Arc;
use std::time::{Duration, Instant};

use viper::nats::testing::NatsServer;
use viper::nats::{subject, ConnectError, Nats, NatsOptions};
use viper::{EntityId, Sensors, StimulusKind, Transport, TransportError};

use crate::contract::{self, eventually, next, port, World};
use crate::util::{text, Test};

fn options() -> NatsOptions {
    NatsOptions {
        operation_timeout: Duration::from_secs(3),
        publish_timeout: Duration::from_millis(500),
        max_reconnect_delay: Duration::from_millis(200),
        ..NatsOptions::default()
    }
}

fn connect(server: &NatsServer, project: &str) -> Arc<Nats> {
    Arc::new(Nats::connect_with(&server.url(), project, options()).expect("connect"))
}

/// Two connections to one project on a fresh server.
fn world() -> Option<(NatsServer, World, Arc<Nats>, Arc<Nats>)> {
    let server = NatsServer::start_or_skip()?;
    let (left, right) = (connect(&server, "office3"), connect(&server, "office3"));
    let world = World {
        left: left.clone(),
        right: right.clone(),
    };
    Some((server, world, left, right))
}

#[test]
fn nats_broadcasts() {
    let Some((_server, w, ..)) = world() else {
        return;
    };
    contract::broadcasts_reach_exactly_the_entities_that_sense_their_kind(&w);
}

#[test]
fn nats_addressed() {
    let Some((_server, w, ..)) = world() else {
        return;
    };
    contract::addressed_stimuli_reach_only_their_addressee_through_its_sensors(&w);
}

#[test]
fn nats_order_and_no_loss() {
    let Some((_server, w, left, right)) = world() else {
        return;
    };
    let started = Instant::now();
    contract::order_per_sender_nothing_lost_or_duplicated(&w, 5000);
    eprintln!(
        "2 × 5000 envelopes over NATS, checked, in {:?}",
        started.elapsed()
    );
    for nats in [&left, &right] {
        let stats = nats.stats();
        assert_eq!(stats.published, 5000);
        assert_eq!(
            (
                stats.slow_consumer_events,
                stats.malformed,
                stats.failed_writes
            ),
            (0, 0, 0)
        );
    }
}

#[test]
fn nats_names() {
    let Some((_server, w, ..)) = world() else {
        return;
    };
    contract::names_are_unique_across_transports_and_freed_on_detach(&w);
}

#[test]
fn nats_detach() {
    let Some((_server, w, ..)) = world() else {
        return;
    };
    contract::detach_closes_the_mailbox(&w);
}

#[test]
fn nats_actors() {
    let Some((_server, w, ..)) = world() else {
        return;
    };
    contract::actors_answer_across_transports(&w);
}

#[test]
fn names_are_freed_when_a_transport_is_dropped() {
    let Some(server) = NatsServer::start_or_skip() else {
        return;
    };
    let (left, right) = (connect(&server, "p"), connect(&server, "p"));
    let on_left: Arc<dyn Transport<Test>> = left.clone();
    let (id, _inbox) = on_left
        .attach(viper::Registration {
            name: "lighting".into(),
            kind: viper::EntityKind::AutonomousObject,
            sensors: Sensors::ALL,
        })
        .unwrap();
    let on_right: Arc<dyn Transport<Test>> = right;
    assert_eq!(on_right.lookup("lighting"), Some(id));
    drop(on_left);
    drop(left);
    assert_eq!(on_right.lookup("lighting"), None);
}

/// A server killed and started again on the same port and store: the connections come
/// back, the subscriptions and the directory with them, and envelopes flow again, in order.
#[test]
fn a_server_restart_is_survived() {
    let Some((mut server, w, left, right)) = world() else {
        return;
    };
    let a = port(&w.left, "a", Sensors::NONE);
    let b = port(&w.right, "b", Sensors::of(&[StimulusKind::Text]));
    a.emit(text("before")).unwrap();
    assert_eq!(next(&b, "before").stimulus, text("before"));

    server.restart().expect("restart");
    let back = Instant::now();
    eventually("both connections are back", || {
        left.is_connected() && right.is_connected()
    });
    // b's subscription is back once a probe gets through (probes sent before it are lost:
    // core NATS is at most once across a reconnection).
    let mut probes = 0;
    eventually("a probe gets through", || {
        probes += 1;
        let _ = a.emit(text("probe"));
        b.recv_timeout(Duration::from_millis(50)).is_some()
    });
    while b.recv_timeout(Duration::from_millis(100)).is_some() {}
    eprintln!(
        "reconnected and delivering {:?} after the restart ({probes} probes)",
        back.elapsed()
    );
    for i in 0..200 {
        a.emit(text(&format!("after {i}"))).unwrap();
    }
    for i in 0..200 {
        assert_eq!(next(&b, "after").stimulus, text(&format!("after {i}")));
    }
    assert!(left.stats().disconnects >= 1 && right.stats().disconnects >= 1);
    // The directory survived (names, on disk) and takes new entities.
    assert_eq!(w.right.lookup("a"), Some(a.id()));
    let c = port(&w.right, "c", Sensors::of(&[StimulusKind::Text]));
    a.emit(text("to c")).unwrap();
    assert_eq!(next(&c, "c").stimulus, text("to c"));
}

/// A name detached while the server was away is freed once it is back.
#[test]
fn a_name_detached_while_away_is_freed_when_the_server_is_back() {
    let Some((mut server, w, left, right)) = world() else {
        return;
    };
    let lighting = port(&w.left, "lighting", Sensors::ALL);
    server.kill();
    eventually("the client notices", || !left.is_connected());
    drop(lighting);
    server.restart().expect("restart");
    // (`lookup` is `None` while unreachable too: wait for the connections first.)
    eventually("both connections are back", || {
        left.is_connected() && right.is_connected()
    });
    eventually("the name is free again", || {
        w.right.lookup("lighting").is_none()
    });
    let again = port(&w.right, "lighting", Sensors::ALL);
    assert_eq!(w.left.lookup("lighting"), Some(again.id()));
}

/// With the server gone, every operation fails with `Unreachable`, promptly; none blocks.
#[test]
fn an_unreachable_server_is_an_error_not_a_hang() {
    let Some((mut server, w, left, _right)) = world() else {
        return;
    };
    let a = port(&w.left, "a", Sensors::NONE);
    server.kill();
    eventually("the client notices", || !left.is_connected());
    let started = Instant::now();
    assert!(matches!(
        a.emit(text("lost")),
        Err(TransportError::Unreachable(_))
    ));
    assert!(matches!(
        w.left.attach(viper::Registration {
            name: "late".into(),
            kind: viper::EntityKind::Avatar,
            sensors: Sensors::ALL,
        }),
        Err(TransportError::Unreachable(_))
    ));
    assert_eq!(w.left.lookup("a"), None);
    assert!(
        started.elapsed() < Duration::from_secs(1),
        "{:?}",
        started.elapsed()
    );
    // Detaching while away does not wait for the server (the name is freed once it is back).
    let started = Instant::now();
    drop(a);
    assert!(
        started.elapsed() < Duration::from_secs(1),
        "{:?}",
        started.elapsed()
    );
    // Connecting to nothing fails with a clear error.
    let url = server.url();
    drop(server);
    assert!(matches!(
        Nats::connect_with(&url, "p", options()),
        Err(ConnectError::Unreachable(_))
    ));
}

/// Messages on the project's subjects that are not envelopes are counted and dropped; the
/// receiver goes on.
#[test]
fn malformed_messages_are_dropped() {
    let Some((_server, w, _left, right)) = world() else {
        return;
    };
    let b = port(&w.right, "b", Sensors::of(&[StimulusKind::Text]));
    let a = port(&w.left, "a", Sensors::NONE);
    let raw = right.client().clone();
    let (broadcast, addressed) = (
        subject::broadcast("office3", StimulusKind::Text),
        subject::entity("office3", b.id()),
    );
    let sent = right.runtime().block_on_free(async move {
        for (s, payload) in [
            (broadcast.clone(), &b"not json"[..]),
            (broadcast, &br#"{"from":1,"to":null}"#[..]),
            (addressed, &br#"{"stimulus":{"kind":"text","body":5}}"#[..]),
        ] {
            raw.publish(s, payload.to_vec().into()).await.unwrap();
        }
        raw.flush().await.unwrap();
    });
    assert!(sent);
    a.emit(text("valid")).unwrap();
    assert_eq!(next(&b, "the valid one").stimulus, text("valid"));
    eventually("three counted", || right.stats().malformed == 3);
    assert!(b.try_recv().is_none());
}

/// Runs a future on a foreign runtime handle from a plain thread.
trait BlockOnFree {
    fn block_on_free(&self, future: impl std::future::Future<Output = ()> + Send + 'static)
        -> bool;
}

impl BlockOnFree for tokio::runtime::Handle {
    fn block_on_free(
        &self,
        future: impl std::future::Future<Output = ()> + Send + 'static,
    ) -> bool {
        let (tx, rx) = std::sync::mpsc::channel();
        self.spawn(async move {
            future.await;
            let _ = tx.send(());
        });
        rx.recv_timeout(Duration::from_secs(5)).is_ok()
    }
}

/// An envelope over the server's `max_payload` (1 MB by default) is refused, not sent.
#[test]
fn an_envelope_over_max_payload_is_unsendable() {
    let Some((_server, w, ..)) = world() else {
        return;
    };
    let a = port(&w.left, "a", Sensors::NONE);
    let b = port(&w.right, "b", Sensors::ALL);
    let big = "x".repeat(1 << 20);
    assert!(matches!(
        a.emit(text(&big)),
        Err(TransportError::Unsendable(_))
    ));
    let fits = "x".repeat(1 << 19);
    a.emit(text(&fits)).unwrap();
    assert_eq!(next(&b, "half a megabyte").stimulus, text(&fits));
}

/// A blocking call from a task on the transport's own runtime is refused, not a deadlock.
#[test]
fn calls_from_the_transports_own_runtime_are_refused() {
    let Some(server) = NatsServer::start_or_skip() else {
        return;
    };
    let nats = connect(&server, "p");
    let (tx, rx) = std::sync::mpsc::channel();
    let inner = nats.clone();
    nats.runtime().spawn(async move {
        let on: &dyn Transport<Test> = &*inner;
        let _ = tx.send(on.attach(viper::Registration {
            name: "inside".into(),
            kind: viper::EntityKind::Avatar,
            sensors: Sensors::ALL,
        }));
    });
    let answer = rx
        .recv_timeout(Duration::from_secs(2))
        .expect("an answer, at once");
    assert!(
        matches!(answer, Err(TransportError::Closed(_))),
        "{answer:?}"
    );
}

#[test]
fn projects_are_isolated() {
    let Some(server) = NatsServer::start_or_skip() else {
        return;
    };
    let alpha: Arc<dyn Transport<Test>> = connect(&server, "alpha");
    let beta: Arc<dyn Transport<Test>> = connect(&server, "beta");
    let a = port(&alpha, "session", Sensors::ALL);
    let b = port(&beta, "session", Sensors::ALL);
    let a2 = port(&alpha, "viewer", Sensors::ALL);
    assert_eq!(beta.lookup("viewer"), None);
    b.emit(text("beta only")).unwrap();
    a.emit(text("alpha only")).unwrap();
    assert_eq!(next(&a2, "alpha").stimulus, text("alpha only"));
    std::thread::sleep(Duration::from_millis(100));
    assert!(a2.try_recv().is_none() && a.try_recv().is_none());
    assert!(matches!(
        Nats::connect_with(&server.url(), "has.dot", options()),
        Err(ConnectError::InvalidProject(_))
    ));
}

#[test]
fn subjects_and_keys() {
    assert_eq!(
        subject::broadcast("office3", StimulusKind::Shape),
        "provis.office3.b.shape"
    );
    assert_eq!(
        subject::entity("office3", EntityId(42)),
        "provis.office3.e.42"
    );
    assert_eq!(
        subject::directory_bucket("office3"),
        "provis_office3_entities"
    );
    for name in ["lighting", "avatar:ana", "", "a.b c=d", "é😀", "n.=41"] {
        let key = subject::name_key(name);
        assert!(
            key.bytes()
                .all(|b| b.is_ascii_alphanumeric() || b"-_=.".contains(&b)),
            "{key}"
        );
        assert_eq!(subject::key_name(&key).as_deref(), Some(name), "{key}");
    }
    assert_eq!(subject::name_key("avatar:ana"), "n.avatar=3Aana");
    assert_ne!(subject::name_key("a=3A"), subject::name_key("a:"));
    assert_eq!(subject::key_name("id"), None);
    assert_eq!(subject::key_name("n.=4"), None);
    assert!(subject::is_valid_project("office-3_b"));
    for bad in ["", "a.b", "a b", "a*", "a>", &"x".repeat(65)] {
        assert!(!subject::is_valid_project(bad), "{bad:?}");
    }
}
