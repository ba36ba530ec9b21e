//! The `provis` command line (DESIGN §5).
//!
//! `run` returns `anyhow::Result<ExitCode>`; `main` prints the error chain and exits 1 on
//! failure, as DESIGN §4 asks ("every error exits with status 1").

mod bench;
mod bench_session;
mod convert;
mod illuminance;
mod inspect;
mod output;
mod replay;
mod serve;
mod solve;

use std::path::PathBuf;
use std::process::ExitCode;

pub(crate) use output::write_outputs;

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
        /// scene description (units: see `scene::export::radiance`). Default: `radiance` when
        /// OUTPUT ends in `.rad`, else `scene`.
        #[arg(long)]
        format: Option<convert::Format>,
        #[command(flatten)]
        read: inspect::ReadOptions,
    },
    /// Solve the radiosity of a scene: statistics (elements, links, iterations, residual,
    /// rays, seconds) and, with `-o DIR`, DIR/solution.bin, DIR/textures/*.png and *.exr,
    /// DIR/scene.glb and DIR/scene.wrl.
    Solve {
        /// Scene file (.wrl, .wrl.gz or .mgf).
        scene: PathBuf,
        /// Output folder.
        #[arg(short, long, value_name = "DIR")]
        output: Option<PathBuf>,
        #[command(flatten)]
        solve: solve::SolveOptions,
        /// Continue from a solution written by an earlier `solve -o DIR` of this scene
        /// (DIR/solution.bin) instead of starting from scratch; it keeps its settings.
        #[arg(long, value_name = "FILE")]
        resume: Option<PathBuf>,
        #[command(flatten)]
        export: output::ExportOptions,
        /// One JSON object of statistics on standard output (no progress bar).
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        read: inspect::ReadOptions,
    },
    /// Illuminance (lux) at points: FILE has CSV rows x,y,z,nx,ny,nz (metres; a header
    /// line, blank lines and `#` comments are allowed); prints x,y,z,lux per row, in order.
    Illuminance {
        /// Scene file (.wrl, .wrl.gz or .mgf).
        scene: PathBuf,
        /// CSV file of points and normals.
        #[arg(long, value_name = "FILE")]
        points: PathBuf,
        /// A solution written by `provis solve -o DIR` (DIR/solution.bin) for this scene,
        /// used instead of solving.
        #[arg(long, value_name = "FILE")]
        solution: Option<PathBuf>,
        #[command(flatten)]
        solve: solve::SolveOptions,
        /// A JSON object with the points and the solve's statistics.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        read: inspect::ReadOptions,
    },
    /// Replay a scripted sequence of scene changes and measure, per step, the
    /// incremental lighting update (time to the first updated solution, time to
    /// convergence, links visited and changed) against a from-scratch solve of the same
    /// configuration (time ratio, area-weighted relative L1 error). See docs/replay.md.
    #[command(long_about = REPLAY_ABOUT)]
    Replay(replay::ReplayArgs),
    /// The collaborative session server: the viewer at http://ADDR/, the WebSocket
    /// protocol of docs/protocol.md at /ws, the lighting entity solving in the background.
    Serve(serve::ServeArgs),
    /// Benchmarks (results belong in BENCHMARKS.md).
    Bench {
        #[command(subcommand)]
        which: bench::Which,
    },
}

/// `provis replay --help`: what a step measures.
const REPLAY_ABOUT: &str = "\
Replay a scripted sequence of scene changes and measure the incremental lighting update.

The scene is solved from scratch first. Then, for every step of CHANGES:
  1. its orders are applied to the scene (as the session applies clients' orders) and the
     engine input is rebuilt (apply ms, not counted below);
  2. first update = the incremental update of the previous solution + one iteration
     (first ms; with --budget MS, whether it took at most MS);
  3. converged = further iterations until the stopping rule of `provis solve` (conv ms
     counts from the start of the update, first update included; iter counts them all);
  4. from scratch (unless --no-reference) = a new solve of the same configuration
     (scratch ms); ratio = scratch ms / conv ms; error = area-weighted relative L1
     difference (luminance-weighted channels, 16 samples per polygon side) of the
     incremental solution from the from-scratch one, after the first update (err first)
     and converged (error).
Columns moved/visited/removed/reeval/created: patches and lights changed, links whose
shaft was tested, removed, re-evaluated, created (0 while updates are warm-started
rebuilds). A summary of medians follows; --json prints one JSON document instead.

CHANGES is a JSON list of steps. A step is a list of session orders, the JSON of
docs/protocol.md (move, set-material, set-light, remove, edit; other orders are refused),
or a generator of N steps of relative moves:
  {\"object\": \"Chair1\", \"steps\": 30, \"translate\": [0.02, 0, 0], \"rotate_deg\": [0, 3, 0]}
(\"objects\": [..] moves several together; \"pivot\": [x, y, z] is the centre of rotation in
the parent frame, default the object's own centre). Examples: examples/replay/*.json.";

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
        Command::Solve {
            scene,
            output,
            solve,
            resume,
            export,
            json,
            read,
        } => solve::run(
            &scene,
            output.as_deref(),
            &solve::Run {
                options: solve,
                resume,
                export,
            },
            json,
            &read,
        ),
        Command::Illuminance {
            scene,
            points,
            solution,
            solve,
            json,
            read,
        } => illuminance::run(&scene, &points, solution.as_deref(), &solve, json, &read),
        Command::Replay(args) => replay::run(&args),
        Command::Serve(args) => serve::run(args),
        Command::Bench { which } => bench::run(which),
    }
}
