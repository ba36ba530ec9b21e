//! The files of `provis solve -o DIR` (DESIGN §5): `solution.bin` (reloadable with
//! `provis illuminance --solution`), the radiosity textures, `scene.glb` and `scene.wrl`.

use std::io::BufWriter;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};

/// Texture and display options of `provis solve -o DIR`.
#[derive(clap::Args, Clone, Debug)]
pub struct ExportOptions {
    /// Texture resolution: texels per metre along each side of a polygon (rounded to a
    /// power of two).
    #[arg(long, value_name = "T", default_value_t = radiosity::TextureSettings::default().texels_per_metre)]
    pub texels_per_metre: f32,
    /// Largest texture side per polygon, texels.
    #[arg(long, value_name = "N", default_value_t = radiosity::TextureSettings::default().max_size)]
    pub max_texture_size: u32,
    /// Display exposure k of the PNG textures: texel = sRGB(clamp(k × B)), B in lm/m²
    /// (default: 0.18 / the log-average luminance).
    #[arg(long, value_name = "K")]
    pub exposure: Option<f32>,
    /// Textures of the elements' exact means (constant blocks) instead of their smooth
    /// reconstruction (corners averaged between neighbours, sharp jumps kept).
    #[arg(long)]
    pub blocky: bool,
    /// The final gather at texels: every texel's direct and reflected light computed at
    /// the texel, finer texels on the sides a shadow edge crosses (docs/textures.md);
    /// `--texel-gather direct` gathers only the direct light (faster), the reflected light
    /// from the smooth reconstruction of the elements.
    #[arg(long, value_enum, value_name = "WHAT", num_args = 0..=1, default_missing_value = "full", conflicts_with = "blocky")]
    pub texel_gather: Option<TexelGatherArg>,
}

/// What `--texel-gather` computes at the texels (`radiosity::TexelGather`).
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum TexelGatherArg {
    /// The direct and the reflected light.
    Full,
    /// The direct light only.
    Direct,
}

impl From<TexelGatherArg> for radiosity::TexelGather {
    fn from(a: TexelGatherArg) -> radiosity::TexelGather {
        match a {
            TexelGatherArg::Full => radiosity::TexelGather::Full,
            TexelGatherArg::Direct => radiosity::TexelGather::Direct,
        }
    }
}

impl ExportOptions {
    /// Refuses values out of range.
    pub fn check(&self) -> anyhow::Result<()> {
        let t = self.texels_per_metre;
        if !(t.is_finite() && t > 0.0) {
            bail!("--texels-per-metre {t}: must be a positive number");
        }
        if self.max_texture_size == 0 || self.max_texture_size > 8192 {
            bail!(
                "--max-texture-size {}: must be 1 to 8192",
                self.max_texture_size
            );
        }
        if let Some(k) = self.exposure {
            if !(k.is_finite() && k > 0.0) {
                bail!("--exposure {k}: must be a positive number");
            }
        }
        Ok(())
    }
}

/// Writes every output of a solve into `dir` (created if needed); returns the paths
/// written.
pub fn write_outputs(
    dir: &Path,
    scene: &scene::Scene,
    input: &radiosity::Input,
    solver: &radiosity::Solver,
    options: &ExportOptions,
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
    let atlases = solver.atlases(&radiosity::TextureSettings {
        texels_per_metre: options.texels_per_metre,
        max_size: options.max_texture_size,
        smooth: !options.blocky,
        gather: options
            .texel_gather
            .map_or(radiosity::TexelGather::Off, Into::into),
        ..radiosity::TextureSettings::default()
    });
    let export = provis::export::Export::new(scene, input, atlases, options.exposure);
    written.extend(export.write_all(dir)?);
    Ok(written)
}
