//! `provis render` end to end (docs/render.md): every pixel of a grey floor under a point
//! light against L = ρ I cos θ / (π d²), a luminous panel seen straight on at L = M / π,
//! the PNG, the scene's viewpoints, and the errors.

use std::path::{Path, PathBuf};

use glam::Vec3;

mod common;
use common::provis;

/// A 4 m × 4 m floor of reflectance 0.5 at y = 0 and a 1000 lm point light 2 m above its
/// centre: the floor cannot see itself, so its light is the point's alone.
const FLOOR: &str = "#VRML V2.0 utf8\n\
    DEF Top Viewpoint { position 0 3 3 orientation 1 0 0 -0.785398 fieldOfView 0.8 description \"From above\" }\n\
    DEF Floor Shape { appearance Appearance { material Material { diffuseColor 0.5 0.5 0.5 } }\n\
      geometry IndexedFaceSet { coord Coordinate { point [ -2 0 2, 2 0 2, 2 0 -2, -2 0 -2 ] }\n\
        coordIndex [ 0 1 2 3 -1 ] } }\n\
    DEF Lamp PointLight { location 0 2 0 intensity 1 }\n";

/// A black luminous 0.5 m × 0.5 m panel (emissiveColor 1) in the plane x = 1.5, facing −X.
const PANEL: &str = "#VRML V2.0 utf8\n\
    DEF Panel Shape { appearance Appearance { material Material { diffuseColor 0 0 0 emissiveColor 1 1 1 } }\n\
      geometry IndexedFaceSet { coord Coordinate { point [ 1.5 1 -0.25, 1.5 1 0.25, 1.5 1.5 0.25, 1.5 1.5 -0.25 ] }\n\
        coordIndex [ 0 1 2 3 -1 ] } }\n";

fn scene_file(tag: &str, text: &str) -> PathBuf {
    let path = common::scratch("render", &format!("{tag}.wrl"));
    std::fs::write(&path, text).unwrap();
    path
}

/// Runs `provis render SCENE ARGS… -o OUT` and expects success.
fn render(scene: &Path, args: &[&str], out: &Path) {
    let mut all = vec!["render", scene.to_str().unwrap()];
    all.extend_from_slice(args);
    all.extend_from_slice(&["-o", out.to_str().unwrap()]);
    let run = provis(&all);
    assert_eq!(
        run.status.code(),
        Some(0),
        "{args:?}: {}",
        String::from_utf8_lossy(&run.stderr)
    );
}

fn read_hdr(path: &Path) -> radiosity::Image {
    provis::render::hdr::read(std::fs::File::open(path).expect("the picture is written"))
        .expect("a Radiance picture")
}

fn luminance(c: [f32; 3]) -> f64 {
    f64::from(provis::export::tone::luminance(c))
}

#[test]
fn every_floor_pixel_has_the_closed_form_luminance() {
    // RGBE keeps 8 bits of mantissa: within 0.8 %.
    floor_against_the_closed_form("floor.hdr", &[], 0.008);
}

/// The textures of the final gather at texels, sampled bilinearly: the direct light of
/// the point source is exact at each texel, so only the interpolation between texels
/// (16 per metre on a floor the solver did not refine) is left: within 3 %.
#[test]
fn the_texel_gather_textures_have_the_closed_form_luminance() {
    floor_against_the_closed_form(
        "floor-texels.hdr",
        &["--shading", "textures", "--texel-gather"],
        0.03,
    );
    floor_against_the_closed_form(
        "floor-texels-direct.hdr",
        &["--shading", "textures", "--texel-gather", "direct"],
        0.03,
    );
}

fn floor_against_the_closed_form(name: &str, shading: &[&str], tolerance: f64) {
    let scene = scene_file("floor", FLOOR);
    let out = common::scratch("render", name);
    let camera = provis::render::Camera {
        eye: Vec3::new(0.0, 3.0, 3.0),
        target: Vec3::new(0.0, 0.0, 0.0),
        fov_deg: 50.0,
        width: 48,
        height: 36,
    };
    let mut args = vec!["--camera", "0,3,3,0,0,0,50", "--size", "48x36"];
    args.extend_from_slice(shading);
    render(&scene, &args, &out);
    let header = std::fs::read(&out).unwrap();
    let header = String::from_utf8_lossy(&header[..200]);
    assert!(header.contains(&camera.radiance_view()), "{header}");
    let img = read_hdr(&out);
    assert_eq!((img.width, img.height), (48, 36));
    let intensity = 1000.0 / (4.0 * std::f64::consts::PI);
    let light = Vec3::new(0.0, 2.0, 0.0);
    let mut floor = 0;
    for j in 0..36 {
        for i in 0..48 {
            let d = camera.ray(i, j);
            let got = luminance(img.get(i, j));
            if d.y >= 0.0 {
                continue;
            }
            let t = -camera.eye.y / d.y;
            let x = camera.eye + d * t;
            if x.x.abs() > 1.98 || x.z.abs() > 1.98 {
                continue; // off the floor or on its edge
            }
            let to = light - x;
            let cos = f64::from(to.normalize().y);
            let want =
                0.5 * intensity * cos / f64::from(to.length_squared()) / std::f64::consts::PI;
            assert!(
                (got / want - 1.0).abs() < tolerance,
                "{shading:?}: pixel ({i}, {j}) on the floor at {x}: {got} cd/m² vs {want}"
            );
            floor += 1;
        }
    }
    assert!(floor > 800, "{floor} floor pixels checked");
}

#[test]
fn a_luminous_panel_seen_straight_on_is_m_over_pi_in_both_shadings() {
    let scene = scene_file("panel", PANEL);
    let text = std::fs::read_to_string(&scene).unwrap();
    let s = common::scene_of(&text).unwrap();
    let id = s.find("Panel").unwrap();
    let scene::ObjectKind::Shape(shape) = &s.get(id).unwrap().kind else {
        panic!("the panel is a shape")
    };
    let m = luminance(s.material(shape.material).exitance);
    assert!(m > 0.0);
    for shading in ["gather", "textures", "elements"] {
        let out = common::scratch("render", &format!("panel-{shading}.hdr"));
        // From (0, 1.25, 0) looking +X at the lit face of the panel: it fills the middle.
        render(
            &scene,
            &[
                "--camera",
                "0,1.25,0,1.5,1.25,0,10",
                "--size",
                "16x16",
                "--shading",
                shading,
            ],
            &out,
        );
        let img = read_hdr(&out);
        let got = luminance(img.get(8, 8));
        let want = m / std::f64::consts::PI;
        assert!(
            (got / want - 1.0).abs() < 0.008,
            "{shading}: {got} vs {want}"
        );
    }
}

#[test]
fn a_png_from_the_scenes_viewpoint() {
    let scene = scene_file("png", FLOOR);
    let out = common::scratch("render", "top.png");
    render(
        &scene,
        &[
            "--viewpoint",
            "From above",
            "--size",
            "32x24",
            "--shading",
            "elements",
        ],
        &out,
    );
    let bytes = std::fs::read(&out).unwrap();
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (32, 24));
    // Looking down at the lit floor: the middle is neither black nor all white.
    let mid = ((12 * 32 + 16) * 3) as usize;
    assert!(buf[mid] > 20 && buf[mid] < 250, "{}", buf[mid]);
}

/// `--false-colour MAX`: the report's ramp from 0 to MAX, a pixel's colour from its
/// luminance (the floor's middle, under the light, against the closed form).
#[test]
fn false_colour_follows_the_scale() {
    let scene = scene_file("false", FLOOR);
    let out = common::scratch("render", "false.png");
    render(
        &scene,
        &[
            "--camera",
            "0,3,0.001,0,0,0,10",
            "--size",
            "9x9",
            "--false-colour",
            "5",
        ],
        &out,
    );
    let decoder = png::Decoder::new(std::io::Cursor::new(std::fs::read(&out).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    reader.next_frame(&mut buf).unwrap();
    // Straight under the light: L = ρ I / (π h²) = 0.5 · (1000 / 4π) / (4π).
    let l = 0.5 * (1000.0 / (4.0 * std::f64::consts::PI)) / (4.0 * std::f64::consts::PI);
    let want = provis::report::plot::false_colour(l / 5.0);
    let mid = (4 * 9 + 4) * 3;
    for c in 0..3 {
        assert!(
            (i32::from(buf[mid + c]) - i32::from(want[c])).abs() <= 2,
            "{:?} vs {want:?}",
            &buf[mid..mid + 3]
        );
    }
}

#[test]
fn bad_cameras_and_pictures_are_refused() {
    let scene = scene_file("bad", FLOOR);
    let s = scene.to_str().unwrap();
    let err = |args: &[&str]| {
        let mut all = vec!["render", s];
        all.extend_from_slice(args);
        let out = provis(&all);
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        String::from_utf8_lossy(&out.stderr).to_string()
    };
    let e = err(&["--camera", "0,1,2", "-o", "/tmp/x.hdr"]);
    assert!(e.contains("3 numbers"), "{e}");
    let e = err(&["--camera", "0,1,2,0,5,2", "-o", "/tmp/x.hdr"]);
    assert!(e.contains("straight up"), "{e}");
    let e = err(&["--camera", "0,1,2,0,1,0", "-o", "/tmp/x.tiff"]);
    assert!(e.contains(".hdr") && e.contains(".png"), "{e}");
    let e = err(&[
        "--camera",
        "0,1,2,0,1,0",
        "--size",
        "0x10",
        "-o",
        "/tmp/x.hdr",
    ]);
    assert!(e.contains("1 to 8192"), "{e}");
    let e = err(&[
        "--camera",
        "0,1,2,0,1,0",
        "--false-colour",
        "auto",
        "-o",
        "/tmp/x.hdr",
    ]);
    assert!(e.contains(".png"), "{e}");
    let e = err(&[
        "--camera",
        "0,1,2,0,1,0",
        "--false-colour",
        "0",
        "-o",
        "/tmp/x.png",
    ]);
    assert!(e.contains("--false-colour"), "{e}");
    let e = err(&[
        "--camera",
        "0,1,2,0,1,0",
        "--texel-gather",
        "-o",
        "/tmp/x.hdr",
    ]);
    assert!(e.contains("--shading textures"), "{e}");
    let e = err(&["--viewpoint", "Nowhere", "-o", "/tmp/x.hdr"]);
    assert!(e.contains("Nowhere"), "{e}");
}

/// A ray out of a scene under a uniform sky of E_h sees L = E_h / π; below the horizon,
/// nothing.
#[test]
fn rays_out_of_the_scene_see_the_sky() {
    let scene = scene_file(
        "sky",
        "#VRML V2.0 utf8\n\
         WorldInfo { info [ \"provis:sky=uniform\" \"provis:sky-horizontal-illuminance=10000\" ] }\n\
         Shape { appearance Appearance { material Material { diffuseColor 0.5 0.5 0.5 } }\n\
           geometry IndexedFaceSet { coord Coordinate { point [ -1 0 1, 1 0 1, 1 0 -1, -1 0 -1 ] }\n\
             coordIndex [ 0 1 2 3 -1 ] } }\n",
    );
    let out = common::scratch("render", "sky.hdr");
    // Looking up at 45° from 1 m above the small floor: the top half sees the sky.
    render(
        &scene,
        &["--camera", "0,1,5,0,6,0,20", "--size", "8x8"],
        &out,
    );
    let img = read_hdr(&out);
    let want = 10_000.0 / std::f64::consts::PI;
    for i in 0..8 {
        let got = luminance(img.get(i, 0));
        assert!((got / want - 1.0).abs() < 0.008, "{got} vs {want}");
    }
    // Looking down past the floor's edge, below the horizon: black.
    render(
        &scene,
        &["--camera", "0,1,5,0,-4,10,10", "--size", "4x4"],
        &out,
    );
    assert!(read_hdr(&out).texels.iter().all(|t| *t == [0.0; 3]));
}
