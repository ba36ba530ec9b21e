//! MGF (Materials and Geometry Format 2.0, Greg Ward, LBNL) importer into the scene model.
//!
//! # What is read
//! The whole language of the MGF 2.0 entity reference (§3 of "The Materials and Geometry
//! Format"): comments `#`, line continuation with `\`, `o` objects (nested objects become
//! [`ObjectKind::Group`] objects), `xf` transforms with every option (`-t -rx -ry -rz -s -mx
//! -my -mz -i -a`, arrays included, §2.2.2), `i` includes (relative to the including file's
//! folder, with an optional transform), vertex contexts `v`/`p`/`n`, colour contexts
//! `c`/`cxy`/`cspec`/`cct`/`cmix` (conversion notes below), material
//! contexts `m`/`sides`/`rd`/`td`/`ed`/`rs`/`ts`/`ir`, faces `f` (any number of vertices,
//! concave, holes by seams) and the primitives `sph`, `cyl`, `cone`, `ring`, `torus`,
//! `prism`. The parser library's face-with-holes entity `fh` (contours separated by `-`) is
//! read too. `ies` luminaires are not supported yet (a warning); unknown entities are
//! ignored with a counted `unknown-entity` warning, as the parser library does by default
//! ("prints an error message on the first unknown entity and keeps a count … ignoring
//! unknown entities offers a certain base level of forward compatibility", MGF parser
//! library §5, `mg_uhand`).
//!
//! # Frames and units
//! MGF is Z-up; every point is converted to the scene's +Y-up frame (DESIGN §4) as
//! `(x, y, z) → (x, z, −y)`, a rotation of −90° about X, so handedness and face
//! orientation (the right-hand rule of the `f` entity) are preserved. MGF lengths are
//! metres (§2 "MGF Basics": "The default coordinate system in MGF is right-handed with
//! distances given in meters"), as are the scene's. MGF transforms are applied to the
//! geometry itself; objects keep identity transforms.
//!
//! # Colours
//! MGF colours (`cxy` CIE 1931 chromaticities, `cspec` spectra, `cct` black bodies, `cmix`
//! photometric mixtures) are kept as CIE XYZ with Y = 1 and converted to linear RGB by
//! CIE xy + Y → XYZ (`X = x·Y/y`, `Z = (1 − x − y)·Y/y`) → von Kries scaling of MGF's
//! equal-energy white (the neutral grey of the unnamed colour context) onto D65 (`X·0.95047`,
//! `Z·1.08883`) → the standard XYZ → linear Rec. 709 matrix (IEC 61966-2-1). Grey stays
//! grey and `luminance(rgb) = Y` with DESIGN §4's Rec. 709 weights; out-of-gamut
//! components are clipped to 0 (a counted `colour-out-of-gamut` warning). Spectra are
//! integrated every 10 nm over 380–780 nm against the CIE 1931 2° observer.
//!
//! # Materials
//! * ρ (reflectance) = `rd` × the colour current when `rd` was given, in linear Rec. 709 RGB
//!   with `luminance(ρ) = rd` (colour conversion: CIE xy + Y → XYZ → von Kries adaptation of
//!   MGF's equal-energy white to D65 → linear Rec. 709; see the `color` submodule).
//! * specular = `rs` × its colour; transmittance = `td` × colour + `ts` × colour.
//!   As RenderPark does, ρ + specular (and the transmittances) are scaled down, with a
//!   warning, when a channel would reach 1.
//! * Exitance from `ed`. The `ed` page of the MGF reference: "Set the diffuse emittance for
//!   the current material to ε_d lumens per square meter using the current color to
//!   determine the spectral characteristics … The total lumen output of a convex emitting
//!   object is the radiating area of that object multiplied by its emittance." So `ed` is
//!   already a luminous (Lambertian, self-emitted) exitance in lm/m², the scene's unit: the
//!   material's exitance is `ed` × its colour with `luminance(exitance) = ed`, no scale.
//!   (RenderPark divides by its white efficacy 183.07 lm/W only because it computes in
//!   W/m².) `emissive_color` is set to `exitance / S` (S = the scene's emission scale) so
//!   that exporting to VRML reproduces the exitance.
//! * `sides 2` (the default: "The default number of sides is two") → [`Shape::two_sided`];
//!   `sides 1` → one-sided. `ir` is accepted and not used by radiosity.
//!
//! # Shapes and polygons
//! Faces go to one [`Shape`] object per run of consecutive faces with the same (object,
//! material); a shape is named `object:material`. Faces are split into planar convex
//! triangles and quads exactly as RenderPark does it (see the `faces` submodule), and
//! curved primitives are tessellated like the MGF parser library with `nqcdivs` = 4
//! segments per quarter circle, RenderPark's default (`-nqcdivs`; the stock parser's
//! `MG_NQCD` is 5). Hence [`Stats::polygons`] is RenderPark's count of input polygons:
//! the number of patches its MGF reader creates (its `numberOfElements` statistic), one
//! per triangle or quad, with its defaults `-nqcdivs 4` and `-force-onesided` (two-sided
//! faces are not doubled). A triangle or convex quad is one polygon; a concave quad or an
//! n-gon becomes its ear-clipped triangles minus the zero-area ears (convex n-gons too: a
//! fan would give the same n − 2 triangles but not always the same zero-area ones); a
//! sphere is `2·4·16 = 128` polygons, a cylinder, cone or ring 16, a torus 256, a prism N
//! sides plus its two caps. RenderPark's single-precision arithmetic in these face tests
//! is reproduced, because seams and slivers sit right at its 1e-6 thresholds; the counts
//! were checked against RenderPark's own reader on every shared scene (cornell 16, office2
//! 422, office3 12,607, hospital 24,982, classroom 5,250, graz 13,948).
//! Degenerate faces are dropped with a counted `degenerate-polygon` warning.
//!
//! # Errors
//! Bad numbers, wrong argument counts, undefined vertex/material/colour names and missing
//! includes are errors naming the file, line and column and what was expected; nothing is
//! returned in that case. No input makes the reader panic.
//!
//! # Structure
//! The `parser` submodule resolves the entities (contexts, transforms, includes, primitives)
//! into a plain description, faces with their material (the `description` submodule); the
//! `builder` turns it into the scene. Files come through a [`Loader`]: the file system
//! ([`FsLoader`]) for [`load`], [`load_with`], [`load_str`] and [`load_str_with`], any other
//! source through [`load_from`].
//!
//! [`ObjectKind::Group`]: crate::model::ObjectKind::Group
//! [`Shape`]: crate::model::Shape
//! [`Shape::two_sided`]: crate::model::Shape::two_sided

mod builder;
mod color;
mod description;
mod faces;
mod lexer;
mod loader;
mod options;
mod parser;
mod primitives;
mod xform;

use std::path::Path;

use crate::error::Error;
use crate::model::Scene;
// What the unit tests (`use super::*`) name besides the entry points.
#[cfg(test)]
use {
    crate::model::{ObjectKind, Shape},
    glam::Vec3,
};

pub use loader::{FsLoader, Loader};
pub use options::{Options, Stats, UpAxis};

/// Reads an MGF file (following its `i` includes) into a scene.
pub fn load(path: &Path) -> Result<Scene, Error> {
    load_with(path, &Options::default()).map(|(s, _)| s)
}

/// [`load`] with options, also returning the [`Stats`].
pub fn load_with(path: &Path, options: &Options) -> Result<(Scene, Stats), Error> {
    load_from(&mut FsLoader, path, options)
}

/// [`load_with`] reading the file and its includes through `loader`.
pub fn load_from(
    loader: &mut dyn Loader,
    path: &Path,
    options: &Options,
) -> Result<(Scene, Stats), Error> {
    let text = loader
        .read(path)
        .map_err(|e| Error::msg(format!("cannot read MGF file {}: {e}", path.display())))?;
    let text = String::from_utf8_lossy(&text);
    load_text(loader, path, &text, options)
}

/// Reads MGF text; `name` is used in messages and includes are resolved relative to its
/// folder.
pub fn load_str(name: &str, text: &str) -> Result<Scene, Error> {
    load_str_with(name, text, &Options::default()).map(|(s, _)| s)
}

/// [`load_str`] with options, also returning the [`Stats`].
pub fn load_str_with(name: &str, text: &str, options: &Options) -> Result<(Scene, Stats), Error> {
    load_text(&mut FsLoader, Path::new(name), text, options)
}

fn load_text(
    loader: &mut dyn Loader,
    path: &Path,
    text: &str,
    options: &Options,
) -> Result<(Scene, Stats), Error> {
    let mut builder = builder::Builder::new(options);
    let read = parser::parse(path, text, options, loader, &mut builder)?;
    let (mut scene, built) = builder.finish();
    scene.source = Some(path.to_path_buf());
    let stats = Stats {
        files: read.files,
        entities: read.entities,
        faces: read.faces,
        primitives: read.primitives,
        ..built
    };
    Ok((scene, stats))
}

#[cfg(test)]
mod tests;
