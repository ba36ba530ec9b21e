//! The tests' own payloads, and small entities shared by the tests.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use serde::{Deserialize, Serialize};
use viper::{Entity, EntityKind, Payload, Sensors};

/// The tests' payloads: a toy scene, orders with JSON arguments, reports as sentences.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Test {}

impl Payload for Test {
    type Shape = Shape;
    type Order = Order;
    type Report = Report;
}

pub(crate) type Stimulus = viper::Stimulus<Test>;
pub(crate) type Envelope = viper::Envelope<Test>;
pub(crate) type Effector = viper::Effector<Test>;
pub(crate) type Bus = viper::Bus<Test>;

/// A toy shape stimulus: a whole scene as text, then the names of moved objects.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "form", rename_all = "kebab-case")]
pub(crate) enum Shape {
    WholeTree { revision: u64, vrml: String },
    Moved { revision: u64, objects: Vec<String> },
}

impl Shape {
    pub(crate) fn revision(&self) -> u64 {
        match self {
            Shape::WholeTree { revision, .. } | Shape::Moved { revision, .. } => *revision,
        }
    }
}

/// An order: a verb, a target and arguments.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct Order {
    pub(crate) verb: String,
    pub(crate) target: Option<String>,
    pub(crate) args: serde_json::Value,
}

/// How serious a report is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(crate) enum Severity {
    Info,
    Warning,
}

/// A report: a severity and one sentence.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct Report {
    pub(crate) severity: Severity,
    pub(crate) message: String,
}

/// An informational report.
pub(crate) fn info(message: impl Into<String>) -> Stimulus {
    Stimulus::Report(Report {
        severity: Severity::Info,
        message: message.into(),
    })
}

/// Records what it perceives.
pub(crate) struct Recorder {
    pub(crate) name: String,
    pub(crate) sensors: Sensors,
    pub(crate) seen: Arc<Mutex<Vec<Envelope>>>,
}

impl Recorder {
    pub(crate) fn new(name: &str, sensors: Sensors) -> Recorder {
        Recorder {
            name: name.into(),
            sensors,
            seen: Arc::default(),
        }
    }
}

impl Entity<Test> for Recorder {
    fn name(&self) -> &str {
        &self.name
    }
    fn kind(&self) -> EntityKind {
        EntityKind::InvisibleService
    }
    fn sensors(&self) -> Sensors {
        self.sensors
    }
    fn on_stimulus(&mut self, envelope: &Envelope, _: &mut Effector) {
        self.seen.lock().unwrap().push(envelope.clone());
    }
}

/// Sends every stimulus it perceives back to its sender; sets a flag when dropped.
pub(crate) struct Echo {
    pub(crate) sensors: Sensors,
    pub(crate) dropped: Arc<AtomicBool>,
}

impl Entity<Test> for Echo {
    fn name(&self) -> &str {
        "echo"
    }
    fn kind(&self) -> EntityKind {
        EntityKind::InvisibleService
    }
    fn sensors(&self) -> Sensors {
        self.sensors
    }
    fn on_stimulus(&mut self, envelope: &Envelope, effector: &mut Effector) {
        effector.send(envelope.from, envelope.stimulus.clone());
    }
}

impl Drop for Echo {
    fn drop(&mut self) {
        self.dropped.store(true, Ordering::SeqCst);
    }
}

pub(crate) fn text(body: &str) -> Stimulus {
    Stimulus::Text {
        from: "test".into(),
        body: body.into(),
    }
}
