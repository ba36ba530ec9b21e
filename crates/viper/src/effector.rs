//! Effectors: how an entity acts on the world.

use crate::envelope::EntityId;
use crate::stimulus::{Payload, Stimulus};

/// An entity's effector: what it emits while handling a stimulus. Emissions are published
/// by the bus, in order, as soon as the behaviour returns; an entity never touches the
/// transport itself (so the same entity runs stepped, as an actor, or over a network).
#[derive(Debug)]
pub struct Effector<P: Payload> {
    id: EntityId,
    pending: Vec<Emission<P>>,
}

/// One stimulus an entity emitted, and to whom.
#[derive(Clone, Debug, PartialEq)]
pub struct Emission<P: Payload> {
    /// The addressee; `None` broadcasts.
    pub to: Option<EntityId>,
    /// The stimulus.
    pub stimulus: Stimulus<P>,
}

impl<P: Payload> Effector<P> {
    /// An empty effector for entity `id`.
    pub fn new(id: EntityId) -> Effector<P> {
        Effector {
            id,
            pending: Vec::new(),
        }
    }

    /// The entity this effector belongs to.
    pub fn id(&self) -> EntityId {
        self.id
    }

    /// Broadcasts a stimulus to every entity that perceives its kind.
    pub fn emit(&mut self, stimulus: Stimulus<P>) {
        self.pending.push(Emission { to: None, stimulus });
    }

    /// Sends a stimulus to one entity (dropped if it has left the bus or does not perceive
    /// the kind).
    pub fn send(&mut self, to: EntityId, stimulus: Stimulus<P>) {
        self.pending.push(Emission {
            to: Some(to),
            stimulus,
        });
    }

    /// How many emissions wait to be published.
    pub fn len(&self) -> usize {
        self.pending.len()
    }

    /// True when nothing waits to be published.
    pub fn is_empty(&self) -> bool {
        self.pending.is_empty()
    }

    /// Takes the emissions, in order (for the bus, or a test stepping an entity by hand).
    pub fn take(&mut self) -> Vec<Emission<P>> {
        std::mem::take(&mut self.pending)
    }
}
