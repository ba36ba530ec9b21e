//! Tone mapping: how a radiosity texel becomes a display value, for the exported PNGs and
//! the server's `.png` textures alike (DESIGN §4: textures stay linear HDR, an exposure is
//! applied only for display; the EXRs and the served float textures keep the true values).
//!
//! A texel of radiosity `B` (lm/m² per channel) is displayed as
//!
//! ```text
//! display(B) = sRGB(clamp(k · B, 0, 1))                       a linear exposure k, then the
//!                                                             sRGB transfer (IEC 61966-2-1)
//! k          = a / exp( (1/N) Σ ln Y(texel) )  over the N lit texels (Y > 0)
//! a          = 0.18                                           the key value, middle grey
//! Y          = 0.2126 R + 0.7152 G + 0.0722 B                 Rec. 709 luminance
//! ```
//!
//! so the log-average luminance of what is shown lands on the photographic middle grey
//! (Reinhard, Stark, Shirley, Ferwerda, *Photographic tone reproduction for digital
//! images*, SIGGRAPH 2002, Eq. 1–2, the *key value*). Emitters and hot spots clip to white.

use radiosity::Image;

/// Rec. 709 luminance weights (DESIGN §4).
pub const REC709: [f32; 3] = [0.2126, 0.7152, 0.0722];

/// Reinhard's key value `a`: the display value of the log-average luminance.
pub const KEY_VALUE: f32 = 0.18;

/// How PNG texels were made from radiosity (recorded in the outputs).
pub const TONE_MAPPING: &str =
    "png = sRGB(clamp(exposure * B, 0, 1)); exposure = 0.18 / log-average luminance of lit texels";

/// Luminance-weighted (photometric) value of an RGB triple of lm/m² values:
/// `Y = 0.2126 R + 0.7152 G + 0.0722 B` (Rec. 709, DESIGN §4).
pub fn luminance(rgb: [f32; 3]) -> f32 {
    REC709[0] * rgb[0] + REC709[1] * rgb[1] + REC709[2] * rgb[2]
}

/// The default exposure `k` (1 / (lm/m²)) for a set of images:
/// `k = KEY_VALUE / exp(mean ln Y)` over their lit texels; 1 when nothing is lit.
pub fn default_exposure<'a>(images: impl IntoIterator<Item = &'a Image>) -> f32 {
    let (mut sum, mut n) = (0.0f64, 0u64);
    for img in images {
        for t in &img.texels {
            let y = luminance(*t);
            if y > 0.0 && y.is_finite() {
                sum += (y as f64).ln();
                n += 1;
            }
        }
    }
    if n == 0 {
        return 1.0;
    }
    // k = a / exp((1/N) Σ ln Y)
    let k = KEY_VALUE as f64 / (sum / n as f64).exp();
    if k.is_finite() && k > 0.0 {
        k as f32
    } else {
        1.0
    }
}

/// The sRGB transfer function (linear [0, 1] → encoded [0, 1]; NaN → 0).
pub fn srgb_encode(x: f32) -> f32 {
    let x = if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) };
    if x >= 1.0 {
        1.0
    } else if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// An exposed value `k · B` as an 8-bit sRGB display value: `round(255 · sRGB(clamp(k · B)))`.
pub fn display_byte(exposed: f32) -> u8 {
    (srgb_encode(exposed) * 255.0 + 0.5) as u8
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// A `w` × `h` image with texel `f(x, y)` (for the encoders' tests too).
    pub(crate) fn img(w: u32, h: u32, f: impl Fn(u32, u32) -> [f32; 3]) -> Image {
        let mut texels = Vec::new();
        for y in 0..h {
            for x in 0..w {
                texels.push(f(x, y));
            }
        }
        Image {
            width: w,
            height: h,
            texels,
        }
    }

    #[test]
    fn exposure_puts_the_log_average_at_middle_grey() {
        // Half the texels at 10, half at 1000 lm/m²: log-average 100.
        let i = img(4, 2, |x, _| if x < 2 { [10.0; 3] } else { [1000.0; 3] });
        let k = default_exposure([&i]);
        assert!((k * 100.0 - KEY_VALUE).abs() < 1e-5, "{k}");
        // Black texels are ignored; an all-black set gets 1.
        let z = img(2, 2, |_, _| [0.0; 3]);
        assert!((default_exposure([&i, &z]) - k).abs() < 1e-9);
        assert_eq!(default_exposure([&z]), 1.0);
    }

    #[test]
    fn srgb_curve() {
        assert_eq!(srgb_encode(0.0), 0.0);
        assert_eq!(srgb_encode(2.0), 1.0);
        assert!((srgb_encode(0.18) - 0.4614).abs() < 1e-3);
        assert_eq!(srgb_encode(f32::NAN), 0.0);
        assert_eq!([display_byte(0.0), display_byte(1.0)], [0, 255]);
    }
}
