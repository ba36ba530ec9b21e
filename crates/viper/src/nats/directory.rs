//! The entity directory: names, ids and sensors of a project's entities in a JetStream
//! key-value bucket, shared by every process of the project.
//!
//! - An id is the revision of a `put` on the bucket's `id` key: the bucket's stream
//!   sequence, unique on the server and never reused (sequences only grow, even after
//!   deletes), with no read-modify-write round.
//! - A name is claimed by `create` on its key ([`super::subject::name_key`]), which succeeds
//!   for one caller only; another process holding the name makes it [`TransportError::NameTaken`].
//! - Detaching deletes the key, expecting the claim's revision (a late retry never frees a
//!   name someone else has claimed since).
//! - Every transport watches the bucket to learn which ids have left, so an addressed
//!   envelope to an entity that left from another process is [`TransportError::UnknownEntity`]
//!   as it is in-process.

use std::collections::{HashMap, HashSet};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use async_nats::jetstream::kv::{self, Operation};
use bytes::Bytes;
use futures_util::StreamExt;
use serde::{Deserialize, Serialize};

use super::subject;
use crate::entity::EntityKind;
use crate::envelope::EntityId;
use crate::error::TransportError;
use crate::sensor::Sensors;

/// What the directory keeps of an entity, under its name's key (JSON).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub(crate) struct Record {
    pub(crate) id: EntityId,
    pub(crate) kind: EntityKind,
    pub(crate) sensors: Sensors,
}

/// This process's view of who has left (ids are never reused, so the set only grows).
#[derive(Default)]
pub(crate) struct Departures {
    state: Mutex<DepartureState>,
}

#[derive(Default)]
struct DepartureState {
    /// Names currently in the directory, as last seen by the watch.
    names: HashMap<String, EntityId>,
    /// Ids that have left.
    gone: HashSet<EntityId>,
}

impl Departures {
    fn state(&self) -> std::sync::MutexGuard<'_, DepartureState> {
        // Every update is a single insert or remove: a poisoned lock is still consistent.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// True when `id` is known to have left the project.
    pub(crate) fn has_left(&self, id: EntityId) -> bool {
        self.state().gone.contains(&id)
    }

    /// Records that `id` has left.
    pub(crate) fn left(&self, id: EntityId) {
        self.state().gone.insert(id);
    }

    fn seen(&self, name: String, id: EntityId) {
        self.state().names.insert(name, id);
    }

    fn removed(&self, name: &str) {
        let mut state = self.state();
        if let Some(id) = state.names.remove(name) {
            state.gone.insert(id);
        }
    }
}

fn unreachable(what: &str, e: impl std::fmt::Display) -> TransportError {
    TransportError::Unreachable(format!("{what}: {e}"))
}

/// Opens the project's directory bucket, creating it on first use (file storage, one
/// value per key).
///
/// The bucket's stream is created here, as the key-value convention lays it out (stream
/// `KV_<bucket>` on `$KV.<bucket>.>`, one message per subject, roll-ups allowed, deletes
/// denied, direct gets), rather than with `create_key_value`: async-nats reads the account
/// info there with fields that nats-server 2.9 (Debian's) does not send.
pub(crate) async fn open(
    jetstream: &async_nats::jetstream::Context,
    project: &str,
) -> Result<kv::Store, String> {
    use async_nats::jetstream::stream;
    let bucket = subject::directory_bucket(project);
    if let Ok(store) = jetstream.get_key_value(bucket.clone()).await {
        return Ok(store);
    }
    let created = jetstream
        .create_stream(stream::Config {
            name: format!("KV_{bucket}"),
            description: Some(format!("viper entity directory of project {project}")),
            subjects: vec![format!("$KV.{bucket}.>")],
            max_messages_per_subject: 1,
            max_messages: -1,
            max_bytes: -1,
            max_consumers: -1,
            storage: stream::StorageType::File,
            num_replicas: 1,
            discard: stream::DiscardPolicy::New,
            allow_rollup: true,
            deny_delete: true,
            deny_purge: false,
            allow_direct: true,
            ..Default::default()
        })
        .await;
    // Another process may have created it meanwhile: open it either way.
    jetstream
        .get_key_value(bucket.clone())
        .await
        .map_err(|open| match created {
            Err(create) => format!("cannot create the key-value bucket {bucket}: {create}"),
            Ok(_) => format!("cannot open the key-value bucket {bucket}: {open}"),
        })
}

/// A new id, unique on the server.
pub(crate) async fn allocate(store: &kv::Store) -> Result<EntityId, TransportError> {
    store
        .put("id", Bytes::new())
        .await
        .map(EntityId)
        .map_err(|e| unreachable("cannot allocate an entity id", e))
}

/// Claims `name` for `record`; returns the claim's revision.
pub(crate) async fn claim(
    store: &kv::Store,
    name: &str,
    record: &Record,
) -> Result<u64, TransportError> {
    let key = subject::name_key(name);
    let value = serde_json::to_vec(record)
        .map_err(|e| TransportError::Unsendable(format!("directory record: {e}")))?;
    match store.create(&key, value.into()).await {
        Ok(revision) => Ok(revision),
        Err(e) => match store.entry(key).await {
            Ok(Some(entry)) if entry.operation == Operation::Put => {
                Err(TransportError::NameTaken(name.to_string()))
            }
            _ => Err(unreachable(&format!("cannot claim the name '{name}'"), e)),
        },
    }
}

/// Frees `name` if it still holds the claim of `revision`. Returns false when it could not
/// reach the server (the caller retries).
pub(crate) async fn release(store: &kv::Store, name: &str, revision: u64) -> bool {
    match store
        .delete_expect_revision(subject::name_key(name), Some(revision))
        .await
    {
        Ok(()) => true,
        // Already freed (an earlier attempt got through), or claimed anew since.
        Err(e) if e.kind() == kv::UpdateErrorKind::WrongLastRevision => true,
        Err(_) => false,
    }
}

/// Frees `name` in the background, retrying while the server is away (a detach while
/// disconnected), for at most ten minutes.
pub(crate) async fn release_eventually(store: kv::Store, name: String, revision: u64) {
    for _ in 0..1200 {
        if release(&store, &name, revision).await {
            return;
        }
        tokio::time::sleep(Duration::from_millis(500)).await;
    }
    eprintln!("viper: nats: could not free the name '{name}' (revision {revision})");
}

/// The entity of this name, if one holds it.
pub(crate) async fn lookup(
    store: &kv::Store,
    name: &str,
) -> Result<Option<Record>, TransportError> {
    let value = store
        .get(subject::name_key(name))
        .await
        .map_err(|e| unreachable("directory lookup", e))?;
    Ok(value.and_then(|v| serde_json::from_slice(&v).ok()))
}

/// Follows the directory for the life of the transport, recording departures; starts
/// again (replaying the current entries) whenever the watch breaks, e.g. across a server
/// restart.
pub(crate) async fn watch(store: kv::Store, departures: Arc<Departures>) {
    loop {
        if let Ok(mut entries) = store.watch_with_history(">").await {
            while let Some(Ok(entry)) = entries.next().await {
                let Some(name) = subject::key_name(&entry.key) else {
                    continue;
                };
                match entry.operation {
                    Operation::Put => match serde_json::from_slice::<Record>(&entry.value) {
                        Ok(record) => departures.seen(name, record.id),
                        Err(e) => eprintln!(
                            "viper: nats: ignored a malformed directory entry {}: {e}",
                            entry.key
                        ),
                    },
                    Operation::Delete | Operation::Purge => departures.removed(&name),
                }
            }
        }
        tokio::time::sleep(Duration::from_millis(250)).await;
    }
}
