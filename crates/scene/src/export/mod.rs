//! Writing a [`Scene`](crate::Scene) in other formats: normalised VRML97 ([`vrml`]) and a
//! Radiance scene description ([`radiance`]), for another renderer to check the lighting.

pub mod radiance;
pub mod vrml;
