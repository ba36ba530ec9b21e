//! The session on the entity/stimulus bus: what it sends the lighting entity's shape sensor
//! (§3.1.2: the whole tree once, then modification batches) and the users' presence. What
//! it takes from the lighting entity's shape effector (texture names and versions) it
//! records with [`Session::record_texture`].

use viper::Presence;

use crate::lighting::{ShapeStimulus, Stimulus};

use super::event::{Event, EventBody};
use super::Session;

impl Session {
    /// The whole scene as a shape stimulus, for a shape sensor that starts (or restarts).
    pub fn whole_tree(&self) -> Stimulus {
        Stimulus::Shape(ShapeStimulus::WholeTree {
            revision: self.scene().revision,
            vrml: scene::export::vrml::to_vrml(self.scene()),
        })
    }
}

impl Event {
    /// The shape stimulus an accepted scene change means for shape sensors: the batch and
    /// the scene revision it leads to. `None` for events that do not change the scene.
    pub fn shape_stimulus(&self) -> Option<Stimulus> {
        match &self.body {
            EventBody::Applied {
                scene_revision,
                batch,
                ..
            } => Some(Stimulus::Shape(ShapeStimulus::Modifications {
                revision: *scene_revision,
                batch: batch.clone(),
            })),
            _ => None,
        }
    }

    /// The presence stimulus a camera move or a departure means for entities that follow
    /// the users' views (the lighting entity's view importance). `None` for
    /// other events.
    pub fn presence_stimulus(&self) -> Option<Stimulus> {
        match &self.body {
            EventBody::Camera { user, pose } => Some(Stimulus::Presence(Presence {
                user: user.to_string(),
                pose: *pose,
                present: true,
            })),
            EventBody::Left { user, .. } => Some(Stimulus::Presence(Presence {
                user: user.to_string(),
                pose: viper::Pose::default(),
                present: false,
            })),
            _ => None,
        }
    }
}
