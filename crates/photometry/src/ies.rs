//! IES LM-63 photometric files (1986, 1991, 1995, 2002 and 2019 editions; ANSI/IES
//! LM-63-2002 §5 for the layout).
//!
//! ```text
//! IESNA:LM-63-2002                      (absent in 1986 files)
//! [KEYWORD] text …                      (and, in older files, free text lines)
//! TILT=NONE | TILT=INCLUDE | TILT=file
//!   (INCLUDE: geometry, N, N angles, N multipliers)
//! lamps  lumens/lamp  multiplier  n_vertical  n_horizontal  type  units  width  length  height
//! ballast-factor  future-use  input-watts
//! n_vertical angles, n_horizontal angles, n_horizontal × n_vertical candela values
//! ```
//!
//! Numbers are separated by blanks, commas or line ends. `lumens/lamp = −1` is absolute
//! photometry (the candela values are the luminaire's own); otherwise they are relative to
//! the rated lamp lumens given. The candela multiplier and the ballast factor multiply
//! every value; a TILT table is kept for the caller (the lamp's output against its tilt).

use crate::distribution::{Distribution, Symmetry, System};
use crate::Error;

/// The candela multiplier's tilt table (`TILT=INCLUDE`, or a file the caller read).
#[derive(Clone, Debug, PartialEq)]
pub struct Tilt {
    /// Lamp-to-luminaire geometry (1: vertical base-up or -down, 2: horizontal along the
    /// 0° plane, 3: horizontal along the 90° plane).
    pub geometry: u32,
    /// Tilt angles, degrees.
    pub angles: Vec<f64>,
    /// The multiplier at each angle.
    pub factors: Vec<f64>,
}

/// A parsed IES file.
#[derive(Clone, Debug, PartialEq)]
pub struct Ies {
    /// The edition named on the first line (`IESNA:LM-63-2002`), if any.
    pub format: Option<String>,
    /// The keyword lines (`[MANUFAC]`, `[LUMCAT]`, …) as (keyword, text), in order.
    pub keywords: Vec<(String, String)>,
    /// `TILT=`: `None` for `NONE`, else the table (`INCLUDE`) or the file named.
    pub tilt: Option<TiltSpec>,
    /// Number of lamps.
    pub lamps: u32,
    /// Rated lumens per lamp; `None` for absolute photometry (−1).
    pub lumens_per_lamp: Option<f64>,
    /// The luminous opening: width, length, height, metres (negative: round, as the file
    /// says; LM-63 §5.10).
    pub opening_m: [f64; 3],
    /// Ballast factor (already applied to the distribution).
    pub ballast_factor: f64,
    /// Input watts.
    pub input_watts: f64,
    /// The intensity distribution, cd (multiplier and ballast factor applied).
    pub distribution: Distribution,
}

/// What `TILT=` says.
#[derive(Clone, Debug, PartialEq)]
pub enum TiltSpec {
    /// `TILT=INCLUDE`: the table follows in the file.
    Include(Tilt),
    /// `TILT=<file>`: a table in another file (read by the caller, relative to this one).
    File(String),
}

/// A token of the numeric part: its text and its 1-based line and column.
struct Tok<'a> {
    text: &'a str,
    line: usize,
    column: usize,
}

/// Reads an IES file's text; `file` names it in errors.
pub fn parse(file: &str, text: &str) -> Result<Ies, Error> {
    let err = |line: usize, column: usize, message: String| Error {
        file: file.to_string(),
        line,
        column,
        message,
    };
    let lines: Vec<&str> = text.lines().collect();
    let mut format = None;
    let mut keywords = Vec::new();
    let mut at = 0;
    if let Some(first) = lines.first() {
        let t = first.trim_start_matches('\u{feff}').trim();
        if t.starts_with("IESNA") {
            format = Some(t.to_string());
            at = 1;
        }
    }
    // The header: keywords (and older files' free text) up to the TILT line.
    let tilt_line = loop {
        let Some(line) = lines.get(at) else {
            return Err(err(
                lines.len().max(1),
                1,
                "no TILT= line: not an IES LM-63 file".into(),
            ));
        };
        let t = line.trim();
        if let Some(rest) = t.strip_prefix("TILT=").or_else(|| t.strip_prefix("TILT =")) {
            break (at, rest.trim().to_string());
        }
        if let Some(body) = t.strip_prefix('[') {
            if let Some((k, v)) = body.split_once(']') {
                keywords.push((k.trim().to_string(), v.trim().to_string()));
            }
        }
        at += 1;
    };
    // The numbers after the TILT line, with their places.
    let mut toks = Vec::new();
    for (k, line) in lines.iter().enumerate().skip(tilt_line.0 + 1) {
        let mut col = 0;
        for piece in line.split(|c: char| c.is_whitespace() || c == ',') {
            if !piece.is_empty() {
                toks.push(Tok {
                    text: piece,
                    line: k + 1,
                    column: col + 1,
                });
            }
            col += piece.chars().count() + 1;
        }
    }
    let mut r = Numbers {
        file,
        toks: &toks,
        next: 0,
        end: lines.len().max(1),
    };
    let tilt = match tilt_line.1.as_str() {
        "NONE" => None,
        "INCLUDE" => {
            let geometry = r.count("the lamp-to-luminaire geometry", 3.0)? as u32;
            let n = r.count("the number of tilt angles", 1000.0)?;
            let mut angles = Vec::with_capacity(n);
            for _ in 0..n {
                angles.push(r.number("a tilt angle")?.0);
            }
            let mut factors = Vec::with_capacity(n);
            for _ in 0..n {
                factors.push(r.number("a tilt multiplier")?.0);
            }
            Some(TiltSpec::Include(Tilt {
                geometry,
                angles,
                factors,
            }))
        }
        name if !name.is_empty() => Some(TiltSpec::File(name.to_string())),
        _ => {
            return Err(err(
                tilt_line.0 + 1,
                1,
                "TILT= names nothing (NONE, INCLUDE or a file)".into(),
            ))
        }
    };
    let lamps = r.count("the number of lamps", 1e4)? as u32;
    let (lumens, ll, lc) = r.number("the lumens per lamp")?;
    let lumens_per_lamp = if lumens == -1.0 {
        None
    } else if lumens > 0.0 {
        Some(lumens)
    } else {
        return Err(err(ll, lc, format!("lumens per lamp = {lumens}: expected a positive number, or −1 for absolute photometry")));
    };
    let (multiplier, ml, mc) = r.number("the candela multiplier")?;
    if multiplier <= 0.0 {
        return Err(err(
            ml,
            mc,
            format!("candela multiplier = {multiplier}: expected a positive number"),
        ));
    }
    let n_vertical = r.count("the number of vertical angles", 10_000.0)?;
    let n_horizontal = r.count("the number of horizontal angles", 10_000.0)?;
    if n_vertical * n_horizontal > 4_000_000 {
        return Err(err(ml, mc, format!("{n_vertical} × {n_horizontal} candela values: more than this reader takes (4 000 000)")));
    }
    let (kind, kl, kc) = r.number("the photometric type")?;
    let system = match kind as i64 {
        1 if kind.fract() == 0.0 => System::C,
        2 if kind.fract() == 0.0 => System::B,
        3 if kind.fract() == 0.0 => System::A,
        _ => {
            return Err(err(
                kl,
                kc,
                format!("photometric type = {kind}: expected 1 (C), 2 (B) or 3 (A)"),
            ))
        }
    };
    let (units, ul, uc) = r.number("the units type")?;
    let scale = match units as i64 {
        1 if units.fract() == 0.0 => 0.3048,
        2 if units.fract() == 0.0 => 1.0,
        _ => {
            return Err(err(
                ul,
                uc,
                format!("units type = {units}: expected 1 (feet) or 2 (metres)"),
            ))
        }
    };
    let mut opening_m = [0.0; 3];
    for (slot, what) in opening_m
        .iter_mut()
        .zip(["the width", "the length", "the height"])
    {
        *slot = r.number(what)?.0 * scale;
    }
    let (ballast_factor, bl, bc) = r.number("the ballast factor")?;
    if ballast_factor <= 0.0 {
        return Err(err(
            bl,
            bc,
            format!("ballast factor = {ballast_factor}: expected a positive number"),
        ));
    }
    // The 1986 and 1991 editions' ballast-lamp photometric factor; "future use" (1) since.
    let (lamp_factor, fl, fc) = r.number("the ballast-lamp photometric factor")?;
    if lamp_factor <= 0.0 {
        return Err(err(
            fl,
            fc,
            format!("ballast-lamp factor = {lamp_factor}: expected a positive number"),
        ));
    }
    let input_watts = r.number("the input watts")?.0;
    let grid = |r: &mut Numbers, n: usize, what: &str| -> Result<Vec<f64>, Error> {
        let mut out: Vec<f64> = Vec::with_capacity(n);
        for _ in 0..n {
            let (v, l, c) = r.number(what)?;
            if out.last().is_some_and(|&p| v < p) {
                return Err(err(
                    l,
                    c,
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
    let angles = grid(&mut r, n_vertical, "a vertical angle")?;
    let planes = grid(&mut r, n_horizontal, "a horizontal angle")?;
    let factor = multiplier * ballast_factor * lamp_factor;
    let mut candela = Vec::with_capacity(n_vertical * n_horizontal);
    for _ in 0..n_vertical * n_horizontal {
        let (v, l, c) = r.number("a candela value")?;
        if v < 0.0 {
            return Err(err(
                l,
                c,
                format!("candela value {v}: expected a non-negative number"),
            ));
        }
        candela.push(v * factor);
    }
    let symmetry = match system {
        System::C => symmetry_of(&planes).map_err(|m| {
            let t = &toks[r.next - n_vertical * n_horizontal - n_horizontal];
            err(t.line, t.column, m)
        })?,
        System::A | System::B => Symmetry::None,
    };
    Ok(Ies {
        format,
        keywords,
        tilt,
        lamps,
        lumens_per_lamp,
        opening_m,
        ballast_factor,
        input_watts,
        distribution: Distribution {
            system,
            planes,
            angles,
            candela,
            symmetry,
        },
    })
}

/// The symmetry a type C file's horizontal angles declare (LM-63-2002 §5.16; LM-63-2019 adds
/// 90°–270°).
fn symmetry_of(planes: &[f64]) -> Result<Symmetry, String> {
    let (first, last) = (planes[0], planes[planes.len() - 1]);
    let near = |a: f64, b: f64| (a - b).abs() < 1e-6;
    Ok(match (first, last) {
        (f, l) if near(f, 0.0) && near(l, 0.0) => Symmetry::Rotational,
        (f, l) if near(f, 0.0) && near(l, 90.0) => Symmetry::Quadrant,
        (f, l) if near(f, 0.0) && near(l, 180.0) => Symmetry::C0C180,
        (f, l) if near(f, 90.0) && near(l, 270.0) => Symmetry::C90C270,
        (f, l) if near(f, 0.0) && l > 180.0 && l <= 360.0 => Symmetry::None,
        _ => {
            return Err(format!(
                "horizontal angles {first}° to {last}°: a type C file's go from 0° to 0°, 90°, 180° or 360°, or from 90° to 270°"
            ))
        }
    })
}

/// The numbers after the TILT line, read in order.
struct Numbers<'a> {
    file: &'a str,
    toks: &'a [Tok<'a>],
    next: usize,
    end: usize,
}

impl Numbers<'_> {
    fn err(&self, line: usize, column: usize, message: String) -> Error {
        Error {
            file: self.file.to_string(),
            line,
            column,
            message,
        }
    }

    /// The next number, with its line and column.
    fn number(&mut self, what: &str) -> Result<(f64, usize, usize), Error> {
        let Some(t) = self.toks.get(self.next) else {
            return Err(self.err(self.end, 1, format!("the file ends before {what}")));
        };
        self.next += 1;
        match t.text.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok((v, t.line, t.column)),
            _ => Err(self.err(
                t.line,
                t.column,
                format!("{what}: expected a number, found '{}'", t.text),
            )),
        }
    }

    /// The next number, a whole one from 1 to `max`.
    fn count(&mut self, what: &str, max: f64) -> Result<usize, Error> {
        let (v, l, c) = self.number(what)?;
        if v.fract() != 0.0 || v < 1.0 || v > max {
            return Err(self.err(
                l,
                c,
                format!("{what} = {v}: expected a whole number from 1 to {max}"),
            ));
        }
        Ok(v as usize)
    }
}
