//! `[[assembly]]`: parts that make one object although the scene file does not group them.
//!
//! A file from elsewhere may model a workstation as thirty sibling objects (`desktop_left`,
//! `deskedge_leftrear`, `panelin_midrear`, …: RenderPark's office3) or name a chair's parts
//! `chair1.seat`, `chair1.leg.45` side by side. Their parts overlap where they are joined,
//! as any built object's do, and without a grouping each overlap would be a collision.
//! An assembly names such parts by patterns; two items of one assembly are never a
//! collision (they still touch, so they still support each other).
//!
//! Patterns match an item's name whole: `*` stands for any run of characters (none
//! included), `?` for one character, anything else for itself.

use serde::{Deserialize, Serialize};

use crate::model::Model;
use crate::rules::RulesError;
use scene::Scene;

/// `[[assembly]]`: the items whose names match `objects` are parts of one object.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Assembly {
    /// What the parts make, for the reader (`"workstation"`).
    pub name: String,
    /// Patterns of the parts' names (`"desk*"`, `"chair1.*"`); each must match at least
    /// one object of the scene.
    pub objects: Vec<String>,
}

impl Assembly {
    /// Whether item name `name` is a part of this assembly.
    pub fn contains(&self, name: &str) -> bool {
        self.objects.iter().any(|p| matches(p, name))
    }
}

/// Whether `name` matches `pattern` whole (`*`: any run, `?`: one character).
pub fn matches(pattern: &str, name: &str) -> bool {
    let p: Vec<char> = pattern.chars().collect();
    let n: Vec<char> = name.chars().collect();
    // The classic greedy match with one backtrack point (the last `*` seen): linear in
    // practice, O(|p|·|n|) at worst.
    let (mut i, mut j) = (0, 0);
    let mut star: Option<(usize, usize)> = None;
    while j < n.len() {
        if i < p.len() && (p[i] == '?' || (p[i] != '*' && p[i] == n[j])) {
            i += 1;
            j += 1;
        } else if i < p.len() && p[i] == '*' {
            star = Some((i, j));
            i += 1;
        } else if let Some((si, sj)) = star {
            i = si + 1;
            j = sj + 1;
            star = Some((si, sj + 1));
        } else {
            return false;
        }
    }
    p[i..].iter().all(|&c| c == '*')
}

/// The index of the first assembly of `assemblies` that `name` is a part of.
fn of(assemblies: &[Assembly], name: &str) -> Option<usize> {
    assemblies.iter().position(|a| a.contains(name))
}

/// The assembly each item of `model` is a part of, by item index.
pub(crate) fn parts(model: &Model, assemblies: &[Assembly]) -> Vec<Option<usize>> {
    (0..model.items.len())
        .map(|k| of(assemblies, model.name(k)))
        .collect()
}

/// Checks the assemblies' own shape: a name, at least one non-empty pattern.
pub(crate) fn validate(assemblies: &[Assembly]) -> Result<(), RulesError> {
    for a in assemblies {
        if a.objects.is_empty() || a.objects.iter().any(|p| p.is_empty()) {
            return Err(RulesError {
                location: None,
                message: format!(
                    "[[assembly]] name = \"{}\": objects must list at least one non-empty pattern",
                    a.name
                ),
            });
        }
    }
    Ok(())
}

/// Refuses a pattern that names no object of `scene` (a misspelt one would silently let
/// every collision of the parts through).
pub(crate) fn validate_against(assemblies: &[Assembly], scene: &Scene) -> Result<(), RulesError> {
    for a in assemblies {
        for p in &a.objects {
            if !scene.objects().any(|(_, o)| matches(p, &o.name)) {
                return Err(RulesError {
                    location: None,
                    message: format!(
                        "[[assembly]] name = \"{}\": \"{p}\" matches no object of the scene",
                        a.name
                    ),
                });
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::matches;

    #[test]
    fn patterns_match_whole_names() {
        assert!(matches("desk*", "deskedge_leftrear"));
        assert!(matches("desk*", "desk"));
        assert!(!matches("desk*", "mydesk"));
        assert!(matches("*_drawer", "top_drawer"));
        assert!(!matches("*_drawer", "top_drawer2"));
        assert!(matches("chair1.*", "chair1.leg.45"));
        assert!(!matches("chair1.*", "chair1"));
        assert!(!matches("chair1.*", "chair10.seat"));
        assert!(matches("chair?", "chair2"));
        assert!(!matches("chair?", "chair"));
        assert!(matches("*a*b*", "xxaxxbxx"));
        assert!(!matches("*a*b", "xxaxxbxx"));
        assert!(matches("*", ""));
        assert!(!matches("", "x"));
        assert!(matches("panel*edge*", "panelin_edge_mid"));
    }
}
