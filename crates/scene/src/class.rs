//! What kind of object something is: structure, furniture, luminaire. The session's access
//! rights decide who may move an object by its class; the Expert checks furniture and
//! luminaires against the structure (collision, support, floor load).

use std::collections::{BTreeMap, HashMap};

use crate::model::{ObjectId, ObjectKind, Scene};
use serde::{Deserialize, Serialize};

/// The class of an object, which decides who may move it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ObjectClass {
    /// Part of the building: walls, floors, ceilings, roofs, slabs, columns, beams, stairs,
    /// doors, windows. Designers move it.
    Structure,
    /// Movable contents. Participants move it.
    Furniture,
    /// Furniture that emits light (it holds a light or an emissive surface). Participants
    /// move it and switch it.
    Luminaire,
}

/// Name words (English and French) that mark an object, and everything under it, as
/// structure.
const STRUCTURE_WORDS: &[&str] = &[
    "wall",
    "walls",
    "floor",
    "floors",
    "ceiling",
    "ceilings",
    "roof",
    "slab",
    "column",
    "pillar",
    "beam",
    "stair",
    "stairs",
    "door",
    "doors",
    "window",
    "windows",
    "structure",
    "building",
    "mur",
    "murs",
    "sol",
    "plafond",
    "toit",
    "dalle",
    "poteau",
    "poutre",
    "escalier",
    "porte",
    "fenetre",
    "batiment",
];

/// The words of a name: split at non-alphanumerics and lower→upper case changes, lower
/// case, trailing digits dropped (`NorthWall_2` → `north`, `wall`).
fn words(name: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut prev_lower = false;
    for c in name.chars() {
        if (!c.is_alphanumeric() || (c.is_uppercase() && prev_lower)) && !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
        if c.is_alphanumeric() {
            cur.extend(c.to_lowercase());
        }
        prev_lower = c.is_lowercase() || c.is_ascii_digit();
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    for w in &mut out {
        let trimmed = w.trim_end_matches(|c: char| c.is_ascii_digit()).len();
        w.truncate(trimmed);
    }
    out.retain(|w| !w.is_empty());
    out
}

/// True when one of the words of `name` names structure (`NorthWall`, `mur_est`, `Floor`).
pub fn names_structure(name: &str) -> bool {
    words(name)
        .iter()
        .any(|w| STRUCTURE_WORDS.contains(&w.as_str()))
}

/// True when object `id` is [`ObjectClass::Structure`] (the part of [`classify`] that
/// rights need; it never walks the subtree, so it costs the object's depth).
pub fn is_structure(
    scene: &Scene,
    overrides: &BTreeMap<String, ObjectClass>,
    id: ObjectId,
) -> bool {
    let mut at = Some(id);
    while let Some(cur) = at {
        let Some(o) = scene.get(cur) else { break };
        if let Some(&c) = overrides.get(&o.name) {
            return c == ObjectClass::Structure;
        }
        if cur != scene.root && names_structure(&o.name) {
            return true;
        }
        at = o.parent;
    }
    contains_structure(scene, overrides, id)
}

/// The class a node gets from itself alone: its override, else structure if its name
/// names structure (the root excepted), else what it inherits.
fn decided_here(
    scene: &Scene,
    overrides: &BTreeMap<String, ObjectClass>,
    id: ObjectId,
    inherited: Option<ObjectClass>,
) -> Option<ObjectClass> {
    let o = scene.get(id)?;
    match overrides.get(&o.name) {
        Some(&c) => Some(c),
        None if id != scene.root && names_structure(&o.name) => Some(ObjectClass::Structure),
        None => inherited,
    }
}

/// Does the subtree below `id` (which decides no class itself) hold structure? Then `id`
/// is structure too: moving a room moves its walls (a class follows what an object
/// contains, not only its name).
fn contains_structure(
    scene: &Scene,
    overrides: &BTreeMap<String, ObjectClass>,
    id: ObjectId,
) -> bool {
    if id == scene.root {
        return false;
    }
    let mut stack: Vec<(ObjectId, Option<ObjectClass>)> = scene
        .get(id)
        .map(|o| o.children.iter().map(|&c| (c, None)).collect())
        .unwrap_or_default();
    while let Some((k, inherited)) = stack.pop() {
        let decided = decided_here(scene, overrides, k, inherited);
        if decided == Some(ObjectClass::Structure) {
            return true;
        }
        if let Some(o) = scene.get(k) {
            stack.extend(o.children.iter().map(|&c| (c, decided)));
        }
    }
    false
}

/// The class of object `id`: an explicit class set on it or its nearest ancestor wins;
/// else structure if its name or an ancestor's (the root excepted) names structure, or if
/// it holds structure (a room of walls and floors); else luminaire if its subtree holds a
/// light or an emissive shape; else furniture.
pub fn classify(
    scene: &Scene,
    overrides: &BTreeMap<String, ObjectClass>,
    id: ObjectId,
) -> ObjectClass {
    let mut at = Some(id);
    while let Some(cur) = at {
        let Some(o) = scene.get(cur) else { break };
        if let Some(&c) = overrides.get(&o.name) {
            return c;
        }
        if cur != scene.root && names_structure(&o.name) {
            return ObjectClass::Structure;
        }
        at = o.parent;
    }
    if contains_structure(scene, overrides, id) {
        return ObjectClass::Structure;
    }
    debug_assert!(!is_structure(scene, overrides, id));
    let emits = scene
        .subtree(id)
        .into_iter()
        .any(|k| scene.get(k).is_some_and(|o| emits_itself(scene, &o.kind)));
    if emits {
        ObjectClass::Luminaire
    } else {
        ObjectClass::Furniture
    }
}

fn emits_itself(scene: &Scene, kind: &ObjectKind) -> bool {
    match kind {
        ObjectKind::Light(_) => true,
        ObjectKind::Shape(s) => scene
            .materials
            .get(s.material.0 as usize)
            .is_some_and(|m| m.is_emitter()),
        _ => false,
    }
}

/// [`classify`] for every live object reachable from the root, in time linear in the
/// scene's size (for snapshots of large scenes).
pub fn classify_all(
    scene: &Scene,
    overrides: &BTreeMap<String, ObjectClass>,
) -> HashMap<ObjectId, ObjectClass> {
    // Pre-order from the root, carrying the class decided by the nearest ancestor (an
    // override, or a structural name), if any.
    let mut order: Vec<(ObjectId, Option<ObjectClass>)> = Vec::new();
    let mut stack = vec![(scene.root, None)];
    while let Some((id, inherited)) = stack.pop() {
        let Some(o) = scene.get(id) else { continue };
        // The nearest level with an override or a structural name decides, as in
        // `classify`.
        let decided = decided_here(scene, overrides, id, inherited);
        order.push((id, decided));
        for &c in o.children.iter().rev() {
            stack.push((c, decided));
        }
    }
    // Post-order (reverse pre-order): does the subtree emit, does it hold structure?
    let decided: HashMap<ObjectId, Option<ObjectClass>> = order.iter().copied().collect();
    let mut emits: HashMap<ObjectId, bool> = HashMap::with_capacity(order.len());
    let mut holds: HashMap<ObjectId, bool> = HashMap::with_capacity(order.len());
    for &(id, _) in order.iter().rev() {
        let Some(o) = scene.get(id) else { continue };
        let e = emits_itself(scene, &o.kind)
            || o.children
                .iter()
                .any(|c| emits.get(c).copied().unwrap_or(false));
        emits.insert(id, e);
        let h = o.children.iter().any(|c| {
            decided.get(c).copied().flatten() == Some(ObjectClass::Structure)
                || holds.get(c).copied().unwrap_or(false)
        });
        holds.insert(id, h);
    }
    order
        .into_iter()
        .map(|(id, decided)| {
            let class = decided.unwrap_or(if id != scene.root && holds[&id] {
                ObjectClass::Structure
            } else if emits[&id] {
                ObjectClass::Luminaire
            } else {
                ObjectClass::Furniture
            });
            (id, class)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_split_names() {
        assert_eq!(words("NorthWall_2"), ["north", "wall"]);
        assert_eq!(words("desk-lamp3"), ["desk", "lamp"]);
        assert_eq!(words("console"), ["console"]);
        assert!(names_structure("mur_est"));
        assert!(names_structure("Floor"));
        assert!(
            !names_structure("console"),
            "'sol' inside a word is not a floor"
        );
        assert!(!names_structure("Chair"));
    }
}
