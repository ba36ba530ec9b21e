//! Every stimulus survives a JSON round trip (what a network transport does to it).

use viper::{EntityId, Pose, Presence, StimulusKind, Timestamp};

use crate::util::{info, Envelope, Order, Report, Severity, Shape, Stimulus};

fn every_stimulus() -> Vec<Stimulus> {
    vec![
        Stimulus::Shape(Shape::WholeTree {
            revision: 0,
            vrml: "#VRML V2.0 utf8\nDEF floor Shape {}\n".into(),
        }),
        Stimulus::Shape(Shape::Moved {
            revision: 7,
            objects: vec!["chair".into(), "lamp".into()],
        }),
        Stimulus::Order(Order {
            verb: "move".into(),
            target: Some("chair".into()),
            args: serde_json::json!({ "translation": [1.0, 0.0, 2.5] }),
        }),
        Stimulus::Order(Order {
            verb: "release-all".into(),
            target: None,
            args: serde_json::Value::Null,
        }),
        Stimulus::Texture {
            name: "floor#0".into(),
            version: 42,
        },
        Stimulus::Text {
            from: "ana".into(),
            body: "la lampe est trop basse — « déplace-la »".into(),
        },
        Stimulus::Presence(Presence {
            user: "ana".into(),
            pose: Pose {
                position: [1.5, 1.6, -2.0],
                orientation: [0.0, 0.38268343, 0.0, 0.9238795],
            },
            present: true,
        }),
        Stimulus::Report(Report {
            severity: Severity::Warning,
            message: "desk illuminance 380 lx < 500 lx (EN 12464-1)".into(),
        }),
        info("converged"),
    ]
}

#[test]
fn every_stimulus_round_trips_through_json() {
    let all = every_stimulus();
    let kinds: std::collections::BTreeSet<StimulusKind> = all.iter().map(|s| s.kind()).collect();
    assert_eq!(
        kinds.len(),
        StimulusKind::ALL.len(),
        "every kind is covered"
    );
    for (k, stimulus) in all.into_iter().enumerate() {
        let envelope = Envelope {
            from: EntityId(3),
            to: if k % 2 == 0 { None } else { Some(EntityId(9)) },
            sequence: k as u64 + 1,
            timestamp: Timestamp::now(),
            stimulus,
        };
        let json = serde_json::to_string(&envelope).unwrap();
        let back: Envelope = serde_json::from_str(&json).unwrap();
        assert_eq!(back, envelope, "{json}");
    }
}

#[test]
fn the_wire_form_names_the_kind() {
    let json = serde_json::to_value(Stimulus::Texture {
        name: "floor".into(),
        version: 2,
    })
    .unwrap();
    assert_eq!(
        json,
        serde_json::json!({ "kind": "texture", "body": { "name": "floor", "version": 2 } })
    );
    // The application's bodies travel as they serialise.
    let json = serde_json::to_value(Stimulus::Shape(Shape::Moved {
        revision: 3,
        objects: vec!["chair".into()],
    }))
    .unwrap();
    assert_eq!(
        json,
        serde_json::json!({
            "kind": "shape",
            "body": { "form": "moved", "revision": 3, "objects": ["chair"] }
        })
    );
    for kind in StimulusKind::ALL {
        assert_eq!(
            serde_json::to_value(kind).unwrap(),
            serde_json::Value::String(kind.as_str().into())
        );
    }
}

#[test]
fn poses_are_checked() {
    assert!(Pose::default().is_valid());
    let mut p = Pose {
        orientation: [0.0, 0.0, 0.0, 2.0],
        ..Default::default()
    };
    assert!(!p.is_valid());
    p.orientation = [0.0, 0.0, 0.0, 1.0];
    p.position[1] = f32::NAN;
    assert!(!p.is_valid());
}
