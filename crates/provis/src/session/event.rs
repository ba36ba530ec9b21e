//! What the session broadcasts, and what a late joiner receives.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use viper::Pose;

use super::lease::Lease;
use super::user::{Avatar, Role, UserId};
use super::Millis;
use scene::class::ObjectClass;

/// One change of the session's state, to broadcast to every user. Revisions are strictly
/// increasing, one per event: a [`Snapshot`] at revision `r` plus the events after `r` is
/// the current state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// Session revision this event brings the state to.
    pub revision: u64,
    /// When it happened (session clock).
    pub at: Millis,
    /// What happened.
    pub body: EventBody,
}

/// Why a user left.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LeaveReason {
    /// They left, or their connection closed.
    Disconnected,
    /// An admin removed them.
    Kicked,
}

/// Why a lease ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ReleaseReason {
    /// The holder released it (end of a drag).
    Released,
    /// It was not renewed in time.
    Expired,
    /// The holder left.
    Disconnected,
    /// The object was removed.
    Removed,
    /// The holder's new role no longer lets them move the object.
    Revoked,
}

/// The objects an accepted change touched, by name.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChangeSummary {
    /// Objects whose transform, light or material assignment changed.
    pub changed: Vec<String>,
    /// Objects added (parents first).
    pub added: Vec<String>,
    /// Objects removed (parents first).
    pub removed: Vec<String>,
    /// Materials changed or created.
    pub materials: Vec<String>,
}

/// A chat line.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChatLine {
    /// Who wrote it.
    pub from: UserId,
    /// Their name then.
    pub name: String,
    /// What they wrote.
    pub text: String,
    /// When.
    pub at: Millis,
}

/// What happened.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case")]
pub enum EventBody {
    /// A user joined; their avatar.
    Joined {
        /// The new avatar.
        avatar: Avatar,
    },
    /// A user left.
    Left {
        /// Who.
        user: UserId,
        /// Why.
        reason: LeaveReason,
    },
    /// A scene change was accepted and applied.
    Applied {
        /// Who ordered it.
        by: UserId,
        /// The order's verb (`move`, `edit`, …).
        verb: String,
        /// The scene's revision after it.
        scene_revision: u64,
        /// The modifications applied, in order (clients apply them to their copy).
        batch: Vec<scene::Modification>,
        /// What changed, by name.
        changes: ChangeSummary,
    },
    /// A user's camera moved.
    Camera {
        /// Who.
        user: UserId,
        /// Where to.
        pose: Pose,
    },
    /// A chat line.
    Chat {
        /// The line.
        line: ChatLine,
    },
    /// A user took a lease.
    LeaseAcquired {
        /// The lease.
        lease: Lease,
    },
    /// A lease ended.
    LeaseReleased {
        /// The object.
        object: String,
        /// Who held it.
        holder: UserId,
        /// Why it ended.
        reason: ReleaseReason,
    },
    /// An object's protection profile was set (or cleared: `null`).
    Protected {
        /// The object.
        object: String,
        /// Its profile now.
        profile: Option<super::protection::Protection>,
    },
    /// A user's role changed.
    RoleChanged {
        /// Who.
        user: UserId,
        /// The new role.
        role: Role,
    },
    /// A radiosity texture has a new version (only the logical name travels, §3.1.2).
    Texture {
        /// Logical name.
        name: String,
        /// New version.
        version: u64,
        /// The scene revision the lighting solution behind this version is of (absent
        /// when the texture did not come from the lighting entity).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        scene_revision: Option<u64>,
    },
    /// Something this user may not see happened (a `see` rule hides its object): only the
    /// revision moves. The session never makes one; the server sends it in place of an
    /// event about hidden objects only.
    Hidden,
}

/// An accepted order: its revision and the events to broadcast (in order; the last is the
/// order's own).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Accepted {
    /// The revision of the order's own event.
    pub revision: u64,
    /// Everything to broadcast.
    pub events: Vec<Event>,
}

/// One object of the scene, for the viewer's outline.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectInfo {
    /// Unique name.
    pub name: String,
    /// Parent's name (`None` for the root).
    pub parent: Option<String>,
    /// For access rights.
    pub class: ObjectClass,
    /// The library component it is an instance of (`provis:component=ID`; its page is
    /// `/docs/component/ID/`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub component: Option<String>,
    /// Its declared mass, kg (`provis:mass-kg`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_kg: Option<f32>,
    /// Its declared electrical power, W (`provis:power-w`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub power_w: Option<f32>,
    /// Its declared luminous flux, lm (`provis:flux-lm`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flux_lm: Option<f32>,
    /// Its mechanical link to its parent, when it is a moving part or attached (kind,
    /// axis in the parent's frame, limits, value, anchors): what a viewer drives with
    /// `set-joint`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint: Option<scene::Joint>,
}

/// Everything a late joiner needs: the scene, textures, presence, leases, recent chat.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    /// Session revision: apply events after this one.
    pub revision: u64,
    /// The scene's own revision.
    pub scene_revision: u64,
    /// The current scene as VRML97 text (every object uniquely named).
    pub vrml: String,
    /// The objects, in arena order.
    pub objects: Vec<ObjectInfo>,
    /// Present users.
    pub users: Vec<Avatar>,
    /// Live leases.
    pub leases: Vec<Lease>,
    /// Latest version of every radiosity texture.
    pub textures: BTreeMap<String, u64>,
    /// The last chat lines, oldest first.
    pub chat: Vec<ChatLine>,
    /// Protection profiles, by object name.
    #[serde(default)]
    pub profiles: BTreeMap<String, super::protection::Protection>,
}
