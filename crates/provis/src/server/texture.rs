//! The encodings of `/textures/{name}/{version}` (viewer/SERVER_API.md): the binary atlas
//! (`PVTX` header, RGBA float32 or IEEE 754 half floats) and the 8-bit sRGB PNG preview,
//! tone mapped as the exports are ([`crate::export::tone`]).

use radiosity::Image;

use crate::export::{image, tone};

/// The first four bytes of a texture served by `/textures/{name}/{version}`.
pub const TEXTURE_MAGIC: &[u8; 4] = b"PVTX";

/// Texel encodings of `/textures/{name}/{version}` (the header's format field).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum TextureFormat {
    /// RGBA, 32-bit floats (little-endian), A = 1.
    RgbaF32 = 1,
    /// RGBA, IEEE 754 half floats (little-endian, rounded to nearest even), A = 1.
    RgbaF16 = 2,
}

/// Encodes an atlas for `/textures/…`: the 16-byte header (magic, width, height, format,
/// little-endian u32s) then the RGBA texels, row 0 first.
pub fn encode_texture(image: &Image, format: TextureFormat) -> Vec<u8> {
    let per_value = match format {
        TextureFormat::RgbaF32 => 4,
        TextureFormat::RgbaF16 => 2,
    };
    let mut out = Vec::with_capacity(16 + image.texels.len() * 4 * per_value);
    out.extend_from_slice(TEXTURE_MAGIC);
    out.extend_from_slice(&image.width.to_le_bytes());
    out.extend_from_slice(&image.height.to_le_bytes());
    out.extend_from_slice(&(format as u32).to_le_bytes());
    for t in &image.texels {
        let rgba = [t[0], t[1], t[2], 1.0];
        for x in rgba {
            match format {
                TextureFormat::RgbaF32 => out.extend_from_slice(&x.to_le_bytes()),
                TextureFormat::RgbaF16 => {
                    out.extend_from_slice(&half::f16::from_f32(x).to_bits().to_le_bytes())
                }
            }
        }
    }
    out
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
    }
}
