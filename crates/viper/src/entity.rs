//! Entities (the paper's §2): every component of the virtual environment, with a
//! behaviour, sensors and an effector.

use serde::{Deserialize, Serialize};

use crate::effector::Effector;
use crate::envelope::Envelope;
use crate::sensor::Sensors;
use crate::stimulus::Payload;

/// What an entity is, in the paper's terms (§2: "objets ayant une représentation graphique
/// visible aussi bien que d'objets invisibles définissant des services", elements with an
/// autonomous activity, and the clones that represent users).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EntityKind {
    /// A visible element of the scene (a prototype, a component).
    VisibleObject,
    /// An invisible service (the session, the Expert, a prototype library).
    InvisibleService,
    /// An object with an activity of its own (the lighting entity, the *éclairagiste*).
    AutonomousObject,
    /// A user's clone.
    Avatar,
}

/// What an entity wants after it has handled every pending stimulus
/// ([`Entity::on_idle`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Activity {
    /// Nothing to do: sleep until the next stimulus.
    Wait,
    /// More work in hand (an anytime refinement): call `on_idle` again as soon as the
    /// stimuli that arrived meanwhile have been handled.
    Busy,
}

/// An entity's behaviour, on a bus of stimuli with payloads `P`. The bus calls it from one
/// thread at a time and never re-entrantly; the entity owns its state.
pub trait Entity<P: Payload> {
    /// A name unique on the bus (`eclairagiste`, `session`, `avatar:ana`, …), by which
    /// others find it ([`crate::Bus::lookup`]).
    fn name(&self) -> &str;

    /// What the entity is.
    fn kind(&self) -> EntityKind;

    /// The stimulus kinds its sensors accept; it perceives nothing else.
    fn sensors(&self) -> Sensors;

    /// Called once, before any stimulus (the lighting entity computes or loads its initial
    /// solution here, §3.1.2).
    fn on_start(&mut self, effector: &mut Effector<P>) {
        let _ = effector;
    }

    /// The behaviour: reacts to one perceived stimulus, acting through the effector.
    fn on_stimulus(&mut self, envelope: &Envelope<P>, effector: &mut Effector<P>);

    /// Called when no stimulus is pending. An autonomous entity does a bounded slice of its
    /// own work here and returns [`Activity::Busy`] while it has more; stimuli that arrive
    /// meanwhile are handled before the next slice (user changes have priority, §3.1.1).
    fn on_idle(&mut self, effector: &mut Effector<P>) -> Activity {
        let _ = effector;
        Activity::Wait
    }
}
