//! Leases: a user dragging an object holds it, so that two users never move one object (or
//! an object and what it carries) at once.

use std::collections::BTreeMap;

use scene::{ObjectId, Scene};
use serde::{Deserialize, Serialize};

use super::user::UserId;
use super::Millis;

/// One held object.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Lease {
    /// The object's name.
    pub object: String,
    /// Who holds it.
    pub holder: UserId,
    /// The holder's display name (so others see who holds it).
    pub holder_name: String,
    /// When it lapses unless renewed (every accepted change of the object by its holder,
    /// and every re-acquisition, renews it, up to [`super::SessionConfig::max_lease_hold`]
    /// after `since`).
    pub expires: Millis,
    /// When the holder took it (renewals keep it).
    #[serde(default)]
    pub since: Millis,
}

/// The leases of a session, by object name.
#[derive(Clone, Debug, Default)]
pub(crate) struct LeaseTable {
    leases: BTreeMap<String, Lease>,
}

/// True when `a` is `b` or one of its ancestors.
pub(crate) fn is_ancestor_or_self(scene: &Scene, a: ObjectId, b: ObjectId) -> bool {
    let mut at = Some(b);
    while let Some(cur) = at {
        if cur == a {
            return true;
        }
        at = scene.get(cur).and_then(|o| o.parent);
    }
    false
}

impl LeaseTable {
    /// Every lease, by object name.
    pub(crate) fn iter(&self) -> impl Iterator<Item = &Lease> {
        self.leases.values()
    }

    /// The live lease, held by someone other than `user`, on `id`, one of its ancestors or
    /// one of its descendants (moving a table moves the lamp on it).
    pub(crate) fn conflict(
        &self,
        scene: &Scene,
        id: ObjectId,
        user: UserId,
        now: Millis,
    ) -> Option<&Lease> {
        self.conflict_where(scene, user, now, |held| {
            is_ancestor_or_self(scene, held, id) || is_ancestor_or_self(scene, id, held)
        })
    }

    /// A live lease of another user than `user` on an object `blocks` says yes to.
    pub(crate) fn conflict_where(
        &self,
        scene: &Scene,
        user: UserId,
        now: Millis,
        blocks: impl Fn(ObjectId) -> bool,
    ) -> Option<&Lease> {
        self.leases.values().find(|l| {
            l.holder != user && l.expires > now && scene.find(&l.object).is_some_and(&blocks)
        })
    }

    /// The lease on exactly this object.
    pub(crate) fn get(&self, object: &str) -> Option<&Lease> {
        self.leases.get(object)
    }

    /// How many leases `user` holds.
    pub(crate) fn count(&self, user: UserId) -> usize {
        self.leases.values().filter(|l| l.holder == user).count()
    }

    pub(crate) fn insert(&mut self, lease: Lease) -> Option<Lease> {
        self.leases.insert(lease.object.clone(), lease)
    }

    /// Renews `user`'s lease on `object`, if they hold one that has not lapsed (a lapsed
    /// lease stays lapsed until announced: others may have taken related objects since).
    /// Renews a live lease of `user` to `expires`, but never past `since + max_hold`.
    pub(crate) fn renew(
        &mut self,
        object: &str,
        user: UserId,
        now: Millis,
        expires: Millis,
        max_hold: u64,
    ) {
        if let Some(l) = self.leases.get_mut(object) {
            if l.holder == user && l.expires > now {
                l.expires = expires.min(l.since.plus(max_hold));
            }
        }
    }

    /// Removes and returns the leases matching `f`.
    pub(crate) fn drain(&mut self, mut f: impl FnMut(&Lease) -> bool) -> Vec<Lease> {
        let gone: Vec<String> = self
            .leases
            .values()
            .filter(|l| f(l))
            .map(|l| l.object.clone())
            .collect();
        gone.iter().filter_map(|o| self.leases.remove(o)).collect()
    }
}
