//! Measured luminaires: the two file formats lighting designers exchange, read with errors
//! that name the file, line and column, into one [`Distribution`] of luminous intensity
//! I(C, γ) in candela.
//!
//! - [`ies`]: IES LM-63 (1986 to 2019 editions; photometric types A, B and C; `TILT`;
//!   absolute photometry, lumens per lamp −1);
//! - [`ldt`]: EULUMDAT (symmetries 0–4, cd/klm × the lamps' flux, decimal commas);
//! - [`luminaire`]: either, as one [`Luminaire`] (distribution, flux, power, colour
//!   temperature), read by [`read`].
//!
//! The crate knows no scene: where a luminaire stands and how it is turned is the caller's
//! (DESIGN's scene contract: γ = 0 along the luminaire's local −Y, C = 0 along +X, C = 90°
//! along −Z).

pub mod distribution;
pub mod ies;
pub mod ldt;
pub mod luminaire;

pub use distribution::{Distribution, Symmetry, System};
pub use luminaire::{cct_to_rgb, read, Luminaire, Opening};

/// A photometric file that cannot be read: where and why.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize, thiserror::Error)]
#[error("{file}:{line}:{column}: {message}")]
pub struct Error {
    /// The file, as the caller named it.
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// What was expected.
    pub message: String,
}

#[cfg(test)]
mod tests;
