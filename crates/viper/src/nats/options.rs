//! How a [`super::Nats`] transport connects and how long it waits.

use std::time::Duration;

/// Settings of a [`super::Nats`] transport. `NatsOptions::default()` suits a server on the
/// same machine or LAN.
#[derive(Clone, Debug)]
pub struct NatsOptions {
    /// The connection's name, shown by the server's monitoring (`connz`).
    pub client_name: String,
    /// How long an operation that needs the server's answer (connect, attach, detach,
    /// lookup) may take before it fails with [`crate::TransportError::Unreachable`].
    pub operation_timeout: Duration,
    /// How long `publish` may wait for room in the outgoing queue before it fails with
    /// [`crate::TransportError::Unreachable`]: publishing never blocks the caller longer.
    pub publish_timeout: Duration,
    /// Envelopes encoded and waiting to be written to the connection (the outgoing queue).
    pub outgoing_capacity: usize,
    /// Messages the client buffers per subscription before it drops (and counts, as a slow
    /// consumer event) the next ones. The transport moves each message on to the entity's
    /// unbounded inbox at once, so this only fills if its runtime thread is starved.
    pub subscription_capacity: usize,
    /// The longest pause between two reconnection attempts (they start at once, then back
    /// off: 50 ms, 100 ms, … up to this).
    pub max_reconnect_delay: Duration,
}

impl Default for NatsOptions {
    fn default() -> Self {
        NatsOptions {
            client_name: format!("viper@{}", std::process::id()),
            operation_timeout: Duration::from_secs(5),
            publish_timeout: Duration::from_secs(2),
            outgoing_capacity: 1 << 14,
            subscription_capacity: 1 << 16,
            max_reconnect_delay: Duration::from_secs(1),
        }
    }
}
