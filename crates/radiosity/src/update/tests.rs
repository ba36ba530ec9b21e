use crate::test_scenes::panel_room;
use crate::{Input, Settings, Solver};

#[test]
fn a_rigid_motion_is_found_and_a_reshaping_is_not() {
    use super::Rigid;
    use glam::{Mat3, Vec3};
    let old = [
        vec![
            Vec3::new(1.0, 2.0, 0.0),
            Vec3::new(1.5, 2.0, 0.0),
            Vec3::new(1.5, 2.4, 0.0),
        ],
        vec![
            Vec3::new(1.0, 2.0, 0.8),
            Vec3::new(1.2, 2.3, 0.9),
            Vec3::new(1.1, 2.1, 0.3),
        ],
    ];
    let (r, t) = (Mat3::from_rotation_z(0.4), Vec3::new(0.3, -0.2, 0.0));
    let new: Vec<Vec<Vec3>> = old
        .iter()
        .map(|p| p.iter().map(|&v| r * v + t).collect())
        .collect();
    let pairs = || {
        old.iter()
            .zip(&new)
            .map(|(a, b)| (a.as_slice(), b.as_slice()))
    };
    let m = Rigid::of(pairs()).expect("a turn and a shift are rigid");
    assert!(m.turns());
    for v in old.iter().flatten() {
        assert!((m.r * *v + m.t - (r * *v + t)).length() < 1e-5);
    }
    // One polygon shifted twice as far as the other: torn apart, not rigid.
    let torn: Vec<Vec<Vec3>> = old
        .iter()
        .enumerate()
        .map(|(k, p)| p.iter().map(|&v| v + t * (1 + k) as f32).collect())
        .collect();
    assert!(Rigid::of(
        old.iter()
            .zip(&torn)
            .map(|(a, b)| (a.as_slice(), b.as_slice()))
    )
    .is_none());
    // A pure shift does not turn.
    let shifted: Vec<Vec<Vec3>> = old
        .iter()
        .map(|p| p.iter().map(|&v| v + t).collect())
        .collect();
    let m = Rigid::of(
        old.iter()
            .zip(&shifted)
            .map(|(a, b)| (a.as_slice(), b.as_slice())),
    )
    .unwrap();
    assert!(!m.turns());
}

/// `count_sides` (prefix sums over the packed side order) counts what a walk of the
/// cluster tree down to its side roots counts, for every cluster.
#[test]
fn side_counts_match_a_walk_of_the_cluster_tree() {
    use crate::cluster::ClusterId;
    use crate::link::Node;
    let s = Solver::new(
        &crate::test_scenes::cluttered_panel_room(0.0, 0.0),
        Settings::default(),
    )
    .unwrap();
    let n = s.sides.len();
    eprintln!("{} clusters, {n} sides", s.clusters.clusters.len());
    assert!(s.clusters.clusters.len() > 3 && n > 10);
    let walk = |c: ClusterId, flag: &[bool]| {
        let mut stack = vec![Node::Cluster(c)];
        let mut count = 0;
        while let Some(x) = stack.pop() {
            match x {
                Node::Cluster(k) => stack.extend_from_slice(s.clusters.children_of(k)),
                Node::Element(e) => count += flag[s.elements.get(e).side as usize] as u32,
            }
        }
        count
    };
    for flag in [
        vec![true; n],
        (0..n).map(|k| k % 3 == 1).collect::<Vec<_>>(),
        (0..n).map(|k| k == n - 1).collect(),
    ] {
        let counts = s.count_sides(&flag);
        for c in 0..s.clusters.clusters.len() {
            assert_eq!(counts[c], walk(ClusterId(c as u32), &flag), "cluster {c}");
        }
    }
}

/// The cluttered panel room with its lamp moved by `dx`.
fn lamp_at(dx: f32) -> Input {
    crate::test_scenes::cluttered_panel_room(0.0, dx)
}

/// The room with its lamp in place, solved.
fn solved_lamp_room() -> Solver {
    let mut s = Solver::new(&lamp_at(0.0), Settings::default()).unwrap();
    s.solve();
    s
}

/// The area-weighted mean and the largest relative difference of the elements'
/// radiosity (summed over channels) between two solvers of the same elements, `b`
/// the reference.
fn radiosity_difference(a: &Solver, b: &Solver) -> (f32, f32) {
    let (mut worst, mut sum, mut total) = (0.0f32, 0.0f32, 0.0f32);
    for (ea, eb) in a.elements.elements.iter().zip(&b.elements.elements) {
        let (x, y) = (ea.b.iter().sum::<f32>(), eb.b.iter().sum::<f32>());
        worst = worst.max((x - y).abs() / y.max(1.0));
        sum += (x - y).abs() * ea.polygon.area;
        total += y * ea.polygon.area;
    }
    (sum / total, worst)
}

/// The first updated solution after a luminaire moved corrects the cached deposits
/// of the clusters it lights by the difference of their changed links
/// (`gather_and_push_pull_local`): the radiosity it gives is that of gathering those
/// clusters' links afresh, within the second-order change of the other sources.
#[test]
fn corrected_cluster_deposits_match_a_fresh_gather() {
    let (mut a, mut b) = (solved_lamp_room(), solved_lamp_room());
    // Gathered (not by differences, `crate::delta`), with corrections or without.
    use crate::delta::GATHERED_FIRST_UPDATE;
    use crate::pushpull::EXACT_FIRST_UPDATE;
    GATHERED_FIRST_UPDATE.with(|e| e.set(true));
    let ra = a.update(&lamp_at(0.3)).unwrap();
    EXACT_FIRST_UPDATE.with(|e| e.set(true));
    let rb = b.update(&lamp_at(0.3)).unwrap();
    EXACT_FIRST_UPDATE.with(|e| e.set(false));
    GATHERED_FIRST_UPDATE.with(|e| e.set(false));
    assert!(ra.clusters_corrected > 0, "{ra:?}");
    assert_eq!(rb.clusters_corrected, 0, "{rb:?}");
    assert_eq!(ra.sides_updated, rb.sides_updated);
    let (mean, worst) = radiosity_difference(&a, &b);
    assert!(mean < 1e-5, "mean relative difference {mean}");
    assert!(worst < 5e-3, "largest relative difference {worst}");
    // The light did move: the first updated solution differs from the one before.
    let (moved, _) = radiosity_difference(&a, &solved_lamp_room());
    assert!(moved > 30.0 * mean, "{moved} vs {mean}");
}

/// The first updated solution by differences (`crate::delta`: the changed links'
/// new minus old gathers added to their receivers' irradiance) gives the radiosity
/// of gathering the sides they reach afresh, within the second-order change of the
/// other sources — after a luminaire moved, and again after a second move with no
/// iteration between (the irradiance stays the sum of the links' gathers).
#[test]
fn differences_match_a_fresh_gather() {
    let compare = radiosity_difference;
    let (mut a, mut b) = (solved_lamp_room(), solved_lamp_room());
    use crate::pushpull::EXACT_FIRST_UPDATE;
    for (step, dx) in [0.3, 0.5].into_iter().enumerate() {
        let ra = a.update(&lamp_at(dx)).unwrap();
        EXACT_FIRST_UPDATE.with(|e| e.set(true));
        let rb = b.update(&lamp_at(dx)).unwrap();
        EXACT_FIRST_UPDATE.with(|e| e.set(false));
        assert!(ra.links_by_differences > 0, "step {step}: {ra:?}");
        assert_eq!(rb.links_by_differences, 0, "step {step}: {rb:?}");
        assert_eq!(ra.sides_updated, rb.sides_updated);
        let (mean, worst) = compare(&a, &b);
        assert!(mean < 1e-5, "step {step}: mean relative difference {mean}");
        assert!(
            worst < 2e-3,
            "step {step}: largest relative difference {worst}"
        );
        // The light did move: the first updated solution differs from the one before.
        let (moved, _) = compare(&a, &solved_lamp_room());
        assert!(moved > 30.0 * mean, "step {step}: {moved} vs {mean}");
    }
    // An iteration after them gathers everything again.
    a.iterate();
    b.iterate();
    let (mean, _) = compare(&a, &b);
    assert!(mean < 1e-4, "after an iteration: {mean}");
}

#[test]
fn the_pair_audit_sees_light_counted_twice_or_lost() {
    let mut s = Solver::new(&panel_room(0.0), Settings::default()).unwrap();
    s.solve();
    let clean = s.audit_pairs();
    assert!(
        clean.pairs > 100 && clean.doubled == 0 && clean.missing == 0,
        "{clean:?}"
    );
    // A link given twice doubles its pairs; a link taken away loses them.
    let i = (0..s.links.len())
        .find(|&i| s.links[i].is_element_link())
        .unwrap();
    let link = s.links[i];
    s.links.push(link);
    assert!(s.audit_pairs().doubled > 0);
    s.links.pop();
    s.links.remove(i);
    let lost = s.audit_pairs();
    assert!(lost.missing > 0 && lost.doubled == 0, "{lost:?}");
}
