//! Shadow-ray throughput of the BVH on a real scene: the rays per second, to know how far
//! the solver is from the ray-casting limit.
//!
//! `cargo run --release -p radiosity --example ray_bench -- <scene> [--rays N] [--repeat K] [--brute]`
//!
//! `--brute` also tests every segment against every polygon and counts the segments on
//! which the BVH and the brute force disagree (rounding at box faces and triangle edges
//! lets a grazing hit go either way).
//!
//! Segments join points of pseudo-random pairs of the scene's polygons (a fixed
//! generator, so every run casts the same rays) with both end polygons excluded, as the
//! form factors cast them; prints the build time, the median over `K` passes of the
//! rays per second on one thread, and the number of blocked segments (a checksum: it
//! must not change when the traversal is optimised).

use std::process::ExitCode;
use std::time::Instant;

use radiosity::bvh::Bvh;
use radiosity::geometry::Polygon;

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("ray_bench: {e}");
            ExitCode::FAILURE
        }
    }
}

/// SplitMix64: a small deterministic generator.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }
}

fn run() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let path = args.next().ok_or("missing scene")?;
    let (mut rays, mut repeat, mut brute) = (2_000_000usize, 5usize, false);
    while let Some(a) = args.next() {
        let mut num = |flag: &str| -> Result<usize, String> {
            let v = args.next().ok_or(format!("{flag} needs a value"))?;
            v.parse().map_err(|_| format!("{flag}: not a number: {v}"))
        };
        match a.as_str() {
            "--rays" => rays = num("--rays")?,
            "--repeat" => repeat = num("--repeat")?.max(1),
            "--brute" => brute = true,
            _ => return Err(format!("unknown argument {a}")),
        }
    }
    let scene = scene::load(std::path::Path::new(&path)).map_err(|e| format!("{path}: {e}"))?;
    let input = radiosity::from_scene(&scene);
    let polygons: Vec<Polygon> = input
        .patches
        .iter()
        .map(|p| Polygon::new(&p.vertices[..p.len as usize]))
        .collect();
    if polygons.len() < 2 {
        return Err("the scene needs two polygons".into());
    }
    let t = Instant::now();
    let bvh = Bvh::build(&polygons);
    let build = t.elapsed().as_secs_f64();
    let mut rng = Rng(0x5EED);
    let n = polygons.len() as u64;
    let segments: Vec<_> = (0..rays)
        .map(|_| {
            let (a, b) = (rng.next() % n, rng.next() % n);
            let mut at = |p: &Polygon| {
                let (mut s, mut t) = (rng.unit(), rng.unit());
                if p.is_triangle() && s + t > 1.0 {
                    (s, t) = (1.0 - s, 1.0 - t);
                }
                p.point(s, t)
            };
            let from = at(&polygons[a as usize]);
            let to = at(&polygons[b as usize]);
            (from, to - from, [a as u32, b as u32])
        })
        .collect();
    let mut rates = Vec::new();
    let mut blocked = 0usize;
    for _ in 0..repeat {
        let t = Instant::now();
        blocked = segments
            .iter()
            .filter(|(o, d, ex)| bvh.occluded(*o, *d, 1e-4, 1.0 - 1e-4, *ex))
            .count();
        rates.push(rays as f64 / t.elapsed().as_secs_f64());
    }
    rates.sort_by(f64::total_cmp);
    if brute {
        use radiosity::bvh::hit_triangle;
        let (lo, hi) = (1e-4, 1.0 - 1e-4);
        let disagree = segments
            .iter()
            .filter(|(o, d, ex)| {
                let b = polygons.iter().enumerate().any(|(i, p)| {
                    let v = p.vertices;
                    !ex.contains(&(i as u32))
                        && (hit_triangle(v[0], v[1], v[2], *o, *d, lo, hi)
                            || (p.len == 4 && hit_triangle(v[0], v[2], v[3], *o, *d, lo, hi)))
                });
                let v = bvh.occluded(*o, *d, lo, hi, *ex);
                b != v
            })
            .count();
        println!("brute force: {disagree} of {rays} segments disagree with the BVH");
    }
    println!(
        "{path}: {} polygons, build {:.1} ms; {rays} segments: median {:.2} M rays/s on one thread (min {:.2}, max {:.2}), {blocked} blocked",
        polygons.len(),
        build * 1e3,
        rates[rates.len() / 2] / 1e6,
        rates[0] / 1e6,
        rates[rates.len() - 1] / 1e6
    );
    Ok(())
}
