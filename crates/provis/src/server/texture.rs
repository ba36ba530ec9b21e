//! The encodings of `/textures/{name}/{version}` (viewer/SERVER_API.md): the binary atlas
//! (`PVTX` header, RGBA float32, IEEE 754 half floats or shared-exponent RGB9E5), the delta
//! from an older version (`PVTD`: only the 16 × 16 blocks whose encoded texels changed,
//! `?since=`) and the 8-bit sRGB PNG preview, tone mapped as the exports are
//! ([`crate::export::tone`]).

use radiosity::Image;

use crate::export::{image, tone};

/// The first four bytes of a texture served by `/textures/{name}/{version}`.
pub const TEXTURE_MAGIC: &[u8; 4] = b"PVTX";

/// The first four bytes of a delta served by `/textures/{name}/{version}?since={older}`.
pub const DELTA_MAGIC: &[u8; 4] = b"PVTD";

/// The side of the square blocks a delta is made of, texels (those at the right and
/// bottom edges are cut by the image's border).
pub const DELTA_BLOCK: u32 = 16;

/// Texel encodings of `/textures/{name}/{version}` (the header's format field).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum TextureFormat {
    /// RGBA, 32-bit floats (little-endian), A = 1.
    RgbaF32 = 1,
    /// RGBA, IEEE 754 half floats (little-endian, rounded to nearest even), A = 1.
    RgbaF16 = 2,
    /// RGB with a shared exponent, one little-endian u32 per texel: bits 0–8 red, 9–17
    /// green, 18–26 blue mantissas, 27–31 the exponent (bias 15), as OpenGL's `RGB9_E5`
    /// (`EXT_texture_shared_exponent`). Values are clamped to [0, [`RGB9E5_MAX`]].
    Rgb9e5 = 3,
}

impl TextureFormat {
    /// Bytes per texel.
    pub fn texel_bytes(self) -> usize {
        match self {
            TextureFormat::RgbaF32 => 16,
            TextureFormat::RgbaF16 => 8,
            TextureFormat::Rgb9e5 => 4,
        }
    }
}

/// The largest value RGB9E5 holds: `(2⁹ − 1)/2⁹ · 2¹⁶`.
pub const RGB9E5_MAX: f32 = 65408.0;

/// One texel in RGB9E5 (the shared-exponent encoding of `EXT_texture_shared_exponent`, §
/// "Encoding": the exponent of the largest channel, mantissas rounded to nearest). Negative
/// values and NaN become 0, values above [`RGB9E5_MAX`] that.
pub fn rgb9e5(rgb: [f32; 3]) -> u32 {
    const N: i32 = 9; // mantissa bits
    const BIAS: i32 = 15;
    let c = rgb.map(|x| if x > 0.0 { x.min(RGB9E5_MAX) } else { 0.0 });
    let max = c[0].max(c[1]).max(c[2]);
    // floor(log2(max)) exactly, from the bits (max ≥ 2⁻¹⁶ matters; below, the smallest
    // exponent is taken anyway).
    let floor_log2 = if max > 0.0 {
        ((max.to_bits() >> 23) & 0xff) as i32 - 127
    } else {
        -BIAS - 1
    };
    let mut exp = floor_log2.max(-BIAS - 1) + 1 + BIAS;
    let scale = |e: i32| (2.0f64).powi(e - BIAS - N);
    if (max as f64 / scale(exp) + 0.5).floor() as i32 == 1 << N {
        exp += 1;
    }
    let s = scale(exp);
    let m = c.map(|x| ((x as f64 / s + 0.5).floor() as u32).min((1 << N) - 1));
    m[0] | (m[1] << 9) | (m[2] << 18) | ((exp as u32) << 27)
}

/// The value of an RGB9E5 texel ([`rgb9e5`]).
pub fn rgb9e5_value(packed: u32) -> [f32; 3] {
    let scale = (2.0f32).powi((packed >> 27) as i32 - 15 - 9);
    [0, 9, 18].map(|shift| ((packed >> shift) & 0x1ff) as f32 * scale)
}

/// Appends texel `t` in `format`.
fn push_texel(out: &mut Vec<u8>, t: [f32; 3], format: TextureFormat) {
    match format {
        TextureFormat::RgbaF32 => {
            for x in [t[0], t[1], t[2], 1.0] {
                out.extend_from_slice(&x.to_le_bytes());
            }
        }
        TextureFormat::RgbaF16 => {
            for x in [t[0], t[1], t[2], 1.0] {
                out.extend_from_slice(&half::f16::from_f32(x).to_bits().to_le_bytes());
            }
        }
        TextureFormat::Rgb9e5 => out.extend_from_slice(&rgb9e5(t).to_le_bytes()),
    }
}

/// The texels of `image` in `format`, row 0 first, no header.
fn texel_bytes(image: &Image, format: TextureFormat) -> Vec<u8> {
    let mut out = Vec::with_capacity(image.texels.len() * format.texel_bytes());
    for &t in &image.texels {
        push_texel(&mut out, t, format);
    }
    out
}

/// Encodes an atlas for `/textures/…`: the 16-byte header (magic, width, height, format,
/// little-endian u32s) then the texels, row 0 first.
pub fn encode_texture(image: &Image, format: TextureFormat) -> Vec<u8> {
    let mut out = Vec::with_capacity(16 + image.texels.len() * format.texel_bytes());
    out.extend_from_slice(TEXTURE_MAGIC);
    out.extend_from_slice(&image.width.to_le_bytes());
    out.extend_from_slice(&image.height.to_le_bytes());
    out.extend_from_slice(&(format as u32).to_le_bytes());
    out.extend_from_slice(&texel_bytes(image, format));
    out
}

/// A rectangle of texels, `[x, y, width, height]`.
pub type Rect = [u32; 4];

/// The rectangles of `new` whose texels differ from `old`'s once encoded in `format`: the
/// [`DELTA_BLOCK`]-square blocks with a changed texel, each row of blocks' adjacent ones
/// joined into one rectangle. `None` when the images differ in size.
pub fn changed_rects(old: &Image, new: &Image, format: TextureFormat) -> Option<Vec<Rect>> {
    if old.width != new.width || old.height != new.height {
        return None;
    }
    let (a, b) = (texel_bytes(old, format), texel_bytes(new, format));
    let texel = format.texel_bytes();
    let (w, h) = (new.width, new.height);
    let mut rects = Vec::new();
    for by in (0..h).step_by(DELTA_BLOCK as usize) {
        let bh = DELTA_BLOCK.min(h - by);
        let mut run: Option<(u32, u32)> = None; // first column, width
        for bx in (0..w).step_by(DELTA_BLOCK as usize) {
            let bw = DELTA_BLOCK.min(w - bx);
            let changed = (by..by + bh).any(|y| {
                let start = (y as usize * w as usize + bx as usize) * texel;
                let end = start + bw as usize * texel;
                a[start..end] != b[start..end]
            });
            run = match (run, changed) {
                (Some((x, rw)), true) => Some((x, rw + bw)),
                (None, true) => Some((bx, bw)),
                (Some((x, rw)), false) => {
                    rects.push([x, by, rw, bh]);
                    None
                }
                (None, false) => None,
            };
        }
        if let Some((x, rw)) = run {
            rects.push([x, by, rw, bh]);
        }
    }
    Some(rects)
}

/// Encodes the delta from version `since` (`old`) to `version` (`new`) for
/// `/textures/{name}/{version}?since={since}` (viewer/SERVER_API.md): a 40-byte header —
/// magic `PVTD`, width, height, format (u32s), `since`, `version` (u64s), the number of
/// rectangles (u32) and 4 zero bytes — then per rectangle x, y, width, height (u32s) and its
/// texels in `format`, row by row; all little-endian. `None` when the sizes differ or the
/// delta would not be smaller than the whole atlas ([`encode_texture`]): send that instead.
pub fn encode_texture_delta(
    old: &Image,
    new: &Image,
    since: u64,
    version: u64,
    format: TextureFormat,
) -> Option<Vec<u8>> {
    let rects = changed_rects(old, new, format)?;
    let texel = format.texel_bytes();
    let size = 40
        + rects
            .iter()
            .map(|r| 16 + (r[2] * r[3]) as usize * texel)
            .sum::<usize>();
    if size >= 16 + new.texels.len() * texel {
        return None;
    }
    let mut out = Vec::with_capacity(size);
    out.extend_from_slice(DELTA_MAGIC);
    out.extend_from_slice(&new.width.to_le_bytes());
    out.extend_from_slice(&new.height.to_le_bytes());
    out.extend_from_slice(&(format as u32).to_le_bytes());
    out.extend_from_slice(&since.to_le_bytes());
    out.extend_from_slice(&version.to_le_bytes());
    out.extend_from_slice(&(rects.len() as u32).to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes());
    for &[x, y, w, h] in &rects {
        for v in [x, y, w, h] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        for row in y..y + h {
            let start = (row * new.width + x) as usize;
            for &t in &new.texels[start..start + w as usize] {
                push_texel(&mut out, t, format);
            }
        }
    }
    Some(out)
}

/// An 8-bit sRGB PNG of one atlas, exposed by its own key value
/// ([`tone::default_exposure`] of this image alone, so a version's PNG never changes).
pub fn encode_png(image: &Image) -> anyhow::Result<Vec<u8>> {
    let mut out = Vec::new();
    image::write_png(image, tone::default_exposure([image]), &mut out)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn texture_encoding_has_header_and_rgba() {
        let image = Image {
            width: 2,
            height: 1,
            texels: vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]],
        };
        let bytes = encode_texture(&image, TextureFormat::RgbaF32);
        assert_eq!(&bytes[..4], TEXTURE_MAGIC);
        assert_eq!(bytes.len(), 16 + 2 * 4 * 4);
        let f = |i: usize| f32::from_le_bytes(bytes[16 + 4 * i..20 + 4 * i].try_into().unwrap());
        assert_eq!(
            [f(0), f(1), f(2), f(3), f(4), f(7)],
            [1.0, 2.0, 3.0, 1.0, 4.0, 1.0]
        );
        let half = encode_texture(&image, TextureFormat::RgbaF16);
        assert_eq!(half.len(), 16 + 2 * 4 * 2);
        assert_eq!(u32::from_le_bytes(half[12..16].try_into().unwrap()), 2);
        let h = |i: usize| u16::from_le_bytes(half[16 + 2 * i..18 + 2 * i].try_into().unwrap());
        // IEEE 754 binary16: 1 = 0x3c00, 2 = 0x4000, 3 = 0x4200, 4 = 0x4400, 6 = 0x4600.
        assert_eq!(
            [h(0), h(1), h(2), h(3), h(4), h(6), h(7)],
            [0x3c00, 0x4000, 0x4200, 0x3c00, 0x4400, 0x4600, 0x3c00]
        );
        let png = encode_png(&image).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        let packed = encode_texture(&image, TextureFormat::Rgb9e5);
        assert_eq!(packed.len(), 16 + 2 * 4);
        assert_eq!(u32::from_le_bytes(packed[12..16].try_into().unwrap()), 3);
        let texel = u32::from_le_bytes(packed[16..20].try_into().unwrap());
        assert_eq!(rgb9e5_value(texel), [1.0, 2.0, 3.0]);
    }

    #[test]
    fn rgb9e5_matches_the_extension_and_rounds_within_half_a_step() {
        // 1.0: exponent floor(log2 1) + 1 + 15 = 16, mantissa 1 / 2^(16 − 24) = 256.
        assert_eq!(rgb9e5([1.0, 0.0, 0.0]), 256 | (16 << 27));
        assert_eq!(rgb9e5([0.0, 0.0, 0.0]), 0);
        assert_eq!(rgb9e5([-1.0, f32::NAN, 0.0]), 0);
        assert_eq!(rgb9e5_value(rgb9e5([1e9, 0.0, 0.0]))[0], RGB9E5_MAX);
        // 511.9 rounds up to a mantissa of 512: one exponent more.
        assert_eq!(rgb9e5_value(rgb9e5([511.9, 0.0, 0.0])), [512.0, 0.0, 0.0]);
        let mut x = 1e-3f32;
        while x < 6e4 {
            let rgb = [x, 0.37 * x, 0.011 * x];
            let back = rgb9e5_value(rgb9e5(rgb));
            // The step is the largest channel's 2^(e − 9): half of it at most, per channel.
            let step = 2.0f32.powi(rgb[0].log2().floor() as i32 - 8);
            for c in 0..3 {
                assert!(
                    (back[c] - rgb[c]).abs() <= step / 2.0 * 1.0001,
                    "{rgb:?} → {back:?}"
                );
            }
            x *= 1.37;
        }
    }

    fn image(width: u32, height: u32, f: impl Fn(u32, u32) -> f32) -> Image {
        let mut texels = Vec::new();
        for y in 0..height {
            for x in 0..width {
                let v = f(x, y);
                texels.push([v, v, v]);
            }
        }
        Image {
            width,
            height,
            texels,
        }
    }

    #[test]
    fn a_delta_holds_the_changed_blocks_only() {
        let old = image(40, 20, |x, y| (x + 40 * y) as f32);
        assert_eq!(
            changed_rects(&old, &old, TextureFormat::Rgb9e5),
            Some(vec![])
        );
        // A change at (3, 2) and one at (35, 18), in the blocks at (0, 0) and (32, 16)
        // (cut by the border: 8 × 4); one at (20, 5) joins (16, 0) to the first.
        let mut new = old.clone();
        for (x, y) in [(3, 2), (35, 18), (20, 5)] {
            new.texels[(y * 40 + x) as usize] = [8192.0, 0.0, 0.0];
        }
        let rects = changed_rects(&old, &new, TextureFormat::Rgb9e5).unwrap();
        assert_eq!(rects, vec![[0, 0, 32, 16], [32, 16, 8, 4]]);
        let bytes = encode_texture_delta(&old, &new, 4, 6, TextureFormat::Rgb9e5).unwrap();
        let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap());
        let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().unwrap());
        assert_eq!(&bytes[..4], DELTA_MAGIC);
        assert_eq!([u32_at(4), u32_at(8), u32_at(12)], [40, 20, 3]);
        assert_eq!([u64_at(16), u64_at(24)], [4, 6]);
        assert_eq!(u32_at(32), 2);
        assert_eq!(bytes.len(), 40 + 16 + 32 * 16 * 4 + 16 + 8 * 4 * 4);
        assert_eq!(
            [u32_at(40), u32_at(44), u32_at(48), u32_at(52)],
            [0, 0, 32, 16]
        );
        // Row 2 of the first rectangle, column 3: the changed texel; column 4 is old's.
        let at = |row: usize, col: usize| rgb9e5_value(u32_at(56 + (row * 32 + col) * 4));
        assert_eq!(at(2, 3), [8192.0, 0.0, 0.0]);
        assert_eq!(at(2, 4), [84.0, 84.0, 84.0]);
        let second = 56 + 32 * 16 * 4;
        assert_eq!([0, 4, 8, 12].map(|o| u32_at(second + o)), [32, 16, 8, 4]);
        // (35, 18) is row 2, column 3 of the second rectangle.
        assert_eq!(
            rgb9e5_value(u32_at(second + 16 + (2 * 8 + 3) * 4)),
            [8192.0, 0.0, 0.0]
        );
    }

    #[test]
    fn no_delta_across_sizes_or_when_the_whole_is_smaller() {
        let old = image(16, 16, |x, _| x as f32);
        let other = image(32, 16, |x, _| x as f32);
        assert_eq!(changed_rects(&old, &other, TextureFormat::RgbaF16), None);
        assert!(encode_texture_delta(&old, &other, 1, 2, TextureFormat::RgbaF16).is_none());
        // Every block changed: the delta is larger than the atlas.
        let new = image(16, 16, |x, _| x as f32 + 100.0);
        assert!(encode_texture_delta(&old, &new, 1, 2, TextureFormat::RgbaF16).is_none());
        // A change below the encoding's precision is no change.
        let near = image(16, 16, |x, _| x as f32 * (1.0 + 1e-6));
        assert_eq!(
            changed_rects(&old, &near, TextureFormat::Rgb9e5),
            Some(vec![])
        );
    }
}
