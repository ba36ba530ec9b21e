//! Incremental update timings on a real scene: solve, then move one object
//! step by step; per step the time of `Solver::update`, of the first iteration after it
//! (the first updated solution), and to convergence, with the update's counts.
//!
//! `cargo run --release -p radiosity --example update_bench -- <scene> <object> \
//!  [--steps N] [--dx X --dy Y --dz Z] [--accuracy E] [--regather R] [--scratch] \
//!  [--solution FILE]`
//!
//! `<object>` is a scene object name, or several separated by commas (each subtree moves,
//! and so do the objects named `<object>.…`); `--scratch` also times a
//! from-scratch solve of the last configuration for the ratio; `--solution FILE` loads the
//! initial solution from FILE if it exists (else solves and saves it there).

use std::process::ExitCode;
use std::time::Instant;

use glam::Vec3;
use radiosity::{from_scene, Settings, Solver};

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("update_bench: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let path = args.next().ok_or("missing scene")?;
    let object = args.next().ok_or("missing object name")?;
    let (mut steps, mut d, mut settings, mut scratch) = (
        10usize,
        Vec3::new(0.05, 0.0, 0.0),
        Settings::default(),
        false,
    );
    let mut solution: Option<String> = None;
    while let Some(a) = args.next() {
        let mut num = |flag: &str| -> Result<f32, String> {
            let v = args.next().ok_or(format!("{flag} needs a value"))?;
            v.parse().map_err(|_| format!("{flag}: not a number: {v}"))
        };
        match a.as_str() {
            "--steps" => steps = num("--steps")? as usize,
            "--dx" => d.x = num("--dx")?,
            "--dy" => d.y = num("--dy")?,
            "--dz" => d.z = num("--dz")?,
            "--accuracy" => settings.accuracy = num("--accuracy")?,
            "--regather" => settings.regather = num("--regather")?,
            "--scratch" => scratch = true,
            "--solution" => solution = Some(args.next().ok_or("--solution needs a file")?),
            _ => return Err(format!("unknown argument {a}")),
        }
    }
    let mut scene = scene::load(std::path::Path::new(&path)).map_err(|e| format!("{path}: {e}"))?;
    // The object and every object named `object.…` (MGF files such as office3's name the
    // parts of a chair `chair1.seat`, `chair1.leg.45`, … beside a `chair1` of their own).
    // Several objects: names separated by commas (office3's desk lamp is `lamp` and
    // `lamp_2`).
    let names: Vec<&str> = object.split(',').collect();
    let ids: Vec<_> = scene
        .objects()
        .filter(|(_, o)| {
            names
                .iter()
                .any(|n| o.name == *n || o.name.starts_with(&format!("{n}.")))
        })
        .map(|(id, _)| id)
        .collect();
    if ids.is_empty() {
        return Err(format!("no object {object}"));
    }
    // Moved once each: not the parts whose parent moves them already (office3's
    // `chair1.leg.45.l` inside `chair1.leg.45`), or the object would be torn apart.
    let ids: Vec<_> = ids
        .iter()
        .copied()
        .filter(|&id| {
            let mut p = scene.get(id).and_then(|o| o.parent);
            while let Some(q) = p {
                if ids.contains(&q) {
                    return false;
                }
                p = scene.get(q).and_then(|o| o.parent);
            }
            true
        })
        .collect();
    let t = Instant::now();
    let input = from_scene(&scene);
    let loaded = solution
        .as_ref()
        .and_then(|f| std::fs::File::open(f).ok())
        .and_then(|f| Solver::read_solution(&input, &mut std::io::BufReader::new(f)).ok())
        .map(|mut s| {
            s.set_regather(settings.regather);
            s
        })
        .filter(|s| s.settings() == &settings);
    let mut s = match loaded {
        Some(s) => s,
        None => {
            let mut s = Solver::new(&input, settings).map_err(|e| e.to_string())?;
            s.solve();
            if let Some(f) = &solution {
                let file = std::fs::File::create(f).map_err(|e| format!("{f}: {e}"))?;
                s.write_solution(&mut std::io::BufWriter::new(file))
                    .map_err(|e| format!("{f}: {e}"))?;
            }
            s
        }
    };
    println!(
        "initial solve (or load): {:.2} s, {} links, {} elements",
        t.elapsed().as_secs_f64(),
        s.links().len(),
        s.elements().len()
    );
    let mut rows = Vec::new();
    for step in 1..=steps {
        for &id in &ids {
            if let Some(o) = scene.get_mut(id) {
                o.transform.translation += d;
            }
        }
        let input = from_scene(&scene);
        let t = Instant::now();
        let r = s.update(&input).map_err(|e| e.to_string())?;
        let t_update = t.elapsed().as_secs_f64();
        let first = s.iterate();
        let t_first = t.elapsed().as_secs_f64();
        let rest = s.solve();
        let iterations = rest.len() + 1;
        let t_conv = t.elapsed().as_secs_f64();
        for r in std::iter::once(&first).chain(&rest) {
            let t = r.timings;
            println!(
                "  iteration: fold {:5.1} ({} re-evaluated) refine {:6.1} ({:5} split) sort {:5.1} rows {:5.1} gather {:6.1} ms, residual {:.2e}, {} links gathered afresh",
                t.fold, r.reevaluated, t.refine, r.refined, t.sort, t.rows, t.gather, r.residual, r.gathered
            );
        }
        println!(
            "step {step:2}: update {:7.1} ms, first {:7.1} ms, converged {:8.1} ms ({iterations} it), links {} | visited {} removed {} kept inside {} re-evaluated {} (changed {}) created {} folded {} | sides {} | {:?}",
            1e3 * t_update,
            1e3 * t_first,
            1e3 * t_conv,
            s.links().len(),
            r.links_visited,
            r.links_removed,
            r.links_kept_inside,
            r.links_reevaluated,
            r.links_changed,
            r.links_created,
            r.links_folded + first.folded,
            r.sides_updated,
            r.timings,
        );
        rows.push((t_update, t_first, t_conv));
    }
    let median = |k: usize| {
        let mut v: Vec<f64> = rows.iter().map(|r| [r.0, r.1, r.2][k]).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!(
        "median: update {:.1} ms, first {:.1} ms, converged {:.1} ms",
        1e3 * median(0),
        1e3 * median(1),
        1e3 * median(2)
    );
    if scratch {
        let t = Instant::now();
        let mut f = Solver::new(&from_scene(&scene), settings).map_err(|e| e.to_string())?;
        f.solve();
        let ts = t.elapsed().as_secs_f64();
        println!(
            "from scratch: {:.2} s ({} links); ratio scratch / converged update {:.1}×",
            ts,
            f.links().len(),
            ts / median(2)
        );
    }
    Ok(())
}
