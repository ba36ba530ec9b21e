//! MGF transformations (MGF 2.0 §2.2.2 "Hierarchical Contexts and Transformations", entity
//! `xf`).
//!
//! Arguments act on the geometry left to right ("each subsequent transformation argument
//! affects the objects relative to their new position/orientation"); an enclosed `xf` is
//! applied before its enclosing ones. `-i N` applies the arguments that follow it (up to the
//! next `-i`/`-a`) N times, as the parser library does; `-a N` makes N instances, instance `k` (0-based) applying the
//! arguments that follow it, up to the next `-i`/`-a`, `k` times. Rotations are in degrees,
//! counter-clockwise about the axis (right-hand rule). Mirrors and negative scales flip the
//! orientation of faces (the parser's `rev` flag), which the reader compensates by reversing
//! vertex order.
//!
//! Matrices here are column-vector, `p_world = M · p_local`, in MGF's own (Z-up) frame.

use glam::{DMat4, DVec3};

use super::lexer::{parse_f64, Word};

/// One transform argument.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Op {
    /// `-t dx dy dz`.
    Translate(DVec3),
    /// `-rx`, `-ry`, `-rz` (axis 0, 1, 2), degrees.
    Rotate(usize, f64),
    /// `-s f`.
    Scale(f64),
    /// `-mx`, `-my`, `-mz` (axis 0, 1, 2).
    Mirror(usize),
    /// `-i N`.
    Repeat(i64),
    /// `-a N` (the array dimension's size).
    Array(i64),
}

/// A parse failure: the word index and what was expected.
pub(crate) type ParseError = (usize, String);

fn num(words: &[Word], i: usize, what: &str) -> Result<f64, ParseError> {
    let w = words
        .get(i)
        .ok_or_else(|| (i.saturating_sub(1), format!("expected {what}")))?;
    parse_f64(&w.text).ok_or_else(|| (i, format!("expected {what}, found `{}`", w.text)))
}

fn int(words: &[Word], i: usize, what: &str) -> Result<i64, ParseError> {
    let w = words
        .get(i)
        .ok_or_else(|| (i.saturating_sub(1), format!("expected {what}")))?;
    w.text
        .parse::<i64>()
        .map_err(|_| (i, format!("expected {what}, found `{}`", w.text)))
}

/// Parses transform arguments (`words` are the arguments only, without the keyword).
pub(crate) fn parse(words: &[Word]) -> Result<Vec<Op>, ParseError> {
    let mut ops = Vec::new();
    let mut i = 0;
    while i < words.len() {
        let flag = &*words[i].text;
        let op = match flag {
            "-t" => {
                let x = num(words, i + 1, "the x of the translation `-t dx dy dz`")?;
                let y = num(words, i + 2, "the y of the translation `-t dx dy dz`")?;
                let z = num(words, i + 3, "the z of the translation `-t dx dy dz`")?;
                i += 4;
                Op::Translate(DVec3::new(x, y, z))
            }
            "-rx" | "-ry" | "-rz" => {
                let axis = usize::from(flag.as_bytes()[2] - b'x');
                let a = num(words, i + 1, &format!("an angle in degrees after `{flag}`"))?;
                i += 2;
                Op::Rotate(axis, a)
            }
            "-s" => {
                let s = num(words, i + 1, "a scale factor after `-s`")?;
                if s == 0.0 {
                    return Err((i + 1, "expected a non-zero scale factor after `-s`".into()));
                }
                i += 2;
                Op::Scale(s)
            }
            "-mx" | "-my" | "-mz" => {
                i += 1;
                Op::Mirror(usize::from(flag.as_bytes()[2] - b'x'))
            }
            "-i" => {
                let n = int(words, i + 1, "an integer repeat count after `-i`")?;
                i += 2;
                Op::Repeat(n)
            }
            "-a" => {
                let n = int(words, i + 1, "an integer array size after `-a`")?;
                i += 2;
                Op::Array(n)
            }
            _ => {
                return Err((
                    i,
                    format!(
                        "expected a transform option (-t, -rx, -ry, -rz, -s, -mx, -my, -mz, \
                         -i or -a), found `{flag}`"
                    ),
                ))
            }
        };
        ops.push(op);
    }
    Ok(ops)
}

/// Number of `-a` dimensions.
pub(crate) fn array_dims(ops: &[Op]) -> Vec<i64> {
    ops.iter()
        .filter_map(|o| match o {
            Op::Array(n) => Some((*n).max(1)),
            _ => None,
        })
        .collect()
}

fn pow(m: DMat4, s: f64, n: i64) -> (DMat4, f64) {
    let mut n = n.max(0) as u64;
    let (mut base, mut bs) = (m, s);
    let (mut acc, mut accs) = (DMat4::IDENTITY, 1.0);
    while n > 0 {
        if n & 1 == 1 {
            acc = base * acc;
            accs *= bs;
        }
        base = base * base;
        bs *= bs;
        n >>= 1;
    }
    (acc, accs)
}

/// The matrix and signed scale factor of `ops`, with array dimension `k` at instance
/// `indices[k]` (missing indices are 0).
pub(crate) fn compute(ops: &[Op], indices: &[i64]) -> (DMat4, f64) {
    let mut total = DMat4::IDENTITY;
    let mut total_s = 1.0f64;
    let mut group = DMat4::IDENTITY;
    let mut group_s = 1.0f64;
    let mut count: i64 = 1;
    let mut dim = 0usize;
    let close = |total: &mut DMat4, total_s: &mut f64, g: DMat4, gs: f64, c: i64| {
        let (m, s) = pow(g, gs, c);
        *total = m * *total;
        *total_s *= s;
    };
    for op in ops {
        let m = match *op {
            Op::Translate(t) => DMat4::from_translation(t),
            Op::Rotate(axis, deg) => {
                let a = deg.to_radians();
                match axis {
                    0 => DMat4::from_rotation_x(a),
                    1 => DMat4::from_rotation_y(a),
                    _ => DMat4::from_rotation_z(a),
                }
            }
            Op::Scale(s) => {
                group_s *= s;
                DMat4::from_scale(DVec3::splat(s))
            }
            Op::Mirror(axis) => {
                group_s = -group_s;
                let mut s = DVec3::ONE;
                s[axis] = -1.0;
                DMat4::from_scale(s)
            }
            Op::Repeat(n) | Op::Array(n) => {
                close(&mut total, &mut total_s, group, group_s, count);
                count = if matches!(op, Op::Array(_)) {
                    let k = indices.get(dim).copied().unwrap_or(0);
                    dim += 1;
                    k.min(n.max(1) - 1)
                } else {
                    n
                };
                group = DMat4::IDENTITY;
                group_s = 1.0;
                continue;
            }
        };
        group = m * group;
    }
    close(&mut total, &mut total_s, group, group_s, count);
    (total, total_s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mgf::lexer::entities;

    fn ops(s: &str) -> Vec<Op> {
        let e = entities(&format!("xf {s}"));
        parse(&e[0].words[1..]).unwrap()
    }

    #[test]
    fn order_is_left_to_right() {
        // Rotate about Z by 90°, then translate: (1,0,0) → (0,1,0) → (5,1,0).
        let (m, s) = compute(&ops("-rz 90 -t 5 0 0"), &[]);
        let p = m.transform_point3(DVec3::X);
        assert!((p - DVec3::new(5.0, 1.0, 0.0)).length() < 1e-12, "{p}");
        assert_eq!(s, 1.0);
        // The spec's example: -t -15 0 35 -ry -20 -t 15 0 -35 keeps (15,0,-35) fixed.
        let (m, _) = compute(&ops("-t -15 0 35 -ry -20 -t 15 0 -35"), &[]);
        let c = DVec3::new(15.0, 0.0, -35.0);
        assert!((m.transform_point3(c) - c).length() < 1e-9);
    }

    #[test]
    fn repeat_and_array_indices() {
        let o = ops("-t 1 0 0 -i 3 -s 2");
        let (m, s) = compute(&o, &[]);
        // -t once, then -s 2 three times: 0 → (1,0,0) → (8,0,0).
        assert!((m.transform_point3(DVec3::ZERO) - DVec3::new(8.0, 0.0, 0.0)).length() < 1e-12);
        assert_eq!(s, 8.0);
        let o = ops("-t 1 1 10 -a 3 -t 3 0 0 -a 5 -t 0 3 0");
        assert_eq!(array_dims(&o), vec![3, 5]);
        let (m, _) = compute(&o, &[2, 4]);
        let p = m.transform_point3(DVec3::ZERO);
        assert!((p - DVec3::new(7.0, 13.0, 10.0)).length() < 1e-12, "{p}");
    }

    #[test]
    fn mirrors_flip_sign_and_bad_args_fail() {
        assert!(compute(&ops("-mx"), &[]).1 < 0.0);
        assert!(compute(&ops("-mx -my"), &[]).1 > 0.0);
        assert!(compute(&ops("-i 2 -mz"), &[]).1 > 0.0);
        assert!(compute(&ops("-mz -i 2"), &[]).1 < 0.0);
        let e = entities("xf -t 1 2 x");
        assert_eq!(parse(&e[0].words[1..]).unwrap_err().0, 3);
        let e = entities("xf -q");
        assert!(parse(&e[0].words[1..]).is_err());
        let e = entities("xf -s 0");
        assert!(parse(&e[0].words[1..]).is_err());
    }
}
