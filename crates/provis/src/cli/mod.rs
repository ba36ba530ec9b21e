//! The `provis` command line (DESIGN §5): the clap types of every command and the
//! dispatch to its module (one file or folder per command).
//!
//! [`main`] prints the error chain and exits 1 on failure, as DESIGN §4 asks ("every error
//! exits with status 1"); clap's usage errors (an unknown option, a malformed or
//! out-of-range value) exit 2.

mod bench;
mod check;
mod convert;
mod illuminance;
mod inspect;
mod library;
mod options;
mod output;
mod project;
mod read;
mod render;
mod replay;
mod report;
mod serve;
mod solve;
mod user;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use read::ReadOptions;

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
        read: ReadOptions,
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
        /// scene description (units: see `scene::export::radiance`). Default: `radiance` when
        /// OUTPUT ends in `.rad`, else `scene`.
        #[arg(long)]
        format: Option<convert::Format>,
        #[command(flatten)]
        read: ReadOptions,
    },
    /// Solve the radiosity of a scene: statistics (elements, links, iterations, residual,
    /// rays, seconds) and, with `-o DIR`, DIR/solution.bin, DIR/textures/*.png and *.exr,
    /// DIR/scene.glb and DIR/scene.wrl.
    Solve(solve::SolveArgs),
    /// Illuminance (lux) at points: FILE has CSV rows x,y,z,nx,ny,nz (metres; a header
    /// line, blank lines and `#` comments are allowed); prints x,y,z,lux per row, in order.
    Illuminance(illuminance::IlluminanceArgs),
    /// Replay a scripted sequence of scene changes and measure, per step, the
    /// incremental lighting update (time to the first updated solution, time to
    /// convergence, links visited and changed) against a from-scratch solve of the same
    /// configuration (time ratio, area-weighted relative L1 error). See docs/replay.md.
    #[command(long_about = replay::LONG_ABOUT)]
    Replay(replay::ReplayArgs),
    /// The Expert offline: check a scene against the rules (power budget, floor load,
    /// collision, support; see docs/expert.md). Exits 3 when a finding is an error, 1 when
    /// the scene or the rules cannot be read.
    Check(check::CheckArgs),
    /// The lighting report: the rules' task areas measured as calculation surfaces (Ē_m,
    /// E_min, E_max, U₀ against EN 12464-1, false-colour plans with isolines), the
    /// luminaire schedule, the Expert's findings and the method, written to DIR as
    /// report.json, report.html and (with Chromium) report.pdf. See docs/report.md.
    Report(report::ReportArgs),
    /// A picture of the solved lighting from a camera: each pixel the luminance of the
    /// surface it sees (the illuminance gathered there, or its element's radiosity), as a
    /// Radiance .hdr (cd/m²) or a tone-mapped .png. See docs/render.md.
    Render(render::RenderArgs),
    /// The component library: list (and validate) a folder of components (see
    /// library/README.md).
    Library {
        #[command(subcommand)]
        command: library::LibraryCommand,
    },
    /// The collaborative session server: the viewer at http://ADDR/, the WebSocket
    /// protocol of docs/protocol.md at /ws, the lighting entity solving in the background.
    Serve(serve::ServeArgs),
    /// Write a stored project as a scene file: as it is now (`PROJECT`) or at a past
    /// revision (`PROJECT@REV`); VRML97, or Radiance when OUT ends in `.rad`.
    Export(project::ExportArgs),
    /// The version history of a stored project: its changes, newest first (revision, time,
    /// author, verb, objects).
    History(project::HistoryArgs),
    /// The projects of a data folder's store.
    Projects(project::ProjectsArgs),
    /// Import a scene file as a new project of a data folder's store (a running server
    /// serves it at /p/NAME/).
    Import(project::ImportArgs),
    /// The accounts of a data folder: add, list, remove, grant, invite.
    User {
        #[command(subcommand)]
        command: user::UserCommand,
    },
    /// Benchmarks (results belong in BENCHMARKS.md).
    Bench {
        #[command(subcommand)]
        which: bench::Which,
    },
}

/// Parses the command line, runs the command and maps its result to the exit status.
pub fn main() -> ExitCode {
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
        Command::Solve(args) => solve::run(&args),
        Command::Illuminance(args) => illuminance::run(&args),
        Command::Replay(args) => replay::run(&args),
        Command::Check(args) => check::run(&args),
        Command::Report(args) => report::run(&args),
        Command::Render(args) => render::run(&args),
        Command::Library { command } => library::run(&command),
        Command::Serve(args) => serve::run(args),
        Command::Export(args) => project::export(&args),
        Command::History(args) => project::history(&args),
        Command::Projects(args) => project::projects(&args),
        Command::Import(args) => project::import(&args),
        Command::User { command } => user::run(command),
        Command::Bench { which } => bench::run(which),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn the_command_line_is_consistent() {
        Cli::command().debug_assert();
    }
}
