//! The Expert entity on a stepped bus: a check per new revision, bursts coalesced.

use std::time::Duration;

use glam::Vec3;
use scene::{Modification, Scene, Transform};
use viper::{EntityKind, Sensors, StimulusKind};

use super::*;
use crate::lighting::{Bus, Port, ShapeStimulus};

const ROOM: &str = "#VRML V2.0 utf8
DEF Floor Shape { geometry IndexedFaceSet { coord Coordinate { point [ 0 0 0, 0 0 4, 4 0 4, 4 0 0 ] } coordIndex [ 0 1 2 3 ] } }
DEF Lamp Transform { translation 1 0.1 1 children [
  WorldInfo { info [ \"provis:power-w=300\" ] }
  Shape { geometry Box { size 0.2 0.2 0.2 } } ] }
";

fn room() -> Scene {
    let world = vrml97::load_str("room.wrl", ROOM, &Default::default()).expect("parses");
    scene::vrml::from_world(&world, None, &Default::default()).expect("imports")
}

fn config() -> ExpertConfig {
    ExpertConfig {
        rules: expert::Rules::from_toml("[power-budget]\nlimit_w = 200").expect("rules"),
        text: "[power-budget]\nlimit_w = 200".into(),
        interval: Duration::ZERO,
    }
}

fn bus() -> (Bus, Port) {
    let mut bus = Bus::in_process();
    let port = bus
        .port(
            "probe",
            EntityKind::InvisibleService,
            Sensors::of(&[StimulusKind::Report]),
        )
        .expect("port");
    bus.add(ExpertEntity::new(room(), config())).expect("adds");
    (bus, port)
}

/// Steps until quiet; the Expert's reports on the way.
fn reports(bus: &mut Bus, port: &Port) -> Vec<ExpertReport> {
    bus.run_until_quiet(100);
    let mut out = Vec::new();
    while let Some(e) = port.try_recv() {
        if let Stimulus::Report(Report::Expert(r)) = &e.stimulus {
            out.push(r.clone());
        }
    }
    out
}

fn moved(revision: u64, x: f32) -> Stimulus {
    Stimulus::Shape(ShapeStimulus::Modifications {
        revision,
        batch: vec![Modification::SetTransform {
            object: "Lamp".into(),
            transform: Transform::from_translation(Vec3::new(x, 0.1, 1.0)),
        }],
    })
}

#[test]
fn each_new_revision_is_checked_and_a_burst_once_on_its_last() {
    let (mut bus, port) = bus();
    let first = reports(&mut bus, &port);
    assert_eq!(first.len(), 1, "the start is checked");
    assert_eq!(first[0].scene_revision, room().revision);
    assert_eq!(first[0].report, expert::check(&room(), &config().rules));
    assert_eq!(first[0].report.of_rule("power-budget").count(), 1);

    // Five moves before the entity runs: one check, on the last.
    let base = room().revision;
    for k in 1..=5 {
        port.emit(moved(base + k, 1.0 + k as f32 * 0.1))
            .expect("sent");
    }
    let burst = reports(&mut bus, &port);
    assert_eq!(burst.len(), 1, "{burst:?}");
    assert_eq!(burst[0].scene_revision, base + 5);

    // A batch already seen changes nothing: no check.
    port.emit(moved(base + 5, 3.0)).expect("sent");
    assert!(reports(&mut bus, &port).is_empty());

    // The fix: the lamp removed, the budget passes.
    port.emit(Stimulus::Shape(ShapeStimulus::Modifications {
        revision: base + 6,
        batch: vec![Modification::Remove {
            object: "Lamp".into(),
        }],
    }))
    .expect("sent");
    let fixed = reports(&mut bus, &port);
    assert_eq!(fixed.len(), 1);
    assert_eq!(fixed[0].scene_revision, base + 6);
    assert!(fixed[0].report.passed.contains(&"power-budget".to_string()));
    assert!(fixed[0].report.findings.is_empty(), "{:?}", fixed[0].report);
}

/// A change that cannot be applied (an unknown object) leaves the copy as it was and is
/// not checked.
#[test]
fn a_change_that_does_not_apply_is_not_checked() {
    let (mut bus, port) = bus();
    reports(&mut bus, &port);
    port.emit(Stimulus::Shape(ShapeStimulus::Modifications {
        revision: room().revision + 1,
        batch: vec![Modification::Remove {
            object: "Nothing".into(),
        }],
    }))
    .expect("sent");
    assert!(reports(&mut bus, &port).is_empty());
}

/// New rules are checked at once on the revision as it is, and kept for the next ones.
#[test]
fn new_rules_are_checked_at_once_and_kept() {
    let (mut bus, port) = bus();
    let first = reports(&mut bus, &port);
    assert_eq!(
        first[0].report.of_rule("power-budget").count(),
        1,
        "300 W over 200"
    );
    let roomy = expert::Rules::from_toml("[power-budget]\nlimit_w = 400").expect("rules");
    port.emit(Stimulus::Order(BusOrder::ExpertRules {
        rules: Box::new(roomy.clone()),
    }))
    .expect("sent");
    let again = reports(&mut bus, &port);
    assert_eq!(again.len(), 1, "{again:?}");
    assert_eq!(
        again[0].scene_revision,
        room().revision,
        "the same revision"
    );
    assert_eq!(again[0].report, expert::check(&room(), &roomy));
    assert!(again[0].report.passed.contains(&"power-budget".to_string()));
    // The next revision is checked with them too.
    port.emit(moved(room().revision + 1, 2.0)).expect("sent");
    let next = reports(&mut bus, &port);
    assert!(next[0].report.passed.contains(&"power-budget".to_string()));
}
