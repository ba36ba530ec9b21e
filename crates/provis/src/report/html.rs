//! The report as one self-contained HTML page (no script, no external file): tables per
//! surface against the EN 12464-1 targets, each surface's plan in false colour with its
//! values, isolines and legend (inline SVG), the luminaire schedule, the Expert's
//! findings and the method. Laid out for the screen and for A4 print (Chromium's
//! `--print-to-pdf` makes the PDF of it).

use std::collections::HashMap;
use std::fmt::Write;

use super::plot::{self, false_colour, hex};
use super::{Report, SurfaceResult};

/// The page of `report`, with `images[k]` the PNG of `report.views[k]` (embedded).
pub fn page(report: &Report, images: &[Vec<u8>]) -> String {
    let mut h = String::with_capacity(64 * 1024);
    let title = format!("Lighting report — {}", esc(&report.scene));
    let _ = write!(
        h,
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <title>{title}</title><style>{STYLE}</style></head><body>\n\
         <header><h1>{title}</h1><p>{} · {}</p></header>\n",
        esc(&report.date),
        esc(&report.program)
    );
    summary(&mut h, report);
    for (k, s) in report.surfaces.iter().enumerate() {
        surface(&mut h, k, s);
    }
    views(&mut h, report, images);
    luminaires(&mut h, report);
    findings(&mut h, report);
    method(&mut h, report);
    h.push_str("</body></html>\n");
    h
}

const STYLE: &str = "body{font:14px/1.4 system-ui,sans-serif;color:#222;margin:2em auto;max-width:60em;padding:0 1em}\
h1{font-size:1.5em;margin:0}h2{font-size:1.2em;border-bottom:1px solid #bbb;margin-top:1.6em}\
h3{font-size:1.05em;margin:1.2em 0 .3em}header p{color:#555;margin:.2em 0 1em}\
table{border-collapse:collapse;margin:.5em 0}th,td{border:1px solid #ccc;padding:.2em .5em;text-align:right}\
th:first-child,td:first-child{text-align:left}th{background:#f2f2f2}\
.pass{color:#176b2c;font-weight:600}.fail{color:#b3261e;font-weight:600}\
section{break-inside:avoid}svg{display:block;margin:.3em 0}dl{display:grid;grid-template-columns:max-content auto;gap:.1em 1em}\
dt{color:#555}dd{margin:0}.note{color:#555;font-size:.9em}\
@page{size:A4;margin:15mm}@media print{body{margin:0;max-width:none}}";

/// HTML-escaped text.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Illuminance as a report prints it: whole lux, one decimal under 10 lx.
pub fn lux(v: f64) -> String {
    if v.abs() < 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.0}")
    }
}

fn verdict(pass: bool) -> &'static str {
    if pass {
        "<span class=\"pass\">meets</span>"
    } else {
        "<span class=\"fail\">fails</span>"
    }
}

fn summary(h: &mut String, r: &Report) {
    h.push_str("<section id=\"summary\"><h2>Calculation surfaces</h2>\n");
    if r.surfaces.is_empty() {
        h.push_str(
            "<p>The rules name no task area (<code>[[task-area]]</code>, docs/expert.md): \
             there is nothing to measure.</p></section>\n",
        );
        return;
    }
    h.push_str(
        "<table><tr><th>Surface</th><th>Quantity</th><th>Ē<sub>m</sub> lx</th>\
         <th>E<sub>min</sub> lx</th><th>E<sub>max</sub> lx</th><th>U<sub>0</sub></th>\
         <th>Required Ē<sub>m</sub></th><th>Required U<sub>0</sub></th><th>Result</th></tr>\n",
    );
    for s in &r.surfaces {
        let _ = writeln!(
            h,
            "<tr><td><a href=\"#{}\">{}</a></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>\
             <td>{:.2}</td><td>{}</td><td>{:.2}</td><td>{}</td></tr>",
            anchor(&s.name),
            esc(&s.name),
            esc(&s.quantity),
            lux(s.em_lux),
            lux(s.emin_lux),
            lux(s.emax_lux),
            s.u0,
            lux(s.required.em_lux),
            s.required.u0,
            verdict(s.em_pass && s.u0_pass)
        );
    }
    let _ = writeln!(
        h,
        "</table><p class=\"note\">Maintained values: the computed (new) illuminance × {} \
         (maintenance factor {:.2}). U<sub>0</sub> = E<sub>min</sub> / Ē. Grids per \
         EN 12464-1:2021 §5.2.3.</p></section>",
        esc(&r.maintenance),
        r.maintenance_factor
    );
}

fn anchor(name: &str) -> String {
    let a: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect();
    format!("surface-{a}")
}

/// Plan width and largest height, px.
const PLAN_W: f64 = 560.0;
const PLAN_H: f64 = 440.0;
const MARGIN: f64 = 8.0;
const LEGEND_H: f64 = 46.0;

fn surface(h: &mut String, k: usize, s: &SurfaceResult) {
    let g = &s.grid;
    let _ = writeln!(
        h,
        "<section class=\"surface\" id=\"{}\"><h3>{}</h3>\
         <p>{}: Ē<sub>m</sub> {} lx (required {}), E<sub>min</sub> {} lx, E<sub>max</sub> {} lx, \
         U<sub>0</sub> {:.2} (required {:.2}) — {}.</p>",
        anchor(&s.name),
        esc(&s.name),
        esc(&s.quantity),
        lux(s.em_lux),
        lux(s.required.em_lux),
        lux(s.emin_lux),
        lux(s.emax_lux),
        s.u0,
        s.required.u0,
        verdict(s.em_pass && s.u0_pass)
    );
    plan(h, k, s);
    let _ = writeln!(
        h,
        "<p class=\"note\">{} points of a {} × {} grid over {:.2} m × {:.2} m (spacing {:.3} m × \
         {:.3} m), {:.3} m above the origin; area {:.2} m². Plan seen from above: +x to the \
         right, +z down.</p></section>",
        s.points.len(),
        g.counts[0],
        g.counts[1],
        g.size_m[0],
        g.size_m[1],
        g.spacing_m[0],
        g.spacing_m[1],
        g.height_m,
        s.area_m2
    );
}

/// The plan of a surface: its cells in false colour with their values, isolines, the
/// task area's outline for a surrounding, and the legend.
fn plan(h: &mut String, k: usize, s: &SurfaceResult) {
    let g = &s.grid;
    let [o, u, v] = [g.origin, g.u, g.v];
    // Plane coordinates (a, b) → world (x, z).
    let world = |a: f64, b: f64| {
        (
            f64::from(o[0]) + f64::from(u[0]) * a + f64::from(v[0]) * b,
            f64::from(o[2]) + f64::from(u[2]) * a + f64::from(v[2]) * b,
        )
    };
    let [sa, sb] = g.spacing_m;
    let corners = [
        world(0.0, 0.0),
        world(g.size_m[0], 0.0),
        world(g.size_m[0], g.size_m[1]),
        world(0.0, g.size_m[1]),
    ];
    let (x0, x1) = extent(corners.iter().map(|c| c.0));
    let (z0, z1) = extent(corners.iter().map(|c| c.1));
    let scale = ((PLAN_W - 2.0 * MARGIN) / (x1 - x0).max(1e-6))
        .min((PLAN_H - 2.0 * MARGIN) / (z1 - z0).max(1e-6));
    let width = PLAN_W;
    let plan_h = (z1 - z0) * scale + 2.0 * MARGIN;
    let screen = |(x, z): (f64, f64)| (MARGIN + (x - x0) * scale, MARGIN + (z - z0) * scale);
    let at_plane = |a: f64, b: f64| screen(world(a, b));

    let hi = plot::scale_max(s.emax_lux);
    let _ = write!(
        h,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width:.0}\" height=\"{:.0}\" \
         viewBox=\"0 0 {width:.0} {:.0}\" role=\"img\" aria-label=\"{} in false colour\">",
        plan_h + LEGEND_H,
        plan_h + LEGEND_H,
        esc(&s.name)
    );
    // The cells.
    let cell_px = (sa * scale).min(sb * scale);
    let labels = cell_px >= 24.0;
    let font = (cell_px * 0.32).clamp(6.0, 11.0);
    for p in &s.points {
        let (a, b) = (f64::from(p.i) * sa, f64::from(p.j) * sb);
        let q = [
            at_plane(a, b),
            at_plane(a + sa, b),
            at_plane(a + sa, b + sb),
            at_plane(a, b + sb),
        ];
        let c = false_colour(p.lux / hi);
        let _ = write!(
            h,
            "<polygon points=\"{}\" fill=\"{}\" stroke=\"{}\" stroke-width=\"0.5\"/>",
            q.iter()
                .map(|(x, y)| format!("{x:.1},{y:.1}"))
                .collect::<Vec<_>>()
                .join(" "),
            hex(c),
            hex(c)
        );
        if labels {
            let (cx, cy) = at_plane(a + 0.5 * sa, b + 0.5 * sb);
            let dark =
                0.2126 * f64::from(c[0]) + 0.7152 * f64::from(c[1]) + 0.0722 * f64::from(c[2])
                    < 110.0;
            let _ = write!(
                h,
                "<text x=\"{cx:.1}\" y=\"{:.1}\" font-size=\"{font:.1}\" text-anchor=\"middle\" fill=\"{}\">{}</text>",
                cy + font * 0.35,
                if dark { "#fff" } else { "#000" },
                lux(p.lux)
            );
        }
    }
    // The isolines, through the cell centres.
    let values: HashMap<(u32, u32), f64> = s.points.iter().map(|p| ((p.i, p.j), p.lux)).collect();
    let levels = plot::levels(s.emin_lux, s.emax_lux, plot::ISOLINE_LEVELS);
    for &level in &levels {
        let segs = plot::isoline(
            g.counts[0],
            g.counts[1],
            |i, j| values.get(&(i as u32, j as u32)).copied(),
            level,
        );
        if segs.is_empty() {
            continue;
        }
        let centre = |(i, j): (f64, f64)| at_plane((i + 0.5) * sa, (j + 0.5) * sb);
        let mut d = String::new();
        for seg in &segs {
            let (p, q) = (centre(seg[0]), centre(seg[1]));
            let _ = write!(d, "M{:.1},{:.1}L{:.1},{:.1}", p.0, p.1, q.0, q.1);
        }
        let _ = write!(
            h,
            "<path d=\"{d}\" fill=\"none\" stroke=\"#111\" stroke-width=\"1.2\" class=\"isoline\" data-lux=\"{level}\"/>"
        );
        let m = centre(segs[segs.len() / 2][0]);
        let _ = write!(
            h,
            "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\" font-weight=\"600\" fill=\"#111\" \
             stroke=\"#fff\" stroke-width=\"2.5\" paint-order=\"stroke\">{}</text>",
            m.0 + 2.0,
            m.1 - 2.0,
            lux(level)
        );
    }
    // The surface's outline, and the task area a surrounding goes round.
    let outline = |h: &mut String, a0: f64, b0: f64, a1: f64, b1: f64, dash: &str| {
        let q = [
            at_plane(a0, b0),
            at_plane(a1, b0),
            at_plane(a1, b1),
            at_plane(a0, b1),
        ];
        let _ = write!(
            h,
            "<polygon points=\"{}\" fill=\"none\" stroke=\"#333\" stroke-width=\"1\"{dash}/>",
            q.iter()
                .map(|(x, y)| format!("{x:.1},{y:.1}"))
                .collect::<Vec<_>>()
                .join(" ")
        );
    };
    outline(h, 0.0, 0.0, g.size_m[0], g.size_m[1], "");
    if let Some([a0, b0, a1, b1]) = g.hole {
        outline(h, a0, b0, a1, b1, " stroke-dasharray=\"4 3\"");
    }
    legend(h, k, plan_h, hi, &levels);
    h.push_str("</svg>\n");
}

fn extent(v: impl Iterator<Item = f64>) -> (f64, f64) {
    v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    })
}

/// The legend under a plan: the scale from 0 to `hi` lux, its round ticks and the
/// isoline levels.
fn legend(h: &mut String, k: usize, y: f64, hi: f64, levels: &[f64]) {
    legend_in(h, k, y, hi, levels, "lx");
}

/// [`legend`] in `unit`.
fn legend_in(h: &mut String, k: usize, y: f64, hi: f64, levels: &[f64], unit: &str) {
    let (x0, w, bar) = (MARGIN, PLAN_W - 2.0 * MARGIN - 40.0, 12.0);
    let _ = write!(h, "<defs><linearGradient id=\"fc{k}\">");
    for n in 0..=12 {
        let t = f64::from(n) / 12.0;
        let _ = write!(
            h,
            "<stop offset=\"{t:.4}\" stop-color=\"{}\"/>",
            hex(false_colour(t))
        );
    }
    let _ = write!(
        h,
        "</linearGradient></defs><rect x=\"{x0}\" y=\"{:.1}\" width=\"{w}\" height=\"{bar}\" fill=\"url(#fc{k})\" stroke=\"#333\" stroke-width=\"0.5\"/>",
        y + 6.0
    );
    let step = plot::nice_step(hi, 5);
    let mut t = 0.0;
    while t <= hi * (1.0 + 1e-9) {
        let x = x0 + w * t / hi;
        let _ = write!(
            h,
            "<line x1=\"{x:.1}\" x2=\"{x:.1}\" y1=\"{:.1}\" y2=\"{:.1}\" stroke=\"#333\"/>\
             <text x=\"{x:.1}\" y=\"{:.1}\" font-size=\"10\" text-anchor=\"middle\">{}</text>",
            y + 6.0 + bar,
            y + 10.0 + bar,
            y + 21.0 + bar,
            tick(t, step)
        );
        t += step;
    }
    for &l in levels {
        let x = x0 + w * l / hi;
        let _ = write!(
            h,
            "<line x1=\"{x:.1}\" x2=\"{x:.1}\" y1=\"{:.1}\" y2=\"{:.1}\" stroke=\"#111\" stroke-width=\"1.5\"/>",
            y + 4.0,
            y + 8.0 + bar
        );
    }
    let _ = write!(
        h,
        "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\">{unit}</text>",
        x0 + w + 8.0,
        y + 6.0 + bar * 0.8
    );
}

/// A legend tick: as many decimals as the step needs.
fn tick(t: f64, step: f64) -> String {
    let digits = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    format!("{t:.digits$}")
}

fn views(h: &mut String, r: &Report, images: &[Vec<u8>]) {
    use base64::Engine;
    if r.views.is_empty() {
        return;
    }
    h.push_str("<section id=\"views\"><h2>Views in false colour</h2>\n");
    for (k, (v, png)) in r.views.iter().zip(images).enumerate() {
        let title = if v.description.is_empty() {
            v.name.clone()
        } else {
            format!("{} ({})", v.description, v.name)
        };
        let _ = write!(
            h,
            "<h3>{}</h3><img alt=\"{} in false colour\" width=\"{}\" height=\"{}\" \
             src=\"data:image/png;base64,{}\">",
            esc(&title),
            esc(&v.name),
            v.width,
            v.height,
            base64::engine::general_purpose::STANDARD.encode(png)
        );
        let _ = write!(
            h,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{PLAN_W:.0}\" height=\"{LEGEND_H:.0}\">"
        );
        legend_in(h, 100 + k, 0.0, v.scale_max_cd_m2, &[], "cd/m²");
        let _ = writeln!(
            h,
            "</svg><p class=\"note\">Luminance of the surfaces seen (their illuminance gathered \
             at each pixel's point, L = (ρE + M)/π), {} × {} pixels from ({:.2}, {:.2}, {:.2}); mean \
             {:.1} cd/m², largest {:.0} cd/m² (the scale clips above {} cd/m²).</p>",
            v.width,
            v.height,
            v.eye[0],
            v.eye[1],
            v.eye[2],
            v.mean_cd_m2,
            v.max_cd_m2,
            tick(v.scale_max_cd_m2, plot::nice_step(v.scale_max_cd_m2, 5))
        );
    }
    h.push_str("</section>\n");
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("—".into(), |v| format!("{v:.digits$}"))
}

fn luminaires(h: &mut String, r: &Report) {
    let l = &r.luminaires;
    h.push_str("<section id=\"luminaires\"><h2>Luminaire schedule</h2>\n");
    if l.types.is_empty() {
        h.push_str(
            "<p>No luminaire: the scene is lit by daylight only, or not at all.</p></section>\n",
        );
        return;
    }
    h.push_str(
        "<table><tr><th>Type</th><th>Count</th><th>W each</th><th>lm each</th><th>lm/W</th>\
         <th>MF</th><th>CCT K</th><th>Photometry</th><th>Instances</th></tr>\n",
    );
    for t in &l.types {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:.0}</td><td>{}</td><td>{}</td><td>{}</td>\
             <td>{}</td><td>{}</td></tr>",
            esc(&t.name),
            t.count,
            opt(t.power_w, 1),
            t.flux_lm,
            opt(t.efficacy_lm_per_w, 0),
            opt(t.maintenance_factor, 2),
            opt(t.cct_k, 0),
            esc(&match (&t.photometry, &t.catalogue) {
                (Some(f), Some(c)) => format!("{f} ({c})"),
                (Some(f), None) => f.clone(),
                _ => "—".into(),
            }),
            esc(&t.objects.join(", "))
        );
    }
    let _ = writeln!(
        h,
        "<tr><th>Total</th><th>{}</th><th>{:.1} W</th><th>{:.0} lm</th><th>{}</th>\
         <th colspan=\"4\"></th></tr></table>",
        l.count,
        l.power_w,
        l.flux_lm,
        if l.power_w > 0.0 {
            format!("{:.0}", l.flux_lm / l.power_w)
        } else {
            "—".into()
        }
    );
    if l.unknown_power > 0 {
        let _ = writeln!(
            h,
            "<p class=\"note\">{} luminaire(s) declare no power (<code>provis:power-w</code>): \
             the totals leave them out.</p>",
            l.unknown_power
        );
    }
    match (l.area_m2, l.power_density_w_m2) {
        (Some(a), Some(d)) => {
            let _ = writeln!(
                h,
                "<p>Power density {d:.2} W/m² over {a:.2} m² of working plane; normalised \
                 {} W/m²/100 lx.</p>",
                opt(l.normalised_w_m2_100lx, 2)
            );
        }
        _ => h.push_str(
            "<p class=\"note\">No working plane (a task area with <code>height_m</code> over a \
             floor): no power density.</p>",
        ),
    }
    h.push_str("</section>\n");
}

fn findings(h: &mut String, r: &Report) {
    let e = &r.expert;
    h.push_str("<section id=\"expert\"><h2>The Expert's check</h2>\n");
    if e.findings.is_empty() {
        h.push_str("<p>No findings.</p>");
    } else {
        h.push_str(
            "<table><tr><th>Severity</th><th>Rule</th><th>Objects</th><th>Finding</th></tr>\n",
        );
        for f in &e.findings {
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td>{}</td><td>{}</td><td style=\"text-align:left\">{}</td></tr>",
                f.severity.as_str(),
                esc(&f.rule),
                esc(&f.objects.join(", ")),
                esc(&f.message)
            );
        }
        h.push_str("</table>");
    }
    let _ = write!(
        h,
        "<p>Passed: {}.</p>",
        if e.passed.is_empty() {
            "none".into()
        } else {
            esc(&e.passed.join(", "))
        }
    );
    for s in &e.skipped {
        let _ = write!(
            h,
            "<p class=\"note\">Not run: {} ({}).</p>",
            esc(&s.rule),
            esc(&s.reason)
        );
    }
    h.push_str("</section>\n");
}

fn method(h: &mut String, r: &Report) {
    let m = &r.method;
    let _ = writeln!(
        h,
        "<section id=\"method\"><h2>Method</h2><dl>\
         <dt>Engine</dt><dd>{}</dd><dt>Basis</dt><dd>{}</dd>\
         <dt>Accuracy</dt><dd>{:.1e}</dd><dt>Residual</dt><dd>{:.2e}</dd>\
         <dt>Iterations</dt><dd>{}</dd><dt>Convergence</dt><dd>{}</dd>\
         <dt>Hierarchy</dt><dd>{} elements, {} links</dd><dt>Solve time</dt><dd>{:.2} s</dd>\
         <dt>Grid points</dt><dd>{}</dd></dl></section>",
        esc(&m.engine),
        esc(&m.basis),
        m.accuracy,
        m.residual,
        m.iterations,
        if m.converged {
            "converged".to_string()
        } else {
            format!("not converged ({})", esc(&m.stop))
        },
        m.elements,
        m.links,
        m.seconds,
        esc(&m.points)
    );
}
