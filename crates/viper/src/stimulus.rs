//! Stimuli (the paper's §2): the typed information entities exchange. The kinds are
//! viper's; the bodies of shape, order and report stimuli are the application's
//! ([`Payload`]). Every stimulus is serde-serialisable, so a network transport carries it
//! as it is.

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// The kind of a stimulus: what sensors select on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[repr(u8)]
pub enum StimulusKind {
    /// [`Stimulus::Shape`].
    Shape,
    /// [`Stimulus::Order`].
    Order,
    /// [`Stimulus::Texture`].
    Texture,
    /// [`Stimulus::Text`].
    Text,
    /// [`Stimulus::Presence`].
    Presence,
    /// [`Stimulus::Report`].
    Report,
}

impl StimulusKind {
    /// Every kind, in declaration order.
    pub const ALL: [StimulusKind; 6] = [
        StimulusKind::Shape,
        StimulusKind::Order,
        StimulusKind::Texture,
        StimulusKind::Text,
        StimulusKind::Presence,
        StimulusKind::Report,
    ];

    /// A stable lower-case name (`shape`, `order`, …): a network transport's subject.
    pub fn as_str(self) -> &'static str {
        match self {
            StimulusKind::Shape => "shape",
            StimulusKind::Order => "order",
            StimulusKind::Texture => "texture",
            StimulusKind::Text => "text",
            StimulusKind::Presence => "presence",
            StimulusKind::Report => "report",
        }
    }

    pub(crate) fn bit(self) -> u16 {
        1 << (self as u8)
    }
}

/// A position and orientation in world space (metres; unit quaternion `[x, y, z, w]`, the
/// camera looking down its −Z as in VRML).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pose {
    /// Position.
    pub position: [f32; 3],
    /// Orientation quaternion `[x, y, z, w]`.
    pub orientation: [f32; 4],
}

impl Default for Pose {
    fn default() -> Self {
        Pose {
            position: [0.0, 1.6, 5.0],
            orientation: [0.0, 0.0, 0.0, 1.0],
        }
    }
}

impl Pose {
    /// True when every value is finite and the quaternion has (nearly) unit length.
    pub fn is_valid(&self) -> bool {
        let finite = self
            .position
            .iter()
            .chain(&self.orientation)
            .all(|x| x.is_finite());
        let norm: f32 = self.orientation.iter().map(|x| x * x).sum::<f32>().sqrt();
        finite && (norm - 1.0).abs() < 1e-3
    }
}

/// A user's presence: where their avatar is and whether they are still there.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Presence {
    /// The user's name.
    pub user: String,
    /// The avatar's (camera's) pose.
    pub pose: Pose,
    /// False once the user has left.
    pub present: bool,
}

/// What an application carries in the stimuli whose content only it understands: the
/// shape sensor's input (a scene tree, modifications), orders and reports. viper routes
/// them by kind and never looks inside. Implemented by a marker type of the application's
/// (`enum MyPayloads {}` or a unit struct).
pub trait Payload: Clone + std::fmt::Debug + PartialEq + Send + Sync + 'static {
    /// The body of a [`Stimulus::Shape`]: the scene, whole or as modifications.
    type Shape: Body;
    /// The body of a [`Stimulus::Order`]: a request from one entity to another.
    type Order: Body;
    /// The body of a [`Stimulus::Report`]: findings, progress, errors.
    type Report: Body;
}

/// What a stimulus body must be: cloneable, comparable, sendable between threads, and
/// serde-serialisable so a network transport carries it as it is.
pub trait Body:
    Clone + std::fmt::Debug + PartialEq + Send + Sync + 'static + Serialize + DeserializeOwned
{
}

impl<T> Body for T where
    T: Clone + std::fmt::Debug + PartialEq + Send + Sync + 'static + Serialize + DeserializeOwned
{
}

/// A typed stimulus; `P` gives the bodies of the application's own kinds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", content = "body", rename_all = "kebab-case", bound = "")]
pub enum Stimulus<P: Payload> {
    /// Shape: the scene tree or its modifications (the shape sensor's input, §3.1.2).
    Shape(P::Shape),
    /// An order from one entity to another (an avatar to the session, the Constructeur to
    /// a prototype).
    Order(P::Order),
    /// A radiosity texture is ready (the shape effector's output): only its logical name
    /// and version travel; viewers fetch the pixels by name and version (§3.1.2).
    Texture {
        /// Logical texture name (one per input surface).
        name: String,
        /// Version, strictly increasing per name.
        version: u64,
    },
    /// Text between users (the communication window, §2.1).
    Text {
        /// Who wrote it.
        from: String,
        /// What they wrote.
        body: String,
    },
    /// Presence and pose of an avatar.
    Presence(Presence),
    /// A report: the Expert's findings, the lighting entity's progress, errors.
    Report(P::Report),
}

impl<P: Payload> Stimulus<P> {
    /// The kind, for sensors.
    pub fn kind(&self) -> StimulusKind {
        match self {
            Stimulus::Shape(_) => StimulusKind::Shape,
            Stimulus::Order(_) => StimulusKind::Order,
            Stimulus::Texture { .. } => StimulusKind::Texture,
            Stimulus::Text { .. } => StimulusKind::Text,
            Stimulus::Presence(_) => StimulusKind::Presence,
            Stimulus::Report(_) => StimulusKind::Report,
        }
    }
}
