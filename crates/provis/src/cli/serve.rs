//! `provis serve [SCENE] [--addr 127.0.0.1:8080] [--data DIR] [--project NAME] [--budget TIME]
//! [--accuracy E] [--max-iterations N] [--rules FILE]` (DESIGN §5): the collaborative session; the viewer
//! is at http://ADDR/. The project is kept in `DIR/provis.sqlite` (`./provis-data` by
//! default): imported from SCENE the first time, loaded from the store afterwards. The
//! store's other projects are served too, each at http://ADDR/p/NAME/.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use provis::lighting::LightingConfig;
use provis::server::{default_viewer_dir, Project, Server, ServerConfig};
use provis::session::Role;

use super::options::{Budget, EngineOptions};

/// The options of `provis serve`.
#[derive(clap::Args, Debug)]
pub struct ServeArgs {
    /// Scene file (VRML97 or MGF), imported as a project the first time. Without it: the
    /// store's `office` project or else its first one; an empty store imports the bundled
    /// office example.
    pub scene: Option<PathBuf>,
    /// Address to listen on (port 0: any free port).
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub addr: SocketAddr,
    /// Data folder: the store of projects (DIR/provis.sqlite) and object documentation
    /// (DIR/docs/, served at /docs/).
    #[arg(long, value_name = "DIR", default_value = "provis-data")]
    pub data: PathBuf,
    /// The project to serve (default: the scene file's name without extension). A project
    /// the store has is loaded from it, as it was left; otherwise SCENE is imported as it.
    #[arg(long, value_name = "NAME")]
    pub project: Option<String>,
    /// Keep nothing: a session in memory only, lost when the server stops; anyone may
    /// join (demos).
    #[arg(long, conflicts_with = "project")]
    pub ephemeral: bool,
    /// Let anyone who reaches the server join with the role they ask for (capped by
    /// --max-role), without an account: for a machine of one's own. Without it, only the
    /// store's users come in (`provis user add`, `provis user invite`).
    #[arg(long)]
    pub open: bool,
    /// The component library every project's `add-component` instantiates, listed at
    /// /api/library and documented at /docs/component/ID/ (default: as `provis library
    /// list`: ./library, else the repository's). Invalid components are reported and left
    /// out.
    #[arg(long, value_name = "DIR")]
    pub library: Option<PathBuf>,
    /// The viewer's folder (default: viewer/ of this repository).
    #[arg(long)]
    pub viewer: Option<PathBuf>,
    /// Time budget of the lighting entity after a change, with its unit (`100ms`, `1s`): the
    /// best textures so far are published then, and the converged ones when they are ready.
    #[arg(long, value_name = "TIME", default_value_t = Budget(LightingConfig::default().budget))]
    pub budget: Budget,
    #[command(flatten)]
    pub engine: EngineOptions,
    /// How SCENE is read when it is imported (`--mgf-up y` for an MGF file modelled Y-up,
    /// as `provis solve` takes it; a stored project keeps the axis it was imported with).
    #[command(flatten)]
    pub read: super::read::ReadOptions,
    /// The Expert's rules (TOML, as `provis check --rules`; docs/expert.md), for every
    /// project served that has no rules of its own (`provis import --rules`,
    /// `PUT /api/rules`). Default: every rule's defaults (no power budget).
    #[arg(long, value_name = "FILE")]
    pub rules: Option<PathBuf>,
    /// The highest role a user may ask for on an open server (--open, --ephemeral).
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

/// What `provis serve` serves.
enum Start {
    /// A stored project, the store's others, and the first admin's invitation when it has
    /// no users.
    Project(Box<Project>, Vec<String>, Option<provis::store::Invitation>),
    /// A scene in memory (`--ephemeral`).
    Memory(Box<scene::Scene>),
}

/// Runs `provis serve`.
pub fn run(args: ServeArgs) -> anyhow::Result<ExitCode> {
    let path = args.scene.clone().unwrap_or_else(default_scene);
    let load = || {
        super::read::load_scene(&path, &args.read)
            .with_context(|| format!("cannot load {}", path.display()))
    };
    let mut config = ServerConfig {
        addr: args.addr,
        data_dir: Some(args.data.clone()),
        viewer_dir: args.viewer.unwrap_or_else(default_viewer_dir),
        max_role: args.max_role.into(),
        allowed_origins: args.allow_origin,
        open: args.open,
        ..ServerConfig::default()
    };
    let library_dir = args
        .library
        .clone()
        .unwrap_or_else(provis::library::default_dir);
    // Users' uploads are kept in DATA/library and offered beside the library's.
    let uploads = (!args.ephemeral).then(|| args.data.join("library"));
    let stock = provis::library::Stock::load_all(&library_dir, uploads.as_slice())
        .with_context(|| format!("cannot read the library {}", library_dir.display()))?;
    for e in &stock.library.errors {
        eprintln!("warning: the library's component is left out: {e}");
    }
    config.library = Some(stock);
    config.library_uploads = uploads;
    config.lighting.budget = args.budget.0;
    config.lighting.settings = args.engine.apply(config.lighting.settings);
    (config.expert.rules, config.expert.text) =
        super::check::read_rules_text(args.rules.as_deref())?;
    if !config.viewer_dir.join("node_modules/three").is_dir() {
        eprintln!(
            "warning: {} has no node_modules/three: run `npm ci` there (scripts/serve.sh does)",
            config.viewer_dir.display()
        );
    }
    let start = if args.ephemeral {
        Start::Memory(Box::new(load()?))
    } else {
        let name = match (&args.project, &args.scene) {
            (Some(name), _) => check_project_name(name)?,
            (None, Some(scene)) => project_name(scene),
            // No scene named: the bundled example's project when the store has it, else
            // the store's first; an empty store imports the example.
            (None, None) => {
                let stored: Vec<String> = provis::store::Store::open(&args.data)?
                    .projects()?
                    .into_iter()
                    .map(|p| p.name)
                    .collect();
                let example = project_name(&path);
                match stored.first() {
                    Some(first) if !stored.contains(&example) => first.clone(),
                    _ => example,
                }
            }
        };
        let mut project = Project::open(&args.data, &name, config.session.chat_history, load)?;
        if project.imported {
            eprintln!(
                "project '{name}': imported {} into {}",
                path.display(),
                project.store.path().display()
            );
        } else {
            eprintln!(
                "project '{name}': loaded from {} at revision {} (the scene file is not read again; --project NAME imports it as another project)",
                project.store.path().display(),
                project.revision
            );
        }
        // The first start with no accounts: a one-time link for the first admin.
        let first_admin = if !args.open && !project.store.has_users()? {
            Some(project.store.invite(Role::Admin, None, 24 * 3_600_000)?)
        } else {
            None
        };
        let others = project
            .store
            .projects()?
            .into_iter()
            .map(|p| p.name)
            .filter(|n| *n != name)
            .collect();
        Start::Project(Box::new(project), others, first_admin)
    };
    // A room budget must name an object of the scene served first.
    let scene = match &start {
        Start::Project(project, ..) => &project.scene,
        Start::Memory(scene) => scene,
    };
    if let Err(e) = config.expert.rules.validate_against(scene) {
        let file = args
            .rules
            .as_ref()
            .map_or(String::new(), |p| format!("{}: ", p.display()));
        anyhow::bail!("{file}{}", e.message);
    }
    runtime()?.block_on(async move {
        let mut first_admin = None;
        let mut others = Vec::new();
        let (server, what) = match start {
            Start::Project(project, also, admin) => {
                first_admin = admin;
                others = also;
                let what = format!("project '{}'", project.name);
                (Server::start_project(*project, config).await?, what)
            }
            Start::Memory(scene) => (
                Server::start(*scene, config).await?,
                format!("{} (kept in memory only)", path.display()),
            ),
        };
        println!("Provis session on {what}: {}  (Ctrl-C stops)", server.url());
        for name in others {
            println!("  also project '{name}': {}p/{name}/", server.url());
        }
        if let Some(inv) = first_admin {
            println!(
                "No accounts yet: open this one-time link to sign in as the first admin (valid 24 h): {}",
                super::user::invitation_link(&server.url(), &inv.token)
            );
        }
        server.run_until_ctrl_c().await
    })?;
    Ok(ExitCode::SUCCESS)
}

/// The default project name of a scene file: its name without extension, with characters
/// other than letters, digits, `-` and `_` made `_`.
pub fn project_name(path: &std::path::Path) -> String {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name: String = stem
        .chars()
        .map(|c| {
            if c.is_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if name.is_empty() {
        "scene".into()
    } else {
        name
    }
}

/// A project name given on the command line: 1 to 64 letters, digits, `-` or `_` (it goes
/// into URLs).
pub fn check_project_name(name: &str) -> anyhow::Result<String> {
    let ok = !name.is_empty()
        && name.chars().count() <= 64
        && name
            .chars()
            .all(|c| c.is_alphanumeric() || c == '-' || c == '_');
    if ok {
        Ok(name.to_string())
    } else {
        anyhow::bail!("'{name}' is not a project name: use 1 to 64 letters, digits, '-' or '_'")
    }
}
