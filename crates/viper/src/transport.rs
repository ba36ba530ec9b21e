//! Transports: how envelopes travel between entities. [`InProcess`] is the embedded
//! default; the networked one (`crate::nats`, feature `nats`: one subject per project and
//! stimulus kind for broadcasts, one per entity for addressed envelopes) implements the
//! same trait.

use std::collections::{BTreeMap, HashMap};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender, TryRecvError};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use crate::entity::EntityKind;
use crate::envelope::{EntityId, Envelope};
use crate::error::TransportError;
use crate::sensor::Sensors;
use crate::stimulus::Payload;

/// What an entity declares when it joins a bus.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Registration {
    /// Unique name on the bus.
    pub name: String,
    /// What it is.
    pub kind: EntityKind,
    /// What it perceives.
    pub sensors: Sensors,
}

/// The receiving end of an entity's mailbox. Envelopes are shared (`Arc`): a broadcast is
/// not copied per receiver. `Sync`, so one thread may send through a [`crate::Port`]
/// while another receives (concurrent receivers take turns).
#[derive(Debug)]
pub struct Inbox<P: Payload>(Mutex<Receiver<Arc<Envelope<P>>>>);

impl<P: Payload> Inbox<P> {
    /// A new mailbox and the sender a transport delivers into.
    pub fn channel() -> (Sender<Arc<Envelope<P>>>, Inbox<P>) {
        let (tx, rx) = mpsc::channel();
        (tx, Inbox(Mutex::new(rx)))
    }

    /// Blocks for the next envelope; `None` once the transport has let go of the mailbox
    /// (the entity was detached, or the bus dropped).
    pub fn recv(&self) -> Option<Arc<Envelope<P>>> {
        self.receiver().recv().ok()
    }

    /// The next envelope if one is waiting.
    pub fn try_recv(&self) -> Result<Arc<Envelope<P>>, TryRecvError> {
        self.receiver().try_recv()
    }

    /// The next envelope, waiting at most `timeout`.
    pub fn recv_timeout(&self, timeout: Duration) -> Result<Arc<Envelope<P>>, RecvTimeoutError> {
        self.receiver().recv_timeout(timeout)
    }

    fn receiver(&self) -> std::sync::MutexGuard<'_, Receiver<Arc<Envelope<P>>>> {
        // Receiving cannot leave the receiver inconsistent: a poisoned lock is usable.
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// Carries envelopes (of stimuli with payloads `P`) between the entities attached to it.
///
/// Contract, for every implementation:
/// - a broadcast (`to: None`) reaches every attached entity whose sensors accept its kind,
///   except its sender; an addressed envelope reaches only its addressee, and only if the
///   addressee's sensors accept the kind;
/// - every receiver sees one sender's envelopes in the order they were published;
/// - nothing published to a live receiver is lost (a network transport: while connected;
///   what is in flight when its connection breaks may be lost, and it then refuses to
///   publish with [`TransportError::Unreachable`] rather than block).
pub trait Transport<P: Payload>: Send + Sync {
    /// Registers an entity and gives it an id and a mailbox.
    fn attach(&self, registration: Registration) -> Result<(EntityId, Inbox<P>), TransportError>;

    /// Unregisters an entity: its mailbox closes (its `recv` returns `None` once drained)
    /// and its name becomes free.
    fn detach(&self, id: EntityId);

    /// Carries one envelope (see the trait's contract).
    fn publish(&self, envelope: Arc<Envelope<P>>) -> Result<(), TransportError>;

    /// The entity of this name, if attached.
    fn lookup(&self, name: &str) -> Option<EntityId>;
}

/// The in-process transport: one unbounded `std::sync::mpsc` channel per entity, routes
/// behind a mutex. Publishing holds the mutex while delivering, so all receivers see all
/// envelopes in one total order (stronger than the per-sender order the trait promises).
/// Sends never block, so an entity publishing while its own mailbox fills cannot deadlock;
/// backpressure, if needed, belongs to the session (which bounds what clients may send).
pub struct InProcess<P: Payload> {
    routes: Mutex<Routes<P>>,
}

struct Routes<P: Payload> {
    next: u64,
    entries: BTreeMap<EntityId, Route<P>>,
    names: HashMap<String, EntityId>,
}

struct Route<P: Payload> {
    name: String,
    sensors: Sensors,
    tx: Sender<Arc<Envelope<P>>>,
}

impl<P: Payload> Default for InProcess<P> {
    fn default() -> Self {
        InProcess {
            routes: Mutex::new(Routes {
                next: 0,
                entries: BTreeMap::new(),
                names: HashMap::new(),
            }),
        }
    }
}

impl<P: Payload> InProcess<P> {
    /// An empty transport.
    pub fn new() -> InProcess<P> {
        InProcess::default()
    }

    fn routes(&self) -> std::sync::MutexGuard<'_, Routes<P>> {
        // A panic while holding the lock cannot leave the routes half-updated (every
        // update is a single insert or remove), so a poisoned lock is still usable.
        self.routes.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl<P: Payload> Transport<P> for InProcess<P> {
    fn attach(&self, registration: Registration) -> Result<(EntityId, Inbox<P>), TransportError> {
        let mut routes = self.routes();
        if routes.names.contains_key(&registration.name) {
            return Err(TransportError::NameTaken(registration.name));
        }
        routes.next += 1;
        let id = EntityId(routes.next);
        let (tx, inbox) = Inbox::channel();
        routes.names.insert(registration.name.clone(), id);
        routes.entries.insert(
            id,
            Route {
                name: registration.name,
                sensors: registration.sensors,
                tx,
            },
        );
        Ok((id, inbox))
    }

    fn detach(&self, id: EntityId) {
        let mut routes = self.routes();
        if let Some(route) = routes.entries.remove(&id) {
            routes.names.remove(&route.name);
        }
    }

    fn publish(&self, envelope: Arc<Envelope<P>>) -> Result<(), TransportError> {
        let mut routes = self.routes();
        if !routes.entries.contains_key(&envelope.from) {
            return Err(TransportError::NotAttached(envelope.from));
        }
        let kind = envelope.stimulus.kind();
        let mut gone = Vec::new();
        match envelope.to {
            Some(to) => {
                let route = routes
                    .entries
                    .get(&to)
                    .ok_or(TransportError::UnknownEntity(to))?;
                if route.sensors.accepts(kind) && route.tx.send(envelope.clone()).is_err() {
                    gone.push(to);
                }
            }
            None => {
                for (&id, route) in &routes.entries {
                    if id != envelope.from
                        && route.sensors.accepts(kind)
                        && route.tx.send(envelope.clone()).is_err()
                    {
                        gone.push(id);
                    }
                }
            }
        }
        // Mailboxes whose receiver was dropped without a detach.
        for id in gone {
            if let Some(route) = routes.entries.remove(&id) {
                routes.names.remove(&route.name);
            }
        }
        Ok(())
    }

    fn lookup(&self, name: &str) -> Option<EntityId> {
        self.routes().names.get(name).copied()
    }
}
