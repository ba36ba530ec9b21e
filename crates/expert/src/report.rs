//! What the Expert says: [`Finding`]s, the rules that passed, and the rules that were not
//! run.

use serde::{Deserialize, Serialize};

/// How serious a finding is. `provis check` exits with a distinct status when a finding of
/// severity [`Severity::Error`] is reported.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Severity {
    /// Worth a look; the design may still be right.
    Warning,
    /// The design breaks the rule.
    Error,
}

impl Severity {
    /// `warning` or `error`.
    pub fn as_str(self) -> &'static str {
        match self {
            Severity::Warning => "warning",
            Severity::Error => "error",
        }
    }
}

/// One broken rule: which rule, how bad, which objects, the value measured against the
/// limit, in `unit`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Finding {
    /// Rule id (`power-budget`, `floor-load`, `collision`, `support`).
    pub rule: String,
    /// How serious.
    pub severity: Severity,
    /// DEF names of the objects involved (most relevant first).
    pub objects: Vec<String>,
    /// The measured value, in `unit`.
    pub value: f64,
    /// The rule's limit, in `unit`.
    pub limit: f64,
    /// `W`, `kg/m²`, `mm`.
    pub unit: String,
    /// One sentence for people.
    pub message: String,
}

/// A rule that was not run, and why (a power budget with no limit given).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Skipped {
    /// Rule id.
    pub rule: String,
    /// Why.
    pub reason: String,
}

/// The Expert's answer for one scene revision.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Broken rules, in rule order then object order.
    pub findings: Vec<Finding>,
    /// Ids of the rules run that found nothing.
    pub passed: Vec<String>,
    /// Rules not run (disabled, or not configured).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub skipped: Vec<Skipped>,
}

impl Report {
    /// True when a finding has severity [`Severity::Error`].
    pub fn has_errors(&self) -> bool {
        self.findings.iter().any(|f| f.severity == Severity::Error)
    }

    /// Records what rule `id` gave: its findings, a pass when it found nothing, or why it
    /// was not run.
    pub fn record(&mut self, id: &str, result: Result<Vec<Finding>, String>) {
        match result {
            Ok(f) if f.is_empty() => self.passed.push(id.to_string()),
            Ok(f) => self.findings.extend(f),
            Err(reason) => self.skipped.push(Skipped {
                rule: id.to_string(),
                reason,
            }),
        }
    }

    /// The findings of rule `id`.
    pub fn of_rule<'a>(&'a self, id: &'a str) -> impl Iterator<Item = &'a Finding> + 'a {
        self.findings.iter().filter(move |f| f.rule == id)
    }
}
