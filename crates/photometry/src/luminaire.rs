//! One luminaire, whichever file it came from: its distribution, its flux, its power and
//! its colour, as a scene and a report need them.

use std::sync::Arc;

use crate::distribution::Distribution;
use crate::{ies, ldt, Error};

/// A measured luminaire (DESIGN §4: a luminaire with an IES or EULUMDAT file overrides the
/// scene's own light nodes).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Luminaire {
    /// The name the file gives (`[LUMCAT]`/`[LUMINAIRE]`, or EULUMDAT line 9); may be empty.
    pub name: String,
    /// The luminous intensity distribution, cd (lamp flux, multipliers and ballast factor
    /// applied).
    pub distribution: Arc<Distribution>,
    /// The luminaire's luminous flux Φ = ∮ I dω, lm (the lamps' flux × the light output
    /// ratio for relative photometry).
    pub flux_lm: f64,
    /// The lamps' rated flux, lm; `None` for absolute photometry (IES lumens −1).
    pub lamp_flux_lm: Option<f64>,
    /// Input power, W (0 when the file does not say).
    pub watts: f64,
    /// Correlated colour temperature, K, when the file names one.
    pub cct_k: Option<f64>,
    /// The luminous opening the file gives (a point when it gives none).
    #[serde(default)]
    pub opening: Opening,
}

/// A luminaire's luminous opening, in its photometric frame: horizontal, through the
/// photometric centre, its length along C = 0°–180°, its width along C = 90°–270°
/// (LM-63-2002 §5.10 and EULUMDAT lines 16–17 alike). Light leaves it with the measured
/// distribution at every point, `I(γ, C) dA / A`: far away the same as from its centre,
/// near it softer and with penumbrae.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Opening {
    /// No size given: a point.
    #[default]
    Point,
    /// A rectangle, metres.
    Rectangle {
        /// Along C = 0°–180°.
        length_m: f64,
        /// Along C = 90°–270°.
        width_m: f64,
    },
    /// A disc, metres.
    Disc {
        /// Its diameter.
        diameter_m: f64,
    },
}

impl Opening {
    /// From IES LM-63's `width length` (metres; both negative: round, of that diameter;
    /// LM-63-2019's other signed shapes are taken as their bounding rectangles).
    pub fn from_ies(width_m: f64, length_m: f64) -> Opening {
        let (w, l) = (width_m, length_m);
        if !(w.is_finite() && l.is_finite()) || (w == 0.0 && l == 0.0) {
            Opening::Point
        } else if w < 0.0 && l < 0.0 {
            Opening::Disc {
                diameter_m: w.abs().max(l.abs()),
            }
        } else if w.abs() > 0.0 && l.abs() > 0.0 {
            Opening::Rectangle {
                length_m: l.abs(),
                width_m: w.abs(),
            }
        } else {
            Opening::Point
        }
    }

    /// From EULUMDAT's luminous area, lines 16–17: a length (or diameter) and a width
    /// (metres; a width of 0 is round).
    pub fn from_ldt(length_m: f64, width_m: f64) -> Opening {
        if !(length_m.is_finite() && width_m.is_finite()) || length_m <= 0.0 {
            Opening::Point
        } else if width_m <= 0.0 {
            Opening::Disc {
                diameter_m: length_m,
            }
        } else {
            Opening::Rectangle { length_m, width_m }
        }
    }

    /// Points that stand for the opening, with equal shares of its light, in the
    /// photometric frame's horizontal plane: `(x, z)` offsets, metres, `x` along C = 0°
    /// (local +X), `z` along local +Z (C = 270°). A `k × k'` grid of cell centres with
    /// cells at most `spacing_m` across (at most `max_per_side` a side; a disc keeps the
    /// grid points inside it). The centre alone for a point.
    pub fn sample_points(&self, spacing_m: f64, max_per_side: usize) -> Vec<[f64; 2]> {
        let per = |d: f64| ((d / spacing_m).ceil() as usize).clamp(1, max_per_side.max(1));
        let grid = |lx: f64, lz: f64| {
            let (nx, nz) = (per(lx), per(lz));
            let mut out = Vec::with_capacity(nx * nz);
            for j in 0..nz {
                for i in 0..nx {
                    out.push([
                        ((i as f64 + 0.5) / nx as f64 - 0.5) * lx,
                        ((j as f64 + 0.5) / nz as f64 - 0.5) * lz,
                    ]);
                }
            }
            out
        };
        match *self {
            Opening::Point => vec![[0.0, 0.0]],
            Opening::Rectangle { length_m, width_m } => grid(length_m, width_m),
            Opening::Disc { diameter_m } => {
                let r = 0.5 * diameter_m;
                let inside: Vec<[f64; 2]> = grid(diameter_m, diameter_m)
                    .into_iter()
                    .filter(|p| p[0] * p[0] + p[1] * p[1] <= r * r)
                    .collect();
                if inside.is_empty() {
                    vec![[0.0, 0.0]]
                } else {
                    inside
                }
            }
        }
    }
}

/// The flux integration's resolution (`n` of [`Distribution::flux`]: 0.5° cells).
const FLUX_CELLS: usize = 360;

impl Luminaire {
    /// The luminous efficacy, lm/W (`None` without a power).
    pub fn efficacy(&self) -> Option<f64> {
        (self.watts > 0.0).then(|| self.flux_lm / self.watts)
    }

    /// From a parsed IES file.
    pub fn from_ies(f: ies::Ies) -> Luminaire {
        let keyword = |names: &[&str]| {
            f.keywords
                .iter()
                .find(|(k, _)| names.iter().any(|n| k.eq_ignore_ascii_case(n)))
                .map(|(_, v)| v.clone())
        };
        let name = keyword(&["LUMCAT", "LUMINAIRE"]).unwrap_or_default();
        let cct_k = keyword(&["COLORTEMP", "_COLORTEMP", "CCT", "_CCT"])
            .as_deref()
            .and_then(kelvin)
            .or_else(|| keyword(&["LAMP", "LAMPCAT"]).as_deref().and_then(kelvin));
        let flux_lm = f.distribution.flux(FLUX_CELLS);
        Luminaire {
            name,
            flux_lm,
            lamp_flux_lm: f.lumens_per_lamp.map(|l| l * f.lamps as f64),
            watts: f.input_watts,
            cct_k,
            opening: Opening::from_ies(f.opening_m[0], f.opening_m[1]),
            distribution: Arc::new(f.distribution),
        }
    }

    /// From a parsed EULUMDAT file.
    pub fn from_ldt(f: ldt::Ldt) -> Luminaire {
        let flux_lm = f.distribution.flux(FLUX_CELLS);
        Luminaire {
            name: f.name.clone(),
            flux_lm,
            lamp_flux_lm: Some(f.lamps.iter().map(|l| l.flux_lm).sum()),
            watts: f.lamps.iter().map(|l| l.watts).sum(),
            cct_k: f.lamps.iter().find_map(|l| kelvin(&l.colour)),
            opening: Opening::from_ldt(f.luminous_area_m[0], f.luminous_area_m[1]),
            distribution: Arc::new(f.distribution),
        }
    }
}

/// Reads a photometric file's text: EULUMDAT when `file` ends in `.ldt` (any case), IES
/// LM-63 otherwise. `file` names it in errors (`file:line:column: …`).
pub fn read(file: &str, text: &str) -> Result<Luminaire, Error> {
    if file.to_ascii_lowercase().ends_with(".ldt") {
        ldt::parse(file, text).map(Luminaire::from_ldt)
    } else {
        ies::parse(file, text).map(Luminaire::from_ies)
    }
}

/// A colour temperature in a text (`4000`, `3000K`, `LED 4000 K`): the first number
/// between 1000 and 25 000.
pub(crate) fn kelvin(text: &str) -> Option<f64> {
    text.split(|c: char| !c.is_ascii_digit() && c != '.')
        .filter_map(|t| t.parse::<f64>().ok())
        .find(|t| (1000.0..=25000.0).contains(t))
}

/// The linear Rec. 709 colour of a blackbody-like source of correlated colour temperature
/// `t` (K, clamped to 1667–25 000), scaled to luminance 1 (DESIGN §4's weights), so that
/// `flux × colour` keeps the flux in lumens.
///
/// The chromaticity is Kim et al.'s cubic spline fit of the Planckian locus (Kim, Kim, Lee
/// & Kim, "Design of advanced color temperature control system for HDTV applications",
/// J. Korean Phys. Soc. 41, 2002): x(T) in two ranges, then y(x) in three; then
/// `X = x/y, Y = 1, Z = (1 − x − y)/y` and the XYZ → linear sRGB (Rec. 709, D65) matrix of
/// IEC 61966-2-1. Channels below 0 (outside the gamut) are clipped before the rescaling.
pub fn cct_to_rgb(t: f64) -> [f64; 3] {
    let t = t.clamp(1667.0, 25000.0);
    let (t1, t2, t3) = (1e3 / t, 1e6 / (t * t), 1e9 / (t * t * t));
    let x = if t <= 4000.0 {
        -0.2661239 * t3 - 0.2343589 * t2 + 0.8776956 * t1 + 0.179910
    } else {
        -3.0258469 * t3 + 2.1070379 * t2 + 0.2226347 * t1 + 0.240390
    };
    let y = if t <= 2222.0 {
        -1.1063814 * x * x * x - 1.34811020 * x * x + 2.18555832 * x - 0.20219683
    } else if t <= 4000.0 {
        -0.9549476 * x * x * x - 1.37418593 * x * x + 2.09137015 * x - 0.16748867
    } else {
        3.0817580 * x * x * x - 5.87338670 * x * x + 3.75112997 * x - 0.37001483
    };
    let (cx, cy, cz) = (x / y, 1.0, (1.0 - x - y) / y);
    let rgb = [
        (3.2404542 * cx - 1.5371385 * cy - 0.4985314 * cz).max(0.0),
        (-0.9692660 * cx + 1.8760108 * cy + 0.0415560 * cz).max(0.0),
        (0.0556434 * cx - 0.2040259 * cy + 1.0572252 * cz).max(0.0),
    ];
    let lum = 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2];
    rgb.map(|c| c / lum)
}
