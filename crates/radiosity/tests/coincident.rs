//! Coincident surfaces (decals, duplicated faces): the hidden part of the lower polygon
//! neither receives nor sends light, so closed scenes keep `B = E/(1 − ρ)` and no
//! receiver sees an area twice (office3's divergence, crates/radiosity/README.md).

use glam::Vec3;
use radiosity::link::Node;
use radiosity::{Settings, Solver};

use crate::util::{box_faces, input, rect};

/// Furnace box with extra polygons lying on its floor (face 0, facing +z inwards):
/// `B = E/(1 − ρ)` on every visible surface; returns the worst relative error over the
/// box's faces other than the floor, the decals, and the floor's visible part.
fn furnace_with(extra: Vec<radiosity::geometry::Polygon>, rho: f32) -> (f32, Solver) {
    let mut faces = box_faces(Vec3::ZERO, Vec3::new(1.0, 2.0, 1.5), true);
    faces.extend(extra);
    let inp = input(&faces, rho, |_| 100.0, |_| 0);
    let mut s = Solver::new(
        &inp,
        Settings {
            tolerance: 1e-6,
            max_iterations: 300,
            ..Settings::default()
        },
    )
    .unwrap();
    s.solve();
    assert!(s.converged(), "{:?}", s.warnings());
    let exact = 100.0 / (1.0 - rho);
    let mut worst = 0.0f32;
    for i in 1..faces.len() {
        let b = s.patch_radiosity(i, false).unwrap()[0];
        worst = worst.max((b - exact).abs() / exact);
    }
    (worst, s)
}

#[test]
fn duplicated_face_is_seen_once() {
    // The floor twice: the copy (later index) lies on top and hides the original.
    let floor = box_faces(Vec3::ZERO, Vec3::new(1.0, 2.0, 1.5), true)[0];
    let (worst, s) = furnace_with(vec![floor], 0.8);
    eprintln!("duplicated floor: worst visible side error {worst:.2e}");
    assert!(worst < 0.005, "{worst}");
    // The hidden original receives nothing: B = E.
    let hidden = s.patch_radiosity(0, false).unwrap()[0];
    assert!((hidden - 100.0).abs() < 0.5, "hidden floor B = {hidden}");
    // It gets no element link at all (every ray from or to it would be blocked), while
    // its copy does.
    let on_side = |side: u32| {
        s.links()
            .iter()
            .flat_map(|l| [l.receiver, l.source])
            .filter(|n| matches!(n, Node::Element(e) if s.elements()[e.0 as usize].side == side))
            .count()
    };
    assert_eq!(on_side(0), 0, "links on the hidden floor");
    assert!(on_side(6) > 0, "links on the floor's copy");
}

#[test]
fn decals_on_a_floor_are_seen_once() {
    // A paper lying on the floor, facing up like it, over exactly one depth-2 cell of
    // the floor's quadtree (so no element is partly hidden).
    let paper = rect(
        Vec3::new(0.25, 0.5, 0.0),
        Vec3::new(0.25, 0.0, 0.0),
        Vec3::new(0.0, 0.5, 0.0),
    );
    let (worst, s) = furnace_with(vec![paper], 0.8);
    eprintln!("decal: worst error over walls, ceiling and decal {worst:.2e}");
    assert!(worst < 0.005, "{worst}");
    // Each of the floor and the paper lists the other as stacked on it.
    assert_eq!(s.coincident_pairs(), 2);
    // The ceiling sees the floor's and the paper's areas once.
    let exact = 100.0 / 0.2;
    let q = s.illuminance(Vec3::new(0.5, 1.0, 1.5), Vec3::NEG_Z)[0];
    assert!((q - exact).abs() / exact < 0.005, "ceiling irradiance {q}");
    // The floor's visible part is exact; its hidden part gets nothing, so its average is
    // weighted by the hidden fraction.
    let floor = s.patch_radiosity(0, false).unwrap()[0];
    let hidden = 0.25 * 0.5 / 2.0;
    let want = hidden * 100.0 + (1.0 - hidden) * exact;
    assert!(
        (floor - want).abs() / want < 0.005,
        "floor {floor} vs {want}"
    );
}

#[test]
fn partly_hidden_elements_converge_with_refinement() {
    // A triangle on the floor cuts across elements: partly hidden elements emit their
    // mean radiosity from their visible part only, a discretisation error that shrinks
    // as the minimum area does.
    let tri = radiosity::geometry::Polygon::new(&[
        Vec3::new(0.3, 1.2, 0.0),
        Vec3::new(0.8, 1.2, 0.0),
        Vec3::new(0.3, 1.7, 0.0),
    ]);
    let (worst, _) = furnace_with(vec![tri], 0.8);
    eprintln!("triangle decal: worst error {worst:.2e}");
    assert!(worst < 0.02, "{worst}");
}

#[test]
fn opposite_faces_and_other_planes_do_not_cover() {
    // A one-sided polygon in the floor's plane facing down (out of the box) hides
    // nothing of the floor, and a paper 5 cm above the floor is not coincident.
    let down = rect(
        Vec3::new(0.2, 0.3, 0.0),
        Vec3::new(0.0, 0.5, 0.0),
        Vec3::new(0.4, 0.0, 0.0),
    );
    assert!(down.normal.z < 0.0);
    let above = rect(
        Vec3::new(0.2, 1.0, 0.05),
        Vec3::new(0.4, 0.0, 0.0),
        Vec3::new(0.0, 0.5, 0.0),
    );
    let mut faces = box_faces(Vec3::ZERO, Vec3::new(1.0, 2.0, 1.5), true);
    let floor = faces[0];
    faces.extend([down, above]);
    let inp = input(&faces, 0.8, |i| if i == 6 { 0.0 } else { 100.0 }, |_| 0);
    let mut s = Solver::new(
        &inp,
        Settings {
            tolerance: 1e-6,
            ..Settings::default()
        },
    )
    .unwrap();
    s.solve();
    // Parallel coplanar pairs are recorded (floor and `down`, both ways), but a ray
    // leaving the floor upwards is never blocked by a coincident polygon facing down.
    assert_eq!(s.coincident_pairs(), 2);
    let probe = floor.centroid();
    let up_blocked = s.illuminance(probe + Vec3::new(0.0, -0.2, 0.01), Vec3::NEG_Z)[0];
    assert!(up_blocked > 0.0);
    // The floor under `down` is lit like the rest of the floor next to it.
    let under = s.radiosity_at(0, false, 0.4, 0.275).unwrap()[0];
    let beside = s.radiosity_at(0, false, 0.8, 0.275).unwrap()[0];
    assert!(
        (under - beside).abs() / beside < 0.02,
        "{under} vs {beside}"
    );
}

/// A closed box lit by a two-sided luminaire hanging 0.8 mm under the ceiling (as in
/// RenderPark's `cornell.mgf`): its back face shines into the gap, and without the
/// stacking rule the ceiling elements around it re-emitted that light into the room.
/// The room must be lit as by a one-sided luminaire.
#[test]
fn luminaire_just_under_the_ceiling_does_not_leak() {
    // The proportions of `cornell.mgf`: a 0.55 m box, a 13 × 10.5 cm lamp.
    let solve = |two_sided: bool| {
        let size = Vec3::splat(0.55);
        let faces = box_faces(Vec3::ZERO, size, true);
        let lamp = rect(
            Vec3::new(0.21, 0.22, 0.55 - 0.0008),
            Vec3::new(0.0, 0.105, 0.0),
            Vec3::new(0.13, 0.0, 0.0),
        );
        assert!(lamp.normal.z < 0.0);
        let mut all = faces.clone();
        all.push(lamp);
        let mut inp = input(
            &all,
            0.7,
            |i| if i == 6 { 1000.0 } else { 0.0 },
            |i| i as u32,
        );
        for p in &mut inp.patches {
            p.two_sided = two_sided;
        }
        let mut s = Solver::new(&inp, Settings::default()).unwrap();
        s.solve();
        assert!(s.converged());
        // Work plane: illuminance at a few points 0.3 m above the floor.
        let mut e = 0.0;
        for (x, y) in [(0.1, 0.1), (0.27, 0.27), (0.4, 0.15), (0.15, 0.45)] {
            e += s.illuminance(Vec3::new(x, y, 0.2), Vec3::Z)[0];
        }
        (e / 4.0, s)
    };
    let (one, _) = solve(false);
    let (two, s) = solve(true);
    eprintln!("work plane: one-sided lamp {one:.2} lx, two-sided {two:.2} lx");
    assert!((two - one).abs() / one < 0.02, "{two} vs {one}");
    // The ceiling's inner face right above the lamp is hidden: it receives nothing.
    let above = s.radiosity_at(1, false, 0.5, 0.5).unwrap()[0];
    let beside = s.radiosity_at(1, false, 0.1, 0.1).unwrap()[0];
    assert!(
        above <= beside,
        "ceiling above the lamp {above} vs beside {beside}"
    );
}

/// A thin two-sided board (faces 1 mm apart): each face is in front of the other's inner
/// face, so only the inner faces are hidden; the outer faces are lit normally.
#[test]
fn thin_two_sided_board_keeps_its_outer_faces() {
    let mut faces = box_faces(Vec3::ZERO, Vec3::new(2.0, 2.0, 2.0), true);
    let top = rect(
        Vec3::new(0.5, 0.5, 1.001),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
    );
    let bottom = rect(
        Vec3::new(0.5, 0.5, 1.0),
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(1.0, 0.0, 0.0),
    );
    faces.push(top);
    faces.push(bottom);
    // The box's ceiling emits.
    let mut inp = input(
        &faces,
        0.5,
        |i| if i == 1 { 1000.0 } else { 0.0 },
        |i| i as u32,
    );
    inp.patches[6].two_sided = true;
    inp.patches[7].two_sided = true;
    let mut s = Solver::new(&inp, Settings::default()).unwrap();
    s.solve();
    let top_out = s.patch_radiosity(6, false).unwrap()[0];
    let top_in = s.patch_radiosity(6, true).unwrap()[0];
    let bottom_out = s.patch_radiosity(7, false).unwrap()[0];
    eprintln!("board: top outer {top_out:.1}, top inner {top_in:.1}, bottom outer {bottom_out:.1}");
    // The top face faces the emitting ceiling 1 m away: B ≈ ρ E F with F of order 0.3.
    assert!(top_out > 50.0, "top face lit: {top_out}");
    assert!(
        bottom_out > 1.0,
        "bottom face lit by the floor: {bottom_out}"
    );
    assert!(top_in < 0.05 * top_out, "inner face hidden: {top_in}");
}
