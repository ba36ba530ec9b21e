//! The authoritative session (R13): one per scene. It owns the [`scene::Scene`], the users'
//! avatars and the leases; it takes [`Order`]s one at a time, checks each against the
//! user's rights and the leases, applies it (scene changes through the transactional
//! [`scene::Scene::apply`]), and returns the [`Event`]s to broadcast, each with a strictly
//! increasing revision. A refused order gets a [`Reject`] and changes nothing.
//!
//! Pure: no network, no threads, no clock. Every call that depends on time takes `now`
//! ([`Millis`] on the session's clock), so tests inject time.
//!
//! # Rights
//!
//! | right                                   | viewer | participant | designer | admin |
//! |-----------------------------------------|:------:|:-----------:|:--------:|:-----:|
//! | see the scene (less what `see` rules hide), textures, presence, chat | ✓ | ✓ | ✓ | ✓ |
//! | chat, move one's camera                 |   ✓    |      ✓      |    ✓     |   ✓   |
//! | move and lease furniture and luminaires |        |      ✓      |    ✓     |   ✓   |
//! | switch and dim lights (`on`, `intensity`) |      |      ✓      |    ✓     |   ✓   |
//! | move and lease structure                |        |             |    ✓     |   ✓   |
//! | change materials, any light parameter   |        |             |    ✓     |   ✓   |
//! | add components, remove objects, modification trees | |        |    ✓     |   ✓   |
//! | remove users, change roles              |        |             |          |   ✓   |
//!
//! Structure is what names itself so (walls, floors, ceilings, roofs, slabs, columns,
//! beams, stairs, doors, windows, in English or French, on the object or an ancestor) or is
//! declared so ([`Session::set_class`]); luminaires are objects holding a light or an
//! emissive surface; the rest is furniture ([`ObjectClass`]). Participants rearrange a
//! room; designers change the building.
//!
//! # Leases
//!
//! - A user who may move an object may lease it ([`Order::Acquire`]); a lease on an object
//!   also covers its ancestors and descendants (a table and the lamp on it).
//! - While a lease is live, no other user may change the object, an ancestor or a
//!   descendant (move, material, light, removal): they get [`ErrorCode::Leased`] naming
//!   the holder; nor add objects under it. Moving without a lease is allowed when nobody
//!   else holds one. A change of a material by its material name (every shape using it)
//!   is not blocked by leases: it does not move anything.
//! - A lease lapses [`SessionConfig::lease_timeout`] after it was taken or last renewed;
//!   re-acquiring and every accepted change of the object by its holder renew it.
//!   [`Session::tick`] announces lapsed leases; a lapsed lease never blocks anyone, even
//!   before `tick` removes it.
//! - A lease ends when its holder releases it, leaves, is kicked or loses the right, or
//!   when the object is removed; each end is an [`EventBody::LeaseReleased`].
//! - A user holds at most [`SessionConfig::max_leases_per_user`] leases.

#[doc(hidden)]
mod assembly;
pub mod drive;
mod event;
mod joints;
mod lease;
mod order;
mod protection;
mod stimuli;
mod user;

#[cfg(test)]
mod joint_tests;
#[cfg(test)]
mod tests;

use std::collections::{BTreeMap, HashMap, HashSet, VecDeque};
use std::path::Path;

use scene::{Modification, ObjectId, ObjectKind, Scene};
use serde::{Deserialize, Serialize};
use viper::Pose;

pub use event::{
    Accepted, ChangeSummary, ChatLine, Event, EventBody, LeaveReason, ObjectInfo, ReleaseReason,
    Snapshot,
};
pub use lease::Lease;
pub use order::{ErrorCode, Order, Reject};
pub use protection::{
    any_see, hidden_objects, prune_hidden, Action, Hidden, Protection, Rule, Viewer,
};
pub use scene::class::{classify, classify_all, ObjectClass};
pub use user::{Avatar, Right, Role, UserId};

use lease::LeaseTable;

/// Milliseconds on the session's clock (the server's monotonic clock since start; any
/// clock in tests).
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize,
)]
#[serde(transparent)]
pub struct Millis(pub u64);

impl Millis {
    /// `self + ms`, saturating.
    pub fn plus(self, ms: u64) -> Millis {
        Millis(self.0.saturating_add(ms))
    }
}

/// Limits and timeouts of a session.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SessionConfig {
    /// How long a lease lives without renewal, ms.
    pub lease_timeout: u64,
    /// How long one user may hold a lease in a row, renewals included, ms (10 min): then
    /// it lapses, and its holder may not take it again for `lease_timeout`, so that the
    /// others get their turn.
    pub max_lease_hold: u64,
    /// Most users present at once.
    pub max_users: usize,
    /// Most leases one user holds.
    pub max_leases_per_user: usize,
    /// Longest user name, in characters.
    pub max_name_chars: usize,
    /// Longest chat line, in characters.
    pub max_chat_chars: usize,
    /// Largest modification tree, in bytes.
    pub max_tree_bytes: usize,
    /// Most objects a modification tree may make (`USE` inside `USE` multiplies a small
    /// text into millions; a component has hundreds).
    pub max_tree_objects: usize,
    /// Most polygons a modification tree may make.
    pub max_tree_polygons: usize,
    /// Longest a modification tree may take to read, ms (within the budgets above a tree
    /// reads in well under this; the server answers `too-large` when it is over).
    pub max_tree_ms: u64,
    /// Chat lines kept for late joiners.
    pub chat_history: usize,
}

impl Default for SessionConfig {
    fn default() -> Self {
        SessionConfig {
            lease_timeout: 10_000,
            max_lease_hold: 600_000,
            max_users: 64,
            max_leases_per_user: 16,
            max_name_chars: 40,
            max_chat_chars: 2000,
            max_tree_bytes: 256 * 1024,
            max_tree_objects: 20_000,
            max_tree_polygons: 1_000_000,
            max_tree_ms: 2_000,
            chat_history: 50,
        }
    }
}

/// The authoritative session (see the module documentation).
#[derive(Debug)]
pub struct Session {
    scene: Scene,
    config: SessionConfig,
    users: BTreeMap<UserId, Avatar>,
    next_user: u64,
    leases: LeaseTable,
    revision: u64,
    textures: BTreeMap<String, u64>,
    chat: VecDeque<ChatLine>,
    library: BTreeMap<String, Scene>,
    /// The protection profile each new instance of a library component gets.
    component_profiles: BTreeMap<String, Protection>,
    classes: BTreeMap<String, ObjectClass>,
    /// Per user name: their scene changes that undo can invert, newest last.
    undo: HashMap<String, Vec<Done>>,
    /// Per user name: their undone changes, as they were done, that redo can apply
    /// again, newest last.
    redo: HashMap<String, Vec<Done>>,
    /// Leases that lapsed at their longest hold: (object, holder) → until when the holder
    /// may not take it again.
    cooldown: BTreeMap<(String, UserId), Millis>,
    /// Protection profiles by object name ([`Protection`]).
    profiles: BTreeMap<String, Protection>,
    /// The anchors of library components, by component id ([`Session::add_anchors`]).
    anchors: BTreeMap<String, Vec<crate::library::Anchor>>,
}

/// A change undo can invert: the batch applied and its inverse (computed before it).
#[derive(Clone, Debug)]
struct Done {
    forward: Vec<Modification>,
    inverse: Vec<Modification>,
    /// The gesture it belongs to: a drag (moves, or a mechanism's `set-joint`s, of one
    /// object under one lease: its name, verb and the lease's start). The changes of one
    /// gesture are one undo step.
    gesture: Option<(String, String, Millis)>,
}

/// Most changes kept per user for undo (and for redo).
pub const UNDO_DEPTH: usize = 100;

/// How a batch enters the users' undo history.
enum History {
    /// A new change: undoable; the user's redo history is cleared.
    New,
    /// An undo of this change: it becomes redoable.
    Undo(Done),
    /// A redo: undoable again; the rest of the redo history is kept.
    Redo,
}

fn forbidden(avatar: &Avatar, what: &str) -> Reject {
    Reject::new(
        ErrorCode::Forbidden,
        format!(
            "{} is a {} and may not {what}",
            avatar.name,
            match avatar.role {
                Role::Viewer => "viewer",
                Role::Participant => "participant",
                Role::Designer => "designer",
                Role::Admin => "admin",
            }
        ),
    )
}

/// The refusal of an order naming an unknown object (or one hidden from the user).
fn unknown_object(name: &str) -> Reject {
    Reject::new(
        ErrorCode::UnknownObject,
        format!("no object named '{name}'"),
    )
}

fn invalid(reason: impl Into<String>) -> Reject {
    Reject::new(ErrorCode::Invalid, reason)
}

impl Session {
    /// A session on a scene, with nobody in it.
    pub fn new(scene: Scene, config: SessionConfig) -> Session {
        Session {
            scene,
            config,
            users: BTreeMap::new(),
            next_user: 0,
            leases: LeaseTable::default(),
            revision: 0,
            textures: BTreeMap::new(),
            chat: VecDeque::new(),
            library: BTreeMap::new(),
            component_profiles: BTreeMap::new(),
            classes: BTreeMap::new(),
            undo: HashMap::new(),
            redo: HashMap::new(),
            cooldown: BTreeMap::new(),
            profiles: BTreeMap::new(),
            anchors: BTreeMap::new(),
        }
    }

    /// A session continuing a stored project ([`crate::store::Store::load`]): its scene,
    /// the last stored revision (the next event is the one after it) and its kept chat
    /// lines (`(author, text)`, oldest first; their authors were users of an earlier run,
    /// [`UserId`] 0).
    pub fn resume(
        scene: Scene,
        config: SessionConfig,
        revision: u64,
        chat: impl IntoIterator<Item = (String, String)>,
    ) -> Session {
        let mut session = Session::new(Scene::new("root"), config);
        session.revision = revision;
        session.restore(scene, chat, Millis(0));
        session
    }

    /// Goes back to a stored state (the store's, after a failed write): the scene and the
    /// chat lines are replaced; users stay; leases on objects that are gone end.
    pub fn restore(
        &mut self,
        scene: Scene,
        chat: impl IntoIterator<Item = (String, String)>,
        now: Millis,
    ) -> Vec<Event> {
        self.scene = scene;
        self.chat = chat
            .into_iter()
            .map(|(name, text)| ChatLine {
                from: UserId(0),
                name,
                text,
                at: Millis(0),
            })
            .collect();
        while self.chat.len() > self.config.chat_history {
            self.chat.pop_front();
        }
        let gone: Vec<String> = self
            .leases
            .iter()
            .filter(|l| self.scene.find(&l.object).is_none())
            .map(|l| l.object.clone())
            .collect();
        self.end_leases(|l| gone.contains(&l.object), ReleaseReason::Removed, now)
    }

    /// The scene as it is now.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The limits in force.
    pub fn config(&self) -> &SessionConfig {
        &self.config
    }

    /// The revision of the last event.
    pub fn revision(&self) -> u64 {
        self.revision
    }

    /// A present user's avatar.
    pub fn avatar(&self, user: UserId) -> Option<&Avatar> {
        self.users.get(&user)
    }

    /// Present users, by id.
    pub fn users(&self) -> impl Iterator<Item = &Avatar> {
        self.users.values()
    }

    /// Live and lapsed-but-unannounced leases.
    pub fn leases(&self) -> impl Iterator<Item = &Lease> {
        self.leases.iter()
    }

    /// Adds (or replaces) a component in the library (R12): a scene fragment whose root's
    /// children [`Order::AddComponent`] instantiates.
    pub fn add_component(&mut self, name: &str, fragment: Scene) {
        self.library.insert(name.to_string(), fragment);
    }

    /// Sets the protection profile every new instance of component `name` gets (the
    /// library manifest's `[protection]`): [`Order::AddComponent`] sets it on the new group
    /// in the same change, as a `protect` order would.
    pub fn set_component_profile(&mut self, name: &str, profile: Protection) {
        self.component_profiles.insert(name.to_string(), profile);
    }

    /// The ids of the components [`Order::AddComponent`] can instantiate, sorted.
    pub fn component_names(&self) -> impl Iterator<Item = &str> {
        self.library.keys().map(String::as_str)
    }

    /// Declares the class of an object (and, unless they are declared too, of its
    /// descendants), overriding what its name suggests.
    pub fn set_class(&mut self, object: &str, class: ObjectClass) {
        self.classes.insert(object.to_string(), class);
    }

    /// Sets the protection profiles (a stored project's, at start).
    pub fn set_profiles(&mut self, profiles: BTreeMap<String, Protection>) {
        self.profiles = profiles;
    }

    /// The protection profiles in force, by object name.
    pub fn profiles(&self) -> &BTreeMap<String, Protection> {
        &self.profiles
    }

    /// Whether any profile has a `see` rule (when none does, everyone sees everything and
    /// nothing needs filtering).
    pub fn has_see_rules(&self) -> bool {
        protection::any_see(&self.profiles)
    }

    /// What of the scene is hidden from `viewer` (the `see` rules; empty for admins and
    /// when no profile has one).
    pub fn hidden(&self, viewer: &Viewer) -> Hidden {
        protection::hidden_objects(&self.scene, &self.profiles, viewer)
    }

    /// Whether the object named `name` is hidden from `viewer` (false for an unknown name).
    pub fn hides(&self, viewer: &Viewer, name: &str) -> bool {
        self.scene
            .find(name)
            .is_some_and(|id| protection::hides(&self.scene, &self.profiles, viewer, id))
    }

    /// The object named `name`, unless it is hidden from `avatar` (then it is as unknown).
    fn find_as(&self, avatar: &Avatar, name: &str) -> Option<ObjectId> {
        self.scene
            .find(name)
            .filter(|&id| !protection::hides(&self.scene, &self.profiles, &Viewer::of(avatar), id))
    }

    /// [`Session::lookup`] for `avatar`: an object hidden from them is refused exactly as
    /// an unknown one.
    fn lookup_as(&self, avatar: &Avatar, name: &str) -> Result<ObjectId, Reject> {
        self.find_as(avatar, name)
            .ok_or_else(|| unknown_object(name))
    }

    /// Whether `avatar` may do `action` on object `id` under the protection profiles: the
    /// nearest profile on it or an ancestor that sets a rule for the action decides.
    fn check_profile(&self, avatar: &Avatar, id: ObjectId, action: Action) -> Result<(), Reject> {
        let mut at = Some(id);
        while let Some(cur) = at {
            let Some(o) = self.scene.get(cur) else { break };
            if let Some(rule) = self.profiles.get(&o.name).and_then(|p| action.rule(p)) {
                if rule.allows(avatar) {
                    return Ok(());
                }
                let target = self.scene.get(id).map_or("", |t| t.name.as_str());
                let whom = match (&rule.role, rule.users.is_empty()) {
                    (Some(r), true) => format!("{}s and above", r.as_str()),
                    (Some(r), false) => {
                        format!("{}s and above, and {}", r.as_str(), rule.users.join(", "))
                    }
                    (None, false) => rule.users.join(", "),
                    (None, true) => "admins".to_string(),
                };
                let through = if o.name == target {
                    String::new()
                } else {
                    format!(" (by the profile of '{}')", o.name)
                };
                return Err(Reject::new(
                    ErrorCode::Forbidden,
                    format!(
                        "'{target}' is protected: only {whom} may {} it{through}",
                        action.verb()
                    ),
                ));
            }
            // Operating a mechanism moves nothing above it: only the part's own `move` rule
            // governs it (a door set's profile protects the set; protect the leaf to lock
            // the door).
            if action == Action::Move && cur == id && self.is_mechanism(id) {
                break;
            }
            at = o.parent;
        }
        Ok(())
    }

    /// Whether `id` is a moving part: a hinge or slider links it to its parent.
    fn is_mechanism(&self, id: ObjectId) -> bool {
        self.scene
            .get(id)
            .and_then(|o| o.joint.as_ref())
            .is_some_and(|j| matches!(j.kind, scene::JointKind::Hinge | scene::JointKind::Slider))
    }

    /// Sets or clears (`None`) an object's protection profile (admins).
    fn protect(
        &mut self,
        avatar: &Avatar,
        object: String,
        profile: Option<Protection>,
        now: Millis,
    ) -> Result<Vec<Event>, Reject> {
        if !avatar.role.can(Right::Moderate) {
            return Err(forbidden(avatar, "set protection profiles"));
        }
        self.lookup(&object)?;
        match &profile {
            Some(p) => {
                self.profiles.insert(object.clone(), p.clone());
            }
            None => {
                self.profiles.remove(&object);
            }
        }
        // Leases on what their holders may no longer see end.
        let revoked: Vec<String> = self
            .leases
            .iter()
            .filter(|l| {
                self.users
                    .get(&l.holder)
                    .is_some_and(|a| self.hides(&Viewer::of(a), &l.object))
            })
            .map(|l| l.object.clone())
            .collect();
        let mut events = if revoked.is_empty() {
            Vec::new()
        } else {
            self.end_leases(|l| revoked.contains(&l.object), ReleaseReason::Revoked, now)
        };
        events.push(self.event(now, EventBody::Protected { object, profile }));
        Ok(events)
    }

    /// The class of a live object.
    pub fn class_of(&self, object: &str) -> Option<ObjectClass> {
        self.scene
            .find(object)
            .map(|id| classify(&self.scene, &self.classes, id))
    }

    fn event(&mut self, now: Millis, body: EventBody) -> Event {
        self.revision += 1;
        Event {
            revision: self.revision,
            at: now,
            body,
        }
    }

    /// The camera a new avatar starts with: the scene's first viewpoint, else a default.
    fn initial_camera(&self) -> Pose {
        for (id, o) in self.scene.objects() {
            if let ObjectKind::Viewpoint(v) = &o.kind {
                let world = self.scene.world_transform(id);
                let (_, rotation, _) = world.to_scale_rotation_translation();
                let position = world.transform_point3(v.position);
                let orientation = (rotation * v.orientation).normalize();
                let pose = Pose {
                    position: position.to_array(),
                    orientation: orientation.to_array(),
                };
                if pose.is_valid() {
                    return pose;
                }
            }
        }
        Pose::default()
    }

    /// A user joins: their avatar is created with a unique display name (`Ana (2)` if
    /// `Ana` is present), the first free colour and the initial camera.
    pub fn join(
        &mut self,
        name: &str,
        role: Role,
        now: Millis,
    ) -> Result<(UserId, Vec<Event>), Reject> {
        self.join_account(name, role, None, now)
    }

    /// [`Session::join`] for a user of an account (servers with accounts): the account
    /// names their changes and keeps their undo history across connections.
    pub fn join_account(
        &mut self,
        name: &str,
        role: Role,
        account: Option<String>,
        now: Millis,
    ) -> Result<(UserId, Vec<Event>), Reject> {
        let name = name.trim();
        if name.is_empty() || name.chars().any(char::is_control) {
            return Err(invalid(
                "a user name must be non-empty and hold no control characters",
            ));
        }
        if name.chars().count() > self.config.max_name_chars {
            return Err(Reject::new(
                ErrorCode::TooLarge,
                format!(
                    "a user name has at most {} characters",
                    self.config.max_name_chars
                ),
            ));
        }
        if self.users.len() >= self.config.max_users {
            return Err(Reject::new(
                ErrorCode::SessionFull,
                format!("the session has {} users, its maximum", self.users.len()),
            ));
        }
        let taken = |n: &str| self.users.values().any(|a| a.name == n);
        let mut display = name.to_string();
        let mut k = 2;
        while taken(&display) {
            display = format!("{name} ({k})");
            k += 1;
        }
        self.next_user += 1;
        let id = UserId(self.next_user);
        let colour = user::PALETTE
            .iter()
            .find(|c| !self.users.values().any(|a| a.colour == **c))
            .unwrap_or(&user::PALETTE[(id.0 as usize) % user::PALETTE.len()])
            .to_string();
        let avatar = Avatar {
            id,
            name: display,
            role,
            colour,
            camera: self.initial_camera(),
            joined_at: now,
            account,
        };
        self.users.insert(id, avatar.clone());
        let event = self.event(now, EventBody::Joined { avatar });
        Ok((id, vec![event]))
    }

    /// A user leaves (or their connection closed): their leases end, then they leave.
    /// Leaving twice is harmless (no events).
    pub fn leave(&mut self, user: UserId, now: Millis) -> Vec<Event> {
        self.remove_user(user, LeaveReason::Disconnected, now)
    }

    fn remove_user(&mut self, user: UserId, reason: LeaveReason, now: Millis) -> Vec<Event> {
        if self.users.remove(&user).is_none() {
            return Vec::new();
        }
        let mut events = self.end_leases(|l| l.holder == user, ReleaseReason::Disconnected, now);
        events.push(self.event(now, EventBody::Left { user, reason }));
        events
    }

    fn end_leases(
        &mut self,
        f: impl FnMut(&Lease) -> bool,
        reason: ReleaseReason,
        now: Millis,
    ) -> Vec<Event> {
        let gone = self.leases.drain(f);
        gone.into_iter()
            .map(|l| {
                self.event(
                    now,
                    EventBody::LeaseReleased {
                        object: l.object,
                        holder: l.holder,
                        reason,
                    },
                )
            })
            .collect()
    }

    /// Announces and removes the leases that lapsed by `now`.
    pub fn tick(&mut self, now: Millis) -> Vec<Event> {
        self.note_capped(now);
        self.cooldown.retain(|_, until| *until > now);
        self.end_leases(|l| l.expires <= now, ReleaseReason::Expired, now)
    }

    /// Leases that lapsed (by `now`) because they reached their longest hold: their
    /// holders wait `lease_timeout` before taking them again.
    fn note_capped(&mut self, now: Millis) {
        let cap = self.config.max_lease_hold;
        let wait = now.plus(self.config.lease_timeout);
        let capped: Vec<(String, UserId)> = self
            .leases
            .iter()
            .filter(|l| l.expires <= now && l.expires >= l.since.plus(cap))
            .map(|l| (l.object.clone(), l.holder))
            .collect();
        for key in capped {
            self.cooldown.insert(key, wait);
        }
    }

    /// Records a new version of a radiosity texture. `scene_revision`: the scene revision
    /// of the lighting solution it is part of (carried by the event, so clients know which
    /// change it shows; `None` for a texture not from the lighting entity). Older or equal
    /// versions are ignored (`None`).
    pub fn record_texture(
        &mut self,
        name: &str,
        version: u64,
        scene_revision: Option<u64>,
        now: Millis,
    ) -> Option<Event> {
        let known = self.textures.get(name).copied();
        if known.is_some_and(|v| v >= version) {
            return None;
        }
        self.textures.insert(name.to_string(), version);
        Some(self.event(
            now,
            EventBody::Texture {
                name: name.to_string(),
                version,
                scene_revision,
            },
        ))
    }

    /// Everything a late joiner needs.
    pub fn snapshot(&self) -> Snapshot {
        self.snapshot_without(&Hidden::default())
    }

    /// Everything a late joiner needs, as `viewer` may see it: the objects hidden from them
    /// (and what they hold) are not in the scene, the objects, the leases, the textures
    /// nor the profiles.
    pub fn snapshot_for(&self, viewer: &Viewer) -> Snapshot {
        self.snapshot_without(&self.hidden(viewer))
    }

    fn snapshot_without(&self, hidden: &Hidden) -> Snapshot {
        let classes = classify_all(&self.scene, &self.classes);
        let objects = self
            .scene
            .objects()
            .filter(|(_, o)| !hidden.contains(&o.name))
            .map(|(id, o)| ObjectInfo {
                name: o.name.clone(),
                parent: o
                    .parent
                    .and_then(|p| self.scene.get(p))
                    .map(|p| p.name.clone()),
                class: classes
                    .get(&id)
                    .copied()
                    .unwrap_or_else(|| classify(&self.scene, &self.classes, id)),
                component: o.component.as_ref().and_then(|c| c.id.clone()),
                mass_kg: o.component.as_ref().and_then(|c| c.mass_kg),
                power_w: o.component.as_ref().and_then(|c| c.power_w),
                flux_lm: o.component.as_ref().and_then(|c| c.flux_lm),
                joint: o.joint.clone(),
            })
            .collect();
        let vrml = if hidden.is_empty() {
            scene::export::vrml::to_vrml(&self.scene)
        } else {
            let mut shown = self.scene.clone();
            prune_hidden(&mut shown, hidden);
            scene::export::vrml::to_vrml(&shown)
        };
        let shown = |name: &String| !hidden.contains(name);
        Snapshot {
            revision: self.revision,
            scene_revision: self.scene.revision,
            vrml,
            objects,
            users: self.users.values().cloned().collect(),
            leases: self
                .leases
                .iter()
                .filter(|l| shown(&l.object))
                .cloned()
                .collect(),
            textures: self
                .textures
                .iter()
                .filter(|(name, _)| shown(name))
                .map(|(n, v)| (n.clone(), *v))
                .collect(),
            chat: self.chat.iter().cloned().collect(),
            profiles: self
                .profiles
                .iter()
                .filter(|(name, _)| shown(name))
                .map(|(n, p)| (n.clone(), p.clone()))
                .collect(),
        }
    }

    /// `event` as a viewer may see it, who saw the scene with `before` hidden and now
    /// has `after` hidden (the session's state is the one after the event): changes of
    /// hidden objects are taken out of an `applied` batch and summary (its revision and
    /// scene revision stay), an event about a hidden object only becomes
    /// [`EventBody::Hidden`] (the revision still moves), and a `protected` event that
    /// changes what the viewer sees becomes an `applied` (verb `protect`, by user 0) that
    /// removes what they may no longer see and adds what they may now see.
    pub fn view_event(&self, event: &Event, before: &Hidden, after: &Hidden) -> Event {
        let hidden = |name: &str| before.contains(name) || after.contains(name);
        let body = match &event.body {
            EventBody::Applied {
                by,
                verb,
                scene_revision,
                batch,
                changes,
            } => {
                let event_batch = batch;
                let batch: Vec<Option<Modification>> = batch
                    .iter()
                    .map(|m| match m {
                        Modification::SetTransform { object, .. }
                        | Modification::SetLight { object, .. }
                        | Modification::SetJoint { object, .. }
                        | Modification::SetComponent { object, .. }
                        | Modification::Remove { object } => (!hidden(object)).then(|| m.clone()),
                        // Moved out of the viewer's sight (under what is hidden from
                        // them): it goes; into it: it comes, as it is now.
                        Modification::Reparent { object, parent, .. } => {
                            match (before.contains(object), after.contains(object)) {
                                (false, false) => Some(m.clone()),
                                (false, true) => Some(Modification::Remove {
                                    object: object.clone(),
                                }),
                                (true, false) => {
                                    let id = self.scene.find(object)?;
                                    let mut subtree = self.scene.fragment(id);
                                    prune_hidden(&mut subtree, after);
                                    Some(Modification::AddSubtree {
                                        parent: parent.clone(),
                                        subtree: Box::new(subtree),
                                    })
                                }
                                (true, true) => None,
                            }
                        }
                        Modification::SetMaterial { target, .. } => {
                            (!hidden(target)).then(|| m.clone())
                        }
                        Modification::AddSubtree { parent, subtree } => {
                            if hidden(parent) {
                                return None;
                            }
                            let mut subtree = subtree.clone();
                            prune_hidden(&mut subtree, before);
                            prune_hidden(&mut subtree, after);
                            // Nothing left to add: nothing to say.
                            let empty = subtree
                                .get(subtree.root)
                                .is_none_or(|r| r.children.is_empty());
                            (!empty).then(|| Modification::AddSubtree {
                                parent: parent.clone(),
                                subtree,
                            })
                        }
                    })
                    .collect();
                let keep = |names: &Vec<String>| -> Vec<String> {
                    names.iter().filter(|n| !hidden(n)).cloned().collect()
                };
                let mut changes = ChangeSummary {
                    changed: keep(&changes.changed),
                    added: keep(&changes.added),
                    removed: keep(&changes.removed),
                    materials: changes.materials.clone(),
                };
                // What a re-parenting took out of the viewer's sight or brought into it.
                for (m, seen) in event_batch.iter().zip(&batch) {
                    match (m, seen) {
                        (Modification::Reparent { .. }, Some(Modification::Remove { object })) => {
                            changes.removed.push(object.clone());
                        }
                        (
                            Modification::Reparent { .. },
                            Some(Modification::AddSubtree { subtree, .. }),
                        ) => {
                            changes.added.extend(
                                subtree
                                    .objects()
                                    .filter(|(id, _)| *id != subtree.root)
                                    .map(|(_, o)| o.name.clone()),
                            );
                        }
                        _ => {}
                    }
                }
                EventBody::Applied {
                    by: *by,
                    verb: verb.clone(),
                    scene_revision: *scene_revision,
                    batch: batch.into_iter().flatten().collect(),
                    changes,
                }
            }
            EventBody::Protected { .. } if before != after => self.view_change(before, after),
            EventBody::Protected { object, .. } if hidden(object) => EventBody::Hidden,
            EventBody::LeaseAcquired { lease } if hidden(&lease.object) => EventBody::Hidden,
            // A lease on what the viewer saw until now ends in their sight.
            EventBody::LeaseReleased { object, .. } if before.contains(object) => EventBody::Hidden,
            EventBody::Texture { name, .. } if hidden(name) => EventBody::Hidden,
            body => body.clone(),
        };
        Event {
            revision: event.revision,
            at: event.at,
            body,
        }
    }

    /// An `applied` body that takes a viewer's copy of the scene from `before` hidden to
    /// `after` hidden: removes the topmost newly hidden objects, adds the topmost newly
    /// shown ones (without what stays hidden under them).
    fn view_change(&self, before: &Hidden, after: &Hidden) -> EventBody {
        let mut batch = Vec::new();
        let mut changes = ChangeSummary::default();
        let parent_of = |id: ObjectId| {
            self.scene
                .get(id)
                .and_then(|o| o.parent)
                .and_then(|p| self.scene.get(p))
                .map(|p| p.name.clone())
        };
        // Arena order: parents before children.
        for (id, o) in self.scene.objects() {
            let name = o.name.as_str();
            let parent = parent_of(id);
            if after.contains(name) && !before.contains(name) {
                changes.removed.push(name.to_string());
                // Below a newly hidden parent, removed with it.
                if parent.is_none_or(|p| before.contains(&p) || !after.contains(&p)) {
                    batch.push(Modification::Remove {
                        object: name.to_string(),
                    });
                }
            } else if before.contains(name) && !after.contains(name) {
                changes.added.push(name.to_string());
                let Some(parent) = parent else { continue };
                if before.contains(&parent) {
                    continue; // added with its parent
                }
                let mut subtree = self.scene.fragment(id);
                prune_hidden(&mut subtree, after);
                batch.push(Modification::AddSubtree {
                    parent,
                    subtree: Box::new(subtree),
                });
            }
        }
        EventBody::Applied {
            by: UserId(0),
            verb: "protect".to_string(),
            scene_revision: self.scene.revision,
            batch,
            changes,
        }
    }

    /// Takes one order from a user: checks it, applies it, and returns the events to
    /// broadcast; or refuses it and changes nothing.
    pub fn submit(&mut self, user: UserId, order: Order, now: Millis) -> Result<Accepted, Reject> {
        let Some(avatar) = self.users.get(&user).cloned() else {
            return Err(Reject::new(
                ErrorCode::UnknownUser,
                format!("{user} is not in the session"),
            ));
        };
        let verb = order.verb();
        let events = match order {
            Order::Move { object, transform } => {
                self.check_free_to_move(&avatar, &object)?;
                let batch = vec![Modification::SetTransform { object, transform }];
                self.apply_batch(&avatar, verb, batch, History::New, now)?
            }
            Order::Attach {
                object,
                to,
                anchor,
                child_anchor,
                kind,
                value,
            } => {
                let batch = self.attach(
                    &avatar,
                    &object,
                    &to,
                    anchor,
                    child_anchor,
                    kind,
                    value,
                    now,
                )?;
                self.apply_batch(&avatar, verb, batch, History::New, now)?
            }
            Order::Detach { object } => {
                let batch = self.detach(&avatar, &object, now)?;
                self.apply_batch(&avatar, verb, batch, History::New, now)?
            }
            Order::SetJoint { object, value } => {
                let batch = self.set_joint(&avatar, &object, value, now)?;
                self.apply_batch(&avatar, verb, batch, History::New, now)?
            }
            Order::SetComponent {
                object,
                mass_kg,
                power_w,
                flux_lm,
            } => {
                let batch = self.set_component(&avatar, object, [mass_kg, power_w, flux_lm])?;
                self.apply_batch(&avatar, verb, batch, History::New, now)?
            }
            Order::Duplicate {
                object,
                name,
                transform,
            } => {
                let (batch, copy) = self.duplicate(&avatar, &object, name, transform)?;
                let mut events = self.apply_batch(&avatar, verb, batch, History::New, now)?;
                // The copy is protected as the original is.
                if let Some(profile) = self.profiles.get(&object).cloned() {
                    self.profiles.insert(copy.clone(), profile.clone());
                    events.push(self.event(
                        now,
                        EventBody::Protected {
                            object: copy,
                            profile: Some(profile),
                        },
                    ));
                }
                events
            }
            Order::Group { objects, name } => {
                let batch = self.group(&avatar, &objects, &name)?;
                self.apply_batch(&avatar, verb, batch, History::New, now)?
            }
            Order::Ungroup { object } => {
                let batch = self.ungroup(&avatar, &object)?;
                self.apply_batch(&avatar, verb, batch, History::New, now)?
            }
            Order::SetMaterial { target, patch } => {
                let batch = vec![Modification::SetMaterial { target, patch }];
                self.apply_batch(&avatar, verb, batch, History::New, now)?
            }
            Order::SetLight { object, patch } => {
                let batch = vec![Modification::SetLight { object, patch }];
                self.apply_batch(&avatar, verb, batch, History::New, now)?
            }
            Order::Remove { object } => {
                let batch = vec![Modification::Remove { object }];
                self.apply_batch(&avatar, verb, batch, History::New, now)?
            }
            Order::AddComponent {
                component,
                parent,
                name,
                transform,
            } => {
                let added = self.component(&component, &parent, name, transform)?;
                let group = match &added {
                    Modification::AddSubtree { subtree, .. } => subtree
                        .get(subtree.root)
                        .and_then(|r| r.children.first())
                        .and_then(|&g| subtree.get(g))
                        .map(|g| g.name.clone()),
                    _ => None,
                };
                let mut events = self.apply_batch(&avatar, verb, vec![added], History::New, now)?;
                let profile = self.component_profiles.get(&component).cloned();
                if let (Some(object), Some(profile)) = (group, profile) {
                    self.profiles.insert(object.clone(), profile.clone());
                    events.push(self.event(
                        now,
                        EventBody::Protected {
                            object,
                            profile: Some(profile),
                        },
                    ));
                }
                events
            }
            Order::Edit { tree } => {
                let batch = self.prepare_edit(user)?.parse(&tree)?;
                self.apply_batch(&avatar, verb, batch, History::New, now)?
            }
            Order::Chat { text } => vec![self.chat(&avatar, text, now)?],
            Order::Camera { pose } => {
                if !pose.is_valid() {
                    return Err(invalid(
                        "a camera pose needs finite values and a unit quaternion",
                    ));
                }
                if let Some(a) = self.users.get_mut(&user) {
                    a.camera = pose;
                }
                vec![self.event(now, EventBody::Camera { user, pose })]
            }
            Order::Acquire { object } => self.acquire(&avatar, object, now)?,
            Order::Release { object } => {
                match self.leases.get(&object) {
                    Some(l) if l.holder == user => {}
                    _ => {
                        return Err(Reject::new(
                            ErrorCode::NotHolder,
                            format!("{} holds no lease on '{object}'", avatar.name),
                        ))
                    }
                }
                self.end_leases(|l| l.object == object, ReleaseReason::Released, now)
            }
            Order::Kick { user: target } => {
                if !avatar.role.can(Right::Moderate) {
                    return Err(forbidden(&avatar, "remove users"));
                }
                if target == user {
                    return Err(invalid("an admin cannot kick themselves: leave instead"));
                }
                if !self.users.contains_key(&target) {
                    return Err(Reject::new(
                        ErrorCode::UnknownUser,
                        format!("{target} is not in the session"),
                    ));
                }
                self.remove_user(target, LeaveReason::Kicked, now)
            }
            Order::SetRole { user: target, role } => self.set_role(&avatar, target, role, now)?,
            Order::Protect { object, profile } => self.protect(&avatar, object, profile, now)?,
            Order::Undo => self.step(&avatar, true, now)?,
            Order::Redo => self.step(&avatar, false, now)?,
            Order::Restore { .. } => {
                return Err(invalid(
                    "restoring a past revision needs a server with a store",
                ))
            }
        };
        let revision = events.last().map_or(self.revision, |e| e.revision);
        Ok(Accepted { revision, events })
    }

    fn chat(&mut self, avatar: &Avatar, text: String, now: Millis) -> Result<Event, Reject> {
        if !avatar.role.can(Right::Chat) {
            return Err(forbidden(avatar, "chat"));
        }
        let text = text.trim().to_string();
        if text.is_empty() {
            return Err(invalid("a chat line needs some text"));
        }
        if text.chars().count() > self.config.max_chat_chars {
            return Err(Reject::new(
                ErrorCode::TooLarge,
                format!(
                    "a chat line has at most {} characters",
                    self.config.max_chat_chars
                ),
            ));
        }
        let line = ChatLine {
            from: avatar.id,
            name: avatar.name.clone(),
            text,
            at: now,
        };
        self.chat.push_back(line.clone());
        while self.chat.len() > self.config.chat_history {
            self.chat.pop_front();
        }
        Ok(self.event(now, EventBody::Chat { line }))
    }

    fn lookup(&self, name: &str) -> Result<ObjectId, Reject> {
        self.scene.find(name).ok_or_else(|| unknown_object(name))
    }

    /// The right needed to move (or lease) an object.
    fn move_right(&self, id: ObjectId) -> (Right, &'static str) {
        // A moving part — a door leaf, a drawer, a lamp's arm — is operated, not moved: its
        // hinge or slider bounds it (a plain move of it is refused: `set-joint` drives it),
        // so whoever may move furniture may open a door, the building's too.
        if self.is_mechanism(id) {
            return (Right::MoveFurniture, "operate mechanisms");
        }
        if scene::class::is_structure(&self.scene, &self.classes, id) {
            (Right::EditStructure, "move structure")
        } else {
            (Right::MoveFurniture, "move furniture")
        }
    }

    fn check_lease(&self, avatar: &Avatar, id: ObjectId, now: Millis) -> Result<(), Reject> {
        self.lease_refusal(id, self.leases.conflict(&self.scene, id, avatar.id, now))
    }

    /// The refusal of a change of `id` blocked by `conflict`, another user's lease.
    fn lease_refusal(&self, id: ObjectId, conflict: Option<&Lease>) -> Result<(), Reject> {
        if let Some(l) = conflict {
            let name = self.scene.get(id).map_or("", |o| o.name.as_str());
            let detail = if l.object == name {
                String::new()
            } else {
                format!(" (through '{}')", l.object)
            };
            return Err(Reject::new(
                ErrorCode::Leased,
                format!("'{name}' is held by {}{detail}", l.holder_name),
            ));
        }
        Ok(())
    }

    /// Whether `avatar` may move object `id`: the role's right, the profiles, the leases.
    fn check_move(&self, avatar: &Avatar, id: ObjectId, now: Millis) -> Result<(), Reject> {
        let (right, what) = self.move_right(id);
        if !avatar.role.can(right) {
            return Err(forbidden(avatar, what));
        }
        self.check_profile(avatar, id, Action::Move)?;
        self.check_lease(avatar, id, now)
    }

    /// The batch of a `set-component` order: `object`'s component data with the figures
    /// given (mass kg, power W, flux lm; `None`: unchanged) put in.
    fn set_component(
        &self,
        avatar: &Avatar,
        object: String,
        figures: [Option<f32>; 3],
    ) -> Result<Vec<Modification>, Reject> {
        let id = self.lookup_as(avatar, &object)?;
        if figures.iter().all(Option::is_none) {
            return Err(invalid(
                "set-component changes nothing: give mass_kg, power_w or flux_lm",
            ));
        }
        let mut component = self
            .scene
            .get(id)
            .and_then(|o| o.component.clone())
            .unwrap_or_default();
        let [mass, power, flux] = figures;
        for (slot, value) in [
            (&mut component.mass_kg, mass),
            (&mut component.power_w, power),
            (&mut component.flux_lm, flux),
        ] {
            if value.is_some() {
                *slot = value;
            }
        }
        Ok(vec![Modification::SetComponent { object, component }])
    }

    /// Checks one modification against the user's rights and the leases.
    /// `adding`: the names of the objects the batch adds before `m`.
    fn check(
        &self,
        avatar: &Avatar,
        m: &Modification,
        adding: &HashSet<String>,
        now: Millis,
    ) -> Result<(), Reject> {
        match m {
            // A joint's data goes with the part's pose: a move.
            Modification::SetTransform { object, .. } | Modification::SetJoint { object, .. } => {
                let id = self.lookup_as(avatar, object)?;
                self.check_move(avatar, id, now)
            }
            Modification::SetMaterial { target, .. } => {
                if !avatar.role.can(Right::EditMaterials) {
                    return Err(forbidden(avatar, "change materials"));
                }
                match self.find_as(avatar, target) {
                    Some(id) => {
                        self.check_profile(avatar, id, Action::Modify)?;
                        self.check_lease(avatar, id, now)
                    }
                    // (A hidden object never lends its name to a material change.)
                    None if self.scene.find(target).is_none()
                        && self.scene.materials.iter().any(|m| &m.name == target) =>
                    {
                        Ok(())
                    }
                    None => Err(Reject::new(
                        ErrorCode::UnknownObject,
                        format!("no object or material named '{target}'"),
                    )),
                }
            }
            Modification::SetLight { object, patch } => {
                let id = self.lookup_as(avatar, object)?;
                let switch_only = patch.color.is_none()
                    && patch.location.is_none()
                    && patch.direction.is_none()
                    && patch.beam_width.is_none()
                    && patch.cut_off_angle.is_none();
                let (right, what) = if switch_only {
                    (Right::SwitchLights, "switch lights")
                } else {
                    (Right::EditLights, "change light parameters")
                };
                if !avatar.role.can(right) {
                    return Err(forbidden(avatar, what));
                }
                self.check_profile(avatar, id, Action::Modify)?;
                self.check_lease(avatar, id, now)
            }
            Modification::SetComponent { object, .. } => {
                if !avatar.role.can(Right::Assemble) {
                    return Err(forbidden(avatar, "change components' figures"));
                }
                let id = self.lookup_as(avatar, object)?;
                self.check_profile(avatar, id, Action::Modify)?;
                self.check_lease(avatar, id, now)
            }
            Modification::Remove { object } => {
                if !avatar.role.can(Right::Assemble) {
                    return Err(forbidden(avatar, "remove objects"));
                }
                let id = self.lookup_as(avatar, object)?;
                self.check_profile(avatar, id, Action::Remove)?;
                self.check_lease(avatar, id, now)
            }
            Modification::Reparent { object, parent, .. } => {
                // A link made or undone moves the object; what it goes under must allow a
                // move too (its profile and leases), as must what it leaves (the lease on
                // an ancestor covers it).
                let id = self.lookup_as(avatar, object)?;
                if adding.contains(parent) {
                    // Under an object this batch adds (checked as an addition): no
                    // profile or lease of its own yet.
                    return self.check_move(avatar, id, now);
                }
                let to = self.lookup_as(avatar, parent)?;
                self.check_move(avatar, id, now)?;
                self.check_profile(avatar, to, Action::Move)?;
                // Another user dragging the new parent (or what carries it) blocks; their
                // lease on something else under it does not.
                let above = self
                    .leases
                    .conflict_where(&self.scene, avatar.id, now, |held| {
                        lease::is_ancestor_or_self(&self.scene, held, to)
                    });
                self.lease_refusal(to, above)
            }
            Modification::AddSubtree { parent, .. } => {
                if !avatar.role.can(Right::Assemble) {
                    return Err(forbidden(avatar, "add objects"));
                }
                // What is added under a dragged object moves with it: the lease covers it.
                let id = self.lookup_as(avatar, parent)?;
                self.check_profile(avatar, id, Action::Modify)?;
                self.check_lease(avatar, id, now)
            }
        }
    }

    /// Undoes (`undo`) or redoes the user's last change that still applies: one that no
    /// longer applies (or is no longer the user's to make) is dropped for the one before
    /// it; one blocked by another user's lease is refused and stays.
    fn step(&mut self, avatar: &Avatar, undo: bool, now: Millis) -> Result<Vec<Event>, Reject> {
        let (verb, what) = if undo {
            ("undo", "change")
        } else {
            ("redo", "undone change")
        };
        let mut last = None;
        while let Some(done) = self.stack(undo).get_mut(avatar.author()).and_then(Vec::pop) {
            let (batch, history) = if undo {
                (done.inverse.clone(), History::Undo(done.clone()))
            } else {
                (done.forward.clone(), History::Redo)
            };
            match self.apply_batch(avatar, verb, batch, history, now) {
                Ok(events) => return Ok(events),
                Err(reject) if reject.code == ErrorCode::Leased => {
                    self.stack(undo)
                        .entry(avatar.author().to_string())
                        .or_default()
                        .push(done);
                    return Err(reject);
                }
                Err(reject) => last = Some(reject),
            }
        }
        Err(invalid(match last {
            Some(r) => format!(
                "nothing left to {verb} (the last {what} no longer applies: {})",
                r.reason
            ),
            None => format!("nothing to {verb}"),
        }))
    }

    /// The users' undo (`undo`) or redo histories.
    fn stack(&mut self, undo: bool) -> &mut HashMap<String, Vec<Done>> {
        if undo {
            &mut self.undo
        } else {
            &mut self.redo
        }
    }

    /// Brings the scene back to `then` (the scene at a past session revision, from the
    /// store), as one change by `user`: every object under the root is removed and
    /// `then`'s are added. Designers (the right to add and remove objects); leases are
    /// respected; undoable like any change.
    pub fn restore_revision(
        &mut self,
        user: UserId,
        then: Scene,
        now: Millis,
    ) -> Result<Accepted, Reject> {
        let Some(avatar) = self.users.get(&user).cloned() else {
            return Err(Reject::new(
                ErrorCode::UnknownUser,
                format!("{user} is not in the session"),
            ));
        };
        if !self.hidden(&Viewer::of(&avatar)).is_empty() {
            return Err(Reject::new(
                ErrorCode::Forbidden,
                format!(
                    "{} may not restore a revision: it replaces the whole scene, and some of it is hidden from them",
                    avatar.name
                ),
            ));
        }
        let root = self
            .scene
            .get(self.scene.root)
            .map(|r| (r.name.clone(), r.children.clone()))
            .unwrap_or_default();
        let mut batch: Vec<Modification> = root
            .1
            .iter()
            .filter_map(|&c| self.scene.get(c))
            .map(|o| Modification::Remove {
                object: o.name.clone(),
            })
            .collect();
        batch.push(Modification::AddSubtree {
            parent: root.0,
            subtree: Box::new(then),
        });
        let events = self.apply_batch(&avatar, "restore", batch, History::New, now)?;
        let revision = events.last().map_or(self.revision, |e| e.revision);
        Ok(Accepted { revision, events })
    }

    /// The gesture a change of `verb` made of `batch` belongs to: a `move` or a
    /// `set-joint` of one object that `avatar` holds the lease of (a drag: acquire, the
    /// changes, release), named by the object, the verb and the lease's start.
    fn gesture(
        &self,
        avatar: &Avatar,
        verb: &str,
        batch: &[Modification],
    ) -> Option<(String, String, Millis)> {
        if verb != "move" && verb != "set-joint" {
            return None;
        }
        let Some(Modification::SetTransform { object, .. }) = batch.first() else {
            return None;
        };
        let lease = self.leases.get(object)?;
        (lease.holder == avatar.id).then(|| (object.clone(), verb.to_string(), lease.since))
    }

    /// Checks, applies and announces a batch of modifications, and records it in the
    /// user's undo history.
    fn apply_batch(
        &mut self,
        avatar: &Avatar,
        verb: &str,
        batch: Vec<Modification>,
        history: History,
        now: Millis,
    ) -> Result<Vec<Event>, Reject> {
        if batch.is_empty() {
            return Err(invalid("the order changes nothing"));
        }
        // Objects added earlier in the batch may receive others (a `group`: the new group,
        // then the objects moved under it).
        let mut adding: HashSet<String> = HashSet::new();
        for m in &batch {
            self.check(avatar, m, &adding, now)?;
            if let Modification::AddSubtree { subtree, .. } = m {
                adding.extend(
                    subtree
                        .objects()
                        .filter(|(id, _)| *id != subtree.root)
                        .map(|(_, o)| o.name.clone()),
                );
            }
        }
        let inverse = self.scene.inverse(&batch);
        // Names of what will be removed, while they still exist.
        let mut removed_names: HashMap<ObjectId, String> = HashMap::new();
        for m in &batch {
            if let Modification::Remove { object } = m {
                if let Some(id) = self.scene.find(object) {
                    for k in self.scene.subtree(id) {
                        if let Some(o) = self.scene.get(k) {
                            removed_names.insert(k, o.name.clone());
                        }
                    }
                }
            }
        }
        let changes = self
            .scene
            .apply(&batch)
            .map_err(|e| invalid(e.to_string()))?;
        match history {
            History::New | History::Redo => {
                if matches!(history, History::New) {
                    self.redo.remove(avatar.author());
                }
                let gesture = self.gesture(avatar, verb, &batch);
                let stack = self.undo.entry(avatar.author().to_string()).or_default();
                match stack.last_mut() {
                    // The same drag goes on: its undo goes back to where it began (the
                    // first change's inverse), its redo to where it is now (these
                    // changes set absolute poses and values).
                    Some(last)
                        if matches!(history, History::New)
                            && gesture.is_some()
                            && last.gesture == gesture =>
                    {
                        last.forward = batch.clone();
                    }
                    _ => {
                        stack.push(Done {
                            forward: batch.clone(),
                            inverse,
                            gesture,
                        });
                        bounded(stack);
                    }
                }
            }
            History::Undo(done) => {
                let stack = self.redo.entry(avatar.author().to_string()).or_default();
                stack.push(done);
                bounded(stack);
            }
        }
        let name = |id: &ObjectId| self.scene.get(*id).map(|o| o.name.clone());
        let summary = ChangeSummary {
            changed: changes.changed.iter().filter_map(name).collect(),
            added: changes.added.iter().filter_map(name).collect(),
            removed: changes
                .removed
                .iter()
                .filter_map(|id| removed_names.get(id).cloned())
                .collect(),
            materials: changes
                .materials
                .iter()
                .filter_map(|m| self.scene.materials.get(m.0 as usize))
                .map(|m| m.name.clone())
                .collect(),
        };
        // The holder's changes renew their leases.
        let expires = now.plus(self.config.lease_timeout);
        for object in &summary.changed {
            self.leases
                .renew(object, avatar.id, now, expires, self.config.max_lease_hold);
        }
        // Leases on removed objects (only the user's own can be there) end.
        let gone: Vec<String> = self
            .leases
            .iter()
            .filter(|l| self.scene.find(&l.object).is_none())
            .map(|l| l.object.clone())
            .collect();
        let mut events = if gone.is_empty() {
            Vec::new()
        } else {
            self.end_leases(|l| gone.contains(&l.object), ReleaseReason::Removed, now)
        };
        events.push(self.event(
            now,
            EventBody::Applied {
                by: avatar.id,
                verb: verb.to_string(),
                scene_revision: changes.revision,
                batch,
                changes: summary,
            },
        ));
        Ok(events)
    }

    fn acquire(
        &mut self,
        avatar: &Avatar,
        object: String,
        now: Millis,
    ) -> Result<Vec<Event>, Reject> {
        let id = self.lookup_as(avatar, &object)?;
        if id == self.scene.root {
            return Err(invalid("the root cannot be leased"));
        }
        let (right, what) = self.move_right(id);
        if !avatar.role.can(right) {
            return Err(forbidden(avatar, what));
        }
        self.check_profile(avatar, id, Action::Move)?;
        self.check_lease(avatar, id, now)?;
        self.note_capped(now);
        if let Some(until) = self.cooldown.get(&(object.clone(), avatar.id)) {
            if *until > now {
                return Err(Reject::new(
                    ErrorCode::Leased,
                    format!(
                        "{} held '{object}' for the longest time allowed ({} s): the others may take it for {} s",
                        avatar.name,
                        self.config.max_lease_hold / 1000,
                        (until.0 - now.0).div_ceil(1000)
                    ),
                ));
            }
        }
        let held = self
            .leases
            .get(&object)
            .filter(|l| l.holder == avatar.id && l.expires > now)
            .map(|l| l.since);
        let renewing = held.is_some();
        if !renewing && self.leases.count(avatar.id) >= self.config.max_leases_per_user {
            return Err(Reject::new(
                ErrorCode::TooManyLeases,
                format!(
                    "{} already holds {} leases",
                    avatar.name, self.config.max_leases_per_user
                ),
            ));
        }
        // A lapsed lease of someone else on this very object is announced first.
        let mut events = Vec::new();
        if self
            .leases
            .get(&object)
            .is_some_and(|l| l.holder != avatar.id)
        {
            events = self.end_leases(|l| l.object == object, ReleaseReason::Expired, now);
        }
        let since = held.unwrap_or(now);
        let lease = Lease {
            object,
            holder: avatar.id,
            holder_name: avatar.name.clone(),
            expires: now
                .plus(self.config.lease_timeout)
                .min(since.plus(self.config.max_lease_hold)),
            since,
        };
        self.leases.insert(lease.clone());
        events.push(self.event(now, EventBody::LeaseAcquired { lease }));
        Ok(events)
    }

    fn set_role(
        &mut self,
        avatar: &Avatar,
        target: UserId,
        role: Role,
        now: Millis,
    ) -> Result<Vec<Event>, Reject> {
        if !avatar.role.can(Right::Moderate) {
            return Err(forbidden(avatar, "change roles"));
        }
        let Some(t) = self.users.get_mut(&target) else {
            return Err(Reject::new(
                ErrorCode::UnknownUser,
                format!("{target} is not in the session"),
            ));
        };
        t.role = role;
        let viewer = Viewer::of(t);
        // Leases the new role may no longer hold (or see) end.
        let held: Vec<String> = self
            .leases
            .iter()
            .filter(|l| l.holder == target)
            .map(|l| l.object.clone())
            .collect();
        let revoked: Vec<String> = held
            .into_iter()
            .filter(|o| {
                self.scene.find(o).is_none_or(|id| {
                    !role.can(self.move_right(id).0)
                        || protection::hides(&self.scene, &self.profiles, &viewer, id)
                })
            })
            .collect();
        let mut events =
            self.end_leases(|l| revoked.contains(&l.object), ReleaseReason::Revoked, now);
        events.push(self.event(now, EventBody::RoleChanged { user: target, role }));
        Ok(events)
    }

    /// The modification that instantiates a library component: a new group named `name`
    /// (or the component's name, made unique) placed by `transform`, holding copies of the
    /// component's objects, each renamed if its name is taken.
    fn component(
        &self,
        component: &str,
        parent: &str,
        name: Option<String>,
        transform: scene::Transform,
    ) -> Result<Modification, Reject> {
        let Some(fragment) = self.library.get(component) else {
            return Err(Reject::new(
                ErrorCode::UnknownComponent,
                format!("the library has no component '{component}'"),
            ));
        };
        let mut taken: HashSet<String> = HashSet::new();
        let group_name = match name {
            Some(n) => {
                if self.scene.find(&n).is_some() {
                    return Err(invalid(format!("an object named '{n}' already exists")));
                }
                if n.is_empty() || n.chars().any(|c| c.is_whitespace() || c.is_control()) {
                    return Err(invalid(format!("'{n}' is not a valid object name")));
                }
                taken.insert(n.clone());
                n
            }
            None => fresh(component, &self.scene, &mut taken),
        };
        let mut out = Scene::new("component");
        out.units = self.scene.units;
        for m in &fragment.materials {
            out.add_material(m.clone());
        }
        let group = out.insert(
            out.root,
            scene::Object::new(group_name, ObjectKind::Group, "Transform")
                .with_transform(transform),
        );
        let Some(group) = group else {
            return Err(invalid("cannot build the component's group"));
        };
        if fragment.get(fragment.root).is_none() {
            return Err(invalid(format!("component '{component}' has no root")));
        }
        self.copy_renamed(fragment, &mut out, group, None, &mut taken)?;
        Ok(Modification::AddSubtree {
            parent: parent.to_string(),
            subtree: Box::new(out),
        })
    }

    /// Copies the children of `fragment`'s root, with their subtrees, under `under` in
    /// `out`, every copy named afresh (unused in the scene and in `taken`; the first
    /// top-level copy `first` when given, already checked free): the ids of the top-level
    /// copies. Inactive levels stay inactive; materials are `out`'s by index (copied first).
    pub(crate) fn copy_renamed(
        &self,
        fragment: &Scene,
        out: &mut Scene,
        under: ObjectId,
        first: Option<String>,
        taken: &mut HashSet<String>,
    ) -> Result<Vec<ObjectId>, Reject> {
        let Some(froot) = fragment.get(fragment.root) else {
            return Ok(Vec::new());
        };
        let mut first = first;
        let mut tops = Vec::new();
        let mut stack: Vec<(ObjectId, ObjectId)> =
            froot.children.iter().rev().map(|&c| (c, under)).collect();
        while let Some((fid, new_parent)) = stack.pop() {
            let Some(o) = fragment.get(fid) else { continue };
            let mut copy = o.clone();
            copy.name = match (new_parent == under, first.take()) {
                (true, Some(name)) => name,
                (_, unused) => {
                    first = unused;
                    fresh(&o.name, &self.scene, taken)
                }
            };
            copy.children.clear();
            let Some(id) = out.insert(new_parent, copy) else {
                return Err(invalid(format!("cannot copy '{}'", o.name)));
            };
            if new_parent == under {
                tops.push(id);
            }
            if fragment.inactive.contains(&fid) {
                out.set_active(id, false);
            }
            for &c in o.children.iter().rev() {
                stack.push((c, id));
            }
        }
        Ok(tops)
    }

    /// What reading a user's modification tree needs, taken under the session's lock:
    /// the right to send one is checked here; [`EditContext::parse`] then reads the tree
    /// without the session, and [`Session::submit_edit`] checks and applies the batch.
    pub fn prepare_edit(&self, user: UserId) -> Result<EditContext, Reject> {
        let Some(avatar) = self.users.get(&user) else {
            return Err(Reject::new(
                ErrorCode::UnknownUser,
                format!("{user} is not in the session"),
            ));
        };
        if !avatar.role.can(Right::Assemble) {
            return Err(forbidden(avatar, "send modification trees"));
        }
        Ok(EditContext {
            outline: scene::modification_tree::Outline::of(&self.scene),
            max_bytes: self.config.max_tree_bytes,
            max_objects: self.config.max_tree_objects,
            max_polygons: self.config.max_tree_polygons,
            max_ms: self.config.max_tree_ms,
        })
    }

    /// Applies the batch a modification tree was read into ([`EditContext::parse`]), as
    /// an `edit` order of `user`: checked against their rights and the leases on the
    /// scene as it is now.
    pub fn submit_edit(
        &mut self,
        user: UserId,
        batch: Vec<Modification>,
        now: Millis,
    ) -> Result<Accepted, Reject> {
        let Some(avatar) = self.users.get(&user).cloned() else {
            return Err(Reject::new(
                ErrorCode::UnknownUser,
                format!("{user} is not in the session"),
            ));
        };
        if !avatar.role.can(Right::Assemble) {
            return Err(forbidden(&avatar, "send modification trees"));
        }
        let events = self.apply_batch(&avatar, "edit", batch, History::New, now)?;
        let revision = events.last().map_or(self.revision, |e| e.revision);
        Ok(Accepted { revision, events })
    }
}

/// What reading a modification tree needs of a session ([`Session::prepare_edit`]): an
/// outline of its scene and its budgets. Reading happens without the session, so that a
/// costly tree holds no other user up.
#[derive(Clone, Debug)]
pub struct EditContext {
    outline: scene::modification_tree::Outline,
    max_bytes: usize,
    max_objects: usize,
    max_polygons: usize,
    max_ms: u64,
}

impl EditContext {
    /// How long reading the tree may take ([`SessionConfig::max_tree_ms`]): the caller
    /// that reads it off the session's thread waits no longer.
    pub fn time_budget(&self) -> std::time::Duration {
        std::time::Duration::from_millis(self.max_ms)
    }

    /// The refusal of a tree that took longer than [`EditContext::time_budget`].
    pub fn too_slow(&self) -> Reject {
        Reject::new(
            ErrorCode::TooLarge,
            format!(
                "a modification tree must be read within {} ms: split it into smaller ones",
                self.max_ms
            ),
        )
    }

    /// Reads a modification tree into a batch. Trees may not read other files (`Inline`,
    /// `EXTERNPROTO`): the text comes from a user, the files would be the server's. Beyond
    /// the budgets of bytes, objects and polygons: `too-large`.
    pub fn parse(&self, tree: &str) -> Result<Vec<Modification>, Reject> {
        if tree.len() > self.max_bytes {
            return Err(Reject::new(
                ErrorCode::TooLarge,
                format!("a modification tree has at most {} bytes", self.max_bytes),
            ));
        }
        let reads_files = tree
            .split(|c: char| !(c.is_alphanumeric() || c == '_'))
            .any(|w| w == "Inline" || w == "EXTERNPROTO");
        if reads_files {
            return Err(invalid(
                "a modification tree may not use Inline or EXTERNPROTO",
            ));
        }
        // Defence in depth: even past the word check, the reader touches no file.
        let mut options = scene::vrml::VrmlOptions::default();
        options.load.sandboxed = true;
        options.max_objects = self.max_objects;
        options.max_polygons = self.max_polygons;
        scene::modification_tree::parse_outline(
            &self.outline,
            Path::new("order.wrl"),
            tree,
            &options,
        )
        .map_err(|e| {
            if e.message.contains(scene::vrml::TOO_LARGE) {
                Reject::new(ErrorCode::TooLarge, e.message)
            } else {
                invalid(e.to_string())
            }
        })
    }
}

/// Drops the oldest entries of an undo or redo history beyond [`UNDO_DEPTH`].
fn bounded<T>(stack: &mut Vec<T>) {
    if stack.len() > UNDO_DEPTH {
        let extra = stack.len() - UNDO_DEPTH;
        stack.drain(..extra);
    }
}

/// `wanted`, or `wanted_k` for the smallest k ≥ 2, unused in the scene and in `taken`.
fn fresh(wanted: &str, scene: &Scene, taken: &mut HashSet<String>) -> String {
    let mut candidate = wanted.to_string();
    let mut k = 2;
    while scene.find(&candidate).is_some() || taken.contains(&candidate) {
        candidate = format!("{wanted}_{k}");
        k += 1;
    }
    taken.insert(candidate.clone());
    candidate
}
