//! `provis serve [SCENE] [--addr 127.0.0.1:8080] [--data DIR] [--budget TIME]
//! [--accuracy E] [--max-iterations N]` (DESIGN §5): the collaborative session; the viewer
//! is at http://ADDR/.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use provis::lighting::LightingConfig;
use provis::server::{default_viewer_dir, Server, ServerConfig};
use provis::session::Role;

use super::options::{Budget, EngineOptions};

/// The options of `provis serve`.
#[derive(clap::Args, Debug)]
pub struct ServeArgs {
    /// Scene file (VRML97 or MGF); the bundled office example by default.
    pub scene: Option<PathBuf>,
    /// Address to listen on (port 0: any free port).
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub addr: SocketAddr,
    /// Data folder: object documentation in DIR/docs/ (served at /docs/).
    #[arg(long)]
    pub data: Option<PathBuf>,
    /// The viewer's folder (default: viewer/ of this repository).
    #[arg(long)]
    pub viewer: Option<PathBuf>,
    /// Time budget of the lighting entity after a change, with its unit (`100ms`, `1s`): the
    /// best textures so far are published then, and the converged ones when they are ready.
    #[arg(long, value_name = "TIME", default_value_t = Budget(LightingConfig::default().budget))]
    pub budget: Budget,
    #[command(flatten)]
    pub engine: EngineOptions,
    /// The highest role a user may ask for (viewer, participant, designer, admin).
    #[arg(long, default_value = "designer")]
    pub max_role: RoleArg,
    /// An origin whose pages may use the server besides its own address (repeatable), such
    /// as `https://provis.example.org` behind a proxy of that name. Requests with another
    /// `Host` or `Origin` are refused (403): no other web page can join the session.
    #[arg(long = "allow-origin", value_name = "ORIGIN")]
    pub allow_origin: Vec<String>,
}

/// A role on the command line.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
pub enum RoleArg {
    /// See and chat.
    Viewer,
    /// Also move furniture and switch lights.
    Participant,
    /// Also change the building and materials.
    Designer,
    /// Also moderate.
    Admin,
}

impl From<RoleArg> for Role {
    fn from(r: RoleArg) -> Role {
        match r {
            RoleArg::Viewer => Role::Viewer,
            RoleArg::Participant => Role::Participant,
            RoleArg::Designer => Role::Designer,
            RoleArg::Admin => Role::Admin,
        }
    }
}

/// The bundled example office (examples/office.wrl of this repository, or of the current
/// folder).
pub fn default_scene() -> PathBuf {
    let built = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples/office.wrl");
    if built.is_file() {
        built
    } else {
        PathBuf::from("examples/office.wrl")
    }
}

/// A tokio runtime for the server (the engine has its own rayon threads).
pub fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("cannot start the async runtime")
}

/// Runs `provis serve`.
pub fn run(args: ServeArgs) -> anyhow::Result<ExitCode> {
    let path = args.scene.clone().unwrap_or_else(default_scene);
    let scene = super::read::load(&path, &Default::default())
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| format!("cannot load {}", path.display()))?;
    let mut config = ServerConfig {
        addr: args.addr,
        data_dir: args.data,
        viewer_dir: args.viewer.unwrap_or_else(default_viewer_dir),
        max_role: args.max_role.into(),
        allowed_origins: args.allow_origin,
        ..ServerConfig::default()
    };
    config.lighting.budget = args.budget.0;
    config.lighting.settings = args.engine.apply(config.lighting.settings);
    if !config.viewer_dir.join("node_modules/three").is_dir() {
        eprintln!(
            "warning: {} has no node_modules/three: run `npm ci` there (scripts/serve.sh does)",
            config.viewer_dir.display()
        );
    }
    runtime()?.block_on(async move {
        let server = Server::start(scene, config).await?;
        println!(
            "Provis session on {}: {}  (Ctrl-C stops)",
            path.display(),
            server.url()
        );
        server.run_until_ctrl_c().await
    })?;
    Ok(ExitCode::SUCCESS)
}
