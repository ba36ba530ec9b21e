//! Routing by kind and by address, on stepped entities and ports.

use std::sync::Arc;

use viper::{
    EntityKind, InProcess, Registration, Sensors, StimulusKind, Transport, TransportError,
};

use crate::util::{info, text, Bus, Effector, Envelope, Order, Recorder, Shape, Stimulus, Test};

fn texture(name: &str, version: u64) -> Stimulus {
    Stimulus::Texture {
        name: name.into(),
        version,
    }
}

#[test]
fn broadcasts_reach_exactly_the_entities_that_sense_their_kind() {
    let bus = Bus::in_process();
    let sender = bus
        .port("sender", EntityKind::AutonomousObject, Sensors::ALL)
        .unwrap();
    let textures = bus
        .port(
            "viewer",
            EntityKind::Avatar,
            Sensors::of(&[StimulusKind::Texture]),
        )
        .unwrap();
    let texts = bus
        .port(
            "chat",
            EntityKind::Avatar,
            Sensors::of(&[StimulusKind::Text]),
        )
        .unwrap();
    let deaf = bus
        .port("deaf", EntityKind::VisibleObject, Sensors::NONE)
        .unwrap();
    sender.emit(texture("floor", 1)).unwrap();
    sender.emit(text("hello")).unwrap();
    assert_eq!(textures.try_recv().unwrap().stimulus, texture("floor", 1));
    assert!(textures.try_recv().is_none());
    assert_eq!(texts.try_recv().unwrap().stimulus, text("hello"));
    assert!(texts.try_recv().is_none());
    assert!(deaf.try_recv().is_none());
    // The sender perceives every kind but not its own broadcasts.
    assert!(sender.try_recv().is_none());
    drop(bus);
}

#[test]
fn addressed_stimuli_reach_only_their_addressee_and_only_through_its_sensors() {
    let bus = Bus::in_process();
    let a = bus.port("a", EntityKind::Avatar, Sensors::ALL).unwrap();
    let b = bus.port("b", EntityKind::Avatar, Sensors::ALL).unwrap();
    let c = bus
        .port(
            "c",
            EntityKind::Avatar,
            Sensors::of(&[StimulusKind::Report]),
        )
        .unwrap();
    a.send(b.id(), text("to b")).unwrap();
    let got = b.try_recv().unwrap();
    assert_eq!(got.to, Some(b.id()));
    assert_eq!(got.from, a.id());
    assert_eq!(got.sequence, 1);
    assert!(c.try_recv().is_none());
    assert!(a.try_recv().is_none());
    // c has no text sensor: it never perceives a text, even addressed to it.
    a.send(c.id(), text("to c")).unwrap();
    assert!(c.try_recv().is_none());
    a.send(c.id(), info("report")).unwrap();
    assert_eq!(c.try_recv().unwrap().sequence, 3);
}

#[test]
fn stepped_entities_handle_stimuli_when_stepped() {
    let mut bus = Bus::in_process();
    let recorder = Recorder::new("shapes", Sensors::of(&[StimulusKind::Shape]));
    let seen = recorder.seen.clone();
    let shapes = bus.add(recorder).unwrap();
    let port = bus.port("user", EntityKind::Avatar, Sensors::NONE).unwrap();
    port.emit(text("ignored")).unwrap();
    port.emit(Stimulus::Shape(Shape::WholeTree {
        revision: 0,
        vrml: "#VRML V2.0 utf8\n".into(),
    }))
    .unwrap();
    assert_eq!(bus.lookup("shapes"), Some(shapes));
    assert!(
        seen.lock().unwrap().is_empty(),
        "nothing happens until stepped"
    );
    assert_eq!(bus.run_until_quiet(10), 1);
    assert_eq!(bus.step(), 0);
    let seen = seen.lock().unwrap();
    assert_eq!(seen.len(), 1, "the text is not perceived");
    assert_eq!(seen[0].from, port.id());
    assert_eq!(seen[0].sequence, 2);
    assert_eq!(seen[0].to, None);
}

/// Counts down in idle slices, reporting each.
struct Countdown(u32);

impl viper::Entity<Test> for Countdown {
    fn name(&self) -> &str {
        "countdown"
    }
    fn kind(&self) -> EntityKind {
        EntityKind::AutonomousObject
    }
    fn sensors(&self) -> Sensors {
        Sensors::of(&[StimulusKind::Order])
    }
    fn on_start(&mut self, effector: &mut Effector) {
        effector.emit(info("started"));
    }
    fn on_stimulus(&mut self, _: &Envelope, _: &mut Effector) {
        self.0 += 2;
    }
    fn on_idle(&mut self, effector: &mut Effector) -> viper::Activity {
        if self.0 == 0 {
            return viper::Activity::Wait;
        }
        self.0 -= 1;
        effector.emit(info(self.0.to_string()));
        viper::Activity::Busy
    }
}

#[test]
fn stepped_autonomous_entities_work_between_stimuli_until_done() {
    let mut bus = Bus::in_process();
    let reports = bus
        .port(
            "log",
            EntityKind::InvisibleService,
            Sensors::of(&[StimulusKind::Report]),
        )
        .unwrap();
    let id = bus.add(Countdown(3)).unwrap();
    assert_eq!(reports.try_recv().unwrap().stimulus, info("started"));
    // A cap stops a busy entity; the rest is done by the next call.
    assert_eq!(bus.run_until_quiet(2), 2);
    assert_eq!(bus.run_until_quiet(10), 1);
    let order = Stimulus::Order(Order {
        verb: "again".into(),
        target: None,
        args: serde_json::Value::Null,
    });
    reports.send(id, order).unwrap();
    assert_eq!(bus.run_until_quiet(10), 3, "one stimulus, two slices");
    let got: Vec<_> = std::iter::from_fn(|| reports.try_recv())
        .map(|e| e.stimulus.clone())
        .collect();
    let expected: Vec<_> = ["2", "1", "0", "1", "0"].into_iter().map(info).collect();
    assert_eq!(got, expected);
}

#[test]
fn names_are_unique_and_freed_on_detach() {
    let bus = Bus::in_process();
    let a = bus
        .port("lighting", EntityKind::AutonomousObject, Sensors::ALL)
        .unwrap();
    assert!(matches!(
        bus.port("lighting", EntityKind::AutonomousObject, Sensors::ALL),
        Err(TransportError::NameTaken(_))
    ));
    let id = a.id();
    assert_eq!(bus.lookup("lighting"), Some(id));
    drop(a);
    assert_eq!(bus.lookup("lighting"), None);
    let b = bus
        .port("lighting", EntityKind::AutonomousObject, Sensors::ALL)
        .unwrap();
    assert_ne!(b.id(), id, "ids are never reused");
    // Sending to a departed entity is an error for a port, and never reaches anyone.
    assert_eq!(
        b.send(id, text("gone")),
        Err(TransportError::UnknownEntity(id))
    );
}

#[test]
fn several_buses_share_one_transport() {
    let transport: Arc<dyn Transport<Test>> = Arc::new(InProcess::new());
    let left = Bus::with_transport(transport.clone());
    let right = Bus::with_transport(transport.clone());
    let a = left.port("a", EntityKind::Avatar, Sensors::ALL).unwrap();
    let b = right.port("b", EntityKind::Avatar, Sensors::ALL).unwrap();
    a.emit(text("across")).unwrap();
    assert_eq!(b.try_recv().unwrap().stimulus, text("across"));
    let raw = viper::Port::attach(
        transport,
        Registration {
            name: "raw".into(),
            kind: EntityKind::InvisibleService,
            sensors: Sensors::of(&[StimulusKind::Text]),
        },
    )
    .unwrap();
    b.emit(text("again")).unwrap();
    assert_eq!(raw.try_recv().unwrap().from, b.id());
}

#[test]
fn sensors_are_a_set_of_kinds() {
    let s = Sensors::of(&[StimulusKind::Shape, StimulusKind::Order]);
    assert!(s.accepts(StimulusKind::Shape) && s.accepts(StimulusKind::Order));
    assert!(!s.accepts(StimulusKind::Texture));
    assert_eq!(s.kinds().count(), 2);
    assert_eq!(
        s.with(StimulusKind::Texture).kinds().collect::<Vec<_>>(),
        [
            StimulusKind::Shape,
            StimulusKind::Order,
            StimulusKind::Texture
        ]
    );
    assert_eq!(Sensors::ALL.kinds().count(), StimulusKind::ALL.len());
    assert_eq!(Sensors::NONE.kinds().count(), 0);
}
