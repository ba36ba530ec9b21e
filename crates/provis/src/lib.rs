//! The Provis application as a library: the authoritative collaborative [`session`], the
//! WebSocket [`protocol`] and the [`export`] of radiosity solutions (textures, glTF,
//! VRML97). The `provis` binary (`main.rs`) is the command line; the server and its
//! integration tests build on this library.

pub mod export;
pub mod protocol;
pub mod session;
