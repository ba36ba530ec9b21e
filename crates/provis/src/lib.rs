//! The Provis application as a library: the authoritative collaborative [`session`], the
//! WebSocket [`protocol`], the [`lighting`] entity (the éclairagiste), the Expert entity
//! ([`expert_entity`]), the HTTP +
//! WebSocket [`server`] and the [`export`] of radiosity solutions (textures, glTF,
//! VRML97), the durable [`store`] of projects (SQLite), the lighting [`report`], and pictures of a solution ([`render`]). The `provis` binary (`main.rs` and `cli/`) is the command line; the server and its
//! integration tests build on this library.

pub mod clock;
pub mod expert_entity;
pub mod export;
pub mod library;
pub mod lighting;
pub mod protocol;
pub mod render;
pub mod report;
pub mod server;
pub mod session;
pub mod store;
