//! Several projects per server, chosen in the URL (issue #23). Project `NAME` of the store
//! lives under `/p/NAME/`: its viewer page, `/p/NAME/ws`, `/p/NAME/api/…`,
//! `/p/NAME/textures/…`, `/p/NAME/docs/…`. The routes without the prefix are the *default*
//! project's, the one `provis serve` was started on (a server in memory has only that one).
//!
//! ```text
//!  /p/house/api/scene ──route_project──▶ /api/scene + ProjectName("house")
//!                                            │ Current (extractor)
//!                                            ▼
//!                          Projects ── opened on first use ──▶ Live { hub, textures, lighting }
//! ```
//!
//! A project is opened — read from the store, its session and lighting entity started — the
//! first time someone allowed in asks for it, once even when several ask at the same moment,
//! and stays open until the server stops. Each open project is what a one-project server
//! was: a [`Hub`] with its session, its texture store, its lighting entity and its Expert
//! on a bus of its own, so a change in one project never waits on another's lock or
//! lighting.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use axum::extract::{FromRequestParts, Request};
use axum::http::request::Parts;
use axum::http::{header, StatusCode, Uri};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use scene::Scene;
use tokio::sync::OnceCell;

use super::hub::{self, Durable, Hub};
use super::library::Shelf;
use super::project::{Project, StoreArchive};
use super::rules::{RulesInForce, Version};
use super::{start_bus, AppState, BusThread, Entities};
use crate::expert_entity::ExpertReport;
use crate::lighting::TextureStore;
use crate::session::{Session, SessionConfig};
use crate::store::Store;

/// The project a request names (`/p/NAME/…`), put in its extensions by [`route_project`];
/// absent: the default project.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct ProjectName(pub String);

/// An open project: its session, textures and lighting entity.
pub(crate) struct Live {
    /// The project's name (`None` on a server in memory).
    pub name: Option<String>,
    /// The session and its connections.
    pub hub: Arc<Mutex<Hub>>,
    /// The lighting entity's textures.
    pub textures: Arc<TextureStore>,
    bus: Option<BusThread>,
    tick: tokio::task::JoinHandle<()>,
}

impl Live {
    /// Starts a project's lighting entity (its initial solution, or the kept one, at
    /// once), its hub and the lease clock. Must be called inside a tokio runtime.
    ///
    /// The Expert checks with `own` (the project's rules) when given, else with the
    /// server's (`entities.expert`).
    pub fn start(
        name: Option<String>,
        session: Session,
        scene: Scene,
        durable: Option<(Durable, StoreArchive)>,
        entities: Entities,
        library: Option<&Shelf>,
        own: Option<RulesInForce>,
    ) -> anyhow::Result<Live> {
        let mut session = session;
        if let Some(library) = library {
            library.read().stock(&mut session);
        }
        let textures = Arc::new(TextureStore::new());
        let (durable, archive) = durable.unzip();
        let server_rules = RulesInForce {
            rules: entities.expert.rules.clone(),
            text: entities.expert.text.clone(),
            version: None,
        };
        let rules = own.unwrap_or_else(|| server_rules.clone());
        let mut entities = entities;
        entities.expert.rules = rules.rules.clone();
        let (bus, out, inbox) = start_bus(scene, entities, textures.clone(), archive)?;
        let mut hub = Hub::new(session, out, Instant::now());
        hub.rules = rules;
        hub.server_rules = server_rules;
        // The Expert's reports are kept through a connection of their own.
        let shelf = match &durable {
            Some(d) => Some(hub::ReportShelf {
                store: Store::open_file(d.store.path())?,
                project: d.project,
            }),
            None => None,
        };
        hub.durable = durable;
        // The report kept for the scene as it is, until the Expert's first check.
        hub.expert = hub.durable.as_ref().and_then(|d| {
            let revision = hub.session.scene().revision;
            let (_, json) = d.store.expert_report(d.project, Some(revision)).ok()??;
            let report = serde_json::from_str(&json).ok()?;
            Some(ExpertReport {
                scene_revision: revision,
                report,
            })
        });
        let hub = Arc::new(Mutex::new(hub));
        hub::spawn_sensor(hub.clone(), inbox, shelf);
        // Leases lapse on the session clock: announce them twice a second.
        let ticker = Arc::downgrade(&hub);
        let tick = tokio::spawn(async move {
            let mut every = tokio::time::interval(Duration::from_millis(500));
            loop {
                every.tick().await;
                let Some(hub) = ticker.upgrade() else { return };
                hub::tick(&hub);
            }
        });
        Ok(Live {
            name,
            hub,
            textures,
            bus: Some(bus),
            tick,
        })
    }

    /// Starts a stored project.
    pub fn start_project(
        project: Project,
        session_config: SessionConfig,
        entities: Entities,
        library: Option<&Shelf>,
    ) -> anyhow::Result<Live> {
        let chat = project
            .chat
            .iter()
            .map(|c| (c.author.clone(), c.text.clone()));
        let mut session = Session::resume(
            project.scene.clone(),
            session_config,
            project.revision,
            chat,
        );
        session.set_profiles(project.profiles.clone());
        let archive = StoreArchive {
            store: Store::open_file(project.store.path())?,
            project: project.id,
        };
        let durable = Durable {
            store: project.store,
            project: project.id,
            name: project.name.clone(),
            broken: None,
        };
        // The project's own rules (validated when they were set; a file a newer Provis
        // wrote may not parse here: then the server's, said on stderr).
        let own = project.rules.and_then(|stored| {
            match expert::Rules::from_toml(&stored.toml) {
                Ok(rules) => Some(RulesInForce {
                    rules,
                    text: stored.toml,
                    version: Some(Version {
                        version: stored.version,
                        at_ms: stored.at_ms,
                        author: stored.author,
                    }),
                }),
                Err(e) => {
                    eprintln!(
                        "provis serve: project '{}': its rules version {} cannot be used ({e}); the server's rules are in force",
                        project.name, stored.version
                    );
                    None
                }
            }
        });
        Live::start(
            Some(project.name),
            session,
            project.scene,
            Some((durable, archive)),
            entities,
            library,
            own,
        )
    }
}

impl Drop for Live {
    fn drop(&mut self) {
        self.tick.abort();
        // Dropping the bus joins the lighting entity's thread ([`super::Server::stop`]
        // drops the projects on a blocking thread).
        drop(self.bus.take());
    }
}

/// Why a project cannot be served.
#[derive(Debug)]
pub(crate) enum Unavailable {
    /// No such project (or not one this server has).
    Unknown(String),
    /// It could not be opened.
    Failed(String),
}

impl IntoResponse for Unavailable {
    fn into_response(self) -> Response {
        match self {
            Unavailable::Unknown(name) => (
                StatusCode::NOT_FOUND,
                [(header::CACHE_CONTROL, "no-store")],
                format!("no project '{name}' here"),
            )
                .into_response(),
            Unavailable::Failed(why) => (
                StatusCode::SERVICE_UNAVAILABLE,
                [(header::CACHE_CONTROL, "no-store")],
                why,
            )
                .into_response(),
        }
    }
}

/// Where the projects besides the default one come from.
struct Source {
    /// The store's file (each opened project gets connections of its own).
    path: PathBuf,
    /// A connection for looking projects up.
    catalogue: Mutex<Store>,
    session: SessionConfig,
    entities: Entities,
    library: Option<Arc<Shelf>>,
}

/// The server's projects: the default one, open from the start, and the store's others,
/// opened on first use.
pub(crate) struct Projects {
    /// The default project's name (`None` in memory).
    default_name: Option<String>,
    default: Arc<Live>,
    source: Option<Source>,
    open: Mutex<HashMap<String, Arc<OnceCell<Arc<Live>>>>>,
}

impl Projects {
    /// A server of one project in memory.
    pub fn memory(live: Live) -> Projects {
        Projects {
            default_name: None,
            default: Arc::new(live),
            source: None,
            open: Mutex::default(),
        }
    }

    /// A server on a store, its default project `live` open already.
    pub fn stored(
        live: Live,
        path: PathBuf,
        session: SessionConfig,
        entities: Entities,
        library: Option<Arc<Shelf>>,
    ) -> anyhow::Result<Projects> {
        let catalogue = Mutex::new(Store::open_file(&path)?);
        let name = live.name.clone();
        let live = Arc::new(live);
        let mut open = HashMap::new();
        if let Some(n) = &name {
            open.insert(n.clone(), Arc::new(OnceCell::new_with(Some(live.clone()))));
        }
        Ok(Projects {
            default_name: name,
            default: live,
            source: Some(Source {
                path,
                catalogue,
                session,
                entities,
                library,
            }),
            open: Mutex::new(open),
        })
    }

    /// The default project's name (`None` in memory).
    pub fn default_name(&self) -> Option<&str> {
        self.default_name.as_deref()
    }

    /// The name a request's project goes by: its `/p/NAME/`, else the default's.
    pub fn name_of<'a>(&'a self, asked: Option<&'a ProjectName>) -> Option<&'a str> {
        asked.map(|p| p.0.as_str()).or(self.default_name())
    }

    /// The store's catalogue connection (`None` in memory).
    pub fn catalogue(&self) -> Option<std::sync::MutexGuard<'_, Store>> {
        self.source
            .as_ref()
            .map(|s| s.catalogue.lock().unwrap_or_else(|e| e.into_inner()))
    }

    /// Whether the server has project `name` (the default, or one of its store's).
    pub fn has(&self, name: &str) -> bool {
        self.default_name() == Some(name)
            || matches!(self.catalogue().map(|s| s.project(name)), Some(Ok(Some(_))))
    }

    /// Project `asked` (`None`: the default), opened if it is not yet.
    pub async fn get(&self, asked: Option<&ProjectName>) -> Result<Arc<Live>, Unavailable> {
        let Some(ProjectName(name)) = asked else {
            return Ok(self.default.clone());
        };
        if self.default_name() == Some(name.as_str()) {
            return Ok(self.default.clone());
        }
        let Some(source) = &self.source else {
            return Err(Unavailable::Unknown(name.clone()));
        };
        let opened = {
            let open = self.open.lock().unwrap_or_else(|e| e.into_inner());
            open.get(name).and_then(|cell| cell.get().cloned())
        };
        if let Some(live) = opened {
            return Ok(live);
        }
        if !self.has(name) {
            return Err(Unavailable::Unknown(name.clone()));
        }
        let cell = self
            .open
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .entry(name.clone())
            .or_default()
            .clone();
        let live = cell
            .get_or_try_init(|| async {
                let (path, chat) = (source.path.clone(), source.session.chat_history);
                let who = name.clone();
                let project = tokio::task::spawn_blocking(move || {
                    let dir = path.parent().map(PathBuf::from).unwrap_or_default();
                    Project::open(&dir, &who, chat, || {
                        anyhow::bail!("project '{who}' is not in the store")
                    })
                })
                .await
                .map_err(|e| Unavailable::Failed(format!("opening '{name}' stopped: {e}")))?
                .map_err(|e| Unavailable::Failed(format!("cannot open project '{name}': {e:#}")))?;
                eprintln!("project '{name}': opened at revision {}", project.revision);
                Live::start_project(
                    project,
                    source.session.clone(),
                    source.entities.clone(),
                    source.library.as_deref(),
                )
                .map(Arc::new)
                .map_err(|e| Unavailable::Failed(format!("cannot start project '{name}': {e:#}")))
            })
            .await?;
        Ok(live.clone())
    }

    /// Every open project, the default first.
    pub fn open_now(&self) -> Vec<Arc<Live>> {
        let mut all = vec![self.default.clone()];
        all.extend(
            self.open
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .values()
                .filter_map(|cell| cell.get().cloned())
                .filter(|l| !Arc::ptr_eq(l, &self.default)),
        );
        all
    }

    /// Every open project (for stopping).
    pub fn take_all(&self) -> Vec<Arc<Live>> {
        let mut all: Vec<Arc<Live>> = self
            .open
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .drain()
            .filter_map(|(_, cell)| cell.get().cloned())
            .filter(|l| !Arc::ptr_eq(l, &self.default))
            .collect();
        all.push(self.default.clone());
        all
    }
}

/// The project of a route: `Current(live)` opens it when needed; a request for a project
/// the server does not have gets 404.
pub(crate) struct Current(pub Arc<Live>);

impl FromRequestParts<AppState> for Current {
    type Rejection = Unavailable;

    async fn from_request_parts(parts: &mut Parts, app: &AppState) -> Result<Self, Unavailable> {
        let asked = parts.extensions.get::<ProjectName>().cloned();
        app.projects.get(asked.as_ref()).await.map(Current)
    }
}

/// Percent-decodes a path segment (`None`: not UTF-8 once decoded, or a bad escape).
fn percent_decode(segment: &str) -> Option<String> {
    let bytes = segment.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = segment.get(i + 1..i + 3)?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// The path of project `name`'s page, `/p/NAME/` (percent-encoded beyond ASCII letters,
/// digits, `-` and `_`).
pub(crate) fn project_path(name: &str) -> String {
    let mut path = String::from("/p/");
    for b in name.bytes() {
        if b.is_ascii_alphanumeric() || b == b'-' || b == b'_' {
            path.push(b as char);
        } else {
            path.push_str(&format!("%{b:02X}"));
        }
    }
    path.push('/');
    path
}

/// Whether `name` is a project name (letters, digits, `-`, `_`; at most 64).
pub fn is_project_name(name: &str) -> bool {
    !name.is_empty()
        && name.chars().count() <= 64
        && name
            .chars()
            .all(|c| c.is_alphanumeric() || c == '-' || c == '_')
}

/// Middleware around the whole router (it must run before routing): `/p/NAME/REST` becomes
/// `/REST` with [`ProjectName`] in the request's extensions; `/p/NAME` is redirected to
/// `/p/NAME/` (the viewer's relative URLs need the slash); a malformed name gets 404.
pub(crate) async fn route_project(mut request: Request, next: Next) -> Response {
    let path = request.uri().path();
    let Some(rest) = path.strip_prefix("/p/") else {
        return next.run(request).await;
    };
    let (segment, tail) = rest.split_at(rest.find('/').unwrap_or(rest.len()));
    let Some(name) = percent_decode(segment).filter(|n| is_project_name(n)) else {
        return (StatusCode::NOT_FOUND, "not a project name").into_response();
    };
    let query = request.uri().query().map(|q| format!("?{q}"));
    if tail.is_empty() {
        let to = format!("/p/{segment}/{}", query.unwrap_or_default());
        return (StatusCode::PERMANENT_REDIRECT, [(header::LOCATION, to)]).into_response();
    }
    let rewritten = format!("{tail}{}", query.unwrap_or_default());
    let Ok(uri) = rewritten.parse::<Uri>() else {
        return (StatusCode::NOT_FOUND, "not a path").into_response();
    };
    *request.uri_mut() = uri;
    request.extensions_mut().insert(ProjectName(name));
    next.run(request).await
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn project_segments_are_decoded_and_checked() {
        assert_eq!(percent_decode("office").as_deref(), Some("office"));
        assert_eq!(percent_decode("caf%C3%A9").as_deref(), Some("café"));
        assert_eq!(percent_decode("bad%zz"), None);
        assert_eq!(percent_decode("cut%C"), None);
        assert!(is_project_name("café-2_b"));
        assert_eq!(project_path("café-2_b"), "/p/caf%C3%A9-2_b/");
        assert!(!is_project_name(".."));
        assert!(!is_project_name("a b"));
        assert!(!is_project_name(""));
        assert!(!is_project_name(&"x".repeat(65)));
    }
}
