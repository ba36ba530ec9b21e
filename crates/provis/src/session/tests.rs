//! Unit tests of the session: rights, leases, time, disconnects, invalid orders, revisions,
//! late joins.

use std::path::Path;

use glam::{Quat, Vec3};
use scene::{LightPatch, MaterialPatch, Scene, Transform};
use viper::Pose;

use super::*;
use crate::lighting::{Bus, Effector, Envelope, Payloads, ShapeStimulus, Stimulus};

use super::drive::ROOM;

fn room() -> Scene {
    let world =
        vrml97::load_str("room.wrl", ROOM, &vrml97::LoadOptions::default()).expect("room parses");
    scene::vrml::from_world(&world, None, &Default::default()).expect("room imports")
}

fn t(ms: u64) -> Millis {
    Millis(ms)
}

fn at(x: f32, y: f32, z: f32) -> Transform {
    Transform::from_translation(Vec3::new(x, y, z))
}

fn mv(object: &str, x: f32) -> Order {
    Order::Move {
        object: object.into(),
        transform: at(x, 0.0, 0.0),
    }
}

fn acquire(object: &str) -> Order {
    Order::Acquire {
        object: object.into(),
    }
}

struct Cast {
    s: Session,
    viewer: UserId,
    ana: UserId,
    bob: UserId,
    designer: UserId,
    admin: UserId,
}

fn cast() -> Cast {
    let mut s = Session::new(room(), SessionConfig::default());
    let mut join = |name: &str, role| s.join(name, role, t(0)).unwrap().0;
    let viewer = join("Vic", Role::Viewer);
    let ana = join("Ana", Role::Participant);
    let bob = join("Bob", Role::Participant);
    let designer = join("Dee", Role::Designer);
    let admin = join("Ada", Role::Admin);
    Cast {
        s,
        viewer,
        ana,
        bob,
        designer,
        admin,
    }
}

fn code(r: Result<Accepted, Reject>) -> ErrorCode {
    r.expect_err("the order is refused").code
}

fn translation(s: &Session, object: &str) -> Vec3 {
    let id = s.scene().find(object).unwrap();
    s.scene().get(id).unwrap().transform.translation
}

#[test]
fn the_rights_table_is_monotone() {
    let rights = [
        Right::Chat,
        Right::Navigate,
        Right::MoveFurniture,
        Right::SwitchLights,
        Right::EditStructure,
        Right::EditMaterials,
        Right::EditLights,
        Right::Assemble,
        Right::SetRules,
        Right::Moderate,
    ];
    for pair in Role::ALL.windows(2) {
        for r in rights {
            assert!(
                !pair[0].can(r) || pair[1].can(r),
                "{:?} ⊂ {:?}",
                pair[0],
                pair[1]
            );
        }
    }
    assert!(Role::Viewer.can(Right::Chat) && Role::Viewer.can(Right::Navigate));
    assert!(!Role::Viewer.can(Right::MoveFurniture));
    assert!(
        Role::Participant.can(Right::MoveFurniture) && !Role::Participant.can(Right::EditStructure)
    );
    assert!(Role::Designer.can(Right::Assemble) && !Role::Designer.can(Right::Moderate));
    assert!(Role::Admin.can(Right::Moderate));
}

#[test]
fn objects_are_classified_for_rights() {
    let mut c = cast();
    assert_eq!(c.s.class_of("NorthWall"), Some(ObjectClass::Structure));
    assert_eq!(c.s.class_of("Floor"), Some(ObjectClass::Structure));
    assert_eq!(c.s.class_of("Chair"), Some(ObjectClass::Furniture));
    assert_eq!(c.s.class_of("DeskLamp"), Some(ObjectClass::Luminaire));
    assert_eq!(
        c.s.class_of("Table"),
        Some(ObjectClass::Luminaire),
        "it carries a lamp"
    );
    assert_eq!(c.s.class_of("nothing"), None);
    // What an object holds: the room of walls and a floor is structure (a participant who
    // moved it would move the building), though its name says nothing.
    assert_eq!(c.s.class_of("Room"), Some(ObjectClass::Structure));
    assert_eq!(
        code(c.s.submit(c.ana, mv("Room", 1.0), t(1))),
        ErrorCode::Forbidden
    );
    assert_eq!(
        code(c.s.submit(c.ana, acquire("Room"), t(1))),
        ErrorCode::Forbidden
    );
    // Declared classes win over names, nearest first.
    c.s.set_class("Room", ObjectClass::Furniture);
    c.s.set_class("Floor", ObjectClass::Furniture);
    let all = classify_all(c.s.scene(), &c.s.classes);
    for (id, o) in c.s.scene().objects() {
        assert_eq!(
            all[&id],
            classify(c.s.scene(), &c.s.classes, id),
            "{}",
            o.name
        );
    }
    assert_eq!(
        c.s.class_of("NorthWall"),
        Some(ObjectClass::Structure),
        "its own name"
    );
    assert_eq!(c.s.class_of("Floor"), Some(ObjectClass::Furniture));
    assert_eq!(
        c.s.class_of("DeskLamp"),
        Some(ObjectClass::Furniture),
        "from Room"
    );
    c.s.set_class("Chair", ObjectClass::Structure);
    assert_eq!(c.s.class_of("Chair"), Some(ObjectClass::Structure));
    assert_eq!(
        code(c.s.submit(c.ana, mv("Chair", 2.0), t(1))),
        ErrorCode::Forbidden
    );
}

#[test]
fn joining_creates_an_avatar_with_a_unique_name_colour_and_camera() {
    let mut s = Session::new(room(), SessionConfig::default());
    let (ana, events) = s.join("  Ana ", Role::Participant, t(5)).unwrap();
    let [Event {
        revision: 1,
        at: Millis(5),
        body: EventBody::Joined { avatar },
    }] = events.as_slice()
    else {
        panic!("{events:?}")
    };
    assert_eq!(avatar.id, ana);
    assert_eq!(avatar.name, "Ana");
    assert_eq!(avatar.role, Role::Participant);
    assert_eq!(
        avatar.camera.position,
        [0.0, 1.6, 6.0],
        "the scene's viewpoint"
    );
    let (ana2, _) = s.join("Ana", Role::Viewer, t(6)).unwrap();
    let a2 = s.avatar(ana2).unwrap();
    assert_eq!(a2.name, "Ana (2)");
    assert_ne!(a2.colour, avatar.colour);
    assert_ne!(ana2, ana);
    assert_eq!(
        code_join(s.join("", Role::Viewer, t(7))),
        ErrorCode::Invalid
    );
    assert_eq!(
        code_join(s.join("a\u{7}b", Role::Viewer, t(7))),
        ErrorCode::Invalid
    );
    assert_eq!(
        code_join(s.join(&"x".repeat(41), Role::Viewer, t(7))),
        ErrorCode::TooLarge
    );
    assert_eq!(s.revision(), 2, "refused joins change nothing");
}

fn code_join(r: Result<(UserId, Vec<Event>), Reject>) -> ErrorCode {
    r.expect_err("the join is refused").code
}

#[test]
fn a_full_session_refuses_joins() {
    let config = SessionConfig {
        max_users: 2,
        ..Default::default()
    };
    let mut s = Session::new(room(), config);
    let (a, _) = s.join("a", Role::Viewer, t(0)).unwrap();
    s.join("b", Role::Viewer, t(0)).unwrap();
    assert_eq!(
        code_join(s.join("c", Role::Viewer, t(0))),
        ErrorCode::SessionFull
    );
    s.leave(a, t(1));
    assert!(s.join("c", Role::Viewer, t(2)).is_ok());
}

#[test]
fn viewers_look_and_talk_but_change_nothing() {
    let mut c = cast();
    let before = c.s.scene().clone();
    let v = c.viewer;
    assert_eq!(
        code(c.s.submit(v, mv("Chair", 2.0), t(1))),
        ErrorCode::Forbidden
    );
    assert_eq!(
        code(c.s.submit(v, acquire("Chair"), t(1))),
        ErrorCode::Forbidden
    );
    let off = Order::SetLight {
        object: "Bulb".into(),
        patch: LightPatch {
            on: Some(false),
            ..Default::default()
        },
    };
    assert_eq!(code(c.s.submit(v, off, t(1))), ErrorCode::Forbidden);
    let edit = Order::Edit {
        tree: "#VRML V2.0 utf8\nDEF Chair Transform { translation 3 0 0 }\n".into(),
    };
    assert_eq!(code(c.s.submit(v, edit, t(1))), ErrorCode::Forbidden);
    assert_eq!(c.s.scene(), &before);
    let chat = Order::Chat {
        text: "could the lamp go lower?".into(),
    };
    assert!(c.s.submit(v, chat, t(2)).is_ok());
    let pose = Pose {
        position: [1.0, 1.6, 2.0],
        orientation: Quat::from_rotation_y(0.5).to_array(),
    };
    let ok = c.s.submit(v, Order::Camera { pose }, t(3)).unwrap();
    assert!(matches!(ok.events[0].body, EventBody::Camera { user, .. } if user == v));
    assert_eq!(c.s.avatar(v).unwrap().camera, pose);
    // A camera move reaches the entities that follow views (the lighting entity's view
    // importance) as a presence stimulus; scene changes do not.
    match ok.events[0].presence_stimulus() {
        Some(viper::Stimulus::Presence(p)) => {
            assert!(p.present);
            assert_eq!(p.pose, pose);
            assert_eq!(p.user, v.to_string());
        }
        other => panic!("{other:?}"),
    }
    assert!(ok.events[0].shape_stimulus().is_none());
}

#[test]
fn participants_rearrange_the_room_designers_change_the_building() {
    let mut c = cast();
    // Furniture and luminaires: participants.
    let ok = c.s.submit(c.ana, mv("Chair", 2.0), t(1)).unwrap();
    let Some(EventBody::Applied {
        by,
        verb,
        scene_revision,
        changes,
        ..
    }) = ok.events.last().map(|e| &e.body)
    else {
        panic!("{ok:?}")
    };
    assert_eq!((*by, verb.as_str(), *scene_revision), (c.ana, "move", 1));
    assert_eq!(changes.changed, ["Chair"]);
    assert_eq!(translation(&c.s, "Chair"), Vec3::new(2.0, 0.0, 0.0));
    assert!(c.s.submit(c.ana, mv("DeskLamp", 0.3), t(2)).is_ok());
    // Switching and dimming: participants; other light parameters: designers.
    let dim = Order::SetLight {
        object: "Bulb".into(),
        patch: LightPatch {
            intensity: Some(0.2),
            ..Default::default()
        },
    };
    assert!(c.s.submit(c.ana, dim, t(3)).is_ok());
    let colour = Order::SetLight {
        object: "Bulb".into(),
        patch: LightPatch {
            color: Some([1.0, 0.9, 0.8]),
            ..Default::default()
        },
    };
    assert_eq!(
        code(c.s.submit(c.ana, colour.clone(), t(4))),
        ErrorCode::Forbidden
    );
    assert!(c.s.submit(c.designer, colour, t(4)).is_ok());
    // Structure, materials, assembly: designers.
    assert_eq!(
        code(c.s.submit(c.ana, mv("NorthWall", 0.5), t(5))),
        ErrorCode::Forbidden
    );
    assert!(c.s.submit(c.designer, mv("NorthWall", 0.5), t(5)).is_ok());
    let paint = Order::SetMaterial {
        target: "Oak".into(),
        patch: MaterialPatch {
            reflectance: Some([0.5, 0.5, 0.5]),
            ..Default::default()
        },
    };
    assert_eq!(
        code(c.s.submit(c.ana, paint.clone(), t(6))),
        ErrorCode::Forbidden
    );
    let ok = c.s.submit(c.designer, paint, t(6)).unwrap();
    assert!(
        matches!(&ok.events[0].body, EventBody::Applied { changes, .. } if changes.materials == ["Oak"])
    );
    let remove = Order::Remove {
        object: "Chair".into(),
    };
    assert_eq!(
        code(c.s.submit(c.ana, remove.clone(), t(7))),
        ErrorCode::Forbidden
    );
    let ok = c.s.submit(c.designer, remove, t(7)).unwrap();
    let EventBody::Applied { changes, .. } = &ok.events[0].body else {
        panic!()
    };
    assert_eq!(
        changes.removed.len(),
        2,
        "the chair and its shape: {changes:?}"
    );
    assert_eq!(changes.removed[0], "Chair");
    assert!(c.s.scene().find("Chair").is_none());
}

#[test]
fn admins_kick_and_change_roles() {
    let mut c = cast();
    let kick = Order::Kick { user: c.bob };
    assert_eq!(
        code(c.s.submit(c.designer, kick.clone(), t(1))),
        ErrorCode::Forbidden
    );
    assert!(c.s.submit(c.bob, acquire("Chair"), t(1)).is_ok());
    let ok = c.s.submit(c.admin, kick.clone(), t(2)).unwrap();
    assert!(matches!(
        ok.events[0].body,
        EventBody::LeaseReleased { holder, reason: ReleaseReason::Disconnected, .. } if holder == c.bob
    ));
    assert!(matches!(
        ok.events[1].body,
        EventBody::Left { user, reason: LeaveReason::Kicked } if user == c.bob
    ));
    assert!(c.s.avatar(c.bob).is_none());
    assert_eq!(
        code(c.s.submit(c.admin, kick, t(3))),
        ErrorCode::UnknownUser
    );
    assert_eq!(
        code(c.s.submit(c.bob, mv("Chair", 1.0), t(3))),
        ErrorCode::UnknownUser
    );
    assert_eq!(
        code(c.s.submit(c.admin, Order::Kick { user: c.admin }, t(3))),
        ErrorCode::Invalid
    );
    // Promotion and demotion; a demoted user loses the leases they may no longer hold.
    let promote = Order::SetRole {
        user: c.ana,
        role: Role::Designer,
    };
    assert!(c.s.submit(c.admin, promote, t(4)).is_ok());
    assert!(c.s.submit(c.ana, mv("NorthWall", 0.2), t(5)).is_ok());
    assert!(c.s.submit(c.ana, acquire("NorthWall"), t(5)).is_ok());
    assert!(c.s.submit(c.ana, acquire("Chair"), t(5)).is_ok());
    let demote = Order::SetRole {
        user: c.ana,
        role: Role::Participant,
    };
    let ok = c.s.submit(c.admin, demote, t(6)).unwrap();
    assert_eq!(ok.events.len(), 2, "{ok:?}");
    assert!(matches!(
        &ok.events[0].body,
        EventBody::LeaseReleased { object, reason: ReleaseReason::Revoked, .. } if object == "NorthWall"
    ));
    assert!(matches!(
        ok.events[1].body,
        EventBody::RoleChanged {
            role: Role::Participant,
            ..
        }
    ));
    assert_eq!(
        c.s.leases().map(|l| l.object.as_str()).collect::<Vec<_>>(),
        ["Chair"]
    );
}

#[test]
fn a_lease_keeps_others_off_the_object_its_ancestors_and_descendants() {
    let mut c = cast();
    let ok = c.s.submit(c.ana, acquire("Table"), t(0)).unwrap();
    let EventBody::LeaseAcquired { lease } = &ok.events[0].body else {
        panic!()
    };
    assert_eq!(lease.holder_name, "Ana");
    assert_eq!(lease.expires, t(10_000));
    let refused = c.s.submit(c.bob, acquire("Table"), t(1)).unwrap_err();
    assert_eq!(refused.code, ErrorCode::Leased);
    assert!(refused.reason.contains("Ana"), "{refused}");
    assert_eq!(
        code(c.s.submit(c.bob, acquire("DeskLamp"), t(1))),
        ErrorCode::Leased
    );
    assert_eq!(
        code(c.s.submit(c.bob, mv("DeskLamp", 1.0), t(1))),
        ErrorCode::Leased
    );
    // The room holds walls and a floor: structure, a participant may not move it at all;
    // a designer may, but not while a lease inside it is held.
    assert_eq!(
        code(c.s.submit(c.bob, mv("Room", 1.0), t(1))),
        ErrorCode::Forbidden
    );
    assert_eq!(
        code(c.s.submit(c.designer, mv("Room", 1.0), t(1))),
        ErrorCode::Leased
    );
    let off = Order::SetLight {
        object: "Bulb".into(),
        patch: LightPatch {
            on: Some(false),
            ..Default::default()
        },
    };
    assert_eq!(
        code(c.s.submit(c.bob, off.clone(), t(1))),
        ErrorCode::Leased
    );
    let remove = Order::Remove {
        object: "Room".into(),
    };
    assert_eq!(
        code(c.s.submit(c.designer, remove, t(1))),
        ErrorCode::Leased
    );
    // The holder may, and others may touch what the lease does not cover.
    assert!(c.s.submit(c.ana, mv("Table", 0.5), t(2)).is_ok());
    assert!(c.s.submit(c.ana, off, t(2)).is_ok());
    assert!(c.s.submit(c.bob, mv("Chair", 2.0), t(2)).is_ok());
    assert!(c.s.submit(c.bob, acquire("Chair"), t(2)).is_ok());
    // Release: only by the holder.
    let release = Order::Release {
        object: "Table".into(),
    };
    assert_eq!(
        code(c.s.submit(c.bob, release.clone(), t(3))),
        ErrorCode::NotHolder
    );
    let ok = c.s.submit(c.ana, release.clone(), t(3)).unwrap();
    assert!(matches!(
        ok.events[0].body,
        EventBody::LeaseReleased {
            reason: ReleaseReason::Released,
            ..
        }
    ));
    assert_eq!(code(c.s.submit(c.ana, release, t(3))), ErrorCode::NotHolder);
    assert!(
        c.s.submit(c.bob, acquire("Table"), t(4)).is_ok(),
        "free again"
    );
}

#[test]
fn leases_lapse_unless_renewed() {
    let mut c = cast();
    c.s.submit(c.ana, acquire("Chair"), t(0)).unwrap();
    assert_eq!(
        code(c.s.submit(c.bob, acquire("Chair"), t(9_999))),
        ErrorCode::Leased
    );
    // Ana drags at t = 5 s: the lease now runs to 15 s.
    c.s.submit(c.ana, mv("Chair", 1.5), t(5_000)).unwrap();
    assert_eq!(
        code(c.s.submit(c.bob, mv("Chair", 3.0), t(14_999))),
        ErrorCode::Leased
    );
    assert!(c.s.tick(t(14_999)).is_empty());
    // Lapsed: it blocks nobody, even before tick announces it.
    assert!(c.s.submit(c.bob, mv("Chair", 3.0), t(15_000)).is_ok());
    let events = c.s.tick(t(15_000));
    assert!(matches!(
        events.as_slice(),
        [Event { body: EventBody::LeaseReleased { reason: ReleaseReason::Expired, holder, .. }, .. }] if *holder == c.ana
    ));
    assert!(c.s.tick(t(20_000)).is_empty());
    // Re-acquiring renews.
    c.s.submit(c.bob, acquire("Chair"), t(20_000)).unwrap();
    c.s.submit(c.bob, acquire("Chair"), t(29_000)).unwrap();
    assert_eq!(
        code(c.s.submit(c.ana, acquire("Chair"), t(38_999))),
        ErrorCode::Leased
    );
    // Taking over a lapsed lease announces its end first.
    let ok = c.s.submit(c.ana, acquire("Chair"), t(39_000)).unwrap();
    assert!(matches!(
        ok.events.as_slice(),
        [
            Event {
                body: EventBody::LeaseReleased {
                    reason: ReleaseReason::Expired,
                    ..
                },
                ..
            },
            Event {
                body: EventBody::LeaseAcquired { .. },
                ..
            }
        ]
    ));
}

#[test]
fn leaving_releases_every_lease() {
    let mut c = cast();
    c.s.submit(c.ana, acquire("Chair"), t(0)).unwrap();
    c.s.submit(c.ana, acquire("Table"), t(0)).unwrap();
    let events = c.s.leave(c.ana, t(1));
    assert_eq!(events.len(), 3);
    assert!(events[..2].iter().all(|e| matches!(
        e.body,
        EventBody::LeaseReleased {
            reason: ReleaseReason::Disconnected,
            ..
        }
    )));
    assert!(matches!(
        events[2].body,
        EventBody::Left {
            reason: LeaveReason::Disconnected,
            ..
        }
    ));
    assert!(
        c.s.leave(c.ana, t(2)).is_empty(),
        "leaving twice is harmless"
    );
    assert!(c.s.submit(c.bob, acquire("Chair"), t(2)).is_ok());
    assert_eq!(
        code(c.s.submit(c.ana, mv("Table", 1.0), t(2))),
        ErrorCode::UnknownUser
    );
}

#[test]
fn a_user_holds_a_bounded_number_of_leases() {
    let config = SessionConfig {
        max_leases_per_user: 1,
        ..Default::default()
    };
    let mut s = Session::new(room(), config);
    let (ana, _) = s.join("Ana", Role::Participant, t(0)).unwrap();
    s.submit(ana, acquire("Chair"), t(0)).unwrap();
    assert!(s.submit(ana, acquire("Chair"), t(1)).is_ok(), "renewal");
    assert_eq!(
        code(s.submit(ana, acquire("Table"), t(1))),
        ErrorCode::TooManyLeases
    );
}

#[test]
fn invalid_orders_leave_everything_unchanged() {
    let mut c = cast();
    c.s.submit(c.designer, mv("Chair", 1.0), t(0)).unwrap();
    let scene = c.s.scene().clone();
    let revision = c.s.revision();
    let d = c.designer;
    let flat = Order::Move {
        object: "Chair".into(),
        transform: Transform {
            scale: Vec3::new(1.0, 0.0, 1.0),
            ..Default::default()
        },
    };
    assert_eq!(code(c.s.submit(d, flat, t(1))), ErrorCode::Invalid);
    let nan = Order::Move {
        object: "Chair".into(),
        transform: at(f32::NAN, 0.0, 0.0),
    };
    assert_eq!(code(c.s.submit(d, nan, t(1))), ErrorCode::Invalid);
    // Out of the model's range: a move to 3e38 m, a scale of 1e30 (they used to reach the
    // engine and `/api/scene`).
    for far in [mv("Chair", 3e38), mv("Chair", 1e38)] {
        assert_eq!(code(c.s.submit(d, far, t(1))), ErrorCode::Invalid);
    }
    let huge = Order::Move {
        object: "Chair".into(),
        transform: Transform {
            scale: Vec3::splat(1e30),
            ..Default::default()
        },
    };
    assert_eq!(code(c.s.submit(d, huge, t(1))), ErrorCode::Invalid);
    assert_eq!(
        code(c.s.submit(d, mv("Chiar", 1.0), t(1))),
        ErrorCode::UnknownObject
    );
    let bad_paint = Order::SetMaterial {
        target: "Oak".into(),
        patch: MaterialPatch {
            reflectance: Some([1.5, 0.0, 0.0]),
            ..Default::default()
        },
    };
    assert_eq!(code(c.s.submit(d, bad_paint, t(1))), ErrorCode::Invalid);
    let nothing = Order::SetMaterial {
        target: "Oak".into(),
        patch: MaterialPatch::default(),
    };
    assert_eq!(code(c.s.submit(d, nothing, t(1))), ErrorCode::Invalid);
    let unknown = Order::SetMaterial {
        target: "Marble".into(),
        patch: MaterialPatch {
            reflectance: Some([0.5; 3]),
            ..Default::default()
        },
    };
    assert_eq!(code(c.s.submit(d, unknown, t(1))), ErrorCode::UnknownObject);
    // A modification tree whose second change fails changes nothing (transactional).
    let tree = "#VRML V2.0 utf8\nDEF Chair Transform { translation 5 0 0 }\nDEF Bulb PointLight { intensity 7000 }\n";
    assert_eq!(
        code(c.s.submit(d, Order::Edit { tree: tree.into() }, t(1))),
        ErrorCode::Invalid
    );
    let syntax = Order::Edit {
        tree: "#VRML V2.0 utf8\nDEF Chair Transform { translation 5 0 }\n".into(),
    };
    assert_eq!(code(c.s.submit(d, syntax, t(1))), ErrorCode::Invalid);
    let inline = Order::Edit {
        tree: "#VRML V2.0 utf8\nInline { url \"/etc/passwd\" }\n".into(),
    };
    let refused = c.s.submit(d, inline, t(1)).unwrap_err();
    assert!(refused.reason.contains("Inline"), "{refused}");
    let big = Order::Edit {
        tree: " ".repeat(c.s.config().max_tree_bytes + 1),
    };
    assert_eq!(code(c.s.submit(d, big, t(1))), ErrorCode::TooLarge);
    let empty = Order::Edit {
        tree: "#VRML V2.0 utf8\n".into(),
    };
    assert_eq!(code(c.s.submit(d, empty, t(1))), ErrorCode::Invalid);
    assert_eq!(
        code(c.s.submit(d, Order::Chat { text: "  ".into() }, t(1))),
        ErrorCode::Invalid
    );
    let long = Order::Chat {
        text: "é".repeat(2001),
    };
    assert_eq!(code(c.s.submit(d, long, t(1))), ErrorCode::TooLarge);
    let mut pose = Pose::default();
    pose.position[0] = f32::INFINITY;
    assert_eq!(
        code(c.s.submit(d, Order::Camera { pose }, t(1))),
        ErrorCode::Invalid
    );
    assert_eq!(
        code(c.s.submit(d, acquire("Nope"), t(1))),
        ErrorCode::UnknownObject
    );
    let root = c.s.scene().get(c.s.scene().root).unwrap().name.clone();
    assert_eq!(
        code(c.s.submit(d, acquire(&root), t(1))),
        ErrorCode::Invalid
    );
    assert_eq!(
        code(c.s.submit(d, mv(&root, 1.0), t(1))),
        ErrorCode::Invalid
    );
    assert_eq!(c.s.scene(), &scene);
    assert_eq!(c.s.revision(), revision);
    assert_eq!(c.s.leases().count(), 0);
}

#[test]
fn revisions_strictly_increase_one_per_event() {
    let mut c = cast();
    let mut last = c.s.revision();
    assert_eq!(last, 5, "five joins");
    let orders = [
        (c.ana, acquire("Chair")),
        (c.ana, mv("Chair", 1.0)),
        (c.ana, mv("Chair", 1.5)),
        (
            c.bob,
            Order::Chat {
                text: "nice".into(),
            },
        ),
        (
            c.ana,
            Order::Release {
                object: "Chair".into(),
            },
        ),
        (c.designer, mv("NorthWall", 0.1)),
    ];
    let mut scene_revisions = Vec::new();
    for (k, (user, order)) in orders.into_iter().enumerate() {
        let ok = c.s.submit(user, order, t(k as u64)).unwrap();
        for e in &ok.events {
            assert_eq!(e.revision, last + 1);
            last = e.revision;
            if let EventBody::Applied { scene_revision, .. } = e.body {
                scene_revisions.push(scene_revision);
            }
        }
        assert_eq!(
            ok.revision, last,
            "the order's revision is its last event's"
        );
        // A refused order in between takes no revision.
        assert!(c.s.submit(c.viewer, mv("Chair", 9.0), t(k as u64)).is_err());
    }
    assert_eq!(scene_revisions, [1, 2, 3]);
    assert_eq!(c.s.scene().revision, 3);
    let texture = c.s.record_texture("Floor#0", 1, None, t(9)).unwrap();
    assert_eq!(texture.revision, last + 1);
}

#[test]
fn textures_keep_their_latest_version() {
    let mut s = Session::new(room(), SessionConfig::default());
    assert!(s.record_texture("Floor#0", 2, None, t(0)).is_some());
    assert!(s.record_texture("Floor#0", 2, None, t(1)).is_none());
    assert!(s.record_texture("Floor#0", 1, None, t(1)).is_none());
    assert!(s.record_texture("Floor#0", 3, None, t(2)).is_some());
    assert!(s.record_texture("TableTop#0", 1, None, t(2)).is_some());
    let snap = s.snapshot();
    assert_eq!(snap.textures.get("Floor#0"), Some(&3));
    assert_eq!(snap.textures.len(), 2);
}

#[test]
fn a_late_joiner_gets_the_current_scene_presence_leases_textures_and_chat() {
    let mut c = cast();
    c.s.submit(c.ana, acquire("Chair"), t(0)).unwrap();
    c.s.submit(c.ana, mv("Chair", 2.5), t(1)).unwrap();
    c.s.submit(
        c.bob,
        Order::Chat {
            text: "better".into(),
        },
        t(2),
    )
    .unwrap();
    c.s.record_texture("Floor#0", 4, None, t(3));
    c.s.leave(c.viewer, t(4));
    let (late, events) = c.s.join("Liz", Role::Viewer, t(5)).unwrap();
    let snap = c.s.snapshot();
    assert_eq!(snap.revision, events[0].revision);
    assert_eq!(snap.revision, c.s.revision());
    assert_eq!(snap.scene_revision, 1);
    let names: Vec<&str> = snap.users.iter().map(|a| a.name.as_str()).collect();
    assert_eq!(names, ["Ana", "Bob", "Dee", "Ada", "Liz"]);
    assert!(snap.users.iter().any(|a| a.id == late));
    assert_eq!(snap.leases.len(), 1);
    assert_eq!(
        (snap.leases[0].object.as_str(), snap.leases[0].holder),
        ("Chair", c.ana)
    );
    assert_eq!(snap.textures.get("Floor#0"), Some(&4));
    assert_eq!(snap.chat.len(), 1);
    assert_eq!(snap.chat[0].text, "better");
    let chair = snap.objects.iter().find(|o| o.name == "Chair").unwrap();
    assert_eq!(chair.parent.as_deref(), Some("Room"));
    assert_eq!(chair.class, ObjectClass::Furniture);
    assert!(snap
        .objects
        .iter()
        .any(|o| o.name == "NorthWall" && o.class == ObjectClass::Structure));
    // The VRML reads back into the same objects, with the chair where Ana left it.
    let world = vrml97::load_str("snapshot.wrl", &snap.vrml, &Default::default()).unwrap();
    let copy = scene::vrml::from_world(&world, None, &Default::default()).unwrap();
    for name in [
        "Room",
        "Table",
        "DeskLamp",
        "Bulb",
        "Chair",
        "NorthWall",
        "Floor",
    ] {
        assert!(copy.find(name).is_some(), "{name} in the snapshot");
    }
    assert_eq!(translation_in(&copy, "Chair"), Vec3::new(2.5, 0.0, 0.0));
    // It is serialisable as it is.
    let json = serde_json::to_string(&snap).unwrap();
    let back: Snapshot = serde_json::from_str(&json).unwrap();
    assert_eq!(back, snap);
}

fn translation_in(s: &Scene, object: &str) -> Vec3 {
    let id = s.find(object).unwrap();
    s.get(id).unwrap().transform.translation
}

#[test]
fn the_chat_history_is_bounded() {
    let config = SessionConfig {
        chat_history: 3,
        ..Default::default()
    };
    let mut s = Session::new(room(), config);
    let (ana, _) = s.join("Ana", Role::Viewer, t(0)).unwrap();
    for k in 0..5 {
        s.submit(
            ana,
            Order::Chat {
                text: format!("line {k}"),
            },
            t(k),
        )
        .unwrap();
    }
    let chat: Vec<String> = s.snapshot().chat.into_iter().map(|l| l.text).collect();
    assert_eq!(chat, ["line 2", "line 3", "line 4"]);
}

#[test]
fn components_come_from_the_library_with_fresh_names() {
    let mut c = cast();
    let world = vrml97::load_str(
        Path::new("lamp.wrl"),
        "#VRML V2.0 utf8\nDEF Shade Shape { geometry Box { size 0.3 0.2 0.3 } }\nDEF Bulb PointLight { intensity 0.4 }\n",
        &Default::default(),
    )
    .unwrap();
    let lamp = scene::vrml::from_world(&world, None, &Default::default()).unwrap();
    c.s.add_component("FloorLamp", lamp);
    let add = |name: Option<&str>| Order::AddComponent {
        component: "FloorLamp".into(),
        parent: "Room".into(),
        name: name.map(String::from),
        transform: at(1.0, 0.0, 1.0),
    };
    assert_eq!(
        code(c.s.submit(c.ana, add(None), t(1))),
        ErrorCode::Forbidden
    );
    let ok = c.s.submit(c.designer, add(None), t(1)).unwrap();
    let EventBody::Applied { changes, .. } = &ok.events[0].body else {
        panic!()
    };
    assert_eq!(
        changes.added,
        ["FloorLamp", "Shade", "Bulb_2"],
        "Bulb is taken"
    );
    let ok =
        c.s.submit(c.designer, add(Some("ReadingLamp")), t(2))
            .unwrap();
    let EventBody::Applied { changes, .. } = &ok.events[0].body else {
        panic!()
    };
    assert_eq!(changes.added, ["ReadingLamp", "Shade_2", "Bulb_3"]);
    assert_eq!(translation(&c.s, "ReadingLamp"), Vec3::new(1.0, 0.0, 1.0));
    assert_eq!(c.s.class_of("ReadingLamp"), Some(ObjectClass::Luminaire));
    assert_eq!(
        code(c.s.submit(c.designer, add(Some("Chair")), t(3))),
        ErrorCode::Invalid
    );
    let unknown = Order::AddComponent {
        component: "Sofa".into(),
        parent: "Room".into(),
        name: None,
        transform: Transform::IDENTITY,
    };
    assert_eq!(
        code(c.s.submit(c.designer, unknown, t(3))),
        ErrorCode::UnknownComponent
    );
    let nowhere = Order::AddComponent {
        component: "FloorLamp".into(),
        parent: "Attic".into(),
        name: None,
        transform: Transform::IDENTITY,
    };
    assert_eq!(
        code(c.s.submit(c.designer, nowhere, t(3))),
        ErrorCode::UnknownObject
    );
    // Nothing is added under an object someone else drags.
    c.s.submit(c.ana, acquire("Table"), t(4)).unwrap();
    let under_table = Order::AddComponent {
        component: "FloorLamp".into(),
        parent: "Table".into(),
        name: None,
        transform: Transform::IDENTITY,
    };
    assert_eq!(
        code(c.s.submit(c.designer, under_table, t(4))),
        ErrorCode::Leased
    );
}

#[test]
fn a_designer_changes_a_components_figures_and_undoes_it() {
    let mut c = cast();
    let set = |power: Option<f32>, mass: Option<f32>| Order::SetComponent {
        object: "DeskLamp".into(),
        mass_kg: mass,
        power_w: power,
        flux_lm: None,
    };
    let component = |s: &Session| {
        let id = s.scene().find("DeskLamp").unwrap();
        s.scene().get(id).unwrap().component.clone()
    };
    // Choosing a component's figures is a designer's: participants and viewers may not.
    assert_eq!(
        code(c.s.submit(c.ana, set(Some(300.0), None), t(1))),
        ErrorCode::Forbidden
    );
    assert_eq!(
        code(c.s.submit(c.viewer, set(Some(300.0), None), t(1))),
        ErrorCode::Forbidden
    );
    let ok =
        c.s.submit(c.designer, set(Some(300.0), None), t(1))
            .unwrap();
    let EventBody::Applied { verb, batch, .. } = &ok.events[0].body else {
        panic!("{:?}", ok.events)
    };
    assert_eq!(verb, "set-component");
    assert!(matches!(&batch[0], Modification::SetComponent { object, .. } if object == "DeskLamp"));
    assert_eq!(component(&c.s).and_then(|k| k.power_w), Some(300.0));
    // The keys given replace, the others stay.
    c.s.submit(c.designer, set(None, Some(2.5)), t(2)).unwrap();
    let now = component(&c.s).unwrap();
    assert_eq!((now.power_w, now.mass_kg), (Some(300.0), Some(2.5)));
    // Nothing to change, bad numbers, an unknown object, a shape: refused, nothing changes.
    assert_eq!(
        code(c.s.submit(c.designer, set(None, None), t(3))),
        ErrorCode::Invalid
    );
    assert_eq!(
        code(c.s.submit(c.designer, set(Some(-5.0), None), t(3))),
        ErrorCode::Invalid
    );
    let shape = Order::SetComponent {
        object: "TableTop".into(),
        mass_kg: Some(1.0),
        power_w: None,
        flux_lm: None,
    };
    assert_eq!(
        code(c.s.submit(c.designer, shape, t(3))),
        ErrorCode::Invalid
    );
    let nowhere = Order::SetComponent {
        object: "Attic".into(),
        mass_kg: Some(1.0),
        power_w: None,
        flux_lm: None,
    };
    assert_eq!(
        code(c.s.submit(c.designer, nowhere, t(3))),
        ErrorCode::UnknownObject
    );
    assert_eq!(component(&c.s), Some(now));
    // Undone twice: the lamp has no figures again.
    c.s.submit(c.designer, Order::Undo, t(4)).unwrap();
    c.s.submit(c.designer, Order::Undo, t(5)).unwrap();
    assert_eq!(component(&c.s), None);
    // Another user's lease on the lamp blocks the change.
    c.s.submit(c.ana, acquire("DeskLamp"), t(6)).unwrap();
    assert_eq!(
        code(c.s.submit(c.designer, set(Some(10.0), None), t(6))),
        ErrorCode::Leased
    );
}

#[test]
fn a_drag_is_one_undo_step() {
    let mut c = cast();
    let start = translation(&c.s, "Chair");
    let release = || Order::Release {
        object: "Chair".into(),
    };
    // One drag: acquire, three moves, release.
    c.s.submit(c.ana, acquire("Chair"), t(1)).unwrap();
    for (k, x) in [1.5f32, 2.0, 2.5].into_iter().enumerate() {
        c.s.submit(c.ana, mv("Chair", x), t(2 + k as u64)).unwrap();
    }
    c.s.submit(c.ana, release(), t(5)).unwrap();
    // A second drag, and a move without a lease: each its own step.
    c.s.submit(c.ana, acquire("Chair"), t(6)).unwrap();
    c.s.submit(c.ana, mv("Chair", 3.0), t(7)).unwrap();
    c.s.submit(c.ana, mv("Chair", 3.5), t(8)).unwrap();
    c.s.submit(c.ana, release(), t(9)).unwrap();
    c.s.submit(c.ana, mv("Chair", -1.0), t(10)).unwrap();
    c.s.submit(c.ana, Order::Undo, t(11)).unwrap();
    assert_eq!(translation(&c.s, "Chair").x, 3.5, "the lone move undone");
    c.s.submit(c.ana, Order::Undo, t(12)).unwrap();
    assert_eq!(
        translation(&c.s, "Chair").x,
        2.5,
        "the second drag undone whole"
    );
    c.s.submit(c.ana, Order::Undo, t(13)).unwrap();
    assert_eq!(
        translation(&c.s, "Chair"),
        start,
        "the first drag undone whole"
    );
    c.s.submit(c.ana, Order::Redo, t(14)).unwrap();
    assert_eq!(
        translation(&c.s, "Chair").x,
        2.5,
        "redone to where the drag ended"
    );
    // Another user's drag of another object is theirs: Ana's undo takes back her own.
    c.s.submit(c.bob, acquire("Table"), t(15)).unwrap();
    c.s.submit(c.bob, mv("Table", 1.0), t(16)).unwrap();
    c.s.submit(c.ana, Order::Undo, t(17)).unwrap();
    assert_eq!(translation(&c.s, "Chair"), start);
    assert_eq!(translation(&c.s, "Table").x, 1.0);
}

fn parent_of(s: &Session, name: &str) -> String {
    let id = s.scene().find(name).unwrap();
    let p = s.scene().get(id).unwrap().parent.unwrap();
    s.scene().get(p).unwrap().name.clone()
}

fn world_of(s: &Session, name: &str) -> glam::Mat4 {
    s.scene().world_transform(s.scene().find(name).unwrap())
}

#[test]
fn duplicate_copies_a_subtree_with_fresh_names_and_undo_removes_it() {
    let mut c = cast();
    let dup = |object: &str, name: Option<&str>| Order::Duplicate {
        object: object.into(),
        name: name.map(String::from),
        transform: Some(at(-1.0, 0.0, 0.5)),
    };
    assert_eq!(
        code(c.s.submit(c.ana, dup("Chair", None), t(1))),
        ErrorCode::Forbidden
    );
    let ok = c.s.submit(c.designer, dup("Table", None), t(1)).unwrap();
    let EventBody::Applied { verb, changes, .. } = &ok.events[0].body else {
        panic!("{:?}", ok.events)
    };
    assert_eq!(verb, "duplicate");
    assert_eq!(
        changes.added,
        ["Table_2", "TableTop_2", "DeskLamp_2", "Bulb_2"]
    );
    assert_eq!(parent_of(&c.s, "Table_2"), "Room");
    assert_eq!(translation(&c.s, "Table_2"), Vec3::new(-1.0, 0.0, 0.5));
    assert_eq!(translation(&c.s, "Table"), Vec3::ZERO, "the original stays");
    // The copy's material is the original's (a copy of it), its light a light.
    let lamp = c.s.scene().find("Bulb_2").unwrap();
    assert!(matches!(
        c.s.scene().get(lamp).unwrap().kind,
        scene::ObjectKind::Light(_)
    ));
    // A name of one's own, if free and valid.
    c.s.submit(c.designer, dup("Chair", Some("Stool")), t(2))
        .unwrap();
    assert_eq!(parent_of(&c.s, "Stool"), "Room");
    for bad in ["Chair", "two words", ""] {
        assert_eq!(
            code(c.s.submit(c.designer, dup("Chair", Some(bad)), t(3))),
            ErrorCode::Invalid,
            "{bad:?}"
        );
    }
    assert_eq!(
        code(c.s.submit(c.designer, dup("Attic", None), t(3))),
        ErrorCode::UnknownObject
    );
    c.s.submit(c.designer, Order::Undo, t(4)).unwrap();
    c.s.submit(c.designer, Order::Undo, t(5)).unwrap();
    assert!(c.s.scene().find("Stool").is_none() && c.s.scene().find("Table_2").is_none());
    assert!(c.s.scene().find("Bulb_2").is_none());
}

#[test]
fn group_and_ungroup_keep_every_world_pose_and_undo_exactly() {
    let mut c = cast();
    c.s.submit(c.designer, mv("Table", 0.7), t(1)).unwrap();
    let before: Vec<glam::Mat4> = ["Chair", "Table", "TableTop", "Bulb"]
        .iter()
        .map(|n| world_of(&c.s, n))
        .collect();
    let group = |objects: &[&str], name: &str| Order::Group {
        objects: objects.iter().map(|s| s.to_string()).collect(),
        name: name.into(),
    };
    assert_eq!(
        code(c.s.submit(c.ana, group(&["Chair", "Table"], "Set"), t(2))),
        ErrorCode::Forbidden
    );
    assert_eq!(
        code(c.s.submit(c.designer, group(&["Chair", "TableTop"], "Set"), t(2))),
        ErrorCode::Invalid,
        "not siblings"
    );
    assert_eq!(
        code(c.s.submit(c.designer, group(&["Chair", "Chair"], "Set"), t(2))),
        ErrorCode::Invalid
    );
    assert_eq!(
        code(c.s.submit(c.designer, group(&["Chair"], "Table"), t(2))),
        ErrorCode::Invalid,
        "name taken"
    );
    assert_eq!(
        code(c.s.submit(c.designer, group(&[], "Set"), t(2))),
        ErrorCode::Invalid
    );
    c.s.submit(c.designer, group(&["Chair", "Table"], "Set"), t(3))
        .unwrap();
    assert_eq!(
        (parent_of(&c.s, "Chair"), parent_of(&c.s, "Table")),
        ("Set".into(), "Set".into())
    );
    assert_eq!(parent_of(&c.s, "Set"), "Room");
    let check = |s: &Session| {
        for (n, m) in ["Chair", "Table", "TableTop", "Bulb"].iter().zip(&before) {
            assert!(world_of(s, n).abs_diff_eq(*m, 1e-5), "{n} moved");
        }
    };
    check(&c.s);
    // The group moves its parts; ungrouped, they stay where the group took them.
    c.s.submit(c.designer, mv("Set", 1.0), t(4)).unwrap();
    let moved = world_of(&c.s, "TableTop");
    c.s.submit(
        c.designer,
        Order::Ungroup {
            object: "Set".into(),
        },
        t(5),
    )
    .unwrap();
    assert!(c.s.scene().find("Set").is_none());
    assert_eq!(parent_of(&c.s, "Table"), "Room");
    assert!(world_of(&c.s, "TableTop").abs_diff_eq(moved, 1e-5));
    // Undo: the group again, then where it was, then no group: as at the start.
    for k in 6..9 {
        c.s.submit(c.designer, Order::Undo, t(k)).unwrap();
    }
    assert!(c.s.scene().find("Set").is_none());
    assert_eq!(parent_of(&c.s, "Chair"), "Room");
    check(&c.s);
    // What is more than a plain group is refused.
    let ungroup = |object: &str| Order::Ungroup {
        object: object.into(),
    };
    assert_eq!(
        code(c.s.submit(c.designer, ungroup("TableTop"), t(9))),
        ErrorCode::Invalid,
        "a shape"
    );
    let figures = Order::SetComponent {
        object: "Table".into(),
        mass_kg: Some(20.0),
        power_w: None,
        flux_lm: None,
    };
    c.s.submit(c.designer, figures, t(9)).unwrap();
    let r = c.s.submit(c.designer, ungroup("Table"), t(10)).unwrap_err();
    assert!(r.reason.contains("component instance"), "{}", r.reason);
    assert_eq!(
        code(c.s.submit(c.ana, ungroup("Chair"), t(10))),
        ErrorCode::Forbidden
    );
}

#[test]
fn designers_send_modification_trees_checked_change_by_change() {
    let mut c = cast();
    let tree = "#VRML V2.0 utf8\nDEF Chair Transform { translation 3 0 0 }\nDEF Bulb PointLight { intensity 0.9 }\n";
    let ok =
        c.s.submit(c.designer, Order::Edit { tree: tree.into() }, t(1))
            .unwrap();
    let EventBody::Applied {
        verb,
        batch,
        changes,
        ..
    } = &ok.events[0].body
    else {
        panic!()
    };
    assert_eq!(verb, "edit");
    assert_eq!(batch.len(), 2);
    assert_eq!(changes.changed, ["Bulb", "Chair"]);
    assert_eq!(translation(&c.s, "Chair"), Vec3::new(3.0, 0.0, 0.0));
    // Each change of the tree is checked against leases too.
    c.s.submit(c.ana, acquire("Chair"), t(2)).unwrap();
    let refused =
        c.s.submit(c.designer, Order::Edit { tree: tree.into() }, t(3))
            .unwrap_err();
    assert_eq!(refused.code, ErrorCode::Leased);
}

#[test]
fn orders_and_events_are_serialisable() {
    let orders = vec![
        mv("Chair", 1.0),
        acquire("Chair"),
        Order::Chat { text: "hi".into() },
        Order::Camera {
            pose: Pose::default(),
        },
        Order::SetRole {
            user: UserId(3),
            role: Role::Designer,
        },
    ];
    for o in orders {
        let json = serde_json::to_string(&o).unwrap();
        assert_eq!(serde_json::from_str::<Order>(&json).unwrap(), o, "{json}");
    }
    let json = serde_json::to_value(acquire("Chair")).unwrap();
    assert_eq!(
        json,
        serde_json::json!({ "type": "acquire", "object": "Chair" })
    );
    let mut c = cast();
    let ok = c.s.submit(c.ana, mv("Chair", 1.0), t(1)).unwrap();
    let json = serde_json::to_string(&ok).unwrap();
    assert_eq!(serde_json::from_str::<Accepted>(&json).unwrap(), ok);
    let reject = code(c.s.submit(c.viewer, mv("Chair", 1.0), t(1)));
    assert_eq!(
        serde_json::to_value(reject).unwrap(),
        serde_json::json!("forbidden")
    );
}

fn related(s: &Scene, a: &str, b: &str) -> bool {
    let (Some(a), Some(b)) = (s.find(a), s.find(b)) else {
        return false;
    };
    let up = |from: scene::ObjectId, to: scene::ObjectId| {
        let mut at = Some(from);
        while let Some(cur) = at {
            if cur == to {
                return true;
            }
            at = s.get(cur).and_then(|o| o.parent);
        }
        false
    };
    up(a, b) || up(b, a)
}

fn check_invariants(s: &Session, now: Millis) {
    s.scene().validate().expect("the scene stays consistent");
    let all = classify_all(s.scene(), &s.classes);
    for (id, _) in s.scene().objects() {
        assert_eq!(all.get(&id), Some(&classify(s.scene(), &s.classes, id)));
    }
    let mut names: Vec<&str> = s.users().map(|a| a.name.as_str()).collect();
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), s.users().count(), "display names are unique");
    let leases: Vec<&Lease> = s.leases().collect();
    for l in &leases {
        assert!(s.avatar(l.holder).is_some(), "{l:?}: the holder is present");
        assert!(
            s.scene().find(&l.object).is_some(),
            "{l:?}: the object exists"
        );
        let count = leases.iter().filter(|m| m.holder == l.holder).count();
        assert!(count <= s.config().max_leases_per_user);
    }
    for a in &leases {
        for b in &leases {
            let both_live = a.expires > now && b.expires > now;
            if a.holder != b.holder && both_live {
                assert!(
                    !related(s.scene(), &a.object, &b.object),
                    "live leases of two users overlap: {a:?} {b:?}"
                );
            }
        }
    }
}

#[test]
fn random_sessions_keep_their_invariants() {
    let objects = [
        "Chair",
        "Table",
        "TableTop",
        "DeskLamp",
        "Bulb",
        "Room",
        "NorthWall",
        "Floor",
        "Ghost",
    ];
    let roles = Role::ALL;
    let (mut acquired, mut leased, mut expired) = (0, 0, 0);
    for seed in 1..=12u64 {
        let mut rng = fastrand::Rng::with_seed(seed);
        let config = SessionConfig {
            lease_timeout: 800,
            max_users: 5,
            max_leases_per_user: 3,
            ..Default::default()
        };
        let mut s = Session::new(room(), config);
        let lamp = scene::vrml::from_world(
            &vrml97::load_str(
                "lamp.wrl",
                "#VRML V2.0 utf8\nDEF Lamp PointLight { intensity 0.3 }\n",
                &Default::default(),
            )
            .unwrap(),
            None,
            &Default::default(),
        )
        .unwrap();
        s.add_component("Lamp", lamp);
        let mut users: Vec<UserId> = Vec::new();
        let mut now = 0u64;
        let (mut accepted, mut refused) = (0, 0);
        for _ in 0..300 {
            now += rng.u64(..150);
            let at_ = Millis(now);
            let scene_before = s.scene().clone();
            let revision_before = s.revision();
            let dice = rng.u64(..100);
            let result: Result<Vec<Event>, Reject> = if users.is_empty() || dice < 6 {
                let role = roles[rng.usize(..roles.len())];
                let name = ["Ana", "Bob", "Cy", "Dee"][rng.usize(..4)];
                s.join(name, role, at_).map(|(id, events)| {
                    users.push(id);
                    events
                })
            } else if dice < 9 {
                let k = rng.usize(..users.len());
                let id = users.swap_remove(k);
                Ok(s.leave(id, at_))
            } else if dice < 14 {
                Ok(s.tick(at_))
            } else {
                // Sometimes a user who has left (or been kicked).
                let user = if rng.u64(..20) == 0 {
                    UserId(rng.u64(..40))
                } else {
                    users[rng.usize(..users.len())]
                };
                let object = objects[rng.usize(..objects.len())].to_string();
                let x = rng.u64(..5) as f32 - 2.0;
                let order = match rng.u64(..14) {
                    0..=3 => mv(&object, x),
                    4 | 5 => acquire(&object),
                    6 => Order::Release { object },
                    7 => Order::Chat { text: "hm".into() },
                    8 => Order::Camera {
                        pose: Pose::default(),
                    },
                    9 => Order::SetLight {
                        object,
                        patch: LightPatch {
                            on: Some(rng.bool()),
                            ..Default::default()
                        },
                    },
                    10 => Order::SetMaterial {
                        target: object,
                        patch: MaterialPatch {
                            reflectance: Some([0.5, 0.4, 0.3]),
                            ..Default::default()
                        },
                    },
                    11 => Order::AddComponent {
                        component: "Lamp".into(),
                        parent: object,
                        name: None,
                        transform: Transform::IDENTITY,
                    },
                    12 => {
                        if rng.u64(..4) == 0 {
                            Order::Remove { object }
                        } else {
                            Order::Edit {
                                tree: format!(
                                    "#VRML V2.0 utf8\nDEF {object} Transform {{ translation {x} 0 0 }}\n"
                                ),
                            }
                        }
                    }
                    _ => {
                        let target = users[rng.usize(..users.len())];
                        if rng.bool() {
                            Order::SetRole {
                                user: target,
                                role: roles[rng.usize(..roles.len())],
                            }
                        } else {
                            Order::Kick { user: target }
                        }
                    }
                };
                s.submit(user, order, at_).map(|a| {
                    assert_eq!(a.revision, s.revision());
                    a.events
                })
            };
            match result {
                Ok(events) => {
                    accepted += 1;
                    let mut rev = revision_before;
                    for e in &events {
                        match e.body {
                            EventBody::LeaseAcquired { .. } => acquired += 1,
                            EventBody::LeaseReleased {
                                reason: ReleaseReason::Expired,
                                ..
                            } => expired += 1,
                            _ => {}
                        }
                        assert_eq!(e.revision, rev + 1, "one revision per event");
                        rev = e.revision;
                        if let EventBody::Left { user, .. } = e.body {
                            users.retain(|&u| u != user);
                        }
                    }
                    assert_eq!(rev, s.revision());
                }
                Err(r) => {
                    refused += 1;
                    leased += usize::from(r.code == ErrorCode::Leased);
                    assert_eq!(s.scene(), &scene_before, "a refusal changes nothing");
                    assert_eq!(s.revision(), revision_before);
                }
            }
            check_invariants(&s, at_);
        }
        assert!(
            accepted > 50 && refused > 20,
            "seed {seed}: {accepted} accepted, {refused} refused"
        );
    }
    assert!(
        acquired > 20 && leased > 5 && expired > 5,
        "leases are exercised: {acquired} acquired, {leased} conflicts, {expired} expired"
    );
}

/// A stand-in for the lighting entity: its shape sensor takes the whole tree, then
/// modification batches; its shape effector names one texture per changed object,
/// versioned by scene revision.
struct Eclairagiste {
    scene: Option<Scene>,
}

impl viper::Entity<Payloads> for Eclairagiste {
    fn name(&self) -> &str {
        "eclairagiste"
    }
    fn kind(&self) -> viper::EntityKind {
        viper::EntityKind::AutonomousObject
    }
    fn sensors(&self) -> viper::Sensors {
        viper::Sensors::of(&[viper::StimulusKind::Shape])
    }
    fn on_stimulus(&mut self, envelope: &Envelope, effector: &mut Effector) {
        match &envelope.stimulus {
            Stimulus::Shape(ShapeStimulus::WholeTree { vrml, .. }) => {
                let world = vrml97::load_str("tree.wrl", vrml, &Default::default()).unwrap();
                self.scene =
                    Some(scene::vrml::from_world(&world, None, &Default::default()).unwrap());
            }
            Stimulus::Shape(ShapeStimulus::Modifications { revision, batch }) => {
                let scene = self.scene.as_mut().expect("the whole tree came first");
                let changes = scene.apply(batch).expect("the session sent a valid batch");
                for id in changes.affected(scene) {
                    if let Some(o) = scene.get(id) {
                        if matches!(o.kind, scene::ObjectKind::Shape(_)) {
                            effector.emit(Stimulus::Texture {
                                name: format!("{}#0", o.name),
                                version: *revision,
                            });
                        }
                    }
                }
            }
            _ => {}
        }
    }
}

#[test]
fn the_session_feeds_the_lighting_entity_and_records_its_textures() {
    use std::time::Duration;
    let mut c = cast();
    let mut bus = Bus::in_process();
    bus.spawn(Eclairagiste { scene: None }).unwrap();
    let port = bus
        .port(
            "session",
            viper::EntityKind::InvisibleService,
            viper::Sensors::of(&[viper::StimulusKind::Texture]),
        )
        .unwrap();
    port.emit(c.s.whole_tree()).unwrap();
    let ok = c.s.submit(c.ana, mv("Table", 0.5), t(1)).unwrap();
    let shape = ok.events[0].shape_stimulus().expect("a scene change");
    port.emit(shape).unwrap();
    let texture = port
        .recv_timeout(Duration::from_secs(10))
        .expect("a texture");
    // The session's sensor records what the effector names (server::hub, on the real
    // path, adds the scene revision of the lighting status that follows).
    let Stimulus::Texture { name, version } = &texture.stimulus else {
        panic!("a texture stimulus: {:?}", texture.stimulus);
    };
    let event =
        c.s.record_texture(name, *version, None, t(2))
            .expect("a new version");
    assert!(matches!(
        &event.body,
        EventBody::Texture { name, version: 1, .. } if name == "TableTop#0"
    ));
    assert_eq!(c.s.snapshot().textures.get("TableTop#0"), Some(&1));
    assert!(
        c.s.record_texture(name, *version, None, t(3)).is_none(),
        "seen already"
    );
    let chat =
        c.s.submit(c.ana, Order::Chat { text: "ok".into() }, t(4))
            .unwrap();
    assert!(chat.events[0].shape_stimulus().is_none());
}

/// A 1 KB tree of nested USE copies (2^17 boxes) is refused with `too-large` at once, with
/// nothing changed; so is a tree of a few big shapes.
#[test]
fn exploding_modification_trees_are_too_large() {
    let mut c = cast();
    let scene = c.s.scene().clone();
    let mut chain = String::from("DEF L0 Shape { geometry Box {} }\n");
    for k in 1..=17 {
        chain.push_str(&format!(
            "DEF L{k} Group {{ children [ USE L{} USE L{} ] }}\n",
            k - 1,
            k - 1
        ));
    }
    let tree = format!("#VRML V2.0 utf8\nDEF Blast Group {{ children [ {chain} ] }}\n");
    assert!(tree.len() < 2048, "{}", tree.len());
    let started = std::time::Instant::now();
    let Err(refused) = c.s.submit(c.designer, Order::Edit { tree }, t(1)) else {
        panic!("the tree was accepted");
    };
    assert_eq!(refused.code, ErrorCode::TooLarge, "{}", refused.reason);
    assert!(
        started.elapsed() < std::time::Duration::from_secs(2),
        "{:?}",
        started.elapsed()
    );
    assert_eq!(format!("{:?}", c.s.scene()), format!("{scene:?}"));
}

#[test]
fn undo_and_redo_are_per_user_orders() {
    let mut c = cast();
    let start = translation(&c.s, "Chair");
    c.s.submit(c.ana, mv("Chair", 2.0), t(1)).unwrap();
    c.s.submit(c.bob, mv("Table", 3.0), t(2)).unwrap();
    c.s.submit(c.ana, mv("Chair", 2.5), t(3)).unwrap();
    // Ana's undo takes back Ana's last move, not Bob's.
    let undo = c.s.submit(c.ana, Order::Undo, t(4)).unwrap();
    assert!(matches!(
        &undo.events.last().unwrap().body,
        EventBody::Applied { verb, .. } if verb == "undo"
    ));
    assert_eq!(translation(&c.s, "Chair").x, 2.0);
    assert_eq!(translation(&c.s, "Table").x, 3.0);
    c.s.submit(c.ana, Order::Undo, t(5)).unwrap();
    assert_eq!(translation(&c.s, "Chair"), start);
    assert_eq!(
        code(c.s.submit(c.ana, Order::Undo, t(6))),
        ErrorCode::Invalid
    );
    // Redo, twice, then nothing more.
    c.s.submit(c.ana, Order::Redo, t(7)).unwrap();
    assert_eq!(translation(&c.s, "Chair").x, 2.0);
    c.s.submit(c.ana, Order::Redo, t(8)).unwrap();
    assert_eq!(translation(&c.s, "Chair").x, 2.5);
    assert_eq!(
        code(c.s.submit(c.ana, Order::Redo, t(9))),
        ErrorCode::Invalid
    );
    // A new change clears the redo history.
    c.s.submit(c.ana, Order::Undo, t(10)).unwrap();
    c.s.submit(c.ana, mv("Chair", 4.0), t(11)).unwrap();
    assert_eq!(
        code(c.s.submit(c.ana, Order::Redo, t(12))),
        ErrorCode::Invalid
    );
    // Bob's undo is his own.
    c.s.submit(c.bob, Order::Undo, t(13)).unwrap();
    assert_eq!(translation(&c.s, "Table").x, 0.0);
}

#[test]
fn undo_skips_changes_that_no_longer_apply_and_waits_for_leases() {
    let mut c = cast();
    c.s.submit(c.ana, mv("Chair", 2.0), t(1)).unwrap();
    c.s.submit(c.ana, mv("Table", 1.0), t(2)).unwrap();
    // Bob holds the table: Ana's undo waits (the change stays undoable).
    c.s.submit(c.bob, acquire("Table"), t(3)).unwrap();
    assert_eq!(
        code(c.s.submit(c.ana, Order::Undo, t(4))),
        ErrorCode::Leased
    );
    c.s.submit(
        c.bob,
        Order::Release {
            object: "Table".into(),
        },
        t(5),
    )
    .unwrap();
    // The designer removes the table: Ana's move of it no longer applies; her undo takes
    // back the chair's move instead.
    c.s.submit(
        c.designer,
        Order::Remove {
            object: "Table".into(),
        },
        t(6),
    )
    .unwrap();
    c.s.submit(c.ana, Order::Undo, t(7)).unwrap();
    assert_eq!(
        translation(&c.s, "Chair").x,
        1.0,
        "back where the room put it"
    );
    // The designer's removal is undone whole: the table, the top and the lamp on it.
    c.s.submit(c.designer, Order::Undo, t(8)).unwrap();
    for name in ["Table", "TableTop", "DeskLamp", "Bulb"] {
        assert!(c.s.scene().find(name).is_some(), "{name} is back");
    }
    // A viewer has nothing to undo.
    assert_eq!(
        code(c.s.submit(c.viewer, Order::Undo, t(9))),
        ErrorCode::Invalid
    );
}

#[test]
fn restoring_a_past_scene_is_one_undoable_change() {
    let mut c = cast();
    let then = c.s.scene().clone();
    c.s.submit(c.ana, mv("Chair", 2.0), t(1)).unwrap();
    c.s.submit(
        c.designer,
        Order::Remove {
            object: "Table".into(),
        },
        t(2),
    )
    .unwrap();
    // Participants may not; designers may.
    assert_eq!(
        c.s.restore_revision(c.ana, then.clone(), t(3))
            .unwrap_err()
            .code,
        ErrorCode::Forbidden
    );
    let ok =
        c.s.restore_revision(c.designer, then.clone(), t(4))
            .unwrap();
    assert!(matches!(
        &ok.events.last().unwrap().body,
        EventBody::Applied { verb, .. } if verb == "restore"
    ));
    assert_eq!(translation(&c.s, "Chair").x, 1.0);
    assert!(c.s.scene().find("TableTop").is_some());
    assert_eq!(
        c.s.scene().world_polygons().len(),
        then.world_polygons().len()
    );
    // Undone, the scene is as before the restore.
    c.s.submit(c.designer, Order::Undo, t(5)).unwrap();
    assert!(c.s.scene().find("Table").is_none());
    assert_eq!(translation(&c.s, "Chair").x, 2.0);
    // A pure session has no store to read a revision from.
    assert_eq!(
        code(c.s.submit(c.designer, Order::Restore { revision: 1 }, t(6))),
        ErrorCode::Invalid
    );
}

#[test]
fn a_lease_cannot_be_renewed_for_ever() {
    let mut c = cast();
    let cap = c.s.config().max_lease_hold;
    let timeout = c.s.config().lease_timeout;
    c.s.submit(c.ana, acquire("Chair"), t(0)).unwrap();
    // Renewed every 5 s (by moves and by re-acquiring) up to the cap.
    let mut now = 0;
    while now + 5_000 < cap {
        now += 5_000;
        let order = if now % 10_000 == 0 {
            mv("Chair", now as f32 * 1e-6)
        } else {
            acquire("Chair")
        };
        c.s.submit(c.ana, order, t(now)).unwrap();
    }
    let lease = c.s.leases().find(|l| l.object == "Chair").unwrap().clone();
    assert_eq!(lease.since, t(0));
    assert_eq!(lease.expires, t(cap), "no renewal goes past the cap");
    // Past it: Bob may take it; Ana may not, for a lease timeout.
    let after = cap + 1;
    let events = c.s.tick(t(after));
    assert!(events.iter().any(|e| matches!(
        e.body,
        EventBody::LeaseReleased {
            reason: ReleaseReason::Expired,
            ..
        }
    )));
    assert_eq!(
        code(c.s.submit(c.ana, acquire("Chair"), t(after + 1))),
        ErrorCode::Leased
    );
    c.s.submit(c.bob, acquire("Chair"), t(after + 2)).unwrap();
    c.s.submit(
        c.bob,
        Order::Release {
            object: "Chair".into(),
        },
        t(after + 3),
    )
    .unwrap();
    assert_eq!(
        code(c.s.submit(c.ana, acquire("Chair"), t(after + 4))),
        ErrorCode::Leased
    );
    c.s.submit(c.ana, acquire("Chair"), t(after + timeout + 1))
        .unwrap();
}

#[test]
fn a_tree_read_off_the_session_is_checked_again_when_applied() {
    let mut c = cast();
    // Read against the scene as it was…
    let cx = c.s.prepare_edit(c.designer).unwrap();
    assert_eq!(
        c.s.prepare_edit(c.ana).unwrap_err().code,
        ErrorCode::Forbidden
    );
    let tree = "#VRML V2.0 utf8\nDEF Chair Transform { translation 3 0 0 }\nDEF Stool Transform { children [ Shape { geometry Box { } } ] }\n";
    let batch = cx.parse(tree).unwrap();
    assert_eq!(batch.len(), 2);
    // …while the chair is removed meanwhile: the batch no longer applies, and nothing of
    // it is applied.
    c.s.submit(
        c.designer,
        Order::Remove {
            object: "Chair".into(),
        },
        t(1),
    )
    .unwrap();
    let r =
        c.s.submit_edit(c.designer, batch.clone(), t(2))
            .unwrap_err();
    assert_eq!(r.code, ErrorCode::UnknownObject, "{}", r.reason);
    assert!(c.s.scene().find("Stool").is_none());
    // Budgets hold off the session too.
    let big = format!("#VRML V2.0 utf8\n{}", "DEF X Group { }\n".repeat(20_000));
    assert_eq!(cx.parse(&big).unwrap_err().code, ErrorCode::TooLarge);
    // A participant's batch is refused when applied as well.
    assert_eq!(
        c.s.submit_edit(c.ana, batch, t(3)).unwrap_err().code,
        ErrorCode::Forbidden
    );
}

/// The rights matrix: role × order × protection profile. Each cell is one order by one
/// user on a fresh session, with the profiles set by the admin's `protect` orders; `y` is
/// accepted, `n` refused as `forbidden`. Columns: Vic (viewer), Ana and Bob
/// (participants), Dee (designer), Ada (admin).
#[test]
fn the_rights_matrix_of_roles_orders_and_protection_profiles() {
    let light = |patch: LightPatch| Order::SetLight {
        object: "Bulb".into(),
        patch,
    };
    let orders: Vec<(&str, Order)> = vec![
        ("move furniture", mv("Chair", 2.0)),
        ("move structure", mv("NorthWall", 0.5)),
        ("acquire furniture", acquire("Chair")),
        ("switch a light", light(LightPatch { intensity: Some(0.2), ..Default::default() })),
        ("colour a light", light(LightPatch { color: Some([1.0, 0.5, 0.5]), ..Default::default() })),
        (
            "change a shape's material",
            Order::SetMaterial {
                target: "TableTop".into(),
                patch: MaterialPatch { reflectance: Some([0.3; 3]), ..Default::default() },
            },
        ),
        ("remove furniture", Order::Remove { object: "Chair".into() }),
        (
            "add under the table",
            Order::Edit {
                tree: "#VRML V2.0 utf8\nDEF Table Transform { children [ DEF Cup Shape { geometry Box { size 0.1 0.1 0.1 } } ] }\n".into(),
            },
        ),
        ("chat", Order::Chat { text: "bonjour".into() }),
    ];
    let rule = |role: Option<Role>, users: &[&str]| Rule {
        role,
        users: users.iter().map(|u| u.to_string()).collect(),
    };
    type Profiles = Vec<(&'static str, Protection)>;
    let cases: Vec<(&str, Profiles, [&str; 9])> = vec![
        (
            "no profile",
            vec![],
            [
                "nyyyy", "nnnyy", "nyyyy", "nyyyy", "nnnyy", "nnnyy", "nnnyy", "nnnyy", "yyyyy",
            ],
        ),
        (
            "only Ana moves the chair",
            vec![(
                "Chair",
                Protection {
                    move_: Some(rule(None, &["Ana"])),
                    ..Default::default()
                },
            )],
            [
                "nynny", "nnnyy", "nynny", "nyyyy", "nnnyy", "nnnyy", "nnnyy", "nnnyy", "yyyyy",
            ],
        ),
        (
            "only admins modify the table and what it holds",
            vec![(
                "Table",
                Protection {
                    modify: Some(rule(Some(Role::Admin), &[])),
                    ..Default::default()
                },
            )],
            [
                "nyyyy", "nnnyy", "nyyyy", "nnnny", "nnnny", "nnnny", "nnnyy", "nnnny", "yyyyy",
            ],
        ),
        (
            "the room's profile, the chair's own move rule nearer",
            vec![
                (
                    "Room",
                    Protection {
                        move_: Some(rule(Some(Role::Participant), &[])),
                        remove: Some(rule(Some(Role::Designer), &["Bob"])),
                        ..Default::default()
                    },
                ),
                (
                    "Chair",
                    Protection {
                        move_: Some(rule(None, &["Bob"])),
                        ..Default::default()
                    },
                ),
            ],
            // Bob named for removal still lacks a participant's right to remove.
            [
                "nnyny", "nnnyy", "nnyny", "nyyyy", "nnnyy", "nnnyy", "nnnyy", "nnnyy", "yyyyy",
            ],
        ),
    ];
    for (case, profiles, expected) in &cases {
        for (row, (what, order)) in orders.iter().enumerate() {
            let want = expected[row].as_bytes();
            for (col, who) in ["Vic", "Ana", "Bob", "Dee", "Ada"].into_iter().enumerate() {
                let mut c = cast();
                for (object, p) in profiles {
                    let set = Order::Protect {
                        object: object.to_string(),
                        profile: Some(p.clone()),
                    };
                    c.s.submit(c.admin, set, t(0)).expect("the admin protects");
                }
                let user = [c.viewer, c.ana, c.bob, c.designer, c.admin][col];
                let got = c.s.submit(user, order.clone(), t(1));
                match want[col] {
                    b'y' => assert!(got.is_ok(), "{case}: {who} may {what}: {:?}", got.err()),
                    _ => {
                        let r = got.expect_err(&format!("{case}: {who} may not {what}"));
                        assert_eq!(
                            r.code,
                            ErrorCode::Forbidden,
                            "{case}: {who}, {what}: {}",
                            r.reason
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn only_admins_set_profiles_and_the_snapshot_shows_them() {
    let mut c = cast();
    let p = Protection {
        remove: Some(Rule {
            role: Some(Role::Admin),
            users: vec![],
        }),
        ..Default::default()
    };
    let set = |p: Option<Protection>| Order::Protect {
        object: "Table".into(),
        profile: p,
    };
    assert_eq!(
        code(c.s.submit(c.designer, set(Some(p.clone())), t(0))),
        ErrorCode::Forbidden
    );
    assert_eq!(
        code(c.s.submit(
            c.admin,
            Order::Protect {
                object: "Nope".into(),
                profile: None
            },
            t(0)
        )),
        ErrorCode::UnknownObject
    );
    let ok = c.s.submit(c.admin, set(Some(p.clone())), t(1)).unwrap();
    assert!(matches!(&ok.events[0].body, EventBody::Protected { object, .. } if object == "Table"));
    assert_eq!(c.s.snapshot().profiles.get("Table"), Some(&p));
    let r =
        c.s.submit(
            c.designer,
            Order::Remove {
                object: "TableTop".into(),
            },
            t(2),
        )
        .unwrap_err();
    assert!(
        r.reason.contains("by the profile of 'Table'"),
        "{}",
        r.reason
    );
    c.s.submit(c.admin, set(None), t(3)).unwrap();
    assert!(c.s.snapshot().profiles.is_empty());
    c.s.submit(
        c.designer,
        Order::Remove {
            object: "TableTop".into(),
        },
        t(4),
    )
    .unwrap();
}

/// The session fuzz target's driver on random byte strings (`session::drive`): every
/// order from every role, out-of-range values included, keeps the session's invariants.
#[test]
fn random_orders_from_random_roles_keep_the_invariants() {
    // A small deterministic generator: the same strings on every run.
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    for case in 0..300 {
        let len = 4 * (1 + case % 60);
        let bytes: Vec<u8> = (0..len)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                (x >> 24) as u8
            })
            .collect();
        if let Err(e) = drive::run(&bytes) {
            panic!("case {case}: {e}\nbytes: {bytes:?}");
        }
    }
}

/// Sets `profile` on `object` as the admin; returns the events.
fn protect(c: &mut Cast, object: &str, profile: Option<Protection>) -> Vec<Event> {
    let order = Order::Protect {
        object: object.into(),
        profile,
    };
    c.s.submit(c.admin, order, t(0))
        .expect("the admin protects")
        .events
}

fn see(role: Option<Role>, users: &[&str]) -> Option<Protection> {
    Some(Protection {
        see: Some(Rule {
            role,
            users: users.iter().map(|u| u.to_string()).collect(),
        }),
        ..Default::default()
    })
}

fn viewer_of(c: &Cast, user: UserId) -> Viewer {
    Viewer::of(c.s.avatar(user).expect("present"))
}

fn hidden_names(c: &Cast, user: UserId) -> Vec<String> {
    c.s.hidden(&viewer_of(c, user))
        .names()
        .map(str::to_string)
        .collect()
}

#[test]
fn see_is_inherited_and_a_nearer_rule_cannot_show_what_a_farther_one_hides() {
    let mut c = cast();
    let json = r#"{"see": {"users": ["Ana"]}}"#;
    let p: Protection = serde_json::from_str(json).expect("a see rule parses");
    assert_eq!(p, see(None, &["Ana"]).unwrap());
    assert_eq!(serde_json::to_string(&p).unwrap(), json.replace(' ', ""));
    assert!(!c.s.has_see_rules());
    protect(&mut c, "Table", see(None, &["Ana"]));
    // The lamp on the table lets everyone see it: still under the hidden table.
    protect(&mut c, "DeskLamp", see(Some(Role::Viewer), &[]));
    protect(&mut c, "Chair", see(Some(Role::Designer), &[]));
    assert!(c.s.has_see_rules());
    let table = ["Bulb", "DeskLamp", "Table", "TableTop"];
    let scene = c.s.scene();
    let chair: Vec<String> = scene
        .subtree(scene.find("Chair").unwrap())
        .into_iter()
        .map(|k| scene.get(k).unwrap().name.clone())
        .collect();
    assert_eq!(chair.len(), 2, "the chair and its shape");
    let mut all: Vec<String> = table.iter().map(|s| s.to_string()).collect();
    all.extend(chair.iter().cloned());
    all.sort();
    assert_eq!(
        hidden_names(&c, c.bob),
        all,
        "the table's and the chair's subtrees"
    );
    assert_eq!(hidden_names(&c, c.viewer), all);
    let mut chair_only = chair.clone();
    chair_only.sort();
    assert_eq!(
        hidden_names(&c, c.ana),
        chair_only,
        "Ana is named for the table"
    );
    assert_eq!(
        hidden_names(&c, c.designer),
        table,
        "a designer sees the chair"
    );
    assert!(
        hidden_names(&c, c.admin).is_empty(),
        "admins see everything"
    );
    let bob = viewer_of(&c, c.bob);
    assert!(c.s.hides(&bob, "Bulb") && !c.s.hides(&bob, "Floor") && !c.s.hides(&bob, "Nope"));
    // The role-less view (HTTP under an open gate): no name is ever named.
    let nameless = Viewer {
        role: Role::Designer,
        name: None,
    };
    assert_eq!(
        c.s.hidden(&nameless).names().collect::<Vec<_>>(),
        table,
        "the designer's role sees the chair, no name sees the table"
    );
}

#[test]
fn the_snapshot_leaves_hidden_objects_out() {
    let mut c = cast();
    c.s.submit(c.ana, acquire("Table"), t(0))
        .expect("Ana leases the table");
    c.s.record_texture("TableTop", 1, Some(0), t(0));
    c.s.record_texture("Floor", 1, Some(0), t(0));
    protect(&mut c, "Table", see(None, &["Ana"]));
    let bob = c.s.snapshot_for(&viewer_of(&c, c.bob));
    let names: Vec<&str> = bob.objects.iter().map(|o| o.name.as_str()).collect();
    for gone in ["Table", "TableTop", "DeskLamp", "Bulb"] {
        assert!(!names.contains(&gone), "{gone} in {names:?}");
        assert!(!bob.vrml.contains(gone), "{gone} in Bob's VRML");
    }
    assert!(names.contains(&"Chair") && bob.vrml.contains("DEF Chair"));
    assert!(
        bob.leases.is_empty(),
        "Ana's lease on the table is not shown"
    );
    assert_eq!(bob.textures.keys().collect::<Vec<_>>(), ["Floor"]);
    assert!(bob.profiles.is_empty(), "the table's profile names it");
    assert_eq!(bob.revision, c.s.revision());
    // Bob's VRML is a scene: it reads back without the table.
    let world = vrml97::load_str("bob.wrl", &bob.vrml, &Default::default()).expect("parses");
    let back = scene::vrml::from_world(&world, None, &Default::default()).expect("imports");
    assert!(back.find("Chair").is_some() && back.find("TableTop").is_none());
    // Ana and the admin get all of it, as `snapshot` does.
    for user in [c.ana, c.admin] {
        let full = c.s.snapshot_for(&viewer_of(&c, user));
        assert_eq!(full, c.s.snapshot());
        assert_eq!(full.leases.len(), 1);
        assert!(full.vrml.contains("DEF TableTop"));
    }
}

#[test]
fn orders_on_hidden_objects_are_refused_as_for_unknown_ones() {
    let mut c = cast();
    c.s.submit(c.designer, mv("TableTop", 0.5), t(0))
        .expect("Dee moves the top");
    c.s.submit(c.designer, acquire("DeskLamp"), t(0))
        .expect("Dee leases the lamp");
    let events = protect(&mut c, "Table", see(None, &["Ana"]));
    assert!(
        matches!(&events[0].body, EventBody::LeaseReleased { object, reason: ReleaseReason::Revoked, .. } if object == "DeskLamp"),
        "Dee's lease on what she may no longer see ends: {events:?}"
    );
    let orders = |name: &str| {
        vec![
            mv(name, 1.0),
            acquire(name),
            Order::Release {
                object: name.into(),
            },
            Order::SetMaterial {
                target: name.into(),
                patch: MaterialPatch {
                    reflectance: Some([0.5, 0.5, 0.5]),
                    ..Default::default()
                },
            },
            Order::SetLight {
                object: name.into(),
                patch: LightPatch {
                    on: Some(false),
                    ..Default::default()
                },
            },
            Order::Remove {
                object: name.into(),
            },
        ]
    };
    for hidden in ["Table", "TableTop", "DeskLamp", "Bulb"] {
        for (order, unknown) in orders(hidden).into_iter().zip(orders("Nope")) {
            let r =
                c.s.submit(c.designer, order.clone(), t(1))
                    .expect_err("refused");
            let u = c.s.submit(c.designer, unknown, t(1)).expect_err("refused");
            assert_eq!(r.code, u.code, "{order:?}: {}", r.reason);
            assert_eq!(r.reason, u.reason.replace("Nope", hidden), "{order:?}");
        }
    }
    // A modification tree changing the hidden table is refused: unknown object.
    let tree = "#VRML V2.0 utf8\nDEF Table Transform { translation 3 0 0 }\n";
    let r =
        c.s.submit(c.designer, Order::Edit { tree: tree.into() }, t(1));
    assert_eq!(code(r), ErrorCode::UnknownObject);
    // Her change of the top no longer applies: nothing to undo.
    let r =
        c.s.submit(c.designer, Order::Undo, t(1))
            .expect_err("refused");
    assert_eq!(r.code, ErrorCode::Invalid, "{}", r.reason);
    // Restoring replaces the whole scene: not for who does not see all of it.
    let r =
        c.s.restore_revision(c.designer, room(), t(1))
            .expect_err("refused");
    assert_eq!(r.code, ErrorCode::Forbidden);
    assert!(!r.reason.contains("Table"), "{}", r.reason);
    // Ana, named, and the admin may.
    c.s.submit(c.ana, mv("Table", 2.0), t(2))
        .expect("Ana moves the table");
    c.s.submit(c.admin, mv("TableTop", 0.0), t(2))
        .expect("the admin moves the top");
    assert_eq!(translation(&c.s, "Table").x, 2.0);
    // Shown again, Dee may move it.
    protect(&mut c, "Table", None);
    c.s.submit(c.designer, mv("Table", 3.0), t(3))
        .expect("visible again");
}

/// The events of an accepted order as `user` sees them, hidden from them `before`.
fn seen(c: &Cast, user: UserId, before: &Hidden, events: &[Event]) -> Vec<Event> {
    let after = c.s.hidden(&viewer_of(c, user));
    events
        .iter()
        .map(|e| c.s.view_event(e, before, &after))
        .collect()
}

#[test]
fn events_about_hidden_objects_are_filtered_and_keep_the_revision() {
    let mut c = cast();
    let nothing = Hidden::default();
    let bob = viewer_of(&c, c.bob);
    // Hiding the table: Bob's copy loses it (one removal, of the topmost).
    let events = protect(&mut c, "Table", see(None, &["Ana"]));
    let hidden = c.s.hidden(&bob);
    let got = seen(&c, c.bob, &nothing, &events);
    match &got[0].body {
        EventBody::Applied {
            verb,
            batch,
            changes,
            ..
        } => {
            assert_eq!(verb, "protect");
            assert_eq!(
                batch,
                &[Modification::Remove {
                    object: "Table".into()
                }]
            );
            assert_eq!(changes.removed, ["Table", "TableTop", "DeskLamp", "Bulb"]);
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(got[0].revision, events[0].revision);
    // Ana sees the profile as it is.
    assert_eq!(seen(&c, c.ana, &nothing, &events), events);

    // Ana moves the table and the chair in one edit: Bob gets the chair's move only.
    c.s.submit(c.ana, acquire("Table"), t(1)).expect("leases");
    let tree = "#VRML V2.0 utf8\nDEF Table Transform { translation 1 0 0 }\nDEF Chair Transform { translation 2 0 0 }\n";
    let r =
        c.s.submit(c.designer, Order::Edit { tree: tree.into() }, t(1));
    assert_eq!(
        code(r),
        ErrorCode::UnknownObject,
        "Dee does not see the table"
    );
    let lease =
        c.s.submit(c.admin, acquire("Chair"), t(1))
            .expect("leases")
            .events;
    assert_eq!(seen(&c, c.bob, &hidden, &lease), lease, "the chair is seen");
    let moved =
        c.s.submit(c.ana, mv("Table", 1.0), t(2))
            .expect("moves")
            .events;
    match &seen(&c, c.bob, &hidden, &moved)[0] {
        Event {
            revision,
            body:
                EventBody::Applied {
                    batch,
                    changes,
                    scene_revision,
                    ..
                },
            ..
        } => {
            assert_eq!(*revision, moved[0].revision, "the revision moves");
            assert!(batch.is_empty() && changes.changed.is_empty(), "{batch:?}");
            assert_eq!(*scene_revision, c.s.scene().revision);
        }
        other => panic!("{other:?}"),
    }
    // The lease on the table and the texture of its top: only the revision.
    let released =
        c.s.submit(
            c.ana,
            Order::Release {
                object: "Table".into(),
            },
            t(3),
        )
        .expect("released")
        .events;
    let texture =
        c.s.record_texture("TableTop", 1, Some(1), t(3))
            .expect("new");
    let floor = c.s.record_texture("Floor", 1, Some(1), t(3)).expect("new");
    let got = seen(
        &c,
        c.bob,
        &hidden,
        &[released[0].clone(), texture.clone(), floor.clone()],
    );
    assert_eq!(got[0].body, EventBody::Hidden);
    assert_eq!(got[1].body, EventBody::Hidden);
    assert_eq!(got[2], floor);
    assert_eq!(
        serde_json::to_value(&got[0]).unwrap()["body"],
        serde_json::json!({"type": "hidden"})
    );
    assert_eq!(
        seen(&c, c.ana, &nothing, std::slice::from_ref(&texture)),
        [texture]
    );

    // The admin removes the table and undoes it: Bob hears of neither.
    let removed =
        c.s.submit(
            c.admin,
            Order::Remove {
                object: "Table".into(),
            },
            t(4),
        )
        .expect("removed")
        .events;
    let after_removal = c.s.hidden(&bob);
    assert!(after_removal.is_empty(), "nothing left to hide");
    match &c.s.view_event(&removed[0], &hidden, &after_removal).body {
        EventBody::Applied { batch, changes, .. } => {
            assert!(
                batch.is_empty() && changes.removed.is_empty(),
                "{changes:?}"
            );
        }
        other => panic!("{other:?}"),
    }
    let back =
        c.s.submit(c.admin, Order::Undo, t(5))
            .expect("undone")
            .events;
    match &seen(&c, c.bob, &after_removal, &back)[0].body {
        EventBody::Applied { batch, changes, .. } => {
            assert!(batch.is_empty(), "the table comes back hidden: {batch:?}");
            assert!(changes.added.is_empty());
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(c.s.hidden(&bob), hidden);

    // Showing it again: Bob's copy gets the table's subtree, under the room.
    let events = protect(&mut c, "Table", None);
    let got = seen(&c, c.bob, &hidden, &events);
    match &got[0].body {
        EventBody::Applied { batch, changes, .. } => {
            let [Modification::AddSubtree { parent, subtree }] = batch.as_slice() else {
                panic!("{batch:?}");
            };
            assert_eq!(parent, "Room");
            for name in ["Table", "TableTop", "DeskLamp", "Bulb"] {
                assert!(subtree.find(name).is_some(), "{name}");
            }
            assert_eq!(changes.added, ["Table", "TableTop", "DeskLamp", "Bulb"]);
        }
        other => panic!("{other:?}"),
    }
    assert!(c.s.hidden(&bob).is_empty());
}
