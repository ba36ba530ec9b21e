//! The CHANGES file of `provis replay`: a JSON list of steps, each a list of session
//! [`Order`]s (the JSON of the wire protocol, `docs/protocol.md`) or a generator of
//! relative moves; and its application to a scene through the session's own machinery
//! ([`Session::submit`] with one admin user), so a replay file is what clients send.
//!
//! ```json
//! [
//!   [ { "type": "move", "object": "Chair1", "transform": { … } } ],
//!   [ { "type": "set-light", "object": "DeskLamp", "patch": { "on": false } } ],
//!   { "object": "Chair2", "steps": 30, "translate": [0.02, 0, 0], "rotate_deg": [0, 3, 0] }
//! ]
//! ```
//!
//! A generator `{ "object": NAME | "objects": [NAMES], "steps": N, "translate": [dx, dy, dz],
//! "rotate_deg": [ax, ay, az], "pivot": [x, y, z] }` stands for N steps; each step moves
//! every named object relative to its transform *at that step* (see [`RelativeMove`]).

use std::path::{Path, PathBuf};

use glam::{Quat, Vec3};
use provis::session::{Millis, Order, Role, Session, SessionConfig, UserId};
use scene::{Scene, Transform};
use serde::Deserialize;
use serde_json::value::RawValue;

/// Why a CHANGES file cannot be replayed. Positions are 1-based; every variant names the
/// file, and the step where one is concerned.
#[derive(Debug, thiserror::Error)]
pub enum ChangesError {
    /// The file cannot be read.
    #[error("{}: cannot read", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Invalid JSON, or a value of the wrong shape (an unknown order type, a missing
    /// field, …).
    #[error("{}:{line}:{column}: {message}", path.display())]
    Syntax {
        /// The file.
        path: PathBuf,
        /// Line.
        line: usize,
        /// Column.
        column: usize,
        /// What serde_json or the format check said.
        message: String,
    },
    /// An order that does not change the scene (chat, camera, leases, users), or one
    /// replay cannot run.
    #[error("{}:{line}:{column}: step {step}: `{verb}` {why}", path.display())]
    NotSceneOrder {
        /// The file.
        path: PathBuf,
        /// Line of the step's entry.
        line: usize,
        /// Column of the step's entry.
        column: usize,
        /// 1-based step number.
        step: usize,
        /// The order's type.
        verb: &'static str,
        /// Why it is refused.
        why: &'static str,
    },
    /// The session refused a step's order (unknown object, invalid transform, …).
    #[error("{}:{line}:{column}: step {step}: {what}", path.display())]
    Refused {
        /// The file.
        path: PathBuf,
        /// Line of the step's entry.
        line: usize,
        /// Column of the step's entry.
        column: usize,
        /// 1-based step number.
        step: usize,
        /// What was refused and why.
        what: String,
    },
}

/// One step: what is applied between two solutions.
#[derive(Clone, Debug)]
pub struct Step {
    /// Where its entry starts in the file (line, column), for messages.
    pub at: (usize, usize),
    /// What it does.
    pub action: Action,
}

/// What a step does.
#[derive(Clone, Debug)]
pub enum Action {
    /// Orders, submitted in turn.
    Orders(Vec<Order>),
    /// One step of a generator.
    Move(RelativeMove),
}

/// A move relative to the objects' current transforms: every object is rotated by
/// `rotation` about `pivot` (a point of its parent's frame; default: the object's own
/// centre, where its `center` field maps to), then translated by `translate` (parent
/// frame). With `T` the transform, `c` its centre, `t` its translation and `p` the
/// pivot, the new transform keeps scale and centre and has rotation `R_Δ·R` and
/// translation `p + R_Δ(t + c − p) − c + Δ`: exactly `T(Δ)·T(p)·R_Δ·T(−p)` applied
/// after the old transform (VRML97's `P' = T·C·R·SR·S·SR⁻¹·C⁻¹·P`, ISO/IEC 14772-1 §6.52).
#[derive(Clone, Debug)]
pub struct RelativeMove {
    /// The objects moved (together).
    pub objects: Vec<String>,
    /// Δ, metres, parent frame.
    pub translate: Vec3,
    /// R_Δ = Rz·Ry·Rx of `rotate_deg` (X first, parent-frame axes).
    pub rotation: Quat,
    /// The centre of rotation in the parent frame, if given.
    pub pivot: Option<Vec3>,
}

impl RelativeMove {
    /// The new local transform of an object whose transform is `old`.
    pub fn apply(&self, old: &Transform) -> Transform {
        let pivot = self.pivot.unwrap_or(old.translation + old.center);
        let moved = pivot + self.rotation * (old.translation + old.center - pivot);
        Transform {
            translation: moved - old.center + self.translate,
            rotation: (self.rotation * old.rotation).normalize(),
            ..*old
        }
    }
}

/// The generator form of an entry.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Generator {
    object: Option<String>,
    #[serde(default)]
    objects: Vec<String>,
    steps: usize,
    #[serde(default)]
    translate: [f32; 3],
    #[serde(default)]
    rotate_deg: [f32; 3],
    pivot: Option<[f32; 3]>,
}

/// Most steps a file may expand to (a typo like `"steps": 1e9` is an error, not a hang).
pub const MAX_STEPS: usize = 100_000;

/// Reads and checks a CHANGES file (format only; objects are checked by [`Replay`]).
pub fn read(path: &Path) -> Result<Vec<Step>, ChangesError> {
    let text = std::fs::read_to_string(path).map_err(|source| ChangesError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    parse(path, &text)
}

/// serde_json's message without its trailing " at line L column C" (the position is
/// given in front, made absolute).
fn message(e: &serde_json::Error) -> String {
    let text = e.to_string();
    let suffix = format!(" at line {} column {}", e.line(), e.column());
    text.strip_suffix(&suffix).unwrap_or(&text).to_string()
}

/// 1-based (line, column) of byte `offset` in `text`.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text.as_bytes()[..offset.min(text.len())];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let start = before
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |i| i + 1);
    (line, offset.min(text.len()) - start + 1)
}

/// Parses CHANGES text (`path` is for messages).
pub fn parse(path: &Path, text: &str) -> Result<Vec<Step>, ChangesError> {
    let syntax = |(line, column): (usize, usize), message: String| ChangesError::Syntax {
        path: path.to_path_buf(),
        line,
        column,
        message,
    };
    let entries: Vec<&RawValue> = serde_json::from_str(text).map_err(|e| {
        let message = if e.is_data() {
            format!("expected a JSON list of steps: {}", message(&e))
        } else {
            message(&e)
        };
        syntax((e.line(), e.column().max(1)), message)
    })?;
    let mut steps = Vec::new();
    for (index, raw) in entries.iter().enumerate() {
        let src = raw.get();
        // The raw value borrows from `text`: its offset gives its position in the file.
        let offset = (src.as_ptr() as usize).saturating_sub(text.as_ptr() as usize);
        let at = line_column(text, offset);
        // A position inside the entry, made absolute.
        let inner = |e: &serde_json::Error| {
            let (l, c) = (e.line().max(1), e.column().max(1));
            if l == 1 {
                (at.0, at.1 + c - 1)
            } else {
                (at.0 + l - 1, c)
            }
        };
        let entry = index + 1;
        if src.starts_with('[') {
            let orders: Vec<Order> = serde_json::from_str(src).map_err(|e| {
                syntax(
                    inner(&e),
                    format!("entry {entry} (a step): {}", message(&e)),
                )
            })?;
            if orders.is_empty() {
                return Err(syntax(at, format!("entry {entry}: a step needs an order")));
            }
            for o in &orders {
                if let Some(why) = refused(o) {
                    return Err(ChangesError::NotSceneOrder {
                        path: path.to_path_buf(),
                        line: at.0,
                        column: at.1,
                        step: steps.len() + 1,
                        verb: o.verb(),
                        why,
                    });
                }
            }
            steps.push(Step {
                at,
                action: Action::Orders(orders),
            });
        } else if src.starts_with('{') {
            let g: Generator = serde_json::from_str(src).map_err(|e| {
                syntax(
                    inner(&e),
                    format!("entry {entry} (a generator): {}", message(&e)),
                )
            })?;
            let mut objects = g.objects;
            objects.extend(g.object);
            if objects.is_empty() {
                return Err(syntax(
                    at,
                    format!("entry {entry}: a generator needs `object` or `objects`"),
                ));
            }
            if g.steps == 0 || steps.len() + g.steps > MAX_STEPS {
                return Err(syntax(
                    at,
                    format!(
                        "entry {entry}: `steps` must be 1 or more, and the file at most {MAX_STEPS} steps"
                    ),
                ));
            }
            let finite = g
                .translate
                .iter()
                .chain(&g.rotate_deg)
                .all(|v| v.is_finite())
                && g.pivot.is_none_or(|p| p.iter().all(|v| v.is_finite()));
            if !finite {
                return Err(syntax(
                    at,
                    format!("entry {entry}: `translate`, `rotate_deg` and `pivot` must be finite"),
                ));
            }
            let [ax, ay, az] = g.rotate_deg.map(f32::to_radians);
            let m = RelativeMove {
                objects,
                translate: Vec3::from(g.translate),
                rotation: Quat::from_rotation_z(az)
                    * Quat::from_rotation_y(ay)
                    * Quat::from_rotation_x(ax),
                pivot: g.pivot.map(Vec3::from),
            };
            for k in 0..g.steps {
                // The pivot is a point of the moving objects: it travels with them.
                let pivot = m.pivot.map(|p| p + k as f32 * m.translate);
                steps.push(Step {
                    at,
                    action: Action::Move(RelativeMove { pivot, ..m.clone() }),
                });
            }
        } else {
            return Err(syntax(
                at,
                format!("entry {entry}: expected a step (a list of orders) or a generator object"),
            ));
        }
    }
    if steps.is_empty() {
        return Err(syntax((1, 1), "the file holds no step".to_string()));
    }
    Ok(steps)
}

/// Why an order cannot be part of a replay, if it cannot.
fn refused(order: &Order) -> Option<&'static str> {
    match order {
        Order::Move { .. }
        | Order::SetMaterial { .. }
        | Order::SetLight { .. }
        | Order::Remove { .. }
        | Order::Edit { .. }
        | Order::Detach { .. }
        | Order::SetJoint { .. }
        | Order::SetComponent { .. }
        | Order::Duplicate { .. }
        | Order::Group { .. }
        | Order::Ungroup { .. } => None,
        // (Anchors come from the library, which replay does not load: an attach at an
        // anchor is refused when applied; one without keeps the world pose.)
        Order::Attach { .. } => None,
        Order::AddComponent { .. } => Some(
            "needs the session's component library, which replay does not load (add objects with an `edit` order, a modification tree)",
        ),
        Order::Chat { .. }
        | Order::Camera { .. }
        | Order::Acquire { .. }
        | Order::Release { .. }
        | Order::Kick { .. }
        | Order::SetRole { .. }
        | Order::Protect { .. } => Some("does not change the scene: only scene changes (move, set-material, set-light, remove, edit, attach, detach, set-joint, set-component, duplicate, group, ungroup) can be replayed"),
        Order::Undo | Order::Redo | Order::Restore { .. } => Some(
            "depends on a session's history: write the changes themselves (move, set-material, set-light, remove, edit)",
        ),
    }
}

/// A scene being changed step by step through a [`Session`] with one admin user.
pub struct Replay {
    session: Session,
    user: UserId,
    path: PathBuf,
}

impl Replay {
    /// A replay of the CHANGES file `path` on `scene`.
    pub fn new(scene: Scene, path: &Path) -> Replay {
        let mut session = Session::new(scene, SessionConfig::default());
        // A fresh session always takes its first user.
        let user = session
            .join("replay", Role::Admin, Millis(0))
            .map_or(UserId(1), |(id, _)| id);
        Replay {
            session,
            user,
            path: path.to_path_buf(),
        }
    }

    /// The scene as it is now.
    pub fn scene(&self) -> &Scene {
        self.session.scene()
    }

    /// Applies step `number` (1-based); returns the names of the objects it changed.
    /// A refused order is an error naming the step; the orders before it in the step
    /// stay applied.
    pub fn apply(&mut self, number: usize, step: &Step) -> Result<Vec<String>, ChangesError> {
        let refuse = |what: String| ChangesError::Refused {
            path: self.path.clone(),
            line: step.at.0,
            column: step.at.1,
            step: number,
            what,
        };
        let orders = match &step.action {
            Action::Orders(orders) => orders.clone(),
            Action::Move(m) => {
                let mut orders = Vec::with_capacity(m.objects.len());
                for name in &m.objects {
                    let scene = self.session.scene();
                    let Some(o) = scene.find(name).and_then(|id| scene.get(id)) else {
                        return Err(refuse(format!("generator: no object named '{name}'")));
                    };
                    orders.push(Order::Move {
                        object: name.clone(),
                        transform: m.apply(&o.transform),
                    });
                }
                orders
            }
        };
        let mut changed = Vec::new();
        for (k, order) in orders.into_iter().enumerate() {
            let verb = order.verb();
            let accepted = self
                .session
                .submit(self.user, order, Millis(number as u64))
                .map_err(|r| refuse(format!("order {} (`{verb}`): {r}", k + 1)))?;
            for e in accepted.events {
                if let provis::session::EventBody::Applied { changes, .. } = e.body {
                    changed.extend(changes.changed);
                    changed.extend(changes.added);
                    changed.extend(changes.removed);
                }
            }
        }
        changed.sort();
        changed.dedup();
        Ok(changed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> String {
        parse(Path::new("c.json"), text).unwrap_err().to_string()
    }

    #[test]
    fn syntax_errors_have_file_line_column() {
        assert!(err("[\n  [ {\"type\": \"move\",, } ]\n]").starts_with("c.json:2:"));
        let e = err("[\n  [ { \"type\": \"teleport\", \"object\": \"A\" } ]\n]");
        assert!(e.starts_with("c.json:2:"), "{e}");
        assert!(e.contains("teleport"), "{e}");
        assert!(!e.contains("at line"), "one position, in front: {e}");
        let e = err("[\n  { \"object\": \"A\", \"steps\": 3, \"spin\": 1 }\n]");
        assert!(e.starts_with("c.json:2:") && e.contains("spin"), "{e}");
        assert!(err("{}").contains("list of steps"));
        assert!(err("[]").contains("no step"));
        assert!(err("[3]").contains("entry 1"));
    }

    #[test]
    fn chat_is_refused_with_its_step() {
        let e = err(
            "[ {\"object\": \"A\", \"steps\": 2},\n  [ {\"type\": \"chat\", \"text\": \"hi\"} ] ]",
        );
        assert!(e.starts_with("c.json:2:3: step 3: `chat`"), "{e}");
    }

    #[test]
    fn generator_expands_and_composes_about_the_pivot() {
        let steps = parse(
            Path::new("c.json"),
            r#"[{"object": "A", "steps": 4, "translate": [0.5, 0, 0], "rotate_deg": [0, 90, 0], "pivot": [1, 0, 0]}]"#,
        )
        .unwrap();
        assert_eq!(steps.len(), 4);
        let Action::Move(m) = &steps[0].action else {
            panic!("a generator gives moves")
        };
        // The pivot travels with the translation: step 3's is 2 Δ further.
        let Action::Move(m3) = &steps[2].action else {
            panic!("a generator gives moves")
        };
        assert_eq!(m3.pivot, Some(Vec3::new(2.0, 0.0, 0.0)));
        let old = Transform {
            translation: Vec3::new(2.0, 0.0, 0.0),
            center: Vec3::new(0.0, 1.0, 0.0),
            ..Transform::IDENTITY
        };
        let new = m.apply(&old);
        // The same map as T(Δ)·T(p)·R·T(−p)·M_old, on a few points.
        let d = Vec3::new(0.5, 0.0, 0.0);
        let p = Vec3::new(1.0, 0.0, 0.0);
        let expect = glam::Mat4::from_translation(d + p)
            * glam::Mat4::from_quat(m.rotation)
            * glam::Mat4::from_translation(-p)
            * old.matrix();
        for q in [Vec3::ZERO, Vec3::X, Vec3::new(0.3, -2.0, 1.5)] {
            let (a, b) = (new.matrix().transform_point3(q), expect.transform_point3(q));
            assert!((a - b).length() < 1e-5, "{a} vs {b}");
        }
        // Rotating in place (no pivot) keeps the centre where it was.
        let m = RelativeMove {
            pivot: None,
            translate: Vec3::ZERO,
            ..m.clone()
        };
        let c = old.translation + old.center;
        let moved = m.apply(&old).matrix().transform_point3(old.center);
        assert!((moved - c).length() < 1e-5, "{moved} vs {c}");
    }
}
