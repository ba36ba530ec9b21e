//! Radiosity textures: every pyramid level is a valid image of the solution, the finest
//! level follows the element hierarchy, atlases pack tiles without overlap.

use glam::Vec3;
use radiosity::geometry::Polygon;
use radiosity::{Input, InputPatch, Settings, Solver, TexelGather, TextureSettings};

use crate::util::{patch, rect};

/// A 2 × 1 m floor (quad) and a triangle lit by a small emitter 1 m above, plus a
/// two-sided panel; objects 0 (floor, triangle), 1 (emitter), 2 (panel).
fn scene() -> Input {
    let floor = rect(
        Vec3::ZERO,
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
    );
    let tri = Polygon::new(&[
        Vec3::new(2.2, 0.0, 0.0),
        Vec3::new(3.2, 0.0, 0.0),
        Vec3::new(2.2, 1.0, 0.0),
    ]);
    let lamp = rect(
        Vec3::new(0.4, 0.4, 1.0),
        Vec3::new(0.0, 0.2, 0.0),
        Vec3::new(0.2, 0.0, 0.0),
    );
    let panel = rect(
        Vec3::new(1.0, 1.2, 0.0),
        Vec3::new(0.0, 0.0, 0.8),
        Vec3::new(0.6, 0.0, 0.0),
    );
    let mut p = patch(&panel, 0.6, 0.0, 2);
    p.two_sided = true;
    let patches: Vec<InputPatch> = vec![
        patch(&floor, 0.5, 0.0, 0),
        patch(&tri, 0.5, 0.0, 0),
        patch(&lamp, 0.0, 5000.0, 1),
        p,
    ];
    Input {
        patches,
        point_lights: vec![],
        distant_lights: vec![],
    }
}

fn solved() -> Solver {
    let mut s = Solver::new(&scene(), Settings::default()).unwrap();
    s.solve();
    s
}

/// Area-weighted mean of an image over a patch's parameter domain: quads weight texels
/// by the bilinear Jacobian (uniform here: parallelograms), triangles use only the texels
/// of the lower half (diagonal texels count half).
fn mean(img: &radiosity::Image, triangle: bool, c: usize) -> f64 {
    let (mut sum, mut w) = (0.0f64, 0.0f64);
    for y in 0..img.height {
        for x in 0..img.width {
            let wt = if !triangle || x + y + 1 < img.width {
                1.0
            } else if x + y + 1 == img.width {
                0.5
            } else {
                0.0
            };
            sum += wt * img.get(x, y)[c] as f64;
            w += wt;
        }
    }
    sum / w
}

#[test]
fn every_level_is_a_valid_image() {
    let s = solved();
    let ts = TextureSettings {
        smooth: false,
        detail_texels_per_metre: 16.0,
        ..TextureSettings::default()
    };
    for (patch, triangle) in [(0usize, false), (1, true)] {
        let b = s.patch_radiosity(patch, false).unwrap()[0] as f64;
        assert!(b > 1.0, "patch {patch} is lit: {b}");
        let pyr = s.radiosity_pyramid(patch, false, &ts).unwrap();
        assert_eq!(pyr[0].width, 1);
        assert_eq!(pyr[0].height, 1);
        for (k, img) in pyr.iter().enumerate() {
            let m = mean(img, triangle, 0);
            // Triangles' diagonal texels average two sub-triangles unequally weighted by
            // `mean`: allow a little more.
            let tol = if triangle { 2e-2 } else { 1e-4 };
            assert!(
                (m - b).abs() <= tol * b,
                "patch {patch} level {k} ({}×{}): mean {m} vs B {b}",
                img.width,
                img.height
            );
        }
        // The floor is 2 × 1 m: 32 × 16 texels at 16 per metre.
        if patch == 0 {
            let f = pyr.last().unwrap();
            assert_eq!((f.width, f.height), (32, 16));
        }
        // Levels refine: the finest level varies (light falls off), level 0 does not.
        let f = pyr.last().unwrap();
        let (lo, hi) = f.texels.iter().fold((f32::MAX, 0.0f32), |(lo, hi), t| {
            (lo.min(t[0]), hi.max(t[0]))
        });
        assert!(hi > 1.2 * lo, "patch {patch}: {lo}..{hi}");
    }
}

#[test]
fn finest_level_follows_the_elements() {
    let s = solved();
    // A coarse texture (4 texels per metre): each texel is the mean of the leaf
    // radiosity over it (sampled finely with `radiosity_at`).
    let ts = TextureSettings {
        texels_per_metre: 4.0,
        max_size: 256,
        detail_texels_per_metre: 4.0,
        smooth: false,
        gather: TexelGather::Off,
    };
    let pyr = s.radiosity_pyramid(0, false, &ts).unwrap();
    let f = pyr.last().unwrap();
    assert_eq!((f.width, f.height), (8, 4));
    for y in 0..f.height {
        for x in 0..f.width {
            // 64 × 64 samples of the leaf function over the texel.
            let mut sum = 0.0f64;
            let n = 64;
            for j in 0..n {
                for i in 0..n {
                    let u = (x as f32 + (i as f32 + 0.5) / n as f32) / f.width as f32;
                    let v = (y as f32 + (j as f32 + 0.5) / n as f32) / f.height as f32;
                    sum += s.radiosity_at(0, false, u, v).unwrap()[0] as f64;
                }
            }
            let want = sum / (n * n) as f64;
            let got = f.get(x, y)[0] as f64;
            assert!(
                (got - want).abs() <= 1e-3 * want.max(1.0),
                "texel ({x},{y}): {got} vs {want}"
            );
        }
    }
}

/// The smooth reconstruction (the default): no blocks — adjacent texels differ far less
/// than the elements' exact means do at their edges —, the side's mean kept within 2 %,
/// every texel within the range of the leaves' values, and the same as
/// `Solver::smooth_radiosity_at` at the texel's centre.
#[test]
fn smooth_textures_have_no_blocks_and_keep_the_mean() {
    let s = solved();
    let smooth = TextureSettings::default();
    assert!(smooth.smooth);
    let blocky = TextureSettings {
        smooth: false,
        ..smooth
    };
    let b = s.patch_radiosity(0, false).unwrap()[0] as f64;
    let fs = s
        .radiosity_pyramid(0, false, &smooth)
        .unwrap()
        .pop()
        .unwrap();
    let fb = s
        .radiosity_pyramid(0, false, &blocky)
        .unwrap()
        .pop()
        .unwrap();
    let m = mean(&fs, false, 0);
    assert!((m - b).abs() <= 2e-2 * b, "mean {m} vs B {b}");
    // The largest step between horizontally adjacent texels, relative to the mean.
    let step = |f: &radiosity::Image| {
        let mut worst = 0.0f32;
        for y in 0..f.height {
            for x in 1..f.width {
                worst = worst.max((f.get(x, y)[0] - f.get(x - 1, y)[0]).abs());
            }
        }
        worst as f64 / b
    };
    let (ss, sb) = (step(&fs), step(&fb));
    assert!(sb > 0.05, "the blocky texture has steps: {sb}");
    assert!(ss < 0.6 * sb, "smooth steps {ss} vs blocky {sb}");
    let (lo, hi) = fb.texels.iter().fold((f32::MAX, 0.0f32), |(lo, hi), t| {
        (lo.min(t[0]), hi.max(t[0]))
    });
    for (k, t) in fs.texels.iter().enumerate() {
        assert!(
            t[0] >= 0.95 * lo && t[0] <= 1.05 * hi,
            "texel {k}: {t:?} outside {lo}..{hi}"
        );
    }
    // A texture fine enough to cut the quadtree below its deepest leaf samples the
    // field itself.
    let fine = TextureSettings {
        texels_per_metre: 512.0,
        max_size: 1024,
        ..TextureSettings::default()
    };
    let ff = s.radiosity_pyramid(0, false, &fine).unwrap().pop().unwrap();
    assert_eq!((ff.width, ff.height), (1024, 512));
    for &(x, y) in &[(0u32, 0u32), (100, 30), (517, 259), (1023, 511)] {
        let (u, v) = (
            (x as f32 + 0.5) / ff.width as f32,
            (y as f32 + 0.5) / ff.height as f32,
        );
        let at = s.smooth_radiosity_at(0, false, u, v).unwrap()[0];
        assert!(
            (at - ff.get(x, y)[0]).abs() <= 1e-4 * at.max(1.0),
            "({x},{y})"
        );
    }
}

#[test]
fn atlases_pack_every_side_once() {
    let s = solved();
    let ts = TextureSettings::default();
    let atlases = s.atlases(&ts);
    assert_eq!(
        atlases.iter().map(|a| a.object).collect::<Vec<_>>(),
        [0, 1, 2]
    );
    // The two-sided panel has two tiles, the back one marked.
    let panel = &atlases[2];
    assert_eq!(panel.tiles.len(), 2);
    assert!(!panel.tiles[0].back && panel.tiles[1].back);
    assert_eq!(atlases[0].tiles.len(), 2);
    for a in &atlases {
        assert!(a.image.width.is_power_of_two());
        assert_eq!(
            a.image.texels.len(),
            (a.image.width * a.image.height) as usize
        );
        for (i, t) in a.tiles.iter().enumerate() {
            // Inside the image with the gutter; no overlap with another tile's gutter box.
            assert!(t.x >= 1 && t.y >= 1);
            assert!(t.x + t.width < a.image.width && t.y + t.height < a.image.height);
            for u in &a.tiles[i + 1..] {
                let sep = t.x + t.width < u.x - 1
                    || u.x + u.width < t.x - 1
                    || t.y + t.height < u.y - 1
                    || u.y + u.height < t.y - 1;
                assert!(sep, "tiles {t:?} and {u:?} overlap");
            }
            // The tile holds the side's finest level; the gutter replicates its border.
            let pyr = s.radiosity_pyramid(t.patch as usize, t.back, &ts).unwrap();
            let f = pyr.last().unwrap();
            assert_eq!((f.width, f.height), (t.width, t.height));
            for y in 0..t.height {
                for x in 0..t.width {
                    assert_eq!(a.image.get(t.x + x, t.y + y), f.get(x, y));
                }
                assert_eq!(a.image.get(t.x - 1, t.y + y), f.get(0, y));
                assert_eq!(a.image.get(t.x + t.width, t.y + y), f.get(t.width - 1, y));
            }
            // UVs of the vertices are the tile's corners.
            let (w, h) = (a.image.width as f32, a.image.height as f32);
            let corner = |x: u32, y: u32| [x as f32 / w, y as f32 / h];
            if !t.back {
                assert_eq!(t.uv[0], corner(t.x, t.y));
                assert_eq!(t.uv[1], corner(t.x + t.width, t.y));
            } else {
                // Back face: input vertex k is side vertex len−1−k.
                assert_eq!(t.uv[3], corner(t.x, t.y));
                assert_eq!(t.uv[2], corner(t.x + t.width, t.y));
            }
        }
    }
    // Deterministic layout.
    assert_eq!(s.atlases(&ts), atlases);
}

/// The final gather at texels against the exact texel radiosity: a 2 × 2 m floor (ρ 0.5)
/// under a 20 cm emitter 1 m up, half in the shadow of a black square 0.5 m up whose edge
/// passes under the emitter's centre (a penumbra 20 cm wide across the floor's middle).
/// Nothing else reflects, so every texel's radiosity is exactly `ρ E_d(x)`, the direct
/// illuminance at its centre (`Solver::direct_illuminance`). A coarse solution (ε 0.05)
/// leaves big elements across the penumbra: its smooth textures are far off there; with
/// the gather the texels follow the exact light.
#[test]
fn the_texel_gather_draws_the_shadow_the_elements_miss() {
    let floor = rect(
        Vec3::ZERO,
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(0.0, 2.0, 0.0),
    );
    let lamp = rect(
        Vec3::new(0.9, 0.9, 1.0),
        Vec3::new(0.0, 0.2, 0.0),
        Vec3::new(0.2, 0.0, 0.0),
    );
    let blocker = rect(
        Vec3::new(0.2, 0.2, 0.5),
        Vec3::new(0.0, 1.6, 0.0),
        Vec3::new(0.8, 0.0, 0.0),
    );
    let input = Input {
        patches: vec![
            patch(&floor, 0.5, 0.0, 0),
            patch(&lamp, 0.0, 5000.0, 1),
            patch(&blocker, 0.0, 0.0, 2),
        ],
        point_lights: vec![],
        distant_lights: vec![],
    };
    let mut s = Solver::new(
        &input,
        Settings {
            accuracy: 0.05,
            ..Settings::default()
        },
    )
    .unwrap();
    s.solve();
    // |relative error| of every lit floor texel: median, 95th percentile.
    let errors = |ts: &TextureSettings| {
        let atlases = s.atlases(ts);
        let a = atlases.iter().find(|a| a.object == 0).unwrap();
        let t = a.tiles.iter().find(|t| t.patch == 0).unwrap();
        let mut rel = Vec::new();
        for y in 0..t.height {
            for x in 0..t.width {
                let (u, v) = (
                    (x as f32 + 0.5) / t.width as f32,
                    (y as f32 + 0.5) / t.height as f32,
                );
                let p = floor.point(u, v) + Vec3::Z * 1e-3;
                let exact = 0.5 * s.direct_illuminance(p, Vec3::Z)[0];
                if exact > 5.0 {
                    let got = a.image.get(t.x + x, t.y + y)[0];
                    rel.push(((got - exact) / exact).abs());
                }
            }
        }
        rel.sort_by(f32::total_cmp);
        (rel[rel.len() / 2], rel[rel.len() * 95 / 100], t.width)
    };
    let smooth = TextureSettings::default();
    let (sm, sp, sw) = errors(&smooth);
    eprintln!("smooth ({sw} texels across): median {sm}, p95 {sp}");
    // (nothing reflects onto the floor: both gathers have the exact answer)
    for how in [TexelGather::Direct, TexelGather::Full] {
        let gather = TextureSettings {
            gather: how,
            ..smooth
        };
        let (gm, gp, gw) = errors(&gather);
        eprintln!("{how:?} ({gw}): median {gm}, p95 {gp}");
        assert_eq!(
            gw,
            (2.0 * TextureSettings::default().detail_texels_per_metre) as u32,
            "a shadowed side gets the detail density"
        );
        assert!(gm < 0.01 && gp < 0.02, "{how:?}: median {gm}, p95 {gp}");
        assert!(
            sp > 2.0 * gp,
            "the smooth textures alone miss the penumbra: p95 {sp} vs {how:?} {gp}"
        );
    }
}

/// With [`TexelGather::Full`] a texel is what the final gather computes at its centre,
/// the reflected light included: a floor beside a bright wall (ρ = 0.8; 8–26 % of the
/// floor's light comes from it) against `M + ρ E(x)` of
/// [`Solver::illuminance`] at the texels' centres.
#[test]
fn the_full_texel_gather_is_the_point_gather_at_each_texel() {
    let floor = rect(
        Vec3::ZERO,
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(0.0, 2.0, 0.0),
    );
    let wall = rect(
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(0.0, 0.0, 2.0),
        Vec3::new(0.0, 2.0, 0.0),
    );
    let lamp = rect(
        Vec3::new(1.4, 0.9, 1.0),
        Vec3::new(0.0, 0.2, 0.0),
        Vec3::new(0.2, 0.0, 0.0),
    );
    let input = Input {
        patches: vec![
            patch(&floor, 0.5, 0.0, 0),
            patch(&wall, 0.8, 0.0, 1),
            patch(&lamp, 0.0, 5000.0, 2),
        ],
        point_lights: vec![],
        distant_lights: vec![],
    };
    let mut s = Solver::new(&input, Settings::default()).unwrap();
    s.solve();
    let ts = TextureSettings {
        gather: TexelGather::Full,
        ..TextureSettings::default()
    };
    let atlases = s.atlases(&ts);
    let a = atlases.iter().find(|a| a.object == 0).unwrap();
    let t = a.tiles.iter().find(|t| t.patch == 0).unwrap();
    let (mut rel, mut share) = (Vec::new(), Vec::new());
    for y in 0..t.height {
        for x in 0..t.width {
            let (u, v) = (
                (x as f32 + 0.5) / t.width as f32,
                (y as f32 + 0.5) / t.height as f32,
            );
            let p = floor.point(u, v) + Vec3::Z * 1e-3;
            let want = 0.5 * s.illuminance(p, Vec3::Z)[0];
            let got = a.image.get(t.x + x, t.y + y)[0];
            rel.push(((got - want) / want).abs());
            share.push(s.reflected_illuminance(p, Vec3::Z)[0] / s.illuminance(p, Vec3::Z)[0]);
        }
    }
    rel.sort_by(f32::total_cmp);
    share.sort_by(f32::total_cmp);
    let (median, p95) = (rel[rel.len() / 2], rel[rel.len() * 95 / 100]);
    eprintln!(
        "{} texels: median {median}, p95 {p95}; reflected share from {} to {}",
        rel.len(),
        share[0],
        share[share.len() - 1]
    );
    let typical = share[share.len() / 2];
    assert!(
        typical > 0.05,
        "the wall reflects a good part of the floor's light: median share {typical}"
    );
    // (the texels' direct light subdivides the emitter more coarsely than the points')
    assert!(median < 0.002 && p95 < 0.01, "median {median}, p95 {p95}");
}
