//! The report's views: each viewpoint of the scene rendered ([`crate::render`], the
//! illuminance gathered at every point seen) with its luminance in false colour, on a
//! scale from 0 to a round value above the 99th percentile of the pixels (so that the
//! luminaires seen directly clip, not the room), as PNG.

use serde::Serialize;

use super::plot::{false_colour, nice_step};
use crate::export::tone::luminance;
use crate::render::{self, Picture, Shading};

/// One view of the report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct View {
    /// The viewpoint's DEF name.
    pub name: String,
    /// Its description.
    pub description: String,
    /// The picture's file in the report's folder.
    pub file: String,
    /// The eye, m.
    pub eye: [f32; 3],
    /// The point looked at, m.
    pub target: [f32; 3],
    /// The vertical field of view, degrees.
    pub fov_deg: f32,
    /// Pixels across.
    pub width: u32,
    /// Pixels down.
    pub height: u32,
    /// The luminance at the top of the scale, cd/m².
    pub scale_max_cd_m2: f64,
    /// Mean luminance over the pixels that see a surface, cd/m².
    pub mean_cd_m2: f64,
    /// The largest, cd/m².
    pub max_cd_m2: f64,
}

/// Renders every viewpoint of `scene` at `size` with `solver`'s lighting: the views and
/// their false-colour PNGs.
pub fn render_views(
    scene: &scene::Scene,
    solver: &radiosity::Solver,
    size: (u32, u32),
) -> Vec<(View, Vec<u8>)> {
    let mut out = Vec::new();
    for (k, v) in render::viewpoints(scene, size).into_iter().enumerate() {
        if v.camera.validate().is_err() {
            continue;
        }
        let picture = render::render(scene, solver, &v.camera, Shading::Gather);
        let lum: Vec<f64> = picture
            .image
            .texels
            .iter()
            .zip(&picture.hit)
            .filter(|(_, &h)| h)
            .map(|(t, _)| f64::from(luminance(*t)))
            .collect();
        let scale = scale_of(&lum);
        let mean = lum.iter().sum::<f64>() / lum.len().max(1) as f64;
        let max = lum.iter().copied().fold(0.0, f64::max);
        let png = false_colour_png(&picture, scale);
        let c = v.camera;
        out.push((
            View {
                file: format!("view-{}.png", k + 1),
                name: v.name,
                description: v.description,
                eye: c.eye.to_array(),
                target: c.target.to_array(),
                fov_deg: c.fov_deg,
                width: c.width,
                height: c.height,
                scale_max_cd_m2: scale,
                mean_cd_m2: mean,
                max_cd_m2: max,
            },
            png,
        ));
    }
    out
}

/// The top of the scale: a round value (1, 2 or 5 × 10ⁿ steps) at or above the 99th
/// percentile of `lum`; 1 when nothing is lit.
pub fn scale_of(lum: &[f64]) -> f64 {
    let mut v: Vec<f64> = lum.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return 1.0;
    }
    v.sort_by(f64::total_cmp);
    let p99 = v[((v.len() - 1) as f64 * 0.99).round() as usize];
    if p99 <= 0.0 {
        return 1.0;
    }
    let step = nice_step(p99, 5);
    (p99 / step).ceil().max(1.0) * step
}

/// The picture's luminance in false colour on `[0, scale]` (black where it sees nothing),
/// as an 8-bit RGB PNG.
pub fn false_colour_png(picture: &Picture, scale: f64) -> Vec<u8> {
    let mut data = Vec::with_capacity(picture.image.texels.len() * 3);
    for (t, &hit) in picture.image.texels.iter().zip(&picture.hit) {
        let c = if hit {
            false_colour(f64::from(luminance(*t)) / scale)
        } else {
            [0, 0, 0]
        };
        data.extend_from_slice(&c);
    }
    let mut bytes = Vec::new();
    let mut enc = png::Encoder::new(
        &mut bytes,
        picture.image.width.max(1),
        picture.image.height.max(1),
    );
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    if data.is_empty() {
        data = vec![0; 3];
    }
    // Writing to memory cannot fail but for a size mismatch, which cannot happen here.
    if let Ok(mut w) = enc.write_header() {
        let _ = w.write_image_data(&data);
    }
    bytes
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scale_clips_the_brightest_percent() {
        let mut lum: Vec<f64> = (0..1000).map(|i| f64::from(i) / 10.0).collect();
        lum.extend([5000.0; 5]);
        // 99th percentile ≈ 98.9: the scale ends at 100.
        assert_eq!(scale_of(&lum), 100.0);
        assert_eq!(scale_of(&[]), 1.0);
        assert_eq!(scale_of(&[0.0, 0.0]), 1.0);
        assert!((scale_of(&[0.013]) - 0.015).abs() < 1e-12);
    }
}
