//! Radiance's picture format (`.hdr`, RGBE; Greg Ward, *Real Pixels*, Graphics Gems II,
//! 1991): a text header, the resolution line `-Y height +X width` (rows top to bottom,
//! columns left to right), then each scanline run-length encoded per component (the
//! "new" RLE: `2 2 w>>8 w&255`, then each of R, G, B, E as runs and literals).
//!
//! A pixel `(r, g, b)` is stored as a shared exponent `e` with `v = max(r, g, b) =
//! m · 2^(e − 128)`, `m ∈ [0.5, 1)`, and the three mantissas `⌊c · 256 / 2^(e − 128)⌋`.

use std::io::{self, Read, Write};

use radiosity::Image;

/// Encodes one pixel as RGBE.
pub fn rgbe(c: [f32; 3]) -> [u8; 4] {
    let v = c[0].max(c[1]).max(c[2]);
    if !(v.is_finite() && v > 1e-32) {
        return [0; 4];
    }
    // v = m · 2^e with m ∈ [0.5, 1).
    let e = v.log2().floor() as i32 + 1;
    let scale = 256.0 / 2f32.powi(e);
    let m = |x: f32| ((x.max(0.0) * scale) as i32).clamp(0, 255) as u8;
    [m(c[0]), m(c[1]), m(c[2]), (e + 128).clamp(0, 255) as u8]
}

/// Decodes one RGBE pixel (the value at the mantissas' centre, as Radiance reads it).
pub fn from_rgbe(p: [u8; 4]) -> [f32; 3] {
    if p[3] == 0 {
        return [0.0; 3];
    }
    let f = 2f32.powi(i32::from(p[3]) - 136);
    [0, 1, 2].map(|c| (f32::from(p[c]) + 0.5) * f)
}

/// Writes `image` (linear values per channel) as a Radiance picture, with `comment` lines
/// in its header.
pub fn write(image: &Image, comment: &[String], mut w: impl Write) -> io::Result<()> {
    writeln!(w, "#?RADIANCE")?;
    for c in comment {
        writeln!(w, "# {c}")?;
    }
    writeln!(w, "FORMAT=32-bit_rle_rgbe\n")?;
    writeln!(w, "-Y {} +X {}", image.height, image.width)?;
    let width = image.width as usize;
    let mut line = vec![[0u8; 4]; width];
    let mut out = Vec::with_capacity(width * 5);
    for y in 0..image.height {
        for (x, p) in line.iter_mut().enumerate() {
            *p = rgbe(image.get(x as u32, y));
        }
        out.clear();
        if !(8..=0x7fff).contains(&width) {
            // Too short or too long for the RLE: flat pixels.
            for p in &line {
                out.extend_from_slice(p);
            }
        } else {
            out.extend_from_slice(&[2, 2, (width >> 8) as u8, (width & 255) as u8]);
            for c in 0..4 {
                encode_component(line.iter().map(|p| p[c]), width, &mut out);
            }
        }
        w.write_all(&out)?;
    }
    Ok(())
}

/// One component of a scanline: runs of 4 or more equal bytes as `128 + n, byte`
/// (n ≤ 127), the rest as literals `n, bytes…` (n ≤ 128).
fn encode_component(bytes: impl Iterator<Item = u8>, width: usize, out: &mut Vec<u8>) {
    let b: Vec<u8> = bytes.collect();
    debug_assert_eq!(b.len(), width);
    let mut i = 0;
    while i < b.len() {
        // A run here?
        let mut run = 1;
        while i + run < b.len() && b[i + run] == b[i] && run < 127 {
            run += 1;
        }
        if run >= 4 {
            out.extend_from_slice(&[128 + run as u8, b[i]]);
            i += run;
            continue;
        }
        // Literals up to the next run of 4 (or 128 bytes).
        let start = i;
        while i < b.len() && i - start < 128 {
            if i + 4 <= b.len() && b[i + 1..i + 4].iter().all(|&x| x == b[i]) {
                break;
            }
            i += 1;
        }
        out.push((i - start) as u8);
        out.extend_from_slice(&b[start..i]);
    }
}

/// Reads a Radiance picture written with `-Y h +X w` (ours, or rpict's).
pub fn read(mut r: impl Read) -> io::Result<Image> {
    let mut data = Vec::new();
    r.read_to_end(&mut data)?;
    let bad = |m: &str| io::Error::new(io::ErrorKind::InvalidData, m.to_string());
    // The header ends at an empty line; the resolution line follows.
    let mut pos = 0;
    let mut line = || -> Option<String> {
        let end = data[pos..].iter().position(|&b| b == b'\n')? + pos;
        let s = String::from_utf8_lossy(&data[pos..end]).to_string();
        pos = end + 1;
        Some(s)
    };
    loop {
        match line() {
            Some(l) if l.is_empty() => break,
            Some(_) => {}
            None => return Err(bad("no end of header")),
        }
    }
    let res = line().ok_or_else(|| bad("no resolution line"))?;
    let f: Vec<&str> = res.split_whitespace().collect();
    if f.len() != 4 || f[0] != "-Y" || f[2] != "+X" {
        return Err(bad("only -Y h +X w pictures are read"));
    }
    let (h, w): (usize, usize) = (
        f[1].parse().map_err(|_| bad("bad height"))?,
        f[3].parse().map_err(|_| bad("bad width"))?,
    );
    let mut image = Image::new(w as u32, h as u32);
    let mut p = pos;
    let mut byte = || -> io::Result<u8> {
        let b = *data.get(p).ok_or_else(|| bad("picture ends early"))?;
        p += 1;
        Ok(b)
    };
    let mut scan = vec![[0u8; 4]; w];
    for y in 0..h {
        let first = [byte()?, byte()?, byte()?, byte()?];
        if (8..=0x7fff).contains(&w) && first[0] == 2 && first[1] == 2 && first[2] < 128 {
            for c in 0..4 {
                let mut x = 0;
                while x < w {
                    let n = byte()? as usize;
                    if n > 128 {
                        let v = byte()?;
                        for _ in 0..n - 128 {
                            scan.get_mut(x).ok_or_else(|| bad("run too long"))?[c] = v;
                            x += 1;
                        }
                    } else {
                        for _ in 0..n {
                            let v = byte()?;
                            scan.get_mut(x).ok_or_else(|| bad("literal too long"))?[c] = v;
                            x += 1;
                        }
                    }
                }
            }
        } else {
            scan[0] = first;
            for s in scan.iter_mut().skip(1) {
                *s = [byte()?, byte()?, byte()?, byte()?];
            }
        }
        for (x, s) in scan.iter().enumerate() {
            image.texels[y * w + x] = from_rgbe(*s);
        }
    }
    Ok(image)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pictures_round_trip_within_rgbe_precision() {
        let mut img = Image::new(37, 5);
        for (k, t) in img.texels.iter_mut().enumerate() {
            // Runs (equal pixels) and literals, small and large values, black.
            let v = if k % 11 < 5 {
                3.0
            } else {
                (k as f32 * 0.37).sin().abs() * 1e3
            };
            *t = if k % 17 == 0 {
                [0.0; 3]
            } else {
                [v, 0.5 * v, 0.01 * v]
            };
        }
        let mut bytes = Vec::new();
        write(&img, &["made by a test".into()], &mut bytes).unwrap();
        assert!(bytes.starts_with(b"#?RADIANCE\n# made by a test\n"));
        let back = read(&bytes[..]).unwrap();
        assert_eq!((back.width, back.height), (37, 5));
        for (a, b) in img.texels.iter().zip(&back.texels) {
            let m = a[0].max(a[1]).max(a[2]);
            for c in 0..3 {
                // Mantissas of 8 bits against the largest channel.
                assert!((a[c] - b[c]).abs() <= m / 128.0 + 1e-30, "{a:?} {b:?}");
            }
        }
        // Flat scanlines (width under 8) too.
        let small = Image {
            width: 3,
            height: 2,
            texels: vec![[1.0, 2.0, 4.0]; 6],
        };
        let mut bytes = Vec::new();
        write(&small, &[], &mut bytes).unwrap();
        let back = read(&bytes[..]).unwrap();
        assert!((back.texels[5][2] - 4.0).abs() < 4.0 / 128.0);
    }
}
