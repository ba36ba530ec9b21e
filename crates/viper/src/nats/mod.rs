//! # The NATS transport (feature `nats`)
//!
//! [`Nats`] carries a project's envelopes through a NATS server (`nats-server -js`), so
//! the entities of one project may live in several processes on several machines and still
//! see each other as on one [`crate::InProcess`] bus. Each process opens one connection
//! (`Nats::connect(url, project)`) and attaches its entities and ports to it as usual:
//! `Bus::with_transport(Arc::new(nats))`. No entity changes.
//!
//! ## Layout on the server ([`subject`])
//!
//! | what | where |
//! | --- | --- |
//! | broadcasts of kind *k* | subject `provis.<project>.b.<k>` (`shape`, `order`, `texture`, `text`, `presence`, `report`) |
//! | envelopes addressed to entity *n* | subject `provis.<project>.e.<n>` |
//! | the entity directory | JetStream key-value bucket `provis_<project>_entities`: key `n.<escaped name>` → `{id, kind, sensors}`; key `id`, whose revisions are the ids |
//!
//! An entity subscribes to the broadcast subject of each kind its sensors accept and to its
//! own subject, so a process receives only what its entities perceive, and a broadcast is
//! published once whatever the number of receivers. Everything of a project is under
//! `provis.<project>.` and `provis_<project>_`: projects are isolated, and the parts of a
//! cluster to come (work queues, leases, the object store of solutions) take their own
//! names under the same prefixes on the same JetStream-enabled server.
//!
//! Project leases — one worker per project at a time, renewed while it works, lapsing when
//! it is killed — are in [`lease`]: a deployment-wide bucket (`provis_leases`), since workers
//! take projects across projects.
//!
//! ## Encoding
//!
//! An envelope is encoded once, as JSON (`serde_json`), and the same bytes are published to
//! however many receivers. JSON rather than a compact binary format (`postcard`,
//! `bincode`) because the application's bodies use serde features that those formats cannot
//! read back — Provis's bodies are internally tagged enums (`#[serde(tag = …)]`), and
//! bodies may hold `serde_json::Value`s (the tests' orders do); both need a self-describing
//! format — and because the traffic stays readable with `nats sub 'provis.<project>.>'`.
//! The big stimuli are VRML text anyway.
//! A message that does not decode as an envelope is counted ([`NatsStats::malformed`]),
//! logged and dropped; it never panics the receiver.
//!
//! ## Ids and names
//!
//! An id is the revision of a `put` on the directory's `id` key: the bucket's stream
//! sequence, unique on the server and never reused. A name is claimed with a key-value
//! `create`, which only one caller wins: a name held in another process is
//! [`TransportError::NameTaken`]; [`Transport::lookup`] asks the directory, so it sees every
//! process's entities. Detaching unsubscribes, then deletes the name (expecting the
//! claim's revision); each transport watches the directory, so an addressed envelope to an
//! entity that has left, from any process, is [`TransportError::UnknownEntity`] (an id
//! never seen at all is published, and nobody receives it — as over any network).
//!
//! ## What is guaranteed (the [`Transport`] contract, across processes)
//!
//! - **Routing.** A broadcast reaches every entity of the project, in any process, whose
//!   sensors accept its kind, except its sender; an addressed envelope only its addressee,
//!   and only through its sensors. Each receiving entity filters on the envelope too (kind,
//!   addressee, sender), so a stray message on a subject is not perceived.
//! - **Order per sender.** One process publishes through one connection, in call order (a
//!   single writer task drains the outgoing queue); the server delivers one connection's
//!   messages to a subscriber connection in that order, whatever the subjects; the
//!   receiver merges an entity's subscriptions back into per-sender order (see
//!   `receiver.rs`: everything waiting is taken in passes until one finds nothing, and
//!   delivered sorted by sender and sequence).
//! - **No loss, no duplicates, while connected.** Each subject is subscribed once per
//!   entity, so nothing is delivered twice. Core NATS drops messages for slow consumers; here
//!   a receiver never is one: each subscription's messages are moved at once into the
//!   entity's unbounded inbox (as in-process), the client buffers up to
//!   [`NatsOptions::subscription_capacity`] messages per subscription meanwhile, and the
//!   server allows 64 MB pending per connection. Should a drop still happen, it is counted
//!   ([`NatsStats::slow_consumer_events`]) and logged, never silent.
//! - **Across a disconnection**, core NATS is at most once: envelopes in flight when the
//!   connection broke, or published by another process before this one has subscribed
//!   again, are lost. The client reconnects by itself (at once, then backing off up to
//!   [`NatsOptions::max_reconnect_delay`]), subscriptions are restored, the directory
//!   (JetStream, on disk) survives a server restart, and publishing works again. Meanwhile
//!   `publish` fails at once with [`TransportError::Unreachable`] rather than queueing into
//!   the void: an `Ok` means the envelope was queued on a live connection. What must
//!   survive a failure (the session's revisions, solutions) belongs in JetStream streams and
//!   the object store, which the next parts of #26 build on this transport.
//! - **Back-pressure.** `publish` encodes, then queues for the writer
//!   ([`NatsOptions::outgoing_capacity`]); when the queue stays full for
//!   [`NatsOptions::publish_timeout`] it fails with [`TransportError::Unreachable`]. An
//!   envelope over the server's `max_payload` (1 MB by default) is
//!   [`TransportError::Unsendable`]. Operations that wait for the server (connect, attach,
//!   detach, lookup) fail after [`NatsOptions::operation_timeout`]. Nothing blocks forever.
//!
//! ## Threads
//!
//! viper's core is synchronous, so the transport owns a small tokio runtime (one worker
//! thread, `viper-nats`) for the client, the writer, the directory watch and one receiving
//! task per attached entity. The [`Transport`] methods may be called from any thread,
//! inside another tokio runtime too (they hand their work to the transport's runtime and
//! wait on a plain channel; `attach`, `detach` and `lookup` wait for a round trip to the
//! server, `publish` does not) — but not from a task on the transport's own runtime
//! ([`Nats::runtime`]), where waiting would block the thread that must answer: there they
//! fail with [`TransportError::Closed`].
//!
//! ## Not (yet) here
//!
//! - Request/reply helpers: an entity answers by sending to `envelope.from`, which works
//!   unchanged over NATS; a `request` with a timeout would need a correlation field in
//!   [`crate::Envelope`] (the request's sequence), which is a format change of its own.
//! - A crashed process's names stay claimed (no lease on directory entries yet); so does a
//!   name whose claim reached the server just as `attach` timed out.
//! - [`Transport::lookup`] returns an `Option`: while the server is unreachable it is
//!   `None` (and logged), as for an unknown name.
//!
//! [`Transport`]: crate::Transport
//! [`Transport::lookup`]: crate::Transport::lookup

mod directory;
pub mod lease;
mod options;
mod receiver;
pub mod subject;
pub mod testing;

use std::collections::HashMap;
use std::future::Future;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use async_nats::connection::State;
use async_nats::jetstream::kv;
use bytes::Bytes;
use tokio::runtime::{Handle, Runtime};
use tokio::sync::{mpsc, oneshot};
use tokio::task::JoinHandle;

pub use options::NatsOptions;

use crate::envelope::{EntityId, Envelope};
use crate::error::TransportError;
use crate::stimulus::Payload;
use crate::transport::{Inbox, Registration, Transport};
use directory::{Departures, Record};

/// The name of the transport's runtime thread.
const RUNTIME_THREAD: &str = "viper-nats";

/// Why [`Nats::connect`] failed.
#[derive(Debug, thiserror::Error, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum ConnectError {
    /// The project name cannot name subjects and buckets ([`subject::is_valid_project`]).
    #[error("'{0}' is not a valid project name on NATS (1 to 64 of A-Z a-z 0-9 _ -)")]
    InvalidProject(String),
    /// The transport's runtime could not start.
    #[error("cannot start the NATS transport's runtime: {0}")]
    Runtime(String),
    /// The server could not be reached.
    #[error("{0}")]
    Unreachable(String),
    /// The server answered but its JetStream (needed for the directory) did not.
    #[error("{0}")]
    JetStream(String),
}

/// What a [`Nats`] transport has done so far ([`Nats::stats`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NatsStats {
    /// Envelopes accepted by `publish`.
    pub published: u64,
    /// Envelopes delivered into this process's inboxes.
    pub delivered: u64,
    /// Messages on the project's subjects that were not envelopes, dropped.
    pub malformed: u64,
    /// Times the client dropped messages because a subscription's buffer was full.
    pub slow_consumer_events: u64,
    /// Envelopes accepted by `publish` that the client then failed to write.
    pub failed_writes: u64,
    /// Times the connection was lost (each followed by reconnection attempts).
    pub disconnects: u64,
}

#[derive(Default)]
struct Counters {
    published: AtomicU64,
    delivered: AtomicU64,
    malformed: AtomicU64,
    slow_consumer: AtomicU64,
    failed_writes: AtomicU64,
    disconnects: AtomicU64,
    /// Set while disconnected: the client's errors then are its reconnection attempts.
    away: std::sync::atomic::AtomicBool,
}

impl Counters {
    fn event(&self, event: async_nats::Event) {
        use async_nats::Event;
        match event {
            Event::Disconnected => {
                self.disconnects.fetch_add(1, Ordering::Relaxed);
                self.away.store(true, Ordering::Relaxed);
                eprintln!("viper: nats: disconnected from the server; reconnecting");
            }
            Event::Connected => {
                if self.away.swap(false, Ordering::Relaxed) {
                    eprintln!("viper: nats: reconnected");
                }
            }
            Event::ClientError(_) if self.away.load(Ordering::Relaxed) => {}
            Event::SlowConsumer(sid) => {
                self.slow_consumer.fetch_add(1, Ordering::Relaxed);
                eprintln!("viper: nats: subscription {sid} is full: the client dropped a message");
            }
            other => eprintln!("viper: nats: {other}"),
        }
    }
}

/// One attached entity of this process.
struct Local {
    name: String,
    /// The revision of its name's claim in the directory.
    revision: u64,
    stop: oneshot::Sender<()>,
    task: JoinHandle<()>,
}

/// An encoded envelope on its way to the connection.
struct Outgoing {
    subject: String,
    payload: Bytes,
}

/// The NATS transport: one connection to a NATS server for one project (see the
/// [module docs](self) for subjects, encoding and guarantees). Share it between buses and
/// ports of a process with an `Arc`; dropping the last handle detaches what is still
/// attached and closes the connection.
pub struct Nats {
    runtime: Option<Runtime>,
    handle: Handle,
    client: async_nats::Client,
    store: kv::Store,
    project: String,
    options: NatsOptions,
    departures: Arc<Departures>,
    locals: Mutex<HashMap<EntityId, Local>>,
    outgoing: mpsc::Sender<Outgoing>,
    background: Vec<JoinHandle<()>>,
    counters: Arc<Counters>,
}

/// Runs `future` on `handle` and waits for it on this thread, at most `timeout`; `None`
/// when it did not finish in time (or the runtime is gone). Works on any thread, inside
/// another runtime too, unlike `Handle::block_on`.
fn wait<R: Send + 'static>(
    handle: &Handle,
    timeout: Duration,
    future: impl Future<Output = R> + Send + 'static,
) -> Option<R> {
    let (tx, rx) = std::sync::mpsc::sync_channel(1);
    handle.spawn(async move {
        if let Ok(result) = tokio::time::timeout(timeout, future).await {
            let _ = tx.send(result);
        }
    });
    rx.recv().ok()
}

/// Drains the outgoing queue into the connection, in order.
async fn write(
    client: async_nats::Client,
    mut queue: mpsc::Receiver<Outgoing>,
    counters: Arc<Counters>,
) {
    while let Some(out) = queue.recv().await {
        if let Err(e) = client.publish(out.subject.clone(), out.payload).await {
            counters.failed_writes.fetch_add(1, Ordering::Relaxed);
            eprintln!(
                "viper: nats: could not write an envelope to {}: {e}",
                out.subject
            );
        }
    }
}

fn reconnect_delay(attempts: usize, max: Duration) -> Duration {
    if attempts <= 1 {
        return Duration::ZERO;
    }
    let exponent = u32::try_from(attempts - 2).unwrap_or(u32::MAX).min(16);
    Duration::from_millis(50u64 << exponent).min(max)
}

impl Nats {
    /// Connects to the server at `url` (`nats://host:4222`, user and password in the URL if
    /// the server wants them) for `project`, with [`NatsOptions::default`].
    pub fn connect(url: &str, project: &str) -> Result<Nats, ConnectError> {
        Nats::connect_with(url, project, NatsOptions::default())
    }

    /// Connects with the given options.
    pub fn connect_with(
        url: &str,
        project: &str,
        options: NatsOptions,
    ) -> Result<Nats, ConnectError> {
        if !subject::is_valid_project(project) {
            return Err(ConnectError::InvalidProject(project.to_string()));
        }
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name(RUNTIME_THREAD)
            .enable_all()
            .build()
            .map_err(|e| ConnectError::Runtime(e.to_string()))?;
        let handle = runtime.handle().clone();
        let counters = Arc::new(Counters::default());
        let events = counters.clone();
        let max_delay = options.max_reconnect_delay;
        let connect_options = async_nats::ConnectOptions::new()
            .name(&options.client_name)
            .connection_timeout(options.operation_timeout)
            .subscription_capacity(options.subscription_capacity)
            .max_reconnects(None)
            .reconnect_delay_callback(move |attempts| reconnect_delay(attempts, max_delay))
            .event_callback(move |event| {
                let events = events.clone();
                async move { events.event(event) }
            });
        let (address, bucket_project) = (url.to_string(), project.to_string());
        let connected = wait(&handle, options.operation_timeout * 2, async move {
            let client = async_nats::connect_with_options(address.as_str(), connect_options)
                .await
                .map_err(|e| {
                    ConnectError::Unreachable(format!("cannot connect to {address}: {e}"))
                })?;
            let jetstream = async_nats::jetstream::new(client.clone());
            let store = directory::open(&jetstream, &bucket_project)
                .await
                .map_err(|e| {
                    ConnectError::JetStream(format!("{e} (is JetStream on? nats-server -js)"))
                })?;
            Ok::<_, ConnectError>((client, store))
        });
        let (client, store) = connected.unwrap_or_else(|| {
            Err(ConnectError::Unreachable(format!(
                "no answer from {url} within {:?}",
                options.operation_timeout * 2
            )))
        })?;
        let departures = Arc::new(Departures::default());
        let (outgoing, queue) = mpsc::channel(options.outgoing_capacity.max(1));
        let background = vec![
            handle.spawn(directory::watch(store.clone(), departures.clone())),
            handle.spawn(write(client.clone(), queue, counters.clone())),
        ];
        Ok(Nats {
            runtime: Some(runtime),
            handle,
            client,
            store,
            project: project.to_string(),
            options,
            departures,
            locals: Mutex::new(HashMap::new()),
            outgoing,
            background,
            counters,
        })
    }

    /// The project this transport carries.
    pub fn project(&self) -> &str {
        &self.project
    }

    /// True while the connection to the server is up.
    pub fn is_connected(&self) -> bool {
        self.client.connection_state() == State::Connected
    }

    /// What the transport has done so far.
    pub fn stats(&self) -> NatsStats {
        let c = &self.counters;
        NatsStats {
            published: c.published.load(Ordering::Relaxed),
            delivered: c.delivered.load(Ordering::Relaxed),
            malformed: c.malformed.load(Ordering::Relaxed),
            slow_consumer_events: c.slow_consumer.load(Ordering::Relaxed),
            failed_writes: c.failed_writes.load(Ordering::Relaxed),
            disconnects: c.disconnects.load(Ordering::Relaxed),
        }
    }

    /// The connection, for what else a process puts on the server (JetStream streams,
    /// key-value buckets, the object store: `async_nats::jetstream::new(client)`).
    pub fn client(&self) -> &async_nats::Client {
        &self.client
    }

    /// The transport's runtime, to run async work with [`Nats::client`] on it.
    pub fn runtime(&self) -> &Handle {
        &self.handle
    }

    fn locals(&self) -> std::sync::MutexGuard<'_, HashMap<EntityId, Local>> {
        // Every update is a single insert or remove: a poisoned lock is still consistent.
        self.locals.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Waits for `future` on the runtime, at most the operation timeout.
    fn wait<T: Send + 'static>(
        &self,
        what: &str,
        future: impl Future<Output = Result<T, TransportError>> + Send + 'static,
    ) -> Result<T, TransportError> {
        if !self.is_connected() {
            return Err(TransportError::Unreachable(format!(
                "{what}: not connected to the NATS server"
            )));
        }
        if std::thread::current().name() == Some(RUNTIME_THREAD) {
            // Waiting here would block the very thread that must answer.
            return Err(TransportError::Closed(format!(
                "{what}: called from a task on a NATS transport's runtime; call it from \
                 another thread (or spawn_blocking)"
            )));
        }
        let timeout = self.options.operation_timeout;
        wait(&self.handle, timeout, future).unwrap_or_else(|| {
            Err(TransportError::Unreachable(format!(
                "{what}: no answer from the NATS server within {timeout:?}"
            )))
        })
    }

    fn detach_local(&self, id: EntityId) {
        let Some(local) = self.locals().remove(&id) else {
            return;
        };
        self.departures.left(id);
        let Local {
            name,
            revision,
            stop,
            task,
        } = local;
        let _ = stop.send(());
        if !self.is_connected() {
            // Nothing to wait for: free the name once the server is back.
            self.handle.spawn(directory::release_eventually(
                self.store.clone(),
                name,
                revision,
            ));
            return;
        }
        let (store, key) = (self.store.clone(), name.clone());
        let released = wait(&self.handle, self.options.operation_timeout, async move {
            // The receiving task unsubscribes, then drops the inbox's sender.
            let _ = task.await;
            directory::release(&store, &key, revision).await
        });
        if released != Some(true) {
            eprintln!("viper: nats: cannot free the name '{name}' now; retrying in the background");
            self.handle.spawn(directory::release_eventually(
                self.store.clone(),
                name,
                revision,
            ));
        }
    }
}

impl<P: Payload> Transport<P> for Nats {
    fn attach(&self, registration: Registration) -> Result<(EntityId, Inbox<P>), TransportError> {
        let (tx, inbox) = Inbox::channel();
        let (stop, stopped) = oneshot::channel();
        let (client, store, project) = (
            self.client.clone(),
            self.store.clone(),
            self.project.clone(),
        );
        let counters = self.counters.clone();
        let name = registration.name.clone();
        let (id, revision, task) = self.wait("attach", async move {
            let id = directory::allocate(&store).await?;
            let subjects: Vec<String> = registration
                .sensors
                .kinds()
                .map(|kind| subject::broadcast(&project, kind))
                .chain(std::iter::once(subject::entity(&project, id)))
                .collect();
            let mut subscriptions = Vec::with_capacity(subjects.len());
            for s in subjects {
                let subscription = client.subscribe(s.clone()).await.map_err(|e| {
                    TransportError::Unreachable(format!("cannot subscribe to {s}: {e}"))
                })?;
                subscriptions.push(subscription);
            }
            // Once a flush returns the server has the subscriptions: what is published from
            // now on, by any process, reaches the entity.
            client
                .flush()
                .await
                .map_err(|e| TransportError::Unreachable(format!("flush: {e}")))?;
            let record = Record {
                id,
                kind: registration.kind,
                sensors: registration.sensors,
            };
            let revision = match directory::claim(&store, &registration.name, &record).await {
                Ok(revision) => revision,
                Err(e) => {
                    for mut subscription in subscriptions {
                        let _ = subscription.unsubscribe().await;
                    }
                    return Err(e);
                }
            };
            let me = receiver::Receiver::new(id, registration.sensors, &project);
            let task = tokio::spawn(receiver::run::<P>(me, subscriptions, tx, stopped, counters));
            Ok((id, revision, task))
        })?;
        self.locals().insert(
            id,
            Local {
                name,
                revision,
                stop,
                task,
            },
        );
        Ok((id, inbox))
    }

    fn detach(&self, id: EntityId) {
        self.detach_local(id);
    }

    fn publish(&self, envelope: Arc<Envelope<P>>) -> Result<(), TransportError> {
        if !self.locals().contains_key(&envelope.from) {
            return Err(TransportError::NotAttached(envelope.from));
        }
        let subject = match envelope.to {
            Some(to) if self.departures.has_left(to) => {
                return Err(TransportError::UnknownEntity(to));
            }
            Some(to) => subject::entity(&self.project, to),
            None => subject::broadcast(&self.project, envelope.stimulus.kind()),
        };
        let payload = serde_json::to_vec(&*envelope)
            .map_err(|e| TransportError::Unsendable(format!("cannot encode the envelope: {e}")))?;
        let max = self.client.server_info().max_payload;
        if max > 0 && payload.len() > max {
            return Err(TransportError::Unsendable(format!(
                "an envelope of {} bytes is over the server's max_payload ({max} bytes)",
                payload.len()
            )));
        }
        if !self.is_connected() {
            return Err(TransportError::Unreachable(
                "not connected to the NATS server (reconnecting)".into(),
            ));
        }
        let mut out = Outgoing {
            subject,
            payload: payload.into(),
        };
        let deadline = Instant::now() + self.options.publish_timeout;
        loop {
            match self.outgoing.try_send(out) {
                Ok(()) => {
                    self.counters.published.fetch_add(1, Ordering::Relaxed);
                    return Ok(());
                }
                Err(mpsc::error::TrySendError::Closed(_)) => {
                    return Err(TransportError::Closed("the NATS writer has stopped".into()));
                }
                Err(mpsc::error::TrySendError::Full(back)) => {
                    if Instant::now() >= deadline {
                        return Err(TransportError::Unreachable(format!(
                            "the NATS connection took no envelope for {:?} ({} queued)",
                            self.options.publish_timeout, self.options.outgoing_capacity
                        )));
                    }
                    out = back;
                    std::thread::sleep(Duration::from_millis(1));
                }
            }
        }
    }

    fn lookup(&self, name: &str) -> Option<EntityId> {
        let (store, key) = (self.store.clone(), name.to_string());
        match self.wait(
            "lookup",
            async move { directory::lookup(&store, &key).await },
        ) {
            Ok(record) => record.map(|r| r.id),
            Err(e) => {
                eprintln!("viper: nats: lookup of '{name}' failed: {e}");
                None
            }
        }
    }
}

impl Drop for Nats {
    fn drop(&mut self) {
        let ids: Vec<EntityId> = self.locals().keys().copied().collect();
        for id in ids {
            self.detach_local(id);
        }
        // Let the writer pass on what was published, then stop the background tasks on
        // the runtime (their subscriptions unsubscribe there) and the runtime itself.
        let deadline = Instant::now() + Duration::from_secs(2);
        while self.outgoing.capacity() < self.outgoing.max_capacity() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(1));
        }
        let client = self.client.clone();
        let connected = self.is_connected();
        let background = std::mem::take(&mut self.background);
        let _ = wait(&self.handle, Duration::from_secs(2), async move {
            if connected {
                let _ = client.flush().await;
            }
            for task in background {
                task.abort();
                let _ = task.await;
            }
        });
        if let Some(runtime) = self.runtime.take() {
            runtime.shutdown_background();
        }
    }
}
