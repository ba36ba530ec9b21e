//! Joints: the `provis:joint…` keys read and written, their errors, the motion convention,
//! and the `Reparent` and `SetJoint` modifications with their inverses.

use glam::{Quat, Vec3};
use scene::{Joint, JointKind, Modification, Scene, Transform};

fn read(text: &str) -> Scene {
    let world = vrml97::load_str("door.wrl", text, &Default::default()).unwrap();
    scene::vrml::from_world(&world, None, &Default::default()).unwrap()
}

/// A door set: a frame and a leaf whose origin is on its hinge line (x = −0.44), the leaf
/// 0.88 m wide along +X from there.
const DOOR: &str = r#"#VRML V2.0 utf8
DEF Door Transform {
  children [
    DEF Frame Shape { geometry Box { size 0.05 2.09 0.10 } }
    DEF Leaf Transform {
      translation -0.44 0 0
      children [
        WorldInfo { info [ "provis:joint=hinge" "provis:joint-axis=0 2 0" "provis:joint-limits=0 90" "provis:joint-anchor=hinge" ] }
        DEF Panel Transform { translation 0.44 1 0 children Shape { geometry Box { size 0.88 2 0.04 } } }
      ]
    }
  ]
}
"#;

fn door() -> Scene {
    read(DOOR)
}

fn world_point(s: &Scene, object: &str, local: Vec3) -> Vec3 {
    s.world_transform(s.find(object).unwrap())
        .transform_point3(local)
}

#[test]
fn joint_keys_are_read_with_the_axis_normalised() {
    let s = door();
    assert!(
        s.warnings.iter().all(|w| w.code == "no-material"),
        "{:?}",
        s.warnings
    );
    let leaf = s.get(s.find("Leaf").unwrap()).unwrap();
    let j = leaf.joint.as_ref().expect("the leaf has a joint");
    assert_eq!(j.kind, JointKind::Hinge);
    assert_eq!(j.axis, Vec3::Y);
    assert_eq!(j.limits, [0.0, 90.0]);
    assert_eq!(j.value, 0.0, "no joint-value: 0");
    assert_eq!(j.anchor.as_deref(), Some("hinge"));
    assert_eq!(j.child_anchor, None);
    assert!(s.get(s.find("Door").unwrap()).unwrap().joint.is_none());
}

#[test]
fn a_hinge_at_90_degrees_brings_the_free_edge_round_to_minus_z() {
    let mut s = door();
    let leaf = s.find("Leaf").unwrap();
    let edge = Vec3::new(0.88, 0.0, 0.0); // the free edge, in the leaf's frame
    assert!(world_point(&s, "Leaf", edge).abs_diff_eq(Vec3::new(0.44, 0.0, 0.0), 1e-5));
    let o = s.get(leaf).unwrap();
    let j = o.joint.clone().unwrap();
    let open = j.moved(&o.transform, 90.0);
    s.apply(&[
        Modification::SetTransform {
            object: "Leaf".into(),
            transform: open,
        },
        Modification::SetJoint {
            object: "Leaf".into(),
            joint: Some(Joint { value: 90.0, ..j }),
        },
    ])
    .unwrap();
    // Turned about the hinge line (x = −0.44, z = 0): the free edge is 0.88 m towards −Z,
    // the hinge stays where it was.
    let p = world_point(&s, "Leaf", edge);
    assert!(p.abs_diff_eq(Vec3::new(-0.44, 0.0, -0.88), 1e-5), "{p}");
    let hinge = world_point(&s, "Leaf", Vec3::ZERO);
    assert!(hinge.abs_diff_eq(Vec3::new(-0.44, 0.0, 0.0), 1e-6));
    // Back to 0: the rest pose.
    let j = s.get(leaf).unwrap().joint.clone().unwrap();
    let closed = j.moved(&s.get(leaf).unwrap().transform, 0.0);
    assert!(closed.matrix().abs_diff_eq(
        Transform::from_translation(Vec3::new(-0.44, 0.0, 0.0)).matrix(),
        1e-6
    ));
}

#[test]
fn a_hinge_turns_about_the_transform_center() {
    // A leaf whose origin is its middle and whose centre is on the hinge line.
    let t = Transform {
        translation: Vec3::new(0.0, 0.0, 0.0),
        center: Vec3::new(-0.44, 0.0, 0.0),
        ..Transform::IDENTITY
    };
    let j = Joint {
        kind: JointKind::Hinge,
        axis: Vec3::Y,
        limits: [0.0, 90.0],
        ..Joint::fixed()
    };
    let open = j.moved(&t, 90.0);
    let edge = open.matrix().transform_point3(Vec3::new(0.44, 0.0, 0.0));
    assert!(
        edge.abs_diff_eq(Vec3::new(-0.44, 0.0, -0.88), 1e-5),
        "{edge}"
    );
}

#[test]
fn a_slider_moves_along_its_axis() {
    let j = Joint {
        kind: JointKind::Slider,
        axis: Vec3::Z,
        limits: [0.0, 0.45],
        value: 0.1,
        ..Joint::fixed()
    };
    let t = Transform {
        rotation: Quat::from_rotation_y(1.0),
        ..Transform::from_translation(Vec3::new(1.0, 0.2, 0.1))
    };
    let out = j.moved(&t, 0.4);
    assert!(out.translation.abs_diff_eq(Vec3::new(1.0, 0.2, 0.4), 1e-6));
    assert_eq!(out.rotation, t.rotation);
}

#[test]
fn joints_are_written_and_read_back_identical() {
    let mut s = door();
    let leaf = s.find("Leaf").unwrap();
    let o = s.get(leaf).unwrap();
    let j = Joint {
        value: 37.5,
        child_anchor: Some("leaf-hinge".into()),
        ..o.joint.clone().unwrap()
    };
    let t = o.joint.as_ref().unwrap().moved(&o.transform, 37.5);
    s.apply(&[
        Modification::SetTransform {
            object: "Leaf".into(),
            transform: t,
        },
        Modification::SetJoint {
            object: "Leaf".into(),
            joint: Some(j.clone()),
        },
        Modification::SetJoint {
            object: "Panel".into(),
            joint: Some(Joint::fixed()),
        },
    ])
    .unwrap();
    let text = scene::export::vrml::to_vrml(&s);
    assert!(text.contains("\"provis:joint=hinge\""), "{text}");
    let back = read(&text);
    assert!(back.warnings.is_empty(), "{:?}", back.warnings);
    let o = back.get(back.find("Leaf").unwrap()).unwrap();
    assert_eq!(o.joint.as_ref(), Some(&j));
    assert_eq!(
        back.get(o.parent.unwrap()).unwrap().name,
        "Door",
        "the nesting is kept"
    );
    assert!(o.transform.matrix().abs_diff_eq(t.matrix(), 1e-6));
    let panel = back.get(back.find("Panel").unwrap()).unwrap();
    assert_eq!(panel.joint, Some(Joint::fixed()));
}

#[test]
fn bad_joint_keys_are_warnings_at_the_info_field() {
    let cases = [
        ("\"provis:joint=ball\"", "fixed, hinge or slider"),
        (
            "\"provis:joint=hinge\" \"provis:joint-axis=0 1\" \"provis:joint-limits=0 90\"",
            "three numbers",
        ),
        (
            "\"provis:joint=slider\" \"provis:joint-axis=0 0 1\"",
            "needs 'provis:joint-axis=x y z' and 'provis:joint-limits=min max'",
        ),
        (
            "\"provis:joint=hinge\" \"provis:joint-axis=0 0 0\" \"provis:joint-limits=0 90\"",
            "not a direction",
        ),
        (
            "\"provis:joint=hinge\" \"provis:joint-axis=0 1 0\" \"provis:joint-limits=90 0\"",
            "min ≤ max",
        ),
        ("\"provis:joint-value=3\"", "without 'provis:joint"),
        (
            "\"provis:joint=fixed\" \"provis:joint-limits=0 1\"",
            "fixed joint takes no",
        ),
    ];
    for (keys, expected) in cases {
        let text = format!(
            "#VRML V2.0 utf8\nDEF Door Transform {{ children [\n  DEF Leaf Transform {{ children [\n    WorldInfo {{ info [ {keys} ] }}\n  ] }}\n] }}\n"
        );
        let s = read(&text);
        let leaf = s.get(s.find("Leaf").unwrap()).unwrap();
        assert!(leaf.joint.is_none(), "{keys}: no joint");
        let [w] = s.warnings.as_slice() else {
            panic!("{keys}: {:?}", s.warnings)
        };
        assert_eq!(w.code, "bad-setting");
        assert!(w.message.contains(expected), "{keys}: {}", w.message);
        assert_eq!(w.location.as_deref(), Some("door.wrl:4:17"), "{keys}");
    }
    // A value beyond the limits: the joint is kept at its default value.
    let s = read("#VRML V2.0 utf8\nDEF Leaf Transform { children [\n WorldInfo { info [ \"provis:joint=hinge\" \"provis:joint-axis=0 1 0\" \"provis:joint-limits=10 90\" \"provis:joint-value=120\" ] }\n] }\n");
    let j = s
        .get(s.find("Leaf").unwrap())
        .unwrap()
        .joint
        .clone()
        .unwrap();
    assert_eq!(j.value, 10.0, "the limit nearest to 0");
    assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
    assert!(s.warnings[0]
        .message
        .contains("beyond the hinge's limits [10, 90]"));
    assert_eq!(s.warnings[0].location.as_deref(), Some("door.wrl:3:14"));
    // Outside a Transform: misplaced.
    let s = read("#VRML V2.0 utf8\nWorldInfo { info [ \"provis:joint=fixed\" ] }\n");
    assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
    assert_eq!(s.warnings[0].code, "misplaced-setting");
}

#[test]
fn reparent_moves_a_subtree_and_its_inverse_brings_it_back() {
    let mut s = door();
    let before = format!("{:?}", s.get(s.find("Leaf").unwrap()));
    let root = s.get(s.root).unwrap().name.clone();
    let batch = [Modification::Reparent {
        object: "Leaf".into(),
        parent: root,
        transform: Transform::from_translation(Vec3::new(5.0, 0.0, 0.0)),
    }];
    let inverse = s.inverse(&batch);
    assert_eq!(
        inverse,
        vec![Modification::Reparent {
            object: "Leaf".into(),
            parent: "Door".into(),
            transform: Transform::from_translation(Vec3::new(-0.44, 0.0, 0.0)),
        }]
    );
    let changes = s.apply(&batch).unwrap();
    let leaf = s.find("Leaf").unwrap();
    assert!(changes.changed.contains(&leaf), "a re-parenting is a move");
    assert_eq!(s.get(leaf).unwrap().parent, Some(s.root));
    assert!(!s
        .get(s.find("Door").unwrap())
        .unwrap()
        .children
        .contains(&leaf));
    // The panel came along.
    let p = world_point(&s, "Panel", Vec3::ZERO);
    assert!(p.abs_diff_eq(Vec3::new(5.44, 1.0, 0.0), 1e-6), "{p}");
    s.validate().unwrap();
    s.apply(&inverse).unwrap();
    assert_eq!(format!("{:?}", s.get(leaf)), before);
    s.validate().unwrap();
}

#[test]
fn reparent_refuses_cycles_and_the_root() {
    let mut s = door();
    let before = format!("{s:?}");
    for (object, parent, expected) in [
        ("Door", "Panel", "inside it"),
        ("Leaf", "Leaf", "inside it"),
        ("Leaf", "Nope", "Nope"),
    ] {
        let err = s
            .apply(&[Modification::Reparent {
                object: object.into(),
                parent: parent.into(),
                transform: Transform::IDENTITY,
            }])
            .unwrap_err();
        assert!(err.message.contains(expected), "{}", err.message);
    }
    let root = s.get(s.root).unwrap().name.clone();
    let err = s
        .apply(&[Modification::Reparent {
            object: root,
            parent: "Door".into(),
            transform: Transform::IDENTITY,
        }])
        .unwrap_err();
    assert!(err.message.contains("root"), "{}", err.message);
    assert_eq!(format!("{s:?}"), before);
}

#[test]
fn set_joint_validates_and_its_inverse_restores_the_old_joint() {
    let mut s = door();
    let old = s.get(s.find("Leaf").unwrap()).unwrap().joint.clone();
    let batch = [Modification::SetJoint {
        object: "Leaf".into(),
        joint: None,
    }];
    let inverse = s.inverse(&batch);
    let changes = s.apply(&batch).unwrap();
    assert!(changes.changed.is_empty(), "joint data is not geometry");
    assert!(s.get(s.find("Leaf").unwrap()).unwrap().joint.is_none());
    s.apply(&inverse).unwrap();
    assert_eq!(s.get(s.find("Leaf").unwrap()).unwrap().joint, old);
    // Beyond the limits, on a shape, with a bad axis: refused.
    for (object, joint, expected) in [
        (
            "Leaf",
            Joint {
                value: 95.0,
                ..old.clone().unwrap()
            },
            "beyond the hinge's limits [0, 90]",
        ),
        ("Frame", Joint::fixed(), "not a group"),
        (
            "Leaf",
            Joint {
                axis: Vec3::new(f32::NAN, 0.0, 0.0),
                ..old.clone().unwrap()
            },
            "not a direction",
        ),
    ] {
        let err = s
            .apply(&[Modification::SetJoint {
                object: object.into(),
                joint: Some(joint),
            }])
            .unwrap_err();
        assert!(err.message.contains(expected), "{}", err.message);
    }
    assert_eq!(s.get(s.find("Leaf").unwrap()).unwrap().joint, old);
}
