//! The Expert as an entity of the session (the paper's §2.3, DESIGN R11): an invisible
//! service on the viper bus that checks every new scene revision against the project's
//! rules and publishes its [`ExpertReport`] as a report
//! stimulus, which the server sends to every user as the `expert` message
//! (docs/protocol.md) — filtered by what each may see ([`for_viewer`]) — and keeps in the
//! store with the revision it was computed for.
//!
//! ```text
//!  Hub ──shape stimuli (the lighting's)──▶ ExpertEntity (own thread: scene copy, rules)
//!   ▲                                            │ Report::Expert { scene_revision, report }
//!   └──────────── session sensor ◀───────────────┘
//! ```
//!
//! Like the lighting entity, it perceives the whole tree once and then the modification
//! batches the session accepted, applied to its own copy of the scene: the server knows
//! no rules, the Expert no sockets. Bursts are coalesced: every pending stimulus is taken
//! before the next check (the bus drains the mailbox before an idle slice), and two checks
//! are at least [`ExpertConfig::interval`] apart, so a drag (≈30 moves/s) is checked a few
//! times a second, always on the latest revision, and its last revision is always checked.
//! A revision that only moved objects is checked by an [`expert::Checker`], which keeps
//! the geometry of the last check and recomputes only the contacts of the items that moved
//! (the report of [`expert::check_with_classes`], at a fraction of its cost).

mod filter;

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use scene::class::ObjectClass;
use scene::Scene;
use serde::{Deserialize, Serialize};
use viper::{Activity, Entity, EntityKind, Sensors, StimulusKind};

use crate::lighting::{BusOrder, Effector, Envelope, Payloads, Report, Stimulus};

pub use filter::for_viewer;

/// How the Expert entity checks.
#[derive(Clone, Debug, PartialEq)]
pub struct ExpertConfig {
    /// The rules (`provis serve --rules FILE`, or the project's own; default: every
    /// rule's defaults).
    pub rules: expert::Rules,
    /// The rules' TOML text, as `GET /api/rules` shows it (empty: the defaults).
    pub text: String,
    /// Least time between the starts of two checks (200 ms): changes arriving meanwhile
    /// are checked together, on their latest revision.
    pub interval: Duration,
}

impl Default for ExpertConfig {
    fn default() -> Self {
        ExpertConfig {
            rules: expert::Rules::default(),
            text: String::new(),
            interval: Duration::from_millis(200),
        }
    }
}

/// The Expert's answer for one scene revision: the bus's report stimulus, the body of the
/// `expert` message and of `GET /api/expert`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExpertReport {
    /// The scene revision the report was computed for.
    pub scene_revision: u64,
    /// Findings, passed rules and skipped rules (the JSON of `provis check --json`).
    pub report: expert::Report,
}

/// The Expert entity ([`crate::expert_entity`]).
pub struct ExpertEntity {
    scene: Scene,
    config: ExpertConfig,
    /// The session's class overrides (object name → class).
    classes: BTreeMap<String, ObjectClass>,
    /// A revision not checked yet.
    dirty: bool,
    /// When the last check started.
    last: Option<Instant>,
    /// The geometry of the last check.
    checker: expert::Checker,
}

impl ExpertEntity {
    /// The entity, starting from `scene` (checked at once).
    pub fn new(scene: Scene, config: ExpertConfig) -> ExpertEntity {
        ExpertEntity {
            scene,
            config,
            classes: BTreeMap::new(),
            dirty: true,
            last: None,
            checker: expert::Checker::new(),
        }
    }

    /// The entity classing objects with the session's overrides
    /// ([`crate::session::Session::set_class`]).
    pub fn with_classes(mut self, classes: BTreeMap<String, ObjectClass>) -> ExpertEntity {
        self.classes = classes;
        self
    }

    /// Checks the current scene; a panic in a rule (a bug) becomes a report whose every
    /// rule is skipped with the reason, the kept geometry is dropped, and the entity goes
    /// on.
    fn check(&mut self) -> ExpertReport {
        let (scene, classes, rules) = (&self.scene, &self.classes, &self.config.rules);
        let checker = &mut self.checker;
        let run = || checker.check(scene, classes, rules);
        let report = match std::panic::catch_unwind(std::panic::AssertUnwindSafe(run)) {
            Ok(report) => report,
            Err(_) => {
                self.checker.forget();
                expert::Report {
                    skipped: expert::RULE_IDS
                        .iter()
                        .map(|id| expert::Skipped {
                            rule: id.to_string(),
                            reason: "the check failed on this revision (a fault of the Expert)"
                                .into(),
                        })
                        .collect(),
                    ..Default::default()
                }
            }
        };
        ExpertReport {
            scene_revision: self.scene.revision,
            report,
        }
    }
}

impl Entity<Payloads> for ExpertEntity {
    fn name(&self) -> &str {
        "expert"
    }

    fn kind(&self) -> EntityKind {
        EntityKind::InvisibleService
    }

    fn sensors(&self) -> Sensors {
        Sensors::of(&[StimulusKind::Shape, StimulusKind::Order])
    }

    fn on_stimulus(&mut self, envelope: &Envelope, _effector: &mut Effector) {
        match &envelope.stimulus {
            Stimulus::Shape(shape) => match shape.apply_to(&mut self.scene) {
                Ok(changed) => self.dirty |= changed,
                // The copy stays as it was; the next whole tree brings it back in step.
                Err(e) => eprintln!("provis: the Expert {e}"),
            },
            Stimulus::Order(BusOrder::ExpertRules { rules }) => {
                self.config.rules = (**rules).clone();
                // The contact tolerance may have changed: the geometry is made anew, and
                // the revision is checked at once.
                self.checker.forget();
                self.dirty = true;
                self.last = None;
            }
            _ => {}
        }
    }

    fn on_idle(&mut self, effector: &mut Effector) -> Activity {
        if !self.dirty {
            return Activity::Wait;
        }
        if let Some(last) = self.last {
            let since = last.elapsed();
            if since < self.config.interval {
                // Let the burst go on arriving; stimuli are taken before the next slice.
                std::thread::sleep((self.config.interval - since).min(Duration::from_millis(20)));
                return Activity::Busy;
            }
        }
        self.last = Some(Instant::now());
        self.dirty = false;
        let report = self.check();
        effector.emit(Stimulus::Report(Report::Expert(report)));
        Activity::Wait
    }
}

#[cfg(test)]
mod tests;
