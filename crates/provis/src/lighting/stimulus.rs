//! The stimuli on Provis's bus: viper's kinds with Provis's bodies — the scene as
//! [`ShapeStimulus`] (the lighting entity's shape sensor, §3.1.2) and the lighting entity's
//! [`LightingStatus`] as its report.

use serde::{Deserialize, Serialize};
use viper::Payload;

use super::status::LightingStatus;

/// The bodies of the stimuli on Provis's bus: the scene as [`ShapeStimulus`], the lighting
/// entity's [`LightingStatus`] as its report. Nothing sends orders on the bus (users' orders
/// reach the session over the WebSocket): [`NoOrder`].
#[derive(Clone, Debug, PartialEq)]
pub enum Payloads {}

impl Payload for Payloads {
    type Shape = ShapeStimulus;
    type Order = NoOrder;
    type Report = LightingStatus;
}

/// A stimulus on Provis's bus.
pub type Stimulus = viper::Stimulus<Payloads>;
/// An envelope on Provis's bus.
pub type Envelope = viper::Envelope<Payloads>;
/// An effector on Provis's bus.
pub type Effector = viper::Effector<Payloads>;
/// Provis's bus.
pub type Bus = viper::Bus<Payloads>;
/// A port onto Provis's bus.
pub type Port = viper::Port<Payloads>;

/// No order travels on Provis's bus (an empty type: no value exists).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum NoOrder {}

/// A shape stimulus (§3.1.2): the whole VRML97 tree once, then reduced modification trees.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "form", rename_all = "kebab-case")]
pub enum ShapeStimulus {
    /// The whole scene, as VRML97 text in which every object is uniquely named.
    WholeTree {
        /// Scene revision this tree describes.
        revision: u64,
        /// The VRML97 text.
        vrml: String,
    },
    /// A modification tree, as the batch it describes (already validated and applied by
    /// the session: receivers apply it to their copy and reach `revision`).
    Modifications {
        /// Scene revision after the batch.
        revision: u64,
        /// The modifications, in order.
        batch: Vec<scene::Modification>,
    },
}
