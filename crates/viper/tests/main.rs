//! Integration tests of the viper bus, one binary.
//!
//! - `routing`: by kind, by address, sender exclusion, names.
//! - `actors`: entities on their own threads (the lighting entity of fig. 10), shutdown,
//!   load and ordering.
//! - `serde`: every stimulus survives a JSON round trip.
//! - `contract`: the transport contract as properties over two transports, on `InProcess`.
//! - `nats` (feature `nats`): the same properties over two NATS connections to a real
//!   `nats-server`, and a server restart, an unreachable server, malformed messages.
//! - `lease` (feature `nats`): project leases in JetStream KV against a real `nats-server`.

mod actors;
mod contract;
#[cfg(feature = "nats")]
mod lease;
#[cfg(feature = "nats")]
mod nats;
mod routing;
mod serde;
mod util;
