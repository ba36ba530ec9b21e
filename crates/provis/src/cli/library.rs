//! `provis library list [DIR] [--json]`: the components of a library folder (DESIGN §5,
//! `library/README.md`). Every component is validated; the bad ones are reported on
//! stderr with file:line:column and make the exit status 1, the good ones still list.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use provis::library::{self, Component};

/// `provis library …`
#[derive(clap::Subcommand, Debug)]
pub enum LibraryCommand {
    /// List the components: id, name, mass, power, flux or photometry, anchors, LOD levels,
    /// documentation. Exits 1 when a component is invalid (the others are still listed).
    List {
        /// The library folder. Default: `library/` in the current folder when there is one,
        /// else the repository's `library/` (where this binary was built from).
        dir: Option<PathBuf>,
        /// One JSON object `{"components": [...], "errors": [{file, line, column, message}]}`.
        #[arg(long)]
        json: bool,
    },
}

/// Runs `library`.
pub fn run(command: &LibraryCommand) -> anyhow::Result<ExitCode> {
    let LibraryCommand::List { dir, json } = command;
    let dir = dir.clone().unwrap_or_else(library::default_dir);
    let lib = library::read_dir(&dir)?;
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if *json {
        writeln!(out, "{}", serde_json::to_string(&lib)?)?;
    } else {
        for c in &lib.components {
            print_component(&mut out, c)?;
        }
        writeln!(
            out,
            "{} components, {} invalid",
            lib.components.len(),
            lib.errors.len()
        )?;
    }
    for e in &lib.errors {
        eprintln!("error: {e}");
    }
    Ok(if lib.errors.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

fn print_component(out: &mut impl Write, c: &Component) -> std::io::Result<()> {
    let light = match (&c.flux_lm, &c.photometry) {
        (_, Some(p)) => format!("  photometry {}", p.display()),
        (Some(f), None) => format!("  {f} lm"),
        _ => String::new(),
    };
    writeln!(
        out,
        "{:<20} {:<40} {:>6.1} kg {:>6.1} W{light}  LOD {}",
        c.id, c.name, c.mass_kg, c.power_w, c.lods
    )?;
    let anchors: Vec<String> = c
        .anchors
        .iter()
        .map(|a| {
            let kinds: Vec<&str> = a
                .links
                .iter()
                .map(|l| match l.kind {
                    library::LinkKind::Fixed => "fixed",
                    library::LinkKind::Hinge => "hinge",
                    library::LinkKind::Slider => "slider",
                })
                .collect();
            format!("{} ({})", a.name, kinds.join("/"))
        })
        .collect();
    writeln!(out, "    anchors: {}", anchors.join(", "))?;
    writeln!(out, "    documentation: {}", c.documentation.display())
}
