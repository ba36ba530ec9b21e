//! The files of `provis solve -o DIR` (DESIGN §5): `solution.bin` (reloadable with
//! `provis illuminance --solution`), the radiosity textures, `scene.glb` and `scene.wrl`.

use std::io::BufWriter;
use std::path::{Path, PathBuf};

use anyhow::Context;

/// Writes every output of a solve into `dir` (created if needed); returns the paths
/// written.
pub fn write_outputs(
    dir: &Path,
    scene: &scene::Scene,
    input: &radiosity::Input,
    solver: &radiosity::Solver,
) -> anyhow::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut written = Vec::new();
    let path = dir.join("solution.bin");
    let file = std::fs::File::create(&path)
        .with_context(|| format!("cannot create {}", path.display()))?;
    solver
        .write_solution(&mut BufWriter::new(file))
        .with_context(|| format!("cannot write {}", path.display()))?;
    written.push(path);
    let atlases = solver.atlases(&radiosity::TextureSettings::default());
    let export = provis::export::Export::new(scene, input, atlases, None);
    written.extend(export.write_all(dir)?);
    Ok(written)
}
