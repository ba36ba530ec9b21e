//! How every command reads its scene: the reading options (`--strict`, `--mgf-up`) and the
//! loading of a file with the command line's error display.

use std::path::Path;

/// How to read scene files, from the command line's options.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct ReadOptions {
    /// Treat unknown VRML node types as errors instead of skipping them with a warning.
    #[arg(long)]
    pub strict: bool,
    /// Which MGF axis is up: `z` (MGF's convention) or `y` (files modelled Y-up).
    #[arg(long, value_enum, default_value_t = Up::Z)]
    pub mgf_up: Up,
}

/// The MGF up axis, as given on the command line.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Up {
    /// Z up (MGF's convention).
    #[default]
    Z,
    /// Y up.
    Y,
}

/// Loads a scene (MGF by extension, VRML97 otherwise).
pub fn load(path: &Path, read: &ReadOptions) -> Result<scene::Scene, scene::Error> {
    let mut options = scene::LoadOptions::default();
    options.vrml.load.strict = read.strict;
    options.mgf.up = match read.mgf_up {
        Up::Z => scene::mgf::UpAxis::Z,
        Up::Y => scene::mgf::UpAxis::Y,
    };
    scene::load_with(path, &options)
}

/// Loads a scene; the error shows file:line:column and a snippet when the reader gave
/// them.
pub fn load_scene(path: &Path, read: &ReadOptions) -> anyhow::Result<scene::Scene> {
    load(path, read).map_err(|e| rendered(&e))
}

/// A scene error as the command line shows it: the reader's rendering (location and
/// snippet), else its message.
pub fn rendered(e: &scene::Error) -> anyhow::Error {
    if e.rendered.is_empty() {
        anyhow::anyhow!("{e}")
    } else {
        anyhow::anyhow!("{}", e.rendered.trim_end())
    }
}
