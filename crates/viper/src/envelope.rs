//! Envelopes: a stimulus with its sender, addressee, sequence and time; and the entity
//! ids that address them.

use serde::{Deserialize, Serialize};

use crate::stimulus::{Payload, Stimulus};

/// Address of an entity on a bus. Given out by the [`crate::Transport`] (unique across the
/// processes a networked transport joins); never reused.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct EntityId(pub u64);

impl std::fmt::Display for EntityId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "entity#{}", self.0)
    }
}

/// Wall-clock time of emission, microseconds since the Unix epoch. Informational (latency
/// measurements, logs): ordering is given by [`Envelope::sequence`], never by time.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Timestamp(pub u64);

impl Timestamp {
    /// Now.
    pub fn now() -> Timestamp {
        let since = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default();
        Timestamp(u64::try_from(since.as_micros()).unwrap_or(u64::MAX))
    }
}

/// One stimulus in flight.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Envelope<P: Payload> {
    /// The emitting entity.
    pub from: EntityId,
    /// The addressee; `None` broadcasts to every entity whose sensors accept the kind.
    pub to: Option<EntityId>,
    /// Per-sender sequence number, from 1, strictly increasing: every receiver sees one
    /// sender's envelopes in this order.
    pub sequence: u64,
    /// When it was emitted.
    pub timestamp: Timestamp,
    /// The stimulus.
    pub stimulus: Stimulus<P>,
}
