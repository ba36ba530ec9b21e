//! Protection profiles (the paper's R12): per object, and inherited down the tree, who may
//! move it, modify it (materials, lights, what is added under it) and remove it, by role
//! and by named user. A profile only narrows the rights table: an action needs the role's
//! right *and* the profile's leave; admins, who moderate, pass every profile.
//!
//! For each action the nearest profile on the object or an ancestor that sets it decides:
//! a profile on the piano saying `move: {users: ["Ana"]}` leaves the room's profile in
//! force for `remove`.

use serde::{Deserialize, Serialize};

use super::user::{Avatar, Role};

/// Who may do one action.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rule {
    /// Users of at least this role may (none: no role is enough by itself).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub role: Option<Role>,
    /// These users (account or display names) may, whatever their role's rank.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub users: Vec<String>,
}

impl Rule {
    /// Whether `avatar` passes the rule.
    pub fn allows(&self, avatar: &Avatar) -> bool {
        avatar.role == Role::Admin
            || self.role.is_some_and(|r| avatar.role >= r)
            || self.users.iter().any(|u| u == avatar.author())
    }
}

/// An object's protection profile: a rule per action; an action without one inherits the
/// nearest ancestor's.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Protection {
    /// Moving it (and leasing it).
    #[serde(default, rename = "move", skip_serializing_if = "Option::is_none")]
    pub move_: Option<Rule>,
    /// Changing its materials or lights, adding objects under it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub modify: Option<Rule>,
    /// Removing it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub remove: Option<Rule>,
}

/// The actions a profile governs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    /// Move or lease.
    Move,
    /// Materials, lights, additions under it.
    Modify,
    /// Removal.
    Remove,
}

impl Action {
    /// The verb in refusals.
    pub fn verb(self) -> &'static str {
        match self {
            Action::Move => "move",
            Action::Modify => "modify",
            Action::Remove => "remove",
        }
    }

    /// The profile's rule for this action, if it sets one.
    pub fn rule(self, p: &Protection) -> Option<&Rule> {
        match self {
            Action::Move => p.move_.as_ref(),
            Action::Modify => p.modify.as_ref(),
            Action::Remove => p.remove.as_ref(),
        }
    }
}
