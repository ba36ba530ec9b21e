//! The `provis` command line (DESIGN §5).
//!
//! `run` returns `anyhow::Result<ExitCode>`; `main` prints the error chain and exits 1 on
//! failure, as DESIGN §4 asks ("every error exits with status 1").

mod bench;
mod bench_session;
mod convert;
mod inspect;
mod serve;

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
    /// Convert a scene: VRML97 → normalised VRML97, MGF → VRML97.
    Convert {
        /// Input scene (.wrl, .wrl.gz or .mgf).
        input: PathBuf,
        /// Output VRML97 file (`-` for standard output).
        output: PathBuf,
        /// `scene`: what Provis sees (PROTOs expanded, geometry tessellated into planar
        /// polygons, photometric units in a WorldInfo). `ast`: the parsed VRML97 file
        /// pretty-printed, PROTOs and ROUTEs kept (VRML input only).
        #[arg(long, default_value = "scene")]
        format: convert::Format,
        #[command(flatten)]
        read: inspect::ReadOptions,
    },
    /// The collaborative session server: the viewer at http://ADDR/, the WebSocket
    /// protocol of docs/protocol.md at /ws, the lighting entity solving in the background.
    Serve(serve::ServeArgs),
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
        } => convert::run(&input, &output, format, &read),
        Command::Serve(args) => serve::run(args),
        Command::Bench { which } => bench::run(which),
    }
}
