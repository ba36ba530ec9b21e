//! # viper — entities and stimuli (the paper's §2, after VIPER, \[Torguet98\])
//!
//! Every component of a Provis session is an [`Entity`]: a visible object, an invisible
//! service, an autonomous object or an avatar ([`EntityKind`]). Entities never call each
//! other; they exchange typed [`Stimulus`] values wrapped in [`Envelope`]s (sender,
//! optional addressee, per-sender sequence, timestamp). An entity perceives only the kinds
//! its [`Sensors`] accept and acts only through its [`Effector`].
//!
//! The [`Bus`] registers entities and routes envelopes through a [`Transport`]: by kind
//! (broadcasts reach every entity whose sensors accept the kind, except the sender) and by
//! address (an addressed envelope reaches only its addressee). [`InProcess`] is the
//! embedded transport, on `std::sync::mpsc` channels; `nats::Nats` (feature `nats`)
//! carries the same envelopes between processes through a NATS server, and no entity
//! changes.
//!
//! An entity runs either as an actor on its own thread ([`Bus::spawn`]: it owns its state,
//! handles stimuli as they come, and — for autonomous entities such as the lighting entity
//! of the paper's fig. 10 — keeps working in [`Entity::on_idle`] between them, pending
//! stimuli always first), or is stepped synchronously by the caller ([`Bus::add`],
//! [`Bus::step`]) for deterministic tests. Code outside the entity world (a WebSocket
//! connection, a test) talks to the bus through a [`Port`].
//!
//! viper knows the kinds of stimuli, not what a scene, an order or a report holds: an
//! application names those bodies in a [`Payload`] and instantiates the bus with it.
//!
//! ```
//! use viper::{Bus, Entity, EntityKind, Envelope, Effector, Payload, Sensors, Stimulus,
//!             StimulusKind};
//!
//! /// This application's bodies: scenes as text, orders as verbs, reports as sentences.
//! #[derive(Clone, Debug, PartialEq)]
//! enum Chat {}
//! impl Payload for Chat {
//!     type Shape = String;
//!     type Order = String;
//!     type Report = String;
//! }
//!
//! /// Answers every text with a report.
//! struct Echo;
//! impl Entity<Chat> for Echo {
//!     fn name(&self) -> &str { "echo" }
//!     fn kind(&self) -> EntityKind { EntityKind::InvisibleService }
//!     fn sensors(&self) -> Sensors { Sensors::of(&[StimulusKind::Text]) }
//!     fn on_stimulus(&mut self, envelope: &Envelope<Chat>, effector: &mut Effector<Chat>) {
//!         if let Stimulus::Text { body, .. } = &envelope.stimulus {
//!             effector.send(envelope.from, Stimulus::Report(format!("heard {body}")));
//!         }
//!     }
//! }
//!
//! let mut bus = Bus::<Chat>::in_process();
//! let echo = bus.add(Echo).unwrap();
//! let port = bus.port("user", EntityKind::Avatar, Sensors::of(&[StimulusKind::Report])).unwrap();
//! port.send(echo, Stimulus::Text { from: "ana".into(), body: "hello".into() }).unwrap();
//! bus.run_until_quiet(10);
//! let reply = port.try_recv().unwrap();
//! assert_eq!(reply.from, echo);
//! assert_eq!(reply.stimulus, Stimulus::Report("heard hello".into()));
//! ```

mod bus;
mod effector;
mod entity;
mod envelope;
mod error;
mod sensor;
mod stimulus;
mod transport;

#[cfg(feature = "nats")]
pub mod nats;

pub use bus::{Bus, Port};
pub use effector::{Effector, Emission};
pub use entity::{Activity, Entity, EntityKind};
pub use envelope::{EntityId, Envelope, Timestamp};
pub use error::TransportError;
pub use sensor::Sensors;
pub use stimulus::{Body, Payload, Pose, Presence, Stimulus, StimulusKind};
pub use transport::{InProcess, Inbox, Registration, Transport};
