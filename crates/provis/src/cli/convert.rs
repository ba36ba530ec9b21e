//! `provis convert IN OUT`: VRML97 → normalised VRML97, MGF → VRML97, any scene →
//! Radiance `.rad` (`--format radiance`, or an output ending in `.rad`).

use std::path::Path;
use std::process::ExitCode;

use anyhow::{bail, Context};

use super::read::{load_scene, ReadOptions};

/// Output flavour.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// The scene as Provis sees it: tessellated, PROTOs expanded, units explicit.
    Scene,
    /// The parsed VRML97 file pretty-printed (VRML input only).
    Ast,
    /// A Radiance scene description for `oconv`/`rtrace` (`scene::export::radiance`).
    Radiance,
}

impl Format {
    /// The format asked for, or the one the output's extension implies (`.rad`: Radiance;
    /// anything else: the scene as VRML97).
    pub fn resolve(asked: Option<Format>, output: &Path) -> Format {
        asked.unwrap_or_else(|| {
            if output
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("rad"))
            {
                Format::Radiance
            } else {
                Format::Scene
            }
        })
    }
}

/// Converts `input` into `output`.
pub fn run(
    input: &Path,
    output: &Path,
    format: Format,
    read: &ReadOptions,
) -> anyhow::Result<ExitCode> {
    let text = match format {
        Format::Scene => {
            let s = load_scene(input, read)?;
            scene::export::vrml::to_vrml(&s)
        }
        Format::Radiance => {
            let s = load_scene(input, read)?;
            scene::export::radiance::to_radiance(&s)
        }
        Format::Ast => {
            if input
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("mgf"))
            {
                bail!("--format ast needs a VRML97 input");
            }
            let bytes =
                std::fs::read(input).with_context(|| format!("reading {}", input.display()))?;
            let options = vrml97::LoadOptions {
                strict: read.strict,
                ..Default::default()
            };
            let (_, doc, _) = vrml97::parse_bytes(input, &bytes, &options)
                .map_err(|e| anyhow::anyhow!("{}", e.render().trim_end()))?;
            vrml97::write(&doc)
        }
    };
    if output == Path::new("-") {
        print!("{text}");
    } else {
        std::fs::write(output, text).with_context(|| format!("writing {}", output.display()))?;
    }
    Ok(ExitCode::SUCCESS)
}
