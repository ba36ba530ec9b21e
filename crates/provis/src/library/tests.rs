//! The library reader on the bundled library and on bad manifests (issue #24).

use std::path::{Path, PathBuf};

use super::*;

fn bundled() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../library")
}

/// A scratch copy of the bundled `desk-1600` whose manifest is `manifest`.
fn desk_with(manifest: &str) -> (PathBuf, Result<Component, Error>) {
    scratch("desk-1600", manifest)
}

/// A scratch copy of the bundled component `id` (its model `ID.wrl` and page) whose
/// manifest is `manifest`: its folder and the read's result.
fn scratch(id: &str, manifest: &str) -> (PathBuf, Result<Component, Error>) {
    static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let root = std::env::temp_dir().join(format!("provis-library-{}-{k}", std::process::id()));
    let dir = root.join(id);
    std::fs::create_dir_all(&dir).unwrap();
    for f in [format!("{id}.wrl"), "README.md".to_string()] {
        std::fs::copy(bundled().join(id).join(&f), dir.join(&f)).unwrap();
    }
    std::fs::write(dir.join(MANIFEST), manifest).unwrap();
    let result = read_component(&dir);
    (dir, result)
}

const GOOD: &str = r#"id = "desk-1600"
name = "Desk"
documentation = "README.md"
model = "desk-1600.wrl"
mass_kg = 32
[anchors.base]
position = [0, 0, 0]
links = [{ kind = "fixed" }]
"#;

#[test]
fn the_bundled_library_is_valid() {
    let lib = read_dir(&bundled()).unwrap();
    assert!(lib.errors.is_empty(), "{:#?}", lib.errors);
    assert!(lib.components.len() >= 12, "{}", lib.components.len());
    for want in [
        "desk-1600",
        "office-chair",
        "shelf-800",
        "cabinet-1000",
        "partition-1600",
        "door-900",
        "window-1200",
        "drawer-unit",
        "desk-lamp",
        "ceiling-panel-600",
        "pendant-luminaire",
        "floor-lamp",
    ] {
        assert!(lib.get(want).is_some(), "{want} missing");
    }
    for c in &lib.components {
        assert!(c.lods >= 2, "{}: {} LOD levels", c.id, c.lods);
        assert!(c.mass_kg > 0.0 && c.mass_kg < 200.0, "{}", c.id);
        assert!(c.documentation.is_file() && c.model.is_file(), "{}", c.id);
        assert!(!c.anchors.is_empty(), "{}", c.id);
        for a in &c.anchors {
            assert!(!a.links.is_empty(), "{}.{}", c.id, a.name);
            for l in &a.links {
                match l.kind {
                    LinkKind::Fixed => assert!(l.axis.is_none() && l.limits.is_none()),
                    LinkKind::Hinge | LinkKind::Slider => {
                        let axis = l.axis.unwrap();
                        let n = axis.iter().map(|x| x * x).sum::<f64>().sqrt();
                        assert!((n - 1.0).abs() < 1e-9, "{}.{} axis {axis:?}", c.id, a.name);
                        let [lo, hi] = l.limits.unwrap();
                        assert!(lo <= hi, "{}.{}", c.id, a.name);
                    }
                }
            }
        }
        let doc = std::fs::read_to_string(&c.documentation).unwrap();
        assert!(doc.contains("kg"), "{}: the page gives the mass", c.id);
    }
    let luminaires = [
        "desk-lamp",
        "ceiling-panel-600",
        "pendant-luminaire",
        "floor-lamp",
    ];
    for id in luminaires {
        let c = lib.get(id).unwrap();
        assert!(c.flux_lm.unwrap() > 100.0, "{id}");
        assert!(c.power_w > 0.0, "{id}");
        // LED luminaires: 60–160 lm/W
        let efficacy = c.flux_lm.unwrap() / c.power_w;
        assert!((60.0..=160.0).contains(&efficacy), "{id}: {efficacy} lm/W");
    }
    for c in lib
        .components
        .iter()
        .filter(|c| !luminaires.contains(&c.id.as_str()))
    {
        assert!(c.flux_lm.is_none(), "{}", c.id);
    }
    // the mechanisms the issue names
    let door = lib.get("door-900").unwrap();
    let hinge = door.anchors.iter().find(|a| a.name == "hinge").unwrap();
    assert_eq!(hinge.links[0].kind, LinkKind::Hinge);
    assert_eq!(hinge.links[0].axis, Some([0.0, 1.0, 0.0]));
    let drawers = lib.get("drawer-unit").unwrap();
    assert!(
        drawers
            .anchors
            .iter()
            .filter(|a| a.links.iter().any(|l| l.kind == LinkKind::Slider))
            .count()
            >= 3
    );
    let desk = lib.get("desk-1600").unwrap();
    let top = desk.anchors.iter().find(|a| a.name == "top").unwrap();
    assert_eq!(top.position, [0.0, 0.75, 0.0]);
    assert!(desk.protection.as_ref().unwrap().remove.is_some());
}

#[test]
fn a_good_manifest_reads() {
    let (_, c) = desk_with(GOOD);
    let c = c.unwrap();
    assert_eq!(c.id, "desk-1600");
    assert_eq!(c.power_w, 0.0);
    assert_eq!(c.lods, 2);
    assert_eq!(c.anchors[0].orientation, [0.0, 1.0, 0.0, 0.0]);
}

#[test]
fn an_unknown_key_is_refused_at_its_line_and_column() {
    let (dir, e) = desk_with(&GOOD.replace("mass_kg = 32", "mass_kg = 32\nweight = 3"));
    let e = e.unwrap_err();
    assert_eq!(e.file, dir.join(MANIFEST));
    assert_eq!(e.location, Some((6, 1)), "{e}");
    assert!(e.message.contains("weight"), "{e}");
    assert!(e.to_string().contains("component.toml:6:1: "), "{e}");
    // in an anchor too
    let (_, e) = desk_with(&GOOD.replace(
        "position = [0, 0, 0]",
        "position = [0, 0, 0]\nnormal = [0, 1, 0]",
    ));
    let e = e.unwrap_err();
    assert_eq!(e.location.map(|l| l.0), Some(8), "{e}");
    assert!(e.message.contains("normal"), "{e}");
}

#[test]
fn a_missing_model_is_refused() {
    let (_, e) = desk_with(&GOOD.replace("model = \"desk-1600.wrl\"", "model = \"desk.wrl\""));
    let e = e.unwrap_err();
    assert_eq!(e.location, Some((4, 9)), "{e}");
    assert!(e.message.contains("does not exist"), "{e}");
    let (_, e) = desk_with(&GOOD.replace(
        "model = \"desk-1600.wrl\"",
        "model = \"../desk-1600/desk-1600.wrl\"",
    ));
    assert!(e
        .unwrap_err()
        .message
        .contains("inside the component's folder"));
}

#[test]
fn bad_anchors_are_refused() {
    let cases = [
        (
            "links = [{ kind = \"fixed\" }]",
            "links = []",
            "at least one link",
        ),
        (
            "links = [{ kind = \"fixed\" }]",
            "links = [{ kind = \"hinge\", limits = [0, 90] }]",
            "needs an axis",
        ),
        (
            "links = [{ kind = \"fixed\" }]",
            "links = [{ kind = \"hinge\", axis = [0, 0, 0], limits = [0, 90] }]",
            "not a direction",
        ),
        (
            "links = [{ kind = \"fixed\" }]",
            "links = [{ kind = \"slider\", axis = [0, 0, 1], limits = [0.4, 0] }]",
            "min ≤ max",
        ),
        (
            "links = [{ kind = \"fixed\" }]",
            "links = [{ kind = \"fixed\", axis = [0, 1, 0] }]",
            "takes no axis",
        ),
        (
            "links = [{ kind = \"fixed\" }]",
            "links = [{ kind = \"glued\" }]",
            "glued",
        ),
        ("[anchors.base]", "[anchors.Base]", "anchor name"),
        ("position = [0, 0, 0]", "position = [0, 0]", ""),
    ];
    for (from, to, message) in cases {
        let (_, e) = desk_with(&GOOD.replace(from, to));
        let e = e.expect_err(to);
        assert!(e.location.is_some(), "{to}: {e}");
        assert!(e.message.contains(message), "{to}: {e}");
    }
}

#[test]
fn values_must_agree_with_the_model() {
    let (_, e) = desk_with(&GOOD.replace("mass_kg = 32", "mass_kg = 30"));
    let e = e.unwrap_err();
    assert_eq!(e.location, Some((5, 11)), "{e}");
    assert!(e.message.contains("says 32"), "{e}");
    let (_, e) = desk_with(&GOOD.replace("mass_kg = 32", "mass_kg = 32\nflux_lm = 500"));
    assert!(e.unwrap_err().message.contains("flux_lm"));
    let (_, e) = desk_with(&GOOD.replace("mass_kg = 32", "mass_kg = -1"));
    assert!(e.unwrap_err().message.contains("non-negative"));
    let (_, e) = desk_with(&GOOD.replace("id = \"desk-1600\"", "id = \"desk\""));
    assert!(e.unwrap_err().message.contains("folder"));
}

#[test]
fn a_folder_lists_good_components_beside_bad_ones() {
    let (dir, _) = desk_with(GOOD);
    let root = dir.parent().unwrap();
    std::fs::create_dir_all(root.join("empty")).unwrap();
    let lib = read_dir(root).unwrap();
    assert_eq!(lib.components.len(), 1);
    assert_eq!(lib.errors.len(), 1);
    assert!(lib.errors[0].message.contains("cannot read the manifest"));
}

/// The bounding box of the active polygons of `scene`.
fn bounds(scene: &scene::Scene) -> ([f32; 3], [f32; 3]) {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in scene.world_polygons() {
        for v in &p.vertices[..p.len as usize] {
            for k in 0..3 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
    }
    (lo, hi)
}

#[test]
fn the_bundled_models_are_consistent_with_their_manifests() {
    let lib = read_dir(&bundled()).unwrap();
    for c in &lib.components {
        let mut scene = scene::load(&c.model).unwrap();
        // realistic reflectances: nothing blacker than soot or whiter than fresh paint
        for m in &scene.materials {
            for r in m.reflectance {
                assert!(
                    (0.05..=0.85).contains(&r),
                    "{}: material {} ρ = {r}",
                    c.id,
                    m.name
                );
            }
        }
        let (lo, hi) = bounds(&scene);
        for a in &c.anchors {
            let y = a.position[1] as f32;
            match a.name.as_str() {
                // stands on its base: the lowest point of the detailed model
                "base" => assert!(
                    (y - lo[1]).abs() < 1e-3 && lo[1].abs() < 1e-3,
                    "{} base {lo:?}",
                    c.id
                ),
                // carries things on its highest point
                "top" => assert!(
                    (y - hi[1]).abs() < 1e-3,
                    "{} top at {y}, model to {}",
                    c.id,
                    hi[1]
                ),
                // hangs from its highest point
                "ceiling" => assert!(
                    y.abs() < 1e-3 && hi[1].abs() < 1e-3,
                    "{} ceiling {hi:?}",
                    c.id
                ),
                "wall-back" => assert!(
                    (a.position[2] as f32 - lo[2]).abs() < 1e-3,
                    "{} back {lo:?}",
                    c.id
                ),
                _ => {}
            }
            for k in 0..3 {
                let p = a.position[k] as f32;
                assert!(
                    p >= lo[k] - 0.2 && p <= hi[k] + 0.2,
                    "{}.{} outside the model",
                    c.id,
                    a.name
                );
            }
        }
        // the box-like level stands in for the detailed one: the same box within 5 cm
        let (_, lod) = scene
            .objects()
            .find(|(_, o)| o.source_type == "LOD")
            .unwrap();
        let levels = lod.children.clone();
        scene.set_active(levels[0], false);
        scene.set_active(*levels.last().unwrap(), true);
        let (clo, chi) = bounds(&scene);
        for k in 0..3 {
            assert!(
                (clo[k] - lo[k]).abs() <= 0.05 && (chi[k] - hi[k]).abs() <= 0.05,
                "{}: level 0 {lo:?}–{hi:?}, coarse {clo:?}–{chi:?}",
                c.id
            );
        }
        // the coarse level has fewer polygons
        let coarse = scene.world_polygons().len();
        scene.set_active(levels[0], true);
        scene.set_active(*levels.last().unwrap(), false);
        assert!(coarse < scene.world_polygons().len(), "{}", c.id);
    }
}

#[test]
fn the_library_room_instances_are_library_components() {
    let lib = read_dir(&bundled()).unwrap();
    let room = scene::load(&bundled().join("../examples/library-room.wrl")).unwrap();
    assert!(room.warnings.is_empty(), "{:?}", room.warnings);
    let mut n = 0;
    for (_, o) in room.objects() {
        // (a luminaire's photometric centre carries component data without an id)
        let Some((k, id)) = o
            .component
            .as_ref()
            .and_then(|k| Some((k, k.id.as_deref()?)))
        else {
            continue;
        };
        let c = lib
            .get(id)
            .unwrap_or_else(|| panic!("{}: {id} is no library component", o.name));
        // the scene keeps f32, the manifest f64
        assert_eq!(k.mass_kg, Some(c.mass_kg as f32), "{}", o.name);
        assert_eq!(k.power_w, Some(c.power_w as f32), "{}", o.name);
        assert_eq!(k.flux_lm, c.flux_lm.map(|f| f as f32), "{}", o.name);
        n += 1;
    }
    assert_eq!(n, 12);
    // The four luminaires carry their component's photometry (the files of library/,
    // named from examples/), each measured file's flux the manifest's within 1 %.
    let lit: Vec<_> = room
        .objects()
        .filter_map(|(id, o)| o.luminaire.as_ref().map(|l| (id, o, l)))
        .collect();
    assert_eq!(lit.len(), 4, "measured luminaires in the library room");
    for (id, o, l) in lit {
        let owner = room
            .ancestors(id)
            .find_map(|a| room.get(a).and_then(|a| a.component.as_ref()?.flux_lm))
            .unwrap_or_else(|| panic!("{} is inside no luminaire component", o.name));
        let f = l.flux_lm;
        assert!(
            (f - owner as f64).abs() <= 0.01 * owner as f64,
            "{}: measured {f} lm, the component says {owner} lm",
            o.name
        );
    }
}

#[test]
fn a_model_without_lod_is_refused_at_its_instance() {
    let (dir, _) = desk_with(GOOD);
    let model = dir.join("desk-1600.wrl");
    let text = std::fs::read_to_string(&model).unwrap();
    // keep the box-like level only: no LOD left
    let start = text.find("    LOD {").unwrap();
    let flat = format!(
        "{}    Shape {{ appearance Appearance {{ material Material {{ diffuseColor 0.5 0.4 0.3 }} }} geometry Box {{ size 1.6 0.75 0.8 }} }}\n  ]\n}}\n",
        &text[..start]
    );
    std::fs::write(&model, flat).unwrap();
    let e = read_component(&dir).unwrap_err();
    assert_eq!(e.file, model);
    assert_eq!(e.location, Some((6, 1)), "{e}");
    assert!(
        e.message.contains("LOD of at least two levels (found 0)"),
        "{e}"
    );
    // an unknown node: the reader's warning, at its place
    std::fs::write(&model, text.replace("    LOD {", "    Blob { }\n    LOD {")).unwrap();
    let e = read_component(&dir).unwrap_err();
    assert_eq!(e.location.map(|l| l.0), Some(9), "{e}");
    assert!(e.message.contains("without warnings"), "{e}");
}

/// A scratch copy of the bundled `door-900` whose manifest's hinge anchor is `hinge` (the
/// table's body): the read's result.
fn door_with(hinge: &str) -> Result<Component, Error> {
    let manifest = format!(
        "id = \"door-900\"\nname = \"Door\"\ndocumentation = \"README.md\"\nmodel = \"door-900.wrl\"\nmass_kg = 35\n[anchors.hinge]\n{hinge}\n"
    );
    scratch("door-900", &manifest).1
}

#[test]
fn a_moving_part_agrees_with_its_anchor() {
    let door = read_component(&bundled().join("door-900")).unwrap();
    let hinge = door.anchors.iter().find(|a| a.name == "hinge").unwrap();
    assert_eq!(hinge.part.as_deref(), Some("DoorLeaf"));
    let good = "part = \"DoorLeaf\"\nposition = [-0.44, 0.008, 0]\nlinks = [{ kind = \"hinge\", axis = [0, 1, 0], limits = [0, 90] }]";
    door_with(good).unwrap();
    for (hinge, expected) in [
        (good.replace("DoorLeaf", "Nope"), "no object of that name"),
        (good.replace("DoorLeaf", "Door900"), "has no joint"),
        (
            good.replace("[0, 90]", "[0, 100]"),
            "joint limits are [0.0, 90.0]",
        ),
        (
            good.replace("axis = [0, 1, 0]", "axis = [1, 0, 0]"),
            "joint axis",
        ),
        (good.replace("-0.44", "-0.40"), "turns or slides at"),
        (
            good.replace("\"hinge\", axis = [0, 1, 0], limits = [0, 90]", "\"fixed\""),
            "does not accept",
        ),
    ] {
        let e = door_with(&hinge).unwrap_err();
        assert!(e.message.contains(expected), "{expected}: {}", e.message);
        assert!(e.file.ends_with(MANIFEST), "{e}");
        assert_eq!(e.location, Some((7, 8)), "at the part key: {e}");
    }
}
