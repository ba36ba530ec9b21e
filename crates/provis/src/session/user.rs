//! Users and their avatars (the paper's §2.1: a clone created when a user connects, with a
//! user name and access rights), and the rights table.

use serde::{Deserialize, Serialize};
use viper::Pose;

use super::Millis;

/// A user of the session. Given out by [`super::Session::join`]; never reused.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(transparent)]
pub struct UserId(pub u64);

impl std::fmt::Display for UserId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "user#{}", self.0)
    }
}

/// A user's role; it decides their [`Right`]s (see [`Role::can`] and the table in
/// [`super`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Role {
    /// Watches, walks through and talks; changes nothing (a client at a presentation).
    Viewer,
    /// Also moves furniture and luminaires and switches lights (a user of the building).
    Participant,
    /// Also changes the building itself: structure, materials, light parameters, assembly.
    Designer,
    /// Also moderates: removes users and changes roles.
    Admin,
}

/// One thing a role may do.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Right {
    /// Write in the chat.
    Chat,
    /// Move one's own camera (presence).
    Navigate,
    /// Move (and lease) furniture and luminaires.
    MoveFurniture,
    /// Switch lights on and off and dim them (`on`, `intensity`).
    SwitchLights,
    /// Move (and lease) structure: walls, floors, ceilings, doors, windows.
    EditStructure,
    /// Change materials.
    EditMaterials,
    /// Change any light parameter (colour, location, direction, beam).
    EditLights,
    /// Add components from the library, remove objects, send modification trees.
    Assemble,
    /// Set the project's Expert rules (`PUT /api/rules`).
    SetRules,
    /// Remove users from the session and change their roles.
    Moderate,
}

impl Role {
    /// Every role, least to most privileged.
    pub const ALL: [Role; 4] = [Role::Viewer, Role::Participant, Role::Designer, Role::Admin];

    /// The role's name (`viewer`, `participant`, `designer`, `admin`), as on the wire.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Viewer => "viewer",
            Role::Participant => "participant",
            Role::Designer => "designer",
            Role::Admin => "admin",
        }
    }

    /// A role from its name.
    pub fn parse(name: &str) -> Option<Role> {
        Role::ALL.into_iter().find(|r| r.as_str() == name)
    }

    /// The rights table (documented in [`super`]). Each role has every right of the roles
    /// below it.
    pub fn can(self, right: Right) -> bool {
        let least = match right {
            Right::Chat | Right::Navigate => Role::Viewer,
            Right::MoveFurniture | Right::SwitchLights => Role::Participant,
            Right::EditStructure
            | Right::EditMaterials
            | Right::EditLights
            | Right::Assemble
            | Right::SetRules => Role::Designer,
            Right::Moderate => Role::Admin,
        };
        self >= least
    }
}

/// A user's avatar: who they are, what they may do, how others see them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Avatar {
    /// The user.
    pub id: UserId,
    /// Display name, unique among present users.
    pub name: String,
    /// Role (access rights).
    pub role: Role,
    /// Colour others see them in, `#rrggbb`.
    pub colour: String,
    /// Where they are and look.
    pub camera: Pose,
    /// When they joined.
    pub joined_at: Millis,
    /// Their account, on a server with accounts (one account may be present twice, as
    /// `Ana` and `Ana (2)`: their undo history and their changes are the account's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub account: Option<String>,
}

impl Avatar {
    /// Whose changes these are: the account, else the display name.
    pub fn author(&self) -> &str {
        self.account.as_deref().unwrap_or(&self.name)
    }
}

/// Colours of avatars, distinct at a glance; the first one no present user has is given.
pub(crate) const PALETTE: [&str; 12] = [
    "#e6194b", "#3cb44b", "#4363d8", "#f58231", "#911eb4", "#42d4f4", "#f032e6", "#bfef45",
    "#469990", "#9a6324", "#800000", "#000075",
];
