//! The lighting entity on a stepped bus: solves, moves, removals and additions, coarse to
//! fine, change detection, view importance, point and surfaces queries.

use std::collections::{BTreeMap, HashMap};
use std::sync::Arc;
use std::time::Duration;

use radiosity::Image;
use scene::Scene;
use viper::{EntityKind, Sensors, StimulusKind};

use super::entity::{changed, settle_blocks};
use super::*;

/// The view importance of the users' poses, as the entity computes it.
fn view_importance(scene: &Scene, views: &BTreeMap<String, viper::Pose>) -> Vec<f32> {
    let cameras: Vec<radiosity::Camera> = views.values().map(camera).collect();
    radiosity::view_importance(&radiosity::from_scene(scene), &cameras)
}

fn office() -> Scene {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/office.wrl");
    scene::load(&path).expect("the office example loads")
}

fn coarse() -> LightingConfig {
    let mut c = LightingConfig::default();
    c.settings.accuracy = 1e-2;
    c
}

/// An in-process bus with a probe that senses textures and reports.
fn probed_bus() -> (Bus, Port) {
    let bus = Bus::in_process();
    let port = bus
        .port(
            "probe",
            EntityKind::InvisibleService,
            Sensors::of(&[StimulusKind::Texture, StimulusKind::Report]),
        )
        .unwrap();
    (bus, port)
}

/// Steps the bus until the entity reports a final state for `revision`; returns the
/// texture stimuli and statuses seen on the way.
fn run(bus: &mut Bus, port: &Port, revision: u64) -> (Vec<(String, u64)>, Vec<LightingStatus>) {
    let (mut textures, mut statuses) = (Vec::new(), Vec::new());
    for _ in 0..10_000 {
        bus.step();
        while let Some(e) = port.try_recv() {
            match &e.stimulus {
                Stimulus::Texture { name, version } => textures.push((name.clone(), *version)),
                Stimulus::Report(Report::Lighting(s)) => {
                    let s = s.clone();
                    let done = s.scene_revision == revision
                        && !matches!(s.state, LightingState::Converging | LightingState::Budget);
                    statuses.push(s);
                    if done {
                        return (textures, statuses);
                    }
                }
                _ => {}
            }
        }
    }
    panic!("no final status for revision {revision}: {statuses:?}");
}

/// Records the versions the texture stimuli announced, checking that each is the store's
/// latest.
fn announce(store: &TextureStore, textures: &[(String, u64)], latest: &mut BTreeMap<String, u64>) {
    for (name, version) in textures {
        latest.insert(name.clone(), *version);
    }
    for (name, version) in latest.iter() {
        let stored = store.latest(name).expect("an announced texture is stored");
        assert_eq!(stored.version, *version, "{name}");
    }
}

/// The first status of `revision` is the update's own first solution, published before
/// any iteration.
fn assert_first_is_the_update(statuses: &[LightingStatus], revision: u64, what: &str) {
    let first = statuses
        .iter()
        .find(|s| s.scene_revision == revision)
        .unwrap();
    assert_eq!(
        (first.state, first.iterations),
        (LightingState::Budget, 0),
        "{what}: {statuses:?}"
    );
}

#[test]
fn solves_on_start_then_re_solves_a_move_and_bumps_only_changed_atlases() {
    let scene = office();
    let store = Arc::new(TextureStore::new());
    let (mut bus, port) = probed_bus();
    let lamp = scene.find("DeskLamp").unwrap();
    let mut transform = scene.get(lamp).unwrap().transform;
    let mut moved = scene.clone();
    bus.add(LightingEntity::new(scene, coarse(), store.clone()))
        .unwrap();

    let (first, statuses) = run(&mut bus, &port, 0);
    let last = statuses.last().unwrap();
    assert_eq!(last.state, LightingState::Converged, "{statuses:?}");
    assert_eq!(statuses[0].state, LightingState::Converging);
    let objects = moved
        .world_polygons()
        .iter()
        .map(|p| p.object)
        .collect::<std::collections::BTreeSet<_>>();
    let named: std::collections::BTreeSet<_> = first.iter().map(|(n, _)| n.clone()).collect();
    assert_eq!(
        named.len(),
        objects.len(),
        "one texture per object with polygons"
    );
    let mut latest = BTreeMap::new();
    announce(&store, &first, &mut latest);
    assert_eq!(latest.len(), objects.len());
    let layout = store.layout();
    let sides: usize = moved
        .world_polygons()
        .iter()
        .map(|p| 1 + p.two_sided as usize)
        .sum();
    let laid: usize = layout.values().map(HashMap::len).sum();
    assert_eq!(laid, sides, "every side has texture coordinates");

    // Move the lamp as the session would: the batch and the revision it leads to.
    transform.translation.x -= 0.6;
    let batch = vec![scene::Modification::SetTransform {
        object: "DeskLamp".into(),
        transform,
    }];
    moved.apply(&batch).unwrap();
    port.emit(Stimulus::Shape(ShapeStimulus::Modifications {
        revision: moved.revision,
        batch,
    }))
    .unwrap();
    let before = latest.clone();
    let (bumped, statuses) = run(&mut bus, &port, moved.revision);
    assert_eq!(statuses.last().unwrap().state, LightingState::Converged);
    // Incremental: the first status of the move is the update's own first solution.
    assert_first_is_the_update(&statuses, moved.revision, "moved");
    announce(&store, &bumped, &mut latest);
    let after = latest.clone();
    let desk = "Desk1/Top/Shape1";
    assert!(
        after[desk] > before[desk],
        "the desk under the lamp changed"
    );
    assert!(bumped.iter().all(|(n, v)| after[n] >= *v && *v > before[n]));
    let unchanged = after.iter().filter(|(n, v)| before[*n] == **v).count();
    eprintln!(
        "{} of {} textures unchanged after the lamp move",
        unchanged,
        after.len()
    );
    assert!(unchanged > 0, "far objects keep their version");
    // Versions name what the store holds.
    for (name, version) in &after {
        let image = store
            .get(name, *version)
            .expect("the announced version is kept");
        assert!(image
            .texels
            .iter()
            .all(|t| t.iter().all(|x| x.is_finite() && *x >= 0.0)));
    }
    assert!(store.get(desk, 999).is_none());

    // A batch that does not apply: a failed status, nothing else changes.
    let bad = vec![scene::Modification::Remove {
        object: "NoSuchObject".into(),
    }];
    port.emit(Stimulus::Shape(ShapeStimulus::Modifications {
        revision: moved.revision + 1,
        batch: bad,
    }))
    .unwrap();
    let (none, statuses) = run(&mut bus, &port, moved.revision);
    assert!(none.is_empty());
    let s = statuses.last().unwrap();
    assert_eq!(s.state, LightingState::Failed);
    assert!(
        s.message.as_deref().unwrap_or("").contains("cannot apply"),
        "{s:?}"
    );
    announce(&store, &none, &mut latest);
    assert_eq!(latest, after);
}

/// Objects removed and added are updates of the entity's solver: the
/// first status of each change is the update's own first solution, before any
/// iteration, as for a move; the removed object's shapes leave the texture layout
/// and the added one's join it.
#[test]
fn removals_and_additions_are_updates() {
    let scene = office();
    let store = Arc::new(TextureStore::new());
    let (mut bus, port) = probed_bus();
    let mut next = scene.clone();
    bus.add(LightingEntity::new(scene, coarse(), store.clone()))
        .unwrap();
    run(&mut bus, &port, 0);
    let laid = |store: &TextureStore, prefix: &str| {
        store
            .layout()
            .keys()
            .filter(|k| k.starts_with(prefix))
            .count()
    };
    assert!(laid(&store, "Cabinet") > 0);
    let crate_tree = "#VRML V2.0 utf8\nDEF Crate Transform { translation 2.0 0.25 2.0 \
        children [ Shape { appearance Appearance { material Material { diffuseColor \
        0.5 0.5 0.5 } } geometry Box { size 0.5 0.5 0.5 } } ] }\n";
    for (what, batch) in [
        (
            "removed",
            vec![scene::Modification::Remove {
                object: "Cabinet".into(),
            }],
        ),
        (
            "added",
            scene::modification_tree::parse(&next, std::path::Path::new("crate.wrl"), crate_tree)
                .unwrap(),
        ),
    ] {
        next.apply(&batch).unwrap();
        port.emit(Stimulus::Shape(ShapeStimulus::Modifications {
            revision: next.revision,
            batch,
        }))
        .unwrap();
        let (_, statuses) = run(&mut bus, &port, next.revision);
        assert_eq!(
            statuses.last().unwrap().state,
            LightingState::Converged,
            "{what}"
        );
        assert_first_is_the_update(&statuses, next.revision, what);
    }
    assert_eq!(laid(&store, "Cabinet"), 0);
    assert!(laid(&store, "Crate") > 0);
}

#[test]
fn view_importance_marks_what_a_camera_sees() {
    let scene = office();
    let polygons = scene.world_polygons();
    let none = view_importance(&scene, &BTreeMap::new());
    assert!(none.iter().all(|&w| w == 0.0));
    // Standing in the room at eye height, looking down −Z, then turned around.
    let mut views = BTreeMap::new();
    let pose = |yaw: f32| viper::Pose {
        position: [3.0, 1.6, 2.5],
        orientation: glam::Quat::from_rotation_y(yaw).to_array(),
    };
    views.insert("user#1".to_string(), pose(0.0));
    let ahead = view_importance(&scene, &views);
    views.insert("user#1".to_string(), pose(std::f32::consts::PI));
    let behind = view_importance(&scene, &views);
    assert_eq!(ahead.len(), polygons.len());
    let count = |w: &[f32]| w.iter().filter(|&&x| x == 1.0).count();
    assert!(
        count(&ahead) > 0 && count(&ahead) < polygons.len(),
        "{}",
        count(&ahead)
    );
    assert!(count(&behind) > 0 && count(&behind) < polygons.len());
    // What is seen ahead faces the camera and lies in front of it.
    for (p, w) in polygons.iter().zip(&ahead) {
        let c = p.vertices[..p.len as usize]
            .iter()
            .copied()
            .sum::<glam::Vec3>()
            / p.len as f32;
        if *w == 1.0 {
            assert!(c.z < 2.5, "in front (−Z): {c}");
        }
    }
    // Two opposite views (cones of ±60°) share no surface: the orientation counts.
    let both = ahead
        .iter()
        .zip(&behind)
        .filter(|(a, b)| **a == 1.0 && **b == 1.0)
        .count();
    assert_eq!(both, 0);
}

#[test]
fn coarse_to_fine_publishes_a_coarse_solution_first() {
    let mut config = coarse();
    config.preview_accuracy = Some(5e-2);
    config.budget = Duration::from_secs(3600); // only the stages publish
    config.progress = Duration::from_secs(3600); // and report
    let store = Arc::new(TextureStore::new());
    let (mut bus, port) = probed_bus();
    bus.add(LightingEntity::new(office(), config, store.clone()))
        .unwrap();
    let (textures, statuses) = run(&mut bus, &port, 0);
    let states: Vec<LightingState> = statuses.iter().map(|s| s.state).collect();
    assert_eq!(
        states,
        [
            LightingState::Converging,
            LightingState::Budget,
            LightingState::Converged
        ]
    );
    let (coarse, fine) = (&statuses[1], &statuses[2]);
    assert!(fine.elements > coarse.elements, "{coarse:?} {fine:?}");
    assert!(fine.iterations > coarse.iterations, "iterations add up");
    assert!(fine.seconds >= coarse.seconds, "timed from the change");
    // Every object got a version from the coarse stage; most change again.
    assert!(textures.iter().any(|(_, v)| *v == 2));
    assert!(textures.iter().all(|(_, v)| *v <= 2));
}

#[test]
fn a_long_solve_reports_its_progress_between_publications() {
    let mut config = coarse();
    config.preview_accuracy = None;
    config.budget = Duration::from_secs(3600); // only the end publishes
    config.progress = Duration::ZERO; // a progress status after every iteration
    let store = Arc::new(TextureStore::new());
    let (mut bus, port) = probed_bus();
    bus.add(LightingEntity::new(office(), config, store.clone()))
        .unwrap();
    let (textures, statuses) = run(&mut bus, &port, 0);
    let (last, progress) = statuses.split_last().unwrap();
    assert_eq!(last.state, LightingState::Converged, "{statuses:?}");
    // The start, then one progress status per iteration but the last, its figures this
    // solve's: iterations counting up, elements and time growing.
    assert_eq!(progress[0].iterations, 0, "{statuses:?}");
    let progress = &progress[1..];
    assert_eq!(progress.len(), last.iterations - 1, "{statuses:?}");
    for (k, s) in progress.iter().enumerate() {
        assert_eq!(s.state, LightingState::Converging, "{s:?}");
        assert_eq!(s.iterations, k + 1, "{s:?}");
        assert!(s.elements > 0 && s.residual.is_some(), "{s:?}");
        assert!(s.elements <= last.elements && s.seconds <= last.seconds);
    }
    // Textures come with the end only: one version of each.
    assert!(!textures.is_empty() && textures.iter().all(|(_, v)| *v == 1));
}

#[test]
fn change_threshold_is_relative_to_the_brightest_texel() {
    let a = Image {
        width: 2,
        height: 1,
        texels: vec![[100.0; 3], [1.0; 3]],
    };
    let mut b = a.clone();
    b.texels[1][0] = 1.1; // 0.1 lm/m² on a 100 lm/m² atlas: 0.1 %
    assert!(!changed(&a, &b, 2e-3));
    b.texels[1][0] = 1.5; // 0.5 %
    assert!(changed(&a, &b, 2e-3));
    let c = Image {
        width: 1,
        height: 2,
        texels: a.texels.clone(),
    };
    assert!(changed(&a, &c, 2e-3), "a new size is a change");
    assert!(!changed(&a, &a, 0.0));
}

#[test]
fn settled_blocks_keep_what_did_not_change_beyond_the_threshold() {
    // 40 × 20: blocks of 16 × 16, cut at the border; 100 lm/m² at its brightest.
    let old = Image {
        width: 40,
        height: 20,
        texels: (0..800)
            .map(|i| [1.0 + (i % 7) as f32, 2.0, 100.0])
            .collect(),
    };
    let mut new = old.clone();
    // Everywhere a little (0.2 % of the peak), one texel of the block at (16, 0) a lot
    // (1 %), and one of the cut block at (32, 16) too.
    for t in &mut new.texels {
        t[0] += 0.2;
    }
    new.texels[5 * 40 + 20][1] += 1.0;
    new.texels[18 * 40 + 33][1] += 1.0;
    let settled = settle_blocks(&old, new.clone(), 5e-3);
    for y in 0..20 {
        for x in 0..40 {
            let moved = ((16..32).contains(&x) && y < 16) || (x >= 32 && y >= 16);
            let from = if moved { &new } else { &old };
            assert_eq!(
                settled.texels[y * 40 + x],
                from.texels[y * 40 + x],
                "({x}, {y})"
            );
        }
    }
    // Other sizes: the new image as it is.
    let wide = Image {
        width: 800,
        height: 1,
        texels: new.texels.clone(),
    };
    assert_eq!(settle_blocks(&old, wide.clone(), 5e-3), wide);
}

/// Supervision: a panic while lighting a revision becomes a `failed` status for that
/// revision, the entity (and its thread) lives on, and the next change is lit.
#[test]
fn a_panic_fails_its_revision_and_the_next_change_is_lit() {
    let scene = office();
    let store = Arc::new(TextureStore::new());
    let (mut bus, port) = probed_bus();
    let lamp = scene.find("DeskLamp").unwrap();
    let mut transform = scene.get(lamp).unwrap().transform;
    let mut next = scene.clone();
    let mut entity = LightingEntity::new(scene, coarse(), store.clone());
    entity.panic_on_revision = Some(1);
    bus.add(entity).unwrap();
    run(&mut bus, &port, 0);
    let mut change = |next: &mut Scene, dx: f32| {
        transform.translation.x += dx;
        let batch = vec![scene::Modification::SetTransform {
            object: "DeskLamp".into(),
            transform,
        }];
        next.apply(&batch).unwrap();
        port.emit(Stimulus::Shape(ShapeStimulus::Modifications {
            revision: next.revision,
            batch,
        }))
        .unwrap();
        next.revision
    };
    let failing = change(&mut next, -0.3);
    assert_eq!(failing, 1);
    let (_, statuses) = run(&mut bus, &port, failing);
    let last = statuses.last().unwrap();
    assert_eq!(last.state, LightingState::Failed, "{statuses:?}");
    assert_eq!(last.scene_revision, failing);
    assert!(
        last.message
            .as_deref()
            .is_some_and(|m| m.contains("fault injected")),
        "{last:?}"
    );
    let lit = change(&mut next, -0.3);
    let (textures, statuses) = run(&mut bus, &port, lit);
    assert_eq!(
        statuses.last().unwrap().state,
        LightingState::Converged,
        "{statuses:?}"
    );
    assert!(!textures.is_empty(), "the next change publishes textures");
}

/// The answer to an illuminance query `n` at `point` facing up, stepping the bus until it
/// comes.
fn ask(bus: &mut Bus, port: &Port, n: u64, point: [f64; 3]) -> IlluminanceAnswer {
    let q = IlluminanceQuery::checked(n, point, [0.0, 1.0, 0.0]).expect("a valid query");
    port.emit(Stimulus::Order(BusOrder::Illuminance(q)))
        .unwrap();
    for _ in 0..10_000 {
        bus.step();
        while let Some(e) = port.try_recv() {
            if let Stimulus::Report(Report::Illuminance(a)) = &e.stimulus {
                if a.query == n {
                    return a.clone();
                }
            }
        }
    }
    panic!("no answer to query {n}");
}

/// Illuminance queries on the bus: answered from the live solution as a fresh solve of the
/// same scene answers, from the changed scene when a change waits, and with the reason when
/// the scene's lighting failed.
#[test]
fn point_queries_are_answered_from_the_live_solution() {
    let scene = office();
    let store = Arc::new(TextureStore::new());
    let (mut bus, port) = probed_bus();
    let lamp = scene.find("DeskLamp").unwrap();
    let mut transform = scene.get(lamp).unwrap().transform;
    let mut next = scene.clone();
    let mut entity = LightingEntity::new(scene.clone(), coarse(), store);
    entity.panic_on_revision = Some(2);
    bus.add(entity).unwrap();
    run(&mut bus, &port, 0);

    // On the carpet, between the ceiling panels.
    let floor = [3.2, 0.0, 2.5];
    let answer = ask(&mut bus, &port, 1, floor);
    let lit = answer.result.expect("the office is lit");
    assert_eq!(lit.scene_revision, 0);
    assert_eq!(lit.object.as_deref(), Some("Floor"));
    let mut fresh = radiosity::Solver::new(&radiosity::from_scene(&scene), coarse().settings)
        .expect("a solver");
    fresh.run(&radiosity::Until::converged(), |_, _| {
        std::ops::ControlFlow::Continue(())
    });
    let (x, n) = (glam::Vec3::new(3.2, 0.0, 2.5), glam::Vec3::Y);
    let expected = query::point_lighting(&fresh, 0, x, n, query::surface_at(&scene, x, n));
    assert!(
        (lit.lux - expected.lux).abs() <= 0.01 * expected.lux,
        "{lit:?} against {expected:?}"
    );
    let l = lit.luminance.expect("on the carpet");
    assert!(
        (l - expected.luminance.unwrap()).abs() <= 0.01 * l,
        "{lit:?}"
    );

    // A change waiting: the query lights the changed scene.
    let mut change = |next: &mut Scene, dx: f32| {
        transform.translation.x += dx;
        let batch = vec![scene::Modification::SetTransform {
            object: "DeskLamp".into(),
            transform,
        }];
        next.apply(&batch).unwrap();
        port.emit(Stimulus::Shape(ShapeStimulus::Modifications {
            revision: next.revision,
            batch,
        }))
        .unwrap();
        next.revision
    };
    let moved = change(&mut next, 0.4);
    let answer = ask(&mut bus, &port, 2, floor);
    assert_eq!(answer.result.expect("lit").scene_revision, moved);
    run(&mut bus, &port, moved);

    // The lighting of the next revision fails: the query says why.
    let failing = change(&mut next, 0.2);
    run(&mut bus, &port, failing);
    let answer = ask(&mut bus, &port, 3, floor);
    let reason = answer.result.expect_err("no lighting");
    assert!(reason.contains("fault injected"), "{reason}");
}

/// The answer to a surfaces query `n` with `rules`, stepping the bus until it comes.
fn ask_surfaces(bus: &mut Bus, port: &Port, n: u64, rules: &expert::Rules) -> SurfacesAnswer {
    let q = SurfacesQuery {
        query: n,
        rules: Box::new(rules.clone()),
    };
    port.emit(Stimulus::Order(BusOrder::Surfaces(q))).unwrap();
    for _ in 0..10_000 {
        bus.step();
        while let Some(e) = port.try_recv() {
            if let Stimulus::Report(Report::Surfaces(a)) = &e.stimulus {
                if a.query == n {
                    return a.clone();
                }
            }
        }
    }
    panic!("no answer to query {n}");
}

/// Surfaces queries on the bus: measured on the live solution as the report measures them
/// on a fresh solve of the same scene; a task area whose object is gone is invalid, a
/// scene whose lighting failed unavailable, with the reason.
#[test]
fn surfaces_queries_are_measured_on_the_live_solution() {
    let scene = office();
    let store = Arc::new(TextureStore::new());
    let (mut bus, port) = probed_bus();
    let rules = expert::Rules::from_toml(
        "[lighting]\nmaintenance_factor = 0.8\n\
         [[task-area]]\nobject = \"Desk2\"\nem_lux = 500\nu0 = 0.6\ncylindrical_m = 1.2\n",
    )
    .expect("rules");
    let mut entity = LightingEntity::new(scene.clone(), coarse(), store);
    entity.panic_on_revision = Some(1);
    bus.add(entity).unwrap();
    run(&mut bus, &port, 0);

    let answer = ask_surfaces(&mut bus, &port, 1, &rules);
    let measured = answer.result.expect("the office is lit");
    assert_eq!(measured.scene_revision, 0);
    let names: Vec<&str> = measured.surfaces.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["Desk2", "Desk2 cylindrical"]);
    let mut fresh = radiosity::Solver::new(&radiosity::from_scene(&scene), coarse().settings)
        .expect("a solver");
    fresh.run(&radiosity::Until::converged(), |_, _| {
        std::ops::ControlFlow::Continue(())
    });
    let expected =
        crate::report::measure(&scene, &rules, &crate::report::Solved(&fresh)).expect("measured");
    for (s, r) in measured.surfaces.iter().zip(&expected.surfaces) {
        assert_eq!(s.points.len(), r.points.len());
        assert_eq!(s.grid.counts, r.grid.counts);
        for (p, q) in s.points.iter().zip(&r.points) {
            assert_eq!((p.i, p.j), (q.i, q.j));
            assert!(
                (p.lux - q.lux).abs() <= 0.01 * q.lux.max(10.0),
                "{}: {p:?} against {q:?}",
                s.name
            );
        }
        assert!((s.em_lux - r.em_lux).abs() <= 0.01 * r.em_lux, "{}", s.name);
        for line in &s.isolines {
            assert!(line.lux > s.emin_lux && line.lux < s.emax_lux, "{line:?}");
            assert!(!line.segments.is_empty());
        }
    }
    assert!(!measured.surfaces[0].isolines.is_empty());

    // The scene changes (Desk2 removed) and its lighting fails: unavailable, with why.
    let batch = vec![scene::Modification::Remove {
        object: "Desk2".into(),
    }];
    let mut next = scene.clone();
    next.apply(&batch).unwrap();
    port.emit(Stimulus::Shape(ShapeStimulus::Modifications {
        revision: next.revision,
        batch,
    }))
    .unwrap();
    let failing = next.revision;
    run(&mut bus, &port, failing);
    let answer = ask_surfaces(&mut bus, &port, 2, &rules);
    match answer.result {
        Err(SurfacesError::Unavailable(reason)) => {
            assert!(reason.contains("fault injected"), "{reason}")
        }
        other => panic!("{other:?}"),
    }
}
