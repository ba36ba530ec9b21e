//! The WebSocket protocol between the server and its clients (docs/protocol.md): typed
//! JSON messages, one per text frame, with a `type` tag; the version is agreed once, in
//! `hello` and `welcome`. Decoding never panics and never trusts sizes: a message is
//! refused before parsing when it is larger than [`MAX_MESSAGE_BYTES`].

use serde::{Deserialize, Serialize};

use crate::lighting::LightingStatus;
use crate::session::{Event, Order, Role, Snapshot, UserId};

pub use crate::session::ErrorCode;

/// The protocol version this build speaks.
pub const VERSION: u32 = 1;

/// Largest message accepted from a client, in bytes (a WebSocket text frame). Orders are
/// small; the largest is a modification tree (the session bounds those at 256 KiB).
pub const MAX_MESSAGE_BYTES: usize = 1024 * 1024;

/// A message from a client.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ClientMessage {
    /// The first message of a connection: join the session.
    Hello {
        /// The protocol version the client speaks.
        v: u32,
        /// The user's name.
        name: String,
        /// The role asked for; the server grants it or less (its policy decides).
        #[serde(default)]
        role: Option<Role>,
        /// A credential (`provis user add` prints one) when the connection carries no
        /// session cookie or `Authorization` header.
        #[serde(default)]
        token: Option<String>,
        /// A reconnecting client: the server run (`welcome.epoch`) and the last revision it
        /// applied. The server then sends only the events it missed, when it still has them.
        #[serde(default)]
        resume: Option<Resume>,
    },
    /// An order to the session.
    Order {
        /// The client's correlation number, echoed in `accepted` or `error`.
        id: u64,
        /// The order.
        order: Order,
    },
    /// What is the illuminance at `point` on a surface facing `normal`, and the luminance of
    /// that surface, in the live lighting solution? Answered by `illuminance` (or `error`
    /// with this `id`). Changes nothing, so it is not an order and has no revision.
    Illuminance {
        /// The client's correlation number, echoed in the answer.
        id: u64,
        /// The point, world metres.
        point: [f64; 3],
        /// The normal of the surface there, towards the side lit (any length but zero).
        normal: [f64; 3],
    },
    /// What are the calculation surfaces of the project's task areas (its rules'
    /// `[[task-area]]`s) in the live lighting: their grids, values and isolines? Answered
    /// by `surfaces` (or `error` with this `id`). Changes nothing.
    Surfaces {
        /// The client's correlation number, echoed in the answer.
        id: u64,
    },
    /// Liveness check; answered by `pong`.
    Ping {
        /// Echoed.
        id: u64,
    },
    /// The client leaves (closing the connection does the same).
    Bye,
}

/// Where a reconnecting client left off.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Resume {
    /// The server run it was connected to (`welcome.epoch`).
    pub epoch: String,
    /// The last revision it applied.
    pub revision: u64,
}

/// A message from the server.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ServerMessage {
    /// The answer to `hello`: who the client is, and the session's current state.
    Welcome {
        /// The protocol version the server speaks.
        v: u32,
        /// The client's user id.
        user: UserId,
        /// The role granted.
        role: Role,
        /// This run of the server (a new one after a restart): what `resume` names.
        epoch: String,
        /// Everything up to `snapshot.revision`; events after it follow. Absent when
        /// `resumed`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        snapshot: Option<Box<Snapshot>>,
        /// The `resume` was granted: no snapshot; the events after the client's revision
        /// follow, its own join last among them.
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        resumed: bool,
    },
    /// The client's order `id` was accepted; its events (already sent) end at `revision`.
    Accepted {
        /// The order's correlation number.
        id: u64,
        /// The order's revision.
        revision: u64,
    },
    /// A change of the session's state, broadcast to every client.
    Event {
        /// The event.
        event: Event,
    },
    /// Something the client sent was refused; the session and the connection go on
    /// (except after `unsupported-version` or a `hello` the session refused, after which
    /// the server closes).
    Error {
        /// The order's correlation number, when the error answers an order.
        id: Option<u64>,
        /// Why, for programs.
        code: ErrorCode,
        /// Why, for people.
        reason: String,
    },
    /// The answer to `illuminance`: the lighting at the point, from the lighting entity's
    /// solution of `scene_revision` (final gather, [`crate::lighting::query`]).
    Illuminance {
        /// The query's correlation number.
        id: u64,
        /// The scene revision of the solution that answered.
        scene_revision: u64,
        /// Illuminance, lux (the Rec. 709 luminance of `rgb`).
        lux: f32,
        /// Illuminance per channel, lm/m².
        rgb: [f32; 3],
        /// Luminance of the surface at the point, cd/m² (`(ρ E + M) / π`); `null` when the
        /// point is on no surface facing the normal.
        luminance: Option<f32>,
        /// The Rec. 709 luminance of that surface's reflectance ρ; `null` likewise.
        reflectance: Option<f32>,
    },
    /// The answer to `surfaces`: the calculation surfaces of the project's rules measured
    /// on the lighting entity's solution of `scene_revision` ([`crate::lighting::grids`]);
    /// empty when the rules name no task area.
    Surfaces {
        /// The query's correlation number.
        id: u64,
        /// The scene revision of the solution measured.
        scene_revision: u64,
        /// The surfaces, in the rules' order.
        surfaces: Vec<crate::lighting::GridSurface>,
    },
    /// The answer to `ping`.
    Pong {
        /// Echoed.
        id: u64,
    },
    /// The lighting entity's status: after every solution it publishes, when a solve
    /// starts, and right after `welcome`. Not an event: it has no session revision.
    Lighting {
        /// The status.
        status: LightingStatus,
    },
    /// The Expert's report on a scene revision (the JSON of `provis check --json`), as
    /// this client may see it: after every check, and right after `welcome`. Not an event.
    Expert {
        /// The scene revision it was computed for.
        scene_revision: u64,
        /// Findings, passed rules, skipped rules.
        report: expert::Report,
    },
}

/// A client message that could not be decoded, as the `error` reply to send.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{reason}")]
pub struct DecodeError {
    /// [`ErrorCode::Malformed`], [`ErrorCode::TooLarge`] or
    /// [`ErrorCode::UnsupportedVersion`].
    pub code: ErrorCode,
    /// One sentence (serde's message, with line and column, for malformed JSON).
    pub reason: String,
}

impl ServerMessage {
    /// The `illuminance` answer of query `id` ([`crate::lighting::PointLighting`]).
    pub fn illuminance(id: u64, lit: &crate::lighting::PointLighting) -> ServerMessage {
        ServerMessage::Illuminance {
            id,
            scene_revision: lit.scene_revision,
            lux: lit.lux,
            rgb: lit.rgb,
            luminance: lit.luminance,
            reflectance: lit.reflectance,
        }
    }
}

impl DecodeError {
    /// The `error` message answering it.
    pub fn reply(&self) -> ServerMessage {
        ServerMessage::Error {
            id: None,
            code: self.code,
            reason: self.reason.clone(),
        }
    }
}

/// Decodes one client message: size first, then JSON, then the version of a `hello`.
pub fn decode_client(text: &str) -> Result<ClientMessage, DecodeError> {
    if text.len() > MAX_MESSAGE_BYTES {
        return Err(DecodeError {
            code: ErrorCode::TooLarge,
            reason: format!(
                "a message has at most {MAX_MESSAGE_BYTES} bytes; this one has {}",
                text.len()
            ),
        });
    }
    let message: ClientMessage = serde_json::from_str(text).map_err(|e| DecodeError {
        code: ErrorCode::Malformed,
        reason: format!("not a message of the Provis protocol: {e}"),
    })?;
    if let ClientMessage::Hello { v, .. } = &message {
        if *v != VERSION {
            return Err(DecodeError {
                code: ErrorCode::UnsupportedVersion,
                reason: format!("this server speaks protocol version {VERSION}, not {v}"),
            });
        }
    }
    Ok(message)
}

/// Encodes one server message.
pub fn encode_server(message: &ServerMessage) -> String {
    // Serialising these types cannot fail (every map key is a string); should it ever,
    // the client gets an error message rather than the server a panic.
    serde_json::to_string(message).unwrap_or_else(|e| {
        format!(r#"{{"type":"error","id":null,"code":"invalid","reason":"cannot encode: {e}"}}"#)
    })
}

#[cfg(test)]
mod tests;
