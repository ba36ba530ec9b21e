//! Protection profiles (the paper's R12): per object, and inherited down the tree, who may
//! move it, modify it (materials, lights, what is added under it) and remove it, by role
//! and by named user. A profile only narrows the rights table: an action needs the role's
//! right *and* the profile's leave; admins, who moderate, pass every profile.
//!
//! For each action the nearest profile on the object or an ancestor that sets it decides:
//! a profile on the piano saying `move: {users: ["Ana"]}` leaves the room's profile in
//! force for `remove`.
//!
//! `see` hides an object and everything under it from the users its rule leaves out: the
//! server shows them the scene without it (snapshot, events, `/api/scene`, textures,
//! history, past revisions) and refuses their orders on it as if it did not exist. A rule
//! nearer the object cannot show what a farther one hides (it would be under a hidden
//! object): an object is hidden when the `see` rule of it or of any ancestor leaves the
//! user out ([`hidden_objects`]). The lighting still computes with everything.

use std::collections::{BTreeMap, BTreeSet};

use scene::{ObjectId, Scene};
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
        self.admits(avatar.role, Some(avatar.author()))
    }

    /// Whether a user of `role` named `name` (none: a role-less view, which no `users`
    /// entry names) passes the rule.
    pub fn admits(&self, role: Role, name: Option<&str>) -> bool {
        role == Role::Admin
            || self.role.is_some_and(|r| role >= r)
            || name.is_some_and(|n| self.users.iter().any(|u| u == n))
    }
}

/// Who looks at the scene, for the `see` rules: a role and, for a user, their name (an
/// avatar's [`Avatar::author`]; none for the role-less view of HTTP requests under an open
/// gate).
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Viewer {
    /// Their role.
    pub role: Role,
    /// Their account (or display) name.
    pub name: Option<String>,
}

impl Viewer {
    /// The viewer an avatar is.
    pub fn of(avatar: &Avatar) -> Viewer {
        Viewer {
            role: avatar.role,
            name: Some(avatar.author().to_string()),
        }
    }

    /// Whether the viewer passes a `see` rule.
    pub fn passes(&self, rule: &Rule) -> bool {
        rule.admits(self.role, self.name.as_deref())
    }
}

/// The names of the objects hidden from one viewer (each hidden object and everything
/// under it).
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash)]
pub struct Hidden {
    names: BTreeSet<String>,
}

impl Hidden {
    /// Nothing hidden.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// Whether the object of this name is hidden.
    pub fn contains(&self, name: &str) -> bool {
        self.names.contains(name)
    }

    /// The hidden names, sorted.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.names.iter().map(String::as_str)
    }

    /// Both sets' names.
    pub fn union(&self, other: &Hidden) -> Hidden {
        Hidden {
            names: self.names.union(&other.names).cloned().collect(),
        }
    }
}

/// Whether any profile has a `see` rule (when none does, everyone sees everything).
pub fn any_see(profiles: &BTreeMap<String, Protection>) -> bool {
    profiles.values().any(|p| p.see.is_some())
}

/// What of `scene` is hidden from `viewer` under `profiles`: every object whose `see` rule
/// leaves the viewer out, and everything under it.
pub fn hidden_objects(
    scene: &Scene,
    profiles: &BTreeMap<String, Protection>,
    viewer: &Viewer,
) -> Hidden {
    let mut names = BTreeSet::new();
    if viewer.role == Role::Admin {
        return Hidden { names };
    }
    for (object, p) in profiles {
        let Some(rule) = &p.see else { continue };
        if viewer.passes(rule) || names.contains(object) {
            continue;
        }
        let Some(id) = scene.find(object) else {
            continue;
        };
        for k in scene.subtree(id) {
            if let Some(o) = scene.get(k) {
                names.insert(o.name.clone());
            }
        }
    }
    Hidden { names }
}

/// Whether object `id` of `scene` is hidden from `viewer`: the `see` rule of it or of an
/// ancestor leaves the viewer out.
pub fn hides(
    scene: &Scene,
    profiles: &BTreeMap<String, Protection>,
    viewer: &Viewer,
    id: ObjectId,
) -> bool {
    if viewer.role == Role::Admin {
        return false;
    }
    let mut at = Some(id);
    while let Some(cur) = at {
        let Some(o) = scene.get(cur) else { break };
        if let Some(rule) = profiles.get(&o.name).and_then(|p| p.see.as_ref()) {
            if !viewer.passes(rule) {
                return true;
            }
        }
        at = o.parent;
    }
    false
}

/// Takes the hidden objects (and what they hold) out of `scene` (a copy to show).
pub fn prune_hidden(scene: &mut Scene, hidden: &Hidden) {
    for name in hidden.names() {
        if let Some(id) = scene.find(name) {
            scene.remove_subtree(id);
        }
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
    /// Seeing it (and everything under it): the users it leaves out are shown the scene
    /// without it, and their orders on it are refused as for an unknown object.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub see: Option<Rule>,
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
