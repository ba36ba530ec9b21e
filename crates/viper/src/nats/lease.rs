//! # Project leases in JetStream KV
//!
//! A worker process (the lighting, the Expert) works on a project only while it holds the
//! project's **lease**: at most one holder per project at a time, renewed while it works,
//! lapsing by itself when the holder stops renewing (it was killed, `kill -9`, or cut off),
//! so that another worker can take the project over.
//!
//! From a plain thread with a [`super::Nats`] transport, run the futures on its runtime:
//! `nats.runtime().block_on(leases.acquire(..))`, and `lease.keep_alive_on(nats.runtime())`.
//!
//! ```no_run
//! # async fn demo(client: async_nats::Client) -> Result<(), viper::nats::lease::LeaseError> {
//! use std::time::Duration;
//! use viper::nats::lease::Leases;
//! let leases = Leases::open(&client, Duration::from_secs(10)).await?;
//! let lease = leases.acquire("office3", "light@host-a:4711").await?; // or Err(Held { .. })
//! let keeper = lease.keep_alive(); // renews every ttl/3 on this tokio runtime
//! // … work, tagging what is published with keeper.token() and checking keeper.is_held() …
//! keeper.release().await?; // frees the project at once
//! # Ok(()) }
//! ```
//!
//! ## Layout
//!
//! One JetStream key-value bucket per deployment, [`DEFAULT_BUCKET`] (`provis_leases`) unless
//! named otherwise ([`Leases::open_bucket`]), file storage, one value per key. Its key is the
//! project name ([`super::subject::is_valid_project`]: valid keys as they are); its value is
//! JSON, `{"holder": "<who>", "token": <fencing token>}` (`token` absent on the write that
//! acquired the lease: its token is that write's revision). The bucket's stream is created
//! directly, as the entity directory's is (async-nats 0.46's `create_key_value` cannot talk to
//! nats-server 2.9), with `max_age` = the lease ttl.
//!
//! ## How a lease lapses: the server's `max_age`, not clocks compared
//!
//! nats-server 2.9 has no per-message TTL (that is 2.11's `allow_msg_ttl`; async-nats's
//! `create_with_ttl` needs it). Each key keeps only its last message, so the bucket's
//! `max_age` *is* a per-key TTL: the server removes a lease `ttl` after its last write
//! (acquisition or renewal), by its own clock. Contenders never compare timestamps:
//!
//! - **acquire** writes the key expecting it to be absent (`create`: expected last subject
//!   sequence 0) or to be the delete marker of a release it has just read (an `update`
//!   expecting that revision). The server checks the expectation atomically, so among
//!   concurrent contenders exactly one wins; the others read the holder and get
//!   [`LeaseError::Held`].
//! - **renew** writes expecting the holder's last revision. If the lease lapsed (the server
//!   removed it) or someone else took it since, the expectation fails and the holder learns
//!   it is [`LeaseError::Lost`]. A renewal that succeeds proves the key still held the
//!   holder's last write, so nobody else can have held the project in between.
//! - **release** deletes expecting the holder's last revision (a delete marker): the next
//!   `acquire` succeeds at once, without waiting for the ttl.
//! - A lapse is a removal, which a key-value watch does not see: a standby contender polls
//!   ([`Leases::acquire_waiting`]).
//!
//! The alternative, a timestamp in the value compared with "now", needs one clock for
//! everybody: the contender's clock against the holder's (skew: a fast contender takes a
//! live lease), or the server's message time against the contender's clock (the same
//! problem). With `max_age` only the server's clock decides, and it only measures a
//! duration from its own timestamp.
//!
//! The holder, for its part, bounds its lease with its own *monotonic* clock: a lease is
//! counted valid for `ttl` from the moment the renewal that succeeded was **sent**
//! ([`Lease::valid_for`]), which is before the server stamped it, so the holder's view ends
//! before the server's (both are durations; only clock *rates* matter, not their settings).
//! [`LeaseError::Held::expires_in`] is an estimate from the server's timestamp and the local
//! wall clock: for display and for choosing when to try again, never for deciding.
//!
//! ## Fencing tokens
//!
//! [`Lease::token`] is the revision of the write that acquired the lease: a stream sequence,
//! unique and increasing on the server, kept across renewals, and larger for every later
//! holder of the project. A worker attaches it to what it publishes or stores; whoever
//! receives it keeps the largest token seen per project and refuses smaller ones, so a
//! stale worker's late writes (one that was paused, cut off, or had lost its lease without
//! noticing yet) are recognised ([`Fence`] does that bookkeeping). [`Leases::current`] tells
//! the current holder and token.
//!
//! ## What is guaranteed
//!
//! - At most one live lease per project and bucket: an `acquire` succeeds only when the key
//!   is absent (never written, lapsed, released) or a release's marker, atomically.
//! - A holder that stops renewing loses the lease `ttl` after its last renewal (the server
//!   removes expired messages on a timer, so a little later, never earlier); a released
//!   lease is free at once.
//! - A holder learns of a loss at its next renewal ([`LeaseError::Lost`]); [`Keeper`] renews
//!   every `ttl/3` and reports a loss, or a renewal it could not make within the lease's local
//!   validity, as lost.
//! - Tokens increase across holders of a project, across server restarts (the stream and its
//!   sequence are on disk), as long as the bucket is not deleted.
//! - Nothing waits forever: every call (`acquire`, `current`, `renew`, `release`) takes at
//!   most [`Leases::timeout`] in all, then is [`LeaseError::Unreachable`]; a value that is not a lease is [`LeaseError::Malformed`],
//!   never a panic (it lapses after the ttl like any lease).
//!
//! ## What is not guaranteed
//!
//! - That a lapsed holder stops *at once*: it learns at its next renewal (≤ `ttl/3` with a
//!   [`Keeper`]), and between a check of [`Keeper::is_held`] and the write it guards, it can
//!   be paused. That is what fencing tokens are for: mutual exclusion of *effects* needs the
//!   receivers to check tokens.
//! - The server's clock is trusted: a server whose wall clock jumps forward expires leases
//!   early (holders then see `Lost`; tokens still order them). On a NATS cluster the stream
//!   leader's clock decides, and a leader change may shift expiry by the clocks' difference.
//! - A lease outlives a server outage only while the outage is shorter than the ttl: on
//!   restart the server removes what is older than `max_age`, and the holder's renewals fail
//!   meanwhile ([`Keeper`] reports `Lost` once its local validity runs out).
//! - Holder names are not checked for uniqueness: two contenders with the same name are
//!   still exclusive (the revision decides), but [`LeaseError::Held::by`] cannot tell them
//!   apart. Use e.g. `light@host:pid`.
//! - Deleting and creating the bucket again starts tokens from 1.

use std::collections::HashMap;
use std::time::{Duration, Instant, SystemTime};

use async_nats::jetstream::kv::{self, Operation, UpdateErrorKind};
use bytes::Bytes;
use serde::{Deserialize, Serialize};
use tokio::sync::{oneshot, watch};
use tokio::task::JoinHandle;

use super::subject;

/// The bucket of a deployment's leases unless named otherwise: `provis_leases`.
pub const DEFAULT_BUCKET: &str = "provis_leases";

/// The shortest lease ttl accepted: renewing at ttl/3 must leave room for round trips to
/// the server (a few milliseconds on a LAN; more under load).
pub const MIN_TTL: Duration = Duration::from_millis(100);

/// The longest holder name accepted, in bytes.
pub const MAX_HOLDER_LEN: usize = 256;

/// How long an operation waits for the server unless [`Leases::with_timeout`] says otherwise.
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(5);

/// Why a lease operation failed.
#[derive(Debug, thiserror::Error, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum LeaseError {
    /// The project cannot be a key (1 to 64 of `A-Z a-z 0-9 _ -`), or the holder name is
    /// empty or longer than [`MAX_HOLDER_LEN`] bytes, or the bucket name is not valid.
    #[error("invalid name: {0}")]
    InvalidName(String),
    /// A ttl under [`MIN_TTL`].
    #[error("a lease ttl of {0:?} is too short (at least {MIN_TTL:?})")]
    InvalidTtl(Duration),
    /// The bucket exists with another ttl (its `max_age`); every user of a bucket must
    /// agree on it.
    #[error("the lease bucket {bucket} has a ttl of {existing:?}, not {wanted:?}")]
    TtlMismatch {
        /// The bucket.
        bucket: String,
        /// Its ttl on the server.
        existing: Duration,
        /// The ttl asked for.
        wanted: Duration,
    },
    /// The project's lease is held by someone else (or by another contender of the same
    /// name), and has not lapsed.
    #[error(
        "project {project} is leased by {by} (token {token}, expires in about {expires_in:?})"
    )]
    Held {
        /// The project.
        project: String,
        /// The holder's name.
        by: String,
        /// The holder's fencing token.
        token: u64,
        /// When the lease lapses if not renewed: an estimate (the server's timestamp against
        /// the local wall clock), for display and for when to try again; saturates at zero.
        expires_in: Duration,
    },
    /// The lease is not this holder's any more: it lapsed, was taken over or released
    /// elsewhere, or could not be renewed within its validity. The worker must stop working
    /// on the project (and not publish under this token again).
    #[error("lost the lease on {project} (token {token}): {reason}")]
    Lost {
        /// The project.
        project: String,
        /// The token of the lost lease.
        token: u64,
        /// What happened.
        reason: String,
    },
    /// The project's key holds something that is not a lease.
    #[error("the lease of {project} (revision {revision}) is malformed: {reason}")]
    Malformed {
        /// The project.
        project: String,
        /// The malformed entry's revision.
        revision: u64,
        /// Why it does not decode.
        reason: String,
    },
    /// The server did not answer in time, or the request failed on the way.
    #[error("{0}")]
    Unreachable(String),
    /// The bucket could not be created or opened (is JetStream on?).
    #[error("{0}")]
    Bucket(String),
}

/// A lease's value in the bucket.
#[derive(Serialize, Deserialize)]
struct Value {
    holder: String,
    /// The lease's token; absent on the acquiring write (its token is its revision).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    token: Option<u64>,
}

/// Who holds a project's lease ([`Leases::current`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LeaseInfo {
    /// The holder's name.
    pub holder: String,
    /// Its fencing token.
    pub token: u64,
    /// The revision of its last write (acquisition or renewal).
    pub revision: u64,
    /// When it lapses if not renewed (an estimate, as [`LeaseError::Held::expires_in`]).
    pub expires_in: Duration,
}

/// A deployment's lease bucket: opens it and acquires leases from it. Cheap to clone.
#[derive(Clone)]
pub struct Leases {
    store: kv::Store,
    bucket: String,
    ttl: Duration,
    timeout: Duration,
}

fn unreachable(what: &str, e: impl std::fmt::Display) -> LeaseError {
    LeaseError::Unreachable(format!("{what}: {e}"))
}

/// The bucket name rule of JetStream key-value buckets.
fn is_valid_bucket(bucket: &str) -> bool {
    !bucket.is_empty()
        && bucket
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-')
}

impl Leases {
    /// Opens the deployment's lease bucket [`DEFAULT_BUCKET`] with leases of `ttl`,
    /// creating it on first use. `client` may be a [`super::Nats`] transport's
    /// ([`super::Nats::client`], the futures run on [`super::Nats::runtime`]) or any other.
    pub async fn open(client: &async_nats::Client, ttl: Duration) -> Result<Leases, LeaseError> {
        Leases::open_bucket(client, DEFAULT_BUCKET, ttl).await
    }

    /// Opens (creating it on first use) the lease bucket `bucket` (`A-Z a-z 0-9 _ -`) with
    /// leases of `ttl`. Fails with [`LeaseError::TtlMismatch`] when it exists with another
    /// ttl.
    pub async fn open_bucket(
        client: &async_nats::Client,
        bucket: &str,
        ttl: Duration,
    ) -> Result<Leases, LeaseError> {
        if !is_valid_bucket(bucket) {
            return Err(LeaseError::InvalidName(format!(
                "'{bucket}' is not a bucket name (A-Z a-z 0-9 _ -)"
            )));
        }
        if ttl < MIN_TTL {
            return Err(LeaseError::InvalidTtl(ttl));
        }
        let jetstream = async_nats::jetstream::new(client.clone());
        let timeout = DEFAULT_TIMEOUT;
        let store = tokio::time::timeout(timeout * 2, open_store(&jetstream, bucket, ttl))
            .await
            .map_err(|_| {
                LeaseError::Unreachable(format!(
                    "opening the lease bucket {bucket}: no answer within {:?}",
                    timeout * 2
                ))
            })??;
        Ok(Leases {
            store,
            bucket: bucket.to_string(),
            ttl,
            timeout,
        })
    }

    /// The same bucket, each operation waiting at most `timeout` for the server.
    pub fn with_timeout(mut self, timeout: Duration) -> Leases {
        self.timeout = timeout;
        self
    }

    /// The lease ttl: how long a lease lasts after its last renewal.
    pub fn ttl(&self) -> Duration {
        self.ttl
    }

    /// How long an operation waits for the server.
    pub fn timeout(&self) -> Duration {
        self.timeout
    }

    /// The bucket's name.
    pub fn bucket(&self) -> &str {
        &self.bucket
    }

    async fn within<T, E: std::fmt::Display>(
        &self,
        what: &str,
        future: impl std::future::Future<Output = Result<T, E>>,
    ) -> Result<T, LeaseError> {
        match tokio::time::timeout(self.timeout, future).await {
            Ok(Ok(value)) => Ok(value),
            Ok(Err(e)) => Err(unreachable(what, e)),
            Err(_) => Err(LeaseError::Unreachable(format!(
                "{what}: no answer within {:?}",
                self.timeout
            ))),
        }
    }

    /// A write expecting `revision` (0: the key absent). `Ok(None)` when the expectation
    /// failed.
    async fn write(
        &self,
        project: &str,
        value: &Value,
        revision: u64,
    ) -> Result<Option<u64>, LeaseError> {
        let bytes: Bytes = serde_json::to_vec(value)
            .map_err(|e| LeaseError::InvalidName(format!("cannot encode the lease: {e}")))?
            .into();
        let what = format!("writing the lease of {project}");
        match tokio::time::timeout(self.timeout, self.store.update(project, bytes, revision)).await
        {
            Ok(Ok(revision)) => Ok(Some(revision)),
            Ok(Err(e)) if e.kind() == UpdateErrorKind::WrongLastRevision => Ok(None),
            Ok(Err(e)) => Err(unreachable(&what, e)),
            Err(_) => Err(LeaseError::Unreachable(format!(
                "{what}: no answer within {:?}",
                self.timeout
            ))),
        }
    }

    async fn entry(&self, project: &str) -> Result<Option<kv::Entry>, LeaseError> {
        self.within(
            &format!("reading the lease of {project}"),
            self.store.entry(project),
        )
        .await
    }

    /// Acquires the lease of `project` for `holder` (a name unique to the contender, e.g.
    /// `light@host:pid`). Among concurrent contenders exactly one succeeds; while a lease is
    /// held and has not lapsed, the others get [`LeaseError::Held`]. A lapsed or released
    /// lease is taken at once, with a larger token than every earlier one.
    pub async fn acquire(&self, project: &str, holder: &str) -> Result<Lease, LeaseError> {
        bounded(
            self.timeout,
            &format!("acquiring the lease of {project}"),
            self.try_acquire(project, holder),
        )
        .await
    }

    async fn try_acquire(&self, project: &str, holder: &str) -> Result<Lease, LeaseError> {
        check_project(project)?;
        if holder.is_empty() || holder.len() > MAX_HOLDER_LEN {
            return Err(LeaseError::InvalidName(format!(
                "a holder name is 1 to {MAX_HOLDER_LEN} bytes, not {}",
                holder.len()
            )));
        }
        let value = Value {
            holder: holder.to_string(),
            token: None,
        };
        // Each round either wins, or reads what beat it; a few rounds are only needed when
        // the key keeps changing under us (released, lapsed, taken, released…).
        let mut expected = 0;
        for _ in 0..8 {
            let sent = Instant::now();
            if let Some(revision) = self.write(project, &value, expected).await? {
                return Ok(Lease {
                    leases: self.clone(),
                    project: project.to_string(),
                    holder: holder.to_string(),
                    token: revision,
                    revision,
                    renewed: sent,
                });
            }
            match self.entry(project).await? {
                // Lapsed (removed by the server) since the write: try again, absent.
                None => expected = 0,
                Some(entry) if entry.operation != Operation::Put => expected = entry.revision,
                Some(entry) => {
                    let info = self.decode(project, &entry)?;
                    return Err(LeaseError::Held {
                        project: project.to_string(),
                        by: info.holder,
                        token: info.token,
                        expires_in: info.expires_in,
                    });
                }
            }
        }
        Err(LeaseError::Unreachable(format!(
            "the lease of {project} kept changing while acquiring it"
        )))
    }

    /// As [`Leases::acquire`], but while the lease is held, tries again — soon after it
    /// would lapse by the [`LeaseError::Held::expires_in`] estimate, at least every ttl/4 —
    /// for at most `within`; then the last `Held`. This is how a standby worker takes over a
    /// project whose holder died: a lapse is a removal by the server's `max_age`, which a
    /// key-value watch does not see (only writes and deletes are messages), so it is polled.
    pub async fn acquire_waiting(
        &self,
        project: &str,
        holder: &str,
        within: Duration,
    ) -> Result<Lease, LeaseError> {
        let deadline = Instant::now() + within;
        loop {
            match self.acquire(project, holder).await {
                Err(LeaseError::Held { expires_in, .. }) if Instant::now() < deadline => {
                    let pause = expires_in
                        .clamp(Duration::from_millis(10), self.ttl / 4)
                        .min(deadline.saturating_duration_since(Instant::now()));
                    tokio::time::sleep(pause).await;
                }
                other => return other,
            }
        }
    }

    /// Who holds the lease of `project` now, if anyone.
    pub async fn current(&self, project: &str) -> Result<Option<LeaseInfo>, LeaseError> {
        check_project(project)?;
        match self.entry(project).await? {
            Some(entry) if entry.operation == Operation::Put => {
                self.decode(project, &entry).map(Some)
            }
            _ => Ok(None),
        }
    }

    fn decode(&self, project: &str, entry: &kv::Entry) -> Result<LeaseInfo, LeaseError> {
        let malformed = |reason: String| LeaseError::Malformed {
            project: project.to_string(),
            revision: entry.revision,
            reason,
        };
        // An object, as written (serde would also read a struct from an array).
        let json: serde_json::Value =
            serde_json::from_slice(&entry.value).map_err(|e| malformed(e.to_string()))?;
        if !json.is_object() {
            return Err(malformed("not a JSON object".into()));
        }
        let value: Value = serde_json::from_value(json).map_err(|e| malformed(e.to_string()))?;
        if value.holder.is_empty() {
            return Err(malformed("an empty holder".into()));
        }
        let token = value.token.unwrap_or(entry.revision);
        if token == 0 || token > entry.revision {
            return Err(malformed(format!(
                "token {token} is not a revision at or before the entry's ({})",
                entry.revision
            )));
        }
        let written = entry.created.unix_timestamp_nanos();
        let now = SystemTime::now()
            .duration_since(SystemTime::UNIX_EPOCH)
            .map(|d| d.as_nanos() as i128)
            .unwrap_or(0);
        let age = u64::try_from((now - written).max(0)).unwrap_or(u64::MAX);
        Ok(LeaseInfo {
            holder: value.holder,
            token,
            revision: entry.revision,
            expires_in: self.ttl.saturating_sub(Duration::from_nanos(age)),
        })
    }
}

/// `future`, failing with [`LeaseError::Unreachable`] when it takes longer than `timeout`.
async fn bounded<T>(
    timeout: Duration,
    what: &str,
    future: impl std::future::Future<Output = Result<T, LeaseError>>,
) -> Result<T, LeaseError> {
    tokio::time::timeout(timeout, future)
        .await
        .unwrap_or_else(|_| {
            Err(LeaseError::Unreachable(format!(
                "{what}: no answer within {timeout:?}"
            )))
        })
}

fn check_project(project: &str) -> Result<(), LeaseError> {
    if subject::is_valid_project(project) {
        Ok(())
    } else {
        Err(LeaseError::InvalidName(format!(
            "'{project}' is not a project name (1 to 64 of A-Z a-z 0-9 _ -)"
        )))
    }
}

/// Opens the bucket, creating its stream (as the key-value convention lays it out, with
/// `max_age` = `ttl`) if needed, and checks its ttl.
async fn open_store(
    jetstream: &async_nats::jetstream::Context,
    bucket: &str,
    ttl: Duration,
) -> Result<kv::Store, LeaseError> {
    use async_nats::jetstream::stream;
    let stream_name = format!("KV_{bucket}");
    let created = match jetstream.get_stream(&stream_name).await {
        Ok(existing) => {
            let existing = existing.cached_info().config.max_age;
            if existing != ttl {
                return Err(LeaseError::TtlMismatch {
                    bucket: bucket.to_string(),
                    existing,
                    wanted: ttl,
                });
            }
            Ok(())
        }
        Err(_) => jetstream
            .create_stream(stream::Config {
                name: stream_name.clone(),
                description: Some("Provis project leases".into()),
                subjects: vec![format!("$KV.{bucket}.>")],
                max_messages_per_subject: 1,
                max_messages: -1,
                max_bytes: -1,
                max_consumers: -1,
                max_age: ttl,
                storage: stream::StorageType::File,
                num_replicas: 1,
                discard: stream::DiscardPolicy::New,
                allow_rollup: true,
                deny_delete: true,
                deny_purge: false,
                allow_direct: true,
                ..Default::default()
            })
            .await
            .map(|_| ())
            .map_err(|e| e.to_string()),
    };
    match jetstream.get_key_value(bucket).await {
        Ok(store) => {
            if created.is_err() {
                // Another process created it meanwhile: check its ttl.
                let stream = jetstream
                    .get_stream(&stream_name)
                    .await
                    .map_err(|e| LeaseError::Bucket(format!("lease bucket {bucket}: {e}")))?;
                let existing = stream.cached_info().config.max_age;
                if existing != ttl {
                    return Err(LeaseError::TtlMismatch {
                        bucket: bucket.to_string(),
                        existing,
                        wanted: ttl,
                    });
                }
            }
            Ok(store)
        }
        Err(open) => Err(LeaseError::Bucket(match created {
            Err(create) => {
                format!("cannot create the lease bucket {bucket}: {create} (is JetStream on?)")
            }
            Ok(()) => format!("cannot open the lease bucket {bucket}: {open}"),
        })),
    }
}

/// A held lease on one project. Renew it at least every ttl ([`Lease::renew`], or hand it to
/// a [`Keeper`]); release it when done. Dropping it does **not** release it: it lapses after
/// the ttl, as when its process is killed.
pub struct Lease {
    leases: Leases,
    project: String,
    holder: String,
    token: u64,
    revision: u64,
    /// When the last successful write (acquisition or renewal) was sent.
    renewed: Instant,
}

impl std::fmt::Debug for Lease {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Lease")
            .field("project", &self.project)
            .field("holder", &self.holder)
            .field("token", &self.token)
            .field("revision", &self.revision)
            .field("valid_for", &self.valid_for())
            .finish()
    }
}

impl Lease {
    /// The project.
    pub fn project(&self) -> &str {
        &self.project
    }

    /// The holder's name.
    pub fn holder(&self) -> &str {
        &self.holder
    }

    /// The fencing token: the revision of the write that acquired the lease, the same
    /// across renewals, larger for every later holder of the project. Attach it to what the
    /// work publishes.
    pub fn token(&self) -> u64 {
        self.token
    }

    /// The revision of the last write (acquisition or renewal).
    pub fn revision(&self) -> u64 {
        self.revision
    }

    /// The lease's ttl.
    pub fn ttl(&self) -> Duration {
        self.leases.ttl
    }

    /// How much longer the lease certainly holds without renewal, by this process's
    /// monotonic clock: the ttl counted from when the last successful renewal was sent,
    /// which ends no later than the server's expiry. Zero: it may have lapsed.
    pub fn valid_for(&self) -> Duration {
        self.leases.ttl.saturating_sub(self.renewed.elapsed())
    }

    fn value(&self) -> Value {
        Value {
            holder: self.holder.clone(),
            token: Some(self.token),
        }
    }

    fn lost(&self, reason: impl Into<String>) -> LeaseError {
        LeaseError::Lost {
            project: self.project.clone(),
            token: self.token,
            reason: reason.into(),
        }
    }

    /// After a write whose expectation failed: the key's entry if it is still this lease's
    /// (an earlier write of ours whose answer was lost), else why it is lost.
    async fn reconcile(&mut self) -> Result<u64, LeaseError> {
        match self.leases.entry(&self.project).await? {
            None => Err(self.lost("it lapsed (not renewed within the ttl)")),
            Some(entry) if entry.operation != Operation::Put => Err(self.lost("it was released")),
            Some(entry) => match self.leases.decode(&self.project, &entry) {
                Ok(info) if info.token == self.token && info.holder == self.holder => {
                    Ok(entry.revision)
                }
                Ok(info) => Err(self.lost(format!(
                    "{} holds it now (token {})",
                    info.holder, info.token
                ))),
                Err(e) => Err(self.lost(format!("the key holds something else: {e}"))),
            },
        }
    }

    /// Renews the lease: the ttl starts again. [`LeaseError::Lost`] when it is not this
    /// holder's any more (lapsed, taken over, released): stop working on the project.
    /// [`LeaseError::Unreachable`] when the server did not answer: the lease may still hold
    /// ([`Lease::valid_for`]); try again.
    pub async fn renew(&mut self) -> Result<(), LeaseError> {
        let (timeout, what) = (
            self.leases.timeout,
            format!("renewing the lease of {}", self.project),
        );
        bounded(timeout, &what, self.try_renew()).await
    }

    async fn try_renew(&mut self) -> Result<(), LeaseError> {
        let sent = Instant::now();
        match self
            .leases
            .write(&self.project, &self.value(), self.revision)
            .await?
        {
            Some(revision) => {
                self.revision = revision;
                self.renewed = sent;
                Ok(())
            }
            None => {
                // Our own earlier renewal, whose answer was lost, is still ours: adopt its
                // revision (but not its time, which is unknown), and renew from there.
                let revision = self.reconcile().await?;
                self.revision = revision;
                match self
                    .leases
                    .write(&self.project, &self.value(), revision)
                    .await?
                {
                    Some(revision) => {
                        self.revision = revision;
                        self.renewed = sent;
                        Ok(())
                    }
                    None => Err(self.lost("it changed while renewing")),
                }
            }
        }
    }

    /// Releases the lease: the project is free for the next `acquire` at once.
    /// [`LeaseError::Lost`] when it was not this holder's any more anyway.
    pub async fn release(mut self) -> Result<(), LeaseError> {
        let what = format!("releasing the lease of {}", self.project);
        let timeout = self.leases.timeout;
        bounded(timeout, &what, self.try_release(&what)).await
    }

    async fn try_release(&mut self, what: &str) -> Result<(), LeaseError> {
        for _ in 0..2 {
            let deleted = tokio::time::timeout(
                self.leases.timeout,
                self.leases
                    .store
                    .delete_expect_revision(&self.project, Some(self.revision)),
            )
            .await;
            match deleted {
                Ok(Ok(())) => return Ok(()),
                Ok(Err(e)) if e.kind() == UpdateErrorKind::WrongLastRevision => {
                    self.revision = self.reconcile().await?;
                }
                Ok(Err(e)) => return Err(unreachable(what, e)),
                Err(_) => {
                    return Err(LeaseError::Unreachable(format!(
                        "{what}: no answer within {:?}",
                        self.leases.timeout
                    )))
                }
            }
        }
        Err(self.lost("it changed while releasing"))
    }

    /// Hands the lease to a background task on the current tokio runtime that renews it
    /// every ttl/3 (sooner again after a failed attempt) until it is lost or released.
    /// Panics outside a tokio runtime, as `tokio::spawn` does.
    pub fn keep_alive(self) -> Keeper {
        Keeper::start(self, &tokio::runtime::Handle::current())
    }

    /// As [`Lease::keep_alive`], on the given runtime (e.g. [`super::Nats::runtime`]).
    pub fn keep_alive_on(self, runtime: &tokio::runtime::Handle) -> Keeper {
        Keeper::start(self, runtime)
    }
}

/// What a [`Keeper`] knows of its lease.
#[derive(Clone, Debug)]
enum Status {
    Held { revision: u64, renewed: Instant },
    Lost(LeaseError),
}

/// A lease renewed in the background ([`Lease::keep_alive`]). The worker checks
/// [`Keeper::is_held`] before each effect it guards (or awaits [`Keeper::lost`] beside its
/// work) and tags its effects with [`Keeper::token`]. Dropping a keeper stops renewing
/// without releasing (the lease lapses after the ttl); [`Keeper::release`] frees it at once.
pub struct Keeper {
    project: String,
    holder: String,
    token: u64,
    ttl: Duration,
    status: watch::Receiver<Status>,
    stop: Option<oneshot::Sender<()>>,
    task: Option<JoinHandle<Option<Lease>>>,
}

impl Keeper {
    fn start(lease: Lease, runtime: &tokio::runtime::Handle) -> Keeper {
        let (status_tx, status) = watch::channel(Status::Held {
            revision: lease.revision,
            renewed: lease.renewed,
        });
        let (stop, stopped) = oneshot::channel();
        let (project, holder, token, ttl) = (
            lease.project.clone(),
            lease.holder.clone(),
            lease.token,
            lease.ttl(),
        );
        let task = runtime.spawn(renew_in_background(lease, status_tx, stopped));
        Keeper {
            project,
            holder,
            token,
            ttl,
            status,
            stop: Some(stop),
            task: Some(task),
        }
    }

    /// The project.
    pub fn project(&self) -> &str {
        &self.project
    }

    /// The holder's name.
    pub fn holder(&self) -> &str {
        &self.holder
    }

    /// The fencing token (see [`Lease::token`]).
    pub fn token(&self) -> u64 {
        self.token
    }

    /// True while the lease certainly holds: not lost, and renewed less than a ttl ago (by
    /// the monotonic clock, from when the renewal was sent).
    pub fn is_held(&self) -> bool {
        match &*self.status.borrow() {
            Status::Held { renewed, .. } => renewed.elapsed() < self.ttl,
            Status::Lost(_) => false,
        }
    }

    /// How much longer the lease certainly holds without another renewal (see
    /// [`Lease::valid_for`]); zero once lost. Guard an effect that takes time with a margin:
    /// `keeper.valid_for() > expected_duration`.
    pub fn valid_for(&self) -> Duration {
        match &*self.status.borrow() {
            Status::Held { renewed, .. } => self.ttl.saturating_sub(renewed.elapsed()),
            Status::Lost(_) => Duration::ZERO,
        }
    }

    /// Why the lease was lost, once it was.
    pub fn loss(&self) -> Option<LeaseError> {
        match &*self.status.borrow() {
            Status::Lost(e) => Some(e.clone()),
            Status::Held { .. } => None,
        }
    }

    /// The revision of the last renewal.
    pub fn revision(&self) -> Option<u64> {
        match &*self.status.borrow() {
            Status::Held { revision, .. } => Some(*revision),
            Status::Lost(_) => None,
        }
    }

    /// Waits until the lease is lost, and says why (a [`LeaseError::Lost`]): select it
    /// beside the work, and stop working when it resolves.
    pub async fn lost(&self) -> LeaseError {
        let mut status = self.status.clone();
        loop {
            if let Status::Lost(e) = &*status.borrow_and_update() {
                return e.clone();
            }
            if status.changed().await.is_err() {
                // The task ended without saying (it panicked or its runtime stopped).
                return LeaseError::Lost {
                    project: self.project.clone(),
                    token: self.token,
                    reason: "its renewal task stopped".into(),
                };
            }
        }
    }

    /// Stops renewing and releases the lease (the project is free at once).
    /// [`LeaseError::Lost`] when it had been lost already.
    pub async fn release(mut self) -> Result<(), LeaseError> {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
        let lease = match self.task.take() {
            Some(task) => task.await.ok().flatten(),
            None => None,
        };
        match lease {
            Some(lease) => lease.release().await,
            None => Err(self.loss().unwrap_or_else(|| LeaseError::Lost {
                project: self.project.clone(),
                token: self.token,
                reason: "its renewal task stopped".into(),
            })),
        }
    }
}

impl Drop for Keeper {
    fn drop(&mut self) {
        if let Some(task) = self.task.take() {
            task.abort();
        }
    }
}

/// The keeper's task: renews every ttl/3, again after ttl/10 when an attempt failed without
/// an answer, and gives up — reporting `Lost` — when the lease was lost or its local
/// validity ran out (an attempt still waiting for the server then is abandoned). Returns the lease when stopped while still held.
async fn renew_in_background(
    mut lease: Lease,
    status: watch::Sender<Status>,
    mut stopped: oneshot::Receiver<()>,
) -> Option<Lease> {
    let ttl = lease.ttl();
    let mut pause = ttl / 3;
    loop {
        tokio::select! {
            _ = tokio::time::sleep(pause) => {}
            _ = &mut stopped => return Some(lease),
        }
        // An attempt may wait for the server (a publish while disconnected waits for its
        // acknowledgement); it may not outlast the lease's validity.
        let attempt = match tokio::time::timeout(lease.valid_for(), lease.renew()).await {
            Ok(result) => result,
            Err(_) => Err(LeaseError::Unreachable(
                "no answer from the server before the lease's validity ran out".into(),
            )),
        };
        match attempt {
            Ok(()) => {
                pause = ttl / 3;
                let _ = status.send(Status::Held {
                    revision: lease.revision,
                    renewed: lease.renewed,
                });
            }
            Err(e @ LeaseError::Lost { .. }) => {
                let _ = status.send(Status::Lost(e));
                return None;
            }
            Err(e) => {
                if lease.valid_for().is_zero() {
                    let _ = status.send(Status::Lost(
                        lease.lost(format!("not renewed within the ttl: {e}")),
                    ));
                    return None;
                }
                pause = (ttl / 10).min(lease.valid_for());
            }
        }
    }
}

/// The receiving side of fencing tokens: remembers the largest token seen per project and
/// refuses effects carrying a smaller one (a stale holder's late writes). Whoever applies
/// workers' effects (the session server storing a solution, a store of texture versions)
/// keeps one, fed from what it applies — and, better, from [`Leases::current`] when a
/// worker announces itself, so that even the first late write of an old holder is refused.
#[derive(Clone, Debug, Default)]
pub struct Fence {
    highest: HashMap<String, u64>,
}

impl Fence {
    /// A fence that has seen nothing.
    pub fn new() -> Fence {
        Fence::default()
    }

    /// True when an effect on `project` under `token` may be applied: `token` is at least
    /// the largest seen for the project (the current holder's, again and again), which it
    /// then becomes. False for a smaller token: a holder that has been superseded.
    pub fn admit(&mut self, project: &str, token: u64) -> bool {
        match self.highest.get_mut(project) {
            Some(highest) if token < *highest => false,
            Some(highest) => {
                *highest = token;
                true
            }
            None => {
                self.highest.insert(project.to_string(), token);
                true
            }
        }
    }

    /// The largest token seen for `project`.
    pub fn highest(&self, project: &str) -> Option<u64> {
        self.highest.get(project).copied()
    }
}
