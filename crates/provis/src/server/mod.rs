//! `provis serve` (DESIGN §5): one authoritative [`Session`] behind HTTP and a
//! WebSocket (axum on tokio), and the lighting entity on a viper bus beside it.
//!
//! ```text
//!  browser ──ws──▶ connection task ──order──▶ Hub (Session) ──events──▶ every connection
//!                                                │ shape stimuli (bus)
//!                                                ▼
//!                       LightingEntity (own thread, Solver)   ExpertEntity (own thread)
//!                                                │ texture stimuli: name + version, reports
//!  browser ◀──http /textures/{name}/{version}── TextureStore ◀── pixels
//! ```
//!
//! Routes (viewer/SERVER_API.md has the formats): `/` and the viewer's files (including
//! `viewer/node_modules/`, for the import map), `/ws` (docs/protocol.md), `/api/scene`,
//! `/api/lighting`, `/api/expert`, `/api/history`, `/api/revisions/{rev}.wrl` (a past revision, VRML97),
//! `/textures/{name}/{version}` (immutable), `/docs/{path}` — the default project's; the
//! same under `/p/NAME/` for every project of the store ([`projects`]), and `/api/projects`
//! (the list), `/invite/{token}`, `/signout`.

mod auth;
pub mod client;
pub mod docs;
mod http;
mod hub;
pub mod library;
mod listen;
mod mesh;
pub mod origin;
mod project;
mod projects;
pub mod rate;
mod rules;
mod texture;
mod ws;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use anyhow::Context;
use axum::routing::get;
use axum::Router;
use scene::Scene;
use tokio::sync::oneshot;
use tower_http::services::ServeDir;
use viper::{EntityKind, Sensors, StimulusKind};

use crate::expert_entity::{ExpertConfig, ExpertEntity};
use crate::library::Stock;
use crate::lighting::{Bus, LightingConfig, LightingEntity, Port, TextureStore};
use crate::session::{Role, Session, SessionConfig};
use projects::{Live, Projects};

pub use mesh::{scene_mesh, scene_mesh_without, MeshObject, SceneMesh};
pub use texture::{
    changed_rects, encode_png, encode_texture, encode_texture_delta, rgb9e5, rgb9e5_value, Rect,
    TextureFormat, DELTA_BLOCK, DELTA_MAGIC, RGB9E5_MAX, TEXTURE_MAGIC,
};

pub use listen::Limits;
pub use project::Project;
use project::StoreArchive;

/// How a server is set up.
#[derive(Clone, Debug)]
pub struct ServerConfig {
    /// Address to bind (port 0: any free port; see [`Server::local_addr`]).
    pub addr: SocketAddr,
    /// The viewer's files (`viewer/` of the repository by default).
    pub viewer_dir: PathBuf,
    /// The data folder (`--data`): object documentation in `DIR/docs/`.
    pub data_dir: Option<PathBuf>,
    /// The highest role granted to a `hello` that asks for it (the policy: a user gets
    /// the role asked for or this, whichever is lower).
    pub max_role: Role,
    /// Session limits.
    pub session: SessionConfig,
    /// The lighting entity's budget and settings.
    pub lighting: LightingConfig,
    /// The Expert entity's rules (`--rules`) and pace, for every project served.
    pub expert: ExpertConfig,
    /// Origins allowed besides the server's own address (`--allow-origin`; [`origin`]).
    pub allowed_origins: Vec<String>,
    /// A WebSocket that has not sent `hello` within this time is closed (10 s): sockets
    /// that connect and stay silent hold no resources for long.
    pub hello_timeout: Duration,
    /// The server pings every WebSocket this often (30 s) ...
    pub ping_interval: Duration,
    /// ... and closes one from which nothing, not even the pong, came for this long (90 s).
    pub idle_timeout: Duration,
    /// A server on a stored project lets anyone in (`--open`), as a server in memory
    /// does, instead of holders of the store's credentials only ([`auth`]).
    pub open: bool,
    /// Header-read timeout and connections per IP address.
    pub connections: Limits,
    /// The component library (`--library`): what `add-component` instantiates in every
    /// project, listed at `/api/library`, documented at `/docs/component/ID/`.
    pub library: Option<Stock>,
    /// Where `POST /api/library` puts the components users upload (`DATA/library`;
    /// `None`: uploads are refused).
    pub library_uploads: Option<PathBuf>,
}

impl Default for ServerConfig {
    fn default() -> Self {
        ServerConfig {
            addr: SocketAddr::from(([127, 0, 0, 1], 8080)),
            viewer_dir: default_viewer_dir(),
            data_dir: None,
            max_role: Role::Designer,
            session: SessionConfig::default(),
            lighting: LightingConfig::default(),
            expert: ExpertConfig::default(),
            allowed_origins: Vec::new(),
            hello_timeout: Duration::from_secs(10),
            ping_interval: Duration::from_secs(30),
            idle_timeout: Duration::from_secs(90),
            open: false,
            connections: Limits::default(),
            library: None,
            library_uploads: None,
        }
    }
}

impl ServerConfig {
    fn entities(&self) -> Entities {
        Entities {
            lighting: self.lighting.clone(),
            expert: self.expert.clone(),
        }
    }
}

/// `viewer/` beside the workspace root of this build, else `./viewer`.
pub fn default_viewer_dir() -> PathBuf {
    let built = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../viewer");
    if built.is_dir() {
        built
    } else {
        PathBuf::from("viewer")
    }
}

/// What every route handler shares.
#[derive(Clone)]
pub(crate) struct AppState {
    /// The projects, each with its session and lighting ([`projects`]).
    pub projects: Arc<Projects>,
    /// Who may come in ([`auth`]).
    pub gate: Arc<auth::Gate>,
    pub next_connection: Arc<std::sync::atomic::AtomicU64>,
    /// `DATA/docs` (`--data`), served by [`docs::route`].
    pub docs_dir: Option<Arc<PathBuf>>,
    /// A connection that has not sent `hello` by then is closed.
    pub hello_timeout: Duration,
    /// The component library (`/api/library`, `/docs/component/ID/`, uploads).
    pub library: Option<Arc<library::Shelf>>,
    /// The keep-alive pings' period.
    pub ping_interval: Duration,
    /// A connection silent this long is closed.
    pub idle_timeout: Duration,
}

/// A running server. Dropping it stops it (the listener, every connection, the lighting
/// entity).
pub struct Server {
    addr: SocketAddr,
    shutdown: Option<oneshot::Sender<()>>,
    task: Option<tokio::task::JoinHandle<()>>,
    projects: Arc<Projects>,
}

/// The viper bus lives on a thread of its own (entities are not `Send` futures); dropping
/// the sender stops it, which joins the lighting entity.
struct BusThread {
    stop: std::sync::mpsc::Sender<()>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Drop for BusThread {
    fn drop(&mut self) {
        let _ = self.stop.send(());
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The entities of a project's bus besides the session: how they are set up.
#[derive(Clone, Debug, Default)]
pub(crate) struct Entities {
    pub lighting: LightingConfig,
    pub expert: ExpertConfig,
}

/// Starts the bus thread with the lighting entity and the Expert; returns the session's
/// two ports (one to send shape stimuli, one to receive texture and report stimuli).
fn start_bus(
    scene: Scene,
    entities: Entities,
    store: Arc<TextureStore>,
    archive: Option<StoreArchive>,
) -> anyhow::Result<(BusThread, Port, Port)> {
    let (stop, stopped) = std::sync::mpsc::channel::<()>();
    let (ready_tx, ready) = std::sync::mpsc::channel();
    let thread = std::thread::Builder::new()
        .name("viper-bus".into())
        .spawn(move || {
            let mut bus = Bus::in_process();
            let ports = (|| {
                let out = bus.port("session", EntityKind::InvisibleService, Sensors::of(&[]))?;
                let inbox = bus.port(
                    "session-sensor",
                    EntityKind::InvisibleService,
                    Sensors::of(&[StimulusKind::Texture, StimulusKind::Report]),
                )?;
                bus.spawn(ExpertEntity::new(scene.clone(), entities.expert))?;
                let mut entity = LightingEntity::new(scene, entities.lighting, store);
                if let Some(archive) = archive {
                    entity = entity.with_archive(Box::new(archive));
                }
                bus.spawn(entity)?;
                Ok::<_, viper::TransportError>((out, inbox))
            })();
            let _ = ready_tx.send(ports);
            // Park until the server stops; dropping the bus joins the entities.
            let _ = stopped.recv();
            drop(bus);
        })
        .context("cannot start the entity bus")?;
    let (out, inbox) = ready
        .recv()
        .context("the entity bus stopped at start")?
        .context("cannot attach to the entity bus")?;
    Ok((
        BusThread {
            stop,
            thread: Some(thread),
        },
        out,
        inbox,
    ))
}

impl Server {
    /// Binds, starts a session kept in memory only, the lighting entity (its initial
    /// solution starts at once) and the routes. Must be called inside a tokio runtime.
    pub async fn start(scene: Scene, config: ServerConfig) -> anyhow::Result<Server> {
        let session = Session::new(scene.clone(), config.session.clone());
        let gate = auth::Gate::Open {
            max_role: config.max_role,
        };
        let shelf = library::Shelf::new(&config);
        let live = Live::start(
            None,
            session,
            scene,
            None,
            config.entities(),
            shelf.as_deref(),
            None,
        )?;
        Server::launch(Projects::memory(live), gate, config, shelf).await
    }

    /// Starts a durable session on a stored project, and serves the store's other projects
    /// under `/p/NAME/` (each opened on first use): every accepted scene change and chat
    /// line is committed to the store before it is announced, revisions continue after the
    /// stored ones, and the lighting starts from the solution kept for the scene's
    /// revision when there is one.
    pub async fn start_project(project: Project, config: ServerConfig) -> anyhow::Result<Server> {
        let path = project.store.path().to_path_buf();
        let gate = if config.open {
            auth::Gate::Open {
                max_role: config.max_role,
            }
        } else {
            auth::Gate::Accounts(Box::new(auth::Accounts::new(
                crate::store::Store::open_file(&path)?,
            )))
        };
        let shelf = library::Shelf::new(&config);
        let live = Live::start_project(
            project,
            config.session.clone(),
            config.entities(),
            shelf.as_deref(),
        )?;
        let projects = Projects::stored(
            live,
            path,
            config.session.clone(),
            config.entities(),
            shelf.clone(),
        )?;
        Server::launch(projects, gate, config, shelf).await
    }

    async fn launch(
        projects: Projects,
        gate: auth::Gate,
        config: ServerConfig,
        library: Option<Arc<library::Shelf>>,
    ) -> anyhow::Result<Server> {
        let projects = Arc::new(projects);
        let state = AppState {
            projects: projects.clone(),
            gate: Arc::new(gate),
            hello_timeout: config.hello_timeout,
            ping_interval: config.ping_interval,
            idle_timeout: config.idle_timeout,
            next_connection: Arc::default(),
            docs_dir: config.data_dir.as_ref().map(|d| Arc::new(d.join("docs"))),
            library,
        };
        // The data routes need a credential under accounts (auth::require).
        let data = Router::new()
            .route("/api/scene", get(http::scene))
            .route("/api/lighting", get(http::lighting))
            .route("/api/expert", get(http::expert))
            .route("/api/history", get(http::history))
            .route(
                "/api/rules",
                get(rules::get).put(rules::put).delete(rules::delete),
            )
            .route("/api/revisions/{rev}", get(http::revision))
            .route("/textures/{*path}", get(http::texture))
            .route(
                "/api/library",
                get(library::list).post(library::upload).layer(
                    axum::extract::DefaultBodyLimit::max(library::MAX_UPLOAD_BYTES),
                ),
            )
            .route("/api/library/{id}/scene", get(library::model))
            .route("/docs/component/{id}", get(library::redirect))
            .route("/docs/component/{id}/", get(library::route))
            .route("/docs/component/{id}/{*file}", get(library::route))
            .route("/docs/{*path}", get(docs::route))
            .route_layer(axum::middleware::from_fn_with_state(
                state.clone(),
                auth::require,
            ));
        let app = Router::new()
            .route("/ws", get(ws::route))
            .route("/api/projects", get(http::projects))
            .route("/invite/{token}", get(auth::invitation).post(auth::redeem))
            .route("/signout", axum::routing::post(auth::sign_out))
            .merge(data);
        let listener = tokio::net::TcpListener::bind(config.addr)
            .await
            .with_context(|| format!("cannot listen on {}", config.addr))?;
        let addr = listener.local_addr()?;
        let allowed = origin::Allowed::new(addr, &config.allowed_origins);
        let app = app
            .fallback_service(ServeDir::new(&config.viewer_dir))
            .with_state(state)
            .layer(axum::middleware::from_fn_with_state(allowed, origin::guard));
        // `/p/NAME/…` is rewritten before routing (a layer of the router would run after).
        let app = tower::Layer::layer(&axum::middleware::from_fn(projects::route_project), app);
        let (shutdown, stop) = oneshot::channel::<()>();
        let task = tokio::spawn(async move {
            let limits = config.connections;
            tokio::select! {
                _ = listen::serve(listener, app, limits) => {}
                _ = stop => {}
            }
        });
        Ok(Server {
            addr,
            shutdown: Some(shutdown),
            task: Some(task),
            projects,
        })
    }

    /// The address it listens on.
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// `http://ADDR/`.
    pub fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }

    /// Serves until the process gets Ctrl-C, then stops.
    pub async fn run_until_ctrl_c(mut self) -> anyhow::Result<()> {
        let task = self.task.take();
        tokio::select! {
            r = tokio::signal::ctrl_c() => r.context("cannot wait for Ctrl-C")?,
            _ = async { if let Some(t) = task { let _ = t.await; } } => {}
        }
        self.stop().await;
        Ok(())
    }

    /// Stops serving and joins the lighting entity.
    pub async fn stop(mut self) {
        if let Some(s) = self.shutdown.take() {
            let _ = s.send(());
        }
        if let Some(t) = self.task.take() {
            t.abort();
            let _ = t.await;
        }
        // The last holder of an open project joins its lighting entity.
        let open = self.projects.take_all();
        let _ = tokio::task::spawn_blocking(move || drop(open)).await;
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        if let Some(s) = self.shutdown.take() {
            let _ = s.send(());
        }
        if let Some(t) = self.task.take() {
            t.abort();
        }
    }
}
