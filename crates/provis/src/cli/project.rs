//! The stored projects of a data folder (`provis serve --data DIR`):
//! `provis import --data DIR SCENE [--project NAME]`, `provis projects --data DIR`,
//! `provis history --data DIR PROJECT` and
//! `provis export --data DIR PROJECT[@REV] OUT` (VRML97, or Radiance when OUT ends in
//! `.rad`). They read the store beside a running server (SQLite's WAL lets them).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use provis::store::Store;

/// `provis export`'s options.
#[derive(clap::Args, Debug)]
pub struct ExportArgs {
    /// The data folder holding the store.
    #[arg(long, value_name = "DIR", default_value = "provis-data")]
    pub data: PathBuf,
    /// The project, and optionally a revision: `office` (as it is now) or `office@42` (as
    /// it was at session revision 42; `provis history` lists them).
    #[arg(value_name = "PROJECT[@REV]")]
    pub project: String,
    /// Output file (`-` for standard output): VRML97, or Radiance when it ends in `.rad`.
    pub output: PathBuf,
}

/// `provis history`'s options.
#[derive(clap::Args, Debug)]
pub struct HistoryArgs {
    /// The data folder holding the store.
    #[arg(long, value_name = "DIR", default_value = "provis-data")]
    pub data: PathBuf,
    /// The project.
    pub project: String,
    /// At most this many changes, newest first.
    #[arg(long, default_value_t = 50)]
    pub limit: usize,
    /// One JSON object per change, one per line.
    #[arg(long)]
    pub json: bool,
}

/// `provis projects`'s options.
#[derive(clap::Args, Debug)]
pub struct ProjectsArgs {
    /// The data folder holding the store.
    #[arg(long, value_name = "DIR", default_value = "provis-data")]
    pub data: PathBuf,
    /// One JSON object per project, one per line.
    #[arg(long)]
    pub json: bool,
}

/// `provis import`'s options.
#[derive(clap::Args, Debug)]
pub struct ImportArgs {
    /// The data folder holding the store (made if absent).
    #[arg(long, value_name = "DIR", default_value = "provis-data")]
    pub data: PathBuf,
    /// The scene file (VRML97 or MGF).
    pub scene: PathBuf,
    /// The project's name (default: the scene file's name without extension).
    #[arg(long, value_name = "NAME")]
    pub project: Option<String>,
    /// The project's own Expert rules (TOML, docs/expert.md), in force instead of the
    /// server's `--rules`; `PUT /api/rules` changes them later.
    #[arg(long, value_name = "FILE")]
    pub rules: Option<PathBuf>,
    #[command(flatten)]
    pub read: super::read::ReadOptions,
}

/// `PROJECT` or `PROJECT@REV`.
pub(super) fn split_revision(spec: &str) -> anyhow::Result<(&str, Option<u64>)> {
    match spec.rsplit_once('@') {
        None => Ok((spec, None)),
        Some((name, rev)) => {
            let rev = rev.parse::<u64>().with_context(|| {
                format!("'{spec}': the revision after '@' must be a whole number")
            })?;
            Ok((name, Some(rev)))
        }
    }
}

/// Opens the store of `dir`, which must exist (these commands never create one).
pub(super) fn open(dir: &Path) -> anyhow::Result<Store> {
    let file = dir.join(provis::store::FILE_NAME);
    if !file.is_file() {
        anyhow::bail!(
            "{} has no store ({}): `provis serve --data {}` makes one",
            dir.display(),
            provis::store::FILE_NAME,
            dir.display()
        );
    }
    Ok(Store::open_file(&file)?)
}

/// Runs `provis export`.
pub fn export(args: &ExportArgs) -> anyhow::Result<ExitCode> {
    let store = open(&args.data)?;
    let (name, revision) = split_revision(&args.project)?;
    let scene = match revision {
        Some(r) => store.scene_at(name, r)?,
        None => store.load(name, 0)?.scene,
    };
    let format = super::convert::Format::resolve(None, &args.output);
    let text = match format {
        super::convert::Format::Radiance => scene::export::radiance::to_radiance(&scene),
        _ => scene::export::vrml::to_vrml(&scene),
    };
    if args.output == Path::new("-") {
        print!("{text}");
    } else {
        std::fs::write(&args.output, text)
            .with_context(|| format!("writing {}", args.output.display()))?;
    }
    Ok(ExitCode::SUCCESS)
}

/// Runs `provis history`.
pub fn history(args: &HistoryArgs) -> anyhow::Result<ExitCode> {
    let store = open(&args.data)?;
    let changes = store.history(&args.project, args.limit, None)?;
    for c in &changes {
        if args.json {
            println!("{}", serde_json::to_string(c)?);
        } else {
            println!(
                "{:>8}  {} UTC  {:<16} {:<14} {}",
                c.revision,
                provis::clock::utc(c.at_ms),
                c.author,
                c.verb,
                c.targets.join(", ")
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Runs `provis projects`.
pub fn projects(args: &ProjectsArgs) -> anyhow::Result<ExitCode> {
    let store = open(&args.data)?;
    for p in store.projects()? {
        if args.json {
            println!("{}", serde_json::to_string(&p)?);
        } else {
            println!(
                "{:<24} revision {:>8}  {:>6} changes  imported {} UTC from {}",
                p.name,
                p.revision,
                p.changes,
                provis::clock::utc(p.created_ms),
                p.source
                    .as_deref()
                    .map_or("?".into(), |s| s.display().to_string())
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Runs `provis import`: a new project of the store, served by a running `provis serve
/// --data DIR` at `/p/NAME/` from the next request on.
pub fn import(args: &ImportArgs) -> anyhow::Result<ExitCode> {
    let name = match &args.project {
        Some(name) => super::serve::check_project_name(name)?,
        None => super::serve::project_name(&args.scene),
    };
    let mut store = Store::open(&args.data)?;
    if store.project(&name)?.is_some() {
        anyhow::bail!(
            "{} has a project '{name}' already: choose another name with --project NAME",
            args.data.display()
        );
    }
    let scene = super::read::load_scene(&args.scene, &args.read)
        .with_context(|| format!("cannot load {}", args.scene.display()))?;
    // The rules are checked against the scene before anything is written.
    let rules = match &args.rules {
        Some(path) => {
            let (rules, text) = super::check::read_rules_text(Some(path))?;
            if let Err(e) = rules.validate_against(&scene) {
                anyhow::bail!("{}: {}", path.display(), e.message);
            }
            Some(text)
        }
        None => None,
    };
    let id = store
        .create_project(&name, &scene)
        .with_context(|| format!("cannot import project '{name}'"))?;
    if let Some(text) = rules {
        let at = provis::store::unix_ms() as u64;
        store
            .set_rules(id, at, "provis import", Some(&text))
            .with_context(|| format!("cannot keep the rules of project '{name}'"))?;
    }
    eprintln!(
        "project '{name}': imported {} into {} (served at /p/{name}/)",
        args.scene.display(),
        store.path().display()
    );
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn revisions_and_dates_read_and_print() {
        assert_eq!(split_revision("office").unwrap(), ("office", None));
        assert_eq!(split_revision("office@42").unwrap(), ("office", Some(42)));
        assert!(split_revision("office@x").is_err());
        assert_eq!(provis::clock::utc(1_798_113_600_000), "2026-12-24 12:00:00");
    }
}
