//! The `provis` binary: the command line of [`cli`], over the `provis` library.

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
