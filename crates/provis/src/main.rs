//! The `provis` command line (DESIGN §5).
//!
//! `run` returns `anyhow::Result<ExitCode>`; `main` prints the error chain and exits 1 on
//! failure, as DESIGN §4 asks ("every error exits with status 1").

mod bench;
mod convert;
mod inspect;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Provis: collaborative virtual prototyping of buildings with physically based lighting.
#[derive(Parser, Debug)]
#[command(name = "provis", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Summarise scene files (VRML97 .wrl/.wrl.gz or MGF .mgf): objects, polygons,
    /// emitters, area, bounding box, warnings. Exits 1 when any file fails to load.
    Inspect {
        /// Scene files.
        #[arg(required = true)]
        scenes: Vec<PathBuf>,
        /// One JSON object per file, one per line.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        read: inspect::ReadOptions,
    },
    /// Convert a scene: VRML97 → normalised VRML97, MGF → VRML97, any → Radiance (.rad).
    Convert {
        /// Input scene (.wrl, .wrl.gz or .mgf).
        input: PathBuf,
        /// Output file (`-` for standard output): VRML97, or Radiance when it ends in `.rad`.
        output: PathBuf,
        /// `scene`: what Provis sees (PROTOs expanded, geometry tessellated into planar
        /// polygons, photometric units in a WorldInfo). `ast`: the parsed VRML97 file
        /// pretty-printed, PROTOs and ROUTEs kept (VRML input only). `radiance`: a Radiance
        /// scene description (units: see `scene::export_radiance`). Default: `radiance` when
        /// OUTPUT ends in `.rad`, else `scene`.
        #[arg(long)]
        format: Option<convert::Format>,
        #[command(flatten)]
        read: inspect::ReadOptions,
    },
    /// Benchmarks (results belong in BENCHMARKS.md).
    Bench {
        #[command(subcommand)]
        which: bench::Which,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Inspect { scenes, json, read } => inspect::run(&scenes, json, &read),
        Command::Convert {
            input,
            output,
            format,
            read,
        } => convert::run(
            &input,
            &output,
            convert::Format::resolve(format, &output),
            &read,
        ),
        Command::Bench { which } => bench::run(which),
    }
}
