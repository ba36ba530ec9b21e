//! Entities running as actors on their own threads.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use viper::{Activity, Entity, EntityKind, Sensors, StimulusKind};

use crate::util::{info, text, Bus, Echo, Effector, Envelope, Shape, Stimulus, Test};

const WAIT: Duration = Duration::from_secs(10);

/// A stand-in for the lighting entity of the paper's fig. 10: its shape sensor receives the
/// whole tree, then modifications; between stimuli it refines (three passes per change),
/// and its shape effector emits the logical name and version of each texture it improves.
struct Eclairagiste {
    dirty: Vec<String>,
    passes: u32,
    versions: HashMap<String, u64>,
}

impl Entity<Test> for Eclairagiste {
    fn name(&self) -> &str {
        "eclairagiste"
    }
    fn kind(&self) -> EntityKind {
        EntityKind::AutonomousObject
    }
    fn sensors(&self) -> Sensors {
        Sensors::of(&[StimulusKind::Shape])
    }
    fn on_stimulus(&mut self, envelope: &Envelope, effector: &mut Effector) {
        let Stimulus::Shape(shape) = &envelope.stimulus else {
            return;
        };
        match shape {
            Shape::WholeTree { .. } => {
                self.dirty = vec!["floor".into()];
            }
            Shape::Moved { objects, .. } => self.dirty.extend(objects.iter().cloned()),
        }
        self.passes = 3;
        effector.emit(info(format!("revision {}", shape.revision())));
    }
    fn on_idle(&mut self, effector: &mut Effector) -> Activity {
        if self.passes == 0 {
            return Activity::Wait;
        }
        self.passes -= 1;
        for name in &self.dirty {
            let v = self.versions.entry(name.clone()).or_insert(0);
            *v += 1;
            effector.emit(Stimulus::Texture {
                name: name.clone(),
                version: *v,
            });
        }
        if self.passes == 0 {
            self.dirty.clear();
        }
        Activity::Busy
    }
}

#[test]
fn the_lighting_entity_runs_on_its_own_and_emits_only_texture_names_and_versions() {
    let mut bus = Bus::in_process();
    let eclairagiste = bus
        .spawn(Eclairagiste {
            dirty: Vec::new(),
            passes: 0,
            versions: HashMap::new(),
        })
        .unwrap();
    let session = bus
        .port("session", EntityKind::InvisibleService, Sensors::NONE)
        .unwrap();
    let viewer = bus
        .port(
            "viewer",
            EntityKind::Avatar,
            Sensors::of(&[StimulusKind::Texture]),
        )
        .unwrap();
    session
        .send(
            eclairagiste,
            Stimulus::Shape(Shape::WholeTree {
                revision: 0,
                vrml: "#VRML V2.0 utf8\n".into(),
            }),
        )
        .unwrap();
    for v in 1..=3 {
        let got = viewer.recv_timeout(WAIT).expect("a texture");
        assert_eq!(got.from, eclairagiste);
        assert_eq!(
            got.stimulus,
            Stimulus::Texture {
                name: "floor".into(),
                version: v
            }
        );
    }
    session
        .emit(Stimulus::Shape(Shape::Moved {
            revision: 1,
            objects: vec!["chair".into()],
        }))
        .unwrap();
    for v in 1..=3 {
        let got = viewer.recv_timeout(WAIT).expect("a texture");
        assert_eq!(
            got.stimulus,
            Stimulus::Texture {
                name: "chair".into(),
                version: v
            }
        );
    }
    assert!(viewer.recv_timeout(Duration::from_millis(50)).is_none());
}

#[test]
fn dropping_the_bus_stops_its_actors() {
    let dropped = Arc::new(AtomicBool::new(false));
    let mut bus = Bus::in_process();
    bus.spawn(Echo {
        sensors: Sensors::ALL,
        dropped: dropped.clone(),
    })
    .unwrap();
    let port = bus.port("user", EntityKind::Avatar, Sensors::ALL).unwrap();
    let echo = bus.lookup("echo").unwrap();
    port.send(echo, text("ping")).unwrap();
    assert_eq!(port.recv_timeout(WAIT).unwrap().stimulus, text("ping"));
    assert!(!dropped.load(Ordering::SeqCst));
    drop(bus);
    // The bus joined the actor's thread, which dropped the entity.
    assert!(dropped.load(Ordering::SeqCst));
    assert_eq!(
        port.send(echo, text("late")),
        Err(viper::TransportError::UnknownEntity(echo))
    );
}

#[test]
fn no_stimulus_is_lost_or_reordered_under_load() {
    const N: u64 = 100_000;
    let mut bus = Bus::in_process();
    let echo = bus
        .spawn(Echo {
            sensors: Sensors::of(&[StimulusKind::Texture]),
            dropped: Arc::new(AtomicBool::new(false)),
        })
        .unwrap();
    let port = bus
        .port(
            "user",
            EntityKind::Avatar,
            Sensors::of(&[StimulusKind::Texture]),
        )
        .unwrap();
    let sender = std::thread::scope(|s| {
        let sender = s.spawn(|| {
            for v in 1..=N {
                port.send(
                    echo,
                    Stimulus::Texture {
                        name: "t".into(),
                        version: v,
                    },
                )
                .unwrap();
            }
        });
        for v in 1..=N {
            let got = port.recv_timeout(WAIT).expect("no lost stimulus");
            assert_eq!(got.sequence, v);
            assert_eq!(got.from, echo);
            assert!(matches!(got.stimulus, Stimulus::Texture { version, .. } if version == v));
        }
        sender.join()
    });
    assert!(sender.is_ok());
    assert!(port.try_recv().is_none());
}

#[test]
fn each_senders_order_is_kept_with_concurrent_senders() {
    const SENDERS: u64 = 4;
    const N: u64 = 10_000;
    let bus = Bus::in_process();
    let receiver = bus
        .port(
            "receiver",
            EntityKind::InvisibleService,
            Sensors::of(&[StimulusKind::Text]),
        )
        .unwrap();
    let senders: Vec<_> = (0..SENDERS)
        .map(|k| {
            bus.port(&format!("sender{k}"), EntityKind::Avatar, Sensors::NONE)
                .unwrap()
        })
        .collect();
    std::thread::scope(|s| {
        for port in &senders {
            s.spawn(move || {
                for i in 1..=N {
                    port.emit(text(&i.to_string())).unwrap();
                }
            });
        }
        let mut last: HashMap<viper::EntityId, u64> = HashMap::new();
        for _ in 0..SENDERS * N {
            let got = receiver.recv_timeout(WAIT).expect("no lost stimulus");
            let prev = last.insert(got.from, got.sequence).unwrap_or(0);
            assert_eq!(got.sequence, prev + 1, "per-sender order");
            assert_eq!(got.stimulus, text(&got.sequence.to_string()));
        }
        assert_eq!(last.len() as u64, SENDERS);
    });
}
