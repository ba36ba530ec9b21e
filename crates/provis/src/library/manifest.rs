//! The manifest of a component, `ID/component.toml` (format: `library/README.md`): its TOML
//! form as read (with spans, for file:line:column errors) and the checks on its values alone.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use toml::Spanned;

use crate::session::Protection;

/// `component.toml` as written. Unknown keys are refused (a misspelt `mass_kg` must not
/// leave the component massless).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ManifestToml {
    pub id: Spanned<String>,
    pub name: Spanned<String>,
    #[serde(default)]
    pub url: Option<Spanned<String>>,
    pub documentation: Spanned<String>,
    pub model: Spanned<String>,
    pub mass_kg: Spanned<f64>,
    #[serde(default)]
    pub power_w: Option<Spanned<f64>>,
    #[serde(default)]
    pub flux_lm: Option<Spanned<f64>>,
    #[serde(default)]
    pub photometry: Option<Spanned<String>>,
    #[serde(default)]
    pub anchors: BTreeMap<Spanned<String>, Spanned<AnchorToml>>,
    #[serde(default)]
    pub protection: Option<Protection>,
}

/// One `[anchors.NAME]` table as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct AnchorToml {
    pub position: [f64; 3],
    #[serde(default = "identity")]
    pub orientation: [f64; 4],
    pub links: Vec<Link>,
    /// The model's DEF-named Transform that moves at this anchor (a component's own
    /// mechanism: a door leaf, a drawer).
    #[serde(default)]
    pub part: Option<Spanned<String>>,
}

fn identity() -> [f64; 4] {
    [0.0, 1.0, 0.0, 0.0]
}

/// The kind of mechanical link an anchor accepts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LinkKind {
    /// Rigid: the two frames coincide.
    Fixed,
    /// A rotation about `axis` (in the anchor's frame) within `limits` (degrees).
    Hinge,
    /// A translation along `axis` (in the anchor's frame) within `limits` (metres).
    Slider,
}

/// A link an anchor accepts: `{ kind = "fixed" }`, `{ kind = "hinge", axis = [0, 1, 0],
/// limits = [0, 90] }` (degrees) or `{ kind = "slider", axis = [0, 0, 1], limits = [0, 0.45] }`
/// (metres).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Link {
    /// Fixed, hinge or slider.
    pub kind: LinkKind,
    /// The hinge's or slider's axis in the anchor's frame (a unit vector once read).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis: Option<[f64; 3]>,
    /// `[min, max]`: degrees for a hinge, metres for a slider.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limits: Option<[f64; 2]>,
}

impl Link {
    /// Checks the link's fields against its kind; normalises the axis.
    pub(super) fn validate(&mut self) -> Result<(), String> {
        let kind = match self.kind {
            LinkKind::Fixed => {
                if self.axis.is_some() || self.limits.is_some() {
                    return Err("a fixed link takes no axis or limits".into());
                }
                return Ok(());
            }
            LinkKind::Hinge => "hinge",
            LinkKind::Slider => "slider",
        };
        let Some(axis) = self.axis else {
            return Err(format!("a {kind} link needs an axis = [x, y, z]"));
        };
        let length = axis.iter().map(|a| a * a).sum::<f64>().sqrt();
        if !(length.is_finite() && length > 1e-6) {
            return Err(format!("the {kind}'s axis {axis:?} is not a direction"));
        }
        self.axis = Some(axis.map(|a| a / length));
        let Some([min, max]) = self.limits else {
            return Err(format!("a {kind} link needs limits = [min, max]"));
        };
        let bound = if self.kind == LinkKind::Hinge {
            360.0
        } else {
            10.0
        };
        if !(min.is_finite() && max.is_finite() && min <= max && min >= -bound && max <= bound) {
            let unit = if self.kind == LinkKind::Hinge {
                "degrees"
            } else {
                "metres"
            };
            return Err(format!(
                "the {kind}'s limits [{min}, {max}] must be min ≤ max within ±{bound} {unit}"
            ));
        }
        Ok(())
    }
}

/// Whether `name` is a well-formed component id or anchor name: lower-case ASCII letters,
/// digits and inner hyphens.
pub(super) fn is_slug(name: &str) -> bool {
    !name.is_empty()
        && !name.starts_with('-')
        && !name.ends_with('-')
        && name
            .bytes()
            .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-')
}

/// 1-based line and column (in characters) of byte `offset` of `text`.
pub(super) fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}
