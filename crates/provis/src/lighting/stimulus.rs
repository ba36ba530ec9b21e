//! The stimuli on Provis's bus: viper's kinds with Provis's bodies — the scene as
//! [`ShapeStimulus`] (the shape sensors of the lighting entity and the Expert, §3.1.2) and
//! the entities' reports ([`Report`]: the lighting entity's [`LightingStatus`] and answers
//! to point queries, the Expert's [`ExpertReport`]).

use serde::{Deserialize, Serialize};
use viper::Payload;

use super::grids::{SurfacesAnswer, SurfacesQuery};
use super::query::{IlluminanceAnswer, IlluminanceQuery};
use super::status::LightingStatus;
use crate::expert_entity::ExpertReport;

/// The bodies of the stimuli on Provis's bus: the scene as [`ShapeStimulus`], the
/// session's [`BusOrder`]s to its entities, the entities' [`Report`]s. (Users' orders reach
/// the session over the WebSocket, not the bus.)
#[derive(Clone, Debug, PartialEq)]
pub enum Payloads {}

impl Payload for Payloads {
    type Shape = ShapeStimulus;
    type Order = BusOrder;
    type Report = Report;
}

/// A report stimulus on Provis's bus: which entity says what.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "from", rename_all = "kebab-case")]
pub enum Report {
    /// The lighting entity's status.
    Lighting(LightingStatus),
    /// The Expert's report on one scene revision.
    Expert(ExpertReport),
    /// The lighting entity's answer to an [`BusOrder::Illuminance`] query.
    Illuminance(IlluminanceAnswer),
    /// The lighting entity's answer to a [`BusOrder::Surfaces`] query.
    Surfaces(SurfacesAnswer),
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

/// What the session asks of its entities on the bus.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "order", rename_all = "kebab-case")]
pub enum BusOrder {
    /// The Expert checks with these rules from now on (the project's rules changed:
    /// `PUT /api/rules`), at once on the current revision.
    ExpertRules {
        /// The rules.
        rules: Box<expert::Rules>,
    },
    /// The lighting entity computes the illuminance and luminance at a point of the live
    /// solution and answers with [`Report::Illuminance`] ([`super::query`]).
    Illuminance(IlluminanceQuery),
    /// The lighting entity measures the calculation surfaces of the rules' task areas on
    /// the live solution and answers with [`Report::Surfaces`] ([`super::grids`]).
    Surfaces(SurfacesQuery),
}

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

impl ShapeStimulus {
    /// Brings an entity's copy of the scene to this stimulus: a whole tree replaces it
    /// (read sandboxed, as the session wrote it), a batch newer than the copy is applied to
    /// it. `Ok(false)`: nothing to do (a batch already seen). On an error the copy is as
    /// it was.
    pub fn apply_to(&self, scene: &mut scene::Scene) -> Result<bool, String> {
        match self {
            ShapeStimulus::WholeTree { revision, vrml } => {
                let mut options = scene::vrml::VrmlOptions::default();
                options.load.sandboxed = true;
                let world = vrml97::load_str("session.wrl", vrml, &options.load)
                    .map_err(|e| format!("cannot read the scene: {e}"))?;
                let mut loaded = scene::vrml::from_world(&world, None, &options)
                    .map_err(|e| format!("cannot read the scene: {e}"))?;
                loaded.revision = *revision;
                *scene = loaded;
                Ok(true)
            }
            ShapeStimulus::Modifications { revision, batch } => {
                if *revision <= scene.revision {
                    return Ok(false); // Already seen (a whole tree sent after it).
                }
                scene
                    .apply(batch)
                    .map_err(|e| format!("cannot apply a change: {e}"))?;
                scene.revision = *revision;
                Ok(true)
            }
        }
    }
}
