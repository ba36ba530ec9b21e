//! Orders users send to the session, and why one is refused.

use scene::{JointKind, LightPatch, MaterialPatch, Transform};
use serde::{Deserialize, Serialize};
use viper::Pose;

use super::user::{Role, UserId};

/// An order from a user's avatar (or their Constructeur) to the session.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Order {
    /// Sets an object's local transform (a drag step, or a one-off placement).
    Move {
        /// The object's name.
        object: String,
        /// Its new `parent_from_local` transform.
        transform: Transform,
    },
    /// Links `object` (the child, a group) to `to` (the parent): re-parents it under `to`
    /// at the pose that makes the child's anchor frame coincide with the parent's anchor
    /// frame, with a joint of a kind the parent's anchor accepts (`docs/protocol.md`).
    /// Without `anchor`, the object keeps its world pose and the joint is fixed.
    Attach {
        /// The child.
        object: String,
        /// The parent.
        to: String,
        /// The parent's anchor (its component's manifest's).
        #[serde(default)]
        anchor: Option<String>,
        /// The child's anchor (default: its `base`, when it has one; else its origin).
        #[serde(default)]
        child_anchor: Option<String>,
        /// The joint's kind (default: the first link the parent's anchor accepts).
        #[serde(default)]
        kind: Option<JointKind>,
        /// The joint's starting value (default: 0, or the limit nearest to it).
        #[serde(default)]
        value: Option<f32>,
    },
    /// Undoes a link: the object goes under the nearest ancestor that is not (inside) a
    /// component instance, keeping its world pose; its joint is removed.
    Detach {
        /// The child.
        object: String,
    },
    /// Drives a hinge (degrees) or a slider (metres) to `value`, within its limits (beyond
    /// them: `invalid`, nothing clamped).
    SetJoint {
        /// The moving part.
        object: String,
        /// The new value.
        value: f32,
    },
    /// Changes the declared figures of a component instance (or of any group: they make it
    /// one): the keys given replace its `provis:` values, the others stay. At least one;
    /// each finite and non-negative. What the Expert's power, load and lighting rules read.
    SetComponent {
        /// The object (a group).
        object: String,
        /// Mass, kg.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        mass_kg: Option<f32>,
        /// Electrical power, W.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        power_w: Option<f32>,
        /// Rated luminous flux, lm.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        flux_lm: Option<f32>,
    },
    /// Copies an object with its subtree as a new sibling (fresh names: `Chair_2`, …;
    /// the top one `name` when given), at `transform` (default: the original's), with the
    /// original's protection profile.
    Duplicate {
        /// The object copied.
        object: String,
        /// The copy's name (default: the original's made unique).
        #[serde(default)]
        name: Option<String>,
        /// The copy's transform in the parent's frame (default: the original's).
        #[serde(default)]
        transform: Option<Transform>,
    },
    /// Gathers sibling objects under a new group `name` (their world poses kept).
    Group {
        /// The objects, all children of one parent.
        objects: Vec<String>,
        /// The new group's name.
        name: String,
    },
    /// Dissolves a plain group: its children go under its parent, their world poses
    /// kept, and it is removed.
    Ungroup {
        /// The group.
        object: String,
    },
    /// Changes a material, by material name or by shape-object name.
    SetMaterial {
        /// Material or shape-object name.
        target: String,
        /// What to change.
        patch: MaterialPatch,
    },
    /// Changes a light.
    SetLight {
        /// The light object's name.
        object: String,
        /// What to change.
        patch: LightPatch,
    },
    /// Instantiates a library component as a new group under `parent`.
    AddComponent {
        /// The component's name in the session's library.
        component: String,
        /// Where it goes.
        parent: String,
        /// The new group's name (default: the component's, made unique).
        name: Option<String>,
        /// Its placement under `parent`.
        transform: Transform,
    },
    /// Removes an object and its subtree.
    Remove {
        /// The object's name.
        object: String,
    },
    /// A modification tree (VRML97 text, §3.1.2; see `scene::modification_tree`).
    Edit {
        /// The tree.
        tree: String,
    },
    /// A chat line to everyone.
    Chat {
        /// What to say.
        text: String,
    },
    /// The user's camera moved.
    Camera {
        /// The new pose.
        pose: Pose,
    },
    /// Takes (or renews) the lease on an object, to drag it.
    Acquire {
        /// The object's name.
        object: String,
    },
    /// Gives a lease back.
    Release {
        /// The object's name.
        object: String,
    },
    /// Removes a user from the session (admins).
    Kick {
        /// Who.
        user: UserId,
    },
    /// Changes a user's role (admins).
    SetRole {
        /// Who.
        user: UserId,
        /// The new role.
        role: Role,
    },
    /// Sets (or clears, with `null`) an object's protection profile (admins; R12).
    Protect {
        /// The object.
        object: String,
        /// Who may move, modify and remove it and what it holds.
        profile: Option<super::protection::Protection>,
    },
    /// Undoes the user's last scene change that still applies (its inverse, as a new
    /// change); changes that no longer apply (their object was removed since) are skipped.
    Undo,
    /// Redoes the user's last undone change (until they make a new one).
    Redo,
    /// Brings the scene back to what it was at a past session revision, as one new change
    /// (designers; needs a server with a store).
    Restore {
        /// The session revision (`/api/history` lists them).
        revision: u64,
    },
}

impl Order {
    /// Whether an accepted order of this kind is kept by the store (scene changes and
    /// chat lines; cameras, leases and moderation are not).
    pub fn is_durable(&self) -> bool {
        !matches!(
            self,
            Order::Camera { .. }
                | Order::Acquire { .. }
                | Order::Release { .. }
                | Order::Kick { .. }
                | Order::SetRole { .. }
        )
    }

    /// A short stable name of the order's type (`move`, `chat`, …).
    pub fn verb(&self) -> &'static str {
        match self {
            Order::Move { .. } => "move",
            Order::Attach { .. } => "attach",
            Order::Detach { .. } => "detach",
            Order::SetJoint { .. } => "set-joint",
            Order::SetComponent { .. } => "set-component",
            Order::Duplicate { .. } => "duplicate",
            Order::Group { .. } => "group",
            Order::Ungroup { .. } => "ungroup",
            Order::SetMaterial { .. } => "set-material",
            Order::SetLight { .. } => "set-light",
            Order::AddComponent { .. } => "add-component",
            Order::Remove { .. } => "remove",
            Order::Edit { .. } => "edit",
            Order::Chat { .. } => "chat",
            Order::Camera { .. } => "camera",
            Order::Acquire { .. } => "acquire",
            Order::Release { .. } => "release",
            Order::Kick { .. } => "kick",
            Order::SetRole { .. } => "set-role",
            Order::Protect { .. } => "protect",
            Order::Undo => "undo",
            Order::Redo => "redo",
            Order::Restore { .. } => "restore",
        }
    }
}

/// Every error code a client can see: why the session refused an order or a join, and why
/// the protocol refused a message (docs/protocol.md's table). Stable, kebab-case on the wire.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ErrorCode {
    /// Not JSON, or not a message of the protocol (unknown type, missing or unknown field,
    /// wrong type).
    Malformed,
    /// A message larger than the protocol allows, or a text or tree larger than the
    /// session allows.
    TooLarge,
    /// The `hello` asks for a protocol version the server does not speak.
    UnsupportedVersion,
    /// An order, a lighting query (illuminance, surfaces) or `bye` before `hello`.
    NotJoined,
    /// A second `hello` on one connection.
    AlreadyJoined,
    /// The client sends faster than the server allows (or has too many lighting queries
    /// waiting).
    RateLimited,
    /// The user's role does not give the right.
    Forbidden,
    /// The user is not in the session.
    UnknownUser,
    /// No object (or material) of that name.
    UnknownObject,
    /// No library component of that name.
    UnknownComponent,
    /// Another user holds a lease on the object, an ancestor or a descendant.
    Leased,
    /// The user does not hold the lease they release.
    NotHolder,
    /// The user holds as many leases as allowed.
    TooManyLeases,
    /// The order is malformed or the scene refused it (nothing changed); or a lighting
    /// query the scene cannot answer (a point off it, a task area whose grid cannot be
    /// laid).
    Invalid,
    /// The session has as many users as allowed.
    SessionFull,
    /// The server could not store the order (its disk failed); nothing changed. Or no
    /// lighting answers a lighting query (none yet, the scene cannot be lit, too late).
    Unavailable,
    /// No valid credential: the server lets in only its users.
    Unauthorized,
}

impl ErrorCode {
    /// Every code, in docs/protocol.md's order.
    pub const ALL: [ErrorCode; 17] = [
        ErrorCode::Malformed,
        ErrorCode::TooLarge,
        ErrorCode::UnsupportedVersion,
        ErrorCode::NotJoined,
        ErrorCode::AlreadyJoined,
        ErrorCode::RateLimited,
        ErrorCode::Forbidden,
        ErrorCode::UnknownUser,
        ErrorCode::UnknownObject,
        ErrorCode::UnknownComponent,
        ErrorCode::Leased,
        ErrorCode::NotHolder,
        ErrorCode::TooManyLeases,
        ErrorCode::Invalid,
        ErrorCode::SessionFull,
        ErrorCode::Unavailable,
        ErrorCode::Unauthorized,
    ];

    /// The wire name (`forbidden`, `leased`, …).
    pub fn as_str(self) -> &'static str {
        match self {
            ErrorCode::Malformed => "malformed",
            ErrorCode::TooLarge => "too-large",
            ErrorCode::UnsupportedVersion => "unsupported-version",
            ErrorCode::NotJoined => "not-joined",
            ErrorCode::AlreadyJoined => "already-joined",
            ErrorCode::RateLimited => "rate-limited",
            ErrorCode::Forbidden => "forbidden",
            ErrorCode::UnknownUser => "unknown-user",
            ErrorCode::UnknownObject => "unknown-object",
            ErrorCode::UnknownComponent => "unknown-component",
            ErrorCode::Leased => "leased",
            ErrorCode::NotHolder => "not-holder",
            ErrorCode::TooManyLeases => "too-many-leases",
            ErrorCode::Invalid => "invalid",
            ErrorCode::SessionFull => "session-full",
            ErrorCode::Unavailable => "unavailable",
            ErrorCode::Unauthorized => "unauthorized",
        }
    }
}

/// A refused order: a code for programs and one sentence for people. The session is
/// exactly as before.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, thiserror::Error)]
#[error("{}: {reason}", code.as_str())]
pub struct Reject {
    /// Why, for programs.
    pub code: ErrorCode,
    /// Why, for people.
    pub reason: String,
}

impl Reject {
    /// A rejection.
    pub fn new(code: ErrorCode, reason: impl Into<String>) -> Reject {
        Reject {
            code,
            reason: reason.into(),
        }
    }
}
