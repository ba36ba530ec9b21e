//! VRML97 import through the real reader: small worlds written here, then every file of
//! the third-party corpus (`../shared/corpus/vrml`, skipped with a message when absent).

use std::path::{Path, PathBuf};

use glam::Vec3;
use scene::vrml::{from_world, load, VrmlOptions};
use scene::{LightKind, ObjectKind, Scene};

fn import(text: &str) -> Scene {
    let opts = VrmlOptions::default();
    let world = vrml97::load_str("test.wrl", text, &opts.load).unwrap_or_else(|e| panic!("{e}"));
    from_world(&world, None, &opts).unwrap_or_else(|e| panic!("{e}"))
}

fn position(scene: &Scene, name: &str) -> Vec3 {
    let id = scene
        .find(name)
        .unwrap_or_else(|| panic!("no object {name}"));
    scene.world_transform(id).transform_point3(Vec3::ZERO)
}

fn names(scene: &Scene) -> Vec<String> {
    scene.objects().map(|(_, o)| o.name.clone()).collect()
}

const FURNITURE: &str = r#"#VRML V2.0 utf8
DEF Room Transform {
  translation 10 0 0
  children [
    DEF Desk Transform {
      translation 0 1 0
      rotation 0 1 0 1.5707963
      children [
        Shape { geometry Box { size 2 0.1 1 } }
        DEF Leg Transform { translation 0.5 -0.5 0 children Shape { geometry Cylinder { radius 0.05 height 1 } } }
        Transform { translation -0.5 -0.5 0 children USE Leg }
      ]
    }
    Transform { translation 0 0 5 children USE Desk }
    Transform { scale 2 2 2 center 1 0 0 children DEF Lamp PointLight { intensity 0.3 location 0 2 0 } }
  ]
}
"#;

#[test]
fn def_use_and_nested_transforms_give_world_positions() {
    let scene = import(FURNITURE);
    assert_eq!(scene.get(scene.root).unwrap().name, "world");
    // Desk at Room (10,0,0) + (0,1,0).
    assert!(position(&scene, "Desk").abs_diff_eq(Vec3::new(10.0, 1.0, 0.0), 1e-5));
    // Leg: rotated 90° about Y, so its (0.5, -0.5, 0) becomes (0, -0.5, -0.5).
    assert!(position(&scene, "Leg").abs_diff_eq(Vec3::new(10.0, 0.5, -0.5), 1e-5));
    // The second Desk is 5 further along Z.
    assert!(position(&scene, "Desk_2").abs_diff_eq(Vec3::new(10.0, 1.0, 5.0), 1e-5));
    let legs: Vec<String> = names(&scene)
        .into_iter()
        .filter(|n| n.starts_with("Leg") && !n.contains('/'))
        .collect();
    assert_eq!(legs, ["Leg", "Leg_2", "Leg_3", "Leg_4"]);
    assert!(scene.find("Desk/Shape1").is_some());
    assert!(scene.find("Room/Transform1").is_some());
    assert_eq!(scene.warning_count("duplicate-name"), 0);
    // The lamp: centre (1,0,0), scale 2: location (0,2,0) → 2·(−1,2,0) + (1,0,0) = (−1,4,0),
    // then Room's translation.
    let lamp = scene.find("Lamp").unwrap();
    let ObjectKind::Light(l) = &scene.get(lamp).unwrap().kind else {
        panic!()
    };
    let LightKind::Point { location } = l.kind else {
        panic!()
    };
    let world = scene.world_transform(lamp).transform_point3(location);
    assert!(world.abs_diff_eq(Vec3::new(9.0, 4.0, 0.0), 1e-5), "{world}");
    assert!((l.luminous_flux - 300.0).abs() < 1e-3);
    // Every object knows where it was written.
    let desk = scene.get(scene.find("Desk").unwrap()).unwrap();
    assert_eq!(desk.defined_at.as_deref(), Some("test.wrl:5:5"));
    scene.validate().unwrap();
}

#[test]
fn names_are_stable_across_loads() {
    assert_eq!(names(&import(FURNITURE)), names(&import(FURNITURE)));
}

#[test]
fn duplicate_def_is_renamed_with_a_warning() {
    let scene = import(
        "#VRML V2.0 utf8\nDEF A Shape { geometry Box {} }\nDEF A Shape { geometry Sphere {} }\nUSE A\n",
    );
    assert_eq!(scene.warning_count("duplicate-name"), 1);
    assert!(
        scene.find("A").is_some() && scene.find("A_2").is_some() && scene.find("A_3").is_some()
    );
    let source = |n: &str| match &scene.get(scene.find(n).unwrap()).unwrap().kind {
        ObjectKind::Shape(s) => s.mesh.polygons.len(),
        _ => 0,
    };
    // USE A names the second (sphere) node: same polygon count as A_2.
    assert_eq!(source("A_2"), source("A_3"));
    assert_eq!(source("A"), 6);
}

#[test]
fn emission_units() {
    let shape = "Shape { appearance Appearance { material DEF Glow Material { emissiveColor 1 0 0 } } geometry Box {} }";
    let scene = import(&format!("#VRML V2.0 utf8\n{shape}\n"));
    assert_eq!(scene.materials[0].exitance, [1000.0, 0.0, 0.0]);
    assert_eq!(scene.materials[0].name, "Glow");
    let scene = import(&format!(
        "#VRML V2.0 utf8\n{shape}\nWorldInfo {{ info [ \"provis:emission-scale=500\" \"provis:directional-illuminance=2000\" ] }}\nDirectionalLight {{ intensity 0.5 }}\n"
    ));
    assert_eq!(scene.materials[0].exitance, [500.0, 0.0, 0.0]);
    let sun = scene.find("DirectionalLight1").unwrap();
    let ObjectKind::Light(l) = &scene.get(sun).unwrap().kind else {
        panic!()
    };
    assert_eq!(l.illuminance, 1000.0);
}

#[test]
fn point_light_flux_and_ignored_attenuation() {
    let scene = import(
        "#VRML V2.0 utf8\nWorldInfo { info \"provis:light-flux-scale=2000\" }\nDEF L PointLight { intensity 0.25 attenuation 0 0 1 radius 10 }\nDEF S SpotLight { beamWidth 0.3 cutOffAngle 0.6 direction 0 -1 0 }\n",
    );
    let light = |n: &str| match &scene.get(scene.find(n).unwrap()).unwrap().kind {
        ObjectKind::Light(l) => *l,
        _ => panic!(),
    };
    assert_eq!(light("L").luminous_flux, 500.0);
    assert_eq!(light("S").luminous_flux, 2000.0);
    assert_eq!(
        light("S").kind,
        LightKind::Spot {
            location: Vec3::ZERO,
            direction: -Vec3::Y,
            beam_width: 0.3,
            cut_off_angle: 0.6
        }
    );
    assert_eq!(scene.warning_count("light-attenuation-ignored"), 1);
    assert_eq!(scene.warning_count("light-radius-ignored"), 1);
}

#[test]
fn lod_and_switch() {
    let scene = import(
        r#"#VRML V2.0 utf8
DEF Lamp LOD { range [ 10 ] level [
  DEF Fine Shape { geometry Sphere { radius 0.2 } }
  DEF Coarse Shape { geometry Box { size 0.4 0.4 0.4 } }
] }
DEF Options Switch { whichChoice 1 choice [
  DEF Red Shape { geometry Box {} }
  DEF Blue Transform { children Shape { geometry Box { size 1 1 1 } } }
] }
"#,
    );
    for n in [
        "Lamp",
        "Fine",
        "Coarse",
        "Options",
        "Red",
        "Blue",
        "Blue/Shape1",
    ] {
        assert!(scene.find(n).is_some(), "{n}");
    }
    assert!(!scene.is_active(scene.find("Coarse").unwrap()));
    assert!(!scene.is_active(scene.find("Red").unwrap()));
    assert!(scene.is_active(scene.find("Blue/Shape1").unwrap()));
    let lit: std::collections::BTreeSet<String> = scene
        .world_polygons()
        .iter()
        .map(|p| scene.get(p.object).unwrap().name.clone())
        .collect();
    assert_eq!(lit.into_iter().collect::<Vec<_>>(), ["Blue/Shape1", "Fine"]);
}

#[test]
fn index_out_of_range_names_the_coord_index_field() {
    let opts = VrmlOptions::default();
    let text = "#VRML V2.0 utf8\nShape {\n  geometry IndexedFaceSet {\n    coord Coordinate { point [ 0 0 0, 1 0 0, 0 1 0 ] }\n    coordIndex [ 0 1 3 -1 ]\n  }\n}\n";
    let world = vrml97::load_str("bad.wrl", text, &opts.load).unwrap();
    let e = from_world(&world, None, &opts).unwrap_err();
    let loc = e.location.clone().unwrap();
    assert_eq!(loc.path, Path::new("bad.wrl"));
    assert_eq!(loc.line, 5, "{e}");
    assert!(e.message.contains("out of range"), "{e}");
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("provis-vrml-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn inline_loads_relative_files_and_detects_cycles() {
    let dir = temp_dir("inline");
    std::fs::create_dir_all(dir.join("parts")).unwrap();
    std::fs::write(
        dir.join("main.wrl"),
        "#VRML V2.0 utf8\nDEF Chair1 Transform { translation 1 0 0 children Inline { url \"parts/chair.wrl\" } }\nDEF Chair2 Inline { url [ \"http://example.invalid/x.wrl\" \"parts/chair.wrl\" ] }\nDEF Gone Inline { url \"missing.wrl\" }\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("parts/chair.wrl"),
        "#VRML V2.0 utf8\nDEF Seat Shape { geometry Box { size 1 0.1 1 } }\nDEF Back Inline { url \"../main.wrl\" }\n",
    )
    .unwrap();
    let scene = load(&dir.join("main.wrl"), &VrmlOptions::default()).unwrap();
    // Names of inlined nodes are qualified by the Inline object.
    assert!(
        scene.find("Chair1/Inline1/Seat").is_some(),
        "{:?}",
        names(&scene)
    );
    assert!(scene.find("Chair2/Seat").is_some(), "{:?}", names(&scene));
    assert!(position(&scene, "Chair1/Inline1/Seat").abs_diff_eq(Vec3::X, 1e-6));
    assert_eq!(scene.warning_count("inline-cycle"), 2);
    assert_eq!(scene.warning_count("inline-missing"), 1);
    assert_eq!(scene.stats().polygons, 12);
    assert_eq!(
        scene.source.as_deref(),
        Some(dir.join("main.wrl").as_path())
    );
    let seat = scene.get(scene.find("Chair2/Seat").unwrap()).unwrap();
    assert!(
        seat.defined_at
            .as_deref()
            .unwrap()
            .ends_with("chair.wrl:2:1"),
        "{:?}",
        seat.defined_at
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_file_inlining_itself_terminates() {
    let dir = temp_dir("self");
    std::fs::write(
        dir.join("me.wrl"),
        "#VRML V2.0 utf8\nShape { geometry Box {} }\nInline { url \"me.wrl\" }\n",
    )
    .unwrap();
    let scene = load(&dir.join("me.wrl"), &VrmlOptions::default()).unwrap();
    assert_eq!(scene.warning_count("inline-cycle"), 1);
    assert_eq!(scene.stats().polygons, 6);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `Inline` stays inside the scene file's folder: absolute paths, `file://` URLs to other
/// places, `..` out of the folder and a symbolic link out of it are not read (an
/// `inline-outside` warning that quotes nothing of the target); a file in a subfolder is.
#[test]
fn inline_files_stay_inside_the_scene_folder() {
    let dir = temp_dir("confined");
    let scene_dir = dir.join("project");
    std::fs::create_dir_all(scene_dir.join("parts")).unwrap();
    let part = "#VRML V2.0 utf8\nShape { geometry Box {} }\n";
    std::fs::write(scene_dir.join("parts/box.wrl"), part).unwrap();
    std::fs::write(dir.join("outside.wrl"), part).unwrap();
    std::os::unix::fs::symlink(dir.join("outside.wrl"), scene_dir.join("link.wrl")).unwrap();
    let main = |url: &str| {
        let text = format!("#VRML V2.0 utf8\nInline {{ url \"{url}\" }}\n");
        std::fs::write(scene_dir.join("main.wrl"), text).unwrap();
        load(&scene_dir.join("main.wrl"), &VrmlOptions::default()).unwrap()
    };
    let inside = main("parts/box.wrl");
    assert_eq!(inside.stats().polygons, 6);
    assert_eq!(inside.warning_count("inline-outside"), 0);
    let passwd = "/etc/passwd".to_string();
    let far = format!("{}", dir.join("outside.wrl").display());
    let file_url = format!("file://{far}");
    for url in [
        &passwd,
        &far,
        &file_url,
        &"../outside.wrl".to_string(),
        &"link.wrl".to_string(),
    ] {
        let s = main(url);
        assert_eq!(s.stats().polygons, 0, "{url}");
        assert_eq!(s.warning_count("inline-outside"), 1, "{url}");
        assert_eq!(s.warning_count("inline-missing"), 0, "{url}");
        let text = format!("{:?}", s.warnings);
        assert!(
            !text.contains("root:") && !text.contains("Box"),
            "{url}: {text}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn proto_instances_qualify_inner_names() {
    let scene = import(
        r#"#VRML V2.0 utf8
PROTO Chair [ field SFVec3f at 0 0 0 ] {
  Transform { translation IS at children [ DEF Leg Shape { geometry Box { size 0.1 1 0.1 } } ] }
}
DEF Chair1 Chair { at 1 0 0 }
DEF Chair2 Chair { at 2 0 0 }
"#,
    );
    let all = names(&scene);
    assert!(scene.find("Chair1").is_some(), "{all:?}");
    assert!(scene.find("Chair1/Leg").is_some(), "{all:?}");
    assert!(scene.find("Chair2/Leg").is_some(), "{all:?}");
    assert!(position(&scene, "Chair2/Leg").abs_diff_eq(Vec3::new(2.0, 0.0, 0.0), 1e-6));
    assert_eq!(scene.warning_count("duplicate-name"), 0);
}

// ---------------------------------------------------------------------------------------
// Corpus

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/corpus/vrml")
}

/// The first world polygon that is not a planar (within the model's tolerance: twice
/// [`scene::PLANARITY_TOLERANCE`] × the largest distance from the centroid bounds it),
/// strictly convex triangle or quad.
fn first_bad_polygon(scene: &Scene) -> Option<String> {
    for p in scene.world_polygons() {
        let v = &p.vertices[..p.len as usize];
        let c = v.iter().copied().sum::<Vec3>() / v.len() as f32;
        let extent = v.iter().map(|x| x.distance(c)).fold(0.0f32, f32::max);
        // f32 rounding of world coordinates of this magnitude.
        let noise = 1e-6
            * v.iter()
                .map(|x| x.abs().max_element())
                .fold(0.0f32, f32::max);
        for (k, x) in v.iter().enumerate() {
            let (a, b) = (v[(k + 1) % v.len()], v[(k + 2) % v.len()]);
            if (*x - c).dot(p.normal).abs() > 2.0 * scene::PLANARITY_TOLERANCE * extent + noise
                || (a - *x).cross(b - a).dot(p.normal) <= -noise * extent
            {
                let name = &scene
                    .get(p.object)
                    .map(|o| o.name.clone())
                    .unwrap_or_default();
                return Some(format!(
                    "polygon {} of {name} is not planar and convex: {v:?}",
                    p.index
                ));
            }
        }
    }
    None
}

/// Signed volume enclosed by the polygons of object `name` (positive when they face out).
fn enclosed_volume(scene: &Scene, name: &str) -> f32 {
    let id = scene.find(name).unwrap_or_else(|| panic!("no {name}"));
    scene
        .world_polygons()
        .iter()
        .filter(|p| p.object == id)
        .map(|p| {
            let v = &p.vertices[..p.len as usize];
            let c = v.iter().copied().sum::<Vec3>() / v.len() as f32;
            p.area * p.normal.dot(c) / 3.0
        })
        .sum()
}

#[test]
fn concave_extrusion_caps_of_the_corpus_file() {
    let path = corpus_dir().join("castle__extrusion_concave_cap.wrl");
    if !path.exists() {
        println!("skipped: {} not found", path.display());
        return;
    }
    let scene = load(&path, &VrmlOptions::default()).unwrap();
    assert_eq!(first_bad_polygon(&scene), None);
    // The first cross-section (an L-like outline) as the file gives it.
    let cs = [
        [-1.09f32, 133.72],
        [-1.09, 65.09],
        [20.21, 65.09],
        [20.21, 44.84],
        [28.71, 44.84],
        [28.71, 73.59],
        [7.42, 73.59],
        [7.42, 133.72],
    ];
    let shoelace: f32 = (0..cs.len())
        .map(|k| {
            let (a, b) = (cs[k], cs[(k + 1) % cs.len()]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f32>()
        .abs()
        / 2.0;
    // Closed solid, outward normals: volume = cross-section area × spine length (50).
    let v = enclosed_volume(&scene, "Transform1/Shape1");
    assert!(
        (v - shoelace * 50.0).abs() < 1e-3 * v.abs(),
        "{v} vs {}",
        shoelace * 50.0
    );
    // The IndexedFaceSet copy of the outline has the same area.
    let id = scene.find("Shape1").unwrap();
    let area: f32 = scene
        .world_polygons()
        .iter()
        .filter(|p| p.object == id)
        .map(|p| p.area)
        .sum();
    assert!(
        (area - shoelace).abs() < 1e-3 * shoelace,
        "{area} vs {shoelace}"
    );
}

#[test]
fn mirroring_transform_keeps_normals_outward() {
    let scene = import(
        "#VRML V2.0 utf8
Transform { scale -1 1 1 translation 5 0 0 children DEF B Shape { geometry Box { size 1 2 3 } } }
",
    );
    let v = enclosed_volume(&scene, "B");
    assert!((v - 6.0).abs() < 1e-4, "{v}");
}

#[test]
fn corpus_imports_without_error() {
    let dir = corpus_dir();
    let manifest = dir.join("MANIFEST.tsv");
    let Ok(text) = std::fs::read_to_string(&manifest) else {
        println!("skipped: {} not found", manifest.display());
        return;
    };
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split('\t').collect();
    let col = |name: &str| header.iter().position(|h| *h == name);
    let (Some(name_col), Some(cat_col)) = (col("saved_name"), col("category")) else {
        panic!("MANIFEST.tsv lacks saved_name/category columns");
    };
    let opts = VrmlOptions::default();
    let mut failures = Vec::new();
    let mut counts = std::collections::BTreeMap::new();
    for line in lines {
        let cells: Vec<&str> = line.split('\t').collect();
        let (Some(name), Some(cat)) = (cells.get(name_col), cells.get(cat_col)) else {
            continue;
        };
        // A file may have several categories (`architectural|large-mesh`).
        if !cat
            .split('|')
            .any(|c| ["sample", "architectural", "large-mesh", "edge-case"].contains(&c.trim()))
        {
            continue;
        }
        let path = dir.join(name);
        let world = match vrml97::load_path(&path, &opts.load) {
            Ok(w) => w,
            Err(e) => {
                println!("{name:60} [{cat}] not accepted by vrml97: {e}");
                continue;
            }
        };
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            from_world(&world, path.parent(), &opts)
        }));
        match result {
            Ok(Ok(scene)) => {
                let stats = scene.stats();
                let mut codes = std::collections::BTreeMap::<&str, u32>::new();
                for w in &scene.warnings {
                    *codes.entry(w.code.as_str()).or_default() += w.count;
                }
                println!(
                    "{name:60} [{cat}] objects {:6} polygons {:8} area {:12.3} m² warnings {codes:?}",
                    stats.objects, stats.polygons, stats.area_m2,
                );
                if let Err(e) = scene.validate() {
                    failures.push(format!("{name}: invalid scene: {e}"));
                }
                if let Some(bad) = first_bad_polygon(&scene) {
                    failures.push(format!("{name}: {bad}"));
                }
                counts.insert(name.to_string(), stats.polygons);
            }
            Ok(Err(e)) => failures.push(format!("{name}: {e}")),
            Err(_) => failures.push(format!("{name}: panicked")),
        }
    }
    for must in [
        "castle__teapot.wrl",
        "choreonoid__house.wrl",
        "openhrp3__catwalk.wrl",
    ] {
        match counts.get(must) {
            Some(&n) => assert!(n > 0, "{must} gave no polygons"),
            None if dir.join(must).exists() => failures.push(format!("{must}: not imported")),
            None => println!("skipped: {must} not found"),
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn exponential_use_is_stopped_by_the_object_limit() {
    // Each level USEs the previous one twice: 2^LEVELS boxes from a few lines.
    const LEVELS: usize = 30;
    let mut text = String::from("#VRML V2.0 utf8\nDEF L0 Shape { geometry Box {} }\n");
    for k in 1..=LEVELS {
        text.push_str(&format!(
            "DEF L{k} Group {{ children [ USE L{} USE L{} ] }}\n",
            k - 1,
            k - 1
        ));
    }
    let opts = VrmlOptions {
        max_objects: 100_000,
        ..VrmlOptions::default()
    };
    let world = vrml97::load_str("bomb.wrl", &text, &opts.load).unwrap();
    let start = std::time::Instant::now();
    let e = from_world(&world, None, &opts).unwrap_err();
    assert!(start.elapsed().as_secs() < 30, "{:?}", start.elapsed());
    assert!(e.message.contains("more than 100000 objects"), "{e}");
    let opts = VrmlOptions {
        max_polygons: 1000,
        ..VrmlOptions::default()
    };
    let e = from_world(&world, None, &opts).unwrap_err();
    assert!(e.message.contains("more than 1000 polygons"), "{e}");
}

/// A scene file whose `IndexedFaceSet` makes more polygons than the default budget
/// (`scene::vrml::MAX_POLYGONS`) is refused with a clear error, at once and within bounded
/// memory, instead of reaching the engine.
#[test]
fn a_huge_indexed_face_set_is_refused_by_default() {
    let n = scene::vrml::MAX_POLYGONS + 1;
    let mut text = String::with_capacity(n * 9 + 200);
    text.push_str(
        "#VRML V2.0 utf8\nShape { geometry IndexedFaceSet { coord Coordinate { point [ 0 0 0, 1 0 0, 0 1 0 ] } coordIndex [",
    );
    for _ in 0..n {
        text.push_str(" 0 1 2 -1");
    }
    text.push_str(" ] } }\n");
    let opts = VrmlOptions::default();
    let world = vrml97::load_str("huge.wrl", &text, &opts.load).unwrap();
    let e = from_world(&world, None, &opts).unwrap_err();
    assert!(
        e.message
            .contains(&format!("more than {} polygons", scene::vrml::MAX_POLYGONS)),
        "{e}"
    );
}
