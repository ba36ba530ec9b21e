//! Each rule on small scenes with known answers, the negative cases first among them
//! (contact is not collision; a desk on the floor and a lamp on the desk are supported).

use glam::Vec2;
use scene::Scene;

use crate::floor_load::hull_area;
use crate::*;

/// A 4 m × 3 m × 2.5 m room (floor, ceiling, four walls as single inward quads) plus
/// `rest`.
fn room(rest: &str) -> Scene {
    let text = format!(
        "#VRML V2.0 utf8\n\
         DEF Room Transform {{ children [\n\
           DEF Floor Shape {{ geometry IndexedFaceSet {{ coord Coordinate {{ point [ 0 0 0, 0 0 3, 4 0 3, 4 0 0 ] }} coordIndex [ 0 1 2 3 ] }} }}\n\
           DEF Ceiling Shape {{ geometry IndexedFaceSet {{ coord Coordinate {{ point [ 0 2.5 0, 4 2.5 0, 4 2.5 3, 0 2.5 3 ] }} coordIndex [ 0 1 2 3 ] }} }}\n\
           DEF SouthWall Shape {{ geometry IndexedFaceSet {{ coord Coordinate {{ point [ 0 0 0, 4 0 0, 4 2.5 0, 0 2.5 0 ] }} coordIndex [ 0 1 2 3 ] }} }}\n\
           DEF NorthWall Shape {{ geometry IndexedFaceSet {{ coord Coordinate {{ point [ 4 0 3, 0 0 3, 0 2.5 3, 4 2.5 3 ] }} coordIndex [ 0 1 2 3 ] }} }}\n\
           DEF WestWall Shape {{ geometry IndexedFaceSet {{ coord Coordinate {{ point [ 0 0 3, 0 0 0, 0 2.5 0, 0 2.5 3 ] }} coordIndex [ 0 1 2 3 ] }} }}\n\
           DEF EastWall Shape {{ geometry IndexedFaceSet {{ coord Coordinate {{ point [ 4 0 0, 4 0 3, 4 2.5 3, 4 2.5 0 ] }} coordIndex [ 0 1 2 3 ] }} }}\n\
         ] }}\n{rest}"
    );
    let world = vrml97::load_str("test.wrl", &text, &Default::default()).unwrap();
    scene::vrml::from_world(&world, None, &Default::default()).unwrap()
}

/// A box component: `DEF name Transform { translation x y z children [ WorldInfo {keys} Box ] }`.
fn cube(name: &str, at: [f32; 3], size: [f32; 3], keys: &str) -> String {
    format!(
        "DEF {name} Transform {{ translation {} {} {} children [ WorldInfo {{ info [ {keys} ] }} Shape {{ geometry Box {{ size {} {} {} }} }} ] }}\n",
        at[0], at[1], at[2], size[0], size[1], size[2]
    )
}

/// A desk at (1.5, 0, 1.5): a 1.4 × 0.03 × 0.7 top at 0.72–0.75 m on four 0.72 m legs.
const DESK: &str = "DEF Desk Transform { translation 1.5 0 1.5 children [\n\
    WorldInfo { info [ \"provis:component=desk\" \"provis:mass-kg=35\" ] }\n\
    Transform { translation 0 0.735 0 children Shape { geometry Box { size 1.4 0.03 0.7 } } }\n\
    Transform { translation -0.65 0.36 -0.3 children DEF Leg Shape { geometry Box { size 0.04 0.72 0.04 } } }\n\
    Transform { translation 0.65 0.36 -0.3 children USE Leg }\n\
    Transform { translation 0.65 0.36 0.3 children USE Leg }\n\
    Transform { translation -0.65 0.36 0.3 children USE Leg }\n\
  ] }\n";

fn rules(toml: &str) -> Rules {
    Rules::from_toml(toml).unwrap()
}

fn findings<'a>(r: &'a Report, rule: &'a str) -> Vec<&'a Finding> {
    r.of_rule(rule).collect()
}

// ---------------------------------------------------------------- collision and support

#[test]
fn contact_is_not_collision_and_a_desk_on_the_floor_is_supported() {
    let lamp = cube(
        "Lamp",
        [1.2, 0.85, 1.4],
        [0.2, 0.2, 0.2],
        "\"provis:power-w=60\"",
    );
    let s = room(&format!("{DESK}{lamp}"));
    let r = check(&s, &Rules::default());
    assert!(r.findings.is_empty(), "{:#?}", r.findings);
    assert!(r.passed.contains(&"collision".to_string()));
    assert!(r.passed.contains(&"support".to_string()));
    // The contacts are really there: desk on the floor, lamp on the desk.
    let m = model::Model::build(&s, &Default::default(), 0.005);
    let idx = |n: &str| m.items.iter().position(|i| i.name == n).unwrap();
    let (desk, lamp, floor) = (idx("Desk"), idx("Lamp"), idx("Floor"));
    let on = |a: usize, b: usize| {
        m.touches_of(a)
            .any(|(o, t, on)| o == b && on && t.dist.abs() < 1e-4)
    };
    assert!(on(desk, floor), "the desk stands on the floor");
    assert!(on(lamp, desk), "the lamp stands on the desk");
    assert!(!on(desk, lamp));
}

#[test]
fn a_box_sunk_into_a_wall_collides_by_its_depth() {
    // x ∈ [3.55, 4.05]: 50 mm into the east wall (x = 4), standing on the floor.
    let s = room(&cube("Cabinet", [3.8, 0.4, 0.6], [0.5, 0.8, 0.6], ""));
    let r = check(&s, &Rules::default());
    let c = findings(&r, "collision");
    assert_eq!(c.len(), 1, "{:#?}", r.findings);
    assert_eq!(c[0].objects, ["Cabinet", "EastWall"]);
    assert!((c[0].value - 50.0).abs() < 0.5, "{}", c[0].value);
    assert_eq!(c[0].limit, 5.0);
    assert_eq!(c[0].unit, "mm");
    assert_eq!(c[0].severity, Severity::Error);
    assert!(
        r.passed.contains(&"support".to_string()),
        "sunk is not floating"
    );
}

#[test]
fn a_box_sunk_into_the_floor_collides() {
    let s = room(&cube("Crate", [2.0, 0.2, 1.5], [0.5, 0.5, 0.5], "")); // 50 mm below y = 0
    let r = check(&s, &Rules::default());
    let c = findings(&r, "collision");
    assert_eq!(c.len(), 1, "{:#?}", r.findings);
    assert_eq!(c[0].objects, ["Crate", "Floor"]);
    assert!((c[0].value - 50.0).abs() < 0.5);
}

#[test]
fn overlaps_within_the_tolerance_are_contact() {
    // Two crates on the floor overlapping by 3 mm, then by 20 mm.
    for (overlap, expected) in [(0.003f32, None), (0.02, Some(20.0))] {
        let a = cube("A", [1.0, 0.25, 1.5], [0.5, 0.5, 0.5], "");
        let b = cube("B", [1.5 - overlap, 0.25, 1.5], [0.5, 0.5, 0.5], "");
        let r = check(&room(&format!("{a}{b}")), &Rules::default());
        let c = findings(&r, "collision");
        match expected {
            None => assert!(c.is_empty(), "{overlap}: {:#?}", c),
            Some(mm) => {
                assert_eq!(c.len(), 1);
                assert_eq!(c[0].objects, ["A", "B"]);
                assert!((c[0].value - mm).abs() < 0.5, "{}", c[0].value);
            }
        }
    }
    // A stricter tolerance turns the 3 mm into a collision.
    let a = cube("A", [1.0, 0.25, 1.5], [0.5, 0.5, 0.5], "");
    let b = cube("B", [1.497, 0.25, 1.5], [0.5, 0.5, 0.5], "");
    let r = check(
        &room(&format!("{a}{b}")),
        &rules("[collision]\ndepth_mm = 1"),
    );
    assert_eq!(findings(&r, "collision").len(), 1);
}

#[test]
fn parts_of_one_assembly_neither_collide_nor_float_apart() {
    // A top resting 20 mm into a pedestal, a shelf held up by the top only, and a crate
    // overlapping the pedestal by 30 mm: three collisions without an assembly.
    let pedestal = cube("deskbot", [1.0, 0.36, 1.5], [0.4, 0.72, 0.6], "");
    let top = cube("desktop", [1.3, 0.73, 1.5], [1.2, 0.06, 0.7], "");
    let shelf = cube("deskshelf", [1.6, 0.80, 1.5], [0.6, 0.1, 0.3], "");
    let crate_ = cube("Crate", [0.58, 0.25, 1.5], [0.5, 0.5, 0.5], "");
    let s = room(&format!("{pedestal}{top}{shelf}{crate_}"));
    let pairs = |r: &Report| -> Vec<Vec<String>> {
        findings(r, "collision")
            .iter()
            .map(|f| f.objects.clone())
            .collect()
    };
    let alone = check(&s, &Rules::default());
    assert_eq!(pairs(&alone).len(), 3, "{:#?}", alone.findings);
    let r = check(
        &s,
        &rules("[[assembly]]\nname = \"desk\"\nobjects = [\"desk*\"]"),
    );
    // Only the crate in the pedestal is left, and nothing floats.
    assert_eq!(pairs(&r), [["deskbot", "Crate"]], "{:#?}", r.findings);
    assert!(findings(&r, "support").is_empty(), "{:#?}", r.findings);
    // A pattern naming nothing is refused against the scene, with the pattern named.
    let typo = rules("[[assembly]]\nname = \"desk\"\nobjects = [\"dsk*\"]");
    let e = typo.validate_against(&s).unwrap_err();
    assert!(
        e.message.contains("\"dsk*\" matches no object"),
        "{}",
        e.message
    );
    // The assembly is one object: lifted 300 mm, it floats as one finding naming its
    // parts, though its parts touch each other.
    let lifted = room(&format!(
        "{}{}{}",
        cube("deskbot", [1.0, 0.66, 1.5], [0.4, 0.72, 0.6], ""),
        cube("desktop", [1.3, 1.03, 1.5], [1.2, 0.06, 0.7], ""),
        cube("deskshelf", [1.6, 1.10, 1.5], [0.6, 0.1, 0.3], ""),
    ));
    let r = check(
        &lifted,
        &rules("[[assembly]]\nname = \"desk\"\nobjects = [\"desk*\"]"),
    );
    let floating = findings(&r, "support");
    assert_eq!(floating.len(), 1, "{:#?}", r.findings);
    assert_eq!(floating[0].objects, ["deskbot", "desktop", "deskshelf"]);
    assert!(
        (floating[0].value - 300.0).abs() < 1.0,
        "{}",
        floating[0].value
    );
    assert!(floating[0].message.starts_with("desk touches nothing"));
    let empty = Rules::from_toml("[[assembly]]\nname = \"desk\"\nobjects = []").unwrap_err();
    assert!(empty.message.contains("at least one"), "{}", empty.message);
}

#[test]
fn attached_components_do_not_collide_with_their_parent() {
    // A lamp nested in the desk (as a joint is written), its base 1 cm into the top.
    let desk = DESK.replace(
        "  ] }\n",
        "DEF Lamp Transform { translation 0 0.79 0 children [ WorldInfo { info [ \"provis:power-w=60\" ] } Shape { geometry Box { size 0.2 0.1 0.2 } } ] }\n  ] }\n",
    );
    let r = check(&room(&desk), &Rules::default());
    assert!(r.findings.is_empty(), "{:#?}", r.findings);
}

#[test]
fn a_floating_chair_is_found_with_its_clearance() {
    // Its base 300 mm above the floor, far from the walls.
    let s = room(&cube(
        "Chair",
        [2.0, 0.55, 1.5],
        [0.45, 0.5, 0.45],
        "\"provis:mass-kg=7\"",
    ));
    let r = check(&s, &Rules::default());
    let f = findings(&r, "support");
    assert_eq!(f.len(), 1, "{:#?}", r.findings);
    assert_eq!(f[0].objects, ["Chair"]);
    assert!((f[0].value - 300.0).abs() < 0.5, "{}", f[0].value);
    assert_eq!(f[0].severity, Severity::Warning);
    assert!(!r.has_errors());
    // Within the gap it is in contact.
    let s = room(&cube("Chair", [2.0, 0.253, 1.5], [0.45, 0.5, 0.45], ""));
    assert!(findings(&check(&s, &Rules::default()), "support").is_empty());
}

#[test]
fn a_light_touching_the_ceiling_hangs_from_it() {
    let s = room(&cube(
        "Panel",
        [2.0, 2.48, 1.5],
        [0.6, 0.04, 0.6],
        "\"provis:power-w=40\"",
    ));
    let r = check(&s, &Rules::default());
    assert!(r.findings.is_empty(), "{:#?}", r.findings);
}

// ---------------------------------------------------------------- power budget

#[test]
fn power_budget_project_wide() {
    let lamp = cube(
        "Lamp",
        [1.2, 0.85, 1.4],
        [0.2, 0.2, 0.2],
        "\"provis:power-w=300\"",
    );
    let s = room(&format!("{DESK}{lamp}"));
    let r = check(&s, &rules("[power-budget]\nlimit_w = 200"));
    let f = findings(&r, "power-budget");
    assert_eq!(f.len(), 1);
    assert_eq!(f[0].objects, ["Lamp"]);
    assert_eq!(
        (f[0].value, f[0].limit, f[0].unit.as_str()),
        (300.0, 200.0, "W")
    );
    let r = check(&s, &rules("[power-budget]\nlimit_w = 300"));
    assert!(
        r.passed.contains(&"power-budget".to_string()),
        "300 W is within 300 W"
    );
    // Without a budget the rule is not run.
    let r = check(&s, &Rules::default());
    assert_eq!(r.skipped.len(), 2, "and clearance: no door");
    assert_eq!(r.skipped[0].rule, "power-budget");
    assert!(!r.passed.contains(&"power-budget".to_string()));
}

#[test]
fn power_budget_per_room_counts_what_stands_in_it() {
    // Lamp A (100 W) in the room, lamp B (250 W) outside it (x > 4).
    let a = cube(
        "LampA",
        [1.0, 0.1, 1.0],
        [0.2, 0.2, 0.2],
        "\"provis:power-w=100\"",
    );
    let b = cube(
        "LampB",
        [6.0, 0.1, 1.0],
        [0.2, 0.2, 0.2],
        "\"provis:power-w=250\"",
    );
    let s = room(&format!("{a}{b}"));
    let rs = rules(
        "[power-budget]\nlimit_w = 400\n[[power-budget.room]]\nobject = \"Room\"\nlimit_w = 50",
    );
    let r = check(&s, &rs);
    let f = findings(&r, "power-budget");
    assert_eq!(f.len(), 1, "{:#?}", f);
    assert_eq!(f[0].objects, ["Room", "LampA"]);
    assert_eq!(f[0].value, 100.0);
    assert_eq!(f[0].limit, 50.0);
    // An unknown room is a bad rules file.
    let bad = rules("[[power-budget.room]]\nobject = \"Attic\"\nlimit_w = 50");
    assert!(bad
        .validate_against(&s)
        .unwrap_err()
        .message
        .contains("Attic"));
}

#[test]
fn inactive_levels_draw_no_power() {
    let text = "DEF Lamp Transform { children [ WorldInfo { info [ \"provis:power-w=100\" ] } Shape { geometry Box {} } ] }";
    let s = room(&format!(
        "LOD {{ level [ {text} {} ] }}",
        text.replace("DEF Lamp", "DEF LampCoarse")
    ));
    let r = check(&s, &rules("[power-budget]\nlimit_w = 150"));
    assert!(
        r.passed.contains(&"power-budget".to_string()),
        "{:#?}",
        r.findings
    );
}

// ---------------------------------------------------------------- floor load

#[test]
fn floor_load_of_a_heavy_safe() {
    let safe = cube(
        "Safe",
        [0.5, 0.35, 0.5],
        [0.5, 0.7, 0.5],
        "\"provis:mass-kg=400\"",
    );
    let s = room(&safe);
    let r = check(&s, &rules("[floor-load]\nlimit_kg_m2 = 500"));
    let f = findings(&r, "floor-load");
    assert_eq!(f.len(), 1, "{:#?}", r.findings);
    assert_eq!(f[0].objects, ["Safe", "Floor"]);
    assert!((f[0].value - 1600.0).abs() < 0.1, "{}", f[0].value);
    assert_eq!(f[0].unit, "kg/m²");
    // The same safe is within 2000 kg/m².
    let r = check(&s, &rules("[floor-load]\nlimit_kg_m2 = 2000"));
    assert!(r.passed.contains(&"floor-load".to_string()));
}

#[test]
fn floor_load_spreads_over_the_whole_footprint_and_only_on_floors() {
    // The desk: 35 kg over its 1.4 × 0.7 hull (legs included) = 35.7 kg/m².
    let s = room(DESK);
    let r = check(&s, &rules("[floor-load]\nlimit_kg_m2 = 35"));
    let f = findings(&r, "floor-load");
    assert_eq!(f.len(), 1);
    assert!((f[0].value - 35.0 / 0.98).abs() < 0.05, "{}", f[0].value);
    // A heavy box on the desk loads the desk, not the floor; a floating one nothing.
    let on_desk = cube(
        "Box",
        [1.5, 0.85, 1.5],
        [0.2, 0.2, 0.2],
        "\"provis:mass-kg=100\"",
    );
    let floating = cube(
        "Cloud",
        [3.0, 1.5, 2.0],
        [0.2, 0.2, 0.2],
        "\"provis:mass-kg=100\"",
    );
    let r = check(
        &room(&format!("{DESK}{on_desk}{floating}")),
        &rules("[floor-load]\nlimit_kg_m2 = 100"),
    );
    assert!(findings(&r, "floor-load").is_empty(), "{:#?}", r.findings);
}

#[test]
fn hull_areas() {
    let square = [Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y, Vec2::splat(0.5)];
    assert!((hull_area(&square) - 1.0).abs() < 1e-9);
    let circle: Vec<Vec2> = (0..64)
        .map(|k| {
            let a = k as f32 / 64.0 * std::f32::consts::TAU;
            Vec2::new(a.cos(), a.sin()) * 0.5
        })
        .collect();
    let polygon_64 = 0.5 * 64.0 * 0.25 * (std::f64::consts::TAU / 64.0).sin();
    assert!((hull_area(&circle) - polygon_64).abs() < 1e-5);
    assert_eq!(hull_area(&[Vec2::ZERO, Vec2::X, 2.0 * Vec2::X]), 0.0);
}

// ---------------------------------------------------------------- rules files

#[test]
fn rules_default_when_absent_and_refuse_unknown_keys() {
    let r = rules("");
    assert_eq!(r, Rules::default());
    assert_eq!(r.collision.depth_mm, 5.0);
    assert_eq!(r.floor_load.limit_kg_m2, 306.0);
    let e = Rules::from_toml("[floor-load]\nlimit_kg_m2 = 300\nlimit_w = 3\n").unwrap_err();
    assert_eq!(e.location, Some((3, 1)), "{e}");
    assert!(e.message.contains("limit_w"), "{e}");
    let e = Rules::from_toml("[collision]\ndepth_mm = -1").unwrap_err();
    assert!(e.message.contains("non-negative"), "{e}");
    let r = rules("[support]\nenabled = false\nseverity = \"error\"");
    assert!(!r.support.enabled);
    let s = room(&cube("Chair", [2.0, 1.0, 1.5], [0.4, 0.4, 0.4], ""));
    let report = check(&s, &r);
    assert!(report.findings.is_empty());
    assert_eq!(
        report
            .skipped
            .iter()
            .map(|s| s.rule.as_str())
            .collect::<Vec<_>>(),
        ["power-budget", "support", "clearance"]
    );
}

#[test]
fn the_report_serialises_as_the_command_line_promises() {
    let s = room(&cube("Chair", [2.0, 1.0, 1.5], [0.4, 0.4, 0.4], ""));
    let v = serde_json::to_value(check(&s, &Rules::default())).unwrap();
    let f = &v["findings"][0];
    for key in [
        "rule", "severity", "objects", "value", "limit", "unit", "message",
    ] {
        assert!(f.get(key).is_some(), "{key} missing in {f}");
    }
    assert_eq!(f["severity"], "warning");
    assert_eq!(v["passed"], serde_json::json!(["floor-load", "collision"]));
}

/// The check room of the examples (every rule broken once) and the office.
fn example(name: &str) -> Scene {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(name);
    let text = std::fs::read_to_string(&path).unwrap();
    let world = vrml97::load_str(name, &text, &Default::default()).unwrap();
    scene::vrml::from_world(&world, None, &Default::default()).unwrap()
}

/// Uniform in [-1, 1).
fn signed(rng: &mut fastrand::Rng) -> f32 {
    rng.f32() * 2.0 - 1.0
}

/// Property: after any sequence of moves (of furniture, of parts of it, of structure; small
/// ones into and out of contact, large ones across the room), the checker that keeps its
/// geometry reports exactly what a check from scratch reports, and it did keep it.
#[test]
fn a_checker_after_random_moves_reports_what_a_full_check_does() {
    let rules = Rules::from_toml("[power-budget]\nlimit_w = 200").unwrap();
    for (file, seed) in [
        ("check-room.wrl", 7u64),
        ("office.wrl", 11),
        ("check-room.wrl", 29),
    ] {
        let mut s = example(file);
        let names: Vec<String> = s
            .objects()
            .filter(|(id, o)| {
                *id != s.root
                    && !o.name.contains('/')
                    && o.source_type == "Transform"
                    && matches!(o.kind, scene::ObjectKind::Group)
            })
            .map(|(_, o)| o.name.clone())
            .collect();
        assert!(names.len() > 4, "{file}: {names:?}");
        let mut checker = Checker::new();
        assert_eq!(
            checker.check(&s, &BTreeMap::new(), &rules),
            check(&s, &rules)
        );
        let mut rng = fastrand::Rng::with_seed(seed);
        let mut findings_seen = 0;
        for step in 0..40 {
            let name = &names[rng.usize(..names.len())];
            let id = s.find(name).unwrap();
            let mut t = s.get(id).unwrap().transform;
            let reach = if rng.u32(..3) == 0 { 1.0 } else { 0.03 };
            t.translation +=
                glam::Vec3::new(signed(&mut rng), signed(&mut rng), signed(&mut rng)) * reach;
            if rng.u32(..4) == 0 {
                t.rotation = glam::Quat::from_rotation_y(signed(&mut rng) * 3.0) * t.rotation;
            }
            s.apply(&[scene::Modification::SetTransform {
                object: name.clone(),
                transform: t,
            }])
            .unwrap();
            let m = checker.model.as_mut().unwrap();
            assert!(
                m.update(&s, &BTreeMap::new(), 0.005),
                "{file} step {step}: kept"
            );
            let full = check(&s, &rules);
            let kept = checker.check(&s, &BTreeMap::new(), &rules);
            assert_eq!(kept, full, "{file} step {step}: moved {name} to {t:?}");
            findings_seen += full.findings.len();
        }
        assert!(findings_seen > 0, "{file}: the moves broke some rule");
    }
}

/// Adding or removing an object is not a move: the checker builds anew (and still agrees).
#[test]
fn a_checker_builds_anew_when_objects_come_or_go() {
    let rules = Rules::default();
    let mut s = room(DESK);
    let mut checker = Checker::new();
    checker.check(&s, &BTreeMap::new(), &rules);
    let text = format!(
        "#VRML V2.0 utf8\n{}",
        cube(
            "Lamp",
            [5.0, 1.0, 1.0],
            [0.2, 0.2, 0.2],
            "\"provis:power-w=60\""
        )
    );
    let world = vrml97::load_str("lamp.wrl", &text, &Default::default()).unwrap();
    let fragment = scene::vrml::from_world(&world, None, &Default::default()).unwrap();
    s.apply(&[scene::Modification::AddSubtree {
        parent: s.get(s.root).unwrap().name.clone(),
        subtree: Box::new(fragment),
    }])
    .unwrap();
    let r = built_anew(&mut checker, &s, &rules);
    assert_eq!(r.of_rule("support").next().unwrap().objects, ["Lamp"]);
    s.apply(&[scene::Modification::Remove {
        object: "Lamp".into(),
    }])
    .unwrap();
    built_anew(&mut checker, &s, &rules);
}

/// Checks `s` with `checker`, which cannot reuse its model: the report of a full check.
fn built_anew(checker: &mut Checker, s: &Scene, rules: &Rules) -> Report {
    let kept = checker.model.as_mut().unwrap();
    assert!(!kept.update(s, &BTreeMap::new(), 0.005), "not a move");
    let r = checker.check(s, &BTreeMap::new(), rules);
    assert_eq!(r, check(s, rules));
    r
}

#[test]
fn a_checker_follows_new_figures_of_a_component() {
    // A 400 kg safe on 0.25 m² (1600 kg/m² of 2000), then declared 600 kg (2400 kg/m²):
    // the kept model must read the new mass, as a check from scratch does.
    let safe = cube(
        "Safe",
        [0.5, 0.35, 0.5],
        [0.5, 0.7, 0.5],
        "\"provis:mass-kg=400\"",
    );
    let mut s = room(&safe);
    let rules = rules("[floor-load]\nlimit_kg_m2 = 2000");
    let mut checker = Checker::new();
    assert!(checker
        .check(&s, &BTreeMap::new(), &rules)
        .passed
        .contains(&"floor-load".to_string()));
    let mut heavier = s
        .get(s.find("Safe").unwrap())
        .unwrap()
        .component
        .clone()
        .unwrap();
    heavier.mass_kg = Some(600.0);
    s.apply(&[scene::Modification::SetComponent {
        object: "Safe".into(),
        component: heavier,
    }])
    .unwrap();
    let kept = checker.check(&s, &BTreeMap::new(), &rules);
    assert_eq!(kept, check(&s, &rules));
    let f = findings(&kept, "floor-load");
    assert_eq!(f.len(), 1, "{:#?}", kept.findings);
    assert!((f[0].value - 2400.0).abs() < 0.1, "{}", f[0].value);
    // Figures on a plain box make it an instance: the items change, the model is made anew.
    let mut s = room(&cube("Crate", [2.0, 0.25, 1.5], [0.5, 0.5, 0.5], ""));
    checker.check(&s, &BTreeMap::new(), &rules);
    s.apply(&[scene::Modification::SetComponent {
        object: "Crate".into(),
        component: scene::Component {
            mass_kg: Some(900.0),
            ..Default::default()
        },
    }])
    .unwrap();
    let r = built_anew(&mut checker, &s, &rules);
    assert_eq!(findings(&r, "floor-load")[0].objects, ["Crate", "Floor"]);
}
