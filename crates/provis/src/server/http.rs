//! The HTTP routes besides the WebSocket: the scene for display, the lighting status and
//! the radiosity textures (formats in viewer/SERVER_API.md; the bodies are built in
//! [`super::mesh`] and [`super::texture`]).

use axum::body::Body;
use axum::extract::{Path, Query, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};

use super::auth::{self, Gate};
use super::hub::lock;
use super::mesh::scene_mesh_without;
use super::projects::{project_path, Current, Live};
use super::texture::{encode_png, encode_texture, encode_texture_delta, TextureFormat};
use super::AppState;
use crate::expert_entity::ExpertReport;
use crate::session::{hidden_objects, prune_hidden, Hidden, Role, Viewer};
use crate::store::{Store, StoreError};

/// Who a request is from, for the `see` rules of project `live`: the credential's user;
/// under an open gate (no identity) the role-less view of the server's highest role.
pub(crate) fn viewer(app: &AppState, live: &Live, headers: &HeaderMap) -> Viewer {
    match (
        auth::identify(&app.gate, headers, live.name.as_deref()),
        app.gate.as_ref(),
    ) {
        (Some(who), _) => Viewer {
            role: who.role,
            name: Some(who.name),
        },
        (None, Gate::Open { max_role }) => Viewer {
            role: *max_role,
            name: None,
        },
        // (`auth::require` lets no request without a credential through.)
        (None, Gate::Accounts(_)) => Viewer {
            role: Role::Viewer,
            name: None,
        },
    }
}

/// What is hidden from the requester now.
fn hidden_now(live: &Live, viewer: &Viewer) -> Hidden {
    lock(&live.hub).session.hidden(viewer)
}

fn json<T: Serialize>(value: &T, cache: &'static str) -> Response {
    match serde_json::to_vec(value) {
        Ok(body) => (
            [
                (header::CONTENT_TYPE, "application/json"),
                (header::CACHE_CONTROL, cache),
            ],
            body,
        )
            .into_response(),
        Err(e) => (StatusCode::INTERNAL_SERVER_ERROR, e.to_string()).into_response(),
    }
}

/// `GET /api/scene`.
pub(crate) async fn scene(
    State(state): State<AppState>,
    Current(app): Current,
    headers: HeaderMap,
) -> Response {
    let layout = app.textures.layout();
    let viewer = viewer(&state, &app, &headers);
    let mesh = {
        let hub = lock(&app.hub);
        let hidden = hub.session.hidden(&viewer);
        scene_mesh_without(hub.session.scene(), &layout, &hidden)
    };
    json(&mesh, "no-cache")
}

/// `GET /api/lighting`.
pub(crate) async fn lighting(Current(app): Current) -> Response {
    // What the WebSocket clients were told last (the hub's, in event order).
    let status = lock(&app.hub).lighting().cloned();
    json(&status, "no-cache")
}

/// The query of `GET /api/expert`.
#[derive(Debug, Deserialize)]
pub(crate) struct ExpertQuery {
    /// A scene revision whose kept report is asked for (default: the latest report).
    revision: Option<u64>,
}

/// `GET /api/expert` (`?revision=N`): the Expert's latest report, or the one kept for
/// scene revision N (a stored project's), as the requester may see it; `null` before the
/// first check, 404 for a revision with no report.
pub(crate) async fn expert(
    State(state): State<AppState>,
    Current(app): Current,
    Query(query): Query<ExpertQuery>,
    headers: HeaderMap,
) -> Response {
    let viewer = viewer(&state, &app, &headers);
    let hub = lock(&app.hub);
    let Some(revision) = query.revision else {
        return json(&hub.expert_for(&viewer), "no-cache");
    };
    let kept = match (&hub.expert, hub.durable.as_ref()) {
        (Some(latest), _) if latest.scene_revision == revision => Ok(Some(latest.clone())),
        (_, Some(d)) => d
            .store
            .expert_report(d.project, Some(revision))
            .map_err(|e| e.to_string())
            .and_then(|found| {
                found
                    .map(|(scene_revision, text)| {
                        serde_json::from_str(&text)
                            .map(|report| ExpertReport {
                                scene_revision,
                                report,
                            })
                            .map_err(|e| format!("the kept report does not read back: {e}"))
                    })
                    .transpose()
            }),
        (_, None) => Ok(None),
    };
    match kept {
        Ok(Some(report)) => json(&hub.filter_expert(&report, &viewer), "no-cache"),
        Ok(None) => (
            StatusCode::NOT_FOUND,
            format!("no report of the Expert on scene revision {revision}"),
        )
            .into_response(),
        Err(e) => (StatusCode::INTERNAL_SERVER_ERROR, e).into_response(),
    }
}

/// The query of a texture request.
#[derive(Debug, Deserialize)]
pub(crate) struct TextureQuery {
    format: Option<String>,
    /// An older version the client shows: answer with the delta from it.
    since: Option<String>,
}

fn bad_request(message: String) -> Response {
    (StatusCode::BAD_REQUEST, message).into_response()
}

/// `GET /textures/{name}/{version}` (and `{version}.png`). Object names may hold `/`
/// (`Desk1/Top/Shape1`): the version is the last segment, the name everything before it,
/// percent-encoded or not. `?format=f32|f16|rgb9e5` chooses the texels' encoding;
/// `?since=N` (N older than the version) asks for the delta from version N (`PVTD`), the
/// whole atlas (`PVTX`) when N is no longer kept, differs in size or the delta would not be
/// smaller.
pub(crate) async fn texture(
    State(state): State<AppState>,
    Current(app): Current,
    Path(path): Path<String>,
    Query(query): Query<TextureQuery>,
    headers: HeaderMap,
) -> Response {
    let Some((name, version)) = path.rsplit_once('/') else {
        return (StatusCode::NOT_FOUND, "/textures/{name}/{version}").into_response();
    };
    let (name, version) = (name.to_string(), version.to_string());
    let (number, png) = match version.strip_suffix(".png") {
        Some(v) => (v, true),
        None => (version.as_str(), false),
    };
    let Ok(number) = number.parse::<u64>() else {
        return (StatusCode::NOT_FOUND, "a texture version is a number").into_response();
    };
    let format = match query.format.as_deref() {
        None | Some("f32") => TextureFormat::RgbaF32,
        Some("f16") => TextureFormat::RgbaF16,
        Some("rgb9e5") => TextureFormat::Rgb9e5,
        Some(other) => {
            return bad_request(format!(
                "unknown texture format `{other}` (f32, f16 or rgb9e5)"
            ))
        }
    };
    let since = match query.since.as_deref() {
        None => None,
        Some(_) if png => {
            return bad_request("`since` is for the binary atlas, not its PNG".into())
        }
        Some(s) => match s.parse::<u64>() {
            Ok(since) if since < number => Some(since),
            Ok(since) => {
                return bad_request(format!(
                    "`since` ({since}) must be older than the version asked ({number})"
                ))
            }
            Err(_) => {
                return bad_request(format!(
                    "`since` must be a texture version (a whole number), not `{s}`"
                ))
            }
        },
    };
    // The texture of an object hidden from the requester is as unknown.
    let viewer = viewer(&state, &app, &headers);
    let hidden = lock(&app.hub).session.hides(&viewer, &name);
    let image = app.textures.get(&name, number).filter(|_| !hidden);
    let Some(image) = image else {
        return (
            StatusCode::NOT_FOUND,
            format!("no texture `{name}` at version {number}"),
        )
            .into_response();
    };
    let (body, kind) = if png {
        match encode_png(&image) {
            Ok(png) => (png, "image/png"),
            Err(e) => return (StatusCode::INTERNAL_SERVER_ERROR, e.to_string()).into_response(),
        }
    } else {
        let old = since.and_then(|v| app.textures.get(&name, v).map(|image| (v, image)));
        let delta = old.and_then(|(v, old)| encode_texture_delta(&old, &image, v, number, format));
        (
            delta.unwrap_or_else(|| encode_texture(&image, format)),
            "application/octet-stream",
        )
    };
    (
        [
            (header::CONTENT_TYPE, kind),
            (
                header::CACHE_CONTROL,
                "private, max-age=31536000, immutable",
            ),
        ],
        Body::from(body),
    )
        .into_response()
}

/// The query of `/api/history`.
#[derive(Debug, Deserialize)]
pub(crate) struct HistoryQuery {
    limit: Option<usize>,
    before: Option<u64>,
}

fn no_history() -> Response {
    (
        StatusCode::NOT_FOUND,
        "this session keeps no history (it runs without a store: --ephemeral)",
    )
        .into_response()
}

/// The store's file and the project's name, for a read on a connection of its own (off
/// the session's lock: a past revision takes a replay).
fn project_of(app: &Live) -> Option<(std::path::PathBuf, String)> {
    let hub = lock(&app.hub);
    hub.durable
        .as_ref()
        .map(|d| (d.store.path().to_path_buf(), d.name.clone()))
}

/// Runs a read of the project's store on a blocking thread.
async fn read_store<T: Send + 'static>(
    app: &Live,
    read: impl FnOnce(&Store, &str) -> Result<T, StoreError> + Send + 'static,
) -> Option<Result<T, StoreError>> {
    let (path, name) = project_of(app)?;
    let job = tokio::task::spawn_blocking(move || {
        let store = Store::open_file(&path)?;
        read(&store, &name)
    });
    Some(job.await.unwrap_or_else(|e| {
        Err(StoreError::Corrupt {
            path: std::path::PathBuf::new(),
            what: format!("the read stopped: {e}"),
        })
    }))
}

/// `GET /api/history?limit=N&before=REV`: the project's stored changes, newest first
/// (at most 500 a page).
pub(crate) async fn history(
    State(state): State<AppState>,
    Current(app): Current,
    Query(query): Query<HistoryQuery>,
    headers: HeaderMap,
) -> Response {
    let limit = query.limit.unwrap_or(100).min(500);
    let before = query.before;
    // The rows do not name what is hidden from the requester now.
    let hidden = hidden_now(&app, &viewer(&state, &app, &headers));
    match read_store(&app, move |s, name| s.history(name, limit, before)).await {
        None => no_history(),
        Some(Ok(mut rows)) => {
            for row in &mut rows {
                row.targets.retain(|t| !hidden.contains(t));
            }
            json(&rows, "no-cache")
        }
        Some(Err(e)) => (StatusCode::INTERNAL_SERVER_ERROR, e.to_string()).into_response(),
    }
}

/// `GET /api/revisions/{rev}` (`.wrl` optional): the scene as it was at a past session
/// revision, as VRML97 (read-only: opening it changes nothing).
pub(crate) async fn revision(
    State(state): State<AppState>,
    Current(app): Current,
    Path(rev): Path<String>,
    headers: HeaderMap,
) -> Response {
    let Ok(revision) = rev.trim_end_matches(".wrl").parse::<u64>() else {
        return (StatusCode::NOT_FOUND, "/api/revisions/{revision}.wrl").into_response();
    };
    // Without what the profiles in force hide from the requester, in the past scene or
    // in the current one.
    let viewer = viewer(&state, &app, &headers);
    let (profiles, hidden) = {
        let hub = lock(&app.hub);
        let see = hub.session.has_see_rules();
        (
            see.then(|| hub.session.profiles().clone()),
            hub.session.hidden(&viewer),
        )
    };
    // What a past revision shows then depends on the profiles in force: not immutable.
    let cache = if profiles.is_some() {
        "private, no-cache"
    } else {
        "private, max-age=31536000, immutable"
    };
    let read = move |s: &Store, name: &str| {
        let mut scene = s.scene_at(name, revision)?;
        if let Some(profiles) = profiles {
            let then = hidden_objects(&scene, &profiles, &viewer);
            prune_hidden(&mut scene, &then);
            prune_hidden(&mut scene, &hidden);
        }
        Ok(scene)
    };
    match read_store(&app, read).await {
        None => no_history(),
        Some(Ok(scene)) => (
            [
                (header::CONTENT_TYPE, "model/vrml"),
                (header::CACHE_CONTROL, cache),
            ],
            scene::export::vrml::to_vrml(&scene),
        )
            .into_response(),
        Some(Err(e @ StoreError::UnknownRevision { .. })) => {
            (StatusCode::NOT_FOUND, e.to_string()).into_response()
        }
        Some(Err(e)) => (StatusCode::INTERNAL_SERVER_ERROR, e.to_string()).into_response(),
    }
}

/// A project, as `/api/projects` lists it.
#[derive(Debug, Serialize)]
pub(crate) struct ProjectEntry {
    /// Its name.
    name: String,
    /// Its page, `/p/NAME/` (the default project's is also `/`).
    url: String,
    /// Its last stored revision.
    revision: u64,
    /// The requester's role there (under an open gate: the highest one may ask for).
    role: Role,
    /// Whether it is the server's default project (the one at `/`).
    default: bool,
}

/// `GET /api/projects`: the store's projects open to the requester, by name (404 on a
/// server in memory; 401 without a credential under accounts).
pub(crate) async fn projects(State(app): State<AppState>, headers: HeaderMap) -> Response {
    let user = match app.gate.as_ref() {
        Gate::Open { max_role } => Err(*max_role),
        Gate::Accounts(a) => match auth::credential(&headers).and_then(|t| a.user(&t)) {
            Some(user) => Ok(user),
            None => return auth::unauthorized(),
        },
    };
    let listed = {
        let Some(store) = app.projects.catalogue() else {
            return (
                StatusCode::NOT_FOUND,
                "this server has one project, in memory (--ephemeral)",
            )
                .into_response();
        };
        store.projects()
    };
    let listed = match listed {
        Ok(listed) => listed,
        Err(e) => return (StatusCode::INTERNAL_SERVER_ERROR, e.to_string()).into_response(),
    };
    let entries: Vec<ProjectEntry> = listed
        .into_iter()
        .filter_map(|p| {
            let role = match &user {
                Err(max_role) => *max_role,
                Ok(user) => user.role_on(&p.name)?,
            };
            Some(ProjectEntry {
                url: project_path(&p.name),
                default: app.projects.default_name() == Some(p.name.as_str()),
                revision: p.revision,
                role,
                name: p.name,
            })
        })
        .collect();
    json(&entries, "no-store")
}
