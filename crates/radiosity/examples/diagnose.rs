//! Diagnoses energy creation: runs `N` iterations on a scene and prints the leaves with
//! the largest form-factor row sums (`ΣK`) and the links that make them up.
//!
//! `cargo run --release -p radiosity --example diagnose -- <scene> [iterations] [top]`

use radiosity::link::Node;
use radiosity::{from_scene, Settings, Solver};

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .expect("usage: diagnose <scene> [iterations] [top]");
    let iterations: usize = args.next().map_or(20, |s| s.parse().expect("a number"));
    let top: usize = args.next().map_or(8, |s| s.parse().expect("a number"));
    let scene = scene::load(std::path::Path::new(&path)).expect("scene loads");
    let input = from_scene(&scene);
    let mut s = Solver::new(&input, Settings::default()).expect("valid input");
    println!("coincident pairs: {}", s.coincident_pairs());
    for _ in 0..iterations {
        let r = s.iterate();
        println!(
            "it {}: residual {:.2e} links {} clamped {} leaving/emitted {:.4}",
            r.iteration,
            r.residual,
            r.links,
            r.clamped,
            r.energy.leaving_before[0] / r.energy.emitted[0].max(1e-30)
        );
    }
    // Where does radiosity still grow? Ten more iterations, largest growth of A·B.
    let before: Vec<f32> = s.elements().iter().map(|e| e.b[0]).collect();
    for _ in 0..10 {
        let r = s.iterate();
        println!(
            "it {}: residual {:.2e} clamped {}",
            r.iteration, r.residual, r.clamped
        );
    }
    let mut growth: Vec<(f32, usize)> = s
        .elements()
        .iter()
        .enumerate()
        .filter(|(i, e)| e.is_leaf() && *i < before.len())
        .map(|(i, e)| ((e.b[0] - before[i]) * e.polygon.area, i))
        .collect();
    growth.sort_by(|a, b| b.0.total_cmp(&a.0));
    for (g, i) in growth.iter().take(top) {
        let e = &s.elements()[*i];
        println!(
            "grows: leaf {i} side {} ΔB·A {g:.3e} B {:.1} -> {:.1} area {:.2e} centroid {:?}",
            e.side,
            before[*i],
            e.b[0],
            e.polygon.area,
            e.polygon.centroid()
        );
    }
    let sums = s.leaf_form_factor_sums();
    let mut order: Vec<usize> = (0..sums.len()).collect();
    order.sort_by(|&a, &b| sums[b].total_cmp(&sums[a]));
    let els = s.elements();
    let over = sums.iter().filter(|&&k| k > 1.05).count();
    println!("leaves with ΣK > 1.05: {over}");
    for &i in order.iter().take(top) {
        let e = &els[i];
        println!(
            "leaf {i} side {} depth {} area {:.2e} ΣK {:.3} centroid {:?} normal {:?}",
            e.side,
            e.depth,
            e.polygon.area,
            sums[i],
            e.polygon.centroid(),
            e.polygon.normal
        );
        // The chain of ancestors and their links, largest K first.
        let mut chain = vec![i as u32];
        while els[*chain.last().unwrap() as usize].parent != u32::MAX {
            chain.push(els[*chain.last().unwrap() as usize].parent);
        }
        let mut ls: Vec<_> = s
            .links()
            .iter()
            .filter(|l| matches!(l.receiver, Node::Element(r) if chain.contains(&r.0)))
            .filter(|l| l.is_element_link())
            .collect();
        ls.sort_by(|a, b| b.k.total_cmp(&a.k));
        for l in ls.iter().take(6) {
            let Node::Element(src) = l.source else {
                continue;
            };
            let se = &els[src.0 as usize];
            println!(
                "    K {:.3} V {:.2} from side {} depth {} area {:.2e} centroid {:?} normal {:?}",
                l.k,
                l.visibility,
                se.side,
                se.depth,
                se.polygon.area,
                se.polygon.centroid(),
                se.polygon.normal
            );
        }
    }
}
