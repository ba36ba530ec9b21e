//! Transport errors.

use crate::envelope::EntityId;

/// Why a transport could not register an entity or carry an envelope.
#[derive(Debug, thiserror::Error, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum TransportError {
    /// Another entity already has this name on the bus.
    #[error("an entity named '{0}' is already on the bus")]
    NameTaken(String),
    /// The addressee is not (or no longer) on the bus.
    #[error("{0} is not on the bus")]
    UnknownEntity(EntityId),
    /// The sender is not (or no longer) registered.
    #[error("{0} is not registered (detached or never attached)")]
    NotAttached(EntityId),
    /// The transport is closed or broken (network transports: connection lost).
    #[error("transport closed: {0}")]
    Closed(String),
    /// A network transport cannot reach its server now (disconnected, reconnecting, or not
    /// answering in time); the operation may succeed later.
    #[error("transport unreachable: {0}")]
    Unreachable(String),
    /// This envelope cannot be carried (it does not encode, or it is too large for the
    /// transport).
    #[error("cannot carry this envelope: {0}")]
    Unsendable(String),
}
