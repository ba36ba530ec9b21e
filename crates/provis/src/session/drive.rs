//! A byte-driven run of the session with its invariants checked after every order: the
//! body of the `session` fuzz target (`fuzz/fuzz_targets/session.rs`, libFuzzer) and of a
//! property test (random bytes, in every test run). Not part of the API.
//!
//! Each 4 bytes are one step: who (one of four users of each role, or one unknown), what
//! (one of every order kind, some with out-of-range values), on which object, with which
//! value; time moves on and leases lapse. After every order:
//!
//! - accepted: its events' revisions follow the session's one by one and `accepted.revision`
//!   is the last of them;
//! - refused: the revision, the scene, the leases, the users and the profiles are unchanged;
//! - always: the scene's arena is consistent, every lease is on a live object and within the
//!   per-user cap, and a viewer's order never changes the scene.

use glam::{Quat, Vec3};
use scene::{LightPatch, MaterialPatch, Scene, Transform};
use viper::Pose;

use super::{Millis, Order, Protection, Role, Rule, Session, SessionConfig, UserId};

/// The room the driver (and the session's unit tests) work on.
pub(crate) const ROOM: &str = r#"#VRML V2.0 utf8
DEF Room Transform { children [
  DEF NorthWall Shape { geometry Box { size 4 2.5 0.1 } }
  DEF Floor Shape { geometry Box { size 4 0.1 4 } }
  DEF Table Transform { children [
    DEF TableTop Shape {
      appearance Appearance { material DEF Oak Material { diffuseColor 0.6 0.4 0.2 } }
      geometry Box { size 1 0.05 1 }
    }
    DEF DeskLamp Transform { translation 0 0.5 0 children [ DEF Bulb PointLight { intensity 0.5 } ] }
  ] }
  DEF Chair Transform { translation 1 0 0 children [ Shape { geometry Box { size 0.4 0.4 0.4 } } ] }
] }
DEF Entrance Viewpoint { position 0 1.6 6 }
"#;

const NAMES: [&str; 11] = [
    "Room",
    "NorthWall",
    "Floor",
    "Table",
    "TableTop",
    "DeskLamp",
    "Bulb",
    "Chair",
    "Oak",
    "Nope",
    "world",
];

const TREES: [&str; 5] = [
    "#VRML V2.0 utf8\nDEF Stool Transform { children [ Shape { geometry Box { } } ] }\n",
    "#VRML V2.0 utf8\nDEF Table Transform { translation 0.5 0 0 children [ DEF Cup Shape { geometry Sphere { radius 0.05 } } ] }\n",
    "#VRML V2.0 utf8\nDEF Chair WorldInfo { info \"provis:remove\" }\n",
    "#VRML V2.0 utf8\nDEF Oak Material { diffuseColor 2 0 0 }\n",
    "#VRML V2.0 utf8\nDEF A Group { children [ DEF B Group { } USE B ] }\nInline { url \"/etc/passwd\" }\n",
];

/// A value from a byte: ordinary numbers, and at the ends the values that broke servers.
fn value(b: u8) -> f32 {
    match b {
        255 => 3e38,
        254 => f32::NAN,
        253 => -1e30,
        252 => 0.0,
        _ => (b as f32 - 128.0) / 32.0,
    }
}

fn order(kind: u8, object: &str, b: u8, users: &[UserId]) -> Order {
    let v = value(b);
    let o = object.to_string();
    match kind % 20 {
        0 | 1 => Order::Move {
            object: o,
            transform: Transform {
                translation: Vec3::new(v, 0.0, (b % 7) as f32 * 0.1),
                rotation: Quat::from_rotation_y(b as f32 * 0.05),
                scale: Vec3::splat(if b % 31 == 0 { v } else { 1.0 }),
                ..Transform::IDENTITY
            },
        },
        2 => Order::SetMaterial {
            target: o,
            patch: MaterialPatch {
                reflectance: Some([v.abs() / 4.0; 3]),
                ..Default::default()
            },
        },
        3 => Order::SetLight {
            object: o,
            patch: LightPatch {
                intensity: Some(v.abs() / 4.0),
                ..Default::default()
            },
        },
        4 => Order::SetLight {
            object: o,
            patch: LightPatch {
                color: Some([v, 0.5, 0.5]),
                ..Default::default()
            },
        },
        5 => Order::Remove { object: o },
        6 => Order::Acquire { object: o },
        7 => Order::Release { object: o },
        8 => Order::Chat {
            text: "é\u{7}".repeat(b as usize % 5) + &"x".repeat(b as usize * 9),
        },
        9 => Order::Camera {
            pose: Pose {
                position: [v, 1.6, 2.0],
                orientation: [0.0, 0.0, 0.0, if b % 2 == 0 { 1.0 } else { 2.0 }],
            },
        },
        10 => Order::Kick {
            user: users[b as usize % users.len()],
        },
        11 => Order::SetRole {
            user: users[b as usize % users.len()],
            role: Role::ALL[b as usize % 4],
        },
        12 => Order::Undo,
        13 => Order::Redo,
        14 => Order::Protect {
            object: o,
            profile: (b % 3 != 0).then(|| Protection {
                move_: (b % 2 == 0).then(|| Rule {
                    role: Some(Role::ALL[b as usize % 4]),
                    users: vec!["Ana".into()],
                }),
                remove: (b % 5 == 0).then(Rule::default),
                see: (b % 7 == 0).then(|| Rule {
                    role: Some(Role::ALL[(b as usize / 7) % 4]),
                    users: vec!["Bob".into()],
                }),
                ..Default::default()
            }),
        },
        15 => Order::Edit {
            tree: TREES[b as usize % TREES.len()].to_string(),
        },
        16 => Order::Restore { revision: b as u64 },
        17 => Order::Attach {
            object: o,
            to: NAMES[b as usize % NAMES.len()].to_string(),
            anchor: (b % 4 == 0).then(|| "top".to_string()),
            child_anchor: None,
            kind: (b % 3 == 0).then_some(scene::JointKind::Fixed),
            value: (b % 5 == 0).then_some(v),
        },
        18 => Order::Detach { object: o },
        _ => Order::SetJoint {
            object: o,
            value: v * 20.0,
        },
    }
}

/// Runs the steps `bytes` describes (module documentation); the first broken invariant
/// is the error.
pub fn run(bytes: &[u8]) -> Result<(), String> {
    let world =
        vrml97::load_str("room.wrl", ROOM, &Default::default()).map_err(|e| e.to_string())?;
    let scene: Scene =
        scene::vrml::from_world(&world, None, &Default::default()).map_err(|e| e.to_string())?;
    let config = SessionConfig::default();
    let max_leases = config.max_leases_per_user;
    let mut s = Session::new(scene, config);
    let mut now = Millis(0);
    let mut users = Vec::new();
    for (name, role) in [
        ("Vic", Role::Viewer),
        ("Ana", Role::Participant),
        ("Dee", Role::Designer),
        ("Ada", Role::Admin),
    ] {
        let (id, _) = s.join(name, role, now).map_err(|r| r.reason)?;
        users.push(id);
    }
    users.push(UserId(999));
    for step in bytes.chunks(4) {
        let [who, kind, what, b] = [0, 1, 2, 3].map(|i| step.get(i).copied().unwrap_or(0));
        now = now.plus(u64::from(who) * 37);
        if who % 16 == 0 {
            s.tick(now);
        }
        let user = users[who as usize % users.len()];
        let o = order(kind, NAMES[what as usize % NAMES.len()], b, &users);
        let was_viewer = s.avatar(user).is_some_and(|a| a.role == Role::Viewer);
        let changes_scene = matches!(
            o,
            Order::Move { .. }
                | Order::SetMaterial { .. }
                | Order::SetLight { .. }
                | Order::Remove { .. }
                | Order::Edit { .. }
                | Order::Undo
                | Order::Redo
        );
        let (scene, revision) = (s.scene().clone(), s.revision());
        let (leases, profiles) = (
            s.leases().cloned().collect::<Vec<_>>(),
            s.profiles().clone(),
        );
        let present: Vec<UserId> = s.users().map(|a| a.id).collect();
        let what = format!("{o:?} by {user}");
        match s.submit(user, o, now) {
            Ok(accepted) => {
                for (k, e) in accepted.events.iter().enumerate() {
                    if e.revision != revision + 1 + k as u64 {
                        return Err(format!("{what}: event {k} has revision {}", e.revision));
                    }
                }
                if accepted.revision != s.revision() {
                    return Err(format!(
                        "{what}: accepted at {} but the session is at {}",
                        accepted.revision,
                        s.revision()
                    ));
                }
                if was_viewer && changes_scene && *s.scene() != scene {
                    return Err(format!("{what}: a viewer changed the scene"));
                }
            }
            Err(reject) => {
                let same = s.revision() == revision
                    && *s.scene() == scene
                    && s.leases().cloned().collect::<Vec<_>>() == leases
                    && *s.profiles() == profiles
                    && s.users().map(|a| a.id).collect::<Vec<_>>() == present;
                if !same {
                    return Err(format!(
                        "{what}: refused ({}) but the session changed",
                        reject.reason
                    ));
                }
            }
        }
        s.scene()
            .validate()
            .map_err(|e| format!("{what}: the scene is broken: {e}"))?;
        for l in s.leases() {
            if s.scene().find(&l.object).is_none() {
                return Err(format!("{what}: a lease on '{}', which is gone", l.object));
            }
        }
        for u in s.users() {
            let n = s.leases().filter(|l| l.holder == u.id).count();
            if n > max_leases {
                return Err(format!("{what}: {} holds {n} leases", u.name));
            }
        }
    }
    Ok(())
}
