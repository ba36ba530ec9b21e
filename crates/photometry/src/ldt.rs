//! EULUMDAT photometric files (`.ldt`), the line-by-line format of European luminaire data:
//!
//! ```text
//!  1 company          2 Ityp            3 Isym (0–4)      4 Mc (C planes)
//!  5 Dc               6 Ng (γ angles)   7 Dg              8 report number
//!  9 luminaire name  10 luminaire number 11 file name     12 date, user
//! 13–15 luminaire length, width, height (mm)   16–21 luminous area sizes (mm)
//! 22 DFF (%)         23 LORL (%)        24 conversion factor    25 tilt (°)
//! 26 n lamp sets, then n lines each of: lamps, type, total flux (lm), colour temperature,
//!    colour rendering, wattage (W)
//! 27 ten direct ratios       28 Mc C angles       29 Ng γ angles
//! 30 intensities, cd/klm: the planes Isym keeps (all; C0; C0–C180; C90–C270; C0–C90),
//!    each with its Ng values
//! ```
//!
//! One value per line, numbers with a decimal point or a decimal comma. The intensities are
//! per 1000 lm of lamp flux: I = value × Φ_lamps / 1000 × the conversion factor, Φ_lamps the
//! first lamp set's total flux. (A file with 0 or a negative flux — absolute photometry
//! written by some tools — keeps the values as candela.)

use crate::distribution::{Distribution, Symmetry, System};
use crate::Error;

/// A lamp set of line 26.
#[derive(Clone, Debug, PartialEq)]
pub struct LampSet {
    /// Number of lamps.
    pub count: f64,
    /// Lamp type.
    pub kind: String,
    /// Total luminous flux of the set, lm.
    pub flux_lm: f64,
    /// Colour appearance or temperature, as written.
    pub colour: String,
    /// Colour rendering group or index, as written.
    pub rendering: String,
    /// Wattage including the ballast, W.
    pub watts: f64,
}

/// A parsed EULUMDAT file.
#[derive(Clone, Debug, PartialEq)]
pub struct Ldt {
    /// Line 1: the company.
    pub company: String,
    /// Line 9: the luminaire's name.
    pub name: String,
    /// Lines 13–15: the luminaire's length (or diameter), width and height, metres.
    pub size_m: [f64; 3],
    /// Lines 16–17: the luminous area's length (or diameter) and width, metres.
    pub luminous_area_m: [f64; 2],
    /// Line 23: the light output ratio of the luminaire, %.
    pub lor_percent: f64,
    /// Line 25: the tilt of the luminaire during measurement, degrees.
    pub tilt_deg: f64,
    /// Line 26: the lamp sets.
    pub lamps: Vec<LampSet>,
    /// The intensity distribution, cd.
    pub distribution: Distribution,
}

/// The lines of the file, read one after the other.
struct Lines<'a> {
    file: &'a str,
    lines: Vec<&'a str>,
    next: usize,
}

impl<'a> Lines<'a> {
    fn err(&self, line: usize, message: String) -> Error {
        Error {
            file: self.file.to_string(),
            line,
            column: 1,
            message,
        }
    }

    /// The next line's text (trimmed) and its 1-based number.
    fn text(&mut self, what: &str) -> Result<(&'a str, usize), Error> {
        let Some(t) = self.lines.get(self.next) else {
            return Err(self.err(
                self.lines.len().max(1),
                format!("the file ends before {what}"),
            ));
        };
        self.next += 1;
        Ok((t.trim(), self.next))
    }

    /// The next line as a number (a decimal comma read as a point).
    fn number(&mut self, what: &str) -> Result<(f64, usize), Error> {
        let (t, line) = self.text(what)?;
        match t.replace(',', ".").parse::<f64>() {
            Ok(v) if v.is_finite() => Ok((v, line)),
            _ => Err(self.err(line, format!("{what}: expected a number, found '{t}'"))),
        }
    }

    /// The next line as a whole number from `min` to `max`.
    fn count(&mut self, what: &str, min: f64, max: f64) -> Result<usize, Error> {
        let (v, line) = self.number(what)?;
        if v.fract() != 0.0 || v < min || v > max {
            return Err(self.err(
                line,
                format!("{what} = {v}: expected a whole number from {min} to {max}"),
            ));
        }
        Ok(v as usize)
    }
}

/// Reads an EULUMDAT file's text; `file` names it in errors.
pub fn parse(file: &str, text: &str) -> Result<Ldt, Error> {
    let mut r = Lines {
        file,
        lines: text.trim_start_matches('\u{feff}').lines().collect(),
        next: 0,
    };
    let company = r.text("the company (line 1)")?.0.to_string();
    r.count("the type indicator Ityp (line 2)", 0.0, 3.0)?;
    let isym = r.count("the symmetry indicator Isym (line 3)", 0.0, 4.0)?;
    let mc = r.count("the number of C planes Mc (line 4)", 1.0, 3600.0)?;
    r.number("the distance between C planes Dc (line 5)")?;
    let ng = r.count("the number of γ angles Ng (line 6)", 1.0, 3600.0)?;
    r.number("the distance between γ angles Dg (line 7)")?;
    r.text("the report number (line 8)")?;
    let name = r.text("the luminaire's name (line 9)")?.0.to_string();
    for what in [
        "the luminaire number (line 10)",
        "the file name (line 11)",
        "the date (line 12)",
    ] {
        r.text(what)?;
    }
    let mut size_m = [0.0; 3];
    for (slot, what) in size_m.iter_mut().zip([
        "the length (line 13)",
        "the width (line 14)",
        "the height (line 15)",
    ]) {
        *slot = r.number(what)?.0 / 1000.0;
    }
    let mut luminous_area_m = [0.0; 2];
    for (slot, what) in luminous_area_m.iter_mut().zip([
        "the luminous area's length (line 16)",
        "the luminous area's width (line 17)",
    ]) {
        *slot = r.number(what)?.0 / 1000.0;
    }
    for k in 18..=22 {
        r.number(&format!("line {k}"))?;
    }
    let lor_percent = r.number("the light output ratio LORL (line 23)")?.0;
    let (conversion, cl) = r.number("the conversion factor (line 24)")?;
    if conversion <= 0.0 {
        return Err(r.err(
            cl,
            format!("conversion factor = {conversion}: expected a positive number"),
        ));
    }
    let tilt_deg = r.number("the tilt (line 25)")?.0;
    let n = r.count("the number of lamp sets (line 26)", 1.0, 20.0)?;
    // Six blocks of n lines each (26a–26f).
    let mut fields: Vec<Vec<(String, usize)>> = Vec::with_capacity(6);
    for what in [
        "numbers of lamps",
        "lamp types",
        "lamp fluxes",
        "colours",
        "colour renderings",
        "wattages",
    ] {
        let mut block = Vec::with_capacity(n);
        for k in 0..n {
            let (t, line) = r.text(&format!("the {what} (set {})", k + 1))?;
            block.push((t.to_string(), line));
        }
        fields.push(block);
    }
    let num = |r: &Lines, (t, line): &(String, usize), what: &str| -> Result<f64, Error> {
        match t.replace(',', ".").parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(r.err(*line, format!("{what}: expected a number, found '{t}'"))),
        }
    };
    let mut lamps = Vec::with_capacity(n);
    let [counts, kinds, fluxes, colours, renderings, watts] = &fields[..] else {
        unreachable!("six blocks were read");
    };
    for k in 0..n {
        lamps.push(LampSet {
            count: num(&r, &counts[k], "the number of lamps")?.abs(),
            kind: kinds[k].0.clone(),
            flux_lm: num(&r, &fluxes[k], "the lamps' total flux")?,
            colour: colours[k].0.clone(),
            rendering: renderings[k].0.clone(),
            watts: num(&r, &watts[k], "the wattage")?,
        });
    }
    for k in 1..=10 {
        r.number(&format!("direct ratio {k} (line 27)"))?;
    }
    let read_angles = |r: &mut Lines, count: usize, what: &str| -> Result<Vec<f64>, Error> {
        let mut out: Vec<f64> = Vec::with_capacity(count);
        for _ in 0..count {
            let (v, line) = r.number(what)?;
            if out.last().is_some_and(|&p| v < p) {
                return Err(r.err(
                    line,
                    format!(
                        "{what} {v} after {}: the angles must increase",
                        out[out.len() - 1]
                    ),
                ));
            }
            out.push(v);
        }
        Ok(out)
    };
    let c_line = r.next + 1;
    let c_angles = read_angles(&mut r, mc, "a C angle (line 28)")?;
    let angles = read_angles(&mut r, ng, "a γ angle (line 29)")?;
    // The planes Isym keeps, of the C angles listed (all Mc of them, 0° to under 360°).
    let (symmetry, range) = match isym {
        0 => (Symmetry::None, (0.0, 360.0)),
        1 => (Symmetry::Rotational, (c_angles[0], c_angles[0])),
        2 => (Symmetry::C0C180, (0.0, 180.0)),
        3 => (Symmetry::C90C270, (90.0, 270.0)),
        _ => (Symmetry::Quadrant, (0.0, 90.0)),
    };
    let planes: Vec<f64> = c_angles
        .iter()
        .copied()
        .filter(|&c| c >= range.0 - 1e-6 && c <= range.1 + 1e-6)
        .collect();
    let first = planes.first().copied();
    let count = planes.len();
    let ends_ok = match symmetry {
        Symmetry::None | Symmetry::Rotational => count >= 1,
        _ => {
            first.is_some_and(|f| (f - range.0).abs() < 1e-6)
                && (planes[count - 1] - range.1).abs() < 1e-6
        }
    };
    if !ends_ok {
        return Err(r.err(
            c_line,
            format!(
                "the C angles do not hold the planes {}° to {}° that Isym = {isym} keeps",
                range.0, range.1
            ),
        ));
    }
    let flux = lamps[0].flux_lm;
    let scale = if flux > 0.0 {
        flux / 1000.0 * conversion
    } else {
        conversion
    };
    let mut candela = Vec::with_capacity(count * ng);
    for plane in &planes {
        for angle in &angles {
            let (v, line) = r.number(&format!(
                "the intensity of plane {plane} at γ {angle} (line 30)"
            ))?;
            if v < 0.0 {
                return Err(r.err(
                    line,
                    format!("intensity {v}: expected a non-negative number"),
                ));
            }
            candela.push(v * scale);
        }
    }
    Ok(Ldt {
        company,
        name,
        size_m,
        luminous_area_m,
        lor_percent,
        tilt_deg,
        lamps,
        distribution: Distribution {
            system: System::C,
            planes,
            angles,
            candela,
            symmetry,
        },
    })
}
