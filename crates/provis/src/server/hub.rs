//! The hub: the one authoritative [`Session`] and the joined connections. Every change
//! goes through it under one lock, so every client sees the same events in the same
//! order, and the events an order causes reach its sender before its `accepted`.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, Weak};
use std::time::{Duration, Instant};

use crate::lighting::{LightingStatus, Port, Stimulus};
use crate::protocol::{encode_server, ServerMessage};
use crate::session::{
    Accepted, ErrorCode, Event, EventBody, LeaveReason, Millis, Order, Reject, Session, UserId,
};
use crate::store::{ProjectId, Store};
use tokio::sync::{mpsc, Notify};

/// Messages queued for one connection before it counts as too slow and is dropped.
pub(crate) const OUTBOX_CAPACITY: usize = 4096;

/// What a connection's writer sends.
#[derive(Debug)]
pub(crate) enum Outgoing {
    /// A text frame (an encoded server message).
    Text(Arc<str>),
    /// Close the connection (after an error that ends it, or a kick).
    Close,
}

/// One joined connection.
pub(crate) struct Client {
    pub user: UserId,
    pub tx: mpsc::Sender<Outgoing>,
    /// Wakes the connection's reader when the hub drops it (too slow, kicked).
    pub dropped: Arc<Notify>,
}

/// The store of a durable session: where its accepted orders go.
pub(crate) struct Durable {
    pub store: Store,
    pub project: ProjectId,
    pub name: String,
    /// Set when a failed write could not even be rolled back from the store: the session
    /// then refuses every order the store would keep.
    pub broken: Option<String>,
}

/// The session and its audience.
pub(crate) struct Hub {
    pub session: Session,
    clients: HashMap<u64, Client>,
    clock: Instant,
    shapes: Port,
    lighting: Option<LightingStatus>,
    pub durable: Option<Durable>,
}

/// Locks the hub, even if a handler panicked while holding it (the session's state is
/// changed transactionally, so it is consistent).
pub(crate) fn lock(hub: &Mutex<Hub>) -> std::sync::MutexGuard<'_, Hub> {
    hub.lock().unwrap_or_else(|e| e.into_inner())
}

impl Hub {
    pub fn new(session: Session, shapes: Port, clock: Instant) -> Hub {
        Hub {
            session,
            clients: HashMap::new(),
            clock,
            shapes,
            lighting: None,
            durable: None,
        }
    }

    /// Takes one order from a joined user: the session checks and applies it; what the
    /// store keeps is committed to disk; then its events are broadcast (before the caller
    /// sends `accepted`). When the store fails, the session goes back to what is stored
    /// and the order is refused (`unavailable`): nothing accepted is ever lost, and nothing
    /// unstored is ever announced.
    pub fn order(&mut self, user: UserId, order: Order) -> Result<Accepted, Reject> {
        if order.is_durable() {
            if let Some(reason) = self.durable.as_ref().and_then(|d| d.broken.clone()) {
                return Err(Reject::new(ErrorCode::Unavailable, reason));
            }
        }
        let now = self.now();
        let accepted = self.session.submit(user, order, now)?;
        if let Err(reason) = self.persist(&accepted.events) {
            let events = self.roll_back(now);
            self.broadcast(&events, None);
            return Err(Reject::new(
                ErrorCode::Unavailable,
                format!("the order could not be stored, so it is not applied: {reason}"),
            ));
        }
        self.broadcast(&accepted.events, None);
        Ok(accepted)
    }

    /// Commits the durable events of an accepted order.
    fn persist(&mut self, events: &[Event]) -> Result<(), String> {
        let Some(d) = self.durable.as_mut() else {
            return Ok(());
        };
        let session = &self.session;
        let name = |u: UserId| {
            session
                .avatar(u)
                .map_or_else(|| u.to_string(), |a| a.name.clone())
        };
        d.store
            .record(d.project, events, name, session.scene())
            .map_err(|e| e.to_string())
    }

    /// After a failed write: the session's scene and chat go back to the store's.
    fn roll_back(&mut self, now: Millis) -> Vec<Event> {
        let Some(d) = self.durable.as_mut() else {
            return Vec::new();
        };
        let chat_history = self.session.config().chat_history;
        match d.store.load(&d.name, chat_history) {
            Ok(loaded) => {
                let chat = loaded.chat.into_iter().map(|c| (c.author, c.text));
                self.session.restore(loaded.scene, chat, now)
            }
            Err(e) => {
                let reason = format!("the store failed and cannot be read back ({e}): changes are refused until the server restarts");
                eprintln!("provis serve: {reason}");
                d.broken = Some(reason);
                Vec::new()
            }
        }
    }

    /// Now on the session clock.
    pub fn now(&self) -> Millis {
        Millis(self.clock.elapsed().as_millis() as u64)
    }

    /// The latest lighting status.
    pub fn lighting(&self) -> Option<&LightingStatus> {
        self.lighting.as_ref()
    }

    /// Registers a joined connection (after its `welcome` was queued).
    pub fn register(&mut self, connection: u64, client: Client) {
        self.clients.insert(connection, client);
    }

    /// Forgets a connection; returns its user, if it had joined.
    pub fn unregister(&mut self, connection: u64) -> Option<UserId> {
        self.clients.remove(&connection).map(|c| c.user)
    }

    /// Queues a message for every joined connection except `except`.
    pub fn send_all(&mut self, message: &ServerMessage, except: Option<u64>) {
        let text: Arc<str> = encode_server(message).into();
        let mut slow = Vec::new();
        for (id, c) in &self.clients {
            if Some(*id) == except {
                continue;
            }
            if c.tx.try_send(Outgoing::Text(text.clone())).is_err() {
                slow.push(*id);
            }
        }
        for id in slow {
            // Too slow (or gone): drop it; its reader ends the connection and leaves.
            if let Some(c) = self.clients.remove(&id) {
                c.dropped.notify_one();
            }
        }
    }

    /// Broadcasts events (to every joined connection but `except`), forwards scene changes
    /// to the shape sensors on the bus, and ends the connections of kicked users.
    pub fn broadcast(&mut self, events: &[Event], except: Option<u64>) {
        for event in events {
            self.send_all(
                &ServerMessage::Event {
                    event: event.clone(),
                },
                except,
            );
            if let Some(shape) = event.shape_stimulus() {
                // A bus that has stopped only means the server is stopping.
                let _ = self.shapes.emit(shape);
            }
            if let Some(presence) = event.presence_stimulus() {
                let _ = self.shapes.emit(presence);
            }
            if let EventBody::Left {
                user,
                reason: LeaveReason::Kicked,
            } = &event.body
            {
                let gone: Vec<u64> = self
                    .clients
                    .iter()
                    .filter(|(_, c)| c.user == *user)
                    .map(|(id, _)| *id)
                    .collect();
                for id in gone {
                    if let Some(c) = self.clients.remove(&id) {
                        let _ = c.tx.try_send(Outgoing::Close);
                        c.dropped.notify_one();
                    }
                }
            }
        }
    }

    /// A connection closed: its user leaves (their leases end).
    pub fn disconnect(&mut self, connection: u64) {
        if let Some(user) = self.unregister(connection) {
            let now = self.now();
            let events = self.session.leave(user, now);
            self.broadcast(&events, None);
        }
    }

    /// A lighting solution arrived: its textures' new versions, then the status.
    fn lit(&mut self, textures: Vec<NewVersion>, status: LightingStatus) {
        let now = self.now();
        let mut events = Vec::new();
        for NewVersion { name, version } in textures {
            events.extend(self.session.record_texture(
                &name,
                version,
                Some(status.scene_revision),
                now,
            ));
        }
        self.broadcast(&events, None);
        self.send_all(
            &ServerMessage::Lighting {
                status: status.clone(),
            },
            None,
        );
        self.lighting = Some(status);
    }
}

/// A new version of a texture, as the lighting entity's texture stimulus names it.
struct NewVersion {
    name: String,
    version: u64,
}

/// Announces lapsed leases.
pub(crate) fn tick(hub: &Mutex<Hub>) {
    let mut hub = lock(hub);
    let now = hub.now();
    let events = hub.session.tick(now);
    if !events.is_empty() {
        hub.broadcast(&events, None);
    }
}

/// The session's shape-effector side: a thread that takes the lighting entity's texture
/// and status stimuli from the bus. Texture stimuli are held until the status that
/// follows them (same sender, so in order) says which scene revision they light. Ends
/// when the hub is gone.
pub(crate) fn spawn_sensor(hub: Arc<Mutex<Hub>>, port: Port) {
    let hub: Weak<Mutex<Hub>> = Arc::downgrade(&hub);
    let spawned = std::thread::Builder::new()
        .name("session-sensor".into())
        .spawn(move || {
            let mut textures = Vec::new();
            loop {
                let Some(envelope) = port.recv_timeout(Duration::from_millis(250)) else {
                    if hub.strong_count() == 0 {
                        return;
                    }
                    continue;
                };
                match &envelope.stimulus {
                    Stimulus::Texture { name, version } => textures.push(NewVersion {
                        name: name.clone(),
                        version: *version,
                    }),
                    Stimulus::Report(status) => {
                        let Some(hub) = hub.upgrade() else {
                            return;
                        };
                        lock(&hub).lit(std::mem::take(&mut textures), status.clone());
                    }
                    _ => {}
                }
            }
        });
    if let Err(e) = spawned {
        eprintln!("provis serve: cannot start the session's sensor: {e}");
    }
}
