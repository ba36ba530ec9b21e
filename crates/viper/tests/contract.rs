//! The [`Transport`] contract as properties any transport must have, written once and run
//! on [`InProcess`] here and on two NATS connections in `nats.rs`: routing by kind and by
//! address, sender exclusion, order per sender, nothing lost or duplicated, names unique
//! across transports, detach.
//!
//! A [`World`] is two transports onto one bus (the same `InProcess` twice, or two
//! connections as two processes would have). Delivery may be asynchronous, so receivers
//! wait (bounded); "nothing else arrived" is checked with a marker the same sender sends
//! last: order per sender means anything sent before it would have come first.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::{Duration, Instant};

use viper::{
    EntityKind, InProcess, Port, Registration, Sensors, StimulusKind, Transport, TransportError,
};

use crate::util::{info, text, Bus, Echo, Envelope, Stimulus, Test};

/// Two transports onto one bus.
pub(crate) struct World {
    pub(crate) left: Arc<dyn Transport<Test>>,
    pub(crate) right: Arc<dyn Transport<Test>>,
}

/// How long a receiver waits for what it must get.
const PATIENCE: Duration = Duration::from_secs(10);

impl World {
    pub(crate) fn in_process() -> World {
        let transport: Arc<dyn Transport<Test>> = Arc::new(InProcess::new());
        World {
            left: transport.clone(),
            right: transport,
        }
    }
}

pub(crate) fn port(on: &Arc<dyn Transport<Test>>, name: &str, sensors: Sensors) -> Port<Test> {
    Port::attach(
        on.clone(),
        Registration {
            name: name.into(),
            kind: EntityKind::Avatar,
            sensors,
        },
    )
    .unwrap_or_else(|e| panic!("attach {name}: {e}"))
}

/// The next envelope, waiting at most [`PATIENCE`].
pub(crate) fn next(port: &Port<Test>, what: &str) -> Arc<Envelope> {
    port.recv_timeout(PATIENCE)
        .unwrap_or_else(|| panic!("{what}: nothing arrived within {PATIENCE:?}"))
}

/// The stimuli that arrive up to and including `last`.
fn until(port: &Port<Test>, last: &Stimulus, what: &str) -> Vec<Stimulus> {
    let mut got = Vec::new();
    loop {
        let envelope = next(port, what);
        got.push(envelope.stimulus.clone());
        if &envelope.stimulus == last {
            return got;
        }
    }
}

fn texture(name: &str, version: u64) -> Stimulus {
    Stimulus::Texture {
        name: name.into(),
        version,
    }
}

/// Polls `condition` until it holds, at most [`PATIENCE`].
pub(crate) fn eventually(what: &str, mut condition: impl FnMut() -> bool) {
    let deadline = Instant::now() + PATIENCE;
    while !condition() {
        assert!(Instant::now() < deadline, "{what}: not within {PATIENCE:?}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

pub(crate) fn broadcasts_reach_exactly_the_entities_that_sense_their_kind(w: &World) {
    let sender = port(&w.left, "sender", Sensors::ALL);
    let viewer = port(&w.right, "viewer", Sensors::of(&[StimulusKind::Texture]));
    let chat = port(&w.left, "chat", Sensors::of(&[StimulusKind::Text]));
    let everything = port(&w.right, "everything", Sensors::ALL);
    let deaf = port(&w.right, "deaf", Sensors::NONE);
    sender.emit(texture("floor", 1)).unwrap();
    sender.emit(text("hello")).unwrap();
    sender.emit(texture("end", 0)).unwrap();
    sender.emit(text("end")).unwrap();
    sender.send(sender.id(), text("to myself")).unwrap();
    assert_eq!(
        until(&viewer, &texture("end", 0), "viewer"),
        [texture("floor", 1), texture("end", 0)]
    );
    assert_eq!(
        until(&chat, &text("end"), "chat"),
        [text("hello"), text("end")]
    );
    assert_eq!(
        until(&everything, &text("end"), "everything"),
        [
            texture("floor", 1),
            text("hello"),
            texture("end", 0),
            text("end")
        ]
    );
    // The sender senses every kind but not its own broadcasts; an envelope it addresses to
    // itself does reach it, and it is the first thing it gets.
    let own = next(&sender, "sender");
    assert_eq!(own.stimulus, text("to myself"));
    assert_eq!(own.to, Some(sender.id()));
    std::thread::sleep(Duration::from_millis(50));
    assert!(deaf.try_recv().is_none());
    assert!(sender.try_recv().is_none());
}

pub(crate) fn addressed_stimuli_reach_only_their_addressee_through_its_sensors(w: &World) {
    let a = port(&w.left, "a", Sensors::ALL);
    let b = port(&w.right, "b", Sensors::ALL);
    let c = port(&w.right, "c", Sensors::of(&[StimulusKind::Report]));
    a.send(b.id(), text("to b")).unwrap();
    let got = next(&b, "b");
    assert_eq!((got.from, got.to, got.sequence), (a.id(), Some(b.id()), 1));
    // c has no text sensor: it never perceives a text, even addressed to it.
    a.send(c.id(), text("to c")).unwrap();
    a.send(c.id(), info("report")).unwrap();
    let got = next(&c, "c");
    assert_eq!((got.sequence, &got.stimulus), (3, &info("report")));
    // Nothing else reached b or a.
    a.send(b.id(), text("end")).unwrap();
    assert_eq!(next(&b, "b").stimulus, text("end"));
    a.send(a.id(), text("self")).unwrap();
    assert_eq!(next(&a, "a").stimulus, text("self"));
}

/// Two senders (one per transport) each send `n` envelopes, broadcasts and addressed ones
/// mixed, to three receivers with different sensors; every receiver gets exactly what it
/// perceives — nothing lost, nothing twice — in each sender's order.
pub(crate) fn order_per_sender_nothing_lost_or_duplicated(w: &World, n: u64) {
    let r1 = port(&w.left, "r1", Sensors::ALL);
    let r2 = port(&w.right, "r2", Sensors::of(&[StimulusKind::Text]));
    let r3 = port(&w.right, "r3", Sensors::of(&[StimulusKind::Report]));
    let s1 = port(&w.left, "s1", Sensors::NONE);
    let s2 = port(&w.right, "s2", Sensors::NONE);
    let ids = (r1.id(), r2.id());
    // What each sender sends at step i: (addressee, stimulus).
    let plan = move |i: u64| -> (Option<viper::EntityId>, Stimulus) {
        match i % 4 {
            0 => (None, text(&i.to_string())),
            1 => (Some(ids.0), info(i.to_string())),
            2 => (None, info(i.to_string())),
            _ => (Some(ids.1), text(&i.to_string())),
        }
    };
    std::thread::scope(|scope| {
        for sender in [&s1, &s2] {
            scope.spawn(move || {
                for i in 0..n {
                    let (to, stimulus) = plan(i);
                    match to {
                        Some(to) => sender.send(to, stimulus),
                        None => sender.emit(stimulus),
                    }
                    .unwrap();
                }
            });
        }
    });
    // Sequence i + 1 is step i.
    let expected = |receiver: &Port<Test>, sensors: Sensors| -> Vec<u64> {
        (0..n)
            .filter(|&i| {
                let (to, stimulus) = plan(i);
                sensors.accepts(stimulus.kind()) && to.is_none_or(|to| to == receiver.id())
            })
            .map(|i| i + 1)
            .collect()
    };
    for (receiver, sensors, name) in [
        (&r1, Sensors::ALL, "r1"),
        (&r2, Sensors::of(&[StimulusKind::Text]), "r2"),
        (&r3, Sensors::of(&[StimulusKind::Report]), "r3"),
    ] {
        let want = expected(receiver, sensors);
        let (mut from1, mut from2) = (Vec::new(), Vec::new());
        while from1.len() + from2.len() < 2 * want.len() {
            let envelope = next(receiver, name);
            let (step, stimulus) = (envelope.sequence - 1, &envelope.stimulus);
            assert_eq!(
                (envelope.to, stimulus),
                (plan(step).0, &plan(step).1),
                "{name}: the stimulus matches its sequence"
            );
            if envelope.from == s1.id() {
                from1.push(envelope.sequence);
            } else {
                assert_eq!(envelope.from, s2.id(), "{name}: from a sender");
                from2.push(envelope.sequence);
            }
        }
        assert_eq!(from1, want, "{name}: s1's envelopes, each once, in order");
        assert_eq!(from2, want, "{name}: s2's envelopes, each once, in order");
    }
    // Nothing more (no duplicate after the last one).
    std::thread::sleep(Duration::from_millis(100));
    for receiver in [&r1, &r2, &r3] {
        assert!(receiver.try_recv().is_none());
    }
}

pub(crate) fn names_are_unique_across_transports_and_freed_on_detach(w: &World) {
    let first = port(&w.left, "avatar:ana ö", Sensors::ALL);
    let taken = Port::attach(
        w.right.clone(),
        Registration {
            name: "avatar:ana ö".into(),
            kind: EntityKind::Avatar,
            sensors: Sensors::ALL,
        },
    );
    assert!(matches!(taken, Err(TransportError::NameTaken(ref n)) if n == "avatar:ana ö"));
    let id = first.id();
    assert_eq!(w.left.lookup("avatar:ana ö"), Some(id));
    assert_eq!(w.right.lookup("avatar:ana ö"), Some(id));
    assert_eq!(w.right.lookup("avatar:ana"), None);
    let witness = port(&w.right, "witness", Sensors::ALL);
    let near = port(&w.left, "near", Sensors::ALL);
    drop(first);
    assert_eq!(w.left.lookup("avatar:ana ö"), None);
    assert_eq!(w.right.lookup("avatar:ana ö"), None);
    let again = port(&w.right, "avatar:ana ö", Sensors::ALL);
    assert_ne!(again.id(), id, "ids are never reused");
    assert_eq!(w.left.lookup("avatar:ana ö"), Some(again.id()));
    // Sending to the departed entity is an error, from its own transport at once, from the
    // other one as soon as it has heard of the departure.
    assert_eq!(
        near.send(id, text("gone")),
        Err(TransportError::UnknownEntity(id))
    );
    eventually("the other transport hears of the departure", || {
        witness.send(id, text("gone")) == Err(TransportError::UnknownEntity(id))
    });
    // The new holder of the name is reachable.
    witness.send(again.id(), text("hi")).unwrap();
    assert_eq!(next(&again, "again").stimulus, text("hi"));
}

pub(crate) fn detach_closes_the_mailbox(w: &World) {
    let sender = port(&w.left, "sender", Sensors::NONE);
    let (id, inbox) = w
        .right
        .attach(Registration {
            name: "leaving".into(),
            kind: EntityKind::VisibleObject,
            sensors: Sensors::of(&[StimulusKind::Text]),
        })
        .unwrap();
    sender.emit(text("before")).unwrap();
    let got = inbox.recv_timeout(PATIENCE).expect("before");
    assert_eq!(got.stimulus, text("before"));
    w.right.detach(id);
    assert!(inbox.recv().is_none(), "closed once drained");
    assert_eq!(w.left.lookup("leaving"), None);
    // Publishing as a detached entity is refused.
    let late = Envelope {
        from: id,
        to: None,
        sequence: 2,
        timestamp: viper::Timestamp::now(),
        stimulus: text("late"),
    };
    assert_eq!(
        w.right.publish(Arc::new(late)),
        Err(TransportError::NotAttached(id))
    );
}

pub(crate) fn actors_answer_across_transports(w: &World) {
    let mut bus = Bus::with_transport(w.right.clone());
    let dropped = Arc::new(AtomicBool::new(false));
    let echo = bus
        .spawn(Echo {
            sensors: Sensors::of(&[StimulusKind::Text]),
            dropped: dropped.clone(),
        })
        .unwrap();
    let user = port(&w.left, "user", Sensors::ALL);
    assert_eq!(w.left.lookup("echo"), Some(echo));
    for i in 0..20 {
        user.send(echo, text(&format!("ping {i}"))).unwrap();
    }
    for i in 0..20 {
        let reply = next(&user, "echo's reply");
        assert_eq!((reply.from, reply.to), (echo, Some(user.id())));
        assert_eq!(reply.stimulus, text(&format!("ping {i}")));
    }
    drop(bus);
    assert!(dropped.load(std::sync::atomic::Ordering::SeqCst));
    assert_eq!(w.left.lookup("echo"), None);
}

#[test]
fn in_process_broadcasts() {
    broadcasts_reach_exactly_the_entities_that_sense_their_kind(&World::in_process());
}

#[test]
fn in_process_addressed() {
    addressed_stimuli_reach_only_their_addressee_through_its_sensors(&World::in_process());
}

#[test]
fn in_process_order_and_no_loss() {
    order_per_sender_nothing_lost_or_duplicated(&World::in_process(), 2000);
}

#[test]
fn in_process_names() {
    names_are_unique_across_transports_and_freed_on_detach(&World::in_process());
}

#[test]
fn in_process_detach() {
    detach_closes_the_mailbox(&World::in_process());
}

#[test]
fn in_process_actors() {
    actors_answer_across_transports(&World::in_process());
}
