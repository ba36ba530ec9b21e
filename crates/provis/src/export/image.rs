//! Encoders for radiosity textures: 8-bit sRGB PNG for display (with an exposure, tone
//! mapped as [`crate::export::tone`] says) and lossless float32 OpenEXR for the linear HDR
//! values.

use std::io::{Seek, Write};

use anyhow::Context;
use radiosity::Image;

use crate::export::tone::display_byte;

/// Encodes `image` as an 8-bit RGB PNG (sRGB chunk) with exposure `k`.
pub fn write_png(image: &Image, k: f32, w: impl Write) -> anyhow::Result<()> {
    let mut data = Vec::with_capacity(image.texels.len() * 3);
    for t in &image.texels {
        for &c in t {
            data.push(display_byte(k * c));
        }
    }
    let mut enc = png::Encoder::new(w, image.width.max(1), image.height.max(1));
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    let mut writer = enc.write_header().context("PNG header")?;
    if data.is_empty() {
        data = vec![0; 3];
    }
    writer.write_image_data(&data).context("PNG data")?;
    writer.finish().context("PNG end")?;
    Ok(())
}

/// Encodes `image` as a scan-line, ZIP-compressed (lossless) float32 RGB OpenEXR, the
/// kind three.js's `EXRLoader` reads; values are the radiosity in lm/m². Scan line 0 is
/// the image's row 0 (the top, where glTF's `v = 0` is); `EXRLoader` hands the rows over
/// bottom-first (OpenGL's convention), so a viewer that swaps the glb's PNG for the EXR
/// samples it at `1 − v` (or uploads it with `flipY`).
pub fn write_exr(image: &Image, w: impl Write + Seek) -> anyhow::Result<()> {
    use exr::prelude::*;
    let (width, height) = (image.width.max(1) as usize, image.height.max(1) as usize);
    let channels = SpecificChannels::rgb(|Vec2(x, y): Vec2<usize>| {
        let t = image
            .texels
            .get(y * image.width as usize + x)
            .copied()
            .unwrap_or([0.0; 3]);
        (t[0], t[1], t[2])
    });
    let img = exr::image::Image::from_encoded_channels(
        (width, height),
        Encoding::SMALL_LOSSLESS,
        channels,
    );
    img.write()
        .to_buffered(w)
        .map_err(|e| anyhow::anyhow!("OpenEXR: {e}"))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::tone::tests::img;

    #[test]
    fn png_round_trip() {
        let i = img(3, 2, |x, y| [x as f32 * 50.0, y as f32 * 100.0, 25.0]);
        let mut buf = Vec::new();
        write_png(&i, 0.01, &mut buf).unwrap();
        let dec = png::Decoder::new(std::io::Cursor::new(buf));
        let mut reader = dec.read_info().unwrap();
        let mut out = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut out).unwrap();
        assert_eq!((info.width, info.height), (3, 2));
        assert_eq!(info.color_type, png::ColorType::Rgb);
        // Texel (2, 1) = (100, 100, 25) × 0.01 → (1, 1, 0.25) → sRGB (255, 255, 137).
        let px = &out[(3 + 2) * 3..(3 + 2) * 3 + 3];
        assert_eq!(px, &[255, 255, display_byte(0.25)]);
        assert_eq!(&out[..3], &[0, 0, display_byte(0.25)]);
    }

    #[test]
    fn exr_round_trip_is_lossless() {
        use exr::prelude::*;
        let i = img(5, 3, |x, y| {
            [x as f32 * 1.1e3 + 0.123, y as f32 / 7.0, 1e-7]
        });
        let mut buf = std::io::Cursor::new(Vec::new());
        write_exr(&i, &mut buf).unwrap();
        let bytes = buf.into_inner();
        let back = read_first_rgba_layer_from_file_bytes(&bytes);
        assert_eq!(back.len(), 15);
        for (t, b) in i.texels.iter().zip(&back) {
            assert_eq!(t.map(f32::to_bits), b.map(f32::to_bits));
        }

        fn read_first_rgba_layer_from_file_bytes(bytes: &[u8]) -> Vec<[f32; 3]> {
            let image = read()
                .no_deep_data()
                .largest_resolution_level()
                .rgb_channels(
                    |res, _| vec![[0.0f32; 3]; res.width() * res.height()],
                    |px: &mut Vec<[f32; 3]>, pos, (r, g, b): (f32, f32, f32)| {
                        px[pos.y() * 5 + pos.x()] = [r, g, b];
                    },
                )
                .first_valid_layer()
                .all_attributes()
                .from_buffered(std::io::Cursor::new(bytes))
                .unwrap();
            let enc = image.layer_data.encoding;
            assert_eq!(enc.compression, Compression::ZIP16);
            assert_eq!(enc.blocks, Blocks::ScanLines);
            image.layer_data.channel_data.pixels
        }
    }
}
