//! The readers against closed forms (an isotropic source: Φ = 4πI; a cosine distribution
//! over the lower hemisphere: Φ = πI₀), symmetries by mirroring, errors with their places,
//! and RenderPark's `examp1.ies` (from ../shared/, skipped when absent).

use crate::{ies, ldt, Opening, Symmetry, System};

/// An IES file of type C with the given horizontal angles and one value per plane and
/// vertical angle (`value(c, gamma)`).
fn ies_file(
    vertical: &[f64],
    horizontal: &[f64],
    value: impl Fn(f64, f64) -> f64,
    lumens: &str,
) -> String {
    let mut out = String::from("IESNA:LM-63-2002\n[TEST] provis\n[MANUFAC] none\nTILT=NONE\n");
    out += &format!(
        "1 {lumens} 1.0 {} {} 1 2 0.1 0.2 0\n1.0 1.0 20\n",
        vertical.len(),
        horizontal.len()
    );
    let join = |v: &[f64]| {
        v.iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(" ")
    };
    out += &format!("{}\n{}\n", join(vertical), join(horizontal));
    for &c in horizontal {
        let row: Vec<f64> = vertical.iter().map(|&g| value(c, g)).collect();
        out += &format!("{}\n", join(&row));
    }
    out
}

fn steps(from: f64, to: f64, step: f64) -> Vec<f64> {
    let n = ((to - from) / step).round() as usize;
    (0..=n).map(|k| from + k as f64 * step).collect()
}

#[test]
fn an_isotropic_source_emits_four_pi_times_its_intensity() {
    let text = ies_file(&steps(0.0, 180.0, 10.0), &[0.0], |_, _| 100.0, "-1");
    let f = ies::parse("iso.ies", &text).unwrap();
    assert_eq!(f.lumens_per_lamp, None, "absolute photometry");
    assert_eq!(f.distribution.symmetry, Symmetry::Rotational);
    assert_eq!(f.format.as_deref(), Some("IESNA:LM-63-2002"));
    assert_eq!(f.keywords[1], ("MANUFAC".to_string(), "none".to_string()));
    assert_eq!(f.opening_m, [0.1, 0.2, 0.0]);
    let flux = f.distribution.flux(180);
    // The midpoint rule's error on ∫ sin θ dθ is (Δθ)²/24 ≈ 1.3·10⁻⁵ at Δθ = 1°.
    assert!(
        (flux - 400.0 * std::f64::consts::PI).abs() < 2e-5 * flux,
        "{flux}"
    );
    assert_eq!(f.distribution.intensity([0.3, -0.2, 0.9]), 100.0);
}

#[test]
fn a_cosine_distribution_emits_pi_times_its_peak() {
    // I = I₀ cos γ below the horizon, 0 above: Φ = π I₀. Sampled every 2.5°, linear
    // between samples: within 0.1 %.
    let text = ies_file(
        &steps(0.0, 90.0, 2.5),
        &[0.0],
        |_, g| 1000.0 * g.to_radians().cos(),
        "1000",
    );
    let f = ies::parse("cos.ies", &text).unwrap();
    let flux = f.distribution.flux(360);
    assert!(
        (flux / (1000.0 * std::f64::consts::PI) - 1.0).abs() < 1e-3,
        "{flux}"
    );
    assert_eq!(
        f.distribution.intensity([0.0, 1.0, 0.0]),
        0.0,
        "nothing upwards"
    );
    assert!((f.distribution.intensity([0.0, -1.0, 0.0]) - 1000.0).abs() < 1e-9);
}

#[test]
fn planes_are_mirrored_as_the_symmetry_says_and_interpolated_between() {
    // I = 100 + C on the planes 0°–90° (quadrant symmetry), the same at every γ.
    let text = ies_file(
        &steps(0.0, 180.0, 30.0),
        &steps(0.0, 90.0, 22.5),
        |c, _| 100.0 + c,
        "1000",
    );
    let d = ies::parse("quad.ies", &text).unwrap().distribution;
    assert_eq!(d.symmetry, Symmetry::Quadrant);
    let at = |c: f64| d.at(c, 45.0);
    assert!((at(45.0) - 145.0).abs() < 1e-9);
    assert!((at(30.0) - 130.0).abs() < 1e-9, "between planes");
    for (c, mirror) in [(135.0, 45.0), (225.0, 45.0), (300.0, 60.0), (-60.0, 60.0)] {
        assert!((at(c) - at(mirror)).abs() < 1e-9, "{c} mirrors {mirror}");
    }
    // The frame: C = 90° along local −Z, C = 0° along +X, γ from −Y.
    let s = std::f64::consts::FRAC_1_SQRT_2;
    assert!((d.intensity([0.0, -s, -s]) - 190.0).abs() < 1e-9, "C 90°");
    assert!((d.intensity([s, -s, 0.0]) - 100.0).abs() < 1e-9, "C 0°");
    // C0–C180 symmetry: C = 300° is C = 60°.
    let text = ies_file(
        &steps(0.0, 180.0, 30.0),
        &steps(0.0, 180.0, 30.0),
        |c, _| 100.0 + c,
        "1000",
    );
    let d = ies::parse("half.ies", &text).unwrap().distribution;
    assert_eq!(d.symmetry, Symmetry::C0C180);
    assert!((d.at(300.0, 10.0) - 160.0).abs() < 1e-9);
    // A full file stopping at 330°: between 330° and 360° it wraps to the 0° plane.
    let text = ies_file(
        &steps(0.0, 180.0, 30.0),
        &steps(0.0, 330.0, 30.0),
        |c, _| 100.0 + c,
        "1000",
    );
    let d = ies::parse("full.ies", &text).unwrap().distribution;
    assert_eq!(d.symmetry, Symmetry::None);
    assert!((d.at(345.0, 10.0) - (430.0 + 100.0) / 2.0).abs() < 1e-9);
}

#[test]
fn bad_ies_files_are_refused_with_their_line_and_column() {
    let good = ies_file(&[0.0, 90.0], &[0.0], |_, _| 1.0, "1000");
    let refuse = |text: &str, line: usize, says: &str| {
        let e = ies::parse("bad.ies", text).unwrap_err();
        assert_eq!(e.line, line, "{e}");
        assert!(e.message.contains(says), "{e}");
        assert!(
            e.to_string().starts_with(&format!("bad.ies:{line}:")),
            "{e}"
        );
    };
    refuse("IESNA:LM-63-2002\n[TEST] x\n", 2, "no TILT=");
    refuse(
        &good.replace("1 1000 1.0 2 1 1 2", "1 1000 1.0 2 1 7 2"),
        5,
        "photometric type = 7",
    );
    refuse(
        &good.replace("1 1000 1.0 2 1 1 2", "1 0 1.0 2 1 1 2"),
        5,
        "lumens per lamp = 0",
    );
    refuse(
        &good.replace("1.0 1.0 20", "1.0 1.0 lots"),
        6,
        "found 'lots'",
    );
    refuse(&good.replace("\n0 90\n", "\n90 0\n"), 7, "must increase");
    refuse(
        &good.replace("1 1000 1.0 2 1 1 2", "1 1000 1.0 2 1 1 3"),
        5,
        "units type = 3",
    );
    let cut = &good[..good.rfind('1').unwrap()];
    refuse(cut, cut.lines().count(), "ends before a candela value");
    let e = ies::parse(
        "c.ies",
        &ies_file(&[0.0, 90.0], &[0.0, 45.0], |_, _| 1.0, "1000"),
    )
    .unwrap_err();
    assert!(e.message.contains("0° to 45°"), "{e}");
    // TILT=INCLUDE is read; TILT=<file> is named for the caller.
    let tilted = good.replace(
        "TILT=NONE\n",
        "TILT=INCLUDE\n1\n3\n0 45 90\n1.0 0.95, 0.9\n",
    );
    let f = ies::parse("tilt.ies", &tilted).unwrap();
    match f.tilt {
        Some(ies::TiltSpec::Include(t)) => assert_eq!(
            (t.geometry, t.angles, t.factors),
            (1, vec![0.0, 45.0, 90.0], vec![1.0, 0.95, 0.9])
        ),
        other => panic!("{other:?}"),
    }
    let named = ies::parse("t.ies", &good.replace("TILT=NONE", "TILT=lamp.tlt")).unwrap();
    assert_eq!(named.tilt, Some(ies::TiltSpec::File("lamp.tlt".into())));
}

#[test]
fn types_a_and_b_are_placed_in_the_luminaires_frame() {
    // A beam of 500 cd at V = 0, H = 0 (and 0 elsewhere), type B: along −Y (nadir), the
    // zero direction of B and C alike; type A's zero is the horizontal +X.
    let beam = |kind: u32| {
        let mut text = ies_file(
            &[-90.0, -10.0, 0.0, 10.0, 90.0],
            &[-90.0, -10.0, 0.0, 10.0, 90.0],
            |h, v| if h == 0.0 && v == 0.0 { 500.0 } else { 0.0 },
            "1000",
        );
        text = text.replace(" 1 2 0.1", &format!(" {kind} 2 0.1"));
        ies::parse("ab.ies", &text).unwrap().distribution
    };
    let b = beam(2);
    assert_eq!(b.system, System::B);
    assert!((b.intensity([0.0, -1.0, 0.0]) - 500.0).abs() < 1e-9);
    assert_eq!(b.intensity([1.0, 0.0, 0.0]), 0.0, "the polar axis");
    let a = beam(3);
    assert_eq!(a.system, System::A);
    assert!((a.intensity([1.0, 0.0, 0.0]) - 500.0).abs() < 1e-9);
    assert_eq!(a.intensity([0.0, -1.0, 0.0]), 0.0);
    // Halfway to 10° either way, half the beam.
    let t = 5f64.to_radians();
    assert!((a.intensity([t.cos(), t.sin(), 0.0]) - 250.0).abs() < 1e-6);
}

/// A EULUMDAT file of one lamp set of `flux` lm, with the C angles `c` and the γ angles
/// `g`, the stored planes' values `value(c, g)` in cd/klm, decimal commas throughout.
fn ldt_file(isym: u32, c: &[f64], g: &[f64], value: impl Fn(f64, f64) -> f64, flux: f64) -> String {
    let comma = |x: f64| format!("{x}").replace('.', ",");
    let mut lines: Vec<String> = vec![
        "Provis test".into(),
        "1".into(),
        isym.to_string(),
        c.len().to_string(),
        "15".into(),
        g.len().to_string(),
        "5".into(),
        "R-1".into(),
        "Test downlight".into(),
        "DL-1".into(),
        "test.ldt".into(),
        "2026-12-25".into(),
        "600".into(),
        "600".into(),
        "80".into(),
        "580".into(),
        "580".into(),
        "0".into(),
        "0".into(),
        "0".into(),
        "0".into(),
        "100".into(),
        "82,5".into(),
        "1".into(),
        "0".into(),
        "1".into(),
        "1".into(),
        "LED".into(),
        comma(flux),
        "4000".into(),
        "1B".into(),
        "28,5".into(),
    ];
    lines.extend((0..10).map(|k| comma(0.4 + 0.05 * k as f64)));
    lines.extend(c.iter().map(|&x| comma(x)));
    lines.extend(g.iter().map(|&x| comma(x)));
    let kept: Vec<f64> = match isym {
        1 => vec![c[0]],
        2 => c.iter().copied().filter(|&x| x <= 180.0).collect(),
        3 => c
            .iter()
            .copied()
            .filter(|&x| (90.0..=270.0).contains(&x))
            .collect(),
        4 => c.iter().copied().filter(|&x| x <= 90.0).collect(),
        _ => c.to_vec(),
    };
    for cc in kept {
        lines.extend(g.iter().map(|&gg| comma(value(cc, gg))));
    }
    lines.join("\r\n") + "\r\n"
}

#[test]
fn eulumdat_values_are_per_kilolumen_of_the_lamps() {
    // A cosine downlight of 300 cd/klm at nadir with 2000 lm of lamps: I₀ = 600 cd,
    // Φ = π I₀ over the lower hemisphere (sampled every 5°, linear: within 0.2 %).
    let g = steps(0.0, 180.0, 5.0);
    let text = ldt_file(
        1,
        &[0.0],
        &g,
        |_, g| {
            if g <= 90.0 {
                300.0 * g.to_radians().cos()
            } else {
                0.0
            }
        },
        2000.0,
    );
    let f = ldt::parse("down.ldt", &text).unwrap();
    assert_eq!(f.name, "Test downlight");
    assert_eq!(f.lamps[0].flux_lm, 2000.0);
    assert_eq!(f.lamps[0].watts, 28.5, "decimal comma");
    assert_eq!(f.lor_percent, 82.5);
    assert_eq!(f.size_m, [0.6, 0.6, 0.08]);
    assert_eq!(f.distribution.symmetry, Symmetry::Rotational);
    assert!((f.distribution.intensity([0.0, -1.0, 0.0]) - 600.0).abs() < 1e-9);
    let flux = f.distribution.flux(360);
    assert!(
        (flux / (600.0 * std::f64::consts::PI) - 1.0).abs() < 2e-3,
        "{flux}"
    );
}

#[test]
fn eulumdat_symmetries_keep_their_planes_and_mirror_the_rest() {
    let c = steps(0.0, 345.0, 15.0);
    let g = steps(0.0, 90.0, 30.0);
    for (isym, symmetry, probe, mirror) in [
        (4, Symmetry::Quadrant, 135.0, 45.0),
        (2, Symmetry::C0C180, 300.0, 60.0),
        (3, Symmetry::C90C270, 30.0, 150.0),
    ] {
        let f = ldt::parse("sym.ldt", &ldt_file(isym, &c, &g, |c, _| 100.0 + c, 1000.0)).unwrap();
        let d = &f.distribution;
        assert_eq!(d.symmetry, symmetry, "Isym {isym}");
        assert!(
            (d.at(probe, 30.0) - d.at(mirror, 30.0)).abs() < 1e-9,
            "Isym {isym}: {probe} mirrors {mirror}"
        );
        assert!(
            (d.at(mirror, 30.0) - (100.0 + mirror)).abs() < 1e-9,
            "Isym {isym}"
        );
    }
    // Isym 0: every plane; between 345° and 360° it goes back to the 0° plane.
    let f = ldt::parse("all.ldt", &ldt_file(0, &c, &g, |c, _| 100.0 + c, 1000.0)).unwrap();
    assert!((f.distribution.at(352.5, 0.0) - (445.0 + 100.0) / 2.0).abs() < 1e-9);
}

#[test]
fn bad_eulumdat_files_are_refused_with_their_line() {
    let good = ldt_file(1, &[0.0], &steps(0.0, 90.0, 45.0), |_, _| 10.0, 1000.0);
    let lines: Vec<&str> = good.lines().collect();
    let with = |k: usize, v: &str| {
        let mut l = lines.clone();
        l[k - 1] = v;
        l.join("\n")
    };
    let refuse = |text: &str, line: usize, says: &str| {
        let e = ldt::parse("bad.ldt", text).unwrap_err();
        assert_eq!(e.line, line, "{e}");
        assert!(e.message.contains(says), "{e}");
    };
    refuse(&with(3, "7"), 3, "Isym (line 3) = 7");
    refuse(&with(6, "x"), 6, "found 'x'");
    refuse(&with(24, "0"), 24, "conversion factor = 0");
    refuse(&lines[..40].join("\n"), 40, "the file ends before");
    let n = lines.len();
    refuse(&with(n, "-3"), n, "intensity -3");
}

#[test]
fn renderparks_examp1_reads_as_its_header_says() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/scenes/mgf/examp1.ies");
    let Ok(text) = std::fs::read_to_string(&path) else {
        eprintln!(
            "skipped: {} not found (../shared/ beside the repository)",
            path.display()
        );
        return;
    };
    let f = ies::parse("examp1.ies", &text).unwrap();
    assert_eq!((f.lamps, f.lumens_per_lamp), (2, Some(2900.0)));
    let d = &f.distribution;
    assert_eq!((d.system, d.symmetry), (System::C, Symmetry::Quadrant));
    assert_eq!((d.angles.len(), d.planes.len()), (73, 5));
    assert!(
        (f.opening_m[0] - 0.85 * 0.3048).abs() < 1e-12,
        "feet to metres"
    );
    assert!(
        (d.intensity([0.0, -1.0, 0.0]) - 778.4).abs() < 1e-9,
        "nadir"
    );
    // Quadrant symmetry: the 180° side mirrors the 0° side.
    assert!((d.at(157.5, 30.0) - d.at(22.5, 30.0)).abs() < 1e-9);
    // The luminaire emits less than its lamps (two of 2900 lm) and more than a third.
    let flux = d.flux(180);
    assert!(flux > 5800.0 / 3.0 && flux < 5800.0, "{flux}");
}

#[test]
fn either_format_reads_as_one_luminaire() {
    // The same cosine downlight (600 cd at nadir) as EULUMDAT and as IES: Φ = π I₀.
    let g = steps(0.0, 180.0, 5.0);
    let cosine = |_: f64, g: f64| {
        if g <= 90.0 {
            g.to_radians().cos()
        } else {
            0.0
        }
    };
    let ldt = ldt_file(1, &[0.0], &g, |c, g| 300.0 * cosine(c, g), 2000.0);
    let from_ldt = crate::read("down.LDT", &ldt).unwrap();
    assert_eq!(from_ldt.name, "Test downlight");
    assert_eq!(from_ldt.lamp_flux_lm, Some(2000.0));
    assert_eq!(from_ldt.watts, 28.5);
    assert_eq!(from_ldt.cct_k, Some(4000.0), "line 26's colour");
    let ies = ies_file(&g, &[0.0], |c, g| 600.0 * cosine(c, g), "-1");
    let from_ies = crate::read("down.ies", &ies).unwrap();
    assert_eq!(from_ies.lamp_flux_lm, None, "absolute photometry");
    assert_eq!(from_ies.watts, 20.0);
    let pi_i0 = 600.0 * std::f64::consts::PI;
    for l in [&from_ldt, &from_ies] {
        assert!((l.flux_lm / pi_i0 - 1.0).abs() < 2e-3, "{}", l.flux_lm);
    }
    assert!((from_ies.efficacy().unwrap() - from_ies.flux_lm / 20.0).abs() < 1e-12);
    // The IES opening "width 0.1 length 0.2" (metres): length along C 0°.
    assert_eq!(
        from_ies.opening,
        Opening::Rectangle {
            length_m: 0.2,
            width_m: 0.1
        }
    );
    // A file read as the wrong format says where it stopped.
    let e = crate::read("down.ldt", &ies).unwrap_err();
    assert_eq!(e.file, "down.ldt");
    assert!(e.line >= 1);
}

#[test]
fn colour_temperatures_give_unit_luminance_colours_along_the_planckian_locus() {
    let lum = |c: [f64; 3]| 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
    for t in [
        1500.0, 2700.0, 3000.0, 4000.0, 5000.0, 6500.0, 10000.0, 30000.0,
    ] {
        let c = crate::cct_to_rgb(t);
        assert!((lum(c) - 1.0).abs() < 1e-12, "{t} K: {c:?}");
        assert!(c.iter().all(|&x| x >= 0.0), "{t} K: {c:?}");
    }
    // Warm light is red-heavy, cool light blue-heavy; 6500 K is close to D65 white (the
    // Planckian locus passes within Δuv 0.003 of D65).
    let warm = crate::cct_to_rgb(2700.0);
    assert!(warm[0] > warm[1] && warm[1] > warm[2], "{warm:?}");
    let cool = crate::cct_to_rgb(10000.0);
    assert!(cool[2] > cool[1] && cool[1] > cool[0], "{cool:?}");
    let d65 = crate::cct_to_rgb(6504.0);
    assert!(d65.iter().all(|&x| (x - 1.0).abs() < 0.06), "{d65:?}");
    // Redder as it gets warmer.
    let ratio = |t: f64| crate::cct_to_rgb(t)[0] / crate::cct_to_rgb(t)[2];
    assert!(ratio(2700.0) > ratio(3000.0) && ratio(3000.0) > ratio(4000.0));
}

#[test]
fn colour_temperatures_are_found_in_the_files_words() {
    assert_eq!(crate::luminaire::kelvin("3000K"), Some(3000.0));
    assert_eq!(crate::luminaire::kelvin("LED 2x18W 4000 K"), Some(4000.0));
    assert_eq!(crate::luminaire::kelvin("ww"), None);
    assert_eq!(crate::luminaire::kelvin("840"), None);
}

#[test]
fn luminous_openings_are_read_and_sampled_evenly() {
    // IES: both negative is round; zero is a point; a rectangle keeps length along C 0°.
    assert_eq!(
        Opening::from_ies(-0.35, -0.35),
        Opening::Disc { diameter_m: 0.35 }
    );
    assert_eq!(Opening::from_ies(0.0, 0.0), Opening::Point);
    assert_eq!(
        Opening::from_ies(0.06, 0.12),
        Opening::Rectangle {
            length_m: 0.12,
            width_m: 0.06
        }
    );
    // EULUMDAT: a width of 0 is round.
    assert_eq!(
        Opening::from_ldt(0.3, 0.0),
        Opening::Disc { diameter_m: 0.3 }
    );
    assert_eq!(Opening::from_ldt(0.0, 0.0), Opening::Point);
    // Samples: cell centres at most `spacing` apart, centred, capped per side.
    let panel = Opening::Rectangle {
        length_m: 0.6,
        width_m: 0.3,
    };
    let p = panel.sample_points(0.15, 4);
    assert_eq!(p.len(), 4 * 2);
    let mean = p.iter().fold([0.0; 2], |m, q| [m[0] + q[0], m[1] + q[1]]);
    assert!(
        mean[0].abs() < 1e-12 && mean[1].abs() < 1e-12,
        "centred: {mean:?}"
    );
    assert!(p.iter().all(|q| q[0].abs() < 0.3 && q[1].abs() < 0.15));
    assert_eq!(panel.sample_points(0.01, 4).len(), 16, "at most 4 a side");
    assert_eq!(Opening::Point.sample_points(0.15, 4), vec![[0.0, 0.0]]);
    // A disc keeps the grid's points inside it (all nine of 3 × 3 over 0.35 m).
    let disc = Opening::Disc { diameter_m: 0.35 }.sample_points(0.15, 4);
    assert_eq!(disc.len(), 9);
    assert!(disc.iter().all(|q| q[0].hypot(q[1]) <= 0.175));
}
