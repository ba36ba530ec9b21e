//! The hub: the one authoritative [`Session`] and the joined connections. Every change
//! goes through it under one lock, so every client sees the same events in the same
//! order, and the events an order causes reach its sender before its `accepted`.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, Weak};
use std::time::{Duration, Instant};

use super::rules::RulesInForce;
use crate::expert_entity::{for_viewer, ExpertReport};
use crate::lighting::{
    BusOrder, IlluminanceAnswer, IlluminanceQuery, LightingStatus, Port, Report, Stimulus,
    SurfacesAnswer, SurfacesError, SurfacesQuery,
};
use crate::protocol::{encode_server, ServerMessage};
use crate::session::{
    Accepted, ErrorCode, Event, EventBody, Hidden, LeaveReason, Millis, Order, Reject, Session,
    UserId, Viewer,
};
use crate::store::{ProjectId, Store};
use tokio::sync::{mpsc, Notify};

/// Messages queued for one connection before it counts as too slow and is dropped.
pub(crate) const OUTBOX_CAPACITY: usize = 4096;

/// Lighting queries (illuminance, surfaces) one connection may have waiting for the
/// lighting's answers; one more is refused (`rate-limited`) until an answer comes.
pub(crate) const QUERIES_WAITING: usize = 16;

/// How long a lighting query waits for the lighting entity's answer before its asker gets
/// an `unavailable` error instead (the entity answers between two iterations of a solve,
/// so a slow one answers late, and a fault while answering never does).
pub(crate) const QUERY_TIMEOUT: Duration = Duration::from_secs(60);

/// What a connection's writer sends.
#[derive(Debug)]
pub(crate) enum Outgoing {
    /// A text frame (an encoded server message).
    Text(Arc<str>),
    /// A WebSocket ping (the keep-alive).
    Ping,
    /// Close the connection (after an error that ends it, or a kick).
    Close,
}

/// One joined connection.
pub(crate) struct Client {
    pub user: UserId,
    /// Who looks through it, for the `see` rules (kept up to date with role changes).
    pub viewer: Viewer,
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
    /// The Expert's latest report, as computed (every viewer gets it [`for_viewer`]).
    pub expert: Option<ExpertReport>,
    /// The rules the project's Expert checks with (`/api/rules`).
    pub rules: RulesInForce,
    /// The server's rules (`provis serve --rules`), what `DELETE /api/rules` goes back to.
    pub server_rules: RulesInForce,
    pub durable: Option<Durable>,
    /// The account of each present user (servers with accounts).
    pub accounts: HashMap<UserId, String>,
    /// Accounts an admin removed from the session: refused until the server restarts
    /// (`provis user remove` removes them for good).
    pub banned: std::collections::HashSet<String>,
    /// This run of the server (`welcome.epoch`).
    pub epoch: String,
    /// The latest events as sent, for reconnecting clients; at most [`RECENT_EVENTS`] and
    /// [`RECENT_BYTES`].
    recent: std::collections::VecDeque<Sent>,
    recent_bytes: usize,
    /// Whether the last broadcast filtered by `see` rules; then `views` holds what each
    /// tracked viewer had hidden after it.
    filtering: bool,
    views: HashMap<Viewer, Hidden>,
    /// Viewers of connections that ended lately, still tracked so that they may resume.
    departed: std::collections::VecDeque<Viewer>,
    /// The lighting queries (illuminance, surfaces) on the bus waiting for their answers, by
    /// query number.
    queries: HashMap<u64, Query>,
    /// The number of the next lighting query on the bus.
    next_query: u64,
}

/// A lighting query on the bus: whose, and when it was asked.
struct Query {
    /// The asking connection.
    connection: u64,
    /// The asker's correlation number.
    id: u64,
    asked: Instant,
}

/// Viewers of ended connections still tracked (see [`Hub::missed_since`]).
const DEPARTED: usize = 16;

/// One event as it was sent.
struct Sent {
    revision: u64,
    /// Its text, as everyone got it (when `views` is `None`).
    text: Arc<str>,
    /// Under `see` rules: the text each tracked viewer got (shared between viewers who
    /// got the same).
    views: Option<HashMap<Viewer, Arc<str>>>,
}

/// Most events kept for reconnecting clients.
pub(crate) const RECENT_EVENTS: usize = 4096;
/// Most bytes of events kept for reconnecting clients.
pub(crate) const RECENT_BYTES: usize = 8 << 20;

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
            expert: None,
            rules: RulesInForce::default(),
            server_rules: RulesInForce::default(),
            durable: None,
            accounts: HashMap::new(),
            banned: Default::default(),
            epoch: crate::store::new_epoch(),
            recent: Default::default(),
            recent_bytes: 0,
            filtering: false,
            views: HashMap::new(),
            departed: Default::default(),
            queries: HashMap::new(),
            next_query: 0,
        }
    }

    /// Puts `rules` in force: the Expert is told on the bus and checks the current
    /// revision with them at once.
    pub fn set_rules(&mut self, rules: RulesInForce) {
        // A bus that has stopped only means the server is stopping.
        let _ = self.shapes.emit(Stimulus::Order(BusOrder::ExpertRules {
            rules: Box::new(rules.rules.clone()),
        }));
        self.rules = rules;
    }

    /// Takes one order from a joined user: the session checks and applies it; what the
    /// store keeps is committed to disk; then its events are broadcast (before the caller
    /// sends `accepted`). When the store fails, the session goes back to what is stored
    /// and the order is refused (`unavailable`): nothing accepted is ever lost, and nothing
    /// unstored is ever announced.
    pub fn order(&mut self, user: UserId, order: Order) -> Result<Accepted, Reject> {
        self.commit(order.is_durable(), move |hub, now| match order {
            Order::Restore { revision } => {
                let Some(d) = hub.durable.as_ref() else {
                    return Err(Reject::new(
                        ErrorCode::Invalid,
                        "restoring a past revision needs a server with a store",
                    ));
                };
                let then = d.store.scene_at(&d.name, revision).map_err(|e| match e {
                    crate::store::StoreError::UnknownRevision { .. } => {
                        Reject::new(ErrorCode::Invalid, e.to_string())
                    }
                    e => Reject::new(ErrorCode::Unavailable, e.to_string()),
                })?;
                hub.session.restore_revision(user, then, now)
            }
            order => hub.session.submit(user, order, now),
        })
    }

    /// Takes the batch a user's modification tree was read into, off the lock
    /// ([`crate::session::EditContext::parse`]), as an `edit` order (as [`Hub::order`]).
    pub fn edit(
        &mut self,
        user: UserId,
        batch: Vec<scene::Modification>,
    ) -> Result<Accepted, Reject> {
        self.commit(true, move |hub, now| {
            hub.session.submit_edit(user, batch, now)
        })
    }

    /// Runs an order on the session, then stores and broadcasts what it changed (see
    /// [`Hub::order`]).
    fn commit(
        &mut self,
        durable: bool,
        run: impl FnOnce(&mut Hub, Millis) -> Result<Accepted, Reject>,
    ) -> Result<Accepted, Reject> {
        if durable {
            if let Some(reason) = self.durable.as_ref().and_then(|d| d.broken.clone()) {
                return Err(Reject::new(ErrorCode::Unavailable, reason));
            }
        }
        let now = self.now();
        let accepted = run(self, now)?;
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
                .map_or_else(|| u.to_string(), |a| a.author().to_string())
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
                self.session.set_profiles(loaded.profiles);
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

    /// The Expert's latest report as `viewer` may see it.
    pub fn expert_for(&self, viewer: &Viewer) -> Option<ExpertReport> {
        let report = self.expert.as_ref()?;
        Some(self.filter_expert(report, viewer))
    }

    /// `report` as `viewer` may see it (itself when no `see` rule is in force).
    pub fn filter_expert(&self, report: &ExpertReport, viewer: &Viewer) -> ExpertReport {
        if self.session.has_see_rules() {
            for_viewer(report, &self.session.hidden(viewer))
        } else {
            report.clone()
        }
    }

    /// Registers a joined connection (after its `welcome` was queued).
    pub fn register(&mut self, connection: u64, client: Client) {
        if self.filtering && !self.views.contains_key(&client.viewer) {
            // What its snapshot left out: the next broadcast starts from it.
            let hidden = self.session.hidden(&client.viewer);
            self.views.insert(client.viewer.clone(), hidden);
        }
        self.clients.insert(connection, client);
    }

    /// Forgets a connection (and its queries); returns its user, if it had joined.
    pub fn unregister(&mut self, connection: u64) -> Option<UserId> {
        self.queries.retain(|_, q| q.connection != connection);
        let c = self.clients.remove(&connection)?;
        self.depart(c.viewer);
        Some(c.user)
    }

    /// Keeps tracking the viewer of an ended connection for a while (it may resume).
    fn depart(&mut self, viewer: Viewer) {
        self.departed.retain(|v| *v != viewer);
        self.departed.push_back(viewer);
        while self.departed.len() > DEPARTED {
            self.departed.pop_front();
        }
    }

    /// Queues a message for every joined connection except `except`.
    pub fn send_all(&mut self, message: &ServerMessage, except: Option<u64>) {
        self.send_text(encode_server(message).into(), except);
    }

    /// Keeps an event as sent for reconnecting clients.
    fn remember(&mut self, sent: Sent) {
        let size = |s: &Sent| {
            s.text.len()
                + s.views.as_ref().map_or(0, |v| {
                    v.values()
                        .filter(|t| !Arc::ptr_eq(t, &s.text))
                        .map(|t| t.len())
                        .sum()
                })
        };
        self.recent_bytes += size(&sent);
        self.recent.push_back(sent);
        while self.recent.len() > RECENT_EVENTS || self.recent_bytes > RECENT_BYTES {
            match self.recent.pop_front() {
                Some(old) => self.recent_bytes -= size(&old),
                None => break,
            }
        }
    }

    /// The events after `revision` as they were sent to `viewer`, if they are all still
    /// kept (a client resuming at the current revision missed nothing). Events sent under
    /// `see` rules while the viewer was not tracked cannot be given: `None` (a snapshot).
    pub fn missed_since(&self, revision: u64, viewer: &Viewer) -> Option<Vec<Arc<str>>> {
        let now = self.session.revision();
        if revision > now {
            return None;
        }
        let after: Vec<Arc<str>> = self
            .recent
            .iter()
            .filter(|s| s.revision > revision)
            .map(|s| match &s.views {
                None => Some(s.text.clone()),
                Some(views) => views.get(viewer).cloned(),
            })
            .collect::<Option<_>>()?;
        // Every event sent after `revision` must still be kept: the oldest kept one is
        // at most the next revision (revisions of events never sent, those of a
        // rolled-back order, leave gaps that hide nothing).
        match self.recent.front() {
            Some(oldest) if oldest.revision <= revision + 1 => Some(after),
            _ if revision == now => Some(Vec::new()),
            _ => None,
        }
    }

    /// Queues an encoded message for every joined connection except `except`.
    fn send_text(&mut self, text: Arc<str>, except: Option<u64>) {
        let mut slow = Vec::new();
        for (id, c) in &self.clients {
            if Some(*id) == except {
                continue;
            }
            if c.tx.try_send(Outgoing::Text(text.clone())).is_err() {
                slow.push(*id);
            }
        }
        self.drop_slow(slow);
    }

    /// Queues an encoded message for one joined connection (dropped when it is too slow).
    fn send_to(&mut self, connection: u64, message: &ServerMessage) {
        let Some(c) = self.clients.get(&connection) else {
            return;
        };
        if c.tx
            .try_send(Outgoing::Text(encode_server(message).into()))
            .is_err()
        {
            self.drop_slow(vec![connection]);
        }
    }

    /// Drops connections whose queue is full (too slow, or gone): their readers end the
    /// connections and leave.
    fn drop_slow(&mut self, slow: Vec<u64>) {
        for id in slow {
            if let Some(c) = self.clients.remove(&id) {
                c.dropped.notify_one();
                self.depart(c.viewer);
            }
        }
    }

    /// Broadcasts events (to every joined connection but `except`), forwards scene changes
    /// to the shape sensors on the bus, and ends the connections of kicked users.
    ///
    /// Under `see` rules each connection gets the events as its viewer may see them
    /// ([`Session::view_event`]), encoded once per distinct pair of what was hidden from
    /// it before and is after; without any (the common case), each event is encoded once
    /// for everyone.
    pub fn broadcast(&mut self, events: &[Event], except: Option<u64>) {
        for event in events {
            if let EventBody::RoleChanged { user, role } = &event.body {
                for c in self.clients.values_mut().filter(|c| c.user == *user) {
                    c.viewer.role = *role;
                }
            }
        }
        let filtering = self.session.has_see_rules();
        // What each tracked viewer had hidden (before) and has now (after).
        let views: Option<HashMap<Viewer, (Hidden, Hidden)>> =
            (filtering || self.filtering).then(|| {
                let mut tracked: Vec<Viewer> =
                    self.clients.values().map(|c| c.viewer.clone()).collect();
                tracked.extend(self.departed.iter().cloned());
                tracked.sort();
                tracked.dedup();
                tracked
                    .into_iter()
                    .map(|v| {
                        let after = self.session.hidden(&v);
                        let before = if self.filtering {
                            self.views.get(&v).cloned().unwrap_or_else(|| after.clone())
                        } else {
                            Hidden::default()
                        };
                        (v, (before, after))
                    })
                    .collect()
            });
        for event in events {
            let text: Arc<str> = encode_server(&ServerMessage::Event {
                event: event.clone(),
            })
            .into();
            match &views {
                None => {
                    self.remember(Sent {
                        revision: event.revision,
                        text: text.clone(),
                        views: None,
                    });
                    self.send_text(text, except);
                }
                Some(views) => {
                    let per_viewer = self.view_texts(event, &text, views);
                    let mut slow = Vec::new();
                    for (id, c) in &self.clients {
                        if Some(*id) == except {
                            continue;
                        }
                        let t = per_viewer.get(&c.viewer).unwrap_or(&text).clone();
                        if c.tx.try_send(Outgoing::Text(t)).is_err() {
                            slow.push(*id);
                        }
                    }
                    self.drop_slow(slow);
                    self.remember(Sent {
                        revision: event.revision,
                        text,
                        views: Some(per_viewer),
                    });
                }
            }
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
                if let Some(account) = self.accounts.get(user) {
                    self.banned.insert(account.clone());
                }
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
        self.filtering = filtering;
        self.views = match views {
            Some(views) if filtering => views.into_iter().map(|(v, (_, a))| (v, a)).collect(),
            _ => HashMap::new(),
        };
    }

    /// The text of `event` for each tracked viewer: `text` itself where their view of it
    /// is the event, else its view encoded once per distinct (before, after).
    fn view_texts(
        &self,
        event: &Event,
        text: &Arc<str>,
        views: &HashMap<Viewer, (Hidden, Hidden)>,
    ) -> HashMap<Viewer, Arc<str>> {
        let mut encoded: HashMap<&(Hidden, Hidden), Arc<str>> = HashMap::new();
        views
            .iter()
            .map(|(viewer, pair)| {
                let t = encoded
                    .entry(pair)
                    .or_insert_with(|| {
                        let (before, after) = pair;
                        if before.is_empty() && after.is_empty() {
                            return text.clone();
                        }
                        let seen = self.session.view_event(event, before, after);
                        if seen == *event {
                            text.clone()
                        } else {
                            encode_server(&ServerMessage::Event { event: seen }).into()
                        }
                    })
                    .clone();
                (viewer.clone(), t)
            })
            .collect()
    }

    /// A connection closed: its user leaves (their leases end).
    pub fn disconnect(&mut self, connection: u64) {
        if let Some(user) = self.unregister(connection) {
            self.accounts.remove(&user);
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

impl Hub {
    /// Asks the lighting entity for the illuminance at `point` facing `normal` for the
    /// joined `connection`'s query `id` (any role: it changes nothing). The answer goes to
    /// that connection only ([`Hub::answered`]). Refused: a query the protocol does not
    /// allow (`invalid`), too many waiting (`rate-limited`), no lighting (`unavailable`).
    pub fn ask_illuminance(
        &mut self,
        connection: u64,
        id: u64,
        point: [f64; 3],
        normal: [f64; 3],
    ) -> Result<(), Reject> {
        self.may_ask(connection)?;
        let query = IlluminanceQuery::checked(self.next_query, point, normal)
            .map_err(|reason| Reject::new(ErrorCode::Invalid, reason))?;
        self.shapes
            .emit(Stimulus::Order(BusOrder::Illuminance(query)))
            .map_err(|e| {
                Reject::new(
                    ErrorCode::Unavailable,
                    format!("the lighting is not running: {e}"),
                )
            })?;
        self.next_query += 1;
        self.queries.insert(
            query.query,
            Query {
                connection,
                id,
                asked: Instant::now(),
            },
        );
        Ok(())
    }

    /// Whether the joined `connection` may ask the lighting one more query (illuminance or
    /// surfaces): fewer than [`QUERIES_WAITING`] of its queries wait for their answers.
    fn may_ask(&self, connection: u64) -> Result<(), Reject> {
        if !self.clients.contains_key(&connection) {
            return Err(Reject::new(ErrorCode::NotJoined, "send hello first"));
        }
        let waiting = self
            .queries
            .values()
            .filter(|q| q.connection == connection)
            .count();
        if waiting >= QUERIES_WAITING {
            return Err(Reject::new(
                ErrorCode::RateLimited,
                format!(
                    "{QUERIES_WAITING} queries of the lighting are waiting for their answers: ask again once one came"
                ),
            ));
        }
        Ok(())
    }

    /// Asks the lighting entity for the calculation surfaces of the project's rules in
    /// force for the joined `connection`'s query `id` (any role: it changes nothing). The
    /// answer goes to that connection only ([`Hub::surfaces_answered`]); rules that name no
    /// task area are answered at once with no surface. Refused: too many waiting
    /// (`rate-limited`), no lighting (`unavailable`).
    pub fn ask_surfaces(&mut self, connection: u64, id: u64) -> Result<(), Reject> {
        self.may_ask(connection)?;
        if self.rules.rules.task_area.is_empty() {
            let message = ServerMessage::Surfaces {
                id,
                scene_revision: self.session.scene().revision,
                surfaces: Vec::new(),
            };
            self.send_to(connection, &message);
            return Ok(());
        }
        let query = SurfacesQuery {
            query: self.next_query,
            rules: Box::new(self.rules.rules.clone()),
        };
        self.shapes
            .emit(Stimulus::Order(BusOrder::Surfaces(query)))
            .map_err(|e| {
                Reject::new(
                    ErrorCode::Unavailable,
                    format!("the lighting is not running: {e}"),
                )
            })?;
        self.queries.insert(
            self.next_query,
            Query {
                connection,
                id,
                asked: Instant::now(),
            },
        );
        self.next_query += 1;
        Ok(())
    }

    /// The lighting entity answered a surfaces query: the answer goes to its asker only,
    /// still connected, without the surfaces of task areas a `see` rule hides from it; no
    /// lighting becomes an `unavailable` error, a task area whose grid cannot be laid an
    /// `invalid` one, naming the query. An answer nobody waits for is dropped.
    fn surfaces_answered(&mut self, answer: SurfacesAnswer) {
        let Some(query) = self.queries.remove(&answer.query) else {
            return;
        };
        let message = match answer.result {
            Ok(mut measured) => {
                if let (true, Some(client)) = (
                    self.session.has_see_rules(),
                    self.clients.get(&query.connection),
                ) {
                    let hidden = self.session.hidden(&client.viewer);
                    measured.surfaces.retain(|s| !hidden.contains(&s.object));
                }
                ServerMessage::Surfaces {
                    id: query.id,
                    scene_revision: measured.scene_revision,
                    surfaces: measured.surfaces,
                }
            }
            Err(SurfacesError::Unavailable(reason)) => ServerMessage::Error {
                id: Some(query.id),
                code: ErrorCode::Unavailable,
                reason: format!("no calculation surfaces: {reason}"),
            },
            Err(SurfacesError::Invalid(reason)) => ServerMessage::Error {
                id: Some(query.id),
                code: ErrorCode::Invalid,
                reason: format!("no calculation surfaces: {reason}"),
            },
        };
        self.send_to(query.connection, &message);
    }

    /// The lighting entity answered an illuminance query: the answer goes to its asker
    /// only, still connected, as it may see it (the luminance of a surface a `see` rule
    /// hides from it is left out, as on no surface); no lighting becomes an `unavailable`
    /// error naming the query. An answer nobody waits for (its asker left) is dropped.
    fn answered(&mut self, answer: IlluminanceAnswer) {
        let Some(query) = self.queries.remove(&answer.query) else {
            return;
        };
        let message = match answer.result {
            Ok(lit) => {
                let hidden = match (&lit.object, self.clients.get(&query.connection)) {
                    (Some(object), Some(client)) => {
                        self.session.has_see_rules()
                            && self.session.hidden(&client.viewer).contains(object)
                    }
                    _ => false,
                };
                let lit = if hidden { lit.without_surface() } else { lit };
                ServerMessage::illuminance(query.id, &lit)
            }
            Err(reason) => ServerMessage::Error {
                id: Some(query.id),
                code: ErrorCode::Unavailable,
                reason: format!("no illuminance: {reason}"),
            },
        };
        self.send_to(query.connection, &message);
    }

    /// Queries waiting longer than [`QUERY_TIMEOUT`] get an `unavailable` error.
    fn expire_queries(&mut self) {
        let late: Vec<u64> = self
            .queries
            .iter()
            .filter(|(_, q)| q.asked.elapsed() >= QUERY_TIMEOUT)
            .map(|(n, _)| *n)
            .collect();
        for n in late {
            if let Some(q) = self.queries.remove(&n) {
                let message = ServerMessage::Error {
                    id: Some(q.id),
                    code: ErrorCode::Unavailable,
                    reason: format!(
                        "the lighting did not answer within {} s: ask again",
                        QUERY_TIMEOUT.as_secs()
                    ),
                };
                self.send_to(q.connection, &message);
            }
        }
    }

    /// The Expert checked a revision (its report already kept, [`ReportShelf`]): it is sent
    /// to every joined connection as each may see it.
    fn checked(&mut self, report: ExpertReport) {
        let message = |r: ExpertReport| {
            Arc::<str>::from(encode_server(&ServerMessage::Expert {
                scene_revision: r.scene_revision,
                report: r.report,
            }))
        };
        if self.session.has_see_rules() {
            let mut texts: HashMap<Viewer, Arc<str>> = HashMap::new();
            let mut slow = Vec::new();
            for (id, c) in &self.clients {
                let text = texts
                    .entry(c.viewer.clone())
                    .or_insert_with(|| message(self.filter_expert(&report, &c.viewer)))
                    .clone();
                if c.tx.try_send(Outgoing::Text(text)).is_err() {
                    slow.push(*id);
                }
            }
            self.drop_slow(slow);
        } else {
            self.send_text(message(report.clone()), None);
        }
        self.expert = Some(report);
    }
}

/// Where the session's sensor keeps the Expert's reports: a store connection of its own
/// (the hub's stays free for orders), the project's row.
pub(crate) struct ReportShelf {
    pub store: Store,
    pub project: ProjectId,
}

impl ReportShelf {
    /// Keeps a report with its scene revision; a failure is reported, not fatal (the
    /// report is computed again at the next start).
    fn keep(&mut self, report: &ExpertReport) {
        let kept = serde_json::to_string(&report.report)
            .map_err(|e| e.to_string())
            .and_then(|json| {
                self.store
                    .save_expert_report(self.project, report.scene_revision, &json)
                    .map_err(|e| e.to_string())
            });
        if let Err(e) = kept {
            eprintln!("provis serve: cannot keep the Expert's report: {e}");
        }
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
    if !hub.queries.is_empty() {
        hub.expire_queries();
    }
}

/// The session's shape-effector side: a thread that takes the lighting entity's texture
/// and status stimuli, its answers to lighting queries and the Expert's reports from
/// the bus. Texture stimuli are held until the status that follows them (same sender, so
/// in order) says which scene revision they light; a report is kept on `shelf` (a stored
/// project's), off the hub's lock, before it is sent. Ends when the hub is gone.
pub(crate) fn spawn_sensor(hub: Arc<Mutex<Hub>>, port: Port, mut shelf: Option<ReportShelf>) {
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
                    Stimulus::Report(report) => {
                        let Some(hub) = hub.upgrade() else {
                            return;
                        };
                        match report {
                            Report::Lighting(status) => {
                                lock(&hub).lit(std::mem::take(&mut textures), status.clone())
                            }
                            Report::Expert(report) => {
                                if let Some(shelf) = shelf.as_mut() {
                                    shelf.keep(report);
                                }
                                lock(&hub).checked(report.clone())
                            }
                            Report::Illuminance(answer) => lock(&hub).answered(answer.clone()),
                            Report::Surfaces(answer) => {
                                lock(&hub).surfaces_answered(answer.clone())
                            }
                        }
                    }
                    _ => {}
                }
            }
        });
    if let Err(e) = spawned {
        eprintln!("provis serve: cannot start the session's sensor: {e}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lighting::Bus;
    use crate::session::{Role, SessionConfig};
    use crate::store::tests::TempDir;
    use glam::Vec3;

    const ROOM: &str =
        "#VRML V2.0 utf8\nDEF Chair Transform { children [ Shape { geometry Box { } } ] }\n";

    fn room() -> scene::Scene {
        let world = vrml97::load_str("room.wrl", ROOM, &Default::default()).expect("parses");
        scene::vrml::from_world(&world, None, &Default::default()).expect("imports")
    }

    fn mv(x: f32) -> Order {
        Order::Move {
            object: "Chair".into(),
            transform: scene::Transform::from_translation(Vec3::new(x, 0.0, 0.0)),
        }
    }

    fn x_of(scene: &scene::Scene) -> f32 {
        let id = scene.find("Chair").expect("chair");
        scene.get(id).expect("object").transform.translation.x
    }

    /// A full disk: the order is refused with `unavailable`, the session is back to what
    /// is stored, nothing is broadcast; once there is room again, orders are kept.
    #[test]
    fn a_failed_write_rolls_the_session_back_to_the_store() {
        let dir = TempDir::new("hub-full");
        let mut store = Store::open(&dir.0).expect("opens");
        let id = store.create_project("room", &room()).expect("imports");
        let bus = Bus::in_process();
        let port = bus
            .port(
                "session",
                viper::EntityKind::InvisibleService,
                viper::Sensors::of(&[]),
            )
            .expect("port");
        let session = Session::new(room(), SessionConfig::default());
        let mut hub = Hub::new(session, port, Instant::now());
        let (ana, _) = hub
            .session
            .join("Ana", Role::Designer, hub.now())
            .expect("joins");
        let (tx, mut rx) = mpsc::channel(64);
        hub.register(
            1,
            Client {
                user: ana,
                viewer: Viewer {
                    role: Role::Designer,
                    name: Some("Ana".into()),
                },
                tx,
                dropped: Arc::default(),
            },
        );
        hub.durable = Some(Durable {
            store,
            project: id,
            name: "room".into(),
            broken: None,
        });
        hub.order(ana, mv(1.0)).expect("kept");
        assert!(rx.try_recv().is_ok(), "the applied event was broadcast");
        while rx.try_recv().is_ok() {}

        // The disk is full: an edit adding many objects needs pages that are not there.
        let store = &hub.durable.as_ref().expect("durable").store;
        store.limit_pages(store.pages());
        let mut tree = String::from("#VRML V2.0 utf8\n");
        for k in 0..400 {
            tree.push_str(&format!(
                "DEF Box{k} Transform {{ translation {k} 0 0 children [ Shape {{ geometry Box {{ }} }} ] }}\n"
            ));
        }
        let reject = hub.order(ana, Order::Edit { tree }).expect_err("refused");
        assert_eq!(reject.code, ErrorCode::Unavailable, "{}", reject.reason);
        assert!(hub.session.scene().find("Box0").is_none(), "rolled back");
        assert_eq!(x_of(hub.session.scene()), 1.0);
        assert!(rx.try_recv().is_err(), "nothing unstored was announced");
        let chat = hub.order(
            ana,
            Order::Chat {
                text: "x".repeat(1900),
            },
        );
        if let Err(r) = &chat {
            assert_eq!(r.code, ErrorCode::Unavailable);
            assert!(
                hub.session.snapshot().chat.is_empty(),
                "the line is not kept"
            );
        }

        // Room again: orders are kept, and a reload shows exactly what was accepted.
        let store = &hub.durable.as_ref().expect("durable").store;
        store.limit_pages(1 << 20);
        hub.order(ana, mv(2.0)).expect("kept again");
        let d = hub.durable.as_ref().expect("durable");
        let loaded = d.store.load("room", 50).expect("loads");
        assert_eq!(x_of(&loaded.scene), 2.0);
        assert!(loaded.scene.find("Box0").is_none());
        assert_eq!(&loaded.scene, hub.session.scene());
        assert_eq!(loaded.chat.len(), usize::from(chat.is_ok()));
    }

    /// A hub on an in-process bus where nobody answers, with Ana and Bob joined as viewers
    /// on connections 0 and 1: the bus, the hub and their connections' receivers.
    fn two_viewers() -> (Bus, Hub, Vec<mpsc::Receiver<Outgoing>>) {
        let bus = Bus::in_process();
        let port = bus
            .port(
                "session",
                viper::EntityKind::InvisibleService,
                viper::Sensors::of(&[]),
            )
            .expect("port");
        let mut hub = Hub::new(
            Session::new(room(), SessionConfig::default()),
            port,
            Instant::now(),
        );
        let mut rxs = Vec::new();
        for (k, name) in ["Ana", "Bob"].into_iter().enumerate() {
            let (user, _) = hub
                .session
                .join(name, Role::Viewer, hub.now())
                .expect("joins");
            let (tx, rx) = mpsc::channel(64);
            let viewer = Viewer::of(hub.session.avatar(user).expect("present"));
            hub.register(
                k as u64,
                Client {
                    user,
                    viewer,
                    tx,
                    dropped: Arc::default(),
                },
            );
            rxs.push(rx);
        }
        (bus, hub, rxs)
    }

    /// Surfaces queries: rules without task areas answered at once with none; with task
    /// areas sent on the bus with the rules in force, capped with the illuminance queries;
    /// the answer to its asker only; each refusal with its code.
    #[test]
    fn surfaces_queries_are_answered_capped_and_refused_with_their_codes() {
        let (_bus, mut hub, mut rxs) = two_viewers();
        let reject = hub.ask_surfaces(7, 1).expect_err("no such connection");
        assert_eq!(reject.code, ErrorCode::NotJoined);
        // No task area: none, at once, nothing waiting.
        hub.ask_surfaces(0, 3).expect("answered");
        let none: serde_json::Value = serde_json::from_str(&text(&mut rxs[0])).expect("JSON");
        assert_eq!(
            none,
            serde_json::json!({"type": "surfaces", "id": 3, "scene_revision": 0, "surfaces": []})
        );
        assert!(hub.queries.is_empty());

        hub.rules.rules =
            expert::Rules::from_toml("[[task-area]]\nobject = \"Chair\"\nem_lux = 300\n")
                .expect("rules");
        for id in 0..QUERIES_WAITING as u64 - 1 {
            hub.ask_surfaces(0, id).expect("asked");
        }
        hub.ask_illuminance(0, 50, [0.0; 3], [0.0, 1.0, 0.0])
            .expect("asked");
        let reject = hub.ask_surfaces(0, 99).expect_err("too many waiting");
        assert_eq!(reject.code, ErrorCode::RateLimited);
        hub.ask_surfaces(1, 4).expect("Bob's own");
        let bobs = *hub
            .queries
            .iter()
            .find(|(_, q)| q.connection == 1)
            .expect("Bob's")
            .0;
        let surface = |object: &str| crate::lighting::GridSurface {
            name: object.into(),
            object: object.into(),
            kind: "task".into(),
            quantity: String::new(),
            em_lux: 320.0,
            emin_lux: 250.0,
            emax_lux: 400.0,
            u0: 0.78,
            required: crate::lighting::grids::Requirement {
                em_lux: 300.0,
                u0: 0.4,
            },
            em_pass: true,
            u0_pass: true,
            grid: crate::lighting::grids::Grid {
                counts: [1, 1],
                origin: [0.0; 3],
                u: [1.0, 0.0, 0.0],
                v: [0.0, 0.0, 1.0],
                size_m: [0.5, 0.5],
                spacing_m: [0.5, 0.5],
                hole: None,
            },
            points: Vec::new(),
            isolines: Vec::new(),
        };
        hub.surfaces_answered(SurfacesAnswer {
            query: bobs,
            result: Ok(crate::lighting::Surfaces {
                scene_revision: 0,
                surfaces: vec![surface("Chair")],
            }),
        });
        let answer: serde_json::Value = serde_json::from_str(&text(&mut rxs[1])).expect("JSON");
        assert_eq!(
            (answer["type"].as_str(), answer["id"].as_u64()),
            (Some("surfaces"), Some(4))
        );
        assert_eq!(answer["surfaces"][0]["em_lux"], 320.0);
        assert!(rxs[0].try_recv().is_err(), "not to Ana");

        // Refusals: no lighting, a grid that cannot be laid.
        let mut anas: Vec<u64> = hub
            .queries
            .iter()
            .filter(|(_, q)| q.connection == 0)
            .map(|(n, _)| *n)
            .collect();
        anas.sort_unstable();
        for (n, error, code) in [
            (
                anas[0],
                SurfacesError::Unavailable("no lighting solution yet".into()),
                "unavailable",
            ),
            (
                anas[1],
                SurfacesError::Invalid("no object named Chair".into()),
                "invalid",
            ),
        ] {
            hub.surfaces_answered(SurfacesAnswer {
                query: n,
                result: Err(error),
            });
            let e: serde_json::Value = serde_json::from_str(&text(&mut rxs[0])).expect("JSON");
            assert_eq!(
                (e["type"].as_str(), e["code"].as_str()),
                (Some("error"), Some(code))
            );
            assert!(e["reason"]
                .as_str()
                .unwrap()
                .starts_with("no calculation surfaces: "));
        }
    }

    /// Illuminance queries on a bus where nobody answers: checked, capped per connection,
    /// expired with an `unavailable` error to their asker only, forgotten with their
    /// connection; an answer goes to its asker, an `Err` as an error naming the query.
    #[test]
    fn illuminance_queries_are_routed_capped_and_expired() {
        let (_bus, mut hub, mut rxs) = two_viewers();
        let up = [0.0, 1.0, 0.0];
        let reject = hub
            .ask_illuminance(0, 1, [0.0; 3], [0.0; 3])
            .expect_err("a zero normal");
        assert_eq!(reject.code, ErrorCode::Invalid);
        let reject = hub
            .ask_illuminance(7, 1, [0.0; 3], up)
            .expect_err("no such connection");
        assert_eq!(reject.code, ErrorCode::NotJoined);
        for id in 0..QUERIES_WAITING as u64 {
            hub.ask_illuminance(0, id, [0.0; 3], up).expect("asked");
        }
        let reject = hub
            .ask_illuminance(0, 99, [0.0; 3], up)
            .expect_err("too many waiting");
        assert_eq!(reject.code, ErrorCode::RateLimited);
        // Bob's own query is not held up by Ana's.
        hub.ask_illuminance(1, 5, [1.0, 0.0, 0.0], up)
            .expect("asked");
        let bobs = *hub
            .queries
            .iter()
            .find(|(_, q)| q.connection == 1)
            .expect("Bob's")
            .0;

        // Answers go to their askers only.
        let lit = crate::lighting::PointLighting {
            scene_revision: 0,
            lux: 412.5,
            rgb: [412.5; 3],
            luminance: Some(39.375),
            reflectance: Some(0.3),
            object: Some("Chair".into()),
        };
        hub.answered(IlluminanceAnswer {
            query: bobs,
            result: Ok(lit),
        });
        let answer: serde_json::Value = serde_json::from_str(&text(&mut rxs[1])).expect("JSON");
        assert_eq!(answer["type"], "illuminance");
        assert_eq!(
            (answer["id"].as_u64(), answer["lux"].as_f64()),
            (Some(5), Some(412.5))
        );
        assert!(rxs[0].try_recv().is_err(), "not to Ana");
        let anas = *hub.queries.keys().min().expect("Ana's");
        hub.answered(IlluminanceAnswer {
            query: anas,
            result: Err("no lighting solution yet".into()),
        });
        let error: serde_json::Value = serde_json::from_str(&text(&mut rxs[0])).expect("JSON");
        assert_eq!(error["type"], "error");
        assert_eq!(
            (error["id"].as_u64(), error["code"].as_str()),
            (Some(0), Some("unavailable"))
        );
        // Answered once: a second answer is dropped.
        hub.answered(IlluminanceAnswer {
            query: anas,
            result: Err("again".into()),
        });
        assert!(rxs[0].try_recv().is_err());

        // Past the timeout: an error to Ana for one of hers, none for the others yet.
        let late = *hub.queries.keys().max().expect("one left");
        let q = hub.queries.get_mut(&late).expect("kept");
        q.asked = q
            .asked
            .checked_sub(QUERY_TIMEOUT)
            .expect("a clock past a minute");
        hub.expire_queries();
        let expired: serde_json::Value = serde_json::from_str(&text(&mut rxs[0])).expect("JSON");
        assert_eq!(expired["code"], "unavailable");
        assert!(expired["reason"]
            .as_str()
            .unwrap()
            .contains("did not answer"));
        assert!(rxs[0].try_recv().is_err());
        assert_eq!(hub.queries.len(), QUERIES_WAITING - 2);
        // Ana goes: her queries with her.
        hub.unregister(0);
        assert!(hub.queries.is_empty());
    }

    fn text(rx: &mut mpsc::Receiver<Outgoing>) -> Arc<str> {
        match rx.try_recv() {
            Ok(Outgoing::Text(t)) => t,
            other => panic!("no text: {other:?}"),
        }
    }

    /// Without `see` rules an event is encoded once for everyone; with them once per
    /// distinct view (Bob and Cy, who see the same, share one text), and a resume gives
    /// each tracked viewer what they were sent.
    #[test]
    fn events_are_encoded_once_per_distinct_view() {
        let bus = Bus::in_process();
        let port = bus
            .port(
                "session",
                viper::EntityKind::InvisibleService,
                viper::Sensors::of(&[]),
            )
            .expect("port");
        let mut hub = Hub::new(
            Session::new(room(), SessionConfig::default()),
            port,
            Instant::now(),
        );
        let mut rxs = Vec::new();
        let mut ids = Vec::new();
        for (k, (name, role)) in [
            ("Ada", Role::Admin),
            ("Ana", Role::Designer),
            ("Bob", Role::Designer),
            ("Cy", Role::Designer),
        ]
        .into_iter()
        .enumerate()
        {
            let (user, _) = hub.session.join(name, role, hub.now()).expect("joins");
            let (tx, rx) = mpsc::channel(64);
            let viewer = Viewer::of(hub.session.avatar(user).expect("present"));
            hub.register(
                k as u64,
                Client {
                    user,
                    viewer,
                    tx,
                    dropped: Arc::default(),
                },
            );
            rxs.push(rx);
            ids.push(user);
        }
        let (ada, ana) = (ids[0], ids[1]);
        hub.order(ana, mv(1.0)).expect("moves");
        let first: Vec<Arc<str>> = rxs.iter_mut().map(text).collect();
        assert!(first.iter().all(|t| Arc::ptr_eq(t, &first[0])), "one text");

        let see = crate::session::Protection {
            see: Some(crate::session::Rule {
                role: None,
                users: vec!["Ana".into()],
            }),
            ..Default::default()
        };
        let protect = Order::Protect {
            object: "Chair".into(),
            profile: Some(see),
        };
        let revision = hub.order(ada, protect).expect("protects").revision;
        let texts: Vec<Arc<str>> = rxs.iter_mut().map(text).collect();
        assert!(Arc::ptr_eq(&texts[0], &texts[1]), "Ada and Ana: the event");
        assert!(Arc::ptr_eq(&texts[2], &texts[3]), "Bob and Cy: one text");
        assert!(texts[0].contains("protected") && texts[2].contains("Remove"));

        let moved = hub.order(ana, mv(2.0)).expect("moves").revision;
        let texts: Vec<Arc<str>> = rxs.iter_mut().map(text).collect();
        assert!(Arc::ptr_eq(&texts[0], &texts[1]) && Arc::ptr_eq(&texts[2], &texts[3]));
        assert!(texts[0].contains("SetTransform") && !texts[2].contains("Chair"));

        let bob = Viewer {
            role: Role::Designer,
            name: Some("Bob".into()),
        };
        let missed = hub.missed_since(revision - 1, &bob).expect("kept for Bob");
        assert_eq!(missed.len(), 2);
        assert!(missed[0].contains("Remove") && Arc::ptr_eq(&missed[1], &texts[2]));
        let stranger = Viewer {
            role: Role::Designer,
            name: Some("Zed".into()),
        };
        assert!(
            hub.missed_since(revision - 1, &stranger).is_none(),
            "never tracked"
        );
        assert!(
            hub.missed_since(moved, &stranger).is_some(),
            "nothing missed"
        );
        // The move before any see rule was sent alike to all: kept once.
        let all = hub.missed_since(revision - 2, &bob).expect("kept for Bob");
        assert_eq!(all.len(), 3);
        assert!(Arc::ptr_eq(&all[0], &first[0]));
        let all = hub.missed_since(revision - 2, &stranger);
        assert!(all.is_none(), "filtered events were not kept for Zed");
    }
}
