//! One WebSocket connection (docs/protocol.md): a task reading client messages and a task
//! writing what the hub queued. Nothing a client sends ends the connection except what
//! the protocol says: `bye`, an `unsupported-version` or refused `hello`, a kick.

use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Instant;

use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Extension, State};
use axum::http::HeaderMap;
use axum::response::{IntoResponse, Response};
use futures_util::{SinkExt, StreamExt};
use tokio::sync::{mpsc, Notify};

use super::auth::{self, Gate, Identity};
use super::hub::{lock, Client, Outgoing, OUTBOX_CAPACITY};
use super::projects::{Live, ProjectName, Unavailable};
use super::rate::{self, Limits};
use super::AppState;
use crate::protocol::{decode_client, encode_server, ClientMessage, ErrorCode, ServerMessage};
use crate::protocol::{Resume, MAX_MESSAGE_BYTES, VERSION};
use crate::session::{Order, Role, UserId, Viewer};

/// Frames larger than this close the connection (the WebSocket layer's own limit);
/// messages between [`MAX_MESSAGE_BYTES`] and it get a `too-large` error and the
/// connection goes on.
pub(crate) const MAX_FRAME_BYTES: usize = 4 * MAX_MESSAGE_BYTES;

/// `GET /ws` (and `/p/NAME/ws`). The project is opened at `hello`, once its user is known
/// to be let in (an upgrade without credentials costs no project an opening).
pub(crate) async fn route(
    ws: WebSocketUpgrade,
    State(app): State<AppState>,
    asked: Option<Extension<ProjectName>>,
    headers: HeaderMap,
) -> Response {
    let asked = asked.map(|Extension(p)| p);
    let project = app.projects.name_of(asked.as_ref()).map(str::to_string);
    if let Some(p) = &project {
        if !app.projects.has(p) {
            return Unavailable::Unknown(p.clone()).into_response();
        }
    }
    // The credential of the upgrade request (cookie or Bearer), checked once here.
    let identity = auth::identify(&app.gate, &headers, project.as_deref());
    ws.max_message_size(MAX_FRAME_BYTES)
        .max_frame_size(MAX_FRAME_BYTES)
        .on_upgrade(move |socket| connection(socket, app, asked, project, identity))
}

/// The reader's state.
struct Connection {
    id: u64,
    /// The project asked for (`None`: the default).
    asked: Option<ProjectName>,
    /// Its name (`None` on a server in memory).
    project: Option<String>,
    /// The project, once joined.
    live: Option<Arc<Live>>,
    user: Option<UserId>,
    tx: mpsc::Sender<Outgoing>,
    dropped: Arc<Notify>,
    limits: Limits,
    /// Who the upgrade request's credential names (servers with accounts).
    identity: Option<Identity>,
}

impl Connection {
    /// Queues a reply to this connection only. A full queue means the client reads
    /// nothing: the reply is dropped (the hub drops such clients on the next broadcast).
    fn reply(&self, message: &ServerMessage) {
        let _ = self
            .tx
            .try_send(Outgoing::Text(encode_server(message).into()));
    }

    fn error(&self, id: Option<u64>, code: ErrorCode, reason: impl Into<String>) {
        self.reply(&ServerMessage::Error {
            id,
            code,
            reason: reason.into(),
        });
    }
}

/// Whether to go on reading.
#[derive(PartialEq, Eq)]
enum Flow {
    Continue,
    Close,
    /// An `edit` order: its tree is read off the session's lock, then applied.
    Edit {
        id: u64,
        user: UserId,
        tree: String,
    },
    /// A `hello` let in: the project is opened (if it is not yet), then joined.
    Join(Box<Join>),
}

/// Who joins, once let in.
#[derive(PartialEq, Eq)]
struct Join {
    name: String,
    role: Role,
    account: Option<String>,
    resume: Option<Resume>,
}

async fn connection(
    socket: WebSocket,
    app: AppState,
    asked: Option<ProjectName>,
    project: Option<String>,
    identity: Option<Identity>,
) {
    let (mut sink, mut stream) = socket.split();
    let (tx, mut rx) = mpsc::channel::<Outgoing>(OUTBOX_CAPACITY);
    let writer = tokio::spawn(async move {
        while let Some(out) = rx.recv().await {
            match out {
                Outgoing::Text(text) => {
                    if sink
                        .send(Message::Text(text.as_ref().into()))
                        .await
                        .is_err()
                    {
                        break;
                    }
                }
                Outgoing::Ping => {
                    if sink.send(Message::Ping(Default::default())).await.is_err() {
                        break;
                    }
                }
                Outgoing::Close => {
                    let _ = sink.send(Message::Close(None)).await;
                    break;
                }
            }
        }
    });
    let mut conn = Connection {
        id: app.next_connection.fetch_add(1, Ordering::Relaxed),
        asked,
        project,
        live: None,
        user: None,
        tx,
        dropped: Arc::new(Notify::new()),
        limits: Limits::new(Instant::now()),
        identity,
    };
    let hello_by = tokio::time::Instant::now() + app.hello_timeout;
    // Pings keep the connection known to be alive (browsers answer them by themselves); a
    // peer from which nothing arrives for `idle_timeout` is gone (a laptop closed, a
    // network lost) and gives its place in the session back.
    let mut pings = tokio::time::interval_at(
        tokio::time::Instant::now() + app.ping_interval,
        app.ping_interval,
    );
    let mut heard = tokio::time::Instant::now();
    loop {
        let dropped = conn.dropped.clone();
        let joined = conn.user.is_some();
        let frame = tokio::select! {
            frame = stream.next() => frame,
            _ = dropped.notified() => break,
            // Silent before `hello`: closed, with a reason.
            _ = tokio::time::sleep_until(hello_by), if !joined => {
                conn.error(None, ErrorCode::NotJoined, "no hello in time: closing");
                break;
            }
            _ = pings.tick() => {
                if heard.elapsed() >= app.idle_timeout {
                    break;
                }
                let _ = conn.tx.try_send(Outgoing::Ping);
                continue;
            }
        };
        heard = tokio::time::Instant::now();
        let flow = match frame {
            Some(Ok(Message::Text(text))) => match on_text(&app, &mut conn, text.as_str()) {
                Flow::Edit { id, user, tree } => {
                    edit(&conn, id, user, tree).await;
                    Flow::Continue
                }
                Flow::Join(join) => match app.projects.get(conn.asked.as_ref()).await {
                    Ok(live) => self::join(live, &mut conn, *join),
                    Err(e) => {
                        let why = match e {
                            Unavailable::Unknown(name) => format!("no project '{name}' here"),
                            Unavailable::Failed(why) => why,
                        };
                        conn.error(None, ErrorCode::Unavailable, why);
                        let _ = conn.tx.try_send(Outgoing::Close);
                        Flow::Close
                    }
                },
                flow => flow,
            },
            Some(Ok(Message::Binary(_))) => {
                conn.error(
                    None,
                    ErrorCode::Malformed,
                    "binary frames are not part of the Provis protocol: send JSON in text frames",
                );
                Flow::Continue
            }
            Some(Ok(Message::Ping(_) | Message::Pong(_))) => Flow::Continue,
            Some(Ok(Message::Close(_))) | Some(Err(_)) | None => Flow::Close,
        };
        if flow == Flow::Close {
            break;
        }
    }
    if let Some(live) = &conn.live {
        lock(&live.hub).disconnect(conn.id);
    }
    let _ = conn.tx.try_send(Outgoing::Close);
    drop(conn);
    let _ = writer.await;
}

/// An `edit` order: what reading the tree needs is taken under the session's lock, the
/// tree is read on a blocking thread without it (a costly tree holds nobody else up), and
/// the batch is applied under the lock on the scene as it is then.
async fn edit(conn: &Connection, id: u64, user: UserId, tree: String) {
    let Some(app) = conn.live.clone() else {
        return conn.error(Some(id), ErrorCode::NotJoined, "send hello first");
    };
    let prepared = lock(&app.hub).session.prepare_edit(user);
    let cx = match prepared {
        Ok(cx) => cx,
        Err(reject) => return conn.error(Some(id), reject.code, reject.reason),
    };
    // Past its time budget the tree is refused at once; the reading thread ends on its own
    // (its work is bounded by the budgets of bytes, objects and polygons).
    let (budget, too_slow) = (cx.time_budget(), cx.too_slow());
    let reading = tokio::task::spawn_blocking(move || cx.parse(&tree));
    let Ok(parsed) = tokio::time::timeout(budget, reading).await else {
        return conn.error(Some(id), too_slow.code, too_slow.reason);
    };
    let batch = match parsed {
        Ok(Ok(batch)) => batch,
        Ok(Err(reject)) => return conn.error(Some(id), reject.code, reject.reason),
        Err(e) => {
            return conn.error(
                Some(id),
                ErrorCode::Invalid,
                format!("the modification tree could not be read: {e}"),
            )
        }
    };
    let result = lock(&app.hub).edit(user, batch);
    match result {
        Ok(accepted) => conn.reply(&ServerMessage::Accepted {
            id,
            revision: accepted.revision,
        }),
        Err(reject) => conn.error(Some(id), reject.code, reject.reason),
    }
}

fn on_text(app: &AppState, conn: &mut Connection, text: &str) -> Flow {
    let message = match decode_client(text) {
        Ok(m) => m,
        Err(e) => {
            conn.reply(&e.reply());
            return if e.code == ErrorCode::UnsupportedVersion {
                let _ = conn.tx.try_send(Outgoing::Close);
                Flow::Close
            } else {
                Flow::Continue
            };
        }
    };
    // Rate limits (`rate`): every message, and chat lines apart.
    let now = Instant::now();
    let id = match &message {
        ClientMessage::Order { id, .. }
        | ClientMessage::Illuminance { id, .. }
        | ClientMessage::Surfaces { id }
        | ClientMessage::Ping { id } => Some(*id),
        _ => None,
    };
    let chat = matches!(
        &message,
        ClientMessage::Order {
            order: Order::Chat { .. },
            ..
        }
    );
    if !conn.limits.messages.admit(now) || (chat && !conn.limits.chat.admit(now)) {
        let what = if chat { "chat lines" } else { "messages" };
        let (burst, rate) = if chat { rate::CHAT } else { rate::MESSAGES };
        conn.error(
            id,
            ErrorCode::RateLimited,
            format!("too many {what}: at most {burst} at once, then {rate} a second"),
        );
        return Flow::Continue;
    }
    match message {
        ClientMessage::Hello {
            name,
            role,
            token,
            resume,
            ..
        } => {
            if conn.user.is_some() {
                conn.error(None, ErrorCode::AlreadyJoined, "this connection has joined");
                return Flow::Continue;
            }
            let (name, role, account) = match app.gate.as_ref() {
                Gate::Open { max_role } => {
                    (name, role.unwrap_or(Role::Participant).min(*max_role), None)
                }
                Gate::Accounts(accounts) => {
                    let project = conn.project.as_deref().unwrap_or_default();
                    let who = conn
                        .identity
                        .clone()
                        .or_else(|| token.as_deref().and_then(|t| accounts.identify(t, project)));
                    let Some(who) = who else {
                        conn.error(
                            None,
                            ErrorCode::Unauthorized,
                            "this server lets in its users only: open your invitation link, or send hello with your token",
                        );
                        let _ = conn.tx.try_send(Outgoing::Close);
                        return Flow::Close;
                    };
                    // One may ask for less than one's role, never more.
                    let role = role.map_or(who.role, |r| r.min(who.role));
                    (who.name.clone(), role, Some(who.name))
                }
            };
            Flow::Join(Box::new(Join {
                name,
                role,
                account,
                resume,
            }))
        }
        ClientMessage::Order { id, order } => {
            let Some(user) = conn.user else {
                conn.error(Some(id), ErrorCode::NotJoined, "send hello first");
                return Flow::Continue;
            };
            if let Order::Edit { tree } = order {
                return Flow::Edit { id, user, tree };
            }
            let Some(live) = &conn.live else {
                conn.error(Some(id), ErrorCode::NotJoined, "send hello first");
                return Flow::Continue;
            };
            let mut hub = lock(&live.hub);
            match hub.order(user, order) {
                Ok(accepted) => {
                    conn.reply(&ServerMessage::Accepted {
                        id,
                        revision: accepted.revision,
                    });
                }
                Err(reject) => conn.error(Some(id), reject.code, reject.reason),
            }
            Flow::Continue
        }
        ClientMessage::Illuminance { id, point, normal } => {
            // Every role may read the lighting: it changes nothing. The answer comes from
            // the lighting entity, through the hub, to this connection only.
            let Some(live) = conn.live.as_ref().filter(|_| conn.user.is_some()) else {
                conn.error(Some(id), ErrorCode::NotJoined, "send hello first");
                return Flow::Continue;
            };
            let asked = lock(&live.hub).ask_illuminance(conn.id, id, point, normal);
            if let Err(reject) = asked {
                conn.error(Some(id), reject.code, reject.reason);
            }
            Flow::Continue
        }
        ClientMessage::Surfaces { id } => {
            // Every role may read the lighting, as for illuminance queries.
            let Some(live) = conn.live.as_ref().filter(|_| conn.user.is_some()) else {
                conn.error(Some(id), ErrorCode::NotJoined, "send hello first");
                return Flow::Continue;
            };
            let asked = lock(&live.hub).ask_surfaces(conn.id, id);
            if let Err(reject) = asked {
                conn.error(Some(id), reject.code, reject.reason);
            }
            Flow::Continue
        }
        ClientMessage::Ping { id } => {
            conn.reply(&ServerMessage::Pong { id });
            Flow::Continue
        }
        ClientMessage::Bye => {
            if conn.user.is_none() {
                conn.error(None, ErrorCode::NotJoined, "bye before hello");
                return Flow::Continue;
            }
            let _ = conn.tx.try_send(Outgoing::Close);
            Flow::Close
        }
    }
}

/// Joins the project's session once `hello` was let in: the welcome (a snapshot, or what a
/// reconnecting client missed), the lighting status, the Expert's report, then the events
/// as they come.
fn join(live: Arc<Live>, conn: &mut Connection, join: Join) -> Flow {
    let Join {
        name,
        role,
        account,
        resume,
    } = join;
    let mut hub = lock(&live.hub);
    if account.as_ref().is_some_and(|a| hub.banned.contains(a)) {
        conn.error(
            None,
            ErrorCode::Forbidden,
            "an admin removed you from this session",
        );
        let _ = conn.tx.try_send(Outgoing::Close);
        return Flow::Close;
    }
    let now = hub.now();
    match hub.session.join_account(&name, role, account.clone(), now) {
        Ok((user, events)) => {
            conn.user = Some(user);
            if let Some(account) = account {
                hub.accounts.insert(user, account);
            }
            // The others get the join now (and it is kept for resuming clients).
            hub.broadcast(&events, Some(conn.id));
            // A reconnecting client of this run gets what it missed, when it is all still
            // kept; anyone else a snapshot (which holds the join). Both as this user may
            // see them (the `see` rules).
            let viewer = hub.session.avatar(user).map_or(
                Viewer {
                    role,
                    name: Some(name),
                },
                Viewer::of,
            );
            let missed = resume
                .filter(|r| r.epoch == hub.epoch)
                .and_then(|r| hub.missed_since(r.revision, &viewer))
                .filter(|m| m.len() + 64 < OUTBOX_CAPACITY);
            let resumed = missed.is_some();
            conn.reply(&ServerMessage::Welcome {
                v: VERSION,
                user,
                role,
                epoch: hub.epoch.clone(),
                snapshot: (!resumed).then(|| Box::new(hub.session.snapshot_for(&viewer))),
                resumed,
            });
            for text in missed.unwrap_or_default() {
                let _ = conn.tx.try_send(Outgoing::Text(text));
            }
            if let Some(status) = hub.lighting() {
                conn.reply(&ServerMessage::Lighting {
                    status: status.clone(),
                });
            }
            if let Some(r) = hub.expert_for(&viewer) {
                conn.reply(&ServerMessage::Expert {
                    scene_revision: r.scene_revision,
                    report: r.report,
                });
            }
            hub.register(
                conn.id,
                Client {
                    user,
                    viewer,
                    tx: conn.tx.clone(),
                    dropped: conn.dropped.clone(),
                },
            );
            drop(hub);
            conn.live = Some(live);
            Flow::Continue
        }
        Err(reject) => {
            conn.error(None, reject.code, reject.reason);
            let _ = conn.tx.try_send(Outgoing::Close);
            Flow::Close
        }
    }
}
