//! The bus: registers entities, runs them (stepped or as actors) and routes what they emit
//! through a [`Transport`].

use std::sync::mpsc::TryRecvError;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use crate::effector::Effector;
use crate::entity::{Activity, Entity, EntityKind};
use crate::envelope::{EntityId, Envelope, Timestamp};
use crate::error::TransportError;
use crate::sensor::Sensors;
use crate::stimulus::{Payload, Stimulus};
use crate::transport::{InProcess, Inbox, Registration, Transport};

/// Numbers and publishes one sender's envelopes.
struct Outbox<P: Payload> {
    id: EntityId,
    sequence: u64,
    transport: Arc<dyn Transport<P>>,
}

impl<P: Payload> Outbox<P> {
    fn publish(
        &mut self,
        to: Option<EntityId>,
        stimulus: Stimulus<P>,
    ) -> Result<u64, TransportError> {
        self.sequence += 1;
        let envelope = Envelope {
            from: self.id,
            to,
            sequence: self.sequence,
            timestamp: Timestamp::now(),
            stimulus,
        };
        self.transport.publish(Arc::new(envelope))?;
        Ok(self.sequence)
    }

    /// Publishes what an entity's behaviour emitted. An addressee that has left is not an
    /// error of the emitting entity: the stimulus is dropped, as over a network.
    fn flush(&mut self, effector: &mut Effector<P>) {
        for emission in effector.take() {
            let _ = self.publish(emission.to, emission.stimulus);
        }
    }
}

/// An entity stepped by the caller.
struct Stepped<P: Payload> {
    entity: Box<dyn Entity<P>>,
    inbox: Inbox<P>,
    outbox: Outbox<P>,
    effector: Effector<P>,
}

/// An entity running on its own thread.
struct Actor {
    id: EntityId,
    thread: Option<JoinHandle<()>>,
}

/// The entity/stimulus bus, for stimuli with payloads `P`. Dropping it detaches every
/// entity it registered and joins the actor threads (each finishes the stimulus or idle
/// slice in hand, then stops).
pub struct Bus<P: Payload> {
    transport: Arc<dyn Transport<P>>,
    stepped: Vec<Stepped<P>>,
    actors: Vec<Actor>,
}

impl<P: Payload> Bus<P> {
    /// A bus on a fresh [`InProcess`] transport.
    pub fn in_process() -> Bus<P> {
        Bus::with_transport(Arc::new(InProcess::new()))
    }

    /// A bus on the given transport (several buses, in one process or several, may share a
    /// transport: their entities see each other).
    pub fn with_transport(transport: Arc<dyn Transport<P>>) -> Bus<P> {
        Bus {
            transport,
            stepped: Vec::new(),
            actors: Vec::new(),
        }
    }

    /// The transport, to attach [`Port`]s from elsewhere.
    pub fn transport(&self) -> Arc<dyn Transport<P>> {
        self.transport.clone()
    }

    /// The entity of this name, if attached.
    pub fn lookup(&self, name: &str) -> Option<EntityId> {
        self.transport.lookup(name)
    }

    fn register(
        &self,
        entity: &dyn Entity<P>,
    ) -> Result<(EntityId, Inbox<P>, Outbox<P>), TransportError> {
        let (id, inbox) = self.transport.attach(Registration {
            name: entity.name().to_string(),
            kind: entity.kind(),
            sensors: entity.sensors(),
        })?;
        let outbox = Outbox {
            id,
            sequence: 0,
            transport: self.transport.clone(),
        };
        Ok((id, inbox, outbox))
    }

    /// Registers an entity to be stepped by [`Bus::step`] on the caller's thread, and runs
    /// its [`Entity::on_start`].
    pub fn add(&mut self, entity: impl Entity<P> + 'static) -> Result<EntityId, TransportError> {
        let mut entity: Box<dyn Entity<P>> = Box::new(entity);
        let (id, inbox, mut outbox) = self.register(entity.as_ref())?;
        let mut effector = Effector::new(id);
        entity.on_start(&mut effector);
        outbox.flush(&mut effector);
        self.stepped.push(Stepped {
            entity,
            inbox,
            outbox,
            effector,
        });
        Ok(id)
    }

    /// Registers an entity and runs it as an actor on a thread of its own, which owns it.
    /// It is attached when this returns, so stimuli sent from then on reach it.
    pub fn spawn(
        &mut self,
        entity: impl Entity<P> + Send + 'static,
    ) -> Result<EntityId, TransportError> {
        let (id, inbox, outbox) = self.register(&entity)?;
        let name = entity.name().to_string();
        let thread = std::thread::Builder::new()
            .name(format!("viper:{name}"))
            .spawn(move || run_actor(entity, inbox, outbox));
        match thread {
            Ok(thread) => {
                self.actors.push(Actor {
                    id,
                    thread: Some(thread),
                });
                Ok(id)
            }
            Err(e) => {
                self.transport.detach(id);
                Err(TransportError::Closed(format!("cannot start {name}: {e}")))
            }
        }
    }

    /// Attaches a [`Port`]: a mailbox and a sender for code outside the entity world.
    pub fn port(
        &self,
        name: &str,
        kind: EntityKind,
        sensors: Sensors,
    ) -> Result<Port<P>, TransportError> {
        Port::attach(
            self.transport.clone(),
            Registration {
                name: name.to_string(),
                kind,
                sensors,
            },
        )
    }

    /// One round over the stepped entities: each handles every stimulus waiting in its
    /// mailbox, then gets an idle slice. Returns how much happened (stimuli handled plus
    /// busy slices); 0 means every stepped entity is quiet.
    pub fn step(&mut self) -> usize {
        let mut work = 0;
        for s in &mut self.stepped {
            while let Ok(envelope) = s.inbox.try_recv() {
                s.entity.on_stimulus(&envelope, &mut s.effector);
                s.outbox.flush(&mut s.effector);
                work += 1;
            }
            if s.entity.on_idle(&mut s.effector) == Activity::Busy {
                work += 1;
            }
            s.outbox.flush(&mut s.effector);
        }
        work
    }

    /// Steps until quiet or `max_rounds` rounds have run; returns the total work done.
    pub fn run_until_quiet(&mut self, max_rounds: usize) -> usize {
        let mut total = 0;
        for _ in 0..max_rounds {
            let work = self.step();
            if work == 0 {
                break;
            }
            total += work;
        }
        total
    }
}

impl<P: Payload> Drop for Bus<P> {
    fn drop(&mut self) {
        for s in &self.stepped {
            self.transport.detach(s.outbox.id);
        }
        for a in &self.actors {
            self.transport.detach(a.id);
        }
        for a in &mut self.actors {
            if let Some(thread) = a.thread.take() {
                // An actor that panicked has already stopped; nothing more to do.
                let _ = thread.join();
            }
        }
    }
}

/// An actor's life: start, then handle stimuli as they come, pending ones always before
/// the next idle slice; stop when the mailbox closes.
fn run_actor<P: Payload>(mut entity: impl Entity<P>, inbox: Inbox<P>, mut outbox: Outbox<P>) {
    let mut effector = Effector::new(outbox.id);
    entity.on_start(&mut effector);
    outbox.flush(&mut effector);
    loop {
        loop {
            match inbox.try_recv() {
                Ok(envelope) => {
                    entity.on_stimulus(&envelope, &mut effector);
                    outbox.flush(&mut effector);
                }
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => return,
            }
        }
        let activity = entity.on_idle(&mut effector);
        outbox.flush(&mut effector);
        if activity == Activity::Wait {
            let Some(envelope) = inbox.recv() else {
                return;
            };
            entity.on_stimulus(&envelope, &mut effector);
            outbox.flush(&mut effector);
        }
    }
}

/// A way onto the bus for code that is not an entity (a WebSocket connection, a test): it
/// has an id, a name, sensors, a mailbox, and numbers what it sends like any entity.
/// Detached when dropped.
pub struct Port<P: Payload> {
    id: EntityId,
    inbox: Inbox<P>,
    outbox: Mutex<Outbox<P>>,
    transport: Arc<dyn Transport<P>>,
}

impl<P: Payload> Port<P> {
    /// Attaches a port to a transport.
    pub fn attach(
        transport: Arc<dyn Transport<P>>,
        registration: Registration,
    ) -> Result<Port<P>, TransportError> {
        let (id, inbox) = transport.attach(registration)?;
        Ok(Port {
            id,
            inbox,
            outbox: Mutex::new(Outbox {
                id,
                sequence: 0,
                transport: transport.clone(),
            }),
            transport,
        })
    }

    /// The port's entity id.
    pub fn id(&self) -> EntityId {
        self.id
    }

    fn publish(&self, to: Option<EntityId>, stimulus: Stimulus<P>) -> Result<u64, TransportError> {
        // Holding the lock while publishing keeps sequence order equal to publish order.
        let mut outbox = self.outbox.lock().unwrap_or_else(|e| e.into_inner());
        outbox.publish(to, stimulus)
    }

    /// Sends a stimulus to one entity; returns its sequence number.
    pub fn send(&self, to: EntityId, stimulus: Stimulus<P>) -> Result<u64, TransportError> {
        self.publish(Some(to), stimulus)
    }

    /// Broadcasts a stimulus; returns its sequence number.
    pub fn emit(&self, stimulus: Stimulus<P>) -> Result<u64, TransportError> {
        self.publish(None, stimulus)
    }

    /// Blocks for the next envelope (`None` once detached).
    pub fn recv(&self) -> Option<Arc<Envelope<P>>> {
        self.inbox.recv()
    }

    /// The next envelope if one is waiting.
    pub fn try_recv(&self) -> Option<Arc<Envelope<P>>> {
        self.inbox.try_recv().ok()
    }

    /// The next envelope, waiting at most `timeout`.
    pub fn recv_timeout(&self, timeout: Duration) -> Option<Arc<Envelope<P>>> {
        self.inbox.recv_timeout(timeout).ok()
    }
}

impl<P: Payload> Drop for Port<P> {
    fn drop(&mut self) {
        self.transport.detach(self.id);
    }
}
