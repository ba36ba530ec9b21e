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

/// The class a library component instance (an object with `provis:component=ID`) gives
/// itself and its parts: structure when its id names structure (`door-900`,
/// `window-1200`), else undecided (luminaire if it emits, else furniture). The names of
/// its parts do not count — a cabinet's `CabinetDoorLeft` is the cabinet's, not the
/// building's — but an override on a part, or an instance nested in it, decides there.
fn instance_class(o: &crate::model::Object) -> Option<Option<ObjectClass>> {
    let id = o.component.as_ref()?.id.as_deref()?;
    Some(names_structure(id).then_some(ObjectClass::Structure))
}

/// Walking up from `id`: the class the nearest deciding level gives — an override, a
/// component instance, or a structural name (the root excepted) that no instance above
/// overrules; `None` when none decides. Costs the object's depth.
fn decided_above(
    scene: &Scene,
    overrides: &BTreeMap<String, ObjectClass>,
    id: ObjectId,
) -> Option<ObjectClass> {
    let mut named = false;
    let mut at = Some(id);
    while let Some(cur) = at {
        let Some(o) = scene.get(cur) else { break };
        if let Some(&c) = overrides.get(&o.name) {
            return Some(if named { ObjectClass::Structure } else { c });
        }
        if let Some(c) = instance_class(o) {
            return c;
        }
        if cur != scene.root && names_structure(&o.name) {
            named = true;
        }
        at = o.parent;
    }
    named.then_some(ObjectClass::Structure)
}

/// Whether `id` is, or is inside, a component instance (then names below it do not
/// decide).
fn sealed_at(scene: &Scene, id: ObjectId) -> bool {
    let mut at = Some(id);
    while let Some(cur) = at {
        let Some(o) = scene.get(cur) else { break };
        if instance_class(o).is_some() {
            return true;
        }
        at = o.parent;
    }
    false
}

/// True when object `id` is [`ObjectClass::Structure`] (the part of [`classify`] that
/// rights need; it walks the subtree only when nothing above decides).
pub fn is_structure(
    scene: &Scene,
    overrides: &BTreeMap<String, ObjectClass>,
    id: ObjectId,
) -> bool {
    match decided_above(scene, overrides, id) {
        Some(c) => c == ObjectClass::Structure,
        None => contains_structure(scene, overrides, id),
    }
}

/// What a level below decides, given what it inherits: its override; else, for a
/// component instance, the instance's class (and its parts are sealed); else, unless
/// sealed, structure if its name names structure (the root excepted); else what it
/// inherits.
fn decided_here(
    scene: &Scene,
    overrides: &BTreeMap<String, ObjectClass>,
    id: ObjectId,
    inherited: Inherited,
) -> Inherited {
    let Some(o) = scene.get(id) else {
        return inherited;
    };
    if let Some(&c) = overrides.get(&o.name) {
        return Inherited {
            class: Some(c),
            ..inherited
        };
    }
    if let Some(c) = instance_class(o) {
        return Inherited {
            class: c,
            sealed: true,
        };
    }
    if !inherited.sealed && id != scene.root && names_structure(&o.name) {
        return Inherited {
            class: Some(ObjectClass::Structure),
            ..inherited
        };
    }
    inherited
}

/// What a level passes down: the class decided above (if any), and whether it is inside a
/// component instance.
#[derive(Clone, Copy, Debug, Default)]
struct Inherited {
    class: Option<ObjectClass>,
    sealed: bool,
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
    let start = Inherited {
        class: None,
        sealed: sealed_at(scene, id),
    };
    let mut stack: Vec<(ObjectId, Inherited)> = scene
        .get(id)
        .map(|o| o.children.iter().map(|&c| (c, start)).collect())
        .unwrap_or_default();
    while let Some((k, inherited)) = stack.pop() {
        let decided = decided_here(scene, overrides, k, inherited);
        if decided.class == Some(ObjectClass::Structure) {
            return true;
        }
        if let Some(o) = scene.get(k) {
            stack.extend(o.children.iter().map(|&c| (c, decided)));
        }
    }
    false
}

/// The class of object `id`: an explicit class set on it or its nearest ancestor wins;
/// else a component instance on the way decides for its parts (structure when its id
/// names structure); else structure if its name or an ancestor's (the root excepted)
/// names structure, or if it holds structure (a room of walls and floors); else luminaire
/// if its subtree holds a light or an emissive shape; else furniture.
pub fn classify(
    scene: &Scene,
    overrides: &BTreeMap<String, ObjectClass>,
    id: ObjectId,
) -> ObjectClass {
    if let Some(c) = decided_above(scene, overrides, id) {
        return c;
    }
    if contains_structure(scene, overrides, id) {
        return ObjectClass::Structure;
    }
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
    let mut stack = vec![(scene.root, Inherited::default())];
    while let Some((id, inherited)) = stack.pop() {
        let Some(o) = scene.get(id) else { continue };
        // The nearest level with an override, a component instance or a structural name
        // decides, as in `classify`.
        let decided = decided_here(scene, overrides, id, inherited);
        order.push((id, decided.class));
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

    #[test]
    fn a_component_instance_decides_for_its_parts() {
        let text = "#VRML V2.0 utf8\n\
            DEF Cabinet1 Transform { children [\n\
              WorldInfo { info [ \"provis:component=cabinet-1000\" ] }\n\
              DEF CabinetDoorLeft Transform { children Shape { geometry Box { } } } ] }\n\
            DEF Door1 Transform { children [\n\
              WorldInfo { info [ \"provis:component=door-900\" ] }\n\
              DEF Leaf Transform { children Shape { geometry Box { } } } ] }\n\
            DEF Lamp1 Transform { children [\n\
              WorldInfo { info [ \"provis:component=desk-lamp\" ] }\n\
              DEF LampWallPlate Transform { children [ PointLight { } ] } ] }\n\
            DEF NorthWall Transform { children [ DEF Shelf1 Transform { children [\n\
              WorldInfo { info [ \"provis:component=shelf-800\" ] } ] } ] }\n\
            DEF Room Group { children [ DEF RoomDoorFrame Shape { geometry Box { } } ] }\n";
        let world = vrml97::load_str("c.wrl", text, &Default::default()).unwrap();
        let scene = crate::vrml::from_world(&world, None, &Default::default()).unwrap();
        let none = BTreeMap::new();
        let all = classify_all(&scene, &none);
        let class = |name: &str| {
            let id = scene.find(name).unwrap();
            let one = classify(&scene, &none, id);
            assert_eq!(all[&id], one, "{name}: classify_all and classify agree");
            assert_eq!(
                is_structure(&scene, &none, id),
                one == ObjectClass::Structure,
                "{name}"
            );
            one
        };
        // A cabinet's door is the cabinet's; the cabinet is furniture, not structure
        // for holding a "door".
        assert_eq!(class("CabinetDoorLeft"), ObjectClass::Furniture);
        assert_eq!(class("Cabinet1"), ObjectClass::Furniture);
        // A door set is structure by its component, its leaf too whatever its name.
        assert_eq!(class("Door1"), ObjectClass::Structure);
        assert_eq!(class("Leaf"), ObjectClass::Structure);
        // A lamp's "wall" plate is the lamp's.
        assert_eq!(class("LampWallPlate"), ObjectClass::Luminaire);
        assert_eq!(class("Lamp1"), ObjectClass::Luminaire);
        // An instance inside a wall decides for itself; names elsewhere still count.
        assert_eq!(class("Shelf1"), ObjectClass::Furniture);
        assert_eq!(class("NorthWall"), ObjectClass::Structure);
        assert_eq!(class("RoomDoorFrame"), ObjectClass::Structure);
        assert_eq!(class("Room"), ObjectClass::Structure, "it holds structure");
        // An override on a part still decides there.
        let mut o = BTreeMap::new();
        o.insert("CabinetDoorLeft".to_string(), ObjectClass::Structure);
        let id = scene.find("CabinetDoorLeft").unwrap();
        assert_eq!(classify(&scene, &o, id), ObjectClass::Structure);
        assert_eq!(classify_all(&scene, &o)[&id], ObjectClass::Structure);
    }
}
